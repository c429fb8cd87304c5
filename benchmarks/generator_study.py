"""Generator validation on the 132 embedded stones: the paper's Table 2 and more.

Prints
  1. KS p-values of generated sets of 300 ... 10000 grains (default generator: Gaussian copula,
     exact empirical marginals, all modes) against the real grains -- radial-mesh descriptors and
     exact original-mesh properties -- with the rejection rate of each set;
  2. the held-out check (model and generator refitted on 2/3 of the stones, compared with the
     remaining third);
  3. dependence checks (Kendall tau of the first 8 POD coefficients, of descriptor pairs);
  4. the copula / marginal variants ranked by mean KS statistic, and the best one;
  5. the KS p-values of 1000 generated grains against the number of generated modes;
  6. sampling throughput (radii only, no descriptors) and the streaming check.

Usage::

    .venv/bin/python benchmarks/generator_study.py            # full study, a few minutes
    .venv/bin/python benchmarks/generator_study.py --quick    # smaller sets, under a minute
    .venv/bin/python benchmarks/generator_study.py --json out.json --csv out.csv
"""

from __future__ import annotations

import argparse
import time
import tracemalloc

import numpy as np


def _table(headers, rows, fmt=None):
    fmt = fmt or {}
    cells = [[(fmt.get(h, "{}").format(v) if v is not None else "-") for h, v in zip(headers, r, strict=True)]
             for r in rows]
    widths = [max(len(h), *(len(c[i]) for c in cells)) if cells else len(h)
              for i, h in enumerate(headers)]
    print("  ".join(h.rjust(w) for h, w in zip(headers, widths, strict=True)))
    for c in cells:
        print("  ".join(v.rjust(w) for v, w in zip(c, widths, strict=True)))


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--quick", action="store_true", help="smaller sets (300, 1000) and variants")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--json", help="write the ValidationReport as JSON here")
    parser.add_argument("--csv", help="write the ValidationReport rows as CSV here")
    parser.add_argument("--stream", type=int, default=200_000,
                        help="grains streamed for the throughput / memory check")
    args = parser.parse_args(argv)

    from grainshape.datasets import stones
    from grainshape.generate import GrainGenerator
    from grainshape.geometry import radial_properties
    from grainshape.pod import ShapeModel
    from grainshape.radial import build_dataset
    from grainshape.validate import DEFAULT_VARIANTS, ks_table, validation_study

    t0 = time.perf_counter()
    dataset = build_dataset(stones(), directions=500)
    model = ShapeModel().fit(dataset)
    print(f"dataset: {dataset.radii.shape[0]} stones x {dataset.radii.shape[1]} directions, "
          f"{model.coefficients_.shape[1]} POD modes, built in {time.perf_counter() - t0:.1f} s")
    sizes = (300, 1000) if args.quick else (300, 500, 800, 1000, 2000, 10000)
    variants = (DEFAULT_VARIANTS[:1] + (("independent", "exact"), ("normal", "exact"))
                if args.quick else DEFAULT_VARIANTS)
    variant_sizes = (300,) if args.quick else (500, 2000)

    t0 = time.perf_counter()
    report = validation_study(dataset, model, sizes=sizes, variants=variants,
                              variant_sizes=variant_sizes, heldout_size=1000, rng=args.seed)
    elapsed = time.perf_counter() - t0
    desc = report.radial[sizes[0]].descriptors
    short = {"area": "S", "volume": "V", "mean_radius": "Rm", "sphericity": "sph",
             "elongation": "I/L", "flatness": "S/I", "convexity": "conv"}

    print(f"\n1. KS p-values, generated ({report.default_variant}, {report.settings['n_modes']} "
          f"modes, floor {report.settings['radius_floor']:.3f} {report.settings['unit']}) vs the "
          f"{report.settings['n_real']} real stones")
    print("   radial-mesh descriptors of the real grains:")
    _table(["n", "rejected", *[short.get(d, d) for d in desc]],
           [[s, report.rejection_rates[s], *[report.radial[s].pvalue(d) for d in desc]]
            for s in sizes], {"rejected": "{:.2%}", **{short.get(d, d): "{:.3f}" for d in desc}})
    exact_desc = report.exact[sizes[0]].descriptors if report.exact else ()
    if exact_desc:
        print("   exact properties of the original meshes:")
        _table(["n", *[short.get(d, d) for d in exact_desc]],
               [[s, *[report.exact[s].pvalue(d) for d in exact_desc]] for s in sizes],
               {short.get(d, d): "{:.3f}" for d in exact_desc})
    print("   medians (real radial / generated, largest set):")
    big = report.radial[max(sizes)]
    _table(["descriptor", "real", "generated", "KS D"],
           [[r.descriptor, r.real_median, r.other_median, r.statistic] for r in big],
           {"real": "{:.4f}", "generated": "{:.4f}", "KS D": "{:.3f}"})

    h = report.heldout
    print(f"\n2. held-out: fitted on {h.n_train} stones, {h.n_generated} generated, KS p-values")
    _table(["vs", *[short.get(d, d) for d in desc]],
           [[f"{h.n_test} held-out", *[h.vs_test.pvalue(d) for d in desc]],
            [f"{h.n_train} training", *[h.vs_train.pvalue(d) for d in desc]],
            ["(real train vs test)", *[h.train_vs_test.pvalue(d) for d in desc]]],
           {short.get(d, d): "{:.3f}" for d in desc})

    print("\n3. dependence (Kendall tau, real vs generated largest set)")
    _table(["what", "max |diff|", "mean |diff|"],
           [[d.label, d.max_abs_diff, d.mean_abs_diff]
            for d in (report.coefficient_dependence, report.descriptor_dependence)],
           {"max |diff|": "{:.3f}", "mean |diff|": "{:.3f}"})

    print(f"\n4. variants (sizes {variant_sizes}), by mean KS statistic over descriptors and sizes")
    ranked = sorted(report.variants, key=lambda v: v.mean_statistic)
    _table(["variant", "mean D", "max D", "min p", "rejected"],
           [[v.name, v.mean_statistic, v.max_statistic, v.min_pvalue, v.rejection_rate]
            for v in ranked],
           {"mean D": "{:.3f}", "max D": "{:.3f}", "min p": "{:.2e}", "rejected": "{:.2%}"})
    print(f"   best: {report.best}")
    print(f"   (study: {elapsed:.0f} s)")
    # Is the ranking meaningful? Spread of the default variant's score over seeds.
    real = radial_properties(dataset.radii, dataset.directions).table()
    gen = GrainGenerator(model).fit()
    scores = []
    for s in range(4):
        t = radial_properties(gen.sample(max(variant_sizes), 1000 + s).radii,
                              dataset.directions).table()
        scores.append(np.mean([ks_table(real, {k: v[:n] for k, v in t.items()}).mean_statistic
                               for n in variant_sizes]))
    print(f"   seed-to-seed spread of gaussian/exact mean D (4 seeds): {np.mean(scores):.3f} "
          f"+- {np.std(scores, ddof=1):.3f}; differences between variants below about twice "
          "this are noise")

    print("\n5. number of generated modes (1000 grains, gaussian/exact), KS p-values vs real radial")
    k_all = model.coefficients_.shape[1]
    rows = []
    for k in sorted({5, 12, 30, 50, 80, k_all}):
        if k > k_all:
            continue
        gen = GrainGenerator(model, n_modes=k).fit()
        g = gen.sample(1000, args.seed + 1)
        t = ks_table(real, radial_properties(g.radii, dataset.directions).table())
        rows.append([k, float(model.energy(k)), t.mean_statistic, g.rejection_rate,
                     *[t.pvalue(d) for d in desc]])
    _table(["modes", "energy", "mean D", "rejected", *[short.get(d, d) for d in desc]], rows,
           {"energy": "{:.3f}", "mean D": "{:.3f}", "rejected": "{:.2%}",
            **{short.get(d, d): "{:.3f}" for d in desc}})

    print("\n6. sampling throughput (radii only)")
    gen = GrainGenerator(model).fit()
    tracemalloc.start()
    t0 = time.perf_counter()
    total, first = 0, None
    for chunk in gen.sample_iter(args.stream, 3, chunk=10000):
        if first is None:
            first = chunk.radii.copy()
        total += len(chunk)
    dt = time.perf_counter() - t0
    _, peak = tracemalloc.get_traced_memory()
    tracemalloc.stop()
    t0 = time.perf_counter()
    one = gen.sample(20000, 3)
    dt1 = time.perf_counter() - t0
    print(f"   sample(20000): {dt1:.2f} s = {20000 / dt1:,.0f} grains/s, "
          f"rejection {one.rejection_rate:.2%}")
    same = np.array_equal(first, one.radii[:len(first)])
    print(f"   sample_iter({args.stream}, chunk=10000): {dt:.1f} s = {total / dt:,.0f} grains/s, "
          f"peak traced memory {peak / 2**20:.0f} MiB, first chunk identical to sample(): {same}")

    if args.json:
        report.to_json(args.json)
        print(f"\nwrote {args.json}")
    if args.csv:
        report.to_csv(args.csv)
        print(f"wrote {args.csv}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
