"""Bad exports and bad engine output for `settle_lmgc90`: a project error naming the file and
the problem, and no result file written. No DEM engine runs here: the LMGC90 child process is
faked (the real run is tests/specimen/test_lmgc90_settling.py)."""

from __future__ import annotations

import json
import subprocess

import numpy as np
import pytest

import grainshape.export._lmgc90_settle as settle
from grainshape.errors import DEMRunError, GrainReadError, ParameterError
from grainshape.export import settle_lmgc90, write_lmgc90

# --------------------------------------------------------------------------------------------
# LMGC90


@pytest.fixture
def lmgc90_export(stones5, tmp_path):
    """A real `write_lmgc90` export of two stones; returns its folder."""
    folder = tmp_path / "export"
    write_lmgc90(stones5[:2], folder, max_vertices=12)
    return folder


@pytest.fixture
def no_engine(monkeypatch):
    """LMGC90 must not start: any run is a test failure."""
    def started(*args, **kwargs):
        raise AssertionError("LMGC90 was started")

    monkeypatch.setattr(settle, "_run", started)
    monkeypatch.setattr(settle, "_run_child", started)


def _grain_file(folder):
    return folder / json.loads((folder / "index.json").read_text())["grains"][1]["file"]


def test_a_folder_that_is_no_lmgc90_export(tmp_path, no_engine):
    with pytest.raises(GrainReadError, match="holds no LMGC90 export") as err:
        settle_lmgc90(tmp_path, density=2700.0)
    assert err.value.path == str(tmp_path)
    index = tmp_path / "index.json"
    for text, message in [("{not json", "cannot be read as the JSON index"),
                          ("[1, 2]", "is not a grainshape LMGC90 index: 'list'"),
                          ('{"format": "other"}', "is not a grainshape LMGC90 index: 'other'"),
                          ('{"format": "grainshape-lmgc90", "grains": []}', "lists no grains"),
                          ('{"format": "grainshape-lmgc90", "grains": [{"name": "a"}]}',
                           "grain entry 0 has no 'name' and 'file'")]:
        index.write_text(text)
        with pytest.raises(GrainReadError, match=message) as err:
            settle_lmgc90(tmp_path, density=2700.0)
        assert err.value.path == str(index)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["index.json"]


def _truncate(path):
    path.write_bytes(path.read_bytes()[:200])


def _nan_vertex(path):
    with np.load(path) as data:
        v, f = data["vertices"].copy(), data["faces"]
    v[3, 1] = np.nan
    np.savez(path, vertices=v, faces=f)


def _two_columns(path):
    with np.load(path) as data:
        v, f = data["vertices"][:, :2].copy(), data["faces"]
    np.savez(path, vertices=v, faces=f)


def _face_out_of_range(path):
    with np.load(path) as data:
        v, f = data["vertices"], data["faces"].copy()
    f[0, 0] = len(v) + 5
    np.savez(path, vertices=v, faces=f)


def _no_faces(path):
    with np.load(path) as data:
        v = data["vertices"]
    np.savez(path, vertices=v)


def _pickled(path):
    np.savez(path, vertices=np.array([{"a": 1}], dtype=object), faces=np.zeros((4, 3)))


@pytest.mark.parametrize(("damage", "message"), [
    (lambda p: p.unlink(), r"missing \(grain"),
    (_truncate, "cannot be read as a grain"),
    (_nan_vertex, "'vertices' hold 1 NaN and 0 infinite values"),
    (_two_columns, r"'vertices' must be 4 or more rows of x y z, got shape \(\d+, 2\)"),
    (_face_out_of_range, "'faces' must be 4 or more triangles of indices of its"),
    (_no_faces, "cannot be read as a grain"),
    (_pickled, "cannot be read as a grain"),
])
def test_a_damaged_grain_file_is_refused_before_lmgc90_starts(lmgc90_export, no_engine, damage,
                                                              message):
    grain = _grain_file(lmgc90_export)
    damage(grain)
    for mode in (True, False):
        with pytest.raises(GrainReadError, match=message) as err:
            settle_lmgc90(lmgc90_export, density=2700.0, in_subprocess=mode)
        assert err.value.path == str(grain)
    assert not (lmgc90_export / settle.LMGC90_SETTLE_RESULT).exists()


@pytest.mark.parametrize(("option", "value", "message"), [
    ("density", 0.0, "`density` must be a finite number > 0, got 0.0"),
    ("density", -2700.0, "`density` must be a finite number > 0"),
    ("density", float("nan"), "`density` must be a finite number > 0, got nan"),
    ("dt", -1e-4, "`dt` must be a finite number > 0 or None"),
    ("n_steps", 0, "`n_steps` must be an integer >= 1 or None, got 0"),
    ("friction", -0.1, "`friction` must be a finite number >= 0"),
    ("theta", 0.2, r"`theta` must be a number in \[0.5, 1\], got 0.2"),
    ("record_every", 0, "`record_every` must be an integer >= 1"),
    ("timeout", -5.0, "`timeout` must be a finite number > 0"),
])
def test_impossible_settings_are_refused(lmgc90_export, no_engine, option, value, message):
    kwargs = {"density": 2700.0, option: value}
    with pytest.raises(ParameterError, match=message):
        settle_lmgc90(lmgc90_export, **kwargs)
    assert not (lmgc90_export / settle.LMGC90_SETTLE_RESULT).exists()


def test_releases_that_cannot_run_it_are_refused(lmgc90_export, monkeypatch):
    # releases whose detection misses moving contacts are refused with the reason
    monkeypatch.setattr(settle, "compas_lmgc90_version", lambda: "0.1.11")
    with pytest.raises(DEMRunError, match="STO") as err:
        settle_lmgc90(lmgc90_export, density=2700.0, in_subprocess=False)
    assert err.value.path == str(lmgc90_export / "index.json")
    monkeypatch.setattr(settle, "compas_lmgc90_version", lambda: None)
    with pytest.raises(ImportError, match="no-deps"):
        settle_lmgc90(lmgc90_export, density=2700.0, in_subprocess=False)
    assert not (lmgc90_export / settle.LMGC90_SETTLE_RESULT).exists()


def _result(n=2, **changes):
    """A minimal end state in the layout `_run` returns."""
    out = {"positions": [[0.0, 0.0, 0.01 * i] for i in range(n)],
           "initial_positions": [[0.0, 0.0, 0.1 * i] for i in range(n)],
           "vertices_final": [[[0.0, 0.0, 0.0], [1.0, 0.0, 0.0]] for _ in range(n)],
           "box_lower": [0.0, 0.0, 0.0], "box_upper": [1.0, 1.0, 1.0],
           "grain_contacts": [[0, 1]], "kinetic_energy_final": 1e-9, "min_gap": float("nan"),
           "error": None}
    out.update(changes)
    return out


def _fake_child(monkeypatch, *, returncode=0, reply=None, stderr="", raises=None, run=None):
    """`subprocess.run` of the LMGC90 child replaced: it writes ``reply`` (text) into the
    reply file, or runs the real `_child` protocol around a fake ``run`` (`_run`)."""
    calls = []

    def fake(cmd, **kwargs):
        calls.append(cmd)
        if raises is not None:
            raise raises
        request = json.loads(cmd[-1])
        code = returncode
        if run is not None:
            monkeypatch.setattr(settle, "_run", run)
            try:
                settle._child(cmd[-1])
                code = 0
            except SystemExit as exc:
                code = exc.code
        elif reply is not None:
            with open(request["reply"], "w", encoding="utf-8") as handle:
                handle.write(reply)
        return subprocess.CompletedProcess(cmd, code, stdout=None, stderr=stderr)

    monkeypatch.setattr(settle.subprocess, "run", fake)
    return calls


@pytest.mark.parametrize(("child", "message"), [
    ({"returncode": 1, "stderr": "Traceback ...\nFloatingPointError: boom\n"},
     "the LMGC90 run exited with code 1: Traceback ...\nFloatingPointError: boom"),
    ({"returncode": -11}, "the LMGC90 run was killed by signal 11"),
    ({"returncode": 0}, r"ended \(exit code 0\) with no result"),
    ({"returncode": 0, "reply": '{"positions": [[0.0, 0.0'},
     r"ended \(exit code 0\) with an incomplete or corrupt result"),
    ({"returncode": 0, "reply": json.dumps(_result(positions=[[0.0, float("nan"), 0.0]] * 2))},
     "non-finite values .* in positions: the run diverged"),
    ({"returncode": 0, "reply": json.dumps({"error": "x"})}, "the LMGC90 result lacks positions"),
    ({"raises": subprocess.TimeoutExpired("python", 3.0)},
     "the LMGC90 run did not end within 3 s"),
])
def test_a_failed_child_run_is_a_dem_run_error_and_writes_nothing(lmgc90_export, monkeypatch,
                                                                  child, message):
    previous = lmgc90_export / settle.LMGC90_SETTLE_RESULT
    previous.write_text('{"previous": true}\n')
    calls = _fake_child(monkeypatch, **child)
    with pytest.raises(DEMRunError, match=message) as err:
        settle_lmgc90(lmgc90_export, density=2700.0, timeout=3.0)
    assert len(calls) == 1
    assert err.value.path == str(lmgc90_export / "index.json")
    assert previous.read_text() == '{"previous": true}\n'           # left as it was


def test_refusals_in_the_child_keep_their_class(lmgc90_export, monkeypatch):
    def missing(*args, **kwargs):
        raise ImportError("compas-lmgc90 is not installed (pip install compas "
                          "'compas-lmgc90==0.1.9' --no-deps)")

    _fake_child(monkeypatch, run=missing)
    with pytest.raises(ImportError, match="no-deps"):
        settle_lmgc90(lmgc90_export, density=2700.0)

    def old_release(index, **kwargs):
        raise DEMRunError(index, "compas-lmgc90 0.1.11 is installed; ... STO ...")

    _fake_child(monkeypatch, run=old_release)
    with pytest.raises(DEMRunError, match="0.1.11") as err:
        settle_lmgc90(lmgc90_export, density=2700.0)
    assert err.value.path == str(lmgc90_export / "index.json")
    assert not (lmgc90_export / settle.LMGC90_SETTLE_RESULT).exists()


def test_the_result_file_is_strict_json(lmgc90_export, monkeypatch):
    """The child's result (through the real `_child` protocol) is written as strict JSON:
    a NaN that is no part of the end state (here the smallest gap) becomes null."""
    _fake_child(monkeypatch, run=lambda index, **kwargs: _result())
    result = settle_lmgc90(lmgc90_export, density=2700.0)
    text = (lmgc90_export / settle.LMGC90_SETTLE_RESULT).read_text()

    def refuse(name):
        raise AssertionError(f"{name} in the result file")

    data = json.loads(text, parse_constant=refuse)
    assert data["min_gap"] is None and data["positions"] == result["positions"]
