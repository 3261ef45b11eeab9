"""Turn a log read from disk into the scoring core's inputs, through a schema.

The schema says where each role's channels are; this module finds them in the
:class:`~injurycli.files.readers.LogData`, checks them (:mod:`injurycli.files.logcheck`),
converts them to SI and builds :class:`~injurycli.core.inputs.Segment` and
:class:`~injurycli.core.inputs.Joint` objects.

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

import difflib
import math
from dataclasses import dataclass, field

import numpy as np

from injurycli.core import catalogue
from injurycli.core.catalogue import axis_frame_segment
from injurycli.core.errors import InputArrayError, LogError, SchemaError
from injurycli.core.plausible import check_plausible
from injurycli.core.units import UNITS
from injurycli.core.inputs import Joint, Segment
from injurycli.files.logcheck import check_quaternions, check_series, check_time
from injurycli.files.readers import LogData
from injurycli.files.schema import Channel, Schema, is_number

VECTOR = ("x", "y", "z")

MAX_LISTED = 12


@dataclass
class Assembled:
    """A log's arrays in SI, ready for :func:`injurycli.score_arrays`.

    Attributes
    ----------
    time : (N,) float, s
    segments : dict of role -> Segment
        Accelerations (N, 3) m/s² as the schema says (proper or kinematic).
    joints : dict of role -> Joint
        Forces (N, 3) N.
    gravity : (3,) float, m/s²
    time_channel : str
        Where the log keeps the time, for messages.
    warnings : list of str
    """

    time: np.ndarray
    segments: dict[str, Segment]
    joints: dict[str, Joint]
    gravity: np.ndarray
    time_channel: str = "time"
    warnings: list[str] = field(default_factory=list)
    absent: list[str] = field(default_factory=list)
    """Roles the schema maps that the log lacks (``missing_roles: unavailable``)."""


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


def mapped_channels(schema: Schema) -> set[str]:
    """Every log name the schema reads (paths, and each name of a per-component channel)."""
    channels: list[Channel] = [schema.channels["time"]]
    for role in schema.segments:
        channels += [schema.segment_channel(role, kind) for kind in ("acceleration", "orientation",
                                                                    "angular_velocity")]
    for role in schema.joints:
        channels += [schema.joint_channel(role, kind) for kind in ("force_on_parent", "force_on_child")]
        axis = schema.axis_channel(role)
        channels += [axis] if axis is not None else []
    return {name for c in channels for name in ([c] if isinstance(c, str) else c)}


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
        The array as stored (unchecked), or None if no part of it is in the log;
        and the channel's name for messages.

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
        columns = tuple(f"{channel}.{c}" for c in components)
    else:
        columns = tuple(channel)
    present = [c in arrays for c in columns]
    if not any(present):
        return None, _label(channel)
    if not all(present):
        raise missing(log, columns[present.index(False)])
    parts = [np.asarray(arrays[c]) for c in columns]
    for column, part in zip(columns, parts):
        if part.ndim != 1:
            raise LogError(f"wrong shape: expected one value per sample, found {part.shape}",
                           file=log.file, key=column)
    lengths = {p.shape[0] for p in parts}
    if len(lengths) > 1:
        raise LogError(f"components have different lengths {sorted(lengths)}", file=log.file, key=_label(channel))
    return np.stack(parts, axis=1), _label(channel)


_SPELLINGS = {"m/s**2": "m/s^2", "m/s2": "m/s^2", "m/s²": "m/s^2", "mm/s**2": "mm/s^2", "sec": "s"}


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


def assemble(log: LogData, schema: Schema) -> Assembled:
    """Find, check and convert every channel the schema maps.

    Raises
    ------
    LogError
        The first problem found, naming the file, the channel and, where it
        applies, the first bad sample and its time.
    """
    file = log.file
    time_channel = schema.channels["time"]
    assert isinstance(time_channel, str)
    if time_channel not in log.arrays:
        raise missing(log, time_channel)
    check_recorded_unit(log, (time_channel,), "time", schema)
    time = check_time(np.asarray(log.arrays[time_channel]), file=file, key=time_channel)
    time = time * schema.factor("time")
    plausible(time, "time", None, file, time_channel)
    quat = tuple(schema.quaternion)
    m_si = schema.factor("mass")
    _plausible_gravity(schema)

    def series(channel: Channel, components: tuple[str, ...],
               quantity: str | None = None) -> tuple[np.ndarray | None, str]:
        """A checked channel; with a ``quantity``, in SI and within its plausibility bound."""
        raw, key = find(log, channel, components)
        if raw is None:
            return None, key
        checked = check_series(raw, len(components), time, file=file, key=key)
        if quantity is not None:
            check_recorded_unit(log, _columns(log, channel, components), quantity, schema)
            checked = _in_si(checked, schema.factor(quantity))
            plausible(checked, quantity, time, file, key)
        return checked, key

    absent: list[str] = []
    segments: dict[str, Segment] = {}
    oriented = catalogue.oriented_segments()
    for role, spec in schema.segments.items():
        acc_channel = schema.segment_channel(role, "acceleration")
        ori_channel = schema.segment_channel(role, "orientation")
        acc, _ = series(acc_channel, VECTOR, "acceleration")
        ori, ori_key = series(ori_channel, quat)
        if acc is None:
            angular, _ = find(log, schema.segment_channel(role, "angular_velocity"), VECTOR)
            if ori is None and angular is None and schema.missing_roles == "unavailable":
                absent.append(role)
                continue
            raise missing(log, acc_channel)
        if ori is None and role in oriented:
            raise missing(log, ori_channel)
        if ori is not None:
            check_quaternions(ori, time, file=file, key=ori_key)
        group = schema.body_group(role)
        mass = spec.mass if spec.mass is not None else _attr_mass(log, group)
        if mass is not None:
            mass *= m_si
            plausible(np.float64(mass), "mass", None, file, f"{group} (mass)")
        long_axis = spec.long_axis if spec.long_axis is not None else _attr_axis(log, group)
        segments[role] = Segment(
            acceleration=acc,
            orientation=ori,
            mass=mass,
            long_axis=None if long_axis is None else np.asarray(long_axis, dtype=float),
        )

    joints: dict[str, Joint] = {}
    for role, spec in schema.joints.items():
        parent_channel = schema.joint_channel(role, "force_on_parent")
        child_channel = schema.joint_channel(role, "force_on_child")
        parent, _ = series(parent_channel, VECTOR, "force")
        child, _ = series(child_channel, VECTOR, "force")
        if parent is None and child is None:
            if schema.missing_roles == "unavailable":
                absent.append(role)
                continue
            raise missing(log, child_channel)
        axis_world = None
        axis_channel = schema.axis_channel(role)
        if axis_channel is not None:
            axis_world, axis_key = series(axis_channel, VECTOR)
            if axis_world is None:
                raise missing(log, axis_channel)
            scale = np.max(np.abs(axis_world), axis=1)
            zero = np.flatnonzero(scale == 0)
            if zero.size:
                raise LogError(f"zero-length axis at sample {int(zero[0])} (t = {time[zero[0]]:.6g} s)",
                               file=file, key=axis_key)
            axis_world = axis_world / scale[:, None]  # only its direction counts; now free of overflow
        joints[role] = Joint(
            force_on_parent=parent,
            force_on_child=child,
            axis=None if spec.axis is None else np.asarray(spec.axis, dtype=float),
            axis_frame=spec.axis_frame,  # type: ignore[arg-type]
            axis_world=axis_world,
        )

    for frame in _axis_frames(schema, joints):
        if frame in segments and segments[frame].orientation is None:
            raise missing(log, schema.segment_channel(frame, "orientation"))
    if not segments and not joints:
        raise LogError(f"none of the roles of schema '{schema.name}' is in the log "
                       f"(the log has: {_listing(log)})", file=file)
    warnings: list[str] = []
    if absent:
        names = log.names()
        hints = [f"{role}{_closest_name(_label(_role_channel(schema, role)), names)}" for role in absent]
        warnings.append(f"not in the log, so their measures are not available: {', '.join(hints)}")
    return Assembled(
        time=time,
        segments=segments,
        joints=joints,
        gravity=np.asarray(schema.gravity_si(), dtype=float),
        time_channel=time_channel,
        warnings=warnings,
        absent=absent,
    )


def plausible(values: np.ndarray, quantity: str, time: np.ndarray | None, file: str, key: str) -> None:
    """:func:`~injurycli.core.plausible.check_plausible`, as a log's error naming the channel."""
    try:
        check_plausible(values, quantity, time=time)
    except InputArrayError as exc:
        raise LogError(exc.message, file=file, key=key) from None


def _plausible_gravity(schema: Schema) -> None:
    try:
        check_plausible(np.asarray(schema.gravity_si()), "acceleration")
    except InputArrayError as exc:
        raise SchemaError([f"{schema.source or schema.name}: gravity: {exc.message}"]) from None


def _in_si(checked: np.ndarray, factor: float) -> np.ndarray:
    """Scale a checked array (a float64 copy of the log's, ours to change) in place."""
    if factor != 1.0:
        checked *= factor
    return checked


def _axis_frames(schema: Schema, joints: dict[str, Joint]) -> list[str]:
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
