"""Real scans: noisy point clouds and open, holed, multi-part meshes to closed grain surfaces.

* :func:`surface_from_scan` -> ``(TriangleMesh, ScanReport)``: the one entry point, used by
  :func:`grainshape.io.load_grain` (``surface="auto" | "star" | "fit"``, ``--surface``);
* :func:`clean_points`: floor / turntable (RANSAC), stray points, debris, normals;
* :func:`fit_radial_surface`: robust smooth least-squares fit of the radial function;
* :func:`close_mesh`: non-manifold edges, components, hole filling (fan or faired re-surfacing);
* :func:`write_scan_report_csv`: ``scan_report.csv``;
* :func:`simulate_scan`, :func:`write_scan_ply`: seeded messy scans of clean meshes (tests and
  ``benchmarks/scan_accuracy.py``).
"""

from ..mesh import subdivide_mesh
from ._clean import CleanedPoints, clean_points, estimate_normals
from ._fit import RadialFit, fit_radial_surface
from ._repair import DEFAULT_MAX_FILLED, MeshRepair, close_mesh
from ._report import plausible_size_warning, scan_report_section, write_scan_report_csv
from ._scan import STAR_ROUGHNESS, SURFACES, ScanReport, check_surface, surface_from_scan
from ._simulate import SimulatedScan, simulate_scan, write_scan_ply

__all__ = ["surface_from_scan", "ScanReport", "SURFACES", "STAR_ROUGHNESS", "check_surface",
           "clean_points", "CleanedPoints", "estimate_normals", "fit_radial_surface", "RadialFit",
           "close_mesh", "MeshRepair", "DEFAULT_MAX_FILLED", "write_scan_report_csv",
           "plausible_size_warning", "scan_report_section", "simulate_scan", "SimulatedScan", "write_scan_ply",
           "subdivide_mesh"]
