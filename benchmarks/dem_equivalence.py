"""Do generated specimens behave like specimens of the real stones in a DEM engine?

Specimens of one grading and one mass from five sets of grains:

* ``real``: the 132 embedded stones themselves (``specimen --source originals``);
* ``default``: the command line's default generator (``--preset calibrated``) fitted on them;
* ``paper``: the published method (``--preset paper``);
* ``spheres``: spheres (control: no shape);
* ``ellipsoids``: per real stone, the ellipsoid of its principal axes (same inertia ratios,
  scaled to its volume; control: shape without angularity or concavity).

Each specimen goes through the tests of ``grainshape.mechanics.run_test`` in each engine that
runs them; the table gives per test, engine and measure the mean ± s.d. over the seeds of every
set, the default generator's difference from the real stones with its standard error, whether
the default lies within the real stones' mean ± 2 s.d., and where the controls lie.

Every finished specimen and run is cached under ``--cache`` (a folder per specimen and per run;
a run is done when its ``mechanics.csv`` exists, a failure is kept as ``<run>.error.txt``), so an
interrupted study resumes where it stopped::

    nohup nice .venv/bin/python benchmarks/dem_equivalence.py --cache dem_study &
    .venv/bin/python benchmarks/dem_equivalence.py --cache dem_study --table-only

``--quick``: one seed per set, 60 grains, settle and repose in LIGGGHTS only (minutes; 60
grains are no shear specimen). ``--runs shear:liggghts``: only the shear runs (the repose runs
of a cache are kept and shown).
``--part K/N``: N processes side by side on one cache, each running its share.
"""

from __future__ import annotations

import argparse
import csv
import math
import sys
import time
import traceback
from pathlib import Path

import numpy as np

SETS = ("real", "default", "paper", "spheres", "ellipsoids")
GRADING = "sieve_mm,passing_percent\n31.5,0\n40,30\n50,70\n63,100\n"
#: (test, engine) pairs of the study, in the order they run on each specimen. The repose test
#: also measures the porosity and coordination of the column it deposits in the cylinder.
#: The shear test (direct shear at 10 and 30 kPa) runs in LIGGGHTS; LMGC90 at 300 grains takes
#: hours per run on this machine (docs/dem.md section 11): add
#: ``--runs repose:liggghts,shear:liggghts,settle:lmgc90,shear:lmgc90`` to include it.
RUNS = (("repose", "liggghts"), ("shear", "liggghts"))
#: The measures of the table per test (shear: the means over the normal stresses, and the
#: peak at each).
MEASURES = {"settle": ("porosity", "coordination"),
            "repose": ("angle_of_repose", "porosity", "coordination"),
            "shear": ("peak_friction_angle", "residual_friction_angle", "dilatancy_angle",
                      "peak_friction_angle_10kPa", "peak_friction_angle_30kPa")}


def ellipsoids(stones):
    """Per stone, an ellipsoid with the stone's principal moments' ratios and its volume."""
    import trimesh

    from grainshape.geometry import mass_properties
    from grainshape.mesh import TriangleMesh

    ico = trimesh.creation.icosphere(subdivisions=3)
    mp = mass_properties(stones)
    out = []
    for g, v, inertia in zip(stones, mp.volume, mp.inertia, strict=True):
        i1, i2, i3 = np.linalg.eigvalsh(np.asarray(inertia))       # ascending
        # solid ellipsoid: I_a = V (b^2 + c^2) / 5 ...; semi-axes a >= b >= c
        a2, b2, c2 = (5.0 / (2 * v)) * np.array([i2 + i3 - i1, i1 + i3 - i2, i1 + i2 - i3])
        axes = np.sqrt(np.maximum([a2, b2, c2], 1e-12 * a2))
        axes *= (3 * v / (4 * math.pi * np.prod(axes))) ** (1 / 3)
        out.append(TriangleMesh(ico.vertices * axes, ico.faces, name=f"ellipsoid_{g.name}",
                                unit=g.unit))
    return out


def spheres(unit):
    import trimesh

    from grainshape.mesh import TriangleMesh

    ico = trimesh.creation.icosphere(subdivisions=3)
    return [TriangleMesh(ico.vertices, ico.faces, name=f"sphere_{i}", unit=unit)
            for i in range(4)]


def make_specimen(cache: Path, name: str, seed: int, mass: float, analysis: Path,
                  stones) -> Path:
    from grainshape.commands import specimen
    from grainshape.generate import CALIBRATED_OPTIONS

    folder = cache / "specimens" / f"{name}_s{seed}"
    if (folder / "properties.csv").is_file():
        return folder
    grading = cache / "grading.csv"
    common = dict(output=folder, density=2700.0, mass=mass, seed=seed, fmt="stl")
    if name == "real":
        specimen(stones, grading, source="originals", **common)
    elif name == "ellipsoids":
        specimen(ellipsoids(stones), grading, source="originals", **common)
    elif name == "spheres":
        specimen(spheres(stones[0].unit), grading, source="originals", **common)
    elif name == "default":
        # the calibrated generator, fitted once and kept in the cache (the fit takes minutes)
        saved = cache / "default_generator.npz"
        if not saved.is_file():
            from grainshape.commands import open_model_generator

            open_model_generator(analysis, dict(CALIBRATED_OPTIONS)).save(saved)
        specimen(saved, grading, **common)
    else:                       # the published method, named: the analysis' default is calibrated
        specimen(analysis, grading, preset="paper", **common)
    return folder


def run_one(cache: Path, spec: Path, test: str, engine: str, seed: int, params: dict) -> Path:
    from grainshape.mechanics import run_test

    out = cache / "runs" / f"{spec.name}_{test}_{engine}"
    if (out / "mechanics.csv").is_file():
        return out
    error = out.with_name(out.name + ".error.txt")
    try:
        start = time.time()
        run_test(spec, test=test, engine=engine, seed=seed, output=out, parameters=params)
        with open(cache / "timings.csv", "a", encoding="utf-8") as handle:
            handle.write(f"{out.name},{time.time() - start:.1f}\n")
        error.unlink(missing_ok=True)
    except Exception as exc:            # one failed run is reported, the others go on
        error.write_text(f"{type(exc).__name__}: {exc}\n\n{traceback.format_exc()}")
        print(f"  FAILED {out.name}: {exc}", flush=True)
    return out


def collect(cache: Path, runs: str = "runs/*/mechanics.csv") -> dict:
    """``{(test, engine, measure): {set: [values over seeds]}}`` of the finished runs
    (``runs``: their ``mechanics.csv`` files under ``cache``, a glob pattern)."""
    data: dict = {}
    for path in sorted(cache.glob(runs)):
        name = path.parent.name.split("_s")[0]
        with open(path, newline="", encoding="utf-8") as handle:
            for row in csv.DictReader(handle):
                if row["measure"] in MEASURES.get(row["test"], ()):
                    key = (row["test"], row["engine"], row["measure"])
                    data.setdefault(key, {}).setdefault(name, []).append(float(row["value"]))
    return data


def _ms(v):
    v = np.asarray(v, dtype=float)
    sd = float(v.std(ddof=1)) if len(v) > 1 else float("nan")
    return float(v.mean()), sd, len(v)


def _where(by_set, s, mr, sr) -> str:
    """Where the mean of set ``s`` lies against the real stones' mean ``mr`` ± 2 s.d. ``sr``."""
    if s not in by_set or not math.isfinite(sr):
        return "-"
    m = _ms(by_set[s])[0]
    return "inside" if abs(m - mr) <= 2 * sr else ("above" if m > mr else "below")


def table(data: dict) -> str:
    lines = ["| test | engine | measure | " + " | ".join(SETS)
             + " | default - real | default in real ± 2 s.d. | spheres | ellipsoids |",
             "| --- | --- | --- |" + " ---: |" * len(SETS) + " ---: | --- | --- | --- |"]
    for (test, engine, measure), by_set in sorted(data.items()):
        cells = []
        for s in SETS:
            if s in by_set:
                m, sd, n = _ms(by_set[s])
                cells.append(f"{m:.3g} ± {sd:.2g} ({n})" if n > 1 else f"{m:.3g} (1)")
            else:
                cells.append("-")
        diff = band = sph = ell = "-"
        if "real" in by_set:
            mr, sr, nr = _ms(by_set["real"])

            if "default" in by_set:
                md, sd_, nd = _ms(by_set["default"])
                se = math.sqrt((sr ** 2 / nr if nr > 1 else 0) + (sd_ ** 2 / nd if nd > 1 else 0))
                diff = f"{md - mr:+.3g} ± {se:.2g}"
                band = _where(by_set, "default", mr, sr)
            sph, ell = (_where(by_set, s, mr, sr) for s in ("spheres", "ellipsoids"))
        lines.append(f"| {test} | {engine} | {measure} | " + " | ".join(cells)
                     + f" | {diff} | {band} | {sph} | {ell} |")
    return "\n".join(lines)


def figures(data: dict, cache: Path, stem: str = "dem_equivalence") -> list:
    """One figure per test and engine, ``<cache>/<stem>_<test>_<engine>.png``: every seed of
    every set a point, the sets side by side, the real stones' mean ± 2 s.d. shaded."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    out = []
    pairs = sorted({(t, e) for t, e, _ in data})
    for test, engine in pairs:
        keys = [k for k in sorted(data) if k[:2] == (test, engine)]
        fig, axes = plt.subplots(1, len(keys), figsize=(4.2 * len(keys), 3.6), squeeze=False)
        for ax, key in zip(axes[0], keys, strict=True):
            for i, s in enumerate(SETS):
                v = data[key].get(s, [])
                if v:
                    ax.plot(np.full(len(v), i) + np.linspace(-0.1, 0.1, len(v)), v, "o",
                            color=f"C{i}", alpha=0.6)
                    ax.errorbar(i + 0.25, np.mean(v), yerr=np.std(v, ddof=1) if len(v) > 1
                                else 0, fmt="s", color=f"C{i}", capsize=3)
            if "real" in data[key] and len(data[key]["real"]) > 1:
                mr, sr = np.mean(data[key]["real"]), np.std(data[key]["real"], ddof=1)
                ax.axhspan(mr - 2 * sr, mr + 2 * sr, color="C0", alpha=0.1,
                           label="real ± 2 s.d.")
                ax.legend(fontsize=8)
            ax.set_xticks(range(len(SETS)), SETS, rotation=30)
            ax.set_title(f"{key[2]}", fontsize=9)
        fig.suptitle(f"{test} in {engine}: each point one seed", fontsize=10)
        fig.tight_layout()
        path = cache / f"{stem}_{test}_{engine}.png"
        fig.savefig(path, dpi=110)
        plt.close(fig)
        out.append(path)
    return out


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--cache", type=Path, required=True, help="folder of the cached runs")
    ap.add_argument("--mass", type=float, default=42.0,
                    help="specimen mass, kg (42 kg of the 31.5/63 curve: 300 to 320 grains)")
    ap.add_argument("--seeds-main", type=int, default=5, help="seeds of real and default")
    ap.add_argument("--seeds-other", type=int, default=3, help="seeds of paper and controls")
    ap.add_argument("--runs", default=",".join(f"{t}:{e}" for t, e in RUNS),
                    help="test:engine pairs, in order")
    ap.add_argument("--quick", action="store_true",
                    help="one seed, 60 grains' mass (4 kg), repose and settle in LIGGGHTS")
    ap.add_argument("--table-only", action="store_true", help="only print the table")
    ap.add_argument("--sets", default=",".join(SETS),
                    help="the sets to run, in this order (the table shows every set cached)")
    ap.add_argument("--part", default="0/1", help="K/N: run the K-th of N shares of the "
                    "specimens (N processes side by side, one cache)")
    args = ap.parse_args(argv)
    cache = args.cache
    (cache / "runs").mkdir(parents=True, exist_ok=True)
    (cache / "grading.csv").write_text(GRADING)
    runs = [tuple(x.split(":")) for x in args.runs.split(",") if x]
    seeds = {"real": args.seeds_main, "default": args.seeds_main, "paper": args.seeds_other,
             "spheres": args.seeds_other, "ellipsoids": args.seeds_other}
    params: dict = {}
    if args.quick:
        seeds = dict.fromkeys(SETS, 1)
        args.mass = 4.0
        runs = [("repose", "liggghts"), ("settle", "liggghts")]
        params = {"clump_error": 0.3, "ke_stop": 1e-4}
    if not args.table_only:
        from grainshape import commands
        from grainshape.datasets import stones

        grains = stones()
        analysis = cache / "analysis"
        if not (analysis / "model.npz").is_file():
            commands.write_analysis(commands.analyze(grains, compare=False), analysis)
        start = time.time()
        part, parts = (int(x) for x in args.part.split("/"))
        # seed-major, then set, then test: every set gets its first seed before any set gets
        # more (an interrupted study has a table of every set), and the tests of one specimen
        # run one after the other (its clumps are built once)
        order = [x for x in args.sets.split(",") if x]
        unknown = sorted(set(order) - set(SETS))
        if unknown:
            ap.error(f"--sets: unknown set(s) {', '.join(unknown)} (known: {', '.join(SETS)})")
        k = -1
        for seed in range(max(seeds.values())):
            for name in order:
                if seed >= seeds[name]:
                    continue
                k += 1
                if k % parts != part:
                    continue
                spec = make_specimen(cache, name, seed, args.mass, analysis, grains)
                for test, engine in runs:
                    run_one(cache, spec, test, engine, seed, params)
                    print(f"{time.time() - start:7.0f} s  {test} {engine} {name} seed {seed}",
                          flush=True)
    data = collect(cache)
    text = table(data)
    (cache / "dem_equivalence.md").write_text(text + "\n")
    for p in figures(data, cache):
        print(f"figure: {p}")
    print(text)
    return 0


if __name__ == "__main__":
    sys.exit(main())
