"""Logs that hold only part of a character: what they can supply is scored, nothing is an error."""

from __future__ import annotations

import numpy as np
import pytest

from logmaker import G, const, write_h5


def head_only(n: int, dt: float) -> dict:
    return {"time": np.arange(n) * dt, "bodies": {"head": {"acceleration": const(n, (0, 0, 40 * G))}},
            "joints": {}, "attrs": {}}


def test_a_log_with_none_of_the_schemas_roles_is_an_error(run, tmp_path):
    path = write_h5(tmp_path / "onlytime.h5", {"time": np.arange(100) * 1e-4, "attrs": {}})
    result = run("--fail-above", "0.5", path)
    assert result.exit_code == 2
    assert result.stderr.strip().splitlines()[-1] == (
        f"injury-score: {path}: none of the roles of schema 'canonical' is in the log "
        "(the log has: time)")
    assert result.stdout == ""


def test_a_log_from_which_no_measure_can_be_computed_is_an_error(run, tmp_path):
    n = 100
    log = {"time": np.arange(n) * 1e-4, "bodies": {"hand_l": {"acceleration": const(n, (0, 0, G))}},
           "joints": {}, "attrs": {}}
    result = run(write_h5(tmp_path / "hand.h5", log))
    assert result.exit_code == 2
    assert "no measure can be computed from this log" in result.stderr


def test_head_acceleration_alone_scores_hic_without_an_orientation(run, tmp_path):
    # 40 g held: HIC15 = 0.015 * 40^2.5 (no neck in the log, so no head orientation needed)
    result, rec = run.json(write_h5(tmp_path / "head.h5", head_only(301, 1e-4)))
    assert result.exit_code == 0, result.stderr
    assert rec["measures"]["D_H"]["peak"] == pytest.approx(0.015 * 40 ** 2.5, rel=1e-9)
    assert rec["aggregate"]["value"] == pytest.approx(0.015 * 40 ** 2.5 / 700, rel=1e-9)


def test_sampling_is_judged_by_the_measures_the_log_supplies(run, tmp_path):
    # 2 ms steps are too coarse for the 3 ms chest window, but this log has no
    # chest: for the head's 15 ms window they are fine.
    result, rec = run.json(write_h5(tmp_path / "head.h5", head_only(51, 2e-3)))
    assert result.exit_code == 0, result.stderr
    assert rec["measures"]["D_H"]["available"]
    assert rec["measures"]["D_C"]["available"] is False
