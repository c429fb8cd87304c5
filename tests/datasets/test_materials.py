"""The synthetic test materials of benchmarks/_materials.py: closed, reproducible, and unlike the
embedded stones (checked with trimesh, an independent mesh library)."""

import importlib.util
from pathlib import Path

import numpy as np
import pytest

trimesh = pytest.importorskip("trimesh")

_PATH = Path(__file__).resolve().parents[2] / "benchmarks" / "_materials.py"


@pytest.fixture(scope="module")
def mats():
    spec = importlib.util.spec_from_file_location("_materials", _PATH)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


@pytest.fixture(scope="module")
def grains(mats):
    return mats.materials()


def test_counts_and_closed_meshes(mats, grains):
    for name, (count, _) in mats.MATERIALS.items():
        assert len(grains[name]) == count
        for m in grains[name]:
            t = trimesh.Trimesh(m.vertices, m.faces, process=False)
            assert t.is_watertight and t.is_winding_consistent, m.name
            assert t.volume > 0, m.name          # outward normals
            assert len(t.split(only_watertight=False)) == 1, m.name


def test_same_seed_same_grains(mats, grains):
    again = mats.material("angular")
    assert all(np.array_equal(a.vertices, b.vertices) for a, b in zip(again, grains["angular"],
                                                                        strict=True))


def test_descriptors_agree_with_trimesh_and_differ_from_the_stones(grains):
    from grainshape.datasets import stones
    from grainshape.geometry import descriptors

    medians = {}
    for name, meshes in grains.items():
        d = descriptors(meshes).table()
        t = [trimesh.Trimesh(m.vertices, m.faces, process=False) for m in meshes]
        np.testing.assert_allclose(d["volume"], [x.volume for x in t], rtol=1e-9)
        np.testing.assert_allclose(d["area"], [x.area for x in t], rtol=1e-9)
        np.testing.assert_allclose(d["convexity"], [x.volume / x.convex_hull.volume for x in t],
                                   rtol=1e-6)
        medians[name] = {k: float(np.median(d[k])) for k in ("elongation", "flatness",
                                                             "sphericity", "convexity")}
    s = descriptors(stones()).table()
    stone = {k: float(np.median(s[k])) for k in ("elongation", "flatness", "sphericity",
                                                 "convexity")}
    # crushed: flatter and more elongated than the stones, and concave like real crushed rock;
    # gravel: rounder than the stones, smooth but dimpled; angular: the least convex
    assert medians["crushed"]["flatness"] < stone["flatness"] - 0.05
    assert medians["crushed"]["elongation"] < stone["elongation"] - 0.05
    assert 0.87 < medians["crushed"]["convexity"] < 0.94
    assert medians["gravel"]["sphericity"] > stone["sphericity"] + 0.05
    assert medians["gravel"]["elongation"] > stone["elongation"] + 0.05
    assert 0.88 < medians["gravel"]["convexity"] < 0.95
    assert medians["angular"]["convexity"] < medians["crushed"]["convexity"] - 0.03
    assert medians["angular"]["convexity"] < medians["gravel"]["convexity"] - 0.03
    assert medians["angular"]["convexity"] < stone["convexity"]


def test_crushed_is_faceted_gravel_smooth_both_concave(grains):
    # trimesh's dihedral angles between adjacent triangles: flat facets are coplanar neighbours
    # (< 1 degree), edges sharp ones (> 20 degrees); concave: volume / convex hull volume
    def edges(m):
        t = trimesh.Trimesh(m.vertices, m.faces, process=False)
        a = t.face_adjacency_angles
        return (np.mean(a < np.radians(1)), np.mean(a > np.radians(20)),
                t.volume / t.convex_hull.volume)

    crushed = np.array([edges(m) for m in grains["crushed"]])
    gravel = np.array([edges(m) for m in grains["gravel"]])
    assert np.all(crushed[:, 0] > 0.25) and np.all(crushed[:, 1] > 0.03)     # facets, edges
    assert np.all(gravel[:, 0] < 0.25) and np.median(gravel[:, 1]) < 0.01     # smooth
    # concave: nine grains in ten below 0.96 (the nearly convex faceted grains that real
    # crushed rock is not have 0.976 - 0.990); none below 0.78 (no unrealistic crescent)
    for conv in (crushed[:, 2], gravel[:, 2]):
        assert np.quantile(conv, 0.9) < 0.96 and conv.min() > 0.78
