"""Read a motion log from any engine into a plain :class:`LogData`.

The format is found by content, not by extension: each entry of :data:`READERS` (in order)
looks at the start of the content, the first that recognises it reads it; the last entry
(CSV text) takes what no other claims. A gzip signature (``.csv.gz``, ``.h5.gz``) is
decompressed in memory first. ``"-"`` reads standard input. h5py is imported only when an
HDF5 log is read.

A new log format is one module in this package defining a :class:`Reader` named ``READER``,
and one line in :data:`READERS`.

Readers only parse: values stay in the log's units and keep their dtype, so that
:mod:`injurycli.files.logcheck` can report a wrong dtype or shape with the channel's
name. The schema decides which arrays are which and converts them to SI.
"""

from __future__ import annotations

import io
import os
import sys
import zlib
from dataclasses import field
from functools import cache
from typing import TYPE_CHECKING, Any, BinaryIO, Callable, Mapping

from injurycli.core.records import record
from injurycli.core.errors import LogError

if TYPE_CHECKING:  # pragma: no cover - numpy is needed only by the readers themselves
    import numpy as np

GZIP_SIGNATURE = b"\x1f\x8b"

READERS: list[str] = [
    "injurycli.files.readers.hdf5:READER",
    "injurycli.files.readers.isomme:READER",
    "injurycli.files.readers.csv:READER",
]
"""The log formats, as ``module:attribute`` of a :class:`Reader`, tried in this order. The
first whose ``sniff`` recognises the content reads it; a reader without ``sniff`` takes any
content (CSV, last). Modules are imported on the first read."""


@record
class LogData:
    """The raw content of one log.

    Attributes
    ----------
    file : str
        The name used in messages (``"-"`` shown as ``"<stdin>"``).
    format : str
        The :class:`Reader`'s name (``"hdf5"``, ``"csv"``).
    arrays : mapping of str -> ndarray
        HDF5 dataset paths (no leading ``/``) or CSV column names, as stored;
        axis 0 is time. An HDF5 log reads a dataset only when it is looked up
        (so only the channels a schema maps are ever read), while the file is open:
        use the log as a context manager, or :meth:`close` it.
    attrs : mapping of str -> mapping
        Attributes by group or dataset path; ``""`` is the root (``schema``,
        ``engine``, ...). In CSV they come from leading ``# path: value`` lines. An
        HDF5 log reads each attribute when it is looked up, as its datasets, while the
        file is open.
    vectors : mapping of str -> (tuple of str, ndarray)
        CSV: a vector channel whose columns ``<path>.x``, ``<path>.y``, ... the reader
        stores side by side as one (N, k) array: path -> (the suffixes in column order,
        the array); the columns in ``arrays`` are views of it.
    """

    file: str
    format: str
    arrays: Mapping[str, np.ndarray] = field(default_factory=dict)
    attrs: Mapping[str, dict[str, Any]] = field(default_factory=dict)
    vectors: Mapping[str, tuple[tuple[str, ...], np.ndarray]] = field(default_factory=dict)
    closer: Callable[[], None] | None = field(default=None, repr=False, compare=False)

    def close(self) -> None:
        """Release the file behind a lazily read log (a no-op for CSV)."""
        if self.closer is not None:
            self.closer()
            self.closer = None

    def __enter__(self) -> "LogData":
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def attr(self, path: str, name: str) -> Any:
        """An attribute of a group or dataset, or None."""
        return self.attrs.get(path.strip("/"), {}).get(name)

    def names(self) -> list[str]:
        """The channel names the log holds, for messages (CSV ``.x`` columns collapsed)."""
        out: dict[str, None] = {}
        for name in self.arrays:
            stem, dot, suffix = name.rpartition(".")
            out[stem if dot and suffix in ("x", "y", "z", "w") else name] = None
        return list(out)


@record(frozen=True)
class Reader:
    """One log format.

    Attributes
    ----------
    name : str
        What :attr:`LogData.format` says (``"hdf5"``).
    read_bytes : callable ``(data: bytes, name: str) -> LogData``
        Parse a whole log held in memory; ``name`` is for messages.
    sniff : callable ``(fh: BinaryIO, size: int) -> bool``, optional
        Whether the content (a seekable binary file of ``size`` bytes, positioned at 0) is in
        this format; it may read and seek. None: any content (the fallback, last in
        :data:`READERS`).
    read_path : callable ``(path: str, name: str) -> LogData``, optional
        Read a file without loading it whole first (default: ``read_bytes`` of its content).
        Paths reach a reader as ``str`` (:func:`os.fspath` of what the caller gave).
    suffixes : tuple of str
        File name suffixes (lower case, with the dot) that claim this format: such a file
        the format does not recognise is an error, not read as another format.
    find_in_dir : callable ``(folder: str) -> str | None``, optional
        For a format whose log is a folder (ISO-MME): the file in ``folder`` to read with
        ``read_path``, or None if the folder is not such a log.
    chunks : callable ``(path: str, name: str) -> ChunkSource``, optional
        Open a file to be read a block of samples at a time, for logs longer than the
        memory budget (:class:`injurycli.files.chunks.ChunkSource`). Without it such a
        log is read whole (``read_path``) and only its scoring is chunked.
    """

    name: str
    read_bytes: Callable[[bytes, str], LogData]
    sniff: Callable[[BinaryIO, int], bool] | None = None
    read_path: Callable[[str, str], LogData] | None = None
    suffixes: tuple[str, ...] = ()
    find_in_dir: Callable[[str], str | None] | None = None
    chunks: Callable[[str, str], Any] | None = None


@cache
def readers() -> tuple[Reader, ...]:
    """The :class:`Reader` of every entry of :data:`READERS`, in order (imported once)."""
    return tuple(_reader(target) for target in READERS)


@cache
def _reader(target: str) -> Reader:
    """The :class:`Reader` an entry of :data:`READERS` names (its module imported once)."""
    from importlib import import_module

    module, _, attr = target.partition(":")
    return getattr(import_module(module), attr)  # type: ignore[no-any-return]


def display_name(source: str | os.PathLike[str]) -> str:
    """How a log source is named in messages and reports."""
    return "<stdin>" if str(source) == "-" else str(source)


def read_log(source: str | os.PathLike[str], *, stdin: BinaryIO | None = None) -> LogData:
    """Read a log file in any format of :data:`READERS`, optionally gzipped; ``"-"`` reads standard input.

    Parameters
    ----------
    source : str or path
        The file, or ``"-"``.
    stdin : binary file, optional
        What ``"-"`` reads (default ``sys.stdin.buffer``).

    Raises
    ------
    LogError
        The file is missing, empty, truncated, or in no known format.
    """
    name = display_name(source)
    if str(source) == "-":
        stream = stdin if stdin is not None else sys.stdin.buffer
        return read_bytes(stream.read(), name)
    path = os.fspath(source)
    if os.path.isdir(path):
        return _read_dir(path, name)
    reader = file_reader(path, name)
    if reader is None:  # the fallback's (CSV's, which also reads a gzipped file) unless the suffix claims one
        reader = _fallback(suffix(path), name)
    if reader.read_path is not None:
        return reader.read_path(path, name)
    with open(path, "rb") as fh:
        data = fh.read()
    return read_bytes(data, name, suffix=suffix(path))


def suffix(path: str) -> str:
    """A file name's suffix in lower case, with its dot (``".h5"``; ``""`` for none), as
    :attr:`Reader.suffixes` lists them."""
    return os.path.splitext(path)[1].lower()


def file_reader(path: str, name: str) -> Reader | None:
    """The reader whose ``sniff`` recognises a file's content, or None (then: its bytes decide).

    Raises
    ------
    LogError
        The file is missing, unreadable or empty.
    """
    try:
        size = os.stat(path).st_size
        with open(path, "rb") as fh:
            reader = _sniff(fh, size)
    except FileNotFoundError:
        raise LogError("no such file", file=name) from None
    except IsADirectoryError:
        raise LogError("is a directory, not a log file", file=name) from None
    except OSError as exc:
        raise LogError(f"cannot read: {exc.strerror or exc}", file=name) from None
    if size == 0:
        raise LogError("empty file", file=name)
    return reader


def _read_dir(folder: str, name: str) -> LogData:
    """A folder is a log if a reader with ``find_in_dir`` finds its file in it."""
    for reader in readers():
        if reader.find_in_dir is not None and reader.read_path is not None:
            try:
                found = reader.find_in_dir(folder)
            except OSError as exc:
                raise LogError(f"cannot read: {exc.strerror or exc}", file=name) from None
            if found is not None:
                return reader.read_path(found, name)
    raise LogError("is a directory, not a log file (nor a test folder of a known format)", file=name)


def read_bytes(data: bytes, name: str, *, suffix: str = "") -> LogData:
    """Read a log held in memory (from stdin, or a gzipped file).

    ``suffix`` is the file name's (``".h5"``), if any: a format's own suffix on content the
    format does not recognise is an error.
    """
    if not data:
        raise LogError("empty file", file=name)
    if data[:2] == GZIP_SIGNATURE:
        try:
            import gzip

            data = gzip.decompress(data)
        except (EOFError, OSError, zlib.error) as exc:
            raise LogError(f"truncated or corrupt gzip file ({exc})", file=name) from None
        if not data:
            raise LogError("empty file (after gzip decompression)", file=name)
        suffix = ""
    reader = _sniff(io.BytesIO(data), len(data))
    if reader is None:
        reader = _fallback(suffix, name)
    return reader.read_bytes(data, name)


def _sniff(fh: BinaryIO, size: int) -> Reader | None:
    """The first reader with a ``sniff`` that recognises the content, else None; the modules of
    the readers after it are not imported (an HDF5 log needs neither the CSV nor the ISO-MME reader)."""
    for target in READERS:
        reader = _reader(target)
        if reader.sniff is not None:
            fh.seek(0)
            if reader.sniff(fh, size):
                return reader
    return None


def _fallback(suffix: str, name: str) -> Reader:
    """The reader for content no ``sniff`` recognised: an error if the suffix claims a format."""
    for reader in readers():
        if suffix and suffix in reader.suffixes:
            raise LogError(f"not an {reader.name.upper()} file (no {reader.name.upper()} signature: "
                           "truncated, or another format)", file=name)
    for reader in readers():
        if reader.sniff is None:
            return reader
    raise LogError("not a log in any known format", file=name)  # pragma: no cover - CSV takes all


__all__ = ["READERS", "LogData", "Reader", "display_name", "file_reader", "read_bytes", "read_log", "readers", "suffix"]
