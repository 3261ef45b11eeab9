"""Score B rollouts of one character at once: the same reports as B calls of score_arrays.

Controller optimisation and reinforcement learning score many rollouts of equal
length. :func:`score_batch` scores them a few at a time (:data:`CHUNK_SAMPLES`),
with the scorer's own checks, signals and reductions, each chunk from its inputs
to its reports while its arrays are still in the processor's cache; what depends
only on the shared times (the uniform-step test of each window) is worked out
once for the batch (:class:`~injurycli.core.window.TimeGrid`). The chunks are
shared among threads, one per core by default: the compiled kernels, where most
of the time goes, release the GIL.

What it can save is bounded: all the rest of a rollout's cost is arithmetic on
its own samples, done once per sample here as in
:func:`~injurycli.core.scoring.score_arrays`; its floor is one pass over the
inputs (``bench/bench_loop.py`` prints both).
"""

from __future__ import annotations

import threading
from typing import TYPE_CHECKING, Any, Callable, Iterable, Iterator, Mapping

import numpy as np

from injurycli.core import catalogue, jit
from injurycli.core.cpus import cores
from injurycli.core.catalogue import Measure
from injurycli.core.character import Character
from injurycli.core.criteria import Criterion, apply_overrides, with_filter
from injurycli.core.errors import InjuryError, InputArrayError
from injurycli.core.inputs import AccelerationKind, Joint, QuaternionOrder, Segment, as_joint, as_segment
from injurycli.core.reasons import DISABLED
from injurycli.core.reduction import HIC, WINDOW_AVERAGE, HicMode, Options
from injurycli.core.report import MeasureResult, Report
from injurycli.core.scoring import (build_report, character_arrays, check_options, empty_result,
                                    fill_result, guard_result, one_sided_notes, one_sided_warnings,
                                    require_all_available, score_arrays, short_log_warning)
from injurycli.core.window import TimeGrid, check_time, window_max_rows

if TYPE_CHECKING:  # pragma: no cover - annotations only
    from numpy.typing import ArrayLike

CHUNK_SAMPLES = 1 << 17
"""Rollouts are scored in chunks of about this many samples (at least one rollout, and at
most a thread's share): each call of the checks, signals and reductions on a chunk costs
about 4 ms of Python besides its arithmetic (measured on 4 s rollouts at 3.3 kHz: 17 ms a
rollout scored alone, 14 ms in chunks of 2, 13 ms in chunks of 8 and of 16)."""

_SERIES = ("acceleration", "orientation", "force_on_parent", "force_on_child", "axis_world")


def score_batch(
    time: ArrayLike,
    segments: Mapping[str, Segment | Mapping[str, Any]],
    joints: Mapping[str, Joint | Mapping[str, Any]] | None = None,
    *,
    acceleration: AccelerationKind = "proper",
    gravity: ArrayLike = (0.0, 0.0, -9.80665),
    quaternion: QuaternionOrder = "wxyz",
    criteria: Mapping[str, Mapping[str, Any]] | None = None,
    hic: HicMode = "standard",
    filter: str | None = None,
    aggregate: str = "mean",
    require_all: bool = False,
    threads: int | None = None,
) -> list[Report]:
    """Score B rollouts of equal length of one character.

    Parameters
    ----------
    time : (N,) or (B, N) float, s
        The sample times, shared by every rollout, or one row per rollout.
    segments, joints : mapping of role -> Segment or dict
        As for :func:`injurycli.score_arrays`, with a leading axis B on every
        array: accelerations (B, N, 3) m/s², orientations (B, N, 4), forces
        (B, N, 3) N. Masses and axes are the character's, shared.
    acceleration, gravity, quaternion, criteria, hic, filter, aggregate, require_all
        As for :func:`injurycli.score_arrays`.
    threads : int, optional
        How many threads score the rollouts' chunks; default :func:`injurycli.core.cpus.cores`
        (one per core this process may run on). The reports are the same for any number.

    Returns
    -------
    list of Report
        One per rollout, equal to ``score_arrays`` on that rollout.

    Raises
    ------
    InjuryError
        As ``score_arrays`` would for the first rollout with bad input, its
        message prefixed with the rollout's index.

    Examples
    --------
    Two rollouts of a chest, 30 g and 60 g for 10 ms:

    >>> t = np.arange(0, 0.05, 1e-4)
    >>> a = np.zeros((2, t.size, 3)); a[0, 100:201, 2] = 30 * 9.80665; a[1, 100:201, 2] = 60 * 9.80665
    >>> [round(r.measures["D_C"].value, 9) for r in score_batch(t, {"chest": {"acceleration": a}})]
    [0.5, 1.0]
    """
    check_options(aggregate, hic)
    t = np.asarray(time, dtype=float)
    batch = _batch_size(segments, joints or {})
    options = dict(acceleration=acceleration, gravity=gravity, quaternion=quaternion,
                   criteria=criteria, hic=hic, filter=filter, aggregate=aggregate)
    table = with_filter(apply_overrides(criteria), filter)
    if t.ndim == 2 or any(c.filter is not None for c in table if c.enabled):
        # Own times per rollout (or filters, which depend on each rollout's sampling): one by one.
        return [_one(b, t[b] if t.ndim == 2 else t, segments, joints or {}, options, require_all)
                for b in range(batch)]
    t = check_time(t)
    grid = TimeGrid(t)
    for c in table:  # what the windows read of the shared times, found once before any thread reads it
        grid.lag(c.window)
    workers = min(batch, cores() if threads is None else max(1, int(threads)))
    chunk = max(1, min(CHUNK_SAMPLES // max(1, t.size), -(-batch // workers)))  # every thread a chunk
    # The reductions' compiled kernels weigh every rollout's measures, too.
    reduce = Options(hic=hic, grid=grid, size=batch * t.size * len(table))  # type: ignore[arg-type]

    def score(part: range) -> list[Report]:
        with jit.parts(batch / len(part)):  # the checks' and signals' kernels chosen as for all rollouts
            try:
                character = _rows_character(t, part, segments, joints or {}, acceleration, gravity, quaternion)
            except InjuryError:  # find the rollout and say what score_arrays would say about it
                for b in part:
                    _one(b, t, segments, joints or {}, options, require_all)
                raise
            signals = _signals(character, len(part), table)
        return _score_rows(character, signals, len(part), table, reduce, aggregate)

    parts = [range(lo, min(batch, lo + chunk)) for lo in range(0, batch, chunk)]
    reports = [r for found in _in_threads(score, parts, workers) for r in found]
    if require_all:
        for b, r in enumerate(reports):
            _prefixed(b, require_all_available, r)
    return reports


def _in_threads(fn: Callable[[range], list[Report]], parts: list[range], threads: int
                ) -> Iterator[list[Report]]:
    """``fn`` of each part, in order, run by up to ``threads`` threads; the first part's error
    in order is raised, and the parts not started by then are dropped."""
    count = min(len(parts), threads)
    if count <= 1:
        yield from map(fn, parts)
        return
    pool = _pool(count)
    futures = [pool.submit(fn, p) for p in parts]
    try:
        for f in futures:
            yield f.result()
    finally:
        for f in futures:
            f.cancel()


_pools: dict[int, Any] = {}
_pools_lock = threading.Lock()


def _pool(count: int) -> Any:
    """A pool of ``count`` threads kept for the next batches: their work arrays
    (:mod:`~injurycli.core.workspace`) stay mapped, as the calling thread's do."""
    with _pools_lock:
        if count not in _pools:
            from concurrent.futures import ThreadPoolExecutor

            _pools[count] = ThreadPoolExecutor(count, thread_name_prefix="injurycli-batch")
        return _pools[count]


def _batch_size(segments: Mapping[str, Any], joints: Mapping[str, Any]) -> int:
    sizes = set()
    for group, convert in ((segments, as_segment), (joints, as_joint)):
        for item in group.values():
            for k, v in vars(convert(item)).items():
                if k in _SERIES and v is not None:
                    sizes.add(np.shape(v)[0] if np.ndim(v) == 3 else -1)
    if len(sizes) != 1 or -1 in sizes:
        raise InputArrayError("every array needs the shape (B, N, k) with one batch size B, "
                              f"found {sorted(sizes)}", key="batch")
    return sizes.pop()


def _row(group: Mapping[str, Any], index: Any, convert: Any) -> dict[str, Any]:
    """Each role's inputs with every series indexed by ``index`` (constants kept)."""
    out = {}
    for role, item in group.items():
        d = {k: v for k, v in vars(convert(item)).items() if v is not None}
        out[role] = {k: (np.asarray(v)[index] if k in _SERIES else v) for k, v in d.items()}
    return out


def _prefixed(b: int, fn: Any, *args: Any, **kw: Any) -> Any:
    try:
        return fn(*args, **kw)
    except InjuryError as exc:
        exc.key = f"rollout {b}: {exc.key}" if exc.key else f"rollout {b}"
        raise


def _one(b: int, t: np.ndarray, segments: Mapping[str, Any], joints: Mapping[str, Any],
         options: dict[str, Any], require_all: bool) -> Report:
    return _prefixed(b, score_arrays, t, _row(segments, b, as_segment), _row(joints, b, as_joint),
                     require_all=require_all, **options)


def _rows_character(t: np.ndarray, rows: range, segments: Mapping[str, Any], joints: Mapping[str, Any],
                    acceleration: str, gravity: ArrayLike, quaternion: str) -> Character:
    """The rollouts ``rows`` as one character of len(rows) * N samples, rollout-major."""
    index = slice(rows.start, rows.stop)
    flat = lambda group, convert: {  # noqa: E731
        role: {k: (v.reshape(-1, v.shape[-1]) if k in _SERIES else v) for k, v in item.items()}
        for role, item in _row(group, index, convert).items()}
    n = len(rows) * t.size
    # The checks see a stand-in time axis; an error in them is re-raised per rollout with its times.
    character = character_arrays(np.arange(n, dtype=float), flat(segments, as_segment),
                                 flat(joints, as_joint), acceleration=acceleration,  # type: ignore[arg-type]
                                 gravity=gravity, quaternion=quaternion)  # type: ignore[arg-type]
    character.time = t
    return character


def _signals(character: Character, rows: int, table: Iterable[Criterion]) -> dict[str, np.ndarray]:
    """Each available measure's signal of the ``rows`` rollouts of ``character``, (rows, N)."""
    n = character.time.size
    return {c.id: measure.signal(character).reshape(rows, n) for c in table
            if c.enabled and (measure := catalogue.get(c.id)).needs.missing(character) is None}


def _score_rows(character: Character, signals: Mapping[str, np.ndarray], rows: int,
                table: Iterable[Criterion], options: Options, aggregate: str) -> list[Report]:
    """The reports of a chunk of rollouts (``character``) from their signals."""
    t = character.time
    table = tuple(table)
    results: list[dict[str, MeasureResult]] = [{} for _ in range(rows)]
    warnings: list[list[str]] = [[] for _ in range(rows)]
    for c in table:
        measure = catalogue.get(c.id)
        why = DISABLED if not c.enabled else measure.needs.missing(character)
        if why is not None:
            for b in range(rows):
                results[b][c.id] = empty_result(c, measure.reduction)
                results[b][c.id].why = why
            continue
        v = signals[c.id]
        peaks, spans, short = _reduce_rows(measure, c, t, v, options)
        notes = one_sided_notes(character, measure)
        for b in range(rows):
            r = empty_result(c, measure.reduction)
            fill_result(r, c, float(peaks[b]), spans[b])
            r.remarks = list(notes)
            results[b][c.id] = r
            if short[b]:
                warnings[b].append(short_log_warning(c, float(t[-1] - t[0])))
            guard_result(r, c, t, v[b], options, warnings[b])
    assumed = one_sided_warnings(character)
    return [build_report(results[b], table, aggregate, warnings[b] + assumed) for b in range(rows)]


def _reduce_rows(measure: Measure, c: Criterion, t: np.ndarray, v: np.ndarray, options: Options
                 ) -> tuple[list[float], list[tuple[float, float]], list[bool]]:
    """Each rollout's peak (in the measure's unit), its window and whether the log is short.

    The windowed average and the fixed HIC take all rows in one pass; any other
    reduction (the standard HIC, whose exact search prunes per signal) runs per row.
    """
    rows = v.shape[0]
    if measure.reduction is WINDOW_AVERAGE or (measure.reduction is HIC and options.hic == "fixed"):
        average, t0, short = window_max_rows(t, v, c.window, options.grid, options.size)
        # Python floats, as the single-log path computes the fixed form's power.
        peaks = [c.window * float(a) ** 2.5 if measure.reduction is HIC else float(a) for a in average]
        return peaks, [(s, s + c.window) for s in t0], [short] * rows
    found = [measure.reduction(t, v[b], c.window, options) for b in range(rows)]
    return [p.value for p in found], [(p.t0, p.t1) for p in found], [p.short for p in found]