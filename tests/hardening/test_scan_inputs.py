"""Hostile scans through the command line: repairs that would be implausible, clouds of two
grains, floors kept or cut where there is none.

Every case asserts the exit code, the message (the file named, the reason), that nothing is
half-written (a refused run leaves no output folder and no staging folder beside it) and that no
traceback, no Python warning and no "unexpected" bug form is printed. The scans are simulated
from real stones (seeded), and the volumes are checked against the whole stones they were cut
from.
"""

from __future__ import annotations

import csv
import re
import warnings
from pathlib import Path

import numpy as np
import pytest

from grainshape.cli import main
from grainshape.datasets import write_stones
from grainshape.io import MIN_MEASURED_SPHERICITY, check_repaired_volume, load_grain
from grainshape.io._check import volume_centroid
from grainshape.scan import simulate_scan, write_scan_ply


def _volume(mesh) -> float:
    return float(volume_centroid(np.asarray(mesh.vertices), np.asarray(mesh.faces))[0])


@pytest.fixture(scope="module")
def scans(tmp_path_factory):
    """name -> path of each hostile scan, and "whole" -> the volumes of the stones cut."""
    root = tmp_path_factory.mktemp("scans")
    stones = [load_grain(p) for p in write_stones(root / "stones") if p.suffix == ".obj"][:3]
    out = {}
    # the lower half of stone 2 not scanned: closing it folds the measured half flat
    out["half"] = write_scan_ply(simulate_scan(stones[2], kind="mesh", cut=0.5, noise=0.002,
                                               rng=2), root / "half.ply")
    # ... while stone 0 without its lower half closes to a plausible grain
    out["half_ok"] = write_scan_ply(simulate_scan(stones[0], kind="mesh", cut=0.5, noise=0.002,
                                                  rng=0), root / "half_ok.ply")
    # two equal grains side by side in one cloud
    pts = simulate_scan(stones[0], n_points=8000, rng=1).points
    two = np.vstack([pts, pts + [3 * np.ptp(pts[:, 0]), 0.0, 0.0]])
    out["two"] = root / "two.xyz"
    np.savetxt(out["two"], two)
    # a grain on a floor that fills 98 % of the cloud
    grain = simulate_scan(stones[0], n_points=5000, noise=0.001, rng=0).points
    rng = np.random.default_rng(0)
    size = float(np.ptp(grain, axis=0).max())
    c = grain.mean(axis=0)
    xy = c[:2] + rng.uniform(-15, 15, (200_000, 2)) * size
    xy = xy[np.hypot(*(xy - c[:2]).T) > 0.6 * size]
    floor = np.column_stack([xy, np.full(len(xy), grain[:, 2].min())])
    out["big_floor"] = root / "big_floor.xyz"
    np.savetxt(out["big_floor"], np.vstack([grain, floor]))
    # a grain without a floor, and one on a floor whose lower 15 % was not seen
    out["no_floor"] = write_scan_ply(simulate_scan(stones[0], n_points=20_000, rng=0),
                                     root / "no_floor.ply")
    out["deep_floor"] = write_scan_ply(simulate_scan(stones[1], n_points=20_000, floor=True,
                                                     cut=0.15, rng=1), root / "deep_floor.ply")
    out["whole"] = {"half": _volume(stones[2]), "half_ok": _volume(stones[0]),
                    "two": _volume(stones[0]), "no_floor": _volume(stones[0])}
    return out


def _run(argv, capsys):
    """(exit code, stderr) of ``argv``; asserts that no traceback, no bug form and no Python
    warning is printed."""
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        code = main([str(a) for a in argv])
    err = capsys.readouterr().err
    assert "Traceback" not in err and "unexpected" not in err, err
    assert "Warning" not in err, err
    shown = [w for w in caught if not issubclass(w.category, (DeprecationWarning,
                                                              PendingDeprecationWarning))
             or "grainshape" in str(w.filename)]
    assert not shown, [str(w.message) for w in shown]
    return code, err


def _nothing_written(out: Path):
    assert not out.exists(), "an output was written"
    assert not [p.name for p in out.parent.iterdir() if ".grainshape" in p.name]


def _csv(path: Path) -> list[dict]:
    with open(path, newline="") as handle:
        return list(csv.DictReader(handle))


def _scan_report(folder: Path) -> list[dict]:
    return _csv(folder / "scan_report.csv")


#: refused scans: name -> (argv after the file, the message's reason as a regex)
REFUSED = {
    "export_half_max_hole_1": (["export", "--max-hole", "1", "--format", "obj"],
                               r"half\.ply: the repaired grain is implausible: its volume .* of "
                               r"the .* its measured surface implies \(sphericity 0\.\d+ against "
                               r"the measured area, below 0\.25\), with \d+% of its surface filled"),
    "analyze_half_max_hole_1": (["analyze", "--max-hole", "1", "--directions", "60"],
                                r"half\.ply: the repaired grain is implausible"),
    "export_big_floor_keep": (["export", "--floor", "keep"],
                              r"big_floor\.xyz: 98% of the points lie on one plane, a floor or "
                              r"turntable kept by --floor keep: it dominates the cloud .* use "
                              r"--floor remove"),
    "analyze_big_floor_keep": (["analyze", "--floor", "keep", "--directions", "60"],
                               r"big_floor\.xyz: .* kept by --floor keep"),
    "export_deep_floor": (["export"],
                          r"deep_floor\.ply: has no points over .* \(--max-hole\), after \d+ of "
                          r"\d+ points \(\d+\.\d%\) were cut as a floor \(--floor auto\)"),
    "export_deep_floor_remove": (["export", "--floor", "remove"],
                                 r"deep_floor\.ply: .* were cut as a floor \(--floor remove\)"),
}


@pytest.mark.parametrize("name", REFUSED)
def test_hostile_scan_is_refused_by_name_with_the_reason(name, scans, tmp_path, capsys):
    argv, message = REFUSED[name]
    scan = next(k for k in ("half", "big_floor", "deep_floor") if f"_{k}_" in f"_{name}_")
    out = tmp_path / "out"
    code, err = _run([argv[0], scans[scan], *argv[1:], "-o", out], capsys)
    assert code == 1 and re.search(message, err), err
    assert "the points are flat" not in err, err
    _nothing_written(out)


def test_half_mesh_closed_plausibly_is_kept(scans, tmp_path, capsys):
    # the rule refuses the fold, not every large repair: stone 0's upper half closes to 61 % of
    # the whole stone, and is written
    out = tmp_path / "out"
    code, err = _run(["export", scans["half_ok"], "--max-hole", "1", "--format", "obj", "-o",
                      out, "-q"], capsys)
    assert code == 0, err
    ratio = _volume(load_grain(out / "half_ok.obj")) / scans["whole"]["half_ok"]
    assert 0.4 < ratio < 1.0, ratio


@pytest.mark.parametrize("command", ["analyze", "export"])
def test_cloud_of_two_grains_warns_by_default(command, scans, tmp_path, capsys):
    out = tmp_path / "out"
    extra = ["--directions", "60"] if command == "analyze" else []
    code, err = _run([command, scans["two"], *extra, "-o", out], capsys)
    assert code == 0, err
    assert re.search(r"warning: \S*two\.xyz: kept the largest of 2 groups of points: 8000 of "
                     r"16000 points \(50\.0%, more than 10%\) dropped as debris", err), err
    if command == "analyze":
        (row,) = _scan_report(out)
        assert "kept the largest of 2 groups of points" in row["warning"]
        assert int(row["debris_points_removed"]) == 8000 and float(row["dropped_fraction"]) == 0.5
        # the grain kept is one of the two, whole
        volume = float(_csv(out / "properties.csv")[0]["volume"])
        assert abs(volume / scans["whole"]["two"] - 1) < 0.03


def test_floor_remove_without_a_floor_cuts_nothing(scans, tmp_path, capsys):
    out = tmp_path / "out"
    code, err = _run(["analyze", scans["no_floor"], "--floor", "remove", "--directions", "60",
                      "-o", out, "-q"], capsys)
    assert code == 0, err
    (row,) = _scan_report(out)
    assert int(row["floor_points_removed"]) == 0
    volume = float(_csv(out / "properties.csv")[0]["volume"])
    assert abs(volume / scans["whole"]["no_floor"] - 1) < 0.03


def test_repaired_volume_rule_on_closed_forms():
    from grainshape.errors import MeshQualityError
    from grainshape.io._fit import geodesic_sphere

    v, f = geodesic_sphere(3)[:2]
    v = np.asarray(v, float)
    area = float(0.5 * np.linalg.norm(np.cross(v[f[:, 1]] - v[f[:, 0]], v[f[:, 2]] - v[f[:, 0]]),
                                      axis=1).sum())
    # a ball, measured whole or over its upper half only: plausible
    check_repaired_volume(v, f, area, 0.0, "ball")
    check_repaired_volume(v, f, area / 2, 0.5, "ball")
    # the ball squashed 200 times: its area is about the half ball's, its volume 1/200 of the
    # ball's: the sphericity against that area is 2 (1/200)^(2/3) = 0.07, below the limit
    flat = v * [1.0, 1.0, 1 / 200]
    assert 2 * (1 / 200) ** (2 / 3) < MIN_MEASURED_SPHERICITY
    with pytest.raises(MeshQualityError, match=r"sheet: the repaired grain is implausible"):
        check_repaired_volume(flat, f, area / 2, 0.5, "sheet")
