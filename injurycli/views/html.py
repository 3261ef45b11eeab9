"""The HTML report: one self-contained page (inline SVG, CSS and script; nothing fetched).

For one log: the body map, the measures, one timeline per available measure,
the aggregates, the provenance and every warning and note. For several: a
sortable summary table and each measure's distribution over the batch, then one
section per log, linked from its row.
"""

from __future__ import annotations

from html import escape
from typing import Any, Mapping, Sequence

import numpy as np

from injurycli import __version__
from injurycli.core.aggregate import AGGREGATES
from injurycli.core import catalogue
from injurycli.views import svg
from injurycli.views.figures import batch_values, score_colour, timeline
from injurycli.views.report import Entry

PIXELS = svg.WIDTH - svg.MARGIN[0] - svg.MARGIN[1]
"""Pixel columns of a timeline's plot area: the signal is decimated to this many."""

STYLE = """
body{font:14px/1.45 system-ui,-apple-system,"Segoe UI",Roboto,sans-serif;color:#222;margin:24px auto;
max-width:1100px;padding:0 16px}
h1{font-size:22px;margin:0 0 4px}h2{font-size:18px;margin:28px 0 8px;border-bottom:1px solid #ddd}
h3{font-size:15px;margin:18px 0 4px}
table{border-collapse:collapse;margin:6px 0}td,th{padding:2px 10px;text-align:right;border-bottom:1px solid #eee}
th{background:#f4f4f4;white-space:nowrap}td.text,th.text{text-align:left}td:first-child,th:first-child{text-align:left}td.text{text-align:left}
.over{color:#b03a2e;font-weight:600}.na{color:#999}
.overview{display:flex;gap:28px;align-items:flex-start;flex-wrap:wrap}
.legend span{display:inline-block;width:14px;height:10px;margin:0 4px 0 10px;border:1px solid #555}
figure{margin:10px 0 18px}figcaption{font-size:13px;color:#333}
svg text{font:11px system-ui,sans-serif;fill:#333}
table.sortable th{cursor:pointer}table.sortable th:after{content:" \\2195";color:#aaa}
ul.warnings li{color:#7d5a00}.error{color:#b03a2e}
"""

SCRIPT = """
document.querySelectorAll('table.sortable').forEach(function (table) {
  table.querySelectorAll('th').forEach(function (th, col) {
    th.addEventListener('click', function () {
      var body = table.tBodies[0], rows = Array.prototype.slice.call(body.rows);
      var asc = th.getAttribute('data-order') !== 'asc';
      th.setAttribute('data-order', asc ? 'asc' : 'desc');
      function key(row) {
        var cell = row.cells[col], v = cell.getAttribute('data-sort');
        return v === null ? cell.textContent : (v === '' ? -Infinity : parseFloat(v));
      }
      rows.sort(function (a, b) {
        var x = key(a), y = key(b);
        var c = (typeof x === 'number' && typeof y === 'number') ? x - y : String(x).localeCompare(String(y));
        return asc ? c : -c;
      });
      rows.forEach(function (r) { body.appendChild(r); });
    });
  });
});
"""


def _num(value: float | None, digits: int = 3) -> str:
    if value is None:
        return '<span class="na">n/a</span>'
    cls = ' class="over"' if value >= 1 else ""
    return f"<span{cls}>{value:.{digits}f}</span>"


def _cell(value: float | None) -> str:
    return f'<td data-sort="{"" if value is None else repr(value)}">{_num(value)}</td>'


def _page(title: str, body: str) -> str:
    return (f'<!DOCTYPE html>\n<html lang="en"><head><meta charset="utf-8">'
            f'<meta name="viewport" content="width=device-width, initial-scale=1">'
            f"<title>{escape(title)}</title><style>{STYLE}</style></head><body>\n{body}\n"
            f"<script>{SCRIPT}</script></body></html>\n")


def report_page(entries: Sequence[Entry]) -> str:
    """The whole report of one or several entries, as HTML text."""
    if len(entries) == 1:
        e = entries[0]
        return _page(f"injury-score report: {e.name}",
                     f"<h1>{escape(e.name)}</h1>{_byline()}" + section(e, heading=False))
    body = [f"<h1>{len(entries)} logs</h1>{_byline()}", summary_table(entries), distributions(entries)]
    body += [section(e, anchor=f"log-{k}") for k, e in enumerate(entries, 1)]
    return _page(f"injury-score report: {len(entries)} logs", "\n".join(body))


def _byline() -> str:
    return f'<p class="na">injury-score {escape(__version__)} report; 1 is the IARV of a measure.</p>'


def section(entry: Entry, *, anchor: str | None = None, heading: bool = True) -> str:
    """One log: overview (body map, measures, regions, aggregates), timelines, provenance, warnings."""
    rec = entry.record
    out = [f'<section class="log" id="{anchor or "log"}" data-file="{escape(entry.name)}">']
    if heading:
        out.append(f"<h2>{escape(entry.name)}</h2>")
    if not entry.ok:
        out.append(f'<p class="error">not scored: {escape(str(rec["error"]))}</p></section>')
        return "\n".join(out)
    out.append('<div class="overview"><div>' + svg.body_map(rec["regions"], scale=0.9) + _legend()
               + "</div><div>" + measures_table(entry) + regions_table(rec) + aggregates_table(rec)
               + "</div></div>")
    out.append(timelines(entry))
    out.append(provenance(entry))
    out.append(warnings(rec))
    out.append("</section>")
    return "\n".join(out)


def _legend() -> str:
    stops = [(0.0, "0"), (0.5, "0.5"), (1.0, "&ge; 1"), (None, "n/a")]
    return '<div class="legend">' + "".join(
        f'<span style="background:{score_colour(v)}"></span>{label}' for v, label in stops) + "</div>"


def measures_table(entry: Entry) -> str:
    """Every measure: value, peak, unit, peak window; with a base run, its value and the change."""
    rec = entry.record
    base = entry.base.record["measures"] if entry.base is not None and entry.base.ok else None
    head = "<th>measure</th><th>region</th><th>value</th><th>peak</th><th>unit</th><th>window (s)</th>"
    if base is not None:
        head += "<th>base</th><th>change</th>"
    rows = []
    for mid, m in rec["measures"].items():
        if m.get("available"):
            window = m.get("window")
            span = f"{window[0]:.4f}&ndash;{window[1]:.4f}" if window else ""
            peak = m.get("peak")
            cells = (f'{_cell(m["value"])}<td>{"" if peak is None else f"{peak:.5g}"}</td>'
                     f'<td class="text">{escape(str(m.get("unit", "")))}</td><td class="window">{span}</td>')
        else:
            cells = (f'<td data-sort="">{_num(None)}</td>'
                     f'<td class="text na" colspan="3">{escape(str(m.get("reason", "not available")))}</td>')
        if base is not None:
            b = (base.get(mid) or {}).get("value")
            change = None if b is None or m.get("value") is None else m["value"] - b
            cells += _cell(b) + (f"<td>{change:+.3f}</td>" if change is not None else "<td></td>")
        rows.append(f'<tr data-measure="{mid}"><td>{mid}</td><td class="text">{m.get("region", "")}</td>'
                    f"{cells}</tr>")
    return f'<table class="measures"><thead><tr>{head}</tr></thead><tbody>{"".join(rows)}</tbody></table>'


def regions_table(rec: Mapping[str, Any]) -> str:
    """The regions' scores in one row."""
    heads = "".join(f"<th>{r}</th>" for r in rec["regions"])
    cells = "".join(_cell(v) for v in rec["regions"].values())
    return f'<table class="regions"><thead><tr>{heads}</tr></thead><tbody><tr>{cells}</tr></tbody></table>'


def aggregates_table(rec: Mapping[str, Any]) -> str:
    """Every aggregate, the chosen one marked."""
    method = rec["aggregate"]["method"]
    heads = "".join(f"<th>{a}{' (chosen)' if a == method else ''}</th>" for a in rec["aggregates"])
    cells = "".join(_cell(v) for v in rec["aggregates"].values())
    return f'<table class="aggregates"><thead><tr>{heads}</tr></thead><tbody><tr>{cells}</tr></tbody></table>'


def timelines(entry: Entry) -> str:
    """One figure per available measure whose signal is known (logs scored here)."""
    report = entry.report
    if report is None or report.time is None:
        return '<p class="na">No timelines: these scores come from saved results, not from a log.</p>'
    base = entry.base.report if entry.base is not None else None
    figures = ["<h3>Timelines</h3>"]
    for mid, m in report.measures.items():
        if not m.available or m.signal is None:
            continue
        overlay = None
        if base is not None and base.time is not None and base.measures[mid].signal is not None:
            overlay = (base.time, base.measures[mid].signal)
        tl = timeline(m, report.time, PIXELS, overlay)
        assert m.window is not None and m.value is not None
        caption = (f"<b>{mid}</b> ({m.region}): {_num(m.value)} &mdash; peak window "
                   f"{m.window[0]:.4f}&ndash;{m.window[1]:.4f} s, average {tl.average:.4g}, "
                   f"IARV level {tl.level:.4g} ({escape(m.unit)})")
        if not m.reduction.peak_is_level:  # a HIC: its value beside the level it stands for
            caption += f"; {escape(m.unit)} {m.peak:.4g}"
        if overlay is not None:
            caption += "; grey: base run"
        figures.append(f'<figure data-measure="{mid}">{svg.timeline(tl)}<figcaption>{caption}'
                       f"</figcaption></figure>")
    return "\n".join(figures)


def provenance(entry: Entry) -> str:
    """The file, the schema, and the engine settings the log carries as attributes."""
    rec = entry.record
    rows = [("file", entry.name), ("schema", str(rec.get("schema"))),
            ("aggregate", rec["aggregate"]["method"])]
    if entry.report is not None and entry.report.time is not None:
        t = entry.report.time
        rows.append(("samples", f"{t.size} over {t[-1] - t[0]:.6g} s"))
    rows += [(str(k), _attr_text(v)) for k, v in entry.attributes.items()]
    rows += [(str(k), str(v)) for k, v in (rec.get("parameters") or {}).items()]
    body = "".join(f'<tr><td>{escape(k)}</td><td class="text">{escape(v)}</td></tr>' for k, v in rows)
    return f'<h3>Provenance</h3><table class="provenance"><tbody>{body}</tbody></table>'


def _attr_text(value: Any) -> str:
    if isinstance(value, np.ndarray):
        return np.array2string(value, separator=", ", max_line_width=200, threshold=50)
    if isinstance(value, bytes):
        return value.decode("utf-8", errors="replace")
    return str(value)


def warnings(rec: Mapping[str, Any]) -> str:
    """Every warning of the log and every note of a measure."""
    items = [escape(w) for w in rec.get("warnings", [])]
    items += [f"{mid}: {escape(n)}" for mid, m in rec["measures"].items() for n in m.get("notes", [])]
    if not items:
        return '<h3>Warnings and notes</h3><p class="na">none</p>'
    return '<h3>Warnings and notes</h3><ul class="warnings">' + "".join(f"<li>{i}</li>" for i in items) + "</ul>"


def summary_table(entries: Sequence[Entry]) -> str:
    """One sortable row per log: its chosen aggregate, every aggregate and region; the name links
    to its section."""
    heads = ["#", "log", "value", *AGGREGATES, *catalogue.regions()]
    rows = []
    for k, e in enumerate(entries, 1):
        link = f'<td class="text"><a href="#log-{k}">{escape(e.name)}</a></td>'
        if not e.ok:
            rows.append(f'<tr><td data-sort="{k}">{k}</td>{link}<td data-sort="" colspan="{len(heads) - 2}" '
                        f'class="text error">not scored</td></tr>')
            continue
        r = e.record
        cells = _cell(r["aggregate"]["value"]) + "".join(_cell(r["aggregates"].get(a)) for a in AGGREGATES)
        cells += "".join(_cell(r["regions"].get(reg)) for reg in catalogue.regions())
        rows.append(f'<tr><td data-sort="{k}">{k}</td>{link}{cells}</tr>')
    head = "".join(f'<th{" class=text" if h == "log" else ""}>{h}</th>' for h in heads)
    return (f'<h2>Summary</h2><p class="na">Click a column to sort; a name links to its log.</p>'
            f'<table class="summary sortable"><thead><tr>{head}</tr></thead>'
            f'<tbody>{"".join(rows)}</tbody></table>')


def distributions(entries: Sequence[Entry]) -> str:
    """Each measure over the batch: a dot per log, with its mean, minimum and maximum."""
    rows = []
    for mid, values in batch_values([e.record for e in entries]).items():
        if not values:
            rows.append(f'<tr><td>{mid}</td><td class="text na" colspan="4">not available</td></tr>')
            continue
        numbers = [v for _, v in values]
        rows.append(f"<tr><td>{mid}</td><td>{svg.distribution(mid, values)}</td>{_cell(float(np.mean(numbers)))}"
                    f"{_cell(min(numbers))}{_cell(max(numbers))}</tr>")
    return ('<h2>Distributions</h2><table class="distributions"><thead><tr><th>measure</th><th>logs</th>'
            f'<th>mean</th><th>min</th><th>max</th></tr></thead><tbody>{"".join(rows)}</tbody></table>')
