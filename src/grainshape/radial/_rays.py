"""Radial distances of a closed mesh along unit directions: ray casting, two engines.

For each unit direction ``d`` the radial distance is the distance from the origin to the
**outermost** crossing of the half-line ``origin + t d, t > 0`` with the surface
(docs/architecture.md, "Non-star fraction"); the ray is flagged ``multiple`` when it also crosses
the surface closer to the origin (by more than ``tolerance`` times the bounding radius).

Engines (both return float64 distances that agree to rounding):

``"embree"``
    Intel Embree through :mod:`embreex` (float32 BVH). Two first-hit queries per direction: from
    ``origin + R d`` (``R`` above the bounding radius) towards the origin, whose first hit is the
    outermost crossing, and from the origin outwards, whose first hit is the innermost one. The
    triangles Embree reports are then refined in float64: the ray is intersected exactly
    (Moller-Trumbore) with the reported triangle and the triangles sharing a vertex with it, and
    the valid hit nearest to Embree's estimate is kept, so the result does not carry float32
    error. The rare rays Embree misses although they cross the surface (through a vertex or
    along an edge, where its float32 test is not watertight) are recast with the numpy engine.
    Building the scene for millions of faces takes seconds; :class:`RayScene` keeps it, and
    then 10,000 directions take milliseconds.
``"numpy"``
    Pure numpy / scipy fallback without a rays x faces product. Each triangle's radial projection
    is the spherical triangle of its corner directions, which lies inside the cap centred on
    their normalised mean with the largest corner angle as radius (when that radius is below
    90 degrees; otherwise every direction is a candidate). Candidate (ray, triangle) pairs come
    from :class:`scipy.spatial.cKDTree` ball queries: a tree of the cap centres queried once per
    ray for the 99 % of triangles with the smallest caps, a tree of the directions queried once
    per triangle for the rest; a vectorised Moller-Trumbore test then runs on the candidate pairs
    only, in chunks.
``"auto"``
    ``"embree"`` when :mod:`embreex` imports, else ``"numpy"``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..errors import ParameterError, StarShapeError
from ..mesh import TriangleMesh

__all__ = ["RaySample", "RayScene", "cast_radii", "ENGINES"]

ENGINES = ("auto", "embree", "numpy")
#: Barycentric slack of the exact ray-triangle test (rays through edges and vertices hit).
_BARY_EPS = 1e-10
#: Candidate (ray, triangle) pairs tested at once by the numpy engine.
_PAIR_CHUNK = 1 << 20
#: Triangles whose caps are queried at once by the numpy engine.
_TRI_CHUNK = 1 << 19


@dataclass(frozen=True, eq=False)
class RaySample:
    """Radial distances of one surface along M directions.

    Attributes
    ----------
    radii : (M,) float64 array
        Distance from the origin to the outermost crossing along each direction.
    multiple : (M,) bool array
        True where the ray crosses the surface more than once (the surface is not star-shaped
        from the origin in that direction).
    first : (M,) float64 array
        Distance to the innermost crossing (equal to ``radii`` where ``multiple`` is False, up to
        the tolerance).
    engine : str
        Engine that produced the sample, ``"embree"`` or ``"numpy"``.
    """

    radii: np.ndarray
    multiple: np.ndarray
    first: np.ndarray
    engine: str

    def __post_init__(self):
        for name in ("radii", "multiple", "first"):
            getattr(self, name).setflags(write=False)

    @property
    def non_star_fraction(self) -> float:
        """Share of the directions whose ray crosses the surface more than once."""
        return float(np.mean(self.multiple)) if len(self.multiple) else 0.0


def _as_unit_directions(directions) -> np.ndarray:
    d = getattr(directions, "directions", directions)
    d = np.asarray(d, dtype=np.float64)
    if d.ndim != 2 or d.shape[1] != 3 or len(d) == 0:
        raise ParameterError(f"`directions` must be a (M, 3) array with M >= 1, got shape {d.shape}")
    if not np.all(np.isfinite(d)):
        raise ParameterError("`directions` must be finite, got NaN or infinite values")
    norm = np.linalg.norm(d, axis=1)
    if np.any(np.abs(norm - 1.0) > 1e-6):
        bad = int(np.sum(np.abs(norm - 1.0) > 1e-6))
        raise ParameterError(f"`directions` must be unit vectors, got {bad} of norm far from 1")
    return d / norm[:, None]


def _label(mesh: TriangleMesh) -> str:
    return mesh.name or mesh.source or "grain"


def _moller_trumbore(d: np.ndarray, a: np.ndarray, b: np.ndarray, c: np.ndarray):
    """Exact hits of rays ``t d`` (from the origin) with triangles (a, b, c), pair by pair.

    All inputs (..., 3). Returns ``t`` (...,) and ``valid`` (...,): the line crosses the triangle
    (with barycentric slack) at ``t > 0``.
    """
    e1 = b - a
    e2 = c - a
    p = np.cross(d, e2)
    det = np.einsum("...i,...i->...", e1, p)
    ok = np.abs(det) > 1e-300
    inv = np.where(ok, 1.0 / np.where(ok, det, 1.0), 0.0)
    s = -a
    u = np.einsum("...i,...i->...", s, p) * inv
    q = np.cross(s, e1)
    v = np.einsum("...i,...i->...", d, q) * inv
    t = np.einsum("...i,...i->...", e2, q) * inv
    valid = (ok & (u >= -_BARY_EPS) & (v >= -_BARY_EPS) & (u + v <= 1.0 + _BARY_EPS)
             & (t > 0.0))
    return t, valid


def _caps(tri: np.ndarray):
    """Bounding caps of the radial projections of triangles (T, 3, 3): centres (T, 3), chords (T,).

    The chord is ``2 sin(angle / 2)`` of the cap's angular radius (plus a small margin), or 2.5
    (every direction) when the cap is not convex (radius >= 90 degrees) or undefined.
    """
    norms = np.linalg.norm(tri, axis=2)                                   # (T, 3)
    u = tri / norms[..., None]
    centre = u.sum(axis=1)
    cn = np.linalg.norm(centre, axis=1)
    safe = cn > 1e-12
    centre = np.where(safe[:, None], centre / np.where(safe, cn, 1.0)[:, None], [0.0, 0.0, 1.0])
    cos_min = np.min(np.einsum("tki,ti->tk", u, centre), axis=1)
    angle = np.arccos(np.clip(cos_min, -1.0, 1.0)) + 1e-7
    chord = np.where(safe & (angle < 0.5 * np.pi), 2.0 * np.sin(0.5 * angle), 2.5)
    return centre, chord


def _flatten(lists) -> tuple[np.ndarray, np.ndarray]:
    """Object array of index lists -> (owner index, item) pairs."""
    counts = np.fromiter((len(x) for x in lists), dtype=np.int64, count=len(lists))
    if not counts.any():
        return np.zeros(0, dtype=np.int64), np.zeros(0, dtype=np.int64)
    items = np.concatenate([np.asarray(x, dtype=np.int64) for x in lists if len(x)])
    return np.repeat(np.arange(len(lists)), counts), items


def _candidate_pairs(d: np.ndarray, ray_tree, tri: np.ndarray):
    """(ray index, triangle index) pairs whose ray may hit the triangle (cap test).

    Triangles with caps up to the 99th-percentile chord are found from the rays (one tree of cap
    centres, one ball query per ray with that chord); the few larger ones query the rays
    themselves. Either way Python handles one list per ray or per large triangle, never one
    per pair.
    """
    from scipy.spatial import cKDTree

    centre, chord = _caps(tri)
    limit = float(np.quantile(chord, 0.99)) if len(chord) > 200 else -1.0
    small = np.flatnonzero(chord <= limit)
    large = np.flatnonzero(chord > limit)
    rays, tris = [], []
    if small.size:
        tree = cKDTree(centre[small])
        owner, item = _flatten(tree.query_ball_point(d, limit, return_sorted=False))
        keep = chord[small[item]] >= np.linalg.norm(d[owner] - centre[small[item]], axis=1)
        rays.append(owner[keep])
        tris.append(small[item[keep]])
    if large.size:
        owner, item = _flatten(ray_tree.query_ball_point(centre[large], chord[large],
                                                         return_sorted=False))
        rays.append(item)
        tris.append(large[owner])
    return np.concatenate(rays), np.concatenate(tris)


def _numpy_engine(v: np.ndarray, faces: np.ndarray, d: np.ndarray):
    from scipy.spatial import cKDTree

    m = len(d)
    outer = np.full(m, -np.inf)
    inner = np.full(m, np.inf)
    ray_tree = cKDTree(d)
    for start in range(0, len(faces), _TRI_CHUNK):
        tri = v[faces[start:start + _TRI_CHUNK]]                          # (T, 3, 3)
        rays, tris = _candidate_pairs(d, ray_tree, tri)
        for p in range(0, len(rays), _PAIR_CHUNK):
            r, k = rays[p:p + _PAIR_CHUNK], tris[p:p + _PAIR_CHUNK]
            t, valid = _moller_trumbore(d[r], tri[k, 0], tri[k, 1], tri[k, 2])
            r, t = r[valid], t[valid]
            np.maximum.at(outer, r, t)
            np.minimum.at(inner, r, t)
    return outer, inner


def _vertex_faces(faces: np.ndarray, n_vertices: int):
    """CSR table of the faces around each vertex: (offsets (V+1,), face ids)."""
    flat = faces.ravel()
    order = np.argsort(flat, kind="stable")
    counts = np.bincount(flat, minlength=n_vertices)
    offsets = np.concatenate([[0], np.cumsum(counts)])
    return offsets, order // 3


def _refine(v, faces, d, hit_face, estimate, table):
    """Float64 distances along ``d`` (K, 3) at the Embree hit faces (K,), estimates (K,).

    The reported face is tested exactly first; only the rays it does not contain in float64
    (hits within float32 error of an edge) search the faces around its corners.
    """
    tri = v[faces[hit_face]]
    t, valid = _moller_trumbore(d, tri[:, 0], tri[:, 1], tri[:, 2])
    close = valid & (np.abs(t - estimate) < 1e-3 * (1.0 + np.abs(estimate)))
    out = t.copy()
    rest = np.flatnonzero(~close)
    if rest.size:
        out[rest] = _refine_around(v, faces, d[rest], hit_face[rest], estimate[rest], table)
    return out


class _LazyTable:
    """The vertex -> faces table, built on first use (most casts never need it)."""

    def __init__(self, faces: np.ndarray, n_vertices: int):
        self.faces, self.n_vertices, self.value = faces, n_vertices, None

    def get(self):
        if self.value is None:
            self.value = _vertex_faces(self.faces, self.n_vertices)
        return self.value


def _refine_around(v, faces, d, hit_face, estimate, table):
    """Exact hit nearest to the estimate among the faces sharing a corner with the hit face."""
    offsets, around = table.get()
    corners = faces[hit_face]                                             # (K, 3)
    start = offsets[corners]
    count = offsets[corners + 1] - start                                  # (K, 3)
    width = int(count.max()) if count.size else 0
    slot = np.arange(width)
    idx = start[..., None] + slot                                         # (K, 3, W)
    present = slot < count[..., None]
    cand = np.where(present, around[np.where(present, idx, 0)], -1).reshape(len(d), -1)
    cand = np.concatenate([hit_face[:, None], cand], axis=1)              # (K, 1 + 3W)
    live = cand >= 0
    ci = np.where(live, cand, 0)
    tri = v[faces[ci]]                                                    # (K, C, 3, 3)
    dd = np.broadcast_to(d[:, None, :], ci.shape + (3,))
    t, valid = _moller_trumbore(dd, tri[..., 0, :], tri[..., 1, :], tri[..., 2, :])
    valid &= live
    gap = np.where(valid, np.abs(t - estimate[:, None]), np.inf)
    best = np.argmin(gap, axis=1)
    rows = np.arange(len(d))
    found = np.isfinite(gap[rows, best])
    # Fallback (no exact hit around the reported face): plane of the reported face.
    t0 = t[:, 0]
    plane = np.isfinite(t0) & (t0 > 0) & (np.abs(t0 - estimate) < 1e-3 * (1.0 + np.abs(estimate)))
    return np.where(found, t[rows, best], np.where(plane, t0, estimate))


def _embree_scene(v: np.ndarray, faces: np.ndarray):
    """An Embree scene of the triangles ``v[faces]`` (float32 copies; BVH built at first query)."""
    from embreex import mesh_construction, rtcore_scene

    scene = rtcore_scene.EmbreeScene()
    mesh_construction.TriangleMesh(scene, v.astype(np.float32), faces.astype(np.int32))
    return scene


def _embree_engine(scene, v: np.ndarray, faces: np.ndarray, d: np.ndarray, bound: float,
                   table: _LazyTable):
    m = len(d)
    far = np.full(m, bound, dtype=np.float32)
    d32 = d.astype(np.float32)
    inward = scene.run((d * bound).astype(np.float32), -d32, dists=far.copy(), output=1)
    outward = scene.run(np.zeros((m, 3), dtype=np.float32), d32, dists=far.copy(), output=1)
    hit_in = np.asarray(inward["primID"], dtype=np.int64)
    hit_out = np.asarray(outward["primID"], dtype=np.int64)
    outer = np.full(m, -np.inf)
    inner = np.full(m, np.inf)
    ok = hit_in >= 0
    if ok.any():
        est = bound - np.asarray(inward["tfar"], dtype=np.float64)[ok]
        outer[ok] = _refine(v, faces, d[ok], hit_in[ok], est, table)
    ok = hit_out >= 0
    if ok.any():
        est = np.asarray(outward["tfar"], dtype=np.float64)[ok]
        inner[ok] = _refine(v, faces, d[ok], hit_out[ok], est, table)
    return outer, inner


def _embree_available() -> bool:
    try:
        import embreex.rtcore_scene  # noqa: F401
    except ImportError:
        return False
    return True


class RayScene:
    """A mesh prepared for ray casting, reusable for any number of direction sets.

    Everything :func:`cast_radii` would rebuild on each call is kept: the mask of the vertices
    used by faces, the vertex -> faces table of the float64 refinement (built on first need), and
    for the ``"embree"`` engine the Embree scene with its BVH (built at the first cast). The
    scene is built in coordinates relative to the ray origin (so that its float32 rounding does
    not depend on where the grain sits); casting from another ``origin`` than the previous cast
    rebuilds it. Results are bit-identical to :func:`cast_radii` with the same arguments.

    Parameters
    ----------
    mesh : TriangleMesh
        Closed surface (its arrays are read-only, so the prepared state stays valid).
    engine : {"auto", "embree", "numpy"}
        See the module docstring; ``"auto"`` is resolved here (attribute ``engine``).

    Raises
    ------
    ParameterError
        ``mesh`` is not a TriangleMesh, or ``engine`` is unknown or not installed.
    StarShapeError
        The mesh has no faces.

    Examples
    --------
    >>> scene = RayScene(mesh)                                          # doctest: +SKIP
    >>> b1 = scene.cast(constant_step(46, 90)).radii                    # doctest: +SKIP
    >>> b2 = scene.cast(repulsion(500)).radii                           # doctest: +SKIP

    Not safe to share between threads that cast from different origins.
    """

    def __init__(self, mesh: TriangleMesh, *, engine: str = "auto"):
        if not isinstance(mesh, TriangleMesh):
            raise ParameterError(f"`mesh` must be a TriangleMesh, got {type(mesh).__name__}")
        if not isinstance(engine, str) or engine not in ENGINES:
            raise ParameterError(f"`engine` must be one of {ENGINES}, got {engine!r}")
        if len(mesh.faces) == 0:
            raise StarShapeError(_label(mesh), "has no faces to cast rays on")
        if engine == "auto":
            engine = "embree" if _embree_available() else "numpy"
        elif engine == "embree" and not _embree_available():
            raise ParameterError("`engine` 'embree' needs the embreex package, which is not "
                                 "installed")
        self.mesh = mesh
        self.engine = engine
        used = np.zeros(len(mesh.vertices), dtype=bool)
        used[mesh.faces.ravel()] = True
        self._used = used
        self._table = _LazyTable(mesh.faces, len(mesh.vertices))
        # State for the origin of the last cast: key, shifted vertices, bound, Embree scene.
        self._origin = None
        self._v = None
        self._bound = 0.0
        self._embree = None

    def __repr__(self) -> str:
        return (f"RayScene({_label(self.mesh)!r}, {len(self.mesh.faces)} faces, "
                f"engine={self.engine!r})")

    def _prepare(self, o: np.ndarray):
        key = tuple(o.tolist())
        if key == self._origin:
            return
        v = self.mesh.vertices - o
        dist = np.linalg.norm(v[self._used], axis=1)
        bound = float(dist.max())
        if dist.min() <= 1e-12 * bound:
            raise StarShapeError(_label(self.mesh), f"a vertex lies at the ray origin {o.tolist()}")
        self._origin, self._v, self._bound, self._embree = None, v, bound, None
        if self.engine == "embree":
            self._embree = _embree_scene(v, self.mesh.faces)
        self._origin = key

    def cast(self, directions, *, origin=(0.0, 0.0, 0.0), tolerance: float = 1e-6) -> RaySample:
        """Distance from ``origin`` to the outermost crossing of the surface along each direction:
        :func:`cast_radii` of this scene's mesh with its engine, without building the scene again
        (``directions``, ``origin``, ``tolerance``, the :class:`RaySample` returned and the
        errors raised are those of :func:`cast_radii`, documented there).
        """
        if not (isinstance(tolerance, (int, float)) and np.isfinite(tolerance) and tolerance >= 0):
            raise ParameterError(f"`tolerance` must be a finite number >= 0, got {tolerance!r}")
        d = _as_unit_directions(directions)
        o = np.asarray(origin, dtype=np.float64)
        if o.shape != (3,) or not np.all(np.isfinite(o)):
            raise ParameterError(f"`origin` must be 3 finite coordinates, got {origin!r}")
        self._prepare(o)
        v, bound, faces = self._v, self._bound, self.mesh.faces
        if self.engine == "embree":
            outer, inner = _embree_engine(self._embree, v, faces, d, 1.05 * bound + 1e-9,
                                          self._table)
            lost = ~np.isfinite(outer) | ~np.isfinite(inner)
            if lost.any():
                # Embree's float32 test is not watertight: a ray through a vertex or along an
                # edge can slip between the triangles. Those rays go to the exact numpy engine.
                outer[lost], inner[lost] = _numpy_engine(v, faces, d[lost])
        else:
            outer, inner = _numpy_engine(v, faces, d)
        missed = ~np.isfinite(outer) | ~np.isfinite(inner)
        if missed.any():
            raise StarShapeError(
                _label(self.mesh),
                f"{int(missed.sum())} of {len(d)} rays from {o.tolist()} miss the surface: the "
                "ray origin is outside the grain (or the surface has holes)")
        inner = np.minimum(inner, outer)
        multiple = inner < outer - tolerance * bound
        return RaySample(radii=outer, multiple=multiple, first=inner, engine=self.engine)


def cast_radii(mesh: TriangleMesh, directions, *, origin=(0.0, 0.0, 0.0), engine: str = "auto",
               tolerance: float = 1e-6) -> RaySample:
    """Distance from ``origin`` to the outermost crossing of the surface along each direction.

    Builds a :class:`RayScene` and casts once; to cast several direction sets on the same mesh
    (B1 and B2, or a benchmark loop), build the :class:`RayScene` once and call its ``cast``,
    which skips the scene construction (most of the time on large meshes).

    Parameters
    ----------
    mesh : TriangleMesh
        Closed surface.
    directions : (M, 3) array_like or DirectionSet
        Unit directions.
    origin : (3,) array_like
        Start of the rays (the centroid for aligned grains, i.e. the origin).
    engine : {"auto", "embree", "numpy"}
        See the module docstring.
    tolerance : float
        A ray is ``multiple`` when its innermost crossing is closer than its outermost one by
        more than ``tolerance`` times the bounding radius of the mesh about ``origin``.

    Returns
    -------
    RaySample
        ``radii (M,)``, ``multiple (M,)``, ``first (M,)``, ``engine``.

    Raises
    ------
    StarShapeError
        Some rays miss the surface (the origin is outside the grain, or the surface has holes);
        the message names the grain and the number of rays that missed. Also when a vertex lies
        at the origin.
    ParameterError
        Bad directions, origin, engine or tolerance.
    """
    return RayScene(mesh, engine=engine).cast(directions, origin=origin, tolerance=tolerance)
