"""Pinned draws of fixed synthetic models: speed work on the sampler must not change the grains.

The values below were printed by the generator before its hot paths were vectorised (commit
ba4a94f) and must stay the same for the same seed. Exact-marginal draws are pinned as ranks of
observed coefficients (integers, immune to BLAS rounding); continuous draws as radii to 1e-9
relative, far below any change of the draw yet above the round-off of another BLAS kernel.
"""

import numpy as np
import pytest

from grainshape.generate import GrainGenerator
from grainshape.pod import ShapeModel


def test_paper_method_draws_are_pinned(synthetic_model):
    gen = GrainGenerator(synthetic_model).fit()
    g = gen.sample(5, 123)
    assert g.n_drawn == 5
    observed = np.sort(np.asarray(synthetic_model.coefficients_)[:, :gen.n_modes], axis=0)
    ranks = np.array([[np.flatnonzero(observed[:, k] == g.coefficients[i, k])[0]
                       for k in range(4)] for i in range(5)])
    np.testing.assert_array_equal(ranks, [[9, 21, 54, 35], [30, 30, 31, 18], [22, 4, 24, 39],
                                          [40, 11, 21, 28], [57, 57, 46, 39]])
    np.testing.assert_allclose(
        g.radii[:3, [0, 50, 161]],
        [[0.8324066533616681, 1.446595851956729, 0.8546020613643736],
         [0.9986165746041071, 1.5512014578026125, 1.018047974424208],
         [1.1522770729979745, 1.526905903095072, 1.0647115534068563]], rtol=1e-9)


@pytest.mark.parametrize(("options", "expected"), [
    ({"copula": "student-t", "marginal": "interpolated"},
     [[0.9820665117701662, 1.8894905464368354], [0.8565513128224187, 1.7903768410855485],
      [0.8579204545983538, 1.7479849469493238]]),
    ({"normalize": "mean_radius", "transform": "log"},
     [[0.9664465722367731, 1.9332833078735503], [0.9379548288744117, 1.8878863623204143],
      [0.9298836837124133, 1.7160112378188093]]),
])
def test_other_options_draws_are_pinned(synthetic_model, options, expected):
    g = GrainGenerator(synthetic_model, **options).fit().sample(3, 7)
    np.testing.assert_allclose(g.radii[:, [0, 80]], expected, rtol=1e-9)


def test_rejection_sampling_is_pinned(ring_model):
    """Most candidates of the ring model are rejected: pins which ones are kept and counted."""
    g = GrainGenerator(ring_model, marginal="interpolated", radius_floor=0.3).fit().sample(3000, 5)
    assert g.n_drawn == 11241
    assert g.rejection_rate == pytest.approx(1 - 3000 / 11241, rel=1e-15)
    np.testing.assert_allclose(g.radii[[0, 2999], 0], [1.0111165575707164, 0.9739441925220594],
                               rtol=1e-9)
    assert g.radii.min() >= 0.3


def test_pinned_model_is_the_fixture(synthetic_model, directions):
    """Guard: the pins above are only meaningful for this fixture (60 grains on 162 directions)."""
    assert np.asarray(synthetic_model.coefficients_).shape[0] == 60
    assert len(directions.directions) == 162
    assert isinstance(synthetic_model, ShapeModel)
