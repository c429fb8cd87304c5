"""Uneven sampling and concave grains: vertex sets of unevenly refined stones, density gradients
of 50, real stones that are not star-shaped; the local-spacing tests and the implicit surface."""

from __future__ import annotations

import numpy as np
import pytest

from grainshape.datasets import stones
from grainshape.geometry import descriptors, mass_properties
from grainshape.io import check_mesh, clean_points, load_scan
from grainshape.io._marching import marching_tetrahedra
from grainshape.scan import simulate_scan, surface_from_scan, write_scan_ply

#: the targets of a scan against the closed mesh of the same stone (docs/scans.md)
TARGETS = {"volume": 0.02, "area": 0.05, "sphericity": 0.03}
#: the most concave embedded stones: share of 2562 directions crossing the surface more than once
CONCAVE = {54: 0.029, 106: 0.012, 35: 0.010, 114: 0.0066}


def _errors(mesh, truth):
    a, b = descriptors([check_mesh(mesh)]).table(), descriptors([truth]).table()
    return {k: abs(a[k][0] / b[k][0] - 1) for k in TARGETS}


def _within(e):
    return all(e[k] <= TARGETS[k] for k in TARGETS)


def test_marching_tetrahedra_of_a_sphere_is_closed_and_exact():
    g = 0.05
    x = np.arange(-1.3, 1.3 + g / 2, g)
    xx, yy, zz = np.meshgrid(x, x, x, indexing="ij")
    v, f = marching_tetrahedra(np.sqrt(xx**2 + yy**2 + zz**2) - 1.0, (x[0],) * 3, g)
    from grainshape import TriangleMesh

    mesh = check_mesh(TriangleMesh(v, f))  # raises unless closed and orientable
    mp = mass_properties(mesh)
    assert mp.volume[0] == pytest.approx(4 / 3 * np.pi, rel=3e-3)
    assert mp.area[0] == pytest.approx(4 * np.pi, rel=3e-3)


@pytest.mark.parametrize("i", [0, 47, 101])
@pytest.mark.parametrize("levels", [(0, 3), (1, 4)])
def test_uneven_vertex_sets_are_neither_stripped_nor_refused(i, levels):
    """The vertices of a stone refined 1 to 64 times more on one side than on the other (level 0:
    triangles with their 3 corners only), exact or with 0.2 % noise."""
    truth = stones()[i]
    for noise in (0.0, 0.002):
        scan = simulate_scan(truth, kind="vertices", levels=levels, noise=noise, normals=None,
                             rng=i)
        d = np.sort(np.linalg.norm(scan.points[:, None] - scan.points[None, :200], axis=2),
                    axis=0)[1]  # nearest-neighbour spacing of 200 points: it does vary
        assert np.ptp(d) > 0
        cl = clean_points(scan.points)
        assert cl.stray_points + cl.debris_points <= 0.002 * len(scan.points)
        mesh, rep = surface_from_scan(scan.points)
        assert rep.filled_fraction < 0.02, rep
        assert _within(_errors(mesh, truth)), (noise, rep.surface, _errors(mesh, truth))
        if noise == 0.0:
            assert rep.surface == "star"  # a clean vertex set: the triangulation through it


@pytest.mark.parametrize("levels", [(0, 3), (1, 4)])
def test_implicit_surface_is_not_refused_for_holding_more_than_a_fit_that_rounds_edges(levels):
    """stone_128's exact vertex sets: the radial fit rounds its edges off between the sparse
    corners (38 % of the sampled surface off it, the fit's volume 11.5 % under the stone's), the
    implicit surface holds 113 % of the fit's volume and the stone's within 2 %: it is taken,
    the fit's volume being no bound from above (the hull of the points is)."""
    truth = stones()[128]
    scan = simulate_scan(truth, kind="vertices", levels=levels, noise=0.0, normals=None,
                         rng=128)
    mesh, rep = surface_from_scan(scan.points)
    assert rep.surface == "implicit", rep.surface_reason
    assert _within(_errors(mesh, truth)), _errors(mesh, truth)


def test_no_star_attempt_before_the_implicit_surface_when_the_fit_finds_no_surface(monkeypatch):
    """stone_054's unevenly refined vertex set: its radial fit finds the centroid outside the
    points, and the star mesh (52 % folds) is not tried before the implicit surface, which is
    taken within the targets; with the implicit surface failing, the star mesh of a clean
    star-shaped vertex set still rescues a set without a fit."""
    import grainshape.io._scan as scan_module
    from grainshape.errors import MeshQualityError

    calls = []
    real = scan_module.surface_from_points
    monkeypatch.setattr(scan_module, "surface_from_points",
                        lambda *a, **k: calls.append(1) or real(*a, **k))
    truth = stones()[54]
    scan = simulate_scan(truth, kind="vertices", levels=(1, 4), noise=0.0, normals=None, rng=54)
    mesh, rep = surface_from_scan(scan.points)
    assert rep.surface == "implicit" and "describes no surface" in rep.surface_reason, rep
    assert not calls
    assert _within(_errors(mesh, truth)), _errors(mesh, truth)

    def failing(*a, **k):
        raise MeshQualityError("<points>", "made to fail here")

    truth = stones()[0]
    scan = simulate_scan(truth, kind="vertices", levels=(0, 3), noise=0.0, normals=None, rng=0)
    monkeypatch.setattr(scan_module, "_radial_fit", lambda cl, surface, where: (None, "none"))
    monkeypatch.setattr(scan_module, "_implicit", failing)
    mesh, rep = surface_from_scan(scan.points)
    assert rep.surface == "star" and "made to fail here" in rep.surface_reason, rep
    assert calls and _within(_errors(mesh, truth))


def test_density_gradient_of_50_keeps_its_sparse_side():
    truth = stones()[13]
    scan = simulate_scan(truth, noise=0.003, density_ratio=50.0, rng=13)
    cl = clean_points(scan.points, scan.normals)
    assert cl.stray_points + cl.debris_points <= 0.001 * len(scan.points)
    mesh, rep = surface_from_scan(scan.points, None, scan.normals)
    assert rep.surface in ("fit", "implicit") and rep.filled_fraction < 0.01
    assert _within(_errors(mesh, truth))


def test_local_cleaning_drops_flying_points_and_debris_not_sparse_regions():
    rng = np.random.default_rng(4)
    # a plane patch sampled 50 times denser on one half, a flying point above the dense half and
    # a blob away from it
    dense = np.c_[rng.uniform(0, 1, (20_000, 2)), np.zeros(20_000)]
    sparse = np.c_[rng.uniform(1, 2, (400, 2)) * [1, 0.5] + [0, 0.25], np.zeros(400)]
    sparse[:, 1] = rng.uniform(0, 1, 400)
    flying = np.array([[0.5, 0.5, 0.08]])
    blob = 0.01 * rng.normal(size=(40, 3)) + [4.0, 4.0, 4.0]
    pts = np.vstack([dense, sparse, flying, blob])
    cl = clean_points(pts, floor="keep")
    assert cl.stray_points == 1 and cl.debris_points == 40 and cl.debris_groups == 1
    assert len(cl.points) == 20_400


def test_orientation_of_normals_follows_the_surface_into_concavities():
    truth = stones()[54]
    scan = simulate_scan(truth, noise=0.002, rng=1)
    signs = np.random.default_rng(2).choice([-1.0, 1.0], len(scan.points))
    from grainshape.io._implicit import orient_normals

    out, _ = orient_normals(scan.points, scan.normals * signs[:, None])
    agree = np.einsum("ij,ij->i", out, scan.normals) > 0  # simulated normals point outward
    assert agree.mean() > 0.98


@pytest.mark.parametrize("i", sorted(CONCAVE))
def test_concave_stones_get_the_implicit_surface_within_the_targets(i, tmp_path):
    """Clouds of the embedded stones that are the least star-shaped, 0.5 % noise, 1 % stray
    points, without normals: the radial fit leaves points off its surface, the implicit surface
    is used and meets the targets against the closed mesh of the same stone."""
    truth = stones()[i]
    scan = simulate_scan(truth, noise=0.005, outliers=0.01, normals=None, rng=i)
    path = write_scan_ply(scan, tmp_path / f"concave_{i}.ply")
    mesh, rep = load_scan(path)
    assert rep.surface == "implicit", rep.surface_reason
    assert "off the radial fit" in rep.surface_reason
    e = _errors(mesh, truth)
    assert _within(e), e
    assert any("implicit surface" in n for n in mesh.notes)


def test_implicit_surface_of_a_torus_is_refused_for_its_centroid():
    rng = np.random.default_rng(1)
    t = rng.uniform(0, 2 * np.pi, size=(2, 20_000))
    torus = np.c_[(3 + np.cos(t[1])) * np.cos(t[0]), (3 + np.cos(t[1])) * np.sin(t[0]),
                  np.sin(t[1])]
    from grainshape.errors import StarShapeError

    with pytest.raises(StarShapeError, match="torus.xyz: .*(centroid|star-shaped)"):
        surface_from_scan(torus, surface="implicit", source="torus.xyz")


def test_implicit_surface_asked_for_on_a_star_shaped_stone_agrees_with_the_fit():
    truth = stones()[5]
    scan = simulate_scan(truth, noise=0.005, rng=5)
    a, ra = surface_from_scan(scan.points, None, scan.normals, surface="implicit")
    b, rb = surface_from_scan(scan.points, None, scan.normals, surface="fit")
    assert ra.surface == "implicit" and rb.surface == "fit"
    assert _within(_errors(a, truth)) and _within(_errors(b, truth))
    va, vb = mass_properties(check_mesh(a)).volume[0], mass_properties(b).volume[0]
    assert va == pytest.approx(vb, rel=0.01)


@pytest.mark.parametrize("n, axes, old_bulge", [(600, (1.0, 1.0, 1.0), 0.036),
                                                (600, (1.5, 1.0, 0.6), 0.042),
                                                (2000, (1.5, 1.0, 0.6), 0.010)])
def test_implicit_surface_of_sparse_points_follows_their_curvature(n, axes, old_bulge):
    """Exact points with exact normals on a sphere and an ellipsoid, a few hundred of them (the
    spacing a fifth of the radius): the zero set of the distance to each point's osculating
    quadric holds the volume within 0.5 %; to each point's tangent plane it bulged out between
    the points by ``old_bulge`` (+3.6 %, +4.2 %, +1.0 %)."""
    from scipy.spatial import cKDTree

    from grainshape import TriangleMesh
    from grainshape.io._implicit import implicit_surface

    k = np.arange(n) + 0.5
    phi, th = np.arccos(1 - 2 * k / n), np.pi * (1 + 5 ** 0.5) * k
    u = np.c_[np.cos(th) * np.sin(phi), np.sin(th) * np.sin(phi), np.cos(phi)]
    pts = u * axes
    nrm = u / np.array(axes)
    nrm /= np.linalg.norm(nrm, axis=1, keepdims=True)
    spacing = cKDTree(pts).query(pts, k=9)[0][:, 1:].mean(axis=1)
    imp = implicit_surface(pts, nrm, spacing)
    mesh = check_mesh(TriangleMesh(imp.vertices, imp.faces))
    exact = 4 / 3 * np.pi * np.prod(axes)
    assert mass_properties(mesh).volume[0] == pytest.approx(exact, rel=0.005)
    assert old_bulge > 0.005  # what the test guards against


@pytest.mark.parametrize("i", [0, 12])
def test_implicit_surface_of_a_coarse_vertex_set_keeps_the_volume_of_its_mesh(i):
    """The implicit surface of the vertices of a stone refined unevenly (level 0: the stone's
    own 1000 flat triangles, their corners only), asked for: the volume of the closed mesh of
    the same stone within 0.6 % (the tangent-plane distance made it 1.8 % to 2.0 % high)."""
    truth = stones()[i]
    scan = simulate_scan(truth, kind="vertices", levels=(0, 3), noise=0.0, normals=None, rng=i)
    mesh, rep = surface_from_scan(scan.points, surface="implicit")
    assert rep.surface == "implicit"
    v, t = mass_properties(check_mesh(mesh)).volume[0], mass_properties(truth).volume[0]
    assert v == pytest.approx(t, rel=0.006)


@pytest.mark.parametrize("i", [0, 54])
def test_vertex_sets_of_decimated_scanner_meshes_are_read_within_the_targets(i):
    """The vertex set of a decimated scanner mesh: most of the stone in large flat triangles
    (each of its own split in 4 twice, their corners only), a small part refined 256 times:
    10 000 to 45 000 points whose nearest-neighbour spacing varies more than 25 times between
    its 5th and 95th percentiles; exact, and with 0.2 % noise. None is refused, none stripped;
    stone 54 is the most concave of the embedded stones."""
    from scipy.spatial import cKDTree

    truth = stones()[i]
    for noise in (0.0, 0.002):
        scan = simulate_scan(truth, kind="vertices", vertex_base=2, levels=(0, 4),
                             refine_power=25.0, noise=noise, normals=None, rng=i)
        if noise == 0.0:  # (the noise blurs the densest spacings)
            d = cKDTree(scan.points).query(scan.points, k=2)[0][:, 1]
            assert np.percentile(d, 95) > 25 * np.percentile(d, 5)
        assert 10_000 < len(scan.points) < 45_000
        mesh, rep = surface_from_scan(scan.points)
        cl = clean_points(scan.points)
        assert cl.stray_points + cl.debris_points <= 0.002 * len(scan.points)
        assert rep.filled_fraction < 0.02, rep
        e = _errors(mesh, truth)
        assert _within(e), (noise, rep.surface, e)


def test_off_share_counts_the_surface_a_point_samples():
    """The share of the sampled surface off the radial fit weighs each point by its spacing
    squared: 10 sparse points 10 times farther apart than 1000 dense ones stand for as much
    surface as 1000 of them."""
    from grainshape.io._scan import _off_share

    spacing = np.r_[np.full(1000, 0.1), np.full(10, 1.0)]
    off = np.r_[np.zeros(1000, bool), np.ones(10, bool)]
    assert off.mean() < 0.01
    assert _off_share(off, spacing) == pytest.approx(10 / 20)
    among = np.r_[np.ones(1000, bool), np.ones(5, bool), np.zeros(5, bool)]
    assert _off_share(off, spacing, among) == pytest.approx(5 / 15)


def test_star_mesh_that_bridges_is_not_taken_for_a_clean_vertex_set():
    """Stone 60, 0.1 % of whose directions cross the surface twice: the exact vertex set of a
    decimated scanner mesh passes the star triangulation's own checks, but 10 % of that mesh's
    area lies in triangles bridging 4 local spacings and more (its area 8 % high). The auto rule
    leaves it for the implicit surface, within the targets; a star-shaped stone keeps its star
    mesh."""
    from grainshape.io import surface_from_points
    from grainshape.io._scan import STAR_BRIDGING, _bridging_share

    for i, star in ((60, False), (12, True)):
        truth = stones()[i]
        scan = simulate_scan(truth, kind="vertices", vertex_base=2, levels=(0, 4),
                             refine_power=25.0, noise=0.0, normals=None, rng=i)
        cl = clean_points(scan.points)
        share = _bridging_share(surface_from_points(cl.points), cl.points, cl.spacing)
        assert (share <= STAR_BRIDGING) == star, share
        mesh, rep = surface_from_scan(scan.points)
        assert (rep.surface == "star") == star, rep.surface_reason
        assert _within(_errors(mesh, truth)), (i, rep.surface, _errors(mesh, truth))


def test_quick_on_surface_test_agrees_with_the_cloud_wide_one():
    """The points off a radial fit that :func:`on_surface` keeps (their own neighbourhoods
    only) are those that :func:`surface_points` keeps (every point's), to within a few: 1 % stray
    points, half in the bounding box, half flying 2 % to 10 % of d_eq off the surface."""
    from grainshape.io import fit_radial_surface
    from grainshape.io._implicit import on_surface, surface_points

    scan = simulate_scan(stones()[8], noise=0.005, outliers=0.01, rng=8)
    cl = clean_points(scan.points, scan.normals)
    fit = fit_radial_surface(cl.points, normals=cl.normals)
    idx = np.flatnonzero(fit.off)
    seeds = fit.inlier & ~fit.off
    full = surface_points(cl.points, seeds)[0][idx]
    quick = on_surface(cl.points, idx, seeds)
    assert len(idx) > 50 and full.sum() < 0.2 * len(idx)  # most are stray
    assert (quick != full).sum() <= max(2, 0.02 * len(idx))
