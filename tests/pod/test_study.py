import csv
import json

import numpy as np
import pytest

from grainshape.errors import ParameterError
from grainshape.pod import ShapeModel, heldout_study, reconstruction_study

from .conftest import synthetic_dataset


@pytest.fixture(scope="module")
def study_and_model(grain_set):
    model = ShapeModel().fit(grain_set)
    thresholds = (1e-9, 0.001, 0.01, 0.05, 0.10, 0.15)
    return reconstruction_study(grain_set, model, thresholds, grain=3, n_progressive=6), model


def test_modes_per_threshold(study_and_model):
    study, model = study_and_model
    assert np.all(np.diff(study.n_modes) <= 0)  # looser threshold, fewer modes
    for t, k in zip(study.thresholds, study.n_modes, strict=True):
        assert model.error(int(k)) <= t and (k == 0 or model.error(int(k) - 1) > t)
    np.testing.assert_allclose(study.energy_at_threshold, model.energy(study.n_modes))
    assert study.n_modes_90 == model.n_modes_for_error(0.1)
    assert study.n_modes_99 == model.n_modes_for_error(0.01)
    assert study.first_mode_energy == model.energy(1)


def test_ks_against_the_radial_meshes_of_the_full_radii(study_and_model):
    study, _ = study_and_model
    assert study.descriptors[:3] == ("area", "volume", "mean_radius")
    assert {"sphericity", "elongation", "flatness", "convexity"} <= set(study.descriptors)
    # with (nearly) every mode the rebuilt grains are the radial meshes themselves
    for d in study.descriptors:
        assert study.ks_statistic["radial"][d][0] <= 1 / 40 + 1e-12
        assert study.ks_pvalue["radial"][d][0] == pytest.approx(1.0)
        assert np.all((study.ks_pvalue["original"][d] >= 0) & (study.ks_pvalue["original"][d] <= 1))
    assert study.relative_error["radial"]["volume_max"][0] < 1e-6
    # fewer modes, larger volume and area errors
    for q in ("volume_median", "area_median"):
        assert np.all(np.diff(study.relative_error["radial"][q]) >= -1e-12)


def test_ks_matches_scipy_on_the_rebuilt_grains(grain_set, study_and_model):
    from scipy.stats import ks_2samp

    from grainshape.geometry import radial_properties

    study, model = study_and_model
    i = 3  # 10 % threshold
    k = int(study.n_modes[i])
    rebuilt = radial_properties(model.reconstruct(k=k), grain_set.directions).table()
    res = ks_2samp(rebuilt["volume"], grain_set.properties["volume"])
    assert study.ks_statistic["original"]["volume"][i] == pytest.approx(res.statistic)
    assert study.ks_pvalue["original"]["volume"][i] == pytest.approx(res.pvalue)
    rel = np.abs(rebuilt["area"] - grain_set.properties["area"]) / grain_set.properties["area"]
    assert study.relative_error["original"]["area_max"][i] == pytest.approx(rel.max())


def test_figure_arrays(grain_set, study_and_model):
    study, model = study_and_model
    np.testing.assert_array_equal(study.progressive_k, np.arange(1, 7))
    for j, k in enumerate(study.progressive_k):
        np.testing.assert_allclose(study.progressive_radii[j], model.reconstruct(k=int(k))[3],
                                   atol=1e-12)
    np.testing.assert_array_equal(study.grain_radii, grain_set.radii[3])
    assert study.grain_name == "g03"
    np.testing.assert_array_equal(study.modes, model.modes_[:4])
    spread = study.mode_plus - study.mode_minus
    np.testing.assert_allclose(spread, 4.0 * np.sqrt(model.eigenvalues_[:4, None]) * model.modes_[:4],
                               atol=1e-14)
    np.testing.assert_allclose(study.first_mode_radii, model.reconstruct(k=1), atol=1e-12)
    assert study.directions is grain_set.directions


def test_energy_csv(study_and_model, tmp_path):
    study, model = study_and_model
    path = study.write_energy_csv(tmp_path / "energy.csv")
    with open(path) as handle:
        rows = list(csv.reader(handle))
    assert rows[0] == ["k", "energy", "error"]
    assert len(rows) == model.n_modes + 1
    table = np.array(rows[1:], dtype=float)
    np.testing.assert_array_equal(table[:, 0], np.arange(1, model.n_modes + 1))
    np.testing.assert_allclose(table[:, 1], model.energy_curve().energy, rtol=1e-11)
    np.testing.assert_allclose(table[:, 2], model.energy_curve().error, rtol=1e-11, atol=1e-15)


@pytest.mark.parametrize("reference", ["radial", "original"])
def test_reconstruction_csv(study_and_model, tmp_path, reference):
    study, _ = study_and_model
    path = study.write_reconstruction_csv(tmp_path / "rec.csv", reference=reference)
    with open(path) as handle:
        rows = list(csv.DictReader(handle))
    assert len(rows) == len(study.thresholds)
    header = list(rows[0])
    assert header[:3] == ["threshold", "k", "energy"]
    assert header[3:5] == ["ks_area_statistic", "ks_area_pvalue"]
    assert header[-4:] == ["volume_relative_error_median", "volume_relative_error_max",
                           "area_relative_error_median", "area_relative_error_max"]
    assert [int(r["k"]) for r in rows] == study.n_modes.tolist()
    assert float(rows[2]["ks_volume_pvalue"]) == pytest.approx(
        study.ks_pvalue[reference]["volume"][2], rel=1e-9)
    with pytest.raises(ParameterError, match="`reference` must be one of"):
        study.write_reconstruction_csv(tmp_path / "x.csv", reference="exact")


def test_to_dict_is_json(study_and_model):
    study, _ = study_and_model
    small = json.loads(json.dumps(study.to_dict()))
    assert small["n_modes"] == study.n_modes.tolist()
    assert len(small["energy_table"]) == len(study.energy_k)
    assert "modes" not in small
    full = json.loads(json.dumps(study.to_dict(arrays=True)))
    assert np.array(full["first_mode_radii"]).shape == study.first_mode_radii.shape
    rows = study.summary_rows()
    assert rows[0]["threshold"] == 1e-9 and rows[0]["k"] == study.n_modes[0]


def test_study_fits_its_own_model_and_checks_input(grain_set, directions):
    from grainshape.sphere import fibonacci

    study = reconstruction_study(grain_set, thresholds=(0.05,))
    assert study.n_modes[0] == ShapeModel().fit(grain_set).n_modes_for_error(0.05)
    with pytest.raises(ParameterError, match=r"`thresholds` must be numbers in \(0, 1\)"):
        reconstruction_study(grain_set, thresholds=(0.1, 1.5))
    with pytest.raises(ParameterError, match="`grain` must be between 0 and 39, got 40"):
        reconstruction_study(grain_set, grain=40)
    other = ShapeModel().fit(np.random.default_rng(0).uniform(1, 2, (5, 100)))
    with pytest.raises(ParameterError, match="`model` has 100 directions, the dataset 200"):
        reconstruction_study(grain_set, other)
    with pytest.raises(ParameterError, match="must be a RadialDataset"):
        reconstruction_study(grain_set.radii)
    bare = synthetic_dataset(fibonacci(200), grain_set.radii, grain_set.names)
    with pytest.raises(ParameterError, match="no properties of the original meshes"):
        reconstruction_study(bare)


# ----------------------------------------------------------------------------- held out


def test_heldout_split_and_training_curve(grain_set):
    study = heldout_study(grain_set, rng=4)
    train, test = study.train_indices, study.test_indices
    assert len(train) == 27 and len(test) == 13
    assert np.array_equal(np.sort(np.r_[train, test]), np.arange(40))
    model = ShapeModel().fit(grain_set.radii[train], grain_set.directions.weights)
    np.testing.assert_array_equal(study.ks, np.arange(model.n_modes + 1))
    np.testing.assert_allclose(study.train_error, model.error(study.ks))
    per = model.projection_error(grain_set.radii[test], study.ks)
    np.testing.assert_allclose(study.test_error_max, per.max(axis=0))
    np.testing.assert_allclose(study.test_error_median, np.median(per, axis=0))
    assert study.test_error_mean[0] == pytest.approx(1.0)
    for name in ("test_error_mean", "test_error_max", "test_error_pooled", "train_error_mean"):
        assert np.all(np.diff(getattr(study, name)) <= 1e-12)
    # grains the fit never saw keep an error once the training grains are exact
    assert study.train_error[-1] == 0 and study.test_error_pooled[-1] > 1e-4
    again = heldout_study(grain_set, rng=4)
    np.testing.assert_array_equal(again.test_indices, test)
    assert not np.array_equal(heldout_study(grain_set, rng=5).test_indices, test)


def test_heldout_error_vanishes_for_data_of_low_rank(rng):
    """New grains drawn from the same rank-r family are rebuilt exactly by r modes."""
    basis = rng.normal(size=(3, 80))
    radii = 5 + rng.normal(size=(30, 3)) @ basis
    study = heldout_study(radii, ks=[1, 2, 3], rng=1)
    assert study.n_modes == 3
    assert study.test_error_max[-1] < 1e-20 and study.test_error_max[1] > 1e-6


def test_heldout_rows_csv_and_errors(grain_set, tmp_path):
    study = heldout_study(grain_set, ks=[0, 2, 5])
    assert [r["k"] for r in study.rows()] == [0, 2, 5]
    path = study.write_csv(tmp_path / "held.csv")
    with open(path) as handle:
        rows = list(csv.DictReader(handle))
    assert float(rows[2]["test_error_median"]) == pytest.approx(study.test_error_median[2], rel=1e-9)
    assert json.loads(json.dumps(study.to_dict()))["rows"][1]["k"] == 2
    with pytest.raises(ParameterError, match=r"`fraction` must be a number in \(0, 1\), got 1.0"):
        heldout_study(grain_set, fraction=1.0)
    with pytest.raises(ParameterError, match="gives 1 training grains"):
        heldout_study(grain_set.radii[:3], fraction=0.4)
    with pytest.raises(ParameterError, match="`ks` must be between 0 and 26, got 30"):
        heldout_study(grain_set, ks=[1, 30])


def test_study_refuses_rebuilt_grains_with_negative_radii(directions):
    """r = 0.2 + a x + |a| |x| > 0 (cones along +x or -x): one mode rebuilds 0.2 + a x + mean(|a|)|x|,
    negative on the far side for the grains with large |a|."""
    from grainshape.geometry import radial_properties

    x = directions.directions[:, 0]
    a = np.random.default_rng(0).normal(0, 3, 12)
    radii = 0.2 + a[:, None] * x + np.abs(a)[:, None] * np.abs(x)
    data = synthetic_dataset(directions, radii, (),
                            properties=radial_properties(radii, directions).table())
    model = ShapeModel().fit(data)
    assert model.n_modes == 2 and np.any(model.reconstruct(k=1) <= 0)
    eps = float(model.error(1))
    with pytest.raises(ParameterError, match="keeps 1 modes, which rebuild 5 grains with non-positive"):
        reconstruction_study(data, model, thresholds=(eps,))
    assert reconstruction_study(data, model, thresholds=(eps / 2,)).n_modes[0] == 2


def test_study_progress_wraps_the_thresholds(grain_set):
    seen = []

    def progress(items):
        seen.append(len(items))
        return items

    reconstruction_study(grain_set, thresholds=(0.01, 0.1), progress=progress)
    assert seen == [2]
