"""The command lines whose output on the bundled samples is stored under tests/golden/.

``python tests/golden/cases.py`` rewrites the stored files from the current code; do that only
for a change of output that is meant, and say so in the commit. tests/test_golden.py compares.
"""

from __future__ import annotations

import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
HERE = Path(__file__).resolve().parent
SAMPLES = ["samples/head_first.h5", "samples/back_first.h5", "samples/feet_first.h5",
           "samples/feet_first.csv.gz"]

CASES: dict[str, list[str]] = {
    **{f"table-{Path(s).name}": [s] for s in SAMPLES},
    "table-all-top3": ["-a", "top3", *SAMPLES],
    "json-all": ["-f", "json", *SAMPLES],
    "ndjson-fixed-hic": ["-f", "ndjson", "--hic", "fixed", *SAMPLES[:2]],
    "csv-all": ["-f", "csv", *SAMPLES],
    "fail-above-neck": ["--fail-above", "neck=1", "--fail-above", "D_H=0.8", SAMPLES[0]],
    "check-all": ["--check", *SAMPLES],
    "criteria": ["--criteria"],
    "criteria-cmu": ["--criteria", "--schema", "cmu-humanoid"],
}


def run(args: list[str]) -> tuple[int, str, str]:
    """Run injury-score in-process from the repository root: (exit status, stdout, stderr)."""
    import os

    from click.testing import CliRunner

    from injurycli.cli import main

    cwd = os.getcwd()
    os.chdir(ROOT)
    try:
        result = CliRunner().invoke(main, args, catch_exceptions=False)
    finally:
        os.chdir(cwd)
    return result.exit_code, result.stdout, result.stderr


def stored(name: str) -> str:
    return (HERE / f"{name}.out").read_text("utf-8")


def render(name: str) -> str:
    code, out, err = run(CASES[name])
    return f"$ injury-score {' '.join(CASES[name])}\n# exit {code}\n{out}# stderr\n{err}"


if __name__ == "__main__":
    for case in sorted(CASES):
        (HERE / f"{case}.out").write_text(render(case), "utf-8")
        print(f"wrote tests/golden/{case}.out", file=sys.stderr)
