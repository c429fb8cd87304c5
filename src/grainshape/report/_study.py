"""The sections of the study report, built from the result objects in memory.

:func:`study_report` draws every figure of a study (:func:`grainshape.figures.study_figures`),
saves them beside the report and writes the HTML file. Everything it shows comes from the objects
it is given -- the radial dataset, the shape model, the reconstruction study, the held-out and
spherical-harmonics comparisons, the generator that made the virtual grains and their
properties -- never from files it would read back, so the report describes exactly what was run
(the copula and options of the generator actually used, for instance).
"""

from __future__ import annotations

import os
from collections.abc import Mapping, Sequence
from pathlib import Path

import numpy as np

from .._files import ensure_output_dir
from ..errors import ParameterError
from ._html import ReportFigure, Section, Table, write_report

__all__ = ["study_report", "generator_text", "property_summary", "comparison_table",
           "compared_descriptors", "COMPARISON_COLUMNS"]

#: Sections of the report, in order (after "Real grains").
SECTION_ORDER = ("Directions on the sphere", "Shape model (POD)", "Reconstruction",
                 "POD coefficients", "Shapes of the modes", "Virtual grains", "DEM view")
#: Columns of the comparison table of the generated grains: the original meshes first, the
#: radial meshes beside.
COMPARISON_COLUMNS = ("descriptor", "n generated", "median generated",
                      "original meshes: median", "original meshes: D", "original meshes: p",
                      "radial meshes: median", "radial meshes: D", "radial meshes: p")
#: Values of k shown in the energy table (with the last mode).
_SHOWN_K = (*range(1, 11), 12, 15, 20, 30, 40, 50, 75, 100, 150, 200, 300)
#: Rows of a long table kept in the report (evenly thinned, last row kept).
_MAX_ROWS = 40


def generator_text(settings: Mapping) -> str:
    """How the virtual grains were generated, from ``GrainGenerator.settings``: one sentence,
    then every option of the generator (the calibration included)."""
    copula = settings.get("copula", "gaussian")
    marginal = settings.get("marginal", "exact")
    if copula == "normal":
        law = "a multivariate normal model of the POD coefficients (no copula)"
    else:
        name = {"gaussian": "a Gaussian copula", "student-t": "a Student-t copula",
                "independent": "independent coefficients (independence copula)"}.get(
            copula, f"a {copula} copula")
        kind = {"exact": "exact empirical", "interpolated": "interpolated empirical",
                "kde": "kernel-density"}.get(marginal, marginal)
        law = f"the {kind} marginals of the POD coefficients and {name}"
    extra = []
    if settings.get("normalize"):
        extra.append("size and shape separated (shape r / R_m, size log R_m in the copula)")
    if settings.get("transform") == "log":
        extra.append("POD of log r")
    if settings.get("energy") is not None:
        extra.append(f"modes for {100 * float(settings['energy']):g} % of the energy")
    modes = settings.get("n_modes")
    if modes is not None:
        extra.append(f"{int(modes)} modes")
    names = settings.get("calibrate")
    if names:
        listed = (f"{', '.join(names[:-1])} and {names[-1]}" if len(names) > 1
                  else str(names[0]))
        extra.append(f"candidates kept by the descriptor calibration of {listed} on the "
                     "analysed grains' exact descriptors (docs/generator.md, \"Descriptor "
                     "calibration\")")
    tail = f" ({'; '.join(extra)})" if extra else ""
    from ..generate._presets import options_text

    return f"Generated grains from {law}{tail}. Every option: {options_text(settings)}."


def property_summary(table: Mapping[str, np.ndarray],
                     descriptors: Sequence[str] | None = None) -> list[tuple]:
    """Rows ``(descriptor, median, min, max)`` of a per-grain properties table (default: the
    registry's summary descriptors, :func:`grainshape.geometry.summary_descriptors`)."""
    from ..geometry import summary_descriptors

    if descriptors is None:
        descriptors = summary_descriptors()
    rows = []
    for key in descriptors:
        values = np.asarray(table[key], dtype=np.float64)
        values = values[np.isfinite(values)]
        if values.size == 0:
            rows.append((key, float("nan"), float("nan"), float("nan")))
        else:
            rows.append((key, float(np.median(values)), float(values.min()), float(values.max())))
    return rows


def compared_descriptors(*tables: Mapping) -> tuple[str, ...]:
    """The KS descriptors (registry order, :func:`grainshape.validate.default_descriptors`)
    present in every table, then ``angularity`` when every table has it."""
    from ..validate import default_descriptors

    names = [d for d in default_descriptors() if all(d in t for t in tables)]
    if "angularity" not in names and all(
            "angularity" in t and np.count_nonzero(np.isfinite(np.asarray(t["angularity"],
                                                                          dtype=float))) >= 2
            for t in tables):
        names.append("angularity")
    return tuple(names)


def comparison_table(original_ks, radial_ks) -> tuple[tuple[str, ...], list[tuple]]:
    """``(headers, rows)``: per descriptor, generated grains against the real grains' original
    meshes (median, KS D, p) and, beside, against their radial meshes (:data:`COMPARISON_COLUMNS`)."""
    radial = {r.descriptor: r for r in radial_ks.rows} if radial_ks is not None else {}
    nan = float("nan")
    rows = []
    for r in original_ks.rows:
        q = radial.get(r.descriptor)
        rows.append((r.descriptor, r.n_other, r.other_median, r.real_median, r.statistic,
                     r.pvalue, *((q.real_median, q.statistic, q.pvalue) if q is not None
                                 else (nan, nan, nan))))
    return COMPARISON_COLUMNS, rows


def _thinned(rows: list, max_rows: int = _MAX_ROWS) -> list:
    if len(rows) <= max_rows:
        return rows
    step = -(-len(rows) // max_rows)
    return rows[::step] + ([rows[-1]] if (len(rows) - 1) % step else [])


def _rows_table(rows: Sequence[Mapping], caption: str) -> Table | None:
    if not rows:
        return None
    header = tuple(rows[0])
    return Table(header, _thinned([[row[h] for h in header] for row in rows]), caption=caption)


def _comparison_caption(n_generated: int, n_real: int, ks_original) -> str:
    rows = {r.descriptor: r for r in ks_original.rows}
    subset = (f" Angularity on the first {rows['angularity'].n_other} generated grains."
              if "angularity" in rows and rows["angularity"].n_other < n_generated else "")
    return (f"KS tests of {n_generated} generated grains against the {n_real} real grains' "
            "ORIGINAL meshes (exact descriptors) first, and beside against their radial meshes "
            f"(like for like): median, KS statistic D and p-value.{subset}")


def study_report(path: str | os.PathLike, *, dataset, model, study, generator,
                 generated_table: Mapping[str, np.ndarray],
                 generated_meshes: Sequence = (), generated_label: str = "",
                 heldout=None, harmonics=None, example: dict | None = None,
                 figure_folder: str | os.PathLike, figure_format: str = "png",
                 notes: Sequence[str] = (), sections_after_real: Sequence[Section] = (),
                 sections_last: Sequence[Section] = (), settings: Mapping | None = None, original_meshes: Sequence = (),
                 original_table: Mapping | None = None, radial_table: Mapping | None = None,
                 dem=None, progress=None) -> Path:
    """Draw the figures of a study and write its self-contained HTML report to ``path``.

    Parameters
    ----------
    path : path-like
        The HTML file.
    dataset, model, study
        RadialDataset, ShapeModel and ReconstructionStudy of the real grains.
    generator : GrainGenerator
        The fitted generator of the virtual grains shown (its settings are described).
    generated_table : mapping of str to arrays
        Properties of the virtual grains (radial meshes).
    generated_meshes : sequence of TriangleMesh
        A few of them, for the gallery and the 3D viewer.
    generated_label : str
        Where they come from (a folder, or "N grains, seed S"), for the settings table.
    heldout, harmonics : HeldoutStudy, HarmonicsComparison, optional
        Tables of the shape-model section.
    example : dict, optional
        Data of the radial-sampling figure (``commands.example_grain``).
    figure_folder : path-like
        Where the figure files go (``<stem>.<figure_format>``).
    figure_format : {"png", "svg", "pdf"}
    notes : sequence of str
        Sentences added to the "Virtual grains" section.
    sections_after_real : sequence of Section
        More sections right after "Real grains" (e.g. the scans of ``grainshape.scan``).
    sections_last : sequence of Section
        More sections at the end (e.g. the mechanical tests of ``grainshape.mechanics``).
    settings : mapping, optional
        Extra entries of the settings table.
    original_meshes : sequence of TriangleMesh
        The real grains' original meshes, for the gallery (none: it shows their radial meshes).
    original_table : mapping of str to arrays, optional
        Exact descriptors of the original meshes (default ``dataset.properties``); with an
        ``angularity`` column the comparison includes it (when the generated table has it too).
    radial_table : mapping of str to arrays, optional
        Descriptors of the real grains' radial meshes (default: computed), e.g. with angularity.
    dem : DemView, optional
        The DEM view (:func:`grainshape.validate.dem_view`): its table and figure, in a section
        of their own.

    The generated grains are compared with the real grains' **original meshes** first (exact
    descriptors: what virtual grains must be like), with the comparison against their radial
    meshes (like for like: generated grains are radial meshes) beside it in the same table.
    """
    from .. import __version__
    from ..figures import study_figures
    from ..geometry import radial_properties
    from ..plot import save_figure
    from ..radial import radial_mesh
    from ..validate import compare_sets

    if figure_format not in ("png", "svg", "pdf"):
        raise ParameterError(f"`figure_format` must be png, svg or pdf, got {figure_format!r}")
    real_radial = (radial_properties(dataset.radii, dataset.directions).table()
                   if radial_table is None else dict(radial_table))
    originals = dict(dataset.properties) if original_table is None else dict(original_table)
    ks = compare_sets(real_radial, generated_table)
    names = compared_descriptors(originals, real_radial, generated_table)
    ks_original = compare_sets(originals, generated_table, descriptors=names,
                               label="real original meshes") if names else None
    ks_radial = compare_sets(real_radial, generated_table, descriptors=names,
                             label="real radial meshes") if names else None
    figures = study_figures(dataset, model, study, generated_table=dict(generated_table),
                            generated_meshes=list(generated_meshes),
                            generated_ks={r.descriptor: r.pvalue for r in ks.rows},
                            example=example, real_table=real_radial, original_table=originals,
                            original_meshes=list(original_meshes), original_ks=ks_original,
                            radial_ks=ks_radial, dem=dem, progress=progress)
    from .._files import output_folder

    images = {}
    # figures/ is replaced whole: no figure of an earlier run (another format) stays beside these
    with output_folder(figure_folder, "figures", overwrite=True) as fig_dir:
        for f in figures:
            fig_path = fig_dir.path / f"{f.stem}.{figure_format}"
            save_figure(f.figure, fig_path, fmt=figure_format)
            # PNG and SVG files are embedded as written (rendered once); PDF pages embed as PNG
            images[f.stem] = (fig_dir.final(fig_path) if figure_format in ("png", "svg")
                              else f.figure)
    sections: dict[str, list] = {}
    for f in figures:
        sections.setdefault(f.section, []).append(
            ReportFigure(images[f.stem], caption=f.caption,
                         fmt="svg" if figure_format == "svg" else "png"))

    unit = dataset.unit
    nsf = np.asarray(dataset.non_star_fraction)
    data_text = (f"{len(dataset.names)} grains, unit {unit or 'unknown'}; "
                 f"{int((nsf == 0).sum())} star-shaped from their centroid "
                 f"({100 * (nsf == 0).mean():.1f} %). Radial functions on {len(dataset.directions)} "
                 f"directions ({dataset.provenance.get('path', '')} sampling).")
    out_sections = [Section("Real grains", text=data_text, tables=[Table(
        ("descriptor", "median", "min", "max"), property_summary(dataset.properties),
        caption="Shape descriptors of the original meshes (exact)")]), *sections_after_real]
    shown_k = [k for k in _SHOWN_K if k < model.n_modes] + [model.n_modes]
    pod_tables = [Table(("k", "energy", "error"),
                        [(k, float(study.energy[k - 1]), float(study.error[k - 1]))
                         for k in shown_k],
                        caption="Energy captured by the first k modes (energy.csv has every k)")]
    for table in (
        _rows_table(harmonics.rows() if harmonics is not None else [],
                    "POD against spherical harmonics of degree L on the same directions: relative "
                    "squared error per number of per-grain coefficients (training grains and "
                    "held-out grains)"),
        _rows_table(heldout.rows() if heldout is not None else [],
                    "Held-out check: POD fitted on two thirds of the grains, projection error of "
                    "the remaining third against k"),
    ):
        if table is not None:
            pod_tables.append(table)
    n_generated = len(next(iter(generated_table.values())))
    tables_of = {
        "Shape model (POD)": pod_tables,
        "Reconstruction": [Table(*study.summary_table(reference=ref),
                                 caption=f"Modes per POD error threshold, KS p-values of real "
                                         f"({label}) against reconstructed grains, and relative "
                                         "volume and area errors (%)")
                           for ref, label in (("radial", "radial meshes of all modes"),
                                              ("original", "original meshes, exact"))],
        "Virtual grains": ([Table(*comparison_table(ks_original, ks_radial),
                                  caption=_comparison_caption(n_generated, len(dataset.names),
                                                              ks_original))]
                           if ks_original is not None else
                           [Table(*ks.summary_table(),
                                  caption=f"KS tests: {n_generated} generated grains against "
                                          "the real grains (radial meshes)")]),
    }
    if dem is not None:
        ang = (f"; angularity on the first {dem.n_angularity} grains of each set"
               if dem.n_angularity else "")
        tables_of["DEM view"] = [Table(*dem.summary_table(), caption=(
            f"Convex hulls reduced to {', '.join(map(str, dem.budgets))} vertices: KS p of the "
            f"{dem.n_generated} generated grains' reduced hulls against the {dem.n_real} real "
            f"stones' (original meshes), medians real / generated{ang}; dem_view.csv has "
            "every D and p. Convexity is 1 for every hull and is not compared."))]
    text_of = {"Virtual grains": " ".join((generator_text(generator.settings), *notes))}
    for title in SECTION_ORDER:
        if title in sections or title in tables_of:
            out_sections.append(Section(title, text=text_of.get(title, ()),
                                        figures=sections.get(title, ()),
                                        tables=tables_of.get(title, ())))
    out_sections += list(sections_last)
    viewer = {"real": [radial_mesh(dataset.radii[i], dataset.directions, name=dataset.names[i])
                       for i in range(min(4, len(dataset.names)))],
              "generated": list(generated_meshes[:4])}
    table = {"grains": len(dataset.names), "directions": len(dataset.directions), "unit": unit,
             "provenance": dataset.provenance,
             "model": {"modes": model.n_modes, "centered": model.centered},
             "generator": dict(generator.settings), "generated": generated_label,
             **dict(settings or {})}
    path = Path(path)
    ensure_output_dir(path.parent)
    write_report(path, title="grainshape report", sections=out_sections, settings=table,
                 version=__version__, viewer_grains=viewer)
    for f in figures:
        f.figure.clear()
    return path
