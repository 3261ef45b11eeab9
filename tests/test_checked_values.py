"""Every value the crash-safety reference marks as checked, reproduced through the library
(score_arrays and the public kernels) and through the command line (a log written here,
scored by injury-score), against closed forms and hand calculations written in this file.

Which test covers which value:

- HIC closed forms (constant, half-sine short and long, haversine, triangle):
  test_hic_closed_forms
- HIC sampled values (80 g / 10 ms 237.2537; square 1500 / 2000; 60 g / 30 ms
  321.6972 / 346.8618): test_hic_sampled_reference_values
- Altair HIC example 0.020480 over [10, 40] ms: test_altair_hic_example
- 3 ms clips: 80 g / 10 ms contiguous 71.2805 (and the paper's 77.07 average); Altair
  clip 0.89101 and moving average 0.96340: test_three_ms_reference_values
- CFC 1000 and 180 coefficients at 10 kHz: test_cfc_coefficients
- Nij 0.869 (M_OCy -57.78 N*m) and BrIC 0.866025: test_nij_and_bric_reference_values
- head AIS3+ P(700) = 0.1116, P(1000) = 0.2309: test_head_risk_reference_values
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from injurycli import score_arrays
from injurycli.api import add_assessments
from injurycli.core.crash import BRIC_CRITICAL, nij_series
from injurycli.core.filters import cfc_coefficients
from injurycli.files.schema import bundled_schemas
from logmaker import G, write_h5


def pulse_log(v_g: np.ndarray, dt: float) -> tuple[np.ndarray, dict]:
    """Head, chest and pelvis all at |a| = v_g (g), along z."""
    a = np.zeros((v_g.size, 3))
    a[:, 2] = v_g * G
    return np.arange(v_g.size) * dt, {r: {"acceleration": a} for r in ("head", "chest", "pelvis")}


def padded(shape: np.ndarray, pad: int) -> np.ndarray:
    return np.concatenate([np.zeros(pad), shape, np.zeros(pad)])


def cli(run, tmp_path, t, segs, *args, joints=None, schema="canonical", name="log.h5"):
    """Score the arrays through injury-score (an HDF5 log in the canonical layout)."""
    log = write_h5(tmp_path / name, {"time": t, "bodies": segs, "joints": joints or {}})
    result, record = run.json("--schema", schema, "--crash", *args, log)
    assert result.exit_code == 0, result.stderr
    return record


def both(run, tmp_path, t, segs, criteria=None, schema="canonical", filter=None, **kw):
    """(library peaks, command-line peaks) by measure id."""
    r = score_arrays(t, segs, extra=["crash"], criteria=criteria, filter=filter, **kw)
    args = ("--filter", filter) if filter else ()
    record = cli(run, tmp_path, t, segs, *args, schema=schema)
    return ({k: m.peak for k, m in r.measures.items()},
            {k: m.get("peak") for k, m in record["measures"].items()}, r, record)


def half_sine(a: float, length: float, dt: float) -> np.ndarray:
    k = int(round(length / dt))
    return a * np.sin(np.pi * np.arange(k + 1) / k)


def hic_long_half_sine(a: float, length: float, w: float) -> float:
    """HIC_W of a half-sine longer than its optimal window (0.670230 T > W): the window centred."""
    return (2 * a * length / math.pi) ** 2.5 * math.sin(math.pi * w / (2 * length)) ** 2.5 / w ** 1.5


DT_FINE = 1e-5  # 100 kHz: the closed forms are of the continuous pulse


@pytest.mark.parametrize("shape, hic15, hic36", [
    # constant A = 100 g for T: HIC_W = A^2.5 min(T, W)
    ("constant 10 ms", 100 ** 2.5 * 0.010, 100 ** 2.5 * 0.010),
    # half-sine A sin(pi t / T), 0.670230 T <= W: 0.414646 A^2.5 T
    ("half-sine 100 g 10 ms", 0.414646 * 100 ** 2.5 * 0.010, 0.414646 * 100 ** 2.5 * 0.010),
    # 60 g / 30 ms: 0.670230 * 30 ms > 15 ms: the long-pulse form; for 36 ms the short one
    ("half-sine 60 g 30 ms", hic_long_half_sine(60, 0.030, 0.015), 0.414646 * 60 ** 2.5 * 0.030),
    ("haversine 100 g 10 ms", 0.302939 * 100 ** 2.5 * 0.010, 0.302939 * 100 ** 2.5 * 0.010),
    ("triangle 100 g 10 ms", 0.246401 * 100 ** 2.5 * 0.010, 0.246401 * 100 ** 2.5 * 0.010),
])
def test_hic_closed_forms(run, tmp_path, shape, hic15, hic36):
    k = np.arange(1001)
    v = {"constant 10 ms": np.full(1001, 100.0),
         "half-sine 100 g 10 ms": half_sine(100, 0.010, DT_FINE),
         "half-sine 60 g 30 ms": half_sine(60, 0.030, DT_FINE),
         "haversine 100 g 10 ms": 100 * (1 - np.cos(2 * np.pi * k / 1000)) / 2,
         "triangle 100 g 10 ms": 100 * (1 - np.abs(k - 500) / 500)}[shape]
    t, segs = pulse_log(padded(v, 200), DT_FINE)
    lib, line, _, _ = both(run, tmp_path, t, segs)
    for peaks in (lib, line):
        assert peaks["HIC15"] == pytest.approx(hic15, rel=2e-5)
        assert peaks["HIC36"] == pytest.approx(hic36, rel=2e-5)
        assert peaks["D_H"] == peaks["HIC15"]


@pytest.mark.parametrize("v, hic15, hic36", [
    (padded(half_sine(80, 0.010, 1e-4), 200), 237.2537, 237.2537),   # analytic 237.3570
    (padded(np.full(201, 100.0), 300), 1500.0, 2000.0),               # 100 g for 201 samples
    (padded(half_sine(60, 0.030, 1e-4), 200), 321.6972, 346.8618),
])
def test_hic_sampled_reference_values(run, tmp_path, v, hic15, hic36):
    t, segs = pulse_log(v, 1e-4)
    lib, line, _, _ = both(run, tmp_path, t, segs)
    for peaks in (lib, line):
        assert round(peaks["HIC15"], 4) == hic15 and round(peaks["HIC36"], 4) == hic36


def schema_file(tmp_path, criteria: str) -> str:
    text = bundled_schemas()["canonical"].read_text().replace("name: canonical", "name: checked")
    path = tmp_path / "checked.yaml"
    path.write_text(text + "criteria:\n" + criteria)
    return str(path)


def test_altair_hic_example(run, tmp_path):
    # a = sin(20 pi t) g, t = 0..50 ms step 0.1 ms, a 30 ms window: 0.020480 over [10, 40] ms
    t = np.round(np.arange(501) * 1e-4, 12)
    _, segs = pulse_log(np.sin(20 * np.pi * t), 1e-4)
    schema = schema_file(tmp_path, "  D_H: {window: 30 ms}\n")
    r = score_arrays(t, segs, criteria={"D_H": {"window": 0.030}})
    record = cli(run, tmp_path, t, segs, schema=schema)
    for peak, window in ((r.measures["D_H"].peak, r.measures["D_H"].window),
                         (record["measures"]["D_H"]["peak"], record["measures"]["D_H"]["window"])):
        assert round(peak, 6) == 0.020480
        assert [round(w, 6) for w in window] == [0.010, 0.040]


def test_three_ms_reference_values(run, tmp_path):
    # 80 g / 10 ms half-sine at 10 kHz: both clips 80 sin(0.35 pi) = 71.2805 g; the paper's
    # 3 ms moving average 77.07 g
    t, segs = pulse_log(padded(half_sine(80, 0.010, 1e-4), 200), 1e-4)
    lib, line, _, _ = both(run, tmp_path, t, segs)
    for peaks in (lib, line):
        assert round(peaks["C3MS_CONT"], 4) == 71.2805 == round(80 * math.sin(0.35 * math.pi), 4)
        assert peaks["C3MS_CUM"] == pytest.approx(80 * math.sin(0.35 * math.pi), rel=1e-9)
        assert round(peaks["D_C"], 2) == 77.07
    # Altair: sin(100 pi t), 0-10 ms: clip 0.89101 = sin(0.35 pi), moving average 0.96340
    # = 2 cos(0.35 pi) / (0.3 pi) (the trapezoid rule reaches it at 0.01 ms steps)
    t = np.arange(1001) * 1e-5
    _, segs = pulse_log(np.sin(100 * np.pi * t), 1e-5)
    lib, line, _, _ = both(run, tmp_path, t, segs)
    for peaks in (lib, line):
        assert round(peaks["C3MS_CONT"], 5) == 0.89101 == round(math.sin(0.35 * math.pi), 5)
        assert round(peaks["D_C"], 5) == 0.96340 == round(2 * math.cos(0.35 * math.pi) / (0.3 * math.pi), 5)


REFERENCE_COEFFICIENTS = {1000: (0.219231, 0.311897, -0.188822), 180: (0.0117963, 1.670117, -0.717303)}
"""(a0, b1, b2) at 10 kHz, as the reference prints them."""


def design(cfc: float, dt: float) -> tuple[float, float, float]:
    """(a0, b1, b2) from the reference's formulas, written out here."""
    wd = 2 * math.pi * cfc * 2.0775
    wa = math.tan(wd * dt / 2)
    d = 1 + math.sqrt(2) * wa + wa ** 2
    return wa ** 2 / d, -2 * (wa ** 2 - 1) / d, (-1 + math.sqrt(2) * wa - wa ** 2) / d


def two_pass(x: np.ndarray, a0: float, b1: float, b2: float) -> np.ndarray:
    """An independent forward-backward run of the J211 recursion (for a signal that starts
    and ends at rest, so that padding and initial state do not matter)."""
    def one(u):
        y = np.zeros_like(u)
        for n in range(2, u.size):
            y[n] = a0 * u[n] + 2 * a0 * u[n - 1] + a0 * u[n - 2] + b1 * y[n - 1] + b2 * y[n - 2]
        return y
    return one(one(x)[::-1])[::-1]


def best_average(t: np.ndarray, v: np.ndarray, window: float) -> float:
    k = int(round(window / (t[1] - t[0])))
    c = np.concatenate([[0.0], np.cumsum((v[1:] + v[:-1]) / 2 * np.diff(t))])
    return float(np.max(c[k:] - c[:-k]) / window)


def test_cfc_coefficients(run, tmp_path):
    for cfc, (a0, b1, b2) in REFERENCE_COEFFICIENTS.items():
        ours = cfc_coefficients(cfc, 1e-4)
        assert [round(x, 7) for x in design(cfc, 1e-4)] == [round(x, 7) for x in (ours[0], ours[3], ours[4])]
        assert [round(x, 6 if cfc == 1000 else 7) for x in (ours[0],)] == [a0]
        assert (round(ours[3], 6), round(ours[4], 6)) == (b1, b2)
        assert ours[1] == 2 * ours[0] and ours[2] == ours[0]
    # through scoring: the chest (CFC 180) and pelvis (CFC 1000) filtered with --filter j211
    # give the window averages of the reference recursion's output
    v = padded(half_sine(80, 0.004, 1e-4), 300)
    t, segs = pulse_log(v, 1e-4)
    lib, line, _, _ = both(run, tmp_path, t, segs, filter="j211")
    chest = best_average(t, np.abs(two_pass(v, *design(180, 1e-4))), 0.003)
    pelvis = best_average(t, np.abs(two_pass(v, *design(1000, 1e-4))), 0.003)
    assert abs(chest - best_average(t, v, 0.003)) > 1.0  # the filter matters here
    # with the reference's printed (rounded) coefficients the DC gain moves by about 3e-5
    printed = best_average(t, np.abs(two_pass(v, *REFERENCE_COEFFICIENTS[180])), 0.003)
    for peaks in (lib, line):
        assert peaks["D_C"] == pytest.approx(chest, rel=1e-9)
        assert peaks["D_PE"] == pytest.approx(pelvis, rel=1e-9)
        assert peaks["D_C"] == pytest.approx(printed, rel=1e-4)


def test_nij_and_bric_reference_values(run, tmp_path):
    # Fx 1 kN, Fz +3 kN (tension), My -40 N*m at the upper neck: M_OCy = -57.78 N*m, NTE 0.869;
    # half the critical angular velocity about each head axis: BrIC sqrt(3)/2 = 0.866025
    total, moc = nij_series(np.array([1000.0]), np.array([3000.0]), np.array([-40.0]))
    assert round(float(moc[0]), 2) == -57.78 and round(float(total[0]), 3) == 0.869
    n = 21
    t = np.arange(n) * 1e-4
    q = np.tile([1.0, 0, 0, 0], (n, 1))  # head axes = world axes: neck Y up, forward X, lateral -Z
    force, moment, omega = np.zeros((n, 3)), np.zeros((n, 3)), np.zeros((n, 3))
    force[10] = (1000.0, -3000.0, 0.0)   # tension pulls the head down the neck's Y
    moment[10] = (0.0, 0.0, 40.0)        # My = M . (Y x X) = M . (-Z) = -40
    # half the critical value about each anatomical axis: x anterior = X, y lateral = Y x X = -Z,
    # z along the neck = Y (the default neck's frame in the head)
    omega[5] = (BRIC_CRITICAL[0] / 2, BRIC_CRITICAL[2] / 2, -BRIC_CRITICAL[1] / 2)
    segs = {"head": {"acceleration": np.zeros((n, 3)), "orientation": q, "angular_velocity": omega},
            "chest": {"acceleration": np.zeros((n, 3))}}
    joints = {"neck": {"force_on_child": force, "moment_on_child": moment}}
    r = score_arrays(t, segs, joints, extra=["crash"])
    record = cli(run, tmp_path, t, segs, joints=joints)
    for nij, bric in ((r.measures["NIJ"].peak, r.measures["BRIC"].peak),
                      (record["measures"]["NIJ"]["peak"], record["measures"]["BRIC"]["peak"])):
        assert round(nij, 3) == 0.869 and nij == pytest.approx(3000 / 6806 + 57.78 / 135, rel=1e-12)
        assert round(bric, 6) == 0.866025


@pytest.mark.parametrize("hic, p", [(700.0, 0.1116), (1000.0, 0.2309)])
def test_head_risk_reference_values(run, tmp_path, hic, p):
    # a head held at the constant A whose HIC15 is `hic`: A^2.5 x 15 ms
    n = 401
    a = np.zeros((n, 3))
    a[:, 2] = (hic / 0.015) ** 0.4 * G
    t = np.arange(n) * 1e-4
    r = score_arrays(t, {"head": {"acceleration": a}})
    assert r.measures["D_H"].peak == pytest.approx(hic, rel=1e-12)
    add_assessments(r, risk=True)
    log = write_h5(tmp_path / "risk.h5", {"time": t, "bodies": {"head": {"acceleration": a}}, "joints": {}})
    _, record = run.json("--schema", "canonical", "--risk", log)
    for risk in (r.assessments["risk"], record["risk"]):
        assert round(risk["curves"]["head_ais3_nhtsa"]["p"], 4) == p
