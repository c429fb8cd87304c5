"""The measures of the mechanical tests against closed forms."""

import math

import numpy as np
import pytest

from grainshape.mechanics import (
    central_coordination,
    central_porosity,
    repose_angle,
    shear_measures,
)


@pytest.mark.parametrize("angle", [15.0, 30.0, 40.0])
def test_repose_angle_of_a_cone_of_points(angle):
    rng = np.random.default_rng(1)
    r = 0.5 * np.sqrt(rng.random(40_000))
    t = rng.random(40_000) * 2 * math.pi
    h = (0.5 - r) * math.tan(math.radians(angle))
    pts = np.column_stack([2 + r * np.cos(t), -1 + r * np.sin(t), h])
    found, rings = repose_angle(pts, (2.0, -1.0), d50=0.04)
    assert found == pytest.approx(angle, abs=0.5)
    assert rings[:, 2].sum() >= 3


def test_repose_angle_of_too_few_points_is_nan():
    found, _ = repose_angle(np.array([[0.0, 0.0, 1.0], [0.01, 0.0, 0.5]]), (0, 0), d50=0.1)
    assert math.isnan(found)


def test_porosity_of_a_solid_cube_in_the_region():
    # the region is [0.1, 0.9]^2 x [0.1, 2 * median(z) - 0.1]; a cube [0.3, 0.7]^3 inside
    positions = np.array([[0.5, 0.5, 0.5]] * 3)

    def inside(p):
        return np.all((p >= 0.3) & (p <= 0.7), axis=1)

    por, err, a, b = central_porosity(inside, [0, 0, 0], [1, 1, 5], positions, 0.1,
                                      n_points=200_000)
    region = np.prod(np.asarray(b) - np.asarray(a))
    assert region == pytest.approx(0.8 * 0.8 * 0.8)
    assert por == pytest.approx(1 - 0.4 ** 3 / region, abs=4 * err)


def test_coordination_counts_pairs_once_in_the_region():
    p = np.array([[0.5, 0.5, 0.5], [0.5, 0.5, 0.6], [0.05, 0.5, 0.5]])
    z, n = central_coordination([[0, 1], [1, 0], [0, 2]], [0, 0, 0], [1, 1, 2], p, 0.1)
    assert n == 2 and z == pytest.approx((2 + 1) / 2)


def test_shear_measures_of_a_known_curve():
    u = np.linspace(0, 0.03, 301)
    ratio = np.where(u < 0.01, 0.9 * u / 0.01, 0.9 - 0.3 * np.minimum((u - 0.01) / 0.01, 1))
    h = 0.1 + np.where(u < 0.01, -0.05 * u, -0.0005 + 0.2 * (np.minimum(u, 0.02) - 0.01))
    m = shear_measures(u, ratio * 2e4, h, 2e4)
    # the peak is that of the running mean over 7 points: a sharp apex loses 0.011 of its 0.9
    assert m["peak_friction_angle"] == pytest.approx(math.degrees(math.atan(0.9)), abs=0.5)
    assert m["peak_friction_angle"] < math.degrees(math.atan(0.9))
    assert m["residual_friction_angle"] == pytest.approx(math.degrees(math.atan(0.6)), abs=0.05)
    assert m["dilatancy_angle"] == pytest.approx(math.degrees(math.atan(0.2)), abs=0.2)
    # one record point 50 % high (a servo lid's glitch) is no peak; sigma may be one per point
    spiked = ratio.copy()
    spiked[200] = 1.4
    m2 = shear_measures(u, spiked * 2e4, h, np.full(len(u), 2e4))
    assert m2["peak_friction_angle"] == pytest.approx(m["peak_friction_angle"], abs=0.01)


def test_mechanics_error_names_everything_and_pickles():
    import pickle

    from grainshape.errors import GrainshapeError
    from grainshape.mechanics import MechanicsError

    e = MechanicsError("lmgc90", "settle", "/data/spec", "the grains were not at rest")
    assert isinstance(e, GrainshapeError)
    assert str(e) == "lmgc90 settle test of /data/spec: the grains were not at rest"
    back = pickle.loads(pickle.dumps(e))
    assert str(back) == str(e) and back.engine == "lmgc90" and back.test == "settle"


def test_porosity_in_the_round_column_of_a_half_filled_cylinder():
    # the cylinder inscribed in [0, 1]^2 (radius 0.5), inset 0.1: radius 0.4 about (0.5, 0.5);
    # solid where x < 0.5 (half of it, by symmetry), and solid everywhere outside radius 0.4,
    # which the round region must not count
    positions = np.array([[0.5, 0.5, 0.5]] * 3)

    def inside(p):
        off = np.hypot(p[:, 0] - 0.5, p[:, 1] - 0.5) > 0.4
        return (p[:, 0] < 0.5) | off

    por, err, _, _ = central_porosity(inside, [0, 0, 0], [1, 1, 5], positions, 0.1,
                                      n_points=100_000, round_=True)
    assert por == pytest.approx(0.5, abs=4 * err)
    square, _, _, _ = central_porosity(inside, [0, 0, 0], [1, 1, 5], positions, 0.1,
                                       n_points=100_000)
    # the inset square [0.1, 0.9]^2 holds corners outside radius 0.4: solid there, so less
    # porous than the round region (closed form: 0.5 * pi 0.4^2 / 0.8^2)
    assert square == pytest.approx(0.5 * math.pi * 0.16 / 0.64, abs=0.01)


def test_round_coordination_leaves_out_the_corners():
    # grain 2 sits in a corner of the box: inside the inset square, outside the inset circle
    p = np.array([[0.5, 0.5, 0.5], [0.5, 0.55, 0.6], [0.12, 0.12, 0.5]])
    contacts = [[0, 1], [0, 2], [1, 2]]
    z, n = central_coordination(contacts, [0, 0, 0], [1, 1, 2], p, 0.1, round_=True)
    assert n == 2 and z == pytest.approx(2.0)
    z, n = central_coordination(contacts, [0, 0, 0], [1, 1, 2], p, 0.1)
    assert n == 3
