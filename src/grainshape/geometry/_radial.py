"""Batched descriptors of radial meshes that share one triangulation (fast path of
:func:`grainshape.geometry.radial_properties`).

Grain ``g`` has the vertices ``x_i = r_gi d_i`` (unit directions ``d_i``) on the triangulation
``(a, b, c)`` of the direction set. Every quantity is a polynomial in the radii whose
coefficients depend on the directions only; they are computed once per call (:class:`Topology`)
and the per-grain work is a few array passes over ``(F, g)`` blocks of grains (``F`` faces,
``g`` grains of a chunk, radii stored direction-major so that gathering a corner is a row copy):

* volume ``V = sum_f J_f / 6`` with ``J_f = r_a r_b r_c det(d_a, d_b, d_c)``;
* area ``A = sum_f |n_f| / 2`` with the doubled normal
  ``n_f = r_b r_c (d_b x d_c) + r_c r_a (d_c x d_a) + r_a r_b (d_a x d_b)`` (one batched
  ``(3, 3) @ (3, g)`` product per face);
* first and second volume moments (docs/architecture.md, "Definitions";
  :mod:`grainshape.geometry._mass`): ``∫ x dV = sum_f J_f (r_a d_a + r_b d_b + r_c d_c) / 24``
  and ``∫ x x^T dV = sum_f J_f (2 sum_k r_k^2 d_k d_k^T + sum_{k<l} r_k r_l (d_k d_l^T +
  d_l d_k^T)) / 120`` as matrix products ``(3 or 6, F) @ (F, g)``; covariance about the
  centroid, batched ``eigh`` of ``(g, 3, 3)`` for the principal axes;
* extents: ranges of ``r_i (d_i . e_k)`` over the vertices for each principal axis ``e_k`` (the
  centroid cancels in a range, the axis signs do not matter);
* convexity: a grain none of whose edges is reflex is convex (see :func:`convex_grains`), its
  hull is the radial mesh itself and its convexity is exactly 1; the other grains go to Qhull
  (:func:`hull_volumes`), serially or in worker processes.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..errors import MeshQualityError

#: An edge is reflex when its orientation determinant exceeds this times the sum of the
#: magnitudes of the four terms of its expansion (about 10x the rounding bound of the sum).
EDGE_TOLERANCE = 2e-14

#: Qhull options of the hull volumes: "Qt" (triangulated output, which scipy requires) and
#: nothing else; the volume is the same as scipy's default options to round-off.
QHULL_OPTIONS = "Qt"

_PAIRS = ((0, 0), (1, 1), (2, 2), (0, 1), (0, 2), (1, 2))   # xx yy zz xy xz yz


@dataclass(frozen=True, eq=False)
class Topology:
    """Constant per-direction-set coefficients of the radial-mesh polynomials.

    Attributes
    ----------
    directions : (M, 3) float64 array
    faces : (F, 3) int64 array
        Corners ``a, b, c`` of each face, outward.
    det : (F,) float64 array
        ``det(d_a, d_b, d_c)``.
    cross : (F, 3, 3) float64 array
        ``cross[f, :, 0] = d_b x d_c``, ``[:, :, 1] = d_c x d_a``, ``[:, :, 2] = d_a x d_b``.
    first : (3, 3, F) float64 array
        ``first[k] = d_k^T`` for corner ``k`` (transposed corner directions).
    second : (6, 6, F) float64 array
        Coefficients of the six products ``r_a^2, r_b^2, r_c^2, r_a r_b, r_a r_c, r_b r_c`` in
        ``120 ∫ x x^T dV / J`` (rows: the products; columns xx yy zz xy xz yz).
    edges : (E, 4) int64 array
        Each undirected edge once: ``(a, b, c, e)`` with faces ``(a, b, c)`` and ``(b, a, e)``.
    edge_det : (E, 4) float64 array
        ``det(d_b, d_c, d_e), det(d_a, d_c, d_e), det(d_a, d_b, d_e), det(d_a, d_b, d_c)``:
        the orientation ``det(x_b - x_a, x_c - x_a, x_e - x_a)`` of an edge is
        ``r_b r_c r_e K0 - r_a r_c r_e K1 + r_a r_b r_e K2 - r_a r_b r_c K3``.
    tiling : bool
        True when the faces tile the sphere once (closed 2-manifold, every ``det > 0``, solid
        angles summing to ``4 pi``): radial meshes are then embedded spheres, star-shaped about
        the origin, and the convexity shortcut is valid.
    """

    directions: np.ndarray
    faces: np.ndarray
    det: np.ndarray
    cross: np.ndarray
    first: np.ndarray
    second: np.ndarray
    edges: np.ndarray
    edge_det: np.ndarray
    tiling: bool


def _det3(a: np.ndarray, b: np.ndarray, c: np.ndarray) -> np.ndarray:
    return np.einsum("ij,ij->i", a, np.cross(b, c))


def _edges(faces: np.ndarray, m: int) -> tuple[np.ndarray, bool]:
    """(E, 4) edges ``(a, b, c, e)`` and whether every directed edge has exactly one twin."""
    a, b, c = faces[:, 0], faces[:, 1], faces[:, 2]
    start = np.concatenate([a, b, c])
    end = np.concatenate([b, c, a])
    opposite = np.concatenate([c, a, b])
    key = start * m + end
    order = np.argsort(key, kind="stable")
    sorted_key = key[order]
    unique = len(np.unique(sorted_key)) == len(key)
    twin_key = end * m + start
    pos = np.clip(np.searchsorted(sorted_key, twin_key), 0, len(key) - 1)
    found = sorted_key[pos] == twin_key
    manifold = bool(unique and found.all())
    keep = (start < end) & found
    twin = order[pos[keep]]
    edges = np.stack([start[keep], end[keep], opposite[keep], opposite[twin]], axis=1)
    return edges.astype(np.int64), manifold


def topology(directions: np.ndarray, faces: np.ndarray) -> Topology:
    """Coefficients of :class:`Topology` for checked ``directions (M, 3)``, ``faces (F, 3)``."""
    d = directions
    da, db, dc = d[faces[:, 0]], d[faces[:, 1]], d[faces[:, 2]]
    c_bc, c_ca, c_ab = np.cross(db, dc), np.cross(dc, da), np.cross(da, db)
    det = np.einsum("ij,ij->i", da, c_bc)
    cross = np.stack([c_bc, c_ca, c_ab], axis=2)
    corners = (da, db, dc)
    first = np.stack([x.T for x in corners])
    second = np.empty((6, 6, len(faces)))
    for row, (k, h) in enumerate(_PAIRS):
        u, v = corners[k], corners[h]
        for col, (p, q) in enumerate(_PAIRS):
            if k == h:
                second[row, col] = 2.0 * u[:, p] * u[:, q]
            else:
                second[row, col] = u[:, p] * v[:, q] + v[:, p] * u[:, q]
    edges, manifold = _edges(faces, len(d))
    ea, eb, ec, ee = (d[edges[:, k]] for k in range(4))
    edge_det = np.stack([_det3(eb, ec, ee), _det3(ea, ec, ee), _det3(ea, eb, ee),
                         _det3(ea, eb, ec)], axis=1)
    tiling = False
    if manifold and len(edges) * 2 == 3 * len(faces) and (det > 0).all():
        denom = 1.0 + np.einsum("ij,ij->i", da, db) + np.einsum("ij,ij->i", db, dc) \
            + np.einsum("ij,ij->i", dc, da)
        omega = 2.0 * np.arctan2(det, denom)          # Van Oosterom-Strackee solid angles
        tiling = bool(abs(omega.sum() - 4.0 * np.pi) < 1e-9)
    return Topology(directions=d, faces=faces, det=det, cross=cross, first=first,
                    second=second, edges=edges, edge_det=edge_det, tiling=tiling)


@dataclass
class ChunkResult:
    """Per-grain results of one chunk (entries not asked for are None)."""

    volume: np.ndarray | None = None
    area: np.ndarray | None = None
    extents: np.ndarray | None = None
    convex: np.ndarray | None = None


def measure_chunk(top: Topology, rt: np.ndarray, *, volume: bool, area: bool, extents: bool,
                  convex: bool) -> ChunkResult:
    """Descriptors of the ``g`` grains of one chunk.

    Parameters
    ----------
    top : Topology
    rt : (M, g) float64 array
        Radii, direction-major (the transpose of the usual ``(g, M)``), C-contiguous.
    volume, area, extents, convex : bool
        What to compute; ``extents`` needs the volume, which is then computed as well.

    Returns
    -------
    ChunkResult
        ``volume (g,)``, ``area (g,)``, ``extents (g, 3)`` (unsorted, along the principal
        axes), ``convex (g,)`` bool (no reflex edge, only when ``top.tiling``).
    """
    out = ChunkResult()
    f = top.faces
    ra, rb, rc = rt[f[:, 0]], rt[f[:, 1]], rt[f[:, 2]]               # (F, g) each
    products = np.empty((len(f), 3, rt.shape[1]))
    np.multiply(rb, rc, out=products[:, 0])
    np.multiply(rc, ra, out=products[:, 1])
    np.multiply(ra, rb, out=products[:, 2])
    if volume or extents:
        j = products[:, 2] * rc
        j *= top.det[:, None]                                        # J_f (F, g)
        out.volume = j.sum(axis=0) / 6.0
    if area:
        n = np.matmul(top.cross, products)                           # (F, 3, g) doubled normals
        n *= n
        norm = n.sum(axis=1)
        np.sqrt(norm, out=norm)
        out.area = norm.sum(axis=0) / 2.0
    if extents:
        out.extents = _extents(top, rt, j, (ra, rb, rc), products, out.volume)
    if convex and top.tiling:
        out.convex = _no_reflex_edge(top, rt)
    return out


def _extents(top: Topology, rt, j, corners, products, volume) -> np.ndarray:
    jr = [j * r for r in corners]                                    # J r_k (F, g)
    m1 = sum(top.first[k] @ jr[k] for k in range(3)) / 24.0           # (3, g)
    terms = [jr[0] * corners[0], jr[1] * corners[1], jr[2] * corners[2],
             j * products[:, 2], j * products[:, 1], j * products[:, 0]]   # ab, ac (= ca), bc
    m2 = sum(top.second[k] @ terms[k] for k in range(6)) / 120.0    # (6, g)
    g = rt.shape[1]
    cov = np.empty((g, 3, 3))
    for col, (p, q) in enumerate(_PAIRS):
        cov[:, p, q] = cov[:, q, p] = m2[col] - m1[p] * m1[q] / volume
    _, axes = np.linalg.eigh(cov)                                    # columns = axes
    proj = np.matmul(top.directions, axes)                           # (g, M, 3): d_i . e_k
    proj *= rt.T[:, :, None]
    return proj.max(axis=1) - proj.min(axis=1)


def _no_reflex_edge(top: Topology, rt: np.ndarray) -> np.ndarray:
    """(g,) True for the grains none of whose edges is reflex.

    The mesh is then convex: with no reflex edge the Gauss image of every vertex is a
    spherical polygon turning one way, the Gauss images of all faces, edges and vertices cover
    the sphere (every direction is the outward normal at a farthest point) with total area
    ``4 pi`` (Gauss-Bonnet: the angle defects of a sphere add up to ``4 pi``), hence exactly
    once, so every vertex is locally convex, and a closed, connected, locally convex surface
    bounds a convex body (Tietze-Nakajima). Edges flat within the rounding bound count as
    convex: the hull volume then differs from the mesh volume by round-off.
    """
    e = top.edges
    ra, rb, rc, re = rt[e[:, 0]], rt[e[:, 1]], rt[e[:, 2]], rt[e[:, 3]]   # (E, g)
    k = top.edge_det
    ab = ra * rb
    ce = rc * re
    t0 = rb * ce
    t1 = ra * ce
    t2 = ab * re
    t3 = ab * rc
    bound = t0 + t1
    bound += t2
    bound += t3                                     # >= sum of |terms| since |K| <= 1
    orient = t0 * k[:, 0, None]
    t1 *= k[:, 1, None]
    orient -= t1
    t2 *= k[:, 2, None]
    orient += t2
    t3 *= k[:, 3, None]
    orient -= t3
    bound *= EDGE_TOLERANCE
    return ~(orient > bound).any(axis=0)


def _one_hull_volume(item: tuple[int, np.ndarray]) -> float:
    """Qhull volume of one grain's points (``item = (grain index, (n, 3) points)``)."""
    from scipy.spatial import ConvexHull, QhullError

    index, points = item
    try:
        return float(ConvexHull(points, qhull_options=QHULL_OPTIONS).volume)
    except (QhullError, ValueError) as exc:
        raise MeshQualityError(
            None, f"grain #{index}: the convex hull of its vertices cannot be built "
                  f"({str(exc).splitlines()[0]})") from exc


def hull_task(directions: np.ndarray, task: tuple[np.ndarray, np.ndarray]) -> np.ndarray:
    """Worker side of the parallel hulls: ``task = (grain indices (b,), radii (b, M))`` ->
    ``(b,)`` Qhull volumes of the radial meshes on ``directions (M, 3)``."""
    indices, radii = task
    return np.array([_one_hull_volume((int(i), r[:, None] * directions))
                     for i, r in zip(indices, radii, strict=True)], dtype=np.float64)
