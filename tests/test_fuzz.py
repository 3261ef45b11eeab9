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


@pytest.mark.parametrize("busy", [True, False])
def test_a_case_past_its_time_is_a_hang_not_an_internal_error(monkeypatch, busy):
    """CPU time bounds a case that computes forever, the clock one that waits forever; neither is
    taken by the command for a bug (exit 3) on the way out."""
    import time

    import injurycli.api as api

    def forever(*args, **kwargs):
        while True:
            sum(range(1000)) if busy else time.sleep(0.01)

    monkeypatch.setattr(api, "score_file", forever)
    monkeypatch.setattr(fuzz, "TIME_LIMIT", 0.3)
    monkeypatch.setattr(fuzz, "WALL_LIMIT", 60.0 if busy else 0.3)
    tally = fuzz.Tally()
    case = fuzz.Case("csv", files={"log.csv": fuzz.csv_bytes(fuzz.base_channels(), [])})
    fuzz.run_case(case, tally)
    assert (tally.cases, tally.hangs, tally.tracebacks) == (1, 1, 0)
    assert "of CPU" in tally.failures[0] if busy else "more than 0.3 s [" in tally.failures[0]


def test_a_case_with_a_small_memory_budget_is_scored_in_chunks(monkeypatch):
    import injurycli.api as api

    rows = []
    real = api.chunk_rows

    def spy(*args, **kwargs):
        rows.append(real(*args, **kwargs))
        return rows[-1]

    monkeypatch.setattr(api, "chunk_rows", spy)
    tally = fuzz.Tally()
    case = fuzz.Case("csv", files={"log.csv": fuzz.csv_bytes(fuzz.base_channels(), [])}, budget=1)
    fuzz.run_case(case, tally)
    assert rows == [1] and tally.statuses == {0: 1} and tally.failures == []  # one sample a chunk, scored
    assert api.score_file.__kwdefaults__["memory_budget"] == api.DEFAULT_MEMORY_BUDGET  # put back
