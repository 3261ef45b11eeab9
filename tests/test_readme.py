"""The README's examples work: its schema example is valid and its library code runs."""

from __future__ import annotations

import re
from pathlib import Path

import pytest

from injurycli.files.schema import parse_schema
from logmaker import hand_checked_log, write_h5

README = (Path(__file__).resolve().parent.parent / "README.md").read_text()


def block(language: str, containing: str) -> str:
    blocks = re.findall(rf"```{language}\n(.*?)```", README, flags=re.S)
    return next(b for b in blocks if containing in b)


def test_schema_example_is_valid():
    schema = parse_schema(block("yaml", "name: my-engine"), source="README.md")
    assert schema.name == "my-engine" and schema.quaternion == "xyzw"
    assert schema.segment_channel("foot_l", "acceleration") == ("lfoot_ax", "lfoot_ay", "lfoot_az")
    assert schema.segment_channel("head", "acceleration") == ("Head_ax", "Head_ay", "Head_az")
    assert schema.hic == "standard" and schema.criteria["D_WL"] == {"enabled": False}


def test_library_example_runs(tmp_path, monkeypatch, capsys):
    write_h5(tmp_path / "fall.h5", hand_checked_log())
    monkeypatch.chdir(tmp_path)
    exec(block("python", "score_file"), {})
    first, second = capsys.readouterr().out.splitlines()
    assert float(first.split()[0]) == pytest.approx((5 / 3.9 + 1 + 0.8) / 3)
    assert float(second) == pytest.approx(0.5)


def test_readme_lists_every_cli_option():
    from injurycli.cli import main
    for param in main.params:
        for opt in param.opts:
            if opt.startswith("--") and opt not in ("--color", "--version"):
                assert opt in README or opt == "--hic" and "hic:" in README, opt


def test_ci_runs_exactly_the_readmes_test_command():
    commands = block("sh", "pytest").strip().splitlines()
    test_command = next(c for c in commands if "pytest" in c)
    ci = (Path(__file__).resolve().parent.parent / ".ci" / "run").read_text().splitlines()
    assert test_command in ci
    main_command = next(c for c in commands if "injury-score samples/" in c)
    sample = main_command.rsplit(" ", 1)[1]
    assert (Path(__file__).resolve().parent.parent / sample).is_file()


def test_mujoco_recording_example_runs_and_scores(tmp_path, monkeypatch):
    pytest.importorskip("mujoco")
    from injurycli import score_file

    monkeypatch.chdir(tmp_path)
    exec(block("python", "MujocoRecorder"), {})
    report = score_file(tmp_path / "fall.h5")
    assert report.schema == "cmu-humanoid"
    assert all(m.available for m in report.measures.values())
    # Dropped upright from 3 m, it lands on its feet: the ankles carry the most.
    assert report.regions["legs"] == max(report.measures[m].value for m in ("D_AL", "D_AR"))


def test_json_example_is_what_the_sample_gives():
    import json

    from injurycli import score_file

    example = json.loads(block("json", '"file"'))
    sample = Path(__file__).resolve().parent.parent / example["file"]
    record = score_file(sample).to_dict()
    record["file"] = example["file"]
    record["measures"] = {k: record["measures"][k] for k in example["measures"]}
    assert json.loads(json.dumps(record)) == example  # the README shows real output
