"""The windowed measure D(v, w, c) of paper eq. 1, exact on uneven time steps.

``D = max over t0 of (1 / (c w)) * integral of v over [t0, t0 + w]``.

The signal is the straight line joining the samples, and the integral is exact
for it: the trapezoid rule between samples, and the interpolated value where a
window edge falls between two samples. Candidate windows start at a sample or
end at a sample, fully inside the log (docs/model.md §2), so that every implementation
agrees. For uniform sampling with w a whole number of steps this is the usual
sliding trapezoid sum. (Where both edges of the continuous optimum fall inside
steps, e.g. a window narrower than a sharp peak's two neighbouring steps, the
candidates can miss it by a fraction of a step's contribution.)
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

import numpy as np

from injurycli.core import jit
from injurycli.core.records import record
from injurycli.core.checks import check_time  # noqa: F401  (the public kernels check their inputs)
from injurycli.core.errors import InputArrayError
from injurycli.core.workspace import work

if TYPE_CHECKING:  # pragma: no cover - annotations only
    from numpy.typing import ArrayLike

WINDOW_RTOL = 1e-9
"""Relative tolerance on a window's length when comparing it with the log."""


@record(frozen=True)
class WindowMax:
    """The largest window average of a signal.

    Attributes
    ----------
    average : float
        Peak window average, in the signal's unit (``integral / w``).
    t0, t1 : float, s
        The window, ``t1 = t0 + w``.
    short : bool
        True when the log is shorter than ``w`` (the missing time counted as zero).
    """

    average: float
    t0: float
    t1: float
    short: bool = False

    def measure(self, iarv: float) -> float:
        """Return the normalised measure ``average / iarv`` (paper eq. 1)."""
        return self.average / iarv


class TimeGrid:
    """What every windowed measure of one character reads of its checked time, computed once:
    the steps and, per window length, :func:`uniform_lag`.

    Parameters
    ----------
    t : (N,) float, s
        Checked sample times (:func:`check_time`), not changed while the grid is in use.
    """

    def __init__(self, t: np.ndarray) -> None:
        self.t = t
        self._steps: np.ndarray | None = None
        self._lags: dict[float, int | None] = {}

    @property
    def steps(self) -> np.ndarray:
        """``numpy.diff(t)``, (N - 1,) s."""
        if self._steps is None:
            self._steps = np.diff(self.t)
        return self._steps

    def lag(self, window: float) -> int | None:
        """:func:`uniform_lag` of ``t`` and ``window``."""
        if window not in self._lags:
            self._lags[window] = uniform_lag(self.t, window)
        return self._lags[window]


def cumulative_integral(t: np.ndarray, v: np.ndarray, steps: np.ndarray | None = None, size: int = 0) -> np.ndarray:
    """Trapezoid cumulative integral of the piecewise-linear signal.

    Parameters
    ----------
    t : (N,) float, s
    v : (..., N) float
        One signal, or rows of signals sharing ``t``.
    steps : (N - 1,) float, s, optional
        ``numpy.diff(t)``, when already known (:attr:`TimeGrid.steps`).
    size : int, optional
        The values of the caller's whole computation, as for :func:`window_max_rows`.

    Returns
    -------
    (..., N) float
        ``C[..., i]`` = integral of v from ``t[0]`` to ``t[i]``; ``C[..., 0] = 0``.

    Examples
    --------
    >>> cumulative_integral(np.array([0.0, 1.0, 3.0]), np.array([0.0, 2.0, 2.0]))
    array([0., 1., 5.])
    """
    return _cumulative_into(t, v, steps, np.empty_like(v, dtype=float), size)


def _cumulative_into(t: np.ndarray, v: np.ndarray, steps: np.ndarray | None, out: np.ndarray,
                     size: int = 0) -> np.ndarray:
    """:func:`cumulative_integral` written into ``out`` (..., N); compiled (:func:`_integrate`)
    where :func:`~injurycli.core.jit.worth` it for ``size`` values (default ``v.size``)."""
    loop = _integrate.compiled(max(size, v.size)) if _plain(t, v) and v.ndim <= 2 and out.flags.c_contiguous else None
    if loop is not None:
        loop(t, v.reshape(-1, t.size), out.reshape(-1, t.size), 1, True)
        return out
    out[..., 0] = 0.0
    with work(1, out[..., 1:].size) as w:
        area = np.add(v[..., 1:], v[..., :-1], dtype=float, out=w.reshape(out[..., 1:].shape))
        area *= 0.5
        area *= np.diff(t) if steps is None else steps  # the trapezoids 0.5 * (v[i+1] + v[i]) * (t[i+1] - t[i]), in place
        np.cumsum(area, axis=-1, out=out[..., 1:])
    return out


def continue_integral(t: np.ndarray, v: np.ndarray, c: np.ndarray, start: int) -> None:
    """Continue a cumulative integral over samples appended to a stretch of a log.

    Parameters
    ----------
    t : (N,) float, s
    v : (B, N) float
    c : (B, N) float
        Holds the log's cumulative integral of ``v`` up to ``c[:, start - 1]``; filled from
        ``start`` on (1 <= ``start``): the trapezoids from ``t[start - 1]`` summed on from that
        integral one at a time, as ``numpy.cumsum`` over ``[carry, trapezoids]`` (the streamed
        scans' arithmetic, which equals the whole log's).
    """
    loop = _integrate.compiled(v[:, start:].size) if _plain(t, v) else None
    if loop is not None:
        loop(t, v, c, start, False)
        return
    area = c[:, start:]
    np.add(v[:, start:], v[:, start - 1:-1], out=area)
    area *= 0.5
    area *= np.diff(t[start - 1:])
    np.cumsum(c[:, start - 1:], axis=1, out=c[:, start - 1:])


def integral_to(t: np.ndarray, v: np.ndarray, c: np.ndarray, x: np.ndarray) -> np.ndarray:
    """Integral of the piecewise-linear signal from ``t[0]`` to each time ``x``.

    Parameters
    ----------
    t : (N,) float
        Sample times (s).
    v, c : (..., N) float
        Values, and :func:`cumulative_integral` of them (rows share ``t``).
    x : (M,) float, s
        Times within ``[t[0], t[-1]]``.
    """
    k, k1, tk, tk1 = step_of(t, x)
    dx = x - tk
    vk = v[..., k]
    vx = vk + (v[..., k1] - vk) * (dx / (tk1 - tk))
    return c[..., k] + 0.5 * dx * (vk + vx)


Index = np.ndarray | slice
"""Indices of samples: an integer array, or a slice where they are consecutive."""


def step_of(t: np.ndarray, x: np.ndarray) -> tuple[Index, Index, np.ndarray, np.ndarray]:
    """The step of ``t`` that holds each time ``x``, and the times that bound it.

    Parameters
    ----------
    t : (N,) float, s
        Strictly increasing, N >= 2.
    x : (M,) float, s
        Finite times.

    Returns
    -------
    k, k1 : Index
        ``k`` = ``numpy.searchsorted(t, x, side="right") - 1`` clipped to ``[0, N - 2]``,
        and ``k1`` = ``k + 1``: as slices where the steps are consecutive (each a step on
        from the one before, as a window's ends are on a uniform grid), so that the values
        at them are views, not gathers.
    t_k, t_k1 : (M,) float, s
        ``t[k]`` and ``t[k1]``.

    Notes
    -----
    ``k`` is guessed from the mean step, which is right everywhere on a uniform grid,
    and kept where ``t`` confirms it (``t[k] <= x < t[k + 1]``, either side open at the
    ends); only the times guessed wrong are searched for, so any grid gives the search's
    steps. A sample log's windows ask this of nearly every sample, and the search and the
    gathers were a tenth of scoring it.

    Examples
    --------
    >>> step_of(np.array([0.0, 1.0, 3.0]), np.array([-1.0, 0.5, 1.0, 2.0, 3.0, 4.0]))[0]
    array([0, 0, 1, 1, 1, 1])
    >>> step_of(np.array([0.0, 1.0, 2.0, 3.0]), np.array([0.5, 1.5, 2.5]))[:2]
    (slice(0, 3, None), slice(1, 4, None))
    """
    last = t.size - 2
    k = np.clip((x - t[0]) * (last + 1) / (t[-1] - t[0]), 0, last).astype(np.intp)
    tk, tk1 = t[k], t[k + 1]
    wrong = ((tk > x) & (k > 0)) | ((tk1 <= x) & (k < last))
    if wrong.any():
        at = np.flatnonzero(wrong)
        k[at] = np.clip(np.searchsorted(t, x[at], side="right") - 1, 0, last)
        tk[at], tk1[at] = t[k[at]], t[k[at] + 1]
    if k.size and k[-1] - k[0] == k.size - 1 and (k.size < 3 or bool(np.all(np.diff(k) == 1))):
        first = int(k[0])
        return slice(first, first + k.size), slice(first + 1, first + 1 + k.size), tk, tk1
    return k, k + 1, tk, tk1


def window_max(time: ArrayLike, values: ArrayLike, window: float) -> WindowMax:
    """Largest average of a signal over a window of length ``window``.

    Parameters
    ----------
    time : (N,) float, s
        Strictly increasing sample times; steps may be uneven.
    values : (N,) float
        The signal v(t), any unit; linear between samples.
    window : float, s
        The window length w > 0.

    Returns
    -------
    WindowMax
        The peak average and where it is. A log shorter than ``w`` gives its one
        window ``[t[0], t[0] + w]`` with the missing time counted as zero, and
        ``short=True``.

    Examples
    --------
    A 10 ms rectangular pulse of 5 units, seen through a 20 ms window, averages 2.5:

    >>> t = np.linspace(0.0, 0.1, 1001)
    >>> v = np.where((t >= 0.04) & (t <= 0.05), 5.0, 0.0)
    >>> r = window_max(t, v, 0.020)
    >>> round(r.average, 6)
    2.525
    """
    t = check_time(time)
    v = np.asarray(values, dtype=float)
    if v.shape != t.shape:
        raise InputArrayError(f"expected shape {t.shape}, found {v.shape}", key="values")
    if not window > 0:
        raise InputArrayError(f"window must be > 0, found {window}", key="window")
    return window_max_checked(t, v, window)


def window_max_checked(t: np.ndarray, v: np.ndarray, window: float, grid: TimeGrid | None = None,
                       size: int = 0) -> WindowMax:
    """:func:`window_max` of inputs already checked: ``t`` (N,) float s, finite and
    strictly increasing, ``v`` (N,) float, ``window`` > 0 s (the scoring core's case);
    ``grid``, :class:`TimeGrid` of ``t``, shared by a character's measures; ``size`` as
    for :func:`window_max_rows`."""
    average, t0, short = window_max_rows(t, v[None, :], window, grid, size)
    return WindowMax(float(average[0]), float(t0[0]), float(t0[0] + window), short=bool(short))


def uniform_lag(t: np.ndarray, window: float) -> int | None:
    """The whole number of steps m that spans ``window`` everywhere on ``t``, or None.

    m is returned when every ``t[i + m] - t[i]`` equals ``window`` to
    :data:`WINDOW_RTOL` (uniform steps and a window of whole steps): then the
    windows starting and ending at samples are the same windows.

    Examples
    --------
    >>> uniform_lag(np.arange(11) * 0.001, 0.003), uniform_lag(np.arange(11) * 0.001, 0.0035)
    (3, None)
    """
    n = t.size
    m = int(round(window * (n - 1) / (t[-1] - t[0])))
    if m < 1 or m > n - 1:
        return None
    span = t[m:] - t[:-m]
    span -= window
    if np.max(np.abs(span)) > WINDOW_RTOL * window:
        return None
    return m


def window_max_rows(t: np.ndarray, v: np.ndarray, window: float, grid: TimeGrid | None = None,
                    size: int = 0) -> tuple[np.ndarray, np.ndarray, bool]:
    """:func:`window_max` of B signals sharing checked sample times, in one pass.

    Parameters
    ----------
    t : (N,) float, s
        Checked sample times (:func:`check_time`).
    v : (B, N) float
    window : float, s
    grid : TimeGrid, optional
        Of ``t``, when several calls share it (its steps and lags computed once).
    size : int, optional
        The values the caller's whole computation runs kernels over, when more than
        ``v.size`` (one character's measures): what :func:`~injurycli.core.jit.worth` weighs.

    Returns
    -------
    average : (B,) float
        Each row's peak window average.
    t0 : (B,) float, s
        Where each row's peak window starts.
    short : bool
        The log is shorter than the window (then ``average`` is the whole
        integral over ``window``).

    On uniform steps with a window of whole steps (:func:`uniform_lag`) this is one
    sliding difference of the cumulative integral; otherwise the candidate windows
    start or end at a sample with the other edge interpolated. Where numba is worth
    loading (:mod:`~injurycli.core.jit`) each is one compiled loop, with the same result.
    """
    with work(*v.shape) as c:  # the cumulative integral, kept for no longer than this call
        return _window_max(t, v, window, grid, c, max(size, v.size))


def _plain(t: np.ndarray, v: np.ndarray) -> bool:
    """Whether the compiled loops take these arrays (float64, as numpy computes)."""
    return t.dtype == np.float64 and v.dtype == np.float64


def _window_max(t: np.ndarray, v: np.ndarray, window: float, grid: TimeGrid | None,
                c: np.ndarray, size: int) -> tuple[np.ndarray, np.ndarray, bool]:
    """:func:`window_max_rows` with the cumulative integral written into ``c`` (B, N)."""
    tol = WINDOW_RTOL * window
    short = t[-1] - t[0] < window - tol
    m = None if short else uniform_lag(t, window) if grid is None else grid.lag(window)
    rows = np.arange(v.shape[0])
    if m is not None:
        with work(v.shape[0], t.size - m) as sums:
            loop = _integrate_lags.compiled(size) if _plain(t, v) else None
            if loop is not None:  # the integral and its sliding difference in one loop
                loop(t, v, c, m, sums)
            else:
                _cumulative_into(t, v, None if grid is None else grid.steps, c)
                np.subtract(c[:, m:], c[:, :-m], out=sums)
            a = np.argmax(sums, axis=1)
            return sums[rows, a] / window, t[a], False
    _cumulative_into(t, v, None if grid is None else grid.steps, c, size)
    if short:
        return c[:, -1] / window, np.full(v.shape[0], t[0]), True
    count = int(np.count_nonzero(t + window <= t[-1] + tol))  # the starts: a prefix, t increases
    bounded = bool(np.min(v) >= 0)
    ia, a, _ = start_window_max(t, v, c, 0, count, window, t[-1], bounded=bounded, size=size)
    first_end = int(np.searchsorted(t, t[0] + window - tol, side="left"))
    ib, b, _ = end_window_max(t, v, c, first_end, t.size, window, t[0], bounded=bounded, size=size)
    use_start = ia >= ib
    t0 = np.where(use_start, t[a], np.maximum(t[b] - window, t[0]))
    return np.where(use_start, ia, ib) / window, t0, False


BLOCK = 64
"""The compiled scans bound candidate windows this many at a time (:func:`start_window_max`)."""


def start_window_max(t: np.ndarray, v: np.ndarray, c: np.ndarray, lo: int, count: int, window: float,
                     end: float, least: np.ndarray | None = None, bounded: bool = False,
                     size: int = 0) -> tuple[np.ndarray, np.ndarray, int]:
    """The largest integral of the windows starting at the samples ``t[lo:lo + count]``.

    Parameters
    ----------
    t : (N,) float, s
    v, c : (B, N) float
        Values and their :func:`cumulative_integral` (of the whole log, or continued:
        :func:`continue_integral`).
    lo, count : int
        The first start and how many (``count`` > 0).
    window : float, s
    end : float, s
        The log's last time: a window ends at ``min(t[i] + window, end)``, within ``t``.
    least : (B,) float, optional
        Each row's best so far, elsewhere: windows that cannot beat it need not be evaluated.
    bounded : bool
        Every value of ``v`` is >= 0, so ``c`` never falls and a block of windows integrates
        no more than ``c`` across it (with a margin for rounding): compiled, blocks of
        :data:`BLOCK` that cannot beat ``least`` or the best found are skipped.
    size : int, optional
        As for :func:`window_max_rows`.

    Returns
    -------
    top : (B,) float
        Each row's first largest ``integral_to(min(t[i] + window, end)) - c[:, i]`` as
        ``numpy.argmax`` finds it, among the windows evaluated: the largest of all of them
        wherever it beats ``least``.
    at : (B,) int
        Its start ``i``.
    evaluated : int
        Windows evaluated, all rows.
    """
    rows = v.shape[0]
    loop = _scan.compiled(max(size, rows * count)) if _plain(t, v) else None
    if loop is None:
        ends_at = np.minimum(t[lo:lo + count] + window, end)
        sums = integral_to(t, v, c, ends_at) - c[:, lo:lo + count]
        k = np.argmax(sums, axis=1)
        return sums[np.arange(rows), k], lo + k, sums.size
    return _run_scan(loop, t, v, c, lo, count, window, end, False, least, bounded)


def end_window_max(t: np.ndarray, v: np.ndarray, c: np.ndarray, lo: int, hi: int, window: float,
                   first: float, least: np.ndarray | None = None, bounded: bool = False,
                   size: int = 0) -> tuple[np.ndarray, np.ndarray, int]:
    """:func:`start_window_max` of the windows ending at the samples ``t[lo:hi]``
    (``hi`` > ``lo``), each starting at ``max(t[j] - window, first)`` (``first``: the log's
    first time): ``top`` the first largest ``c[:, j] - integral_to(...)``, at its end ``j``."""
    rows = v.shape[0]
    loop = _scan.compiled(max(size, rows * (hi - lo))) if _plain(t, v) else None
    if loop is None:
        starts_at = np.maximum(t[lo:hi] - window, first)
        sums = c[:, lo:hi] - integral_to(t, v, c, starts_at)
        k = np.argmax(sums, axis=1)
        return sums[np.arange(rows), k], lo + k, sums.size
    return _run_scan(loop, t, v, c, lo, hi - lo, window, first, True, least, bounded)


def _run_scan(loop: Any, t: np.ndarray, v: np.ndarray, c: np.ndarray, lo: int, count: int, window: float,
              edge: float, ends: bool, least: np.ndarray | None, bounded: bool) -> tuple[np.ndarray, np.ndarray, int]:
    """Run the compiled scan (:func:`_scan`)."""
    rows = v.shape[0]
    top, at, done = np.empty(rows), np.empty(rows, dtype=np.int64), np.zeros(1, dtype=np.int64)
    least = np.full(rows, -np.inf) if least is None else np.asarray(least, dtype=float)
    loop(t, v, c, lo, count, window, edge, ends, bounded, least, top, at, done)
    return top, at, int(done[0])


def sums_compiled(values: int) -> bool:
    """Whether :func:`start_window_max` and :func:`end_window_max` run compiled over
    ``values`` values (then they skip what cannot beat the best themselves)."""
    return _scan.compiled(values) is not None


# The compiled loops. Each does numpy's operations of the reference above in the same order
# (a + b is b + a in IEEE arithmetic; numpy's cumsum is sequential); the largest is the first
# of equal ones, and a NaN, if any, counts as the largest, as for numpy.argmax.

@jit.kernel
def _integrate(t, v, c, start, fresh):  # pragma: no cover - compiled
    """c[r, i] for i >= start from c[r, start - 1], rows of ``v`` (B, N) over ``t`` (N,); ``fresh``
    (start 1): c[r, 0] = 0 and c[r, 1] the first trapezoid itself, as numpy.cumsum gives it."""
    n = t.size
    for r in range(v.shape[0]):
        i = start
        if fresh:
            c[r, 0] = 0.0
            if n < 2:
                continue
            c[r, 1] = ((v[r, 1] + v[r, 0]) * 0.5) * (t[1] - t[0])
            i = 2
        s = c[r, i - 1]
        for i in range(i, n):
            s = s + ((v[r, i] + v[r, i - 1]) * 0.5) * (t[i] - t[i - 1])
            c[r, i] = s


@jit.kernel
def _integrate_lags(t, v, c, m, sums):  # pragma: no cover - compiled
    """:func:`_integrate` from the first sample, then ``sums[r, i] = c[r, i + m] - c[r, i]``
    (0 < m < N; ``sums`` (B, N - m))."""
    n = t.size
    for r in range(v.shape[0]):
        c[r, 0] = 0.0
        s = ((v[r, 1] + v[r, 0]) * 0.5) * (t[1] - t[0])
        c[r, 1] = s
        for i in range(2, n):
            s = s + ((v[r, i] + v[r, i - 1]) * 0.5) * (t[i] - t[i - 1])
            c[r, i] = s
        for i in range(n - m):
            sums[r, i] = c[r, i + m] - c[r, i]


# A scan's window values are evaluated as integral_to does it; a block of BLOCK windows is skipped,
# when the signal is >= 0, if the integral across it (with stream.py's rounding margin) cannot
# beat the row's best so far: a skipped window is never the first largest.

@jit.kernel
def _scan(t, v, c, lo, count, w, edge, ends, bounded, least, top, at, done):  # pragma: no cover - compiled
    """:func:`start_window_max`'s loop over the starts ``lo <= i < lo + count`` (``ends`` False:
    windows to ``min(t[i] + w, edge)``), or :func:`end_window_max`'s over the ends (``ends``
    True: windows from ``max(t[i] - w, edge)``); ``done[0]``: windows evaluated."""
    n = t.size
    for r in range(v.shape[0]):
        p, p2, k, best, bar = 0, 0, -1, 0.0, least[r]
        for q0 in range(0, count, BLOCK):
            q1 = min(q0 + BLOCK, count)
            if bounded and bar > -np.inf:
                # from the sample before the block's first start to its last end (ends), or from
                # its first start to the sample after its last end
                x = max(t[lo + q0] - w, edge) if ends else min(t[lo + q1 - 1] + w, edge)
                while p2 < n and t[p2] <= x:
                    p2 += 1
                j = min(max(p2 - 1, 0), n - 2)
                a, b = (j, lo + q1 - 1) if ends else (lo + q0, j + 1)
                reach = c[r, b] - c[r, a]
                reach += 1e-12 * (abs(reach) + abs(c[r, b])) + 1e-300
                if reach <= bar:
                    continue
            done[0] += q1 - q0
            for i in range(lo + q0, lo + q1):
                x = max(t[i] - w, edge) if ends else min(t[i] + w, edge)
                while p < n and t[p] <= x:  # numpy.searchsorted(t, x, side="right"): x never falls
                    p += 1
                j = min(max(p - 1, 0), n - 2)
                dx = x - t[j]
                vj = v[r, j]
                vx = vj + (v[r, j + 1] - vj) * (dx / (t[j + 1] - t[j]))
                part = c[r, j] + 0.5 * dx * (vj + vx)  # integral_to(x)
                d = c[r, i] - part if ends else part - c[r, i]
                if k < 0 or d > best or (d != d and best == best):  # numpy.argmax: the first NaN
                    best, k = d, i
                    if d > bar:
                        bar = d
        top[r], at[r] = best, k
