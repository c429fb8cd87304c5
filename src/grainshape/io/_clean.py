"""Cleaning a scanned point cloud: stray points, debris, the floor or turntable, normals.

:func:`clean_points` applies, in this order:

1. **floor / turntable** (``floor="auto"``): RANSAC for the plane holding most points (tolerance
   1 % of the cloud's diagonal, 256 trial planes drawn from ``rng`` and scored on 5000 of the
   points, the best refined by least squares on its inliers). It is taken as a floor, and removed with every point beyond it, only when it is
   one: at least 5 % of the points, the other points (the grain) at least 95 % on one side of it,
   and its inliers spread over a larger area than the grain's shadow on it (2-D convex hulls,
   ratio > 1.5). A flat face of the grain is never wider than the grain's own shadow, so a
   facet is not mistaken for a floor. ``floor="remove"`` insists (the grain need not lie on one
   side: the plane is removed whenever it holds 5 % of the points and is wider than the grain's
   shadow, so that a grain without a floor loses nothing), ``floor="keep"`` skips the step;
2. **stray points**, judged against the **local** point spacing, so that a scan whose density
   varies 50 times (a scanner mesh's vertices: large flat triangles carry few of them) keeps its
   sparse regions: ``s_i``, the distance of point ``i`` to its 3rd nearest neighbour, is
   compared with the median ``s_j`` of its 8 nearest neighbours; a point is stray when it is
   isolated (``s_i`` above 3 times that median) **and** off the surface of its neighbours (its
   distance to their principal-component plane above half of ``s_i``). A point of a sparse
   region lies in the plane of its neighbours however far they are; a flying pixel or a point of
   the scatter around a scan lies off it;
3. **debris**: the graph of the 8 nearest neighbours, an edge kept when it is at most 3 times
   the geometric mean of its two points' spacings ``s`` (neighbours whose spacings differ up to
   9 times stay linked); the largest connected group is the grain, the other groups are dropped
   and counted: a blob away from the grain, and the scatter of stray points around a scan, whose
   points are far from the grain compared with the grain's spacing;
4. **normals**: kept from the file when it has them (``normals`` given), else estimated by
   principal components of the 16 nearest neighbours and oriented outward (away from the mean of
   the points, which is inside a star-shaped grain).

Points near the surface but off it (flying pixels) survive these tests; the robust weights of
:func:`~grainshape.scan.fit_radial_surface` take care of them.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ._planes import neighbourhood_planes

__all__ = ["CleanedPoints", "clean_points", "estimate_normals", "FloorPlane", "floor_plane"]

_FLOOR_TOL = 0.01
_FLOOR_TRIALS = 256
_FLOOR_MIN = 0.05
_FLOOR_SIDE = 0.95
_FLOOR_SPREAD = 1.5
_K = 8             # neighbours of the local tests
_SPACING_K = 3     # spacing s_i: the distance to the 3rd nearest neighbour
_STRAY_FACTOR = 3.0
_OFF_PLANE = 0.5
_LINK_FACTOR = 3.0
_NORMAL_K = 16
#: nearest points (each point itself first) kept with the cleaned points when the normals are
#: estimated: enough for the normals (16), the surface tests (13) and the implicit surface (17)
NEIGHBOURS_K = 17


@dataclass(frozen=True)
class CleanedPoints:
    """Outcome of :func:`clean_points`: the grain's points and what was removed."""

    points: np.ndarray
    normals: np.ndarray
    normals_source: str  # "file" or "estimated"
    floor_points: int
    stray_points: int
    debris_points: int
    debris_groups: int
    spacing: np.ndarray  # (N,) local spacing: distance of each point to its 3rd nearest neighbour
    noise: float = 0.0  # robust scale of the points' heights above their neighbours' planes
    # (distances, indices) of each point's NEIGHBOURS_K nearest points among the points kept
    # (itself first); None for a cloud of at most _K + 1 points
    neighbours: tuple | None = None


def _plane_from(p3):
    n = np.cross(p3[:, 1] - p3[:, 0], p3[:, 2] - p3[:, 0])
    ln = np.linalg.norm(n, axis=1)
    ok = ln > 0
    n = n[ok] / ln[ok, None]
    return n, np.einsum("ij,ij->i", n, p3[ok, 0])


def _hull_area(xy):
    from ..errors import MeshQualityError
    from ..geometry._hull import hull_volume

    try:
        return hull_volume(xy)        # an area: the points are 2D
    except MeshQualityError:          # fewer than 3 points, or collinear: no area
        return 0.0


@dataclass(frozen=True)
class FloorPlane:
    """The plane holding most points of a cloud (:func:`floor_plane`), oriented towards the rest."""

    inliers: np.ndarray  # (N,) bool: within the tolerance of the plane
    height: np.ndarray   # (N,) signed distance to the plane, positive on the side of most points
    share: float         # share of the points on the plane
    above: float         # share of the other points on its positive side
    spread: float        # the plane's points' 2-D hull area over the shadow of the points above

    @property
    def is_floor(self) -> bool:
        """A floor or turntable: a large flat patch beyond the grain's footprint, with the grain
        on one side of it."""
        return self.share >= _FLOOR_MIN and self.above >= _FLOOR_SIDE and self.is_wide

    @property
    def is_wide(self) -> bool:
        """Holds 5 % of the points, spread wider than the grain's shadow on it (a flat face of
        the grain never is)."""
        return self.share >= _FLOOR_MIN and self.spread >= _FLOOR_SPREAD


def floor_plane(pts, rng) -> FloorPlane | None:
    """RANSAC and least-squares plane holding most points (module docstring), or None."""
    n = len(pts)
    if n < 50:
        return None
    diag = float(np.linalg.norm(np.ptp(pts, axis=0)))
    tol = _FLOOR_TOL * diag
    sub = pts if n <= 5_000 else pts[rng.choice(n, 5_000, replace=False)]
    trip = sub[rng.integers(0, len(sub), size=(_FLOOR_TRIALS, 3))]
    normal, offset = _plane_from(trip)
    if not len(normal):
        return None
    counts = (np.abs(sub @ normal.T - offset) < tol).sum(axis=0)
    best = int(np.argmax(counts))
    inl = np.abs(pts @ normal[best] - offset[best]) < tol
    if inl.sum() < 3:
        return None
    # refine: least-squares plane of the inliers
    q = pts[inl]
    c = q.mean(axis=0)
    nrm = np.linalg.svd(q - c, full_matrices=False)[2][2]
    h = (pts - c) @ nrm
    inl = np.abs(h) < tol
    rest = h[~inl]
    if not len(rest):
        return FloorPlane(inl, h, float(inl.mean()), 0.0, 0.0)
    above = float((rest > 0).mean())
    if above < 0.5:
        nrm, h, rest, above = -nrm, -h, -rest, 1 - above
    e1 = np.linalg.svd(np.eye(3) - np.outer(nrm, nrm))[0][:, :2]
    spread = _hull_area(pts[inl] @ e1) / max(_hull_area(pts[~inl][rest > 0] @ e1), 1e-300)
    return FloorPlane(inl, h, float(inl.mean()), above, float(spread))


def _find_floor(pts, mode, rng):
    """Mask of the points to drop as floor (and beyond it), or None. ``"auto"`` takes the plane
    when it is a floor (:attr:`FloorPlane.is_floor`); ``"remove"`` also when other points lie
    beyond it (a scan of the table's underside, a clamp), but still only a plane wider than the
    grain's shadow: a grain without a floor keeps its flat faces."""
    plane = floor_plane(pts, rng)
    if plane is None or not (plane.is_floor if mode == "auto" else plane.is_wide):
        return None
    return plane.inliers | (plane.height < 0)


def estimate_normals(points: np.ndarray, *, k: int = _NORMAL_K,
                     neighbours: np.ndarray | None = None) -> np.ndarray:
    """(N, 3) unit normals: smallest principal axis of the k nearest neighbours, oriented outward.

    ``neighbours``: (N, m >= k) indices of each point's nearest points (itself first), when
    already found; their first ``k`` columns are used."""
    from scipy.spatial import cKDTree

    k = min(k, len(points))
    if neighbours is not None and neighbours.shape[1] >= k:
        nb = neighbours[:, :k]
    else:
        _, nb = cKDTree(points).query(points, k=k)
    n = neighbourhood_planes(points, nb)[1]
    out = np.einsum("ij,ij->i", n, points - points.mean(axis=0)) < 0
    n[out] *= -1
    return n


def clean_points(points, normals=None, *, floor: str = "auto",
                 rng: int | np.random.Generator | None = 0) -> CleanedPoints:
    """Remove floor, stray points and debris from a scanned cloud; normals from the file or estimated."""
    from scipy.sparse import coo_matrix
    from scipy.sparse.csgraph import connected_components
    from scipy.spatial import cKDTree

    rng = np.random.default_rng(rng)
    pts = np.asarray(points, dtype=np.float64)
    nrm = None if normals is None else np.asarray(normals, dtype=np.float64)
    keep = np.ones(len(pts), bool)
    n_floor = 0
    if floor != "keep":
        drop = _find_floor(pts, floor, rng)
        if drop is not None:
            n_floor = int(drop.sum())
            keep &= ~drop
    idx = np.flatnonzero(keep)
    n_stray = n_debris = n_groups = 0
    spacing = np.zeros(0)
    noise = 0.0
    near = None
    if len(idx) > _K + 1:
        p = pts[idx]
        # one search serves the tests (8 nearest), the normals and the implicit surface (16, 17)
        dist, nb = cKDTree(p).query(p, k=min(NEIGHBOURS_K, len(p)))
        s = dist[:, _SPACING_K]
        stray, noise = _stray(p, s, nb[:, 1:_K + 1])
        n_stray = int(stray.sum())
        good = np.flatnonzero(~stray)
        # neighbour graph of the points kept (edges to stray points dropped)
        remap = np.full(len(p), -1)
        remap[good] = np.arange(len(good))
        i = np.repeat(np.arange(len(good)), _K)
        j = remap[nb[good, 1:_K + 1]].ravel()
        d = dist[good, 1:_K + 1].ravel()
        s_good = s[good]
        ok = (j >= 0)
        ok[ok] &= d[ok] <= _LINK_FACTOR * np.sqrt(s_good[i[ok]] * s_good[j[ok]])
        g = coo_matrix((np.ones(int(ok.sum())), (i[ok], j[ok])), shape=(len(good), len(good)))
        n_comp, lab = connected_components(g, directed=False)
        idx, spacing = idx[good], s_good
        kept = good
        if n_comp > 1:
            sizes = np.bincount(lab)
            main = lab == int(np.argmax(sizes))
            n_debris = int((~main).sum())
            n_groups = n_comp - 1
            idx, spacing, kept = idx[main], spacing[main], good[main]
        near = _kept_neighbours(p, dist, nb, kept)
    p = pts[idx]
    if nrm is not None:
        ln = np.linalg.norm(nrm[idx], axis=1, keepdims=True)
        good = np.isfinite(ln).all() and (ln > 0).all()
    if nrm is not None and good:
        n_out, source = nrm[idx] / ln, "file"
    else:
        n_out = estimate_normals(p, neighbours=None if near is None else near[1])
        source = "estimated"
    if len(spacing) != len(p):
        spacing = _spacing(p)
    return CleanedPoints(p, n_out, source, n_floor, n_stray, n_debris, n_groups, spacing, noise,
                         near)


def _kept_neighbours(p, dist, nb, kept):
    """(distances, indices) of the ``min(NEIGHBOURS_K, n)`` nearest points of the points
    ``kept`` (indices into ``p``) among themselves, from the search ``dist, nb`` among all of
    ``p``: renumbered, and searched again for the rows that lost a neighbour."""
    from scipy.spatial import cKDTree

    n, m = len(kept), min(NEIGHBOURS_K, len(kept))
    if n == len(p):
        return dist, nb
    renumber = np.full(len(p), -1)
    renumber[kept] = np.arange(n)
    rows = renumber[nb[kept]]
    d, j = dist[kept][:, :m], rows[:, :m]
    redo = np.flatnonzero((rows < 0).any(axis=1) | (m < dist.shape[1]))
    if len(redo):
        q = p[kept]
        d2, j2 = cKDTree(q).query(q[redo], k=m)
        d[redo], j[redo] = np.reshape(d2, (len(redo), m)), np.reshape(j2, (len(redo), m))
    return d, j


def _spacing(p):
    """(N,) local spacing: the distance of each point to its 3rd nearest neighbour."""
    from scipy.spatial import cKDTree

    if len(p) <= _SPACING_K:
        return np.full(len(p), float(np.linalg.norm(np.ptp(p, axis=0))) if len(p) else 0.0)
    return cKDTree(p).query(p, k=_SPACING_K + 1)[0][:, _SPACING_K]


def _stray(p, s, nb):
    """Points isolated relative to their neighbours' spacing and off their neighbours' plane; and
    the noise: the robust scale (1.4826 x median) of every point's height above that plane."""
    c, normal = neighbourhood_planes(p, nb)
    height = np.abs(np.einsum("ni,ni->n", p - c, normal))
    ref = np.median(s[nb], axis=1)
    out = (s > _STRAY_FACTOR * ref) & (height > _OFF_PLANE * s)
    return out, 1.4826 * float(np.median(height))
