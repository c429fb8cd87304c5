"""Mesh checks and repairs applied to every grain that is read.

:func:`check_mesh` turns a triangle soup that describes a closed surface into a clean, closed,
outward-oriented :class:`~grainshape.mesh.TriangleMesh`, in this order:

1. merge duplicate vertices (identical, or within ``1e-10`` of the bounding-box diagonal) and drop
   vertices no face uses;
2. remove degenerate faces (a repeated vertex, or zero area) and duplicate faces (the same three
   vertices in any order, the first one is kept);
3. reject open meshes: every edge must be shared by exactly two faces, otherwise
   :class:`~grainshape.errors.MeshQualityError` says how many boundary and non-manifold edges there are;
4. split the connected components, make each one's orientation consistent (faces neighbouring
   across an edge traverse it in opposite directions) and outward (positive signed volume);
5. keep the largest component by volume, with a note naming the others;
6. reject a zero or negative volume.

Every repair that changes something adds a line to ``TriangleMesh.notes``. All steps are array
operations (``np.unique`` on sorted edges, sparse connected components, pointer jumping on a
spanning tree for orientation); nothing loops over faces in Python.
"""

from __future__ import annotations

import functools

import numpy as np

from .._jit import compile_loops
from ..errors import MeshQualityError
from ..geometry import _kernel
from ..mesh import TriangleMesh
from ._raw import unique_rows

__all__ = ["check_mesh", "signed_volumes", "volume_centroid", "WARNING_NOTES"]

_MERGE_TOL = 1e-10   # relative to the bounding-box diagonal
_AREA_TOL = 1e-14    # twice the triangle area, relative to diag**2 (exact zero in practice)
_VOLUME_TOL = 1e-12  # relative to diag**3


def signed_volumes(vertices: np.ndarray, faces: np.ndarray) -> np.ndarray:
    """(F,) signed volumes of the tetrahedra (origin, a, b, c), positive for outward faces about
    an interior origin (:func:`grainshape.geometry._kernel.signed_volumes`)."""
    return _kernel.signed_volumes(vertices, faces)


def volume_centroid(vertices: np.ndarray, faces: np.ndarray) -> tuple[float, np.ndarray]:
    """Exact volume and (3,) volume centroid of a closed mesh (sum over signed tetrahedra).

    The tetrahedra are taken about the vertices' mean to limit round-off; see
    docs/architecture.md, "Definitions" (:func:`grainshape.geometry._kernel.volume_area_centroid`).
    """
    volume, _, centroid = _kernel.volume_area_centroid(vertices, faces)
    return volume, centroid


def _where(mesh: TriangleMesh) -> str:
    return mesh.source or mesh.name or "<mesh>"


def _merge_vertices(v: np.ndarray, f: np.ndarray, notes: list[str]) -> tuple[np.ndarray, np.ndarray]:
    diag = float(np.linalg.norm(np.ptp(v, axis=0))) if len(v) else 0.0
    if diag > 0:
        key = np.round((v - v.min(axis=0)) / (_MERGE_TOL * diag)).astype(np.int64)
    else:
        key = v
    first, inverse, _ = unique_rows(key)
    n_merged = len(v) - len(first)
    if n_merged:
        notes.append(f"merged {n_merged} duplicate vertices")
    # keep the first occurrence's coordinates, in first-occurrence order
    order = np.argsort(first, kind="stable")
    rank = np.empty_like(order)
    rank[order] = np.arange(len(order))
    v = v[first[order]]
    f = rank[inverse][f]
    used = np.zeros(len(v), dtype=bool)
    used[f.ravel()] = True
    if not used.all():
        notes.append(f"dropped {int((~used).sum())} vertices used by no face")
        remap = np.cumsum(used) - 1
        v = v[used]
        f = remap[f]
    return v, f


#: how the note of the zero-area faces kept by :func:`_clean_faces` starts
_SLIVER_NOTE = "kept {} zero-area sliver faces that close the surface"


def _clean_faces(v: np.ndarray, f: np.ndarray, notes: list[str], *,
                 shell: bool = False) -> np.ndarray:
    """The faces without degenerate (repeated-vertex, zero-area) and duplicate ones, a note for
    each kind removed; ``shell``: ``f`` is one closed, oriented shell by construction, so that
    zero-area faces with three distinct corners close it (removing a face opens a closed
    surface) and the two edge counts that tell so are not needed."""
    repeated = (f[:, 0] == f[:, 1]) | (f[:, 1] == f[:, 2]) | (f[:, 0] == f[:, 2])
    diag = float(np.linalg.norm(np.ptp(v, axis=0)))
    cross = np.cross(v[f[:, 1]] - v[f[:, 0]], v[f[:, 2]] - v[f[:, 0]])
    zero_area = np.einsum("ij,ij->i", cross, cross) <= (_AREA_TOL * diag**2) ** 2
    sliver = zero_area & ~repeated
    if sliver.any() and ((shell and not repeated.any()) or (
            not _closed(f[~(repeated | zero_area)]) and _closed(f[~repeated]))):
        # Zero-area triangles with three distinct corners (slivers) that close the surface: they
        # add nothing to volume, area or inertia, and removing them would open a hole.
        notes.append(_SLIVER_NOTE.format(int(sliver.sum())))
        zero_area = np.zeros_like(zero_area)
    degenerate = repeated | zero_area
    if degenerate.any():
        notes.append(f"removed {int(degenerate.sum())} degenerate faces "
                     f"({int(repeated.sum())} with a repeated vertex, "
                     f"{int((zero_area & ~repeated).sum())} of zero area)")
        f = f[~degenerate]
    lo, hi = f.min(axis=1), f.max(axis=1)
    first, _, _ = unique_rows(np.stack([lo, f.sum(axis=1) - lo - hi, hi], axis=1))
    if len(first) < len(f):
        notes.append(f"removed {len(f) - len(first)} duplicate faces")
        f = f[np.sort(first)]
    return f


def _closed(f: np.ndarray) -> bool:
    """Every edge used by exactly two faces."""
    if len(f) < 4:
        return False
    _, _, counts = _edges(f)
    return bool(np.all(counts == 2))


def _edges(f: np.ndarray):
    """Directed half-edges (3F, 2), their undirected ids (3F,) and the counts of each undirected edge."""
    half = np.concatenate([f[:, [0, 1]], f[:, [1, 2]], f[:, [2, 0]]])  # face k -> rows k, F+k, 2F+k
    lo, hi = np.minimum(half[:, 0], half[:, 1]), np.maximum(half[:, 0], half[:, 1])
    key = lo * (int(f.max()) + 1) + hi
    _, edge_id, counts = np.unique(key, return_inverse=True, return_counts=True)
    return half, edge_id.reshape(-1), counts


def _orient(f: np.ndarray, where: str) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Consistent orientation of a closed 2-manifold mesh, component by component.

    Faces neighbouring across an edge must traverse it in opposite directions. The relative
    orientation of neighbours is propagated along a breadth-first spanning forest of the face
    graph; the parity of each face's path to its root is found by pointer jumping (log-depth
    array passes, no loop over faces).

    Returns the faces with some flipped, the (F,) component label of each face and the (F,) bool
    mask of the faces flipped.
    """
    from scipy.sparse import coo_matrix
    from scipy.sparse.csgraph import connected_components

    n_f = len(f)
    half, edge_id, _ = _edges(f)
    face_of = np.tile(np.arange(n_f), 3)
    order = np.argsort(edge_id, kind="stable")
    # every edge has exactly two half-edges (checked before): pair them
    h0, h1 = order[0::2], order[1::2]
    fa, fb = face_of[h0], face_of[h1]
    # same direction on both faces -> the two faces disagree (one of them must flip)
    disagree = half[h0, 0] == half[h1, 0]
    adj = coo_matrix((np.ones(len(fa)), (fa, fb)), shape=(n_f, n_f)).tocsr()
    n_comp, labels = connected_components(adj, directed=False)
    flip = np.zeros(n_f, dtype=bool)
    if not disagree.any():
        return f, labels, flip
    flip = flip_parity(n_f, fa, fb, disagree, labels)
    f = flip_faces(f, flip)
    check_orientable(f, where)
    return f, labels, flip


def flip_parity(
    n_f: int, fa: np.ndarray, fb: np.ndarray, disagree: np.ndarray, labels: np.ndarray
) -> np.ndarray:
    """(F,) bool mask of the faces to flip so that every pair of neighbours agrees.

    ``fa``, ``fb`` are the two faces of each interior edge and ``disagree`` says whether they
    traverse it in the same direction (one of them must flip); ``labels`` are the faces'
    connected components. The relative orientation is propagated along a breadth-first spanning
    forest of the face graph (one root per component, its first face); the parity of each face's
    path to its root is found by pointer jumping (log-depth array passes, no loop over faces).
    """
    from scipy.sparse import coo_matrix
    from scipy.sparse.csgraph import breadth_first_order

    adj = coo_matrix((np.ones(len(fa)), (fa, fb)), shape=(n_f, n_f)).tocsr()
    adj = (adj + adj.T).tocsr()
    pred = np.full(n_f, -1, dtype=np.int64)
    roots = np.unique(labels, return_index=True)[1]
    for root in roots:  # one call per connected component, not per face
        _, p = breadth_first_order(adj, root, directed=False, return_predecessors=True)
        sel = p >= 0
        pred[sel] = p[sel]
    is_root = pred < 0
    parent = np.where(is_root, np.arange(n_f), pred)
    # relation of each face to its parent, looked up among the face pairs by a sorted key
    pair_key = np.minimum(fa, fb) * n_f + np.maximum(fa, fb)
    srt = np.argsort(pair_key)
    child = np.flatnonzero(~is_root)
    ck = np.minimum(child, parent[child]) * n_f + np.maximum(child, parent[child])
    parity = np.zeros(n_f, dtype=bool)
    parity[child] = disagree[srt[np.searchsorted(pair_key, ck, sorter=srt)]]
    anc = parent.copy()
    for _ in range(64):  # pointer jumping: at most log2(depth) passes
        if np.all(is_root[anc]):
            break
        parity = parity ^ parity[anc]
        anc = anc[anc]
    return parity


def check_orientable(f: np.ndarray, where: str) -> None:
    """Raise MeshQualityError when some edge is still traversed twice the same way."""
    half = np.concatenate([f[:, [0, 1]], f[:, [1, 2]], f[:, [2, 0]]])
    directed = half[:, 0] * (int(f.max()) + 1) + half[:, 1]
    if len(np.unique(directed)) < len(directed):
        raise MeshQualityError(where, "is not orientable (no consistent inside and outside)")


def flip_faces(f: np.ndarray, flip: np.ndarray) -> np.ndarray:
    out = f.copy()
    out[flip] = f[flip][:, ::-1]
    return out


def check_mesh(mesh: TriangleMesh) -> TriangleMesh:
    """Check and repair a grain mesh: closed, consistently outward-oriented, one component.

    Parameters
    ----------
    mesh : TriangleMesh
        Any triangle mesh (possibly a triangle soup with duplicated vertices, as STL stores it).

    Returns
    -------
    TriangleMesh
        The repaired mesh, same name, unit and source, with one note per repair appended to
        ``mesh.notes``. A mesh that needs no repair comes back with the same arrays and notes.

    Raises
    ------
    MeshQualityError
        Fewer than 4 vertices or no face, an open or non-manifold surface (the message gives the
        numbers of boundary and non-manifold edges), a non-orientable one, or a zero or negative
        volume after repair. The message starts with ``mesh.source`` (or the name).
    """
    where = _where(mesh)
    v = np.asarray(mesh.vertices, dtype=np.float64)
    f = np.asarray(mesh.faces, dtype=np.int64)
    if len(v) < 4 or len(f) < 4:
        raise MeshQualityError(where, f"has {len(v)} vertices and {len(f)} faces; a closed "
                                      "surface needs at least 4 of each")
    if not np.isfinite(v).all():
        raise MeshQualityError(where, "has NaN or infinite vertex coordinates")
    notes: list[str] = []
    v, f = _merge_vertices(v, f, notes)
    f = _clean_faces(v, f, notes)
    if len(f) < 4:
        raise MeshQualityError(where, f"has only {len(f)} faces left after removing degenerate ones")
    v, f = _drop_unused(v, f)

    _, _, counts = _edges(f)
    boundary, nonmanifold = int((counts == 1).sum()), int((counts > 2).sum())
    if boundary or nonmanifold:
        raise MeshQualityError(
            where, f"is not a closed surface: {boundary} boundary edges (used by one face) and "
                   f"{nonmanifold} non-manifold edges (used by more than two faces)")

    oriented, labels, flip = _orient(f, where)
    n_comp = int(labels.max()) + 1
    vols = np.bincount(labels, weights=signed_volumes(v - v.mean(axis=0), oriented),
                       minlength=n_comp)
    flip = flip ^ (vols < 0)[labels]
    vols = np.abs(vols)
    if flip.any():
        f = flip_faces(f, flip)
        notes.append(f"reversed {int(flip.sum())} of {len(f)} faces for a consistent outward "
                     "orientation")
    if n_comp > 1:
        keep = int(np.argmax(vols))
        cavities = _inner_shells(v, f, labels, keep, vols)
        if cavities:
            share = sum(vols[c] for c in cavities) / vols[keep]
            notes.append(f"{len(cavities)} inner shell(s) inside the outer surface (cavities of "
                         f"{100 * share:.3g}% of its volume): the grain is measured as solid, "
                         "the cavities are ignored")
        others = np.delete(vols, keep)
        share = others.sum() / vols.sum() if vols.sum() > 0 else 0.0
        shown = ", ".join(f"{x:.4g}" for x in np.sort(others)[::-1][:5])
        more = f" and {len(others) - 5} more" if len(others) > 5 else ""
        notes.append(f"kept the largest of {n_comp} components (others: volumes {shown}{more}; "
                     f"{100 * share:.2g}% of the total volume dropped)")
        f = f[labels == keep]
        v, f = _drop_unused(v, f)

    diag = float(np.linalg.norm(np.ptp(v, axis=0)))
    volume = float(signed_volumes(v - v.mean(axis=0), f).sum())
    if not volume > _VOLUME_TOL * diag**3:
        raise MeshQualityError(where, f"has zero or negative volume after repair ({volume:.3g})")
    if not notes:
        return mesh
    return mesh.with_(vertices=v, faces=f, notes=mesh.notes + tuple(notes))


def check_shell(mesh: TriangleMesh) -> TriangleMesh:
    """:func:`check_mesh` of a mesh that is one closed, outward-oriented shell by construction
    (the implicit surface's marching tetrahedra): when merging duplicate vertices and cleaning
    degenerate or duplicate faces change nothing, and note nothing but zero-area faces kept
    (which close the shell), the mesh is returned as :func:`check_mesh` would return it (with
    that note) without the edge, orientation and component passes; otherwise
    :func:`check_mesh` runs whole."""
    v = np.asarray(mesh.vertices, dtype=np.float64)
    f = np.asarray(mesh.faces, dtype=np.int64)
    if len(v) < 4 or len(f) < 4 or not np.isfinite(v).all():
        return check_mesh(mesh)
    notes: list[str] = []
    v2, f2 = _merge_vertices(v, f, notes)
    if notes or len(v2) != len(v):
        return check_mesh(mesh)
    f2 = _clean_faces(v2, f2, notes, shell=True)
    sliver = _SLIVER_NOTE.split("{}")
    if len(f2) != len(f) or not all(n.startswith(sliver[0]) and n.endswith(sliver[1])
                                    for n in notes):
        return check_mesh(mesh)
    return mesh.with_(notes=mesh.notes + tuple(notes)) if notes else mesh


def _inner_shells(v, f, labels, keep: int, vols, limit: int = 20) -> list[int]:
    """Components (of the ``limit`` largest others) lying inside component ``keep``: cavities.

    A component is inside when one of its vertices has generalized winding number ~1 with
    respect to the kept surface (sum of the signed solid angles of its triangles over 4 pi).
    """
    outer = f[labels == keep]
    used = v[np.unique(outer)]
    lo, hi = used.min(axis=0), used.max(axis=0)
    found = []
    for comp in np.argsort(vols)[::-1]:
        if comp == keep:
            continue
        if len(found) + 1 > limit:
            break
        point = v[f[labels == comp][0, 0]]
        if np.any(point < lo) or np.any(point > hi):
            continue
        if abs(winding_number(v, outer, point)) > 0.5:
            found.append(int(comp))
    return found


def _winding_loops(v, f, p):
    """Plain loop of :func:`winding_number`, written for numba."""
    total = 0.0
    for t in range(f.shape[0]):
        a0 = v[f[t, 0], 0] - p[0]
        a1 = v[f[t, 0], 1] - p[1]
        a2 = v[f[t, 0], 2] - p[2]
        b0 = v[f[t, 1], 0] - p[0]
        b1 = v[f[t, 1], 1] - p[1]
        b2 = v[f[t, 1], 2] - p[2]
        c0 = v[f[t, 2], 0] - p[0]
        c1 = v[f[t, 2], 1] - p[1]
        c2 = v[f[t, 2], 2] - p[2]
        la = np.sqrt(a0 * a0 + a1 * a1 + a2 * a2)
        lb = np.sqrt(b0 * b0 + b1 * b1 + b2 * b2)
        lc = np.sqrt(c0 * c0 + c1 * c1 + c2 * c2)
        det = a0 * (b1 * c2 - b2 * c1) - a1 * (b0 * c2 - b2 * c0) + a2 * (b0 * c1 - b1 * c0)
        den = (la * lb * lc + (a0 * b0 + a1 * b1 + a2 * b2) * lc
               + (b0 * c0 + b1 * c1 + b2 * c2) * la + (c0 * a0 + c1 * a1 + c2 * a2) * lb)
        total += 2.0 * np.arctan2(det, den)
    return total / (4.0 * np.pi)


@functools.lru_cache(maxsize=1)
def _winding_compiled():
    return compile_loops(_winding_loops)


def winding_number(vertices, faces, point, *, compiled: bool = True) -> float:
    """Generalized winding number of ``point`` with respect to the triangles ``faces``: the sum
    of their signed solid angles seen from it over 4 pi (Van Oosterom and Strackee's formula):
    1 inside a closed outward surface, 0 outside, -1 inside an inward one. One compiled pass
    when numba is installed (``compiled=False``: the numpy expression, equal to rounding)."""
    v = np.ascontiguousarray(vertices, dtype=np.float64)
    f = np.ascontiguousarray(faces, dtype=np.int64)
    p = np.ascontiguousarray(point, dtype=np.float64)
    loops = _winding_compiled() if compiled else None
    if loops is not None:
        return float(loops(v, f, p))
    a, b, c = (v[f[:, i]] - p for i in range(3))
    la, lb, lc = (np.linalg.norm(x, axis=1) for x in (a, b, c))
    det = np.einsum("ij,ij->i", a, np.cross(b, c))
    den = (la * lb * lc + np.einsum("ij,ij->i", a, b) * lc + np.einsum("ij,ij->i", b, c) * la
           + np.einsum("ij,ij->i", c, a) * lb)
    return float(np.sum(2.0 * np.arctan2(det, den)) / (4.0 * np.pi))


#: Phrases of the notes of :func:`check_mesh` and the readers that say part of a file was not
#: used as it stands (a dropped component, an ignored cavity, ignored bytes, a format told by
#: content): the command line shows the notes holding one by default, the others with -v.
WARNING_NOTES = ("kept the largest of", "inner shell", "ignored", "read as")


def _drop_unused(v: np.ndarray, f: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    used = np.zeros(len(v), dtype=bool)
    used[f.ravel()] = True
    if used.all():
        return v, f
    remap = np.cumsum(used) - 1
    return v[used], remap[f]
