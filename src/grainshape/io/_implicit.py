"""A closed surface for grains that no radial function describes: an implicit surface.

Concave grains (a groove, a hook, a dent seen from the centroid) have directions whose ray
crosses the surface several times; the radial fit keeps one crossing and rejects the points of
the other sheets. :func:`implicit_surface` makes no such assumption:

1. **oriented normals**: the normals (from the file, or by principal components of the 16
   nearest neighbours) are given one consistent sign by propagation over the minimum spanning
   tree of the k-nearest-neighbour graph weighted by ``1 - |n_i . n_j|`` (Hoppe et al. 1992),
   each connected part started at its point farthest from the centroid, oriented outward;
2. **signed distance**: the implicit moving-least-squares distance (Kolluri 2008)
   ``f(x) = sum_i w_i(x) n_i . (x - p_i) / sum_i w_i(x)`` over the 12 nearest points, Gaussian
   weights ``w_i = exp(-|x - p_i|^2 / h_i^2)`` whose width follows the local point spacing
   (``h_i`` the mean distance of point ``i`` to its 8 nearest neighbours, at least
   three times the noise): sparse regions (a large flat triangle's vertices) are bridged, noise is
   averaged over some 20 points;
3. **zero set**: ``f`` is evaluated on the grid nodes near the points (a band a few cells wider than
   the sparsest spacing), the other nodes are inside or outside as the connected region of the
   grid they belong to (a region touching the grid's border is outside; another takes the sign of
   the band nodes around it), and :func:`~grainshape.io._marching.marching_tetrahedra` extracts
   the closed surface ``f = 0``. The grid step is the median point spacing, at most 1/48 and at
   least 1/200 of the cloud's largest extent.

The grain's properties are then measured on this mesh like on any other, and its radial function
is sampled from it as from a mesh (the outermost crossing of each ray).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..errors import MeshQualityError

__all__ = ["ImplicitSurface", "implicit_surface", "orient_normals"]

_IMLS_K = 12
_WIDTH = 1.0        # h_i = _WIDTH x local spacing of point i
_NOISE_WIDTH = 3.0  # ... and at least _NOISE_WIDTH x the noise along the normal
_MIN_CELLS, _MAX_CELLS = 48, 200
_ORIENT_K = 10
_PLANE_K = 12
_STEP = 1.5       # grid step = _STEP x the median point spacing


@dataclass(frozen=True)
class ImplicitSurface:
    """Result of :func:`implicit_surface`: the closed mesh and how it was made."""

    vertices: np.ndarray
    faces: np.ndarray
    step: float
    cells: tuple
    normals_flipped: int


def surface_points(points: np.ndarray, seeds: np.ndarray | None = None, *, k: int = _PLANE_K):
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
    """
    from scipy.sparse import coo_matrix
    from scipy.sparse.csgraph import connected_components
    from scipy.spatial import cKDTree

    n = len(points)
    k = min(k, n - 1)
    dist, nb = cKDTree(points).query(points, k=k + 1)
    s3 = dist[:, 3]
    mean8 = dist[:, 1:9].mean(axis=1)
    q = points[nb[:, 1:]]
    c = q.mean(axis=1)
    _, vec = np.linalg.eigh(np.einsum("nki,nkj->nij", q - c[:, None], q - c[:, None]))
    height = np.abs(np.einsum("ni,ni->n", points - c, vec[:, :, 0]))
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


def orient_normals(points: np.ndarray, normals: np.ndarray, *, k: int = _ORIENT_K,
                   neighbours: np.ndarray | None = None):
    """Normals with one consistent outward sign (spanning-tree propagation); also how many were flipped."""
    from scipy.sparse import coo_matrix
    from scipy.sparse.csgraph import (
        breadth_first_order,
        connected_components,
        minimum_spanning_tree,
    )
    from scipy.spatial import cKDTree

    n = len(points)
    nrm = normals / np.maximum(np.linalg.norm(normals, axis=1, keepdims=True), 1e-300)
    k = min(k, n - 1)
    nb = neighbours if neighbours is not None else cKDTree(points).query(points, k=k + 1)[1]
    nb = nb[:, :k + 1]
    i = np.repeat(np.arange(n), k)
    j = nb[:, 1:].ravel()
    w = 1.0 - np.abs(np.einsum("ij,ij->i", nrm[i], nrm[j])) + 1e-6
    g = coo_matrix((w, (i, j)), shape=(n, n)).tocsr()
    g = g.maximum(g.T)
    tree = minimum_spanning_tree(g)
    tree = (tree + tree.T).tocsr()
    n_comp, lab = connected_components(tree, directed=False)
    centre = points.mean(axis=0)
    far = np.einsum("ij,ij->i", points - centre, points - centre)
    parent = np.arange(n)
    flip_root = np.zeros(n, bool)
    for c in range(n_comp):  # one breadth-first walk per connected part (usually one)
        members = np.flatnonzero(lab == c)
        root = int(members[np.argmax(far[members])])
        _, pred = breadth_first_order(tree, root, directed=False, return_predecessors=True)
        sel = pred >= 0
        parent[sel] = pred[sel]
        flip_root[root] = float(nrm[root] @ (points[root] - centre)) < 0
    is_root = parent == np.arange(n)
    # parity of each point relative to its root, by pointer jumping along the tree
    parity = ~is_root & (np.einsum("ij,ij->i", nrm, nrm[parent]) < 0)
    anc = parent.copy()
    for _ in range(64):  # log2(depth) passes
        if is_root[anc].all():
            break
        parity = parity ^ parity[anc]
        anc = anc[anc]
    parity = parity ^ flip_root[anc]
    out = np.where(parity[:, None], -nrm, nrm)
    return out, int(parity.sum())


def _imls(x, pts, nrm, width, tree):
    """Implicit moving-least-squares signed distance at the points ``x``."""
    k = min(_IMLS_K, len(pts))
    d, nb = tree.query(x, k=k)
    z = (d / width[nb]) ** 2
    w = np.exp(-(z - z.min(axis=1, keepdims=True)))
    plane = np.einsum("nkj,nkj->nk", nrm[nb], x[:, None, :] - pts[nb])
    return (w * plane).sum(axis=1) / w.sum(axis=1)


def implicit_surface(points, normals, spacing, *, noise: float = 0.0, where: str = "<points>"):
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
    _, nb = tree.query(pts, k=min(17, len(pts)))
    q = pts[nb] - pts[nb].mean(axis=1, keepdims=True)
    pca = np.linalg.eigh(np.einsum("nki,nkj->nij", q, q))[1][:, :, 0]
    pca, flipped = orient_normals(pts, pca, neighbours=nb)
    if normals is None:
        nrm = pca
    else:
        nrm = np.asarray(normals, dtype=np.float64)
        nrm = nrm / np.maximum(np.linalg.norm(nrm, axis=1, keepdims=True), 1e-300)
        nrm = np.where((np.einsum("ij,ij->i", nrm, pca) < 0)[:, None], -nrm, nrm)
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
    grid = np.indices(cells).reshape(3, -1).T
    nodes_near = origin + step * grid[near]
    values = np.zeros(len(grid))
    values[near] = _imls(nodes_near, pts, nrm, width, tree)
    # the other nodes: one sign per connected region of the grid
    lab, n_lab = ndimage.label(~near.reshape(cells))
    lab = lab.ravel()
    border = np.zeros(n_lab + 1, bool)
    on_border = ((grid == 0) | (grid == np.array(cells) - 1)).any(axis=1)
    border[lab[on_border]] = True
    sign = np.ones(n_lab + 1)
    inner = np.flatnonzero(~border[1:]) + 1
    if len(inner):
        # a region inside takes the sign of the distance at a few of its nodes
        order = np.argsort(lab, kind="stable")
        starts = np.searchsorted(lab[order], inner)
        probe = order[np.minimum(starts[:, None] + np.arange(5)[None, :], len(order) - 1)]
        same = lab[probe] == inner[:, None]
        fp = _imls(origin + step * grid[probe.ravel()], pts, nrm, width, tree).reshape(probe.shape)
        sign[inner] = np.where((np.sign(fp) * same).sum(axis=1) < 0, -1.0, 1.0)
    values[~near] = float(reach.max()) * sign[lab[~near]]
    values = values.reshape(cells)
    if not (values < 0).any():
        raise MeshQualityError(where, "no inside found for the implicit surface of the points "
                                      "(are the normals consistent?)")
    v, f = marching_tetrahedra(values, origin, step)
    return ImplicitSurface(v, f, step, cells, flipped)
