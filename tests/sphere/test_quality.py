"""Uniformity measures against closed forms and brute force."""

from __future__ import annotations

import numpy as np
import pytest

from grainshape.sphere import DirectionSet, constant_step, fibonacci, quality, riesz_energy


def test_octahedron_closed_forms():
    q = quality(DirectionSet.from_directions(np.vstack([np.eye(3), -np.eye(3)])))
    assert q.m == 6
    np.testing.assert_allclose(q.min_separation, np.pi / 2, rtol=1e-14)
    np.testing.assert_allclose(q.covering_radius, np.arccos(1 / np.sqrt(3)), rtol=1e-14)
    energy = 12 / np.sqrt(2) + 3 / 2
    np.testing.assert_allclose(q.riesz_energy, 2 * energy / 36, rtol=1e-14)
    np.testing.assert_allclose(q.riesz_excess, (energy - 18) / 6 ** 1.5, rtol=1e-14)
    np.testing.assert_allclose(q.weight_spread, 1.0, rtol=1e-13)
    assert set(q.to_dict()) == {"m", "min_separation", "covering_radius", "riesz_energy",
                                "riesz_excess", "weight_spread", "mesh_ratio"}


@pytest.mark.parametrize("ds", [fibonacci(60), constant_step(7, 9)], ids=["fib", "grid"])
def test_covering_radius_is_exact(ds, rng):
    q = quality(ds)
    probe = rng.normal(size=(200_000, 3))
    probe /= np.linalg.norm(probe, axis=1, keepdims=True)
    # the farthest point of the sphere is a Voronoi vertex: the facet circumcentres
    f = ds.faces
    d = ds.directions
    n = np.cross(d[f[:, 1]] - d[f[:, 0]], d[f[:, 2]] - d[f[:, 0]])
    n /= np.linalg.norm(n, axis=1, keepdims=True)
    probe = np.vstack([probe, n])
    nearest = np.arccos(np.clip(probe @ d.T, -1, 1)).min(axis=1)
    np.testing.assert_allclose(nearest.max(), q.covering_radius, rtol=1e-12)
    random_only = nearest[:-len(n)].max()
    assert random_only <= q.covering_radius + 1e-12
    assert random_only > 0.95 * q.covering_radius


def test_riesz_energy_chunking_matches_direct(rng):
    x = rng.normal(size=(300, 3))
    x /= np.linalg.norm(x, axis=1, keepdims=True)
    diff = np.linalg.norm(x[:, None] - x[None], axis=-1)
    iu = np.triu_indices(300, 1)
    for s in (1.0, 2.0):
        direct = np.sum(diff[iu] ** -s)
        np.testing.assert_allclose(riesz_energy(x, s=s, chunk=37), direct, rtol=1e-12)


def test_quality_is_rotation_invariant(rng):
    ds = fibonacci(150)
    q, _ = np.linalg.qr(rng.normal(size=(3, 3)))
    a = quality(ds)
    b = quality(DirectionSet.from_directions(ds.directions @ q.T))
    for key, value in a.to_dict().items():
        np.testing.assert_allclose(b.to_dict()[key], value, rtol=1e-9)


def test_constant_step_is_much_less_uniform_than_fibonacci():
    grid, fib = quality(constant_step(12, 22)), quality(fibonacci(222))
    assert grid.weight_spread > 3 * fib.weight_spread
    assert grid.min_separation < 0.5 * fib.min_separation
