"""The ``grainshape`` command line: thin layer over :mod:`grainshape.workflow`.

Exit codes: 0 success, 1 failure (bad input, some grains unreadable, ...), 2 usage error.
Errors are printed in one line without a traceback unless ``--debug`` is given.
"""

from __future__ import annotations

import argparse
import functools
import os
import re
import signal
import sys
import textwrap
from collections.abc import Callable, Iterable, Sequence
from pathlib import Path

import numpy as np

from . import _defaults as _D
from ._version import __version__
from .errors import GrainshapeError, InputError, ParameterError

__all__ = ["main", "build_parser"]


class _UsageError(Exception):
    pass


class _Terminated(BaseException):
    """SIGTERM, raised like KeyboardInterrupt so that every output is rolled back."""


def _on_sigterm(signum, frame):  # noqa: ARG001 - signal handler signature
    raise _Terminated()


def _writes(kind: str, *, default: str | None = None):
    """Decorator of a command that writes an output folder (``args.output``) of result ``kind``.

    The command runs inside :func:`grainshape._files.output_folder`: it writes into a hidden
    staging folder (``args.output`` is pointed there while it runs), and the complete result
    replaces the destination at the end, or the destination is left as it was. A new command
    adopts this with one line, ``@_writes("its kind")``; ``--overwrite`` comes with
    ``_add_common``.
    """

    def decorate(command):
        @functools.wraps(command)
        def run(args, console):
            from ._files import output_folder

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
        return type(exc)(out.shown(path), exc.problem)
    except TypeError:
        return exc


class _Parser(argparse.ArgumentParser):
    """ArgumentParser that raises instead of exiting, so main() controls the exit code."""

    def error(self, message):  # noqa: D102 - argparse API
        raise _UsageError(f"{self.prog}: {message}")


_FORMATTER = argparse.RawDescriptionHelpFormatter


def _examples(text: str) -> str:
    return "examples:\n" + textwrap.indent(textwrap.dedent(text).strip(), "  ")


def _add_common(p: argparse.ArgumentParser, *, output_folder: bool = True) -> None:
    g = p.add_argument_group("general options")
    if output_folder:
        g.add_argument("--overwrite", action="store_true",
                       help="replace an output folder that holds another kind of result (or "
                            "files that are no grainshape result); a folder of the same kind is "
                            "always replaced whole")
    g.add_argument("--config", metavar="FILE",
                   help="read options from this TOML file (table named after the command); "
                        "command-line options win")
    g.add_argument("-q", "--quiet", action="store_true", help="print only errors")
    g.add_argument("-v", "--verbose", action="store_true", help="print more details")
    g.add_argument("--debug", action="store_true", help="show tracebacks of errors")


def _defaults_of(p: argparse.ArgumentParser) -> dict:
    """The defaults table of a subcommand's parser (option dest -> value), filled by :func:`_opt`
    and applied by :func:`_fill_defaults` after ``--config``."""
    table = p.get_default("_defaults")
    if table is None:
        table = {}
        p.set_defaults(_defaults=table)
    return table


def _opt(p: argparse.ArgumentParser, g, *flags, value, help: str, shown: str | None = None,
         **kwargs) -> None:
    """``g.add_argument(*flags)`` whose default ``value`` (from :mod:`grainshape._defaults`, the
    one source) is shown at the end of its help and applied when neither the command line nor
    ``--config`` gives the option."""
    text = shown if shown is not None else value
    action = g.add_argument(*flags, help=f"{help} (default {text})", **kwargs)
    _defaults_of(p)[action.dest] = value


#: Generated grains whose angularity is computed when --angularity is given without a number.
ANGULARITY_SUBSET = 300


def _add_angularity_option(p: argparse.ArgumentParser, value: int, what: str) -> None:
    _opt(p, p, "--angularity", type=int, nargs="?", const=ANGULARITY_SUBSET, metavar="N",
         value=value, help=f"also compare the angularity (opt-in descriptor, about 0.05 - 0.3 s "
                           f"a grain) on the first N {what} (N = {ANGULARITY_SUBSET} when not "
                           "given) and on every real grain; 0: not compared")


def _sizes_text(sizes) -> str:
    return ",".join(str(v) for v in sizes)


def _add_analysis_options(p: argparse.ArgumentParser, d: dict) -> None:
    g = p.add_argument_group("analysis options")
    _opt(p, g, "--directions", type=int, metavar="M", value=d["directions"],
         help="number of directions of the uniform basis B2")
    _opt(p, g, "--scale", type=float, metavar="S", value=_D.ANALYZE["scale"],
         help="multiply coordinates by S (e.g. 0.1 for mm -> cm)")
    g.add_argument("--unit", metavar="U", help="length unit of the (scaled) coordinates, e.g. cm")
    _opt(p, g, "--path", choices=("two-stage", "direct"), value=d["path"],
         help="radial sampling: 'two-stage' = constant-step B1 then interpolation onto B2 "
              "(the method); 'direct' = rays along B2")
    g.add_argument("--uncentered", action="store_true",
                   help="POD of the raw radii instead of the centred ones")
    g.add_argument("--strict", action="store_true",
                   help="stop at the first unreadable grain instead of reporting it and going on")
    _opt(p, g, "--jobs", type=int, metavar="N", value=d["jobs"],
         help="worker processes for per-grain work")
    g.add_argument("--scheduler", metavar="S",
                   help="'dask' for a local Dask cluster, or 'dask:tcp://host:port' for an existing one")


def _add_scan_options(p: argparse.ArgumentParser) -> None:
    g = p.add_argument_group("scan options (point clouds, open and multi-part meshes)")
    sd = _D.SCAN
    _opt(p, g, "--surface", choices=("auto", "star", "fit", "implicit"), value=sd["surface"],
         help="surface of a point cloud: 'star' = triangulation through the points (exact for "
              "clean vertex sets), 'fit' = robust smooth fit of the radial function (noisy "
              "scans, holes, missing bottom), 'implicit' = signed distance of the oriented points "
              "(concave grains), 'auto' = star for clean vertex sets, implicit when the fit leaves "
              "points off its surface, else fit (docs/scans.md)")
    _opt(p, g, "--max-hole", dest="max_hole", type=float, metavar="F", value=sd["max_hole"],
         help="refuse a mesh whose holes need more than this share of its surface filled")
    _opt(p, g, "--floor", choices=("auto", "remove", "keep"), value=sd["floor"],
         help="floor / turntable plane in point clouds: 'auto' removes it when found, 'remove' "
              "insists, 'keep' leaves it")


def _add_generate_options(p: argparse.ArgumentParser, d: dict) -> None:
    gd = _D.GENERATOR
    g = p.add_argument_group("generation options")
    _opt(p, g, "--count", type=int, metavar="N", value=d["count"], help="number of grains")
    _opt(p, g, "--seed", type=int, metavar="S", value=d["seed"],
         help="random seed; same seed, same grains")
    _opt(p, g, "--copula", choices=("gaussian", "student-t", "independent", "normal"),
         value=gd["copula"], shown=f"{gd['copula']}, the method",
         help="dependence model of the POD coefficients")
    _opt(p, g, "--marginal", choices=("exact", "interpolated", "kde"), value=gd["marginal"],
         shown=f"{gd['marginal']} (the empirical CDF), the method",
         help="marginal law of each coefficient")
    _opt(p, g, "--modes", dest="modes", type=int, metavar="K", value=gd["n_modes"], shown="all",
         help="use the first K modes")
    _opt(p, g, "--energy", type=float, metavar="E", value=gd["energy"], shown="none",
         help="use the fewest modes that capture the energy fraction E (e.g. 0.975)")
    cal = _D.CALIBRATED_OPTIONS
    by_preset = f"; the default preset '{d['preset']}' sets "
    _opt(p, g, "--normalize", choices=("none", "mean_radius"),
         value="none" if gd["normalize"] is None else gd["normalize"],
         shown=f"{gd['normalize'] or 'none'}, the method{by_preset}{cal['normalize']}",
         help="'mean_radius': model the shape r/Rm and the size log Rm separately, tied in the "
              "copula")
    _opt(p, g, "--transform", choices=("linear", "log"), value=gd["transform"],
         shown=f"{gd['transform']}, the method{by_preset}{cal['transform']}",
         help="'log': POD of log r, so radii stay positive")
    _opt(p, g, "--calibrate", metavar="NAMES", value=gd["calibrate"],
         shown=f"none, the method{by_preset}{','.join(cal['calibrate'])}",
         help="descriptor calibration, e.g. 'convexity,sphericity': keep candidates with the "
              "probability that brings these descriptors to the analysed grains' (the exact "
              "descriptors of the scans in the analysis folder; docs/generator.md; a convex "
              "hull per candidate, about 3 candidates per grain); 'none': no calibration (the "
              "fastest stream, e.g. for 10^6 grains)")
    rec = _D.RECOMMENDED_OPTIONS
    _opt(p, g, "--preset", choices=tuple(_D.PRESETS), value=d["preset"],
         help="'calibrated': --normalize mean_radius --transform log --calibrate "
              "convexity,sphericity with all modes, the generator that validated best against "
              "held-out original stones, as close to them as a perfect copy of the training "
              "stones (docs/generator.md, 'The default'); "
              "'paper': the method as published (all modes, linear radii, no calibration); "
              "'auto': choose the transform, the size/shape separation, the number "
              "of modes and the calibration by held-out validation against the original grains "
              "of the analysis folder (3 folds; prints what it picked and why); "
              f"'recommended': --normalize {rec['normalize']} --transform "
              f"{rec['transform']} --energy {rec['energy']}, which matches sphericity "
              "and convexity of the real grains' radial meshes, not of the original "
              "scans (docs/generator.md, goal table); options given "
              "explicitly win over the preset")


def _add_export_options(p: argparse.ArgumentParser, *, default: str,
                        allow_none: bool = True) -> None:
    g = p.add_argument_group("export options")
    _opt(p, g, "--format", dest="format",
         choices=("stl", "obj", "ply", "yade", "lmgc90") + (("none",) if allow_none else ()),
         value=default, help="output format of the grains")
    g.add_argument("--max-vertices", type=int, metavar="N",
                   help="reduce each exported grain to at most N vertices (polyhedral DEM contact "
                        "costs with every vertex)")
    g.add_argument("--convex", action="store_true",
                   help="export the convex hull of each grain (volume change reported)")


def build_parser() -> argparse.ArgumentParser:
    parser = _Parser(
        prog="grainshape",
        formatter_class=_FORMATTER,
        description="Characterize the 3D shape of real grains from their scans (POD of radial "
                    "functions) and generate statistically equivalent virtual grains for DEM codes.",
        epilog=_examples("""
            grainshape demo --output results          # the whole method on the embedded 132 stones
            grainshape analyze scans/*.stl --output study --unit mm
            grainshape generate study/model.npz --count 10000 --seed 1 --format yade --output gen
            grainshape validate study --generated gen --output val
            grainshape report study --output study/report.html
        """),
    )
    parser.add_argument("--version", action="version", version=f"grainshape {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", parser_class=_Parser)

    p = sub.add_parser(
        "analyze", formatter_class=_FORMATTER,
        help="scans -> measured, aligned grains -> radial dataset -> shape model",
        description="Read grains (meshes or point clouds), measure them exactly, align them on their "
                    "principal axes, sample their radial function, fit the POD shape model and test "
                    "its reconstructions.",
        epilog=_examples("""
            grainshape analyze scans/ --output study
            grainshape analyze 'scans/**/*.ply' --output study --scale 0.1 --unit cm --directions 2000
            grainshape analyze --embedded --output study       # the embedded 132 stones
        """),
    )
    p.add_argument("inputs", nargs="*", metavar="INPUT", help="files, folders or glob patterns")
    _add_scan_options(p)
    p.add_argument("--embedded", action="store_true", help="analyze the embedded 132 stones")
    p.add_argument("-o", "--output", metavar="DIR", help="output folder (required)")
    _add_analysis_options(p, _D.ANALYZE)
    p.add_argument("--angularity", action="store_true",
                   help="also measure the angularity of the original meshes (opt-in "
                        "descriptor, about 0.05 - 0.3 s a grain; kept in radial_dataset.npz "
                        "for validate / report --angularity)")
    _add_common(p)

    p = sub.add_parser(
        "generate", formatter_class=_FORMATTER,
        help="shape model -> N virtual grains in a chosen format",
        description="Fit the statistical model of the POD coefficients (empirical marginals and a "
                    "copula) and sample virtual grains. MODEL is a model.npz or generator.npz file "
                    "(or an analysis folder that holds one).",
        epilog=_examples("""
            grainshape generate study/model.npz --count 1000 --seed 7 --output gen --format stl
            grainshape generate study --count 300 --format yade --max-vertices 64 --output dem
            grainshape generate study --count 1000000 --format none --properties basic --calibrate none --output big
        """),
    )
    p.add_argument("model", metavar="MODEL", help="model.npz, generator.npz, or a folder holding one")
    p.add_argument("-o", "--output", metavar="DIR", help="output folder (required)")
    _add_generate_options(p, _D.GENERATE)
    _add_export_options(p, default=_D.GENERATE["fmt"])
    _opt(p, p, "--properties", choices=("all", "basic"), value=_D.GENERATE["properties"],
         help="descriptors in properties.csv: 'all' or 'basic' (volume, area, mean radius, "
              "equivalent diameter, sphericity; no convex hull per grain, far faster for "
              "10^5-10^6 grains; other columns NaN)")
    _opt(p, p, "--jobs", type=int, metavar="N", value=_D.GENERATE["jobs"], help="worker processes")
    p.add_argument("--scheduler", metavar="S", help="'dask' or 'dask:tcp://host:port'")
    _add_common(p)

    p = sub.add_parser(
        "validate", formatter_class=_FORMATTER,
        help="compare real grains with generated (or reconstructed) ones: KS tests",
        description="Two-sample Kolmogorov-Smirnov tests of surface, volume, mean radius, sphericity, "
                    "elongation, flatness and convexity (and angularity with --angularity). REAL "
                    "is a properties.csv or an analysis folder. With --generated, compares with "
                    "that set (a properties.csv or a folder holding one): against the real "
                    "grains' original meshes first, their radial meshes beside; without it, runs "
                    "the full validation study of the "
                    "analysis folder's model (sets of 300 to 10,000 grains, held-out check, "
                    "dependence, copula variants).",
        epilog=_examples("""
            grainshape validate study --generated gen --output val
            grainshape validate study/properties.csv --generated gen/properties.csv --output val
            grainshape validate study --output val --seed 3     # full study from study/model.npz
            grainshape validate study --generated gen --output val --angularity 500
        """),
    )
    p.add_argument("real", metavar="REAL", help="properties.csv of the real grains, or an analysis folder")
    p.add_argument("--generated", metavar="GEN", help="properties.csv or folder of the other set")
    p.add_argument("-o", "--output", metavar="DIR", help="output folder (required)")
    _opt(p, p, "--seed", type=int, metavar="S", value=_D.VALIDATE["seed"],
         help="random seed of the study")
    _opt(p, p, "--sizes", metavar="N,N,...", value=_sizes_text(_D.VALIDATE["sizes"]),
         help="set sizes of the study")
    _add_angularity_option(p, _D.VALIDATE["angularity"],
                           "generated grains (of each set of the study)")
    _add_common(p)

    p = sub.add_parser(
        "export", formatter_class=_FORMATTER,
        help="grain files -> DEM formats (YADE, LMGC90), convex hulls, reduced vertex counts",
        epilog=_examples("""
            grainshape export gen/*.stl --format yade --max-vertices 64 --output dem
            grainshape export scans/ --format lmgc90 --convex --output lmgc
        """),
    )
    p.add_argument("inputs", nargs="+", metavar="INPUT", help="files, folders or glob patterns")
    p.add_argument("-o", "--output", metavar="DIR", help="output folder (required)")
    _opt(p, p, "--scale", type=float, metavar="S", value=_D.ANALYZE["scale"],
         help="multiply coordinates by S")
    p.add_argument("--unit", metavar="U", help="length unit of the (scaled) coordinates")
    p.add_argument("--strict", action="store_true", help="stop at the first unreadable grain")
    _add_scan_options(p)
    _add_export_options(p, default=_D.EXPORT["fmt"], allow_none=False)
    _add_common(p)

    p = sub.add_parser(
        "sieve", formatter_class=_FORMATTER,
        help="sieve analysis: sieve size of every grain and the grading curve by mass",
        description="Sieve size of every grain (the smallest square aperture it passes through, "
                    "docs/dem.md) and the cumulative percentage by mass passing each sieve. DIR "
                    "is a folder of grain files (e.g. from generate or specimen) or an analysis "
                    "folder. Writes OUT/grading.csv (sieve_mm,passing_percent), "
                    "OUT/sieve_sizes.csv and the semi-log figure OUT/grading.png.",
        epilog=_examples("""
            grainshape sieve gen --output gen_grading
            grainshape sieve study --output study_grading --sieves 63,90,125,180,250
        """),
    )
    p.add_argument("folder", metavar="DIR", help="folder of grain files, or an analysis folder")
    p.add_argument("-o", "--output", metavar="OUT", help="output folder (required)")
    p.add_argument("--sieves", metavar="MM,MM,...",
                   help="sieve apertures in mm (default: a sqrt(2) series spanning the grains)")
    p.add_argument("--unit", metavar="U", help="length unit of the grain files when they do not "
                                               "say it (mm, cm, m)")
    p.add_argument("--strict", action="store_true", help="stop at the first unreadable grain")
    _opt(p, p, "--figure-format", choices=("png", "svg", "pdf"), value=_D.SIEVE["figure_format"],
         help="format of the grading figure")
    _add_common(p)

    p = sub.add_parser(
        "specimen", formatter_class=_FORMATTER,
        help="a DEM specimen: grains to a grading curve by mass, of a given mass or count",
        description="Generate grains whose grading curve by mass follows FILE.csv (header "
                    "sieve_mm,passing_percent) within 1 %% at every sieve, of a total mass (or "
                    "count) and density, and write them for a DEM code with their rigid-body "
                    "data. Shapes come from the model, sizes from the grading (docs/dem.md). An "
                    "impossible curve is refused with the reason and nothing is written.",
        epilog=_examples("""
            grainshape specimen study --grading ballast.csv --mass 50 --density 2700 --format yade --seed 1 --output dem
            grainshape specimen study/model.npz --grading ballast.csv --count 200 --density 2650 --format clumps --output clumps
        """),
    )
    p.add_argument("model", metavar="MODEL", help="model.npz, generator.npz, or a folder holding one")
    p.add_argument("-o", "--output", metavar="DIR", help="output folder (required)")
    p.add_argument("--grading", metavar="FILE.csv|PRESET",
                   help="grading curve: CSV with the header sieve_mm,passing_percent (required)")
    p.add_argument("--mass", type=float, metavar="KG", help="total mass of the specimen (kg)")
    p.add_argument("--density", type=float, metavar="KG_PER_M3",
                   help="particle density in kg/m^3 (required)")
    _add_generate_options(p, _D.SPECIMEN)
    _opt(p, p, "--format", dest="format",
         choices=("stl", "obj", "ply", "yade", "lmgc90", "clumps", "none"),
         value=_D.SPECIMEN["fmt"], help="output format of the grains")
    p.add_argument("--max-vertices", type=int, metavar="N",
                   help="reduce each exported grain to at most N vertices")
    p.add_argument("--clump-spheres", type=int, metavar="N",
                   help="clumps: spheres per grain (default: until the errors are under "
                        "--clump-error)")
    _opt(p, p, "--clump-error", type=float, metavar="E", value=_D.SPECIMEN["target_error"],
         help="clumps: target relative volume and inertia error")
    _opt(p, p, "--shapes", choices=("conditional", "independent"),
         value=_D.SPECIMEN["shapes"],
         help="shapes per size class: conditional (drawn at the relative size of the class, "
              "so shape follows size as in the model's grains) or independent (the same shape "
              "mixture in every class)")
    _opt(p, p, "--figure-format", choices=("png", "svg", "pdf"),
         value=_D.SPECIMEN["figure_format"], help="format of the grading figure")
    _add_common(p)

    p = sub.add_parser(
        "report", formatter_class=_FORMATTER,
        help="figures and a self-contained HTML report of an analysis folder",
        epilog=_examples("""
            grainshape report study --output study/report.html
            grainshape report study --generated gen --figure-format svg
        """),
    )
    p.add_argument("folder", metavar="DIR", help="an analysis folder (from analyze or demo)")
    p.add_argument("--generated", metavar="GEN", help="folder of generated grains to show too")
    p.add_argument("-o", "--output", metavar="FILE", help="HTML file (default DIR/report.html)")
    _opt(p, p, "--figure-format", choices=("png", "svg", "pdf"), value=_D.REPORT["figure_format"],
         help="format of the figure files written beside the report")
    _opt(p, p, "--seed", type=int, metavar="S", value=_D.REPORT["seed"],
         help="seed of the grains generated for figures")
    _add_angularity_option(p, _D.REPORT["angularity"], "generated grains")
    _opt(p, p, "--dem", type=int, metavar="N", value=_D.REPORT["dem"],
         help="DEM view: convex hulls reduced to 16, 32, 64 vertices of the original meshes and "
              "of the first N generated grains, compared (needs the original meshes: the "
              "embedded stones); 0: none")
    _add_common(p, output_folder=False)

    p = sub.add_parser(
        "demo", formatter_class=_FORMATTER,
        help="the whole chain on the embedded 132 stones: analyze, generate, validate, report",
        epilog=_examples("""
            grainshape demo --output results
            grainshape demo --output results --count 2000 --seed 5 --format yade
        """),
    )
    p.add_argument("-o", "--output", metavar="DIR", help="output folder (default grainshape-demo)")
    _add_analysis_options(p, _D.DEMO)
    _add_generate_options(p, _D.DEMO)
    _add_export_options(p, default=_D.DEMO["fmt"])
    _opt(p, p, "--sizes", metavar="N,N,...", value=_sizes_text(_D.VALIDATE["sizes"]),
         help="set sizes of the validation study")
    _opt(p, p, "--figure-format", choices=("png", "svg", "pdf"), value=_D.DEMO["figure_format"],
         help="figure file format")
    _add_angularity_option(p, _D.DEMO["angularity"],
                           "grains of each generated set (validation study and report)")
    _opt(p, p, "--dem", type=int, metavar="N", value=_D.DEMO["dem"],
         help="DEM view of the report: convex hulls reduced to 16, 32, 64 vertices of the 132 "
              "stones and of the first N generated grains; 0: none")
    _add_common(p)
    return parser


# --------------------------------------------------------------------------------------------
# Output helpers (the only place that prints).


class Console:
    """Where the command line prints: results to stdout, progress and errors to stderr."""

    def __init__(self, *, quiet: bool = False, verbose: bool = False):
        self.quiet = quiet
        self.verbose = verbose
        self.shown: Callable[[str], str] = str  # staging folder -> destination in messages
        self.words: Callable[[str], str] = str  # library parameter names -> the options

    def info(self, text: str = "") -> None:
        if not self.quiet:
            print(self.shown(text), flush=True)

    def detail(self, text: str) -> None:
        if self.verbose and not self.quiet:
            print(self.shown(text), flush=True)

    def warn(self, text: str) -> None:
        print(f"warning: {self.shown(self.words(text))}", file=sys.stderr, flush=True)

    def error(self, text: str) -> None:
        print(f"error: {self.shown(text)}", file=sys.stderr, flush=True)

    def progress(self, desc: str) -> Callable[[Iterable], Iterable] | None:
        """A function wrapping an iterable in a progress bar on stderr (None when quiet)."""
        if self.quiet:
            return None

        def wrap(iterable):
            if not self.verbose and not sys.stderr.isatty():
                return iterable          # what tqdm(disable=None) does, without importing it
            from tqdm import tqdm

            return tqdm(iterable, desc=desc, leave=False,
                        file=sys.stderr, dynamic_ncols=True, mininterval=0.3,
                        disable=None if not self.verbose else False)

        return wrap

    def table(self, headers: Sequence[str], rows: Sequence[Sequence], *, title: str = "") -> None:
        if self.quiet:
            return
        self.info(format_table(headers, rows, title=title))


def _cell(value) -> str:
    if isinstance(value, float):
        if value != value:
            return "nan"
        a = abs(value)
        if a != 0 and (a >= 1e5 or a < 1e-3):
            return f"{value:.3e}"
        return f"{value:.4g}"
    return str(value)


def format_table(headers: Sequence[str], rows: Sequence[Sequence], *, title: str = "") -> str:
    """Plain-text table with right-aligned numbers."""
    cells = [[_cell(v) for v in row] for row in rows]
    widths = [max([len(h)] + [len(r[i]) for r in cells]) for i, h in enumerate(headers)]
    numeric = [all(isinstance(row[i], (int, float)) for row in rows) if rows else False
               for i in range(len(headers))]

    def fmt(row):
        return "  ".join(c.rjust(w) if numeric[i] else c.ljust(w)
                         for i, (c, w) in enumerate(zip(row, widths, strict=True))).rstrip()

    out = []
    if title:
        out.append(title)
    out.append(fmt(list(headers)))
    out.append("  ".join("-" * w for w in widths))
    out.extend(fmt(r) for r in cells)
    return "\n".join(out)


# --------------------------------------------------------------------------------------------


#: Generator options of the command line -> GrainGenerator parameters.
_GENERATOR_ARGS = {"copula": "copula", "marginal": "marginal", "modes": "n_modes",
                   "energy": "energy", "normalize": "normalize", "transform": "transform",
                   "calibrate": "calibrate"}


def _resolve_options(args: argparse.Namespace, command: str) -> argparse.Namespace:
    """Every option's effective value: the command line, else ``--config``, else the preset
    (``--preset``, default ``calibrated``: :data:`grainshape._defaults.PRESETS`), else the
    default of :mod:`grainshape._defaults`."""
    defaults = getattr(args, "_defaults", None) or {}
    if getattr(args, "config", None):
        from ._config import read_config

        values = read_config(args.config, command)
        known = vars(args)
        for key, value in values.items():
            if key not in known or key.startswith("_"):
                raise _UsageError(f"grainshape {command}: unknown option {key!r} in {args.config}")
            if known[key] in (None, False, []):
                setattr(args, key, value)
    if hasattr(args, "preset") and args.preset is None:
        args.preset = defaults.get("preset")
    if getattr(args, "preset", None) in _D.PRESETS:
        table = _D.PRESETS[args.preset]
        preset = {arg: table[name] for arg, name in _GENERATOR_ARGS.items() if name in table}
        if args.modes is not None:
            preset.pop("energy", None)  # --modes replaces the preset's energy threshold
        args._preset_keys = tuple(k for k in preset if getattr(args, k) is None)
        for key in args._preset_keys:
            setattr(args, key, preset[key])
    for key, value in defaults.items():
        if getattr(args, key, None) is None:
            setattr(args, key, value)
    return args


_NEEDS_OUTPUT = ("analyze", "generate", "validate", "export", "sieve", "specimen")


def main(argv: Sequence[str] | None = None) -> int:
    """Run the command line; return the exit code.

    SIGTERM is handled like SIGINT (every output folder is rolled back): exit 143 and 130.
    """
    import threading

    if threading.current_thread() is not threading.main_thread():
        return _main(argv)
    previous = signal.signal(signal.SIGTERM, _on_sigterm)
    try:
        return _main(argv)
    finally:
        signal.signal(signal.SIGTERM, previous)


def _command(argv: Sequence[str], parser: argparse.ArgumentParser) -> str | None:
    sub = next((a for a in parser._actions if isinstance(a, argparse._SubParsersAction)), None)
    return next((a for a in argv if sub is not None and a in sub.choices), None)


_PARAMETER = re.compile(r"`(\w+)`(?:=(?:'([^']*)'|([^\s,;)']+)))?")


def _in_cli_words(message: str, parser: argparse.ArgumentParser, command: str | None) -> str:
    """Library messages name parameters (`fmt`='none', `overwrite`); the command line says
    the options of ``command`` that set them (--format none, --overwrite)."""
    sub = next((a for a in parser._actions if isinstance(a, argparse._SubParsersAction)), None)
    if sub is None or command not in sub.choices:
        return message
    words = {}
    for action in sub.choices[command]._actions:
        if action.option_strings:
            words[action.dest] = max(action.option_strings, key=len)
        elif action.metavar:
            words[action.dest] = str(action.metavar)
    words.setdefault("fmt", words.get("format"))
    words.setdefault("n_modes", words.get("modes"))

    def say(match):
        word = words.get(match.group(1))
        if not word:
            return match.group(0)
        value = match.group(2) if match.group(2) is not None else match.group(3)
        return word if value is None else f"{word} {value}"

    return _PARAMETER.sub(say, message)


def _main(argv: Sequence[str] | None) -> int:
    parser = build_parser()
    argv = list(sys.argv[1:] if argv is None else argv)
    debug = "--debug" in argv
    try:
        args = parser.parse_args(argv)
        if args.command is None:
            parser.print_help()
            return 2
        args = _resolve_options(args, args.command)
        if args.command in _NEEDS_OUTPUT and not args.output:
            raise _UsageError(f"grainshape {args.command}: the option --output is required")
        console = Console(quiet=args.quiet, verbose=args.verbose)
        console.words = functools.partial(_in_cli_words, parser=parser, command=args.command)
        return int(_COMMANDS[args.command](args, console))
    except _UsageError as exc:
        print(f"{exc}\nTry 'grainshape {argv[0] if argv else ''} --help'.".replace("  ", " "),
              file=sys.stderr)
        return 2
    except ParameterError as exc:
        if debug:
            raise
        print(f"error: {_in_cli_words(str(exc), parser, _command(argv, parser))}", file=sys.stderr)
        return 2
    except GrainshapeError as exc:
        if debug:
            raise
        print(f"error: {_in_cli_words(str(exc), parser, _command(argv, parser))}", file=sys.stderr)
        return 1
    except KeyboardInterrupt:
        print("interrupted (SIGINT); output folders left as they were", file=sys.stderr)
        return 130
    except _Terminated:
        print("terminated (SIGTERM); output folders left as they were", file=sys.stderr)
        return 143
    except Exception as exc:  # an unexpected failure: still one line unless --debug
        if debug:
            raise
        print(f"error: unexpected {type(exc).__name__}: {exc} (rerun with --debug for details)",
              file=sys.stderr)
        return 1


# --------------------------------------------------------------------------------------------
# Commands: options -> workflow calls -> printed tables.


def _print_files(console: Console, files: dict, folder) -> None:
    console.info(f"\nwritten in {folder}:")
    for name in files:
        console.info(f"  {name}")


def _print_failures(console: Console, failures, *, what: str = "could not be read") -> None:
    if not failures:
        return
    console.error(f"{len(failures)} input(s) {what}:")
    for failure in failures:
        print(f"  {failure.message}", file=sys.stderr)


def _load_inputs(args, console: Console):
    from .io import load_grains

    result = load_grains(args.inputs, scale=args.scale, unit=args.unit or "",
                         strict=args.strict, progress=console.progress("reading"),
                         surface=args.surface, max_hole=args.max_hole, floor=args.floor,
                         jobs=getattr(args, "jobs", None) or 1)
    from .io import WARNING_NOTES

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
    from .scan import write_scan_report_csv

    ds = analysis.dataset
    nsf = dict(zip(ds.names, np.asarray(ds.non_star_fraction, dtype=float), strict=True))
    rows = [r.with_(non_star_fraction=float(nsf.get(r.name, np.nan))) for r in result.reports]
    files["scan_report.csv"] = write_scan_report_csv(rows, Path(folder) / "scan_report.csv")


def _print_dataset_summary(console: Console, dataset, n_failed: int) -> None:
    from .workflow import property_summary

    nsf = np.asarray(dataset.non_star_fraction)
    n = len(dataset.names)
    console.info(f"grains read: {n}" + (f" ({n_failed} failed)" if n_failed else ""))
    console.info(f"star-shaped from the centroid: {int((nsf == 0).sum())} of {n} "
                 f"({100.0 * (nsf == 0).mean():.1f} %); worst: {100.0 * nsf.max():.2f} % of "
                 f"directions cross the surface more than once")
    unit = dataset.unit
    units = {"volume": f"{unit}^3" if unit else "", "area": f"{unit}^2" if unit else "",
             "mean_radius": unit}
    rows = [(f"{k}" + (f" [{units[k]}]" if units.get(k) else ""), med, lo, hi)
            for k, med, lo, hi in property_summary(dataset.properties)]
    console.table(("descriptor", "median", "min", "max"), rows,
                  title="\nShape descriptors of the real grains (exact, original meshes)")


def _print_model_summary(console: Console, analysis) -> None:
    model, study = analysis.model, analysis.study
    k90 = model.n_modes_for_error(0.10)
    k99 = model.n_modes_for_error(0.01)
    console.info(f"\nPOD shape model: {model.n_modes} modes on {model.n_directions} directions; "
                 f"mode 1 alone {100 * float(model.energy(1)):.1f} % of the energy, "
                 f"90 % at k = {k90}, 99 % at k = {k99}")
    for reference, label in (("radial", "radial meshes of all modes"),
                             ("original", "original meshes, exact")):
        headers, rows = study.summary_table(reference=reference)
        console.table(headers, rows,
                      title=f"\nReconstruction at POD error thresholds: KS p-values, real "
                            f"({label}) vs reconstructed grains, and relative errors")
    if analysis.harmonics is not None and console.verbose:
        rows = analysis.harmonics.rows()
        headers = list(rows[0].keys())
        console.table(headers, [[r[h] for h in headers] for r in rows],
                      title="\nPOD against spherical harmonics")


def _write_config(folder, command: str, args, extra: dict | None = None, *,
                  leave_out: Iterable[str] = ()) -> None:
    """Record every effective option of the run (defaults and preset applied) in
    grainshape-config.toml; ``leave_out`` options did not apply (with a comment saying so)."""
    from ._config import CONFIG_NAME, write_config

    leave_out = tuple(leave_out)
    skip = {"command", "config", "quiet", "verbose", "debug", "output", "overwrite", *leave_out}
    table = {k: v for k, v in vars(args).items() if k not in skip and not k.startswith("_")}
    table.update(extra or {})
    note = (f"not recorded, they did not apply: {', '.join(sorted(leave_out))}"
            if leave_out else "")
    write_config(Path(folder) / CONFIG_NAME, {command: table}, note=note)


@_writes("analysis")
def _cmd_analyze(args, console: Console, out) -> int:
    from . import workflow

    if args.embedded and args.inputs:
        raise _UsageError("grainshape analyze: give INPUT files or --embedded, not both")
    result = None
    if args.embedded:
        from .datasets import stones

        meshes, failures = stones(), ()
    elif args.inputs:
        result = _load_inputs(args, console)
        meshes, failures = result.grains, result.failures
    else:
        raise _UsageError("grainshape analyze: give INPUT files, folders or globs (or --embedded)")
    _print_failures(console, failures)
    if not meshes:
        raise InputError(f"none of the {len(failures)} input(s) could be read; nothing to analyze")
    analysis = workflow.analyze(meshes, directions=args.directions,
                                path=args.path,
                                centered=not args.uncentered, jobs=args.jobs,
                                scheduler=args.scheduler, failures=failures,
                                angularity=args.angularity,
                                progress=console.progress("sampling"))
    if analysis.failures != tuple(failures):
        _print_failures(console, analysis.failures[len(failures):],
                        what="were read but cannot enter the shape model")
    if analysis.model is None:
        out.notes.append(analysis.settings["skipped"])
        console.warn(analysis.settings["skipped"])
    files = workflow.write_analysis(analysis, args.output)
    if result is not None:
        _write_scan_report(result, analysis, args.output, files)
    _write_config(args.output, "analyze", args)
    _print_dataset_summary(console, analysis.dataset, len(analysis.failures))
    if analysis.model is not None:
        _print_model_summary(console, analysis)
    _print_files(console, files, args.output)
    return 1 if analysis.failures else 0


@_writes("generation")
def _cmd_generate(args, console: Console, out) -> int:
    from . import workflow

    options = _run_generator_options(args, console)
    if getattr(args, "preset", None) == "auto":
        options = _auto_options(args, console)
    result = workflow.generate(args.model, count=args.count, seed=args.seed,
                               output=args.output, fmt=args.format,
                               max_vertices=args.max_vertices, convex=args.convex,
                               options=options,
                               properties=args.properties,
                               jobs=args.jobs, scheduler=args.scheduler,
                               progress=console.progress("generating"))
    from ._files import archive_kind

    saved = archive_kind(workflow.find_model_file(args.model)) == "grain-generator"
    # a saved generator keeps its own settings: the generator options did not apply
    _write_config(args.output, "generate", args,
                  leave_out=("preset", *_GENERATOR_ARGS) if saved else ())
    console.info(f"generated {result.count} grains (rejection rate "
                 f"{100 * result.rejection_rate:.2f} %)")
    console.table(("descriptor", "median", "min", "max"),
                  workflow.property_summary(result.table),
                  title="\nShape descriptors of the generated grains")
    _print_files(console, result.files, args.output)
    return 0


def _auto_options(args, console: Console) -> dict:
    """--preset auto: generator options picked by held-out validation on the analysis folder's
    grains (grainshape.validate.select_generator); prints the choice and the reason."""
    from .radial import RadialDataset
    from .validate import select_generator

    model = Path(args.model)
    folder = model if model.is_dir() else model.parent
    path = folder / "radial_dataset.npz"
    if not path.is_file():
        raise _UsageError(f"grainshape generate --preset auto: {path} is missing; give the "
                          "analysis folder (its radial_dataset.npz holds the original grains' "
                          "descriptors the choice is validated against)")
    console.info("--preset auto: scoring the candidate generators on held-out grains ...")
    dataset = RadialDataset.load(path)
    folds = max(2, min(3, len(dataset.radii) // 3))   # a held-out third, or half of few grains
    selection = select_generator(dataset, folds=folds, rng=args.seed)
    console.info(selection.reason)
    rows = sorted(selection.rows, key=lambda r: r["score"])
    console.table(("candidate", "modes", f"worst held-out KS D (mean of {folds} folds)", "mostly"),
                  [(r["name"], r["n_modes"], f"{r['score']:.3f}", r["worst"]) for r in rows]
                  + [("oracle: the training grains resampled (the yardstick)", "",
                      f"{selection.oracle['score']:.3f}", "")],
                  title="\n--preset auto: candidates")
    return dict(selection.options)


def _run_generator_options(args, console: Console) -> dict:
    """The generator options of ``generate`` and ``specimen``: :func:`_generator_options`, but
    for a saved generator file only those given explicitly (the preset's do not apply: its
    settings are fixed), and without the preset's calibration, with a warning, when the model
    has too few grains for it (an explicit ``--calibrate`` is refused there instead)."""
    from . import workflow
    from ._files import archive_kind
    from .generate._calibration import min_grains

    options = _generator_options(args)
    from_preset = {_GENERATOR_ARGS[k] for k in getattr(args, "_preset_keys", ())}
    path = workflow.find_model_file(args.model)
    if archive_kind(path, what="grain generator or shape model") == "grain-generator":
        return {k: v for k, v in options.items() if k not in from_preset}
    if "calibrate" in from_preset and options.get("calibrate"):
        n, needed = workflow.model_grains(path), min_grains(len(options["calibrate"]))
        if n < needed:
            console.warn(f"{path}: {n} grains, the calibration of the preset "
                         f"'{args.preset}' needs at least {needed}: generated without it")
            options.pop("calibrate")
    return options


def _generator_options(args) -> dict:
    """GrainGenerator options of the effective --copula, --marginal, --modes, --energy,
    --normalize, --transform (preset and defaults applied by :func:`_resolve_options`), those
    that differ from the generator's defaults (a saved generator refuses any option)."""
    options = {name: getattr(args, arg) for arg, name in _GENERATOR_ARGS.items()}
    if options["normalize"] == "none":
        options["normalize"] = None
    if isinstance(options["calibrate"], str):
        options["calibrate"] = (None if options["calibrate"].strip() == "none" else
                                tuple(n.strip() for n in options["calibrate"].split(",")
                                      if n.strip()))
    elif options["calibrate"] is not None:   # a list, from --config
        options["calibrate"] = tuple(options["calibrate"])
    return {k: v for k, v in options.items() if v != _D.GENERATOR[k]}


def _parse_sizes(text):
    if text is None:
        return None
    if isinstance(text, (list, tuple)):
        return tuple(int(v) for v in text)
    try:
        return tuple(int(v) for v in str(text).split(",") if v.strip())
    except ValueError as exc:
        raise _UsageError(f"--sizes must be comma-separated integers, got {text!r}") from exc


@_writes("validation")
def _cmd_validate(args, console: Console, out) -> int:
    from . import workflow

    result = workflow.validate(args.real, generated=args.generated, output=args.output,
                               seed=args.seed, sizes=_parse_sizes(args.sizes),
                               angularity=args.angularity,
                               progress=console.progress("validating"))
    _write_config(args.output, "validate", args)
    for title, headers, rows in result.tables:
        console.table(headers, rows, title=f"\n{title}")
    _print_files(console, result.files, args.output)
    return 0


@_writes("export")
def _cmd_export(args, console: Console, out) -> int:
    from . import workflow

    loaded = _load_inputs(args, console)
    _print_failures(console, loaded.failures)
    if not loaded.grains:
        raise InputError(f"none of the {len(loaded.failures)} input(s) could be read; nothing "
                         "to export")
    files, reduction = workflow.export_meshes(loaded.grains, output=args.output,
                                              fmt=args.format,
                                              max_vertices=args.max_vertices, convex=args.convex,
                                              progress=console.progress("exporting"))
    _write_config(args.output, "export", args)
    if reduction is not None:
        console.table(*reduction, title="\nVolume and shape change of the exported polyhedra")
    _print_files(console, files, args.output)
    return 1 if loaded.failures else 0


def _parse_floats(text, option: str):
    if text is None:
        return None
    if isinstance(text, (list, tuple)):
        values = text
    else:
        values = [v for v in str(text).split(",") if v.strip()]
    try:
        return tuple(float(v) for v in values)
    except ValueError as exc:
        raise _UsageError(f"{option} must be comma-separated numbers, got {text!r}") from exc


@_writes("sieve")
def _cmd_sieve(args, console: Console, out) -> int:
    from .specimen import sieve_analysis, write_sieve_analysis

    result = sieve_analysis(args.folder, sieves_mm=_parse_floats(args.sieves, "--sieves"),
                            unit=args.unit, strict=args.strict,
                            progress=console.progress("sieve sizes"))
    for text in result.warnings:
        console.warn(text)
    _print_failures(console, result.failures)
    files = write_sieve_analysis(result, args.output, figure_format=args.figure_format,
                                 transactional=False)
    sizes = result.sieve_size_mm
    console.info(f"{len(sizes)} grains ({result.kind}); sieve size {sizes.min():.4g} to "
                 f"{sizes.max():.4g} mm, median {np.median(sizes):.4g} mm")
    console.table(("sieve mm", "passing %"),
                  [(float(s), float(p)) for s, p in zip(result.sieves_mm, result.passing,
                                                        strict=True)],
                  title="\nGrading by mass")
    _print_files(console, files, args.output)
    return 1 if result.failures else 0


@_writes("specimen")
def _cmd_specimen(args, console: Console, out) -> int:
    from .specimen import specimen

    if not args.grading:
        raise _UsageError("grainshape specimen: the option --grading is required")
    if args.density is None:
        raise _UsageError("grainshape specimen: the option --density is required (kg/m^3)")
    if (args.mass is None) == (args.count is None):
        raise _UsageError("grainshape specimen: give --mass KG or --count N (one of them)")
    clump = {k: v for k, v in (("n_spheres", args.clump_spheres),
                               ("target_error", args.clump_error)) if v is not None}
    run = specimen(args.model, args.grading, output=args.output, density=args.density,
                   mass=args.mass, count=args.count, fmt=args.format, seed=args.seed,
                   options=_run_generator_options(args, console),
                   max_vertices=args.max_vertices,
                   clump_options=clump, figure_format=args.figure_format,
                   shapes=args.shapes, progress=console.progress, transactional=False)
    _write_config(args.output, "specimen", args)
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
    _print_files(console, run.files, args.output)
    return 0


def _cmd_report(args, console: Console) -> int:
    from . import workflow

    path = workflow.report(args.folder, output=args.output, generated=args.generated,
                           figure_format=args.figure_format, angularity=args.angularity,
                           dem=args.dem, seed=args.seed, progress=console.progress("figures"))
    console.info(f"report: {path}")
    return 0


@_writes("demo", default="grainshape-demo")
def _cmd_demo(args, console: Console, out) -> int:
    import time

    from . import workflow

    start = time.perf_counter()
    output = Path(args.output)
    result = workflow.demo(output, directions=args.directions,
                           path=args.path, centered=not args.uncentered,
                           count=args.count, seed=args.seed,
                           fmt=args.format, max_vertices=args.max_vertices,
                           options=_generator_options(args),
                           sizes=_parse_sizes(args.sizes), jobs=args.jobs,
                           scheduler=args.scheduler,
                           figure_format=args.figure_format, angularity=args.angularity,
                           dem=args.dem, progress=console.progress)
    _write_config(output, "demo", args)
    _print_dataset_summary(console, result.analysis.dataset, 0)
    _print_model_summary(console, result.analysis)
    for title, headers, rows in result.tables:
        console.table(headers, rows, title=f"\n{title}")
    console.info(f"\ndone in {time.perf_counter() - start:.1f} s")
    _print_files(console, result.files, output)
    console.info(f"\nopen the report: {result.report}")
    return 0


_COMMANDS = {
    "analyze": _cmd_analyze,
    "generate": _cmd_generate,
    "validate": _cmd_validate,
    "export": _cmd_export,
    "report": _cmd_report,
    "sieve": _cmd_sieve,
    "specimen": _cmd_specimen,
    "demo": _cmd_demo,
}


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
