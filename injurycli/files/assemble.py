"""Turn a log read from disk into the scoring core's inputs, through a schema.

The schema says where each role's channels are; this module finds them in the
:class:`~injurycli.files.readers.LogData` and hands each, as it is found, to the
core's one check (:class:`~injurycli.core.character.CharacterCheck`), which
checks it, converts it to SI and builds the :class:`~injurycli.core.character.Character`
the scoring core trusts.

Which channels a mapped role needs: a segment its ``acceleration`` always;
its ``orientation`` when a measure of the catalogue reads it (the femur and tibia
measures read the legs') or, when the log has a joint whose axis a measure reads
(the neck), the segment that carries that axis (unless the schema names an
``axis_channel``), and otherwise only if the log has it. A joint needs
``force_on_parent`` or ``force_on_child``, or both. A mapped role that the log
lacks entirely is an error, or, with ``missing_roles: unavailable`` (the
``canonical`` schema), leaves its measures not available with a warning.

Masses and long axes come from the schema, else from the attributes ``mass``
and ``long_axis`` of the body's group (``channels.body``, by default
``bodies/{body}``); the schema wins where both give one.
"""

from __future__ import annotations

import math
from collections import Counter
from dataclasses import field
from typing import Mapping

import numpy as np

from injurycli.core.records import record
from injurycli.core import catalogue
from injurycli.core.catalogue import axis_frame_segment
from injurycli.core.character import Character, CharacterCheck, JointArrays, SegmentArrays
from injurycli.core.errors import InputArrayError, LogError, SchemaError
from injurycli.core.plausible import check_plausible
from injurycli.core.units import UNITS
from injurycli.core.inputs import JOINT_ROLES, Joint, Segment
from injurycli.files.readers import LogData
from injurycli.files.schema import JOINT_CHANNELS, MOMENT_CHANNELS, Channel, Schema, is_number

VECTOR = ("x", "y", "z")

MAX_LISTED = 12


@record
class Assembled:
    """A log as the scoring core's checked character.

    Attributes
    ----------
    character : Character
        Checked, SI, proper accelerations (:func:`~injurycli.core.character.character_arrays`).
    time_channel : str
        Where the log keeps the time, for messages.
    warnings : list of str
    absent : list of str
        Roles the schema maps that the log lacks (``missing_roles: unavailable``).
    """

    character: Character
    time_channel: str = "time"
    warnings: list[str] = field(default_factory=list)
    absent: list[str] = field(default_factory=list)

    @property
    def time(self) -> np.ndarray:
        """(N,) float, s: the checked sample times."""
        return self.character.time


def _label(channel: Channel) -> str:
    return channel if isinstance(channel, str) else ", ".join(channel)


def _listing(log: LogData) -> str:
    names = log.names()
    shown = ", ".join(names[:MAX_LISTED])
    if len(names) > MAX_LISTED:
        shown += f", and {len(names) - MAX_LISTED} more"
    return shown or "nothing"


def missing(log: LogData, channel: Channel) -> LogError:
    """The error for a channel the schema maps but the log lacks, with the closest name the log has."""
    hint = _closest_name(_label(channel), log.names())
    return LogError(f"missing channel{hint or f' (the log has: {_listing(log)})'}", file=log.file,
                    key=_label(channel))


def _role_channel(schema: Schema, role: str) -> Channel:
    """The channel that tells whether a role is in a log: a segment's acceleration, a joint's force."""
    if role in schema.segments:
        return schema.segment_channel(role, "acceleration")
    return schema.joint_channel(role, "force_on_child")


def _closest_name(channel: str, names: list[str]) -> str:
    """``" (did you mean 'x'?)"`` for the log name that differs from ``channel`` in one
    ``/``-part only (a body or joint name, mostly) and closely there, else ``""``.

    Examples
    --------
    >>> _closest_name("bodies/thorx/acceleration", ["bodies/thorax/acceleration", "bodies/head/acceleration"])
    " (did you mean 'bodies/thorax/acceleration'?)"
    >>> _closest_name("bodies/torso/acceleration", ["bodies/chest/acceleration"])
    ''
    """
    import difflib  # for messages only

    parts = channel.split("/")
    best, score = "", 0.0
    for name in names:
        other = name.split("/")
        differ = [i for i, (a, b) in enumerate(zip(parts, other)) if a != b]
        if len(other) != len(parts) or len(differ) != 1:
            continue
        a, b = parts[differ[0]].lower(), other[differ[0]].lower()
        ratio = 1.0 if a == b else difflib.SequenceMatcher(None, a, b).ratio()
        if ratio >= 0.75 and ratio > score:
            best, score = name, ratio
    return f" (did you mean '{best}'?)" if best else ""


def _schema_channels(schema: Schema) -> list[Channel]:
    """Every channel the schema maps, once per role that maps it."""
    channels: list[Channel] = [schema.channels["time"]]
    for role in schema.segments:
        channels += [schema.segment_channel(role, kind) for kind in ("acceleration", "orientation",
                                                                    "angular_velocity")]
    for role in schema.joints:
        channels += [schema.joint_channel(role, kind) for kind in JOINT_CHANNELS]
        axis = schema.axis_channel(role)
        channels += [axis] if axis is not None else []
    return channels


def mapped_channels(schema: Schema) -> set[str]:
    """Every log name the schema reads (paths, and each name of a per-component channel)."""
    return {name for c in _schema_channels(schema) for name in ([c] if isinstance(c, str) else c)}


def fit_warnings(log: LogData, schema: Schema, *, explicit: bool) -> list[str]:
    """Warnings that a schema may not be this log's: two roles on one body; and, for a schema
    the caller chose, most of the log's channels left unread."""
    out = []
    by_channel: dict[Channel, list[str]] = {}
    for role in schema.segments:
        by_channel.setdefault(schema.segment_channel(role, "acceleration"), []).append(role)
    for channel, roles in by_channel.items():
        if len(roles) > 1:
            out.append(f"segments {' and '.join(roles)} are one body ({_label(channel)}): one body "
                       "cannot play two roles, so one of them is mapped wrongly")
    if explicit:
        names = [n for n in log.names() if n != schema.channels["time"]]
        used = mapped_channels(schema)
        unused = [n for n in names if n not in used]
        if names and len(unused) > len(names) / 2:
            named = log.attr("", "schema")
            own = (f"; the log names schema '{named.strip()}', which the schema given overrides"
                   if isinstance(named, str) and named.strip() and "\n" not in named.strip() else
                   "; the log carries its own schema, which the schema given overrides"
                   if isinstance(named, str) and named.strip() else "")
            out.append(f"schema '{schema.name}' reads {len(names) - len(unused)} of the log's {len(names)} "
                       f"channels (is it this log's schema?){own}")
    return out


def find(log: LogData, channel: Channel, components: tuple[str, ...]) -> tuple[np.ndarray | None, str]:
    """Find a channel in a log.

    Parameters
    ----------
    channel : Channel
        A path (a dataset, or the columns ``<path>.x`` ...), or one name per component.
    components : tuple of str
        The component suffixes in array order, e.g. ``("w", "x", "y", "z")``.

    Returns
    -------
    array or None, str
        The array as stored (unchecked; the log's own array, or its columns stacked), or
        None if no part of it is in the log; and the channel's name for messages.

    Examples
    --------
    >>> log = LogData("x.csv", "csv", {"a.x": np.zeros(2), "a.y": np.ones(2), "a.z": np.zeros(2)})
    >>> find(log, "a", VECTOR)[0].tolist()
    [[0.0, 1.0, 0.0], [0.0, 1.0, 0.0]]
    >>> find(log, "b", VECTOR)
    (None, 'b')
    """
    arrays = log.arrays
    if isinstance(channel, str):
        if channel in arrays:
            return arrays[channel], channel
        stored = log.vectors.get(channel)
        if stored is not None and stored[0] == tuple(components):
            return stored[1], channel  # a CSV reader's columns, already side by side
        columns = tuple(f"{channel}.{c}" for c in components)
    else:
        columns = tuple(channel)
    present = [c in arrays for c in columns]
    if not any(present):
        return None, _label(channel)
    if not all(present):
        raise missing(log, columns[present.index(False)])
    parts = [np.asarray(arrays[c]) for c in columns]
    check_components(log, channel, columns, [p.shape for p in parts])
    return np.stack(parts, axis=1), _label(channel)


def check_components(log: LogData, channel: Channel, columns: tuple[str, ...],
                     shapes: list[tuple[int, ...]]) -> None:
    """A channel given one column per component: each one value per sample, all of one length."""
    for column, shape in zip(columns, shapes):
        if len(shape) != 1:
            raise LogError(f"wrong shape: expected one value per sample, found {shape}", file=log.file, key=column)
    lengths = {shape[0] for shape in shapes}
    if len(lengths) > 1:
        raise LogError(f"components have different lengths {sorted(lengths)}", file=log.file, key=_label(channel))


_SPELLINGS = {"m/s**2": "m/s^2", "m/s2": "m/s^2", "m/s²": "m/s^2", "mm/s**2": "mm/s^2", "sec": "s",
              "Nm": "N*m", "N.m": "N*m", "N·m": "N*m", "N m": "N*m", "Nmm": "N*mm", "kNm": "kN*m",
              "rad/sec": "rad/s", "deg/sec": "deg/s", "°/s": "deg/s"}


def _columns(log: LogData, channel: Channel, components: tuple[str, ...]) -> tuple[str, ...]:
    if isinstance(channel, str):
        return (channel,) if channel in log.arrays else tuple(f"{channel}.{c}" for c in components)
    return tuple(channel)


def check_recorded_unit(log: LogData, columns: tuple[str, ...], quantity: str, schema: Schema) -> None:
    """Raise :class:`LogError` where a column's own unit (a CSV units row, an ISO-MME ``Unit``
    line) is a known unit of ``quantity`` other than the schema's; other spellings pass."""
    expected = schema.units[quantity]
    for column in columns:
        recorded = log.attr(column, "unit") or log.attr(column, "Unit")
        if not isinstance(recorded, str):
            continue
        unit = _SPELLINGS.get(recorded.strip(), recorded.strip())
        if unit in UNITS[quantity] and unit != expected:
            raise LogError(f"the log gives its unit as {recorded!r}, the schema's units.{quantity} is "
                           f"{expected!r}: set units.{quantity} to match", file=log.file, key=column)


def assemble(log: LogData, schema: Schema, *, extra: tuple[str, ...] = (),
             chunk: tuple[np.ndarray, int] | None = None) -> Assembled:
    """Find every channel the schema maps, and check and convert each once.

    Angular velocities and joint moments are read only for the roles whose measures
    read them: those scored always, and those of the measure sets ``extra`` (``("crash",)``).

    ``chunk`` is for a log scored in chunks (:mod:`injurycli.files.stream`): ``log`` then
    holds samples ``[offset, offset + L)`` of every mapped channel, whose layouts were
    checked whole (:func:`injurycli.files.stream.check_layouts`), and ``chunk`` is their
    checked time (L,) s and ``offset``; messages name the log's sample indices.

    Raises
    ------
    LogError
        The first problem found, naming the file, the channel and, where it
        applies, the first bad sample and its time.
    """
    time_channel = time_prelude(log, schema)
    try:
        found = _Found(log, schema, time_channel, extra, chunk)
        for role in schema.segments:
            found.segment(role)
        for role in schema.joints:
            found.joint(role)
    except InputArrayError as exc:
        raise LogError(exc.message, file=log.file, key=exc.key) from None
    for frame in _axis_frames(schema, found.joints):
        if frame in found.segments and not found.segments[frame].given("orientation"):
            raise missing(log, schema.segment_channel(frame, "orientation"))
    if not found.segments and not found.joints:
        raise LogError(f"none of the roles of schema '{schema.name}' is in the log "
                       f"(the log has: {_listing(log)})", file=log.file)
    warnings = []
    said = [role for role in found.absent if role in found.needed]  # a knee matters only with --crash
    if said:
        names = log.names()
        hints = [f"{role}{_closest_name(_label(_role_channel(schema, role)), names)}" for role in said]
        warnings.append(f"not in the log, so their measures are not available: {', '.join(hints)}")
    return Assembled(Character(found.time, found.segments, found.joints), time_channel, warnings,
                     found.absent)


def time_prelude(log: LogData, schema: Schema) -> str:
    """The checks before any value is read: the time channel is there, in the schema's unit
    (if the log says), and the schema's gravity is plausible. Returns the time channel."""
    time_channel = schema.channels["time"]
    assert isinstance(time_channel, str)
    if time_channel not in log.arrays:
        raise missing(log, time_channel)
    check_recorded_unit(log, (time_channel,), "time", schema)
    _plausible_gravity(schema)
    return time_channel


def character_check(schema: Schema, time_channel: str) -> CharacterCheck:
    """The core's checks with the schema's conversions and the log's time channel name; the
    arrays found are the check's to convert in place (a reader's, or a chunk's)."""
    units = {q: schema.factor(q) for q in UNITS}
    return CharacterCheck(acceleration=schema.acceleration,  # type: ignore[arg-type]
                          gravity=schema.gravity_si(), quaternion=schema.quaternion,  # type: ignore[arg-type]
                          units=units, names={"time": time_channel}, owned=True)


class _Found:
    """The channels of the roles a schema maps, found in a log and checked as each is found."""

    def __init__(self, log: LogData, schema: Schema, time_channel: str, extra: tuple[str, ...] = (),
                 chunk: tuple[np.ndarray, int] | None = None) -> None:
        self.log, self.schema = log, schema
        needs = [m.needs for m in catalogue.measures() + catalogue.of_sets(extra)]
        self.rotating = {r for n in needs for r in n.angular_velocity}
        self.twisting = {r for n in needs for r in n.moments}
        joints = {r for n in needs for r in n.joints + n.moments + n.joint_axis + n.joint_frame}
        self.needed = {r for n in needs for r in n.segments} | joints | {
            s for j in joints for s in JOINT_ROLES.get(j, ())}
        self.check = character_check(schema, time_channel)
        self.uses = Counter(_label(c) for c in _schema_channels(schema))
        if chunk is None:
            self.time = self.check.time(log.arrays[time_channel])
        else:
            self.time, self.check.offset = chunk
            self.check.layout = False
        self.segments: dict[str, SegmentArrays] = {}
        self.joints: dict[str, JointArrays] = {}
        self.absent: list[str] = []

    def find(self, channel: Channel, components: tuple[str, ...], key: str,
             quantity: str | None = None) -> np.ndarray | None:
        """A channel as stored (None if the log lacks it), named for the checks; with a
        ``quantity``, its recorded unit (if any) must be the schema's."""
        raw, name = find(self.log, channel, components)
        self.check.names[key] = name
        if raw is not None and quantity is not None:
            check_recorded_unit(self.log, _columns(self.log, channel, components), quantity, self.schema)
        return None if raw is None else self.own(raw, name)

    def own(self, raw: np.ndarray, name: str) -> np.ndarray:
        """A log's array for the check, which converts it in place (the check owns what the
        readers read for it): a copy if another role maps the same channel (two roles on
        one body) or it is read-only."""
        raw = np.asarray(raw)
        return np.array(raw) if self.uses[name] > 1 or not raw.flags.writeable else raw

    def segment(self, role: str) -> None:
        log, schema, key = self.log, self.schema, f"segments.{role}"
        acc_channel = schema.segment_channel(role, "acceleration")
        ori_channel = schema.segment_channel(role, "orientation")
        acc = self.find(acc_channel, VECTOR, f"{key}.acceleration", "acceleration")
        ori = self.find(ori_channel, tuple(schema.quaternion), f"{key}.orientation")
        angular_channel = schema.segment_channel(role, "angular_velocity")
        angular = self.find(angular_channel, VECTOR, f"{key}.angular_velocity", "angular_velocity") \
            if role in self.rotating else None
        if acc is None:
            if ori is None and find(log, angular_channel, VECTOR)[0] is None \
                    and schema.missing_roles == "unavailable":
                self.absent.append(role)
                return
            raise missing(log, acc_channel)
        if ori is None and role in catalogue.oriented_segments():
            raise missing(log, ori_channel)
        spec, group = schema.segments[role], schema.body_group(role)
        self.check.names[f"{key}.mass"] = f"{group} (mass)"
        mass = spec.mass if spec.mass is not None else _attr_mass(log, group)
        long_axis = spec.long_axis if spec.long_axis is not None else _attr_axis(log, group)
        self.segments[role] = self.check.segment(
            role, Segment(acceleration=acc, orientation=ori, mass=mass, long_axis=long_axis,
                          angular_velocity=angular), self.time)

    def joint(self, role: str) -> None:
        schema, key = self.schema, f"joints.{role}"
        spec = schema.joints[role]
        parent = self.find(schema.joint_channel(role, "force_on_parent"), VECTOR, f"{key}.force_on_parent",
                           "force")
        child_channel = schema.joint_channel(role, "force_on_child")
        child = self.find(child_channel, VECTOR, f"{key}.force_on_child", "force")
        if parent is None and child is None:
            if schema.missing_roles == "unavailable":
                self.absent.append(role)
                return
            raise missing(self.log, child_channel)
        axis_world = None
        axis_channel = schema.axis_channel(role)
        if axis_channel is not None:
            axis_world = self.find(axis_channel, VECTOR, f"{key}.axis_world")
            if axis_world is None:
                raise missing(self.log, axis_channel)
        moments = {kind: self.find(schema.joint_channel(role, kind), VECTOR, f"{key}.{kind}", "moment")
                   for kind in MOMENT_CHANNELS if role in self.twisting}
        joint = Joint(force_on_parent=parent, force_on_child=child, axis=spec.axis,
                      axis_frame=spec.axis_frame, axis_world=axis_world, forward=spec.forward,
                      **moments)  # type: ignore[arg-type]
        self.joints[role] = self.check.joint(role, joint, self.time)


def _plausible_gravity(schema: Schema) -> None:
    try:
        check_plausible(np.asarray(schema.gravity_si()), "acceleration")
    except InputArrayError as exc:
        raise SchemaError([f"{schema.source or schema.name}: gravity: {exc.message}"]) from None


def _axis_frames(schema: Schema, joints: Mapping[str, JointArrays]) -> list[str]:
    """Segments whose orientation carries the axis of a joint in the log that a measure needs
    (a joint whose schema names an ``axis_channel`` needs none)."""
    out = []
    for role in catalogue.axis_joints():
        spec = schema.joints.get(role)
        if spec is not None and spec.axis_channel is None and role in joints:
            out.append(axis_frame_segment(role, spec.axis_frame))
    return out


def _attr_mass(log: LogData, group: str) -> float | None:
    value = log.attr(group, "mass")
    if value is None:
        return None
    if not is_number(value) or not value > 0 or not math.isfinite(value):
        raise LogError(f"attribute mass must be a number > 0, found {value!r}", file=log.file, key=group)
    return float(value)


def _attr_axis(log: LogData, group: str) -> list[float] | None:
    value = log.attr(group, "long_axis")
    if value is None:
        return None
    ok = (isinstance(value, (list, tuple)) and len(value) == 3 and all(is_number(v) for v in value)
          and all(math.isfinite(v) for v in value) and any(v != 0 for v in value))
    if not ok:
        raise LogError(f"attribute long_axis must be 3 finite numbers, not all zero, found {value!r}",
                       file=log.file, key=group)
    return [float(v) for v in value]
