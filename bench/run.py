"""Every speed figure of injurycli against its baseline, measured in one run.

Run: ``python bench/run.py`` (``--small`` for small sizes, as CI does to keep it working;
``--repeat K`` to take the best of K). Prints one row per figure: what is measured, the
project's figure, the baseline's figure from the same run, and their ratio. Ratios, not
absolute times, are what to compare between machines; on a loaded machine repeat the run.

The CSV rows' baseline is pandas, which injurycli does not depend on: it is the ``bench``
extra (``pip install -e '.[bench]'``, included in ``all``).
"""

from __future__ import annotations

import argparse
import gzip
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Callable

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
SAMPLE = ROOT / "samples" / "head_first.h5"
sys.path.insert(0, str(ROOT / "bench"))

Row = tuple[str, str, str, str]


def best_of(fn: Callable[[], object], repeat: int) -> float:
    """The shortest wall time of ``repeat`` calls, s."""
    best = np.inf
    for _ in range(repeat):
        start = time.perf_counter()
        fn()
        best = min(best, time.perf_counter() - start)
    return best


def ms(seconds: float) -> str:
    return f"{seconds * 1e3:.1f} ms"


def hic_rows(n: int, repeat: int) -> list[Row]:
    import bench_hic
    from injurycli.core.hic import HIC15, hic

    bench_hic.N = n
    rng = np.random.default_rng(20261213)
    t = np.arange(n) / bench_hic.RATE
    rows = []
    for name, make in (("impact-like", bench_hic.impact_signal), ("white noise", bench_hic.random_signal)):
        a = make(rng)
        ours = best_of(lambda: hic(t, a, HIC15), repeat)
        base = best_of(lambda: bench_hic.brute_force(t, a, HIC15), 1)
        assert abs(hic(t, a, HIC15).value - bench_hic.brute_force(t, a, HIC15)) <= 1e-12 * hic(t, a, HIC15).value
        rows.append((f"HIC15, {n:.0e} samples, {name} (vs per-lag numpy brute force)", ms(ours), ms(base),
                     f"{base / ours:.1f}x faster"))
    return rows


def character(n: int, rate: float = 10_000.0) -> tuple[np.ndarray, dict, dict]:
    """Every channel of the canonical character, random, n samples at ``rate``."""
    from injurycli.core.inputs import JOINT_ROLES, SEGMENT_ROLES

    rng = np.random.default_rng(1)
    t = np.arange(n) / rate
    q = rng.normal(size=(n, 4))
    q /= np.linalg.norm(q, axis=1, keepdims=True)
    segments = {r: {"acceleration": rng.normal(0, 50, (n, 3)), "orientation": q, "mass": 5.0,
                    "long_axis": (0.0, 0.0, 1.0)} for r in SEGMENT_ROLES}
    joints = {r: {"force_on_parent": rng.normal(0, 500, (n, 3)), "force_on_child": rng.normal(0, 500, (n, 3))}
              for r in JOINT_ROLES}
    return t, segments, joints


def score_arrays_rows(n: int, repeat: int) -> list[Row]:
    """score_arrays against one pass over its inputs: with the numpy forms alone (what one call in
    a new process runs, too small to load numba: ``jit.MIN_VALUES``) and with the compiled
    kernels, numba loaded before the clock runs (what a loop of such calls runs once their work
    has repaid loading it, ``jit.LOAD_AFTER``; only with the fast extra)."""
    import os

    from injurycli import score_arrays
    from injurycli.core import jit

    t, segments, joints = character(n)
    inputs = [t] + [v for s in segments.values() for v in (s["acceleration"], s["orientation"])] \
        + [v for j in joints.values() for v in j.values()]
    base = best_of(lambda: [np.add.reduce(x, axis=None) for x in inputs], repeat)
    rows, before = [], os.environ.get("INJURYCLI_JIT")
    for setting, how in (("0", "numpy forms"), ("1", "compiled kernels")):
        if setting == "1" and not jit.available():
            continue
        os.environ["INJURYCLI_JIT"] = setting
        try:
            score_arrays(t, segments, joints)  # the compiled kernels loaded from numba's cache
            ours = best_of(lambda: score_arrays(t, segments, joints), repeat)
        finally:
            os.environ.pop("INJURYCLI_JIT") if before is None else os.environ.update(INJURYCLI_JIT=before)
        rows.append((f"score_arrays, {n / 1e4:g} s at 10 kHz, every channel, {how} (vs one pass over its inputs)",
                     ms(ours), ms(base), f"{ours / base:.0f}x one pass"))
    return rows


def mapped_reader() -> Callable[[str | Path], None]:
    """h5py reading only the datasets the sample's schema maps, whole, from a log like the
    sample: the baseline of the score_file and batch rows (no checks, no scoring)."""
    import h5py

    from injurycli.api import resolve_schema
    from injurycli.files.readers import read_log

    with read_log(SAMPLE) as log:
        schema, _ = resolve_schema(log, None)
    mapped = [schema.channels["time"]] + [schema.segment_channel(r, k) for r in schema.segments
                                          for k in ("acceleration", "orientation")] \
        + [schema.joint_channel(r, k) for r in schema.joints for k in ("force_on_parent", "force_on_child")]

    def read_mapped(path: str | Path) -> None:
        with h5py.File(path, "r") as fh:
            for name in mapped:
                if isinstance(name, str) and name in fh:
                    fh[name][()]

    return read_mapped


def score_file_row(repeat: int) -> Row:
    from injurycli import score_file

    read_mapped = mapped_reader()
    score_file(SAMPLE)
    ours = best_of(lambda: score_file(SAMPLE), repeat)
    base = best_of(lambda: read_mapped(SAMPLE), repeat)
    return ("score_file samples/head_first.h5 (vs h5py reading only the mapped datasets)", ms(ours), ms(base),
            f"{ours / base:.1f}x")


def startup_rows(repeat: int) -> list[Row]:
    """Start-up of one scored log and of ``--version`` against importing numpy and h5py: each
    command run ``5 * repeat`` times, the three in turn (so that a change of load falls on all
    alike); the ratio of the best times, and the median's in brackets."""
    import statistics

    def run(*args: str) -> Callable[[], object]:
        return lambda: subprocess.run([sys.executable, *args], capture_output=True, check=True)

    # As installed (pip compiles every module): with byte code, which an editable checkout run
    # with PYTHONDONTWRITEBYTECODE=1 would otherwise lack, compiling injurycli at each start.
    subprocess.run([sys.executable, "-m", "compileall", "-q", str(ROOT / "injurycli")], check=True)

    commands = {"base": run("-c", "import numpy, h5py"), "score": run("-m", "injurycli", str(SAMPLE)),
                "version": run("-m", "injurycli", "--version")}
    times: dict[str, list[float]] = {k: [] for k in commands}
    for _ in range(5 * repeat):
        for k, command in commands.items():
            times[k].append(best_of(command, 1))
    best = {k: min(v) for k, v in times.items()}
    median = {k: statistics.median(v) for k, v in times.items()}
    label = '(vs python -c "import numpy, h5py")'
    return [(f"injury-score samples/head_first.h5 {label}", ms(best["score"]), ms(best["base"]),
             f"{best['score'] / best['base']:.2f}x (median {median['score'] / median['base']:.2f}x)"),
            (f"injury-score --version {label}", ms(best["version"]), ms(best["base"]),
             f"{best['version'] / best['base']:.2f}x (median {median['version'] / median['base']:.2f}x)")]


def batch_rows(count: int) -> list[Row]:
    """``count`` hard links to the sample scored in one ``injury-score`` call: its CPU per log
    with ``-j 1`` (start-up included) against h5py reading only the mapped datasets of each of
    them, in this process (CPU per log: what reading these gzip-compressed logs with h5py costs
    before any check or score; the issue's target is 8 ms); and the wall time of ``-j 2``
    against ``-j 1``."""
    read_mapped = mapped_reader()
    with tempfile.TemporaryDirectory() as tmp:
        logs = []
        for k in range(count):
            target = Path(tmp) / f"{k}.h5"
            os.link(SAMPLE, target) if hasattr(os, "link") else target.write_bytes(SAMPLE.read_bytes())
            logs.append(str(target))

        def cpu(jobs: int) -> tuple[float, float]:
            start, wall = os.times(), time.perf_counter()
            subprocess.run([sys.executable, "-m", "injurycli", "-f", "ndjson", "-j", str(jobs), *logs],
                           capture_output=True, check=True)
            end = os.times()
            return (end.children_user + end.children_system - start.children_user - start.children_system,
                    time.perf_counter() - wall)

        cpu1, wall1 = cpu(1)
        _, wall2 = cpu(2)
        read_mapped(logs[0])
        start = time.process_time()
        for log in logs:
            read_mapped(log)
        floor = (time.process_time() - start) / count
    per_log = cpu1 / count
    return [(f"{count} sample logs in one call, -j 1: CPU per log (vs h5py reading only the mapped datasets)",
             ms(per_log), ms(floor), f"{per_log / floor:.2f}x h5py's read; {per_log / 0.008:.2f}x the 8 ms target"),
            (f"{count} sample logs: -j 2 wall time (vs -j 1)", ms(wall2), ms(wall1), f"{wall1 / wall2:.2f}x faster")]


def csv_rows(megabytes: float, repeat: int) -> list[Row]:
    """The CSV reader's time against ``pandas.read_csv`` on one file (a canonical log of
    white-noise channels, ``bench_hostile``'s): as installed, and by each parser it falls back
    to alone (pyarrow's, numpy's), the best and the median of ``repeat`` runs taken in turn;
    and the peak resident memory of ``injury-score`` scoring it, end to end in its own
    process, against the file's size."""
    import importlib.util

    import pandas
    from bench_hostile import _csv, _run

    from injurycli.files.readers import csv as reader
    from injurycli.files.readers import read_log

    found = {m: importlib.util.find_spec(m) is not None for m in ("numba", "pyarrow")}
    parsers = [("as installed", {})]
    if found["numba"] and found["pyarrow"]:
        parsers.append(("pyarrow's parser alone", {"FAST_BYTES": 1 << 62}))
    if found["numba"] or found["pyarrow"]:
        parsers.append(("numpy's parser alone", {"FAST_BYTES": 1 << 62, "ARROW_BYTES": 1 << 62}))

    def read(settings: dict[str, int]) -> float:
        default = {k: getattr(reader, k) for k in settings}
        for k, v in settings.items():
            setattr(reader, k, v)
        try:
            return best_of(lambda: dict(read_log(path).arrays), 1)
        finally:
            for k, v in default.items():
                setattr(reader, k, v)

    with tempfile.TemporaryDirectory() as tmp:
        path = _csv(Path(tmp) / "big.csv", megabytes)
        size = path.stat().st_size
        label = f"CSV log, {size / 1e6:.0f} MB"
        read({})  # numba and pyarrow loaded (as a scoring run's kernels would load numba)
        ratios: list[list[float]] = [[] for _ in parsers]
        times: list[list[float]] = [[] for _ in parsers]
        bases = []
        for _ in range(repeat):  # taken in turn, so that a change of load falls on all alike
            base = best_of(lambda: pandas.read_csv(path, skiprows=1), 1)
            bases.append(base)
            for k, (_, settings) in enumerate(parsers):
                times[k].append(read(settings))
                ratios[k].append(times[k][-1] / base)
        runs = [_run([str(path)]) for _ in range(repeat)]
    peak, status = min(r[1] for r in runs), max(r[2] for r in runs)  # MiB; exit status
    mib = size / 2 ** 20
    if status != 0:
        return [(f"{label}: injury-score failed (exit {status})", "-", "-", "-")]
    parser = "compiled parser (the fast extra)" if found["numba"] else \
        "pyarrow's parser (the csv extra)" if found["pyarrow"] else "numpy's parser (no extra)"
    rows = []
    for k, (what, _) in enumerate(parsers):
        what = f"read, {parser}" if k == 0 else f"read, {what}"
        median = sorted(ratios[k])[len(ratios[k]) // 2]
        rows.append((f"{label}: {what} (vs pandas.read_csv)", ms(min(times[k])), ms(min(bases)),
                     f"{min(ratios[k]):.2f}x pandas" + (f" (median of {repeat}: {median:.2f}x)" if repeat > 1 else "")))
    return rows + [(f"{label}: injury-score peak RSS (vs the file's size)", f"{peak:.0f} MiB", f"{mib:.0f} MiB",
                    f"{peak / mib:.2f}x its size")]


def huge_rows(samples: int, budget: str | None, repeat: int = 1) -> list[Row]:
    """A log of ``samples`` samples scored in chunks (bench/bench_huge.py): peak RSS, and time
    against h5py reading the mapped datasets (the best ratio of ``repeat`` runs, and the median);
    the log written to the temporary directory."""
    import shutil

    import bench_huge

    folder = Path(tempfile.gettempdir())
    need = samples * 900 * 1.1
    if shutil.disk_usage(folder).free < need:
        return [(f"{samples:,}-sample log in chunks", "skipped", "-",
                 f"needs {need / 1e9:.1f} GB free in {folder}")]
    path = bench_huge.write_log(folder / f"injurycli-bench-huge-{os.getpid()}.h5", samples)
    try:
        found = bench_huge.runs(path, budget, repeat)
    finally:
        path.unlink()
    m, median = found[0], found[len(found) // 2]
    label = f"{samples:,}-sample log ({m['size'] / 1e9:.2g} GB) in chunks"
    if budget is not None:
        label += f", --memory-budget {budget}"
    return [(f"{label}: time (vs h5py reading the mapped datasets)", f"{m['wall']:.2f} s",
             f"{m['base_wall']:.2f} s", f"{m['wall'] / m['base_wall']:.2f}x"
             + (f" (median of {len(found)}: {median['wall'] / median['base_wall']:.2f}x)" if len(found) > 1 else "")),
            (f"{label}: peak RSS (vs the 300 MB target)", f"{max(r['rss'] for r in found) / 1e6:.0f} MB", "300 MB",
             f"{max(r['rss'] for r in found) / 300e6:.2f}x target")]


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--small", action="store_true", help="small sizes (seconds, for CI)")
    parser.add_argument("--repeat", type=int, default=3, help="best of this many runs (default 3)")
    args = parser.parse_args(argv)
    small, repeat = args.small, 1 if args.small else args.repeat
    rows: list[Row] = []
    rows += hic_rows(2_000 if small else 100_000, repeat)
    rows.extend(score_arrays_rows(2_000 if small else 40_000, repeat))
    rows.append(score_file_row(repeat))
    rows += startup_rows(repeat)
    rows += batch_rows(4 if small else 200)
    rows += huge_rows(20_000, "4M") if small else huge_rows(10_000_000, None, repeat)
    rows += csv_rows(0.2 if small else 200, repeat)
    widths = [max(len(r[i]) for r in rows + [("what", "injurycli", "baseline", "ratio")]) for i in range(4)]
    for row in [("what", "injurycli", "baseline", "ratio"), tuple("-" * w for w in widths), *rows]:
        print("  ".join(cell.ljust(w) for cell, w in zip(row, widths)).rstrip())


if __name__ == "__main__":
    main()
