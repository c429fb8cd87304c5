"""Atomic outputs and versioned archives shared by every writer."""

from __future__ import annotations

import json
import os
import stat

import numpy as np
import pytest

from grainshape._config import read_config, write_config
from grainshape._files import atomic_write, ensure_output_dir, load_archive, save_archive
from grainshape.errors import GrainReadError, ModelFileError, OutputError


def test_atomic_write_leaves_nothing_on_failure(tmp_path):
    target = tmp_path / "out.csv"
    with pytest.raises(RuntimeError, match="boom"):
        with atomic_write(target) as handle:
            handle.write("half a line")
            raise RuntimeError("boom")
    assert list(tmp_path.iterdir()) == []


def test_atomic_write_replaces_whole_file_with_usual_mode(tmp_path):
    target = tmp_path / "out.txt"
    target.write_text("old")
    with atomic_write(target) as handle:
        handle.write("new")
    assert target.read_text() == "new"
    mask = os.umask(0)
    os.umask(mask)
    assert stat.S_IMODE(target.stat().st_mode) == 0o666 & ~mask


def test_output_dir_that_is_a_file(tmp_path):
    blocker = tmp_path / "f"
    blocker.write_text("x")
    with pytest.raises(OutputError, match="not a folder"):
        ensure_output_dir(blocker)
    with pytest.raises(OutputError, match="cannot create"):
        ensure_output_dir(blocker / "sub")


@pytest.fixture
def archive(tmp_path):
    path = tmp_path / "a.npz"
    arrays = {"x": np.arange(12.0).reshape(3, 4), "names": np.array(["a", "b"])}
    save_archive(path, kind="thing", format_version=2, arrays=arrays, meta={"unit": "cm"})
    return path, arrays


def test_archive_round_trip(archive):
    path, arrays = archive
    loaded, meta, version = load_archive(path, kind="thing", max_version=2)
    assert version == 2 and meta == {"unit": "cm"}
    np.testing.assert_array_equal(loaded["x"], arrays["x"])
    np.testing.assert_array_equal(loaded["names"], arrays["names"])


def test_archive_errors_name_the_file(archive, tmp_path):
    path, _ = archive
    with pytest.raises(ModelFileError, match="newer than the 1"):
        load_archive(path, kind="thing", max_version=1)
    with pytest.raises(ModelFileError, match="'thing' file, expected 'model'"):
        load_archive(path, kind="model", max_version=5)
    data = path.read_bytes()
    truncated = tmp_path / "t.npz"
    truncated.write_bytes(data[: len(data) // 2])
    with pytest.raises(ModelFileError, match=r"t\.npz: .*truncated or corrupt"):
        load_archive(truncated, kind="thing", max_version=2)
    foreign = tmp_path / "f.npz"
    np.savez(foreign, x=np.zeros(3))
    with pytest.raises(ModelFileError, match="no grainshape header"):
        load_archive(foreign, kind="thing", max_version=2)
    text = tmp_path / "x.npz"
    text.write_text(json.dumps({"not": "zip"}))
    with pytest.raises(ModelFileError, match=str(text)):
        load_archive(text, kind="thing", max_version=2)
    with pytest.raises(ModelFileError, match="no such file"):
        load_archive(tmp_path / "missing.npz", kind="thing", max_version=2)


def test_corrupt_member_is_reported(tmp_path):
    path = tmp_path / "c.npz"
    save_archive(path, kind="thing", format_version=1,
                 arrays={"x": np.random.default_rng(0).normal(size=20000)})
    data = bytearray(path.read_bytes())
    mid = len(data) // 2
    data[mid:mid + 256] = bytes(256)
    path.write_bytes(bytes(data))
    with pytest.raises(ModelFileError, match="corrupt"):
        load_archive(path, kind="thing", max_version=1)


def test_object_arrays_are_refused(tmp_path):
    with pytest.raises(TypeError, match="dtype object"):
        save_archive(tmp_path / "o.npz", kind="k", format_version=1,
                     arrays={"o": np.array([{}, None], dtype=object)})
    assert not (tmp_path / "o.npz").exists()


def test_config_round_trip(tmp_path):
    path = tmp_path / "c.toml"
    write_config(path, {"generate": {"count": 10, "seed": 3, "format": "yade",
                                     "max_vertices": None, "convex": False, "scale": 0.5}})
    table = read_config(path, "generate")
    assert table == {"count": 10, "seed": 3, "format": "yade", "convex": False, "scale": 0.5}
    assert read_config(path, "analyze") == {}


def test_config_errors_name_the_file(tmp_path):
    bad = tmp_path / "bad.toml"
    bad.write_text("[generate\ncount = ")
    with pytest.raises(GrainReadError, match="bad.toml: is not valid TOML"):
        read_config(bad, "generate")
    with pytest.raises(GrainReadError, match="not found"):
        read_config(tmp_path / "none.toml", "generate")


# ---------------------------------------------------------------------------- JSON writer
def _strict(text: str):
    def refuse(name):
        raise ValueError(f"non-standard JSON constant {name}")

    return json.loads(text, parse_constant=refuse)


def test_write_json_is_strict(tmp_path):
    from grainshape._files import json_text, write_json

    data = {"nan": float("nan"), "inf": np.inf, "minus_inf": -np.inf, "x": np.float32(1.5),
            "n": np.int64(3), "flag": np.bool_(True), "a": np.array([[1.0, np.nan], [np.inf, 2]]),
            "t": (1, (2.0, float("nan"))), "path": tmp_path / "x.txt", 7: "seven",
            "nested": [{"v": np.float64("nan")}], "s": "é"}
    path = write_json(tmp_path / "out.json", data)
    text = path.read_text(encoding="utf-8")
    assert "NaN" not in text and "Infinity" not in text and text.endswith("}\n")
    got = _strict(text)
    assert got == {"nan": None, "inf": None, "minus_inf": None, "x": 1.5, "n": 3, "flag": True,
                   "a": [[1.0, None], [None, 2.0]], "t": [1, [2.0, None]],
                   "path": str(tmp_path / "x.txt"), "7": "seven", "nested": [{"v": None}],
                   "s": "é"}
    assert _strict(json_text(data)) == got
    with pytest.raises(TypeError, match="cannot write object as JSON"):
        json_text({"bad": object()})
    assert sorted(p.name for p in tmp_path.iterdir()) == ["out.json"]      # nothing left behind


def test_validation_report_json_is_strict(tmp_path):
    """ValidationReport.to_json writes NaN p-values (degenerate samples) as null."""
    import grainshape.validate._results as rep

    class Fake:
        def to_dict(self):
            return {"pvalue": float("nan"), "rows": [np.inf, 1.0]}

    path = rep.ValidationReport.to_json(Fake(), tmp_path / "v.json")
    assert _strict(path.read_text()) == {"pvalue": None, "rows": [None, 1.0]}


# A child with a second thread (as OpenBLAS and numba start), a signal sent to the whole process
# inside the deferred window; the child prints where it was acted on.
_DEFERRED = """
import os, signal, sys, threading, time
from grainshape._files import _signals_deferred
signal.signal(signal.SIGINT, signal.default_int_handler)
signal.pthread_sigmask(signal.SIG_UNBLOCK, {signal.SIGINT, signal.SIGTERM})
stop = threading.Event()
threading.Thread(target=stop.wait, daemon=True).start()
sig = getattr(signal, sys.argv[1])
try:
    with _signals_deferred():
        os.kill(os.getpid(), sig)
        end = time.monotonic() + 0.3
        while time.monotonic() < end:
            sum(range(100))
        print("window ended", flush=True)
    print("after the window", flush=True)
except KeyboardInterrupt:
    print("interrupted", flush=True)
"""


@pytest.mark.parametrize("name, code, last", [("SIGINT", 0, "interrupted"),
                                              ("SIGTERM", -15, "window ended")])
def test_a_signal_in_a_deferred_window_is_acted_on_at_its_end(name, code, last):
    import subprocess
    import sys

    done = subprocess.run([sys.executable, "-c", _DEFERRED, name], capture_output=True,
                          text=True, timeout=60)
    lines = done.stdout.split()
    assert done.returncode == code, done.stderr
    assert done.stdout.splitlines()[0] == "window ended"       # not inside the window
    assert done.stdout.splitlines()[-1] == last and "after the window" not in done.stdout, lines
