"""HIC against closed forms, published values and an all-pairs brute force."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from injurycli.core.errors import InputArrayError
from injurycli.core.hic import HIC15, HIC36, hic


def brute_force_hic(t, a, window):
    """Every sample pair (i < j) with t_j - t_i <= W, trapezoid integral: obviously correct."""
    t = np.asarray(t, float)
    a = np.asarray(a, float)
    n = len(t)
    c = np.zeros(n)
    for k in range(1, n):
        c[k] = c[k - 1] + 0.5 * (a[k] + a[k - 1]) * (t[k] - t[k - 1])
    i, j = np.triu_indices(n, k=1)
    length = t[j] - t[i]
    ok = length <= window * (1 + 1e-9)
    i, j, length = i[ok], j[ok], length[ok]
    if i.size == 0:  # no two samples within W
        return 0.0, t[0], t[1]
    h = length * ((c[j] - c[i]) / length) ** 2.5
    k = int(np.argmax(h))
    return h[k], t[i[k]], t[j[k]]


def half_sine(amplitude, duration, rate):
    t = np.arange(int(round(duration * rate)) + 1) / rate
    return t, amplitude * np.sin(np.pi * t / duration)


@pytest.mark.parametrize("amp,dur", [(100.0, 0.020), (60.0, 0.005), (150.0, 0.0155)])
def test_constant_pulse_gives_a_to_the_2_5_times_min_t_w(amp, dur):
    t = np.arange(int(round(dur * 1e4)) + 1) / 1e4
    a = np.full(t.size, amp)
    for w in (HIC15, HIC36):
        expected = amp ** 2.5 * min(t[-1], w)
        assert hic(t, a, w).value == pytest.approx(expected, rel=1e-12)


def test_square_pulse_of_201_samples_includes_the_full_length_window():
    t = np.arange(201) / 1e4
    a = np.full(201, 100.0)
    r15 = hic(t, a, HIC15)
    assert r15.value == pytest.approx(1500.0, rel=1e-12)  # not 1490: W itself counts
    assert r15.t2 - r15.t1 == pytest.approx(0.015, rel=1e-9)
    assert hic(t, a, HIC36).value == pytest.approx(2000.0, rel=1e-12)


def test_half_sine_80g_10ms_at_10khz():
    t, a = half_sine(80.0, 0.010, 1e4)
    r = hic(t, a, HIC15)
    assert r.value == pytest.approx(237.2537, abs=1e-4)
    # The best window is not the longest one: it is about 0.670 T, centred.
    assert r.t2 - r.t1 == pytest.approx(0.0068, abs=1.5e-4)
    assert (r.t1 + r.t2) / 2 == pytest.approx(0.005, abs=1e-4)


def test_half_sine_at_100khz_approaches_the_analytic_value():
    analytic = 0.414646 * 80.0 ** 2.5 * 0.010  # closed form for 0.670 T <= W
    assert analytic == pytest.approx(237.3570, abs=1e-3)
    t, a = half_sine(80.0, 0.010, 1e5)
    assert hic(t, a, HIC15).value == pytest.approx(237.3570, rel=5e-4)


def test_long_half_sine_closed_form_when_the_window_binds():
    # For 0.670 T > W: HIC = (2AT/pi)^2.5 sin^2.5(pi W / 2T) / W^1.5.
    amp, dur = 60.0, 0.030
    t, a = half_sine(amp, dur, 1e5)
    expected = (2 * amp * dur / np.pi) ** 2.5 * np.sin(np.pi * HIC15 / (2 * dur)) ** 2.5 / HIC15 ** 1.5
    assert hic(t, a, HIC15).value == pytest.approx(expected, rel=5e-4)
    t, a = half_sine(amp, dur, 1e4)
    assert hic(t, a, HIC15).value == pytest.approx(321.6972, abs=1e-4)
    assert hic(t, a, HIC36).value == pytest.approx(346.8618, abs=1e-4)


def test_published_sine_example():
    t = np.round(np.arange(0, 501) * 1e-4, 10)
    a = np.abs(np.sin(20 * np.pi * t))
    r = hic(t, a, 0.030)
    assert round(r.value, 6) == 0.020480
    assert (r.t1, r.t2) == (pytest.approx(0.010, abs=1e-12), pytest.approx(0.040, abs=1e-12))


@pytest.mark.parametrize("seed", range(12))
def test_equals_all_pairs_brute_force_on_random_signals(seed):
    rng = np.random.default_rng(seed)
    n = int(rng.integers(20, 400))
    uneven = seed % 2 == 1
    steps = rng.uniform(2e-5, 4e-4, n) if uneven else np.full(n, 1e-4)
    t = np.cumsum(steps) + rng.uniform(-1, 1)
    kind = seed % 3
    if kind == 0:
        a = rng.uniform(0, 100, n)
    elif kind == 1:
        a = np.abs(rng.normal(0, 30, n)) ** 1.5
    else:
        a = np.zeros(n)
        a[n // 3: n // 3 + 20] = rng.uniform(50, 200, 20)
    w = float(rng.choice([HIC15, HIC36, 0.003]))
    ref, t1, t2 = brute_force_hic(t, a, w)
    r = hic(t, a, w)
    assert r.value == pytest.approx(ref, rel=1e-9)
    assert r.t2 - r.t1 <= w * (1 + 1e-9)


def test_fixed_window_is_the_papers_eq2_and_never_above_standard():
    t, a = half_sine(80.0, 0.010, 1e4)
    fixed = hic(t, a, HIC15, mode="fixed")
    standard = hic(t, a, HIC15, mode="standard")
    assert fixed.value <= standard.value
    assert fixed.t2 - fixed.t1 == pytest.approx(HIC15)
    # The log (10 ms) is shorter than W: its one window is the whole log plus
    # zeros. The trapezoid sum of A sin(k pi / n) over n intervals is
    # (T / n) A cot(pi / 2n).
    assert fixed.short
    n = 100
    integral = 0.010 / n * 80.0 / np.tan(np.pi / (2 * n))
    assert fixed.value == pytest.approx(HIC15 * (integral / HIC15) ** 2.5, rel=1e-12)


def test_fixed_window_of_a_constant_pulse_longer_than_w():
    t = np.arange(301) / 1e4
    a = np.full(301, 50.0)
    assert hic(t, a, HIC15, mode="fixed").value == pytest.approx(50.0 ** 2.5 * HIC15, rel=1e-12)


def test_off_grid_the_fixed_window_spans_exactly_w_and_sample_pairs_do_not():
    # 100 g held, 0.7 ms steps: the longest sample pair within 15 ms spans
    # 21 steps = 14.7 ms, while the fixed window spans 15 ms exactly.
    t = np.arange(60) * 0.0007
    a = np.full(60, 100.0)
    assert hic(t, a, HIC15).value == pytest.approx(100.0 ** 2.5 * 0.0147, rel=1e-12)
    assert hic(t, a, HIC15, mode="fixed").value == pytest.approx(100.0 ** 2.5 * 0.015, rel=1e-12)


def test_rejects_negative_or_misshaped_input():
    t = np.arange(10) / 1e4
    with pytest.raises(InputArrayError):
        hic(t, -np.ones(10))
    with pytest.raises(InputArrayError):
        hic(t, np.ones(9))
    with pytest.raises(InputArrayError):
        hic(t[::-1], np.ones(10))


finite = st.floats(0.0, 300.0, allow_nan=False)


@settings(max_examples=40, deadline=None)
@given(st.lists(finite, min_size=3, max_size=120), st.floats(0.1, 20.0), st.floats(-5.0, 5.0))
def test_hic_scales_as_k_to_the_2_5_and_ignores_a_time_shift(values, k, shift):
    a = np.array(values)
    t = np.arange(a.size) * 2e-4
    base = hic(t, a, HIC15).value
    assert hic(t, k * a, HIC15).value == pytest.approx(k ** 2.5 * base, rel=1e-9, abs=1e-300)
    assert hic(t + shift, a, HIC15).value == pytest.approx(base, rel=1e-9, abs=1e-300)


@pytest.mark.parametrize("steps", ["uniform", "uneven", "offset"])
@pytest.mark.parametrize("limit", [0.015 * (1 + 1e-9), 0.0149999, 1e-5, 1.0])
def test_last_sample_within_the_window_is_that_of_a_plain_loop(steps, limit):
    from injurycli.core.hic import _last_within, _uniform_lag

    rng = np.random.default_rng(4)
    n = 400
    t = {"uniform": np.arange(n) / 1e4, "uneven": np.cumsum(rng.uniform(0.5, 1.5, n)) * 1e-4,
         "offset": np.arange(n) * 1e-4 + 0.3}[steps]
    expected = [max(j for j in range(i, n) if j == i or t[j] - t[i] <= limit) for i in range(n)]
    assert _last_within(t, limit).tolist() == expected
    # The uniform lag, when the smallest and largest step settle it, is the loop's too.
    m = _uniform_lag(t, limit, (float(np.min(np.diff(t))), float(np.max(np.diff(t)))))
    if steps != "uneven":
        assert m is not None
    if m is not None:
        assert [min(i + m, n - 1) for i in range(n)] == expected


def _signal(draw_kind, values, rng):
    """Signals that stress the search: noise, a lone spike, plateaus and ties, silence, a huge range."""
    n = values.size
    if draw_kind == "spike":
        a = np.zeros(n)
        a[rng.integers(n)] = values.max() + 1.0
    elif draw_kind == "plateau":
        a = np.repeat(np.round(values[: max(1, n // 8)] / 50.0) * 50.0, 8)[:n]
        a = np.pad(a, (0, n - a.size))
    elif draw_kind == "zeros":
        a = np.zeros(n)
    elif draw_kind == "range":
        a = values * 10.0 ** rng.integers(-6, 6, n)
    else:
        a = values
    return a


@settings(max_examples=60, deadline=None)
@given(st.lists(finite, min_size=2, max_size=260), st.sampled_from(["noise", "spike", "plateau", "zeros", "range"]),
       st.sampled_from(["even", "uneven", "offset"]), st.sampled_from([HIC15, HIC36, 0.003, 1e-4]),
       st.integers(0, 2**32 - 1))
def test_the_search_finds_the_brute_force_maximum_exactly(values, kind, steps, window, seed):
    """Bit for bit the all-pairs maximum, on noise (where pruning is hardest) and on adversarial
    shapes, even and uneven steps, windows from one step to the whole log."""
    rng = np.random.default_rng(seed)
    a = _signal(kind, np.array(values), rng)
    n = a.size
    dt = {"even": np.full(n, 1e-4), "uneven": rng.uniform(2e-5, 4e-4, n),
          "offset": np.full(n, 1e-4)}[steps]
    t = np.cumsum(dt) + (1e3 if steps == "offset" else 0.0)
    if np.any(np.diff(t) <= 0):
        return  # offset times so large that steps vanish: not a valid log
    ref, _, _ = brute_force_hic(t, a, window)
    r = hic(t, a, window)
    assert r.value == ref
    assert ref == 0.0 or r.t2 - r.t1 <= window * (1 + 1e-9)


def first_best_window(t, a, window):
    """Every window lag by lag: the largest HIC and, of equal values, the first window
    (smallest start, then end), with the integral summed sample by sample."""
    n = len(t)
    c = [0.0] * n
    for k in range(1, n):
        c[k] = c[k - 1] + 0.5 * (a[k] + a[k - 1]) * (t[k] - t[k - 1])
    c = np.array(c)
    best, where = -1.0, None
    for lag in range(1, n):
        length = t[lag:] - t[:-lag]
        starts = np.flatnonzero(length <= window * (1 + 1e-9))
        if starts.size == 0:
            break
        h = length[starts] * ((c[starts + lag] - c[starts]) / length[starts]) ** 2.5
        top = h.max()
        first = int(starts[np.flatnonzero(h == top)[0]])
        if top > best or (top == best and (first, first + lag) < where):
            best, where = top, (first, first + lag)
    return best, where


def _adversarial(kind, n, rng):
    """Long enough for the search's wide tiles and start-by-start sweeps to come into play."""
    if kind == "noise":
        return rng.uniform(0.0, 100.0, n)
    if kind == "spikes":  # a few huge spikes on a noise floor
        a = np.abs(rng.normal(1.0, 0.3, n))
        a[rng.integers(n, size=3)] = rng.uniform(1e4, 1e6, 3)
        return a
    if kind == "plateaus":  # level stretches: many windows of equal HIC
        return np.repeat(rng.integers(0, 4, n // 20 + 1) * 25.0, 20)[:n]
    if kind == "constant":
        return np.full(n, 80.0)
    a = np.abs(rng.normal(1.0, 0.3, n))  # impacts: half sines on a noise floor
    for _ in range(3):
        s, d = int(rng.integers(n)), int(rng.integers(5, 200))
        a[s:s + d] += rng.uniform(20, 150) * np.sin(np.pi * np.arange(min(d, n - s)) / d)
    return a


@settings(max_examples=30, deadline=None)
@given(st.sampled_from(["noise", "spikes", "plateaus", "constant", "impacts"]),
       st.sampled_from(["even", "binary", "uneven", "offset"]), st.integers(300, 1500),
       st.sampled_from([HIC15, HIC36, 0.004]), st.integers(0, 2**32 - 1))
def test_the_first_of_the_best_windows_on_longer_adversarial_logs(kind, steps, n, window, seed):
    """Value and window bit for bit those of a lag-by-lag brute force, of equal values the first."""
    rng = np.random.default_rng(seed)
    a = _adversarial(kind, n, rng)
    dt = {"uneven": rng.uniform(2e-5, 4e-4, n), "binary": np.full(n, 2.0 ** -13)}.get(steps, np.full(n, 1e-4))
    t = np.cumsum(dt) + (1e3 if steps == "offset" else 0.0)  # binary steps: exact ties of equal windows
    value, (i, j) = first_best_window(t, a, window)
    r = hic(t, a, window)
    assert (r.value, r.t1, r.t2) == (value, t[i], t[j])
