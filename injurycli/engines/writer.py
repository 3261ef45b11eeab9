"""Write a recording as an HDF5 log that matches its own schema (docs/model.md §7).

Recorders hand over what they recorded in one convention (SI, proper
acceleration, ``wxyz`` quaternions, world frame); :func:`write_log` stores it
the way the schema it embeds says the log is written: at the schema's channel
names, in its ``units``, with its ``acceleration`` kind and ``quaternion``
order. Reading the log back with that schema gives the recorded numbers.
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any, Literal, Mapping

import numpy as np

from injurycli.core.errors import InjuryError, SchemaError
from injurycli.files.schema import JOINT_CHANNELS, SEGMENT_CHANNELS, Channel, Schema

WXYZ_TO_XYZW = [1, 2, 3, 0]


def to_schema_convention(acceleration: np.ndarray, orientation: np.ndarray, schema: Schema,
                         gravity: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Turn proper acceleration and ``wxyz`` quaternions into the schema's kind and order.

    Parameters
    ----------
    acceleration : (N, 3) float, m/s²
        Proper acceleration, world frame.
    orientation : (N, 4) float
        Unit quaternions body -> world, ``wxyz``.
    schema : Schema
        Its ``acceleration`` (``proper`` or ``kinematic``) and ``quaternion``
        (``wxyz`` or ``xyzw``) say what to return.
    gravity : (3,) or (N, 3) float, m/s²
        The engine's gravity vector: kinematic = proper + gravity.

    Returns
    -------
    acceleration : (N, 3) float, m/s²
    orientation : (N, 4) float

    Examples
    --------
    >>> from injurycli.files.schema import load_schema
    >>> schema = load_schema("segments: {head: {body: h}}\\nacceleration: kinematic\\nquaternion: xyzw")
    >>> acc, quat = to_schema_convention(np.zeros((1, 3)), np.array([[1.0, 0, 0, 0]]), schema,
    ...                                  np.array([0, 0, -9.81]))
    >>> acc.tolist(), quat.tolist()
    ([[0.0, 0.0, -9.81]], [[0.0, 0.0, 0.0, 1.0]])
    """
    if schema.acceleration == "kinematic":
        acceleration = acceleration + gravity
    if schema.quaternion == "xyzw":
        orientation = orientation[:, WXYZ_TO_XYZW]
    return acceleration, orientation


def gravity_problem(schema: Schema, gravity: np.ndarray) -> str | None:
    """Why a kinematic schema cannot describe a log recorded under ``gravity``, or None.

    A reader converts a kinematic log to proper acceleration with the schema's gravity, so
    it must be the engine's (within 1e-9, relative or m/s²).

    Parameters
    ----------
    schema : Schema
    gravity : (3,) or (N, 3) float, m/s²
        The engine's gravity, once or at every sample.

    Examples
    --------
    >>> from injurycli.files.schema import load_schema
    >>> schema = load_schema("segments: {head: {body: h}}\\nacceleration: kinematic\\ngravity: [0, -9.81, 0]")
    >>> gravity_problem(schema, np.array([0, -9.81, 0])) is None
    True
    >>> gravity_problem(schema, np.array([0, 0, -9.81]))
    "a kinematic log needs the schema's gravity to be the engine's, [0.0, 0.0, -9.81] m/s^2; found [0.0, -9.81, 0.0] m/s^2"
    """
    if schema.acceleration != "kinematic":
        return None
    rows = np.asarray(gravity, dtype=float).reshape(-1, 3)
    declared = np.asarray(schema.gravity_si(), dtype=float)
    bad = ~np.all(np.isclose(rows, declared, rtol=1e-9, atol=1e-9), axis=1)
    if not bad.any():
        return None
    engine = rows[int(np.argmax(bad))].tolist()
    return (f"a kinematic log needs the schema's gravity to be the engine's, {engine} m/s^2; "
            f"found {declared.tolist()} m/s^2")


def write_log(
    path: str | os.PathLike[str],
    *,
    time: np.ndarray,
    bodies: Mapping[str, Mapping[str, np.ndarray]],
    joints: Mapping[str, Mapping[str, np.ndarray]],
    masses: Mapping[str, float],
    schema: Schema,
    gravity: np.ndarray,
    root_attrs: Mapping[str, Any],
    body_attrs: Mapping[str, Mapping[str, Any]] | None = None,
    dtype: Literal["float32", "float64"] | type = "float64",
    compression: Literal["gzip"] | None = "gzip",
    compression_level: int = 4,
) -> Path:
    """Write a recording as an HDF5 log in the layout its schema names.

    Parameters
    ----------
    path : str or path
        The file to write (overwritten).
    time : (N,) float, s
    bodies : mapping of body name -> mapping of channel -> array
        ``acceleration`` (N, 3) m/s², proper; ``orientation`` (N, 4), ``wxyz``;
        ``angular_velocity`` (N, 3) rad/s; all world frame. Every body a
        segment of ``schema`` names must be here.
    joints : mapping of joint name -> mapping of channel -> array
        ``force_on_parent``, ``force_on_child`` (N, 3) N, world frame; optionally
        ``moment_on_parent``, ``moment_on_child`` (N, 3) N·m, world frame, about the
        joint's anchor (written where given, in ``units.moment``).
    masses : mapping of body name -> float, kg
        Written as the ``mass`` attribute of each body's group.
    schema : Schema
        Where and how to write each channel; its YAML text becomes the root
        attribute ``schema``.
    gravity : (3,) or (N, 3) float, m/s²
        The engine's gravity, for a schema with ``acceleration: kinematic``.
    root_attrs : mapping
        Root attributes (provenance).
    body_attrs : mapping of body name -> mapping, optional
        More attributes for a body's group (contact settings, say).
    dtype : {"float32", "float64"}
        Dtype of the channel datasets. The time dataset is always float64, so
        that it stays strictly increasing over long runs.
    compression : {"gzip", None}
        HDF5 filter for every dataset (gzip with byte shuffling).
    compression_level : int
        gzip level, 0-9.

    Returns
    -------
    pathlib.Path
        ``path``.

    Raises
    ------
    InjuryError
        If nothing was recorded, or ``dtype`` or ``compression`` is not one of
        those above.

    SchemaError
        For a kinematic log whose schema's gravity is not the engine's: a
        reader converting it back to proper acceleration uses the schema's.
    """
    import h5py

    out_dtype = _float_dtype(dtype)
    if compression not in ("gzip", None):
        raise InjuryError(f"expected 'gzip' or None, found {compression!r}", key="compression")
    if len(time) == 0:
        raise InjuryError("nothing recorded yet", file=os.fspath(path))
    problem = gravity_problem(schema, gravity)
    if problem is not None:
        raise SchemaError([f"{schema.source}: gravity: {problem}"])
    filters: dict[str, Any] = {"compression": compression}
    if compression == "gzip":
        filters["compression_opts"] = compression_level
        filters["shuffle"] = True  # byte-shuffling helps gzip on float data
    body_attrs = body_attrs or {}
    t_si, a_si, m_si = (schema.factor(q) for q in ("time", "acceleration", "mass"))
    to_unit = {"force_on_parent": schema.factor("force"), "force_on_child": schema.factor("force"),
               "moment_on_parent": schema.factor("moment"), "moment_on_child": schema.factor("moment")}

    with h5py.File(path, "w") as f:
        written: set[str] = set()

        def put(channel: Channel, values: np.ndarray, as_dtype: np.dtype = out_dtype) -> None:
            names = [channel] if isinstance(channel, str) else list(channel)
            columns = [values] if isinstance(channel, str) else list(np.asarray(values).T)
            for name, column in zip(names, columns):
                if name.strip("/") not in written:
                    f.create_dataset(name.strip("/"), data=column, dtype=as_dtype, **filters)
                    written.add(name.strip("/"))

        put(schema.channels["time"], np.asarray(time) / t_si, np.dtype(np.float64))
        for role, spec in schema.segments.items():
            chans = bodies[spec.body]
            acc, quat = to_schema_convention(chans["acceleration"], chans["orientation"], schema, gravity)
            values = {"acceleration": acc / a_si, "orientation": quat,
                      "angular_velocity": chans["angular_velocity"] * t_si}
            for kind in SEGMENT_CHANNELS:
                put(schema.segment_channel(role, kind), values[kind])
            group = f.require_group(schema.body_group(role).strip("/"))
            group.attrs["mass"] = masses[spec.body] / m_si
            for key, value in body_attrs.get(spec.body, {}).items():
                group.attrs[key] = value
        for role, spec in schema.joints.items():
            for kind in JOINT_CHANNELS:
                if kind in joints[spec.joint]:  # moments are optional
                    put(schema.joint_channel(role, kind), joints[spec.joint][kind] / to_unit[kind])
        for key, value in root_attrs.items():
            f.attrs[key] = value
        f.attrs["schema"] = schema.text
    return Path(path)


def _float_dtype(dtype: Any) -> np.dtype:
    try:
        out = np.dtype(dtype)
    except TypeError:
        out = None
    if out not in (np.float32, np.float64):
        raise InjuryError(f"expected float32 or float64, found {dtype!r}", key="dtype")
    return out
