"""Crash-test criteria beyond the paper's seventeen, scored only when asked for
(``score_arrays(..., extra=("crash",))``, ``injury-score --crash``).

Each is a :class:`~injurycli.core.catalogue.Measure` with its source, unit, filter
class and default limit (docs/crash.md). They are reported beside the paper's measures
with the same record shape but are left out of the regions and aggregates, so the
paper's D_AVG is unchanged.

- ``HIC15``, ``HIC36``: the standard HIC (FMVSS 208 S6.2) with 15 and 36 ms windows.
- ``C3MS_CONT``: the chest's contiguous 3 ms clip, the largest level the resultant stays
  at or above for 3 ms without a break (max over 3 ms windows of the window's minimum).
- ``C3MS_CUM``: the cumulative 3 ms clip, the largest level exceeded for 3 ms in total.
  (The paper's D_C is the third "3 ms" figure, the 3 ms moving-average maximum, which is
  never below the contiguous clip.)
- ``NECK_COMP_DUR``, ``NECK_TENS_DUR``: the neck axial force against its duration curve
  (force vs cumulative exceedance time); the value is the largest ratio of a force level
  to the curve's limit at that level's cumulative duration (1.0 touches the curve).
- ``NIJ``: the neck injury criterion (FMVSS 208 S6.6), from the force and moment on the
  head at the neck joint in the neck's local frame (docs/crash.md).
- ``BRIC``: the brain rotational injury criterion (Takhounts 2013), from the head's
  angular velocity in its own axes.
- ``TI_UPPER_L`` ... ``TI_LOWER_R``: the tibia index at the knee (upper tibia) and the
  ankle (lower tibia) of each leg, from the loads on the lower leg there.

:func:`nij` and :func:`bric` compute the neck injury criterion and the brain rotational
injury criterion from load-cell forces and moments and from head angular velocities.
"""

from __future__ import annotations

import math
from typing import Callable

import numpy as np

from injurycli.core.catalogue import Defaults, Measure, Needs, axis_frame_segment
from injurycli.core.character import Character
from injurycli.core.measures import neck_axis, resultant_g, row_norm
from injurycli.core.reduction import HIC, Options, Peak, Reduction
from injurycli.core.rotation import cross, rotate

FMVSS208 = "FMVSS 208 (49 CFR 571.208)"


def contiguous_clip(t: np.ndarray, v: np.ndarray, window: float) -> Peak:
    """The largest level v stays at or above for ``window`` s without a break.

    The signal is the straight line joining the samples; candidate windows start or end
    at a sample, as for the windowed average. ``t`` (N,) s strictly increasing, ``v`` (N,).

    Examples
    --------
    An 80 g / 10 ms half-sine at 10 kHz: ``80 sin(0.35 pi)``.

    >>> t = np.arange(101) * 1e-4
    >>> round(contiguous_clip(t, 80 * np.sin(np.pi * t / 0.01), 0.003).value, 4)
    71.2805
    """
    if t[-1] - t[0] < window * (1 - 1e-9):
        return Peak(float(np.min(v)), float(t[0]), float(t[0] + window), short=True)
    table = _min_table(v)
    tol = 1e-9 * window
    best = (-math.inf, 0.0)
    for starts, ends in ((t[t + window <= t[-1] + tol], None), (None, t[t - window >= t[0] - tol])):
        if starts is not None:
            lo = np.searchsorted(t, starts, side="left")
            edge = np.minimum(starts + window, t[-1])
            hi = np.searchsorted(t, edge + tol, side="right") - 1
            t0 = starts
        else:
            hi = np.searchsorted(t, ends, side="left")
            edge = np.maximum(ends - window, t[0])
            lo = np.searchsorted(t, edge - tol, side="left")
            t0 = ends - window
        level = np.minimum(_range_min(table, lo, hi), np.interp(edge, t, v))
        k = int(np.argmax(level))
        if level[k] > best[0]:
            best = (float(level[k]), float(t0[k]))
    return Peak(best[0], best[1], best[1] + window)


def _min_table(v: np.ndarray) -> list[np.ndarray]:
    """Sparse table of range minima: level j holds the minimum of v[i : i + 2**j]."""
    table = [v]
    span = 1
    while 2 * span <= v.size:
        prev = table[-1]
        table.append(np.minimum(prev[:-span], prev[span:]))
        span *= 2
    return table


def _range_min(table: list[np.ndarray], lo: np.ndarray, hi: np.ndarray) -> np.ndarray:
    """min(v[lo..hi]) for each pair (inclusive, lo <= hi), vectorised."""
    length = hi - lo + 1
    level = np.floor(np.log2(np.maximum(length, 1))).astype(int)
    out = np.empty(lo.size)
    for j in np.unique(level):
        sel = level == j
        row = table[j]
        out[sel] = np.minimum(row[lo[sel]], row[hi[sel] - (1 << j) + 1])
    return out


def exceedance_time(t: np.ndarray, v: np.ndarray, level: float) -> float:
    """Total time (s) the piecewise-linear v is at or above ``level``."""
    a, b, dt = v[:-1], v[1:], np.diff(t)
    hi, lo = np.maximum(a, b), np.minimum(a, b)
    part = np.where(lo >= level, 1.0, np.where(hi <= level, 0.0,
                                               (hi - level) / np.where(hi > lo, hi - lo, 1.0)))
    return float(np.sum(part * dt))


def cumulative_clip(t: np.ndarray, v: np.ndarray, window: float) -> Peak:
    """The largest level v exceeds for ``window`` s in total (bisection on the level).

    Examples
    --------
    Two 2 ms plateaus at 50 g, 10 ms apart: 4 ms in total above 50 g, though never 3 ms
    in a row.

    >>> t = np.arange(301) * 1e-4
    >>> v = np.where((t >= 0.005) & (t <= 0.007) | (t >= 0.017) & (t <= 0.019), 50.0, 0.0)
    >>> round(cumulative_clip(t, v, 0.003).value, 6), round(contiguous_clip(t, v, 0.003).value, 6)
    (50.0, 0.0)
    """
    lo, hi = float(np.min(v)), float(np.max(v))
    if exceedance_time(t, v, lo) < window * (1 - 1e-9):
        return Peak(lo, float(t[0]), float(t[-1]), short=True)
    for _ in range(200):
        mid = 0.5 * (lo + hi)
        if mid in (lo, hi):
            break
        if exceedance_time(t, v, mid) >= window * (1 - 1e-12):
            lo = mid
        else:
            hi = mid
    above = np.flatnonzero(v >= lo)
    return Peak(lo, float(t[above[0]]), float(t[above[-1]]))


CONTIGUOUS_CLIP = Reduction("clip-contiguous", lambda t, v, w, o: contiguous_clip(t, v, w))
CUMULATIVE_CLIP = Reduction("clip-cumulative", lambda t, v, w, o: cumulative_clip(t, v, w))

NECK_CURVES: dict[str, tuple[tuple[float, ...], tuple[float, ...]]] = {
    # (cumulative time s, force kN), linear between, constant after the last point
    "compression": ((0.0, 0.030), (4.0, 1.1)),
    "tension": ((0.0, 0.035, 0.060), (3.3, 2.9, 1.1)),
}
"""Neck axial force duration curves (UN R94 / Euro NCAP; IIHS ends tension at 45 ms)."""


def duration_ratio(t: np.ndarray, force: np.ndarray, curve: str) -> Peak:
    """The largest ratio of a force level (kN) to the duration curve's limit at the time
    the force spends at or above that level in total (each sample holding half of each
    adjacent step). Returns the ratio and the first and last times at the worst level."""
    times, limits = NECK_CURVES[curve]
    dt = np.diff(t)
    hold = np.concatenate([[dt[0] / 2], (dt[:-1] + dt[1:]) / 2, [dt[-1] / 2]])
    order = np.argsort(-force, kind="stable")
    duration = np.cumsum(hold[order])
    ratio = np.where(force[order] > 0, force[order] / np.interp(duration, times, limits), 0.0)
    k = int(np.argmax(ratio))
    at = np.flatnonzero(force >= force[order[k]])
    return Peak(float(max(ratio[k], 0.0)), float(t[at[0]]), float(t[at[-1]]))


def _neck_axial_on_head(ch: Character) -> np.ndarray:
    """F_head . y_N in kN: > 0 pushes the head away from the chest (compression)."""
    return np.einsum("ij,ij->i", ch.joints["neck"].force_on_child, neck_axis(ch)) / 1e3


def _duration(curve: str, sign: float) -> Reduction:
    return Reduction(f"duration-{curve}", lambda t, v, w, o: duration_ratio(t, sign * v, curve), uses_window=False)


def peak_sample(t: np.ndarray, v: np.ndarray) -> Peak:
    """The largest sample of v and its time (``t0 == t1``): an instantaneous criterion's peak."""
    k = int(np.argmax(v))
    return Peak(float(v[k]), float(t[k]), float(t[k]))


PEAK = Reduction("peak", lambda t, v, w, o: peak_sample(t, v), uses_window=False)
"""The largest value of v(t) (Nij, BrIC, the tibia index: instantaneous criteria; the window is not used)."""

NECK_NEEDS = Needs(joints=("neck",), joint_axis=("neck",))
HEAD = Needs(acceleration=("head",))
CHEST = Needs(acceleration=("chest",))



NIJ_INTERCEPTS = {"tension": 6806.0, "compression": 6160.0, "flexion": 310.0, "extension": 135.0}
"""Hybrid III 50M in-position Nij intercepts (N, N·m), FMVSS 208 S6.6."""

OC_OFFSET = 0.01778
"""m: the occipital-condyle moment is My - 0.01778 Fx (Hybrid III 50M and 5F upper neck)."""


def nij(fx: np.ndarray, fz: np.ndarray, my: np.ndarray,
        intercepts: dict[str, float] = NIJ_INTERCEPTS) -> tuple[float, str, int]:
    """The neck injury criterion Nij from upper-neck load-cell channels (SAE sign convention).

    Parameters
    ----------
    fx, fz : (N,) float, N
        Shear and axial force (Fz > 0 tension).
    my : (N,) float, N·m
        The load cell's moment about y (> 0 flexion).
    intercepts : dict
        ``tension``, ``compression`` (N), ``flexion``, ``extension`` (N·m).

    Returns
    -------
    float, str, int
        The largest Nij, its mode (``"NTE"``, ``"NTF"``, ``"NCE"``, ``"NCF"``) and sample.

    Examples
    --------
    >>> value, mode, _ = nij(np.array([1000.0]), np.array([3000.0]), np.array([-40.0]))
    >>> round(value, 3), mode
    (0.869, 'NTE')
    """
    fz = np.asarray(fz, dtype=float)
    total, moc = nij_series(np.asarray(fx, dtype=float), fz, np.asarray(my, dtype=float), intercepts)
    k = int(np.argmax(total))
    mode = ("NT" if fz[k] >= 0 else "NC") + ("F" if moc[k] >= 0 else "E")
    return float(total[k]), mode, k


def nij_series(fx: np.ndarray, fz: np.ndarray, my: np.ndarray,
               intercepts: dict[str, float] = NIJ_INTERCEPTS) -> tuple[np.ndarray, np.ndarray]:
    """Nij(t) in whichever of the four modes applies at each sample, and M_OCy(t) (N·m).

    The channels are those of :func:`nij`, (N,) each; ``M_OCy = My - 0.01778 m * Fx``.
    """
    moc = my - OC_OFFSET * fx
    f_part = np.where(fz >= 0, fz / intercepts["tension"], -fz / intercepts["compression"])
    m_part = np.where(moc >= 0, moc / intercepts["flexion"], -moc / intercepts["extension"])
    return f_part + m_part, moc


def neck_frame(ch: Character) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The neck's local frame in world coordinates, three (N, 3) unit vectors.

    ``z`` is the joint's Y axis (from the chest towards the head), ``x`` the joint's
    forward axis (in the ``axis_frame`` segment's frame, default that segment's X) made
    perpendicular to ``z``, and ``y = z x x`` the lateral axis (to the left when ``x``
    points forward and ``z`` up), about which a positive moment bends the head forward.
    """
    joint = ch.joints["neck"]
    z = neck_axis(ch)
    forward = rotate(ch.segments[axis_frame_segment("neck", joint.axis_frame)].orientation, joint.forward)
    x = forward - np.einsum("ij,ij->i", forward, z)[:, None] * z
    x = x / row_norm(x)[:, None]
    return x, cross(z, x), z


def neck_nij(ch: Character) -> np.ndarray:
    """Nij(t) from the force and moment on the head at the neck joint, in the neck's frame.

    With :func:`neck_frame`'s axes: ``Fx = F_head . x`` (shear), ``Fz = -F_head . z``
    (> 0 tension: the neck pulls the head towards the chest), ``My = M_head . y``
    (> 0 flexion); then :func:`nij_series` with the Hybrid III 50M intercepts.
    """
    joint = ch.joints["neck"]
    x, y, z = neck_frame(ch)
    force, moment = joint.force_on_child, joint.moment_on_child
    fx = np.einsum("ij,ij->i", force, x)
    fz = -np.einsum("ij,ij->i", force, z)
    my = np.einsum("ij,ij->i", moment, y)
    return nij_series(fx, fz, my)[0]


BRIC_CRITICAL = (66.25, 56.45, 42.87)
"""rad/s: the BrIC critical angular velocities about the head's x, y, z (Takhounts 2013, NHTSA)."""


def bric(angular_velocity: np.ndarray) -> float:
    """BrIC from a head's angular velocity (N, 3) rad/s in its own axes: the peak |omega|
    about each axis over its critical value, combined as a root sum of squares.

    Examples
    --------
    >>> round(bric(np.array([[66.25 / 2, 0, 0], [0, -56.45 / 2, 42.87 / 2]])), 6)
    0.866025
    """
    peaks = np.max(np.abs(np.asarray(angular_velocity, dtype=float)), axis=0)
    return float(np.sqrt(np.sum((peaks / np.array(BRIC_CRITICAL)) ** 2)))


def bric_series(angular_velocity: np.ndarray) -> np.ndarray:
    """BrIC of the record up to each sample, (N,): from the running peak |omega| about each
    axis; non-decreasing, its last value is :func:`bric` of the whole record."""
    running = np.maximum.accumulate(np.abs(angular_velocity), axis=0)
    return np.sqrt(np.sum((running / np.array(BRIC_CRITICAL)) ** 2, axis=1))


def head_axes(ch: Character) -> np.ndarray:
    """The head's anatomical axes in its body frame, rows x (anterior), y (lateral), z
    (along the neck), (3, 3).

    When the character has a neck whose axis is given in the head's frame (``axis_frame``
    child), they are the neck's frame (:func:`neck_frame`'s, in head coordinates: z the
    neck's Y axis, x its ``forward`` made perpendicular, y = z x x); otherwise the head
    body's own axes.
    """
    joint = ch.joints.get("neck")
    if joint is None or joint.axis_frame != "child":
        return np.eye(3)
    z = joint.axis / np.linalg.norm(joint.axis)
    x = joint.forward - np.dot(joint.forward, z) * z
    x = x / np.linalg.norm(x)
    return np.array([x, np.cross(z, x), z])


def head_bric(ch: Character) -> np.ndarray:
    """:func:`bric_series` of the head's angular velocity about its anatomical axes
    (:func:`head_axes`; the world-frame omega rotated by the inverse of the head's orientation)."""
    head = ch.segments["head"]
    q = head.orientation.copy()
    q[:, 1:] *= -1.0  # the conjugate: world -> body
    return bric_series(rotate(q, head.angular_velocity) @ head_axes(ch).T)


TIBIA_CRITICAL = (225.0, 35.9e3)
"""(M_c N·m, F_c N): the tibia index's critical bending moment and axial force for the
Hybrid III 50M (Mertz 1993, as used by UN R94 and Euro NCAP)."""

TIBIA_ENDS = {"upper": ("knee", "force_on_child", "moment_on_child"),
              "lower": ("ankle", "force_on_parent", "moment_on_parent")}
"""Where each end of the tibia is loaded: the knee's load on its child (the lower leg),
the ankle's load on its parent (the lower leg)."""


def tibia_index(end: str, side: str) -> Callable[[Character], np.ndarray]:
    """TI(t) = |M_R| / M_c + |F_z| / F_c at one end of one tibia: ``F_z`` the joint force on
    the lower leg along its long axis, ``M_R`` the resultant of the joint moment on it
    about the two axes across the bone."""
    joint_kind, force_name, moment_name = TIBIA_ENDS[end]

    def signal(ch: Character) -> np.ndarray:
        leg = ch.segments[f"lower_leg_{side}"]
        joint = ch.joints[f"{joint_kind}_{side}"]
        u = rotate(leg.orientation, leg.long_axis)
        force, moment = getattr(joint, force_name), getattr(joint, moment_name)
        fz = np.einsum("ij,ij->i", force, u)
        bending = moment - np.einsum("ij,ij->i", moment, u)[:, None] * u
        return row_norm(bending) / TIBIA_CRITICAL[0] + np.abs(fz) / TIBIA_CRITICAL[1]
    signal.__name__ = f"tibia_index[{end}_{side}]"
    return signal


def _tibia(end: str, side: str) -> Measure:
    joint = f"{TIBIA_ENDS[end][0]}_{side}"
    leg = f"lower_leg_{side}"
    needs = Needs(orientation=(leg,), long_axis=(leg,), joints=(joint,), moments=(joint,))
    return Measure(f"TI_{end.upper()}_{side.upper()}", "legs", "TI", tibia_index(end, side), needs, PEAK,
                   Defaults(0.001, 1.3, cfc=600, description=f"Tibia index, {end} tibia ({joint} joint), "
                            f"M_c {TIBIA_CRITICAL[0]:g} N*m, F_c {TIBIA_CRITICAL[1] / 1e3:g} kN",
                            source="UN R94 Annex 3 (TI <= 1.3); critical values Mertz 1993 (Hybrid III 50M) "
                                   "(unconfirmed against the regulation text)"), set="crash")


def _hic(window_ms: int, limit: float, remark: str) -> Measure:
    return Measure(f"HIC{window_ms}", "head", "HIC", resultant_g("head"), HEAD, HIC, Defaults(
        window_ms / 1000, limit, description=f"HIC{window_ms} of the resultant head acceleration", cfc=1000,
        source=f"{FMVSS208} S6.2: HIC{window_ms} <= {limit:g}{remark}"), set="crash")


def _clip(mid: str, reduction: Reduction, kind: str, remark: str) -> Measure:
    return Measure(mid, "chest", "g", resultant_g("chest"), CHEST, reduction, Defaults(
        0.003, 60.0, description=f"Chest resultant, {kind} 3 ms clip", cfc=180,
        source=f"{FMVSS208} S6.3 {remark}"), set="crash")


CRASH: tuple[Measure, ...] = (
    _hic(15, 700.0, ""),
    _hic(36, 1000.0, " (before the HIC15 rule)"),
    _clip("C3MS_CONT", CONTIGUOUS_CLIP, "contiguous", "(60 g); clip as Oasys T/HIS and Altair compute it"),
    _clip("C3MS_CUM", CUMULATIVE_CLIP, "cumulative", "(60 g, 'cumulative duration of more than 3 ms')"),
    Measure("NECK_COMP_DUR", "neck", "ratio", _neck_axial_on_head, NECK_NEEDS, _duration("compression", 1.0),
            Defaults(0.030, 1.0, cfc=1000, description="Neck compression against its duration curve "
                     "(4.0 kN at 0 ms to 1.1 kN at 30 ms)",
                     source="UN R94 Annex 3 / Euro NCAP; Mertz 1984 (the paper's 4.0 kN / 30 ms)"), set="crash"),
    Measure("NECK_TENS_DUR", "neck", "ratio", _neck_axial_on_head, NECK_NEEDS, _duration("tension", -1.0),
            Defaults(0.035, 1.0, cfc=1000, description="Neck tension against its duration curve "
                     "(3.3 kN at 0 ms, 2.9 kN at 35 ms, 1.1 kN at 60 ms)",
                     source="UN R94 Annex 3 / Euro NCAP; Mertz 1984 (the paper's 3.3 kN / 35 ms)"), set="crash"),
    Measure("NIJ", "neck", "Nij", neck_nij, Needs(joints=("neck",), moments=("neck",), joint_frame=("neck",)),
            PEAK, Defaults(0.001, 1.0, cfc=600, description="Neck injury criterion, four modes, occipital-condyle "
                           "moment My - 0.01778 m Fx; Hybrid III 50M intercepts 6806 N, 6160 N, 310 N*m, 135 N*m",
                           source=f"{FMVSS208} S6.6 (Nij <= 1.0); Eppinger et al. 1999 (NHTSA)"), set="crash"),
    Measure("BRIC", "head", "BrIC", head_bric, Needs(orientation=("head",), angular_velocity=("head",)), PEAK,
            Defaults(0.001, 1.0, cfc=60, description="Brain rotational injury criterion, critical angular "
                     "velocities 66.25, 56.45, 42.87 rad/s about the head's x, y, z",
                     source="Takhounts et al. 2013 (Stapp Car Crash Journal 57), NHTSA averaged critical values"),
            set="crash"),
    *(_tibia(end, side) for end in ("upper", "lower") for side in ("l", "r")),
)
"""The crash measures, in report order after the paper's seventeen."""


__all__ = ["CRASH", "bric", "bric_series", "nij_series", "PEAK", "contiguous_clip", "cumulative_clip", "duration_ratio", "nij",
           "Options"]
