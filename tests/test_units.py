"""The one length-unit table: factors, spellings, and every consumer accepting what is read."""

import json

import numpy as np
import pytest

from grainshape.errors import ParameterError
from grainshape.export import export_rigid_bodies, rigid_bodies, write_mesh, write_yade
from grainshape.export._common import si_scale
from grainshape.geometry import descriptors
from grainshape.io import load_grain, load_scan
from grainshape.mesh import TriangleMesh
from grainshape.scan import plausible_size_warning
from grainshape.specimen import sieve_size, unit_to_mm
from grainshape.units import LENGTH_UNITS, find_unit, known_units, metres_per, mm_per

#: the definitions, written independently of the table: SI prefixes, 1 in = 25.4 mm, 1 ft = 12 in
EXACT_MM = {"nm": 1e-6, "um": 1e-3, "mm": 1.0, "cm": 10.0, "dm": 100.0, "m": 1000.0,
            "in": 25.4, "ft": 12 * 25.4}


def _box(a, b, c, unit):
    v = np.array([[x, y, z] for x in (0, a) for y in (0, b) for z in (0, c)], dtype=float)
    f = np.array([[0, 1, 3], [0, 3, 2], [4, 6, 7], [4, 7, 5], [0, 4, 5], [0, 5, 1],
                  [2, 3, 7], [2, 7, 6], [0, 2, 6], [0, 6, 4], [1, 5, 7], [1, 7, 3]])
    return TriangleMesh(v, f, name="box", unit=unit)


def test_factors_are_the_definitions_and_mm_and_metres_agree():
    assert set(LENGTH_UNITS) == set(EXACT_MM)
    for name, unit in LENGTH_UNITS.items():
        assert unit.name == name == unit.spellings[0]
        assert unit.mm == pytest.approx(EXACT_MM[name], rel=1e-15)
        assert unit.metres == pytest.approx(EXACT_MM[name] / 1000, rel=1e-15)
        assert mm_per(name) == unit.mm and metres_per(name) == unit.metres
    # the metre factors are the decimal literals, not products off by a last bit
    assert metres_per("cm") == 0.01 and metres_per("in") == 0.0254 and metres_per("um") == 1e-6


def test_spellings_are_unique_and_matched_without_case_or_blanks():
    spellings = [s for u in LENGTH_UNITS.values() for s in u.spellings]
    assert len(spellings) == len(set(spellings))
    assert all(s == s.lower() for s in spellings)
    for text, name in [(" MM ", "mm"), ("µm", "um"), ("μm", "um"), ("Microns", "um"),
                       ("Inches", "in"), ("FEET", "ft"), ("metre", "m"), ("CM", "cm")]:
        assert find_unit(text).name == name
    assert find_unit("") is None and find_unit(None) is None and find_unit("furlong") is None


def test_round_trips_between_units_keep_a_length():
    length_mm = 31.5
    for a in LENGTH_UNITS:
        for b in LENGTH_UNITS:
            in_a = length_mm / mm_per(a)
            in_b = in_a * mm_per(a) / mm_per(b)
            assert in_b * mm_per(b) == pytest.approx(length_mm, rel=1e-14)
            assert in_a * metres_per(a) == pytest.approx(length_mm * 1e-3, rel=1e-14)


@pytest.mark.parametrize("bad", ["furlong", "", "mmm"])
def test_refusals_name_the_unit_and_the_known_ones(bad):
    with pytest.raises(ParameterError) as err:
        mm_per(bad, what="the grains of x.ply")
    text = str(err.value)
    assert repr(bad) in text and "the grains of x.ply" in text and known_units() in text
    if bad:
        with pytest.raises(ParameterError, match=f"{bad!r}.*give `scale`"):
            si_scale([_box(1, 1, 1, bad)], None)
    else:                     # grains of unknown unit are written as they are...
        assert si_scale([_box(1, 1, 1, bad)], None) == 1.0
    with pytest.raises(ParameterError, match=f"{bad!r}.*give `scale`"):
        rigid_bodies([_box(1, 1, 1, bad)], density=2700.0, frame="file")  # ...but have no mass
    with pytest.raises(ParameterError, match=repr(bad)):
        unit_to_mm(bad)


def test_a_grain_read_in_inches_goes_through_export_and_sieve(tmp_path):
    """A 2 x 3 x 4 inch box written and read back in inches: the sieve size (3 in = 76.2 mm,
    the middle dimension of a box), the mass and the SI export all use 25.4 mm per inch."""
    box = _box(2.0, 3.0, 4.0, "in")
    path = write_mesh(box, tmp_path / "box.ply")
    grain = load_grain(path)
    assert grain.unit == "in"
    _, report = load_scan(path)
    assert report.warning == ""                      # 3 in is a plausible grain
    # sieve: in the file's unit, then in mm through the registry
    assert sieve_size(grain) == pytest.approx(3.0, rel=1e-6)
    d = descriptors([grain], extra=("mass", "sieve_size"), parameters={"density": 2700.0})
    assert d.sieve_size[0] == pytest.approx(76.2, rel=1e-6)
    volume_m3 = 24.0 * 0.0254 ** 3
    assert d.mass[0] == pytest.approx(2700.0 * volume_m3, rel=1e-12)
    # export: the SI scale and rigid-body data (mass, moments) in metres
    assert si_scale([grain], None) == 0.0254
    rb = rigid_bodies([grain], density=2700.0, frame="file")
    assert rb.mass[0] == pytest.approx(2700.0 * volume_m3, rel=1e-12)
    a, b, c = 2 * 0.0254, 3 * 0.0254, 4 * 0.0254
    m = rb.mass[0]
    np.testing.assert_allclose(rb.moments[0], sorted([m * (b * b + c * c) / 12,
                                                      m * (a * a + c * c) / 12,
                                                      m * (a * a + b * b) / 12]), rtol=1e-12)
    # through the YADE file (written in metres) and read back: the same mass
    folder = tmp_path / "yade"
    folder.mkdir()
    write_yade([grain], folder / "grains_yade.txt")
    written = export_rigid_bodies(folder, "yade", [grain], density=2700.0)
    data = json.loads(next(p for p in written.values() if p.suffix == ".json").read_text())
    assert data["bodies"][0]["mass_kg"] == pytest.approx(2700.0 * volume_m3, rel=1e-9)


def test_the_scan_size_check_knows_every_unit():
    assert plausible_size_warning(3.0, "in") == ""
    assert plausible_size_warning(3.0, "ft") == ""
    assert "implausible" in plausible_size_warning(3.0, "nm")        # 3 nm is no grain
    assert "implausible" in plausible_size_warning(30.0, "ft")       # 9 m neither
    assert plausible_size_warning(3.0, "furlong") == ""              # unknown: no check


def test_grainshape_sieve_reads_inches_from_the_file_header(tmp_path, capsys):
    import csv

    from grainshape.cli import main

    folder = tmp_path / "grains"
    folder.mkdir()
    for i, dims in enumerate([(2.0, 3.0, 4.0), (1.0, 1.5, 2.5)]):
        write_mesh(_box(*dims, "in").with_(name=f"box{i}"), folder / f"box{i}.ply")
    assert main(["sieve", str(folder), "--output", str(tmp_path / "out"), "-q"]) == 0
    assert capsys.readouterr().err == ""
    with open(tmp_path / "out" / "sieve_sizes.csv", newline="") as handle:
        rows = list(csv.DictReader(handle))
    # the middle dimension of a box, in mm: 3 in and 1.5 in
    assert [float(r["sieve_size_mm"]) for r in rows] == pytest.approx([76.2, 38.1], rel=1e-6)
    assert float(rows[0]["volume_mm3"]) == pytest.approx(24.0 * 25.4 ** 3, rel=1e-12)
