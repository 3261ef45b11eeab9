"""Validation happens once, at the boundary: a log's time and each mass are checked once per
log, and array callers of score_arrays get the same checks (same function, same messages)."""

from __future__ import annotations

import numpy as np
import pytest

from injurycli import score_arrays
from injurycli.api import score_file
from injurycli.core import checks, hic, window
from injurycli.core.errors import InputArrayError
from logmaker import G, IDENTITY, const, hand_checked_log, write_h5


def counting(monkeypatch, name):
    calls = []
    real = getattr(checks, name)

    def spy(*args, **kw):
        calls.append(args)
        return real(*args, **kw)

    monkeypatch.setattr(checks, name, spy)
    for module in (window, hic):  # the public kernels' own reference to it
        if hasattr(module, name):
            monkeypatch.setattr(module, name, spy)
    return calls


def test_a_logs_time_and_masses_are_checked_once(monkeypatch, tmp_path):
    path = write_h5(tmp_path / "fall.h5", hand_checked_log())
    times = counting(monkeypatch, "check_time")
    masses = counting(monkeypatch, "check_mass")
    series = counting(monkeypatch, "check_series")
    report = score_file(path)
    assert report.measures["D_FAL"].available
    assert len(times) == 1
    # The four leg segments of the hand-checked log carry a mass attribute.
    assert sorted(key for _, key in masses) == sorted(
        f"bodies/{r} (mass)" for r in ("upper_leg_l", "upper_leg_r", "lower_leg_l", "lower_leg_r"))
    # Each channel once: no channel's key appears twice.
    keys = [args[3] for args in series]
    assert len(keys) == len(set(keys)) and "bodies/head/acceleration" in keys


def test_array_callers_get_the_logs_checks():
    t = np.arange(0, 0.01, 1e-4)
    n = t.size
    q = const(n, IDENTITY)
    q[5] = (0.5, 0, 0, 0)
    with pytest.raises(InputArrayError, match=r"segments\.head\.orientation: quaternion far from unit "
                                              r"length \(\|q\| = 0\.5\) at sample 5 \(t = 0\.0005 s\)"):
        score_arrays(t, {"head": {"acceleration": np.zeros((n, 3)), "orientation": q}})
    a = np.zeros((n, 3))
    a[3, 0] = 2e7  # past the plausibility bound of 1e7 m/s²
    with pytest.raises(InputArrayError, match=r"segments\.chest\.acceleration: implausible acceleration 2e\+07"):
        score_arrays(t, {"chest": {"acceleration": a}})
    with pytest.raises(InputArrayError, match=r"segments\.chest\.acceleration: wrong dtype: expected numbers"):
        score_arrays(t, {"chest": {"acceleration": np.full((n, 3), "x")}})
    with pytest.raises(InputArrayError, match=r"segments\.upper_leg_l\.mass: must be > 0, found -1"):
        score_arrays(t, {"upper_leg_l": {"acceleration": np.zeros((n, 3)), "mass": -1.0}})
    with pytest.raises(InputArrayError, match=r"joints\.neck\.axis_world: zero-length axis at sample 0"):
        score_arrays(t, {"chest": {"acceleration": np.zeros((n, 3))}, "head": {"acceleration": np.zeros((n, 3))}},
                     {"neck": {"force_on_child": np.zeros((n, 3)), "axis_world": np.zeros((n, 3))}})


def test_the_kernels_trust_the_checked_time(monkeypatch, tmp_path):
    """Scoring a checked character runs no further time check (the windows and HIC trust it)."""
    t = np.arange(0, 0.05, 1e-4)
    a = np.tile([0, 0, 30 * G], (t.size, 1))
    times = counting(monkeypatch, "check_time")
    r = score_arrays(t, {"chest": {"acceleration": a}, "head": {"acceleration": a}})
    assert r.measures["D_C"].available and r.measures["D_H"].available
    assert len(times) == 1
