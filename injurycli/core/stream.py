"""Scoring a log chunk by chunk, equal to scoring it whole bit for bit (docs/streaming.md).

A log beyond the memory budget arrives as consecutive chunks of its checked character
(:class:`~injurycli.core.character.Character` of samples ``[k, k + rows)``). Each measure's
signal is computed per chunk (the signals are sample by sample) and fed to a scan that
keeps only the samples a window still needs:

- :class:`WindowScan` is :func:`~injurycli.core.window.window_max_rows` over chunks: the
  cumulative integral is continued with ``np.cumsum`` over ``[carry, terms]`` (the same
  sequential sum as over the whole log), and every candidate window is evaluated with
  the same arithmetic on the same numbers once the samples it needs have arrived
  (a window starting at sample i once a sample past ``t_i + w`` has, or the log ended);
- :class:`HicScan` runs :func:`~injurycli.core.hic.hic_search` on each stretch of starts
  whose longest window has arrived, with the log's cumulative integral.

What needs the whole log first comes from the time channel, read before the rest:
its length, first and last samples, steps (:class:`TimeScan`) and whether each window is a
whole number of uniform steps (:class:`LagScan`, :func:`~injurycli.core.window.uniform_lag`).
Ties are settled as the whole-log kernels settle them (the first window). Pure numpy, and
one thread: the next chunk is checked and its signals computed (:func:`read_ahead`) while
this one is scanned.
"""

from __future__ import annotations

import contextvars
import queue
import threading
from dataclasses import dataclass, field
from typing import Any, Callable, Iterable, Iterator, Mapping, Sequence

import numpy as np

from injurycli.core import catalogue
from injurycli.core.character import Character, JointArrays
from injurycli.core.criteria import Criterion, apply_overrides, criteria_table, with_filter
from injurycli.core.errors import InjuryError
from injurycli.core.hic import HicResult, hic_search
from injurycli.core.reduction import HIC, WINDOW_AVERAGE, HicMode, Options, Peak, Reduction
from injurycli.core.report import Report
from injurycli.core.window import (WINDOW_RTOL, WindowMax, continue_integral, cumulative_integral,
                                   end_window_max, integral_to, start_window_max, sums_compiled)
from injurycli.core.workspace import Arena


@dataclass
class TimeSummary:
    """What the scans need to know of a log's whole time channel (s).

    Attributes
    ----------
    n : int
        Samples.
    t0, t1, end : float
        The first, second and last sample times.
    max_step : float
        The longest step, ``t[at + 1] - t[at]`` (the first of equal ones).
    at : int
        Where it is.
    lags : dict of window -> int or None
        :func:`~injurycli.core.window.uniform_lag` of each window.
    first_above : dict of limit -> (int, float, float) or None
        For each step limit asked for, the first step index i with ``t[i + 1] - t[i] > limit``,
        ``t[i + 1]`` and the step.
    max_time : float
        ``t[at + 1]``.
    """

    n: int = 0
    t0: np.float64 = np.float64(0.0)
    t1: np.float64 = np.float64(0.0)
    end: np.float64 = np.float64(0.0)
    max_step: np.float64 = np.float64(-np.inf)
    at: int = 0
    max_time: np.float64 = np.float64(0.0)
    lags: dict[float, int | None] = field(default_factory=dict)
    first_above: dict[float, tuple[int, np.float64, np.float64] | None] = field(default_factory=dict)

    @property
    def duration(self) -> float:
        """``t[-1] - t[0]``, s."""
        return float(self.end - self.t0)


class TimeScan:
    """Pass one over the time channel's chunks (checked, s): :class:`TimeSummary` without lags."""

    def __init__(self) -> None:
        self.summary = TimeSummary()
        self._last: np.float64 | None = None

    def push(self, t: np.ndarray) -> None:
        s = self.summary
        if t.size == 0:
            return
        if self._last is None:
            s.t0 = t[0]
            steps = np.diff(t)
            first = 0  # steps[k] is t[k + 1] - t[k]: step index k
        else:
            steps = np.diff(t, prepend=self._last)
            first = s.n - 1
        if s.n == 1:
            s.t1 = t[0]
        elif s.n == 0 and t.size > 1:
            s.t1 = t[1]
        if steps.size:
            k = int(np.argmax(steps))
            if steps[k] > s.max_step:
                s.max_step, s.at = steps[k], first + k
                s.max_time = t[k + 1] if self._last is None else t[k]
        s.n += t.size
        s.end = self._last = t[-1]


class LagScan:
    """Pass two over the time channel: :func:`~injurycli.core.window.uniform_lag` of each
    window and the first step above each limit, over chunks.

    Parameters
    ----------
    summary : TimeSummary
        From :class:`TimeScan`; filled in by :meth:`finish`.
    windows, limits : iterable of float, s
    """

    def __init__(self, summary: TimeSummary, windows: Iterable[float], limits: Iterable[float]) -> None:
        self.summary = summary
        n, span = summary.n, summary.end - summary.t0
        self.lags: dict[float, int | None] = {}
        for w in windows:
            m = int(round(w * (n - 1) / span))
            self.lags[w] = m if 1 <= m <= n - 1 else None
        self.worst = {w: 0.0 for w, m in self.lags.items() if m is not None}
        self.limits: dict[float, tuple[int, np.float64, np.float64] | None] = {limit: None for limit in limits}
        self.keep = max((m for m in self.lags.values() if m is not None), default=1)
        self.tail = np.empty(0)
        self.done = 0  # samples pushed

    def push(self, t: np.ndarray) -> None:
        joined = np.concatenate([self.tail, t])
        base = self.done - self.tail.size  # the log's index of joined[0]
        for w in self.worst:
            m = self.lags[w]
            assert m is not None
            if joined.size > m:
                span = joined[m:] - joined[:-m]
                span -= w
                self.worst[w] = max(self.worst[w], float(np.max(np.abs(span))))
        steps = np.diff(joined)
        for limit, found in self.limits.items():
            if found is None and steps.size:
                above = np.flatnonzero(steps > limit)
                if above.size:
                    k = int(above[0])
                    self.limits[limit] = (base + k, joined[k + 1], steps[k])
        self.done += t.size
        self.tail = joined[-self.keep:].copy()

    def finish(self, summary: TimeSummary | None = None) -> TimeSummary:
        """The lags and first long steps, into ``summary`` (default the one given, whose ``n``,
        ``t0`` and ``end`` the scan used: a summary with the same three)."""
        s = self.summary if summary is None else summary
        s.lags = {w: (None if m is None or self.worst[w] > WINDOW_RTOL * w else m) for w, m in self.lags.items()}
        s.first_above = dict(self.limits)
        return s


BLOCK = 64
"""Candidate windows are bounded, and skipped if none can be the peak, this many at a time
(:meth:`WindowScan._worth`)."""


class _Buffer:
    """The samples a scan still needs: times (N,), B signals (B, N) and the log's cumulative
    integral of each (B, N), from the log's sample ``base`` on."""

    def __init__(self, rows: int) -> None:
        self.t = np.empty(0)
        self.v = np.empty((rows, 0))
        self.c = np.empty((rows, 0))
        self.base = 0

    def push(self, t: np.ndarray, v: Sequence[np.ndarray]) -> int:
        """Append a chunk (times (L,) and B signals (L,)); return the buffer index of its first sample."""
        start, rows = self.t.size, self.c.shape[0]
        size = start + t.size
        tt, vv = np.empty(size), np.empty((rows, size))
        tt[:start], tt[start:] = self.t, t
        vv[:, :start] = self.v
        for r in range(rows):
            vv[r, start:] = v[r]
        if start == 0:  # the log's first chunk: cumulative_integral's arithmetic
            cc = cumulative_integral(tt, vv)
        else:  # the trapezoids from the last sample on, summed on from its integral
            cc = np.empty((rows, size))
            cc[:, :start] = self.c
            continue_integral(tt, vv, cc, start)
        self.t, self.v, self.c = tt, vv, cc
        return start

    def drop(self, keep_from: int) -> None:
        """Forget the samples before buffer index ``keep_from`` (at least two are kept)."""
        keep_from = max(0, min(keep_from, self.t.size - 2))
        if keep_from:
            self.t, self.v, self.c = self.t[keep_from:], self.v[:, keep_from:], self.c[:, keep_from:]
            self.base += keep_from


class WindowScan:
    """:func:`~injurycli.core.window.window_max_rows` of B signals arriving in chunks.

    Candidate windows are evaluated with the whole-log kernel's arithmetic, :data:`BLOCK`
    consecutive ones at a time, and a block is skipped when no window of it can beat the
    best found so far: for a signal >= 0 the cumulative integral (as computed) never
    decreases, so a window's value is at most ``c[hi] - c[lo]`` over the samples around the
    block (with a margin for rounding). A skipped window is never the peak: the peak, the
    first of the largest, beats everything before it.

    Parameters
    ----------
    window : float, s
    summary : TimeSummary
        Of the whole log (lags included).
    rows : int
        B.
    """

    def __init__(self, window: float, summary: TimeSummary, rows: int = 1) -> None:
        self.w, self.s = window, summary
        self.tol = WINDOW_RTOL * window
        self.short = summary.end - summary.t0 < window - self.tol
        self.m = summary.lags.get(window)
        self.buf = _Buffer(rows)
        self.next_start = 0  # the log's index of the first start not yet evaluated
        self.first_end_time = summary.t0 + window - self.tol
        self.start_limit = summary.end + self.tol
        self.best_start, self.start_at = np.full(rows, -np.inf), np.full(rows, np.nan)
        self.best_end, self.end_at = np.full(rows, -np.inf), np.full(rows, np.nan)
        self.bounded = True  # every signal so far >= 0 (then blocks are bounded)
        self.evaluated = 0  # candidate windows evaluated (for the tests: fewer than there are)

    def push(self, t: np.ndarray, v: Sequence[np.ndarray]) -> None:
        """The next chunk: times (L,) s and B signals (L,) (or (B, L))."""
        b = self.buf
        first = b.push(t, v)
        if self.short:
            b.drop(b.t.size)
            return
        if self.bounded and t.size:
            self.bounded = bool(np.min(b.v[:, first:]) >= 0)
        if self.m is not None:
            self._lag_windows(first)
        else:
            self._end_windows(first)
            self._start_windows(final=False)
            keep = np.searchsorted(b.t, b.t[-1] - self.w, side="right") - 1
            b.drop(min(int(keep), self.next_start - b.base))

    def _worth(self, hi: np.ndarray, lo: np.ndarray, best: np.ndarray, count: int) -> np.ndarray | slice:
        """The candidates ``[0, count)`` worth evaluating, in blocks: block p's windows lie within
        samples ``lo[p]..hi[p]`` (buffer indices). A slice if all of them."""
        if self.bounded and np.all(best > -np.inf):
            c = self.buf.c
            reach = c[:, hi] - c[:, lo]  # (B, P): no window of the block integrates more
            reach += 1e-12 * (np.abs(reach) + np.abs(c[:, hi])) + 1e-300  # rounding, generously
            take = ~np.all(reach <= best[:, None], axis=0)  # (not nan: taken)
            if not take.all():
                chosen = np.flatnonzero(np.repeat(take, BLOCK)[:count])
                self.evaluated += chosen.size
                return chosen
        self.evaluated += count
        return slice(0, count)

    @staticmethod
    def _blocks(start: int, stop: int) -> tuple[np.ndarray, np.ndarray]:
        """The first and last index of each block of ``[start, stop)``."""
        first = np.arange(start, stop, BLOCK)
        return first, np.minimum(first + BLOCK, stop) - 1

    @staticmethod
    def _keep(best: np.ndarray, at: np.ndarray, values: np.ndarray, where: np.ndarray) -> None:
        """Each row's first largest of ``values`` (B, M) where it beats ``best``, at ``where`` (M,) s."""
        if values.shape[1] == 0:
            return
        k = np.argmax(values, axis=1)
        top = values[np.arange(values.shape[0]), k]
        better = top > best
        best[better], at[better] = top[better], where[k[better]]

    def _better(self, best: np.ndarray, at: np.ndarray, top: np.ndarray, index: np.ndarray,
                where: np.ndarray, done: int) -> None:
        """Keep a compiled scan's ``top`` (B,) where it beats ``best`` (its windows at ``where``
        (B,) s; ``index`` -1 where every block was skipped), counting ``done`` evaluated."""
        better = (index >= 0) & (top > best)
        best[better], at[better] = top[better], where[better]
        self.evaluated += done

    def _lag_windows(self, first: int) -> None:
        b, m = self.buf, self.m
        assert m is not None
        n = b.t.size
        lo = max(first, m - b.base)  # windows ending at the chunk's samples j >= m
        if lo < n:
            ends, last = self._blocks(lo, n)
            j = self._worth(last, ends - m, self.best_start, n - lo)
            if isinstance(j, slice):
                sums, where = b.c[:, lo:] - b.c[:, lo - m:n - m], b.t[lo - m:n - m]
            else:
                j = j + lo
                sums, where = b.c[:, j] - b.c[:, j - m], b.t[j - m]
            self._keep(self.best_start, self.start_at, sums, where)
        b.drop(n - m)

    def _end_windows(self, first: int) -> None:
        b = self.buf
        n = b.t.size
        lo = max(first, int(np.searchsorted(b.t, self.first_end_time, side="left")))
        if lo >= n:
            return
        if sums_compiled(b.v[:, lo:].size):  # one loop, bounding blocks itself
            top, j, done = end_window_max(b.t, b.v, b.c, lo, n, self.w, self.s.t0, self.best_end, self.bounded)
            self._better(self.best_end, self.end_at, top, j, np.maximum(b.t[j] - self.w, self.s.t0), done)
            return
        ends, last = self._blocks(lo, n)
        reach = np.clip(np.searchsorted(b.t, np.maximum(b.t[ends] - self.w, self.s.t0), side="right") - 1,
                        0, n - 2)  # integral_to's sample before each block's first start
        j = self._worth(last, reach, self.best_end, n - lo)
        j = slice(lo, n) if isinstance(j, slice) else j + lo
        starts_at = np.maximum(b.t[j] - self.w, self.s.t0)
        self._keep(self.best_end, self.end_at, b.c[:, j] - integral_to(b.t, b.v, b.c, starts_at), starts_at)

    def _start_windows(self, final: bool) -> None:
        b = self.buf
        n = b.t.size
        lo = self.next_start - b.base
        starts = b.t[lo:]
        count = int(np.count_nonzero(starts + self.w <= self.start_limit))  # a prefix: t increases
        ends_at = np.minimum(starts[:count] + self.w, self.s.end)
        if not final:
            count = int(np.count_nonzero(ends_at < b.t[-1]))
            ends_at = ends_at[:count]
        if count == 0:
            return
        if sums_compiled(b.v.shape[0] * count):
            top, i, done = start_window_max(b.t, b.v, b.c, lo, count, self.w, self.s.end, self.best_start,
                                            self.bounded)
            self._better(self.best_start, self.start_at, top, i, b.t[i], done)
            self.next_start = b.base + lo + count
            return
        first, last = self._blocks(0, count)
        reach = np.clip(np.searchsorted(b.t, ends_at[last], side="right") - 1, 0, n - 2) + 1
        i = self._worth(reach, first + lo, self.best_start, count)
        self._keep(self.best_start, self.start_at, integral_to(b.t, b.v, b.c, ends_at[i]) - b.c[:, lo:][:, i],
                   starts[i])
        self.next_start = b.base + lo + count

    def result(self) -> list[WindowMax]:
        """Each row's :class:`~injurycli.core.window.WindowMax` over the whole log, once every chunk is in."""
        if self.short:
            average, t0 = self.buf.c[:, -1] / self.w, np.full(self.buf.c.shape[0], self.s.t0)
        else:
            if self.m is None:
                self._start_windows(final=True)
            use_start = self.best_start >= self.best_end
            average = np.where(use_start, self.best_start, self.best_end) / self.w
            t0 = np.where(use_start, self.start_at, self.end_at)
        return [WindowMax(float(a), float(s), float(s + self.w), short=bool(self.short)) for a, s in zip(average, t0)]


class HicScan:
    """The standard-form HIC (:func:`~injurycli.core.hic.hic`) of a resultant arriving in chunks.

    Parameters
    ----------
    window : float, s
        W.
    summary : TimeSummary
    """

    def __init__(self, window: float, summary: TimeSummary) -> None:
        self.w, self.s = window, summary
        self.limit = window * (1.0 + WINDOW_RTOL)
        self.buf = _Buffer(1)
        self.next_start = 0
        self.best: tuple[float, int, int] | None = None
        self.at = (np.float64(0.0), np.float64(0.0))

    def push(self, t: np.ndarray, a: np.ndarray) -> None:
        """The next chunk: times (L,) s and resultant (L,) g."""
        b = self.buf
        b.push(t, a[None, :])
        lo = self.next_start - b.base
        ready = int(np.count_nonzero(b.t[-1] - b.t[lo:] > self.limit))  # starts with a sample beyond W after
        self._search(lo, ready)

    def _search(self, lo: int, owned: int) -> None:
        b = self.buf
        if owned <= 0:
            return
        found = hic_search(b.t[lo:], b.v[0, lo:], b.c[0, lo:], self.w, owned)
        if found is not None and (self.best is None or found[0] > self.best[0]):
            self.best = (found[0], found[1] + lo + b.base, found[2] + lo + b.base)
            self.at = (b.t[lo + found[1]], b.t[lo + found[2]])
        self.next_start += owned
        b.drop(self.next_start - b.base)

    def result(self) -> HicResult:
        b = self.buf
        lo = self.next_start - b.base
        if b.t.size - lo >= 2:
            self._search(lo, b.t.size - lo)
        if self.best is None:
            return HicResult(0.0, float(self.s.t0), float(self.s.t1))
        return HicResult(self.best[0], float(self.at[0]), float(self.at[1]))


class Scans:
    """The reductions of streamed measures: the window averages and fixed-form HICs of one
    window as the rows of one :class:`WindowScan` (their windows' times found once), each
    standard-form HIC a :class:`HicScan`.

    Parameters
    ----------
    measures : iterable of (id, Reduction, window s)
        :data:`~injurycli.core.reduction.WINDOW_AVERAGE` or :data:`~injurycli.core.reduction.HIC`
        (:func:`streamed`).
    options : Options
    summary : TimeSummary
    """

    def __init__(self, measures: Iterable[tuple[str, Reduction, float]], options: Options,
                 summary: TimeSummary) -> None:
        self.hic: dict[str, HicScan] = {}
        self.rows: dict[float, list[str]] = {}
        self.fixed: set[str] = set()
        for mid, reduction, window in measures:
            if reduction is HIC and options.hic == "standard":
                self.hic[mid] = HicScan(window, summary)
            else:
                self.rows.setdefault(window, []).append(mid)
                if reduction is HIC:
                    self.fixed.add(mid)
        self.windows = {w: WindowScan(w, summary, len(ids)) for w, ids in self.rows.items()}
        self.ids = list(self.hic) + [mid for ids in self.rows.values() for mid in ids]

    def push(self, t: np.ndarray, signals: Mapping[str, np.ndarray]) -> None:
        """The next chunk: times (L,) s and each measure's signal (L,)."""
        for mid, scan in self.hic.items():
            scan.push(t, signals[mid])
        for w, ids in self.rows.items():
            self.windows[w].push(t, [signals[mid] for mid in ids])

    def peaks(self) -> dict[str, Peak]:
        """Each measure's peak over the whole log, once every chunk is in."""
        out = {}
        for mid, scan in self.hic.items():
            h = scan.result()
            out[mid] = Peak(h.value, h.t1, h.t2, h.short)
        for w, ids in self.rows.items():
            for mid, r in zip(ids, self.windows[w].result()):
                value = w * r.average ** 2.5 if mid in self.fixed else r.average  # hic_checked's arithmetic
                out[mid] = Peak(value, r.t0, r.t1, r.short)
        return out


def streamed(reduction: Reduction) -> bool:
    """Whether a reduction can be scored over chunks (the built-in two)."""
    return reduction is WINDOW_AVERAGE or reduction is HIC


Support = Callable[[Mapping[str, "tuple[float, float]"]], "dict[str, tuple[np.ndarray, np.ndarray]]"]
"""{measure id: (t0 s, t1 s)} -> {measure id: (times (K,) s, signal (K,))}: each measure's samples
around its peak window ``[t0, t1]``, read again once the peaks are known."""

NOT_STREAMED = ("; a log beyond the memory budget is scored in chunks, which this needs whole "
                "(docs/streaming.md): raise the budget (--memory-budget) to score it in memory")


def streamed_table(criteria: Mapping[str, Mapping[str, Any]] | None, *, hic: str = "standard",
                   filter: str | None = None, aggregate: str = "mean", extra: Iterable[str] = (),
                   keep_signals: bool = False) -> tuple[Criterion, ...]:
    """The criteria in force for a log scored in chunks, as :func:`~injurycli.core.scoring.score_character`
    would use them; an :class:`~injurycli.core.errors.InjuryError` for what is not streamed.

    Not streamed: filtering (``filter="j211"`` or a criterion's ``filter``: zero-phase, it reads
    the whole signal), kept signals, the extra measure sets and any measure whose reduction
    is not the window average or the HIC.
    """
    from injurycli.core.scoring import check_options

    check_options(aggregate, hic)
    for asked, what, key in ((tuple(extra), "the extra measure sets (--crash)", "extra"),
                             (keep_signals, "keeping each measure's signal (report, trace)", "keep_signals")):
        if asked:
            raise InjuryError(f"{what} are not streamed{NOT_STREAMED}", key=key)
    table = with_filter(apply_overrides(criteria, criteria_table()), filter)
    for c in table:
        if not c.enabled:
            continue
        if c.filter is not None:
            raise InjuryError(f"filtering (CFC {c.filter:g}) is not streamed{NOT_STREAMED}, or score it "
                              "unfiltered (--filter none)", key=f"criteria.{c.id}.filter")
        reduction = catalogue.get(c.id).reduction
        if not streamed(reduction):
            raise InjuryError(f"its reduction {reduction.name!r} is not streamed{NOT_STREAMED}",
                              key=f"criteria.{c.id}")
    return table


def read_ahead(items: Iterator[Any], depth: int = 2) -> Iterator[Any]:
    """The items of an iterator, made by a thread up to ``depth`` items ahead of their consumer
    (so that reading and converting the next blocks overlaps the scoring of this one), in a
    copy of the consumer's context (:func:`~injurycli.core.jit.parts` holds there too); an
    exception raised making an item is raised where that item would have been consumed."""
    ready: queue.Queue[tuple[bool, Any]] = queue.Queue(maxsize=depth)
    stop = threading.Event()

    def hand(item: tuple[bool, Any]) -> bool:
        while not stop.is_set():
            try:
                ready.put(item, timeout=0.05)
                return True
            except queue.Full:
                continue
        return False

    def make() -> None:
        try:
            for item in items:
                if not hand((True, item)):
                    return
            hand((False, None))
        except BaseException as exc:  # raised in the consumer
            hand((False, exc))
        finally:
            close = getattr(items, "close", None)
            if close is not None:  # a generator stopped early: its own clean-up, here
                close()

    worker = threading.Thread(target=contextvars.copy_context().run, args=(make,), name="injurycli-read-ahead",
                              daemon=True)
    worker.start()
    try:
        while True:
            more, item = ready.get()
            if not more:
                if item is not None:
                    raise item
                return
            yield item
    finally:
        stop.set()
        worker.join()


def _roles_only(ch: Character) -> Character:
    """What the results read of the first chunk once its signals are scanned (which joints were
    given on one side only), without its samples."""
    none = np.empty((0, 3))
    return Character(ch.time[:0], {}, {role: JointArrays(none, none, j.assumed) for role, j in ch.joints.items()})


def lent(chunks: Iterator[Character], arena: Arena) -> Iterator[Character]:
    """The chunks, each checked (made by ``next``) into arrays lent by ``arena``: valid until the next."""
    while True:
        with arena.chunk():
            chunk = next(chunks, None)
        if chunk is None:
            return
        yield chunk
        del chunk


def score_chunks(chunks: Iterator[Character], table: tuple[Criterion, ...], summary: TimeSummary, *,
                 hic: HicMode = "standard", aggregate: str = "mean", require_all: bool = False,
                 file: str | None = None, schema: str | None = None, warnings: Iterable[str] = (),
                 guard: bool | None = None, support: Support | None = None) -> Report:
    """Score a log arriving as consecutive chunks of its checked character: the report
    :func:`~injurycli.core.scoring.score_character` gives for the whole log, bit for bit.

    Parameters
    ----------
    chunks : iterator of Character
        Samples ``[0, r)``, ``[r, 2r)``, ... of the log, each checked; every chunk has
        the same roles and channels.
    table : tuple of Criterion
        From :func:`streamed_table`.
    summary : TimeSummary
        Of the whole time channel (:class:`TimeScan`, :class:`LagScan` over the windows of ``table``).
    hic, aggregate, require_all, file, schema, warnings, guard
        As for :func:`~injurycli.core.scoring.score_character`; ``warnings`` is read once the
        chunks are consumed (a reader may add its own on the first chunk).
    support : Support, optional
        The samples of each measure's signal around its peak window, for the artefact
        guard (none: the guard is not applied).
    """
    from injurycli.core.scoring import (build_report, guard_result, one_sided_warnings, require_all_available,
                                        settle_result, unscored_result)

    first = next(chunks)
    options = Options(hic=hic, guard=guard)
    measures = {c.id: catalogue.get(c.id) for c in table}
    results = {c.id: unscored_result(first, measures[c.id], c) for c in table}
    scans = Scans([(c.id, measures[c.id].reduction, c.window) for c in table if results[c.id].why is None],
                  options, summary)
    arena = Arena()  # the later chunks' checked arrays, reused: each is done with once its signals are

    def signals(character: Character) -> dict[str, np.ndarray]:
        out = {mid: measures[mid].signal(character) for mid in scans.ids}
        return {mid: v.copy() if arena.holds(v) else v for mid, v in out.items()}  # (a signal that is a view)

    def signed(chunk: Iterator[Character]) -> Iterator[tuple[np.ndarray, dict[str, np.ndarray]]]:
        for character in chunk:
            item = character.time, signals(character)
            del character  # (not held while the next chunk is checked)
            yield item

    scans.push(first.time, signals(first))
    first = _roles_only(first)  # its samples are not kept through the log
    for t, values in read_ahead(signed(lent(chunks, arena)), depth=1):  # the next chunk checked and its
        scans.push(t, values)  # signals computed, in a thread, while this one's are scanned
    peaks = scans.peaks()
    around = {} if support is None or guard is False else support({mid: (p.t0, p.t1) for mid, p in peaks.items()})
    notes = list(warnings)
    for c in table:
        if c.id in peaks:
            settle_result(results[c.id], first, measures[c.id], c, peaks[c.id], summary.duration, notes)
            if c.id in around:
                guard_result(results[c.id], c, *around[c.id], options, notes, rate=(summary.n - 1) / summary.duration)
    notes.extend(one_sided_warnings(first))
    report = build_report(results, table, aggregate, notes, file, schema)
    if require_all:
        require_all_available(report)
    return report
