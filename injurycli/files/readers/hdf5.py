"""HDF5 logs (SPEC §7), read with h5py, which is imported only here and only when needed."""

from __future__ import annotations

import io
from pathlib import Path
from typing import Any, BinaryIO

import numpy as np

from injurycli.core.errors import LogError, MissingDependencyError
from injurycli.files.readers import LogData, Reader

SIGNATURE = b"\x89HDF\r\n\x1a\n"


def sniff(fh: BinaryIO, size: int) -> bool:
    """Whether the content starts with the HDF5 signature, at 0 or after a user block.

    A file with a user block has its signature at 512, 1024, 2048, ... bytes.
    """
    offset = 0
    while offset + 8 <= size:
        fh.seek(offset)
        if fh.read(8) == SIGNATURE:
            return True
        offset = max(512, 2 * offset)
    return False


def _h5py() -> Any:
    try:
        import h5py
    except ImportError:  # pragma: no cover - h5py is a core dependency
        raise MissingDependencyError("h5py", "all", "reading HDF5 logs") from None
    return h5py


def read_hdf5(path: Path, name: str) -> LogData:
    """Read every dataset and attribute of an HDF5 log file."""
    return _read(path, name)


def read_hdf5_bytes(data: bytes, name: str) -> LogData:
    """Read an HDF5 log held in memory."""
    return _read(io.BytesIO(data), name)


def _read(target: Any, name: str) -> LogData:
    h5py = _h5py()
    try:
        fh = h5py.File(target, "r")
    except OSError as exc:
        reason = str(exc).split("(")[0].strip() or "unreadable"
        raise LogError(f"truncated or corrupt HDF5 file ({reason})", file=name) from None
    log = LogData(file=name, format="hdf5")
    try:
        with fh:
            log.attrs[""] = _attrs(fh.attrs)

            def visit(path: str, obj: Any) -> None:
                if len(obj.attrs):
                    log.attrs[path] = _attrs(obj.attrs)
                if isinstance(obj, h5py.Dataset):
                    log.arrays[path] = np.asarray(obj[()])  # dtype kept; the log check judges it

            fh.visititems(visit)
    except (OSError, RuntimeError, KeyError) as exc:
        raise LogError(f"truncated or corrupt HDF5 file ({str(exc).split('(')[0].strip()})", file=name) from None
    return log


def _attrs(attrs: Any) -> dict[str, Any]:
    return {key: _attr_value(attrs[key]) for key in attrs}


def _attr_value(value: Any) -> Any:
    if isinstance(value, bytes):
        return value.decode("utf-8", errors="replace")
    if isinstance(value, np.ndarray):
        if value.dtype.kind in "SO":
            return [v.decode("utf-8", "replace") if isinstance(v, bytes) else v for v in value.tolist()]
        return value.tolist()
    if isinstance(value, np.generic):
        return value.item()
    return value


READER = Reader(name="hdf5", read_bytes=read_hdf5_bytes, sniff=sniff, read_path=read_hdf5,
                suffixes=(".h5", ".hdf5", ".hdf"))
