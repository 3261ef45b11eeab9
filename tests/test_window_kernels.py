"""The window scans' compiled loops (core/window.py, core/jit.py) give numpy's results bit for bit:
the cumulative integral, the sliding sums of uniform steps and the interpolated candidates of
uneven ones, on rows of random signals (signs, zeros, spikes, very large values) and random
steps. Each test runs under the jit_mode fixture (numpy alone, and every kernel compiled); the
reference is always the numpy form, computed in the test with the kernels switched off."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings, strategies as st

from injurycli.core import window
from injurycli.core.window import cumulative_integral, uniform_lag, window_max, window_max_rows

SETTINGS = settings(max_examples=80, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])


def reference(monkeypatch, fn, *args):
    """``fn(*args)`` with every kernel in its numpy form, then the mode restored."""
    import os

    mode = os.environ.get("INJURYCLI_JIT")
    monkeypatch.setenv("INJURYCLI_JIT", "0")
    try:
        return fn(*args)
    finally:
        monkeypatch.setenv("INJURYCLI_JIT", mode)


@st.composite
def logs(draw, uniform: bool | None = None):
    """(t (N,), v (B, N), window): steps uniform or not, windows of whole steps or not."""
    n = draw(st.integers(2, 120))
    rows = draw(st.integers(1, 3))
    dt = draw(st.sampled_from([1e-4, 1 / 3000, 2.5e-4, 1e-3]))
    even = draw(st.booleans()) if uniform is None else uniform
    seed = draw(st.integers(0, 2**32 - 1))
    rng = np.random.default_rng(seed)
    t = np.arange(n) * dt + draw(st.sampled_from([0.0, 0.37, -2.0]))
    if not even:
        t = np.cumsum(rng.uniform(0.05, 2.0, n) * dt) + t[0]
    kind = draw(st.sampled_from(["normal", "positive", "spikes", "huge", "huge positive", "zeros"]))
    v = {"normal": lambda: rng.normal(0, 50, (rows, n)),
         "positive": lambda: np.abs(rng.normal(0, 50, (rows, n))),
         "spikes": lambda: np.where(rng.uniform(size=(rows, n)) < 0.05, 1e4, 0.0),
         "huge": lambda: rng.choice([1e308, -1e308, 1.0, 0.0], (rows, n)),
         "huge positive": lambda: rng.choice([1.7e308, 1e300, 1.0, 0.0], (rows, n)),
         "zeros": lambda: rng.choice([0.0, -0.0], (rows, n))}[kind]()
    span = t[-1] - t[0]
    window_ = draw(st.sampled_from([dt * draw(st.integers(1, 40)), dt * draw(st.floats(0.3, 40.0)),
                                    span * draw(st.floats(0.05, 1.2))]))
    return t, v, float(window_)


def same(a, b) -> bool:
    return all(np.asarray(x).tobytes() == np.asarray(y).tobytes() for x, y in zip(a, b))


@SETTINGS
@given(logs())
def test_the_cumulative_integral_is_numpys_bit_for_bit(jit_mode, monkeypatch, log):
    t, v, _ = log
    with np.errstate(all="ignore"):  # the huge rows overflow, as in numpy
        got = cumulative_integral(t, v), cumulative_integral(t, v[0])
        want = reference(monkeypatch, lambda: (cumulative_integral(t, v), cumulative_integral(t, v[0])))
    assert same(got, want)
    c = got[0]
    # Independent: the trapezoids summed one at a time.
    for r in range(v.shape[0] if np.all(np.isfinite(c)) else 0):
        s = 0.0
        for i in range(1, t.size):
            area = (v[r, i] + v[r, i - 1]) * 0.5 * (t[i] - t[i - 1])
            s = area if i == 1 else s + area
            assert c[r, i] == s or (np.isnan(c[r, i]) and np.isnan(s))


@SETTINGS
@given(logs())
def test_window_maxima_are_numpys_bit_for_bit(jit_mode, monkeypatch, log):
    t, v, w = log
    with np.errstate(all="ignore"):  # the huge rows overflow, as in numpy
        got = window_max_rows(t, v, w, size=1 << 30)
        want = reference(monkeypatch, window_max_rows, t, v, w)
    assert same(got[:2], want[:2]) and got[2] == want[2]


@SETTINGS
@given(logs(uniform=True))
def test_uniform_steps_equal_a_plain_sum_of_each_window(jit_mode, log):
    t, v, _ = log
    m = min(t.size - 1, 7)
    w = float(t[m] - t[0])
    if uniform_lag(t, w) != m:
        return
    v = np.abs(v) % 1e6  # finite sums
    average, t0, short = window_max_rows(t, v, w, size=1 << 30)
    assert not short
    for r in range(v.shape[0]):
        sums = [sum(0.5 * (v[r, k] + v[r, k + 1]) * (t[k + 1] - t[k]) for k in range(i, i + m))
                for i in range(t.size - m)]
        assert average[r] * w == pytest.approx(max(sums), rel=1e-9, abs=1e-9)
        assert sums[int(np.flatnonzero(t == t0[r])[0])] == pytest.approx(max(sums), rel=1e-9, abs=1e-9)


def test_numba_is_used_only_from_the_threshold(monkeypatch):
    pytest.importorskip("numba")
    monkeypatch.delenv("INJURYCLI_JIT", raising=False)
    calls = []
    real = window._integrate_lags.compiled
    monkeypatch.setattr(window._integrate_lags, "compiled",
                        lambda size: calls.append(size) or real(size))
    t = np.arange(1000) * 1e-4
    v = np.abs(np.sin(t * 300))[None, :]
    small = window_max_rows(t, v, 1e-3)
    large = window_max_rows(t, v, 1e-3, size=window.jit.MIN_VALUES)
    assert calls == [1000, window.jit.MIN_VALUES]
    assert same(small[:2], large[:2])


@pytest.mark.parametrize("n", [2, 3, 50])
def test_the_shortest_logs_and_a_window_of_the_whole_log(jit_mode, monkeypatch, n):
    t = np.arange(n) * 1e-3
    v = np.linspace(1.0, 2.0, n)
    for w in (t[-1], t[-1] * 0.999, t[-1] * 1.5, 1e-3):
        assert same(window_max(t, v, w).__dict__.values(), reference(monkeypatch, window_max, t, v, w).__dict__.values())
    # A ramp over the whole log: its one window averages the middle value.
    assert window_max(t, v, t[-1]).average == pytest.approx(1.5, rel=1e-12)


@SETTINGS
@given(logs(uniform=False), st.floats(-0.5, 1.5))
def test_scans_skip_only_what_cannot_beat_the_best(jit_mode, monkeypatch, log, level):
    """start/end_window_max given each row's best so far (``least``): wherever the largest window
    beats it, the first largest and its place are numpy's; elsewhere nothing above it is claimed."""
    from injurycli.core.window import end_window_max, start_window_max

    t, v, w = log
    v = np.abs(v) % 1e6
    c = cumulative_integral(t, v)
    count = int(np.count_nonzero(t + w <= t[-1]))
    lo = count // 3
    if count - lo < 1:
        return
    for scan, args in ((start_window_max, (lo, count - lo, w, t[-1])), (end_window_max, (lo, t.size, w, t[0]))):
        top, at, _ = reference(monkeypatch, scan, t, v, c, *args)
        least = top * level
        got, where, done = scan(t, v, c, *args, least=least, bounded=True, size=1 << 30)
        beats = top > least
        assert got[beats].tobytes() == top[beats].tobytes() and (where[beats] == at[beats]).all()
        assert ((where[~beats] == -1) | (got[~beats] <= least[~beats])).all()
        assert done <= v.shape[0] * (args[1] - lo if scan is end_window_max else args[1])
