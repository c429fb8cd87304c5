"""A clump specimen from one `grainshape specimen --format clumps` command settles in the real
LIGGGHTS (multisphere templates, `liggghts/in.deposit` as grainshape writes it), with the
porosity and coordination number of the packing."""

import csv
import shutil
import subprocess

import numpy as np
import pytest

from grainshape.cli import main
from grainshape.export import packing_measures, read_liggghts_deposit
from grainshape.export._liggghts import TEMPLATE_NTRY

pytestmark = pytest.mark.liggghts

GRADING = "sieve_mm,passing_percent\n22.4,0\n31.5,12\n40,45\n50,88\n63,100\n"


def _clump_specimen(study, tmp_path, count: int, seed: int):
    """A clump specimen of ``count`` grains (``grainshape specimen --format clumps``)."""
    if shutil.which("liggghts") is None:
        pytest.skip("the `liggghts` program is not on PATH (Debian package liggghts; "
                    ".ci/run installs it)")
    grading = tmp_path / "ballast.csv"
    grading.write_text(GRADING)
    out = tmp_path / "clumps"
    assert main(["specimen", str(study), "--grading", str(grading), "--count", str(count),
                 "--density", "2700", "--format", "clumps", "--clump-error", "0.1",
                 "--seed", str(seed), "--output", str(out), "-q"]) == 0
    return out


def test_clump_specimen_settles_in_liggghts(small_study, tmp_path):
    out = _clump_specimen(small_study, tmp_path, 16, 1)
    lig = out / "liggghts"
    # stdout captured, not `-screen none`: LIGGGHTS 3.8.0 segfaults with it (docs/dem.md)
    run = subprocess.run(["liggghts", "-in", "in.deposit"], cwd=lig, capture_output=True,
                         text=True, timeout=600, stdin=subprocess.DEVNULL)
    assert run.returncode == 0, run.stdout[-3000:]
    r = read_liggghts_deposit(lig)
    assert r["error"] is None
    rows = list(csv.DictReader((out / "rigid_bodies.csv").read_text().splitlines()))
    spheres = list(csv.DictReader((out / "clump_errors.csv").read_text().splitlines()))
    # every template inserted exactly once, with all its spheres
    assert r["n_clumps"] == 16 and sorted(r["template"]) == list(range(16))
    assert r["n_spheres"] == sum(int(s["spheres"]) for s in spheres)
    # LIGGGHTS' body masses and principal moments are those of rigid_bodies.csv
    for t, m in zip(r["template"], r["mass"], strict=True):
        assert m == pytest.approx(float(rows[t]["mass_kg"]), rel=1e-10)
    for row, moments in zip(rows, r["template_moments"], strict=True):
        want = sorted(float(row[k]) for k in ("I1_kgm2", "I2_kgm2", "I3_kgm2"))
        assert sorted(moments) == pytest.approx(want, rel=1e-5)   # printed with 7 digits
    # the bodies stayed rigid: each template's spheres fit the dumped ones to round-off
    assert r["rigid_residual"] < 1e-9
    # they fell and came to rest
    ke = np.array(r["kinetic_energy_history"])[:, 1]
    assert ke.max() > 0 and r["kinetic_energy_final"] < 1e-6 * ke.max()
    pos, start = np.array(r["positions"]), np.array(r["initial_positions"])
    assert np.all(pos[:, 2] < start[:, 2])
    # inside the box: every sphere within the walls and above the floor, up to the elastic
    # overlap of the soft Hertz contact (E 5e7 Pa; measured at most 0.15 mm, 0.9 % of that
    # sphere's radius, under the stack on the floor); allowed: 3 % of each sphere's radius
    s = np.array(r["spheres_final"])
    lo, hi = np.array(r["box_lower"]), np.array(r["box_upper"])
    tol = 0.03 * s[:, 3:]
    assert np.all(s[:, :3] - s[:, 3:] > lo - tol)
    assert np.all(s[:, :2] + s[:, 3:] < hi[:2] + tol)
    m = packing_measures(r)
    assert 0.3 < m.porosity < 0.9 and m.coordination >= 1.0
    print(f"\nLIGGGHTS clumps: porosity {m.porosity:.3f} +- {m.porosity_stderr:.3f}, "
          f"coordination {m.coordination:.2f}, {r['steps']} steps x dt {r['dt']:.3g} s, "
          f"KE end/peak {r['kinetic_energy_final'] / ke.max():.1e}")


def test_fewer_monte_carlo_points_of_the_templates_change_no_bit(small_study, tmp_path):
    """With mass and inertia given, the templates' Monte Carlo points only weigh the spheres for
    CFD coupling: the deposition with 10^5 of them (grainshape's) is the one with 10^6 (the
    earlier decks') to the last printed digit."""
    ours = _clump_specimen(small_study, tmp_path, 12, 2) / "liggghts"
    more = tmp_path / "more"
    shutil.copytree(ours, more)
    templates = (more / "templates.in").read_text()
    assert templates.count(f" ntry {TEMPLATE_NTRY} ") == 12
    (more / "templates.in").write_text(templates.replace(f" ntry {TEMPLATE_NTRY} ",
                                                         " ntry 1000000 "))
    outputs = ("initial.dump", "final.dump", "kinetic_energy.txt", "contacts.dump")
    for folder in (ours, more):
        for name in outputs:
            (folder / name).unlink(missing_ok=True)
        run = subprocess.run(["liggghts", "-in", "in.deposit"], cwd=folder,
                             capture_output=True, text=True, timeout=600,
                             stdin=subprocess.DEVNULL)
        assert run.returncode == 0, run.stdout[-3000:]
    for name in outputs:
        assert (more / name).read_bytes() == (ours / name).read_bytes(), name
    # and the run did something: the grains fell
    r = read_liggghts_deposit(ours)
    assert np.all(np.array(r["positions"])[:, 2] < np.array(r["initial_positions"])[:, 2])
