"""Fixtures of the shape-model tests: direction sets and synthetic star-shaped grain sets."""

from __future__ import annotations

import numpy as np
import pytest

from grainshape.radial import RadialDataset
from grainshape.sphere import fibonacci


def synthetic_dataset(directions, radii, names, *, unit="cm", properties=None, provenance=None):
    """A RadialDataset of synthetic grains (no meshes behind it)."""
    return RadialDataset(directions=directions, radii=radii, names=tuple(names), unit=unit,
                         properties=properties or {}, provenance=provenance or {})


def ellipsoid_radii(axes: np.ndarray, directions: np.ndarray) -> np.ndarray:
    """(G, M) radial function of ellipsoids with semi-axes ``axes`` (G, 3) along x, y, z."""
    return 1.0 / np.sqrt(((directions[None, :, :] / axes[:, None, :]) ** 2).sum(axis=2))


def bumpy_grains(n: int, directions: np.ndarray, seed: int) -> np.ndarray:
    """Ellipsoids with random axes and random smooth bumps: positive, star-shaped, full rank."""
    rng = np.random.default_rng(seed)
    axes = np.sort(rng.uniform(0.6, 1.6, size=(n, 3)), axis=1)[:, ::-1]
    r = ellipsoid_radii(axes, directions)
    centres = rng.normal(size=(n, 3, 3))
    centres /= np.linalg.norm(centres, axis=2, keepdims=True)
    amp = rng.uniform(-0.12, 0.12, size=(n, 3))
    cos = np.einsum("gbk,mk->gbm", centres, directions)
    return r * (1.0 + np.einsum("gb,gbm->gm", amp, np.exp(4.0 * (cos - 1.0))))


@pytest.fixture(scope="session")
def directions():
    """Fibonacci set of 200 directions with solid-angle weights."""
    return fibonacci(200)


@pytest.fixture(scope="session")
def grain_set(directions):
    """A dataset of 40 bumpy ellipsoids on the 200 directions; "original" properties measured on
    the radial meshes of the same shapes on a finer (800-direction) set."""
    from grainshape.geometry import radial_properties

    fine = fibonacci(800)
    radii = bumpy_grains(40, directions.directions, seed=7)
    fine_radii = bumpy_grains(40, fine.directions, seed=7)
    props = radial_properties(fine_radii, fine).table()
    names = tuple(f"g{i:02d}" for i in range(40))
    return synthetic_dataset(directions, radii, names, properties=props,
                            provenance={"source": "synthetic"})
