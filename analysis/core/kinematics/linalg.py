"""Stacked small linear algebra on time series of 3-vectors and 3x3 matrices.

Shapes: ``d`` (N, 3, 3) rotation matrices (one per sample), ``v`` (N, 3) vectors, ``a`` (3,) a
constant vector. These are the per-sample products of eqs. 1-3 written as single einsum/BLAS
calls (no per-sample Python loops, no (N, 3, 3) x (N, 3, 3) chains where a matrix-vector
product suffices). :func:`row_norms` and :func:`finite_rows` are NumPy's own
``np.linalg.norm(v, axis=-1)`` and ``np.isfinite(x).all(axis=1)``, bit for bit, written column by
column: NumPy reduces a row of three values in a slow strided loop (a 1-h recording's
460,800 rows: about 8 ms a call, against 2 ms and 0.5 ms here; issue 26). :func:`cross3` is
``np.cross`` of 3-vectors, bit for bit, without its axis handling (about 15 us a call, which
the axis estimators' iterations make thousands of times).
"""

from __future__ import annotations

import numpy as np

__all__ = ["mv", "mtv", "gemv", "rowdot", "mtm", "row_norms", "finite_rows", "cross3"]

#: widest row summed column by column (NumPy sums fewer than 8 values in order; wider rows
#: are left to it)
_MAX_COLUMNS = 4
#: widest row tested column by column (a wider one is left to NumPy's reduction)
_MAX_FINITE_COLUMNS = 16


def mv(d: np.ndarray, v: np.ndarray) -> np.ndarray:
    """Stacked matrix-vector products ``d[k] @ v[k]`` ((N,3,3), (N,3) -> (N,3))."""
    return np.einsum("kij,kj->ki", d, v)


def mtv(d: np.ndarray, v: np.ndarray) -> np.ndarray:
    """Stacked transposed products ``d[k].T @ v[k]`` ((N,3,3), (N,3) -> (N,3))."""
    return np.einsum("kji,kj->ki", d, v)


def gemv(d: np.ndarray, a: np.ndarray) -> np.ndarray:
    """``d[k] @ a`` for one constant vector a ((N,3,3), (3,) -> (N,3)), as one BLAS product."""
    d = np.ascontiguousarray(d, dtype=float)
    return (d.reshape(-1, 3) @ np.asarray(a, dtype=float)).reshape(-1, 3)


def rowdot(u: np.ndarray, v: np.ndarray) -> np.ndarray:
    """Per-row dot products ((N,3), (N,3) -> (N,))."""
    return np.einsum("ki,ki->k", u, v)


def mtm(d: np.ndarray, e: np.ndarray) -> np.ndarray:
    """Stacked ``d[k].T @ e[k]`` ((N,3,3), (N,3,3) -> (N,3,3))."""
    return np.matmul(np.swapaxes(d, 1, 2), e)


def row_norms(v: np.ndarray, keepdims: bool = False) -> np.ndarray:
    """Euclidean norm of each row, ``(N, k) -> (N,)`` (``(N, 1)`` with ``keepdims``): equal,
    bit for bit, to ``np.linalg.norm(v, axis=-1)``, whose sum over a row of at most 4 values
    runs in column order (``(v0^2 + v1^2) + v2^2``); other shapes and dtypes are passed to it.

    >>> row_norms(np.array([[3.0, 4.0, 0.0], [1.0, 2.0, 2.0]]))
    array([5., 3.])
    """
    v = np.asarray(v)
    if v.dtype != np.float64 or v.ndim != 2 or not 1 <= v.shape[1] <= _MAX_COLUMNS:
        return np.linalg.norm(v, axis=-1, keepdims=keepdims)
    s = v[:, 0] * v[:, 0]
    for j in range(1, v.shape[1]):  # loop over (at most 3 more) columns
        s += v[:, j] * v[:, j]
    out = np.sqrt(s)
    return out[:, None] if keepdims else out


def finite_rows(x: np.ndarray) -> np.ndarray:
    """Rows whose every value is finite, ``(N, ...) -> (N,)`` bool: ``np.isfinite(x).all(axis=1)``
    (over all trailing axes), column by column for rows of up to 16 values.

    >>> finite_rows(np.array([[1.0, 2.0], [np.nan, 0.0], [np.inf, 1.0]]))
    array([ True, False, False])
    """
    x = np.asarray(x)
    if x.ndim == 1:
        return np.isfinite(x)
    flat = x.reshape(x.shape[0], -1)
    if not 1 <= flat.shape[1] <= _MAX_FINITE_COLUMNS:
        return np.isfinite(flat).all(axis=1)
    ok = np.isfinite(flat[:, 0])
    for j in range(1, flat.shape[1]):  # loop over (at most 15 more) columns
        ok &= np.isfinite(flat[:, j])
    return ok


def cross3(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Cross product of 3-vectors along the last axis, broadcast as ``np.cross(a, b)`` is
    (``(N, 3) x (3,)``, ``(3,) x (3,)``, ``(N, 3) x (N, 3)``), with NumPy's own products and
    differences (``a1 b2 - a2 b1``, ...), so equal to it bit for bit.

    >>> cross3(np.array([1.0, 0.0, 0.0]), np.array([0.0, 1.0, 0.0]))
    array([0., 0., 1.])
    """
    a, b = np.asarray(a), np.asarray(b)
    if a.shape[-1:] != (3,) or b.shape[-1:] != (3,):
        return np.cross(a, b)
    if a.ndim == 1 and b.ndim == 1:  # two vectors: the same products on scalars
        (a0, a1, a2), (b0, b1, b2) = a.tolist(), b.tolist()
        return np.array([a1 * b2 - a2 * b1, a2 * b0 - a0 * b2, a0 * b1 - a1 * b0])
    a0, a1, a2 = a[..., 0], a[..., 1], a[..., 2]
    b0, b1, b2 = b[..., 0], b[..., 1], b[..., 2]
    return np.stack([a1 * b2 - a2 * b1, a2 * b0 - a0 * b2, a0 * b1 - a1 * b0], axis=-1)
