"""Messy test scans made from clean meshes: what scanners, phones and photogrammetry deliver.

:func:`simulate_scan` turns a clean, closed grain mesh (an embedded stone, a sphere, an ellipsoid)
into a seeded, realistic scan, either a **point cloud** or an **open mesh**:

* points: ``n_points`` samples of the surface with uneven density (the density varies smoothly
  by a factor ``density_ratio`` between the best and the worst seen side, as a scanner that sees
  one side longer); noise along the normal with standard deviation ``noise`` x d_eq (the
  equivalent diameter); ``outliers`` x n extra stray points (half anywhere in the bounding box
  enlarged by 10 %, half "flying pixels" 2 % to 10 % of d_eq off the surface along the normal);
  normals, clean (the surface's) or noisy (``normal_noise`` degrees of random tilt), and
  grey-brown colours;
* ``floor=True``: the grain lies on a turntable or floor: the surface below ``cut`` (an area
  fraction, measured from the lowest point along ``up``) is not seen, and points of the floor
  plane are added around the grain's footprint (noise and density as on the grain);
* ``holes``: that many small holes (each about ``hole_size`` of the area) without points / faces;
* ``debris``: that many small blobs (each ``debris_size`` of the area) away from the grain;
* meshes (``kind="mesh"``): the clean mesh midpoint-subdivided ``subdivide`` times (the geometry
  is unchanged, the faces are smaller, as a scanner's), vertices moved by the same normal noise,
  then the cap, holes and debris are cut away / added as faces, and ``nonmanifold`` "fin"
  triangles are glued onto existing edges (edges shared by three faces).

* vertex sets (``kind="vertices"``, :func:`vertex_set`): the vertices of an unevenly refined copy
  of the mesh, as a scanner's mesh saved as points: every triangle is split into ``4**l`` by a
  regular grid of ``(2**l + 1) (2**l + 2) / 2`` points, ``l`` growing smoothly across the grain
  from ``levels[0]`` to ``levels[1]`` (a density varying ``4**(levels[1] - levels[0])`` times; at
  level 0 a triangle carries its 3 corners only: the large flat triangles of a decimated scan),
  plus the same noise along the normal.

Everything is drawn from one ``numpy.random.Generator`` (``rng``): same seed, same scan.
:func:`write_scan_ply` writes a scan as a binary PLY with normals and colours, as scanner
software exports it. Used by the tests and by ``benchmarks/scan_accuracy.py``.
"""

from __future__ import annotations

import os
from dataclasses import dataclass

import numpy as np

from ..errors import ParameterError
from ..mesh import TriangleMesh, subdivide_mesh

__all__ = ["SimulatedScan", "simulate_scan", "write_scan_ply", "vertex_set"]


@dataclass(frozen=True)
class SimulatedScan:
    """A simulated scan of one grain.

    Attributes
    ----------
    points : (N, 3) float64
        Point cloud (``kind="points"``) or mesh vertices (``kind="mesh"``).
    normals : (N, 3) float64 or None
        Unit normals as the scanner reports them (None when ``normals=None``).
    colours : (N, 3) uint8
    faces : (F, 3) int64 or None
        Triangles of a mesh scan; None for a point cloud.
    truth : TriangleMesh
        The clean mesh the scan was made from.
    params : dict
        The options used (for reports).
    """

    points: np.ndarray
    normals: np.ndarray | None
    colours: np.ndarray
    faces: np.ndarray | None
    truth: TriangleMesh
    params: dict


def _face_geometry(v, f):
    cross = np.cross(v[f[:, 1]] - v[f[:, 0]], v[f[:, 2]] - v[f[:, 0]])
    area2 = np.linalg.norm(cross, axis=1)
    return 0.5 * area2, cross / np.maximum(area2, 1e-300)[:, None]


def _vertex_normals(v, f, face_area, face_normal):
    n = np.zeros_like(v)
    for k in range(3):
        np.add.at(n, f[:, k], face_normal * face_area[:, None])
    return n / np.maximum(np.linalg.norm(n, axis=1, keepdims=True), 1e-300)


def _unit(rng, n=None):
    x = rng.normal(size=(3,) if n is None else (n, 3))
    return x / np.linalg.norm(x, axis=-1, keepdims=True)


def _tilt(normals, degrees, rng):
    """Tilt each unit normal by a random angle of standard deviation ``degrees``."""
    if degrees <= 0:
        return normals
    t = rng.normal(size=normals.shape) * np.radians(degrees)
    t -= np.einsum("ij,ij->i", t, normals)[:, None] * normals  # tangent perturbation
    out = normals + t
    return out / np.linalg.norm(out, axis=1, keepdims=True)


def _cap_mask(x, up, area, fraction):
    """Bool mask of the elements (centroids x, areas) below the height that holds ``fraction`` of the area."""
    if fraction <= 0:
        return np.zeros(len(x), bool), -np.inf
    h = x @ up
    order = np.argsort(h)
    cum = np.cumsum(area[order]) / area.sum()
    k = int(np.searchsorted(cum, fraction))
    level = h[order[min(k, len(order) - 1)]]
    return h <= level, float(level)


def _hole_mask(x, area, seeds_xyz, hole_size, total_area):
    """Elements within the radius of a disc of area ``hole_size`` x total around each seed."""
    radius = np.sqrt(hole_size * total_area / np.pi)
    from scipy.spatial import cKDTree

    hits = cKDTree(x).query_ball_point(seeds_xyz, radius)
    mask = np.zeros(len(x), bool)
    for h in hits:  # one query result per hole (a few dozen), not per element
        mask[h] = True
    return mask


def simulate_scan(mesh: TriangleMesh, *, kind: str = "points", n_points: int = 30_000,
                  noise: float = 0.005, outliers: float = 0.0, density_ratio: float = 4.0,
                  normals: str | None = "clean", normal_noise: float = 10.0,
                  floor: bool = False, cut: float = 0.0, up=(0.0, 0.0, 1.0),
                  holes: int = 0, hole_size: float = 0.002, debris: int = 0,
                  debris_size: float = 0.003, nonmanifold: int = 0, subdivide: int = 2,
                  levels: tuple[int, int] = (0, 3), refine_power: float = 1.0,
                  vertex_base: int = 0,
                  rng: int | np.random.Generator | None = 0) -> SimulatedScan:
    """A realistic, seeded scan of a clean closed mesh (see the module docstring).

    ``noise``, ``outliers``, ``cut``, ``hole_size`` and ``debris_size`` are fractions (of d_eq, of
    the number of points, of the area). ``normals`` is "clean", "noisy" or None. Vertex sets:
    ``vertex_base`` midpoint subdivisions of the mesh (the geometry unchanged) before the uneven
    refinement, whose level follows ``t**refine_power`` (:func:`vertex_set`); ``vertex_base=2,
    levels=(0, 4), refine_power=25`` makes the vertex set of a decimated scanner mesh (12 000
    to 31 000 points on the embedded stones, the nearest-neighbour spacing varying 30 to 45
    times between its 5th and 95th percentiles, the largest 1.8 % to 2 % of the diagonal).
    """
    if kind not in ("points", "mesh", "vertices"):
        raise ParameterError(f"`kind` must be 'points', 'mesh' or 'vertices', got {kind!r}")
    if normals not in ("clean", "noisy", None):
        raise ParameterError(f"`normals` must be 'clean', 'noisy' or None, got {normals!r}")
    for name, val in (("noise", noise), ("outliers", outliers), ("cut", cut)):
        if not (0 <= val < 1):
            raise ParameterError(f"`{name}` must be in [0, 1), got {val!r}")
    rng = np.random.default_rng(rng)
    params = dict(kind=kind, n_points=n_points, noise=noise, outliers=outliers,
                  density_ratio=density_ratio, normals=normals, floor=floor, cut=cut,
                  holes=holes, debris=debris, nonmanifold=nonmanifold, levels=tuple(levels),
                  refine_power=refine_power, vertex_base=vertex_base)
    v0, f0 = np.asarray(mesh.vertices, float), np.asarray(mesh.faces, np.int64)
    up = np.asarray(up, float) / np.linalg.norm(up)
    area0, fn0 = _face_geometry(v0, f0)
    total = area0.sum()
    vol = float(np.einsum("ij,ij->i", v0[f0[:, 0]], np.cross(v0[f0[:, 1]], v0[f0[:, 2]])).sum() / 6)
    d_eq = (6 * vol / np.pi) ** (1 / 3)
    sigma = noise * d_eq
    lo, hi = v0.min(axis=0), v0.max(axis=0)
    look = _unit(rng)  # the side seen best

    if kind == "vertices":
        if not (np.isfinite(refine_power) and refine_power > 0):
            raise ParameterError(f"`refine_power` must be a number > 0, got {refine_power!r}")
        vb, fb = subdivide_mesh(v0, f0, int(vertex_base)) if vertex_base else (v0, f0)
        pts, nrm = vertex_set(vb, fb, levels, look, refine_power)
        pts = pts + (sigma * rng.standard_normal(len(pts)))[:, None] * nrm
        perm = rng.permutation(len(pts))
        pts, nrm, faces = pts[perm], nrm[perm], None
    elif kind == "points":
        pts, nrm = _sample_surface(v0, f0, area0, fn0, n_points, density_ratio, look, rng)
        pts = pts + (sigma * rng.standard_normal(len(pts)))[:, None] * nrm
        keep = np.ones(len(pts), bool)
        if cut > 0:
            cm, _ = _cap_mask(v0[f0].mean(axis=1), up, area0, cut)
            level = (v0[f0[cm]].reshape(-1, 3) @ up).max() if cm.any() else -np.inf
            keep &= (pts @ up) > level
        if holes:
            seeds = pts[rng.choice(len(pts), holes, replace=False)]
            keep &= ~_hole_mask(pts, None, seeds, hole_size, total)
        pts, nrm = pts[keep], nrm[keep]
        extra_p, extra_n = [], []
        if floor:
            zmin = float((v0 @ up).min())
            e1 = np.cross(up, [1.0, 0, 0]) if abs(up[0]) < 0.9 else np.cross(up, [0, 1.0, 0])
            e1 /= np.linalg.norm(e1)
            e2 = np.cross(up, e1)
            c = v0.mean(axis=0)
            span = 0.65 * float(np.linalg.norm(hi - lo))
            # as dense as the grain: points per area of the grain's sampling
            n_floor = int(len(pts) / total * (2 * span) ** 2 * 0.5)
            ab = rng.uniform(-span, span, size=(n_floor, 2))
            fp = (c - ((c @ up) - zmin) * up) + ab[:, :1] * e1 + ab[:, 1:] * e2
            # the footprint under the grain is hidden
            proj = (v0 - (v0 @ up)[:, None] * up) @ np.stack([e1, e2], 1)
            from scipy.spatial import Delaunay

            inside = Delaunay(proj).find_simplex(
                (fp - (fp @ up)[:, None] * up) @ np.stack([e1, e2], 1)) >= 0
            fp = fp[~inside]
            fp = fp + (sigma * rng.standard_normal(len(fp)))[:, None] * up
            extra_p.append(fp)
            extra_n.append(np.tile(up, (len(fp), 1)))
        if debris:
            for _ in range(debris):
                centre = v0.mean(axis=0) + _unit(rng) * rng.uniform(0.65, 0.9) * np.linalg.norm(hi - lo)
                r = np.sqrt(debris_size * total / (4 * np.pi))
                m = max(8, int(len(pts) * debris_size))
                u = _unit(rng, m)
                extra_p.append(centre + r * u + sigma * rng.standard_normal((m, 1)) * u)
                extra_n.append(u)
        if outliers > 0:
            m = int(round(outliers * len(pts)))
            m1 = m // 2
            box_lo, box_hi = lo - 0.1 * (hi - lo), hi + 0.1 * (hi - lo)
            op = rng.uniform(box_lo, box_hi, size=(m1, 3))
            idx = rng.choice(len(pts), m - m1, replace=False)
            off = rng.uniform(0.02, 0.10, size=m - m1) * rng.choice([-1.0, 1.0], m - m1) * d_eq
            op2 = pts[idx] + off[:, None] * nrm[idx]
            extra_p += [op, op2]
            extra_n += [_unit(rng, m1), nrm[idx]]
        if extra_p:
            pts = np.vstack([pts] + extra_p)
            nrm = np.vstack([nrm] + extra_n)
        perm = rng.permutation(len(pts))  # scanners do not list the grain first
        pts, nrm = pts[perm], nrm[perm]
        faces = None
    else:
        v, f = subdivide_mesh(v0, f0, subdivide)
        area, fn = _face_geometry(v, f)
        vn = _vertex_normals(v, f, area, fn)
        v = v + (sigma * rng.standard_normal(len(v)))[:, None] * vn
        drop = np.zeros(len(f), bool)
        cent = v[f].mean(axis=1)
        if cut > 0:
            drop |= _cap_mask(cent, up, area, cut)[0]
        if holes:
            seeds = cent[rng.choice(len(f), holes, replace=False)]
            drop |= _hole_mask(cent, area, seeds, hole_size, total)
        f = f[~drop]
        extra_v, extra_f = [], []
        n_v = len(v)
        if debris:
            for _ in range(debris):
                centre = v0.mean(axis=0) + _unit(rng) * rng.uniform(0.65, 0.9) * np.linalg.norm(hi - lo)
                r = np.sqrt(debris_size * total / (4 * np.pi))
                from ..io._fit import geodesic_sphere

                ico_v, ico_f = geodesic_sphere(1)[:2]
                dv = centre + r * ico_v * rng.uniform(0.6, 1.4, size=3)
                df = np.asarray(ico_f)
                df = df[rng.random(len(df)) > 0.3]  # debris is ragged and open
                extra_v.append(dv)
                extra_f.append(df + n_v)
                n_v += len(dv)
        if nonmanifold:
            e = np.concatenate([f[:, [0, 1]], f[:, [1, 2]]])
            pick = e[rng.choice(len(e), nonmanifold, replace=False)]
            mid = 0.5 * (v[pick[:, 0]] + v[pick[:, 1]])
            apex = mid + _unit(rng, nonmanifold) * 0.01 * d_eq
            extra_v.append(apex)
            extra_f.append(np.stack([pick[:, 0], pick[:, 1], n_v + np.arange(nonmanifold)], 1))
            n_v += nonmanifold
        if extra_v:
            v = np.vstack([v] + extra_v)
            f = np.vstack([f] + extra_f)
        used = np.zeros(len(v), bool)
        used[f.ravel()] = True
        remap = np.cumsum(used) - 1
        v, f = v[used], remap[f]
        area, fn = _face_geometry(v, f)
        nrm = _vertex_normals(v, f, area, fn)
        pts, faces = v, f
    if normals == "noisy":
        nrm = _tilt(nrm, normal_noise, rng)
    colours = np.clip(rng.normal([120, 110, 100], 25, size=(len(pts), 3)), 0, 255).astype(np.uint8)
    return SimulatedScan(pts, None if normals is None else nrm, colours, faces, mesh, params)


def vertex_set(vertices, faces, levels, look, power=1.0):
    """Points of an uneven regular refinement of every triangle and their (face) normals.

    The level of a triangle goes from ``levels[0]`` to ``levels[1]`` as ``t**power``, ``t`` in
    [0, 1] the position of its centroid along ``look`` (the side seen best gets the finest
    triangles; a large ``power`` keeps most of the surface at ``levels[0]`` and refines a small
    part of it only, as a scanner's decimation leaves large flat triangles over most of a grain
    and dense ones where it saw detail). Points shared by neighbouring triangles (corners, edge
    points of equal levels) are listed once.
    """
    v, f = np.asarray(vertices, float), np.asarray(faces, np.int64)
    area, fn = _face_geometry(v, f)
    cent = v[f].mean(axis=1)
    t = (cent - cent.mean(axis=0)) @ look
    t = (t - t.min()) / max(float(np.ptp(t)), 1e-300)
    lo, hi = int(levels[0]), int(levels[1])
    level = np.rint(lo + t ** power * (hi - lo)).astype(int)
    pts, nrm = [v], [_vertex_normals(v, f, area, fn)]
    for lev in range(max(lo, 1), hi + 1):  # one block per level (a few)
        sel = np.flatnonzero(level == lev)
        if not len(sel):
            continue
        n = 2 ** lev
        i, j = np.meshgrid(np.arange(n + 1), np.arange(n + 1), indexing="ij")
        keep = (i + j <= n) & ~(((i == 0) & (j == 0)) | ((i == n) & (j == 0)) | ((i == 0) & (j == n)))
        bi, bj = i[keep] / n, j[keep] / n
        a, b, c = v[f[sel, 0]], v[f[sel, 1]], v[f[sel, 2]]
        p = a[:, None] + bi[None, :, None] * (b - a)[:, None] + bj[None, :, None] * (c - a)[:, None]
        pts.append(p.reshape(-1, 3))
        nrm.append(np.repeat(fn[sel], len(bi), axis=0))
    pts, nrm = np.vstack(pts), np.vstack(nrm)
    scale = float(np.linalg.norm(np.ptp(v, axis=0)))
    _, first = np.unique(np.round(pts / (1e-9 * scale)).astype(np.int64), axis=0, return_index=True)
    first = np.sort(first)
    return pts[first], nrm[first]


def _sample_surface(v, f, area, fn, n, density_ratio, look, rng):
    """n points on the surface, density varying smoothly by ``density_ratio`` across the grain."""
    cent = v[f].mean(axis=1)
    c = cent.mean(axis=0)
    d = cent - c
    s = (d @ look) / max(np.abs(d @ look).max(), 1e-300)  # -1 .. 1 across the grain
    w = area * density_ratio ** (0.5 * (s + 1))
    face = rng.choice(len(f), size=n, p=w / w.sum())
    r1, r2 = rng.random(n), rng.random(n)
    s1 = np.sqrt(r1)
    a, b, cc = v[f[face, 0]], v[f[face, 1]], v[f[face, 2]]
    pts = (1 - s1)[:, None] * a + (s1 * (1 - r2))[:, None] * b + (s1 * r2)[:, None] * cc
    return pts, fn[face]


def write_scan_ply(scan: SimulatedScan, path: str | os.PathLike) -> str:
    """Write a scan as binary little-endian PLY (float32 x y z, nx ny nz; uchar red green blue)."""
    n = len(scan.points)
    fields = [("x", "<f4"), ("y", "<f4"), ("z", "<f4")]
    if scan.normals is not None:
        fields += [("nx", "<f4"), ("ny", "<f4"), ("nz", "<f4")]
    fields += [("red", "u1"), ("green", "u1"), ("blue", "u1")]
    rec = np.empty(n, dtype=np.dtype(fields))
    for k, c in enumerate("xyz"):
        rec[c] = scan.points[:, k]
        if scan.normals is not None:
            rec["n" + c] = scan.normals[:, k]
    for k, c in enumerate(("red", "green", "blue")):
        rec[c] = scan.colours[:, k]
    head = ["ply", "format binary_little_endian 1.0", "comment simulated scan (grainshape tests)",
            f"element vertex {n}"]
    head += [f"property {'float' if t == '<f4' else 'uchar'} {name}" for name, t in fields]
    body = rec.tobytes()
    if scan.faces is not None:
        head += [f"element face {len(scan.faces)}", "property list uchar int vertex_indices"]
        frec = np.empty(len(scan.faces), dtype=[("n", "u1"), ("i", "<i4", (3,))])
        frec["n"] = 3
        frec["i"] = scan.faces
        body += frec.tobytes()
    head.append("end_header")
    data = ("\n".join(head) + "\n").encode("ascii") + body
    from .._files import atomic_write

    with atomic_write(path, "wb") as fh:
        fh.write(data)
    return os.fspath(path)
