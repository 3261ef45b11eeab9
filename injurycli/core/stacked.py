"""Every measure's signal for a few rows at a time, the roles of one kind stacked (numpy only).

The online monitor (:mod:`injurycli.core.monitor`) computes all its measures'
signals every step for a few rows (one per character). One call per measure
costs more than the arithmetic, so here the inputs are copied into
preallocated buffers, one per channel kind with the roles on a leading axis,
and the measures whose signals are of one kind (the ``family`` the
factories of :mod:`injurycli.core.measures` give them) are computed for all
their roles in one call of the measure's own arithmetic
(:func:`~injurycli.core.measures.resultant_of` and the others), on the same
rows as offline, so the values are the offline signal's. A measure of any
other kind is computed by its own signal on a :class:`Character` whose arrays
are views of the buffers.
"""

from __future__ import annotations

from typing import Any, Mapping, Sequence

import numpy as np

from injurycli.core.catalogue import Measure, axis_frame_segment
from injurycli.core.character import Character, JointArrays, SegmentArrays, unit_rows
from injurycli.core.errors import InputArrayError
from injurycli.core.measures import (axial_of, compression_of, joint_load_of, neck_of, planar_of,
                                     resultant_of, tension_of)
from injurycli.core.rotation import rotate_by_form, rotation_form, row_norm

_ORDER = ("resultant_g", "joint_load", "axial_force", "planar_force", "neck_compression", "neck_tension")
"""The families computed together, in the order of the signals' rows."""


def family(measure: Measure) -> tuple[str, str] | None:
    """(kind, role) of a measure whose signal is one of :data:`_ORDER`'s kinds, else None."""
    fam = getattr(measure.signal, "family", None)
    return fam if fam is not None and fam[0] in _ORDER else None


def signal_order(measures: Sequence[Measure]) -> list[int]:
    """The measures' indices in the order a :class:`Frame` computes their signals."""
    rank = {kind: k for k, kind in enumerate(_ORDER)}
    return sorted(range(len(measures)), key=lambda i: (rank.get((family(measures[i]) or ("",))[0],
                                                                len(_ORDER)), i))


def _span(index: list[int]) -> slice | np.ndarray:
    """A slice when ``index`` is a run of consecutive numbers (a view), else an index array."""
    if index and index == list(range(index[0], index[0] + len(index))):
        return slice(index[0], index[0] + len(index))
    return np.array(index, dtype=np.int64)


class Frame:
    """Buffers for R = B x n rows of inputs, and the measures' signals computed from them.

    Parameters
    ----------
    measures : sequence of Measure
        The measures, in :func:`signal_order`.
    character : Character
        The first update's: which roles and channels are fed, masses, axes,
        which side of a joint is assumed.
    reads : set of (role, channel)
        The inputs the measures read (``(joint, "joint")`` for a joint's forces).
    shape : (B, n)
        Characters and steps per update; the rows are character-major.
    single : bool
        One character: inputs have no leading B.
    """

    def __init__(self, measures: Sequence[Measure], character: Character, reads: set[tuple[str, str]],
                 shape: tuple[int, int], single: bool) -> None:
        b, n = shape
        rows = b * n
        self.measures = list(measures)
        kinds = [family(m) for m in self.measures]
        self.acc_roles = self._roles(kinds, ("resultant_g", "axial_force", "planar_force"),
                                     [r for r, k in sorted(reads) if k == "acceleration"])
        bones = list(dict.fromkeys(role for kind, role in filter(None, kinds)
                                   if kind in ("axial_force", "planar_force")))
        neck = character.joints.get("neck")
        necked = any(k is not None and k[0] in ("neck_compression", "neck_tension") for k in kinds)
        frame_role = (axis_frame_segment("neck", neck.axis_frame)
                      if necked and neck is not None and neck.axis_world is None else None)
        self.quat_roles = list(dict.fromkeys(bones + ([frame_role] if frame_role else [])
                                             + [r for r, k in sorted(reads) if k == "orientation"]))
        self.joint_roles = self._roles(kinds, ("joint_load", "neck_compression"),
                                       [r for r, k in sorted(reads) if k == "joint"])
        self.acc = np.zeros((len(self.acc_roles), rows, 3))
        # Quaternions component first (4, roles, rows): products of components are then
        # whole rows, not numpy's slow broadcast over a short last axis.
        self.quat = np.zeros((4, len(self.quat_roles), rows))
        self.force = np.zeros((2, len(self.joint_roles), rows, 3))
        axis_world = ["neck"] if necked and neck is not None and neck.axis_world is not None else []
        self.axis_world = np.zeros((len(axis_world), rows, 3))
        self.values = np.zeros((len(self.measures), rows))
        self._plan_inputs(character, axis_world, shape, single)
        self._plan_families(kinds, character, bones, frame_role, rows)
        self.view = self._view(character, axis_world)

    @staticmethod
    def _roles(kinds: list[tuple[str, str] | None], wanted: tuple[str, ...], rest: list[str]) -> list[str]:
        first = [role for kind, role in filter(None, kinds) if kind in wanted]
        return list(dict.fromkeys(first + rest))

    def _plan_inputs(self, ch: Character, axis_world: list[str], shape: tuple[int, int], single: bool) -> None:
        """(group, role, channel, destination view in the input's shape, key) per input copied."""
        b, n = shape
        lead = (() if single else (b,)) + ((n,) if n > 1 else ())

        def dest(buf: np.ndarray) -> np.ndarray:
            view = buf.reshape(lead + buf.shape[-1:])
            assert np.shares_memory(view, buf), "a copy, not a view of the buffer"
            return view

        plan: list[tuple[str, str, str, np.ndarray, str]] = []
        for k, role in enumerate(self.acc_roles):
            plan.append(("segments", role, "acceleration", dest(self.acc[k]), f"segments.{role}.acceleration"))
        for k, role in enumerate(self.quat_roles):
            plan.append(("segments", role, "orientation", dest(self.quat[:, k].T), f"segments.{role}.orientation"))
        self.negate: list[tuple[np.ndarray, np.ndarray]] = []
        for k, role in enumerate(self.joint_roles):
            joint = ch.joints[role]
            for side, name in enumerate(("force_on_parent", "force_on_child")):
                if joint.assumed == name:  # the other side's negative (Newton's third law)
                    self.negate.append((self.force[1 - side, k], self.force[side, k]))
                else:
                    plan.append(("joints", role, name, dest(self.force[side, k]), f"joints.{role}.{name}"))
        for k, role in enumerate(axis_world):
            plan.append(("joints", role, "axis_world", dest(self.axis_world[k]), f"joints.{role}.axis_world"))
        self.plan = plan
        self.shapes = {(b, n, w) for w in (3, 4)}  # also accepted for one step: (B, 1, w) or (1, w)

    def _plan_families(self, kinds: list[tuple[str, str] | None], ch: Character, bones: list[str],
                       frame_role: str | None, rows: int) -> None:
        """Which buffer rows and which signal rows each family reads and writes."""
        def outputs(kind: str) -> tuple[slice | np.ndarray, list[str]]:
            at = [i for i, k in enumerate(kinds) if k is not None and k[0] == kind]
            return _span(at), [kinds[i][1] for i in at]  # type: ignore[index]

        self.families: list[tuple[str, Any, Any]] = []
        out, roles = outputs("resultant_g")
        if roles:
            self.families.append(("resultant_g", out, _span([self.acc_roles.index(r) for r in roles])))
        out, roles = outputs("joint_load")
        if roles:
            self.families.append(("joint_load", out, _span([self.joint_roles.index(r) for r in roles])))
        # Bones: each one's long axis in the world, all (with the neck's axis) in one rotation.
        rotated = bones + ([frame_role] if frame_role else [])
        if rotated:
            axes = [ch.segments[r].long_axis for r in bones]
            if frame_role:
                axes.append(ch.joints["neck"].axis)
            self.rotated = len(rotated)
            self.form = rotation_form(np.asarray(axes, dtype=float))
        for kind in ("axial_force", "planar_force"):
            out, roles = outputs(kind)
            if roles:
                mass = np.array([[ch.segments[r].mass] for r in roles])
                self.families.append((kind, out, (mass, _span([self.acc_roles.index(r) for r in roles]),
                                                  _span([bones.index(r) for r in roles]))))
        compression, _ = outputs("neck_compression")
        tension, _ = outputs("neck_tension")
        if "neck" in ch.joints and (kinds.count(("neck_compression", "neck")) or
                                    kinds.count(("neck_tension", "neck"))):
            neck = self.joint_roles.index("neck")
            self.families.append(("neck", (compression, tension), neck))
        self.others = [(i, m) for i, (m, k) in enumerate(zip(self.measures, kinds)) if k is None]

    def _view(self, ch: Character, axis_world: list[str]) -> Character:
        """A character whose arrays are the buffers' rows (for measures of no family)."""
        segs = {}
        for role, seg in ch.segments.items():
            segs[role] = SegmentArrays(
                self.acc[self.acc_roles.index(role)] if role in self.acc_roles else None,
                self.quat[:, self.quat_roles.index(role)].T if role in self.quat_roles else None,
                seg.mass, seg.long_axis)
        joints = {}
        for role, j in ch.joints.items():
            if role in self.joint_roles:
                k = self.joint_roles.index(role)
                joints[role] = JointArrays(self.force[0, k], self.force[1, k], j.assumed, j.axis, j.axis_frame,
                                           self.axis_world[axis_world.index(role)] if role in axis_world else None)
        return Character(np.empty(0), segs, joints)

    def fill(self, segments: Mapping[str, Mapping[str, Any]], joints: Mapping[str, Mapping[str, Any]]) -> None:
        """Copy one update's inputs into the buffers (shapes checked, naming the channel)."""
        for group, role, channel, dst, key in self.plan:
            x = (segments if group == "segments" else joints)[role][channel]
            if x.__class__ is not np.ndarray or x.shape != dst.shape:
                x = self._reshaped(x, dst.shape, key)
            dst[...] = x
        for src, dst in self.negate:
            np.negative(src, out=dst)

    def inputs(self) -> tuple[dict[str, dict[str, np.ndarray]], dict[str, dict[str, np.ndarray]]]:
        """The buffers as the ``(segments, joints)`` mappings :meth:`fill` takes (views)."""
        out: dict[str, dict[str, dict[str, np.ndarray]]] = {"segments": {}, "joints": {}}
        for group, role, channel, dst, _ in self.plan:
            out[group].setdefault(role, {})[channel] = dst
        return out["segments"], out["joints"]

    def _reshaped(self, value: Any, want: tuple[int, ...], key: str) -> np.ndarray:
        arr = np.asarray(value, dtype=float)
        if arr.shape == want:
            return arr
        if arr.size == int(np.prod(want)) and arr.shape in self.shapes | {(1, want[-1])}:
            return arr.reshape(want)
        raise InputArrayError(f"expected shape {want}, found {arr.shape}", key=key)

    def signals(self, kinematic: np.ndarray | None, xyzw: bool) -> np.ndarray | None:
        """Every measure's signal, (M, R); None when a quaternion is zero or not finite.

        ``kinematic``: the gravity vector (3,) m/s² to take from kinematic accelerations.
        """
        if kinematic is not None:
            self.acc -= kinematic
        q = self.quat
        if q.shape[1]:
            if xyzw:
                q[...] = q[[3, 0, 1, 2]]
            norm = np.sqrt(np.add.reduce(q * q, axis=0))  # the squares summed in order, as row_norm
            if not ((norm > 0) & (norm < np.inf)).all():
                return None
            q /= norm
        self.view.shared.clear()
        v = self.values
        if self.families and hasattr(self, "rotated"):
            u = rotate_by_form(q[:, :self.rotated], self.form)
        for kind, out, src in self.families:
            if kind == "resultant_g":
                v[out] = resultant_of(self.acc[src])
            elif kind == "joint_load":
                v[out] = joint_load_of(self.force[0, src], self.force[1, src])
            elif kind == "neck":
                y = (unit_rows(self.axis_world[0], "joints.neck.axis_world") if self.axis_world.shape[0]
                     else u[-1])
                on_head, on_chest = neck_of(self.force[0, src], self.force[1, src], y)
                compression, tension = out
                v[compression] = compression_of(on_head, on_chest)
                v[tension] = tension_of(on_head, on_chest)
            else:
                mass, acc, axis = src
                v[out] = (axial_of if kind == "axial_force" else planar_of)(mass, self.acc[acc], u[axis])
        for i, m in self.others:
            v[i] = m.signal(self.view)
        return v
