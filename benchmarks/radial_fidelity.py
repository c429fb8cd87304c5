"""How faithful is the radial description of the 132 embedded stones? Prints three tables.

1. Direction sets: minimum separation, covering radius, normalised Riesz energy and weight
   spread of repulsion (B2) against the Fibonacci lattice, and the time to build the repulsion
   set from scratch (empty disk cache).
2. Two-stage path (rays on B1 = constant_step_for(4 M), interpolation onto B2) against the direct
   path (rays on B2): relative RMS difference of the radii per stone, and relative difference of
   the volume and area of the two radial meshes.
3. Fidelity of the radial mesh (direct path) against the original mesh: relative error of volume
   and area, median and max of |error| over all stones and over the star-shaped stones (no ray
   crossing twice), for M = 500, 2000, 10000; time to analyse the 132 stones.

Usage::

    .venv/bin/python benchmarks/radial_fidelity.py            # M = 500, 2000, 10000
    .venv/bin/python benchmarks/radial_fidelity.py --quick    # M = 500, 2000
"""

from __future__ import annotations

import argparse
import os
import sys
import tempfile
import time

import numpy as np


def _stones():
    from grainshape.datasets import stones

    return stones()


def _pct(x: float) -> str:
    return f"{100 * x:+.3f} %"


def _abs_stats(err: np.ndarray) -> str:
    a = np.abs(err)
    return f"{100 * np.median(a):7.3f} / {100 * np.max(a):7.3f}"


def direction_table(ms) -> list[str]:
    from grainshape.sphere import clear_memory_cache, fibonacci, quality, repulsion

    lines = ["", "1. Direction sets (angles in units of 1/sqrt(m); spread = max/min Voronoi "
                 "solid angle)",
             f"{'m':>6} {'set':<10} {'min sep':>8} {'covering':>9} {'2E/m^2':>10} "
             f"{'excess':>9} {'spread':>7} {'build s':>8}"]
    with tempfile.TemporaryDirectory() as cache:
        old = os.environ.get("GRAINSHAPE_CACHE")
        os.environ["GRAINSHAPE_CACHE"] = cache
        try:
            for m in ms:
                clear_memory_cache()
                t0 = time.perf_counter()
                rep = repulsion(m)
                build = time.perf_counter() - t0
                for name, ds, t in (("repulsion", rep, build), ("fibonacci", fibonacci(m), None)):
                    q = quality(ds)
                    s = np.sqrt(m)
                    lines.append(
                        f"{m:>6} {name:<10} {q.min_separation * s:8.3f} "
                        f"{q.covering_radius * s:9.3f} {q.riesz_energy:10.6f} "
                        f"{q.riesz_excess:9.5f} {q.weight_spread:7.3f} "
                        f"{'' if t is None else f'{t:8.2f}'}")
        finally:
            clear_memory_cache()
            if old is None:
                os.environ.pop("GRAINSHAPE_CACHE", None)
            else:
                os.environ["GRAINSHAPE_CACHE"] = old
    return lines


def _radial_va(ds):
    from grainshape.geometry import radial_properties

    p = radial_properties(ds.radii, ds.directions)
    return p.volume, p.area


def two_stage_table(grains, ms) -> list[str]:
    from grainshape.radial import build_dataset

    lines = ["", "2. Two-stage (B1 = constant_step_for(4 M) -> B2) vs direct (B2) path, "
                 "132 stones: median / max over stones of |relative difference| (%)",
             f"{'M':>6} {'B1 size':>8} {'radii RMS':>17} {'volume':>17} {'area':>17} "
             f"{'t two-stage':>12} {'t direct':>9}"]
    for m in ms:
        t0 = time.perf_counter()
        two = build_dataset(grains, directions=m, path="two-stage")
        t_two = time.perf_counter() - t0
        t0 = time.perf_counter()
        direct = build_dataset(grains, directions=m, path="direct")
        t_direct = time.perf_counter() - t0
        rms = np.sqrt(np.mean((two.radii - direct.radii) ** 2, axis=1)
                      / np.mean(direct.radii ** 2, axis=1))
        v2, a2 = _radial_va(two)
        vd, ad = _radial_va(direct)
        lines.append(f"{m:>6} {two.provenance['b1']['n']:>8} {_abs_stats(rms)} "
                     f"{_abs_stats(v2 / vd - 1)} {_abs_stats(a2 / ad - 1)} {t_two:12.2f} "
                     f"{t_direct:9.2f}   signed median vol {_pct(np.median(v2 / vd - 1))}, "
                     f"area {_pct(np.median(a2 / ad - 1))}")
    return lines


def fidelity_table(grains, ms) -> list[str]:
    from grainshape.radial import build_dataset

    sets = {m: build_dataset(grains, directions=m, path="direct") for m in ms}
    finest = sets[max(ms)]
    star = finest.non_star_fraction == 0
    lines = ["", "3. Radial mesh (direct path) vs original mesh: relative error of volume and area,"
                 " median / max of |error| (%) and median signed error",
             f"   'star' = the {int(star.sum())} stones without any ray crossing twice on "
             f"M = {max(ms)} directions",
             f"{'M':>6} {'set':<5} {'n':>4} {'volume |err|':>17} {'med vol':>10} "
             f"{'area |err|':>17} {'med area':>10} {'non-star dirs':>13}"]
    for m in ms:
        ds = sets[m]
        v, a = _radial_va(ds)
        ev = v / ds.properties["volume"] - 1
        ea = a / ds.properties["area"] - 1
        for name, sel in (("all", np.ones(len(ds), dtype=bool)), ("star", star)):
            if not sel.any():
                lines.append(f"{m:>6} {name:<5} {0:>4}  (none)")
                continue
            lines.append(
                f"{m:>6} {name:<5} {int(sel.sum()):>4} {_abs_stats(ev[sel])} "
                f"{_pct(np.median(ev[sel])):>10} {_abs_stats(ea[sel])} "
                f"{_pct(np.median(ea[sel])):>10} {100 * np.mean(ds.non_star_fraction[sel]):12.3f}%")
    return lines


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="M = 500 and 2000 only")
    args = parser.parse_args(argv)
    ms = (500, 2000) if args.quick else (500, 2000, 10000)
    from grainshape.radial._rays import _embree_available

    t0 = time.perf_counter()
    grains = _stones()
    out = [f"grainshape radial fidelity: {len(grains)} stones, ray engine "
           f"{'embree' if _embree_available() else 'numpy'}, "
           f"stones loaded in {time.perf_counter() - t0:.2f} s"]
    out += direction_table(ms)
    out += two_stage_table(grains, ms)
    out += fidelity_table(grains, ms)
    sys.stdout.write("\n".join(out) + "\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
