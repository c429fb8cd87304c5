"""The descriptor registry: one entry (and its compute function) is all a new descriptor needs."""

from __future__ import annotations

import csv

import numpy as np
import pytest

from grainshape import ParameterError, commands
from grainshape.datasets import stones
from grainshape.geometry import (
    DESCRIPTORS,
    Descriptor,
    dependence_descriptors,
    descriptor_names,
    descriptors,
    ks_descriptors,
    optional_descriptors,
    property_columns,
    radial_properties,
    register_descriptor,
    summary_descriptors,
)
from grainshape.plot._style import unit_label
from grainshape.sphere import fibonacci


def _compactness(m):
    """36 pi V^2 / A^3 (1 for a sphere): a test-local descriptor, equal to sphericity^3."""
    return 36.0 * np.pi * m.volume ** 2 / m.area ** 3


COMPACTNESS = Descriptor("compactness", "Compactness", "K", 0, "36 pi V^2 / A^3",
                         needs=("volume", "area"), compute=_compactness, ks=8, summary=True)


@pytest.fixture
def extra(monkeypatch):
    monkeypatch.setitem(DESCRIPTORS, "compactness", COMPACTNESS)
    return COMPACTNESS


def _rows(path):
    with open(path, newline="", encoding="utf-8") as handle:
        return list(csv.reader(handle))


def test_registry_entries_are_complete():
    for d in DESCRIPTORS.values():
        assert d.label and d.definition and d.sources
        assert d.unit_dimension in ("1", "length", "length^2", "length^3")
        assert (d.compute is None) == (d.sources == ("sampling",))
    assert DESCRIPTORS["volume"].unit("cm") == "cm^3" and DESCRIPTORS["sphericity"].unit("cm") == ""
    assert DESCRIPTORS["sphericity"].basic and not DESCRIPTORS["convexity"].basic


def test_register_refuses_duplicates_and_bad_entries():
    with pytest.raises(ParameterError, match="'volume' is already registered"):
        register_descriptor(DESCRIPTORS["volume"])
    with pytest.raises(ParameterError, match="`needs` must be among"):
        Descriptor("x", "X", "", 0, "x", needs=("frames",), compute=lambda m: m.volume)
    with pytest.raises(ParameterError, match="`compute` is required"):
        Descriptor("x", "X", "", 0, "x")


def test_extra_descriptor_in_geometry_tables(extra, unit_sphere, cube):
    assert descriptor_names("radial")[-1] == "compactness"
    assert property_columns()[-1] == "compactness"
    assert ks_descriptors()[-1] == "compactness" and "compactness" in summary_descriptors()
    mesh = descriptors([unit_sphere, cube])
    np.testing.assert_allclose(mesh.compactness, mesh.sphericity ** 3, rtol=1e-12)
    np.testing.assert_allclose(mesh.table()["compactness"][1], np.pi / 6, rtol=1e-12)  # cube
    ds = fibonacci(200)
    r = np.random.default_rng(3).uniform(0.8, 1.2, (5, 200))
    rad = radial_properties(r, ds, descriptors="basic")       # volume and area only: basic
    assert "compactness" in rad.computed and np.isnan(rad.convexity).all()
    np.testing.assert_allclose(rad.table()["compactness"], rad.sphericity ** 3, rtol=1e-12)
    assert unit_label("compactness", "cm") == "Compactness $K$ [-]"


def test_extra_descriptor_flows_into_files_and_ks_tables(extra, tmp_path):
    """One registry entry reaches properties.csv (real and generated), the reconstruction
    study, the KS validation and the printed summary, without another edit."""
    analysis = commands.analyze(stones()[:6], directions=100, compare=False)
    files = commands.write_analysis(analysis, tmp_path / "a")
    rows = _rows(files["properties.csv"])
    assert rows[0][-1] == "compactness" and len(rows) == 7
    sph = np.array([float(x) for x in (row[rows[0].index("sphericity")] for row in rows[1:])])
    np.testing.assert_allclose([float(row[-1]) for row in rows[1:]], sph ** 3, rtol=1e-12)
    assert "compactness" in analysis.study.descriptors
    gen = commands.generate(files["model.npz"], count=40, seed=1, output=tmp_path / "g",
                            fmt="none")
    assert _rows(gen.files["properties.csv"])[0][-1] == "compactness"
    assert [r[0] for r in commands.property_summary(gen.table)][-1] == "compactness"
    val = commands.validate(tmp_path / "a", generated=tmp_path / "g", output=tmp_path / "v")
    ks = _rows(val.files["validation.csv"])
    assert [r[1] for r in ks[1:] if r[0] == "real radial meshes"][-1] == "compactness"
    assert [r[1] for r in ks[1:] if r[0] == "real original meshes"][-1] == "compactness"


# --------------------------------------------------------------------------------------------
# opt-in descriptors (Descriptor(default=False)): computed and written only when asked for


def _hull_count(m):
    """Vertices per grain: a test-local opt-in descriptor (counted, so its calls show)."""
    _hull_count.calls += 1
    return np.array([float(len(p)) for p in m.points()])


_hull_count.calls = 0
COUNT = Descriptor("vertex_count", "Vertices", "", 0, "number of vertices",
                   compute=_hull_count, ks=9, summary=True, dependence=True, default=False)


@pytest.fixture
def opt_in(monkeypatch):
    monkeypatch.setitem(DESCRIPTORS, "vertex_count", COUNT)
    _hull_count.calls = 0
    return COUNT


def test_opt_in_descriptor_absent_by_default_present_when_asked(opt_in, cube):
    assert "vertex_count" in optional_descriptors()
    for select in (property_columns, ks_descriptors, summary_descriptors,
                   dependence_descriptors, lambda **kw: descriptor_names("mesh", **kw)):
        assert "vertex_count" not in select()
        assert select(extra=("vertex_count",))[-1] == "vertex_count"
    assert property_columns(extra=True)[-4:] == ("mass", "sieve_size", "angularity",
                                                 "vertex_count")
    with pytest.raises(ParameterError, match="`extra` must name registered descriptors"):
        property_columns(extra=("nope",))
    # not computed unless asked for: the default tables never call it
    assert "vertex_count" not in descriptors([cube]).table() and _hull_count.calls == 0
    ds = fibonacci(120)
    r = np.random.default_rng(1).uniform(0.9, 1.1, (3, 120))
    assert "vertex_count" not in radial_properties(r, ds).table()
    assert "vertex_count" not in radial_properties(r, ds, descriptors="basic").table()
    assert _hull_count.calls == 0
    table = radial_properties(r, ds, descriptors=("all", "vertex_count")).table()
    assert list(table)[-1] == "vertex_count" and np.all(table["vertex_count"] == 120)
    assert descriptors([cube], extra=("vertex_count",)).vertex_count[0] == len(cube.vertices)


def test_mass_and_sieve_size_closed_forms(cube):
    """Cube of side 2 cm: mass density * 8e-6 m^3; it passes a square of its side (20 mm),
    no smaller (a square holding a projection has at least its area, >= the face's)."""
    assert {"mass", "sieve_size"} <= set(optional_descriptors())
    assert not {"mass", "sieve_size"} & set(property_columns())
    assert DESCRIPTORS["mass"].unit("cm") == "kg" and DESCRIPTORS["sieve_size"].unit("m") == "mm"
    cm = cube.with_(unit="cm")
    d = descriptors([cm, cm.with_(vertices=cm.vertices * 1.5)], extra=("mass", "sieve_size"),
                    parameters={"density": 2650.0})
    np.testing.assert_allclose(d.mass, 2650.0 * np.array([8.0, 27.0]) * 1e-6, rtol=1e-12)
    np.testing.assert_allclose(d.sieve_size, [20.0, 30.0], rtol=1e-6)
    assert list(d.table())[-2:] == ["mass", "sieve_size"]
    with pytest.raises(ParameterError, match="needs the parameter `density`"):
        descriptors([cm], extra=("mass",))
    with pytest.raises(ParameterError, match="length unit"):
        descriptors([cube], extra=("sieve_size",))          # no unit: no millimetres


def test_opt_in_descriptors_flow_into_the_specimen_csv(opt_in, tmp_path):
    """The specimen's properties.csv: the default columns, then the registry's mass (kg) and
    sieve_size (mm), then unit; another opt-in descriptor stays out of it and of the
    analysis' properties.csv."""
    from grainshape.commands import specimen

    analysis = commands.analyze(stones()[:6], directions=100, compare=False)
    files = commands.write_analysis(analysis, tmp_path / "a")
    assert "vertex_count" not in _rows(files["properties.csv"])[0]
    grading = tmp_path / "g.csv"
    grading.write_text("sieve_mm,passing_percent\n31.5,0\n40,40\n50,100\n")
    run = specimen(tmp_path / "a", grading, output=tmp_path / "s", density=2650.0, count=6,
                   fmt="none", seed=3)
    rows = _rows(run.files["properties.csv"])
    assert rows[0] == ["name", *property_columns(), "mass", "sieve_size", "unit"]
    col = {k: np.array([r[i] for r in rows[1:]]) for i, k in enumerate(rows[0])}
    assert set(col["unit"]) == {"cm"}
    volume = col["volume"].astype(float)                                  # cm^3
    np.testing.assert_allclose(col["mass"].astype(float), 2650.0 * volume * 1e-6, rtol=1e-12)
    np.testing.assert_allclose(col["sieve_size"].astype(float), run.specimen.sieve_size_mm,
                               rtol=1e-15)
    assert np.all((col["sieve_size"].astype(float) > 31.5) & (col["sieve_size"].astype(float) <= 50))
    assert _hull_count.calls == 0
