"""A log built here whose seventeen measures are known by hand (tests/logmaker.py),
scored through the CLI: values, peaks, regions and all four aggregates."""

from __future__ import annotations

import pytest

from logmaker import EXPECTED

REGION_OF = {"D_H": "head", "D_NC": "neck", "D_NT": "neck", "D_C": "chest", "D_PE": "pelvis",
             "D_WL": "arms", "D_WR": "arms", "D_PL": "feet", "D_PR": "feet"}

# By hand: the values of EXPECTED are (rounded) 0.37881, 0.5, 0.66667, 1, 0.2, 0.5, 0.75,
# 0.5, 0.3, 1.28205, 0.3, 0.5, 0.8, 0.5, 0.625, 0.5, 0.2.
HAND_MEAN = (0.015 * 50 ** 2.5 / 700 + 0.5 + 2.2 / 3.3 + 1 + 0.2 + 0.5 + 0.75 + 0.5 + 0.3
             + 5 / 3.9 + 0.3 + 0.5 + 0.8 + 0.5 + 0.625 + 0.5 + 0.2) / len(EXPECTED)
HAND_TOP = (5 / 3.9, 1.0, 0.8)  # D_FPL, D_C, D_TR
HAND = {
    "mean": HAND_MEAN,
    "top3": sum(HAND_TOP) / 3,
    "quadratic": sum(v * v for v in HAND_TOP),
    "max": 5 / 3.9,
}


def test_hand_values_are_what_the_comments_say():
    assert EXPECTED["D_H"] == pytest.approx(0.378807, abs=1e-6)
    assert EXPECTED["D_FPL"] == pytest.approx(1.282051, abs=1e-6)
    assert HAND_MEAN == pytest.approx(9.502525 / len(EXPECTED), abs=1e-6)


@pytest.mark.parametrize("method", ["mean", "top3", "quadratic", "max"])
def test_seventeen_measures_regions_and_aggregates(run, logs, method):
    result, rec = run.json("--aggregate", method, logs["h5"])
    assert result.exit_code == 0, result.stderr
    assert rec["schema"] == "canonical"
    measures = rec["measures"]
    assert list(measures) == list(EXPECTED)
    for mid, value in EXPECTED.items():
        assert measures[mid]["available"], mid
        assert measures[mid]["value"] == pytest.approx(value, rel=1e-9), mid
        if mid in REGION_OF:
            assert measures[mid]["region"] == REGION_OF[mid]
        else:
            assert measures[mid]["region"] == "legs"
    assert rec["aggregate"] == {"method": method, "value": pytest.approx(HAND[method], rel=1e-9),
                                "covers": 17, "of": 17}  # the hand-checked log supplies all seventeen
    assert rec["aggregates"] == pytest.approx(HAND, rel=1e-9)
    assert rec["regions"] == pytest.approx({
        "head": EXPECTED["D_H"], "neck": 2.2 / 3.3, "chest": 1.0, "pelvis": 0.2,
        "arms": 0.75, "legs": 5 / 3.9, "feet": 0.5}, rel=1e-9)


def test_peaks_units_and_windows(run, logs):
    _, rec = run.json(logs["h5"])
    m = rec["measures"]
    assert m["D_H"]["unit"] == "HIC" and m["D_H"]["peak"] == pytest.approx(0.015 * 50 ** 2.5, rel=1e-9)
    assert m["D_H"]["window"][1] - m["D_H"]["window"][0] == pytest.approx(0.015)
    assert m["D_C"]["unit"] == "g" and m["D_C"]["peak"] == pytest.approx(60.0, rel=1e-9)
    t0, t1 = m["D_C"]["window"]
    assert 0.2 - 1e-9 <= t0 and t1 <= 0.4 + 1e-9 and t1 - t0 == pytest.approx(0.003)
    assert m["D_NC"]["peak"] == pytest.approx(2.0) and m["D_NC"]["window"][1] <= 0.5 + 1e-9
    assert m["D_NT"]["peak"] == pytest.approx(2.2) and m["D_NT"]["window"][0] >= 0.5 - 1e-9
    assert m["D_FPL"]["unit"] == "kN" and m["D_FPL"]["peak"] == pytest.approx(5.0)
    assert any("assumed" in n for n in m["D_WR"]["notes"])


def test_table_shows_measures_regions_and_aggregate(run, logs):
    result = run("--aggregate", "top3", logs["h5"])
    assert result.exit_code == 0
    out = result.stdout
    lines = {line.split()[0]: line for line in out.splitlines()[2:] if line.strip().startswith("D_")}
    assert set(lines) == set(EXPECTED)  # every measure of the log, each available
    assert "1.000*" in lines["D_C"] and "60.000" in lines["D_C"]
    assert "1.282*" in lines["D_FPL"]
    assert "*" not in lines["D_TR"]  # 0.8 is below the IARV
    assert "265.2" in lines["D_H"] and "HIC" in lines["D_H"]
    assert "regions: head 0.379  neck 0.667  chest 1.000*" in out
    assert "aggregate top3: 1.027*" in out
