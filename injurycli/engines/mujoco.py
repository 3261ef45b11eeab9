"""Record a running MuJoCo simulation as an injurycli log (docs/model.md §7).

Attach a :class:`MujocoRecorder` to your own ``mujoco.MjModel`` / ``MjData``
and a character schema (docs/model.md §6); call :meth:`MujocoRecorder.step` instead of
``mujoco.mj_step`` (or :meth:`MujocoRecorder.record` in your own loop), then
:meth:`MujocoRecorder.save` writes the canonical HDF5 layout::

    rec = MujocoRecorder(model, data, "cmu-humanoid")   # a bundled schema, or a path
    for _ in range(2000):
        data.ctrl[:] = policy(data)
        rec.step()
    rec.save("fall.h5")

What is logged, for each segment body and each sample (all world frame, SI):

- ``acceleration`` (3,) m/s²: **proper** acceleration of the body's centre of
  mass (what an accelerometer there reads: +1 g upward at rest, 0 in free fall);
- ``orientation`` (4,): unit quaternion body -> world, ``wxyz`` as in MuJoCo;
- ``angular_velocity`` (3,) rad/s;

and for each joint role the constraint force (3,) N that the joint applies to
its parent segment (``force_on_parent``) and to its child segment
(``force_on_child``), and the moments (3,) N·m that go with them
(``moment_on_parent``, ``moment_on_child``), both about the joint's anchor: the
child body's (first) joint position, ``xanchor`` (its origin if it has no joint).
For a role spanning a chain of bodies the moment on the parent is taken about
that same point (so the two differ by the chain's own inertia and weight).

Schema keys used here, beyond docs/model.md §6
-------------------------------------
``segments.<role>.body`` names the MuJoCo body (and the log's body group).
A joint role may span several engine bodies (dm_control's CMU neck is
thorax -> lowerneck -> upperneck -> head, its wrist radius -> wrist -> hand):

``joints.<role>.parent_body`` : str, optional
    The engine body on the parent side of the joint. Default: the ``body`` of
    the role's parent segment (``chest`` for the neck).
``joints.<role>.child_body`` : str, optional
    The engine body on the child side, a descendant of ``parent_body`` in the
    model's body tree. Default: the ``body`` of the role's child segment.

The chain between them is taken from the model: the force on the child
segment is the force its parent body exerts on ``child_body``; the force on
the parent segment is minus the force ``parent_body`` exerts on the first body
of the chain below it. ``joints.<role>.joint`` names the log's joint group.
Both keys are validated with the rest of the schema and kept in
:class:`injurycli.files.schema.JointSpec`.

The log honours the schema it embeds: ``channels`` templates, ``units``,
``acceleration: kinematic`` and ``quaternion: xyzw`` are applied when saving,
by :func:`injurycli.engines.writer.write_log`.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from injurycli.core.errors import InjuryError, MissingDependencyError
from injurycli.core.inputs import JOINT_ROLES
from injurycli.core.monitor import StepInputs
from injurycli.engines.loading import SchemaLike, load_recorder_schema, raise_problems
from injurycli.core.rotation import cross
from injurycli.engines.recorder import Recorder, Recording, gravity_problems
from injurycli.files.schema import JOINT_CHANNELS, JointSpec

_INITIAL_CAPACITY = 1024
_STAGE = 256
"""Samples copied whole from MjData before the recorded bodies are picked out, in bulk."""


def _import_mujoco() -> Any:
    try:
        import mujoco
    except ImportError:
        raise MissingDependencyError("mujoco", "mujoco", "Recording a MuJoCo simulation") from None
    return mujoco


def proper_acceleration(cvel: np.ndarray, cacc: np.ndarray, offset: np.ndarray) -> np.ndarray:
    """Proper linear acceleration at each body's centre of mass, world frame, m/s².

    Parameters
    ----------
    cvel, cacc : (N, B, 6) float
        MuJoCo's spatial velocity and acceleration ``[rotational; linear]`` of
        each body, at the subtree com of its tree root (``cacc`` includes
        -gravity, so the result is what an accelerometer reads).
    offset : (N, B, 3) float, m
        ``xipos - subtree_com[rootid]``: from that point to the body's com.

    Returns
    -------
    (N, B, 3) float
        ``a + alpha x r + w x (v + w x r)``, as ``mj_objectAcceleration`` computes it.
    """
    shape = offset.shape
    w, alpha = cvel[..., :3].reshape(-1, 3), cacc[..., :3].reshape(-1, 3)
    r = offset.reshape(-1, 3)
    v = cvel[..., 3:].reshape(-1, 3) + cross(w, r)
    return (cacc[..., 3:].reshape(-1, 3) + cross(alpha, r) + cross(w, v)).reshape(shape)


def _step_fills_cacc(mj: Any, model: Any) -> bool:
    """Whether ``mj_step`` runs ``mj_rnePostConstraint`` itself (before integrating).

    It does when the model has a sensor of the acceleration stage that needs
    ``cacc`` or ``cfrc_int``: accelerometer, force, torque, frame linear or
    angular acceleration.
    """
    s = mj.mjtSensor
    wanted = {int(s.mjSENS_ACCELEROMETER), int(s.mjSENS_FORCE), int(s.mjSENS_TORQUE),
              int(s.mjSENS_FRAMELINACC), int(s.mjSENS_FRAMEANGACC)}
    return any(int(k) in wanted for k in np.asarray(model.sensor_type))


@dataclass(frozen=True)
class JointChain:
    """Where a joint role's forces are read in the engine's body tree.

    Attributes
    ----------
    role : str
        The joint role (``neck``).
    name : str
        The log's joint group name.
    parent_body, child_body : int
        Engine body ids on either side of the joint.
    first_body : int
        The body just below ``parent_body`` on the path to ``child_body``
        (``child_body`` itself when they are parent and child).
    chain : tuple of str
        Body names from ``parent_body`` down to ``child_body``.
    """

    role: str
    name: str
    parent_body: int
    child_body: int
    first_body: int
    chain: tuple[str, ...]


_CYCLES = np.array([(np.arange(3) + s) % 3 for s in (0, 1, 2, 0, 1)])
"""The components of a vector in the cyclic orders a cross product reads: ``a[_CYCLES[s]]``."""


class LiveFeed:
    """One sample's monitor inputs gathered from ``MjData`` into a monitor's own arrays.

    Each quantity is one :func:`numpy.take` from a flat view of ``MjData`` (whose
    arrays never move) into a preallocated buffer, its components laid out in the
    cyclic orders the cross products of :func:`proper_acceleration` read, so that
    the proper acceleration is that function's arithmetic, operation for operation
    (the values are those the recording holds), with no temporaries.

    Parameters
    ----------
    rec : MujocoRecorder
    inputs : StepInputs
        The attached monitor's (:meth:`Monitor.step_inputs`); its roles are the schema's.
    """

    def __init__(self, rec: "MujocoRecorder", inputs: StepInputs) -> None:
        d, seg = rec.data, rec.schema.segments
        self.inputs = inputs
        bodies = np.array([rec._body_id(seg[r].body) for r in inputs.acceleration_roles], dtype=np.int64)
        roots = np.asarray(rec.model.body_rootid)[bodies]
        quats = np.array([rec._body_id(seg[r].body) for r in inputs.orientation_roles], dtype=np.int64)
        chains = [rec.joint_chains[r] for r in inputs.joint_roles]
        sides = np.array([[c.first_body for c in chains], [c.child_body for c in chains]], dtype=np.int64)
        cyc = _CYCLES[:, :, None]
        # cvel: w in five orders, then the linear velocity in three; cacc: alpha in orders 1
        # and 2, then the linear acceleration; xipos and the root's subtree com in five.
        cvel = np.concatenate([6 * bodies + cyc, 6 * bodies + 3 + cyc[:3]])
        cacc = np.concatenate([6 * bodies + cyc[1:3], 6 * bodies + 3 + cyc[:1]])
        self._gathers = [(d.cvel.reshape(-1), cvel), (d.cacc.reshape(-1), cacc),
                         (d.xipos.reshape(-1), 3 * bodies + cyc), (d.subtree_com.reshape(-1), 3 * roots + cyc),
                         (d.xquat.reshape(-1), 4 * quats + np.arange(4)[:, None]),
                         (d.cfrc_int.reshape(-1), 6 * sides[:, :, None] + 3 + np.arange(3))]
        self._bufs = [np.empty(idx.shape) for _, idx in self._gathers[:4]] + [inputs.orientation, inputs.force]
        k = len(bodies)
        self._r, self._u, self._v = np.empty((5, 3, k)), np.empty((3, 3, k)), np.empty((3, 3, k))
        self._tmp = np.empty((3, 3, k))

    def gather(self) -> None:
        """Write the sample ``data`` holds now into the monitor's input arrays."""
        for (src, idx), buf in zip(self._gathers, self._bufs):
            np.take(src, idx, out=buf, mode="clip")
        cv, ca, xi, com = self._bufs[:4]
        w, lin, alpha, r, u, v, tmp = cv[:5], cv[5:], ca[:2], self._r, self._u, self._v, self._tmp
        np.subtract(xi, com, out=r)
        # w x r in the three orders, then v = lin + w x r (:func:`cross`, component first).
        np.multiply(w[1:4], r[2:5], out=u)
        np.multiply(w[2:5], r[1:4], out=tmp)
        np.subtract(u, tmp, out=u)
        np.add(lin, u, out=v)
        a, b, c = tmp
        np.multiply(alpha[0], r[2], out=a)
        np.multiply(alpha[1], r[1], out=b)
        np.subtract(a, b, out=a)
        np.add(ca[2], a, out=a)  # the linear acceleration + alpha x r
        np.multiply(w[1], v[2], out=c)
        np.multiply(w[2], v[1], out=b)
        np.subtract(c, b, out=c)
        np.add(a, c, out=self.inputs.acceleration.T)  # + w x v
        np.negative(self.inputs.force[0], out=self.inputs.force[0])  # on the parent: minus


class MujocoRecorder(Recorder):
    """Log segment kinematics and joint forces of a MuJoCo simulation.

    Implements the recorder protocol of :mod:`injurycli.engines.recorder`.

    Parameters
    ----------
    model : mujoco.MjModel
    data : mujoco.MjData
        The simulation to record; the recorder reads it and, in :meth:`step`,
        advances it with ``mujoco.mj_step``.
    schema : Schema, str, path or mapping
        The character schema (docs/model.md §6): a bundled schema's name
        (``"cmu-humanoid"``), a YAML path, YAML text, a mapping or a
        :class:`~injurycli.files.schema.Schema`, validated by
        :func:`injurycli.files.schema.load_schema`. See the module docstring for the
        keys ``parent_body``/``child_body``.
    capacity : int
        Samples to preallocate; the buffers double when full.

    Attributes
    ----------
    schema : Schema
    schema_text : str
        The YAML text embedded in the log.

    Raises
    ------
    MissingDependencyError
        If mujoco is not installed.
    SchemaError
        Listing every problem of the schema itself, every role whose body is
        unknown to the model, every joint chain that is not a path down
        the body tree, and a kinematic schema's gravity that is not the
        model's, each with its key path.

    Notes
    -----
    Each sample is one consistent state: :meth:`record` runs ``mj_forward``
    and ``mj_rnePostConstraint`` on the state ``data`` holds now and reads
    everything from that. See :meth:`record`.
    """

    def __init__(self, model: Any, data: Any, schema: SchemaLike, *, capacity: int = _INITIAL_CAPACITY):
        self._mj = _import_mujoco()
        self.model = model
        self.data = data
        self.schema, problems = load_recorder_schema(schema)
        self.schema_text = self.schema.text
        self._resolve(problems)
        self._n = 0
        self._last: float | None = None
        self._step_fills_cacc: bool | None = None
        self._live: LiveFeed | None = None
        self._allocate(max(int(capacity), 1))

    # -- set-up -------------------------------------------------------------------

    def _body_id(self, name: str | None) -> int:
        if name is None:
            return -1
        return self._mj.mj_name2id(self.model, self._mj.mjtObj.mjOBJ_BODY, name)

    def _resolve(self, schema_problems: list[str]) -> None:
        """Map schema roles to engine body ids; raise with every problem, the schema's included."""
        problems: list[tuple[str, str]] = []
        self.segment_bodies: dict[str, str] = {}
        for role, spec in self.schema.segments.items():
            if self._body_id(spec.body) < 0:
                problems.append((f"segments.{role}.body", f"no body {spec.body!r} in the MuJoCo model"))
            else:
                self.segment_bodies[role] = spec.body
        self.joint_chains: dict[str, JointChain] = {}
        for role, spec in self.schema.joints.items():
            chain = self._chain(role, spec, problems)
            if chain is not None:
                self.joint_chains[role] = chain
        self.joint_names: list[str] = [c.name for c in self.joint_chains.values()]
        if len(set(self.joint_names)) != len(self.joint_names):
            problems.append(("joints", "two joint roles share one log joint name"))
        problems += gravity_problems(self.schema, np.asarray(self.model.opt.gravity, dtype=float))
        raise_problems(self.schema, schema_problems, problems)

        self.body_names: list[str] = list(dict.fromkeys(self.segment_bodies.values()))
        self._body_ids = np.array([self._body_id(b) for b in self.body_names], dtype=int)
        self._root_ids = np.asarray(self.model.body_rootid)[self._body_ids]
        self._child_ids = np.array([c.child_body for c in self.joint_chains.values()], dtype=int)
        self._first_ids = np.array([c.first_body for c in self.joint_chains.values()], dtype=int)
        self._force_ids = np.concatenate([self._child_ids, self._first_ids]).astype(int)
        m, d = self.model, self.data
        # The joint's anchor: the child body's first joint (xanchor), else its origin (xpos).
        jnt = np.asarray(m.body_jntadr)[self._child_ids] if len(self._child_ids) else np.zeros(0, int)
        self._welded = np.flatnonzero(jnt < 0)
        joint_roots = np.asarray(m.body_rootid)[self._child_ids]
        # cfrc_int's torque is about the root's subtree com: the segments' samples hold it
        # when the joints' roots are theirs (a character is one tree); else it is kept too.
        roots = list(self._root_ids)
        self._jcom_cols = (np.array([roots.index(r) for r in joint_roots], dtype=int)
                           if set(joint_roots) <= set(roots) else None)
        # Views of MjData made once (its arrays never move), and which of their rows are kept.
        self._sources = (d.cvel, d.cacc, d.xipos, d.subtree_com, d.xquat, d.cfrc_int, d.xanchor,
                         *((d.xpos,) if len(self._welded) else ()),
                         *((d.subtree_com,) if self._jcom_cols is None else ()))
        self._picks = (self._body_ids, self._body_ids, self._body_ids, self._root_ids, self._body_ids,
                       self._force_ids, np.maximum(jnt, 0),
                       *((self._child_ids,) if len(self._welded) else ()),
                       *((joint_roots,) if self._jcom_cols is None else ()))
        self._stage = tuple(np.empty((_STAGE,) + src.shape) for src in self._sources)
        self._staged = 0
        self.body_index = {b: i for i, b in enumerate(self.body_names)}
        self.joint_index = {j: i for i, j in enumerate(self.joint_names)}

    def _chain(self, role: str, spec: JointSpec, problems: list[tuple[str, str]]) -> JointChain | None:
        """The body chain of one joint role, or None after adding its problems."""
        key = f"joints.{role}"
        ends = {}
        for side, seg_role in zip(("parent_body", "child_body"), JOINT_ROLES[role]):
            name = getattr(spec, side) or self.segment_bodies.get(seg_role)
            if name is None:
                problems.append((f"{key}.{side}", f"not given and segment {seg_role} is not mapped"))
            elif self._body_id(name) < 0:
                problems.append((f"{key}.{side}", f"no body {name!r} in the MuJoCo model"))
            else:
                ends[side] = self._body_id(name)
        if len(ends) < 2:
            return None
        path = [ends["child_body"]]
        while path[-1] not in (ends["parent_body"], 0):
            path.append(int(self.model.body_parentid[path[-1]]))
        if path[-1] != ends["parent_body"] or len(path) < 2:
            problems.append((key, f"body {self._name(ends['child_body'])!r} is not below "
                                  f"{self._name(ends['parent_body'])!r} in the model's body tree"))
            return None
        return JointChain(role=role, name=spec.joint, parent_body=ends["parent_body"],
                          child_body=ends["child_body"], first_body=path[-2],
                          chain=tuple(self._name(b) for b in reversed(path)))

    def _name(self, body_id: int) -> str:
        return self._mj.mj_id2name(self.model, self._mj.mjtObj.mjOBJ_BODY, body_id)

    def _allocate(self, capacity: int) -> None:
        nb, nj = len(self.body_names), len(self.joint_names)
        self._time = np.empty(capacity)
        # Per sample the engine's own quantities, copied as they are: cvel, cacc (spatial,
        # at the root's subtree com), the body's and the root's com, the joint forces;
        # accelerations are derived from them in bulk (:func:`proper_acceleration`).
        self._cvel = np.empty((capacity, nb, 6))
        self._cacc = np.empty((capacity, nb, 6))
        self._xipos = np.empty((capacity, nb, 3))
        self._com = np.empty((capacity, nb, 3))
        self._quat = np.empty((capacity, nb, 4))
        self._wrench = np.empty((capacity, 2 * nj, 6))  # cfrc_int: [torque; force] at the root's com
        self._anchor = np.empty((capacity, nj, 3))
        self._origin = np.empty((capacity, nj, 3) if len(self._welded) else (0, nj, 3))
        self._jcom = np.empty((capacity, nj, 3) if self._jcom_cols is None else (0, nj, 3))

    def _buffers(self) -> tuple[np.ndarray, ...]:
        return (self._time, self._cvel, self._cacc, self._xipos, self._com, self._quat, self._wrench,
                self._anchor, *((self._origin,) if len(self._welded) else ()),
                *((self._jcom,) if self._jcom_cols is None else ()))

    def _grow(self) -> None:
        n = self._n  # the staged samples' rows are filled in later (:meth:`_flush`)
        old = self._buffers()
        self._allocate(2 * len(self._time))
        for new, prev in zip(self._buffers(), old):
            new[:n] = prev[:n]

    # -- recording ----------------------------------------------------------------

    def __len__(self) -> int:
        """The number of samples recorded."""
        return self._n

    def clear(self) -> None:
        """Drop all samples (e.g. after ``mj_resetData``); an attached monitor starts over."""
        self._n = self._staged = 0
        self._last = None
        if self._monitor is not None:
            self._monitor.reset()

    def record(self) -> None:
        """Record one sample of the state ``data`` holds now, at ``data.time``.

        Call it before or after ``mj_step`` in your own loop, the same way
        every time. ``data``'s positions and velocities are not changed.

        Raises
        ------
        InjuryError
            If ``data.time`` is not later than the previous sample's.

        Notes
        -----
        After ``mj_step``, ``qpos``/``qvel``/``time`` already belong to the
        next step while ``xquat``, ``cvel``, ``qacc`` and the constraint forces
        still describe the previous one (with RK4, an intermediate stage), and
        ``cacc``/``cfrc_int`` are filled only if the model has acceleration
        or force sensors. So every sample first recomputes everything from
        ``qpos``/``qvel`` (``mj_forward``, which does not touch the warm start
        ``mj_step`` uses, so the trajectory is unchanged) and then runs
        ``mj_rnePostConstraint`` for ``cacc`` and ``cfrc_int``. This costs
        about one extra forward pass per sample and holds for every
        integrator. :meth:`step` needs no extra pass: it reads the same
        quantities from the forward pass inside ``mj_step``.
        """
        mj, m, d = self._mj, self.model, self.data
        t = float(d.time)
        self._check_time(t)
        mj.mj_forward(m, d)
        mj.mj_rnePostConstraint(m, d)
        self._read(t)

    def _check_time(self, t: float) -> None:
        if self._last is not None and t <= self._last:
            raise InjuryError(
                f"time must increase between samples: {t!r} after {self._last!r}"
                " (call clear() after resetting the simulation)"
            )

    def _read(self, t: float) -> None:
        """Store the sample at ``t`` from the forward-pass quantities ``data`` holds now.

        Each quantity is copied whole (one plain copy, the cheapest read of MjData) into a
        stage of :data:`_STAGE` samples; the recorded bodies are picked out of a full stage
        in one call per quantity (:meth:`_flush`), and at once when a monitor is attached.
        """
        if self._keep:  # (nothing is kept for a monitor attached with keep=False)
            if self._n == len(self._time):
                self._grow()
            k, s = self._n, self._staged
            for stage, src in zip(self._stage, self._sources):
                stage[s] = src
            self._time[k] = t
            self._n, self._staged = k + 1, s + 1
            if self._staged == _STAGE:
                self._flush()
        self._last = t
        if self._monitor is not None:
            self._feed_live(t)

    def _feed_live(self, t: float) -> None:
        """Give the sample at ``t`` to the attached monitor, read from ``data`` directly.

        The first one goes through :meth:`Monitor.update`, which fixes the channels;
        after it every sample is gathered straight into the monitor's own input arrays
        (:class:`LiveFeed`), and taken in by :meth:`Monitor.update_inputs`.
        """
        assert self._monitor is not None
        feed = self._live
        if feed is not None:
            feed.gather()
            self._monitor.update_inputs(t)
            return
        d, b, nj = self.data, self._body_ids, len(self.joint_names)
        acc = proper_acceleration(d.cvel[b], d.cacc[b], d.xipos[b] - d.subtree_com[self._root_ids])
        force = d.cfrc_int[self._force_ids, 3:]
        self._feed(t, acc, d.xquat[b], -force[nj:], force[:nj].copy())
        inputs = self._monitor.step_inputs()
        if inputs is not None:
            self._live = LiveFeed(self, inputs)

    def _flush(self) -> None:
        """Move the staged samples' recorded rows into the buffers."""
        s, n = self._staged, self._n
        # cfrc_int[b] is [torque; force] that b's parent exerts on b, the torque about the
        # root's subtree com (moved to the joint's anchor by :meth:`_moments`); the force
        # part does not depend on the reference point. Below the parent body, minus it.
        for dst, stage, rows in zip(self._buffers()[1:], self._stage, self._picks):
            np.take(stage[:s], rows, axis=1, out=dst[n - s:n])
        self._staged = 0

    def _arrays(self, rows: slice) -> dict[str, np.ndarray]:
        """Derived channels of the samples ``rows``: (n, bodies, 3) and (n, joints, 3)."""
        nj = len(self.joint_names)
        acc = proper_acceleration(self._cvel[rows], self._cacc[rows], self._xipos[rows] - self._com[rows])
        force = self._wrench[rows, :, 3:]
        return {"acceleration": acc, "force_on_child": force[:, :nj].copy(), "force_on_parent": -force[:, nj:]}

    def _moments(self, rows: slice) -> dict[str, np.ndarray]:
        """Moments (n, joints, 3) N·m on child and parent about each joint's anchor.

        ``cfrc_int``'s torque is about the root's subtree com c: about the anchor p it
        is ``tau + (c - p) x f``.
        """
        nj = len(self.joint_names)
        wrench, anchor = self._wrench[rows], self._anchor[rows].copy()
        if len(self._welded):
            anchor[:, self._welded] = self._origin[rows][:, self._welded]
        jcom = self._jcom[rows] if self._jcom_cols is None else self._com[rows][:, self._jcom_cols]
        lever = np.concatenate([jcom - anchor] * 2, axis=1)
        shape = lever.shape
        moment = wrench[..., :3] + cross(lever.reshape(-1, 3), wrench[..., 3:].reshape(-1, 3)).reshape(shape)
        return {"moment_on_child": moment[:, :nj], "moment_on_parent": -moment[:, nj:]}

    def step(self, n: int = 1) -> None:
        """Record the current state, then ``mj_step``; ``n`` times.

        The sample at ``t_k`` holds the accelerations and forces that carry the
        simulation from ``t_k`` to ``t_k + timestep``, so set ``ctrl`` or
        ``xfrc_applied`` before calling. The final state is recorded by the
        next call (or an explicit :meth:`record`).

        Parameters
        ----------
        n : int
            Number of steps.

        Notes
        -----
        ``mj_step`` runs the forward pass at ``t_k`` before it integrates, and
        integration changes only ``qpos``, ``qvel``, ``act`` and ``time``: so
        with the Euler and implicit integrators the sample is read from what
        ``mj_step`` computed. ``cacc`` and ``cfrc_int`` come from
        ``mj_rnePostConstraint``, which ``mj_step`` runs itself (before
        integrating) when the model has acceleration or force sensors;
        otherwise it is run after the step with ``qvel`` set back to ``t_k``
        for the call (it reads ``qvel``), the only extra work. RK4 leaves an intermediate stage behind; there each
        sample runs its own forward pass first, as :meth:`record` does.

        With joint damping (or ``dampratio`` actuators) the Euler and implicit
        integrators treat damping implicitly: the logged accelerations and
        forces are those of the forward pass, in which damping is the explicit
        ``-b qvel``; the velocity the step arrives at includes the implicit
        correction, about ``b dt / m`` of the damping force. The log is what
        MuJoCo's own sensors read; a finite difference of the velocities
        differs by that correction.
        """
        mj, m, d = self._mj, self.model, self.data
        if int(m.opt.integrator) == int(mj.mjtIntegrator.mjINT_RK4):
            for _ in range(n):
                self.record()
                mj.mj_step(m, d)
            return
        if self._step_fills_cacc is None:
            self._step_fills_cacc = _step_fills_cacc(mj, m)
        qvel = d.qvel
        for _ in range(n):
            t = float(d.time)
            self._check_time(t)
            if self._step_fills_cacc:
                mj.mj_step(m, d)
            else:
                # mj_rnePostConstraint reads qvel, which the step has moved on to t + dt:
                # run it on the velocities of t, then put the new ones back.
                before = qvel.copy()
                mj.mj_step(m, d)
                after = qvel.copy()
                qvel[:] = before
                mj.mj_rnePostConstraint(m, d)
                qvel[:] = after
            self._read(t)

    # -- results ------------------------------------------------------------------

    def arrays(self) -> Recording:
        """Return copies of the recorded arrays (SI, proper acceleration, ``wxyz``)."""
        self._flush()
        n = self._n
        rec = Recording(time=self._time[:n].copy())
        derived = {**self._arrays(slice(0, n)), **self._moments(slice(0, n))}
        for i, body in enumerate(self.body_names):
            rec.bodies[body] = {
                "acceleration": derived["acceleration"][:, i],
                "orientation": self._quat[:n, i].copy(),
                "angular_velocity": self._cvel[:n, i, :3].copy(),
            }
            rec.masses[body] = float(self.model.body_mass[self._body_ids[i]])
        for j, name in enumerate(self.joint_names):
            rec.joints[name] = {kind: derived[kind][:, j] for kind in JOINT_CHANNELS}
        return rec

    def attributes(self) -> dict[str, Any]:
        """Engine settings stored as root attributes of the log.

        Returns
        -------
        dict
            ``engine``, ``engine_version``, ``model_name``, ``timestep`` (s),
            ``gravity`` (3,) m/s², ``integrator``, ``cone``, ``solver``,
            ``iterations``, ``tolerance``, ``impratio``, ``noslip_iterations``,
            ``disableflags``, ``enableflags``, ``o_solref``, ``o_solimp``
            (the override contact parameters, used when the override flag is
            set), and ``geom_solref`` (k, 2), ``geom_solimp`` (k, 5),
            ``geom_friction`` (k, 3): the distinct per-geom contact parameters.
        """
        mj, m = self._mj, self.model
        opt = m.opt

        def enum_name(enum: Any, value: int, prefix: str) -> str:
            try:
                return enum(int(value)).name.removeprefix(prefix).lower()
            except ValueError:
                return str(int(value))

        names = bytes(m.names)
        return {
            "engine": "mujoco",
            "engine_version": str(mj.__version__),
            "model_name": names[: names.index(b"\0")].decode() if b"\0" in names else names.decode(),
            "timestep": float(opt.timestep),
            "gravity": np.array(opt.gravity, dtype=float),
            "integrator": enum_name(mj.mjtIntegrator, opt.integrator, "mjINT_"),
            "cone": enum_name(mj.mjtCone, opt.cone, "mjCONE_"),
            "solver": enum_name(mj.mjtSolver, opt.solver, "mjSOL_"),
            "iterations": int(opt.iterations),
            "tolerance": float(opt.tolerance),
            "impratio": float(opt.impratio),
            "noslip_iterations": int(opt.noslip_iterations),
            "disableflags": int(opt.disableflags),
            "enableflags": int(opt.enableflags),
            "o_solref": np.array(opt.o_solref, dtype=float),
            "o_solimp": np.array(opt.o_solimp, dtype=float),
            "geom_solref": np.unique(np.asarray(m.geom_solref, dtype=float).reshape(-1, 2), axis=0),
            "geom_solimp": np.unique(np.asarray(m.geom_solimp, dtype=float).reshape(-1, 5), axis=0),
            "geom_friction": np.unique(np.asarray(m.geom_friction, dtype=float).reshape(-1, 3), axis=0),
        }
