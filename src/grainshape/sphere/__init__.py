"""Direction sets on the unit sphere.

* :class:`DirectionSet`: unit directions ``(M, 3)``, outward triangulation ``(F, 3)`` (convex
  hull = spherical Delaunay), solid-angle weights ``(M,)`` (spherical Voronoi cells) summing to 4 pi.
* :func:`constant_step` / :func:`constant_step_for`: B1, constant angular step (poles once each).
* :func:`repulsion`: B2, nearly uniform directions by Riesz-energy repulsion, cached in memory and
  on disk (``$GRAINSHAPE_CACHE`` or ``~/.cache/grainshape``).
* :func:`fibonacci`: golden-spiral lattice.
* :func:`quality`: minimum separation, exact covering radius, Riesz energy, weight spread.
"""

from ._directions import (
    DirectionSet,
    barycentric_weights,
    constant_step,
    constant_step_for,
    fibonacci,
    solid_angles,
    triangulate,
    voronoi_weights,
)
from ._quality import DirectionQuality, covering_radius, quality, riesz_energy
from ._repulsion import cache_folder, clear_memory_cache, repulsion

__all__ = [
    "DirectionSet",
    "DirectionQuality",
    "constant_step",
    "constant_step_for",
    "fibonacci",
    "repulsion",
    "quality",
    "covering_radius",
    "riesz_energy",
    "solid_angles",
    "triangulate",
    "voronoi_weights",
    "barycentric_weights",
    "cache_folder",
    "clear_memory_cache",
]
