"""The artefact guard (--guard): a peak held up by one or two samples is noted and warned
of; a physical pulse is not. Checked on hand-made signals and on a PyBullet box dropped on rigid
and on compliant contacts."""

from __future__ import annotations

import tempfile
from pathlib import Path

import numpy as np
import pytest

from injurycli import score_arrays
from injurycli.core.guard import peak_support
from logmaker import G


def test_support_by_hand():
    t = np.arange(201) * 1e-4
    # a triangle 0 -> 10 -> 0 over samples 90..110: weights v_i * dt; half of 100 units
    v = np.zeros(201)
    v[90:111] = 10 - np.abs(np.arange(-10, 11))
    samples, held, share = peak_support(t, v, t[85], t[115])
    assert samples == 31
    assert share == pytest.approx(10 / 100)                       # the apex carries 10 of 100
    assert held == 6                                               # 10 + 9 + 9 + 8 + 8 = 44 < 50 <= 51


def head(v_g: np.ndarray) -> dict:
    a = np.zeros((v_g.size, 3))
    a[:, 2] = v_g * G
    return {"head": {"acceleration": a}, "chest": {"acceleration": a}}


def test_a_one_sample_spike_is_warned_of_and_a_half_sine_is_not():
    t = np.arange(1001) * 1e-4
    spike = np.zeros(1001)
    spike[500] = 300.0
    default = score_arrays(t, head(spike))  # on by default: the artefact's note and warning only
    assert [w.split(":")[0] for w in default.warnings] == ["D_H", "D_C"]
    assert [n.code for n in default.measures["D_H"].remarks] == ["peak-artefact"]
    off = score_arrays(t, head(spike), guard=False)
    assert off.warnings == [] and off.measures["D_H"].remarks == []
    assert off.measures["D_H"].value == default.measures["D_H"].value  # values unchanged
    r = score_arrays(t, head(spike), guard=True)
    assert any(n.startswith("peak held up by 1 of its") for n in r.measures["D_H"].notes)
    assert any(w.startswith("D_H: peak held up by 1") and "rigid contact or a coarse step" in w for w in r.warnings)
    smooth = np.zeros(1001)
    smooth[400:501] = 80 * np.sin(np.pi * np.arange(101) / 100)
    r = score_arrays(t, head(smooth), guard=True)
    assert r.warnings == []
    # HIC's best window for a half-sine is 0.670 T long: 6.8 ms, 69 samples at 10 kHz
    assert r.measures["D_H"].notes == ["peak window holds 69 samples; 29 carry half of it, the largest 2%"]
    t3 = np.arange(334) * 3e-4  # the paper's 0.3 ms step is below 10 x CFC 1000
    r = score_arrays(t3, head(np.full(334, 20.0)), guard=True)
    assert "sampled at 3333.33 Hz, below the 10000 Hz (10 x CFC 1000) SAE J211-1 asks for" in r.measures["D_H"].notes


BOX_URDF = """<?xml version="1.0"?>
<robot name="box"><link name="box">
  <inertial><mass value="5"/><inertia ixx="0.0333" iyy="0.0333" izz="0.0333" ixy="0" ixz="0" iyz="0"/></inertial>
  <collision><geometry><box size="0.2 0.2 0.2"/></geometry></collision>
</link></robot>
"""


def box_drop(contact: dict, dt: float = 1 / 4000, duration: float = 0.6):
    p = pytest.importorskip("pybullet")
    import pybullet_data

    from injurycli.engines.pybullet import PyBulletRecorder

    cid = p.connect(p.DIRECT)
    try:
        p.setAdditionalSearchPath(pybullet_data.getDataPath(), physicsClientId=cid)
        p.setGravity(0, 0, -9.80665, physicsClientId=cid)
        p.setTimeStep(dt, physicsClientId=cid)
        p.loadURDF("plane.urdf", physicsClientId=cid)
        with tempfile.TemporaryDirectory() as tmp:
            path = Path(tmp) / "box.urdf"
            path.write_text(BOX_URDF)
            body = p.loadURDF(str(path), [0, 0, 1.1], physicsClientId=cid)
        p.changeDynamics(body, -1, linearDamping=0, angularDamping=0, **contact, physicsClientId=cid)
        rec = PyBulletRecorder(body, {"name": "box", "segments": {"head": {"body": "box"}}}, client=cid)
        rec.step(int(round(duration / dt)))
        data = rec.arrays()
    finally:
        p.disconnect(cid)
    a = data.bodies["box"]["acceleration"]
    return score_arrays(data.time, {"head": {"acceleration": a}, "chest": {"acceleration": a}}, guard=True)


def test_pybullet_rigid_contact_fires_and_compliant_stays_quiet():
    rigid = box_drop({})
    compliant = box_drop({"contactStiffness": 3e4, "contactDamping": 1e2})
    for mid in ("D_H", "D_C"):
        assert any(n.startswith("peak held up by 1 of") for n in rigid.measures[mid].notes), mid
        assert not any("held up" in n for n in compliant.measures[mid].notes), (mid, compliant.measures[mid].notes)
    assert rigid.measures["D_H"].peak > 20 * compliant.measures["D_H"].peak  # the artefact: 12,000 vs 200


def test_cli_guard(run, tmp_path):
    from logmaker import write_h5

    t = np.arange(1001) * 1e-4
    a = np.zeros((1001, 3))
    a[500, 2] = 300 * G
    log = write_h5(tmp_path / "spike.h5", {"time": t, "bodies": {"head": {"acceleration": a}}, "joints": {}})
    quiet = run("--schema", "canonical", "--no-guard", log)
    assert "held up" not in quiet.stderr + quiet.stdout
    default = run("--schema", "canonical", log)
    assert "D_H: peak held up by 1 of its" in default.stderr
    assert "peak window holds" not in default.stdout  # the support notes need --guard
    assert "note: D_H: peak held up by 1 of its" in default.stdout
    assert default.exit_code == quiet.exit_code == 0
    loud = run("--schema", "canonical", "--guard", log)
    assert loud.exit_code == 0
    assert "warning: " in loud.stderr and "D_H: peak held up by 1 of its" in loud.stderr
    assert "note: D_H: peak window holds" in loud.stdout


def guard_engines():
    """bench/guard_engines.py, the script behind the humanoid figures of docs/artefacts.md."""
    import importlib.util

    path = Path(__file__).resolve().parents[1] / "bench" / "guard_engines.py"
    spec = importlib.util.spec_from_file_location("guard_engines", path)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def warned(report) -> set[str]:
    return {w.split(":")[0] for w in report.warnings if "held up" in w}


def test_mujoco_humanoid_stiff_contact_fires_and_the_models_stays_quiet():
    pytest.importorskip("mujoco")
    script = guard_engines()
    stiff = script.mujoco_fall(0.0006, duration=0.8)  # the stiffest solref MuJoCo takes at 0.3 ms
    default = script.mujoco_fall(None, duration=0.8)  # the model's (0.015 s, 1)
    assert {"D_H", "D_C"} <= warned(stiff)
    assert script.support(stiff, "D_H")[2] == 1  # one sample carries the head's HIC
    assert warned(default) == set()
    assert stiff.measures["D_H"].peak > 50 * default.measures["D_H"].peak


def test_pybullet_humanoid_rigid_fires_and_compliant_stays_quiet():
    pytest.importorskip("pybullet")
    script = guard_engines()
    rigid = script.pybullet_fall(1 / 4000, {}, duration=0.6)
    compliant = script.pybullet_fall(1 / 4000, script.COMPLIANT, duration=0.6, free_limits=True)
    assert {"D_H", "D_C"} <= warned(rigid)
    assert warned(compliant) == set(), compliant.warnings
    assert rigid.measures["D_H"].peak > 20 * compliant.measures["D_H"].peak
