"""Fast radial descriptors (grainshape.geometry._radial) against trimesh and Qhull one grain at
a time (radial_reference.py), closed forms; selection of descriptors, chunking, memory, worker
processes."""

from __future__ import annotations

import tracemalloc

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from radial_reference import reference_table

from grainshape import ParameterError
from grainshape.geometry import (
    ShapeDescriptors,
    _descriptors,
    _hull,
    _radial,
    radial_properties,
)

FRAME_KEYS = ("L", "I", "S", "elongation", "flatness")
#: The registry's descriptors of radial meshes (the columns of every table), pinned here.
TABLE_KEYS = ("volume", "area", "mean_radius", "equivalent_diameter", "elongation", "flatness",
              "sphericity", "convexity", "L", "I", "S")
BASIC_DESCRIPTORS = ("volume", "area", "mean_radius", "equivalent_diameter", "sphericity")


def assert_tables_close(got: dict, ref: dict, rtol: float, keys=TABLE_KEYS) -> None:
    assert list(got) == list(keys)
    for key in keys:
        np.testing.assert_allclose(got[key], ref[key], rtol=rtol, atol=0, err_msg=key)


def qhull_volumes(radii: np.ndarray, d: np.ndarray) -> np.ndarray:
    from scipy.spatial import ConvexHull

    return np.array([ConvexHull(r[:, None] * d).volume for r in radii])


def test_fast_equals_reference_on_stones(stone_radii):
    radii, ds = stone_radii
    got = radial_properties(radii, ds).table()
    ref = reference_table(radii, ds)
    assert_tables_close(got, ref, rtol=1e-12)
    # the stones are not convex: every convexity came from Qhull, and is well below 1
    assert np.all(got["convexity"] < 0.999)
    np.testing.assert_allclose(got["convexity"], got["volume"] / qhull_volumes(radii, ds.directions),
                               rtol=1e-12)


def smooth_radii(seed: int, d: np.ndarray, n: int, amplitude: float, noise: float) -> np.ndarray:
    """Random star-shaped grains: low-order plane waves, stretched, plus white noise."""
    rng = np.random.default_rng(seed)
    k = rng.normal(size=(n, 4, 3))
    phase = rng.uniform(0, 2 * np.pi, size=(n, 4))
    waves = np.sin(np.einsum("gkj,mj->gkm", k, d) + phase[:, :, None]).sum(axis=1)
    stretch = np.exp(rng.normal(0, 0.3, size=(n, 1, 3)))
    base = 1.0 / np.linalg.norm(d[None] / stretch, axis=2)            # ellipsoids
    return base * (1 + amplitude * waves / 4) * (1 + noise * rng.uniform(-1, 1, size=(n, len(d))))


@settings(max_examples=12, deadline=None)
@given(seed=st.integers(0, 2**32 - 1), m=st.sampled_from([40, 90, 200]),
       amplitude=st.floats(0.0, 0.5), noise=st.sampled_from([0.0, 1e-6, 1e-3, 0.05]))
def test_fast_equals_reference_random(shapes, seed, m, amplitude, noise):
    ds = shapes.direction_set(m)
    radii = smooth_radii(seed, ds.directions, 5, amplitude, noise)
    got = radial_properties(radii, ds).table()
    ref = reference_table(radii, ds)
    # extents: eigenvectors move by eps * moment / gap, so allow more for nearly round grains
    frame_free = [k for k in TABLE_KEYS if k not in FRAME_KEYS]
    assert_tables_close({k: got[k] for k in frame_free}, ref, rtol=1e-12, keys=frame_free)
    assert_tables_close(got, ref, rtol=1e-9)


@settings(max_examples=20, deadline=None)
@given(seed=st.integers(0, 2**32 - 1), m=st.sampled_from([30, 80, 150]),
       noise=st.sampled_from([0.0, 1e-12, 1e-8, 1e-5, 1e-3]))
def test_no_reflex_edge_means_convex(shapes, seed, m, noise):
    """The shortcut: a grain flagged convex has the Qhull hull volume of its own mesh, and a grain
    with a reflex edge has a strictly larger hull."""
    ds = shapes.direction_set(m)
    rng = np.random.default_rng(seed)
    stretch = np.exp(rng.normal(0, 0.2, size=(8, 1, 3)))
    stretch[:4] = 1.0                                                 # spheres ...
    radii = 1.0 / np.linalg.norm(ds.directions[None] / stretch, axis=2)
    radii = radii * (1 + noise * rng.uniform(-1, 1, size=radii.shape))   # ... and ellipsoids, rough
    radii[0] = 2.0                                                    # a sphere: convex
    top = _radial.topology(ds.directions, ds.faces)
    assert top.tiling
    part = _radial.measure_chunk(top, np.ascontiguousarray(radii.T), volume=True, area=False,
                                 extents=False, convex=True)
    hull = qhull_volumes(radii, ds.directions)
    assert part.convex[0]
    np.testing.assert_allclose(hull[part.convex], part.volume[part.convex], rtol=1e-12)
    assert np.all(hull[~part.convex] > part.volume[~part.convex])


def test_sphere_convexity_one_without_qhull(shapes, monkeypatch):
    ds = shapes.direction_set(300)
    u = ds.directions

    def no_hull(radii, directions, indices=None):
        raise AssertionError(f"a hull asked for grain #{indices[0]}")

    monkeypatch.setattr(_hull, "radial_hull_volumes", no_hull)
    d = radial_properties(np.stack([np.full(300, 2.5), np.full(300, 0.1)]), ds)
    np.testing.assert_array_equal(d.convexity, [1.0, 1.0])
    # a dent: one vertex pushed in, the others on the sphere; now Qhull must be asked
    dented = np.full(300, 2.5)
    dented[17] = 2.0
    with pytest.raises(AssertionError, match="a hull asked for grain #1"):
        radial_properties(np.stack([np.full(300, 2.5), dented]), ds)
    monkeypatch.undo()
    got = radial_properties(np.stack([np.full(300, 2.5), dented]), ds)
    sphere_hull = qhull_volumes(np.full((1, 300), 2.5), u)[0]
    # the dent removes part of the volume but not of the hull except the lost vertex's cap
    assert got.convexity[1] < 1.0
    hull_without = qhull_volumes(np.delete(np.full((1, 300), 2.5), 17, axis=1),
                                 np.delete(u, 17, axis=0))[0]
    np.testing.assert_allclose(got.volume[1] / got.convexity[1], hull_without, rtol=1e-12)
    assert hull_without < sphere_hull


def test_topology_tiling_flags(shapes):
    ds = shapes.direction_set(60)
    assert _radial.topology(ds.directions, ds.faces).tiling
    assert not _radial.topology(ds.directions, ds.faces[1:]).tiling             # open
    assert not _radial.topology(ds.directions, ds.faces[:, ::-1]).tiling        # inward
    top = _radial.topology(ds.directions, ds.faces)
    assert len(top.edges) == 3 * len(ds.faces) // 2


def test_selection(stone_radii):
    radii, ds = stone_radii
    full = radial_properties(radii, ds)
    basic = radial_properties(radii, ds, descriptors="basic")
    assert basic.computed == BASIC_DESCRIPTORS
    assert list(basic.table()) == list(BASIC_DESCRIPTORS)
    for key in BASIC_DESCRIPTORS:
        np.testing.assert_array_equal(basic.table()[key], full.table()[key])
    for key in ("elongation", "flatness", "convexity"):
        assert np.isnan(getattr(basic, key)).all()
    assert np.isnan(basic.extents).all()
    two = radial_properties(radii, ds, descriptors=["area", "volume"])
    assert two.computed == ("volume", "area") and list(two.to_dict()) == ["volume", "area"]
    assert np.isnan(two.mean_radius).all() and np.isnan(two.sphericity).all()
    ext = radial_properties(radii, ds, descriptors=("extents", "elongation"))
    assert ext.computed == ("elongation", "L", "I", "S")
    np.testing.assert_array_equal(ext.extents, full.extents)
    np.testing.assert_array_equal(ext.elongation, full.elongation)
    assert np.isnan(ext.volume).all() and np.isnan(ext.flatness).all()
    only_l = radial_properties(radii, ds, descriptors="L")
    np.testing.assert_array_equal(only_l.extents[:, 0], full.extents[:, 0])
    assert np.isnan(only_l.extents[:, 1:]).all()
    conv = radial_properties(radii[:3], ds, descriptors=["convexity"])
    # another number of grains, other BLAS blocks: equal to round-off
    np.testing.assert_allclose(conv.table()["convexity"], full.convexity[:3], rtol=1e-14)
    assert radial_properties(radii, ds, descriptors=["all"]).computed == TABLE_KEYS


def test_selection_errors(shapes):
    ds = shapes.direction_set(50)
    r = np.ones((2, 50))
    with pytest.raises(ParameterError, match=r"`descriptors` names must be among .*got 'volumes'"):
        radial_properties(r, ds, descriptors=["volume", "volumes"])
    with pytest.raises(ParameterError, match=r"`descriptors` names must be among .*got 3"):
        radial_properties(r, ds, descriptors=[3])
    with pytest.raises(ParameterError, match="`descriptors` must name at least one"):
        radial_properties(r, ds, descriptors=[])
    with pytest.raises(ParameterError, match="`descriptors` must be a name or a sequence"):
        radial_properties(r, ds, descriptors=5)
    with pytest.raises(ParameterError, match="`jobs` must be an integer >= 1, got 0"):
        radial_properties(r, ds, jobs=0)
    z = np.zeros(2)
    with pytest.raises(ParameterError, match="`computed` must hold registered descriptors.*'size'"):
        ShapeDescriptors(z, z, z, np.zeros((2, 3)), z, z, z, z, z, computed=("size",))


def test_chunking_invariance(stone_radii, monkeypatch):
    radii, ds = stone_radii
    full = radial_properties(radii, ds).table()
    monkeypatch.setattr(_descriptors, "_RADIAL_CHUNK", 5 * len(ds.faces))     # 5 grains
    chunked = radial_properties(radii, ds).table()
    assert_tables_close(chunked, full, rtol=1e-14)
    monkeypatch.setattr(_descriptors, "_RADIAL_CHUNK", 1)                     # 1 grain
    one = radial_properties(radii[7], ds).table()
    for key in TABLE_KEYS:
        np.testing.assert_allclose(one[key], full[key][7:8], rtol=1e-14, err_msg=key)


def test_memory_is_bounded_by_the_chunks(stone_radii):
    """4000 grains x 500 directions: the working memory stays at a few MB (a pass over all
    grains at once would hold (4000, 996) arrays, 32 MB each)."""
    radii, ds = stone_radii
    many = np.tile(radii, (112, 1))[:4000]
    tracemalloc.start()
    try:
        radial_properties(many, ds, descriptors=["volume", "area", "mean_radius", "extents"])
        _, peak = tracemalloc.get_traced_memory()
    finally:
        tracemalloc.stop()
    assert peak < 24e6, peak


def test_worker_processes_give_the_same_hulls(stone_radii, monkeypatch):
    radii, ds = stone_radii
    monkeypatch.setattr(_descriptors, "_HULL_TASK", 10)                       # 4 tasks
    seen = []

    def progress(items):
        for item in items:
            seen.append(1)
            yield item

    two = radial_properties(radii, ds, descriptors="convexity", jobs=2, progress=progress)
    one = radial_properties(radii, ds, descriptors="convexity")
    np.testing.assert_array_equal(two.convexity, one.convexity)
    assert len(seen) == 4


@settings(max_examples=10, deadline=None)
@given(q=st.lists(st.floats(-1, 1), min_size=4, max_size=4).filter(
    lambda q: np.linalg.norm(q) > 0.1), mirror=st.booleans())
def test_rotated_or_mirrored_directions(stone_radii, shapes, q, mirror):
    """The same radii on rotated (or mirrored, faces reversed) directions describe the rotated
    (mirrored) grains: every descriptor is unchanged."""
    from types import SimpleNamespace

    radii, ds = stone_radii
    rot = shapes.rotation_from_quaternion(q)
    if mirror:
        rot = rot @ np.diag([1.0, 1.0, -1.0])
    moved = SimpleNamespace(directions=ds.directions @ rot.T,
                            faces=ds.faces[:, ::-1] if mirror else ds.faces, weights=ds.weights)
    got = radial_properties(radii[:12], moved).table()
    ref = radial_properties(radii[:12], ds).table()
    assert_tables_close(got, ref, rtol=1e-11)
