"""Barycentric interpolation B1 -> B2 on the sphere."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from grainshape.errors import ParameterError
from grainshape.radial import interpolate, interpolation_matrix
from grainshape.sphere import DirectionSet, constant_step, fibonacci, repulsion


def _ellipsoid(d):
    return 1.0 / np.sqrt(np.sum(d ** 2 / np.array([9.0, 4.0, 1.0]), axis=1))


def test_constants_are_exact_and_weights_are_convex():
    b1, b2 = constant_step(15, 28), repulsion(500)
    w = interpolation_matrix(b1, b2)
    assert w.shape == (500, len(b1))
    assert np.all(np.diff(w.indptr) <= 3)
    assert w.data.min() >= 0
    np.testing.assert_allclose(np.asarray(w.sum(axis=1)).ravel(), 1.0, rtol=1e-14)
    out = interpolate(np.full((4, len(b1)), 2.5), b1, b2)
    assert out.shape == (4, 500)
    np.testing.assert_allclose(out, 2.5, rtol=1e-14)


def test_weights_reconstruct_the_direction():
    b1, b2 = fibonacci(300), repulsion(700)
    w = interpolation_matrix(b1, b2)
    # sum_i w_i d_i is the point where the ray along u pierces the facet: parallel to u
    p = np.asarray(w @ b1.directions)
    u = p / np.linalg.norm(p, axis=1, keepdims=True)
    np.testing.assert_allclose(u, b2.directions, atol=1e-12)


def test_identity_on_the_source_directions(rng):
    b1 = constant_step(9, 16)
    values = rng.uniform(1, 2, size=(3, len(b1)))
    np.testing.assert_allclose(interpolate(values, b1, b1), values, rtol=1e-12)
    one = interpolate(values[0], b1, b1)
    assert one.shape == (len(b1),)


def test_convergence_on_the_ellipsoid():
    b2 = repulsion(500)
    exact = _ellipsoid(b2.directions)
    errors = []
    for n_theta in (10, 20, 40, 80):
        b1 = constant_step(n_theta, 2 * (n_theta - 1))
        approx = interpolate(_ellipsoid(b1.directions), b1, b2)
        errors.append(np.max(np.abs(approx / exact - 1)))
    errors = np.array(errors)
    # linear interpolation: second order in the step
    assert np.all(errors[1:] / errors[:-1] < 0.35)
    assert errors[-1] < 2.5e-3     # max over B2; the 3:1 tips are the hardest part


@settings(max_examples=20, deadline=None)
@given(seed=st.integers(0, 2**31), m=st.integers(50, 400))
def test_random_sets_are_covered(seed, m):
    rng = np.random.default_rng(seed)
    x = rng.normal(size=(m, 3))
    b1 = DirectionSet.from_directions(x / np.linalg.norm(x, axis=1, keepdims=True))
    y = rng.normal(size=(97, 3))
    b2 = DirectionSet.from_directions(y / np.linalg.norm(y, axis=1, keepdims=True))
    w = interpolation_matrix(b1, b2)
    np.testing.assert_allclose(np.asarray(w.sum(axis=1)).ravel(), 1.0, rtol=1e-13)
    p = np.asarray(w @ b1.directions)
    np.testing.assert_allclose(p / np.linalg.norm(p, axis=1, keepdims=True), b2.directions,
                               atol=1e-10)


def test_bad_input():
    b1, b2 = fibonacci(30), fibonacci(40)
    with pytest.raises(ParameterError, match=r"`radii_b1` must have shape \(G, 30\) or \(30,\) "
                                             r"to match `b1`, got \(2, 31\)"):
        interpolate(np.ones((2, 31)), b1, b2)
    with pytest.raises(ParameterError, match=r"`radii_b1` must be finite"):
        interpolate(np.full(30, np.nan), b1, b2)
    with pytest.raises(ParameterError, match=r"`b2` must be a DirectionSet, got ndarray"):
        interpolate(np.ones(30), b1, b2.directions)
