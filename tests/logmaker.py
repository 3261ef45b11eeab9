"""Build motion logs in tests: a character whose seventeen measures are known by hand,
and writers for the canonical HDF5 and CSV layouts (docs/model.md §7)."""

from __future__ import annotations

import gzip
import io
from pathlib import Path
from typing import Any

import numpy as np

G = 9.80665
DT = 0.0005
N = 2001  # 1 s at 2 kHz
IDENTITY = (1.0, 0.0, 0.0, 0.0)  # wxyz
C45 = float(np.cos(np.pi / 4))

# The hand calculation (proper accelerations, forces in N, masses in kg):
EXPECTED = {
    "D_H": 0.015 * 50 ** 2.5 / 700,  # constant 50 g: HIC = 0.015 s * 50^2.5
    "D_NC": (1.0 + 1.0) / 4.0,       # first half: head pushed +1 kN along y_N, chest -1 kN
    "D_NT": (1.1 + 1.1) / 3.3,       # second half: head pulled -1.1 kN, chest +1.1 kN
    "D_C": 60 / 60,                  # 60 g plateau from 0.2 s to 0.4 s
    "D_PE": 26 / 130,                # constant 26 g
    "D_WL": (2.0 + 2.0) / 8.0,       # 2 kN on the hand and -2 kN on the lower arm
    "D_WR": (3.0 + 3.0) / 8.0,       # 3 kN on the hand only; the other side assumed
    "D_FAL": 10 * 455 / 1000 / 9.1,  # 10 kg, local (300, 400, 455) m/s^2 along u = z
    "D_FAR": 10 * 273 / 1000 / 9.1,  # rotated 90 deg about x: local (0, 117, 273)
    "D_FPL": 10 * 500 / 1000 / 3.9,  # |(300, 400)| = 500
    "D_FPR": 10 * 117 / 1000 / 3.9,
    "D_TL": 4 * 1000 / 1000 / 8.0,   # 4 kg at 1000 m/s^2 along the axis
    "D_TR": 4 * 1600 / 1000 / 8.0,
    "D_AL": (2.0 + 2.0) / 8.0,
    "D_AR": (2.5 + 2.5) / 8.0,
    "D_PL": 75 / 150,
    "D_PR": 30 / 150,
}


def const(n: int, vec: tuple[float, ...]) -> np.ndarray:
    return np.tile(np.asarray(vec, dtype=float), (n, 1))


def hand_checked_log(n: int = N, dt: float = DT) -> dict[str, Any]:
    """The character of :data:`EXPECTED`, in the canonical layout (masses and long
    axes as body attributes)."""
    t = np.arange(n) * dt
    z = const(n, (0, 0, 0))
    chest = z.copy()
    chest[(t >= 0.2) & (t <= 0.4), 2] = 60 * G
    first = (t < 0.5)[:, None]
    neck_head = np.where(first, [0, 1000.0, 0], [0, -1100.0, 0])
    rot_x90 = (C45, C45, 0.0, 0.0)
    bodies = {
        "head": {"acceleration": const(n, (0, 0, 50 * G)), "orientation": const(n, IDENTITY)},
        "chest": {"acceleration": chest, "orientation": const(n, IDENTITY)},
        "pelvis": {"acceleration": const(n, (0, 26 * G, 0))},
        "lower_arm_l": {"acceleration": z}, "lower_arm_r": {"acceleration": z},
        "hand_l": {"acceleration": z}, "hand_r": {"acceleration": z},
        "upper_leg_l": {"acceleration": const(n, (300, 400, 455)), "orientation": const(n, IDENTITY),
                        "attrs": {"mass": 10.0, "long_axis": [0, 0, 1]}},
        "upper_leg_r": {"acceleration": const(n, (0, -273, 117)), "orientation": const(n, rot_x90),
                        "attrs": {"mass": 10.0, "long_axis": [0, 0, 1]}},
        "lower_leg_l": {"acceleration": const(n, (0, 0, 1000)), "orientation": const(n, IDENTITY),
                        "attrs": {"mass": 4.0, "long_axis": [0, 0, 1]}},
        "lower_leg_r": {"acceleration": const(n, (0, 0, 1600)), "orientation": const(n, IDENTITY),
                        "attrs": {"mass": 4.0, "long_axis": [0, 0, 1]}},
        "foot_l": {"acceleration": const(n, (75 * G, 0, 0))},
        "foot_r": {"acceleration": const(n, (0, 0, 30 * G))},
    }
    joints = {
        "neck": {"force_on_child": neck_head, "force_on_parent": -neck_head},
        "wrist_l": {"force_on_child": const(n, (2000, 0, 0)), "force_on_parent": const(n, (-2000, 0, 0))},
        "wrist_r": {"force_on_child": const(n, (0, 0, 3000))},
        "ankle_l": {"force_on_child": const(n, (0, 0, 2000)), "force_on_parent": const(n, (0, 0, -2000))},
        "ankle_r": {"force_on_child": const(n, (0, 2500, 0)), "force_on_parent": const(n, (0, -2500, 0))},
    }
    return {"time": t, "bodies": bodies, "joints": joints, "attrs": {}}


def small_log(n: int = 401, dt: float = DT) -> dict[str, Any]:
    """A head and chest only: quick to write, D_H and D_C available."""
    t = np.arange(n) * dt
    return {"time": t,
            "bodies": {"head": {"acceleration": const(n, (0, 0, 20 * G)), "orientation": const(n, IDENTITY)},
                       "chest": {"acceleration": const(n, (0, 0, 30 * G))}},
            "joints": {}, "attrs": {}}


def write_h5(path: Path, log: dict[str, Any]) -> Path:
    import h5py

    with h5py.File(path, "w") as f:
        f["time"] = log["time"]
        for key, value in log.get("attrs", {}).items():
            f.attrs[key] = value
        for kind in ("bodies", "joints"):
            for name, channels in log.get(kind, {}).items():
                group = f.require_group(f"{kind}/{name}")
                for ch, arr in channels.items():
                    if ch == "attrs":
                        for key, value in arr.items():
                            group.attrs[key] = value
                    else:
                        group[ch] = arr
    return path


def csv_text(log: dict[str, Any], quaternion: str = "wxyz") -> str:
    names, cols = ["time"], [np.asarray(log["time"], dtype=float)[:, None]]
    comments = [f"# {k}: {v}" for k, v in log.get("attrs", {}).items()]
    for kind in ("bodies", "joints"):
        for name, channels in log.get(kind, {}).items():
            for ch, arr in channels.items():
                if ch == "attrs":
                    comments += [f"# {kind}/{name}/{k}: {list(v) if isinstance(v, (list, tuple)) else v}"
                                 for k, v in arr.items()]
                    continue
                arr = np.asarray(arr, dtype=float)
                comps = tuple(quaternion) if arr.shape[1] == 4 else ("x", "y", "z")
                names += [f"{kind}/{name}/{ch}.{c}" for c in comps]
                cols.append(arr)
    buf = io.StringIO()
    np.savetxt(buf, np.hstack(cols), fmt="%.17g", delimiter=",", header=",".join(names), comments="")
    return "\n".join(comments + [buf.getvalue()])


def write_csv(path: Path, log: dict[str, Any], quaternion: str = "wxyz") -> Path:
    text = csv_text(log, quaternion)
    if str(path).endswith(".gz"):
        path.write_bytes(gzip.compress(text.encode()))
    else:
        path.write_text(text)
    return path


if __name__ == "__main__":  # python tests/logmaker.py DIR: the hand-checked log as fall.h5 and fall.csv
    import sys

    out = Path(sys.argv[1] if len(sys.argv) > 1 else ".")
    out.mkdir(parents=True, exist_ok=True)
    write_h5(out / "fall.h5", hand_checked_log())
    write_csv(out / "fall.csv", hand_checked_log())
    print(out / "fall.h5", out / "fall.csv")


def same_bits(a: np.ndarray | None, b: np.ndarray | None) -> bool:
    """Whether two tables (or two Nones) are the same float64s bit for bit, shape and all."""
    if a is None or b is None:
        return a is None and b is None
    return a.shape == b.shape and np.array_equal(a.view(np.uint64), b.view(np.uint64))
