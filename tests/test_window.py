"""The windowed measure D(v, w, c) against hand calculations and properties (the hand-checked cases
with the numpy kernels and with the compiled ones: jit_mode)."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from injurycli.core.window import window_max


def exact_window_integral(knots_t, knots_v, t0, w, points=20001):
    """Integral of the piecewise-linear signal over [t0, t0 + w] by a very fine midpoint rule."""
    x = np.linspace(t0, t0 + w, points + 1)
    mid = 0.5 * (x[1:] + x[:-1])
    return np.sum(np.interp(mid, knots_t, knots_v)) * (w / points)


def test_rectangular_pulse_longer_than_the_window_averages_its_level(jit_mode):
    t = np.arange(0, 501) * 1e-4  # 0 .. 50 ms
    v = np.where((t >= 0.0100 - 1e-12) & (t <= 0.0200 + 1e-12), 7.0, 0.0)
    r = window_max(t, v, 0.003)
    assert r.average == pytest.approx(7.0, rel=1e-12)
    assert 0.0100 - 1e-12 <= r.t0 and r.t1 <= 0.0200 + 1e-12
    assert r.measure(3.5) == pytest.approx(2.0)


def test_rectangular_pulse_shorter_than_the_window(jit_mode):
    # Plateau 10 ms at 7 units, linear ramps of one step (0.1 ms) each side:
    # the pulse's whole integral is 7 * (10 ms + 0.1 ms), seen through 20 ms.
    t = np.arange(0, 501) * 1e-4
    v = np.where((t >= 0.0100 - 1e-12) & (t <= 0.0200 + 1e-12), 7.0, 0.0)
    r = window_max(t, v, 0.020)
    assert r.average == pytest.approx(7.0 * 0.0101 / 0.020, rel=1e-12)
    assert r.t0 <= 0.0099 + 1e-12 and r.t1 >= 0.0201 - 1e-12


def test_window_edge_between_samples_uses_the_interpolated_value(jit_mode):
    # v = t on [0, 1] sampled at 0, 0.5, 1; best 0.3 window is [0.7, 1.0]:
    # integral (1 - 0.49) / 2 = 0.255, average 0.85.
    r = window_max([0.0, 0.5, 1.0], [0.0, 0.5, 1.0], 0.3)
    assert r.average == pytest.approx(0.85, rel=1e-12)
    assert (r.t0, r.t1) == (pytest.approx(0.7), pytest.approx(1.0))


def test_candidates_are_windows_that_start_or_end_at_a_sample(jit_mode):
    # A triangle 0 -> 10 -> 0 over [0, 2] with samples at 0, 1, 2 and w = 0.5.
    # docs/model.md §2 takes windows starting or ending at a sample: [0.5, 1] and [1, 1.5]
    # average (5 + 10) / 2 = 7.5. (A window centred on the apex, which neither
    # starts nor ends at a sample, would give 8.75.)
    r = window_max([0.0, 1.0, 2.0], [0.0, 10.0, 0.0], 0.5)
    assert r.average == pytest.approx(7.5, rel=1e-12)
    assert r.t0 in (pytest.approx(0.5), pytest.approx(1.0))


def test_log_shorter_than_the_window_counts_the_missing_time_as_zero(jit_mode):
    t = np.linspace(0, 0.002, 21)
    r = window_max(t, np.full(21, 5.0), 0.010)
    assert r.short
    assert r.average == pytest.approx(5.0 * 0.002 / 0.010, rel=1e-12)
    assert (r.t0, r.t1) == (0.0, pytest.approx(0.010))


def test_uneven_sampling_of_a_piecewise_linear_signal_equals_uniform_sampling(jit_mode):
    # Bumps of random shape, each narrower than the window and 20 ms apart: the
    # best window holds the bump of largest area whole, so the answer is that
    # area / w, however the same piecewise-linear signal is sampled.
    rng = np.random.default_rng(7)
    knots_t, knots_v, areas = [0.0], [0.0], []
    for k in range(5):
        x = 0.005 + 0.020 * k + np.sort(rng.uniform(0, 0.004, 6))
        y = np.concatenate([[0.0], rng.uniform(0, 50, 4), [0.0]])
        knots_t += list(x)
        knots_v += list(y)
        areas.append(np.sum(0.5 * (y[1:] + y[:-1]) * np.diff(x)))
    knots_t += [0.1]
    knots_v += [0.0]
    w = 0.0073
    uniform = np.unique(np.concatenate([np.linspace(0, 0.1, 1001), knots_t]))
    uneven = np.unique(np.concatenate([knots_t, rng.uniform(0, 0.1, 300)]))
    a = window_max(uniform, np.interp(uniform, knots_t, knots_v), w)
    b = window_max(uneven, np.interp(uneven, knots_t, knots_v), w)
    assert a.average == pytest.approx(max(areas) / w, rel=1e-12)
    assert b.average == pytest.approx(a.average, rel=1e-12)


def test_agrees_with_a_dense_search_on_an_uneven_log(jit_mode):
    rng = np.random.default_rng(3)
    t = np.cumsum(rng.uniform(1e-4, 1e-3, 60))
    v = rng.uniform(0, 10, 60)
    w = 0.0042
    r = window_max(t, v, w)
    # Independent: the window integral is piecewise quadratic in t0 with breaks
    # where an edge meets a sample, so its maximum is at such a break.
    starts = np.concatenate([t, t - w])
    starts = starts[(starts >= t[0]) & (starts + w <= t[-1] + 1e-15)]
    best = max(exact_window_integral(t, v, s, w) for s in starts) / w
    assert r.average == pytest.approx(best, rel=1e-7)
    assert exact_window_integral(t, v, r.t0, w) / w == pytest.approx(r.average, rel=1e-7)


signal = st.lists(st.floats(0.0, 1e3, allow_nan=False), min_size=2, max_size=80)


@settings(max_examples=50, deadline=None)
@given(signal, st.floats(0.01, 100.0), st.floats(-10.0, 10.0), st.integers(1, 40), st.integers(2, 4))
def test_properties(values, k, shift, steps, multiple):
    v = np.array(values)
    dt = 5e-4
    t = np.arange(v.size) * dt
    w = steps * dt
    base = window_max(t, v, w)
    # linear in the signal (inverse proportion to c: test_measures, through score_arrays)
    assert window_max(t, k * v, w).average == pytest.approx(k * base.average, rel=1e-9, abs=1e-12)
    # a time shift changes nothing but the window's place
    shifted = window_max(t + shift, v, w)
    assert shifted.average == pytest.approx(base.average, rel=1e-9, abs=1e-12)
    # a longer window never gives a larger measure: a window of k w is k windows
    # of w, each a candidate on a uniform grid when w is a whole number of steps
    longer = window_max(t, v, multiple * w)
    assert longer.average <= base.average * (1 + 1e-9) + 1e-12


@settings(max_examples=60, deadline=None)
@given(st.lists(st.floats(0, 1e4, allow_nan=False), min_size=2, max_size=80),
       st.integers(1, 40), st.sampled_from([1e-4, 1e-3, 2.5e-4]))
def test_uniform_steps_take_the_sliding_path_and_match_a_plain_sum(values, m, dt):
    from injurycli.core.window import uniform_lag

    v = np.asarray(values)
    t = np.arange(v.size) * dt
    w = m * dt
    r = window_max(t, v, w)
    if m > v.size - 1:
        assert r.short
        return
    assert uniform_lag(t, w) == m
    # Independent: the trapezoid rule over each run of m steps, one window at a time.
    sums = [sum(0.5 * (v[k] + v[k + 1]) * dt for k in range(i, i + m)) for i in range(v.size - m)]
    best = int(np.argmax(sums))
    assert r.average == pytest.approx(max(sums) / w, rel=1e-9, abs=1e-9)
    assert r.t1 - r.t0 == pytest.approx(w)
    assert sums[int(round(r.t0 / dt))] == pytest.approx(sums[best], rel=1e-9, abs=1e-9)


def test_uneven_steps_or_a_window_of_part_steps_take_the_exact_interpolating_path(jit_mode):
    from injurycli.core.window import uniform_lag

    t = np.arange(50) * 1e-3
    assert uniform_lag(t, 3.5e-3) is None
    t_uneven = t.copy()
    t_uneven[10] += 3e-4
    assert uniform_lag(t_uneven, 3e-3) is None
    # A ramp: the best 3.5 ms window ends at the last sample, its start interpolated.
    r = window_max(t, t.copy(), 3.5e-3)
    assert r.t1 == pytest.approx(t[-1]) and r.average == pytest.approx(t[-1] - 1.75e-3)


def test_step_of_finds_the_steps_a_search_finds_on_any_grid():
    # The guess from the mean step is checked against t: uniform grids (with the rounding of
    # offset sample times), uneven ones, and times at, just beside, before and after samples.
    from injurycli.core.window import step_of

    rng = np.random.default_rng(20261215)
    for trial in range(300):
        n = int(rng.integers(2, 80))
        if trial % 2:
            t = 0.3501 + np.arange(n) * rng.choice([1e-4, 3e-4, 1 / 3])
        else:
            t = np.cumsum(rng.exponential(1.0, n))
        x = np.concatenate([rng.uniform(t[0] - 1, t[-1] + 1, 40), t, np.nextafter(t, -np.inf),
                            np.nextafter(t, np.inf), t[:-1] + 0.5 * np.diff(t)])
        for times in (x, np.sort(x), t[:-1] + 0.25 * np.diff(t)):  # the last: consecutive steps
            expected = np.clip(np.searchsorted(t, times, side="right") - 1, 0, n - 2)
            k, k1, tk, tk1 = step_of(t, times)
            assert np.array_equal(np.arange(n)[k], expected) and np.array_equal(np.arange(n)[k1], expected + 1)
            assert np.array_equal(tk, t[expected]) and np.array_equal(tk1, t[expected + 1])
