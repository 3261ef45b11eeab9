"""CFC filters (SAE J211-1, ISO 6487): coefficients, frequency response, zero phase, and
the filtered scores through score_arrays and the command line.

The reference implementation here is written independently of injurycli.core.filters:
the J211-1 difference equation as a plain per-sample loop, with the same end padding
(point reflection about each end sample) and each pass started at rest on its first
sample's value.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from injurycli import score_arrays
from injurycli.core.errors import CriteriaError, InputArrayError
from injurycli.core.filters import cfc_coefficients, cfc_filter, gain, minimum_rate
from injurycli.core.hic import hic
from logmaker import G, write_h5


def j211_coefficients(cfc: float, dt: float) -> tuple[float, ...]:
    wd = 2 * math.pi * cfc * 2.0775
    wa = math.sin(wd * dt / 2) / math.cos(wd * dt / 2)
    den = 1 + math.sqrt(2) * wa + wa ** 2
    a0 = wa ** 2 / den
    return a0, 2 * a0, a0, -2 * (wa ** 2 - 1) / den, (-1 + math.sqrt(2) * wa - wa ** 2) / den


def reference_filter(x: list[float], dt: float, cfc: float, pad_s: float = 0.010) -> np.ndarray:
    a0, a1, a2, b1, b2 = j211_coefficients(cfc, dt)
    n = len(x)
    p = min(n - 1, max(1, math.ceil(pad_s / dt - 1e-9)))
    padded = [2 * x[0] - x[i] for i in range(p, 0, -1)] + list(x) + [2 * x[-1] - x[n - 2 - i] for i in range(p)]

    def one_pass(s: list[float]) -> list[float]:
        out, x1, x2, y1, y2 = [], s[0], s[0], s[0], s[0]
        for v in s:
            y = a0 * v + a1 * x1 + a2 * x2 + b1 * y1 + b2 * y2
            out.append(y)
            x2, x1, y2, y1 = x1, v, y1, y
        return out

    forward = one_pass(padded)
    both = one_pass(forward[::-1])[::-1]
    return np.array(both[p:p + n])


def test_coefficients_match_the_reference_values():
    # shared reference: CFC 1000 and 180 at 10 kHz (checked values)
    a0, a1, a2, b1, b2 = cfc_coefficients(1000, 1e-4)
    assert (round(a0, 6), round(b1, 6), round(b2, 6)) == (0.219231, 0.311897, -0.188822)
    assert a1 == 2 * a0 and a2 == a0
    a0, _, _, b1, b2 = cfc_coefficients(180, 1e-4)
    assert (round(a0, 7), round(b1, 6), round(b2, 6)) == (0.0117963, 1.670117, -0.717303)
    for cfc in (60, 180, 600, 1000):
        for dt in (1e-5, 5e-5, 1e-4):
            assert np.allclose(cfc_coefficients(cfc, dt), j211_coefficients(cfc, dt), rtol=1e-13)


@pytest.mark.parametrize("n", [2, 3, 17, 150, 2500])
@pytest.mark.parametrize("cfc", [60, 180, 600, 1000])
def test_matches_an_independent_two_pass_implementation(n, cfc):
    rng = np.random.default_rng(n * 1000 + cfc)
    for dt in (1e-4, 2e-5):
        x = rng.normal(size=n) * rng.uniform(0.1, 1e3)
        ours = cfc_filter(x, dt, cfc)
        ref = reference_filter(list(x), dt, cfc)
        np.testing.assert_allclose(ours, ref, rtol=1e-9, atol=1e-9 * np.max(np.abs(ref)))


def test_columns_are_filtered_independently():
    rng = np.random.default_rng(7)
    x = rng.normal(size=(600, 3))
    out = cfc_filter(x, 1e-4, 600)
    for k in range(3):
        np.testing.assert_allclose(out[:, k], reference_filter(list(x[:, k]), 1e-4, 600), rtol=1e-9,
                                   atol=1e-12)


def measured_gain_db(f: float, cfc: float, dt: float) -> float:
    """Amplitude of a filtered sinusoid (at least 20 periods) in the middle of the record, in dB."""
    n = int(round(max(20.0 / f, 0.05) / dt))
    t = np.arange(n) * dt
    y = cfc_filter(np.sin(2 * np.pi * f * t), dt, cfc)
    mid = y[n // 4: 3 * n // 4]
    ref = np.sin(2 * np.pi * f * t[n // 4: 3 * n // 4])
    amp = float(np.dot(mid, ref) / np.dot(ref, ref))  # zero phase: the output is in phase
    return 20 * math.log10(abs(amp)) if amp else -math.inf


# SAE J211-1 / ISO 6487 frequency-response limits: FH = CFC, FN = 1.65 CFC (5/3 for
# ISO); passband +0.5/-0.5 dB up to FH, the lower limit falling to -1 dB at FH and to
# -4 dB at FN; above FN the upper limit falls at -9 dB per octave, the lower is open.
def corridor(f: float, cfc: float) -> tuple[float, float]:
    fh, fn = cfc, 1.65 * cfc
    if f <= fh:
        return -0.5 - 0.5 * max(0.0, math.log2(f / (fh / 2))), 0.5
    if f <= fn:
        return -1.0 - 3.0 * math.log2(f / fh) / math.log2(fn / fh), 0.5
    return -math.inf, 0.5 - 9.0 * math.log2(f / fn)


@pytest.mark.parametrize("cfc", [60, 180, 600, 1000])
def test_frequency_response_lies_in_the_j211_corridor(cfc):
    dt = 1.0 / (100 * cfc)
    for f in np.geomspace(0.1 * cfc, 4 * cfc, 25):
        low, high = corridor(float(f), cfc)
        g = measured_gain_db(float(f), cfc, dt)
        assert low <= g <= high, (cfc, f, g, low, high)
        assert g == pytest.approx(20 * math.log10(gain(f, cfc, dt)), abs=0.02)


def test_gain_at_the_class_and_at_five_thirds():
    assert 20 * math.log10(gain(1000.0, 1000, 1e-6)) == pytest.approx(-0.45, abs=0.01)
    assert 20 * math.log10(gain(5 / 3 * 1000, 1000, 1e-6)) == pytest.approx(-3.0, abs=0.05)


def test_a_filtered_peak_stays_on_its_sample():
    dt = 1e-4
    t = np.arange(2001) * dt
    for centre in (700, 1001, 1333):
        x = np.exp(-0.5 * ((t - t[centre]) / 0.002) ** 2) * 80
        for cfc in (60, 180, 600, 1000):
            y = cfc_filter(x, dt, cfc)
            assert int(np.argmax(y)) == centre
            k = np.arange(1, 300)
            np.testing.assert_allclose(y[centre - k], y[centre + k], rtol=1e-6, atol=1e-9)


def test_a_half_sine_stays_symmetric_and_keeps_its_timing():
    dt = 1e-4
    x = np.zeros(1001)
    x[400:501] = 80 * np.sin(np.pi * np.arange(101) / 100)
    y = cfc_filter(x, dt, 1000)
    assert int(np.argmax(y)) == 450
    assert y[449] == pytest.approx(y[451], rel=1e-9)


def test_constants_pass_unchanged_and_ramps_keep_their_ends():
    # a peer flips the padding about zero and starts a constant at a quarter of its value
    for cfc in (60, 1000):
        np.testing.assert_allclose(cfc_filter(np.full(300, 9.81), 1e-4, cfc), 9.81, rtol=1e-12)
    # the point reflection continues a ramp through each end; what remains is the
    # start-up lag of each pass, decayed over the 10 ms of padding
    r = np.linspace(-5, 20, 300)
    for cfc, tol in ((1000, 1e-9), (180, 1e-6), (60, 5e-3)):
        np.testing.assert_allclose(cfc_filter(r, 1e-4, cfc), r, atol=tol * 25)


def test_sampling_too_coarse_for_the_class_is_an_error():
    assert minimum_rate(1000) == pytest.approx(8310.0)
    with pytest.raises(InputArrayError, match="CFC 1000 needs sampling above 8310 Hz"):
        cfc_coefficients(1000, 1 / 3000)


def half_sine_head(dt: float = 1e-4, n: int = 1001) -> tuple[np.ndarray, np.ndarray]:
    t = np.arange(n) * dt
    a = np.zeros((n, 3))
    a[400:501, 2] = 80 * G * np.sin(np.pi * np.arange(101) / 100)
    a[:, 0] = 5 * G * np.sin(2 * np.pi * 2500 * t)  # high-frequency content the class removes
    return t, a


def test_score_arrays_filters_each_measure_with_its_class():
    t, a = half_sine_head()
    raw = score_arrays(t, {"head": {"acceleration": a}, "chest": {"acceleration": a}})
    filt = score_arrays(t, {"head": {"acceleration": a}, "chest": {"acceleration": a}}, filter="j211")
    comps = np.column_stack([reference_filter(list(a[:, k]), 1e-4, 1000) for k in range(3)])
    expected = hic(t, np.linalg.norm(comps, axis=1) / G, 0.015).value
    assert filt.measures["D_H"].peak == pytest.approx(expected, rel=1e-9)
    assert filt.measures["D_H"].peak != pytest.approx(raw.measures["D_H"].peak, rel=1e-3)
    assert "inputs filtered with CFC 1000 (SAE J211-1)" in filt.measures["D_H"].notes
    assert "inputs filtered with CFC 180 (SAE J211-1)" in filt.measures["D_C"].notes
    assert raw.measures["D_H"].notes == []  # off by default


def test_per_measure_filter_in_criteria():
    t, a = half_sine_head()
    r = score_arrays(t, {"head": {"acceleration": a}, "chest": {"acceleration": a}},
                     criteria={"D_C": {"filter": 60}})
    comps = np.column_stack([reference_filter(list(a[:, k]), 1e-4, 60) for k in range(3)])
    v = np.linalg.norm(comps, axis=1) / G
    from injurycli.core.window import window_max
    assert r.measures["D_C"].peak == pytest.approx(window_max(t, v, 0.003).average, rel=1e-9)
    assert r.measures["D_H"].notes == []
    with pytest.raises(CriteriaError, match="criteria.D_C.filter: must be j211, none"):
        score_arrays(t, {"chest": {"acceleration": a}}, criteria={"D_C": {"filter": "butter"}})
    # filter="none" overrides the criteria
    r = score_arrays(t, {"chest": {"acceleration": a}}, criteria={"D_C": {"filter": "j211"}}, filter="none")
    assert r.measures["D_C"].notes == []


def test_filtering_needs_uniform_steps():
    t, a = half_sine_head()
    t = t.copy()
    t[500:] += 0.5e-4
    with pytest.raises(InputArrayError, match="filtering needs uniform sampling"):
        score_arrays(t, {"head": {"acceleration": a}}, filter="j211")


def test_coarse_sampling_warns_and_scores_raw():
    t, a = half_sine_head(dt=3e-4, n=1001)
    r = score_arrays(t, {"head": {"acceleration": a}, "chest": {"acceleration": a}}, filter="j211")
    assert any("not filtered with CFC 1000" in w for w in r.warnings)
    assert "not filtered: the sampling is too coarse for CFC 1000" in r.measures["D_H"].notes
    assert "inputs filtered with CFC 180 (SAE J211-1)" in r.measures["D_C"].notes


def test_cli_filter_option_and_schema_setting(run, tmp_path):
    t, a = half_sine_head()
    log = write_h5(tmp_path / "head.h5", {"time": t, "bodies": {"head": {"acceleration": a}}, "joints": {}})
    comps = np.column_stack([reference_filter(list(a[:, k]), 1e-4, 1000) for k in range(3)])
    expected = hic(t, np.linalg.norm(comps, axis=1) / G, 0.015).value
    result, record = run.json("--schema", "canonical", "--filter", "j211", log)
    assert result.exit_code == 0
    assert record["measures"]["D_H"]["peak"] == pytest.approx(expected, rel=1e-9)
    schema = tmp_path / "s.yaml"
    schema.write_text("name: s\nsegments:\n  head: {body: head}\ncriteria:\n  D_H: {filter: j211}\n")
    result, record = run.json("--schema", schema, log)
    assert record["measures"]["D_H"]["peak"] == pytest.approx(expected, rel=1e-9)
    result, record = run.json("--schema", schema, "--filter", "none", log)
    assert record["measures"]["D_H"]["peak"] == pytest.approx(hic(t, np.linalg.norm(a, axis=1) / G, 0.015).value)
    uneven = write_h5(tmp_path / "uneven.h5", {"time": np.r_[t[:500], t[500:] + 5e-5],
                                                 "bodies": {"head": {"acceleration": a}}, "joints": {}})
    result = run("--schema", "canonical", "--filter", "j211", uneven)
    assert result.exit_code == 2
    assert "uneven.h5: time: filtering needs uniform sampling" in result.stderr
