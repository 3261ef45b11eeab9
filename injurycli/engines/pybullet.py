"""Record a PyBullet character as an injurycli log (HDF5, docs/model.md §7).

:class:`PyBulletRecorder` is attached to one multibody in a PyBullet client and
to a character schema (docs/model.md §6). After every simulation step it samples, for
each link that the schema maps onto a segment role,

- the centre-of-mass linear acceleration, world frame, m/s², as a **proper**
  acceleration (+1 g upward at rest, 0 in free fall),
- the orientation of the link's centre-of-mass (inertial) frame, body -> world,
  in the component order the schema states (PyBullet's own order is ``xyzw``),
- the angular velocity, world frame, rad/s,

and for each joint that the schema maps onto a joint role the constraint force
the joint applies to its child link and to its parent link, world frame, N, and
the moments that go with them about the joint's anchor (the child link's frame
origin, where the URDF puts the joint), world frame, N·m.
:meth:`PyBulletRecorder.save` writes them in the canonical HDF5 layout with the
schema and the engine settings as root attributes, so that ``injury-score
log.h5`` needs no other input.

How the numbers are obtained
----------------------------
Acceleration: a backward difference of centre-of-mass velocities,
``a[k] = (v(t_k) - v(t_{k-1})) / dt - g``, with ``v`` from ``getBaseVelocity`` or
``getLinkState(..., computeLinkVelocity=1)`` and ``g`` the engine's gravity
vector. Bullet integrates with semi-implicit Euler, so this velocity change is
exactly what the solver applied during step ``k``, contact impulses included: a
one-step impact impulse appears in full in one sample (a central difference would
spread it over two and halve it). The value is the mean acceleration over
``(t_{k-1}, t_k]`` and is stamped ``t_k``, i.e. it lags its stamp by half a step.
The first sample is the one after the first step following construction.

Joint forces: ``enableJointForceTorqueSensor`` is switched on for every mapped
joint; ``getJointState(...)[2][:3]`` is then the force **exerted on the child
link by the parent link**, expressed in the child link's **centre-of-mass
(inertial) frame** (not the URDF link frame, where a URDF gives the inertial
origin a rotation). The recorder rotates it into the world frame with the
child's ``getLinkState(...)[1]`` orientation; ``force_on_parent`` is its
negative. ``[3:]`` is the moment on the child about the child's **centre of mass**,
in the same frame (measured: a welded link hanging at rest reads zero there); the
recorder moves it to the joint's anchor ``p`` (``getLinkState(...)[4]``),
``M_p = M_com + (com - p) x F``, and ``moment_on_parent`` is its negative. Read after step ``k`` it is the force of that same step: for a link
whose only other loads are gravity it equals ``m * a_proper`` of the recorded
acceleration (see ``tests/test_recorder_pybullet.py``). On a *floating* multibody that
rotates (a tumbling ragdoll) Bullet's reading also depends on the base's linear velocity and
departs from Newton by up to about 10 % of the peak (docs/pybullet.md, "Joint forces on a
floating base"); the accelerations are not affected.

Use ``numSubSteps`` 0 or 1: with sub-steps, a ``stepSimulation`` call spans
several solver steps, the acceleration is their mean, but the sensor reports
only the last one.

Contact settings and impact numbers
-----------------------------------
With PyBullet's default (rigid) contacts an impact is stopped within one or
two steps, so peak accelerations follow ``Δv / dt`` and are not a property of
the character: a 5 kg box landing at 4.43 m/s peaks at 110, 485 and 1820 g with
steps of 1/240, 1/1000 and 1/4000 s. Give the links that can hit something a
compliant contact, ``changeDynamics(body, link, contactStiffness=k,
contactDamping=d)``, lasting at least 10 steps and 3 ms, with a damping ratio of
0.3 or less (a large ``d`` acts in full at touchdown and brings the step-size
dependence back), and step at 1 ms or less: with k = 3e4 N/m, d = 30 N·s/m the
same box reads 60.0 and 62.3 g at 1 and 0.25 ms. ``docs/pybullet.md`` has the
full measurements and the recommended settings; ``bench/pybullet_contacts.py``
reproduces them.

PyBullet gives every body a linear damping of 0.04 by default, which Bullet
applies as a drag of ``d·|v|·(1+|v|)`` m/s²; a falling body then reads a small,
real proper acceleration instead of exactly 0. Set ``linearDamping=0`` with
``changeDynamics`` where that matters.

Example
-------
A box on a plane reads +1 g upward (a plain example, not a doctest: it needs
pybullet)::

    import pybullet as p, pybullet_data
    cid = p.connect(p.DIRECT)
    p.setAdditionalSearchPath(pybullet_data.getDataPath(), physicsClientId=cid)
    p.setGravity(0, 0, -9.81, physicsClientId=cid)
    plane = p.loadURDF("plane.urdf", physicsClientId=cid)
    box = p.loadURDF("cube_small.urdf", [0, 0, 0.025], physicsClientId=cid)
    schema = {"name": "box", "segments": {"pelvis": {"body": "baseLink"}}}
    rec = PyBulletRecorder(box, schema, client=cid)
    rec.step(100)
    rec.arrays().bodies["baseLink"]["acceleration"][-1]   # [0, 0, 9.81]
    rec.save("box.h5")
    p.disconnect(cid)

The schema may also be a bundled one by name (``"pybullet-humanoid"``), a
path or YAML text; it is validated by :func:`injurycli.files.schema.load_schema`.
"""

from __future__ import annotations

import importlib.metadata
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any, Mapping

import numpy as np

from injurycli.core.errors import InjuryError, MissingDependencyError
from injurycli.core.inputs import JOINT_ROLES
from injurycli.engines.loading import SchemaLike, load_recorder_schema, raise_problems
from injurycli.engines.recorder import Recorder, Recording, gravity_problems
from injurycli.files.schema import Schema, bundled_schemas

if TYPE_CHECKING:  # pragma: no cover
    from types import ModuleType

__all__ = ["PyBulletRecorder", "humanoid_schema_path", "relax_joints"]

HUMANOID_SCHEMA = "pybullet-humanoid"

XYZW_TO_WXYZ = [3, 0, 1, 2]


def _import_pybullet() -> "ModuleType":
    try:
        import pybullet
    except ImportError:
        raise MissingDependencyError("pybullet", "pybullet", "the PyBullet recorder") from None
    return pybullet


def humanoid_schema_path() -> Path:
    """Return the path of the bundled schema for ``pybullet_data``'s humanoid.

    Returns
    -------
    pathlib.Path
        ``pybullet-humanoid.yaml``, from the installed package or the source
        tree; ``PyBulletRecorder(body, "pybullet-humanoid")`` loads it by name.

    Examples
    --------
    >>> humanoid_schema_path().name
    'pybullet-humanoid.yaml'
    """
    path = bundled_schemas().get(HUMANOID_SCHEMA)
    if path is None:
        raise InjuryError("bundled schema not found", file=f"{HUMANOID_SCHEMA}.yaml")
    return path


@dataclass
class _Plan:
    """What to sample: PyBullet link indices by log name (-1 is the base)."""

    bodies: dict[str, int] = field(default_factory=dict)
    joints: dict[str, int] = field(default_factory=dict)  # joint name -> child link index


def _names(pb: "ModuleType", body: int, client: int) -> tuple[dict[str, int], dict[str, tuple[int, int]]]:
    """Link name -> index, and joint name -> (child link, parent link)."""
    links = {pb.getBodyInfo(body, physicsClientId=client)[0].decode(): -1}
    joints: dict[str, tuple[int, int]] = {}
    for j in range(pb.getNumJoints(body, physicsClientId=client)):
        info = pb.getJointInfo(body, j, physicsClientId=client)
        links[info[12].decode()] = j
        joints[info[1].decode()] = (j, info[16])
    return links, joints


def _plan(schema: Schema, links: Mapping[str, int],
          joints: Mapping[str, tuple[int, int]]) -> tuple[_Plan, list[tuple[str, str]]]:
    """Resolve the schema's names to indices; also return (key path, message) for each misfit."""
    plan, problems = _Plan(), []
    for role, segment in schema.segments.items():
        if segment.body in links:
            plan.bodies[segment.body] = links[segment.body]
        else:
            problems.append((f"segments.{role}.body",
                             f"no link {segment.body!r} in the body (links: {', '.join(links)})"))
    link_name = {index: name for name, index in links.items()}
    for role, joint in schema.joints.items():
        key = f"joints.{role}.joint"
        if joint.joint not in joints:
            problems.append((key, f"no joint {joint.joint!r} in the body (joints: {', '.join(joints)})"))
            continue
        child, parent = joints[joint.joint]
        for side, index, seg_role in (("child", child, JOINT_ROLES[role][1]),
                                      ("parent", parent, JOINT_ROLES[role][0])):
            mapped = schema.segments[seg_role].body if seg_role in schema.segments else None
            if mapped in links and mapped != link_name[index]:
                problems.append((key, f"joint {joint.joint!r} has {side} link {link_name[index]!r}, "
                                      f"but segments.{seg_role} is {mapped!r}"))
        plan.joints[joint.joint] = child
    return plan, problems


def relax_joints(body: int, client: int = 0) -> None:
    """Switch off the joint motors PyBullet gives a multibody, making it a ragdoll.

    ``loadURDF`` attaches a velocity motor to every revolute, prismatic and
    spherical joint that holds it still; a falling character with those motors
    lands as a rigid statue.

    Parameters
    ----------
    body : int
        The multibody's unique id.
    client : int
        The PyBullet physics client id.
    """
    pb = _import_pybullet()
    for j in range(pb.getNumJoints(body, physicsClientId=client)):
        kind = pb.getJointInfo(body, j, physicsClientId=client)[2]
        if kind in (pb.JOINT_REVOLUTE, pb.JOINT_PRISMATIC):
            pb.setJointMotorControl2(body, j, pb.VELOCITY_CONTROL, force=0, physicsClientId=client)
        elif kind == pb.JOINT_SPHERICAL:
            pb.setJointMotorControlMultiDof(body, j, pb.POSITION_CONTROL, targetPosition=[0, 0, 0, 1],
                                            positionGain=0, velocityGain=0, force=[0, 0, 0],
                                            physicsClientId=client)


def _rotation(pb: "ModuleType", quaternion_xyzw: Any) -> np.ndarray:
    return np.asarray(pb.getMatrixFromQuaternion(quaternion_xyzw), dtype=float).reshape(3, 3)


class PyBulletRecorder(Recorder):
    """Sample a PyBullet multibody after every step, for injury scoring.

    Implements the recorder protocol of :mod:`injurycli.engines.recorder`.

    Parameters
    ----------
    body : int
        The multibody's unique id (from ``loadURDF`` and the like).
    schema : Schema, str, path or mapping
        The character schema (docs/model.md §6): a bundled schema's name
        (``"pybullet-humanoid"``), a path, YAML text, a mapping or a
        :class:`~injurycli.files.schema.Schema`, validated by
        :func:`injurycli.files.schema.load_schema`. Its ``segments`` name links (the
        base link by its URDF name, as ``getBodyInfo`` reports it), its
        ``joints`` name joints. :meth:`save` applies its ``quaternion`` order
        (PyBullet's own is ``xyzw``), ``acceleration`` kind, ``units`` and
        ``channels``; :meth:`arrays` is always proper and ``wxyz``.
    client : int
        The PyBullet physics client id.
    engine_parameters : mapping, optional
        Keyword arguments for ``setPhysicsEngineParameter`` (``erp``,
        ``contactERP``, ``frictionERP``, ``numSolverIterations``, ...). They are
        applied now and written as root attributes, since PyBullet cannot report
        most of them back.
    start_time : float, s
        Simulation time at construction; the first sample is one step later.

    Raises
    ------
    MissingDependencyError
        If pybullet is not installed.
    SchemaError
        Listing every problem of the schema itself, every link or joint it
        names that the multibody lacks, and a kinematic schema's gravity that
        is not the engine's, each with its key path.

    Notes
    -----
    Construct the recorder right before stepping: it takes the velocities at
    construction as the reference for the first acceleration. Step with
    :meth:`step`, or call :meth:`record` after each of your own
    ``stepSimulation`` calls.
    """

    def __init__(self, body: int, schema: SchemaLike, *,
                 client: int = 0, engine_parameters: Mapping[str, Any] | None = None,
                 start_time: float = 0.0) -> None:
        self._pb = _import_pybullet()
        self.body = body
        self.client = client
        self.schema, schema_problems = load_recorder_schema(schema)
        self.schema_text = self.schema.text
        links, joints = _names(self._pb, body, client)
        self._plan, problems = _plan(self.schema, links, joints)
        problems += gravity_problems(self.schema, self._engine()[1])
        raise_problems(self.schema, schema_problems, problems)
        self.engine_parameters = dict(engine_parameters or {})
        if self.engine_parameters:
            self._pb.setPhysicsEngineParameter(**self.engine_parameters, physicsClientId=client)
        for child in self._plan.joints.values():
            self._pb.enableJointForceTorqueSensor(body, child, True, physicsClientId=client)
        self._links = sorted({i for i in self._plan.bodies.values() if i >= 0}
                             | set(self._plan.joints.values()))
        self._time = float(start_time)
        # Each sample's bodies and joints are rows of arrays, in the plan's order.
        self.body_index = {b: k for k, b in enumerate(self._plan.bodies)}
        self.joint_index = {j: k for k, j in enumerate(self._plan.joints)}
        self.clear()

    def clear(self) -> None:
        """Drop every sample; the next one's acceleration is taken from the velocities now.
        An attached monitor starts over."""
        if self._monitor is not None:
            self._monitor.reset()
        self._times: list[float] = []
        self._steps: list[float] = []
        self._gravity: list[np.ndarray] = []
        # Per sample: accelerations (bodies, 3), orientations xyzw (bodies, 4), angular
        # velocities (bodies, 3); forces on the child and moments (joints, 3).
        self._acc: list[np.ndarray] = []
        self._orn: list[np.ndarray] = []
        self._omega: list[np.ndarray] = []
        self._force: list[np.ndarray] = []
        self._moment: list[np.ndarray] = []
        self._v_prev = self._rows(self._link_states(), 2, 3)

    # -- sampling -----------------------------------------------------------------

    def _link_states(self) -> dict[int, tuple]:
        pb = self._pb
        states: dict[int, tuple] = {}
        if self._links:
            rows = pb.getLinkStates(self.body, self._links, computeLinkVelocity=1,
                                    computeForwardKinematics=1, physicsClientId=self.client)
            states = {i: (row[0], row[1], row[6], row[7], row[4]) for i, row in zip(self._links, rows)}
        if -1 in self._plan.bodies.values():
            pos, orn = pb.getBasePositionAndOrientation(self.body, physicsClientId=self.client)
            lin, ang = pb.getBaseVelocity(self.body, physicsClientId=self.client)
            states[-1] = (pos, orn, lin, ang)
        return states

    def _rows(self, states: Mapping[int, tuple], item: int, width: int) -> np.ndarray:
        """One quantity of every recorded body, (bodies, width), in the plan's order."""
        return np.array([states[i][item] for i in self._plan.bodies.values()], dtype=float).reshape(-1, width)

    def _engine(self) -> tuple[float, np.ndarray, Mapping[str, Any]]:
        params = self._pb.getPhysicsEngineParameters(physicsClientId=self.client)
        g = np.array([params["gravityAccelerationX"], params["gravityAccelerationY"],
                      params["gravityAccelerationZ"]], dtype=float)
        return float(params["fixedTimeStep"]), g, params

    def record(self) -> None:
        """Record one sample; call it after each ``stepSimulation``.

        The acceleration is the velocity change since the previous sample (or
        construction, or :meth:`clear`) divided by the engine's current
        ``fixedTimeStep``.
        """
        dt, g, _ = self._engine()
        states = self._link_states()
        velocities = self._rows(states, 2, 3)
        acc = (velocities - self._v_prev) / dt - g  # proper
        orn = self._rows(states, 1, 4)  # xyzw
        force, moment = self._joint_loads(states)
        self._v_prev = velocities
        self._time += dt
        if self._keep:  # (nothing is kept for a monitor attached with keep=False)
            self._times.append(self._time)
            self._steps.append(dt)
            self._gravity.append(g)
            self._acc.append(acc)
            self._orn.append(orn)
            self._omega.append(self._rows(states, 3, 3))
            self._force.append(force)
            self._moment.append(moment)
        if self._monitor is not None:
            self._feed_live(self._time, acc, orn, force)

    def _joint_loads(self, states: Mapping[int, tuple]) -> tuple[np.ndarray, np.ndarray]:
        """The force on each joint's child and its moment about the anchor, (joints, 3) each."""
        n = len(self._plan.joints)
        force, moment = np.empty((n, 3)), np.empty((n, 3))
        if n:
            children = list(self._plan.joints.values())
            rows = self._pb.getJointStates(self.body, children, physicsClientId=self.client)
            for k, (child, row) in enumerate(zip(children, rows)):
                com, orn, _, _, anchor = states[child]
                rot = _rotation(self._pb, orn)
                f = rot @ np.asarray(row[2][:3], dtype=float)
                lever = np.asarray(com, dtype=float) - np.asarray(anchor, dtype=float)
                force[k] = f
                moment[k] = rot @ np.asarray(row[2][3:], dtype=float) + np.cross(lever, f)
        return force, moment

    def _feed_live(self, t: float, acc: np.ndarray, orn_xyzw: np.ndarray, force: np.ndarray) -> None:
        """Give the sample at ``t`` to the attached monitor.

        The first one goes through :meth:`Monitor.update` (which fixes the channels);
        after it each sample is written straight into the monitor's own input arrays
        (:meth:`Monitor.step_inputs`), one :func:`numpy.take` per quantity, and taken
        in by :meth:`Monitor.update_inputs`: no mappings built per step.
        """
        assert self._monitor is not None
        live = self._live
        if live is not None:
            inputs, (acc_at, orn_at, joint_at) = live
            np.take(acc.reshape(-1), acc_at, out=inputs.acceleration)
            np.take(orn_xyzw.reshape(-1), orn_at, out=inputs.orientation)
            np.take(force, joint_at, axis=0, out=inputs.force[1])
            np.negative(inputs.force[1], out=inputs.force[0])
            self._monitor.update_inputs(t)
            return
        self._feed(t, acc, orn_xyzw[:, XYZW_TO_WXYZ], -force, force)
        inputs = self._monitor.step_inputs()
        if inputs is not None:
            seg, jnt = self._feed_plan
            bodies = lambda roles: np.array([self.body_index[seg[r]] for r in roles], dtype=np.int64)  # noqa: E731
            acc_at = 3 * bodies(inputs.acceleration_roles)[:, None] + np.arange(3)
            orn_at = 4 * bodies(inputs.orientation_roles)[None, :] + np.array(XYZW_TO_WXYZ)[:, None]
            joint_at = np.array([self.joint_index[jnt[r]] for r in inputs.joint_roles], dtype=np.int64)
            self._live = (inputs, (acc_at, orn_at, joint_at))

    def step(self, n: int = 1) -> None:
        """Advance the simulation ``n`` steps, sampling after each."""
        for _ in range(n):
            self._pb.stepSimulation(physicsClientId=self.client)
            self.record()

    def __len__(self) -> int:
        return len(self._times)

    # -- results ------------------------------------------------------------------

    def arrays(self) -> Recording:
        """Return what was recorded: SI, proper acceleration, ``wxyz``, world frame.

        Returns
        -------
        Recording
            ``time`` (N,) s; ``bodies`` {body: {``acceleration`` (N, 3) m/s²
            proper, ``orientation`` (N, 4) unit quaternion body -> world
            ``wxyz``, ``angular_velocity`` (N, 3) rad/s}}; ``joints`` {joint:
            {``force_on_child``, ``force_on_parent`` (N, 3) N, ``moment_on_child``,
            ``moment_on_parent`` (N, 3) N·m about the joint's anchor}}; ``masses``
            {body: kg} from ``getDynamicsInfo``.
        """
        n, nb, nj = len(self._times), len(self._plan.bodies), len(self._plan.joints)

        def stack(rows: list[np.ndarray], count: int, width: int) -> np.ndarray:
            return np.array(rows, dtype=float).reshape(n, count, width)

        acc, orn, omega = stack(self._acc, nb, 3), stack(self._orn, nb, 4), stack(self._omega, nb, 3)
        force, moment = stack(self._force, nj, 3), stack(self._moment, nj, 3)
        column = np.ascontiguousarray
        return Recording(
            time=np.array(self._times, dtype=float),
            bodies={name: {"acceleration": column(acc[:, k]),
                           "orientation": column(orn[:, k][:, XYZW_TO_WXYZ]),
                           "angular_velocity": column(omega[:, k])}
                    for k, name in enumerate(self._plan.bodies)},
            joints={name: {"force_on_child": column(force[:, k]),
                           "force_on_parent": -force[:, k],
                           "moment_on_child": column(moment[:, k]),
                           "moment_on_parent": -moment[:, k]}
                    for k, name in enumerate(self._plan.joints)},
            masses={name: float(self._pb.getDynamicsInfo(self.body, i, physicsClientId=self.client)[0])
                    for name, i in self._plan.bodies.items()},
        )

    def attributes(self) -> dict[str, Any]:
        """Root attributes for the log: the schema and the engine's settings.

        Returns
        -------
        dict
            ``schema`` (YAML text), ``engine`` ("pybullet"), ``engine_version``,
            ``engine_api_version``, ``timestep`` (s; omitted if it varied, then
            ``timestep_min``/``timestep_max``), ``gravity`` (3,) m/s²,
            ``numSolverIterations``, ``numSubSteps``, every entry of
            ``engine_parameters``, and ``contactStiffness``/``contactDamping``
            where all recorded links share one value set by ``changeDynamics``.
        """
        pb = self._pb
        dt, g, params = self._engine()
        steps = np.array(self._steps) if self._steps else np.array([dt])
        attrs: dict[str, Any] = {
            "schema": self.schema_text,
            "engine": "pybullet",
            "engine_version": importlib.metadata.version("pybullet"),
            "engine_api_version": int(pb.getAPIVersion(physicsClientId=self.client)),
            "acceleration": self.schema.acceleration,
            "quaternion": self.schema.quaternion,
            "gravity": np.array(self._gravity[-1] if self._gravity else g),
            "numSolverIterations": int(params["numSolverIterations"]),
            "numSubSteps": int(params["numSubSteps"]),
        }
        if np.ptp(steps) <= 1e-12 * steps.max():
            attrs["timestep"] = float(steps[0])
        else:
            attrs["timestep_min"], attrs["timestep_max"] = float(steps.min()), float(steps.max())
        for key, value in self.engine_parameters.items():
            attrs[key] = value
        for key, value in self._contact_settings().items():
            if len(set(value.values())) == 1:
                attrs[key] = next(iter(value.values()))
        return attrs

    def _contact_settings(self) -> dict[str, dict[str, float]]:
        """contactStiffness / contactDamping by body, where set (PyBullet reports -1 if not)."""
        out: dict[str, dict[str, float]] = {"contactStiffness": {}, "contactDamping": {}}
        for name, i in self._plan.bodies.items():
            info = self._pb.getDynamicsInfo(self.body, i, physicsClientId=self.client)
            if info[9] >= 0:
                out["contactStiffness"][name] = float(info[9])
            if info[8] >= 0:
                out["contactDamping"][name] = float(info[8])
        return {k: v for k, v in out.items() if v}

    def _body_attributes(self) -> dict[str, dict[str, float]]:
        """The contact settings of each body's link, where ``changeDynamics`` set them."""
        contact: dict[str, dict[str, float]] = {}
        for key, by_body in self._contact_settings().items():
            for name, value in by_body.items():
                contact.setdefault(name, {})[key] = value
        return contact

    def _recorded_gravity(self) -> np.ndarray:
        """The engine's gravity at every sample, (N, 3) m/s²."""
        return np.array(self._gravity, dtype=float).reshape(-1, 3)
