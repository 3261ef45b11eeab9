"""The recorder protocol every engine's recorder implements (one home for its contract).

A recorder is attached to a running simulation and a character schema (README,
"Character schemas"), records one sample of the engine's state per step, and writes the
canonical HDF5 layout with the schema and the engine's settings as root attributes, so that
``injury-score log.h5`` needs no other input. Every recorder has the same methods, return
types, defaults and errors:

=========================  ==============================================================
``record()``               one sample of the engine's current state
``step(n=1)``              advance the engine ``n`` steps, recording one sample per step
``len(rec)``, ``clear()``  the number of samples; drop them all
``arrays()``               a :class:`Recording`: SI, proper acceleration, ``wxyz``, world frame
``inputs()``               ``(time, segments, joints)`` for :func:`injurycli.score_arrays`
``attributes()``           the root attributes of the log: the engine's settings
``save(path, ...)``        write the log (``dtype="float64"``, ``compression="gzip"``);
                           returns the path
=========================  ==============================================================

Errors: an invalid schema, or one naming bodies or joints the engine's model lacks, raises
one :class:`~injurycli.SchemaError` listing every problem at construction; a schema with
``acceleration: kinematic`` whose ``gravity`` is not the engine's is one of those problems
(at construction, and at :meth:`Recorder.save` if the engine's gravity changed since), as a
reader would convert the log back with the schema's. A missing engine raises
:class:`~injurycli.MissingDependencyError`.

A new recorder is one module with a subclass of :class:`Recorder` implementing
``record``, ``step``, ``clear``, ``__len__``, ``arrays`` and ``attributes`` (and
``_recorded_gravity`` where the engine's gravity can change), plus one line in
:data:`injurycli.engines.RECORDERS`; the shared tests run on every registered recorder.
"""

from __future__ import annotations

import os
from abc import ABC, abstractmethod
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any, Literal, Mapping

import numpy as np

from injurycli.core.inputs import Joint, Segment
from injurycli.core.monitor import Monitor
from injurycli.engines.writer import gravity_problem, write_log
from injurycli.files.schema import Schema


@dataclass
class Recording:
    """What a recorder recorded, in one convention for every engine.

    Attributes
    ----------
    time : (N,) float, s
    bodies : dict of body name -> dict of channel -> array
        ``acceleration`` (N, 3) m/s², **proper** (+1 g upward at rest); ``orientation``
        (N, 4) unit quaternion body -> world, ``wxyz``; ``angular_velocity`` (N, 3) rad/s;
        all world frame. The schema's ``acceleration`` kind and ``quaternion`` order apply
        to the saved log only.
    joints : dict of joint name -> dict of channel -> array
        ``force_on_parent``, ``force_on_child`` (N, 3) N, and ``moment_on_parent``,
        ``moment_on_child`` (N, 3) N·m about the joint's anchor, all world frame: what
        the child exerts on the parent and the parent on the child (docs/model.md §7).
    masses : dict of body name -> float, kg
        From the engine's model.
    """

    time: np.ndarray
    bodies: dict[str, dict[str, np.ndarray]] = field(default_factory=dict)
    joints: dict[str, dict[str, np.ndarray]] = field(default_factory=dict)
    masses: dict[str, float] = field(default_factory=dict)


class Recorder(ABC):
    """Base of the engines' recorders: the protocol (module docstring) and its shared half.

    Attributes
    ----------
    schema : Schema
        The validated character schema.
    schema_text : str
        Its YAML text, embedded in the log.
    """

    schema: Schema
    schema_text: str
    _monitor: Monitor | None = None
    _keep: bool = True
    _live: Any = None

    def attach(self, monitor: Monitor | None = None, *, keep: bool = True, **options: Any) -> Monitor:
        """Feed every sample to an online monitor as it is recorded.

        Parameters
        ----------
        monitor : Monitor, optional
            A single-character monitor whose roles are the schema's; default: a
            new one from :meth:`new_monitor` with ``options``.
        keep : bool
            Also keep the samples (for :meth:`arrays` and :meth:`save`). With
            False nothing accumulates: the monitor's ring buffers are all the
            memory a long run needs.

        Returns
        -------
        Monitor
            The attached monitor; :meth:`clear` resets it.
        """
        self._monitor = self.new_monitor(**options) if monitor is None else monitor
        self._keep = keep
        body = {role: spec.body for role, spec in self.schema.segments.items()}
        joint = {role: spec.joint for role, spec in self.schema.joints.items()}
        self._feed_plan = (body, joint)
        self._live = None  # how samples reach the new monitor is set up by the next sample
        return self._monitor

    def new_monitor(self, **options: Any) -> Monitor:
        """A :class:`~injurycli.Monitor` for this character: the schema's roles, masses
        (else the engine's), axes and criteria; ``options`` as for
        :func:`injurycli.api.monitor` (``levels``, ``on_event``, ``hic``, ``aggregate``)."""
        from injurycli.api import monitor

        masses = self.arrays().masses
        kg = self.schema.factor("mass")
        segments = {role: replace(spec, mass=(masses[spec.body] / kg if spec.mass is None else spec.mass))
                    for role, spec in self.schema.segments.items()}
        # The engine's samples are SI, proper and wxyz whatever the schema says of its logs.
        return monitor(replace(self.schema, segments=segments, acceleration="proper", quaternion="wxyz"),
                       **options)

    def _feed(self, t: float, acc: Mapping[str, np.ndarray] | np.ndarray, quat: Any,
              f_parent: Any, f_child: Any) -> None:
        """Give one sample to the attached monitor: per-body rows and per-joint rows, indexed
        by the names in :attr:`body_index` and :attr:`joint_index`."""
        body, joint = self._feed_plan
        bi, ji = self.body_index, self.joint_index
        assert self._monitor is not None
        self._monitor.update(
            t, {role: {"acceleration": acc[bi[b]], "orientation": quat[bi[b]]} for role, b in body.items()},
            {role: {"force_on_parent": f_parent[ji[j]], "force_on_child": f_child[ji[j]]}
             for role, j in joint.items()})

    body_index: Mapping[str, Any] = {}
    joint_index: Mapping[str, Any] = {}

    @abstractmethod
    def record(self) -> None:
        """Record one sample of the engine's current state."""

    @abstractmethod
    def step(self, n: int = 1) -> None:
        """Advance the engine ``n`` steps, recording one sample per step."""

    @abstractmethod
    def clear(self) -> None:
        """Drop every sample recorded so far (e.g. after resetting the simulation)."""

    @abstractmethod
    def __len__(self) -> int:
        """The number of samples recorded."""

    @abstractmethod
    def arrays(self) -> Recording:
        """Copies of what was recorded (SI, proper acceleration, ``wxyz``, world frame)."""

    @abstractmethod
    def attributes(self) -> dict[str, Any]:
        """The engine's settings, stored as root attributes of the log (``engine``,
        ``engine_version``, ``timestep`` in s, ``gravity`` (3,) m/s², solver settings)."""

    def _recorded_gravity(self) -> np.ndarray:
        """The engine's gravity, (3,) or one row per sample (N, 3), m/s²."""
        return np.asarray(self.attributes()["gravity"], dtype=float)

    def _body_attributes(self) -> dict[str, dict[str, Any]]:
        """More attributes for a body's group in the log (contact settings, say)."""
        return {}

    def inputs(self) -> tuple[np.ndarray, dict[str, Segment], dict[str, Joint]]:
        """Return ``(time, segments, joints)`` for :func:`injurycli.score_arrays`.

        Masses (the schema's, converted from its ``units.mass`` to kg, else the model's) and
        long axes come from the schema where it gives them; the neck ``axis`` and
        ``axis_frame`` from the schema. Score them with ``acceleration="proper"`` and
        ``quaternion="wxyz"`` (the defaults).

        Returns
        -------
        time : (N,) float, s
        segments : dict of role -> Segment
        joints : dict of role -> Joint
        """
        rec = self.arrays()
        kg = self.schema.factor("mass")
        segments = {
            role: Segment(acceleration=rec.bodies[spec.body]["acceleration"],
                          orientation=rec.bodies[spec.body]["orientation"],
                          mass=rec.masses[spec.body] if spec.mass is None else spec.mass * kg,
                          long_axis=spec.long_axis)
            for role, spec in self.schema.segments.items()
        }
        joints = {
            role: Joint(force_on_parent=rec.joints[spec.joint]["force_on_parent"],
                        force_on_child=rec.joints[spec.joint]["force_on_child"],
                        axis=spec.axis, axis_frame=spec.axis_frame)  # type: ignore[arg-type]
            for role, spec in self.schema.joints.items()
        }
        return rec.time, segments, joints

    def save(self, path: str | os.PathLike[str], *, dtype: Literal["float32", "float64"] | type = "float64",
             compression: Literal["gzip"] | None = "gzip", compression_level: int = 4) -> Path:
        """Write the recording as an HDF5 log in the layout its schema names (canonical by default).

        Values are in the schema's ``units``, ``acceleration`` kind and ``quaternion`` order,
        at its ``channels`` names, so that the log matches the schema embedded in its root
        attribute ``schema``. Each body group gets a ``mass`` attribute (in ``units.mass``);
        the root gets :meth:`attributes` and ``recorder`` (the recorder's module).

        Parameters
        ----------
        path : str or path
            The file to write (overwritten).
        dtype, compression, compression_level
            As :func:`injurycli.engines.writer.write_log`: float64 or float32 channels
            (``/time`` always float64), gzip (level 0-9) or None.

        Returns and raises as :func:`~injurycli.engines.writer.write_log`: the path written;
        InjuryError for an empty recording or an unknown ``dtype`` or ``compression``,
        SchemaError for a kinematic schema whose gravity is not the engine's.
        """
        rec = self.arrays()
        attrs = {"recorder": type(self).__module__, **self.attributes()}
        return write_log(path, time=rec.time, bodies=rec.bodies, joints=rec.joints, masses=rec.masses,
                         schema=self.schema, gravity=self._recorded_gravity(), root_attrs=attrs,
                         body_attrs=self._body_attributes(), dtype=dtype, compression=compression,
                         compression_level=compression_level)


def gravity_problems(schema: Schema, gravity: np.ndarray) -> list[tuple[str, str]]:
    """The ``(key path, message)`` of a kinematic schema whose gravity is not the engine's, if so.

    For a recorder's construction-time list of model problems.
    """
    problem = gravity_problem(schema, gravity)
    return [] if problem is None else [("gravity", problem)]
