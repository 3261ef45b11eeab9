"""Score a batch of logs on a Dask cluster (``dask.distributed``), in input order.

Each log is one task: a worker opens the log by the path it was given, scores it with
:func:`injurycli.api.score_file` and sends back its record, so the records are those of
scoring the logs here, one by one. The logs must therefore be where every worker can open
them under the same path: storage all the machines mount at one place (an NFS or cluster
file system), given as absolute paths (a relative path is opened in each worker's own
directory). README "Many logs, big logs" shows how to start a scheduler and workers.

Dask is the optional ``dask`` extra (``pip install -e '.[dask]'`` in a clone); it is imported
only by the functions here that need it, so ``import injurycli.cluster`` costs nothing.
"""

from __future__ import annotations

import os
import threading
from collections import deque
from typing import Any, Callable, Iterator, Sequence

from injurycli.core.errors import InjuryError, MissingDependencyError
from injurycli.files.readers import display_name

DIED = "the worker process scoring this log died"
"""Why a log whose task killed its workers (a crash in a native library) has no scores."""

AHEAD = 16
"""Logs submitted per worker and not yet printed (here, and by ``-j``'s local workers): enough
that a slow log at the head of the order leaves the other workers busy (a record is a few
kilobytes)."""

_ONE_AT_A_TIME = threading.Lock()
"""Tasks of one worker process run one after another: scoring is mostly numpy under the GIL, and
what a task changes process-wide (warning filters, a captured stderr) must not reach another."""


def score_files_dask(client: Any, paths: Sequence[str | os.PathLike[str]], **options: Any) -> list[dict[str, Any]]:
    """Score logs on a Dask cluster; the records of scoring them here, in input order.

    Parameters
    ----------
    client : dask.distributed.Client
        Connected to the cluster's scheduler (``Client("tcp://host:8786")``, or a
        ``LocalCluster``'s).
    paths : sequence of str or path, length n
        The logs, as every worker can open them (absolute paths on shared storage).
    **options
        Keywords of :func:`injurycli.api.score_file` (``schema``, ``aggregate``, ``hic``,
        ``filter``, ``extra``, ``risk``, ``rating``, ``guard``, ``require_all``,
        ``allow_coarse``); a schema is best a bundled name, YAML text or a
        :class:`~injurycli.files.schema.Schema` (a schema *file* must be on shared storage too).

    Returns
    -------
    list of dict, length n
        For each log in order: ``score_file(path, **options).to_dict()``; for a log that
        could not be scored ``{"file": path, "error": message}``, the message that
        :func:`~injurycli.api.score_file` raises; for a log whose task killed its workers
        ``{"file": path, "error": "... died"}``. No log costs another its record.

    Examples
    --------
    On a cluster (``dask scheduler`` and ``dask worker`` running, README "Many logs, big logs")::

        from dask.distributed import Client

        with Client("tcp://scheduler:8786") as client:
            records = score_files_dask(client, ["/shared/runs/a.h5", "/shared/runs/b.h5"])
        # [{"file": "/shared/runs/a.h5", "aggregate": {...}, ...},
        #  {"file": "/shared/runs/b.h5", "error": "/shared/runs/b.h5: no such file"}]
    """
    return list(in_order(client, score_record, [str(p) for p in paths], options, died=_died))


def _died(path: str) -> dict[str, Any]:
    return {"file": display_name(path), "error": DIED}


def score_record(path: str, options: dict[str, Any]) -> dict[str, Any]:
    """One log's record as :func:`score_files_dask` gives it (runs on a worker)."""
    from injurycli.api import score_file

    try:
        return score_file(path, **options).to_dict()
    except InjuryError as exc:
        return {"file": display_name(path), "error": str(exc)}


def connect(address: str) -> Any:
    """A ``dask.distributed.Client`` of the scheduler at ``address`` (``tcp://host:8786``).

    Raises
    ------
    InjuryError
        Dask is not installed, or no scheduler answers there within Dask's connect
        timeout (``distributed.comm.timeouts.connect``, 30 s unless configured).
    """
    try:
        from distributed import Client
    except ImportError:
        raise MissingDependencyError("distributed", "dask", "--dask") from None
    try:
        return Client(address, set_as_default=False)
    except (OSError, TimeoutError, ValueError, TypeError) as exc:
        raise InjuryError(f"cannot connect to the Dask scheduler at {address}: {exc}", key="--dask") from None


def _one_at_a_time(task: Callable[..., Any], *args: Any) -> Any:
    with _ONE_AT_A_TIME:
        return task(*args)


def in_order(client: Any, task: Callable[..., Any], items: Sequence[str], *args: Any,
             died: Callable[[str], Any], ahead: int | None = None) -> Iterator[Any]:
    """``task(item, *args)`` for each item, computed on the cluster, yielded in input order.

    Parameters
    ----------
    client : dask.distributed.Client
    task : callable
        Importable on the workers (a module-level function of an installed package); it must
        not raise for an item's sake. A worker process runs one such task at a time.
    items : sequence of str
        One task each, every one run even if equal to another (no caching by value).
    died : callable ``item -> result``
        The result for an item whose task killed its workers (``distributed.KilledWorker``).
    ahead : int, optional
        Tasks submitted and not yet yielded, at most (default: :data:`AHEAD` per worker
        thread), so that a long batch neither waits nor floods the scheduler.
    """
    from distributed import KilledWorker

    if ahead is None:
        ahead = AHEAD * max(1, sum(client.nthreads().values()))
    pending: deque[tuple[str, Any]] = deque()

    def result(item: str, future: Any) -> Any:
        try:
            return future.result()
        except KilledWorker:
            return died(item)
        finally:
            future.release()

    try:
        for item in items:
            pending.append((item, client.submit(_one_at_a_time, task, item, *args, pure=False)))
            if len(pending) >= ahead:
                yield result(*pending.popleft())
        while pending:
            yield result(*pending.popleft())
    finally:
        client.cancel([future for _, future in pending])  # interrupted: nothing left running for us
