"""Which generator should be the default? Repeated held-out validation against the originals.

``grainshape.validate.select_generator`` (what ``--preset auto`` runs) on the 132 embedded stones
at the default analysis (500 directions, two-stage path), with ``--repeats`` independent random
3-fold splits (default 6: 18 held-out thirds of 44 stones). For each candidate generator: the mean
over the held-out parts of its worst descriptor's KS D against the held-out **original** meshes
(seven descriptors, 300 generated grains per part), its paired difference with the published
method (mean and standard error over the parts, and how many parts it wins), and its difference
with the **oracle**, a perfect generator of the training stones (their own descriptors
resampled), which no generator fitted on them can be expected to beat.

    nice .venv/bin/python benchmarks/default_choice.py          # about 15 minutes on 2 cores

One 3-fold split cannot separate candidates closer than a few hundredths of D (the fold-to-fold
spread of one candidate is about 0.05); the repeats can.
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))

CALIBRATED = ("convexity", "sphericity")
#: The candidates: the published method, the same calibrated, size/shape separation with log
#: radii (all modes, and an energy threshold), with and without calibration, and the calibration
#: extended to flatness (which the two-descriptor one moves down).
CANDIDATES = (
    {},
    {"calibrate": CALIBRATED},
    {"normalize": "mean_radius", "transform": "log"},
    {"normalize": "mean_radius", "transform": "log", "calibrate": CALIBRATED},
    {"normalize": "mean_radius", "transform": "log", "energy": 0.99, "calibrate": CALIBRATED},
    {"normalize": "mean_radius", "transform": "log",
     "calibrate": (*CALIBRATED, "flatness")},
)


def main(argv=None) -> int:
    import original_match as om

    from grainshape.validate import select_generator

    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--repeats", type=int, default=6)
    p.add_argument("--generated", type=int, default=300, help="grains per held-out part")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--cache", default="/tmp/grainshape-original-match",
                   help="cache of benchmarks/original_match.py (the radial dataset)")
    p.add_argument("--json", help="write the selection (every part's scores) as JSON")
    args = p.parse_args(argv)
    t0 = time.perf_counter()
    ds = om.dataset(om.Cache(Path(args.cache)), 500, "two-stage")
    sel = select_generator(ds, candidates=CANDIDATES, n_generated=args.generated,
                           repeats=args.repeats, rng=args.seed)
    oracle = np.asarray(sel.oracle["fold_scores"])
    paper = np.asarray(next(r for r in sel.rows if not r["options"])["fold_scores"])
    parts = len(oracle)
    print(f"{len(ds.radii)} stones, 500 directions, two-stage; {args.repeats} x 3 folds = {parts} "
          f"held-out parts, {args.generated} generated grains each "
          f"({time.perf_counter() - t0:.0f} s)")
    print("score: mean over the parts of the worst descriptor's KS D against the held-out "
          "originals (lower is better); +- is the standard error of the paired difference")
    print("| candidate | modes | score | minus paper | parts won against paper | minus oracle |")
    print("|---|---|---|---|---|---|")

    def se(x):
        return float(np.std(x, ddof=1) / np.sqrt(len(x)))

    for r in sorted(sel.rows, key=lambda r: r["score"]):
        f = np.asarray(r["fold_scores"])
        d, e = f - paper, f - oracle
        won = "" if not r["options"] else f"{int(np.sum(d < 0))} / {parts}"
        vs_paper = "" if not r["options"] else f"{d.mean():+.3f} +- {se(d):.3f}"
        print(f"| {r['name']} | {r['n_modes']} | {f.mean():.3f} | {vs_paper} | {won} | "
              f"{e.mean():+.3f} +- {se(e):.3f} |")
    print(f"| oracle: the training stones resampled | | {oracle.mean():.3f} | "
          f"{(oracle - paper).mean():+.3f} +- {se(oracle - paper):.3f} | | |")
    print(sel.reason)
    if args.json:
        import json

        Path(args.json).write_text(json.dumps(sel.to_dict(), indent=1, default=list))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
