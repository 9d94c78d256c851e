"""analysis/core/kinematics/linalg.py: the column-by-column row norms and finite-row tests are
NumPy's own, bit for bit (they replace ``np.linalg.norm(v, axis=-1)`` and
``np.isfinite(x).all(axis=1)`` on the method's per-sample paths, whose outputs must not move)."""

from __future__ import annotations

import numpy as np
import pytest

from analysis.core.kinematics.linalg import cross3, finite_rows, row_norms


@pytest.mark.parametrize("k", [1, 2, 3, 4, 5, 9])
@pytest.mark.parametrize("layout", ["C", "F", "strided"])
def test_row_norms_equal_numpy_bit_for_bit(k, layout):
    rng = np.random.default_rng(k)
    v = rng.normal(size=(20_000, k)) * rng.lognormal(sigma=3.0, size=k)
    v[::97, 0] = np.nan
    v[::89, -1] = np.inf
    v = {"C": v, "F": np.asfortranarray(v), "strided": v[::3]}[layout]
    want = np.linalg.norm(v, axis=-1)
    np.testing.assert_array_equal(row_norms(v), want)
    np.testing.assert_array_equal(row_norms(v, keepdims=True), want[:, None])


def test_row_norms_of_other_shapes_and_dtypes_are_numpys():
    x = np.arange(12.0).reshape(2, 2, 3)
    np.testing.assert_array_equal(row_norms(x), np.linalg.norm(x, axis=-1))
    v = np.array([3.0, 4.0])
    assert row_norms(v) == 5.0
    f32 = np.random.default_rng(0).normal(size=(100, 3)).astype(np.float32)
    got = row_norms(f32)
    assert got.dtype == np.float32
    np.testing.assert_array_equal(got, np.linalg.norm(f32, axis=-1))


@pytest.mark.parametrize("shape", [(50,), (50, 3), (50, 4), (50, 3, 3), (50, 20), (50, 0)])
def test_finite_rows_equal_numpy(shape):
    rng = np.random.default_rng(len(shape))
    x = rng.normal(size=shape)
    if x.size:
        flat = x.reshape(50, -1) if x.ndim > 1 else x[:, None]
        flat[rng.integers(0, 50, 10), rng.integers(0, flat.shape[1], 10)] = np.nan
        flat[3, 0] = -np.inf
    want = np.isfinite(x) if x.ndim == 1 else np.isfinite(x.reshape(50, -1)).all(axis=1)
    np.testing.assert_array_equal(finite_rows(x), want)


@pytest.mark.parametrize(
    "shapes", [((200, 3), (200, 3)), ((200, 3), (3,)), ((3,), (200, 3)), ((3,), (3,))]
)
def test_cross3_equals_numpy_bit_for_bit(shapes):
    rng = np.random.default_rng(7)
    for _ in range(50):
        a = rng.normal(size=shapes[0]) * 10.0 ** rng.integers(-6, 6)
        b = rng.normal(size=shapes[1]) * 10.0 ** rng.integers(-6, 6)
        np.testing.assert_array_equal(cross3(a, b), np.cross(a, b))


def test_cross3_leaves_other_shapes_to_numpy():
    a, b = np.array([[1.0, 2.0, 3.0, 4.0]]), np.array([[3.0, 4.0, 5.0, 6.0]])
    with pytest.raises(ValueError):
        cross3(a, b)  # np.cross's own error: no cross product of 4-vectors
