"""The injury-score command: formats, thresholds and exit status, batches, listings."""

from __future__ import annotations

import csv
import io
import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from conftest import errors, stderr_lines
from injurycli import __version__
from injurycli.core import catalogue
from logmaker import G, IDENTITY, const, small_log, write_h5

MEAN = 0.5589720678  # tests/test_end_to_end.py derives it by hand


def test_table_one_log(run, logs):
    result = run("--schema", "canonical", logs["h5"])
    assert result.exit_code == 0
    assert result.stdout.splitlines()[0] == f"{logs['h5']}  (schema canonical)"
    assert ("aggregate mean: 0.559  (mean 0.559, top3 1.027, quadratic 3.284, max 1.282; over 17 of 17 measures)"
            in result.stdout)
    assert "\x1b[" not in result.stdout  # not a terminal
    # diagnostics only on stderr
    assert all(line.startswith("injury-score: warning: ") for line in stderr_lines(result))
    assert "warning" not in result.stdout


def test_table_marks_unavailable_measures(run, logs):
    result = run(logs["small"])
    assert "not available: D_NC (no joint neck in the log)" in result.stdout
    assert "D_C      chest" in result.stdout


def test_table_several_logs(run, logs):
    result = run(logs["h5"], logs["small"])
    assert result.exit_code == 0
    assert result.stdout.count("(schema canonical)") == 2
    assert stderr_lines(result)[-1] == "injury-score: 2 logs: 2 scored, 0 failed"


def test_colour_only_when_asked_and_never_with_no_color(run, logs):
    assert "\x1b[1;31m1.000*" in run("--color", logs["h5"]).stdout
    assert "\x1b[" not in run("--color", logs["h5"], env={"NO_COLOR": "1"}).stdout


def test_json_one_log_is_an_object(run, logs):
    result, rec = run.json(logs["h5"])
    assert set(rec) == {"file", "schema", "aggregate", "aggregates", "regions", "measures", "warnings"}
    assert rec["aggregate"]["method"] == "mean"
    assert rec["aggregate"]["value"] == pytest.approx(MEAN)
    assert set(rec["measures"]["D_H"]) >= {"value", "region", "peak", "unit", "window", "iarv", "available"}


def test_json_several_logs_is_an_array(run, logs):
    _, recs = run.json(logs["h5"], logs["small"])
    assert [r["file"] for r in recs] == [str(logs["h5"]), str(logs["small"])]


def test_ndjson_one_line_per_log(run, logs):
    result = run("-f", "ndjson", logs["h5"], logs["small"], logs["csv"])
    lines = result.stdout.splitlines()
    assert len(lines) == 3
    assert [json.loads(line)["file"] for line in lines] == [str(logs[k]) for k in ("h5", "small", "csv")]
    single = run("-f", "ndjson", logs["small"]).stdout.splitlines()
    assert len(single) == 1 and json.loads(single[0])["schema"] == "canonical"


def test_csv_one_row_per_log(run, logs):
    result = run("-f", "csv", logs["h5"], logs["small"])
    rows = list(csv.DictReader(io.StringIO(result.stdout)))
    assert len(rows) == 2
    assert float(rows[0]["value"]) == pytest.approx(MEAN)
    assert float(rows[0]["D_C"]) == pytest.approx(1.0)
    assert rows[1]["D_NC"] == "" and float(rows[1]["D_C"]) == pytest.approx(0.5)
    assert list(rows[0])[:4] == ["file", "schema", "method", "value"]
    assert set(catalogue.ids()) <= set(rows[0])
    one = list(csv.DictReader(io.StringIO(run("-f", "csv", logs["small"]).stdout)))
    assert len(one) == 1


@pytest.mark.parametrize("args, status", [
    (["--fail-above", "0.5"], 1),            # mean 0.559
    (["--fail-above", "0.6"], 0),
    (["--fail-above", "0.5589"], 1),
    (["--fail-above", "0.559"], 0),
    (["--aggregate", "max", "--fail-above", "1.2"], 1),   # max 1.282
    (["--aggregate", "max", "--fail-above", "1.3"], 0),
    (["--fail-above", "D_C=0.99"], 1),       # D_C is 1.0
    (["--fail-above", "D_C=1.0"], 0),        # at the threshold is not above it
    (["--fail-above", "neck=0.7"], 0),       # neck 0.667
    (["--fail-above", "legs=1.25"], 1),      # legs 1.282
    (["--fail-above", "any=1.25"], 1),
    (["--fail-above", "top3=1.1"], 0),       # top3 1.027
    (["--fail-above", "0.6", "--fail-above", "D_H=0.3"], 1),
])
def test_fail_above(run, logs, args, status):
    result = run(*args, logs["h5"])
    assert result.exit_code == status
    if status == 1:
        assert any(" above " in line for line in errors(result))


def test_fail_above_is_a_usage_error_when_malformed(run, logs):
    result = run("--fail-above", "D_CC=1", logs["h5"])
    assert result.exit_code == 2
    assert "did you mean 'D_C'" in result.stderr
    assert run("--fail-above", "lots", logs["h5"]).exit_code == 2


def test_batch_with_a_bad_log_still_scores_the_others(run, logs, tmp_path):
    bad = tmp_path / "bad.h5"
    bad.write_bytes(b"")
    result, recs = run.json(logs["h5"], bad, logs["small"])
    assert result.exit_code == 2
    assert [("error" in r) for r in recs] == [False, True, False]
    assert recs[1] == {"file": str(bad), "error": f"{bad}: empty file"}
    assert recs[2]["measures"]["D_C"]["value"] == pytest.approx(0.5)
    assert errors(result) == [f"injury-score: {bad}: empty file"]
    assert stderr_lines(result)[-1] == "injury-score: 3 logs: 2 scored, 1 failed"


def test_worst_status_wins(run, logs, tmp_path):
    bad = tmp_path / "missing.csv"
    assert run("--fail-above", "0.4", logs["small"], logs["h5"]).exit_code == 1
    result = run("--fail-above", "0.4", logs["h5"], bad, "-f", "csv")
    assert result.exit_code == 2
    assert "1 above the threshold" in stderr_lines(result)[-1]
    rows = list(csv.DictReader(io.StringIO(result.stdout)))
    assert rows[1]["error"].endswith("missing.csv: no such file") and rows[1]["value"] == ""


def test_require_all(run, logs):
    assert run("--require-all", logs["h5"]).exit_code == 0
    result = run("--require-all", logs["small"])
    assert result.exit_code == 2
    assert errors(result) == [f"injury-score: {logs['small']}: measure D_NC is not available: "
                              "no joint neck in the log (and 14 more)"]


def test_hic_fixed_is_at_most_standard(run, tmp_path):
    # A 5 ms, 100 g half-sine: the standard HIC picks a window shorter than 15 ms.
    log = small_log()
    t = log["time"]
    a = np.where((t >= 0.05) & (t <= 0.055), 100 * G * np.sin(np.pi * (t - 0.05) / 0.005), 0.0)
    log["bodies"]["head"]["acceleration"] = np.column_stack([a, 0 * a, 0 * a])
    path = write_h5(tmp_path / "pulse.h5", log)
    _, standard = run.json(path)
    _, fixed = run.json("--hic", "fixed", path)
    s, f = standard["measures"]["D_H"], fixed["measures"]["D_H"]
    assert f["window"][1] - f["window"][0] == pytest.approx(0.015)
    assert s["window"][1] - s["window"][0] < 0.015
    assert f["peak"] < s["peak"]


def test_check_validates_without_scoring(run, logs, tmp_path):
    result = run("--check", logs["h5"], logs["csv"])
    assert result.exit_code == 0
    assert result.stdout.splitlines()[0] == (f"{logs['h5']}: ok (schema canonical, 2001 samples over 1 s, "
                                             "longest step 0.0005 s)")
    _, rec = run.json("--check", logs["small"])
    assert rec["ok"] is True and rec["samples"] == 401 and "measures" not in rec
    bad = tmp_path / "nope.csv"
    assert run("--check", bad).exit_code == 2


def test_list_schemas(run):
    result = run("--list-schemas")
    assert result.exit_code == 0
    assert result.stdout.startswith("canonical  ")
    _, recs = run.json("--list-schemas")
    assert {"name", "description", "path"} == set(recs[0]) and recs[0]["name"] == "canonical"


def test_criteria_table_with_sources(run, tmp_path):
    result = run("--criteria")
    assert result.exit_code == 0
    lines = result.stdout.splitlines()
    assert lines[0].split() == ["id", "region", "unit", "window", "(s)", "iarv", "CFC", "source"]
    assert [line.split()[0] for line in lines[1:len(catalogue.ids()) + 1]] == list(catalogue.ids())
    assert "Mertz" in result.stdout and "0.01*" in result.stdout
    _, recs = run.json("--criteria")
    assert [r["id"] for r in recs] == list(catalogue.ids())
    schema = tmp_path / "s.yaml"
    schema.write_text("segments: {head: {body: h}}\ncriteria: {D_C: {iarv: 75}}\n")
    _, recs = run.json("--criteria", "--schema", schema)
    assert next(r for r in recs if r["id"] == "D_C")["iarv"] == 75
    schema.write_text("segments: {head: {body: h}}\ncriteria: {D_C: {filter: j211}}\n")
    _, recs = run.json("--criteria", "--schema", schema)
    assert {(r["id"], r["cfc"], r["filter"]) for r in recs if r["id"] in ("D_C", "D_H")} == {
        ("D_C", 180, 180.0), ("D_H", 1000, None)}


def test_version_help_and_usage(run):
    assert run("--version").stdout.strip() == f"injury-score, version {__version__}"
    help_text = run("--help").stdout
    for option in ("--schema", "--aggregate", "--format", "--fail-above", "--hic", "--filter", "--require-all",
                   "--check", "--list-schemas", "--criteria", "--allow-coarse", "--version"):
        assert option in help_text
    assert "Examples" in help_text and "injury-score samples/head_first.h5" in help_text
    result = run()
    assert result.exit_code == 2 and "give at least one LOG" in result.stderr
    assert run("--format", "xml", "x.h5").exit_code == 2


def test_python_dash_m(logs):
    out = subprocess.run([sys.executable, "-m", "injurycli", "-f", "json", str(logs["small"])],
                         capture_output=True, text=True)
    assert out.returncode == 0
    assert json.loads(out.stdout)["schema"] == "canonical"


def test_a_registered_subcommand_runs_in_place_of_scoring_and_is_listed_in_help(run, monkeypatch):
    import sys
    import types

    import click

    from injurycli.cli import commands

    @click.command(help="Say which file it was given.")
    @click.argument("path")
    def echo_path(path):
        click.echo(f"got {path}")

    module = types.ModuleType("fake_subcommand")
    module.echo_path = echo_path
    monkeypatch.setitem(sys.modules, "fake_subcommand", module)
    monkeypatch.setitem(commands.SUBCOMMANDS, "echo-path", "fake_subcommand:echo_path")
    result = run("echo-path", "samples/head_first.h5")
    assert result.exit_code == 0 and result.stdout == "got samples/head_first.h5\n"
    helped = run("--help")
    assert "echo-path" in helped.stdout and "Say which file it was given." in helped.stdout
    # anything else is still a log to score
    assert run("./echo-path").exit_code == 2


def _fresh_cli(args: list[str], statuses: tuple[int | None, ...], unused: tuple[str, ...]) -> str:
    """Run the command in a new interpreter; assert its exit status is one of ``statuses`` and
    that none of the modules ``unused`` was imported; return its stdout."""
    code = (
        "import sys\n"
        "from injurycli.cli import main\n"
        "try:\n"
        f"    main({args!r})\n"
        "except SystemExit as exc:\n"
        f"    assert exc.code in {statuses!r}, exc.code\n"
        f"imported = [m for m in {unused!r} if m in sys.modules]\n"
        "assert not imported, imported\n"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert out.returncode == 0, out.stderr
    return out.stdout


def test_version_starts_without_numpy_or_h5py():
    out = _fresh_cli(["--version"], (0, None), (
        "numpy", "h5py", "yaml", "jsonschema", "importlib.metadata", "tomllib", "multiprocessing",
        "injurycli.core.catalogue", "injurycli.cli.render", "injurycli.files.readers"))
    assert out.strip() == f"injury-score, version {__version__}"


def test_scoring_one_log_imports_only_what_it_uses():
    """One log: no worker pool (nor the modules that run one), no monitor, no numba (too small a log to repay loading it),
    no jsonschema for a log that embeds a bundled schema (the recorded samples do, under
    their recorder's header comment), and no pathlib (with urllib.parse and ipaddress behind it):
    the readers take paths as str; nor numpy.typing, which only annotations name."""
    sample = Path(__file__).resolve().parent.parent / "samples" / "head_first.h5"
    out = _fresh_cli([str(sample)], (0, 1), (
        "jsonschema", "multiprocessing", "concurrent.futures", "injurycli.core.monitor", "numpy.ma",
        "numba", "pathlib", "urllib.parse", "ipaddress", "numpy.typing", "injurycli.cli.jobs", "injurycli.cluster"))
    assert "D_H" in out


def test_importing_the_package_imports_nothing_numeric_until_a_name_is_used():
    import subprocess
    code = ("import sys, injurycli\n"
            "assert 'numpy' not in sys.modules\n"
            "injurycli.score_arrays\n"
            "assert 'numpy' in sys.modules and 'h5py' not in sys.modules\n"
            "assert set(dir(injurycli)) >= {'score_file', 'Report', 'InjuryError'}\n")
    subprocess.run([sys.executable, "-c", code], check=True)


def test_an_output_format_added_from_outside_is_one_class_and_one_line(run, logs, monkeypatch):
    """A tab-separated format registered with one line is offered by --format and gets
    header, every record and footer, in order."""
    from injurycli.cli import render

    class Tsv(render.Renderer):
        def header(self):
            return "file\tvalue"

        def record(self, record):
            value = (record.get("aggregate") or {}).get("value")
            return f"{record['file']}\t{'' if value is None else repr(value)}"

        def footer(self):
            return f"# {self.several and 'several' or 'one'}"

    monkeypatch.setitem(render.RENDERERS, "tsv", Tsv)
    _, scored = run.json(logs["h5"], logs["small"])
    result = run("-f", "tsv", logs["h5"], logs["small"])
    assert result.exit_code == 0
    assert result.stdout.splitlines() == ["file\tvalue", *(f"{r['file']}\t{r['aggregate']['value']!r}"
                                                           for r in scored), "# several"]
    assert "tsv" in run("--help").stdout


def test_list_schemas_piped_shows_whole_descriptions_and_paths(run):
    from injurycli.files.schema import bundled_schemas

    _, records = run.json("--list-schemas")
    lines = run("--list-schemas").stdout.splitlines()   # not a terminal: nothing cut
    assert [r["name"] for r in records] == list(bundled_schemas())
    for record, line in zip(records, lines):
        assert Path(record["path"]).is_file() and Path(record["path"]).stem == record["name"]
        assert line.split()[:2] == [record["name"], record["path"]]
        assert line.endswith(record["description"]) and "..." not in line


def test_schema_show_prints_a_bundled_schema_to_start_from(run, tmp_path, logs):
    from injurycli.files.schema import bundled_schemas, load_schema

    for name, path in bundled_schemas().items():
        result = run("schema", "show", name)
        assert result.exit_code == 0
        first, rest = result.stdout.split("\n", 1)
        json_schema = Path(first.removeprefix("# yaml-language-server: $schema="))
        assert json_schema.is_file() and json_schema.name == "character.schema.json"
        stored = path.read_text()
        assert rest == (stored.split("\n", 1)[1] if stored.startswith("# yaml-language-server") else stored)
        copy = tmp_path / f"{name}.yaml"
        copy.write_text(result.stdout)
        same = {k: v for k, v in vars(load_schema(copy)).items() if k not in ("source", "text")}
        assert same == {k: v for k, v in vars(load_schema(name)).items() if k not in ("source", "text")}
    _, bundled = run.json("--schema", "canonical", logs["small"])
    _, copied = run.json("--schema", tmp_path / "canonical.yaml", logs["small"])
    assert copied["measures"] == bundled["measures"]
    result = run("schema", "show", "cmu_humanoid")
    assert result.exit_code == 2 and result.stdout == ""
    assert result.stderr.splitlines() == ["injury-score: cmu_humanoid: not a bundled schema (did you mean "
                                          "'cmu-humanoid'?); bundled: " + ", ".join(bundled_schemas())]


def test_schema_completion_offers_bundled_names(monkeypatch):
    """`_INJURY_SCORE_COMPLETE=bash_complete` (what the sourced script calls) completes --schema."""
    import subprocess
    import sys

    exe = Path(sys.executable).with_name("injury-score")
    env = {**os.environ, "_INJURY_SCORE_COMPLETE": "bash_complete", "COMP_WORDS": "injury-score --schema cm",
           "COMP_CWORD": "2"}
    out = subprocess.run([exe], env=env, capture_output=True, text=True, check=True).stdout.splitlines()
    assert "plain,cmu-humanoid" in out and "file,cm" in out
    env.update(COMP_WORDS="injury-score --schema ", COMP_CWORD="2")
    out = subprocess.run([exe], env=env, capture_output=True, text=True, check=True).stdout.splitlines()
    from injurycli.files.schema import bundled_schemas
    assert [line.split(",", 1)[1] for line in out if line.startswith("plain,")] == list(bundled_schemas())
    def complete(words: str, cword: int) -> list[str]:
        env.update(COMP_WORDS=words, COMP_CWORD=str(cword))
        return subprocess.run([exe], env=env, capture_output=True, text=True, check=True).stdout.splitlines()

    assert complete("injury-score sch", 1) == ["plain,schema", "file,sch"]    # a subcommand, or a file
    assert complete("injury-score a.h5 sch", 2) == ["file,sch"]               # a log after a log
    assert complete("injury-score schema show cmu", 3) == ["plain,cmu-humanoid"]
    assert "plain,show" in complete("injury-score schema ", 2)
    source = subprocess.run([exe], env={**os.environ, "_INJURY_SCORE_COMPLETE": "bash_source"},
                            capture_output=True, text=True, check=True).stdout
    assert "complete -o nosort -F _injury_score_completion injury-score" in source
