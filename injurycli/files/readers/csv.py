"""CSV logs (docs/model.md §7): one header row, one row per sample, parsed with the stdlib csv module.

A vector channel is the columns ``<path>.x``, ``<path>.y``, ``<path>.z`` (and
``.w`` for quaternions). Optional lines before the header of the form
``# path: value`` carry what HDF5 keeps in attributes: ``# schema: canonical``
for the root, ``# bodies/upper_leg_l/mass: 7.2`` for a body group (values are
read as YAML scalars or flow lists).

Exports in other dialects are read too: the delimiter is the one of ``,``, ``;`` and tab
that the header row uses most (with ``;`` or tab, a decimal comma ``9,81`` is read as
``9.81``), and a row of units right under the header (no cell a number: ``s;g;g;g`` or
``[s]``) is kept as each column's ``unit`` attribute, which the schema's units are then
checked against.
"""

from __future__ import annotations

import csv

import numpy as np

from injurycli.core.errors import LogError
from injurycli.files.readers import LogData, Reader
from injurycli.files.yamlio import load_yaml


def read_csv_bytes(data: bytes, name: str) -> LogData:
    """Parse CSV log bytes into a :class:`LogData` of float columns.

    Examples
    --------
    >>> log = read_csv_bytes(b"# schema: canonical\\ntime,a.x\\n0,1\\n0.1,2\\n", "x.csv")
    >>> log.arrays["a.x"].tolist(), log.attr("", "schema")
    ([1.0, 2.0], 'canonical')
    """
    if b"\x00" in data[:4096]:
        raise LogError("not an HDF5 or CSV file (binary content)", file=name)
    try:
        text = data.decode("utf-8-sig")
    except UnicodeDecodeError:
        raise LogError("not an HDF5 or CSV file (not UTF-8 text)", file=name) from None
    lines = text.splitlines()
    attrs: dict[str, dict] = {"": {}}
    start = 0
    while start < len(lines) and (lines[start].startswith("#") or not lines[start].strip()):
        _comment_attr(lines[start], attrs)
        start += 1
    body = lines[start:]
    if not body:
        raise LogError("empty file (no header row)", file=name)
    delimiter = max(DELIMITERS, key=body[0].count)
    rows = [r for r in csv.reader(body, delimiter=delimiter) if r]
    header = [h.strip() for h in rows[0]]
    if len(header) < 2:
        raise LogError("not an HDF5 or CSV log (the first row has no comma-, semicolon- or tab-separated "
                       "columns)", file=name)
    dupes = sorted({h for h in header if header.count(h) > 1})
    if dupes:
        raise LogError("column appears more than once in the header", file=name, key=dupes[0])
    data_rows = rows[1:]
    if data_rows and len(data_rows[0]) == len(header) and not any(map(_is_number, data_rows[0])):
        for column, unit in zip(header, data_rows.pop(0)):
            attrs.setdefault(column, {})["unit"] = unit.strip().strip("[]()").strip()
    if not data_rows:
        raise LogError("no samples (a header but no rows)", file=name)
    widths = np.fromiter(map(len, data_rows), dtype=int, count=len(data_rows))
    bad = np.flatnonzero(widths != len(header))
    if bad.size:
        i = int(bad[0])
        if i == len(data_rows) - 1 and widths[i] < len(header):
            raise LogError(f"truncated: the last row (sample {i}) has {widths[i]} of {len(header)} fields",
                           file=name)
        raise LogError(f"row {i + 2} of the table (sample {i}) has {widths[i]} fields, "
                       f"the header has {len(header)}", file=name)
    table = np.char.strip(np.array(data_rows, dtype=str))
    if delimiter != ",":
        table = np.char.replace(table, ",", ".")  # a decimal comma
    log = LogData(file=name, format="csv", attrs=attrs)
    for j, column in enumerate(header):
        log.arrays[column] = _floats(table[:, j], column, name)
    return log


DELIMITERS = (",", ";", "\t")
"""The delimiters a CSV log may use; the header row's most frequent wins (ties: comma)."""


def _is_number(cell: str) -> bool:
    try:
        float(cell.replace(",", "."))
    except ValueError:
        return False
    return True


def _floats(cells: np.ndarray, column: str, name: str) -> np.ndarray:
    try:
        return cells.astype(float)
    except ValueError:
        pass
    # Only on the error path: find the first cell that is not a number.
    for i, cell in enumerate(cells.tolist()):
        try:
            float(cell)
        except ValueError:
            found = "an empty cell" if cell == "" else repr(cell)
            raise LogError(f"not a number at sample {i}: {found}", file=name, key=column) from None
    raise AssertionError("unreachable")  # pragma: no cover


def _comment_attr(line: str, attrs: dict[str, dict]) -> None:
    import yaml  # for its error type

    content = line.lstrip("#").strip()
    key, sep, raw = content.partition(":")
    key = key.strip()
    if not sep or not key or " " in key:
        return  # a plain comment
    try:
        value = load_yaml(raw.strip()) if raw.strip() else ""
    except yaml.YAMLError:
        value = raw.strip()
    group, _, attr = key.strip("/").rpartition("/")
    attrs.setdefault(group, {})[attr] = value


READER = Reader(name="csv", read_bytes=read_csv_bytes)
