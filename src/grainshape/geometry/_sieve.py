"""Sieve size (smallest square aperture a grain passes through) and caliper dimensions.

Definitions (docs/dem.md, section "Sieve size"):

* **Sieve size** ``s``: the side of the smallest square aperture through which the grain passes
  by a translation, held in the best orientation. For a passing direction ``n`` the grain passes
  a square of side ``a`` when its projection on the plane normal to ``n`` fits in an ``a x a``
  square; the side of the smallest square containing a planar convex set, over its in-plane
  rotation ``t``, is ``min_t max(w(t), w(t + 90 deg))`` with ``w`` the width of the projection
  along the in-plane direction ``t``. So ``s = min_n min_t max(w_n(t), w_n(t + 90 deg))``.
  Widths depend only on the convex hull: the sieve size of a grain is that of its hull.
* **Thickness** ``E`` (minimum caliper / Feret width): ``min_u (max_v u.v - min_v u.v)``, the
  narrowest slot the grain passes through (a long bar-sieve slot of width > E).
* **Length** ``L`` (maximum caliper / Feret length): the largest distance between two points of
  the grain (between two hull vertices, exact).

Computation of ``s`` and ``E``: a search over orientations, then a local refinement. Directions
``n`` on a Fibonacci half-sphere (``n_directions``) times in-plane angles ``t`` in [0, 90 deg)
(``n_angles``) are scanned; the best ``n_starts`` are refined by a compass search over the
orientation (two angles of ``n`` and ``t``; 27 neighbours, step halved down to 1e-7 rad). The result is an upper bound of the exact minimum
(every value evaluated is attained by a real orientation) and its error against a brute-force
search is measured in docs/dem.md (``benchmarks/sieve_accuracy.py``).
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence

import numpy as np

from ..errors import ParameterError
from ..mesh import TriangleMesh, plane_bases

__all__ = ["sieve_size", "sieve_sizes", "caliper_dimensions", "hull_points"]

N_DIRECTIONS = 200
N_ANGLES = 45
N_STARTS = 8


def hull_points(points: np.ndarray) -> np.ndarray:
    """The vertices of the convex hull of ``points`` (N, 3)."""
    from ..geometry._hull import convex_hull

    points = np.asarray(points, dtype=np.float64)
    if points.ndim != 2 or points.shape[1] != 3 or len(points) < 4:
        raise ParameterError(f"`points` must be an (N >= 4, 3) array, got shape {points.shape}")
    hull = convex_hull(points, what="the grain")
    return points[hull.vertices] - points[hull.vertices].mean(axis=0)


def _half_sphere(m: int) -> np.ndarray:
    """``m`` Fibonacci directions on the upper half-sphere (z >= 0)."""
    i = np.arange(m) + 0.5
    z = 1.0 - i / m
    r = np.sqrt(np.clip(1.0 - z * z, 0.0, None))
    phi = np.pi * (3.0 - np.sqrt(5.0)) * i
    return np.column_stack([r * np.cos(phi), r * np.sin(phi), z])


def _square_sides(v: np.ndarray, n: np.ndarray, angles: np.ndarray) -> np.ndarray:
    """(K, T) side of the square containing the projection along each n, rotated by each angle."""
    e1, e2 = plane_bases(n)
    p1 = v @ e1.T  # (V, K)
    p2 = v @ e2.T
    c, s = np.cos(angles), np.sin(angles)
    out = np.empty((len(n), len(angles)))
    for j in range(len(angles)):   # T small loops over (V, K) arrays: bounded memory
        a = p1 * c[j] + p2 * s[j]
        b = p2 * c[j] - p1 * s[j]
        out[:, j] = np.maximum(a.max(axis=0) - a.min(axis=0), b.max(axis=0) - b.min(axis=0))
    return out


def _angles_of(n: np.ndarray) -> tuple[float, float]:
    return float(np.arccos(np.clip(n[2], -1.0, 1.0))), float(np.arctan2(n[1], n[0]))


def _paired_sides(v: np.ndarray, x: np.ndarray) -> np.ndarray:
    """(K,) square side for K orientations ``x`` (K, 3): polar, azimuth of n, in-plane angle."""
    st = np.sin(x[:, 0])
    n = np.column_stack([st * np.cos(x[:, 1]), st * np.sin(x[:, 1]), np.cos(x[:, 0])])
    e1, e2 = plane_bases(n)
    p1, p2 = v @ e1.T, v @ e2.T
    c, s = np.cos(x[:, 2]), np.sin(x[:, 2])
    a = p1 * c + p2 * s
    b = p2 * c - p1 * s
    return np.maximum(a.max(axis=0) - a.min(axis=0), b.max(axis=0) - b.min(axis=0))


_OFFSETS = np.array([[i, j, k] for i in (-1, 0, 1) for j in (-1, 0, 1) for k in (-1, 0, 1)],
                    dtype=np.float64)


def _turns(n: int = 16) -> np.ndarray:
    from scipy.spatial.transform import Rotation

    return Rotation.random(n, random_state=12345).as_matrix()


_TURNS = _turns()


#: the compass pattern after t halvings of the step: turned by _TURNS[(t - 1) % 16] for t > 0
_PATTERNS = np.stack([_OFFSETS] + [_OFFSETS @ turn.T for turn in _TURNS])


def _pattern_search(fun, x0: np.ndarray, *, step: float = 0.05, tol: float = 1e-7,
                    max_iter: int = 200) -> np.ndarray:
    """Minimize ``fun`` (vectorized over rows) from each row of ``x0`` (S, 3) by a 3x3x3
    compass search: move to the best neighbour; when the centre is best, halve the step and
    turn the pattern. The S searches run side by side (one call of ``fun`` per iteration for
    the neighbours of every search still going), each exactly as it would alone; returns the
    (S,) minima."""
    x = np.array(x0, dtype=np.float64).reshape(-1, 3)
    best = np.array([float(fun(row[None])[0]) for row in x])
    steps = np.full(len(x), float(step))
    shrinks = np.zeros(len(x), dtype=np.int64)
    going = np.ones(len(x), dtype=bool)
    for _ in range(max_iter):
        going &= steps >= tol
        if not going.any():
            break
        idx = np.flatnonzero(going)
        pattern = _PATTERNS[np.where(shrinks[idx] == 0, 0, (shrinks[idx] - 1) % len(_TURNS) + 1)]
        cand = x[idx, None, :] + steps[idx, None, None] * pattern           # (A, 27, 3)
        vals = fun(cand.reshape(-1, 3)).reshape(len(idx), len(_OFFSETS))
        k = np.argmin(vals, axis=1)
        low = vals[np.arange(len(idx)), k]
        moved = low < best[idx]
        best[idx[moved]] = low[moved]
        x[idx[moved]] = cand[moved, k[moved]]
        # the minimum of max(w1, w2) lies on ridges that an axis-aligned pattern can miss:
        # turn the pattern (fixed rotations, deterministic) before shrinking the step
        stay = idx[~moved]
        steps[stay] *= 0.5
        shrinks[stay] += 1
    return best


def _points_of(grain) -> np.ndarray:
    if isinstance(grain, TriangleMesh):
        return grain.vertices
    return np.asarray(grain, dtype=np.float64)


def sieve_size(grain, *, n_directions: int = N_DIRECTIONS, n_angles: int = N_ANGLES,
               n_starts: int = N_STARTS, refine: bool = True) -> float:
    """Sieve size of one grain (``TriangleMesh`` or (N, 3) points), in the grain's unit.

    See the module documentation for the definition and the search. ``refine=False`` keeps the
    best value of the scan (the brute-force reference uses a fine scan without refinement).
    """
    v = hull_points(_points_of(grain))
    n = _half_sphere(int(n_directions))
    angles = np.linspace(0.0, np.pi / 2, int(n_angles), endpoint=False)
    sides = _square_sides(v, n, angles)
    if not refine:
        return float(sides.min())
    order = np.argsort(sides, axis=None)
    starts, seen = [], []
    for flat in order:
        k, j = divmod(int(flat), len(angles))
        if any(abs(k - s) == 0 for s in seen):
            continue
        seen.append(k)
        starts.append(np.array([*_angles_of(n[k]), angles[j]]))
        if len(starts) >= n_starts:
            break

    refined = _pattern_search(lambda x: _paired_sides(v, x), np.array(starts))
    return min(float(sides.min()), *map(float, refined))


def _widths(v: np.ndarray, u: np.ndarray) -> np.ndarray:
    p = v @ u.T
    return p.max(axis=0) - p.min(axis=0)


def caliper_dimensions(grain, *, n_directions: int = 400, n_starts: int = N_STARTS
                       ) -> tuple[float, float]:
    """``(L, E)``: maximum caliper length (exact) and minimum caliper width (thickness) of one
    grain, in its unit. The thickness search also tries the hull's face normals."""
    from scipy.spatial.distance import pdist

    from ..geometry._hull import convex_hull

    v = hull_points(_points_of(grain))
    length = float(pdist(v).max())
    normals = convex_hull(v, what="the grain").equations[:, :3]
    u = np.vstack([_half_sphere(n_directions), normals])
    w = _widths(v, u)
    best = float(w.min())
    def widths(x):
        st = np.sin(x[:, 0])
        return _widths(v, np.column_stack([st * np.cos(x[:, 1]), st * np.sin(x[:, 1]),
                                           np.cos(x[:, 0])]))

    starts = np.array([[*_angles_of(u[k]), 0.0] for k in np.argsort(w)[:n_starts]])
    refined = _pattern_search(widths, starts, step=0.02, tol=1e-9)
    return length, min(best, *map(float, refined))


def sieve_sizes(grains: Sequence, *, progress=None, **options) -> np.ndarray:
    """(G,) sieve sizes of many grains (see :func:`sieve_size`)."""
    items: Iterable = grains if progress is None else progress(grains)
    return np.array([sieve_size(g, **options) for g in items], dtype=np.float64)
