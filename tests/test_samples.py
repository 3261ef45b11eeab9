"""The bundled sample logs score with no flags, agree across formats, and behave as the paper says."""

from __future__ import annotations

from pathlib import Path

import pytest

from injurycli import score_file
from injurycli.core import catalogue

SAMPLES = Path(__file__).resolve().parent.parent / "samples"


@pytest.fixture(scope="module")
def reports():
    return {p.name: score_file(p) for p in sorted(SAMPLES.glob("*.h5")) + sorted(SAMPLES.glob("*.csv.gz"))}


def test_samples_carry_their_schema_and_every_measure_is_available(reports):
    assert {"head_first.h5", "feet_first.h5", "back_first.h5", "feet_first.csv.gz"} <= set(reports)
    for name, r in reports.items():
        assert r.schema == "cmu-humanoid", name
        assert not any("assuming" in w for w in r.warnings), (name, r.warnings)
        assert [m for m in catalogue.ids() if not r.measures[m].available] == [], name


def test_hdf5_and_csv_of_the_same_fall_score_the_same(reports):
    a = reports["feet_first.h5"].to_dict()
    b = reports["feet_first.csv.gz"].to_dict()
    a.pop("file")
    b.pop("file")
    assert a == b


def test_samples_behave_as_the_paper_reports(reports):
    head = reports["head_first.h5"].available()
    assert max(head, key=head.get) == "D_NC"
    feet, back = reports["feet_first.h5"], reports["back_first.h5"]
    for m in ("D_AL", "D_AR"):
        assert feet.measures[m].value > 3 * back.measures[m].value


def test_samples_are_small():
    assert sum(p.stat().st_size for p in SAMPLES.iterdir()) < 8e6
