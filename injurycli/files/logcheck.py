"""Validate a log's arrays before scoring (pure numpy; no files).

Each check raises a :class:`~injurycli.core.errors.LogError` whose key is the
channel and whose message names, where it applies, the first bad sample and
its time, so that the CLI prints one line such as::

    fall.h5: bodies/head/acceleration: not finite (nan) at sample 41 (t = 0.041 s)
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Iterable

import numpy as np

from injurycli.core.criteria import Criterion
from injurycli.core.errors import InputArrayError, LogError
from injurycli.core.reasons import Note
from injurycli.core.window import check_time as core_check_time

QUATERNION_TOLERANCE = 0.01
"""How far from 1 a quaternion's length may be before the log is rejected
(engines write unit quaternions; the core renormalises small drift)."""


def _at(time: np.ndarray | None, i: int) -> str:
    if time is None or i >= len(time):
        return f"sample {i}"
    return f"sample {i} (t = {time[i]:.6g} s)"


def check_numeric(arr: np.ndarray, *, file: str, key: str) -> None:
    """Reject arrays whose dtype is not a number type (strings, booleans, compounds).

    Examples
    --------
    >>> check_numeric(np.array(["a"]), file="x.h5", key="time")
    Traceback (most recent call last):
    ...
    injurycli.core.errors.LogError: x.h5: time: wrong dtype: expected numbers, found <U1
    """
    if arr.dtype.kind not in "fiu":
        raise LogError(f"wrong dtype: expected numbers, found {arr.dtype}", file=file, key=key)


def check_time(time: np.ndarray, *, file: str, key: str = "time") -> np.ndarray:
    """Check the time channel: (N,) numbers, N >= 2, finite, strictly increasing.

    Parameters
    ----------
    time : (N,) array, in the log's time unit
        As read.

    Returns
    -------
    (N,) float64 array

    Examples
    --------
    >>> check_time(np.array([0.0, 0.1, 0.1, 0.3]), file="x.csv")
    Traceback (most recent call last):
    ...
    injurycli.core.errors.LogError: x.csv: time: not strictly increasing at sample 2 (t = 0.1 s, after 0.1 s)
    """
    time = np.asarray(time)
    check_numeric(time, file=file, key=key)
    try:
        return core_check_time(time, key)
    except InputArrayError as exc:
        raise LogError(exc.message, file=file, key=key) from None


def check_series(arr: np.ndarray, width: int, time: np.ndarray, *, file: str, key: str) -> np.ndarray:
    """Check one (N, width) channel: numbers, the right shape and length, all finite.

    Parameters
    ----------
    arr : array
        As read from the log.
    width : int
        3 for vectors, 4 for quaternions.
    time : (N,) float, s
        The checked time channel, for the length and to name bad samples.

    Returns
    -------
    (N, width) float64 array

    Examples
    --------
    >>> t = np.array([0.0, 0.5, 1.0])
    >>> check_series(np.array([[0, 0, 1], [0, np.inf, 1], [0, 0, 1]]), 3, t,
    ...              file="x.h5", key="bodies/head/acceleration")
    Traceback (most recent call last):
    ...
    injurycli.core.errors.LogError: x.h5: bodies/head/acceleration: not finite (inf) at sample 1 (t = 0.5 s)
    >>> check_series(np.zeros((2, 3)), 3, t, file="x.h5", key="joints/neck/force_on_child")
    Traceback (most recent call last):
    ...
    injurycli.core.errors.LogError: x.h5: joints/neck/force_on_child: has 2 samples, time has 3
    """
    arr = np.asarray(arr)
    check_numeric(arr, file=file, key=key)
    n = time.shape[0]
    if arr.ndim != 2 or arr.shape[1] != width:
        found = arr.shape
        raise LogError(f"wrong shape: expected ({n}, {width}), found {found}", file=file, key=key)
    if arr.shape[0] != n:
        raise LogError(f"has {arr.shape[0]} samples, time has {n}", file=file, key=key)
    arr = arr.astype(float)
    finite = np.isfinite(arr)
    if not finite.all():
        i = int(np.flatnonzero(~finite.all(axis=1))[0])
        value = arr[i][~finite[i]][0]
        raise LogError(f"not finite ({value}) at {_at(time, i)}", file=file, key=key)
    return arr


def check_quaternions(q: np.ndarray, time: np.ndarray, *, file: str, key: str,
                      tolerance: float = QUATERNION_TOLERANCE) -> None:
    """Reject quaternions whose length is further than ``tolerance`` from 1.

    Examples
    --------
    >>> t = np.array([0.0, 0.5])
    >>> check_quaternions(np.array([[1.0, 0, 0, 0], [0.5, 0, 0, 0]]), t, file="x.h5",
    ...                   key="bodies/head/orientation")
    Traceback (most recent call last):
    ...
    injurycli.core.errors.LogError: x.h5: bodies/head/orientation: quaternion far from unit length (|q| = 0.5) at sample 1 (t = 0.5 s)
    """
    norm = np.linalg.norm(np.clip(q, -2.0, 2.0), axis=1)  # clipped: no overflow, and still far from 1
    bad = np.flatnonzero(np.abs(norm - 1.0) > tolerance)
    if bad.size:
        i = int(bad[0])
        size = f"{norm[i]:.6g}"
        if np.any(np.abs(q[i]) > 2.0):
            size = f"more than 2, a component {q[i][np.argmax(np.abs(q[i]))]:.6g}"
        raise LogError(f"quaternion far from unit length (|q| = {size}) at {_at(time, i)}",
                       file=file, key=key)


@dataclass
class Sampling:
    """What the sampling check found.

    Attributes
    ----------
    max_step : float, s
        The longest step between samples.
    warnings : list of str
        For the report (coarse sampling allowed).
    notes : dict of measure id -> Note
        For each measure whose window is shorter than twice the longest step.
    """

    max_step: float
    warnings: list[str] = field(default_factory=list)
    notes: dict[str, Note] = field(default_factory=dict)


def check_sampling(time: np.ndarray, criteria: Iterable[Criterion], *, file: str, key: str = "time",
                   allow_coarse: bool = False) -> Sampling:
    """Fail if any step is longer than half the shortest enabled window.

    Parameters
    ----------
    time : (N,) float, s
        Checked, strictly increasing.
    criteria : iterable of Criterion
        The table in force; only enabled measures count.
    allow_coarse : bool
        Warn and note the affected measures instead of failing.

    Examples
    --------
    >>> from injurycli.core.criteria import default_criteria
    >>> t = np.arange(0, 0.1, 0.002)
    >>> check_sampling(t, default_criteria(), file="x.h5")
    Traceback (most recent call last):
    ...
    injurycli.core.errors.LogError: x.h5: time: sampling too coarse: a step of 0.002 s at sample 1 (t = 0.002 s) is longer than half the shortest enabled window (D_C, 0.003 s); record at a finer step, disable the measure in the schema's criteria, or allow coarse sampling (--allow-coarse)
    >>> s = check_sampling(t, default_criteria(), file="x.h5", allow_coarse=True)
    >>> sorted(s.notes)
    ['D_C', 'D_FPL', 'D_FPR', 'D_PE']
    """
    steps = np.diff(time)
    i = int(np.argmax(steps))
    max_step = float(steps[i])
    enabled = [c for c in criteria if c.enabled]
    result = Sampling(max_step=max_step)
    if not enabled:
        return result
    # A tolerance so that a step of exactly half a window (1.5 ms for 3 ms) passes.
    coarse = [c for c in enabled if max_step > 0.5 * c.window * (1 + 1e-9)]
    if not coarse:
        return result
    shortest = min(coarse, key=lambda c: c.window)
    first = int(np.flatnonzero(steps > 0.5 * shortest.window * (1 + 1e-9))[0])
    if not allow_coarse:
        where = _at(time, first + 1)
        raise LogError(
            f"sampling too coarse: a step of {steps[first]:.6g} s at {where} is longer than half the "
            f"shortest enabled window ({shortest.id}, {shortest.window:g} s); record at a finer step, "
            "disable the measure in the schema's criteria, or allow coarse sampling (--allow-coarse)",
            file=file, key=key)
    ids = ", ".join(c.id for c in coarse)
    where = _at(time, i + 1)
    result.warnings.append(f"sampling coarser than half the window of {ids}: longest step {max_step:.6g} s "
                           f"at {where}; those measures are unreliable")
    for c in coarse:
        result.notes[c.id] = Note("coarse-sampling", max_step=max_step, window=c.window)
    return result
