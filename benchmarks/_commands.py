"""Rows 7-10 of benchmarks/run.py: whole ``grainshape`` commands, timed as processes.

Each row runs its commands side by side in one session (alternating, ``repeats`` times each) so
that a ratio compares runs made under the same machine load; times are the median wall clock of
the processes, CPU the median user + system time of the child process (all its threads).

* 7: ``generate ANALYSIS --count 10000 --format none`` with the default generator against
  ``--preset paper``, all descriptors (7a) and ``--properties basic`` (7b); 7c ``--preset paper``
  alone (its 2 s target);
* 8: ``analyze --embedded`` (132 stones, default 500 directions) as a whole process;
* 9: the 8-descriptor route: ``analyze --embedded --directions 10000 --path direct`` (9a) and
  ``generate --count 1000 --energy 0.99 --format none`` from it, all descriptors (9b);
* 10: ``grainshape demo`` (what ``make demo`` runs), once;
* 11: start-up, ``generate SOURCE --count 10 --format none`` with the default generator from a
  saved ``generator.npz`` (11a) and from the analysis folder, which fits it (11b), against a
  bare ``python -c "import numpy, scipy.special, scipy.spatial"`` in the same rounds
  (benchmarks/startup.py has more rows).
"""

from __future__ import annotations

import os
import statistics
import sys
import tempfile
from pathlib import Path

from _harness import Row, run_timed

GRAINSHAPE = [sys.executable, "-m", "grainshape.cli"]


def _env() -> dict:
    """The environment of the timed processes: the benchmark's BLAS thread limit passed on
    (``--blas-threads N`` limits this process through threadpoolctl, which children do not
    inherit)."""
    env = dict(os.environ)
    try:
        from threadpoolctl import threadpool_info
    except ImportError:
        return env
    blas = [p["num_threads"] for p in threadpool_info() if p.get("user_api") == "blas"]
    if blas and "OPENBLAS_NUM_THREADS" not in env:
        env["OPENBLAS_NUM_THREADS"] = str(min(blas))
    return env


def _run(args: list[str]) -> tuple[float, float]:
    """(wall, CPU) seconds of one ``grainshape ARGS`` process; raises when it fails."""
    wall, cpu, done = run_timed(GRAINSHAPE + args, _env(), capture_output=True)
    if done.returncode != 0:
        raise RuntimeError(f"grainshape {' '.join(args)} failed: {done.stderr.strip()[-300:]}")
    return wall, cpu


def _side_by_side(commands: dict[str, list[str]], repeats: int) -> dict[str, tuple]:
    """``{name: (median wall, median CPU, runs)}``, the commands alternated ``repeats`` times
    after one warm-up run each (numba's cached kernels, the file cache)."""
    for args in commands.values():
        _run(args)
    times: dict[str, list[tuple[float, float]]] = {k: [] for k in commands}
    for _ in range(repeats):
        for name, args in commands.items():
            times[name].append(_run(args))
    return {k: (statistics.median(w for w, _ in v), statistics.median(c for _, c in v), len(v))
            for k, v in times.items()}


def _load() -> str:
    return "load average {:.1f} {:.1f} {:.1f}".format(*os.getloadavg())


def _analysis(tmp: Path, name: str, *extra: str) -> Path:
    out = tmp / name
    _run(["analyze", "--embedded", "-o", str(out), "-q", *extra])
    return out


def row7(cfg) -> list[Row]:
    n = 1000 if cfg.quick else 10_000
    repeats = max(1, cfg.repeats // 2)
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        analysis = _analysis(tmp, "analysis")
        base = ["generate", str(analysis), "--count", str(n), "--format", "none", "-q",
                "--overwrite"]
        for key, props in (("7a", "all"), ("7b", "basic")):
            got = _side_by_side({
                "default": base + ["-o", str(tmp / "default"), "--properties", props],
                "paper": base + ["-o", str(tmp / "paper"), "--properties", props,
                                 "--preset", "paper"]}, repeats)
            limit = 1.5 if props == "all" else 2.0
            row = Row(key, f"generate {n} grains --format none, {props} descriptors: default "
                           f"generator (baseline: --preset paper, same run)",
                      target=f"<= {limit}x paper")
            row.time, row.cpu, row.runs = got["default"]
            row.baseline = got["paper"][0]
            row.met = row.time <= limit * row.baseline
            row.notes.append(f"row {key}: whole processes from an analysis folder (the fit, "
                             f"its pilot draw and the start-up included), alternated; paper "
                             f"{got['paper'][0]:.2f} s wall, {got['paper'][1]:.2f} s CPU; "
                             f"{_load()}")
            rows.append(row)
            if props == "all":
                paper = Row("7c", f"generate {n} grains --format none --preset paper, all "
                                  f"descriptors", target="<= 2 s")
                paper.time, paper.cpu, paper.runs = got["paper"]
                paper.met = paper.time <= 2.0
                rows.append(paper)
    return rows


def row8(cfg) -> list[Row]:
    repeats = max(1, cfg.repeats // 2)
    with tempfile.TemporaryDirectory() as tmp:
        got = _side_by_side({"analyze": ["analyze", "--embedded", "-o", str(Path(tmp) / "a"),
                                         "-q", "--overwrite"]}, repeats)
    row = Row("8", "analyze --embedded (132 stones, 500 directions), whole process",
              target="<= 3 s")
    row.time, row.cpu, row.runs = got["analyze"]
    row.met = row.time <= 3.0
    row.notes.append(f"row 8: {_load()}")
    return [row]


def row9(cfg) -> list[Row]:
    n = 200 if cfg.quick else 1000
    repeats = max(1, cfg.repeats // 2)
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        out = tmp / "fine"
        analyze = ["analyze", "--embedded", "--directions", "10000", "--path", "direct", "-o",
                   str(out), "-q", "--overwrite"]
        got = _side_by_side({"analyze": analyze}, repeats)
        gen = _side_by_side({"generate": ["generate", str(out), "--count", str(n), "--energy",
                                          "0.99", "--format", "none", "-q", "--overwrite",
                                          "-o", str(tmp / "gen")]}, repeats)
    a = Row("9a", "analyze --embedded --directions 10000 --path direct, whole process",
            target="<= 10 s")
    a.time, a.cpu, a.runs = got["analyze"]
    a.met = a.time <= 10.0
    b = Row("9b", f"generate {n} grains --energy 0.99 --format none on 10,000 directions, "
                  f"all descriptors", target="<= 5 s")
    b.time, b.cpu, b.runs = gen["generate"]
    b.met = b.time <= 5.0
    b.notes.append(f"rows 9a-9b: whole processes; {_load()}")
    return [a, b]


def row10(cfg) -> list[Row]:
    row = Row("10", "grainshape demo (make demo), whole process, once", target="<= 75 s")
    with tempfile.TemporaryDirectory() as tmp:
        args = ["demo", "--output", str(Path(tmp) / "demo"), "-q"]
        if cfg.quick:
            args += ["--count", "500"]
        row.time, row.cpu = _run(args)
    row.runs = 1
    row.met = row.time <= 75.0
    row.notes.append(f"row 10: {_load()}")
    return [row]


BARE_IMPORT = [sys.executable, "-c", "import numpy, scipy.special, scipy.spatial"]


def row11(cfg) -> list[Row]:
    rounds = 3 if cfg.quick else 3 * cfg.repeats
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        analysis = _analysis(tmp, "analysis")
        _run(["generate", str(analysis), "--count", "10", "--format", "none", "-q", "-o",
              str(tmp / "saved")])
        tail = ["--count", "10", "--format", "none", "-q", "--overwrite"]
        commands = {
            "npz": GRAINSHAPE + ["generate", str(tmp / "saved" / "generator.npz"), *tail,
                                 "-o", str(tmp / "a")],
            "analysis": GRAINSHAPE + ["generate", str(analysis), *tail, "-o", str(tmp / "b")],
            "bare": BARE_IMPORT,
        }
        times: dict[str, list[tuple[float, float]]] = {k: [] for k in commands}
        for r in range(rounds + 1):                 # the first round warms the caches up
            for name, cmd in commands.items():
                wall, cpu, done = run_timed(cmd, _env(), capture_output=True)
                if done.returncode != 0:
                    raise RuntimeError(f"{' '.join(cmd)} failed: {done.stderr.strip()[-300:]}")
                if r:
                    times[name].append((wall, cpu))
    med = {k: (statistics.median(w for w, _ in v), statistics.median(c for _, c in v))
           for k, v in times.items()}
    bare = med["bare"]
    rows = []
    for key, name, limit, what in (("11a", "npz", 1.5, "a saved generator.npz"),
                                   ("11b", "analysis", 2.0, "the analysis folder (fits it)")):
        row = Row(key, f"start-up, generate --count 10, default generator, from {what} "
                       f"(baseline: bare import)",
                  target=f"<= {limit}x bare")
        row.time, row.cpu = med[name]
        row.runs = len(times[name])
        row.baseline = bare[0]
        row.met = max(row.time / bare[0], row.cpu / bare[1]) <= limit
        row.notes.append(f"row {key}: {row.time / bare[0]:.2f}x the bare import by wall, "
                         f"{row.cpu / bare[1]:.2f}x by CPU (bare {bare[0] * 1e3:.0f} ms wall, "
                         f"{bare[1] * 1e3:.0f} ms CPU); rounds alternated; {_load()}")
        rows.append(row)
    return rows
