"""HDF5 logs (docs/model.md §7), read with h5py, which is imported only here and only when needed."""

from __future__ import annotations

import io
from typing import Any, BinaryIO, Callable, Iterator, Mapping

import numpy as np

from injurycli.core.errors import LogError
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
    import h5py  # a core dependency, imported only when an HDF5 log is read

    return h5py


def read_hdf5(path: str, name: str) -> LogData:
    """Open an HDF5 log file: its attributes and dataset names now, each dataset when looked up."""
    return _read(path, name)


def read_hdf5_bytes(data: bytes, name: str) -> LogData:
    """Open an HDF5 log held in memory."""
    return _read(io.BytesIO(data), name)


MAX_ATTRIBUTE = 1 << 20
"""Bytes an attribute may hold to be read (1 MiB, as a schema's text)."""
MAX_LISTED = 10_000
"""Names listed at most (for messages) from a file with very many links."""
CHUNK_SLOTS = 521
"""Hash slots of each dataset's chunk cache (HDF5's rdcc_nslots; its size in bytes stays the
library's default). A log's dataset is read whole once, or a block of rows at a time in order,
so few of its chunks are ever cached at once: HDF5 1.x's 521 slots hold them, where HDF5 2's
default of 8191 has each dataset opened clear a 64 KiB table (3% of scoring a bundled sample log)."""


def hdf5_error(exc: BaseException, name: str, key: str | None = None) -> LogError:
    """What an HDF5 library error means for the user: a filter that is not installed,
    a file locked by a writer, or a truncated or corrupt file."""
    text = str(exc)
    reason = text.split("(")[0].strip() or "unreadable"
    lowered = text.lower()
    if "required filter" in lowered or "not registered" in lowered or "plugin" in lowered:
        return LogError("stored with a compression filter that is not installed here (HDF5 found no plugin "
                        "for it); install the filter (e.g. the hdf5plugin package) or export without it",
                        file=name, key=key)
    if "lock" in lowered and ("errno = 11" in lowered or "temporarily unavailable" in lowered
                              or "unable to lock" in lowered):
        return LogError("locked by another process (a writer still has it open); wait for it to close the "
                        "file, or read anyway with HDF5_USE_FILE_LOCKING=FALSE", file=name, key=key)
    return LogError(f"truncated or corrupt HDF5 file ({reason})", file=name, key=key)


class Datasets(Mapping[str, np.ndarray]):
    """The datasets of an open HDF5 log, by path, each read from the file when looked up.

    Nothing is read until asked for, and no data are cached (only where each path leads): a dataset the schema does
    not map costs nothing however large it is (or with whatever filter it is stored).
    A path is followed link by link: hard and soft links inside the file are followed;
    an external link or a virtual dataset (whose data live in other files, which may
    be missing and then read as zeros) is refused with an error naming the channel, as
    is a soft link to nothing.
    """

    def __init__(self, fh: Any, name: str) -> None:
        self._fh, self._name = fh, name
        self._names: list[str] | None = None
        self._nodes: dict[tuple[str, ...], Any] = {}
        self._datasets: dict[str, Any] = {}
        self._hard: dict[bytes, bool] = {}
        self._opened: dict[str, Any] = {}
        self._ids: dict[str, Any] = {}

    def close(self) -> None:
        """Drop every object opened (each closed as it goes), then the file: h5py closes what is
        still open in a file one by one, each through a new Python object."""
        for cache in (self._ids, self._datasets, self._opened, self._nodes):
            cache.clear()
        self._fh.close()

    def dataset(self, path: str) -> Any:
        """The h5py dataset at ``path`` (for reading a slice of it, ``ds[i:j]``), or None if there is none.

        Raises
        ------
        LogError
            The path goes through an external link or a dangling soft link, or ends at a
            virtual dataset.
        """
        known = self._datasets.get(path, self)
        if known is self:
            oid = self._dataset_id(path)
            known = self._datasets[path] = None if oid is None else _h5py().Dataset(oid)
        return known

    def _dataset_id(self, path: str) -> Any:
        """The low-level id of the dataset at ``path`` (h5py's ``DatasetID``, all that reading it
        whole takes), or None; refused as :meth:`dataset` says."""
        known = self._ids.get(path, self)
        if known is not self:
            return known
        h5py = _h5py()
        node = self._by_hard_links(h5py, path)
        if node is self:  # not a path of hard links only: followed link by link
            node = self._node(tuple(path.strip("/").split("/")), path)
            node = node.id if isinstance(node, h5py.Dataset) else None
        elif not isinstance(node, h5py.h5d.DatasetID):
            node = None
        # A virtual dataset stores no data of its own: one that does is not virtual (the cheap test).
        if node is not None and not node.get_storage_size() and _is_virtual(h5py, node):
            sources = sorted({v.file_name for v in h5py.Dataset(node).virtual_sources()})
            raise LogError(f"a virtual dataset (its data are in {', '.join(sources)}); virtual datasets are not "
                           "read, as a missing source reads as zeros (export the data into the log itself)",
                           file=self._name, key=path)
        self._ids[path] = node
        return node

    def _by_hard_links(self, h5py: Any, path: str) -> Any:
        """The group or dataset at ``path`` opened in one low-level call when every link on the
        way is a hard link (the common case, and several times cheaper than link by link), as its
        low-level id (``GroupID``, ``DatasetID``); None when nothing is there. ``self`` when the path is not such a path (a soft or external
        link on the way, a name missing, an odd name): :meth:`_node` then judges it."""
        known = self._opened.get(path, self)
        if known is not self:
            return known
        self._opened[path] = node = self._open_hard(h5py, path)
        return node

    def _open_hard(self, h5py: Any, path: str) -> Any:
        parts = path.strip("/").split("/")
        if not all(parts):
            return self
        try:
            names = [part.encode("utf-8") for part in parts]
            links = self._fh.id.links
            for end in range(1, len(names) + 1):
                prefix = b"/".join(names[:end])
                hard = self._hard.get(prefix)
                if hard is None:
                    try:
                        hard = self._hard[prefix] = links.get_info(prefix).type == h5py.h5l.TYPE_HARD
                    except KeyError:
                        if end == len(names) and not links.exists(prefix):
                            return None  # every link on the way is hard and the last name is not there
                        raise
                if not hard:
                    return self
            return h5py.h5o.open(self._fh.id, prefix)
        except (OSError, RuntimeError, ValueError, KeyError, UnicodeError):
            return self

    def _node(self, parts: tuple[str, ...], path: str) -> Any:
        """The object at ``parts``, followed link by link, or None; each prefix is looked up once
        per open file (a schema's channels share their groups, and each is asked for several times)."""
        known = self._nodes.get(parts, self)
        if known is not self:
            return known
        h5py = _h5py()
        parent = self._fh if len(parts) == 1 else self._node(parts[:-1], path)
        node = None
        if isinstance(parent, h5py.Group) and parts[-1]:
            node = _hard_link(h5py, parent, parts[-1])
            if node is None:
                node = self._link(h5py, parent, parts[-1], "/".join(parts), path)
        self._nodes[parts] = node
        return node

    def _link(self, h5py: Any, parent: Any, part: str, here: str, path: str) -> Any:
        """The object ``part`` of ``parent`` names: None if there is none; a soft link followed;
        an external or dangling link refused."""
        try:
            link = parent.get(part, getlink=True)
            if link is None:
                return None
            if isinstance(link, h5py.ExternalLink):
                raise LogError(f"an external link to {link.filename}:{link.path}; external links are not "
                               "followed (export the data into the log itself)", file=self._name, key=here)
            target = parent.get(part)
            if target is None:
                raise LogError(f"a soft link to {getattr(link, 'path', '?')}, which is not in the file",
                               file=self._name, key=here)
            return target
        except (OSError, RuntimeError, ValueError) as exc:
            raise hdf5_error(exc, self._name, path) from None

    def __getitem__(self, path: str) -> np.ndarray:
        oid = self._dataset_id(path)
        if oid is None:
            raise KeyError(path)
        try:
            return _read_whole(oid)  # dtype kept; the log check judges it
        except (OSError, RuntimeError, KeyError, ValueError, TypeError) as exc:
            raise hdf5_error(exc, self._name, path) from None

    def rows(self, path: str) -> Callable[[int, int], np.ndarray]:
        """A reader of the dataset at ``path``: ``(start, stop)`` -> its samples ``[start, stop)``
        as stored (h5py reads only those)."""
        node = self.dataset(path)
        if node is None:
            raise KeyError(path)

        def read(start: int, stop: int) -> np.ndarray:
            try:
                return np.asarray(node[start:stop])
            except (OSError, RuntimeError, KeyError, ValueError, TypeError) as exc:
                raise hdf5_error(exc, self._name, path) from None

        return read

    def __contains__(self, path: object) -> bool:
        return isinstance(path, str) and self._dataset_id(path) is not None

    def __iter__(self) -> Iterator[str]:
        return iter(self._listing())

    def __len__(self) -> int:
        return len(self._listing())

    def _listing(self) -> list[str]:
        """Every link name in the file (not followed into external files), for messages."""
        if self._names is None:
            h5py = _h5py()
            names: list[str] = []

            def visit(path: str, link: Any) -> bool | None:
                try:
                    if isinstance(link, h5py.ExternalLink) or self._fh.get(path, getclass=True) is h5py.Dataset:
                        names.append(path)
                except (OSError, RuntimeError, KeyError, ValueError):
                    pass  # a dangling or looping soft link: not a channel
                return True if len(names) >= MAX_LISTED else None

            try:
                self._fh.visititems_links(visit)
            except (OSError, RuntimeError, KeyError, ValueError, SystemError):
                pass  # a damaged part of the file: list what was found
            self._names = names
        return self._names


def _hard_link(h5py: Any, parent: Any, part: str) -> Any:
    """The group or dataset a hard link ``part`` of ``parent`` leads to, opened through h5py's
    low-level calls (a tenth of the cost of ``Group.get``); None for anything else (no such
    name, a soft or external link, an odd name), which :meth:`Datasets._link` then judges."""
    try:
        name = part.encode("utf-8")
        if name not in parent.id or parent.id.links.get_info(name).type != h5py.h5l.TYPE_HARD:
            return None
        oid = h5py.h5o.open(parent.id, name)
    except (OSError, RuntimeError, ValueError, KeyError, UnicodeError):
        return None
    return _wrap(h5py, oid)


def _wrap(h5py: Any, oid: Any) -> Any:
    """An opened object as h5py's group, dataset or named datatype."""
    if isinstance(oid, h5py.h5g.GroupID):
        return h5py.Group(oid)
    return h5py.Dataset(oid) if isinstance(oid, h5py.h5d.DatasetID) else h5py.Datatype(oid)


class TooLarge:
    """Stands for an attribute too large to read (more than :data:`MAX_ATTRIBUTE` bytes)."""

    def __init__(self, size: int) -> None:
        self.size = size

    def __repr__(self) -> str:
        return f"an attribute of {self.size} bytes (more than the {MAX_ATTRIBUTE} read)"


class Attributes(Mapping[str, dict[str, Any]]):
    """The attributes of a log's groups and datasets by path (``""`` the root), read when
    looked up, through the same links as :class:`Datasets`."""

    def __init__(self, datasets: Datasets) -> None:
        self._datasets = datasets
        self._cache: dict[str, Mapping[str, Any]] = {}

    def __getitem__(self, path: str) -> Mapping[str, Any]:
        if path not in self._cache:
            try:
                self._cache[path] = self._read(path)
            except (OSError, RuntimeError, ValueError, KeyError, TypeError) as exc:
                raise hdf5_error(exc, self._datasets._name, path or "/") from None
        return self._cache[path]

    def _read(self, path: str) -> Mapping[str, Any]:
        datasets = self._datasets
        fh = datasets._fh
        if path == "":
            return AttributeValues(fh.attrs, datasets._name, path, listed=True)
        h5py = _h5py()
        oid = datasets._dataset_id(path)  # a dataset, or None: then maybe a group
        if oid is None:
            oid = datasets._by_hard_links(h5py, path)
        if oid is datasets:
            try:
                node = fh.get(path)
            except (OSError, RuntimeError, ValueError, KeyError):
                node = None
            oid = None if node is None else node.id
        if oid is None or not h5py.h5a.get_num_attrs(oid):
            return {}  # most datasets have no attributes: no attribute manager for them
        node = _wrap(h5py, oid)
        return AttributeValues(node.attrs, datasets._name, path)

    def __iter__(self) -> Iterator[str]:
        return iter(["", *self._datasets._listing()])

    def __len__(self) -> int:
        return 1 + len(self._datasets._listing())


def _read(target: Any, name: str) -> LogData:
    h5py = _h5py()
    try:
        fh = h5py.File(target, "r", rdcc_nslots=CHUNK_SLOTS)
    except OSError as exc:
        raise hdf5_error(exc, name) from None
    datasets = Datasets(fh, name)
    log = LogData(file=name, format="hdf5", closer=datasets.close)
    log.arrays = datasets
    log.attrs = Attributes(datasets)  # type: ignore[assignment]
    try:
        log.attrs[""]
    except (OSError, RuntimeError, KeyError) as exc:
        fh.close()
        raise hdf5_error(exc, name) from None
    return log


def _read_whole(oid: Any) -> np.ndarray:
    """A dataset's values as stored, from its low-level id: a plain numeric array is read
    straight into its buffer (h5py's low-level read, which ``ds[()]`` ends in after its checks);
    anything else (strings, compounds, empty or scalar) through ``ds[()]``."""
    h5py = _h5py()
    dtype, shape = oid.dtype, oid.shape
    if dtype.kind in "fiu" and len(shape) >= 1 and 0 not in shape:
        out = np.empty(shape, dtype=dtype)
        oid.read(h5py.h5s.ALL, h5py.h5s.ALL, out)
        return out
    return np.asarray(h5py.Dataset(oid)[()])


def _is_virtual(h5py: Any, oid: Any) -> bool:
    return bool(oid.get_create_plist().get_layout() == h5py.h5d.VIRTUAL)


class AttributeValues(Mapping[str, Any]):
    """The attributes of one group or dataset, each value read when looked up (a log's root
    holds a recorder's settings beside the schema, which alone scoring needs); their names
    listed when first iterated, or at once with ``listed`` (the root's, so that a file whose
    root cannot be listed is refused when opened). An error reading one names the file and
    the path."""

    def __init__(self, attrs: Any, file: str, path: str, *, listed: bool = False) -> None:
        self._attrs, self._file, self._path = attrs, file, path
        self._names: list[str] | None = None
        self._values: dict[str, Any] = {}
        if listed:
            self._listing()

    def __getitem__(self, key: str) -> Any:
        if key not in self._values:
            errors = (OSError, RuntimeError, ValueError, KeyError, TypeError)
            try:  # a name looked up is asked of the file (H5Aexists), not found in a listing of them all
                present = key in self._names if self._names is not None else key in self._attrs
            except errors as exc:
                raise hdf5_error(exc, self._file, self._path or "/") from None
            if not present:
                raise KeyError(key)
            try:
                self._values[key] = _attribute(self._attrs, key)
            except errors as exc:
                raise hdf5_error(exc, self._file, self._path or "/") from None
        return self._values[key]

    def _listing(self) -> list[str]:
        if self._names is None:
            try:
                self._names = list(self._attrs) if len(self._attrs) else []  # most have none: no iterator
            except (OSError, RuntimeError, ValueError, KeyError, TypeError) as exc:
                raise hdf5_error(exc, self._file, self._path or "/") from None
        return self._names

    def __iter__(self) -> Iterator[str]:
        return iter(self._listing())

    def __len__(self) -> int:
        return len(self._listing())

    def __repr__(self) -> str:
        return repr(dict(self))


def _attribute(attrs: Any, key: str) -> Any:
    """One attribute's value as a Python value (numbers, str, lists), or :class:`TooLarge`."""
    aid = attrs.get_id(key)
    size = aid.get_storage_size()
    if size > MAX_ATTRIBUTE:
        return TooLarge(size)
    dtype, shape = aid.dtype, aid.shape
    if dtype.kind in "fiu" and dtype.subdtype is None and shape is not None:
        stored = np.zeros(shape, dtype=dtype)  # as h5py's attrs[key] reads a number, without its checks
        aid.read(stored)
        return _attr_value(stored[()] if stored.ndim == 0 else stored)
    value = _attr_value(attrs[key])
    return TooLarge(len(value)) if isinstance(value, str) and len(value) > MAX_ATTRIBUTE else value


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


def open_hdf5_source(path: str, name: str) -> Any:
    """An HDF5 log file as a :class:`~injurycli.files.chunks.ChunkSource`: each block an h5py
    slice of only the datasets asked for."""
    from injurycli.files.chunks import LogSource

    return LogSource(read_hdf5(path, name))


READER = Reader(name="hdf5", read_bytes=read_hdf5_bytes, sniff=sniff, read_path=read_hdf5,
                suffixes=(".h5", ".hdf5", ".hdf"), chunks=open_hdf5_source)
