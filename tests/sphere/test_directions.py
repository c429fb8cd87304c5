"""DirectionSet, constant-step B1 and Fibonacci sets: geometry checked against closed forms and scipy."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.spatial import SphericalVoronoi

from grainshape.errors import ParameterError
from grainshape.sphere import (
    DirectionSet,
    barycentric_weights,
    constant_step,
    constant_step_for,
    fibonacci,
    solid_angles,
    triangulate,
    voronoi_weights,
)


def _check_closed_outward(ds: DirectionSet):
    d, f = ds.directions, ds.faces
    assert f.dtype == np.int64 and d.dtype == np.float64
    np.testing.assert_allclose(np.linalg.norm(d, axis=1), 1.0, atol=1e-14)
    # every direction used, Euler characteristic 2
    assert np.unique(f).size == len(d)
    assert len(f) == 2 * len(d) - 4
    # every undirected edge shared by exactly two faces, in opposite directions (manifold, oriented)
    edges = np.concatenate([f[:, [0, 1]], f[:, [1, 2]], f[:, [2, 0]]])
    directed = {tuple(e) for e in edges.tolist()}
    assert len(directed) == len(edges)
    assert all((b, a) in directed for a, b in directed)
    # outward: every triple product positive, total signed volume of the polyhedron positive
    triple = np.einsum("ij,ij->i", d[f[:, 0]], np.cross(d[f[:, 1]], d[f[:, 2]]))
    assert np.all(triple > 0)
    np.testing.assert_allclose(ds.weights.sum(), 4 * np.pi, rtol=1e-12)
    np.testing.assert_allclose(solid_angles(d, f).sum(), 4 * np.pi, rtol=1e-12)


@pytest.mark.parametrize(("n_theta", "n_phi"), [(3, 3), (5, 8), (19, 36), (30, 17)])
def test_constant_step_grid(n_theta, n_phi):
    ds = constant_step(n_theta, n_phi)
    assert len(ds) == (n_theta - 2) * n_phi + 2
    assert ds.kind == "constant-step" and ds.params == {"n_theta": n_theta, "n_phi": n_phi}
    d = ds.directions
    # poles once each, at the two ends
    np.testing.assert_array_equal(d[0], [0, 0, 1])
    np.testing.assert_array_equal(d[-1], [0, 0, -1])
    assert np.sum(np.isclose(np.abs(d[:, 2]), 1.0)) == 2
    theta = np.arccos(np.clip(d[:, 2], -1, 1))
    phi = np.mod(np.arctan2(d[:, 1], d[:, 0]), 2 * np.pi)
    np.testing.assert_allclose(np.unique(np.round(theta, 12)),
                               np.pi * np.arange(n_theta) / (n_theta - 1), atol=1e-12)
    ring = d[1:-1]
    np.testing.assert_allclose(np.sort(np.unique(np.round(phi[1:-1], 10))),
                               2 * np.pi * np.arange(n_phi) / n_phi, atol=1e-9)
    assert len(ring) == (n_theta - 2) * n_phi
    _check_closed_outward(ds)


def test_constant_step_weights_are_exact_voronoi_cells():
    ds = constant_step(13, 24)
    areas = SphericalVoronoi(ds.directions).calculate_areas()
    np.testing.assert_allclose(ds.weights, areas, atol=1e-12)
    # symmetry: all directions of one ring have the same cell, north and south mirror each other
    rings = ds.weights[1:-1].reshape(11, 24)
    np.testing.assert_allclose(rings, rings[:, :1].repeat(24, axis=1), rtol=1e-12)
    np.testing.assert_allclose(rings[::-1], rings, rtol=1e-12)
    np.testing.assert_allclose(ds.weights[0], ds.weights[-1], rtol=1e-12)


def test_constant_step_is_denser_at_the_poles():
    ds = constant_step(19, 36)
    assert ds.weights[1] < 0.2 * ds.weights[len(ds) // 2]


@pytest.mark.parametrize("n", [6, 50, 2000, 4 * 500])
def test_constant_step_for_has_equal_steps(n):
    ds = constant_step_for(n)
    n_theta, n_phi = ds.params["n_theta"], ds.params["n_phi"]
    assert n_phi == 2 * (n_theta - 1)
    # the closest grid of this family
    sizes = [2 * (k - 2) * (k - 1) + 2 for k in range(3, 200)]
    assert abs(len(ds) - n) == min(abs(s - n) for s in sizes)


@pytest.mark.parametrize("m", [4, 5, 100, 1001])
def test_fibonacci(m):
    ds = fibonacci(m)
    assert len(ds) == m and ds.kind == "fibonacci" and ds.params == {"m": m}
    # equal-area in z: z values evenly spaced
    np.testing.assert_allclose(np.sort(ds.directions[:, 2]), np.sort(1 - (2 * np.arange(m) + 1) / m),
                               atol=1e-14)
    _check_closed_outward(ds)


@settings(max_examples=25, deadline=None)
@given(seed=st.integers(0, 2**32 - 1), m=st.integers(40, 300))
def test_voronoi_weights_match_scipy_and_are_rotation_invariant(seed, m):
    rng = np.random.default_rng(seed)
    x = rng.normal(size=(m, 3))
    x /= np.linalg.norm(x, axis=1, keepdims=True)
    ds = DirectionSet.from_directions(x)
    _check_closed_outward(ds)
    np.testing.assert_allclose(ds.weights, SphericalVoronoi(ds.directions).calculate_areas(),
                               atol=1e-10)
    q, _ = np.linalg.qr(rng.normal(size=(3, 3)))
    turned = DirectionSet.from_directions(x @ q.T)
    np.testing.assert_allclose(turned.weights, ds.weights, atol=1e-10)
    bary = barycentric_weights(ds.directions, ds.faces)
    np.testing.assert_allclose(bary.sum(), 4 * np.pi, rtol=1e-12)


def test_octahedron_closed_forms():
    d = np.vstack([np.eye(3), -np.eye(3)])
    ds = DirectionSet.from_directions(d)
    assert len(ds.faces) == 8
    np.testing.assert_allclose(solid_angles(ds.directions, ds.faces), np.pi / 2, rtol=1e-14)
    np.testing.assert_allclose(ds.weights, 4 * np.pi / 6, rtol=1e-14)
    np.testing.assert_allclose(barycentric_weights(ds.directions, ds.faces), 4 * np.pi / 6,
                               rtol=1e-14)
    np.testing.assert_allclose(voronoi_weights(ds.directions, ds.faces), 4 * np.pi / 6, rtol=1e-14)


def test_equality_round_trip_and_immutability():
    ds = constant_step(7, 12)
    again = DirectionSet.from_arrays(**{k: v for k, v in ds.to_dict().items()})
    assert again == ds and hash(again) == hash(ds)
    assert len(ds) == 5 * 12 + 2
    assert ds != constant_step(7, 13)
    assert ds != fibonacci(len(ds))
    assert (ds == "x") is False
    with pytest.raises(ValueError):
        ds.directions[0, 0] = 2.0
    recomputed = DirectionSet.from_arrays(ds.directions, ds.faces, kind=ds.kind, params=ds.params)
    np.testing.assert_allclose(recomputed.weights, ds.weights, atol=1e-15)


def test_bad_input_messages():
    with pytest.raises(ParameterError, match=r"`n_theta` must be an integer >= 3, got 2"):
        constant_step(2, 10)
    with pytest.raises(ParameterError, match=r"`n_phi` must be an integer >= 3, got 2.5"):
        constant_step(10, 2.5)
    with pytest.raises(ParameterError, match=r"`m` must be an integer >= 4, got 3"):
        fibonacci(3)
    with pytest.raises(ParameterError, match=r"`m` must be an integer >= 4, got True"):
        fibonacci(True)
    with pytest.raises(ParameterError, match=r"`n` must be an integer >= 6"):
        constant_step_for(5)
    with pytest.raises(ParameterError, match=r"`directions` must be a \(M, 3\) array, got shape \(4, 2\)"):
        DirectionSet.from_directions(np.ones((4, 2)))
    with pytest.raises(ParameterError, match=r"unit vectors, got 1 of norm"):
        DirectionSet.from_directions(np.vstack([np.eye(3), [[0, 0, -2.0]]]))
    with pytest.raises(ParameterError, match=r"NaN"):
        DirectionSet.from_directions(np.full((5, 3), np.nan))
    with pytest.raises(ParameterError, match=r"at least 4 directions, got 3"):
        triangulate(np.eye(3))
    upper = np.random.default_rng(0).normal(size=(30, 3))
    upper[:, 2] = np.abs(upper[:, 2]) + 0.1
    with pytest.raises(ParameterError, match=r"do not surround the origin"):
        DirectionSet.from_directions(upper / np.linalg.norm(upper, axis=1, keepdims=True))
    with pytest.raises(ParameterError, match=r"not vertices of the convex hull"):
        DirectionSet.from_directions(np.vstack([np.eye(3), -np.eye(3), [[1.0, 0, 0]]]))
    ds = fibonacci(10)
    with pytest.raises(ParameterError, match=r"`weights` must have shape \(10,\), got \(9,\)"):
        DirectionSet(ds.directions, ds.faces, ds.weights[:9])
    with pytest.raises(ParameterError, match=r"`faces` must index directions 0..9, got 0..10"):
        DirectionSet(ds.directions, np.vstack([ds.faces, [[0, 1, 10]]]), ds.weights)
    with pytest.raises(ParameterError, match=r"`weighting` must be one of"):
        DirectionSet.from_directions(ds.directions, weighting="area")
