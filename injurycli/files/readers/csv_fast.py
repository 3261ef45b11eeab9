"""A compiled parser for the plainest CSV samples (the ``fast`` extra, numba; docs/extending.md, "CSV").

Most exports write every number the same plain way: ``-12.3456789``, ``1.5e-05``, a
delimiter between cells and a line break after each row. Such a block of samples is parsed
here in one compiled pass straight into the log's arrays, without the tokenising, the
column buffers and the copies that a general reader needs. A number is taken only when its
float64 is certainly the correctly rounded one, as numpy's reader (and pyarrow's) make it:
its significant digits, as an integer ``w``, are at most 2**53 and its power of ten ``e``
is within [-22, 22]; both ``w`` and ``10**|e|`` are then exact doubles, and one IEEE
multiplication or division of them is the correctly rounded value of the decimal (Clinger's
fast path). Anything else (more digits, a larger exponent, a space, a quote, ``nan``, a
short or long row, any other byte) stops the block, which the general reader then parses
and, if need be, diagnoses: the numbers and the errors are the same either way
(``tests/test_csv_fast.py``).
"""

from __future__ import annotations

import numpy as np

from injurycli.core import jit

POW10 = 10.0 ** np.arange(23)
"""The powers of ten that are exact doubles, 1e0 to 1e22."""
MAX_MANTISSA = 1 << 53
"""Significant digits (as an integer) an exact double holds."""


@jit.kernel
def fill_rows(text, delimiter, point, out, base, stride, row, stop, pow10):  # pragma: no cover - compiled
    """Parse ``text`` (uint8 (n,), ending with a line break: whole lines of ``base.size``
    plain numbers, with a decimal point ``.`` or ``point``, blank lines skipped) into ``out``
    (float64, flat): column ``j`` of sample ``r`` (from ``row``) at ``out[base[j] + r * stride[j]]``.
    The number of samples written, or -1 at the first byte that is not a plain number, a
    ``delimiter`` or a line break where one is expected, or at a sample past ``stop``."""
    n = text.size
    width = base.size
    i = 0
    first = row
    while i < n:  # a line; every scan below stops at the last line break at the latest
        c = text[i]
        if c == 10:  # a blank line
            i += 1
            continue
        if c == 13 and text[i + 1] == 10:
            i += 2
            continue
        if row >= stop:
            return -1
        for j in range(width):
            c = text[i]
            negative = c == 45
            if negative or c == 43:
                i += 1
                c = text[i]
            start = i
            while c == 48:  # leading zeros
                i += 1
                c = text[i]
            w = 0
            lead = i
            while 48 <= c <= 57:
                w = w * 10 + (c - 48)
                i += 1
                c = text[i]
            significant = i - lead
            digits = i - start
            exponent = 0
            if c == 46 or c == point:
                i += 1
                c = text[i]
                fraction = i
                if significant == 0:
                    while c == 48:
                        i += 1
                        c = text[i]
                lead = i
                while 48 <= c <= 57:
                    w = w * 10 + (c - 48)
                    i += 1
                    c = text[i]
                significant += i - lead
                digits += i - fraction
                exponent = fraction - i
            if digits == 0 or significant > 16 or w > 9007199254740992:  # w is then exact (< 2**53)
                return -1
            if c == 101 or c == 69:
                i += 1
                c = text[i]
                below = c == 45
                if below or c == 43:
                    i += 1
                    c = text[i]
                e = 0
                at = i
                while 48 <= c <= 57 and i - at < 4:
                    e = e * 10 + (c - 48)
                    i += 1
                    c = text[i]
                if i == at or 48 <= c <= 57:
                    return -1
                exponent += -e if below else e
            if exponent < -22 or exponent > 22:
                return -1
            value = float(w)
            if exponent < 0:
                value = value / pow10[-exponent]
            else:
                value = value * pow10[exponent]
            out[base[j] + row * stride[j]] = -value if negative else value
            if j < width - 1:
                if c != delimiter:
                    return -1
                i += 1
        if c == 13:
            i += 1
            c = text[i]
        if c != 10:
            return -1
        i += 1
        row += 1
    return row - first


class FastParser:
    """The compiled parser set up for a log's blocks.

    Parameters
    ----------
    loop : callable
        :func:`fill_rows` compiled.
    delimiter : str
        The log's delimiter; with ``;`` or tab, a decimal comma is read as a point.
    """

    def __init__(self, loop, delimiter: str) -> None:
        self.on = True
        """False once a block it stopped at was another reader's: that reader parses the rest."""
        self._loop = loop
        self._delimiter = ord(delimiter)
        self._point = ord("," if delimiter != "," else ".")

    def fill(self, block: bytes, out: np.ndarray, base: np.ndarray, stride: np.ndarray, row: int, stop: int
             ) -> int | None:
        """Parse a block of whole lines into ``out`` (flat float64) as :func:`fill_rows` lays
        it out, from sample ``row``, at most up to ``stop``: its samples, or None if a byte of
        it is not plain numbers (``out`` is then partly written)."""
        if not block.endswith(b"\n"):  # the log's last line
            if not block or block.endswith(b"\r"):
                return None  # no line, or a lone carriage return: another reader's to judge
            block += b"\n"
        count = self._loop(np.frombuffer(block, np.uint8), self._delimiter, self._point, out, base, stride,
                           row, stop, POW10)
        return None if count < 0 else int(count)

    def table(self, block: bytes, width: int, lines: int) -> np.ndarray | None:
        """A block of ``lines`` lines as a (samples, width) table, or None (:meth:`fill`)."""
        table = np.empty((lines, width))
        columns = np.arange(width)
        count = self.fill(block, table.reshape(-1), columns, np.full(width, width), 0, lines)
        return None if count is None else table[:count]


CELL_WEIGHT = 4
"""What parsing a cell weighs against a value of the scoring's kernels in deciding whether
numba is worth loading (:data:`injurycli.core.jit.MIN_VALUES`): pyarrow's reader spends about
70 ns of CPU on a cell and numpy's about 130 ns, the compiled parser about 35 ns (a 204 MB log
of 20.8 million cells), a saving two to five times a window value's. So a CSV log of about
85 MB or more (8.4 million cells) loads numba for its parsing alone; a smaller one of
:data:`~injurycli.files.readers.csv.FAST_BYTES` or more is parsed compiled where numba is
loaded already."""


def fast_parser(delimiter: str, cells: int) -> FastParser | None:
    """The compiled parser for a log of about ``cells`` numbers, or None where it is not worth
    loading numba for it (:func:`injurycli.core.jit.worth`, the cells weighed by
    :data:`CELL_WEIGHT`) or numba is not installed."""
    loop = fill_rows.compiled(cells * CELL_WEIGHT)
    return None if loop is None else FastParser(loop, delimiter)
