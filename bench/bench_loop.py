"""Benchmark: the online monitor, the live MuJoCo recorder and batched scoring.

Run: ``python bench/bench_loop.py [--repeat 3] [--rollouts 256] [--skip-batch]``.
Every figure is measured ``--repeat`` times, each time against its baseline in
the same run, and printed as best and median:

1. ``Monitor.update``, one character, all seventeen measures, one step per call
   (3.3 kHz), against re-scoring the last 0.1 s with ``score_arrays`` every step
   (what a game could do without it); and a batch of B = 1024 characters in one
   call against 1024 single-character updates (the loop it replaces). Each step's
   mappings of arrays (what an engine hands over) are made before the clock runs.
2. ``MujocoRecorder.step`` (logging every sample) against a plain ``mj_step`` on
   the bundled CMU humanoid (0.3 ms steps, a fall); and with a monitor attached
   (keeping no samples) against the recorder's cost plus a monitor's update.
3. ``score_batch`` of rollouts x 4 s at 3.3 kHz (one thread per core) against one
   ``score_arrays`` call per rollout (results checked equal), and against itself in
   one thread (``threads=1``); a batch's time per rollout against its floor, one
   numpy pass over the rollout's inputs (``np.max`` of each input array: every
   scorer reads each input at least once); and where a batch's time goes in one
   thread, per rollout (checks, signals, window maxima and HIC, guard, reports),
   against one ``score_arrays`` call as installed, one with every kernel compiled
   (``INJURYCLI_JIT=1``) and a compiled call on a 200-sample log (the part of a
   call that does not grow with the log, which is all a batch can save in one
   thread: the rest is the scorer's own arithmetic on each sample, done once per
   sample in both).

Where numba is installed the monitor's steps and a batch's kernels run compiled;
the first monitor and the first batch in the process load numba (about 1-2 s,
outside the monitor's clock; in the first repeat of the batch's).
"""

from __future__ import annotations

import argparse
import os
import statistics
import sys
import time
from contextlib import contextmanager
from pathlib import Path
from typing import Callable, Iterator

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests"))
from test_monitor import constants, random_log  # noqa: E402

from injurycli import score_arrays  # noqa: E402
from injurycli.core import jit  # noqa: E402
from injurycli.core.batch import score_batch  # noqa: E402
from injurycli.core.cpus import cores  # noqa: E402
from injurycli.core.monitor import Monitor  # noqa: E402

RATE = 3300.0


def per_call(fn: Callable[[], object], calls: int) -> float:
    """Seconds per call of ``fn`` over ``calls`` calls."""
    t0 = time.perf_counter()
    for _ in range(calls):
        fn()
    return (time.perf_counter() - t0) / calls


def report(name: str, unit: str, scale: float, pairs: list[tuple[float, float]], base: str, *,
           invert: bool = False, target: str = "") -> None:
    """Print best and median of a figure, its baseline and their ratio.

    ``pairs`` are (ours, baseline) seconds from one run each; the ratio is baseline / ours
    (how many times faster), or ours / baseline with ``invert`` (how many times the cost).
    """
    ours = [p[0] for p in pairs]
    theirs = [p[1] for p in pairs]
    ratios = [a / b if invert else b / a for a, b in pairs]
    best = min(ratios) if invert else max(ratios)
    aim = f" (target {target})" if target else ""
    print(f"{name}: best {min(ours) * scale:.1f} {unit}, median {statistics.median(ours) * scale:.1f} {unit}; "
          f"{base}: best {min(theirs) * scale:.1f} {unit}, median {statistics.median(theirs) * scale:.1f} "
          f"{unit}; ratio best {best:.2f}x, median {statistics.median(ratios):.2f}x{aim}")


def monitor_feed(batch: int | None, steps: int, seed: int = 0) -> tuple[Monitor, Callable[[], None]]:
    """A monitor of the full character and a function feeding it the next step."""
    shape = () if batch is None else (batch,)
    log = random_log(np.random.default_rng(seed), steps, shape)
    if batch is not None:  # each step's (B, k) arrays contiguous, as a vector environment gives them
        log = {g: {r: {k: np.ascontiguousarray(np.moveaxis(v, 1, 0)) for k, v in ch.items()}
                   for r, ch in group.items()} for g, group in log.items()}
    segs, joints = constants()
    m = Monitor(segs, joints, batch=batch)
    index = {"i": 0}
    given = [({r: {k: v[i] for k, v in ch.items()} for r, ch in log["segments"].items()},
              {r: {k: v[i] for k, v in ch.items()} for r, ch in log["joints"].items()}) for i in range(steps)]

    def feed() -> None:
        i = index["i"]
        m.update(i / RATE, *given[i])
        index["i"] = i + 1

    return m, feed


def rescore_feed(steps: int, seed: int = 0) -> Callable[[], None]:
    """Without a monitor: score_arrays on the last 0.1 s of the log, every step."""
    log = random_log(np.random.default_rng(seed), steps)
    segs, joints = constants()
    span = int(0.1 * RATE)
    index = {"i": span}

    def feed() -> None:
        i = index["i"]
        cut = slice(i - span, i)
        score_arrays(np.arange(i - span, i) / RATE,
                     {r: {**segs[r], **{k: v[cut] for k, v in ch.items()}} for r, ch in log["segments"].items()},
                     {r: {**joints[r], **{k: v[cut] for k, v in ch.items()}} for r, ch in log["joints"].items()})
        index["i"] = i + 1

    return feed


def bench_monitor(repeat: int) -> None:
    single, batched, numpy_only = [], [], []
    for _ in range(repeat):
        _, feed = monitor_feed(None, 2400)
        with jit_setting("0"):  # the numpy form (without the fast extra), made and fed alike
            _, feed_numpy = monitor_feed(None, 2400)
            for _ in range(200):
                feed_numpy()
        for _ in range(200):  # past the longest window: the steady state
            feed()
        one, rescore, plain = interleaved(feed, rescore_feed(1000), feed_numpy, steps=600, chunk=100)
        numpy_only.append((one, plain))
        _, feed_b = monitor_feed(1024, 170)
        for _ in range(130):  # past the longest window (35 ms) here too
            feed_b()
        many = per_call(feed_b, 40)
        single.append((one, rescore))
        batched.append((many, 1024 * per_call(feed, 1000)))
    report("monitor, one character, 17 measures, one step per update", "us/step", 1e6, single,
           "score_arrays on the last 0.1 s every step", target="monitor <= 200 us")
    report("monitor, B = 1024 in one update", "ms/step", 1e3, batched, "1024 single updates",
           target="monitor <= 2 ms")
    form = "compiled steps (numba)" if jit.available() else "numpy only: the fast extra is not installed"
    report(f"monitor, one character, as installed ({form})", "us/step", 1e6, numpy_only,
           "the numpy form (INJURYCLI_JIT=0)")


def interleaved(*fns: Callable[[], object], steps: int, chunk: int = 50) -> tuple[float, ...]:
    """Seconds per call of each of ``fns``, timed in alternating chunks of calls.

    Load on a shared machine comes and goes; alternating every ``chunk`` calls puts the
    same load on all, so their ratios hold even when the absolute figures wander.
    """
    total = [0.0] * len(fns)
    for _ in range(steps // chunk):
        for k, fn in enumerate(fns):
            total[k] += per_call(fn, chunk)
    return tuple(t / (steps // chunk) for t in total)


def bench_recorder(repeat: int) -> None:
    import copy

    import mujoco

    from injurycli.apps.study import FallSimulator, draw_falls
    from injurycli.engines.mujoco import MujocoRecorder

    fall = draw_falls(1, 1)[0]
    sim = FallSimulator()
    m = sim.model
    steps = 3000
    alone, attached = [], []
    for _ in range(repeat):
        # Twin simulations of one fall (the recorder leaves the motion alone): the plain
        # steps and the recorded ones meet the same contacts at the same time.
        sim.reset(fall)
        plain_d, rec_d, live_d, bare_d = (sim.data, *(copy.copy(sim.data) for _ in range(3)))
        rec = MujocoRecorder(m, rec_d, "cmu-humanoid", capacity=steps + 1)
        recorded, plain = interleaved(rec.step, lambda: mujoco.mj_step(m, plain_d), steps=steps)
        alone.append((recorded, plain))
        # A recorder feeding a monitor and one that does not, on twins of the fall, both past
        # the monitor's longest window; the update measured apart on a warmed-up monitor.
        lean, bare = MujocoRecorder(m, live_d, "cmu-humanoid"), MujocoRecorder(m, bare_d, "cmu-humanoid")
        lean.attach(keep=False)
        _, feed = monitor_feed(None, 1600)
        for _ in range(200):
            lean.step(), bare.step(), feed()
        live, logged, update = interleaved(lean.step, bare.step, feed, steps=1200)
        attached.append((live, logged + update))
    report("recorder step (logging every sample)", "us/step", 1e6, alone,
           "plain mj_step", invert=True, target="<= 1.3x")
    report("recorder with a monitor attached", "us/step", 1e6, attached,
           "recorder + monitor update measured apart", invert=True, target="~1x")


def bench_batch(repeat: int, rollouts: int) -> None:
    n = int(4.0 * RATE)
    t = np.arange(n) / RATE
    log = random_log(np.random.default_rng(1), n, (rollouts,))
    segs, joints = constants()
    segments = {r: {**segs[r], **ch} for r, ch in log["segments"].items()}
    jnts = {r: {**joints[r], **ch} for r, ch in log["joints"].items()}

    def rollout(b: int | slice, time: np.ndarray) -> tuple[np.ndarray, dict, dict]:
        return (time, {r: {**segs[r], **{k: v[b].reshape(-1, v.shape[-1]) for k, v in ch.items()}}
                       for r, ch in log["segments"].items()},
                {r: {**joints[r], **{k: v[b].reshape(-1, v.shape[-1]) for k, v in ch.items()}}
                 for r, ch in log["joints"].items()})

    arrays = [v for group in log.values() for ch in group.values() for v in ch.values()]
    floor = lambda: [np.max(a[b]) for b in range(rollouts) for a in arrays]  # noqa: E731
    pairs, alone, floors, ones, compiled, tiny, phases = [], [], [], [], [], [], []
    for _ in range(repeat):
        t0 = time.perf_counter()
        reports = score_batch(t, segments, jnts)
        batched = time.perf_counter() - t0
        t0 = time.perf_counter()
        singles = [score_arrays(*rollout(b, t)) for b in range(rollouts)]
        loop = time.perf_counter() - t0
        assert all(a.to_dict() == b.to_dict() for a, b in zip(reports, singles))
        pairs.append((batched, loop))
        one_thread = per_call(lambda: score_batch(t, segments, jnts, threads=1), 1)
        alone.append((batched, one_thread))
        floors.append((batched / rollouts, per_call(floor, 1) / rollouts))
        ones.append(min(per_call(lambda: score_arrays(*rollout(0, t)), 3) for _ in range(2)))
        with jit_setting("1"):
            compiled.append(min(per_call(lambda: score_arrays(*rollout(0, t)), 3) for _ in range(2)))
            tiny.append(min(per_call(lambda: score_arrays(*_head(rollout(0, t), 200)), 5) for _ in range(2)))
        phases.append(batch_phases(t, segments, jnts, rollouts))
    threads = cores()
    report(f"score_batch, {rollouts} rollouts x 4 s at 3.3 kHz ({threads} threads)", "s", 1.0, pairs,
           f"{rollouts} score_arrays calls", target=">= 10x")
    report(f"score_batch, {threads} threads", "s", 1.0, alone, "the same batch in one thread (threads=1)")
    report("score_batch per rollout", "ms", 1e3, floors, "its floor, one numpy pass over the rollout's "
           "inputs (np.max of each input array)", invert=True)
    best = min(phases, key=lambda p: sum(p.values()))
    one, fast = min(ones), min(compiled)
    parts = ", ".join(f"{k} {v * 1e3:.1f}" for k, v in best.items())
    pass_ = min(f for _, f in floors)
    print(f"score_batch per rollout in one thread (best run): {sum(best.values()) * 1e3:.1f} ms: {parts} ms. "
          f"One score_arrays call: best {one * 1e3:.1f} ms as installed "
          f"({'numba' if jit.available() else 'numpy only'}), {fast * 1e3:.1f} ms with every kernel compiled "
          f"(INJURYCLI_JIT=1), of which {min(tiny) * 1e3:.1f} ms does not grow with the log (a compiled call on "
          f"200 samples). One pass over a rollout's inputs: {pass_ * 1e3:.2f} ms, so a call is "
          f"{one / pass_:.1f}x that floor; the batch is {sum(best.values()) / pass_:.1f}x it in one thread. "
          f">= 10x needs <= {one * 1e2:.1f} ms per rollout in all")


@contextmanager
def jit_setting(value: str) -> Iterator[None]:
    """``INJURYCLI_JIT=value`` while in the block: ``1`` compiles every kernel whatever its size,
    ``0`` none."""
    saved = os.environ.get("INJURYCLI_JIT")
    os.environ["INJURYCLI_JIT"] = value
    try:
        yield
    finally:
        if saved is None:
            del os.environ["INJURYCLI_JIT"]
        else:
            os.environ["INJURYCLI_JIT"] = saved


def batch_phases(t: np.ndarray, segments: dict, joints: dict, rollouts: int) -> dict[str, float]:
    """Seconds per rollout that score_batch spends in each of its phases (one run, one thread)."""
    import injurycli.core.batch as batch

    spent = {"checks": 0.0, "signals": 0.0, "window maxima and HIC": 0.0, "guard": 0.0}
    names = {"_rows_character": "checks", "_signals": "signals", "_reduce_rows": "window maxima and HIC",
             "guard_result": "guard"}
    saved = {name: getattr(batch, name) for name in names}

    def timed(fn: Callable[..., object], phase: str) -> Callable[..., object]:
        def run(*args: object, **kw: object) -> object:
            t0 = time.perf_counter()
            try:
                return fn(*args, **kw)
            finally:
                spent[phase] += time.perf_counter() - t0
        return run

    for name, phase in names.items():
        setattr(batch, name, timed(saved[name], phase))
    try:
        t0 = time.perf_counter()
        batch.score_batch(t, segments, joints, threads=1)
        total = time.perf_counter() - t0
    finally:
        for name, fn in saved.items():
            setattr(batch, name, fn)
    spent["reports and the rest"] = total - sum(spent.values())
    return {k: v / rollouts for k, v in spent.items()}


def _head(call: tuple[np.ndarray, dict, dict], k: int) -> tuple[np.ndarray, dict, dict]:
    """A score_arrays call's arguments cut to their first ``k`` samples."""
    time, segments, joints = call
    cut = lambda group: {r: {c: (v[:k] if isinstance(v, np.ndarray) and v.ndim == 2 else v)  # noqa: E731
                             for c, v in ch.items()} for r, ch in group.items()}
    return time[:k], cut(segments), cut(joints)


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--repeat", type=int, default=3)
    p.add_argument("--rollouts", type=int, default=256)
    p.add_argument("--skip-batch", action="store_true")
    args = p.parse_args()
    bench_monitor(args.repeat)
    bench_recorder(args.repeat)
    if not args.skip_batch:
        bench_batch(args.repeat, args.rollouts)


if __name__ == "__main__":
    main()
