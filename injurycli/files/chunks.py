"""Logs read a block of samples at a time: the chunk-source interface of streamed scoring.

A log longer than the memory budget (docs/streaming.md) is scored in chunks: its mapped
channels are read block by block, each block checked, converted and scored, and only a
window's worth of samples is kept between blocks. Where the blocks come from is a
:class:`ChunkSource`. A reader provides one by setting ``Reader.chunks`` (a function
``(path, name) -> ChunkSource``); HDF5 slices only the mapped datasets with h5py
(:func:`injurycli.files.readers.hdf5.open_hdf5_source`); a dataset stored contiguously and
unfiltered (HDF5's default layout) is read straight from the file's bytes (:class:`FileRows`),
as stored: the checks convert each block to float64 in their own pass. A log of any other reader is
read whole as today and wrapped in :class:`LogSource`, so that its scoring is still
chunked.

Implementing a source (CSV, ``.csv.gz``, another format)
---------------------------------------------------------
A class with the attributes and methods of :class:`ChunkSource`:

- ``file``, ``format``, ``attrs``: as :class:`~injurycli.files.readers.LogData` has them
  (``attrs`` by group, dataset or column path, ``""`` the root, read before any block).
- ``names()``: every channel name (dataset path, CSV column), for messages.
- ``layout(name)``: ``(dtype, shape)`` of a channel as stored, axis 0 the samples, or
  None if the log has no such channel. It must not read the values (a CSV source may
  count its rows once and remember).
- ``blocks(names, rows)``: an iterator over consecutive blocks of samples, starting at
  sample 0 each time it is called (a log is read two or three times: the time channel
  alone first, then every mapped channel). Block k holds, for each name asked for, its
  samples ``[k * rows, (k + 1) * rows)`` as stored (dtype kept: the checks judge it),
  the last block fewer. Every name asked for has ``layout(name)[1][0]`` samples (the
  caller checks the lengths agree first); a block is a ``dict`` of name -> ndarray.
  Memory held by a source should be O(rows), never the whole log.
- ``log()``: the whole log as a :class:`~injurycli.files.readers.LogData`, for a log that
  fits the budget and is scored in memory as today (a lazy HDF5 log, a parsed CSV).
- optionally ``rows(names, start, stop)``: samples ``[start, stop)`` of each channel, as a
  block is (the artefact guard reads each peak window's samples again; without it they are
  found by reading blocks from the start).
- optionally ``release(block)``: a block the scorer is done with (its chunk scored), whose
  arrays the source may read later blocks into (:class:`LogSource` does, for those read
  from the file's bytes and not float64: the checks convert those into new arrays).
- ``close()``.

``Reader.chunks(path, name)`` may return None for content it recognises but does not
stream (a gzipped log of another format): the log is then read whole.

A value that cannot be parsed (a CSV cell that is not a number) is a
:class:`~injurycli.core.errors.LogError` naming the file, the column and the sample,
raised from ``blocks`` when that block is read. ``tests/test_stream.py`` checks a source
against :class:`LogSource` block for block (``check_source``); use it for a new one.
"""

from __future__ import annotations

import os
from typing import TYPE_CHECKING, Any, BinaryIO, Iterator, Mapping, Protocol, Sequence

from injurycli.files.readers import LogData, display_name, file_reader, read_log, readers, suffix

if TYPE_CHECKING:  # pragma: no cover
    import numpy as np

Layout = tuple["np.dtype[Any]", tuple[int, ...]]
"""A channel's dtype and shape as stored (axis 0 the samples)."""


class ChunkSource(Protocol):
    """A log whose channels are read a block of samples at a time (see the module's notes)."""

    file: str
    format: str
    attrs: Mapping[str, dict[str, Any]]
    columns_apart: bool
    """True where a block of some channels reads only those channels (HDF5 datasets, arrays
    in memory); False where every block is parsed whole (CSV rows), so that a block of the
    time channel alone costs as much memory as a block of every channel."""

    def names(self) -> list[str]:
        """Every channel name, for messages."""

    def layout(self, name: str) -> Layout | None:
        """``(dtype, shape)`` of a channel as stored, without reading it; None if absent."""

    def blocks(self, names: Sequence[str], rows: int) -> Iterator[dict[str, np.ndarray]]:
        """Consecutive blocks of ``rows`` samples of each named channel, from sample 0."""

    def log(self) -> LogData:
        """The whole log, for scoring in memory."""

    def close(self) -> None:
        """Release the file."""


class LogSource:
    """A :class:`ChunkSource` over a :class:`~injurycli.files.readers.LogData`.

    Blocks are slices of the log's arrays: views of arrays in memory (a CSV or ISO-MME
    log read whole), or h5py slices of an HDF5 log's datasets, each read when its block
    is (:class:`injurycli.files.readers.hdf5.Datasets` reads nothing until asked).

    Parameters
    ----------
    log : LogData
        Closed with the source.
    """

    def __init__(self, log: LogData) -> None:
        self._log = log
        self.file, self.format, self.attrs = log.file, log.format, log.attrs
        self._raws: dict[str, FileRows | None] = {}
        self._spares = _Spares()

    columns_apart = True

    def names(self) -> list[str]:
        return list(self._log.arrays)

    def layout(self, name: str) -> Layout | None:
        arrays = self._log.arrays
        node = arrays.dataset(name) if hasattr(arrays, "dataset") else arrays.get(name)
        if node is None:
            return None
        return node.dtype, tuple(node.shape)

    def blocks(self, names: Sequence[str], rows: int) -> Iterator[dict[str, np.ndarray]]:
        total = max((self.layout(n)[1][0] for n in names), default=0)  # type: ignore[index]
        readers = self._readers(names)
        for start in range(0, total, max(1, rows)):
            stop = min(start + rows, total)
            yield {n: read(start, stop, self._spares.take(n, stop - start)) if isinstance(read, FileRows)
                   else read(start, stop) for n, read in readers.items()}

    def release(self, block: Mapping[str, np.ndarray]) -> None:
        """A block its reader is done with: its arrays read from the file that no check keeps
        (any but float64, which are converted into new ones) are read into again."""
        for name, raw in block.items():
            if raw.dtype != "float64" and self._raws.get(name) is not None:
                self._spares.give(name, raw)

    def rows(self, names: Sequence[str], start: int, stop: int) -> dict[str, np.ndarray]:
        """Samples ``[start, stop)`` of each named channel (optional in a :class:`ChunkSource`:
        without it, a stretch is found by reading blocks up to it)."""
        return {n: read(start, stop) for n, read in self._readers(names).items()}

    def _readers(self, names: Sequence[str]) -> dict[str, Any]:
        import numpy as np

        arrays = self._log.arrays
        if hasattr(arrays, "rows"):  # an HDF5 log's datasets: each a reader of slices
            return {n: self._raw(n) or arrays.rows(n) for n in names}
        return {n: (lambda a: lambda i, j: np.array(a[i:j]))(arrays[n]) for n in names}  # copies: converted in place

    def _raw(self, name: str) -> FileRows | None:
        """A reader of a dataset's rows straight from the file, if it is stored whole and plain."""
        if name not in self._raws:
            node = self._log.arrays.dataset(name)  # type: ignore[attr-defined]
            self._raws[name] = None if node is None else FileRows.of(node)
        return self._raws[name]

    def log(self) -> LogData:
        return self._log

    def close(self) -> None:
        for raw in self._raws.values():
            if raw is not None:
                raw.close()
        self._raws.clear()
        self._log.close()

    def __enter__(self) -> "LogSource":
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


class FileRows:
    """Rows ``[start, stop)`` of an HDF5 dataset stored contiguously and unfiltered, read from the
    file with ``os.preadv`` (no HDF5 call per block, and the GIL released while reading).

    Parameters
    ----------
    path : str
        The file.
    offset : int
        The dataset's first byte in it.
    dtype, shape
        As stored.
    """

    def __init__(self, path: str, offset: int, dtype: np.dtype[Any], shape: tuple[int, ...]) -> None:
        import numpy as np

        self.dtype, self.shape, self.offset = dtype, shape, offset
        self.row = dtype.itemsize * int(np.prod(shape[1:], dtype=np.int64))
        self._fd = os.open(path, os.O_RDONLY)

    @classmethod
    def of(cls, node: Any) -> FileRows | None:
        """For an h5py dataset of a file on disk, stored whole (no chunks, filters or external
        parts) and of plain numbers; else None. Its first and last rows are read both ways
        and must agree."""
        import numpy as np

        if (node.chunks is not None or node.external or node.file.driver != "sec2" or node.dtype.kind not in "fiu"
                or node.dtype.fields is not None or node.ndim < 1 or node.shape[0] == 0):
            return None
        offset = node.id.get_offset()
        if offset is None or node.id.get_storage_size() != node.size * node.dtype.itemsize:
            return None
        try:
            rows = cls(node.file.filename, offset, node.dtype, tuple(node.shape))
        except OSError:
            return None
        n = node.shape[0]
        if not (np.array_equal(rows(0, 1), node[0:1]) and np.array_equal(rows(n - 1, n), node[n - 1:n])):
            rows.close()
            return None
        return rows

    def __call__(self, start: int, stop: int, out: np.ndarray | None = None) -> np.ndarray:
        """The rows as stored, read into a new array (or into ``out``, one of their shape and dtype)."""
        import numpy as np

        if out is None:
            out = np.empty((stop - start,) + self.shape[1:], dtype=self.dtype)
        view, at = memoryview(out).cast("B"), self.offset + start * self.row
        done = 0
        while done < view.nbytes:
            got = os.preadv(self._fd, [view[done:]], at + done)
            if got <= 0:
                raise OSError(f"the file ends before row {stop} of a dataset")
            done += got
        return out

    def close(self) -> None:
        if self._fd >= 0:
            os.close(self._fd)
            self._fd = -1


class _Spares:
    """Arrays given back to a source (:meth:`LogSource.release`), to read later blocks into:
    memory already paged in, where a new array's every page is a fault when first written.
    Given back in one thread (the checks') and taken in another (the reader's)."""

    def __init__(self) -> None:
        import threading

        self._lock = threading.Lock()
        self._free: dict[str, list[np.ndarray]] = {}

    def give(self, name: str, a: np.ndarray) -> None:
        with self._lock:
            self._free.setdefault(name, []).append(a)

    def take(self, name: str, rows: int) -> np.ndarray | None:
        """One of ``name``'s arrays of ``rows`` rows, or None."""
        with self._lock:
            free = self._free.get(name)
            while free:
                a = free.pop()
                if a.shape[0] == rows:
                    return a
        return None


def open_source(source: str | os.PathLike[str], *, stdin: BinaryIO | None = None) -> ChunkSource:
    """Open a log as a :class:`ChunkSource`: through its reader's ``chunks`` if it has one,
    else read whole (:func:`~injurycli.files.readers.read_log`) and wrapped in :class:`LogSource`.

    Raises
    ------
    LogError
        As :func:`~injurycli.files.readers.read_log`.
    """
    name = display_name(source)
    path = os.fspath(source)
    if path != "-" and not os.path.isdir(path):
        reader = file_reader(path, name)
        if reader is None:  # no signature: the fallback reader's (CSV's) unless the suffix claims one
            claimed = [r for r in readers() if suffix(path) in r.suffixes]
            reader = None if claimed else next((r for r in readers() if r.sniff is None), None)
        opened = reader.chunks(path, name) if reader is not None and reader.chunks is not None else None
        if opened is not None:
            return opened  # type: ignore[no-any-return]
    return LogSource(read_log(source, stdin=stdin))


__all__ = ["ChunkSource", "FileRows", "Layout", "LogSource", "open_source"]
