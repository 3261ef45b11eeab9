"""The kernels' work arrays: nested blocks never overlap, space is given back, and no result
of a kernel is a work array (a later call would overwrite it)."""

from __future__ import annotations

import numpy as np

from injurycli.core import workspace
from injurycli.core.measures import planar_of, row_dot
from injurycli.core.rotation import rotate, row_norm
from injurycli.core.window import cumulative_integral, window_max_rows
from injurycli.core.workspace import work


def test_nested_blocks_do_not_overlap_and_space_is_given_back():
    with work(1, 100_000):  # the thread's buffer made large enough for the blocks below
        pass
    with work(2, 10_000) as outer:
        with work(3, 10_000) as inner:
            assert not np.shares_memory(outer, inner)
            outer[...] = 1.0
            inner[...] = 2.0
            assert (outer == 1.0).all()
        with work(3, 10_000) as again:
            assert np.shares_memory(again, inner)  # the inner block's space, lent again
    with work(2, 10_000) as first:
        assert np.shares_memory(first, outer)


def test_requests_past_the_pool_get_their_own_arrays():
    n = workspace.POOL_BYTES // 8 + 1
    with work(1, 10_000) as small, work(1, n) as big:
        assert big.shape == (1, n) and not np.shares_memory(small, big)


def test_kernel_results_survive_later_calls():
    rng = np.random.default_rng(3)
    a, b = rng.normal(size=(20_000, 3)), rng.normal(size=(20_000, 3))
    q = rng.normal(size=(20_000, 4))
    q /= np.linalg.norm(q, axis=1, keepdims=True)
    t = np.arange(20_000) * 1e-4
    results = [row_norm(a), row_dot(a, b), rotate(q, np.array([0.0, 0.0, 1.0])), planar_of(2.0, a, b),
               cumulative_integral(t, a[:, 0])]
    copies = [r.copy() for r in results]
    for _ in range(2):  # the same kernels again, on other values, reusing the work arrays
        row_norm(b), row_dot(b, a), rotate(q[::-1], np.array([1.0, 0.0, 0.0])), planar_of(3.0, b, a)
        window_max_rows(t, b.T, 0.003)
    for r, c in zip(results, copies):
        np.testing.assert_array_equal(r, c)
    np.testing.assert_array_equal(results[0], np.linalg.norm(a, axis=1))


def test_an_arena_lends_each_chunk_the_same_memory_and_grows_for_the_next():
    arena = workspace.Arena()
    with arena.chunk():
        a = workspace.fresh((100, 3))  # the first chunk: nothing to lend yet, new arrays
        b = workspace.fresh((100,))
    assert not arena.holds(a) and not np.shares_memory(a, b)
    with arena.chunk():  # made as large as the first chunk asked
        c, d = workspace.fresh((100, 3)), workspace.fresh((100,))
        e = workspace.fresh((50, 4))  # beyond it: its own array
        c[...], d[...] = 1.0, 2.0
        assert arena.holds(c) and arena.holds(d) and not arena.holds(e)
        assert not np.shares_memory(c, d) and (c == 1.0).all()
        assert c.ctypes.data % 64 == d.ctypes.data % 64  # each starts on a cache line of the buffer
    with arena.chunk():  # a buffer with room for all three now
        grown = workspace.fresh((100, 3))
        assert not np.shares_memory(grown, c)
        assert arena.holds(workspace.fresh((100,))) and arena.holds(workspace.fresh((50, 4)))
    with arena.chunk():  # and from its start again
        assert np.shares_memory(workspace.fresh((100, 3)), grown)
    outside = workspace.fresh((100, 3))  # outside a chunk: new arrays
    assert not arena.holds(outside) and outside.shape == (100, 3)
