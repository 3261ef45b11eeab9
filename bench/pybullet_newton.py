"""PyBullet joint forces against Newton on a falling ragdoll (docs/pybullet.md, "Joint forces on
a floating base").

Run from the repository root (needs the ``pybullet`` extra)::

    python bench/pybullet_newton.py

The bundled humanoid (ragdoll, ``globalScaling=0.25``, damping off) is dropped 0.6 m lying on
its side for 1 s. For the right wrist (a fixed joint; its hand a 0.5 kg sphere) and the neck
(the 2 kg head), over the samples after the first contact where the child link itself touches
nothing, it prints the largest ``|F - m a|`` (the joint sensor's force on the child against
the child's mass times its recorded proper acceleration) and the largest ``|F|``, for each
engine setting.
"""

from __future__ import annotations

import math
import os
import sys
from pathlib import Path
from typing import Any

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from guard_engines import _quiet_stdout  # noqa: E402
from pybullet_contacts import ground  # noqa: E402

CASES: dict[str, dict[str, Any]] = {
    "rigid contacts, 1 ms, 10 solver iterations": {},
    "200 iterations": {"params": {"numSolverIterations": 200}},
    "1/4000 s": {"dt": 1 / 4000},
    "erp, contactERP, frictionERP 0": {"params": {"erp": 0.0, "contactERP": 0.0, "frictionERP": 0.0}},
    "split impulse off": {"params": {"useSplitImpulse": 0}},
    "split impulse on, threshold 0": {"params": {"useSplitImpulse": 1, "splitImpulsePenetrationThreshold": 0.0}},
    "knee and elbow limits widened out of reach": {"links": {"jointLowerLimit": -100, "jointUpperLimit": 100}},
    "compliant contacts (k 3e4, d 30)": {"links": {"contactStiffness": 3e4, "contactDamping": 30.0}},
    "motors left on (not a ragdoll)": {"ragdoll": False},
}


def deviation(dt: float = 1 / 1000, params: dict[str, Any] | None = None, links: dict[str, Any] | None = None,
              ragdoll: bool = True, duration: float = 1.0) -> dict[str, tuple[float, float]]:
    """``{joint: (max |F - m a|, max |F|)}`` after touchdown, where the child touches nothing."""
    import pybullet as p

    from injurycli.engines.pybullet import PyBulletRecorder, relax_joints

    with ground(dt) as cid:
        if params:
            p.setPhysicsEngineParameter(**params, physicsClientId=cid)
        with _quiet_stdout():
            body = p.loadURDF("humanoid/humanoid.urdf", [0, 0, 0.6], p.getQuaternionFromEuler([0, 0, -math.pi / 2]),
                              globalScaling=0.25, physicsClientId=cid)
        if ragdoll:
            relax_joints(body, cid)
        for link in range(-1, p.getNumJoints(body, physicsClientId=cid)):
            p.changeDynamics(body, link, linearDamping=0, angularDamping=0, physicsClientId=cid)
            limits = links is not None and "jointLowerLimit" in links  # only on the revolute joints
            if links and (not limits or (link >= 0 and p.getJointInfo(body, link, physicsClientId=cid)[2]
                                         == p.JOINT_REVOLUTE)):
                p.changeDynamics(body, link, **links, physicsClientId=cid)
        index = {p.getJointInfo(body, j, physicsClientId=cid)[12].decode(): j
                 for j in range(p.getNumJoints(body, physicsClientId=cid))}
        rec = PyBulletRecorder(body, "pybullet-humanoid", client=cid)
        touching = []
        for _ in range(int(round(duration / dt))):
            rec.step()
            touching.append({c[3] for c in p.getContactPoints(bodyA=body, physicsClientId=cid)})  # the plane's
        data = rec.arrays()
    landed = np.cumsum([bool(s) for s in touching]) > 0
    out = {}
    for joint, child in (("right_wrist", "right_wrist"), ("neck", "neck")):
        force = data.joints[joint]["force_on_child"]
        newton = data.masses[child] * data.bodies[child]["acceleration"]
        free = landed & np.array([index[child] not in s for s in touching])
        out[joint] = (float(np.linalg.norm(force - newton, axis=1)[free].max()),
                      float(np.linalg.norm(force, axis=1)[free].max()))
    return out


def main() -> None:
    print("| setting | right wrist: max |F - m a| of max |F| (N) | neck (N) |")
    print("|---|---|---|")
    for name, case in CASES.items():
        d = deviation(**case)
        print(f"| {name} | {d['right_wrist'][0]:.1f} of {d['right_wrist'][1]:.0f} | "
              f"{d['neck'][0]:.1f} of {d['neck'][1]:.0f} |", flush=True)


if __name__ == "__main__":
    os.environ.setdefault("PYTHONUNBUFFERED", "1")
    main()
