"""A closed surface for grains that no radial function describes: an implicit surface.

Concave grains (a groove, a hook, a dent seen from the centroid) have directions whose ray
crosses the surface several times; the radial fit keeps one crossing and rejects the points of
the other sheets. :func:`implicit_surface` makes no such assumption:

1. **oriented normals**: the normals (from the file, or by principal components of the 16
   nearest neighbours) are given one consistent sign by :mod:`grainshape.io._orient`
   (spanning-tree propagation, Hoppe et al. 1992, each connected part started at its point
   farthest from the centroid, oriented outward);
2. **signed distance** (:mod:`grainshape.io._imls`): the implicit moving-least-squares
   distance ``f(x) = sum_i w_i(x) d_i(x) / sum_i w_i(x)`` over the 12 nearest points, ``d_i``
   the distance along ``n_i`` to point ``i``'s osculating quadric (within the reach of the
   neighbours it was fitted to; beyond it the quadric's height is not extrapolated), Gaussian
   weights ``w_i = exp(-|x - p_i|^2 / h_i^2)`` whose width follows the local point spacing
   (``h_i`` the mean distance of point ``i`` to its 8 nearest neighbours, at least
   three times the noise): sparse regions (a large flat triangle's vertices) are bridged, noise is
   averaged over some 20 points;
3. **zero set**: ``f`` is evaluated on the grid nodes near the points (a band a few cells wider than
   the sparsest spacing), the other nodes are inside or outside as the connected region of the
   grid they belong to (a region touching the grid's border is outside; another takes the sign of
   the distance at a few of its nodes). Where the distance at the band's edge disagrees with
   the region beyond (:func:`band_mismatch`), the normals nearby face the wrong way: the
   subtrees of the orientation's spanning tree that hold the points nearest to those places
   are tried flipped, and the flip that leaves the fewest mismatched nodes is kept (up to three
   times; stone_106's pit). One solid is kept (:func:`_one_solid`: the largest inside region,
   its bubbles filled), and :func:`~grainshape.io._marching.marching_tetrahedra` extracts
   the closed surface ``f = 0``. The grid step is 1.5 times the median point spacing, at most
   1/48 and at least 1/200 of the cloud's largest extent.

The grain's properties are then measured on this mesh like on any other, and its radial function
is sampled from it as from a mesh (the outermost crossing of each ray).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..errors import MeshQualityError
from ..mesh import plane_bases
from ._grid_knn import grid_neighbours
from ._orient import orient_normals, orientation_tree, subtree_flips
from ._planes import neighbourhood_planes

__all__ = ["ImplicitSurface", "implicit_surface", "orient_normals"]

_IMLS_K = 12
_WIDTH = 1.0        # h_i = _WIDTH x local spacing of point i
_NOISE_WIDTH = 3.0  # ... and at least _NOISE_WIDTH x the noise along the normal
_MIN_CELLS, _MAX_CELLS = 48, 200
_ORIENT_K = 10
_PLANE_K = 12
_STEP = 1.5       # grid step = _STEP x the median point spacing
_QUAD_K = 12      # neighbours of each point's quadric
_MISMATCH_SHARE = 1e-3  # orientation repair: mismatched band nodes, share of the band ...
_MISMATCH_MIN = 10      # ... and number, below which nothing is tried
_RIDGE = 1e-3     # ridge of the quadric fits, relative to the mean squared tangential offset


@dataclass(frozen=True)
class ImplicitSurface:
    """Result of :func:`implicit_surface`: the closed mesh and how it was made."""

    vertices: np.ndarray
    faces: np.ndarray
    step: float
    cells: tuple
    normals_flipped: int


def surface_points(points: np.ndarray, seeds: np.ndarray | None = None, *, k: int = _PLANE_K,
                   neighbours: tuple | None = None):
    """(N,) bool: the points that lie on the surface sampled by their neighbours, and (N,) spacing.

    Left out: **isolated** points, whose distance to their 3rd nearest neighbour ``s`` exceeds 3
    times the median of their ``k`` neighbours' (a stray point: its neighbours are denser than
    it); points **off the plane** of their ``k`` nearest neighbours (itself left out) by more than
    ``max(4 sigma, s / 2)``, ``sigma`` the robust scale (1.4826 x median) of all the heights, the
    noise (flying pixels; a point of the surface is within the noise of its neighbours' plane, or
    within half its spacing where the neighbours span an edge); and, given ``seeds`` (points
    known to be on the grain: the radial fit's inliers), the points not linked to a seed through
    neighbours nearer than 3 times the smaller of their spacings (a cluster of stray points away
    from the grain). The spacing returned is the mean distance to the 8 nearest neighbours.
    ``neighbours``: (distances, indices) of each point's nearest points (itself first, at least
    ``k + 1`` of them), when already found.
    """
    from scipy.sparse import coo_matrix
    from scipy.sparse.csgraph import connected_components
    from scipy.spatial import cKDTree

    n = len(points)
    k = min(k, n - 1)
    if neighbours is not None and neighbours[1].shape[1] >= k + 1:
        dist, nb = neighbours[0][:, :k + 1], neighbours[1][:, :k + 1]
    else:
        dist, nb = cKDTree(points).query(points, k=k + 1)
    s3 = dist[:, 3]
    mean8 = dist[:, 1:9].mean(axis=1)
    height = _plane_height(points, points, nb)
    sigma = 1.4826 * float(np.median(height))
    isolated = s3 > 3.0 * np.median(s3[nb[:, 1:]], axis=1)
    on = ~(isolated | (height > np.maximum(4.0 * sigma, 0.5 * s3)))
    if seeds is not None and seeds.any():
        i = np.repeat(np.arange(n), 8)
        j = nb[:, 1:9].ravel()
        d = dist[:, 1:9].ravel()
        ok = on[i] & on[j] & (d <= 3.0 * np.minimum(s3[i], s3[j]))
        g = coo_matrix((np.ones(int(ok.sum())), (i[ok], j[ok])), shape=(n, n))
        _, lab = connected_components(g, directed=False)
        linked = np.zeros(lab.max() + 1, bool)
        linked[lab[seeds & on]] = True
        on &= linked[lab]
    return on, mean8


def _plane_height(x, points, nb):
    """Distance of each ``x`` to the principal-component plane of its neighbours ``nb[:, 1:]``."""
    c, normal = neighbourhood_planes(points, nb[:, 1:])
    return np.abs(np.einsum("ni,ni->n", x - c, normal))


def on_surface(points: np.ndarray, which: np.ndarray, seeds: np.ndarray, *,
               k: int = _PLANE_K) -> np.ndarray:
    """(M,) bool: whether the points ``which`` (indices) pass the tests of
    :func:`surface_points`: not isolated, on their neighbours' plane, and linked to a seed.

    Only the points asked about and their neighbours are looked at: the links are those of the
    points asked about to their 8 nearest neighbours, and a neighbour that is a seed (``seeds``,
    (N,) bool) and not asked about is taken to be on the surface; the noise ``sigma`` is the
    robust scale of the heights of at most 2000 points spread through the cloud. A quick count
    of the points off a fit that are on the grain's surface, for clouds whose fit leaves few.
    """
    from scipy.sparse import coo_matrix
    from scipy.sparse.csgraph import connected_components
    from scipy.spatial import cKDTree

    which = np.asarray(which, dtype=np.int64)
    n = len(points)
    k = min(k, n - 1)
    if not len(which):
        return np.zeros(0, bool)
    tree = cKDTree(points)
    sample = np.arange(0, n, max(1, n // 2000))
    ds, ns = tree.query(points[sample], k=k + 1)
    sigma = 1.4826 * float(np.median(_plane_height(points[sample], points, ns)))
    dist, nb = tree.query(points[which], k=k + 1)
    height = _plane_height(points[which], points, nb)
    s3 = dist[:, 3]
    around = np.unique(nb[:, 1:])
    s3_all = np.zeros(n)
    s3_all[around] = tree.query(points[around], k=4)[0][:, 3]
    isolated = s3 > 3.0 * np.median(s3_all[nb[:, 1:]], axis=1)
    on = ~(isolated | (height > np.maximum(4.0 * sigma, 0.5 * s3)))
    # links: asked-about points that pass to their neighbours, seeds or passing asked-about
    on_all = np.asarray(seeds, bool).copy()
    on_all[which] = on
    s3_all[which] = s3
    i = np.repeat(which, 8)
    j = nb[:, 1:9].ravel()
    ok = on_all[i] & on_all[j] & (dist[:, 1:9].ravel() <= 3.0 * np.minimum(s3_all[i],
                                                                          s3_all[j]))
    _, lab = connected_components(coo_matrix((np.ones(int(ok.sum())), (i[ok], j[ok])),
                                             shape=(n, n)), directed=False)
    asked = np.zeros(n, bool)
    asked[which] = True
    linked = np.zeros(lab.max() + 1, bool)
    linked[lab[seeds & ~asked]] = True
    return on & linked[lab[which]]


def point_quadrics(pts, nrm, nb):
    """(N, 2, 3) tangent frames and (N, 3) curvature terms of each point's osculating quadric.

    The height ``z`` of each neighbour ``nb[i, 1:]`` above the tangent plane of point ``i``
    (normal ``nrm[i]``, through ``p_i``) is fitted by least squares as
    ``q(t) = c0 t1^2 + c1 t1 t2 + c2 t2^2`` of its tangential offset ``t``, with a small ridge
    (``_RIDGE`` of the mean squared offset) so that collinear neighbours give a flat quadric.
    """
    from ._imls import quadric_fits

    fr = np.stack(plane_bases(nrm), axis=1)         # (N, 2, 3) unit tangents
    c, reach = quadric_fits(pts, nrm, fr, nb[:, 1:], _RIDGE)
    return fr, c, reach


def _imls(x, pts, nrm, width, tree, quad):
    """Implicit moving-least-squares signed distance at the points ``x``
    (:func:`~grainshape.io._imls.imls_values`).

    Each point contributes its signed distance along its normal to its tangent plane, less
    the height of its osculating quadric at the tangential offset (``quad``, from
    :func:`point_quadrics`): the distance to the point's curved surface, not to its plane, so
    that the zero set follows the curvature of the points instead of bulging beyond them
    between sparse points (the plane of a point lies outside a convex surface everywhere
    but at the point).
    """
    from ._imls import imls_values

    k = min(_IMLS_K, len(pts))
    d, nb = tree.query(x, k=k)
    return imls_values(x, nb.reshape(len(x), k), d.reshape(len(x), k), pts, nrm, width, *quad)


def band_mismatch(values, near):
    """(nx, ny, nz) bool: the band nodes (``near``) next to a node beyond the band (one of their
    6 neighbours) of the other sign. The band holds the surface with a margin, so the distance
    at its edge has the sign of the region beyond: a mismatch is a place where the normals of
    the points nearby face the wrong way (the surface then runs along the band's edge)."""
    neg = values < 0
    out = np.zeros(values.shape, bool)
    for axis in range(3):
        for shift in (1, -1):
            out |= ~np.roll(near, shift, axis) & (np.roll(neg, shift, axis) != neg)
    return out & near


def _border_regions(lab):
    """The labels of the regions of a labelled (nx, ny, nz) grid that touch its border."""
    return np.unique(np.concatenate([np.take(lab, [0, -1], axis=axis).ravel()
                                     for axis in range(3)]))


class _BandField:
    """The implicit distance on the band's nodes, the sign of each grid region beyond it
    (probed at a few of its nodes), and the nodes' nearest points kept, so that the values after
    flipping a few normals are recomputed on the nodes those points reach only."""

    def __init__(self, near, cells, origin, step, pts, width, tree, big):
        from scipy import ndimage

        self.cells, self.near, self.big = cells, near, big
        self.pts, self.width = pts, width
        self.position = lambda idx: origin + step * np.stack(np.unravel_index(idx, cells),
                                                             axis=1)
        k = min(_IMLS_K, len(pts))
        self.band = np.flatnonzero(near)
        self.x = self.position(self.band)
        self.d, self.nb = grid_neighbours(pts, self.x, self.band, cells, step, k, tree)
        lab, n_lab = ndimage.label(~near.reshape(cells))
        self.lab = lab.ravel()
        self.n_lab = n_lab
        border = np.zeros(n_lab + 1, bool)
        border[_border_regions(lab)] = True
        self.inner = np.flatnonzero(~border[1:]) + 1
        if len(self.inner):
            # a region inside takes the sign of the distance at its first 5 nodes (fewer when
            # it has fewer: the rest of the probes are not counted)
            nodes = np.flatnonzero(np.isin(self.lab, self.inner))
            order = nodes[np.argsort(self.lab[nodes], kind="stable")]
            starts = np.searchsorted(self.lab[order], self.inner)
            probe = order[np.minimum(starts[:, None] + np.arange(5)[None, :], len(order) - 1)]
            self.same = self.lab[probe] == self.inner[:, None]
            self.probe_x = self.position(probe.ravel())
            pd, pn = tree.query(self.probe_x, k=k)
            self.probe_d, self.probe_nb = pd.reshape(len(self.probe_x), k), pn.reshape(
                len(self.probe_x), k)
        self.tree = tree

    def _imls(self, x, nb, d, nrm, quad):
        from ._imls import imls_values

        return imls_values(x, nb, d, self.pts, nrm, self.width, *quad)

    def values(self, nrm, quad, previous=None, changed=None):
        """(nx, ny, nz) values; with ``previous`` values and the ``changed`` (N,) bool points
        whose normals changed, only the nodes whose neighbours include one are recomputed."""
        if previous is None:
            values = np.zeros(int(np.prod(self.cells)))
            values[self.band] = self._imls(self.x, self.nb, self.d, nrm, quad)
        else:
            values = previous.ravel().copy()
            hit = np.flatnonzero(changed[self.nb].any(axis=1))
            values[self.band[hit]] = self._imls(self.x[hit], self.nb[hit], self.d[hit], nrm,
                                                quad)
        sign = np.ones(self.n_lab + 1)
        if len(self.inner):
            fp = self._imls(self.probe_x, self.probe_nb, self.probe_d, nrm,
                            quad).reshape(self.same.shape)
            sign[self.inner] = np.where((np.sign(fp) * self.same).sum(axis=1) < 0, -1.0, 1.0)
        far = ~self.near
        values[far] = self.big * sign[self.lab[far]]
        return values.reshape(self.cells)


def _repair_orientation(values, field, nrm, quad, otree, rounds: int = 3, evaluations: int = 24):
    """The field, normals and number of normals flipped after up to ``rounds`` repairs of the
    orientation: while some band nodes mismatch (:func:`band_mismatch`), the subtrees of the
    orientation tree that :func:`~grainshape.io._orient.subtree_flips` proposes for the points
    nearest to them (nested: each holds most of those points) are tried, at most
    ``evaluations`` of them, and the one leaving the fewest mismatched nodes is kept when it
    lowers their count. Nothing is tried while fewer than ``_MISMATCH_SHARE`` of the band's
    nodes (and ``_MISMATCH_MIN``) mismatch: a node or two where the noise puts the distance's
    zero near the band's edge (2 of 88 000 on a 40 000-point cloud of stone_054 at 0.5 % noise;
    stone_106's pit: 154 of 36 600)."""
    near = field.near.reshape(field.cells)
    bad = band_mismatch(values, near)
    count, repaired = int(bad.sum()), 0
    least = max(_MISMATCH_MIN, _MISMATCH_SHARE * len(field.band))
    for _ in range(rounds):
        if count < least:
            break
        blamed = field.tree.query(field.position(np.flatnonzero(bad.ravel())))[1]
        best = None
        for flip in subtree_flips(otree, blamed, tries=evaluations):
            n2 = np.where(flip[:, None], -nrm, nrm)
            q2 = (quad[0], np.where(flip[:, None], -quad[1], quad[1]), quad[2])
            v2 = field.values(n2, q2, values, flip)
            b2 = band_mismatch(v2, near)
            if best is None or b2.sum() < best[0]:
                best = (int(b2.sum()), v2, n2, q2, b2, int(flip.sum()))
        if best is None or best[0] >= count:
            break
        count, values, nrm, quad, bad, n_flip = best
        repaired += n_flip
    return values, nrm, repaired


def _one_solid(values, big):
    """``values`` with one inside region: the largest connected region of negative nodes (26
    neighbours: a superset of the marching tetrahedra's edges) kept, the others made positive
    (specks of the distance's noise away from the grain), and the positive regions it encloses
    (bubbles, cavities) made negative. The zero set is then the grain's outer surface alone:
    the nodes changed are not neighbours of the ones kept on the other side of it, so the kept
    surface is unchanged, and the mesh check has no components to sort out."""
    from scipy import ndimage

    full = np.ones((3, 3, 3), bool)
    inside = values < 0
    lab, n = ndimage.label(inside, structure=full)
    if n > 1:
        size = np.bincount(lab.ravel())
        size[0] = 0
        inside = lab == int(np.argmax(size))
    lab, n = ndimage.label(~inside, structure=full)
    inside |= ~np.isin(lab, _border_regions(lab))
    out = values.copy()
    out[~inside & (values < 0)] = big
    out[inside & (values >= 0)] = -big
    return out


def implicit_surface(points, normals, spacing, *, noise: float = 0.0, where: str = "<points>",
                     neighbours: np.ndarray | None = None):
    """Closed surface ``f = 0`` of the implicit distance of oriented points (module docstring).

    Parameters
    ----------
    points : (N, 3) array
        Points of one grain's surface (:func:`surface_points`).
    normals : (N, 3) array or None
        Unit normals of any sign (oriented here); None: principal-component normals.
    spacing : (N,) array
        Mean distance of each point to its 8 nearest neighbours (:func:`surface_points`).
    noise : float
        Noise along the normal (a robust estimate, in the points' unit): the smallest width of
        the distance's weights is three times it.
    where : str
        Starts error messages.
    neighbours : (N, m) int array or None
        Each point's ``m = min(17, N)`` nearest points (itself first) when already found; a
        row holding a -1 (a neighbour that is not among ``points``) is searched here.

    Raises
    ------
    MeshQualityError
        The zero set is empty (no inside region).
    """
    from scipy import ndimage
    from scipy.spatial import cKDTree

    from ._marching import marching_tetrahedra

    pts = np.asarray(points, dtype=np.float64)
    # the sign from the smooth principal-component normals (sharp edges between exact facet
    # normals would mislead the propagation), the direction from the file's when it has them
    tree = cKDTree(pts)
    m = min(17, len(pts))
    if neighbours is not None and neighbours.shape == (len(pts), m):
        nb = np.array(neighbours, dtype=np.int64)
        redo = np.flatnonzero((nb < 0).any(axis=1))
        if len(redo):
            nb[redo] = np.asarray(tree.query(pts[redo], k=m)[1]).reshape(len(redo), m)
    else:
        _, nb = tree.query(pts, k=m)
    pca = neighbourhood_planes(pts, nb)[1]
    pca, flipped, otree = orientation_tree(pts, pca, neighbours=nb)
    if normals is None:
        nrm = pca
    else:
        nrm = np.asarray(normals, dtype=np.float64)
        nrm = nrm / np.maximum(np.linalg.norm(nrm, axis=1, keepdims=True), 1e-300)
        nrm = np.where((np.einsum("ij,ij->i", nrm, pca) < 0)[:, None], -nrm, nrm)
    quad = point_quadrics(pts, nrm, nb[:, :_QUAD_K + 1])
    spacing = np.asarray(spacing, dtype=np.float64)
    width = np.maximum(_WIDTH * spacing, _NOISE_WIDTH * noise)
    lo, hi = pts.min(axis=0), pts.max(axis=0)
    extent = float((hi - lo).max())
    step = float(np.clip(_STEP * np.median(spacing), extent / _MAX_CELLS, extent / _MIN_CELLS))
    reach = 2.0 * width + 1.5 * step  # the surface lies within this of the nearest point
    pad = float(reach.max()) + 2 * step
    origin = lo - pad
    cells = tuple(int(c) for c in np.ceil((hi - lo + 2 * pad) / step).astype(int) + 1)
    # band: nodes nearer to an occupied node than that node's points reach (distance transform)
    ijk = np.rint((pts - origin) / step).astype(np.int64)
    flat_ijk = np.ravel_multi_index(ijk.T, cells)
    cell_reach = np.zeros(int(np.prod(cells)))
    np.maximum.at(cell_reach, flat_ijk, reach / step)
    occ = (cell_reach > 0).reshape(cells)
    dist, nearest = ndimage.distance_transform_edt(~occ, return_indices=True)
    near = (dist.ravel() <= cell_reach[np.ravel_multi_index(nearest.reshape(3, -1), cells)])
    field = _BandField(near, cells, origin, step, pts, width, tree, big=float(reach.max()))
    values = field.values(nrm, quad)
    values, nrm, repaired = _repair_orientation(values, field, nrm, quad, otree)
    flipped += repaired
    if not (values < 0).any():
        raise MeshQualityError(where, "no inside found for the implicit surface of the points "
                                      "(are the normals consistent?)")
    values = _one_solid(values, float(reach.max()))
    v, f = marching_tetrahedra(values, origin, step)
    v, f = _largest_shell(v, f)
    return ImplicitSurface(v, f, step, cells, flipped)


def _largest_shell(v, f):
    """The component of the marching tetrahedra's mesh (closed and outward by construction)
    that holds the most volume, its vertices renumbered: the inside region kept by
    :func:`_one_solid` is connected through its nodes' 26 neighbours, the tetrahedra's edges
    join fewer, so a few nodes touching it at a corner may make a shell of their own."""
    from scipy.sparse import coo_matrix
    from scipy.sparse.csgraph import connected_components

    if not len(f):
        return v, f
    n = len(v)
    g = coo_matrix((np.ones(2 * len(f)), (np.r_[f[:, 0], f[:, 1]], np.r_[f[:, 1], f[:, 2]])),
                   shape=(n, n))
    n_comp, lab = connected_components(g, directed=False)
    if n_comp == 1:
        return v, f
    c = v.mean(axis=0)
    a, b, d = (v[f[:, i]] - c for i in range(3))
    vol = np.bincount(lab[f[:, 0]], weights=np.einsum("ij,ij->i", a, np.cross(b, d)),
                      minlength=n_comp)
    f = f[lab[f[:, 0]] == int(np.argmax(vol))]
    used = np.zeros(n, bool)
    used[f.ravel()] = True
    return v[used], (np.cumsum(used) - 1)[f]
