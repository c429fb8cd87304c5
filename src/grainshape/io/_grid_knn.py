"""The k nearest points of the nodes of a regular grid, exactly, in one compiled pass.

The implicit surface evaluates its distance on the band of grid nodes around the points, each
from its ``k`` nearest points: hundreds of thousands of k-d tree queries for an unevenly
sampled vertex set. Neighbouring nodes have nearly the same neighbours, which a k-d tree
query does not use. :func:`grid_neighbours` does, exactly:

* the points are sorted into cubic buckets (a compressed index: the points of bucket ``b`` are
  ``order[starts[b]:starts[b + 1]]``);
* the nodes are visited in the grid's flat order; a node whose preceding neighbour along z, y
  or x (visited before it) is a band node already has a bound on its search radius: by the
  triangle inequality, the ``k`` nearest points of that neighbour lie within ``D + step`` of
  the node (``D`` their largest distance), so at least ``k`` points do, and the node's own
  ``k`` nearest are among the points of the buckets that the ball of that radius touches;
* a node without such a neighbour starts from a radius of one bucket, doubled until the ball
  holds ``k`` points.

The result is the k-d tree's (:meth:`scipy.spatial.cKDTree.query`): the same distances, the
same neighbours sorted by distance; points at the same distance come in the order of their
index (a k-d tree gives ties in the order its search meets them), which can change which of
two points exactly as far is the ``k``-th.
"""

from __future__ import annotations

import functools

import numpy as np

from .._jit import compile_loops

__all__ = ["grid_neighbours"]


def _knn_loops(x, prev, pts, order, starts, lo, size, dims, k, dist, idx):
    """Plain loops of :func:`grid_neighbours`, written for numba (``dist, idx (M, k)`` filled)."""
    m = x.shape[0]
    best_d = np.empty(k)
    best_i = np.empty(k, dtype=np.int64)
    b0 = np.empty(3, dtype=np.int64)
    b1 = np.empty(3, dtype=np.int64)
    for i in range(m):
        p = prev[i]
        if p >= 0:
            # the preceding node's k nearest points: all within the farthest of them
            r2 = 0.0
            for a in range(k):
                j = idx[p, a]
                ex = pts[j, 0] - x[i, 0]
                ey = pts[j, 1] - x[i, 1]
                ez = pts[j, 2] - x[i, 2]
                d2 = ex * ex + ey * ey + ez * ez
                if d2 > r2:
                    r2 = d2
            radius = np.sqrt(r2) * (1.0 + 1e-12)
        else:
            radius = size
        while True:
            r2 = radius * radius
            count = 0
            for a in range(3):
                lo_b = int(np.floor((x[i, a] - radius - lo[a]) / size))
                hi_b = int(np.floor((x[i, a] + radius - lo[a]) / size))
                b0[a] = min(max(lo_b, 0), dims[a] - 1)
                b1[a] = min(max(hi_b, 0), dims[a] - 1)
            for bx in range(b0[0], b1[0] + 1):
                for by in range(b0[1], b1[1] + 1):
                    row = (bx * dims[1] + by) * dims[2]
                    for q in range(starts[row + b0[2]], starts[row + b1[2] + 1]):
                        j = order[q]
                        ex = pts[j, 0] - x[i, 0]
                        ey = pts[j, 1] - x[i, 1]
                        ez = pts[j, 2] - x[i, 2]
                        d2 = ex * ex + ey * ey + ez * ez
                        if d2 > r2:
                            continue
                        if count == k and (d2 > best_d[k - 1] or (
                                d2 == best_d[k - 1] and j > best_i[k - 1])):
                            continue
                        # insert (d2, j) into the sorted list, dropping its last when full
                        s = count if count < k else k - 1
                        while s > 0 and (best_d[s - 1] > d2 or (
                                best_d[s - 1] == d2 and best_i[s - 1] > j)):
                            best_d[s] = best_d[s - 1]
                            best_i[s] = best_i[s - 1]
                            s -= 1
                        best_d[s] = d2
                        best_i[s] = j
                        if count < k:
                            count += 1
            if count == k:
                break
            radius *= 2.0
        for a in range(k):
            dist[i, a] = np.sqrt(best_d[a])
            idx[i, a] = best_i[a]


@functools.lru_cache(maxsize=1)
def _compiled():
    """:func:`_knn_loops` compiled by numba, or None (:func:`grainshape._jit.compile_loops`)."""
    return compile_loops(_knn_loops)


def grid_neighbours(points, x, nodes, shape, step: float, k: int, tree=None):
    """``(distances, indices)``, each ``(M, k)``: the ``k`` nearest of ``points (N, 3)`` to the
    grid nodes ``x (M, 3)``, nearest first (module docstring). ``nodes (M,)``: their flat indices,
    increasing, into the grid of ``shape`` and spacing ``step``.

    Without numba (or with it disabled) the k-d tree ``tree`` of the points (built when None)
    answers the queries instead; ``k`` must not exceed the number of points.
    """
    pts = np.ascontiguousarray(points, dtype=np.float64)
    x = np.ascontiguousarray(x, dtype=np.float64)
    nodes = np.asarray(nodes, dtype=np.int64)
    shape = tuple(int(s) for s in shape)
    loops = _compiled()
    if loops is None or not len(nodes):
        if tree is None:
            from scipy.spatial import cKDTree

            tree = cKDTree(pts)
        d, nb = tree.query(x, k=k)
        return d.reshape(len(x), k), nb.reshape(len(x), k)
    # the band node visited before each node along z, y or x (flat order), if any
    pos = np.full(int(np.prod(shape)), -1, dtype=np.int64)
    pos[nodes] = np.arange(len(nodes))
    prev = np.full(len(nodes), -1, dtype=np.int64)
    ijk = np.unravel_index(nodes, shape)
    for axis, stride in ((0, shape[1] * shape[2]), (1, shape[2]), (2, 1))[::-1]:
        has = (ijk[axis] > 0) & (prev < 0)
        prev[has] = pos[nodes[has] - stride]
    # buckets of 2 grid steps (fewer points to test against a ball, fewer buckets to visit:
    # measured on 75 000 and 240 000 band nodes, 1 to 3 steps)
    lo = pts.min(axis=0)
    size = 2.0 * float(step)
    dims = (np.floor((pts.max(axis=0) - lo) / size).astype(np.int64) + 1)
    cell = np.floor((pts - lo) / size).astype(np.int64)
    flat = (cell[:, 0] * dims[1] + cell[:, 1]) * dims[2] + cell[:, 2]
    order = np.argsort(flat, kind="stable")
    starts = np.searchsorted(flat[order], np.arange(int(np.prod(dims)) + 1))
    dist = np.empty((len(nodes), k))
    idx = np.empty((len(nodes), k), dtype=np.int64)
    loops(x, prev, pts, order, starts.astype(np.int64), lo, size, dims,
          int(k), dist, idx)
    return dist, idx
