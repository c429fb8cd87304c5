"""Direct shear configurations in LIGGGHTS on the same specimens: which one tells spheres
from the real stones on the peak friction angle (issue 19)?

Runs ``grainshape.mechanics.run_test(..., test="shear", engine="liggghts")`` with the
parameters of a named configuration on specimens of a ``dem_equivalence.py`` cache (built
there: ``--sets real,spheres --runs shear:liggghts``), one run at a time, each cached as
``<cache>/shear_configs/<config>/<specimen>/`` (a run is done when its ``mechanics.csv``
exists), and writes every run's numbers to ``<cache>/shear_configs.csv`` (one row per run and
normal stress, with the peak measures below and the run's wall time), the summary per
configuration and set to ``<cache>/shear_configs.md``, and per configuration the study's
table (``dem_equivalence.py``'s, every set against the real stones' band) to
``<cache>/shear_configs_<config>.md`` with its figure::

    python benchmarks/shear_configs.py --cache CACHE --config base --specimens real_s0,spheres_s0
    python benchmarks/shear_configs.py --cache CACHE --config long --params '{"shear_aspect": 2}'
    python benchmarks/shear_configs.py --cache CACHE --table-only

Peak measures of one curve (``tau / sigma_n`` against the displacement, 400 points):

* ``peak40``: the test's own, the largest running mean over a 40th of the points;
* ``peak10``: the largest running mean over a tenth of the points (less biased upward by the
  record's noise);
* ``mc``: per run, the Mohr-Coulomb secant ``atan((tau_2 - tau_1) / (sigma_2 - sigma_1))``
  through the two stresses' peak10 shear stresses (no intercept assumed zero).

The runs of a dem_equivalence.py cache (``<cache>/runs/<specimen>_shear_liggghts``) are read
as the configuration ``study`` (the parameters the study ran with).
"""

from __future__ import annotations

import argparse
import csv
import json
import math
import sys
import time
from pathlib import Path

import numpy as np


def running_max(ratio, frac: float) -> float:
    """The largest running mean of ``ratio`` over ``frac`` of its points."""
    r = np.asarray(ratio, dtype=np.float64)
    k = max(1, int(len(r) * frac))
    return float(np.max(np.convolve(r, np.ones(k) / k, mode="valid")))


def curve_rows(run: Path) -> list:
    """One row per normal stress of a finished run folder."""
    state = json.loads((run / "state.json").read_text())
    values = {}
    with open(run / "mechanics.csv", newline="", encoding="utf-8") as handle:
        for row in csv.DictReader(handle):
            values[row["measure"]] = float(row["value"])
    rows = []
    for c in state["curves"]:
        ratio = np.asarray(c["tau"]) / np.asarray(c["sigma_n"])
        kpa = f"{c['sigma'] / 1e3:g}kPa"
        sigma_n = float(np.mean(c["sigma_n"]))
        rows.append({
            "sigma_kPa": c["sigma"] / 1e3, "sigma_n_Pa": sigma_n,
            "peak40": math.degrees(math.atan(running_max(ratio, 1 / 40))),
            "peak10": math.degrees(math.atan(running_max(ratio, 1 / 10))),
            "peak10_tau_Pa": running_max(ratio, 1 / 10) * sigma_n,
            "u_peak_frac": float(np.argmax(ratio) / max(1, len(ratio) - 1)),
            "residual": values[f"residual_friction_angle_{kpa}"],
            "dilatancy": values[f"dilatancy_angle_{kpa}"],
            "lid_force_error": values.get(f"lid_force_error_{kpa}", float("nan")),
            "force_balance_x": c.get("force_balance_x", float("nan")),
            "lost_grains": c.get("lost_grains", -1)})
    return rows


def _mean_sd(v):
    v = np.asarray(v, dtype=float)
    return float(v.mean()), (float(v.std(ddof=1)) if len(v) > 1 else float("nan")), len(v)


def collect(cache: Path) -> list:
    """Every finished run's rows: config, specimen, set, seed, stress and its measures."""
    timings = {}
    for name in ("timings.csv", "shear_configs_timings.csv"):
        path = cache / name
        if path.is_file():
            for line in path.read_text().splitlines():
                key, _, sec = line.rpartition(",")
                timings[key] = float(sec)
    study = sorted((cache / "runs").glob("*_shear_liggghts/mechanics.csv"))
    found = [("study", p.parent, p.parent.name.removesuffix("_shear_liggghts"), p.parent.name)
             for p in study]
    found += [(p.parent.parent.name, p.parent, p.parent.name,
               f"{p.parent.parent.name}/{p.parent.name}")
              for p in sorted((cache / "shear_configs").glob("*/*/mechanics.csv"))]
    out = []
    for config, run, spec, key in found:
        name, _, seed = spec.rpartition("_s")
        for r in curve_rows(run):
            out.append({"config": config, "specimen": spec, "set": name, "seed": int(seed),
                        "wall_s": timings.get(key, float("nan")), **r})
    return out


def summary(rows: list) -> str:
    """Per configuration and set: mean ± s.d. over seeds of the mean over stresses of each
    measure and the MC secant; whether the spheres' mean lies outside the real stones'
    mean ± 2 s.d."""
    lines = ["| config | set | seeds | peak40 | peak10 | mc secant | residual | dilatancy | "
             "wall s/run |", "| --- | --- | ---: | ---: | ---: | ---: | ---: | ---: | ---: |"]
    stats = {}
    for config in dict.fromkeys(r["config"] for r in rows):
        for name in dict.fromkeys(r["set"] for r in rows if r["config"] == config):
            runs = {}
            for r in rows:
                if r["config"] == config and r["set"] == name:
                    runs.setdefault(r["seed"], []).append(r)
            per = {k: [] for k in ("peak40", "peak10", "mc", "residual", "dilatancy", "wall")}
            for rs in runs.values():
                for k in ("peak40", "peak10", "residual", "dilatancy"):
                    per[k].append(np.mean([r[k] for r in rs]))
                rs = sorted(rs, key=lambda r: r["sigma_kPa"])
                if len(rs) >= 2:
                    a, b = rs[0], rs[-1]
                    per["mc"].append(math.degrees(math.atan(
                        (b["peak10_tau_Pa"] - a["peak10_tau_Pa"])
                        / (b["sigma_n_Pa"] - a["sigma_n_Pa"]))))
                per["wall"].append(rs[0]["wall_s"])
            stats[config, name] = per
            cells = []
            for k in ("peak40", "peak10", "mc", "residual", "dilatancy"):
                m, s, n = _mean_sd(per[k]) if per[k] else (float("nan"),) * 3
                cells.append(f"{m:.1f} ± {s:.1f}" + " (" + ", ".join(
                    f"{x:.1f}" for x in per[k]) + ")")
            wall = [w for w in per["wall"] if math.isfinite(w)]
            cells.append(f"{np.mean(wall):.0f}" if wall else "-")
            lines.append(f"| {config} | {name} | {len(runs)} | " + " | ".join(cells) + " |")
    lines += ["", "| config | measure | real mean - 2 s.d. | spheres mean | spheres outside |",
              "| --- | --- | ---: | ---: | --- |"]
    for config in dict.fromkeys(c for c, _ in stats):
        if (config, "real") in stats and (config, "spheres") in stats:
            for k in ("peak40", "peak10", "mc", "residual"):
                mr, sr, _ = _mean_sd(stats[config, "real"][k])
                ms = _mean_sd(stats[config, "spheres"][k])[0]
                lines.append(f"| {config} | {k} | {mr - 2 * sr:.1f} | {ms:.1f} | "
                             f"{'yes' if ms < mr - 2 * sr else 'no'} |")
    return "\n".join(lines)


def study_tables(cache: Path) -> str:
    """Per configuration, the study's table of ``dem_equivalence.py`` (the test's own measures
    from each run's ``mechanics.csv``: every set's mean ± s.d., the default generator's
    difference from the real stones with its standard error, where each set lies against the
    real stones' mean ± 2 s.d.) in ``<cache>/shear_configs_<config>.md``, and its figure
    ``<cache>/shear_configs_<config>_shear_liggghts.png``."""
    here = str(Path(__file__).resolve().parent)
    if here not in sys.path:        # called after every run: put the folder on the path once
        sys.path.insert(0, here)
    import dem_equivalence

    texts = []
    for folder in sorted(p for p in (cache / "shear_configs").glob("*") if p.is_dir()):
        data = dem_equivalence.collect(cache, f"shear_configs/{folder.name}/*/mechanics.csv")
        if not data:
            continue
        text = f"configuration {folder.name}\n\n" + dem_equivalence.table(data)
        (cache / f"shear_configs_{folder.name}.md").write_text(text + "\n")
        dem_equivalence.figures(data, cache, stem=f"shear_configs_{folder.name}")
        texts.append(text)
    return "\n\n".join(texts)


def write_tables(cache: Path) -> str:
    rows = collect(cache)
    if rows:
        with open(cache / "shear_configs.csv", "w", newline="", encoding="utf-8") as handle:
            w = csv.DictWriter(handle, fieldnames=list(rows[0]))
            w.writeheader()
            w.writerows(rows)
    text = summary(rows)
    (cache / "shear_configs.md").write_text(text + "\n")
    return text + "\n\n" + study_tables(cache)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--cache", type=Path, required=True)
    ap.add_argument("--config", default="base", help="the configuration's name")
    ap.add_argument("--params", default="{}", help="its parameters (JSON), over the defaults")
    ap.add_argument("--specimens", default="real_s0,spheres_s0,real_s1,spheres_s1,real_s2,"
                    "spheres_s2", help="specimen folders of <cache>/specimens, in order")
    ap.add_argument("--table-only", action="store_true")
    args = ap.parse_args(argv)
    cache = args.cache
    if not args.table_only:
        from grainshape.mechanics import run_test

        params = json.loads(args.params)
        params = {k: tuple(v) if isinstance(v, list) else v for k, v in params.items()}
        folder = cache / "shear_configs" / args.config
        folder.mkdir(parents=True, exist_ok=True)
        (folder / "params.json").write_text(json.dumps(params) + "\n")
        for spec in [s for s in args.specimens.split(",") if s]:
            out = folder / spec
            if (out / "mechanics.csv").is_file():
                continue
            seed = int(spec.rpartition("_s")[2])
            start = time.time()
            try:
                run_test(cache / "specimens" / spec, test="shear", engine="liggghts",
                         seed=seed, output=out, parameters=params)
            except Exception as exc:        # one failed run is reported, the others go on
                (folder / f"{spec}.error.txt").write_text(f"{type(exc).__name__}: {exc}\n")
                print(f"FAILED {args.config}/{spec}: {exc}", flush=True)
                continue
            with open(cache / "shear_configs_timings.csv", "a", encoding="utf-8") as handle:
                handle.write(f"{args.config}/{spec},{time.time() - start:.1f}\n")
            print(f"{time.time() - start:6.0f} s  {args.config} {spec}", flush=True)
            write_tables(cache)
    print(write_tables(cache))
    return 0


if __name__ == "__main__":
    sys.exit(main())
