"""The checks a character's arrays pass once, at the boundary (docs/model.md §9).

Each check raises :class:`~injurycli.core.errors.InputArrayError` keyed by the
channel or field and naming, where it applies, the first bad sample and its
time. :func:`injurycli.core.character.character_arrays` runs them for logs
(the files layer turns the error into a :class:`~injurycli.core.errors.LogError`
naming the file) and for in-memory arrays alike; after it, nothing re-checks.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from injurycli.core import jit
from injurycli.core.errors import InputArrayError
from injurycli.core.rotation import row_norm
from injurycli.core.workspace import fresh

if TYPE_CHECKING:  # pragma: no cover - annotations only
    from numpy.typing import ArrayLike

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
                 offset: int = 0, layout: bool = True, quantity: str | None = None,
                 factor: float = 1.0) -> np.ndarray:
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
        False: a float64 ``value`` is returned itself, not copied (scaled in place if
        ``factor`` is not 1).
    offset : int
        The log's index of ``time[0]`` (a chunk of a streamed log), for messages.
    layout : bool
        Check the dtype and shape (:func:`check_layout`); False for a chunk of a streamed
        log, whose layout was checked whole.
    quantity : str, optional
        Also check the values in SI (times ``factor``) against the plausibility bound of this
        quantity (:func:`~injurycli.core.plausible.check_plausible`, same message).
    factor : float
        > 0: the values' unit in SI (a schema's unit factor); the array returned is scaled by it.

    Returns
    -------
    (N, width) float64 array, SI: a copy unless ``copy`` is False

    Notes
    -----
    A channel is finite (and plausible) when its largest magnitude is: that one reduction is
    the whole check, done on the values as given (a float32 log's before their conversion,
    which like a positive factor keeps their order) and, compiled (:func:`_converted`), in
    the conversion's own pass. Only a channel failing it is looked at sample by sample:
    non-finite values reported first (as given), then implausible ones (in SI).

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
    limit = float(np.finfo(np.float64).max)  # within it: finite
    if quantity is not None:
        from injurycli.core.plausible import bounds  # plausible imports this module

        limit = bounds()[quantity]
    out = _converted(arr, copy, factor, limit)
    if out is not None:
        return out
    arr = arr.astype(float, copy=copy)  # a value fails: find the first, as today's messages name it
    finite = np.isfinite(arr)
    if not finite.all():
        i = int(np.flatnonzero(~finite.all(axis=1))[0])
        raise InputArrayError(f"not finite ({arr[i][~finite[i]][0]}) at {at(time, i, offset)}", key=key)
    if factor != 1.0:
        arr = arr * factor
    if quantity is not None:
        from injurycli.core.plausible import check_plausible

        check_plausible(arr, quantity, time=time, key=key, offset=offset)
    return arr


def _converted(arr: np.ndarray, copy: bool, factor: float, limit: float) -> np.ndarray | None:
    """``arr`` as float64 times ``factor`` (> 0), if every value's magnitude in SI is within
    ``limit`` (finite, so the values are); else None. One compiled pass (:func:`_convert_float32`,
    :func:`_largest_float64`) where that is worth it; otherwise numpy's extremes of the values
    as given, then the conversion. Either way the largest magnitude decides: both forms
    pass and fail the same arrays, and convert them to the same numbers."""
    plain = arr.dtype.isnative and arr.dtype in (np.float32, np.float64) and arr.flags.c_contiguous
    loop = None
    if plain and arr.size:
        loop = (_convert_float32 if arr.dtype == np.float32 else _largest_float64).compiled(arr.size)
    if loop is not None:
        flat = arr.reshape(-1)
        if arr.dtype == np.float32:
            out = fresh(arr.shape)
            largest = np.uint32(loop(flat.view(np.uint32), flat, out.reshape(-1), factor)).view(np.float32)
        else:
            largest = np.uint64(loop(flat.view(np.uint64))).view(np.float64)
        if not np.float64(largest) * factor <= limit:  # (NaN: not)
            return None
        if arr.dtype == np.float32:
            return out
    elif arr.dtype.kind == "f" and arr.size:
        hi, lo = arr.max(), arr.min()  # order kept by the conversion and the factor; NaN if any
        if not (np.float64(hi) * factor <= limit and np.float64(lo) * factor >= -limit):
            return None
    out = arr.astype(float, copy=copy)
    if arr.dtype.kind != "f" and out.size:  # integers: always finite; judged once converted
        if not (out.max() * factor <= limit and out.min() * factor >= -limit):
            return None
    if factor != 1.0:
        out = np.multiply(out, factor, out=out if out.flags.writeable else None)
    return out


# The compiled loops. The largest magnitude of IEEE numbers is the largest of their bit
# patterns with the sign bit cleared (as unsigned integers: they order as the magnitudes,
# inf after every finite one and NaN after inf), an integer maximum that compiles to vector
# instructions without reordering any floating-point arithmetic.

@jit.kernel
def _convert_float32(bits, raw, out, factor):  # pragma: no cover - compiled
    """``out = float64(raw) * factor`` (flat arrays); returns the largest of ``bits & 0x7fffffff``
    (``bits``: ``raw`` viewed as uint32)."""
    largest = np.uint32(0)
    magnitude = np.uint32(0x7FFFFFFF)
    for i in range(raw.size):
        out[i] = np.float64(raw[i]) * factor
        b = bits[i] & magnitude
        largest = b if b > largest else largest
    return largest


@jit.kernel
def _largest_float64(bits):  # pragma: no cover - compiled
    """The largest of ``bits & 0x7fff...`` (a flat float64 array viewed as uint64)."""
    largest = np.uint64(0)
    magnitude = np.uint64(0x7FFFFFFFFFFFFFFF)
    for i in range(bits.size):
        b = bits[i] & magnitude
        if b > largest:
            largest = b
    return largest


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
    loop = None
    if q.dtype == np.float64 and q.ndim == 2 and q.shape[1] == 4:
        loop = _quaternion_norms.compiled(q.size)
    # The rows furthest from 1 are the longest and the shortest (rounding is monotonic): if
    # they are within the tolerance, all are; else find the first row that is not.
    if loop is not None and q.shape[0]:
        norm = fresh(q.shape[:1])
        longest, shortest = np.array(loop(q, norm), dtype=np.uint64).view(np.float64)  # NaN if a length is
    else:
        with np.errstate(over="ignore"):  # a length past 1e154 overflows to inf: far from 1 all the same
            norm = row_norm(q)
        longest, shortest = (norm.max(), norm.min()) if norm.size else (1.0, 1.0)
    if longest - 1.0 <= tolerance and 1.0 - shortest <= tolerance:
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


@jit.kernel
def _quaternion_norms(q, norm):  # pragma: no cover - compiled
    """``norm[i]`` = :func:`~injurycli.core.rotation.row_norm` of each row of ``q`` (N, 4), N >= 1
    (the squares summed left to right); returns the largest and the smallest of the lengths'
    bit patterns, sign bit cleared (a NaN length's above every other)."""
    for i in range(q.shape[0]):
        total = q[i, 0] * q[i, 0] + q[i, 1] * q[i, 1]
        total = total + q[i, 2] * q[i, 2]
        total = total + q[i, 3] * q[i, 3]
        norm[i] = np.sqrt(total)
    bits = norm.view(np.uint64)
    magnitude = np.uint64(0x7FFFFFFFFFFFFFFF)
    longest, shortest = np.uint64(0), magnitude
    for i in range(bits.size):
        b = bits[i] & magnitude
        longest = b if b > longest else longest
        shortest = b if b < shortest else shortest
    return longest, shortest
