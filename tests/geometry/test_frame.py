"""Principal frame: axis order, sign rule, invariance under rotation, translation and mirroring."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from grainshape import ParameterError, TriangleMesh
from grainshape.geometry import (
    Frame,
    align,
    align_all,
    mass_properties,
    principal_frame,
    principal_frames,
    third_moments,
)


def test_box_axis_order_and_extents(shapes, rng):
    """Sides (1, 3, 2) in a random orientation: x = the 3 side, z = the 1 side, exact extents."""
    rot = shapes.random_rotation(rng)
    mesh = shapes.box((1.0, 3.0, 2.0), rot, (5.0, -7.0, 2.0))
    frame = principal_frame(mesh)
    np.testing.assert_allclose(frame.extents, [3.0, 2.0, 1.0], rtol=1e-12)
    np.testing.assert_allclose(frame.centroid, [5.0, -7.0, 2.0], rtol=1e-13)
    # moments of a 1 x 3 x 2 box (volume 6) about its long, middle and short sides
    np.testing.assert_allclose(frame.moments, [0.5 * (1 + 4), 0.5 * (9 + 1), 0.5 * (9 + 4)],
                               rtol=1e-12)
    axes_in = rot[:, [1, 2, 0]].T            # rows: the 3, 2 and 1 sides after rotation
    np.testing.assert_allclose(np.abs(np.einsum("ij,ij->i", frame.rotation, axes_in)), 1.0,
                               rtol=1e-12)
    np.testing.assert_allclose(frame.rotation @ frame.rotation.T, np.eye(3), atol=1e-13)
    assert frame.reflected == (np.linalg.det(frame.rotation) < 0)
    aligned, again = align(mesh)
    np.testing.assert_allclose(np.ptp(aligned.vertices, axis=0), [3.0, 2.0, 1.0], rtol=1e-12)
    np.testing.assert_allclose(aligned.vertices.mean(axis=0), 0.0, atol=1e-12)
    np.testing.assert_array_equal(again.rotation, frame.rotation)


def test_symmetric_box_fallback_is_fixed_sign(shapes):
    """Negligible third moments and tied extreme vertices: largest component made positive."""
    frame = principal_frame(shapes.box((3.0, 2.0, 1.0)))
    np.testing.assert_allclose(frame.rotation, np.eye(3), atol=1e-12)
    assert not frame.reflected
    flipped = principal_frame(shapes.box((3.0, 2.0, 1.0), np.diag([-1.0, 1.0, -1.0])))
    np.testing.assert_allclose(flipped.rotation, np.eye(3), atol=1e-12)


def test_sign_rule_thresholds():
    """m3 decides when |m3| >= 1e-8 V d_eq^3; below, the farthest vertex; then the fixed +1."""
    from grainshape.geometry._frame import _orient

    volume = np.array([np.pi / 6, np.pi / 6])          # d_eq = 1, threshold 1e-8 * pi / 6
    tol = 1e-8 * np.pi / 6
    axes = np.stack([np.eye(3), -np.eye(3)])
    m3 = np.array([[1.01 * tol, 0.99 * tol, -0.5 * tol], [-1.01 * tol, 0.0, 0.0]])
    upper = np.array([[0.1, 0.4, 0.5], [0.5, 0.5, 0.5]])
    lower = np.array([[-0.9, -0.6, -0.4], [-0.5, -0.5, -0.5 + 1e-12]])
    signs = np.einsum("gii->gi", _orient(axes, m3, upper, lower, volume)) * [[1], [-1]]
    # grain 0: x by m3 (+), y by the farthest vertex (lower side: -), z by vertex (+)
    # grain 1: x by m3 (-), y tie -> fixed (+1 on the largest component, which is -1 here: -),
    #          z tie within 1e-9 d_eq -> fixed (-)
    np.testing.assert_array_equal(signs, [[1, -1, 1], [-1, -1, -1]])


def test_pyramid_apex_on_positive_long_axis(shapes, rng):
    v = np.array([[-1, -1, 0], [1, -1, 0], [1, 1, 0], [-1, 1, 0], [0, 0, 4]], float)
    faces = np.array([[0, 2, 1], [0, 3, 2], [0, 1, 4], [1, 2, 4], [2, 3, 4], [3, 0, 4]])
    pyramid = TriangleMesh(v, faces)
    for rot in (np.eye(3), shapes.random_rotation(rng), np.diag([1.0, 1.0, -1.0])):
        aligned, frame = align(pyramid.transformed(rot, rng.normal(size=3)))
        apex = aligned.vertices[4]
        assert apex[0] == pytest.approx(3.0, rel=1e-12)          # 3/4 of the height, on +x
        np.testing.assert_allclose(apex[1:], 0.0, atol=1e-12)
        assert third_moments(aligned)[0, 0] > 0
        np.testing.assert_allclose(frame.extents[0], 4.0, rtol=1e-12)


def test_aligned_stones_have_positive_third_moments(stones12):
    aligned, frames = align_all(stones12)
    m = mass_properties(aligned)
    np.testing.assert_allclose(m.centroid, 0.0, atol=1e-12 * np.cbrt(m.volume).max())
    for i, f in enumerate(frames):
        inertia = m.inertia[i]
        np.testing.assert_allclose(inertia, np.diag(f.moments), rtol=0,
                                   atol=1e-10 * f.moments[-1])
        assert np.all(np.diff(f.moments) > 0)
        np.testing.assert_allclose(np.ptp(aligned[i].vertices, axis=0), f.extents, rtol=1e-13)
    m3 = third_moments(aligned)
    assert np.all(m3 > 0)
    # The faces stay outward: same volume as the original.
    np.testing.assert_allclose(m.volume, mass_properties(stones12).volume, rtol=1e-12)
    # Extents of the principal frame: x longest for real stones.
    ext = np.stack([f.extents for f in frames])
    assert np.all(ext[:, 0] >= ext[:, 2])
    assert any(f.reflected for f in frames) and not all(f.reflected for f in frames)


def test_batched_equals_single(stones12, grain):
    meshes = [grain, *stones12[:4]]
    frames = principal_frames(meshes)
    for mesh, f in zip(meshes, frames, strict=True):
        one = principal_frame(mesh)
        np.testing.assert_allclose(f.rotation, one.rotation, rtol=0, atol=1e-12)
        np.testing.assert_allclose(f.moments, one.moments, rtol=1e-13)
        assert f.reflected == one.reflected
    shared = principal_frames(np.stack([grain.vertices, grain.vertices * 2]), grain.faces)
    np.testing.assert_allclose(shared[0].rotation, frames[0].rotation, atol=1e-12)
    np.testing.assert_allclose(shared[1].rotation, frames[0].rotation, atol=1e-12)
    np.testing.assert_allclose(shared[1].extents, 2 * frames[0].extents, rtol=1e-12)
    np.testing.assert_allclose(shared[1].moments, 32 * frames[0].moments, rtol=1e-12)


def test_degenerate_sphere_is_deterministic(unit_sphere):
    a, b = principal_frame(unit_sphere), principal_frame(unit_sphere)
    np.testing.assert_array_equal(a.rotation, b.rotation)
    np.testing.assert_allclose(a.rotation @ a.rotation.T, np.eye(3), atol=1e-12)
    np.testing.assert_allclose(a.extents, 2.0, rtol=2e-3)


def _mirror_rotate(mesh, q, shift, mirror, shapes):
    rot = shapes.rotation_from_quaternion(q)
    if mirror:
        rot = rot @ np.diag([1.0, -1.0, 1.0])
    return mesh.transformed(rot, np.asarray(shift))


quaternions = st.lists(st.floats(-1, 1), min_size=4, max_size=4).filter(
    lambda q: np.linalg.norm(q) > 0.1)
shifts = st.lists(st.floats(-100, 100), min_size=3, max_size=3)


@settings(max_examples=40, deadline=None)
@given(q=quaternions, shift=shifts, mirror=st.booleans(), seed=st.integers(0, 10_000))
def test_alignment_invariant_irregular_grain(shapes, q, shift, mirror, seed):
    grain = shapes.irregular(seed=seed, subdivisions=2)
    ref, ref_frame = align(grain)
    moved = _mirror_rotate(grain, q, shift, mirror, shapes)
    aligned, frame = align(moved)
    scale = np.cbrt(mass_properties(grain).volume[0])
    np.testing.assert_allclose(aligned.vertices, ref.vertices, rtol=0, atol=1e-9 * scale)
    np.testing.assert_array_equal(aligned.faces, ref.faces)
    np.testing.assert_allclose(frame.moments, ref_frame.moments, rtol=1e-9)
    np.testing.assert_allclose(frame.extents, ref_frame.extents, rtol=1e-9)
    assert frame.reflected == (ref_frame.reflected != mirror)


@settings(max_examples=10, deadline=None)
@given(q=quaternions, shift=shifts, mirror=st.booleans(), index=st.integers(0, 11))
def test_alignment_invariant_real_stones(stones12, shapes, q, shift, mirror, index):
    stone = stones12[index]
    ref, _ = align(stone)
    aligned, _ = align(_mirror_rotate(stone, q, shift, mirror, shapes))
    scale = np.cbrt(mass_properties(stone).volume[0])
    np.testing.assert_allclose(aligned.vertices, ref.vertices, rtol=0, atol=1e-9 * scale)
    np.testing.assert_array_equal(aligned.faces, ref.faces)


def test_frame_apply_and_dict(grain):
    aligned, frame = align(grain)
    np.testing.assert_allclose(frame.apply(grain.vertices), aligned.vertices, atol=1e-13)
    d = frame.to_dict()
    assert set(d) == {"rotation", "centroid", "moments", "reflected", "extents"}
    assert isinstance(d["reflected"], bool) and len(d["rotation"]) == 3
    assert aligned.name == grain.name


def test_bad_input(grain):
    with pytest.raises(ParameterError, match="`mesh` must be a TriangleMesh, got list"):
        principal_frame([grain])
    with pytest.raises(ParameterError, match="`mass` must describe the 1 grains, got 2"):
        principal_frames(grain, mass=mass_properties([grain, grain]))
    with pytest.raises(ParameterError, match="`faces` is only for a .* got it with TriangleMesh"):
        principal_frames(grain, grain.faces)
    with pytest.raises(ParameterError, match="`faces` is required"):
        principal_frames(grain.vertices[None])
    with pytest.raises(ParameterError, match="`mass` must be a MassProperties, got dict"):
        principal_frames(grain, mass={})
    with pytest.raises(ParameterError, match=r"`rotation` must have shape \(3, 3\), got \(2, 2\)"):
        Frame(rotation=np.eye(2), centroid=np.zeros(3), moments=np.ones(3), reflected=False,
              extents=np.ones(3))
    with pytest.raises(ParameterError, match=r"`points` must be an \(N, 3\) array"):
        principal_frame(grain).apply(np.zeros(3))
