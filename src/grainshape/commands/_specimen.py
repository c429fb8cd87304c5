"""``grainshape specimen``: a graded DEM specimen drawn from a model, written for a DEM code.

Everything is checked and drawn before the first file is written, and the files go into one
result folder (:func:`grainshape._files.result_folder`): the output folder is replaced only by
a complete result.
"""

from __future__ import annotations

from collections.abc import Callable, Iterable
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from .. import _defaults as _d
from .._files import result_folder, write_json
from ..errors import ParameterError
from ..specimen import caliper_dimensions, shape_indices, unit_to_mm
from ..specimen._grading import write_grading_csv
from . import _layout as layout
from ._export import export_meshes
from ._generate import open_model_generator, preset_of

__all__ = ["SPECIMEN_FORMATS", "SPECIMEN_COLUMNS", "SpecimenRun", "specimen"]

Progress = Callable[[Iterable], Iterable] | None


SPECIMEN_FORMATS = ("stl", "obj", "ply", "yade", "lmgc90", "clumps", "none")


#: The opt-in registry descriptors of a specimen's properties.csv (mass in kg, sieve size in mm),
#: after the usual columns and before ``unit``.
SPECIMEN_COLUMNS = ("mass", "sieve_size")


@dataclass(frozen=True)
class SpecimenRun:
    """Result of :func:`specimen`: the specimen, the files written, the export's summary, the
    preset of the generator (its notes: what it could not apply)."""

    specimen: object
    files: dict
    reduction: object = None
    clumps: object = None
    preset: object = None


def _check_request(fmt: str, *, density, mass, count, max_vertices, clump_options) -> None:
    """The numbers of a specimen request, refused before any model is read or grain drawn."""
    from .._params import check_float, check_int
    from ..specimen._specimen import MAX_GRAINS

    check_float(density, "density", low=0.0, low_open=True)
    check_float(mass, "mass", low=0.0, low_open=True, none=True)
    check_int(count, "count", low=1, high=MAX_GRAINS, none=True)
    if max_vertices is not None:
        if fmt in ("clumps", "none"):
            raise ParameterError(f"`max_vertices` does not apply to `fmt`={fmt!r}: "
                                 + ("clumps are spheres" if fmt == "clumps" else
                                    "no grain file is written"),
                                 parameter="max_vertices", mentions={"fmt": fmt})
        check_int(max_vertices, "max_vertices", low=4)
    clump = dict(clump_options or {})
    unknown = sorted(set(clump) - {"n_spheres", "target_error"})
    if unknown:
        raise ParameterError(f"`clump_options` takes n_spheres and target_error, got {unknown}",
                             parameter="clump_options")
    check_int(clump.get("n_spheres"), "n_spheres", low=1, none=True)
    check_float(clump.get("target_error"), "target_error", low=0.0, high=1.0, low_open=True,
                high_open=True, none=True)


def specimen(model, grading, *, output, density: float, mass: float | None = None,
             count: int | None = None, fmt: str = _d.SPECIMEN["fmt"],
             seed: int = _d.SPECIMEN["seed"],
             preset: str = _d.GENERATE["preset"], options: dict | None = None,
             max_vertices: int | None = None,
             clump_options: dict | None = None,
             figure_format: str = _d.SPECIMEN["figure_format"],
             shapes: str = _d.SPECIMEN["shapes"],
             progress: Callable[[str], Progress] | None = None,
             transactional: bool = True, source: str = "generator") -> SpecimenRun:
    """Generate a graded specimen from a model (``model.npz``, ``generator.npz`` or an analysis
    folder) and write it into ``output``; see docs/dem.md for the files and their frames.

    The generator is that of ``preset`` with the explicit ``options``, as in
    :func:`~grainshape.commands.generate`. ``shapes``: ``"conditional"`` (each size class's shapes drawn at its relative size) or
    ``"independent"`` (:func:`~grainshape.specimen.draw_specimen`). Everything is checked and
    drawn before the first file is written; the output folder is replaced only by a complete
    result. ``source="originals"``: the grains are the real grains of ``model`` themselves
    (:func:`~grainshape.specimen.original_grains`: meshes, ``"embedded"``, a folder of scans, or
    an analysis folder, whose radial surfaces stand for its scans), drawn with replacement by
    :func:`~grainshape.specimen.draw_originals`; ``preset`` and ``options`` are not used then.
    """
    from .. import export
    from ..geometry import property_columns, radial_properties
    from ..plot import grading_figure, save_figure
    from ..radial import radial_mesh
    from ..specimen import draw_specimen, grading_of

    def bar(step):
        return progress(step) if progress is not None else None

    if fmt not in SPECIMEN_FORMATS:
        raise ParameterError(f"`fmt` must be one of {', '.join(SPECIMEN_FORMATS)}, got {fmt!r}")
    if figure_format not in ("png", "svg", "pdf"):
        raise ParameterError(f"`figure_format` must be png, svg or pdf, got {figure_format!r}")
    _check_request(fmt, density=density, mass=mass, count=count, max_vertices=max_vertices,
                   clump_options=clump_options)
    target = grading_of(grading)
    target.check_complete()
    if source == "originals":
        from ..geometry import descriptors
        from ..specimen import draw_originals, original_grains

        choice = None
        sp = draw_originals(original_grains(model), target, density=density, mass=mass,
                            count=count, rng=seed, shapes=shapes, progress=bar("sieve sizes"))
        meshes = sp.meshes
        table = descriptors(meshes, extra=("mass",), parameters={"density": density}).table()
    elif source == "generator":
        choice = preset_of(model, preset=preset, options=options, rng=seed)
        generator = open_model_generator(model, choice.options)
        # sizes in mm need the model's length unit: refused here, before the draw, with a remedy
        unit_to_mm(getattr(generator.model_, "unit_", ""), what=f"the model {model}",
                   remedy="it was analysed without a unit; analyse the scans again with theirs "
                          "(grainshape analyze ... --unit mm)")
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
        raise ParameterError(f"`source` must be generator or originals, got {source!r}",
                             parameter="source")
    table["sieve_size"] = sp.sieve_size_mm
    columns = {k: np.asarray(table[k], dtype=np.float64) if k in table
               else np.zeros(len(sp.names)) for k in property_columns(extra=SPECIMEN_COLUMNS)}
    columns["unit"] = np.array([sp.unit] * len(sp.names))
    files: dict[str, Path] = {}
    reduction = clumps = None
    output = Path(output)
    with result_folder(output, "specimen", transactional=transactional) as stage:
        export.write_properties_csv(columns, sp.names, stage / layout.PROPERTIES)
        write_grading_csv(stage / layout.GRADING, target.sieves_mm,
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
                                        stage / layout.POLYHEDRA_REPORT)
            from ..export._common import column_side

            side = column_side(len(polys))
            grid = (side, side, int(np.ceil(len(polys) / side ** 2)))
            export.write_yade(polys, stage / layout.YADE_GRAINS, convex=False, grid=grid,
                              prepared={"convex": True, "max_vertices": max_vertices})
            export.write_yade_script(stage / layout.YADE_SCRIPT, stage / layout.YADE_GRAINS,
                                     density=density, box_margin=0.1, n_steps=5000)
            reduction = report.summary_table()
            files.update({k: output / k for k in (layout.POLYHEDRA_REPORT, layout.YADE_GRAINS,
                                                  layout.YADE_SCRIPT)})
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
        write_json(stage / layout.INDICES,
                   shape_indices(sp.sieve_size_mm, lengths, thick, columns["elongation"],
                                 columns["flatness"], sp.mass_kg), indent=1)
        files[layout.INDICES] = output / layout.INDICES
        files.update({layout.PROPERTIES: output / layout.PROPERTIES,
                      layout.GRADING: output / layout.GRADING,
                      f"grading.{figure_format}": output / f"grading.{figure_format}"})
    return SpecimenRun(specimen=sp, files=files, reduction=reduction, clumps=clumps,
                       preset=choice)
