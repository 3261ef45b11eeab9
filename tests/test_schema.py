"""The character schema: the shipped JSON Schema, bundled schemas, every fault
reported at once with file and key path, did-you-mean, and the schema's effect."""

from __future__ import annotations

import json
from dataclasses import replace
from pathlib import Path

import jsonschema
import pytest
import yaml

from conftest import errors
from injurycli.core.errors import SchemaError
from injurycli.files.schema import bundled_schemas, json_schema, load_schema, parse_schema
from logmaker import G, small_log, write_csv, write_h5


def test_json_schema_is_a_valid_draft_2020_12_schema():
    jsonschema.Draft202012Validator.check_schema(json_schema())
    assert json_schema()["$schema"].endswith("2020-12/schema")


@pytest.mark.parametrize("name", sorted(bundled_schemas()))
def test_bundled_schemas_validate_and_load(name):
    data = yaml.safe_load(bundled_schemas()[name].read_text())
    jsonschema.validate(data, json_schema())  # what an editor would check
    assert load_schema(name).name == name


def test_canonical_names_roles_as_themselves_and_takes_masses_from_the_log():
    s = load_schema("canonical")
    assert all(spec.body == role and spec.mass is None for role, spec in s.segments.items())
    assert len(s.segments) == 13 and set(s.joints) == {"neck", "wrist_l", "wrist_r", "knee_l", "knee_r", "ankle_l", "ankle_r"}
    assert s.segment_channel("foot_r", "orientation") == "bodies/foot_r/orientation"
    assert s.joint_channel("ankle_l", "force_on_parent") == "joints/ankle_l/force_on_parent"


def test_load_by_path_and_by_text(tmp_path):
    path = tmp_path / "cmu.yaml"
    path.write_text("name: cmu\nsegments: {head: {body: skull}}\n")
    assert load_schema(path).name == "cmu"
    assert load_schema(str(path)).segment_channel("head", "acceleration") == "bodies/skull/acceleration"
    assert load_schema("segments: {head: {body: skull}}").name == "unnamed"


def test_schema_keeps_its_text_and_the_recorders_joint_bodies(tmp_path):
    text = ("segments: {head: {body: head}, chest: {body: thorax}}\n"
            "joints: {neck: {joint: neck, parent_body: thorax, child_body: upperneck}}\n")
    path = tmp_path / "neck.yaml"
    path.write_text(text)
    neck = load_schema(path).joints["neck"]
    assert (neck.parent_body, neck.child_body) == ("thorax", "upperneck")
    assert load_schema(path).text == text
    assert load_schema("canonical").text == bundled_schemas()["canonical"].read_text()
    plain = load_schema("segments: {head: {body: h}, chest: {body: c}}\njoints: {neck: {joint: n}}")
    assert (plain.joints["neck"].parent_body, plain.joints["neck"].child_body) == (None, None)


def test_unknown_bundled_name_suggests():
    with pytest.raises(SchemaError, match=r"canonicl: no bundled schema or file .*did you mean 'canonical'"):
        load_schema("canonicl")


FAULTS = [
    ("segments: {hed: {body: h}}", "segments.hed: unknown segment role (did you mean 'head'?)"),
    ("segments: {head: {bdy: h}}", "segments.head.bdy: unknown key (did you mean 'body'?)"),
    ("segments: {head: {}}", "segments.head.body: required key missing"),
    ("segmnts: {head: {body: h}}", "segmnts: unknown key (did you mean 'segments'?)"),
    ("segments: {head: {body: h}}\njoints: {nek: {joint: n}}", "joints.nek: unknown joint role (did you mean 'neck'?)"),
    ("segments: {head: {body: h}}\njoints: {neck: {joint: n}}",
     "joints.neck: needs segment chest, which the schema does not map"),
    ("segments: {upper_leg_l: {body: f, mass: -7}}", "segments.upper_leg_l.mass: must be > 0, found -7"),
    ("segments: {upper_leg_l: {body: f, mass: 0}}", "segments.upper_leg_l.mass: must be > 0, found 0"),
    ("segments: {upper_leg_l: {body: f, long_axis: [0, 0, 0]}}", "segments.upper_leg_l.long_axis: must not be zero"),
    ("segments: {chest: {body: c}, head: {body: h}}\njoints: {neck: {joint: n, axis: [0, 0.0, 0]}}",
     "joints.neck.axis: must not be zero"),
    ("segments: {head: {body: h, long_axis: [0, 1]}}", "segments.head.long_axis: must be a list of 3 numbers"),
    ("units: {force: kn}\nsegments: {head: {body: h}}",
     "units.force: must be one of N, kN, lbf, found 'kn' (did you mean 'kN'?)"),
    ("units: {length: m}\nsegments: {head: {body: h}}", "units.length: unknown key"),
    ("quaternion: wxzy\nsegments: {head: {body: h}}", "quaternion: must be one of wxyz, xyzw"),
    ("acceleration: propper\nsegments: {head: {body: h}}", "acceleration: must be one of proper, kinematic, "
                                                           "found 'propper' (did you mean 'proper'?)"),
    ("segments: {head: {body: h}}\ncriteria: {D_CC: {iarv: 1}}", "criteria.D_CC: unknown measure (did you mean 'D_C'?)"),
    ("segments: {head: {body: h}}\ncriteria: {D_C: {iarv: -1}}", "criteria.D_C.iarv: must be > 0, found -1"),
    ("segments: {head: {body: h}}\ncriteria: {D_C: {windw: 0.003}}", "criteria.D_C.windw: unknown key (did you mean 'window'?)"),
    ("segments: {head: {body: h}}\nchannels: {acceleration: acc}", "channels.acceleration: must contain {body}"),
    ("segments: {head: {body: h}}\nchannels: {acceleration: 'a/{bdy}'}", "channels.acceleration: unknown placeholder {bdy}"),
    ("segments: {head: {body: h, columns: {orientation: [a, b, c]}}}",
     "segments.head.columns.orientation: an orientation needs 4 names, found 3"),
    ("segments: [head]", "segments: must be a mapping"),
    ("name: x", "segments: required key missing"),
    ("segments: {head: {body: h}", "line 2, column 1: invalid YAML"),
    ("- a\n- b", "a schema must be a YAML mapping, found a list"),
    ("", "a schema must be a YAML mapping, found an empty document"),
]


@pytest.mark.parametrize("text, message", FAULTS, ids=[m.split(":")[0] for _, m in FAULTS])
def test_each_schema_fault_is_one_line_naming_file_and_key(run, logs, tmp_path, text, message):
    path = tmp_path / "bad.yaml"
    path.write_text(text + "\n")
    result = run("--schema", path, logs["small"])
    assert result.exit_code == 2
    lines = errors(result)
    assert len(lines) == 1, result.stderr
    assert lines[0].startswith(f"injury-score: {path}: ")
    assert message in lines[0]
    assert result.stdout == ""


def test_every_problem_is_reported_at_once(run, logs, tmp_path):
    path = tmp_path / "many.yaml"
    path.write_text("units: {mass: kilo}\nsegments:\n  hed: {body: h}\n"
                    "  upper_leg_l: {body: f, mass: -1, long_axis: [0, 0, 0]}\n")
    result = run("--schema", path, logs["small"])
    assert result.exit_code == 2
    lines = errors(result)
    assert [line.split(": ")[2] for line in lines] == [
        "segments.hed", "segments.upper_leg_l.long_axis", "segments.upper_leg_l.mass", "units.mass"]
    assert all(line.startswith(f"injury-score: {path}: ") for line in lines)
    with pytest.raises(SchemaError) as info:
        load_schema(path)
    assert len(info.value.problems) == 4


def test_schema_named_in_the_log_needs_no_flag(run, tmp_path):
    log = small_log()
    log["attrs"]["schema"] = "canonical"
    _, rec = run.json(write_h5(tmp_path / "named.h5", log))
    assert rec["schema"] == "canonical"
    assert not any("assuming" in w for w in rec["warnings"])


def test_otherwise_canonical_is_assumed_and_the_output_says_so(run, logs):
    result, rec = run.json(logs["small"])
    assert rec["schema"] == "canonical"
    assert "no schema given or named in the log; assuming 'canonical'" in rec["warnings"]
    assert "assuming 'canonical'" in result.stderr


def test_whole_schema_as_yaml_text_in_the_log(run, tmp_path):
    log = small_log()
    log["bodies"] = {"skull": log["bodies"]["head"]}
    log["attrs"]["schema"] = "name: skull-only\nsegments:\n  head: {body: skull}\n"
    _, rec = run.json(write_h5(tmp_path / "embedded.h5", log))
    assert rec["schema"] == "skull-only"
    assert rec["measures"]["D_H"]["available"] and not rec["measures"]["D_C"]["available"]


def test_bad_schema_in_the_log_names_the_log(run, tmp_path):
    log = small_log()
    log["attrs"]["schema"] = "canonicle"
    result = run(write_h5(tmp_path / "named.h5", log))
    assert result.exit_code == 2
    [line] = errors(result)
    assert line.startswith(f"injury-score: {tmp_path / 'named.h5'} (schema attribute): no bundled schema "
                           "named 'canonicle' (did you mean 'canonical'?) (bundled: canonical")


def test_flag_wins_over_the_log(run, tmp_path):
    log = small_log()
    log["attrs"]["schema"] = "nonexistent"
    schema = tmp_path / "s.yaml"
    schema.write_text("name: mine\nsegments: {chest: {body: chest}}\n")
    _, rec = run.json("--schema", schema, write_h5(tmp_path / "x.h5", log))
    assert rec["schema"] == "mine"


def test_criteria_overrides_and_hic_form(run, logs, tmp_path):
    schema = tmp_path / "s.yaml"
    schema.write_text("segments: {head: {body: head}, chest: {body: chest}}\n"
                      "criteria: {D_C: {iarv: 120}, D_H: {enabled: false}}\n")
    _, rec = run.json("--schema", schema, logs["small"])
    assert rec["measures"]["D_C"]["value"] == pytest.approx(30 / 120)  # 30 g chest
    assert rec["measures"]["D_H"]["available"] is False
    assert rec["aggregates"]["mean"] == pytest.approx(0.25)


def test_units_are_converted(run, tmp_path):
    """The small log written in ms, g and kN reads the same as in SI."""
    log = small_log()
    log["time"] = log["time"] * 1000
    for body in log["bodies"].values():
        body["acceleration"] = body["acceleration"] / G
    schema = tmp_path / "u.yaml"
    schema.write_text("units: {time: ms, acceleration: g}\nsegments: {head: {body: head}, chest: {body: chest}}\n")
    _, rec = run.json("--schema", schema, write_csv(tmp_path / "ms.csv", log))
    assert rec["measures"]["D_C"]["value"] == pytest.approx(0.5, rel=1e-9)
    assert rec["measures"]["D_C"]["window"][1] - rec["measures"]["D_C"]["window"][0] == pytest.approx(0.003)
    assert rec["measures"]["D_H"]["peak"] == pytest.approx(0.015 * 20 ** 2.5, rel=1e-9)


def test_kinematic_accelerations_use_the_schema_gravity(run, tmp_path):
    """A chest at rest logged kinematically (0) reads +1 g proper; gravity in units.acceleration."""
    log = small_log()
    log["bodies"]["chest"]["acceleration"][:] = 0.0
    schema = tmp_path / "k.yaml"
    schema.write_text("acceleration: kinematic\ngravity: [0, 0, -2]\nunits: {acceleration: g}\n"
                      "segments: {chest: {body: chest}}\n")
    _, rec = run.json("--schema", schema, write_h5(tmp_path / "k.h5", log))
    assert rec["measures"]["D_C"]["peak"] == pytest.approx(2.0)


def test_numbers_in_exponent_form_are_numbers():
    # YAML 1.1 would read 1e-3 and -9.81e0 as strings; schema authors mean numbers.
    schema = parse_schema("gravity: [0, 0, -9.81e0]\n"
                          "segments: {upper_leg_l: {body: f, mass: 7e0, long_axis: [0, 1E0, 0]}}\n"
                          "criteria: {D_C: {window: 3e-3, iarv: 6e1}}\n", source="x.yaml")
    assert schema.gravity[2] == -9.81
    assert schema.segments["upper_leg_l"].mass == 7.0
    assert schema.criteria["D_C"] == {"window": 0.003, "iarv": 60.0}


@pytest.mark.parametrize("text,line", [
    ("segments: {head: {body: h, mass: .inf}}", "x.yaml: segments.head.mass: must be finite, found inf"),
    ("segments: {head: {body: h}}\ncriteria: {D_C: {window: .inf}}",
     "x.yaml: criteria.D_C.window: must be a finite number > 0, found inf"),
])
def test_infinite_numbers_are_schema_errors(text, line):
    with pytest.raises(SchemaError) as exc:
        parse_schema(text, source="x.yaml")
    assert line in exc.value.problems


def test_channel_placeholders_take_no_format_spec():
    with pytest.raises(SchemaError) as exc:
        parse_schema("segments: {head: {body: h}}\nchannels: {acceleration: 'b/{body!r}/a'}", source="x.yaml")
    assert exc.value.problems == [
        "x.yaml: channels.acceleration: a placeholder takes no format or conversion, found 'b/{body!r}/a'"]


def test_schema_text_is_parsed_and_validated_once_per_text(monkeypatch):
    from injurycli.files import schema as schema_module

    calls = []
    original = schema_module.load_yaml
    monkeypatch.setattr(schema_module, "load_yaml", lambda text: calls.append(text) or original(text))
    text = "name: once\nsegments: {head: {body: skull}}\n"
    first = parse_schema(text, source="once.yaml")
    assert parse_schema(text, source="once.yaml") is first
    assert calls == [text]
    other = parse_schema("# another header comment\n\n" + text, source="log.h5 (schema attribute)")
    assert calls == [text]  # the same schema embedded in another log (another name, header comment)
    assert other == replace(first, source="log.h5 (schema attribute)")
    assert other.text.startswith("# another")
    with pytest.raises(SchemaError):  # errors are not cached away: each call reports them
        parse_schema("segments: {hed: {body: skull}}", source="bad.yaml")
    with pytest.raises(SchemaError):
        parse_schema("segments: {hed: {body: skull}}", source="bad.yaml")
    with pytest.raises(SchemaError) as exc:  # a YAML error's line counts the header comment lines
        parse_schema("# made by hand\n#\n\nname: x\nsegments: [\n", source="c.yaml")
    assert exc.value.problems[0].startswith("c.yaml: line 6, column 1: invalid YAML")


def test_a_log_embedding_a_bundled_schema_with_its_own_header_skips_the_json_schema(tmp_path):
    import subprocess
    import sys

    from injurycli.files.schema import bundled_schemas
    text = bundled_schemas()["canonical"].read_text("utf-8")
    embedded = "# written by a recorder\n" + text.split("\nname:", 1)[1].join(["name:", ""])
    code = ("import sys\n"
            "from injurycli.files.schema import parse_schema\n"
            f"s = parse_schema({embedded!r}, source='log.h5')\n"
            "assert s.name == 'canonical' and s.source == 'log.h5', s\n"
            "assert 'jsonschema' not in sys.modules\n"
            f"parse_schema({embedded.replace('name: canonical', 'name: edited')!r}, source='log.h5')\n"
            "assert 'jsonschema' in sys.modules\n")
    subprocess.run([sys.executable, "-c", code], check=True)


def test_scoring_with_a_bundled_schema_does_not_import_jsonschema(logs):
    import subprocess
    import sys
    code = ("import sys\n"
            "from injurycli.api import score_file\n"
            f"score_file({str(logs['small_csv'])!r}, schema='canonical')\n"
            "assert 'jsonschema' not in sys.modules\n")
    subprocess.run([sys.executable, "-c", code], check=True)
