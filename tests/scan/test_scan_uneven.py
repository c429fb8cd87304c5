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
    # with noise, the 64-fold refinement (1, 4) is out of reach: stone 101 comes out of the fit
    # with its area 3.9 % high and its sphericity 3.1 % low (docs/scans.md, "Not done")
    for noise in (0.0, 0.002) if levels == (0, 3) else (0.0,):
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
