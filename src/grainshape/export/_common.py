"""Helpers shared by the exporters: input checks, file names, grid layout, volumes."""

from __future__ import annotations

import math
import re
from collections.abc import Iterable, Sequence

import numpy as np

from .._params import check_float, check_int
from ..errors import ParameterError
from ..geometry import _kernel
from ..mesh import TriangleMesh
from ..units import metres_per

__all__ = ["as_mesh_list", "file_stems", "grid_positions", "volume_area_centroid",
           "check_max_vertices", "si_scale", "default_grid"]

def si_scale(meshes: Sequence[TriangleMesh], scale: float | None) -> float:
    """``scale`` if given (checked > 0), else the factor from the grains' unit to metres.

    Grains of unknown unit (``""``) or of mixed units need an explicit ``scale``... unless all
    units are unknown, when 1 is used (coordinates are written as they are).
    """
    if scale is not None:
        return check_float(scale, "scale", low=0.0, low_open=True)
    units = {m.unit.strip() for m in meshes}
    if units == {""}:
        return 1.0
    if len(units) > 1:
        raise ParameterError(
            f"the grains have several units {sorted(units)}; give `scale` explicitly")
    return metres_per(units.pop(), remedy="give `scale` (metres per unit)")

_UNSAFE = re.compile(r"[^A-Za-z0-9._-]+")


def as_mesh_list(meshes, *, name: str = "meshes") -> list[TriangleMesh]:
    """Check that ``meshes`` is one non-empty :class:`TriangleMesh` or a non-empty sequence of them."""
    if isinstance(meshes, TriangleMesh):
        return [meshes]
    if isinstance(meshes, (str, bytes)) or not isinstance(meshes, Iterable):
        raise ParameterError(
            f"`{name}` must be a TriangleMesh or a sequence of TriangleMesh, got "
            f"{type(meshes).__name__}")
    out = list(meshes)
    if not out:
        raise ParameterError(f"`{name}` must hold at least one grain, got an empty sequence")
    for i, m in enumerate(out):
        if not isinstance(m, TriangleMesh):
            raise ParameterError(
                f"`{name}[{i}]` must be a TriangleMesh, got {type(m).__name__}")
        if len(m.faces) == 0:
            raise ParameterError(f"`{name}[{i}]` ({m.name or 'unnamed'}) has no faces")
    return out


def file_stems(meshes: Sequence[TriangleMesh], *, prefix: str = "grain") -> list[str]:
    """One distinct, file-system safe stem per mesh, from ``mesh.name``.

    Characters other than letters, digits, ``.``, ``_`` and ``-`` become ``_``; an empty name
    becomes ``{prefix}_{index:05d}``; a repeated name gets ``_2``, ``_3``... appended.
    """
    stems: list[str] = []
    seen: set[str] = set()
    for i, m in enumerate(meshes):
        stem = _UNSAFE.sub("_", m.name).strip("._") or f"{prefix}_{i:05d}"
        candidate, k = stem, 1
        while candidate.lower() in seen:
            k += 1
            candidate = f"{stem}_{k}"
        seen.add(candidate.lower())
        stems.append(candidate)
    return stems


def check_max_vertices(max_vertices) -> int | None:
    """``None`` or an integer >= 4 (the fewest vertices of a polyhedron)."""
    return check_int(max_vertices, "max_vertices", low=4, what=" (a tetrahedron)", none=True)


def volume_area_centroid(vertices: np.ndarray, faces: np.ndarray) -> tuple[float, float, np.ndarray]:
    """Exact volume, area and centroid (3,) of one closed mesh (definitions: docs/architecture.md;
    :func:`grainshape.geometry._kernel.volume_area_centroid`).

    Used on small intermediate polyhedra (hull candidates); whole grain sets go through
    :func:`grainshape.geometry.mass_properties`.
    """
    return _kernel.volume_area_centroid(np.asarray(vertices, dtype=np.float64), faces)


def default_grid(n: int) -> tuple[int, int, int]:
    """Square footprint ``nx = ny = ceil(n ** (1/3))`` and as many layers as ``n`` needs."""
    side = max(1, math.ceil(round(n ** (1.0 / 3.0), 9)))
    return side, side, max(1, math.ceil(n / side**2))


def grid_positions(n: int, spacing: float, *, grid: tuple[int, int, int] | None = None,
                   origin=(0.0, 0.0, 0.0)) -> np.ndarray:
    """Centres of ``n`` cells of a regular 3D grid, filled x first, then y, then z (layers).

    Parameters
    ----------
    n : int
        Number of positions.
    spacing : float
        Distance between neighbouring cell centres.
    grid : (nx, ny, nz), optional
        Cells per axis; ``nx * ny * nz`` must be at least ``n``. By default a square footprint
        ``nx = ny = ceil(n ** (1/3))`` and as many layers as needed.
    origin : (3,) array_like
        Lower corner of the grid: the first cell centre is ``origin + spacing / 2``.

    Returns
    -------
    (n, 3) float64 array
    """
    if grid is None:
        grid = default_grid(n)
    nx, ny, nz = (int(g) for g in grid)
    if min(nx, ny, nz) < 1 or nx * ny * nz < n:
        raise ParameterError(
            f"`grid` must have positive counts holding at least {n} grains, got {tuple(grid)}")
    k = np.arange(n)
    idx = np.stack([k % nx, (k // nx) % ny, k // (nx * ny)], axis=1)
    return np.asarray(origin, dtype=np.float64) + (idx + 0.5) * float(spacing)


def column_side(n: int) -> int:
    """Cells per side of the footprint of a deposition column of ``n`` grains: about a dozen
    grains per column, so that the grains fall into several layers (not one sparse layer)."""
    return max(1, int(np.sqrt(n / 12.0)))
