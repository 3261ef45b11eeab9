"""What the report's figures show, independent of how they are drawn (SVG or matplotlib).

One home for the body map's shapes, the colour of a score and the content of a
measure's timeline, so that the HTML and the PNG figures are the same figures.
"""

from __future__ import annotations

import colorsys
import math
from dataclasses import dataclass
from typing import Any, Mapping, Sequence

import numpy as np

from injurycli.core import catalogue
from injurycli.core.report import MeasureResult
from injurycli.views.decimate import minmax_decimate

NOT_AVAILABLE = "#b8b8b8"
"""The colour of a region with no available measure."""

BODY_SIZE = (200.0, 380.0)
"""Width and height of the body map's drawing, in its own units (y down)."""


@dataclass(frozen=True)
class Shape:
    """One part of the body map: a rounded rectangle (``round`` is the corner radius), or an
    ellipse when ``round`` is None. Coordinates in the units of :data:`BODY_SIZE`, y down."""

    region: str
    side: str
    x: float
    y: float
    width: float
    height: float
    round: float | None = 6.0


BODY: tuple[Shape, ...] = (
    Shape("head", "", 75, 5, 50, 56, None),
    Shape("neck", "", 89, 60, 22, 18, 3),
    Shape("chest", "", 62, 78, 76, 82),
    Shape("pelvis", "", 67, 162, 66, 40),
    Shape("arms", "right", 32, 82, 26, 126),
    Shape("arms", "left", 142, 82, 26, 126),
    Shape("legs", "right", 70, 205, 27, 140),
    Shape("legs", "left", 103, 205, 27, 140),
    Shape("feet", "right", 56, 347, 41, 20),
    Shape("feet", "left", 103, 347, 41, 20),
)
"""The body map, seen from the front (the character's right on the viewer's left)."""


def score_colour(score: float | None) -> str:
    """The colour of a normalised score: green at 0 through yellow to red at 1 (the IARV) and above.

    Examples
    --------
    >>> score_colour(0.0), score_colour(1.0), score_colour(3.0), score_colour(None)
    ('#2cba2c', '#ab2b2b', '#ab2b2b', '#b8b8b8')
    """
    if score is None or not math.isfinite(score):
        return NOT_AVAILABLE
    s = min(max(score, 0.0), 1.0)
    hue = (120.0 - 120.0 * s) / 360.0
    r, g, b = colorsys.hls_to_rgb(hue, 0.45 - 0.03 * s, 0.62 - 0.02 * s)
    return "#{:02x}{:02x}{:02x}".format(*(round(c * 255) for c in (r, g, b)))


@dataclass
class Timeline:
    """The content of one measure's timeline.

    Attributes
    ----------
    measure : MeasureResult
        An available measure with its signal kept.
    time, signal : (M,) float
        The signal v(t) decimated for drawing (s, and the measure's unit; |a| in g for D_H).
    level : float
        The IARV-equivalent level of the signal (:meth:`MeasureResult.iarv_level`).
    average : float
        The signal's average over the peak window (:meth:`MeasureResult.window_average`).
    base_time, base_signal : (K,) float or None
        The same measure in a second run, overlaid.
    """

    measure: MeasureResult
    time: np.ndarray
    signal: np.ndarray
    level: float
    average: float
    base_time: np.ndarray | None = None
    base_signal: np.ndarray | None = None

    @property
    def top(self) -> float:
        """The top of the value axis: room for the signal, its base run and the IARV level."""
        highest = [float(np.max(self.signal)), self.level, self.average]
        if self.base_signal is not None and self.base_signal.size:
            highest.append(float(np.max(self.base_signal)))
        return max(highest) * 1.08 or 1.0

    @property
    def span(self) -> tuple[float, float]:
        """The time axis: the log's time, and the base run's where it reaches further."""
        lo, hi = float(self.time[0]), float(self.time[-1])
        if self.base_time is not None and self.base_time.size:
            lo, hi = min(lo, float(self.base_time[0])), max(hi, float(self.base_time[-1]))
        return lo, (hi if hi > lo else lo + 1.0)


def timeline(measure: MeasureResult, time: np.ndarray, pixels: int,
             base: tuple[np.ndarray, np.ndarray] | None = None) -> Timeline:
    """The timeline of an available measure whose signal was kept, decimated to ``pixels`` columns."""
    assert measure.signal is not None and measure.available
    t, v = minmax_decimate(time, measure.signal, pixels)
    level, average = measure.iarv_level(), measure.window_average()
    assert level is not None and average is not None
    out = Timeline(measure, t, v, level, average)
    if base is not None:
        out.base_time, out.base_signal = minmax_decimate(base[0], base[1], pixels)
    return out


QUANTITY_LABEL = {"HIC": "|a| (g)", "g": "|a| (g)", "kN": "force (kN)"}
"""The value axis of a timeline by the measure's unit (D_H is drawn as its |a| in g)."""


def nice_ticks(lo: float, hi: float, count: int = 5) -> list[float]:
    """Round tick values covering [lo, hi], about ``count`` of them.

    Examples
    --------
    >>> nice_ticks(0, 13.6)
    [0.0, 5.0, 10.0]
    >>> nice_ticks(0.41, 0.46, 4)
    [0.42, 0.44, 0.46]
    """
    if not hi > lo:
        return [lo]
    raw = (hi - lo) / count
    magnitude = 10 ** math.floor(math.log10(raw))
    step = next(m * magnitude for m in (1, 2, 2.5, 5, 10) if m * magnitude >= raw)
    first = math.ceil(lo / step - 1e-9) * step
    ticks = []
    k = 0
    while first + k * step <= hi + step * 1e-9:
        ticks.append(float(round(first + k * step, 12)))
        k += 1
    return ticks


def batch_values(records: Sequence[Mapping[str, Any]]) -> dict[str, list[tuple[str, float]]]:
    """Each measure's ``(log, value)`` over a batch of scored records (the logs that have it).

    Examples
    --------
    >>> batch_values([{"file": "a", "measures": {"D_H": {"value": 0.5}}}, {"file": "b", "error": "x"}])["D_H"]
    [('a', 0.5)]
    """
    out: dict[str, list[tuple[str, float]]] = {mid: [] for mid in catalogue.ids()}
    for rec in records:
        for mid, m in (rec.get("measures") or {}).items():
            value = m.get("value")
            if mid in out and value is not None and math.isfinite(value):
                out[mid].append((str(rec["file"]), float(value)))
    return out
