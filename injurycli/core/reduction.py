"""Reductions: how a measure's signal v(t) becomes its one peak value.

A :class:`Reduction` is a value a measure declares (docs/model.md §2 and
"HIC"). It is called with the checked time (N,) s, the signal (N,) in the
measure's unit, the window length w (s) and the scoring :class:`Options`, and
returns a :class:`Peak` in the measure's unit. Two are built in:
:data:`WINDOW_AVERAGE` (paper eq. 1) and :data:`HIC` (standard or fixed form,
as ``Options.hic`` says). A new reduction (a clip, a filtered average) is one
function wrapped in :class:`Reduction`; nothing else needs to know about it.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Callable, Literal

from injurycli.core.records import record

if TYPE_CHECKING:  # numpy is imported with the kernels, when a reduction first runs
    import numpy as np

    from injurycli.core.window import TimeGrid

HicMode = Literal["standard", "fixed"]
HIC_MODES: tuple[str, ...] = ("standard", "fixed")


@record(frozen=True)
class Options:
    """Scoring options a reduction may read.

    Attributes
    ----------
    hic : {"standard", "fixed"}
        The HIC form (docs/model.md §3).
    guard : bool or None
        The artefact guard (docs/artefacts.md): None (default) notes and warns of a peak
        held up by one or two samples; True also reports each peak window's support and
        the sampling against the channel class; False checks nothing.
    grid : TimeGrid or None
        The :class:`~injurycli.core.window.TimeGrid` of the time the reductions are given,
        when one character's measures share it (its steps and uniform lags found once).
    size : int
        The values all of a character's reductions read together (samples x measures):
        what :func:`~injurycli.core.jit.worth` weighs, since loading the compiled kernels
        is repaid, or not, over the whole scoring rather than one measure.
    """

    hic: HicMode = "standard"
    guard: bool | None = None
    grid: TimeGrid | None = None
    size: int = 0


@record(frozen=True)
class Peak:
    """A reduced signal.

    Attributes
    ----------
    value : float
        The peak in the measure's unit (a window average, a HIC value, ...).
    t0, t1 : float, s
        Where it is: the window, or HIC's (t1, t2).
    short : bool
        The log is shorter than the window; the missing time counted as zero.
    """

    value: float
    t0: float
    t1: float
    short: bool = False


ReduceFn = Callable[["np.ndarray", "np.ndarray", float, Options], Peak]


@record(frozen=True)
class Reduction:
    """A named reduction.

    Parameters
    ----------
    name : str
        Shown in the criteria listing (``"window-average"``, ``"hic"``).
    reduce : callable (time (N,) s, signal (N,), window s, Options) -> Peak
        Time is checked (finite, strictly increasing); the signal is finite.
    to_level : callable (value, duration s) -> float, optional
        For a reduction whose peak is not itself a level of the signal (a HIC): the
        level of the signal that, averaged over a window of that duration, gives
        ``value``. None (the default) when the peak is such a level (an average, a clip).
    uses_window : bool
        False for a reduction that ignores the window (an instantaneous peak, a duration
        curve): the criteria listing then shows no window for its measures.

    Examples
    --------
    The peak sample, ignoring the window (a made-up reduction):

    >>> import numpy as np
    >>> peak = Reduction("peak", lambda t, v, w, o: Peak(float(v.max()), float(t[0]), float(t[-1])))
    >>> peak(np.array([0.0, 1.0]), np.array([2.0, 3.0]), 0.5, Options()).value
    3.0
    """

    name: str
    reduce: ReduceFn
    to_level: Callable[[float, float], float] | None = None
    uses_window: bool = True

    def __call__(self, time: np.ndarray, signal: np.ndarray, window: float, options: Options) -> Peak:
        return self.reduce(time, signal, window, options)

    @property
    def peak_is_level(self) -> bool:
        """True when the peak is a level of the signal (in its unit), as for an average."""
        return self.to_level is None

    def level(self, value: float, window: tuple[float, float]) -> float:
        """The level of the signal that a peak (or an IARV) ``value`` stands for over ``window``.

        Parameters
        ----------
        value : float
            A peak or an IARV, in the measure's unit.
        window : (float, float), s
            The peak window ``(t0, t1)``.

        Returns
        -------
        float
            In the signal's unit: ``value`` itself for an average or a clip; for a HIC the
            mean |a| (g) over a window of that length whose HIC is ``value``.

        Examples
        --------
        >>> round(HIC.level(1500.0, (0.0, 0.015)), 9), WINDOW_AVERAGE.level(30.0, (0.0, 0.003))
        (100.0, 30.0)
        """
        if self.to_level is None:
            return value
        return self.to_level(value, window[1] - window[0])


def _window_average(t: np.ndarray, v: np.ndarray, window: float, options: Options) -> Peak:
    from injurycli.core.window import window_max_checked

    grid = options.grid if options.grid is not None and options.grid.t is t else None
    w = window_max_checked(t, v, window, grid, options.size)
    return Peak(w.average, w.t0, w.t1, w.short)


def _hic(t: np.ndarray, v: np.ndarray, window: float, options: Options) -> Peak:
    from injurycli.core.hic import hic_checked

    h = hic_checked(t, v, window, options.hic, options.size)
    return Peak(h.value, h.t1, h.t2, h.short)


def _hic_level(value: float, duration: float) -> float:
    from injurycli.core.hic import hic_mean

    return hic_mean(value, duration)


WINDOW_AVERAGE = Reduction("window-average", _window_average)
"""The largest average of v over a window of length w (paper eq. 1)."""

HIC = Reduction("hic", _hic, _hic_level)
"""The Head Injury Criterion of v in g with longest (or fixed) window w (paper eq. 2)."""
