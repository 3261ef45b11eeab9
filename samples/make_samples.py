"""Write the bundled sample logs: three CMU humanoid falls recorded with MuJoCo.

Run from the repository root (needs the ``mujoco`` extra)::

    python samples/make_samples.py

Each log holds the last 0.45 s of a 0.8 s fall from a centre-of-mass height of
2.5 m (the impact lands about 0.2 s into the log), with the study's set-up (timestep 0.0003 s, low-gain PD holding the T-pose, the model's own
contacts), stored as float32 with gzip and carrying its schema, so that
``injury-score samples/<log>.h5`` needs no flags. ``feet_first`` is also
written as gzip-compressed CSV, with the bundled schema named in a
``# schema:`` line and every float32 value printed with 17 digits, so that
both files hold the same numbers and score the same.
"""

from __future__ import annotations

import gzip
import math
from pathlib import Path

import numpy as np

from injurycli.apps.study import SCHEMA, Fall, FallSimulator

HERE = Path(__file__).resolve().parent
DURATION = 0.8
START = 0.35  # s: the first part of the fall, in the air, is not logged
FALLS = {
    "head_first": Fall(2.5, math.pi, 0.0),
    "feet_first": Fall(2.5, 0.0, 0.0),
    "back_first": Fall(2.5, -math.pi / 2, 0.6),
}
CSV_SAMPLES = ("feet_first",)


def write_csv(h5_path: Path, csv_path: Path, schema: str) -> None:
    """Copy an HDF5 log's channels into the CSV layout of SPEC §7."""
    import h5py

    columns: dict[str, np.ndarray] = {}
    with h5py.File(h5_path, "r") as f:
        time = f["time"][()]

        def visit(name: str, obj: object) -> None:
            if isinstance(obj, h5py.Dataset) and name != "time":
                data = obj[()]
                names = "wxyz" if data.shape[1] == 4 else "xyz"
                for k, c in enumerate(names):
                    columns[f"{name}.{c}"] = data[:, k]

        f.visititems(visit)
    header = ["time", *columns]
    table = np.column_stack([time, *columns.values()])
    with gzip.open(csv_path, "wt", compresslevel=9) as out:
        out.write(f"# schema: {schema}\n")
        out.write(",".join(header) + "\n")
        np.savetxt(out, table, delimiter=",", fmt="%.17g")


def main() -> None:
    sim = FallSimulator()
    for name, fall in FALLS.items():
        rec = sim.run(fall, DURATION, start=START)
        path = HERE / f"{name}.h5"
        rec.save(path, dtype="float32", compression="gzip", compression_level=9)
        print(f"wrote {path.relative_to(HERE.parent)} ({path.stat().st_size / 1e6:.2f} MB)")
        if name in CSV_SAMPLES:
            csv_path = path.with_suffix(".csv.gz")
            write_csv(path, csv_path, SCHEMA)
            print(f"wrote {csv_path.relative_to(HERE.parent)} ({csv_path.stat().st_size / 1e6:.2f} MB)")


if __name__ == "__main__":
    main()
