"""Linear interpolation of radial functions from one direction set onto another (B1 -> B2).

Each target direction ``u`` is located in the source triangulation: the hull facet ``(a, b, c)``
crossed by the ray along ``u`` is the one for which ``u = la a + lb b + lc c`` has
``la, lb, lc >= 0`` (the facet's inverse corner matrix, precomputed for all facets, gives the
coefficients). Normalised to sum 1 they are the planar barycentric coordinates of the point where
the ray pierces the facet plane (gnomonic projection), and they are the interpolation weights:
``r(u) = la' r_a + lb' r_b + lc' r_c``. The interpolation reproduces constants exactly, and
r(u) exactly at the source directions; its error is second order in the source spacing.

Candidate facets come from a :class:`scipy.spatial.cKDTree` of the facet circumcentres (the
facet containing ``u`` has ``u`` inside its circumcap, so its circumcentre is near ``u``): the 8
nearest are tested, then 32 for the few directions left, then all facets. The result is a sparse
``(M, N)`` matrix applied to all grains at once.
"""

from __future__ import annotations

import functools

import numpy as np

from ..errors import ParameterError
from ..sphere import DirectionSet

__all__ = ["interpolate", "interpolation_matrix"]

_INSIDE_EPS = 1e-12


def _locate(b1: DirectionSet, u: np.ndarray):
    """Facet index (M,) and normalised barycentric weights (M, 3) of each direction of ``u``."""
    from scipy.spatial import cKDTree

    d, f = b1.directions, b1.faces
    corners = d[f]                                                     # (F, 3 corners, 3)
    inv = np.linalg.inv(np.transpose(corners, (0, 2, 1)))              # columns a, b, c
    normal = np.cross(corners[:, 1] - corners[:, 0], corners[:, 2] - corners[:, 0])
    centre = normal / np.linalg.norm(normal, axis=1, keepdims=True)
    tree = cKDTree(centre)
    m = len(u)
    facet = np.full(m, -1, dtype=np.int64)
    lam = np.zeros((m, 3))
    todo = np.arange(m)
    for k in (8, 32, len(f)):
        if todo.size == 0:
            break
        k = min(k, len(f))
        left = []
        # rows per block so that a block holds at most about 2 million candidate facets
        block = max(1, (1 << 21) // k)
        for start in range(0, len(todo), block):
            rows_idx = todo[start:start + block]
            if k < len(f):
                _, cand = tree.query(u[rows_idx], k=k)
                cand = np.asarray(cand).reshape(len(rows_idx), k)
            else:
                cand = np.broadcast_to(np.arange(len(f)), (len(rows_idx), len(f)))
            coef = np.einsum("tkij,tj->tki", inv[cand], u[rows_idx])   # (T, k, 3)
            score = coef.min(axis=2)                                   # most interior facet wins
            best = np.argmax(score, axis=1)
            rows = np.arange(len(rows_idx))
            good = score[rows, best] >= -_INSIDE_EPS
            facet[rows_idx[good]] = cand[rows, best][good]
            lam[rows_idx[good]] = coef[rows, best][good]
            left.append(rows_idx[~good])
        todo = np.concatenate(left)
    if todo.size:  # cannot happen for a closed triangulation around the origin
        raise ParameterError(f"{todo.size} directions of `b2` are not covered by `b1`'s faces "
                             "(its triangulation does not close around the origin)")
    lam = np.clip(lam, 0.0, None)
    lam /= lam.sum(axis=1, keepdims=True)
    return facet, lam


@functools.lru_cache(maxsize=8)
def _matrix(b1: DirectionSet, b2: DirectionSet):
    from scipy.sparse import csr_matrix

    facet, lam = _locate(b1, b2.directions)
    rows = np.repeat(np.arange(len(b2)), 3)
    cols = b1.faces[facet].ravel()
    w = csr_matrix((lam.ravel(), (rows, cols)), shape=(len(b2), len(b1)))
    w.sum_duplicates()
    return w


def interpolation_matrix(b1: DirectionSet, b2: DirectionSet):
    """Sparse ``(M, N)`` matrix ``W`` with ``r_b2 = W @ r_b1`` (three weights per row, sum 1).

    Cached for the last few pairs of direction sets.
    """
    for name, value in (("b1", b1), ("b2", b2)):
        if not isinstance(value, DirectionSet):
            raise ParameterError(f"`{name}` must be a DirectionSet, got {type(value).__name__}")
    return _matrix(b1, b2)


def interpolate(radii_b1, b1: DirectionSet, b2: DirectionSet) -> np.ndarray:
    """Interpolate radial functions sampled on ``b1`` at the directions of ``b2``.

    Parameters
    ----------
    radii_b1 : (G, N) or (N,) array_like
        Values on the ``N = len(b1)`` directions of ``b1``, one row per grain.
    b1 : DirectionSet
        Source set; its triangulation carries the interpolation.
    b2 : DirectionSet
        Target set of ``M`` directions.

    Returns
    -------
    (G, M) or (M,) float64 array
        Same leading shape as ``radii_b1``.
    """
    w = interpolation_matrix(b1, b2)
    r = np.asarray(radii_b1, dtype=np.float64)
    if r.ndim not in (1, 2) or r.shape[-1] != len(b1):
        raise ParameterError(f"`radii_b1` must have shape (G, {len(b1)}) or ({len(b1)},) to "
                             f"match `b1`, got {r.shape}")
    if not np.all(np.isfinite(r)):
        raise ParameterError("`radii_b1` must be finite, got NaN or infinite values")
    if r.ndim == 1:
        return np.asarray(w @ r)
    return np.asarray(w @ r.T).T.copy()
