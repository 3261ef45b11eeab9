"""The fuzzer of tools/fuzz.py, bounded and seeded, as part of the suite.

``python -m tools.fuzz --cases 100000`` runs it longer; what such runs found is
kept as regression tests (tests/test_bounds.py, tests/test_hdf5_links.py, ...).
"""

from __future__ import annotations

import sys
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))  # the repository's tools/ package

from tools import fuzz  # noqa: E402

CASES = 40


@pytest.mark.parametrize("target", ["hdf5", "csv", "schema"])
def test_fuzz_cases_give_clean_errors_strict_json_and_no_false_passes(target):
    tally = fuzz.fuzz(target, CASES, seed_value=20261214, tally=fuzz.Tally())
    assert tally.cases == CASES
    assert tally.failures == []
    assert sum(tally.statuses.values()) == CASES


def test_the_oracle_catches_what_it_is_for():
    """A case that must fail but exits 0, a traceback and non-strict JSON are each counted."""
    class Result:
        def __init__(self, code, stdout="{}", stderr="", exception=None):
            self.exit_code, self.stdout, self.stderr, self.exception = code, stdout, stderr, exception

    tally = fuzz.Tally()
    bad = fuzz.Case("csv", bad={"time"})
    assert "bad data" in fuzz._judge(bad, Result(0), tally)
    assert "exit 3" in fuzz._judge(fuzz.Case("csv"), Result(3, stderr="injury-score: x: internal error"), tally)
    assert "strict JSON" in fuzz._judge(fuzz.Case("csv"), Result(0, stdout='{"v": NaN}'), tally)
    assert "prefix" in fuzz._judge(fuzz.Case("csv"), Result(2, stderr="Error: x\n"), tally)
    assert fuzz._judge(fuzz.Case("csv"), Result(2, stderr="injury-score: x: bad\n"), tally) is None
    assert (tally.false_passes, tally.tracebacks, tally.nonstrict, tally.bad_stderr) == (1, 1, 1, 1)
