"""Fixtures of the export tests: a few real stones (embedded dataset, else the shared copy)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from grainshape import TriangleMesh

_SHARED = Path("/work/shared/data/stones-epfl-132")


def load_stones(n: int) -> list[TriangleMesh]:
    """The first ``n`` real stones (cm), from grainshape.datasets when it exists."""
    try:
        from grainshape.datasets import stones
    except ImportError:
        stones = None
    if stones is not None:
        return list(stones()[:n])
    if not _SHARED.is_dir():
        pytest.skip("neither grainshape.datasets.stones() nor the shared stones are available")
    import trimesh

    out = []
    for path in sorted(_SHARED.glob("stone_*.obj"))[:n]:
        t = trimesh.load(path, process=False)
        out.append(TriangleMesh(t.vertices, t.faces, name=path.stem, unit="cm", source=str(path)))
    return out


@pytest.fixture(scope="session")
def stones5() -> list[TriangleMesh]:
    return load_stones(5)


@pytest.fixture(scope="session")
def tetra() -> TriangleMesh:
    """Right tetrahedron with legs 1, 2, 3: volume 1."""
    v = np.array([[0.0, 0, 0], [1, 0, 0], [0, 2, 0], [0, 0, 3]])
    f = np.array([[0, 2, 1], [0, 1, 3], [0, 3, 2], [1, 2, 3]])
    return TriangleMesh(v, f, name="tetra", unit="mm")


def _signed_volume(vertices: np.ndarray, faces: np.ndarray) -> float:
    """Divergence theorem, written out here independently of the library."""
    vertices = np.asarray(vertices, dtype=np.float64)
    a, b, c = (vertices[np.asarray(faces)[:, k]] for k in range(3))
    return float(np.einsum("ij,ij->i", a, np.cross(b, c)).sum() / 6.0)


@pytest.fixture(scope="session")
def signed_volume():
    """The function ``(vertices, faces) -> signed volume``."""
    return _signed_volume


@pytest.fixture(scope="session")
def stones_loader():
    """The function ``n -> first n real stones``."""
    return load_stones
