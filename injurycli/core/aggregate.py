"""Regions and aggregates over the available measures (docs/model.md §5, paper eq. 14)."""

from __future__ import annotations

from typing import TYPE_CHECKING, Callable, Iterable, Mapping

if TYPE_CHECKING:  # pragma: no cover
    import numpy as np


def _top(values: "np.ndarray", k: int = 3) -> "np.ndarray":
    ordered = values.copy()
    ordered.sort(axis=-1)
    return ordered[..., ::-1][..., :k]


# Array methods, not numpy functions: the command line imports this table (for its option
# choices) before it needs numpy.
AGGREGATES: dict[str, Callable[["np.ndarray"], "np.ndarray"]] = {
    "mean": lambda v: v.mean(axis=-1),
    "top3": lambda v: _top(v).mean(axis=-1),
    "quadratic": lambda v: (_top(v) ** 2).sum(axis=-1),
    "max": lambda v: v.max(axis=-1),
}
"""Aggregate name -> function of the available measure values, (..., M) -> (...).

``mean`` is D_AVG (eq. 14); ``top3`` the mean of the three largest (NISS-like);
``quadratic`` the sum of squares of the three largest (ISS/NISS form); ``max``
the largest (MAIS-like). With fewer than three values, those there are are used.
A leading axis (a batch of characters) is kept.
"""


def aggregates(values: Iterable[float]) -> dict[str, float | None]:
    """Compute every aggregate of the available measure values.

    Parameters
    ----------
    values : iterable of float
        The normalised values of the available measures (dimensionless).

    Returns
    -------
    dict of name -> float or None
        None for every aggregate when there are no values.

    Examples
    --------
    >>> aggregates([0.5, 2.0, 1.0, 0.5])
    {'mean': 1.0, 'top3': 1.1666666666666667, 'quadratic': 5.25, 'max': 2.0}
    """
    import numpy as np

    v = np.asarray(list(values), dtype=float)
    if v.size == 0:
        return {name: None for name in AGGREGATES}
    return {name: float(fn(v)) for name, fn in AGGREGATES.items()}


def regions(values: Mapping[str, float], region_of: Mapping[str, str],
            names: Iterable[str]) -> dict[str, float | None]:
    """The largest available measure of each region.

    Parameters
    ----------
    values : mapping of measure id -> value
        Available measures only.
    region_of : mapping of measure id -> region
    names : iterable of str
        The regions to report, in order.

    Examples
    --------
    >>> regions({"D_NC": 1.6, "D_NT": 0.2}, {"D_NC": "neck", "D_NT": "neck", "D_H": "head"},
    ...         ["head", "neck"])
    {'head': None, 'neck': 1.6}
    """
    out: dict[str, float | None] = {name: None for name in names}
    for mid, value in values.items():
        region = region_of[mid]
        current = out.get(region)
        out[region] = value if current is None else max(current, value)
    return out
