"""The artefact guard: how many samples hold a measure's peak (docs/artefacts.md).

A physics engine with rigid contacts stops a body within a step or two, so a peak can be
one or two samples tall, scaling with the step (HIC as dt^-1.5) rather than with the fall.
For each measure's peak window this module counts the samples inside it and finds how few
of them carry half of the window's integral; a peak held up by one or two samples gets a
note and a warning naming the likely cause and the remedy. That warning is on by default;
``guard=True`` (``--guard``) adds the support of every measure and the sampling against its
channel class, ``guard=False`` (``--no-guard``) turns the check off.
"""

from __future__ import annotations

import numpy as np

from injurycli.core.filters import RECOMMENDED_RATE_FACTOR
from injurycli.core.reasons import Note

ARTEFACT_SAMPLES = 2
"""A peak whose window integral is carried half by this many samples or fewer is suspect."""


def peak_support(t: np.ndarray, v: np.ndarray, t0: float, t1: float) -> tuple[int, int, float]:
    """``(samples, held, share)`` of a peak window ``[t0, t1]``.

    ``samples`` is the number of samples inside the window; each sample's weight is its
    value times half of each adjacent step inside the window (its trapezoid share);
    ``held`` is the fewest samples whose weights reach half of the window's integral and
    ``share`` the largest single sample's part of it.

    Examples
    --------
    A flat 10 ms plateau at 0.1 ms holds half of its integral in 50 samples; a one-sample
    spike carries almost all of its window:

    >>> t = np.arange(201) * 1e-4
    >>> peak_support(t, np.ones(201), 0.005, 0.015)[:2]
    (101, 50)
    >>> v = np.zeros(201); v[100] = 1000.0
    >>> n, held, share = peak_support(t, v, 0.005, 0.015); (n, held, round(share, 3))
    (101, 1, 1.0)
    """
    tol = 1e-9 * max(t1 - t0, 1e-12)
    lo, hi = int(np.searchsorted(t, t0 - tol, "left")), int(np.searchsorted(t, t1 + tol, "right"))
    if hi <= lo:
        return 0, 0, 0.0
    tt, vv = t[lo:hi], np.abs(v[lo:hi])
    steps = np.diff(tt)
    weight = vv * (np.concatenate([[0.0], steps]) + np.concatenate([steps, [0.0]])) / 2
    total = float(weight.sum())
    if total <= 0:
        return hi - lo, 0, 0.0
    ordered = np.sort(weight)[::-1]
    held = int(np.searchsorted(np.cumsum(ordered), 0.5 * total * (1 - 1e-12)) + 1)
    return hi - lo, held, float(ordered[0] / total)


def half_peak_span(t: np.ndarray, v: np.ndarray, at: float) -> tuple[float, float]:
    """The span around the peak at time ``at`` where ``|v|`` stays at or above half of it,
    from the last sample below half before it to the first one after (the rise and the fall
    included): the support of an instantaneous criterion's peak (Nij, the tibia index).

    Examples
    --------
    >>> t = np.arange(7) * 1e-3
    >>> half_peak_span(t, np.array([0, 1, 3, 4, 3, 1, 0.0]), 0.003)
    (0.001, 0.005)
    """
    k = int(np.searchsorted(t, at))
    below = np.flatnonzero(np.abs(v) < 0.5 * abs(v[k]))
    left = below[below < k]
    right = below[below > k]
    lo = int(left[-1]) if left.size else 0
    hi = int(right[0]) if right.size else t.size - 1
    return float(t[lo]), float(t[hi])


def guard_notes(samples: int, held: int, share: float, *, cfc: float | None, rate: float,
                report_support: bool) -> list[Note]:
    """The guard's notes on one measure: an artefact note when the peak is held by
    :data:`ARTEFACT_SAMPLES` samples or fewer; with ``report_support`` also its window's
    support and sampling below ``10 x cfc``."""
    notes: list[Note] = []
    if report_support:
        notes.append(Note("peak-support", samples=samples, held=held, share=share))
    if 0 < held <= ARTEFACT_SAMPLES:
        notes.append(Note("peak-artefact", samples=samples, held=held, share=share))
    if report_support and cfc is not None and rate < RECOMMENDED_RATE_FACTOR * cfc:
        notes.append(Note("undersampled", cfc=cfc, rate=rate))
    return notes
