"""surface_from_points: closed forms, invariances and detection of non-star-shaped clouds."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from io_helpers import exact_volume
from scipy.spatial.transform import Rotation

from grainshape.errors import ParameterError, StarShapeError
from grainshape.io import check_mesh, surface_from_points

ABC = np.array([3.0, 2.0, 1.0])


def _ellipsoid_points(n, rng, centre=(0.0, 0.0, 0.0)):
    u = rng.normal(size=(n, 3))
    u /= np.linalg.norm(u, axis=1, keepdims=True)
    return u * ABC + np.asarray(centre)


def _closed_and_outward(mesh):
    f = mesh.faces
    d = np.concatenate([f[:, [0, 1]], f[:, [1, 2]], f[:, [2, 0]]])
    assert len(np.unique(d, axis=0)) == len(d)          # each directed edge once
    e = np.sort(d, axis=1)
    assert (np.unique(e, axis=0, return_counts=True)[1] == 2).all()  # each edge twice
    assert check_mesh(mesh) is mesh                      # nothing to repair


def test_sampled_ellipsoid_gives_its_volume(rng):
    pts = _ellipsoid_points(4000, rng, centre=(5.0, -1.0, 2.0))
    mesh = surface_from_points(pts, name="ell", source="ell.xyz")
    _closed_and_outward(mesh)
    exact = 4 / 3 * np.pi * ABC.prod()
    vol = exact_volume(mesh.vertices, mesh.faces)
    # the mesh is inscribed in the (convex) ellipsoid: a little smaller, within 1 % for 4000 points
    assert exact * 0.99 < vol < exact
    assert len(mesh.vertices) == 4000
    assert mesh.name == "ell" and mesh.source == "ell.xyz"
    assert "surface triangulated from 4000 points" in mesh.notes[-1]


def test_the_centre_converges_to_the_volume_centroid(rng):
    # sampling much denser on one side biases the mean of the points, not the volume centroid
    pts = _ellipsoid_points(6000, rng)
    pts = np.vstack([pts[pts[:, 0] > 0], pts[:300]])
    mesh = surface_from_points(pts)
    v = mesh.vertices
    a, b, c = (v[mesh.faces[:, i]] for i in range(3))
    vol = np.einsum("ij,ij->i", a, np.cross(b, c)) / 6
    centroid = (vol[:, None] * (a + b + c)).sum(axis=0) / (4 * vol.sum())
    assert np.abs(centroid).max() < 0.05  # the true centre is 0; the mean of the points is ~0.9
    assert pts.mean(axis=0)[0] > 0.5


def test_duplicates_and_points_at_the_centre(rng):
    pts = _ellipsoid_points(500, rng)
    with_dups = np.vstack([pts, pts[:20]])
    mesh = surface_from_points(with_dups)
    assert "merged 20 duplicate points" in mesh.notes
    assert len(mesh.vertices) == 500
    # a point exactly at the volume centroid cannot be seen from it: it is dropped
    symmetric = np.vstack([pts, -pts])  # centrally symmetric: the centroid is 0
    mesh = surface_from_points(np.vstack([symmetric, [0.0, 0.0, 0.0]]))
    assert any(n.startswith("dropped 1 points at the centre") for n in mesh.notes)
    assert len(mesh.vertices) == 1000


@pytest.mark.parametrize("shape", ["torus", "C"])
def test_non_star_clouds_are_detected(rng, shape):
    n = 4000
    t = rng.uniform(0, 2 * np.pi if shape == "torus" else 1.5 * np.pi, n)
    p = rng.uniform(0, 2 * np.pi, n)
    big, small = 2.0, 0.5
    pts = np.stack([(big + small * np.cos(p)) * np.cos(t), (big + small * np.cos(p)) * np.sin(t),
                    small * np.sin(p)], axis=1)
    with pytest.raises(StarShapeError,
                       match=rf"^{shape}\.xyz: the points do not describe a star-shaped grain "
                             r"about its centroid: \d+\.\d+% of \d+ triangles are bad"):
        surface_from_points(pts, source=f"{shape}.xyz")


def test_spherical_cap_gives_a_convex_lens():
    # points only on the cap z > 0.7 of the unit sphere: the star triangulation closes it with a
    # flat base through the rim, i.e. the spherical segment of volume pi (1-h)^2 (2+h) / 3
    rng = np.random.default_rng(3)
    u = rng.normal(size=(8000, 3))
    u /= np.linalg.norm(u, axis=1, keepdims=True)
    cap = u[u[:, 2] > 0.7]
    mesh = surface_from_points(cap, name="cap")
    _closed_and_outward(mesh)
    h = cap[:, 2].min()
    exact = np.pi * (1 - h) ** 2 * (2 + h) / 3
    assert exact_volume(mesh.vertices, mesh.faces) == pytest.approx(exact, rel=0.03)


def test_flat_cloud_is_rejected(rng):
    pts = np.column_stack([rng.uniform(size=(50, 2)), np.zeros(50)])
    with pytest.raises(StarShapeError, match="^plane: the points are flat"):
        surface_from_points(pts, name="plane")


def test_bad_parameters(rng):
    pts = _ellipsoid_points(100, rng)
    with pytest.raises(ParameterError, match=r"`points` must be an \(N, 3\) array, got shape \(100, 2\)"):
        surface_from_points(pts[:, :2])
    with pytest.raises(ParameterError, match="`points` must be finite"):
        surface_from_points(np.vstack([pts, [np.nan, 0, 0]]))
    with pytest.raises(ParameterError, match="at least 4 distinct points, got 3"):
        surface_from_points(np.vstack([pts[:3], pts[:3]]))
    with pytest.raises(ParameterError, match="`max_iter` must be an integer >= 1, got 0"):
        surface_from_points(pts, max_iter=0)
    with pytest.raises(ParameterError, match=r"`max_fold_angle` must be in \(0, 90\]"):
        surface_from_points(pts, max_fold_angle=120)
    with pytest.raises(ParameterError, match=r"`max_fold_fraction` must be in \[0, 1\)"):
        surface_from_points(pts, max_fold_fraction=1.5)


def test_star_shaped_real_stones_are_rebuilt_from_their_vertices():
    from grainshape.datasets import stones

    for s in stones()[:12]:
        mesh = surface_from_points(s.vertices, name=s.name)
        # another triangulation of the same points: the volume differs by the different facets
        assert exact_volume(mesh.vertices, mesh.faces) == pytest.approx(
            exact_volume(s.vertices, s.faces), rel=0.02)


@settings(max_examples=20, deadline=None)
@given(seed=st.integers(0, 2**32 - 1), shift=st.tuples(*[st.floats(-100, 100)] * 3),
       mirror=st.booleans())
def test_rigid_motions_do_not_change_the_volume(seed, shift, mirror):
    rng = np.random.default_rng(seed)
    pts = _ellipsoid_points(300, np.random.default_rng(7)) * [1.0, 1.3, 0.8]
    ref = exact_volume(*_vf(surface_from_points(pts)))
    rot = Rotation.random(random_state=rng).as_matrix()
    if mirror:
        rot = rot @ np.diag([-1.0, 1.0, 1.0])
    moved = pts @ rot.T + np.array(shift)
    mesh = surface_from_points(moved)
    assert exact_volume(*_vf(mesh)) == pytest.approx(ref, rel=1e-9)


def _vf(mesh):
    return mesh.vertices, mesh.faces
