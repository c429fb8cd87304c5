"""The results of the validation study (:func:`grainshape.validate.validation_study`):
:class:`ValidationReport` with its :class:`HeldoutCheck` and :class:`VariantScore` s, their JSON,
CSV and printed tables."""

from __future__ import annotations

import math
import os
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from .._files import atomic_write, write_json
from ._ks import DependenceComparison, KSTable

__all__ = ["ValidationReport", "VariantScore", "HeldoutCheck", "variant_name"]

_CSV_FIELDS = ("check", "set", "descriptor", "statistic", "pvalue", "n_real", "n_other",
               "real_median", "other_median")


def variant_name(copula: str, marginal: str, options: dict | None = None) -> str:
    """``"gaussian/exact"``...; ``"normal"`` for the multivariate normal (no marginals).

    Generator options follow in brackets, in a fixed order:
    ``"gaussian/exact [mean_radius, log, energy=0.98]"``.
    """
    base = "normal" if copula == "normal" else f"{copula}/{marginal}"
    options = dict(options or {})
    parts = []
    if options.get("normalize") is not None:
        parts.append(str(options["normalize"]))
    if options.get("transform", "linear") != "linear":
        parts.append(str(options["transform"]))
    for key in ("energy", "n_modes", "radius_floor"):
        if options.get(key) is not None:
            parts.append(f"{key}={options[key]:g}")
    if options.get("calibrate") is not None:
        from ..generate._generator import calibrate_names

        parts.append("calibrate=" + "+".join(calibrate_names(options["calibrate"])))
    return f"{base} [{', '.join(parts)}]" if parts else base


def _clean(obj):
    """JSON-safe copy: numpy scalars to Python, non-finite floats to None."""
    if isinstance(obj, dict):
        return {str(k): _clean(v) for k, v in obj.items()}
    if isinstance(obj, list | tuple):
        return [_clean(v) for v in obj]
    if isinstance(obj, np.ndarray):
        return _clean(obj.tolist())
    if isinstance(obj, np.generic):
        obj = obj.item()
    if isinstance(obj, float) and not math.isfinite(obj):
        return None
    return obj


@dataclass(frozen=True)
class VariantScore:
    """How one copula / marginal variant matches the real grains.

    Attributes
    ----------
    name, copula, marginal : str
    mean_statistic : float
        Mean KS statistic over descriptors and sizes (lower is better).
    max_statistic : float
    min_pvalue : float
    rejection_rate : float
        Of the largest set.
    tables : dict of int to KSTable
        Per set size, generated vs real radial descriptors.
    options : dict
        Generator options of the variant (``normalize``, ``transform``, ``energy``...).
    n_modes : int
        Modes generated (chosen by ``energy`` when given).
    seed_statistics : tuple of float
        Mean KS statistic of each replicate set (independent seeds; the first is
        ``mean_statistic``). More than one only for the variants replicated to measure the
        seed-to-seed spread (see :func:`validation_study`).
    """

    name: str
    copula: str
    marginal: str
    mean_statistic: float
    max_statistic: float
    min_pvalue: float
    rejection_rate: float
    tables: dict = field(default_factory=dict)
    options: dict = field(default_factory=dict)
    n_modes: int = 0
    seed_statistics: tuple = ()

    @property
    def spread(self) -> float:
        """Standard deviation of :attr:`seed_statistics` (NaN with fewer than 2 replicates)."""
        s = np.asarray(self.seed_statistics, dtype=float)
        return float(np.std(s, ddof=1)) if len(s) >= 2 else float("nan")

    def to_dict(self) -> dict:
        return {"name": self.name, "copula": self.copula, "marginal": self.marginal,
                "options": dict(self.options), "n_modes": self.n_modes,
                "mean_statistic": self.mean_statistic, "max_statistic": self.max_statistic,
                "min_pvalue": self.min_pvalue, "rejection_rate": self.rejection_rate,
                "seed_statistics": list(self.seed_statistics), "spread": self.spread,
                "tables": {str(k): t.to_dict() for k, t in self.tables.items()}}


@dataclass(frozen=True)
class HeldoutCheck:
    """Generator refitted on a random share of the real grains, compared with the rest.

    Attributes
    ----------
    n_train, n_test, n_generated : int
    vs_test : KSTable
        Generated vs the held-out grains (radial descriptors).
    vs_train : KSTable
        Generated vs the grains it was fitted on.
    train_vs_test : KSTable
        The real training grains vs the held-out ones: the reference. When the two real halves
        already differ, no generator fitted on one can match the other better.
    test_names : tuple of str
    seed : int
    vs_test_exact : KSTable or None
        Generated vs the exact properties of the held-out grains' original meshes (None when
        the dataset has none).
    oracle_vs_test, oracle_vs_test_exact : KSTable or None
        The oracle beside :attr:`vs_test` and :attr:`vs_test_exact`: a perfect generator of the
        training grains (their own values drawn with replacement into a set of
        ``n_generated``) against the held-out grains. A descriptor the oracle fails as well
        differs between the two parts of the split, not because of the generator.
    """

    n_train: int
    n_test: int
    n_generated: int
    vs_test: KSTable
    vs_train: KSTable
    train_vs_test: KSTable
    test_names: tuple[str, ...]
    seed: int
    vs_test_exact: KSTable | None = None
    oracle_vs_test: KSTable | None = None
    oracle_vs_test_exact: KSTable | None = None

    def to_dict(self) -> dict:
        return {"n_train": self.n_train, "n_test": self.n_test, "n_generated": self.n_generated,
                "vs_test": self.vs_test.to_dict(), "vs_train": self.vs_train.to_dict(),
                "train_vs_test": self.train_vs_test.to_dict(),
                "vs_test_exact": (None if self.vs_test_exact is None
                                  else self.vs_test_exact.to_dict()),
                "oracle_vs_test": (None if self.oracle_vs_test is None
                                   else self.oracle_vs_test.to_dict()),
                "oracle_vs_test_exact": (None if self.oracle_vs_test_exact is None
                                         else self.oracle_vs_test_exact.to_dict()),
                "test_names": list(self.test_names), "seed": self.seed}


@dataclass(frozen=True)
class ValidationReport:
    """Results of :func:`validation_study`.

    Attributes
    ----------
    sizes : tuple of int
    default_variant : str
        The generator of the main tables (``"gaussian/exact"``: the paper's method).
    radial : dict of int to KSTable
        Per size: generated vs the real grains' radial-mesh descriptors.
    exact : dict of int to KSTable
        Per size: generated vs the exact properties of the original meshes (descriptors the
        dataset provides).
    rejection_rates : dict of int to float
    seeds : dict of int to int
        Seed of each generated set (``GrainGenerator.sample(size, seed)`` regenerates it).
    heldout : HeldoutCheck or None
    coefficient_dependence : DependenceComparison
    descriptor_dependence : DependenceComparison
    variants : tuple of VariantScore
    best : str
        Name of the variant with the lowest mean KS statistic.
    ties : tuple of str
        Variants whose mean KS statistic is within ``2 * best_spread`` of the best one's (the
        best included): their ranking is within the seed-to-seed noise, call them a tie.
    best_spread : float
        Seed-to-seed standard deviation of the best variant's mean KS statistic (NaN when
        ``spread_seeds < 2``).
    settings : dict
        n_real, n_modes, descriptors, variant sizes, seed, radius floor...
    """

    sizes: tuple[int, ...]
    default_variant: str
    radial: dict
    exact: dict
    rejection_rates: dict
    seeds: dict
    heldout: HeldoutCheck | None
    coefficient_dependence: DependenceComparison
    descriptor_dependence: DependenceComparison
    variants: tuple[VariantScore, ...]
    best: str
    settings: dict = field(default_factory=dict)
    ties: tuple[str, ...] = ()
    best_spread: float = float("nan")

    def to_dict(self) -> dict:
        return _clean({
            "sizes": list(self.sizes), "default_variant": self.default_variant,
            "radial": {str(k): t.to_dict() for k, t in self.radial.items()},
            "exact": {str(k): t.to_dict() for k, t in self.exact.items()},
            "rejection_rates": {str(k): v for k, v in self.rejection_rates.items()},
            "seeds": {str(k): v for k, v in self.seeds.items()},
            "heldout": None if self.heldout is None else self.heldout.to_dict(),
            "coefficient_dependence": self.coefficient_dependence.to_dict(),
            "descriptor_dependence": self.descriptor_dependence.to_dict(),
            "variants": [v.to_dict() for v in self.variants], "best": self.best,
            "ties": list(self.ties), "best_spread": self.best_spread,
            "settings": self.settings,
        })

    def to_json(self, path: str | os.PathLike) -> Path:
        """Write :meth:`to_dict` as JSON (atomically; non-finite numbers become null)."""
        return write_json(path, self.to_dict())

    def summary_tables(self) -> list[tuple]:
        """Printable ``(title, headers, rows)`` tables: KS p-values per set size (exact original
        meshes first, then radial meshes), the held-out check beside its oracle, the dependence
        checks and the variants (the default generator among them). The first title names the
        generator of the sets with every option (``settings["generator"]``)."""
        descriptors = self.radial[self.sizes[0]].descriptors
        headers = ("set size", "rejection %", *(f"p {d}" for d in descriptors))
        tables = []
        generator = self.settings.get("generator")
        named = f"Generator of the sets: {generator}\n" if generator else ""
        n_ang = int(self.settings.get("angularity") or 0)
        subset = (f"; angularity on the first {n_ang} grains of each set"
                  if n_ang and "angularity" in descriptors else "")
        # the original scans first: they are what the generated grains must be like; the
        # radial meshes (like for like) beside them
        for title, per_size in (("generated vs real grains (original meshes, exact)", self.exact),
                                ("generated vs real grains (radial meshes)", self.radial)):
            rows = [(size, 100.0 * self.rejection_rates[size],
                     *(per_size[size].pvalue(d) if d in per_size[size].descriptors
                       else float("nan") for d in descriptors))
                    for size in self.sizes if size in per_size]
            if rows:
                tables.append((f"{named}KS p-values, {title}{subset}", headers, rows))
                named = ""
        if self.heldout is not None:
            h = self.heldout
            for what, table, oracle in (
                    ("original meshes, exact", h.vs_test_exact, h.oracle_vs_test_exact),
                    ("radial meshes", h.vs_test, h.oracle_vs_test)):
                if table is not None:
                    tables.append((f"Held-out check: {h.n_generated} grains generated from a "
                                   f"model of {h.n_train} grains, against the {h.n_test} held "
                                   f"out ({what}){subset}; beside it the oracle, a perfect "
                                   f"copy of the {h.n_train} training grains ({h.n_generated} "
                                   "drawn from them): a test the oracle fails too is the "
                                   "split's, not the generator's",
                                   *_with_oracle(table, oracle)))
        dep_rows = [(d.label, d.max_abs_diff, d.mean_abs_diff)
                    for d in (self.coefficient_dependence, self.descriptor_dependence)]
        tables.append(("Dependence: Kendall tau, real against generated",
                       ("pairs", "max |diff|", "mean |diff|"), dep_rows))

        def mark(name):
            default = " (default)" if name == self.default_variant else ""
            if name == self.best:
                return f"{default} (best)"
            return default + (" (tie)" if name in self.ties else "")

        var_rows = [(v.name + mark(v.name), v.mean_statistic, v.min_pvalue)
                    for v in self.variants]
        tables.append((f"Generator variants: lower mean KS statistic is closer; seed-to-seed "
                       f"spread of the best {self.best_spread:.3g}, variants within twice that "
                       "are ties", ("variant", "mean KS statistic", "min p-value"), var_rows))
        return tables

    def summary_rows(self) -> list[dict]:
        """Flat rows (keys ``check, set, descriptor, statistic, pvalue, n_real, n_other,
        real_median, other_median``) of every KS test and summary, for printing or CSV."""
        rows: list[dict] = []

        def add(check: str, set_: str, table: KSTable) -> None:
            for r in table.rows:
                rows.append({"check": check, "set": set_, **r.to_dict()})

        for size in self.sizes:
            add("generated vs real radial", str(size), self.radial[size])
        for size in self.sizes:
            if size in self.exact:
                add("generated vs real exact mesh", str(size), self.exact[size])
        if self.heldout is not None:
            h = self.heldout
            if h.vs_test_exact is not None:
                add("held-out: generated vs test exact mesh", str(h.n_generated),
                    h.vs_test_exact)
            if h.oracle_vs_test_exact is not None:
                add("held-out: oracle vs test exact mesh", str(h.n_generated),
                    h.oracle_vs_test_exact)
            add("held-out: generated vs test", str(h.n_generated), h.vs_test)
            if h.oracle_vs_test is not None:
                add("held-out: oracle vs test", str(h.n_generated), h.oracle_vs_test)
            add("held-out: generated vs train", str(h.n_generated), h.vs_train)
            add("held-out: real train vs test", str(h.n_train), h.train_vs_test)
        for dep in (self.coefficient_dependence, self.descriptor_dependence):
            for what, value in (("max |tau diff|", dep.max_abs_diff),
                                ("mean |tau diff|", dep.mean_abs_diff)):
                rows.append({"check": "dependence", "set": dep.label, "descriptor": what,
                             "statistic": value, "pvalue": None, "n_real": dep.n_real,
                             "n_other": dep.n_other, "real_median": None, "other_median": None})
        for v in self.variants:
            mark = (" (best)" if v.name == self.best
                    else " (tie with best)" if v.name in self.ties else "")
            rows.append({"check": "variant" + mark,
                         "set": v.name, "descriptor": "mean KS statistic",
                         "statistic": v.mean_statistic, "pvalue": v.min_pvalue, "n_real": None,
                         "n_other": None, "real_median": None, "other_median": None})
        return rows

    def to_csv(self, path: str | os.PathLike) -> Path:
        """Write :meth:`summary_rows` as CSV (atomically; empty cells for missing values)."""
        import csv

        with atomic_write(path, "w") as handle:
            writer = csv.DictWriter(handle, fieldnames=list(_CSV_FIELDS))
            writer.writeheader()
            for row in self.summary_rows():
                writer.writerow({k: ("" if row.get(k) is None else row[k]) for k in _CSV_FIELDS})
        return Path(path)


def _with_oracle(table: KSTable, oracle: KSTable | None) -> tuple[tuple, list[tuple]]:
    """The held-out KS table with the oracle's statistic and p-value beside each descriptor."""
    headers, rows = table.summary_table()
    if oracle is None:
        return headers, rows
    at = headers.index("pvalue") + 1
    known = set(oracle.descriptors)
    out = []
    for row, r in zip(rows, table.rows, strict=True):
        extra = ((oracle.statistic(r.descriptor), oracle.pvalue(r.descriptor))
                 if r.descriptor in known else (float("nan"), float("nan")))
        out.append((*row[:at], *extra, *row[at:]))
    return (*headers[:at], "oracle statistic", "oracle pvalue", *headers[at:]), out
