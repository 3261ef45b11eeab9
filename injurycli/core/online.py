"""Running window maxima and HIC over samples that arrive one at a time (numpy only).

The offline scorer (:mod:`injurycli.core.window`, :mod:`injurycli.core.hic`)
sees a whole log. Here each character's samples arrive step by step and only
the last window's worth is kept, in a ring buffer. The candidates are the
offline scorer's (docs/model.md §2, §3), each evaluated with the same arithmetic as
soon as no later sample can change it, so that the running maximum equals the
offline result on the log so far:

- a window that *ends* at sample j, ``[max(t_j - w, t_0), t_j]``, is final when
  j arrives;
- a window that *starts* at sample i, ``[t_i, t_i + w]``, is final once a
  sample later than ``t_i + w`` has arrived; until then (when ``t_i + w`` is
  within the length tolerance of the newest sample) it is evaluated anew
  whenever a result is asked for, ending at the newest sample, as the offline
  scorer would;
- a HIC window (i, j) is final when j arrives.

Every array has the batch of characters on axis 0; all characters take one
sample per push (they step together), each with its own time and its own
first sample (a character can start over with :meth:`Ring.restart`).
"""

from __future__ import annotations

import numpy as np

from injurycli.core.errors import InputArrayError
from injurycli.core.window import WINDOW_RTOL


class Ring:
    """The last samples of B characters' M signals, with their cumulative integrals.

    Parameters
    ----------
    batch : int
        B, the number of characters.
    width : int
        M, the number of signals per character.
    capacity : int
        Initial number of samples kept; grows when a window needs more.

    Notes
    -----
    Sample indices are absolute and shared by the batch: the k-th push writes
    index k for every character. ``first[b]`` is the index of character b's
    first sample; ``c`` is the trapezoid integral from that sample, accumulated
    in the order :func:`numpy.cumsum` uses, so it is the offline integral bit
    for bit.
    """

    def __init__(self, batch: int, width: int, capacity: int = 64) -> None:
        self.batch, self.width, self.capacity = batch, width, capacity
        self.t = np.zeros((batch, capacity))
        self.v = np.zeros((batch, capacity, width))
        self.c = np.zeros((batch, capacity, width))
        self.last = -1
        self.first = np.zeros(batch, dtype=np.int64)
        self.t_first = np.zeros(batch)
        self.t_second = np.zeros(batch)
        self.t_last = np.zeros(batch)
        self.v_last = np.zeros((batch, width))
        self.c_last = np.zeros((batch, width))
        self.rows = np.arange(batch)[:, None]
        self.columns = np.arange(width)[None, :]

    def count(self) -> np.ndarray:
        """Samples of each character since its first, (B,) int."""
        return self.last + 1 - self.first

    def restart(self, mask: np.ndarray) -> None:
        """Start the characters in ``mask`` (B,) bool afresh at the next sample."""
        self.first[mask] = self.last + 1

    def reserve(self, oldest: int) -> None:
        """Make room for one more sample while keeping every index >= ``oldest``."""
        need = self.last + 2 - oldest
        if need <= self.capacity:
            return
        cap = self.capacity
        while cap < need:
            cap *= 2
        keep = np.arange(max(oldest, self.last + 1 - self.capacity), self.last + 1)
        old, new = keep % self.capacity, keep % cap
        t, v, c = np.zeros((self.batch, cap)), np.zeros((self.batch, cap, self.width)), \
            np.zeros((self.batch, cap, self.width))
        t[:, new], v[:, new], c[:, new] = self.t[:, old], self.v[:, old], self.c[:, old]
        self.t, self.v, self.c, self.capacity = t, v, c, cap

    def push(self, t: np.ndarray, v: np.ndarray) -> None:
        """Append one sample per character: times (B,) s, values (B, M)."""
        j = self.last + 1
        fresh = self.first == j
        if np.any(~fresh & ~(t > self.t_last)):
            b = int(np.flatnonzero(~fresh & ~(t > self.t_last))[0])
            raise InputArrayError(f"character {b}: not strictly increasing (t = {t[b]:.6g} s, "
                                  f"after {self.t_last[b]:.6g} s)", key="time")
        # The offline integral: C[i] = C[i-1] + 0.5 * (v[i] + v[i-1]) * (t[i] - t[i-1]).
        c = self.c_last + 0.5 * (v + self.v_last) * (t - self.t_last)[:, None]
        if fresh.any():
            c[fresh] = 0.0
            self.t_first[fresh] = t[fresh]
        second = self.first == j - 1
        if second.any():
            self.t_second[second] = t[second]
        slot = j % self.capacity
        self.t[:, slot], self.v[:, slot], self.c[:, slot] = t, v, c
        self.t_last, self.v_last, self.c_last, self.last = t.copy(), v.copy(), c, j

    def time_at(self, index: np.ndarray) -> np.ndarray:
        """Times at absolute indices, (B, K) -> (B, K)."""
        return self.t[self.rows, index % self.capacity]

    def at(self, index: np.ndarray, columns: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Values and integrals of signals ``columns`` (K,) at indices (B, K)."""
        slot = index % self.capacity
        return self.v[self.rows, slot, columns], self.c[self.rows, slot, columns]


def _advance(ring: Ring, k: np.ndarray, x: np.ndarray, mask: np.ndarray) -> np.ndarray:
    """Move indices ``k`` forward to the last sample at or before ``x`` (where ``mask``)."""
    j = ring.last
    while True:
        step = mask & (k < j)
        if not step.any():
            return k
        step &= ring.time_at(np.minimum(k + 1, j)) <= x
        if not step.any():
            return k
        k = k + step


def _integral_to(ring: Ring, k: np.ndarray, x: np.ndarray, columns: np.ndarray) -> np.ndarray:
    """:func:`injurycli.core.window.integral_to` at ``x`` in the step starting at ``k``."""
    tk, tk1 = ring.time_at(k), ring.time_at(k + 1)
    vk, ck = ring.at(k, columns)
    vk1, _ = ring.at(k + 1, columns)
    with np.errstate(all="ignore"):  # entries masked out by the caller may divide by zero
        dx = x - tk
        vx = vk + (vk1 - vk) * (dx / (tk1 - tk))
        return ck + 0.5 * dx * (vk + vx)


class RunningWindows:
    """The largest window average of signals ``columns`` of a ring, as samples arrive.

    Parameters
    ----------
    ring : Ring
    columns : (K,) int
        Which of the ring's signals.
    windows : (K,) float, s
        Each signal's window length w.
    """

    def __init__(self, ring: Ring, columns: np.ndarray, windows: np.ndarray) -> None:
        self.ring, self.columns = ring, np.asarray(columns, dtype=np.int64)
        self.w = np.asarray(windows, dtype=float)[None, :]
        self.tol = WINDOW_RTOL * self.w
        shape = (ring.batch, self.columns.size)
        self.start = np.zeros(shape, dtype=np.int64)   # first start not yet final
        self.start_end = np.zeros(shape, dtype=np.int64)  # the step holding its end
        self.end_start = np.zeros(shape, dtype=np.int64)  # the step holding an end window's start
        self.best_start, self.best_end = np.full(shape, -np.inf), np.full(shape, -np.inf)
        self.t0_start, self.t0_end = np.zeros(shape), np.zeros(shape)

    def restart(self, mask: np.ndarray) -> None:
        """Forget the characters in ``mask`` (B,) bool (call after :meth:`Ring.restart`)."""
        nxt = self.ring.last + 1
        for a in (self.start, self.start_end, self.end_start):
            a[mask] = nxt
        self.best_start[mask] = self.best_end[mask] = -np.inf

    def oldest(self) -> int:
        """The oldest sample index still needed."""
        return int(min(self.start.min(), self.end_start.min()))

    def push(self) -> None:
        """Take in the sample the ring has just appended."""
        r, w, cols = self.ring, self.w, self.columns
        j = r.last
        tj, t0 = r.t_last[:, None], r.t_first[:, None]
        ok = (r.count() >= 2)[:, None]
        cj = r.c_last[:, cols]
        # The window ending at this sample (the offline scorer's ``first_end`` rule).
        ends = ok & (tj >= t0 + w - self.tol)
        if ends.any():
            x = np.maximum(tj - w, t0)
            self.end_start = _advance(r, self.end_start, x, ends)
            ib = cj - _integral_to(r, self.end_start, x, cols)
            better = ends & (ib > self.best_end)
            self.best_end = np.where(better, ib, self.best_end)
            self.t0_end = np.where(better, x, self.t0_end)
        # Windows starting at a sample whose end is now before the newest sample.
        while True:
            ts = r.time_at(np.minimum(self.start, j))
            final = ok & (self.start < j) & (ts + w < tj)
            if not final.any():
                return
            x = ts + w
            self.start_end = _advance(r, np.maximum(self.start_end, self.start), x, final)
            ia = _integral_to(r, self.start_end, x, cols) - r.at(self.start, cols)[1]
            better = final & (ia > self.best_start)
            self.best_start = np.where(better, ia, self.best_start)
            self.t0_start = np.where(better, ts, self.t0_start)
            self.start = self.start + final

    def current(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The offline result on each character's samples so far.

        Returns
        -------
        average : (B, K) float
            Peak window average (NaN with fewer than 2 samples).
        t0 : (B, K) float, s
            Where the peak window starts (it ends at ``t0 + w``).
        short : (B, K) bool
            The log is shorter than the window (the missing time counts as zero).
        """
        r, w, cols = self.ring, self.w, self.columns
        j = r.last
        tj, t0 = r.t_last[:, None], r.t_first[:, None]
        ok = (r.count() >= 2)[:, None]
        short = ok & (tj - t0 < w - self.tol)
        best, start, first = self.best_start.copy(), self.t0_start.copy(), self.start.copy()
        full = ok & ~short
        if full.any():
            # Starts whose end is within tolerance of the newest sample end at it, as offline.
            prev = np.full_like(first, j - 1)
            end_integral = _integral_to(r, prev, np.broadcast_to(tj, best.shape), cols)
            while True:
                ts = r.time_at(np.minimum(first, j))
                open_ = full & (first <= j) & (ts + w <= tj + self.tol)
                if not open_.any():
                    break
                ia = end_integral - r.at(np.minimum(first, j), cols)[1]
                better = open_ & (ia > best)
                best, start = np.where(better, ia, best), np.where(better, ts, start)
                first = first + open_
        use_start = best >= self.best_end
        best = np.where(use_start, best, self.best_end)
        start = np.where(use_start, start, self.t0_end)
        average = np.where(short, r.c_last[:, cols] / w, best / w)
        start = np.where(short, np.broadcast_to(t0, start.shape), start)
        return np.where(ok, average, np.nan), start, short


class RunningHic:
    """The standard HIC (FMVSS 208) of signal ``column`` of a ring, as samples arrive.

    Parameters
    ----------
    ring : Ring
    column : int
        The resultant head acceleration's signal, g.
    window : float, s
        The longest window W (inclusive, to :data:`WINDOW_RTOL`).
    """

    def __init__(self, ring: Ring, column: int, window: float) -> None:
        self.ring, self.column = ring, np.array([column])
        self.limit = window * (1.0 + WINDOW_RTOL)
        self.first = np.zeros((ring.batch, 1), dtype=np.int64)  # earliest start within W
        self.best = np.full(ring.batch, -np.inf)
        self.t1, self.t2 = np.zeros(ring.batch), np.zeros(ring.batch)

    def restart(self, mask: np.ndarray) -> None:
        """Forget the characters in ``mask`` (B,) bool (call after :meth:`Ring.restart`)."""
        self.first[mask] = self.ring.last + 1
        self.best[mask] = -np.inf

    def oldest(self) -> int:
        """The oldest sample index still needed."""
        return int(self.first.min())

    def push(self) -> None:
        """Take in the sample the ring has just appended: every window ending at it."""
        r = self.ring
        j = r.last
        tj = r.t_last[:, None]
        first = np.maximum(self.first, r.first[:, None])
        while True:
            late = (first < j) & (tj - r.time_at(first) > self.limit)
            if not late.any():
                break
            first = first + late
        self.first = first
        lags = int(np.max(j - first))
        if lags <= 0:
            return
        index = j - np.arange(1, lags + 1)  # (K,) the same for every character
        slot = index % r.capacity
        ti, ci = r.t[:, slot], r.c[:, slot, self.column[0]]
        with np.errstate(all="ignore"):
            length = tj - ti
            h = length * ((r.c_last[:, self.column] - ci) / length) ** 2.5
        h = np.where(index[None, :] >= first, h, -np.inf)
        k = np.argmax(h, axis=1)
        top = h[np.arange(r.batch), k]
        better = top > self.best
        self.best = np.where(better, top, self.best)
        self.t1 = np.where(better, ti[np.arange(r.batch), k], self.t1)
        self.t2 = np.where(better, r.t_last, self.t2)

    def current(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """HIC (B,), and its window's t1 (B,) and t2 (B,) s; NaN with fewer than 2 samples."""
        r = self.ring
        ok = r.count() >= 2
        none = self.best == -np.inf  # no pair within W: offline gives 0 over the first step
        value = np.where(none, 0.0, self.best)
        t1 = np.where(none, r.t_first, self.t1)
        t2 = np.where(none, r.t_second, self.t2)
        return np.where(ok, value, np.nan), t1, t2
