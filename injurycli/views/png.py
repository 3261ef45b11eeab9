"""The report's figures as PNG files (matplotlib, the ``plot`` extra): for papers and issue comments.

The same figures as the HTML report's, from the same content
(:mod:`injurycli.views.figures`): a body map per log and a timeline per available
measure whose signal is known.
"""

from __future__ import annotations

import re
from pathlib import Path
from typing import Any, Sequence

from injurycli.core.errors import InjuryError, MissingDependencyError
from injurycli.views.figures import (BODY, BODY_SIZE, QUANTITY_LABEL, Timeline, batch_values, score_colour,
                                     timeline)
from injurycli.views.report import Entry

DPI = 100
PIXELS = 800
"""Pixel columns a timeline's signal is decimated to (about the plot's width at :data:`DPI`)."""


def _pyplot() -> Any:
    try:
        import matplotlib
    except ImportError:
        raise MissingDependencyError("matplotlib", "plot", "--png") from None
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def stem(name: str) -> str:
    """A file-name stem for a log's figures: its base name without extensions, safe characters only.

    Examples
    --------
    >>> stem("runs/fall 03.csv.gz"), stem("trial 4")
    ('fall_03', 'trial_4')
    """
    base = name.replace("\\", "/").rsplit("/", 1)[-1]
    base = re.sub(r"(\.(h5|hdf5|csv|json|ndjson|gz))+$", "", base, flags=re.I)
    return re.sub(r"[^A-Za-z0-9_.-]+", "_", base).strip("_") or "log"


def write_figures(entries: Sequence[Entry], out: Path) -> list[Path]:
    """Write ``STEM-body.png`` and ``STEM-MEASURE.png`` per scored entry into ``out``.

    Returns
    -------
    list of Path
        The files written.

    Raises
    ------
    MissingDependencyError
        matplotlib is not installed.
    InjuryError
        ``out`` cannot be created.
    """
    plt = _pyplot()
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise InjuryError(f"cannot create the directory: {exc.strerror or exc}", file=str(out)) from None
    written: list[Path] = []
    seen: dict[str, int] = {}
    for entry in entries:
        if not entry.ok:
            continue
        name = stem(entry.name)
        seen[name] = seen.get(name, 0) + 1
        if seen[name] > 1:
            name = f"{name}-{seen[name]}"
        written.append(_save(plt, body_figure(plt, entry.record["regions"]), out / f"{name}-body.png"))
        report = entry.report
        if report is None or report.time is None:
            continue
        for mid, m in report.measures.items():
            if m.available and m.signal is not None:
                fig = timeline_figure(plt, timeline(m, report.time, PIXELS))
                written.append(_save(plt, fig, out / f"{name}-{mid}.png"))
    if len(entries) > 1:
        written.append(_save(plt, distributions_figure(plt, [e.record for e in entries]),
                             out / "distributions.png"))
    return written


def _save(plt: Any, fig: Any, path: Path) -> Path:
    fig.savefig(path, dpi=DPI)
    plt.close(fig)
    return path


def body_figure(plt: Any, regions: dict[str, float | None]) -> Any:
    """The body map: each region filled by the colour of its score (grey: not available)."""
    from matplotlib.patches import Ellipse, FancyBboxPatch

    w, h = BODY_SIZE
    fig, ax = plt.subplots(figsize=(2.6, 4.6))
    for s in BODY:
        colour = score_colour(regions.get(s.region))
        if s.round is None:
            patch = Ellipse((s.x + s.width / 2, s.y + s.height / 2), s.width, s.height)
        else:
            patch = FancyBboxPatch((s.x, s.y), s.width, s.height, boxstyle=f"round,pad=0,rounding_size={s.round}")
        patch.set(facecolor=colour, edgecolor="#333", linewidth=1.0)
        ax.add_patch(patch)
    ax.set_xlim(0, w)
    ax.set_ylim(h, 0)
    ax.set_aspect("equal")
    ax.axis("off")
    fig.tight_layout()
    return fig


def timeline_figure(plt: Any, tl: Timeline) -> Any:
    """A measure's timeline: v(t), its peak window shaded, the IARV level and the window average."""
    m = tl.measure
    assert m.window is not None and m.value is not None
    fig, ax = plt.subplots(figsize=(8, 2.4))
    ax.axvspan(*m.window, color="#f5b041", alpha=0.45, label="peak window")
    if tl.base_time is not None and tl.base_signal is not None:
        ax.plot(tl.base_time, tl.base_signal, color="#9a9a9a", linewidth=1.0, label="base run")
    ax.plot(tl.time, tl.signal, color="#1f4e9c", linewidth=1.1, label=m.id)
    ax.axhline(tl.level, color="#c0392b", linestyle="--", linewidth=1.2, label=f"IARV level {tl.level:.4g}")
    ax.hlines(tl.average, *m.window, color="#117a65", linewidth=2.4, label=f"window average {tl.average:.4g}")
    ax.set_xlim(*tl.span)
    ax.set_ylim(0, tl.top)
    ax.set_xlabel("time (s)")
    ax.set_ylabel(QUANTITY_LABEL.get(m.unit, m.unit))
    ax.set_title(f"{m.id} ({m.region}): {m.value:.3f}", fontsize=10, loc="left")
    ax.legend(fontsize=7, loc="upper right", frameon=False)
    fig.tight_layout()
    return fig


def distributions_figure(plt: Any, records: Sequence[dict]) -> Any:
    """Each measure over a batch: a dot per log coloured by its score, the IARV (1) dashed."""
    values = batch_values(records)
    fig, ax = plt.subplots(figsize=(8, 0.32 * len(values) + 1.0))
    for row, (mid, points) in enumerate(values.items()):
        xs = [v for _, v in points]
        ax.scatter(xs, [row] * len(xs), s=16, c=[score_colour(v) for v in xs], edgecolors="#333",
                   linewidths=0.4, zorder=3)
    ax.axvline(1.0, color="#c0392b", linestyle="--", linewidth=1.0)
    ax.set_yticks(range(len(values)), list(values))
    ax.invert_yaxis()
    ax.set_xlim(left=0)
    ax.set_xlabel("score (1 is the IARV)")
    ax.set_title(f"{len(records)} logs", fontsize=10, loc="left")
    fig.tight_layout()
    return fig
