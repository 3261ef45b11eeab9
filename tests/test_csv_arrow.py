"""pyarrow's CSV parser (the ``csv`` extra) gives numpy's numbers and numpy's errors: a block
is pyarrow's only when every cell of it parses to exactly the float64 numpy's reader makes
of it; anything else is numpy's, as without the extra."""

from __future__ import annotations

import io
import struct
import sys

import numpy as np
import pytest
from hypothesis import assume, given, settings, strategies as st

from injurycli.core.errors import LogError
from injurycli.files.readers import csv as reader
from logmaker import same_bits

pa = pytest.importorskip("pyarrow", reason="the csv extra (pyarrow) is not installed")


@pytest.fixture(autouse=True)
def _pyarrow_not_the_compiled_parser(monkeypatch):
    """pyarrow's parser is the one tested here, whatever the log's size (the compiled one would
    be first: tests/test_csv_fast.py)."""
    monkeypatch.setattr(reader, "FAST_BYTES", 1 << 62)

WIDTH = 3

digits = st.text("0123456789", min_size=0, max_size=40)
space = st.sampled_from(["", "", "", " ", "  ", "\t", " \t"])


@st.composite
def decimal(draw) -> str:
    """A decimal number as an export writes one: a sign or none, digits with or without a point,
    an exponent or none, spaces around perhaps; or a float64's shortest or 17-digit form
    (subnormals, -0, the extremes); or an integer of any length."""
    kind = draw(st.integers(0, 3))
    if kind == 0:
        whole, frac = draw(digits), draw(digits)
        if not whole and not frac:
            whole = "0"
        text = whole + (("." + frac) if frac or draw(st.booleans()) else "")
        if draw(st.booleans()):
            text += draw(st.sampled_from("eE")) + draw(st.sampled_from(["", "+", "-"])) + str(draw(st.integers(0, 330)))
        text = draw(st.sampled_from(["", "+", "-"])) + text
    elif kind == 1:
        bits = draw(st.integers(0, 2 ** 64 - 1))
        value = struct.unpack("<d", struct.pack("<Q", bits))[0]
        if not np.isfinite(value):
            value = -0.0
        text = draw(st.sampled_from([repr(value), f"{value:.17g}", f"{value:.25e}", f"{value:.3g}"]))
    elif kind == 2:
        text = draw(st.sampled_from(["", "-", "+"])) + str(draw(st.integers(0, 10 ** 30)))
    else:
        text = draw(st.sampled_from(["5e-324", "-5e-324", "2.2250738585072011e-308", "2.2250738585072014e-308",
                                     "1.7976931348623157e308", "-0", "+0", "-0.0e0", "0e999", "1e-400",
                                     "4.9406564584124654e-324", "2.4703282292062328e-324"]))
    return draw(space) + text + draw(space)


odd = st.sampled_from(["", " ", "nan", "-nan", "inf", "-Infinity", "1e999", "-1e400", '"1.5"', '"2"', "1e", "e5",
                       ".", "+", "-", "1.2.3", "0x10", "1_000", "1d5", "--1", "\v1", "1\f", "\xa01", "1e+", "١",
                       "1 2", "#1", "1#", "true", "NULL", "NA", "1,5", "\"1\"\"\""])


def cell(row_odd: bool):
    return st.one_of(decimal(), odd) if row_odd else decimal()


@st.composite
def block(draw) -> tuple[bytes, int]:
    """Lines of WIDTH cells (now and then one odd cell, a short or long row, a blank or CRLF
    line), as the reader hands a block of samples to the parser; and its line count."""
    rows = []
    for _ in range(draw(st.integers(1, 12))):
        shape = draw(st.sampled_from(["row"] * 12 + ["odd", "blank", "crlf", "short", "long"]))
        if shape == "blank":
            rows.append("")
            continue
        width = {"short": WIDTH - 1, "long": WIDTH + 1}.get(shape, WIDTH)
        cells = [draw(cell(shape == "odd")) for _ in range(width)]
        rows.append(",".join(cells) + ("\r" if shape == "crlf" else ""))
    text = "\n".join(rows) + draw(st.sampled_from(["\n", ""]))
    lines = text.count("\n") + (not text.endswith("\n"))
    return text.encode("utf-8"), lines


def numpy_only(data: bytes, lines: int, delimiter: str = ",") -> np.ndarray | None:
    return reader._parse(data, delimiter, WIDTH, lines)


def table(parsed) -> np.ndarray | None:
    return parsed if parsed is None or isinstance(parsed, np.ndarray) else np.column_stack(parsed)


@settings(max_examples=600, deadline=None, derandomize=True)
@given(block())
def test_a_block_pyarrow_takes_holds_numpys_numbers_bit_for_bit(case):
    data, lines = case
    arrow = reader._arrow_parser(",", WIDTH)
    columns = arrow.columns(data)
    expected = numpy_only(data, lines)
    lone_cr = data.count(b"\r") != data.count(b"\r\n")  # refused before either parser sees it
    if columns is not None and reader._rows_agree(columns[0].shape[0], data, lines) and not lone_cr:
        assert expected is not None, data  # pyarrow never reads what numpy refuses
        assert same_bits(np.column_stack(columns), expected), data
    assert same_bits(table(reader._parse(data, ",", WIDTH, lines, reader._arrow_parser(",", WIDTH))), expected)


@settings(max_examples=200, deadline=None, derandomize=True)
@given(st.lists(st.tuples(decimal(), decimal(), decimal()), min_size=1, max_size=30))
def test_well_formed_numbers_are_pyarrows_and_numpys_to_the_bit(rows):
    """Numbers as exports write them (spaces and a leading + too) are read by pyarrow, and
    each is numpy's float64 exactly: many digits, exponents, subnormals, -0, integers."""
    one = np.array([[float(c) for c in r] for r in rows])  # Python's own correctly rounded parse
    assume(np.isfinite(one).all())  # past 1.8e308: not finite, numpy's (the check refuses it)
    data = ("\n".join(",".join(r) for r in rows) + "\n").encode()
    columns = reader._arrow_parser(",", WIDTH).columns(data)
    assert columns is not None, data
    assert same_bits(np.column_stack(columns), numpy_only(data, len(rows)))
    assert same_bits(np.column_stack(columns), one)


@settings(max_examples=100, deadline=None, derandomize=True)
@given(st.lists(st.tuples(decimal(), decimal(), decimal()), min_size=1, max_size=20))
def test_a_decimal_comma_is_read_as_numpy_reads_it(rows):
    assume(all(np.isfinite(float(c)) for r in rows for c in r))
    text = "\n".join(";".join(c.replace(".", ",") for c in r) for r in rows) + "\n"
    data = text.encode()
    arrow = reader._arrow_parser(";", WIDTH)
    got = table(reader._parse(data, ";", WIDTH, len(rows), arrow))
    assert arrow.on and same_bits(got, numpy_only(data, len(rows), ";"))


def test_a_block_pyarrow_refuses_is_numpys_and_so_is_the_rest_of_the_log(monkeypatch):
    monkeypatch.setattr(reader, "ARROW_BYTES", 0)
    monkeypatch.setattr(reader, "BLOCK", 64)
    lines = [f"{k * 0.1:.17g},{k}.5" for k in range(100)]
    lines[50] = '5,"50.5"'  # quoted: numpy's reader unquotes it, pyarrow is told of no quote
    source = reader.CsvSource(io.BytesIO(("time,a\n" + "\n".join(lines) + "\n").encode()), "q.csv")
    assert source._arrow is not None and source._arrow.on
    log = source.log()
    assert log.arrays["a"].tolist() == [k + 0.5 for k in range(100)]
    assert not source._arrow.on


def test_pyarrow_parses_a_large_log_and_not_a_small_one():
    small = reader.CsvSource(io.BytesIO(b"time,a\n0,1\n"), "s.csv")
    line = b"0.123456789,1.23456789e-5\n"
    big_text = b"time,a\n" + line * (reader.ARROW_BYTES // len(line) + 1)
    big = reader.CsvSource(io.BytesIO(big_text), "b.csv")
    assert small._arrow is None and big._arrow is not None
    log = big.log()
    assert big._arrow.on and log.arrays["a"].shape == (reader.ARROW_BYTES // len(line) + 1,)
    assert np.all(log.arrays["a"] == 1.23456789e-5)


def test_without_pyarrow_the_log_is_numpys(monkeypatch):
    monkeypatch.setitem(sys.modules, "pyarrow", None)  # as if not installed: importing it fails
    monkeypatch.setattr(reader, "ARROW_BYTES", 0)
    source = reader.CsvSource(io.BytesIO(b"time,a\n0,1\n0.5,2\n"), "x.csv")
    assert source._arrow is None and source.log().arrays["a"].tolist() == [1.0, 2.0]


@pytest.mark.parametrize("workers", [1, 2])
@pytest.mark.parametrize("cell, message", [
    ("nan", None),  # pyarrow reads it, but not finite: numpy's, which reads nan too
    ("", "a: not a number at sample 1234: an empty cell"),
    ("1e", "a: not a number at sample 1234: '1e'"),
    ('"7', 'row 1236 of the table (sample 1234): a stray quote (") in'),
])
def test_threads_report_the_first_error_as_numpy_does(monkeypatch, cell, message, workers):
    monkeypatch.setattr(reader, "ARROW_BYTES", 0)
    monkeypatch.setattr(reader, "BLOCK", 256)
    monkeypatch.setattr(reader, "PARALLEL_BYTES", 0 if workers > 1 else 1 << 60)
    monkeypatch.setattr(reader.os, "sched_getaffinity", lambda pid: set(range(workers)), raising=False)
    lines = [f"{k * 0.1:.17g},{k}" for k in range(3000)]
    lines[1234] = f"{1234 * 0.1:.17g},{cell}"
    lines[2000] = "1,2,3"  # a later error: not the one reported
    text = ("time,a\n" + "\n".join(lines) + "\n").encode()
    for read in (lambda: reader.read_csv_bytes(text, "x.csv"),
                 lambda: list(reader.CsvSource(io.BytesIO(text), "x.csv").blocks(["a"], 100))):
        with pytest.raises(LogError) as info:
            read()
        if message is None:  # the nan is read, the later row is the error
            assert "sample 2000" in str(info.value)
        else:
            assert str(info.value).startswith(f"x.csv: {message}")


@pytest.mark.parametrize("workers", [1, 2, 3])
def test_blocks_streamed_by_threads_are_the_whole_log(monkeypatch, workers):
    monkeypatch.setattr(reader, "ARROW_BYTES", 0)
    monkeypatch.setattr(reader, "BLOCK", 512)
    monkeypatch.setattr(reader, "PARALLEL_BYTES", 0)
    monkeypatch.setattr(reader.os, "sched_getaffinity", lambda pid: set(range(workers)), raising=False)
    rng = np.random.default_rng(4)
    data = rng.normal(size=(2000, 4)) * 10.0 ** rng.integers(-300, 300, size=(2000, 4))
    text = ("t,a.x,a.y,b\n" + "\n".join(",".join(repr(float(v)) for v in row) for row in data) + "\n").encode()
    source = reader.CsvSource(io.BytesIO(text), "x.csv")
    for rows in (1, 333, 5000):
        blocks = list(source.blocks(["b", "a.y"], rows))
        assert same_bits(np.concatenate([b["b"] for b in blocks]), data[:, 3])
        assert same_bits(np.concatenate([b["a.y"] for b in blocks]), data[:, 2])
    assert source._arrow.on and same_bits(source.log().vectors["a"][1], data[:, 1:3])
