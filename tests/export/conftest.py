"""Fixtures of the export tests: a few real stones of the embedded dataset."""

from __future__ import annotations

import numpy as np
import pytest

from grainshape import TriangleMesh


def load_stones(n: int) -> list[TriangleMesh]:
    """The first ``n`` real stones (cm) of the embedded dataset."""
    from grainshape.datasets import stones

    return list(stones()[:n])


@pytest.fixture(scope="session")
def stones5() -> list[TriangleMesh]:
    return load_stones(5)


def _signed_volume(vertices: np.ndarray, faces: np.ndarray) -> float:
    """Divergence theorem, written out here independently of the library."""
    vertices = np.asarray(vertices, dtype=np.float64)
    a, b, c = (vertices[np.asarray(faces)[:, k]] for k in range(3))
    return float(np.einsum("ij,ij->i", a, np.cross(b, c)).sum() / 6.0)


@pytest.fixture(scope="session")
def signed_volume():
    """The function ``(vertices, faces) -> signed volume``."""
    return _signed_volume
