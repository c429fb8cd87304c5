"""Ray casting: closed forms, engine agreement, invariances, non-star shapes, errors."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from radial_shapes import random_rotation, sphere_mesh

from grainshape import TriangleMesh
from grainshape.errors import ParameterError, StarShapeError
from grainshape.radial import cast_radii
from grainshape.sphere import constant_step, fibonacci, repulsion

ENGINES = ["numpy", "embree"]


def _ellipsoid_radius(d, axes):
    return 1.0 / np.sqrt(np.sum(d ** 2 / np.asarray(axes, dtype=float) ** 2, axis=1))


@pytest.mark.parametrize("engine", ENGINES)
def test_unit_sphere_radii_are_one(unit_sphere, engine):
    d = repulsion(500).directions
    sample = cast_radii(unit_sphere, d, engine=engine)
    assert sample.engine == engine and sample.radii.shape == (500,)
    # inscribed icosphere (subdivision 5): radii between the face-centre distance and 1
    assert np.all(sample.radii <= 1.0 + 1e-12)
    assert np.all(sample.radii > 0.9995)
    assert not sample.multiple.any() and sample.non_star_fraction == 0.0
    np.testing.assert_allclose(sample.first, sample.radii, rtol=1e-12)


@pytest.mark.parametrize("engine", ENGINES)
def test_ellipsoid_closed_form(ellipsoid, engine):
    d = fibonacci(3000).directions
    sample = cast_radii(ellipsoid, d, engine=engine)
    exact = _ellipsoid_radius(d, (3.0, 2.0, 1.0))
    rel = sample.radii / exact - 1
    assert np.all(rel <= 1e-12)          # the mesh is inscribed in the ellipsoid
    assert np.max(-rel) < 1e-3
    assert not sample.multiple.any()


def test_engines_agree_on_the_stones(stones):
    from grainshape.geometry import align_all

    aligned, _ = align_all(stones)
    d = constant_step(24, 46).directions
    worst, flags = 0.0, 0
    for mesh in aligned:
        a = cast_radii(mesh, d, engine="numpy")
        b = cast_radii(mesh, d, engine="embree")
        worst = max(worst, float(np.max(np.abs(a.radii - b.radii) / a.radii)))
        worst = max(worst, float(np.max(np.abs(a.first - b.first) / a.radii)))
        flags += int(np.sum(a.multiple != b.multiple))
        assert np.all(a.radii >= a.first)
    assert worst < 1e-9
    assert flags == 0


@pytest.mark.parametrize("engine", ENGINES)
def test_two_spheres_are_not_star_shaped(two_spheres, engine):
    d = np.vstack([[1.0, 0.0, 0.0], fibonacci(4000).directions])
    sample = cast_radii(two_spheres, d, engine=engine)
    assert sample.multiple[0]
    np.testing.assert_allclose(sample.radii[0], 3.5, rtol=1e-12)    # vertex of the icosphere
    np.testing.assert_allclose(sample.first[0], 1.0, rtol=1e-12)
    # flagged exactly the rays that see the small sphere: inside its cone (half angle asin 1/6)
    cone = np.arccos(np.clip(d[:, 0], -1, 1))
    half = np.arcsin(0.5 / 3.0)
    assert np.all(cone[sample.multiple] < half + 0.01)
    assert np.all(sample.multiple[cone < half - 0.01])
    expected = (1 - np.cos(half)) / 2
    assert abs(sample.multiple[1:].mean() - expected) < 0.3 * expected
    far = sample.multiple
    assert np.all(sample.radii[far] > 2.5) and np.all(sample.radii[~far] < 1.0 + 1e-12)


@pytest.mark.parametrize("engine", ENGINES)
def test_origin_outside_raises_with_grain_name_and_count(engine):
    sphere = sphere_mesh(1.0, name="pebble_7")
    with pytest.raises(StarShapeError, match=r"^pebble_7: \d+ of 500 rays from \[5\.0, 0\.0, 0\.0\] "
                                             r"miss the surface") as info:
        cast_radii(sphere, repulsion(500), origin=(5.0, 0.0, 0.0), engine=engine)
    missed = int(str(info.value).split(": ")[1].split(" of")[0])
    # all but the rays inside the cone of half angle asin(1/5) towards the sphere miss
    expected = 500 * (1 - (1 - np.cos(np.arcsin(0.2))) / 2)
    assert abs(missed - expected) < 15
    assert info.value.path == "pebble_7"


@pytest.mark.parametrize("engine", ENGINES)
def test_surface_with_a_hole_raises(engine):
    sphere = sphere_mesh(1.0, name="holed")
    top = np.argsort(-sphere.vertices[sphere.faces].mean(axis=1)[:, 2])[:40]
    holed = sphere.with_(faces=np.delete(sphere.faces, top, axis=0))
    with pytest.raises(StarShapeError, match=r"^holed: \d+ of 2000 rays .* miss the surface"):
        cast_radii(holed, fibonacci(2000), engine=engine)


def test_vertex_at_origin_raises():
    sphere = sphere_mesh(1.0, name="touching")
    with pytest.raises(StarShapeError, match=r"touching: a vertex lies at the ray origin"):
        cast_radii(sphere, fibonacci(50), origin=sphere.vertices[3])


def test_translation_and_rotation_equivariance(stones, rng):
    from grainshape.geometry import align

    mesh, _ = align(stones[5])
    d = fibonacci(800).directions
    base = cast_radii(mesh, d, engine="numpy")
    shift = np.array([12.0, -7.0, 30.0])
    moved = cast_radii(mesh.with_(vertices=mesh.vertices + shift), d, origin=shift)
    np.testing.assert_allclose(moved.radii, base.radii, rtol=1e-11)
    rot = random_rotation(rng)
    turned = cast_radii(mesh.transformed(rot), d @ rot.T, engine="numpy")
    np.testing.assert_allclose(turned.radii, base.radii, rtol=1e-11)
    np.testing.assert_array_equal(turned.multiple, base.multiple)


@settings(max_examples=15, deadline=None)
@given(axes=st.tuples(*[st.floats(0.3, 5.0)] * 3), seed=st.integers(0, 2**31))
def test_scaled_sphere_matches_ellipsoid_formula(axes, seed):
    base = sphere_mesh(1.0, subdivisions=3)
    mesh = base.with_(vertices=base.vertices * np.asarray(axes))
    rng = np.random.default_rng(seed)
    d = rng.normal(size=(200, 3))
    d /= np.linalg.norm(d, axis=1, keepdims=True)
    a = cast_radii(mesh, d, engine="numpy")
    b = cast_radii(mesh, d, engine="embree")
    np.testing.assert_allclose(a.radii, b.radii, rtol=1e-9)
    exact = _ellipsoid_radius(d, axes)
    assert np.all(a.radii <= exact * (1 + 1e-12))
    assert np.all(a.radii > exact * 0.99)


def test_bad_parameters(unit_sphere):
    d = fibonacci(20)
    with pytest.raises(ParameterError, match=r"`engine` must be one of .* got 'gpu'"):
        cast_radii(unit_sphere, d, engine="gpu")
    with pytest.raises(ParameterError, match=r"`directions` must be a \(M, 3\) array"):
        cast_radii(unit_sphere, np.ones((5, 2)))
    with pytest.raises(ParameterError, match=r"`directions` must be unit vectors, got 1 of norm"):
        cast_radii(unit_sphere, np.array([[1.0, 0, 0], [0, 2.0, 0]]))
    with pytest.raises(ParameterError, match=r"`origin` must be 3 finite coordinates"):
        cast_radii(unit_sphere, d, origin=(0.0, np.nan, 0.0))
    with pytest.raises(ParameterError, match=r"`mesh` must be a TriangleMesh, got ndarray"):
        cast_radii(unit_sphere.vertices, d)
    with pytest.raises(ParameterError, match=r"`tolerance` must be a finite number >= 0"):
        cast_radii(unit_sphere, d, tolerance=-1.0)
    with pytest.raises(StarShapeError, match=r"empty: has no faces"):
        cast_radii(TriangleMesh(np.eye(3), np.zeros((0, 3)), name="empty"), d)


@pytest.mark.parametrize("engine", ENGINES)
def test_cube_closed_form(cube, engine):
    # 12 large triangles: caps of up to 55 degrees, rays through edges and corners included
    d = np.vstack([fibonacci(1000).directions, np.eye(3), [[1, 1, 1]] / np.sqrt(3),
                   [[1, 1, 0]] / np.sqrt(2)])
    sample = cast_radii(cube, d, origin=(1.0, 2.0, 3.0), engine=engine)
    np.testing.assert_allclose(sample.radii, 1.0 / np.abs(d).max(axis=1), rtol=1e-12)
    assert not sample.multiple.any()
