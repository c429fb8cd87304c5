import csv

import numpy as np
import pytest
from scipy import stats

from grainshape.errors import GrainReadError, ParameterError
from grainshape.validate import (
    KSTable,
    compare_sets,
    default_descriptors,
    descriptor_dependence,
    kendall_comparison,
    ks_table,
    read_property_csv,
)

#: The registry's KS descriptors, in the order of the paper's tables (pinned: validation.csv rows).
DEFAULT_DESCRIPTORS = ("area", "volume", "mean_radius", "sphericity", "elongation", "flatness",
                       "convexity")


def test_default_descriptors_pinned():
    assert default_descriptors() == DEFAULT_DESCRIPTORS


def _tables(seed=0, n=80, m=300, shift=0.0):
    rng = np.random.default_rng(seed)
    real = {k: rng.normal(size=n) for k in DEFAULT_DESCRIPTORS}
    other = {k: rng.normal(loc=shift, size=m) for k in DEFAULT_DESCRIPTORS}
    return real, other


def test_ks_table_matches_scipy():
    real, other = _tables()
    table = ks_table(real, other, label="test")
    assert isinstance(table, KSTable) and table.descriptors == DEFAULT_DESCRIPTORS
    for row in table:
        ref = stats.ks_2samp(real[row.descriptor], other[row.descriptor])
        # the statistic bit for bit; the exact p-value by another recursion (grainshape._kstest)
        assert row.statistic == ref.statistic
        assert row.pvalue == pytest.approx(ref.pvalue, rel=1e-12)
        assert (row.n_real, row.n_other) == (80, 300)
        assert row.real_median == np.median(real[row.descriptor])
    assert table.mean_statistic == pytest.approx(np.mean([r.statistic for r in table]))
    assert table.min_pvalue == min(r.pvalue for r in table)
    assert table.to_dict()["label"] == "test"


def test_ks_table_sees_identity_and_difference():
    real, _ = _tables()
    same = ks_table(real, real)
    assert all(r.statistic == 0.0 and r.pvalue == 1.0 for r in same)
    _, shifted = _tables(shift=1.0)
    assert ks_table(real, shifted).min_pvalue < 1e-6
    assert ks_table(real, shifted, descriptors="volume").descriptors == ("volume",)


def test_non_finite_values_are_dropped_and_counted():
    real, other = _tables()
    real = dict(real, volume=np.r_[real["volume"], np.nan, np.inf])
    row = ks_table(real, other, descriptors=["volume"]).row("volume")
    assert row.n_real == 80
    assert row.statistic == stats.ks_2samp(real["volume"][:80], other["volume"]).statistic


def test_ks_table_errors():
    real, other = _tables()
    with pytest.raises(ParameterError, match="`other` has no descriptor 'roundness'"):
        ks_table(dict(real, roundness=np.ones(5)), other, descriptors=["volume", "roundness"])
    with pytest.raises(ParameterError, match="`real` has no descriptor 'roundness'"):
        ks_table(real, other, descriptors=["roundness"])
    with pytest.raises(ParameterError, match=r"`real\['volume'\]` needs at least 2 finite values, got 1"):
        ks_table(dict(real, volume=[1.0, np.nan]), other, descriptors=["volume"])
    with pytest.raises(ParameterError, match=r"`other\['area'\]` must be a 1-D array, got shape \(3, 2\)"):
        ks_table(real, dict(other, area=np.zeros((3, 2))), descriptors=["area"])
    with pytest.raises(ParameterError, match="at least one descriptor"):
        ks_table(real, other, descriptors=())
    with pytest.raises(ParameterError, match="`descriptor` must be one of"):
        ks_table(real, other).row("roundness")


def _write_csv(path, table, names=True):
    keys = list(table)
    n = len(table[keys[0]])
    with open(path, "w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow((["name"] if names else []) + keys)
        for i in range(n):
            w.writerow(([f"grain_{i:05d}"] if names else []) + [repr(float(table[k][i])) for k in keys])


def test_compare_sets_with_csv_files(tmp_path):
    real, other = _tables()
    other = {k: v for k, v in other.items() if k != "convexity"}
    other["extra"] = np.ones(300)
    _write_csv(tmp_path / "real.csv", real)
    _write_csv(tmp_path / "other.csv", other)
    loaded = read_property_csv(tmp_path / "real.csv")
    assert "name" not in loaded
    np.testing.assert_array_equal(loaded["volume"], real["volume"])
    table = compare_sets(tmp_path / "real.csv", str(tmp_path / "other.csv"))
    assert table.descriptors == tuple(d for d in DEFAULT_DESCRIPTORS if d != "convexity")
    np.testing.assert_array_equal([r.statistic for r in table],
                                  [r.statistic for r in compare_sets(real, other)])
    with pytest.raises(ParameterError, match="no descriptor of .* in common"):
        compare_sets({"a": np.ones(3)}, {"b": np.ones(3)})


def test_csv_read_errors(tmp_path):
    with pytest.raises(GrainReadError, match="missing.csv: no such file"):
        read_property_csv(tmp_path / "missing.csv")
    (tmp_path / "empty.csv").write_text("")
    with pytest.raises(GrainReadError, match="empty.csv: is empty"):
        read_property_csv(tmp_path / "empty.csv")
    (tmp_path / "names.csv").write_text("name,path\na,b\n")
    with pytest.raises(GrainReadError, match="names.csv: has no numeric column"):
        read_property_csv(tmp_path / "names.csv")


def test_ks_table_csv_is_atomic_and_readable(tmp_path):
    real, other = _tables()
    path = ks_table(real, other, label="x").to_csv(tmp_path / "ks.csv")
    back = read_property_csv(path)
    np.testing.assert_allclose(back["statistic"], [r.statistic for r in ks_table(real, other)])
    assert sorted(p.name for p in tmp_path.iterdir()) == ["ks.csv"]


def test_kendall_comparison():
    rng = np.random.default_rng(1)
    z = rng.normal(size=(300, 4))
    dependent = np.column_stack([z[:, 0], z[:, 0] + 0.5 * z[:, 1], z[:, 2], -z[:, 2] ** 3])
    same = kendall_comparison(dependent, dependent, k=4)
    assert same.max_abs_diff == 0.0 and same.mean_abs_diff == 0.0
    assert same.tau_real[0, 1] == pytest.approx(stats.kendalltau(dependent[:, 0], dependent[:, 1]).statistic)
    assert same.tau_real[2, 3] == pytest.approx(-1.0)
    indep = kendall_comparison(dependent, rng.normal(size=(5000, 4)), k=4)
    assert indep.max_abs_diff > 0.9  # tau(a3, a4) = -1 vs ~0
    assert indep.names == ("a1", "a2", "a3", "a4") and indep.n_other == 5000
    small = kendall_comparison(dependent, dependent, k=2)
    assert small.tau_real.shape == (2, 2)
    for bad in (0, 5, 2.0):
        with pytest.raises(ParameterError, match=f"`k` must be an integer between 1 and 4, got {bad!r}"):
            kendall_comparison(dependent, dependent, k=bad)
    with pytest.raises(ParameterError, match="`gen_coeffs` must be finite"):
        kendall_comparison(dependent, np.full((3, 4), np.nan))


def test_descriptor_dependence():
    real, other = _tables()
    real["area"] = real["volume"] ** 3  # tau(volume, area) = 1 in real, ~0 in other
    dep = descriptor_dependence(real, other, descriptors=("volume", "area", "elongation"))
    assert dep.tau_real[0, 1] == pytest.approx(1.0)
    assert dep.max_abs_diff == pytest.approx(abs(1.0 - dep.tau_other[0, 1]))
    assert descriptor_dependence(real, real, descriptors=("volume", "area")).max_abs_diff == 0.0
    with pytest.raises(ParameterError, match="at least 2 descriptors"):
        descriptor_dependence(real, other, descriptors=("volume",))
    with pytest.raises(ParameterError, match="`real` has no descriptor 'roundness'"):
        descriptor_dependence(real, other, descriptors=("volume", "roundness"))
