"""Bad exports and bad engine output for `settle_lmgc90` and `read_liggghts_deposit`: a project
error naming the file and the problem, and no result file written. No DEM engine runs here: the
LMGC90 child process and the LIGGGHTS output files are faked in tmp_path (the real runs are
tests/specimen/test_lmgc90_settling.py and test_liggghts_settling.py)."""

from __future__ import annotations

import json
import subprocess

import numpy as np
import pytest

import grainshape.export._lmgc90_settle as settle
from grainshape.errors import DEMRunError, GrainReadError, ParameterError
from grainshape.export import (
    Clump,
    ClumpSet,
    read_liggghts_deposit,
    settle_lmgc90,
    write_clumps,
    write_lmgc90,
)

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
    ({"returncode": 0, "reply": json.dumps(_result(positions=[[0.5, 0.5, 0.1], [0.4, 0.6, -61.6]],
                                                   names=["a", "b"]))},
     r"1 of 2 grains left the box through its floor or walls .* lowest: b at z = -61.6 m"),
    ({"returncode": 0, "reply": json.dumps(_result(positions=[[1.2, 0.5, 0.1], [0.4, 0.6, 0.2]]))},
     r"1 of 2 grains left the box .* lowest: grain #0 at z = 0.1 m, the floor at 0 m"),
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


# --------------------------------------------------------------------------------------------
# LIGGGHTS

# three templates of three spheres each, told apart by their radii (m)
_RADII = ([0.010, 0.008, 0.006], [0.012, 0.009, 0.005], [0.011, 0.007, 0.004])
_LOCAL = np.array([[0.0, 0.0, 0.0], [0.012, 0.0, 0.0], [0.0, 0.011, 0.003]])
_SHIFT = {"initial": np.array([[0.05, 0.05, 0.20], [0.10, 0.05, 0.30], [0.05, 0.10, 0.40]]),
          "final": np.array([[0.05, 0.05, 0.02], [0.10, 0.05, 0.03], [0.05, 0.10, 0.04]])}
_BOX = ("ITEM: BOX BOUNDS ff ff ff\n-0.002 0.2\n-0.002 0.2\n-0.002 0.5\n")


def _dump(state: str) -> str:
    rows = []
    for b, (radii, shift) in enumerate(zip(_RADII, _SHIFT[state], strict=True)):
        for k, r in enumerate(radii):
            x, y, z = _LOCAL[k] - _LOCAL.mean(axis=0) + shift
            rows.append(f"{3 * b + k + 1} {b + 1} {x:.12e} {y:.12e} {z:.12e} {r:.12e} 0.05")
    return (f"ITEM: TIMESTEP\n1000\nITEM: NUMBER OF ATOMS\n{len(rows)}\n{_BOX}"
            "ITEM: ATOMS id id_multisphere x y z radius mass\n" + "\n".join(rows) + "\n")


@pytest.fixture
def deposit(tmp_path):
    """A liggghts/ folder as `write_clumps` writes it, with the output files of a LIGGGHTS run
    written by hand: three bodies, bodies 1-2 and 2-3 in contact at the end."""
    clumps = [Clump(name=f"g{i}", centres=_LOCAL - _LOCAL.mean(axis=0), radii=np.array(r),
                    volume_error=0.0, inertia_error=0.0, curve_volume=np.zeros(3),
                    curve_inertia=np.zeros(3)) for i, r in enumerate(_RADII)]
    cs = ClumpSet(clumps=clumps, unit="m", density=2650.0, masses=np.full(3, 0.05),
                  inertia=np.repeat(np.eye(3)[None] * 1e-6, 3, axis=0), centroids=np.zeros((3, 3)))
    write_clumps(cs, tmp_path / "clumps")
    lig = tmp_path / "clumps" / "liggghts"
    (lig / "log.liggghts").write_text("LIGGGHTS (Version LIGGGHTS-PUBLIC 3.8.0)\n"
                                      + "Principal moments of inertia_: 1e-06, 1e-06, 1e-06\n" * 3)
    (lig / "initial.dump").write_text(_dump("initial"))
    (lig / "final.dump").write_text(_dump("final"))
    (lig / "contacts.dump").write_text(f"ITEM: TIMESTEP\n1000\nITEM: NUMBER OF ENTRIES\n3\n{_BOX}"
                                       "ITEM: ENTRIES c_cc[1] c_cc[2]\n1 4\n5 9\n1 2\n")
    (lig / "kinetic_energy.txt").write_text("# step ke_J\n500 0.01\n1000 1e-9\n")
    return lig


def test_the_fake_deposit_reads(deposit):
    """The folder the damage below starts from is read whole (so each refusal is the damage's)."""
    r = read_liggghts_deposit(deposit)
    assert r["n_clumps"] == 3 and r["template"] == [0, 1, 2] and r["n_spheres"] == 9
    assert np.allclose(r["positions"], _SHIFT["final"]) and r["rigid_residual"] < 1e-12
    assert r["grain_contacts"] == [[0, 1], [1, 2]] and r["kinetic_energy_final"] == 1e-9
    assert r["error"] is None and len(r["template_moments"]) == 3


def _edit(name, old, new, count=1):
    def damage(folder):
        path = folder / name
        text = path.read_text()
        assert old in text
        path.write_text(text.replace(old, new, count))
    return damage


def _cut(name, n_bytes):
    def damage(folder):
        path = folder / name
        path.write_bytes(path.read_bytes()[:-n_bytes])
    return damage


def _remove(name):
    return lambda folder: (folder / name).unlink()


def _drop_last_line(name):
    def damage(folder):
        path = folder / name
        path.write_text("\n".join(path.read_text().splitlines()[:-1]) + "\n")
    return damage


@pytest.mark.parametrize(("damage", "file", "message"), [
    (_remove("in.deposit"), "in.deposit", "missing: not the liggghts/ folder of a grainshape "
                                          "clump export"),
    (lambda f: (f / "in.deposit").write_text("units si\n"), "in.deposit",
     "is not a deposition script of grainshape"),
    (_remove("templates.in"), "templates.in", "missing: not the liggghts/ folder"),
    (_edit("templates.in", "spheres file", "spheres files", 3), "templates.in",
     "names no sphere file"),
    (_edit("g1.txt", "\n", " 0.5\n"), "g1.txt", "line 1: 5 values, expected 4"),
    (_edit("g1.txt", "\n", "\n1 2 nan 0.004\n"), "g1.txt", "line 2: NaN or infinite value"),
    (_remove("g2.txt"), "g2.txt", "missing: the sphere file of a template"),
    (_remove("log.liggghts"), "log.liggghts", "missing: LIGGGHTS has not run in this folder"),
    (_remove("final.dump"), "final.dump", "missing: LIGGGHTS has not run in this folder"),
    (_drop_last_line("final.dump"), "final.dump", "holds 8 atom lines but declares 9: the file "
                                                  "is cut short"),
    (_cut("final.dump", 30), "final.dump", "line 18: [3-6] values, expected 7"),
    (_edit("final.dump", "0.05\n5 ", "nan\n5 "), "final.dump", "line 13: NaN or infinite"),
    (_edit("final.dump", " radius mass", " radius"), "final.dump",
     "columns 'id id_multisphere x y z radius', expected"),
    (_edit("final.dump", "ITEM: ATOMS", "ITEM: ATOMZ"), "final.dump", "no 'ITEM: ATOMS'"),
    (_edit("final.dump", "1.000000000000e-02", "1.500000000000e-02"), "final.dump",
     "body 1: its 3 spheres match 0 templates"),
    (_edit("initial.dump", "\n9 3 ", "\n10 3 "), "initial.dump",
     "does not hold the spheres of final.dump"),
    (_remove("initial.dump"), "initial.dump", "missing: LIGGGHTS has not run"),
    (_edit("contacts.dump", "ITEM: ENTRIES", "ITEM: ENTRY"), "contacts.dump",
     "no 'ITEM: ENTRIES'"),
    (_edit("contacts.dump", "5 9", "5 99"), "contacts.dump", "99 is no atom of final.dump"),
    (_edit("contacts.dump", "1 2\n", "1 x\n"), "contacts.dump", "line 12: '1 x' is not 2 numbers"),
    (_remove("contacts.dump"), "contacts.dump", "missing"),
    (lambda f: (f / "kinetic_energy.txt").write_text("# step ke_J\n"), "kinetic_energy.txt",
     "holds no record"),
    (_edit("kinetic_energy.txt", "1e-9", "nan"), "kinetic_energy.txt",
     "line 3: NaN or infinite value"),
    (_edit("kinetic_energy.txt", "1000 1e-9", "1000"), "kinetic_energy.txt",
     "line 3: 1 values, expected 2"),
    (_remove("kinetic_energy.txt"), "kinetic_energy.txt", "missing: LIGGGHTS has not run"),
    (_edit("log.liggghts", "1e-06, 1e-06, 1e-06", "1e-06, -nan(ind)x"), "log.liggghts",
     "is not three numbers"),
])
def test_a_damaged_deposit_names_the_file_and_the_problem(deposit, damage, file, message):
    damage(deposit)
    with pytest.raises(GrainReadError, match=message) as err:
        read_liggghts_deposit(deposit)
    assert err.value.path == str(deposit / file)
    assert str(err.value).startswith(f"{deposit / file}: ")


def test_a_stopped_run_says_why(deposit):
    (deposit / "final.dump").unlink()
    (deposit / "contacts.dump").unlink()
    with (deposit / "log.liggghts").open("a") as handle:
        handle.write("ERROR: Lost atoms: original 9 current 3 (../thermo.cpp:441)\n")
    with pytest.raises(DEMRunError, match=r"LIGGGHTS stopped \(ERROR: Lost atoms: original 9 "
                                          r"current 3 .*\) before it wrote final.dump") as err:
        read_liggghts_deposit(deposit)
    assert err.value.path == str(deposit / "log.liggghts")


def test_not_a_deposit_folder(deposit):
    with pytest.raises(GrainReadError, match="missing: not the liggghts/ folder") as err:
        read_liggghts_deposit(deposit.parent)                    # the export, not its liggghts/
    assert err.value.path == str(deposit.parent / "in.deposit")
    with pytest.raises(GrainReadError, match="no such folder"):
        read_liggghts_deposit(deposit / "nowhere")
