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

from typing import TYPE_CHECKING, Literal

import numpy as np

from injurycli.core.records import record
from injurycli.core.errors import InputArrayError
from injurycli.core.window import WINDOW_RTOL, check_time, cumulative_integral, window_max_checked

if TYPE_CHECKING:  # pragma: no cover - annotations only
    from numpy.typing import ArrayLike

HIC15 = 0.015
"""Longest window of HIC15, s (FMVSS 208; IARV 700)."""
HIC36 = 0.036
"""Longest window of HIC36, s (FMVSS 208; IARV 1000)."""

_PRUNE_RTOL = 1e-9  # keep blocks whose bound is within this of the best: rounding slack
_STEPS_RTOL = 1e-12  # far more than the few roundings between a sum of steps and a difference of times
_TINY = 1e-200  # below this a bound's powers may underflow: no pruning against a best this small


@record(frozen=True)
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
    if not (np.min(a) >= 0 and np.max(a) < np.inf):  # NaN fails both
        raise InputArrayError("resultant acceleration must be finite and >= 0", key="acceleration")
    if not window > 0:
        raise InputArrayError(f"window must be > 0, found {window}", key="window")
    if mode not in ("standard", "fixed"):
        raise InputArrayError(f"unknown HIC mode {mode!r} (known: standard, fixed)", key="hic")
    return hic_checked(t, a, window, mode)


def hic_checked(t: np.ndarray, a: np.ndarray, window: float,
                mode: Literal["standard", "fixed"] = "standard", size: int = 0) -> HicResult:
    """:func:`hic` of inputs already checked: ``t`` (N,) float s, finite and strictly
    increasing; ``a`` (N,) float g, finite and >= 0; ``window`` > 0 s; ``mode`` known;
    ``size``, the values of the caller's whole computation, as for
    :func:`~injurycli.core.window.window_max_rows`."""
    if mode == "fixed":
        r = window_max_checked(t, a, window, size=size)
        return HicResult(window * r.average ** 2.5, r.t0, r.t1, r.short)
    return _hic_standard(t, a, window, size)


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


def _uniform_lag(t: np.ndarray, limit: float, steps: tuple[float, float] | None = None) -> int | None:
    """m when every start i's last j with t[j] - t[i] <= limit is min(i + m, N - 1), else None;
    ``steps``: the smallest and largest of ``np.diff(t)``, when known."""
    n = t.size
    if steps is not None:
        # t[i + k] - t[i] is the sum of k steps: within a few roundings of k times the
        # smallest and the largest. Where those settle it no slice of t is needed.
        m = int(min(limit / (steps[1] * (1.0 + _STEPS_RTOL)), n - 1))
        if m * steps[1] * (1.0 + _STEPS_RTOL) <= limit and (m == n - 1 or (m + 1) * steps[0] * (1.0 - _STEPS_RTOL) > limit):
            return m
    # On near-uniform steps a guess from the mean step is usually right. Keep it where the
    # criterion itself confirms it: t[j] - t[i] never falls as j grows nor rises as i grows
    # (in floating point too), so the extremes of contiguous slices settle it for every i.
    m = int(min(limit * (n - 1) / (t[-1] - t[0]), n - 1))
    if m < 0 or (m > 0 and not (np.max(t[m:] - t[:n - m]) <= limit and t[-1] - t[n - m] <= limit)):
        return None
    return m if m == n - 1 or np.min(t[m + 1:] - t[:n - m - 1]) > limit else None


def _last_within(t: np.ndarray, limit: float) -> np.ndarray:
    """For each start i, the last j with t[j] - t[i] <= limit (as the brute force computes it)."""
    m = _uniform_lag(t, limit)
    if m is not None:
        return np.minimum(np.arange(m, t.size + m), t.size - 1)
    return _searched_ends(t, limit)


def _searched_ends(t: np.ndarray, limit: float) -> np.ndarray:
    """:func:`_last_within` on any steps."""
    n = t.size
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


def _hic_standard(t: np.ndarray, a: np.ndarray, window: float, size: int = 0) -> HicResult:
    steps = np.diff(t)
    found = hic_search(t, a, cumulative_integral(t, a, steps, size), window, steps=steps)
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


class _Starts:
    """The windows a search covers: starts i < ``owned``, each with its last end within W
    (``steps``: ``numpy.diff(t)``)."""

    def __init__(self, t: np.ndarray, window: float, owned: int, steps: np.ndarray) -> None:
        self.n, self.owned = t.size, owned
        limit = window * (1.0 + WINDOW_RTOL)
        self.step = float(np.min(steps))
        self.m = _uniform_lag(t, limit, (self.step, float(np.max(steps))))  # then no table of ends
        self.jmax = None if self.m is not None else _searched_ends(t, limit)[:owned]
        self.kmax = self.m if self.jmax is None else int(np.max(self.jmax - np.arange(owned)))

    def end(self, i: np.ndarray) -> np.ndarray:
        """The last end within W of each start ``i``."""
        return np.minimum(i + self.m, self.n - 1) if self.jmax is None else self.jmax[i]

    def first_start(self, j: int) -> int:
        """The first start whose last end is ``j`` or later."""
        return max(0, j - self.m) if self.jmax is None else int(np.searchsorted(self.jmax, j))

    def reach(self, c: np.ndarray, lag: int) -> np.ndarray:
        """(owned,) The integral of each start i's window to ``min(i + lag, end(i))``: no window
        from i of at most ``lag`` steps holds more (|a| >= 0 and c never falls, in floating
        point too)."""
        owned = self.owned
        if self.jmax is not None:
            return c[np.minimum(np.arange(lag, owned + lag), self.jmax)] - c[:owned]
        inside = max(0, min(owned, c.size - lag))  # starts whose window ends at i + lag (lag <= m)
        out = np.empty(owned)
        np.subtract(c[lag:lag + inside], c[:inside], out=out[:inside])
        np.subtract(c[-1], c[inside:owned], out=out[inside:])
        return out


def _incumbent(s: _Starts, best: _Best, i: int) -> None:
    """A good window to prune against: from start ``i`` (that of the longest window with the
    largest integral) the best end, then the best start for that end, and once more."""
    for _ in range(2):
        j = np.arange(i + 1, int(s.end(np.array([i]))[0]) + 1)
        best.consider(np.full(j.size, i), j)
        i = np.arange(s.first_start(best.j), min(best.j, s.owned))
        best.consider(i, np.full(i.size, best.j))
        i = best.i


_DENSE = 4096  # tiles holding this many windows in all are evaluated window by window
_FEW = 1024  # split tiles into at most this many, unless in two each way makes more
_SWEEP = 16  # a lag range whose tiles this wide cover a quarter of the starts is swept


class _Search:
    """The tiles of windows of one search and their bounds (see the module's docstring).

    A tile is the windows of starts i in [i0, i0 + ds) and lags k = j - i in [k0, k0 + dk),
    ds and dk powers of two, i0 a multiple of ds and k0 - 1 of dk; ds = dk, or ds = 1 (the
    tiles of one start). Lags rather than ends keep a tile's windows of nearly one length.
    """

    def __init__(self, t: np.ndarray, a: np.ndarray, c: np.ndarray, s: _Starts,
                 longest: np.ndarray, best: _Best, levels: int) -> None:
        self.t, self.c, self.s, self.best = t, c, s, best
        self.step = s.step
        self.peak = float(np.max(a))  # a window's mean is at most the largest sample
        self.longest, self.levels = longest, levels
        self.most: list[np.ndarray] | None = None  # the reach of each aligned block of starts

    def prune(self, i0: np.ndarray, k0: np.ndarray, ds: int, dk: int) -> tuple[np.ndarray, np.ndarray]:
        """The tiles that may hold a window as good as the best so far."""
        t, c, s = self.t, self.c, self.s
        i1 = np.minimum(i0 + (ds - 1), s.owned - 1)
        # A tile's windows have integrals I <= c[i1 + k1] - c[i0] and <= its starts' reach,
        # lengths L >= t[i0 + k0] - t[i1], >= k0 shortest steps and >= I / the largest sample
        # (their mean is no larger), and L <= t[i1 + k1] - t[i0]: HIC = I**2.5 / L**1.5.
        last = s.end(i1)
        top = np.minimum(i1 + (k0 + (dk - 1)), last)
        area = np.minimum(c[top] - c[i0], self.reach(i0, ds))
        shortest = np.maximum(np.maximum(t[np.minimum(i0 + k0, s.n - 1)] - t[i1], 0.0), k0 * self.step)
        with np.errstate(divide="ignore", over="ignore", invalid="ignore"):  # steps of 1e-300 s: inf, a true bound
            bound = np.fmin(np.fmin(area ** 2.5 / shortest ** 1.5, area * self.peak ** 1.5),
                            (t[top] - t[i0]) * self.peak ** 2.5)
        keep = (bound >= self.least()) & (i0 + k0 <= last)
        return i0[keep], k0[keep]

    def least(self) -> float:
        """The smallest bound a tile may have and still hold a window as good as the best."""
        return self.best.value * (1.0 - _PRUNE_RTOL) if self.best.value >= _TINY else 0.0

    def reach(self, i0: np.ndarray, ds: int) -> np.ndarray | float:
        """The largest reach (``longest``) of the starts [i0, i0 + ds) of each tile: from a
        table of every aligned block's once the tiles are many, else from the starts."""
        if ds >= self.s.kmax:  # the first tiles: bounding them by their own integral is enough
            return np.inf
        if self.most is None and i0.size * ds * 8 < self.s.owned:
            return self.longest[np.minimum(i0[:, None] + np.arange(ds), self.s.owned - 1)].max(axis=1)
        if self.most is None:
            self.most = _block_maxima(self.longest, self.levels)
        return self.most[ds.bit_length() - 1][i0 // ds]

    def sweep(self, k0: int, dk: int) -> np.ndarray:
        """The starts whose windows of lags [k0, k0 + dk) may hold one as good as the best so
        far, by the integral of each start's own window of k0 + dk - 1 steps."""
        # prune()'s first two bounds for a tile of one start as thresholds on that integral,
        # lowered a little for their own rounding.
        least = self.least()
        if least == 0.0:
            return np.arange(self.s.owned)
        with np.errstate(divide="ignore", over="ignore", invalid="ignore"):
            least = np.float64(least)
            enough = np.fmax((least * (k0 * self.step) ** 1.5) ** 0.4, least / self.peak ** 1.5) * (1.0 - 1e-12)
        if np.isnan(enough):
            return np.arange(self.s.owned)
        return np.flatnonzero(self.s.reach(self.c, k0 + dk - 1) >= enough)

    def descend(self, i0: np.ndarray, k0: np.ndarray, ds: int, dk: int) -> None:
        """Prune the tiles and split the rest, level by level; evaluate the few left."""
        while i0.size:
            if 1 < ds <= _SWEEP:
                i0, k0 = self._sweep_dense(i0, k0, ds, dk)
            i0, k0 = self.prune(i0, k0, ds, dk)
            if ds * dk == 1 or i0.size * ds * dk <= _DENSE:
                break
            split = 2  # in two each way, or more while the children stay few: fewer levels
            while split < dk and i0.size * (2 * split) ** (2 if ds > 1 else 1) <= _FEW:
                split *= 2
            dk //= split
            if ds > 1:
                ds //= split
                di, dj = np.repeat(np.arange(split) * ds, split), np.tile(np.arange(split) * dk, split)
            else:
                di, dj = np.zeros(split, dtype=int), np.arange(split) * dk
            i0, k0 = (i0[:, None] + di).ravel(), (k0[:, None] + dj).ravel()
            live = (i0 < self.s.owned) & (k0 <= self.s.kmax)
            i0, k0 = i0[live], k0[live]
        self.evaluate(i0, k0, ds, dk)

    def _sweep_dense(self, i0: np.ndarray, k0: np.ndarray, ds: int, dk: int) -> tuple[np.ndarray, np.ndarray]:
        """Lag ranges whose tiles cover a quarter of the starts or more, start by start (one
        pass over the starts beats bounding that many tiles); the other tiles."""
        rows = (k0 - 1) // dk
        swept = np.flatnonzero(np.bincount(rows) * (4 * ds) >= self.s.owned)
        for row in swept:
            k = int(row) * dk + 1
            starts = self.sweep(k, dk)
            self.descend(starts, np.full(starts.size, k), 1, dk)
        if swept.size == 0:
            return i0, k0
        rest = ~np.isin(rows, swept)
        return i0[rest], k0[rest]

    def evaluate(self, i0: np.ndarray, k0: np.ndarray, ds: int, dk: int) -> None:
        """Every window of the tiles, exactly."""
        d = np.arange(ds * dk)
        i = (i0[:, None] + d // dk).ravel()
        k = (k0[:, None] + d % dk).ravel()
        ok = i < self.s.owned
        i, k = i[ok], k[ok]
        ok = i + k <= self.s.end(i)
        self.best.consider(i[ok], i[ok] + k[ok])


def hic_search(t: np.ndarray, a: np.ndarray, c: np.ndarray, window: float,
               owned: int | None = None, *, steps: np.ndarray | None = None) -> tuple[float, int, int] | None:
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
    steps : (N - 1,) float, s, optional
        ``numpy.diff(t)``, when already known.

    Returns
    -------
    (value, i, j) or None
        The largest HIC (g**2.5 s) and its window's sample indices into ``t``; of equal
        values the first window (smallest i, then j); None when no two samples are within W.
    """
    s = _Starts(t, window, t.size if owned is None else owned, np.diff(t) if steps is None else steps)
    if s.kmax == 0:
        return None
    longest = s.reach(c, s.kmax)
    first = int(np.argmax(longest))
    if longest[first] == 0.0:  # no window holds any area: all are 0, the first is the answer
        first = int(np.argmax(s.end(np.arange(s.owned)) > np.arange(s.owned)))
        return 0.0, first, first + 1
    best = _Best(t, c)
    _incumbent(s, best, first)
    levels = int(np.ceil(np.log2(max(2, s.kmax)))) + 1  # tiles from one as wide as kmax
    search = _Search(t, a, c, s, longest, best, levels)
    i0 = np.arange(0, s.owned, 1 << (levels - 1))
    search.descend(i0, np.ones_like(i0), 1 << (levels - 1), 1 << (levels - 1))
    return best.value, best.i, best.j
