"""How far two grain surfaces are apart: the shape change of a convexification or a vertex
reduction (:func:`surface_deviation`, the ``max_deviation`` of
:class:`grainshape.export.ReductionReport`)."""

from __future__ import annotations

import numpy as np

from ..mesh import TriangleMesh

__all__ = ["surface_deviation"]


def _point_triangle_distance(p: np.ndarray, tri: np.ndarray) -> np.ndarray:
    """(P, F) distances between points (P, 3) and triangles (F, 3, 3).

    Every dot product ``(p - q) . d`` with a per-triangle point ``q`` and vector ``d`` is
    ``p @ d - q . d``: one matrix product per quantity, no (P, F, 3) temporaries.
    """
    a, b, c = tri[:, 0], tri[:, 1], tri[:, 2]
    ab, ac = b - a, c - a
    bb = np.einsum("ij,ij->i", ab, ab)
    cc = np.einsum("ij,ij->i", ac, ac)
    bc = np.einsum("ij,ij->i", ab, ac)
    den = bb * cc - bc * bc
    ok = den > 1e-30 * np.maximum(bb * cc, 1e-300)
    den = np.where(ok, den, 1.0)
    d_ab = p @ ab.T - np.einsum("ij,ij->i", a, ab)
    d_ac = p @ ac.T - np.einsum("ij,ij->i", a, ac)
    u = (cc * d_ab - bc * d_ac) / den
    w = (bb * d_ac - bc * d_ab) / den
    inside = ok & (u >= 0) & (w >= 0) & (u + w <= 1)
    n = np.cross(ab, ac)
    nlen = np.sqrt(np.einsum("ij,ij->i", n, n))
    plane = np.abs(p @ n.T - np.einsum("ij,ij->i", a, n)) / np.where(nlen > 0, nlen, 1.0)
    best2 = np.where(inside, plane * plane, np.inf)
    pp = np.einsum("ij,ij->i", p, p)[:, None]
    for s, e in ((a, b), (b, c), (c, a)):
        d = e - s
        dd = np.einsum("ij,ij->i", d, d)
        ps = p @ s.T
        ss = np.einsum("ij,ij->i", s, s)
        sd = p @ d.T - np.einsum("ij,ij->i", s, d)          # (p - s) . d
        t = np.clip(sd / np.where(dd > 0, dd, 1.0), 0.0, 1.0)
        dist2 = (pp - 2.0 * ps + ss) - 2.0 * t * sd + t * t * dd
        best2 = np.minimum(best2, dist2)
    return np.sqrt(np.maximum(best2, 0.0))


def _points_to_surface(points: np.ndarray, triangles: np.ndarray, *,
                       convex: bool = False) -> np.ndarray:
    """(P,) distance of each point to the nearest triangle, in chunks of bounded memory.

    With ``convex=True`` (the triangles bound a convex polyhedron, outward) the distance of a
    point inside is its smallest distance to a facet plane (exact for a convex body), so only
    the points outside go through the point-triangle computation.
    """
    out = np.empty(len(points))
    todo = np.ones(len(points), dtype=bool)
    if convex and len(points):
        a = triangles[:, 0]
        n = np.cross(triangles[:, 1] - a, triangles[:, 2] - a)
        length = np.linalg.norm(n, axis=1)
        good = length > 0
        n = n[good] / length[good, None]
        signed = points @ n.T - np.einsum("ij,ij->i", n, a[good])
        worst = signed.max(axis=1)
        scale = np.abs(points).max() + np.abs(triangles).max()
        inside = worst <= 1e-12 * scale
        out[inside] = np.maximum(-worst[inside], 0.0)
        todo = ~inside
    idx = np.flatnonzero(todo)
    step = max(1, (1 << 19) // max(1, len(triangles)))  # (P, F) temporaries of ~4 MB each
    for i in range(0, len(idx), step):
        sel = idx[i:i + step]
        out[sel] = _point_triangle_distance(points[sel], triangles).min(axis=1)
    return out


def _shared_rows(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """(len(a),) bool: which rows of ``a`` (float coordinates) are exactly rows of ``b``."""
    if len(a) == 0 or len(b) == 0:
        return np.zeros(len(a), dtype=bool)
    view = np.dtype((np.void, a.dtype.itemsize * 3))
    return np.isin(np.ascontiguousarray(a).view(view).ravel(),
                   np.ascontiguousarray(b).view(view).ravel())


def _deviation(a: TriangleMesh, b: TriangleMesh, *, b_convex: bool = False) -> float:
    """:func:`surface_deviation`, skipping the points that are vertices of the other surface
    (distance 0) and using the facet planes for points inside a convex ``b``."""
    pa = a.vertices[~_shared_rows(a.vertices, b.vertices)]
    pb = b.vertices[~_shared_rows(b.vertices, a.vertices)]
    da = _points_to_surface(pa, b.triangles, convex=b_convex).max(initial=0.0)
    db = _points_to_surface(pb, a.triangles).max(initial=0.0)
    return float(max(da, db))


def surface_deviation(a: TriangleMesh, b: TriangleMesh) -> float:
    """Symmetric vertex-to-surface deviation between two surfaces (Hausdorff-like).

    ``max(max over vertices of a of dist(vertex, surface b), max over vertices of b of
    dist(vertex, surface a))``, in length units. Exact for the vertices (no sampling of face
    interiors), so it is a lower bound of the Hausdorff distance that equals it when the farthest
    points are vertices (always the case for a hull reduction, whose removed vertices stick out).
    """
    return _deviation(a, b)
