"""The README's main command: the whole method on the embedded stones in one go."""

from __future__ import annotations

import csv
import json

import pytest

from grainshape.cli import main
from grainshape.generate import CALIBRATED_OPTIONS

FIGURES = ("directions", "radial_sampling", "energy", "reconstruction_distributions",
           "coefficients", "coefficient_cdf", "progressive_reconstruction", "modes",
           "mode1_grains", "generated_distributions", "original_distributions", "gallery",
           "dem_view")


def _no_constant(name):
    raise ValueError(f"non-standard JSON constant {name}")


@pytest.mark.slow
def test_demo_writes_every_table_figure_and_the_report(tmp_path, capsys):
    out = tmp_path / "demo"
    code = main(["demo", "--output", str(out), "--count", "300", "--sizes", "300",
                 "--directions", "100", "--seed", "2"])
    printed = capsys.readouterr().out
    assert code == 0
    # summary tables of the three steps, and where the results are
    for text in ("grains read: 132", "star-shaped from the centroid", "POD shape model",
                 "Reconstruction at POD error thresholds", "KS p-values, generated vs real",
                 "Held-out check", "Generator variants", f"open the report: {out}"):
        assert text in printed, text
    # what ran is what is told: the generator of every set with every option (the default
    # preset, calibrated), the oracle beside the held-out tests, the default among the variants
    assert ("Generator of the sets: copula=gaussian, marginal=exact, modes=" in printed
            and "normalize=mean_radius, transform=log" in printed
            and "calibrate=" + ",".join(CALIBRATED_OPTIONS["calibrate"]) in printed)
    assert "oracle pvalue" in printed and "perfect copy of the" in printed
    variants = printed.split("Generator variants")[1]
    assert ("gaussian/exact [mean_radius, log, calibrate="
            + "+".join(CALIBRATED_OPTIONS["calibrate"]) + "] (default)") in variants
    for stem in FIGURES:
        assert (out / "figures" / f"{stem}.png").stat().st_size > 10_000, stem
    with open(out / "generated" / "properties.csv", newline="") as handle:
        assert len(list(csv.DictReader(handle))) == 300
    report = json.loads((out / "validation.json").read_text())
    assert report["sizes"] == [300]
    for path in out.rglob("*.json"):          # every JSON file is strict JSON (no NaN, Infinity)
        json.loads(path.read_text(), parse_constant=_no_constant)
    assert report["settings"]["generator_options"]["calibrate"] == list(CALIBRATED_OPTIONS["calibrate"])
    assert report["heldout"]["oracle_vs_test_exact"]["rows"]
    html = (out / "report.html").read_text()
    names = CALIBRATED_OPTIONS["calibrate"]
    assert ("candidates kept by the descriptor calibration of "
            f"{', '.join(names[:-1])} and {names[-1]} on the analysed" in html)
    assert "Every option: copula=gaussian" in html
    assert html.count("<img") >= len(FIGURES)
    assert "report-status" in html and "http://" not in html.replace("http://www.w3.org", "")
    assert (out / "grainshape-config.toml").is_file()
    # written into a staging folder, the result names where it landed, never the staging folder
    assert ".grainshape-staging" not in html and str(out) in html
    assert json.loads((out / "manifest.json").read_text())["kind"] == "demo"
