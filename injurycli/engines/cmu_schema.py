"""Generate ``schemas/cmu-humanoid.yaml`` from the compiled CMU humanoid.

Masses, long axes and the neck axis are read from the model, not typed in; the command
``injury-score schema cmu -o schemas/cmu-humanoid.yaml`` writes the file.

Mapping of dm_control's ``humanoid_CMU.xml`` (bundled in ``injurycli.engines.models``):

- segments: head = ``head``, chest = ``thorax``, pelvis = ``root``,
  lower arm = ``radius``, hand = ``hand``, upper leg = ``femur``,
  lower leg = ``tibia``, foot = ``foot``;
- joints: the neck spans thorax -> lowerneck -> upperneck -> head, the wrist
  radius -> wrist -> hand (the model's ``wrist`` body sits between them), the
  ankle is tibia -> foot, the knee femur -> tibia. The recorder logs each joint's
  forces and its moments about the joint's anchor (the child body's joint centre;
  for the neck the head-neck joint).

Long axis of femur and tibia: the direction from the body's origin to its
child body's origin (tibia, foot) in the body's local frame, normalised.
Neck axis (the neck's Y axis, pointing from the chest towards the head): the
direction from the ``lowerneck`` origin (the base of the neck) to the ``head``
origin (the head-neck joint), in the head's local frame at the model's
reference pose, normalised.
Neck forward axis (Nij's and BrIC's anterior X, docs/crash.md): the character's
left (``rhumerus`` origin to ``lhumerus`` origin) crossed with the world's up
(against gravity), in the head's local frame at the reference pose, normalised;
x forward, y left, z up make a right-handed frame.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from injurycli.core.errors import InjuryError

SEGMENT_BODIES: dict[str, str] = {
    "head": "head", "chest": "thorax", "pelvis": "root",
    "lower_arm_l": "lradius", "lower_arm_r": "rradius",
    "hand_l": "lhand", "hand_r": "rhand",
    "upper_leg_l": "lfemur", "upper_leg_r": "rfemur",
    "lower_leg_l": "ltibia", "lower_leg_r": "rtibia",
    "foot_l": "lfoot", "foot_r": "rfoot",
}
"""Segment role -> CMU body."""

JOINTS: dict[str, tuple[str, str, str]] = {
    "neck": ("neck", "thorax", "head"),
    "wrist_l": ("lwrist", "lradius", "lhand"),
    "wrist_r": ("rwrist", "rradius", "rhand"),
    "ankle_l": ("lankle", "ltibia", "lfoot"),
    "ankle_r": ("rankle", "rtibia", "rfoot"),
    "knee_l": ("lknee", "lfemur", "ltibia"),
    "knee_r": ("rknee", "rfemur", "rtibia"),
}
"""Joint role -> (log joint name, parent body, child body)."""

LONG_AXIS_CHILD: dict[str, str] = {
    "upper_leg_l": "ltibia", "upper_leg_r": "rtibia",
    "lower_leg_l": "lfoot", "lower_leg_r": "rfoot",
}
"""Segments with a long axis -> the child body whose origin it points to."""

NECK_BASE = "lowerneck"


def _body(model: Any, name: str) -> int:
    import mujoco

    body_id = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, name)
    if body_id < 0:
        raise InjuryError(f"no body {name!r} in the model (not the CMU humanoid)")
    return body_id


def long_axis(model: Any, body: str, child: str) -> np.ndarray:
    """Unit vector from ``body``'s origin to ``child``'s origin, in ``body``'s frame.

    Returns
    -------
    (3,) float
    """
    child_id = _body(model, child)
    if model.body_parentid[child_id] != _body(model, body):
        raise ValueError(f"{child!r} is not a child of {body!r}")
    pos = np.array(model.body_pos[child_id], dtype=float)
    return pos / np.linalg.norm(pos)


def _reference_pose(model: Any) -> Any:
    """An ``MjData`` of ``model`` at its reference pose, body frames computed."""
    import mujoco

    data = mujoco.MjData(model)
    mujoco.mj_kinematics(model, data)
    return data


def neck_axis(model: Any) -> np.ndarray:
    """Unit vector from the neck base to the head origin, head frame, reference pose.

    Returns
    -------
    (3,) float
    """
    data = _reference_pose(model)
    head, base = _body(model, "head"), _body(model, NECK_BASE)
    world = data.xpos[head] - data.xpos[base]
    local = data.xmat[head].reshape(3, 3).T @ world
    return local / np.linalg.norm(local)


def neck_forward(model: Any) -> np.ndarray:
    """Unit anterior direction (left x up), head frame, reference pose.

    Returns
    -------
    (3,) float
    """
    data = _reference_pose(model)
    left = data.xpos[_body(model, "lhumerus")] - data.xpos[_body(model, "rhumerus")]
    up = -np.asarray(model.opt.gravity, dtype=float)
    world = np.cross(left, up)
    local = data.xmat[_body(model, "head")].reshape(3, 3).T @ world
    local = local / np.linalg.norm(local)
    return np.where(np.abs(local) < 1e-12, 0.0, local)  # rounding noise of the rotation


def build(model: Any) -> dict[str, Any]:
    """Return the schema mapping for the compiled CMU humanoid ``model``."""
    segments: dict[str, dict[str, Any]] = {}
    for role, body in SEGMENT_BODIES.items():
        entry: dict[str, Any] = {"body": body, "mass": float(model.body_mass[_body(model, body)])}
        if role in LONG_AXIS_CHILD:
            entry["long_axis"] = [float(x) for x in long_axis(model, body, LONG_AXIS_CHILD[role])]
        segments[role] = entry
    joints: dict[str, dict[str, Any]] = {}
    for role, (name, parent, child) in JOINTS.items():
        joints[role] = {"joint": name, "parent_body": parent, "child_body": child}
    joints["neck"]["axis"] = [float(x) for x in neck_axis(model)]
    joints["neck"]["axis_frame"] = "child"
    joints["neck"]["forward"] = [float(x) for x in neck_forward(model)]
    return {
        "name": "cmu-humanoid",
        "description": "dm_control CMU humanoid (MuJoCo, suite/humanoid_CMU.xml)",
        "units": {"time": "s", "acceleration": "m/s^2", "force": "N", "mass": "kg", "moment": "N*m"},
        "acceleration": "proper",
        "gravity": [float(x) for x in model.opt.gravity],
        "quaternion": "wxyz",
        "segments": segments,
        "joints": joints,
    }


def _flow(value: Any) -> str:
    if isinstance(value, dict):
        return "{" + ", ".join(f"{k}: {_flow(v)}" for k, v in value.items()) + "}"
    if isinstance(value, list):
        return "[" + ", ".join(_flow(v) for v in value) + "]"
    return repr(value) if isinstance(value, float) else str(value)


def to_yaml(schema: dict[str, Any]) -> str:
    """Render ``schema`` as YAML, one role per line (floats exact via ``repr``)."""
    lines = [
        "# Character schema for dm_control's CMU humanoid (suite/humanoid_CMU.xml,",
        "# bundled as injurycli/engines/models/dm_control/humanoid_CMU.xml).",
        "# Generated by `injury-score schema cmu`: masses (kg), long",
        "# axes and the neck axis are read from the compiled model; do not edit by hand.",
        "# joints.<role>.parent_body/child_body name the engine bodies either side of a",
        "# joint that spans several bodies (the recorder follows the body tree between).",
    ]
    for key, value in schema.items():
        if key in ("segments", "joints"):
            lines.append(f"{key}:")
            width = max(len(r) for r in value) + 1
            lines += [f"  {(role + ':').ljust(width)} {_flow(v)}" for role, v in value.items()]
        elif isinstance(value, (dict, list)):
            lines.append(f"{key}: {_flow(value)}")
        else:
            lines.append(f"{key}: {value}")
    return "\n".join(lines) + "\n"


if __name__ == "__main__":
    raise SystemExit("the generator is now the command: injury-score schema cmu [-o FILE] [--model XML]")
