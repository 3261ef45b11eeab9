"""The checked character the scoring core reads (docs/model.md, "The character").

Everything here is already checked and in SI, world frame: the core trusts it.
Build one with :func:`injurycli.core.scoring.character_arrays` (the one checking
function, used for logs and for in-memory arrays alike).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np


@dataclass
class SegmentArrays:
    """A segment's checked inputs.

    ``acceleration`` is the proper acceleration, (N, 3) m/s², world frame;
    ``orientation`` (N, 4) unit quaternions wxyz body -> world; ``mass`` kg;
    ``long_axis`` (3,) unit vector in the segment frame.
    """

    acceleration: np.ndarray | None = None
    orientation: np.ndarray | None = None
    mass: float | None = None
    long_axis: np.ndarray | None = None


@dataclass
class JointArrays:
    """A joint's checked inputs.

    Forces (N, 3) N, world frame, both sides filled in; ``assumed`` names the
    side that was taken as the negative of the other, if any. ``axis`` is the
    joint's Y axis (unit) in the frame of ``axis_frame``; ``axis_world`` (N, 3)
    unit vectors, when given, is that axis in the world frame over time.
    """

    force_on_parent: np.ndarray
    force_on_child: np.ndarray
    assumed: str | None = None
    axis: np.ndarray = field(default_factory=lambda: np.array([0.0, 1.0, 0.0]))
    axis_frame: str = "child"
    axis_world: np.ndarray | None = None


@dataclass
class Character:
    """Everything the measures read: time (N,) s, segments and joints by role.

    ``filtered`` is the channel frequency class (Hz) the signals were filtered
    with, or None for raw signals. ``shared`` holds intermediate results two
    measures share (a bone's axis in the world, the neck's projections).
    """

    time: np.ndarray
    segments: dict[str, SegmentArrays]
    joints: dict[str, JointArrays]
    filtered: float | None = None
    shared: dict[tuple[str, str], Any] = field(default_factory=dict, init=False, repr=False, compare=False)
