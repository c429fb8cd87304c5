import csv

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from grainshape.errors import ParameterError
from grainshape.pod import fit_spherical_harmonics, harmonics_comparison, real_spherical_harmonics
from grainshape.sphere import fibonacci

from .conftest import bumpy_grains


@pytest.fixture(scope="module")
def fine():
    return fibonacci(1500)


def test_low_degrees_match_closed_forms(fine):
    x, y, z = fine.directions.T
    y_lm = real_spherical_harmonics(fine, 2)
    assert y_lm.shape == (1500, 9)
    c1 = np.sqrt(3 / (4 * np.pi))
    expected = np.column_stack([
        np.full_like(x, 1 / np.sqrt(4 * np.pi)),
        c1 * y, c1 * z, c1 * x,
        np.sqrt(15 / (4 * np.pi)) * x * y,
        np.sqrt(15 / (4 * np.pi)) * y * z,
        np.sqrt(5 / (16 * np.pi)) * (3 * z**2 - 1),
        np.sqrt(15 / (4 * np.pi)) * x * z,
        np.sqrt(15 / (16 * np.pi)) * (x**2 - y**2),
    ])
    np.testing.assert_allclose(y_lm, expected, atol=1e-13)


def test_harmonics_are_orthonormal_under_the_solid_angle_quadrature(fine):
    def gram_error(ds):
        y_lm = real_spherical_harmonics(ds, 6)
        return np.abs((y_lm * ds.weights[:, None]).T @ y_lm - np.eye(49)).max()

    coarse, finer = gram_error(fine), gram_error(fibonacci(3000))
    assert coarse < 1e-2  # quadrature error of 1500 points
    assert finer < 0.5 * coarse  # and it shrinks with the number of directions


@settings(max_examples=20, deadline=None)
@given(angles=st.tuples(*[st.floats(0, 2 * np.pi)] * 3), degree=st.integers(0, 6))
def test_addition_theorem_at_rotated_directions(angles, degree):
    """Unsold addition theorem: sum over m of Y_lm(u)^2 = (2l + 1) / 4 pi for every direction u."""
    from scipy.spatial.transform import Rotation

    d = fibonacci(60).directions
    rot = Rotation.from_euler("zyz", angles).as_matrix()
    y_lm = real_spherical_harmonics(d @ rot.T, degree)
    lo, hi = degree**2, (degree + 1) ** 2
    np.testing.assert_allclose((y_lm[:, lo:hi] ** 2).sum(axis=1), (2 * degree + 1) / (4 * np.pi),
                               rtol=1e-10)


def test_band_limited_function_is_fitted_exactly(rng):
    d = fibonacci(300)
    y_lm = real_spherical_harmonics(d, 5)
    true = np.zeros((3, 36))
    true[:, 0] = 2.0 * np.sqrt(4 * np.pi)
    true[:, 1:] = rng.normal(0, 0.05, size=(3, 35))
    radii = true @ y_lm.T
    fit = fit_spherical_harmonics(radii, d, 5)
    np.testing.assert_allclose(fit.coefficients, true, atol=1e-10)
    np.testing.assert_allclose(fit.fitted, radii, atol=1e-12)
    assert fit.pooled_error < 1e-24 and fit.rank == 36 and fit.n_coefficients == 36
    low = fit_spherical_harmonics(radii, d, 2)
    assert low.pooled_error > 1e-5
    np.testing.assert_allclose(low.pooled_error, (low.relative_error * ((radii**2) @ d.weights)).sum()
                               / ((radii**2) @ d.weights).sum(), rtol=1e-10)


def test_fit_stays_finite_near_as_many_coefficients_as_directions(rng):
    d = fibonacci(101)
    radii = 1 + 0.1 * rng.normal(size=(4, 101))
    fit = fit_spherical_harmonics(radii, d, 9)  # 100 coefficients for 101 directions
    assert np.all(np.isfinite(fit.coefficients)) and fit.condition > 1.0
    assert fit.pooled_error < fit_spherical_harmonics(radii, d, 8).pooled_error
    with pytest.raises(ParameterError, match="needs 121 coefficients, more than the 101 directions"):
        fit_spherical_harmonics(radii, d, 10)


def test_bad_harmonic_input(rng):
    d = fibonacci(50)
    with pytest.raises(ParameterError, match="`degree` must be an integer >= 0, got -1"):
        real_spherical_harmonics(d, -1)
    with pytest.raises(ParameterError, match="`degree` must be an integer >= 0, got 2.5"):
        real_spherical_harmonics(d, 2.5)
    with pytest.raises(ParameterError, match="must be unit vectors"):
        real_spherical_harmonics(2 * d.directions, 2)
    with pytest.raises(ParameterError, match=r"`rcond` must be a number in \(0, 1\)"):
        fit_spherical_harmonics(np.ones((2, 50)), d, 2, rcond=0)
    with pytest.raises(ParameterError, match="must have 50 directions"):
        fit_spherical_harmonics(np.ones((2, 49)), d, 2)
    with pytest.raises(ParameterError, match="`directions` is needed with a bare radii array"):
        harmonics_comparison(np.ones((6, 50)))
    with pytest.raises(ParameterError, match="`degrees` up to 7 need 64 coefficients, more than the 50"):
        harmonics_comparison(1 + rng.normal(size=(6, 50)), [1, 7], directions=d)
    with pytest.raises(ParameterError, match="`degrees` must be an integer >= 0, got -2"):
        harmonics_comparison(1 + rng.normal(size=(6, 50)), [-2], directions=d)
    with pytest.raises(ParameterError, match="`degrees` is empty"):
        harmonics_comparison(1 + rng.normal(size=(6, 50)), [], directions=d)


@pytest.fixture(scope="module")
def comparison():
    d = fibonacci(250)
    radii = bumpy_grains(30, d.directions, seed=3)
    return radii, d, harmonics_comparison(radii, range(0, 9), directions=d, rng=5)


def test_pod_beats_harmonics_on_its_training_grains(comparison):
    """Eckart-Young: at n functions the uncentred POD is the best n-dimensional basis for the raw
    radii of its grains, the centred POD for the centred radii; SH can only tie or lose."""
    _, _, cmp = comparison
    assert np.all(cmp.pod_uncentred_error <= cmp.sh_error * (1 + 1e-9) + 1e-15)
    assert np.all(cmp.pod_centred_error <= cmp.sh_centred_error * (1 + 1e-9) + 1e-15)
    assert np.all(np.diff(cmp.sh_error) <= 1e-15)  # nested SH spaces
    assert np.all(np.diff(cmp.heldout_pod_error) <= 1e-15)


def test_a_lower_degree_is_the_first_columns_of_a_higher_one_bit_for_bit(fine):
    """harmonics_comparison computes the basis once at its highest degree and gives each
    degree its first (L + 1)^2 columns: the same numbers as the basis of that degree alone."""
    top = real_spherical_harmonics(fine, 12)
    for degree in (0, 1, 5, 11, 12):
        np.testing.assert_array_equal(real_spherical_harmonics(fine, degree),
                                      top[:, :(degree + 1) ** 2])


def test_comparison_columns_agree_with_the_parts(comparison):
    from grainshape.pod import ShapeModel, heldout_study

    radii, d, cmp = comparison
    np.testing.assert_array_equal(cmp.n_coefficients, (np.arange(9) + 1) ** 2)
    model = ShapeModel().fit(radii, d.weights)
    k = np.minimum(cmp.n_coefficients, model.n_modes)
    np.testing.assert_allclose(cmp.pod_centred_error, model.error(k), atol=1e-15)
    fit = fit_spherical_harmonics(radii, d, 3)
    assert cmp.sh_error[3] == pytest.approx(fit.pooled_error, rel=1e-12)
    held = heldout_study(radii, rng=5, weights=d.weights)
    np.testing.assert_array_equal(cmp.test_indices, held.test_indices)
    assert len(cmp.train_indices) == 20 and cmp.n_grains == 30 and cmp.n_directions == 250
    # degree 0: SH keeps each grain's mean radius, the centred POD its mean shape plus nothing
    mr = (radii @ d.weights) / (4 * np.pi)
    sh0 = (((radii - mr[:, None]) ** 2) @ d.weights).sum() / ((radii**2) @ d.weights).sum()
    assert cmp.sh_error[0] == pytest.approx(sh0, rel=1e-10)


def test_comparison_rows_and_csv(comparison, tmp_path):
    _, _, cmp = comparison
    rows = cmp.rows()
    assert len(rows) == 9 and tuple(rows[0]) == cmp.columns
    assert rows[2]["n_coefficients"] == 9 and isinstance(rows[2]["sh_error"], float)
    path = cmp.write_csv(tmp_path / "sh.csv")
    with open(path) as handle:
        table = list(csv.DictReader(handle))
    assert len(table) == 9 and float(table[4]["sh_error"]) == pytest.approx(cmp.sh_error[4], rel=1e-9)
    import json

    assert json.loads(json.dumps(cmp.to_dict()))["rows"][0]["degree"] == 0
