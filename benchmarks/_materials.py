"""Test materials unlike the embedded stones: three seeded synthetic families of closed grains.

Every grain is star-shaped about the origin: its surface is an icosphere (``SUBDIVISIONS`` = 4:
2562 vertices, 5120 triangles) whose vertex along the unit direction ``u`` is moved to the
radius ``r(u)`` of the family's solid. So every mesh is closed, watertight, outward-oriented and
free of self-intersections by construction, whatever the shape; the seeds fix every grain.

Families (``MATERIALS``; L >= I >= S the axes of the grain's own ellipsoid, ``s`` its scale):

* ``crushed`` -- flat and elongated crushed rock with facets and re-entrant edges, concave like
  real crushed aggregate (convexity about 0.87 - 0.95): 2 - 3 faceted slabs of one flat
  ellipsoid's shape, axes ``(1, I/L, I/L * S/I)``, ``I/L ~ U(0.35, 0.55)``, ``S/I ~ U(0.45,
  0.70)`` (the second and third scaled by ``U(0.75, 1)``, turned about the short axis by
  ``+-U(0.35, 0.8)`` rad and shifted in its plane by ``U(-0.6, 0.6)`` of the axes), each cut by
  8 - 15 planes of random normal at ``U(0.70, 0.92)`` of its support distance; their union
  (where the slabs cross: re-entrant edges) then gets 3 - 6 conical notches (radius factor ``1 -
  h max(0, 1 - angle / w)``, ``h ~ U(0.2, 0.4)``, ``w ~ U(0.3, 0.6)`` rad: chipped, faceted
  hollows): 60 grains;
* ``gravel`` -- smooth rounded gravel with dimples (convexity about 0.86 - 0.95, like real
  rounded gravel): the smooth union ``(r_1^8 + r_2^8)^(1/8)`` of an ellipsoid of ``I/L ~
  U(0.60, 0.90)``, ``S/I ~ U(0.55, 0.85)`` and a second lobe of its shape scaled by ``U(0.7,
  0.95)``, in a random orientation, centred at 0.85 of its own size from the origin towards a
  random direction (or nearer), times ``exp(P(u))``, ``P`` a random polynomial of degree <= 4 in
  the coordinates of ``u`` (spherical harmonics of degree <= 4) of zero mean and standard
  deviation ``U(0.06, 0.14)`` over the sphere, times 5 - 8 smooth dents (radius factor ``1 - h
  exp(-(angle / w)^2)``, ``h ~ U(0.25, 0.4)``, ``w ~ U(0.35, 0.6)`` rad): 50 grains;
* ``angular`` -- very angular fragments with re-entrant corners: the union of 2 - 3 convex
  polyhedra, each an ellipsoid of ``I/L ~ U(0.45, 0.85)``, ``S/I ~ U(0.45, 0.85)`` in a random
  orientation, centred ``U(0, 0.25) S`` from the origin, cut by 7 - 12 planes at ``U(0.55, 0.85)``
  of its support distance (deep cuts: few, large facets); where the pieces meet, the surface
  has re-entrant edges and corners (the union of solids star-shaped about the origin is
  star-shaped, of radius the largest of theirs): 40 grains.

Sizes: every grain is scaled to a mean vertex radius ``exp(N(log 5, 0.2))`` (length unit "cm",
like the embedded stones' mean radius of about 4.8). Medians [10 %, 90 % quantiles] of the
exact descriptors (tests/datasets/test_materials.py checks the medians against the stones'):

==========  =====================  =====================  =====================  =====================
material    elongation I/L         flatness S/I           sphericity             convexity
==========  =====================  =====================  =====================  =====================
stones      0.689                  0.571                  0.779                  0.878
crushed     0.587 [0.493, 0.677]   0.483 [0.391, 0.584]   0.762 [0.698, 0.799]   0.911 [0.873, 0.945]
gravel      0.806 [0.654, 0.914]   0.809 [0.670, 0.906]   0.871 [0.830, 0.913]   0.918 [0.855, 0.948]
angular     0.819 [0.743, 0.963]   0.831 [0.690, 0.944]   0.833 [0.795, 0.875]   0.862 [0.802, 0.930]
==========  =====================  =====================  =====================  =====================

``materials()`` returns ``{name: [TriangleMesh, ...]}``;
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


def _inside(centre: np.ndarray, axes: np.ndarray, rot: np.ndarray, most: float) -> np.ndarray:
    """``centre`` moved towards the origin until the origin is at most ``most`` (< 1) of the way
    to the surface of the ellipsoid ``rot @ diag(axes)`` centred there (the origin inside)."""
    reach = np.linalg.norm((centre @ rot) / axes)
    return centre * most / reach if reach > most else centre


def _turn(rot: np.ndarray, angle: float) -> np.ndarray:
    """``rot`` turned by ``angle`` about its third (short) axis."""
    c, s = np.cos(angle), np.sin(angle)
    return rot @ np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def _notches(u: np.ndarray, rng, n: int, depth: tuple[float, float],
             width: tuple[float, float]) -> np.ndarray:
    """Factor ``prod_j (1 - h_j max(0, 1 - angle to c_j / w_j))`` of ``n`` conical notches of
    random centre ``c_j``, depth ``h_j ~ U(depth)`` and width ``w_j ~ U(width)``."""
    f = np.ones(len(u))
    for c in _unit_vectors(rng, n):
        ang = np.arccos(np.clip(u @ c, -1, 1))
        f *= 1.0 - rng.uniform(*depth) * np.clip(1.0 - ang / rng.uniform(*width), 0.0, None)
    return f


def _crushed(u, rng) -> np.ndarray:
    axes = _axes(rng, (0.35, 0.55), (0.45, 0.70))
    rot = _rotation(rng)
    r = np.zeros(len(u))
    for k in range(int(rng.integers(2, 4))):
        if k == 0:
            a, rk, centre = axes, rot, np.zeros(3)
        else:
            a = axes * rng.uniform(0.75, 1.0)
            rk = _turn(rot, rng.choice([-1.0, 1.0]) * rng.uniform(0.35, 0.8))
            shift = rot @ (np.r_[rng.uniform(-0.6, 0.6, 2), 0.0] * axes)
            centre = _inside(shift, a, rk, 0.8)
        slab = _ellipsoid_radius(u, a, rk, centre)
        n = _unit_vectors(rng, int(rng.integers(8, 16)))
        d = rng.uniform(0.70, 0.92, len(n)) * _support(n, a, rk) + n @ centre
        keep = d > 0.05 * axes[2]          # planes that leave the origin well inside
        r = np.maximum(r, _cut(u, slab, n[keep], d[keep]))
    return r * _notches(u, rng, int(rng.integers(3, 7)), (0.2, 0.4), (0.3, 0.6))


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
    lobe_axes = axes * rng.uniform(0.7, 0.95)
    lobe_rot = _rotation(rng)
    centre = _inside(_unit_vectors(rng, 1)[0] * axes, lobe_axes, lobe_rot, 0.85)
    lobe = _ellipsoid_radius(u, lobe_axes, lobe_rot, centre)
    r = (r ** 8 + lobe ** 8) ** 0.125     # smooth union: no edge where the lobes meet
    basis = _monomials(u, 4)
    p = basis @ rng.normal(size=basis.shape[1])
    p = (p - p.mean()) / p.std() * rng.uniform(0.06, 0.14)
    return r * np.exp(p) * _caps(u, rng, int(rng.integers(5, 9)), -rng.uniform(0.25, 0.4, 8),
                                 (0.35, 0.6))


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
