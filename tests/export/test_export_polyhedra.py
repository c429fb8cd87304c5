"""Convex hulls, vertex reduction and the reduction report, against closed forms and trimesh."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from grainshape import MeshQualityError, ParameterError, TriangleMesh
from grainshape.export import (
    convex_hull,
    convex_hulls,
    convexify,
    prepare_polyhedra,
    reduce_meshes,
    reduce_vertices,
    surface_deviation,
)
from grainshape.export._deviation import _points_to_surface

# Regular icosahedron inscribed in the unit sphere: the best 12 vertices of a sphere.
ICOSAHEDRON_VOLUME = 5.0 / 12.0 * (3 + 5**0.5) * (4 / (10 + 2 * 5**0.5) ** 0.5) ** 3


@pytest.fixture(scope="module")
def small_sphere() -> TriangleMesh:
    """Icosphere of radius 1 with 642 vertices."""
    import trimesh

    s = trimesh.creation.icosphere(subdivisions=3)
    return TriangleMesh(s.vertices, s.faces, name="sphere")


def _rotation(seed: int) -> np.ndarray:
    q, r = np.linalg.qr(np.random.default_rng(seed).normal(size=(3, 3)))
    q = q * np.sign(np.diag(r))
    return q if np.linalg.det(q) > 0 else -q


def _outward(mesh: TriangleMesh) -> bool:
    tri = mesh.triangles
    n = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
    c = mesh.vertices.mean(axis=0)
    return bool((np.einsum("ij,ij->i", n, tri.mean(axis=1) - c) > 0).all())


def test_convex_hull_of_a_cube_is_the_cube(cube, signed_volume):
    hull = convex_hull(cube)
    assert len(hull.vertices) == 8 and len(hull.faces) == 12
    assert {tuple(v) for v in hull.vertices} == {tuple(v) for v in cube.vertices}
    assert signed_volume(hull.vertices, hull.faces) == pytest.approx(8.0, rel=1e-14)
    assert hull.to_trimesh().area == pytest.approx(24.0, rel=1e-14)
    assert hull.to_trimesh().is_watertight and _outward(hull)
    assert hull.name == "cube" and "convex hull" in hull.notes[-1]


def test_convex_hull_matches_trimesh_on_stones(stones5, signed_volume):
    hulls, report = convexify(stones5)
    for mesh, hull, change in zip(stones5, hulls, report.relative_volume_change, strict=True):
        reference = mesh.to_trimesh().convex_hull
        assert signed_volume(hull.vertices, hull.faces) == pytest.approx(reference.volume, rel=1e-10)
        assert len(hull.vertices) == len(reference.vertices)
        # the report's volume change is 1 / convexity - 1
        assert change == pytest.approx(reference.volume / mesh.to_trimesh().volume - 1, rel=1e-9)
        assert change > 0
    # the deepest concavity of a real stone is a sizeable fraction of its radius
    assert (report.max_deviation > 0.01).all() and (report.max_deviation < 1).all()
    assert set(report.method) == {"hull-full"}
    assert len(convex_hulls(stones5)) == 5


@settings(max_examples=20, deadline=None)
@given(seed=st.integers(0, 2**31), shift=st.floats(-1e3, 1e3), mirror=st.booleans())
def test_hull_volume_is_invariant_under_rigid_motions(stones5, signed_volume, seed, shift, mirror):
    mesh = stones5[2]
    rot = _rotation(seed) @ (np.diag([-1.0, 1, 1]) if mirror else np.eye(3))
    moved = mesh.transformed(rot, np.full(3, shift))
    a, b = convex_hull(mesh), convex_hull(moved)
    assert signed_volume(b.vertices, b.faces) == pytest.approx(
        signed_volume(a.vertices, a.faces), rel=1e-9)
    assert len(a.vertices) == len(b.vertices)


@pytest.mark.parametrize("method,n", [("hull", 4), ("hull", 12), ("hull", 40), ("quadric", 12),
                                      ("quadric", 40), ("clustering", 40), ("clustering", 80)])
def test_reduction_respects_the_bound_and_reports_true_volumes(stones5, signed_volume, method, n):
    if method == "quadric":
        pytest.importorskip("fast_simplification")
    out, report = reduce_meshes(stones5[:3], n, method=method)
    for mesh, red, i in zip(stones5[:3], out, range(3), strict=True):
        assert len(red.vertices) <= n
        assert report.n_vertices_after[i] == len(red.vertices)
        v0 = mesh.to_trimesh().volume
        v1 = signed_volume(red.vertices, red.faces)
        assert report.volume_before[i] == pytest.approx(v0, rel=1e-10)
        assert report.volume_after[i] == pytest.approx(v1, rel=1e-10)
        assert report.relative_volume_change[i] == pytest.approx(v1 / v0 - 1, rel=1e-9, abs=1e-12)
        if method == "hull":
            tm = red.to_trimesh()
            assert tm.is_watertight and tm.is_convex and _outward(red)
            # hull vertices are a subset of the original vertices
            assert {tuple(v) for v in red.vertices} <= {tuple(v) for v in mesh.vertices}
    assert report.method == (method,) * 3


@settings(max_examples=40, deadline=None)
@given(seed=st.integers(0, 2**31), n_points=st.integers(8, 150), bound=st.integers(4, 30))
def test_hull_reduction_bound_holds_on_random_clouds(seed, n_points, bound, signed_volume):
    pts = np.random.default_rng(seed).standard_t(3, size=(n_points, 3))
    cloud = TriangleMesh(pts, np.zeros((0, 3), dtype=np.int64), name="cloud")
    hull = convex_hull(cloud)
    red = reduce_vertices(hull, bound)
    assert 4 <= len(red.vertices) <= min(bound, len(hull.vertices))
    assert {tuple(v) for v in red.vertices} <= {tuple(v) for v in hull.vertices}
    tm = red.to_trimesh()
    assert tm.is_watertight and tm.is_convex
    v_red, v_hull = signed_volume(red.vertices, red.faces), signed_volume(hull.vertices, hull.faces)
    assert 0 < v_red <= v_hull * (1 + 1e-12)
    if len(hull.vertices) <= bound:
        assert v_red == pytest.approx(v_hull, rel=1e-12)


def test_greedy_hull_reduction_of_a_sphere_approaches_the_icosahedron(small_sphere, signed_volume):
    red = reduce_vertices(small_sphere, 12)
    volume = signed_volume(red.vertices, red.faces)
    assert len(red.vertices) == 12
    assert 0.85 * ICOSAHEDRON_VOLUME < volume <= ICOSAHEDRON_VOLUME * (1 + 1e-9)


def test_more_vertices_keep_more_volume(stones5, signed_volume):
    hull = convex_hull(stones5[3])
    volumes = [signed_volume(m.vertices, m.faces)
               for m in (reduce_vertices(hull, n) for n in (8, 16, 32, 64))]
    assert volumes == sorted(volumes)
    assert volumes[-1] < signed_volume(hull.vertices, hull.faces)
    assert volumes[-1] > 0.97 * signed_volume(hull.vertices, hull.faces)


def test_greedy_hull_beats_random_vertex_subsets(stones5, signed_volume):
    from scipy.spatial import ConvexHull

    hull = convex_hull(stones5[4])
    n = 20
    greedy = signed_volume(*(lambda m: (m.vertices, m.faces))(reduce_vertices(hull, n)))
    rng = np.random.default_rng(7)
    random_best = max(ConvexHull(hull.vertices[rng.choice(len(hull.vertices), n, replace=False)]).volume
                      for _ in range(50))
    assert greedy > random_best


@pytest.mark.parametrize("method", ["clustering", "quadric"])
def test_reductions_that_find_no_closed_surface_are_refused(stones5, monkeypatch, method):
    if method == "quadric":
        pytest.importorskip("fast_simplification")
    from grainshape.export import _polyhedra

    monkeypatch.setattr(_polyhedra, "_is_closed", lambda faces, n: False)
    with pytest.raises(MeshQualityError, match=f"stone_000: .*{method}.* no closed surface .* 30 "):
        reduce_vertices(stones5[0], 30, method=method)
    # "auto" falls back to the convex reduction and says so
    red = reduce_vertices(stones5[0], 30)
    assert "(hull, " in red.notes[-1] and "found no closed surface" in red.notes[-1]
    assert len(red.vertices) <= 30 and red.to_trimesh().is_convex


def test_clean_faces_removes_fins_and_duplicates():
    from grainshape.export._polyhedra import _clean_faces, _is_closed

    v = np.array([[0.0, 0, 0], [1, 0, 0], [0, 1, 0], [0, 0, 1], [5, 5, 5]])
    tet = np.array([[0, 2, 1], [0, 1, 3], [0, 3, 2], [1, 2, 3]])
    fin = np.array([[1, 2, 4], [4, 2, 1]])            # two opposite faces: zero volume
    dup = np.array([[2, 3, 1], [0, 0, 3]])             # a rotated copy, a degenerate face
    cv, cf = _clean_faces(v, np.concatenate([tet, fin, dup]))
    assert len(cv) == 4 and len(cf) == 4 and _is_closed(cf, 4)
    assert not _is_closed(cf[:3], 4)


def test_reducing_a_cube_keeps_it(cube, signed_volume):
    red = reduce_vertices(cube, 8)
    assert signed_volume(red.vertices, red.faces) == pytest.approx(8.0, rel=1e-14)
    red6 = reduce_vertices(cube, 6)
    assert len(red6.vertices) <= 6
    assert 0 < signed_volume(red6.vertices, red6.faces) < 8.0


def test_point_to_surface_distance_matches_the_closed_form_of_a_cube(cube):
    rng = np.random.default_rng(3)
    centre, half = np.array([1.0, 2.0, 3.0]), 1.0
    p = centre + rng.uniform(-3, 3, size=(400, 3))
    q = np.abs(p - centre) - half
    outside = np.linalg.norm(np.maximum(q, 0), axis=1)
    inside = -np.minimum(q.max(axis=1), 0)
    expected = np.where(q.max(axis=1) > 0, outside, inside)
    np.testing.assert_allclose(_points_to_surface(p, cube.triangles), expected, atol=1e-12)


def test_surface_deviation_of_nested_cubes(cube):
    big = cube.transformed(np.eye(3) * 1.5, -0.5 * np.array([1.0, 2.0, 3.0]))
    # corners of the big cube are sqrt(3) * 0.5 from the small one, its faces are 0.5 away
    assert surface_deviation(cube, big) == pytest.approx(0.5 * 3**0.5, rel=1e-12)
    assert surface_deviation(cube, cube) == 0.0


def test_reduction_report_measures(small_sphere):
    out, report = reduce_meshes([small_sphere], 32)
    # sphericity of a sphere is 1 (to the icosphere's accuracy); a 32-vertex hull is less round
    assert report.sphericity_before[0] == pytest.approx(1.0, abs=1e-2)
    assert 0.8 < report.sphericity_after[0] < report.sphericity_before[0]
    # a reduced hull of a sphere stays inside it: deviation = depth of the flattest facet centre
    assert 0 < report.max_deviation[0] < 0.25
    d = report.to_dict()
    assert d["names"] == ["sphere"] and d["max_vertices"] == 32
    assert d["summary"]["n_grains"] == 1
    assert set(report.table()) >= {"relative_volume_change", "max_deviation", "sphericity_after"}


def test_prepare_polyhedra_combinations(stones5):
    grains, report = prepare_polyhedra(stones5[:2], convex=False)
    assert grains[0] is stones5[0] and report.method == ("none", "none")
    assert (report.relative_volume_change == 0).all()
    grains, report = prepare_polyhedra(stones5[:2], convex=True, max_vertices=10)
    assert all(g.to_trimesh().is_convex and len(g.vertices) <= 10 for g in grains)
    assert report.method == ("hull", "hull")


def test_auto_method_uses_the_hull_for_convex_grains(cube, stones5):
    red = reduce_vertices(cube.with_(name="c"), 7)
    assert "(hull)" in red.notes[-1]
    red = reduce_vertices(stones5[0], 50)
    assert "(hull)" not in red.notes[-1]


def test_bad_parameters(cube):
    for bad in (3, 0, -5):
        with pytest.raises(ParameterError, match=rf"`max_vertices` must be an integer >= 4 \(a tetrahedron\).*got {bad}"):
            reduce_vertices(cube, bad)
    with pytest.raises(ParameterError, match=r"`max_vertices` must be an integer >= 4 \(a tetrahedron\) or None, got 6.5"):
        reduce_vertices(cube, 6.5)
    with pytest.raises(ParameterError, match=r"`max_vertices` must be an integer >= 4, got None"):
        reduce_meshes([cube], None)
    with pytest.raises(ParameterError, match=r"`method` must be one of .*got 'nope'"):
        reduce_vertices(cube, 6, method="nope")
    with pytest.raises(ParameterError, match="at least one grain"):
        convexify([])
    with pytest.raises(ParameterError, match="`mesh` must be a TriangleMesh, got list"):
        convex_hull([cube])


def test_flat_points_have_no_hull():
    flat = TriangleMesh(np.array([[0.0, 0, 0], [1, 0, 0], [0, 1, 0], [1, 1, 0]]),
                        np.array([[0, 1, 2], [1, 3, 2]]), name="sheet")
    with pytest.raises(MeshQualityError, match="sheet: has no 3D convex hull"):
        convex_hull(flat)


def test_auto_without_fast_simplification_falls_back_and_says_so(stones5, monkeypatch):
    import sys

    monkeypatch.setitem(sys.modules, "fast_simplification", None)  # import fails
    grains, report = reduce_meshes(stones5, 24)
    assert set(report.method) <= {"clustering", "hull"}
    for g, method in zip(grains, report.method, strict=True):
        assert len(g.vertices) <= 24
        assert g.to_trimesh().is_watertight
        assert f"({method}" in g.notes[-1]
    with pytest.raises(ParameterError, match="needs the package fast-simplification"):
        reduce_vertices(stones5[0], 24, method="quadric")


def test_two_worker_processes_give_the_serial_result(stones5):
    serial, rep1 = prepare_polyhedra(stones5[:4], convex=True, max_vertices=20)
    parallel, rep2 = prepare_polyhedra(stones5[:4], convex=True, max_vertices=20, jobs=2)
    for a, b in zip(serial, parallel, strict=True):
        np.testing.assert_array_equal(a.vertices, b.vertices)
        np.testing.assert_array_equal(a.faces, b.faces)
        assert a.notes == b.notes
    for key, value in rep1.table().items():
        np.testing.assert_array_equal(value, rep2.table()[key])


def test_fast_deviation_paths_agree_with_the_brute_force(stones5):
    from grainshape.export._deviation import _deviation, _points_to_surface

    for mesh in stones5[:3]:
        for red in (convex_hull(mesh), reduce_vertices(mesh, 24)):
            brute = max(_points_to_surface(mesh.vertices, red.triangles).max(),
                        _points_to_surface(red.vertices, mesh.triangles).max())
            assert _deviation(mesh, red, b_convex=True) == pytest.approx(brute, rel=1e-12)
            assert surface_deviation(mesh, red) == pytest.approx(brute, rel=1e-12)
        # the stone's vertices are inside its hull up to Qhull's roundoff (points it merged as
        # coplanar may sit ~1e-7 beyond a nearly flat edge): agreement to 1e-6 of the size
        size = np.ptp(mesh.vertices, axis=0).max()
        np.testing.assert_allclose(
            _points_to_surface(mesh.vertices, convex_hull(mesh).triangles, convex=True),
            _points_to_surface(mesh.vertices, convex_hull(mesh).triangles), rtol=0,
            atol=1e-6 * size)
