"""Logs read a block of samples at a time: the chunk-source interface of streamed scoring.

A log longer than the memory budget (docs/streaming.md) is scored in chunks: its mapped
channels are read block by block, each block checked, converted and scored, and only a
window's worth of samples is kept between blocks. Where the blocks come from is a
:class:`ChunkSource`. A reader provides one by setting ``Reader.chunks`` (a function
``(path, name) -> ChunkSource``); HDF5 slices only the mapped datasets with h5py
(:func:`injurycli.files.readers.hdf5.open_hdf5_source`). A log of any other reader is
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
from pathlib import Path
from typing import TYPE_CHECKING, Any, BinaryIO, Iterator, Mapping, Protocol, Sequence

from injurycli.files.readers import LogData, display_name, file_reader, read_log, readers

if TYPE_CHECKING:  # pragma: no cover
    import numpy as np

Layout = tuple["np.dtype[Any]", tuple[int, ...]]
"""A channel's dtype and shape as stored (axis 0 the samples)."""


class ChunkSource(Protocol):
    """A log whose channels are read a block of samples at a time (see the module's notes)."""

    file: str
    format: str
    attrs: Mapping[str, dict[str, Any]]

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
            yield {n: read(start, stop) for n, read in readers.items()}

    def rows(self, names: Sequence[str], start: int, stop: int) -> dict[str, np.ndarray]:
        """Samples ``[start, stop)`` of each named channel (optional in a :class:`ChunkSource`:
        without it, a stretch is found by reading blocks up to it)."""
        return {n: read(start, stop) for n, read in self._readers(names).items()}

    def _readers(self, names: Sequence[str]) -> dict[str, Any]:
        import numpy as np

        arrays = self._log.arrays
        if hasattr(arrays, "rows"):  # an HDF5 log's datasets: each a reader of slices
            return {n: arrays.rows(n) for n in names}
        return {n: (lambda a: lambda i, j: np.array(a[i:j]))(arrays[n]) for n in names}  # copies: converted in place

    def log(self) -> LogData:
        return self._log

    def close(self) -> None:
        self._log.close()

    def __enter__(self) -> "LogSource":
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


def open_source(source: str | os.PathLike[str], *, stdin: BinaryIO | None = None) -> ChunkSource:
    """Open a log as a :class:`ChunkSource`: through its reader's ``chunks`` if it has one,
    else read whole (:func:`~injurycli.files.readers.read_log`) and wrapped in :class:`LogSource`.

    Raises
    ------
    LogError
        As :func:`~injurycli.files.readers.read_log`.
    """
    name = display_name(source)
    path = Path(source)
    if str(source) != "-" and not path.is_dir():
        reader = file_reader(path, name)
        if reader is None:  # no signature: the fallback reader's (CSV's) unless the suffix claims one
            claimed = [r for r in readers() if path.suffix.lower() in r.suffixes]
            reader = None if claimed else next((r for r in readers() if r.sniff is None), None)
        opened = reader.chunks(path, name) if reader is not None and reader.chunks is not None else None
        if opened is not None:
            return opened  # type: ignore[no-any-return]
    return LogSource(read_log(source, stdin=stdin))


__all__ = ["ChunkSource", "Layout", "LogSource", "open_source"]
