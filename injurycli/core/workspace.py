"""Work arrays for the kernels' temporaries, reused from call to call (one stack per thread).

A temporary of a few hundred kB that numpy allocates afresh is mapped from the system
each time, and every page of it is a page fault when first written: for the signals of
a 40,000-sample log that costs as much as the arithmetic. The kernels (row lengths,
rotations, dot products, window sums) take their temporaries from here instead: a
block of :class:`work` lends a view of a buffer kept for the thread, nested blocks
lend the space after it, and the space is given back when the block ends. Nothing lent
may outlive its block (no result is ever a work array). Requests beyond
:data:`POOL_BYTES` get new arrays, so a huge log does not keep a huge buffer.
"""

from __future__ import annotations

import threading
from typing import Any

import numpy as np

POOL_BYTES = 16 << 20
"""The most a thread's work buffer holds, bytes."""

SMALL = 4096
"""Requests of fewer values get new arrays (a monitor's step: no pages to save)."""

_local = threading.local()


class work:
    """``with work(rows, n) as w:`` a (rows, n) float64 array of arbitrary values, valid
    inside the block only.

    Examples
    --------
    >>> with work(2, 5000) as w:
    ...     w[0] = 1.0; w[1] = 2.0
    ...     float((w[0] + w[1]).sum())
    15000.0
    """

    __slots__ = ("rows", "n", "top")

    def __init__(self, rows: int, n: int) -> None:
        self.rows, self.n, self.top = rows, n, -1

    def __enter__(self) -> np.ndarray:
        size = self.rows * self.n
        if size < SMALL or 8 * size > POOL_BYTES:
            return np.empty((self.rows, self.n))
        state = getattr(_local, "state", None)
        if state is None:
            state = _local.state = [np.empty(0), 0]  # the buffer, the first value not lent
        buffer, top = state
        if top + size > buffer.size:
            if top:  # the buffer is lent out: this block gets its own array
                return np.empty((self.rows, self.n))
            buffer = state[0] = np.empty(min(2 * size, POOL_BYTES // 8))
        self.top = top
        state[1] = top + size
        return buffer[top:top + size].reshape(self.rows, self.n)

    def __exit__(self, *exc: Any) -> None:
        if self.top >= 0:
            _local.state[1] = self.top
