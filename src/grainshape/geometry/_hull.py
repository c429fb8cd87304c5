"""Convex hulls: the one place grainshape builds them.

* :func:`convex_hull` -- the hull of one point set with Qhull (scipy), with one choice of Qhull
  options (:data:`QHULL_OPTIONS`) and one error policy: a point set without a full-dimensional
  hull (too few, flat, collinear or non-finite points) raises
  :class:`~grainshape.errors.MeshQualityError` naming ``where`` and ``what``, never a bare
  ``QhullError``. Its :class:`Hull` has the vertices, the faces oriented outwards, the facet
  planes, the volume and the area (in 2D: the area and the perimeter).
* :func:`radial_hull_volumes` -- the hull volumes of many radial meshes (vertex ``r_i d_i`` for
  the directions ``d_i`` of a direction set), the convexity of generated grains: compiled
  Quickhull loops over a whole block of grains (:mod:`grainshape.geometry._quickhull`, with
  numba installed), Qhull for a grain those loops give up on (degenerate inputs) and for every
  grain without numba or with ``GRAINSHAPE_NO_NUMBA=1``. The two agree to about 1e-13 relative
  (tests/geometry/test_hull.py).
"""

from __future__ import annotations

import functools
from dataclasses import dataclass

import numpy as np

from .._jit import numba_disabled
from ..errors import MeshQualityError

__all__ = ["Hull", "QHULL_OPTIONS", "convex_hull", "hull_volume", "radial_hull_volumes",
           "radial_hull_task"]

#: Qhull options of every hull: "Qt" (triangulated facets), scipy's default in 2D and 3D.
QHULL_OPTIONS = "Qt"


@dataclass(frozen=True, eq=False)
class Hull:
    """The convex hull of a point set.

    Attributes
    ----------
    vertices : (H,) int64 array
        Indices of the hull's vertices in the points (increasing).
    faces : (F, dim) int64 array
        Facets (triangles in 3D, edges in 2D), indices into the points; in 3D each ordered
        counter-clockwise seen from outside.
    equations : (F, dim + 1) float64 array
        Facet planes ``n . x + offset = 0``, ``n`` the outward unit normal.
    volume : float
        Volume (area in 2D).
    area : float
        Surface area (perimeter in 2D).
    """

    vertices: np.ndarray
    faces: np.ndarray
    equations: np.ndarray
    volume: float
    area: float

    def contains(self, points: np.ndarray, tol: float = 1e-12) -> np.ndarray:
        """(N,) True for the points on no facet's outer side by more than ``tol``."""
        eq = self.equations
        return np.all(np.asarray(points, dtype=np.float64) @ eq[:, :-1].T + eq[:, -1] <= tol,
                      axis=1)


def convex_hull(points, *, where=None, what: str | None = None) -> Hull:
    """The convex hull of ``points (N, 2)`` or ``(N, 3)``.

    Parameters
    ----------
    points : (N, dim) array
    where : path-like or str, optional
        The file (or grain) the points belong to, named first by the error.
    what : str, optional
        What the points are, for the error message (e.g. ``"grain #3"``).

    Raises
    ------
    MeshQualityError
        ``"{where}: {what}: has no 3D convex hull (<why>)"`` (``where``, ``what`` when given):
        fewer than ``dim + 1`` points, or flat, collinear or non-finite points (Qhull's first
        line).
    """
    from scipy.spatial import ConvexHull, QhullError

    p = np.asarray(points, dtype=np.float64)
    dim = p.shape[1] if p.ndim == 2 else 3
    head = "" if what is None else f"{what}: "
    if p.ndim != 2 or dim not in (2, 3) or len(p) < dim + 1:
        raise MeshQualityError(where, f"{head}has no {dim}D convex hull (it needs at least "
                                      f"{dim + 1} points in 2D or 3D, got shape {p.shape})")
    try:
        hull = ConvexHull(p, qhull_options=QHULL_OPTIONS)
    except (QhullError, ValueError) as exc:
        first = str(exc).strip().splitlines()[0] if str(exc).strip() else type(exc).__name__
        raise MeshQualityError(where, f"{head}has no {dim}D convex hull (flat or "
                                      f"degenerate points: {first})") from exc
    faces = np.asarray(hull.simplices, dtype=np.int64).copy()
    if p.shape[1] == 3:
        a, b, c = (p[faces[:, k]] for k in range(3))
        flip = np.einsum("ij,ij->i", np.cross(b - a, c - a), hull.equations[:, :3]) < 0
        faces[flip] = faces[flip][:, ::-1]
    return Hull(vertices=np.asarray(hull.vertices, dtype=np.int64),
                faces=faces, equations=np.asarray(hull.equations, dtype=np.float64),
                volume=float(hull.volume), area=float(hull.area))


def hull_volume(points, *, where=None, what: str | None = None) -> float:
    """Volume of the convex hull of ``points`` (:func:`convex_hull`; area in 2D)."""
    return convex_hull(points, where=where, what=what).volume


@functools.lru_cache(maxsize=1)
def _loops():
    """The compiled Quickhull loops, or None (numba not installed, or the environment variable
    ``GRAINSHAPE_NO_NUMBA`` set to a non-empty value other than ``0``)."""
    if numba_disabled():
        return None
    from . import _quickhull

    if _quickhull.numba is None:
        return None
    return _quickhull.hull_volume_loops


def radial_hull_volumes(radii: np.ndarray, directions: np.ndarray, indices=None) -> np.ndarray:
    """(b,) convex-hull volumes of the radial meshes ``radii (b, M)`` on ``directions (M, 3)``.

    ``indices`` (b,) numbers the grains in the error of a grain without a hull (default
    ``0 .. b-1``). The volume of a grain depends only on its radii and the directions, not on
    the other grains of the block.
    """
    r = np.ascontiguousarray(radii, dtype=np.float64)
    d = np.ascontiguousarray(directions, dtype=np.float64)
    if r.ndim == 1:
        r = r[None]
    idx = np.arange(len(r)) if indices is None else np.asarray(indices)
    out = np.full(len(r), np.nan)
    loops = _loops()
    if loops is not None and len(r):
        loops(r, d, out)
    for j in np.flatnonzero(~(out > 0)):
        out[j] = hull_volume(r[j][:, None] * d, what=f"grain #{int(idx[j])}")
    return out


def radial_hull_task(directions: np.ndarray, task: tuple[np.ndarray, np.ndarray]) -> np.ndarray:
    """Worker side of parallel hulls: ``task = (grain indices (b,), radii (b, M))`` ->
    :func:`radial_hull_volumes` of those grains."""
    indices, radii = task
    return radial_hull_volumes(radii, directions, indices)
