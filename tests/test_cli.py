"""The command line, end to end, on a few real stones: exit codes, files, messages, config."""

from __future__ import annotations

import csv
import tomllib

import numpy as np
import pytest

from grainshape.cli import build_parser, format_table, main
from grainshape.datasets import write_stones
from grainshape.errors import ParameterError

COMMANDS = ("analyze", "generate", "validate", "export", "report", "demo")
PROPERTY_HEADER = ["name", "volume", "area", "mean_radius", "equivalent_diameter", "elongation",
                   "flatness", "sphericity", "convexity", "non_star_fraction"]


def _csv(path):
    with open(path, newline="") as handle:
        return list(csv.DictReader(handle))


@pytest.fixture(scope="module")
def scans(tmp_path_factory):
    """Eight real stones as OBJ files, plus one corrupt file beside them."""
    folder = tmp_path_factory.mktemp("scans")
    paths = write_stones(folder)
    for extra in paths[8:]:
        extra.unlink()
    (folder / "broken.stl").write_bytes(b"solid x\nfacet normal 0 0 1\n outer loop\n vertex 0 0")
    return folder


@pytest.fixture(scope="module")
def study(scans, tmp_path_factory):
    out = tmp_path_factory.mktemp("study")
    code = main(["analyze", str(scans), "--output", str(out), "--directions", "200", "-q"])
    assert code == 1  # one input failed, the other eight went on
    return out


@pytest.mark.parametrize("command", COMMANDS)
def test_every_subcommand_has_help_with_examples(command, capsys):
    with pytest.raises(SystemExit) as exc:
        main([command, "--help"])
    assert exc.value.code == 0
    out = capsys.readouterr().out
    assert "examples:" in out and f"grainshape {command}" in out


def test_usage_errors_exit_2(capsys):
    assert main([]) == 2
    assert main(["analyze", "x.stl"]) == 2  # --output missing
    assert "--output is required" in capsys.readouterr().err
    assert main(["generate", "m.npz", "--output", "o", "--count", "abc"]) == 2
    assert main(["frobnicate"]) == 2
    err = capsys.readouterr().err
    assert "invalid choice" in err and "Traceback" not in err


def test_analyze_writes_the_documented_files(study):
    rows = _csv(study / "properties.csv")
    assert len(rows) == 8
    assert list(rows[0].keys())[: len(PROPERTY_HEADER)] == PROPERTY_HEADER
    assert {r["name"] for r in rows} == {f"stone_{i:03d}" for i in range(8)}
    for name in ("radial_dataset.npz", "model.npz", "energy.csv", "reconstruction.csv",
                 "reconstruction_original.csv", "example_grain.npz",
                 "failures.csv", "grainshape-config.toml"):
        assert (study / name).is_file(), name
    energy = _csv(study / "energy.csv")
    assert [int(r["k"]) for r in energy] == list(range(1, len(energy) + 1))
    e = np.array([float(r["energy"]) for r in energy])
    assert np.all(np.diff(e) >= -1e-12) and e[-1] == pytest.approx(1.0)
    failures = _csv(study / "failures.csv")
    assert len(failures) == 1 and failures[0]["path"].endswith("broken.stl")
    recon = _csv(study / "reconstruction.csv")
    assert [float(r["threshold"]) for r in recon] == [0.001, 0.01, 0.05, 0.10, 0.15]
    assert not list(study.glob("*.tmp"))


def test_analyze_reports_bad_file_and_summary(scans, tmp_path, capsys):
    code = main(["analyze", str(scans), "--output", str(tmp_path), "--directions", "100"])
    captured = capsys.readouterr()
    assert code == 1
    assert "broken.stl" in captured.err and "Traceback" not in captured.err
    assert "grains read: 8" in captured.out
    for key in ("volume", "area", "mean_radius", "elongation", "flatness", "sphericity",
                "convexity"):
        assert key in captured.out


def test_analyze_strict_stops_on_the_bad_file(scans, tmp_path, capsys):
    code = main(["analyze", str(scans), "--output", str(tmp_path / "o"), "--strict"])
    err = capsys.readouterr().err
    assert code == 1
    assert err.startswith("error: ") and "broken.stl" in err and "Traceback" not in err
    assert not (tmp_path / "o" / "model.npz").exists()


def test_analyze_nothing_matched(tmp_path, capsys):
    code = main(["analyze", str(tmp_path / "none*.stl"), "--output", str(tmp_path / "o")])
    assert code == 1
    assert "none*.stl" in capsys.readouterr().err


def test_generate_is_seeded_and_writes_meshes(study, tmp_path):
    a, b, c = tmp_path / "a", tmp_path / "b", tmp_path / "c"
    for out, seed in ((a, 4), (b, 4), (c, 5)):
        assert main(["generate", str(study), "--count", "6", "--seed", str(seed),
                     "--format", "stl", "--output", str(out), "-q"]) == 0
    assert len(list(a.glob("*.stl"))) == 6
    ra, rb, rc = (_csv(p / "properties.csv") for p in (a, b, c))
    assert list(ra[0].keys())[: len(PROPERTY_HEADER)] == PROPERTY_HEADER
    assert ra == rb and ra != rc
    assert all(float(r["volume"]) > 0 for r in ra)
    assert (a / "generator.npz").is_file()
    from grainshape.io import load_grain

    grain = load_grain(sorted(a.glob("*.stl"))[0])
    assert len(grain.vertices) > 100


def test_generate_bad_parameters(study, tmp_path, capsys):
    assert main(["generate", str(study), "--count", "0", "--output", str(tmp_path / "o")]) == 2
    assert "count" in capsys.readouterr().err
    assert main(["generate", str(study), "--count", "5", "--modes", "999",
                 "--output", str(tmp_path / "o")]) == 2
    assert "--modes must be an integer between 1 and" in capsys.readouterr().err
    corrupt = tmp_path / "model.npz"
    corrupt.write_bytes(b"PK\x03\x04 not really a zip")
    assert main(["generate", str(corrupt), "--count", "5", "--output", str(tmp_path / "p")]) == 1
    err = capsys.readouterr().err
    assert str(corrupt) in err and "Traceback" not in err
    assert not (tmp_path / "p" / "properties.csv").exists()


def test_config_file_is_read_and_written(study, tmp_path):
    config = tmp_path / "study.toml"
    config.write_text('[generate]\ncount = 4\nseed = 9\nformat = "none"\n')
    out = tmp_path / "g"
    assert main(["generate", str(study), "--config", str(config), "--output", str(out), "-q"]) == 0
    assert len(_csv(out / "properties.csv")) == 4
    used = tomllib.loads((out / "grainshape-config.toml").read_text())["generate"]
    assert used["count"] == 4 and used["seed"] == 9 and used["format"] == "none"
    # the written config reruns the study exactly
    again = tmp_path / "g2"
    assert main(["generate", str(study), "--config", str(out / "grainshape-config.toml"),
                 "--output", str(again), "-q"]) == 0
    assert _csv(again / "properties.csv") == _csv(out / "properties.csv")


def test_config_records_every_effective_option(study, tmp_path, monkeypatch):
    """Defaults are recorded too, so the file reruns the study even after a default changes."""
    from grainshape import _defaults

    out = tmp_path / "g"
    assert main(["generate", str(study), "--count", "5", "--format", "none", "--output", str(out),
                 "-q"]) == 0
    text = (out / "grainshape-config.toml").read_text()
    used = tomllib.loads(text)["generate"]
    assert used == {"model": str(study), "count": 5, "seed": 0, "copula": "gaussian",
                    "marginal": "exact", "normalize": "mean_radius", "transform": "log",
                    "calibrate": ["convexity", "sphericity"], "preset": "calibrated",
                    "format": "none", "convex": False, "properties": "all", "jobs": 1}
    assert "not set (their defaults): energy, max-vertices, modes, scheduler" in text
    # the defaults change: the recorded file still gives the same grains, the bare command not
    monkeypatch.setitem(_defaults.GENERATE, "seed", 8)
    monkeypatch.setitem(_defaults.GENERATOR, "copula", "independent")
    again, changed = tmp_path / "g2", tmp_path / "g3"
    assert main(["generate", str(study), "--config", str(out / "grainshape-config.toml"),
                 "--output", str(again), "-q"]) == 0
    assert _csv(again / "properties.csv") == _csv(out / "properties.csv")
    assert main(["generate", str(study), "--count", "5", "--format", "none", "--output",
                 str(changed), "-q"]) == 0
    assert _csv(changed / "properties.csv") != _csv(out / "properties.csv")
    # the preset is resolved into the options it sets; explicit options win over it
    rec = tmp_path / "rec"
    assert main(["generate", str(study), "--count", "3", "--format", "none", "--preset",
                 "recommended", "--transform", "linear", "--output", str(rec), "-q"]) == 0
    used = tomllib.loads((rec / "grainshape-config.toml").read_text())["generate"]
    assert (used["preset"], used["normalize"], used["transform"], used["energy"]) == (
        "recommended", "mean_radius", "linear", 0.975)


def test_config_writer_escapes_what_toml_needs(tmp_path):
    from grainshape._config import read_config, write_config

    table = {"unit": "c\x01m\n\"x\"\\", "sizes": (1, 2), "scale": 0.1, "strict": True,
             "scheduler": None}
    path = write_config(tmp_path / "c.toml", {"analyze": table})
    assert read_config(path, "analyze") == {"unit": "c\x01m\n\"x\"\\", "sizes": [1, 2],
                                            "scale": 0.1, "strict": True}


def test_config_unknown_key_is_a_usage_error(study, tmp_path, capsys):
    config = tmp_path / "bad.toml"
    config.write_text("[generate]\ncolour = 3\n")
    assert main(["generate", str(study), "--config", str(config), "--output", str(tmp_path)]) == 2
    assert "colour" in capsys.readouterr().err


def test_validate_real_against_generated(study, tmp_path):
    gen = tmp_path / "gen"
    assert main(["generate", str(study), "--count", "50", "--format", "none", "--output",
                 str(gen), "-q"]) == 0
    out = tmp_path / "val"
    assert main(["validate", str(study), "--generated", str(gen), "--output", str(out), "-q"]) == 0
    rows = _csv(out / "validation.csv")
    descriptors = {r["descriptor"] for r in rows}
    assert {"area", "volume", "mean_radius"} <= descriptors
    assert all(0.0 <= float(r["pvalue"]) <= 1.0 for r in rows)
    assert (out / "validation.json").is_file()
    # the original meshes first, their radial meshes beside
    references = list(dict.fromkeys(r["reference"] for r in rows))
    assert references == ["real original meshes", "real radial meshes"]


def test_export_yade(study, scans, tmp_path):
    out = tmp_path / "dem"
    code = main(["export", *map(str, sorted(scans.glob("stone_00[0-3].obj"))), "--format", "yade",
                 "--max-vertices", "32", "--output", str(out), "-q"])
    assert code == 0
    text = (out / "grains_yade.txt").read_text()
    assert text.strip()
    assert (out / "deposit_yade.py").is_file()
    report = _csv(out / "polyhedra_report.csv")
    assert len(report) == 4
    assert all(int(r["n_vertices_after"]) <= 32 for r in report)


def test_unwritable_output_is_a_clear_error(study, tmp_path, capsys):
    blocker = tmp_path / "file"
    blocker.write_text("x")
    assert main(["generate", str(study), "--count", "3", "--output", str(blocker / "sub")]) == 1
    err = capsys.readouterr().err
    assert "file" in err and "Traceback" not in err


def test_format_table_aligns_columns():
    text = format_table(("name", "value"), [("a", 1.5), ("bb", 22.25)])
    lines = text.splitlines()
    assert lines[0].startswith("name") and len({len(line) for line in lines[2:]}) == 1


def test_parser_lists_all_commands():
    help_text = build_parser().format_help()
    for command in COMMANDS:
        assert command in help_text


def test_generate_same_grains_for_any_number_of_jobs(study, tmp_path):
    serial, pooled = tmp_path / "serial", tmp_path / "pooled"
    # 2500 grains: three chunks of the fixed chunk plan, spread over two processes
    for out, jobs in ((serial, "1"), (pooled, "2")):
        assert main(["generate", str(study), "--count", "2500", "--seed", "11", "--format",
                     "none", "--jobs", jobs, "--output", str(out), "-q"]) == 0
    a, b = _csv(serial / "properties.csv"), _csv(pooled / "properties.csv")
    assert len(a) == 2500 and a == b
    assert len({r["name"] for r in a}) == 2500


def test_analyze_point_clouds(tmp_path, capsys):
    """Raw scans without faces (x y z text) go through the star-shaped surface reconstruction."""
    from grainshape.datasets import stones

    folder = tmp_path / "clouds"
    folder.mkdir()
    rng = np.random.default_rng(3)
    kept = 0
    for mesh in stones()[:12]:
        if kept == 4:
            break
        points = mesh.vertices[rng.permutation(len(mesh.vertices))]
        np.savetxt(folder / f"{mesh.name}.xyz", points, header="x y z", comments="")
        kept += 1
    out = tmp_path / "out"
    code = main(["analyze", str(folder), "--output", str(out), "--directions", "100",
                 "--unit", "cm"])
    captured = capsys.readouterr()
    rows = _csv(out / "properties.csv")
    # every cloud either became a grain or was reported with its reason
    assert len(rows) + captured.err.count(".xyz:") == 4
    assert len(rows) >= 3 and code in (0, 1)
    exact = {m.name: m for m in stones()[:12]}
    from grainshape.geometry import mass_properties

    for r in rows:
        # the surface through the measured points loses little volume against the scanned mesh
        v_mesh = float(mass_properties(exact[r["name"]]).volume[0])
        assert float(r["volume"]) == pytest.approx(v_mesh, rel=0.05)


def test_default_preset_is_calibrated_and_paper_is_the_published_method(study, tmp_path):
    """No --preset: size/shape separation, log radii, all modes, calibrated on the scans;
    --preset paper: the method as published; --calibrate none switches the calibration off."""
    from grainshape.generate import GrainGenerator

    runs = {"default": [], "paper": ["--preset", "paper"], "uncalibrated": ["--calibrate", "none"]}
    gens = {}
    for name, extra in runs.items():
        out = tmp_path / name
        assert main(["generate", str(study), "--count", "10", "--format", "none",
                     "--output", str(out), "-q", *extra]) == 0
        gens[name] = GrainGenerator.load(out / "generator.npz")
        used = tomllib.loads((out / "grainshape-config.toml").read_text())["generate"]
        assert used["preset"] == ("paper" if name == "paper" else "calibrated")
    default, paper, uncalibrated = gens["default"], gens["paper"], gens["uncalibrated"]
    assert (default.normalize, default.transform, default.calibrate) == (
        "mean_radius", "log", ("convexity", "sphericity"))
    assert default.energy is None and default.n_modes_ == paper.n_modes_   # all modes
    assert paper.is_paper_method and paper.calibrate is None
    assert (uncalibrated.normalize, uncalibrated.transform, uncalibrated.calibrate) == (
        "mean_radius", "log", None)


def test_default_preset_on_a_saved_generator_and_on_too_few_grains(study, scans, tmp_path,
                                                                     capsys):
    """A saved generator keeps its settings: the preset's options do not apply, explicit ones
    are refused. Three grains cannot support the calibration (a 2-D density): the default preset
    generates without it and says so; an explicit --calibrate is refused."""
    from grainshape.generate import GrainGenerator

    first = tmp_path / "first"
    assert main(["generate", str(study), "--count", "5", "--preset", "paper", "--format",
                 "none", "--output", str(first), "-q"]) == 0
    again = tmp_path / "again"
    assert main(["generate", str(first / "generator.npz"), "--count", "5", "--format", "none",
                 "--output", str(again), "-q"]) == 0
    assert _csv(again / "properties.csv") == _csv(first / "properties.csv")
    code = main(["generate", str(first / "generator.npz"), "--count", "5", "--transform", "log",
                 "--format", "none", "--output", str(tmp_path / "refused"), "-q"])
    assert code == 2 and not (tmp_path / "refused").exists()
    assert "saved generator" in capsys.readouterr().err

    few = tmp_path / "few"
    (few / "scans").mkdir(parents=True)
    for path in sorted(scans.glob("*.obj"))[:3]:
        (few / "scans" / path.name).write_bytes(path.read_bytes())
    assert main(["analyze", str(few / "scans"), "--output", str(few / "A"), "--directions",
                 "100", "-q"]) == 0
    capsys.readouterr()
    assert main(["generate", str(few / "A"), "--count", "5", "--format", "none",
                 "--output", str(few / "g"), "-q"]) == 0
    err = capsys.readouterr().err
    assert "3 grains, the calibration of the preset 'calibrated' needs at least 4" in err
    gen = GrainGenerator.load(few / "g" / "generator.npz")
    assert (gen.normalize, gen.transform, gen.calibrate) == ("mean_radius", "log", None)
    # the report of the bare analysis draws the same default generator
    assert main(["report", str(few / "A"), "-q"]) == 0
    assert (few / "A" / "report.html").is_file()
    code = main(["generate", str(few / "A"), "--count", "5", "--calibrate", "convexity,sphericity",
                 "--format", "none", "--output", str(few / "explicit"), "-q"])
    assert code == 2 and not (few / "explicit").exists()
    assert "needs more than 3 reference grains" in capsys.readouterr().err


def test_generate_recommended_preset_and_explicit_options(study, tmp_path):
    from grainshape.generate import GrainGenerator

    out = tmp_path / "rec"
    assert main(["generate", str(study), "--count", "20", "--preset", "recommended",
                 "--format", "none", "--output", str(out), "-q"]) == 0
    gen = GrainGenerator.load(out / "generator.npz")
    assert (gen.normalize, gen.transform) == ("mean_radius", "log")
    assert not gen.is_paper_method
    out2 = tmp_path / "explicit"
    assert main(["generate", str(study), "--count", "20", "--preset", "recommended",
                 "--normalize", "none", "--modes", "3", "--format", "none",
                 "--output", str(out2), "-q"]) == 0
    gen2 = GrainGenerator.load(out2 / "generator.npz")
    assert gen2.normalize is None and gen2.n_modes_ == 3 and gen2.transform == "log"


def test_generate_calibrated_on_the_analysed_scans(study, tmp_path):
    from grainshape.generate import GrainGenerator
    from grainshape.radial import RadialDataset

    out = tmp_path / "calibrated"
    assert main(["generate", str(study), "--count", "30", "--calibrate", "convexity,sphericity",
                 "--format", "none", "--output", str(out), "-q"]) == 0
    gen = GrainGenerator.load(out / "generator.npz")
    assert gen.calibrate == ("convexity", "sphericity")
    # the reference is the exact descriptors of the eight scans, not their radial meshes
    props = RadialDataset.load(study / "radial_dataset.npz").properties
    np.testing.assert_allclose(gen.calibration_.reference,
                               np.column_stack([props["convexity"], props["sphericity"]]))
    rows = _csv(out / "properties.csv")
    assert len(rows) == 30
    code = main(["generate", str(study), "--count", "5", "--calibrate", "roundness",
                 "--format", "none", "--output", str(tmp_path / "bad"), "-q"])
    assert code != 0 and not (tmp_path / "bad").exists()


def test_generate_auto_preset_says_what_it_picked(study, tmp_path, capsys):
    from grainshape.generate import GrainGenerator
    from grainshape.validate import AUTO_CANDIDATES, variant_name

    out = tmp_path / "auto"
    assert main(["generate", str(study), "--count", "20", "--preset", "auto", "--seed", "3",
                 "--format", "none", "--output", str(out)]) == 0
    text = capsys.readouterr().out
    assert "picked '" in text and "held-out" in text
    picked = text.split("picked '")[1].split("'")[0]
    gen = GrainGenerator.load(out / "generator.npz")
    names = {variant_name("gaussian", "exact", c).replace("gaussian/exact", "").strip(" []")
             or "paper": c for c in AUTO_CANDIDATES}
    chosen = names[picked]
    assert (gen.normalize, gen.transform) == (chosen.get("normalize"),
                                              chosen.get("transform", "linear"))
    assert gen.energy == chosen.get("energy")
    for name in names:                      # every candidate is listed with its score
        assert name in text


def test_generate_basic_properties(study, tmp_path):
    full, basic = tmp_path / "full", tmp_path / "basic"
    for out, extra in ((full, []), (basic, ["--properties", "basic"])):
        assert main(["generate", str(study), "--count", "30", "--seed", "5", "--format", "none",
                     "--output", str(out), "-q", *extra]) == 0
    a, b = _csv(full / "properties.csv"), _csv(basic / "properties.csv")
    assert list(a[0]) == list(b[0])  # same columns
    for ra, rb in zip(a, b, strict=True):
        for key in ("volume", "area", "mean_radius", "equivalent_diameter", "sphericity"):
            assert float(rb[key]) == pytest.approx(float(ra[key]), rel=1e-12)
        assert rb["convexity"] == "nan" and float(ra["convexity"]) <= 1.0


def test_library_errors_name_parameters_the_command_line_names_options(study, tmp_path, capsys):
    """The library says `fmt`='none'; the command line says --format none."""
    from grainshape import ParameterError, commands

    with pytest.raises(ParameterError, match="use `fmt`='none'"):
        commands.generate(study, count=200_000, fmt="yade", output=tmp_path / "lib")
    assert main(["generate", str(study), "--count", "200000", "--format", "yade", "--output",
                 str(tmp_path / "g")]) == 2
    err = capsys.readouterr().err
    assert "use --format none" in err and "`fmt`" not in err
    assert main(["validate", str(study / "properties.csv"), "--output", str(tmp_path / "v")]) == 2
    err = capsys.readouterr().err
    assert "without --generated, REAL must be an analysis folder" in err


def test_validate_with_angularity_originals_first(scans, tmp_path, capsys):
    """analyze --angularity keeps the originals' angularity; validate --angularity N compares it
    (originals first, radial meshes beside) on the first N generated grains."""
    study = tmp_path / "study"
    assert main(["analyze", *map(str, sorted(scans.glob("stone_*.obj"))), "--output", str(study),
                 "--directions", "200", "--angularity", "-q"]) == 0
    gen = tmp_path / "gen"
    assert main(["generate", str(study), "--count", "40", "--format", "none", "--output",
                 str(gen), "-q"]) == 0
    capsys.readouterr()
    out = tmp_path / "val"
    assert main(["validate", str(study), "--generated", str(gen), "--output", str(out),
                 "--angularity", "12"]) == 0
    printed = capsys.readouterr().out
    first = printed.index("against the real original meshes (angularity on the first 12")
    assert first < printed.index("against the real radial meshes (angularity on the first 12")
    rows = _csv(out / "validation.csv")
    assert list(dict.fromkeys(r["reference"] for r in rows)) == ["real original meshes",
                                                                  "real radial meshes"]
    ang = [r for r in rows if r["descriptor"] == "angularity"]
    assert [r["reference"] for r in ang] == ["real original meshes", "real radial meshes"]
    assert {r["n_other"] for r in ang} == {"12"} and {r["n_real"] for r in ang} == {"8"}
    from grainshape.datasets import stones
    from grainshape.geometry import angularity

    assert float(ang[0]["real_median"]) == pytest.approx(
        float(np.median(angularity(stones()[:8]))), rel=1e-9)
    # without the originals' angularity, the option says how to get it
    assert main(["validate", str(study / "properties.csv"), "--generated", str(gen),
                 "--output", str(tmp_path / "v2"), "--angularity"]) == 0
    plain = tmp_path / "plain"
    assert main(["analyze", *map(str, sorted(scans.glob("stone_*.obj"))), "--output", str(plain),
                 "--directions", "200", "-q"]) == 0
    capsys.readouterr()
    assert main(["validate", str(plain), "--generated", str(gen), "--output",
                 str(tmp_path / "v3"), "--angularity"]) == 2
    assert "grainshape analyze --angularity" in capsys.readouterr().err


def test_what_the_library_calls_equal(study, tmp_path):
    """README, "Library": `GrainGenerator().fit(model).sample(n, rng=s)` are the grains of
    `generate --preset paper --seed s`; the bare command is the calibrated preset,
    `commands.default_generator(model, dataset)`."""
    from grainshape import commands, generate
    from grainshape.geometry import radial_properties
    from grainshape.pod import ShapeModel
    from grainshape.radial import RadialDataset

    model = ShapeModel.load(study / "model.npz")
    dataset = RadialDataset.load(study / "radial_dataset.npz")
    libraries = {
        "paper": generate.GrainGenerator().fit(model),
        "default": generate.GrainGenerator(**generate.CALIBRATED_OPTIONS).fit(
            model, reference=dataset.properties),
        "commands.default_generator": commands.default_generator(model, dataset)}
    for name, extra in (("paper", ["--preset", "paper"]), ("default", []),
                        ("commands.default_generator", [])):
        out = tmp_path / name.replace(".", "_")
        assert main(["generate", str(study), "--count", "25", "--seed", "42", "--format", "none",
                     "--output", str(out), "-q", *extra]) == 0
        grains = libraries[name].sample(25, rng=42)
        volume = radial_properties(grains.radii, model.directions_).table()["volume"]
        written = np.array([float(r["volume"]) for r in _csv(out / "properties.csv")])
        np.testing.assert_allclose(written, volume, rtol=1e-12, err_msg=name)
    paper = np.array([float(r["volume"]) for r in _csv(tmp_path / "paper" / "properties.csv")])
    assert not np.allclose(paper, written)       # the default is not the paper's method
    # the one meaning of every preset: resolve_preset, the calibration included
    assert generate.resolve_preset("calibrated").options == dict(generate.CALIBRATED_OPTIONS)
    assert generate.resolve_preset("paper").options == {}
    few = generate.resolve_preset("calibrated", n_grains=3)
    assert "calibrate" not in few.options and "needs at least 4" in few.notes[0]
    with pytest.raises(ParameterError, match="`preset` auto"):
        generate.resolve_preset("auto")


def test_preset_of_validate_applies_to_the_study_only(study, tmp_path, capsys):
    """`validate --generated` compares given grains: --preset is refused there, not ignored."""
    gen = tmp_path / "gen"
    assert main(["generate", str(study), "--count", "10", "--format", "none", "--output",
                 str(gen), "-q"]) == 0
    code = main(["validate", str(study), "--generated", str(gen), "--preset", "paper",
                 "--output", str(tmp_path / "v"), "-q"])
    assert code == 2 and not (tmp_path / "v").exists()
    assert "--preset" in capsys.readouterr().err
    assert main(["validate", str(study), "--generated", str(gen), "--output",
                 str(tmp_path / "v"), "-q"]) == 0
    used = tomllib.loads((tmp_path / "v" / "grainshape-config.toml").read_text())["validate"]
    assert "preset" not in used and used["generated"] == str(gen)
