"""Real scans: the test scans that imitate them, and the report of what was read.

The reconstruction of real scans (point clouds and open, holed, multi-part meshes to closed
surfaces) is part of reading them, in :mod:`grainshape.io` (``surface_from_scan``, ``clean_points``,
``fit_radial_surface``, ``implicit_surface``, ``close_mesh``; docs/scans.md); its names are also
here, where they were first:

* :func:`write_scan_report_csv`: ``scan_report.csv``; :func:`scan_report_summary`: its summary for
  the HTML report (plain data: :class:`ScanSummary`);
* :func:`simulate_scan`, :func:`write_scan_ply`, :func:`vertex_set`: seeded messy scans of clean
  meshes (tests and ``benchmarks/scan_accuracy.py``).
"""

from ..io import (
    DEFAULT_MAX_FILLED,
    STAR_ROUGHNESS,
    SURFACES,
    CleanedPoints,
    ImplicitSurface,
    MeshRepair,
    RadialFit,
    ScanReport,
    check_surface,
    clean_points,
    close_mesh,
    estimate_normals,
    fit_radial_surface,
    implicit_surface,
    plausible_size_warning,
    surface_from_scan,
)
from ..mesh import subdivide_mesh
from ._report import ScanSummary, scan_report_summary, write_scan_report_csv
from ._simulate import SimulatedScan, simulate_scan, vertex_set, write_scan_ply

__all__ = ["surface_from_scan", "ScanReport", "SURFACES", "STAR_ROUGHNESS", "check_surface",
           "clean_points", "CleanedPoints", "estimate_normals", "fit_radial_surface", "RadialFit",
           "implicit_surface", "ImplicitSurface", "close_mesh", "MeshRepair",
           "DEFAULT_MAX_FILLED", "write_scan_report_csv", "plausible_size_warning",
           "scan_report_summary", "ScanSummary", "simulate_scan", "SimulatedScan",
           "write_scan_ply", "vertex_set", "subdivide_mesh"]
