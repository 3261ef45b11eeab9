"""The report's figures as inline SVG: the body map, a measure's timeline, a distribution.

Every function returns SVG text; all text from logs is escaped. Elements carry
``data-*`` attributes (region, score, times) so that a test can read back what a
figure shows.
"""

from __future__ import annotations

from html import escape
from typing import Mapping, Sequence

import numpy as np

from injurycli.views.figures import (BODY, BODY_SIZE, QUANTITY_LABEL, Timeline, nice_ticks,
                                     score_colour)

WIDTH, HEIGHT = 760, 200
"""A timeline's size in pixels."""
MARGIN = (60, 14, 26, 34)
"""A timeline's margins (left, right, top, bottom), px."""


def _f(x: float) -> str:
    return f"{x:.2f}".rstrip("0").rstrip(".")


def body_map(regions: Mapping[str, float | None], *, scale: float = 1.0) -> str:
    """The body map: each region's shapes filled by its score's colour (grey: not available)."""
    w, h = BODY_SIZE
    parts = [f'<svg class="body-map" xmlns="http://www.w3.org/2000/svg" viewBox="0 0 {_f(w)} {_f(h)}" '
             f'width="{_f(w * scale)}" height="{_f(h * scale)}" role="img" aria-label="body map">']
    for shape in BODY:
        score = regions.get(shape.region)
        shown = "not available" if score is None else f"{score:.3f}"
        attrs = (f'class="region" data-region="{shape.region}" data-score="{"" if score is None else repr(score)}" '
                 f'fill="{score_colour(score)}" stroke="#333" stroke-width="1.2"')
        title = f"<title>{shape.region}{' ' + shape.side if shape.side else ''}: {shown}</title>"
        if shape.round is None:
            parts.append(f'<ellipse cx="{_f(shape.x + shape.width / 2)}" cy="{_f(shape.y + shape.height / 2)}" '
                         f'rx="{_f(shape.width / 2)}" ry="{_f(shape.height / 2)}" {attrs}>{title}</ellipse>')
        else:
            parts.append(f'<rect x="{_f(shape.x)}" y="{_f(shape.y)}" width="{_f(shape.width)}" '
                         f'height="{_f(shape.height)}" rx="{_f(shape.round)}" {attrs}>{title}</rect>')
    parts.append("</svg>")
    return "".join(parts)


class _Axes:
    """Maps time and value to the pixels of a plot area."""

    def __init__(self, span: tuple[float, float], top: float, width: int = WIDTH, height: int = HEIGHT):
        left, right, upper, lower = MARGIN
        self.x0, self.x1 = left, width - right
        self.y0, self.y1 = height - lower, upper
        self.t0, self.t1 = span
        self.top = top

    def x(self, t: np.ndarray | float) -> np.ndarray:
        return self.x0 + (np.asarray(t, dtype=float) - self.t0) / (self.t1 - self.t0) * (self.x1 - self.x0)

    def y(self, v: np.ndarray | float) -> np.ndarray:
        return self.y0 - np.asarray(v, dtype=float) / self.top * (self.y0 - self.y1)


def _polyline(axes: _Axes, t: np.ndarray, v: np.ndarray, cls: str, colour: str) -> str:
    xs, ys = axes.x(t), axes.y(v)
    points = " ".join(f"{x:.2f},{y:.2f}" for x, y in zip(xs, ys))
    return (f'<polyline class="{cls}" points="{points}" fill="none" stroke="{colour}" '
            f'stroke-width="1.3" stroke-linejoin="round"/>')


def _axes_lines(axes: _Axes, unit_label: str) -> list[str]:
    out = [f'<line x1="{axes.x0}" y1="{axes.y0}" x2="{axes.x1}" y2="{axes.y0}" stroke="#444"/>',
           f'<line x1="{axes.x0}" y1="{axes.y0}" x2="{axes.x0}" y2="{axes.y1}" stroke="#444"/>']
    for t in nice_ticks(axes.t0, axes.t1, 8):
        x = float(axes.x(t))
        out.append(f'<line x1="{x:.2f}" y1="{axes.y0}" x2="{x:.2f}" y2="{axes.y0 + 4}" stroke="#444"/>'
                   f'<text x="{x:.2f}" y="{axes.y0 + 16}" text-anchor="middle">{t:g}</text>')
    for v in nice_ticks(0.0, axes.top, 4):
        y = float(axes.y(v))
        out.append(f'<line x1="{axes.x0 - 4}" y1="{y:.2f}" x2="{axes.x1}" y2="{y:.2f}" stroke="#e4e4e4"/>'
                   f'<text x="{axes.x0 - 7}" y="{y + 4:.2f}" text-anchor="end">{v:g}</text>')
    out.append(f'<text x="{axes.x1}" y="{axes.y0 + 30}" text-anchor="end">time (s)</text>'
               f'<text x="12" y="{(axes.y0 + axes.y1) / 2:.0f}" text-anchor="middle" '
               f'transform="rotate(-90 12 {(axes.y0 + axes.y1) / 2:.0f})">{escape(unit_label)}</text>')
    return out


def timeline(tl: Timeline) -> str:
    """A measure's timeline: v(t), its peak window shaded, the IARV level and the window average."""
    m = tl.measure
    assert m.window is not None
    axes = _Axes(tl.span, tl.top)
    w0, w1 = m.window
    xa, xb = float(axes.x(w0)), float(axes.x(w1))
    parts = [f'<svg class="timeline" xmlns="http://www.w3.org/2000/svg" viewBox="0 0 {WIDTH} {HEIGHT}" '
             f'width="{WIDTH}" height="{HEIGHT}" data-measure="{m.id}" data-t-min="{axes.t0!r}" '
             f'data-t-max="{axes.t1!r}" data-x-min="{axes.x0}" data-x-max="{axes.x1}" '
             f'role="img" aria-label="{m.id} over time">']
    parts += _axes_lines(axes, QUANTITY_LABEL.get(m.unit, m.unit))
    parts.append(f'<rect class="peak-window" x="{xa:.3f}" y="{axes.y1}" width="{max(xb - xa, 1.0):.3f}" '
                 f'height="{axes.y0 - axes.y1}" fill="#f5b041" fill-opacity="0.45" '
                 f'data-t0="{w0!r}" data-t1="{w1!r}"><title>peak window {w0:.4f}-{w1:.4f} s</title></rect>')
    if tl.base_signal is not None and tl.base_time is not None:
        parts.append(_polyline(axes, tl.base_time, tl.base_signal, "base-signal", "#9a9a9a"))
    parts.append(_polyline(axes, tl.time, tl.signal, "signal", "#1f4e9c"))
    y_level, y_avg = float(axes.y(tl.level)), float(axes.y(tl.average))
    parts.append(f'<line class="iarv-level" x1="{axes.x0}" y1="{y_level:.2f}" x2="{axes.x1}" y2="{y_level:.2f}" '
                 f'stroke="#c0392b" stroke-dasharray="6 4" stroke-width="1.4" data-value="{tl.level!r}">'
                 f'<title>IARV level {tl.level:.4g}</title></line>'
                 f'<text x="{axes.x1 - 4}" y="{y_level - 4:.2f}" text-anchor="end" fill="#c0392b">'
                 f'IARV {tl.level:.4g}</text>')
    parts.append(f'<line class="window-average" x1="{xa - 10:.2f}" y1="{y_avg:.2f}" x2="{xb + 10:.2f}" '
                 f'y2="{y_avg:.2f}" stroke="#117a65" stroke-width="2.4" data-value="{tl.average!r}">'
                 f'<title>window average {tl.average:.4g}</title></line>'
                 + _average_label(axes, xa, xb, y_avg, tl.average))
    parts.append("</svg>")
    return "".join(parts)


def _average_label(axes: _Axes, xa: float, xb: float, y: float, average: float) -> str:
    """The window average's label beside the window, on the side with room for it."""
    if xb + 80 < axes.x1:
        return f'<text x="{xb + 14:.2f}" y="{y + 4:.2f}" fill="#117a65">avg {average:.4g}</text>'
    return f'<text x="{xa - 14:.2f}" y="{y + 4:.2f}" text-anchor="end" fill="#117a65">avg {average:.4g}</text>'


def distribution(measure: str, values: Sequence[tuple[str, float]], width: int = 360, height: int = 64) -> str:
    """One measure over a batch: a dot per log on a 0..max axis, with the IARV (1) marked."""
    top = max([1.0, *(v for _, v in values)]) * 1.05
    left, right = 8, width - 8

    def x(v: float) -> float:
        return left + v / top * (right - left)

    parts = [f'<svg class="distribution" xmlns="http://www.w3.org/2000/svg" viewBox="0 0 {width} {height}" '
             f'width="{width}" height="{height}" data-measure="{measure}" data-count="{len(values)}">',
             f'<line x1="{left}" y1="{height - 20}" x2="{right}" y2="{height - 20}" stroke="#444"/>',
             f'<line x1="{x(1.0):.2f}" y1="6" x2="{x(1.0):.2f}" y2="{height - 16}" stroke="#c0392b" '
             f'stroke-dasharray="4 3"/><text x="{x(1.0):.2f}" y="{height - 4}" text-anchor="middle" '
             f'fill="#c0392b">1</text>',
             f'<text x="{left}" y="{height - 4}">0</text>',
             f'<text x="{right}" y="{height - 4}" text-anchor="end">{top:.3g}</text>' if top > 1.3 else ""]
    for k, (name, v) in enumerate(values):
        y = height - 28 - (k % 5) * 5  # a little jitter so that equal values stay visible
        parts.append(f'<circle class="dot" cx="{x(v):.2f}" cy="{y}" r="3.2" fill="{score_colour(v)}" '
                     f'stroke="#333" stroke-width="0.5"><title>{escape(name)}: {v:.3f}</title></circle>')
    parts.append("</svg>")
    return "".join(parts)
