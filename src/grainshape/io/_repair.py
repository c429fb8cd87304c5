"""Open, holed, multi-part and non-manifold meshes to one closed grain surface.

:func:`close_mesh` works on the triangles of a scanned mesh, in this order:

1. duplicate vertices merged, degenerate and duplicate faces removed (as
   :func:`~grainshape.io.check_mesh` does);
2. **components** (faces connected through manifold edges, those shared by exactly two faces):
   the largest by area is the grain, the others (debris, scanned bits of the table, fins and
   flaps glued onto an edge, a second grain touching along an edge) are dropped and their share
   of the area reported;
3. **non-manifold edges** (shared by more than two faces) left inside the grain: every face on
   such an edge is removed, which turns the edge into a hole filled below; so are faces at a
   vertex where two fans of faces meet in a single point (a boundary passing twice through the
   vertex), a few passes until none is left; what falls apart is split into components again.
   Nothing left: refused, naming the non-manifold edges;
4. consistent orientation of the open surface (breadth-first parity over the face graph, as in
   :func:`~grainshape.io.check_mesh`); a surface with no consistent orientation is refused;
5. **holes**: each boundary loop is filled. A loop of 3 edges gets one triangle, one of up to
   ``SMALL_HOLE`` edges a fan from its centroid (small holes are nearly flat); a larger one (a
   missing bottom) is **re-surfaced**: a patch of concentric rings is stitched to the loop and its
   inner vertices are placed by minimizing the bi-Laplacian (thin-plate) energy over the whole
   mesh, with every measured vertex fixed, so the patch continues the surface around it
   smoothly, in position and slope, instead of closing it with a flat lid;
6. the filled area (total and largest hole, as fractions of the closed surface's area) is
   reported, and the mesh refused when the total exceeds ``max_filled``.

The closed mesh then goes through :func:`~grainshape.io.check_mesh` like every mesh read.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .. import _defaults
from ..errors import MeshQualityError
from ._check import check_orientable, flip_faces, flip_parity

__all__ = ["MeshRepair", "close_mesh", "vertex_cloud", "SMALL_HOLE", "DEFAULT_MAX_FILLED",
           "check_repaired_volume", "MIN_MEASURED_SPHERICITY"]

#: loops of at most this many edges are filled by a fan from their centroid
SMALL_HOLE = 12
#: a mesh re-surfaced as a point cloud gets its vertices topped up to this many points
MESH_SAMPLES = 30_000
#: a repaired mesh is refused when its sphericity against the measured area is below this
#: (:func:`check_repaired_volume`)
MIN_MEASURED_SPHERICITY = 0.25
#: default largest share of the closed surface that may be filled. Measured on 33 stones with a
#: missing bottom, re-surfaced (docs/scans.md): 4.6 % filled, 91 % of them within 1 % of the
#: volume; 8.9 % filled, median error 1.3 %, max 3.9 %; 13 % filled, median 2.4 %, max 7.5 %.
#: Up to 10 % the grain is still measured more than invented; --max-hole 0.05 keeps the 1 % target
DEFAULT_MAX_FILLED = _defaults.SCAN["max_hole"]


@dataclass(frozen=True)
class MeshRepair:
    """What :func:`close_mesh` did to one mesh."""

    vertices: np.ndarray
    faces: np.ndarray
    holes_filled: int
    filled_fraction: float
    largest_hole_fraction: float
    components_dropped: int
    dropped_fraction: float
    nonmanifold_edges: int
    faces_removed: int


def _edge_table(f):
    half = np.concatenate([f[:, [0, 1]], f[:, [1, 2]], f[:, [2, 0]]])
    lo, hi = half.min(axis=1), half.max(axis=1)
    key = lo * (int(f.max()) + 1) + hi
    _, eid, counts = np.unique(key, return_inverse=True, return_counts=True)
    return half, eid.reshape(-1), counts


def _areas(v, f):
    return 0.5 * np.linalg.norm(np.cross(v[f[:, 1]] - v[f[:, 0]], v[f[:, 2]] - v[f[:, 0]]), axis=1)


def _boundary_out_degree(f, n_v):
    half, eid, counts = _edge_table(f)
    bnd = counts[eid] == 1
    return np.bincount(half[bnd, 0], minlength=n_v), half, bnd


def _components(f, n_v):
    """Face labels of the components connected through manifold (two-face) edges."""
    from scipy.sparse import coo_matrix
    from scipy.sparse.csgraph import connected_components

    n_f = len(f)
    _, eid, counts = _edge_table(f)
    face_of = np.tile(np.arange(n_f), 3)
    inner = counts[eid] == 2
    order = np.argsort(eid[inner], kind="stable")
    fo = face_of[inner][order]
    a, b = fo[0::2], fo[1::2]
    g = coo_matrix((np.ones(len(a)), (a, b)), shape=(n_f, n_f))
    return connected_components(g, directed=False)[1]


def _largest_component(v, f):
    """Faces of the largest component by area (through manifold edges), the number of others and their area."""
    lab = _components(f, len(v))
    comp_area = np.bincount(lab, weights=_areas(v, f))
    keep = int(np.argmax(comp_area))
    return f[lab == keep], len(comp_area) - 1, float(comp_area.sum() - comp_area[keep])


def _orient_open(f, where):
    """Consistent orientation of an open manifold surface (the propagation of ``io._check``)."""
    from scipy.sparse import coo_matrix
    from scipy.sparse.csgraph import connected_components

    n_f = len(f)
    half, eid, counts = _edge_table(f)
    face_of = np.tile(np.arange(n_f), 3)
    inner = np.flatnonzero(counts[eid] == 2)
    order = inner[np.argsort(eid[inner], kind="stable")]
    h0, h1 = order[0::2], order[1::2]
    fa, fb = face_of[h0], face_of[h1]
    disagree = half[h0, 0] == half[h1, 0]
    if not disagree.any():
        return f
    adj = coo_matrix((np.ones(len(fa)), (fa, fb)), shape=(n_f, n_f))
    labels = connected_components(adj, directed=False)[1]
    out = flip_faces(f, flip_parity(n_f, fa, fb, disagree, labels))
    check_orientable(out, where)
    return out


def _loops(f, n_v):
    """Boundary loops as vertex lists, in the direction of the faces' half-edges."""
    out_deg, half, bnd = _boundary_out_degree(f, n_v)
    nxt = np.full(n_v, -1, dtype=np.int64)
    nxt[half[bnd, 0]] = half[bnd, 1]
    seen = np.zeros(n_v, bool)
    loops = []
    for start in np.flatnonzero(nxt >= 0):  # one walk per boundary vertex in total
        if seen[start]:
            continue
        loop, cur = [], int(start)
        while not seen[cur]:
            seen[cur] = True
            loop.append(cur)
            cur = int(nxt[cur])
            if cur < 0:
                break
        loops.append(np.array(loop, dtype=np.int64))
    return loops


def _ring_patch(loop, v, n_v):
    """Concentric-ring patch for a large loop: new vertices (first guess) and faces (reversed loop)."""
    n = len(loop)
    rings = int(np.clip(np.ceil(n / (2 * np.pi) / 2), 2, 12))
    centre = v[loop].mean(axis=0)
    new_v, ring_ids = [], [loop]
    next_id = n_v
    spec = np.fft.rfft(v[loop], axis=0)
    freq = 2 * np.pi * np.arange(spec.shape[0]) / n
    for k in range(1, rings):
        t = 1.0 - k / rings
        # each inner ring is a shrunken and smoothed copy of the loop (a Gaussian low-pass along
        # the loop, wider inward): the staircase of a cut along mesh edges fades out
        sigma = 1.5 * k
        smooth = np.fft.irfft(spec * np.exp(-0.5 * (freq * sigma) ** 2)[:, None], n=n, axis=0)
        new_v.append(centre + t * (smooth - centre))
        ring_ids.append(np.arange(next_id, next_id + n))
        next_id += n
    new_v.append(centre[None])
    c_id = next_id
    faces = []
    for k in range(rings - 1):  # a few rings per hole
        a, b = ring_ids[k], ring_ids[k + 1]
        a1, b1 = np.roll(a, -1), np.roll(b, -1)
        # the loop runs a[i] -> a1[i] in the existing faces: the patch runs it backwards
        faces.append(np.stack([a1, a, b], axis=1))
        faces.append(np.stack([a1, b, b1], axis=1))
    last = ring_ids[-1]
    faces.append(np.stack([np.roll(last, -1), last, np.full(n, c_id)], axis=1))
    return np.vstack(new_v), np.vstack(faces)


def _fair(v, f, free):
    """Move the ``free`` vertices to minimize the umbrella bi-Laplacian energy, others fixed."""
    from scipy.sparse import coo_matrix, identity
    from scipy.sparse.linalg import splu

    n = len(v)
    e = np.concatenate([f[:, [0, 1]], f[:, [1, 2]], f[:, [2, 0]]])
    adj = coo_matrix((np.ones(len(e)), (e[:, 0], e[:, 1])), shape=(n, n)).tocsr()
    adj = ((adj + adj.T) > 0).astype(np.float64)
    deg = np.asarray(adj.sum(axis=1)).ravel()
    lap = identity(n, format="csr") - adj.multiply(1.0 / deg[:, None]).tocsr()
    q = (lap.T @ lap).tocsr()
    fr = np.flatnonzero(free)
    fx = np.flatnonzero(~free)
    a = q[fr][:, fr].tocsc()
    rhs = -(q[fr][:, fx] @ v[fx])
    out = v.copy()
    out[fr] = splu(a, permc_spec="MMD_AT_PLUS_A", options={"SymmetricMode": True}).solve(rhs)
    return out


def _resurface(v, f, v_all, free, rng):
    """Place the ``free`` patch vertices on the radial surface fitted to the measured mesh."""
    from ..errors import StarShapeError
    from ._fit import _locate, fit_radial_surface

    pts, nrm = vertex_cloud(v, f, rng)
    try:
        fit = fit_radial_surface(pts, normals=nrm)
    except StarShapeError:
        return None
    d = v_all[free] - fit.centre
    r = np.linalg.norm(d, axis=1)
    if not (r > 0).all():
        return None
    u = d / r[:, None]
    face, bary = _locate(u, 5)
    from ._fit import geodesic_sphere

    faces5 = geodesic_sphere(5)[1]
    radius = (fit.radii[faces5[face]] * bary).sum(axis=1)
    out = v_all.copy()
    out[free] = fit.centre + radius[:, None] * u
    return out


def check_repaired_volume(v, f, measured_area, filled, where):
    """MeshQualityError when a repaired grain's volume is implausible against its measured part.

    The sphericity against the measured area ``A_m``, ``pi^(1/3) (6 V)^(2/3) / A_m``, is at least
    the grain's own sphericity (``A_m`` is part of the whole area), and a real grain's is above
    0.45 (a 10:1 plate: 0.47). A patch that folds the measured part flat (a grain missing its
    lower half, closed by a sheet through it) keeps a few per cent of the volume and falls below
    ``MIN_MEASURED_SPHERICITY``, whatever ``max_filled`` allows.
    """
    from ._check import volume_centroid

    vol = float(volume_centroid(v, f)[0])
    psi = np.pi ** (1 / 3) * (6 * max(vol, 0.0)) ** (2 / 3) / max(measured_area, 1e-300)
    if psi < MIN_MEASURED_SPHERICITY:
        implied = measured_area ** 1.5 / (6 * np.sqrt(np.pi))  # the ball of area A_m
        raise MeshQualityError(
            where, f"the repaired grain is implausible: its volume {vol:.4g} is "
                   f"{100 * vol / implied:.2g}% of the {implied:.4g} its measured surface implies "
                   f"(sphericity {psi:.2f} against the measured area, below "
                   f"{MIN_MEASURED_SPHERICITY:g}), with {100 * filled:.0f}% of its surface "
                   "filled: too much of the grain is missing to close it")


def close_mesh(vertices, faces, *, where: str = "<mesh>",
               max_filled: float = DEFAULT_MAX_FILLED,
               rng: int | np.random.Generator | None = 0) -> MeshRepair:
    """Close a scanned mesh (see the module docstring); raises MeshQualityError with the figures."""
    from ._check import _clean_faces, _drop_unused, _merge_vertices

    rng = np.random.default_rng(rng)
    v = np.asarray(vertices, dtype=np.float64)
    f = np.asarray(faces, dtype=np.int64)
    notes: list[str] = []
    v, f = _merge_vertices(v, f, notes)
    f = _clean_faces(v, f, notes)
    n_f0 = len(f)
    if len(f) < 4:
        raise MeshQualityError(where, f"has only {len(f)} faces left after removing degenerate ones")
    _, eid, counts = _edge_table(f)
    nm_edges = int((counts > 2).sum())
    total_area = float(_areas(v, f).sum())
    # components connected through manifold edges only: sheets that merely touch along an edge
    # (two grains, a fin, a flap of debris) come apart here, and keeping the largest often
    # leaves no non-manifold edge at all
    f, n_dropped, area_dropped = _largest_component(v, f)
    _, eid, counts = _edge_table(f)
    bad_face = (counts[eid] > 2).reshape(3, -1).T.any(axis=1)
    f = f[~bad_face]
    for _ in range(8):  # a few passes: vertices where two fans of faces touch
        if len(f) < 4:
            break
        out_deg, _, _ = _boundary_out_degree(f, len(v))
        pinch = out_deg > 1
        if not pinch.any():
            break
        f = f[~pinch[f].any(axis=1)]
    if len(f) >= 4:
        f, more, more_area = _largest_component(v, f)
        n_dropped += more
        area_dropped += more_area
    if len(f) < 4:
        raise MeshQualityError(where, f"has no surface left after removing its non-manifold parts "
                                      f"({nm_edges} non-manifold edges) and loose pieces")
    removed = n_f0 - len(f)
    dropped = area_dropped / total_area
    n_comp = n_dropped + 1
    v, f = _drop_unused(v, f)
    f = _orient_open(f, where)
    loops = _loops(f, len(v))
    kept_area = float(_areas(v, f).sum())
    n_v = len(v)
    new_v, new_f, patch_sizes, free_parts = [], [], [], []
    for loop in loops:  # one patch per hole
        n = len(loop)
        if n < 3:
            raise MeshQualityError(where, "has a boundary loop of fewer than 3 edges")
        if n == 3:
            pf, pv = loop[None, ::-1].copy(), np.zeros((0, 3))
        elif n <= SMALL_HOLE:
            c_id = n_v + sum(len(x) for x in new_v)
            pv = v[loop].mean(axis=0)[None]
            pf = np.stack([np.roll(loop, -1), loop, np.full(n, c_id)], axis=1)
        else:
            base = n_v + sum(len(x) for x in new_v)
            pv, pf = _ring_patch(loop, v, base)
            free_parts.append(np.arange(base, base + len(pv)))
        new_v.append(pv)
        new_f.append(pf)
        patch_sizes.append(len(pf))
    holes = len(loops)
    if holes:
        v_all = np.vstack([v] + new_v)
        f_all = np.vstack([f] + new_f)
        if free_parts:
            free = np.zeros(len(v_all), bool)
            free[np.concatenate(free_parts)] = True
            v_all = _resurface(v, f, v_all, free, rng)
            if v_all is None:  # not star-shaped: thin-plate fairing of the patches instead
                v_all = _fair(np.vstack([v] + new_v), f_all, free)
        pa = _areas(v_all, f_all[len(f):])
        bounds = np.cumsum([0] + patch_sizes)
        per_hole = np.add.reduceat(pa, bounds[:-1]) if len(pa) else np.zeros(0)
        total = kept_area + float(pa.sum())
        filled = float(pa.sum()) / total
        largest = float(per_hole.max()) / total
        v, f = v_all, f_all
    else:
        filled = largest = 0.0
    if filled > max_filled:
        raise MeshQualityError(
            where, f"has holes over {100 * filled:.1f}% of its surface ({holes} holes, the largest "
                   f"{100 * largest:.1f}%), more than the limit of {100 * max_filled:g}% "
                   "(--max-hole)")
    if holes:
        check_repaired_volume(v, f, kept_area, filled, where)
    return MeshRepair(v, f, holes, filled, largest, n_comp - 1, float(dropped), nm_edges, removed)


def vertex_cloud(v, f, rng):
    """Vertices used by faces with area-weighted normals, topped up with samples of the triangles."""
    cross = np.cross(v[f[:, 1]] - v[f[:, 0]], v[f[:, 2]] - v[f[:, 0]])
    n = np.zeros_like(v)
    for k in range(3):
        np.add.at(n, f[:, k], cross)
    used = np.zeros(len(v), bool)
    used[f.ravel()] = True
    ln = np.linalg.norm(n, axis=1)
    ok = used & (ln > 0)
    pts, nrm = v[ok], n[ok] / ln[ok, None]
    if len(pts) < MESH_SAMPLES:
        sp, sn = _sample_faces(v, f, MESH_SAMPLES - len(pts), rng)
        pts, nrm = np.vstack([pts, sp]), np.vstack([nrm, sn])
    return pts, nrm


def _sample_faces(v, f, n, rng):
    a, b, c = v[f[:, 0]], v[f[:, 1]], v[f[:, 2]]
    cross = np.cross(b - a, c - a)
    area = np.linalg.norm(cross, axis=1)
    face = rng.choice(len(f), size=n, p=area / area.sum())
    r1, r2 = rng.random(n), rng.random(n)
    s = np.sqrt(r1)
    p = (1 - s)[:, None] * a[face] + (s * (1 - r2))[:, None] * b[face] + (s * r2)[:, None] * c[face]
    return p, cross[face] / area[face, None]
