"""The subcommands: options -> a :mod:`grainshape.commands` call -> printed tables.

Every command that writes a result folder runs inside :func:`writes` (one transactional
:func:`grainshape._files.output_folder`).
"""

from __future__ import annotations

import functools
import os
from pathlib import Path

import numpy as np

from ..errors import GrainshapeError, InputError
from ._console import (
    Console,
    print_dataset_summary,
    print_failures,
    print_files,
    print_model_summary,
    print_preset,
)
from ._options import (
    GENERATOR_ARGS,
    explicit_generator_options,
    parse_floats,
    parse_sizes,
    write_run_config,
)
from ._parser import UsageError

__all__ = ["COMMANDS", "writes"]


def writes(kind: str, *, default: str | None = None):
    """Decorator of a command that writes an output folder (``args.output``) of result ``kind``.

    The command runs inside :func:`grainshape._files.output_folder`: it writes into a hidden
    staging folder (``args.output`` is pointed there while it runs), and the complete result
    replaces the destination at the end, or the destination is left as it was. A new command
    adopts this with one line, ``@writes("its kind")``; ``--overwrite`` comes with
    ``_add_common``.
    """

    def decorate(command):
        @functools.wraps(command)
        def run(args, console):
            from .._files import output_folder

            destination = args.output or default
            inputs = [v for name in ("inputs", "model", "real", "generated", "folder", "grading",
                                     "config")
                      for v in _as_list(getattr(args, name, None))]
            with output_folder(destination, kind, overwrite=args.overwrite,
                               inputs=inputs) as out:
                args.output = os.fspath(out.path)
                console.shown = out.shown
                try:
                    return command(args, console, out)
                except GrainshapeError as exc:
                    raise _relocated(exc, out) from exc
                finally:
                    args.output = destination

        run.output_kind = kind
        return run

    return decorate


def _as_list(value) -> list:
    if value is None or value is False:
        return []
    return [os.fspath(v) for v in value] if isinstance(value, (list, tuple)) else [os.fspath(value)]


def _relocated(exc: GrainshapeError, out) -> GrainshapeError:
    """The same error, naming the destination instead of the staging folder."""
    path = getattr(exc, "path", None)
    if path is None or os.fspath(out.path) not in path:
        return exc
    try:
        moved = type(exc)(out.shown(path), exc.problem)
    except TypeError:
        return exc
    moved.mentions = exc.mentions
    return moved


def _load_inputs(args, console: Console):
    from ..io import load_grains

    result = load_grains(args.inputs, scale=args.scale, unit=args.unit or "",
                         strict=args.strict, progress=console.progress("reading"),
                         surface=args.surface, max_hole=args.max_hole, floor=args.floor,
                         jobs=getattr(args, "jobs", None) or 1)
    from ..io import WARNING_NOTES

    for grain in result.grains:
        for note in grain.notes:
            if any(key in note for key in WARNING_NOTES):  # part of the file not used as is
                console.warn(f"{grain.source or grain.name}: {note}")
            else:
                console.detail(f"{grain.name}: {note}")
    for report in result.reports:
        if report.warning:
            console.warn(f"{report.source}: {report.warning}")
    return result


def _write_scan_report(result, analysis, folder, files: dict) -> None:
    """scan_report.csv beside properties.csv: one row per grain read (non-star share filled in)."""
    from ..commands._layout import SCAN_REPORT
    from ..scan import write_scan_report_csv

    ds = analysis.dataset
    nsf = dict(zip(ds.names, np.asarray(ds.non_star_fraction, dtype=float), strict=True))
    rows = [r.with_(non_star_fraction=float(nsf.get(r.name, np.nan))) for r in result.reports]
    files[SCAN_REPORT] = write_scan_report_csv(rows, Path(folder) / SCAN_REPORT)


def _refuse_options_of_saved_generator(args, command: str) -> None:
    """A saved generator keeps its settings: --preset and the generator options given with one
    are refused (not silently left out), before any work."""
    given = [arg for arg in ("preset", *GENERATOR_ARGS) if arg in args._given]
    if not given:
        return
    from .._files import archive_kind
    from ..commands import find_model_file
    from ..errors import GrainshapeError

    try:
        path = find_model_file(args.model)
        saved = archive_kind(path, what="grain generator or shape model") == "grain-generator"
    except GrainshapeError:
        return                     # the command itself says what is wrong with the file
    if saved:
        options = ", ".join(f"--{a.replace('_', '-')} {getattr(args, a)}" for a in given)
        raise UsageError(f"grainshape {command}: {path} is a saved generator, its settings are "
                         f"fixed: {options} does not apply (give the model.npz or the analysis "
                         "folder to choose the generator)")


@writes("analysis")
def _cmd_analyze(args, console: Console, out) -> int:
    from .. import commands

    if args.embedded and args.inputs:
        raise UsageError("grainshape analyze: give INPUT files or --embedded, not both")
    result = None
    if args.embedded:
        from ..datasets import stones

        meshes, failures = stones(), ()
    elif args.inputs:
        result = _load_inputs(args, console)
        meshes, failures = result.grains, result.failures
    else:
        raise UsageError("grainshape analyze: give INPUT files, folders or globs (or --embedded)")
    print_failures(console, failures)
    if not meshes:
        raise InputError(f"none of the {len(failures)} input(s) could be read; nothing to analyze")
    analysis = commands.analyze(meshes, directions=args.directions,
                                path=args.path,
                                centered=not args.uncentered, jobs=args.jobs,
                                scheduler=args.scheduler, failures=failures,
                                angularity=args.angularity,
                                progress=console.progress("sampling"))
    if analysis.failures != tuple(failures):
        print_failures(console, analysis.failures[len(failures):],
                        what="were read but cannot enter the shape model")
    if analysis.model is None:
        out.notes.append(analysis.settings["skipped"])
        console.warn(analysis.settings["skipped"])
    files = commands.write_analysis(analysis, args.output)
    if result is not None:
        _write_scan_report(result, analysis, args.output, files)
    write_run_config(args.output, "analyze", args)
    print_dataset_summary(console, analysis.dataset, len(analysis.failures))
    if analysis.model is not None:
        print_model_summary(console, analysis)
    print_files(console, files, args.output)
    return 1 if analysis.failures else 0


@writes("generation")
def _cmd_generate(args, console: Console, out) -> int:
    from .. import commands

    _refuse_options_of_saved_generator(args, "generate")
    if args.preset == "auto":
        console.info("--preset auto: scoring the candidate generators on held-out grains ...")
    result = commands.generate(args.model, count=args.count, seed=args.seed,
                               output=args.output, fmt=args.format,
                               max_vertices=args.max_vertices, convex=args.convex,
                               preset=args.preset, options=explicit_generator_options(args),
                               properties=args.properties,
                               jobs=args.jobs, scheduler=args.scheduler,
                               progress=console.progress("generating"))
    print_preset(console, result.preset)
    saved = result.preset.selection is None and result.preset.name == "saved generator"
    # a saved generator keeps its own settings: the generator options did not apply
    write_run_config(args.output, "generate", args,
                     leave_out=("preset", *GENERATOR_ARGS) if saved else ())
    console.info(f"generated {result.count} grains (rejection rate "
                 f"{100 * result.rejection_rate:.2f} %)")
    console.table(("descriptor", "median", "min", "max"),
                  commands.property_summary(result.table),
                  title="\nShape descriptors of the generated grains")
    print_files(console, result.files, args.output)
    return 0


@writes("validation")
def _cmd_validate(args, console: Console, out) -> int:
    from .. import commands

    if args.generated is not None:
        if "preset" in args._given:
            raise UsageError("grainshape validate: --preset chooses the generator of the "
                             "validation study; it does not apply with --generated (the grains "
                             "compared are given)")
        del args.preset                     # did not apply, and was not asked for
    study = {} if args.generated is not None else {"preset": args.preset}
    result = commands.validate(args.real, generated=args.generated, output=args.output,
                               seed=args.seed, sizes=parse_sizes(args.sizes),
                               angularity=args.angularity, **study,
                               progress=console.progress("validating"))
    write_run_config(args.output, "validate", args)
    for title, headers, rows in result.tables:
        console.table(headers, rows, title=f"\n{title}")
    print_files(console, result.files, args.output)
    return 0


@writes("export")
def _cmd_export(args, console: Console, out) -> int:
    from .. import commands

    loaded = _load_inputs(args, console)
    print_failures(console, loaded.failures)
    if not loaded.grains:
        raise InputError(f"none of the {len(loaded.failures)} input(s) could be read; nothing "
                         "to export")
    files, reduction = commands.export_meshes(loaded.grains, output=args.output,
                                              fmt=args.format,
                                              max_vertices=args.max_vertices, convex=args.convex,
                                              progress=console.progress("exporting"))
    write_run_config(args.output, "export", args)
    if reduction is not None:
        console.table(*reduction, title="\nVolume and shape change of the exported polyhedra")
    print_files(console, files, args.output)
    return 1 if loaded.failures else 0


@writes("sieve")
def _cmd_sieve(args, console: Console, out) -> int:
    from ..commands import sieve_analysis, write_sieve_analysis

    result = sieve_analysis(args.folder, sieves_mm=parse_floats(args.sieves, "--sieves"),
                            unit=args.unit, strict=args.strict,
                            progress=console.progress("sieve sizes"))
    for text in result.warnings:
        console.warn(text)
    print_failures(console, result.failures)
    files = write_sieve_analysis(result, args.output, figure_format=args.figure_format,
                                 transactional=False)
    sizes = result.sieve_size_mm
    console.info(f"{len(sizes)} grains ({result.kind}); sieve size {sizes.min():.4g} to "
                 f"{sizes.max():.4g} mm, median {np.median(sizes):.4g} mm")
    console.table(("sieve mm", "passing %"),
                  [(float(s), float(p)) for s, p in zip(result.sieves_mm, result.passing,
                                                        strict=True)],
                  title="\nGrading by mass")
    print_files(console, files, args.output)
    return 1 if result.failures else 0


@writes("specimen")
def _cmd_specimen(args, console: Console, out) -> int:
    from ..commands import specimen

    if not args.grading:
        raise UsageError("grainshape specimen: the option --grading is required")
    if args.density is None:
        raise UsageError("grainshape specimen: the option --density is required (kg/m^3)")
    if (args.mass is None) == (args.count is None):
        raise UsageError("grainshape specimen: give --mass KG or --count N (one of them)")
    _refuse_options_of_saved_generator(args, "specimen")
    clumps_given = sorted(k for k in ("clump_spheres", "clump_error") if k in args._given)
    if clumps_given and args.format != "clumps":
        raise UsageError(f"grainshape specimen: --{clumps_given[0].replace('_', '-')} applies "
                         f"to --format clumps only, not --format {args.format}")
    clump = {k: v for k, v in (("n_spheres", args.clump_spheres),
                               ("target_error", args.clump_error)) if v is not None}
    run = specimen(args.model, args.grading, output=args.output, density=args.density,
                   mass=args.mass, count=args.count, fmt=args.format, seed=args.seed,
                   preset=args.preset, options=explicit_generator_options(args),
                   max_vertices=args.max_vertices,
                   clump_options=clump, figure_format=args.figure_format,
                   shapes=args.shapes, progress=console.progress, transactional=False,
                   source=args.source)
    print_preset(console, run.preset)
    write_run_config(args.output, "specimen", args)
    sp = run.specimen
    target = sp.grading
    console.info(f"{len(sp.names)} grains, {sp.total_mass:.6g} kg at {sp.density:g} kg/m^3 "
                 f"(sieve sizes {sp.sieve_size_mm.min():.4g} to {sp.sieve_size_mm.max():.4g} mm)")
    console.table(("sieve mm", "target %", "specimen %", "error %"),
                  [(float(s), float(t), float(p), float(p - t)) for s, t, p in
                   zip(target.sieves_mm, target.passing, sp.passing, strict=True)],
                  title="\nGrading by mass")
    if run.reduction is not None:
        console.table(*run.reduction, title="\nVolume and shape change of the exported polyhedra")
    if run.clumps is not None:
        console.table(*run.clumps.summary(), title="\nSphere clumps: errors against the grains")
    print_files(console, run.files, args.output)
    return 0


def _cmd_report(args, console: Console) -> int:
    from .. import commands

    path = commands.report(args.folder, output=args.output, generated=args.generated,
                           figure_format=args.figure_format, angularity=args.angularity,
                           dem=args.dem, seed=args.seed, preset=args.preset,
                           mechanics=args.mechanics or (),
                           progress=console.progress("figures"))
    console.info(f"report: {path}")
    return 0


@writes("demo", default="grainshape-demo")
def _cmd_demo(args, console: Console, out) -> int:
    import time

    from .. import commands

    if args.format == "none" and (args.max_vertices is not None or args.convex):
        option = "--max-vertices" if args.max_vertices is not None else "--convex"
        raise UsageError(f"grainshape demo: {option} does not apply to --format none (no grain "
                         "file is written)")
    start = time.perf_counter()
    output = Path(args.output)
    result = commands.demo(output, directions=args.directions,
                           path=args.path, centered=not args.uncentered,
                           count=args.count, seed=args.seed,
                           fmt=args.format, max_vertices=args.max_vertices,
                           preset=args.preset, options=explicit_generator_options(args),
                           sizes=parse_sizes(args.sizes), jobs=args.jobs,
                           scheduler=args.scheduler,
                           figure_format=args.figure_format, angularity=args.angularity,
                           dem=args.dem, progress=console.progress)
    print_preset(console, result.generation.preset)
    write_run_config(output, "demo", args)
    print_dataset_summary(console, result.analysis.dataset, 0)
    print_model_summary(console, result.analysis)
    for title, headers, rows in result.tables:
        console.table(headers, rows, title=f"\n{title}")
    console.info(f"\ndone in {time.perf_counter() - start:.1f} s")
    print_files(console, result.files, output)
    console.info(f"\nopen the report: {result.report}")
    return 0


@writes("mechanics")
def _cmd_mechanics(args, console: Console, out) -> int:
    import json

    from ..mechanics import run_test

    parameters = {}
    for item in args.param:
        name, sep, text = item.partition("=")
        if not sep or not name.strip():
            raise UsageError(f"grainshape mechanics: --param takes NAME=VALUE, got {item!r}")
        try:
            parameters[name.strip()] = json.loads(text)
        except ValueError:
            parameters[name.strip()] = text
    result = run_test(args.specimen, test=args.test, engine=args.engine, seed=args.seed,
                      output=args.output, parameters=parameters, transactional=False)
    write_run_config(args.output, "mechanics", args)
    console.table(("measure", "value", "unit"),
                  [(r["measure"], float(r["value"]), r["unit"]) for r in result.rows],
                  title=f"\n{args.test} in {args.engine}, seed {args.seed}")
    files = sorted(p.relative_to(args.output).as_posix()
                   for p in Path(args.output).rglob("*") if p.is_file())
    print_files(console, dict.fromkeys(files), args.output)
    return 0

COMMANDS = {
    "analyze": _cmd_analyze,
    "generate": _cmd_generate,
    "validate": _cmd_validate,
    "export": _cmd_export,
    "report": _cmd_report,
    "sieve": _cmd_sieve,
    "specimen": _cmd_specimen,
    "mechanics": _cmd_mechanics,
    "demo": _cmd_demo,
}
