"""Injury risk curves and rating schemes applied to a report's peaks (docs/risk.md).

Both are data, ``injurycli/data/risk.toml``, read once when first asked for: each
curve names the measures whose peak it reads (the largest of them, times ``scale``),
its kind and coefficients and its source; each rating item names its scheme, measures
and bands or sliding-scale ends. Nothing here changes a measure or an aggregate.
"""

from __future__ import annotations

import math
from functools import lru_cache
from typing import Any

from injurycli.core import catalogue
from injurycli.core.errors import InjuryError
from injurycli.core.report import Report

BANDS = ("good", "acceptable", "marginal", "poor")


@lru_cache(maxsize=1)
def risk_data() -> dict[str, list[dict[str, Any]]]:
    """The curves and rating items of ``injurycli/data/risk.toml``."""
    from injurycli.core.packaged import data_toml

    data = data_toml("risk.toml")
    return {"curve": data["curve"], "rating": data["rating"]}


def schemes() -> tuple[str, ...]:
    """The rating schemes in the data (``iihs``, ``euroncap``)."""
    return tuple(dict.fromkeys(r["scheme"] for r in risk_data()["rating"]))


def probability(curve: dict[str, Any], x: float) -> float:
    """P(AIS n+) of one curve at input ``x``.

    Examples
    --------
    >>> head = next(c for c in risk_data()["curve"] if c["id"] == "head_ais3_nhtsa")
    >>> round(probability(head, 700.0), 4), round(probability(head, 1000.0), 4)
    (0.1116, 0.2309)
    """
    kind = curve["kind"]
    if kind == "lognormal":
        if x <= 0:
            return 0.0
        z = (math.log(x) - curve["mu"]) / curve["sigma"]
        return 0.5 * math.erfc(-z / math.sqrt(2.0))
    if kind == "logistic":
        return 1.0 / (1.0 + math.exp(curve["a"] - curve["b"] * x))
    if kind == "prasad_mertz":
        if x <= 0:
            return 0.0
        return 1.0 / (1.0 + math.exp(curve["a"] + 200.0 / x - curve["b"] * x))
    if kind == "weibull":
        return 1.0 - math.exp(-((max(x, 0.0) / curve["s"]) ** curve["shape"]))
    raise InjuryError(f"unknown risk curve kind {kind!r}", key=f"risk.{curve['id']}")


def _shown(report: Report, item: dict[str, Any]) -> bool:
    """Whether a curve or rating item belongs in the report: it reads a measure scored
    always, or one of a set that was asked for (``NIJ`` only with ``--crash``)."""
    return any(mid in report.measures or mid in catalogue.ids() for mid in item["measures"])


def _input(report: Report, item: dict[str, Any]) -> tuple[float | None, str | None]:
    """The largest available peak of the item's measures, scaled; and which measure gave it."""
    found = [(m.peak, mid) for mid in item["measures"]
             if (m := report.measures.get(mid)) is not None and m.available and m.peak is not None]
    if not found:
        return None, None
    peak, mid = max(found)
    return peak * item.get("scale", 1.0), mid


def assess_risk(report: Report) -> dict[str, Any]:
    """Each curve's probability from ``report`` and the combined probability.

    Returns
    -------
    dict
        ``{"curves": {id: {"p", "level", "region", "input", "value", "measure", "source"}
        or {"p": None, "reason"}}, "combined": {"p", "over"}}``; the combination is
        ``1 - prod(1 - P_i)`` over the regions of the curves marked ``combined`` that
        could be computed, each region's P the largest of its curves (US NCAP: head,
        neck, chest, femur, the neck's the larger of Nij and axial force; no chest
        curve is known). A curve of a measure set not asked for is left out.
    """
    curves: dict[str, Any] = {}
    keep: dict[str, tuple[str, float]] = {}
    for curve in risk_data()["curve"]:
        if not _shown(report, curve):
            continue
        x, mid = _input(report, curve)
        if x is None:
            curves[curve["id"]] = {"p": None, "reason": f"needs {' or '.join(curve['measures'])}"}
            continue
        p = probability(curve, x)
        curves[curve["id"]] = {"p": p, "level": curve["level"], "region": curve["region"],
                               "input": curve["input"], "value": x, "measure": mid, "source": curve["source"]}
        if curve.get("combined") and p > keep.get(curve["region"], ("", -1.0))[1]:
            keep[curve["region"]] = (curve["id"], p)
    rest = 1.0
    for _, p in keep.values():
        rest *= 1.0 - p
    return {"curves": curves, "combined": {"p": 1.0 - rest if keep else None,
                                           "over": [k for k, _ in keep.values()]}}


def band(bounds: list[float], x: float) -> str:
    """good / acceptable / marginal / poor for ``x`` against three boundaries (upper inclusive,
    within 1e-9 relative, so that rounding does not push a value on a boundary over it).

    Examples
    --------
    >>> [band([560, 700, 840], x) for x in (500, 560, 600, 840, 900)]
    ['good', 'good', 'acceptable', 'marginal', 'poor']
    """
    for name, bound in zip(BANDS, bounds):
        if x <= bound + 1e-9 * abs(bound):
            return name
    return BANDS[-1]


def sliding(ends: list[float], points: float, x: float) -> float:
    """Sliding-scale points: ``points`` at or below ``ends[0]``, 0 at or above ``ends[1]``, linear between.

    Examples
    --------
    >>> sliding([500, 700], 4.0, 600), sliding([500, 700], 4.0, 450), sliding([500, 700], 4.0, 800)
    (2.0, 4.0, 0.0)
    """
    best, worst = ends
    return points * min(1.0, max(0.0, (worst - x) / (worst - best)))


def rate(report: Report, scheme: str) -> dict[str, Any]:
    """Rate ``report`` with one scheme: each item's band or points, with its input and source.

    Raises
    ------
    InjuryError
        For an unknown scheme.
    """
    if scheme not in schemes():
        raise InjuryError(f"unknown rating scheme {scheme!r} (known: {', '.join(schemes())})", key="rating")
    items: dict[str, Any] = {}
    for item in (r for r in risk_data()["rating"] if r["scheme"] == scheme and _shown(report, r)):
        x, mid = _input(report, item)
        if x is None:
            items[item["id"]] = {"rating": None, "reason": f"needs {' or '.join(item['measures'])}"}
        elif "bands" in item:
            items[item["id"]] = {"rating": band(item["bands"], x), "value": x, "measure": mid,
                                 "source": item["source"]}
        else:
            items[item["id"]] = {"points": sliding(item["sliding"], item["points"], x), "of": item["points"],
                                 "value": x, "measure": mid, "source": item["source"]}
    return {"scheme": scheme, "items": items}
