"""B2: nearly uniform directions by iterative repulsion (Riesz s-energy descent), cached.

Algorithm of :func:`repulsion`:

1. Start from the Fibonacci lattice of ``m`` points (already uniform at large scale), turned by a
   random rotation drawn from ``seed`` (the seed selects one of many equally good sets).
2. Gradient steps on the Riesz energy ``E = sum_{i<j} phi(|x_i - x_j|)`` with the ``s = 1``
   kernel cut at ``rc = 4 h`` (``h = sqrt(4 pi / m)``, the mean spacing) in shifted-force form
   ``phi(r) = r^-s - rc^-s + s rc^-(s+1) (r - rc)`` (continuous energy and force). For
   ``m <= 50`` the cut-off exceeds the sphere's diameter and every pair interacts. The force on
   each point is projected on the tangent plane and multiplied by ``alpha`` times the inverse
   stiffness of a hexagonal neighbourhood, ``h^(s+2) / (6 s (s + 1))``, no point moving more than
   ``0.2 h``; the points are projected back onto the sphere. Step control: a step that lowers the
   energy is kept and ``alpha`` grows by 25 %; one that does not is refused and ``alpha`` halves.
3. Stop after ``iterations`` steps (default 50), or earlier when the largest move falls below
   ``1e-9 h`` or ``alpha`` below 1e-4.

Pairs come from a :class:`scipy.spatial.cKDTree` Verlet list (radius ``rc + h / 2``, rebuilt when a
point has moved by ``h / 4``), so memory and time grow linearly with ``m`` (about 30 neighbours per
point). Measured (``benchmarks/radial_fidelity.py``, table 1): the descent raises the minimum
separation from ``3.09 / sqrt(m)`` (Fibonacci) to about ``3.4 / sqrt(m)`` and lowers the covering
radius from ``2.73 / sqrt(m)`` to about ``2.55 / sqrt(m)``. Longer descents keep lowering the
energy but create defect lines ("scars") that reduce the minimum separation again, hence the
short default. The triangulation and weights are those of :meth:`DirectionSet.from_directions`.

Results are cached in memory (:func:`functools.lru_cache`) and on disk, in ``$GRAINSHAPE_CACHE``
or ``~/.cache/grainshape``, as ``repulsion-m{m}-seed{seed}-it{iterations}-v{ALGORITHM}.npz``
written with :func:`grainshape._files.save_archive`. A missing, corrupt or foreign cache file is
ignored and rebuilt; a cache folder that cannot be written is silently not used.
"""

from __future__ import annotations

import functools
import math
import os
import zipfile
from pathlib import Path

import numpy as np

from .._files import load_archive, save_archive
from .._params import check_int
from ..errors import GrainshapeError
from ._directions import DirectionSet, _fibonacci_points

__all__ = ["repulsion", "cache_folder", "clear_memory_cache"]

#: Bumped whenever the algorithm changes, so that old cache files are not reused.
ALGORITHM = 1
_S = 1.0
_CUTOFF = 4.0          # in mean spacings
_DEFAULT_ITERATIONS = 50
_CACHE_KIND = "direction-set"


def cache_folder() -> Path:
    """The on-disk cache folder: ``$GRAINSHAPE_CACHE`` if set, else ``~/.cache/grainshape``."""
    env = os.environ.get("GRAINSHAPE_CACHE")
    if env:
        return Path(env)
    return Path.home() / ".cache" / "grainshape"


def _pair_terms(r: np.ndarray, s: float):
    """``r^-s`` and ``r^-(s+2)`` (fast path for s = 1)."""
    if s == 1.0:
        inv = 1.0 / r
        return inv, inv * inv * inv
    return r ** -s, r ** -(s + 2.0)


class _CutOff:
    """Energy and forces of the shifted-force kernel cut at ``rc``, with a Verlet pair list.

    The pair list holds the pairs closer than ``rc + skin`` and is rebuilt when a point has moved
    by more than ``skin / 2`` since the last build, so no pair closer than ``rc`` is ever missed.
    """

    def __init__(self, s: float, rc: float, skin: float):
        self.s, self.rc, self.skin = s, rc, skin
        self.anchor = None
        self.pairs = None

    def _pairs_for(self, x: np.ndarray) -> np.ndarray:
        from scipy.spatial import cKDTree

        if self.anchor is not None:
            moved = np.max(np.einsum("ij,ij->i", x - self.anchor, x - self.anchor))
            if moved < (0.5 * self.skin) ** 2:
                return self.pairs
        self.pairs = cKDTree(x).query_pairs(self.rc + self.skin, output_type="ndarray")
        self.anchor = x.copy()
        return self.pairs

    def __call__(self, x: np.ndarray, need_force: bool):
        s, rc = self.s, self.rc
        pairs = self._pairs_for(x)
        i, j = pairs[:, 0], pairs[:, 1]
        diff = x[i] - x[j]
        r = np.sqrt(np.einsum("ij,ij->i", diff, diff))
        near = r < rc
        i, j, diff, r = i[near], j[near], diff[near], np.maximum(r[near], 1e-300)
        inv, w = _pair_terms(r, s)
        energy = float(np.sum(inv - rc ** -s + s * rc ** -(s + 1.0) * (r - rc)))
        if not need_force:
            return energy, None
        mag = s * (w - rc ** -(s + 1.0) / r)       # |dphi/dr| / r
        fij = diff * mag[:, None]
        force = np.empty_like(x)
        for k in range(3):
            force[:, k] = (np.bincount(i, weights=fij[:, k], minlength=len(x))
                           - np.bincount(j, weights=fij[:, k], minlength=len(x)))
        return energy, force


def _relax(x: np.ndarray, iterations: int) -> tuple[np.ndarray, int]:
    """Riesz-energy descent from ``x`` (M, 3); return the points and the number of steps taken."""
    m = len(x)
    h = math.sqrt(4.0 * math.pi / m)
    evaluate = _CutOff(_S, _CUTOFF * h, 0.5 * h)
    # Preconditioner: the stiffness of one neighbour pair at distance h is about
    # s (s + 1) h^-(s + 2) and a point has about 6 of them.
    scale = h ** (_S + 2.0) / (6.0 * _S * (_S + 1.0))
    max_move = 0.2 * h
    energy, force = evaluate(x, True)
    alpha = 0.5
    steps = 0
    while steps < iterations:
        steps += 1
        tangential = force - np.einsum("ij,ij->i", force, x)[:, None] * x
        move = (alpha * scale) * tangential
        norm = np.sqrt(np.einsum("ij,ij->i", move, move))
        largest = float(norm.max())
        if largest < 1e-9 * h:
            break
        if largest > max_move:
            move *= (max_move / largest)
        trial = x + move
        trial /= np.linalg.norm(trial, axis=1, keepdims=True)
        trial_energy, trial_force = evaluate(trial, True)
        if trial_energy < energy:
            x, energy, force = trial, trial_energy, trial_force
            alpha = min(alpha * 1.25, 4.0)
        else:
            alpha *= 0.5
            if alpha < 1e-4:
                break
    return x, steps


def _random_rotation(rng: np.random.Generator) -> np.ndarray:
    """A uniformly random rotation: the Q of a Gaussian matrix's QR with the signs of R's
    diagonal taken out (Haar measure), its first column turned for a determinant of +1."""
    q, r = np.linalg.qr(rng.normal(size=(3, 3)))
    q *= np.sign(np.diag(r))
    q[:, 0] *= np.sign(np.linalg.det(q))
    return q


def _start(m: int, seed: int) -> np.ndarray:
    """The Fibonacci lattice turned by a random rotation drawn from ``seed``."""
    return _fibonacci_points(m) @ _random_rotation(np.random.default_rng(seed)).T


def _cache_path(m: int, seed: int, iterations: int) -> Path:
    return cache_folder() / f"repulsion-m{m}-seed{seed}-it{iterations}-v{ALGORITHM}.npz"


def _read_cache(path: Path, m: int, params: dict) -> DirectionSet | None:
    # np.load leaks its file handle on some broken zips: screen them out first
    try:
        if not zipfile.is_zipfile(path):
            return None
        with zipfile.ZipFile(path) as archive:
            if archive.testzip() is not None:
                return None
    except (OSError, zipfile.BadZipFile, EOFError, ValueError):
        return None
    try:
        arrays, meta, _ = load_archive(path, kind=_CACHE_KIND, max_version=1)
        if meta.get("params") != params or meta.get("kind") != "repulsion":
            return None
        ds = DirectionSet(arrays["directions"], arrays["faces"], arrays["weights"],
                          kind="repulsion", params=params)
        if len(ds) != m or len(ds.faces) != 2 * m - 4:
            return None
        return ds
    except (GrainshapeError, KeyError, ValueError, TypeError):
        return None


def _write_cache(path: Path, ds: DirectionSet) -> None:
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        save_archive(path, kind=_CACHE_KIND, format_version=1,
                     arrays={"directions": ds.directions, "faces": ds.faces,
                             "weights": ds.weights},
                     meta={"kind": ds.kind, "params": ds.params})
    except Exception:  # noqa: BLE001 - a cache that cannot be written is not an error
        pass


@functools.lru_cache(maxsize=32)
def _cached(m: int, iterations: int, seed: int) -> DirectionSet:
    params = {"m": m, "seed": seed, "iterations": iterations, "s": _S, "algorithm": ALGORITHM}
    # The disk cache can never fail a run: an unreadable or odd cache folder (no permission,
    # a file in its place, no home folder) means the set is computed here.
    try:
        path = _cache_path(m, seed, iterations)
        ds = _read_cache(path, m, params) if path.is_file() else None
    except Exception:  # noqa: BLE001 - any cache problem is no problem
        path, ds = None, None
    if ds is not None:
        return ds
    x, steps = _relax(_start(m, seed), iterations)
    ds = DirectionSet.from_directions(x, kind="repulsion", params=params)
    if path is not None:
        _write_cache(path, ds)
    return ds


def clear_memory_cache() -> None:
    """Forget the direction sets cached in memory (the disk cache is left alone)."""
    _cached.cache_clear()


def repulsion(m: int = 500, *, iterations: int | None = None, seed: int = 0) -> DirectionSet:
    """B2: ``m`` nearly uniform directions from iterative repulsion (see the module docstring).

    Parameters
    ----------
    m : int
        Number of directions, >= 4.
    iterations : int, optional
        Maximum number of descent steps (default 50, see the module docstring). ``0`` returns
        the rotated Fibonacci start.
    seed : int
        Seed of the starting rotation. The result is a deterministic function of
        ``(m, seed, iterations)``.

    Returns
    -------
    DirectionSet
        ``kind="repulsion"``, ``params`` with ``m``, ``seed``, ``iterations``, ``s`` and the
        algorithm version; ``2 m - 4`` outward faces.
    """
    m = check_int(m, "m", low=4)
    iterations = _DEFAULT_ITERATIONS if iterations is None else check_int(
        iterations, "iterations", low=0)
    return _cached(m, iterations, check_int(seed, "seed", low=0))
