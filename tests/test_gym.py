"""The Gymnasium wrappers on Humanoid-v5: single and vector envs, scores, penalty, schema."""

from __future__ import annotations

import numpy as np
import pytest

gym = pytest.importorskip("gymnasium")
mujoco = pytest.importorskip("mujoco")

from injurycli import score_arrays  # noqa: E402
from injurycli.engines.gym import InjuryVectorWrapper, InjuryWrapper, _Substeps  # noqa: E402
from injurycli.files.schema import load_schema  # noqa: E402

MISSING = {"D_H", "D_NC", "D_NT", "D_WL", "D_WR"}


def actions(env, n, seed=1):
    rng = np.random.default_rng(seed)
    return [rng.uniform(env.action_space.low, env.action_space.high) for _ in range(n)]


def test_wrapping_leaves_the_motion_alone_and_scores_every_substep(monkeypatch):
    plain = gym.make("Humanoid-v5")
    wrapped = InjuryWrapper(gym.make("Humanoid-v5"), penalty=0.0)
    kept = []  # every block the wrapper feeds, to score offline independently of the monitor
    take = _Substeps.take
    monkeypatch.setattr(_Substeps, "take", lambda self: kept.append(take(self)) or kept[-1])
    o1, _ = plain.reset(seed=3)
    o2, _ = wrapped.reset(seed=3)
    np.testing.assert_array_equal(o1, o2)
    for a in actions(plain, 12):
        o1, r1, *_ = plain.step(a)
        o2, r2, _, _, info = wrapped.step(a)
        np.testing.assert_array_equal(o1, o2)
        assert r1 == r2
    t = np.concatenate([k[0] for k in kept])
    frame_skip = wrapped.unwrapped.frame_skip
    assert t.size == 12 * frame_skip  # every physics substep, none twice
    np.testing.assert_allclose(np.diff(t), wrapped.unwrapped.model.opt.timestep, rtol=1e-9)
    seg = {r: {c: np.concatenate([k[1][r][c] for k in kept if k[0].size]) for c in kept[-1][1][r]}
           for r in kept[-1][1]}
    jnt = {r: {c: np.concatenate([k[2][r][c] for k in kept if k[0].size]) for c in kept[-1][2][r]}
           for r in kept[-1][2]}
    schema = load_schema("gym-humanoid")
    model = wrapped.unwrapped.model
    for role, spec in schema.segments.items():
        seg[role]["mass"] = float(model.body(spec.body).mass[0]) if spec.mass is None else spec.mass
        seg[role]["long_axis"] = spec.long_axis
    want = score_arrays(t, seg, jnt)
    injury = info["injury"]
    assert {k for k, v in injury["measures"].items() if np.isnan(v)} == MISSING
    for mid, m in want.measures.items():
        if m.available:
            assert injury["measures"][mid] == pytest.approx(m.value, rel=1e-12), mid
    assert injury["aggregate"] == pytest.approx(want.aggregates["mean"], rel=1e-12)
    assert np.isnan(injury["regions"]["head"]) and injury["regions"]["legs"] > 0


def test_penalty_adds_up_to_the_final_score_and_refine_keeps_dt():
    base = gym.make("Humanoid-v5")
    dt = base.unwrapped.dt
    env = InjuryWrapper(gym.make("Humanoid-v5"), penalty=2.5, refine=3)
    plain = InjuryWrapper(gym.make("Humanoid-v5"), refine=3)
    assert env.unwrapped.dt == pytest.approx(dt) and env.unwrapped.frame_skip == 15
    env.reset(seed=0)
    plain.reset(seed=0)
    total = 0.0
    for a in actions(env, 15):
        _, r, *_, info = env.step(a)
        _, r0, *_ = plain.step(a)
        total += r0 - r
    assert total == pytest.approx(2.5 * info["injury"]["aggregate"], rel=1e-9)


def test_the_schema_is_the_models():
    model = gym.make("Humanoid-v5").unwrapped.model
    schema = load_schema("gym-humanoid")
    for role in ("upper_leg_l", "upper_leg_r", "lower_leg_l", "lower_leg_r"):
        body = schema.segments[role].body
        assert schema.segments[role].mass == pytest.approx(float(model.body(body).mass[0]), rel=1e-12)
        geom = model.geom(f"{body}1")  # the bone's capsule
        axis = np.empty(3)
        mujoco.mju_rotVecQuat(axis, np.array([0.0, 0.0, 1.0]), geom.quat)
        u = np.asarray(schema.segments[role].long_axis)
        assert abs(abs(axis @ u) / np.linalg.norm(u) - 1) < 1e-6, role
    for role in ("ankle_l", "ankle_r"):
        side = "left" if role.endswith("l") else "right"
        foot = model.body(f"{side}_foot")
        assert model.body(foot.parentid[0]).name == f"{side}_shin"


def test_vector_env_matches_single_envs_and_starts_characters_over_on_autoreset():
    n = 3
    vec = InjuryVectorWrapper(gym.make_vec("Humanoid-v5", n, vectorization_mode="sync"))
    singles = [InjuryWrapper(gym.make("Humanoid-v5")) for _ in range(n)]
    vec.reset(seed=[10, 11, 12])
    for i, s in enumerate(singles):
        s.reset(seed=10 + i)
    acts = actions(singles[0], 80, seed=5)
    done = np.zeros(n, dtype=bool)
    ended = np.full(n, -10)
    restarted = 0
    for k, a in enumerate(acts):
        batch = np.stack([a] * n)
        _, _, term, trunc, info = vec.step(batch)
        agg = info["injury"]["aggregate"]
        assert agg.shape == (n,)
        for i, s in enumerate(singles):
            if done[i]:
                continue
            _, _, t1, t2, single = s.step(a)
            assert agg[i] == pytest.approx(single["injury"]["aggregate"], rel=1e-12)
            for mid, v in single["injury"]["measures"].items():
                assert info["injury"]["measures"][mid][i] == pytest.approx(v, rel=1e-12, nan_ok=True)
        for i in np.flatnonzero(ended == k - 1):  # the step after an end: the vector reset that env
            assert np.isnan(agg[i]) and vec.monitor.state().samples[i] == 0
            restarted += 1
        new = (term | trunc) & ~done
        ended[new] = k
        done |= new
    assert restarted, "no episode ended within the run: the autoreset path was not exercised"


def test_scores_read_after_later_steps_are_still_their_steps_own():
    # info["injury"] is worked out when first read: read at the end of the episode, each
    # step's holds what reading it at once gives (a twin env, read every step).
    eager, lazy = InjuryWrapper(gym.make("Humanoid-v5")), InjuryWrapper(gym.make("Humanoid-v5"))
    eager.reset(seed=5), lazy.reset(seed=5)
    now, later = [], []
    for a in actions(eager, 10):
        now.append(dict(eager.step(a)[4]["injury"]))
        later.append(lazy.step(a)[4]["injury"])
    for a, b in zip(now, later):
        assert set(b) == set(a)
        np.testing.assert_array_equal(b["aggregate"], a["aggregate"])
        for k in ("measures", "regions", "aggregates"):
            assert b[k].keys() == a[k].keys()
            for name in a[k]:
                np.testing.assert_array_equal(b[k][name], a[k][name])
    assert len({float(x["aggregate"]) for x in now}) > 3  # the scores moved during the episode
