"""``scan_report.csv``: one row per grain read, what the scan was and what was done to it."""

from __future__ import annotations

import csv
import math
import os
from collections.abc import Sequence
from pathlib import Path

from ..units import LENGTH_UNITS, find_unit

__all__ = ["write_scan_report_csv", "plausible_size_warning", "scan_report_section", "UNIT_METRES",
           "PLAUSIBLE_SIZE"]

#: metres per unit of every spelling of grainshape's length units, for the size check
UNIT_METRES = {s: u.metres for u in LENGTH_UNITS.values() for s in u.spellings}
#: plausible equivalent diameters of a scanned grain, in metres: a sand grain to a block of rock
PLAUSIBLE_SIZE = (1e-4, 2.0)


def plausible_size_warning(d_eq: float, unit: str) -> str:
    """A warning when an equivalent diameter ``d_eq`` (in ``unit``) is outside 0.1 mm .. 2 m; else ""."""
    found = find_unit(unit)
    if found is None or not math.isfinite(d_eq):
        return ""
    size = d_eq * found.metres
    lo, hi = PLAUSIBLE_SIZE
    if lo <= size <= hi:
        return ""
    return (f"equivalent diameter {d_eq:.4g} {unit} ({size:.3g} m) is implausible for a grain "
            f"(expected {lo * 1e3:g} mm to {hi:g} m): check --unit and --scale")


def _cell(value):
    if isinstance(value, float):
        return "" if math.isnan(value) else f"{value:.6g}"
    return value


def write_scan_report_csv(reports: Sequence, path: str | os.PathLike) -> Path:
    """Write one row per :class:`~grainshape.scan.ScanReport` (atomic)."""
    from .._files import atomic_write
    from ._scan import ScanReport

    path = Path(path)
    cols = ScanReport.columns()
    with atomic_write(path, "w") as fh:
        w = csv.writer(fh, lineterminator="\n")
        w.writerow(cols)
        for rep in reports:
            row = rep.row()
            w.writerow([_cell(row[c]) for c in cols])
    return path


def scan_report_section(folder: str | os.PathLike, *, max_rows: int = 40):
    """The "Scans" section of the HTML report from ``folder/scan_report.csv``, or None without it."""
    from collections import Counter

    from ..report import Section, Table

    path = Path(folder) / "scan_report.csv"
    if not path.is_file():
        return None
    with open(path, newline="", encoding="utf-8") as handle:
        rows = list(csv.DictReader(handle))
    if not rows:
        return None

    def num(row, key):
        try:
            return float(row[key])
        except (KeyError, ValueError):
            return float("nan")

    surfaces = Counter(r["surface"] for r in rows)
    kinds = Counter(r["kind"] for r in rows)
    warned = sum(1 for r in rows if r.get("warning"))
    text = (f"{len(rows)} scans read: {kinds.get('points', 0)} point clouds and "
            f"{kinds.get('mesh', 0)} meshes. Surfaces: "
            + ", ".join(f"{k} {v}" for k, v in sorted(surfaces.items()))
            + " (star = triangulation through the points, fit = robust smooth radial fit, mesh = "
              "closed mesh as read, mesh+fill = holes filled; docs/scans.md)."
            + (f" {warned} size warnings (see scan_report.csv)." if warned else ""))
    body = rows if len(rows) <= max_rows else rows[:: -(-len(rows) // max_rows)]
    table = Table(("grain", "kind", "points", "faces", "surface", "outliers", "floor pts",
                   "holes", "filled %", "largest hole %", "parts dropped", "non-star %",
                   "warning"),
                  [(r["name"], r["kind"], int(num(r, "points")), int(num(r, "faces")),
                    r["surface"], int(num(r, "outliers_removed")),
                    int(num(r, "floor_points_removed")), int(num(r, "holes_filled")),
                    100 * num(r, "filled_fraction"), 100 * num(r, "largest_hole_fraction"),
                    int(num(r, "components_dropped")), 100 * num(r, "non_star_fraction"),
                    r.get("warning", "")) for r in body],
                  caption="What each scan was and what was done to it (scan_report.csv"
                          + (f", every {-(-len(rows) // max_rows)}th row" if len(rows) > max_rows
                             else "") + ")")
    return Section("Scans", text=text, tables=[table])
