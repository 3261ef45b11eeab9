"""Tests of the PyBullet recorder against physics: rest, free fall, a hanging chain, a pendulum."""

from __future__ import annotations

import math
import sys

import numpy as np
import pytest

p = pytest.importorskip("pybullet")
pybullet_data = pytest.importorskip("pybullet_data")
h5py = pytest.importorskip("h5py")
yaml = pytest.importorskip("yaml")

from injurycli.core.errors import InjuryError, MissingDependencyError, SchemaError  # noqa: E402
from injurycli.core.inputs import JOINT_ROLES, SEGMENT_ROLES  # noqa: E402
from injurycli.engines.pybullet import (  # noqa: E402
    PyBulletRecorder, humanoid_schema_path, relax_joints,
)

G = 9.81

_INERTIA = '<inertia ixx="{i}" iyy="{i}" izz="{i}" ixy="0" ixz="0" iyz="0"/>'

CHAIN_URDF = """<robot name="chain">
  <link name="mount"><inertial><mass value="1"/>""" + _INERTIA.format(i=0.01) + """</inertial></link>
  <link name="upper">
    <inertial><origin xyz="0.1 0.05 -0.3" rpy="0.4 -0.2 0.9"/><mass value="{m1}"/>
      <inertia ixx="0.01" iyy="0.02" izz="0.03" ixy="0" ixz="0" iyz="0"/></inertial>
  </link>
  <link name="lower">
    <inertial><origin xyz="0 0 -0.2" rpy="-0.3 0.6 0.1"/><mass value="{m2}"/>
      <inertia ixx="0.02" iyy="0.01" izz="0.015" ixy="0" ixz="0" iyz="0"/></inertial>
  </link>
  <joint name="shoulder" type="{kind}"><parent link="mount"/><child link="upper"/>
    <origin xyz="0.2 0 1.5" rpy="0.5 0.3 0.2"/><axis xyz="0 1 0"/>
    <limit lower="-3" upper="3" effort="1000" velocity="10"/></joint>
  <joint name="wrist" type="fixed"><parent link="upper"/><child link="lower"/>
    <origin xyz="0 0 -0.6" rpy="0.2 -0.4 0.3"/></joint>
</robot>
"""

CHAIN_SCHEMA = {
    "name": "chain",
    "segments": {"chest": {"body": "mount"}, "lower_arm_l": {"body": "upper"},
                 "hand_l": {"body": "lower"}},
    "joints": {"wrist_l": {"joint": "wrist"}},
}

PENDULUM_URDF = """<robot name="pendulum">
  <link name="pivot"><inertial><mass value="1"/>""" + _INERTIA.format(i=0.01) + """</inertial></link>
  <link name="bob">
    <inertial><origin xyz="0 0 -{r}"/><mass value="{m}"/>""" + _INERTIA.format(i="{icm}") + """</inertial>
  </link>
  <joint name="hinge" type="revolute"><parent link="pivot"/><child link="bob"/>
    <origin xyz="0 0 2"/><axis xyz="0 1 0"/><limit lower="-10" upper="10" effort="0" velocity="100"/></joint>
</robot>
"""


@pytest.fixture
def client():
    cid = p.connect(p.DIRECT)
    p.setAdditionalSearchPath(pybullet_data.getDataPath(), physicsClientId=cid)
    p.setGravity(0, 0, -G, physicsClientId=cid)
    yield cid
    p.disconnect(cid)


def rotation(quaternion_xyzw) -> np.ndarray:
    return np.asarray(p.getMatrixFromQuaternion(quaternion_xyzw)).reshape(3, 3)


def no_damping(body: int, cid: int) -> None:
    for link in range(-1, p.getNumJoints(body, physicsClientId=cid)):
        p.changeDynamics(body, link, linearDamping=0, angularDamping=0, physicsClientId=cid)


def box(cid: int, z: float) -> int:
    body = p.loadURDF("cube_small.urdf", [0, 0, z], physicsClientId=cid)
    no_damping(body, cid)
    return body


BOX_SCHEMA = {"name": "box", "segments": {"pelvis": {"body": "baseLink"}}}


def load_urdf(tmp_path, cid: int, text: str, **kwargs) -> int:
    path = tmp_path / "model.urdf"
    path.write_text(text)
    body = p.loadURDF(str(path), useFixedBase=True, flags=p.URDF_USE_INERTIA_FROM_FILE,
                      physicsClientId=cid, **kwargs)
    no_damping(body, cid)
    return body


# -- proper acceleration ------------------------------------------------------------

@pytest.mark.parametrize("g", [9.81, 3.71])
def test_box_at_rest_reads_plus_one_g_up(client, g):
    p.setGravity(0, 0, -g, physicsClientId=client)
    p.loadURDF("plane.urdf", physicsClientId=client)
    body = box(client, 0.025)
    rec = PyBulletRecorder(body, BOX_SCHEMA, client=client)
    rec.step(120)
    acc = rec.arrays().bodies["baseLink"]["acceleration"][-60:]
    np.testing.assert_allclose(acc, np.tile([0, 0, g], (60, 1)), atol=1e-3 * g)


def test_falling_box_reads_zero_and_time_is_steps(client):
    dt = 1 / 500
    p.setTimeStep(dt, physicsClientId=client)
    body = box(client, 10.0)
    p.resetBaseVelocity(body, [1.0, -0.5, 2.0], [0.3, 0.2, -0.1], physicsClientId=client)
    rec = PyBulletRecorder(body, BOX_SCHEMA, client=client)
    rec.step(100)
    data = rec.arrays()
    np.testing.assert_allclose(data.time, dt * np.arange(1, 101), rtol=1e-12)
    np.testing.assert_allclose(data.bodies["baseLink"]["acceleration"], 0, atol=1e-9)
    np.testing.assert_allclose(data.bodies["baseLink"]["angular_velocity"][-1], [0.3, 0.2, -0.1],
                               atol=1e-9)


def test_kinematic_schema_logs_gravity_down_in_free_fall(client, tmp_path):
    """arrays() is proper acceleration whatever the schema; the saved log is kinematic."""
    body = box(client, 10.0)
    rec = PyBulletRecorder(body, dict(BOX_SCHEMA, acceleration="kinematic", gravity=[0, 0, -G]), client=client)
    rec.step(20)
    np.testing.assert_allclose(rec.arrays().bodies["baseLink"]["acceleration"], 0, atol=1e-9)
    with h5py.File(rec.save(tmp_path / "k.h5"), "r") as f:
        np.testing.assert_allclose(f["bodies/baseLink/acceleration"][:], np.tile([0, 0, -G], (20, 1)),
                                   atol=1e-9)


def test_kinematic_schema_with_other_gravity_is_refused(client, tmp_path):
    body = box(client, 10.0)
    schema = dict(BOX_SCHEMA, acceleration="kinematic", gravity=[0, -9.81, 0])
    with pytest.raises(SchemaError, match=r"gravity: a kinematic log needs the schema's gravity"):
        PyBulletRecorder(body, schema, client=client)
    rec = PyBulletRecorder(body, dict(BOX_SCHEMA, acceleration="kinematic", gravity=[0, 0, -G]), client=client)
    rec.step(2)
    p.setGravity(0, -G, 0, physicsClientId=client)   # changed after construction: refused on saving
    rec.step(2)
    with pytest.raises(SchemaError, match=r"engine's, \[0.0, -9.81, 0.0\] m/s\^2"):
        rec.save(tmp_path / "x.h5")


def test_default_damping_reads_as_bullets_drag_law(client):
    """PyBullet's default damping d = 0.04 decelerates by d·|v|·(1 + |v|): a proper acceleration."""
    body = p.loadURDF("cube_small.urdf", [0, 0, 100], physicsClientId=client)
    d = 0.04
    p.changeDynamics(body, -1, linearDamping=d, physicsClientId=client)
    p.resetBaseVelocity(body, [3.0, 0, -1.0], physicsClientId=client)
    rec = PyBulletRecorder(body, BOX_SCHEMA, client=client)
    before = []
    for _ in range(300):
        before.append(p.getBaseVelocity(body, physicsClientId=client)[0])
        rec.step()
    v = np.asarray(before)
    speed = np.linalg.norm(v, axis=1, keepdims=True)
    drag = -d * v * (1 + speed)
    np.testing.assert_allclose(rec.arrays().bodies["baseLink"]["acceleration"], drag, rtol=1e-5, atol=1e-9)


def test_pendulum_release_matches_rigid_body_dynamics(client, tmp_path):
    """At release from horizontal, the centre of mass accelerates down by g m r² / I_pivot."""
    dt, m, r, icm = 1 / 2000, 2.0, 0.5, 0.05
    p.setTimeStep(dt, physicsClientId=client)
    body = load_urdf(tmp_path, client, PENDULUM_URDF.format(m=m, r=r, icm=icm))
    relax_joints(body, client)
    p.resetJointState(body, 0, math.pi / 2, physicsClientId=client)   # bob horizontal
    schema = {"name": "pendulum", "segments": {"chest": {"body": "pivot"}, "head": {"body": "bob"}},
              "joints": {"neck": {"joint": "hinge"}}}
    rec = PyBulletRecorder(body, schema, client=client)
    rec.step(1)
    a_proper = rec.arrays().bodies["bob"]["acceleration"][0]
    a_kinematic = a_proper + [0, 0, -G]
    expected = -G * m * r**2 / (icm + m * r**2)
    assert a_kinematic[2] == pytest.approx(expected, rel=2e-3)
    assert abs(a_kinematic[0]) < 0.01 * G   # centripetal part is 0 at rest
    # the hinge carries the rest of the weight: F = m (a - g)
    f = rec.arrays().joints["hinge"]["force_on_child"][0]
    np.testing.assert_allclose(f, m * a_proper, atol=1e-3 * m * G)


def test_swinging_pendulum_agrees_with_positions_and_newton(client, tmp_path):
    dt, m, r, icm = 1 / 2000, 2.0, 0.5, 0.05
    p.setTimeStep(dt, physicsClientId=client)
    body = load_urdf(tmp_path, client, PENDULUM_URDF.format(m=m, r=r, icm=icm))
    relax_joints(body, client)
    p.resetJointState(body, 0, 2.0, physicsClientId=client)
    schema = {"name": "pendulum", "segments": {"chest": {"body": "pivot"}, "head": {"body": "bob"}},
              "joints": {"neck": {"joint": "hinge"}}}
    rec = PyBulletRecorder(body, schema, client=client)
    positions = []
    for _ in range(1000):   # 0.5 s: past the bottom of the swing
        rec.step(1)
        positions.append(p.getLinkState(body, 0, computeForwardKinematics=1, physicsClientId=client)[0])
    x = np.asarray(positions)
    data = rec.arrays()
    a = data.bodies["bob"]["acceleration"]
    scale = np.abs(a).max()
    # at the bottom: no tangential part, centripetal ω²r up with ω² from energy, plus the 1 g of support
    omega2 = 2 * m * G * r * (1 - math.cos(2.0)) / (icm + m * r**2)
    assert np.linalg.norm(a, axis=1).max() == pytest.approx(omega2 * r + G, rel=2e-3)
    # semi-implicit Euler: x[k+1] - 2 x[k] + x[k-1] = dt² · a[k+1] (sample k+1 is the step after x[k])
    a_from_positions = (x[2:] - 2 * x[1:-1] + x[:-2]) / dt**2 - np.array([0, 0, -G])
    np.testing.assert_allclose(a[2:], a_from_positions, atol=0.01 * scale)
    # Newton on the bob, whose only other load is gravity
    f = data.joints["hinge"]["force_on_child"]
    np.testing.assert_allclose(f, m * a, atol=0.01 * m * scale)
    np.testing.assert_array_equal(data.joints["hinge"]["force_on_parent"], -f)


# -- joint forces -------------------------------------------------------------------

def test_sensor_reports_force_on_child_in_its_centre_of_mass_frame(client, tmp_path):
    """The experiment behind the recorder's rotation: which frame, which sign."""
    m1, m2 = 2.0, 0.7
    body = load_urdf(tmp_path, client, CHAIN_URDF.format(m1=m1, m2=m2, kind="revolute"))
    p.resetJointState(body, 0, 0.7, physicsClientId=client)
    p.setJointMotorControl2(body, 0, p.POSITION_CONTROL, targetPosition=0.7, force=1e4,
                            physicsClientId=client)
    p.enableJointForceTorqueSensor(body, 1, True, physicsClientId=client)
    for _ in range(200):
        p.stepSimulation(physicsClientId=client)
    raw = np.asarray(p.getJointState(body, 1, physicsClientId=client)[2][:3])
    state = p.getLinkState(body, 1, computeForwardKinematics=1, physicsClientId=client)
    support = np.array([0, 0, m2 * G])                      # what holds the hand up
    np.testing.assert_allclose(rotation(state[1]) @ raw, support, atol=1e-6)   # CoM frame: yes
    assert np.linalg.norm(rotation(state[5]) @ raw - support) > 1.0           # URDF link frame: no
    assert np.linalg.norm(raw - support) > 1.0                                # world frame: no


@pytest.mark.parametrize("kind", ["fixed", "revolute"])
def test_hanging_chain_joint_carries_the_weight_below(client, tmp_path, kind):
    m1, m2 = 2.0, 0.7
    body = load_urdf(tmp_path, client, CHAIN_URDF.format(m1=m1, m2=m2, kind=kind))
    if kind == "revolute":
        p.resetJointState(body, 0, -1.1, physicsClientId=client)
        p.setJointMotorControl2(body, 0, p.POSITION_CONTROL, targetPosition=-1.1, force=1e4,
                                physicsClientId=client)
    schema = {"name": "chain", "segments": {"chest": {"body": "mount"}, "head": {"body": "upper"}},
              "joints": {"neck": {"joint": "shoulder"}}}
    rec = PyBulletRecorder(body, schema, client=client)
    rec.step(200)
    joints = rec.arrays().joints
    np.testing.assert_allclose(joints["shoulder"]["force_on_child"][-1], [0, 0, (m1 + m2) * G], atol=1e-4)
    np.testing.assert_allclose(joints["shoulder"]["force_on_parent"][-1], [0, 0, -(m1 + m2) * G],
                               atol=1e-4)

    rec2 = PyBulletRecorder(body, CHAIN_SCHEMA, client=client)
    rec2.step(5)
    wrist = rec2.arrays().joints["wrist"]
    np.testing.assert_allclose(wrist["force_on_child"][-1], [0, 0, m2 * G], atol=1e-4)
    np.testing.assert_allclose(wrist["force_on_parent"][-1], [0, 0, -m2 * G], atol=1e-4)


def test_joint_force_includes_contact_impulses(client, tmp_path):
    """A two-box stack lands on its lower box: the joint alone stops the upper box."""
    urdf = """<robot name="stack">
      <link name="low"><inertial><mass value="3"/>""" + _INERTIA.format(i=0.01) + """</inertial>
        <collision><geometry><box size="0.3 0.3 0.1"/></geometry></collision></link>
      <link name="top"><inertial><origin xyz="0 0 0.05" rpy="0.4 -0.2 0.9"/><mass value="2"/>
        """ + _INERTIA.format(i=0.01) + """</inertial></link>
      <joint name="weld" type="fixed"><parent link="low"/><child link="top"/>
        <origin xyz="0 0 0.1" rpy="0.5 0.3 0.2"/></joint>
    </robot>"""
    path = tmp_path / "stack.urdf"
    path.write_text(urdf)
    p.setTimeStep(1 / 1000, physicsClientId=client)
    p.loadURDF("plane.urdf", physicsClientId=client)
    body = p.loadURDF(str(path), [0, 0, 0.3], physicsClientId=client)
    no_damping(body, client)
    schema = {"name": "stack", "segments": {"lower_leg_l": {"body": "low"}, "foot_l": {"body": "top"}},
              "joints": {"ankle_l": {"joint": "weld"}}}
    rec = PyBulletRecorder(body, schema, client=client)
    rec.step(300)
    data = rec.arrays()
    a_top = data.bodies["top"]["acceleration"]
    f = data.joints["weld"]["force_on_child"]
    assert a_top[:, 2].max() > 100 * G                              # a real impact happened
    np.testing.assert_allclose(f, 2.0 * a_top, atol=1e-6 * np.abs(f).max())


# -- schema and log -----------------------------------------------------------------

def test_saved_log_has_canonical_layout_and_attributes(client, tmp_path):
    p.setTimeStep(1 / 1000, physicsClientId=client)
    p.loadURDF("plane.urdf", physicsClientId=client)
    m1, m2 = 2.0, 0.7
    urdf_path = tmp_path / "chain.urdf"
    urdf_path.write_text(CHAIN_URDF.format(m1=m1, m2=m2, kind="fixed"))
    body = p.loadURDF(str(urdf_path), [0, 0, 2], physicsClientId=client)
    p.changeDynamics(body, 1, contactStiffness=2e4, contactDamping=150, physicsClientId=client)
    schema_text = yaml.safe_dump(dict(CHAIN_SCHEMA, quaternion="wxyz"))
    rec = PyBulletRecorder(body, schema_text, client=client,
                           engine_parameters={"erp": 0.3, "contactERP": 0.4, "numSolverIterations": 80})
    rec.step(30)
    out = rec.save(tmp_path / "log.h5", dtype="float32", compression="gzip")
    with h5py.File(out, "r") as f:
        assert f["time"].shape == (30,) and f["time"].dtype == np.float64
        assert np.all(np.diff(f["time"][:]) > 0)
        for name, mass in (("mount", 1.0), ("upper", m1), ("lower", m2)):
            group = f["bodies"][name]
            assert group.attrs["mass"] == pytest.approx(mass)
            assert group["acceleration"].shape == (30, 3)
            assert group["orientation"].shape == (30, 4)
            assert group["angular_velocity"].shape == (30, 3)
            assert group["acceleration"].dtype == np.float32
            assert group["acceleration"].compression == "gzip"
        assert "contactStiffness" in f["bodies/lower"].attrs
        assert f["bodies/lower"].attrs["contactStiffness"] == pytest.approx(2e4)
        assert f["bodies/lower"].attrs["contactDamping"] == pytest.approx(150)
        assert set(f["joints"]) == {"wrist"}
        assert f["joints/wrist/force_on_parent"].shape == (30, 3)
        np.testing.assert_array_equal(f["joints/wrist/force_on_parent"][:], -f["joints/wrist/force_on_child"][:])
        np.testing.assert_array_equal(f["joints/wrist/moment_on_parent"][:], -f["joints/wrist/moment_on_child"][:])
        attrs = f.attrs
        assert attrs["engine"] == "pybullet"
        assert attrs["engine_version"].count(".") >= 1
        assert attrs["timestep"] == pytest.approx(1e-3)
        np.testing.assert_allclose(attrs["gravity"], [0, 0, -G])
        assert attrs["erp"] == pytest.approx(0.3) and attrs["contactERP"] == pytest.approx(0.4)
        assert attrs["numSolverIterations"] == 80
        assert yaml.safe_load(attrs["schema"])["quaternion"] == "wxyz"
        # wxyz: the scalar first, and still the body's rotation
        q = f["bodies/upper/orientation"][-1].astype(float)
    xyzw = p.getLinkState(body, 0, physicsClientId=client)[1]
    np.testing.assert_allclose(q, [xyzw[3], xyzw[0], xyzw[1], xyzw[2]], atol=1e-6)


def test_schema_naming_a_missing_link_lists_the_links(client):
    body = box(client, 1.0)
    with pytest.raises(SchemaError) as err:
        PyBulletRecorder(body, {"segments": {"head": {"body": "skull"}, "elbow": {"body": "baseLink"}}},
                         client=client)
    assert len(err.value.problems) == 2
    assert "no link 'skull'" in str(err.value) and "baseLink" in str(err.value)


def test_joint_and_segments_must_agree(client, tmp_path):
    body = load_urdf(tmp_path, client, CHAIN_URDF.format(m1=1, m2=1, kind="fixed"))
    schema = {"segments": {"lower_arm_l": {"body": "mount"}, "hand_l": {"body": "lower"}},
              "joints": {"wrist_l": {"joint": "wrist"}}}
    with pytest.raises(SchemaError, match="parent link 'upper'"):
        PyBulletRecorder(body, schema, client=client)


def test_missing_pybullet_gives_install_hint(monkeypatch):
    monkeypatch.setitem(sys.modules, "pybullet", None)
    with pytest.raises(MissingDependencyError, match=r"pip install 'injurycli\[pybullet\]'"):
        PyBulletRecorder(0, BOX_SCHEMA)


# -- the humanoid -------------------------------------------------------------------

@pytest.fixture
def humanoid(client):
    body = p.loadURDF("humanoid/humanoid.urdf", [0, 0, 1.0], p.getQuaternionFromEuler([math.pi / 2, 0, 0]),
                      globalScaling=0.25, physicsClientId=client)
    no_damping(body, client)
    return body


def humanoid_schema() -> dict:
    return yaml.safe_load(humanoid_schema_path().read_text())


def link_index(body: int, cid: int) -> dict[str, int]:
    out = {p.getBodyInfo(body, physicsClientId=cid)[0].decode(): -1}
    for j in range(p.getNumJoints(body, physicsClientId=cid)):
        out[p.getJointInfo(body, j, physicsClientId=cid)[12].decode()] = j
    return out


def test_humanoid_schema_masses_match_the_model(client, humanoid):
    schema = humanoid_schema()
    links = link_index(humanoid, client)
    for role, entry in schema["segments"].items():
        assert role in SEGMENT_ROLES
        mass = p.getDynamicsInfo(humanoid, links[entry["body"]], physicsClientId=client)[0]
        assert entry["mass"] == pytest.approx(mass), role
    assert schema["quaternion"] == "xyzw"
    assert set(schema["segments"]) == set(SEGMENT_ROLES)
    assert set(schema["joints"]) == set(JOINT_ROLES)


def test_humanoid_schema_axes_follow_the_bones(client, humanoid):
    """Long axes point from a link's joint to the joint below it; the neck axis from chest to head."""
    schema = humanoid_schema()
    links = link_index(humanoid, client)
    child_of = {}
    for j in range(p.getNumJoints(humanoid, physicsClientId=client)):
        child_of.setdefault(p.getJointInfo(humanoid, j, physicsClientId=client)[16], []).append(j)

    def state(i):
        return p.getLinkState(humanoid, i, computeForwardKinematics=1, physicsClientId=client)

    for role in ("upper_leg_l", "upper_leg_r", "lower_leg_l", "lower_leg_r"):
        i = links[schema["segments"][role]["body"]]
        (below,) = child_of[i]
        bone = np.asarray(state(below)[4]) - np.asarray(state(i)[4])   # joint to joint, world
        local = rotation(state(i)[1]).T @ bone                           # in the CoM frame
        u = np.asarray(schema["segments"][role]["long_axis"], dtype=float)
        np.testing.assert_allclose(local / np.linalg.norm(local), u / np.linalg.norm(u), atol=1e-6)

    neck = schema["joints"]["neck"]
    assert neck["axis_frame"] == "child"
    head = state(links[schema["segments"]["head"]["body"]])
    chest = state(links[schema["segments"]["chest"]["body"]])
    joint_to_head = np.asarray(head[0]) - np.asarray(head[4])
    axis_world = rotation(head[1]) @ np.asarray(neck["axis"], dtype=float)
    np.testing.assert_allclose(axis_world, joint_to_head / np.linalg.norm(joint_to_head), atol=1e-6)
    assert axis_world @ (np.asarray(head[0]) - np.asarray(chest[0])) > 0
    # forward (Nij's and BrIC's anterior axis): the character's left crossed with up
    left = np.asarray(state(links["left_shoulder"])[4]) - np.asarray(state(links["right_shoulder"])[4])
    forward_world = np.cross(left / np.linalg.norm(left), [0.0, 0.0, 1.0])
    np.testing.assert_allclose(rotation(head[1]) @ np.asarray(neck["forward"], dtype=float), forward_world, atol=1e-6)


def test_humanoid_drop_records_every_mapped_channel(client, humanoid, tmp_path):
    p.setTimeStep(1 / 1000, physicsClientId=client)
    p.loadURDF("plane.urdf", physicsClientId=client)
    relax_joints(humanoid, client)
    rec = PyBulletRecorder(humanoid, humanoid_schema_path(), client=client)
    rec.step(400)
    path = rec.save(tmp_path / "drop.h5")
    schema = humanoid_schema()
    with h5py.File(path, "r") as f:
        n = f["time"].shape[0]
        assert n == 400
        for entry in schema["segments"].values():
            group = f["bodies"][entry["body"]]
            for channel, width in (("acceleration", 3), ("orientation", 4), ("angular_velocity", 3)):
                values = group[channel][:]
                assert values.shape == (n, width) and np.isfinite(values).all()
            np.testing.assert_allclose(np.linalg.norm(group["orientation"][:], axis=1), 1, atol=1e-6)
        for entry in schema["joints"].values():
            for channel in ("force_on_parent", "force_on_child"):
                values = f["joints"][entry["joint"]][channel][:]
                assert values.shape == (n, 3) and np.isfinite(values).all()
        head = f["bodies/neck/acceleration"][:]
    assert np.abs(head[:50]).max() < 1e-6 * G                       # falling: 0 g
    assert np.linalg.norm(head, axis=1).max() > 10 * G             # landing: an impact


def test_recorder_takes_a_bundled_schema_by_name(client, humanoid):
    rec = PyBulletRecorder(humanoid, "pybullet-humanoid", client=client)
    assert rec.schema.name == "pybullet-humanoid"
    assert rec.schema_text == humanoid_schema_path().read_text()
    rec.step(3)
    assert set(rec.arrays().bodies) == {e["body"] for e in humanoid_schema()["segments"].values()}


def test_schema_problems_name_the_file_and_key_path(client, tmp_path):
    """The schema's own problems (validation) and the multibody's, in one error."""
    body = box(client, 1.0)
    path = tmp_path / "box.yaml"
    path.write_text("segments:\n  pelvis: {body: baseLink, long_axis: [0, 0, 0]}\n  head: {body: skull}\n"
                    "quaternion: zyxw\n")
    with pytest.raises(SchemaError) as err:
        PyBulletRecorder(body, path, client=client)
    assert err.value.problems == [
        f"{path}: quaternion: must be one of wxyz, xyzw, found 'zyxw'",
        f"{path}: segments.pelvis.long_axis: must not be zero",
        f"{path}: segments.head.body: no link 'skull' in the body (links: baseLink)",
    ]


def test_saved_log_follows_the_schema_units_order_and_kind(client, tmp_path):
    """Non-SI units, xyzw, kinematic, a renamed channel: the log reads back as recorded."""
    from injurycli.api import load_file
    from injurycli.engines.writer import to_schema_convention

    dt = 1 / 500
    p.setTimeStep(dt, physicsClientId=client)
    body = box(client, 10.0)
    p.resetBaseVelocity(body, [0, 0, 0], [0.3, 0.2, -0.1], physicsClientId=client)
    schema = ("segments: {pelvis: {body: baseLink}}\n"
              "units: {time: ms, acceleration: g, force: kN, mass: g}\n"
              f"acceleration: kinematic\ngravity: [0, 0, {-G / 9.80665!r}]\nquaternion: xyzw\n"  # in g
              "channels: {acceleration: 'bodies/{body}/linacc'}\n")
    rec = PyBulletRecorder(body, schema, client=client)
    rec.step(10)
    path = rec.save(tmp_path / "log.h5")
    mass = p.getDynamicsInfo(body, -1, physicsClientId=client)[0]
    xyzw = p.getBasePositionAndOrientation(body, physicsClientId=client)[1]
    with h5py.File(path, "r") as f:
        np.testing.assert_allclose(f["time"][:], 1e3 * dt * np.arange(1, 11), rtol=1e-12)   # ms
        np.testing.assert_allclose(f["bodies/baseLink/linacc"][:], np.tile([0, 0, -G / 9.80665], (10, 1)),
                                   atol=1e-9)                                                # g, kinematic
        np.testing.assert_allclose(f["bodies/baseLink/orientation"][-1], xyzw, atol=1e-12)   # xyzw
        assert f["bodies/baseLink"].attrs["mass"] == pytest.approx(1e3 * mass)              # g
        assert f.attrs["schema"] == schema
    _, log, _ = load_file(path)   # 2 ms steps: too coarse to score, fine to read
    recorded = rec.arrays()   # proper, wxyz: the log holds the schema's kinematic, xyzw
    acc, orn = to_schema_convention(recorded.bodies["baseLink"]["acceleration"],
                                    recorded.bodies["baseLink"]["orientation"], rec.schema, np.array([0, 0, -G]))
    np.testing.assert_allclose(log.time, recorded.time, rtol=1e-12)
    pelvis = log.character.segments["pelvis"]   # read back checked: proper, wxyz, SI
    np.testing.assert_allclose(pelvis.acceleration, acc - np.array([0, 0, -G]), atol=1e-9)
    np.testing.assert_allclose(pelvis.orientation, orn[:, [3, 0, 1, 2]], atol=1e-12)
    assert pelvis.mass == pytest.approx(mass)


# -- joint moments ------------------------------------------------------------------

def test_static_moments_about_the_joint_anchor_balance_the_weight_beyond_it(client, tmp_path):
    """The chain held still: about each joint's anchor p the parent holds the moment of
    the weight beyond it, -sum (x_i - p) x m_i g (the sensor's own reading is about the
    child's centre of mass, where a lone welded link reads zero)."""
    m1, m2 = 2.0, 0.7
    body = load_urdf(tmp_path, client, CHAIN_URDF.format(m1=m1, m2=m2, kind="fixed"))
    schema = {"name": "chain", "segments": {"chest": {"body": "mount"}, "head": {"body": "upper"},
                                            "lower_arm_l": {"body": "upper"}, "hand_l": {"body": "lower"}},
              "joints": {"neck": {"joint": "shoulder"}, "wrist_l": {"joint": "wrist"}}}
    rec = PyBulletRecorder(body, schema, client=client)
    rec.step(20)
    joints = rec.arrays().joints
    state = {j: p.getLinkState(body, j, computeForwardKinematics=1, physicsClientId=client) for j in (0, 1)}
    com = {j: np.array(state[j][0]) for j in (0, 1)}
    anchor = {j: np.array(state[j][4]) for j in (0, 1)}
    weight = {0: np.array([0, 0, -m1 * G]), 1: np.array([0, 0, -m2 * G])}
    for name, link, beyond in (("shoulder", 0, (0, 1)), ("wrist", 1, (1,))):
        held = -sum(np.cross(com[i] - anchor[link], weight[i]) for i in beyond)
        assert np.linalg.norm(held) > 0.5  # the anchors are off the centres of mass
        np.testing.assert_allclose(joints[name]["moment_on_child"][-1], held, atol=1e-6)
        np.testing.assert_allclose(joints[name]["moment_on_parent"][-1], -held, atol=1e-6)


OFF_AXIS_PENDULUM_URDF = PENDULUM_URDF.replace('<origin xyz="0 0 -{r}"/>', '<origin xyz="0 {e} -{r}"/>')


def test_swinging_moments_obey_euler_about_the_hinge(client, tmp_path):
    """A free hinge about y carries no moment about y; off the axis the moment about the
    anchor is (com - p) x F (isotropic inertia, rotation about y only): with the bob's
    centre of mass 0.2 m along the axis, centripetal and tangential loads both show."""
    dt, m, r, e, icm = 1 / 2000, 2.0, 0.5, 0.2, 0.05
    p.setTimeStep(dt, physicsClientId=client)
    body = load_urdf(tmp_path, client, OFF_AXIS_PENDULUM_URDF.format(m=m, r=r, e=e, icm=icm))
    relax_joints(body, client)
    p.resetJointState(body, 0, 2.0, physicsClientId=client)
    schema = {"name": "pendulum", "segments": {"chest": {"body": "pivot"}, "head": {"body": "bob"}},
              "joints": {"neck": {"joint": "hinge"}}}
    rec = PyBulletRecorder(body, schema, client=client)
    lever = []
    for _ in range(600):
        rec.step(1)
        state = p.getLinkState(body, 0, computeForwardKinematics=1, physicsClientId=client)
        lever.append(np.array(state[0]) - np.array(state[4]))
    hinge = rec.arrays().joints["hinge"]
    moment, force = hinge["moment_on_child"], hinge["force_on_child"]
    want = np.cross(np.array(lever), force)
    scale = np.abs(want).max()
    assert scale > 3.0  # about m (g + w^2 r) e
    np.testing.assert_allclose(moment[:, 1], 0.0, atol=1e-6 * scale)
    np.testing.assert_allclose(moment[:, [0, 2]], want[:, [0, 2]], atol=1e-6 * scale)
    np.testing.assert_array_equal(hinge["moment_on_parent"], -moment)


# -- the joint sensor on a floating base (docs/pybullet.md, "Joint forces on a floating base") --

SPINNER_URDF = """<robot name="spinner">
  <link name="base"><inertial><mass value="3"/>""" + _INERTIA.format(i=0.05) + """</inertial></link>
  <link name="arm"><inertial><origin xyz="0 0 -0.2"/><mass value="1"/>""" + _INERTIA.format(i=0.01) + """</inertial></link>
  <link name="hand"><inertial><origin xyz="0.05 0 -0.05"/><mass value="0.5"/>""" + _INERTIA.format(i=0.002) + """</inertial></link>
  <joint name="elbow" type="fixed"><parent link="base"/><child link="arm"/><origin xyz="0 0 -0.1"/></joint>
  <joint name="wrist" type="fixed"><parent link="arm"/><child link="hand"/><origin xyz="0 0 -0.4"/></joint>
</robot>
"""


def spinner_residual(tmp_path, velocity, *, dt=1 / 1000, iterations=None, spin=(2.0, 3.0, 1.0)) -> tuple[float, float]:
    """A free rigid body of three welded links tumbling without gravity: Newton says the wrist
    force is the hand's m a. Return the largest |F - m a| and |F| over 0.3 s."""
    cid = p.connect(p.DIRECT)
    try:
        p.setGravity(0, 0, 0, physicsClientId=cid)
        p.setTimeStep(dt, physicsClientId=cid)
        if iterations:
            p.setPhysicsEngineParameter(numSolverIterations=iterations, physicsClientId=cid)
        path = tmp_path / "spinner.urdf"
        path.write_text(SPINNER_URDF)
        body = p.loadURDF(str(path), [0, 0, 2], flags=p.URDF_USE_INERTIA_FROM_FILE, physicsClientId=cid)
        no_damping(body, cid)
        p.resetBaseVelocity(body, list(velocity), list(spin), physicsClientId=cid)
        schema = {"name": "spinner", "segments": {"lower_arm_l": {"body": "arm"}, "hand_l": {"body": "hand"}},
                  "joints": {"wrist_l": {"joint": "wrist"}}}
        rec = PyBulletRecorder(body, schema, client=cid)
        rec.step(int(round(0.3 / dt)))
        data = rec.arrays()
    finally:
        p.disconnect(cid)
    force = data.joints["wrist"]["force_on_child"]
    newton = 0.5 * data.bodies["hand"]["acceleration"]
    return float(np.linalg.norm(force - newton, axis=1).max()), float(np.linalg.norm(force, axis=1).max())


def test_floating_base_joint_sensor_departs_from_newton_with_the_bodys_own_velocity(tmp_path):
    """What the humanoid's deviation is: the sensor of a joint of a floating multibody that
    rotates reads a force that depends on the multibody's velocity (which a force cannot:
    Galilean invariance), by the same amount at any step and solver iteration count. Not
    rotating, or on a fixed base (tests above), it is Newton's to rounding."""
    still, _ = spinner_residual(tmp_path, (3.0, 0.0, 1.0), spin=(0.0, 0.0, 0.0))
    assert still < 1e-9
    slow, force = spinner_residual(tmp_path, (0.0, 0.0, 0.0))
    fast, _ = spinner_residual(tmp_path, (3.0, 0.0, 1.0))
    assert fast > 10 * slow and fast > 0.5 * force  # the body's drift alone adds most of it
    fine, _ = spinner_residual(tmp_path, (3.0, 0.0, 1.0), dt=1 / 4000)
    many, _ = spinner_residual(tmp_path, (3.0, 0.0, 1.0), iterations=200)
    assert fine == pytest.approx(fast, rel=0.05) and many == pytest.approx(fast, rel=1e-6)
