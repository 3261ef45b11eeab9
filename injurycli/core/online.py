"""Running window maxima and HIC over samples that arrive one at a time.

The offline scorer (:mod:`injurycli.core.window`, :mod:`injurycli.core.hic`)
sees a whole log. Here each character's samples arrive step by step and only
the last window's worth is kept, in a ring buffer. The candidates are the
offline scorer's (docs/model.md §2, §3), each evaluated with the same arithmetic as
soon as no later sample can change it, so that the running maximum equals the
offline result on the log so far:

- on uniform steps with a window of whole steps (the offline scorer's
  :func:`~injurycli.core.window.uniform_lag` case) a window is m steps, and the
  one ending at sample j is final when j arrives (:class:`UniformWindows`: a
  handful of array operations per step for every measure at once);
- otherwise (:class:`RunningWindows`) a window that *ends* at sample j,
  ``[max(t_j - w, t_0), t_j]``, is final when j arrives; a window that
  *starts* at sample i, ``[t_i, t_i + w]``, is final once a sample later than
  ``t_i + w`` has arrived; until then (when ``t_i + w`` is within the length
  tolerance of the newest sample) it is evaluated anew whenever a result is
  asked for, ending at the newest sample, as the offline scorer would. A
  monitor starts uniform and moves to this form for good at the first step
  that breaks the uniform case (:meth:`UniformWindows.general`);
- a HIC window (i, j) is final when j arrives (:class:`RunningHic`).

Every array has the batch of characters on axis 0 (the signals' arrays have
the signal first, then the batch); all characters take one sample per push
(they step together), each with its own time and its own first sample (a
character can start over with :meth:`Ring.restart`).

The steady state (uniform steps, every window full) has one more form: each step
as compiled loops (:class:`Steady`, where numba is installed), the same
arithmetic as the numpy form one value at a time, so the same doubles.
"""

from __future__ import annotations

from contextlib import contextmanager
from typing import Iterator

import numpy as np

from injurycli.core import jit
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
    index k for every character, at slots ``k % capacity`` and
    ``k % capacity + capacity`` of arrays twice the capacity long, so that
    the last samples are always one contiguous slice (:meth:`last_samples`).
    ``t`` is (2 capacity, B) s; ``v`` and ``c`` are (2 capacity, M, B): time
    first, so that a push writes one contiguous block.
    ``first[b]`` is the index of character b's first sample; ``c`` is the
    trapezoid integral from that sample, accumulated in the order
    :func:`numpy.cumsum` uses, so it is the offline integral bit for bit.
    """

    def __init__(self, batch: int, width: int, capacity: int = 64) -> None:
        self.batch, self.width, self.capacity = batch, width, capacity
        self.t = np.zeros((2 * capacity, batch))
        self.v = np.zeros((2 * capacity, width, batch))
        self.c = np.zeros((2 * capacity, width, batch))
        self._slots()
        self.last = -1
        self.first = np.zeros(batch, dtype=np.int64)
        self.t_first = np.zeros(batch)
        self.t_second = np.zeros(batch)
        self.t_last = np.zeros(batch)
        self.v_last = np.zeros((width, batch))
        self.c_last = np.zeros((width, batch))
        self.t_prev, self.v_prev, self.c_prev = self.t_last, self.v_last, self.c_last
        self.rows = np.arange(batch)[:, None]
        self.young = 2  # pushes until no character is at its first or second sample

    def count(self) -> np.ndarray:
        """Samples of each character since its first, (B,) int."""
        return self.last + 1 - self.first

    def restart(self, mask: np.ndarray) -> None:
        """Start the characters in ``mask`` (B,) bool afresh at the next sample."""
        self.first[mask] = self.last + 1
        self.young = 2

    def reserve(self, oldest: int) -> None:
        """Make room for one more sample while keeping every index >= ``oldest``."""
        need = self.last + 2 - oldest
        if need <= self.capacity:
            return
        cap = self.capacity
        while cap < need:
            cap *= 2
        keep = np.arange(max(oldest, self.last + 1 - self.capacity, 0), self.last + 1)
        old = keep % self.capacity
        t, v, c = (np.zeros((2 * cap,) + a.shape[1:]) for a in (self.t, self.v, self.c))
        for new in (keep % cap, keep % cap + cap):
            t[new], v[new], c[new] = self.t[old], self.v[old], self.c[old]
        self.t, self.v, self.c, self.capacity = t, v, c, cap
        self._slots()

    def _slots(self) -> None:
        """Each slot's views (t, v, c, and the same slot's second copy), made once."""
        cap = self.capacity
        self.views = [(self.t[s], self.v[s], self.c[s], self.t[s + cap], self.v[s + cap], self.c[s + cap])
                      for s in range(cap)]

    def push(self, t: np.ndarray, v: np.ndarray) -> None:
        """Append one sample per character: times (B,) s, values (M, B)."""
        j = self.last + 1
        if self.young:
            self._young(j, t)
        elif not (t > self.t_last).all():
            self._not_increasing(t, np.zeros(self.batch, dtype=bool))
        t_now, v_now, c, t_far, v_far, c_far = self.views[j % self.capacity]
        # The offline integral: C[i] = C[i-1] + 0.5 * (v[i] + v[i-1]) * (t[i] - t[i-1]),
        # computed in the ring's own slot (halving is exact: 0.5 * x == x * 0.5).
        np.add(v, self.v_last, out=c)
        c *= 0.5
        c *= t - self.t_last
        c += self.c_last
        if self.young:
            fresh = self.first == j
            c[:, fresh] = 0.0
            self.young -= 1
        t_now[...] = t
        v_now[...] = v
        t_far[...] = t
        v_far[...] = v
        c_far[...] = c
        self.advance(j)

    def advance(self, j: int) -> None:
        """Make sample ``j``, just written into its slots, the newest."""
        t_now, v_now, c = self.views[j % self.capacity][:3]
        # The newest sample as views of the ring (the caller's arrays may be reused).
        self.t_prev, self.v_prev, self.c_prev = self.t_last, self.v_last, self.c_last
        self.t_last, self.v_last, self.c_last, self.last = t_now, v_now, c, j

    def _young(self, j: int, t: np.ndarray) -> None:
        fresh = self.first == j
        if not (fresh | (t > self.t_last)).all():
            self._not_increasing(t, fresh)
        self.t_first = np.where(fresh, t, self.t_first)
        self.t_second = np.where(self.first == j - 1, t, self.t_second)

    def _not_increasing(self, t: np.ndarray, fresh: np.ndarray) -> None:
        b = int(np.flatnonzero(~fresh & ~(t > self.t_last))[0])
        raise InputArrayError(f"character {b}: not strictly increasing (t = {t[b]:.6g} s, "
                              f"after {self.t_last[b]:.6g} s)", key="time")

    @contextmanager
    def as_of(self, j: int) -> Iterator[None]:
        """Let sample ``j`` (still in the ring) stand for the newest while in the block."""
        saved = (self.last, self.t_last, self.v_last, self.c_last, self.t_prev, self.v_prev, self.c_prev)
        now, prev = j % self.capacity, (j - 1) % self.capacity
        self.last = j
        self.t_last, self.v_last, self.c_last = self.t[now], self.v[now], self.c[now]
        self.t_prev, self.v_prev, self.c_prev = self.t[prev], self.v[prev], self.c[prev]
        try:
            yield
        finally:
            (self.last, self.t_last, self.v_last, self.c_last, self.t_prev, self.v_prev,
             self.c_prev) = saved

    def last_samples(self, k: int) -> slice:
        """The slots of the k samples before the newest (k < capacity), oldest first."""
        lo = (self.last - k) % self.capacity
        return slice(lo, lo + k)

    def time_at(self, index: np.ndarray) -> np.ndarray:
        """Times at absolute indices, (B, K) -> (B, K)."""
        return self.t[index % self.capacity, self.rows]

    def at(self, index: np.ndarray, columns: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Values and integrals of signals ``columns`` (K,) at indices (B, K), as (B, K)."""
        slot = index % self.capacity
        return self.v[slot, columns, self.rows], self.c[slot, columns, self.rows]


class UniformWindows:
    """The largest window average of signals ``columns`` while every step is uniform.

    While each character's steps are uniform, every candidate window of the
    offline scorer sits at a fixed place relative to the newest sample, so
    each push evaluates the ones that have just become final, for every
    signal and character at once:

    - a window of a whole number m of steps (``t[i + m] - t[i]`` within
      :data:`WINDOW_RTOL` of w: the offline :func:`~injurycli.core.window.uniform_lag`
      case) is final when its last sample arrives, and the running maximum is
      the offline result bit for bit;
    - a window of m steps and a fraction has one window ending at the new
      sample (its start interpolated in the step m + 1 back) and one starting
      at the sample m + 1 back (its end interpolated in the newest step), each
      with the offline arithmetic.

    Each push checks that the windows really are where the uniform steps put
    them (the same comparisons the general form makes); :attr:`broken` turns
    true at the first step that breaks this, and the caller carries on with
    :meth:`general`. Signals whose windows are whole come first in
    :attr:`columns`, once the first character's step is known.

    The parameters are :class:`RunningWindows`'.
    """

    def __init__(self, ring: Ring, columns: np.ndarray, windows: np.ndarray) -> None:
        self.ring, self.columns = ring, np.asarray(columns, dtype=np.int64)
        self.w = np.asarray(windows, dtype=float)[:, None]
        self.tol = WINDOW_RTOL * self.w
        shape = (self.columns.size, ring.batch)
        self.m = np.full(shape, -1, dtype=np.int64)  # steps in a window; -1 until a character's 2nd sample
        self.best_s, self.best_e = np.full(shape, -np.inf), np.full(shape, -np.inf)
        self.t0_s, self.t0_e = np.zeros(shape), np.zeros(shape)
        self.whole: int | None = None  # how many signals' windows are whole (they come first)
        self.broken = False
        self.broken_at = 0  # the sample that broke the uniform case
        self.settled = False  # every character has seen a whole window since its first sample
        self.rows = np.arange(ring.batch)[None, :]
        self.lag = self.m

    def restart(self, mask: np.ndarray) -> None:
        """Forget the characters in ``mask`` (B,) bool (call after :meth:`Ring.restart`)."""
        self.m[:, mask] = -1
        self.best_s[:, mask] = self.best_e[:, mask] = -np.inf
        self.settled = False
        self.lag = self.m

    def oldest(self) -> int:
        """The oldest sample index still needed."""
        # The next sample's window, and two more for :meth:`general` to start from.
        return self.ring.last - 2 - int(self.m.max(initial=0))

    def _lags(self, j: int, tj: np.ndarray) -> None:
        """Each character's window in steps, from its first step (at its second sample)."""
        r = self.ring
        second = r.count() == 2
        if not second.any():
            return
        steps = self.w / (tj - r.t_first)[second]  # (K, S)
        lag = np.rint(steps)
        whole = (np.abs(lag - steps) * (tj - r.t_first)[second] <= self.tol) & (lag >= 1)
        if self.whole is None:  # the first character's step decides the order of the signals
            if (whole != whole[:, :1]).any():
                self.broken = True
                return
            order = np.argsort(~whole[:, 0], kind="stable")
            self.columns, self.w, self.tol = self.columns[order], self.w[order], self.tol[order]
            whole = whole[order]
            lag, steps = lag[order], steps[order]
            self.whole = int(whole[:, 0].sum())
        if (whole != (np.arange(len(whole)) < self.whole)[:, None]).any():
            self.broken = True  # a later character whose windows are whole for other signals
            return
        self.m[:, second] = np.where(whole, lag, np.floor(steps)).astype(np.int64)
        shared = (self.m == self.m[:, :1]).all()
        self.lag = self.m[:, :1].copy() if shared else self.m  # (K, 1) when every character's is one

    def _rows(self, a: np.ndarray, slot: np.ndarray, cols: np.ndarray | None = None) -> np.ndarray:
        """``a[slot, cols]`` of the ring's time-first arrays at slots (P, K, 1 or B): (P, K, B),
        whole rows when the characters share their lags, else one value at a time."""
        if slot.shape[-1] == 1 and self.ring.batch > 1:
            return (a[slot] if cols is None else a[slot, cols])[..., 0, :]
        return a[slot, self.rows] if cols is None else a[slot, cols, self.rows]

    def push(self) -> None:
        """Take in the sample the ring has just appended."""
        r = self.ring
        j, tj = r.last, r.t_last
        if self.settled:
            self.push_block(j, j)
            return
        self._lags(j, tj)
        if self.broken:
            self.broken_at = j
            return
        count = r.count()
        ok = (count >= 2) & (self.m >= 0)
        n = self.whole or 0
        reach = self.m + np.where(np.arange(len(self.m)) < n, 0, 1)[:, None]
        full = ok & (count - 1 >= reach)
        if (ok & ~full & (tj - r.t_first >= self.w - self.tol)).any():
            self.broken, self.broken_at = True, j  # the window in fewer steps: not uniform
            return
        self.settled = bool(full.all())
        if full.any():
            with np.errstate(all="ignore"):  # entries not yet full may hold anything
                self.push_block(j, j, full)

    def push_block(self, lo: int, hi: int, full: np.ndarray | None = None) -> None:
        """Take in the ring's samples ``lo`` to ``hi`` (the caller pushes no others meanwhile).

        Every candidate of every sample is evaluated at once, (samples, K, B); where a
        sample breaks the uniform case, :attr:`broken` turns true and :attr:`broken_at`
        is that sample: the ones before it are taken in, it and the rest are not.
        ``full`` (K, B) bool: only those signals and characters (one sample, settling).
        """
        r = self.ring
        j = np.arange(lo, hi + 1)
        now, prev = j % r.capacity, (j - 1) % r.capacity
        tj, tp = r.t[now][:, None, :], r.t[prev][:, None, :]  # (P, 1, B)
        n, size = self.whole or 0, len(self.m)
        lag = self.lag[None]
        whole = self._whole_check(j, tj, lag[:, :n], full) if n else None
        fraction = self._fraction_check(j, tj, tp, lag[:, n:], full) if n < size else None
        bad = np.zeros(j.size, dtype=bool)
        for part in (whole, fraction):
            if part is not None:
                bad |= part[0].any(axis=(1, 2))
        keep = j.size
        if bad.any():
            keep = int(np.argmax(bad))
            self.broken, self.broken_at = True, lo + keep
            if keep == 0:
                return
        mask = None if full is None else full[None]
        if whole is not None:
            _, slot, t_lag = whole
            cols, flat = self.columns[:n, None], self.columns[:n]
            ib = r.c[now[:keep, None], flat] - self._rows(r.c, slot[:keep], cols)
            self._update(self.best_e[:n], self.t0_e[:n], ib, t_lag[:keep], None if mask is None else mask[:, :n])
        if fraction is not None:
            self._fraction_values(keep, now, prev, tj, tp, fraction, None if mask is None else mask[:, n:])

    def _whole_check(self, j: np.ndarray, tj: np.ndarray, lag: np.ndarray, full: np.ndarray | None
                     ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Windows of m steps ending at each sample j: where ``t[j] - t[j - m]`` is not w."""
        r, n = self.ring, self.whole
        slot = (j[:, None, None] - lag) % r.capacity
        t_lag = self._rows(r.t, slot)
        span = tj - t_lag
        span -= self.w[:n]
        off = np.abs(span) > self.tol[:n]
        if full is not None:
            off &= full[:n]
        return off, slot, t_lag

    def _fraction_check(self, j: np.ndarray, tj: np.ndarray, tp: np.ndarray, lag: np.ndarray,
                        full: np.ndarray | None) -> tuple[np.ndarray, ...]:
        """Windows of m steps and a fraction: where they are not in the steps the uniform
        steps put them (the steps the general form would find)."""
        r, n = self.ring, self.whole
        w, tol = self.w[n:], self.tol[n:]
        s1 = (j[:, None, None] - 1 - lag) % r.capacity  # the step [t1, t2] holding the other edges
        s2 = s1 + 1
        t1, t2 = self._rows(r.t, s1), self._rows(r.t, s2)
        x, xs = tj - w, t1 + w
        # x in [t1, t2), xs in [t_prev, t_j), the next start neither final nor within tolerance.
        off = ~((t1 <= x) & (x < t2) & (tp <= xs) & (xs < tj) & (t2 + w > tj + tol))
        if full is not None:
            off &= full[n:]
        return off, s1, s2, t1, t2, x, xs

    def _fraction_values(self, keep: int, now: np.ndarray, prev: np.ndarray, tj: np.ndarray,
                         tp: np.ndarray, found: tuple[np.ndarray, ...], mask: np.ndarray | None) -> None:
        """The window ending at each sample and the one starting m + 1 samples back."""
        r, n = self.ring, self.whole
        _, s1, s2, t1, t2, x, xs = (a[:keep] for a in found)
        tj, tp, now, prev = tj[:keep], tp[:keep], now[:keep, None], prev[:keep, None]
        cols, flat = self.columns[n:, None], self.columns[n:]
        v1, v2, c1 = self._rows(r.v, s1, cols), self._rows(r.v, s2, cols), self._rows(r.c, s1, cols)
        dx = x - t1
        vx = v1 + (v2 - v1) * (dx / (t2 - t1))
        ib = r.c[now, flat] - (c1 + 0.5 * dx * (v1 + vx))
        vp, vj = r.v[prev, flat], r.v[now, flat]
        dx = xs - tp
        vx = vp + (vj - vp) * (dx / (tj - tp))
        ia = r.c[prev, flat] + 0.5 * dx * (vp + vx) - c1
        self._update(self.best_e[n:], self.t0_e[n:], ib, x, mask)
        self._update(self.best_s[n:], self.t0_s[n:], ia, t1, mask)

    @staticmethod
    def _update(best: np.ndarray, t0: np.ndarray, value: np.ndarray, at: np.ndarray,
                mask: np.ndarray | None) -> None:
        """Keep the largest of ``value`` (P, K, B) over the samples, the earliest on a tie."""
        if value.shape[0] == 1:
            top, where = value[0], at[0]
        else:
            k = np.argmax(value, axis=0)[None]
            top, where = np.take_along_axis(value, k, 0)[0], np.take_along_axis(np.broadcast_to(
                at, value.shape), k, 0)[0]
        better = top > best
        if mask is not None:
            better &= mask[0]
        np.copyto(best, top, where=better)
        np.copyto(t0, where, where=better)

    def general(self) -> "RunningWindows":
        """The same maxima carried on by a :class:`RunningWindows`, from :attr:`broken_at` on.

        The windows final before the sample that broke the uniform case are the
        ones seen here; the general form takes over from the first start whose
        window was not final, and takes that sample and the later ones next.
        """
        r = self.ring
        g = RunningWindows(r, self.columns, self.w[:, 0])
        prev = self.broken_at - 1  # the last sample taken in here
        first = r.first[:, None]
        whole = (np.arange(len(self.m)) < (self.whole or 0))[None, :]
        lag = np.maximum(self.m.T, 0)
        start = np.maximum(first, prev - lag + np.where(whole, 1, 0))
        g.start, g.start_end = start, start.copy()
        g.end_start = np.maximum(first, prev - lag - 2)
        g.best_end, g.t0_end = self.best_e.T.copy(), self.t0_e.T.copy()
        g.best_start = np.where(whole, self.best_e.T, self.best_s.T)
        g.t0_start = np.where(whole, self.t0_e.T, self.t0_s.T)
        return g

    def current(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """As :meth:`RunningWindows.current`, (K, B) arrays."""
        r = self.ring
        ok = r.count() >= 2
        use_start = self.best_s >= self.best_e
        best = np.where(use_start, self.best_s, self.best_e)
        short = ok & (best == -np.inf)
        average = np.where(short, r.c_last[self.columns] / self.w, best / self.w)
        start = np.where(short, r.t_first, np.where(use_start, self.t0_s, self.t0_e))
        return np.where(ok, average, np.nan), start, short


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

    broken = False  # holds for any steps (:class:`UniformWindows` sets it when it must hand over)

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
        cj = r.c_last[cols].T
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
        average : (K, B) float
            Peak window average (NaN with fewer than 2 samples).
        t0 : (K, B) float, s
            Where the peak window starts (it ends at ``t0 + w``).
        short : (K, B) bool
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
        average = np.where(short, r.c_last[cols].T / w, best / w)
        start = np.where(short, np.broadcast_to(t0, start.shape), start)
        return np.where(ok, average, np.nan).T, start.T, short.T


class RunningHic:
    """The standard HIC (FMVSS 208) of signal ``column`` of a ring, as samples arrive.

    Every window ending at the new sample and no longer than W is evaluated
    at once for the whole batch, on the ring's contiguous last samples; the
    candidates are bounded by W, not by the episode.

    Parameters
    ----------
    ring : Ring
    column : int
        The resultant head acceleration's signal, g.
    window : float, s
        The longest window W (inclusive, to :data:`WINDOW_RTOL`).
    """

    def __init__(self, ring: Ring, column: int, window: float) -> None:
        self.ring, self.column = ring, column
        self.limit = window * (1.0 + WINDOW_RTOL)
        self.first = np.zeros(ring.batch, dtype=np.int64)  # earliest start within W
        self.best = np.full(ring.batch, -np.inf)
        self.t1, self.t2 = np.zeros(ring.batch), np.zeros(ring.batch)
        self.rows = np.arange(ring.batch)
        self.two = np.array([[0], [1]])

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
        j, tj = r.last, r.t_last
        first = self._advance_first()
        lags = int(j - first.min())
        if lags <= 0:
            return
        span = r.last_samples(lags)
        ti = r.t[span]  # (lags, B)
        if lags > j - int(first.max()):  # some characters' windows start later than others'
            with np.errstate(all="ignore"):  # (before their start, times may even be later)
                h = self._hic(tj, ti, span)
            h[np.arange(j - lags, j)[:, None] < first] = -np.inf
        else:
            h = self._hic(tj, ti, span)
        k = np.argmax(h, axis=0)
        top = h[k, self.rows]
        better = top > self.best
        np.copyto(self.best, top, where=better)
        np.copyto(self.t1, ti[k, self.rows], where=better)
        np.copyto(self.t2, tj, where=better)

    def push_block(self, lo: int, hi: int) -> None:
        """Take in the ring's samples ``lo`` to ``hi``, the newest: every window ending at each.

        All are evaluated at once, (samples, starts, B), each start kept where the
        brute force's criterion holds; the running maximum is the one sample-by-sample
        pushes give (the earliest end, then the earliest start, on a tie).
        """
        r = self.ring
        if lo == hi:
            self.push()
            return
        cap = r.capacity
        start = int(self.first.min())
        j = np.arange(lo, hi + 1)
        index = np.arange(start, hi)  # every start any of the samples may use
        span = slice(start % cap, start % cap + index.size)
        ti, now = r.t[span], j % cap
        tj = r.t[now][:, None, :]
        with np.errstate(all="ignore"):
            length = tj - ti
            h = r.c[now, self.column][:, None, :] - r.c[span, self.column]
            h /= length
            h **= 2.5
            h *= length
        valid = ((index[None, :, None] < j[:, None, None]) & (index[None, :, None] >= self.first)
                 & ~(length > self.limit))
        h[~valid] = -np.inf
        k = np.argmax(h, axis=1)  # (P, B): each sample's earliest best start
        top = np.take_along_axis(h, k[:, None, :], 1)[:, 0]
        p = np.argmax(top, axis=0)  # the earliest sample with the best of them
        best = top[p, self.rows]
        better = best > self.best
        np.copyto(self.best, best, where=better)
        np.copyto(self.t1, ti[k[p, self.rows], self.rows], where=better)
        np.copyto(self.t2, tj[p, 0, self.rows], where=better)
        self._advance_block()

    def _advance_block(self) -> None:
        """:meth:`_advance_first` after a block of samples, in one pass over the starts.

        A character's times increase from its first sample on, so the starts more than
        W before the newest sample are a run from its first start: counted at once.
        """
        r = self.ring
        j, first = r.last, self.first
        lo = int(first.min())
        if lo >= j:
            return
        span = slice(lo % r.capacity, lo % r.capacity + j - lo)  # contiguous: the ring keeps them
        ahead = r.t_last - r.t[span] > self.limit  # (starts, B)
        ahead &= np.arange(lo, j)[:, None] >= first
        first += ahead.sum(axis=0)

    def _advance_first(self) -> np.ndarray:
        """Move each character's first start to the earliest within W of the newest sample."""
        r = self.ring
        j, tj = r.last, r.t_last
        first = self.first  # at least each character's first sample (see restart)
        while True:  # the brute force's criterion: t_j - t_i <= W (1 + rtol)
            # The first two starts at once: on even steps the window moves one sample a push.
            ahead = tj - r.t[(first + self.two) % r.capacity, self.rows] > self.limit
            ahead &= first + self.two < j
            if not ahead[1].any():
                first += ahead[0]
                return first
            first += ahead[0]

    def _hic(self, tj: np.ndarray, ti: np.ndarray, span: slice) -> np.ndarray:
        """The HIC of the windows from the samples ``span`` (lags, B) to the newest, as offline."""
        r = self.ring
        length = tj - ti
        h = r.c_last[self.column] - r.c[span, self.column]
        h /= length
        h **= 2.5
        h *= length
        return h

    def current(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """HIC (B,), and its window's t1 (B,) and t2 (B,) s; NaN with fewer than 2 samples."""
        r = self.ring
        ok = r.count() >= 2
        none = self.best == -np.inf  # no pair within W: offline gives 0 over the first step
        value = np.where(none, 0.0, self.best)
        t1 = np.where(none, r.t_first, self.t1)
        t2 = np.where(none, r.t_second, self.t2)
        return np.where(ok, value, np.nan), t1, t2


# -- one step of the steady state as compiled loops (core/jit.py), where numba is installed --

@jit.kernel
def _push_loop(t, v, c, capacity, j, t_new, v_new):  # pragma: no cover - compiled by numba
    """:meth:`Ring.push`'s arithmetic for sample ``j`` of characters past their second sample:
    False (nothing written) when a time does not increase."""
    now, last = j % capacity, (j - 1) % capacity
    for b in range(t_new.shape[0]):
        if not t_new[b] > t[last, b]:
            return False
    for b in range(t_new.shape[0]):
        t[now, b] = t_new[b]
        t[now + capacity, b] = t_new[b]
    for k in range(v_new.shape[0]):
        for b in range(v_new.shape[1]):
            x = (v_new[k, b] + v[last, k, b]) * 0.5 * (t_new[b] - t[last, b]) + c[last, k, b]
            v[now, k, b] = v_new[k, b]
            v[now + capacity, k, b] = v_new[k, b]
            c[now, k, b] = x
            c[now + capacity, k, b] = x
    return True


@jit.kernel
def _windows_loop(t, v, c, capacity, j, columns, m, whole, w, tol, best_s, best_e, t0_s, t0_e,
                  bound):  # pragma: no cover - compiled by numba
    """:meth:`UniformWindows.push_block`'s arithmetic for the one sample ``j``, settled.

    1 (nothing changed) when the sample breaks the uniform case; else 2 when a running
    maximum has reached its ``bound`` (K, B), 0 when none has.
    """
    now, prev = j % capacity, (j - 1) % capacity
    for k in range(m.shape[0]):  # the checks first: a step off the uniform case changes nothing
        for b in range(m.shape[1]):
            tj = t[now, b]
            if k < whole:
                s = now - m[k, b]  # (j - m) % capacity, as m < capacity
                span = tj - t[s + capacity if s < 0 else s, b]
                span -= w[k]
                if np.abs(span) > tol[k]:
                    return 1
            else:
                s1 = prev - m[k, b]
                s1 = s1 + capacity if s1 < 0 else s1
                t1, t2, x, xs = t[s1, b], t[s1 + 1, b], tj - w[k], t[s1, b] + w[k]
                if not (t1 <= x and x < t2 and t[prev, b] <= xs and xs < tj and t2 + w[k] > tj + tol[k]):
                    return 1
    reached = 0
    for k in range(m.shape[0]):
        col = columns[k]
        for b in range(m.shape[1]):
            tj = t[now, b]
            if k < whole:
                s = now - m[k, b]
                s = s + capacity if s < 0 else s
                ib = c[now, col, b] - c[s, col, b]
                if ib > best_e[k, b]:
                    best_e[k, b], t0_e[k, b] = ib, t[s, b]
            else:
                s1 = prev - m[k, b]
                s1 = s1 + capacity if s1 < 0 else s1
                t1, t2, tp = t[s1, b], t[s1 + 1, b], t[prev, b]
                x, xs = tj - w[k], t1 + w[k]
                v1, v2, c1 = v[s1, col, b], v[s1 + 1, col, b], c[s1, col, b]
                dx = x - t1
                vx = v1 + (v2 - v1) * (dx / (t2 - t1))
                ib = c[now, col, b] - (c1 + 0.5 * dx * (v1 + vx))
                vp, vj = v[prev, col, b], v[now, col, b]
                dx = xs - tp
                vx = vp + (vj - vp) * (dx / (tj - tp))
                ia = c[prev, col, b] + 0.5 * dx * (vp + vx) - c1
                if ib > best_e[k, b]:
                    best_e[k, b], t0_e[k, b] = ib, x
                if ia > best_s[k, b]:
                    best_s[k, b], t0_s[k, b] = ia, t1
            if best_e[k, b] >= bound[k, b] or best_s[k, b] >= bound[k, b]:
                reached = 2
    return reached


@jit.kernel
def _hic_loop(t, c, capacity, j, column, limit, first, best, t1, t2, bound):  # pragma: no cover
    """:meth:`RunningHic.push`'s arithmetic for sample ``j``: whether a character's HIC has
    reached its ``bound`` (B,). Compiled by numba.

    The starts are taken in order, every character's at once (the ring's rows). A window
    that cannot beat the best so far, the character's or this sample's, is told by products
    alone (no power): the HIC it would give is below it by far more than its rounding, so
    the maximum, and the window found first on a tie, are the numpy form's.
    """
    now, chars = j % capacity, first.shape[0]
    lo = j
    for b in range(chars):
        f = first[b]
        while f < j and t[now, b] - t[f % capacity, b] > limit:  # the brute force's t_j - t_i <= W
            f += 1
        first[b] = f
        lo = min(lo, f)
    top, at, beat = np.full(chars, -np.inf), np.full(chars, -1), best.copy()
    base = lo % capacity  # the starts' slots run on from here (the ring keeps two copies)
    for i in range(lo, j):
        s = base + i - lo
        for b in range(chars):
            if i < first[b]:
                continue
            length = t[now, b] - t[s, b]
            d = c[now, column, b] - c[s, column, b]  # >= 0: the signal is never negative
            if beat[b] > 0.0:
                # h = L (d / L) ** 2.5 > beat only where d ** 5 > beat ** 2 L ** 3.
                floor = beat[b] * beat[b] * (length * length * length)
                if floor > 1e-290 and d * d * (d * d) * d * (1.0 + 1e-9) < floor:
                    continue
            h = d / length
            h = h ** 2.5 * length
            if h > top[b]:
                top[b], at[b] = h, s
                if h > beat[b]:
                    beat[b] = h
    reached = False
    for b in range(chars):
        if at[b] >= 0 and top[b] > best[b]:
            best[b], t1[b], t2[b] = top[b], t[at[b], b], t[now, b]
        if best[b] >= bound[b]:
            reached = True
    return reached


class Steady:
    """The steady state's step as compiled loops (:func:`_push_loop`, :func:`_windows_loop`,
    :func:`_hic_loop`): the numpy forms' arithmetic, one value at a time.

    Use :meth:`make`, which gives None where numba is not installed (or ``INJURYCLI_JIT=0``).
    """

    BROKEN = 1
    """:meth:`windows`' answer for a sample that breaks the uniform case (nothing changed)."""

    def __init__(self, loops: tuple) -> None:
        self._push, self._windows, self._hic = loops

    @classmethod
    def make(cls) -> "Steady | None":
        """The compiled loops (a monitor's steps repay loading numba whatever their size: :func:`jit.wanted`)."""
        return cls(tuple(k.loop() for k in (_push_loop, _windows_loop, _hic_loop))) if jit.wanted() else None

    def push(self, ring: Ring, t: np.ndarray, v: np.ndarray) -> bool:
        """:meth:`Ring.push` of times (B,) s and values (M, B), contiguous, for characters past
        their second sample; False (nothing done) when a time does not increase."""
        j = ring.last + 1
        if not self._push(ring.t, ring.v, ring.c, ring.capacity, j, t, v):
            return False
        ring.advance(j)
        return True

    def windows(self, w: UniformWindows, bound: np.ndarray) -> int:
        """:meth:`UniformWindows.push` of the ring's newest sample, settled: :attr:`BROKEN`
        (nothing changed; :meth:`UniformWindows.push` then finds where), else whether a
        maximum has reached its ``bound`` (K, B)."""
        r = w.ring
        return self._windows(r.t, r.v, r.c, r.capacity, r.last, w.columns, w.m, w.whole or 0, w.w[:, 0],
                             w.tol[:, 0], w.best_s, w.best_e, w.t0_s, w.t0_e, bound)

    def hic(self, h: RunningHic, bound: np.ndarray) -> bool:
        """:meth:`RunningHic.push` of the ring's newest sample: whether a HIC has reached its
        ``bound`` (B,)."""
        r = h.ring
        return self._hic(r.t, r.c, r.capacity, r.last, h.column, h.limit, h.first, h.best, h.t1, h.t2, bound)
