"""Crash criteria beside the paper's measures: the reference's checked values through
score_arrays and the command line, and the paper's aggregates left as they are."""

from __future__ import annotations

import math

import numpy as np
import pytest

from injurycli import score_arrays
from injurycli.core.crash import bric, contiguous_clip, cumulative_clip, nij
from logmaker import G, write_h5


def head_chest(v_g: np.ndarray) -> dict:
    a = np.zeros((v_g.size, 3))
    a[:, 2] = v_g * G
    return {"head": {"acceleration": a}, "chest": {"acceleration": a}}


def half_sine(peak: float, length: float, dt: float = 1e-4, pad: int = 200) -> tuple[np.ndarray, np.ndarray]:
    k = int(round(length / dt))
    v = np.zeros(k + 1 + 2 * pad)
    v[pad:pad + k + 1] = peak * np.sin(np.pi * np.arange(k + 1) / k)
    return np.arange(v.size) * dt, v


@pytest.mark.parametrize("peak, length, hic15, hic36", [
    (80.0, 0.010, 237.2537, 237.2537),   # the reference's sampled value (analytic 237.3570)
    (60.0, 0.030, 321.6972, 346.8618),
])
def test_hic15_and_hic36_together(peak, length, hic15, hic36):
    t, v = half_sine(peak, length)
    r = score_arrays(t, head_chest(v), extra=["crash"])
    assert round(r.measures["HIC15"].peak, 4) == hic15
    assert round(r.measures["HIC36"].peak, 4) == hic36
    assert r.measures["HIC15"].value == pytest.approx(hic15 / 700, abs=1e-6)
    assert r.measures["HIC36"].value == pytest.approx(hic36 / 1000, abs=1e-6)


def test_square_pulse_hic15_and_hic36():
    t = np.arange(1001) * 1e-4
    v = np.zeros(1001)
    v[300:501] = 100.0
    r = score_arrays(t, head_chest(v), extra=["crash"])
    assert r.measures["HIC15"].peak == pytest.approx(1500.0, rel=1e-12)
    assert r.measures["HIC36"].peak == pytest.approx(2000.0, rel=1e-12)


def test_altair_hic_example():
    # a = sin(20 pi t), t = 0..50 ms step 0.1 ms, 30 ms window: 0.020480 over [10, 40] ms
    t = np.round(np.arange(501) * 1e-4, 12)
    v = np.abs(np.sin(20 * np.pi * t))
    from injurycli.core.hic import hic
    h = hic(t, v, 0.030)
    assert round(h.value, 6) == 0.020480
    assert (round(h.t1, 6), round(h.t2, 6)) == (0.010, 0.040)


def test_three_ms_figures_are_named_and_differ_as_they_should():
    t, v = half_sine(80.0, 0.010)
    r = score_arrays(t, head_chest(v), extra=["crash"])
    assert round(r.measures["C3MS_CONT"].peak, 4) == 71.2805          # 80 sin(0.35 pi)
    assert r.measures["C3MS_CONT"].peak == pytest.approx(80 * math.sin(0.35 * math.pi), rel=1e-12)
    assert r.measures["C3MS_CUM"].peak == pytest.approx(80 * math.sin(0.35 * math.pi), rel=1e-9)
    assert round(r.measures["D_C"].peak, 2) == 77.07                   # the paper's 3 ms average
    assert r.measures["D_C"].peak >= r.measures["C3MS_CONT"].peak


def test_altair_clip_example():
    # sin(100 pi t), 0-10 ms: clip 0.89101, 3 ms moving average 0.96340 (the exact mean,
    # 2 cos(0.35 pi) / (0.3 pi); the trapezoid rule reaches it at 0.01 ms steps)
    t = np.arange(1001) * 1e-5
    v = np.sin(100 * np.pi * t)
    r = score_arrays(t, head_chest(v), extra=["crash"])
    assert round(r.measures["C3MS_CONT"].peak, 5) == 0.89101
    assert round(r.measures["D_C"].peak, 5) == 0.96340


def test_cumulative_and_contiguous_clip_by_hand():
    # two 2 ms plateaus: 4 ms in total at 50 g, never 3 ms in a row; a 1 ms bump at 20 g
    # between them does not hold 3 ms either.
    t = np.arange(401) * 1e-4
    v = np.where((t >= 0.005) & (t <= 0.007) | (t >= 0.017) & (t <= 0.019), 50.0, 0.0)
    assert cumulative_clip(t, v, 0.003).value == pytest.approx(50.0)
    assert contiguous_clip(t, v, 0.003).value == 0.0
    # a ramp 0 -> 30 over 30 ms: the level held for the last 3 ms is 27
    ramp = np.linspace(0, 30, 301)
    tr = np.arange(301) * 1e-4
    assert contiguous_clip(tr, ramp, 0.003).value == pytest.approx(27.0)
    assert cumulative_clip(tr, ramp, 0.003).value == pytest.approx(27.0)


def test_nij_reference_example():
    value, mode, _ = nij(np.array([1000.0]), np.array([3000.0]), np.array([-40.0]))
    assert mode == "NTE"
    assert value == pytest.approx(3000 / 6806 + 57.78 / 135, rel=1e-12)
    assert round(value, 3) == 0.869


def test_bric_reference_example():
    half = np.array([[66.25, 56.45, 42.87]]) / 2
    assert bric(half) == pytest.approx(math.sqrt(3) / 2, rel=1e-12)
    assert round(bric(half), 6) == 0.866025


def neck_log(force_kn: np.ndarray, dt: float = 1e-4) -> tuple[np.ndarray, dict, dict]:
    n = force_kn.size
    t = np.arange(n) * dt
    on_head = np.zeros((n, 3))
    on_head[:, 1] = force_kn * 1e3  # along y_N: > 0 compression
    segs = {"head": {"acceleration": np.zeros((n, 3)), "orientation": np.tile([1.0, 0, 0, 0], (n, 1))},
            "chest": {"acceleration": np.zeros((n, 3))}}
    return t, segs, {"neck": {"force_on_child": on_head}}


def test_neck_duration_curves_by_hand():
    # compression held at 2.0 kN for 201 samples, each holding one 0.1 ms step: 20.1 ms,
    # where the curve allows 4.0 - 2.9 * 20.1/30 kN
    f = np.zeros(601)
    f[100:301] = 2.0
    t, segs, joints = neck_log(f)
    r = score_arrays(t, segs, joints, extra=["crash"])
    limit = 4.0 - 2.9 * 0.0201 / 0.030
    assert r.measures["NECK_COMP_DUR"].peak == pytest.approx(2.0 / limit, rel=1e-9)
    assert r.measures["NECK_TENS_DUR"].peak == 0.0
    # tension of 3.0 kN for 401 samples (40.1 ms): the curve is at 2.9 - 1.8 * 5.1/25 kN
    t, segs, joints = neck_log(np.r_[np.zeros(100), np.full(401, -3.0), np.zeros(100)])
    r = score_arrays(t, segs, joints, extra=["crash"])
    assert r.measures["NECK_TENS_DUR"].peak == pytest.approx(3.0 / (2.9 - 1.8 * 0.0051 / 0.025), rel=1e-9)


def test_not_in_the_aggregates_and_not_by_default():
    t, v = half_sine(80.0, 0.010)
    plain = score_arrays(t, head_chest(v))
    crash = score_arrays(t, head_chest(v), extra=["crash"])
    assert "HIC36" not in plain.measures
    assert crash.aggregates == plain.aggregates and crash.regions == plain.regions
    assert (crash.covers, crash.of) == (plain.covers, plain.of)
    reason = crash.measures["NECK_COMP_DUR"].reason
    assert reason == "no joint neck in schema"


def test_cli_crash_option_and_criteria_listing(run, tmp_path):
    t, v = half_sine(80.0, 0.010)
    a = np.zeros((v.size, 3))
    a[:, 2] = v * G
    log = write_h5(tmp_path / "h.h5", {"time": t, "bodies": {"head": {"acceleration": a},
                                                              "chest": {"acceleration": a}}, "joints": {}})
    result, plain = run.json("--schema", "canonical", log)
    result, record = run.json("--schema", "canonical", "--crash", log)
    assert result.exit_code == 0
    assert round(record["measures"]["HIC15"]["peak"], 4) == 237.2537
    assert round(record["measures"]["C3MS_CONT"]["peak"], 4) == 71.2805
    assert set(record["measures"]["HIC36"]) == set(record["measures"]["D_H"])  # the same record shape
    assert record["aggregates"] == plain["aggregates"] and "HIC36" not in plain["measures"]
    listing = run("--criteria", "--crash").stdout
    assert "HIC36" in listing and "FMVSS 208 (49 CFR 571.208) S6.2: HIC36 <= 1000" in listing
    assert "HIC36" not in run("--criteria").stdout
    _, recs = run.json("--criteria", "--crash")
    assert next(r for r in recs if r["id"] == "C3MS_CUM")["cfc"] == 180
