"""Channel frequency class (CFC) filters of SAE J211-1 and ISO 6487.

A CFC filter is a two-pole Butterworth low-pass run forward and then backward
over the signal (four poles, zero phase), so that a filtered peak stays where it
was. With sample period T and ``wd = 2 pi CFC 2.0775`` (ISO 6487 writes
``2 pi CFC 1.25 5/3``; the product is 2.0833, J211-1 rounds to 2.0775)::

    wa = tan(wd T / 2)
    a0 = wa^2 / (1 + sqrt(2) wa + wa^2),  a1 = 2 a0,  a2 = a0
    b1 = -2 (wa^2 - 1) / (1 + sqrt(2) wa + wa^2)
    b2 = (-1 + sqrt(2) wa - wa^2) / (1 + sqrt(2) wa + wa^2)
    y[n] = a0 x[n] + a1 x[n-1] + a2 x[n-2] + b1 y[n-1] + b2 y[n-2]

Each end is padded by reflecting the signal about its end sample (a point
reflection, so that a constant or a ramp continues unchanged) for at least
10 ms, and each pass starts in the steady state of its first sample, so no
start-up transient reaches the data. The two-pass gain is
``1 / (1 + (tan(pi f T) / tan(wd T / 2))^4)``: about -0.45 dB at f = CFC and
-3 dB at 5/3 CFC when the sampling rate is well above the class.

The design is defined only while ``wd T / 2 < pi / 2``, i.e. for sampling
rates above ``4 x 2.0775 x CFC`` (8.31 CFC); J211-1 recommends at least 10 CFC.
See docs/filtering.md.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import math
from dataclasses import replace

import numpy as np

from injurycli.core.criteria import Criterion
from injurycli.core.errors import InputArrayError
from injurycli.core.character import Character

if TYPE_CHECKING:  # pragma: no cover - annotations only
    from numpy.typing import ArrayLike

J211_FACTOR = 2.0775
"""wd = 2 pi CFC J211_FACTOR (SAE J211-1 Appendix C)."""

PAD_SECONDS = 0.010
"""Reflection padding at each end, s (at least 10 ms, SAE J211-1)."""

RECOMMENDED_RATE_FACTOR = 10.0
"""SAE J211-1 recommends sampling at no less than 10 x the channel class."""

UNIFORM_RTOL = 1e-4
"""Steps within this relative tolerance of their mean count as uniform."""

_BLOCK = 128


def cfc_coefficients(cfc: float, dt: float) -> tuple[float, float, float, float, float]:
    """The J211-1 coefficients ``(a0, a1, a2, b1, b2)`` of one pass.

    Parameters
    ----------
    cfc : float, Hz
        The channel frequency class (60, 180, 600, 1000, ...).
    dt : float, s
        The sample period T.

    Raises
    ------
    InputArrayError
        When the sampling rate is too low for the class (``1/dt <= 8.31 cfc``).

    Examples
    --------
    >>> a0, a1, a2, b1, b2 = cfc_coefficients(1000, 1e-4)
    >>> round(a0, 6), round(b1, 6), round(b2, 6)
    (0.219231, 0.311897, -0.188822)
    """
    if not (cfc > 0 and dt > 0 and math.isfinite(cfc) and math.isfinite(dt)):
        raise InputArrayError(f"needs a class and a step > 0, found CFC {cfc}, step {dt}", key="filter")
    half = 2.0 * math.pi * cfc * J211_FACTOR * dt / 2.0
    if half >= math.pi / 2:
        raise InputArrayError(
            f"CFC {cfc:g} needs sampling above {minimum_rate(cfc):.6g} Hz; the log is sampled at "
            f"{1.0 / dt:.6g} Hz", key="filter")
    wa = math.tan(half)
    den = 1.0 + math.sqrt(2.0) * wa + wa * wa
    a0 = wa * wa / den
    b1 = -2.0 * (wa * wa - 1.0) / den
    b2 = (-1.0 + math.sqrt(2.0) * wa - wa * wa) / den
    return a0, 2.0 * a0, a0, b1, b2


def minimum_rate(cfc: float) -> float:
    """The sampling rate (Hz) at and below which the CFC ``cfc`` design is undefined."""
    return 4.0 * J211_FACTOR * cfc


def gain(f: ArrayLike, cfc: float, dt: float) -> np.ndarray:
    """The two-pass amplitude gain at frequencies ``f`` (Hz), from the closed form.

    Examples
    --------
    >>> round(20 * math.log10(gain(1000.0, 1000, 1e-5)), 2)
    -0.45
    """
    ratio = np.tan(np.pi * np.asarray(f, dtype=float) * dt) / math.tan(math.pi * J211_FACTOR * cfc * dt)
    return 1.0 / (1.0 + ratio ** 4)


def uniform_step(time: np.ndarray, key: str = "time") -> float:
    """The sample period of uniformly sampled ``time`` (N,) s; raise if the steps differ.

    Raises
    ------
    InputArrayError
        When a step differs from the mean step by more than :data:`UNIFORM_RTOL`.
    """
    steps = np.diff(time)
    dt = float((time[-1] - time[0]) / (time.size - 1))
    worst = int(np.argmax(np.abs(steps - dt)))
    if abs(steps[worst] - dt) > UNIFORM_RTOL * dt:
        raise InputArrayError(
            f"filtering needs uniform sampling; step {worst} is {steps[worst]:.6g} s against a mean of "
            f"{dt:.6g} s", key=key)
    return dt


def cfc_filter(values: ArrayLike, dt: float, cfc: float, *, pad: float = PAD_SECONDS) -> np.ndarray:
    """Filter uniformly sampled signals with the CFC ``cfc`` (SAE J211-1, ISO 6487).

    Parameters
    ----------
    values : (N,) or (N, k) float
        The signals, time along axis 0, any unit.
    dt : float, s
        The sample period.
    cfc : float, Hz
        The channel frequency class.
    pad : float, s
        Reflection padding at each end (at least one sample, at most N - 1).

    Returns
    -------
    ndarray, same shape as ``values``
        The zero-phase filtered signals.

    Examples
    --------
    A constant stays constant (no start-up transient), and a symmetric pulse keeps
    its peak on its sample:

    >>> bool(np.allclose(cfc_filter(np.full(50, 3.0), 1e-4, 1000), 3.0))
    True
    >>> pulse = np.exp(-0.5 * ((np.arange(201) - 120) / 8.0) ** 2)
    >>> int(np.argmax(cfc_filter(pulse, 1e-4, 180)))
    120
    """
    x = np.asarray(values, dtype=float)
    one = x.ndim == 1
    x2 = x[:, None] if one else x.reshape(x.shape[0], -1)
    n = x2.shape[0]
    if n < 2:
        raise InputArrayError(f"needs at least 2 samples, found {n}", key="filter")
    coeffs = cfc_coefficients(cfc, dt)
    p = int(min(n - 1, max(1, math.ceil(pad / dt - 1e-9))))
    head = 2.0 * x2[0] - x2[p:0:-1]
    tail = 2.0 * x2[-1] - x2[-2:-p - 2:-1]
    padded = np.concatenate([head, x2, tail])
    y = _one_pass(padded, coeffs)
    y = _one_pass(y[::-1], coeffs)[::-1]
    out = y[p:p + n]
    return out[:, 0].copy() if one else out.reshape(x.shape)


def _one_pass(x: np.ndarray, coeffs: tuple[float, float, float, float, float]) -> np.ndarray:
    """One forward pass over (M, k) ``x``, starting in the steady state of ``x[0]``.

    The two-pole recursion is run in blocks: within a block of B samples the
    output is a lower-triangular Toeplitz matrix (the all-pole impulse response)
    times the block's feed-forward part, plus the response to the two outputs
    before the block; one matrix product per block instead of a Python loop per sample.
    """
    a0, a1, a2, b1, b2 = coeffs
    prev = np.concatenate([x[:1], x[:1], x])  # steady state: x[-1] = x[-2] = x[0]
    u = a0 * prev[2:] + a1 * prev[1:-1] + a2 * prev[:-2]
    h, g1, g2 = _block_responses(b1, b2, _BLOCK)
    y = np.empty_like(u)
    y1 = y2 = x[0].copy()  # DC gain is 1, so the steady-state outputs equal x[0]
    for start in range(0, u.shape[0], _BLOCK):
        stop = min(start + _BLOCK, u.shape[0])
        b = stop - start
        block = h[:b, :b] @ u[start:stop] + np.outer(g1[:b], y1) + np.outer(g2[:b], y2)
        y[start:stop] = block
        y1 = block[-1]
        y2 = block[-2] if b >= 2 else y1
    return y


def _block_responses(b1: float, b2: float, size: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Toeplitz impulse-response matrix and the responses to y[-1] = 1 and to y[-2] = 1."""
    r = np.zeros(size + 2)
    r[1] = 1.0  # r[k + 1] = impulse response at k; r[0] is the sample before
    for k in range(2, size + 2):
        r[k] = b1 * r[k - 1] + b2 * r[k - 2]
    impulse = r[1:size + 1]
    idx = np.arange(size)
    lag = idx[:, None] - idx[None, :]
    h = np.where(lag >= 0, impulse[np.clip(lag, 0, None)], 0.0)
    # y[k] from y[-1] = 1 (and y[-2] = 0): g1[k] = b1 r[k] + b2 r[k-1] in impulse terms.
    g1 = b1 * impulse + b2 * np.concatenate([[0.0], impulse[:-1]])
    g2 = b2 * impulse
    return h, g1, g2


def filtered_character(character: Character, cfc: float, dt: float) -> Character:
    """A copy of ``character`` with its accelerations, angular velocities, joint forces and
    moments filtered with CFC ``cfc``; orientations, masses and axes are left as they are."""
    segs = {role: replace(seg, **{name: cfc_filter(getattr(seg, name), dt, cfc)
                                  for name in ("acceleration", "angular_velocity")
                                  if getattr(seg, name, None) is not None})
            for role, seg in character.segments.items()}
    joints = {role: replace(j, **{name: cfc_filter(getattr(j, name), dt, cfc)
                                  for name in ("force_on_parent", "force_on_child", "moment_on_parent",
                                               "moment_on_child") if getattr(j, name) is not None})
              for role, j in character.joints.items()}
    return replace(character, segments=segs, joints=joints, filtered=float(cfc))


class FilteredViews:
    """A character's signals filtered per channel class, each class computed once.

    Parameters
    ----------
    character : Character
        The checked raw signals.
    """

    def __init__(self, character: Character) -> None:
        self.raw = character
        self._views: dict[float, Character] = {}

    def view(self, criterion: Criterion, warnings: list[str]) -> Character:
        """The character as ``criterion`` reads it: raw, or filtered with its ``filter`` class.

        A class the sampling cannot support leaves the signals raw and appends
        one warning (once per class) to ``warnings``.

        Raises
        ------
        InputArrayError
            When filtering is asked for and the sampling is not uniform.
        """
        cfc = criterion.filter
        if cfc is None:
            return self.raw
        if cfc not in self._views:
            dt = uniform_step(self.raw.time)
            if 1.0 / dt <= minimum_rate(cfc):
                warnings.append(
                    f"not filtered with CFC {cfc:g}: the class needs sampling above {minimum_rate(cfc):.6g} Hz "
                    f"and the log is sampled at {1.0 / dt:.6g} Hz; its measures are scored unfiltered "
                    "(record with a smaller step to filter them)")
                self._views[cfc] = self.raw
            else:
                self._views[cfc] = filtered_character(self.raw, cfc, dt)
        return self._views[cfc]
