"""``grainshape sieve``: the sieve size of every grain of a folder and its grading curve by mass.

The files of a run are written into one result folder (:func:`grainshape._files.result_folder`):
the output folder is replaced only by a complete result.
"""

from __future__ import annotations

import os
from collections.abc import Callable, Iterable
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from .. import _defaults as _d
from .._files import result_folder, write_json
from ..errors import GrainReadError, ParameterError
from ..specimen import (
    DEFAULT_SIEVES_MM,
    caliper_dimensions,
    passing_percent,
    shape_indices,
    unit_to_mm,
)
from ..specimen._grading import SIEVE_RANGE_MM, write_grading_csv
from . import _layout as layout

__all__ = ["GrainSet", "read_grain_set", "SieveAnalysis", "sieve_analysis",
           "write_sieve_analysis"]

Progress = Callable[[Iterable], Iterable] | None


@dataclass(frozen=True)
class GrainSet:
    """Grains read for a sieve analysis: hull-defining points, volumes, names, unit."""

    points: list
    volumes: np.ndarray
    names: list
    unit: str
    kind: str
    failures: tuple = ()
    meshes: list | None = None
    elongation: np.ndarray | None = None
    flatness: np.ndarray | None = None
    radii: np.ndarray | None = None
    directions: object = None
    warnings: tuple = ()

    def measures(self, progress: Progress = None):
        """The registry's :class:`~grainshape.geometry.Measures` of these grains (meshes, or
        radii and directions), for opt-in descriptors such as ``sieve_size``."""
        from ..geometry._registry import measures_of

        return measures_of(len(self.names), meshes=self.meshes, radii=self.radii,
                           directions=self.directions, unit=self.unit, progress=progress)


def read_grain_set(folder: str | os.PathLike, *, unit: str | None = None, strict: bool = False,
                   progress: Progress = None) -> GrainSet:
    """The grains of an analysis folder (radial meshes; exact volumes of the original meshes) or
    of a folder (or file, glob) of grain files."""
    from ..geometry import mass_properties
    from ..io import load_grains

    path = Path(folder)
    ds = layout.load_dataset(path) if path.is_dir() else None
    if ds is not None:
        d = np.asarray(ds.directions.directions)
        points = [r[:, None] * d for r in np.asarray(ds.radii)]
        props = ds.properties
        return GrainSet(points=points, volumes=np.asarray(props["volume"], dtype=float),
                        names=list(ds.names), unit=unit or ds.unit, kind="analysis folder",
                        elongation=np.asarray(props["elongation"], dtype=float),
                        flatness=np.asarray(props["flatness"], dtype=float),
                        radii=np.asarray(ds.radii), directions=ds.directions)
    inputs = [os.fspath(path)]
    if path.is_dir():
        from .._files import read_manifest

        if read_manifest(path) is not None:
            # a grainshape result folder (generate, specimen): its grains are the mesh files;
            # its tables (properties.csv, grading.csv ...) are not point clouds
            meshes = sorted(os.fspath(q) for q in path.iterdir()
                            if q.suffix.lower() in _MESH_SUFFIXES and q.is_file())
            inputs = meshes or inputs
    result = load_grains(inputs, unit=unit or "", strict=strict, progress=progress)
    if not result.grains:
        raise GrainReadError(path, "holds no readable grain file and is not an analysis folder "
                                   f"(no {layout.RADIAL_DATASET}){_tried(path, result.failures)}")
    units = {g.unit for g in result.grains}
    grain_unit = unit or (units.pop() if len(units) == 1 else "")
    if not grain_unit and path.is_dir():
        grain_unit = _unit_of_properties(path / layout.PROPERTIES)
    if not unit and len({g.unit for g in result.grains}) > 1:
        raise ParameterError(f"{path}: the grain files have different units "
                             f"({sorted({g.unit for g in result.grains})}); give `unit`")
    from ..geometry import descriptors

    volumes = np.asarray(mass_properties(result.grains).volume, dtype=float)
    d = descriptors(result.grains)
    warnings = tuple(f"{r.source}: {r.warning}" for r in result.reports
                     if getattr(r, "warning", ""))
    return GrainSet(points=[g.vertices for g in result.grains], volumes=volumes,
                    names=[g.name for g in result.grains], unit=grain_unit, kind="grain files",
                    failures=tuple(result.failures), meshes=list(result.grains),
                    warnings=warnings,
                    elongation=np.asarray(d.elongation), flatness=np.asarray(d.flatness))


def _tried(path: Path, failures, shown: int = 8) -> str:
    """The files a sieve analysis tried, for the message of a folder without grains: each
    unreadable one with its reason, or the files of the folder that are no grain files."""
    if failures:
        lines = [f.message for f in failures[:shown]]
        more = len(failures) - len(lines)
    elif path.is_dir():
        files = sorted(q.name for q in path.iterdir() if q.is_file())
        if not files:
            return "; the folder is empty"
        lines = [", ".join(files[:shown]) + " (not grain files: .stl, .obj, .ply, .off, "
                 "point clouds)"]
        more = len(files) - min(len(files), shown)
    else:
        return ""
    return "; tried: " + "; ".join(lines) + (f"; and {more} more" if more > 0 else "")


#: Mesh files of a result folder (its .csv / .txt files are tables, not point clouds).
_MESH_SUFFIXES = (".stl", ".obj", ".ply", ".off")


def _unit_of_properties(path: Path) -> str:
    """The ``unit`` column of a specimen's properties.csv (one value), else ""."""
    import csv

    if not path.is_file():
        return ""
    try:
        with open(path, newline="", encoding="utf-8") as handle:
            units = {row.get("unit", "") for row in csv.DictReader(handle)}
    except (OSError, UnicodeDecodeError, csv.Error):
        return ""
    return units.pop() if len(units) == 1 else ""


@dataclass(frozen=True)
class SieveAnalysis:
    """Sieve sizes (mm) of a set of grains and its grading curve by mass."""

    names: list
    sieve_size_mm: np.ndarray
    volume_mm3: np.ndarray
    sieves_mm: np.ndarray
    passing: np.ndarray
    kind: str
    failures: tuple = ()
    length_mm: np.ndarray | None = None
    thickness_mm: np.ndarray | None = None
    indices: dict | None = None
    warnings: tuple = ()


def _default_sieves(sizes: np.ndarray) -> np.ndarray:
    s = np.asarray(DEFAULT_SIEVES_MM)
    lo = s[s < sizes.min()]
    hi = s[s >= sizes.max()]
    low = lo[-1] if lo.size else s[0]
    high = hi[0] if hi.size else s[-1]
    keep = s[(s >= low) & (s <= high)]
    return keep if keep.size >= 2 else s


def sieve_analysis(folder, *, sieves_mm=None, unit: str | None = None, strict: bool = False,
                   progress: Progress = None) -> SieveAnalysis:
    """Sieve size of every grain of ``folder`` and the grading curve by mass.

    ``sieves_mm``: apertures (default: the sqrt(2) series of :data:`DEFAULT_SIEVES_MM` from the
    sieve below the smallest grain to the one the largest passes). Mass is proportional to
    volume (one density for all grains), so the curve does not depend on the density.
    """
    from ..geometry._registry import compute_all

    if sieves_mm is not None:                         # refused before any grain is read
        from .._params import check_array

        sieves = np.sort(check_array(sieves_mm, "sieves_mm", ndim=1, finite=True))
        if sieves.size < 1 or np.any(sieves <= 0) or np.any(np.diff(sieves) == 0):
            raise ParameterError(f"`sieves_mm` must be distinct positive apertures in mm, got "
                                 f"{list(sieves_mm)}")
        lo, hi = SIEVE_RANGE_MM
        if sieves[0] < lo or sieves[-1] > hi:
            raise ParameterError(f"`sieves_mm` must be apertures from {lo:g} to {hi:g} mm, got "
                                 f"{sieves[0] if sieves[0] < lo else sieves[-1]:g}",
                                 parameter="sieves_mm")
    grains = read_grain_set(folder, unit=unit, strict=strict, progress=None)
    try:
        mm = unit_to_mm(grains.unit, what=f"the grains of {folder}")
    except ParameterError as exc:           # "give it as `unit`": named as the caller names it
        raise ParameterError(str(exc), parameter="unit", mentions={"unit": None}) from None
    # the registry's opt-in descriptor sieve_size (mm), then the (cheaper) calipers
    sizes = compute_all(("sieve_size",), grains.measures(progress))["sieve_size"]
    lengths, thick = [], []
    for p in grains.points:
        length, e = caliper_dimensions(p)
        lengths.append(length)
        thick.append(e)
    lengths, thick = np.array(lengths) * mm, np.array(thick) * mm
    volumes = grains.volumes * mm ** 3
    indices = shape_indices(sizes, lengths, thick, grains.elongation, grains.flatness, volumes)
    if sieves_mm is None:
        sieves = _default_sieves(sizes)
    return SieveAnalysis(names=grains.names, sieve_size_mm=sizes, volume_mm3=volumes,
                         sieves_mm=sieves, passing=passing_percent(sizes, volumes, sieves),
                         kind=grains.kind, failures=grains.failures, length_mm=lengths,
                         thickness_mm=thick, indices=indices, warnings=grains.warnings)


def write_sieve_analysis(result: SieveAnalysis, output, *,
                         figure_format: str = _d.SIEVE["figure_format"],
                         transactional: bool = True) -> dict:
    """Write ``grading.csv``, ``sieve_sizes.csv`` and ``grading.<fmt>`` into ``output``."""
    from ..export import write_properties_csv
    from ..plot import grading_figure, save_figure

    if figure_format not in ("png", "svg", "pdf"):
        raise ParameterError(f"`figure_format` must be png, svg or pdf, got {figure_format!r}")
    output = Path(output)
    with result_folder(output, "sieve", transactional=transactional) as stage:
        write_grading_csv(stage / layout.GRADING, result.sieves_mm,
                          {"passing_percent": result.passing})
        write_properties_csv({"sieve_size_mm": result.sieve_size_mm,
                              "volume_mm3": result.volume_mm3, "length_mm": result.length_mm,
                              "thickness_mm": result.thickness_mm}, result.names,
                             stage / layout.SIEVE_SIZES)
        write_json(stage / layout.INDICES, result.indices, indent=1)
        fig, _ = grading_figure(result.sieves_mm, {"passing": result.passing},
                                title=f"grading by mass, {len(result.names)} grains")
        save_figure(fig, stage / f"grading.{figure_format}", fmt=figure_format)
    return {name: output / name for name in (layout.GRADING, layout.SIEVE_SIZES, layout.INDICES,
                                              f"grading.{figure_format}")}
