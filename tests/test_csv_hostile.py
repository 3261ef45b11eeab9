"""The CSV reader under hostile input: huge cells, stray quotes, very many columns, memory."""

from __future__ import annotations

import io
import tracemalloc

import numpy as np
import pytest

from conftest import errors
from injurycli.core.errors import LogError
from injurycli.files.readers.csv import read_csv_bytes
from logmaker import small_log, write_csv

pytestmark = pytest.mark.usefixtures("csv_engine")  # numpy's reader, and pyarrow's (tests/conftest.py)


def _csv(tmp_path, mutate) -> tuple:
    path = write_csv(tmp_path / "log.csv", small_log(n=4001))
    lines = path.read_text().splitlines()
    mutate(lines)
    path.write_text("\n".join(lines) + "\n")
    return path


def test_a_cell_over_128_kb_is_one_clean_error(run, tmp_path):
    def junk(lines):
        cells = lines[3].split(",")
        cells[1] = "x" * 140_000
        lines[3] = ",".join(cells)

    path = _csv(tmp_path, junk)
    result = run(path)
    assert result.exit_code == 2
    assert errors(result) == [f"injury-score: {path}: bodies/head/acceleration.x: not a number at sample 2: "
                              f"'{'x' * 40}...'"]


def test_a_long_number_cell_is_read_as_the_number_it_is(run, tmp_path):
    def long(lines):
        cells = lines[3].split(",")
        cells[1] = "1" * 140_000  # 1.1e139999: not finite as a float
        lines[3] = ",".join(cells)

    result = run(_csv(tmp_path, long))
    assert result.exit_code == 2
    assert "bodies/head/acceleration: not finite (inf) at sample 2" in errors(result)[0]


@pytest.mark.parametrize("row", [2, 3000])
def test_a_stray_quote_is_one_clean_error_naming_the_row(run, tmp_path, row):
    def quote(lines):
        lines[row] = lines[row].replace(",", ',"', 1)

    path = _csv(tmp_path, quote)
    result = run(path)
    assert result.exit_code == 2
    sample = row - 1
    assert len(errors(result)) == 1
    assert errors(result)[0].startswith(f"injury-score: {path}: row {sample + 2} of the table (sample {sample}): "
                                        "a stray quote (\") in ")


def test_quoted_numbers_are_numbers():
    log = read_csv_bytes(b'time,"a.x"\n"0",1\n0.1,"2"\n', "q.csv")
    assert log.arrays["a.x"].tolist() == [1.0, 2.0]


def test_a_hundred_thousand_columns_with_a_duplicate(tmp_path):
    names = [f"c{i}" for i in range(100_000)]
    header = ",".join(["time", *names, "c77"])
    row = ",".join(["0"] * (len(names) + 2))
    with pytest.raises(LogError, match="c77: column appears more than once in the header"):
        read_csv_bytes(f"{header}\n{row}\n".encode(), "wide.csv")  # quadratic, this took minutes
    log = read_csv_bytes(f"{','.join(['time', *names])}\n{row[2:]}\n{row[2:]}\n".encode(), "wide.csv")
    assert len(log.arrays) == 100_001 and log.arrays["c99999"].tolist() == [0.0, 0.0]


def test_errors_keep_their_messages(tmp_path):
    for text, message in [
        (b"time,a\n0,1\n1\n", "truncated: the last row (sample 1) has 1 of 2 fields"),
        (b"time,a\n0,1\n1,2,3\n2,3\n", "row 3 of the table (sample 1) has 3 fields, the header has 2"),
        (b"time,a\n0,1\n1,\n", "a: not a number at sample 1: an empty cell"),
        (b"time,a\n", "no samples (a header but no rows)"),
        (b"# only a comment\n\n", "empty file (no header row)"),
        (b"time,a\n0,\xff\n", "not an HDF5 or CSV file (not UTF-8 text)"),
    ]:
        with pytest.raises(LogError, match=message.replace("(", r"\(").replace(")", r"\)")):
            read_csv_bytes(text, "x.csv")


def test_blank_lines_and_crlf_are_read():
    log = read_csv_bytes(b"time,a\r\n0,1\r\n\r\n0.5,2\r\n", "x.csv")
    assert log.arrays["a"].tolist() == [1.0, 2.0]


def test_reading_holds_about_the_table_beyond_the_text(monkeypatch):
    """Read from bytes: beyond the text itself, the reader holds the float table (8 bytes a
    cell) and one block of lines. The old reader held a list of strings per cell and a
    fixed-width string array: ten times the text and more. (Read by this process alone,
    so that tracemalloc sees every array: shared memory for workers is not traced.)"""
    from injurycli.files.readers import csv as reader

    monkeypatch.setattr(reader, "PARALLEL_BYTES", 1 << 60)
    rng = np.random.default_rng(3)
    rows, cols = 200_000, 10
    buf = io.StringIO()
    np.savetxt(buf, rng.normal(size=(rows, cols)) * 100, fmt="%.9g", delimiter=",",
               header=",".join(["time", *(f"c{i}" for i in range(cols - 1))]), comments="")
    text = buf.getvalue().encode()
    tracemalloc.start()
    try:
        log = read_csv_bytes(text, "big.csv")
        _, peak = tracemalloc.get_traced_memory()
    finally:
        tracemalloc.stop()
    table = rows * cols * 8
    assert log.arrays["c3"].shape == (rows,)
    assert peak < table + 12 * 2 ** 20  # the table and a few blocks of 1 MiB, whatever the size
    assert table < 0.75 * len(text)  # so for a large log, text and reader together: under twice the text
