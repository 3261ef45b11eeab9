"""Signals v(t) and peak windows kept for drawing: score_arrays(keep_signals=True), trace_file."""

from __future__ import annotations

import numpy as np
import pytest

from injurycli import score_arrays
from injurycli.api import trace_file
from injurycli.core.hic import hic_mean
from logmaker import EXPECTED, G, hand_checked_log, write_h5


def _trapezoid_mean(t: np.ndarray, v: np.ndarray, t0: float, t1: float) -> float:
    """Average of the piecewise-linear v over [t0, t1], on a fine grid (independent of window.py)."""
    grid = np.linspace(t0, t1, 20001)
    y = np.interp(grid, t, v)
    return float(np.sum((y[1:] + y[:-1]) / 2 * np.diff(grid)) / (t1 - t0))


def test_signals_are_the_quantities_and_their_window_averages_are_the_peaks():
    t = np.arange(0, 0.1, 1e-4)
    pulse = np.clip(1 - np.abs(t - 0.05) / 0.01, 0, None) * 90.0  # triangle, 90 g at 50 ms
    a = np.zeros((t.size, 3))
    a[:, 0] = pulse * G
    r = score_arrays(t, {"chest": {"acceleration": a}}, keep_signals=True)
    m = r.measures["D_C"]
    np.testing.assert_allclose(r.time, t)
    np.testing.assert_allclose(m.signal, pulse, atol=1e-9)  # |a| in g
    t0, t1 = m.window
    assert t1 - t0 == pytest.approx(0.003)
    assert t0 <= 0.05 <= t1  # the window sits on the apex
    assert m.window_average() == pytest.approx(_trapezoid_mean(t, m.signal, t0, t1), rel=1e-6)
    # a 3 ms window centred on the apex of a 10 ms-half-width triangle: 90 * (1 - 0.0015/0.01 / 2)
    assert m.window_average() == pytest.approx(90 * (1 - 0.075), rel=1e-6)
    assert m.iarv_level() == 60.0
    assert r.measures["D_H"].signal is None  # not available: nothing kept


def test_signals_are_not_kept_unless_asked():
    t = np.arange(0, 0.05, 1e-4)
    r = score_arrays(t, {"chest": {"acceleration": np.ones((t.size, 3))}})
    assert r.time is None and r.measures["D_C"].signal is None


def test_hic_levels_give_back_the_score():
    # HIC = L * mean**2.5, so mean / level = D_H ** (1 / 2.5) for the same window L
    assert hic_mean(700.0, 0.015) == pytest.approx((700 / 0.015) ** 0.4)
    t = np.arange(0, 0.05, 1e-4)
    a = np.zeros((t.size, 3))
    a[100:300, 2] = 80 * G
    r = score_arrays(t, {"head": {"acceleration": a}}, keep_signals=True)
    m = r.measures["D_H"]
    length = m.window[1] - m.window[0]
    assert m.window_average() == pytest.approx((m.peak / length) ** 0.4)
    assert (m.window_average() / m.iarv_level()) ** 2.5 == pytest.approx(m.value)
    assert m.window_average() == pytest.approx(80.0)  # inside the plateau


def test_trace_file_keeps_signals_and_the_logs_attributes(tmp_path):
    log = hand_checked_log()
    log["attrs"] = {"engine": "test-engine", "timestep": 0.0005}
    trace = trace_file(write_h5(tmp_path / "fall.h5", log))
    r = trace.report
    assert trace.attributes["engine"] == "test-engine"
    assert trace.attributes["timestep"] == pytest.approx(0.0005)
    assert "schema" not in trace.attributes
    assert r.time.shape == (2001,)
    chest = r.measures["D_C"].signal
    plateau = (r.time >= 0.2) & (r.time <= 0.4)
    np.testing.assert_allclose(chest[plateau], 60.0)
    np.testing.assert_allclose(chest[~plateau], 0.0)
    for mid, expected in EXPECTED.items():  # the same scores as without signals
        assert r.measures[mid].value == pytest.approx(expected, rel=1e-6), mid
        assert r.measures[mid].signal.shape == r.time.shape
