"""Output renderers of the CLI: table (people), json, ndjson and csv (programs).

All take plain records: a report's ``to_dict()`` (README, "A session"), a check
result's ``to_dict()``, or an error record ``{"file": ..., "error": ...}``; they
return text and print nothing. No click here.

Each ``--format`` is a :class:`Renderer` (header, record, footer, listing) in
:data:`RENDERERS`: a new output format is one class and one line there.
"""

from __future__ import annotations

import io
from functools import cache
from typing import Any, Iterable, Mapping, Sequence

from injurycli.core.aggregate import AGGREGATES
from injurycli.core import catalogue
from injurycli.core.criteria import Criterion

Record = Mapping[str, Any]

RED = "\x1b[1;31m"
RESET = "\x1b[0m"

_NAMED = {"\n": "\\n", "\r": "\\r", "\t": "\\t"}
_BIDI = frozenset("\u202a\u202b\u202c\u202d\u202e\u2066\u2067\u2068\u2069")


def escape(text: Any) -> str:
    r"""``text`` with control characters shown as escapes, for a terminal.

    Names in a log or schema (datasets, bodies, schema names) reach the table and
    stderr; an escape sequence in one could restyle or retitle the terminal, and a
    line break in one could forge a line of output. C0 and C1 controls, DEL, line
    and paragraph separators and bidirectional overrides become ``\xNN``,
    ``\n``, ``\uNNNN``.

    Examples
    --------
    >>> print(escape("head\x1b]0;owned\x07\ninjury-score: fake"))
    head\x1b]0;owned\x07\ninjury-score: fake
    >>> escape("Kopf-Schädel")
    'Kopf-Schädel'
    """
    text = str(text)
    if text.isprintable():
        return text
    return "".join(_escape_char(c) for c in text)


def _escape_char(c: str) -> str:
    import unicodedata

    if c not in _BIDI and unicodedata.category(c) not in ("Cc", "Zl", "Zp"):
        return c
    return _NAMED.get(c) or (f"\\x{ord(c):02x}" if ord(c) < 0x100 else f"\\u{ord(c):04x}")


def to_json(records: Sequence[Record], *, several: bool) -> str:
    """One JSON object, or an array of them when several logs were given.

    Examples
    --------
    >>> print(to_json([{"file": "a.h5", "error": "empty file"}], several=False))
    {
      "file": "a.h5",
      "error": "empty file"
    }
    """
    import json

    payload: Any = list(records) if several else records[0]
    return json.dumps(payload, indent=2, allow_nan=False)  # strict JSON: NaN never gets this far


def to_ndjson_line(record: Record) -> str:
    """One record as one line of JSON.

    Examples
    --------
    >>> to_ndjson_line({"file": "a.h5", "error": "empty file"})
    '{"file": "a.h5", "error": "empty file"}'
    """
    return _line_encoder().encode(record)


@cache
def _line_encoder() -> Any:
    """The encoder of :func:`to_ndjson_line`, made once (strict: NaN never gets this far)."""
    import json

    return json.JSONEncoder(separators=(", ", ": "), allow_nan=False)


def csv_header(check: bool = False, extra: Sequence[str] = ()) -> list[str]:
    """The columns of the csv format: one row per log; ``extra`` the ids of the measures
    reported beside the paper's (``--crash``), after theirs.

    Examples
    --------
    >>> csv_header()[:8]
    ['file', 'schema', 'method', 'value', 'mean', 'top3', 'quadratic', 'max']
    >>> csv_header(check=True)
    ['file', 'schema', 'ok', 'samples', 'duration', 'max_step', 'warnings', 'error']
    """
    if check:
        return ["file", "schema", "ok", "samples", "duration", "max_step", "warnings", "error"]
    return (["file", "schema", "method", "value", *AGGREGATES, "covers", "of", *catalogue.regions(),
             *catalogue.ids(), *extra]
            + ["warnings", "error"])


def _cell(value: Any) -> str:
    """A csv cell: names and messages escaped as for the terminal (a line break in a name
    would otherwise start a row of its own for line-based tools)."""
    if value is None:
        return ""
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, float):
        return repr(value)
    return escape(value)


def csv_row(record: Record, check: bool = False, extra: Sequence[str] = ()) -> list[str]:
    """One log's csv row (empty cells for what is not available); ``extra`` as for :func:`csv_header`."""
    if check:
        cells = [record.get(k) for k in ("file", "schema", "ok", "samples", "duration", "max_step")]
        if "error" in record:
            cells[2] = False
    else:
        agg = record.get("aggregate") or {}
        aggregates = record.get("aggregates") or {}
        regions = record.get("regions") or {}
        measures = record.get("measures") or {}
        cells = [record.get("file"), record.get("schema"), agg.get("method"), agg.get("value"),
                 *(aggregates.get(a) for a in AGGREGATES), agg.get("covers"), agg.get("of"),
                 *(regions.get(r) for r in catalogue.regions()),
                 *((measures.get(m) or {}).get("value") for m in (*catalogue.ids(), *extra))]
    cells += ["; ".join(record.get("warnings") or []), record.get("error")]
    return [_cell(c) for c in cells]


def to_csv_lines(rows: Iterable[Sequence[str]]) -> str:
    """Rows as CSV text (no trailing newline).

    Examples
    --------
    >>> to_csv_lines([["file", "value"], ["a, b.h5", "0.5"]])
    'file,value\\n"a, b.h5",0.5'
    """
    import csv

    out = io.StringIO()
    writer = csv.writer(out, lineterminator="\n")
    writer.writerows(rows)
    return out.getvalue().rstrip("\n")


def _num(x: float | None, digits: int = 3) -> str:
    if x is None:
        return "-"
    if abs(x) >= 1e5:
        return f"{x:.0f}"
    return f"{x:.{digits}f}"


def _peak(x: float | None, unit: str) -> str:
    if x is None:
        return "-"
    return f"{x:.1f}" if unit == "HIC" or abs(x) >= 100 else f"{x:.3f}"


def _mark(text: str, value: float | None, color: bool) -> str:
    """Mark a value at or above 1 (the IARV) with '*', and in red on a terminal."""
    if value is None or value < 1.0 - 1e-9:  # rounding noise below 1 still reaches the IARV
        return text + " "
    return f"{RED}{text}*{RESET}" if color else text + "*"


def _align(rows: list[list[str]], marks: list[list[float | None]] | None, color: bool,
           right: set[int]) -> list[str]:
    widths = [max(len(r[i]) for r in rows) for i in range(len(rows[0]))]
    lines = []
    for k, row in enumerate(rows):
        cells = []
        for i, text in enumerate(row):
            padded = text.rjust(widths[i]) if i in right else text.ljust(widths[i])
            if marks is not None and i == 2 and k > 0:
                padded = _mark(padded, marks[k][0], color)
            elif i == 2:
                padded += " "
            cells.append(padded)
        lines.append("  ".join(cells).rstrip())
    return lines


def table(record: Record, *, color: bool = False) -> str:
    """A report for people: every available measure with its value, physical peak
    and window, then the regions and the chosen aggregate. Values at or above 1
    are marked ``*`` (and red when ``color``).

    Examples
    --------
    >>> rec = {"file": "a.h5", "schema": "canonical",
    ...        "aggregate": {"method": "mean", "value": 1.25},
    ...        "aggregates": {"mean": 1.25, "top3": 1.25, "quadratic": 1.5625, "max": 1.25},
    ...        "regions": {"chest": 1.25},
    ...        "measures": {"D_C": {"value": 1.25, "region": "chest", "peak": 75.0, "unit": "g",
    ...                             "window": [0.1, 0.103], "available": True},
    ...                     "D_H": {"value": None, "available": False, "reason": "no segment head in schema"}}}
    >>> print(table(rec))
    a.h5  (schema canonical)
      measure  region  value     peak  unit  window (s)
      D_C      chest   1.250*  75.000  g     0.1000-0.1030
      not available: D_H (no segment head in schema)
      regions: chest 1.250*
      aggregate mean: 1.250*  (mean 1.250, top3 1.250, quadratic 1.562, max 1.250)
    """
    lines = [f"{escape(record.get('file'))}  (schema {escape(record.get('schema'))})"]
    if "error" in record and "measures" not in record:
        lines.append(f"  error: {escape(record['error'])}")
        return "\n".join(lines)
    measures: Mapping[str, Any] = record.get("measures") or {}
    rows = [["measure", "region", "value", "peak", "unit", "window (s)"]]
    marks: list[list[float | None]] = [[None]]
    notes: list[str] = []
    unavailable: list[str] = []
    for mid, m in measures.items():
        if not m.get("available"):
            if m.get("reason_code") != "disabled":
                unavailable.append(f"{mid} ({escape(m.get('reason'))})")
            continue
        window = m.get("window")
        span = f"{window[0]:.4f}-{window[1]:.4f}" if window else "-"
        rows.append([mid, m.get("region", ""), _num(m.get("value")), _peak(m.get("peak"), m.get("unit", "")),
                     m.get("unit", ""), span])
        marks.append([m.get("value")])
        notes.extend(f"{mid}: {escape(n)}" for n in m.get("notes") or [])
    if len(rows) > 1:
        lines.extend("  " + line for line in _align(rows, marks, color, right={2, 3}))
    else:
        lines.append("  no measure is available")
    if unavailable:
        lines.append("  not available: " + ", ".join(unavailable))
    lines.extend(f"  note: {n}" for n in notes)
    regions = record.get("regions") or {}
    shown = [f"{r} {_mark(_num(v), v, color).rstrip()}" for r, v in regions.items() if v is not None]
    lines.append("  regions: " + ("  ".join(shown) if shown else "none available"))
    agg = record.get("aggregate") or {}
    others = ", ".join(f"{k} {_num(v)}" for k, v in (record.get("aggregates") or {}).items())
    value = agg.get("value")
    over = f"; over {agg['covers']} of {agg['of']} measures" if "covers" in agg else ""
    lines.append(f"  aggregate {agg.get('method')}: {_mark(_num(value), value, color).rstrip()}  ({others}{over})")
    lines.extend(assessment_lines(record))
    return "\n".join(lines)


def assessment_lines(record: Record) -> list[str]:
    """The risk and rating of a record, when it has them (``--risk``, ``--rating``).

    Examples
    --------
    >>> assessment_lines({"risk": {"curves": {"head_ais3_nhtsa": {"p": 0.1116, "level": "AIS3+"},
    ...                                       "ankle_ais2": {"p": None, "reason": "needs D_AL"}},
    ...                            "combined": {"p": 0.1116, "over": ["head_ais3_nhtsa"]}},
    ...                   "rating": {"scheme": "iihs", "items": {"head_hic15": {"rating": "good"}}}})
    ['  risk: head_ais3_nhtsa 0.112; combined 0.112 (head_ais3_nhtsa)', '  rating iihs: head_hic15 good']
    """
    out = []
    risk = record.get("risk")
    if risk:
        shown = [f"{k} {_num(c['p'])}" for k, c in risk["curves"].items() if c.get("p") is not None]
        combined = risk["combined"]
        tail = (f"; combined {_num(combined['p'])} ({', '.join(combined['over'])})"
                if combined.get("p") is not None else "")
        out.append("  risk: " + (", ".join(shown) or "no curve has its input") + tail)
    rating = record.get("rating")
    if rating:
        parts = [f"{k} {v['rating']}" if "rating" in v and v["rating"] else
                 f"{k} {v['points']:.2f}/{v['of']:g}" if "points" in v else f"{k} n/a"
                 for k, v in rating["items"].items()]
        out.append(f"  rating {rating['scheme']}: " + ", ".join(parts))
    return out


def check_table(record: Record) -> str:
    """One line for a checked log.

    Examples
    --------
    >>> check_table({"file": "a.h5", "schema": "canonical", "ok": True, "samples": 2001,
    ...              "duration": 1.0, "max_step": 0.0005})
    'a.h5: ok (schema canonical, 2001 samples over 1 s, longest step 0.0005 s)'
    """
    if "error" in record:
        return f"{escape(record['file'])}: error: {escape(record['error'])}"
    return (f"{escape(record['file'])}: ok (schema {escape(record['schema'])}, {record['samples']} samples over "
            f"{record['duration']:.6g} s, longest step {record['max_step']:.6g} s)")


def listing(records: Sequence[Record], fmt: str, table_text: str) -> str:
    """A list of flat records (schemas, criteria) in the format ``fmt`` of :data:`RENDERERS`;
    ``table_text`` is the form for people."""
    return RENDERERS[fmt]().listing(records, table_text)


def criteria_records(table_: Iterable[Criterion]) -> list[dict[str, Any]]:
    """The criteria table as JSON-ready records."""
    return [{"id": c.id, "region": c.region, "unit": c.unit, "window": c.window, "iarv": c.iarv,
             "enabled": c.enabled, "window_estimated": c.window_estimated,
             "cfc": c.cfc, "filter": c.filter, "description": c.description, "source": c.source}
            for c in table_]


def criteria_table(table_: Iterable[Criterion]) -> str:
    """The criteria table for people, with sources; ``*`` marks windows the paper estimated,
    ``-`` a measure whose reduction uses no window (Nij, the duration curves).

    Examples
    --------
    >>> from injurycli.core.criteria import default_criteria
    >>> print(criteria_table(default_criteria()[:1]))
    id   region  unit  window (s)  iarv   CFC   source
    D_H  head    HIC   0.015       700.0  1000  Mertz, Prasad, Irwin 1997 (SAE 973318); FMVSS 208 S6.2 for the HIC15 definition
    """
    rows = [["id", "region", "unit", "window (s)", "iarv", "CFC", "source"]]
    for c in table_:
        window = f"{c.window:g}" + ("*" if c.window_estimated else "")
        if not catalogue.get(c.id).reduction.uses_window:
            window = "-"
        iarv = f"{c.iarv:g}" if c.iarv != int(c.iarv) else f"{c.iarv:.1f}"
        cfc = f"{c.filter:g} (filtered)" if c.filter is not None else "-" if c.cfc is None else f"{c.cfc:g}"
        rows.append([c.id + ("" if c.enabled else " (disabled)"), c.region, c.unit, window, iarv, cfc, c.source])
    widths = [max(len(r[i]) for r in rows) for i in range(len(rows[0]))]
    return "\n".join("  ".join(cell.ljust(widths[i]) for i, cell in enumerate(r)).rstrip() for r in rows)


def schemas_table(schemas: Iterable[tuple[str, str, str]], width: int | None = None) -> str:
    """Bundled schemas: name, file and description.

    Parameters
    ----------
    schemas : iterable of (name, description, path)
    width : int, optional
        Cut descriptions so that each line fits in ``width`` characters (a terminal); None
        (piped) shows them whole.

    Examples
    --------
    >>> rows = [("canonical", "Canonical layout", "/s/canonical.yaml"), ("x", "word " * 8, "/s/x.yaml")]
    >>> print(schemas_table(rows))
    canonical  /s/canonical.yaml  Canonical layout
    x          /s/x.yaml          word word word word word word word word
    >>> print(schemas_table(rows, width=50))
    canonical  /s/canonical.yaml  Canonical layout
    x          /s/x.yaml          word word word wo...
    """
    items = [(escape(n), escape(d), escape(p)) for n, d, p in schemas]
    name_w = max((len(n) for n, _, _ in items), default=0)
    path_w = max((len(p) for _, _, p in items), default=0)
    room = None if width is None else max(width - name_w - path_w - 4, 20)
    lines = []
    for n, d, p in items:
        if room is not None and len(d) > room:
            d = d[:room - 3].rstrip() + "..."
        lines.append(f"{n.ljust(name_w)}  {p.ljust(path_w)}  {d}".rstrip())
    return "\n".join(lines)


class Renderer:
    """One output format of ``injury-score``: text before the first log, for each log, after the last.

    The command makes one renderer per run and prints what each method returns (nothing for
    None). A new output format is one subclass (or any class with these methods) and one line
    in :data:`RENDERERS`; ``--format`` offers every entry.

    Parameters
    ----------
    check : bool
        The records are ``--check`` results, not reports.
    color : bool
        Colour is wanted (a terminal, no ``NO_COLOR``).
    several : bool
        More than one log was given.
    extra : sequence of str
        The ids of the measures reported beside the paper's (``--crash``), for formats
        with a fixed set of columns.

    Attributes
    ----------
    ansi : bool
        Whether the text may carry colour codes (printed as they are when ``color``).
    """

    ansi = False

    def __init__(self, *, check: bool = False, color: bool = False, several: bool = False,
                 extra: Sequence[str] = ()) -> None:
        self.check, self.color, self.several, self.extra = check, color, several, tuple(extra)
        self.count = 0

    def header(self) -> str | None:
        """Text before the first record."""
        return None

    def record(self, record: Record) -> str | None:
        """Text for one log's record (a report, a check result or ``{"file", "error"}``)."""
        raise NotImplementedError

    def footer(self) -> str | None:
        """Text after the last record (also after an interruption)."""
        return None

    def listing(self, records: Sequence[Record], table_text: str) -> str:
        """A list of flat records (schemas, criteria); ``table_text`` is its form for people."""
        return table_text


class TableRenderer(Renderer):
    """For people: a table per report (a blank line between), one line per checked log."""

    ansi = True

    def record(self, record: Record) -> str | None:
        self.count += 1
        if "error" in record and "measures" not in record:
            return None  # for people the error is on stderr already
        if self.check:
            return check_table(record)
        return ("" if self.count == 1 else "\n") + table(record, color=self.color)


class JsonRenderer(Renderer):
    """One JSON object for one log, an array for several, printed after the last."""

    def __init__(self, **options: Any) -> None:
        super().__init__(**options)
        self.records: list[Record] = []

    def record(self, record: Record) -> None:
        self.records.append(record)

    def footer(self) -> str | None:
        if self.several:  # the array always comes, also empty after an early Ctrl-C
            return to_json(self.records, several=True)
        return to_json(self.records, several=False) if self.records else None

    def listing(self, records: Sequence[Record], table_text: str) -> str:
        return to_json(records, several=True)


class NdjsonRenderer(Renderer):
    """One JSON object per line, as each log is done."""

    def record(self, record: Record) -> str:
        return to_ndjson_line(record)

    def listing(self, records: Sequence[Record], table_text: str) -> str:
        return "\n".join(to_ndjson_line(r) for r in records)


class CsvRenderer(Renderer):
    """A header row, then one row per log (see :func:`csv_header`)."""

    def header(self) -> str:
        return to_csv_lines([csv_header(self.check, self.extra)])

    def record(self, record: Record) -> str:
        return to_csv_lines([csv_row(record, self.check, self.extra)])

    def listing(self, records: Sequence[Record], table_text: str) -> str:
        keys = list(records[0]) if records else []
        return to_csv_lines([keys, *([_cell(r[k]) for k in keys] for r in records)])


RENDERERS: dict[str, type[Renderer]] = {
    "table": TableRenderer,
    "json": JsonRenderer,
    "ndjson": NdjsonRenderer,
    "csv": CsvRenderer,
}
"""The output formats of ``--format``, by name; the first is the default."""
