"""Inputs of the benchmarks: the dense test mesh, synthetic radii, the real stones.

* :func:`dense_mesh`: a star-shaped, smoothly perturbed icosphere. Subdivision 8 gives 655 362
  vertices and 1 310 720 faces (the "about 10^6 faces" scan of row 2), subdivision 6 81 920 faces
  (``--quick``). Built from the 20 faces of the icosahedron by midpoint subdivision in numpy
  (shared edges are split once), then ``r(u) = 1 + sum_k a_k cos(f_k . u + p_k)``, a fixed
  sum of plane waves with radial amplitude < 0.3, so every ray from the origin crosses the
  surface exactly once.
* :func:`synthetic_radii`: ``(G, M)`` radial functions with a realistic POD spectrum: random
  ellipsoids (axis ratios like ballast, 1 : 0.75 : 0.5 on average) times ``exp(field)``, where
  the field is a sum of real spherical harmonics up to degree 16 with amplitudes decaying as
  ``(l + 1)^-1.5``, sizes within +-10 %. The centred POD energy curve then resembles that of
  real grains (first mode about 50 %, a long tail); run.py prints the measured curve.
* :func:`stone_meshes`: the 132 embedded stones (``grainshape.datasets.stones``), or the shared
  OBJ folder when the datasets module is not there yet.
"""

from __future__ import annotations

import functools
import os
from pathlib import Path

import numpy as np

SHARED_STONES = Path("/work/shared/data/stones-epfl-132")


def _subdivide(v: np.ndarray, f: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """One midpoint subdivision (each triangle -> 4), midpoints pushed to the unit sphere."""
    edges = np.concatenate([f[:, [0, 1]], f[:, [1, 2]], f[:, [2, 0]]])
    lo, hi = edges.min(axis=1), edges.max(axis=1)
    uniq, inverse = np.unique(lo * len(v) + hi, return_inverse=True)
    mid = v[uniq // len(v)] + v[uniq % len(v)]
    mid /= np.linalg.norm(mid, axis=1, keepdims=True)
    m = inverse.reshape(3, -1) + len(v)        # (3, F): midpoints of edges 01, 12, 20
    a, b, c = f[:, 0], f[:, 1], f[:, 2]
    ab, bc, ca = m[0], m[1], m[2]
    nf = np.concatenate([np.stack([a, ab, ca], 1), np.stack([b, bc, ab], 1),
                         np.stack([c, ca, bc], 1), np.stack([ab, bc, ca], 1)])
    return np.concatenate([v, mid]), nf


def _waves(u: np.ndarray) -> np.ndarray:
    g = np.random.default_rng(20240601)
    k = g.normal(size=(12, 3)) * 2.5
    phase = g.uniform(0, 2 * np.pi, 12)
    amp = g.uniform(0.005, 0.025, 12)          # sum < 0.3: star-shaped, r in [0.7, 1.3]
    return 1.0 + np.cos(u @ k.T + phase) @ amp


@functools.lru_cache(maxsize=2)
def dense_mesh(subdivisions: int = 8):
    """A perturbed icosphere with ``20 * 4**subdivisions`` faces (a TriangleMesh)."""
    from grainshape import TriangleMesh
    from grainshape.mesh import unit_icosahedron

    v, f = unit_icosahedron()
    for _ in range(subdivisions):
        v, f = _subdivide(v, f)
    v = v * _waves(v)[:, None]
    return TriangleMesh(v, f, name=f"dense-icosphere-{subdivisions}", unit="cm",
                        source="benchmarks/_data.py")


def dense_mesh_radius(directions: np.ndarray) -> np.ndarray:
    """The exact radial function of :func:`dense_mesh` at its vertices' directions (M,)."""
    return _waves(np.asarray(directions, dtype=np.float64))


def _real_harmonics(directions: np.ndarray, lmax: int) -> tuple[np.ndarray, np.ndarray]:
    """(M, (lmax+1)^2 - 1) real spherical harmonics of degree 1..lmax, and each column's degree."""
    try:
        from scipy.special import sph_harm_y
    except ImportError:  # scipy < 1.15
        from scipy.special import sph_harm

        def sph_harm_y(n, m, theta, phi):
            return sph_harm(m, n, phi, theta)

    x, y, z = directions.T
    theta = np.arccos(np.clip(z, -1, 1))
    phi = np.arctan2(y, x)
    cols, degree = [], []
    for ell in range(1, lmax + 1):
        for m in range(0, ell + 1):
            ylm = sph_harm_y(ell, m, theta, phi)
            if m == 0:
                cols.append(ylm.real)
                degree.append(ell)
            else:
                cols.extend([np.sqrt(2) * ylm.real, np.sqrt(2) * ylm.imag])
                degree.extend([ell, ell])
    return np.stack(cols, axis=1), np.array(degree)


def synthetic_radii(n_grains: int, directions: np.ndarray, *, seed: int = 0,
                    lmax: int = 16) -> np.ndarray:
    """(G, M) positive radii of random ellipsoid-like grains with rough surfaces (see module)."""
    d = np.asarray(directions, dtype=np.float64)
    g = np.random.default_rng(seed)
    basis, degree = _real_harmonics(d, lmax)
    amp = 0.28 * (degree + 1.0) ** -1.5
    field = (g.standard_normal((n_grains, basis.shape[1])) * amp) @ basis.T
    axes = np.stack([np.ones(n_grains), g.uniform(0.6, 0.9, n_grains),
                     g.uniform(0.35, 0.65, n_grains)], axis=1) * g.uniform(2.5, 3.0,
                                                                           (n_grains, 1))
    # radius of the ellipsoid x^2/a^2 + y^2/b^2 + z^2/c^2 = 1 along each direction
    ell = 1.0 / np.sqrt(((d[None, :, :] / axes[:, None, :]) ** 2).sum(axis=2))
    return ell * np.exp(field)


def stone_meshes():
    """The 132 stones as TriangleMesh list: embedded dataset, else the shared OBJ folder."""
    try:
        from grainshape.datasets import stones
    except ImportError:
        stones = None
    if stones is not None:
        return list(stones())
    from grainshape.io import load_grains

    result = load_grains([os.fspath(SHARED_STONES)])
    return list(result.grains)


def stone_paths() -> list[Path]:
    """OBJ files of the stones on disk (embedded data folder if it holds OBJ files, else shared)."""
    try:
        import importlib.resources as ir

        folder = Path(str(ir.files("grainshape.datasets") / "data"))
        files = sorted(folder.glob("*.obj"))
        if len(files) >= 100:
            return files
    except (ImportError, ModuleNotFoundError, TypeError):
        pass
    return sorted(SHARED_STONES.glob("*.obj"))
