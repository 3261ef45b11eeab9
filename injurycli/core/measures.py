"""The signals v(t) of the seventeen measures (paper eqs. 3-13, SPEC §4).

Each quantity of the criteria table is a function of a :class:`Character`
(and a side, for paired measures) returning v(t) in the measure's unit: g for
accelerations, kN for forces. Adding a measure is a row in ``criteria.toml``
plus a function registered here with :func:`quantity`.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, Callable

import numpy as np

from injurycli.core.inputs import JOINT_ROLES
from injurycli.core.rotation import rotate
from injurycli.core.units import STANDARD_GRAVITY


class Unavailable(Exception):
    """A measure cannot be computed for this character; the message says why."""


@dataclass
class SegmentArrays:
    """A segment's inputs, checked and converted (see :func:`injurycli.score_arrays`).

    ``acceleration`` is the proper acceleration, (N, 3) m/s², world frame;
    ``orientation`` (N, 4) unit quaternions wxyz body -> world; ``mass`` kg;
    ``long_axis`` (3,) unit vector in the segment frame.
    """

    acceleration: np.ndarray | None = None
    orientation: np.ndarray | None = None
    mass: float | None = None
    long_axis: np.ndarray | None = None


@dataclass
class JointArrays:
    """A joint's inputs, checked and converted.

    Forces (N, 3) N, world frame, both sides filled in; ``assumed`` names the
    side that was taken as the negative of the other, if any. ``axis`` is the
    joint's Y axis in the frame of ``axis_frame``; ``axis_world`` (N, 3), when
    given, is that axis in the world frame over time.
    """

    force_on_parent: np.ndarray
    force_on_child: np.ndarray
    assumed: str | None = None
    axis: np.ndarray = field(default_factory=lambda: np.array([0.0, 1.0, 0.0]))
    axis_frame: str = "child"
    axis_world: np.ndarray | None = None


@dataclass
class Character:
    """Everything the measures read: time (N,) s, segments and joints by role.

    ``filtered`` is the channel frequency class (Hz) the signals were filtered
    with, or None for raw signals.
    """

    time: np.ndarray
    segments: dict[str, SegmentArrays]
    joints: dict[str, JointArrays]
    filtered: float | None = None
    shared: dict[tuple[str, str], Any] = field(default_factory=dict, init=False, repr=False, compare=False)
    """Intermediate results two measures share (a bone's axis, the neck's projections)."""

    def segment(self, role: str) -> SegmentArrays:
        if role not in self.segments:
            raise Unavailable(f"no segment {role} in schema")
        return self.segments[role]

    def acceleration(self, role: str) -> np.ndarray:
        seg = self.segment(role)
        if seg.acceleration is None:
            raise Unavailable(f"no acceleration for segment {role}")
        return seg.acceleration

    def orientation(self, role: str) -> np.ndarray:
        seg = self.segment(role)
        if seg.orientation is None:
            raise Unavailable(f"no orientation for segment {role}")
        return seg.orientation

    def joint(self, role: str) -> JointArrays:
        if role not in self.joints:
            for seg in JOINT_ROLES[role]:
                if seg not in self.segments:
                    raise Unavailable(f"no segment {seg} in schema")
            raise Unavailable(f"no joint {role} in schema")
        return self.joints[role]


Quantity = Callable[[Character, str | None], np.ndarray]
QUANTITIES: dict[str, Quantity] = {}


def quantity(fn: Quantity) -> Quantity:
    """Register ``fn`` under its name as a quantity of the criteria table."""
    QUANTITIES[fn.__name__] = fn
    return fn


def joint_notes(character: Character, quantity_name: str, side: str | None) -> list[str]:
    """Notes on the joint a quantity reads (e.g. a force side assumed)."""
    role = _JOINT_OF.get(quantity_name)
    if role is None:
        return []
    role = role.format(side=side)
    joint = character.joints.get(role)
    if joint is None or joint.assumed is None:
        return []
    return [assumed_note(role, joint)]


def assumed_note(role: str, joint: JointArrays) -> str:
    """The remark that one side of a joint's force was assumed."""
    other = "force_on_child" if joint.assumed == "force_on_parent" else "force_on_parent"
    return f"joint {role}: no {joint.assumed}; assumed -{other} (Newton's third law)"


_JOINT_OF = {"neck_compression": "neck", "neck_tension": "neck",
             "wrist_load": "wrist_{side}", "ankle_load": "ankle_{side}"}


def row_norm(a: np.ndarray) -> np.ndarray:
    """Length of each row of an (N, 3) array: :func:`numpy.linalg.norm`'s arithmetic, less overhead."""
    return np.sqrt(np.add.reduce(a * a, axis=1))


def _magnitude_g(a: np.ndarray) -> np.ndarray:
    return row_norm(a) / STANDARD_GRAVITY


@quantity
def head_hic(ch: Character, side: str | None = None) -> np.ndarray:
    """|a_head| in g; the head measure is the HIC of it (eq. 3)."""
    return _magnitude_g(ch.acceleration("head"))


@quantity
def chest_acceleration(ch: Character, side: str | None = None) -> np.ndarray:
    """|a_chest| in g (eq. 6)."""
    return _magnitude_g(ch.acceleration("chest"))


@quantity
def pelvis_acceleration(ch: Character, side: str | None = None) -> np.ndarray:
    """|a_pelvis| in g (eq. 7)."""
    return _magnitude_g(ch.acceleration("pelvis"))


@quantity
def foot_acceleration(ch: Character, side: str | None = None) -> np.ndarray:
    """|a_foot| in g (eq. 13)."""
    return _magnitude_g(ch.acceleration(f"foot_{side}"))


def neck_axis(ch: Character) -> np.ndarray:
    """The neck joint's Y axis in world coordinates, (N, 3) unit vectors."""
    joint = ch.joint("neck")
    if joint.axis_world is not None:
        return joint.axis_world
    parent, child = JOINT_ROLES["neck"]
    frame = child if joint.axis_frame == "child" else parent
    try:
        q = ch.orientation(frame)
    except Unavailable as exc:
        raise Unavailable(f"{exc} (needed to rotate the neck axis)") from None
    return rotate(q, joint.axis)


def _shared(fn: Callable[..., Any]) -> Callable[..., Any]:
    """Compute ``fn(ch, role)`` once per character: paired measures read the same intermediate."""
    def once(ch: Character, role: str = "") -> Any:
        key = (fn.__name__, role)
        if key not in ch.shared:
            ch.shared[key] = fn(ch, role) if role else fn(ch)
        return ch.shared[key]
    once.__doc__ = fn.__doc__
    return once


@_shared
def _neck_projections(ch: Character) -> tuple[np.ndarray, np.ndarray]:
    """(F_head . y_N, F_chest . y_N) in kN."""
    joint = ch.joint("neck")
    y = neck_axis(ch)
    on_head = np.einsum("ij,ij->i", joint.force_on_child, y) / 1e3
    on_chest = np.einsum("ij,ij->i", joint.force_on_parent, y) / 1e3
    return on_head, on_chest


@quantity
def neck_compression(ch: Character, side: str | None = None) -> np.ndarray:
    """max(F_head . y_N, 0) - min(F_chest . y_N, 0) in kN (eq. 4).

    Under compression the neck pushes the head away from the chest (+y_N) and
    the chest away from the head (-y_N): both terms count, so a joint whose two
    forces are equal and opposite is counted twice, as the paper's IARVs were
    applied.
    """
    on_head, on_chest = _neck_projections(ch)
    return np.maximum(on_head, 0.0) - np.minimum(on_chest, 0.0)


@quantity
def neck_tension(ch: Character, side: str | None = None) -> np.ndarray:
    """max(F_chest . y_N, 0) - min(F_head . y_N, 0) in kN (eq. 5)."""
    on_head, on_chest = _neck_projections(ch)
    return np.maximum(on_chest, 0.0) - np.minimum(on_head, 0.0)


def _joint_load(ch: Character, role: str) -> np.ndarray:
    joint = ch.joint(role)
    return (row_norm(joint.force_on_parent) + row_norm(joint.force_on_child)) / 1e3


@quantity
def wrist_load(ch: Character, side: str | None = None) -> np.ndarray:
    """|F_hand| + |F_lower_arm| at the wrist, kN (eq. 8; the load counts twice)."""
    return _joint_load(ch, f"wrist_{side}")


@quantity
def ankle_load(ch: Character, side: str | None = None) -> np.ndarray:
    """|F_lower_leg| + |F_foot| at the ankle, kN (eq. 12; the load counts twice)."""
    return _joint_load(ch, f"ankle_{side}")


@_shared
def _bone(ch: Character, role: str) -> tuple[float, np.ndarray, np.ndarray]:
    """(mass kg, proper acceleration (N, 3), long axis in world (N, 3))."""
    seg = ch.segment(role)
    if seg.mass is None:
        raise Unavailable(f"no mass for segment {role}")
    if seg.long_axis is None:
        raise Unavailable(f"no long axis for segment {role}")
    a = ch.acceleration(role)
    # a_local . u = a . (R u): project in the world frame, which needs no inverse rotation.
    return seg.mass, a, rotate(ch.orientation(role), seg.long_axis)


def _axial(ch: Character, role: str) -> np.ndarray:
    m, a, u = _bone(ch, role)
    return m * np.abs(np.einsum("ij,ij->i", a, u)) / 1e3


@quantity
def femur_axial(ch: Character, side: str | None = None) -> np.ndarray:
    """m_upper_leg |a_local . u| in kN (eq. 9)."""
    return _axial(ch, f"upper_leg_{side}")


@quantity
def tibia_axial(ch: Character, side: str | None = None) -> np.ndarray:
    """m_lower_leg |a_local . u| in kN (eq. 11)."""
    return _axial(ch, f"lower_leg_{side}")


@quantity
def femur_planar(ch: Character, side: str | None = None) -> np.ndarray:
    """m_upper_leg |a_local - (a_local . u) u| in kN (eq. 10)."""
    m, a, u = _bone(ch, f"upper_leg_{side}")
    along = np.einsum("ij,ij->i", a, u)[:, None] * u
    return m * row_norm(a - along) / 1e3
