"""injurycli: injury scores for recorded motion logs of physics-based characters.

The library in three calls::

    from injurycli import score_arrays, score_file
    report = score_file("samples/fall.h5")          # a log on disk
    report = score_arrays(time, segments, joints)    # arrays in memory (SI)
    report.value, report.regions, report.to_dict()

Importing the package does no I/O and imports neither h5py nor click.
"""

from __future__ import annotations

from importlib.metadata import PackageNotFoundError, version

from injurycli.core.errors import InjuryError
from injurycli.core.inputs import Joint, Segment
from injurycli.core.report import MeasureResult, Report
from injurycli.core.scoring import score_arrays

try:
    __version__ = version("injurycli")
except PackageNotFoundError:  # running from a source tree that is not installed
    __version__ = "0.0.0"

__all__ = [
    "InjuryError", "Joint", "MeasureResult", "Report", "Segment",
    "check_file", "score_arrays", "score_file", "trace_file", "__version__",
]


def __getattr__(name: str):
    # score_file and check_file pull in the readers and the schema: load them only when asked.
    if name in ("score_file", "check_file", "trace_file"):
        from injurycli import api
        return getattr(api, name)
    raise AttributeError(f"module 'injurycli' has no attribute {name!r}")
