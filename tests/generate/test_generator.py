import numpy as np
import pytest
from scipy import stats

from grainshape._files import save_archive
from grainshape.errors import GrainshapeError, ModelFileError, ParameterError
from grainshape.generate import (
    BATCH,
    DEFAULT_FLOOR_FRACTION,
    STREAM_BLOCK,
    GeneratedGrains,
    GrainGenerator,
    open_generator,
)
from grainshape.geometry import radial_properties
from grainshape.pod import ShapeModel


@pytest.fixture(scope="module")
def generator(synthetic_model):
    return GrainGenerator().fit(synthetic_model)


def test_sample_shapes_and_fields(generator, synthetic_model):
    g = generator.sample(100, 0)
    assert isinstance(g, GeneratedGrains)
    k = synthetic_model.coefficients_.shape[1]
    assert g.radii.shape == (100, synthetic_model.modes_.shape[1])
    assert g.coefficients.shape == (100, k)
    np.testing.assert_allclose(g.radii, synthetic_model.reconstruct(g.coefficients), rtol=1e-13)
    assert np.all(g.radii >= generator.radius_floor_)
    assert g.seed == 0 and g.first_index == 0 and g.unit == "cm"
    assert g.names[:2] == ["grain_00000", "grain_00001"]
    assert 0.0 <= g.rejection_rate < 1.0 and g.n_drawn >= 100
    assert g.rejection_rate == pytest.approx(1 - 100 / g.n_drawn)
    assert not g.radii.flags.writeable
    assert g.to_dict()["settings"]["copula"] == "gaussian"


def test_same_seed_same_grains(generator):
    a, b = generator.sample(300, 42), generator.sample(300, 42)
    np.testing.assert_array_equal(a.radii, b.radii)
    np.testing.assert_array_equal(a.coefficients, b.coefficients)
    assert not np.array_equal(a.radii, generator.sample(300, 43).radii)
    # A Generator seeds the stream deterministically given its state (and is advanced);
    # the recorded root seed sequence reproduces the set.
    rng = np.random.default_rng(5)
    rng.random(17)
    c = generator.sample(20, rng)
    assert c.seed is None
    again = np.random.default_rng(5)
    again.random(17)
    np.testing.assert_array_equal(generator.sample(20, again).radii, c.radii)
    root = np.random.SeedSequence(c.seed_sequence["entropy"],
                                  spawn_key=c.seed_sequence["spawn_key"])
    np.testing.assert_array_equal(generator.sample(20, root).radii, c.radii)
    assert not np.array_equal(generator.sample(20, rng).radii, c.radii)   # rng advanced


def test_smaller_samples_are_prefixes(generator):
    big = generator.sample(2 * STREAM_BLOCK + 17, 3)
    for n in (25, STREAM_BLOCK - 1, STREAM_BLOCK + 1, 2 * STREAM_BLOCK):
        np.testing.assert_array_equal(generator.sample(n, 3).radii, big.radii[:n])


@pytest.mark.parametrize("chunk", [7, 999, STREAM_BLOCK, BATCH, 1001, 10**6])
def test_sample_iter_matches_one_sample_call(ring_model, chunk):
    gen = GrainGenerator(copula="independent").fit(ring_model)  # ~ 1/3 rejected
    n = 2 * BATCH + 301
    whole = gen.sample(n, 8)
    chunks = list(gen.sample_iter(n, 8, chunk=chunk))
    assert all(len(c) == chunk for c in chunks[:-1]) and 0 < len(chunks[-1]) <= chunk
    np.testing.assert_array_equal(np.concatenate([c.radii for c in chunks]), whole.radii)
    np.testing.assert_array_equal(np.concatenate([c.coefficients for c in chunks]),
                                  whole.coefficients)
    assert [c.first_index for c in chunks] == list(range(0, n, chunk))[:len(chunks)]
    assert chunks[-1].n_drawn == whole.n_drawn
    assert chunks[-1].rejection_rate == pytest.approx(whole.rejection_rate)
    assert np.all(np.diff([c.n_drawn for c in chunks]) > 0)


def test_rejection_of_negative_radii(ring_model):
    # Independent (a, b) on the circle's bounding distribution reach sqrt(a^2+b^2) > 1 often.
    train = ring_model.reconstruct(ring_model.coefficients_)
    for copula in ("independent", "gaussian", "normal"):
        gen = GrainGenerator(copula=copula).fit(ring_model)
        assert gen.radius_floor_ == pytest.approx(DEFAULT_FLOOR_FRACTION * train.min())
        g = gen.sample(3000, 1)
        assert g.radii.min() >= gen.radius_floor_
        assert g.rejection_rate > 0.05
        # What was rejected: the unrestricted candidates do go below the floor.
        u = gen.dependence_.sample(2000, 2)
        c = u if gen.marginals_ is None else gen.marginals_.ppf(u)
        share = np.mean(ring_model.reconstruct(c).min(axis=1) < gen.radius_floor_)
        assert abs(share - g.rejection_rate) < 0.05


def test_absurd_rejection_gives_up(ring_model):
    top = float(ring_model.reconstruct(ring_model.coefficients_).max())
    gen = GrainGenerator(radius_floor=0.999 * top).fit(ring_model)
    with pytest.raises(GrainshapeError, match=r"% of \d+ generated candidates were rejected"):
        gen.sample(10, 0)


def test_max_rounds(ring_model):
    gen = GrainGenerator(copula="independent").fit(ring_model)
    with pytest.raises(GrainshapeError, match="`max_rounds`=1 batches"):
        gen.sample(2 * BATCH, 0, max_rounds=1)
    assert len(gen.sample(10, 0, max_rounds=1)) == 10


def test_exact_marginals_draw_observed_coefficients(generator, synthetic_model):
    g = generator.sample(500, 4)
    train = synthetic_model.coefficients_
    for k in range(train.shape[1]):
        assert np.isin(g.coefficients[:, k], train[:, k]).all()


def test_generated_descriptors_match_training(synthetic_model, directions):
    """KS of generated (1000, fixed seed) vs the 60 training grains: the method must pass."""
    real = radial_properties(synthetic_model.reconstruct(synthetic_model.coefficients_),
                             directions).table()
    gen = GrainGenerator().fit(synthetic_model)
    table = radial_properties(gen.sample(1000, 2025).radii, directions).table()
    for key in ("volume", "area", "mean_radius", "elongation", "flatness", "sphericity"):
        assert stats.ks_2samp(real[key], table[key]).pvalue > 0.01, key


def test_mode_means_and_variances_are_reproduced(generator, synthetic_model):
    c = generator.sample(20000, 6).coefficients
    train = synthetic_model.coefficients_
    # Exact marginals: each generated coefficient is a resampled training value, so the sample
    # means and variances agree within the resampling error.
    se = train.std(axis=0) / np.sqrt(20000)
    assert np.all(np.abs(c.mean(axis=0) - train.mean(axis=0)) < 6 * se)
    np.testing.assert_allclose(c.var(axis=0), train.var(axis=0), rtol=0.1)


@pytest.mark.parametrize("copula", ["gaussian", "student-t", "independent", "normal"])
@pytest.mark.parametrize("marginal", ["exact", "interpolated", "kde"])
def test_every_variant_generates_valid_grains(synthetic_model, copula, marginal):
    gen = GrainGenerator(copula=copula, marginal=marginal, n_modes=12).fit(synthetic_model)
    g = gen.sample(200, 0)
    assert g.coefficients.shape == (200, 12)
    assert np.all(np.isfinite(g.radii)) and g.radii.min() >= gen.radius_floor_
    np.testing.assert_allclose(g.radii, synthetic_model.reconstruct(g.coefficients), rtol=1e-13)


def test_truncated_modes(synthetic_model):
    gen = GrainGenerator(n_modes=3).fit(synthetic_model)
    g = gen.sample(50, 0)
    expected = synthetic_model.mean_ + g.coefficients @ synthetic_model.modes_[:3]
    np.testing.assert_allclose(g.radii, expected, rtol=1e-13)
    assert gen.dependence_.dim_ == 3


def test_save_load_round_trip(tmp_path, synthetic_model):
    for copula, marginal in (("gaussian", "exact"), ("student-t", "kde"), ("normal", "exact")):
        gen = GrainGenerator(copula=copula, marginal=marginal, n_modes=10, radius_floor=0.2).fit(synthetic_model)
        path = gen.save(tmp_path / f"gen-{copula}.npz")
        back = GrainGenerator.load(path)
        assert back.settings == gen.settings
        np.testing.assert_array_equal(back.sample(100, 3).radii, gen.sample(100, 3).radii)
        with_model = GrainGenerator.load(path, model=synthetic_model)
        np.testing.assert_array_equal(with_model.sample(10, 1).radii, gen.sample(10, 1).radii)


def test_load_errors(tmp_path, synthetic_model, synthetic_radii, directions, make_dataset):
    gen = GrainGenerator().fit(synthetic_model)
    path = gen.save(tmp_path / "gen.npz")
    other = ShapeModel().fit(make_dataset(synthetic_radii[:30], directions))
    with pytest.raises(ModelFileError, match="gen.npz: was fitted on a different shape model"):
        GrainGenerator.load(path, model=other)
    model_path = synthetic_model.save(tmp_path / "model.npz")
    with pytest.raises(ModelFileError, match="is a grainshape 'shape-model' file, expected 'grain-generator'"):
        GrainGenerator.load(model_path)
    save_archive(tmp_path / "newer.npz", kind="grain-generator", format_version=4, arrays={})
    with pytest.raises(ModelFileError, match="newer.npz: has format version 4, newer"):
        GrainGenerator.load(tmp_path / "newer.npz")
    save_archive(tmp_path / "empty.npz", kind="grain-generator", format_version=1, arrays={})
    with pytest.raises(ModelFileError, match="empty.npz: grain generator file lacks"):
        GrainGenerator.load(tmp_path / "empty.npz")
    (tmp_path / "text.npz").write_text("hello")
    with pytest.raises(ModelFileError, match="text.npz"):
        GrainGenerator.load(tmp_path / "text.npz")
    with pytest.raises(ModelFileError, match="missing.npz: no such file"):
        GrainGenerator.load(tmp_path / "missing.npz")


# load_archive owns the file handle, so a truncated zip must not leak it (no ResourceWarning
# under filterwarnings=error once the garbage collector runs).
def test_load_truncated_file(tmp_path, synthetic_model):
    import gc

    path = GrainGenerator().fit(synthetic_model).save(tmp_path / "gen.npz")
    data = path.read_bytes()
    (tmp_path / "cut.npz").write_bytes(data[: len(data) // 2])
    with pytest.raises(ModelFileError, match="cut.npz: .*truncated or corrupt"):
        GrainGenerator.load(tmp_path / "cut.npz")
    gc.collect()


def test_open_generator_accepts_model_or_generator(tmp_path, synthetic_model):
    model_path = synthetic_model.save(tmp_path / "model.npz")
    from_model = open_generator(model_path, copula="independent", n_modes=5)
    assert from_model.settings["copula"] == "independent" and from_model.n_modes_ == 5
    gen_path = from_model.save(tmp_path / "gen.npz")
    np.testing.assert_array_equal(open_generator(gen_path).sample(5, 0).radii,
                                  from_model.sample(5, 0).radii)
    with pytest.raises(ParameterError, match="is a saved generator: its settings are fixed"):
        open_generator(gen_path, n_modes=3)
    save_archive(tmp_path / "other.npz", kind="radial-dataset", format_version=1, arrays={})
    with pytest.raises(ModelFileError, match="other.npz: is a grainshape 'radial-dataset' file, "
                                             "expected a 'grain-generator' or 'shape-model' file"):
        open_generator(tmp_path / "other.npz")
    # the kind comes from the header, not from an error message: a broken shape-model file
    # reports its own problem instead of being taken for another kind
    save_archive(tmp_path / "bad_model.npz", kind="shape-model", format_version=1, arrays={})
    with pytest.raises(ModelFileError, match="bad_model.npz") as err:
        open_generator(tmp_path / "bad_model.npz")
    assert "grain-generator" not in str(err.value)
    (tmp_path / "foreign.npz").write_bytes(b"not a zip")
    with pytest.raises(ModelFileError, match="foreign.npz: .*grainshape grain generator or "
                                             "shape model file"):
        open_generator(tmp_path / "foreign.npz")


def test_bad_parameters(synthetic_model, synthetic_radii, directions, make_dataset):
    k = synthetic_model.coefficients_.shape[1]
    # options are checked by the constructor, the data by fit
    for bad in (0, 2.5, True):
        with pytest.raises(ParameterError, match=f"`n_modes` must be an integer >= 1 or None, got {bad!r}"):
            GrainGenerator(n_modes=bad)
    with pytest.raises(ParameterError, match=f"`n_modes` must be an integer between 1 and {k} .*got {k + 1}"):
        GrainGenerator(n_modes=k + 1).fit(synthetic_model)
    for bad in (float("nan"), -1.0, "0.1"):
        with pytest.raises(ParameterError, match="`radius_floor` must be a finite number >= 0"):
            GrainGenerator(radius_floor=bad)
    with pytest.raises(ParameterError, match="`copula` must be one of .*got 'clayton'"):
        GrainGenerator(copula="clayton")
    with pytest.raises(ParameterError, match="`marginal` must be one of .*got 'beta'"):
        GrainGenerator(marginal="beta")
    tiny = ShapeModel().fit(make_dataset(synthetic_radii[:2], directions))
    with pytest.raises(ParameterError, match="at least 3 grains .*got 2"):
        GrainGenerator().fit(tiny)
    with pytest.raises(ParameterError, match="`model` must be a fitted ShapeModel, got dict"):
        GrainGenerator().fit({})
    with pytest.raises(TypeError):
        GrainGenerator(synthetic_model)      # data go to fit, not to the constructor
    gen = GrainGenerator()
    assert "not fitted" in repr(gen)
    with pytest.raises(ParameterError, match=r"not fitted yet; call fit\(model\) first"):
        gen.sample(3, 0)
    gen.fit(synthetic_model)
    for bad in (0, -5, 2.5, True, "10", None):
        with pytest.raises(ParameterError, match=f"`n` must be an integer >= 1, got {bad!r}"):
            gen.sample(bad, 0)
    with pytest.raises(ParameterError, match="`chunk` must be an integer >= 1, got 0"):
        gen.sample_iter(10, 0, chunk=0)  # checked at the call, not at the first chunk
    with pytest.raises(ParameterError, match="`max_rounds` must be an integer >= 1, got 0"):
        gen.sample(10, 0, max_rounds=0)


def test_meshes_of_generated_grains(generator, synthetic_model, directions):
    g = generator.sample(6, 0)
    meshes = generator.meshes(g)
    assert [m.name for m in meshes] == [f"grain_{i:05d}" for i in range(6)]
    assert all(m.unit == "cm" and m.source == "generated" for m in meshes)
    np.testing.assert_allclose(meshes[3].vertices, g.radii[3][:, None] * directions.directions)
    # Closed, outward: the signed tetrahedra volume equals the radial-mesh volume formula.
    tri = meshes[2].triangles
    vol = np.einsum("ij,ij->i", tri[:, 0], np.cross(tri[:, 1], tri[:, 2])).sum() / 6.0
    assert vol == pytest.approx(radial_properties(g.radii[2], directions).volume[0], rel=1e-12)
    later = list(generator.sample_iter(8, 0, chunk=5))[1]
    assert [m.name for m in generator.meshes(later)] == [f"grain_{i:05d}" for i in (5, 6, 7)]
    with pytest.raises(ParameterError, match="`generated` must be GeneratedGrains, got ndarray"):
        generator.meshes(np.zeros((2, 3)))


def test_meshes_need_directions(synthetic_radii):
    bare = ShapeModel().fit(synthetic_radii)  # a bare array: no direction set
    gen = GrainGenerator().fit(bare)
    with pytest.raises(ParameterError, match="the model has no direction set"):
        gen.meshes(gen.sample(2, 0))


@pytest.mark.parametrize("copula", ["gaussian", "student-t", "independent"])
def test_scaling_the_grains_scales_the_generated_grains(synthetic_radii, directions, make_dataset,
                                                        copula):
    # Ranks (hence the copula), the POD modes and the chosen order statistics do not change when
    # every grain is scaled by c: the same seed gives the same grains, scaled by c.
    c = 2.5
    base = ShapeModel().fit(make_dataset(synthetic_radii, directions))
    scaled = ShapeModel().fit(make_dataset(c * synthetic_radii, directions))
    a = GrainGenerator(copula=copula, n_modes=20).fit(base).sample(300, 77)
    b = GrainGenerator(copula=copula, n_modes=20).fit(scaled).sample(300, 77)
    np.testing.assert_allclose(b.radii, c * a.radii, rtol=1e-9)
    assert b.n_drawn == a.n_drawn


def test_uncentred_model(synthetic_radii, directions, make_dataset):
    model = ShapeModel(centered=False).fit(make_dataset(synthetic_radii, directions))
    g = GrainGenerator().fit(model).sample(400, 1)
    np.testing.assert_allclose(g.radii, model.reconstruct(g.coefficients), rtol=1e-12)
    real = radial_properties(synthetic_radii, directions).table()
    new = radial_properties(g.radii, directions).table()
    assert stats.ks_2samp(real["volume"], new["volume"]).pvalue > 0.01
