"""Score a batch of logs in worker processes (``injury-score -j N``), in input order.

Each worker scores one log at a time with the same function as a serial run and
sends back the record, its exit status and what it said on stderr; the parent
prints them in the order the logs were given, so the output of ``-j N`` is that
of ``-j 1``. A worker that dies (a crash in a native library on a hostile file)
costs only its log: that log is tried again alone in a fresh process, and if it
kills that one too it gets an internal-error record (exit status 3); the rest of
the batch goes on in a new pool.
"""

from __future__ import annotations

import contextlib
import io
from collections import deque
from functools import partial
from typing import TYPE_CHECKING, Any, Callable, Iterator, Sequence

from injurycli.cluster import AHEAD, DIED as WORKER_DIED
from injurycli.cli.exits import BUG

if TYPE_CHECKING:  # pragma: no cover - imported when workers start (one log needs none)
    from concurrent.futures import Future, ProcessPoolExecutor

Outcome = tuple[dict[str, Any], int, str]
"""A log's record, its exit status and the text it wrote to stderr."""

DIED = f"{BUG.format(how='')}: {WORKER_DIED}"


def captured(attempt: Callable[[str, Any], tuple[dict[str, Any], int]], source: str, options: Any) -> Outcome:
    """Run ``attempt(source, options)`` with stderr captured; return its record, status and stderr."""
    buffer = io.StringIO()
    with contextlib.redirect_stderr(buffer):
        record, code = attempt(source, options)
    return record, code, buffer.getvalue()


def _warm() -> None:
    """Import the scoring stack here once, and read the measure catalogue and criteria table,
    so that forked workers start with them (each would otherwise do it again)."""
    import h5py  # noqa: F401 - imported for the workers

    import injurycli.api  # noqa: F401
    from injurycli.core import catalogue
    from injurycli.core.criteria import criteria_table

    catalogue.ids()
    criteria_table()


def _worker_start() -> None:
    import signal

    signal.signal(signal.SIGINT, signal.SIG_IGN)  # Ctrl-C is the parent's to handle (exit 130)


def _pool(workers: int) -> ProcessPoolExecutor:
    from concurrent.futures import ProcessPoolExecutor

    return ProcessPoolExecutor(max_workers=workers, mp_context=worker_context(), initializer=_worker_start)


def worker_context() -> Any:
    """The multiprocessing context for workers: fork where there is one (a worker starts in
    milliseconds with the parent's modules already imported)."""
    import multiprocessing

    methods = multiprocessing.get_all_start_methods()
    return multiprocessing.get_context("fork" if "fork" in methods else None)


def outcomes(attempt: Callable[[str, Any], tuple[dict[str, Any], int]], logs: Sequence[str], options: Any,
             jobs: int, *, bug: int) -> Iterator[Outcome]:
    """Each log's :data:`Outcome`, in input order, computed by ``jobs`` worker processes.

    Parameters
    ----------
    attempt : callable ``(source, options) -> (record, status)``
        Picklable (a module-level function); it must not raise for a log's sake.
    logs : sequence of str
        The log paths (not ``-``: standard input stays with the parent).
    jobs : int
        Worker processes, >= 1.
    bug : int
        The exit status of a log whose worker died.
    """
    from concurrent.futures.process import BrokenProcessPool

    _warm()
    start = 0
    while start < len(logs):
        pool = _pool(min(jobs, len(logs) - start))
        try:
            for outcome in _in_order(pool, attempt, logs[start:], options, ahead=AHEAD * jobs):
                start += 1
                yield outcome
            return
        except BrokenProcessPool:
            pass
        finally:
            _stop(pool)
        yield _alone(attempt, logs[start], options, bug=bug)  # the pool broke: this log alone decides
        start += 1


def _in_order(pool: ProcessPoolExecutor, attempt: Callable[[str, Any], tuple[dict[str, Any], int]],
              logs: Sequence[str], options: Any, *, ahead: int) -> Iterator[Outcome]:
    """Outcomes in input order, with at most ``ahead`` logs submitted and not yet yielded."""
    pending: deque[Future[Outcome]] = deque()
    for source in logs:
        pending.append(pool.submit(captured, attempt, source, options))
        if len(pending) >= ahead:
            yield pending.popleft().result()
    while pending:
        yield pending.popleft().result()


def _stop(pool: ProcessPoolExecutor) -> None:
    """End a pool now: pending logs cancelled, workers still busy terminated (after Ctrl-C)."""
    processes = list((getattr(pool, "_processes", None) or {}).values())
    pool.shutdown(wait=False, cancel_futures=True)
    for process in processes:
        if process.is_alive():
            process.terminate()


def _alone(attempt: Callable[[str, Any], tuple[dict[str, Any], int]], source: str, options: Any, *,
           bug: int) -> Outcome:
    from concurrent.futures.process import BrokenProcessPool

    with _pool(1) as pool:
        try:
            return pool.submit(captured, attempt, source, options).result()
        except BrokenProcessPool:
            return _died(source, bug)


def _died(source: str, bug: int) -> Outcome:
    from injurycli.files.readers import display_name

    name = display_name(source)
    return {"file": name, "error": DIED}, bug, f"injury-score: {name}: {DIED}\n"


def dask_outcomes(attempt: Callable[[str, Any], tuple[dict[str, Any], int]], logs: Sequence[str], options: Any,
                  client: Any, *, bug: int) -> Iterator[Outcome]:
    """Each log's :data:`Outcome`, in input order, computed on a Dask cluster (``--dask``).

    As :func:`outcomes`, with the workers of ``client`` (a ``dask.distributed.Client``)
    instead of local processes: each runs ``attempt`` on one log at a time, stderr captured,
    so the output is that of ``-j 1``; a log whose task kills its workers gets an
    internal-error record (status ``bug``). The logs must be where the workers can open them
    (:mod:`injurycli.cluster`).
    """
    from injurycli.cluster import in_order

    return in_order(client, partial(captured, attempt), logs, options, died=lambda source: _died(source, bug))
