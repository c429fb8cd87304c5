"""Descriptor calibration of the generator (``GrainGenerator(calibrate=...)``): a density-ratio
rejection that brings chosen descriptors of the generated grains to a reference distribution."""

import numpy as np
import pytest
from scipy.stats import ks_2samp, kstest, norm

from grainshape._files import load_archive, save_archive
from grainshape.errors import ModelFileError, ParameterError
from grainshape.generate import GrainGenerator
from grainshape.generate._calibration import DescriptorCalibration
from grainshape.geometry import radial_properties


def _kept(cal, values, seed=0):
    u = np.random.default_rng(seed).random(len(values))
    return values[u < cal.probability(values)]


def test_rejection_gives_the_reference_density():
    # candidates N(0, 1), reference N(0.5, 0.7): the kept candidates follow the reference
    rng = np.random.default_rng(1)
    pilot = rng.normal(0.0, 1.0, (6000, 1))
    reference = rng.normal(0.5, 0.7, (400, 1))
    cal = DescriptorCalibration(("x",), reference, pilot)
    candidates = np.random.default_rng(2).normal(0.0, 1.0, (12000, 1))
    kept = _kept(cal, candidates)[:, 0]
    assert abs(kept.mean() - 0.5) < 0.05 and abs(kept.std() - 0.7) < 0.05
    # the reference sample itself, smoothed by its kernel estimate (Scott's bandwidth)
    assert ks_2samp(kept[:2000], reference[:, 0]).pvalue > 0.05
    assert kstest(candidates[:2000, 0], norm(0.5, 0.7).cdf).pvalue < 1e-6   # it had to move
    assert 0.2 < cal.acceptance < 0.9
    assert abs(cal.acceptance - len(kept) / len(candidates)) < 0.02


def test_same_distribution_is_left_alone():
    rng = np.random.default_rng(3)
    pilot = rng.normal(size=(8000, 2))
    cal = DescriptorCalibration(("a", "b"), rng.normal(size=(300, 2)), pilot)
    kept = _kept(cal, rng.normal(size=(20000, 2)))
    assert np.all(np.abs(kept.mean(axis=0)) < 0.08)
    assert np.all(np.abs(kept.std(axis=0) - 1.0) < 0.08)
    np.testing.assert_array_equal(cal.probability(np.array([[np.nan, 0.0]])), [0.0])


@pytest.mark.parametrize("reference, pilot, match", [
    (np.ones((50, 1)), np.random.default_rng(0).normal(size=(100, 1)), "same value"),
    (np.zeros((2, 1)), np.zeros((100, 1)), "needs more than"),
    (np.zeros((50, 2)), np.zeros((100, 1)), "must be"),
])
def test_calibration_errors(reference, pilot, match):
    with pytest.raises(ParameterError, match=match):
        DescriptorCalibration(("x",) * reference.shape[1], reference, pilot)


def _sphericity(radii, directions):
    return np.asarray(radial_properties(radii, directions, descriptors=("sphericity",))
                      .table()["sphericity"])


@pytest.fixture(scope="module")
def shifted(synthetic_model, synthetic_radii, directions):
    """A generator calibrated to sphericities 0.02 above the training grains' own."""
    sph = _sphericity(synthetic_radii, directions)
    gen = GrainGenerator(calibrate=("sphericity",)).fit(
        synthetic_model, reference={"sphericity": sph + 0.02})
    return gen, sph


def test_generator_follows_the_reference(shifted, synthetic_model, directions):
    gen, sph = shifted
    plain = _sphericity(GrainGenerator().fit(synthetic_model).sample(400, 1).radii, directions)
    calibrated = _sphericity(gen.sample(400, 1).radii, directions)
    assert ks_2samp(plain, sph + 0.02).pvalue < 1e-3          # the paper's method is off it
    assert ks_2samp(calibrated, sph + 0.02).pvalue > 0.05     # the calibrated one is not
    assert np.median(calibrated) - np.median(plain) > 0.01
    assert 0.1 < gen.calibration_.acceptance < 0.9


def test_default_reference_is_the_training_radial_meshes(synthetic_model, synthetic_radii,
                                                        directions):
    gen = GrainGenerator(calibrate="sphericity").fit(synthetic_model)
    np.testing.assert_allclose(gen.calibration_.reference[:, 0],
                               _sphericity(synthetic_model.reconstruct(
                                   synthetic_model.coefficients_), directions))
    assert gen.calibrate == ("sphericity",)


def test_seeds_stream_and_rejection_rate(shifted):
    gen, _ = shifted
    a = gen.sample(250, 5)
    np.testing.assert_array_equal(a.radii, gen.sample(250, 5).radii)
    assert not np.array_equal(a.radii, gen.sample(250, 6).radii)
    pieces = list(gen.sample_iter(250, 5, chunk=70))
    np.testing.assert_array_equal(np.concatenate([p.radii for p in pieces]), a.radii)
    assert a.rejection_rate > 0.1          # the calibration rejects candidates, and says so
    assert a.settings["calibrate"] == ["sphericity"]


def test_save_load_round_trip(shifted, tmp_path, synthetic_model):
    gen, _ = shifted
    path = gen.save(tmp_path / "gen.npz")
    _, meta, version = load_archive(path, kind="grain-generator", max_version=3)
    assert version == 3 and meta["calibrate"] == ["sphericity"]
    back = GrainGenerator.load(path)
    np.testing.assert_array_equal(back.sample(120, 9).radii, gen.sample(120, 9).radii)
    assert back.calibration_.cap == pytest.approx(gen.calibration_.cap, rel=1e-12)
    # without calibration the file stays at version 2 (readable by older grainshape)
    plain = GrainGenerator().fit(synthetic_model).save(tmp_path / "plain.npz")
    assert load_archive(plain, kind="grain-generator", max_version=3)[2] == 2


def test_corrupt_calibration_in_file(shifted, tmp_path):
    gen, _ = shifted
    arrays, meta, _ = load_archive(gen.save(tmp_path / "gen.npz"), kind="grain-generator",
                                   max_version=3)
    broken = {k: v for k, v in arrays.items() if k != "cal_pilot"}
    save_archive(tmp_path / "nopilot.npz", kind="grain-generator", format_version=3,
                 arrays=broken, meta=meta)
    with pytest.raises(ModelFileError, match="nopilot.npz: .*invalid calibration"):
        GrainGenerator.load(tmp_path / "nopilot.npz")
    save_archive(tmp_path / "badname.npz", kind="grain-generator", format_version=3,
                 arrays=arrays, meta={**meta, "calibrate": ["no_such_descriptor"]})
    with pytest.raises(ModelFileError, match="badname.npz"):
        GrainGenerator.load(tmp_path / "badname.npz")


@pytest.mark.parametrize("calibrate, match", [
    (("no_such_descriptor",), "radial descriptors"),
    (("sphericity", "sphericity"), "distinct"),
    ((), "radial descriptors"),
    (3, "descriptor names"),
])
def test_bad_calibrate_option(calibrate, match):
    with pytest.raises(ParameterError, match=match):
        GrainGenerator(calibrate=calibrate)


def test_bad_reference(synthetic_model):
    with pytest.raises(ParameterError, match="no numeric column 'sphericity'"):
        GrainGenerator(calibrate=("sphericity",)).fit(synthetic_model, reference={"volume": [1]})
    with pytest.raises(ParameterError, match="has 3 values for the model's 60"):
        GrainGenerator(calibrate=("sphericity",)).fit(synthetic_model,
                                                      reference={"sphericity": [1, 2, 3]})
    with pytest.raises(ParameterError, match="is for a generator with `calibrate`"):
        GrainGenerator().fit(synthetic_model, reference={"sphericity": np.ones(60)})


def test_joint_tilt_leaves_the_other_descriptors_where_the_reference_has_them():
    # pilot: (a, b) correlated 0.8; reference: a shifted by 0.6, b as in the pilot. Calibrating
    # a alone drags b along (the issue with calibrating a few descriptors); calibrating both
    # keeps b where the reference has it and moves a.
    rng = np.random.default_rng(11)
    cov = [[1.0, 0.8], [0.8, 1.0]]
    pilot = rng.multivariate_normal([0, 0], cov, 8000)
    reference = np.column_stack([rng.normal(0.6, 1.0, 300), rng.normal(0.0, 1.0, 300)])
    candidates = np.random.default_rng(12).multivariate_normal([0, 0], cov, 40000)
    alone = DescriptorCalibration(("a",), reference[:, :1], pilot[:, :1])
    u = np.random.default_rng(13).random(len(candidates))
    dragged = candidates[u < alone.probability(candidates[:, :1])]
    joint = DescriptorCalibration(("a", "b"), reference, pilot)
    kept = _kept(joint, candidates)
    assert np.mean(dragged[:, 1]) > 0.3                              # b moved with a
    assert ks_2samp(dragged[:2000, 1], reference[:, 1]).pvalue < 1e-3
    assert abs(np.mean(kept[:, 1])) < 0.05 and abs(np.std(kept[:, 1]) - 1) < 0.05
    assert abs(np.mean(kept[:, 0]) - 0.6) < 0.05
    for j in range(2):
        assert ks_2samp(kept[:2000, j], reference[:, j]).pvalue > 0.05
    assert joint.method == "tilt" and joint.target_acceptance == 0.25
    assert joint.acceptance == pytest.approx(0.25, abs=0.01)
    assert joint.moment_gap < 0.5 / np.sqrt(300)


def test_tilt_follows_a_reference_piled_up_at_a_bound():
    # a smooth gravel's convexity: a few thousandths below 1, long tail downwards
    rng = np.random.default_rng(21)
    pilot = 1.0 - rng.exponential(0.010, (8000, 1))
    reference = 1.0 - rng.exponential(0.004, (60, 1))
    cal = DescriptorCalibration(("convexity",), reference, pilot)
    kept = _kept(cal, 1.0 - np.random.default_rng(22).exponential(0.010, (40000, 1)))
    assert ks_2samp(pilot[:1000, 0], reference[:, 0]).pvalue < 1e-3
    assert ks_2samp(kept[:1000, 0], reference[:, 0]).pvalue > 0.05


def test_unreachable_reference_takes_more_candidates_and_says_how_far():
    rng = np.random.default_rng(31)
    pilot = rng.normal(size=(6000, 1))
    near = DescriptorCalibration(("x",), rng.normal(0.2, 1.0, (80, 1)), pilot)
    far = DescriptorCalibration(("x",), rng.normal(2.5, 0.5, (80, 1)), pilot)
    assert near.target_acceptance == 0.25 and near.moment_gap < 0.5 / np.sqrt(80)
    assert far.target_acceptance < near.target_acceptance
    assert far.acceptance == pytest.approx(far.target_acceptance, abs=0.01)


def test_files_without_a_method_are_the_kernel_calibration():
    rng = np.random.default_rng(41)
    ref, pil = rng.normal(0.3, 1.0, (100, 2)), rng.normal(size=(2000, 2))
    old = DescriptorCalibration.from_arrays(("a", "b"), {"reference": ref, "pilot": pil}, 0.98)
    kde = DescriptorCalibration(("a", "b"), ref, pil, method="kde")
    assert old.method == "kde"
    x = rng.normal(size=(50, 2))
    np.testing.assert_array_equal(old.probability(x), kde.probability(x))
    tilt = DescriptorCalibration(("a", "b"), ref, pil)
    back = DescriptorCalibration.from_arrays(("a", "b"), tilt.to_arrays(), 0.98)
    np.testing.assert_array_equal(back.probability(x), tilt.probability(x))
    with pytest.raises(ParameterError, match="method"):
        DescriptorCalibration(("a", "b"), ref, pil, method="nearest")


def _worst_ks(x, y):
    return max(ks_2samp(x[:, j], y[:, j]).statistic for j in range(x.shape[1]))


@pytest.mark.parametrize("grains", [10, 20])
def test_few_reference_grains_are_not_over_fitted(grains):
    # a material of `grains` grains drawn from a known law (three correlated descriptors), the
    # candidates from another: the calibrated grains are closer to the law (worst KS D against a
    # large sample of it, mean over seeds) than the uncalibrated ones, and no further from it than
    # the few grains the calibration saw -- it follows their smoothed law, not their quirks, so
    # the calibration needs no fallback for few grains
    cov = np.array([[1.0, 0.6, 0.3], [0.6, 1.0, 0.5], [0.3, 0.5, 1.0]])
    mean, sd = np.array([0.5, -0.4, 0.3]), np.array([0.7, 1.2, 0.8])
    scores = []
    for seed in range(5):
        rng = np.random.default_rng(seed)
        reference = rng.multivariate_normal(mean, cov * np.outer(sd, sd), grains)
        pilot = rng.multivariate_normal(np.zeros(3), cov, 8000)
        candidates = rng.multivariate_normal(np.zeros(3), cov, 40000)
        law = rng.multivariate_normal(mean, cov * np.outer(sd, sd), 2000)
        kept = _kept(DescriptorCalibration("abc", reference, pilot), candidates, seed)[:1000]
        assert len(kept) == 1000
        scores.append([_worst_ks(x, law) for x in (candidates[:1000], kept, reference)])
    uncalibrated, calibrated, seen = np.mean(scores, axis=0)
    assert calibrated < uncalibrated - 0.04
    assert calibrated < seen


def test_probability_of_a_candidate_does_not_depend_on_the_others():
    # the stream decides a batch's candidates in parts (only as many as it needs): each
    # candidate's probability must be the one it gets evaluated with the whole batch
    rng = np.random.default_rng(43)
    cal = DescriptorCalibration(("a", "b", "c"), rng.normal(0.2, 0.9, (80, 3)),
                                rng.normal(size=(3000, 3)))
    x = rng.normal(size=(517, 3))
    whole = cal.probability(x)
    for lo, hi in [(0, 1), (0, 7), (3, 100), (1, 66), (200, 517)]:
        np.testing.assert_array_equal(cal.probability(x[lo:hi]), whole[lo:hi])


def test_a_batch_measured_in_part_decides_as_the_whole_batch(shifted):
    gen, _ = shifted
    _, radii = gen._candidates(np.random.default_rng(8))
    full, _, seen_all = gen._accept(radii, np.random.default_rng(9))
    assert seen_all == len(radii)
    for need in (1, 5, 40, 10 ** 6):
        kept, _, seen = gen._accept(radii, np.random.default_rng(9), need)
        np.testing.assert_array_equal(kept[:seen], full[:seen])
        assert not kept[seen:].any()
        assert kept.sum() >= min(need, full.sum())
        if need == 1:
            assert seen < len(radii)                # the rest of the batch was not measured
        if need == 10 ** 6:
            assert seen == len(radii)
    # a short run measures a part of its one batch, and draws the grains of a long one
    np.testing.assert_array_equal(gen.sample(3, 17).radii, gen.sample(400, 17).radii[:3])


def test_hulls_measured_in_part_are_those_of_the_whole_batch(synthetic_model):
    gen = GrainGenerator(calibrate=("convexity", "sphericity")).fit(synthetic_model)
    _, radii = gen._candidates(np.random.default_rng(3))
    full, full_hull, _ = gen._accept(radii, np.random.default_rng(4))
    kept, hull, seen = gen._accept(radii, np.random.default_rng(4), 7)
    assert seen < len(radii) and kept.sum() >= 7
    np.testing.assert_array_equal(kept[:seen], full[:seen])
    measured = ~np.isnan(hull)
    assert measured[:seen].sum() > 0 and not measured[seen:].any()
    np.testing.assert_array_equal(hull[measured], full_hull[measured])
    a, b = gen.sample(5, 21), gen.sample(300, 21)
    np.testing.assert_array_equal(a.radii, b.radii[:5])
    np.testing.assert_array_equal(a.hull_volume, b.hull_volume[:5])


def test_the_saved_tilt_is_not_fitted_again(shifted, tmp_path, monkeypatch):
    gen, _ = shifted
    arrays, meta, _ = load_archive(gen.save(tmp_path / "gen.npz"), kind="grain-generator",
                                   max_version=3)
    assert {"cal_lambda", "cal_fit"} <= set(arrays)
    # a file written before the fit was saved: fitted again from the values, to the same numbers
    old = {k: v for k, v in arrays.items() if k not in ("cal_lambda", "cal_fit")}
    save_archive(tmp_path / "old.npz", kind="grain-generator", format_version=3, arrays=old,
                 meta=meta)
    refitted = GrainGenerator.load(tmp_path / "old.npz").calibration_

    def no_fit(*args, **kwargs):
        raise AssertionError("the saved tilt was fitted again")

    monkeypatch.setattr(DescriptorCalibration, "_fit_tilt", no_fit)
    loaded = GrainGenerator.load(tmp_path / "gen.npz")
    for cal in (loaded.calibration_, refitted):
        np.testing.assert_array_equal(cal._lam, gen.calibration_._lam)
        assert (cal.cap, cal.acceptance, cal.moment_gap, cal.target_acceptance) == (
            gen.calibration_.cap, gen.calibration_.acceptance, gen.calibration_.moment_gap,
            gen.calibration_.target_acceptance)
    np.testing.assert_array_equal(loaded.sample(60, 4).radii, gen.sample(60, 4).radii)
    broken = {**arrays, "cal_lambda": arrays["cal_lambda"][:-1]}
    save_archive(tmp_path / "badtilt.npz", kind="grain-generator", format_version=3,
                 arrays=broken, meta=meta)
    with pytest.raises(ModelFileError, match="badtilt.npz: .*invalid calibration.*saved tilt"):
        GrainGenerator.load(tmp_path / "badtilt.npz")
