"""Hostile options, config files, gradings and presets through the command line.

Every case is refused before any work: each asserts the exit code, the message (the option as
typed, or the config file and key, or the input file, and the reason), that nothing is written
(no output, no staging folder beside it, the input folders unchanged), and that neither a
traceback, nor a Python warning, nor a library parameter name in backticks, nor the
"unexpected" form of a bug is printed. The models are three real stones on 60 directions, so
the whole file runs in seconds.
"""

from __future__ import annotations

import re
import time
import warnings
from pathlib import Path

import pytest

from grainshape.cli import main
from grainshape.datasets import write_stones

# a valid grading of two sieves (one class), the stones' own size range does not matter
GRADING = "sieve_mm,passing_percent\n10,0\n30,100\n"

#: files every case may use, written into its own folder: name -> content
FILES = {
    "g.csv": GRADING,
    "g300.csv": "sieve_mm,passing_percent\n1,0\n1e300,100\n",
    "g100.csv": "sieve_mm,passing_percent\n1,0\n1e100,100\n",
    "gtiny.csv": "sieve_mm,passing_percent\n1e-9,0\n1,100\n",
    "gnan.csv": "sieve_mm,passing_percent\nnan,0\n10,100\n",
    "gdown.csv": "sieve_mm,passing_percent\n10,0\n20,60\n30,40\n40,100\n",
    "g150.csv": "sieve_mm,passing_percent\n10,0\n30,150\n",
    "gsmall.csv": "sieve_mm,passing_percent\n0.001,0\n0.002,100\n",
    # four classes; the 3 stones' relative sizes never reach the first one (0-3 %)
    "g4.csv": "sieve_mm,passing_percent\n10,0\n14,3\n20,6\n28,9\n40,100\n",
    "gbin.csv": bytes(range(256)) * 4,
    "bin.toml": bytes(range(128, 256)) * 3,
    "heavy.toml": '[specimen]\nmass = "heavy"\n',
    "count_float.toml": "[generate]\ncount = 1e20\n",
    "count_word.toml": '[generate]\ncount = "many"\n',
    "count_bool.toml": "[generate]\ncount = true\n",
    "format_gif.toml": '[generate]\nformat = "gif"\n',
    "convex_yes.toml": '[generate]\nconvex = "yes"\n',
    "seed_negative.toml": "[generate]\nseed = -1\n",
    "max_vertices_3.toml": "[generate]\nmax-vertices = 3\n",
    "max_hole_big.toml": '[export]\nmax_hole = "big"\n',
    "max_hole_2.toml": "[export]\nmax-hole = 2.0\n",
    "density_tiny.toml": "[specimen]\ndensity = 1e-300\n",
    "sieves_huge.toml": "[sieve]\nsieves = [1.0, 1e300]\n",
    "grading_number.toml": "[specimen]\ngrading = 3\n",
    "sizes_word.toml": '[validate]\nsizes = "a,b"\n',
    "generated_number.toml": "[validate]\ngenerated = 5\n",
    "calibrate_number.toml": "[generate]\ncalibrate = 5\n",
    "sizes_list.toml": '[validate]\nsizes = ["a", 3.5]\n',
    "clump_error_0.toml": '[specimen]\nformat = "clumps"\nclump-error = 0.0\n',
    "dem_negative.toml": "[report]\ndem = -3\n",
}


@pytest.fixture(scope="module")
def models(tmp_path_factory):
    """An analysis of three stones (cm), the same model without a unit, a saved generator,
    one stone file, a folder of text files and one of broken meshes."""
    from grainshape.generate import GrainGenerator
    from grainshape.pod import ShapeModel

    root = tmp_path_factory.mktemp("hostile")
    stones = root / "stones"
    stones.mkdir()
    files = [p for p in write_stones(stones) if p.suffix == ".obj"]
    for extra in files[3:]:
        extra.unlink()
    study = root / "study"
    assert main(["analyze", str(stones), "-o", str(study), "--directions", "60", "--unit", "cm",
                 "-q"]) == 0
    model = ShapeModel.load(study / "model.npz")
    nounit = root / "nounit"
    nounit.mkdir()
    model.unit_ = ""
    model.save(nounit / "model.npz")
    gen = root / "gen"
    gen.mkdir()
    GrainGenerator().fit(ShapeModel.load(study / "model.npz")).save(gen / "generator.npz")
    texts = root / "texts"
    texts.mkdir()
    (texts / "notes.txt").write_text("some notes\n")
    (texts / "table.csv").write_text("a,b\n1,2\n")
    broken = root / "broken"
    broken.mkdir()
    (broken / "junk.stl").write_text("these are not triangles\n")
    (broken / "empty.obj").write_bytes(b"")
    return {"study": study, "nounit": nounit, "gen": gen / "generator.npz",
            "stone": files[0], "texts": texts, "broken": broken}


SPEC = ["specimen", "{study}", "--grading", "{tmp}/g.csv", "--density", "2700", "--preset",
        "paper"]
SIEVE = ["sieve", "{study}"]
GEN = ["generate", "{study}", "--count", "3", "--format", "none", "--preset", "paper"]
EXPORT = ["export", "{stone}", "--format", "yade"]
VAL = ["validate", "{study}", "--sizes", "300"]
REPORT = ["report", "{study}"]

#: name -> (argv, exit code, regex of the message)
CASES = {
    # ---- specimen: numbers
    "specimen_mass_1e300": ([*SPEC, "--mass", "1e300"], 2,
                            r"--mass must be a finite number > 0 and <= 1e\+06 kg .*, got 1e\+300"),
    "specimen_mass_zero": ([*SPEC, "--mass", "0"], 2, r"--mass must be a finite number > 0"),
    "specimen_mass_negative": ([*SPEC, "--mass=-3"], 2, r"--mass must be .*, got -3"),
    "specimen_mass_nan": ([*SPEC, "--mass", "nan"], 2, r"--mass must be a finite number.*got nan"),
    "specimen_mass_inf": ([*SPEC, "--mass", "inf"], 2, r"--mass must be a finite number.*got inf"),
    "specimen_density_1e-300": ([*SPEC[:4], "--density", "1e-300", "--mass", "3"], 2,
                                r"--density must be a finite number >= 1 and <= 100000 kg/m\^3"),
    "specimen_density_zero": ([*SPEC[:4], "--density", "0", "--mass", "3"], 2,
                              r"--density must be .*got 0"),
    "specimen_density_nan": ([*SPEC[:4], "--density", "nan", "--mass", "3"], 2,
                             r"--density must be a finite number"),
    "specimen_density_1e300": ([*SPEC[:4], "--density", "1e300", "--mass", "3"], 2,
                               r"--density must be .*got 1e\+300"),
    "specimen_count_1e20": ([*SPEC, "--count", str(10 ** 20)], 2,
                            r"--count must be an integer >= 1 and <= 200000 \(a specimen has at "
                            r"most 200000 grains\), got 100000000000000000000"),
    "specimen_count_zero": ([*SPEC, "--count", "0"], 2, r"--count must be an integer >= 1"),
    "specimen_count_float": ([*SPEC, "--count", "1e20"], 2,
                             r"argument --count: invalid int value: '1e20'"),
    "specimen_seed_negative": ([*SPEC, "--count", "5", "--seed=-1"], 2,
                               r"--seed must be an integer >= 0"),
    "specimen_mass_and_count": ([*SPEC, "--count", "5", "--mass", "3"], 2,
                                r"give --mass KG or --count N \(one of them\)"),
    "specimen_no_density": ([*SPEC[:4], "--mass", "3"], 2, r"the option --density is required"),
    "specimen_too_many_grains": ([*SPEC[:2], "--grading", "{tmp}/gsmall.csv", *SPEC[4:],
                                  "--mass", "1000"], 2,
                                 r"1000 kg of this grading is about .* grains at 2700 kg/m\^3, more "
                                 r"than the 200000 this command makes at once"),
    # ---- specimen: vertices and clumps
    "specimen_max_vertices_3": ([*SPEC, "--count", "5", "--max-vertices", "3"], 2,
                                r"--max-vertices must be an integer >= 4"),
    "specimen_max_vertices_1e9": ([*SPEC, "--count", "5", "--max-vertices", str(10 ** 9)], 2,
                                  r"--max-vertices must be an integer .*<= 100000"),
    "specimen_clumps_max_vertices": ([*SPEC, "--count", "5", "--format", "clumps",
                                      "--max-vertices", "8"], 2,
                                     r"--max-vertices does not apply to --format clumps: clumps "
                                     r"are spheres"),
    "specimen_none_max_vertices": ([*SPEC, "--count", "5", "--format", "none",
                                    "--max-vertices", "8"], 2,
                                   r"--max-vertices does not apply to --format none"),
    "specimen_clumps_max_vertices_3": ([*SPEC, "--count", "5", "--format", "clumps",
                                        "--max-vertices", "3"], 2,
                                       r"--max-vertices must be an integer >= 4"),
    "specimen_clump_error_0": ([*SPEC, "--count", "5", "--format", "clumps", "--clump-error",
                                "0"], 2, r"--clump-error must be a finite number > 0 and < 1"),
    "specimen_clump_error_1": ([*SPEC, "--count", "5", "--format", "clumps", "--clump-error",
                                "1"], 2, r"--clump-error must be .*got 1"),
    "specimen_clump_error_nan": ([*SPEC, "--count", "5", "--format", "clumps", "--clump-error",
                                  "nan"], 2, r"--clump-error must be a finite number"),
    "specimen_clump_spheres_0": ([*SPEC, "--count", "5", "--format", "clumps",
                                  "--clump-spheres", "0"], 2,
                                 r"--clump-spheres must be an integer >= 1"),
    "specimen_clump_spheres_with_stl": ([*SPEC, "--count", "5", "--format", "stl",
                                         "--clump-spheres", "4"], 2,
                                        r"--clump-spheres applies to --format clumps only, not "
                                        r"--format stl"),
    "specimen_clump_error_with_yade": ([*SPEC, "--count", "5", "--format", "yade",
                                        "--clump-error", "0.1"], 2,
                                       r"--clump-error applies to --format clumps only"),
    # ---- specimen: grading files
    "grading_sieve_1e300": ([*SPEC[:2], "--grading", "{tmp}/g300.csv", *SPEC[4:], "--mass", "3"],
                            2, r"g300\.csv: the sieve 1e\+300 mm is outside the apertures of "
                               r"grains, 0\.001 to 10000 mm"),
    "grading_sieve_1e100": ([*SPEC[:2], "--grading", "{tmp}/g100.csv", *SPEC[4:], "--mass", "3"],
                            2, r"g100\.csv: the sieve 1e\+100 mm is outside"),
    "grading_sieve_1e-9": ([*SPEC[:2], "--grading", "{tmp}/gtiny.csv", *SPEC[4:], "--count",
                            "5"], 2, r"gtiny\.csv: the sieve 1e-09 mm is outside"),
    "grading_sieve_nan": ([*SPEC[:2], "--grading", "{tmp}/gnan.csv", *SPEC[4:], "--count", "5"],
                          2, r"gnan\.csv: sieve sizes and percentages must be finite"),
    "grading_not_monotone": ([*SPEC[:2], "--grading", "{tmp}/gdown.csv", *SPEC[4:], "--count",
                              "5"], 2, r"gdown\.csv: the curve is not monotone"),
    "grading_150_percent": ([*SPEC[:2], "--grading", "{tmp}/g150.csv", *SPEC[4:], "--count",
                             "5"], 2, r"g150\.csv: passing percentages must be between 0 and 100"),
    "grading_binary": ([*SPEC[:2], "--grading", "{tmp}/gbin.csv", *SPEC[4:], "--count", "5"], 1,
                       r"gbin\.csv: cannot be read as a text CSV file"),
    "grading_missing": ([*SPEC[:2], "--grading", "{tmp}/none.csv", *SPEC[4:], "--count", "5"], 1,
                        r"none\.csv: no such grading file"),
    # ---- specimen: models and presets
    "specimen_model_without_unit": (["specimen", "{nounit}", "--grading", "{tmp}/g.csv",
                                     "--density", "2700", "--count", "5", "--preset", "paper"],
                                    2, r"the length unit of the model .*nounit is '', .*it was "
                                       r"analysed without a unit; analyse the scans again with "
                                       r"theirs \(grainshape analyze \.\.\. --unit mm\)"),
    "specimen_conditional_unreachable": ([*SPEC[:2], "--grading", "{tmp}/g4.csv", *SPEC[4:],
                                          "--count", "8"], 2,
                                         r"the class 10-14 mm holds the mass quantiles 0-3 %, "
                                         r"which the relative sizes of the model's 3 grains .* "
                                         r"never reach.* use --shapes independent"),
    "specimen_preset_auto_3_grains": ([*SPEC[:6], "--preset", "auto", "--count", "5"], 2,
                                      r"--preset auto .*it needs 6 analysed grains, got 3"),
    "specimen_saved_generator_preset": (["specimen", "{gen}", "--grading", "{tmp}/g.csv",
                                         "--density", "2700", "--count", "5", "--preset",
                                         "paper"], 2,
                                        r"generator\.npz is a saved generator, its settings are "
                                        r"fixed: --preset paper does not apply"),
    "specimen_config_mass_word": ([*SPEC, "--config", "{tmp}/heavy.toml"], 2,
                                  r"heavy\.toml: \[specimen\] mass = 'heavy': must be a number "
                                  r"\(the value of --mass\)"),
    "specimen_config_density_tiny": ([*SPEC[:4], "--mass", "3", "--config",
                                      "{tmp}/density_tiny.toml"], 2,
                                     r"density_tiny\.toml: \[specimen\] density must be a finite "
                                     r"number >= 1"),
    "specimen_config_grading_number": ([*SPEC[:2], "--density", "2700", "--count", "5",
                                        "--config", "{tmp}/grading_number.toml"], 2,
                                       r"grading_number\.toml: \[specimen\] grading = 3: must be "
                                       r"a string"),
    "specimen_config_clump_error_0": ([*SPEC, "--count", "5", "--config",
                                       "{tmp}/clump_error_0.toml"], 2,
                                      r"clump_error_0\.toml: \[specimen\] clump-error must be a "
                                      r"finite number > 0 and < 1"),
    "specimen_config_binary": ([*SPEC, "--count", "5", "--config", "{tmp}/bin.toml"], 1,
                               r"bin\.toml: is not a text \(UTF-8\) TOML file"),
    # ---- sieve
    "sieve_nan": ([*SIEVE, "--sieves", "nan"], 2, r"--sieves must be a finite number.*got nan"),
    "sieve_1e300": ([*SIEVE, "--sieves", "1,1e300"], 2,
                    r"--sieves must be a finite number >= 0\.001 and <= 10000 mm.*got 1e\+300"),
    "sieve_1e100": ([*SIEVE, "--sieves", "1e100"], 2, r"--sieves must be .*got 1e\+100"),
    "sieve_inf": ([*SIEVE, "--sieves", "10,inf"], 2, r"--sieves must be a finite number.*got inf"),
    "sieve_negative": ([*SIEVE, "--sieves=-1,10"], 2, r"--sieves must be .*got -1"),
    "sieve_zero": ([*SIEVE, "--sieves", "0,10"], 2, r"--sieves must be .*got 0"),
    "sieve_words": ([*SIEVE, "--sieves", "a,b"], 2, r"--sieves must be a finite number .*got 'a'"),
    "sieve_config_huge": ([*SIEVE, "--config", "{tmp}/sieves_huge.toml"], 2,
                          r"sieves_huge\.toml: \[sieve\] sieves must be .*got 1e\+300"),
    "sieve_text_files": (["sieve", "{texts}"], 1,
                         r"texts: holds no readable grain file .*; tried: .*notes\.txt: "
                         r"contains no point.*table\.csv: contains no point"),
    "sieve_broken_meshes": (["sieve", "{broken}"], 1,
                            r"broken: holds no readable grain file .*; tried: .*empty\.obj: is "
                            r"empty.*junk\.stl: is a text file but not an ASCII STL file"),
    "sieve_missing_folder": (["sieve", "{tmp}/nothing"], 1, r"nothing"),
    # ---- generate
    "generate_saved_generator_preset": (["generate", "{gen}", "--count", "3", "--preset",
                                         "paper"], 2,
                                        r"is a saved generator, its settings are fixed: --preset "
                                        r"paper does not apply"),
    "generate_saved_generator_calibrate": (["generate", "{gen}", "--count", "3", "--calibrate",
                                            "none"], 2,
                                           r"is a saved generator, its settings are fixed: "
                                           r"--calibrate none does not apply"),
    "generate_saved_generator_copula": (["generate", "{gen}", "--count", "3", "--copula",
                                         "independent"], 2,
                                        r"--copula independent does not apply"),
    "generate_preset_auto_3_grains": ([*GEN[:-1], "auto"], 2,
                                      r"--preset auto scores candidates .*it needs 6 analysed "
                                      r"grains, got 3; name another preset"),
    "generate_seed_negative": ([*GEN, "--seed=-1"], 2, r"--seed must be an integer >= 0"),
    "generate_seed_huge": ([*GEN, "--seed", str(2 ** 70)], 2, r"--seed must be an integer .*<="),
    "generate_max_vertices_1e9": ([*GEN[:5], "stl", "--max-vertices", str(10 ** 9)], 2,
                                  r"--max-vertices must be an integer"),
    "generate_none_max_vertices": ([*GEN, "--max-vertices", "8"], 2,
                                   r"--max-vertices does not apply to --format none: no grain "
                                   r"file is written"),
    "generate_none_convex": ([*GEN, "--convex"], 2, r"--convex does not apply to --format none"),
    "generate_energy_zero": ([*GEN, "--energy", "0"], 2, r"--energy must be a finite number > 0"),
    "generate_energy_nan": ([*GEN, "--energy", "nan"], 2, r"--energy must be a finite number"),
    "generate_jobs_million": ([*GEN, "--jobs", "1000000"], 2,
                              r"--jobs must be an integer >= 1 and <= 4096"),
    "generate_modes_zero": ([*GEN, "--modes", "0"], 2, r"--modes must be an integer >= 1"),
    "generate_config_count_float": ([*GEN[:2], "--config", "{tmp}/count_float.toml"], 2,
                                    r"count_float\.toml: \[generate\] count = 1e\+20: must be an "
                                    r"integer \(the value of --count\)"),
    "generate_config_count_word": ([*GEN[:2], "--config", "{tmp}/count_word.toml"], 2,
                                   r"\[generate\] count = 'many': must be an integer"),
    "generate_config_count_bool": ([*GEN[:2], "--config", "{tmp}/count_bool.toml"], 2,
                                   r"\[generate\] count = True: must be an integer"),
    "generate_config_format_gif": ([*GEN[:4], "--config", "{tmp}/format_gif.toml"], 2,
                                   r"\[generate\] format = 'gif': must be one of 'stl'"),
    "generate_config_convex_yes": ([*GEN, "--config", "{tmp}/convex_yes.toml"], 2,
                                   r"\[generate\] convex = 'yes': must be true or false"),
    "generate_config_seed_negative": ([*GEN, "--config", "{tmp}/seed_negative.toml"], 2,
                                      r"seed_negative\.toml: \[generate\] seed must be an integer "
                                      r">= 0"),
    "generate_config_max_vertices_3": ([*GEN[:5], "stl", "--config",
                                        "{tmp}/max_vertices_3.toml"], 2,
                                       r"\[generate\] max-vertices must be an integer >= 4"),
    "generate_config_calibrate_number": ([*GEN, "--config", "{tmp}/calibrate_number.toml"], 2,
                                         r"\[generate\] calibrate = 5: must be a string or a "
                                         r"list \(the value of --calibrate\)"),
    "generate_config_binary": ([*GEN, "--config", "{tmp}/bin.toml"], 1,
                               r"bin\.toml: is not a text \(UTF-8\) TOML file: byte 0"),
    # ---- export
    "export_max_hole_negative": ([*EXPORT, "--max-hole=-1"], 2,
                                 r"--max-hole must be a finite number >= 0 and <= 1 \(a share "
                                 r"of the surface\), got -1"),
    "export_max_hole_nan": ([*EXPORT, "--max-hole", "nan"], 2, r"--max-hole must be .*got nan"),
    "export_max_hole_2": ([*EXPORT, "--max-hole", "2"], 2, r"--max-hole must be .*got 2"),
    "export_scale_zero": ([*EXPORT, "--scale", "0"], 2, r"--scale must be a finite number > 0"),
    "export_scale_1e300": ([*EXPORT, "--scale", "1e300"], 2, r"--scale must be .*<= 1e\+09"),
    "export_max_vertices_3": ([*EXPORT, "--max-vertices", "3"], 2,
                              r"--max-vertices must be an integer >= 4"),
    "export_config_max_hole_word": ([*EXPORT, "--config", "{tmp}/max_hole_big.toml"], 2,
                                    r"\[export\] max_hole = 'big': must be a number \(the value "
                                    r"of --max-hole\)"),
    "export_config_max_hole_2": ([*EXPORT, "--config", "{tmp}/max_hole_2.toml"], 2,
                                 r"max_hole_2\.toml: \[export\] max-hole must be a finite number "
                                 r">= 0 and <= 1"),
    # ---- validate
    "validate_preset_auto_3_grains": (["validate", "{study}", "--preset", "auto"], 2,
                                      r"--preset auto .*it needs 6 analysed grains, got 3"),
    "validate_seed_negative": ([*VAL, "--seed=-1"], 2, r"--seed must be an integer >= 0"),
    "validate_angularity_negative": ([*VAL, "--angularity=-1"], 2,
                                     r"--angularity must be an integer >= 0"),
    "validate_config_sizes_word": (["validate", "{study}", "--config", "{tmp}/sizes_word.toml"],
                                   2, r"--sizes must be comma-separated integers"),
    "validate_config_sizes_list": (["validate", "{study}", "--config", "{tmp}/sizes_list.toml"],
                                   2, r"--sizes must be integers, got \['a', 3\.5\]"),
    "validate_config_generated_number": (["validate", "{study}", "--config",
                                          "{tmp}/generated_number.toml"], 2,
                                         r"\[validate\] generated = 5: must be a string \(the "
                                         r"value of --generated\)"),
    # ---- analyze and demo
    "analyze_max_hole_5": (["analyze", "{stone}", "--max-hole", "5"], 2,
                           r"--max-hole must be .*got 5"),
    "analyze_config_binary": (["analyze", "{stone}", "--config", "{tmp}/bin.toml"], 1,
                              r"bin\.toml: is not a text \(UTF-8\) TOML file"),
    "demo_count_zero": (["demo", "--count", "0"], 2, r"--count must be an integer >= 1"),
    "demo_none_max_vertices": (["demo", "--max-vertices", "8"], 2,
                               r"--max-vertices does not apply to --format none"),
    "demo_max_vertices_3": (["demo", "--max-vertices", "3"], 2,
                            r"--max-vertices must be an integer >= 4"),
}

#: report writes beside the analysis (-o names its HTML file): name -> (argv, code, regex)
REPORT_CASES = {
    "report_dem_negative": ([*REPORT, "--dem=-1"], 2, r"--dem must be an integer >= 0"),
    "report_angularity_negative": ([*REPORT, "--angularity=-5"], 2,
                                   r"--angularity must be an integer >= 0"),
    "report_seed_negative": ([*REPORT, "--seed=-1"], 2, r"--seed must be an integer >= 0"),
    "report_preset_auto_3_grains": ([*REPORT, "--preset", "auto"], 2,
                                    r"--preset auto .*it needs 6 analysed grains, got 3"),
    "report_config_dem_negative": ([*REPORT, "--config", "{tmp}/dem_negative.toml"], 2,
                                   r"dem_negative\.toml: \[report\] dem must be an integer >= 0"),
}


def _write_files(folder: Path) -> None:
    for name, content in FILES.items():
        path = folder / name
        if isinstance(content, bytes):
            path.write_bytes(content)
        else:
            path.write_text(content)


def _tree(folder: Path) -> dict:
    return {str(p.relative_to(folder)): p.stat().st_mtime_ns
            for p in folder.rglob("*")} if folder.exists() else {}


def _run(argv, models, tmp_path, capsys):
    """Run ``argv`` (placeholders filled) -> (exit code, stderr, seconds); asserts on what any
    refusal must not print."""
    names = {k: str(v) for k, v in models.items()}
    argv = [a.format(tmp=tmp_path, **names) for a in argv]
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        start = time.perf_counter()
        code = main(argv)
        elapsed = time.perf_counter() - start
    captured = capsys.readouterr()
    err = captured.err
    assert "Traceback" not in err and "unexpected" not in err, err
    assert "Warning" not in err and "warning:" not in err, err
    shown = [w for w in caught if not issubclass(w.category, (DeprecationWarning,
                                                              PendingDeprecationWarning))
             or "grainshape" in str(w.filename)]
    assert not shown, [str(w.message) for w in shown]
    assert "`" not in err, f"a library parameter name leaked: {err}"
    return code, err, elapsed


@pytest.mark.parametrize("name", CASES)
def test_hostile_option_is_refused_before_any_work(name, models, tmp_path, capsys):
    argv, expected, message = CASES[name]
    _write_files(tmp_path)
    out = tmp_path / "out"
    inputs = {k: _tree(v) for k, v in models.items() if isinstance(v, Path) and v.is_dir()}
    code, err, elapsed = _run([*argv, "-o", str(out), "-q"], models, tmp_path, capsys)
    assert code == expected and re.search(message, err), err
    assert len(err.strip().splitlines()) <= 2, err        # one line (and the usage hint)
    assert elapsed < 10, f"{elapsed:.1f} s before refusing"  # at once, not after a draw
    assert not out.exists(), "an output was written"
    assert not [p.name for p in tmp_path.iterdir() if ".grainshape" in p.name]
    assert {k: _tree(v) for k, v in models.items()
            if isinstance(v, Path) and v.is_dir()} == inputs


@pytest.mark.parametrize("name", REPORT_CASES)
def test_hostile_report_option_is_refused_and_writes_nothing(name, models, tmp_path, capsys):
    argv, expected, message = REPORT_CASES[name]
    _write_files(tmp_path)
    before = _tree(models["study"])
    html = tmp_path / "report.html"
    code, err, elapsed = _run([*argv, "-o", str(html), "-q"], models, tmp_path, capsys)
    assert code == expected and re.search(message, err), err
    assert elapsed < 10 and not html.exists()
    assert _tree(models["study"]) == before


def test_yade_header_says_the_hull_and_reduction_done(models, tmp_path, capsys):
    out = tmp_path / "dem"
    code, err, _ = _run(["export", "{stone}", "--format", "yade", "--max-vertices", "8", "-o",
                         str(out), "-q"], models, tmp_path, capsys)
    assert code == 0, err
    lines = (out / "grains_yade.txt").read_text().splitlines()
    assert [ln for ln in lines if ln.startswith("# convex")] == ["# convex: True, max_vertices: 8"]
    # and the grain written has at most 8 vertices (the header says what the file holds)
    block = next(ln for ln in lines if ln and not ln.startswith("#")).split()
    assert 4 <= int(block[1]) <= 8


def test_lmgc90_index_says_the_hull_and_reduction_done(models, tmp_path, capsys):
    import json

    out = tmp_path / "dem"
    code, err, _ = _run(["export", "{stone}", "--format", "lmgc90", "--max-vertices", "8", "-o",
                         str(out), "-q"], models, tmp_path, capsys)
    assert code == 0, err
    index = json.loads((out / "lmgc90" / "index.json").read_text())
    assert index["convex"] is True and index["max_vertices"] == 8
    assert all(4 <= g["n_vertices"] <= 8 for g in index["grains"])


def test_every_case_names_what_it_refuses():
    # the cases cover every command of the issue, and at least 60 of them
    commands = {argv[0] for argv, _, _ in CASES.values()} | {"report"}
    assert {"specimen", "sieve", "generate", "export", "validate", "report"} <= commands
    assert len(CASES) + len(REPORT_CASES) >= 60
    assert sum("--config" in argv for argv, _, _ in
               [*CASES.values(), *REPORT_CASES.values()]) >= 15


def test_the_library_refuses_the_same_requests_by_parameter(models, tmp_path):
    from grainshape.commands import sieve_analysis, specimen
    from grainshape.errors import ParameterError
    from grainshape.generate import GrainGenerator
    from grainshape.pod import ShapeModel
    from grainshape.specimen import draw_specimen, grading_of

    for sieves in ([1.0, 1e300], [1e-9, 1.0]):
        with pytest.raises(ParameterError, match=r"apertures from 0\.001 to 10000 mm") as info:
            sieve_analysis(models["study"], sieves_mm=sieves)
        assert info.value.parameter == "sieves_mm"
    generator = GrainGenerator().fit(ShapeModel.load(models["study"] / "model.npz"))
    grading = grading_of(((10.0, 30.0), (0.0, 100.0)))
    with pytest.raises(ParameterError, match=r"`count` must be at most 200000"):
        draw_specimen(generator, grading, density=2700, count=10 ** 20)
    with pytest.raises(ParameterError, match=r"more than the 200000 this command makes"):
        draw_specimen(generator, grading_of(((0.001, 0.002), (0.0, 100.0))), density=2700,
                      mass=1000.0)
    with pytest.raises(ParameterError, match=r"`max_vertices` does not apply") as info:
        specimen(models["study"], tmp_path / "none.csv", output=tmp_path / "out",
                 density=2700, count=5, fmt="clumps", max_vertices=8)
    assert info.value.parameter == "max_vertices" and not (tmp_path / "out").exists()
