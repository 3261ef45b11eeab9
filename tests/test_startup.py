"""The scoring command's start-up: the garbage collector paused while it imports and scores the
first log, and as it was once a run in a longer-lived process ends."""

from __future__ import annotations

import gc
import subprocess
import sys
from pathlib import Path

from injurycli.cli import commands

SAMPLE = Path(__file__).resolve().parent.parent / "samples" / "head_first.h5"


def test_the_collector_is_paused_for_the_first_log_only(run, monkeypatch):
    seen = []
    attempt = commands._attempt

    def watched(source, options):
        seen.append(gc.isenabled())
        return attempt(source, options)

    monkeypatch.setattr(commands, "_attempt", watched)
    frozen = gc.get_freeze_count()
    assert gc.isenabled()
    result = run("-f", "ndjson", "-j", "1", SAMPLE, SAMPLE, SAMPLE)
    assert result.exit_code == 0 and len(result.stdout.splitlines()) == 3
    assert seen == [False, True, True]
    assert gc.isenabled() and gc.get_freeze_count() == frozen  # nothing left frozen in this process


def test_a_collector_turned_off_by_the_caller_stays_off(run):
    gc.disable()
    try:
        assert run("-f", "json", SAMPLE).exit_code == 0
        assert not gc.isenabled()
    finally:
        gc.enable()


def test_a_failing_run_restores_the_collector(run):
    assert run("no-such-log.h5").exit_code == 2
    assert gc.isenabled()


def test_the_program_scores_as_the_command_does(run):
    """``python -m injurycli`` is :func:`injurycli.cli.program`: the same output, in its own process."""
    ours = subprocess.run([sys.executable, "-m", "injurycli", "-f", "json", str(SAMPLE)], capture_output=True,
                          text=True, check=True)
    assert ours.stdout == run("-f", "json", SAMPLE).stdout
