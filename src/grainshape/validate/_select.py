"""Choosing the generator options on the user's own grains, by held-out validation.

:func:`select_generator` (``grainshape generate --preset auto``) scores candidate generator
options -- the published method, log radii and size/shape separation with several energy
thresholds and with all modes -- by cross-validation against the **original** grains:

* the grains are cut at random into ``folds`` parts (3: a held-out third each time);
* for each fold, a shape model and the candidate generator are fitted on the other parts, and
  ``n_generated`` grains are compared with the held-out originals (exact mesh descriptors of
  ``dataset.properties``: two-sample KS statistic ``D`` per descriptor);
* a candidate's score is the mean over the folds of its **worst** descriptor's ``D`` (every
  descriptor must match, so the worst one decides);
* calibrated candidates (``calibrate``: :mod:`grainshape.generate._calibration`) are
  calibrated on the training folds' originals only, never on the held-out ones;
* the candidate with the lowest score is picked, and the selection says which, with its score,
  the runner-up's and the published method's. No threshold is fixed in advance: the energy
  grid is searched on the grains given;
* the yardstick is the **oracle**: a perfect generator of the training folds (``n_generated``
  draws with replacement from the training originals' own descriptors, median of 20 draws),
  scored the same way. No generator fitted on the training folds can be expected to do better;
  a candidate at the oracle's score is as close to the held-out grains as the training grains
  themselves are;
* ``repeats`` repeats the whole cross-validation on new random splits (the scores are then
  means over ``repeats * folds`` held-out parts): with some hundred grains one 3-fold split
  cannot separate candidates closer than a few hundredths of D.

Angularity is scored too when the reference has it (``dataset.properties["angularity"]``
or ``reference=``), and only for the ``top`` best candidates of the other descriptors (it
resamples every generated surface: about 0.05 s a grain at 500 directions).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field
from types import SimpleNamespace

import numpy as np

from .._params import check_int
from ..errors import ParameterError

__all__ = ["AUTO_CANDIDATES", "Selection", "select_generator"]

_ENERGIES = (0.95, 0.975, 0.99, 0.995)
#: The descriptors of the calibrated candidates.
CALIBRATED = ("volume", "area", "mean_radius", "elongation", "flatness", "sphericity", "convexity")
#: The candidates of ``--preset auto`` (generator options); the first is the published method.
AUTO_CANDIDATES: tuple[dict, ...] = (
    {},
    {"transform": "log"},
    {"normalize": "mean_radius", "transform": "log"},
    *({"transform": "log", "energy": e} for e in _ENERGIES),
    *({"normalize": "mean_radius", "transform": "log", "energy": e} for e in _ENERGIES),
    # descriptor calibration on the training originals (grainshape.generate._calibration)
    {"calibrate": CALIBRATED},
    {"normalize": "mean_radius", "transform": "log", "calibrate": CALIBRATED},
    {"normalize": "mean_radius", "transform": "log", "energy": 0.99, "calibrate": CALIBRATED},
)
#: Draws of the oracle per held-out part (the median of their worst D is its score).
_ORACLE_DRAWS = 20
_SEVEN = ("volume", "area", "mean_radius", "elongation", "flatness", "sphericity", "convexity")


def _calibrated(options: dict) -> tuple[str, ...]:
    from ..generate._generator import calibrate_names

    return calibrate_names(options.get("calibrate")) or ()


def _name(options: dict) -> str:
    from ._results import variant_name

    return variant_name("gaussian", "exact", options).replace("gaussian/exact", "").strip(" []") \
        or "paper"


@dataclass(frozen=True)
class Selection:
    """What :func:`select_generator` picked, and why.

    Attributes
    ----------
    options : dict
        The picked generator options (``GrainGenerator(**options)``).
    name : str
        Their short name ("paper", "mean_radius, log, energy=0.99"...).
    rows : tuple of dict
        One per candidate: ``name, options, n_modes, score, worst, fold_scores`` (score: mean
        over folds of the worst descriptor's KS D against the held-out originals).
    descriptors : tuple of str
        The descriptors scored.
    reason : str
        One sentence: what was picked and why.
    oracle : dict
        The yardstick, scored the same way on the same held-out parts: ``score`` and
        ``fold_scores`` of a perfect generator of the training grains (their own descriptors
        resampled); no candidate can be expected to score lower, up to the draws' noise.
    """

    options: dict
    name: str
    rows: tuple = field(default_factory=tuple)
    descriptors: tuple = ()
    reason: str = ""
    oracle: dict = field(default_factory=dict)

    def to_dict(self) -> dict:
        return {"options": dict(self.options), "name": self.name, "rows": list(self.rows),
                "descriptors": list(self.descriptors), "reason": self.reason,
                "oracle": dict(self.oracle)}


def _measure(radii, directions, names: Sequence[str], with_angularity: bool) -> dict:
    from ..geometry import angularity, radial_properties
    from ..radial import radial_mesh

    table = radial_properties(radii, directions, descriptors=tuple(names)).table()
    out = {k: np.asarray(table[k], dtype=float) for k in names}
    if with_angularity:
        out["angularity"] = angularity([radial_mesh(r, directions) for r in radii])
    return out


def select_generator(dataset, *, candidates: Sequence[dict] = AUTO_CANDIDATES, folds: int = 3,
                     n_generated: int = 300, reference: dict | None = None, top: int = 3,
                     repeats: int = 1, rng=0) -> Selection:
    """Pick generator options by held-out validation against the original grains.

    Parameters
    ----------
    dataset : RadialDataset
        The real grains (``radii``, ``directions``, ``properties`` with the exact descriptors of
        the original meshes).
    candidates : sequence of dict
        Generator options to compare (default :data:`AUTO_CANDIDATES`).
    folds : int
        Number of held-out parts (at least 2; each needs 3 grains, its complement 3).
    n_generated : int
        Grains generated per candidate and fold.
    reference : dict, optional
        Descriptors of the original grains (default ``dataset.properties``); an
        ``"angularity"`` entry makes angularity part of the score of the ``top`` candidates.
    top : int
        Candidates re-scored with angularity.
    repeats : int
        Cross-validations on independent random splits; the scores are means over all
        ``repeats * folds`` held-out parts.
    rng : int or Generator
        Seeds the splits, every generated set and the oracle's draws.

    Returns
    -------
    Selection
    """
    from ..generate import GrainGenerator
    from ..pod import ShapeModel

    folds = check_int(folds, "folds", low=2)
    n_generated = check_int(n_generated, "n_generated", low=10)
    top = check_int(top, "top", low=1)
    repeats = check_int(repeats, "repeats", low=1)
    candidates = [dict(c) for c in candidates]
    if not candidates:
        raise ParameterError("`candidates` must hold at least one set of options, got none")
    radii = np.asarray(dataset.radii, dtype=float)
    n = len(radii)
    if n < 3 * folds:
        raise ParameterError(f"`folds`={folds} needs at least {3 * folds} grains, got {n}")
    ref = dict(reference if reference is not None else getattr(dataset, "properties", {}) or {})
    names = tuple(k for k in _SEVEN if k in ref
                  and np.count_nonzero(np.isfinite(np.asarray(ref[k], dtype=float))) >= 3)
    if not names:
        raise ParameterError("the original grains' descriptors are missing: `dataset.properties`"
                             f" (or `reference`) must hold some of {_SEVEN}")
    ref = {k: np.asarray(v, dtype=float) for k, v in ref.items()}
    # a calibrated candidate needs the originals' values of its descriptors
    candidates = [c for c in candidates if all(k in names for k in _calibrated(c))]
    with_ang = "angularity" in ref and len(ref["angularity"]) == n
    g = np.random.default_rng(rng)
    # held-out parts: (test, train) index pairs, ``folds`` per repeat; the splits come first
    # from the stream, so they do not depend on the candidates
    parts = []
    for _ in range(repeats):
        part = np.array_split(g.permutation(n), folds)
        parts += [(np.sort(part[f]),
                   np.sort(np.concatenate([part[j] for j in range(folds) if j != f])))
                  for f in range(folds)]
    seeds = g.integers(0, 2**32, size=(len(candidates), repeats * folds))
    from .._kstest import ks_statistic

    def fit(train, opts):
        sub = SimpleNamespace(radii=radii[train], directions=dataset.directions,
                              names=tuple(np.asarray(getattr(dataset, "names", ()) or
                                                     [f"g{i}" for i in range(n)])[train]),
                              unit=getattr(dataset, "unit", ""), provenance={})
        model = ShapeModel().fit(sub)
        opts = dict(opts)
        if opts.get("n_modes") is not None:
            opts["n_modes"] = min(opts["n_modes"], model.coefficients_.shape[1])
        cal = _calibrated(opts)
        reference = {k: ref[k][train] for k in cal} if cal else None
        return GrainGenerator(**opts).fit(model, reference=reference)

    def score(ci: int, opts: dict, angular: bool):
        per_fold, worst, k = [], [], None
        for f, (test, train) in enumerate(parts):
            gen = fit(train, opts)
            k = int(getattr(gen, "n_modes_", None) or gen.n_modes)
            sample = gen.sample(n_generated, int(seeds[ci, f]))
            table = _measure(np.asarray(sample.radii), dataset.directions, names, angular)
            ds = {d: ks_statistic(ref[d][test][np.isfinite(ref[d][test])], table[d])
                  for d in table}
            d_worst = max(ds, key=ds.get)
            per_fold.append(float(ds[d_worst]))
            worst.append(d_worst)
        return float(np.mean(per_fold)), max(set(worst), key=worst.count), per_fold, k

    def oracle(angular: bool) -> list[float]:
        """Worst D of the training originals resampled, per held-out part."""
        names_ = names + (("angularity",) if angular else ())
        og = np.random.default_rng(seeds[0, 0] ^ 0x5EED)
        per_fold = []
        for test, train in parts:
            draws = []
            for _ in range(_ORACLE_DRAWS):
                pick = og.choice(train, n_generated)
                draws.append(max(ks_statistic(ref[d][test][np.isfinite(ref[d][test])],
                                              ref[d][pick][np.isfinite(ref[d][pick])])
                                 for d in names_))
            per_fold.append(float(np.median(draws)))
        return per_fold

    rows = []
    for ci, opts in enumerate(candidates):
        s, w, per_fold, k = score(ci, opts, False)
        rows.append({"name": _name(opts), "options": opts, "n_modes": k, "score": s,
                     "worst": w, "fold_scores": per_fold, "with_angularity": False})
    described = names
    if with_ang:
        order = sorted(range(len(rows)), key=lambda i: rows[i]["score"])[:top]
        for ci in order:
            s, w, per_fold, k = score(ci, candidates[ci], True)
            rows[ci].update(score=s, worst=w, fold_scores=per_fold, with_angularity=True)
        described = names + ("angularity",)
        pool = order
    else:
        pool = list(range(len(rows)))
    ranked = sorted(pool, key=lambda i: rows[i]["score"])
    best = rows[ranked[0]]
    runner = rows[ranked[1]] if len(ranked) > 1 else None
    paper = next((r for r in rows if not r["options"]), None)
    oracle_folds = oracle(with_ang)
    oracle_score = float(np.mean(oracle_folds))
    held = (f"{folds} held-out folds" if repeats == 1
            else f"{repeats} x {folds} held-out folds")
    reason = (f"picked '{best['name']}' ({best['n_modes']} modes): over {held} "
              f"of the {n} grains, the worst of the {len(described)} descriptors "
              f"({', '.join(described)}) differs from the held-out originals by a KS D of "
              f"{best['score']:.3f} on average (mostly {best['worst']})")
    if runner is not None:
        reason += f", against {runner['score']:.3f} for '{runner['name']}'"
    if paper is not None and paper is not best and paper is not runner:
        reason += f" and {paper['score']:.3f} for the published method"
    reason += (f"; a perfect generator of the training grains (their own descriptors "
               f"resampled) scores {oracle_score:.3f}")
    return Selection(options=dict(best["options"]), name=best["name"], rows=tuple(rows),
                     descriptors=described, reason=reason + ".",
                     oracle={"score": oracle_score, "fold_scores": oracle_folds})
