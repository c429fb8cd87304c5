"""Closed surface through the points of a scanned grain (point cloud -> TriangleMesh).

Assumption: the grain is **star-shaped about its volume centroid**, i.e. every ray from the
centroid crosses the surface once. Then the surface is the graph of a radial function over the
sphere, and triangulating the *directions* of the points seen from the centre (the convex hull
of the unit vectors, which is a triangulation of the sphere) triangulates the surface: the mesh
goes through every measured point, is closed, and cannot self-intersect.

The centre is not known in advance: start at the mean of the points, triangulate, move the
centre to the exact volume centroid of that mesh (signed tetrahedra), and repeat until it moves
less than ``1e-9`` of the size of the cloud.

When the assumption fails the triangulation zig-zags between the sheets of the surface. That is
detected and reported as :class:`~grainshape.errors.StarShapeError`, naming the source and the
share of bad triangles:

* triangles that face the centre or pass through it (signed volume of the tetrahedron
  ``(centre, a, b, c)`` <= 0), and a centre outside the points (no direction surrounds it).
  The triangulation of the directions makes every such tetrahedron positive as long as the
  centre is strictly inside the convex hull of the points, which the mean and every volume
  centroid are; these two tests guard against degenerate clouds (a centre on a hull facet);
* "fold" triangles seen edge-on from the centre: the angle between the triangle's normal and
  the ray from the centre to it exceeds ``max_fold_angle`` degrees (default 85). A star-shaped
  surface sampled densely has nearly no such triangle (an ellipsoid 1:1:10 reaches 78 degrees),
  whereas points of two sheets in about the same direction (a C shape, a torus) produce many;
* points hidden behind another point in the same direction (dropped by the triangulation).
"""

from __future__ import annotations

import numpy as np

from .._params import check_int
from ..errors import ParameterError, StarShapeError
from ..mesh import TriangleMesh
from ._check import volume_centroid

__all__ = ["surface_from_points"]

_CENTRE_TOL = 1e-9  # relative to the bounding-box diagonal
#: a triangulation with more folds than these multiples of the tolerated share ends the attempt:
#: the first one (about the mean of the points) beyond 5 times, every later one beyond 3 times
#: (each centre update costs one convex hull: 0.15 to 0.2 s for 30 000 points). Measured on the
#: vertex sets of the embedded stones refined unevenly (levels 0-3 and 1-4, and the decimated
#: scanner mesh's; every 4th stone and the 42 concave ones, 225 sets): the 209 that end as a star
#: mesh have at most 13.0 % folds in the first triangulation and 4.8 % in the second; 3 of the
#: 16 refused have 25 to 52 % in the first (a concave stone's vertices), and end there.
_EARLY_FOLDS = (5.0, 3.0)


def _bad_triangles(points, faces, centre, max_fold_angle):
    """``(facing, fold)``, (F,) bool: the triangles facing ``centre`` (or edge-on), and those
    seen from it at more than ``max_fold_angle`` degrees from their normal (facing ones too)."""
    a, b, c = (points[faces[:, i]] - centre for i in range(3))
    normal = np.cross(b - a, c - a)
    tet = np.einsum("ij,ij->i", a, normal)  # 6 x signed volume of (centre, a, b, c)
    ray = (a + b + c) / 3.0
    cos = tet / (np.linalg.norm(normal, axis=1) * np.linalg.norm(ray, axis=1) + 1e-300)
    return tet <= 0, cos < np.cos(np.radians(max_fold_angle))


def _triangulate(points: np.ndarray, centre: np.ndarray, where: str):
    """Faces (F, 3) of the star triangulation about ``centre``; also the indices of points used."""
    from ..errors import MeshQualityError
    from ..geometry._hull import convex_hull

    d = points - centre
    r = np.linalg.norm(d, axis=1)
    u = d / r[:, None]
    try:
        hull = convex_hull(u)
    except MeshQualityError as exc:
        raise StarShapeError(where, "the points are flat or collinear as seen from their centre; "
                                    f"no closed surface through them ({exc.problem})") from exc
    faces = hull.faces
    # the centre is inside the direction hull iff every facet plane has the origin on its inner side
    centre_inside = bool(np.all(hull.equations[:, 3] < 0))
    return faces, centre_inside


def surface_from_points(points, *, name: str = "", source: str = "", unit: str = "",
                        max_iter: int = 20, max_fold_angle: float = 85.0,
                        max_fold_fraction: float = 0.05) -> TriangleMesh:
    """Closed triangle mesh through the points of a star-shaped grain.

    Parameters
    ----------
    points : (N, 3) array_like
        Points measured on the surface (N >= 4, finite). Exact duplicates are merged; points at
        the centre are dropped (both with a note).
    name, source, unit : str
        Stored on the mesh; ``source`` (or ``name``) also starts error messages.
    max_iter : int
        Maximum number of centre updates (triangulate, move to the volume centroid).
    max_fold_angle : float
        Angle in degrees between a triangle normal and the ray from the centre above which the
        triangle counts as a fold (a sign of a non-star-shaped grain). In (0, 90].
    max_fold_fraction : float
        Share of fold triangles tolerated, in [0, 1). Measured on the vertices of the 132 coarse
        real stones of :func:`grainshape.datasets.stones` (about 500 points each): the 86 stones
        star-shaped about their centroid on 2562 ray directions give at most 1.1 % folds; the
        default 5 % also accepts the 44 stones whose multiply-crossed directions stay under 1.1 %
        (at most 2.9 % folds) and rejects the two worst (1.2 % and 2.8 % of the directions cross
        more than once; 6.6 % and 10.7 % folds). Triangles facing
        the centre are never tolerated.

    Returns
    -------
    TriangleMesh
        Vertices: the points used (a subset of the input, in input order); faces outward;
        ``notes`` says how the surface was made.

    Raises
    ------
    ParameterError
        ``points`` not an (N, 3) finite array with N >= 4, or a bad option.
    StarShapeError
        The grain is not star-shaped about its centroid (see the module docstring): the message
        gives the share of bad triangles, or says that the centroid falls outside the points.
    """
    pts = np.asarray(points, dtype=np.float64)
    if pts.ndim != 2 or pts.shape[1] != 3:
        raise ParameterError(f"`points` must be an (N, 3) array, got shape {pts.shape}")
    if not np.isfinite(pts).all():
        raise ParameterError("`points` must be finite, got NaN or infinite coordinates")
    max_iter = check_int(max_iter, "max_iter", low=1)
    if not 0 < max_fold_angle <= 90:
        raise ParameterError(f"`max_fold_angle` must be in (0, 90] degrees, got {max_fold_angle!r}")
    if not 0 <= max_fold_fraction < 1:
        raise ParameterError(f"`max_fold_fraction` must be in [0, 1), got {max_fold_fraction!r}")
    where = source or name or "<points>"
    notes: list[str] = []
    _, first = np.unique(pts, axis=0, return_index=True)
    if len(first) < len(pts):
        notes.append(f"merged {len(pts) - len(first)} duplicate points")
        pts = pts[np.sort(first)]
    if len(pts) < 4:
        raise ParameterError(f"`points` must hold at least 4 distinct points, got {len(pts)}")
    size = float(np.linalg.norm(np.ptp(pts, axis=0)))
    centre = pts.mean(axis=0)
    n_in = len(pts)

    keep = np.ones(len(pts), dtype=bool)
    converged, move, n_iter = False, np.inf, 0
    for n_iter in range(1, max_iter + 1):  # noqa: B007  (a few centre updates, not a per-item loop)
        keep = np.linalg.norm(pts - centre, axis=1) > _CENTRE_TOL * size
        faces, inside = _triangulate(pts[keep], centre, where)
        if not inside:
            raise StarShapeError(where, "the centroid falls outside the points (no direction "
                                        "surrounds it); the grain is not star-shaped about it")
        folds = float(_bad_triangles(pts[keep], faces, centre, max_fold_angle)[1].mean())
        if folds > _EARLY_FOLDS[min(n_iter, 2) - 1] * max_fold_fraction:
            # no centre update will bring the folds down to the share tolerated (a grain that
            # is not star-shaped; each update costs a hull)
            raise StarShapeError(where, "the points do not describe a star-shaped grain about "
                                        f"its centroid: {100 * folds:.2f}% of {len(faces)} "
                                        "triangles are bad (folds or facing the centre, seen at "
                                        f"more than {max_fold_angle:g} degrees, about "
                                        + ("the mean of the points)" if n_iter == 1 else
                                           f"the centre after {n_iter - 1} updates)"))
        _, new_centre = volume_centroid(pts[keep], faces)
        move = float(np.linalg.norm(new_centre - centre))
        centre = new_centre
        if move < _CENTRE_TOL * size:
            converged = True
            break
    # final triangulation about the final centre
    keep = np.linalg.norm(pts - centre, axis=1) > _CENTRE_TOL * size
    if (~keep).any():
        notes.append(f"dropped {int((~keep).sum())} points at the centre")
    used_pts = pts[keep]
    faces, inside = _triangulate(used_pts, centre, where)
    if not inside:
        raise StarShapeError(where, "the centroid falls outside the points; the grain is not "
                                    "star-shaped about it")

    facing, fold = _bad_triangles(used_pts, faces, centre, max_fold_angle)
    bad = facing | fold
    share = bad.mean()
    used = np.zeros(len(used_pts), dtype=bool)
    used[faces.ravel()] = True
    hidden = int((~used).sum())
    if facing.any() or fold.mean() > max_fold_fraction or hidden > max_fold_fraction * len(used):
        detail = (f"{100 * share:.2f}% of {len(faces)} triangles are bad "
                  f"({int(facing.sum())} face the centre, {int((fold & ~facing).sum())} are folds "
                  f"seen at more than {max_fold_angle:g} degrees)")
        if hidden:
            detail += f", {hidden} points are hidden behind others"
        raise StarShapeError(where, f"the points do not describe a star-shaped grain about its "
                                    f"centroid: {detail}")
    if hidden:
        notes.append(f"dropped {hidden} points hidden behind others seen from the centre")
    remap = np.cumsum(used) - 1
    verts = used_pts[used]
    faces = remap[faces]
    it = f"{n_iter} centre iterations" if converged else (
        f"centre not converged after {max_iter} iterations (last move {move / size:.2g} of the size)")
    notes.append(f"surface triangulated from {n_in} points, star-shaped about the volume "
                 f"centroid ({it})")
    return TriangleMesh(verts, faces, name=name, unit=unit, source=source, notes=tuple(notes))
