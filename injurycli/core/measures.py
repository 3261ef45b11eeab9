"""The seventeen measures of paper Table 1: their signals v(t) and declarations.

Each signal is a function of a checked :class:`~injurycli.core.character.Character`
whose needs are met, returning v(t) in the measure's unit: g for accelerations,
kN for forces (docs/model.md §4). :data:`BUILTIN` declares each measure
once (needs, signal, reduction, region, unit); its default criteria are the rows
of ``injurycli/data/criteria.toml``. The catalogue
(:mod:`injurycli.core.catalogue`) reads :data:`BUILTIN` when first used; a new
measure is one :class:`~injurycli.core.catalogue.Measure` there or through
:func:`~injurycli.core.catalogue.register`.
"""

from __future__ import annotations

from typing import Any, Callable

import numpy as np

from injurycli.core import jit
from injurycli.core.catalogue import Measure, Needs, Signal, axis_frame_segment
from injurycli.core.character import Character, quaternions
from injurycli.core.reduction import HIC
from injurycli.core.rotation import rotate, row_norm
from injurycli.core.units import STANDARD_GRAVITY
from injurycli.core.workspace import work


def row_dot(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Row-wise dot products of (..., 3) arrays, (...).

    The arithmetic of ``numpy.einsum("...j,...j->...", a, b)`` on C-ordered rows,
    ``(a0 b0 + a2 b2) + a1 b1`` with no negative zero, a component at a time.

    Examples
    --------
    >>> row_dot(np.array([[1.0, 2.0, 3.0]]), np.array([[4.0, 5.0, 6.0]]))
    array([32.])
    """
    out = a[..., 0] * b[..., 0]
    with work(1, out.size) as w:
        term = np.multiply(a[..., 2], b[..., 2], out=w.reshape(out.shape))
        out += term
        out += np.multiply(a[..., 1], b[..., 1], out=term)
    out += 0.0  # -0 + 0 = +0, as einsum's sum, which starts from zero
    return out


# The signals' arithmetic on rows with any leading axes: one measure's (N, 3) inputs,
# or several roles' stacked (K, N, 3) (the online monitor, :mod:`injurycli.core.stacked`).

def resultant_of(a: np.ndarray) -> np.ndarray:
    """|a| in g of proper accelerations (..., 3) m/s²."""
    out = row_norm(a)
    out /= STANDARD_GRAVITY
    return out


def joint_load_of(on_parent: np.ndarray, on_child: np.ndarray) -> np.ndarray:
    """|F_parent| + |F_child| in kN of forces (..., 3) N."""
    out = row_norm(on_parent)
    out += row_norm(on_child)
    out /= 1e3
    return out


def _in_kn(mass: np.ndarray | float, x: np.ndarray) -> np.ndarray:
    """mass * x / 1e3, kN from N per kg, in place in ``x`` when the shapes allow."""
    out = np.multiply(mass, x, out=x if np.shape(mass) == () else None)
    out /= 1e3
    return out


def axial_of(mass: np.ndarray | float, a: np.ndarray, u: np.ndarray,
             along: np.ndarray | None = None) -> np.ndarray:
    """m |a . u| in kN: mass kg (broadcast against (...)), accelerations and axes (..., 3)
    (``along``: ``row_dot(a, u)`` if known, left as it is)."""
    if along is None:
        along = row_dot(a, u)
        return _in_kn(mass, np.abs(along, out=along))
    return _in_kn(mass, np.abs(along))


def planar_of(mass: np.ndarray | float, a: np.ndarray, u: np.ndarray,
              along: np.ndarray | None = None) -> np.ndarray:
    """m |a - (a . u) u| in kN, as :func:`axial_of` (``along``: ``row_dot(a, u)`` if known)."""
    along = row_dot(a, u) if along is None else along
    with work(3, along.size) as w:
        across = w.reshape((3,) + along.shape)
        for k in range(3):  # a - (a . u) u, a component at a time
            np.subtract(a[..., k], np.multiply(along, u[..., k], out=across[k]), out=across[k])
        size = row_norm(np.moveaxis(across, 0, -1))
    return _in_kn(mass, size)


def neck_of(on_parent: np.ndarray, on_child: np.ndarray, y: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(F_head . y_N, F_chest . y_N) in kN from the neck's forces (..., 3) N and axis y_N (..., 3)."""
    on_head, on_chest = row_dot(on_child, y), row_dot(on_parent, y)
    on_head /= 1e3
    on_chest /= 1e3
    return on_head, on_chest


def compression_of(on_head: np.ndarray, on_chest: np.ndarray) -> np.ndarray:
    """max(F_head . y_N, 0) - min(F_chest . y_N, 0) in kN (eq. 4)."""
    return _less(np.maximum(on_head, 0.0), np.minimum, on_chest)


def _less(out: np.ndarray, extreme: Callable, x: np.ndarray) -> np.ndarray:
    """``out - extreme(x, 0)``, the temporary in a work array."""
    with work(1, out.size) as w:
        out -= extreme(x, 0.0, out=w.reshape(out.shape))
    return out


def tension_of(on_head: np.ndarray, on_chest: np.ndarray) -> np.ndarray:
    """max(F_chest . y_N, 0) - min(F_head . y_N, 0) in kN (eq. 5)."""
    return _less(np.maximum(on_chest, 0.0), np.minimum, on_head)


# Compiled loops (:mod:`injurycli.core.jit`): each signal above in one pass over its inputs,
# doing the numpy forms' IEEE operations in their order (products commute exactly, so only
# the order of the sums is kept: row_norm's squares left to right, row_dot's (a0 b0 + a2 b2)
# + a1 b1 + 0). The rotation is rotate()'s v + 2 (w (u x v) + u x (u x v)) with every term:
# rotate() leaves out the products with a zero component of v, which changes at most the
# sign of a zero component of the axis, and no signal here (a length, |a . u|, a dot plus
# zero) can tell that sign.

_EMPTY = np.empty(0)
_NO_QUATERNIONS = np.empty((0, 4))
_NO_AXES = np.empty((0, 3))


def _values(a: np.ndarray, width: int) -> int:
    """The values a loop over ``a``'s rows reads, ``width`` a row (a chunk's: its part of the
    whole, :func:`jit.parts`)."""
    return a.shape[0] * width


@jit.kernel
def _lengths_loop(a, b, scale, out):  # pragma: no cover - compiled
    """out = |a| / scale, or (|a| + |b|) / scale for a non-empty b: (N, 3) rows."""
    for i in range(a.shape[0]):
        x, y, z = a[i, 0], a[i, 1], a[i, 2]
        length = np.sqrt((x * x + y * y) + z * z)
        if b.shape[0]:
            x, y, z = b[i, 0], b[i, 1], b[i, 2]
            length = length + np.sqrt((x * x + y * y) + z * z)
        out[i] = length / scale


@jit.kernel
def _frame_loop(q, norm, v, world, a, b, mass, neck, out1, out2):  # pragma: no cover - compiled
    """An axis in the world over time, and the loads along and across it.

    The axis u is ``v`` (3,) rotated by the quaternions ``q`` (N, 4) wxyz, each divided by
    ``norm`` (N,) first unless it is empty, or ``world`` (N, 3) when not empty. A bone
    (not ``neck``): ``a`` (N, 3) its accelerations, ``mass`` kg; out1 (if not empty) the
    axial force mass |a . u| / 1e3, out2 (if not empty) the planar mass |a - (a . u) u| / 1e3.
    The ``neck``: ``a``, ``b`` the forces on parent and child; out1 the compression, out2
    the tension (:func:`compression_of`, :func:`tension_of`).
    """
    v0, v1, v2 = v[0], v[1], v[2]
    for i in range(a.shape[0]):
        if world.shape[0]:
            u0, u1, u2 = world[i, 0], world[i, 1], world[i, 2]
        else:
            w, x, y, z = q[i, 0], q[i, 1], q[i, 2], q[i, 3]
            if norm.shape[0]:
                s = norm[i]
                w, x, y, z = w / s, x / s, y / s, z / s
            c0, c1, c2 = y * v2 - z * v1, z * v0 - x * v2, x * v1 - y * v0
            d0, d1, d2 = y * c2 - z * c1, z * c0 - x * c2, x * c1 - y * c0
            u0, u1, u2 = v0 + (w * c0 + d0) * 2.0, v1 + (w * c1 + d1) * 2.0, v2 + (w * c2 + d2) * 2.0
        a0, a1, a2 = a[i, 0], a[i, 1], a[i, 2]
        along = (a0 * u0 + a2 * u2) + a1 * u1 + 0.0
        if neck:
            on_chest = along / 1e3
            on_head = ((b[i, 0] * u0 + b[i, 2] * u2) + b[i, 1] * u1 + 0.0) / 1e3
            # numpy's maximum(x, 0.0) and minimum(x, 0.0), nan kept
            head_up = on_head if on_head >= 0.0 or on_head != on_head else 0.0
            head_down = on_head if on_head <= 0.0 or on_head != on_head else 0.0
            chest_up = on_chest if on_chest >= 0.0 or on_chest != on_chest else 0.0
            chest_down = on_chest if on_chest <= 0.0 or on_chest != on_chest else 0.0
            out1[i] = head_up - chest_down
            out2[i] = chest_up - head_down
        else:
            if out1.shape[0]:
                out1[i] = mass * abs(along) / 1e3
            if out2.shape[0]:
                p0, p1, p2 = a0 - along * u0, a1 - along * u1, a2 - along * u2
                out2[i] = mass * np.sqrt((p0 * p0 + p1 * p1) + p2 * p2) / 1e3


def _family(signal: Signal, kind: str, role: str) -> Signal:
    """Mark ``signal`` as the ``kind`` of signal of ``role``, which
    :mod:`injurycli.core.stacked` computes for every role of that kind at once."""
    signal.family = (kind, role)  # type: ignore[attr-defined]
    return signal


def _once(ch: Character, key: tuple[str, str], compute: Callable[[], Any]) -> Any:
    """``compute()`` once per character: paired measures read the same intermediate."""
    if key not in ch.shared:
        ch.shared[key] = compute()
    return ch.shared[key]


def resultant_g(role: str) -> Signal:
    """|a_role| in g (eqs. 3, 6, 7, 13): the resultant proper acceleration of a segment."""
    def signal(ch: Character) -> np.ndarray:
        a = ch.segments[role].acceleration
        loop = _lengths_loop.compiled(_values(a, 3))
        if loop is None:
            return resultant_of(a)
        out = np.empty(a.shape[0])
        loop(a, _NO_AXES, STANDARD_GRAVITY, out)
        return out
    signal.__name__ = f"resultant_g[{role}]"
    return _family(signal, "resultant_g", role)


def neck_axis(ch: Character, out: np.ndarray | None = None) -> np.ndarray:
    """The neck joint's Y axis in world coordinates, (N, 3) unit vectors (rotated into
    ``out`` if given, see :func:`~injurycli.core.rotation.rotate`)."""
    joint = ch.joints["neck"]
    if joint.axis_world is not None:
        return joint.axis_world
    return rotate(ch.segments[axis_frame_segment("neck", joint.axis_frame)].orientation, joint.axis, out)


def _columns(n: int) -> np.ndarray:
    """An (n, 3) array laid out component first, for :func:`~injurycli.core.rotation.rotate`
    to write each component contiguous."""
    return np.empty((3, n)).T


def _neck_projections(ch: Character) -> tuple[np.ndarray, np.ndarray]:
    """(F_head . y_N, F_chest . y_N) in kN."""
    return _once(ch, ("neck_projections", ""), lambda: _project_neck(ch))


def _neck_loads(ch: Character) -> tuple[np.ndarray, np.ndarray] | None:
    """(compression, tension) in kN from the compiled loop, or None where it is not worth it."""
    joint = ch.joints["neck"]
    loop = _frame_loop.compiled(_values(joint.force_on_child, 10))
    if loop is None:
        return None
    return _once(ch, ("neck_loads", ""), lambda: _neck_by_loop(ch, joint, loop))


def _neck_by_loop(ch: Character, joint: Any, loop: Callable) -> tuple[np.ndarray, np.ndarray]:
    n = joint.force_on_child.shape[0]
    compression, tension = np.empty(n), np.empty(n)
    if joint.axis_world is not None:
        q, norm, world = _NO_QUATERNIONS, None, joint.axis_world
    else:
        q, norm = quaternions(ch.segments[axis_frame_segment("neck", joint.axis_frame)])
        world = _NO_AXES
    loop(q, _EMPTY if norm is None else norm, joint.axis, world, joint.force_on_parent, joint.force_on_child,
         0.0, True, compression, tension)
    return compression, tension


def _project_neck(ch: Character) -> tuple[np.ndarray, np.ndarray]:
    joint = ch.joints["neck"]
    return neck_of(joint.force_on_parent, joint.force_on_child,
                   neck_axis(ch, _columns(joint.force_on_child.shape[0])))


def neck_compression(ch: Character) -> np.ndarray:
    """max(F_head . y_N, 0) - min(F_chest . y_N, 0) in kN (eq. 4).

    Under compression the neck pushes the head away from the chest (+y_N) and
    the chest away from the head (-y_N): both terms count, so a joint whose two
    forces are equal and opposite is counted twice, as the paper's IARVs were
    applied (docs/model.md §4).
    """
    loads = _neck_loads(ch)
    return compression_of(*_neck_projections(ch)) if loads is None else loads[0]


def neck_tension(ch: Character) -> np.ndarray:
    """max(F_chest . y_N, 0) - min(F_head . y_N, 0) in kN (eq. 5)."""
    loads = _neck_loads(ch)
    return tension_of(*_neck_projections(ch)) if loads is None else loads[1]


_family(neck_compression, "neck_compression", "neck")
_family(neck_tension, "neck_tension", "neck")


def joint_load(role: str) -> Signal:
    """|F_parent| + |F_child| at a joint, kN (eqs. 8, 12; the load counts twice)."""
    def signal(ch: Character) -> np.ndarray:
        joint = ch.joints[role]
        loop = _lengths_loop.compiled(_values(joint.force_on_parent, 6))
        if loop is None:
            return joint_load_of(joint.force_on_parent, joint.force_on_child)
        out = np.empty(joint.force_on_parent.shape[0])
        loop(joint.force_on_parent, joint.force_on_child, 1e3, out)
        return out
    signal.__name__ = f"joint_load[{role}]"
    return _family(signal, "joint_load", role)


def _bone(ch: Character, role: str) -> tuple[float, np.ndarray, np.ndarray, np.ndarray]:
    """(mass kg, proper acceleration (N, 3), long axis in world (N, 3), their dot products (N,)),
    shared by the bone's two measures."""
    seg = ch.segments[role]
    # a_local . u = a . (R u): project in the world frame, which needs no inverse rotation.
    u, along = _once(ch, ("bone_axis", role), lambda: _bone_axis(seg))
    return seg.mass, seg.acceleration, u, along  # type: ignore[return-value]


def _bone_axis(seg: Any) -> tuple[np.ndarray, np.ndarray]:
    u = rotate(seg.orientation, seg.long_axis, _columns(seg.acceleration.shape[0]))
    return u, row_dot(seg.acceleration, u)


def _bone_by_loop(ch: Character, role: str, planar: bool) -> np.ndarray | None:
    """A bone's axial (or ``planar``) force in kN from the compiled loop, or None where it is
    not worth it."""
    seg = ch.segments[role]
    loop = _frame_loop.compiled(_values(seg.acceleration, 7))
    if loop is None:
        return None
    q, norm = quaternions(seg)
    out = np.empty(seg.acceleration.shape[0])
    loop(q, _EMPTY if norm is None else norm, seg.long_axis, _NO_AXES, seg.acceleration, seg.acceleration,
         float(seg.mass), False, _EMPTY if planar else out, out if planar else _EMPTY)
    return out


def axial_force(role: str) -> Signal:
    """m |a_local . u| in kN (eqs. 9, 11): a bone's axial inertial force."""
    def signal(ch: Character) -> np.ndarray:
        out = _bone_by_loop(ch, role, planar=False)
        return axial_of(*_bone(ch, role)) if out is None else out
    signal.__name__ = f"axial_force[{role}]"
    return _family(signal, "axial_force", role)


def planar_force(role: str) -> Signal:
    """m |a_local - (a_local . u) u| in kN (eq. 10): a bone's inertial force across its axis."""
    def signal(ch: Character) -> np.ndarray:
        out = _bone_by_loop(ch, role, planar=True)
        return planar_of(*_bone(ch, role)) if out is None else out
    signal.__name__ = f"planar_force[{role}]"
    return _family(signal, "planar_force", role)


def _bone_needs(role: str) -> Needs:
    return Needs(acceleration=(role,), orientation=(role,), mass=(role,), long_axis=(role,))


def _segment(role: str) -> Needs:
    return Needs(acceleration=(role,))


def _joint(role: str) -> Needs:
    return Needs(joints=(role,))


NECK = Needs(joints=("neck",), joint_axis=("neck",))

BUILTIN: tuple[Measure, ...] = (
    Measure("D_H", "head", "HIC", resultant_g("head"), _segment("head"), HIC),
    Measure("D_NC", "neck", "kN", neck_compression, NECK),
    Measure("D_NT", "neck", "kN", neck_tension, NECK),
    Measure("D_C", "chest", "g", resultant_g("chest"), _segment("chest")),
    Measure("D_PE", "pelvis", "g", resultant_g("pelvis"), _segment("pelvis")),
    Measure("D_WL", "arms", "kN", joint_load("wrist_l"), _joint("wrist_l")),
    Measure("D_WR", "arms", "kN", joint_load("wrist_r"), _joint("wrist_r")),
    Measure("D_FAL", "legs", "kN", axial_force("upper_leg_l"), _bone_needs("upper_leg_l")),
    Measure("D_FAR", "legs", "kN", axial_force("upper_leg_r"), _bone_needs("upper_leg_r")),
    Measure("D_FPL", "legs", "kN", planar_force("upper_leg_l"), _bone_needs("upper_leg_l")),
    Measure("D_FPR", "legs", "kN", planar_force("upper_leg_r"), _bone_needs("upper_leg_r")),
    Measure("D_TL", "legs", "kN", axial_force("lower_leg_l"), _bone_needs("lower_leg_l")),
    Measure("D_TR", "legs", "kN", axial_force("lower_leg_r"), _bone_needs("lower_leg_r")),
    Measure("D_AL", "legs", "kN", joint_load("ankle_l"), _joint("ankle_l")),
    Measure("D_AR", "legs", "kN", joint_load("ankle_r"), _joint("ankle_r")),
    Measure("D_PL", "feet", "g", resultant_g("foot_l"), _segment("foot_l")),
    Measure("D_PR", "feet", "g", resultant_g("foot_r"), _segment("foot_r")),
)
"""The measures of paper Table 1, in report order (eqs. 3-13)."""
