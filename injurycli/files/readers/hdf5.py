"""HDF5 logs (SPEC §7), read with h5py, which is imported only here and only when needed."""

from __future__ import annotations

import io
from pathlib import Path
from typing import Any, BinaryIO, Iterator, Mapping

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
    """Open an HDF5 log file: its attributes and dataset names now, each dataset when looked up."""
    return _read(path, name)


def read_hdf5_bytes(data: bytes, name: str) -> LogData:
    """Open an HDF5 log held in memory."""
    return _read(io.BytesIO(data), name)


def _corrupt(exc: BaseException, name: str) -> LogError:
    reason = str(exc).split("(")[0].strip() or "unreadable"
    return LogError(f"truncated or corrupt HDF5 file ({reason})", file=name)


class Datasets(Mapping[str, np.ndarray]):
    """The datasets of an open HDF5 log, by path, each read from the file when looked up.

    Nothing is cached: a dataset is read when asked for and is the caller's to
    keep, so a log never holds more in memory than its caller does.
    """

    def __init__(self, fh: Any, paths: list[str], name: str) -> None:
        self._fh, self._paths, self._name = fh, dict.fromkeys(paths), name

    def __getitem__(self, path: str) -> np.ndarray:
        if path not in self._paths:
            raise KeyError(path)
        try:
            return np.asarray(self._fh[path][()])  # dtype kept; the log check judges it
        except (OSError, RuntimeError, KeyError, ValueError) as exc:
            raise _corrupt(exc, self._name) from None

    def __contains__(self, path: object) -> bool:
        return path in self._paths

    def __iter__(self) -> Iterator[str]:
        return iter(self._paths)

    def __len__(self) -> int:
        return len(self._paths)

    def dataset(self, path: str) -> Any:
        """The h5py dataset itself, for reading a slice of it (``ds[i:j]``)."""
        return self._fh[path]


def _read(target: Any, name: str) -> LogData:
    h5py = _h5py()
    try:
        fh = h5py.File(target, "r")
    except OSError as exc:
        raise _corrupt(exc, name) from None
    log = LogData(file=name, format="hdf5", closer=fh.close)
    paths: list[str] = []
    try:
        log.attrs[""] = _attrs(fh.attrs)

        def visit(path: str, obj: Any) -> None:
            if len(obj.attrs):
                log.attrs[path] = _attrs(obj.attrs)
            if isinstance(obj, h5py.Dataset):
                paths.append(path)

        fh.visititems(visit)
    except (OSError, RuntimeError, KeyError) as exc:
        fh.close()
        raise _corrupt(exc, name) from None
    log.arrays = Datasets(fh, paths, name)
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
