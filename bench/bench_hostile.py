"""Bounded cost on hostile logs: time and peak memory of ``injury-score`` on

1. an HDF5 log holding a never-written, compressed 1e9-element dataset the schema does
   not map (8 GB if read), against the same log without it;
2. a CSV log of about 200 MB, as a ratio of its size, against scoring a small CSV (the
   interpreter and imports alone).

Each is run in its own process; peak memory is that process's maximum resident set
size. Usage: ``python bench/bench_hostile.py [--csv-mb 200] [--repeat 3]``.
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import h5py
import numpy as np

G = 9.80665


def _log(n: int, dt: float = 5e-4, seed: int = 1) -> dict[str, np.ndarray]:
    rng = np.random.default_rng(seed)
    t = np.arange(n) * dt
    chans = {"time": t}
    for body in ("head", "chest", "pelvis", "foot_l", "foot_r"):
        chans[f"bodies/{body}/acceleration"] = rng.normal(0, 5 * G, (n, 3))
    chans["bodies/head/orientation"] = np.tile([1.0, 0, 0, 0], (n, 1))
    force = rng.normal(0, 300, (n, 3))
    chans["joints/neck/force_on_child"] = force
    chans["joints/neck/force_on_parent"] = -force
    return chans


def _h5(path: Path, huge: bool) -> Path:
    with h5py.File(path, "w") as f:
        for name, arr in _log(2001).items():
            f[name] = arr
        if huge:
            f.create_dataset("debug/never_written", shape=(10 ** 9,), dtype="f8", chunks=(1 << 20,),
                             compression="gzip")
    return path


def _csv(path: Path, megabytes: float) -> Path:
    chans = _log(10)
    names = [n if a.ndim == 1 else f"{n}.{c}" for n, a in chans.items()
             for c in (("",) if a.ndim == 1 else ("wxyz" if a.shape[1] == 4 else "xyz"))]
    names = [n.rstrip(".") for n in names]
    rows_per_chunk = 20000
    with path.open("w") as fh:
        fh.write("# schema: canonical\n" + ",".join(names) + "\n")
        k = 0
        while path.stat().st_size < megabytes * 1e6:
            chans = _log(rows_per_chunk, seed=k + 2)
            chans["time"] = chans["time"] + k * rows_per_chunk * 5e-4
            table = np.column_stack([a.reshape(rows_per_chunk, -1) for a in chans.values()])
            np.savetxt(fh, table, fmt="%.9g", delimiter=",")
            fh.flush()
            k += 1
    return path


def _run(args: list[str]) -> tuple[float, float, int]:
    """Wall time (s), peak RSS (MB) and exit status of ``injury-score args`` in its own process."""
    start = time.perf_counter()
    # Started from a fresh, small Python: a child's ru_maxrss counts the memory of the process
    # it was forked from, so run straight from a bench that holds a big table it would report
    # the bench's size, not the command's.
    proc = subprocess.run([sys.executable, "-c", _LAUNCH, sys.executable, "-m", "injurycli", *args],
                          stdout=subprocess.PIPE, stderr=subprocess.DEVNULL, text=True)
    elapsed = time.perf_counter() - start
    peak_kib, status = proc.stdout.split()
    return elapsed, int(peak_kib) / 1024, int(status)


_LAUNCH = """import os, subprocess, sys
proc = subprocess.Popen(sys.argv[1:], stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
_, status, usage = os.wait4(proc.pid, 0)
print(usage.ru_maxrss, os.waitstatus_to_exitcode(status))
"""


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--csv-mb", type=float, default=200)
    parser.add_argument("--repeat", type=int, default=3)
    opts = parser.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        big, small = _h5(Path(tmp, "unmapped.h5"), True), _h5(Path(tmp, "plain.h5"), False)
        print(f"HDF5 with a 1e9-element unmapped dataset: file {big.stat().st_size / 1e3:.0f} KB "
              f"(8000 MB if read)")
        for _ in range(opts.repeat):
            t1, m1, s1 = _run(["--schema", "canonical", str(big)])
            t0, m0, s0 = _run(["--schema", "canonical", str(small)])
            print(f"  with it: {t1:.2f} s, {m1:.0f} MB (exit {s1}); without: {t0:.2f} s, {m0:.0f} MB "
                  f"(exit {s0}); ratio {t1 / t0:.2f} in time, {m1 / m0:.2f} in memory")
        csv = _csv(Path(tmp, "big.csv"), opts.csv_mb)
        tiny = _csv(Path(tmp, "tiny.csv"), 0.01)
        size = csv.stat().st_size / 2 ** 20
        print(f"CSV of {size:.0f} MiB:")
        for _ in range(opts.repeat):
            t1, m1, s1 = _run([str(csv)])
            t0, m0, s0 = _run([str(tiny)])
            print(f"  {t1:.1f} s, peak {m1:.0f} MiB = {m1 / size:.2f} x its size (exit {s1}); a small CSV: "
                  f"{m0:.0f} MiB, so {(m1 - m0) / size:.2f} x beyond the interpreter")


if __name__ == "__main__":
    main()
