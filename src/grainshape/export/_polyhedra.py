"""Convex hulls and vertex reduction of grains for polyhedral DEM contact.

Polyhedral contact detection in DEM codes (YADE ``Polyhedra``, LMGC90 ``POLYR``) costs time with
every vertex and most codes only handle convex bodies. This module turns grain meshes into convex
polyhedra with a bounded number of vertices and reports, per grain, what that changed.

Methods of :func:`reduce_vertices`
----------------------------------
``"hull"``
    Greedy removal of convex-hull vertices. At each round every hull vertex ``v`` gets the cost
    ``sum over its faces (a, b, c) of vol(tetrahedron(c_v, a, b, c))`` where ``c_v`` is the mean
    of its neighbours: the volume between its star of triangles and the (mean) plane of its link,
    which is the volume lost when ``v`` is removed and the hole is closed by the hull (exact for a
    planar link). The cheapest vertices, pairwise non-adjacent, are removed and the hull rebuilt.
    The result is always convex and keeps a subset of the original hull vertices.
``"quadric"``
    Quadric error edge-collapse decimation (Garland-Heckbert) by the optional dependency
    ``fast-simplification``; keeps concavities. The face target is lowered until the result is
    a closed, positive-volume surface within the bound (else MeshQualityError).
``"clustering"``
    Vertex clustering on a regular grid: among 80 cell sizes from coarse to fine, the finest
    whose clusters (each replaced by the mean of its vertices) are at most ``max_vertices`` and
    still form a closed, consistently oriented, positive-volume surface (after removing the
    zero-volume fins that pinched cells leave). No dependency, keeps concavities; coarser and
    rougher than ``"quadric"``; MeshQualityError when no cell size works (measured on 40 stones:
    all reach 24 vertices, 39 reach 12, 25 reach 4).
``"auto"``
    ``"hull"`` when the mesh is convex (volume equal to its hull volume within 1e-9), else
    ``"quadric"`` when ``fast-simplification`` is installed, else ``"clustering"``, and
    ``"hull"`` when that finds no closed surface. The method used is recorded in the mesh
    notes and in the report.
"""

from __future__ import annotations

from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass

import numpy as np

from ..errors import MeshQualityError, ParameterError
from ..mesh import TriangleMesh, cross_rows
from ._common import as_mesh_list, check_max_vertices, volume_area_centroid
from ._deviation import _deviation, surface_deviation

__all__ = [
    "ReductionReport",
    "convex_hull",
    "convex_hulls",
    "convexify",
    "reduce_vertices",
    "reduce_meshes",
    "prepare_polyhedra",
    "surface_deviation",
]

_METHODS = ("auto", "hull", "quadric", "clustering")
#: Share of the excess vertices removed per round of the greedy hull reduction.
_ROUND_FRACTION = 0.25
#: Relative tolerance on V / V_hull for a mesh to count as convex.
_CONVEX_TOL = 1e-9


# --------------------------------------------------------------------------------------------
# convex hulls


def _hull_simplices(points: np.ndarray, label: str) -> np.ndarray:
    """(F, 3) outward triangles of the convex hull of ``points`` (indices into ``points``)."""
    from ..geometry._hull import convex_hull

    return convex_hull(points, where=label).faces


def _compact(points: np.ndarray, faces: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Drop the points no face uses; return the used points and the re-indexed faces."""
    used, inverse = np.unique(faces, return_inverse=True)
    return points[used], inverse.reshape(faces.shape).astype(np.int64)


def _label(mesh: TriangleMesh) -> str:
    return mesh.name or mesh.source or "grain"


def convex_hull(mesh: TriangleMesh) -> TriangleMesh:
    """The convex hull of a grain, as a closed outward-oriented triangle mesh.

    Parameters
    ----------
    mesh : TriangleMesh
        Any mesh (its faces are not used, only its vertices (V, 3)).

    Returns
    -------
    TriangleMesh
        Vertices (H, 3): the hull vertices (a subset of ``mesh.vertices``); faces (2H - 4, 3)
        triangles with outward normals (coplanar hull facets are triangulated). Name, unit and
        source are kept; a note records the step.

    Raises
    ------
    MeshQualityError
        The points are flat or fewer than 4 (no 3D hull).
    """
    if not isinstance(mesh, TriangleMesh):
        raise ParameterError(f"`mesh` must be a TriangleMesh, got {type(mesh).__name__}")
    simplices = _hull_simplices(mesh.vertices, _label(mesh))
    v, f = _compact(mesh.vertices, simplices)
    return mesh.with_(vertices=v, faces=f,
                      notes=mesh.notes + (f"convex hull: {len(mesh.vertices)} -> {len(v)} vertices",))


def convex_hulls(meshes: Sequence[TriangleMesh], *,
                 progress: Callable[[Iterable], Iterable] | None = None) -> list[TriangleMesh]:
    """:func:`convex_hull` of each grain, in order."""
    meshes = as_mesh_list(meshes)
    items = meshes if progress is None else progress(meshes)
    return [convex_hull(m) for m in items]


def _is_convex(mesh: TriangleMesh) -> bool:
    simplices = _hull_simplices(mesh.vertices, _label(mesh))
    hull_volume = volume_area_centroid(mesh.vertices, simplices)[0]
    volume = volume_area_centroid(mesh.vertices, mesh.faces)[0]
    return abs(hull_volume - volume) <= _CONVEX_TOL * abs(hull_volume)


# --------------------------------------------------------------------------------------------
# vertex reduction


def _greedy_hull(points: np.ndarray, max_vertices: int, label: str,
                 fraction: float = _ROUND_FRACTION) -> tuple[np.ndarray, np.ndarray]:
    """Reduce the hull of ``points`` to at most ``max_vertices`` vertices (see module docstring)."""
    pts, faces = _compact(points, _hull_simplices(points, label))
    while len(pts) > max_vertices:
        h = len(pts)
        # Directed half-edges a -> b: in a closed hull every neighbour of a appears exactly once.
        a = faces.ravel()
        b = faces[:, [1, 2, 0]].ravel()
        count = np.bincount(a, minlength=h).astype(np.float64)
        link_mean = np.stack([np.bincount(a, weights=pts[b, k], minlength=h) for k in range(3)],
                             axis=1) / count[:, None]
        tri = pts[faces]
        cost = np.zeros(h)
        for k in range(3):
            apex = link_mean[faces[:, k]]
            d = tri - apex[:, None, :]
            vol = np.einsum("ij,ij->i", d[:, 0], cross_rows(d[:, 1], d[:, 2])) / 6.0
            cost += np.bincount(faces[:, k], weights=np.abs(vol), minlength=h)
        n_remove = max(1, min(h - max_vertices, int(fraction * (h - max_vertices))))
        # Pairwise non-adjacent cheapest vertices (their costs do not interact).
        order = np.argsort(cost, kind="stable")
        indptr = np.concatenate([[0], np.cumsum(np.bincount(a, minlength=h))])
        neighbours = b[np.argsort(a, kind="stable")]
        blocked = np.zeros(h, dtype=bool)
        remove = []
        for v in order:
            if blocked[v]:
                continue
            remove.append(v)
            if len(remove) == n_remove:
                break
            blocked[v] = True
            blocked[neighbours[indptr[v]:indptr[v + 1]]] = True
        keep = np.ones(h, dtype=bool)
        keep[remove] = False
        pts = pts[keep]
        pts, faces = _compact(pts, _hull_simplices(pts, label))
    return pts, faces


def _clean_faces(v: np.ndarray, f: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Drop faces with a repeated vertex; merge faces on the same three vertices (a pair of
    opposite ones is a zero-volume fin and goes, like-oriented copies leave one); then drop
    unused vertices."""
    f = f[(f[:, 0] != f[:, 1]) & (f[:, 1] != f[:, 2]) & (f[:, 0] != f[:, 2])]
    if len(f) == 0:
        return v[:0], f
    srt = np.sort(f, axis=1)
    # +1 when the face is a cyclic rotation of its sorted vertices (same orientation), else -1
    even = ((f == srt).all(axis=1) | (f == srt[:, [1, 2, 0]]).all(axis=1)
            | (f == srt[:, [2, 0, 1]]).all(axis=1))
    parity = np.where(even, 1.0, -1.0)
    _, first, inverse = np.unique(srt, axis=0, return_index=True, return_inverse=True)
    net = np.bincount(inverse.ravel(), weights=parity)
    keep = np.sort(first[net != 0])
    out = f[keep]
    flip = np.sign(net[inverse.ravel()[keep]]) != parity[keep]
    out[flip] = out[flip][:, ::-1]
    if len(out) == 0:
        return v[:0], out
    return _compact(v, out)


def _is_closed(faces: np.ndarray, n_vertices: int) -> bool:
    """Every directed edge appears once and its reverse once: closed, consistently oriented."""
    if len(faces) < 4:
        return False
    d = faces[:, [0, 1, 1, 2, 2, 0]].reshape(-1, 2).astype(np.int64)
    fwd = d[:, 0] * n_vertices + d[:, 1]
    rev = d[:, 1] * n_vertices + d[:, 0]
    fwd_sorted = np.sort(fwd)
    if (np.diff(fwd_sorted) == 0).any():
        return False
    return bool(np.array_equal(fwd_sorted, np.sort(rev)))


def _cluster(mesh: TriangleMesh, max_vertices: int) -> tuple[np.ndarray, np.ndarray]:
    v, f = mesh.vertices, mesh.faces
    lo = v.min(axis=0)
    size = float(np.ptp(v, axis=0).max())

    def attempt(cell: float):
        ijk = np.floor((v - lo) / cell).astype(np.int64)
        dims = ijk.max(axis=0) + 1
        key = ijk[:, 0] + dims[0] * (ijk[:, 1] + dims[1] * ijk[:, 2])
        _, label, counts = np.unique(key, return_inverse=True, return_counts=True)
        centres = np.stack([np.bincount(label, weights=v[:, k]) for k in range(3)], 1)
        centres /= counts[:, None]
        return _clean_faces(centres, label[f])

    # Coarse to fine cell sizes; keep the finest closed result within the bound. (The vertex
    # count is not monotonic in the cell size and coarse grids can pinch the surface, so every
    # candidate is checked to be closed and consistently oriented.)
    best = None
    for cell in size * np.geomspace(0.5, 1e-3, 80):
        cv, cf = attempt(cell)
        if len(cv) > max_vertices:
            if best is not None:
                break
            continue
        if (len(cv) >= 4 and _is_closed(cf, len(cv)) and volume_area_centroid(cv, cf)[0] > 0
                and (best is None or len(cv) >= len(best[0]))):
            best = (cv, cf)
    if best is None:
        raise MeshQualityError(
            _label(mesh), f"vertex clustering finds no closed surface with at most "
                          f"{max_vertices} vertices; use method='hull' (convex) or 'quadric' "
                          "(pip install 'grainshape[quadric]')")
    return best


def _quadric(mesh: TriangleMesh, max_vertices: int) -> tuple[np.ndarray, np.ndarray]:
    try:
        import fast_simplification
    except ImportError as exc:
        raise ParameterError(
            "`method='quadric'` needs the package fast-simplification "
            "(pip install 'grainshape[quadric]'); use method='clustering' or 'hull'") from exc
    v = np.array(mesh.vertices, dtype=np.float64, order="C")
    f = np.array(mesh.faces, dtype=np.int32, order="C")
    # A closed genus-0 surface has F = 2V - 4 faces. Lower the face target until the result
    # has few enough vertices and is a closed, positive-volume surface (a collapse can pinch it).
    target = max(4, 2 * max_vertices - 4)
    for _ in range(40):
        if target >= len(f):
            rv, rf = _clean_faces(mesh.vertices, mesh.faces)
        else:
            rv, rf = fast_simplification.simplify(v, f, target_count=target)
            rv, rf = _clean_faces(np.asarray(rv, np.float64), np.asarray(rf, np.int64))
        if (len(rv) <= max_vertices and _is_closed(rf, len(rv))
                and volume_area_centroid(rv, rf)[0] > 0):
            return rv, rf
        step = 2 * (len(rv) - max_vertices) if len(rv) > max_vertices else 2
        target -= max(2, step)
        if target < 4:
            break
    raise MeshQualityError(
        _label(mesh), f"quadric decimation finds no closed surface with at most {max_vertices} "
                      "vertices; use method='hull'")


def _resolve_method(mesh: TriangleMesh, method: str) -> str:
    if method not in _METHODS:
        raise ParameterError(f"`method` must be one of {_METHODS}, got {method!r}")
    if method != "auto":
        return method
    if _is_convex(mesh):
        return "hull"
    try:
        import fast_simplification  # noqa: F401
    except ImportError:
        return "clustering"
    return "quadric"


def _reduce(mesh: TriangleMesh, max_vertices: int, method: str) -> tuple[TriangleMesh, str]:
    auto = method == "auto"
    method = _resolve_method(mesh, method)
    n0 = len(mesh.vertices)
    extra = ""
    if method == "hull":
        v, f = _greedy_hull(mesh.vertices, max_vertices, _label(mesh))
    elif n0 <= max_vertices:
        return mesh, method
    else:
        try:
            v, f = (_quadric if method == "quadric" else _cluster)(mesh, max_vertices)
        except MeshQualityError:
            if not auto:
                raise
            # "auto": a convex result rather than none (reported in the notes and the report).
            extra = f", {method} found no closed surface"
            method = "hull"
            v, f = _greedy_hull(mesh.vertices, max_vertices, _label(mesh))
    note = f"vertices reduced ({method}{extra}): {n0} -> {len(v)} (max {max_vertices})"
    return mesh.with_(vertices=v, faces=f, notes=mesh.notes + (note,)), method


def reduce_vertices(mesh: TriangleMesh, max_vertices: int, *, method: str = "auto") -> TriangleMesh:
    """A version of the grain with at most ``max_vertices`` vertices.

    Parameters
    ----------
    mesh : TriangleMesh
        Closed grain surface, vertices (V, 3), faces (F, 3).
    max_vertices : int
        Upper bound on the vertex count, at least 4.
    method : {"auto", "hull", "quadric", "clustering"}
        See the module docstring. ``"hull"`` always returns a convex polyhedron whose vertices
        are a subset of the hull vertices of ``mesh`` (the hull itself when it already has few
        enough vertices).

    Returns
    -------
    TriangleMesh
        Vertices (<= max_vertices, 3), outward faces; name, unit and source kept, a note added.

    Raises
    ------
    ParameterError
        ``max_vertices`` not an integer >= 4, unknown ``method``.
    MeshQualityError
        Flat input, or a method that cannot reach the bound (clustering of a tiny bound).
    """
    if not isinstance(mesh, TriangleMesh):
        raise ParameterError(f"`mesh` must be a TriangleMesh, got {type(mesh).__name__}")
    n = check_max_vertices(max_vertices)
    if n is None:
        raise ParameterError("`max_vertices` must be an integer >= 4, got None")
    return _reduce(mesh, n, method)[0]


@dataclass(frozen=True, eq=False)
class ReductionReport:
    """What convexification and/or vertex reduction changed, per grain (arrays of length G).

    Attributes
    ----------
    names : tuple of str
        Grain names.
    method : tuple of str
        Method used per grain ("hull-full" for an exact convex hull, "hull", "quadric",
        "clustering", "none").
    max_vertices : int or None
        The requested bound (None: no reduction).
    n_vertices_before, n_vertices_after : (G,) int64 arrays
    volume_before, volume_after : (G,) float64 arrays
        Exact volumes (definitions: docs/architecture.md).
    relative_volume_change : (G,) float64 array
        ``volume_after / volume_before - 1`` (positive for a hull, negative for a reduced hull
        of a convex grain).
    sphericity_before, sphericity_after : (G,) float64 arrays
        Wadell sphericity ``pi^(1/3) (6 V)^(2/3) / A``.
    max_deviation : (G,) float64 array
        :func:`surface_deviation` between the input and the output grain divided by the
        equivalent radius ``(3 V_before / 4 pi)^(1/3)``.
    """

    names: tuple[str, ...]
    method: tuple[str, ...]
    max_vertices: int | None
    n_vertices_before: np.ndarray
    n_vertices_after: np.ndarray
    volume_before: np.ndarray
    volume_after: np.ndarray
    relative_volume_change: np.ndarray
    sphericity_before: np.ndarray
    sphericity_after: np.ndarray
    max_deviation: np.ndarray

    def table(self) -> dict[str, np.ndarray]:
        """Per-grain columns for :func:`grainshape.export.write_properties_csv` (names apart)."""
        return {
            "method": np.asarray(self.method),
            "n_vertices_before": self.n_vertices_before,
            "n_vertices_after": self.n_vertices_after,
            "volume_before": self.volume_before,
            "volume_after": self.volume_after,
            "relative_volume_change": self.relative_volume_change,
            "sphericity_before": self.sphericity_before,
            "sphericity_after": self.sphericity_after,
            "max_deviation": self.max_deviation,
        }

    def summary_table(self) -> tuple[tuple[str, ...], list[tuple]]:
        """Printable ``(headers, rows)``: median and worst change over the grains."""
        rows = []
        for label, values in (
            ("vertices after", self.n_vertices_after.astype(np.float64)),
            ("relative volume change", self.relative_volume_change),
            ("sphericity change", self.sphericity_after - self.sphericity_before),
            ("max surface deviation / R_eq", self.max_deviation),
        ):
            worst = values[np.argmax(np.abs(values))] if values.size else float("nan")
            rows.append((label, float(np.median(values)), float(worst)))
        return ("quantity", "median", "worst"), rows

    def summary(self) -> dict[str, float]:
        """Means and extremes over the grains (for logs and reports)."""
        rv = self.relative_volume_change
        return {
            "n_grains": len(self.names),
            "mean_relative_volume_change": float(rv.mean()),
            "max_abs_relative_volume_change": float(np.abs(rv).max()),
            "mean_max_deviation": float(self.max_deviation.mean()),
            "max_max_deviation": float(self.max_deviation.max()),
            "mean_vertices_after": float(self.n_vertices_after.mean()),
        }

    def to_dict(self) -> dict:
        """JSON-ready dictionary (lists of plain numbers)."""
        d = {"names": list(self.names), "max_vertices": self.max_vertices}
        for key, value in self.table().items():
            d[key] = value.tolist()
        d["summary"] = self.summary()
        return d


def _prepare_one(mesh: TriangleMesh, *, convex: bool, max_vertices: int | None,
                 method: str) -> tuple[TriangleMesh, str, tuple[float, float, float, float, float]]:
    """One grain of :func:`prepare_polyhedra`: the result, the method used and
    ``(volume, area) before, (volume, area) after, deviation`` (a top-level function, so that
    it pickles for worker processes)."""
    if convex and max_vertices is not None:
        out, used = _reduce(mesh, max_vertices, "hull")
    elif convex:
        out, used = convex_hull(mesh), "hull-full"
    elif max_vertices is not None:
        out, used = _reduce(mesh, max_vertices, method)
    else:
        out, used = mesh, "none"
    vb, ab, _ = volume_area_centroid(mesh.vertices, mesh.faces)
    va, aa, _ = volume_area_centroid(out.vertices, out.faces)
    dev = 0.0 if out is mesh else _deviation(mesh, out, b_convex=used.startswith("hull"))
    return out, used, (vb, ab, va, aa, dev)


def _report(before: Sequence[TriangleMesh], after: Sequence[TriangleMesh], methods: Sequence[str],
            stats: np.ndarray, max_vertices: int | None) -> ReductionReport:
    vb, ab, va, aa, dev = stats.T

    def sphericity(v, a):
        return np.pi ** (1.0 / 3.0) * (6.0 * v) ** (2.0 / 3.0) / a

    r_eq = (3.0 * vb / (4.0 * np.pi)) ** (1.0 / 3.0)
    return ReductionReport(
        names=tuple(m.name for m in before),
        method=tuple(methods),
        max_vertices=max_vertices,
        n_vertices_before=np.array([len(m.vertices) for m in before], dtype=np.int64),
        n_vertices_after=np.array([len(m.vertices) for m in after], dtype=np.int64),
        volume_before=vb,
        volume_after=va,
        relative_volume_change=va / vb - 1.0,
        sphericity_before=sphericity(vb, ab),
        sphericity_after=sphericity(va, aa),
        max_deviation=dev / r_eq,
    )


def prepare_polyhedra(meshes: Sequence[TriangleMesh], *, convex: bool = True,
                      max_vertices: int | None = None, method: str = "auto",
                      progress: Callable[[Iterable], Iterable] | None = None,
                      jobs: int = 1, scheduler=None,
                      ) -> tuple[list[TriangleMesh], ReductionReport]:
    """Convex hull and/or vertex reduction of each grain, with the report of what changed.

    Parameters
    ----------
    meshes : sequence of TriangleMesh
        G grains.
    convex : bool
        Replace each grain by its convex hull (before the reduction).
    max_vertices : int, optional
        Reduce each grain to at most this many vertices (>= 4). With ``convex=True`` the
        reduction is the greedy hull method whatever ``method`` says.
    method : {"auto", "hull", "quadric", "clustering"}
        Reduction method for ``convex=False`` (see :func:`reduce_vertices`).
    progress : callable, optional
        Wraps the iterable of grains (e.g. a tqdm progress bar).
    jobs, scheduler
        Worker processes / Dask scheduler (:func:`grainshape.parallel.map_grains`); the
        results do not depend on them. The hull of each grain (Qhull) is per-grain work.

    Returns
    -------
    grains : list of TriangleMesh
        G processed grains, in order.
    report : ReductionReport
    """
    from functools import partial

    from ..parallel import map_grains

    meshes = as_mesh_list(meshes)
    n = check_max_vertices(max_vertices)
    if method not in _METHODS:
        raise ParameterError(f"`method` must be one of {_METHODS}, got {method!r}")
    results = map_grains(partial(_prepare_one, convex=bool(convex), max_vertices=n, method=method),
                         meshes, jobs=jobs, scheduler=scheduler, progress=progress)
    out = [r[0] for r in results]
    return out, _report(meshes, out, [r[1] for r in results],
                        np.array([r[2] for r in results], dtype=np.float64).reshape(-1, 5), n)


def convexify(meshes: Sequence[TriangleMesh], *,
              progress: Callable[[Iterable], Iterable] | None = None, jobs: int = 1,
              scheduler=None) -> tuple[list[TriangleMesh], ReductionReport]:
    """Convex hull of each grain and the relative volume change per grain.

    Returns
    -------
    hulls : list of TriangleMesh
        G convex hulls (see :func:`convex_hull`).
    report : ReductionReport
        ``relative_volume_change = V_hull / V - 1 >= 0`` (that is ``1 / convexity - 1``) and
        ``max_deviation`` the deepest concavity relative to the equivalent radius.
    """
    return prepare_polyhedra(meshes, convex=True, progress=progress, jobs=jobs,
                             scheduler=scheduler)


def reduce_meshes(meshes: Sequence[TriangleMesh], max_vertices: int, *, method: str = "auto",
                  progress: Callable[[Iterable], Iterable] | None = None, jobs: int = 1,
                  scheduler=None) -> tuple[list[TriangleMesh], ReductionReport]:
    """:func:`reduce_vertices` of each grain, with the per-grain :class:`ReductionReport`
    (``jobs`` / ``scheduler``: see :func:`prepare_polyhedra`)."""
    if check_max_vertices(max_vertices) is None:
        raise ParameterError("`max_vertices` must be an integer >= 4, got None")
    return prepare_polyhedra(meshes, convex=False, max_vertices=max_vertices, method=method,
                             progress=progress, jobs=jobs, scheduler=scheduler)
