"""``-j N``: worker processes give the output of ``-j 1``, in input order, every record kept."""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

from injurycli.cli import jobs

SAMPLES = Path(__file__).resolve().parent.parent / "samples"


@pytest.fixture(scope="module")
def batch(tmp_path_factory) -> list[str]:
    d = tmp_path_factory.mktemp("batch")
    names = []
    for k in range(2):
        for sample in ("head_first.h5", "feet_first.csv.gz", "back_first.h5"):
            target = d / f"{k}-{sample}"
            shutil.copy(SAMPLES / sample, target)
            names.append(str(target))
    (d / "bad.h5").write_bytes(b"not hdf5 at all")
    (d / "bad.csv").write_text("time,a.x\n0,1\n0.1,\"oops\n")
    names[3:3] = [str(d / "bad.h5")]
    names[5:5] = [str(d / "missing.h5"), str(d / "bad.csv")]
    return names


@pytest.mark.parametrize("fmt", ["ndjson"])
def test_jobs_give_the_serial_output_in_input_order(batch, fmt):
    def cli(*args: str) -> subprocess.CompletedProcess:
        return subprocess.run([sys.executable, "-m", "injurycli", "-f", fmt, "--fail-above", "D_NC=1", *args],
                              capture_output=True, text=True)

    serial, parallel = cli("-j", "1", *batch), cli("--jobs", "3", *batch)
    assert parallel.returncode == serial.returncode == 2
    assert parallel.stdout == serial.stdout and parallel.stderr == serial.stderr
    assert f"{len(batch)} logs: {len(batch) - 3} scored, 3 failed" in serial.stderr
    if fmt == "ndjson":
        files = [line.split('"file": "')[1].split('"')[0] for line in serial.stdout.splitlines()]
        assert files == batch  # one record per log, in input order


def _attempt_or_die(source: str, options: object) -> tuple[dict, int]:
    """An attempt whose worker dies (as on a crash in native code) on logs named 'die'."""
    if "die" in source:
        os._exit(1)
    print(f"said {source}", file=sys.stderr)
    return {"file": source}, 0


def test_a_worker_that_dies_costs_only_its_log():
    logs = ["a", "b", "die1", "c", "d", "die2", "e"]
    out = list(jobs.outcomes(_attempt_or_die, logs, None, 2, bug=3))
    assert [record["file"] for record, _, _ in out] == logs
    assert [code for _, code, _ in out] == [0, 0, 3, 0, 0, 3, 0]
    assert out[0][2] == "said a\n" and "worker process scoring this log died" in out[2][2]
    assert out[2][0]["error"] == jobs.DIED


def test_jobs_must_be_a_positive_count(run, logs):
    result = run("-j", "0", logs["small"])
    assert result.exit_code == 2 and "-j" in result.stderr or "--jobs" in result.stderr
