"""Saying what a number covers, and warning when a schema may not be the log's."""

from __future__ import annotations

import csv
import io
import warnings
from pathlib import Path

import numpy as np
import pytest

from conftest import errors, stderr_lines
from injurycli import InjuryWarning, score_arrays, score_file
from logmaker import G, small_log, write_h5

SAMPLE = Path(__file__).resolve().parents[1] / "samples" / "head_first.h5"


def test_covers_counts_the_measures_the_aggregates_are_over(run, logs, tmp_path):
    # the small log: a head and a chest, so D_H and D_C of seventeen
    result, rec = run.json(logs["small"])
    assert rec["aggregate"]["covers"] == 2 and rec["aggregate"]["of"] == 17
    assert rec["aggregates"]["mean"] == pytest.approx((0.015 * 20 ** 2.5 / 700 + 0.5) / 2)
    table = run(logs["small"]).stdout
    assert "; over 2 of 17 measures)" in table.splitlines()[-1]
    rows = list(csv.DictReader(io.StringIO(run("-f", "csv", logs["small"], logs["h5"]).stdout)))
    assert [(r["covers"], r["of"]) for r in rows] == [("2", "17"), ("17", "17")]


def test_of_leaves_out_disabled_measures(tmp_path):
    t = np.arange(401) * 5e-4
    a = np.tile([0, 0, 30 * G], (401, 1))
    r = score_arrays(t, {"chest": {"acceleration": a}, "pelvis": {"acceleration": a}},
                     criteria={"D_PE": {"enabled": False}, "D_H": {"enabled": False}})
    assert (r.covers, r.of) == (1, 15)
    assert r.to_dict()["aggregate"]["covers"] == 1


def test_an_explicit_schema_reading_few_channels_is_loud(run):
    import h5py

    with h5py.File(SAMPLE, "r") as f:  # 13 bodies x 3 channels, 7 joints x 2 forces and 2 moments
        total = sum(len(f["bodies"][b]) for b in f["bodies"]) + sum(len(f["joints"][j]) for j in f["joints"])
    assert total == 13 * 3 + 7 * 4
    # canonical maps the head's three channels and the neck's two forces and two moments
    with pytest.warns(InjuryWarning, match=f"schema 'canonical' reads 7 of the log's {total} channels"):
        report = score_file(SAMPLE, schema="canonical")
    assert (report.covers, report.of) == (3, 17)
    assert any(f"reads 7 of the log's {total} channels" in w for w in report.warnings)
    result = run("--schema", "canonical", SAMPLE)
    line = (f"injury-score: warning: {SAMPLE}: schema 'canonical' reads 7 of the log's {total} channels (is it this "
            "log's schema?); the log carries its own schema, which the schema given overrides")
    assert line in stderr_lines(result)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        assert score_file(SAMPLE).covers == 17  # its own schema: no warning


def test_the_log_named_schema_is_mentioned_when_overridden(run, tmp_path):
    log = small_log()
    log["attrs"] = {"schema": "canonical"}
    log["bodies"]["extra1"] = {"acceleration": np.zeros((401, 3))}
    log["bodies"]["extra2"] = {"acceleration": np.zeros((401, 3))}
    path = write_h5(tmp_path / "named.h5", log)
    schema = tmp_path / "head.yaml"
    schema.write_text("name: head-only\nsegments: {head: {body: head}}\n")
    result = run("--schema", schema, path)
    assert (f"injury-score: warning: {path}: schema 'head-only' reads 2 of the log's 5 channels (is it this "
            "log's schema?); the log names schema 'canonical', which the schema given overrides") \
        in stderr_lines(result)


def test_two_roles_on_one_body_is_a_warning(run, logs, tmp_path):
    schema = tmp_path / "twice.yaml"
    schema.write_text("segments: {head: {body: head}, chest: {body: head}}\n")
    result = run("--schema", schema, logs["small"])
    assert result.exit_code == 0
    assert (f"injury-score: warning: {logs['small']}: segments head and chest are one body "
            "(bodies/head/acceleration): one body cannot play two roles, so one of them is mapped wrongly") \
        in stderr_lines(result)


def test_an_unknown_body_name_gets_one_line_with_a_suggestion(run, logs, tmp_path):
    schema = tmp_path / "typo.yaml"
    schema.write_text("segments: {head: {body: hed}, chest: {body: chest}}\n")
    result = run("--schema", schema, logs["small"])
    assert result.exit_code == 2
    assert stderr_lines(result) == [f"injury-score: {logs['small']}: bodies/hed/acceleration: missing channel "
                                    "(did you mean 'bodies/head/acceleration'?)"]


def test_no_suggestion_for_a_name_that_is_nothing_alike(run, logs, tmp_path):
    schema = tmp_path / "torso.yaml"
    schema.write_text("segments: {head: {body: head}, chest: {body: torso}}\n")
    result = run("--schema", schema, logs["small"])
    assert errors(result) == [f"injury-score: {logs['small']}: bodies/torso/acceleration: missing channel (the "
                              "log has: bodies/chest/acceleration, bodies/head/acceleration, "
                              "bodies/head/orientation, time)"]


def test_an_absent_role_of_a_lenient_schema_gets_a_suggestion(run, tmp_path):
    log = small_log()
    log["bodies"]["Head"] = log["bodies"].pop("head")
    path = write_h5(tmp_path / "Head.h5", log)
    result = run(path)
    warning = next(line for line in stderr_lines(result) if "not in the log" in line)
    assert "head (did you mean 'bodies/Head/acceleration'?), pelvis," in warning
    assert warning.count("did you mean") == 1
