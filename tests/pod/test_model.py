import json
import re

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from grainshape._files import save_archive
from grainshape.errors import ModelFileError, ParameterError
from grainshape.pod import EnergyCurve, ShapeModel

from .conftest import ellipsoid_radii, synthetic_dataset


def low_rank(seed: int, g: int, m: int, r: int, *, offset: float = 3.0) -> np.ndarray:
    rng = np.random.default_rng(seed)
    return offset + rng.normal(size=(g, r)) @ rng.normal(size=(r, m))


def random_weights(seed: int, m: int) -> np.ndarray:
    w = np.random.default_rng(seed).uniform(0.3, 2.0, m)
    return w * (4 * np.pi / w.sum())


# ----------------------------------------------------------------------------- exact recovery


@settings(max_examples=25, deadline=None)
@given(seed=st.integers(0, 2**31), r=st.integers(1, 6), g_extra=st.integers(3, 20),
       m=st.integers(8, 60), method=st.sampled_from(["auto", "snapshots", "direct"]))
def test_known_rank_is_recovered(seed, r, g_extra, m, method):
    g = r + g_extra
    r = min(r, m - 1)
    radii = low_rank(seed, g, m, r)
    w = random_weights(seed + 1, m)
    model = ShapeModel(method=method).fit(radii, w)
    assert model.n_modes == r
    assert model.error(r) == 0.0
    assert model.error(0) == 1.0
    np.testing.assert_allclose(model.reconstruct(), radii, atol=1e-10, rtol=0)
    np.testing.assert_allclose(model.reconstruct(model.project(radii), k=r), radii, atol=1e-10)
    if r > 1:
        assert model.error(r - 1) > 0


def test_full_rank_reconstruction_with_all_modes(rng):
    radii = 2.0 + rng.normal(size=(25, 40))
    for method in ("snapshots", "direct"):
        model = ShapeModel(method=method).fit(radii)
        assert model.n_modes == 24  # centred data of 25 grains has rank 24
        np.testing.assert_allclose(model.reconstruct(), radii, atol=1e-10, rtol=0)
    wide = 2.0 + rng.normal(size=(60, 30))  # more grains than directions: rank M
    model = ShapeModel().fit(wide)
    assert model.n_modes == 30
    np.testing.assert_allclose(model.reconstruct(), wide, atol=1e-10, rtol=0)


def test_spheres_of_random_radius_closed_form(directions, rng):
    """Spheres of radius c_g: one constant mode 1/sqrt(4 pi), coefficient (c - mean c) sqrt(4 pi)."""
    c = rng.uniform(1.0, 3.0, 12)
    radii = np.repeat(c[:, None], len(directions), axis=1)
    model = ShapeModel().fit(synthetic_dataset(directions, radii, ()))
    assert model.n_modes == 1
    np.testing.assert_allclose(model.modes_[0], 1.0 / np.sqrt(4 * np.pi), rtol=1e-12)
    np.testing.assert_allclose(model.coefficients_[:, 0], (c - c.mean()) * np.sqrt(4 * np.pi),
                               rtol=1e-10, atol=1e-12)
    assert model.eigenvalues_[0] == pytest.approx(4 * np.pi * c.var(ddof=1), rel=1e-12)
    np.testing.assert_allclose(model.mean_, c.mean(), rtol=1e-14)


def test_degree_one_perturbations_span_x_and_z(directions, rng):
    """R = 1 + a z + b x: two modes, both in span{x, z} of the direction coordinates."""
    d = directions.directions
    a, b = rng.normal(0, 0.2, 30), rng.normal(0, 0.05, 30)
    radii = 1.0 + a[:, None] * d[:, 2] + b[:, None] * d[:, 0]
    model = ShapeModel().fit(radii, directions.weights)
    assert model.n_modes == 2
    basis = np.column_stack([d[:, 0], d[:, 2], np.ones(len(d))])
    coef, *_ = np.linalg.lstsq(basis, model.modes_.T, rcond=None)
    np.testing.assert_allclose(basis @ coef, model.modes_.T, atol=1e-10)


# ----------------------------------------------------------------------------- energy / error


def test_energy_and_error_curves(grain_set):
    model = ShapeModel().fit(grain_set)
    k = np.arange(model.n_modes + 1)
    err = model.error(k)
    assert err[0] == 1.0 and err[-1] == 0.0
    assert np.all(np.diff(err) <= 0)
    np.testing.assert_allclose(model.energy(k), 1 - err, atol=0)
    assert model.energy(model.n_modes) == 1.0
    assert isinstance(model.error(3), float)
    assert model.error(np.int64(3)) == model.error(3)
    lam = model.eigenvalues_
    assert model.error(3) == pytest.approx(lam[3:].sum() / lam.sum(), rel=1e-12)
    curve = model.energy_curve()
    assert isinstance(curve, EnergyCurve)
    np.testing.assert_array_equal(curve.k, np.arange(1, model.n_modes + 1))
    np.testing.assert_array_equal(curve.error, err[1:])
    assert curve.energy[-1] == 1.0 and np.all(np.diff(curve.energy) >= 0)
    assert np.all(np.diff(lam) <= 0) and np.all(lam > 0)


@pytest.mark.parametrize("eps", [0.5, 0.1, 0.01, 1e-3, 1e-9])
def test_n_modes_for_error_is_the_smallest_k(grain_set, eps):
    model = ShapeModel().fit(grain_set)
    k = model.n_modes_for_error(eps)
    assert model.error(k) <= eps
    assert k == 0 or model.error(k - 1) > eps


def test_eigenvalues_are_coefficient_variances(grain_set):
    model = ShapeModel().fit(grain_set)
    # Gram eigenvalues are accurate to round-off of the largest one
    np.testing.assert_allclose(model.coefficients_.var(axis=0, ddof=1), model.eigenvalues_,
                               rtol=1e-10, atol=1e-14 * model.eigenvalues_[0])
    np.testing.assert_allclose(model.coefficients_.mean(axis=0), 0, atol=1e-12)
    cov = np.cov(model.coefficients_, rowvar=False)
    np.testing.assert_allclose(cov, np.diag(model.eigenvalues_), atol=1e-10 * model.eigenvalues_[0])


# ----------------------------------------------------------------------------- modes


@pytest.mark.parametrize("method", ["snapshots", "direct"])
def test_modes_are_weighted_orthonormal(grain_set, method):
    model = ShapeModel(method=method).fit(grain_set)
    w = grain_set.directions.weights
    gram = (model.modes_ * w) @ model.modes_.T
    np.testing.assert_allclose(gram, np.eye(model.n_modes), atol=1e-10)
    np.testing.assert_array_equal(model.weights_, w)
    assert model.directions_ is grain_set.directions


def test_snapshot_and_direct_paths_agree(grain_set, rng):
    for radii, w in ((grain_set.radii, grain_set.directions.weights),   # M > G
                     (2 + rng.normal(size=(80, 20)), random_weights(3, 20))):  # G > M
        snap = ShapeModel(method="snapshots").fit(radii, w)
        direct = ShapeModel(method="direct").fit(radii, w)
        assert snap.n_modes == direct.n_modes
        np.testing.assert_allclose(snap.eigenvalues_, direct.eigenvalues_, rtol=1e-9)
        # modes of well separated eigenvalues agree, with the same signs
        sep = np.r_[np.inf, np.diff(-snap.eigenvalues_)] / snap.eigenvalues_[0]
        ok = (sep > 1e-6) & (np.r_[sep[1:], np.inf] > 1e-6)
        np.testing.assert_allclose(snap.modes_[ok], direct.modes_[ok], atol=1e-7)
        np.testing.assert_allclose(snap.reconstruct(), direct.reconstruct(), atol=1e-10)
    auto = ShapeModel().fit(grain_set)
    assert auto.provenance_["shape_model"]["method"] == "snapshots"
    assert ShapeModel().fit(2 + rng.normal(size=(30, 10))).provenance_["shape_model"]["method"] == "direct"


def test_signs_are_deterministic(grain_set):
    a = ShapeModel().fit(grain_set)
    b = ShapeModel().fit(grain_set)
    np.testing.assert_array_equal(a.modes_, b.modes_)
    np.testing.assert_array_equal(a.coefficients_, b.coefficients_)
    peak = np.argmax(np.abs(a.modes_), axis=1)
    assert np.all(a.modes_[np.arange(a.n_modes), peak] > 0)


@pytest.mark.parametrize("method", ["snapshots", "direct"])
def test_signs_survive_negated_input(grain_set, method):
    """R -> -R flips every singular vector of the solver; the sign rule must undo it."""
    a = ShapeModel(method=method).fit(grain_set.radii, grain_set.directions.weights)
    b = ShapeModel(method=method).fit(-grain_set.radii, grain_set.directions.weights)
    np.testing.assert_allclose(b.modes_, a.modes_, atol=1e-10)
    np.testing.assert_allclose(b.coefficients_, -a.coefficients_, atol=1e-10)
    np.testing.assert_allclose(b.mean_, -a.mean_, atol=1e-14)


def test_row_order_does_not_change_the_modes(grain_set):
    perm = np.random.default_rng(1).permutation(len(grain_set.radii))
    w = grain_set.directions.weights
    a = ShapeModel().fit(grain_set.radii, w)
    b = ShapeModel().fit(grain_set.radii[perm], w)
    top = 10  # well separated leading modes
    np.testing.assert_allclose(b.modes_[:top], a.modes_[:top], atol=1e-8)
    np.testing.assert_allclose(b.coefficients_[:, :top], a.coefficients_[perm, :top], atol=1e-8)


# ----------------------------------------------------------------------------- uncentred


def test_uncentred_model(grain_set):
    model = ShapeModel(centered=False).fit(grain_set)
    np.testing.assert_array_equal(model.mean_, 0.0)
    assert model.n_modes == len(grain_set.radii)  # raw data: full rank G
    np.testing.assert_allclose(model.reconstruct(), grain_set.radii, atol=1e-10)
    # eigenvalues: mean squares of the coefficients
    np.testing.assert_allclose((model.coefficients_**2).mean(axis=0), model.eigenvalues_, rtol=1e-10)
    # the first uncentred mode is nearly the normalised mean shape and carries most of the energy
    w = grain_set.directions.weights
    mean = grain_set.radii.mean(axis=0)
    cosine = (model.modes_[0] * w) @ mean / np.sqrt((mean**2) @ w)
    assert cosine > 0.99
    assert model.energy(1) > 0.95
    # its error is the pooled error of the raw radii
    k = np.arange(model.n_modes + 1)
    np.testing.assert_allclose(model.projection_error(grain_set.radii, k, pooled=True),
                               model.error(k), atol=1e-12)


# ----------------------------------------------------------------------------- projection


def test_projection_error(grain_set):
    model = ShapeModel().fit(grain_set)
    k = np.arange(model.n_modes + 1)
    per = model.projection_error(grain_set, k)
    assert per.shape == (len(grain_set.radii), len(k))
    assert np.all(per >= 0) and np.all(per <= 1 + 1e-12)
    assert np.all(np.diff(per, axis=1) <= 1e-12)
    np.testing.assert_allclose(per[:, 0], 1.0)
    np.testing.assert_allclose(per[:, -1], 0.0, atol=1e-20)
    # pooled over the training grains it is exactly error(k)
    np.testing.assert_allclose(model.projection_error(grain_set.radii, k, pooled=True),
                               model.error(k), atol=1e-13)
    # scalar k and 1-D radii
    assert model.projection_error(grain_set.radii, 3).shape == (40,)
    assert model.projection_error(grain_set.radii[5], 3) == pytest.approx(per[5, 3])
    # relative to the raw radii: smaller, same numerator
    raw = model.projection_error(grain_set.radii, 3, relative_to="radii")
    w = grain_set.directions.weights
    x = grain_set.radii - model.mean_
    np.testing.assert_allclose(raw, per[:, 3] * ((x**2) @ w) / ((grain_set.radii**2) @ w),
                               rtol=1e-10)


def test_project_and_reconstruct_shapes(grain_set):
    model = ShapeModel().fit(grain_set)
    np.testing.assert_allclose(model.project(grain_set), model.coefficients_, atol=1e-12)
    one = model.project(grain_set.radii[3])
    assert one.shape == (model.n_modes,)
    np.testing.assert_allclose(model.reconstruct(one), grain_set.radii[3], atol=1e-10)
    np.testing.assert_allclose(model.reconstruct(one[:4]), model.reconstruct(one, k=4), atol=1e-14)
    np.testing.assert_allclose(model.reconstruct(k=0), np.tile(model.mean_, (40, 1)))
    assert model.reconstruct(model.coefficients_[:5, :7]).shape == (5, len(grain_set.directions))


def test_projection_is_the_best_approximation(grain_set, rng):
    """Eckart-Young: no other rank-k subspace approximates the training grains better."""
    model = ShapeModel().fit(grain_set)
    w = grain_set.directions.weights
    x = grain_set.radii - model.mean_
    k = 3
    q, _ = np.linalg.qr(rng.normal(size=(len(w), k)) * 1.0)
    basis = q.T / np.sqrt(w)  # weighted-orthonormal random subspace
    resid = x - ((x * w) @ basis.T) @ basis
    assert ((resid**2) @ w).sum() / ((x**2) @ w).sum() > model.error(k)


def test_translation_of_all_grains_leaves_centred_modes(grain_set):
    """Adding the same function to every grain changes only the mean of a centred model."""
    shift = 0.3 + 0.1 * grain_set.directions.directions[:, 0]
    a = ShapeModel().fit(grain_set)
    b = ShapeModel().fit(grain_set.radii + shift, grain_set.directions.weights)
    np.testing.assert_allclose(b.mean_, a.mean_ + shift, atol=1e-12)
    np.testing.assert_allclose(b.modes_[:10], a.modes_[:10], atol=1e-8)
    np.testing.assert_allclose(b.eigenvalues_, a.eigenvalues_, rtol=1e-8)


def test_dataset_metadata_is_kept(grain_set):
    model = ShapeModel().fit(grain_set)
    assert model.names_ == grain_set.names
    assert model.unit_ == "cm" and model.n_grains_ == 40
    assert model.provenance_["source"] == "synthetic"
    assert model.provenance_["shape_model"]["n_modes"] == model.n_modes
    assert "n_modes=39" in repr(model)
    bare = ShapeModel().fit(grain_set.radii)
    assert bare.names_[0] == "grain_000" and bare.directions_ is None
    np.testing.assert_allclose(bare.weights_, 4 * np.pi / 200)


def test_reconstruct_mesh_is_a_closed_radial_mesh(grain_set):
    model = ShapeModel().fit(grain_set)
    mesh = model.reconstruct_mesh(4)
    np.testing.assert_allclose(np.linalg.norm(mesh.vertices, axis=1), grain_set.radii[4], atol=1e-10)
    assert mesh.name == "g04_k39" and mesh.unit == "cm"
    coarse = model.reconstruct_mesh(model.coefficients_[4], k=2, name="two")
    np.testing.assert_allclose(np.linalg.norm(coarse.vertices, axis=1),
                               model.reconstruct(model.coefficients_[4], k=2), atol=1e-10)
    assert coarse.name == "two"
    with pytest.raises(ParameterError, match="fitted on a bare radii array"):
        ShapeModel().fit(grain_set.radii).reconstruct_mesh(0)
    with pytest.raises(ParameterError, match="`grain` must be a training grain index in 0..39"):
        model.reconstruct_mesh(40)


# ----------------------------------------------------------------------------- save / load


def assert_same_model(a: ShapeModel, b: ShapeModel):
    for name in ("mean_", "eigenvalues_", "singular_values_", "modes_", "coefficients_", "weights_"):
        np.testing.assert_array_equal(getattr(a, name), getattr(b, name))
        assert getattr(a, name).dtype == getattr(b, name).dtype
    assert a.names_ == b.names_ and a.unit_ == b.unit_ and a.n_grains_ == b.n_grains_
    assert a.centered == b.centered


@pytest.mark.parametrize("centered", [True, False])
def test_save_load_is_bit_identical(grain_set, tmp_path, centered):
    model = ShapeModel(centered=centered).fit(grain_set)
    path = model.save(tmp_path / "model.npz")
    loaded = ShapeModel.load(path)
    assert_same_model(model, loaded)
    assert loaded.directions_ == grain_set.directions
    k = np.arange(model.n_modes + 1)
    np.testing.assert_array_equal(loaded.error(k), model.error(k))
    np.testing.assert_array_equal(loaded.reconstruct(k=5), model.reconstruct(k=5))
    np.testing.assert_array_equal(loaded.project(grain_set.radii), model.project(grain_set.radii))
    assert loaded.n_modes_for_error(0.01) == model.n_modes_for_error(0.01)
    assert loaded.provenance_["source"] == "synthetic"
    assert list(tmp_path.iterdir()) == [path]  # atomic write leaves no temporary file


def test_save_load_bare_model(tmp_path, rng):
    model = ShapeModel().fit(2 + rng.normal(size=(10, 30)))
    loaded = ShapeModel.load(model.save(tmp_path / "bare.npz"))
    assert_same_model(model, loaded)
    assert loaded.directions_ is None


@pytest.fixture
def saved(grain_set, tmp_path):
    return ShapeModel().fit(grain_set).save(tmp_path / "model.npz")


def test_load_truncated_file(saved, tmp_path):
    data = saved.read_bytes()
    bad = tmp_path / "truncated.npz"
    bad.write_bytes(data[: len(data) // 2])
    with pytest.raises(ModelFileError, match=re.escape(str(bad)) + ".*truncated or corrupt"):
        ShapeModel.load(bad)


def test_load_corrupt_file(saved, tmp_path):
    data = bytearray(saved.read_bytes())
    data[100:400] = bytes(300)
    bad = tmp_path / "corrupt.npz"
    bad.write_bytes(bytes(data))
    with pytest.raises(ModelFileError, match=re.escape(str(bad))):
        ShapeModel.load(bad)


def test_load_foreign_files(tmp_path):
    text = tmp_path / "notes.npz"
    text.write_text("hello")
    with pytest.raises(ModelFileError, match=re.escape(str(text))):
        ShapeModel.load(text)
    other = tmp_path / "other.npz"
    np.savez(other, x=np.arange(3))
    with pytest.raises(ModelFileError, match=re.escape(str(other)) + ".*no grainshape header"):
        ShapeModel.load(other)
    missing = tmp_path / "missing.npz"
    with pytest.raises(ModelFileError, match=re.escape(str(missing)) + ": no such file"):
        ShapeModel.load(missing)


def test_load_newer_version_and_wrong_kind(tmp_path):
    newer = save_archive(tmp_path / "newer.npz", kind="shape-model", format_version=2,
                         arrays={"mean": np.zeros(3)})
    with pytest.raises(ModelFileError, match=re.escape(str(newer)) + ".*format version 2, newer"):
        ShapeModel.load(newer)
    wrong = save_archive(tmp_path / "dataset.npz", kind="radial-dataset", format_version=1,
                         arrays={"radii": np.ones((2, 3))})
    with pytest.raises(ModelFileError, match="'radial-dataset' file, expected 'shape-model'"):
        ShapeModel.load(wrong)


def test_load_inconsistent_arrays(saved, tmp_path):
    with np.load(saved) as data:
        arrays = {k: data[k] for k in data.files}
    header = json.loads(bytes(arrays.pop("__header__")).decode())
    arrays = {k[2:]: v for k, v in arrays.items()}
    meta = header["meta"]
    broken = dict(arrays, modes=arrays["modes"][:, :-1])
    bad = save_archive(tmp_path / "shapes.npz", kind="shape-model", format_version=1,
                       arrays=broken, meta=meta)
    with pytest.raises(ModelFileError, match=re.escape(str(bad)) + ".*inconsistent"):
        ShapeModel.load(bad)
    missing = {k: v for k, v in arrays.items() if k != "coefficients"}
    bad2 = save_archive(tmp_path / "lacks.npz", kind="shape-model", format_version=1,
                        arrays=missing, meta=meta)
    with pytest.raises(ModelFileError, match=re.escape(str(bad2)) + ".*lacks.*coefficients"):
        ShapeModel.load(bad2)


# ----------------------------------------------------------------------------- bad input


def test_bad_radii(directions):
    radii = ellipsoid_radii(np.array([[1.0, 1, 1], [2, 1, 1], [1, 2, 1]]), directions.directions)
    nan = radii.copy()
    nan[1, 7] = np.nan
    with pytest.raises(ParameterError, match=r"`data` must be finite, got nan for grain 1, direction 7"):
        ShapeModel().fit(nan)
    with pytest.raises(ParameterError, match="at least 2 grains for a POD, got 1"):
        ShapeModel().fit(radii[:1])
    with pytest.raises(ParameterError, match=r"\(n_grains, n_directions\) array, got shape \(3, 2, 100\)"):
        ShapeModel().fit(radii.reshape(3, 2, 100))
    with pytest.raises(ParameterError, match="no variance: every grain has the same radii"):
        ShapeModel().fit(np.ones((4, 10)))
    same = np.tile(0.1 * np.random.default_rng(0).uniform(1, 3, 10), (7, 1))  # mean rounds off
    with pytest.raises(ParameterError, match="no variance: every grain has the same radii"):
        ShapeModel(method="direct").fit(same)
    with pytest.raises(ParameterError, match="no variance: every radius is zero"):
        ShapeModel(centered=False).fit(np.zeros((4, 10)))
    with pytest.raises(ParameterError, match="numeric"):
        ShapeModel().fit([["a", "b"], ["c", "d"]])


def test_bad_weights(rng):
    radii = 2 + rng.normal(size=(5, 10))
    with pytest.raises(ParameterError, match=r"`weights` must have shape \(10,\).*got shape \(9,\)"):
        ShapeModel().fit(radii, np.ones(9))
    with pytest.raises(ParameterError, match="`weights` must be finite and positive, got 0.0 at index 3"):
        ShapeModel().fit(radii, np.r_[np.ones(3), 0.0, np.ones(6)])
    with pytest.raises(ParameterError, match="finite and positive, got -1.0"):
        ShapeModel().fit(radii, -np.ones(10))
    with pytest.raises(ParameterError, match="finite and positive, got nan"):
        ShapeModel().fit(radii, np.full(10, np.nan))


def test_bad_k_and_eps(grain_set):
    model = ShapeModel().fit(grain_set)
    K = model.n_modes
    for k in (-1, K + 1):
        with pytest.raises(ParameterError, match=f"`k` must be between 0 and {K}, got {k}"):
            model.error(k)
    with pytest.raises(ParameterError, match=f"between 0 and {K}, got {K + 5}"):
        model.energy(np.array([0, K + 5]))
    with pytest.raises(ParameterError, match=r"`k` must be an integer.*got 1.5"):
        model.error(1.5)
    with pytest.raises(ParameterError, match="`k` must be an integer"):
        model.error(True)
    with pytest.raises(ParameterError, match="`k` must be between 0 and 4, got 5"):
        model.reconstruct(model.coefficients_[:, :4], k=5)
    with pytest.raises(ParameterError, match=f"K' <= {K} modes, got shape"):
        model.reconstruct(np.zeros((2, K + 1)))
    with pytest.raises(ParameterError, match="`coefficients` must be finite"):
        model.reconstruct(np.full((1, 3), np.nan))
    with pytest.raises(ParameterError, match=f"between 0 and {K}, got {K + 1}"):
        model.projection_error(grain_set.radii, K + 1)
    for eps in (0, 1, -0.1, 1.5, float("nan"), "0.1", True):
        with pytest.raises(ParameterError, match=r"`eps` must be a number in \(0, 1\)"):
            model.n_modes_for_error(eps)


def test_bad_projection_input_and_settings(grain_set):
    model = ShapeModel().fit(grain_set)
    with pytest.raises(ParameterError, match=r"must have 200 directions \(columns\) like the model, got shape \(2, 199\)"):
        model.project(np.ones((2, 199)))
    with pytest.raises(ParameterError, match="`relative_to` must be 'model' or 'radii'"):
        model.projection_error(grain_set.radii, 2, relative_to="mean")
    with pytest.raises(ParameterError, match="grain 0 has zero norm about the mean"):
        model.projection_error(model.mean_[None], 2)
    with pytest.raises(ParameterError, match="not fitted yet"):
        ShapeModel().error(1)
    with pytest.raises(ParameterError, match="`centered` must be True or False, got 'yes'"):
        ShapeModel(centered="yes")
    with pytest.raises(ParameterError, match="`method` must be one of"):
        ShapeModel(method="eig")
    with pytest.raises(ParameterError, match=r"`rank_tol` must be a number in \[0, 1\)"):
        ShapeModel(rank_tol=2.0)
    with pytest.raises(TypeError):
        ShapeModel(True)  # options are keyword-only


# ----------------------------------------------------------------------------- symmetries


@pytest.mark.parametrize("transform", ["rotation", "mirror"])
def test_rotated_or_mirrored_grains_give_permuted_modes(transform):
    """A rotation by one azimuth step, or the mirror z -> -z, maps the constant-step set onto
    itself: transforming every grain permutes the directions, so the eigenvalues are unchanged
    and each mode is the transformed mode."""
    from grainshape.sphere import constant_step

    ds = constant_step(13, 24)
    d = ds.directions
    axes = np.random.default_rng(2).uniform(0.7, 1.5, size=(20, 3))
    tilt = np.random.default_rng(3).normal(0, 0.3, size=(20, 3))
    radii = ellipsoid_radii(axes, d) * (1 + 0.1 * np.tanh(tilt @ d.T))
    if transform == "rotation":
        c, s = np.cos(2 * np.pi / 24), np.sin(2 * np.pi / 24)
        moved = d @ np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]]).T
    else:
        moved = d * np.array([1.0, 1.0, -1.0])
    # direction i of the transformed grain looks along moved[i]: its radius is the original's
    # along the direction that lands there
    perm = np.argmin(np.linalg.norm(d[:, None, :] - moved[None, :, :], axis=2), axis=0)
    np.testing.assert_allclose(d[perm], moved, atol=1e-12)
    np.testing.assert_allclose(ds.weights[perm], ds.weights, rtol=1e-10)
    a = ShapeModel().fit(radii, ds.weights)
    b = ShapeModel().fit(radii[:, np.argsort(perm)], ds.weights)
    np.testing.assert_allclose(b.eigenvalues_, a.eigenvalues_, rtol=1e-9)
    top = 8
    moved_modes = a.modes_[:top, np.argsort(perm)]
    signs = np.sign(np.sum(moved_modes * b.modes_[:top] * ds.weights, axis=1))
    np.testing.assert_allclose(b.modes_[:top], signs[:, None] * moved_modes, atol=1e-8)


def test_explicit_weights_override_the_dataset_ones(grain_set):
    w = random_weights(9, len(grain_set.directions))
    a = ShapeModel().fit(grain_set, w)
    b = ShapeModel().fit(grain_set.radii, w)
    np.testing.assert_array_equal(a.weights_, w)
    np.testing.assert_allclose(a.eigenvalues_, b.eigenvalues_, rtol=1e-12)
    assert not np.allclose(a.eigenvalues_, ShapeModel().fit(grain_set).eigenvalues_, rtol=1e-3)
