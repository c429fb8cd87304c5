"""One consistent outward sign for the normals of a point cloud, and its repair.

:func:`orient_normals` propagates a sign over the minimum spanning tree of the k-nearest-neighbour
graph weighted by ``1 - |n_i . n_j|`` (Hoppe et al. 1992): each point takes the sign that agrees
with its parent's, each connected part started at its point farthest from the centroid,
oriented outward. One wrong decision on an edge of the tree flips the whole subtree below it:
the walls of a cavity or of a deep pit reached through a narrow neck, where the normals turn
sharply from point to point, come out facing into the solid (stone_106's pit, as the vertex set
of a decimated scanner mesh: 214 of 13 000 points).

:func:`subtree_flips` proposes the repairs: given the points blamed for an inconsistency of the
implicit surface (:func:`grainshape.io._implicit.implicit_surface` blames the points nearest to
the places where its distance disagrees with the sign of the grid region beyond its band), the
subtrees that hold most of them, the least confident edge first (largest weight: the sharpest
turn of the normals), as the points to flip.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

__all__ = ["OrientationTree", "orient_normals", "orientation_tree", "subtree_flips"]

_ORIENT_K = 10
#: a subtree is proposed for a flip when it holds at least this share of the blamed points ...
_BLAMED_SHARE = 0.5
#: ... and at most this share of all the points (the smaller side of the tree)
_MAX_SUBTREE = 0.5


@dataclass(frozen=True)
class OrientationTree:
    """The spanning tree of :func:`orientation_tree`: each point's parent (itself for a root),
    the weight of the edge to it (``1 - |n_i . n_parent|``, 0 for a root), and the points in
    depth-first preorder (every subtree a contiguous run of it, its root first)."""

    parent: np.ndarray
    weight: np.ndarray
    order: np.ndarray


def orientation_tree(points: np.ndarray, normals: np.ndarray, *, k: int = _ORIENT_K,
                     neighbours: np.ndarray | None = None):
    """Normals with one consistent outward sign (spanning-tree propagation), how many were
    flipped, and the :class:`OrientationTree` they were propagated over."""
    from scipy.sparse import coo_matrix
    from scipy.sparse.csgraph import (
        connected_components,
        depth_first_order,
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
    orders = []
    for c in range(n_comp):  # one depth-first walk per connected part (usually one)
        members = np.flatnonzero(lab == c)
        root = int(members[np.argmax(far[members])])
        order, pred = depth_first_order(tree, root, directed=False, return_predecessors=True)
        orders.append(order)
        sel = pred >= 0
        parent[sel] = pred[sel]
        flip_root[root] = float(nrm[root] @ (points[root] - centre)) < 0
    is_root = parent == np.arange(n)
    weight = np.where(is_root, 0.0, np.asarray(tree[np.arange(n), parent]).ravel())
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
    return out, int(parity.sum()), OrientationTree(parent, weight, np.concatenate(orders))


def orient_normals(points: np.ndarray, normals: np.ndarray, *, k: int = _ORIENT_K,
                   neighbours: np.ndarray | None = None):
    """Normals with one consistent outward sign (spanning-tree propagation); also how many were flipped."""
    out, flipped, _ = orientation_tree(points, normals, k=k, neighbours=neighbours)
    return out, flipped


def subtree_flips(tree: OrientationTree, blamed: np.ndarray, tries: int = 24) -> list[np.ndarray]:
    """Up to ``tries`` (N,) bool masks, each the points of one subtree of ``tree`` to flip: the
    subtrees holding at least half of the ``blamed`` points (indices, repeats count) and at
    most half of all the points. Two subtrees are nested or disjoint, so these are nested: the
    wrong decision lies on the chain of their edges to their parents. At most ``tries`` of them,
    spread evenly along the chain by size."""
    n = len(tree.parent)
    blamed_in = np.bincount(np.asarray(blamed, dtype=np.int64), minlength=n).astype(np.float64)
    total = blamed_in.sum()
    if total == 0:
        return []
    size = np.ones(n)
    order, parent = tree.order, tree.parent
    for c in order[::-1]:  # subtree sums, children before parents (reverse preorder)
        p = parent[c]
        if p != c:
            blamed_in[p] += blamed_in[c]
            size[p] += size[c]
    cand = np.flatnonzero((parent != np.arange(n)) & (blamed_in > _BLAMED_SHARE * total)
                          & (size <= _MAX_SUBTREE * n))
    cand = cand[np.argsort(size[cand], kind="stable")]
    if len(cand) > tries:
        cand = cand[np.unique(np.linspace(0, len(cand) - 1, tries).round().astype(int))]
    pos = np.empty(n, np.int64)
    pos[order] = np.arange(n)
    out = []
    for c in cand:
        mask = np.zeros(n, bool)
        mask[order[pos[c]:pos[c] + int(size[c])]] = True
        out.append(mask)
    return out
