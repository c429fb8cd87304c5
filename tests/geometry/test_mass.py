"""Exact mass properties: closed forms, hand values, trimesh on real stones, batching."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from grainshape import MeshQualityError, ParameterError, TriangleMesh
from grainshape.geometry import (
    MassProperties,
    mass_properties,
    shared_mass_properties,
    third_moments,
)


def box_inertia(sides) -> np.ndarray:
    a, b, c = sides
    m = a * b * c
    return np.diag([m / 12 * (b * b + c * c), m / 12 * (a * a + c * c), m / 12 * (a * a + b * b)])


def test_cube_closed_form(cube):
    p = mass_properties(cube)
    assert isinstance(p, MassProperties) and len(p) == 1
    np.testing.assert_allclose(p.volume, [8.0], rtol=1e-14)
    np.testing.assert_allclose(p.area, [24.0], rtol=1e-14)
    np.testing.assert_allclose(p.centroid, [[1.0, 2.0, 3.0]], rtol=1e-14)
    np.testing.assert_allclose(p.inertia[0], 16.0 / 3.0 * np.eye(3), rtol=1e-13, atol=1e-13)
    np.testing.assert_allclose(p.principal_moments, [[16 / 3] * 3], rtol=1e-13)
    np.testing.assert_allclose(p.equivalent_diameter, [(48 / np.pi) ** (1 / 3)], rtol=1e-14)


def test_rotated_far_box_closed_form(shapes, rng):
    """A (3, 2, 1) box, rotated and moved far from the origin: exact values, no cancellation."""
    rot = shapes.random_rotation(rng)
    shift = np.array([1e4, -2e4, 5e3])
    p = mass_properties(shapes.box((3.0, 2.0, 1.0), rot, shift))
    np.testing.assert_allclose(p.volume, [6.0], rtol=1e-12)
    np.testing.assert_allclose(p.area, [22.0], rtol=1e-12)
    np.testing.assert_allclose(p.centroid[0], shift, rtol=1e-14, atol=1e-9)
    np.testing.assert_allclose(p.inertia[0], rot @ box_inertia((3, 2, 1)) @ rot.T, atol=1e-9)


def test_unit_tetrahedron_hand_values(shapes):
    p = mass_properties(shapes.tetra([[0, 0, 0], [1, 0, 0], [0, 1, 0], [0, 0, 1]]))
    np.testing.assert_allclose(p.volume, [1 / 6], rtol=1e-15)
    np.testing.assert_allclose(p.area, [1.5 + np.sqrt(3) / 2], rtol=1e-15)
    np.testing.assert_allclose(p.centroid, [[0.25, 0.25, 0.25]], rtol=1e-15)
    # ∫x² = 1/60, ∫xy = 1/120 over the unit tetrahedron -> about the centroid
    # C_xx = 1/60 - V/16 = 1/160, C_xy = 1/120 - V/16 = -1/480; I = tr(C) Id - C.
    expected = np.full((3, 3), 1 / 480) + np.eye(3) * (1 / 80 - 1 / 480)
    np.testing.assert_allclose(p.inertia[0], expected, rtol=1e-13)
    # ∫(x - 1/4)^3 dV = 1/120 - 3/4 * 1/60 + 3/16 * 1/24 - 1/64 * 1/6 = 1/960
    np.testing.assert_allclose(third_moments(shapes.tetra(
        [[0, 0, 0], [1, 0, 0], [0, 1, 0], [0, 0, 1]])), [[1 / 960] * 3], rtol=1e-12)


def test_octahedron_closed_form():
    v = np.array([[1, 0, 0], [-1, 0, 0], [0, 1, 0], [0, -1, 0], [0, 0, 1], [0, 0, -1]], float)
    faces = []
    for sx in (0, 1):
        for sy in (2, 3):
            for sz in (4, 5):
                tri = [sx, sy, sz]
                if np.linalg.det(v[tri]) < 0:
                    tri = tri[::-1]
                faces.append(tri)
    p = mass_properties(TriangleMesh(v, faces))
    np.testing.assert_allclose(p.volume, [4 / 3], rtol=1e-15)
    np.testing.assert_allclose(p.area, [4 * np.sqrt(3)], rtol=1e-15)
    # ∫x² over |x|+|y|+|z| <= 1 is 8 * 2/120 = 2/15, so I_xx = 4/15.
    np.testing.assert_allclose(p.inertia[0], 4 / 15 * np.eye(3), rtol=1e-14, atol=1e-15)


def test_sphere_and_ellipsoid_converge_to_closed_forms(unit_sphere, ellipsoid, shapes):
    s = mass_properties(unit_sphere)
    np.testing.assert_allclose(s.volume, [4 / 3 * np.pi], rtol=1e-3)
    np.testing.assert_allclose(s.area, [4 * np.pi], rtol=1e-3)
    np.testing.assert_allclose(s.inertia[0], 2 / 5 * s.volume[0] * np.eye(3), rtol=1e-3,
                               atol=1e-12)
    e = mass_properties(ellipsoid)
    a, b, c = 3.0, 2.0, 1.0
    vol = 4 / 3 * np.pi * a * b * c
    np.testing.assert_allclose(e.volume, [vol], rtol=2e-3)
    np.testing.assert_allclose(np.diag(e.inertia[0]) / e.volume[0],
                               [(b * b + c * c) / 5, (a * a + c * c) / 5, (a * a + b * b) / 5],
                               rtol=3e-3)
    np.testing.assert_allclose(e.centroid, 0.0, atol=1e-12)
    np.testing.assert_allclose(e.area, [shapes.ellipsoid_area(a, b, c)], rtol=3e-3)


def test_ellipsoid_area_formula_against_knud_thomsen(shapes):
    # Knud Thomsen's approximation is within 1.1 %: checks the exact formula used above.
    a, b, c, p = 3.0, 2.0, 1.0, 1.6075
    approx = 4 * np.pi * (((a * b) ** p + (a * c) ** p + (b * c) ** p) / 3) ** (1 / p)
    assert abs(shapes.ellipsoid_area(a, b, c) / approx - 1) < 0.011
    assert shapes.ellipsoid_area(1.0 + 1e-9, 1.0, 1.0 - 1e-9) == pytest.approx(4 * np.pi, rel=1e-6)


def test_matches_trimesh_on_all_real_stones():
    from grainshape.datasets import stones

    meshes = stones()
    assert len(meshes) == 132
    p = mass_properties(meshes)
    for i, stone in enumerate(meshes):
        t = stone.to_trimesh()
        np.testing.assert_allclose(p.volume[i], t.volume, rtol=1e-9)
        np.testing.assert_allclose(p.area[i], t.area, rtol=1e-9)
        scale = np.cbrt(p.volume[i])
        np.testing.assert_allclose(p.centroid[i], t.center_mass, rtol=0, atol=1e-9 * scale)
        inertia = np.asarray(t.moment_inertia)
        np.testing.assert_allclose(p.inertia[i], inertia, rtol=0,
                                   atol=1e-9 * np.abs(inertia).max())


def test_batched_equals_per_grain(stones12, grain, cube):
    meshes = [grain, *stones12[:5], cube]
    batch = mass_properties(meshes)
    for i, mesh in enumerate(meshes):
        one = mass_properties(mesh)
        for name in ("volume", "area", "centroid", "inertia"):
            np.testing.assert_allclose(getattr(batch, name)[i], getattr(one, name)[0],
                                       rtol=1e-13, atol=1e-13 * np.abs(getattr(one, name)).max())


def test_shared_equals_mass_properties(shapes, rng):
    base = shapes.irregular(seed=3)
    grains = [base.with_(vertices=base.vertices * rng.uniform(0.8, 1.2, size=(len(base.vertices), 1))
                         + rng.normal(size=3) * 10) for _ in range(7)]
    shared = shared_mass_properties(np.stack([g.vertices for g in grains]), base.faces)
    flat = mass_properties(grains)
    for name in ("volume", "area", "centroid", "inertia"):
        a, b = getattr(shared, name), getattr(flat, name)
        np.testing.assert_allclose(a, b, rtol=1e-12, atol=1e-12 * np.abs(b).max())
    one = shared_mass_properties(grains[0].vertices, base.faces)      # (V, 3) = one grain
    np.testing.assert_allclose(one.inertia[0], flat.inertia[0], rtol=1e-12)


def test_shared_chunks_match(shapes, rng, monkeypatch):
    from grainshape.geometry import _mass

    base = shapes.irregular(seed=4, subdivisions=2)
    v = base.vertices[None] * rng.uniform(0.5, 2.0, size=(9, 1, 1))
    full = shared_mass_properties(v, base.faces)
    monkeypatch.setattr(_mass, "_CHUNK", 2 * len(base.faces))     # 2 grains per chunk
    chunked = shared_mass_properties(v, base.faces)
    np.testing.assert_array_equal(full.inertia, chunked.inertia)
    monkeypatch.setattr(_mass, "_CHUNK", 100)                      # several chunks of triangles
    np.testing.assert_allclose(mass_properties(list(base.with_(vertices=x) for x in v)).inertia,
                               full.inertia, rtol=1e-12)


def test_third_moment_of_a_pyramid_against_quadrature():
    """Square pyramid, base [-1, 1]^2 at z = 0, apex at z = h: m3 along z by 1D quadrature."""
    from scipy.integrate import quad

    h = 4.0
    v = np.array([[-1, -1, 0], [1, -1, 0], [1, 1, 0], [-1, 1, 0], [0, 0, h]], float)
    faces = np.array([[0, 2, 1], [0, 3, 2], [0, 1, 4], [1, 2, 4], [2, 3, 4], [3, 0, 4]])
    mesh = TriangleMesh(v, faces)

    def section(z):
        return 4 * (1 - z / h) ** 2

    vol = quad(section, 0, h)[0]
    zc = quad(lambda z: z * section(z), 0, h)[0] / vol
    m3 = quad(lambda z: (z - zc) ** 3 * section(z), 0, h)[0]
    np.testing.assert_allclose(mass_properties(mesh).centroid[0], [0, 0, zc], atol=1e-14)
    got = third_moments(mesh)[0]
    np.testing.assert_allclose(got, [0.0, 0.0, m3], rtol=1e-12, atol=1e-13)
    assert m3 > 0                                  # the tail toward the apex dominates


def test_third_moments_of_a_tetrahedron_against_monte_carlo(rng):
    p = rng.normal(size=(4, 3))
    faces = np.array([[0, 2, 1], [0, 1, 3], [0, 3, 2], [1, 2, 3]])
    if np.linalg.det(p[1:] - p[0]) < 0:
        faces = faces[:, ::-1]
    lam = rng.dirichlet(np.ones(4), size=200_000)          # uniform in the tetrahedron
    x = lam @ p
    vol = abs(np.linalg.det(p[1:] - p[0])) / 6
    c = x.mean(axis=0)
    sample = (x - c) ** 3 * vol
    expected, stderr = sample.mean(axis=0), sample.std(axis=0) / np.sqrt(len(x))
    got = third_moments(TriangleMesh(p, faces))[0]
    assert np.all(np.abs(got - expected) < 5 * stderr + 1e-3 * np.abs(sample).mean())


def test_third_moments_in_a_frame(grain, shapes, rng):
    """Frame argument == moving the mesh; mirror flips the sign; translation does not matter."""
    rot = shapes.random_rotation(rng)
    mirror = rot @ np.diag([-1.0, 1.0, 1.0])
    base = third_moments(grain)[0]
    for r in (rot, mirror):
        moved = grain.transformed(r, rng.normal(size=3) * 50)
        np.testing.assert_allclose(third_moments(grain, rotations=r)[0],
                                   third_moments(moved)[0], rtol=1e-9, atol=1e-9 * abs(base).max())
    flipped = grain.transformed(np.diag([-1.0, 1.0, 1.0]))
    np.testing.assert_allclose(third_moments(flipped)[0], base * [-1, 1, 1], rtol=1e-12)
    shared = third_moments(grain.vertices[None], grain.faces, rotations=mirror)
    np.testing.assert_allclose(shared[0], third_moments(grain, rotations=mirror)[0], rtol=1e-12)
    # explicit centroid: about another point the moments change
    c = mass_properties(grain).centroid
    np.testing.assert_allclose(third_moments(grain, centroids=c)[0], base, rtol=1e-14)
    assert not np.allclose(third_moments(grain, centroids=c + 0.5)[0], base)


@settings(max_examples=25, deadline=None)
@given(shift=st.lists(st.floats(-1e3, 1e3), min_size=3, max_size=3),
       scale=st.floats(1e-3, 1e3))
def test_translation_and_scale(shift, scale):
    from hypothesis import assume

    assume(np.isfinite(scale))
    v = np.array([[0, 0, 0], [1, 0, 0], [0, 2, 0], [0, 0, 3], [1, 1, 1]], float)
    faces = np.array([[0, 2, 1], [0, 1, 3], [0, 3, 2], [1, 4, 3], [1, 2, 4], [2, 3, 4]])
    ref = mass_properties(TriangleMesh(v, faces))
    p = mass_properties(TriangleMesh(v * scale + np.array(shift), faces))
    np.testing.assert_allclose(p.volume, ref.volume * scale ** 3, rtol=1e-10)
    np.testing.assert_allclose(p.area, ref.area * scale ** 2, rtol=1e-10)
    np.testing.assert_allclose(p.centroid, ref.centroid * scale + shift, rtol=1e-10,
                               atol=1e-10 * (scale + np.abs(shift).max()))
    np.testing.assert_allclose(p.inertia, ref.inertia * scale ** 5, rtol=1e-8,
                               atol=1e-8 * scale ** 5)


def test_bad_input():
    with pytest.raises(ParameterError, match="`meshes` must be a TriangleMesh"):
        mass_properties(np.zeros((4, 3)))
    with pytest.raises(ParameterError, match="at least one"):
        mass_properties([])
    with pytest.raises(ParameterError, match=r"`meshes\[1\]` must be a TriangleMesh, got str"):
        mass_properties([TriangleMesh(np.eye(3), [[0, 1, 2]]), "x"])
    with pytest.raises(MeshQualityError, match="stone.obj: grain #0 .* has no faces"):
        mass_properties(TriangleMesh(np.eye(3), np.zeros((0, 3)), name="s", source="stone.obj"))
    flat = TriangleMesh(np.eye(3), [[0, 1, 2], [0, 2, 1]], name="flat")
    with pytest.raises(MeshQualityError, match="non-positive or negligible volume"):
        mass_properties(flat)
    tet = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [0, 0, 1]], float)
    inward = TriangleMesh(tet, [[0, 1, 2], [0, 3, 1], [0, 2, 3], [1, 3, 2]], name="inward")
    with pytest.raises(MeshQualityError, match="inward: grain #0 .*volume -0.166"):
        mass_properties(inward)
    nan = TriangleMesh(np.where(tet == 1, np.nan, tet), [[0, 2, 1], [0, 1, 3], [0, 3, 2],
                                                          [1, 2, 3]])
    with pytest.raises(MeshQualityError, match="non-finite"):
        mass_properties(nan)
    good = TriangleMesh(tet, nan.faces)
    with pytest.raises(MeshQualityError, match=r"grain #2 \(bad\) has non-finite"):
        mass_properties([good, good, nan.with_(name="bad"), good])
    faces = np.array([[0, 2, 1], [0, 1, 3], [0, 3, 2], [1, 2, 3]])
    with pytest.raises(ParameterError, match=r"`vertices` must be a \(G, V, 3\) array"):
        shared_mass_properties(np.zeros((2, 4, 2)), faces)
    with pytest.raises(ParameterError, match="`faces` must index vertices 0..3, got indices 1..4"):
        shared_mass_properties(tet[None], faces + 1)
    with pytest.raises(ParameterError, match="`faces` must hold integers"):
        shared_mass_properties(tet[None], faces.astype(float))
    with pytest.raises(ParameterError, match="`vertices` must be finite"):
        shared_mass_properties(np.full((1, 4, 3), np.nan), faces)
    with pytest.raises(MeshQualityError, match="grain #1 has a non-positive"):
        shared_mass_properties(np.stack([tet, tet[[0, 2, 1, 3]]]), faces)
    with pytest.raises(ParameterError, match="`faces` is required"):
        third_moments(tet[None])
    with pytest.raises(ParameterError, match=r"`rotations` must have shape \(3, 3\) or \(1, 3, 3\)"):
        third_moments(tet[None], faces, rotations=np.eye(2))
    with pytest.raises(ParameterError, match=r"`area` must have shape \(G,\) with G = len\(volume\) = 1, got \(2,\)"):
        MassProperties(volume=[1.0], area=[1.0, 2.0], centroid=[[0, 0, 0]], inertia=np.eye(3)[None])
