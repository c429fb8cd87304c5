"""Direction sets on the unit sphere: the type, its triangulation and solid-angle weights.

A :class:`DirectionSet` is a list of unit directions together with

* an outward-oriented triangulation of the sphere by these directions (the convex hull of the
  points, which for points on a sphere is their spherical Delaunay triangulation), and
* one solid-angle weight per direction, summing to 4 pi.

Weight rule (the choice made here): the weight of a direction is the solid angle of its
spherical Voronoi cell (the part of the sphere closer to it than to any other direction), computed
exactly from the Delaunay (hull) triangulation by :func:`voronoi_weights`. The cells tile the
sphere, so the weights sum to 4 pi to rounding, and a quadrature with them integrates constants
exactly. This is the natural "solid angle per direction" and it follows the local density closely
(weight spread 1.12 on a Fibonacci lattice of 500). The alternative "one third of each spherical
triangle's solid angle (Van Oosterom-Strackee formula) to each corner",
:func:`barycentric_weights`, is available with ``weighting="barycentric"``; it also sums to
4 pi but its spread reflects the number of neighbours (5, 6 or 7) more than the spacing (about
1.5 on the same lattice), which would make the weight spread a poor measure of uniformity.

The constant-step set B1 of the method (:func:`constant_step`) is built here too, with an
explicit structured triangulation (polar caps as fans, bands as quads split in two: every quad is
a planar isosceles trapezoid, so either diagonal gives the convex hull).
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass, field

import numpy as np

from .._params import check_int
from ..errors import ParameterError

__all__ = [
    "DirectionSet",
    "constant_step",
    "constant_step_for",
    "fibonacci",
    "solid_angles",
    "triangulate",
    "voronoi_weights",
    "barycentric_weights",
]

_UNIT_TOL = 1e-9


def _as_directions(directions, name: str = "directions") -> np.ndarray:
    """Check and return a (M, 3) float64 array of unit vectors (not normalised here)."""
    d = np.asarray(directions, dtype=np.float64)
    if d.ndim != 2 or d.shape[1] != 3:
        raise ParameterError(f"`{name}` must be a (M, 3) array, got shape {d.shape}")
    if not np.all(np.isfinite(d)):
        raise ParameterError(f"`{name}` must be finite, got NaN or infinite values")
    norms = np.linalg.norm(d, axis=1)
    bad = np.abs(norms - 1.0) > 1e-6
    if np.any(bad):
        raise ParameterError(
            f"`{name}` must be unit vectors, got {int(bad.sum())} of norm far from 1 "
            f"(e.g. {norms[bad][0]:.6g})"
        )
    return d


def _normalised(d: np.ndarray) -> np.ndarray:
    """Rows scaled to unit norm; rows already unit to rounding are left bit-identical."""
    norm = np.linalg.norm(d, axis=1)
    off = np.abs(norm - 1.0) > 4.0 * np.finfo(np.float64).eps
    if not off.any():
        return np.array(d, dtype=np.float64)
    d = np.array(d, dtype=np.float64)
    d[off] /= norm[off, None]
    return d


def solid_angles(directions: np.ndarray, faces: np.ndarray) -> np.ndarray:
    """Solid angle of each geodesic spherical triangle (Van Oosterom-Strackee formula).

    Parameters
    ----------
    directions : (M, 3) float64 array
        Unit vectors.
    faces : (F, 3) int array
        Corner indices of each triangle.

    Returns
    -------
    (F,) float64 array
        Solid angles in steradians, each in ``[0, 2 pi)``.
    """
    a, b, c = (directions[faces[:, k]] for k in range(3))
    num = np.abs(np.einsum("ij,ij->i", a, np.cross(b, c)))
    den = (1.0 + np.einsum("ij,ij->i", a, b) + np.einsum("ij,ij->i", b, c)
           + np.einsum("ij,ij->i", c, a))
    return 2.0 * np.arctan2(num, den)


def _signed_solid_angle(a: np.ndarray, b: np.ndarray, c: np.ndarray) -> np.ndarray:
    """Signed solid angle of spherical triangles (positive when a, b, c turn counter-clockwise)."""
    num = np.einsum("ij,ij->i", a, np.cross(b, c))
    den = (1.0 + np.einsum("ij,ij->i", a, b) + np.einsum("ij,ij->i", b, c)
           + np.einsum("ij,ij->i", c, a))
    return 2.0 * np.arctan2(num, den)


def barycentric_weights(directions: np.ndarray, faces: np.ndarray) -> np.ndarray:
    """(M,) weights: one third of each spherical triangle's solid angle to each corner."""
    omega = solid_angles(directions, faces)
    w = np.zeros(len(directions))
    np.add.at(w, faces.ravel(), np.repeat(omega / 3.0, 3))
    return w


def voronoi_weights(directions: np.ndarray, faces: np.ndarray) -> np.ndarray:
    """(M,) solid angles of the spherical Voronoi cells of the directions.

    Exact when ``faces`` is the Delaunay triangulation (the convex hull): each facet ``(a, b, c)``
    is cut into three parts by the geodesics from its circumcentre (the facet's unit normal) to the
    midpoints of its sides; the part next to a corner is that corner's share of its Voronoi cell.
    Signed solid angles make the construction right for obtuse facets too, whose circumcentre lies
    outside them. The weights sum to 4 pi.
    """
    d = directions
    corners = [d[faces[:, k]] for k in range(3)]
    normal = np.cross(corners[1] - corners[0], corners[2] - corners[0])
    centre = normal / np.linalg.norm(normal, axis=1, keepdims=True)
    w = np.zeros(len(d))
    for k in range(3):
        a, b, c = corners[k], corners[(k + 1) % 3], corners[(k + 2) % 3]
        mid_ab = a + b
        mid_ab /= np.linalg.norm(mid_ab, axis=1, keepdims=True)
        mid_ca = c + a
        mid_ca /= np.linalg.norm(mid_ca, axis=1, keepdims=True)
        share = _signed_solid_angle(a, mid_ab, centre) + _signed_solid_angle(a, centre, mid_ca)
        w += np.bincount(faces[:, k], weights=share, minlength=len(d))
    return w


_WEIGHTINGS = {"voronoi": voronoi_weights, "barycentric": barycentric_weights}


def _corner_weights(directions: np.ndarray, faces: np.ndarray,
                    weighting: str = "voronoi") -> np.ndarray:
    if weighting not in _WEIGHTINGS:
        raise ParameterError(f"`weighting` must be one of {sorted(_WEIGHTINGS)}, got {weighting!r}")
    return _WEIGHTINGS[weighting](directions, faces)


def triangulate(directions: np.ndarray) -> np.ndarray:
    """Outward-oriented triangulation of unit directions: their convex hull.

    Parameters
    ----------
    directions : (M, 3) float64 array
        Unit vectors, at least 4, spanning 3D.

    Returns
    -------
    (F, 3) int64 array
        Hull facets, each ordered counter-clockwise seen from outside (normal points away from
        the centre), ``F = 2 M - 4`` when every direction is a hull vertex.
    """
    from ..errors import MeshQualityError
    from ..geometry._hull import convex_hull

    d = _as_directions(directions)
    if len(d) < 4:
        raise ParameterError(f"a direction set needs at least 4 directions, got {len(d)}")
    try:
        hull = convex_hull(d)
    except MeshQualityError as exc:
        raise ParameterError(f"`directions` cannot be triangulated (degenerate set): "
                             f"{exc.problem}") from exc
    faces = hull.faces                        # outward (counter-clockwise seen from outside)
    # the origin must be strictly inside the hull (offsets n . x + offset = 0, offset < 0)
    if np.any(hull.equations[:, 3] >= -1e-12):
        raise ParameterError(
            "`directions` do not surround the origin (they all lie in one closed hemisphere), "
            "so they cannot triangulate the sphere"
        )
    used = np.zeros(len(d), dtype=bool)
    used[faces.ravel()] = True
    if not used.all():
        raise ParameterError(
            f"`directions` has {int((~used).sum())} directions that are not vertices of the "
            "convex hull (duplicates or nearly coincident directions)"
        )
    return faces


def _jsonable(params: dict) -> dict:
    return json.loads(json.dumps(params))


@dataclass(frozen=True, eq=False)
class DirectionSet:
    """Unit directions with an outward triangulation and solid-angle weights.

    Attributes
    ----------
    directions : (M, 3) float64 array
        Unit vectors (read-only).
    faces : (F, 3) int64 array
        Outward-oriented triangulation of the sphere by the directions (read-only).
    weights : (M,) float64 array
        Solid angle attached to each direction, summing to 4 pi: by default the solid angle of its
        spherical Voronoi cell (see the module docstring).
    kind : str
        ``"constant-step"``, ``"repulsion"``, ``"fibonacci"`` or ``"custom"``.
    params : dict
        JSON-compatible parameters that rebuild the set (``{"m": 500, "seed": 0, ...}``).
    """

    directions: np.ndarray
    faces: np.ndarray
    weights: np.ndarray
    kind: str = "custom"
    params: dict = field(default_factory=dict)

    def __post_init__(self):
        d = _normalised(_as_directions(self.directions))
        f = np.asarray(self.faces)
        if f.ndim != 2 or f.shape[1] != 3 or (f.size and not np.issubdtype(f.dtype, np.integer)):
            raise ParameterError(f"`faces` must be a (F, 3) integer array, got shape {f.shape} "
                                 f"and dtype {f.dtype}")
        f = np.ascontiguousarray(f, dtype=np.int64)
        if f.size and (f.min() < 0 or f.max() >= len(d)):
            raise ParameterError(f"`faces` must index directions 0..{len(d) - 1}, got "
                                 f"{f.min()}..{f.max()}")
        w = np.ascontiguousarray(self.weights, dtype=np.float64)
        if w.shape != (len(d),):
            raise ParameterError(f"`weights` must have shape ({len(d)},), got {w.shape}")
        if not np.all(np.isfinite(w)) or np.any(w < 0):
            raise ParameterError("`weights` must be finite and non-negative")
        for arr in (d, f, w):
            arr.setflags(write=False)
        object.__setattr__(self, "directions", d)
        object.__setattr__(self, "faces", f)
        object.__setattr__(self, "weights", w)
        object.__setattr__(self, "kind", str(self.kind))
        object.__setattr__(self, "params", _jsonable(dict(self.params)))

    @classmethod
    def from_directions(cls, directions, *, kind: str = "custom", params: dict | None = None,
                        weighting: str = "voronoi") -> DirectionSet:
        """Build a set from unit directions alone: convex-hull triangulation and weights.

        Parameters
        ----------
        directions : (M, 3) array_like
            Unit vectors (normalised again here), ``M >= 4``.
        weighting : {"voronoi", "barycentric"}
            Weight rule (see the module docstring).
        """
        d = _as_directions(directions)
        d = d / np.linalg.norm(d, axis=1, keepdims=True)
        faces = triangulate(d)
        return cls(d, faces, _corner_weights(d, faces, weighting), kind=kind,
                   params=params or {})

    @classmethod
    def from_arrays(cls, directions, faces, weights=None, *, kind: str = "custom",
                    params: dict | None = None) -> DirectionSet:
        """Rebuild a set from saved arrays (``weights=None`` recomputes Voronoi weights)."""
        d = _normalised(_as_directions(directions))
        f = np.asarray(faces)
        if weights is None:
            weights = _corner_weights(d, np.asarray(f, dtype=np.int64))
        return cls(d, f, weights, kind=kind, params=params or {})

    def to_dict(self) -> dict:
        """Arrays and metadata: ``{"directions", "faces", "weights", "kind", "params"}``."""
        return {"directions": self.directions, "faces": self.faces, "weights": self.weights,
                "kind": self.kind, "params": dict(self.params)}

    def __len__(self) -> int:
        return len(self.directions)

    def __eq__(self, other) -> bool:
        if not isinstance(other, DirectionSet):
            return NotImplemented
        return (self.kind == other.kind and self.params == other.params
                and np.array_equal(self.directions, other.directions)
                and np.array_equal(self.faces, other.faces)
                and np.array_equal(self.weights, other.weights))

    def __hash__(self) -> int:
        return hash((self.kind, len(self), self.directions.tobytes()[:4096],
                     self.faces.shape))

    def __repr__(self) -> str:
        return f"DirectionSet(kind={self.kind!r}, m={len(self)}, params={self.params})"


def constant_step(n_theta: int, n_phi: int) -> DirectionSet:
    """B1: directions with a constant angular step in polar angle and azimuth.

    ``theta_i = i pi / (n_theta - 1)`` for ``i = 0..n_theta-1`` (the two poles are included once
    each) and ``phi_j = 2 pi j / n_phi`` for ``j = 0..n_phi-1``.

    Parameters
    ----------
    n_theta : int
        Number of polar angles including both poles, >= 3.
    n_phi : int
        Number of azimuths, >= 3.

    Returns
    -------
    DirectionSet
        ``N = (n_theta - 2) n_phi + 2`` directions ordered north pole, rings from north to south
        (azimuth increasing within a ring), south pole; ``kind="constant-step"``.
    """
    n_theta = check_int(n_theta, "n_theta", low=3)
    n_phi = check_int(n_phi, "n_phi", low=3)
    theta = np.pi * np.arange(1, n_theta - 1) / (n_theta - 1)
    phi = 2.0 * np.pi * np.arange(n_phi) / n_phi
    st, ct = np.sin(theta)[:, None], np.cos(theta)[:, None]
    ring = np.stack([st * np.cos(phi), st * np.sin(phi), np.broadcast_to(ct, (len(theta), n_phi))],
                    axis=-1).reshape(-1, 3)
    d = np.vstack([[0.0, 0.0, 1.0], ring, [0.0, 0.0, -1.0]])
    n_rings = n_theta - 2
    south = len(d) - 1
    j = np.arange(n_phi)
    jn = (j + 1) % n_phi
    north_cap = np.stack([np.zeros(n_phi, dtype=np.int64), 1 + j, 1 + jn], axis=1)
    last = 1 + (n_rings - 1) * n_phi
    south_cap = np.stack([np.full(n_phi, south), last + jn, last + j], axis=1)
    k = np.arange(n_rings - 1)[:, None]
    top_j, top_jn = 1 + k * n_phi + j, 1 + k * n_phi + jn
    bot_j, bot_jn = top_j + n_phi, top_jn + n_phi
    band1 = np.stack([top_j, bot_j, bot_jn], axis=-1).reshape(-1, 3)
    band2 = np.stack([top_j, bot_jn, top_jn], axis=-1).reshape(-1, 3)
    faces = np.vstack([north_cap, band1, band2, south_cap]).astype(np.int64)
    return DirectionSet(d, faces, _corner_weights(d, faces), kind="constant-step",
                        params={"n_theta": n_theta, "n_phi": n_phi})


def constant_step_for(n: int) -> DirectionSet:
    """A constant-step set with about ``n`` directions and equal steps in theta and phi.

    Equal steps ``pi / (n_theta - 1) = 2 pi / n_phi`` give ``n_phi = 2 (n_theta - 1)`` and
    ``N = 2 (n_theta - 2)(n_theta - 1) + 2``; ``n_theta`` is the integer making ``N`` closest
    to ``n``.

    Parameters
    ----------
    n : int
        Wanted number of directions, >= 6.
    """
    n = check_int(n, "n", low=6)
    # solve 2 (t - 2)(t - 1) + 2 = n for t
    t = 1.5 + math.sqrt(0.25 + (n - 2) / 2.0)
    best = min((max(3, math.floor(t)), max(3, math.ceil(t))),
               key=lambda k: abs(2 * (k - 2) * (k - 1) + 2 - n))
    return constant_step(best, 2 * (best - 1))


def _fibonacci_points(m: int) -> np.ndarray:
    i = np.arange(m, dtype=np.float64)
    z = 1.0 - (2.0 * i + 1.0) / m
    golden = np.pi * (3.0 - math.sqrt(5.0))
    phi = golden * i
    r = np.sqrt(np.clip(1.0 - z * z, 0.0, None))
    return np.stack([r * np.cos(phi), r * np.sin(phi), z], axis=1)


def fibonacci(m: int) -> DirectionSet:
    """Fibonacci (golden spiral) lattice of ``m`` directions, equal-area in z.

    Point ``i`` has ``z = 1 - (2 i + 1) / m`` and azimuth ``i * pi (3 - sqrt 5)``.

    Parameters
    ----------
    m : int
        Number of directions, >= 4.
    """
    m = check_int(m, "m", low=4)
    return DirectionSet.from_directions(_fibonacci_points(m), kind="fibonacci", params={"m": m})
