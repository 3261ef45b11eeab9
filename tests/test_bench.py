"""The bench keeps working: one run at small sizes prints a row for every figure (no timing asserts)."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

BENCH = Path(__file__).resolve().parent.parent / "bench" / "run.py"


def test_the_bench_runs_and_prints_every_row():
    out = subprocess.run([sys.executable, str(BENCH), "--small"], capture_output=True, text=True, timeout=600)
    assert out.returncode == 0, out.stderr
    lines = out.stdout.splitlines()
    assert lines[0].split()[:4] == ["what", "injurycli", "baseline", "ratio"]
    for start in ("HIC15", "HIC15", "score_arrays", "score_file", "injury-score samples", "injury-score --version",
                  "4 sample logs in one call", "4 sample logs: -j 2", "20,000-sample log", "CSV log"):
        assert any(line.startswith(start) for line in lines[2:]), start
