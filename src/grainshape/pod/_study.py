"""How many POD modes do the grains need? Reconstruction study and held-out check.

:func:`reconstruction_study` follows the paper: for each POD error threshold it keeps the smallest
number of modes ``k`` reaching it, rebuilds every grain from ``k`` modes and compares the
distributions of the shape descriptors of the rebuilt grains with those of the real grains by
two-sample Kolmogorov-Smirnov tests. The real grains are taken two ways: (a) ``"radial"``, the
radial meshes of their full radii (same discretisation as the rebuilt grains, so only the
truncation differs) and (b) ``"original"``, the exact properties of the original meshes
(``dataset.properties``). It also gathers the arrays of the paper's figures (energy curve,
progressive reconstruction of one grain, first modes, grains rebuilt from mode 1).

:func:`heldout_study` fits the POD on a random part of the grains and measures the projection
error of the others, next to the training error curve: the error a new grain of the same material
would have.
"""

from __future__ import annotations

import csv
import numbers
import os
from dataclasses import dataclass, field

import numpy as np

from .._files import atomic_write
from .._params import check_float, check_int
from ..errors import ParameterError
from ._inputs import _check_radii, _is_dataset, _weights_or_uniform
from ._model import ShapeModel

__all__ = ["reconstruction_study", "ReconstructionStudy", "heldout_study", "HeldoutStudy"]

_FIRST = ("area", "volume", "mean_radius")
_REFERENCES = ("radial", "original")


def _split(n: int, fraction: float, rng) -> tuple[np.ndarray, np.ndarray]:
    """Sorted (train, test) index arrays: a random ``fraction`` of ``n`` items for training."""
    fraction = check_float(fraction, "fraction", low=0.0, high=1.0, low_open=True, high_open=True)
    n_train = int(round(fraction * n))
    if n_train < 2 or n_train > n - 1:
        raise ParameterError(f"`fraction` {fraction} of {n} grains gives {n_train} training grains; "
                             "need at least 2 for the fit and 1 held out")
    perm = np.random.default_rng(rng).permutation(n)
    return np.sort(perm[:n_train]), np.sort(perm[n_train:])


def _table(descriptors) -> dict[str, np.ndarray]:
    table = descriptors.table() if hasattr(descriptors, "table") else dict(descriptors)
    return {k: np.asarray(v, dtype=np.float64) for k, v in table.items()}


def _descriptor_names(rebuilt: dict, radial: dict, original: dict, n: int) -> tuple[str, ...]:
    """Descriptors present as (n,) arrays in all three tables: area, volume, mean_radius first."""
    def ok(table, key):
        return key in table and np.shape(table[key]) == (n,)

    keys = [k for k in rebuilt if ok(rebuilt, k) and ok(radial, k) and ok(original, k)]
    return tuple([k for k in _FIRST if k in keys] + [k for k in keys if k not in _FIRST])


@dataclass(frozen=True, eq=False)
class ReconstructionStudy:
    """The grains rebuilt from few POD modes, compared with the real ones.

    Attributes
    ----------
    thresholds : (T,) float64 array
        POD error thresholds.
    n_modes : (T,) int64 array
        Smallest ``k`` with ``error(k) <= threshold``.
    energy_at_threshold : (T,) float64 array
        ``energy(k)`` of those ``k``.
    descriptors : tuple of str
        Compared descriptors (area is the paper's "surface").
    ks_statistic, ks_pvalue : dict
        ``{reference: {descriptor: (T,) array}}`` for the references ``"radial"`` (radial meshes of
        the full radii) and ``"original"`` (exact properties of the original meshes): two-sample
        KS statistic and p-value (:func:`grainshape._kstest.ks_2samp`, scipy's to a few ulps) of rebuilt against real grains.
    relative_error : dict
        ``{reference: {"volume_median", "volume_max", "area_median", "area_max": (T,) array}}``:
        median and maximum over grains of ``|rebuilt - real| / real``.
    energy_k, energy, error : (K,) arrays
        The energy table for ``k = 1..K``.
    n_modes_90, n_modes_99 : int
        Modes needed for 90 % and 99 % of the energy.
    first_mode_energy : float
        ``energy(1)``.
    grain_index : int
        Grain of the progressive reconstruction; ``grain_name`` its name.
    progressive_k : (P,) int64 array
        ``1..min(n_progressive, K)``.
    progressive_radii : (P, M) float64 array
        That grain rebuilt from the first ``k`` modes, for each ``k`` of ``progressive_k``.
    grain_radii : (M,) float64 array
        Its real radii.
    mean : (M,) float64 array
        Mean radial function of the model.
    mode_index : (Q,) int64 array
        ``1..min(n_shown_modes, K)``.
    modes : (Q, M) float64 array
        The raw first modes (weighted-orthonormal).
    mode_scale : float
        ``c`` of the mode pictures.
    mode_minus, mode_plus : (Q, M) float64 arrays
        ``mean -/+ c sqrt(lambda_i) phi_i``.
    first_mode_radii : (G, M) float64 array
        Every grain rebuilt from the mean and mode 1 alone.
    names : tuple of str
        Grain names.
    directions : DirectionSet or None
        The direction set, to turn radii into meshes.
    """

    thresholds: np.ndarray
    n_modes: np.ndarray
    energy_at_threshold: np.ndarray
    descriptors: tuple[str, ...]
    ks_statistic: dict
    ks_pvalue: dict
    relative_error: dict
    energy_k: np.ndarray
    energy: np.ndarray
    error: np.ndarray
    n_modes_90: int
    n_modes_99: int
    first_mode_energy: float
    grain_index: int
    grain_name: str
    progressive_k: np.ndarray
    progressive_radii: np.ndarray = field(repr=False)
    grain_radii: np.ndarray = field(repr=False)
    mean: np.ndarray = field(repr=False)
    mode_index: np.ndarray = field(repr=False)
    modes: np.ndarray = field(repr=False)
    mode_scale: float = 2.0
    mode_minus: np.ndarray = field(repr=False, default=None)
    mode_plus: np.ndarray = field(repr=False, default=None)
    first_mode_radii: np.ndarray = field(repr=False, default=None)
    names: tuple[str, ...] = ()
    directions: object = field(repr=False, default=None)

    def _check_reference(self, reference: str) -> str:
        if reference not in _REFERENCES:
            raise ParameterError(f"`reference` must be one of {_REFERENCES}, got {reference!r}")
        return reference

    def reconstruction_columns(self, *, reference: str = "radial") -> tuple[str, ...]:
        """Column names of :meth:`write_reconstruction_csv` and :meth:`summary_rows`."""
        self._check_reference(reference)
        cols = ["threshold", "k", "energy"]
        for d in self.descriptors:
            cols += [f"ks_{d}_statistic", f"ks_{d}_pvalue"]
        cols += ["volume_relative_error_median", "volume_relative_error_max",
                 "area_relative_error_median", "area_relative_error_max"]
        return tuple(cols)

    def summary_rows(self, *, reference: str = "radial") -> list[dict]:
        """One dict per threshold (keys of :meth:`reconstruction_columns`), for a printed table."""
        ref = self._check_reference(reference)
        rows = []
        for i, t in enumerate(self.thresholds):
            row = {"threshold": float(t), "k": int(self.n_modes[i]),
                   "energy": float(self.energy_at_threshold[i])}
            for d in self.descriptors:
                row[f"ks_{d}_statistic"] = float(self.ks_statistic[ref][d][i])
                row[f"ks_{d}_pvalue"] = float(self.ks_pvalue[ref][d][i])
            rel = self.relative_error[ref]
            for q in ("volume", "area"):
                row[f"{q}_relative_error_median"] = float(rel[f"{q}_median"][i])
                row[f"{q}_relative_error_max"] = float(rel[f"{q}_max"][i])
            rows.append(row)
        return rows

    def energy_rows(self) -> list[dict]:
        """``{"k", "energy", "error"}`` for ``k = 1..K``."""
        return [{"k": int(k), "energy": float(e), "error": float(r)}
                for k, e, r in zip(self.energy_k, self.energy, self.error, strict=True)]

    def write_energy_csv(self, path: str | os.PathLike):
        """CSV with columns k, energy, error; one row per ``k = 1..K``; written atomically."""
        with atomic_write(path, "w") as handle:
            writer = csv.writer(handle)
            writer.writerow(["k", "energy", "error"])
            for row in self.energy_rows():
                writer.writerow([row["k"], f"{row['energy']:.12g}", f"{row['error']:.12g}"])
        return path

    def summary_table(self, *, reference: str = "radial") -> tuple[tuple, list[tuple]]:
        """Printable ``(headers, rows)``: per error threshold, k, energy, KS p-values of the
        registry's KS descriptors and the median and largest relative volume and area errors (%)."""
        from ..geometry import ks_descriptors

        shown = [d for d in ks_descriptors() if d in self.descriptors]
        headers = ("error", "k", "energy", *(f"p {d}" for d in shown), "dV med %", "dV max %",
                   "dA med %", "dA max %")
        rows = []
        for r in self.summary_rows(reference=reference):
            rows.append((f"{100 * r['threshold']:g} %", r["k"], r["energy"],
                         *(r[f"ks_{d}_pvalue"] for d in shown),
                         100 * r["volume_relative_error_median"],
                         100 * r["volume_relative_error_max"],
                         100 * r["area_relative_error_median"], 100 * r["area_relative_error_max"]))
        return headers, rows

    def write_reconstruction_csv(self, path: str | os.PathLike, *, reference: str = "radial"):
        """CSV, one row per threshold: threshold, k, energy, ``ks_<d>_statistic``,
        ``ks_<d>_pvalue`` for each descriptor, median/max relative volume and area errors
        (against the ``reference`` grains, "radial" or "original"); written atomically."""
        cols = self.reconstruction_columns(reference=reference)
        rows = self.summary_rows(reference=reference)
        with atomic_write(path, "w") as handle:
            writer = csv.writer(handle)
            writer.writerow(cols)
            for row in rows:
                writer.writerow([row[c] if isinstance(row[c], int) else f"{row[c]:.10g}"
                                 for c in cols])
        return path

    def to_dict(self, *, arrays: bool = False) -> dict:
        """JSON-ready summary; ``arrays=True`` adds the figure arrays as nested lists."""
        out = {
            "thresholds": self.thresholds.tolist(), "n_modes": self.n_modes.tolist(),
            "energy_at_threshold": self.energy_at_threshold.tolist(),
            "descriptors": list(self.descriptors),
            "ks_statistic": {r: {d: v.tolist() for d, v in t.items()}
                             for r, t in self.ks_statistic.items()},
            "ks_pvalue": {r: {d: v.tolist() for d, v in t.items()} for r, t in self.ks_pvalue.items()},
            "relative_error": {r: {q: v.tolist() for q, v in t.items()}
                               for r, t in self.relative_error.items()},
            "energy_table": self.energy_rows(),
            "n_modes_90": self.n_modes_90, "n_modes_99": self.n_modes_99,
            "first_mode_energy": self.first_mode_energy,
            "grain_index": self.grain_index, "grain_name": self.grain_name,
            "progressive_k": self.progressive_k.tolist(), "mode_index": self.mode_index.tolist(),
            "mode_scale": self.mode_scale, "names": list(self.names),
        }
        if arrays:
            for name in ("progressive_radii", "grain_radii", "mean", "modes", "mode_minus",
                         "mode_plus", "first_mode_radii"):
                out[name] = np.asarray(getattr(self, name)).tolist()
        return out


def _relative(rebuilt: np.ndarray, real: np.ndarray) -> np.ndarray:
    return np.abs(rebuilt - real) / np.abs(real)


def reconstruction_study(dataset, model: ShapeModel | None = None,
                         thresholds=(0.001, 0.01, 0.05, 0.10, 0.15), *, grain: int = 0,
                         n_progressive: int = 20, n_shown_modes: int = 4,
                         mode_scale: float = 2.0, progress=None) -> ReconstructionStudy:
    """Rebuild the grains from the modes each error threshold needs and compare them with the real ones.

    Parameters
    ----------
    dataset : RadialDataset
        The grains (radii, direction set, exact properties of the original meshes).
    model : ShapeModel, optional
        A model on the same directions; default ``ShapeModel().fit(dataset)``.
    thresholds : sequence of float
        POD error thresholds in (0, 1).
    grain : int
        Grain whose progressive reconstruction is kept.
    n_progressive : int
        Largest number of modes of the progressive reconstruction (capped at ``K``).
    n_shown_modes : int
        Number of first modes pictured (capped at ``K``).
    mode_scale : float
        ``c`` in ``mean +/- c sqrt(lambda) phi``.
    progress : callable, optional
        Wraps the iteration over thresholds (e.g. a tqdm wrapper).

    Returns
    -------
    ReconstructionStudy

    Raises
    ------
    ParameterError
        A dataset without properties or directions, a model on other directions, a threshold
        outside (0, 1), a grain index out of range.
    """
    from .._kstest import ks_2samp  # compiles or loads its numba loop: only when used
    from ..geometry import radial_properties

    if not _is_dataset(dataset):
        raise ParameterError(f"`dataset` must be a RadialDataset, got {type(dataset).__name__}")
    radii = _check_radii(dataset.radii, name="dataset.radii")
    n_grains, m = radii.shape
    directions = dataset.directions
    if model is None:
        model = ShapeModel().fit(dataset)
    elif not isinstance(model, ShapeModel):
        raise ParameterError(f"`model` must be a ShapeModel, got {type(model).__name__}")
    else:
        model._check_fitted()
    if model.n_directions != m:
        raise ParameterError(f"`model` has {model.n_directions} directions, the dataset {m}")
    try:
        thr = np.array(list(thresholds), dtype=np.float64)
    except (TypeError, ValueError):
        raise ParameterError(f"`thresholds` must be a sequence of numbers, got {thresholds!r}") from None
    if thr.ndim != 1 or thr.size == 0 or not np.all((thr > 0) & (thr < 1)):
        raise ParameterError(f"`thresholds` must be numbers in (0, 1), got {thresholds!r}")
    for name, value in (("grain", grain), ("n_progressive", n_progressive),
                        ("n_shown_modes", n_shown_modes)):
        check_int(value, name)
    if not 0 <= grain < n_grains:
        raise ParameterError(f"`grain` must be between 0 and {n_grains - 1}, got {grain}")
    if n_progressive < 1 or n_shown_modes < 1:
        raise ParameterError(f"`n_progressive` and `n_shown_modes` must be >= 1, got "
                             f"{n_progressive} and {n_shown_modes}")
    if not (isinstance(mode_scale, numbers.Real) and np.isfinite(mode_scale) and mode_scale > 0):
        raise ParameterError(f"`mode_scale` must be a positive number, got {mode_scale!r}")
    original = {k: np.asarray(v, dtype=np.float64)
                for k, v in dict(getattr(dataset, "properties", {}) or {}).items()
                if np.ndim(v) == 1}
    if not original:
        raise ParameterError("`dataset` has no properties of the original meshes")

    coefficients = model.project(radii)
    radial_ref = _table(radial_properties(radii, directions))
    refs = {"radial": radial_ref, "original": original}
    ks_stat = {r: {} for r in _REFERENCES}
    ks_p = {r: {} for r in _REFERENCES}
    rel = {r: {q: np.empty(len(thr)) for q in ("volume_median", "volume_max", "area_median",
                                               "area_max")} for r in _REFERENCES}
    n_modes = np.array([model.n_modes_for_error(float(t)) for t in thr], dtype=np.int64)
    tables = {}
    items = range(len(thr)) if progress is None else progress(range(len(thr)))
    for i in items:
        k = int(n_modes[i])
        if k not in tables:
            rebuilt_radii = model.reconstruct(coefficients, k)
            if np.any(rebuilt_radii <= 0):
                n_bad = int(np.any(rebuilt_radii <= 0, axis=1).sum())
                raise ParameterError(
                    f"`thresholds` {thr[i]:g} keeps {k} modes, which rebuild {n_bad} grains with "
                    "non-positive radii (no radial mesh); use smaller thresholds")
            tables[k] = _table(radial_properties(rebuilt_radii, directions))
        rebuilt = tables[k]
        descriptors = _descriptor_names(rebuilt, radial_ref, original, n_grains)
        for r, real in refs.items():
            for d in descriptors:
                s, p = ks_2samp(rebuilt[d], real[d])
                ks_stat[r].setdefault(d, np.full(len(thr), np.nan))[i] = s
                ks_p[r].setdefault(d, np.full(len(thr), np.nan))[i] = p
            for q in ("volume", "area"):
                e = _relative(rebuilt[q], real[q])
                rel[r][f"{q}_median"][i] = np.median(e)
                rel[r][f"{q}_max"][i] = e.max()

    curve = model.energy_curve()
    kk = model.n_modes
    prog_k = np.arange(1, min(n_progressive, kk) + 1)
    coef_g = coefficients[grain]
    partial = np.cumsum(coef_g[:prog_k[-1], None] * model.modes_[:prog_k[-1]], axis=0)
    mode_idx = np.arange(1, min(n_shown_modes, kk) + 1)
    shown = model.modes_[: len(mode_idx)]
    amp = mode_scale * np.sqrt(model.eigenvalues_[: len(mode_idx)])[:, None] * shown
    names = tuple(getattr(dataset, "names", ()) or ()) or model.names_
    return ReconstructionStudy(
        thresholds=thr, n_modes=n_modes, energy_at_threshold=np.asarray(model.energy(n_modes)),
        descriptors=tuple(ks_stat["radial"]), ks_statistic=ks_stat, ks_pvalue=ks_p,
        relative_error=rel, energy_k=curve.k, energy=curve.energy, error=curve.error,
        n_modes_90=model.n_modes_for_error(0.10), n_modes_99=model.n_modes_for_error(0.01),
        first_mode_energy=float(model.energy(1)), grain_index=int(grain),
        grain_name=str(names[grain]) if len(names) > grain else f"grain_{grain:03d}",
        progressive_k=prog_k, progressive_radii=model.mean_ + partial, grain_radii=radii[grain],
        mean=model.mean_.copy(), mode_index=mode_idx, modes=shown.copy(),
        mode_scale=float(mode_scale), mode_minus=model.mean_ - amp, mode_plus=model.mean_ + amp,
        first_mode_radii=model.mean_ + coefficients[:, :1] * model.modes_[:1],
        names=tuple(str(n) for n in names), directions=directions)


@dataclass(frozen=True, eq=False)
class HeldoutStudy:
    """POD fitted on part of the grains, judged on the others.

    Attributes
    ----------
    fraction : float
        Share of the grains used for the fit.
    train_indices, test_indices : int64 arrays
        The random split (sorted).
    ks : (J,) int64 array
        Numbers of modes.
    n_modes : int
        ``K`` of the model fitted on the training grains.
    train_error : (J,) float64 array
        ``error(k)`` of the training fit (pooled over the training grains).
    train_error_mean : (J,) float64 array
        Mean over training grains of their per-grain projection error.
    test_error_pooled : (J,) float64 array
        ``sum ||residual||^2 / sum ||x||^2`` over the held-out grains (comparable with
        ``train_error``).
    test_error_mean, test_error_median, test_error_max : (J,) float64 arrays
        Statistics over held-out grains of their per-grain projection error
        (:meth:`ShapeModel.projection_error`, relative to the centred radii for a centred model).
    centered : bool
        Whether the model was centred.
    """

    fraction: float
    train_indices: np.ndarray
    test_indices: np.ndarray
    ks: np.ndarray
    n_modes: int
    train_error: np.ndarray
    train_error_mean: np.ndarray
    test_error_pooled: np.ndarray
    test_error_mean: np.ndarray
    test_error_median: np.ndarray
    test_error_max: np.ndarray
    centered: bool = True

    _COLUMNS = ("k", "train_error", "train_error_mean", "test_error_pooled", "test_error_mean",
                "test_error_median", "test_error_max")

    def rows(self) -> list[dict]:
        """One dict per ``k`` with the keys k, train_error, ..., test_error_max."""
        return [{c: (int(self.ks[i]) if c == "k" else float(getattr(self, c)[i]))
                 for c in self._COLUMNS} for i in range(len(self.ks))]

    def to_dict(self) -> dict:
        """JSON-ready: rows, split and sizes."""
        return {"fraction": self.fraction, "centered": self.centered, "n_modes": self.n_modes,
                "train_indices": self.train_indices.tolist(),
                "test_indices": self.test_indices.tolist(), "rows": self.rows()}

    def write_csv(self, path: str | os.PathLike):
        """CSV, one row per ``k``, written atomically."""
        with atomic_write(path, "w") as handle:
            writer = csv.writer(handle)
            writer.writerow(self._COLUMNS)
            for row in self.rows():
                writer.writerow([row[c] if c == "k" else f"{row[c]:.10g}" for c in self._COLUMNS])
        return path


def heldout_study(dataset, *, fraction: float = 2 / 3, rng=0, ks=None, centered: bool = True,
                  weights=None) -> HeldoutStudy:
    """Fit the POD on a random ``fraction`` of the grains and measure the error on the rest.

    Parameters
    ----------
    dataset : RadialDataset or (G, M) array_like
    fraction : float
        Share of grains in the training split, in (0, 1); at least 2 grains fit, 1 held out.
    rng : int or numpy.random.Generator
        Seed of the split.
    ks : array_like of int, optional
        Numbers of modes, each in ``0..K_train``; default ``0..K_train``.
    centered : bool
        Centred (default) or uncentred POD.
    weights : (M,) array_like, optional
        Quadrature weights for a bare array (default: the dataset's solid angles, else uniform).

    Returns
    -------
    HeldoutStudy
    """
    if _is_dataset(dataset):
        radii = _check_radii(dataset.radii, name="dataset.radii")
        if weights is None:
            weights = dataset.directions.weights
    else:
        radii = _check_radii(dataset, name="dataset")
    m = radii.shape[1]
    w = _weights_or_uniform(weights, m)
    train, test = _split(len(radii), fraction, rng)
    model = ShapeModel(centered=centered).fit(radii[train], w)
    k = np.arange(model.n_modes + 1) if ks is None else model._check_k(ks, name="ks")
    if k.ndim != 1 or k.size == 0:
        raise ParameterError(f"`ks` must be a non-empty 1-D array of integers, got {ks!r}")
    per_test = model.projection_error(radii[test], k)
    per_train = model.projection_error(radii[train], k)
    return HeldoutStudy(
        fraction=float(fraction), train_indices=train, test_indices=test, ks=k,
        n_modes=model.n_modes, train_error=np.asarray(model.error(k)),
        train_error_mean=per_train.mean(axis=0),
        test_error_pooled=np.asarray(model.projection_error(radii[test], k, pooled=True)),
        test_error_mean=per_test.mean(axis=0), test_error_median=np.median(per_test, axis=0),
        test_error_max=per_test.max(axis=0), centered=bool(centered))
