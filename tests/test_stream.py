"""Streamed scoring: the chunk-source interface, and chunked scoring equal to in-memory bit for bit."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from injurycli.files.chunks import ChunkSource, LogSource, open_source
from injurycli.files.readers import read_log
from logmaker import hand_checked_log, write_csv, write_h5


def check_source(source: ChunkSource, reference: LogSource, names: list[str], rows: int) -> None:
    """A chunk source agrees with :class:`LogSource` of the whole log: names, layouts (as the
    log would read them) and every block, value and dtype, twice (blocks restart at sample 0)."""
    assert sorted(source.names()) == sorted(reference.names())
    for name in names:
        assert source.layout(name) == reference.layout(name), name
    assert source.layout("no/such/channel") is None
    for _ in range(2):
        got, want = list(source.blocks(names, rows)), list(reference.blocks(names, rows))
        assert len(got) == len(want)
        for a, b in zip(got, want):
            assert set(a) == set(names)
            for name in names:
                assert a[name].dtype == b[name].dtype and np.array_equal(a[name], b[name]), name


def test_log_source_blocks_are_the_rows_of_each_channel() -> None:
    from injurycli.files.readers import LogData

    t = np.arange(7) * 0.5
    x = np.arange(21, dtype=np.float32).reshape(7, 3)
    src = LogSource(LogData("x", "csv", {"time": t, "a": x}))
    blocks = list(src.blocks(["time", "a"], 3))
    assert [b["time"].tolist() for b in blocks] == [[0, 0.5, 1.0], [1.5, 2.0, 2.5], [3.0]]
    assert np.array_equal(np.concatenate([b["a"] for b in blocks]), x)
    assert blocks[0]["a"].dtype == np.float32
    assert src.layout("a") == (np.dtype(np.float32), (7, 3)) and src.layout("b") is None


def test_hdf5_source_slices_the_file(tmp_path: Path) -> None:
    path = write_h5(tmp_path / "fall.h5", hand_checked_log(n=101))
    source = open_source(path)
    assert source.format == "hdf5" and source.attrs[""] == {}
    names = ["time", "bodies/head/acceleration", "joints/neck/force_on_child"]
    with LogSource(read_log(path)) as reference:
        for rows in (1, 7, 101, 500):
            check_source(source, reference, names, rows)
    source.close()


def test_a_reader_without_chunks_is_read_whole(tmp_path: Path) -> None:
    path = write_csv(tmp_path / "fall.csv", hand_checked_log(n=11))
    source = open_source(path)
    blocks = list(source.blocks(["time", "bodies/head/acceleration.x"], 4))
    assert [b["time"].size for b in blocks] == [4, 4, 3]
    assert np.array_equal(np.concatenate([b["time"] for b in blocks]), np.arange(11) * 0.0005)
    source.close()
