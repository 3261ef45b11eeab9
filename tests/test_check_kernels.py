"""The channel checks in one pass (core/checks.py): converted, scaled and judged by their largest
magnitude, compiled or with numpy, they give what converting, then checking every sample, then
scaling and checking every sample gives: the same numbers bit for bit and the same first error."""

from __future__ import annotations

import re

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings, strategies as st
from hypothesis.extra.numpy import arrays

from injurycli.core.checks import check_quaternions, check_series
from injurycli.core.errors import InputArrayError
from injurycli.core.plausible import UNITS, bounds

SPECIAL = [np.nan, np.inf, -np.inf, 0.0, -0.0, 1e7, -1e7, 1.0000001e7, 1e9, 3e38, 1e300, 5e-324]


def sample(i: int, time: np.ndarray) -> str:
    return f"sample {i} (t = {time[i]:.6g} s)"


def reference(value: np.ndarray, time: np.ndarray, key: str, quantity: str | None, factor: float) -> np.ndarray:
    """The check written out sample by sample: each value converted to float64, the first row
    with a non-finite value named, then scaled to SI and the first row past the bound named
    with its largest component (docs/model.md §9)."""
    arr = np.array([[float(x) for x in row] for row in value.tolist()]).reshape(value.shape)
    for i, row in enumerate(arr):
        for x in row:
            if not np.isfinite(x):
                raise InputArrayError(f"not finite ({x}) at {sample(i, time)}", key=key)
    arr = arr * factor
    if quantity is not None:
        limit = bounds()[quantity]
        for i, row in enumerate(arr):
            if any(abs(x) > limit for x in row):
                x = row[int(np.argmax(np.abs(row)))]
                unit = UNITS[quantity]
                raise InputArrayError(f"implausible {quantity} {x:.6g} {unit} at {sample(i, time)}: beyond the "
                                      f"bound of {limit:g} {unit} (criteria data, [plausibility])", key=key)
    return arr


def outcome(fn, *args, **kwargs):  # noqa: ANN001, ANN201
    try:
        return fn(*args, **kwargs)
    except InputArrayError as exc:
        return str(exc)


def values(dtype: str) -> st.SearchStrategy[np.ndarray]:
    if dtype.lstrip("<>").startswith("i"):
        elements = st.integers(-2 ** 15, 2 ** 15 - 1)
    else:
        width = 32 if dtype.endswith("4") else 64
        special = SPECIAL if width == 64 else [float(np.float32(x)) for x in SPECIAL if not abs(x) < np.inf
                                               or abs(x) < float(np.finfo(np.float32).max)]
        elements = st.one_of(st.floats(-1e3, 1e3, width=width), st.sampled_from(special))
    return arrays(np.dtype(dtype), st.tuples(st.integers(0, 40), st.sampled_from([3, 4])), elements=elements)


@settings(max_examples=300, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(st.sampled_from(["<f4", "<f8", ">f8", ">f4", "<i2"]).flatmap(values),
       st.sampled_from([None, "acceleration", "force"]), st.sampled_from([1.0, 1e-3, 9.80665, 1e3, 4.4482216152605]),
       st.booleans(), st.booleans())
def test_a_channel_is_converted_and_checked_as_sample_by_sample(jit_mode, value, quantity, factor, copy, strided):
    factor = factor if quantity is not None else 1.0
    if strided:  # a view of every other column: not contiguous
        value = np.repeat(value, 2, axis=1)[:, ::2]
    time = np.arange(value.shape[0]) * 0.25 + 0.125
    given = value.copy()
    got = outcome(check_series, value, value.shape[1], time, "bodies/head/acceleration", copy=copy,
                  quantity=quantity, factor=factor)
    want = outcome(reference, given, time, "bodies/head/acceleration", quantity, factor)
    if isinstance(want, str):
        assert got == want
        return
    assert isinstance(got, np.ndarray) and got.dtype == np.float64 and got.shape == value.shape
    assert got.tobytes() == want.tobytes()
    if copy or value.dtype != np.float64:
        assert np.array_equal(value, given, equal_nan=True) and not np.shares_memory(got, value)
    elif factor == 1.0:
        assert got is value  # a float64 channel in SI is itself the checked one


@pytest.mark.parametrize("dtype", [np.float32, np.float64])
def test_the_first_bad_sample_of_a_long_channel_is_named(jit_mode, dtype):
    n = 5000
    time = np.arange(n) * 1e-3
    clean = np.tile(np.array([1.0, -2.0, 3.0], dtype=dtype), (n, 1))
    assert check_series(clean, 3, time, "a", quantity="acceleration", factor=9.80665).tobytes() == (
        clean.astype(float) * 9.80665).tobytes()
    for at, bad, message in [
        (4321, np.nan, "not finite (nan) at sample 4321 (t = 4.321 s)"),
        (17, -np.inf, "not finite (-inf) at sample 17 (t = 0.017 s)"),
        (4999, 2e6, "implausible acceleration 1.96133e+07 m/s² at sample 4999 (t = 4.999 s)"),
    ]:
        value = clean.copy()
        value[at, 1] = bad
        value[at + 1 if at + 1 < n else 0, 2] = np.nan if bad == 2e6 else 3.0  # a later NaN: still the NaN first
        with pytest.raises(InputArrayError) as err:
            check_series(value, 3, time, "a", quantity="acceleration", factor=9.80665)
        if bad == 2e6:
            assert "not finite (nan) at sample 0" in str(err.value)
        else:
            assert message in str(err.value)


def norms(q: np.ndarray) -> np.ndarray:
    """Each row's length, the squares summed left to right, written out."""
    return np.array([np.sqrt(((a * a + b * b) + c * c) + d * d) for a, b, c, d in q.tolist()])


@settings(max_examples=200, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(arrays(np.float64, st.tuples(st.integers(0, 30), st.just(4)),
              elements=st.one_of(st.floats(-1.0, 1.0), st.sampled_from([0.0, 1.0, 2.5, 1e155, -1e200]))),
       st.booleans())
def test_quaternion_lengths_are_the_rows_norms_and_the_first_bad_row_is_named(jit_mode, raw, unit):
    q = raw / norms(raw)[:, None] if unit and raw.size and np.all(norms(raw) > 1e-3) and np.all(
        np.isfinite(norms(raw))) else raw
    time = np.arange(q.shape[0]) * 0.5
    with np.errstate(over="ignore"):
        lengths = norms(q)
    far = np.flatnonzero(np.abs(lengths - 1.0) > 0.01)
    if far.size:
        i = int(far[0])
        size = f"{lengths[i]:.6g}" if not np.any(np.abs(q[i]) > 2.0) else \
            f"more than 2, a component {q[i][np.argmax(np.abs(q[i]))]:.6g}"
        with pytest.raises(InputArrayError, match=re.escape(f"(|q| = {size}) at sample {i} ")):
            check_quaternions(q, time, "o")
    else:
        assert check_quaternions(q, time, "o").tobytes() == lengths.tobytes()
