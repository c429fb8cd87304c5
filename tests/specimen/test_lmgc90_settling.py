"""A graded specimen from one `grainshape specimen --format lmgc90` command settles in the real
LMGC90 solver (PyPI package compas-lmgc90, releases 0.1.7-0.1.9, which the
environment of `make test` installs), with the porosity and coordination number of the packing."""

import json

import numpy as np
import pytest

from grainshape.cli import main
from grainshape.export import compas_lmgc90_version, packing_measures, settle_lmgc90
from grainshape.export._lmgc90_scene import _layout
from grainshape.export._lmgc90_settle import _ALERT

GRADING = "sieve_mm,passing_percent\n22.4,0\n31.5,12\n40,45\n50,88\n63,100\n"


def _gap_between_boxes(a, b):
    """Distance between the axis-aligned bounding boxes of two vertex arrays (0 if they meet)."""
    lo = np.maximum(a.min(axis=0), b.min(axis=0))
    hi = np.minimum(a.max(axis=0), b.max(axis=0))
    return float(np.linalg.norm(np.clip(lo - hi, 0.0, None)))


def test_layout_walls_apart_and_grains_clear():
    """The fixed bodies never touch each other (a contact LMGC90 would solve at every step),
    the inner faces of the floor and walls are the box, and no grain touches anything."""
    rng = np.random.default_rng(3)
    grains = []
    for i in range(14):
        v = rng.normal(size=(12, 3)) * [0.03, 0.02, 0.012] * (1 + 0.1 * i)
        grains.append((f"g{i}", v - v.mean(axis=0), np.zeros((0, 3), dtype=int)))
    pos, lower, upper, walls, spacing, grid = _layout(grains, 0.1, 0.1, None)
    assert grid == (1, 1, 14) and np.all(lower == 0)
    for i, (a, _) in enumerate(walls):
        for b, _ in walls[i + 1:]:
            assert _gap_between_boxes(a, b) > _ALERT
    floor = walls[0][0]
    assert floor[:, 2].max() == 0.0                                 # its top face is the box bottom
    inner = np.concatenate([w[0] for w in walls[1:]])
    assert inner[:, 2].min() < 0.0                                 # walls reach below the floor top
    placed = [v + p for (_, v, _), p in zip(grains, pos, strict=True)]
    for v in placed:
        assert np.all(v > lower) and np.all(v[:, :2] < upper[:2]) and v[:, 2].max() < upper[2]
    for a, b in zip(placed, placed[1:], strict=False):             # consecutive layers apart
        assert b[:, 2].min() > a[:, 2].max()


@pytest.fixture(scope="module")
def settled(small_study, tmp_path_factory):
    if compas_lmgc90_version() is None:
        pytest.skip("compas-lmgc90 cannot be imported (the environment of `make test` installs it)")
    tmp = tmp_path_factory.mktemp("lmgc90")
    grading = tmp / "ballast.csv"
    grading.write_text(GRADING)
    out = tmp / "specimen"
    assert main(["specimen", str(small_study), "--grading", str(grading), "--count", "16",
                 "--density", "2700", "--format", "lmgc90", "--max-vertices", "12", "--seed", "1",
                 "--output", str(out), "-q"]) == 0
    result = settle_lmgc90(out, density=2700.0)
    assert json.loads((out / "lmgc90_result.json").read_text()) == result
    return out, result


def test_specimen_settles_in_lmgc90(settled):
    out, r = settled
    assert r["error"] is None and r["compas_lmgc90_version"] in ("0.1.7", "0.1.8", "0.1.9")
    n = 16
    history = np.array(r["kinetic_energy_history"])
    assert history[:, 1].max() > 0                                     # they fell
    assert r["kinetic_energy_final"] < 1e-3 * history[:, 1].max()      # and came to rest
    pos, start = np.array(r["positions"]), np.array(r["initial_positions"])
    lo, hi = np.array(r["box_lower"]), np.array(r["box_upper"])
    assert len(pos) == n and np.all(pos[:, 2] < start[:, 2])
    # no grain below the floor or through a wall: every vertex inside the box, up to the
    # interpenetrations LMGC90 leaves (measured up to 3.1 mm over 6 solver seeds at the
    # default step, docs/dem.md; a grain that falls through ends 1.7 m below the floor)
    tol = 4 * r["alert"]
    verts = np.concatenate(r["vertices_final"])
    assert np.all(verts > lo - tol) and np.all(verts[:, :2] < hi[:2] + tol)
    assert np.all(pos > lo) and np.all(pos[:, :2] < hi[:2])
    assert r["min_gap"] > -tol
    # the vertices are placed from LMGC90's body frames: the grains LMGC90 has on the floor
    # (wall 0) have their lowest vertex at the floor, within the same tolerance
    on_floor = sorted({g for g, w in r["wall_contacts"] if w == 0})
    assert on_floor
    lowest = np.array([np.min(np.array(r["vertices_final"][g])[:, 2]) for g in on_floor])
    assert np.all(np.abs(lowest - lo[2]) < tol)
    # LMGC90's masses (its own volume integral of the polyhedra it was given, times the
    # density) are those of rigid_bodies.csv
    rows = [line.split(",") for line in (out / "rigid_bodies.csv").read_text().splitlines()[1:]]
    assert r["mass_source"] == "LMGC90 RBDY3 get_mass"
    assert np.array(r["mass"]) == pytest.approx([float(row[1]) for row in rows], rel=1e-9)
    # at rest the floor and walls carry the weight: the vertical reactions sum to m g
    assert r["support_force_z"] == pytest.approx(r["weight"], rel=0.01)
    assert r["weight"] == pytest.approx(9.81 * sum(r["mass"]), rel=1e-12)


def test_lmgc90_packing_measures(settled):
    _, r = settled
    m = packing_measures(r)
    # a box about two grains wide: porosity well above a wide specimen's, below a lone layer's
    assert 0.3 < m.porosity < 0.9
    # force-carrying grain-grain contacts: every grain above the floor layer rests on others
    assert m.coordination >= 1.5
    print(f"\nLMGC90 (compas-lmgc90 {r['compas_lmgc90_version']}): porosity {m.porosity:.3f} +- "
          f"{m.porosity_stderr:.3f}, coordination {m.coordination:.2f} "
          f"({2 * len(r['grain_contacts_geometric']) / m.n_grains:.2f} with gaps under 0.1 mm), "
          f"{r['iterations']} steps of {r['dt']:.3g} s, wall time {r['wall_time_s']:.1f} s "
          f"(CPU {r['cpu_time_s']:.1f} s)")
