"""The level of a signal that a peak or an IARV stands for is the reduction's to say."""

import numpy as np

from injurycli import score_arrays
from injurycli.core.reduction import HIC, WINDOW_AVERAGE, Options, Peak, Reduction
from injurycli.core import catalogue
from injurycli.core.catalogue import Defaults, Measure, Needs
from injurycli.core.measures import resultant_g


def test_hic_level_inverts_the_hic_of_a_constant():
    # 100 g held for 15 ms: HIC = 100**2.5 * 0.015 = 1500, so 1500 over 15 ms stands for 100 g.
    assert abs(HIC.level(1500.0, (0.01, 0.025)) - 100.0) < 1e-9
    assert not HIC.peak_is_level and WINDOW_AVERAGE.peak_is_level
    assert WINDOW_AVERAGE.level(42.0, (0.0, 1.0)) == 42.0


def test_report_levels_follow_each_measures_reduction():
    t = np.arange(0, 0.05, 1e-4)
    a = np.zeros((t.size, 3))
    a[100:251, 2] = 100 * 9.80665  # 100 g for 15 ms
    r = score_arrays(t, {"head": {"acceleration": a}, "chest": {"acceleration": a}})
    head, chest = r.measures["D_H"], r.measures["D_C"]
    # HIC of a 15 ms plateau at 100 g is 1500; the level it stands for is 100 g.
    assert abs(head.peak - 1500.0) < 1e-6 and abs(head.window_average() - 100.0) < 1e-9
    # the IARV 700 over the same 15 ms window: (700 / 0.015) ** 0.4
    assert abs(head.iarv_level() - (700 / 0.015) ** 0.4) < 1e-9
    assert chest.window_average() == chest.peak and chest.iarv_level() == 60.0


def test_a_registered_reduction_with_its_own_level_is_used():
    # a made-up reduction reporting twice the peak sample; its level halves it back
    twice = Reduction("twice-peak", lambda t, v, w, o: Peak(2 * float(v.max()), float(t[0]), float(t[-1])),
                      lambda value, duration: value / 2)
    m = Measure("D_TWICE", "chest", "g2", resultant_g("chest"), Needs(acceleration=("chest",)), twice,
                Defaults(window=0.003, iarv=10.0))
    catalogue.register(m)
    try:
        t = np.arange(0, 0.01, 1e-3)
        a = np.zeros((t.size, 3))
        a[3, 2] = 5 * 9.80665
        r = score_arrays(t, {"chest": {"acceleration": a}})
        x = r.measures["D_TWICE"]
        assert x.peak == 10.0 and x.window_average() == 5.0 and x.iarv_level() == 5.0
    finally:
        catalogue.unregister("D_TWICE")
