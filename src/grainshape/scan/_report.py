"""``scan_report.csv``: one row per grain read, what the scan was and what was done to it."""

from __future__ import annotations

import csv
import math
import os
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

__all__ = ["write_scan_report_csv", "scan_report_summary", "ScanSummary"]

def _cell(value):
    if isinstance(value, float):
        return "" if math.isnan(value) else f"{value:.6g}"
    return value


def write_scan_report_csv(reports: Sequence, path: str | os.PathLike) -> Path:
    """Write one row per :class:`~grainshape.scan.ScanReport` (atomic)."""
    from .._files import atomic_write
    from ..io._scan import ScanReport

    path = Path(path)
    cols = ScanReport.columns()
    with atomic_write(path, "w") as fh:
        w = csv.writer(fh, lineterminator="\n")
        w.writerow(cols)
        for rep in reports:
            row = rep.row()
            w.writerow([_cell(row[c]) for c in cols])
    return path


@dataclass(frozen=True)
class ScanSummary:
    """What the report shows of ``scan_report.csv``: a paragraph and one table (plain data)."""

    title: str
    text: str
    columns: tuple
    rows: tuple
    caption: str


def scan_report_summary(folder: str | os.PathLike, *, max_rows: int = 40) -> ScanSummary | None:
    """The "Scans" summary of ``folder/scan_report.csv`` for the HTML report, or None without it."""
    from collections import Counter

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
            + " (star = triangulation through the points, fit = robust smooth radial fit, "
              "implicit = implicit surface of a concave grain's points, mesh = closed mesh as "
              "read, mesh+fill = holes filled; the reason of each in scan_report.csv; "
              "docs/scans.md)."
            + (f" {warned} size warnings (see scan_report.csv)." if warned else ""))
    body = rows if len(rows) <= max_rows else rows[:: -(-len(rows) // max_rows)]
    columns = ("grain", "kind", "points", "faces", "surface", "outliers", "floor pts", "holes",
               "filled %", "largest hole %", "parts dropped", "non-star %", "warning")
    table = tuple((r["name"], r["kind"], int(num(r, "points")), int(num(r, "faces")),
                   r["surface"], int(num(r, "outliers_removed")),
                   int(num(r, "floor_points_removed")), int(num(r, "holes_filled")),
                   100 * num(r, "filled_fraction"), 100 * num(r, "largest_hole_fraction"),
                   int(num(r, "components_dropped")), 100 * num(r, "non_star_fraction"),
                   r.get("warning", "")) for r in body)
    caption = ("What each scan was and what was done to it (scan_report.csv"
               + (f", every {-(-len(rows) // max_rows)}th row" if len(rows) > max_rows else "")
               + ")")
    return ScanSummary("Scans", text, columns, table, caption)
