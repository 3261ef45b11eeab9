"""The checks a character's arrays pass once, at the boundary (docs/model.md §9).

Each check raises :class:`~injurycli.core.errors.InputArrayError` keyed by the
channel or field and naming, where it applies, the first bad sample and its
time. :func:`injurycli.core.character.character_arrays` runs them for logs
(the files layer turns the error into a :class:`~injurycli.core.errors.LogError`
naming the file) and for in-memory arrays alike; after it, nothing re-checks.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike

from injurycli.core.errors import InputArrayError
from injurycli.core.rotation import row_norm

QUATERNION_TOLERANCE = 0.01
"""How far from 1 a quaternion's length may be before it is rejected (engines
write unit quaternions; small drift is renormalised)."""


def at(time: np.ndarray | None, i: int, offset: int = 0) -> str:
    """``sample i (t = ... s)``, for messages: ``i`` indexes ``time``, whose first sample is
    sample ``offset`` of the log (a chunk of a streamed log, docs/streaming.md)."""
    if time is None or i >= len(time):
        return f"sample {offset + i}"
    return f"sample {offset + i} (t = {time[i]:.6g} s)"


def check_numeric(arr: np.ndarray, key: str) -> None:
    """Reject arrays whose dtype is not a number type (strings, booleans, compounds).

    Examples
    --------
    >>> check_numeric(np.array(["a"]), "time")
    Traceback (most recent call last):
    ...
    injurycli.core.errors.InputArrayError: time: wrong dtype: expected numbers, found <U1
    """
    check_dtype(arr.dtype, key)


def check_dtype(dtype: np.dtype, key: str) -> None:
    """:func:`check_numeric` of a dtype alone."""
    if dtype.kind not in "fiu":
        raise InputArrayError(f"wrong dtype: expected numbers, found {dtype}", key=key)


def check_time(time: ArrayLike, key: str = "time", *, offset: int = 0,
               before: float | None = None) -> np.ndarray:
    """Return ``time`` as a float (N,) array, N >= 2, finite and strictly increasing.

    A chunk of a log's time (samples from ``offset`` on) is checked with ``before``, the
    checked time of the sample before it (``-inf`` for the log's first chunk): then one
    sample is enough (the log's length is checked apart), and it must come after ``before``.

    Examples
    --------
    >>> check_time([0.0, 0.1, 0.1])
    Traceback (most recent call last):
    ...
    injurycli.core.errors.InputArrayError: time: not strictly increasing at sample 2 (t = 0.1 s, after 0.1 s)
    """
    t = np.asarray(time)
    check_numeric(t, key)
    t = t.astype(float, copy=False)
    check_time_layout(t.dtype, t.shape, key)
    if before is None and t.size < 2:
        raise InputArrayError(f"needs at least 2 samples, found {t.size}", key=key)
    bad = np.flatnonzero(~np.isfinite(t))
    if bad.size:
        i = int(bad[0])
        raise InputArrayError(f"not finite ({t[i]}) at sample {offset + i}", key=key)
    steps = np.diff(t) if before is None else np.diff(t, prepend=before)
    bad = np.flatnonzero(steps <= 0)
    if bad.size:
        i = int(bad[0]) + (1 if before is None else 0)
        previous = t[i - 1] if i > 0 else before
        raise InputArrayError(f"not strictly increasing at sample {offset + i} (t = {t[i]:.6g} s, "
                              f"after {previous:.6g} s)", key=key)
    return t


def check_time_layout(dtype: np.dtype, shape: tuple[int, ...], key: str = "time") -> None:
    """The time channel's dtype and shape (a number type, (N,)), checked before its values."""
    check_dtype(dtype, key)
    if len(shape) != 1:
        raise InputArrayError(f"wrong shape: expected (N,), found {shape}", key=key)


def check_layout(dtype: np.dtype, shape: tuple[int, ...], width: int, n: int, key: str) -> None:
    """A channel's dtype and shape as stored: numbers, (n, width); ``n`` is the time's length.

    Checked for every channel before its values (:func:`check_series`; a streamed log's
    channels, from their layout alone, before any value is read).
    """
    check_dtype(dtype, key)
    if len(shape) != 2 or shape[1] != width:
        raise InputArrayError(f"wrong shape: expected ({n}, {width}), found {shape}", key=key)
    if shape[0] != n:
        raise InputArrayError(f"has {shape[0]} samples, time has {n}", key=key)


def check_series(value: ArrayLike, width: int, time: np.ndarray, key: str, *, copy: bool = True,
                 offset: int = 0, layout: bool = True, quantity: str | None = None) -> np.ndarray:
    """One (N, width) channel: numbers, the right shape and length, all finite (and plausible).

    Parameters
    ----------
    value : array
        As given or read.
    width : int
        3 for vectors, 4 for quaternions.
    time : (N,) float, s
        The checked time, for the length and to name bad samples.
    copy : bool
        False: a float64 ``value`` is returned itself, not copied.
    offset : int
        The log's index of ``time[0]`` (a chunk of a streamed log), for messages.
    layout : bool
        Check the dtype and shape (:func:`check_layout`); False for a chunk of a streamed
        log, whose layout was checked whole.
    quantity : str, optional
        Also check the values, as they are (in SI), against the plausibility bound of this
        quantity (:func:`~injurycli.core.plausible.check_plausible`, same message). A channel
        whose largest and smallest values are within the bound is finite and plausible: the
        two reductions are the whole check; only a channel failing them is looked at sample
        by sample, non-finite values reported first.

    Returns
    -------
    (N, width) float64 array, a copy unless ``copy`` is False (the caller may scale it in place)

    Examples
    --------
    >>> t = np.array([0.0, 0.5, 1.0])
    >>> check_series([[0, 0, 1], [0, np.inf, 1], [0, 0, 1]], 3, t, "bodies/head/acceleration")
    Traceback (most recent call last):
    ...
    injurycli.core.errors.InputArrayError: bodies/head/acceleration: not finite (inf) at sample 1 (t = 0.5 s)
    >>> check_series(np.zeros((2, 3)), 3, t, "joints/neck/force_on_child")
    Traceback (most recent call last):
    ...
    injurycli.core.errors.InputArrayError: joints/neck/force_on_child: has 2 samples, time has 3
    """
    arr = np.asarray(value)
    if layout:
        check_layout(arr.dtype, arr.shape, width, time.shape[0], key)
    arr = arr.astype(float, copy=copy)
    if quantity is not None:
        from injurycli.core.plausible import bounds, check_plausible  # plausible imports this module

        limit = bounds()[quantity]
        if arr.size == 0 or (arr.max() <= limit and arr.min() >= -limit):  # False for NaN: then look closer
            return arr
    finite = np.isfinite(arr)
    if not finite.all():
        i = int(np.flatnonzero(~finite.all(axis=1))[0])
        raise InputArrayError(f"not finite ({arr[i][~finite[i]][0]}) at {at(time, i, offset)}", key=key)
    if quantity is not None:
        check_plausible(arr, quantity, time=time, key=key, offset=offset)
    return arr


def check_quaternions(q: np.ndarray, time: np.ndarray, key: str,
                      tolerance: float = QUATERNION_TOLERANCE, *, offset: int = 0) -> np.ndarray:
    """Reject finite quaternions (N, 4) whose length is further than ``tolerance`` from 1.

    Returns
    -------
    (N,) float
        Each row's length (:func:`~injurycli.core.rotation.row_norm`), for
        :func:`~injurycli.core.rotation.to_wxyz` to normalise with.

    Examples
    --------
    >>> t = np.array([0.0, 0.5])
    >>> check_quaternions(np.array([[1.0, 0, 0, 0], [0.5, 0, 0, 0]]), t, "bodies/head/orientation")
    Traceback (most recent call last):
    ...
    injurycli.core.errors.InputArrayError: bodies/head/orientation: quaternion far from unit length (|q| = 0.5) at sample 1 (t = 0.5 s)
    """
    with np.errstate(over="ignore"):  # a length past 1e154 overflows to inf: far from 1 all the same
        norm = row_norm(q)
    # The rows furthest from 1 are the longest and the shortest (rounding is monotonic): if
    # they are within the tolerance, all are; else find the first row that is not.
    if norm.size == 0 or (norm.max() - 1.0 <= tolerance and 1.0 - norm.min() <= tolerance):
        return norm
    bad = np.flatnonzero(np.abs(norm - 1.0) > tolerance)
    if bad.size:
        i = int(bad[0])
        size = f"{norm[i]:.6g}"  # a row within 2 of 0 in every component: its length did not overflow
        if np.any(np.abs(q[i]) > 2.0):
            size = f"more than 2, a component {q[i][np.argmax(np.abs(q[i]))]:.6g}"
        raise InputArrayError(f"quaternion far from unit length (|q| = {size}) at {at(time, i, offset)}",
                              key=key)
    return norm


def check_mass(value: float, key: str) -> float:
    """A mass in kg: finite and > 0."""
    if not (np.isfinite(value) and value > 0):
        raise InputArrayError(f"must be > 0, found {value}", key=key)
    return float(value)


def check_axis(value: ArrayLike, key: str) -> np.ndarray:
    """A (3,) direction, returned as a unit vector."""
    arr = np.asarray(value, dtype=float)
    if arr.shape != (3,):
        raise InputArrayError(f"expected shape (3,), found {arr.shape}", key=key)
    if not np.all(np.isfinite(arr)) or not np.any(arr):
        raise InputArrayError("must be a finite non-zero vector", key=key)
    with np.errstate(over="ignore"):
        norm = float(np.linalg.norm(arr))
    if not np.isfinite(norm):  # components past 1e154: only the direction counts, so scale first
        arr = arr / np.max(np.abs(arr))
        norm = float(np.linalg.norm(arr))
    return arr / norm


def check_axis_rows(aw: np.ndarray, time: np.ndarray, key: str, *, offset: int = 0) -> np.ndarray:
    """(N, 3) finite directions over time, returned as unit rows (no row may be zero)."""
    scale = np.max(np.abs(aw), axis=1)
    zero = np.flatnonzero(scale == 0)
    if zero.size:
        raise InputArrayError(f"zero-length axis at {at(time, int(zero[0]), offset)}", key=key)
    aw = aw / scale[:, None]  # only its direction counts; now free of overflow
    return aw / np.linalg.norm(aw, axis=1, keepdims=True)
