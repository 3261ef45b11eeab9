"""The Head Injury Criterion, standard (FMVSS 208) and fixed-window (paper eq. 2).

Standard form::

    HIC = max over t1 < t2, t2 - t1 <= W of (t2 - t1) * [mean of |a| over [t1, t2]] ** 2.5

with |a| the resultant head acceleration in g, time in s, t1 and t2 sample
times, the integral by the trapezoid rule, and the window limit inclusive (a
window of exactly W counts, to a relative tolerance of 1e-9).

The search is exact, not approximate. A window is a start sample i and a lag
k (its end is j = i + k); writing ``I`` for its integral and ``L`` for its
length, HIC = L**-1.5 * I**2.5 = L * mean**2.5. A tile of windows, starts in
[i0, i1] and lags in [k0, k1], holds no window with an integral above
c[i1 + k1] - c[i0] (|a| >= 0) nor one shorter than k0 steps, nor one whose
mean is above the largest sample: together they bound every HIC in the tile.
Tiles covering all windows up to W are bounded at once, those that cannot beat
the best window found so far are dropped, and the rest are halved, level by
level, down to single windows evaluated exactly. The result is the maximum a
brute force over all sample pairs finds, bit for bit.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

import numpy as np
from numpy.typing import ArrayLike

from injurycli.core.errors import InputArrayError
from injurycli.core.window import WINDOW_RTOL, check_time, cumulative_integral, window_max_checked

HIC15 = 0.015
"""Longest window of HIC15, s (FMVSS 208; IARV 700)."""
HIC36 = 0.036
"""Longest window of HIC36, s (FMVSS 208; IARV 1000)."""

_PRUNE_RTOL = 1e-9  # keep blocks whose bound is within this of the best: rounding slack


@dataclass(frozen=True)
class HicResult:
    """HIC and its window.

    Attributes
    ----------
    value : float
        The HIC (g**2.5 s).
    t1, t2 : float, s
        The window that gives it.
    short : bool
        Fixed form only: the log is shorter than W and the missing time was
        counted as zero.
    """

    value: float
    t1: float
    t2: float
    short: bool = False


def hic(time: ArrayLike, accel_g: ArrayLike, window: float = HIC15,
        mode: Literal["standard", "fixed"] = "standard") -> HicResult:
    """Head Injury Criterion of a resultant acceleration trace.

    Parameters
    ----------
    time : (N,) float, s
        Strictly increasing sample times; steps may be uneven.
    accel_g : (N,) float, g
        Resultant head acceleration, ``|a|`` (>= 0).
    window : float, s
        W: the longest window (standard) or the window (fixed). 0.015 for HIC15.
    mode : {"standard", "fixed"}
        ``"standard"``: all sample-pair windows up to W (FMVSS 208).
        ``"fixed"``: windows of exactly W anywhere in the log (paper eq. 2),
        edges interpolated as in :func:`injurycli.core.window.window_max`. Never
        larger than the standard value when W is a whole number of steps;
        otherwise its interpolated edges reach further than any pair of
        samples within W can, and it may be (by less than a step's share).

    Returns
    -------
    HicResult

    Examples
    --------
    A constant 100 g for 20 ms gives 100**2.5 * min(T, W):

    >>> t = np.arange(201) * 1e-4
    >>> a = np.full(201, 100.0)
    >>> round(hic(t, a, HIC15).value, 9), round(hic(t, a, HIC36).value, 9)
    (1500.0, 2000.0)
    """
    t = check_time(time)
    a = np.asarray(accel_g, dtype=float)
    if a.shape != t.shape:
        raise InputArrayError(f"expected shape {t.shape}, found {a.shape}", key="acceleration")
    if np.any(a < 0) or not np.all(np.isfinite(a)):
        raise InputArrayError("resultant acceleration must be finite and >= 0", key="acceleration")
    if not window > 0:
        raise InputArrayError(f"window must be > 0, found {window}", key="window")
    if mode not in ("standard", "fixed"):
        raise InputArrayError(f"unknown HIC mode {mode!r} (known: standard, fixed)", key="hic")
    return hic_checked(t, a, window, mode)


def hic_checked(t: np.ndarray, a: np.ndarray, window: float,
                mode: Literal["standard", "fixed"] = "standard") -> HicResult:
    """:func:`hic` of inputs already checked: ``t`` (N,) float s, finite and strictly
    increasing; ``a`` (N,) float g, finite and >= 0; ``window`` > 0 s; ``mode`` known."""
    if mode == "fixed":
        r = window_max_checked(t, a, window)
        return HicResult(window * r.average ** 2.5, r.t0, r.t1, r.short)
    return _hic_standard(t, a, window)


def hic_mean(value: float, duration: float) -> float:
    """The mean resultant acceleration over a window whose HIC is ``value``.

    Inverts ``HIC = L * mean**2.5`` for a window of length ``L``: the level that
    a plot of |a| can show against the window's own average.

    Parameters
    ----------
    value : float, g**2.5 s
        A HIC value (or a HIC IARV such as 700).
    duration : float, s
        The window length L (> 0).

    Returns
    -------
    float, g

    Examples
    --------
    >>> round(hic_mean(1500.0, 0.015), 9)  # 100 g held for 15 ms
    100.0
    """
    return float((value / duration) ** (1 / 2.5))


def _last_within(t: np.ndarray, limit: float) -> np.ndarray:
    """For each start i, the last j with t[j] - t[i] <= limit (as the brute force computes it)."""
    n = t.size
    # On near-uniform steps a guess from the mean step is usually right: j = i + m (the last
    # sample for the last starts). Keep it where the criterion itself confirms it is the last
    # such j (t[j] - t[i] never falls as j grows); contiguous slices, no gathers.
    m = int(min(limit * (n - 1) / (t[-1] - t[0]), n - 1))
    if m >= 0 and bool(np.all(t[m:] - t[:n - m] <= limit)) and bool(np.all(t[-1] - t[n - m:] <= limit)) \
            and bool(np.all(t[m + 1:] - t[:n - m - 1] > limit)):
        return np.minimum(np.arange(m, n + m), n - 1)
    j = np.searchsorted(t, t + limit, side="right") - 1
    # searchsorted compares t[j] with t[i] + limit; the criterion is t[j] - t[i] <= limit.
    # The two can differ in the last bit, so settle it with the criterion itself.
    up = np.minimum(j + 1, n - 1)
    j = np.where((up > j) & (t[up] - t <= limit), up, j)
    j = np.where((j > 0) & (t[j] - t > limit), j - 1, j)
    return np.maximum(j, np.arange(n))


def _window_hic(t: np.ndarray, c: np.ndarray, i: np.ndarray, j: np.ndarray) -> np.ndarray:
    length = t[j] - t[i]
    return length * ((c[j] - c[i]) / length) ** 2.5


def _hic_standard(t: np.ndarray, a: np.ndarray, window: float) -> HicResult:
    found = hic_search(t, a, cumulative_integral(t, a), window)
    if found is None:
        return HicResult(0.0, float(t[0]), float(t[1]))
    best, i, j = found
    return HicResult(best, float(t[i]), float(t[j]))


def hic_search(t: np.ndarray, a: np.ndarray, c: np.ndarray, window: float,
               owned: int | None = None) -> tuple[float, int, int] | None:
    """The standard-form HIC over the windows (i, j) of some samples, exactly.

    Parameters
    ----------
    t : (N,) float, s
        Checked sample times: a whole log, or a stretch of one (a chunk of a streamed log,
        docs/streaming.md).
    a : (N,) float, g
        Resultant acceleration (finite, >= 0).
    c : (N,) float
        The log's cumulative integral of ``a`` at these samples
        (:func:`~injurycli.core.window.cumulative_integral` of the whole log, from its first
        sample): a window's HIC is computed from ``c[j] - c[i]``, so a stretch scored
        with the log's own ``c`` gives the whole log's values bit for bit.
    window : float, s
        W, the longest window.
    owned : int, optional
        Only windows starting at the first ``owned`` samples (default all). Each of those
        must have a sample more than W after it in ``t``, or ``t`` must end the log.

    Returns
    -------
    (value, i, j) or None
        The largest HIC (g**2.5 s) and its window's sample indices into ``t``; of equal
        values the first window (smallest i, then j); None when no two samples are within W.
    """
    n = t.size
    owned = n if owned is None else owned
    jmax = _last_within(t, window * (1.0 + WINDOW_RTOL))[:owned]  # of the starts owned
    lags = jmax - np.arange(owned)
    kmax = int(np.max(lags))
    if kmax == 0:
        return None
    step = float(np.min(np.diff(t)))

    best, best_i, best_j = -np.inf, 0, 1

    def consider(i: np.ndarray, j: np.ndarray) -> None:
        """Evaluate windows (i, j) exactly and keep the best (of equal ones, the first)."""
        nonlocal best, best_i, best_j
        if i.size == 0:
            return
        h = _window_hic(t, c, i, j)
        k = int(np.argmax(h))
        if h[k] < best:
            return
        tied = np.flatnonzero(h == h[k])
        if tied.size > 1:
            k = int(tied[np.lexsort((j[tied], i[tied]))[0]])
        if h[k] > best or (int(i[k]), int(j[k])) < (best_i, best_j):
            best, best_i, best_j = float(h[k]), int(i[k]), int(j[k])

    # Incumbent: the longest window with the largest integral (on even steps, the best of
    # the windows of length W).
    first = int(np.argmax(c[jmax] - c[:owned]))
    if lags[first] == 0:  # no window holds any area: any window will do
        first = int(np.argmax(lags))
    consider(np.array([first]), jmax[first:first + 1])

    # Tiles of windows: starts i in [i0, i1], lags k = j - i in [k0, k1], halved
    # each level. Lags rather than ends keep a tile's windows of nearly one length.
    peak = float(np.max(a)) ** 2.5  # a window's mean is at most the largest sample
    size = 1 << max(0, int(np.ceil(np.log2(max(2, kmax)))) - 2)
    starts = np.arange(0, owned, size)
    ends = np.minimum(starts + size - 1, owned - 1)
    reach = np.maximum.reduceat(lags, starts)  # longest lag of any start in the block
    count = (reach + size - 1) // size  # lag blocks [1, size], [size + 1, 2 size], ...
    i0, i1 = np.repeat(starts, count), np.repeat(ends, count)
    k0 = (np.arange(count.sum()) - np.repeat(np.cumsum(count) - count, count)) * size + 1
    k1 = k0 + size - 1
    while i0.size:
        # A tile's windows have integrals <= c[i1 + k1] - c[i0] (|a| >= 0, ends
        # within reach), lengths >= t[i0 + k0] - t[i1] and >= k0 shortest steps,
        # and lengths <= t[i1 + k1] - t[i0] with means <= the largest sample.
        top = np.minimum(i1 + k1, jmax[i1])
        shortest = np.maximum(np.maximum(t[np.minimum(i0 + k0, n - 1)] - t[i1], 0.0), k0 * step)
        with np.errstate(divide="ignore", over="ignore", invalid="ignore"):  # steps of 1e-300 s: inf, a true bound
            bound = np.fmin((c[top] - c[i0]) ** 2.5 / shortest ** 1.5, (t[top] - t[i0]) * peak)
        few = min(64, bound.size)
        pick = np.argpartition(bound, bound.size - few)[bound.size - few:]
        pick = pick[i0[pick] + k0[pick] <= jmax[i0[pick]]]
        consider(i0[pick], np.minimum(i0[pick] + k1[pick], jmax[i0[pick]]))
        keep = bound >= best * (1.0 - _PRUNE_RTOL)
        i0, i1, k0, k1 = i0[keep], i1[keep], k0[keep], k1[keep]
        single = (i0 == i1) & (k0 == k1)
        ok = single & (i0 + k0 <= jmax[i0])
        consider(i0[ok], i0[ok] + k0[ok])
        i0, i1, k0, k1 = i0[~single], i1[~single], k0[~single], k1[~single]
        # Halve both sides (a side of one sample or lag stays whole).
        im, km = (i0 + i1) // 2, (k0 + k1) // 2
        ia = np.concatenate([i0, i0, im + 1, im + 1])
        ib = np.concatenate([im, im, i1, i1])
        ka = np.concatenate([k0, km + 1, k0, km + 1])
        kb = np.concatenate([km, k1, km, k1])
        live = (ia <= ib) & (ka <= kb) & (ia + ka <= jmax[ib])
        i0, i1, k0, k1 = ia[live], ib[live], ka[live], kb[live]
    return best, best_i, best_j
