"""Score in-memory arrays: the entry point for optimisation loops.

No files, no click, no h5py: this module and those it imports are pure numpy.
"""

from __future__ import annotations

from typing import Any, Iterable, Literal, Mapping

from numpy.typing import ArrayLike

from injurycli.inputs import AccelerationKind, Joint, QuaternionOrder, Segment
from injurycli.report import Report

HicMode = Literal["standard", "fixed"]


def score_arrays(
    time: ArrayLike,
    segments: Mapping[str, Segment | Mapping[str, Any]],
    joints: Mapping[str, Joint | Mapping[str, Any]] | None = None,
    *,
    acceleration: AccelerationKind = "proper",
    gravity: ArrayLike = (0.0, 0.0, -9.80665),
    quaternion: QuaternionOrder = "wxyz",
    criteria: Mapping[str, Mapping[str, Any]] | None = None,
    hic: HicMode = "standard",
    aggregate: str = "mean",
    require_all: bool = False,
    file: str | None = None,
    schema: str | None = None,
    warnings: Iterable[str] = (),
) -> Report:
    """Score one character's motion.

    Parameters
    ----------
    time : (N,) float, s
        Strictly increasing sample times (steps may be uneven).
    segments : mapping of role -> Segment or dict
        Segment roles of :data:`injurycli.inputs.SEGMENT_ROLES`; accelerations
        (N, 3) m/s² world frame, orientations (N, 4), masses kg, long axes (3,).
    joints : mapping of role -> Joint or dict, optional
        Joint roles of :data:`injurycli.inputs.JOINT_ROLES`; forces (N, 3) N.
    acceleration : {"proper", "kinematic"}
        What the accelerations are; kinematic ones are converted with
        ``a_proper = a_kinematic - gravity``.
    gravity : (3,) float, m/s²
        The world's gravity vector (used for kinematic accelerations).
    quaternion : {"wxyz", "xyzw"}
        Component order of the orientations.
    criteria : mapping of measure id -> overrides, optional
        ``{"D_C": {"window": 0.003, "iarv": 60}, "D_WL": {"enabled": False}}``.
    hic : {"standard", "fixed"}
        HIC over all windows up to W (FMVSS 208, default) or over windows of
        exactly W (paper eq. 2).
    aggregate : {"mean", "top3", "quadratic", "max"}
        The aggregate reported as ``Report.value``.
    require_all : bool
        Raise :class:`~injurycli.errors.InjuryError` if a measure is unavailable.
    file, schema : str, optional
        Copied into the report.
    warnings : iterable of str
        Warnings from earlier stages (readers), put first in the report.

    Returns
    -------
    Report
    """
    raise NotImplementedError
