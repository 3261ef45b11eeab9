"""Every measure's signal for a few rows at a time, the roles of one kind stacked.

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

Where numba is installed (the ``fast`` extra; :mod:`injurycli.core.jit`) the families'
signals are one compiled loop over the rows instead (:func:`_signals_loop`), in the
offline scorer's arithmetic: the same doubles as each measure's own signal on the
whole log, rotations included (the numpy form rotates every bone in one product,
equal to rounding).
"""

from __future__ import annotations

from typing import Any, Mapping, Sequence

import numpy as np

from injurycli.core import jit
from injurycli.core.catalogue import Measure, axis_frame_segment
from injurycli.core.character import Character, JointArrays, SegmentArrays, unit_rows
from injurycli.core.errors import InputArrayError
from injurycli.core.measures import (axial_of, compression_of, joint_load_of, neck_of, planar_of,
                                     resultant_of, tension_of)
from injurycli.core.rotation import rotate_by_form, rotation_form, row_norm
from injurycli.core.units import STANDARD_GRAVITY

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
    compiled : bool
        Compute the families' signals in one compiled loop (:func:`_signals_loop`) when
        numba is installed; the numpy calls otherwise, and for a neck axis given in the world.
    """

    def __init__(self, measures: Sequence[Measure], character: Character, reads: set[tuple[str, str]],
                 shape: tuple[int, int], single: bool, compiled: bool = False) -> None:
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
        self.loop = _signals_loop.loop() if compiled and not axis_world else None
        if self.loop is not None:
            self._plan_loop(character, bones, frame_role)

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
            self.axes = np.asarray(axes, dtype=float).reshape(-1, 3)
            self.form = rotation_form(self.axes)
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

    def _plan_loop(self, ch: Character, bones: list[str], frame_role: str | None) -> None:
        """The families as the index tables :func:`_signals_loop` reads (rows of ints)."""
        def rows(index: slice | np.ndarray) -> np.ndarray:
            return np.arange(index.start, index.stop) if isinstance(index, slice) else np.asarray(index)

        res, loads, bone, mass = [], [], [], []
        neck = [-1, -1, -1]
        for kind, out, src in self.families:
            if kind in ("resultant_g", "joint_load"):
                (res if kind == "resultant_g" else loads).extend(zip(rows(out), rows(src)))
            elif kind == "neck":
                compression, tension = (rows(x) for x in out)
                neck = [int(compression[0]) if compression.size else -1,
                        int(tension[0]) if tension.size else -1, int(src)]
            else:
                m, acc, axis = src
                bone.extend((o, a, x, kind == "planar_force") for o, a, x in zip(rows(out), rows(acc), rows(axis)))
                mass.extend(m[:, 0])
        table = lambda x, width: np.array(x, dtype=np.int64).reshape(-1, width)  # noqa: E731
        self.tables = (getattr(self, "axes", np.zeros((0, 3))), table(res, 2), table(loads, 2), table(bone, 4),
                       np.array(mass, dtype=float), np.array(neck, dtype=np.int64))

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
        """Every measure's signal, (M, R); None when a quaternion is zero or not finite, or
        a signal is not finite.

        ``kinematic``: the gravity vector (3,) m/s² to take from kinematic accelerations.
        """
        if self.loop is not None:
            gravity = _NO_GRAVITY if kinematic is None else kinematic
            if self.loop(self.acc, self.quat, self.force, self.values, gravity, kinematic is not None, xyzw,
                         *self.tables):
                return None
            if not self.others:
                return self.values
            self.view.shared.clear()
            for i, m in self.others:
                self.values[i] = m.signal(self.view)
            return self.values if np.isfinite(self.values).all() else None
        return self._numpy_signals(kinematic, xyzw)

    def _numpy_signals(self, kinematic: np.ndarray | None, xyzw: bool) -> np.ndarray | None:
        """:meth:`signals` with numpy: the families' own functions, on every row at once."""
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
        return v if np.isfinite(v).all() else None


_NO_GRAVITY = np.zeros(3)


# -- the same signals as one compiled loop (core/jit.py), where numba is installed --

@jit.kernel
def _signals_loop(acc, quat, force, values, gravity, kinematic, xyzw, axes, res, loads, bones, mass,
                  neck):  # pragma: no cover - compiled by numba (tests run it through Frame both ways)
    """Frame.signals' arithmetic one row at a time: 0, or 1 for a bad quaternion, 2 for a
    signal that is not finite. The bones' axes are rotated in :func:`rotate`'s arithmetic."""
    rows = values.shape[1]
    u = np.empty((axes.shape[0], 3))
    q = np.empty(4)
    for r in range(rows):
        if kinematic:
            for k in range(acc.shape[0]):
                for i in range(3):
                    acc[k, r, i] = acc[k, r, i] - gravity[i]
        for k in range(quat.shape[1]):
            for i in range(4):
                q[i] = quat[(i + 3) % 4 if xyzw else i, k, r]
            norm = np.sqrt(q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3])
            if not (norm > 0.0 and norm < np.inf):
                return 1
            for i in range(4):
                quat[i, k, r] = q[i] / norm
        for k in range(axes.shape[0]):  # v + 2 (w (u x v) + u x (u x v)), as rotate
            w, x, y, z = quat[0, k, r], quat[1, k, r], quat[2, k, r], quat[3, k, r]
            v0, v1, v2 = axes[k, 0], axes[k, 1], axes[k, 2]
            c0, c1, c2 = y * v2 - z * v1, z * v0 - x * v2, x * v1 - y * v0
            d0, d1, d2 = y * c2 - z * c1, z * c0 - x * c2, x * c1 - y * c0
            u[k, 0] = v0 + (w * c0 + d0) * 2.0
            u[k, 1] = v1 + (w * c1 + d1) * 2.0
            u[k, 2] = v2 + (w * c2 + d2) * 2.0
        for p in range(res.shape[0]):
            a = acc[res[p, 1], r]
            values[res[p, 0], r] = np.sqrt(a[0] * a[0] + a[1] * a[1] + a[2] * a[2]) / STANDARD_GRAVITY
        for p in range(loads.shape[0]):
            fp, fc = force[0, loads[p, 1], r], force[1, loads[p, 1], r]
            values[loads[p, 0], r] = (np.sqrt(fp[0] * fp[0] + fp[1] * fp[1] + fp[2] * fp[2])
                                      + np.sqrt(fc[0] * fc[0] + fc[1] * fc[1] + fc[2] * fc[2])) / 1e3
        for p in range(bones.shape[0]):
            a, e = acc[bones[p, 1], r], u[bones[p, 2]]
            along = a[0] * e[0] + a[2] * e[2] + a[1] * e[1] + 0.0
            if bones[p, 3] == 0:
                size = np.abs(along)
            else:
                s0, s1, s2 = a[0] - along * e[0], a[1] - along * e[1], a[2] - along * e[2]
                size = np.sqrt(s0 * s0 + s1 * s1 + s2 * s2)
            values[bones[p, 0], r] = mass[p] * size / 1e3
        if neck[2] >= 0:
            fp, fc, e = force[0, neck[2], r], force[1, neck[2], r], u[axes.shape[0] - 1]
            head = (fc[0] * e[0] + fc[2] * e[2] + fc[1] * e[1] + 0.0) / 1e3
            chest = (fp[0] * e[0] + fp[2] * e[2] + fp[1] * e[1] + 0.0) / 1e3
            # numpy's maximum(x, 0) and minimum(x, 0), NaN and -0 kept
            head_up, head_down = (0.0 if head < 0.0 else head), (0.0 if head > 0.0 else head)
            chest_up, chest_down = (0.0 if chest < 0.0 else chest), (0.0 if chest > 0.0 else chest)
            if neck[0] >= 0:
                values[neck[0], r] = head_up - chest_down
            if neck[1] >= 0:
                values[neck[1], r] = chest_up - head_down
        for p in range(values.shape[0]):
            if not np.isfinite(values[p, r]):
                return 2
    return 0
