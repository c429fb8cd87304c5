"""The ``grainshape sieve`` and ``grainshape specimen`` runs: inputs -> results -> one folder.

Every file of a run is first written into a staging folder beside the output folder, which
replaces the output folder only when the whole result is written: an error (a refused grading,
a full disk, an interrupt) leaves the output folder as it was.
"""

from __future__ import annotations

import contextlib
import os
import shutil
import tempfile
from collections.abc import Callable, Iterable, Iterator
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from .. import _defaults as _d
from .._files import atomic_write
from ..errors import GrainReadError, OutputError, ParameterError
from ._grading import (
    DEFAULT_SIEVES_MM,
    passing_percent,
    unit_to_mm,
    write_grading_csv,
)
from ._indices import shape_indices
from ._sieve import caliper_dimensions

__all__ = ["SieveAnalysis", "sieve_analysis", "write_sieve_analysis", "staged_output", "specimen",
           "SpecimenRun", "SPECIMEN_FORMATS",
           "read_grain_set"]

Progress = Callable[[Iterable], Iterable] | None


@contextlib.contextmanager
def staged_output(output: str | os.PathLike, *, transactional: bool = True) -> Iterator[Path]:
    """Yield an empty staging folder; on success it becomes ``output`` (replacing it).

    ``transactional=False``: yield ``output`` itself (created if needed), for a caller that
    already writes into a staging folder (the command line's ``_files.output_folder``)."""
    output = Path(output)
    if not transactional:
        from .._files import ensure_output_dir

        yield ensure_output_dir(output)
        return
    if output.exists() and not output.is_dir():
        raise OutputError(output, "the output path exists and is not a folder")
    parent = output.parent if str(output.parent) else Path(".")
    try:
        parent.mkdir(parents=True, exist_ok=True)
        stage = Path(tempfile.mkdtemp(prefix=f".{output.name}.", suffix=".tmp", dir=parent))
        mask = os.umask(0)
        os.umask(mask)
        os.chmod(stage, 0o777 & ~mask)  # mkdtemp makes 0700; outputs get the usual mode
    except OSError as exc:
        raise OutputError(output, f"cannot create the output folder ({exc.strerror or exc})") from exc
    try:
        yield stage
        old = None
        if output.exists():
            old = Path(tempfile.mkdtemp(prefix=f".{output.name}.", suffix=".old", dir=parent))
            os.rmdir(old)
            os.replace(output, old)
        os.replace(stage, output)
        if old is not None:
            shutil.rmtree(old, ignore_errors=True)
    except BaseException:
        shutil.rmtree(stage, ignore_errors=True)
        raise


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
    if path.is_dir() and (path / "radial_dataset.npz").is_file():
        from ..radial import RadialDataset

        ds = RadialDataset.load(path / "radial_dataset.npz")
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
                                   "(no radial_dataset.npz)")
    units = {g.unit for g in result.grains}
    grain_unit = unit or (units.pop() if len(units) == 1 else "")
    if not grain_unit and path.is_dir():
        grain_unit = _unit_of_properties(path / "properties.csv")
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

    grains = read_grain_set(folder, unit=unit, strict=strict, progress=None)
    mm = unit_to_mm(grains.unit, what=f"the grains of {folder}")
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
    else:
        sieves = np.sort(np.asarray(sieves_mm, dtype=np.float64))
        if sieves.size < 1 or np.any(sieves <= 0) or np.any(np.diff(sieves) == 0):
            raise ParameterError(f"`sieves` must be distinct positive apertures in mm, got "
                                 f"{list(sieves_mm)}")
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
    with staged_output(output, transactional=transactional) as stage:
        write_grading_csv(stage / "grading.csv", result.sieves_mm,
                          {"passing_percent": result.passing})
        write_properties_csv({"sieve_size_mm": result.sieve_size_mm,
                              "volume_mm3": result.volume_mm3, "length_mm": result.length_mm,
                              "thickness_mm": result.thickness_mm}, result.names,
                             stage / "sieve_sizes.csv")
        _write_json(result.indices, stage / "indices.json")
        fig, _ = grading_figure(result.sieves_mm, {"passing": result.passing},
                                title=f"grading by mass, {len(result.names)} grains")
        save_figure(fig, stage / f"grading.{figure_format}", fmt=figure_format)
    return {name: output / name for name in ("grading.csv", "sieve_sizes.csv", "indices.json",
                                              f"grading.{figure_format}")}


def _write_json(data: dict, path: Path) -> Path:
    import json

    with atomic_write(path) as handle:
        handle.write(json.dumps(data, indent=1) + "\n")
    return path


SPECIMEN_FORMATS = ("stl", "obj", "ply", "yade", "lmgc90", "clumps", "none")

#: The opt-in registry descriptors of a specimen's properties.csv (mass in kg, sieve size in mm),
#: after the usual columns and before ``unit``.
SPECIMEN_COLUMNS = ("mass", "sieve_size")


@dataclass(frozen=True)
class SpecimenRun:
    """Result of :func:`specimen`: the specimen, the files written, the export's summary."""

    specimen: object
    files: dict
    reduction: object = None
    clumps: object = None


def specimen(model, grading, *, output, density: float, mass: float | None = None,
             count: int | None = None, fmt: str = _d.SPECIMEN["fmt"],
             seed: int = _d.SPECIMEN["seed"],
             options: dict | None = None, max_vertices: int | None = None,
             clump_options: dict | None = None,
             figure_format: str = _d.SPECIMEN["figure_format"],
             shapes: str = _d.SPECIMEN["shapes"],
             progress: Callable[[str], Progress] | None = None,
             transactional: bool = True, source: str = "generator") -> SpecimenRun:
    """Generate a graded specimen from a model (``model.npz``, ``generator.npz`` or an analysis
    folder) and write it into ``output``; see docs/dem.md for the files and their frames.

    ``shapes``: ``"conditional"`` (each size class's shapes drawn at its relative size) or
    ``"independent"`` (:func:`~grainshape.specimen.draw_specimen`). Everything is checked and
    drawn before the first file is written; the output folder is replaced only by a complete
    result. ``source="originals"``: the grains are the real grains of ``model`` themselves
    (:func:`~grainshape.specimen.original_grains`, drawn by
    :func:`~grainshape.specimen.draw_originals`); ``options`` are not used then.
    """
    from .. import export
    from ..geometry import property_columns, radial_properties
    from ..plot import grading_figure, save_figure
    from ..radial import radial_mesh
    from ..workflow import export_meshes, open_model_generator
    from ._grading import grading_of
    from ._specimen import draw_specimen

    def bar(step):
        return progress(step) if progress is not None else None

    if fmt not in SPECIMEN_FORMATS:
        raise ParameterError(f"`fmt` must be one of {', '.join(SPECIMEN_FORMATS)}, got {fmt!r}")
    if figure_format not in ("png", "svg", "pdf"):
        raise ParameterError(f"`figure_format` must be png, svg or pdf, got {figure_format!r}")
    target = grading_of(grading)
    target.check_complete()
    if source == "originals":
        from ..geometry import descriptors
        from ._specimen import draw_originals, original_grains

        sp = draw_originals(original_grains(model), target, density=density, mass=mass,
                            count=count, rng=seed, shapes=shapes, progress=bar("sieve sizes"))
        meshes = sp.meshes
        table = descriptors(meshes, extra=("mass",), parameters={"density": density}).table()
    elif source == "generator":
        generator = open_model_generator(model, options)
        sp = draw_specimen(generator, target, density=density, mass=mass, count=count,
                           rng=seed, shapes=shapes, progress=bar("sieve sizes"))
        ds = generator.model_.directions_
        meshes = [radial_mesh(r, ds, name=n, unit=sp.unit).with_(source="generated")
                  for r, n in zip(sp.radii, sp.names, strict=True)]
        # the usual columns and the opt-in mass and sieve_size of the registry; the sieve
        # sizes are those the draw measured (registry's sieve_size on each shape), scaled
        table = radial_properties(sp.radii, ds, descriptors=("all", "mass"), unit=sp.unit,
                                  parameters={"density": density}).table()
    else:
        raise ParameterError(f"`source` must be generator or originals, got {source!r}")
    table["sieve_size"] = sp.sieve_size_mm
    columns = {k: np.asarray(table[k], dtype=np.float64) if k in table
               else np.zeros(len(sp.names)) for k in property_columns(extra=SPECIMEN_COLUMNS)}
    columns["unit"] = np.array([sp.unit] * len(sp.names))
    files: dict[str, Path] = {}
    reduction = clumps = None
    output = Path(output)
    with staged_output(output, transactional=transactional) as stage:
        export.write_properties_csv(columns, sp.names, stage / "properties.csv")
        write_grading_csv(stage / "grading.csv", target.sieves_mm,
                          {"target_percent": target.passing, "passing_percent": sp.passing})
        fig, _ = grading_figure(target.sieves_mm, {"target": target.passing,
                                                   "specimen": sp.passing},
                                title=f"{len(sp.names)} grains, {sp.total_mass:.4g} kg")
        save_figure(fig, stage / f"grading.{figure_format}", fmt=figure_format)
        written = meshes
        if fmt == "yade":
            # a tall column of a few grains per side, so that several layers settle
            polys, report = export.prepare_polyhedra(meshes, convex=True,
                                                     max_vertices=max_vertices,
                                                     progress=bar("polyhedra"))
            export.write_properties_csv(report.table(), report.names,
                                        stage / "polyhedra_report.csv")
            from ..export._common import column_side

            side = column_side(len(polys))
            grid = (side, side, int(np.ceil(len(polys) / side ** 2)))
            export.write_yade(polys, stage / "grains_yade.txt", convex=False, grid=grid)
            export.write_yade_script(stage / "deposit_yade.py", stage / "grains_yade.txt",
                                     density=density, box_margin=0.1, n_steps=5000)
            reduction = report.summary_table()
            files.update({k: output / k for k in ("polyhedra_report.csv", "grains_yade.txt",
                                                  "deposit_yade.py")})
        elif fmt == "lmgc90":
            exported, reduction = export_meshes(meshes, output=stage, fmt=fmt,
                                                max_vertices=max_vertices, convex=True,
                                                progress=bar("polyhedra"))
            files.update({k: output / Path(v).relative_to(stage) for k, v in exported.items()})
        elif fmt in ("stl", "obj", "ply"):
            if max_vertices is not None:
                written, _ = export.prepare_polyhedra(meshes, convex=False,
                                                      max_vertices=max_vertices)
            export.write_meshes(written, stage, fmt, progress=bar("writing"))
            files[f"{len(meshes)} {fmt} files"] = output
        elif fmt == "clumps":
            from ..export import clump_spheres, write_clumps

            clumps = clump_spheres(meshes, density=density, progress=bar("clumps"),
                                   **dict(clump_options or {}))
            for name in write_clumps(clumps, stage):
                files[name] = output / name
        rb = export.export_rigid_bodies(stage, fmt if fmt in ("yade", "lmgc90") else "mesh",
                                        written, density=density)
        files.update({k: output / k for k in rb})
        cal = [caliper_dimensions(m) for m in meshes]
        lengths = np.array([c[0] for c in cal]) * unit_to_mm(sp.unit, what="the model")
        thick = np.array([c[1] for c in cal]) * unit_to_mm(sp.unit, what="the model")
        _write_json(shape_indices(sp.sieve_size_mm, lengths, thick, columns["elongation"],
                                  columns["flatness"], sp.mass_kg), stage / "indices.json")
        files["indices.json"] = output / "indices.json"
        files.update({"properties.csv": output / "properties.csv",
                      "grading.csv": output / "grading.csv",
                      f"grading.{figure_format}": output / f"grading.{figure_format}"})
    return SpecimenRun(specimen=sp, files=files, reduction=reduction, clumps=clumps)
