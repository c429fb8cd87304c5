"""``grainshape specimen --source originals`` and ``grainshape mechanics`` on the command line."""

import csv

import pytest

from grainshape.cli import main
from grainshape.datasets import stones
from grainshape.export import write_mesh

GRADING = "sieve_mm,passing_percent\n31.5,0\n40,30\n50,70\n63,100\n"


@pytest.fixture(scope="module")
def scans(tmp_path_factory):
    """Ten embedded stones written as OBJ files (the scans a user has), and a grading."""
    root = tmp_path_factory.mktemp("scans")
    folder = root / "stones"
    folder.mkdir()
    for g in stones()[:10]:
        write_mesh(g, folder / f"{g.name}.obj")
    grading = root / "grading.csv"
    grading.write_text(GRADING)
    return folder, grading


@pytest.fixture(scope="module")
def real_specimen(scans, tmp_path_factory):
    folder, grading = scans
    out = tmp_path_factory.mktemp("spec") / "real"
    code = main(["specimen", str(folder), "--source", "originals", "--grading", str(grading),
                 "--count", "12", "--density", "2700", "--format", "stl", "--seed", "4",
                 "--output", str(out), "-q"])
    assert code == 0
    return out


def test_specimen_of_the_real_grains_from_the_command_line(real_specimen, scans):
    with open(real_specimen / "properties.csv", newline="", encoding="utf-8") as handle:
        rows = list(csv.DictReader(handle))
    assert len(rows) == 12 and len(list(real_specimen.glob("*.stl"))) == 12
    assert all(float(r["mass"]) > 0 and float(r["sieve_size"]) > 0 for r in rows)
    # every grain is one of the ten scans, rigidly turned and scaled: its shape factors are
    # those of a scan, so its convexity is one of the scans' convexities
    from grainshape.geometry import descriptors
    from grainshape.io import load_grains

    real = descriptors(load_grains([str(scans[0])]).grains).table()["convexity"]
    for r in rows:
        assert min(abs(float(r["convexity"]) - c) for c in real) < 1e-6
    config = (real_specimen / "grainshape-config.toml").read_text()
    assert 'source = "originals"' in config


def test_mechanics_refuses_a_folder_that_is_not_a_specimen(tmp_path, capsys):
    out = tmp_path / "out"
    code = main(["mechanics", str(tmp_path), "--test", "settle", "--engine", "lmgc90",
                 "--output", str(out)])
    err = capsys.readouterr().err
    assert code in (1, 2)
    assert "lmgc90 settle test of" in err and str(tmp_path) in err
    assert "not a specimen folder" in err
    assert "Traceback" not in err and "unexpected" not in err
    assert not out.exists()


def test_mechanics_refuses_a_test_its_engine_does_not_run(real_specimen, tmp_path, capsys):
    out = tmp_path / "out"
    code = main(["mechanics", str(real_specimen), "--test", "repose", "--engine", "lmgc90",
                 "--output", str(out)])
    err = capsys.readouterr().err
    assert code in (1, 2) and "lmgc90 repose test of" in err
    assert "Traceback" not in err and not out.exists()


def test_mechanics_refuses_a_malformed_parameter(real_specimen, tmp_path, capsys):
    out = tmp_path / "out"
    code = main(["mechanics", str(real_specimen), "--test", "settle", "--engine", "liggghts",
                 "--param", "friction", "--output", str(out)])
    err = capsys.readouterr().err
    assert code == 2 and "--param takes NAME=VALUE" in err and not out.exists()
    code = main(["mechanics", str(real_specimen), "--test", "settle", "--engine", "liggghts",
                 "--param", "friction=-1", "--output", str(out)])
    err = capsys.readouterr().err
    assert code in (1, 2) and "friction" in err and not out.exists()


@pytest.mark.parametrize("value", ["0", "-0.1", "nan"])
def test_mechanics_refuses_a_cylinder_that_does_not_rise(real_specimen, tmp_path, capsys, value):
    out = tmp_path / "out"
    code = main(["mechanics", str(real_specimen), "--test", "repose", "--engine", "liggghts",
                 "--param", f"lift_speed={value}", "--output", str(out)])
    err = capsys.readouterr().err
    assert code in (1, 2) and "lift_speed must be > 0" in err and "liggghts repose" in err
    assert "Traceback" not in err and not out.exists()


@pytest.mark.parametrize("value", ["[10000, -5]", "[20000]", "20000", "abc", "[0, 1e4]"])
def test_mechanics_refuses_impossible_normal_stresses(real_specimen, tmp_path, capsys, value):
    out = tmp_path / "out"
    code = main(["mechanics", str(real_specimen), "--test", "shear", "--engine", "liggghts",
                 "--param", f"normal_stress={value}", "--output", str(out)])
    err = capsys.readouterr().err
    assert code in (1, 2) and "liggghts shear test of" in err and str(real_specimen) in err
    assert "two or more positive values in Pa" in err
    assert "Traceback" not in err and not out.exists()
