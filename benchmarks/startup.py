"""Start-up time of whole grainshape processes against a bare numpy + scipy import.

Rows (each a fresh process, run in interleaved rounds so that the machine's load hits all rows
alike):

* baseline: ``python -c "import numpy, scipy.special, scipy.spatial"``;
* ``grainshape --help`` (target: within 0.5 x the baseline);
* ``grainshape generate MODEL --count 10 --format none --preset paper`` (target: within 1.5 x
  the baseline), as installed (with numba when the ``fast`` extra is there) and with
  ``GRAINSHAPE_NO_NUMBA=1`` (the numpy passes; the same as without numba): the start-up of the
  command, with the generator that fits at once;
* the same with the default preset (``calibrated``, no target): its fit draws and measures the
  calibration's pilot of 4096 candidates, a cost of the generator, not of the start-up.

MODEL is a shape model of the 132 embedded stones (500 directions), fitted once into a temporary
folder. Times: wall-clock and CPU (user + system of the child) per process, median and minimum
over the rounds; the ratios are of medians. CPU time is the steadier figure on a busy machine.

Run: ``.venv/bin/python benchmarks/startup.py [--rounds 15] [--src DIR]`` (``--src``: time the
grainshape package found in ``DIR`` instead of the installed one, e.g. an older checkout's
``src``, run as ``python -m grainshape.cli``).
"""

from __future__ import annotations

import argparse
import os
import shutil
import statistics
import subprocess
import sys
import tempfile
from pathlib import Path

from _harness import run_timed

_FIT = ("import sys; from grainshape.datasets import stones; from grainshape.pod import "
        "ShapeModel; from grainshape.radial import build_dataset; "
        "ShapeModel().fit(build_dataset(stones())).save(sys.argv[1])")

TARGETS = {"grainshape --help": 0.5, "generate --count 10": 1.5,
           "generate --count 10, numba off": 1.5}


def _grainshape() -> list[str]:
    exe = Path(sys.executable).with_name("grainshape")
    return [str(exe)] if exe.exists() else [sys.executable, "-m", "grainshape.cli"]


def _run(cmd: list[str], env: dict) -> tuple[float, float]:
    if "--output" in cmd:                       # a fresh output folder every time
        shutil.rmtree(cmd[cmd.index("--output") + 1], ignore_errors=True)
    wall, cpu, proc = run_timed(cmd, env, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    if proc.returncode != 0:
        raise SystemExit(f"{' '.join(cmd)} failed ({proc.returncode}): {proc.stderr[-2000:]}")
    return wall, cpu


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--rounds", type=int, default=15)
    parser.add_argument("--src", help="folder holding the grainshape package to time")
    args = parser.parse_args(argv)

    work = Path(tempfile.mkdtemp(prefix="grainshape-startup-"))
    try:
        model = work / "model.npz"
        env = dict(os.environ)
        env.pop("GRAINSHAPE_NO_NUMBA", None)
        gs = _grainshape()
        if args.src:
            env["PYTHONPATH"] = os.pathsep.join([str(Path(args.src).resolve()),
                                                 env.get("PYTHONPATH", "")]).rstrip(os.pathsep)
            gs = [sys.executable, "-m", "grainshape.cli"]
        off = dict(env, GRAINSHAPE_NO_NUMBA="1")
        _run([sys.executable, "-c", _FIT, str(model)], env)        # by the package timed
        gen = [*gs, "generate", str(model), "--count", "10", "--format", "none",
               "--preset", "paper", "--output", str(work / "out")]
        default = [a for a in gen if a not in ("--preset", "paper")]
        rows = {
            "baseline (numpy, scipy.special, scipy.spatial)":
                ([sys.executable, "-c", "import numpy, scipy.special, scipy.spatial"], env),
            "grainshape --help": ([*gs, "--help"], env),
            "generate --count 10": (gen, env),
            "generate --count 10, numba off": (gen, off),
            "generate --count 10, default preset (calibrated)": (default, env),
        }
        for cmd, e in rows.values():            # warm-up: numba cache, file system cache
            _run(cmd, e)
        times: dict[str, list[tuple[float, float]]] = {k: [] for k in rows}
        for _ in range(args.rounds):
            for name, (cmd, e) in rows.items():
                times[name].append(_run(cmd, e))
    finally:
        shutil.rmtree(work, ignore_errors=True)

    try:
        import numba  # noqa: F401
        numba_note = "numba installed"
    except ImportError:
        numba_note = "numba not installed (both generate rows take the numpy passes)"
    print(f"load average {os.getloadavg()[0]:.1f} on {os.cpu_count()} CPUs; {numba_note}; "
          f"{args.rounds} rounds; grainshape from {args.src or 'the installed package'}")
    base = list(rows)[0]
    med = {k: (statistics.median(w for w, _ in v), statistics.median(c for _, c in v))
           for k, v in times.items()}
    header = (f"{'process':48s} {'wall median':>11s} {'wall min':>9s} {'cpu median':>10s} "
              f"{'x base (wall)':>13s} {'x base (cpu)':>12s} {'target':>7s} {'met':>4s}")
    print(header)
    print("-" * len(header))
    for name, v in times.items():
        wall, cpu = med[name]
        rw, rc = wall / med[base][0], cpu / med[base][1]
        target = TARGETS.get(name)
        met = "" if target is None else ("yes" if max(rw, rc) <= target else "NO")
        print(f"{name:48s} {wall * 1e3:9.0f} ms {min(w for w, _ in v) * 1e3:6.0f} ms "
              f"{cpu * 1e3:7.0f} ms {rw:13.2f} {rc:12.2f} "
              f"{'' if target is None else f'<= {target}':>7s} {met:>4s}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
