"""check_mesh: repairs against closed forms and invariances."""

from __future__ import annotations

import re

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from io_helpers import exact_volume

from grainshape import TriangleMesh
from grainshape.errors import MeshQualityError
from grainshape.io import check_mesh


def _edge_use(faces):
    e = np.sort(np.concatenate([faces[:, [0, 1]], faces[:, [1, 2]], faces[:, [2, 0]]]), axis=1)
    return np.unique(e, axis=0, return_counts=True)[1]


def _consistent(faces):
    """Every directed edge appears once: neighbours traverse shared edges in opposite directions."""
    d = np.concatenate([faces[:, [0, 1]], faces[:, [1, 2]], faces[:, [2, 0]]])
    return len(np.unique(d, axis=0)) == len(d)


def test_clean_mesh_comes_back_unchanged(unit_sphere):
    out = check_mesh(unit_sphere)
    assert out is unit_sphere and out.notes == ()


def test_triangle_soup_is_merged(cube):
    soup = TriangleMesh(cube.triangles.reshape(-1, 3), np.arange(36).reshape(-1, 3), name="soup")
    out = check_mesh(soup)
    assert len(out.vertices) == 8 and len(out.faces) == 12
    assert out.notes == ("merged 28 duplicate vertices",)
    assert exact_volume(out.vertices, out.faces) == pytest.approx(8.0, rel=1e-14)


def test_near_duplicates_within_tolerance_are_merged(cube):
    soup = cube.triangles.reshape(-1, 3)
    jitter = np.where(np.arange(36)[:, None] % 2 == 0, 1e-13, 0.0)
    out = check_mesh(TriangleMesh(soup + jitter, np.arange(36).reshape(-1, 3)))
    assert len(out.vertices) == 8 and _consistent(out.faces)


def test_degenerate_and_duplicate_faces_are_removed(cube):
    extra = np.array([[0, 0, 1], [2, 5, 5], cube.faces[3], cube.faces[3][::-1]])
    mesh = cube.with_(faces=np.vstack([cube.faces, extra]))
    out = check_mesh(mesh)
    assert len(out.faces) == 12
    assert "removed 2 degenerate faces (2 with a repeated vertex, 0 of zero area)" in out.notes
    assert "removed 2 duplicate faces" in out.notes
    assert exact_volume(out.vertices, out.faces) == pytest.approx(8.0, rel=1e-14)


def test_zero_area_face_is_removed():
    # a tetrahedron plus a collinear sliver (0, 1, 4) on the midpoint of edge 0-1: edge 0-1 is
    # used three times until the zero-area face goes, and vertex 4 is then unused
    v = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [0, 0, 1], [0.5, 0, 0]], float)
    f = np.array([[0, 2, 1], [0, 1, 3], [0, 3, 2], [1, 2, 3], [0, 1, 4]])
    out = check_mesh(TriangleMesh(v, f, source="sliver.obj"))
    assert "removed 1 degenerate faces (0 with a repeated vertex, 1 of zero area)" in out.notes
    assert len(out.vertices) == 4
    assert exact_volume(out.vertices, out.faces) == pytest.approx(1 / 6)


def test_zero_area_note():
    v = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [0, 0, 1], [0.5, 0, 0]], float)
    # split edge 0-1 of the tetrahedron at vertex 4; add the zero-area triangle (0, 4, 1) twice
    # with opposite orientations so that the mesh stays closed only after removal
    f = np.array([[0, 2, 4], [4, 2, 1], [0, 4, 3], [4, 1, 3], [0, 3, 2], [1, 2, 3]])
    out = check_mesh(TriangleMesh(v, np.vstack([f, [[0, 4, 1]]])))
    assert any("1 of zero area" in n for n in out.notes)
    assert exact_volume(out.vertices, out.faces) == pytest.approx(1 / 6)


@pytest.mark.parametrize("kind, expected", [("one", 3), ("neighbours", 4), ("apart", 6)])
def test_open_mesh_counts_boundary_edges(unit_sphere, kind, expected):
    f = unit_sphere.faces
    shared = np.array([len(set(f[0]) & set(g)) for g in f[:200].tolist()])
    other = {"one": [], "neighbours": [int(np.flatnonzero(shared == 2)[0])],
             "apart": [int(np.flatnonzero(shared == 0)[0])]}[kind]
    mesh = unit_sphere.with_(faces=np.delete(f, [0, *other], axis=0), source="holey.stl")
    with pytest.raises(MeshQualityError,
                       match=rf"^holey\.stl: is not a closed surface: {expected} boundary edges"):
        check_mesh(mesh)


def test_non_manifold_edges(cube):
    # two cubes sharing one edge: that edge is used by four faces
    other = cube.vertices + np.array([2.0, 2.0, 0.0])
    v = np.vstack([cube.vertices, other])
    f = np.vstack([cube.faces, cube.faces + 8])
    out_v, inv = np.unique(np.round(v, 12), axis=0, return_inverse=True)
    mesh = TriangleMesh(out_v, inv.reshape(-1)[f], source="bowtie.off")
    with pytest.raises(MeshQualityError, match=r"0 boundary edges .* and 1 non-manifold edges"):
        check_mesh(mesh)


def test_inside_out_and_mirrored_meshes_become_outward(ellipsoid):
    vol = exact_volume(ellipsoid.vertices, ellipsoid.faces)
    inverted = check_mesh(ellipsoid.with_(faces=ellipsoid.faces[:, ::-1]))
    assert exact_volume(inverted.vertices, inverted.faces) == pytest.approx(vol, rel=1e-13)
    assert any(re.match(r"reversed 20480 of 20480 faces", n) for n in inverted.notes)
    mirrored = ellipsoid.with_(vertices=ellipsoid.vertices * [-1.0, 1.0, 1.0])  # faces now inward
    out = check_mesh(mirrored)
    assert exact_volume(out.vertices, out.faces) == pytest.approx(vol, rel=1e-13)


@settings(max_examples=25, deadline=None)
@given(seed=st.integers(0, 2**32 - 1), share=st.floats(0.01, 0.99))
def test_random_flips_are_undone(seed, share):
    import trimesh

    s = trimesh.creation.icosphere(subdivisions=2)
    rng = np.random.default_rng(seed)
    flip = rng.uniform(size=len(s.faces)) < share
    f = s.faces.copy()
    f[flip] = f[flip][:, ::-1]
    out = check_mesh(TriangleMesh(s.vertices, f))
    np.testing.assert_array_equal(out.faces, s.faces)  # exactly the original orientation back
    assert exact_volume(out.vertices, out.faces) > 0


def test_largest_component_is_kept(cube, unit_sphere):
    small = unit_sphere.vertices * 0.1 + 10.0  # volume ~ 4.19e-3, far away, inward-oriented
    v = np.vstack([small, cube.vertices])
    f = np.vstack([unit_sphere.faces[:, ::-1], cube.faces + len(small)])
    out = check_mesh(TriangleMesh(v, f, name="two"))
    assert len(out.vertices) == 8 and len(out.faces) == 12
    assert exact_volume(out.vertices, out.faces) == pytest.approx(8.0)
    note = next(n for n in out.notes if n.startswith("kept the largest"))
    assert re.match(r"kept the largest of 2 components \(others: volumes 0\.004\d+; 0\.052% of", note)


def test_zero_volume_and_too_small(tmp_path):
    flat = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [1, 1, 0]], float)  # closed but flat
    f = np.array([[0, 1, 2], [0, 2, 3], [0, 3, 1], [1, 3, 2]])
    with pytest.raises(MeshQualityError, match=r"^flat\.ply: has zero or negative volume"):
        check_mesh(TriangleMesh(flat, f, source="flat.ply"))
    with pytest.raises(MeshQualityError, match="tiny: has 3 vertices and 1 faces"):
        check_mesh(TriangleMesh(np.eye(3), [[0, 1, 2]], name="tiny"))


def test_real_stone_with_two_components():
    from grainshape.datasets import stones

    s = next(s for s in stones() if s.name == "stone_106")
    assert any(n.startswith("kept the largest of 2 components") for n in s.notes)
    assert (_edge_use(s.faces) == 2).all() and _consistent(s.faces)


@pytest.mark.parametrize("compiled", [True, False])
def test_winding_number_of_a_closed_sphere_is_one_inside_zero_outside_minus_one_reversed(
        compiled):
    from scipy.spatial import ConvexHull

    from grainshape.io._check import winding_number
    from grainshape.sphere import fibonacci

    u = np.asarray(getattr(fibonacci(400), "directions", fibonacci(400)))
    f = ConvexHull(u).simplices
    t = u[f]
    out = np.einsum("ij,ij->i", t[:, 0], np.cross(t[:, 1], t[:, 2])) < 0
    f[out] = f[out][:, ::-1]
    rng = np.random.default_rng(5)
    for p in rng.uniform(-0.9, 0.9, size=(5, 3)) / np.sqrt(3):
        assert winding_number(u, f, p, compiled=compiled) == pytest.approx(1.0, abs=1e-9)
        assert winding_number(u, f[:, ::-1], p, compiled=compiled) == pytest.approx(-1.0,
                                                                                    abs=1e-9)
    for p in ([2.0, 0.0, 0.0], [0.3, -1.5, 0.9]):
        assert winding_number(u, f, p, compiled=compiled) == pytest.approx(0.0, abs=1e-9)
    p = np.array([0.1, 0.2, -0.3])
    assert winding_number(u, f, p) == pytest.approx(winding_number(u, f, p, compiled=False),
                                                    abs=1e-12)
