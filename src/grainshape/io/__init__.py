"""Reading grains: meshes (STL, OBJ, PLY, OFF) and point clouds (PLY without faces, xyz/txt/csv).

* :func:`load_grain` reads one file into a checked, closed, outward
  :class:`~grainshape.mesh.TriangleMesh`; :func:`load_grains` reads files, folders and globs and
  collects the failures (:class:`LoadResult`, :class:`LoadFailure`).
* :func:`load_scan` is :func:`load_grain` that also returns the :class:`ScanReport`.
* :func:`check_mesh` is the check and repair applied to every mesh read.
* Real scans (docs/scans.md): :func:`surface_from_scan`, the one entry point that turns a point
  cloud or an open, holed, multi-part mesh into a closed surface, with its steps:
  :func:`clean_points` (floor, stray points, debris, normals, relative to the local spacing),
  :func:`fit_radial_surface` (robust smooth radial fit), :func:`implicit_surface` (concave
  grains), :func:`close_mesh` (open meshes); :func:`surface_from_points` triangulates a point cloud
  of a star-shaped grain.

Each format has its own small reader (``_stl``, ``_obj``, ``_ply``, ``_off``, ``_points``); all
errors name the file and the problem.
"""

from ._check import WARNING_NOTES, check_mesh
from ._clean import CleanedPoints, clean_points, estimate_normals
from ._fit import RadialFit, fit_radial_surface
from ._implicit import ImplicitSurface, implicit_surface
from ._load import EXTENSIONS, LoadFailure, LoadResult, load_grain, load_grains, load_scan
from ._pointcloud import surface_from_points
from ._repair import (
    DEFAULT_MAX_FILLED,
    MIN_MEASURED_SPHERICITY,
    MeshRepair,
    check_repaired_volume,
    close_mesh,
)
from ._scan import STAR_ROUGHNESS, SURFACES, ScanReport, check_surface, surface_from_scan
from ._size import plausible_size_warning

__all__ = ["load_grain", "load_scan", "load_grains", "LoadResult", "LoadFailure", "check_mesh",
           "surface_from_points", "EXTENSIONS", "WARNING_NOTES", "surface_from_scan",
           "ScanReport", "SURFACES", "STAR_ROUGHNESS", "check_surface", "clean_points",
           "CleanedPoints", "estimate_normals", "fit_radial_surface", "RadialFit",
           "implicit_surface", "ImplicitSurface", "close_mesh", "MeshRepair",
           "DEFAULT_MAX_FILLED", "plausible_size_warning", "check_repaired_volume",
           "MIN_MEASURED_SPHERICITY"]
