"""Reports for people: what a run's logs scored, where on the body and when in the fall.

:func:`load_entries` scores each source once (logs keep their signals; saved
results and score tables bring their scores only); :mod:`injurycli.views.html`
and :mod:`injurycli.views.png` draw them.
"""

from __future__ import annotations

import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Iterable, Sequence

from injurycli.core.errors import InjuryError
from injurycli.core.report import Report
from injurycli.files.readers import display_name
from injurycli.views.results import Record, is_saved_result, is_score_table, load_records

RUN_SUFFIXES = (".h5", ".hdf5", ".csv", ".csv.gz", ".h5.gz", ".json", ".ndjson")
"""The files of a directory of runs that a report reads."""


@dataclass
class Entry:
    """One log of a report.

    Attributes
    ----------
    record : dict
        Its scores as in docs/model.md §8, or ``{"file", "error"}``.
    report : Report or None
        For a log scored here: the report with each measure's signal kept.
    attributes : dict
        The log's root attributes (engine settings), for its provenance.
    base : Entry or None
        A second run of the same log, overlaid.
    """

    record: Record
    report: Report | None = None
    attributes: dict[str, Any] = field(default_factory=dict)
    base: "Entry | None" = None

    @property
    def name(self) -> str:
        return str(self.record.get("file"))

    @property
    def ok(self) -> bool:
        return "error" not in self.record


def expand(sources: Iterable[str | os.PathLike[str]]) -> list[str]:
    """Sources with each directory replaced by its runs (:data:`RUN_SUFFIXES`), sorted by name."""
    out: list[str] = []
    for source in sources:
        path = Path(source)
        if str(source) != "-" and path.is_dir():
            out.extend(str(p) for p in sorted(path.iterdir())
                       if p.is_file() and p.name.lower().endswith(RUN_SUFFIXES))
        else:
            out.append(str(source))
    return out


def load_entries(sources: Sequence[str | os.PathLike[str]], **scoring: Any) -> list[Entry]:
    """Score every source; a source that fails becomes an entry with an ``error`` record.

    A log is scored with its signals kept (``scoring``: keywords of
    :func:`injurycli.api.trace_file`); a saved ``-f json``/``-f ndjson`` result or a
    CSV of scores gives one entry per record.
    """
    entries: list[Entry] = []
    for source in expand(sources):
        try:
            entries.extend(load_source(source, **scoring))
        except InjuryError as exc:
            entries.append(Entry({"file": display_name(source), "error": str(exc)}))
    return entries


def load_source(source: str | os.PathLike[str], **scoring: Any) -> list[Entry]:
    """The entries of one source (raises :class:`InjuryError` if it cannot be read or scored)."""
    if is_saved_result(source) or is_score_table(source):
        return [Entry(record) for record in load_records(source)]
    from injurycli.api import trace_file

    trace = trace_file(source, **scoring)
    return [Entry(trace.report.to_dict(), trace.report, trace.attributes)]
