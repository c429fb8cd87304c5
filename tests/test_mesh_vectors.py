"""The row-wise vector helpers of grainshape.mesh, against numpy and the definitions."""

from __future__ import annotations

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from grainshape.mesh import cross_rows, plane_bases


@settings(max_examples=50, deadline=None)
@given(seed=st.integers(0, 2**32 - 1), n=st.integers(1, 200),
       scale=st.sampled_from([1e-200, 1e-8, 1.0, 1e8, 1e150]))
def test_cross_rows_is_numpy_cross_bit_for_bit(seed, n, scale):
    rng = np.random.default_rng(seed)
    a, b = rng.normal(size=(2, n, 3)) * scale
    assert np.array_equal(cross_rows(a, b), np.cross(a, b))


@settings(max_examples=50, deadline=None)
@given(seed=st.integers(0, 2**32 - 1), near_x=st.floats(0.0, 1e-3))
def test_plane_bases_are_right_handed_orthonormal_frames_with_the_normal(seed, near_x):
    rng = np.random.default_rng(seed)
    n = rng.normal(size=(300, 3))
    n[:3] = [[1.0, near_x, 0.0], [-1.0, 0.0, near_x], [0.9, 0.436, 0.0]]  # at or near x
    n /= np.linalg.norm(n, axis=1, keepdims=True)
    e1, e2 = plane_bases(n)
    for u, v in ((e1, e1), (e2, e2), (n, n)):
        np.testing.assert_allclose(np.einsum("ij,ij->i", u, v), 1.0, atol=1e-12)
    for u, v in ((e1, e2), (e1, n), (e2, n)):
        np.testing.assert_allclose(np.einsum("ij,ij->i", u, v), 0.0, atol=1e-12)
    np.testing.assert_allclose(np.cross(e1, e2), n, atol=1e-12)     # (e1, e2, n) right-handed
