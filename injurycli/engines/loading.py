"""How a recorder takes its character schema (docs/model.md §6).

Both recorders load their schema through :func:`injurycli.files.schema.load_schema`,
so they get its full validation and accept a bundled schema's name. They then
check the schema against the engine's model (are these bodies and joints in
it?) and report those problems together with the schema's own, all at once:
:func:`load_recorder_schema` hands back, for a schema that fails validation,
its well-formed role entries, for the recorder to check as well.
"""

from __future__ import annotations

import os
from typing import Any, Iterable, Mapping

from injurycli.core.errors import SchemaError
from injurycli.core.inputs import JOINT_ROLES, SEGMENT_ROLES
from injurycli.files.schema import JointSpec, Schema, SegmentSpec, parse_schema, read_schema_text
from injurycli.files.yamlio import load_yaml

SchemaLike = Schema | str | os.PathLike[str] | Mapping[str, Any]
"""A schema as a recorder takes it: a :class:`~injurycli.files.schema.Schema`, a bundled
schema's name, a path to a YAML file, YAML text, or an already parsed mapping."""

MAPPING_SOURCE = "<schema mapping>"


def load_recorder_schema(spec: SchemaLike) -> tuple[Schema, list[str]]:
    """Load and validate a schema for a recorder.

    Parameters
    ----------
    spec : Schema, str, path or mapping
        See :data:`SchemaLike`. A mapping is written out as YAML text, which is
        what the recorder embeds in its log.

    Returns
    -------
    schema : Schema
        The validated schema; where validation failed, one holding only the
        well-formed segment and joint entries (known role, names that are
        strings), for the recorder to check against its model too.
    problems : list of str
        Every validation problem, each ``source: key.path: message``; empty
        when ``schema`` is the validated one.

    Raises
    ------
    SchemaError
        Where there is nothing to check further: the file cannot be read, the
        text is not YAML or not a mapping, or a Schema built in code has no
        YAML text to embed in a log.

    Examples
    --------
    >>> schema, problems = load_recorder_schema({"segments": {"head": {"body": "skull"}}})
    >>> schema.segments["head"].body, problems
    ('skull', [])
    >>> schema, problems = load_recorder_schema({"segments": {"hed": {"body": "skull"}}})
    >>> problems
    ["<schema mapping>: segments.hed: unknown segment role (did you mean 'head'?)"]
    """
    if isinstance(spec, Schema):
        if not spec.text:
            raise SchemaError([f"{spec.source or spec.name}: a Schema built in code has no YAML text to embed"
                               " in the log; pass its file, its text or its name instead"])
        return spec, []
    if isinstance(spec, Mapping):
        text, source, default_name = _yaml_text(spec), MAPPING_SOURCE, None
    else:
        text, source, default_name = read_schema_text(spec)
    try:
        return parse_schema(text, source=source, default_name=default_name), []
    except SchemaError as exc:
        import yaml

        try:
            data = load_yaml(text)
        except yaml.YAMLError:
            raise exc from None
        if not isinstance(data, dict):
            raise
        return _well_formed_roles(data, source, text), list(exc.problems)


def raise_problems(schema: Schema, problems: Iterable[str], model_problems: Iterable[tuple[str, str]]) -> None:
    """Raise one SchemaError with the schema's problems and the recorder's own, if any.

    ``model_problems`` are ``(key path, message)`` pairs; they are named after
    the schema's source, as the schema's own problems are.
    """
    lines = list(problems) + [f"{schema.source}: {key}: {message}" for key, message in model_problems]
    if lines:
        raise SchemaError(lines)


def _yaml_text(data: Mapping[str, Any]) -> str:
    import yaml

    try:
        return yaml.safe_dump(dict(data), sort_keys=False)
    except yaml.YAMLError as exc:
        raise SchemaError([f"{MAPPING_SOURCE}: cannot be written as YAML: {exc}"]) from None


def _well_formed_roles(data: Mapping[str, Any], source: str, text: str) -> Schema:
    """The segment and joint entries of an invalid schema that a recorder can still check."""
    segments = {
        role: SegmentSpec(body=entry["body"])
        for role, entry in _entries(data.get("segments"), SEGMENT_ROLES)
        if isinstance(entry.get("body"), str)
    }
    joints = {}
    for role, entry in _entries(data.get("joints"), JOINT_ROLES):
        names = {key: entry.get(key) if isinstance(entry.get(key), str) else None
                 for key in ("joint", "parent_body", "child_body")}
        joints[role] = JointSpec(joint=names["joint"] or role, parent_body=names["parent_body"],
                                 child_body=names["child_body"])
    return Schema(name=str(data.get("name") or "unnamed"), segments=segments, joints=joints,
                  source=source, text=text)


def _entries(section: Any, roles: Iterable[str]) -> list[tuple[str, Mapping[str, Any]]]:
    if not isinstance(section, dict):
        return []
    known = set(roles)
    return [(role, entry) for role, entry in section.items() if role in known and isinstance(entry, dict)]
