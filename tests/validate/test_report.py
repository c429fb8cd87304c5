import csv
import json

import numpy as np
import pytest

from grainshape.errors import ParameterError
from grainshape.generate import GrainGenerator
from grainshape.geometry import radial_properties
from grainshape.validate import ValidationReport, ks_table, validation_study

SIZES = (150, 400)
VARIANTS = (("gaussian", "exact"), ("independent", "kde"), ("normal", "exact"))


@pytest.fixture(scope="module")
def report(synthetic_dataset, synthetic_model):
    return validation_study(synthetic_dataset, synthetic_model, sizes=SIZES, variants=VARIANTS,
                            variant_sizes=(100, 250), heldout_size=200, rng=5)


def test_structure(report, synthetic_dataset):
    assert isinstance(report, ValidationReport)
    assert report.sizes == SIZES and report.default_variant == "gaussian/exact"
    for size in SIZES:
        assert [r.n_other for r in report.radial[size]] == [size] * 7
        assert report.radial[size].rows[0].n_real == 45
        assert report.exact[size].descriptors == ("area", "volume", "sphericity")
        assert 0 <= report.rejection_rates[size] < 1
    h = report.heldout
    assert (h.n_train, h.n_test, h.n_generated) == (30, 15, 200)
    assert len(set(h.test_names)) == 15 and set(h.test_names) <= set(synthetic_dataset.names)
    assert h.train_vs_test.rows[0].n_real == 30 and h.train_vs_test.rows[0].n_other == 15
    assert [v.name for v in report.variants] == ["gaussian/exact", "independent/kde", "normal"]
    assert report.best == min(report.variants, key=lambda v: v.mean_statistic).name
    assert report.coefficient_dependence.tau_real.shape == (8, 8)
    assert report.descriptor_dependence.names[:2] == ("volume", "area")


def test_generated_sets_match_real_grains(report):
    # The method on grains it was fitted on: no descriptor rejected at the 1 % level.
    for size in SIZES:
        assert report.radial[size].min_pvalue > 0.01
    assert report.heldout.vs_train.min_pvalue > 0.01
    # Uncorrelated coefficients: Kendall taus stay small in both sets.
    assert report.coefficient_dependence.max_abs_diff < 0.5


def test_every_set_can_be_regenerated_from_its_seed(report, synthetic_dataset, synthetic_model):
    gen = GrainGenerator().fit(synthetic_model)
    size = SIZES[0]
    g = gen.sample(size, report.seeds[size])
    real = radial_properties(synthetic_dataset.radii, synthetic_dataset.directions).table()
    again = ks_table(real, radial_properties(g.radii, synthetic_dataset.directions).table())
    assert [r.statistic for r in again] == [r.statistic for r in report.radial[size]]
    assert g.rejection_rate == report.rejection_rates[size]


def test_exact_tables_use_the_dataset_properties(report):
    # The synthetic "exact" properties are those of the radial meshes: the two tables agree.
    for size in SIZES:
        for row in report.exact[size]:
            assert row.statistic == report.radial[size].statistic(row.descriptor)


def test_same_seed_same_report(synthetic_dataset, synthetic_model):
    kwargs = dict(sizes=(60,), variants=(("independent", "exact"),), variant_sizes=(50,),
                  heldout_size=50, rng=11)
    a = validation_study(synthetic_dataset, synthetic_model, **kwargs)
    b = validation_study(synthetic_dataset, synthetic_model, **kwargs)
    assert a.to_dict() == b.to_dict()
    c = validation_study(synthetic_dataset, synthetic_model, **dict(kwargs, rng=12))
    assert c.to_dict() != a.to_dict()


def test_json_and_csv(report, tmp_path):
    data = json.loads(report.to_json(tmp_path / "report.json").read_text())
    assert data["best"] == report.best and data["sizes"] == list(SIZES)
    assert data["radial"]["150"]["rows"][0]["descriptor"] == "area"
    with open(report.to_csv(tmp_path / "report.csv"), newline="") as fh:
        rows = list(csv.DictReader(fh))
    assert len(rows) == len(report.summary_rows())
    checks = {r["check"] for r in rows}
    assert {"generated vs real radial", "generated vs real exact mesh", "dependence",
            "variant (best)", "held-out: generated vs test"} <= checks
    best = [r for r in rows if r["check"] == "variant (best)"]
    assert len(best) == 1 and best[0]["set"] == report.best
    assert sorted(p.name for p in tmp_path.iterdir()) == ["report.csv", "report.json"]


def test_bad_parameters(synthetic_dataset, synthetic_model):
    with pytest.raises(ParameterError, match=r"`sizes\[1\]` must be an integer >= 2, got 0"):
        validation_study(synthetic_dataset, synthetic_model, sizes=(100, 0))
    with pytest.raises(ParameterError, match=r"`sizes` must hold at least one size"):
        validation_study(synthetic_dataset, synthetic_model, sizes=())
    with pytest.raises(ParameterError, match=r"`variants` must be \(copula, marginal\) pairs"):
        validation_study(synthetic_dataset, synthetic_model, sizes=(10,), variants=("gaussian",))
    with pytest.raises(ParameterError, match=r"`heldout_fraction` must be in \(0, 1\), got 1.5"):
        validation_study(synthetic_dataset, synthetic_model, sizes=(10,), heldout_fraction=1.5)
    with pytest.raises(ParameterError, match="`dataset` must be a RadialDataset, got dict"):
        validation_study({}, synthetic_model, sizes=(10,))
    with pytest.raises(ParameterError, match="`model` was not fitted on `dataset`"):
        from types import SimpleNamespace
        half = SimpleNamespace(radii=synthetic_dataset.radii[:20],
                               directions=synthetic_dataset.directions)
        validation_study(half, synthetic_model, sizes=(10,))


def test_sets_do_not_depend_on_the_other_sizes(report, synthetic_dataset, synthetic_model):
    alone = validation_study(synthetic_dataset, synthetic_model, sizes=(SIZES[1],),
                             variants=VARIANTS[:1], variant_sizes=(100,), heldout_size=200, rng=5)
    assert alone.seeds[SIZES[1]] == report.seeds[SIZES[1]]
    assert alone.radial[SIZES[1]] == report.radial[SIZES[1]]
    assert alone.heldout.test_names == report.heldout.test_names
    assert alone.heldout.vs_test == report.heldout.vs_test


def test_variants_with_generator_options(synthetic_dataset, synthetic_model):
    variants = (("gaussian", "exact"),
                ("gaussian", "exact", {"normalize": "mean_radius", "transform": "log", "energy": 0.99}),
                ("gaussian", "exact", {"n_modes": 3}))
    rep = validation_study(synthetic_dataset, synthetic_model, sizes=(100,), variants=variants,
                           variant_sizes=(120,), heldout_size=None, spread_seeds=3, rng=1)
    names = [v.name for v in rep.variants]
    assert names == ["gaussian/exact", "gaussian/exact [mean_radius, log, energy=0.99]",
                     "gaussian/exact [n_modes=3]"]
    opt = rep.variants[1]
    gen = GrainGenerator(normalize="mean_radius", transform="log", energy=0.99).fit(synthetic_model)
    assert opt.options == variants[1][2] and opt.n_modes == gen.n_modes_
    assert rep.variants[2].n_modes == 3
    # Replicates: the default and the best variant have spread_seeds scores, the others one.
    for v in rep.variants:
        expected = 3 if v.name in (rep.best, rep.default_variant) else 1
        assert len(v.seed_statistics) == expected
        assert v.seed_statistics[0] == v.mean_statistic
    best = next(v for v in rep.variants if v.name == rep.best)
    assert rep.best_spread == best.spread > 0
    assert rep.best in rep.ties
    for v in rep.variants:
        assert (v.name in rep.ties) == (v.mean_statistic <= best.mean_statistic + 2 * rep.best_spread)
    d = rep.to_dict()
    assert d["ties"] == list(rep.ties) and d["variants"][1]["options"]["transform"] == "log"
    # The same variant set is reproduced alone from its seed (the name is the seed key).
    alone = validation_study(synthetic_dataset, synthetic_model, sizes=(100,),
                             variants=variants[1:2], variant_sizes=(120,), heldout_size=None,
                             spread_seeds=1, rng=1)
    assert alone.variants[0].tables == opt.tables
    assert alone.ties == (alone.best,) and alone.best_spread != alone.best_spread  # NaN


def test_default_generator_options(synthetic_dataset, synthetic_model):
    opts = {"normalize": "mean_radius", "transform": "log"}
    rep = validation_study(synthetic_dataset, synthetic_model, sizes=(150,), variants=VARIANTS[:1],
                           variant_sizes=(100,), heldout_size=150, generator_options=opts,
                           spread_seeds=1, rng=2)
    assert rep.default_variant == "gaussian/exact [mean_radius, log]"
    assert rep.settings["generator_options"] == opts
    gen = GrainGenerator(**opts).fit(synthetic_model)
    again = ks_table(radial_properties(synthetic_dataset.radii, synthetic_dataset.directions).table(),
                     radial_properties(gen.sample(150, rep.seeds[150]).radii,
                                       synthetic_dataset.directions).table(),
                     label=rep.radial[150].label)
    assert again == rep.radial[150]


def test_bad_variant_options(synthetic_dataset, synthetic_model):
    with pytest.raises(ParameterError, match=r"`variants` options must be among .*got \['copula'\]"):
        validation_study(synthetic_dataset, synthetic_model, sizes=(10,),
                         variants=(("gaussian", "exact", {"copula": "normal"}),))
    with pytest.raises(ParameterError, match=r"`variants` must be \(copula, marginal\) pairs or"):
        validation_study(synthetic_dataset, synthetic_model, sizes=(10,),
                         variants=(("gaussian", "exact", "log"),))
    with pytest.raises(ParameterError, match=r"`variants` must hold at least one variant"):
        validation_study(synthetic_dataset, synthetic_model, sizes=(10,), variants=())
    with pytest.raises(ParameterError, match="`spread_seeds` must be an integer >= 1, got 0"):
        validation_study(synthetic_dataset, synthetic_model, sizes=(10,), spread_seeds=0)
    with pytest.raises(ParameterError, match=r"`normalize` must be one of .*got 'volume'"):
        validation_study(synthetic_dataset, synthetic_model, sizes=(10,), heldout_size=None,
                         variants=VARIANTS[:1], generator_options={"normalize": "volume"})


def test_every_default_variant_builds_a_generator(synthetic_model):
    from grainshape.generate import RECOMMENDED_OPTIONS
    from grainshape.validate import DEFAULT_VARIANTS, variant_name

    names = set()
    for variant in DEFAULT_VARIANTS:
        opts = dict(variant[2]) if len(variant) == 3 else {}
        if "energy" not in opts:
            opts["n_modes"] = 8  # small copulas: fast
        gen = GrainGenerator(copula=variant[0], marginal=variant[1], **opts).fit(synthetic_model)
        assert len(gen.sample(5, 0)) == 5
        names.add(variant_name(*variant))
    assert len(names) == len(DEFAULT_VARIANTS)  # names are the seed keys: they must differ
    assert ("gaussian", "exact", RECOMMENDED_OPTIONS) in DEFAULT_VARIANTS
    assert variant_name("gaussian", "exact", RECOMMENDED_OPTIONS) == \
        "gaussian/exact [mean_radius, log, energy=0.975]"


def test_angularity_on_request(synthetic_dataset, synthetic_model):
    """angularity=N: the eighth descriptor of the size sets and the held-out check, on the first
    N grains of each set, against the originals' values in dataset.properties; the variants are
    scored without it. The held-out check has its table against the originals too, first."""
    from types import SimpleNamespace


    ds = synthetic_dataset
    ang = radial_properties(ds.radii, ds.directions, descriptors=("angularity",)).angularity
    data = SimpleNamespace(**{**vars(ds), "properties": {**ds.properties, "angularity": ang}})
    rep = validation_study(data, synthetic_model, sizes=(60,), variants=(("gaussian", "exact"),),
                           variant_sizes=(40,), spread_seeds=1, heldout_size=50,
                           angularity=15, rng=3)
    row = rep.exact[60].row("angularity")
    assert row.n_other == 15 and row.n_real == 45
    # the real grains' own radial meshes are the "originals" here: the same reference values
    assert rep.radial[60].row("angularity").statistic == pytest.approx(row.statistic)
    assert rep.radial[60].descriptors[-1] == "angularity"
    assert "angularity" not in rep.variants[0].tables[40].descriptors
    h = rep.heldout
    assert h.vs_test_exact is not None and h.vs_test_exact.row("angularity").n_other == 15
    assert h.vs_test_exact.descriptors == ("area", "volume", "sphericity", "angularity")
    titles = [t[0] for t in rep.summary_tables()]
    named, first_title = titles[0].split("\n")        # the generator, with every option, first
    assert named == f"Generator of the sets: {rep.settings['generator']}"
    assert "copula=gaussian, marginal=exact, modes=" in named and "calibrate=none" in named
    assert first_title.startswith("KS p-values, generated vs real grains (original meshes, exact)")
    assert titles[0].endswith("angularity on the first 15 grains of each set")
    first, second = (i for i, t in enumerate(titles) if t.startswith("Held-out"))
    assert "(original meshes, exact)" in titles[first] and "(radial meshes)" in titles[second]
    # the oracle beside every held-out test: a perfect copy of the training grains
    headers, rows = rep.summary_tables()[first][1:]
    assert headers[3:5] == ("oracle statistic", "oracle pvalue")
    oracle = h.oracle_vs_test_exact
    assert oracle.row("area").n_other == 50 and oracle.row("area").n_real == h.n_test
    assert [r[4] for r in rows] == [oracle.pvalue(d) for d in h.vs_test_exact.descriptors]
    assert rep.summary_tables()[0][1][-1] == "p angularity"
    with pytest.raises(ParameterError, match="no angularity of the original meshes"):
        validation_study(ds, synthetic_model, sizes=(30,), variants=(("gaussian", "exact"),),
                         variant_sizes=(30,), spread_seeds=1, heldout_size=None, angularity=5)


@pytest.mark.parametrize("calibrate", [("sphericity",), "sphericity"])
def test_calibrated_generator_uses_the_original_descriptors(synthetic_dataset, synthetic_model,
                                                            calibrate):
    # originals 0.02 more spherical than their radial meshes: the calibrated study's grains follow
    # the originals' (dataset.properties), for the full set and for the held-out model alike
    from types import SimpleNamespace

    props = dict(synthetic_dataset.properties)
    props["sphericity"] = np.asarray(props["sphericity"]) + 0.02
    shifted = SimpleNamespace(**{**vars(synthetic_dataset), "properties": props})
    kw = dict(sizes=(300,), variants=VARIANTS[:1], variant_sizes=(100,), heldout_size=300,
              spread_seeds=1, rng=2)
    plain = validation_study(shifted, synthetic_model, **kw)
    cal = validation_study(shifted, synthetic_model,
                           generator_options={"calibrate": calibrate}, **kw)
    for a, b in ((plain.radial[300], cal.radial[300]),
                 (plain.heldout.vs_test, cal.heldout.vs_test)):
        assert b.row("sphericity").other_median > a.row("sphericity").other_median + 0.005
