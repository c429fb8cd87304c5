"""Specimens of the real grains themselves (``specimen(..., source="originals")``)."""

import csv

import numpy as np
import pytest

from grainshape.commands import specimen
from grainshape.datasets import stones
from grainshape.errors import MeshQualityError, ParameterError
from grainshape.geometry import mass_properties
from grainshape.mesh import TriangleMesh
from grainshape.specimen import (
    draw_originals,
    grading_of,
    read_grading,
    sieve_size,
    sieve_sizes,
)

GRADING = "sieve_mm,passing_percent\n22.4,0\n31.5,12\n40,45\n50,88\n63,100\n"


@pytest.fixture(scope="module")
def real():
    grains = stones()[:10]
    return grains, sieve_sizes(grains) * 10.0          # cm -> mm


@pytest.fixture(scope="module")
def grading(tmp_path_factory):
    path = tmp_path_factory.mktemp("g") / "ballast.csv"
    path.write_text(GRADING)
    return path


def test_grains_are_the_real_ones_turned_and_scaled_to_the_grading(real, grading):
    grains, s = real
    g = read_grading(grading)
    sp = draw_originals(grains, g, density=2700, mass=12.0, rng=4, sieve_sizes_mm=s)
    assert sp.source == "originals" and sp.radii is None
    assert len(sp.meshes) > len(grains)                  # drawn with replacement
    assert np.allclose(sp.passing, g.passing, atol=1.0)
    assert sp.total_mass == pytest.approx(12.0, rel=0.01)
    v = np.asarray(mass_properties(sp.meshes).volume)
    v0 = np.asarray(mass_properties(grains).volume)[sp.original_index]
    scale = (v / v0) ** (1 / 3)
    for i in range(6):                                   # an independent sieve measurement
        m = sp.meshes[i]
        assert sieve_size(m.vertices) * 10 == pytest.approx(sp.sieve_size_mm[i], rel=2e-3)
        # a rigid motion and a scale of the real grain: same pairwise distances / scale
        o = grains[int(sp.original_index[i])].vertices
        d = np.linalg.norm(m.vertices[::50, None] - m.vertices[None, ::50], axis=2)
        d0 = np.linalg.norm(o[::50, None] - o[None, ::50], axis=2)
        assert np.allclose(d / scale[i], d0, rtol=1e-9, atol=1e-9)
    assert np.allclose(sp.mass_kg, 2700 * v * 1e-6, rtol=1e-9)
    # the orientations are random: two copies of one real grain are turned differently
    k = np.bincount(sp.original_index)
    twin = np.flatnonzero(sp.original_index == int(np.argmax(k)))[:2]
    a, b = (sp.meshes[j].vertices / scale[j] for j in twin)
    assert not np.allclose(a, b, atol=1e-3)


def test_same_seed_same_specimen_and_another_seed_another(real, grading):
    grains, s = real
    g = read_grading(grading)
    one = draw_originals(grains, g, density=2700, count=40, rng=1, sieve_sizes_mm=s)
    two = draw_originals(grains, g, density=2700, count=40, rng=1, sieve_sizes_mm=s)
    other = draw_originals(grains, g, density=2700, count=40, rng=2, sieve_sizes_mm=s)
    assert len(one.meshes) == 40
    assert np.array_equal(one.original_index, two.original_index)
    assert all(np.array_equal(a.vertices, b.vertices)
               for a, b in zip(one.meshes, two.meshes, strict=True))
    assert not np.array_equal(one.sieve_size_mm, other.sieve_size_mm)


def test_conditional_classes_take_real_grains_of_their_relative_size(real, grading):
    grains, s = real
    g = grading_of(grading)
    sp = draw_originals(grains, g, density=2700, count=60, rng=0, sieve_sizes_mm=s)
    # the smallest class draws from the smaller real grains, the largest from the larger
    low = s[sp.original_index[sp.size_class == sp.size_class.min()]]
    high = s[sp.original_index[sp.size_class == sp.size_class.max()]]
    assert np.median(low) < np.median(high)
    ind = draw_originals(grains, g, density=2700, count=60, rng=0, sieve_sizes_mm=s,
                         shapes="independent")
    assert len(ind.meshes) == 60


def test_bad_grains_are_refused(real, grading):
    grains, _ = real
    g = grading_of(grading)
    with pytest.raises(ParameterError, match="two or more"):
        draw_originals(grains[:1], g, density=2700, count=10)
    mixed = [grains[0], grains[1].with_(unit="mm")]
    with pytest.raises(ParameterError, match="different length units"):
        draw_originals(mixed, g, density=2700, count=10)
    flat = TriangleMesh(np.zeros((4, 3)), np.array([[0, 1, 2], [0, 2, 3], [0, 3, 1], [1, 3, 2]]),
                        unit="cm")
    with pytest.raises(MeshQualityError, match="volume"):
        draw_originals([grains[0], flat], g, density=2700, count=10)
    with pytest.raises(ParameterError, match="density"):
        draw_originals(grains, g, density=-1, count=10)


def test_specimen_folder_of_originals(real, grading, tmp_path):
    grains, _ = real
    out = tmp_path / "spec"
    run = specimen(grains, grading, output=out, density=2700, count=30, seed=5, fmt="stl",
                   source="originals")
    assert run.specimen.source == "originals"
    with open(out / "properties.csv", newline="") as handle:
        rows = list(csv.DictReader(handle))
    assert len(rows) == 30 and {r["unit"] for r in rows} == {"cm"}
    mass = np.array([float(r["mass"]) for r in rows])
    assert np.allclose(mass, run.specimen.mass_kg, rtol=1e-9)
    assert np.allclose([float(r["sieve_size"]) for r in rows], run.specimen.sieve_size_mm)
    for name in ("grading.csv", "rigid_bodies.csv", "grain_00000.stl", "indices.json"):
        assert (out / name).is_file()
    with pytest.raises(ParameterError, match="source"):
        specimen(grains, grading, output=tmp_path / "x", density=2700, count=30,
                 source="scans")
    assert not (tmp_path / "x").exists()
