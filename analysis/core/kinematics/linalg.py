"""Stacked small linear algebra on time series of 3-vectors and 3x3 matrices.

Shapes: ``d`` (N, 3, 3) rotation matrices (one per sample), ``v`` (N, 3) vectors, ``a`` (3,) a
constant vector. These are the per-sample products of eqs. 1-3 written as single einsum/BLAS
calls (no per-sample Python loops, no (N, 3, 3) x (N, 3, 3) chains where a matrix-vector
product suffices).
"""

from __future__ import annotations

import numpy as np

__all__ = ["mv", "mtv", "gemv", "rowdot", "mtm"]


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
