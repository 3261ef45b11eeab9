"""The online monitor equals the offline scorer on the log so far; events, resets, bounds."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from injurycli import score_arrays
from injurycli.core.errors import InjuryError, InputArrayError
from injurycli.core.monitor import Monitor

G = 9.80665
SEGMENTS = ("head", "chest", "pelvis", "lower_arm_l", "lower_arm_r", "hand_l", "hand_r",
            "upper_leg_l", "upper_leg_r", "lower_leg_l", "lower_leg_r", "foot_l", "foot_r")
JOINTS = ("neck", "wrist_l", "wrist_r", "ankle_l", "ankle_r")
LEGS = {"upper_leg_l": 7.0, "upper_leg_r": 7.2, "lower_leg_l": 3.1, "lower_leg_r": 3.0}


def constants() -> tuple[dict, dict]:
    segs = {r: ({"mass": LEGS[r], "long_axis": [0.1, 0.2, 1.0]} if r in LEGS else {}) for r in SEGMENTS}
    joints = {j: ({"axis": [0.0, 0.0, 1.0]} if j == "neck" else {}) for j in JOINTS}
    return segs, joints


def random_log(rng: np.random.Generator, n: int, batch: tuple[int, ...] = ()) -> dict:
    """Every channel of a character, (*batch, n, k): impacts on noise; the wrists one-sided."""
    def vec(scale: float) -> np.ndarray:
        x = rng.normal(size=batch + (n, 3)) * scale
        spikes = rng.random(batch + (n, 1)) < 0.05
        return np.where(spikes, x * 20, x)

    q = rng.normal(size=batch + (n, 4))
    log = {"segments": {r: {"acceleration": vec(30.0), "orientation": q / np.linalg.norm(q, axis=-1,
                                                                                          keepdims=True)}
                        for r in SEGMENTS},
           "joints": {j: {"force_on_parent": vec(300.0), "force_on_child": vec(300.0)} for j in JOINTS}}
    for side in ("l", "r"):  # one side given: the other is assumed (Newton's third law)
        del log["joints"][f"wrist_{side}"]["force_on_parent"]
    return log


def sliced(log: dict, index) -> tuple[dict, dict]:
    pick = lambda group: {r: {k: v[index] for k, v in ch.items()} for r, ch in group.items()}
    return pick(log["segments"]), pick(log["joints"])


def offline(t: np.ndarray, log: dict, hic: str, **options):
    segs, joints = constants()
    s, j = sliced(log, slice(None))
    return score_arrays(t, {r: {**segs[r], **s[r]} for r in s},
                        {r: {**joints[r], **j[r]} for r in j}, hic=hic, **options,
                        guard=False)  # the online monitor keeps no signal for the artefact guard


def assert_same(online, ref) -> None:
    for mid, m in ref.measures.items():
        o = online.measures[mid]
        assert o.available == m.available and o.reason == m.reason, mid
        if m.available:
            assert o.value == pytest.approx(m.value, rel=1e-12, abs=1e-300), mid
            assert o.peak == pytest.approx(m.peak, rel=1e-12, abs=1e-300), mid
    for name, value in ref.aggregates.items():
        assert online.aggregates[name] == pytest.approx(value, rel=1e-12), name
    for name, value in ref.regions.items():
        assert online.regions[name] == pytest.approx(value, rel=1e-12), name
    assert online.warnings == ref.warnings


steps = st.lists(st.sampled_from([1e-4, 3e-4, 1e-3, 2.5e-3, 5e-3, 1.7e-4]), min_size=1, max_size=8)


@settings(max_examples=25, deadline=None, derandomize=True,
          suppress_health_check=[HealthCheck.too_slow, HealthCheck.function_scoped_fixture])
@given(seed=st.integers(0, 2**32 - 1), n=st.integers(2, 90), hic=st.sampled_from(["standard", "fixed"]),
       dts=steps, blocks=st.lists(st.integers(1, 17), min_size=1, max_size=12))
def test_equals_the_offline_scorer_on_every_prefix(jit_mode, seed, n, hic, dts, blocks):
    # Uneven steps drawn from a few sizes (window edges then fall on and between
    # samples) with a random jitter; fed one step at a time and in blocks.
    rng = np.random.default_rng(seed)
    dt = rng.choice(dts, size=n) * rng.uniform(0.5, 1.5, size=n)
    t = 1.0 + np.cumsum(dt)
    log = random_log(rng, n)
    segs, joints = constants()
    one, block = Monitor(segs, joints, hic=hic), Monitor(segs, joints, hic=hic)
    for i in range(n):
        one.update(t[i], *sliced(log, i))
        if i >= 1 and (i % 7 == 0 or i == n - 1):
            assert_same(one.report(), offline(t[:i + 1], sliced_log(log, slice(0, i + 1)), hic))
    at = 0
    for count, size in enumerate(blocks * (n // max(1, sum(blocks)) + 1)):
        if at >= n:
            break
        end = min(n, at + size)
        block.update(t[at:end] if end - at > 1 else t[at], *sliced(log, slice(at, end) if end - at > 1 else at))
        at = end
        if at >= 2 and (count % 3 == 0 or at == n):
            assert_same(block.report(), offline(t[:at], sliced_log(log, slice(0, at)), hic))


def sliced_log(log: dict, index) -> dict:
    s, j = sliced(log, index)
    return {"segments": s, "joints": j}


@settings(max_examples=10, deadline=None, derandomize=True,
          suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(seed=st.integers(0, 2**32 - 1), hic=st.sampled_from(["standard", "fixed"]))
def test_a_batch_equals_its_characters_scored_alone_with_their_own_times_and_restarts(jit_mode, seed, hic):
    rng = np.random.default_rng(seed)
    b, n = 3, 80
    t = np.cumsum(rng.uniform(0.5e-4, 6e-4, size=(b, n)), axis=1)
    log = random_log(rng, n, (b,))
    segs, joints = constants()
    m = Monitor(segs, joints, batch=b, hic=hic)
    restart_at = 30  # character 1 starts a new episode here (time starts over)
    for i in range(n):
        if i == restart_at:
            m.reset(np.array([False, True, False]))
        ti = t[:, i].copy()
        if i >= restart_at:
            ti[1] = t[1, i] - t[1, restart_at]
        m.update(ti, *sliced(log, (slice(None), i)))
    for k in range(b):
        lo = restart_at if k == 1 else 0
        tk = t[k, lo:] - (t[k, restart_at] if k == 1 else 0.0)
        ref = offline(tk, sliced_log(log, (k, slice(lo, n))), hic)
        assert_same(m.report(k), ref)
    state = m.state()
    assert state.value.shape == (b, 17) and state.samples.tolist() == [n, n - restart_at, n]


def test_events_fire_once_at_the_iarv_and_at_the_callers_levels(jit_mode):
    # The chest at 90 g for 10 ms: D_C reaches 0.5 when 30 g has been held over
    # a 3 ms window (at 33 ms... any later) and 1.0 once 60 g is averaged (never
    # below 90 g's 1.5). Left ankle load 12 kN (|F| of 6 kN on each side).
    seen = []
    m = Monitor({"chest": {}, "lower_leg_l": {}, "foot_l": {}}, {"ankle_l": {}},
                levels={"D_C": [0.5, 1.0], "legs": 1.0}, on_event=seen.append)
    dt = 1e-4
    events = []
    for i in range(400):
        on = 100 <= i < 200
        a = [0.0, 0.0, 90 * G if on else 0.0]
        f = [0.0, 0.0, 6e3 if on else 0.0]  # |F| on both sides: 12 kN
        events += m.update(i * dt, {"chest": {"acceleration": a}},
                           {"ankle_l": {"force_on_parent": f, "force_on_child": f}})
    assert events == seen
    assert [(e.kind, e.id, e.level) for e in events] == [("measure", "D_C", 0.5), ("measure", "D_C", 1.0),
                                                         ("region", "legs", 1.0)]
    half, full, legs = events
    # 0.5 IARV = 30 g mean over 3 ms: the 90 g step ramp must have covered 1 ms of the window.
    assert half.time == pytest.approx(0.0100 + 0.0010 + 0.5 * dt, abs=1.01 * dt)
    assert full.time == pytest.approx(0.0100 + 0.0020 + 0.5 * dt, abs=1.01 * dt)
    assert legs.value >= 1.0 and legs.time <= 0.0100 + 0.0070 + dt
    final = m.state()
    assert final.value[m.ids.index("D_C")] == pytest.approx(1.5, rel=1e-12)
    # 100 samples at 12 kN: a 9.9 ms plateau and two ramps of half a step, in a 10 ms window.
    assert final.regions["legs"] == pytest.approx(12 * 0.00995 / 0.010 / 8, rel=1e-12)


def test_memory_is_bounded_by_the_longest_window_not_the_episode():
    m = Monitor({"head": {}, "chest": {}})
    rng = np.random.default_rng(0)
    for i in range(3000):
        m.update(i * 1e-4, {"head": {"acceleration": rng.normal(size=3)},
                            "chest": {"acceleration": rng.normal(size=3)}})
    # HIC15 at 10 kHz needs 151 samples: the ring holds the next power of two.
    assert m.ring.capacity == 256


def test_bad_input_is_one_clear_error(jit_mode):
    m = Monitor({"chest": {}})
    m.update(0.0, {"chest": {"acceleration": [0, 0, 1.0]}})
    with pytest.raises(InputArrayError, match="not strictly increasing"):
        m.update(0.0, {"chest": {"acceleration": [0, 0, 1.0]}})
    with pytest.raises(InputArrayError, match=r"segments.chest.acceleration.*expected shape \(3,\)"):
        m.update(1.0, {"chest": {"acceleration": [0, 1.0]}})
    with pytest.raises(InputArrayError, match="segments.head: not declared"):
        m.update(1.0, {"head": {"acceleration": [0, 0, 1.0]}})
    with pytest.raises(InputArrayError, match="channels differ"):
        m.update(1.0, {"chest": {"acceleration": [0, 0, 1.0], "orientation": [1.0, 0, 0, 0]}})
    with pytest.raises(InjuryError, match="at least 2 samples"):
        Monitor({"chest": {}}).report()
    with pytest.raises(InputArrayError, match="not finite"):
        m.update(2.0, {"chest": {"acceleration": [0, np.nan, 1.0]}})


def test_filtered_criteria_are_refused_online():
    with pytest.raises(InjuryError, match="criteria.D_C.filter: CFC filtering cannot be applied online"):
        Monitor({"chest": {}}, criteria={"D_C": {"filter": 180}})


@settings(max_examples=20, deadline=None, derandomize=True,
          suppress_health_check=[HealthCheck.too_slow, HealthCheck.function_scoped_fixture])
@given(seed=st.integers(0, 2**32 - 1), hic=st.sampled_from(["standard", "fixed"]),
       rate=st.sampled_from([1e4, 3300.0, 2000.0, 1234.5]), n=st.integers(2, 160),
       uneven_from=st.one_of(st.none(), st.integers(1, 150)), levels=st.sampled_from([1.0, 50.0]),
       every=st.sampled_from([11, 40]), block=st.sampled_from([1, 1, 5, 30]))
def test_uniform_steps_take_the_fast_path_and_still_equal_the_offline_scorer(jit_mode, seed, hic, rate, n, uneven_from,
                                                                            levels, every, block):
    # Uniform steps: windows of whole steps (10 kHz; 10 ms at 3.3 kHz) and of steps and a
    # fraction (3 ms at 3.3 kHz); then, from ``uneven_from`` on, jittered steps. With levels
    # out of reach the steps wait in blocks until a result is asked for (every ``every``),
    # whether they come one per update or ``block`` per update.
    from injurycli.core.online import UniformWindows

    rng = np.random.default_rng(seed)
    dt = np.full(n, 1.0 / rate)
    if uneven_from is not None:
        dt[uneven_from:] *= rng.uniform(0.5, 1.5, size=max(0, n - uneven_from))
    t = 2.0 + np.concatenate([[0.0], np.cumsum(dt[1:])])
    log = random_log(rng, n)
    segs, joints = constants()
    m = Monitor(segs, joints, hic=hic, levels=levels)
    for lo in range(0, n, block):
        hi = min(n, lo + block)
        if block == 1:
            m.update(t[lo], *sliced(log, lo))
        else:
            m.update(t[lo:hi], *sliced(log, slice(lo, hi)))
        i = hi - 1
        if i >= 1 and (i // every > lo // every or lo % every == 0 or i == n - 1):
            assert_same(m.report(), offline(t[:i + 1], sliced_log(log, slice(0, i + 1)), hic))
    if uneven_from is None or uneven_from >= n - 1:
        assert isinstance(m._windows, UniformWindows)  # the fast path held throughout


@settings(max_examples=6, deadline=None, derandomize=True,
          suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(seed=st.integers(0, 2**32 - 1), other_rate=st.sampled_from([3300.0, 2000.0]))
def test_a_uniform_batch_with_restarts_equals_its_characters_scored_alone(jit_mode, seed, other_rate):
    # Character 1 starts over mid-way, stepping at its own (uniform) rate.
    rng = np.random.default_rng(seed)
    b, n, restart_at = 3, 150, 60
    t = np.tile(np.arange(n) / 3300.0, (b, 1))
    t[1, restart_at:] = np.arange(n - restart_at) / other_rate
    log = random_log(rng, n, (b,))
    segs, joints = constants()
    m = Monitor(segs, joints, batch=b)
    for i in range(n):
        if i == restart_at:
            m.reset(np.array([False, True, False]))
        m.update(t[:, i], *sliced(log, (slice(None), i)))
    for k in range(b):
        lo = restart_at if k == 1 else 0
        assert_same(m.report(k), offline(t[k, lo:], sliced_log(log, (k, slice(lo, n))), "standard"))


def pelvis_over_chest(ch):
    """|a_pelvis| + 0.5 |a_chest z| in g: a measure from outside the package, of no family."""
    p, c = ch.segments["pelvis"].acceleration, ch.segments["chest"].acceleration
    return (np.sqrt((p ** 2).sum(axis=1)) + 0.5 * np.abs(c[:, 2])) / G


def test_options_and_an_outside_measure_equal_the_offline_scorer(jit_mode):
    # Kinematic accelerations, xyzw quaternions, the neck's axis given in the world, one
    # registered measure (computed by its own signal on the monitor's buffers).
    from injurycli.core import catalogue
    from injurycli.core.catalogue import Defaults, Measure, Needs

    outside = Measure("D_XO", region="torso", unit="g", signal=pelvis_over_chest,
                      needs=Needs(acceleration=("pelvis", "chest")), criteria=Defaults(window=0.004, iarv=50.0))
    catalogue.register(outside)
    try:
        rng = np.random.default_rng(7)
        n = 120
        t = np.arange(n) / 3300.0
        log = random_log(rng, n)
        axis = rng.normal(size=(n, 3)) * 3.0
        log["joints"]["neck"]["axis_world"] = axis
        options = dict(acceleration="kinematic", quaternion="xyzw", gravity=(0.0, -9.8, 0.0))
        segs, joints = constants()
        m = Monitor(segs, joints, **options)
        for i in range(n):
            m.update(float(t[i]), *sliced(log, i))
        s, j = sliced(log, slice(None))
        ref = score_arrays(t, {r: {**segs[r], **s[r]} for r in s}, {r: {**joints[r], **j[r]} for r in j},
                           **options, guard=False)
        assert ref.measures["D_XO"].available and ref.measures["D_NC"].available
        assert_same(m.report(), ref)
    finally:
        catalogue.unregister("D_XO")


def write_step(inputs, log: dict, i: int) -> None:
    """Write step ``i`` of ``log`` into a monitor's :class:`StepInputs` arrays, as an engine would."""
    seg, jnt = log["segments"], log["joints"]
    for k, role in enumerate(inputs.acceleration_roles):
        inputs.acceleration[k] = seg[role]["acceleration"][i]
    for k, role in enumerate(inputs.orientation_roles):
        inputs.orientation[:, k] = seg[role]["orientation"][i]
    for k, role in enumerate(inputs.joint_roles):
        for side, name in enumerate(("force_on_parent", "force_on_child")):
            if name in jnt[role]:
                inputs.force[side, k] = jnt[role][name][i]
            else:  # a side not fed: whatever is there is replaced by the other side's negative
                inputs.force[side, k] = np.nan


@pytest.mark.parametrize("options", [{}, dict(acceleration="kinematic", quaternion="xyzw", hic="fixed")])
def test_steps_written_into_the_monitors_arrays_equal_updates(jit_mode, options):
    # One monitor fed through update, a twin through step_inputs / update_inputs (the first
    # step through update, which fixes the channels): the same state at every step, bit for
    # bit, events and a restart included; and the offline scorer's values at the end.
    rng = np.random.default_rng(11)
    n = 400
    t = np.cumsum(rng.choice([1e-4, 3e-4, 3e-4, 3e-4], size=n))  # uniform stretches, and not
    log = random_log(rng, n)
    segs, joints = constants()
    events: list = [[], []]
    ref, live = (Monitor(segs, joints, levels=[0.5, 1.0], on_event=e.append, **options) for e in events)
    assert live.step_inputs() is None  # before the first update
    for m in (ref, live):
        m.update(float(t[0]), *sliced(log, 0))
    inputs = live.step_inputs()
    # The roles some measure reads (no measure reads the arms' accelerations).
    assert {"head", "chest", "foot_l"} <= set(inputs.acceleration_roles) <= set(SEGMENTS)
    assert set(inputs.joint_roles) == set(JOINTS)
    for i in range(1, n):
        if i == 250:
            ref.reset(), live.reset()
        assert ref.update(float(t[i]), *sliced(log, i)) == (write_step(inputs, log, i) or
                                                             live.update_inputs(float(t[i])))
        a, b = ref.state(), live.state()
        for name in ("value", "peak", "window", "short", "time", "samples"):
            np.testing.assert_array_equal(getattr(b, name), getattr(a, name))
    assert events[0] == events[1] and len(events[0]) > 0
    rest = {k: v for k, v in options.items() if k != "hic"}
    assert_same(live.report(), offline(t[250:], sliced_log(log, slice(250, n)), options.get("hic", "standard"),
                                       **rest))


def test_a_bad_value_written_into_the_monitors_arrays_names_its_channel(jit_mode):
    m = Monitor({"chest": {}, "head": {}})
    m.update(0.0, {"chest": {"acceleration": [0, 0, 1.0]}, "head": {"acceleration": [0, 0, 1.0]}})
    inputs = m.step_inputs()
    assert Monitor({"chest": {}}, batch=2).step_inputs() is None
    inputs.acceleration[:] = [[0, 0, 1.0], [0, 0, 2.0]]
    m.update_inputs(1e-3)
    inputs.acceleration[inputs.acceleration_roles.index("head")] = [0, np.inf, 1.0]
    with pytest.raises(InputArrayError, match="segments.head.acceleration: not finite"):
        m.update_inputs(2e-3)
    inputs.acceleration[:] = 0.0
    with pytest.raises(InputArrayError, match="not strictly increasing"):
        m.update_inputs(1e-3)


@settings(max_examples=6, deadline=None, derandomize=True,
          suppress_health_check=[HealthCheck.too_slow, HealthCheck.function_scoped_fixture])
@given(seed=st.integers(0, 2**32 - 1), hic=st.sampled_from(["standard", "fixed"]),
       block=st.sampled_from([1, 1, 7]), scale=st.sampled_from([0.3, 1.0]))
def test_events_come_in_the_update_whose_log_first_reaches_the_level(jit_mode, seed, hic, block, scale):
    # Uniform steps (the steps wait in blocks and are bounded, not scored, until a level may
    # be near): every (measure or region, level) event is returned by exactly the update
    # after which the offline score of the log so far first reaches the level.
    rng = np.random.default_rng(seed)
    n = 260
    t = 0.5 + np.arange(n) / 3300.0
    log = random_log(rng, n)
    for group in log.values():  # quiet at first, louder later: levels are reached mid-way
        for ch in group.values():
            for k, v in ch.items():
                if k != "orientation":
                    v *= scale * np.linspace(0.05, 1.0, n)[:, None] ** 2
    levels = [0.02, 0.1, 0.3, 1.0]
    segs, joints = constants()
    m = Monitor(segs, joints, hic=hic, levels=levels)
    reached: set = set()
    for lo in range(0, n, block):
        hi = min(n, lo + block)
        got = (m.update(t[lo], *sliced(log, lo)) if hi - lo == 1
               else m.update(t[lo:hi], *sliced(log, slice(lo, hi))))
        now = set()
        if hi >= 2:
            ref = offline(t[:hi], sliced_log(log, slice(0, hi)), hic)
            scores = {k: r.value for k, r in ref.measures.items() if r.available}
            scores.update({k: v for k, v in ref.regions.items() if v == v})
            now = {(k, level) for k, v in scores.items() for level in levels if v >= level}
        assert sorted((e.id, e.level) for e in got) == sorted(now - reached), hi
        reached |= now
    assert len(reached) > 10


def test_each_steps_signals_are_the_offline_scorers(jit_mode):
    # The signals of every step (computed for one row at a time, in the buffers) against each
    # measure's own signal on the whole log: the compiled loop does the offline arithmetic
    # (rotations included) bit for bit; numpy rotates all bones in one product, to rounding.
    from injurycli.core import catalogue
    from injurycli.core.character import character_arrays

    rng = np.random.default_rng(5)
    n = 300
    t = np.arange(n) / 3300.0
    log = random_log(rng, n)
    segs, joints = constants()
    m = Monitor(segs, joints)
    steps = []
    for i in range(n):
        m.update(float(t[i]), *sliced(log, i))
        steps.append(m._frames[1].values[:, 0].copy())
    s, j = sliced(log, slice(None))
    ch = character_arrays(t, {r: {**segs[r], **s[r]} for r in s}, {r: {**joints[r], **j[r]} for r in j})
    for k, c in enumerate(m._live):
        want = catalogue.get(c.id).signal(ch)
        got = np.array(steps)[:, k]
        if jit_mode == "numba":
            assert got.tobytes() == want.tobytes(), c.id
        else:
            np.testing.assert_allclose(got, want, rtol=1e-12, atol=1e-9, err_msg=c.id)


@pytest.mark.parametrize("hic, batch, block", [("standard", None, 1), ("fixed", None, 5), ("standard", 3, 1),
                                               ("fixed", 3, 4)])
def test_the_compiled_steady_state_gives_the_numpy_forms_doubles(monkeypatch, hic, batch, block):
    # Two monitors on the same (compiled) signals, one taking the steady state's steps in compiled
    # loops, the other in numpy's blocks: the same state after every update, bit for bit, and the
    # same events; through a restart (batch), a step off the uniform case and uneven steps after it.
    pytest.importorskip("numba", reason="the fast extra (numba) is not installed")
    from injurycli.core import online

    monkeypatch.setenv("INJURYCLI_JIT", "1")
    rng = np.random.default_rng(13)
    n, shape = 700, () if batch is None else (batch,)
    t = np.arange(n) / 3300.0
    t[500:] += np.cumsum(rng.uniform(0.0, 2e-4, size=n - 500))  # uneven from sample 500 on
    log = random_log(rng, n, shape)
    segs, joints = constants()
    compiled, reference = (Monitor(segs, joints, hic=hic, batch=batch, levels=[0.3, 1.0, 3.0]) for _ in "ab")

    def feed(m: Monitor, lo: int, hi: int) -> list:
        pick = slice(lo, hi) if hi - lo > 1 else lo
        tt = t[pick] if batch is None else np.broadcast_to(t[pick], shape + np.shape(t[pick])).copy()
        return m.update(float(tt) if np.ndim(tt) == 0 else tt, *sliced(log, pick if batch is None
                                                                          else (slice(None), pick)))

    steady = 0
    for lo in range(0, n, block):
        hi = min(n, lo + block)
        if lo == 300 and batch:
            compiled.reset(np.array([False, True, False])), reference.reset(np.array([False, True, False]))
        with monkeypatch.context() as m:
            if lo == 0:  # the first update makes a monitor's loops: none for the reference
                m.setattr(online.Steady, "make", classmethod(lambda cls: None))
            want = feed(reference, lo, hi)
        assert feed(compiled, lo, hi) == want
        steady += compiled._fast
        a, b = compiled.state(), reference.state()
        for name in ("value", "peak", "window", "short", "time", "samples"):
            np.testing.assert_array_equal(getattr(a, name), getattr(b, name), err_msg=name)
    assert compiled._steady is not None and reference._steady is None
    assert steady > 150 / block  # the compiled steady state took a good part of the steps
