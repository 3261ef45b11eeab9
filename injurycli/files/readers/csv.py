"""CSV logs (docs/model.md §7): one header row, one row per sample.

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

How it is read (docs/extending.md, "CSV"): the samples are cut into blocks of whole lines
of about :data:`BLOCK` bytes, counted once, and each block is parsed by numpy's C reader
straight into one float64 array per channel (a vector channel's columns side by side, an
(N, k) array the scoring takes as it is), so that reading holds the channels and a block
or two, whatever a cell's length, in time linear in rows and columns. A large file's
blocks are parsed by as many processes as there are cores, into shared memory. Only a
block with an error is read again, line by line, to name the first bad row or cell. The
same blocks stream a log too long for memory (:class:`CsvSource`).

With the ``csv`` extra (pyarrow) installed, the blocks of a log of :data:`ARROW_BYTES` or
more are parsed by pyarrow's CSV reader instead, by as many threads as there are cores.
Its numbers are taken only when they are certainly numpy's: every cell of the block
parsed as a float64 (correctly rounded, as numpy's reader is), no quotes (pyarrow is not
told of any), no null, every value finite, one row per sample line. Anything else (a
quoted cell, a cell pyarrow refuses, ``nan``) sends the block to numpy's reader as
without the extra, so the numbers and the errors are the same either way
(``tests/test_csv_arrow.py``).
"""

from __future__ import annotations

import csv
import gzip
import io
import mmap
import os
import threading
import warnings
import zlib
from collections import Counter, deque
from dataclasses import dataclass
from typing import Any, BinaryIO, Callable, Iterator, Sequence

import numpy as np

from injurycli.core.errors import LogError
from injurycli.files.readers import LogData, Reader, csv_fast
from injurycli.files.yamlio import load_yaml

DELIMITERS = (",", ";", "\t")
"""The delimiters a CSV log may use; the header row's most frequent wins (ties: comma)."""
BLOCK = 1 << 20
"""Bytes of samples parsed at a time (1 MiB)."""
PARALLEL_BYTES = 16 << 20
"""Samples of at least this many bytes are parsed by several processes (where there are
cores, ``os.fork`` and no other thread), or threads where pyarrow parses them."""
ARROW_BYTES = 4 << 20
"""Samples of at least this many bytes are parsed by pyarrow where it is installed (a
smaller log is parsed sooner than pyarrow is imported)."""
FAST_BYTES = 4 << 20
"""Samples of at least this many bytes (and numbers enough for numba to be worth loading:
:func:`injurycli.core.jit.worth`) are parsed by the compiled parser where the ``fast`` extra
is installed (:mod:`injurycli.files.readers.csv_fast`)."""
GZIP_SIGNATURE = b"\x1f\x8b"
VECTOR_SUFFIXES = ("x", "y", "z", "w")
_GZIP_ERRORS = (EOFError, OSError, zlib.error)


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
    return CsvSource(io.BytesIO(data), name).log()


def read_csv_path(path: str, name: str) -> LogData:
    """Read a CSV log file (or a gzipped one) a block at a time, never holding its text whole."""
    source = open_csv_source(path, name)
    if source is None:  # gzipped content of another format
        from injurycli.files.readers import read_bytes
        with open(path, "rb") as fh:
            data = fh.read()
        return read_bytes(data, name)
    with source:
        return source.log()


def open_csv_source(path: str, name: str) -> CsvSource | None:
    """A CSV log file (``.csv`` or gzipped) as a :class:`CsvSource`; None for gzipped
    content that is not CSV text (read whole by its own reader).

    Raises
    ------
    LogError
        Binary content, a bad header, a corrupt gzip stream.
    """
    fh: BinaryIO = open(path, "rb")
    try:
        head = fh.read(4096)
        if head[:2] == GZIP_SIGNATURE:
            fh.close()
            fh = _Gunzip(path, name)
            head = fh.read(4096)
            if not head or b"\x00" in head or _claimed(head):
                fh.close()
                return None
        elif b"\x00" in head:
            raise LogError("not an HDF5 or CSV file (binary content)", file=name)
        fh.seek(0)
        return CsvSource(fh, name, close=fh.close)
    except BaseException:
        fh.close()
        raise


def _claimed(head: bytes) -> bool:
    """Whether a reader that sniffs (HDF5, ISO-MME) recognises this start of a content."""
    from injurycli.files.readers import readers

    return any(r.sniff is not None and r.sniff(io.BytesIO(head), len(head)) for r in readers())


class _Gunzip(gzip.GzipFile):
    """A gzipped file whose corruption is a LogError naming it."""

    def __init__(self, path: str, name: str) -> None:
        super().__init__(path, "rb")
        self._log_name = name

    def read(self, size: int = -1) -> bytes:
        try:
            return super().read(size)
        except _GZIP_ERRORS as exc:
            raise LogError(f"truncated or corrupt gzip file ({exc})", file=self._log_name) from None


@dataclass(frozen=True)
class _Piece:
    """A block of whole lines of samples: where it starts, its length in bytes, its lines
    (at least its samples: a blank line is none)."""

    offset: int
    length: int
    lines: int


@dataclass(frozen=True)
class _Group:
    """Header columns ``[start, stop)`` stored as one (N, stop - start) array: a vector
    channel's ``<stem>.x``, ``.y``, ... side by side, or one column alone (``stem`` None)."""

    start: int
    stop: int
    stem: str | None


class CsvSource:
    """A CSV log read a block of samples at a time.

    The header, comment lines and units row are read when it is made, and the samples'
    blocks are cut and their lines counted (one pass over the text). :meth:`log` parses
    the whole log; :meth:`blocks` streams it in blocks of a given number of samples,
    holding O(that) memory; :meth:`layout` counts the samples exactly (one more pass).

    Parameters
    ----------
    fh : seekable binary file
        The log's bytes (a file, a :class:`gzip.GzipFile`, a :class:`io.BytesIO`), at 0.
    name : str
        The file, for messages.
    close : callable, optional
        Called by :meth:`close`.

    Raises
    ------
    LogError
        No header, fewer than two columns, a duplicate column, no samples.
    """

    format = "csv"

    columns_apart = False  # a block is parsed whole, every column of its rows (files/chunks.py)

    def __init__(self, fh: BinaryIO, name: str, *, close: Callable[[], None] | None = None) -> None:
        self.file, self._fh, self._closer = name, fh, close
        self.attrs: dict[str, dict[str, Any]] = {"": {}}
        if fh.read(3) != b"\xef\xbb\xbf":
            fh.seek(0)
        header_line = _header(fh, name, self.attrs)
        self.delimiter = max(DELIMITERS, key=header_line.count)
        self.header = [h.strip() for h in _cells(header_line, self.delimiter, name, "the header row")]
        if len(self.header) < 2:
            raise LogError("not an HDF5 or CSV log (the first row has no comma-, semicolon- or tab-separated "
                           "columns)", file=name)
        dupes = sorted(h for h, k in Counter(self.header).items() if k > 1)
        if dupes:
            raise LogError("column appears more than once in the header", file=name, key=dupes[0])
        self._index = {column: j for j, column in enumerate(self.header)}
        self._pieces = _count(fh, _unit_row(fh, self.header, self.delimiter, name, self.attrs))
        if not self._pieces:
            raise LogError("no samples (a header but no rows)", file=name)
        self._rows: int | None = None
        size, cells = sum(p.length for p in self._pieces), sum(p.lines for p in self._pieces) * len(self.header)
        self._fast = csv_fast.fast_parser(self.delimiter, cells) if size >= FAST_BYTES else None
        self._arrow_wanted = size >= ARROW_BYTES
        """Whether pyarrow parses what the compiled parser does not (imported only if it stops)."""
        self._arrow: _ArrowParser | None = None
        if self._fast is None:
            self._other()
        self._threads = self._arrow is not None or self._fast is not None
        """Whether blocks are parsed by threads (pyarrow and the compiled parser let go of the
        GIL) rather than forked processes."""

    def names(self) -> list[str]:
        """Every column, in header order."""
        return list(self.header)

    def layout(self, name: str) -> tuple[np.dtype, tuple[int, ...]] | None:
        """A column's dtype (float64) and shape ``(N,)``, or None if the log has no such column."""
        if name not in self._index:
            return None
        if self._rows is None:
            self._rows = sum(_samples(self._bytes(p)) for p in self._pieces)
            if self._rows == 0:
                raise LogError("no samples (a header but no rows)", file=self.file)
        return np.dtype(float), (self._rows,)

    def blocks(self, names: Sequence[str], rows: int) -> Iterator[dict[str, np.ndarray]]:
        """The named columns, ``rows`` samples at a time from sample 0 (the last block fewer).

        Raises
        ------
        LogError
            The first bad row or cell of the log, when the block holding it is parsed.
        """
        columns = [(n, self._index[n]) for n in names]
        for table in _rechunk(self._tables(), max(1, rows), sum(p.lines for p in self._pieces)):
            yield {n: table[:, j] for n, j in columns}
        if not self._rows:
            self._rows = self._seen

    def log(self) -> LogData:
        """The whole log, each vector channel one (N, k) array (:attr:`LogData.vectors`).

        Raises
        ------
        LogError
            The first bad row or cell.
        """
        groups, workers = _groups(self.header), self._workers()
        out = _out(groups, sum(p.lines for p in self._pieces), workers > 1 and not self._threads)
        arrays = [array for _, array in out.groups]
        counts, bad = self._parse_all(out, workers)
        if self._arrow is not None:
            self._arrow.release()
        if bad is not None:
            self._raise(bad, before=sum(counts[:bad]))
        n = _compact(self._pieces, counts, arrays)
        if n == 0:
            raise LogError("no samples (a header but no rows)", file=self.file)
        arrays = [a[:n] for a in arrays]
        log = LogData(file=self.file, format="csv", attrs=self.attrs)
        for group, array in zip(groups, arrays):
            for j in range(group.start, group.stop):
                log.arrays[self.header[j]] = array[:, j - group.start]
            if group.stem is not None:
                suffixes = tuple(self.header[j].rpartition(".")[2] for j in range(group.start, group.stop))
                log.vectors[group.stem] = (suffixes, array)
        return log

    def close(self) -> None:
        if self._closer is not None:
            self._closer()
            self._closer = None

    def __enter__(self) -> "CsvSource":
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    # Parsing -----------------------------------------------------------------------------

    def _bytes(self, piece: _Piece) -> bytes:
        fileno = getattr(self._fh, "fileno", None)
        if isinstance(self._fh, io.BufferedReader) and fileno is not None:
            return os.pread(fileno(), piece.length, piece.offset)
        self._fh.seek(piece.offset)
        return self._fh.read(piece.length)

    def _parsed(self, block: bytes, lines: int, fast: bool = True) -> Parsed | None:
        """A block's samples (a table or its columns: :func:`_parse`), or None if it has an
        error; by the compiled parser first where it parses the log, unless not ``fast``."""
        if fast and self._fast is not None and self._fast.on:
            return _parse(block, self.delimiter, len(self.header), lines, None, self._fast)
        return _parse(block, self.delimiter, len(self.header), lines, self._other())

    def _other(self) -> _ArrowParser | None:
        """pyarrow's parser where it parses the log (made, and pyarrow imported, when first wanted)."""
        if self._arrow_wanted:
            self._arrow, self._arrow_wanted = _arrow_parser(self.delimiter, len(self.header)), False
        return self._arrow

    def _fill(self, block: bytes, lines: int, row: int, out: _Out) -> int | None:
        """Parse a block of ``lines`` lines into ``out`` from sample ``row``: its samples, or
        None if it has an error (straight into ``out`` by the compiled parser where it can)."""
        fast = self._fast
        if fast is not None and fast.on:
            m = fast.fill(block, out.flat, out.base, out.stride, row, row + lines)
            if m is not None:
                return m
        parsed = self._parsed(block, lines, fast=False)
        if parsed is None:
            return None
        if fast is not None:
            fast.on = False  # plain numbers no more: the other reader's from now on
        m = _height(parsed)
        for group, array in out.groups:
            if isinstance(parsed, np.ndarray):
                array[row:row + m] = parsed[:, group.start:group.stop]
            else:
                for j in range(group.start, group.stop):
                    array[row:row + m, j - group.start] = parsed[j]
        return m

    def _tables(self) -> Iterator[Parsed]:
        self._seen = 0
        for k, parsed in enumerate(self._parsed_blocks(0, len(self._pieces), self._workers())):
            if parsed is None:
                self._raise(k, before=self._seen)
            self._seen += _height(parsed)
            yield parsed

    def _raise(self, k: int, *, before: int) -> None:
        """The error of block ``k``, after ``before`` samples."""
        _diagnose(self._bytes(self._pieces[k]), self.delimiter, self.header, self.file, before=before,
                  last=k == len(self._pieces) - 1)

    def _workers(self) -> int:
        """How many processes (or, where pyarrow parses, threads) parse the log (1: this one alone)."""
        size = sum(p.length for p in self._pieces)
        forks = hasattr(os, "fork") and not isinstance(self._fh, gzip.GzipFile) and threading.active_count() == 1
        if size < PARALLEL_BYTES or not (forks or self._threads):
            return 1
        cores = len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else os.cpu_count() or 1
        return max(1, min(cores, len(self._pieces) // 4))

    def _parse_range(self, first: int, stop: int, out: _Out, workers: int = 1) -> tuple[list[int], int | None]:
        """Parse blocks ``[first, stop)`` into ``out``, each at the row its lines start on;
        each block's samples, up to the first bad block, and that block's index (or None)."""
        starts = np.cumsum([0] + [p.lines for p in self._pieces]).tolist()
        counts: list[int] = []
        work = lambda k, block: self._fill(block, self._pieces[k].lines, starts[k], out)  # noqa: E731
        for k, m in enumerate(self._each_block(work, first, stop, workers), first):
            if m is None:
                return counts, k
            counts.append(m)
        return counts, None

    def _parsed_blocks(self, first: int, stop: int, workers: int) -> Iterator[Parsed | None]:
        """Blocks ``[first, stop)`` parsed (:meth:`_parsed`), in order (:meth:`_each_block`)."""
        return self._each_block(lambda k, block: self._parsed(block, self._pieces[k].lines), first, stop, workers)

    def _each_block(self, work: Callable[[int, bytes], Any], first: int, stop: int, workers: int) -> Iterator[Any]:
        """``work(k, block)`` for blocks ``k`` in ``[first, stop)``, in order; by ``workers``
        threads where pyarrow or the compiled parser parses them (they let go of the GIL),
        each block read here in order, a few ahead."""
        if workers == 1 or not self._threads:
            for k in range(first, stop):
                yield work(k, self._bytes(self._pieces[k]))
            return
        from concurrent.futures import ThreadPoolExecutor

        ahead: deque = deque()
        with ThreadPoolExecutor(workers) as pool:
            try:
                for k in range(first, stop):
                    ahead.append(pool.submit(work, k, self._bytes(self._pieces[k])))
                    if len(ahead) > 2 * workers:
                        yield ahead.popleft().result()
                while ahead:
                    yield ahead.popleft().result()
            finally:  # stopped early (an error, a stream left): what has not started is not needed
                for future in ahead:
                    future.cancel()

    def _parse_all(self, out: _Out, workers: int) -> tuple[list[int], int | None]:
        """Parse every block into ``out`` (by ``workers`` threads, or processes, this one and
        forked ones: then ``out`` is in shared memory), as :meth:`_parse_range` does all of them."""
        if workers > 1 and self._threads:
            return self._parse_range(0, len(self._pieces), out, workers)
        cuts = _split(self._pieces, workers)
        ranges = list(zip(cuts[1:-1], cuts[2:]))
        children = [_fork(lambda a=a, b=b: self._parse_range(a, b, out)) for a, b in ranges]
        try:
            counts, bad = self._parse_range(cuts[0], cuts[1], out)
        except BaseException:
            for child in children:
                child.kill()
            raise
        for child, (a, b) in zip(children, ranges):
            if bad is not None:  # an error before the worker's blocks: its work is not needed
                child.kill()
                continue
            result = child.result()
            theirs, bad = result if result is not None else self._parse_range(a, b, out)  # it died: here
            counts += theirs
        return counts, bad


def _split(pieces: list[_Piece], parts: int) -> list[int]:
    """Block indices cutting ``pieces`` into ``parts`` runs of about equal bytes."""
    total = sum(p.length for p in pieces) or 1
    cuts, done = [0], 0
    for k, piece in enumerate(pieces):
        done += piece.length
        if len(cuts) < parts and done >= total * len(cuts) / parts:
            cuts.append(k + 1)
    return cuts + [len(pieces)] if cuts[-1] != len(pieces) else cuts


class _Child:
    """A forked worker: its result (block counts and a bad block) comes back through a pipe."""

    def __init__(self, pid: int, fd: int) -> None:
        self.pid, self.fd = pid, fd

    def result(self) -> tuple[list[int], int | None] | None:
        """What the worker returned, or None if it did not finish."""
        with os.fdopen(self.fd, "rb") as pipe:
            message = pipe.read()
        _, status = os.waitpid(self.pid, 0)
        if status != 0 or not message:
            return None
        counts, _, bad = message.decode().partition("|")
        return [int(c) for c in counts.split()], None if bad == "-" else int(bad)

    def kill(self) -> None:
        import signal

        try:
            os.kill(self.pid, signal.SIGKILL)
        except ProcessLookupError:  # pragma: no cover - already gone
            pass
        os.close(self.fd)
        os.waitpid(self.pid, 0)


def _fork(work: Callable[[], tuple[list[int], int | None]]) -> _Child:
    """Run ``work`` in a forked process (sharing this one's memory copy-on-write; the
    arrays it fills are shared mappings) and return a handle to its result."""
    read_fd, write_fd = os.pipe()
    pid = os.fork()
    if pid == 0:  # pragma: no cover - the worker process (its outcome is tested through the parent)
        code = 1
        try:
            os.close(read_fd)
            counts, bad = work()
            message = " ".join(map(str, counts)) + "|" + ("-" if bad is None else str(bad))
            with os.fdopen(write_fd, "wb") as pipe:
                pipe.write(message.encode())
            code = 0
        finally:
            os._exit(code)
    os.close(write_fd)
    return _Child(pid, read_fd)


@dataclass(frozen=True)
class _Out:
    """Where a log's samples are parsed to: one flat float64 buffer holding each group's
    (lines, k) array in turn (``groups``, views of it); column ``j`` of sample ``r`` is
    ``flat[base[j] + r * stride[j]]``."""

    flat: np.ndarray
    groups: list[tuple[_Group, np.ndarray]]
    base: np.ndarray
    stride: np.ndarray


def _out(groups: list[_Group], lines: int, shared: bool) -> _Out:
    """An uninitialised :class:`_Out` for ``lines`` samples of ``groups``, in memory shared
    with forked workers if ``shared``."""
    width = groups[-1].stop
    if shared:
        flat = np.frombuffer(mmap.mmap(-1, max(1, lines * width * 8)), dtype=float, count=lines * width)
    else:
        flat = np.empty(lines * width)
    views = [(g, flat[lines * g.start:lines * g.stop].reshape(lines, g.stop - g.start)) for g in groups]
    base = np.array([lines * g.start + j for g in groups for j in range(g.stop - g.start)], dtype=np.int64)
    stride = np.array([g.stop - g.start for g in groups for _ in range(g.start, g.stop)], dtype=np.int64)
    return _Out(flat, views, base, stride)


def _groups(header: list[str]) -> list[_Group]:
    """The header's columns as runs: ``<stem>.x``, ``<stem>.y``, ... side by side (each
    suffix once) make one vector channel, any other column stands alone.

    Examples
    --------
    >>> [(g.start, g.stop, g.stem) for g in _groups(["time", "a.x", "a.y", "a.z", "b.x", "c"])]
    [(0, 1, None), (1, 4, 'a'), (4, 5, None), (5, 6, None)]
    """
    out: list[_Group] = []
    j = 0
    while j < len(header):
        stem, dot, suffix = header[j].rpartition(".")
        stop = j + 1
        if dot and stem and suffix in VECTOR_SUFFIXES:
            seen = {suffix}
            while stop < len(header):
                s, d, x = header[stop].rpartition(".")
                if not (d and s == stem and x in VECTOR_SUFFIXES and x not in seen):
                    break
                seen.add(x)
                stop += 1
        out.append(_Group(j, stop, stem if stop - j > 1 else None))
        j = stop
    return out


def _count(fh: BinaryIO, start: int) -> list[_Piece]:
    """Cut the samples from byte ``start`` into blocks of whole lines, counting each one's lines."""
    if isinstance(fh, io.BufferedReader):
        return _count_mapped(fh, start)
    fh.seek(start)
    pieces, offset, rest = [], start, b""
    while True:
        chunk = fh.read(BLOCK)
        rest += chunk
        cut = len(rest) if not chunk else rest.rfind(b"\n") + 1
        if cut > 0:
            block, rest = rest[:cut], rest[cut:]
            lines = int(np.count_nonzero(np.frombuffer(block, np.uint8) == 10)) + (not block.endswith(b"\n"))
            pieces.append(_Piece(offset, len(block), lines))
            offset += len(block)
        if not chunk:
            return pieces


def _count_mapped(fh: io.BufferedReader, start: int) -> list[_Piece]:
    """:func:`_count` for a file on disk, looked at through a read-only mapping (not copied),
    each block's pages let go once counted (so that they do not add up in resident memory)."""
    pieces, offset, done = [], start, 0
    with mmap.mmap(fh.fileno(), 0, access=mmap.ACCESS_READ) as text:
        size = len(text)
        while offset < size:
            cut = text.rfind(b"\n", offset, offset + BLOCK) + 1 if offset + BLOCK < size else size
            if cut <= 0:  # a line longer than a block
                cut = text.find(b"\n", offset + BLOCK) + 1 or size
            newlines = int(np.count_nonzero(np.frombuffer(text, np.uint8, cut - offset, offset) == 10))
            pieces.append(_Piece(offset, cut - offset, newlines + (text[cut - 1] != 10)))
            offset = cut
            counted = offset // mmap.PAGESIZE * mmap.PAGESIZE
            if counted > done and hasattr(mmap, "MADV_DONTNEED"):
                text.madvise(mmap.MADV_DONTNEED, done, counted - done)
                done = counted
    return pieces


def _samples(block: bytes) -> int:
    """How many sample lines a block of whole lines holds: lines not empty (a ``\\r``
    before the ``\\n`` is part of the line break)."""
    text = np.frombuffer(block, np.uint8)
    ends = np.flatnonzero(text == 10)
    gaps = np.diff(ends)
    if (block.startswith((b"\n", b"\r\n")) or block.endswith(b"\r") or bool(np.any(gaps == 1))
            or bool(np.any(text[ends[:-1][gaps == 2] + 1] == 13))):  # an empty or a \r line
        return sum(1 for line in block.split(b"\n") if line not in (b"", b"\r"))
    return ends.size + (not block.endswith(b"\n"))


def _compact(pieces: list[_Piece], counts: list[int], arrays: list[np.ndarray]) -> int:
    """Move each block's rows, parsed at the row its lines start on, up to follow the
    previous block's samples (blank lines are none); the number of samples."""
    line = row = 0
    for piece, m in zip(pieces, counts):
        if row != line:
            for array in arrays:
                array[row:row + m] = array[line:line + m]
        row, line = row + m, line + piece.lines
    return row


Parsed = np.ndarray | list[np.ndarray]
"""A block's samples: a (samples, width) table (numpy's reader), or its ``width`` columns
of (samples,) each (pyarrow's)."""


def _parse(block: bytes, delimiter: str, width: int, lines: int, arrow: _ArrowParser | None = None,
           fast: csv_fast.FastParser | None = None) -> Parsed | None:
    """A block's (samples, width) floats, or None if any line is not ``width`` numbers
    (``lines`` of them, some perhaps blank); by the compiled parser where ``fast`` is given
    and the block is plain numbers; else by pyarrow's parser, as its columns, where
    ``arrow`` is given and that parser is sure of them; else by numpy's."""
    if fast is not None and fast.on:
        table = fast.table(block, width, lines)
        if table is not None:
            return table
        parsed = _parse(block, delimiter, width, lines, arrow)
        if parsed is not None:
            fast.on = False  # plain numbers no more: the other readers' from now on
        return parsed
    if delimiter != ",":
        block = block.replace(b",", b".")  # a decimal comma
    if b"\r" in block and block.count(b"\r") != block.count(b"\r\n"):
        return None  # a lone carriage return: a line break numpy would see and this reader not
    if arrow is not None and arrow.on:
        columns = arrow.columns(block)
        if columns is not None and _rows_agree(columns[0].shape[0], block, lines):
            return columns
    table = _numpy_table(block, delimiter, width, lines)
    if table is not None and arrow is not None:
        arrow.on = False  # a dialect pyarrow refuses and numpy reads: numpy's reader from now on
    return table


def _rows_agree(rows: int, block: bytes, lines: int) -> bool:
    """Whether ``rows`` rows parsed from a block are one per sample line of it."""
    return rows == lines or rows == _samples(block)


def _numpy_table(block: bytes, delimiter: str, width: int, lines: int) -> np.ndarray | None:
    """A block's (samples, width) floats by numpy's reader, or None if any line is not
    ``width`` numbers (``block`` as :func:`_parse` prepared it)."""
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", UserWarning)  # "input contained no data": blank lines
            table = np.loadtxt(io.BytesIO(block), delimiter=delimiter, dtype=float, ndmin=2, comments=None,
                               quotechar='"' if b'"' in block else None, encoding="latin-1")  # numbers: ASCII
    except ValueError:
        return None
    if table.size == 0:
        table = np.empty((0, width))
    if table.shape[1] != width or not _rows_agree(table.shape[0], block, lines):
        return None  # a quoted line break: each half has a stray quote
    return table


class _ArrowParser:
    """pyarrow's CSV reader set up for a log's blocks: ``width`` columns, each read as
    float64, with no quote character and no null values (a quoted or empty cell is then an
    error, and the block numpy's).

    Parameters
    ----------
    pa, pa_csv : module
        ``pyarrow`` and ``pyarrow.csv``.
    delimiter : str
    width : int
        The header's columns.
    """

    def __init__(self, pa: Any, pa_csv: Any, delimiter: str, width: int) -> None:
        names = [str(j) for j in range(width)]
        self.on = True
        """False once a block that pyarrow refused was numpy's: numpy reads the rest."""
        self._pa, self._csv, self._names = pa, pa_csv, names
        self._parse = pa_csv.ParseOptions(delimiter=delimiter, quote_char=False, escape_char=False,
                                          newlines_in_values=False, ignore_empty_lines=True)
        self._convert = pa_csv.ConvertOptions(column_types=dict.fromkeys(names, pa.float64()), null_values=[],
                                              strings_can_be_null=False, quoted_strings_can_be_null=False,
                                              check_utf8=False)

    def columns(self, block: bytes) -> list[np.ndarray] | None:
        """The block's columns, float64 (N,) each (views of pyarrow's buffers), or None
        unless every cell is a finite number and the block has samples."""
        options = self._csv.ReadOptions(column_names=self._names, use_threads=False, block_size=len(block) + 1)
        try:
            table = self._csv.read_csv(self._pa.py_buffer(block), read_options=options,
                                       parse_options=self._parse, convert_options=self._convert)
        except (self._pa.ArrowException, ValueError):
            return None
        if table.num_rows == 0 or table.num_columns != len(self._names):
            return None
        columns = []
        for column in table.columns:
            if column.num_chunks != 1 or column.null_count or column.type != self._pa.float64():
                return None
            chunk = column.chunk(0)  # its data buffer as it is (to_numpy would import pandas)
            values = np.frombuffer(chunk.buffers()[1], dtype=float, count=len(chunk), offset=8 * chunk.offset)
            if not np.isfinite(values).all():  # nan or inf: numpy's (the sign of a nan)
                return None
            columns.append(values)
        return columns


    def release(self) -> None:
        """Give pyarrow's memory that its parsing left free back to the system (so that it
        does not add to the memory of the scoring that follows)."""
        self._pa.default_memory_pool().release_unused()


def _arrow_parser(delimiter: str, width: int) -> _ArrowParser | None:
    """pyarrow's parser for a log's blocks, or None without the ``csv`` extra."""
    try:
        import pyarrow
        import pyarrow.csv
    except ImportError:
        return None
    return _ArrowParser(pyarrow, pyarrow.csv, delimiter, width)


def _rechunk(tables: Iterator[Parsed], rows: int, most: int) -> Iterator[np.ndarray]:
    """The rows of consecutive tables (or blocks' columns), ``rows`` at a time (the last
    fewer), each copied into a table of its own as they come (no more than ``most`` rows in
    all: a table is never made longer than what is left of them).

    Examples
    --------
    >>> tables = iter([np.arange(3.0)[:, None], [np.arange(3.0, 5)]])
    >>> [t[:, 0].tolist() for t in _rechunk(tables, 2, 5)]
    [[0.0, 1.0], [2.0, 3.0], [4.0]]
    """
    out, have, done = None, 0, 0
    for parsed in tables:
        m, start = _height(parsed), 0
        while start < m:
            if out is None:
                out, have = np.empty((max(1, min(rows, most - done)), len(parsed) if isinstance(parsed, list)
                                      else parsed.shape[1])), 0
            take = min(out.shape[0] - have, m - start)
            if isinstance(parsed, np.ndarray):
                out[have:have + take] = parsed[start:start + take]
            else:
                for j, column in enumerate(parsed):
                    out[have:have + take, j] = column[start:start + take]
            have, start = have + take, start + take
            if have == out.shape[0]:
                done += have
                yield out
                out = None
    if out is not None and have:
        yield out[:have]


def _height(parsed: Parsed) -> int:
    """A block's samples."""
    return parsed.shape[0] if isinstance(parsed, np.ndarray) else parsed[0].shape[0]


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


def _unit_row(fh: BinaryIO, header: list[str], delimiter: str, name: str, attrs: dict[str, dict]) -> int:
    """Read a row of units right under the header (no cell a number) into ``attrs``; the
    offset where the samples start (blank lines are skipped)."""
    while True:
        start = fh.tell()
        raw = fh.readline()
        if not raw:
            return start
        if not raw.strip():
            continue
        cells = _cells(_text(raw, name), delimiter, name, "the row under the header")
        if len(cells) == len(header) and not any(map(_is_number, cells)):
            for column, unit in zip(header, cells):
                attrs.setdefault(column, {})["unit"] = unit.strip().strip("[]()").strip()
            return fh.tell()
        return start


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


READER = Reader(name="csv", read_bytes=read_csv_bytes, read_path=read_csv_path, chunks=open_csv_source)
