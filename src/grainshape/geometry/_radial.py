"""Batched descriptors of radial meshes that share one triangulation (fast path of
:func:`grainshape.geometry.radial_properties`).

Grain ``g`` has the vertices ``x_i = r_gi d_i`` (unit directions ``d_i``) on the triangulation
``(a, b, c)`` of the direction set. Every quantity is a polynomial in the radii whose
coefficients depend on the directions only; they are computed once per call (:class:`Topology`)
and the per-grain work is a few array passes over ``(F, g)`` blocks of grains (``F`` faces,
``g`` grains of a chunk, radii stored direction-major so that gathering a corner is a row copy):

* volume ``V = sum_f J_f / 6`` with ``J_f = r_a r_b r_c det(d_a, d_b, d_c)``;
* area ``A = sum_f |n_f| / 2`` with the doubled normal
  ``n_f = r_b r_c (d_b x d_c) + r_c r_a (d_c x d_a) + r_a r_b (d_a x d_b)`` (one batched
  ``(3, 3) @ (3, g)`` product per face);
* first and second volume moments (docs/architecture.md, "Definitions";
  :mod:`grainshape.geometry._mass`): ``∫ x dV = sum_f J_f (r_a d_a + r_b d_b + r_c d_c) / 24``
  and ``∫ x x^T dV = sum_f J_f (2 sum_k r_k^2 d_k d_k^T + sum_{k<l} r_k r_l (d_k d_l^T +
  d_l d_k^T)) / 120`` as matrix products ``(3 or 6, F) @ (F, g)``; covariance about the
  centroid, batched ``eigh`` of ``(g, 3, 3)`` for the principal axes;
* extents: ranges of ``r_i (d_i . e_k)`` over the vertices for each principal axis ``e_k`` (the
  centroid cancels in a range, the axis signs do not matter);
* convexity: a grain none of whose edges is reflex is convex (:meth:`Kernel._no_reflex_edge`):
  its hull is the radial mesh itself and its convexity is exactly 1, without a hull. The other
  grains (all real and generated ballast grains: they have concave edges) go to
  :func:`grainshape.geometry._hull.radial_hull_volumes`, a whole block at a time (compiled
  Quickhull loops with numba, about 0.15 ms of CPU per generated grain of 500 vertices; Qhull,
  about 0.7 ms, without numba), serially or in worker processes.

* volume and area: when numba is installed (optional), one compiled pass over the faces
  accumulates both for every grain of the chunk (:func:`_volume_area_loops`, no ``(F, g)``
  temporaries), whatever the selection (so every selection gives the same numbers); without
  numba, or with ``GRAINSHAPE_NO_NUMBA=1`` in the environment, the numpy passes above. The two
  agree to a few ulps (another summation order).

These are the tetrahedron sums of :mod:`grainshape.geometry._kernel` written as polynomials in
the radii: the determinants, pair coefficients, factors and the covariance about the centroid come
from the kernel. Every result agrees with trimesh's mass properties and Qhull, one grain at a
time, to about 1e-14 relative (tests/geometry/test_radial_fast.py).
"""

from __future__ import annotations

import functools
from dataclasses import dataclass

import numpy as np

from .._jit import compile_loops
from . import _kernel

#: An edge is reflex when its orientation determinant exceeds this times the sum of the
#: magnitudes of the four terms of its expansion (about 10x the rounding bound of the sum).
EDGE_TOLERANCE = 2e-14

_PAIRS = _kernel.SYM          # xx yy zz xy xz yz


@dataclass(frozen=True, eq=False)
class Topology:
    """Constant per-direction-set coefficients of the radial-mesh polynomials.

    Attributes
    ----------
    directions : (M, 3) float64 array
    faces : (F, 3) int64 array
        Corners ``a, b, c`` of each face, outward.
    det : (F,) float64 array
        ``det(d_a, d_b, d_c)``.
    cross : (F, 3, 3) float64 array
        ``cross[f, :, 0] = d_b x d_c``, ``[:, :, 1] = d_c x d_a``, ``[:, :, 2] = d_a x d_b``.
    first : (3, 3F) float64 array
        ``[d_a^T, d_b^T, d_c^T]``: ``24 ∫ x dV = first @ [J r_a; J r_b; J r_c]``.
    second : (6, 6F) float64 array
        Coefficients of the six products ``r_a^2, r_b^2, r_c^2, r_a r_b, r_a r_c, r_b r_c``
        (blocks of ``F`` columns) in ``120 ∫ x x^T dV / J`` (rows xx yy zz xy xz yz).
    edges : (E, 4) int64 array
        Each undirected edge once: ``(a, b, c, e)`` with faces ``(a, b, c)`` and ``(b, a, e)``.
    edge_det : (E, 4) float64 array
        ``det(d_b, d_c, d_e), det(d_a, d_c, d_e), det(d_a, d_b, d_e), det(d_a, d_b, d_c)``:
        the orientation ``det(x_b - x_a, x_c - x_a, x_e - x_a)`` of an edge is
        ``r_b r_c r_e K0 - r_a r_c r_e K1 + r_a r_b r_e K2 - r_a r_b r_c K3``.
    tiling : bool
        True when the faces tile the sphere once (closed 2-manifold, every ``det > 0``, solid
        angles summing to ``4 pi``): radial meshes are then embedded spheres, star-shaped about
        the origin, and the convexity shortcut is valid.
    """

    directions: np.ndarray
    faces: np.ndarray
    det: np.ndarray
    cross: np.ndarray
    first: np.ndarray
    second: np.ndarray
    edges: np.ndarray
    edge_det: np.ndarray
    tiling: bool


def _det3(a: np.ndarray, b: np.ndarray, c: np.ndarray) -> np.ndarray:
    """det[a, b, c] of (n, 3) row-major arrays (:func:`grainshape.geometry._kernel.det3`)."""
    return _kernel.det3(a.T, b.T, c.T)


def _edges(faces: np.ndarray, m: int) -> tuple[np.ndarray, bool]:
    """(E, 4) edges ``(a, b, c, e)`` and whether every directed edge has exactly one twin."""
    a, b, c = faces[:, 0], faces[:, 1], faces[:, 2]
    start = np.concatenate([a, b, c])
    end = np.concatenate([b, c, a])
    opposite = np.concatenate([c, a, b])
    key = start * m + end
    order = np.argsort(key, kind="stable")
    sorted_key = key[order]
    unique = len(np.unique(sorted_key)) == len(key)
    twin_key = end * m + start
    pos = np.clip(np.searchsorted(sorted_key, twin_key), 0, len(key) - 1)
    found = sorted_key[pos] == twin_key
    manifold = bool(unique and found.all())
    keep = (start < end) & found
    twin = order[pos[keep]]
    edges = np.stack([start[keep], end[keep], opposite[keep], opposite[twin]], axis=1)
    return edges.astype(np.int64), manifold


def topology(directions: np.ndarray, faces: np.ndarray) -> Topology:
    """Coefficients of :class:`Topology` for checked ``directions (M, 3)``, ``faces (F, 3)``
    (the last few direction sets are kept: building one takes about 0.1 s)."""
    d = np.ascontiguousarray(directions, dtype=np.float64)
    f = np.ascontiguousarray(faces, dtype=np.int64)
    return _topology(d.tobytes(), d.shape, f.tobytes(), f.shape)


@functools.lru_cache(maxsize=4)
def _topology(d_bytes: bytes, d_shape, f_bytes: bytes, f_shape) -> Topology:
    directions = np.frombuffer(d_bytes, dtype=np.float64).reshape(d_shape)
    faces = np.frombuffer(f_bytes, dtype=np.int64).reshape(f_shape)
    return _build_topology(directions, faces)


def _build_topology(directions: np.ndarray, faces: np.ndarray) -> Topology:
    d = directions
    da, db, dc = d[faces[:, 0]], d[faces[:, 1]], d[faces[:, 2]]
    c_bc, c_ca, c_ab = np.cross(db, dc), np.cross(dc, da), np.cross(da, db)
    det = _det3(da, db, dc)
    cross = np.stack([c_bc, c_ca, c_ab], axis=2)
    corners = (da, db, dc)
    first = np.ascontiguousarray(np.concatenate([x.T for x in corners], axis=1))   # (3, 3F)
    # coefficient of r_k r_h in Q (the kernel's pair coefficients), rows k h in _PAIRS order
    second = np.stack([_kernel.pair_coefficients(corners[k], corners[h]) for k, h in _PAIRS])
    second = np.ascontiguousarray(second.transpose(1, 0, 2).reshape(6, 6 * len(faces)))
    edges, manifold = _edges(faces, len(d))
    ea, eb, ec, ee = (d[edges[:, k]] for k in range(4))
    edge_det = np.stack([_det3(eb, ec, ee), _det3(ea, ec, ee), _det3(ea, eb, ee),
                         _det3(ea, eb, ec)], axis=1)
    tiling = False
    if manifold and len(edges) * 2 == 3 * len(faces) and (det > 0).all():
        denom = 1.0 + np.einsum("ij,ij->i", da, db) + np.einsum("ij,ij->i", db, dc) \
            + np.einsum("ij,ij->i", dc, da)
        omega = 2.0 * np.arctan2(det, denom)          # Van Oosterom-Strackee solid angles
        tiling = bool(abs(omega.sum() - 4.0 * np.pi) < 1e-9)
    return Topology(directions=d, faces=faces, det=det, cross=cross, first=first,
                    second=second, edges=edges, edge_det=edge_det, tiling=tiling)


@dataclass
class ChunkResult:
    """Per-grain results of one chunk (entries not asked for are None)."""

    volume: np.ndarray | None = None
    area: np.ndarray | None = None
    extents: np.ndarray | None = None
    convex: np.ndarray | None = None


class Kernel:
    """The chunk computations for blocks of ``g`` grains, with work arrays allocated once.

    Every temporary of a chunk is written into these buffers (``out=``): fresh arrays of
    this size (hundreds of kB) would each cost page faults, which took more time than the
    arithmetic. About ``(20 F + 3 M) g`` floats in all (``F`` faces, ``M`` directions):
    10 MB for 64 grains on 500 directions.
    """

    def __init__(self, top: Topology, g: int):
        self.top = top
        self.g = g
        nf, ne, m = len(top.faces), len(top.edges), len(top.directions)
        self._face = np.empty((5, nf, g))           # r_a, r_b, r_c, J, scratch
        self._products = np.empty((nf, 3, g))       # r_b r_c, r_c r_a, r_a r_b
        self._normals = np.empty((nf, 3, g))
        self._jr = None                             # (9, F, g), on first use (extents)
        self._proj = None                           # (g, 3, M)
        self._sizes = (nf, ne, m)
        self._ones = np.ones(nf)

    def measure(self, rt: np.ndarray, *, volume: bool, area: bool, extents: bool,
                convex: bool) -> ChunkResult:
        """Descriptors of the ``g`` grains of one chunk.

        Parameters
        ----------
        rt : (M, g) float64 array
            Radii, direction-major (the transpose of the usual ``(g, M)``), C-contiguous.
        volume, area, extents, convex : bool
            What to compute; ``extents`` needs the volume, which is then computed as well.

        Returns
        -------
        ChunkResult
            ``volume (g,)``, ``area (g,)``, ``extents (g, 3)`` (unsorted, along the principal
            axes), ``convex (g,)`` bool (no reflex edge; only when ``top.tiling``).
        """
        top = self.top
        out = ChunkResult()
        jit = _jit_kernel() if (volume or area or extents) else None
        f = top.faces
        ra, rb, rc, j, _ = self._face
        if jit is not None:
            # volume and area of every selection from the same compiled pass: the same numbers
            # whatever else is asked for
            vol, ar = np.empty(rt.shape[1]), np.empty(rt.shape[1])
            jit(rt, f, top.det, top.cross, vol, ar)
            out.volume = vol if (volume or extents) else None
            out.area = ar if area else None
            if extents:
                for col, r in enumerate((ra, rb, rc)):
                    np.take(rt, f[:, col], axis=0, out=r, mode="clip")
                np.multiply(ra, rb, out=j)
                j *= rc
                j *= top.det[:, None]                                # J_f
                out.extents = self._extents(rt, vol)
            if convex and top.tiling:
                out.convex = self._no_reflex_edge(rt)
            return out
        np.take(rt, f[:, 0], axis=0, out=ra, mode="clip")
        np.take(rt, f[:, 1], axis=0, out=rb, mode="clip")
        np.take(rt, f[:, 2], axis=0, out=rc, mode="clip")
        pr = self._products
        np.multiply(ra, rb, out=pr[:, 2])
        if area:
            np.multiply(rb, rc, out=pr[:, 0])
            np.multiply(rc, ra, out=pr[:, 1])
        if volume or extents:
            np.multiply(pr[:, 2], rc, out=j)                         # r_a r_b r_c (F, g)
            out.volume = _kernel.volume_of(top.det @ j)              # BLAS sums over faces
            if extents:
                j *= top.det[:, None]                                # J_f
        if area:
            n = np.matmul(top.cross, pr, out=self._normals)          # (F, 3, g) doubled normals
            norm = np.einsum("fkg,fkg->fg", n, n, out=self._face[4])
            np.sqrt(norm, out=norm)
            out.area = _kernel.area_of(self._ones @ norm)
        if extents:
            out.extents = self._extents(rt, out.volume)
        if convex and top.tiling:
            out.convex = self._no_reflex_edge(rt)
        return out

    def _extents(self, rt: np.ndarray, volume: np.ndarray) -> np.ndarray:
        top = self.top
        nf, _, m = self._sizes
        ra, rb, rc, j, _ = self._face
        if self._jr is None:
            self._jr = np.empty((9, nf, self.g))
            self._proj = np.empty((self.g, 3, m))
        jr = self._jr
        for k, r in enumerate((ra, rb, rc)):
            np.multiply(j, r, out=jr[k])                             # J r_k
        # J r_a^2, J r_b^2, J r_c^2, J r_a r_b, J r_a r_c, J r_b r_c (order of _PAIRS)
        for k, (x, y) in enumerate(((0, ra), (1, rb), (2, rc), (0, rb), (0, rc), (1, rc)),
                                   start=3):
            np.multiply(jr[x], y, out=jr[k])
        # products of (3 or 6, F) blocks by (F, g) terms: one large (6, 6F) @ (6F, g) product
        # would be faster in principle, but OpenBLAS then starts threads, which cost far more
        # than they save on a busy machine (measured: 5 ms instead of 6 x 0.06 ms)
        m1 = _kernel.first_of(sum(top.first[:, k * nf:(k + 1) * nf] @ jr[k] for k in range(3)))
        m2 = _kernel.second_of(sum(top.second[:, k * nf:(k + 1) * nf] @ jr[3 + k]
                                   for k in range(6)))
        cov = _kernel.central_second_moments(volume, m1.T / volume[:, None], m2.T)
        _, axes = np.linalg.eigh(cov)                                # columns = axes
        proj = np.matmul(axes.transpose(0, 2, 1), top.directions.T, out=self._proj)
        proj *= rt.T[:, None, :]                                     # (g, 3, M): r_i d_i . e_k
        return proj.max(axis=2) - proj.min(axis=2)

    def _no_reflex_edge(self, rt: np.ndarray) -> np.ndarray:
        """(g,) True for the grains none of whose edges is reflex.

        The mesh is then convex. With no reflex edge, the Gauss map of the surface (smoothed
        along edges and around vertices) preserves the orientation everywhere: the image of
        each vertex is a spherical polygon of face normals turning one way. Its degree is that
        of any closed surface of genus 0, ``chi / 2 = 1`` (Hopf), so it covers the sphere
        exactly once: the image of every vertex winds once, i.e. every vertex is locally
        convex, and a closed, connected, locally convex surface bounds a convex body
        (Tietze-Nakajima). The property test ``test_no_reflex_edge_means_convex`` checks it
        against Qhull. Edges flat within the rounding bound (:data:`EDGE_TOLERANCE`) count as
        convex: the hull volume then differs from the mesh volume by round-off.

        Every 32nd edge is tested first; only the grains without a reflex edge among them
        (rare for real grains) are tested on all edges.
        """
        top = self.top
        convex = ~_any_reflex(rt, top.edges[::32], top.edge_det[::32])
        left = np.flatnonzero(convex)
        if len(left):
            convex[left] = ~_any_reflex(np.ascontiguousarray(rt[:, left]), top.edges,
                                        top.edge_det)
        return convex


def _volume_area_loops(rt, faces, det, cross, volume, area):
    """Volume and area of the ``g`` radial meshes of ``rt (M, g)``, into ``volume, area (g,)``.

    One pass over the faces; the inner loop runs over the grains (contiguous in ``rt``), so it
    vectorises once compiled by numba (:func:`_jit_kernel`). Pure Python otherwise: far too slow
    to be called uncompiled except on tiny inputs (the tests do, to check the arithmetic).
    """
    g = rt.shape[1]
    for k in range(g):
        volume[k] = 0.0
        area[k] = 0.0
    for f in range(faces.shape[0]):
        a, b, c = faces[f, 0], faces[f, 1], faces[f, 2]
        dt = det[f]
        x0, x1, x2 = cross[f, 0, 0], cross[f, 0, 1], cross[f, 0, 2]
        y0, y1, y2 = cross[f, 1, 0], cross[f, 1, 1], cross[f, 1, 2]
        z0, z1, z2 = cross[f, 2, 0], cross[f, 2, 1], cross[f, 2, 2]
        for k in range(g):
            ra, rb, rc = rt[a, k], rt[b, k], rt[c, k]
            bc, ca, ab = rb * rc, rc * ra, ra * rb
            volume[k] += ab * rc * dt
            nx = x0 * bc + x1 * ca + x2 * ab
            ny = y0 * bc + y1 * ca + y2 * ab
            nz = z0 * bc + z1 * ca + z2 * ab
            area[k] += np.sqrt(nx * nx + ny * ny + nz * nz)
    for k in range(g):
        volume[k] /= 6.0
        area[k] /= 2.0


@functools.lru_cache(maxsize=1)
def _jit_kernel():
    """The numba-compiled :func:`_volume_area_loops`, or None
    (:func:`grainshape._jit.compile_loops`)."""
    return compile_loops(_volume_area_loops)


def _any_reflex(rt: np.ndarray, edges: np.ndarray, k: np.ndarray) -> np.ndarray:
    """(g,) True where some edge ``(a, b, c, e)`` of ``edges (E, 4)`` is reflex, from the
    expansion ``r_b r_c r_e K0 - r_a r_c r_e K1 + r_a r_b r_e K2 - r_a r_b r_c K3`` of
    ``det(x_b - x_a, x_c - x_a, x_e - x_a)`` (``k (E, 4)``, see :class:`Topology`)."""
    ra, rb, rc, re = (np.take(rt, edges[:, col], axis=0, mode="clip") for col in range(4))
    ab = ra * rb
    ce = rc * re
    t0 = rb * ce                                    # r_b r_c r_e
    t1 = ra * ce                                    # r_a r_c r_e
    t2 = ab * re                                    # r_a r_b r_e
    t3 = ab * rc                                    # r_a r_b r_c
    bound = t0 + t1
    bound += t2
    bound += t3                                     # >= sum of |terms| since |K| <= 1
    bound *= EDGE_TOLERANCE
    orient = t0 * k[:, 0, None]
    t1 *= k[:, 1, None]
    orient -= t1
    t2 *= k[:, 2, None]
    orient += t2
    t3 *= k[:, 3, None]
    orient -= t3
    return (orient > bound).any(axis=0)


def measure_chunk(top: Topology, rt: np.ndarray, *, volume: bool, area: bool, extents: bool,
                  convex: bool) -> ChunkResult:
    """:meth:`Kernel.measure` of one ``(M, g)`` block with a kernel of its own size."""
    return Kernel(top, rt.shape[1]).measure(rt, volume=volume, area=area, extents=extents,
                                            convex=convex)
