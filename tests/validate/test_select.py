"""--preset auto: generator options chosen by held-out validation against the originals."""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np
import pytest

from grainshape import ParameterError
from grainshape.geometry import radial_properties
from grainshape.pod import ShapeModel
from grainshape.validate import AUTO_CANDIDATES, select_generator

CANDIDATES = ({}, {"n_modes": 3})


def _with_reference(ds, radii):
    t = radial_properties(radii, ds.directions).table()
    props = {k: t[k] for k in ("sphericity", "convexity")}   # what the relief changes
    return SimpleNamespace(**{**vars(ds), "properties": props})


@pytest.fixture(scope="module")
def rough_dataset():
    """60 ellipsoids with a rough relief (random plane waves on the sphere, 12 % amplitude):
    truncating their POD to 3 modes visibly smooths them (sphericity up)."""
    from grainshape.sphere import fibonacci

    rng = np.random.default_rng(5)
    ds = fibonacci(300)
    d = ds.directions
    axes = np.exp(rng.normal(np.log([2.0, 1.4, 1.0]), 0.1, size=(60, 3)))
    radii = 1.0 / np.sqrt(((d[None] / axes[:, None]) ** 2).sum(axis=2))
    waves = rng.normal(size=(60, 25, 3)) * 5.0
    phase = rng.uniform(0, 2 * np.pi, size=(60, 25, 1))
    radii *= 1.0 + 0.12 * np.cos(waves @ d.T + phase).mean(axis=1) * 2.0
    return SimpleNamespace(radii=radii, directions=ds, names=tuple(f"r{i}" for i in range(60)),
                           unit="cm", properties={}, provenance={})


def test_picks_what_matches_the_originals_both_ways(rough_dataset):
    """Originals as rough as the training radii: all modes win; originals smooth (the grains
    seen through 2 modes): the truncated generator wins. The choice follows the data."""
    ds = rough_dataset
    rough = select_generator(_with_reference(ds, ds.radii), candidates=CANDIDATES,
                             n_generated=150, rng=1)
    model = ShapeModel().fit(ds)
    smooth_radii = model.reconstruct(model.coefficients_[:, :3], k=3)
    smooth = select_generator(_with_reference(ds, smooth_radii), candidates=CANDIDATES,
                              n_generated=150, rng=1)
    assert rough.options == {} and rough.name == "paper"
    assert smooth.options == {"n_modes": 3}
    for sel in (rough, smooth):
        best = min(sel.rows, key=lambda r: r["score"])
        assert best["options"] == sel.options
        assert sel.reason.startswith(f"picked '{sel.name}'")
        assert "held-out" in sel.reason and f"{best['score']:.3f}" in sel.reason


def test_reproducible_and_reports_every_candidate(synthetic_dataset):
    ds = _with_reference(synthetic_dataset, synthetic_dataset.radii)
    a = select_generator(ds, candidates=AUTO_CANDIDATES[:3], n_generated=60, rng=3)
    b = select_generator(ds, candidates=AUTO_CANDIDATES[:3], n_generated=60, rng=3)
    assert a.to_dict() == b.to_dict()
    assert [r["options"] for r in a.rows] == [dict(c) for c in AUTO_CANDIDATES[:3]]
    assert all(len(r["fold_scores"]) == 3 and 0 < r["score"] <= 1 for r in a.rows)
    assert AUTO_CANDIDATES[0] == {}    # the published method is always a candidate


def test_errors(synthetic_dataset):
    ds = synthetic_dataset
    with pytest.raises(ParameterError, match="folds"):
        select_generator(ds, folds=1)
    with pytest.raises(ParameterError, match="at least 60 grains"):
        select_generator(ds, folds=20)
    bare = SimpleNamespace(**{**vars(ds), "properties": {}})
    with pytest.raises(ParameterError, match="descriptors are missing"):
        select_generator(bare)
    with pytest.raises(ParameterError, match="candidates"):
        select_generator(ds, candidates=())


def test_oracle_is_the_yardstick_and_repeats_add_splits(rough_dataset):
    """The oracle (training originals resampled) scores about as well as the candidate that
    generates like the originals, and far better than the one that does not; ``repeats`` adds
    new splits, and the splits (hence the oracle) do not depend on the candidates."""
    ds = rough_dataset
    model = ShapeModel().fit(ds)
    smooth = _with_reference(ds, model.reconstruct(model.coefficients_[:, :3], k=3))
    one = select_generator(smooth, candidates=CANDIDATES, n_generated=150, rng=1)
    two = select_generator(smooth, candidates=CANDIDATES, n_generated=150, repeats=2, rng=1)
    for sel, parts in ((one, 3), (two, 6)):
        assert len(sel.oracle["fold_scores"]) == parts
        assert sel.oracle["score"] == pytest.approx(np.mean(sel.oracle["fold_scores"]))
        good = next(r for r in sel.rows if r["options"] == {"n_modes": 3})
        bad = next(r for r in sel.rows if r["options"] == {})
        assert sel.oracle["score"] < good["score"] + 0.05 < bad["score"]
        assert f"scores {sel.oracle['score']:.3f}" in sel.reason
    assert "2 x 3 held-out folds" in two.reason
    alone = select_generator(smooth, candidates=CANDIDATES[1:], n_generated=150, repeats=2, rng=1)
    assert alone.oracle == two.oracle
    assert alone.rows[0]["fold_scores"] != two.rows[1]["fold_scores"]   # its own seeds
    assert one.to_dict()["oracle"] == one.oracle
    with pytest.raises(ParameterError, match="repeats"):
        select_generator(smooth, candidates=CANDIDATES, repeats=0)
