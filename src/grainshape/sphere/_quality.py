"""How uniform a direction set is: separation, covering radius, Riesz energy, weight spread."""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass

import numpy as np

from ._directions import DirectionSet

__all__ = ["DirectionQuality", "quality", "covering_radius", "riesz_energy"]


@dataclass(frozen=True)
class DirectionQuality:
    """Uniformity measures of a :class:`DirectionSet` of ``m`` directions.

    Attributes
    ----------
    m : int
        Number of directions.
    min_separation : float
        Smallest angle between two directions (rad). Larger is better; a perfect hexagonal
        lattice would reach ``sqrt(8 pi / sqrt 3) / sqrt(m) = 3.81 / sqrt(m)`` (the Fibonacci
        lattice has about 3.09, :func:`~grainshape.sphere.repulsion` about 3.4).
    covering_radius : float
        Largest angular distance from any point of the sphere to its nearest direction (rad),
        exact: the largest circumradius of the spherical Delaunay (hull) triangles. Smaller is
        better; ``2.20 / sqrt(m)`` for a perfect hexagonal lattice (Fibonacci about 2.73,
        repulsion about 2.55).
    riesz_energy : float
        Normalised Riesz 1-energy ``2 E / m^2`` with ``E = sum_{i<j} 1 / |x_i - x_j|``; tends to
        1 for any asymptotically uniform sequence.
    riesz_excess : float
        Second-order term ``(E - m^2 / 2) / m^(3/2)``, which tells good sets apart: about
        -0.5523 for energy minimisers, larger (less negative) for worse sets.
    weight_spread : float
        Ratio of the largest to the smallest solid-angle weight (1 for a perfectly even set).
    mesh_ratio : float
        ``2 covering_radius / min_separation`` (>= 1; 1.155 for a perfect hexagonal lattice,
        about 1.5 for repulsion and 1.76 for Fibonacci).
    """

    m: int
    min_separation: float
    covering_radius: float
    riesz_energy: float
    riesz_excess: float
    weight_spread: float
    mesh_ratio: float

    def to_dict(self) -> dict:
        """The fields as plain Python numbers (JSON-ready)."""
        return {k: (int(v) if k == "m" else float(v)) for k, v in asdict(self).items()}


def covering_radius(ds: DirectionSet) -> float:
    """Exact covering radius (rad) of a direction set: the largest Delaunay circumradius.

    For a hull facet ``(a, b, c)``, the spherical circumcentre is the unit outward normal ``n`` of
    the facet plane and its angular radius is ``arccos(n . a)``; the Voronoi vertices of the set
    are exactly these circumcentres, and the farthest point from the set is a Voronoi vertex.
    """
    d, f = ds.directions, ds.faces
    a, b, c = d[f[:, 0]], d[f[:, 1]], d[f[:, 2]]
    n = np.cross(b - a, c - a)
    n /= np.linalg.norm(n, axis=1, keepdims=True)
    cosine = np.clip(np.einsum("ij,ij->i", n, (a + b + c) / 3.0), -1.0, 1.0)
    return float(np.max(np.arccos(cosine)))


def riesz_energy(directions: np.ndarray, *, s: float = 1.0, chunk: int = 1024) -> float:
    """Riesz s-energy ``sum_{i<j} |x_i - x_j|^-s`` of (M, 3) unit vectors, exact, in row chunks.

    Memory stays at ``chunk * M`` doubles.
    """
    x = np.asarray(directions, dtype=np.float64)
    m = len(x)
    total = 0.0
    for start in range(0, m, chunk):
        block = x[start:start + chunk]
        r2 = np.clip(2.0 - 2.0 * (block @ x.T), 0.0, None)
        rows = np.arange(len(block))
        r2[rows, start + rows] = np.inf          # skip self-pairs
        total += float(np.sum(r2 ** (-s / 2.0)))
    return 0.5 * total


def quality(ds: DirectionSet) -> DirectionQuality:
    """Uniformity measures of ``ds`` (see :class:`DirectionQuality`).

    Cost: a KD-tree query for the separation, one pass over the faces for the covering radius
    and an exact ``M^2 / 2``-pair energy in chunks (about a second for ``M = 10000``).
    """
    from scipy.spatial import cKDTree

    d = ds.directions
    m = len(d)
    dist, _ = cKDTree(d).query(d, k=2)
    chord = float(np.min(dist[:, 1]))
    min_sep = 2.0 * math.asin(min(1.0, chord / 2.0))
    cover = covering_radius(ds)
    energy = riesz_energy(d, s=1.0)
    w = ds.weights
    spread = float(np.max(w) / np.min(w)) if np.min(w) > 0 else math.inf
    return DirectionQuality(
        m=m,
        min_separation=min_sep,
        covering_radius=cover,
        riesz_energy=2.0 * energy / m ** 2,
        riesz_excess=(energy - m ** 2 / 2.0) / m ** 1.5,
        weight_spread=spread,
        mesh_ratio=2.0 * cover / min_sep if min_sep > 0 else math.inf,
    )
