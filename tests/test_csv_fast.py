"""The compiled CSV parser (the ``fast`` extra) gives numpy's numbers and numpy's errors: a
block is the compiled parser's only when every cell of it is a plain number whose float64 is
certainly the correctly rounded one; anything else is read by the other readers, as without
the extra."""

from __future__ import annotations

import io

import numpy as np
import pytest
from hypothesis import given, settings, strategies as st

from injurycli.core.errors import LogError
from injurycli.files.readers import csv as reader
from injurycli.files.readers import csv_fast
from logmaker import same_bits

pytest.importorskip("numba", reason="the fast extra (numba) is not installed")

WIDTH = 3


@pytest.fixture(autouse=True)
def _compiled(monkeypatch):
    monkeypatch.setenv("INJURYCLI_JIT", "1")  # compiled whatever the size


def parser(delimiter: str = ",") -> csv_fast.FastParser:
    fast = csv_fast.fast_parser(delimiter, 1)
    assert fast is not None
    return fast


@st.composite
def plain(draw) -> str:
    """A number as exports print one: C formats of any precision, integers, leading zeros,
    a sign or none, a point with no digits on one side."""
    value = draw(st.floats(allow_nan=False, allow_infinity=False, width=64))
    kind = draw(st.integers(0, 5))
    if kind == 0:
        text = f"{value:.{draw(st.integers(1, 17))}g}"
    elif kind == 1:
        text = f"{value:.{draw(st.integers(0, 12))}e}"
    elif kind == 2:
        text = f"{value % 1e6:.{draw(st.integers(0, 12))}f}"
    elif kind == 3:
        text = str(draw(st.integers(-10 ** 20, 10 ** 20)))
    elif kind == 4:
        text = draw(st.sampled_from(["0", "00", "-0", "+0", "0.", ".5", "5.", "-.5e3", "007.250", "1E+05", "1e-05",
                                     "1e22", "1e23", "1e-22", "1e-23", "9007199254740992", "9007199254740993",
                                     "0.000000000000000000001", "123456789012345.6", "1234567890123456.7"]))
    else:
        text = repr(value)
    return text if text.startswith(("-", "+")) else draw(st.sampled_from(["", "", "+"])) + text


odd = st.sampled_from(["", " 1", "1 ", "nan", "inf", "-inf", '"1.5"', "1e", "e5", ".", "+", "-", "1.2.3", "0x10",
                       "1_000", "1d5", "--1", "+-1", "1e+", "1e00001", "١", "#1", "1,5", "\t1", "1e5.5", "1.5e"])


@st.composite
def block(draw) -> tuple[bytes, int]:
    """Lines of WIDTH cells (now and then an odd cell, a short or long row, a blank, CRLF or
    lone-CR line), as the reader hands a block of samples to a parser; and its line count."""
    rows = []
    for _ in range(draw(st.integers(1, 12))):
        shape = draw(st.sampled_from(["row"] * 12 + ["odd", "blank", "crlf", "cr", "short", "long"]))
        if shape == "blank":
            rows.append(draw(st.sampled_from(["", "\r"])))
            continue
        width = {"short": WIDTH - 1, "long": WIDTH + 1}.get(shape, WIDTH)
        cells = [draw(st.one_of(plain(), odd) if shape == "odd" else plain()) for _ in range(width)]
        rows.append(",".join(cells) + {"crlf": "\r", "cr": "\r1"}.get(shape, ""))
    text = "\n".join(rows) + draw(st.sampled_from(["\n", "", "\r"]))
    lines = text.count("\n") + (not text.endswith("\n"))
    return text.encode("utf-8"), lines


@settings(max_examples=600, deadline=None, derandomize=True)
@given(block())
def test_a_block_the_compiled_parser_takes_holds_numpys_numbers_bit_for_bit(case):
    data, lines = case
    expected = reader._parse(data, ",", WIDTH, lines)  # numpy's reader alone
    got = parser().table(data, WIDTH, lines)
    if got is not None:
        assert expected is not None, data  # never reads what numpy refuses
        assert same_bits(got, expected), data
    assert same_bits(reader._parse(data, ",", WIDTH, lines, fast=parser()), expected)


@settings(max_examples=300, deadline=None, derandomize=True)
@given(st.lists(st.tuples(plain(), plain(), plain()), min_size=1, max_size=30))
def test_plain_numbers_are_python_floats_to_the_bit(rows):
    """Each number the compiled parser takes is Python's correctly rounded float of its text;
    one with at most 15 significant digits and a power of ten within 1e-22..1e22 is always taken."""
    data = ("\n".join(",".join(r) for r in rows) + "\n").encode()
    got = parser().table(data, WIDTH, len(rows))
    one = np.array([[float(c) for c in r] for r in rows])
    if got is not None:
        assert same_bits(got, one), data
    if all(_within_fast_path(c) for r in rows for c in r):
        assert got is not None, data


def _within_fast_path(text: str) -> bool:
    """Whether a number's text has at most 15 significant digits and a power of ten (of its
    last digit) within [-22, 22], written without a point for an exponent of 0 (an independent
    statement of Clinger's condition, from Python's decimal module)."""
    from decimal import Decimal

    sign, digits, exponent = Decimal(text).as_tuple()
    significant = len("".join(map(str, digits)).lstrip("0"))
    return significant <= 15 and -22 <= int(exponent) <= 22 and int("".join(map(str, digits))) <= 2 ** 53


@pytest.mark.parametrize("text, bits", [
    ("-0", (-0.0).hex()), ("0.1", (0.1).hex()), ("1e22", (1e22).hex()), ("1e-22", (1e-22).hex()),
    ("9007199254740992", float(2 ** 53).hex()), ("123456789.123456", (123456789.123456).hex()),
])
def test_numbers_on_the_edge_of_the_fast_path(text, bits):
    got = parser().table(f"{text},{text},{text}\n".encode(), WIDTH, 1)
    assert got is not None and [v.hex() for v in got[0]] == [bits] * 3


@pytest.mark.parametrize("text", ["9007199254740993", "1e23", "1e-23", "0.12345678901234567", "1.7976931348623157e308",
                                  "5e-324", "1" * 17])
def test_numbers_past_the_fast_path_are_left_to_the_other_readers(text):
    data = f"1,{text},2\n".encode()
    assert parser().table(data, WIDTH, 1) is None
    assert same_bits(reader._parse(data, ",", WIDTH, 1, fast=parser()), np.array([[1.0, float(text), 2.0]]))


@pytest.mark.parametrize("delimiter", [";", "\t"])
def test_a_decimal_comma_is_read_as_numpy_reads_it(delimiter):
    data = delimiter.join(["1,5", "-2.25", "3,5e2"]).encode() + b"\n" + delimiter.join(["0", "1,", ",5"]).encode()
    got = parser(delimiter).table(data, WIDTH, 2)
    assert same_bits(got, reader._parse(data, delimiter, WIDTH, 2))
    assert got.tolist() == [[1.5, -2.25, 350.0], [0.0, 1.0, 0.5]]


def _log_text(rows: int, seed: int) -> tuple[bytes, np.ndarray]:
    rng = np.random.default_rng(seed)
    data = np.round(rng.normal(size=(rows, 5)) * 10.0 ** rng.integers(-6, 6, size=(rows, 5)), 6)
    text = "t,a.x,a.y,a.z,b\n" + "\n".join(",".join(f"{v:.9g}" for v in row) for row in data) + "\n"
    return text.encode(), np.array([[float(f"{v:.9g}") for v in row] for row in data])


@pytest.mark.parametrize("workers", [1, 2])
def test_a_log_is_parsed_straight_into_its_channels(monkeypatch, workers):
    monkeypatch.setattr(reader, "FAST_BYTES", 0)
    monkeypatch.setattr(reader, "BLOCK", 512)
    monkeypatch.setattr(reader, "PARALLEL_BYTES", 0 if workers > 1 else 1 << 60)
    monkeypatch.setattr(reader.os, "sched_getaffinity", lambda pid: set(range(workers)), raising=False)
    text, expected = _log_text(3000, 1)
    text = text.replace(b"\n", b"\n\n", 7)  # blank lines: the rows after them move up
    source = reader.CsvSource(io.BytesIO(text), "x.csv")
    assert source._fast is not None and source._workers() == workers
    log = source.log()
    assert source._fast.on
    assert same_bits(log.vectors["a"][1], expected[:, 1:4]) and same_bits(log.arrays["b"], expected[:, 4])
    assert same_bits(log.arrays["t"], expected[:, 0]) and log.vectors["a"][1].flags.c_contiguous


def test_a_block_past_the_fast_path_is_read_by_numpy_and_so_is_the_rest(monkeypatch):
    monkeypatch.setattr(reader, "FAST_BYTES", 0)
    monkeypatch.setattr(reader, "ARROW_BYTES", 1 << 62)
    monkeypatch.setattr(reader, "BLOCK", 256)
    text, expected = _log_text(500, 2)
    lines = text.split(b"\n")
    lines[300] = b"0.1000000000000000055511151231257827,0,0,0,0"  # 0.1's double, written out in full
    expected[299] = [0.1, 0, 0, 0, 0]
    source = reader.CsvSource(io.BytesIO(b"\n".join(lines)), "x.csv")
    log = source.log()
    assert not source._fast.on and same_bits(log.arrays["t"], expected[:, 0])
    assert same_bits(np.column_stack([log.arrays["t"], log.vectors["a"][1], log.arrays["b"]]), expected)


def test_the_errors_are_numpys(monkeypatch):
    monkeypatch.setattr(reader, "FAST_BYTES", 0)
    monkeypatch.setattr(reader, "BLOCK", 256)
    text, _ = _log_text(400, 3)
    lines = text.split(b"\n")
    lines[201] = lines[201].rsplit(b",", 1)[0] + b",1e"
    with pytest.raises(LogError, match=r"^x.csv: b: not a number at sample 200: '1e'$"):
        reader.read_csv_bytes(b"\n".join(lines), "x.csv")
    lines = text.rstrip(b"\n").split(b"\n")
    lines[-1] = b",".join(lines[-1].split(b",")[:3])
    with pytest.raises(LogError, match=r"^x.csv: truncated: the last row \(sample 399\) has 3 of 5 fields$"):
        reader.read_csv_bytes(b"\n".join(lines), "x.csv")


def test_the_compiled_parser_is_for_large_logs_where_numba_is_worth_loading(monkeypatch):
    from injurycli.core import jit
    from injurycli.files.readers import csv_fast

    line = b"0.123456789,1.23456789e-5\n"
    lines = reader.FAST_BYTES // len(line) + 1
    big = b"time,a\n" + line * lines
    monkeypatch.delenv("INJURYCLI_JIT", raising=False)
    monkeypatch.setattr(jit, "_numba", None)  # not loaded, nothing spent: the log's size decides
    monkeypatch.setattr(jit, "_spent", 0)
    monkeypatch.setattr(jit, "MIN_VALUES", 2 * lines * csv_fast.CELL_WEIGHT + 1)  # 2 cells a line
    assert reader.CsvSource(io.BytesIO(big), "b.csv")._fast is None
    monkeypatch.setattr(jit, "MIN_VALUES", 2 * lines * csv_fast.CELL_WEIGHT)
    assert reader.CsvSource(io.BytesIO(big), "b.csv")._fast is not None
    assert reader.CsvSource(io.BytesIO(b"time,a\n0,1\n"), "s.csv")._fast is None
    monkeypatch.setenv("INJURYCLI_JIT", "0")
    assert reader.CsvSource(io.BytesIO(big), "b.csv")._fast is None
