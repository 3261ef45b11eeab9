"""The Dask backend on a LocalCluster of two worker processes: ``injurycli.cluster.score_files_dask``
and ``injury-score --dask ADDRESS`` give the records of scoring here, in input order, a record for
every log (also one whose task kills its workers); Dask is imported only when asked for."""

from __future__ import annotations

import logging
import os
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from conftest import stderr_lines
from logmaker import hand_checked_log, small_log, write_csv, write_h5

distributed = pytest.importorskip("distributed")  # the dask extra: under CI conftest fails a run without it
import dask  # noqa: E402

from injurycli.api import score_file  # noqa: E402
from injurycli.cluster import DIED, in_order, score_files_dask  # noqa: E402
from injurycli.core.errors import InjuryError  # noqa: E402

SAMPLES = Path(__file__).resolve().parents[1] / "samples"


@pytest.fixture(scope="module")
def client():
    # one death is enough to give up on a task (the default retries it on 3 more workers)
    with dask.config.set({"distributed.scheduler.allowed-failures": 0}):
        with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                                      dashboard_address=":0", silence_logs=logging.ERROR) as cluster:
            with distributed.Client(cluster, set_as_default=False) as c:
                yield c


@pytest.fixture(scope="module")
def batch(tmp_path_factory) -> list[str]:
    """Good logs of both formats among bad ones (missing, not a log, a NaN, a directory), one twice."""
    d = tmp_path_factory.mktemp("batch")
    for name in ("head_first.h5", "back_first.h5", "feet_first.csv.gz"):
        shutil.copy(SAMPLES / name, d / name)
    nan = small_log()
    nan["bodies"]["head"]["acceleration"][7, 2] = np.nan
    (d / "junk.h5").write_bytes(b"\x89HDF\r\n\x1a\nnot really")
    (d / "folder").mkdir()
    paths = [d / "head_first.h5", write_h5(d / "nan.h5", nan), d / "missing.h5", d / "back_first.h5",
             write_csv(d / "fall.csv", hand_checked_log()), d / "junk.h5", d / "feet_first.csv.gz",
             d / "folder", write_h5(d / "small.h5", small_log()), d / "head_first.h5"]
    return [str(p) for p in paths]


def _here(path: str, **options) -> dict:
    """The record of scoring one log in this process, written out independently of the backend."""
    try:
        return score_file(path, **options).to_dict()
    except InjuryError as exc:
        return {"file": path, "error": str(exc)}


@pytest.mark.parametrize("options", [{}, {"aggregate": "max", "hic": "fixed", "extra": ("crash",), "guard": True}])
def test_score_files_dask_gives_the_records_of_scoring_here_in_order(client, batch, options):
    records = score_files_dask(client, batch, **options)
    assert records == [_here(p, **options) for p in batch]
    assert [r["file"] for r in records] == batch
    assert ["error" in r for r in records] == [False, True, True, False, False, True, False, True, False, False]


def test_the_command_with_dask_prints_what_it_prints_with_one_process(run, client, batch):
    for fmt in ("json", "table"):
        local = run("-j", "1", "-f", fmt, "--fail-above", "D_C=0.3", *batch)
        remote = run("--dask", client.scheduler.address, "-f", fmt, "--fail-above", "D_C=0.3", *batch)
        assert (remote.exit_code, remote.stdout, remote.stderr) == (local.exit_code, local.stdout, local.stderr)
    assert local.exit_code == 2 and stderr_lines(local)[-1].startswith("injury-score: 10 logs: 6 scored, 4 failed")


def test_check_with_dask_is_the_check_with_one_process(run, client, batch):
    local = run("-j", "1", "--check", "-f", "ndjson", *batch[:5])
    remote = run("--dask", client.scheduler.address, "--check", "-f", "ndjson", *batch[:5])
    assert (remote.exit_code, remote.stdout, remote.stderr) == (local.exit_code, local.stdout, local.stderr)


def test_ctrl_c_with_dask_prints_what_was_done_exits_130_and_leaves_no_tasks(run, client, batch, monkeypatch,
                                                                           ctrl_c):
    import json
    import signal
    import time

    import injurycli.cli.commands as commands

    real, judged = commands._judge, []

    def judge_then_interrupt(record, thresholds, name):
        judged.append(name)
        if len(judged) == 2:
            signal.raise_signal(signal.SIGINT)  # Ctrl-C, to this thread, as the second record comes in
        return real(record, thresholds, name)

    monkeypatch.setattr(commands, "_judge", judge_then_interrupt)
    result = run("--dask", client.scheduler.address, "-f", "json", *[batch[0]] * 12)
    assert result.exit_code == 130
    assert len(json.loads(result.stdout)) == 1  # the whole array of what was done
    assert stderr_lines(result)[-2:] == ["injury-score: interrupted",
                                         "injury-score: 12 logs: 1 scored, 0 failed, 11 not attempted (interrupted)"]
    for _ in range(200):  # the command's client is closed: the scheduler forgets its tasks
        if client.run_on_scheduler(lambda dask_scheduler: len(dask_scheduler.tasks)) == 0:
            break
        time.sleep(0.05)
    assert client.run_on_scheduler(lambda dask_scheduler: len(dask_scheduler.tasks)) == 0


def _upper_or_die(item: str) -> str:
    if item == "die":
        os._exit(1)  # as a crash in a native library would end the worker process
    return item.upper()


def test_a_task_that_kills_its_worker_costs_only_its_own_result(client):
    import cloudpickle

    cloudpickle.register_pickle_by_value(sys.modules[__name__])  # the workers need not import the tests
    try:
        out = list(in_order(client, _upper_or_die, ["a", "b", "die", "c", "d"], died=lambda item: f"{item}: died",
                            ahead=2))
    finally:
        cloudpickle.unregister_pickle_by_value(sys.modules[__name__])
    assert out == ["A", "B", "die: died", "C", "D"]
    assert DIED == "the worker process scoring this log died"


def test_no_scheduler_at_the_address_is_one_line_and_exit_2(run, batch):
    with dask.config.set({"distributed.comm.timeouts.connect": "1s"}):
        result = run("--dask", "tcp://127.0.0.1:9", *batch[:2])
    assert result.exit_code == 2 and result.stdout == ""
    lines = stderr_lines(result)
    assert len(lines) == 1
    assert lines[0].startswith("injury-score: --dask: cannot connect to the Dask scheduler at tcp://127.0.0.1:9: ")


@pytest.mark.parametrize("args, why", [(["-"], "cannot read standard input"), (["-j", "2", "a.h5"], "-j sets local")])
def test_dask_with_stdin_or_jobs_is_a_usage_error(run, args, why):
    result = run("--dask", "tcp://127.0.0.1:9", *args)
    assert result.exit_code == 2 and why in result.stderr and result.stdout == ""


def test_dask_is_imported_only_when_asked_for():
    code = ("import sys; from injurycli.cli import main; import injurycli.cluster, injurycli.cli.jobs\n"
            "try:\n    main([sys.argv[1], '-f', 'json'])\nexcept SystemExit:\n    pass\n"
            "print(sorted(m for m in ('dask', 'distributed') if m in sys.modules))")
    out = subprocess.run([sys.executable, "-c", code, str(SAMPLES / "head_first.h5")], capture_output=True,
                         text=True, timeout=120)
    assert out.stdout.rstrip().splitlines()[-1] == "[]", out.stderr


def test_without_the_dask_extra_the_line_says_what_to_install(run, batch, monkeypatch):
    monkeypatch.setitem(sys.modules, "distributed", None)  # as if not installed: importing it fails
    result = run("--dask", "tcp://127.0.0.1:9", *batch[:2])
    assert result.exit_code == 2 and result.stdout == ""
    assert stderr_lines(result) == ["injury-score: --dask needs the 'distributed' package; install it with "
                                    "pip install 'injurycli[dask]'"]
