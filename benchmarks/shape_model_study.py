"""Shape model (POD) of the 132 embedded stones: energy, KS reconstruction table, SH comparison,
held-out error. Prints the tables; ``--csv DIR`` also writes them as CSV files.

    .venv/bin/python benchmarks/shape_model_study.py [--directions 500] [--csv DIR]

The radial dataset comes from ``grainshape.radial.build_dataset(grainshape.datasets.stones())``
(B2 = repulsion(M), cached after the first run). Timings of the fit depend strongly on BLAS
threads on a busy machine; ``--blas-threads 1`` pins them (threadpoolctl).
"""

from __future__ import annotations

import argparse
import contextlib
import sys
import time
from pathlib import Path

import numpy as np


def load_dataset(m: int):
    from grainshape.datasets import stones
    from grainshape.radial import build_dataset

    return build_dataset(stones(), directions=m), "grainshape.radial.build_dataset, two-stage"


def _fmt(v) -> str:
    if isinstance(v, int | np.integer):
        return str(v)
    return f"{v:.4g}" if abs(v) >= 1e-3 or v == 0 else f"{v:.2e}"


def _table(title: str, rows: list[dict], columns: list[str]) -> str:
    lines = [title, "  ".join(f"{c:>12}" for c in columns)]
    lines += ["  ".join(f"{_fmt(r[c]):>12}" for c in columns) for r in rows]
    return "\n".join(lines) + "\n"


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--directions", type=int, default=500)
    parser.add_argument("--csv", type=Path, default=None, help="folder for the CSV tables")
    parser.add_argument("--blas-threads", type=int, default=None,
                        help="limit BLAS threads (threadpoolctl) for stable timings")
    args = parser.parse_args(argv)
    limit = contextlib.nullcontext()
    if args.blas_threads is not None:
        from threadpoolctl import threadpool_limits

        limit = threadpool_limits(limits=args.blas_threads, user_api="blas")
    with limit:
        return _run(args)


def _run(args) -> int:
    from grainshape.pod import ShapeModel, harmonics_comparison, heldout_study, reconstruction_study

    out = []

    t0 = time.perf_counter()
    dataset, how = load_dataset(args.directions)
    t_data = time.perf_counter() - t0
    g, m = dataset.radii.shape
    out.append(f"dataset: {g} grains x {m} directions ({how}), built in {t_data:.1f} s\n")

    timings = {}
    models = {}
    for method in ("snapshots", "direct"):
        t0 = time.perf_counter()
        for _ in range(5):
            models[method] = ShapeModel(method=method).fit(dataset)
        timings[method] = (time.perf_counter() - t0) / 5
    model = models["snapshots"]
    agree = np.abs(models["snapshots"].eigenvalues_ / models["direct"].eigenvalues_ - 1).max()
    out.append(f"fit: snapshots {timings['snapshots'] * 1e3:.1f} ms, direct SVD "
               f"{timings['direct'] * 1e3:.1f} ms; K = {model.n_modes} modes; eigenvalues agree "
               f"to {agree:.1e} (relative)\n")
    out.append(f"first mode energy {model.energy(1):.4f}; 90 % energy with "
               f"{model.n_modes_for_error(0.10)} modes, 99 % with {model.n_modes_for_error(0.01)} "
               f"modes (paper, 121 ballast grains: 45 %, 12, ~50)\n")
    ks_show = [k for k in (1, 2, 3, 4, 5, 8, 10, 12, 15, 20, 30, 40, 50, 60, 80, 100, 120)
               if k <= model.n_modes]
    out.append(_table("energy curve (centred POD)",
                      [{"k": k, "energy": model.energy(k), "error": model.error(k)} for k in ks_show],
                      ["k", "energy", "error"]))
    raw = ShapeModel(centered=False).fit(dataset)
    out.append(f"uncentred POD: first mode energy {raw.energy(1):.5f}, 99 % with "
               f"{raw.n_modes_for_error(0.01)} modes, 99.9 % with {raw.n_modes_for_error(0.001)}\n")

    t0 = time.perf_counter()
    study = reconstruction_study(dataset, model)
    t_study = time.perf_counter() - t0
    for ref, label in (("radial", "radial meshes of the full radii"),
                       ("original", "exact properties of the original meshes")):
        rows = study.summary_rows(reference=ref)
        cols = ["threshold", "k"] + [f"ks_{d}_pvalue" for d in study.descriptors]
        table = [{c: r[c] for c in cols} for r in rows]
        short = ["thr", "k"] + [d[:12] for d in study.descriptors]
        renamed = [dict(zip(short, [r[c] for c in cols], strict=True)) for r in table]
        out.append(_table(f"KS p-values, rebuilt vs {label} ({t_study:.1f} s)", renamed, short))
        cols = ["threshold", "k", "volume_relative_error_median", "volume_relative_error_max",
                "area_relative_error_median", "area_relative_error_max"]
        short = ["thr", "k", "vol_med", "vol_max", "area_med", "area_max"]
        out.append(_table(f"relative volume / area errors vs {label}",
                          [dict(zip(short, [r[c] for c in cols], strict=True)) for r in rows], short))
    stat_rows = [{"thr": r["threshold"], "k": r["k"],
                  **{d[:12]: r[f"ks_{d}_statistic"] for d in study.descriptors[:3]}}
                 for r in study.summary_rows(reference="original")]
    out.append(_table("KS statistics vs original meshes (paper Table 1 columns)", stat_rows,
                      ["thr", "k"] + [d[:12] for d in study.descriptors[:3]]))

    t0 = time.perf_counter()
    sh = harmonics_comparison(dataset, range(0, 16))
    t_sh = time.perf_counter() - t0
    out.append(_table(f"spherical harmonics vs POD, equal per-grain coefficients ({t_sh:.1f} s); "
                      "errors relative to raw radii unless 'centred'",
                      [dict(r, L=r["degree"], n=r["n_coefficients"]) for r in sh.rows()],
                      ["L", "n", "sh_error", "pod_error", "pod_uncentred_error", "sh_heldout_error",
                       "heldout_pod_error", "sh_centred_error", "pod_centred_error", "sh_rank"]))

    held = heldout_study(dataset, fraction=2 / 3, rng=0)
    rows = [r for r in held.rows() if r["k"] in [0, *ks_show]]
    out.append(_table(f"held-out check: fit on {len(held.train_indices)} grains, projection error "
                      f"of the other {len(held.test_indices)} (relative to centred radii)", rows,
                      ["k", "train_error", "test_error_pooled", "test_error_mean",
                       "test_error_median", "test_error_max"]))

    if args.csv is not None:
        from grainshape._files import ensure_output_dir

        folder = ensure_output_dir(args.csv)
        study.write_energy_csv(folder / "energy.csv")
        study.write_reconstruction_csv(folder / "reconstruction_radial.csv", reference="radial")
        study.write_reconstruction_csv(folder / "reconstruction_original.csv", reference="original")
        sh.write_csv(folder / "harmonics.csv")
        held.write_csv(folder / "heldout.csv")
        out.append(f"CSV tables written to {folder}\n")
    sys.stdout.write("\n".join(out))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
