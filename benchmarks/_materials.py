"""Test materials unlike the embedded stones: three seeded synthetic families of closed grains.

Every grain is star-shaped about the origin: its surface is an icosphere (``SUBDIVISIONS`` = 4:
2562 vertices, 5120 triangles) whose vertex along the unit direction ``u`` is moved to the
radius ``r(u)`` of the family's solid. So every mesh is closed, watertight, outward-oriented and
free of self-intersections by construction, whatever the shape; the seeds fix every grain.

Families (``MATERIALS``; L >= I >= S the axes of the grain's own ellipsoid, ``s`` its scale):

* ``crushed`` -- flat and elongated crushed-rock-like grains with facets: an ellipsoid of axes
  ``(1, I/L, I/L * S/I)``, ``I/L ~ U(0.40, 0.65)``, ``S/I ~ U(0.35, 0.60)``, cut by 10 - 22
  planes of random normal (uniform on the sphere) at ``U(0.72, 0.95)`` of the ellipsoid's
  support distance (the solid is the ellipsoid intersected with the half-spaces: flat facets,
  sharp edges), then 2 - 5 mild dents (radius factor ``1 - h exp(-(angle / w)^2)``, ``h ~
  U(0.08, 0.20)``, ``w ~ U(0.3, 0.6)`` rad): 60 grains;
* ``gravel`` -- smooth rounded gravel: an ellipsoid of ``I/L ~ U(0.60, 0.90)``, ``S/I ~ U(0.55,
  0.85)`` times ``exp(P(u))``, ``P`` a random polynomial of degree <= 4 in the coordinates of
  ``u`` (spherical harmonics of degree <= 4) of zero mean and standard deviation ``U(0.06,
  0.14)`` over the sphere, times 4 - 10 smooth bumps and dents (``h ~ N(0, 0.06)``, ``w ~
  U(0.25, 0.5)``): 50 grains;
* ``angular`` -- very angular fragments with re-entrant corners: the union of 2 - 3 convex
  polyhedra, each an ellipsoid of ``I/L ~ U(0.45, 0.85)``, ``S/I ~ U(0.45, 0.85)`` in a random
  orientation, centred ``U(0, 0.25) S`` from the origin, cut by 7 - 12 planes at ``U(0.55, 0.85)``
  of its support distance (deep cuts: few, large facets); where the pieces meet, the surface
  has re-entrant edges and corners (the union of solids star-shaped about the origin is
  star-shaped, of radius the largest of theirs): 40 grains.

Sizes: every grain is scaled to a mean vertex radius ``exp(N(log 5, 0.2))`` (length unit "cm",
like the embedded stones' mean radius of about 4.8). ``materials()`` returns ``{name: [TriangleMesh, ...]}``;
``write_stl(folder)`` writes the three sets as STL files (``crushed/crushed_000.stl``, ...).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

SUBDIVISIONS = 4
#: name -> (number of grains, seed)
MATERIALS = {"crushed": (60, 231), "gravel": (50, 232), "angular": (40, 233)}
UNIT = "cm"


def _sphere():
    import trimesh

    s = trimesh.creation.icosphere(subdivisions=SUBDIVISIONS)
    u = np.asarray(s.vertices, dtype=float)
    return u / np.linalg.norm(u, axis=1)[:, None], np.asarray(s.faces, dtype=np.int64)


def _rotation(rng) -> np.ndarray:
    q, r = np.linalg.qr(rng.normal(size=(3, 3)))
    q = q * np.sign(np.diag(r))
    if np.linalg.det(q) < 0:
        q[:, 0] = -q[:, 0]
    return q


def _unit_vectors(rng, n: int) -> np.ndarray:
    v = rng.normal(size=(n, 3))
    return v / np.linalg.norm(v, axis=1)[:, None]


def _axes(rng, il: tuple[float, float], si: tuple[float, float]) -> np.ndarray:
    a = rng.uniform(*il)
    return np.array([1.0, a, a * rng.uniform(*si)])


def _ellipsoid_radius(u: np.ndarray, axes: np.ndarray, rot: np.ndarray,
                      centre: np.ndarray | None = None) -> np.ndarray:
    """Radius along ``u`` (from the origin) of the ellipsoid ``rot @ diag(axes)`` centred at
    ``centre`` (the origin inside it)."""
    w = (u @ rot) / axes               # directions in the ellipsoid's frame, scaled
    c = np.zeros(3) if centre is None else (centre @ rot) / axes
    a = np.sum(w * w, axis=1)
    b = w @ c
    cc = c @ c - 1.0                   # < 0: the origin inside
    return (b + np.sqrt(b * b - a * cc)) / a


def _support(n: np.ndarray, axes: np.ndarray, rot: np.ndarray) -> np.ndarray:
    """Support distance of the centred ellipsoid along unit normals ``n``."""
    return np.linalg.norm((n @ rot) * axes, axis=1)


def _cut(u: np.ndarray, r: np.ndarray, normals: np.ndarray, dist: np.ndarray) -> np.ndarray:
    """Radius of the solid of radius ``r`` intersected with the half-spaces ``n . x <= d``
    (``d > 0``: the origin inside)."""
    dots = u @ normals.T
    with np.errstate(divide="ignore"):
        t = np.where(dots > 1e-12, dist[None, :] / dots, np.inf)
    return np.minimum(r, t.min(axis=1))


def _crushed(u, rng) -> np.ndarray:
    axes = _axes(rng, (0.40, 0.65), (0.35, 0.60))
    rot = _rotation(rng)
    r = _ellipsoid_radius(u, axes, rot)
    n = _unit_vectors(rng, int(rng.integers(10, 23)))
    r = _cut(u, r, n, rng.uniform(0.72, 0.95, len(n)) * _support(n, axes, rot))
    return r * _caps(u, rng, int(rng.integers(2, 6)), -rng.uniform(0.08, 0.20, 5), (0.3, 0.6))


def _caps(u: np.ndarray, rng, n: int, heights: np.ndarray, width: tuple[float, float]):
    """Factor ``1 + sum_j h_j exp(-(angle to c_j / w_j)^2)`` of ``n`` Gaussian caps of random
    centre ``c_j`` and width ``w_j ~ U(width)``, heights ``heights[:n]`` (< 0: dents)."""
    f = np.ones(len(u))
    for c, h in zip(_unit_vectors(rng, n), heights[:n], strict=True):
        ang = np.arccos(np.clip(u @ c, -1, 1))
        f += h * np.exp(-(ang / rng.uniform(*width)) ** 2)
    return f


def _monomials(u: np.ndarray, degree: int) -> np.ndarray:
    x, y, z = u.T
    cols = [x ** i * y ** j * z ** (d - i - j)
            for d in range(1, degree + 1) for i in range(d + 1) for j in range(d + 1 - i)]
    return np.column_stack(cols)


def _gravel(u, rng) -> np.ndarray:
    axes = _axes(rng, (0.60, 0.90), (0.55, 0.85))
    r = _ellipsoid_radius(u, axes, _rotation(rng))
    basis = _monomials(u, 4)
    p = basis @ rng.normal(size=basis.shape[1])
    p = (p - p.mean()) / p.std() * rng.uniform(0.06, 0.14)
    return r * np.exp(p) * _caps(u, rng, int(rng.integers(4, 11)), rng.normal(0, 0.06, 10),
                                 (0.25, 0.5))


def _angular(u, rng) -> np.ndarray:
    r = np.zeros(len(u))
    for _ in range(int(rng.integers(2, 4))):
        axes = _axes(rng, (0.45, 0.85), (0.45, 0.85))
        rot = _rotation(rng)
        centre = _unit_vectors(rng, 1)[0] * rng.uniform(0.0, 0.25) * axes[2]
        piece = _ellipsoid_radius(u, axes, rot, centre)
        n = _unit_vectors(rng, int(rng.integers(7, 13)))
        d = rng.uniform(0.55, 0.85, len(n)) * _support(n, axes, rot) + n @ centre
        keep = d > 0.05 * axes[2]          # planes that leave the origin well inside
        r = np.maximum(r, _cut(u, piece, n[keep], d[keep]))
    return r


_FAMILIES = {"crushed": _crushed, "gravel": _gravel, "angular": _angular}


def material(name: str) -> list:
    """The grains of material ``name`` (``MATERIALS``) as closed TriangleMesh es."""
    from grainshape.mesh import TriangleMesh

    if name not in MATERIALS:
        raise KeyError(f"unknown material {name!r}: one of {tuple(MATERIALS)}")
    count, seed = MATERIALS[name]
    u, faces = _sphere()
    rng = np.random.default_rng(seed)
    out = []
    for i in range(count):
        r = _FAMILIES[name](u, rng)
        r *= float(np.exp(rng.normal(np.log(5.0), 0.2))) / r.mean()
        out.append(TriangleMesh(u * r[:, None], faces, name=f"{name}_{i:03d}", unit=UNIT,
                                source=f"synthetic:{name}"))
    return out


def materials() -> dict:
    """``{name: [TriangleMesh, ...]}`` of the three families."""
    return {name: material(name) for name in MATERIALS}


def write_stl(folder) -> dict:
    """Write every grain as ``folder/<material>/<grain>.stl``; returns ``{name: folder}``."""
    import trimesh

    out = {}
    for name, meshes in materials().items():
        sub = Path(folder) / name
        sub.mkdir(parents=True, exist_ok=True)
        for m in meshes:
            trimesh.Trimesh(m.vertices, m.faces, process=False).export(sub / f"{m.name}.stl")
        out[name] = sub
    return out
