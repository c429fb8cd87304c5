"""The argument parser of every subcommand; option defaults from :mod:`grainshape._defaults`."""

from __future__ import annotations

import argparse
import textwrap

from .. import _defaults as _D
from .._version import __version__

__all__ = ["build_parser", "UsageError", "ANGULARITY_SUBSET"]


class UsageError(Exception):
    pass


class _Parser(argparse.ArgumentParser):
    """ArgumentParser that raises instead of exiting, so main() controls the exit code."""

    def error(self, message):  # noqa: D102 - argparse API
        raise UsageError(f"{self.prog}: {message}")


_FORMATTER = argparse.RawDescriptionHelpFormatter


def _examples(text: str) -> str:
    return "examples:\n" + textwrap.indent(textwrap.dedent(text).strip(), "  ")


def _command(sub, name: str, *, help: str, examples: str,
             description: str | None = None) -> argparse.ArgumentParser:
    """The parser of the subcommand ``name``: its one-line ``help``, ``description`` and the
    ``examples`` shown after the options."""
    return sub.add_parser(name, formatter_class=_FORMATTER, help=help, description=description,
                          epilog=_examples(examples))


def _add_output(p: argparse.ArgumentParser, metavar: str = "DIR",
                help: str = "output folder (required)") -> None:
    p.add_argument("-o", "--output", metavar=metavar, help=help)


def _add_model_argument(p: argparse.ArgumentParser) -> None:
    p.add_argument("model", metavar="MODEL", help="model.npz, generator.npz, or a folder holding one")


def _add_figure_format(p: argparse.ArgumentParser, value: str, help: str) -> None:
    _opt(p, p, "--figure-format", choices=("png", "svg", "pdf"), value=value, help=help)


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
         help="descriptor calibration, e.g. 'convexity,sphericity' (the default preset "
              "calibrates all seven validated descriptors jointly): keep candidates with the "
              "probability that brings these descriptors to the analysed grains' (the exact "
              "descriptors of the scans in the analysis folder; docs/generator.md; a convex "
              "hull per candidate, 4 to 20 candidates per grain); 'none': no calibration (the "
              "fastest stream, e.g. for 10^6 grains)")
    _add_preset_option(p, g, d["preset"])


def _add_preset_option(p: argparse.ArgumentParser, g, value: str, what: str = "") -> None:
    rec, cal = _D.RECOMMENDED_OPTIONS, _D.CALIBRATED_OPTIONS
    _opt(p, g, "--preset", choices=tuple(_D.PRESETS), value=value,
         help=what + f"'calibrated': --normalize {cal['normalize']} --transform "
              f"{cal['transform']} --calibrate {','.join(cal['calibrate'])} with all modes "
              "(every validated descriptor calibrated jointly), the generator that validated "
              "best against "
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


#: Each subcommand's one-line help, description and examples, in the order of
#: ``grainshape --help``; its options are added by ``_<name>_arguments``.
_TEXTS = {
    "analyze": dict(
        help="scans -> measured, aligned grains -> radial dataset -> shape model",
        description="Read grains (meshes or point clouds), measure them exactly, align them on their "
                    "principal axes, sample their radial function, fit the POD shape model and test "
                    "its reconstructions.",
        examples="""
            grainshape analyze scans/ --output study
            grainshape analyze 'scans/**/*.ply' --output study --scale 0.1 --unit cm --directions 2000
            grainshape analyze --embedded --output study       # the embedded 132 stones
        """,
    ),
    "generate": dict(
        help="shape model -> N virtual grains in a chosen format",
        description="Fit the statistical model of the POD coefficients (empirical marginals and a "
                    "copula) and sample virtual grains. MODEL is a model.npz or generator.npz file "
                    "(or an analysis folder that holds one).",
        examples="""
            grainshape generate study/model.npz --count 1000 --seed 7 --output gen --format stl
            grainshape generate study --count 300 --format yade --max-vertices 64 --output dem
            grainshape generate study --count 1000000 --format none --properties basic --calibrate none --output big
        """,
    ),
    "validate": dict(
        help="compare real grains with generated (or reconstructed) ones: KS tests",
        description="Two-sample Kolmogorov-Smirnov tests of surface, volume, mean radius, sphericity, "
                    "elongation, flatness and convexity (and angularity with --angularity). REAL "
                    "is a properties.csv or an analysis folder. With --generated, compares with "
                    "that set (a properties.csv or a folder holding one): against the real "
                    "grains' original meshes first, their radial meshes beside; without it, runs "
                    "the full validation study of the "
                    "analysis folder's model (sets of 300 to 10,000 grains, held-out check, "
                    "dependence, copula variants).",
        examples="""
            grainshape validate study --generated gen --output val
            grainshape validate study/properties.csv --generated gen/properties.csv --output val
            grainshape validate study --output val --seed 3     # full study from study/model.npz
            grainshape validate study --generated gen --output val --angularity 500
        """,
    ),
    "export": dict(
        help="grain files -> DEM formats (YADE, LMGC90), convex hulls, reduced vertex counts",
        examples="""
            grainshape export gen/*.stl --format yade --max-vertices 64 --output dem
            grainshape export scans/ --format lmgc90 --convex --output lmgc
        """,
    ),
    "sieve": dict(
        help="sieve analysis: sieve size of every grain and the grading curve by mass",
        description="Sieve size of every grain (the smallest square aperture it passes through, "
                    "docs/dem.md) and the cumulative percentage by mass passing each sieve. DIR "
                    "is a folder of grain files (e.g. from generate or specimen) or an analysis "
                    "folder. Writes OUT/grading.csv (sieve_mm,passing_percent), "
                    "OUT/sieve_sizes.csv and the semi-log figure OUT/grading.png.",
        examples="""
            grainshape sieve gen --output gen_grading
            grainshape sieve study --output study_grading --sieves 63,90,125,180,250
        """,
    ),
    "specimen": dict(
        help="a DEM specimen: grains to a grading curve by mass, of a given mass or count",
        description="Generate grains whose grading curve by mass follows FILE.csv (header "
                    "sieve_mm,passing_percent) within 1 %% at every sieve, of a total mass (or "
                    "count) and density, and write them for a DEM code with their rigid-body "
                    "data. Shapes come from the model, sizes from the grading (docs/dem.md). An "
                    "impossible curve is refused with the reason and nothing is written.",
        examples="""
            grainshape specimen study --grading ballast.csv --mass 50 --density 2700 --format yade --seed 1 --output dem
            grainshape specimen study/model.npz --grading ballast.csv --count 200 --density 2650 --format clumps --output clumps
        """,
    ),
    "mechanics": dict(
        help="a mechanical test of a specimen in a DEM engine: settle, repose or shear",
        description="Run one mechanical test of a specimen folder (from grainshape specimen) in "
                    "a real DEM engine and write mechanics.csv (test,engine,measure,value,unit,"
                    "seed), parameters.csv (every material and numerical parameter with its "
                    "reason), the end state, a figure and the engine's own input and log files "
                    "(docs/dem.md). settle: porosity and coordination of a central region after "
                    "deposition in a box; repose: angle of repose of a heap; shear: direct shear "
                    "at two normal stresses (peak and residual friction angle, dilatancy).",
        examples="""
            grainshape specimen study --grading ballast.csv --mass 40 --density 2700 --format none --output spec
            grainshape mechanics spec --test repose --engine liggghts --seed 1 --output repose
            grainshape mechanics spec --test shear --engine liggghts --output shear
            grainshape mechanics spec --test settle --engine lmgc90 --output settle --param friction=0.5
        """,
    ),
    "report": dict(
        help="figures and a self-contained HTML report of an analysis folder",
        examples="""
            grainshape report study --output study/report.html
            grainshape report study --generated gen --figure-format svg
        """,
    ),
    "demo": dict(
        help="the whole chain on the embedded 132 stones: analyze, generate, validate, report",
        examples="""
            grainshape demo --output results
            grainshape demo --output results --count 2000 --seed 5 --format yade
        """,
    ),
}

#: Subcommands that write one file (with figures beside it), not a result folder: no --overwrite.
_SINGLE_FILE = ("report",)


def _analyze_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("inputs", nargs="*", metavar="INPUT", help="files, folders or glob patterns")
    _add_scan_options(p)
    p.add_argument("--embedded", action="store_true", help="analyze the embedded 132 stones")
    _add_output(p)
    _add_analysis_options(p, _D.ANALYZE)
    p.add_argument("--angularity", action="store_true",
                   help="also measure the angularity of the original meshes (opt-in "
                        "descriptor, about 0.05 - 0.3 s a grain; kept in radial_dataset.npz "
                        "for validate / report --angularity)")


def _generate_arguments(p: argparse.ArgumentParser) -> None:
    _add_model_argument(p)
    _add_output(p)
    _add_generate_options(p, _D.GENERATE)
    _add_export_options(p, default=_D.GENERATE["fmt"])
    _opt(p, p, "--properties", choices=("all", "basic"), value=_D.GENERATE["properties"],
         help="descriptors in properties.csv: 'all' or 'basic' (volume, area, mean radius, "
              "equivalent diameter, sphericity; no convex hull per grain, far faster for "
              "10^5-10^6 grains; other columns NaN)")
    _opt(p, p, "--jobs", type=int, metavar="N", value=_D.GENERATE["jobs"], help="worker processes")
    p.add_argument("--scheduler", metavar="S", help="'dask' or 'dask:tcp://host:port'")


def _validate_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("real", metavar="REAL", help="properties.csv of the real grains, or an analysis folder")
    p.add_argument("--generated", metavar="GEN", help="properties.csv or folder of the other set")
    _add_output(p)
    _opt(p, p, "--seed", type=int, metavar="S", value=_D.VALIDATE["seed"],
         help="random seed of the study")
    _opt(p, p, "--sizes", metavar="N,N,...", value=_sizes_text(_D.VALIDATE["sizes"]),
         help="set sizes of the study")
    _add_angularity_option(p, _D.VALIDATE["angularity"],
                           "generated grains (of each set of the study)")
    _add_preset_option(p, p, _D.GENERATE["preset"],
                       "the generator of the validation study (without --generated), unless "
                       "the folder holds a generator.npz: ")


def _export_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("inputs", nargs="+", metavar="INPUT", help="files, folders or glob patterns")
    _add_output(p)
    _opt(p, p, "--scale", type=float, metavar="S", value=_D.ANALYZE["scale"],
         help="multiply coordinates by S")
    p.add_argument("--unit", metavar="U", help="length unit of the (scaled) coordinates")
    p.add_argument("--strict", action="store_true", help="stop at the first unreadable grain")
    _add_scan_options(p)
    _add_export_options(p, default=_D.EXPORT["fmt"], allow_none=False)


def _sieve_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("folder", metavar="DIR", help="folder of grain files, or an analysis folder")
    _add_output(p, "OUT")
    p.add_argument("--sieves", metavar="MM,MM,...",
                   help="sieve apertures in mm (default: a sqrt(2) series spanning the grains)")
    p.add_argument("--unit", metavar="U", help="length unit of the grain files when they do not "
                                               "say it (mm, cm, m)")
    p.add_argument("--strict", action="store_true", help="stop at the first unreadable grain")
    _add_figure_format(p, _D.SIEVE["figure_format"], "format of the grading figure")


def _specimen_arguments(p: argparse.ArgumentParser) -> None:
    _add_model_argument(p)
    _add_output(p)
    p.add_argument("--grading", metavar="FILE.csv|PRESET",
                   help="grading curve: CSV with the header sieve_mm,passing_percent (required)")
    p.add_argument("--mass", type=float, metavar="KG", help="total mass of the specimen (kg)")
    p.add_argument("--density", type=float, metavar="KG_PER_M3",
                   help="particle density in kg/m^3 (required)")
    _opt(p, p, "--source", choices=("generator", "originals"), value="generator",
         help="the grains: generated by the model's generator, or the analysed real grains "
              "themselves (drawn with replacement, randomly turned, scaled into their class)")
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
    _add_figure_format(p, _D.SPECIMEN["figure_format"], "format of the grading figure")


def _mechanics_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("specimen", metavar="SPECIMEN", help="a specimen folder (grainshape specimen)")
    _add_output(p)
    p.add_argument("--test", choices=("settle", "repose", "shear"), required=True,
                   help="the mechanical test")
    p.add_argument("--engine", choices=("lmgc90", "liggghts"), required=True,
                   help="the DEM engine (LMGC90: settle and shear; LIGGGHTS: settle, repose and "
                        "shear)")
    _opt(p, p, "--seed", type=int, metavar="S", value=0,
         help="the engine's random numbers (insertion, contact order)")
    p.add_argument("--param", action="append", default=[], metavar="NAME=VALUE",
                   help="replace one parameter's default (repeatable; the names are those of "
                        "parameters.csv)")


def _report_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("folder", metavar="DIR", help="an analysis folder (from analyze or demo)")
    p.add_argument("--generated", metavar="GEN", help="folder of generated grains to show too")
    _add_output(p, "FILE", "HTML file (default DIR/report.html)")
    _add_figure_format(p, _D.REPORT["figure_format"],
                       "format of the figure files written beside the report")
    _opt(p, p, "--seed", type=int, metavar="S", value=_D.REPORT["seed"],
         help="seed of the grains generated for figures")
    _add_angularity_option(p, _D.REPORT["angularity"], "generated grains")
    _add_preset_option(p, p, _D.GENERATE["preset"],
                       "the generator of the grains shown when neither --generated nor a "
                       "generator.npz in the folder gives one: ")
    _opt(p, p, "--dem", type=int, metavar="N", value=_D.REPORT["dem"],
         help="DEM view: convex hulls reduced to 16, 32, 64 vertices of the original meshes and "
              "of the first N generated grains, compared (needs the original meshes: the "
              "embedded stones); 0: none")
    p.add_argument("--mechanics", metavar="PATH", action="append",
                   help="add a section of mechanical test results: a mechanics.csv, its result "
                        "folder (grainshape mechanics) or a folder of such folders (the seeds "
                        "of one set as mean and s.d.); repeatable")


def _demo_arguments(p: argparse.ArgumentParser) -> None:
    _add_output(p, "DIR", "output folder (default grainshape-demo)")
    _add_analysis_options(p, _D.DEMO)
    _add_generate_options(p, _D.DEMO)
    _add_export_options(p, default=_D.DEMO["fmt"])
    _opt(p, p, "--sizes", metavar="N,N,...", value=_sizes_text(_D.VALIDATE["sizes"]),
         help="set sizes of the validation study")
    _add_figure_format(p, _D.DEMO["figure_format"], "figure file format")
    _add_angularity_option(p, _D.DEMO["angularity"],
                           "grains of each generated set (validation study and report)")
    _opt(p, p, "--dem", type=int, metavar="N", value=_D.DEMO["dem"],
         help="DEM view of the report: convex hulls reduced to 16, 32, 64 vertices of the 132 "
              "stones and of the first N generated grains; 0: none")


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
    for name, add_arguments in (
            ("analyze", _analyze_arguments), ("generate", _generate_arguments),
            ("validate", _validate_arguments), ("export", _export_arguments),
            ("sieve", _sieve_arguments), ("specimen", _specimen_arguments),
            ("mechanics", _mechanics_arguments), ("report", _report_arguments),
            ("demo", _demo_arguments)):
        p = _command(sub, name, **_TEXTS[name])
        add_arguments(p)
        _add_common(p, output_folder=name not in _SINGLE_FILE)
    return parser
