"""The convex-hull module: Qhull with one error policy, and the compiled radial hull volumes,
checked against closed-form hulls, scipy's Qhull and trimesh."""

from __future__ import annotations

import numpy as np
import pytest
import trimesh
from scipy.spatial import ConvexHull

from grainshape.errors import MeshQualityError
from grainshape.geometry import _hull, _quickhull
from grainshape.sphere import fibonacci, repulsion

CORNERS = np.array([[x, y, z] for x in (-1, 1) for y in (-1, 1) for z in (-1, 1)], dtype=float)


def _unit(v):
    return v / np.linalg.norm(v, axis=1)[:, None]


def _box_radii(d: np.ndarray, half: np.ndarray) -> np.ndarray:
    """Radii of the box ``|x_k| <= half_k`` along unit directions ``d``."""
    return 1.0 / np.max(np.abs(d) / half, axis=1)


def _qhull(radii, d):
    return np.array([ConvexHull(r[:, None] * d).volume for r in np.atleast_2d(radii)])


@pytest.fixture(scope="module")
def star_grains():
    """Random star-shaped grains on 500 directions: a smooth log-normal shape plus relief."""
    ds = repulsion(500)
    d = ds.directions
    rng = np.random.default_rng(7)
    smooth = 0.2 * np.sin(3 * d[:, 0] + rng.uniform(0, 6, (40, 1))) * np.cos(2 * d[:, 1])
    radii = np.exp(smooth + 0.08 * rng.standard_normal((40, 500)))
    return ds, radii


def test_box_with_corner_directions_is_the_box():
    """Directions through the 8 corners of a box plus 300 others: the hull is the box."""
    for half in (np.array([1.0, 1.0, 1.0]), np.array([0.5, 1.0, 1.5])):
        d = np.vstack([_unit(CORNERS * half), repulsion(300).directions])
        got = _hull.radial_hull_volumes(_box_radii(d, half), d)
        np.testing.assert_allclose(got, [8 * np.prod(half)], rtol=1e-13)


def test_octahedron_and_inner_points():
    """The six vertices of an octahedron and points inside it: volume 4/3."""
    d = np.vstack([np.eye(3), -np.eye(3), fibonacci(200).directions])
    r = np.concatenate([np.ones(6), 0.5 / np.abs(fibonacci(200).directions).sum(axis=1)])
    np.testing.assert_allclose(_hull.radial_hull_volumes(r, d), [4.0 / 3.0], rtol=1e-13)


def test_sphere_points_and_coplanar_radial_meshes():
    """All points on a sphere (every point a hull vertex), points on the faces of a cube (many
    coplanar points): the same volume as Qhull."""
    for m in (300, 2000):
        d = fibonacci(m).directions
        radii = np.stack([np.full(m, 1.5), _box_radii(d, np.ones(3)),
                          1.0 / np.abs(d).sum(axis=1)])
        np.testing.assert_allclose(_hull.radial_hull_volumes(radii, d), _qhull(radii, d),
                                   rtol=1e-13)


def test_random_star_shapes_against_qhull_and_trimesh(star_grains):
    ds, radii = star_grains
    d = ds.directions
    got = _hull.radial_hull_volumes(radii, d)
    np.testing.assert_allclose(got, _qhull(radii, d), rtol=1e-13)
    tm = [trimesh.convex.convex_hull(r[:, None] * d).volume for r in radii[:10]]
    np.testing.assert_allclose(got[:10], tm, rtol=1e-12)
    # the hull holds the mesh: hull volume >= the radial mesh's volume
    a, b, c = (radii[:, ds.faces[:, k], None] * d[ds.faces[:, k]] for k in range(3))
    mesh_volume = np.einsum("gfi,gfi->g", a, np.cross(b, c)) / 6.0
    assert np.all(got > mesh_volume)


def test_fine_direction_sets_against_qhull():
    d = fibonacci(10_000).directions
    rng = np.random.default_rng(3)
    radii = np.exp(0.1 * np.sin(4 * d[:, 2])[None] + 0.01 * rng.standard_normal((3, 10_000)))
    np.testing.assert_allclose(_hull.radial_hull_volumes(radii, d), _qhull(radii, d),
                               rtol=1e-13)


def test_a_grain_does_not_depend_on_its_block(star_grains):
    ds, radii = star_grains
    block = _hull.radial_hull_volumes(radii, ds.directions)
    one_by_one = [_hull.radial_hull_volumes(r, ds.directions)[0] for r in radii[::-1]][::-1]
    np.testing.assert_array_equal(block, one_by_one)


def test_without_the_compiled_loops_qhull_gives_the_same(star_grains, monkeypatch):
    ds, radii = star_grains
    fast = _hull.radial_hull_volumes(radii, ds.directions)
    monkeypatch.setattr(_hull, "_loops", lambda: None)
    np.testing.assert_allclose(_hull.radial_hull_volumes(radii, ds.directions), fast,
                               rtol=1e-13)


def test_plain_python_loops_match_the_compiled_ones(star_grains):
    """The same arithmetic uncompiled (numba's py_func), on a few small grains."""
    d = repulsion(60).directions
    rng = np.random.default_rng(1)
    radii = np.exp(0.2 * rng.standard_normal((3, 60)))
    loops = getattr(_quickhull.hull_volume_loops, "py_func", _quickhull.hull_volume_loops)
    plain = np.empty(3)
    if hasattr(_quickhull.hull_volume_loops, "py_func"):
        # the helpers are compiled too: run their Python versions inside the Python loops
        g = loops.__globals__
        saved = {k: g[k] for k in ("_plane", "_distance", "_hull_volume_one")}
        try:
            for k, f in saved.items():
                g[k] = f.py_func
            loops(radii, d, plain)
        finally:
            g.update(saved)
    else:
        loops(radii, d, plain)
    np.testing.assert_allclose(plain, _qhull(radii, d), rtol=1e-13)
    np.testing.assert_array_equal(plain, _hull.radial_hull_volumes(radii, d))


def test_degenerate_grains_fall_back_to_qhull_and_its_error():
    """A grain the loops give up on (all points on one plane through the origin but one) goes
    to Qhull; a flat point set is a MeshQualityError naming the grain."""
    d = _unit(np.array([[1, 0, 0], [0, 1, 0], [-1, 0, 0], [0, -1, 0], [0, 0, 1], [0, 0, -1.0]]))
    r = np.array([[1, 1, 1, 1, 1e-300, 1e-300]])
    with pytest.raises(MeshQualityError, match=r"grain #4: has no 3D convex hull"):
        _hull.radial_hull_volumes(r, d, indices=[4])


def test_convex_hull_faces_outward_and_error_policy():
    pts = np.vstack([CORNERS * [0.5, 1.0, 1.5], [[0.0, 0.0, 0.0]]])
    hull = _hull.convex_hull(pts)
    assert hull.volume == pytest.approx(6.0, rel=1e-14)
    assert hull.area == pytest.approx(2 * (0.5 + 0.75 + 1.5) * 4, rel=1e-14)
    assert list(hull.vertices) == list(range(8))
    a, b, c = (pts[hull.faces[:, k]] for k in range(3))
    outward = np.einsum("ij,ij->i", np.cross(b - a, c - a), (a + b + c) / 3.0)
    assert np.all(outward > 0)
    assert hull.contains(np.array([[0.0, 0.0, 0.0], [0.6, 0.0, 0.0]])).tolist() == [True, False]
    flat = np.column_stack([np.random.default_rng(0).random((20, 2)), np.zeros(20)])
    with pytest.raises(MeshQualityError, match=r"^sheet.obj: grain #2: has no 3D convex hull "
                                               r"\(flat or degenerate points"):
        _hull.convex_hull(flat, where="sheet.obj", what="grain #2")
    with pytest.raises(MeshQualityError, match="needs at least 4 points"):
        _hull.convex_hull(pts[:3])
    square = np.array([[0, 0], [2, 0], [2, 1], [0, 1], [1, 0.5]], dtype=float)
    assert _hull.hull_volume(square) == pytest.approx(2.0)


def test_radial_properties_reuses_and_returns_hull_volumes(star_grains, monkeypatch):
    from grainshape.geometry import radial_properties

    ds, radii = star_grains
    fresh = radial_properties(radii, ds, descriptors="convexity")
    hull = np.full(len(radii), np.nan)
    again = radial_properties(radii, ds, descriptors=("convexity", "sphericity"),
                              hull_volume=hull)
    np.testing.assert_array_equal(again.convexity, fresh.convexity)
    np.testing.assert_array_equal(hull, _hull.radial_hull_volumes(radii, ds.directions))
    # known hulls are not computed again; a NaN entry is
    hull[3] = np.nan
    asked = []
    real = _hull.radial_hull_volumes

    def counting(r, d, indices=None):
        asked.extend(np.asarray(indices).tolist())
        return real(r, d, indices)

    monkeypatch.setattr(_hull, "radial_hull_volumes", counting)
    reused = radial_properties(radii, ds, descriptors="all", hull_volume=hull)
    assert asked == [3]
    np.testing.assert_array_equal(reused.convexity, fresh.convexity)
    with pytest.raises(Exception, match="hull_volume"):
        radial_properties(radii, ds, descriptors="convexity", hull_volume=hull[:5])
