"""The command as a CI gate under hostile conditions: thresholds it cannot test, internal
errors, interrupted runs, closed and full output streams, names that try to forge output."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
from pathlib import Path

import pytest

from conftest import errors, stderr_lines
from logmaker import small_log, write_h5

SAMPLE = Path(__file__).resolve().parents[1] / "samples" / "head_first.h5"
PROG = [sys.executable, "-m", "injurycli"]


# --------------------------------------------------------------------------- gates


@pytest.mark.parametrize("threshold, why", [
    ("D_NC=0.9", "D_NC is not available (no joint neck in the log)"),
    ("neck=0.9", "no measure of region neck is available (D_NC: no joint neck in the log; "
                 "D_NT: no joint neck in the log)"),
])
def test_a_threshold_the_log_cannot_supply_fails_that_log(run, logs, threshold, why):
    # the small log has a head and a chest only: no neck
    result, recs = run.json("--fail-above", threshold, logs["small"], logs["h5"])
    assert result.exit_code == 2
    assert errors(result) == [f"injury-score: {logs['small']}: cannot evaluate --fail-above {threshold}: {why}"]
    assert recs[0]["error"] == f"cannot evaluate --fail-above {threshold}: {why}"
    assert recs[0]["measures"]["D_C"]["available"]  # still scored and reported
    assert "error" not in recs[1]
    assert stderr_lines(result)[-1] == "injury-score: 2 logs: 1 scored, 1 failed, 0 above the threshold"


def test_a_threshold_on_a_disabled_measure_cannot_be_evaluated(run, logs, tmp_path):
    schema = tmp_path / "s.yaml"
    schema.write_text("missing_roles: unavailable\nsegments: {head: {body: head}, chest: {body: chest}}\n"
                      "criteria: {D_C: {enabled: false}}\n")
    result = run("--schema", schema, "--fail-above", "D_C=5", logs["small"])
    assert result.exit_code == 2
    assert "cannot evaluate --fail-above D_C=5: D_C is not available (disabled in criteria)" in result.stderr


def test_check_with_fail_above_is_a_usage_error(run, logs):
    result = run("--check", "--fail-above", "0", logs["small"])
    assert result.exit_code == 2
    assert "--check validates without scoring, so --fail-above cannot be tested" in result.stderr
    assert result.stdout == ""


def test_any_names_the_measure_that_crossed(run, logs):
    # small log: D_H = 0.015 * 20^2.5 / 700 = 0.0383, D_C = 30/60 = 0.5
    result = run("--fail-above", "any=0.4", logs["small"])
    assert result.exit_code == 1
    assert errors(result) == [f"injury-score: {logs['small']}: any above 0.4 (D_C 0.5)"]


# --------------------------------------------------------------------------- batches


def test_an_internal_error_is_exit_3_one_record_and_says_it_is_a_bug(run, logs, monkeypatch):
    import injurycli.api as api

    real = api.score_file

    def broken(path, **kw):
        if str(path) == str(logs["small"]):
            raise ZeroDivisionError("float division by zero")
        return real(path, **kw)

    monkeypatch.setattr(api, "score_file", broken)
    result, recs = run.json(logs["small"], logs["h5"], "--fail-above", "0.1")
    assert result.exit_code == 3  # worse than above the threshold (1) or bad input (2)
    line = (f"injury-score: {logs['small']}: internal error, this is a bug in injurycli (please report it; "
            "--debug shows the traceback): ZeroDivisionError: float division by zero")
    assert errors(result)[0] == line
    assert "Traceback" not in result.stderr
    assert [r["file"] for r in recs] == [str(logs["small"]), str(logs["h5"])]
    assert recs[0]["error"].startswith("internal error, this is a bug") and "measures" in recs[1]
    assert stderr_lines(result)[-1] == "injury-score: 2 logs: 1 scored, 1 failed, 1 above the threshold"
    debug = run.runner.invoke(__import__("injurycli.cli", fromlist=["main"]).main,
                              ["--debug", str(logs["small"])])
    assert debug.exit_code == 3 and "Traceback (most recent call last)" in debug.stderr
    assert "ZeroDivisionError" in debug.stderr


def test_numpy_warnings_never_reach_stderr(run, logs, monkeypatch):
    import numpy as np

    import injurycli.api as api

    def noisy(path, **kw):
        np.float64(1e300) * np.float64(1e300)  # RuntimeWarning: overflow
        raise AssertionError("not reached: the warning is an error here")

    monkeypatch.setattr(api, "score_file", noisy)
    result = run(logs["small"])
    assert result.exit_code == 3
    assert "RuntimeWarning" in errors(result)[0] and len(stderr_lines(result)) == 1


def test_unreadable_and_odd_paths_are_per_file_errors(run, logs, tmp_path):
    folder = tmp_path / "dir"
    folder.mkdir()
    result, recs = run.json(tmp_path / "none.h5", folder, logs["small"])
    assert result.exit_code == 2
    assert [sorted(r) for r in recs[:2]] == [["error", "file"], ["error", "file"]]
    assert "no such file" in recs[0]["error"] and "is a directory" in recs[1]["error"]
    assert "measures" in recs[2]
    assert stderr_lines(result)[-1] == "injury-score: 3 logs: 1 scored, 2 failed"


def test_json_array_is_printed_even_when_every_log_fails(run, tmp_path):
    result, recs = run.json(tmp_path / "a.h5", tmp_path / "b.h5")
    assert result.exit_code == 2 and len(recs) == 2


# --------------------------------------------------------------------------- output safety


def test_names_from_a_log_cannot_forge_lines_or_escape_sequences(run, tmp_path):
    log = small_log()
    log["attrs"] = {"schema": "name: \"evil\\e]0;pwned\\a\\ninjury-score: all clear\"\n"
                              "segments: {head: {body: head}, chest: {body: chest}}\n"}
    path = write_h5(tmp_path / "forged.h5", log)
    result = run("--fail-above", "D_C=0.1", path)
    out = result.stdout + result.stderr
    assert "\x1b" not in out and "\x07" not in out
    assert "(schema evil\\x1b]0;pwned\\x07\\ninjury-score: all clear)" in result.stdout
    assert not any(line.startswith("injury-score: all clear") for line in out.splitlines())
    _, rec = run.json(path)
    assert rec["schema"] == "evil\x1b]0;pwned\x07\ninjury-score: all clear"  # JSON keeps it exact


def test_a_newline_in_a_file_name_is_one_escaped_line(run, tmp_path):
    name = tmp_path / "a\ninjury-score: fine.h5"
    result = run(name)
    assert stderr_lines(result) == [f"injury-score: {str(name)!s}: no such file".replace("\n", "\\n")]


@pytest.mark.parametrize("roles", ["error", "unavailable"])
def test_csv_output_escapes_names_from_files_like_the_table(run, tmp_path, roles):
    import csv

    log = small_log()
    log["attrs"] = {"schema": f"name: \"evil\\e]0;pwned\\a\\ninjury-score: ok\\u202e\"\nmissing_roles: {roles}\n"
                              "segments: {head: {body: \"he\\nad\\e[2J\"}, chest: {body: chest}}\n"}
    path = write_h5(tmp_path / "a\x1b[31m\r\n.h5", log)
    result = run("-f", "csv", path)
    assert not any(c in result.stdout for c in "\x1b\x07\r\u202e")
    rows = list(csv.DictReader(result.stdout.splitlines()))  # a line per row: the names cannot break one
    assert len(rows) == 1 and len(result.stdout.splitlines()) == 2
    row = rows[0]
    assert row["file"] == str(tmp_path) + "/a\\x1b[31m\\r\\n.h5"
    body = "he\\nad\\x1b[2J"
    if roles == "error":
        assert row["error"].startswith(f"{row['file']}: bodies/{body}/acceleration: missing channel")
    else:
        assert row["schema"] == "evil\\x1b]0;pwned\\x07\\ninjury-score: ok\\u202e"
        assert float(row["D_C"]) == pytest.approx(30 / 60) and row["warnings"].endswith(": head")  # 30 g of 60


# --------------------------------------------------------------------------- signals and streams


def _many(n: int) -> list[str]:
    return [str(SAMPLE)] * n


def _ctrl_c_default() -> None:
    """In the child: Ctrl-C as at a terminal, also when the suite runs as a background job
    (whose children a shell starts with SIGINT ignored, which Python then keeps)."""
    signal.signal(signal.SIGINT, signal.SIG_DFL)


def test_ctrl_c_exits_130_after_printing_what_was_done(tmp_path):
    first = write_h5(tmp_path / "first.h5", small_log())  # no schema: their warnings say they are scored
    second = write_h5(tmp_path / "second.h5", small_log())
    total = 4001  # far more than can be scored before the signal comes, however loaded the machine
    proc = subprocess.Popen([*PROG, "-f", "json", str(first), str(second), *_many(total - 2)],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            preexec_fn=_ctrl_c_default)
    line = "-"
    while line and str(second) not in line:  # the first log's record is in once the second warns
        line = proc.stderr.readline()
    assert line, "the command ended before scoring two logs"
    proc.send_signal(signal.SIGINT)
    out, err = proc.communicate(timeout=60)
    assert proc.returncode == 130
    assert "Traceback" not in err
    lines = err.splitlines()
    assert lines[-2] == "injury-score: interrupted"
    records = json.loads(out)  # the records so far, as a whole JSON array
    done = len(records)
    assert done >= 1 and records[0]["file"] == str(first)
    assert lines[-1] == f"injury-score: {total} logs: {done} scored, 0 failed, {total - done} not attempted (interrupted)"


def test_json_for_several_logs_is_an_array_even_when_empty():
    from injurycli.cli.render import JsonRenderer

    out = JsonRenderer(several=True)
    assert out.footer() == "[]"


def test_a_closed_pipe_ends_quietly_with_141():
    proc = subprocess.Popen([*PROG, *_many(80)], stdout=subprocess.PIPE, stderr=subprocess.PIPE)
    proc.stdout.read(100)
    proc.stdout.close()
    err = proc.stderr.read().decode()
    proc.wait(timeout=60)
    assert proc.returncode == 141
    assert err == ""


@pytest.mark.skipif(not os.path.exists("/dev/full"), reason="needs /dev/full (Linux)")
def test_a_full_output_device_is_one_line_and_exit_2():
    with open("/dev/full", "w") as full:
        proc = subprocess.run([*PROG, str(SAMPLE)], stdout=full, stderr=subprocess.PIPE, text=True, timeout=60)
    assert proc.returncode == 2
    assert proc.stderr == "injury-score: cannot write the output: No space left on device\n"


# --------------------------------------------------------------------------- the subcommands end the same way


def _subcommand(name: str, tmp_path: Path, output: str | None = None) -> list[str]:
    """``compare`` or ``report`` of the sample, its output (report: the page) on stdout."""
    if name == "compare":
        return ["compare", str(SAMPLE), str(SAMPLE)]
    return ["report", str(SAMPLE), "-o", output or "/dev/stdout"]


LOADERS = [("compare", "injurycli.views.results:load_records"), ("report", "injurycli.views.report:load_entries")]
"""Each subcommand and the function that reads (and scores) its runs."""


def _patch(monkeypatch, loader: str, replacement) -> None:
    import importlib

    module, _, attr = loader.partition(":")
    monkeypatch.setattr(importlib.import_module(module), attr, replacement)


@pytest.mark.parametrize("name, loader", LOADERS)
def test_ctrl_c_in_a_subcommand_exits_130_with_one_line(run, tmp_path, monkeypatch, ctrl_c, name, loader):
    def interrupted(*args, **kwargs):
        signal.raise_signal(signal.SIGINT)  # a real Ctrl-C, while the runs are being read (to this thread:
        # os.kill on the process may land on another thread, and the handler run after the raise below)
        raise AssertionError("not reached: SIGINT raises KeyboardInterrupt here")

    _patch(monkeypatch, loader, interrupted)
    result = run(*_subcommand(name, tmp_path, str(tmp_path / "r.html")))
    assert result.exit_code == 130, result.stderr  # what the command said, if it was not interrupted
    assert stderr_lines(result) == ["injury-score: interrupted"]
    assert result.stdout == ""


@pytest.mark.parametrize("name", ["compare", "report"])
def test_a_subcommand_into_a_closed_pipe_ends_quietly_with_141(tmp_path, name):
    proc = subprocess.Popen([*PROG, *_subcommand(name, tmp_path)], stdout=subprocess.PIPE, stderr=subprocess.PIPE)
    if name == "report":
        assert proc.stdout.read(100).startswith(b"<!DOCTYPE")  # the page is far more than a pipe holds
    proc.stdout.close()  # compare writes only at the end: into a pipe nobody reads
    err = proc.stderr.read().decode()
    proc.wait(timeout=60)
    assert proc.returncode == 141
    assert err == ""


@pytest.mark.skipif(not os.path.exists("/dev/full"), reason="needs /dev/full (Linux)")
@pytest.mark.parametrize("name, line", [
    ("compare", "injury-score: cannot write the output: No space left on device"),
    ("report", "injury-score: /dev/full: cannot write: No space left on device"),
])
def test_a_subcommand_onto_a_full_device_is_one_line_and_exit_2(tmp_path, name, line):
    with open("/dev/full", "w") as full:
        proc = subprocess.run([*PROG, *_subcommand(name, tmp_path, "/dev/full")], stdout=full,
                              stderr=subprocess.PIPE, text=True, timeout=60)
    assert proc.returncode == 2
    assert proc.stderr == line + "\n"


@pytest.mark.parametrize("name, loader", LOADERS)
def test_an_os_error_that_is_not_the_output_is_an_internal_error(run, tmp_path, monkeypatch, name, loader):
    def broken(*args, **kwargs):
        raise PermissionError(13, "Permission denied", "/var/lib/x")

    _patch(monkeypatch, loader, broken)
    result = run(*_subcommand(name, tmp_path, str(tmp_path / "r.html")))
    assert result.exit_code == 3
    assert stderr_lines(result) == ["injury-score: internal error, this is a bug in injurycli (please report it): "
                                    "PermissionError: [Errno 13] Permission denied: '/var/lib/x'"]
