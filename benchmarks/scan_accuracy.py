"""Accuracy and speed of grainshape's reading of real scans (docs/scans.md).

Realistic scans of the embedded stones (grainshape.scan.simulate_scan: 30 000 points with uneven
density, noise along the normal, stray points, floor, missing bottom, holes, debris; or open
scanner meshes with holes, a missing bottom, debris and non-manifold fins) are written as binary
PLY files with normals and colours, read back with grainshape.io.load_scan, and measured against
the clean stone mesh: volume, area, sphericity, convexity, principal axes (largest angle between
corresponding axes). Per scenario the table gives median / 95th percentile / max of |error|
over the stones, and the share of stones meeting each target (volume 1 %, area 3 %, sphericity
2 %, convexity 2 %, axes 2 degrees).

Usage::

    nice .venv/bin/python benchmarks/scan_accuracy.py                 # every 4th stone (33)
    nice .venv/bin/python benchmarks/scan_accuracy.py --every 1       # all 132 stones
    nice .venv/bin/python benchmarks/scan_accuracy.py --scenarios noise-0.2,mesh-all
    nice .venv/bin/python benchmarks/scan_accuracy.py --speed         # the speed rows only
    nice .venv/bin/python benchmarks/scan_accuracy.py --s3            # S3 only (1 core)
    nice .venv/bin/python benchmarks/scan_accuracy.py --scenarios concave-scanner-vertices --worst 5
    nice .venv/bin/python benchmarks/scan_accuracy.py --scenarios concave-noise-0.2 --stones 54,60

Speed rows: S1, one 30 000-point PLY cloud (0.5 % noise, 1 % stray points, normals) to a measured
grain (load_scan + descriptors) on one core (BLAS limited to one thread), median of 5 runs;
S2, a batch of 8 such files with load_grains, --jobs 1 and 2; S3, a 40 000-point cloud (the issue's
target: at most 2 s on one core); S4, a 40 000-point cloud of a concave stone (implicit surface);
S5, the 27 000-point vertex set of a concave stone (no radial fit: the implicit
surface). S3, S4 and S5 are pinned to one core and give their cpu times beside the wall times.
The ``concave-*`` scenarios run on the stones that are not star-shaped about their centroid
(:func:`concave_stones`: 42 of the 132 on 2562 directions), whatever ``--every`` says; their targets
(issue 21: volume 2 %, area 5 %, sphericity 3 %) are printed beside.
"""

from __future__ import annotations

import argparse
import os
import statistics
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))

from _harness import blas_threads, environment  # noqa: E402

TARGETS = {"volume": 1.0, "area": 3.0, "sphericity": 2.0, "convexity": 2.0, "axes": 2.0}

#: scenario name -> (simulate_scan keyword arguments, load_scan keyword arguments)
SCENARIOS = {
    "star-noise-0.2": (dict(noise=0.002), dict(surface="star")),
    "star-noise-0.5": (dict(noise=0.005), dict(surface="star")),
    "noise-0.2": (dict(noise=0.002), {}),
    "noise-0.5": (dict(noise=0.005), {}),
    "noise-1": (dict(noise=0.01), {}),
    "outliers-1": (dict(noise=0.005, outliers=0.01), {}),
    "noisy-normals": (dict(noise=0.005, normals="noisy"), {}),
    "no-normals": (dict(noise=0.005, normals=None), {}),
    "floor": (dict(noise=0.005, floor=True), {}),
    "bottom-3": (dict(noise=0.005, floor=True, cut=0.03), {}),
    "holes": (dict(noise=0.005, holes=20, hole_size=0.002), {}),
    "debris": (dict(noise=0.005, debris=3), {}),
    "points-all": (dict(noise=0.005, outliers=0.01, floor=True, cut=0.03, holes=20, debris=3,
                        normals=None), {}),
    "mesh-holes": (dict(kind="mesh", noise=0.0, holes=60, hole_size=0.0005), {}),
    "mesh-bottom-5": (dict(kind="mesh", noise=0.0, cut=0.05), {}),
    "mesh-debris-nonmanifold": (dict(kind="mesh", noise=0.0, debris=3, nonmanifold=10), {}),
    "mesh-all": (dict(kind="mesh", noise=0.0, cut=0.05, holes=40, hole_size=0.0005, debris=3,
                      nonmanifold=10), {}),
    "mesh-noisy-fit": (dict(kind="mesh", noise=0.005, cut=0.03, holes=20, hole_size=0.0005),
                       dict(surface="fit")),
    # uneven sampling: vertex sets of unevenly refined stones (level 0: a triangle's 3 corners
    # only), as a scanner mesh's vertices saved as points; density gradients of 50
    "vertices-0-3": (dict(kind="vertices", levels=(0, 3), noise=0.0, normals=None), {}),
    "vertices-1-4": (dict(kind="vertices", levels=(1, 4), noise=0.0, normals=None), {}),
    "vertices-0-3-noise-0.2": (dict(kind="vertices", levels=(0, 3), noise=0.002, normals=None),
                               {}),
    "vertices-1-4-noise-0.2": (dict(kind="vertices", levels=(1, 4), noise=0.002, normals=None),
                               {}),
    # the vertex set of a decimated scanner mesh: most of the surface in large flat triangles
    # (the stone's own, halved twice), a small part refined 256 times; spacing varying 30 to 45
    # times between its 5th and 95th percentiles, 20 000 to 30 000 points
    "scanner-vertices": (dict(kind="vertices", vertex_base=2, levels=(0, 4), refine_power=25.0,
                              noise=0.0, normals=None), {}),
    "scanner-vertices-noise-0.2": (dict(kind="vertices", vertex_base=2, levels=(0, 4),
                                        refine_power=25.0, noise=0.002, normals=None), {}),
    "density-50": (dict(noise=0.005, density_ratio=50.0), {}),
    # the stones that are not star-shaped about their centroid (CONCAVE_STONES)
    "concave-noise-0.2": (dict(noise=0.002), {}),
    "concave-noise-0.5": (dict(noise=0.005, outliers=0.01, normals=None), {}),
    "concave-vertices-0-3-noise-0.2": (dict(kind="vertices", levels=(0, 3), noise=0.002,
                                            normals=None), {}),
    "concave-scanner-vertices": (dict(kind="vertices", vertex_base=2, levels=(0, 4),
                                      refine_power=25.0, noise=0.0, normals=None), {}),
}


def concave_stones() -> list[int]:
    """The embedded stones with some direction (of 2562 Fibonacci ones) crossing the surface twice."""
    from grainshape.datasets import stones
    from grainshape.geometry import mass_properties
    from grainshape.radial import cast_radii
    from grainshape.sphere import fibonacci

    u = np.asarray(getattr(fibonacci(2562), "directions", fibonacci(2562)))
    return [i for i, m in enumerate(stones())
            if cast_radii(m, u, origin=mass_properties(m).centroid[0]).non_star_fraction > 0]


def _axes_angle(a, b) -> float:
    from grainshape.geometry import principal_frame

    ra, rb = principal_frame(a).rotation, principal_frame(b).rotation
    cos = np.abs(np.einsum("ij,ij->i", ra, rb)).clip(0, 1)
    return float(np.degrees(np.arccos(cos)).max())


def _errors(mesh, truth, truth_table) -> dict[str, float]:
    from grainshape.geometry import descriptors

    t = descriptors([mesh]).table()
    signed = {k: 100.0 * (t[k][0] / truth_table[k][0] - 1.0)
              for k in ("volume", "area", "sphericity", "convexity")}
    out = {k: abs(v) for k, v in signed.items()}
    out["axes"] = _axes_angle(mesh, truth)
    out["signed"] = signed
    return out


def run_scenario(name, indices, folder, seed=0, only=None):
    """Per-stone rows (the errors, the stone's name, the surface used and why), the refusals,
    the times and the surfaces of one scenario; ``only``: these stone indices alone."""
    if name.startswith("concave"):
        indices = concave_stones()
    if only is not None:
        indices = [i for i in indices if i in only]
    from grainshape.datasets import stones
    from grainshape.errors import GrainshapeError
    from grainshape.geometry import descriptors
    from grainshape.io import load_scan
    from grainshape.scan import simulate_scan, write_scan_ply

    sim, load = SCENARIOS[name]
    rows, refused, times, surfaces = [], [], [], set()
    for i in indices:  # one scan per stone
        truth = stones()[i]
        scan = simulate_scan(truth, rng=seed + i, **sim)
        path = write_scan_ply(scan, Path(folder) / f"{name}_{i}.ply")
        t0 = time.perf_counter()
        try:
            mesh, rep = load_scan(path, unit="cm", **load)
        except GrainshapeError as exc:
            refused.append(f"{truth.name}: {exc.problem if hasattr(exc, 'problem') else exc}")
            continue
        times.append(time.perf_counter() - t0)
        surfaces.add(rep.surface)
        rows.append(_errors(mesh, truth, descriptors([truth]).table()))
        rows[-1].update(stone=truth.name, surface=rep.surface, reason=rep.surface_reason,
                        seconds=times[-1])
        os.unlink(path)
    return rows, refused, times, surfaces


#: issue 21's targets on every grain (volume 2 %, area 5 %, sphericity 3 %)
GRAIN_TARGETS = {"volume": 2.0, "area": 5.0, "sphericity": 3.0}


def worst_rows(name, rows, n) -> list[str]:
    """The ``n`` stones of a scenario farthest from issue 21's per-grain targets (largest
    error / target), one line each: signed errors (%; axes in degrees), surface, reason,
    seconds."""
    def badness(r):
        return max(r[k] / t for k, t in GRAIN_TARGETS.items())

    out = []
    for r in sorted(rows, key=badness, reverse=True)[:n]:
        flag = " OUTSIDE" if badness(r) > 1 else ""
        e = r["signed"]
        out.append(f"  {name} {r['stone']}: volume {e['volume']:+.2f} area {e['area']:+.2f} "
                   f"sphericity {e['sphericity']:+.2f} convexity {e['convexity']:+.2f} axes "
                   f"{r['axes']:.2f} | {r['surface']} {r['seconds']:.1f} s{flag} | "
                   f"{r['reason']}")
    return out


def summarize(name, rows, refused, times, surfaces, n) -> list[str]:
    n = len(rows) + len(refused)
    cells = [name, f"{len(rows)}/{n}", ",".join(sorted(surfaces))]
    for k, target in TARGETS.items():
        e = np.array([r[k] for r in rows]) if rows else np.array([np.nan])
        cells.append(f"{np.median(e):.2f} / {np.percentile(e, 95):.2f} / {e.max():.2f} "
                     f"({100 * np.mean(e <= target):.0f} %)")
    cells.append(f"{statistics.median(times):.2f}" if times else "")
    return cells


def _pinned_row(row, work, wall, cpu, load, target=2.0) -> str:
    """One speed row: wall and cpu times of the runs on one core, and the load beside them."""
    mw, mcpu = statistics.median(wall), statistics.median(cpu)
    if mw <= target:
        verdict = "met"
    elif mcpu > target:
        verdict = f"NOT met (cpu {mcpu:.2f} s > {target:g} s)"
    else:
        verdict = (f"met in cpu time; wall {mw / mcpu:.1f} x cpu: the core is shared (load "
                   f"{load:.1f} on {os.cpu_count()} cores)")
    return (f"| {row} | {work}, pinned to 1 core | wall {mw:.2f} s (runs "
            f"{', '.join(f'{x:.2f}' for x in wall)}); cpu {mcpu:.2f} s (runs "
            f"{', '.join(f'{x:.2f}' for x in cpu)}) | <= {target:g} s | {verdict} |")


def _pinned(fn, runs=5):
    """``fn()`` after one warm-up run, ``runs`` times on one core (as ``taskset -c N``: the
    process cannot use a second one): wall times, cpu times, the load average before, and the
    last result."""
    cores = os.sched_getaffinity(0) if hasattr(os, "sched_getaffinity") else None
    if cores:
        os.sched_setaffinity(0, {min(cores)})
    load = os.getloadavg()[0] if hasattr(os, "getloadavg") else float("nan")
    wall, cpu = [], []
    try:
        out = fn()
        for _ in range(runs):
            t0, c0 = time.perf_counter(), time.process_time()
            out = fn()
            wall.append(time.perf_counter() - t0)
            cpu.append(time.process_time() - c0)
    finally:
        if cores:
            os.sched_setaffinity(0, cores)
    return wall, cpu, load, out


def speed_rows(folder, only_s3=False) -> list[str]:
    from grainshape.datasets import stones
    from grainshape.geometry import descriptors
    from grainshape.io import load_grains, load_scan
    from grainshape.scan import simulate_scan, write_scan_ply

    st = stones()
    paths = [write_scan_ply(simulate_scan(st[i], noise=0.005, outliers=0.01, rng=i),
                            Path(folder) / f"speed_{i}.ply") for i in range(8)]
    big_path = write_scan_ply(simulate_scan(st[8], n_points=40_000, noise=0.005, outliers=0.01,
                                            rng=8), Path(folder) / "speed_40k.ply")
    concave_path = write_scan_ply(simulate_scan(st[54], n_points=40_000, noise=0.005, rng=54),
                                  Path(folder) / "speed_concave.ply")
    vertex_path = write_scan_ply(simulate_scan(st[54], kind="vertices", levels=(1, 4), noise=0.0,
                                               normals=None, rng=54),
                                 Path(folder) / "speed_concave_vertices.ply")
    out = []

    def measured(path):
        def run():
            mesh, rep = load_scan(path, unit="cm")
            descriptors([mesh])
            return rep
        return run

    with blas_threads(1):
        wall, cpu, load, rep = _pinned(measured(big_path))
        out.append(_pinned_row("S3", "one 40 400-point PLY cloud (0.5 % noise, 1 % stray, "
                               f"normals) -> measured grain ({rep.surface})", wall, cpu, load))
        if only_s3:
            return out
        wall, cpu, load, rep = _pinned(measured(concave_path))
        assert rep.surface == "implicit", rep
        out.append(_pinned_row("S4", "one 40 000-point PLY cloud of a concave stone (stone_054, "
                               "0.5 % noise, normals) -> measured grain (implicit surface)", wall,
                               cpu, load))
        wall, cpu, load, rep = _pinned(measured(vertex_path))
        assert rep.surface == "implicit", rep
        out.append(_pinned_row("S5", "the 27 000-point vertex set of stone_054 refined unevenly "
                               "(no normals, no radial fit: the implicit surface) -> "
                               "measured grain", wall, cpu, load))
        t = []
        one = measured(paths[0])
        one()  # warm-up: imports, the direction spheres
        for _ in range(5):
            t0 = time.perf_counter()
            one()
            t.append(time.perf_counter() - t0)
    med = statistics.median(t)
    out.append(f"| S1 | one 30 300-point PLY cloud (0.5 % noise, 1 % stray, normals) -> measured "
               f"grain, BLAS on 1 thread | {med:.2f} s wall (runs "
               f"{', '.join(f'{x:.2f}' for x in t)}) | < 2 s | {'met' if med < 2 else 'NOT met'} |")
    for jobs in (1, 2):
        t0 = time.perf_counter()
        res = load_grains(paths, unit="cm", jobs=jobs)
        dt = time.perf_counter() - t0
        assert len(res.grains) == 8
        out.append(f"| S2 | batch of 8 such files, load_grains --jobs {jobs} | {dt:.2f} s "
                   f"({dt / 8:.2f} s per file) | | |")
    return out


def bottom_sweep(indices, folder) -> list[str]:
    from grainshape.datasets import stones
    from grainshape.geometry import descriptors
    from grainshape.io import load_scan
    from grainshape.scan import simulate_scan, write_scan_ply

    out = []
    for cut in (0.02, 0.05, 0.08, 0.10, 0.15, 0.20):
        ev, ea, filled = [], [], []
        for i in indices:
            truth = stones()[i]
            path = write_scan_ply(simulate_scan(truth, kind="mesh", noise=0.0, cut=cut, rng=i),
                                  Path(folder) / f"cut_{i}.ply")
            mesh, rep = load_scan(path, max_hole=1.0)
            t, m = descriptors([truth]).table(), descriptors([mesh]).table()
            ev.append(100 * abs(m["volume"][0] / t["volume"][0] - 1))
            ea.append(100 * abs(m["area"][0] / t["area"][0] - 1))
            filled.append(rep.filled_fraction)
        ev, ea = np.array(ev), np.array(ea)
        out.append(f"| {100 * cut:g} % | {100 * np.median(filled):.1f} % | {np.median(ev):.2f} / "
                   f"{np.percentile(ev, 95):.2f} / {ev.max():.2f} ({100 * np.mean(ev <= 1):.0f} %) | "
                   f"{np.median(ea):.2f} / {np.percentile(ea, 95):.2f} / {ea.max():.2f} |")
    return out


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--every", type=int, default=4, help="use every N-th stone (default 4: 33)")
    ap.add_argument("--scenarios", default=",".join(SCENARIOS),
                    help="comma-separated scenario names (default all)")
    ap.add_argument("--speed", action="store_true", help="only the speed rows")
    ap.add_argument("--s3", action="store_true",
                    help="only the S3 speed row (40 000 points, pinned to one core)")
    ap.add_argument("--worst", type=int, default=0, metavar="N",
                    help="also list the N stones of each scenario farthest from issue 21's "
                         "per-grain targets (their errors, surface and reason); -1: all")
    ap.add_argument("--stones", default="",
                    help="comma-separated stone indices: run these alone (with --scenarios)")
    ap.add_argument("--bottom-sweep", action="store_true",
                    help="only the missing-bottom sweep of meshes (the --max-hole default)")
    args = ap.parse_args(argv)
    for line in environment():
        print(line)
    with tempfile.TemporaryDirectory() as folder:
        if args.speed or args.s3:
            print("\n| row | work | time | target | |\n|---|---|---|---|---|")
            for line in speed_rows(folder, only_s3=args.s3):
                print(line, flush=True)
            return 0
        indices = list(range(0, 132, args.every))
        if args.bottom_sweep:
            print(f"\nmissing bottom of open meshes, re-surfaced, {len(indices)} stones: |volume "
                  "error| % median / 95th percentile / max (share within 1 %)\n")
            print("| cap cut (share of the area) | filled (median) | volume | area |\n|---|---|---|---|")
            for line in bottom_sweep(indices, folder):
                print(line, flush=True)
            return 0
        print(f"\nstones: every {args.every}th of the 132 ({len(indices)}); cells: median / 95th "
              "percentile / max of |error| (% or degrees), (share of stones within the target)\n")
        head = ["scenario", "read", "surface"] + [f"{k} ({v:g}{'°' if k == 'axes' else ' %'})"
                                                 for k, v in TARGETS.items()] + ["s / grain"]
        print("| " + " | ".join(head) + " |")
        print("|" + "---|" * len(head))
        refusals, worst = [], []
        only = {int(x) for x in args.stones.split(",") if x.strip()} or None
        for name in args.scenarios.split(","):
            rows, refused, times, surfaces = run_scenario(name.strip(), indices, folder,
                                                          only=only)
            print("| " + " | ".join(summarize(name, rows, refused, times, surfaces,
                                              len(indices))) + " |", flush=True)
            refusals += [f"{name}: {r}" for r in refused]
            if args.worst:
                worst += worst_rows(name, rows, len(rows) if args.worst < 0 else args.worst)
        if worst:
            print("\nper stone, farthest from the per-grain targets (volume 2 %, area 5 %, "
                  "sphericity 3 %) first:")
            for line in worst:
                print(line)
        if refusals:
            print("\nrefused:")
            for r in refusals:
                print(f"  {r}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
