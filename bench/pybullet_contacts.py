"""How PyBullet's contact settings and time step change recorded impact accelerations.

Drops one body (a 5 kg, 0.2 m box, 1 m above the ground, so it lands at
4.43 m/s) onto a plane, records it with :class:`PyBulletRecorder`, and prints,
for each time step and contact model, the peak proper acceleration, the largest
3 ms window average (the chest measure's window, SPEC §2), the time the box
spends above 2 g, and the deepest penetration into the plane.

Run: ``python bench/pybullet_contacts.py`` (a few seconds on one core).
"""

from __future__ import annotations

import math
import tempfile
from contextlib import contextmanager
from pathlib import Path
from typing import Iterator

import numpy as np

from injurycli.engines.pybullet import PyBulletRecorder
from injurycli.core.units import STANDARD_GRAVITY

MASS, SIDE, DROP = 5.0, 0.2, 1.0
TIMESTEPS = (1 / 240, 1 / 1000, 1 / 4000)
CONTACTS: dict[str, dict[str, float]] = {
    "rigid (default)": {},
    "k=1e5, d=1e3": {"contactStiffness": 1e5, "contactDamping": 1e3},
    "k=1e5, d=2e2": {"contactStiffness": 1e5, "contactDamping": 2e2},
    "k=3e4, d=5e2": {"contactStiffness": 3e4, "contactDamping": 5e2},
    "k=3e4, d=1e2": {"contactStiffness": 3e4, "contactDamping": 1e2},
    "k=3e4, d=3e1": {"contactStiffness": 3e4, "contactDamping": 3e1},
}
HUMANOID_CONTACTS: dict[str, dict[str, float]] = {
    "rigid (default)": {},
    "k=3e4, d=3e1": {"contactStiffness": 3e4, "contactDamping": 3e1},
    "k=3e4, d=1e2": {"contactStiffness": 3e4, "contactDamping": 1e2},
}

BOX_URDF = f"""<robot name="box"><link name="box">
  <inertial><mass value="{MASS}"/>
    <inertia ixx="{MASS * SIDE**2 / 6}" iyy="{MASS * SIDE**2 / 6}" izz="{MASS * SIDE**2 / 6}"
             ixy="0" ixz="0" iyz="0"/></inertial>
  <collision><geometry><box size="{SIDE} {SIDE} {SIDE}"/></geometry></collision>
</link></robot>"""


def window_max_mean(t: np.ndarray, v: np.ndarray, w: float) -> float:
    """Largest mean of the piecewise-linear ``v`` over a window of length ``w``.

    Windows start or end at a sample (SPEC §2); ``t`` must be longer than ``w``.
    """
    cum = np.concatenate([[0.0], np.cumsum(np.diff(t) * (v[1:] + v[:-1]) / 2)])

    def integral_to(x: np.ndarray) -> np.ndarray:
        i = np.clip(np.searchsorted(t, x, side="right") - 1, 0, len(t) - 2)
        s = (x - t[i]) / (t[i + 1] - t[i])
        vx = v[i] + s * (v[i + 1] - v[i])
        return cum[i] + (x - t[i]) * (v[i] + vx) / 2

    starts = np.concatenate([t[t + w <= t[-1]], t[t - w >= t[0]] - w])
    return float(np.max((integral_to(starts + w) - integral_to(starts)) / w))


@contextmanager
def ground(timestep: float) -> Iterator[int]:
    """A PyBullet client with standard gravity, the given step and a plane; disconnected afterwards."""
    import pybullet as p
    import pybullet_data

    cid = p.connect(p.DIRECT)
    try:
        p.setAdditionalSearchPath(pybullet_data.getDataPath(), physicsClientId=cid)
        p.setGravity(0, 0, -STANDARD_GRAVITY, physicsClientId=cid)
        p.setTimeStep(timestep, physicsClientId=cid)
        p.loadURDF("plane.urdf", physicsClientId=cid)
        yield cid
    finally:
        p.disconnect(cid)


def drop(timestep: float, contact: dict[str, float], duration: float = 0.6) -> dict[str, float]:
    """Drop the box once; return its impact numbers (accelerations in g, times in ms, depth in mm)."""
    import pybullet as p

    with ground(timestep) as cid:
        with tempfile.TemporaryDirectory() as tmp:
            path = Path(tmp) / "box.urdf"
            path.write_text(BOX_URDF)
            body = p.loadURDF(str(path), [0, 0, SIDE / 2 + DROP], physicsClientId=cid)
        p.changeDynamics(body, -1, linearDamping=0, angularDamping=0, **contact, physicsClientId=cid)
        rec = PyBulletRecorder(body, {"name": "box", "segments": {"chest": {"body": "box"}}}, client=cid)
        depth = 0.0
        for _ in range(int(round(duration / timestep))):
            rec.step()
            z = p.getBasePositionAndOrientation(body, physicsClientId=cid)[0][2]
            depth = max(depth, SIDE / 2 - z)
        data = rec.arrays()
    t = data.time
    a = np.linalg.norm(data.bodies["box"]["acceleration"], axis=1) / STANDARD_GRAVITY
    return {
        "peak": float(a.max()),
        "mean_3ms": window_max_mean(t, a, 0.003),
        "above_2g_ms": float(np.count_nonzero(a > 2.0) * timestep * 1e3),
        "depth_mm": depth * 1e3,
    }


def humanoid_drop(timestep: float, contact: dict[str, float], duration: float = 0.5) -> dict[str, float]:
    """Drop PyBullet's humanoid (ragdoll, lying on its side) 0.5 m; return head and pelvis numbers in g."""
    import pybullet as p

    from injurycli.engines.pybullet import relax_joints

    with ground(timestep) as cid:
        body = p.loadURDF("humanoid/humanoid.urdf", [0, 0, 0.6], p.getQuaternionFromEuler([0, 0, -math.pi / 2]),
                          globalScaling=0.25, physicsClientId=cid)
        relax_joints(body, cid)
        for link in range(-1, p.getNumJoints(body, physicsClientId=cid)):
            p.changeDynamics(body, link, **contact, physicsClientId=cid)
        rec = PyBulletRecorder(body, "pybullet-humanoid", client=cid)
        rec.step(int(round(duration / timestep)))
        data = rec.arrays()
    t = data.time
    out = {}
    for role, name in (("head", "neck"), ("pelvis", "root")):
        a = np.linalg.norm(data.bodies[name]["acceleration"], axis=1) / STANDARD_GRAVITY
        out[f"{role}_peak"] = float(a.max())
        out[f"{role}_3ms"] = window_max_mean(t, a, 0.003)
        out[f"{role}_15ms"] = window_max_mean(t, a, 0.015)
    return out


def main() -> None:
    v = math.sqrt(2 * STANDARD_GRAVITY * DROP)
    print(f"{MASS:g} kg box, {SIDE:g} m side, dropped {DROP:g} m: lands at {v:.2f} m/s")
    print(f"{'contact':<16} {'timestep':>9} {'peak g':>8} {'3 ms g':>8} {'>2 g ms':>8} {'depth mm':>9}")
    for name, contact in CONTACTS.items():
        for dt in TIMESTEPS:
            r = drop(dt, contact)
            print(f"{name:<16} {'1/' + str(round(1 / dt)):>9} {r['peak']:8.1f} {r['mean_3ms']:8.1f} "
                  f"{r['above_2g_ms']:8.1f} {r['depth_mm']:9.2f}")
    print()
    print("humanoid (globalScaling 0.25, ragdoll) dropped 0.5 m lying on its side; accelerations in g")
    print(f"{'contact':<16} {'timestep':>9} {'head pk':>8} {'head 3ms':>8} {'head 15ms':>9} "
          f"{'pelvis pk':>9} {'pelvis 3ms':>10}")
    for name, contact in HUMANOID_CONTACTS.items():
        for dt in TIMESTEPS:
            r = humanoid_drop(dt, contact)
            print(f"{name:<16} {'1/' + str(round(1 / dt)):>9} {r['head_peak']:8.1f} {r['head_3ms']:8.1f} "
                  f"{r['head_15ms']:9.1f} {r['pelvis_peak']:9.1f} {r['pelvis_3ms']:10.1f}")


if __name__ == "__main__":
    main()
