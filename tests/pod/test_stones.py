"""The shape model on the 132 embedded stones (real grains), sampled on 300 Fibonacci directions."""

import numpy as np
import pytest

from grainshape.pod import ShapeModel, harmonics_comparison, heldout_study, reconstruction_study


@pytest.fixture(scope="module")
def stones_dataset():
    from grainshape.datasets import stones
    from grainshape.radial import build_dataset
    from grainshape.sphere import fibonacci

    return build_dataset(stones(), directions=fibonacci(300))


@pytest.fixture(scope="module")
def stones_model(stones_dataset):
    return ShapeModel().fit(stones_dataset)


def test_model_of_the_stones(stones_dataset, stones_model):
    model = stones_model
    assert model.n_grains_ == 132 and model.n_modes == 131  # centred: rank G - 1
    assert model.unit_ == "cm" and model.names_[0] == "stone_000"
    np.testing.assert_allclose(model.reconstruct(), stones_dataset.radii, atol=1e-10)
    gram = (model.modes_ * model.weights_) @ model.modes_.T
    np.testing.assert_allclose(gram, np.eye(131), atol=1e-10)
    direct = ShapeModel(method="direct").fit(stones_dataset)
    np.testing.assert_allclose(direct.eigenvalues_, model.eigenvalues_, rtol=1e-9)
    np.testing.assert_allclose(direct.modes_[:10], model.modes_[:10], atol=1e-8)
    # the first mode dominates but far from everything, as for the paper's ballast (45 %)
    assert 0.3 < model.energy(1) < 0.85
    assert 3 <= model.n_modes_for_error(0.10) < model.n_modes_for_error(0.01) < 131


def test_alignment_makes_the_model_independent_of_pose(stones_dataset, stones_model):
    """Moving and mirroring the stones before sampling does not change the modes."""
    from scipy.spatial.transform import Rotation

    from grainshape.datasets import stones
    from grainshape.radial import build_dataset

    meshes = stones()[:40]
    rng = np.random.default_rng(11)
    moved = []
    for i, mesh in enumerate(meshes):
        rot = Rotation.random(random_state=rng).as_matrix()
        if i % 2:
            rot = rot @ np.diag([1.0, 1.0, -1.0])
        moved.append(mesh.transformed(rot, rng.normal(0, 5, 3)))
    a = ShapeModel().fit(build_dataset(meshes, directions=stones_dataset.directions))
    b = ShapeModel().fit(build_dataset(moved, directions=stones_dataset.directions))
    np.testing.assert_allclose(b.eigenvalues_, a.eigenvalues_, rtol=1e-8)
    np.testing.assert_allclose(b.modes_[:10], a.modes_[:10], atol=1e-8)


def test_reconstruction_study_of_the_stones(stones_dataset, stones_model):
    study = reconstruction_study(stones_dataset, stones_model, thresholds=(0.001, 0.10))
    fine, coarse = 0, 1
    for d in ("area", "volume", "mean_radius"):
        assert study.ks_pvalue["radial"][d][fine] > 0.9
    assert study.relative_error["radial"]["volume_median"][fine] < 1e-3
    # fewer modes: rougher shapes lost, area errors grow
    assert (study.relative_error["radial"]["area_median"][coarse]
            > 5 * study.relative_error["radial"]["area_median"][fine])
    # the radial description itself (300 directions) underestimates the original volumes
    rel = study.relative_error["original"]["volume_median"][fine]
    assert 0 < rel < 0.15
    assert study.progressive_radii.shape == (20, 300)


def test_heldout_and_harmonics_on_the_stones(stones_dataset):
    held = heldout_study(stones_dataset, rng=0)
    assert len(held.train_indices) == 88
    k = held.ks[1:]
    assert np.all(held.test_error_pooled[1:] > held.train_error[1:])
    assert held.test_error_pooled[-1] > 1e-3  # new stones are not in the span of 87 modes
    cmp = harmonics_comparison(stones_dataset, range(0, 5), rng=0)
    assert np.all(cmp.pod_uncentred_error <= cmp.sh_error)
    assert np.all(cmp.pod_centred_error <= cmp.sh_centred_error)
    assert len(k) == held.n_modes
