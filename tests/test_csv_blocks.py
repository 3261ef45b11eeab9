"""The CSV reader's blocks: parsed by one process or several, straight into one array per
channel, streamed in blocks of any size; the same numbers and the same errors every way."""

from __future__ import annotations

import gzip
import io

import numpy as np
import pytest
from hypothesis import given, settings, strategies as st

from injurycli import score_file
from injurycli.api import _load_and_score
from injurycli.core.errors import InjuryError, LogError
from injurycli.files.chunks import LogSource, open_source
from injurycli.files.assemble import assemble
from injurycli.files.readers import csv as reader
from injurycli.files.readers import read_log
from injurycli.files.schema import load_schema
from logmaker import G
from test_stream import budget_for, check_source, exact, random_log, streamed_error

pytestmark = pytest.mark.usefixtures("csv_engine")  # numpy's reader, and pyarrow's (tests/conftest.py)

HEADER = "time,bodies/head/acceleration.x,bodies/head/acceleration.y,bodies/head/acceleration.z,note,q.w,q.x"


def table(n: int, seed: int = 0) -> np.ndarray:
    rng = np.random.default_rng(seed)
    data = rng.normal(size=(n, 7)) * 10.0 ** rng.integers(-5, 5, size=(n, 7))
    data[:, 0] = np.arange(n) * 1e-4
    return data


def text_of(data: np.ndarray, *, blanks: int = 0, seed: int = 1) -> bytes:
    """``data`` as CSV, every value exactly (17 digits), with ``blanks`` blank lines (some
    CRLF) scattered through it."""
    lines = [",".join(f"{v:.17g}" for v in row) for row in data]
    rng = np.random.default_rng(seed)
    for i in sorted(rng.choice(len(lines), blanks, replace=False), reverse=True):
        lines.insert(int(i), "\r" if i % 2 else "")
    return (HEADER + "\n" + "\n".join(lines) + "\n").encode()


@pytest.fixture
def small_blocks(monkeypatch):
    """Blocks of 4 KiB, so that a small log has hundreds of them."""
    monkeypatch.setattr(reader, "BLOCK", 4096)


def read(text: bytes, *, workers: int, monkeypatch) -> object:
    monkeypatch.setattr(reader, "PARALLEL_BYTES", 0 if workers > 1 else 1 << 60)
    monkeypatch.setattr(reader.os, "sched_getaffinity", lambda pid: set(range(workers)), raising=False)
    return reader.read_csv_bytes(text, "x.csv")


def error(fn) -> str:
    with pytest.raises(LogError) as info:
        fn()
    return str(info.value)


@pytest.mark.parametrize("workers", [1, 2, 3])
def test_every_value_is_read_exactly_whichever_processes_parse_it(small_blocks, monkeypatch, workers):
    data = table(3000)
    log = read(text_of(data, blanks=40), workers=workers, monkeypatch=monkeypatch)
    for j, column in enumerate(HEADER.split(",")):
        assert log.arrays[column].tolist() == data[:, j].tolist(), column
    suffixes, head = log.vectors["bodies/head/acceleration"]
    assert suffixes == ("x", "y", "z") and head.shape == (3000, 3)
    assert np.shares_memory(head, log.arrays["bodies/head/acceleration.y"])
    assert log.vectors["q"][0] == ("w", "x") and "note" not in log.vectors


@pytest.mark.parametrize("where", ["early", "late", "last"])
def test_the_first_error_is_the_same_whichever_way_the_log_is_read(small_blocks, monkeypatch, where):
    data = table(3000)
    lines = text_of(data, blanks=40).split(b"\n")
    row = {"early": 5, "late": 2500, "last": len(lines) - 2}[where]
    lines[row] = lines[row].replace(b",", b",x", 1)
    if row + 200 < len(lines) - 1:
        lines[row + 200] += b",7"  # a second problem, later: not the one reported
    text = b"\n".join(lines)
    messages = {error(lambda: read(text, workers=w, monkeypatch=monkeypatch)) for w in (1, 2, 3)}
    messages.add(error(lambda: list(reader.CsvSource(io.BytesIO(text), "x.csv").blocks(["time"], 7))))
    assert len(messages) == 1
    message = messages.pop()
    sample = sum(1 for line in lines[1:row] if line not in (b"", b"\r"))  # rows before it, blank lines not
    if where == "early":
        assert message == f"x.csv: bodies/head/acceleration.x: not a number at sample {sample}: 'x{data[sample, 1]:.17g}'"
    else:
        assert f"sample {sample}" in message


def test_a_stray_quote_in_a_block_parsed_by_a_worker_is_named(small_blocks, monkeypatch):
    lines = text_of(table(3000)).split(b"\n")
    lines[2900] = lines[2900].replace(b",", b',"', 1)
    message = error(lambda: read(b"\n".join(lines), workers=2, monkeypatch=monkeypatch))
    assert message.startswith("x.csv: row 2901 of the table (sample 2899): a stray quote")


def test_a_quoted_line_break_is_a_stray_quote(monkeypatch):
    text = b'time,a\n0,1\n0.1,"2\n"\n0.2,3\n'
    assert error(lambda: reader.read_csv_bytes(text, "x.csv")).startswith(
        'x.csv: row 3 of the table (sample 1): a stray quote')


def test_a_lone_carriage_return_is_an_error_not_a_line_break():
    message = error(lambda: reader.read_csv_bytes(b"time,a\n0,1\n0.1,2\r0.2,3\n", "x.csv"))
    assert message.startswith("x.csv: row 3 of the table (sample 1) cannot be read as CSV")


@pytest.mark.parametrize("rows", [1, 7, 1000, 10_000])
def test_blocks_of_any_size_hold_the_log_in_order(small_blocks, rows):
    data = table(3000)
    source = reader.CsvSource(io.BytesIO(text_of(data, blanks=40)), "x.csv")
    assert source.layout("note") == (np.dtype(float), (3000,)) and source.layout("nope") is None
    blocks = list(source.blocks(["note", "time"], rows))
    assert [len(b["time"]) for b in blocks[:-1]] == [rows] * (len(blocks) - 1) and 0 < len(blocks[-1]["time"]) <= rows
    assert np.concatenate([b["note"] for b in blocks]).tolist() == data[:, 4].tolist()
    assert np.concatenate([b["time"] for b in blocks]).tolist() == data[:, 0].tolist()


def test_a_gzipped_csv_is_read_as_a_stream(tmp_path, small_blocks):
    data = table(2000)
    path = tmp_path / "log.csv.gz"
    path.write_bytes(gzip.compress(text_of(data, blanks=10)))
    assert read_log(path).arrays["q.x"].tolist() == data[:, 6].tolist()
    path.write_bytes(gzip.compress(text_of(data))[:-200])
    assert error(lambda: read_log(path)).startswith(f"{path}: truncated or corrupt gzip file (")


def test_a_log_of_blank_lines_has_no_samples():
    assert error(lambda: reader.read_csv_bytes(b"time,a\n\n\r\n\n", "x.csv")) == (
        "x.csv: no samples (a header but no rows)")


def test_the_check_takes_the_readers_arrays_and_converts_them_in_place(tmp_path):
    """No copy of a channel between reading and scoring: a CSV vector channel is one (N, 3)
    array from the reader on, scaled to SI in place; two roles on one body get their own."""
    n = 50
    t = np.arange(n) * 1e-3
    acc = np.random.default_rng(5).normal(size=(n, 3))
    lines = ["time," + ",".join(f"bodies/head/acceleration.{c}" for c in "xyz")]
    lines += [",".join(f"{v:.17g}" for v in (ti, *ai)) for ti, ai in zip(t, acc)]
    path = tmp_path / "g.csv"
    path.write_text("\n".join(lines) + "\n")
    one = load_schema("name: g\nunits: {acceleration: g}\nsegments:\n  head: {body: head}\n")
    log = read_log(path)
    head = assemble(log, one).character.segments["head"].acceleration
    assert head is log.vectors["bodies/head/acceleration"][1]
    assert head.tolist() == (acc * G).tolist()
    two = load_schema("name: g\nunits: {acceleration: g}\nsegments:\n  head: {body: head}\n"
                      "  chest: {body: head}\n")
    log = read_log(path)
    character = assemble(log, two).character
    head, chest = character.segments["head"].acceleration, character.segments["chest"].acceleration
    assert not np.shares_memory(head, chest)
    assert head.tolist() == chest.tolist() == (acc * G).tolist()


@pytest.mark.parametrize("gzipped", [False, True])
def test_a_csv_file_streams_as_a_chunk_source_that_agrees_with_the_whole_log(tmp_path, small_blocks, gzipped):

    data = table(2500)
    text = text_of(data, blanks=30)
    path = tmp_path / ("log.csv.gz" if gzipped else "log.csv")
    path.write_bytes(gzip.compress(text) if gzipped else text)
    rng = np.random.default_rng(8)
    with open_source(path) as source, LogSource(read_log(path)) as reference:
        assert isinstance(source, reader.CsvSource) and source.attrs == {"": {}}
        for rows in (1, 2500, 4000, *rng.integers(2, 600, size=4)):
            check_source(source, reference, HEADER.split(","), int(rows))
        assert np.array_equal(source.log().vectors["bodies/head/acceleration"][1], data[:, 1:4])


def csv_of(log: dict, rng: np.random.Generator, blanks: int) -> bytes:
    """A log of ``tests/test_stream.py``'s ``random_log`` as CSV, every value exact (17
    digits), attributes as comment lines, blank lines scattered through it."""
    names, columns = [], []
    for name, array in log["arrays"].items():
        suffixes = ("",) if array.ndim == 1 else ("w", "x", "y", "z") if array.shape[1] == 4 else ("x", "y", "z")
        names += [f"{name}.{s}" if s else name for s in suffixes]
        columns.append(array.reshape(len(array), -1))
    table = np.column_stack(columns)
    comments = [f"# {group}/{key}: {value}" for group, attrs in log["attrs"].items() for key, value in attrs.items()]
    lines = [",".join(f"{v:.17g}" for v in row) for row in table]
    for i in sorted(rng.integers(0, len(lines) + 1, size=blanks), reverse=True):
        lines.insert(int(i), "")
    return "\n".join(comments + [",".join(names)] + lines + [""]).encode()


@settings(max_examples=12, deadline=None, derandomize=True)
@given(n=st.integers(2, 90), seed=st.integers(0, 2 ** 32 - 1), uniform=st.booleans(), gzipped=st.booleans(),
       sizes=st.lists(st.integers(1, 130), min_size=1, max_size=3))
def test_a_csv_streamed_in_chunks_of_any_size_scores_bit_for_bit_as_in_memory(
        tmp_path_factory, n, seed, uniform, gzipped, sizes):

    rng = np.random.default_rng(seed)
    text = csv_of(random_log(rng, n, uniform), rng, blanks=int(rng.integers(0, 4)))
    path = tmp_path_factory.mktemp("csv") / ("log.csv.gz" if gzipped else "log.csv")
    path.write_bytes(gzip.compress(text) if gzipped else text)
    try:
        whole = exact(score_file(path, memory_budget=None, guard=False))  # the guard is not streamed
    except InjuryError as exc:
        for rows in sizes:
            with pytest.raises(InjuryError) as streamed:
                score_file(path, memory_budget=budget_for(path, rows))
            assert str(streamed.value) == str(exc)
        return
    for rows in sizes + [1]:
        assert exact(score_file(path, memory_budget=budget_for(path, rows), guard=False)) == whole, rows


@pytest.mark.parametrize("gzipped", [False, True])
def test_a_csv_beyond_the_budget_is_streamed(tmp_path, gzipped):
    rng = np.random.default_rng(10)
    text = csv_of(random_log(rng, 400, True), rng, blanks=3)
    path = tmp_path / ("log.csv.gz" if gzipped else "log.csv")
    path.write_bytes(gzip.compress(text) if gzipped else text)
    whole = exact(score_file(path, memory_budget=None, guard=False))  # the guard is not streamed
    for rows in (1, 37, 90):
        _, _, data, report = _load_and_score(path, schema=None, allow_coarse=False, stdin=None, guard=False,
                                             memory_budget=budget_for(path, rows))
        assert type(data).__name__ == "Streamed" and exact(report) == whole, rows


@pytest.mark.parametrize("cell, row", [("x", 40), ("", 299), ("1e999", 150)])
def test_a_bad_cell_gets_the_whole_logs_message_when_streamed(tmp_path, cell, row):

    rng = np.random.default_rng(9)
    lines = csv_of(random_log(rng, 300, True), rng, blanks=0).split(b"\n")
    start = next(k for k, line in enumerate(lines) if line.startswith(b"time,"))
    cells = lines[start + 1 + row].split(b",")
    cells[4] = cell.encode()
    lines[start + 1 + row] = b",".join(cells)
    path = tmp_path / "bad.csv"
    path.write_bytes(b"\n".join(lines))
    assert f"sample {row}" in streamed_error(path, (7, 64, 299))
