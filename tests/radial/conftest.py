"""Fixtures of the radial tests: direction sets from a private cache, stones, non-star shapes."""

from __future__ import annotations

import pytest
from radial_shapes import sphere_mesh, union_of_disjoint


@pytest.fixture(scope="session", autouse=True)
def _private_direction_cache(tmp_path_factory):
    mp = pytest.MonkeyPatch()
    mp.setenv("GRAINSHAPE_CACHE", str(tmp_path_factory.mktemp("direction-cache")))
    yield
    mp.undo()


@pytest.fixture(scope="session")
def stones():
    from grainshape.datasets import stones as load

    return load()


@pytest.fixture(scope="session")
def two_spheres():
    """Unit sphere at the origin plus a sphere of radius 0.5 centred at (3, 0, 0)."""
    return union_of_disjoint(sphere_mesh(1.0), sphere_mesh(0.5, (3.0, 0.0, 0.0)),
                             name="two_spheres")


