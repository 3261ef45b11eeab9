"""injurycli: injury scores for recorded motion logs of physics-based characters.

The library in three calls::

    from injurycli import score_arrays, score_file
    report = score_file("samples/fall.h5")          # a log on disk
    report = score_arrays(time, segments, joints)    # arrays in memory (SI)
    report.value, report.regions, report.to_dict()

Importing the package does no I/O and imports neither numpy, h5py nor click: each
name is imported from its module on first use.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

from injurycli._version import __version__

if TYPE_CHECKING:  # pragma: no cover
    from injurycli.api import check_file, monitor, score_file, trace_file
    from injurycli.core.errors import (
        CriteriaError, InjuryError, InjuryWarning, InputArrayError, LogError, MissingDependencyError,
        SchemaError,
    )
    from injurycli.core.inputs import Joint, Segment
    from injurycli.core.batch import score_batch
    from injurycli.core.monitor import Monitor
    from injurycli.core.report import MeasureResult, Report
    from injurycli.core.scoring import score_arrays

__all__ = [
    "CriteriaError", "InjuryError", "InjuryWarning", "InputArrayError", "LogError", "MissingDependencyError",
    "SchemaError", "Joint", "MeasureResult", "Report", "Segment",
    "Monitor", "check_file", "monitor", "score_arrays", "score_batch", "score_file", "trace_file", "__version__",
]

_HOMES = {
    **dict.fromkeys(["CriteriaError", "InjuryError", "InjuryWarning", "InputArrayError", "LogError",
                     "MissingDependencyError", "SchemaError"], "injurycli.core.errors"),
    "Joint": "injurycli.core.inputs",
    "Segment": "injurycli.core.inputs", "MeasureResult": "injurycli.core.report",
    "Report": "injurycli.core.report", "score_arrays": "injurycli.core.scoring",
    "score_file": "injurycli.api", "check_file": "injurycli.api", "trace_file": "injurycli.api",
    "monitor": "injurycli.api", "Monitor": "injurycli.core.monitor",
    "score_batch": "injurycli.core.batch",
}
"""Where each public name lives: imported on first use, so that ``injury-score --version``
(and anything else that needs no numbers) starts without numpy."""


def __getattr__(name: str):
    if name in _HOMES:
        from importlib import import_module
        return getattr(import_module(_HOMES[name]), name)
    raise AttributeError(f"module 'injurycli' has no attribute {name!r}")


def __dir__() -> list[str]:
    return sorted(__all__)
