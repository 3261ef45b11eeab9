"""The measure catalogue: a measure declared once, from outside the package, is scored,
overridable in a schema, listed by --criteria and present in every output; what the
catalogue derives (ids, regions, availability, the JSON Schema's criteria keys)."""

from __future__ import annotations

import csv
import io

import numpy as np
import pytest

from injurycli import score_arrays
from injurycli.core import catalogue
from injurycli.core.catalogue import Defaults, Measure, Needs
from injurycli.core.errors import CriteriaError, SchemaError
from injurycli.core.inputs import JOINT_ROLES
from injurycli.core.reduction import Peak, Reduction
from injurycli.files.schema import json_schema, parse_schema
from logmaker import G

# A reduction the package does not have: the largest sample, wherever it is.
PEAK_SAMPLE = Reduction("peak-sample", lambda t, v, w, o: Peak(float(v.max()), float(t[v.argmax()]),
                                                                 float(t[v.argmax()])))


def chest_g(ch):
    """|a_chest| in g, written here from the definition, not taken from the package."""
    a = ch.segments["chest"].acceleration
    return np.sqrt((a ** 2).sum(axis=1)) / G


OUTSIDE = Measure("D_XP", region="torso", unit="g", signal=chest_g, needs=Needs(acceleration=("chest",)),
                  reduction=PEAK_SAMPLE,
                  criteria=Defaults(window=0.003, iarv=40.0, description="Peak chest acceleration",
                                    source="a test"))


@pytest.fixture
def outside():
    catalogue.register(OUTSIDE)
    yield OUTSIDE
    catalogue.unregister(OUTSIDE.id)


def test_an_outside_measure_is_scored_with_its_own_reduction(outside):
    t = np.arange(0, 0.05, 1e-4)
    a = np.zeros((t.size, 3))
    a[:, 2] = 10 * G
    a[250, 2] = 90 * G  # one sample: the peak sample is 90 g; a 3 ms window averages far less
    r = score_arrays(t, {"chest": {"acceleration": a}})
    m = r.measures["D_XP"]
    assert list(r.measures)[-1] == "D_XP" and m.region == "torso" and m.unit == "g"
    assert m.peak == pytest.approx(90.0, rel=1e-12) and m.value == pytest.approx(90 / 40, rel=1e-12)
    assert m.window == (pytest.approx(t[250]), pytest.approx(t[250]))
    assert r.measures["D_C"].peak < 20  # the bundled chest measure keeps its windowed average
    assert r.regions["torso"] == pytest.approx(90 / 40)
    assert r.aggregates["max"] == pytest.approx(90 / 40)
    # Availability comes from its needs, with a reason code.
    r = score_arrays(t, {"head": {"acceleration": a}})
    assert r.measures["D_XP"].why.code == "missing-segment" and r.measures["D_XP"].why.role == "chest"
    assert r.measures["D_XP"].reason == "no segment chest in schema"


def test_an_outside_measure_through_the_cli(outside, run, logs, tmp_path):
    # small log: chest constant 30 g; default IARV 40.
    result, rec = run.json(logs["small"])
    assert result.exit_code == 0, result.stderr
    m = rec["measures"]["D_XP"]
    assert m["available"] and m["peak"] == pytest.approx(30.0) and m["value"] == pytest.approx(0.75)
    assert rec["regions"]["torso"] == pytest.approx(0.75)
    # Overridable in a schema's criteria.
    schema = tmp_path / "s.yaml"
    schema.write_text("segments: {head: {body: head}, chest: {body: chest}}\n"
                      "criteria: {D_XP: {iarv: 60}}\n")
    _, rec = run.json("--schema", schema, logs["small"])
    assert rec["measures"]["D_XP"]["value"] == pytest.approx(0.5)
    assert rec["measures"]["D_XP"]["iarv"] == 60
    # Listed by --criteria (table and JSON), with its schema override.
    listing = run("--criteria").stdout.splitlines()
    assert listing[-2].split()[:5] == ["D_XP", "torso", "g", "0.003", "40.0"]
    _, recs = run.json("--criteria", "--schema", schema)
    assert recs[-1]["id"] == "D_XP" and recs[-1]["iarv"] == 60
    # The table and the csv have it too.
    assert any(line.split()[:2] == ["D_XP", "torso"] for line in run(logs["small"]).stdout.splitlines())
    rows = list(csv.DictReader(io.StringIO(run("-f", "csv", logs["small"]).stdout)))
    assert float(rows[0]["D_XP"]) == pytest.approx(0.75) and float(rows[0]["torso"]) == pytest.approx(0.75)


def test_a_schema_cannot_override_a_measure_that_is_not_in_the_catalogue():
    with pytest.raises(SchemaError, match=r"criteria\.D_XP: unknown measure"):
        parse_schema("segments: {chest: {body: c}}\ncriteria: {D_XP: {iarv: 60}}\n")


def test_the_json_schema_lists_exactly_the_catalogue(outside):
    keys = json_schema()["properties"]["criteria"]["properties"]
    assert [k for k in keys if k != "hic"] == list(catalogue.every_id())
    assert "D_XP" in keys and "HIC36" in keys  # the sets' measures may be overridden too
    assert [k for k in catalogue.every_id() if k in catalogue.ids()] == list(catalogue.ids())


def test_registering_checks_the_declaration(outside):
    with pytest.raises(CriteriaError, match="already in the catalogue"):
        catalogue.register(OUTSIDE)
    with pytest.raises(CriteriaError, match="default iarv must be a finite number > 0"):
        catalogue.register(Measure("D_BAD", "torso", "g", chest_g, Needs(), criteria=Defaults(0.01, -1.0)))
    with pytest.raises(CriteriaError, match="no default criteria"):
        catalogue.register(Measure("D_NONE", "torso", "g", chest_g, Needs()))
    assert "D_BAD" not in catalogue.ids() and "D_NONE" not in catalogue.ids()


def test_what_the_catalogue_derives():
    ms = catalogue.measures()
    assert catalogue.ids() == tuple(m.id for m in ms)
    assert len(set(catalogue.ids())) == len(ms)
    # Regions in order of first measure; every measure's region among them.
    regions = catalogue.regions()
    assert len(set(regions)) == len(regions) and {m.region for m in ms} == set(regions)
    firsts = [next(i for i, m in enumerate(ms) if m.region == r) for r in regions]
    assert firsts == sorted(firsts)
    # Every bundled measure has its default criteria row, and the data has no row without a measure.
    assert set(catalogue.bundled_criteria()) <= set(catalogue.ids())
    assert all(m.defaults.window > 0 and m.defaults.iarv > 0 for m in ms)
    # The legs' orientations are needed (femur and tibia); the head's is not (only for the neck axis).
    assert {"upper_leg_l", "lower_leg_r"} <= set(catalogue.oriented_segments())
    assert "head" not in catalogue.oriented_segments() and catalogue.axis_joints() == ("neck",)


def test_every_measure_is_unavailable_with_a_reason_on_an_empty_character():
    t = np.arange(0, 0.05, 1e-4)
    r = score_arrays(t, {})
    for m in catalogue.measures():
        why = r.measures[m.id].why
        assert why.code in ("missing-segment", "missing-joint"), (m.id, why)
        around = tuple(s for j in m.needs.joints for s in JOINT_ROLES[j])
        assert why.role in m.needs.segments + m.needs.joints + around, (m.id, why)
