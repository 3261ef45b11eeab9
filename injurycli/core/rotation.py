"""Quaternion helpers: unit quaternions body -> world, time on axis 0."""

from __future__ import annotations

from typing import Callable, Union

import numpy as np

from injurycli.core import jit
from injurycli.core.errors import InputArrayError
from injurycli.core.workspace import work


def to_wxyz(q: np.ndarray, order: str, *, overwrite: bool = False,
            norm: np.ndarray | None = None) -> np.ndarray:
    """Return quaternions ``(N, 4)`` in ``wxyz`` order, normalised to unit length.

    Parameters
    ----------
    q : (N, 4) float
        Quaternions in ``order``.
    order : {"wxyz", "xyzw"}
    overwrite : bool
        Normalise ``q`` itself (a float array the caller owns) rather than a copy.
    norm : (N,) float, optional
        The rows' lengths, :func:`row_norm` of ``q``, when already known and checked (finite,
        non-zero; :func:`~injurycli.core.checks.check_quaternions`): used for ``wxyz``
        order, not computed again.

    Returns
    -------
    (N, 4) float
        Unit quaternions ``wxyz``; for many rows laid out component first (each
        component's N values contiguous, as :func:`rotate` reads them), unless ``overwrite``.

    Examples
    --------
    >>> to_wxyz(np.array([[0.0, 0.0, 0.0, 2.0]]), "xyzw")
    array([[1., 0., 0., 0.]])
    """
    if order not in ("wxyz", "xyzw"):
        raise InputArrayError(f"unknown quaternion order {order!r} (known: wxyz, xyzw)",
                              key="quaternion")
    permuted = order == "xyzw"
    if permuted:
        norm = None  # the lengths summed in wxyz order
        if overwrite or q.shape[0] <= SMALL_ROWS:
            q, overwrite, permuted = q[:, [3, 0, 1, 2]], True, False
    columns = [q[:, k] for k in ((3, 0, 1, 2) if permuted else range(4))]
    if norm is None:
        norm = _columns_norm(columns) if q.shape[0] > SMALL_ROWS else row_norm(q)
        if np.any(norm == 0) or not np.all(np.isfinite(norm)):
            raise InputArrayError("quaternions must be finite and non-zero", key="orientation")
    if overwrite or q.shape[0] <= SMALL_ROWS:
        return np.divide(q, norm[:, None], out=q if overwrite else None)
    out = np.empty((4, q.shape[0]))
    for k, column in enumerate(columns):
        np.divide(column, norm, out=out[k])
    return out.T


SMALL_ROWS = 1024
"""Up to this many rows (a monitor's step), arrays are handled whole, not a component at a time."""


def row_norm(a: np.ndarray) -> np.ndarray:
    """Length of each row of an (..., k) array, k <= 8: the arithmetic of
    ``numpy.linalg.norm(a, axis=-1)`` (squares summed left to right), a column at a time.

    Examples
    --------
    >>> row_norm(np.array([[3.0, 4.0], [0.0, 0.0]]))
    array([5., 0.])
    """
    if a.ndim == 2 and a.shape[1]:
        loop = _row_norm_loop.compiled(a.size)
        if loop is not None:
            out = np.empty(a.shape[0])
            loop(a, out)
            return out
    if a.size <= 4096 and a.shape[-1] < 8:  # few rows: one reduction (in order below 8), fewer calls
        return np.sqrt(np.add.reduce(a * a, axis=-1))
    if a.strides[-1] == a.itemsize and a.shape[-1] > 1:  # rows contiguous: squared in one pass, then added
        with work(1, a.size) as w:
            square = np.multiply(a, a, out=w.reshape(a.shape))
            total = np.add(square[..., 0], square[..., 1])
            for k in range(2, a.shape[-1]):
                total += square[..., k]
        return np.sqrt(total, out=total)
    return _columns_norm([a[..., k] for k in range(a.shape[-1])])


@jit.kernel
def _row_norm_loop(a, out):  # pragma: no cover - compiled
    """:func:`row_norm` of (N, k) rows, k >= 1, into ``out`` (N,): the squares added left to right."""
    for i in range(a.shape[0]):
        total = a[i, 0] * a[i, 0]
        for k in range(1, a.shape[1]):
            total += a[i, k] * a[i, k]
        out[i] = np.sqrt(total)


def _columns_norm(columns: list[np.ndarray]) -> np.ndarray:
    """:func:`row_norm` of the rows whose components are ``columns`` (each (...,)), in order."""
    total = columns[0] * columns[0]
    with work(1, total.size) as w:
        square = w.reshape(total.shape)
        for c in columns[1:]:
            total += np.multiply(c, c, out=square)
    return np.sqrt(total, out=total)


def rotate(q_wxyz: np.ndarray, v: np.ndarray, out: np.ndarray | None = None) -> np.ndarray:
    """Rotate vectors from the body frame to the world frame.

    Parameters
    ----------
    q_wxyz : (N, 4) float
        Unit quaternions body -> world, ``wxyz``.
    v : (3,) or (N, 3) float
        Vectors in the body frame.
    out : (N, 3) float, optional
        Where to write the result, in any layout (``numpy.empty((3, N)).T`` for each
        component's values contiguous); default a new C-ordered array.

    Returns
    -------
    (N, 3) float
        The vectors in the world frame (``out`` if given).

    Examples
    --------
    A quarter turn about z takes x to y:

    >>> s = np.sqrt(0.5)
    >>> np.round(rotate(np.array([[s, 0, 0, s]]), np.array([1.0, 0, 0])), 12) + 0.0
    array([[0., 1., 0.]])
    """
    # v + 2 (w (u x v) + u x (u x v)), u the vector part, in :func:`cross`'s arithmetic, a
    # component at a time (long runs instead of rows of three). Terms with a zero component of
    # a constant v (a bone's axis (0, 0, 1)) are left out: x * 0 is a zero, which adds nothing
    # to a sum but its sign, and x * 1 is x; signs are carried beside the values (-a + b is
    # -(a - b) exactly). Every non-zero result is the same double.
    v = np.asarray(v, dtype=float)
    vk = [_constant(float(c)) for c in v] if v.ndim == 1 else [(v[:, k], False) for k in range(3)]
    w, u = (q_wxyz[:, 0], False), [(q_wxyz[:, k], False) for k in (1, 2, 3)]
    out = np.empty((q_wxyz.shape[0], 3)) if out is None else out
    with work(_ROTATE_TEMPORARIES, q_wxyz.shape[0]) as temporaries:
        new = iter(temporaries).__next__  # a row for each intermediate result
        uv = _cross_terms(u, vk, new)
        c = _cross_terms(u, uv, new)
        for k in range(3):
            (inner, negative), (vee, vee_negative) = _plus(_times(w, uv[k], new), c[k], new), vk[k]
            vee = -vee if vee_negative and vee is not None else vee  # a constant's sign (arrays carry none)
            if inner is None:
                out[:, k] = 0.0 if vee is None else vee
            elif vee is None:
                np.multiply(inner, -2.0 if negative else 2.0, out=out[:, k])
            else:
                (np.subtract if negative else np.add)(vee, np.multiply(inner, 2.0, out=new()), out=out[:, k])
    return out


_ROTATE_TEMPORARIES = 27
"""The most intermediate results :func:`rotate` makes: 3 for each component of u x v and of
u x (u x v), 3 for each of the result's."""


Term = tuple[Union[np.ndarray, float, None], bool]
"""A component in :func:`rotate`: ((N,) values, a constant >= 0, or None for an exact zero;
whether it is their negative)."""

_ZERO: Term = (None, False)


def _constant(x: float) -> Term:
    return _ZERO if x == 0.0 else (abs(x), x < 0.0)


def _times(a: Term, b: Term, new: Callable[[], np.ndarray]) -> Term:
    if a[0] is None or b[0] is None:
        return _ZERO
    negative = a[1] != b[1]
    if b[0].__class__ is float and b[0] == 1.0:
        return a[0], negative
    return np.multiply(a[0], b[0], out=new()), negative


def _plus(a: Term, b: Term, new: Callable[[], np.ndarray]) -> Term:
    if a[0] is None or b[0] is None:
        return b if a[0] is None else a
    return (np.add if a[1] == b[1] else np.subtract)(a[0], b[0], out=new()), a[1]


def _cross_terms(a: list[Term], b: list[Term], new: Callable[[], np.ndarray]) -> list[Term]:
    """The components of a x b in :func:`cross`'s arithmetic (``a1 b2 - a2 b1``, ...), each
    intermediate result in an array from ``new()``."""
    out = []
    for i, j in ((1, 2), (2, 0), (0, 1)):
        second, negative = _times(a[j], b[i], new)
        out.append(_plus(_times(a[i], b[j], new), (second, not negative), new))
    return out


def rotation_form(v: np.ndarray) -> np.ndarray:
    """The quadratic form that rotates body vectors ``v`` (K, 3): (K, 3, 10).

    For a unit quaternion q = (w, x, y, z), ``R(q) v`` is quadratic in q: a sum
    over the ten products ``q[a] q[b]``, a <= b (:data:`PAIRS`), with these
    coefficients. It is :func:`rotate` to rounding, as one product for many
    quaternions and vectors (:func:`rotate_by_form`).
    """
    v = np.asarray(v, dtype=float).reshape(-1, 3)
    form = np.zeros((v.shape[0], 3, len(PAIRS[0])))
    basis = np.eye(4)
    for p, (a, b) in enumerate(zip(*PAIRS)):
        # The polarised rotation of v: q_a q_b's coefficient, both orders when a != b.
        both = _sandwich(basis[a], basis[b], v) + _sandwich(basis[b], basis[a], v)
        form[:, :, p] = both if a != b else 0.5 * both
    return form


PAIRS = np.triu_indices(4)
"""The component pairs (a, b), a <= b, of the products a :func:`rotation_form` weighs."""


def _sandwich(p: np.ndarray, q: np.ndarray, v: np.ndarray) -> np.ndarray:
    """The vector part of p (0, v) q*, for quaternions p, q (4,) and vectors v (K, 3)."""
    def mul(a: np.ndarray, b: np.ndarray) -> np.ndarray:
        w1, x1 = a[..., :1], a[..., 1:]
        w2, x2 = b[..., :1], b[..., 1:]
        return np.concatenate([w1 * w2 - np.sum(x1 * x2, axis=-1, keepdims=True),
                               w1 * x2 + w2 * x1 + np.cross(x1, x2)], axis=-1)
    pure = np.concatenate([np.zeros((v.shape[0], 1)), v], axis=1)
    conj = q * np.array([1.0, -1.0, -1.0, -1.0])
    return mul(mul(np.broadcast_to(p, pure.shape), pure), np.broadcast_to(conj, pure.shape))[:, 1:]


def rotate_by_form(q_wxyz: np.ndarray, form: np.ndarray) -> np.ndarray:
    """Rotate by unit quaternions, component first (4, K, N), the body vectors whose
    :func:`rotation_form` is ``form`` (K, 3, 10): (K, N, 3), world frame.

    Examples
    --------
    >>> s = np.sqrt(0.5)
    >>> q = np.array([s, 0, 0, s]).reshape(4, 1, 1)
    >>> np.round(rotate_by_form(q, rotation_form([1.0, 0, 0])), 12) + 0.0
    array([[[0., 1., 0.]]])
    """
    products = q_wxyz[PAIRS[0]] * q_wxyz[PAIRS[1]]  # (10, K, N)
    return np.matmul(form, products.transpose(1, 0, 2)).transpose(0, 2, 1)


def cross(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Row-wise cross product of (N, 3) arrays: :func:`numpy.cross`'s arithmetic, less overhead.

    Examples
    --------
    >>> cross(np.array([[1.0, 0, 0]]), np.array([[0, 1.0, 0]]))
    array([[0., 0., 1.]])
    """
    a0, a1, a2 = a[:, 0], a[:, 1], a[:, 2]
    b0, b1, b2 = b[:, 0], b[:, 1], b[:, 2]
    out = np.empty(np.broadcast_shapes(a.shape, b.shape))
    np.subtract(a1 * b2, a2 * b1, out=out[:, 0])
    np.subtract(a2 * b0, a0 * b2, out=out[:, 1])
    np.subtract(a0 * b1, a1 * b0, out=out[:, 2])
    return out
