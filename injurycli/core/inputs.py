"""In-memory inputs of the scoring core: one character's segments and joints.

All arrays have time on axis 0 and are SI: accelerations in m/s², forces in N,
masses in kg. Orientations are unit quaternions, body -> world, in the order
the caller names (``"wxyz"`` or ``"xyzw"``).
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any, Literal, Mapping

import numpy as np

from injurycli.core.records import record
from injurycli.core.roles import JOINT_ROLES, SEGMENT_ROLES  # noqa: F401  (re-exported)

if TYPE_CHECKING:  # pragma: no cover - annotations only
    from numpy.typing import ArrayLike

AccelerationKind = Literal["proper", "kinematic"]
QuaternionOrder = Literal["wxyz", "xyzw"]


@record
class Segment:
    """One body segment of a character.

    Parameters
    ----------
    acceleration : (N, 3) float, m/s²
        Linear acceleration of the segment's centre of mass, world frame.
        Proper or kinematic as the caller of :func:`injurycli.score_arrays` says.
    orientation : (N, 4) float, optional
        Unit quaternion body -> world, component order as the caller says.
        Needed only for the femur and tibia measures.
    mass : float, kg, optional
        Needed only for the femur and tibia measures.
    long_axis : (3,) float, optional
        The bone's long axis in the segment's local frame (any length > 0).
        Needed only for the femur and tibia measures.
    angular_velocity : (N, 3) float, rad/s, optional
        The segment's angular velocity, world frame (the head's, for BrIC).
    """

    acceleration: ArrayLike | None = None
    orientation: ArrayLike | None = None
    mass: float | None = None
    long_axis: ArrayLike | None = None
    angular_velocity: ArrayLike | None = None


@record
class Joint:
    """One joint of a character: the constraint forces it applies.

    Parameters
    ----------
    force_on_parent, force_on_child : (N, 3) float, N, optional
        Constraint force the joint applies to its parent / child segment, world
        frame. At least one is needed; a missing one is taken as the negative of
        the other (Newton's third law) and the report says so.
    axis : (3,) float, optional
        The joint's Y axis (neck only), in the local frame of the segment named
        by ``axis_frame``. Default ``(0, 1, 0)``.
    axis_frame : {"child", "parent"}
        Which segment's orientation rotates ``axis`` into the world frame.
    axis_world : (N, 3) float, optional
        The joint axis already in world coordinates over time; takes precedence
        over ``axis`` and ``axis_frame``.
    moment_on_parent, moment_on_child : (N, 3) float, N·m, optional
        The moment the joint applies to its parent / child segment about the
        joint's anchor, world frame (same sign convention as the forces). A
        missing side is the negative of the other (both are about the one anchor).
    forward : (3,) float, optional
        The neck's forward axis (X of its local frame, for Nij) in the same
        segment frame as ``axis``. Default ``(1, 0, 0)``.
    """

    force_on_parent: ArrayLike | None = None
    force_on_child: ArrayLike | None = None
    axis: ArrayLike | None = None
    axis_frame: Literal["child", "parent"] = "child"
    axis_world: ArrayLike | None = None
    moment_on_parent: ArrayLike | None = None
    moment_on_child: ArrayLike | None = None
    forward: ArrayLike | None = None


def as_segment(value: Segment | Mapping[str, Any]) -> Segment:
    """Accept a :class:`Segment` or a mapping with the same keys."""
    return value if isinstance(value, Segment) else Segment(**dict(value))


def as_joint(value: Joint | Mapping[str, Any]) -> Joint:
    """Accept a :class:`Joint` or a mapping with the same keys."""
    return value if isinstance(value, Joint) else Joint(**dict(value))
