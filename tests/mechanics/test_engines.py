"""The mechanical tests in the real engines, reduced (small specimens, one seed): the plumbing,
that real stones pile steeper than spheres, and the refusals."""

import csv
import shutil

import numpy as np
import pytest
import trimesh

from grainshape.commands import specimen
from grainshape.datasets import stones
from grainshape.errors import GrainshapeError
from grainshape.mechanics import MechanicsError, read_specimen, run_test
from grainshape.mesh import TriangleMesh

GRADING = "sieve_mm,passing_percent\n31.5,0\n40,30\n50,70\n63,100\n"
#: Reduced runs: fewer spheres per clump, a looser stopping rule (the defaults are the study's).
QUICK = {"clump_error": 0.3, "ke_stop": 1e-4}

needs_liggghts = pytest.mark.skipif(shutil.which("liggghts") is None,
                                    reason="the `liggghts` program is not on PATH (Debian "
                                           "package liggghts; .ci/run installs it)")


def _spheres(n):
    ico = trimesh.creation.icosphere(subdivisions=2, radius=2.0)
    return [TriangleMesh(ico.vertices, ico.faces, name=f"sphere_{i}", unit="cm")
            for i in range(n)]


@pytest.fixture(scope="module")
def specimens(tmp_path_factory):
    root = tmp_path_factory.mktemp("mech")
    grading = root / "grading.csv"
    grading.write_text(GRADING)
    out = {}
    for name, grains, n in (("real", stones()[:20], 50), ("spheres", _spheres(4), 50),
                            ("few", stones()[:8], 10), ("real40", stones()[:20], 40)):
        out[name] = root / name
        specimen(grains, grading, output=out[name], density=2700, count=n, seed=1, fmt="stl",
                 source="originals")
    return out


def _rows(path):
    with open(path, newline="", encoding="utf-8") as handle:
        return list(csv.DictReader(handle))


@pytest.mark.liggghts
@needs_liggghts
def test_real_stones_pile_steeper_than_spheres(specimens, tmp_path):
    angles = {}
    for name in ("real", "spheres"):
        folder = specimens[name]
        out = tmp_path / name
        r = run_test(folder, test="repose", engine="liggghts", seed=0, output=out,
                     parameters=QUICK)
        rows = _rows(out / "mechanics.csv")
        assert list(rows[0]) == ["test", "engine", "measure", "value", "unit", "seed"]
        assert all(x["unit"] and x["test"] == "repose" and x["engine"] == "liggghts"
                   for x in rows)
        params = {p["name"]: p for p in _rows(out / "parameters.csv")}
        for key in ("friction", "restitution", "young", "dt_fraction", "box_width", "d_max",
                    "n_grains", "ke_stop", "plate_friction", "lift_speed"):
            assert params[key]["reason"] and params[key]["unit"]
        assert params["clump_error"]["reason"].startswith("given")
        for f in ("liggghts/in.mechanics", "liggghts/log.liggghts", "liggghts/templates.in",
                  "liggghts/cylinder.stl", "mechanics.png", "state.json"):
            assert (out / f).is_file()
        # every grain is on the heap or the plate, above the floor, and it fell
        s = np.array(r.state["final_spheres"])
        assert np.all(s[:, 2] - s[:, 3] > -0.05 * s[:, 3])
        assert len(r.state["final_positions"]) == 50
        angles[name] = r.value("angle_of_repose")
        # the column in the cylinder before the lift: a granular packing
        assert 0.25 < r.value("porosity") < 0.6 and 2.0 < r.value("coordination") < 10.0
        # the cylinder rose past the column: no grain is left standing in its footprint
        # higher than the column was
        assert r.state["lift_distance"] > r.value("heap_height")
    # measured 3.4 and 1.4 degrees (the runs are deterministic: LIGGGHTS' seeds fix them).
    # Heaps of 50 grains are a grain or two high, so their angles are small and noisy (100
    # grains: 8.8 and 5.1); the 300-grain study gives 22 and 2.8 (docs/dem.md, section 11)
    assert angles["real"] > angles["spheres"] + 1.0, angles


@pytest.mark.liggghts
@needs_liggghts
def test_settle_in_liggghts_gives_a_porosity_and_coordination(specimens, tmp_path):
    r = run_test(specimens["real"], test="settle", engine="liggghts", seed=0,
                 output=tmp_path / "s", parameters={**QUICK, "box_width": 0.2, "inset": 0.03})
    assert 0.25 < r.value("porosity") < 0.75
    assert 2.0 < r.value("coordination") < 10.0
    assert r.value("n_grains") == 50


def test_settle_in_lmgc90(specimens, tmp_path):
    from grainshape.export import compas_lmgc90_version

    if compas_lmgc90_version() is None:
        pytest.skip("compas-lmgc90 is not installed (make lmgc90)")
    # ten stones in a column 1.2 d_max wide: a check of the plumbing, not a porosity
    d_max = read_specimen(specimens["few"]).d_max
    r = run_test(specimens["few"], test="settle", engine="lmgc90", seed=0,
                 output=tmp_path / "l", parameters={"box_width": 1.2 * d_max, "inset": 0.005,
                                                    "max_vertices": 12})
    assert 0.2 < r.value("porosity") < 0.9
    assert r.value("coordination") > 0
    assert (tmp_path / "l" / "lmgc90" / "lmgc90_result.json").is_file()
    assert (tmp_path / "l" / "lmgc90" / "index.json").is_file()
    # parameters.csv states the box the grains settled in: the starting column of ten grains
    # needs more than the 1.2 d_max asked for
    import json

    result = json.loads((tmp_path / "l" / "lmgc90" / "lmgc90_result.json").read_text())
    width = min(np.subtract(result["box_upper"], result["box_lower"])[:2])
    row = {p["name"]: p for p in _rows(tmp_path / "l" / "parameters.csv")}["box_width"]
    assert width > 1.2 * d_max
    assert float(row["value"]) == pytest.approx(width, rel=1e-12)
    assert "widened from" in row["reason"] and "given" in row["reason"]


def test_lmgc90_run_not_at_rest_names_its_steps_and_leaves_no_folder(specimens, tmp_path,
                                                                     monkeypatch):
    """A settle that ends with the grains still moving: the error says after how many steps
    and how long a simulated time (a stand-in for the engine: no LMGC90 run needed)."""
    import grainshape.export
    import grainshape.export._lmgc90_settle as settle

    def moving(folder, **kwargs):
        return {"error": None, "kinetic_energy_final": 292.0, "iterations": 7098,
                "dt": 1.7e-4, "box_lower": [0.0, 0.0, 0.0], "box_upper": [0.7, 0.7, 1.2]}

    monkeypatch.setattr(settle, "compas_lmgc90_version", lambda: "0.1.9")
    monkeypatch.setattr(grainshape.export, "settle_lmgc90", moving)
    out = tmp_path / "l"
    with pytest.raises(MechanicsError, match=r"not at rest at the end of the 7098 steps "
                                             r"\(1\.21 s; kinetic energy 292 J"):
        run_test(specimens["few"], test="settle", engine="lmgc90", seed=0, output=out,
                 parameters={"max_vertices": 12})
    assert not out.exists()


def _kept(folder):
    """A previous result folder of the same kind (which a run may replace whole)."""
    from grainshape._files import output_folder

    with output_folder(folder, "mechanics") as out:
        (out.path / "old.txt").write_text("before")
    return folder


def _unchanged(folder):
    return (sorted(p.name for p in folder.iterdir()) == ["manifest.json", "old.txt"]
            and (folder / "old.txt").read_text() == "before")


def test_missing_engine_names_engine_test_and_specimen(specimens, tmp_path, monkeypatch):
    monkeypatch.setenv("PATH", str(tmp_path / "nothing"))
    out = _kept(tmp_path / "out")
    with pytest.raises(MechanicsError) as err:
        run_test(specimens["real"], test="repose", engine="liggghts", output=out)
    text = str(err.value)
    assert "liggghts" in text and "repose" in text and str(specimens["real"]) in text
    assert "not on PATH" in text
    assert _unchanged(out)


def test_impossible_parameters_are_refused_before_the_engine(specimens, tmp_path):
    out = _kept(tmp_path / "out")
    with pytest.raises(MechanicsError, match="not larger than the largest grain"):
        run_test(specimens["real"], test="settle", engine="liggghts", output=out,
                 parameters={"box_width": 0.01})
    with pytest.raises(MechanicsError, match="unknown parameter"):
        run_test(specimens["real"], test="settle", engine="liggghts", output=out,
                 parameters={"stiffness": 1.0})
    with pytest.raises(MechanicsError, match="friction must be >= 0"):
        run_test(specimens["real"], test="settle", engine="liggghts", output=out,
                 parameters={"friction": -0.1})
    with pytest.raises(MechanicsError, match="young must be > 0"):
        run_test(specimens["real"], test="settle", engine="liggghts", output=out,
                 parameters={"young": -5e7})
    with pytest.raises(MechanicsError, match="shear_box 0.01 m is not larger"):
        run_test(specimens["real"], test="shear", engine="liggghts", output=out,
                 parameters={"shear_box": 0.01})
    with pytest.raises(MechanicsError, match="two or more positive values"):
        run_test(specimens["real"], test="shear", engine="liggghts", output=out,
                 parameters={"normal_stress": (0.0, 2e4)})
    with pytest.raises(MechanicsError, match="shear_speed must be > 0"):
        run_test(specimens["real"], test="shear", engine="liggghts", output=out,
                 parameters={"shear_speed": -0.05})
    with pytest.raises(MechanicsError, match="shear_displacement must be > 0 and <= 0.5"):
        run_test(specimens["real"], test="shear", engine="liggghts", output=out,
                 parameters={"shear_displacement": 0.9})
    with pytest.raises(MechanicsError, match="two or more positive values"):
        run_test(specimens["real"], test="shear", engine="lmgc90", output=out,
                 parameters={"normal_stress": (-1e3, 2e4)})
    with pytest.raises(MechanicsError, match="two or more positive values"):
        run_test(specimens["real"], test="shear", engine="lmgc90", output=out,
                 parameters={"normal_stress": (2e4,)})
    with pytest.raises(MechanicsError, match="repose"):
        run_test(specimens["real"], test="repose", engine="lmgc90", output=out)
    with pytest.raises(GrainshapeError, match="`test` must be one of"):
        run_test(specimens["real"], test="crush", engine="lmgc90", output=out)
    with pytest.raises(MechanicsError, match="not a specimen folder"):
        run_test(tmp_path, test="settle", engine="liggghts", output=out)
    assert _unchanged(out)


@pytest.mark.liggghts
@needs_liggghts
def test_engine_crash_and_no_rest_are_errors(specimens, tmp_path, monkeypatch):
    from grainshape.mechanics import _liggghts

    out = _kept(tmp_path / "out")
    # LIGGGHTS stops with an ERROR at a command it does not know
    monkeypatch.setattr(_liggghts, "_TAIL", "no_such_command 1\n" + _liggghts._TAIL)
    with pytest.raises(MechanicsError, match="LIGGGHTS stopped .*no_such_command"):
        run_test(specimens["spheres"], test="settle", engine="liggghts", output=out)
    assert _unchanged(out)
    monkeypatch.undo()
    # no rest within the limit: a limit of 0.1 s and a rule no run meets

    monkeypatch.setattr(_liggghts, "_MAX_TIME", 0.1)
    with pytest.raises(MechanicsError, match="not at rest"):
        run_test(specimens["spheres"], test="settle", engine="liggghts", output=out,
                 parameters={"ke_stop": 1e-30})
    assert _unchanged(out)


@pytest.mark.liggghts
@needs_liggghts
def test_direct_shear_in_liggghts(specimens, tmp_path):
    """40 real grains in a box periodic in y with one deposition per stress (the defaults)
    0.2 m wide and long (2.1 d_max: shear_aspect 1, a period twice the longest grain), sheared
    by 0.08 L at 10 and 20 kPa: the servo lid holds its force, the box's x forces balance, no
    grain is lost, the record is complete. The plumbing, not a friction angle: a bed two
    grains high is dominated by its box. Periods under 1.5 d_max failed here (0.14 m: the
    servo did not reach its force within 8 s; 0.12 m by 0.24 m: the lid stopped at one height
    while its force rose to 3 times the target); the study's box is 0.22 by 0.44 m for grains
    up to 0.14 m (docs/dem.md, section 11)."""
    small = {**QUICK, "shear_box": 0.2, "shear_aspect": 1.0, "shear_displacement": 0.08,
             "normal_stress": (10e3, 20e3)}
    out = tmp_path / "shear"
    r = run_test(specimens["real40"], test="shear", engine="liggghts", seed=0, output=out,
                 parameters=small)
    for kpa in ("10kPa", "20kPa"):
        sub = out / "liggghts" / f"shear_{kpa}"
        for f in ("in.mechanics", "log.liggghts", "lower.stl", "upper.stl", "lid.stl",
                  "collar.stl", "shear.txt", "shear_start.dump", "shear_end.dump"):
            assert (sub / f).is_file(), f
        # the servo wall holds the lid's force within 5 % (median over the shear) of sigma L^2
        assert r.value(f"lid_force_error_{kpa}") < 0.05
        # the normal stress on the shear plane: the lid's plus the upper half's weight
        sigma = float(kpa[:-3]) * 1e3
        assert sigma < r.value(f"normal_stress_on_plane_{kpa}") < 1.3 * sigma
        assert 5.0 < r.value(f"residual_friction_angle_{kpa}") < 70.0
        assert r.value(f"residual_friction_angle_{kpa}") <= \
            r.value(f"peak_friction_angle_{kpa}") + 0.5
    for c in r.state["curves"]:
        # quasi-static: the x forces of the grains on the upper half box and lid, on the
        # lower box and on the collar cancel (within 10 % of the shear force, median)
        assert c["force_balance_x"] < 0.1
        assert c["lost_grains"] == 0
        # the lower box moved by the set displacement, and the record covers it
        assert c["u"][-1] == pytest.approx(0.08 * 0.2, rel=0.02)
        assert len(c["u"]) > 300
    # the deck removes the templates once inserted (the set-up of a run checks each against
    # all the others), after the insertion that needs them
    lines = (out / "liggghts" / "shear_10kPa" / "in.mechanics").read_text().split("\n")
    released = [x for x in lines if x.startswith(("unfix pts", "unfix pdd"))]
    assert sorted(released) == sorted(["unfix pdd"] + [f"unfix pts{i}" for i in range(40)])
    assert lines.index("run 1") < lines.index("unfix ins") < lines.index("unfix pdd")
    rows = _rows(out / "mechanics.csv")
    assert {x["unit"] for x in rows if "angle" in x["measure"]} == {"deg"}
    params = {p["name"]: p for p in _rows(out / "parameters.csv")}
    for key in ("normal_stress", "shear_box", "shear_speed", "shear_displacement", "shear_gap",
                "servo_vel_max", "servo_kp", "servo_tolerance", "upper_wall_friction",
                "lid_friction", "shear_aspect", "shear_periodic", "shear_own_deposition"):
        assert params[key]["reason"] and params[key]["unit"]
