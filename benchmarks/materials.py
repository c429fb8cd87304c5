"""The whole chain on materials unlike the embedded stones: does the default generator hold?

For each material -- the 132 embedded stones and the three synthetic families of
``benchmarks/_materials.py`` (concave: faceted crushed rock, dimpled gravel, angular fragments) --
the grains are analysed as ``grainshape analyze`` does (500 directions, two-stage path:
``grainshape.radial.build_dataset``, exact descriptors of the meshes in ``properties``), then:

* **1000 grains** (seed 1) of each generator fitted on all the grains -- the default
  (``--preset calibrated``: ``commands.default_generator``), the published method (``--preset
  paper``) and ``--preset auto`` (``select_generator`` as the command runs it, then the picked
  options) -- each measured on its radial mesh and compared with the material's own grains
  (exact descriptors of the meshes): KS p of the seven descriptors, and how many pass
  (p >= 0.05);
* **held out**: ``select_generator`` with ``--repeats`` random 3-fold splits (default 3: 9
  held-out parts; ``--preset auto`` runs 1), 300 generated grains per part, score = mean over
  the parts of the worst descriptor's KS D; the default, the published method, the best
  candidate and the oracle (the training grains' own descriptors resampled: a perfect copy of
  them), with the oracle's spread (standard deviation of its part scores over the square root
  of the number of parts) and the standard error of the paired difference default - best over
  the parts.

Usage::

    nice .venv/bin/python benchmarks/materials.py --stones-10000   # every material
    nice .venv/bin/python benchmarks/materials.py --only gravel
    nice .venv/bin/python benchmarks/materials.py --candidate transform=log,calibrate=seven

Every intermediate result (datasets, generated descriptors, selections) is cached in ``--cache``
(default /tmp/grainshape-materials), keyed by the material, the generator options and the
source of ``grainshape.generate._calibration`` (a change of the calibration recomputes what
depends on it): a rerun prints the table at once.
"""

from __future__ import annotations

import argparse
import hashlib
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))

from _harness import Cache  # noqa: E402

SEVEN = ("volume", "area", "mean_radius", "elongation", "flatness", "sphericity", "convexity")
SHORT = {"volume": "V", "area": "S", "mean_radius": "R_m", "elongation": "I/L",
         "flatness": "S/I", "sphericity": "sph", "convexity": "conv"}
MATERIAL_NAMES = ("stones", "crushed", "gravel", "angular")


def _calibration_source() -> str:
    import grainshape.generate._calibration as cal

    return hashlib.sha1(Path(cal.__file__).read_bytes()).hexdigest()[:12]


def _materials_source(name: str) -> str:
    """The source of the synthetic families (a change of them re-analyses their grains)."""
    if name == "stones":
        return "embedded"
    return hashlib.sha1((Path(__file__).parent / "_materials.py").read_bytes()).hexdigest()[:12]


def parse_candidate(text: str) -> dict:
    """Generator options from ``"transform=log,calibrate=seven"`` (``calibrate``: ``seven`` or
    descriptors joined by ``+``; ``energy`` a float, ``n_modes`` an int)."""
    options = {}
    for item in filter(None, text.split(",")):
        key, sep, value = item.partition("=")
        if not sep:
            raise SystemExit(f"--candidate {text!r}: {item!r} is not KEY=VALUE")
        options[key] = (int(value) if key == "n_modes" else float(value) if key == "energy"
                        else (SEVEN if value == "seven" else tuple(value.split("+")))
                        if key == "calibrate" else value)
    return options


def meshes(name: str) -> list:
    if name == "stones":
        from grainshape.datasets import stones

        return stones()
    import _materials

    return _materials.material(name)


def dataset(cache: Cache, name: str):
    """The analysed grains (``grainshape analyze`` at its defaults)."""
    from grainshape.radial import build_dataset

    return cache.get(f"dataset {name} {_materials_source(name)} 500 two-stage",
                     lambda: build_dataset(meshes(name), directions=500, path="two-stage"))


def _ks(props: dict, table: dict) -> dict:
    from scipy.stats import ks_2samp

    out = {}
    for k in SEVEN:
        a, b = np.asarray(props[k], dtype=float), np.asarray(table[k], dtype=float)
        r = ks_2samp(a[np.isfinite(a)], b[np.isfinite(b)])
        out[k] = (float(r.statistic), float(r.pvalue), float(np.median(b)))
    return out


def selection(cache: Cache, name: str, repeats: int, extra=()):
    """``select_generator`` as ``--preset auto`` runs it (3 folds, 300 grains, seed 0), with
    ``repeats`` random splits, on its candidates and the ``extra`` ones (the splits and every
    candidate's score do not depend on the others: ``--preset auto``'s pick is the best of
    ``AUTO_CANDIDATES``); the default is one of them."""
    from grainshape.validate import AUTO_CANDIDATES, select_generator

    ds = dataset(cache, name)
    candidates = list(AUTO_CANDIDATES) + [c for c in extra if c not in AUTO_CANDIDATES]

    def compute():
        t0 = time.perf_counter()
        out = select_generator(ds, candidates=candidates, repeats=repeats, rng=0).to_dict()
        return {**out, "seconds": time.perf_counter() - t0}

    key = f"selection {name} {_materials_source(name)} {repeats} {_calibration_source()}"
    if len(candidates) > len(AUTO_CANDIDATES):
        key += f" {[sorted(c.items()) for c in candidates[len(AUTO_CANDIDATES):]]}"
    return cache.get(key, compute)


def generated(cache: Cache, name: str, label: str, options: dict, n: int, seed: int) -> dict:
    """KS of ``n`` grains (seed ``seed``) of the generator ``options`` fitted on all the grains
    (the default through ``commands.default_generator``), and its acceptance and time."""
    from grainshape.commands import default_generator
    from grainshape.generate import GrainGenerator
    from grainshape.geometry import radial_properties
    from grainshape.pod import ShapeModel

    key = (f"gen {name} {_materials_source(name)} {label} {sorted(options.items())} {n} {seed} "
           f"{_calibration_source()}")

    def compute():
        ds = dataset(cache, name)
        model = ShapeModel().fit(ds)
        t0 = time.perf_counter()
        if label == "default":
            gen = default_generator(model, ds)
        else:
            ref = ({k: np.asarray(ds.properties[k]) for k in options["calibrate"]}
                   if options.get("calibrate") else None)
            gen = GrainGenerator(**options).fit(model, reference=ref)
        t_fit = time.perf_counter() - t0
        parts = []
        for chunk in gen.sample_iter(n, seed, chunk=1000):
            t = radial_properties(np.asarray(chunk.radii), ds.directions, descriptors=SEVEN)
            parts.append({k: np.asarray(t.table()[k], dtype=float) for k in SEVEN})
        t_all = time.perf_counter() - t0
        table = {k: np.concatenate([p[k] for p in parts]) for k in SEVEN}
        cal = gen.calibration_
        return {"ks": _ks(ds.properties, table), "fit_s": t_fit, "total_s": t_all,
                "acceptance": None if cal is None else cal.acceptance,
                "moment_gap": getattr(cal, "moment_gap", None), "n_modes": gen.n_modes_}

    return cache.get(key, compute)


def _short(name: str) -> str:
    """A candidate's name with the seven calibrated descriptors said in a word."""
    return name.replace(f"calibrate={'+'.join(SEVEN)}", "calibrated (seven)")


def _row(sel: dict, options: dict) -> dict:
    """The selection's row of the generator ``options``."""
    return next(r for r in sel["rows"] if _same(r["options"], options))


def _same(a: dict, b: dict) -> bool:
    norm = [{k: tuple(v) if isinstance(v, list | tuple) else v for k, v in o.items()}
            for o in (a, b)]
    return norm[0] == norm[1]


def main(argv=None) -> int:
    from grainshape.generate import CALIBRATED_OPTIONS
    from grainshape.validate import AUTO_CANDIDATES

    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--only", action="append", choices=MATERIAL_NAMES,
                   help="a material (repeatable; default all)")
    p.add_argument("--repeats", type=int, default=3, help="random 3-fold splits held out "
                   "(3: 9 held-out parts; one split of 40 - 60 grains is noisier than the "
                   "differences between the calibrated candidates)")
    p.add_argument("--stones-10000", action="store_true",
                   help="also 10,000 grains of the default on the stones")
    p.add_argument("--candidate", action="append", default=[], type=parse_candidate,
                   metavar="KEY=VALUE,...", help="also measure these generator options (e.g. "
                   "transform=log,calibrate=seven): 1000 grains and held out (repeatable)")
    p.add_argument("--cache", default="/tmp/grainshape-materials")
    args = p.parse_args(argv)
    cache = Cache(Path(args.cache))
    names = args.only or list(MATERIAL_NAMES)
    rows, held = [], []
    for name in names:
        ds = dataset(cache, name)
        t0 = time.perf_counter()
        sel = selection(cache, name, args.repeats, [dict(CALIBRATED_OPTIONS), *args.candidate])
        t_sel = sel.get("seconds", time.perf_counter() - t0)
        sel["rows"] = [{**r, "name": _short(r["name"])} for r in sel["rows"]]
        auto = min(sel["rows"][:len(AUTO_CANDIDATES)], key=lambda r: r["score"])
        by = {row["name"]: row for row in sel["rows"]}
        runs = [("default", dict(CALIBRATED_OPTIONS), 1000, 1), ("paper", {}, 1000, 1),
                (f"auto: {auto['name']}", dict(auto["options"]), 1000, 1)]
        runs += [(f"candidate: {_row(sel, c)['name']}", c, 1000, 1) for c in args.candidate]
        if name == "stones" and args.stones_10000:
            runs.append(("default", dict(CALIBRATED_OPTIONS), 10000, 2))
        for label, opts, n, seed in runs:
            r = generated(cache, name, label.split(":")[0], opts, n, seed)
            rows.append((name, len(ds.radii), label, n, r))
            print(name, label, n, f"{r['total_s']:.0f} s", flush=True)
        oracle = np.asarray(sel["oracle"]["fold_scores"])
        spread = float(np.std(oracle, ddof=1) / np.sqrt(len(oracle)))
        best = min(sel["rows"], key=lambda r: r["score"])
        diff = (np.asarray(_row(sel, CALIBRATED_OPTIONS)["fold_scores"])
                - np.asarray(best["fold_scores"]))
        paired = float(np.std(diff, ddof=1) / np.sqrt(len(diff))) if diff.any() else 0.0
        held.append((name, _row(sel, CALIBRATED_OPTIONS)["score"], by["paper"]["score"],
                     best["name"], best["score"], float(oracle.mean()), spread, len(oracle),
                     t_sel, paired, [(_row(sel, c)["name"], _row(sel, c)["score"])
                                     for c in args.candidate]))
    print()
    print("KS p against the material's own grains (exact descriptors of its meshes), generated "
          "grains measured on their radial meshes; passes: p >= 0.05 of 7; acceptance of the "
          "calibration")
    print("| material (grains) | generator | n | " + " | ".join(SHORT[k] for k in SEVEN)
          + " | passes | acceptance | time |")
    print("|---" * (len(SEVEN) + 6) + "|")
    for name, g, label, n, r in rows:
        ps = [r["ks"][k][1] for k in SEVEN]
        cells = [(f"**{p:.2g}**" if p < 0.05 else f"{p:.2g}") for p in ps]
        acc = "" if r["acceptance"] is None else f"{r['acceptance']:.3f}"
        print(f"| {name} ({g}) | {label} | {n} | " + " | ".join(cells)
              + f" | {sum(p >= 0.05 for p in ps)} | {acc} | {r['total_s']:.0f} s |")
    print()
    print(f"Held out: {args.repeats} x 3 folds, 300 generated grains per part; score = mean over "
          "the parts of the worst descriptor's KS D (lower is better); oracle: the training "
          "grains resampled, +- its standard error over the parts")
    print("| material | default | paper | best candidate | best | oracle | default - best "
          "(paired s.e.) | at the best (<= oracle s.e.) | time |")
    print("|---|---|---|---|---|---|---|---|---|")
    for name, d, pa, bname, b, o, s, _parts, t_sel, paired, _ in held:
        print(f"| {name} | {d:.3f} | {pa:.3f} | {bname} | {b:.3f} | {o:.3f} +- {s:.3f} | "
              f"{d - b:+.3f} ({paired:.3f}) | {'yes' if d - b <= s else 'no'} | {t_sel:.0f} s |")
    for name, *_rest, extra in held:
        for cname, score in extra:
            print(f"held out, {name}, candidate {cname}: {score:.3f}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
