"""``grainshape report``: every figure of an analysis and the self-contained HTML report."""

from __future__ import annotations

import os
from collections.abc import Sequence
from pathlib import Path

from .. import _defaults as _d
from .._files import destination_of
from .._params import check_int
from ..errors import ParameterError
from . import _layout as layout
from ._analyze import Analysis, comparisons
from ._angularity import has_values, original_table_with_angularity, with_angularity
from ._generate import Generation, generated_sample, preset_generator

__all__ = ["report"]


def report(folder: str | os.PathLike, *, output: str | os.PathLike | None = None,
           generated: str | os.PathLike | None = None,
           figure_format: str = _d.REPORT["figure_format"], seed: int = _d.REPORT["seed"],
           count: int = _d.REPORT["count"], analysis: Analysis | None = None,
           generation: Generation | None = None, originals: Sequence | None = None,
           angularity: int = _d.REPORT["angularity"], dem: int = _d.REPORT["dem"],
           preset: str = _d.GENERATE["preset"], mechanics: Sequence = (),
           progress=None) -> Path:
    """Draw every figure of an analysis and write the self-contained HTML report
    (:func:`grainshape.report.study_report`).

    Figures go to ``folder/figures/<stem>.<figure_format>``; the report (default
    ``folder/report.html``) embeds them. The analysis is ``analysis`` (in memory) or else read
    from ``folder`` (its held-out and harmonics comparisons recomputed with ``seed``). The
    virtual grains are, in this order: ``generation`` (in memory: its properties, its generator,
    its grain files or else the first grains of its stream); the ``generated`` folder of a
    ``grainshape generate`` run (its properties.csv, generator.npz and grain files, or else the
    first grains of that generator's stream for the seed it recorded); or ``count`` grains of
    the folder's generator.npz (if any, else the generator of ``preset``, default
    ``calibrated``: :func:`~grainshape.commands.preset_generator`) for ``seed``.

    The generated grains are compared with the real grains' original meshes first (exact
    descriptors), their radial meshes beside. ``originals`` are the original meshes (default:
    the embedded stones when the folder is an analysis of them, else none): with them the
    gallery shows the scans themselves and the DEM view (convex hulls reduced to 16, 32, 64
    vertices of the originals and of the first ``dem`` generated grains, written to
    ``dem_view.csv`` beside the report; 0: none) is drawn. ``angularity`` > 0 adds the
    angularity (docs/architecture.md) to the comparison, computed on the first ``angularity``
    generated grains and on every real grain (original meshes, unless the analysis has it in
    its properties, and radial meshes): about 0.05 - 0.3 s a grain. ``mechanics``: results of
    ``grainshape mechanics`` (``mechanics.csv`` files, their folders, or folders of such
    folders) shown in a last section, "Mechanics"
    (:func:`grainshape.mechanics.mechanics_summary`; the seeds of one set as mean ± s.d.).
    """
    from ..generate import GrainGenerator
    from ..io import load_grains
    from ..pod import reconstruction_study
    from ..report import study_report
    from ..validate import read_property_csv

    seed = check_int(seed, "seed", low=0)
    mech = None
    if mechanics:                     # read first: a broken file is refused before any work
        from ..mechanics import mechanics_summary

        mech = mechanics_summary(mechanics)
    angularity = check_int(angularity, "angularity", low=0)
    dem = check_int(dem, "dem", low=0)
    if figure_format not in ("png", "svg", "pdf"):
        raise ParameterError(f"`figure_format` must be png, svg or pdf, got {figure_format!r}")
    folder = Path(folder)
    if analysis is None:
        dataset, model = layout.load_analysis(folder)
        study = reconstruction_study(dataset, model)
        heldout, harmonics = comparisons(dataset, seed=seed, centered=model.centered)
        example = layout.load_example(folder / layout.EXAMPLE)
    else:
        dataset, model, study = analysis.dataset, analysis.model, analysis.study
        heldout, harmonics, example = analysis.heldout, analysis.harmonics, analysis.example
    if generation is not None:
        gen_folder = Path(generated) if generated is not None else None
        generator, gen_table, gen_seed = generation.generator, generation.table, generation.seed
        label = f"{generation.count} grains, seed {gen_seed}" + (
            f" ({destination_of(gen_folder)})" if gen_folder is not None else "")
    elif generated is not None:
        gen_folder = Path(generated)
        gen_table = read_property_csv(layout.properties_file(gen_folder))
        saved = layout.folder_of(gen_folder) / layout.GENERATOR
        generator = (GrainGenerator.load(saved, model=model) if saved.is_file()
                     else preset_generator(model, dataset, preset=preset, rng=seed)[0])
        gen_seed = layout.recorded_seed(saved.parent, seed)
        label = destination_of(gen_folder)
    else:
        gen_folder = None
        saved = folder / layout.GENERATOR
        generator = (GrainGenerator.load(saved, model=model) if saved.is_file()
                     else preset_generator(model, dataset, preset=preset, rng=seed)[0])
        gen_seed = seed
        gen_table, _ = generated_sample(generator, count=count, seed=seed, n_meshes=0)
        label = f"{count} grains, seed {seed}"
    files = layout.mesh_files(gen_folder) if gen_folder is not None else []
    gen_meshes = (load_grains(files).grains if files else
                  generated_sample(generator, count=0, seed=gen_seed, n_meshes=8)[1])
    if originals is None and analysis is None:
        originals = layout.embedded_originals(folder)
    originals = list(originals) if originals is not None else []
    notes = (("The validation study of this folder is in validation.json.",)
             if (folder / layout.VALIDATION_JSON).is_file() else ())
    from ..geometry import radial_properties
    from ..radial import radial_mesh

    original_table = dict(dataset.properties)
    radial_table = radial_properties(dataset.radii, dataset.directions).table()
    # the first grains of the stream the generated table describes (its first rows)
    n_more = max(angularity, dem if originals else 0)
    more = (generated_sample(generator, count=0, seed=gen_seed, n_meshes=n_more)[1]
            if n_more > (0 if files else len(gen_meshes)) else list(gen_meshes))
    if angularity:
        if not has_values(original_table, "angularity"):
            original_table = (with_angularity(original_table, originals) if originals
                              else original_table_with_angularity(original_table, None))
        radial_table = with_angularity(
            radial_table, [radial_mesh(r, dataset.directions) for r in dataset.radii])
        gen_table = with_angularity(gen_table, more, angularity)
        notes = (*notes, f"Angularity: every real grain (original and radial meshes), the "
                         f"first {min(angularity, len(more))} generated grains.")
    dem_result = None
    if dem and originals:
        from ..validate import dem_view

        dem_result = dem_view(originals, more[:dem])
    elif dem:
        notes = (*notes, "No DEM view: the original meshes of the real grains are not "
                         "available.")
    from ..report import ReportFigure, Section, Table
    from ..scan import scan_report_summary

    summary = scan_report_summary(folder)
    scans = None if summary is None else Section(summary.title, text=summary.text, tables=[
        Table(summary.columns, summary.rows, caption=summary.caption)])
    last = ()
    if mech is not None:
        last = (Section(mech.title, text=mech.text, tables=[Table(mech.columns, mech.rows,
                                                                  caption=mech.caption)],
                        figures=[ReportFigure(str(f), caption=c) for f, c in mech.figures]),)
    path = Path(output) if output else folder / layout.REPORT
    report_path = study_report(path, dataset=dataset, model=model, study=study, generator=generator,
                        generated_table=gen_table, generated_meshes=gen_meshes,
                        generated_label=label, heldout=heldout, harmonics=harmonics,
                        example=example, figure_folder=folder / layout.FIGURES,
                        figure_format=figure_format, notes=notes,
                        sections_after_real=() if scans is None else (scans,),
                        sections_last=last,
                        settings={"folder": destination_of(folder),
                                  "angularity": angularity, "dem": dem if originals else 0},
                        original_meshes=originals, original_table=original_table,
                        radial_table=radial_table, dem=dem_result, progress=progress)
    if dem_result is not None:
        dem_result.to_csv(report_path.parent / layout.DEM_VIEW)
    return report_path
