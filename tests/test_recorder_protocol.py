"""Every registered recorder implements one protocol: same methods, return types, defaults, errors.

Each engine gets a factory below that builds its recorder on a free-falling box (body
``box``, mapped as the pelvis); the same checks run on every one.
"""

from __future__ import annotations

import importlib
import inspect
from pathlib import Path

import h5py
import numpy as np
import pytest

from injurycli import SchemaError, score_arrays
from injurycli.engines import RECORDERS
from injurycli.engines.recorder import Recorder, Recording

G = 9.81
STEPS = 20


def recorder_class(engine: str) -> type:
    module, _, attr = RECORDERS[engine].partition(":")
    return getattr(importlib.import_module(module), attr)


def schema(**extra) -> dict:
    return {"name": "box", "segments": {"pelvis": {"body": "box"}}, **extra}


def mujoco_factory():
    mujoco = pytest.importorskip("mujoco")
    xml = """<mujoco><option timestep="0.0005" gravity="0 0 -9.81"/><worldbody>
      <body name="box" pos="0 0 10"><freejoint/><geom type="box" size="0.1 0.1 0.1" mass="2"/></body>
    </worldbody></mujoco>"""
    model = mujoco.MjModel.from_xml_string(xml)
    data = mujoco.MjData(model)
    return lambda spec: recorder_class("mujoco")(model, data, spec)


def pybullet_factory(request):
    p = pytest.importorskip("pybullet")
    cid = p.connect(p.DIRECT)
    request.addfinalizer(lambda: p.disconnect(cid))
    p.setGravity(0, 0, -G, physicsClientId=cid)
    p.setTimeStep(0.0005, physicsClientId=cid)
    shape = p.createCollisionShape(p.GEOM_BOX, halfExtents=[0.1] * 3, physicsClientId=cid)
    body = p.createMultiBody(2.0, shape, basePosition=[0, 0, 10], physicsClientId=cid)
    p.changeDynamics(body, -1, linearDamping=0, angularDamping=0, physicsClientId=cid)
    name = p.getBodyInfo(body, physicsClientId=cid)[0].decode()

    def make(spec):
        segments = {role: {"body": name if e["body"] == "box" else e["body"]} for role, e in spec["segments"].items()}
        spec = dict(spec, segments=segments)
        return recorder_class("pybullet")(body, spec, client=cid)
    return make


FACTORIES = {"mujoco": lambda request: mujoco_factory(), "pybullet": pybullet_factory}


def test_every_registered_recorder_has_a_factory_here():
    assert set(RECORDERS) == set(FACTORIES)


@pytest.fixture(params=sorted(RECORDERS))
def make(request):
    return FACTORIES[request.param](request)


@pytest.mark.parametrize("engine", sorted(RECORDERS))
def test_the_class_implements_the_protocol_with_its_signatures(engine):
    cls = recorder_class(engine)
    assert issubclass(cls, Recorder) and not inspect.isabstract(cls)
    for name in ("record", "step", "clear", "arrays", "attributes", "inputs", "save"):
        assert inspect.signature(getattr(cls, name)) == inspect.signature(getattr(Recorder, name)), name
    defaults = {k: v.default for k, v in inspect.signature(cls.save).parameters.items()}
    assert defaults["dtype"] == "float64" and defaults["compression"] == "gzip"


def test_free_fall_records_the_same_way_on_every_engine(make, tmp_path):
    rec = make(schema())
    rec.step(STEPS)
    assert len(rec) == STEPS
    out = rec.arrays()
    assert isinstance(out, Recording)
    (body,) = out.bodies
    assert np.all(np.diff(out.time) > 0) and out.time.shape == (STEPS,)
    np.testing.assert_allclose(out.bodies[body]["acceleration"], 0, atol=1e-6)   # proper: 0 in free fall
    np.testing.assert_allclose(out.bodies[body]["orientation"], np.tile([1, 0, 0, 0], (STEPS, 1)),
                               atol=1e-9)                                          # wxyz, not turned
    assert out.masses[body] == pytest.approx(2.0)
    time, segments, joints = rec.inputs()
    assert segments["pelvis"].mass == pytest.approx(2.0) and joints == {}
    report = score_arrays(time, segments, joints)
    assert report.measures["D_PE"].value == pytest.approx(0, abs=1e-6)
    attrs = rec.attributes()
    assert attrs["timestep"] == pytest.approx(0.0005)
    np.testing.assert_allclose(attrs["gravity"], [0, 0, -G])

    path = rec.save(tmp_path / "log.h5")
    assert isinstance(path, Path)
    with h5py.File(path, "r") as f:
        assert f["time"].compression == "gzip" and f["time"].dtype == np.float64
        assert f.attrs["recorder"] == type(rec).__module__
    rec.clear()
    assert len(rec) == 0


def test_a_kinematic_schema_with_another_gravity_is_the_same_error_everywhere(make):
    with pytest.raises(SchemaError) as info:
        make(schema(acceleration="kinematic", gravity=[0, -9.81, 0]))
    assert str(info.value).endswith(
        "gravity: a kinematic log needs the schema's gravity to be the engine's, [0.0, 0.0, -9.81] m/s^2; "
        "found [0.0, -9.81, 0.0] m/s^2")
    rec = make(schema(acceleration="kinematic", gravity=[0, 0, -G]))   # the engine's: fine
    rec.step(2)


def test_an_unknown_body_is_a_schema_error_naming_the_key(make):
    with pytest.raises(SchemaError, match=r"segments\.head\.body: no "):
        make(dict(schema(), segments={"pelvis": {"body": "box"}, "head": {"body": "nobody"}}))
