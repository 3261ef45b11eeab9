"""The checked character the scoring core reads (docs/model.md §9).

Everything in a :class:`Character` is already checked and in SI, world frame:
the core trusts it. :func:`character_arrays` builds one, the one checking
function, used for logs (:mod:`injurycli.files.assemble`) and for in-memory
arrays (:func:`injurycli.score_arrays`) alike.
"""

from __future__ import annotations

from dataclasses import field
from typing import TYPE_CHECKING, Any, Callable, Iterable, Mapping

import numpy as np

from injurycli.core.records import record
from injurycli.core import checks
from injurycli.core.errors import InputArrayError
from injurycli.core.inputs import (AccelerationKind, Joint, QuaternionOrder, Segment, as_joint,
                                   as_segment)
from injurycli.core.plausible import check_plausible
from injurycli.core.roles import JOINT_ROLES, SEGMENT_ROLES
from injurycli.core.rotation import to_wxyz

if TYPE_CHECKING:  # pragma: no cover - annotations only
    from numpy.typing import ArrayLike


class Deferred:
    """A checked array computed when first read: the value of a :class:`SegmentArrays`
    field that no measure may read (a segment's unit quaternions, when only the
    quaternions' check needs the segment's orientation)."""

    def __init__(self, compute: Callable[[], np.ndarray]) -> None:
        self.compute = compute


class Unnormalised(Deferred):
    """A segment's checked quaternions ``q`` (N, 4) ``wxyz`` and their lengths ``norm`` (N,),
    normalised (:func:`~injurycli.core.rotation.to_wxyz`) when first read, unless a compiled
    kernel divides them as it reads them (:func:`quaternions`)."""

    def __init__(self, q: np.ndarray, norm: np.ndarray) -> None:
        super().__init__(lambda: to_wxyz(q, "wxyz", norm=norm))
        self.q, self.norm = q, norm


def quaternions(seg: "SegmentArrays") -> tuple[np.ndarray, np.ndarray | None]:
    """A segment's orientation as a compiled kernel reads it: quaternions (N, 4) ``wxyz``
    and, if they are still to be divided by their lengths, those lengths (N,), else None
    (the unit quaternions, normalised already)."""
    value = seg.__dict__["_orientation"]
    if value.__class__ is Unnormalised:
        return value.q, value.norm
    return seg.orientation, None  # type: ignore[return-value]


class _OnFirstRead:
    """A dataclass field that may be set to a :class:`Deferred`, computed on first read."""

    def __set_name__(self, owner: type, name: str) -> None:
        self.slot = "_" + name

    def __get__(self, obj: Any, owner: type | None = None) -> Any:
        if obj is None:
            return None  # the field's default
        value = obj.__dict__[self.slot]
        if isinstance(value, Deferred):
            value = obj.__dict__[self.slot] = value.compute()
        return value

    def __set__(self, obj: Any, value: Any) -> None:
        obj.__dict__[self.slot] = value


@record
class SegmentArrays:
    """A segment's checked inputs.

    ``acceleration`` is the proper acceleration, (N, 3) m/s², world frame;
    ``orientation`` (N, 4) unit quaternions wxyz body -> world (checked; normalised
    when first read, so that a segment no measure rotates costs its check alone);
    ``mass`` kg; ``long_axis`` (3,) unit vector in the segment frame;
    ``angular_velocity`` (N, 3) rad/s, world frame.
    """

    acceleration: np.ndarray | None = None
    orientation: np.ndarray | None = _OnFirstRead()  # type: ignore[assignment]
    mass: float | None = None
    long_axis: np.ndarray | None = None
    angular_velocity: np.ndarray | None = None

    def given(self, name: str) -> bool:
        """Whether the field ``name`` is set (not None), without computing a deferred one."""
        value = self.__dict__.get("_" + name) if name == "orientation" else getattr(self, name)
        return value is not None


@record
class JointArrays:
    """A joint's checked inputs.

    Forces (N, 3) N, world frame, both sides filled in; ``assumed`` names the
    side that was taken as the negative of the other, if any. ``axis`` is the
    joint's Y axis (unit) in the frame of ``axis_frame``; ``axis_world`` (N, 3)
    unit vectors, when given, is that axis in the world frame over time.
    ``moment_on_parent`` and ``moment_on_child`` (N, 3) N·m about the joint's
    anchor, world frame, both filled in when either is given (None when neither
    is); ``forward`` (3,) the joint's forward X axis in the ``axis_frame`` frame.
    """

    force_on_parent: np.ndarray
    force_on_child: np.ndarray
    assumed: str | None = None
    axis: np.ndarray = field(default_factory=lambda: np.array([0.0, 1.0, 0.0]))
    axis_frame: str = "child"
    axis_world: np.ndarray | None = None
    moment_on_parent: np.ndarray | None = None
    moment_on_child: np.ndarray | None = None
    forward: np.ndarray = field(default_factory=lambda: np.array([1.0, 0.0, 0.0]))


@record
class Character:
    """Everything the measures read: time (N,) s, segments and joints by role.

    ``filtered`` is the channel frequency class (Hz) the signals were filtered
    with, or None for raw signals. ``shared`` holds intermediate results two
    measures share (a bone's axis in the world, the neck's projections).
    """

    time: np.ndarray
    segments: dict[str, SegmentArrays]
    joints: dict[str, JointArrays]
    filtered: float | None = None
    shared: dict[tuple[str, str], Any] = field(default_factory=dict, init=False, repr=False, compare=False)


Units = Mapping[str, float]
"""Factors to SI per quantity (``time``, ``acceleration``, ``force``, ``mass``); 1 if absent."""


def character_arrays(
    time: ArrayLike,
    segments: Mapping[str, Segment | Mapping[str, Any]],
    joints: Mapping[str, Joint | Mapping[str, Any]],
    *,
    acceleration: AccelerationKind = "proper",
    gravity: ArrayLike = (0.0, 0.0, -9.80665),
    quaternion: QuaternionOrder = "wxyz",
    units: Units | None = None,
    names: Mapping[str, str] | None = None,
) -> Character:
    """Check and convert a character's inputs, once: the boundary of the scoring core.

    Parameters
    ----------
    time, segments, joints, acceleration, gravity, quaternion
        As for :func:`injurycli.score_arrays`.
    units : mapping of quantity -> factor to SI, optional
        The inputs' units (a log's, through its schema); default SI.
    names : mapping of field key -> name, optional
        What to call a field in messages (``"segments.head.acceleration"`` ->
        ``"bodies/head/acceleration"``); default the field key itself.

    Returns
    -------
    Character
        Time strictly increasing; accelerations proper, forces both sides
        (a missing one the negative of the other), all SI and within the
        plausibility bounds; quaternions unit ``wxyz``; axes unit vectors.

    Raises
    ------
    InputArrayError
        Keyed by the (named) field of the first bad input.
    """
    check = CharacterCheck(acceleration=acceleration, gravity=gravity, quaternion=quaternion,
                           units=units, names=names)
    t = check.time(time)
    segs = {role: check.segment(role, as_segment(value), t) for role, value in segments.items()}
    jnts = {role: check.joint(role, as_joint(value), t) for role, value in joints.items()}
    return Character(t, segs, jnts)


class CharacterCheck:
    """The checks of :func:`character_arrays` (same parameters), one role at a time.

    A reader that finds a log's channels one role after another (the files
    layer) runs the same checks through this: :meth:`time` first, then
    :meth:`segment` and :meth:`joint` for each role as it is found. With
    ``owned=True`` the float64 arrays it is given become the checked ones, converted in
    place, not copied (arrays read for it alone, no two sharing memory).
    """

    def __init__(self, *, acceleration: AccelerationKind = "proper",
                 gravity: ArrayLike = (0.0, 0.0, -9.80665), quaternion: QuaternionOrder = "wxyz",
                 units: Units | None = None, names: Mapping[str, str] | None = None,
                 owned: bool = False) -> None:
        self.owned = owned  # the arrays given are the check's to keep and convert in place (a reader's)
        self.offset = 0  # the log's index of the first sample checked (a chunk's, when streamed)
        self.layout = True  # check each channel's dtype and shape (a streamed log's are checked whole)
        if acceleration not in ("proper", "kinematic"):
            raise InputArrayError(f"must be 'proper' or 'kinematic', found {acceleration!r}",
                                  key="acceleration")
        g = np.asarray(gravity, dtype=float)
        if g.shape != (3,):
            raise InputArrayError(f"expected shape (3,), found {g.shape}", key="gravity")
        self.gravity = g if acceleration == "kinematic" else None
        self.quaternion = quaternion
        self.units: Units = units or {}
        self.names: dict[str, str] = dict(names or {})

    def name(self, key: str) -> str:
        return self.names.get(key, key)

    def time(self, time: ArrayLike, before: float | None = None) -> np.ndarray:
        """The checked sample times in s (a chunk's: ``before`` the checked time before it,
        in the log's unit, see :func:`~injurycli.core.checks.check_time`)."""
        key = self.name("time")
        t = checks.check_time(time, key, offset=self.offset, before=before)
        factor = self.units.get("time", 1.0)
        t = t * factor if factor != 1.0 else t
        check_plausible(t, "time", key=key, offset=self.offset)
        return t

    def series(self, value: ArrayLike, width: int, t: np.ndarray, key: str,
               quantity: str | None = None) -> np.ndarray:
        """A checked (N, width) float64 array; with a ``quantity``, in SI and plausible.

        A float64 array in SI is itself the checked one (nothing here writes to it unless
        owned); another is converted to a new array (or, owned, in place)."""
        factor = 1.0 if quantity is None else self.units.get(quantity, 1.0)
        return checks.check_series(value, width, t, self.name(key), copy=factor != 1.0 and not self.owned,
                                   offset=self.offset, layout=self.layout, quantity=quantity, factor=factor)

    def segment(self, role: str, seg: Segment, t: np.ndarray) -> SegmentArrays:
        """One segment's checked arrays (``t`` from :meth:`time`)."""
        known_role(role, SEGMENT_ROLES, "segment")
        gravity, quaternion = self.gravity, self.quaternion
        out = SegmentArrays()
        key = f"segments.{role}"
        if seg.acceleration is not None:
            a = self.series(seg.acceleration, 3, t, f"{key}.acceleration", "acceleration")
            out.acceleration = a - gravity if gravity is not None else a
        if seg.orientation is not None:
            q = self.series(seg.orientation, 4, t, f"{key}.orientation")
            norm = checks.check_quaternions(q, t, self.name(f"{key}.orientation"), offset=self.offset)
            out.orientation = (Unnormalised(q, norm) if quaternion == "wxyz"  # type: ignore[assignment]
                               else Deferred(lambda: to_wxyz(q, quaternion, norm=norm)))
        if seg.mass is not None:
            name = self.name(f"{key}.mass")
            out.mass = checks.check_mass(seg.mass * self.units.get("mass", 1.0), name)
            check_plausible(np.float64(out.mass), "mass", key=name)
        if seg.long_axis is not None:
            out.long_axis = checks.check_axis(seg.long_axis, self.name(f"{key}.long_axis"))
        if seg.angular_velocity is not None:
            out.angular_velocity = self.series(seg.angular_velocity, 3, t, f"{key}.angular_velocity",
                                               "angular_velocity")
        return out

    def joint(self, role: str, joint: Joint, t: np.ndarray) -> JointArrays:
        """One joint's checked arrays, both force sides filled in (``t`` from :meth:`time`)."""
        known_role(role, JOINT_ROLES, "joint")
        key = f"joints.{role}"
        fp, fc = (None if f is None else self.series(f, 3, t, f"{key}.{side}", "force")
                  for f, side in ((joint.force_on_parent, "force_on_parent"),
                                  (joint.force_on_child, "force_on_child")))
        if fp is None and fc is None:
            raise InputArrayError("needs force_on_parent or force_on_child (or both)", key=self.name(key))
        assumed = "force_on_parent" if fp is None else "force_on_child" if fc is None else None
        out = JointArrays(-fc if fp is None else fp, -fp if fc is None else fc, assumed)
        out.axis, out.axis_frame = joint_constants(role, joint, out.axis)
        mp, mc = (None if m is None else self.series(m, 3, t, f"{key}.{side}", "moment")
                  for m, side in ((joint.moment_on_parent, "moment_on_parent"),
                                  (joint.moment_on_child, "moment_on_child")))
        if mp is not None or mc is not None:
            out.moment_on_parent = -mc if mp is None else mp  # type: ignore[operator]
            out.moment_on_child = -mp if mc is None else mc  # type: ignore[operator]
        if joint.forward is not None:
            out.forward = checks.check_axis(joint.forward, self.name(f"{key}.forward"))
            if np.linalg.norm(np.cross(out.forward, out.axis)) < 1e-6:
                raise InputArrayError("must not be parallel to the joint's axis", key=self.name(f"{key}.forward"))
        if joint.axis_world is not None:
            name = self.name(f"{key}.axis_world")
            out.axis_world = checks.check_axis_rows(self.series(joint.axis_world, 3, t, f"{key}.axis_world"),
                                                    t, name, offset=self.offset)
        return out


def segment_constants(role: str, seg: Segment) -> tuple[float | None, np.ndarray | None]:
    """A segment's checked mass (kg) and unit long axis (3,), each None if not given."""
    mass = None if seg.mass is None else checks.check_mass(seg.mass, f"segments.{role}.mass")
    axis = None if seg.long_axis is None else checks.check_axis(seg.long_axis, f"segments.{role}.long_axis")
    return mass, axis


def joint_constants(role: str, joint: Joint, default_axis: np.ndarray) -> tuple[np.ndarray, str]:
    """A joint's checked unit axis (3,) and the segment frame it is given in."""
    if joint.axis_frame not in ("child", "parent"):
        raise InputArrayError(f"must be 'child' or 'parent', found {joint.axis_frame!r}",
                              key=f"joints.{role}.axis_frame")
    axis = default_axis if joint.axis is None else checks.check_axis(joint.axis, f"joints.{role}.axis")
    return axis, joint.axis_frame


def unit_rows(aw: np.ndarray, key: str) -> np.ndarray:
    """Rows (N, 3) scaled to unit length; InputArrayError naming ``key`` for a zero row."""
    norm = np.linalg.norm(aw, axis=1, keepdims=True)
    if np.any(norm == 0):
        raise InputArrayError("axis must be non-zero", key=key)
    return aw / norm


def known_role(role: str, known: Iterable[str], kind: str) -> None:
    """Raise :class:`InputArrayError` for a role the model does not have."""
    if role not in known:
        raise InputArrayError(f"unknown {kind} role (known: {', '.join(known)})",
                              key=f"{kind}s.{role}")
