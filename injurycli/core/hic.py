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
c[i1 + k1] - c[i0] nor above the largest integral of its starts' longest windows
(|a| >= 0: a window holds no more than one that contains it), nor one shorter
than k0 steps, nor one whose mean is above the largest sample: together they
bound every HIC in the tile. Tiles covering all windows up to W are bounded at
once, those that cannot beat the best window found so far are dropped, and the
rest are quartered, level by level, down to tiles of a few windows evaluated
exactly. The result is the maximum a brute force over all sample pairs finds,
bit for bit.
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


def _uniform_lag(t: np.ndarray, limit: float) -> int | None:
    """m when every start i's last j with t[j] - t[i] <= limit is min(i + m, N - 1), else None."""
    n = t.size
    # On near-uniform steps a guess from the mean step is usually right. Keep it where the
    # criterion itself confirms it (t[j] - t[i] never falls as j grows); contiguous slices.
    m = int(min(limit * (n - 1) / (t[-1] - t[0]), n - 1))
    if m >= 0 and bool(np.all(t[m:] - t[:n - m] <= limit)) and bool(np.all(t[-1] - t[n - m:] <= limit)) \
            and bool(np.all(t[m + 1:] - t[:n - m - 1] > limit)):
        return m
    return None


def _last_within(t: np.ndarray, limit: float) -> np.ndarray:
    """For each start i, the last j with t[j] - t[i] <= limit (as the brute force computes it)."""
    return _ends(t, limit, _uniform_lag(t, limit))


def _ends(t: np.ndarray, limit: float, m: int | None) -> np.ndarray:
    """:func:`_last_within`, given :func:`_uniform_lag`'s ``m``."""
    n = t.size
    if m is not None:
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


class _Best:
    """The best window found so far, kept as the brute force would: of equal values the first."""

    def __init__(self, t: np.ndarray, c: np.ndarray) -> None:
        self.t, self.c = t, c
        self.value, self.i, self.j = -np.inf, 0, 1

    def consider(self, i: np.ndarray, j: np.ndarray) -> None:
        """Evaluate windows (i, j) exactly and keep the best."""
        if i.size == 0:
            return
        h = _window_hic(self.t, self.c, i, j)
        k = int(np.argmax(h))
        if h[k] < self.value:
            return
        tied = np.flatnonzero(h == h[k])
        if tied.size > 1:
            k = int(tied[np.lexsort((j[tied], i[tied]))[0]])
        if h[k] > self.value or (int(i[k]), int(j[k])) < (self.i, self.j):
            self.value, self.i, self.j = float(h[k]), int(i[k]), int(j[k])


def _block_maxima(v: np.ndarray, levels: int) -> list[np.ndarray]:
    """``out[l][b]`` = max of ``v`` (>= 0) over the aligned block ``[b 2**l, (b + 1) 2**l)``, for
    l < levels (past its end ``v`` counts as 0)."""
    size = 1 << (levels - 1)
    out = [np.zeros(-(-v.size // size) * size)]
    out[0][:v.size] = v
    for _ in range(levels - 1):
        out.append(np.maximum(out[-1][0::2], out[-1][1::2]))
    return out


def _reach(c: np.ndarray, jmax: np.ndarray, lag: int, m: int | None) -> np.ndarray:
    """(owned,) The integral of each start i's window to ``min(i + lag, jmax[i])``: no window
    from i of at most ``lag`` steps holds more (|a| >= 0 and c never falls, in floating point
    too). ``m``: the uniform lag of ``jmax`` (:func:`_uniform_lag`), or None."""
    owned = jmax.size
    if m is None:
        return c[np.minimum(np.arange(lag, owned + lag), jmax)] - c[:owned]
    inside = max(0, min(owned, c.size - lag))  # starts whose window ends i + lag (lag <= m)
    out = np.full(owned, c[-1])
    out[:inside] = c[lag:lag + inside]
    out -= c[:owned]
    return out


_DENSE = 4  # tiles of this side (16 windows) are evaluated window by window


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
    limit = window * (1.0 + WINDOW_RTOL)
    m = _uniform_lag(t, limit)
    jmax = _ends(t, limit, m)[:owned]  # of the starts owned
    kmax = m if m is not None else int(np.max(jmax - np.arange(owned)))
    if kmax == 0:
        return None
    step = float(np.min(np.diff(t)))
    best = _Best(t, c)
    longest = _reach(c, jmax, kmax, m)
    # Incumbent: the longest window with the largest integral (on even steps, the best of
    # the windows of length W).
    first = int(np.argmax(longest))
    if longest[first] == 0.0:  # no window holds any area: all are 0, the first is the answer
        first = int(np.argmax(jmax > np.arange(owned)))
        return 0.0, first, first + 1
    best.consider(np.array([first]), jmax[first:first + 1])

    # Tiles of windows: starts i in [i0, i0 + s), lags k = j - i in [k0, k0 + s), s a power
    # of two and i0, k0 - 1 multiples of s, quartered each level. Lags rather than ends keep a
    # tile's windows of nearly one length.
    levels = max(1, int(np.ceil(np.log2(max(2, kmax)))) - 1)
    side = 1 << (levels - 1)
    most = _block_maxima(longest, levels)  # the reach of each aligned block of starts
    peak = float(np.max(a)) ** 2.5  # a window's mean is at most the largest sample
    count = -(-kmax // side)
    i0 = np.repeat(np.arange(0, owned, side), count)
    k0 = np.tile(np.arange(count) * side + 1, i0.size // count)
    level = levels - 1
    while i0.size and side > _DENSE:
        i1 = np.minimum(i0 + (side - 1), owned - 1)
        k1 = k0 + (side - 1)
        # A tile's windows have integrals <= c[i1 + k1] - c[i0] and <= its starts' reach,
        # lengths >= t[i0 + k0] - t[i1] and >= k0 shortest steps, and lengths
        # <= t[i1 + k1] - t[i0] with means <= the largest sample.
        top = np.minimum(i1 + k1, jmax[i1])
        area = np.minimum(c[top] - c[i0], most[level][i0 >> level])
        shortest = np.maximum(np.maximum(t[np.minimum(i0 + k0, n - 1)] - t[i1], 0.0), k0 * step)
        with np.errstate(divide="ignore", over="ignore", invalid="ignore"):  # steps of 1e-300 s: inf, a true bound
            bound = np.fmin(area ** 2.5 / shortest ** 1.5, (t[top] - t[i0]) * peak)
        keep = (bound >= best.value * (1.0 - _PRUNE_RTOL)) & (i0 + k0 <= jmax[i1])
        i0, k0 = i0[keep], k0[keep]
        side >>= 1
        level -= 1
        i0 = np.concatenate([i0, i0, i0 + side, i0 + side])
        k0 = np.concatenate([k0, k0 + side, k0, k0 + side])
        live = i0 < owned
        i0, k0 = i0[live], k0[live]
    # The tiles left, window by window.
    d = np.arange(side * side)
    i = (i0[:, None] + d // side).ravel()
    k = (k0[:, None] + d % side).ravel()
    ok = i < owned
    i, k = i[ok], k[ok]
    ok = i + k <= jmax[i]
    best.consider(i[ok], i[ok] + k[ok])
    return best.value, best.i, best.j
