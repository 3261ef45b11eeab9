"""Run against run: per-measure, per-region and aggregate differences, and regression limits.

A run is a scored record (docs/model.md §8). ``change = new - base`` and
``relative = change / base``; a limit (``--fail-worse``) is exceeded when a value
got worse, that is larger, by more than it allows.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, Mapping, Sequence

from injurycli.core.aggregate import AGGREGATES
from injurycli.core import catalogue

SECTIONS = ("measures", "regions", "aggregates")
"""The parts of a record compared, in the order they are shown."""

TOLERANCE = 1e-9
"""Relative rounding slack: a change within it of a limit does not exceed it."""


@dataclass(frozen=True)
class Change:
    """One value in two runs. ``None`` where a run has no value (not available)."""

    base: float | None
    new: float | None

    @property
    def change(self) -> float | None:
        """``new - base``, or None if either is missing."""
        if self.base is None or self.new is None:
            return None
        return self.new - self.base

    @property
    def relative(self) -> float | None:
        """``(new - base) / base``; None if either is missing or ``base`` is 0 (unless unchanged)."""
        delta = self.change
        if delta is None or self.base is None:
            return None
        if self.base == 0:
            return 0.0 if delta == 0 else None
        return delta / abs(self.base)

    def to_dict(self) -> dict[str, float | None]:
        return {"base": self.base, "new": self.new, "change": self.change, "relative": self.relative}


Differences = dict[str, dict[str, Change]]
"""section (``measures``, ``regions``, ``aggregates``) -> name -> :class:`Change`."""


def differences(base: Mapping[str, Any], new: Mapping[str, Any]) -> Differences:
    """The change of every measure, region and aggregate from ``base`` to ``new``.

    Examples
    --------
    >>> base = {"measures": {"D_H": {"value": 0.5}}, "regions": {"head": 0.5}, "aggregates": {"mean": 0.5}}
    >>> new = {"measures": {"D_H": {"value": 0.6}}, "regions": {"head": 0.6}, "aggregates": {"mean": 0.6}}
    >>> d = differences(base, new)["measures"]["D_H"]
    >>> round(d.change, 12), round(d.relative, 12)
    (0.1, 0.2)
    """
    out: Differences = {}
    for section in SECTIONS:
        names = list(dict.fromkeys([*base[section], *new[section]]))
        out[section] = {n: Change(_value(base[section], n), _value(new[section], n)) for n in names}
    return out


def _value(section: Mapping[str, Any], name: str) -> float | None:
    item = section.get(name)
    return item.get("value") if isinstance(item, Mapping) else item


@dataclass(frozen=True)
class WorseLimit:
    """One ``--fail-worse``: a target (None: the chosen aggregate; a measure id, a region, an
    aggregate or ``any`` measure) and how much worse it may get: ``limit`` absolute, or a
    fraction of the base value when ``relative``."""

    target: str | None
    limit: float
    relative: bool

    def text(self) -> str:
        amount = f"{self.limit * 100:g}%" if self.relative else f"{self.limit:g}"
        return f"{self.target + '=' if self.target else ''}{amount}"


def parse_limit(text: str) -> WorseLimit:
    """Parse ``X``, ``X%``, ``NAME=X`` or ``NAME=X%``.

    Raises
    ------
    ValueError
        With a message saying what was expected.

    Examples
    --------
    >>> parse_limit("D_NC=20%")
    WorseLimit(target='D_NC', limit=0.2, relative=True)
    >>> parse_limit("any=0.1")
    WorseLimit(target='any', limit=0.1, relative=False)
    """
    target, sep, amount = text.rpartition("=")
    name = target.strip() if sep else None
    amount = amount.strip()
    relative = amount.endswith("%")
    try:
        limit = float(amount[:-1] if relative else amount)
    except ValueError:
        limit = math.nan
    if not (math.isfinite(limit) and limit >= 0):
        raise ValueError(f"{text!r}: expected X, X% or NAME=X / NAME=X% with X a number >= 0")
    known = [*catalogue.ids(), *catalogue.regions(), *AGGREGATES, "any"]
    if name is not None and name not in known:
        raise ValueError(f"{text!r}: unknown {name!r}; use a measure id, a region, an aggregate or 'any'")
    return WorseLimit(name, limit / 100 if relative else limit, relative)


def exceeded(diff: Differences, limits: Sequence[WorseLimit], method: str) -> list[str]:
    """The limits that the changes exceed, each as a phrase naming the value that got worse.

    Examples
    --------
    >>> d = differences({"measures": {"D_NC": {"value": 1.0}}, "regions": {}, "aggregates": {"mean": 1.0}},
    ...                 {"measures": {"D_NC": {"value": 1.3}}, "regions": {}, "aggregates": {"mean": 1.0}})
    >>> exceeded(d, [parse_limit("D_NC=20%"), parse_limit("D_NC=50%"), parse_limit("0")], "mean")
    ['D_NC worse by 30% (1 -> 1.3), more than D_NC=20%']
    """
    found = []
    for lim in limits:
        for name, ch in _targets(diff, lim.target or method):
            if _worse(ch, lim):
                found.append(f"{name} worse by {_amount(ch, lim)} ({ch.base:.6g} -> {ch.new:.6g}), "
                             f"more than {lim.text()}")
    return found


def _targets(diff: Differences, target: str) -> list[tuple[str, Change]]:
    if target == "any":
        return list(diff["measures"].items())
    for section in SECTIONS:
        if target in diff[section]:
            return [(target, diff[section][target])]
    return []


def _worse(ch: Change, lim: WorseLimit) -> bool:
    delta = ch.change
    if delta is None or ch.base is None or delta <= 0:
        return False
    allowed = lim.limit * abs(ch.base) if lim.relative else lim.limit
    return delta > allowed + TOLERANCE * max(1.0, abs(allowed), abs(ch.base))


def _amount(ch: Change, lim: WorseLimit) -> str:
    if lim.relative and ch.relative is not None:
        return f"{ch.relative * 100:.3g}%"
    return f"{ch.change:.6g}"


def pair(base: Sequence[Mapping[str, Any]], new: Sequence[Mapping[str, Any]]
         ) -> tuple[list[tuple[Mapping[str, Any], Mapping[str, Any]]], list[str]]:
    """Match the records of two runs: one against one whatever their names, else by file name.

    Returns the pairs and a message for each record that has no partner.
    """
    if len(base) == 1 and len(new) == 1:
        return [(base[0], new[0])], []
    by_name = {_key(r): r for r in new}
    pairs, unmatched = [], []
    for record in base:
        partner = by_name.pop(_key(record), None)
        if partner is None:
            unmatched.append(f"{record['file']}: in the base run only")
        else:
            pairs.append((record, partner))
    unmatched.extend(f"{r['file']}: in the new run only" for r in by_name.values())
    return pairs, unmatched


def _key(record: Mapping[str, Any]) -> str:
    return str(record["file"]).replace("\\", "/").rsplit("/", 1)[-1]


def comparison_record(base: Mapping[str, Any], new: Mapping[str, Any], diff: Differences,
                      worse: Sequence[str]) -> dict[str, Any]:
    """The JSON form of one comparison: ``{"base", "new", "measures", "regions", "aggregates",
    "worse"}``, each value ``{"base", "new", "change", "relative"}``."""
    out: dict[str, Any] = {"base": base["file"], "new": new["file"]}
    for section in SECTIONS:
        out[section] = {name: ch.to_dict() for name, ch in diff[section].items()}
    out["worse"] = list(worse)
    return out


def comparison_table(base: Mapping[str, Any], new: Mapping[str, Any], diff: Differences) -> str:
    """The comparison for people: one row per measure, region and aggregate.

    Values are the normalised scores (1 is the IARV); ``n/a`` where a run has none.
    """
    lines = [f"{base['file']} -> {new['file']}",
             f"  {'':10} {'base':>8} {'new':>8} {'change':>8} {'relative':>9}"]
    for section in SECTIONS:
        lines.append(f"  {section}")
        for name, ch in diff[section].items():
            rel = "n/a" if ch.relative is None else f"{ch.relative * 100:+.1f}%"
            lines.append(f"  {name:10} {_num(ch.base):>8} {_num(ch.new):>8} "
                         f"{_num(ch.change, signed=True):>8} {rel:>9}")
    return "\n".join(lines)


def _num(value: float | None, signed: bool = False) -> str:
    if value is None:
        return "n/a"
    return f"{value:+.3f}" if signed else f"{value:.3f}"
