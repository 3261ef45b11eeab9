"""Score a log longer than the memory budget in chunks read from its file (docs/streaming.md).

A log is read through a :class:`~injurycli.files.chunks.ChunkSource`, in three passes:

1. the time channel alone, checked chunk by chunk (sample indices and times in messages are
   the log's) and summarised (:class:`~injurycli.core.stream.TimeScan`);
2. what needs the time's length and ends first: whether each window is a whole number of
   uniform steps, the first step too long for each window (:class:`~injurycli.core.stream.LagScan`),
   in the same pass where the ends can be read first (a source with ``rows``: HDF5), else
   over the time channel again;
3. every mapped channel, a block of rows at a time, read as stored (a thread reads the next
   block meanwhile): each block is assembled, checked and converted exactly as a whole log is
   (:func:`~injurycli.files.assemble.assemble` with ``chunk=``; the checks convert a float32
   channel in the pass that judges it), and scored by :func:`~injurycli.core.stream.score_chunks`.

Before pass 3 the layout (dtype, shape, length) of every mapped channel is checked from the
source's metadata, with the messages a whole log gets. The report equals the in-memory
one bit for bit; only the channels the schema maps are read.
"""

from __future__ import annotations

from dataclasses import field
from typing import TYPE_CHECKING, Any, Iterator, Mapping

import numpy as np

from injurycli.core import jit
from injurycli.core.records import record
from injurycli.core.character import Character, CharacterCheck
from injurycli.core.checks import at, check_layout, check_time_layout
from injurycli.core.errors import InjuryError, InputArrayError, LogError
from injurycli.core.report import Report
from injurycli.files.assemble import (VECTOR, _columns, assemble, character_check, check_components,
                                      time_prelude)
from injurycli.files.chunks import ChunkSource, Layout
from injurycli.files.logcheck import Steps, step_limit
from injurycli.files.readers import LogData
from injurycli.files.schema import Channel, Schema

if TYPE_CHECKING:  # pragma: no cover - the chunked scorer is imported when a log is streamed
    from injurycli.core.stream import TimeSummary

DEFAULT_MEMORY_BUDGET = 256 * 2 ** 20
"""Bytes a log may take in memory before it is scored in chunks (256 MiB; docs/streaming.md)."""

IN_MEMORY_FACTOR = 4
"""A log scored whole holds about this many float64 copies of its mapped channels at once."""

CHUNK_FACTOR = 16
"""Bytes per mapped value of a chunk, per float64: the block as read, its checked and converted
copies, the seventeen signals and the scans' buffers."""

MAX_ROWS = 1 << 18
"""Samples per chunk at most (more buys no speed)."""


class BlockArrays(Mapping[str, np.ndarray]):
    """A block of a source's channels as a log's ``arrays``: every channel of the source is
    ``in`` it (for the assembly's look-ups and messages), the block's are read."""

    def __init__(self, source: ChunkSource, layouts: dict[str, Layout | None],
                 block: Mapping[str, np.ndarray]) -> None:
        self._source, self._layouts, self._block = source, layouts, block

    def layout(self, name: str) -> Layout | None:
        if name not in self._layouts:
            self._layouts[name] = self._source.layout(name)
        return self._layouts[name]

    def __contains__(self, name: object) -> bool:
        return isinstance(name, str) and self.layout(name) is not None

    def __getitem__(self, name: str) -> np.ndarray:
        return self._block[name]

    def __iter__(self) -> Iterator[str]:
        return iter(self._source.names())

    def __len__(self) -> int:
        return len(self._source.names())


def block_log(source: ChunkSource, layouts: dict[str, Layout | None],
              block: Mapping[str, np.ndarray] | None = None) -> LogData:
    """A :class:`~injurycli.files.readers.LogData` of one block (none: names and attributes only)."""
    return LogData(source.file, source.format, BlockArrays(source, layouts, block or {}), source.attrs)


def _channels(schema: Schema, log: LogData) -> list[tuple[Channel, tuple[str, ...], int | None]]:
    """Every channel the assembly reads, in its order: (channel, components, width to check)."""
    out: list[tuple[Channel, tuple[str, ...], int | None]] = []
    for role in schema.segments:
        acc = schema.segment_channel(role, "acceleration")
        out.append((acc, VECTOR, 3))
        out.append((schema.segment_channel(role, "orientation"), tuple(schema.quaternion), 4))
        if not _present(log, acc, VECTOR):  # read only to tell an absent role from a broken one
            out.append((schema.segment_channel(role, "angular_velocity"), VECTOR, None))
    for role in schema.joints:
        for kind in ("force_on_parent", "force_on_child"):
            out.append((schema.joint_channel(role, kind), VECTOR, 3))
        axis = schema.axis_channel(role)
        if axis is not None:
            out.append((axis, VECTOR, 3))
    return out


def _present(log: LogData, channel: Channel, components: tuple[str, ...]) -> list[str]:
    return [c for c in _columns(log, channel, components) if c in log.arrays]


def read_names(schema: Schema, log: LogData) -> list[str]:
    """The log names a scoring of ``log`` reads (the time channel first)."""
    names = [schema.channels["time"]]
    for channel, components, _ in _channels(schema, log):
        names += _present(log, channel, components)
    return list(dict.fromkeys(n for n in names if isinstance(n, str)))


def samples(log: LogData, schema: Schema) -> int:
    """The number of samples of a log (its time channel's length; 0 if it has none)."""
    layout = log.arrays.layout(schema.channels["time"])  # type: ignore[attr-defined]
    return int(layout[1][0]) if layout is not None and layout[1] else 0


def row_bytes(log: LogData, schema: Schema) -> int:
    """Bytes of one sample of the channels read, as float64."""
    total = 0
    for name in read_names(schema, log):
        shape = log.arrays.layout(name)[1]  # type: ignore[attr-defined]
        total += 8 * int(np.prod(shape[1:], dtype=np.int64))
    return total


def fits(log: LogData, schema: Schema, budget: int | None, *, size: int | None = None) -> bool:
    """Whether a log is scored in memory: about :data:`IN_MEMORY_FACTOR` float64 copies of
    its mapped channels fit ``budget`` bytes (None: no budget), or it has fewer than two samples.

    ``size`` is the file's, in bytes, if known: a file whose every byte could be a value of
    its own fits without a look at its channels.
    """
    if budget is None or (size is not None and size * 8 * IN_MEMORY_FACTOR <= budget):
        return True
    n = samples(log, schema)
    return n < 2 or n * row_bytes(log, schema) * IN_MEMORY_FACTOR <= budget


def chunk_rows(log: LogData, schema: Schema, budget: int) -> int:
    """Samples per chunk for a ``budget`` of bytes (at least 1, at most :data:`MAX_ROWS`)."""
    per_row = row_bytes(log, schema) * CHUNK_FACTOR
    return int(min(MAX_ROWS, max(1, budget // max(per_row, 1))))


def check_layouts(log: LogData, schema: Schema, n: int) -> None:
    """Each mapped channel's dtype and shape, from its layout alone, as a whole log's are checked."""
    check = character_check(schema, schema.channels["time"])  # type: ignore[arg-type]
    layout = log.arrays.layout  # type: ignore[attr-defined]
    try:
        check_time_layout(*layout(schema.channels["time"]), check.name("time"))
        for channel, components, width in _channels(schema, log):
            columns = _present(log, channel, components)
            if not columns or width is None:
                continue
            name = channel if isinstance(channel, str) else ", ".join(channel)
            found = [layout(c) for c in columns]
            if columns == [channel]:
                dtype, shape = found[0]
            else:
                check_components(log, channel, tuple(columns), [s for _, s in found])
                dtype, shape = np.result_type(*(d for d, _ in found)), (found[0][1][0], len(columns))
            check_layout(dtype, shape, width, n, name)
    except InputArrayError as exc:
        raise LogError(exc.message, file=log.file, key=exc.key) from None


@record
class Streamed:
    """A log scored in chunks: the report, and what the log check reads of its time.

    Attributes
    ----------
    report : Report
    steps : Steps
        For :func:`~injurycli.files.logcheck.check_sampling`.
    summary : TimeSummary
    time_channel : str
    absent : list of str
        Roles the schema maps that the log lacks.
    """

    report: Report
    steps: Steps
    summary: TimeSummary
    time_channel: str
    absent: list[str] = field(default_factory=list)


class _Reader:
    """The passes over one source: time alone, then every channel read, as checked characters."""

    def __init__(self, source: ChunkSource, schema: Schema, rows: int) -> None:
        self.source, self.schema, self.rows = source, schema, rows
        self.layouts: dict[str, Layout | None] = {}
        self.head = block_log(source, self.layouts)
        # the time channel alone is read in blocks as large as a chunk of every channel (at most
        # MAX_ROWS), where a source reads channels apart (a CSV block is every column of its rows)
        self.time_rows = min(MAX_ROWS, rows * max(1, row_bytes(self.head, schema) // 8)) if source.columns_apart \
            else rows
        self.time_channel = time_prelude(self.head, schema)
        self.check: CharacterCheck = character_check(schema, self.time_channel)

    def _time(self, block: Mapping[str, np.ndarray], before: float | None) -> np.ndarray:
        """A block's checked time, s (``before``: the previous block's last, in the log's unit)."""
        raw = block[self.time_channel]
        try:
            return self.check.time(raw, before)
        except InputArrayError as exc:
            raise LogError(exc.message, file=self.source.file, key=exc.key) from None

    def times(self) -> Iterator[np.ndarray]:
        """The checked time (s), chunk by chunk."""
        before, self.check.offset = -np.inf, 0
        for block in self.source.blocks([self.time_channel], self.time_rows):
            yield self._time(block, before)
            before = float(np.asarray(block[self.time_channel][-1], dtype=float))
            self.check.offset += len(block[self.time_channel])

    def ends(self) -> tuple[int, np.float64, np.float64] | None:
        """The log's length and its first and last checked times (s), read apart before the passes
        over the time channel, from a source that reads rows (an HDF5 log); None from another, or
        if either fails its check (the pass over the time then says how, where it falls)."""
        rows, layout = getattr(self.source, "rows", None), self.head.arrays.layout(self.time_channel)  # type: ignore[attr-defined]
        if rows is None or layout is None or len(layout[1]) != 1 or layout[1][0] < 2:
            return None
        n, offset = int(layout[1][0]), self.check.offset
        try:
            first, last = (self.check.time(rows([self.time_channel], i, i + 1)[self.time_channel], -np.inf)[0]
                           for i in (0, n - 1))
        except Exception:  # noqa: BLE001 - whatever it is, the passes find it and say so as a whole log's check does
            return None
        finally:
            self.check.offset = offset
        return (n, first, last) if last > first else None  # (else not increasing: the pass says where)

    def counts(self, before: list[float], upto: list[float], n: int) -> tuple[list[int], list[int]]:
        """For each time (s), the number of samples before it, and at or before it, of the ``n``:
        by bisection of the checked time read a sample at a time from a source with ``rows``
        (an HDF5 log: some 50 samples a time, not the whole channel), else in one pass."""
        rows = getattr(self.source, "rows", None)
        if rows is not None:
            return self._bisect(rows, before, n, right=False), self._bisect(rows, upto, n, right=True)
        left, right = np.zeros(len(before), dtype=np.int64), np.zeros(len(upto), dtype=np.int64)
        x, y = np.asarray(before, dtype=float), np.asarray(upto, dtype=float)
        for t in self.times():
            left += np.searchsorted(t, x, side="left")
            right += np.searchsorted(t, y, side="right")
        return left.tolist(), right.tolist()

    def _bisect(self, rows: Any, times: list[float], n: int, *, right: bool) -> list[int]:
        """``numpy.searchsorted(t, times, side)`` over the log's checked time ``t`` (n,), strictly
        increasing, each sample read and checked as its block's is (the checks are sample by sample)."""
        seen: dict[int, np.float64] = {}
        offset = self.check.offset

        def t(i: int) -> np.float64:
            if i not in seen:
                self.check.offset = i
                seen[i] = self._time(rows([self.time_channel], i, i + 1), -np.inf)[0]
            return seen[i]

        out = []
        for x in np.asarray(times, dtype=float):
            lo, hi = 0, n
            while lo < hi:  # the first sample not before x (right: not at or before it)
                mid = (lo + hi) // 2
                if t(mid) < x or (right and t(mid) == x):
                    lo = mid + 1
                else:
                    hi = mid
            out.append(lo)
        self.check.offset = offset
        return out

    def stretches(self, spans: list[tuple[int, int]]) -> list[dict[str, np.ndarray]]:
        """Samples ``[start, stop)`` of every channel read, for each span: through the
        source's ``rows`` if it has one, else in one pass over its blocks."""
        names = read_names(self.schema, self.head)
        rows = getattr(self.source, "rows", None)
        if rows is not None:
            return [rows(names, a, b) for a, b in spans]
        parts: list[list[dict[str, np.ndarray]]] = [[] for _ in spans]
        done = 0
        for block in self.source.blocks(names, self.rows):
            size = len(block[self.time_channel])
            for part, (a, b) in zip(parts, spans):
                if a < done + size and b > done:
                    part.append({n: v[max(0, a - done):b - done].copy() for n, v in block.items()})
            done += size
            if done >= max(b for _, b in spans):
                break
        return [{n: np.concatenate([p[n] for p in part]) for n in names} for part in parts]

    def support(self, summary: TimeSummary, measure: Any) -> Any:
        """The guard's :data:`~injurycli.core.stream.Support`: each measure's signal read again
        around its peak window (a sample beyond each end), assembled as a chunk is."""
        def around(windows: Mapping[str, tuple[float, float]]) -> dict[str, tuple[np.ndarray, np.ndarray]]:
            if not windows:
                return {}
            margin = {mid: 1e-6 * max(t1 - t0, 1e-9) for mid, (t0, t1) in windows.items()}
            lo, hi = self.counts([t0 - margin[mid] for mid, (t0, _) in windows.items()],
                                 [t1 + margin[mid] for mid, (_, t1) in windows.items()], summary.n)
            spans = [(max(0, a - 1), min(summary.n, b + 1)) for a, b in zip(lo, hi)]
            out = {}
            for mid, (start, _), block in zip(windows, spans, self.stretches(spans)):
                self.check.offset = start
                t = self._time(block, -np.inf)
                data = assemble(block_log(self.source, self.layouts, block), self.schema, chunk=(t, start))
                out[mid] = (t, measure(mid).signal(data.character))
            return out
        return around

    def characters(self, first: list[Any], warnings: list[str]) -> Iterator[Character]:
        """The checked character, chunk by chunk; the roles the log lacks put in ``first`` from the
        first chunk's assembly, and its warnings (about them) added to ``warnings``."""
        names = read_names(self.schema, self.head)
        before, offset = -np.inf, 0
        from injurycli.core.stream import read_ahead

        release = getattr(self.source, "release", None)
        for block in read_ahead(self.source.blocks(names, self.rows), depth=1):  # the next read meanwhile
            self.check.offset = offset
            t = self._time(block, before)
            data = assemble(block_log(self.source, self.layouts, block), self.schema, chunk=(t, offset))
            if not first:
                first.append(data.absent)
                warnings.extend(data.warnings)
            yield data.character
            del data  # (not held while the next block is checked)
            before = float(np.asarray(block[self.time_channel][-1], dtype=float))
            offset += t.size
            if release is not None:  # its chunk is scored: what was read for it may be read into again
                release(block)


def stream_score(source: ChunkSource, schema: Schema, *, rows: int, hic: str = "standard",
                 filter: str | None = None, aggregate: str = "mean", extra: tuple[str, ...] = (),
                 guard: bool | None = None, require_all: bool = False, warnings: list[str] | None = None) -> Streamed:
    """Score a log from its source in chunks of ``rows`` samples.

    Parameters are those of :func:`~injurycli.core.scoring.score_character` (the criteria are
    the schema's); ``warnings`` come first in the report.

    Raises
    ------
    InjuryError
        As scoring the whole log would (a :class:`~injurycli.core.errors.LogError` naming the
        file, the channel and the log's sample index and time), or for what is not streamed
        (:func:`~injurycli.core.stream.streamed_table`).
    """
    from injurycli.core import catalogue
    from injurycli.core.scoring import check_window_lengths
    from injurycli.core.stream import LagScan, TimeScan, TimeSummary, score_chunks, streamed_table

    reader = _Reader(source, schema, rows)
    table = streamed_table(schema.criteria, hic=hic, filter=filter, aggregate=aggregate, extra=extra)
    windows = sorted({c.window for c in table})
    limits = [step_limit(w) for w in windows]
    ends = reader.ends()  # with them, the lags are found in the first pass over the time
    early = None if ends is None else LagScan(TimeSummary(n=ends[0], t0=ends[1], end=ends[2]), windows, limits)
    scan = TimeScan()
    for t in reader.times():
        scan.push(t)
        if early is not None:
            early.push(t)
    summary = scan.summary
    if summary.n < 2:  # the whole log's check says so
        reader._time({reader.time_channel: np.concatenate(list(reader.times()))}, None)
    check_layouts(reader.head, schema, summary.n)
    lags = early if ends == (summary.n, summary.t0, summary.end) else None
    if lags is None:  # a second pass, with the ends the first found
        lags = LagScan(summary, windows, limits)
        for t in reader.times():
            lags.push(t)
    lags.finish(summary)
    check_window_lengths(schema.criteria, summary.duration, lambda: median_step(reader, summary))
    first: list[Any] = []
    notes = list(warnings or [])
    with jit.parts(summary.n / rows):  # each chunk's kernels compiled as the whole log's would be
        report = score_chunks(reader.characters(first, notes), table, summary, hic=hic,  # type: ignore[arg-type]
                              aggregate=aggregate, require_all=require_all, file=source.file, schema=schema.name,
                              warnings=notes, guard=guard, support=reader.support(summary, catalogue.get))
    return Streamed(report, summary_steps(summary), summary, reader.time_channel, first[0])


def median_step(reader: _Reader, summary: TimeSummary) -> float:
    """The median step (s) for the criteria's windows: read whole only if a window is shorter
    than the longest step (else no window can be shorter than the median, and the longest
    step decides the same)."""
    from injurycli.core.scoring import set_windows
    from injurycli.core.window import WINDOW_RTOL

    if all(w >= summary.max_step * (1 - WINDOW_RTOL) for _, w in set_windows(reader.schema.criteria)):
        return float(summary.max_step)
    return float(np.median(np.diff(np.concatenate(list(reader.times())))))


def summary_steps(summary: TimeSummary) -> Steps:
    """The log check's :class:`~injurycli.files.logcheck.Steps` from a streamed log's time summary."""
    def first_above(limit: float) -> tuple[int, float]:
        found = summary.first_above[limit]
        assert found is not None
        return found[0], float(found[2])

    def where(sample: int) -> str:
        t = summary.max_time if sample == summary.at + 1 else next(
            f[1] for f in summary.first_above.values() if f is not None and f[0] + 1 == sample)
        return at(np.array([t]), 0, sample)

    return Steps(float(summary.max_step), summary.at, first_above, where)


__all__ = ["DEFAULT_MEMORY_BUDGET", "Streamed", "chunk_rows", "fits", "stream_score"]
