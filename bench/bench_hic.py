"""Benchmark: HIC15 on 100,000 samples at 10 kHz against a vectorised brute force.

Run: ``python bench/bench_hic.py``. Prints, for an impact-like and a random
signal, the time of a straightforward numpy brute force over every window
length, the time of :func:`injurycli.core.hic.hic`, their ratio, and checks that the
two agree to 1e-12 relative.
"""

from __future__ import annotations

import time

import numpy as np

from injurycli.core.hic import HIC15, hic

RATE = 10_000.0
N = 100_000


def brute_force(t: np.ndarray, a: np.ndarray, window: float) -> float:
    """Every window of every length up to ``window``: one vectorised pass per lag."""
    c = np.concatenate([[0.0], np.cumsum(0.5 * (a[1:] + a[:-1]) * np.diff(t))])
    best = 0.0
    lag = 1
    while lag < t.size:
        length = t[lag:] - t[:-lag]
        ok = length <= window * (1 + 1e-9)
        if not ok.any():
            break
        h = length[ok] * ((c[lag:][ok] - c[:-lag][ok]) / length[ok]) ** 2.5
        best = max(best, float(h.max()))
        lag += 1
    return best


def impact_signal(rng: np.random.Generator) -> np.ndarray:
    """Low background noise with a few half-sine impacts of 20-150 g, 2-20 ms."""
    t = np.arange(N) / RATE
    a = np.abs(rng.normal(1.0, 0.3, N))
    for _ in range(8):
        t0, dur, amp = rng.uniform(0, t[-1] - 0.03), rng.uniform(0.002, 0.02), rng.uniform(20, 150)
        inside = (t >= t0) & (t <= t0 + dur)
        a[inside] += amp * np.sin(np.pi * (t[inside] - t0) / dur)
    return a


def random_signal(rng: np.random.Generator) -> np.ndarray:
    """Uniform white noise in 0-100 g: no impact stands out, pruning is hardest."""
    return rng.uniform(0.0, 100.0, N)


def timed(fn, *args, repeat: int = 3) -> tuple[float, object]:
    best, out = np.inf, None
    for _ in range(repeat):
        start = time.perf_counter()
        out = fn(*args)
        best = min(best, time.perf_counter() - start)
    return best, out


def main() -> None:
    rng = np.random.default_rng(20261213)
    t = np.arange(N) / RATE
    print(f"HIC15, {N} samples at {RATE:.0f} Hz")
    print(f"{'signal':<8} {'brute force':>12} {'injurycli':>10} {'ratio':>7}  agree")
    for name, make in (("impact", impact_signal), ("random", random_signal)):
        a = make(rng)
        tb, ref = timed(brute_force, t, a, HIC15, repeat=1)
        tf, res = timed(hic, t, a, HIC15)
        rel = abs(res.value - ref) / ref
        assert rel <= 1e-12, f"{name}: {res.value} != {ref} (rel {rel:.2e})"
        print(f"{name:<8} {tb * 1e3:>10.1f}ms {tf * 1e3:>8.1f}ms {tb / tf:>6.1f}x  {rel:.1e}")


if __name__ == "__main__":
    main()
