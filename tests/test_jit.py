"""The compiled-kernel switch (core/jit.py): when numba is used, and that a compiled loop gives
numpy's result bit for bit when it does the same operations in the same order."""

from __future__ import annotations

import sys

import numpy as np
import pytest
from hypothesis import HealthCheck, example, given, settings, strategies as st
from hypothesis.extra.numpy import arrays

from injurycli.core import jit


@jit.kernel
def _running_sum(a, out):
    if a.size == 0:
        return
    s = a[0]  # as numpy.cumsum: the first sum is the first value (0.0 + -0.0 would be +0.0)
    out[0] = s
    for i in range(1, a.size):
        s += a[i]
        out[i] = s


def running_sum(a: np.ndarray) -> np.ndarray:
    loop = _running_sum.compiled(a.size)
    if loop is None:
        return np.cumsum(a)
    out = np.empty_like(a)
    loop(a, out)
    return out


@pytest.mark.parametrize("value, expected", [("0", "never"), ("1", "always"), ("auto", "auto"),
                                             (" AUTO ", "auto"), ("", "auto"), ("yes", "auto")])
def test_the_environment_variable_sets_the_mode(monkeypatch, value, expected):
    monkeypatch.setenv("INJURYCLI_JIT", value)
    assert jit.mode() == expected


def test_unset_means_auto(monkeypatch):
    monkeypatch.delenv("INJURYCLI_JIT", raising=False)
    assert jit.mode() == "auto"


def test_auto_compiles_only_from_the_threshold(monkeypatch):
    pytest.importorskip("numba")
    monkeypatch.delenv("INJURYCLI_JIT", raising=False)
    monkeypatch.setattr(jit, "_numba", None)  # not loaded yet (it is imported again, from sys.modules)
    monkeypatch.setattr(jit, "_spent", 0)
    assert not jit.worth(jit.MIN_VALUES - 1) and not jit.worth(jit.MIN_LOADED) and jit._numba is None
    assert jit.worth(jit.MIN_VALUES)
    assert jit._numba is not None  # loaded now: a smaller kernel's own load is all it must repay
    assert jit.worth(jit.MIN_LOADED) and not jit.worth(jit.MIN_LOADED - 1)
    monkeypatch.setenv("INJURYCLI_JIT", "0")
    assert not jit.worth(1 << 40)
    monkeypatch.setenv("INJURYCLI_JIT", "1")
    assert jit.worth(1)


def test_many_small_kernels_load_numba_once_they_have_spent_what_loading_costs(monkeypatch):
    pytest.importorskip("numba")
    monkeypatch.delenv("INJURYCLI_JIT", raising=False)
    monkeypatch.setattr(jit, "_numba", None)
    monkeypatch.setattr(jit, "_spent", 0)
    call = jit.MIN_VALUES - 1  # each too small to repay loading numba by itself
    calls = -(-jit.LOAD_AFTER // call)  # ceil: the call that reaches LOAD_AFTER
    for _ in range(calls - 1):
        assert not jit.worth(call)
    assert jit._numba is None and jit._spent == (calls - 1) * call < jit.LOAD_AFTER
    assert jit.worth(call) and jit._numba is not None
    spent = jit._spent
    assert jit.worth(jit.MIN_LOADED) and not jit.worth(jit.MIN_LOADED - 1)
    assert jit._spent == spent  # loaded: nothing more is counted


def test_without_numba_every_kernel_falls_back_to_numpy(monkeypatch):
    monkeypatch.setattr(jit, "_numba", None)
    monkeypatch.setattr(jit, "_missing", False)
    monkeypatch.setitem(sys.modules, "numba", None)  # as if not installed: importing it fails
    monkeypatch.setenv("INJURYCLI_JIT", "1")
    assert not jit.available() and not jit.worth(1 << 30) and not jit.wanted()
    kernel = jit.kernel(_running_sum.fn)
    assert kernel.compiled(1 << 30) is None


@pytest.mark.parametrize("value", ["0", "1", "auto"])
def test_work_that_wants_compiled_kernels_has_them_wherever_numba_may_run(monkeypatch, value):
    # a monitor's steps: numba loaded by the monitor's construction in auto mode, whatever the size
    pytest.importorskip("numba")
    monkeypatch.setenv("INJURYCLI_JIT", value)
    monkeypatch.setattr(jit, "_numba", None)  # not loaded yet
    monkeypatch.setattr(jit, "_spent", 0)
    assert jit.wanted() == (value != "0") == (jit._numba is not None)
    assert jit.wanted() == jit.worth(jit.MIN_VALUES)  # what a kernel big enough alone is given
    if value != "0":
        assert _running_sum.loop() is _running_sum.compiled(jit.MIN_VALUES)


# jit_mode sets an environment variable once for all of a test's examples, as intended
@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(arrays(np.float64, st.integers(0, 300),
              elements=st.floats(-1e300, 1e300, allow_nan=False, allow_infinity=False)))
@example(np.array([-0.0, 1.0]))  # a signed zero first: the loop must start from it, as cumsum does
def test_a_compiled_loop_equals_its_numpy_reference_bit_for_bit(jit_mode, a):
    assert (_running_sum.compiled(a.size) is None) == (jit_mode == "numpy")
    expected = np.cumsum(a)  # sequential, like the loop
    assert running_sum(a).tobytes() == expected.tobytes()


def test_compiled_kernels_are_compiled_once_and_shared(monkeypatch):
    pytest.importorskip("numba")
    monkeypatch.setenv("INJURYCLI_JIT", "1")
    assert _running_sum.compiled(1) is _running_sum.compiled(10)


def test_within_parts_a_kernel_decides_by_the_whole(monkeypatch):
    """A chunk of a log scored in chunks is compiled as the whole log's kernel would be: by
    the values of all the parts, also in a thread started in a copy of the context."""
    import contextvars
    import threading

    pytest.importorskip("numba")
    monkeypatch.delenv("INJURYCLI_JIT", raising=False)
    monkeypatch.setattr(jit, "MIN_LOADED", jit.MIN_VALUES)  # the parts alone decide here
    part = jit.MIN_VALUES // 8
    assert _running_sum.compiled(part) is None
    with jit.parts(8):
        assert _running_sum.compiled(part) is not None
        assert _running_sum.compiled(part - 1) is None  # 8 parts of one value fewer: below
        seen = []
        context = contextvars.copy_context()
        worker = threading.Thread(target=context.run, args=(lambda: seen.append(_running_sum.compiled(part)),))
        worker.start()
        worker.join()
        assert seen[0] is not None
    assert _running_sum.compiled(part) is None  # the context ends with the block
    with jit.parts(0.5):  # never fewer values than the part's own
        assert _running_sum.compiled(part) is None
