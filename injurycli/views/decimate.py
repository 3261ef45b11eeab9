"""Fewer points to draw a long signal, without hiding its peaks: min and max per pixel."""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:  # pragma: no cover - annotations only
    from numpy.typing import ArrayLike


def minmax_decimate(time: ArrayLike, values: ArrayLike, pixels: int) -> tuple[np.ndarray, np.ndarray]:
    """Keep, in each of ``pixels`` equal spans of time, the samples holding its minimum and maximum.

    A line drawn through the kept samples covers, in every pixel column, the same
    range of values as one drawn through all of them, so no peak is hidden. The
    first and last samples are kept; the kept samples are in time order and are
    samples of the input (never averages). Signals of at most ``2 * pixels``
    samples are returned as they are.

    Parameters
    ----------
    time : (N,) float, s
        Increasing sample times.
    values : (N,) float
        The signal.
    pixels : int
        The width of the drawing, in pixel columns (>= 1).

    Returns
    -------
    (M,) float, (M,) float
        The kept times and values, ``M <= 2 * pixels + 2``.

    Examples
    --------
    >>> t = np.arange(10.0)
    >>> v = np.array([0, 5, 1, 1, 1, 1, -3, 1, 1, 0.0])
    >>> tt, vv = minmax_decimate(t, v, 2)
    >>> tt.tolist(), vv.tolist()
    ([0.0, 1.0, 5.0, 6.0, 9.0], [0.0, 5.0, 1.0, -3.0, 0.0])
    """
    t = np.asarray(time, dtype=float)
    v = np.asarray(values, dtype=float)
    if pixels < 1:
        raise ValueError(f"pixels must be >= 1, found {pixels}")
    n = t.size
    if n <= 2 * pixels:
        return t, v
    edges = np.linspace(t[0], t[-1], pixels + 1)
    starts = np.unique(np.searchsorted(t, edges[:-1], side="left"))
    starts = starts[starts < n]
    ends = np.append(starts[1:], n)
    index = np.arange(n)
    lo = np.minimum.reduceat(v, starts)
    hi = np.maximum.reduceat(v, starts)
    counts = ends - starts
    first_lo = np.minimum.reduceat(np.where(v == np.repeat(lo, counts), index, n), starts)
    first_hi = np.minimum.reduceat(np.where(v == np.repeat(hi, counts), index, n), starts)
    keep = np.unique(np.concatenate([[0, n - 1], first_lo, first_hi]))
    return t[keep], v[keep]
