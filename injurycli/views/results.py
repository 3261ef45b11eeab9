"""Scored results from a log or from a saved ``-f json`` / ``-f ndjson`` output.

A saved result is recognised by content: its first non-blank character is ``{``
or ``[`` (no HDF5 or CSV log starts so). Each record is checked for the fields
of SPEC §8 that the views read, so that a wrong file is one clear line.
"""

from __future__ import annotations

import json
import os
from pathlib import Path
from typing import Any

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
        Not JSON, or a record without the fields of SPEC §8, naming the file and the record.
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


def load_records(source: str | os.PathLike[str], *, schema: str | None = None, aggregate: str = "mean",
                 hic: str | None = None, allow_coarse: bool = False) -> list[Record]:
    """The scored records of ``source``: a saved result file's, or a log's once scored."""
    if is_saved_result(source):
        return read_results(source)
    from injurycli.api import score_file

    return [score_file(source, schema=schema, aggregate=aggregate, hic=hic,
                       allow_coarse=allow_coarse).to_dict()]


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
