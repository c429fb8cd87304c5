"""The hardening corpus, end to end through the command line.

For every case: the exit code, the file named in the message, no traceback, and no partial or
stale output (no staging folder left, the output folder either the complete new result or
exactly as it was). Accepted odd files are checked against the closed-form volume of the shape
they hold. The cases themselves are in corpus.py (also a script writing them out).
"""

from __future__ import annotations

import csv
import os
import re
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from grainshape.cli import main
from grainshape.datasets import write_stones

from .corpus import ACCEPTED, MODELS, REFUSED

DIRECTIONS = ["--directions", "60"]


def _csv(path):
    with open(path, newline="") as handle:
        return list(csv.DictReader(handle))


def _snapshot(folder: Path) -> dict:
    out = {}
    for root, _, names in os.walk(folder):
        for name in names:
            p = Path(root, name)
            out[str(p.relative_to(folder))] = p.read_bytes()
    return out


def _leftovers(out: Path) -> list[str]:
    """Staging, old or lock entries of ``out`` left beside it."""
    if not out.parent.is_dir():
        return []
    return [p.name for p in out.parent.iterdir() if p.name.startswith(f".{out.name}.grainshape")]


def _clean(err: str):
    assert "Traceback" not in err and "unexpected" not in err, err


@pytest.fixture(scope="module")
def good(tmp_path_factory):
    """Three real stones (OBJ): the good grains every batch case carries along."""
    folder = tmp_path_factory.mktemp("good")
    for extra in write_stones(folder)[3:]:
        extra.unlink()
    return folder


@pytest.fixture(scope="module")
def study(good, tmp_path_factory):
    out = tmp_path_factory.mktemp("corpus") / "study"
    assert main(["analyze", str(good), "-o", str(out), *DIRECTIONS, "--unit", "cm", "-q"]) == 0
    return out


# --------------------------------------------------------------------------------------------
# Readers: one bad file among good ones is refused by name, the others go on


@pytest.mark.parametrize("case", REFUSED, ids=[c.name for c in REFUSED])
def test_bad_grain_file_is_refused_by_name_and_the_batch_goes_on(case, good, tmp_path, capsys):
    bad = case.make(tmp_path)
    out = tmp_path / "out"
    code = main(["analyze", str(good), str(bad), "-o", str(out), *DIRECTIONS, "-q"])
    err = capsys.readouterr().err
    _clean(err)
    assert code == 1
    line = next((ln for ln in err.splitlines() if str(bad) in ln), "")
    assert re.search(re.escape(str(bad)) + r":.*" + case.message, line), err
    failures = _csv(out / "failures.csv")
    assert [f["path"] for f in failures] == [str(bad)]
    assert len(_csv(out / "properties.csv")) == 3  # the good grains, measured and modelled
    assert (out / "model.npz").is_file() and not _leftovers(out)


@pytest.mark.parametrize("case", ACCEPTED, ids=[c.name for c in ACCEPTED])
def test_odd_but_valid_file_is_read_right(case, good, tmp_path, capsys):
    path = case.make(tmp_path)
    out = tmp_path / "out"
    code = main(["analyze", str(good), str(path), "-o", str(out), *DIRECTIONS, "-q"])
    err = capsys.readouterr().err
    _clean(err)
    assert code == 0, err
    rows = {r["name"]: r for r in _csv(out / "properties.csv")}
    assert float(rows[path.stem]["volume"]) == pytest.approx(case.volume, rel=1e-9)
    if case.warning is None:
        assert str(path) not in err
    else:  # shown by default (-q shows warnings), naming the file
        assert re.search(re.escape(str(path)) + r": .*" + case.warning, err), err


def test_all_inputs_bad_is_exit_1_and_nothing_written(tmp_path, capsys):
    bad = [c.make(tmp_path) for c in REFUSED[6:9]]
    out = tmp_path / "out"
    code = main(["analyze", *map(str, bad), "-o", str(out), "-q"])
    err = capsys.readouterr().err
    _clean(err)
    assert code == 1 and "none of the 3 input(s) could be read" in err
    assert not out.exists() and not _leftovers(out)


def test_two_grains_are_measured_and_the_model_skipped(good, tmp_path, capsys):
    out = tmp_path / "out"
    files = sorted(good.glob("*.obj"))[:2]
    code = main(["analyze", *map(str, files), "-o", str(out), *DIRECTIONS, "-q"])
    err = capsys.readouterr().err
    _clean(err)
    assert code == 0
    assert "no shape model: it needs at least 3 grains, 2 could be used" in err
    from grainshape.geometry import mass_properties
    from grainshape.io import load_grain

    rows = _csv(out / "properties.csv")
    for row, f in zip(rows, files, strict=True):
        exact = float(mass_properties(load_grain(f)).volume[0])
        assert float(row["volume"]) == pytest.approx(exact, rel=1e-12)
    assert not (out / "model.npz").exists()
    import json

    manifest = json.loads((out / "manifest.json").read_text())
    assert manifest["kind"] == "analysis" and "no shape model" in manifest["notes"][0]
    # what comes next says why there is no model
    for argv in (["generate", str(out), "--count", "3", "-o", str(tmp_path / "g")],
                 ["report", str(out)]):
        assert main(argv) == 1
        err = capsys.readouterr().err
        _clean(err)
        assert f"{out}: is an analysis without a shape model (no shape model: it needs" in err


def test_export_all_inputs_bad_is_exit_1(tmp_path, capsys):
    bad = REFUSED[6].make(tmp_path)
    out = tmp_path / "out"
    assert main(["export", str(bad), "-o", str(out), "--format", "stl", "-q"]) == 1
    err = capsys.readouterr().err
    _clean(err)
    assert str(bad) in err and not out.exists()


# --------------------------------------------------------------------------------------------
# CLI parameters: refused at once (usage errors, exit 2), nothing written

PARAMETERS = {
    "directions_10_million": (["analyze", "{good}", *DIRECTIONS[:0], "--directions", "10000000"],
                              2, r"--directions = 10000000 for 3 grains would need about .*B of "
                                 r"memory, more than the .* available on this machine"),
    "count_10_to_12": (["generate", "{study}", "--count", str(10**12), "--format", "none"], 2,
                       r"--count = 1000000000000 grains would need about 182 TiB"),
    "count_negative": (["generate", "{study}", "--count", "-5"], 2, r"--count must be .*>= 1"),
    "count_zero": (["generate", "{study}", "--count", "0"], 2, r"--count must be .*>= 1"),
    "count_text": (["generate", "{study}", "--count", "many"], 2, r"invalid int value: 'many'"),
    "directions_3": (["analyze", "{good}", "--directions", "3"], 2, r"--directions must be .*>= 4"),
    "scale_nan": (["analyze", "{good}", "--scale", "nan"], 2, r"--scale must be a finite number"),
    "scale_negative": (["analyze", "{good}", "--scale", "-1"], 2, r"--scale must be a finite"),
    "jobs_zero": (["analyze", "{good}", "--jobs", "0"], 2, r"--jobs must be .*>= 1"),
    "modes_too_many": (["generate", "{study}", "--count", "3", "--modes", "999"], 2,
                       r"--modes must be an integer between 1 and"),
    "energy_above_1": (["generate", "{study}", "--count", "3", "--energy", "1.5"], 2, r"energy"),
    "max_vertices_3": (["generate", "{study}", "--count", "3", "--max-vertices", "3"], 2,
                       r"--max-vertices must be an integer >= 4"),
    "unknown_option": (["analyze", "{good}", "--frobnicate"], 2, r"unrecognized arguments"),
    "export_format_none": (["export", "{good}", "--format", "none"], 2, r"invalid choice: 'none'"),
    "sizes_not_numbers": (["validate", "{study}", "--sizes", "a,b"], 2, r"--sizes must be"),
    "config_missing": (["generate", "{study}", "--config", "{tmp}/none.toml"], 1,
                       r"none\.toml: configuration file not found"),
    # 10**8 grains of 60 directions: ~20 GB of properties in memory, ~720 GB of STL files
    "count_beyond_the_disk": (["generate", "{study}", "--count", str(10**8), "--format", "stl"],
                              2, r"--count = 100000000 grains (as stl files would need about .* "
                                 r"of disk, more than the .* free at .*/out$|would need about .* "
                                 r"of memory)"),
    "study_sizes_beyond_memory": (["validate", "{study}", "--sizes", f"300,{10**12}"], 2,
                                  r"--sizes up to 1000000000000 grains on 60 directions would "
                                  r"need about .* of memory"),
    "demo_sizes_beyond_memory": (["demo", "--sizes", f"300,{10**12}"], 2,
                                 r"--sizes up to 1000000000000 grains on 500 directions"),
    "yade_scene_too_big": (["generate", "{study}", "--count", "200000", "--format", "yade"], 2,
                           r"beyond what a polyhedral DEM run takes"),
}


@pytest.mark.parametrize("name", PARAMETERS)
def test_impossible_parameters_are_refused_at_once(name, good, study, tmp_path, capsys):
    argv, expected, message = PARAMETERS[name]
    out = tmp_path / "out"
    argv = [a.format(good=good, study=study, tmp=tmp_path) for a in argv]
    start = time.perf_counter()
    code = main([*argv, "-o", str(out), "-q"])
    elapsed = time.perf_counter() - start
    err = capsys.readouterr().err
    _clean(err)
    assert code == expected and re.search(message, err), err
    assert elapsed < 30  # at once: no MemoryError after minutes (a generous bound, not a timing)
    assert not out.exists() and not _leftovers(out)


def test_export_help_offers_only_what_it_accepts(capsys):
    with pytest.raises(SystemExit):
        main(["export", "--help"])
    text = capsys.readouterr().out
    assert "{stl,obj,ply,yade,lmgc90}" in text and "none" not in text.split("--max-vertices")[0]


# --------------------------------------------------------------------------------------------
# Model files: refused by name, exit 1, never a hint at unpickling


@pytest.mark.parametrize("name", MODELS)
def test_bad_model_file_is_refused_by_name(name, study, tmp_path, capsys):
    make, message = MODELS[name]
    model = make(study, tmp_path)
    out = tmp_path / "gen"
    code = main(["generate", str(model), "--count", "3", "--format", "none", "-o", str(out), "-q"])
    err = capsys.readouterr().err
    _clean(err)
    assert code == 1
    assert re.search(re.escape(str(model)) + r": .*" + message, err), err
    assert "allow_pickle" not in err and "pickle.load" not in err
    assert not out.exists() and not _leftovers(out)


# --------------------------------------------------------------------------------------------
# Output folders


def test_generate_into_an_analysis_folder_is_refused(study, tmp_path, capsys):
    target = tmp_path / "study"
    shutil.copytree(study, target)
    before = _snapshot(target)
    code = main(["generate", str(study), "--count", "5", "--format", "none", "-o", str(target)])
    err = capsys.readouterr().err
    _clean(err)
    assert code == 1
    assert f"{target}: holds a grainshape analysis result, not a generation" in err
    assert _snapshot(target) == before and not _leftovers(target)


def test_overwrite_replaces_another_kind_whole(study, tmp_path, capsys):
    target = tmp_path / "study"
    shutil.copytree(study, target)
    code = main(["generate", str(study), "--count", "5", "--format", "none", "-o", str(target),
                 "--overwrite", "-q"])
    assert code == 0
    assert not (target / "model.npz").exists() and not (target / "radial_dataset.npz").exists()
    assert len(_csv(target / "properties.csv")) == 5 and (target / "generator.npz").is_file()


def test_rerun_with_fewer_grains_leaves_no_stale_grain_file(study, tmp_path):
    out = tmp_path / "gen"
    assert main(["generate", str(study), "--count", "20", "--format", "stl", "-o", str(out),
                 "-q"]) == 0
    assert main(["generate", str(study), "--count", "5", "--format", "stl", "-o", str(out),
                 "-q"]) == 0
    assert len(list(out.glob("*.stl"))) == 5 and len(_csv(out / "properties.csv")) == 5


def test_reanalysis_leaves_no_stale_example_or_failures(good, tmp_path):
    out = tmp_path / "study"
    bad = REFUSED[6].make(tmp_path)
    assert main(["analyze", str(good), str(bad), "-o", str(out), *DIRECTIONS, "-q"]) == 1
    assert (out / "failures.csv").is_file() and (out / "example_grain.npz").is_file()
    assert main(["analyze", str(good), "-o", str(out), *DIRECTIONS, "-q", "--path",
                 "direct"]) == 0
    assert not (out / "failures.csv").exists()
    assert not (out / "example_grain.npz").exists()  # the direct path draws none


def test_folder_of_other_files_is_refused_and_kept(study, tmp_path, capsys):
    mine = tmp_path / "mine"
    mine.mkdir()
    (mine / "notes.txt").write_text("precious")
    code = main(["generate", str(study), "--count", "3", "--format", "none", "-o", str(mine)])
    err = capsys.readouterr().err
    assert code == 1 and "not a grainshape result" in err
    assert [p.name for p in mine.iterdir()] == ["notes.txt"]


def test_output_folder_holding_the_inputs_is_refused(good, tmp_path, capsys):
    scans = tmp_path / "scans"
    shutil.copytree(good, scans)
    code = main(["analyze", str(scans), "-o", str(scans), "--overwrite", *DIRECTIONS])
    err = capsys.readouterr().err
    assert code == 1 and "holds the input" in err
    assert len(list(scans.glob("*.obj"))) == 3


def test_output_path_that_is_a_file(study, tmp_path, capsys):
    blocker = tmp_path / "file"
    blocker.write_text("x")
    code = main(["generate", str(study), "--count", "3", "-o", str(blocker)])
    err = capsys.readouterr().err
    _clean(err)
    assert code == 1 and f"{blocker}: the output path exists and is not a folder" in err
    assert blocker.read_text() == "x"


def test_failed_rerun_leaves_the_previous_result(study, tmp_path, capsys):
    out = tmp_path / "gen"
    assert main(["generate", str(study), "--count", "4", "--format", "stl", "-o", str(out),
                 "-q"]) == 0
    before = _snapshot(out)
    code = main(["generate", str(tmp_path / "missing.npz"), "--count", "4", "-o", str(out)])
    err = capsys.readouterr().err
    _clean(err)
    assert code == 1 and "missing.npz" in err
    assert _snapshot(out) == before and not _leftovers(out)


def test_cache_folder_without_permission_never_fails_a_run(good, tmp_path, monkeypatch):
    import pathlib

    from grainshape.sphere import clear_memory_cache

    cache = tmp_path / "locked_cache"
    cache.mkdir()
    monkeypatch.setenv("GRAINSHAPE_CACHE", str(cache))
    real_is_file = pathlib.Path.is_file

    def denied(self, *args, **kwargs):  # what a folder without search permission does (as root
        if str(self).startswith(str(cache)):  # chmod cannot deny it)
            raise PermissionError(13, "Permission denied", str(self))
        return real_is_file(self, *args, **kwargs)

    monkeypatch.setattr(pathlib.Path, "is_file", denied)
    clear_memory_cache()
    try:
        out = tmp_path / "out"
        assert main(["analyze", str(good), "-o", str(out), "--directions", "62", "-q"]) == 0
        assert len(_csv(out / "properties.csv")) == 3
    finally:
        clear_memory_cache()


def test_unreadable_cache_never_fails_a_run(good, tmp_path, monkeypatch):
    from grainshape.sphere import clear_memory_cache

    blocker = tmp_path / "cache_is_a_file"
    blocker.write_text("x")
    monkeypatch.setenv("GRAINSHAPE_CACHE", str(blocker / "sub"))
    clear_memory_cache()
    try:
        out = tmp_path / "out"
        assert main(["analyze", str(good), "-o", str(out), "--directions", "61", "-q"]) == 0
        assert len(_csv(out / "properties.csv")) == 3
    finally:
        clear_memory_cache()


# --------------------------------------------------------------------------------------------
# validate


def test_validate_refuses_a_non_numeric_cell_by_name(study, tmp_path, capsys):
    gen = tmp_path / "gen"
    assert main(["generate", str(study), "--count", "10", "--format", "none", "-o", str(gen),
                 "-q"]) == 0
    text = (gen / "properties.csv").read_text().splitlines()
    cells = text[3].split(",")
    cells[2] = "n/a"  # the area of the third grain
    text[3] = ",".join(cells)
    (gen / "properties.csv").write_text("\n".join(text) + "\n")
    out = tmp_path / "val"
    code = main(["validate", str(study), "--generated", str(gen), "-o", str(out)])
    err = capsys.readouterr().err
    _clean(err)
    assert code == 1
    assert f"{gen / 'properties.csv'}: column 'area', line 4: 'n/a' is not a number" in err
    assert not out.exists()


def test_validate_compares_units(good, study, tmp_path, capsys):
    mm = tmp_path / "mm"
    assert main(["analyze", str(good), "-o", str(mm), *DIRECTIONS, "--scale", "10", "--unit",
                 "mm", "-q"]) == 0
    gen = tmp_path / "gen"
    assert main(["generate", str(study), "--count", "10", "--format", "none", "-o", str(gen),
                 "-q"]) == 0
    out = tmp_path / "val"
    code = main(["validate", str(mm), "--generated", str(gen), "-o", str(out)])
    err = capsys.readouterr().err
    _clean(err)
    assert code == 1 and f"{mm} is in mm and {gen} in cm" in err
    assert not out.exists()


# --------------------------------------------------------------------------------------------
# Determinism across --jobs (bit-identical)


def test_analysis_is_byte_identical_for_any_jobs(good, tmp_path):
    outs = []
    for jobs in ("1", "2"):
        out = tmp_path / f"j{jobs}"
        assert main(["analyze", str(good), "-o", str(out), *DIRECTIONS, "--jobs", jobs,
                     "-q"]) == 0
        outs.append(out)
    for name in ("properties.csv", "radial_dataset.npz", "model.npz", "energy.csv"):
        assert (outs[0] / name).read_bytes() == (outs[1] / name).read_bytes(), name


def test_generation_is_byte_identical_for_any_jobs(study, tmp_path):
    outs = []
    for jobs in ("1", "2"):
        out = tmp_path / f"j{jobs}"
        # 1001 grains: two blocks of the seeded stream
        assert main(["generate", str(study), "--count", "1001", "--seed", "3", "--format",
                     "none", "--jobs", jobs, "-o", str(out), "-q"]) == 0
        outs.append(out)
    a, b = ((o / "properties.csv").read_bytes() for o in outs)
    assert a == b


# --------------------------------------------------------------------------------------------
# Signals and concurrency (real processes)


#: ``python -m grainshape.cli`` as started from a terminal: SIGINT raises KeyboardInterrupt.
#: A process started with SIGINT ignored keeps it ignored (Python installs its handler only when
#: SIGINT is at its default), and a test runner started in the background by a non-interactive
#: shell (``make test &``, CI scripts, nohup jobs) has SIGINT ignored and passes that on to its
#: children: the run then never sees the signal and finishes with exit 0.
# The child's signal state is set, not inherited: a runner may start the tests with SIGINT
# ignored (a background job of a shell) or blocked in the signal mask (which handlers do not
# undo, and which every thread of the child inherits: the signal would then stay pending and
# the run end with exit 0).
_LAUNCH = ("import signal, sys; signal.signal(signal.SIGINT, signal.default_int_handler); "
           "signal.pthread_sigmask(signal.SIG_UNBLOCK, {signal.SIGINT, signal.SIGTERM}); "
           "from grainshape.cli import main; sys.exit(main(sys.argv[1:]))")


def _grainshape(*args, **kwargs):
    return subprocess.Popen([sys.executable, "-c", _LAUNCH, *map(str, args)],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, **kwargs)


def _wait_for_grain_files(out: Path, n: int, proc, timeout: float = 120.0) -> None:
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        staged = list(out.parent.glob(f".{out.name}.grainshape-staging-*/*.stl"))
        if len(staged) >= n:
            return
        if proc.poll() is not None:
            pytest.fail(f"the run ended before writing grain files: {proc.communicate()}")
        time.sleep(0.05)
    proc.kill()
    pytest.fail("no grain file appeared")


@pytest.mark.parametrize("sig, code, word, previous", [
    (signal.SIGTERM, 143, "terminated", False), (signal.SIGTERM, 143, "terminated", True),
    (signal.SIGINT, 130, "interrupted", True)], ids=["sigterm-new", "sigterm-rerun", "sigint-rerun"])
def test_signal_during_generation_leaves_the_folder_as_it_was(sig, code, word, previous, study,
                                                             tmp_path):
    out = tmp_path / "gen"
    if previous:
        assert main(["generate", str(study), "--count", "3", "--format", "stl", "-o", str(out),
                     "-q"]) == 0
    before = _snapshot(out) if previous else None
    proc = _grainshape("generate", study, "--count", "20000", "--format", "stl", "-o", out, "-q")
    _wait_for_grain_files(out, 20, proc)
    proc.send_signal(sig)
    _, err = proc.communicate(timeout=120)
    _clean(err)
    assert proc.returncode == code and word in err
    assert (_snapshot(out) == before) if previous else not out.exists()
    assert not _leftovers(out)


def test_two_runs_into_one_folder_do_not_mix(study, tmp_path):
    out = tmp_path / "gen"
    first = _grainshape("generate", study, "--count", "3000", "--seed", "1", "--format", "stl",
                        "-o", out, "-q")
    _wait_for_grain_files(out, 5, first)
    second = _grainshape("generate", study, "--count", "7", "--seed", "2", "--format", "stl",
                         "-o", out, "-q")
    _, err2 = second.communicate(timeout=120)
    _, err1 = first.communicate(timeout=300)
    _clean(err1 + err2)
    assert first.returncode == 0
    assert second.returncode == 1 and "another grainshape run" in err2 and str(out) in err2
    assert len(list(out.glob("*.stl"))) == 3000 and len(_csv(out / "properties.csv")) == 3000
    assert not _leftovers(out)


# --------------------------------------------------------------------------------------------
# Disk full (a small tmpfs)


@pytest.fixture
def small_disk(tmp_path):
    """A 512 KiB tmpfs (root only); the test is skipped with the reason otherwise."""
    mount = tmp_path / "disk"
    mount.mkdir()
    if os.geteuid() != 0 or shutil.which("mount") is None:
        pytest.skip("a disk-full test needs root to mount a small tmpfs")
    done = subprocess.run(["mount", "-t", "tmpfs", "-o", "size=512k", "tmpfs", str(mount)],
                          capture_output=True, text=True)
    if done.returncode != 0:
        pytest.skip(f"cannot mount a tmpfs here: {done.stderr.strip()}")
    try:
        yield mount
    finally:
        subprocess.run(["umount", "-l", str(mount)], check=False)


def _fill(disk: Path, leave: int = 24 * 1024) -> None:
    """Fill the small disk up to ``leave`` free bytes (a file named filler)."""
    st = os.statvfs(disk)
    free = st.f_bavail * st.f_frsize
    (disk / "filler").write_bytes(b"\0" * max(free - leave, 0))


def _beside(disk: Path) -> list[str]:
    return sorted(p.name for p in disk.iterdir() if p.name != "filler")


def test_disk_full_during_analysis_leaves_nothing(good, small_disk, capsys):
    out = small_disk / "study"
    _fill(small_disk)
    code = main(["analyze", str(good), "-o", str(out), *DIRECTIONS])
    err = capsys.readouterr().err
    _clean(err)
    assert code == 1 and "No space left on device" in err and str(out) in err
    assert ".grainshape-staging" not in err  # the message names the destination
    assert not out.exists() and _beside(small_disk) == []


def test_disk_full_during_reanalysis_leaves_the_old_result(good, small_disk, capsys):
    out = small_disk / "study"
    assert main(["analyze", str(good), "-o", str(out), *DIRECTIONS, "-q"]) == 0
    before = _snapshot(out)
    _fill(small_disk)
    code = main(["analyze", str(good), "-o", str(out), *DIRECTIONS])
    err = capsys.readouterr().err
    _clean(err)
    assert code == 1 and "No space left on device" in err
    assert _snapshot(out) == before and _beside(small_disk) == ["study"]


def test_disk_full_during_yade_export_leaves_no_stray_file(study, small_disk, capsys):
    out = small_disk / "dem"
    _fill(small_disk, leave=200 * 1024)
    code = main(["generate", str(study), "--count", "200", "--format", "yade", "-o", str(out)])
    err = capsys.readouterr().err
    _clean(err)
    assert code == 1 and "No space left on device" in err
    assert not out.exists() and _beside(small_disk) == []


def test_report_rerun_replaces_the_figures_whole(study, tmp_path):
    folder = tmp_path / "study"
    shutil.copytree(study, folder)
    gen = tmp_path / "gen"
    assert main(["generate", str(study), "--count", "30", "--format", "stl", "-o", str(gen),
                 "-q"]) == 0
    assert main(["report", str(folder), "--generated", str(gen), "-q"]) == 0
    assert list((folder / "figures").glob("*.png"))
    assert main(["report", str(folder), "--generated", str(gen), "--figure-format", "svg",
                 "-q"]) == 0
    kinds = {p.suffix for p in (folder / "figures").iterdir()}
    assert kinds == {".svg", ".json"}  # the figures of this run and its manifest, no stale PNG
    assert not _leftovers(folder / "figures")


# --------------------------------------------------------------------------------------------
# More refusals of the command line, each exit code with its message and nothing written

OTHER = {
    "output_is_current_folder": (lambda t: ["analyze", "{good}", "-o", "."], 1,
                                 r"the output folder is the current folder or holds it"),
    "output_is_root": (lambda t: ["analyze", "{good}", "-o", "/"], 1,
                       r"/: cannot replace the root folder"),
    "output_under_a_file": (lambda t: (t / "f").write_text("x") and
                            ["analyze", "{good}", "-o", str(t / "f" / "sub")], 1,
                            r"/f: (cannot create the output folder|the output path exists and is "
                            r"not a folder)"),
    "glob_matches_nothing": (lambda t: ["analyze", str(t / "none*.stl"), "-o", str(t / "o")], 1,
                             r"none\*\.stl: no grain file found"),
    "config_unknown_key": (lambda t: (t / "c.toml").write_text("[analyze]\nfrobs = 3\n") and
                           ["analyze", "{good}", "--config", str(t / "c.toml"), "-o",
                            str(t / "o")], 2, r"unknown option 'frobs'"),
    "config_not_toml": (lambda t: (t / "c.toml").write_text("[analyze\n") and
                        ["analyze", "{good}", "--config", str(t / "c.toml"), "-o",
                         str(t / "o")], 1, r"c\.toml: is not valid TOML"),
    "validate_missing_real": (lambda t: ["validate", str(t / "nothing"), "-o", str(t / "o")], 1,
                              r"nothing: no such file or folder"),
}


@pytest.mark.parametrize("name", OTHER)
def test_other_refusals(name, good, tmp_path, monkeypatch, capsys):
    make, expected, message = OTHER[name]
    work = tmp_path / "work"
    work.mkdir()
    monkeypatch.chdir(work)
    argv = [a.format(good=good) for a in make(tmp_path)]
    before = sorted(os.listdir(tmp_path))
    code = main([*argv, *DIRECTIONS, "-q"] if argv[0] == "analyze" else [*argv, "-q"])
    err = capsys.readouterr().err
    _clean(err)
    assert code == expected and re.search(message, err), err
    assert sorted(os.listdir(tmp_path)) == before and os.listdir(work) == []
