"""Score in-memory arrays: the entry point for optimisation loops.

No files, no click, no h5py: this module and those it imports are pure numpy.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING, Any, Callable, Iterable, Mapping

import numpy as np

from injurycli.core import catalogue
from injurycli.core.aggregate import AGGREGATES, aggregates, regions
from injurycli.core.catalogue import Measure
from injurycli.core.character import (Character, character_arrays, joint_constants,  # noqa: F401
                                      known_role, segment_constants, unit_rows)
from injurycli.core.criteria import Criterion, apply_overrides, criteria_table, with_filter
from injurycli.core.errors import CriteriaError, InjuryError, InputArrayError
from injurycli.core.filters import FilteredViews
from injurycli.core.guard import guard_notes, half_peak_span, peak_support
from injurycli.core.inputs import AccelerationKind, Joint, QuaternionOrder, Segment
from injurycli.core.reasons import DISABLED, Note
from injurycli.core.reduction import HIC_MODES, HicMode, Options, Peak, Reduction
from injurycli.core.report import MeasureResult, Report
from injurycli.core.window import WINDOW_RTOL, TimeGrid

if TYPE_CHECKING:  # pragma: no cover - annotations only
    from numpy.typing import ArrayLike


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
    filter: str | None = None,
    aggregate: str = "mean",
    require_all: bool = False,
    file: str | None = None,
    schema: str | None = None,
    warnings: Iterable[str] = (),
    keep_signals: bool = False,
    extra: Iterable[str] = (),
    guard: bool | None = None,
) -> Report:
    """Score one character's motion.

    Parameters
    ----------
    time : (N,) float, s
        Strictly increasing sample times (steps may be uneven).
    segments : mapping of role -> Segment or dict
        Segment roles of :data:`injurycli.core.inputs.SEGMENT_ROLES`; accelerations
        (N, 3) m/s² world frame, orientations (N, 4), masses kg, long axes (3,).
    joints : mapping of role -> Joint or dict, optional
        Joint roles of :data:`injurycli.core.inputs.JOINT_ROLES`; forces (N, 3) N.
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
    filter : {"j211", "none"}, optional
        ``"j211"`` filters each measure's inputs with its channel frequency class
        (SAE J211-1, see :mod:`injurycli.core.filters`), ``"none"`` scores raw
        signals; default: as ``criteria`` says per measure (raw unless a measure
        has ``filter`` set). Filtering needs uniform sampling.
    aggregate : {"mean", "top3", "quadratic", "max"}
        The aggregate reported as ``Report.value``.
    require_all : bool
        Raise :class:`~injurycli.core.errors.InjuryError` if a measure is unavailable.
    file, schema : str, optional
        Copied into the report.
    warnings : iterable of str
        Warnings from earlier stages (readers), put first in the report.
    extra : iterable of str
        Measure sets to score beside the paper's: ``"crash"`` adds HIC15, HIC36, the
        3 ms clips and the neck duration curves (:mod:`injurycli.core.crash`). They are
        reported with the same record shape and left out of regions and aggregates.
    guard : bool or None
        The artefact guard (docs/artefacts.md). By default (None) a peak held up by one
        or two samples gets a note and a warning naming the cause and the remedy; True
        also notes on every measure how many samples its peak window holds and how much
        the largest carries, and sampling below 10 x its channel class; False: no check.
    keep_signals : bool
        Keep each available measure's quantity v(t) (``MeasureResult.signal``,
        (N,) in the measure's unit) and the sample times (``Report.time``), for
        plotting where and when a measure peaked.

    Returns
    -------
    Report

    Examples
    --------
    A chest held at 30 g for 10 ms scores D_C = 30 / 60; nothing else is given,
    so the other measures are unavailable and the mean is that one value:

    >>> t = np.arange(0, 0.05, 1e-4)
    >>> a = np.zeros((t.size, 3)); a[100:201, 2] = 30 * 9.80665
    >>> r = score_arrays(t, {"chest": {"acceleration": a}})
    >>> m = r.measures["D_C"]
    >>> round(m.value, 9), round(m.peak, 9), round(r.value, 9)
    (0.5, 30.0, 0.5)
    >>> r.measures["D_H"].reason
    'no segment head in schema'
    """
    check_options(aggregate, hic)
    character = character_arrays(time, segments, joints or {}, acceleration=acceleration,
                                 gravity=gravity, quaternion=quaternion)
    return score_character(character, criteria=criteria, hic=hic, filter=filter, aggregate=aggregate,
                           require_all=require_all, file=file, schema=schema, warnings=warnings,
                           keep_signals=keep_signals, extra=extra, guard=guard)


def score_character(
    character: Character,
    *,
    criteria: Mapping[str, Mapping[str, Any]] | None = None,
    hic: HicMode = "standard",
    filter: str | None = None,
    aggregate: str = "mean",
    require_all: bool = False,
    file: str | None = None,
    schema: str | None = None,
    warnings: Iterable[str] = (),
    keep_signals: bool = False,
    extra: Iterable[str] = (),
    guard: bool | None = None,
) -> Report:
    """Score a checked character (from :func:`~injurycli.core.character.character_arrays`).

    The parameters are those of :func:`score_arrays`; the character is trusted,
    not checked again.
    """
    check_options(aggregate, hic)
    extras = extra_measures(extra)
    table = with_filter(apply_overrides(criteria, criteria_table(extras)), filter)
    scored = {c.id for c in table}
    check_windows({k: v for k, v in (criteria or {}).items() if k in scored}, character.time)
    notes = list(warnings)
    filtered = FilteredViews(character)
    options = Options(hic=hic, guard=guard, grid=TimeGrid(character.time), size=character.time.size * len(table))
    declared = {m.id: m for m in extras}
    results = {c.id: score_measure(filtered.view(c, notes), catalogue.get(c.id), c,
                                   options, notes, keep_signal=keep_signals) for c in table}
    notes.extend(one_sided_warnings(character))
    paper = [c for c in table if c.id not in declared]
    report = build_report({c.id: results[c.id] for c in paper}, paper, aggregate, notes, file, schema)
    for mid in declared:  # reported, not aggregated
        results[mid].aggregated = False
        report.measures[mid] = results[mid]
    if keep_signals:
        report.time = character.time
    if require_all:
        require_all_available(report)
    return report


def extra_measures(names: Iterable[str]) -> tuple[Measure, ...]:
    """The measures of the named sets of the catalogue (``"crash"``: :data:`injurycli.core.crash.CRASH`)."""
    names = tuple(names)
    return catalogue.of_sets(names) if names else ()


def build_report(results: Mapping[str, MeasureResult], table: Iterable[Criterion], aggregate: str,
                 warnings: list[str], file: str | None = None, schema: str | None = None) -> Report:
    """A :class:`Report` from its measures: regions and aggregates over the available ones."""
    values = {k: m.value for k, m in results.items() if m.available}
    region_of = {c.id: c.region for c in table}
    with np.errstate(over="ignore", invalid="ignore"):
        totals = aggregates(values.values())
    overflow = [k for k, v in totals.items() if v is not None and not math.isfinite(v)]
    if overflow:  # finite measures whose sum or squares are not: said, never reported as infinity
        raise CriteriaError(f"the {overflow[0]} aggregate is not a finite number (the largest measure is "
                            f"{max(values.values()):.6g}): an IARV is too small", key="criteria")
    return Report(dict(results), regions(values, region_of, catalogue.regions()),
                  totals, aggregate, warnings, file, schema)


def one_sided_warnings(character: Character) -> list[str]:
    """The report's warnings for joints given with one force side (the other assumed)."""
    return [Note("one-sided-joint", role, side=j.assumed).message()
            for role, j in character.joints.items() if j.assumed]


def one_sided_notes(character: Character, measure: Measure) -> list[Note]:
    """The notes of a measure that reads a joint given with one force side."""
    return [Note("one-sided-joint", role, side=character.joints[role].assumed)
            for role in measure.needs.joints if character.joints[role].assumed]


def check_options(aggregate: str, hic: str) -> None:
    """Raise :class:`InjuryError` for an unknown aggregate or HIC form."""
    if aggregate not in AGGREGATES:
        raise InjuryError(f"unknown aggregate {aggregate!r} (known: {', '.join(AGGREGATES)})",
                          key="aggregate")
    if hic not in HIC_MODES:
        raise InjuryError(f"unknown HIC form {hic!r} (known: {', '.join(HIC_MODES)})", key="hic")


def check_windows(criteria: Mapping[str, Mapping[str, Any]] | None, time: np.ndarray) -> None:
    """Raise :class:`CriteriaError` for a window set in ``criteria`` that the log cannot hold:
    longer than the log or shorter than its typical (median) step. Such a window is
    almost always given in the wrong unit (36 meant as ms, read as s)."""
    check_window_lengths(criteria, float(time[-1] - time[0]), lambda: float(np.median(np.diff(time))))


def set_windows(criteria: Mapping[str, Mapping[str, Any]] | None) -> list[tuple[str, float]]:
    """The (measure id, window s) pairs ``criteria`` sets, in order."""
    out = []
    for mid, change in (criteria or {}).items():
        window = change.get("window") if isinstance(change, Mapping) else None
        if isinstance(window, (int, float)) and not isinstance(window, bool):
            out.append((mid, window))
    return out


def check_window_lengths(criteria: Mapping[str, Mapping[str, Any]] | None, duration: float,
                         median_step: Callable[[], float]) -> None:
    """:func:`check_windows` of a log ``duration`` s long whose median step (s) ``median_step()``
    gives, asked for only when ``criteria`` sets a window."""
    chosen = set_windows(criteria)
    step = median_step() if chosen else 0.0
    for mid, window in chosen:
        hint = "; is it in the right unit? (a schema's windows are in its units.time, or write '36 ms')"
        if window > duration * (1 + WINDOW_RTOL):
            raise CriteriaError(f"window {window:g} s is longer than the log ({duration:.6g} s){hint}",
                                key=f"criteria.{mid}.window")
        if window < step * (1 - WINDOW_RTOL):
            raise CriteriaError(f"window {window:g} s is shorter than the log's step ({step:.6g} s){hint}",
                                key=f"criteria.{mid}.window")


def require_all_available(report: Report) -> None:
    """Raise :class:`InjuryError` if a measure that is not disabled is unavailable."""
    missing = [m for m in report.measures.values() if not m.available and m.why != DISABLED]
    if missing:
        more = f" (and {len(missing) - 1} more)" if len(missing) > 1 else ""
        raise InjuryError(f"measure {missing[0].id} is not available: {missing[0].reason}{more}",
                          file=report.file)


def score_measure(character: Character, measure: Measure, criterion: Criterion, options: Options,
                  warnings: list[str], *, keep_signal: bool = False) -> MeasureResult:
    """Compute one measure for a checked character, with the criteria in force.

    Short-log warnings are appended to ``warnings``; with ``keep_signal`` the
    quantity v(t) is kept as ``MeasureResult.signal``.
    """
    result = unscored_result(character, measure, criterion)
    if result.why is not None:
        return result
    t = character.time
    v = measure.signal(character)
    peak = measure.reduction(t, v, criterion.window, options)
    settle_result(result, character, measure, criterion, peak, float(t[-1] - t[0]), warnings)
    if keep_signal:
        result.signal = v
    if criterion.filter is not None:
        code = "filtered" if character.filtered == criterion.filter else "not-filtered"
        result.remarks.append(Note(code, cfc=criterion.filter))
    guard_result(result, criterion, t, v, options, warnings)
    return result


def unscored_result(character: Character, measure: Measure, criterion: Criterion) -> MeasureResult:
    """A measure's result before its peak: unavailable with ``why`` set (disabled, or what the
    character lacks), else ``why`` None and to be settled with :func:`settle_result`."""
    result = empty_result(criterion, measure.reduction)
    result.why = DISABLED if not criterion.enabled else measure.needs.missing(character)
    return result


def settle_result(result: MeasureResult, character: Character, measure: Measure, criterion: Criterion,
                  peak: Peak, duration: float, warnings: list[str]) -> None:
    """Fill an available ``result`` from its ``peak``: the value, the window, the one-sided
    joint notes, and a short-log warning (the log ``duration`` s long) in ``warnings``."""
    if peak.short:
        warnings.append(short_log_warning(criterion, duration))
    fill_result(result, criterion, peak.value, (peak.t0, peak.t1))
    result.remarks = one_sided_notes(character, measure)


def guard_result(result: MeasureResult, criterion: Criterion, t: np.ndarray, v: np.ndarray,
                 options: Options, warnings: list[str], rate: float | None = None) -> None:
    """Add the artefact guard's notes to an available ``result`` (its signal ``v`` (N,) over
    ``t`` (N,) s), and a warning to ``warnings`` for a peak held up by one or two samples.

    ``t`` and ``v`` may be a stretch of the log holding the peak window (a log scored in
    chunks), with ``rate`` the whole log's mean sampling rate, Hz (default: ``t``'s)."""
    if options.guard is False or result.window is None:
        return
    t0, t1 = result.window
    if t0 == t1:  # an instantaneous peak (Nij, BrIC, TI): its support is where v stays above half of it
        t0, t1 = half_peak_span(t, v, t0)
    samples, held, share = peak_support(t, v, t0, t1)
    rate = (t.size - 1) / float(t[-1] - t[0]) if rate is None else rate
    cfc = criterion.filter or criterion.cfc
    for note in guard_notes(samples, held, share, cfc=cfc, rate=rate, report_support=bool(options.guard)):
        result.remarks.append(note)
        if note.code == "peak-artefact":
            warnings.append(f"{criterion.id}: {note.message()}")


def short_log_warning(criterion: Criterion, duration: float) -> str:
    """The warning for a log of ``duration`` s shorter than the measure's window."""
    return (f"{criterion.id}: log is {duration:.6g} s long, shorter than the "
            f"{criterion.window:g} s window; the missing time counts as zero")


def fill_result(result: MeasureResult, criterion: Criterion, peak: float,
                window: tuple[float, float]) -> None:
    """Mark ``result`` available with its peak (in the measure's unit) and window (s)."""
    value = float(peak) / criterion.iarv
    if not (math.isfinite(value) and math.isfinite(peak)):  # never NaN or infinity in a report
        raise CriteriaError(f"the value is not a finite number (peak {float(peak):.6g} {criterion.unit}, IARV "
                            f"{criterion.iarv:.6g}): the IARV is too small", key=f"criteria.{criterion.id}")
    result.available = True
    result.value = value
    result.peak = float(peak)
    result.window = (float(window[0]), float(window[1]))


def empty_result(criterion: Criterion, reduction: Reduction) -> MeasureResult:
    """A not-yet-available result for ``criterion``, reduced with ``reduction`` once filled."""
    return MeasureResult(criterion.id, criterion.region, False, criterion.unit,
                         criterion.iarv, criterion.window, reduction)
