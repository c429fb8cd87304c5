"""The embedded stones: count, names, closedness, and equality with the original OBJ files."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from grainshape._files import load_archive, save_archive
from grainshape.datasets import citation, license_text, provenance_text, stones, write_stones
from grainshape.errors import ModelFileError
from grainshape.io import check_mesh, load_grain, load_grains

SHARED = Path("/work/shared/data/stones-epfl-132")


def _volume(m):
    a, b, c = (m.vertices[m.faces[:, i]] for i in range(3))
    return np.einsum("ij,ij->i", a, np.cross(b, c)).sum() / 6


def test_132_closed_outward_stones():
    s = stones()
    assert len(s) == 132
    assert [m.name for m in s] == [f"stone_{i:03d}" for i in range(132)]
    assert {m.unit for m in s} == {"cm"}
    assert s[7].source == "grainshape:stones/stone_007"
    for m in s:
        d = np.concatenate([m.faces[:, [0, 1]], m.faces[:, [1, 2]], m.faces[:, [2, 0]]])
        e = np.sort(d, axis=1)
        assert (np.unique(e, axis=0, return_counts=True)[1] == 2).all(), m.name  # closed
        assert len(np.unique(d, axis=0)) == len(d), m.name  # consistently oriented
        assert _volume(m) > 0, m.name
        assert 450 < len(m.vertices) < 520 and 900 < len(m.faces) <= 1000
    # size as documented in PROVENANCE.md: longest extent 9.8 to 34.7 cm
    ext = np.array([np.ptp(m.vertices, axis=0).max() for m in s])
    assert 5 < ext.min() and ext.max() < 50


def test_cached_and_immutable():
    a, b = stones(), stones()
    assert a is not b and all(x is y for x, y in zip(a, b, strict=True))
    a.clear()
    assert len(stones()) == 132
    with pytest.raises(ValueError):
        b[0].vertices[0, 0] = 0.0


@pytest.mark.skipif(not SHARED.is_dir(), reason="the shared copy of the stones is not here")
def test_embedded_copy_equals_the_obj_files():
    res = load_grains(SHARED, unit="cm")
    assert res.failures == [] and len(res.grains) == 132
    for emb, ref in zip(stones(), res.grains, strict=True):
        assert emb.name == ref.name
        np.testing.assert_array_equal(emb.vertices, ref.vertices)  # bit for bit
        np.testing.assert_array_equal(emb.faces, ref.faces)
        assert emb.notes == ref.notes


def test_write_stones_round_trip(tmp_path):
    paths = write_stones(tmp_path / "out")
    assert len(paths) == 132 and paths[0].name == "stone_000.obj"
    assert (tmp_path / "out" / "LICENSE").read_text() == license_text()
    for i in (0, 106, 131):
        back = load_grain(paths[i], unit="cm")
        np.testing.assert_array_equal(back.vertices, stones()[i].vertices)
        np.testing.assert_array_equal(back.faces, stones()[i].faces)


def test_licence_citation_provenance():
    assert license_text().startswith("MIT License")
    assert "qianqing-wanggg" in license_text()
    assert "doi:10.1016/j.engstruct.2025.119695" in citation()
    assert "tools/build_dataset.py" in provenance_text()


def test_build_script_reproduces_the_embedded_file(tmp_path):
    if not SHARED.is_dir():
        pytest.skip("the shared copy of the stones is not here")
    import importlib.util


    root = Path(__file__).resolve().parents[2]
    spec = importlib.util.spec_from_file_location("build_dataset", root / "tools" / "build_dataset.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    out = mod.build(SHARED, tmp_path)
    new, meta_new, _ = load_archive(out, kind="stones-dataset", max_version=2)
    import grainshape.datasets as ds

    with __import__("importlib").resources.as_file(ds._data("stones.npz")) as p:
        old, meta_old, _ = load_archive(p, kind="stones-dataset", max_version=2)
    assert meta_new == meta_old
    for k in old:
        np.testing.assert_array_equal(new[k], old[k])


def test_embedded_meshes_are_stored_checked():
    # check_mesh finds nothing left to repair: the archive holds its output, not the raw records
    for m in stones():
        again = check_mesh(m)
        assert again is m, m.name
    notes = {m.name: m.notes for m in stones()}
    assert any("kept the largest of 2 components" in n for n in notes["stone_106"])
    assert sum(bool(n) for n in notes.values()) > 10  # repairs recorded for many stones


def _embedded_archive():
    import grainshape.datasets as ds

    with __import__("importlib").resources.as_file(ds._data("stones.npz")) as p:
        return load_archive(p, kind="stones-dataset", max_version=2)


def test_loader_verifies_the_checksum(tmp_path):
    import grainshape.datasets as ds

    arrays, meta, version = _embedded_archive()
    assert version == 2
    good = save_archive(tmp_path / "good.npz", kind="stones-dataset", format_version=2,
                        arrays=arrays, meta=meta)
    meshes = ds._read(good)
    assert [m.name for m in meshes] == [m.name for m in stones()]
    np.testing.assert_array_equal(meshes[5].vertices, stones()[5].vertices)

    mantissa = arrays["mantissa"].copy()
    mantissa[1000, 1] += 1  # one coordinate off by one last digit
    bad = save_archive(tmp_path / "bad.npz", kind="stones-dataset", format_version=2,
                       arrays={**arrays, "mantissa": mantissa}, meta=meta)
    with pytest.raises(ModelFileError, match=r"bad\.npz: the decoded meshes do not match the checksum"):
        ds._read(bad)
    renamed = save_archive(tmp_path / "notes.npz", kind="stones-dataset", format_version=2,
                           arrays=arrays, meta={**meta, "notes": [[]] * len(meta["notes"])})
    with pytest.raises(ModelFileError, match="do not match the checksum"):
        ds._read(renamed)


def test_loader_rejects_old_or_incomplete_archives(tmp_path):
    import grainshape.datasets as ds

    arrays, meta, _ = _embedded_archive()
    old = save_archive(tmp_path / "v1.npz", kind="stones-dataset", format_version=1,
                       arrays=arrays, meta=meta)
    with pytest.raises(ModelFileError, match=r"v1\.npz: has format version 1, whose meshes are not checked"):
        ds._read(old)
    partial = {k: v for k, v in arrays.items() if k != "faces"}
    meta_partial = {k: v for k, v in meta.items() if k != "sha256_of_checked_meshes"}
    part = save_archive(tmp_path / "part.npz", kind="stones-dataset", format_version=2,
                        arrays=partial, meta=meta_partial)
    with pytest.raises(ModelFileError, match="lacks faces, sha256_of_checked_meshes"):
        ds._read(part)
    with pytest.raises(ModelFileError, match="no such file"):
        ds._read(tmp_path / "absent.npz")


@settings(max_examples=200, deadline=None)
@given(st.integers(-(2**31) + 1, 2**31 - 1), st.integers(0, 9))
def test_decode_is_the_correctly_rounded_decimal(mantissa, decimals):
    import grainshape.datasets as ds

    text = str(abs(mantissa)).rjust(decimals + 1, "0")
    text = ("-" if mantissa < 0 else "") + (text[:-decimals] + "." + text[-decimals:] if decimals else text)
    got = ds._decode(np.array([[mantissa] * 3]), np.array([[decimals] * 3], np.int8))
    assert got[0, 0] == float(text)  # Python's parser is correctly rounded


def test_loader_rejects_bad_decimals(tmp_path):
    import grainshape.datasets as ds

    arrays, meta, _ = _embedded_archive()
    dec = arrays["decimals"].copy()
    dec[3, 0] = 40
    bad = save_archive(tmp_path / "dec.npz", kind="stones-dataset", format_version=2,
                       arrays={**arrays, "decimals": dec}, meta=meta)
    with pytest.raises(ModelFileError, match=r"dec\.npz: has numbers of decimals outside 0\.\.22"):
        ds._read(bad)
