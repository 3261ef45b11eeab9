"""score_batch gives, rollout by rollout, what score_arrays gives."""

from __future__ import annotations

import numpy as np
import pytest

from injurycli import InjuryError, score_arrays
from injurycli.core.batch import score_batch
from test_monitor import constants, random_log


def per_rollout(log: dict, b: int) -> tuple[dict, dict]:
    segs, joints = constants()
    s = {r: {**segs[r], **{k: v[b] for k, v in ch.items()}} for r, ch in log["segments"].items()}
    j = {r: {**joints[r], **{k: v[b] for k, v in ch.items()}} for r, ch in log["joints"].items()}
    return s, j


def batched(log: dict) -> tuple[dict, dict]:
    segs, joints = constants()
    return ({r: {**segs[r], **ch} for r, ch in log["segments"].items()},
            {r: {**joints[r], **ch} for r, ch in log["joints"].items()})


def same(a, b) -> None:
    assert a.to_dict() == b.to_dict()


@pytest.mark.parametrize("hic", ["standard", "fixed"])
@pytest.mark.parametrize("n", [25, 400])  # shorter than most windows, and longer than all
def test_each_rollout_equals_score_arrays(hic, n):
    rng = np.random.default_rng(n)
    t = np.cumsum(rng.uniform(0.5e-4, 2e-4, n))  # uneven steps, shared by the rollouts
    log = random_log(rng, n, (5,))
    reports = score_batch(t, *batched(log), hic=hic, acceleration="kinematic", quaternion="xyzw")
    assert len(reports) == 5
    for b, r in enumerate(reports):
        same(r, score_arrays(t, *per_rollout(log, b), hic=hic, acceleration="kinematic", quaternion="xyzw"))
    assert len({r.value for r in reports}) == 5  # the rollouts differ


def test_own_times_per_rollout_and_chunks(monkeypatch):
    import injurycli.core.batch as batch

    monkeypatch.setattr(batch, "CHUNK_SAMPLES", 150)  # 150 // 60 = 2 rollouts per chunk (and one of 1)
    rng = np.random.default_rng(3)
    n = 60
    log = random_log(rng, n, (5,))
    shared = np.arange(n) * 3e-4
    for b, r in enumerate(score_batch(shared, *batched(log))):
        same(r, score_arrays(shared, *per_rollout(log, b)))
    own = np.cumsum(rng.uniform(1e-4, 5e-4, (5, n)), axis=1)
    for b, r in enumerate(score_batch(own, *batched(log))):
        same(r, score_arrays(own[b], *per_rollout(log, b)))


def test_bad_rollout_is_named():
    rng = np.random.default_rng(4)
    log = random_log(rng, 30, (3,))
    log["segments"]["chest"]["acceleration"][2, 7, 1] = np.nan
    with pytest.raises(InjuryError, match=r"rollout 2: .*segments.chest.acceleration.*sample 7"):
        score_batch(np.arange(30) * 1e-4, *batched(log))
    with pytest.raises(InjuryError, match="one batch size"):
        score_batch(np.arange(30) * 1e-4, {"chest": {"acceleration": np.zeros((30, 3))}})


@pytest.mark.parametrize("threads", [1, 3])
def test_threads_give_the_numpy_forms_reports(monkeypatch, jit_mode, threads):
    import injurycli.core.batch as batch

    monkeypatch.setattr(batch, "CHUNK_SAMPLES", 100)  # one rollout of 70 samples a chunk: 7 chunks
    rng = np.random.default_rng(5)
    n = 70
    t = np.arange(n) * 3e-4
    log = random_log(rng, n, (7,))
    reports = score_batch(t, *batched(log), threads=threads)  # compiled kernels in threads, or numpy's
    monkeypatch.setenv("INJURYCLI_JIT", "0")  # the reference: numpy's forms, one call per rollout
    for b, r in enumerate(reports):
        same(r, score_arrays(t, *per_rollout(log, b)))


def test_first_bad_rollout_is_named_whatever_the_threads(monkeypatch):
    import injurycli.core.batch as batch

    monkeypatch.setattr(batch, "CHUNK_SAMPLES", 30)  # a chunk per rollout, scored by 4 threads
    rng = np.random.default_rng(6)
    log = random_log(rng, 30, (6,))
    log["joints"]["neck"]["force_on_child"][4, 3, 0] = np.inf  # a later chunk fails too
    log["segments"]["head"]["orientation"][1, 9] = (2.0, 0.0, 0.0, 0.0)
    with pytest.raises(InjuryError, match=r"rollout 1: .*segments.head.orientation.*sample 9"):
        score_batch(np.arange(30) * 1e-4, *batched(log), threads=4)


def test_the_default_threads_and_jobs_are_the_cores_this_process_may_use(monkeypatch):
    import os

    from injurycli.core.cpus import cores

    assert cores() == len(os.sched_getaffinity(0))
    monkeypatch.setattr(os, "sched_getaffinity", lambda pid: {3, 5, 7})  # a process pinned to three cores
    assert cores() == 3
    monkeypatch.setattr(os, "sched_getaffinity", lambda pid: set())
    assert cores() == 1  # never none
    monkeypatch.delattr(os, "sched_getaffinity")  # where the affinity is unknown: the machine's count
    monkeypatch.setattr(os, "cpu_count", lambda: 6)
    assert cores() == 6
    monkeypatch.setattr(os, "cpu_count", lambda: None)
    assert cores() == 1
