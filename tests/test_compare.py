"""injury-score compare BASE NEW: differences and --fail-worse exit statuses."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from injurycli.api import score_file
from conftest import errors

SAMPLES = Path(__file__).resolve().parents[1] / "samples"
HEAD, BACK = SAMPLES / "head_first.h5", SAMPLES / "back_first.h5"


@pytest.fixture(scope="module")
def scores() -> dict[str, dict]:
    return {"head": score_file(HEAD).to_dict(), "back": score_file(BACK).to_dict()}


def _record(name: str, d_nc: float, mean: float = 0.5) -> dict:
    return {"file": name, "schema": "x", "aggregate": {"method": "mean", "value": mean},
            "aggregates": {"mean": mean, "top3": mean, "quadratic": mean, "max": mean},
            "regions": {"neck": d_nc},
            "measures": {"D_NC": {"value": d_nc, "region": "neck", "available": True},
                         "D_WL": {"value": None, "region": "arms", "available": False, "reason": "r"}},
            "warnings": []}


def _save(path: Path, *records: dict, ndjson: bool = False) -> Path:
    if ndjson:
        path.write_text("".join(json.dumps(r) + "\n" for r in records))
    else:
        path.write_text(json.dumps(records[0] if len(records) == 1 else list(records)))
    return path


def test_samples_differences_are_new_minus_base(run, scores):
    result = run("compare", "-f", "json", HEAD, BACK)
    assert result.exit_code == 0, result.stderr
    out = json.loads(result.stdout)
    head, back = scores["head"], scores["back"]
    for mid, m in out["measures"].items():
        b, n = head["measures"][mid]["value"], back["measures"][mid]["value"]
        assert (m["base"], m["new"]) == (b, n)
        assert m["change"] == pytest.approx(n - b, abs=1e-15)
        assert m["relative"] == pytest.approx((n - b) / b)
    for region, m in out["regions"].items():
        assert m["change"] == pytest.approx(back["regions"][region] - head["regions"][region], abs=1e-15)
    assert out["aggregates"]["mean"]["new"] == back["aggregate"]["value"]
    assert out["worse"] == []


def test_crash_criteria_are_compared_when_asked_for(run):
    result = run("compare", "-f", "json", "--crash", HEAD, BACK)
    assert result.exit_code == 0, result.stderr
    doc = json.loads(result.stdout)
    head, back = (score_file(p, extra=("crash",)).measures["HIC15"].value for p in (HEAD, BACK))
    text = json.dumps(doc)
    assert "HIC15" in text and "HIC15" not in run("compare", "-f", "json", HEAD, BACK).stdout
    assert repr(back - head) in text or f"{back - head}" in text


def test_samples_table_names_every_measure_region_and_aggregate(run, scores):
    result = run("compare", HEAD, BACK)
    assert result.exit_code == 0
    lines = result.stdout.splitlines()
    assert lines[0] == f"{HEAD} -> {BACK}"
    rows = {line.split()[0]: line.split() for line in lines[2:] if len(line.split()) == 5}
    assert len(rows) == 17 + 7 + 4
    # head-first to back-first: neck compression falls from 3.405 to 0.015
    assert rows["D_NC"][1:3] == [f"{scores['head']['measures']['D_NC']['value']:.3f}",
                                 f"{scores['back']['measures']['D_NC']['value']:.3f}"]
    assert rows["D_NC"][4].startswith("-9")


@pytest.mark.parametrize("base, new, limit, status", [
    (BACK, HEAD, "D_NC=20%", 1),      # 0.015 -> 3.40: far worse
    (HEAD, BACK, "D_NC=20%", 0),      # better
    (HEAD, BACK, "neck=0", 0),        # better
    (BACK, HEAD, "max=1", 1),         # 1.17 -> 3.40
    (BACK, HEAD, "max=3", 0),
    (HEAD, BACK, "any=0.1", 1),       # D_FPL 0.18 -> 0.61 among others
])
def test_fail_worse_on_the_samples(run, base, new, limit, status):
    result = run("compare", "--fail-worse", limit, base, new)
    assert result.exit_code == status, result.stderr
    assert bool(errors(result)) == (status == 1)


def test_fail_worse_any_agrees_with_the_largest_increase(run, scores):
    head, back = scores["head"]["measures"], scores["back"]["measures"]
    largest = max(back[m]["value"] - head[m]["value"] for m in head)
    below, over = f"any={largest * 0.999:.9f}", f"any={largest * 1.001:.9f}"
    assert run("compare", "--fail-worse", below, HEAD, BACK).exit_code == 1
    assert run("compare", "--fail-worse", over, HEAD, BACK).exit_code == 0


@pytest.mark.parametrize("limit, status", [
    ("D_NC=20%", 0), ("D_NC=19.9%", 1), ("D_NC=0.2", 0), ("D_NC=0.19", 1),
    ("any=20%", 0), ("neck=19%", 1), ("5%", 0),  # the mean is unchanged
])
def test_fail_worse_limits_are_inclusive(run, tmp_path, limit, status):
    # D_NC 1.0 -> 1.2: worse by exactly 0.2, 20 %
    base = _save(tmp_path / "base.json", _record("a.h5", 1.0))
    new = _save(tmp_path / "new.json", _record("a.h5", 1.2))
    assert run("compare", "--fail-worse", limit, base, new).exit_code == status


def test_json_baseline_gates_the_next_run(run, tmp_path):
    saved = run("-f", "json", HEAD)
    baseline = tmp_path / "baseline.json"
    baseline.write_text(saved.stdout)
    assert run("compare", baseline, HEAD, "--fail-worse", "any=0").exit_code == 0
    result = run("compare", baseline, BACK, "--fail-worse", "D_PE=10%")
    assert result.exit_code == 1
    assert "D_PE worse by" in result.stderr


def test_ndjson_runs_are_paired_by_file_name(run, tmp_path):
    base = _save(tmp_path / "base.ndjson", _record("runs/a.h5", 1.0), _record("runs/b.h5", 2.0), ndjson=True)
    new = _save(tmp_path / "new.json", _record("b.h5", 2.0), _record("a.h5", 1.5))
    result = run("compare", "-f", "json", "--fail-worse", "D_NC=0.4", base, new)
    out = json.loads(result.stdout)
    assert [(o["base"], o["new"]) for o in out] == [("runs/a.h5", "a.h5"), ("runs/b.h5", "b.h5")]
    assert out[0]["measures"]["D_NC"]["change"] == pytest.approx(0.5)
    assert out[0]["measures"]["D_WL"] == {"base": None, "new": None, "change": None, "relative": None}
    assert result.exit_code == 1


def test_a_record_without_partner_fails_the_comparison(run, tmp_path):
    base = _save(tmp_path / "base.json", _record("a.h5", 1.0), _record("b.h5", 1.0))
    new = _save(tmp_path / "new.json", _record("a.h5", 1.0), _record("c.h5", 1.0))
    result = run("compare", base, new)
    assert result.exit_code == 2
    assert errors(result) == ["injury-score: b.h5: in the base run only", "injury-score: c.h5: in the new run only"]


def test_bad_runs_are_one_line_and_status_2(run, tmp_path):
    broken = tmp_path / "broken.json"
    broken.write_text('{"file": "a.h5", "measures": [1]}')
    result = run("compare", broken, HEAD)
    assert result.exit_code == 2
    assert errors(result) == [f"injury-score: {broken}: result 0 (a.h5): no 'measures' object"]
    result = run("compare", tmp_path / "missing.h5", HEAD)
    assert result.exit_code == 2 and errors(result) == [f"injury-score: {tmp_path / 'missing.h5'}: no such file"]
    failed = _save(tmp_path / "failed.json", {"file": "x.h5", "error": "empty file"})
    result = run("compare", failed, HEAD)
    assert result.exit_code == 2 and "x.h5: not scored: empty file" in result.stderr


@pytest.mark.parametrize("limit", ["D_XX=1", "D_NC=-1", "D_NC=abc%", "nan"])
def test_bad_limits_are_usage_errors(run, limit):
    result = run("compare", "--fail-worse", limit, HEAD, BACK)
    assert result.exit_code == 2
    assert "--fail-worse" in result.stderr


def test_readme_ci_example_gates_a_regression(run, tmp_path, monkeypatch):
    """The README's baseline workflow, run: main's runs, then a pull request's worse runs."""
    import re
    import shlex
    import shutil

    readme = (Path(__file__).resolve().parents[1] / "README.md").read_text()
    block = next(b for b in re.findall(r"```yaml\n(.*?)```", readme, flags=re.S) if "compare" in b)
    commands = [line.strip().removeprefix("- run:").strip() for line in block.splitlines()
                if "injury-score" in line]
    monkeypatch.chdir(tmp_path)
    (tmp_path / "runs").mkdir()

    def step(command: str) -> int:
        words = shlex.split(command)
        out = words[words.index(">") + 1] if ">" in words else None
        args = [w for w in words[1:words.index(">") if out else None]]
        args = [a for pattern in args for a in (sorted(map(str, Path().glob(pattern))) or [pattern])]
        result = run(*args)
        if out:
            Path(out).write_text(result.stdout)
        return result.exit_code

    for name in ("head_first.h5", "back_first.h5"):  # main's runs
        shutil.copy(SAMPLES / name, tmp_path / "runs" / name)
    assert [step(c) for c in commands[:1]] == [0]
    assert [step(c) for c in commands[1:]] == [0, 0]  # unchanged runs pass
    shutil.copy(SAMPLES / "head_first.h5", tmp_path / "runs" / "back_first.h5")  # a regression
    assert [step(c) for c in commands[1:]] == [0, 1]


@pytest.mark.parametrize("command", ["compare", "report"])
def test_an_internal_error_exits_3_not_1(run, tmp_path, monkeypatch, command):
    import injurycli.views.compare
    import injurycli.views.html

    def broken(*args, **kwargs):
        raise ZeroDivisionError("boom")

    monkeypatch.setattr(injurycli.views.compare, "differences", broken)
    monkeypatch.setattr(injurycli.views.html, "report_page", broken)
    args = [HEAD, BACK] if command == "compare" else [HEAD, "-o", tmp_path / "r.html"]
    result = run(command, *args)
    assert result.exit_code == 3
    assert errors(result) == ["injury-score: internal error, this is a bug in injurycli (please report it): "
                              "ZeroDivisionError: boom"]
