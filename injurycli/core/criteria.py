"""The criteria in force: each measure's window, IARV and whether it is enabled.

The defaults come from the measure catalogue (:mod:`injurycli.core.catalogue`).
A schema (or a caller) may override ``window`` and ``iarv`` per measure, or set
``enabled: false`` to leave a measure out.
"""

from __future__ import annotations

import math
from dataclasses import replace
from functools import lru_cache
from typing import Any, Iterable, Mapping

from injurycli.core.records import record
from injurycli.core import catalogue
from injurycli.core.errors import CriteriaError


@record(frozen=True)
class Criterion:
    """One measure's criteria in force.

    Attributes
    ----------
    id : str
        The measure id, e.g. ``"D_NC"``.
    region : str
        The measure's region (see :func:`injurycli.core.catalogue.regions`).
    unit : str
        Unit of the peak and of ``iarv``: ``"g"``, ``"kN"`` or ``"HIC"``.
    window : float, s
        Window length w (for ``D_H`` the HIC's longest window).
    iarv : float
        The injury assessment reference value c, in ``unit``.
    enabled : bool
        False when a schema or caller disabled the measure.
    window_estimated : bool
        The default window was estimated (paper Table 1, ``*``).
    description, source : str
    cfc : float or None, Hz
        The channel frequency class of the measure's inputs (SAE J211-1).
    filter : float or None, Hz
        The class the inputs are filtered with before scoring; None (the
        default, as in the paper) scores the raw signals.
    """

    id: str
    region: str
    unit: str
    window: float
    iarv: float
    enabled: bool = True
    window_estimated: bool = False
    description: str = ""
    source: str = ""
    cfc: float | None = None
    filter: float | None = None


def default_criteria() -> tuple[Criterion, ...]:
    """Return the default criteria of every measure of the catalogue, in report order.

    Examples
    --------
    >>> table = default_criteria()
    >>> table[0].id, table[0].iarv, len(table) == len(catalogue.ids())
    ('D_H', 700.0, True)
    """
    return _defaults(catalogue.version())


@lru_cache(maxsize=4)
def _defaults(version: int) -> tuple[Criterion, ...]:
    return tuple(criterion_of(m) for m in catalogue.measures())


def criterion_of(m: catalogue.Measure) -> Criterion:
    """A measure's default criteria as a :class:`Criterion`."""
    d = m.defaults
    return Criterion(m.id, m.region, m.unit, float(d.window), float(d.iarv),
                     window_estimated=d.window_estimated, description=d.description,
                     source=d.source, cfc=None if d.cfc is None else float(d.cfc))


def criteria_table(extra: Iterable[catalogue.Measure] = ()) -> tuple[Criterion, ...]:
    """The default criteria of the catalogue, then those of the ``extra`` measures."""
    return default_criteria() + tuple(criterion_of(m) for m in extra)


def every_criterion() -> dict[str, Criterion]:
    """The default criteria of every measure of the catalogue, its sets' included, by id."""
    return _every(catalogue.version())


@lru_cache(maxsize=4)
def _every(version: int) -> dict[str, Criterion]:
    return {m.id: criterion_of(m) for m in catalogue.every()}


def __getattr__(name: str) -> Any:
    """``MEASURE_IDS`` and ``REGIONS``, derived from the catalogue when asked for."""
    if name == "MEASURE_IDS":
        return catalogue.ids()
    if name == "REGIONS":
        return catalogue.regions()
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


OVERRIDE_KEYS = ("window", "iarv", "enabled", "filter")

FILTER_CHOICES = ("j211", "none")
"""Filter settings by name: each measure's own class (``j211``) or raw signals (``none``)."""


def filter_setting(criterion: Criterion, value: Any, path: str) -> float | None:
    """The CFC (Hz) that ``filter: value`` means for ``criterion``, or None for raw signals.

    ``value`` is ``"j211"`` (the measure's class from the criteria data), ``"none"``
    or a class in Hz. Raises :class:`CriteriaError` naming ``path`` otherwise.

    Examples
    --------
    >>> head = default_criteria()[0]
    >>> filter_setting(head, "j211", "filter"), filter_setting(head, 600, "filter")
    (1000.0, 600.0)
    """
    if value == "none":
        return None
    if value == "j211":
        if criterion.cfc is None:
            raise CriteriaError(f"{path}: {criterion.id} has no channel class to filter with")
        return float(criterion.cfc)
    if isinstance(value, bool) or not isinstance(value, (int, float)) \
            or not (value > 0 and math.isfinite(value)):
        raise CriteriaError(f"{path}: must be j211, none or a channel class in Hz > 0, found {value!r}")
    return float(value)


def with_filter(table: tuple[Criterion, ...], setting: str | None) -> tuple[Criterion, ...]:
    """Apply one filter setting (``"j211"``, ``"none"`` or None: as the table says) to every measure."""
    if setting is None:
        return table
    if setting not in FILTER_CHOICES:
        raise CriteriaError(f"unknown filter {setting!r} (known: {', '.join(FILTER_CHOICES)})", key="filter")
    return tuple(replace(c, filter=None if setting == "none" or c.cfc is None else float(c.cfc))
                 for c in table)


def apply_overrides(
    overrides: Mapping[str, Mapping[str, Any]] | None,
    table: tuple[Criterion, ...] | None = None,
) -> tuple[Criterion, ...]:
    """Return the table with per-measure overrides applied.

    Parameters
    ----------
    overrides : mapping of measure id -> {"window": s, "iarv": float, "enabled": bool, "filter": ...}
        Any subset of the keys; unknown ids or keys raise :class:`CriteriaError`.
        An override of a catalogue measure that is not in ``table`` (one of a set
        not asked for, such as ``HIC36`` without ``--crash``) is checked and left out.
    table : tuple of Criterion, optional
        The table to start from; the default table if omitted.

    Examples
    --------
    >>> t = apply_overrides({"D_C": {"iarv": 75}, "D_WL": {"enabled": False}})
    >>> [(c.id, c.iarv, c.enabled) for c in t if c.id in ("D_C", "D_WL")]
    [('D_C', 75.0, True), ('D_WL', 8.0, False)]
    """
    table = default_criteria() if table is None else table
    if not overrides:
        return table
    by_id = {c.id: c for c in table}
    every = every_criterion()
    problems: list[str] = []
    for mid, change in overrides.items():
        if mid not in by_id and mid not in every:
            problems.append(f"criteria.{mid}: unknown measure (known: {', '.join({**by_id, **every})})")
            continue
        if not isinstance(change, Mapping):
            problems.append(f"criteria.{mid}: must be a mapping of {', '.join(OVERRIDE_KEYS)}")
            continue
        fields: dict[str, Any] = {}
        for key, value in change.items():
            path = f"criteria.{mid}.{key}"
            if key in ("window", "iarv"):
                if isinstance(value, bool) or not isinstance(value, (int, float)) \
                        or not (value > 0 and math.isfinite(value)):
                    problems.append(f"{path}: must be a finite number > 0, found {value!r}")
                else:
                    fields[key] = float(value)
            elif key == "filter":
                try:
                    fields[key] = filter_setting(by_id.get(mid) or every[mid], value, path)
                except CriteriaError as exc:
                    problems.append(exc.message)
            elif key == "enabled":
                if not isinstance(value, bool):
                    problems.append(f"{path}: must be true or false, found {value!r}")
                else:
                    fields[key] = value
            else:
                problems.append(f"{path}: unknown key (known: {', '.join(OVERRIDE_KEYS)})")
        by_id[mid] = replace(by_id.get(mid) or every[mid], **fields)
    if problems:
        raise CriteriaError(problems[0] if len(problems) == 1 else "; ".join(problems))
    return tuple(by_id[c.id] for c in table)  # the table's measures only, in its order
