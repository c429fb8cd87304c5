"""``grainshape demo``: the whole method on the embedded 132 stones, into one folder."""

from __future__ import annotations

import os
from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass
from pathlib import Path

from .. import _defaults as _d
from .._files import ensure_output_dir
from ..report._study import property_summary
from . import _layout as layout
from ._analyze import Analysis, analyze, write_analysis
from ._generate import Generation, generate
from ._guards import check_study_sizes
from ._report import report
from ._validate import study_arguments

__all__ = ["Demo", "demo"]

Progress = Callable[[Iterable], Iterable] | None


@dataclass(frozen=True)
class Demo:
    """Result of :func:`demo`.

    Attributes
    ----------
    analysis : Analysis
    generation : Generation
    validation : ValidationReport
    report : Path
    tables : list of (title, headers, rows)
        The generator's printable tables (the analysis prints its own).
    files : dict of str to Path
    """

    analysis: Analysis
    generation: Generation
    validation: object
    report: Path
    tables: list
    files: dict


def demo(output: str | os.PathLike, *, directions: int = _d.DEMO["directions"],
         path: str = _d.DEMO["path"], centered: bool = _d.DEMO["centered"],
         count: int = _d.DEMO["count"], seed: int = _d.DEMO["seed"], fmt: str = _d.DEMO["fmt"],
         max_vertices: int | None = None, preset: str = _d.DEMO["preset"],
         options: dict | None = None,
         sizes: Sequence[int] | None = None, jobs: int = _d.DEMO["jobs"],
         scheduler: str | None = None, figure_format: str = _d.DEMO["figure_format"],
         angularity: int = _d.DEMO["angularity"], dem: int = _d.DEMO["dem"],
         progress: Callable[[str], Progress] | None = None) -> Demo:
    """The whole method on the embedded 132 stones, into one folder.

    ``output`` receives the analysis files (see the module table), ``generated/`` the ``count``
    generated grains (``properties.csv``, ``generator.npz``, and grain files unless ``fmt`` is
    ``none``), ``validation.json``/``.csv`` (the validation study: sets of ``sizes`` grains,
    held-out check, dependence, generator variants), ``figures/`` and ``report.html`` (with
    the embedded stones' original meshes: the gallery of the scans and the DEM view of the
    first ``dem`` generated grains, ``dem_view.csv``). ``angularity`` > 0 adds the angularity
    to the comparisons, on the first ``angularity`` grains of each generated set (see
    :func:`report`). The generator is that of ``preset`` (default ``calibrated``) with the
    explicit ``options``, for the generated grains, the validation study and the report alike.
    ``progress`` maps a step name to a progress wrapper (or None).
    """
    from ..datasets import stones
    from ..validate import DEFAULT_SIZES, validation_study

    def bar(step):
        return progress(step) if progress is not None else None

    output = ensure_output_dir(output)
    meshes = stones()
    check_study_sizes(sizes, directions)
    analysis = analyze(meshes, directions=directions, path=path, centered=centered, seed=seed,
                       jobs=jobs, scheduler=scheduler, angularity=bool(angularity),
                       progress=bar("sampling"))
    files = write_analysis(analysis, output)
    generation = generate(output / layout.MODEL, count=count, seed=seed,
                          output=output / layout.GENERATED,
                          fmt=fmt, max_vertices=max_vertices, preset=preset, options=options,
                          jobs=jobs, scheduler=scheduler, progress=bar("generating"))
    files.update({f"{layout.GENERATED}/{k}": v for k, v in generation.files.items()})
    # the study's generator is the one that made generated/ (the same preset and options)
    validation = validation_study(analysis.dataset, analysis.model,
                                  sizes=tuple(sizes or DEFAULT_SIZES), rng=seed,
                                  angularity=angularity, progress=bar("validating"),
                                  **study_arguments(dict(generation.preset.options)))
    for name, write in ((layout.VALIDATION_JSON, validation.to_json),
                        (layout.VALIDATION_CSV, validation.to_csv)):
        write(output / name)
        files[name] = output / name
    report_path = report(output, generated=output / layout.GENERATED, figure_format=figure_format,
                         seed=seed, analysis=analysis, generation=generation, originals=meshes,
                         angularity=angularity, dem=dem, progress=bar("figures"))
    files[f"{layout.FIGURES}/ ({figure_format})"] = output / layout.FIGURES
    if dem:
        files[layout.DEM_VIEW] = output / layout.DEM_VIEW
    files[layout.REPORT] = report_path
    tables = [("Generated grains: shape descriptors of the "
               f"{generation.count} grains (rejection rate {100 * generation.rejection_rate:.2f} %)",
               ("descriptor", "median", "min", "max"), property_summary(generation.table))]
    tables.extend(validation.summary_tables())
    return Demo(analysis=analysis, generation=generation, validation=validation,
                report=report_path, tables=tables, files=files)
