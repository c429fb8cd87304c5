"""The k nearest points of grid nodes (io._grid_knn) against scipy's k-d tree."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.spatial import cKDTree

from grainshape.io._grid_knn import _compiled, grid_neighbours

needs_numba = pytest.mark.skipif(_compiled() is None,
                                 reason="numba not installed (or GRAINSHAPE_NO_NUMBA set)")


def _band(points, step, reach, rng):
    """Grid nodes within ``reach`` of a point (a band around them), in flat order, and a few
    isolated nodes far away (no node before them in the band)."""
    lo = points.min(axis=0) - reach - 3 * step
    shape = tuple(int(s) for s in np.ceil((np.ptp(points, axis=0) + 2 * reach + 6 * step)
                                          / step).astype(int) + 1)
    grid = lo + step * np.stack(np.unravel_index(np.arange(int(np.prod(shape))), shape), axis=1)
    near = cKDTree(points).query(grid, k=1, distance_upper_bound=reach)[0] < np.inf
    lonely = rng.choice(int(np.prod(shape)), size=5, replace=False)
    near[lonely] = True
    nodes = np.flatnonzero(near)
    return grid[nodes], nodes, shape


@needs_numba
@settings(max_examples=25, deadline=None)
@given(seed=st.integers(0, 2**31 - 1), n=st.integers(12, 400), k=st.integers(1, 12),
       sparse=st.floats(1.0, 50.0))
def test_grid_neighbours_are_the_k_d_trees(seed, n, k, sparse):
    # points on a sphere, one side up to 50 times sparser than the other (a vertex set)
    rng = np.random.default_rng(seed)
    u = rng.normal(size=(20 * n, 3))
    u /= np.linalg.norm(u, axis=1, keepdims=True)
    keep = rng.random(len(u)) < np.where(u[:, 0] > 0, 1.0, 1.0 / sparse)
    pts = (u[keep][:n] * [3.0, 2.0, 1.0]) + rng.normal(scale=0.01, size=(min(n, keep.sum()), 3))
    if len(pts) < k:
        return
    step = 0.2 * float(np.ptp(pts, axis=0).max()) / 8
    x, nodes, shape = _band(pts, step, 4 * step, rng)
    d, nb = grid_neighbours(pts, x, nodes, shape, step, k)
    d0, nb0 = (a.reshape(len(x), k) for a in cKDTree(pts).query(x, k=k))
    np.testing.assert_array_equal(d, d0)
    np.testing.assert_array_equal(nb, nb0)   # no two points exactly as far: no ties


@needs_numba
def test_grid_neighbours_on_a_lattice_give_the_distances_of_the_k_d_tree():
    # points on an integer lattice, nodes on a grid through them: many points exactly as far
    # from a node; the distances are the k-d tree's, and each index is at its distance, ties
    # in the order of the points' indices
    ii = np.stack(np.meshgrid(*[np.arange(6.0)] * 3, indexing="ij"), axis=-1).reshape(-1, 3)
    pts = ii[(ii == 0).any(axis=1) | (ii == 5).any(axis=1)]  # the lattice's outer shell
    x, nodes, shape = _band(pts, 0.5, 1.5, np.random.default_rng(1))
    d, nb = grid_neighbours(pts, x, nodes, shape, 0.5, 8)
    d0 = cKDTree(pts).query(x, k=8)[0]
    np.testing.assert_array_equal(d, d0)
    np.testing.assert_array_equal(np.linalg.norm(pts[nb] - x[:, None], axis=2), d)
    tied = d[:, 1:] == d[:, :-1]
    assert tied.any() and (nb[:, 1:][tied] > nb[:, :-1][tied]).all()


def test_grid_neighbours_without_numba_is_the_k_d_tree(monkeypatch):
    import grainshape.io._grid_knn as gk

    rng = np.random.default_rng(3)
    pts = rng.normal(size=(300, 3))
    x, nodes, shape = _band(pts, 0.3, 0.9, rng)
    monkeypatch.setattr(gk, "_compiled", lambda: None)
    d, nb = grid_neighbours(pts, x, nodes, shape, 0.3, 7)
    d0, nb0 = cKDTree(pts).query(x, k=7)
    np.testing.assert_array_equal(d, d0)
    np.testing.assert_array_equal(nb, nb0)
