"""A small synthetic radial dataset and its shape model for the validation tests."""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np
import pytest

from grainshape.geometry import radial_properties
from grainshape.pod import ShapeModel
from grainshape.sphere import fibonacci


@pytest.fixture(scope="session")
def synthetic_dataset():
    """45 ellipsoid-like grains on 130 Fibonacci directions, with RadialDataset's fields."""
    rng = np.random.default_rng(99)
    ds = fibonacci(130)
    d = ds.directions
    axes = np.exp(rng.normal(np.log([2.0, 1.4, 1.0]), 0.12, size=(45, 3)))
    radii = 1.0 / np.sqrt(((d[None] / axes[:, None]) ** 2).sum(axis=2))
    radii *= 1.0 + rng.normal(0.0, 0.03, size=(45, 3)) @ d.T
    props = radial_properties(radii, ds).table()
    return SimpleNamespace(radii=radii, directions=ds, names=tuple(f"s{i:02d}" for i in range(45)),
                           unit="cm", properties={k: props[k] for k in ("volume", "area", "sphericity")},
                           provenance={"source": "synthetic"})


@pytest.fixture(scope="session")
def synthetic_model(synthetic_dataset):
    return ShapeModel().fit(synthetic_dataset)
