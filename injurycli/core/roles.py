"""The roles of the model: the segments and joints a character may have (docs/model.md §4)."""

from __future__ import annotations

SEGMENT_ROLES: tuple[str, ...] = (
    "head", "chest", "pelvis",
    "lower_arm_l", "lower_arm_r", "hand_l", "hand_r",
    "upper_leg_l", "upper_leg_r", "lower_leg_l", "lower_leg_r",
    "foot_l", "foot_r",
)
"""The segment roles of the model (docs/model.md §4)."""

JOINT_ROLES: dict[str, tuple[str, str]] = {
    "neck": ("chest", "head"),
    "wrist_l": ("lower_arm_l", "hand_l"),
    "wrist_r": ("lower_arm_r", "hand_r"),
    "ankle_l": ("lower_leg_l", "foot_l"),
    "ankle_r": ("lower_leg_r", "foot_r"),
    "knee_l": ("upper_leg_l", "lower_leg_l"),
    "knee_r": ("upper_leg_r", "lower_leg_r"),
}
"""The joint roles of the model, each with its (parent, child) segment roles."""
