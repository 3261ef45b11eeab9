"""The README's examples work: its schema example is valid and its library code runs."""

from __future__ import annotations

import os
import re
from pathlib import Path

import pytest

from injurycli.files.schema import parse_schema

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


def test_library_example_runs_where_it_stands(monkeypatch, capsys):
    """From the clone's root, as written; the numbers checked against the report's measures."""
    import injurycli

    monkeypatch.chdir(Path(__file__).resolve().parent.parent)
    exec(block("python", "score_file"), {})
    first, second, third = capsys.readouterr().out.splitlines()
    report = injurycli.score_file("samples/head_first.h5")
    values = sorted((m.value for m in report.measures.values() if m.available), reverse=True)
    top3, head, peak = map(float, first.split())
    assert top3 == pytest.approx(sum(values[:3]) / 3, rel=1e-12)   # the mean of the three largest
    assert head == report.measures["D_H"].value and peak == pytest.approx(700 * head)   # D_H = HIC / 700
    assert float(second) == pytest.approx(0.5)
    assert third == "samples/no_such_log.h5: no such file"
    for name in re.findall(r"`(\w+Error)`", README):
        assert issubclass(getattr(injurycli, name), injurycli.InjuryError), name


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


# -- the console blocks, run as a new user would ----------------------------------------

PROMPT = "$ "
MARK = "@@@README-COMMAND-{}@@@"


def console_blocks() -> list[list[tuple[str, str]]]:
    """Each console block of the README as (command, expected output) pairs."""
    out = []
    for text in re.findall(r"```console\n(.*?)```", README, flags=re.S):
        pairs: list[tuple[str, list[str]]] = []
        for line in text.splitlines():
            if line.startswith(PROMPT):
                pairs.append((line[len(PROMPT):], []))
            else:
                assert pairs, f"output before the first command in a console block: {line!r}"
                pairs[-1][1].append(line)
        out.append([(cmd, "\n".join(lines).rstrip("\n")) for cmd, lines in pairs])
    return out


def run_block(pairs: list[tuple[str, str]], root: Path) -> list[str]:
    """Run a block's commands in one shell at ``root`` (stdout and stderr merged, as on a
    terminal); return each command's output."""
    import subprocess

    script = "".join(f"printf '%s\\n' '{MARK.format(k)}'\n{{ {cmd}\n}} 2>&1\n" for k, (cmd, _) in enumerate(pairs))
    env = {k: v for k, v in os.environ.items() if k not in ("NO_COLOR", "VIRTUAL_ENV")}
    env.update(PYTHONUNBUFFERED="1", PATH="/usr/bin:/bin")   # injury-score only from the venv
    result = subprocess.run(["bash", "-c", script], cwd=root, env=env, capture_output=True, text=True,
                            timeout=300)
    parts = re.split(r"@@@README-COMMAND-\d+@@@\n", result.stdout)[1:]
    assert len(parts) == len(pairs), result.stdout + result.stderr
    return [part.rstrip("\n") for part in parts]


@pytest.fixture
def fresh_clone(tmp_path: Path) -> Path:
    """What a new user has after the README's first command: the repository and its .venv."""
    import shutil
    import sys

    repo = Path(__file__).resolve().parent.parent
    shutil.copytree(repo / "samples", tmp_path / "samples")
    shutil.copytree(repo / "schemas", tmp_path / "schemas")
    (tmp_path / ".venv").symlink_to(Path(sys.prefix))
    return tmp_path


def test_readme_starts_by_activating_the_venv():
    first_block = console_blocks()[0]
    assert first_block[0][0] == ". .venv/bin/activate"


@pytest.mark.parametrize("index", range(len(console_blocks())))
def test_console_block_runs_as_written_and_prints_what_it_shows(index, fresh_clone):
    blocks = console_blocks()
    pairs = [(". .venv/bin/activate", "")] * (index > 0) + blocks[index]   # the venv, as the README says
    outputs = run_block(pairs, fresh_clone)
    for (cmd, expected), actual in zip(pairs, outputs):
        assert actual == expected, f"$ {cmd}"


def test_every_install_in_the_readme_is_from_what_exists():
    """injurycli is not on PyPI: every pip install names the clone, a path or a git URL."""
    installs = re.findall(r"pip install ([^`\n&]+)", README)
    assert len(installs) >= 4
    for args in installs:
        if "git+" in args:
            assert re.fullmatch(r'"injurycli @ git\+https://\S+"', args.strip()), args
            continue
        targets = [a.strip("'\"") for a in args.split() if not a.startswith("-")]
        assert targets and all(t.startswith(".") for t in targets), args


def help_examples(*args: str) -> list[str]:
    """The example commands of ``injury-score ARGS --help`` (descriptions cut off)."""
    from click.testing import CliRunner

    from injurycli.cli import main

    text = CliRunner().invoke(main, [*args, "--help"]).stdout
    section = text.split("Examples", 1)[1].split("\n\n", 1)[0]
    commands = [re.split(r"\s{2,}", line.strip())[0] for line in section.splitlines()[1:]]
    return [c for c in commands if c.startswith("injury-score") or "| injury-score" in c]


@pytest.mark.parametrize("args", [(), ("schema",)])
def test_help_examples_run_in_a_clone(args, fresh_clone):
    """Every example of --help runs as shown (files that exist; exit 1 only for --fail-above)."""
    if args == ("schema",):
        pytest.importorskip("mujoco")   # its example regenerates the CMU schema
    examples = help_examples(*args)
    assert len(examples) >= 3
    pairs = [(". .venv/bin/activate", "")] + [(f"{cmd}; echo \"exit $?\"", "") for cmd in examples]
    for cmd, output in zip(examples, run_block(pairs, fresh_clone)[1:]):
        status = int(output.rsplit("exit ", 1)[1])
        assert status in ((0, 1) if "--fail-above" in cmd else (0,)), (cmd, output)
        assert "no such file" not in output and "command not found" not in output, cmd


def test_game_loop_example_prints_its_events_and_the_feet_state(capsys):
    exec(block("python", "on_event=say"), {})
    lines = capsys.readouterr().out.splitlines()
    # The knock starts at sample 200 (60 ms). A 10 ms window ending at t_j reaches 150 g when
    # 204.94 g has filled x of it: 204.94 x + 1.0003 (0.01 - x) = 1.5 -> x = 7.31 ms (plus the
    # half step of the ramp into the knock, and rounding up to the next sample).
    g = 9.80665
    high, low = (9.81 + 2000.0) / g, 9.81 / g
    x = (1.5 - 0.01 * low) / (high - low)
    t = 0.06 - 0.5 * 3e-4 + x
    assert [line.split(": ")[1] for line in lines[:2]] == ["D_PL reached 1 IARV", "feet reached 1 IARV"]
    for line in lines[:2]:
        assert t <= float(line.split(" s:")[0]) < t + 3e-4 + 1e-4
    assert float(lines[2]) == pytest.approx(round(high / 150, 3)) and len(lines) == 3
