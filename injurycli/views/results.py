"""Scored results from a log, a saved ``-f json`` / ``-f ndjson`` output or a CSV of scores.

A saved result is recognised by content: its first non-blank character is ``{``
or ``[`` (no HDF5 or CSV log starts so). Each record is checked for the fields
of docs/model.md §8 that the views read, so that a wrong file is one clear line.
"""

from __future__ import annotations

import csv
import json
import math
import os
from pathlib import Path
from typing import Any

from injurycli.core.aggregate import AGGREGATES, aggregates, regions
from injurycli.core import catalogue
from injurycli.core.criteria import default_criteria
from injurycli.core.errors import LogError
from injurycli.files.readers import display_name

Record = dict[str, Any]


def is_saved_result(source: str | os.PathLike[str]) -> bool:
    """Whether ``source`` is a file of saved JSON or NDJSON results (not a log)."""
    try:
        with Path(source).open("rb") as fh:
            head = fh.read(4096).lstrip()
    except OSError:
        return False
    return head[:1] in (b"{", b"[")


def read_results(source: str | os.PathLike[str]) -> list[Record]:
    """The records of a saved ``-f json`` (an object or an array) or ``-f ndjson`` output.

    Raises
    ------
    LogError
        Not JSON, or a record without the fields of docs/model.md §8, naming the file and the record.
    """
    name = display_name(source)
    text = Path(source).read_text(encoding="utf-8", errors="replace")
    try:
        payload: Any = json.loads(text)
    except json.JSONDecodeError:
        payload = [_ndjson_line(line, k, name) for k, line in enumerate(text.splitlines(), 1)
                   if line.strip()]
    records = payload if isinstance(payload, list) else [payload]
    if not records:
        raise LogError("holds no result", file=name)
    for k, record in enumerate(records):
        _check_record(record, name, k)
    return records


def load_records(source: str | os.PathLike[str], **scoring: Any) -> list[Record]:
    """The scored records of ``source``: a saved result file's or a score table's, or a log's once
    scored with ``scoring``, keywords of :func:`injurycli.api.score_file` (schema, aggregate, hic...)."""
    if is_saved_result(source):
        return read_results(source)
    if is_score_table(source):
        return read_score_table(source)
    from injurycli.api import score_file

    return [score_file(source, **scoring).to_dict()]


def _ndjson_line(line: str, number: int, name: str) -> Any:
    try:
        return json.loads(line)
    except json.JSONDecodeError as exc:
        raise LogError(f"line {number}: neither JSON nor NDJSON results ({exc.msg})", file=name) from None


def _check_record(record: Any, name: str, k: int) -> None:
    where = f"result {k}"
    if not isinstance(record, dict) or not isinstance(record.get("file"), str):
        raise LogError(f"{where}: expected an object with a 'file' (a saved -f json result)", file=name)
    if "error" in record:
        return
    for key in ("measures", "regions", "aggregates", "aggregate"):
        if not isinstance(record.get(key), dict):
            raise LogError(f"{where} ({record['file']}): no '{key}' object", file=name)
    for mid, m in record["measures"].items():
        if not isinstance(m, dict) or not _number_or_null(m.get("value")):
            raise LogError(f"{where} ({record['file']}): measures.{mid}.value must be a number or null",
                           file=name)
    for section in ("regions", "aggregates"):
        for key, value in record[section].items():
            if not _number_or_null(value):
                raise LogError(f"{where} ({record['file']}): {section}.{key} must be a number or null",
                               file=name)


def _number_or_null(value: Any) -> bool:
    return value is None or (isinstance(value, (int, float)) and not isinstance(value, bool))


def is_score_table(source: str | os.PathLike[str]) -> bool:
    """Whether ``source`` is a CSV of scores (a column per measure id, no ``time`` column):
    the ``-f csv`` output, or the fall study's ``trials.csv``."""
    header = _csv_header(source)
    return header is not None and "time" not in header and bool(set(header) & set(catalogue.ids()))


def read_score_table(source: str | os.PathLike[str]) -> list[Record]:
    """The records of a CSV of scores, one per row.

    A row's name is its ``file`` column, else its first column (``trial 3``); the
    measures are its measure-id columns (an empty cell is not available); regions
    and aggregates are computed from them as for a log (docs/model.md §5). The other
    columns (a fall's height, say) are kept as the record's ``parameters``.

    Raises
    ------
    LogError
        A cell of a measure column that is not a number, naming the row and column.
    """
    name = display_name(source)
    with Path(source).open(newline="", encoding="utf-8") as fh:
        rows = list(csv.reader(line for line in fh if not line.startswith("#")))
    header, body = rows[0], [r for r in rows[1:] if r]
    region_of = {c.id: c.region for c in default_criteria()}
    records = []
    for k, row in enumerate(body, 2):
        cells = dict(zip(header, row))
        if cells.get("error"):
            records.append({"file": cells.get("file", f"row {k}"), "error": cells["error"]})
            continue
        values = {mid: _cell_number(cells[mid], name, k, mid) for mid in catalogue.ids() if mid in cells}
        present = {mid: v for mid, v in values.items() if v is not None}
        label = cells["file"] if "file" in cells else f"{header[0]} {row[0]}"
        method = cells.get("method") or "mean"
        aggs = aggregates(present.values())
        records.append({
            "file": label, "schema": cells.get("schema") or None,
            "aggregate": {"method": method, "value": aggs.get(method)}, "aggregates": aggs,
            "regions": regions(present, region_of, catalogue.regions()),
            "measures": {mid: {"value": v, "region": region_of[mid], "available": v is not None,
                               **({} if v is not None else {"reason": "not in the table"})}
                         for mid, v in values.items()},
            "warnings": [w for w in cells.get("warnings", "").split("; ") if w],
            "parameters": {h: cells[h] for h in header if h not in _SCORE_COLUMNS and h != header[0]},
        })
    return records


_SCORE_COLUMNS = {"file", "schema", "method", "value", "warnings", "error", "D_AVG", *AGGREGATES,
                  *catalogue.regions(), *catalogue.ids()}


def _csv_header(source: str | os.PathLike[str]) -> list[str] | None:
    try:
        with Path(source).open("rb") as fh:
            head = fh.read(65536)
    except OSError:
        return None
    if head[:2] == b"\x1f\x8b" or b"\0" in head:
        return None
    for line in head.decode("utf-8", errors="replace").splitlines():
        if line.strip() and not line.startswith("#"):
            return next(csv.reader([line]))
    return None


def _cell_number(text: str, name: str, row: int, column: str) -> float | None:
    if text.strip() == "":
        return None
    try:
        value = float(text)
    except ValueError:
        value = math.nan
    if not math.isfinite(value):
        raise LogError(f"row {row}, column {column}: expected a number, found {text!r}", file=name)
    return value
