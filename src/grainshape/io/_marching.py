"""Marching tetrahedra: the zero set of a function sampled on a regular grid, as a closed mesh.

Every grid cube is split into the six tetrahedra around its main diagonal (corner ``(0,0,0)`` to
``(1,1,1)``, the Freudenthal / Kuhn split). The split is the same in every cube, so the
diagonals of two cubes sharing a face coincide and every tetrahedron edge is shared by all the
tetrahedra around it: the surface pieces fit together without cracks. In each tetrahedron the
zero set of the linear interpolant is one triangle (one corner on the other side) or a
quadrilateral cut in two (two and two); there is no ambiguous case, unlike marching cubes.
The vertices lie on the tetrahedron edges (linear interpolation), one per edge, shared.

With no value exactly zero (values closer to zero than ``1e-6`` of the cell are moved away from
it) and the negative region away from the grid border, the result is a closed, consistently
oriented 2-manifold (outward: towards positive values), possibly of several components.
"""

from __future__ import annotations

import numpy as np

__all__ = ["marching_tetrahedra"]

# corner k of a cube is at offset ((k >> 0) & 1, (k >> 1) & 1, (k >> 2) & 1)
_TETS = np.array([[0, 1, 3, 7], [0, 1, 5, 7], [0, 2, 3, 7], [0, 2, 6, 7], [0, 4, 5, 7],
                  [0, 4, 6, 7]], dtype=np.int64)


def marching_tetrahedra(values: np.ndarray, origin, step: float):
    """Zero set of ``values`` (nx, ny, nz), negative inside, on the grid ``origin + step * (i, j, k)``.

    Returns ``(vertices (V, 3), faces (F, 3))`` with outward faces (towards positive values).
    """
    f = np.array(values, dtype=np.float64)
    tiny = 1e-6 * step
    small = np.abs(f) < tiny
    f[small] = np.where(f[small] < 0, -tiny, tiny)
    nx, ny, nz = f.shape
    strides = np.array([ny * nz, nz, 1], dtype=np.int64)
    offsets = np.array([[(k >> 0) & 1, (k >> 1) & 1, (k >> 2) & 1] for k in range(8)])
    corner_shift = offsets @ strides
    # cubes whose corners do not all have the same sign
    neg = f < 0
    base = neg[:-1, :-1, :-1]
    mixed = np.zeros(base.shape, bool)
    for dx, dy, dz in offsets[1:]:
        mixed |= neg[dx:nx - 1 + dx, dy:ny - 1 + dy, dz:nz - 1 + dz] != base
    cube = np.argwhere(mixed) @ strides  # flat index of each mixed cube's corner 0
    flat = f.ravel()
    corners = cube[:, None] + corner_shift[None, :]               # (C, 8)
    tet = corners[:, _TETS].reshape(-1, 4)                        # (6C, 4) node ids
    val = flat[tet]
    inside = val < 0
    count = inside.sum(axis=1)
    keep = (count > 0) & (count < 4)
    tet, val, inside, count = tet[keep], val[keep], inside[keep], count[keep]
    # order each tetrahedron's corners: inside ones first
    order = np.argsort(~inside, axis=1, kind="stable")
    tet = np.take_along_axis(tet, order, axis=1)

    edges = []
    one = count == 1   # corner 0 inside, 1..3 outside
    three = count == 3  # corners 0..2 inside, 3 outside
    two = count == 2   # corners 0, 1 inside, 2, 3 outside
    if one.any():
        t = tet[one]
        edges.append(np.stack([t[:, [0, 1]], t[:, [0, 2]], t[:, [0, 3]]], axis=1))
    if three.any():
        t = tet[three]
        edges.append(np.stack([t[:, [3, 0]], t[:, [3, 1]], t[:, [3, 2]]], axis=1))
    if two.any():
        t = tet[two]
        edges.append(np.stack([t[:, [0, 2]], t[:, [0, 3]], t[:, [1, 3]]], axis=1))
        edges.append(np.stack([t[:, [0, 2]], t[:, [1, 3]], t[:, [1, 2]]], axis=1))
    if not edges:
        return np.zeros((0, 3)), np.zeros((0, 3), np.int64)
    tri_edges = np.concatenate(edges)                              # (T, 3, 2) node pairs
    lo, hi = np.minimum(tri_edges[..., 0], tri_edges[..., 1]), np.maximum(tri_edges[..., 0],
                                                                             tri_edges[..., 1])
    key = lo * (nx * ny * nz) + hi
    uniq, inv = np.unique(key.ravel(), return_inverse=True)
    a, b = uniq // (nx * ny * nz), uniq % (nx * ny * nz)
    fa, fb = flat[a], flat[b]
    t = fa / (fa - fb)
    origin = np.asarray(origin, dtype=np.float64)

    def position(node):
        i, rem = np.divmod(node, ny * nz)
        j, k = np.divmod(rem, nz)
        return origin + step * np.stack([i, j, k], axis=1).astype(np.float64)

    pa, pb = position(a), position(b)
    verts = pa + t[:, None] * (pb - pa)
    faces = inv.reshape(-1, 3).astype(np.int64)
    # orient outward: the normal points from the inside corner to the outside one of its edge
    first_in = np.where(flat[tri_edges[:, 0, 0]] < 0, tri_edges[:, 0, 0], tri_edges[:, 0, 1])
    first_out = tri_edges[:, 0, 0] + tri_edges[:, 0, 1] - first_in
    out_dir = position(first_out) - position(first_in)
    q = verts[faces]
    normal = np.cross(q[:, 1] - q[:, 0], q[:, 2] - q[:, 0])
    flip = np.einsum("ij,ij->i", normal, out_dir) < 0
    faces[flip] = faces[flip][:, ::-1]
    return verts, faces
