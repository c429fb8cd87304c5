"""`grainshape specimen`: grading by mass, total mass, count, refusals, rigid-body data."""

import csv
import json
from pathlib import Path

import numpy as np
import pytest

from grainshape.cli import main
from grainshape.commands import specimen
from grainshape.errors import ParameterError
from grainshape.export import rigid_bodies
from grainshape.geometry import mass_properties
from grainshape.io import load_grains
from grainshape.mesh import TriangleMesh
from grainshape.specimen import grading_of, passing_percent, sieve_size

GRADING = "sieve_mm,passing_percent\n22.4,0\n31.5,12\n40,45\n50,88\n63,100\n"


def _rows(path):
    with open(path, newline="") as handle:
        return list(csv.DictReader(handle))


@pytest.fixture(scope="module")
def grading_file(tmp_path_factory):
    path = tmp_path_factory.mktemp("g") / "ballast.csv"
    path.write_text(GRADING)
    return path


@pytest.fixture(scope="module")
def by_mass(small_study, grading_file, tmp_path_factory):
    out = tmp_path_factory.mktemp("spec") / "by_mass"
    code = main(["specimen", str(small_study), "--grading", str(grading_file), "--mass", "3",
                 "--density", "2700", "--format", "ply", "--seed", "4", "--output", str(out),
                 "-q"])
    assert code == 0
    return out


def test_grading_and_mass_measured_on_the_written_files(by_mass):
    props = _rows(by_mass / "properties.csv")
    assert {"mass", "sieve_size", "unit"} <= set(props[0])
    assert {r["unit"] for r in props} == {"cm"}
    grains = load_grains([str(by_mass)]).grains
    assert len(grains) == len(props)
    # independent check: sieve sizes and volumes of the grain files themselves
    sizes = np.array([10.0 * sieve_size(g) for g in grains])              # cm -> mm
    volumes = np.asarray(mass_properties(grains).volume) * 1e-6           # cm^3 -> m^3
    masses = 2700.0 * volumes
    assert masses.sum() == pytest.approx(3.0, rel=0.01)
    target = grading_of(((22.4, 31.5, 40, 50, 63), (0, 12, 45, 88, 100)))
    got = passing_percent(sizes, masses, target.sieves_mm)
    assert np.max(np.abs(got - target.passing)) <= 1.0
    rows = _rows(by_mass / "grading.csv")
    assert list(rows[0]) == ["sieve_mm", "target_percent", "passing_percent"]
    reported = np.array([float(r["passing_percent"]) for r in rows])
    assert np.max(np.abs(reported - target.passing)) <= 1.0
    assert np.array([float(r["mass"]) for r in props]).sum() == pytest.approx(3.0, rel=1e-9)
    assert np.array([float(r["sieve_size"]) for r in props]) == pytest.approx(sizes, rel=5e-3)


def test_rigid_bodies_beside_the_grains(by_mass):
    rows = _rows(by_mass / "rigid_bodies.csv")
    props = _rows(by_mass / "properties.csv")
    assert [r["name"] for r in rows] == [r["name"] for r in props]
    assert np.array([float(r["mass_kg"]) for r in rows]) == pytest.approx(
        np.array([float(r["mass"]) for r in props]), rel=1e-9)
    doc = json.loads((by_mass / "rigid_bodies.json").read_text())
    assert "own coordinates" in doc["frame"] and doc["density_kg_m3"] == 2700


def test_count_and_same_seed_same_grains(small_study, grading_file, tmp_path):
    outs = []
    for name in ("a", "b"):
        out = tmp_path / name
        assert main(["specimen", str(small_study), "--grading", str(grading_file), "--count",
                     "25", "--density", "2650", "--format", "none", "--seed", "2",
                     "--output", str(out), "-q"]) == 0
        outs.append(out)
    a, b = (_rows(o / "properties.csv") for o in outs)
    assert len(a) == 25 and a == b
    passing = np.array([float(r["passing_percent"]) for r in _rows(outs[0] / "grading.csv")])
    assert np.max(np.abs(passing - [0, 12, 45, 88, 100])) <= 1.0


@pytest.mark.parametrize(("text", "extra", "message"), [
    ("sieve_mm,passing_percent\n22.4,0\n31.5,50\n40,30\n63,100\n", [], "not monotone"),
    ("sieve_mm,passing_percent\n22.4,3\n40,50\n63,100\n", [], "smallest sieve"),
    ("sieve_mm,passing_percent\n22.4,0\n40,50\n63,90\n", [], "not 100 %"),
    (GRADING, ["--count", "3"], "smaller than the 4 size classes"),
])
def test_impossible_requests_are_refused_and_write_nothing(small_study, tmp_path, capsys, text,
                                                           extra, message):
    g = tmp_path / "g.csv"
    g.write_text(text)
    out = tmp_path / "out"
    args = ["specimen", str(small_study), "--grading", str(g), "--density", "2650",
            "--output", str(out)] + (extra or ["--mass", "2"])
    assert main(args) == 2
    assert message in capsys.readouterr().err
    assert not out.exists()
    assert sorted(p.name for p in tmp_path.iterdir()) == ["g.csv"]


def test_a_class_lighter_than_one_grain_is_refused(small_study, grading_file, tmp_path):
    from grainshape.generate import open_generator
    from grainshape.specimen import draw_specimen

    gen = open_generator(small_study / "model.npz")
    with pytest.raises(ParameterError, match="less than one grain"):
        draw_specimen(gen, grading_of(grading_file), density=2650, mass=0.05, rng=0)
    with pytest.raises(ParameterError, match="mass.*or.*count"):
        specimen(small_study, grading_file, output=tmp_path / "x", density=2650)
    assert not (tmp_path / "x").exists()


def test_cli_usage_errors(small_study, grading_file, tmp_path, capsys):
    base = ["specimen", str(small_study), "--output", str(tmp_path / "o")]
    assert main(base + ["--mass", "1", "--density", "2650"]) == 2
    assert "--grading" in capsys.readouterr().err
    assert main(base + ["--grading", str(grading_file), "--mass", "1"]) == 2
    assert "--density" in capsys.readouterr().err
    assert main(base + ["--grading", str(grading_file), "--density", "2650"]) == 2
    assert "--mass KG or --count N" in capsys.readouterr().err


def test_rigid_bodies_of_a_box_closed_form():
    a, b, c = 0.3, 0.2, 0.1                      # m
    import trimesh

    tm = trimesh.creation.box(extents=(a, b, c))
    corners, faces = np.asarray(tm.vertices) + [a / 2, b / 2, c / 2], np.asarray(tm.faces)
    from scipy.spatial.transform import Rotation

    rot = Rotation.from_euler("xyz", [20, -35, 50], degrees=True).as_matrix()
    box = TriangleMesh(vertices=corners @ rot.T + [1.0, 2.0, 3.0], faces=faces, unit="m")
    rb = rigid_bodies([box], density=2000.0, frame="test")
    m = 2000.0 * a * b * c
    assert rb.mass[0] == pytest.approx(m)
    expected = sorted([m / 12 * (b * b + c * c), m / 12 * (a * a + c * c),
                       m / 12 * (a * a + b * b)])
    assert rb.moments[0] == pytest.approx(expected)
    assert rb.centroid[0] == pytest.approx(rot @ [a / 2, b / 2, c / 2] + [1.0, 2.0, 3.0])
    # the axis of the smallest moment is the box's long edge, turned with it
    assert abs(rb.axes[0, 0] @ (rot @ [1.0, 0.0, 0.0])) == pytest.approx(1.0)
    assert np.linalg.det(rb.axes[0]) == pytest.approx(1.0)
    cm = rigid_bodies([box.with_(vertices=box.vertices * 100, unit="cm")], density=2000.0,
                      frame="test")
    assert cm.mass[0] == pytest.approx(m) and cm.moments[0] == pytest.approx(expected)


def test_sieve_of_the_specimen_folder_gives_its_grading(by_mass, tmp_path):
    """`grainshape sieve DIR` of a specimen folder: its mesh files (unit from their headers),
    not its tables; the grading re-measured on the files is the target within 1 %."""
    out = tmp_path / "sieved"
    assert main(["sieve", str(by_mass), "--output", str(out), "-q",
                 "--sieves", "22.4,31.5,40,50,63"]) == 0
    rows = _rows(out / "grading.csv")
    got = np.array([float(r["passing_percent"]) for r in rows])
    assert np.max(np.abs(got - [0, 12, 45, 88, 100])) <= 1.0
    assert len(_rows(out / "sieve_sizes.csv")) == len(_rows(by_mass / "properties.csv"))


def _files_of(folder):
    return {p.relative_to(folder): p.read_bytes() for p in sorted(folder.rglob("*"))
            if p.is_file()}


def test_a_failure_midway_leaves_the_previous_specimen(small_study, grading_file, tmp_path,
                                                       monkeypatch, capsys):
    """`specimen --shapes conditional` writes every file into the staging folder: a failure
    after the tables, the figure and the grain files are written (here the rigid-body data,
    on a full disk) leaves the previous result exactly as it was, and nothing beside it."""
    from grainshape import export
    from grainshape.errors import OutputError

    out = tmp_path / "spec"
    args = ["specimen", str(small_study), "--grading", str(grading_file), "--count", "25",
            "--density", "2650", "--format", "obj", "--shapes", "conditional",
            "--output", str(out), "-q"]
    assert main([*args, "--seed", "2"]) == 0
    before = _files_of(out)
    written = []

    def disk_full(folder, *a, **k):
        written.extend(sorted(p.name for p in Path(folder).iterdir()))
        raise OutputError(Path(folder) / "rigid_bodies.csv", "cannot write (No space left on "
                                                             "device)")

    monkeypatch.setattr(export, "export_rigid_bodies", disk_full)
    assert main([*args, "--seed", "3"]) == 1
    err = capsys.readouterr().err
    assert f"{out / 'rigid_bodies.csv'}: cannot write (No space left on device)" in err
    assert {"properties.csv", "grading.csv", "grading.png"} <= set(written)  # failed midway
    assert sum(name.endswith(".obj") for name in written) == 25
    assert _files_of(out) == before
    assert sorted(p.name for p in tmp_path.iterdir()) == ["spec"]


def test_a_grading_file_inside_the_output_folder_is_protected(small_study, grading_file,
                                                              tmp_path, capsys):
    """The grading curve is an input: a run into the folder that holds it is refused (the
    new result would delete it), and the folder is left as it was."""
    out = tmp_path / "spec"
    out.mkdir()
    (out / "manifest.json").write_text('{"grainshape_manifest": 1, "kind": "specimen"}\n')
    mine = out / "my_grading.csv"
    mine.write_text(GRADING)
    before = _files_of(out)
    assert main(["specimen", str(small_study), "--grading", str(mine), "--count", "25",
                 "--density", "2650", "--format", "none", "--output", str(out)]) == 1
    assert f"{out}: the output folder holds the input {mine}" in capsys.readouterr().err
    assert _files_of(out) == before
