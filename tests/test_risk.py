"""Risk curves and ratings from a report's peaks, only when asked, with the reference's
checked values through the library and the command line."""

from __future__ import annotations

import math

import numpy as np
import pytest

from injurycli.api import add_assessments
from injurycli import score_arrays
from injurycli.core.risk import band, probability, rate, risk_data, sliding
from logmaker import G, write_h5


def curve(cid: str) -> dict:
    return next(c for c in risk_data()["curve"] if c["id"] == cid)


def phi(z: float) -> float:
    return 0.5 * (1 + math.erf(z / math.sqrt(2)))


def test_reference_values_of_the_curves():
    head = curve("head_ais3_nhtsa")
    assert round(probability(head, 700), 4) == 0.1116 and round(probability(head, 1000), 4) == 0.2309
    assert probability(head, 850) == pytest.approx(phi((math.log(850) - 7.45231) / 0.73998), rel=1e-12)
    at_1000 = [probability(curve(f"head_ais{n}_prasad_mertz"), 1000) for n in (2, 3, 4)]
    assert [round(p, 3) for p in at_1000] == [0.895, 0.532, 0.169]
    assert round(probability(curve("femur_ais2_kth"), 10.0), 3) == 0.355
    assert probability(curve("ankle_ais2"), 5.0) == pytest.approx(1 / (1 + math.exp(4.572 - 0.670 * 5)))


def head_at_hic(h: float, n: int = 401, dt: float = 1e-4) -> tuple[np.ndarray, dict]:
    """A head held at the constant A whose HIC15 is ``h``: HIC = A^2.5 x 15 ms."""
    a = np.zeros((n, 3))
    a[:, 2] = (h / 0.015) ** 0.4 * G
    return np.arange(n) * dt, {"head": {"acceleration": a}}


def femur_at(force_kn: float, n: int = 401, dt: float = 1e-4) -> dict:
    acc = np.zeros((n, 3))
    acc[:, 2] = force_kn * 1e3 / 10.0  # 10 kg along its long axis
    return {"acceleration": acc, "orientation": np.tile([1.0, 0, 0, 0], (n, 1)), "mass": 10.0,
            "long_axis": [0, 0, 1]}


def test_combined_probability_by_hand():
    t, segs = head_at_hic(1000.0)
    segs["upper_leg_l"] = femur_at(10.0)
    report = score_arrays(t, segs)
    assert report.measures["D_H"].peak == pytest.approx(1000.0, rel=1e-12)
    add_assessments(report, risk=True)
    risk = report.assessments["risk"]
    p_head, p_femur = risk["curves"]["head_ais3_nhtsa"]["p"], risk["curves"]["femur_ais2_kth"]["p"]
    assert round(p_head, 4) == 0.2309 and round(p_femur, 3) == 0.355
    assert risk["combined"]["p"] == pytest.approx(1 - (1 - p_head) * (1 - p_femur), rel=1e-12)
    assert risk["combined"]["over"] == ["head_ais3_nhtsa", "femur_ais2_kth"]
    assert risk["curves"]["ankle_ais2"] == {"p": None, "reason": "needs D_AL or D_AR"}


def test_bands_and_sliding_scale():
    assert [band([560, 700, 840], x) for x in (560, 700.1, 840, 841)] == ["good", "marginal", "marginal", "poor"]
    assert sliding([500, 700], 4, 650) == pytest.approx(1.0)
    t, segs = head_at_hic(650.0)
    report = score_arrays(t, segs)
    iihs = rate(report, "iihs")["items"]
    assert iihs["head_hic15"]["rating"] == "acceptable"
    assert iihs["chest_3ms_g"] == {"rating": None, "reason": "needs D_C"}
    euro = rate(report, "euroncap")["items"]["head_hic15"]
    assert euro["points"] == pytest.approx(4 * (700 - 650) / 200, rel=1e-9) and euro["of"] == 4.0


def test_cli_shows_risk_and_rating_only_when_asked(run, tmp_path):
    t, segs = head_at_hic(700.0)
    log = write_h5(tmp_path / "h.h5", {"time": t, "bodies": {"head": {"acceleration": segs["head"]["acceleration"]}},
                                       "joints": {}})
    _, plain = run.json("--schema", "canonical", log)
    assert "risk" not in plain and "rating" not in plain
    result, record = run.json("--schema", "canonical", "--risk", "--rating", "iihs", log)
    assert result.exit_code == 0
    assert round(record["risk"]["curves"]["head_ais3_nhtsa"]["p"], 4) == 0.1116
    assert record["rating"]["items"]["head_hic15"]["rating"] == "acceptable"
    assert record["aggregates"] == plain["aggregates"]
    table = run("--schema", "canonical", "--risk", "--rating", "euroncap", log).stdout
    assert "risk: head_ais3_nhtsa 0.112" in table and "rating euroncap: head_hic15 0.00/4" in table
    assert run("--schema", "canonical", "--rating", "nhtsa", log).exit_code == 2
