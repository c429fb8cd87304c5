"""The implicit surface's parts: the compiled distance, the one-solid rule, the band mismatch
and the repair of the normals' orientation (stone_106's pit)."""

from __future__ import annotations

import numpy as np
import pytest

from grainshape.datasets import stones
from grainshape.geometry import descriptors
from grainshape.io import check_mesh
from grainshape.io._imls import _compiled, imls_values
from grainshape.io._implicit import _one_solid, band_mismatch
from grainshape.io._orient import OrientationTree, orientation_tree, subtree_flips
from grainshape.scan import simulate_scan, surface_from_scan

TARGETS = {"volume": 0.02, "area": 0.05, "sphericity": 0.03}


def _sphere_field(n=41, r=1.0, g=0.08):
    x = (np.arange(n) - n // 2) * g
    xx, yy, zz = np.meshgrid(x, x, x, indexing="ij")
    return np.sqrt(xx**2 + yy**2 + zz**2) - r, (xx, yy, zz)


def test_compiled_distance_agrees_with_the_array_expressions():
    if _compiled() is None:
        pytest.skip("numba not installed (or GRAINSHAPE_NO_NUMBA set)")
    rng = np.random.default_rng(3)
    n, m, k = 500, 300, 12
    pts = rng.normal(size=(n, 3))
    nrm = rng.normal(size=(n, 3))
    nrm /= np.linalg.norm(nrm, axis=1, keepdims=True)
    fr = rng.normal(size=(n, 2, 3))
    c = rng.normal(size=(n, 3))
    reach = rng.uniform(0.1, 1.0, n)
    width = rng.uniform(0.2, 0.5, n)
    x = rng.normal(size=(m, 3))
    nb = rng.integers(0, n, size=(m, k))
    d = np.linalg.norm(x[:, None] - pts[nb], axis=2)
    a = imls_values(x, nb, d, pts, nrm, width, fr, c, reach)
    b = imls_values(x, nb, d, pts, nrm, width, fr, c, reach, compiled=False)
    np.testing.assert_allclose(a, b, rtol=1e-10, atol=1e-12)


def test_the_distance_of_a_plane_is_the_height_above_it():
    """Points of the plane z = 0 with normal +z and flat quadrics: f(x) = x_z exactly."""
    rng = np.random.default_rng(0)
    pts = np.c_[rng.uniform(-1, 1, (200, 2)), np.zeros(200)]
    nrm = np.tile([0.0, 0.0, 1.0], (200, 1))
    fr = np.tile(np.array([[1.0, 0, 0], [0, 1.0, 0]]), (200, 1, 1))
    x = np.c_[rng.uniform(-0.5, 0.5, (50, 2)), rng.uniform(-0.3, 0.3, 50)]
    nb = np.argsort(np.linalg.norm(x[:, None] - pts[None], axis=2), axis=1)[:, :12]
    d = np.linalg.norm(x[:, None] - pts[nb], axis=2)
    for compiled in (True, False):
        f = imls_values(x, nb, d, pts, nrm, np.full(200, 0.2), fr, np.zeros((200, 3)),
                        np.ones(200), compiled=compiled)
        np.testing.assert_allclose(f, x[:, 2], atol=1e-12)


def test_one_solid_drops_specks_and_fills_bubbles():
    f, (xx, yy, zz) = _sphere_field()
    speck = np.sqrt((xx - 1.3) ** 2 + yy**2 + zz**2) - 0.15     # a speck outside the sphere
    bubble = 0.3 - np.sqrt(xx**2 + yy**2 + zz**2)                # a cavity inside it
    values = np.minimum(np.maximum(f, bubble), speck)
    out = _one_solid(values, 9.0)
    inside = out < 0
    from scipy import ndimage

    assert ndimage.label(inside, structure=np.ones((3, 3, 3)))[1] == 1
    assert ndimage.label(~inside, structure=np.ones((3, 3, 3)))[1] == 1
    np.testing.assert_array_equal(inside, f < 0)  # exactly the sphere's solid
    # the nodes next to the kept surface keep their values
    keep = np.abs(f) < 0.1
    np.testing.assert_array_equal(out[keep], values[keep])


def test_band_mismatch_finds_a_wrong_sign_patch_only():
    f, (xx, yy, zz) = _sphere_field()
    near = np.abs(f) < 0.25
    values = np.where(near, f, np.sign(f) * 9.0)
    assert not band_mismatch(values, near).any()
    patch = near & (zz > 0.7)                       # a cap whose distance has the wrong sign
    wrong = np.where(patch, -values, values)
    bad = band_mismatch(wrong, near)
    assert bad.any() and (bad <= patch).all()


def test_subtree_flips_are_the_subtrees_holding_most_blamed_points():
    """A random tree: each proposed mask is one subtree (its root and every descendant,
    checked by walking up the parents), holds more than half of the blamed points, and the
    masks are nested."""
    rng = np.random.default_rng(1)
    pts = rng.normal(size=(300, 3))
    nrm = pts / np.linalg.norm(pts, axis=1, keepdims=True)
    _, _, tree = orientation_tree(pts, nrm)
    assert isinstance(tree, OrientationTree)
    n = len(pts)
    leaf = int(tree.order[-1])
    blamed = np.array([leaf] * 5 + [int(tree.parent[leaf])] * 3)
    masks = subtree_flips(tree, blamed, tries=50)
    assert masks
    for mask in masks:
        root = [i for i in np.flatnonzero(mask) if not mask[tree.parent[i]]
                or tree.parent[i] == i]
        assert len(root) == 1
        for i in range(n):  # i is in the mask iff root[0] is i or one of its ancestors
            a, hit = i, i == root[0]
            while tree.parent[a] != a and not hit:
                a = tree.parent[a]
                hit = a == root[0]
            assert mask[i] == hit
        assert np.isin(blamed, np.flatnonzero(mask)).sum() > len(blamed) / 2
        assert mask.sum() <= n / 2
    sizes = [m.sum() for m in masks]
    assert all((masks[i] <= masks[i + 1]).all() for i in range(len(masks) - 1))
    assert sizes == sorted(sizes)


@pytest.mark.slow
def test_the_pit_of_stone_106_is_reconstructed():
    """The vertex set of a decimated scanner mesh of stone_106, whose pit (a cavity of 1.5 % of
    the area behind a narrow neck) had its walls' normals facing into the solid: the implicit
    surface then ran along the band's edge (area 6.5 % high, sphericity 7.4 % low)."""
    truth = stones()[106]
    scan = simulate_scan(truth, kind="vertices", vertex_base=2, levels=(0, 4),
                         refine_power=25.0, noise=0.0, normals=None, rng=106)
    mesh, rep = surface_from_scan(scan.points)
    assert rep.surface == "implicit"
    a, b = descriptors([check_mesh(mesh)]).table(), descriptors([truth]).table()
    err = {k: abs(a[k][0] / b[k][0] - 1) for k in TARGETS}
    assert all(err[k] <= TARGETS[k] for k in TARGETS), err
    assert err["sphericity"] < 0.02, err


def _noisy_sphere(n=3000, seed=0):
    from scipy.spatial import cKDTree

    rng = np.random.default_rng(seed)
    p = rng.normal(size=(n, 3))
    p /= np.linalg.norm(p, axis=1, keepdims=True)
    p += 0.003 * rng.normal(size=p.shape)
    return p, cKDTree(p).query(p, k=17)[1]


def test_compiled_neighbourhood_planes_agree_with_numpy_eigh():
    from grainshape.io._planes import _compiled as planes_compiled
    from grainshape.io._planes import neighbourhood_planes

    if planes_compiled() is None:
        pytest.skip("numba not installed (or GRAINSHAPE_NO_NUMBA set)")
    p, nb = _noisy_sphere()
    c1, n1 = neighbourhood_planes(p, nb)
    c2, n2 = neighbourhood_planes(p, nb, compiled=False)
    np.testing.assert_allclose(c1, c2, atol=1e-14)
    np.testing.assert_allclose(np.abs(np.einsum("ij,ij->i", n1, n2)), 1.0, atol=1e-10)
    # the plane of points of a sphere is nearly normal to the radius
    assert np.median(np.abs(np.einsum("ij,ij->i", n1, c1 / np.linalg.norm(c1, axis=1)[:, None]))) > 0.99
    # degenerate neighbourhoods: collinear and coincident points give a unit vector
    line = np.c_[np.linspace(0, 1, 17), np.zeros((17, 2))]
    for q in (line, np.zeros((17, 3))):
        _, n = neighbourhood_planes(q, np.arange(17)[None])
        assert np.linalg.norm(n) == pytest.approx(1.0)
    assert abs(neighbourhood_planes(line, np.arange(17)[None])[1][0, 0]) < 1e-12


def test_compiled_quadrics_agree_and_give_the_curvature_of_a_sphere():
    from grainshape.io._imls import _compiled_quadrics, quadric_fits
    from grainshape.mesh import plane_bases

    p, nb = _noisy_sphere(seed=1)
    nrm = p / np.linalg.norm(p, axis=1, keepdims=True)
    fr = np.stack(plane_bases(nrm), axis=1)
    c2, r2 = quadric_fits(p, nrm, fr, nb[:, 1:13], 1e-3, compiled=False)
    # z = -t^2 / (2 R) on the unit sphere: c0 = c2 = -1/2, c1 = 0 (medians: noisy points)
    np.testing.assert_allclose(np.median(c2, axis=0), [-0.5, 0.0, -0.5], atol=0.08)
    if _compiled_quadrics() is None:
        pytest.skip("numba not installed (or GRAINSHAPE_NO_NUMBA set)")
    c1, r1 = quadric_fits(p, nrm, fr, nb[:, 1:13], 1e-3)
    np.testing.assert_allclose(c1, c2, rtol=1e-9, atol=1e-9 * np.abs(c2).max())
    np.testing.assert_allclose(r1, r2, rtol=1e-12)


def test_check_shell_returns_a_clean_marched_mesh_as_check_mesh_would():
    from grainshape.io._check import check_shell
    from grainshape.io._marching import marching_tetrahedra
    from grainshape.mesh import TriangleMesh

    values, _ = _sphere_field()
    v, f = marching_tetrahedra(values, np.full(3, -20 * 0.08), 0.08)
    mesh = TriangleMesh(v, f, name="ball")
    full = check_mesh(mesh)
    assert np.array_equal(full.vertices, v) and np.array_equal(full.faces, f)
    assert check_shell(mesh) is mesh
    # a duplicated vertex (a face re-pointed to a copy of its corner): check_shell does what
    # check_mesh does, the copy merged with a note
    v2 = np.vstack([v, v[f[0, 0]]])
    f2 = f.copy()
    f2[0, 0] = len(v)
    dup = TriangleMesh(v2, f2, name="ball")
    a, b = check_shell(dup), check_mesh(dup)
    assert np.array_equal(a.vertices, b.vertices) and np.array_equal(a.faces, b.faces)
    assert a.notes == b.notes and any("merged 1 duplicate" in n for n in a.notes)


def test_check_shell_keeps_the_slivers_of_a_closed_shell_as_check_mesh_does():
    # a closed cube whose face diagonal carries a midpoint and a zero-area face closing it (as
    # the marching tetrahedra make when the zero set passes at a node): the same mesh and notes
    # as check_mesh, and the note says the sliver was kept; a shell with a repeated-vertex face
    # as well goes to check_mesh whole
    from scipy.spatial import ConvexHull

    from grainshape.io._check import check_shell
    from grainshape.mesh import TriangleMesh

    corners = np.array([[x, y, z] for x in (0.0, 10.0) for y in (0.0, 10.0) for z in (0.0, 10.0)])
    f = ConvexHull(corners).simplices
    t = corners[f] - 5.0
    f[np.einsum("ij,ij->i", t[:, 0], np.cross(t[:, 1], t[:, 2])) < 0] = f[np.einsum(
        "ij,ij->i", t[:, 0], np.cross(t[:, 1], t[:, 2])) < 0][:, ::-1]
    p0, p1, p2 = (int(i) for i in f[0])
    v = np.vstack([corners, (corners[p0] + corners[p2]) / 2.0])
    f = np.vstack([[[p0, p1, 8], [8, p1, p2], [p0, 8, p2]], f[1:]])
    mesh = TriangleMesh(v, f, name="cube", notes=("made here",))
    a, b = check_shell(mesh), check_mesh(mesh)
    assert np.array_equal(a.vertices, b.vertices) and np.array_equal(a.faces, b.faces)
    assert a.notes == b.notes == ("made here", "kept 1 zero-area sliver faces that close the "
                                               "surface")
    f2 = np.vstack([f, [[0, 0, 1]]])
    c, d = check_shell(TriangleMesh(v, f2, name="cube")), check_mesh(TriangleMesh(v, f2,
                                                                                 name="cube"))
    assert np.array_equal(c.faces, d.faces) and c.notes == d.notes
    assert any("removed 1 degenerate" in n for n in c.notes)


def test_unsupported_area_agrees_with_the_rule_applied_to_every_triangle():
    from scipy.sparse import coo_matrix
    from scipy.sparse.csgraph import connected_components
    from scipy.spatial import cKDTree

    from grainshape.io import _gaps

    truth = stones()[5]
    scan = simulate_scan(truth, noise=0.0, holes=3, hole_size=0.02, rng=5)
    pts = scan.points
    s = cKDTree(pts).query(pts, k=4)[0][:, 3]
    v, f = np.asarray(truth.vertices), np.asarray(truth.faces)
    # every triangle's centroid against its 6 nearest points, as the module docstring states
    a, b, c = v[f[:, 0]], v[f[:, 1]], v[f[:, 2]]
    area = 0.5 * np.linalg.norm(np.cross(b - a, c - a), axis=1)
    diag = float(np.linalg.norm(np.ptp(pts, axis=0)))
    d, nb = cKDTree(pts).query((a + b + c) / 3, k=6)
    rho, far = s[nb].max(axis=1), d[:, 0]
    core = (far > _gaps.GAP_FACTOR * rho) & (far > _gaps.GAP_FLOOR * diag)
    gap = core | (far > _gaps.GROW_FACTOR * rho) & (far > 0.5 * _gaps.GAP_FLOOR * diag)
    fa, fb = _gaps._face_pairs(f)
    sel = gap[fa] & gap[fb]
    _, lab = connected_components(coo_matrix((np.ones(int(sel.sum())), (fa[sel], fb[sel])),
                                             shape=(len(f), len(f))), directed=False)
    has_core = np.zeros(lab.max() + 1, bool)
    has_core[lab[core]] = True
    un = gap & has_core[lab]
    expected = (area[un].sum() / area.sum(),
                np.bincount(lab[un], weights=area[un]).max() / area.sum())
    total, largest = _gaps.unsupported_area(v, f, pts, s)
    assert total > 0.005  # the holes are found
    assert (total, largest) == pytest.approx(expected, rel=1e-12)
    # no hole: nothing unsupported
    full = simulate_scan(truth, noise=0.0, rng=5).points
    assert _gaps.unsupported_area(v, f, full, cKDTree(full).query(full, k=4)[0][:, 3]) == (0.0, 0.0)


def test_neighbours_renumbered_among_the_kept_points_are_theirs():
    from scipy.spatial import cKDTree

    from grainshape.io._scan import _sub_neighbours

    rng = np.random.default_rng(8)
    pts = rng.normal(size=(2000, 3))
    keep = rng.random(2000) > 0.01
    nb = cKDTree(pts).query(pts, k=17)[1]
    sub = _sub_neighbours(nb, keep)
    fresh = cKDTree(pts[keep]).query(pts[keep], k=17)[1]
    whole = ~(sub < 0).any(axis=1)
    assert 0.5 < whole.mean() < 1.0  # some rows lost a neighbour and are searched again
    assert np.array_equal(sub[whole], fresh[whole])


def test_a_forced_fit_says_it_was_asked_for_and_how_much_lies_off_it():
    import re

    concave = simulate_scan(stones()[54], n_points=20_000, noise=0.005, rng=54)
    auto = surface_from_scan(concave.points, None, concave.normals)[1]
    assert auto.surface == "implicit"
    rep = surface_from_scan(concave.points, None, concave.normals, surface="fit")[1]
    assert rep.surface == "fit"
    assert rep.surface_reason.startswith("asked for (surface='fit'): ")
    share = float(re.search(r"([0-9.]+)% of the sampled surface lies off", rep.surface_reason)[1])
    assert share > 1.0 and "more than the 1%" in rep.surface_reason
    assert "one radial surface" not in rep.surface_reason
    star = simulate_scan(stones()[5], n_points=20_000, noise=0.005, rng=5)
    rep = surface_from_scan(star.points, None, star.normals, surface="fit")[1]
    assert rep.surface_reason.startswith("asked for (surface='fit'): ")
    assert "more than" not in rep.surface_reason
