"""Bounded cost and honest blame: YAML bounds, schema files, plausibility of a log's values."""

from __future__ import annotations

import os

import numpy as np
import pytest

from conftest import errors
from injurycli.core.errors import InputArrayError, LogError, SchemaError
from injurycli.core.plausible import bounds, check_plausible
from injurycli.core.scoring import score_arrays
from injurycli.files.schema import load_schema, parse_schema
from injurycli.files.yamlio import MAX_DEPTH, MAX_NODES, MAX_TEXT, load_yaml
from logmaker import G, small_log, write_csv, write_h5

SEGMENTS = "segments: {head: {body: head}, chest: {body: chest}}\n"


def alias_bomb(levels: int = 9, width: int = 10) -> str:
    """The "billion laughs": each level a list of ``width`` aliases of the one before."""
    lines = ["l0: &l0 [" + ", ".join(["lol"] * width) + "]"]
    for k in range(1, levels):
        lines.append(f"l{k}: &l{k} [" + ", ".join([f"*l{k - 1}"] * width) + "]")
    return "\n".join(lines) + "\n"


# --------------------------------------------------------------------------- YAML


def test_an_alias_bomb_is_refused():
    with pytest.raises(SchemaError, match=f"aliases expand to more than {MAX_NODES} nodes"):
        parse_schema(alias_bomb() + SEGMENTS, source="bomb.yaml")  # 10^9 nodes if expanded


def test_aliases_that_expand_a_little_are_fine():
    assert load_yaml("a: &x [1, 2]\nb: *x\nc: *x") == {"a": [1, 2], "b": [1, 2], "c": [1, 2]}
    # 3 + 1 nodes, then 3 times that plus 1 per level: 121 in all
    assert load_yaml(alias_bomb(levels=4, width=3))["l3"][0][0][0] == ["lol"] * 3


@pytest.mark.parametrize("text", ["[" * 5000 + "]" * 5000, "a:\n" + "".join(" " * k + "- \n" for k in range(1, 200))])
def test_deep_nesting_is_invalid_yaml_not_a_recursion_error(text):
    with pytest.raises(SchemaError, match=f"nested deeper than {MAX_DEPTH} levels"):
        parse_schema(text, source="deep.yaml")


@pytest.mark.parametrize("text", ["[" * 3000, "a: " + "{b: [" * 40, "x: '" + "[" * 65 + "'"])
def test_a_run_of_open_brackets_is_refused_before_yaml_scans_it(text, monkeypatch):
    # PyYAML's scanner reads such a run ahead of the composer's depth check, at a cost growing
    # with the square of its length: the text is refused before a loader is made
    import injurycli.files.yamlio as yamlio

    def no_loader(*args, **kwargs):
        raise AssertionError("the text reached PyYAML")

    monkeypatch.setattr(yamlio._BoundedLoader, "__init__", no_loader)
    with pytest.raises(SchemaError, match=f"nested deeper than {MAX_DEPTH} levels"):
        parse_schema(text, source="brackets.yaml")


def test_brackets_that_close_do_not_add_up_and_stray_closers_do_not_hide_opens():
    assert load_yaml("a: [" + ", ".join(["[1]"] * 1000) + "]") == {"a": [[1]] * 1000}
    with pytest.raises(Exception, match=f"nested deeper than {MAX_DEPTH} levels"):
        load_yaml("]" * 100 + "[" * (MAX_DEPTH + 1))


def test_nesting_up_to_the_bound_is_fine():
    assert load_yaml("[" * MAX_DEPTH + "]" * MAX_DEPTH) is not None


def test_schema_text_has_a_size_limit():
    text = SEGMENTS + "description: " + "x" * MAX_TEXT + "\n"
    with pytest.raises(SchemaError, match=f"more than the {MAX_TEXT} allowed"):
        parse_schema(text, source="big.yaml")


def test_a_log_schema_attribute_bomb_is_that_logs_error(run, tmp_path):
    log = small_log()
    log["attrs"] = {"schema": alias_bomb() + SEGMENTS}
    path = write_h5(tmp_path / "bomb.h5", log)
    result = run(path)
    assert result.exit_code == 2
    assert errors(result) == [f"injury-score: {path} (schema attribute): line 5, column 5: invalid YAML: "
                              f"aliases expand to more than {MAX_NODES} nodes"]


def test_a_deeply_nested_csv_comment_is_a_plain_comment(run, tmp_path):
    path = write_csv(tmp_path / "deep.csv", small_log())
    path.write_text("# note: " + "[" * 3000 + "\n" + path.read_text())
    result = run("--schema", "canonical", path)
    assert result.exit_code == 0


# --------------------------------------------------------------------------- schema files


@pytest.mark.skipif(not os.path.exists("/dev/zero"), reason="needs /dev/zero (POSIX)")
def test_a_schema_path_must_be_a_regular_file(run, logs, tmp_path):
    result = run("--schema", "/dev/zero", logs["small"])  # unbounded, once read to the end
    assert result.exit_code == 2
    assert errors(result) == ["injury-score: /dev/zero: not a regular file (a schema is a YAML file)"]
    fifo = tmp_path / "fifo"
    os.mkfifo(fifo)  # opening it for reading would wait for a writer forever
    with pytest.raises(SchemaError, match="not a regular file"):
        load_schema(str(fifo))


def test_a_schema_file_has_a_size_limit(tmp_path):
    big = tmp_path / "big.yaml"
    big.write_text(SEGMENTS + "#" * MAX_TEXT)
    with pytest.raises(SchemaError, match=f"more than the {MAX_TEXT} a schema may have"):
        load_schema(big)


def test_a_nan_mass_is_the_schemas_fault(run, logs, tmp_path):
    schema = tmp_path / "nan.yaml"
    schema.write_text("segments: {head: {body: head, mass: .nan}, chest: {body: chest}}\n")
    result = run("--schema", schema, logs["small"])
    assert result.exit_code == 2
    assert errors(result) == [f"injury-score: {schema}: segments.head.mass: must be finite, found nan"]


def test_a_schema_that_disables_every_measure_is_the_schemas_error(run, logs, tmp_path):
    from injurycli.core import catalogue

    schema = tmp_path / "off.yaml"
    off = ", ".join(f"{m}: {{enabled: false}}" for m in catalogue.ids())
    schema.write_text(f"missing_roles: unavailable\n{SEGMENTS}criteria: {{{off}}}\n")
    result = run("--schema", schema, logs["small"])
    assert result.exit_code == 2
    assert errors(result) == [f"injury-score: {schema}: criteria: every measure is disabled, "
                              "so there is nothing to score"]


# --------------------------------------------------------------------------- plausibility


def test_the_bounds_are_the_criteria_datas():
    import tomllib
    from importlib import resources

    data = tomllib.loads(resources.files("injurycli").joinpath("data/criteria.toml").read_text("utf-8"))
    assert bounds() == {k: float(v) for k, v in data["plausibility"].items()}
    assert bounds()["acceleration"] / G > 1e6 > 1e5  # well past any usable engine output


def test_check_plausible_names_the_first_bad_sample():
    t = np.array([0.0, 0.5, 1.0])
    with pytest.raises(InputArrayError, match=r"implausible force -2e\+09 N at sample 1 \(t = 0.5 s\)"):
        check_plausible(np.array([[0, 0, 1.0], [-2e9, 0, 0], [3e9, 0, 0]]), "force", time=t, key="f")
    check_plausible(np.full((3, 3), bounds()["force"]), "force", time=t)  # at the bound is fine


@pytest.mark.parametrize("value", [1e300, 1e160, 1e30, 1.1e7, -5e8])
@pytest.mark.parametrize("fmt", ["h5", "csv"])
def test_a_huge_finite_sample_is_rejected_naming_file_channel_sample_and_time(run, tmp_path, value, fmt):
    log = small_log()
    log["bodies"]["head"]["acceleration"][100, 2] = value
    path = (write_h5 if fmt == "h5" else write_csv)(tmp_path / f"huge.{fmt}", log)
    result = run("--fail-above", "0", path)  # silently passing the gate is what this guards against
    assert result.exit_code == 2
    assert errors(result) == [f"injury-score: {path}: bodies/head/acceleration: implausible acceleration "
                              f"{value:.6g} m/s² at sample 100 (t = 0.05 s): beyond the bound of 1e+07 m/s² "
                              "(criteria data, [plausibility])"]


def test_the_bound_applies_in_si_after_the_schemas_units(run, tmp_path):
    log = small_log()
    log["bodies"]["head"]["acceleration"][:, 2] = 2e6  # 2e6 g is 1.96e7 m/s²: past the bound
    path = write_h5(tmp_path / "g.h5", log)
    schema = tmp_path / "g.yaml"
    schema.write_text("units: {acceleration: g}\n" + SEGMENTS)
    result = run("--schema", schema, path)
    assert result.exit_code == 2 and "implausible acceleration 1.96133e+07 m/s²" in result.stderr
    schema.write_text("units: {acceleration: mm/s^2}\n" + SEGMENTS)  # 2e6 mm/s² = 2000 m/s²: fine
    assert run("--schema", schema, path).exit_code == 0


def test_an_implausible_segment_mass_is_rejected(run, tmp_path):
    log = small_log()
    log["bodies"]["head"]["attrs"] = {"mass": 1e12}
    path = write_h5(tmp_path / "m.h5", log)
    result = run(path)
    assert result.exit_code == 2
    assert "bodies/head (mass): implausible mass 1e+12 kg: beyond the bound of 1e+06 kg" in result.stderr


def test_huge_quaternion_components_are_one_clean_error():
    from injurycli.files.logcheck import check_quaternions

    q = np.array([[1.0, 0, 0, 0], [1e200, 0, 0, 0]])
    with pytest.raises(LogError, match=r"\|q\| = more than 2, a component 1e\+200\) at sample 1"):
        with np.errstate(all="raise"):
            check_quaternions(q, np.array([0.0, 1.0]), file="x.h5", key="o")


# --------------------------------------------------------------------------- no NaN or infinity in a report


def test_score_arrays_applies_the_bounds_too():
    t = np.arange(401) * 5e-4
    a = np.zeros((401, 3))
    a[7, 1] = 2e7
    with pytest.raises(InputArrayError, match=r"segments.chest.acceleration: implausible acceleration 2e\+07"):
        score_arrays(t, {"chest": {"acceleration": a}})
    f = np.zeros((401, 3))
    f[3, 0] = -5e9
    segs = {"head": {"acceleration": np.zeros((401, 3))}, "chest": {"acceleration": np.zeros((401, 3))}}
    with pytest.raises(InputArrayError, match=r"joints.neck.force_on_child: implausible force -5e\+09 N at sample 3"):
        score_arrays(t, segs, {"neck": {"force_on_child": f}})


def test_a_huge_long_axis_is_only_a_direction():
    t = np.arange(401) * 5e-4
    a = np.tile([0.0, 0.0, 1000.0], (401, 1))
    q = np.tile([1.0, 0, 0, 0], (401, 1))
    leg = {"acceleration": a, "orientation": q, "mass": 4.0}
    with np.errstate(all="raise"):
        big = score_arrays(t, {"lower_leg_l": {**leg, "long_axis": [0, 0, 1e200]}})
    unit = score_arrays(t, {"lower_leg_l": {**leg, "long_axis": [0, 0, 1]}})
    assert big.measures["D_TL"].value == unit.measures["D_TL"].value == pytest.approx(4 * 1000 / 1000 / 8.0)


def test_a_tiny_iarv_is_an_error_not_an_infinite_score(run, logs, tmp_path):
    schema = tmp_path / "tiny.yaml"
    schema.write_text(SEGMENTS + "missing_roles: unavailable\ncriteria: {D_C: {iarv: 1e-320}}\n")
    result = run("-f", "json", "--schema", schema, "--fail-above", "0", logs["small"])
    assert result.exit_code == 2
    assert "NaN" not in result.stdout and "Infinity" not in result.stdout
    assert errors(result) == [f"injury-score: {logs['small']}: criteria.D_C: the value is not a finite number "
                              "(peak 30 g, IARV 9.99989e-321): the IARV is too small"]
    schema.write_text(SEGMENTS + "missing_roles: unavailable\ncriteria: {D_C: {iarv: 1e-306}, D_H: {iarv: 1e-306}}\n")
    result = run("--schema", schema, logs["small"])
    assert result.exit_code == 2
    assert "criteria: the quadratic aggregate is not a finite number" in errors(result)[0]


def test_json_output_is_strict(run, logs):
    import json

    from injurycli.cli.render import to_json, to_ndjson_line

    with pytest.raises(ValueError, match="Out of range float values are not JSON compliant"):
        to_json([{"value": float("nan")}], several=False)
    with pytest.raises(ValueError):
        to_ndjson_line({"value": float("inf")})

    def refuse(name):
        raise AssertionError(f"non-strict constant {name}")

    result = run("-f", "json", logs["h5"], logs["small"])
    json.loads(result.stdout, parse_constant=refuse)


def test_a_step_of_1e300_seconds_scores_without_numpy_warnings(run, tmp_path):
    """Found by the long fuzz run: the HIC's tile bound divided by a step**1.5 that underflowed."""
    log = small_log()
    t = log["time"].copy()
    t[1] = 1e-300  # strictly increasing still
    log["time"] = t
    path = write_h5(tmp_path / "tiny-step.h5", log)
    result, rec = run.json(path)
    assert result.exit_code == 0  # a numpy warning would be exit 3 (the command makes them errors)
    # a constant 20 g head over a 0.2 s log: HIC15 = 0.015 s * 20^2.5, D_H = that / 700
    assert rec["measures"]["D_H"]["peak"] == pytest.approx(0.015 * 20 ** 2.5, rel=1e-9)
