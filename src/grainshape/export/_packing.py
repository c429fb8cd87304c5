"""Porosity and coordination number of a settled packing (from a DEM run's result file).

* **Coordination number** ``Z = 2 C / N``: ``C`` grain-grain contacts (a pair of grains in
  contact counts once, walls excluded), ``N`` grains.
* **Porosity** ``n = 1 - V_solid / V_bulk`` in the bulk region: the box footprint (inside the
  walls) from the floor up to ``H = 2 x`` the median height of the grains' centres above the
  floor (a uniform layer of height ``H`` has its median centre at ``H / 2``). ``V_solid`` is
  estimated by Monte Carlo (``n_points`` uniform points, a point counts when inside a grain:
  inside a convex polyhedron, or inside a sphere of a clump); the standard error is returned.
  The region includes the wall layer (few grains per box width in small tests), which raises
  the porosity against a wide specimen's.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

__all__ = ["PackingMeasures", "packing_measures"]


@dataclass(frozen=True)
class PackingMeasures:
    n_grains: int
    contacts: int
    coordination: float
    porosity: float
    porosity_stderr: float
    bulk_height: float


def _inside_polyhedra(points: np.ndarray, polyhedra) -> np.ndarray:
    from ..geometry._hull import convex_hull

    inside = np.zeros(len(points), dtype=bool)
    for v in polyhedra:
        v = np.asarray(v, dtype=np.float64)
        lo, hi = v.min(axis=0), v.max(axis=0)
        near = np.flatnonzero(np.all((points >= lo) & (points <= hi), axis=1) & ~inside)
        if near.size == 0:
            continue
        ok = convex_hull(v, what="a packed grain").contains(points[near], tol=1e-12)
        inside[near[ok]] = True
    return inside


def _inside_spheres(points: np.ndarray, spheres: np.ndarray) -> np.ndarray:
    from scipy.spatial import cKDTree

    spheres = np.asarray(spheres, dtype=np.float64)
    tree = cKDTree(spheres[:, :3])
    rmax = float(spheres[:, 3].max())
    inside = np.zeros(len(points), dtype=bool)
    for i, near in enumerate(tree.query_ball_point(points, rmax)):
        if near:
            d = np.linalg.norm(spheres[near, :3] - points[i], axis=1)
            inside[i] = bool(np.any(d <= spheres[near, 3]))
    return inside


def packing_measures(result: dict, *, n_points: int = 100_000, rng=0) -> PackingMeasures:
    """Porosity and coordination of the end state in a YADE result of
    ``deposit_yade.py`` (polyhedra: ``vertices_final``) or ``deposit_yade_clumps.py``
    (``spheres_final``)."""
    rng = np.random.default_rng(rng)
    positions = np.asarray(result["positions"], dtype=np.float64)
    n = len(positions)
    contacts = len({tuple(sorted(p)) for p in result["grain_contacts"]})
    lo = np.asarray(result["box_lower"], dtype=np.float64)
    hi = np.asarray(result["box_upper"], dtype=np.float64)
    height = 2.0 * float(np.median(positions[:, 2] - lo[2]))
    top = lo.copy()
    top[:2] = hi[:2]
    top[2] = lo[2] + height
    pts = lo + rng.random((n_points, 3)) * (top - lo)
    if "vertices_final" in result:
        inside = _inside_polyhedra(pts, result["vertices_final"])
    else:
        inside = _inside_spheres(pts, np.asarray(result["spheres_final"]))
    solid = float(inside.mean())
    return PackingMeasures(n_grains=n, contacts=contacts, coordination=2.0 * contacts / n,
                           porosity=1.0 - solid,
                           porosity_stderr=float(np.sqrt(solid * (1 - solid) / n_points)),
                           bulk_height=height)
