"""Checks of a whole log against the criteria in force (pure numpy; no files).

The arrays themselves are checked once, by the core
(:mod:`injurycli.core.checks`, through :class:`~injurycli.core.character.CharacterCheck`);
here is what needs the log and the criteria together: whether its sampling is
fine enough for the windows of the measures it supplies. Errors are
:class:`~injurycli.core.errors.LogError`, naming the file and the channel, so
that the CLI prints one line such as::

    fall.h5: time: sampling too coarse: a step of 0.002 s at sample 1 ...
"""

from __future__ import annotations

from dataclasses import field
from typing import Callable, Iterable

import numpy as np

from injurycli.core.records import record
from injurycli.core import checks
from injurycli.core.checks import at as _at
from injurycli.core.criteria import Criterion
from injurycli.core.errors import InputArrayError, LogError
from injurycli.core.reasons import Note


def _as_log_error(exc: InputArrayError, file: str) -> LogError:
    return LogError(exc.message, file=file, key=exc.key)


def check_quaternions(q: np.ndarray, time: np.ndarray, *, file: str, key: str,
                      tolerance: float = checks.QUATERNION_TOLERANCE) -> None:
    """:func:`injurycli.core.checks.check_quaternions` as a log's error naming ``file``."""
    try:
        checks.check_quaternions(q, time, key, tolerance)
    except InputArrayError as exc:
        raise _as_log_error(exc, file) from None


@record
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


@record
class Steps:
    """What the sampling check reads of a log's steps ``t[i + 1] - t[i]``.

    Attributes
    ----------
    max_step : float, s
        The longest step.
    argmax : int
        The first longest step's index i.
    first_above : callable (limit s) -> (int, float)
        The first step index whose step is longer than ``limit``, and that step (s).
    at : callable (sample index) -> str
        ``sample i (t = ... s)``, for messages.
    """

    max_step: float
    argmax: int
    first_above: Callable[[float], tuple[int, float]]
    at: Callable[[int], str]

    @classmethod
    def of(cls, time: np.ndarray) -> "Steps":
        """The steps of a whole time channel (N,) s."""
        steps = np.diff(time)
        i = int(np.argmax(steps))
        def first_above(limit: float) -> tuple[int, float]:
            k = int(np.flatnonzero(steps > limit)[0])
            return k, float(steps[k])

        return cls(float(steps[i]), i, first_above, lambda sample: _at(time, sample))


def step_limit(window: float) -> float:
    """The longest step a window of ``window`` s allows (half of it; a step of exactly half passes)."""
    return 0.5 * window * (1 + 1e-9)


def check_sampling(time: np.ndarray | Steps, criteria: Iterable[Criterion], *, file: str, key: str = "time",
                   allow_coarse: bool = False) -> Sampling:
    """Fail if any step is longer than half the shortest enabled window.

    Parameters
    ----------
    time : (N,) float, s, or Steps
        Checked, strictly increasing (or its :class:`Steps`, for a log read in chunks).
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
    steps = time if isinstance(time, Steps) else Steps.of(time)
    max_step = steps.max_step
    enabled = [c for c in criteria if c.enabled]
    result = Sampling(max_step=max_step)
    if not enabled:
        return result
    coarse = [c for c in enabled if max_step > step_limit(c.window)]
    if not coarse:
        return result
    shortest = min(coarse, key=lambda c: c.window)
    if not allow_coarse:
        first, step = steps.first_above(step_limit(shortest.window))
        where = steps.at(first + 1)
        raise LogError(
            f"sampling too coarse: a step of {step:.6g} s at {where} is longer than half the "
            f"shortest enabled window ({shortest.id}, {shortest.window:g} s); record at a finer step, "
            "disable the measure in the schema's criteria, or allow coarse sampling (--allow-coarse)",
            file=file, key=key)
    ids = ", ".join(c.id for c in coarse)
    where = steps.at(steps.argmax + 1)
    result.warnings.append(f"sampling coarser than half the window of {ids}: longest step {max_step:.6g} s "
                           f"at {where}; those measures are unreliable")
    for c in coarse:
        result.notes[c.id] = Note("coarse-sampling", max_step=max_step, window=c.window)
    return result
