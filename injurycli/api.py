"""Score or check a log on disk: read it, resolve its schema, validate, score.

The schema is, in order: the one the caller gives; the one the log names in its
root attribute ``schema`` (a bundled schema's name or a whole schema as YAML
text; in CSV a leading ``# schema: NAME`` line); else ``canonical``, and the
report's warnings say so.
"""

from __future__ import annotations

import os
import warnings as warnings_module
from dataclasses import field, replace
from typing import TYPE_CHECKING, Any, BinaryIO, Callable

from injurycli.core.records import record
from injurycli.files.assemble import Assembled, assemble, fit_warnings
from injurycli.core.criteria import apply_overrides
from injurycli.core.errors import InjuryError, InjuryWarning, LogError, SchemaError
from injurycli.files.logcheck import check_sampling
from injurycli.files.chunks import open_source
from injurycli.files.readers import LogData, display_name, read_log
from injurycli.files.stream import DEFAULT_MEMORY_BUDGET, Streamed, block_log, chunk_rows, fits, stream_score
from injurycli.core.report import Report
from injurycli.files.schema import Schema, bundled_schema_files, did_you_mean, load_schema, parse_schema
from injurycli.core.reasons import DISABLED
from injurycli.core.scoring import require_all_available, score_character

if TYPE_CHECKING:  # pragma: no cover - imported by monitor(): scoring a file needs none of it
    from injurycli.core.monitor import Event, Levels, Monitor

DEFAULT_SCHEMA = "canonical"

Source = str | os.PathLike[str]


@record
class CheckResult:
    """What :func:`check_file` found in a valid log.

    Attributes
    ----------
    file, schema : str
    samples : int
    duration : float, s
    max_step : float, s
    warnings : list of str
    """

    file: str
    schema: str
    samples: int
    duration: float
    max_step: float
    warnings: list[str] = field(default_factory=list)

    def to_dict(self) -> dict[str, object]:
        """JSON form: ``{"file", "schema", "ok", "samples", "duration", "max_step", "warnings"}``."""
        return {"file": self.file, "schema": self.schema, "ok": True, "samples": self.samples,
                "duration": self.duration, "max_step": self.max_step, "warnings": list(self.warnings)}


def resolve_schema(log: LogData, schema: Schema | Source | None) -> tuple[Schema, list[str]]:
    """The schema to read ``log`` with, and any warning about how it was chosen."""
    if schema is not None:
        return load_schema(schema), []
    named = log.attr("", "schema")
    if named is None or (isinstance(named, str) and not named.strip()):
        return load_schema(DEFAULT_SCHEMA), [
            f"no schema given or named in the log; assuming '{DEFAULT_SCHEMA}'"]
    source = f"{log.file} (schema attribute)"
    if isinstance(named, str) and "\n" in named.strip():  # a whole schema (a recorder's), never a bundled name
        return parse_schema(named, source=source), []
    if not isinstance(named, str):
        raise SchemaError([f"{source}: must be a schema name or YAML text, found {named!r}"])
    bundled = bundled_schema_files()
    if named.strip() in bundled:
        return load_schema(named.strip()), []
    if "\n" in named or ":" in named:
        return parse_schema(named, source=source), []
    raise SchemaError([f"{source}: no bundled schema named {named!r}{did_you_mean(named, bundled)}"
                       f" (bundled: {', '.join(bundled) or 'none'})"])


def load_file(path: Source, *, schema: Schema | Source | None = None,
              stdin: BinaryIO | None = None, extra: tuple[str, ...] = ()) -> tuple[Schema, Assembled, list[str]]:
    """Read, resolve the schema of and validate one log.

    ``extra`` names the measure sets to be scored from it (``("crash",)``): the angular
    velocities and joint moments their measures read are loaded too.

    Returns
    -------
    Schema, Assembled, list of str
        The schema used, the checked SI arrays, and warnings about the schema.
    """
    _, chosen, data, warnings = _read(path, schema, stdin, tuple(extra))
    return chosen, data, warnings


def _read(path: Source, schema: Schema | Source | None, stdin: BinaryIO | None, extra: tuple[str, ...] = ()
          ) -> tuple[LogData, Schema, Assembled, list[str]]:
    with read_log(path, stdin=stdin) as log:  # an HDF5 log reads only the datasets the schema maps
        chosen, warnings = resolve_schema(log, schema)
        data = assemble(log, chosen, extra=extra)
        return log, chosen, data, warnings + _fit_warnings(path, log, chosen, schema, stacklevel=5)


def _fit_warnings(path: Source, log: LogData, chosen: Schema, schema: Schema | Source | None,
                  stacklevel: int = 4) -> list[str]:
    fit = fit_warnings(log, chosen, explicit=schema is not None)
    for warning in fit:  # loud in a program too, not only in the report: at the caller's line
        warnings_module.warn(f"{display_name(path)}: {warning}", InjuryWarning, stacklevel=stacklevel)
    return fit


def _file_size(path: Source) -> int | None:
    try:
        return None if str(path) == "-" else os.stat(path).st_size
    except OSError:
        return None


def check_file(path: Source, *, schema: Schema | Source | None = None, allow_coarse: bool = False,
               stdin: BinaryIO | None = None, memory_budget: int | None = DEFAULT_MEMORY_BUDGET) -> CheckResult:
    """Validate a log against its schema without reporting scores.

    The checks are those of :func:`score_file`, the sampling check included, in memory
    or in chunks as ``memory_budget`` (bytes) says.

    Raises
    ------
    InjuryError
        A :class:`~injurycli.core.errors.LogError` or
        :class:`~injurycli.core.errors.SchemaError` naming the file and the channel or key.
    """
    _, chosen, data, report = _load_and_score(path, schema=schema, allow_coarse=allow_coarse, stdin=stdin,
                                              memory_budget=memory_budget)
    if isinstance(data, Streamed):
        samples, duration, max_step = data.summary.n, data.summary.duration, float(data.summary.max_step)
    else:
        samples, duration = int(data.time.shape[0]), float(data.time[-1] - data.time[0])
        max_step = float((data.time[1:] - data.time[:-1]).max())
    return CheckResult(file=display_name(path), schema=chosen.name, samples=samples, duration=duration,
                       max_step=max_step, warnings=report.warnings)


def score_file(path: Source, *, schema: Schema | Source | None = None, aggregate: str = "mean",
               hic: str | None = None, filter: str | None = None, extra: tuple[str, ...] = (),
               risk: bool = False, rating: str | None = None, guard: bool | None = None,
               require_all: bool = False, allow_coarse: bool = False, stdin: BinaryIO | None = None,
               memory_budget: int | None = DEFAULT_MEMORY_BUDGET) -> Report:
    """Score one log file (HDF5 or CSV, optionally gzipped; ``"-"`` is standard input).

    Parameters
    ----------
    path : str or path
        The log.
    schema : Schema, str or path, optional
        A bundled schema's name, a YAML file, YAML text or a :class:`Schema`;
        default: the one the log names, else ``canonical``.
    aggregate : {"mean", "top3", "quadratic", "max"}
        The aggregate reported as ``Report.value``.
    hic : {"standard", "fixed"}, optional
        Default: the schema's ``criteria.hic``, else ``standard``.
    filter : {"j211", "none"}, optional
        Filter every measure's inputs with its SAE J211-1 channel class, or none;
        default: as the schema's criteria say per measure (raw unless set).
    extra : tuple of str
        Measure sets to report beside the paper's (``("crash",)``), left out of the aggregates.
    guard : bool or None
        The artefact guard (docs/artefacts.md): by default a peak held up by one or two
        samples gets a note and a warning; True also notes each peak window's support and
        the sampling against each channel class; False turns the check off.
    risk : bool
        Add injury probabilities from published risk curves (``Report.assessments["risk"]``).
    rating : str, optional
        Add a rating scheme's bands or points (``"iihs"``, ``"euroncap"``).
    require_all : bool
        Fail if a measure is not available.
    allow_coarse : bool
        Score a log sampled coarser than half the shortest window of the
        measures it can supply, with a warning and a note on each affected one.
    memory_budget : int or None, bytes
        A log whose mapped channels would take more than this in memory (about four
        float64 copies of them) is scored in chunks read from the file, with the same
        result bit for bit (docs/streaming.md); default 256 MiB; None: always in memory.
        Filtering and the extra sets need the whole log: beyond the budget
        they are an error naming the option.

    Returns
    -------
    Report

    Raises
    ------
    InjuryError
        For any problem with the log, the schema or the options, naming the
        file; also when the log supplies no measure at all.
    """
    *_, report = _load_and_score(path, schema=schema, aggregate=aggregate, hic=hic, filter=filter, extra=extra, guard=guard,
                                 allow_coarse=allow_coarse, stdin=stdin, memory_budget=memory_budget)
    if require_all:  # here, once the reasons say which roles the log (not the schema) lacks
        require_all_available(report)
    add_assessments(report, risk=risk, rating=rating)
    return report


def add_assessments(report: Report, *, risk: bool = False, rating: str | None = None) -> None:
    """Put the asked-for risk and rating into ``report.assessments`` (docs/risk.md)."""
    if not risk and rating is None:
        return
    from injurycli.core.risk import assess_risk, rate

    if risk:
        report.assessments["risk"] = assess_risk(report)
    if rating is not None:
        try:
            report.assessments["rating"] = rate(report, rating)
        except InjuryError as exc:
            raise exc.with_file(report.file or "")


@record
class Trace:
    """A scored log with what it takes to draw it (see :func:`trace_file`).

    Attributes
    ----------
    report : Report
        The scores, with ``report.time`` (N,) s and each available measure's
        ``signal`` (N,) in its unit.
    attributes : dict of str -> object
        The log's root attributes (engine, timestep, contact settings...), the
        ``schema`` attribute left out (it is ``report.schema``).
    """

    report: Report
    attributes: dict[str, object]


def trace_file(path: Source, *, schema: Schema | Source | None = None, aggregate: str = "mean",
               hic: str | None = None, filter: str | None = None, extra: tuple[str, ...] = (),
               allow_coarse: bool = False, stdin: BinaryIO | None = None) -> Trace:
    """Score one log as :func:`score_file` does, keeping each measure's signal v(t).

    Parameters are those of :func:`score_file`.

    Returns
    -------
    Trace

    Raises
    ------
    InjuryError
        As :func:`score_file`.
    """
    log, _, _, report = _load_and_score(path, schema=schema, aggregate=aggregate, hic=hic, filter=filter,
                                        extra=extra, allow_coarse=allow_coarse, stdin=stdin, keep_signals=True)
    attributes = {k: v for k, v in log.attrs.get("", {}).items() if k != "schema"}
    return Trace(report, attributes)


def _load_and_score(path: Source, *, schema: Schema | Source | None, aggregate: str = "mean",
                    hic: str | None = None, filter: str | None = None, extra: tuple[str, ...] = (),
                    guard: bool | None = None, allow_coarse: bool,
                    stdin: BinaryIO | None, keep_signals: bool = False,
                    memory_budget: int | None = None) -> tuple[LogData, Schema, Assembled | Streamed, Report]:
    """Read, validate and score a log, in memory or (beyond ``memory_budget`` bytes) in chunks;
    check its sampling against the measures it supplies."""
    name = display_name(path)
    source = open_source(path, stdin=stdin)
    try:
        head = block_log(source, {})
        chosen, warnings = resolve_schema(head, schema)
        form = hic or chosen.hic or "standard"
        data: Assembled | Streamed
        if keep_signals or fits(head, chosen, memory_budget, size=_file_size(path)):
            log = source.log()
            data = assemble(log, chosen, extra=extra)
            warnings += _fit_warnings(path, log, chosen, schema)
            try:
                report = score_character(data.character, criteria=chosen.criteria, hic=form,  # type: ignore[arg-type]
                                         filter=filter, extra=extra, guard=guard, aggregate=aggregate, file=name,
                                         schema=chosen.name, warnings=warnings + data.warnings,
                                         keep_signals=keep_signals)
            except InjuryError as exc:
                raise exc.with_file(name)
            if keep_signals:  # a trace keeps the root attributes, read (lazily) only while the file is open
                log = replace(log, attrs={"": dict(log.attrs.get("", {}))}, closer=None)
        else:
            log = head
            warnings += _fit_warnings(path, head, chosen, schema)
            try:
                data = stream_score(source, chosen, rows=chunk_rows(head, chosen, memory_budget or 0), hic=form,
                                    filter=filter, aggregate=aggregate, extra=extra, guard=guard, warnings=warnings)
            except InjuryError as exc:
                raise exc.with_file(name)
            report = data.report
    finally:
        source.close()
    _blame_log(report, data.absent)
    if not report.available():
        first = next((m for m in report.measures.values() if m.why != DISABLED), None)
        if first is None:
            raise SchemaError([f"{chosen.source or chosen.name}: criteria: every measure is disabled, "
                               "so there is nothing to score"])
        raise LogError(f"no measure can be computed from this log ({first.id}: {first.reason}, "
                       "and likewise the others)", file=name)
    # Only the measures the log supplies decide whether its sampling is fine enough.
    supplied = [c for c in apply_overrides(chosen.criteria) if report.measures[c.id].available]
    steps = data.steps if isinstance(data, Streamed) else data.time
    sampling = check_sampling(steps, supplied, file=name, key=data.time_channel, allow_coarse=allow_coarse)
    report.warnings.extend(sampling.warnings)
    for mid, note in sampling.notes.items():
        report.measures[mid].remarks.append(note)
    return log, chosen, data, report


def _blame_log(report: Report, absent: list[str]) -> None:
    """Say "in the log", not "in schema", for roles the schema maps but the log lacks."""
    lacking = set(absent)
    for m in report.measures.values():
        why = m.why
        if why is not None and why.code in ("missing-segment", "missing-joint") and why.role in lacking:
            m.why = replace(why, where="log")


def monitor(schema: Schema | Source, *, batch: int | None = None, hic: str | None = None,
            aggregate: str = "mean", levels: Levels = 1.0,
            on_event: Callable[[Event], Any] | None = None) -> Monitor:
    """A :class:`~injurycli.core.monitor.Monitor` for the character a schema describes.

    Parameters
    ----------
    schema : Schema, str or path
        A bundled schema's name, a YAML file or text, or a :class:`Schema`. Its
        roles, masses (converted to kg), long axes, neck axis, ``acceleration``
        kind, gravity, quaternion order and criteria are used. The arrays given
        to :meth:`Monitor.update` are SI (m/s², N) whatever the schema's
        ``units``, which describe log files.
    batch, aggregate, levels, on_event
        As for :class:`~injurycli.core.monitor.Monitor`.
    hic : {"standard", "fixed"}, optional
        Default: the schema's ``criteria.hic``, else ``standard``.

    Examples
    --------
    >>> m = monitor("canonical", batch=4)
    >>> m.batch, len(m.ids)
    (4, 17)
    """
    from injurycli.core.monitor import Monitor

    s = load_schema(schema)
    m_si = s.factor("mass")
    segments = {role: {"mass": None if spec.mass is None else spec.mass * m_si,
                       "long_axis": spec.long_axis} for role, spec in s.segments.items()}
    joints = {role: {"axis": spec.axis, "axis_frame": spec.axis_frame} for role, spec in s.joints.items()}
    return Monitor(segments, joints, batch=batch, acceleration=s.acceleration,  # type: ignore[arg-type]
                   gravity=s.gravity_si(), quaternion=s.quaternion,  # type: ignore[arg-type]
                   criteria=s.criteria, hic=(hic or s.hic or "standard"),  # type: ignore[arg-type]
                   aggregate=aggregate, levels=levels, on_event=on_event)


__all__ = ["CheckResult", "monitor", "Trace", "check_file", "load_file", "resolve_schema", "score_file", "trace_file"]
