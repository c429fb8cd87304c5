"""RayScene: a scene reused over direction sets and origins gives exactly what cast_radii gives.

The dense mesh is a perturbed icosphere (subdivision 6, 81,920 faces); its radii are checked
against closed forms that do not come from the ray code: along a vertex direction the ray passes
through that vertex (radius = the vertex norm, the hardest case for the float64 refinement), and
along a face-centroid direction it crosses that face at the centroid.
"""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from grainshape import TriangleMesh
from grainshape.errors import ParameterError, StarShapeError
from grainshape.radial import cast_radii
from grainshape.radial._rays import RayScene
from grainshape.sphere import constant_step, fibonacci, repulsion

ENGINES = ["numpy", "embree"]


def _perturbed_icosphere(subdivisions: int) -> TriangleMesh:
    import trimesh

    s = trimesh.creation.icosphere(subdivisions=subdivisions)
    u = np.asarray(s.vertices, dtype=np.float64)
    u /= np.linalg.norm(u, axis=1)[:, None]
    # smooth, star-shaped radial function with r in [0.8, 1.2]
    r = 1.0 + 0.12 * np.sin(3.0 * u[:, 0] + 1.0) * np.cos(2.0 * u[:, 1]) + 0.08 * u[:, 2] ** 3
    return TriangleMesh(u * r[:, None], np.asarray(s.faces), name="dense-icosphere")


@pytest.fixture(scope="module")
def dense():
    return _perturbed_icosphere(6)


def _assert_same(a, b):
    assert a.engine == b.engine
    for name in ("radii", "first", "multiple"):
        np.testing.assert_array_equal(getattr(a, name), getattr(b, name), err_msg=name)


def _unit(x):
    return x / np.linalg.norm(x, axis=1)[:, None]


def test_dense_mesh_reused_scene_is_bit_identical(dense, rng):
    assert len(dense.faces) == 81_920
    scene = RayScene(dense)
    sets = [fibonacci(10_000).directions, repulsion(500).directions,
            _unit(rng.standard_normal((3_000, 3)))]
    origins = [(0.0, 0.0, 0.0), (0.05, -0.03, 0.02), (0.0, 0.0, 0.0)]
    for o in origins:                               # switching origins back and forth
        for d in sets:
            _assert_same(scene.cast(d, origin=o), cast_radii(dense, d, origin=o))
    assert scene.engine == "embree"


def test_dense_mesh_vertex_and_centroid_directions(dense):
    """Closed forms: rays through vertices and through face centroids (both engines)."""
    scene = {e: RayScene(dense, engine=e) for e in ENGINES}
    pick = np.random.default_rng(3).choice(len(dense.vertices), 400, replace=False)
    v = dense.vertices[pick]
    faces = np.random.default_rng(4).choice(len(dense.faces), 400, replace=False)
    c = dense.triangles[faces].mean(axis=1)
    for e in ENGINES:
        at_vertices = scene[e].cast(_unit(v))
        np.testing.assert_allclose(at_vertices.radii, np.linalg.norm(v, axis=1), rtol=1e-13)
        at_centroids = scene[e].cast(_unit(c))
        np.testing.assert_allclose(at_centroids.radii, np.linalg.norm(c, axis=1), rtol=1e-13)
        assert not at_vertices.multiple.any() and not at_centroids.multiple.any()


def test_vertex_face_table_is_built_only_when_refinement_needs_it(dense):
    scene = RayScene(dense, engine="embree")
    c = dense.triangles[::97].mean(axis=1)          # well inside their faces
    scene.cast(_unit(c))
    assert scene._table.value is None
    # just across an edge (1e-7 relative): Embree's float32 test may report the wrong face of
    # the two, which the float64 refinement corrects from the faces around its corners
    t = dense.triangles[::100]
    mid = 0.5 * (t[:, 0] + t[:, 1])
    d = _unit(mid + 1e-7 * (mid - t[:, 2]))
    got = scene.cast(d)
    assert scene._table.value is not None
    np.testing.assert_array_equal(got.radii, RayScene(dense, engine="numpy").cast(d).radii)


@pytest.mark.parametrize("engine", ENGINES)
def test_stones_b1_and_b2_from_one_scene(stones, engine):
    from grainshape.geometry import align_all

    aligned, _ = align_all(stones[::11])
    b1 = constant_step(24, 46)
    b2 = repulsion(500)
    for mesh in aligned:
        scene = RayScene(mesh, engine=engine)
        for ds in (b1, b2, b1):
            _assert_same(scene.cast(ds), cast_radii(mesh, ds, engine=engine))


@settings(max_examples=15, deadline=None)
@given(order=st.lists(st.integers(0, 2), min_size=1, max_size=5),
       tolerance=st.sampled_from([0.0, 1e-6, 1e-2]))
def test_any_sequence_of_origins_matches_fresh_casts(order, tolerance):
    from radial_shapes import sphere_mesh

    mesh = sphere_mesh(1.0, subdivisions=3, name="s3")
    origins = [(0.0, 0.0, 0.0), (0.3, -0.2, 0.1), (-0.5, 0.0, 0.4)]
    d = fibonacci(200).directions
    scene = RayScene(mesh)
    for k in order:
        got = scene.cast(d, origin=origins[k], tolerance=tolerance)
        _assert_same(got, cast_radii(mesh, d, origin=origins[k], tolerance=tolerance))


def test_scene_errors_and_recovery(unit_sphere):
    with pytest.raises(ParameterError, match="`mesh` must be a TriangleMesh, got ndarray"):
        RayScene(np.zeros((3, 3)))
    with pytest.raises(ParameterError, match="`engine` must be one of .* got 'optix'"):
        RayScene(unit_sphere, engine="optix")
    empty = TriangleMesh(np.zeros((3, 3)), np.zeros((0, 3), dtype=np.int64), name="empty")
    with pytest.raises(StarShapeError, match="empty.*no faces"):
        RayScene(empty)
    scene = RayScene(unit_sphere)
    d = fibonacci(50).directions
    with pytest.raises(StarShapeError, match="vertex lies at the ray origin"):
        scene.cast(d, origin=unit_sphere.vertices[0] * (1 - 1e-15))
    with pytest.raises(StarShapeError, match="50 of 50 rays .* miss the surface"):
        scene.cast(d, origin=(5.0, 0.0, 0.0))
    with pytest.raises(ParameterError, match="`origin` must be 3 finite coordinates"):
        scene.cast(d, origin=(0.0, np.nan, 0.0))
    with pytest.raises(ParameterError, match="`tolerance` must be a finite number >= 0, got -1"):
        scene.cast(d, tolerance=-1)
    with pytest.raises(ParameterError, match=r"`directions` must be a \(M, 3\) array"):
        scene.cast(np.zeros((4, 2)))
    # after the failures the scene still casts from the origin, exactly as a fresh one
    _assert_same(scene.cast(d), cast_radii(unit_sphere, d))
    assert "RayScene(" in repr(scene) and "engine='embree'" in repr(scene)
