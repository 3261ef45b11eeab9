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

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

from injurycli.core.checks import check_time  # noqa: F401  (the public kernels check their inputs)
from injurycli.core.errors import InputArrayError
from injurycli.core.workspace import work

WINDOW_RTOL = 1e-9
"""Relative tolerance on a window's length when comparing it with the log."""


@dataclass(frozen=True)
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


def cumulative_integral(t: np.ndarray, v: np.ndarray, steps: np.ndarray | None = None) -> np.ndarray:
    """Trapezoid cumulative integral of the piecewise-linear signal.

    Parameters
    ----------
    t : (N,) float, s
    v : (..., N) float
        One signal, or rows of signals sharing ``t``.
    steps : (N - 1,) float, s, optional
        ``numpy.diff(t)``, when already known (:attr:`TimeGrid.steps`).

    Returns
    -------
    (..., N) float
        ``C[..., i]`` = integral of v from ``t[0]`` to ``t[i]``; ``C[..., 0] = 0``.

    Examples
    --------
    >>> cumulative_integral(np.array([0.0, 1.0, 3.0]), np.array([0.0, 2.0, 2.0]))
    array([0., 1., 5.])
    """
    return _cumulative_into(t, v, steps, np.empty_like(v, dtype=float))


def _cumulative_into(t: np.ndarray, v: np.ndarray, steps: np.ndarray | None, out: np.ndarray) -> np.ndarray:
    """:func:`cumulative_integral` written into ``out`` (..., N)."""
    out[..., 0] = 0.0
    with work(1, out[..., 1:].size) as w:
        area = np.add(v[..., 1:], v[..., :-1], dtype=float, out=w.reshape(out[..., 1:].shape))
        area *= 0.5
        area *= np.diff(t) if steps is None else steps  # the trapezoids 0.5 * (v[i+1] + v[i]) * (t[i+1] - t[i]), in place
        np.cumsum(area, axis=-1, out=out[..., 1:])
    return out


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
    k = np.clip(np.searchsorted(t, x, side="right") - 1, 0, t.size - 2)
    dx = x - t[k]
    vk = v[..., k]
    vx = vk + (v[..., k + 1] - vk) * (dx / (t[k + 1] - t[k]))
    return c[..., k] + 0.5 * dx * (vk + vx)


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


def window_max_checked(t: np.ndarray, v: np.ndarray, window: float, grid: TimeGrid | None = None) -> WindowMax:
    """:func:`window_max` of inputs already checked: ``t`` (N,) float s, finite and
    strictly increasing, ``v`` (N,) float, ``window`` > 0 s (the scoring core's case);
    ``grid``, :class:`TimeGrid` of ``t``, shared by a character's measures."""
    average, t0, short = window_max_rows(t, v[None, :], window, grid)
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


def window_max_rows(t: np.ndarray, v: np.ndarray, window: float,
                    grid: TimeGrid | None = None) -> tuple[np.ndarray, np.ndarray, bool]:
    """:func:`window_max` of B signals sharing checked sample times, in one pass.

    Parameters
    ----------
    t : (N,) float, s
        Checked sample times (:func:`check_time`).
    v : (B, N) float
    window : float, s
    grid : TimeGrid, optional
        Of ``t``, when several calls share it (its steps and lags computed once).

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
    start or end at a sample with the other edge interpolated.
    """
    with work(*v.shape) as c:  # the cumulative integral, kept for no longer than this call
        return _window_max(t, v, window, grid, _cumulative_into(t, v, None if grid is None else grid.steps, c))


def _window_max(t: np.ndarray, v: np.ndarray, window: float, grid: TimeGrid | None,
                c: np.ndarray) -> tuple[np.ndarray, np.ndarray, bool]:
    """:func:`window_max_rows` given the cumulative integral ``c`` of ``v``."""
    tol = WINDOW_RTOL * window
    if t[-1] - t[0] < window - tol:
        return c[:, -1] / window, np.full(v.shape[0], t[0]), True
    rows = np.arange(v.shape[0])
    m = uniform_lag(t, window) if grid is None else grid.lag(window)
    if m is not None:
        with work(*c[:, m:].shape) as w:
            sums = np.subtract(c[:, m:], c[:, :-m], out=w)
            a = np.argmax(sums, axis=1)
            return sums[rows, a] / window, t[a], False

    # Windows that start at a sample.
    starts = t[t + window <= t[-1] + tol]
    ends_at = np.minimum(starts + window, t[-1])
    ia = integral_to(t, v, c, ends_at) - c[:, : starts.size]
    # Windows that end at a sample.
    first_end = np.searchsorted(t, t[0] + window - tol, side="left")
    ends = t[first_end:]
    starts_at = np.maximum(ends - window, t[0])
    ib = c[:, first_end:] - integral_to(t, v, c, starts_at)

    a, b = np.argmax(ia, axis=1), np.argmax(ib, axis=1)
    use_start = ia[rows, a] >= ib[rows, b]
    best = np.where(use_start, ia[rows, a], ib[rows, b])
    t0 = np.where(use_start, starts[a], starts_at[b])
    return best / window, t0, False
