"""The character schema (docs/model.md §6): what a character is and how its log names channels.

A schema is YAML, loaded with a safe loader and validated against the JSON Schema
shipped as ``injurycli/data/character.schema.json`` (point an editor at it to
check and complete schema files), then against the rules a JSON Schema cannot
express. Every problem is collected and raised at once in one
:class:`~injurycli.core.errors.SchemaError`, one line per problem, each naming the
file and the key path::

    cmu.yaml: segments.upper_leg_l.mass: must be > 0, found -7

Values in the schema and in the log are in the schema's ``units``; ``gravity``
is in ``units.acceleration``; a criteria ``window`` is in ``units.time`` unless it
carries its unit (``"36 ms"``), and an ``iarv`` is in the measure's unit (g, kN)
unless it carries one of the same quantity (``"4000 N"``).
"""

from __future__ import annotations

import math
import os
import stat
import string
from dataclasses import field, replace
from functools import lru_cache
from typing import TYPE_CHECKING, Any, Iterable, Mapping

from injurycli.core.records import record
from injurycli.core import catalogue
from injurycli.core.criteria import apply_overrides, every_criterion
from injurycli.core.errors import InjuryError, SchemaError
from injurycli.core.inputs import JOINT_ROLES, SEGMENT_ROLES
from injurycli.core.packaged import PACKAGE, data_path
from injurycli.core.units import UNITS, parse_quantity
from injurycli.files.yamlio import MAX_TEXT, is_yaml_error, load_yaml

if TYPE_CHECKING:  # pragma: no cover - pathlib is imported where a Path is asked for
    from pathlib import Path

Channel = str | tuple[str, ...]
"""A log channel: one path (an (N, k) dataset, or CSV columns ``<path>.x`` ...),
or one name per component (each an (N,) dataset or CSV column), in array order."""

SEGMENT_CHANNELS: tuple[str, ...] = ("acceleration", "orientation", "angular_velocity")
JOINT_CHANNELS: tuple[str, ...] = ("force_on_parent", "force_on_child", "moment_on_parent", "moment_on_child")
MOMENT_CHANNELS: tuple[str, ...] = ("moment_on_parent", "moment_on_child")
"""Optional joint channels: moments about the joint's anchor (docs/model.md §7), read when a measure needs them."""

DEFAULT_UNITS: dict[str, str] = {"time": "s", "acceleration": "m/s^2", "force": "N", "mass": "kg",
                                 "moment": "N*m", "angular_velocity": "rad/s"}
DEFAULT_CHANNELS: dict[str, Channel] = {
    "time": "time",
    "body": "bodies/{body}",
    "acceleration": "bodies/{body}/acceleration",
    "orientation": "bodies/{body}/orientation",
    "angular_velocity": "bodies/{body}/angular_velocity",
    "force_on_parent": "joints/{joint}/force_on_parent",
    "force_on_child": "joints/{joint}/force_on_child",
    "moment_on_parent": "joints/{joint}/moment_on_parent",
    "moment_on_child": "joints/{joint}/moment_on_child",
}
"""The canonical layout of docs/model.md §7, as channel templates."""

DEFAULT_GRAVITY: tuple[float, float, float] = (0.0, 0.0, -9.80665)


@record(frozen=True)
class SegmentSpec:
    """Where a log keeps one segment role.

    Attributes
    ----------
    body : str
        The body's name in the log (fills ``{body}`` in the channel templates).
    mass : float or None
        In the schema's ``units.mass``; None to take it from the log.
    long_axis : (3,) tuple of float or None
        Local-frame long axis; None to take it from the log.
    columns : mapping of channel kind -> Channel
        Explicit names that replace the templates for this segment.
    """

    body: str
    mass: float | None = None
    long_axis: tuple[float, float, float] | None = None
    columns: Mapping[str, Channel] = field(default_factory=dict)


@record(frozen=True)
class JointSpec:
    """Where a log keeps one joint role.

    Attributes
    ----------
    joint : str
        The joint's name in the log (fills ``{joint}`` in the channel templates).
    axis : (3,) tuple of float or None
        The joint's Y axis in the ``axis_frame`` segment's local frame.
    axis_frame : {"child", "parent"}
    forward : (3,) tuple of float or None
        The joint's forward X axis in the same frame (neck only, for Nij); None: (1, 0, 0).
    axis_channel : Channel or None
        A world-frame axis channel in the log, (N, 3).
    columns : mapping of channel kind -> Channel
    parent_body, child_body : str or None
        For recorders only: the engine bodies on either side of a joint that
        spans several of them (dm_control's CMU neck is thorax -> lowerneck ->
        upperneck -> head). None means the body of the role's parent (child)
        segment. Scoring a log does not use them.
    """

    joint: str
    axis: tuple[float, float, float] | None = None
    axis_frame: str = "child"
    axis_channel: Channel | None = None
    columns: Mapping[str, Channel] = field(default_factory=dict)
    forward: tuple[float, float, float] | None = None
    parent_body: str | None = None
    child_body: str | None = None


@record(frozen=True)
class Schema:
    """A validated character schema.

    Examples
    --------
    >>> s = load_schema("canonical")
    >>> s.name, s.quaternion, s.segment_channel("head", "acceleration")
    ('canonical', 'wxyz', 'bodies/head/acceleration')
    >>> s.joint_channel("neck", "force_on_child")
    'joints/neck/force_on_child'
    """

    name: str
    segments: Mapping[str, SegmentSpec]
    joints: Mapping[str, JointSpec] = field(default_factory=dict)
    description: str = ""
    units: Mapping[str, str] = field(default_factory=lambda: dict(DEFAULT_UNITS))
    acceleration: str = "proper"
    gravity: tuple[float, float, float] = DEFAULT_GRAVITY
    quaternion: str = "wxyz"
    missing_roles: str = "error"
    channels: Mapping[str, Channel] = field(default_factory=lambda: dict(DEFAULT_CHANNELS))
    criteria: Mapping[str, Mapping[str, Any]] = field(default_factory=dict)
    hic: str | None = None
    source: str = ""
    text: str = field(default="", compare=False, repr=False)
    """The YAML text the schema was parsed from ("" if built in code); recorders
    embed it in the logs they write."""

    def factor(self, quantity: str) -> float:
        """The factor that converts this schema's unit of ``quantity`` to SI."""
        return UNITS[quantity][self.units[quantity]]

    def gravity_si(self) -> tuple[float, float, float]:
        """The gravity vector in m/s² (``gravity`` itself is in ``units.acceleration``)."""
        f = self.factor("acceleration")
        return (self.gravity[0] * f, self.gravity[1] * f, self.gravity[2] * f)

    def segment_channel(self, role: str, kind: str) -> Channel:
        """The log name of a segment role's channel (``acceleration``, ...)."""
        spec = self.segments[role]
        return _fill(spec.columns.get(kind, self.channels[kind]), "{body}", spec.body)

    def body_group(self, role: str) -> str:
        """The log group whose attributes (``mass``, ``long_axis``) describe a segment."""
        return _fill(self.channels["body"], "{body}", self.segments[role].body)  # type: ignore[return-value]

    def joint_channel(self, role: str, kind: str) -> Channel:
        """The log name of a joint role's force or moment channel."""
        spec = self.joints[role]
        return _fill(spec.columns.get(kind, self.channels[kind]), "{joint}", spec.joint)

    def axis_channel(self, role: str) -> Channel | None:
        """The log name of a joint's world-frame axis channel, if the schema names one."""
        spec = self.joints[role]
        if spec.axis_channel is None:
            return None
        return _fill(spec.axis_channel, "{joint}", spec.joint)


def _fill(channel: Channel, placeholder: str, name: str) -> Channel:
    if isinstance(channel, str):
        return channel.replace(placeholder, name)
    return tuple(c.replace(placeholder, name) for c in channel)


# --------------------------------------------------------------------------- loading


def json_schema() -> dict[str, Any]:
    """The JSON Schema (draft 2020-12) of character schema files.

    The package data ``injurycli/data/character.schema.json`` (which accepts any
    measure id under ``criteria``), with exactly one ``criteria`` key per measure
    of the catalogue (so a measure registered from outside the package can be
    overridden in a schema, and a misspelt id is reported).

    Examples
    --------
    >>> criteria = json_schema()["properties"]["criteria"]["properties"]
    >>> list(criteria)[:3], criteria["D_NC"]
    (['hic', 'D_H', 'D_NC'], {'$ref': '#/$defs/criterion'})
    """
    return _json_schema(catalogue.version())


@lru_cache(maxsize=1)
def _json_schema_data() -> str:
    with open(data_path("character.schema.json"), encoding="utf-8") as fh:
        return fh.read()


@lru_cache(maxsize=4)
def _json_schema(version: int) -> dict[str, Any]:
    import json

    data = json.loads(_json_schema_data())
    criteria = data["properties"]["criteria"]
    criteria["properties"].update({mid: criteria["additionalProperties"] for mid in catalogue.every_id()})
    criteria["additionalProperties"] = False
    return data


def _schemas_dir() -> str:
    packaged = os.path.join(PACKAGE, "schemas")
    if os.path.isdir(packaged):
        return packaged
    return os.path.join(os.path.dirname(PACKAGE), "schemas")  # editable install / source tree


def bundled_schema_files() -> dict[str, str]:
    """The bundled schemas, name -> the path of its file, sorted by name (as
    :func:`bundled_schemas`, without :mod:`pathlib`, which scoring a log need not import).

    Examples
    --------
    >>> list(bundled_schema_files())[:2]
    ['canonical', 'cmu-humanoid']
    """
    folder = _schemas_dir()
    try:
        names = sorted(n for n in os.listdir(folder) if n.endswith(".yaml"))
    except OSError:
        return {}
    return {n[: -len(".yaml")]: os.path.join(folder, n) for n in names}


def bundled_schemas() -> dict[str, Path]:
    """The bundled schemas, name -> file, sorted by name.

    Examples
    --------
    >>> "canonical" in bundled_schemas()
    True
    """
    from pathlib import Path

    return {name: Path(path) for name, path in bundled_schema_files().items()}


def did_you_mean(word: str, candidates: Iterable[str]) -> str:
    """Return ``" (did you mean 'x'?)"`` for the closest candidate, or ``""``.

    Examples
    --------
    >>> did_you_mean("hed", ["head", "chest"])
    " (did you mean 'head'?)"
    >>> did_you_mean("kn", ["N", "kN", "lbf"])
    " (did you mean 'kN'?)"
    >>> did_you_mean("zzz", ["head"])
    ''
    """
    candidates = [str(c) for c in candidates]
    lowered = {c.lower(): c for c in candidates}
    if str(word).lower() in lowered:
        return f" (did you mean '{lowered[str(word).lower()]}'?)"
    import difflib  # for messages only

    match = difflib.get_close_matches(str(word).lower(), list(lowered), n=1, cutoff=0.6)
    return f" (did you mean '{lowered[match[0]]}'?)" if match else ""


def load_schema(spec: "Schema | str | os.PathLike[str]", *, source: str | None = None) -> Schema:
    """Load and validate a character schema.

    Parameters
    ----------
    spec : Schema, str or path
        A :class:`Schema` (returned as is), a bundled schema's name
        (``"canonical"``), a path to a YAML file, or YAML text.
    source : str, optional
        What to call the schema in messages when ``spec`` is YAML text
        (default ``"<schema text>"``).

    Raises
    ------
    SchemaError
        With every problem found, one line each: ``file: key.path: message``.

    Examples
    --------
    >>> s = load_schema("name: tiny\\nsegments: {head: {body: skull}}")
    >>> s.segment_channel("head", "acceleration")
    'bodies/skull/acceleration'
    >>> load_schema("segments: {hed: {body: skull}}", source="tiny.yaml")
    Traceback (most recent call last):
    ...
    injurycli.core.errors.SchemaError: tiny.yaml: segments.hed: unknown segment role (did you mean 'head'?)
    """
    if isinstance(spec, Schema):
        return spec
    text, name, default_name = read_schema_text(spec, source=source)
    shipped = isinstance(spec, str) and spec in bundled_schema_files()
    return _parse(text, name, default_name, shipped=shipped, measures=catalogue.version())


def read_schema_text(spec: "str | os.PathLike[str]", *, source: str | None = None) -> tuple[str, str, str | None]:
    """Find the YAML text that ``spec`` names, as :func:`load_schema` does, without parsing it.

    Parameters
    ----------
    spec : str or path
        A bundled schema's name, a path to a YAML file, or YAML text.
    source : str, optional
        What to call YAML text in messages (default ``"<schema text>"``).

    Returns
    -------
    text : str
    source : str
        The file (or ``source``) to name in messages.
    default_name : str or None
        The schema's name if its text gives none: the bundled name or the file's stem.

    Raises
    ------
    SchemaError
        If a file cannot be read, or ``spec`` is neither a bundled name, a file nor YAML text.

    Examples
    --------
    >>> read_schema_text("segments: {head: {body: skull}}", source="inline")
    ('segments: {head: {body: skull}}', 'inline', None)
    """
    bundled = bundled_schema_files()
    if isinstance(spec, str) and spec in bundled:
        with open(bundled[spec], encoding="utf-8") as fh:
            return fh.read(), os.path.basename(bundled[spec]), spec
    if isinstance(spec, os.PathLike) or (isinstance(spec, str) and "\n" not in spec and os.path.exists(spec)):
        from pathlib import Path  # a file given by the user, named in messages as pathlib writes it

        path = Path(spec)
        return _read_schema_file(path), str(path), path.stem
    if isinstance(spec, str) and ("\n" in spec or ":" in spec):
        return spec, source or "<schema text>", None
    raise SchemaError([
        f"{spec}: no bundled schema or file of that name{did_you_mean(str(spec), bundled)}"
        f" (bundled: {', '.join(bundled) or 'none'})"
    ])


def _read_schema_file(path: Path) -> str:
    """A schema file's text: a regular file (not a device or a pipe, which could be endless)
    of at most :data:`~injurycli.files.yamlio.MAX_TEXT` bytes, in UTF-8."""
    try:
        info = path.stat()
        if not stat.S_ISREG(info.st_mode):
            raise SchemaError([f"{path}: not a regular file (a schema is a YAML file)"])
        if info.st_size > MAX_TEXT:
            raise SchemaError([f"{path}: {info.st_size} bytes, more than the {MAX_TEXT} a schema may have"])
        with path.open("rb") as fh:
            data = fh.read(MAX_TEXT + 1)
        if len(data) > MAX_TEXT:  # grew while being read
            raise SchemaError([f"{path}: more than the {MAX_TEXT} bytes a schema may have"])
        return data.decode("utf-8")
    except (OSError, UnicodeDecodeError) as exc:
        raise SchemaError([f"{path}: cannot read schema: {exc}"]) from None


def parse_schema(text: str, *, source: str = "<schema text>", default_name: str | None = None) -> Schema:
    """Parse and validate YAML schema text; ``source`` names it in messages.

    The result is cached per text (and name): a batch of logs that name one
    schema parses and validates it once.

    Examples
    --------
    >>> parse_schema("segments: {head: {body: h, mass: 0}}\\nunits: {force: kn}", source="x.yaml")
    Traceback (most recent call last):
    ...
    injurycli.core.errors.SchemaError: x.yaml: segments.head.mass: must be > 0, found 0
    x.yaml: units.force: must be one of N, kN, lbf, found 'kn' (did you mean 'kN'?)
    """
    return _parse(text, source, default_name, shipped=_body(text) in _shipped_bodies(),
                  measures=catalogue.version())


def _body(text: str) -> str:
    """Schema text without its leading comment and blank lines (a recorder's note on how it
    was made): lines before any content that start with ``#`` are comments whatever follows."""
    start = 0
    while start < len(text):
        end = text.find("\n", start)
        end = len(text) if end < 0 else end + 1
        line = text[start:end].strip()
        if line and not line.startswith("#"):
            break
        start = end
    return text[start:]


@lru_cache(maxsize=1)
def _shipped_bodies() -> frozenset[str]:
    """The bodies (:func:`_body`) of the bundled schemas' texts: a log that embeds one of them
    (as recorders do, with their own header comment) holds a schema known to pass the JSON Schema."""
    out = set()
    for path in bundled_schema_files().values():
        try:
            with open(path, encoding="utf-8") as fh:
                out.add(_body(fh.read()))
        except (OSError, UnicodeDecodeError):
            pass  # read, and said, when that schema is loaded by name
    return frozenset(out)


@lru_cache(maxsize=128)
def _parse(text: str, source: str, default_name: str | None, *, shipped: bool, measures: int) -> Schema:
    """:func:`parse_schema`, cached; parsed and validated once per text without its leading
    comments (:func:`_body`): logs that embed one schema, each under its own file name
    (``source``), parse and validate it once."""
    body = _body(text)
    try:
        schema = _parsed(body, default_name, shipped=shipped, measures=measures)
    except _Invalid as exc:
        skipped = text[: len(text) - len(body)].count("\n")  # lines are counted in the whole text
        where = "" if exc.line is None else f"line {exc.line + skipped + 1}, column {exc.column + 1}: "
        raise SchemaError([f"{source}: {where}{p}" for p in exc.problems]) from None
    return replace(schema, source=source, text=text)


class _Invalid(Exception):
    """The problems of a schema text, without the name of where it came from; for invalid
    YAML, the line (0-based, in the text parsed) and column of the problem."""

    def __init__(self, problems: list[str], line: int | None = None, column: int = 0) -> None:
        super().__init__(problems)
        self.problems, self.line, self.column = problems, line, column


@lru_cache(maxsize=128)
def _parsed(text: str, default_name: str | None, *, shipped: bool, measures: int) -> Schema:
    """A schema text parsed and validated (``measures``, the catalogue's version, is part of
    the key: a measure registered later makes the same text mean something else). A ``shipped``
    schema (bundled with the package, and checked against the JSON Schema by the package's
    tests) skips the JSON Schema pass, and with it the import of jsonschema; its semantic
    checks still run.

    Raises
    ------
    _Invalid
        Every problem found.
    """
    try:
        data = load_yaml(text)
    except Exception as exc:  # noqa: BLE001 - only yaml's errors are the schema's; the rest re-raised
        if not is_yaml_error(exc):
            raise
        mark = getattr(exc, "problem_mark", None)
        problem = getattr(exc, "problem", None) or str(exc).splitlines()[0]
        raise _Invalid([f"invalid YAML: {problem}"], *((mark.line, mark.column) if mark else ())) from None
    if not isinstance(data, dict):
        found = "an empty document" if data is None else f"a {type(data).__name__}"
        raise _Invalid([f"a schema must be a YAML mapping, found {found}"])
    problems = validate_schema_data(data, structure=not shipped)
    if problems:
        raise _Invalid(problems)
    return _build(data, "", default_name, text)


def validate_schema_data(data: Mapping[str, Any], *, structure: bool = True) -> list[str]:
    """Every problem of a parsed schema, each as ``key.path: message``, sorted by path.

    ``structure=False`` leaves out the JSON Schema pass (for schemas known to pass it).

    Examples
    --------
    >>> validate_schema_data({"segments": {"head": {"body": "h", "long_axis": [0, 0, 0]}},
    ...                       "joints": {"neck": {"joint": "n"}}})
    ['joints.neck: needs segment chest, which the schema does not map', 'segments.head.long_axis: must not be zero']
    """
    problems: list[tuple[str, str]] = []
    if structure:
        import jsonschema  # imported here: only schema validation needs it

        for error in _validator(jsonschema, catalogue.version()).iter_errors(data):
            problems.extend(_describe(error))
    problems.extend(_semantic_problems(data))
    if not problems:  # the table's own check, as the scoring core will apply it
        criteria, unit_problems = criteria_in_si(data)
        problems.extend(unit_problems)
        try:
            apply_overrides(criteria)
        except InjuryError as exc:
            problems.append(("", exc.message))
    problems = _one_per_mistake(sorted(set(problems)))
    return [f"{path}: {message}" if path else message for path, message in problems]


_IARV_QUANTITY = {"g": "acceleration", "kN": "force"}


def criteria_in_si(data: Mapping[str, Any]) -> tuple[dict[str, dict[str, Any]], list[tuple[str, str]]]:
    """A parsed schema's criteria overrides (``hic`` left out) with windows in seconds and
    IARVs in the measure's unit, and the (key path, message) of each value that cannot be read.

    Examples
    --------
    >>> si, problems = criteria_in_si({"units": {"time": "ms"}, "criteria": {"D_H": {"window": 36},
    ...                                "D_NC": {"iarv": "4000 N"}, "D_C": {"window": "0.003 s"}}})
    >>> round(si["D_H"]["window"], 12), si["D_NC"], si["D_C"], problems
    (0.036, {'iarv': 4.0}, {'window': 0.003}, [])
    """
    time_unit = _mapping(data.get("units")).get("time", DEFAULT_UNITS["time"])
    units = {mid: c.unit for mid, c in every_criterion().items()}
    out: dict[str, dict[str, Any]] = {}
    problems: list[tuple[str, str]] = []
    for mid, change in _mapping(data.get("criteria")).items():
        if mid == "hic" or not isinstance(change, Mapping):
            if mid != "hic":
                out[mid] = change
            continue
        fields = dict(change)
        try:
            if "window" in fields:
                fields["window"] = parse_quantity(fields["window"], "time", time_unit)
            if "iarv" in fields and isinstance(fields["iarv"], str):
                fields["iarv"] = _iarv_in(fields["iarv"], units.get(mid))
        except ValueError as exc:
            key = "window" if "window" in str(exc) or "time" in str(exc) else "iarv"
            problems.append((f"criteria.{mid}.{key}", str(exc)))
        out[mid] = fields
    return out, problems


def _iarv_in(text: str, unit: str | None) -> float:
    quantity = _IARV_QUANTITY.get(unit or "")
    if quantity is None:
        raise ValueError(f"iarv of a {unit} measure is a plain number, found {text!r}")
    return parse_quantity(text, quantity, unit or "") / UNITS[quantity][unit or ""]


@lru_cache(maxsize=4)
def _validator(jsonschema: Any, measures: int) -> Any:
    """The JSON Schema validator for the catalogue at version ``measures``."""
    return jsonschema.Draft202012Validator(json_schema())


def _one_per_mistake(problems: list[tuple[str, str]]) -> list[tuple[str, str]]:
    """Drop "required key missing" for a key that a misspelt one is suggested as."""
    suggested = set()
    for path, message in problems:
        if "(did you mean '" in message:
            parent = path.rpartition(".")[0]
            name = message.split("(did you mean '")[1].split("'")[0]
            suggested.add(f"{parent}.{name}" if parent else name)
    return [(p, m) for p, m in problems if not (m == "required key missing" and p in suggested)]


_ROLE_KIND = {"segments": "segment role", "joints": "joint role", "criteria": "measure", "channels": "channel"}


def _describe(error: Any) -> list[tuple[str, str]]:
    """Turn one jsonschema error into (key path, message) pairs."""
    path = ".".join(str(p) for p in error.absolute_path)
    instance, schema, kind = error.instance, error.schema, error.validator

    def at(key: str) -> str:
        return f"{path}.{key}" if path else str(key)

    if kind == "additionalProperties":
        known = list(schema.get("properties", {}))
        what = _ROLE_KIND.get(path, "key")
        return [(at(k), f"unknown {what}{did_you_mean(k, known) or ' (known: ' + ', '.join(known) + ')'}")
                for k in instance if k not in known]
    if kind == "required":
        return [(at(k), "required key missing") for k in error.validator_value if k not in instance]
    if kind == "enum":
        options = ", ".join(str(v) for v in error.validator_value)
        return [(path, f"must be one of {options}, found {instance!r}"
                       f"{did_you_mean(str(instance), error.validator_value)}")]
    if kind == "type":
        wanted = {"object": "a mapping", "array": "a list", "number": "a number",
                  "string": "a string", "boolean": "true or false"}.get(error.validator_value, error.validator_value)
        return [(path, f"must be {wanted}, found {instance!r}")]
    if kind == "exclusiveMinimum":
        return [(path, f"must be > {error.validator_value:g}, found {instance!r}")]
    if kind in ("minItems", "maxItems") and schema.get("minItems") == schema.get("maxItems"):
        return [(path, f"must be a list of {schema['minItems']} numbers, found {len(instance)}")]
    if kind == "oneOf":
        typed = [e for e in error.context or () if e.validator != "type"]
        if len(typed) == 1:  # the value has one branch's type and breaks that branch's rule
            return _describe(typed[0])
        if "window" in path or "iarv" in path:
            return [(path, f"must be a number > 0 or '<number> <unit>', found {instance!r}")]
        return [(path, f"must be a path or a list of 3 or 4 names, found {instance!r}")]
    if kind == "pattern" and path.rpartition(".")[2] in ("window", "iarv"):
        return [(path, f"must be a number > 0 or '<number> <unit>', found {instance!r}")]
    if kind == "minLength":
        return [(path, "must not be empty")]
    return [(path, error.message)]


def _semantic_problems(data: Mapping[str, Any]) -> list[tuple[str, str]]:
    """The rules a JSON Schema cannot express.

    Run alongside the structural checks, so each value is type-checked before use.
    """
    problems: list[tuple[str, str]] = []
    segments = _mapping(data.get("segments"))
    joints = _mapping(data.get("joints"))
    for role, seg in segments.items():
        seg = _mapping(seg)
        mass = seg.get("mass")
        if is_number(mass) and not math.isfinite(mass):  # NaN passes "> 0" in the JSON Schema
            problems.append((f"segments.{role}.mass", f"must be finite, found {mass!r}"))
        if _is_vec3(seg.get("long_axis")):
            problems.extend(_axis_problems(f"segments.{role}.long_axis", seg["long_axis"]))
        for kind, channel in _mapping(seg.get("columns")).items():
            if kind in SEGMENT_CHANNELS and _is_channel(channel):
                problems.extend(_channel_problems(f"segments.{role}.columns.{kind}", channel, kind,
                                                  allowed=("body",)))
    for role, joint in joints.items():
        if role not in JOINT_ROLES:
            continue
        joint = _mapping(joint)
        parent, child = JOINT_ROLES[role]
        missing = [s for s in (parent, child) if s not in segments]
        if missing:
            noun = "segment" if len(missing) == 1 else "segments"
            problems.append((f"joints.{role}", f"needs {noun} {' and '.join(missing)}, which the schema does not map"))
        for name in ("axis", "forward"):
            if _is_vec3(joint.get(name)):
                problems.extend(_axis_problems(f"joints.{role}.{name}", joint[name]))
        if _is_channel(joint.get("axis_channel")):
            problems.extend(_channel_problems(f"joints.{role}.axis_channel", joint["axis_channel"], "axis",
                                              allowed=("joint",)))
        for kind, channel in _mapping(joint.get("columns")).items():
            if kind in JOINT_CHANNELS and _is_channel(channel):
                problems.extend(_channel_problems(f"joints.{role}.columns.{kind}", channel, kind,
                                                  allowed=("joint",)))
    if _is_vec3(data.get("gravity")) and not all(math.isfinite(g) for g in data["gravity"]):
        problems.append(("gravity", f"must be finite, found {data['gravity']!r}"))
    for kind, channel in _mapping(data.get("channels")).items():
        if kind not in DEFAULT_CHANNELS or not _is_channel(channel):
            continue
        if kind in ("time", "body") and not isinstance(channel, str):
            continue  # the JSON Schema reports it
        needs = {"time": (), "body": ("body",)}.get(kind, ("body",) if kind in SEGMENT_CHANNELS else ("joint",))
        problems.extend(_channel_problems(f"channels.{kind}", channel, kind, allowed=needs, required=needs))
    return problems


def _mapping(value: Any) -> Mapping[str, Any]:
    return value if isinstance(value, dict) else {}


def is_number(x: Any) -> bool:
    """A real number (int or float), not a bool."""
    return isinstance(x, (int, float)) and not isinstance(x, bool)


def _is_vec3(value: Any) -> bool:
    return isinstance(value, list) and len(value) == 3 and all(is_number(v) for v in value)


def _is_channel(value: Any) -> bool:
    return (isinstance(value, str) and value != "") or (
        isinstance(value, list) and 3 <= len(value) <= 4 and all(isinstance(v, str) and v for v in value))


def _axis_problems(path: str, axis: list[float]) -> list[tuple[str, str]]:
    if not all(math.isfinite(a) for a in axis):
        return [(path, f"must be finite, found {axis!r}")]
    if math.fsum(a * a for a in axis) == 0.0:
        return [(path, "must not be zero")]
    return []


def _channel_problems(path: str, channel: Channel, kind: str, *, allowed: tuple[str, ...],
                      required: tuple[str, ...] = ()) -> list[tuple[str, str]]:
    names = [channel] if isinstance(channel, str) else list(channel)
    if kind == "orientation" and not isinstance(channel, str) and len(names) != 4:
        return [(path, f"an orientation needs 4 names, found {len(names)}")]
    if kind != "orientation" and not isinstance(channel, str) and len(names) != 3:
        return [(path, f"needs 3 names, found {len(names)}")]
    problems = []
    for name in names:
        try:
            parts = [(f, spec, conv) for _, f, spec, conv in string.Formatter().parse(name) if f is not None]
        except ValueError as exc:
            problems.append((path, f"bad template {name!r}: {exc}"))
            continue
        if any(spec or conv for _, spec, conv in parts):
            problems.append((path, f"a placeholder takes no format or conversion, found {name!r}"))
            continue
        fields = {f for f, _, _ in parts}
        unknown = sorted(fields - set(allowed))
        if unknown:
            hint = f" (only {{{allowed[0]}}} is filled in)" if allowed else " (no placeholders are filled in)"
            problems.append((path, f"unknown placeholder {{{unknown[0]}}} in {name!r}{hint}"))
            continue
        for need in required:
            if need not in fields:
                problems.append((path, f"must contain {{{need}}}, found {name!r}"))
    return problems


def _channel(value: Any) -> Channel:
    return value if isinstance(value, str) else tuple(value)


def _vec(value: Any) -> tuple[float, float, float] | None:
    return None if value is None else tuple(float(v) for v in value)  # type: ignore[return-value]


def _build(data: Mapping[str, Any], source: str, default_name: str | None, text: str = "") -> Schema:
    segments = {
        role: SegmentSpec(
            body=seg["body"],
            mass=None if seg.get("mass") is None else float(seg["mass"]),
            long_axis=_vec(seg.get("long_axis")),
            columns={k: _channel(v) for k, v in (seg.get("columns") or {}).items()},
        )
        for role, seg in sorted((data.get("segments") or {}).items(), key=lambda kv: SEGMENT_ROLES.index(kv[0]))
    }
    joints = {
        role: JointSpec(
            joint=j["joint"],
            axis=_vec(j.get("axis")),
            axis_frame=j.get("axis_frame", "child"),
            axis_channel=None if j.get("axis_channel") is None else _channel(j["axis_channel"]),
            forward=_vec(j.get("forward")),
            columns={k: _channel(v) for k, v in (j.get("columns") or {}).items()},
            parent_body=j.get("parent_body"),
            child_body=j.get("child_body"),
        )
        for role, j in sorted((data.get("joints") or {}).items(), key=lambda kv: list(JOINT_ROLES).index(kv[0]))
    }
    criteria, _ = criteria_in_si(data)
    hic = _mapping(data.get("criteria")).get("hic")
    channels = dict(DEFAULT_CHANNELS)
    channels.update({k: _channel(v) for k, v in (data.get("channels") or {}).items()})
    return Schema(
        name=str(data.get("name") or default_name or "unnamed"),
        description=str(data.get("description") or ""),
        units={**DEFAULT_UNITS, **(data.get("units") or {})},
        acceleration=data.get("acceleration", "proper"),
        gravity=_vec(data.get("gravity")) or DEFAULT_GRAVITY,
        quaternion=data.get("quaternion", "wxyz"),
        missing_roles=data.get("missing_roles", "error"),
        segments=segments,
        joints=joints,
        channels=channels,
        criteria={k: dict(v) for k, v in criteria.items()},
        hic=hic,
        source=source,
        text=text,
    )


__all__ = [
    "Channel", "DEFAULT_CHANNELS", "JointSpec", "Schema", "SegmentSpec", "bundled_schema_files", "bundled_schemas",
    "did_you_mean", "json_schema", "load_schema", "parse_schema", "read_schema_text", "validate_schema_data",
]
