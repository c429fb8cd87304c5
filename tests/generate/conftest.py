"""Synthetic shape models for the generator tests (fitted with the real grainshape.pod.ShapeModel)."""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np
import pytest

from grainshape.pod import ShapeModel
from grainshape.sphere import fibonacci


def _ellipsoid_radii(d: np.ndarray, axes: np.ndarray) -> np.ndarray:
    """(G, M) radial function of origin-centred ellipsoids with semi-axes ``axes`` (G, 3)."""
    return 1.0 / np.sqrt(((d[None, :, :] / axes[:, None, :]) ** 2).sum(axis=2))


def make_dataset(radii: np.ndarray, directions, unit: str = "cm") -> SimpleNamespace:
    """The fields of a RadialDataset that ShapeModel.fit reads."""
    names = tuple(f"g{i:03d}" for i in range(len(radii)))
    return SimpleNamespace(radii=radii, directions=directions, names=names, unit=unit,
                           provenance={"source": "synthetic test grains"})


@pytest.fixture(scope="session", name="make_dataset")
def make_dataset_fixture():
    return make_dataset


@pytest.fixture(scope="session")
def directions():
    return fibonacci(162)


@pytest.fixture(scope="session")
def synthetic_radii(directions):
    """60 ellipsoid-like grains with lognormal semi-axes and random low-order bumps."""
    rng = np.random.default_rng(2024)
    d = directions.directions
    axes = np.exp(rng.normal(np.log([2.0, 1.5, 1.0]), 0.15, size=(60, 3)))
    r = _ellipsoid_radii(d, axes)
    bumps = rng.normal(0.0, 0.04, size=(60, 3)) @ (d.T ** 2) + rng.normal(0.0, 0.03, size=(60, 3)) @ d.T
    return r * (1.0 + bumps)


@pytest.fixture(scope="session")
def synthetic_model(synthetic_radii, directions):
    return ShapeModel().fit(make_dataset(synthetic_radii, directions))


@pytest.fixture(scope="session")
def ring_model(directions):
    """Grains ``1 + a d_x + b d_y`` with (a, b) on a circle of radius 0.85: smallest radius 0.15.

    The coefficients of the two modes are uncorrelated but strongly dependent; combining them
    independently (or through a Gaussian copula) reaches ``sqrt(a^2 + b^2) > 1``: negative radii.
    """
    rng = np.random.default_rng(7)
    theta = rng.uniform(0, 2 * np.pi, 80)
    a, b = 0.85 * np.cos(theta), 0.85 * np.sin(theta)
    d = directions.directions
    radii = 1.0 + a[:, None] * d[None, :, 0] + b[:, None] * d[None, :, 1]
    return ShapeModel().fit(make_dataset(radii, directions))
