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

import math
import threading
from contextvars import ContextVar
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


class Arena:
    """The arrays a streamed log's chunk is checked into, reused chunk after chunk.

    Each chunk of a log scored in chunks (docs/streaming.md) is converted into as many new
    float64 arrays as it has channels, some 17 MB a chunk, and every page of them is a page
    fault when first written: as costly as the conversion itself. Within :meth:`chunk`,
    :func:`fresh` lends those arrays from one buffer instead, from its start again at each
    chunk; what a chunk asks beyond the buffer gets new arrays, and the buffer is made as
    large as the largest chunk's asks for the next. So whatever a chunk's arrays are used
    for must be done with before the next chunk is checked (the streamed scorer computes a
    chunk's signals, which never are such arrays, before it checks the next: it makes sure
    with :meth:`holds`).
    """

    ALIGN = 8
    """Each array starts at a multiple of this many values (64 bytes, a cache line)."""

    def __init__(self) -> None:
        self.buffer = np.empty(0)
        self.top = 0
        self.asked = 0

    def chunk(self) -> "_Lending":
        """``with arena.chunk():`` :func:`fresh` lends from the buffer, from its start."""
        if self.asked > self.buffer.size:
            self.buffer = np.empty(self.asked)
        self.top = self.asked = 0
        return _Lending(self)

    def take(self, shape: tuple[int, ...]) -> np.ndarray:
        """A float64 array of ``shape``, arbitrary values: lent from the buffer if it has room."""
        size = math.prod(shape)
        padded = -(-size // self.ALIGN) * self.ALIGN
        self.asked += padded
        if self.top + padded > self.buffer.size:
            return np.empty(shape)
        out = self.buffer[self.top:self.top + size].reshape(shape)
        self.top += padded
        return out

    def holds(self, a: np.ndarray) -> bool:
        """Whether ``a`` may be (a view of) memory this arena lends."""
        return bool(self.buffer.size) and np.may_share_memory(a, self.buffer)


class _Lending:
    __slots__ = ("arena", "token")

    def __init__(self, arena: Arena) -> None:
        self.arena = arena

    def __enter__(self) -> Arena:
        self.token = _lender.set(self.arena)
        return self.arena

    def __exit__(self, *exc: Any) -> None:
        _lender.reset(self.token)


_lender: ContextVar[Arena | None] = ContextVar("injurycli_arena", default=None)


def fresh(shape: tuple[int, ...]) -> np.ndarray:
    """``numpy.empty(shape)``, or lent by the :class:`Arena` whose :meth:`Arena.chunk` this
    is called within."""
    arena = _lender.get()
    return np.empty(shape) if arena is None else arena.take(shape)
