"""The shared per-grain CSV writer."""

from __future__ import annotations

import csv

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from grainshape import OutputError, ParameterError
from grainshape.export import write_properties_csv


def _read(path):
    with open(path, newline="", encoding="utf-8") as handle:
        return list(csv.reader(handle))


def test_columns_in_order_with_expanded_2d_columns(tmp_path):
    table = {"volume": np.array([1.5, 2.0]), "extents": np.array([[3.0, 2, 1], [6, 5, 4]]),
             "count": np.array([3, 4]), "star": np.array([True, False]),
             "method": np.array(["hull", "none"])}
    rows = _read(write_properties_csv(table, ["a", "b, with comma"], tmp_path / "t.csv"))
    assert rows[0] == ["name", "volume", "extents_0", "extents_1", "extents_2", "count", "star",
                       "method"]
    assert rows[1] == ["a", "1.5", "3.0", "2.0", "1.0", "3", "True", "hull"]
    assert rows[2][0] == "b, with comma"
    rows = _read(write_properties_csv(table, ["a", "b"], tmp_path / "u.csv",
                                      columns=["method", "volume"], name_header="grain"))
    assert rows[0] == ["grain", "method", "volume"]


@settings(max_examples=30, deadline=None)
@given(values=st.lists(st.floats(allow_nan=True, allow_infinity=True), min_size=1, max_size=20))
def test_floats_read_back_bit_identical(tmp_path_factory, values):
    x = np.array(values, dtype=np.float64)
    path = write_properties_csv({"x": x}, [f"g{i}" for i in range(len(x))],
                                tmp_path_factory.mktemp("csv") / "x.csv")
    back = np.array([float(r[1]) for r in _read(path)[1:]])
    np.testing.assert_array_equal(back, x)


def test_bad_tables(tmp_path):
    with pytest.raises(ParameterError, match=r"`table\['v'\]` must have shape \(2,\) or \(2, k\).*got shape \(3,\)"):
        write_properties_csv({"v": np.zeros(3)}, ["a", "b"], tmp_path / "t.csv")
    with pytest.raises(ParameterError, match=r"`columns` \['w'\] are not in `table`"):
        write_properties_csv({"v": np.zeros(2)}, ["a", "b"], tmp_path / "t.csv", columns=["w"])
    with pytest.raises(ParameterError, match="must hold numbers, booleans or strings, got dtype object"):
        write_properties_csv({"v": np.array([None, 1])}, ["a", "b"], tmp_path / "t.csv")
    with pytest.raises(ParameterError, match="`names` must be a sequence of strings, got one string"):
        write_properties_csv({"v": np.zeros(2)}, "ab", tmp_path / "t.csv")
    with pytest.raises(OutputError, match="does not exist"):
        write_properties_csv({"v": np.zeros(2)}, ["a", "b"], tmp_path / "no" / "t.csv")
    assert list(tmp_path.iterdir()) == []
