"""Graded specimens: grading and mass errors, shape indices real against generated, shape
descriptors per size class, clump errors. Prints the tables of docs/dem.md.

    .venv/bin/python benchmarks/specimen_study.py [--seeds 3] [--mass 40]
    .venv/bin/python benchmarks/specimen_study.py --per-class [--mass 30] [--seed 0]
    .venv/bin/python benchmarks/specimen_study.py --taus 600

``--taus N`` prints the Kendall tau of each shape descriptor with the sieve size, the mean
radius and the equivalent diameter, for the 132 stones' radial meshes and for ``sample(N, 0)``
of the published method's (``--preset paper``) and the recommended generator (why the conditional draw conditions on the sieve
size, not on ``log R_m``).

``--per-class`` prints only the shape-per-size-class table: per class of the grading, the
real stones of the same relative size class (``relative_size`` / ``relative_classes``, the
mapping of the conditional draw) against specimens drawn with ``shapes="conditional"`` and
``shapes="independent"``, for the published method's generator (``--preset paper``) and
``--preset recommended``.

Real grains: the 132 embedded stones (54-162 mm in sieve size), scaled by 0.4 for the indices
so that they are ballast-sized like the specimen (shape unchanged, the indices' size limits
then apply to them as to the specimen). Generated: specimens of the published method's generator
(``--preset paper``; the command line's default was this generator when docs/dem.md was measured)
fitted on the stones, to the 22.4/63 grading below.
"""

import argparse
import time

import numpy as np
from scipy.stats import ks_2samp

from grainshape import commands
from grainshape.datasets import stones
from grainshape.export import clump_spheres
from grainshape.generate import RECOMMENDED_OPTIONS, GrainGenerator
from grainshape.geometry import descriptors, radial_properties
from grainshape.radial import radial_mesh
from grainshape.specimen import (
    caliper_dimensions,
    draw_specimen,
    grading_of,
    relative_classes,
    relative_size,
    shape_indices,
    sieve_size,
)

GRADING = ((22.4, 31.5, 40.0, 50.0, 63.0), (0.0, 12.0, 45.0, 88.0, 100.0))
SHAPES = ("elongation", "flatness", "sphericity", "convexity")


def indices_of(meshes, scale_mm, masses):
    s = np.array([sieve_size(m) for m in meshes]) * scale_mm
    cal = np.array([caliper_dimensions(m) for m in meshes]) * scale_mm
    d = descriptors(meshes)
    return shape_indices(s, cal[:, 0], cal[:, 1], d.elongation, d.flatness, masses), s, d


def per_class(analysis, *, mass: float, seed: int) -> None:
    """Shape descriptors per size class of the grading: real stones of the same relative size
    class against conditional and independent specimens, two generators."""
    target = grading_of(GRADING)
    ds = analysis.dataset
    real = radial_properties(ds.radii, ds.directions, descriptors=("all", "sieve_size"),
                             unit=ds.unit).table()
    real_class = relative_classes(target, relative_size(real["sieve_size"], real["volume"])(
        real["sieve_size"]))
    keys = np.unique(real_class)
    labels = {k: f"{target.sieves_mm[k]:g}-{target.sieves_mm[k + 1]:g}" for k in keys}
    print(f"## shape per size class ({mass:g} kg, seed {seed}; real: the 132 stones' radial "
          "meshes, class by relative size)")
    print("real stones per class: " + ", ".join(f"{labels[k]} mm: "
                                                 f"{np.count_nonzero(real_class == k)}"
                                                 for k in keys))
    for gen_name, options in (("paper (--preset paper)", {}), ("recommended", RECOMMENDED_OPTIONS)):
        gen = GrainGenerator(**options).fit(analysis.model)
        spec = {}
        for shapes in ("conditional", "independent"):
            t = time.perf_counter()
            sp = draw_specimen(gen, target, density=2700.0, mass=mass, rng=seed, shapes=shapes)
            dt = time.perf_counter() - t
            spec[shapes] = (sp, radial_properties(sp.radii, analysis.model.directions_).table())
            print(f"\n{gen_name}, {shapes}: {len(sp.names)} grains, {sp.n_candidates} shapes "
                  f"drawn and measured, grading error "
                  f"{np.max(np.abs(sp.passing - target.passing)):.1e} % passing, mass error "
                  f"{abs(sp.total_mass / mass - 1):.1e}, {dt:.0f} s")
        print(f"\n{gen_name}: median real / conditional / independent, KS p conditional / "
              "independent (class: grains conditional, independent)")
        print("| descriptor | class mm | real median | cond. median | indep. median | "
              "KS p cond. | KS p indep. |")
        print("| --- | --- | ---: | ---: | ---: | ---: | ---: |")
        for name in SHAPES:
            for k in keys:
                r = real[name][real_class == k]
                cells = []
                ps = []
                for shapes in ("conditional", "independent"):
                    sp, table = spec[shapes]
                    g = table[name][sp.size_class == k]
                    cells.append(f"{np.median(g):.3f}")
                    ps.append(f"{ks_2samp(r, g).pvalue:.2f}")
                print(f"| {name} | {labels[k]} | {np.median(r):.3f} | {cells[0]} | {cells[1]} | "
                      f"{ps[0]} | {ps[1]} |")


def taus(analysis, n: int) -> None:
    from scipy.stats import kendalltau

    ds = analysis.dataset
    sets = [("132 stones", radial_properties(ds.radii, ds.directions,
                                             descriptors=("all", "sieve_size"),
                                             unit=ds.unit).table())]
    for name, options in (("paper", {}), ("recommended", RECOMMENDED_OPTIONS)):
        gen = GrainGenerator(**options).fit(analysis.model)
        g = gen.sample(n, 0)
        sets.append((f"{name} generator, {n}", radial_properties(
            g.radii, analysis.model.directions_, descriptors=("all", "sieve_size"),
            unit=ds.unit).table()))
    print("| set | descriptor | tau vs sieve size | tau vs R_m | tau vs d_eq |")
    print("| --- | --- | ---: | ---: | ---: |")
    for label, t in sets:
        for name in SHAPES:
            row = [kendalltau(t[x], t[name])[0] for x in ("sieve_size", "mean_radius",
                                                          "equivalent_diameter")]
            print(f"| {label} | {name} | " + " | ".join(f"{v:.3f}" for v in row) + " |")


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--taus", type=int, default=0)
    ap.add_argument("--seeds", type=int, default=3)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--mass", type=float, default=None)
    ap.add_argument("--clump-grains", type=int, default=20)
    ap.add_argument("--per-class", action="store_true")
    args = ap.parse_args()
    real = stones()
    analysis = commands.analyze(real, compare=False)
    if args.taus:
        taus(analysis, args.taus)
        return
    if args.per_class:
        per_class(analysis, mass=args.mass or 30.0, seed=args.seed)
        return
    args.mass = args.mass or 40.0
    gen = GrainGenerator().fit(analysis.model)
    target = grading_of(GRADING)
    rows = []
    specimens = []
    for seed in range(args.seeds):
        t = time.perf_counter()
        sp = draw_specimen(gen, target, density=2700.0, mass=args.mass, rng=seed)
        rows.append((seed, len(sp.names), float(np.max(np.abs(sp.passing - target.passing))),
                     abs(sp.total_mass / args.mass - 1.0), time.perf_counter() - t))
        specimens.append(sp)
    print(f"## grading and mass (target 22.4/63 curve, {args.mass:g} kg, 2700 kg/m^3)")
    print("| seed | grains | max grading error (% passing) | mass error | time s |")
    print("| ---: | ---: | ---: | ---: | ---: |")
    for r in rows:
        print(f"| {r[0]} | {r[1]} | {r[2]:.2e} | {r[3]:.2e} | {r[4]:.0f} |")
    # independent re-measure of the first specimen's sieve sizes on its meshes
    sp = specimens[0]
    ds = analysis.model.directions_
    meshes = [radial_mesh(r, ds, name=n, unit="cm") for r, n in zip(sp.radii, sp.names,
                                                                    strict=True)]
    re_ind, re_s, dgen = indices_of(meshes, 10.0, sp.mass_kg)
    from grainshape.specimen import passing_percent

    re_pass = passing_percent(re_s, sp.mass_kg, target.sieves_mm)
    print(f"\nre-measured on the meshes (seed 0): max grading error "
          f"{np.max(np.abs(re_pass - target.passing)):.3f} % passing; max sieve size deviation "
          f"{np.max(np.abs(re_s / sp.sieve_size_mm - 1)):.2e}")
    vol_real = np.asarray(descriptors(real).volume)
    real_ind, real_s, dreal = indices_of(real, 10.0 * 0.4, vol_real)
    print("\n## shape indices, real (stones x 0.4) against generated (seed 0 specimen)")
    print("| index | real | generated |")
    print("| --- | ---: | ---: |")
    for key in ("flakiness_index", "flakiness_tested_mass_percent", "shape_index",
                "shape_index_tested_mass_percent", "long_100mm_mass_percent"):
        print(f"| {key} | {real_ind[key]:.1f} | {re_ind[key]:.1f} |")
    for c in ("equant", "prolate", "oblate", "bladed"):
        print(f"| Zingg {c} (% by mass) | {real_ind['zingg_mass_percent'][c]:.1f} | "
              f"{re_ind['zingg_mass_percent'][c]:.1f} |")
    print("\n## shape per size class: real stones by sieve-size tercile against the specimen "
          "(KS p-values)")
    terc = np.quantile(real_s, [1 / 3, 2 / 3])
    klass = np.searchsorted(terc, real_s)
    greal = radial_properties(analysis.dataset.radii, analysis.dataset.directions).table()
    gspec = radial_properties(sp.radii, ds).table()
    gk = sp.size_class
    print("| descriptor | " + " | ".join(f"real tercile {i + 1} vs specimen" for i in range(3))
          + " | specimen class 1 vs class 3 |")
    print("| --- | ---: | ---: | ---: | ---: |")
    for name in SHAPES:
        ps = [ks_2samp(greal[name][klass == i], gspec[name]).pvalue for i in range(3)]
        lo, hi = gk.min(), gk.max()
        pc = ks_2samp(gspec[name][gk == lo], gspec[name][gk == hi]).pvalue
        print(f"| {name} | " + " | ".join(f"{p:.2f}" for p in ps) + f" | {pc:.2f} |")
    print(f"\n## clumps (first {args.clump_grains} grains of the specimen, target 5 %)")
    t = time.perf_counter()
    cs = clump_spheres(meshes[: args.clump_grains], density=2700.0, target_error=0.05)
    dt = time.perf_counter() - t
    n = np.array([len(c.radii) for c in cs.clumps])
    ve = np.array([c.volume_error for c in cs.clumps])
    ie = np.array([c.inertia_error for c in cs.clumps])
    print(f"spheres per grain: median {np.median(n):.0f}, max {n.max()}; volume error median "
          f"{np.median(ve):.2e} max {ve.max():.2e}; inertia error median {np.median(ie):.3f} "
          f"max {ie.max():.3f}; {dt / len(n):.1f} s per grain")
    for k in (1, 2, 5, 10, 20, 40):
        have = [c for c in cs.clumps if len(c.radii) >= k]
        if have:
            print(f"| {k} spheres | volume error mean "
                  f"{np.mean([c.curve_volume[k - 1] for c in have]):.3f} | inertia error mean "
                  f"{np.mean([c.curve_inertia[k - 1] for c in have]):.3f} | grains {len(have)} |")


if __name__ == "__main__":
    main()
