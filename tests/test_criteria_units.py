"""Criteria in a schema are in the schema's units (or carry their own), and a window the log
cannot hold is an error, not a silent reinterpretation."""

from __future__ import annotations

import numpy as np
import pytest

from injurycli import score_arrays
from injurycli.core.errors import CriteriaError
from injurycli.core.hic import hic
from injurycli.files.schema import parse_schema
from logmaker import G, write_h5

SQUARE_DT = 1e-4


def square_head_log(tmp_path, time_unit: str = "s"):
    """100 g held for 201 samples at 10 kHz: HIC15 = 1500, HIC36 = 2000 (hand: 100^2.5 x 0.02 s).
    Time is written in ``time_unit`` (the schema's units.time)."""
    n = 1001
    t = np.arange(n) * SQUARE_DT * (1000.0 if time_unit == "ms" else 1.0)
    a = np.zeros((n, 3))
    a[300:501, 2] = 100 * G
    return write_h5(tmp_path / "square.h5", {"time": t, "bodies": {"head": {"acceleration": a}}, "joints": {}})


def schema_text(units: str, window: object) -> str:
    return f"name: s\nunits: {{time: {units}}}\nsegments:\n  head: {{body: head}}\ncriteria:\n  D_H: {{window: {window}}}\n"


@pytest.mark.parametrize("units, window", [("ms", "36"), ("s", "0.036"), ("s", "'36 ms'"), ("ms", "'0.036 s'")])
def test_a_window_is_in_the_schema_time_unit_or_its_own(run, tmp_path, units, window):
    log = square_head_log(tmp_path, units)
    schema = tmp_path / "s.yaml"
    schema.write_text(schema_text(units, window))
    result, record = run.json("--schema", schema, log)
    assert result.exit_code == 0, result.stderr
    d_h = record["measures"]["D_H"]
    assert d_h["window_length"] == pytest.approx(0.036)
    assert d_h["peak"] == pytest.approx(100 ** 2.5 * 0.020, rel=1e-12)  # the whole 20 ms pulse


def test_a_window_in_the_wrong_unit_is_an_error(run, tmp_path):
    log = square_head_log(tmp_path)
    schema = tmp_path / "s.yaml"
    schema.write_text(schema_text("s", "36"))  # 36 s, meant as ms: the log is 0.1 s long
    result = run("--schema", schema, log)
    assert result.exit_code == 2
    assert "square.h5: criteria.D_H.window: window 36 s is longer than the log (0.1 s)" in result.stderr
    schema.write_text(schema_text("s", "'0.015 ms'"))  # 15 us: shorter than the 0.1 ms step
    result = run("--schema", schema, log)
    assert result.exit_code == 2
    assert "criteria.D_H.window: window 1.5e-05 s is shorter than the log's step (0.0001 s)" in result.stderr


def test_score_arrays_checks_windows_in_seconds():
    t = np.arange(101) * 1e-3
    a = np.zeros((101, 3))
    with pytest.raises(CriteriaError, match="criteria.D_C.window: window 3 s is longer than the log"):
        score_arrays(t, {"chest": {"acceleration": a}}, criteria={"D_C": {"window": 3}})
    # the default windows keep the short-log rule of docs/model.md §2: a warning, not an error
    r = score_arrays(t[:3], {"chest": {"acceleration": a[:3]}})
    assert any("shorter than the 0.003 s window" in w for w in r.warnings)


def test_iarv_with_a_unit():
    s = parse_schema("segments: {head: {body: h}}\ncriteria:\n  D_NC: {iarv: '4000 N'}\n  D_C: {iarv: '588.399 m/s^2'}\n",
                     source="x.yaml")
    assert s.criteria["D_NC"] == {"iarv": pytest.approx(4.0)}
    assert s.criteria["D_C"] == {"iarv": pytest.approx(60.0, rel=1e-6)}


@pytest.mark.parametrize("text, message", [
    ("criteria: {D_H: {iarv: '700 N'}}", "x.yaml: criteria.D_H.iarv: iarv of a HIC measure is a plain number"),
    ("criteria: {D_NC: {iarv: '4 g'}}", "x.yaml: criteria.D_NC.iarv: unknown force unit 'g'"),
    ("criteria: {D_C: {window: '3 min'}}", "x.yaml: criteria.D_C.window: must be a number > 0 or '<number> <unit>'"),
    ("criteria: {D_C: {window: -3}}", "x.yaml: criteria.D_C.window: must be > 0, found -3"),
])
def test_bad_criteria_values_name_the_key(text, message):
    from injurycli.core.errors import SchemaError

    with pytest.raises(SchemaError) as info:
        parse_schema("segments: {head: {body: h}}\n" + text + "\n", source="x.yaml")
    assert any(p.startswith(message) for p in info.value.problems), info.value.problems


def test_hic15_and_hic36_of_the_square_pulse_by_hand(tmp_path):
    # shared reference (checked): square 100 g for 201 samples at 10 kHz -> HIC15 1500, HIC36 2000
    n = 1001
    t = np.arange(n) * SQUARE_DT
    v = np.zeros(n)
    v[300:501] = 100.0
    assert hic(t, v, 0.015).value == pytest.approx(1500.0, rel=1e-12)
    assert hic(t, v, 0.036).value == pytest.approx(2000.0, rel=1e-12)
