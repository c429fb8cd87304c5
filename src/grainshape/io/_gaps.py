"""The share of a reconstructed surface that no point supports (holes, an unseen bottom).

A place of the surface (a triangle's centroid) is **unsupported** when its nearest point is far
compared with the spacing of the points around it: the distance ``d`` to the nearest point
exceeds ``GAP_FACTOR`` (2) times the largest local spacing ``s_j`` (distance to the 3rd nearest
neighbour) of its 6 nearest points, and 1 % of the cloud's diagonal. The spacing is the local
one, so that a scan whose density varies 50 times, or the vertices of a scanner mesh whose large
flat triangles carry few of them, shows no gap where it is merely sparse: in a sparse region the
points around a place are sparse too. The unsupported patches are then grown over the
neighbouring triangles still farther than ``GROW_FACTOR`` (1) times that spacing from any
point (the rim of a hole, which the first test leaves out), and measured as shares of the
surface's area: all of them and the largest connected one.
"""

from __future__ import annotations

import numpy as np

__all__ = ["unsupported_area", "GAP_FACTOR", "GROW_FACTOR", "GAP_FLOOR"]

#: a place is unsupported beyond this many local spacings from the nearest point ...
GAP_FACTOR = 2.0
#: ... and beyond this share of the cloud's diagonal
GAP_FLOOR = 0.01
#: unsupported patches grow over the triangles beyond this many local spacings
GROW_FACTOR = 1.0
_NEAR = 6


def _face_pairs(f):
    """Pairs of faces sharing an edge (closed manifold mesh: every edge has two faces)."""
    e = np.concatenate([f[:, [0, 1]], f[:, [1, 2]], f[:, [2, 0]]])
    key = np.minimum(e[:, 0], e[:, 1]) * (int(f.max()) + 1) + np.maximum(e[:, 0], e[:, 1])
    order = np.argsort(key, kind="stable")
    fo = np.tile(np.arange(len(f)), 3)[order]
    ks = key[order]
    same = ks[1:] == ks[:-1]
    return fo[:-1][same], fo[1:][same]


def unsupported_area(vertices, faces, points, spacing) -> tuple[float, float]:
    """``(total, largest)``: shares of the surface's area that no point supports (module docstring).

    Parameters
    ----------
    vertices, faces : arrays
        A closed surface reconstructed from ``points``.
    points : (N, 3) array
        The points the surface was made from (cleaned).
    spacing : (N,) array
        Local spacing of each point (distance to its 3rd nearest neighbour).
    """
    from scipy.sparse import coo_matrix
    from scipy.sparse.csgraph import connected_components
    from scipy.spatial import cKDTree

    v = np.asarray(vertices, dtype=np.float64)
    f = np.asarray(faces, dtype=np.int64)
    pts = np.asarray(points, dtype=np.float64)
    s = np.asarray(spacing, dtype=np.float64)
    a, b, c = v[f[:, 0]], v[f[:, 1]], v[f[:, 2]]
    area = 0.5 * np.linalg.norm(np.cross(b - a, c - a), axis=1)
    total = float(area.sum())
    if total <= 0 or len(pts) == 0:
        return 0.0, 0.0
    diag = float(np.linalg.norm(np.ptp(pts, axis=0)))
    k = min(_NEAR, len(pts))
    # the nearest point first, searched within half the floor only: a place nearer than that
    # to a point is in no gap, and only the places beyond it need their neighbours' spacing
    tree = cKDTree(pts)
    centre = (a + b + c) / 3.0
    far = tree.query(centre, k=1, distance_upper_bound=0.5 * GAP_FLOOR * diag)[0]
    if not (far > GAP_FLOOR * diag).any():
        return 0.0, 0.0
    beyond = np.flatnonzero(far > 0.5 * GAP_FLOOR * diag)
    d, nb = tree.query(centre[beyond], k=k)
    d, nb = d.reshape(len(beyond), k), nb.reshape(len(beyond), k)
    rho = np.full(len(f), np.inf)
    rho[beyond] = s[nb].max(axis=1)
    far = np.zeros(len(f))
    far[beyond] = d[:, 0]
    core = (far > GAP_FACTOR * rho) & (far > GAP_FLOOR * diag)
    if not core.any():
        return 0.0, 0.0
    gap = core | (far > GROW_FACTOR * rho) & (far > 0.5 * GAP_FLOOR * diag)
    fa, fb = _face_pairs(f)
    sel = gap[fa] & gap[fb]
    g = coo_matrix((np.ones(int(sel.sum())), (fa[sel], fb[sel])), shape=(len(f), len(f)))
    _, lab = connected_components(g, directed=False)
    has_core = np.zeros(lab.max() + 1, bool)
    has_core[lab[core]] = True
    unsupported = gap & has_core[lab]
    patch = np.bincount(lab[unsupported], weights=area[unsupported])
    return float(area[unsupported].sum()) / total, float(patch.max()) / total
