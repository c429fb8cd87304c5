"""From the content of a scan file to a closed grain surface, with a report of what was done.

:func:`surface_from_scan` is the one entry point (``grainshape.io.load_grain`` calls it):

* **point clouds** (``faces is None``), by the ``surface`` rule:

  - ``"star"``: :func:`~grainshape.io.surface_from_points`, the star triangulation through the
    points themselves: exact for clean vertex sets, jagged for noisy scans;
  - ``"fit"``: :func:`~grainshape.scan.clean_points` (floor, stray points, debris, normals),
    then :func:`~grainshape.scan.fit_radial_surface`, the robust smooth fit of the radial
    function, made for noisy scans, holes and a missing bottom;
  - ``"auto"`` (default): the fit, unless the points look like a clean vertex set: the cleaning
    removed at most ``STAR_REMOVED`` (0.1 %) of them, the fit's robust noise estimate is below ``STAR_NOISE`` (0.1 %) of the
    cloud's diagonal, the star triangulation of the cleaned points succeeds and its area exceeds the
    fitted surface's by at most ``STAR_ROUGHNESS`` (2 %); then the points lie on the surface
    already, and the star mesh through them is exact where the fit rounds sharp edges. Otherwise the fit: noise makes the star mesh
    rougher, and its area higher, than the surface (8 % to 50 % at 0.2 % to 1 % noise,
    docs/scans.md), and the fit is within 1 % there.

* **meshes**: a closed mesh goes through :func:`~grainshape.io.check_mesh` as before. An open,
  holed or non-manifold one (``surface="auto"``) through :func:`~grainshape.scan.close_mesh`
  (holes filled, debris dropped, non-manifold edges cut out and refilled), then ``check_mesh``.
  ``surface="fit"`` re-surfaces a mesh as a point cloud: its vertices with their normals (topped
  up to 30 000 points by samples of its triangles): for meshes that are noisy as well as open. ``"star"`` triangulates the
  mesh's vertices as a point cloud.

The :class:`ScanReport` says, per grain, what was found and done.
"""

from __future__ import annotations

import re
from dataclasses import asdict, dataclass, fields

import numpy as np

from ..errors import MeshQualityError, ParameterError, StarShapeError
from ..geometry._hull import hull_volume
from ..mesh import TriangleMesh
from ._check import check_mesh, volume_centroid, winding_number
from ._gaps import unsupported_area
from ._pointcloud import surface_from_points
from ._repair import DEFAULT_MAX_FILLED, close_mesh, vertex_cloud

__all__ = ["ScanReport", "surface_from_scan", "SURFACES", "STAR_ROUGHNESS", "check_surface"]

#: the surface reconstructions that ``surface=`` (``--surface``) accepts
SURFACES = ("auto", "star", "fit", "implicit")
#: auto rule: the implicit surface replaces the radial fit when the fit leaves more than this
#: share of the points off its surface (a concave grain; docs/scans.md)
OFF_LIMIT = 0.01
#: the implicit surface is taken only when its volume is at least this share of the radial fit's
#: (the fit fills a concavity, it does not halve a grain; a hole wider than the band lets the
#: outside into the implicit surface's inside) ...
IMPLICIT_VOLUME_FIT = 0.7
#: ... and at most this share of the convex hull of its points (an inside that ran out past the
#: band's edge holds more than the hull of the points; the implicit distance bulges about 2 % of
#: the volume between sparse corners). The bound is not taken from the fit: a fit that rounds
#: edges off between sparse points holds less than the grain (the exact vertex set of stone_128
#: refined at levels 0 to 3: fit 11.5 % under the stone's volume, the implicit surface 0.4 % over
#: it, 113 % of the fit's)
IMPLICIT_VOLUME_HULL = 1.05
#: ... and only for clouds of at least this many points (a coarse vertex set of a few hundred
#: points is too sparse for the implicit distance: the fit, or the star mesh, describes it better)
IMPLICIT_MIN_POINTS = 2000
#: dropping more than this share of a cloud's points as debris is a warning
DEBRIS_WARN = 0.1
#: auto rule: the star mesh is kept when its area is at most this much above the fitted one's
STAR_ROUGHNESS = 0.02
#: auto rule: the star mesh is tried only when the fit's noise estimate is below this share of the
#: cloud's diagonal (clean points; at 0.2 % noise of d_eq the estimate is 0.17 % of the diagonal)
STAR_NOISE = 1e-3
#: auto rule: ... or when the points' robust height above their neighbours' planes is below
#: this share of the diagonal (the vertices of a mesh, however unevenly spread: 0.03 % where
#: neighbours span edges; 0.2 % noise of d_eq gives about 0.1 % of the diagonal)
STAR_EXACT = 5e-4
#: auto rule: ... and when the cleaning removed at most this share of the points
STAR_REMOVED = 1e-3
#: auto rule: ... and when at most this share of its area lies in triangles that bridge (an
#: edge longer than STAR_BRIDGE_EDGE times the larger local spacing of its ends; at most 2.3 %
#: on the vertex sets of the star-shaped test stones, 9.8 % on a stone 0.1 % of whose
#: directions cross the surface twice, whose star mesh comes out with its area 8 % high)
STAR_BRIDGING = 0.03
STAR_BRIDGE_EDGE = 4.0
_FLAT = 1e-3  # smallest / largest principal extent below which a cloud is flat


@dataclass(frozen=True)
class ScanReport:
    """What was found in one scan and done to it (one row of ``scan_report.csv``).

    Attributes
    ----------
    name, source : str
    kind : str
        "points" (point cloud) or "mesh".
    points, faces : int
        Points (vertices) and faces in the file.
    surface : str
        The reconstruction used: "star", "fit", "mesh" (closed mesh as read), "mesh+fill" (holes
        filled), "mesh+fit" (re-surfaced by the fit), "implicit" (the implicit surface of a
        concave grain's points), "mesh+implicit".
    surface_reason : str
        Why that surface: e.g. "3.2% of the sampled surface lies off the radial fit (more than 1%): the
        grain is not star-shaped about its centroid".
    normals : str
        "file", "estimated" or "" (meshes).
    outliers_removed : int
        Stray points removed before the fit plus points the robust fit rejected.
    floor_points_removed, debris_points_removed : int
    holes_filled : int
    filled_fraction, largest_hole_fraction : float
        Filled area (all holes, the largest one) as a share of the closed surface; for a fitted
        point cloud, the share of the fitted surface that no point supports
        (:func:`grainshape.io._gaps.unsupported_area`: relative to the local point spacing).
    components_dropped : int
    dropped_fraction : float
        Share of the area (meshes) or of the points (clouds) in the dropped components.
    nonmanifold_edges : int
        Non-manifold edges found (their faces removed and the holes refilled).
    non_star_fraction : float
        Share of the ray directions that cross the surface more than once (filled in by the
        analysis; NaN until then).
    warning : str
        E.g. a size implausible for the unit.
    """

    name: str
    source: str
    kind: str
    points: int
    faces: int
    surface: str
    surface_reason: str = ""
    normals: str = ""
    outliers_removed: int = 0
    floor_points_removed: int = 0
    debris_points_removed: int = 0
    holes_filled: int = 0
    filled_fraction: float = 0.0
    largest_hole_fraction: float = 0.0
    components_dropped: int = 0
    dropped_fraction: float = 0.0
    nonmanifold_edges: int = 0
    non_star_fraction: float = float("nan")
    warning: str = ""

    @classmethod
    def columns(cls) -> list[str]:
        return [f.name for f in fields(cls)]

    def row(self) -> dict:
        return asdict(self)

    def with_(self, **changes) -> ScanReport:
        d = asdict(self)
        d.update(changes)
        return ScanReport(**d)


def check_surface(surface) -> str:
    """The ``surface`` option, checked."""
    if surface not in SURFACES:
        raise ParameterError(f"`surface` must be one of {', '.join(SURFACES)}, got {surface!r}")
    return surface


def _check_not_flat(pts, where, cloud=None, floor="auto"):
    """MeshQualityError when the points ``pts`` (of the whole ``cloud``) are flat; with
    ``floor="keep"``, when a floor plane of the cloud is what makes them flat, the error says so."""
    c = pts - pts.mean(axis=0)
    s = np.linalg.svd(c, compute_uv=False)
    if s[0] > 0 and s[2] / s[0] >= _FLAT:
        return
    if floor == "keep":
        from ._clean import floor_plane

        cloud = pts if cloud is None else cloud
        plane = floor_plane(cloud, np.random.default_rng(0))
        if plane is not None and plane.share >= 0.5 and (~plane.inliers).sum() >= 4:
            raise MeshQualityError(
                where, f"{100 * plane.share:.0f}% of the points lie on one plane, a floor or "
                       "turntable kept by --floor keep: it dominates the cloud (the grain's "
                       f"{int((~plane.inliers).sum())} points off it are "
                       f"{'dropped as debris' if cloud is not pts else 'a sliver of it'}), so "
                       "what is left is that plane, not a grain; use --floor remove (or auto)")
    raise MeshQualityError(where, f"the points are flat (thickness {s[2] / max(s[0], 1e-300):.2g} "
                                  "of their length): a flat cloud is not a grain")


def _area(v, f):
    return float(0.5 * np.linalg.norm(np.cross(v[f[:, 1]] - v[f[:, 0]], v[f[:, 2]] - v[f[:, 0]]),
                                      axis=1).sum())


def _from_points(points, normals, **kw):
    """The surface of a point cloud and its report; the report's warning (printed by the
    commands at any verbosity, and in scan_report.csv) when the debris dropped is a large share,
    as a mesh's "kept the largest of" note."""
    mesh, rep = _surface_of_points(points, normals, **kw)
    if rep.dropped_fraction > DEBRIS_WARN:
        warn = (f"kept the largest of {rep.components_dropped + 1} groups of points: "
                f"{rep.debris_points_removed} of {rep.points} points "
                f"({100 * rep.dropped_fraction:.1f}%, more than {100 * DEBRIS_WARN:g}%) dropped "
                "as debris (two grains in one scan? scan them one at a time)")
        rep = rep.with_(warning="; ".join(w for w in (rep.warning, warn) if w))
    return mesh, rep


def _surface_of_points(points, normals, *, surface, floor, max_filled, name, source, unit, where,
                       rng):
    from ._clean import clean_points

    n_in = len(points)
    _check_not_flat(points, where, floor=floor)
    base = dict(name=name, source=source, kind="points", points=n_in, faces=0)
    if surface == "star":  # the star triangulation through all the points, as read
        star = surface_from_points(points, name=name, source=source, unit=unit)
        return star, ScanReport(surface="star", surface_reason="asked for (surface='star')",
                                **base)
    cl = clean_points(points, normals, floor=floor, rng=rng)
    if len(cl.points) < 4:
        raise MeshQualityError(where, f"only {len(cl.points)} of {n_in} points are left after "
                                      "removing the floor, stray points and debris")
    _check_not_flat(cl.points, where, points, floor)
    removed = cl.floor_points + cl.stray_points + cl.debris_points
    base.update(normals=cl.normals_source, floor_points_removed=cl.floor_points,
                debris_points_removed=cl.debris_points, components_dropped=cl.debris_groups,
                dropped_fraction=cl.debris_points / n_in)
    fit, refusal = _radial_fit(cl, surface, where)
    # with no fit (its centroid fell outside the points), the star mesh is tried only if the
    # implicit surface fails (below): such a set is seldom a star (of 320 vertex sets of the
    # stones, five kinds on every 4th stone and the 42 concave ones, the fit failed on stone_054's
    # five alone, none of them a star: 25 to 52 % folds), and the attempt costs a convex hull of
    # all the directions
    star = None if fit is None else _clean_vertex_set(cl, fit, removed, n_in, surface, name,
                                                      source, unit)
    if star is not None:
        return _star_result(star, base)
    off = 0.0 if fit is None else _off_surface_share(cl, fit)
    grain = None
    few = fit is not None and surface == "auto" and len(cl.points) < IMPLICIT_MIN_POINTS
    if surface != "fit" and not few and (fit is None or surface == "implicit" or off > OFF_LIMIT):
        # the share off the fit among the points of the grain's surface (stray points aside)
        from ._implicit import surface_points

        near = _neighbours(cl)
        grain, spacing8 = surface_points(cl.points, None if fit is None else fit.inlier & ~fit.off,
                                         neighbours=near)
        off = 0.0 if fit is None else _off_share(fit.off, cl.spacing, grain)
    if surface != "fit" and not few and (fit is None or surface == "implicit" or off > OFF_LIMIT):
        if surface == "implicit":
            reason = "asked for (surface='implicit')"
        elif fit is None:
            reason = f"the radial fit describes no surface through the points ({refusal})"
        else:
            reason = (f"{100 * off:.1f}% of the sampled surface lies off the radial fit "
                      f"(more than {100 * OFF_LIMIT:g}%): the grain is not star-shaped about its "
                      "centroid, or has edges the fit rounds between sparse points")
        try:
            return _implicit(cl, grain, spacing8, near, fit, base, reason, max_filled=max_filled,
                             name=name, source=source, unit=unit, where=where, floor=floor)
        except (MeshQualityError, StarShapeError) as exc:
            star = None if fit is not None else _clean_vertex_set(cl, fit, removed, n_in,
                                                                  surface, name, source, unit)
            if star is not None:
                return _star_result(star, base, f"{reason}, and the implicit surface failed: "
                                                f"{exc.problem}")
            if fit is None or surface == "implicit":
                raise
            failed = (f"{reason}, but the implicit surface failed ({exc.problem}): the radial "
                      "fit is kept")
    else:
        failed = ""
    filled, largest = unsupported_area(fit.vertices, fit.faces, cl.points,
                                       cl.spacing)
    _check_unseen(filled, largest, max_filled, "fitted", where, cl, floor)
    base.update(filled_fraction=filled, largest_hole_fraction=largest)
    rejected = int((~fit.inlier).sum())
    u = f" {unit}" if unit else ""
    note = (f"surface fitted to {len(cl.points)} of {n_in} points (robust smooth radial fit, "
            f"{len(fit.vertices)} vertices, noise {fit.residual_scale:.3g}{u}; "
            f"{cl.floor_points} floor, {cl.stray_points} stray and {cl.debris_points} debris "
            f"points removed, {rejected} rejected by the robust weights)")
    mesh = TriangleMesh(fit.vertices, fit.faces, name=name, unit=unit, source=source,
                        notes=(note,))
    reason = failed or (_forced_fit_reason(off) if surface == "fit" else
                        f"the points lie on one radial surface ({100 * off:.2f}% of the sampled "
                        f"surface off it, at most {100 * OFF_LIMIT:g}%)"
                        if not few or off <= OFF_LIMIT else
                        f"{100 * off:.1f}% of the sampled surface lies off the radial fit, but "
                        f"{len(cl.points)} points are too few for the implicit surface (at least "
                        f"{IMPLICIT_MIN_POINTS})")
    return mesh, ScanReport(surface="fit", surface_reason=reason,
                            outliers_removed=cl.stray_points + rejected, **base)


def _forced_fit_reason(off):
    """The reason of a fit asked for (``surface='fit'``): the option, and how much of the
    sampled surface lies off the fit (beyond the share ``auto`` accepts, it says so)."""
    beyond = (f", more than the {100 * OFF_LIMIT:g}% beyond which 'auto' takes the implicit "
              "surface" if off > OFF_LIMIT else "")
    return (f"asked for (surface='fit'): {100 * off:.2f}% of the sampled surface lies off the "
            f"radial fit{beyond}")


def _off_share(off, spacing, among=None):
    """Share of the sampled surface whose points lie off the radial fit.

    Each point stands for the area around it, ``spacing**2`` (its local spacing squared), so
    that a few vertices of a sparse region (a scanner mesh's large triangles) that the fit
    misses count for the surface they span, as many dense points would; ``among``: the points
    counted (the grain's surface, stray points aside).
    """
    a = np.asarray(spacing, dtype=np.float64) ** 2
    if among is not None:
        a = a * among
    total = float(a.sum())
    return float((a * off).sum() / total) if total > 0 else 0.0


def _off_surface_share(cl, fit):
    """:func:`_off_share` among the points of the grain's surface, by the tests of the points off
    the fit only (:func:`~grainshape.io._implicit.on_surface`): the stray points they leave out
    are taken out of the count and of the surface (the fit's decision, made without the
    cloud-wide tests of the implicit surface)."""
    from ._implicit import on_surface

    idx = np.flatnonzero(fit.off)
    if not len(idx):
        return 0.0
    keep = np.ones(len(cl.points), bool)
    keep[idx[~on_surface(cl.points, idx, fit.inlier & ~fit.off)]] = False
    return _off_share(fit.off, cl.spacing, keep)


def _radial_fit(cl, surface, where):
    """The radial fit of the cleaned points, or (None, why) when it describes no surface."""
    from ._fit import fit_radial_surface

    if surface == "implicit":
        return None, ""
    try:
        return fit_radial_surface(cl.points, normals=cl.normals, where=where), ""
    except StarShapeError as exc:
        if surface == "fit":
            raise
        return None, exc.problem if hasattr(exc, "problem") else str(exc)


def _star_result(star, base, why=""):
    """The star mesh of a clean vertex set and its report (``why``: what came before it)."""
    reason = "a clean vertex set: the star triangulation through the points"
    return star, ScanReport(surface="star", surface_reason=f"{reason} ({why})" if why else reason,
                            **{**base, "normals": ""})


def _clean_vertex_set(cl, fit, removed, n_in, surface, name, source, unit):
    """The star mesh through the points when ``auto`` takes them for a clean vertex set, else None."""
    size = float(np.linalg.norm(np.ptp(cl.points, axis=0)))
    if not (surface == "auto" and removed <= STAR_REMOVED * n_in and (
            fit is None or fit.residual_scale < STAR_NOISE * size or cl.noise < STAR_EXACT * size)):
        return None
    try:
        star = surface_from_points(cl.points, name=name, source=source, unit=unit)
    except StarShapeError:
        return None
    exact = cl.noise < STAR_EXACT * size  # the points lie on their neighbours' planes
    if fit is not None and not exact and _area(star.vertices, star.faces) > (
            1 + STAR_ROUGHNESS) * _area(fit.vertices, fit.faces):
        return None
    if _bridging_share(star, cl.points, cl.spacing) > STAR_BRIDGING:
        return None
    return star


def _bridging_share(mesh, points, spacing):
    """Share of a star mesh's area in triangles with an edge longer than ``STAR_BRIDGE_EDGE``
    times the larger local spacing of its two ends: triangles that bridge between parts of the
    surface that are not neighbours (the triangulation of the directions of a grain that is not
    quite star-shaped, or seen at a grazing angle)."""
    from scipy.spatial import cKDTree

    v, f = np.asarray(mesh.vertices), np.asarray(mesh.faces)
    d, j = cKDTree(points).query(v, k=1)
    s = np.where(d <= 1e-9 * float(np.linalg.norm(np.ptp(points, axis=0))), spacing[j], np.inf)
    e = np.stack([np.linalg.norm(v[f[:, k]] - v[f[:, (k + 1) % 3]], axis=1)
                  / np.maximum(s[f[:, k]], s[f[:, (k + 1) % 3]]) for k in range(3)])
    area = 0.5 * np.linalg.norm(np.cross(v[f[:, 1]] - v[f[:, 0]], v[f[:, 2]] - v[f[:, 0]]),
                                axis=1)
    total = float(area.sum())
    return float(area[(e > STAR_BRIDGE_EDGE).any(axis=0)].sum() / total) if total > 0 else 0.0


def _check_unseen(filled, largest, max_filled, what, where, cl=None, floor="auto"):
    if filled > max_filled:
        cut = ""
        if cl is not None and cl.floor_points:
            n = cl.floor_points + cl.stray_points + cl.debris_points + len(cl.points)
            cut = (f", after {cl.floor_points} of {n} points "
                   f"({100 * cl.floor_points / n:.1f}%) were cut as a floor (--floor {floor}) "
                   "with everything beyond it (if the grain does not stand on a floor, try "
                   "--floor keep)")
        raise MeshQualityError(
            where, f"has no points over {100 * filled:.1f}% of its {what} surface (the largest "
                   f"gap {100 * largest:.1f}%), more than the limit of {100 * max_filled:g}% "
                   f"(--max-hole){cut}")


def _neighbours(cl):
    """(distances, indices) of the cleaned points' ``NEIGHBOURS_K`` nearest points (each point
    itself first): the cleaning's when it estimated the normals from them, else searched once
    here for the surface tests and the implicit surface."""
    from scipy.spatial import cKDTree

    from ._clean import NEIGHBOURS_K

    if cl.neighbours is not None:
        return cl.neighbours
    n = len(cl.points)
    return tuple(np.asarray(a).reshape(n, -1)
                 for a in cKDTree(cl.points).query(cl.points, k=min(NEIGHBOURS_K, n)))


def _sub_neighbours(nb, keep):
    """The neighbour indices ``nb`` (N, m) of the points ``keep`` (N,) bool, renumbered among
    them; -1 where a neighbour is not kept (that row is searched again)."""
    rows = nb[keep]
    renumber = np.cumsum(keep) - 1
    return np.where(keep[rows], renumber[rows], -1)


def _implicit(cl, grain, spacing8, near, fit, base, reason, *, max_filled, name, source, unit,
              where, floor="auto"):
    """The implicit surface of the grain's points (concave grains), checked and reported."""
    from ._implicit import implicit_surface

    noise = fit.residual_scale if fit is not None else 0.0
    pts = cl.points[grain]
    imp = implicit_surface(pts, cl.normals[grain] if cl.normals_source == "file" else None,
                           spacing8[grain], noise=noise, where=where,
                           neighbours=_sub_neighbours(near[1], grain))
    n_off = int((~grain).sum())
    u = f" {unit}" if unit else ""
    note = (f"implicit surface of {len(pts)} of {base['points']} points (signed distance of the "
            f"oriented points, grid step {imp.step:.3g}{u}; {cl.floor_points} floor, "
            f"{cl.stray_points} stray, {cl.debris_points} debris and {n_off} off-surface points "
            f"removed): {reason}")
    if len(imp.faces) < 4:
        raise MeshQualityError(where, "the implicit surface of the points is empty")
    # one closed, outward shell by construction (marching tetrahedra of one solid region):
    # load_scan gives it the vertex and face checks (io._check.check_shell), which fall back
    # on the whole check_mesh when they would change or note anything
    mesh = TriangleMesh(imp.vertices, imp.faces, name=name, unit=unit, source=source,
                        notes=(note,))
    volume, centroid = volume_centroid(mesh.vertices, mesh.faces)
    _check_centroid_inside(mesh, where, centroid)
    if fit is not None:
        ratio = volume / volume_centroid(fit.vertices, fit.faces)[0]
        if ratio < IMPLICIT_VOLUME_FIT:
            raise MeshQualityError(where, f"the implicit surface holds {100 * ratio:.0f}% of the "
                                          "radial fit's volume (a gap in the points let the "
                                          "outside in)")
    ratio = volume / hull_volume(pts, where=where)
    if ratio > IMPLICIT_VOLUME_HULL:
        raise MeshQualityError(where, f"the implicit surface holds {100 * ratio:.0f}% of the "
                                      "volume of the convex hull of its points (more than "
                                      f"{100 * IMPLICIT_VOLUME_HULL:.0f}%: its inside ran out "
                                      "beyond the points)")
    filled, largest = unsupported_area(mesh.vertices, mesh.faces, pts, cl.spacing[grain])
    _check_unseen(filled, largest, max_filled, "implicit", where, cl, floor)
    base = {**base, "filled_fraction": filled, "largest_hole_fraction": largest}
    return mesh, ScanReport(surface="implicit", surface_reason=reason,
                            outliers_removed=cl.stray_points + n_off, **base)


def _check_centroid_inside(mesh, where, centroid):
    """StarShapeError when the volume centroid (of ``mesh``, given) lies outside the solid (a
    ring, a hook)."""

    if winding_number(mesh.vertices, mesh.faces, centroid) < 0.5:
        raise StarShapeError(where, "the volume centroid of the reconstructed surface lies "
                                    "outside the grain (a ring or hook-shaped grain): the points "
                                    "do not describe a grain star-shaped about its centroid, and "
                                    "its radial function is not defined")


_COMPONENTS = re.compile(r"kept the largest of (\d+) components .*?; ([0-9.e+-]+)% of the total")


def _from_mesh(vertices, faces, *, surface, max_filled, name, source, unit, where, rng):

    base = dict(name=name, source=source, kind="mesh", points=len(vertices), faces=len(faces))
    mesh = TriangleMesh(vertices, faces, name=name, unit=unit, source=source)
    if surface == "auto":
        try:
            out = check_mesh(mesh)
        except MeshQualityError as exc:
            if "is not a closed surface" not in str(exc):
                raise
        else:
            comp = next((_COMPONENTS.search(n) for n in out.notes if _COMPONENTS.search(n)), None)
            extra = {} if comp is None else dict(components_dropped=int(comp.group(1)) - 1,
                                                 dropped_fraction=float(comp.group(2)) / 100)
            return out, ScanReport(surface="mesh", surface_reason="a closed mesh", **base, **extra)
        rep = close_mesh(vertices, faces, where=where, max_filled=max_filled, rng=rng)
        kept = (f"kept the largest of {rep.components_dropped + 1} components "
                f"({100 * rep.dropped_fraction:.2g}% of the area dropped), "
                if rep.components_dropped else "")
        note = (f"closed an open scan mesh: {kept}{rep.holes_filled} holes filled "
                f"({100 * rep.filled_fraction:.2g}% of the area, the largest "
                f"{100 * rep.largest_hole_fraction:.2g}%), {rep.nonmanifold_edges} non-manifold "
                "edges repaired")
        out = check_mesh(TriangleMesh(rep.vertices, rep.faces, name=name, unit=unit,
                                      source=source, notes=(note,)))
        return out, ScanReport(surface="mesh+fill", surface_reason=(
                                   "an open or multi-part mesh: holes filled"),
                               holes_filled=rep.holes_filled,
                               filled_fraction=rep.filled_fraction,
                               largest_hole_fraction=rep.largest_hole_fraction,
                               components_dropped=rep.components_dropped,
                               dropped_fraction=rep.dropped_fraction,
                               nonmanifold_edges=rep.nonmanifold_edges, **base)
    # re-surface: the mesh as a point cloud (its vertices with their normals, plus samples of
    # its triangles when it has few vertices)
    v = np.asarray(vertices, float)
    f = np.asarray(faces, np.int64)
    if surface == "star":
        pts, nrm = v, None
    else:
        pts, nrm = vertex_cloud(v, f, rng)
    out, rep = _from_points(pts, nrm, surface=surface, floor="keep", max_filled=max_filled,
                            name=name, source=source, unit=unit, where=where, rng=rng)
    return out, rep.with_(kind="mesh", points=len(vertices), faces=len(faces),
                          surface=f"mesh+{rep.surface}", normals="")


def surface_from_scan(vertices, faces=None, normals=None, *, surface: str = "auto",
                      floor: str = "auto", max_filled: float | None = None, name: str = "",
                      source: str = "", unit: str = "",
                      rng: int | np.random.Generator | None = 0):
    """Closed grain surface of a scan, and its :class:`ScanReport` (see the module docstring).

    Parameters
    ----------
    vertices : (N, 3) array
    faces : (F, 3) int array or None
        None (or empty) for a point cloud.
    normals : (N, 3) array, optional
        Point normals from the file (point clouds).
    surface : {"auto", "star", "fit"}
    floor : {"auto", "remove", "keep"}
        Floor or turntable removal in point clouds (see :func:`~grainshape.scan.clean_points`).
    max_filled : float, optional
        Largest share of a mesh's closed surface that hole filling may add
        (default :data:`~grainshape.scan.DEFAULT_MAX_FILLED`).
    rng
        Seed of the RANSAC and of the mesh re-sampling (same seed, same surface).

    Returns
    -------
    (TriangleMesh, ScanReport)
    """
    check_surface(surface)
    if floor not in ("auto", "remove", "keep"):
        raise ParameterError(f"`floor` must be 'auto', 'remove' or 'keep', got {floor!r}")
    mf = DEFAULT_MAX_FILLED if max_filled is None else max_filled
    try:
        mf = float(mf)
    except (TypeError, ValueError):
        raise ParameterError(f"`max_filled` must be a number in [0, 1], got {max_filled!r}") from None
    if not 0 <= mf <= 1:
        raise ParameterError(f"`max_filled` must be a number in [0, 1], got {max_filled!r}")
    rng = np.random.default_rng(rng)
    where = source or name or "<scan>"
    v = np.asarray(vertices, dtype=np.float64)
    if faces is None or len(faces) == 0:
        return _from_points(v, normals, surface=surface, floor=floor, max_filled=mf, name=name,
                            source=source, unit=unit, where=where, rng=rng)
    return _from_mesh(v, np.asarray(faces, np.int64), surface=surface, max_filled=mf, name=name,
                      source=source, unit=unit, where=where, rng=rng)
