"""Generated grains against the ORIGINAL scanned stones: the goal table of issue 10, and the routes.

The goal table compares generated grains with the exact descriptors of the 132 original meshes
(not with their radial approximation): two-sample KS statistic D and p-value for the eight
descriptors (volume, area, mean radius, elongation, flatness, sphericity, convexity and the
angularity of docs/architecture.md) at 1000 and 10,000 generated grains, and on held-out stones
(shape model and generator fitted on a random 2/3 of the stones, 1000 generated grains compared
with the 44 originals of the remaining third, which the fit never saw). Beside each, the
comparison with the real grains' radial meshes (like for like, what `validate` used to print
first).

Angularity costs about 0.05 s per grain at 500 directions and 0.15 s at 10,000 (it resamples
each surface): it is computed on the first ``--angularity-subset`` grains of a set (default 2000)
and the table says so; the seven others on every grain.

Usage::

    .venv/bin/python benchmarks/original_match.py                      # the paper's method, 500 dirs
    .venv/bin/python benchmarks/original_match.py --directions 10000 --path direct \
        --option normalize=mean_radius --option transform=log --option energy=0.99
    .venv/bin/python benchmarks/original_match.py --routes             # the route table (1000 grains)
    .venv/bin/python benchmarks/original_match.py --dem 1000 --csv dem_view.csv  # hulls, 16/32/64 vertices

Intermediate results are cached in ``--cache`` (default /tmp/grainshape-original-match): a rerun
prints the table at once; delete the folder to recompute. Run it with ``nice``: the 10,000-grain
set at 10,000 directions takes about half an hour on a busy 2-core machine.
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path
from types import SimpleNamespace

import numpy as np
from _harness import Cache

SEVEN = ("volume", "area", "mean_radius", "elongation", "flatness", "sphericity", "convexity")
EIGHT = SEVEN + ("angularity",)

#: The routes measured (label, directions, path, generator options); one row each.
ROUTES = (
    ("paper (published method)", 500, "two-stage", {}),
    ("recommended preset", 500, "two-stage",
     {"normalize": "mean_radius", "transform": "log", "energy": 0.975}),
    ("direct path, paper", 500, "direct", {}),
    ("direct path, mean_radius + log", 500, "direct",
     {"normalize": "mean_radius", "transform": "log"}),
    ("2000 dirs, paper", 2000, "direct", {}),
    ("2000 dirs, mean_radius + log, energy 0.99", 2000, "direct",
     {"normalize": "mean_radius", "transform": "log", "energy": 0.99}),
    ("5000 dirs, mean_radius + log, 75 modes", 5000, "direct",
     {"normalize": "mean_radius", "transform": "log", "n_modes": 75}),
    ("10000 dirs, paper", 10000, "direct", {}),
    ("10000 dirs, recommended preset", 10000, "direct",
     {"normalize": "mean_radius", "transform": "log", "energy": 0.975}),
    ("10000 dirs, mean_radius + log, 66 modes", 10000, "direct",
     {"normalize": "mean_radius", "transform": "log", "n_modes": 66}),
    ("10000 dirs, mean_radius + log, energy 0.99 (75 modes)", 10000, "direct",
     {"normalize": "mean_radius", "transform": "log", "energy": 0.99}),
    ("10000 dirs, mean_radius + log, all modes", 10000, "direct",
     {"normalize": "mean_radius", "transform": "log"}),
    ("paper, calibrated (convexity, sphericity)", 500, "two-stage",
     {"calibrate": ("convexity", "sphericity")}),
    ("10000 dirs, mean_radius + log, energy 0.99, calibrated (convexity, sphericity)", 10000,
     "direct", {"normalize": "mean_radius", "transform": "log", "energy": 0.99,
                "calibrate": ("convexity", "sphericity")}),
)


def original_table(cache: Cache) -> dict:
    """Exact descriptors of the original meshes, angularity included."""
    from grainshape.datasets import stones
    from grainshape.geometry import angularity

    def compute():
        ds = dataset(cache, 500, "two-stage")
        t = {k: np.asarray(ds.properties[k], dtype=float) for k in SEVEN}
        t["angularity"] = angularity(stones())
        return t

    return cache.get("originals", compute)


def dataset(cache: Cache, m: int, path: str):
    from grainshape.datasets import stones
    from grainshape.radial import build_dataset

    return cache.get(f"dataset {m} {path}",
                     lambda: build_dataset(stones(), directions=m, path=path))


def measure(radii: np.ndarray, directions, n_angularity: int | None) -> dict:
    """The eight descriptors of radial meshes (angularity on the first ``n_angularity``)."""
    from grainshape.geometry import angularity, radial_properties
    from grainshape.radial import radial_mesh

    t = radial_properties(radii, directions, descriptors=SEVEN).table()
    out = {k: np.asarray(t[k], dtype=float) for k in SEVEN}
    n = len(radii) if n_angularity is None else min(n_angularity, len(radii))
    out["angularity"] = angularity([radial_mesh(r, directions) for r in radii[:n]])
    return out


def generated_table(cache: Cache, m: int, path: str, options: dict, n: int, seed: int,
                    n_angularity: int, train=None) -> tuple[dict, int]:
    """Descriptors of ``n`` grains generated from the model of the stones ``train`` (all)."""
    from grainshape.generate import GrainGenerator
    from grainshape.pod import ShapeModel

    key = f"gen {m} {path} {sorted(options.items())} {n} {seed} {n_angularity} " \
          f"{None if train is None else list(train)}"

    def compute():
        ds = dataset(cache, m, path)
        radii = np.asarray(ds.radii)
        data = ds if train is None else SimpleNamespace(
            radii=radii[train], directions=ds.directions,
            names=tuple(ds.names[i] for i in train), unit=ds.unit, provenance={})
        model = ShapeModel().fit(data)
        opts = dict(options)
        if train is not None and opts.get("n_modes") is not None:
            opts["n_modes"] = min(opts["n_modes"], len(train) - 1)
        reference = None
        if opts.get("calibrate"):   # the training grains' ORIGINAL descriptors
            rows = slice(None) if train is None else np.asarray(train)
            reference = {k: np.asarray(ds.properties[k], dtype=float)[rows]
                         for k in opts["calibrate"]}
        gen = GrainGenerator(**opts).fit(model, reference=reference)
        if reference is not None:
            print(f"calibration on {opts['calibrate']}: acceptance "
                  f"{gen.calibration_.acceptance:.3f}", flush=True)
        parts = []
        done = 0
        for chunk in gen.sample_iter(n, seed, chunk=1000):
            parts.append(measure(np.asarray(chunk.radii), ds.directions,
                                 max(0, n_angularity - done)))
            done += len(chunk)
        table = {k: np.concatenate([p[k] for p in parts]) for k in EIGHT}
        return table, gen.n_modes_

    table, k = cache.get(key, compute)
    if k is None:   # cached by a first version of this script
        k = _n_modes(cache, m, path, options, train)
    return table, k


def _n_modes(cache: Cache, m: int, path: str, options: dict, train) -> int:
    from grainshape.generate import GrainGenerator
    from grainshape.pod import ShapeModel

    ds = dataset(cache, m, path)
    data = ds if train is None else SimpleNamespace(
        radii=np.asarray(ds.radii)[train], directions=ds.directions,
        names=tuple(ds.names[i] for i in train), unit=ds.unit, provenance={})
    opts = dict(options)
    if train is not None and opts.get("n_modes") is not None:
        opts["n_modes"] = min(opts["n_modes"], len(train) - 1)
    return GrainGenerator(**opts).fit(ShapeModel().fit(data)).n_modes_


def ks(ref: dict, other: dict) -> dict:
    from scipy.stats import ks_2samp

    out = {}
    for k in EIGHT:
        a, b = np.asarray(ref[k]), np.asarray(other[k])
        r = ks_2samp(a[np.isfinite(a)], b[np.isfinite(b)])
        out[k] = (float(r.statistic), float(r.pvalue), float(np.median(b)), int(np.isfinite(b).sum()))
    return out


def split(n: int, seed: int = 0) -> tuple[np.ndarray, np.ndarray]:
    """The held-out split: a random third of the stones (test) and the rest (train)."""
    perm = np.random.default_rng(seed).permutation(n)
    n_test = int(round(n / 3))
    return np.sort(perm[n_test:]), np.sort(perm[:n_test])


def heldout_name(split_seed: int) -> str:
    """The set name of the held-out check on split ``split_seed`` (0: the goal table's own)."""
    return "held-out" if split_seed == 0 else f"held-out s{split_seed}"


def goal(cache: Cache, m: int, path: str, options: dict, sizes, n_angularity: int,
         heldout: int, split_seeds=(0,)) -> dict:
    orig = original_table(cache)
    ds = dataset(cache, m, path)
    real_radial = cache.get(f"real radial {m} {path}",
                            lambda: measure(np.asarray(ds.radii), ds.directions, None))
    result = {"originals_median": {k: float(np.median(v)) for k, v in orig.items()}, "sets": {}}
    for i, n in enumerate(sizes):
        t0 = time.perf_counter()
        table, k = generated_table(cache, m, path, options, n, 1 + i, n_angularity)
        result["sets"][str(n)] = {"n_modes": k, "vs_original": ks(orig, table),
                                  "vs_radial": ks(real_radial, table),
                                  "seconds": time.perf_counter() - t0}
    for split_seed in split_seeds if heldout else ():
        train, test = split(len(ds.radii), split_seed)
        table, k = generated_table(cache, m, path, options, heldout, 99, n_angularity,
                                   train=train)
        test_orig = {key: np.asarray(v)[test] for key, v in orig.items()}
        test_rad = {key: np.asarray(v)[test] for key, v in real_radial.items()}
        train_orig = {key: np.asarray(v)[train] for key, v in orig.items()}
        result["sets"][heldout_name(split_seed)] = {"n_modes": k, "vs_original": ks(test_orig, table),
                                      "vs_radial": ks(test_rad, table),
                                      "reference": ks(test_orig, train_orig),
                                      "oracle": oracle(train_orig, test_orig, heldout)}
    result["real_radial_vs_original"] = ks(orig, real_radial)
    return result


def oracle(train: dict, test: dict, n: int, repeats: int = 20, seed: int = 0) -> dict:
    """KS p of the perfect generator of the training grains against the held-out ones.

    The "oracle" reproduces the training originals' distribution exactly: ``n`` draws with
    replacement from the training grains' own descriptor values, compared with the held-out
    originals (median p over ``repeats`` draws). No generator fitted on the training grains can
    be expected to do better; when the oracle fails a descriptor, the split itself does (the
    training and held-out stones differ by chance), not the generator.
    """
    from scipy.stats import ks_2samp

    rng = np.random.default_rng(seed)
    out = {}
    for k in EIGHT:
        a, b = np.asarray(train[k]), np.asarray(test[k])
        a, b = a[np.isfinite(a)], b[np.isfinite(b)]
        out[k] = float(np.median([ks_2samp(rng.choice(a, n), b).pvalue for _ in range(repeats)]))
    return out


def oracle_splits(cache: Cache, splits: int, n: int = 1000) -> None:
    """The oracle on the held-out split of seeds 0 .. ``splits - 1``: can a perfect generator of
    the training two thirds pass all eight descriptors against the held-out third?"""
    orig = original_table(cache)
    total = len(orig["volume"])
    print(f"\nOracle (the training originals resampled, {n} draws) against the held-out third, "
          "KS p per split seed:")
    print("| split | " + " | ".join(k[:5] for k in EIGHT) + " | min |")
    print("|" + "---|" * (len(EIGHT) + 2))
    attainable = []
    for seed in range(splits):
        train, test = split(total, seed)
        o = oracle({k: np.asarray(v)[train] for k, v in orig.items()},
                   {k: np.asarray(v)[test] for k, v in orig.items()}, n)
        print(f"| {seed} | " + " | ".join(_fmt_p(o[k]) for k in EIGHT)
              + f" | {_fmt_p(min(o.values()))} |")
        if min(o.values()) >= 0.05:
            attainable.append(seed)
    print(f"the oracle passes all eight on {len(attainable)} of {splits} splits: "
          f"{', '.join(map(str, attainable)) or 'none'} (--split-seeds runs the generator there)")


def _fmt_p(p: float) -> str:
    return f"{p:.2g}" if p < 0.01 else f"{p:.2f}"


def print_goal(result: dict, label: str, n_angularity: int) -> None:
    sets = result["sets"]
    names = list(sets)
    print(f"\nGoal table: {label}")
    print("KS D / p of generated grains against the 132 ORIGINAL meshes (exact descriptors), "
          "held-out: fitted on 88 stones, compared with the 44 others; beside: against the real "
          f"grains' radial meshes. Angularity on the first {n_angularity} grains of a set.")
    head = ["descriptor", "original median"]
    for s in names:
        head += [f"{s}: D", f"{s}: p", f"{s}: median"]
    head += [f"radial p ({s})" for s in names]
    rows = []
    for k in EIGHT:
        row = [k, f"{result['originals_median'][k]:.4g}"]
        for s in names:
            d, p, med, _ = sets[s]["vs_original"][k]
            row += [f"{d:.3f}", _fmt_p(p), f"{med:.4g}"]
        row += [_fmt_p(sets[s]["vs_radial"][k][1]) for s in names]
        rows.append(row)
    print("| " + " | ".join(head) + " |")
    print("|" + "---|" * len(head))
    for r in rows:
        print("| " + " | ".join(r) + " |")
    ks_ = ", ".join(f"{s}: {sets[s]['n_modes']}" for s in names)
    print(f"modes generated: {ks_}")
    held = [s for s in names if "oracle" in sets[s]]
    for s in held:
        ref = sets[s]["reference"]
        print(f"{s}: reference, real 88 vs real 44 originals: min p "
              f"{min(v[1] for v in ref.values()):.2f}, mean D {np.mean([v[0] for v in ref.values()]):.3f}")
        orc = sets[s]["oracle"]
        print(f"{s}: oracle, the training originals resampled (a perfect generator of the 88), "
              "held-out p: " + ", ".join(f"{k} {_fmt_p(orc[k])}" for k in EIGHT))
    if len(held) > 1:
        passed = [s for s in held if min(v[1] for v in sets[s]["vs_original"].values()) >= 0.05]
        attainable = [s for s in held if min(sets[s]["oracle"].values()) >= 0.05]
        beyond = [f"{s}: {k}" for s in held for k in EIGHT
                  if sets[s]["vs_original"][k][1] < 0.05 <= sets[s]["oracle"][k]]
        print(f"held-out splits: generated grains pass all eight on {len(passed)} of "
              f"{len(held)} ({', '.join(passed) or 'none'}), the oracle on {len(attainable)} "
              f"({', '.join(attainable) or 'none'}); short where the oracle passes: "
              + ("; ".join(beyond) or "nowhere"))
    fails = []
    for s in names:
        for k in EIGHT:
            p = sets[s]["vs_original"][k][1]
            if p < 0.05:
                orc = sets[s].get("oracle", {}).get(k)
                why = ("" if orc is None or orc >= 0.05 else
                       f"; the oracle fails it too, p {_fmt_p(orc)}: the split, not the generator")
                fails.append(f"{s}: {k} (p {_fmt_p(p)}{why})")
    print("short of p >= 0.05: " + ("; ".join(fails) if fails else "none"))


def routes(cache: Cache, n_angularity: int) -> None:
    print("\nRoute table: 1000 generated grains (seed 1) and the held-out check (1000 grains, "
          "fitted on 88 stones, vs the 44 other originals), KS p against the ORIGINAL meshes; "
          f"angularity on the first {n_angularity} grains. min p: over the 8 descriptors.")
    head = ["route", "dirs", "k", *[k[:5] for k in EIGHT], "min p", "held-out min p",
            "held-out fails"]
    print("| " + " | ".join(head) + " |")
    print("|" + "---|" * len(head))
    for label, m, path, options in ROUTES:
        r = goal(cache, m, path, options, (1000,), n_angularity, 1000)
        row = r["sets"]["1000"]["vs_original"]
        ho = r["sets"]["held-out"]["vs_original"]
        fails = ", ".join(k for k in EIGHT if ho[k][1] < 0.05) or "none"
        print("| " + " | ".join([label, str(m), str(r["sets"]["1000"]["n_modes"]),
                                 *[_fmt_p(row[k][1]) for k in EIGHT],
                                 _fmt_p(min(v[1] for v in row.values())),
                                 _fmt_p(min(v[1] for v in ho.values())), fails]) + " |",
              flush=True)
    print("\nReal radial meshes themselves (reconstruction with all modes, no generation) "
          "against the originals:")
    print("| dirs, path | " + " | ".join(k[:5] for k in EIGHT) + " |")
    print("|" + "---|" * (len(EIGHT) + 1))
    for m, path in ((500, "two-stage"), (500, "direct"), (2000, "direct"), (10000, "direct")):
        ds = dataset(cache, m, path)
        rr = cache.get(f"real radial {m} {path}",
                       lambda ds=ds: measure(np.asarray(ds.radii), ds.directions, None))
        row = ks(original_table(cache), rr)
        print(f"| {m}, {path} | " + " | ".join(_fmt_p(row[k][1]) for k in EIGHT) + " |")


def dem_view(cache: Cache, m: int, path: str, options: dict, n: int, budgets=(16, 32, 64),
             n_angularity: int = 300, csv: str | None = None):
    """Convex hulls reduced to ``budgets`` vertices (``grainshape.validate.dem_view``:
    ``export.reduce_vertices(method="hull")``, what a polyhedral DEM code receives) of the
    originals and of ``n`` generated grains (seed 1, the first ``n`` of the stream), compared on
    the same descriptors; angularity on the first ``n_angularity`` grains of each set."""
    from grainshape.datasets import stones
    from grainshape.generate import GrainGenerator
    from grainshape.pod import ShapeModel
    from grainshape.radial import radial_mesh
    from grainshape.validate import dem_view_from_tables
    from grainshape.validate._dem import reduced_table

    def generated():
        ds = dataset(cache, m, path)
        gen = GrainGenerator(**options).fit(ShapeModel().fit(ds))
        return [radial_mesh(r, ds.directions) for r in np.asarray(gen.sample(n, 1).radii)]

    meshes = None
    real, gen = {}, {}
    t0 = time.perf_counter()
    for b in budgets:
        real[b] = cache.get(f"dem real {b} {n_angularity}",
                            lambda b=b: reduced_table(stones(), b, angularity=n_angularity))

        def compute(b=b):
            nonlocal meshes
            if meshes is None:
                meshes = generated()
            return reduced_table(meshes, b, angularity=n_angularity)

        gen[b] = cache.get(f"dem gen {m} {path} {sorted(options.items())} {n} {b} "
                           f"{n_angularity}", compute)
    view = dem_view_from_tables(real, gen, n_angularity=min(n_angularity, n))
    print(f"\nDEM view: convex hulls reduced to {', '.join(map(str, budgets))} vertices, the 132 "
          f"originals against {n} generated grains ({m} directions, {path}, options "
          f"{options or 'none (the published method)'}; angularity on every stone and the "
          f"first {view.n_angularity} generated grains): KS D / p (median real / generated); "
          f"{time.perf_counter() - t0:.0f} s")
    print("| descriptor | " + " | ".join(f"{b} vertices" for b in view.budgets) + " |")
    print("|" + "---|" * (len(view.budgets) + 1))
    for k in view.descriptors:
        cells = []
        for b in view.budgets:
            r = view.tables[b].row(k)
            cells.append(f"{r.statistic:.3f} / {_fmt_p(r.pvalue)} ({r.real_median:.3g} / "
                         f"{r.other_median:.3g})")
        print(f"| {k} | " + " | ".join(cells) + " |")
    if csv:
        view.to_csv(csv)
        print(f"written: {csv}")
    return view


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--directions", type=int, default=500)
    p.add_argument("--path", choices=("two-stage", "direct"), default="two-stage")
    p.add_argument("--option", action="append", default=[], metavar="KEY=VALUE",
                   help="GrainGenerator option (normalize, transform, energy, n_modes, "
                   "calibrate=convexity+sphericity: calibrated on the training originals)")
    p.add_argument("--sizes", default="1000,10000", help="generated set sizes (seeds 1, 2...); "
                   "'' for the held-out set only")
    p.add_argument("--heldout", type=int, default=1000)
    p.add_argument("--split-seeds", default="0", help="held-out splits (comma-separated seeds; "
                   "0 is the goal table's, each other adds a column 'held-out sN')")
    p.add_argument("--angularity-subset", type=int, default=2000)
    p.add_argument("--routes", action="store_true", help="print the route table")
    p.add_argument("--oracle-splits", type=int, metavar="N", help="print the held-out oracle "
                   "(a perfect generator of the training stones) on split seeds 0 .. N-1")
    p.add_argument("--cache", default="/tmp/grainshape-original-match")
    p.add_argument("--json", help="write the goal table as JSON")
    p.add_argument("--dem", type=int, metavar="N", help="print the DEM view instead: hulls at "
                   "16, 32, 64 vertices (--budgets) of the originals and of N generated grains")
    p.add_argument("--budgets", default="16,32,64", help="vertex counts of the DEM view")
    p.add_argument("--csv", help="write the DEM view table as CSV")
    args = p.parse_args(argv)
    cache = Cache(Path(args.cache))
    if args.routes:
        routes(cache, min(args.angularity_subset, 300))
        return 0
    if args.oracle_splits:
        oracle_splits(cache, args.oracle_splits)
        return 0
    options = {}
    for item in args.option:
        key, _, value = item.partition("=")
        options[key] = (int(value) if key == "n_modes" else float(value) if key == "energy"
                        else tuple(value.split("+")) if key == "calibrate" else value)
    if args.dem:
        dem_view(cache, args.directions, args.path, options, args.dem,
                 budgets=tuple(int(b) for b in args.budgets.split(",")),
                 n_angularity=min(args.angularity_subset, 300), csv=args.csv)
        return 0
    sizes = tuple(int(s) for s in args.sizes.split(",") if s)
    result = goal(cache, args.directions, args.path, options, sizes, args.angularity_subset,
                  args.heldout, tuple(int(s) for s in args.split_seeds.split(",") if s))
    label = (f"{args.directions} directions, {args.path} path, options "
             f"{options or 'none (the published method)'}")
    print_goal(result, label, args.angularity_subset)
    if args.json:
        Path(args.json).write_text(json.dumps(result, indent=1))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
