"""Defect-laden scans of real stones, bad input refused naming the file, batches go on."""

from __future__ import annotations

import csv
import re

import numpy as np
import pytest

from grainshape.datasets import stones
from grainshape.errors import GrainReadError, MeshQualityError, StarShapeError
from grainshape.geometry import descriptors
from grainshape.io import load_grain, load_grains, load_scan
from grainshape.scan import simulate_scan, surface_from_scan, write_scan_ply

STONES = (5, 47, 101)


def _errors(mesh, truth):
    a, b = descriptors([mesh]).table(), descriptors([truth]).table()
    return {k: abs(a[k][0] / b[k][0] - 1) for k in ("volume", "area", "sphericity", "convexity")}


@pytest.mark.parametrize("i", STONES)
def test_point_cloud_with_every_defect(i, tmp_path):
    """Noise 0.5 %, 1 % stray points, a floor, a missing bottom, holes, debris, no normals."""
    truth = stones()[i]
    scan = simulate_scan(truth, noise=0.005, outliers=0.01, floor=True, cut=0.03, holes=15,
                         debris=3, normals=None, rng=i)
    path = write_scan_ply(scan, tmp_path / f"stone_{i}.ply")
    mesh, rep = load_scan(path, unit="cm")
    assert (rep.kind, rep.surface, rep.normals) == ("points", "fit", "estimated")
    assert rep.floor_points_removed > 0.8 * (len(scan.points) - 30_000 * 0.99)
    assert rep.outliers_removed >= 150 and rep.components_dropped >= 1
    # the unseen bottom (3 % of the area, more on stone 47 whose flat bottom face goes whole: 8 %
    # to 11 % of its surface is farther than 1.5 to 3 spacings from any point) and the 15 holes
    # (0.2 % each) are reported as unsupported area
    assert 0.015 < rep.filled_fraction < 0.10 and rep.largest_hole_fraction > 0.01
    e = _errors(mesh, truth)
    # the missing bottom (3 % of the area) is extrapolated, not measured: it dominates the error
    # (stone 47, whose bottom is a flat face, loses 2.2 % of its volume; the other defects
    # cost it 0.1 %; docs/scans.md), so the bounds are looser than the targets
    assert e["volume"] < 0.025 and e["area"] < 0.04 and e["sphericity"] < 0.04
    assert e["convexity"] < 0.03


@pytest.mark.parametrize("i", STONES)
def test_phone_mesh_with_every_defect(i, tmp_path):
    """An open mesh: bottom cut (6 % of the area), 40 small holes, debris, non-manifold fins."""
    truth = stones()[i]
    scan = simulate_scan(truth, kind="mesh", noise=0.0, cut=0.06, holes=40, hole_size=0.0005,
                         debris=3, nonmanifold=8, rng=i)
    path = write_scan_ply(scan, tmp_path / f"phone_{i}.ply")
    mesh, rep = load_scan(path)
    assert rep.surface == "mesh+fill" and rep.nonmanifold_edges >= 6  # two fins may share an edge
    assert rep.components_dropped >= 3 and 0 < rep.dropped_fraction < 0.05
    assert rep.holes_filled >= 20 and 0.06 < rep.filled_fraction < 0.12
    assert rep.largest_hole_fraction >= 0.05
    e = _errors(mesh, truth)
    assert e["volume"] < 0.01 and e["area"] < 0.03 and e["sphericity"] < 0.02
    assert e["convexity"] < 0.02


def test_ply_normals_are_read_ascii_and_binary(tmp_path):
    from grainshape.io._ply import read_ply

    pts = np.random.default_rng(0).normal(size=(20, 3))
    nrm = pts / np.linalg.norm(pts, axis=1, keepdims=True)
    head = ("ply\nformat ascii 1.0\nelement vertex 20\nproperty float nx\nproperty float x\n"
            "property float y\nproperty float z\nproperty float ny\nproperty uchar red\n"
            "property float nz\nend_header\n")
    rows = "".join(f"{n[0]!r} {p[0]!r} {p[1]!r} {p[2]!r} {n[1]!r} 7 {n[2]!r}\n"
                   for p, n in zip(pts.tolist(), nrm.tolist(), strict=True))
    raw = read_ply((head + rows).encode(), "a.ply")
    assert np.allclose(raw.vertices, pts) and np.allclose(raw.normals, nrm)
    scan = simulate_scan(stones()[0], n_points=500, rng=0)
    path = write_scan_ply(scan, tmp_path / "b.ply")
    from pathlib import Path

    raw = read_ply(Path(path).read_bytes(), path)
    assert np.allclose(raw.normals, scan.normals, atol=1e-6)
    assert np.allclose(raw.vertices, scan.points, atol=1e-5 * np.abs(scan.points).max())


def test_bad_scans_are_refused_naming_the_file(tmp_path):
    rng = np.random.default_rng(1)
    flat = tmp_path / "flat.xyz"
    np.savetxt(flat, np.c_[rng.random((200, 2)), np.zeros(200)])
    with pytest.raises(MeshQualityError, match=re.escape(str(flat)) + ": the points are flat"):
        load_grain(flat)
    three = tmp_path / "three.xyz"
    np.savetxt(three, rng.random((3, 3)))
    with pytest.raises(GrainReadError, match=re.escape(str(three)) + ": .*4"):
        load_grain(three)
    # a torus: the centroid is in the hole, no radial surface describes it
    t = rng.uniform(0, 2 * np.pi, size=(2, 20_000))
    torus = np.c_[(3 + np.cos(t[1])) * np.cos(t[0]), (3 + np.cos(t[1])) * np.sin(t[0]),
                  np.sin(t[1])]
    ring = tmp_path / "torus.xyz"
    np.savetxt(ring, torus + 0.01 * rng.normal(size=torus.shape))
    with pytest.raises(StarShapeError, match=re.escape(str(ring)) + ": .*star-shaped"):
        load_grain(ring)
    # a hole beyond the limit: half of a stone's surface cut away
    cut = simulate_scan(stones()[2], kind="mesh", noise=0.0, cut=0.5, rng=2)
    half = write_scan_ply(cut, tmp_path / "half.ply")
    with pytest.raises(MeshQualityError, match=re.escape(str(half)) + r": has holes over \d\d\.\d%"
                       r" of its surface \(1 holes, the largest \d\d\.\d%\), more than the limit "
                       r"of 10%"):
        load_grain(half)
    # a point cloud with a third of the grain unseen: refused by the same limit
    bottomless = write_scan_ply(simulate_scan(stones()[2], noise=0.005, cut=0.35, rng=2),
                                tmp_path / "bottomless.ply")
    with pytest.raises(MeshQualityError, match=re.escape(str(bottomless)) + r": has no points over "
                       r"\d\d\.\d% of its fitted surface \(the largest gap \d\d\.\d%\), more "
                       r"than the limit of 10%"):
        load_grain(bottomless)
    # the limit is the user's: with --max-hole 0.7 a half stone is closed (and says so) ...
    half0 = write_scan_ply(simulate_scan(stones()[0], kind="mesh", noise=0.0, cut=0.5, rng=0),
                           tmp_path / "half0.ply")
    assert any("holes filled" in n for n in load_grain(half0, max_hole=0.7).notes)
    # ... unless closing it is implausible: stone 2's measured half folds into a sheet of 3 % of
    # the stone's volume, refused whatever the limit
    with pytest.raises(MeshQualityError, match=re.escape(str(half)) + r": the repaired grain is "
                       r"implausible: its volume .* measured surface implies"):
        load_grain(half, max_hole=0.7)


def test_a_batch_goes_on_past_bad_scans_and_parallel_equals_serial(tmp_path):
    d = tmp_path / "scans"
    d.mkdir()
    for i in (0, 1):
        write_scan_ply(simulate_scan(stones()[i], noise=0.005, outliers=0.01, rng=i),
                       d / f"good_{i}.ply")
    write_scan_ply(simulate_scan(stones()[3], kind="mesh", noise=0.0, cut=0.4, rng=3),
                   d / "bottomless.ply")
    np.savetxt(d / "flat.xyz", np.c_[np.random.default_rng(0).random((50, 2)), np.zeros(50)])
    serial = load_grains(d)
    assert [g.name for g in serial.grains] == ["good_0", "good_1"]
    assert sorted(f.path.rsplit("/", 1)[1] for f in serial.failures) == ["bottomless.ply",
                                                                         "flat.xyz"]
    assert [r.name for r in serial.reports] == ["good_0", "good_1"]
    pooled = load_grains(d, jobs=2)
    for a, b in zip(serial.grains, pooled.grains, strict=True):
        assert np.array_equal(a.vertices, b.vertices) and np.array_equal(a.faces, b.faces)
    assert repr(serial.reports) == repr(pooled.reports) and serial.failures == pooled.failures


def test_surface_star_keeps_the_old_path_and_bad_options(tmp_path):
    from grainshape.errors import ParameterError

    with pytest.raises(ParameterError, match="`surface` must be one of auto, star, fit"):
        surface_from_scan(np.zeros((10, 3)), surface="poisson")
    with pytest.raises(ParameterError, match="`max_filled` must be a number in"):
        surface_from_scan(np.zeros((10, 3)), np.zeros((4, 3), int), max_filled=2)
    with pytest.raises(ParameterError, match="`floor` must be"):
        surface_from_scan(np.zeros((10, 3)), floor="maybe")


def test_analyze_writes_scan_report_csv(tmp_path, capsys):
    from grainshape.cli import main

    d = tmp_path / "in"
    d.mkdir()
    write_scan_ply(simulate_scan(stones()[0], noise=0.005, outliers=0.01, rng=0), d / "a.ply")
    write_scan_ply(simulate_scan(stones()[1], kind="mesh", noise=0.0, cut=0.05, holes=10,
                                 debris=2, rng=1), d / "b.ply")
    write_scan_ply(simulate_scan(stones()[2], noise=0.002, floor=True, cut=0.03, rng=2),
                   d / "c.ply")
    np.savetxt(d / "d.xyz", stones()[4].vertices)
    out = tmp_path / "out"
    code = main(["analyze", str(d), "--output", str(out), "--unit", "m", "--directions", "100",
                 "-q"])
    err = capsys.readouterr().err
    assert code == 0
    rows = list(csv.DictReader((out / "scan_report.csv").read_text().splitlines()))
    assert [r["name"] for r in rows] == ["a", "b", "c", "d"]
    by = {r["name"]: r for r in rows}
    assert by["a"]["surface"] == "fit" and int(by["a"]["outliers_removed"]) > 100
    assert by["b"]["surface"] == "mesh+fill" and float(by["b"]["filled_fraction"]) > 0.04
    assert int(by["c"]["floor_points_removed"]) > 1000
    assert by["d"]["kind"] == "points" and int(by["d"]["points"]) == len(stones()[4].vertices)
    assert all(r["non_star_fraction"] != "" for r in rows)
    # stones of 10 to 20 (cm) declared in metres: implausible, said in the file and on stderr
    assert all("implausible" in r["warning"] for r in rows) and err.count("implausible") == 4
    # the report's section of the scans
    from grainshape.scan import scan_report_summary

    section = scan_report_summary(out)
    assert section.title == "Scans" and "4 scans read: 3 point clouds and 1 meshes" in section.text
    assert [row[0] for row in section.rows] == ["a", "b", "c", "d"]
    assert all(r["surface_reason"] for r in rows)
    assert scan_report_summary(tmp_path) is None


def test_closed_mesh_with_a_debris_shell_reports_the_dropped_share():
    from grainshape.scan import subdivide_mesh

    stone = stones()[9]
    v, f = subdivide_mesh(stone.vertices, stone.faces, 0)
    blob = stones()[10].vertices * 0.1 + np.array([100.0, 0.0, 0.0])  # a small closed shell
    verts = np.vstack([v, blob])
    faces = np.vstack([f, stones()[10].faces + len(v)])
    mesh, rep = surface_from_scan(verts, faces, name="two")
    assert rep.surface == "mesh" and rep.components_dropped == 1
    assert 0.0005 < rep.dropped_fraction < 0.005  # (0.1)^3 of another stone's volume
    assert len(mesh.faces) == len(stone.faces)
