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
