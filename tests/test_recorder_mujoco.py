"""Tests of injurycli.engines.mujoco against physics and MuJoCo's own sensors."""

from __future__ import annotations

import sys
import warnings
from pathlib import Path

import numpy as np
import pytest

mujoco = pytest.importorskip("mujoco")

import h5py  # noqa: E402
import yaml  # noqa: E402

from injurycli.core import catalogue  # noqa: E402
from injurycli.core.errors import InjuryError, MissingDependencyError, SchemaError  # noqa: E402
from injurycli.engines.loading import load_recorder_schema  # noqa: E402
from injurycli.engines.mujoco import MujocoRecorder  # noqa: E402

G = 9.81
SCHEMAS = Path(__file__).resolve().parents[1] / "schemas"


def compile_(xml: str):
    model = mujoco.MjModel.from_xml_string(xml)
    return model, mujoco.MjData(model)


def quat_to_mat(q: np.ndarray) -> np.ndarray:
    """(N, 4) wxyz -> (N, 3, 3) body -> world."""
    out = np.empty((len(q), 9))
    for i, qi in enumerate(q):
        mujoco.mju_quat2Mat(out[i], qi)
    return out.reshape(-1, 3, 3)


# -- models -------------------------------------------------------------------------

BOX_XML = """
<mujoco>
  <option timestep="0.002"/>
  <worldbody>
    <geom name="floor" type="plane" size="5 5 0.1"/>
    <body name="box" pos="0 0 {z}">
      <freejoint/>
      <geom type="box" size="0.1 0.1 0.1" mass="2"/>
    </body>
  </worldbody>
</mujoco>
"""

BOX_SCHEMA = {"segments": {"head": {"body": "box"}}}

HANGING_XML = """
<mujoco>
  <worldbody>
    <body name="a" pos="0 0 2">
      <joint type="hinge" axis="0 1 0"/>
      <inertial pos="0 0 -0.2" mass="1" diaginertia="0.01 0.01 0.01"/>
      <body name="b" pos="0 0 -0.4">
        <joint type="hinge" axis="1 0 0"/>
        <inertial pos="0 0 -0.2" mass="2" diaginertia="0.01 0.01 0.01"/>
        <body name="c" pos="0 0 -0.4">
          <joint type="hinge" axis="0 1 0"/>
          <inertial pos="0 0 -0.1" mass="3" diaginertia="0.01 0.01 0.01"/>
        </body>
      </body>
    </body>
  </worldbody>
</mujoco>
"""

HANGING_SCHEMA = {
    "segments": {
        "lower_leg_l": {"body": "a"},
        "foot_l": {"body": "b"},
        "chest": {"body": "a"},
        "head": {"body": "c"},
    },
    "joints": {
        "ankle_l": {"joint": "ankle"},
        "neck": {"joint": "neck", "parent_body": "a", "child_body": "c"},
    },
}

def sensed_leg(worldbody: str, shank: str, foot: str) -> str:
    """A model of ``worldbody`` at 1 ms steps, with accelerometers at the sites
    ``<shank>_com`` and ``<foot>_com`` (named ``acc_<body>``), a force sensor
    ``f_ankle`` at the site ``<foot>_joint`` and a torque sensor ``t_ankle`` at the
    site ``<foot>_anchor``, placed on the foot's joint."""
    return f"""
<mujoco>
  <option timestep="0.001"/>
  <worldbody>{worldbody}  </worldbody>
  <sensor>
    <accelerometer name="acc_{shank}" site="{shank}_com"/>
    <accelerometer name="acc_{foot}" site="{foot}_com"/>
    <force name="f_ankle" site="{foot}_joint"/>
    <torque name="t_ankle" site="{foot}_anchor"/>
  </sensor>
</mujoco>
"""


# A double pendulum swinging through large angles, with an accelerometer at
# each body's centre of mass and a force sensor on the child body; the sites
# are rotated so that the sensors' frames differ from the bodies'.
PENDULUM_XML = sensed_leg("""
    <body name="upper" pos="0 0 2">
      <joint name="j1" type="ball"/>
      <inertial pos="0.02 0.01 -0.25" mass="1.5" diaginertia="0.03 0.02 0.01"/>
      <site name="upper_com" pos="0.02 0.01 -0.25" euler="20 -35 50"/>
      <body name="lower" pos="0 0 -0.5" euler="10 20 0">
        <joint name="j2" type="hinge" axis="1 0.3 0"/>
        <inertial pos="0 0.03 -0.2" quat="0.9 0.1 0.3 0" mass="0.8" diaginertia="0.02 0.015 0.01"/>
        <site name="lower_com" pos="0 0.03 -0.2" euler="-60 10 5"/>
        <site name="lower_joint" pos="0.05 0 0.02" euler="0 90 30"/>
        <site name="lower_anchor" pos="0 0 0" euler="30 -20 10"/>
      </body>
    </body>
""", "upper", "lower")

# A free two-body chain dropped onto the floor: contact forces during impact.
CHAIN_XML = sensed_leg("""
    <geom type="plane" size="5 5 0.1"/>
    <body name="shin" pos="0 0 0.25" euler="0 40 0">
      <freejoint/>
      <geom type="capsule" fromto="0 0 0 0 0 -0.2" size="0.03" density="1000"/>
      <site name="shin_com" pos="0 0 -0.1" euler="15 25 35"/>
      <body name="foot" pos="0 0 -0.2">
        <joint type="hinge" axis="0 1 0" damping="0.1"/>
        <geom type="box" pos="0.05 0 -0.02" size="0.08 0.04 0.02" density="1000"/>
        <site name="foot_com" pos="0.05 0 -0.02" euler="-30 0 70"/>
        <site name="foot_joint" pos="0 0 0" euler="45 45 0"/>
        <site name="foot_anchor" pos="0 0 0" euler="-10 60 20"/>
      </body>
    </body>
""", "shin", "foot")

SINGLE_PENDULUM_XML = """
<mujoco>
  <option timestep="0.0005"/>
  <worldbody>
    <body name="bob" pos="0 0 1">
      <joint name="hinge" type="hinge" axis="0 1 0"/>
      <inertial pos="0 0 -{L}" mass="{m}" diaginertia="{Ic} {Ic} {Ic}"/>
    </body>
  </worldbody>
</mujoco>
"""

SPINNER_XML = """
<mujoco>
  <option timestep="0.002"/>
  <worldbody>
    <body name="ball" pos="0 0 1" quat="0.8 0.36 0 0.48">
      <freejoint/>
      <inertial pos="0 0 0" mass="1.7" diaginertia="0.02 0.02 0.02"/>
    </body>
  </worldbody>
</mujoco>
"""


# -- proper acceleration ------------------------------------------------------------------


def test_resting_body_reads_one_g_upward():
    model, data = compile_(BOX_XML.format(z=0.1))
    rec = MujocoRecorder(model, data, BOX_SCHEMA)
    rec.step(200)  # 0.4 s: the soft contact settles in a few of its 0.02 s time constants
    acc = rec.arrays().bodies["box"]["acceleration"]
    np.testing.assert_allclose(acc[-20:], np.tile([0.0, 0.0, G], (20, 1)), rtol=0, atol=1e-3 * G)


def test_free_falling_body_reads_zero():
    model, data = compile_(BOX_XML.format(z=5.0))
    data.qvel[:6] = [0.3, -0.2, 1.0, 2.0, -1.0, 0.5]  # thrown and spinning
    rec = MujocoRecorder(model, data, BOX_SCHEMA)
    rec.step(100)
    acc = rec.arrays().bodies["box"]["acceleration"]
    np.testing.assert_allclose(acc, 0.0, atol=1e-9)


# -- joint forces -------------------------------------------------------------------------


def test_hanging_chain_joint_forces_carry_the_weight_below():
    model, data = compile_(HANGING_XML)
    rec = MujocoRecorder(model, data, HANGING_SCHEMA)
    rec.step(5)
    joints = rec.arrays().joints
    up = np.array([0.0, 0.0, 1.0])
    # ankle: a -> b directly; b carries b and c (2 + 3 kg).
    np.testing.assert_allclose(joints["ankle"]["force_on_child"], np.tile(5 * G * up, (5, 1)), atol=1e-9)
    np.testing.assert_allclose(joints["ankle"]["force_on_parent"], np.tile(-5 * G * up, (5, 1)), atol=1e-9)
    # neck spans a -> b -> c: the child c is held by b (3 kg); the parent a is
    # pulled down by the whole chain below it (b and c, 5 kg).
    np.testing.assert_allclose(joints["neck"]["force_on_child"], np.tile(3 * G * up, (5, 1)), atol=1e-9)
    np.testing.assert_allclose(joints["neck"]["force_on_parent"], np.tile(-5 * G * up, (5, 1)), atol=1e-9)
    assert rec.joint_chains["neck"].chain == ("a", "b", "c")
    assert rec.joint_chains["ankle_l"].chain == ("a", "b")


# -- against MuJoCo's own sensors --------------------------------------------------------


def sensor_world(model, data, name: str) -> np.ndarray:
    """A 3-axis sensor's reading rotated from its site frame into the world frame."""
    sensor = model.sensor(name)
    value = data.sensordata[sensor.adr[0]: sensor.adr[0] + 3]
    return data.site_xmat[sensor.objid[0]].reshape(3, 3) @ value


def compare_with_sensors(xml, shank, foot, setup, steps):
    """Record a :func:`sensed_leg` model and run a plain mj_step twin side by side; return both."""
    schema = {
        "segments": {"lower_leg_l": {"body": shank}, "foot_l": {"body": foot}},
        "joints": {"ankle_l": {"joint": "ankle"}},
    }
    bodies, joints = {shank: f"acc_{shank}", foot: f"acc_{foot}"}, {"ankle": "f_ankle"}
    moments = {"ankle": "t_ankle"}
    model, data = compile_(xml)
    twin = mujoco.MjData(model)
    setup(model, data)
    setup(model, twin)
    rec = MujocoRecorder(model, data, schema, capacity=4)  # also exercises growth
    expected = {name: [] for name in [*bodies.values(), *joints.values(), *moments.values()]}
    for _ in range(steps):
        rec.step()
        # mj_step computes its sensors on the state before integrating, the one
        # the recorder's sample of this step holds.
        mujoco.mj_step(model, twin)
        for name in expected:
            expected[name].append(sensor_world(model, twin, name))
    np.testing.assert_array_equal(data.qpos, twin.qpos)  # recording leaves the motion alone
    np.testing.assert_array_equal(data.qvel, twin.qvel)
    out = rec.arrays()
    for body, sensor in bodies.items():
        got, want = out.bodies[body]["acceleration"], np.array(expected[sensor])
        np.testing.assert_allclose(got, want, rtol=1e-6, atol=1e-6 * np.abs(want).max())
    for joint, sensor in joints.items():
        got, want = out.joints[joint]["force_on_child"], np.array(expected[sensor])
        np.testing.assert_allclose(got, want, rtol=1e-6, atol=1e-6 * np.abs(want).max())
        np.testing.assert_array_equal(out.joints[joint]["force_on_parent"], -got)
    for joint, sensor in moments.items():  # the torque sensor sits on the joint's anchor
        got, want = out.joints[joint]["moment_on_child"], np.array(expected[sensor])
        assert np.abs(want).max() > 0.1  # a real load, not a zero matched by zero
        np.testing.assert_allclose(got, want, rtol=1e-6, atol=1e-6 * np.abs(want).max())
        np.testing.assert_array_equal(out.joints[joint]["moment_on_parent"], -got)
    return out, expected


def test_swinging_pendulum_matches_accelerometers_and_force_sensor():
    def setup(model, data):
        data.qpos[:4] = [0.8, 0.5, 0.3, 0.1]
        data.qpos[:4] /= np.linalg.norm(data.qpos[:4])
        data.qpos[4] = 1.2
        data.qvel[:] = [1.0, -2.0, 3.0, -4.0]

    out, expected = compare_with_sensors(PENDULUM_XML, "upper", "lower", setup, 300)
    # a real dynamic case: accelerations vary far from 1 g
    acc = np.linalg.norm(out.bodies["lower"]["acceleration"], axis=1)
    assert acc.max() - acc.min() > 3 * G


def test_chain_hitting_the_ground_matches_sensors_through_impact():
    def setup(model, data):
        data.qvel[:6] = [0.5, 0.0, -1.0, 0.0, 3.0, 0.0]

    out, _ = compare_with_sensors(CHAIN_XML, "shin", "foot", setup, 250)
    peak = np.linalg.norm(out.bodies["foot"]["acceleration"], axis=1).max()
    assert peak > 5 * G  # the impact happened within the run


# -- one consistent state per sample ---------------------------------------------------------


def test_sample_holds_forces_orientation_and_time_of_the_same_step():
    """A spinning free ball pushed by a different random force every step.

    Proper acceleration is exactly F_k / m for the force applied at step k, and
    with isotropic inertia the orientation is the closed-form rotation at t_k.
    A sample mixing two steps would be off by a whole random force or a whole
    rotation step.
    """
    model, data = compile_(SPINNER_XML)
    omega_local = np.array([3.0, -5.0, 7.0])
    data.qvel[3:6] = omega_local
    mass = model.body_mass[1]
    rng = np.random.default_rng(0)
    n = 600  # samples are staged and picked out in bulk: cross stage boundaries and regrow
    forces = rng.normal(scale=50.0, size=(n, 3))
    rec = MujocoRecorder(model, data, {"segments": {"head": {"body": "ball"}}}, capacity=3)
    q0 = data.qpos[3:7].copy()
    for i, f in enumerate(forces):
        data.xfrc_applied[1, :3] = f
        rec.step()
        if i == 300:  # reading part-way through a stage changes nothing
            assert len(rec.arrays().time) == 301
    out = rec.arrays()
    dt = model.opt.timestep
    np.testing.assert_allclose(out.time, dt * np.arange(n), rtol=0, atol=1e-12)
    np.testing.assert_allclose(out.bodies["ball"]["acceleration"], forces / mass, rtol=0, atol=1e-9)
    angle = np.linalg.norm(omega_local) * out.time
    axis = omega_local / np.linalg.norm(omega_local)
    exp_local = np.column_stack([np.cos(angle / 2), np.sin(angle / 2)[:, None] * axis])
    want = np.empty((n, 4))
    for i, e in enumerate(exp_local):
        mujoco.mju_mulQuat(want[i], q0, e)
    np.testing.assert_allclose(out.bodies["ball"]["orientation"], want, atol=1e-9)
    omega_world = quat_to_mat(want) @ omega_local
    np.testing.assert_allclose(out.bodies["ball"]["angular_velocity"], omega_world, atol=1e-9)


def test_pendulum_acceleration_agrees_with_its_orientation_and_velocity():
    """Closed form of a rigid pendulum, evaluated at each sample's own angle and rate.

    The bob's com is at distance L below a hinge about y; theta comes from the
    recorded quaternion and theta-dot from the recorded angular velocity, and
    theta-ddot = -m g L sin(theta) / (Ic + m L^2).
    """
    L, m, Ic = 0.6, 2.0, 0.05
    model, data = compile_(SINGLE_PENDULUM_XML.format(L=L, m=m, Ic=Ic))
    data.qpos[0] = 1.3
    data.qvel[0] = 2.0
    rec = MujocoRecorder(model, data, {"segments": {"head": {"body": "bob"}}})
    rec.step(400)
    out = rec.arrays().bodies["bob"]
    q, w = out["orientation"], out["angular_velocity"]
    np.testing.assert_allclose(q[:, [1, 3]], 0.0, atol=1e-12)
    theta = 2 * np.arctan2(q[:, 2], q[:, 0])
    thetadot = w[:, 1]
    thetaddot = -m * G * L * np.sin(theta) / (Ic + m * L**2)
    kinematic = np.column_stack([
        -L * (np.cos(theta) * thetaddot - np.sin(theta) * thetadot**2),
        np.zeros_like(theta),
        L * (np.sin(theta) * thetaddot + np.cos(theta) * thetadot**2),
    ])
    np.testing.assert_allclose(out["acceleration"], kinematic + [0, 0, G], rtol=0, atol=1e-9)


def test_acceleration_matches_finite_difference_of_com_velocity():
    """a_proper - g is the rate of change of the com velocity (a loose check; the
    spinning-ball and pendulum tests above pin the step alignment exactly)."""
    model, data = compile_(PENDULUM_XML)
    data.qpos[4] = 1.0
    data.qvel[:] = [0.5, 1.0, 0.0, 2.0]
    rec = MujocoRecorder(model, data, {"segments": {"foot_l": {"body": "lower"}}})
    body = model.body("lower").id
    vel, v6 = [], np.zeros(6)
    for _ in range(300):
        rec.record()  # also brings data's derived quantities to the current state
        mujoco.mj_objectVelocity(model, data, mujoco.mjtObj.mjOBJ_BODY, body, v6, 0)
        vel.append(v6[3:].copy())
        mujoco.mj_step(model, data)
    vel = np.array(vel)
    acc = rec.arrays().bodies["lower"]["acceleration"]
    dt = model.opt.timestep
    # semi-implicit Euler: v_{k+1} = v_k + dt * a_k, up to the O(dt) change of the
    # Jacobian over the step
    fd = (vel[1:] - vel[:-1]) / dt + [0, 0, G]
    scale = np.abs(acc).max()
    np.testing.assert_allclose(acc[:-1], fd, rtol=0, atol=1e-2 * scale)


def test_recording_twice_at_one_time_is_refused_and_clear_restarts():
    model, data = compile_(BOX_XML.format(z=5.0))
    rec = MujocoRecorder(model, data, BOX_SCHEMA)
    rec.record()
    with pytest.raises(InjuryError, match="time must increase"):
        rec.record()
    rec.clear()
    rec.record()
    assert len(rec) == 1


# -- schema handling ---------------------------------------------------------------------


def test_schema_errors_are_all_reported():
    model, data = compile_(HANGING_XML)
    schema = {
        "segments": {"head": {"body": "nope"}, "elbow": {"body": "a"}, "chest": {"body": "c"}},
        "joints": {"ankle_l": {}, "neck": {"child_body": "a"}},
    }
    with pytest.raises(SchemaError) as err:
        MujocoRecorder(model, data, schema)
    text = str(err.value)
    assert "segments.head.body: no body 'nope'" in text
    assert "segments.elbow: unknown segment role" in text
    assert "joints.ankle_l.parent_body: not given and segment lower_leg_l is not mapped" in text
    assert "joints.neck: body 'a' is not below 'c'" in text


def test_schema_from_path_and_text(tmp_path):
    text = "segments:\n  head: {body: box}\n"
    path = tmp_path / "s.yaml"
    path.write_text(text)
    schema, problems = load_recorder_schema(path)
    assert (schema.segments["head"].body, schema.text, problems) == ("box", text, [])
    assert load_recorder_schema(str(path))[0].text == text
    assert load_recorder_schema(text)[0].segments["head"].body == "box"
    with pytest.raises(SchemaError, match="no bundled schema or file of that name"):
        load_recorder_schema("missing.yaml")


def test_missing_mujoco_gives_install_hint(monkeypatch):
    monkeypatch.setitem(sys.modules, "mujoco", None)
    with pytest.raises(MissingDependencyError, match=r"pip install 'injurycli\[mujoco\]'"):
        MujocoRecorder(None, None, {})


# -- HDF5 --------------------------------------------------------------------------------------


@pytest.mark.parametrize("dtype,compression", [("float32", "gzip"), ("float64", None)])
def test_saved_log_has_canonical_layout(tmp_path, dtype, compression):
    model, data = compile_(HANGING_XML)
    data.qpos[0] = 0.3
    rec = MujocoRecorder(model, data, HANGING_SCHEMA)
    rec.step(50)
    path = tmp_path / "log.h5"
    rec.save(path, dtype=dtype, compression=compression)
    out = rec.arrays()
    with h5py.File(path, "r") as f:
        assert f["time"].dtype == np.float64 and f["time"].shape == (50,)
        assert np.all(np.diff(f["time"][:]) > 0)
        assert set(f["bodies"]) == {"a", "b", "c"}
        assert set(f["joints"]) == {"ankle", "neck"}
        for body, mass in (("a", 1.0), ("b", 2.0), ("c", 3.0)):
            group = f["bodies"][body]
            assert group.attrs["mass"] == pytest.approx(mass)
            for chan, width in (("acceleration", 3), ("orientation", 4), ("angular_velocity", 3)):
                ds = group[chan]
                assert ds.shape == (50, width) and ds.dtype == np.dtype(dtype)
                assert ds.compression == compression
                np.testing.assert_allclose(ds[:], out.bodies[body][chan], rtol=1e-6, atol=1e-5)
        for joint in ("ankle", "neck"):
            for chan in ("force_on_parent", "force_on_child", "moment_on_parent", "moment_on_child"):
                ds = f["joints"][joint][chan]
                assert ds.shape == (50, 3) and ds.dtype == np.dtype(dtype)
                np.testing.assert_allclose(ds[:], out.joints[joint][chan], rtol=1e-6, atol=1e-4)
        attrs = f.attrs
        assert yaml.safe_load(attrs["schema"]) == HANGING_SCHEMA
        assert attrs["engine"] == "mujoco"
        assert attrs["engine_version"] == mujoco.__version__
        assert attrs["timestep"] == model.opt.timestep
        assert attrs["integrator"] == "euler"
        np.testing.assert_array_equal(attrs["gravity"], [0, 0, -G])
        assert attrs["geom_solref"].shape[1] == 2 and attrs["geom_solimp"].shape[1] == 5
        assert attrs["o_solref"].shape == (2,)


def test_saved_log_follows_the_schema_units_order_and_kind(tmp_path):
    """Kinematic acceleration in g, xyzw quaternions, kN, ms: a free fall reads -1 g."""
    model, data = compile_(BOX_XML.format(z=5.0))
    schema = (
        "segments: {head: {body: box}}\n"
        "units: {time: ms, acceleration: g, force: kN, mass: g}\n"
        "acceleration: kinematic\n"
        f"gravity: [0, 0, {-G / 9.80665!r}]\n"  # in the schema's unit, g
        "quaternion: xyzw\n"
        "channels: {acceleration: 'bodies/{body}/linacc'}\n"
    )
    rec = MujocoRecorder(model, data, schema)
    rec.step(10)
    path = tmp_path / "log.h5"
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # the schema's gravity is the model's: no warning
        rec.save(path)
    with h5py.File(path, "r") as f:
        np.testing.assert_allclose(f["time"][:], np.arange(10) * 2.0)  # ms
        np.testing.assert_allclose(f["bodies/box/linacc"][:], np.tile([0, 0, -G / 9.80665], (10, 1)), atol=1e-9)
        np.testing.assert_allclose(f["bodies/box/orientation"][:], np.tile([0, 0, 0, 1], (10, 1)))
        assert f["bodies/box"].attrs["mass"] == pytest.approx(2000.0)
        assert f.attrs["schema"] == schema


def test_save_refuses_empty_recording_and_bad_options(tmp_path):
    model, data = compile_(BOX_XML.format(z=5.0))
    rec = MujocoRecorder(model, data, BOX_SCHEMA)
    with pytest.raises(InjuryError, match="nothing recorded"):
        rec.save(tmp_path / "x.h5")
    rec.step()
    with pytest.raises(InjuryError, match="dtype"):
        rec.save(tmp_path / "x.h5", dtype="int32")
    with pytest.raises(InjuryError, match="compression"):
        rec.save(tmp_path / "x.h5", compression="lzf")


# -- the CMU humanoid --------------------------------------------------------------------


@pytest.fixture(scope="module")
def cmu():
    from injurycli.engines.models import load_cmu_humanoid

    return load_cmu_humanoid()


@pytest.fixture(scope="module")
def cmu_schema():
    return yaml.safe_load((SCHEMAS / "cmu-humanoid.yaml").read_text())


def body_id(model, name):
    i = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, name)
    assert i >= 0, name
    return i


def test_cmu_schema_maps_every_role(cmu_schema):
    from injurycli.core.inputs import JOINT_ROLES, SEGMENT_ROLES

    assert set(cmu_schema["segments"]) == set(SEGMENT_ROLES)
    assert set(cmu_schema["joints"]) == set(JOINT_ROLES)


def test_cmu_schema_masses_and_axes_are_the_models(cmu, cmu_schema):
    for role, entry in cmu_schema["segments"].items():
        assert entry["mass"] == pytest.approx(cmu.body_mass[body_id(cmu, entry["body"])], rel=1e-12), role
    children = {"lfemur": "ltibia", "rfemur": "rtibia", "ltibia": "lfoot", "rtibia": "rfoot"}
    for role in ("upper_leg_l", "upper_leg_r", "lower_leg_l", "lower_leg_r"):
        entry = cmu_schema["segments"][role]
        child = body_id(cmu, children[entry["body"]])
        assert cmu.body_parentid[child] == body_id(cmu, entry["body"])
        offset = cmu.body_pos[child]
        np.testing.assert_allclose(entry["long_axis"], offset / np.linalg.norm(offset), atol=1e-12)
    # neck: from the neck's base (lowerneck origin) to the head's origin, head frame
    data = mujoco.MjData(cmu)
    mujoco.mj_kinematics(cmu, data)
    head, base = body_id(cmu, "head"), body_id(cmu, "lowerneck")
    local = data.xmat[head].reshape(3, 3).T @ (data.xpos[head] - data.xpos[base])
    neck = cmu_schema["joints"]["neck"]
    np.testing.assert_allclose(neck["axis"], local / np.linalg.norm(local), atol=1e-12)
    assert neck["axis_frame"] == "child"
    assert local[1] > 0.99 * np.linalg.norm(local)  # along the head's +Y, away from the chest
    # forward: where the toes point (foot to toes, level), in the head frame
    toes = data.xpos[body_id(cmu, "ltoes")] - data.xpos[body_id(cmu, "lfoot")]
    toes[2] = 0.0
    toes = data.xmat[head].reshape(3, 3).T @ (toes / np.linalg.norm(toes))
    forward = np.asarray(neck["forward"])
    assert np.linalg.norm(forward) == pytest.approx(1.0, abs=1e-12)
    assert forward @ toes > 0.99  # the feet toe out by about 4 degrees
    assert abs(forward @ (data.xmat[head].reshape(3, 3).T @ [0.0, 0.0, 1.0])) < 1e-12  # level
    assert cmu_schema["gravity"] == pytest.approx(list(cmu.opt.gravity))


def test_cmu_schema_file_is_what_the_generator_writes(cmu):
    from injurycli.engines.cmu_schema import build, to_yaml

    assert (SCHEMAS / "cmu-humanoid.yaml").read_text() == to_yaml(build(cmu))


def test_cmu_joint_forces_obey_newton_across_body_chains(cmu):
    """Head, hand: the joint force equals the mass-weighted proper acceleration of
    everything it carries (no contact on those bodies in the first steps)."""
    data = mujoco.MjData(cmu)
    rec = MujocoRecorder(cmu, data, SCHEMAS / "cmu-humanoid.yaml")
    assert rec.joint_chains["neck"].chain == ("thorax", "lowerneck", "upperneck", "head")
    assert rec.joint_chains["wrist_l"].chain == ("lradius", "lwrist", "lhand")
    assert rec.joint_chains["ankle_r"].chain == ("rtibia", "rfoot")

    def momentum_rate(names):
        total, a6 = np.zeros(3), np.zeros(6)
        for name in names:
            i = body_id(cmu, name)
            mujoco.mj_objectAcceleration(cmu, data, mujoco.mjtObj.mjOBJ_BODY, i, a6, 0)
            total += cmu.body_mass[i] * a6[3:]
        return total

    data.qvel[6:] = np.random.default_rng(1).normal(scale=2.0, size=cmu.nv - 6)
    expected = {"neck_child": [], "neck_parent": [], "wrist_child": [], "wrist_parent": []}
    for _ in range(30):
        data.ctrl[:] = 0.5 * np.sin(np.arange(cmu.nu) + 10 * data.time)
        rec.record()
        expected["neck_child"].append(momentum_rate(["head"]))
        expected["neck_parent"].append(-momentum_rate(["lowerneck", "upperneck", "head"]))
        expected["wrist_child"].append(momentum_rate(["lhand", "lfingers", "lthumb"]))
        expected["wrist_parent"].append(-momentum_rate(["lwrist", "lhand", "lfingers", "lthumb"]))
        mujoco.mj_step(cmu, data)
    out = rec.arrays()
    neck, wrist = out.joints["neck"], out.joints["lwrist"]
    for got, key in (
        (neck["force_on_child"], "neck_child"), (neck["force_on_parent"], "neck_parent"),
        (wrist["force_on_child"], "wrist_child"), (wrist["force_on_parent"], "wrist_parent"),
    ):
        want = np.array(expected[key])
        np.testing.assert_allclose(got, want, rtol=1e-6, atol=1e-6 * np.abs(want).max())
    np.testing.assert_array_equal(out.joints["lankle"]["force_on_parent"], -out.joints["lankle"]["force_on_child"])

    time, segments, joints = rec.inputs()
    assert len(time) == 30 and set(segments) == set(rec.segment_bodies)
    assert segments["upper_leg_l"].mass == pytest.approx(cmu.body_mass[body_id(cmu, "lfemur")])
    assert joints["neck"].axis == pytest.approx(yaml.safe_load((SCHEMAS / "cmu-humanoid.yaml").read_text())["joints"]["neck"]["axis"])


def test_cmu_recording_scores_all_seventeen_measures(cmu):
    from injurycli import score_arrays

    data = mujoco.MjData(cmu)
    rec = MujocoRecorder(cmu, data, SCHEMAS / "cmu-humanoid.yaml")
    rec.step(150)  # 0.3 s of falling onto the floor
    time, segments, joints = rec.inputs()
    report = score_arrays(time, segments, joints)
    values = report.available()
    assert list(values) == list(catalogue.ids()), report.to_dict()  # every measure available
    assert all(np.isfinite(v) and v >= 0 for v in values.values())
    assert not [w for w in report.warnings if "assumed" in w]  # both joint sides were logged


def test_importing_the_recorder_loads_neither_mujoco_nor_h5py():
    import subprocess

    code = (
        "import sys, injurycli.engines.mujoco, injurycli.engines.cmu_schema, injurycli.engines.models; "
        "bad = [m for m in ('mujoco', 'h5py') if m in sys.modules]; "
        "print(','.join(bad)); sys.exit(1 if bad else 0)"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert out.returncode == 0, f"pulled in {out.stdout.strip()} {out.stderr}"


def test_recorder_takes_a_bundled_schema_by_name(cmu, tmp_path):
    rec = MujocoRecorder(cmu, mujoco.MjData(cmu), "cmu-humanoid")
    assert rec.schema.name == "cmu-humanoid"
    assert rec.joint_chains["neck"].chain == ("thorax", "lowerneck", "upperneck", "head")
    rec.step(3)
    rec.save(tmp_path / "log.h5")
    with h5py.File(tmp_path / "log.h5", "r") as f:
        assert f.attrs["schema"] == (SCHEMAS / "cmu-humanoid.yaml").read_text()


def test_schema_problems_name_the_file_and_key_path(tmp_path):
    """The schema's own problems (validation) and the model's, in one error."""
    model, data = compile_(BOX_XML.format(z=1.0))
    path = tmp_path / "box.yaml"
    path.write_text("segments:\n  head: {body: box, mass: -2}\n  chest: {body: lid}\nunits: {force: kn}\n")
    with pytest.raises(SchemaError) as err:
        MujocoRecorder(model, data, path)
    assert err.value.problems == [
        f"{path}: segments.head.mass: must be > 0, found -2",
        f"{path}: units.force: must be one of N, kN, lbf, found 'kn' (did you mean 'kN'?)",
        f"{path}: segments.chest.body: no body 'lid' in the MuJoCo model",
    ]
    with pytest.raises(SchemaError, match=r"^<schema mapping>: joints\.neck\.axis_frame: must be one of"):
        MujocoRecorder(model, data, {"segments": {"head": {"body": "box"}, "chest": {"body": "box"}},
                                     "joints": {"neck": {"joint": "n", "axis_frame": "up"}}})


def test_cmu_schema_command_writes_the_bundled_file(tmp_path, monkeypatch):
    from click.testing import CliRunner

    from injurycli.cli import main

    runner = CliRunner()
    monkeypatch.chdir(tmp_path)
    helped = runner.invoke(main, ["schema", "cmu", "--help"])
    assert helped.exit_code == 0 and "-o, --output FILE" in helped.stdout and "--model FILE" in helped.stdout
    assert list(tmp_path.iterdir()) == []   # --help writes nothing (no file named --help)
    bundled = (SCHEMAS / "cmu-humanoid.yaml").read_text()
    written = runner.invoke(main, ["schema", "cmu", "-o", "out.yaml"])
    assert written.exit_code == 0 and written.stdout == "" and (tmp_path / "out.yaml").read_text() == bundled
    assert runner.invoke(main, ["schema", "cmu"]).stdout == bundled
    (tmp_path / "box.xml").write_text(BOX_XML.format(z=1))
    other = runner.invoke(main, ["schema", "cmu", "--model", "box.xml"])
    assert other.exit_code == 2
    assert other.stderr.strip() == "injury-score: no body 'head' in the model (not the CMU humanoid)"
    (tmp_path / "bad.xml").write_text("<mujoco><nonsense/></mujoco>")
    broken = runner.invoke(main, ["schema", "cmu", "--model", "bad.xml"])
    assert broken.exit_code == 2 and broken.stderr.startswith("injury-score: bad.xml: not a MuJoCo model: ")
    assert len(broken.stderr.splitlines()) == 1


# -- joint moments ------------------------------------------------------------------------

# b is welded to the world; c hangs on a hinge about x whose anchor is 0.1 m from c's
# origin; d is welded to c. Every centre of mass lies on the x axis through the anchors,
# so gravity's moments are about y, which the hinge holds: the chain stays at rest.
OFFSET_XML = """
<mujoco>
  <option gravity="0 0 -9.81"/>
  <worldbody>
    <body name="b" pos="0 0 1">
      <inertial pos="0 0 0" mass="1" diaginertia="0.01 0.01 0.01"/>
      <body name="c" pos="0 0 0">
        <joint type="hinge" axis="1 0 0" pos="0.1 0 0"/>
        <inertial pos="0.4 0 0" mass="2" diaginertia="0.01 0.01 0.01"/>
        <body name="d" pos="0.5 0 0">
          <inertial pos="0.2 0 0" mass="3" diaginertia="0.01 0.01 0.01"/>
        </body>
      </body>
    </body>
  </worldbody>
</mujoco>
"""


def test_static_moments_about_the_joint_anchor_balance_the_weight_beyond_it():
    """Moments about each joint's anchor, by hand: the parent holds the weight's moment
    sum m_i g (x_i - p) about the anchor p; for the neck role (b -> c -> d) both moments
    are about d's anchor (its origin: d has no joint)."""
    model, data = compile_(OFFSET_XML)
    schema = {"segments": {"lower_leg_l": {"body": "b"}, "foot_l": {"body": "c"},
                           "chest": {"body": "b"}, "head": {"body": "d"}},
              "joints": {"ankle_l": {"joint": "ankle"}, "neck": {"joint": "neck"}}}
    rec = MujocoRecorder(model, data, schema)
    rec.step(3)
    joints = rec.arrays().joints
    y = np.array([0.0, 1.0, 0.0])
    # ankle, anchor x = 0.1: c (2 kg at x 0.4) and d (3 kg at x 0.7)
    ankle = (2 * 0.3 + 3 * 0.6) * G * y
    np.testing.assert_allclose(joints["ankle"]["moment_on_child"], np.tile(-ankle, (3, 1)), atol=1e-9)
    np.testing.assert_allclose(joints["ankle"]["moment_on_parent"], np.tile(ankle, (3, 1)), atol=1e-9)
    # neck, anchor x = 0.5: d alone on the child; c (x 0.4) and d (x 0.7) pull on b
    np.testing.assert_allclose(joints["neck"]["moment_on_child"], np.tile(-3 * 0.2 * G * y, (3, 1)), atol=1e-9)
    np.testing.assert_allclose(joints["neck"]["moment_on_parent"],
                               np.tile((2 * -0.1 + 3 * 0.2) * G * y, (3, 1)), atol=1e-9)
    np.testing.assert_allclose(joints["neck"]["force_on_parent"], np.tile([0, 0, -5 * G], (3, 1)), atol=1e-9)


def test_cmu_neck_knee_and_ankle_moments_match_torque_sensors_through_a_fall():
    """MuJoCo's own torque sensors at sites on the joints' anchors (the head's, the
    tibia's and the foot's joint centres, and the lower neck's for the neck's parent side),
    through a fall onto the floor: the recorder's moments, rotated into the world frame,
    are theirs. The sensor on the lower neck reads about its own anchor: moved to the
    head's, as the recorder reports a chain's parent side, by (p_lowerneck - p_head) x f."""
    from injurycli.engines.models import CMU_HUMANOID_XML

    spec = mujoco.MjSpec.from_file(str(CMU_HUMANOID_XML))
    sensed = {"head": "neck", "ltibia": "lknee", "lfoot": "lankle", "rtibia": "rknee", "lowerneck": None}
    for body in sensed:
        spec.body(body).add_site(name=f"{body}_anchor", pos=[0, 0, 0], euler=[0.3, -0.5, 0.7])
        spec.add_sensor(name=f"t_{body}", type=mujoco.mjtSensor.mjSENS_TORQUE,
                        objtype=mujoco.mjtObj.mjOBJ_SITE, objname=f"{body}_anchor")
        spec.add_sensor(name=f"f_{body}", type=mujoco.mjtSensor.mjSENS_FORCE,
                        objtype=mujoco.mjtObj.mjOBJ_SITE, objname=f"{body}_anchor")
    model = spec.compile()
    data = mujoco.MjData(model)
    data.qvel[:3] = [1.0, 0.0, -2.0]
    data.qvel[6:] = np.random.default_rng(2).normal(scale=1.0, size=model.nv - 6)
    rec = MujocoRecorder(model, data, SCHEMAS / "cmu-humanoid.yaml")
    want = {body: [] for body in sensed}
    lowerneck_force, anchors = [], []
    for _ in range(400):  # 0.8 s: lands and tumbles
        data.ctrl[:] = 0.3 * np.sin(np.arange(model.nu) + 7 * data.time)
        rec.step()  # mj_step's sensors read the state before integrating: this sample's
        for body in sensed:
            want[body].append(sensor_world(model, data, f"t_{body}"))
        lowerneck_force.append(sensor_world(model, data, "f_lowerneck"))
        anchors.append(data.site_xpos[model.site("lowerneck_anchor").id] - data.site_xpos[model.site("head_anchor").id])
    joints = rec.arrays().joints
    assert np.linalg.norm(want["lfoot"], axis=1).max() > 20.0  # the fall loaded the legs
    for body, joint in sensed.items():
        if joint is None:
            continue
        expected = np.array(want[body])
        np.testing.assert_allclose(joints[joint]["moment_on_child"], expected, rtol=1e-6,
                                   atol=1e-6 * np.abs(expected).max(), err_msg=joint)
    parent_side = -(np.array(want["lowerneck"]) + np.cross(np.array(anchors), np.array(lowerneck_force)))
    np.testing.assert_allclose(joints["neck"]["moment_on_parent"], parent_side, rtol=1e-6,
                               atol=1e-6 * np.abs(parent_side).max())


def test_saved_moments_follow_the_schema_units_and_columns(tmp_path):
    model, data = compile_(OFFSET_XML)
    schema = ("segments: {lower_leg_l: {body: b}, foot_l: {body: c}}\n"
              "units: {moment: N*mm, force: kN}\n"
              "joints: {ankle_l: {joint: ankle, columns: {moment_on_child: [mx, my, mz]}}}\n")
    rec = MujocoRecorder(model, data, schema)
    rec.step(2)
    rec.save(tmp_path / "log.h5")
    held = (2 * 0.3 + 3 * 0.6) * G  # N*m about the hinge's anchor, as in the static test
    with h5py.File(tmp_path / "log.h5", "r") as f:
        np.testing.assert_allclose(f["my"][:], [-1000 * held] * 2, rtol=1e-12)
        np.testing.assert_allclose(f["joints/ankle/moment_on_parent"][:, 1], [1000 * held] * 2, rtol=1e-12)
        np.testing.assert_allclose(f["joints/ankle/force_on_child"][:, 2], [5 * G / 1000] * 2, rtol=1e-12)
        assert "moment_on_child" not in f["joints/ankle"]


def test_moments_of_a_joint_in_another_tree_than_its_segments():
    """The joint's own tree root is then read for it (not the segments')."""
    xml = OFFSET_XML.replace("  </worldbody>", '    <body name="e" pos="3 0 1"><freejoint/>'
                             '<inertial pos="0 0 0" mass="1" diaginertia="0.01 0.01 0.01"/></body>\n'
                             "  </worldbody>")
    model, data = compile_(xml)
    model.opt.gravity[:] = [0, 0, -G]
    schema = {"segments": {"lower_leg_l": {"body": "e"}, "foot_l": {"body": "e"}},
              "joints": {"ankle_l": {"joint": "ankle", "parent_body": "b", "child_body": "c"}}}
    rec = MujocoRecorder(model, data, schema)
    assert rec._jcom_cols is None  # the joint root is kept on its own
    rec.step(2)
    held = (2 * 0.3 + 3 * 0.6) * G
    np.testing.assert_allclose(rec.arrays().joints["ankle"]["moment_on_child"], [[0, -held, 0]] * 2, atol=1e-9)
