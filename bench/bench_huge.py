"""A log too long for memory, scored in chunks: peak RSS and time against h5py reading it.

Run: ``python bench/bench_huge.py [--samples N] [--dir DIR]`` (``bench/run.py`` calls it for its
"huge log" row). The log is ``samples/head_first.h5`` repeated to N samples (every dataset of
it, float32 as recorded, time continued at its step) written to DIR (default: the system's
temporary directory; N = 10^7 takes about 8.6 GB, so check ``df -h`` first). Measured, each in
a fresh process:

- ``injury-score LOG`` with the default memory budget: wall time, and its peak RSS
  (``resource.getrusage(RUSAGE_CHILDREN).ru_maxrss`` of a parent that runs only it);
- the baseline: h5py reading every dataset the schema maps, one after the other, whole.

The ratio is the scoring's time over the baseline's. The file is read through the page
cache in both (the baseline runs first, after the file is written).
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
SAMPLE = ROOT / "samples" / "head_first.h5"
BLOCK = 1 << 18


def write_log(path: Path, n: int) -> Path:
    """``samples/head_first.h5`` repeated to ``n`` samples, written a block at a time."""
    import h5py
    import numpy as np

    with h5py.File(SAMPLE, "r") as src, h5py.File(path, "w") as out:
        out.attrs.update(dict(src.attrs))
        names: list[str] = []
        src.visititems(lambda name, obj: names.append(name) if isinstance(obj, h5py.Dataset) else None)
        t = src["time"][()]
        step = float(np.median(np.diff(t)))
        for name in names:
            ds = src[name]
            data = ds[()]
            for group in ("bodies", "joints"):
                prefix = name.rpartition("/")[0]
                if prefix.startswith(group) and prefix in src and src[prefix].attrs:
                    out.require_group(prefix).attrs.update(dict(src[prefix].attrs))
            target = out.create_dataset(name, shape=(n,) + ds.shape[1:], dtype=ds.dtype)
            for start in range(0, n, BLOCK):
                stop = min(n, start + BLOCK)
                if name == "time":
                    target[start:stop] = t[0] + np.arange(start, stop) * step
                else:
                    target[start:stop] = np.take(data, np.arange(start, stop) % data.shape[0], axis=0)
    return path


def mapped(path: Path) -> list[str]:
    """The datasets the log's schema maps and a scoring reads."""
    from injurycli.api import resolve_schema
    from injurycli.files.chunks import open_source
    from injurycli.files.stream import block_log, read_names

    source = open_source(path)
    head = block_log(source, {})
    schema, _ = resolve_schema(head, None)
    names = read_names(schema, head)
    source.close()
    return names


READ = """
import sys, h5py
with h5py.File(sys.argv[1], "r") as f:
    for name in sys.argv[2:]:
        f[name][()]
"""

PEAK = """
import resource, subprocess, sys, time
start = time.perf_counter()
done = subprocess.run(sys.argv[1:], capture_output=True)
wall = time.perf_counter() - start
if done.returncode not in (0, 1):
    sys.exit(done.stderr.decode()[-2000:])
print(wall, resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss * 1024)
"""


def peak(command: list[str]) -> tuple[float, int]:
    """Wall time (s) and peak RSS (bytes) of a command, run by a parent that runs only it."""
    out = subprocess.run([sys.executable, "-c", PEAK, *command], capture_output=True, text=True, check=True)
    wall, rss = out.stdout.split()
    return float(wall), int(rss)


def measure(path: Path, budget: str | None = None) -> dict[str, float]:
    """The scoring's and the baseline's wall time and peak RSS on ``path`` (with
    ``--memory-budget budget`` if given)."""
    names = mapped(path)
    base_wall, base_rss = peak([sys.executable, "-c", READ, str(path), *names])
    option = [] if budget is None else ["--memory-budget", budget]
    wall, rss = peak([sys.executable, "-m", "injurycli", "-f", "ndjson", *option, str(path)])
    return {"wall": wall, "rss": rss, "base_wall": base_wall, "base_rss": base_rss,
            "size": path.stat().st_size}


def runs(path: Path, budget: str | None, repeat: int) -> list[dict[str, float]]:
    """:func:`measure` ``repeat`` times, sorted by the ratio (each run's scoring over its own
    baseline, measured just before it)."""
    return sorted((measure(path, budget) for _ in range(max(1, repeat))), key=lambda m: m["wall"] / m["base_wall"])


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--samples", type=int, default=10_000_000)
    parser.add_argument("--dir", default=tempfile.gettempdir())
    parser.add_argument("--keep", action="store_true", help="keep the log written")
    parser.add_argument("--repeat", type=int, default=1, help="runs; the best and the median are printed")
    args = parser.parse_args(argv)
    path = Path(args.dir) / f"huge-{args.samples}.h5"
    start = time.perf_counter()
    if not path.exists():
        write_log(path, args.samples)
    print(f"log: {path} ({path.stat().st_size / 1e9:.2f} GB, written in {time.perf_counter() - start:.0f} s)")
    try:
        found = runs(path, None, args.repeat)
    finally:
        if not args.keep:
            os.unlink(path)
    for label, m in (("best", found[0]), ("median", found[len(found) // 2])):
        print(f"{label} of {len(found)}: injury-score {m['wall']:.1f} s, peak RSS {m['rss'] / 2**20:.0f} MiB; h5py "
              f"reading the mapped datasets {m['base_wall']:.1f} s ({m['base_rss'] / 2**20:.0f} MiB); ratio "
              f"{m['wall'] / m['base_wall']:.2f}x")


if __name__ == "__main__":
    main()
