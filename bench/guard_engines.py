"""The artefact guard on real engine output: humanoid falls in MuJoCo and PyBullet.

Run from the repository root (needs the ``mujoco`` and ``pybullet`` extras)::

    python bench/guard_engines.py            # the tables of docs/artefacts.md
    python bench/guard_engines.py --small    # one case per engine and contact kind

Every case is one head-first fall scored with ``guard=True``; each row gives, for the head's
HIC (D_H) and the chest's 3 ms acceleration (D_C), the peak, how many samples its window
holds, how few carry half of it and the largest one's share, and which measures the guard
warned of (a peak held up by one or two samples).

- MuJoCo: the study's CMU humanoid (0.3 ms step, PD holding the T-pose) dropped head first
  from a centre-of-mass height of 2.5 m, every geom's ``solref`` time constant swept from
  the stiffest MuJoCo accepts at that step (2 steps, 0.6 ms) to 0.04 s, plus the paper's
  contact (``--contact paper``).
- PyBullet: the bundled humanoid as a ragdoll (``globalScaling=0.25``), dropped head first
  from 1 m, with the default rigid contacts and with compliant ones (k = 3e4 N/m,
  d = 30 N·s/m on every link), at 1 ms and 0.25 ms steps, and compliant with the knee and
  elbow limits (rigid in PyBullet) widened out of reach.
"""

from __future__ import annotations

import argparse
import contextlib
import math
import os
import sys
from typing import Any, Iterator

import numpy as np

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from pybullet_contacts import ground  # noqa: E402

MEASURES = ("D_H", "D_C")
SOLREFS = (0.0006, 0.002, 0.005, 0.015, 0.04)
COMPLIANT = {"contactStiffness": 3e4, "contactDamping": 30.0}


def mujoco_fall(solref: float | None, contact: str = "model", duration: float = 1.0) -> Any:
    """The study's head-first CMU fall with ``solref = (solref, 1)`` (None: the model's),
    scored with the guard; returns the Report."""
    from injurycli import score_arrays
    from injurycli.apps.study import Fall, FallSimulator

    sim = FallSimulator(solref=None if solref is None else (solref, 1.0), contact=contact)
    rec = sim.run(Fall(2.5, math.pi, 0.0), duration)
    return score_arrays(*rec.inputs(), schema="cmu-humanoid", guard=True)


@contextlib.contextmanager
def _quiet_stdout() -> Iterator[None]:
    """Silence what the C library prints on file descriptor 1 (PyBullet's URDF warnings)."""
    sys.stdout.flush()
    saved = os.dup(1)
    with open(os.devnull, "w") as null:
        os.dup2(null.fileno(), 1)
    try:
        yield
    finally:
        os.dup2(saved, 1)
        os.close(saved)


def pybullet_fall(timestep: float, contact: dict[str, float], duration: float = 0.8,
                  free_limits: bool = False) -> Any:
    """PyBullet's humanoid (ragdoll) dropped head first from 1 m, scored with the guard;
    ``free_limits`` widens the knee and elbow limits (PyBullet's limits are rigid) to ±100 rad."""
    import pybullet as p

    from injurycli import score_arrays
    from injurycli.engines.pybullet import PyBulletRecorder, relax_joints

    with ground(timestep) as cid:
        with _quiet_stdout():
            body = p.loadURDF("humanoid/humanoid.urdf", [0, 0, 1.4], p.getQuaternionFromEuler([-math.pi / 2, 0, 0]),
                              globalScaling=0.25, physicsClientId=cid)
        relax_joints(body, cid)
        for link in range(-1, p.getNumJoints(body, physicsClientId=cid)):
            p.changeDynamics(body, link, **contact, physicsClientId=cid)
            if free_limits and link >= 0 and p.getJointInfo(body, link, physicsClientId=cid)[2] == p.JOINT_REVOLUTE:
                p.changeDynamics(body, link, jointLowerLimit=-100, jointUpperLimit=100, physicsClientId=cid)
        rec = PyBulletRecorder(body, "pybullet-humanoid", client=cid)
        rec.step(int(round(duration / timestep)))
        return score_arrays(*rec.inputs(), schema="pybullet-humanoid", guard=True)


def support(report: Any, mid: str) -> tuple[float, int, int, float]:
    """``(peak, samples, held, share)`` of a measure from its guard note."""
    result = report.measures[mid]
    (note,) = [n for n in result.remarks if n.code == "peak-support"]
    return result.peak, note.samples, note.held, note.share


def row(engine: str, contact: str, step: str, report: Any) -> str:
    cells = []
    for mid in MEASURES:
        peak, samples, held, share = support(report, mid)
        cells += [f"{peak:.1f}", f"{held} of {samples} ({share:.0%})"]
    warned = sorted({w.split(":")[0] for w in report.warnings if "held up" in w})
    return f"| {engine} | {contact} | {step} | " + " | ".join(cells) + f" | {', '.join(warned) or 'quiet'} |"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--small", action="store_true", help="one case per engine and contact kind")
    small = parser.parse_args().small
    print("| engine | contact | step | D_H peak (HIC) | held by | D_C peak (g) | held by | guard warns |")
    print("|---|---|---|---|---|---|---|---|")
    for tc in ((0.0006, 0.015) if small else SOLREFS):
        label = f"solref ({tc:g} s, 1)" + (" (the model's)" if tc == 0.015 else "")
        print(row("MuJoCo", label, "0.3 ms", mujoco_fall(tc)), flush=True)
    if not small:
        print(row("MuJoCo", "the paper's (k 1.67e6 N/m, c 500 N·s/m)", "0.3 ms", mujoco_fall(None, "paper")),
              flush=True)
    for dt in ((1 / 4000,) if small else (1 / 1000, 1 / 4000)):
        for name, contact in (("rigid (default)", {}), ("k 3e4 N/m, d 30 N·s/m", COMPLIANT)):
            print(row("PyBullet", name, f"{dt * 1e3:g} ms", pybullet_fall(dt, contact)), flush=True)
        print(row("PyBullet", "k 3e4, d 30, knee and elbow limits freed", f"{dt * 1e3:g} ms",
                  pybullet_fall(dt, COMPLIANT, free_limits=True)), flush=True)


if __name__ == "__main__":
    main()
