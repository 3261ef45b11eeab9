"""The result of scoring one log: measures, regions, aggregates and warnings."""

from __future__ import annotations

from dataclasses import field
from typing import Any

import numpy as np

from injurycli.core.records import record
from injurycli.core.aggregate import AGGREGATES
from injurycli.core.reasons import DISABLED, Note, Reason
from injurycli.core.reduction import Reduction


@record
class MeasureResult:
    """One measure's result.

    Attributes
    ----------
    id, region : str
        The measure id (``"D_NC"``) and its region (``"neck"``).
    available : bool
        False when the character lacks what the measure needs (``why`` says
        what) or the measure was disabled.
    value : float or None
        The normalised measure D (1.0 is the IARV).
    peak : float or None
        The physical peak: the peak window average in ``unit`` (g or kN), or the
        HIC value for ``D_H``.
    unit : str
        ``"g"``, ``"kN"`` or ``"HIC"``.
    window : (float, float) or None, s
        Where the peak is: ``(t0, t0 + w)``, or HIC's ``(t1, t2)``.
    iarv, window_length : float
        The IARV c and the window length w (s) used.
    reduction : Reduction
        How the measure's signal was reduced to its peak; it says what level of the
        signal a peak or an IARV stands for (:meth:`Reduction.level`).
    why : Reason or None
        Why the measure is not available (its code and fields); ``reason`` is its text.
    remarks : list of Note
        Remarks on this measure (assumed forces, coarse sampling): their codes
        and fields; ``notes`` is their text.
    aggregated : bool
        False for a measure reported beside the paper's (a crash criterion): it is
        left out of the regions, the aggregates and their ``covers``/``of`` counts.
    signal : (N,) float or None
        The measure's quantity v(t) in ``unit`` (|a_head| in g for ``D_H``), at the
        report's ``time``; kept only when scoring was asked to keep signals. Not
        part of the JSON form.
    """

    id: str
    region: str
    available: bool
    unit: str
    iarv: float
    window_length: float
    reduction: Reduction = field(repr=False, compare=False)
    value: float | None = None
    peak: float | None = None
    window: tuple[float, float] | None = None
    why: Reason | None = None
    remarks: list[Note] = field(default_factory=list)
    signal: np.ndarray | None = field(default=None, repr=False, compare=False)
    aggregated: bool = field(default=True, repr=False)

    def window_average(self) -> float | None:
        """The average of the signal over the peak window, in ``unit`` (g for ``D_H``).

        For the windowed measures this is ``peak``; for a HIC (``D_H``) it is the mean
        |a| of the HIC window, ``(HIC / (t2 - t1)) ** (1 / 2.5)`` (the reduction says which).
        """
        return self._level(self.peak)

    def iarv_level(self) -> float | None:
        """The level of the signal that, averaged over the peak window, scores 1.

        The IARV c for the windowed measures; for ``D_H`` the mean |a| (g) over a
        window as long as the HIC window that gives a HIC of c.
        """
        return self._level(self.iarv)

    def _level(self, value: float | None) -> float | None:
        if not self.available or value is None or self.window is None:
            return None
        return self.reduction.level(value, self.window)

    @property
    def notes(self) -> list[str]:
        """The remarks as people read them (a new list: add a remark to ``remarks``)."""
        return [n.message() for n in self.remarks]

    @property
    def reason(self) -> str | None:
        """Why the measure is not available, as people read it (None if it is)."""
        return None if self.why is None else self.why.message()

    def to_dict(self) -> dict[str, Any]:
        """Return the JSON form of docs/model.md §8: ``reason`` for people,
        ``reason_code`` (and ``note_codes``) for programs."""
        if not self.available:
            return {"value": None, "region": self.region, "available": False, "reason": self.reason,
                    "reason_code": None if self.why is None else self.why.code}
        out: dict[str, Any] = {
            "value": self.value,
            "region": self.region,
            "peak": self.peak,
            "unit": self.unit,
            "window": list(self.window) if self.window is not None else None,
            "window_length": self.window_length,
            "iarv": self.iarv,
            "available": True,
        }
        if self.remarks:
            out["notes"] = list(self.notes)
            out["note_codes"] = [n.code for n in self.remarks]
        return out


@record
class Report:
    """The scores of one log.

    Attributes
    ----------
    measures : dict of id -> MeasureResult
        Every measure of the table, available or not, in table order.
    regions : dict of region -> float or None
        The largest available measure of each region (None if it has none).
    aggregates : dict of method -> float or None
        ``mean``, ``top3``, ``quadratic`` and ``max`` over the available measures.
    method : str
        The chosen aggregate; ``value`` is its value.
    warnings : list of str
        Things the user should know (short log, assumed forces, coarse sampling).
    file, schema : str or None
        Where the log came from and the schema's name, when known.
    time : (N,) float or None, s
        The sample times of the measures' signals, when scoring kept them.
    assessments : dict
        What was asked for beyond the scores: ``"risk"`` (:func:`injurycli.core.risk.assess_risk`)
        and ``"rating"`` (:func:`injurycli.core.risk.rate`); in the JSON form only when present.
    """

    measures: dict[str, MeasureResult]
    regions: dict[str, float | None]
    aggregates: dict[str, float | None]
    method: str = "mean"
    warnings: list[str] = field(default_factory=list)
    file: str | None = None
    schema: str | None = None
    time: np.ndarray | None = field(default=None, repr=False, compare=False)
    assessments: dict[str, Any] = field(default_factory=dict, repr=False)

    @property
    def value(self) -> float | None:
        """The chosen aggregate's value (None if no measure is available)."""
        return self.aggregates[self.method]

    @property
    def covers(self) -> int:
        """How many measures the aggregates are over (the available ones)."""
        return sum(1 for m in self.measures.values() if m.available and m.aggregated)

    @property
    def of(self) -> int:
        """How many measures the criteria enable: what :attr:`covers` is out of."""
        return sum(1 for m in self.measures.values() if m.aggregated and (m.available or m.why != DISABLED))

    def available(self) -> dict[str, float]:
        """Return ``{id: value}`` of the available measures."""
        return {k: m.value for k, m in self.measures.items() if m.available and m.value is not None}

    def with_method(self, method: str) -> "Report":
        """Return a copy that reports ``method`` as the chosen aggregate."""
        if method not in AGGREGATES:
            raise ValueError(f"unknown aggregate {method!r} (known: {', '.join(AGGREGATES)})")
        return Report(self.measures, self.regions, self.aggregates, method,
                      list(self.warnings), self.file, self.schema, self.time, dict(self.assessments))

    def to_dict(self) -> dict[str, Any]:
        """Return the JSON form of docs/model.md §8 (field names other programs rely on)."""
        return {
            "file": self.file,
            "schema": self.schema,
            "aggregate": {"method": self.method, "value": self.value, "covers": self.covers, "of": self.of},
            "aggregates": dict(self.aggregates),
            "regions": dict(self.regions),
            "measures": {k: m.to_dict() for k, m in self.measures.items()},
            "warnings": list(self.warnings),
            **self.assessments,
        }
