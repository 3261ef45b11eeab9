"""The fall study: the paper's reported behaviour on short CMU falls, and its outputs."""

from __future__ import annotations

import csv
import math

import numpy as np
import pytest

mujoco = pytest.importorskip("mujoco")

from injurycli.core import catalogue  # noqa: E402
from injurycli.apps.study import Fall, FallSimulator, draw_falls, run_study, write_plots, write_tables  # noqa: E402

# In the T-pose the CMU humanoid faces world -y with its left hand towards +x, so
# about X: 0 is feet first, pi head first and -pi/2 on its back.
FEET, HEAD, BACK = 0.0, math.pi, -math.pi / 2
DURATION = 1.2  # enough to land from 4 m: the study's 4 s adds only lying still


@pytest.fixture(scope="module")
def falls():
    """Score a handful of falls once for all the behaviour tests."""
    wanted = {"head3": Fall(3.0, HEAD, 0.0), "head2": Fall(2.0, HEAD, 0.0),
              "head4": Fall(4.0, HEAD, 0.0), "feet3": Fall(3.0, FEET, 0.0),
              "back3": Fall(3.0, BACK, 0.0)}
    result = run_study(wanted.values(), None, duration=DURATION)
    return {k: t.report for k, t in zip(wanted, result.trials)}


def test_facing_directions_of_the_t_pose():
    sim = FallSimulator()
    m, d = sim.model, sim.data
    body = {n: mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, n) for n in ("head", "lfoot", "lhand", "rhand", "thorax")}
    root = sim.root

    def facing():
        left = d.xpos[body["lhand"]] - d.xpos[body["rhand"]]
        up = d.xpos[body["head"]] - d.xpos[root]
        f = np.cross(left, up)
        return f / np.linalg.norm(f)

    sim.reset(Fall(3.0, FEET, 0.0))
    assert facing() @ [0, -1, 0] > 0.95
    sim.reset(Fall(3.0, BACK, 0.0))
    # On its back: head and feet level, the face towards the sky.
    assert abs(d.xpos[body["head"]][2] - d.xpos[body["lfoot"]][2]) < 0.3
    assert facing()[2] > 0.95
    sim.reset(Fall(3.0, HEAD, 0.0))
    assert d.xpos[body["head"]][2] < d.xpos[body["lfoot"]][2] - 1.0
    sim.reset(Fall(3.0, FEET, 0.0))
    # T-pose: hands out at shoulder height, about 1.4 m apart.
    assert abs(d.xpos[body["lhand"]][0] - d.xpos[body["rhand"]][0]) > 1.2
    assert abs(d.xpos[body["lhand"]][2] - d.xpos[body["head"]][2]) < 0.3
    # The whole-body centre of mass starts at the requested height, at rest.
    assert d.subtree_com[sim.root][2] == pytest.approx(3.0, abs=1e-9)
    assert np.all(d.qvel == 0)


def test_every_measure_is_available_on_a_cmu_fall(falls):
    r = falls["head3"]
    assert all(r.measures[m].available for m in catalogue.ids()), {
        m: r.measures[m].reason for m in catalogue.ids() if not r.measures[m].available}


def test_head_first_makes_neck_compression_the_largest_measure(falls):
    values = falls["head3"].available()
    assert max(values, key=values.get) == "D_NC"


def test_feet_first_loads_the_ankles_far_more_than_back_first(falls):
    for side in ("D_AL", "D_AR"):
        assert falls["feet3"].measures[side].value > 3 * falls["back3"].measures[side].value


def test_davg_rises_with_drop_height(falls):
    davg = [falls[k].aggregates["mean"] for k in ("head2", "head3", "head4")]
    assert davg[0] < davg[1] < davg[2]


def test_study_writes_logs_tables_and_plots(tmp_path):
    pytest.importorskip("matplotlib")
    falls = draw_falls(2, seed=5)
    result = run_study(falls, tmp_path, duration=0.3)
    trials_csv, summary_csv = write_tables(result, tmp_path)
    pngs = write_plots(result, tmp_path)
    assert sorted(p.name for p in (tmp_path / "logs").iterdir()) == ["fall_00.h5", "fall_01.h5"]
    rows = list(csv.DictReader(trials_csv.open()))
    assert [float(r["height_m"]) for r in rows] == pytest.approx([f.height for f in falls], rel=1e-5)
    for row in rows:
        values = [float(row[m]) for m in catalogue.ids() if row[m]]
        assert float(row["D_AVG"]) == pytest.approx(np.mean(values), rel=1e-5)
        assert float(row["max"]) == pytest.approx(max(values), rel=1e-5)
    summary = {r["measure"]: r for r in csv.DictReader(summary_csv.open())}
    col = [float(r["D_NC"]) for r in rows]
    assert float(summary["D_NC"]["mean"]) == pytest.approx(np.mean(col), rel=1e-5)
    assert float(summary["D_NC"]["std"]) == pytest.approx(np.std(col, ddof=1), rel=1e-5)
    for p in pngs:
        assert p.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_optimisation_example_smoke_run(tmp_path):
    # Two Nelder-Mead iterations over two short falls: every evaluation is recorded,
    # the best-so-far curve never rises, and the table and plot are written.
    from injurycli.apps.optimise import HEIGHTS, optimise, write_outputs

    history = optimise(draw_falls(2, 7, HEIGHTS), iterations=2, duration=0.4)
    assert len(history.best) == 3  # the start and two iterations
    assert all(b >= a - 1e-15 for a, b in zip(history.best[1:], history.best))
    assert min(e.score for e in history.evaluations) == history.best[-1]
    assert all(np.isfinite(e.score) and e.score > 0 for e in history.evaluations)
    written = write_outputs(history, tmp_path)
    rows = (tmp_path / "iterations.csv").read_text().splitlines()
    assert rows[0] == "iteration,kp,kd,mean_davg" and len(rows) == len(history.evaluations) + 1
    assert (tmp_path / "davg_vs_iteration.png").stat().st_size > 1000 and len(written) == 2


def test_mean_davg_is_the_mean_of_the_falls_scored_one_by_one():
    from injurycli import score_arrays
    from injurycli.apps.optimise import HEIGHTS, mean_davg

    falls = draw_falls(2, 3, HEIGHTS)
    want = np.mean([score_arrays(*FallSimulator(kp=20.0, kd=1.0).run(f, 0.5).inputs()).value for f in falls])
    assert mean_davg(falls, 20.0, 1.0, duration=0.5) == pytest.approx(want, rel=1e-12)


def test_study_with_workers_gives_the_same_trials_in_order():
    falls = draw_falls(3, seed=9)
    serial = run_study(falls, None, duration=0.3, jobs=1)
    parallel = run_study(falls, None, duration=0.3, jobs=2)
    assert [t.fall for t in parallel.trials] == falls
    assert [t.report.to_dict() for t in parallel.trials] == [t.report.to_dict() for t in serial.trials]


def test_study_says_a_line_per_fall_when_not_at_a_terminal(tmp_path):
    import subprocess
    import sys

    out = subprocess.run([sys.executable, "-m", "injurycli.apps.study", "-n", "2", "--duration", "0.3",
                          "--no-plots", "-j", "2", "-o", str(tmp_path)], capture_output=True, text=True)
    assert out.returncode == 0, out.stderr
    assert [line for line in out.stderr.splitlines() if line.startswith("fall ")] == \
        ["fall 1/2 scored", "fall 2/2 scored"]


# -- the paper's contact --------------------------------------------------------------

BALL_XML = """
<mujoco>
  <option timestep="0.00005" gravity="0 0 -9.81"/>
  <worldbody>
    <geom type="plane" size="5 5 0.1" solref="0.015 1"/>
    <body name="ball" pos="0 0 {z}">
      <freejoint/>
      <geom type="sphere" size="0.1" mass="{m}" solimp="0.95 0.99 0.003 0.5 2"/>
    </body>
  </worldbody>
</mujoco>
"""


def test_ode_erp_and_cfm_give_back_the_spring_and_damper():
    from injurycli.apps.study import ode_spring_damper

    h, erp, cfm = 0.0003, 0.5, 0.001
    k, c = ode_spring_damper(erp, cfm, h)
    assert (k, c) == pytest.approx((0.5 / (0.0003 * 0.001), 500.0))
    assert h * k / (h * k + c) == pytest.approx(erp) and 1 / (h * k + c) == pytest.approx(cfm)


def test_paper_contact_on_a_ball_is_the_spring_and_damper_on_its_mass():
    """A 5 kg ball dropped onto the floor with the paper's contact: its deceleration is
    that of a damped spring k, c on 5 kg, by the closed-form solution (x = 0, v = v0)."""
    from injurycli.apps.study import apply_paper_contact, contact_masses, ode_spring_damper
    from injurycli.engines.mujoco import MujocoRecorder

    m, v0 = 5.0, 3.0
    model = mujoco.MjModel.from_xml_string(BALL_XML.format(z=0.1 + 1e-4, m=m))
    data = mujoco.MjData(model)
    assert contact_masses(mujoco, model, data)[1] == pytest.approx(m, rel=1e-9)  # a free body: its mass
    apply_paper_contact(mujoco, model, data)
    k, c = ode_spring_damper()
    np.testing.assert_allclose(model.geom_solref[1], [-k / m, -c / m])
    assert model.geom_solmix[0] == 0.0 and model.geom_solimp[1][0] == model.geom_solimp[1][1]
    data.qvel[2] = -v0
    rec = MujocoRecorder(model, data, {"segments": {"head": {"body": "ball"}}})
    rec.step(int(0.012 / model.opt.timestep))
    got = rec.arrays().bodies["ball"]["acceleration"][:, 2]
    # closed form: x(t) = v0/wd e^(-z w0 t) sin(wd t) into the floor, a = (k x + c x') / m
    w0, zeta = np.sqrt(k / m), c / (2 * np.sqrt(k * m))
    wd = w0 * np.sqrt(1 - zeta**2)
    t = np.linspace(0, np.pi / wd, 20001)
    x = v0 / wd * np.exp(-zeta * w0 * t) * np.sin(wd * t)
    xd = v0 * np.exp(-zeta * w0 * t) * (np.cos(wd * t) - zeta * w0 / wd * np.sin(wd * t))
    want = (k * x + c * xd) / m
    assert got.max() == pytest.approx(want.max(), rel=0.02)  # 1546 m/s^2, about 160 g
    pushing = np.flatnonzero(got > 0.5 * want.max())
    duration = (pushing[-1] - pushing[0] + 1) * model.opt.timestep
    assert duration == pytest.approx(np.ptp(t[want > 0.5 * want.max()]), rel=0.05)


def test_study_takes_the_paper_contact_and_refuses_it_with_a_solref():
    from injurycli.core.errors import InjuryError

    sim = FallSimulator(contact="paper")
    body = np.asarray(sim.model.geom_bodyid) > 0
    assert np.all(sim.model.geom_solref[body] < 0) and np.all(sim.model.geom_solref[~body] > 0)
    with pytest.raises(InjuryError, match="not both"):
        FallSimulator(contact="paper", solref=(0.01, 1.0))
    with pytest.raises(InjuryError, match="contact"):
        FallSimulator(contact="rigid")
    # stiffer than the model's own contacts: a head-first landing is harder on every measure
    paper = run_study([Fall(3.0, HEAD, 0.0)], None, duration=DURATION, contact="paper").trials[0].report
    model = run_study([Fall(3.0, HEAD, 0.0)], None, duration=DURATION).trials[0].report
    assert paper.measures["D_H"].value > 3 * model.measures["D_H"].value
