"""The study report compares generated grains with the ORIGINAL meshes first, the radial meshes
beside, and shows the DEM view; parsed from the HTML (content, not pixels)."""

from __future__ import annotations

import csv
import html
import re

import numpy as np
import pytest

from grainshape import commands
from grainshape.validate import compare_sets


def _tables(page: str) -> list[tuple[str, list[str], list[list[str]]]]:
    """(caption, header cells, body rows) of every table of the page."""
    out = []
    for body in re.findall(r"<table[^>]*>(.*?)</table>", page, re.S):
        cap = re.search(r"<caption>(.*?)</caption>", body, re.S)
        rows = [[html.unescape(re.sub(r"<[^>]+>", "", c)).strip()
                 for c in re.findall(r"<t[hd][^>]*>(.*?)</t[hd]>", r, re.S)]
                for r in re.findall(r"<tr[^>]*>(.*?)</tr>", body, re.S)]
        out.append((html.unescape(cap.group(1)) if cap else "", rows[0], rows[1:]))
    return out


@pytest.fixture(scope="module")
def run(tmp_path_factory):
    from grainshape.datasets import stones

    tmp = tmp_path_factory.mktemp("study-report")
    originals = list(stones())[:10]
    analysis = commands.analyze(originals, directions=100, compare=False)
    commands.write_analysis(analysis, tmp / "a")
    generation = commands.generate(tmp / "a" / "model.npz", count=60, seed=4,
                                   output=tmp / "g", fmt="none")
    # two seeds of one set's mechanical results (as grainshape mechanics writes them)
    for seed, angle in enumerate((31.0, 35.0)):
        run_dir = tmp / "mech" / f"real_s{seed}_repose_liggghts"
        run_dir.mkdir(parents=True)
        (run_dir / "mechanics.csv").write_text(
            "test,engine,measure,value,unit,seed\n"
            f"repose,liggghts,angle_of_repose,{angle},deg,{seed}\n")
    path = commands.report(tmp / "a", output=tmp / "a" / "report.html", analysis=analysis,
                           generation=generation, originals=originals, angularity=12, dem=20,
                           mechanics=[tmp / "mech"])
    return analysis, generation, path


def test_originals_first_radial_beside(run):
    analysis, generation, path = run
    page = path.read_text()
    (caption, header, rows), = [t for t in _tables(page) if "ORIGINAL meshes" in t[0]]
    assert header == ["descriptor", "n generated", "median generated", "original meshes: median",
                      "original meshes: D", "original meshes: p", "radial meshes: median",
                      "radial meshes: D", "radial meshes: p"]
    names = [r[0] for r in rows]
    assert names[:3] == ["area", "volume", "mean_radius"] and names[-1] == "angularity"
    # the numbers are the KS tests against the exact properties of the original meshes
    ks = compare_sets(analysis.dataset.properties, generation.table,
                      descriptors=[n for n in names if n != "angularity"])
    for r in rows[:-1]:
        row = ks.row(r[0])
        assert float(r[4]) == pytest.approx(row.statistic, rel=1e-3)
        assert float(r[3]) == pytest.approx(row.real_median, rel=1e-3)
        assert r[1] == "60"
    assert rows[-1][1] == "12"                      # angularity on the first 12 grains
    assert "Angularity on the first 12 generated grains" in caption
    # the originals' table comes before the DEM view, the figures of both are in
    assert page.index("ORIGINAL meshes") < page.index("DEM view</h2>")
    for alt in ("Every descriptor of the 10 real stones' original meshes",
                "the original scans, principal frame", "Convex hulls reduced to 16, 32, 64"):
        assert alt in html.unescape(page)


def test_dem_view_table_and_csv(run):
    _, _, path = run
    (caption, header, rows), = [t for t in _tables(path.read_text())
                                if t[0].startswith("Convex hulls")]
    assert header[1::2] == ["p 16 vertices", "p 32 vertices", "p 64 vertices"]
    assert "20 generated grains" in caption and "10 real stones" in caption
    with open(path.parent / "dem_view.csv", newline="") as handle:
        table = list(csv.DictReader(handle))
    by = {(r["vertices"], r["descriptor"]): r for r in table}
    for r in rows:
        for b, cell in zip((16, 32, 64), r[1::2], strict=True):
            assert float(cell) == pytest.approx(float(by[(str(b), r[0])]["pvalue"]), rel=1e-3)
    assert {r["n_real"] for r in table} == {"10"} and {r["n_other"] for r in table} == {"20"}
    assert np.all([0.0 <= float(r["pvalue"]) <= 1.0 for r in table])


def test_mechanics_section_last_with_the_seeds_as_mean_and_sd(run):
    page = run[2].read_text()
    (caption, header, rows), = [t for t in _tables(page) if "DEM tests" in t[0]]
    assert header == ["test", "engine", "measure", "unit", "real_repose_liggghts"]
    # mean 33, s.d. 2.83 over the two seeds
    assert rows == [["repose", "liggghts", "angle_of_repose", "deg", "33 ± 2.8 (2)"]]
    assert page.index("DEM view</h2>") < page.index("Mechanics</h2>")
