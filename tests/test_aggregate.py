"""Regions and aggregates over hand-made measure sets."""

from __future__ import annotations

import json

import numpy as np
import pytest

from injurycli import score_arrays
from injurycli.core.aggregate import aggregates, regions

G = 9.80665


def test_aggregates_by_hand():
    v = [0.2, 1.6, 0.4, 0.9, 0.1]
    a = aggregates(v)
    assert a["mean"] == pytest.approx(3.2 / 5)
    assert a["top3"] == pytest.approx((1.6 + 0.9 + 0.4) / 3)
    assert a["quadratic"] == pytest.approx(1.6 ** 2 + 0.9 ** 2 + 0.4 ** 2)
    assert a["max"] == 1.6


def test_fewer_than_three_measures_use_those_there_are():
    a = aggregates([0.5, 2.0])
    assert a["top3"] == pytest.approx(1.25)
    assert a["quadratic"] == pytest.approx(4.25)
    assert aggregates([]) == {"mean": None, "top3": None, "quadratic": None, "max": None}


def test_regions_take_the_largest_member():
    region_of = {"D_NC": "neck", "D_NT": "neck", "D_FAL": "legs", "D_AR": "legs", "D_H": "head"}
    r = regions({"D_NC": 0.3, "D_NT": 0.7, "D_FAL": 0.2, "D_AR": 1.1}, region_of, ["head", "neck", "legs"])
    assert r == {"head": None, "neck": 0.7, "legs": 1.1}


def test_unavailable_measures_are_left_out_of_every_aggregate():
    t = np.arange(601) * 1e-4
    lvl = np.zeros(601)
    lvl[200:301] = 1.0
    segs = {"chest": {"acceleration": np.outer(lvl, [0, 0, 30 * G])},     # D_C 0.5
            "pelvis": {"acceleration": np.outer(lvl, [0, 0, 195 * G])},   # D_PE 1.5
            "foot_l": {"acceleration": np.outer(lvl, [0, 0, 15 * G])}}    # D_PL 0.1
    r = score_arrays(t, segs, aggregate="top3")
    assert r.measures["D_H"].available is False
    assert r.aggregates["mean"] == pytest.approx((0.5 + 1.5 + 0.1) / 3, rel=1e-9)
    assert r.value == pytest.approx((0.5 + 1.5 + 0.1) / 3, rel=1e-9)
    assert r.aggregates["quadratic"] == pytest.approx(0.25 + 2.25 + 0.01, rel=1e-9)
    assert r.aggregates["max"] == pytest.approx(1.5, rel=1e-9)
    assert r.regions["pelvis"] == pytest.approx(1.5, rel=1e-9)
    assert r.regions["feet"] == pytest.approx(0.1, rel=1e-9)
    assert r.regions["head"] is None
    d = json.loads(json.dumps(r.to_dict()))
    assert d["aggregate"] == {"method": "top3", "value": pytest.approx(0.7, rel=1e-9), "covers": 3, "of": 17}
    assert set(d["aggregates"]) == {"mean", "top3", "quadratic", "max"}
    assert d["measures"]["D_H"] == {"value": None, "region": "head", "available": False,
                                    "reason": "no segment head in schema",
                                    "reason_code": "missing-segment"}
    m = d["measures"]["D_C"]
    assert m["unit"] == "g" and m["iarv"] == 60 and m["available"] is True
    assert m["peak"] == pytest.approx(30.0) and m["window"][1] - m["window"][0] == pytest.approx(0.003)
    assert r.with_method("max").value == pytest.approx(1.5, rel=1e-9)
