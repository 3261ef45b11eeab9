"""Recorders live: the cheaper MuJoCo step reads what mj_step computed; samples feed a monitor."""

from __future__ import annotations

import re

import numpy as np
import pytest

mujoco = pytest.importorskip("mujoco")

from injurycli import score_arrays  # noqa: E402
from injurycli.engines.models import load_cmu_humanoid  # noqa: E402
from injurycli.engines.mujoco import MujocoRecorder  # noqa: E402
from test_recorder_mujoco import PENDULUM_XML, compare_with_sensors  # noqa: E402

CMU = "cmu-humanoid"


def reference(model, setup, steps):
    """The recorder's own forward pass per sample (record, then mj_step): the earlier way."""
    data = mujoco.MjData(model)
    setup(data)
    rec = MujocoRecorder(model, data, CMU)
    for _ in range(steps):
        rec.record()
        mujoco.mj_step(model, data)
    return rec.arrays(), data


def falling(data):
    data.qpos[2] += 0.3
    data.qvel[:6] = [0.4, -0.2, -1.0, 2.0, -1.0, 0.5]


@pytest.mark.parametrize("sensors", [True, False])
def test_the_step_reads_the_same_samples_as_a_forward_pass_of_its_own(sensors):
    # The CMU humanoid has acceleration sensors (mj_step fills cacc itself);
    # without them the recorder runs mj_rnePostConstraint on the velocities of t.
    spec = mujoco.MjSpec.from_file(str(__import__("injurycli.engines.models", fromlist=["x"]).CMU_HUMANOID_XML))
    if not sensors:
        for s in list(spec.sensors):
            spec.delete(s)
    model = spec.compile()
    want, ref_data = reference(model, falling, 400)
    data = mujoco.MjData(model)
    falling(data)
    rec = MujocoRecorder(model, data, CMU)
    rec.step(400)
    got = rec.arrays()
    np.testing.assert_array_equal(data.qpos, ref_data.qpos)  # the motion is mj_step's alone
    np.testing.assert_array_equal(got.time, want.time)
    peak = max(np.abs(b["acceleration"]).max() for b in want.bodies.values())
    assert peak > 50 * 9.81  # the fall hit the floor within the run
    for body in want.bodies:
        for k in ("acceleration", "orientation", "angular_velocity"):
            np.testing.assert_allclose(got.bodies[body][k], want.bodies[body][k], rtol=1e-9,
                                       atol=1e-9 * np.abs(want.bodies[body][k]).max())
    for joint in want.joints:
        for k in ("force_on_parent", "force_on_child"):
            np.testing.assert_allclose(got.joints[joint][k], want.joints[joint][k], rtol=1e-9,
                                       atol=1e-9 * np.abs(want.joints[joint][k]).max())


def test_without_sensors_the_step_still_matches_the_sensors_of_a_twin():
    # compare_with_sensors records a model with accelerometers; strip them from the
    # recorded model only (the twin keeps them) by recording a sensor-free copy.
    stripped = re.sub(r"<sensor>.*</sensor>", "", PENDULUM_XML, flags=re.S)
    assert "accelerometer" not in stripped
    model = mujoco.MjModel.from_xml_string(stripped)
    data = mujoco.MjData(model)
    sensed = mujoco.MjModel.from_xml_string(PENDULUM_XML)
    twin = mujoco.MjData(sensed)
    for d in (data, twin):
        d.qpos[:4] = np.array([0.8, 0.5, 0.3, 0.1]) / np.linalg.norm([0.8, 0.5, 0.3, 0.1])
        d.qpos[4] = 1.2
        d.qvel[:] = [1.0, -2.0, 3.0, -4.0]
    rec = MujocoRecorder(model, data, {"segments": {"lower_leg_l": {"body": "upper"},
                                                    "foot_l": {"body": "lower"}},
                                       "joints": {"ankle_l": {"joint": "ankle"}}})
    got = []
    for _ in range(300):
        rec.step()
        mujoco.mj_step(sensed, twin)
        s = sensed.sensor("acc_lower")
        got.append(twin.site_xmat[s.objid[0]].reshape(3, 3) @ twin.sensordata[s.adr[0]:s.adr[0] + 3])
    acc = rec.arrays().bodies["lower"]["acceleration"]
    np.testing.assert_allclose(acc, np.array(got), rtol=1e-6, atol=1e-6 * np.abs(got).max())


def test_damping_is_implicit_in_the_step_not_in_the_logged_acceleration():
    # With joint damping, Euler integrates damping implicitly: the velocity change
    # over a step is not qacc * dt. The log holds the forward pass's (explicit) values.
    xml = PENDULUM_XML.replace("<option timestep=\"0.001\"/>",
                               "<option timestep=\"0.001\"/><default><joint damping=\"2\"/></default>")
    model = mujoco.MjModel.from_xml_string(xml)
    data = mujoco.MjData(model)
    data.qvel[:] = [1.0, -2.0, 3.0, -4.0]
    qacc, dq = [], []
    for _ in range(20):
        v0 = data.qvel.copy()
        mujoco.mj_step(model, data)
        qacc.append(data.qacc.copy())
        dq.append((data.qvel - v0) / model.opt.timestep)
    assert not np.allclose(qacc, dq, rtol=1e-6)  # what the docs of MujocoRecorder.step say
    model.opt.disableflags |= mujoco.mjtDisableBit.mjDSBL_EULERDAMP
    data = mujoco.MjData(model)
    data.qvel[:] = [1.0, -2.0, 3.0, -4.0]
    v0 = data.qvel.copy()
    mujoco.mj_step(model, data)
    np.testing.assert_allclose((data.qvel - v0) / model.opt.timestep, data.qacc, rtol=1e-9, atol=1e-9)


def test_a_monitor_fed_live_equals_scoring_the_recording():
    model = load_cmu_humanoid()
    data = mujoco.MjData(model)
    falling(data)
    rec = MujocoRecorder(model, data, CMU)
    events = []
    monitor = rec.attach(levels=0.05, on_event=events.append)
    rec.step(500)
    time, segments, joints = rec.inputs()
    want = score_arrays(time, segments, joints)
    got = monitor.report()
    for mid, m in want.measures.items():
        assert got.measures[mid].value == pytest.approx(m.value, rel=1e-12), mid
    assert got.aggregates["mean"] == pytest.approx(want.aggregates["mean"], rel=1e-12)
    assert events and all(e.value >= 0.05 for e in events)
    # Without keeping samples nothing accumulates, and the monitor sees the same.
    data2 = mujoco.MjData(model)
    falling(data2)
    lean = MujocoRecorder(model, data2, CMU)
    m2 = lean.attach(keep=False)
    lean.step(500)
    assert len(lean) == 0
    assert m2.report().aggregates == got.aggregates
    lean.clear()
    assert m2.state().samples == 0


def test_pybullet_recorder_feeds_a_monitor_the_same_way():
    p = pytest.importorskip("pybullet")
    import math

    from injurycli.engines.pybullet import PyBulletRecorder, humanoid_schema_path, relax_joints

    scores = []
    for keep in (True, False):
        cid = p.connect(p.DIRECT)
        try:
            import pybullet_data

            p.setAdditionalSearchPath(pybullet_data.getDataPath(), physicsClientId=cid)
            p.setGravity(0, 0, -9.81, physicsClientId=cid)
            p.setTimeStep(1e-3, physicsClientId=cid)
            p.loadURDF("plane.urdf", physicsClientId=cid)
            body = p.loadURDF("humanoid/humanoid.urdf", [0, 0, 1.0],
                              p.getQuaternionFromEuler([math.pi / 2, 0, 0]), globalScaling=0.25,
                              physicsClientId=cid)
            relax_joints(body, cid)
            rec = PyBulletRecorder(body, humanoid_schema_path(), client=cid)
            monitor = rec.attach(keep=keep)
            rec.step(600)
            if keep:
                time, segments, joints = rec.inputs()
                want = score_arrays(time, segments, joints)
                got = monitor.report()
                # The samples written straight into the monitor's arrays are the recording's:
                # a twin fed them through update, sample by sample, ends in the same state.
                twin = rec.new_monitor()
                for i in range(len(time)):
                    twin.update(float(time[i]),
                                {r: {"acceleration": s.acceleration[i], "orientation": s.orientation[i]}
                                 for r, s in segments.items()},
                                {r: {"force_on_parent": j.force_on_parent[i], "force_on_child": j.force_on_child[i]}
                                 for r, j in joints.items()})
                a, b = twin.state(), monitor.state()
                for name in ("value", "peak", "window", "short", "time", "samples"):
                    np.testing.assert_array_equal(getattr(b, name), getattr(a, name))
                for mid, m in want.measures.items():
                    assert m.available == got.measures[mid].available, mid
                    if m.available:
                        assert got.measures[mid].value == pytest.approx(m.value, rel=1e-12), mid
            else:
                assert len(rec) == 0
            scores.append(monitor.report().aggregates)
        finally:
            p.disconnect(cid)
    assert scores[0] == scores[1]
    assert scores[0]["mean"] > 0


def test_the_live_feed_gives_the_monitor_the_recordings_own_values_bit_for_bit():
    # After the first sample the recorder writes each one straight into the monitor's
    # arrays; a twin monitor fed the recording's arrays through update, sample by sample,
    # ends in the same state exactly: after a clear() (which drops the samples and restarts
    # the monitor) and on a second monitor attached later (the first then gets no more).
    model = load_cmu_humanoid()
    data = mujoco.MjData(model)
    falling(data)
    rec = MujocoRecorder(model, data, CMU)
    first = rec.attach()
    rec.step(150)
    rec.clear()
    rec.step(200)
    second = rec.attach()
    rec.step(250)
    rec_all = rec.arrays()
    time, bodies, joints = rec_all.time, rec_all.bodies, rec_all.joints
    segs, jnts = rec.schema.segments, rec.schema.joints
    assert len(time) == 450
    for monitor, rows in ((first, range(200)), (second, range(200, 450))):
        twin = rec.new_monitor()
        for i in rows:
            twin.update(float(time[i]),
                        {r: {k: bodies[s.body][k][i] for k in ("acceleration", "orientation")}
                         for r, s in segs.items()},
                        {r: {k: joints[s.joint][k][i] for k in ("force_on_parent", "force_on_child")}
                         for r, s in jnts.items()})
        a, b = twin.state(), monitor.state()
        assert b.samples == len(rows)
        for name in ("value", "peak", "window", "short", "time"):
            np.testing.assert_array_equal(getattr(b, name), getattr(a, name))
    assert np.nanmax(first.state().value) > 0.05  # the fall gave the monitors something to see
