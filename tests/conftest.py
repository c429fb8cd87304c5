"""Fixtures shared by the whole suite: closed-form shapes whose properties are known exactly."""

from __future__ import annotations

import numpy as np
import pytest

from grainshape import TriangleMesh


def _icosphere(subdivisions: int, radius: float = 1.0) -> TriangleMesh:
    import trimesh

    s = trimesh.creation.icosphere(subdivisions=subdivisions, radius=radius)
    return TriangleMesh(s.vertices, s.faces, name="sphere")


@pytest.fixture
def rng() -> np.random.Generator:
    return np.random.default_rng(12345)


@pytest.fixture(scope="session")
def unit_sphere() -> TriangleMesh:
    """Icosphere of radius 1 (10242 vertices): volume and area within 0.1 % of 4/3 pi and 4 pi."""
    return _icosphere(5)


@pytest.fixture(scope="session")
def cube() -> TriangleMesh:
    """Axis-aligned cube of side 2 centred at (1, 2, 3): volume 8, area 24."""
    import trimesh

    b = trimesh.creation.box(extents=(2.0, 2.0, 2.0))
    return TriangleMesh(b.vertices + np.array([1.0, 2.0, 3.0]), b.faces, name="cube")


@pytest.fixture(scope="session")
def ellipsoid() -> TriangleMesh:
    """Ellipsoid with semi-axes (3, 2, 1) along x, y, z, from a fine icosphere."""
    s = _icosphere(5)
    return s.with_(vertices=s.vertices * np.array([3.0, 2.0, 1.0]), name="ellipsoid")
