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
import io
import warnings
from collections import Counter
from pathlib import Path
from typing import BinaryIO, Iterator

import numpy as np

from injurycli.core.errors import LogError
from injurycli.files.readers import LogData, Reader
from injurycli.files.yamlio import load_yaml

DELIMITERS = (",", ";", "\t")
"""The delimiters a CSV log may use; the header row's most frequent wins (ties: comma)."""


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
    return _read(io.BytesIO(data), name, rows=data.count(b"\n") + 1)


def read_csv_path(path: Path, name: str) -> LogData:
    """Read a CSV log file a block at a time, never holding its text whole (a gzipped one
    is decompressed in memory first)."""
    with path.open("rb") as fh:
        head = fh.read(4096)
        if head[:2] == GZIP_SIGNATURE:
            from injurycli.files.readers import read_bytes
            return read_bytes(path.read_bytes(), name)
        if b"\x00" in head:
            raise LogError("not an HDF5 or CSV file (binary content)", file=name)
        fh.seek(0)
        rows = sum(block.count(b"\n") for block in iter(lambda: fh.read(BLOCK), b"")) + 1
        fh.seek(0)
        return _read(fh, name, rows=rows)


BLOCK = 1 << 20
"""Bytes of samples parsed at a time (1 MiB): reading holds the float table and one block."""
GZIP_SIGNATURE = b"\x1f\x8b"


def _read(fh: BinaryIO, name: str, *, rows: int) -> LogData:
    """A log from a binary stream at its start; ``rows`` is at least its number of lines.

    The samples are parsed by numpy's C reader a block of lines at a time into one float
    table allocated once, so that reading holds about the table and one block, with no
    limit on a cell's length, in time linear in rows and columns. Only a block with an
    error is read again, line by line, to name the first bad row or cell.
    """
    if fh.read(3) != b"\xef\xbb\xbf":
        fh.seek(0)
    attrs: dict[str, dict] = {"": {}}
    header_line = _header(fh, name, attrs)
    delimiter = max(DELIMITERS, key=header_line.count)
    header = [h.strip() for h in _cells(header_line, delimiter, name, "the header row")]
    if len(header) < 2:
        raise LogError("not an HDF5 or CSV log (the first row has no comma-, semicolon- or tab-separated "
                       "columns)", file=name)
    dupes = sorted(h for h, k in Counter(header).items() if k > 1)
    if dupes:
        raise LogError("column appears more than once in the header", file=name, key=dupes[0])
    first = _unit_row(fh, header, delimiter, name, attrs)
    table = _parse(_blocks(fh, first), delimiter, header, name, rows)
    log = LogData(file=name, format="csv", attrs=attrs)
    for j, column in enumerate(header):
        log.arrays[column] = table[:, j]
    return log


def _text(line: bytes, name: str) -> str:
    try:
        return line.decode("utf-8").rstrip("\r\n")
    except UnicodeDecodeError:
        raise LogError("not an HDF5 or CSV file (not UTF-8 text)", file=name) from None


def _header(fh: BinaryIO, name: str, attrs: dict[str, dict]) -> str:
    """The header row, after the leading comment and blank lines (read into ``attrs``)."""
    for raw in iter(fh.readline, b""):
        line = _text(raw, name)
        if line.startswith("#") or not line.strip():
            _comment_attr(line, attrs)
            continue
        return line
    raise LogError("empty file (no header row)", file=name)


def _unit_row(fh: BinaryIO, header: list[str], delimiter: str, name: str, attrs: dict[str, dict]) -> bytes:
    """Read a row of units right under the header (no cell a number) into ``attrs``; the
    line read that is a sample's, else b"" (blank lines are skipped)."""
    for raw in iter(fh.readline, b""):
        if not raw.strip():
            continue
        cells = _cells(_text(raw, name), delimiter, name, "the row under the header")
        if len(cells) == len(header) and not any(map(_is_number, cells)):
            for column, unit in zip(header, cells):
                attrs.setdefault(column, {})["unit"] = unit.strip().strip("[]()").strip()
            return b""
        return raw
    return b""


def _blocks(fh: BinaryIO, first: bytes) -> Iterator[bytes]:
    """Whole lines, about :data:`BLOCK` bytes at a time, starting with ``first``."""
    rest = first
    while True:
        block = fh.read(BLOCK)
        if not block:
            if rest:
                yield rest
            return
        rest += block
        cut = rest.rfind(b"\n")
        if cut >= 0:
            yield rest[:cut + 1]
            rest = rest[cut + 1:]


def _parse(blocks: Iterator[bytes], delimiter: str, header: list[str], name: str, rows: int) -> np.ndarray:
    """The samples as an (N, width) float array, or the first problem as a LogError."""
    width = len(header)
    table = np.empty((rows, width))
    n = 0
    upcoming = next(blocks, None)
    while upcoming is not None:
        block, upcoming = upcoming, next(blocks, None)
        if delimiter != ",":
            block = block.replace(b",", b".")  # a decimal comma
        try:
            with warnings.catch_warnings():
                warnings.simplefilter("ignore", UserWarning)  # "input contained no data": blank lines
                part = np.loadtxt(io.StringIO(block.decode("utf-8")), delimiter=delimiter, dtype=float,
                                  ndmin=2, comments=None, quotechar='"')
        except (ValueError, UnicodeDecodeError):
            part = None
        if part is None or (part.size and part.shape[1] != width):
            _diagnose(block, delimiter, header, name, before=n, last=upcoming is None)
        table[n:n + part.shape[0]] = part
        n += part.shape[0]
    if n == 0:
        raise LogError("no samples (a header but no rows)", file=name)
    return table[:n]


def _cells(line: str, delimiter: str, name: str, what: str) -> list[str]:
    """One line's cells, with csv quoting; a cell of any length."""
    limit = csv.field_size_limit()
    csv.field_size_limit(max(limit, len(line) + 1))
    try:
        return next(csv.reader([line], delimiter=delimiter, strict=True), [])
    except csv.Error as exc:
        raise LogError(f"{what} cannot be read as CSV ({exc})", file=name) from None
    finally:
        csv.field_size_limit(limit)


def _diagnose(block: bytes, delimiter: str, header: list[str], name: str, *, before: int, last: bool) -> None:
    """Find the first bad row or cell of a block of lines that did not parse, and raise its
    error; ``before`` samples came before the block, ``last`` says it ends the log."""
    width = len(header)
    rows = [raw for raw in block.split(b"\n") if raw.rstrip(b"\r") != b""]
    for k, raw in enumerate(rows):
        sample = before + k
        line = _text(raw, name)
        where = f"row {sample + 2} of the table (sample {sample})"
        if line.count('"') % 2:
            raise LogError(f"{where}: a stray quote (\") in {_short(line)}", file=name)
        cells = _cells(line, delimiter, name, where)
        if len(cells) != width:
            if last and k == len(rows) - 1 and len(cells) < width:
                raise LogError(f"truncated: the last row (sample {sample}) has {len(cells)} of {width} fields",
                               file=name)
            raise LogError(f"{where} has {len(cells)} fields, the header has {width}", file=name)
        for j, cell in enumerate(cells):
            if not _is_number(cell):
                found = "an empty cell" if cell.strip() == "" else _short(cell.strip())
                raise LogError(f"not a number at sample {sample}: {found}", file=name, key=header[j])
    raise LogError("cannot be read as a table of numbers", file=name)


def _short(text: str, limit: int = 40) -> str:
    return repr(text if len(text) <= limit else text[:limit] + "...")


def _is_number(cell: str) -> bool:
    try:
        float(cell.replace(",", "."))
    except ValueError:
        return False
    return "_" not in cell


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


READER = Reader(name="csv", read_bytes=read_csv_bytes, read_path=read_csv_path)
