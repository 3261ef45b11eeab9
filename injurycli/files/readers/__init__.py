"""Read a motion log from any engine into a plain :class:`LogData`.

The format is found by content, not by extension: the HDF5 signature, the gzip
signature (``.csv.gz``, ``.h5.gz``; decompressed in memory), else CSV text.
``"-"`` reads standard input. h5py is imported only when an HDF5 log is read.

Readers only parse: values stay in the log's units and keep their dtype, so that
:mod:`injurycli.files.logcheck` can report a wrong dtype or shape with the channel's
name. The schema decides which arrays are which and converts them to SI.
"""

from __future__ import annotations

import gzip
import os
import sys
import zlib
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, BinaryIO

import numpy as np

from injurycli.core.errors import LogError

HDF5_SIGNATURE = b"\x89HDF\r\n\x1a\n"
GZIP_SIGNATURE = b"\x1f\x8b"


@dataclass
class LogData:
    """The raw content of one log.

    Attributes
    ----------
    file : str
        The name used in messages (``"-"`` shown as ``"<stdin>"``).
    format : {"hdf5", "csv"}
    arrays : dict of str -> ndarray
        HDF5 dataset paths (no leading ``/``) or CSV column names, as stored;
        axis 0 is time.
    attrs : dict of str -> dict
        Attributes by group or dataset path; ``""`` is the root (``schema``,
        ``engine``, ...). In CSV they come from leading ``# path: value`` lines.
    """

    file: str
    format: str
    arrays: dict[str, np.ndarray] = field(default_factory=dict)
    attrs: dict[str, dict[str, Any]] = field(default_factory=dict)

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


def display_name(source: str | os.PathLike[str]) -> str:
    """How a log source is named in messages and reports."""
    return "<stdin>" if str(source) == "-" else str(source)


def read_log(source: str | os.PathLike[str], *, stdin: BinaryIO | None = None) -> LogData:
    """Read a log file (HDF5 or CSV, optionally gzipped); ``"-"`` reads standard input.

    Parameters
    ----------
    source : str or path
        The file, or ``"-"``.
    stdin : binary file, optional
        What ``"-"`` reads (default ``sys.stdin.buffer``).

    Raises
    ------
    LogError
        The file is missing, empty, truncated, or neither HDF5 nor CSV.
    """
    name = display_name(source)
    if str(source) == "-":
        stream = stdin if stdin is not None else sys.stdin.buffer
        return read_bytes(stream.read(), name)
    path = Path(source)
    try:
        with path.open("rb") as fh:
            head = fh.read(8)
        size = path.stat().st_size
    except FileNotFoundError:
        raise LogError("no such file", file=name) from None
    except IsADirectoryError:
        raise LogError("is a directory, not a log file", file=name) from None
    except OSError as exc:
        raise LogError(f"cannot read: {exc.strerror or exc}", file=name) from None
    if size == 0:
        raise LogError("empty file", file=name)
    if head == HDF5_SIGNATURE or (_looks_hdf5_name(path) and _has_hdf5_signature(path, size)):
        from injurycli.files.readers.hdf5 import read_hdf5
        return read_hdf5(path, name)
    return read_bytes(path.read_bytes(), name, suffix=path.suffix.lower())


def read_bytes(data: bytes, name: str, *, suffix: str = "") -> LogData:
    """Read a log held in memory (from stdin, or a gzipped file)."""
    if not data:
        raise LogError("empty file", file=name)
    if data[:2] == GZIP_SIGNATURE:
        try:
            data = gzip.decompress(data)
        except (EOFError, OSError, zlib.error) as exc:
            raise LogError(f"truncated or corrupt gzip file ({exc})", file=name) from None
        if not data:
            raise LogError("empty file (after gzip decompression)", file=name)
        suffix = ""
    if data[:8] == HDF5_SIGNATURE or _signature_in(data):
        from injurycli.files.readers.hdf5 import read_hdf5_bytes
        return read_hdf5_bytes(data, name)
    if suffix in (".h5", ".hdf5", ".hdf"):
        raise LogError("not an HDF5 file (no HDF5 signature: truncated, or another format)", file=name)
    from injurycli.files.readers.csv import read_csv_bytes
    return read_csv_bytes(data, name)


def _looks_hdf5_name(path: Path) -> bool:
    return path.suffix.lower() in (".h5", ".hdf5", ".hdf")


def _signature_offsets(size: int) -> list[int]:
    # An HDF5 file with a user block has its signature at 512, 1024, 2048, ...
    offsets, offset = [], 512
    while offset + 8 <= size:
        offsets.append(offset)
        offset *= 2
    return offsets


def _has_hdf5_signature(path: Path, size: int) -> bool:
    with path.open("rb") as fh:
        for offset in _signature_offsets(size):
            fh.seek(offset)
            if fh.read(8) == HDF5_SIGNATURE:
                return True
    return False


def _signature_in(data: bytes) -> bool:
    return any(data[o:o + 8] == HDF5_SIGNATURE for o in _signature_offsets(len(data)))


__all__ = ["LogData", "display_name", "read_bytes", "read_log"]
