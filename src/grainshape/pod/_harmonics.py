"""Real spherical harmonics on a direction set, and their comparison with the POD basis.

Spherical harmonics (SH) are the classical imposed basis for star-shaped grains: each grain's
radial function is expanded up to degree ``L``, ``(L + 1)^2`` coefficients per grain. The POD basis
is learnt from the grains. :func:`harmonics_comparison` puts both side by side at equal numbers of
per-grain coefficients ``n`` (see its docstring for how the comparison is kept fair).

Real harmonics, orthonormal on the sphere (``∫ Y_j Y_k dΩ = δ_jk``), column ``l^2 + l + m``::

    Y_l0 = Y_l^0,   Y_lm = sqrt(2) (-1)^m Re Y_l^m,   Y_l,-m = sqrt(2) (-1)^m Im Y_l^m   (m > 0)

from the complex ``Y_l^m`` of scipy (with the Condon-Shortley phase, removed by ``(-1)^m``), so that
``Y_00 = 1 / sqrt(4 pi)`` and ``(Y_1,-1, Y_10, Y_11) = sqrt(3 / 4 pi) (y, z, x)``.
"""

from __future__ import annotations

import os
from dataclasses import dataclass, field

import numpy as np

from .._files import atomic_write
from .._params import check_float, check_int
from ..errors import ParameterError
from ._inputs import _check_radii, _is_dataset, _weights_or_uniform
from ._model import ShapeModel

__all__ = [
    "real_spherical_harmonics",
    "fit_spherical_harmonics",
    "SphericalHarmonicsFit",
    "harmonics_comparison",
    "HarmonicsComparison",
]


def _check_degree(degree, name: str = "degree") -> int:
    return check_int(degree, name, low=0)


def _unit_directions(directions) -> np.ndarray:
    d = getattr(directions, "directions", directions)
    d = np.asarray(d, dtype=np.float64)
    if d.ndim != 2 or d.shape[1] != 3 or not np.all(np.isfinite(d)):
        raise ParameterError(f"`directions` must be a DirectionSet or a finite (M, 3) array, "
                             f"got shape {d.shape}")
    n = np.linalg.norm(d, axis=1)
    if np.any(np.abs(n - 1.0) > 1e-6):
        raise ParameterError("`directions` must be unit vectors, got norms from "
                             f"{n.min():.6g} to {n.max():.6g}")
    return d / n[:, None]


def _complex_sh(l_deg: np.ndarray, m_ord: np.ndarray, theta: np.ndarray, phi: np.ndarray):
    """Complex Y_l^m (Condon-Shortley phase) at polar angle theta and azimuth phi, broadcast."""
    import scipy.special as sp

    if hasattr(sp, "sph_harm_y"):  # scipy >= 1.15
        return sp.sph_harm_y(l_deg, m_ord, theta, phi)
    return sp.sph_harm(m_ord, l_deg, phi, theta)  # older scipy: (m, n, azimuth, polar)


def real_spherical_harmonics(directions, degree: int) -> np.ndarray:
    """Real orthonormal spherical harmonics up to ``degree`` evaluated at the directions.

    Parameters
    ----------
    directions : DirectionSet or (M, 3) array_like
        Unit directions.
    degree : int
        Maximum degree ``L >= 0``.

    Returns
    -------
    (M, (L + 1)^2) float64 array
        Column ``l^2 + l + m`` holds ``Y_lm`` for ``l = 0..L``, ``m = -l..l``.
    """
    d = _unit_directions(directions)
    big_l = _check_degree(degree)
    theta = np.arccos(np.clip(d[:, 2], -1.0, 1.0))
    phi = np.arctan2(d[:, 1], d[:, 0])
    ls = np.concatenate([np.full(deg + 1, deg) for deg in range(big_l + 1)])
    ms = np.concatenate([np.arange(deg + 1) for deg in range(big_l + 1)])
    y = _complex_sh(ls[:, None], ms[:, None], theta[None, :], phi[None, :])  # (P, M)
    out = np.empty((len(d), (big_l + 1) ** 2))
    sign = np.where(ms % 2 == 0, 1.0, -1.0)[:, None]
    zero = ms == 0
    pos = ~zero
    out[:, ls[zero] ** 2 + ls[zero]] = y[zero].real.T
    out[:, ls[pos] ** 2 + ls[pos] + ms[pos]] = (np.sqrt(2.0) * sign[pos] * y[pos].real).T
    out[:, ls[pos] ** 2 + ls[pos] - ms[pos]] = (np.sqrt(2.0) * sign[pos] * y[pos].imag).T
    return out


@dataclass(frozen=True, eq=False)
class SphericalHarmonicsFit:
    """Weighted least-squares expansion of radial functions on real spherical harmonics.

    Attributes
    ----------
    degree : int
        Maximum degree ``L``.
    coefficients : (G, (L + 1)^2) float64 array
        Coefficients of each grain (column order of :func:`real_spherical_harmonics`).
    fitted : (G, M) float64 array
        The expansions evaluated at the directions.
    relative_error : (G,) float64 array
        ``||r - fitted||^2 / ||r||^2`` per grain, weighted norm.
    pooled_error : float
        ``sum_g ||r_g - fitted_g||^2 / sum_g ||r_g||^2``.
    rank : int
        Numerical rank of the weighted basis matrix after the ``rcond`` cut (less than the number
        of coefficients when the directions cannot resolve degree ``L``).
    condition : float
        Ratio of the largest to the smallest singular value of the weighted basis matrix.
    """

    degree: int
    coefficients: np.ndarray
    fitted: np.ndarray
    relative_error: np.ndarray
    pooled_error: float
    rank: int
    condition: float

    @property
    def n_coefficients(self) -> int:
        """``(L + 1)^2``."""
        return (self.degree + 1) ** 2


def fit_spherical_harmonics(radii, directions, degree: int, *, weights=None,
                            rcond: float = 1e-10) -> SphericalHarmonicsFit:
    """Fit each grain's radial function with real spherical harmonics up to ``degree``.

    Minimises ``sum_m w_m (r_m - sum_j c_j Y_j(u_m))^2`` for every grain at once (one least-squares
    solve with G right-hand sides). Singular values of the weighted basis matrix below
    ``rcond`` times the largest are cut, so the solve stays stable when ``(L + 1)^2`` approaches
    ``M`` (the minimum-norm solution is then returned and :attr:`SphericalHarmonicsFit.rank` says so).

    Parameters
    ----------
    radii : (G, M) or (M,) array_like
    directions : DirectionSet or (M, 3) array_like
    degree : int
        Maximum degree ``L``, with ``(L + 1)^2 <= M``.
    weights : (M,) array_like, optional
        Quadrature weights; default the direction set's solid angles (uniform ``4 pi / M`` for a bare
        array).
    rcond : float
        Relative cut-off of small singular values, in (0, 1).

    Returns
    -------
    SphericalHarmonicsFit
    """
    d = _unit_directions(directions)
    r = _check_radii(radii, n_directions=len(d))
    big_l = _check_degree(degree)
    n_coef = (big_l + 1) ** 2
    if n_coef > len(d):
        raise ParameterError(f"`degree` {big_l} needs {n_coef} coefficients, more than the {len(d)} "
                             "directions can determine; lower the degree")
    rcond = check_float(rcond, "rcond", low=0.0, high=1.0, low_open=True, high_open=True)
    if weights is None:
        weights = getattr(directions, "weights", None)
    w = _weights_or_uniform(weights, len(d))
    return _SHSolver(d, w, big_l, rcond).fit(r)


class _SHSolver:
    """Weighted least squares on the harmonics up to one degree: one SVD, many right-hand sides."""

    def __init__(self, d: np.ndarray, w: np.ndarray, degree: int, rcond: float,
                 basis: np.ndarray | None = None):
        """``basis``: the harmonics of a degree of at least ``degree`` on ``d``, computed once
        for several solvers (its first ``(degree + 1)^2`` columns are this degree's: every
        column is one harmonic, evaluated alone)."""
        self.degree, self.w = degree, w
        n_coef = (degree + 1) ** 2
        self.basis = real_spherical_harmonics(d, degree) if basis is None \
            else np.ascontiguousarray(basis[:, :n_coef])
        self.sw = np.sqrt(w)
        u, s, vt = np.linalg.svd(self.basis * self.sw[:, None], full_matrices=False)
        keep = s > rcond * s[0]
        self.u, self.s, self.vt = u[:, keep], s[keep], vt[keep]
        self.condition = float(s[0] / s[-1]) if s[-1] > 0 else float("inf")

    def fit(self, r: np.ndarray) -> SphericalHarmonicsFit:
        rhs = self.u.T @ (r * self.sw).T  # (rank, G)
        coefficients = (self.vt.T @ (rhs / self.s[:, None])).T  # (G, n_coef)
        fitted = coefficients @ self.basis.T
        num = ((r - fitted) ** 2) @ self.w
        den = (r**2) @ self.w
        with np.errstate(divide="ignore", invalid="ignore"):
            rel = np.where(den > 0, num / den, 0.0)
        pooled = float(num.sum() / den.sum()) if den.sum() > 0 else 0.0
        return SphericalHarmonicsFit(self.degree, coefficients, fitted, rel, pooled, len(self.s),
                                     self.condition)


_COLUMNS = ("degree", "n_coefficients", "sh_error", "pod_error", "pod_uncentred_error",
            "sh_heldout_error", "heldout_pod_error", "sh_centred_error", "pod_centred_error",
            "sh_rank")


@dataclass(frozen=True, eq=False)
class HarmonicsComparison:
    """Spherical harmonics against POD at equal numbers ``n = (L + 1)^2`` of per-grain coefficients.

    Every error is a pooled relative squared error in the weighted norm,
    ``sum_g ||r_g - approx_g||^2 / sum_g ||ref_g||^2``.

    Attributes
    ----------
    degrees, n_coefficients : (D,) int64 arrays
        ``L`` and ``n = (L + 1)^2``.
    sh_error : (D,) float64 array
        SH expansion of the raw radii, relative to the raw radii.
    pod_error : (D,) float64 array
        Centred POD with ``min(n, K)`` modes (the mean is one extra function stored once for all
        grains, not per grain), relative to the raw radii.
    pod_uncentred_error : (D,) float64 array
        Uncentred POD with ``min(n, K)`` modes, relative to the raw radii (the exact counterpart
        of SH: n functions, n coefficients per grain).
    sh_heldout_error, heldout_pod_error : (D,) float64 arrays
        On the held-out grains only: SH (which learns nothing, so this is its error on the same
        grains) and the centred POD fitted on the other grains, relative to the raw radii.
    sh_centred_error, pod_centred_error : (D,) float64 arrays
        The same two bases on the centred radii ``R - mean`` relative to the centred radii:
        SH with ``n`` coefficients against ``error(min(n, K))`` of the centred POD.
    sh_rank : (D,) int64 array
        Numerical rank of the SH basis on the direction set (``< n`` when ill-conditioned).
    n_grains, n_train, n_directions : int
        Sizes of the data and of the training split of the held-out check.
    train_indices, test_indices : int64 arrays
        The held-out split.
    """

    degrees: np.ndarray
    n_coefficients: np.ndarray
    sh_error: np.ndarray
    pod_error: np.ndarray
    pod_uncentred_error: np.ndarray
    sh_heldout_error: np.ndarray
    heldout_pod_error: np.ndarray
    sh_centred_error: np.ndarray
    pod_centred_error: np.ndarray
    sh_rank: np.ndarray
    n_grains: int
    n_train: int
    n_directions: int
    train_indices: np.ndarray = field(repr=False)
    test_indices: np.ndarray = field(repr=False)

    def rows(self) -> list[dict]:
        """One dict per degree with the keys of :attr:`columns`."""
        out = []
        for i in range(len(self.degrees)):
            row = {}
            for c in _COLUMNS:
                v = getattr(self, "degrees" if c == "degree" else c)[i]
                row[c] = int(v) if c in ("degree", "n_coefficients", "sh_rank") else float(v)
            out.append(row)
        return out

    @property
    def columns(self) -> tuple[str, ...]:
        """Column names of :meth:`rows` and :meth:`write_csv`."""
        return _COLUMNS

    def to_dict(self) -> dict:
        """JSON-ready: the rows plus the sizes and the split."""
        return {"rows": self.rows(), "n_grains": self.n_grains, "n_train": self.n_train,
                "n_directions": self.n_directions, "train_indices": self.train_indices.tolist(),
                "test_indices": self.test_indices.tolist()}

    def write_csv(self, path: str | os.PathLike):
        """Write :meth:`rows` as CSV (one row per degree), atomically."""
        import csv

        with atomic_write(path, "w") as handle:
            writer = csv.writer(handle)
            writer.writerow(_COLUMNS)
            for row in self.rows():
                writer.writerow([row[c] if isinstance(row[c], int) else f"{row[c]:.10g}"
                                 for c in _COLUMNS])
        return path


def harmonics_comparison(dataset, degrees=range(0, 16), *, directions=None, fraction: float = 2 / 3,
                         rng=0, rcond: float = 1e-10) -> HarmonicsComparison:
    """Compare real spherical harmonics with the POD basis at equal per-grain coefficient counts.

    Fairness: both sides are judged by the same weighted relative squared error. On the raw radii
    SH with ``n = (L + 1)^2`` coefficients (which include the constant ``Y_00``) is compared with
    the uncentred POD with ``n`` modes (same number of functions, same coefficients per grain) and
    with the centred POD with ``n`` modes, whose mean is one extra function stored once for all
    grains. On the centred radii, SH and the centred POD describe the same data. POD is fitted on
    the very grains it is judged on, so the held-out columns repeat the comparison on grains left
    out of the POD fit (the split of :func:`grainshape.pod.heldout_study` with the same ``rng``).

    Parameters
    ----------
    dataset : RadialDataset or (G, M) array_like
        Radii; a bare array needs ``directions``.
    degrees : iterable of int
        Maximum SH degrees ``L`` (each with ``(L + 1)^2 <= M``).
    directions : DirectionSet, optional
        Direction set for a bare radii array (default: the dataset's).
    fraction : float
        Share of grains in the training split of the held-out columns.
    rng : int or numpy.random.Generator
        Seed of the split.
    rcond : float
        Cut-off of :func:`fit_spherical_harmonics`.

    Returns
    -------
    HarmonicsComparison
    """
    from ._study import _split

    if _is_dataset(dataset):
        ds = dataset.directions if directions is None else directions
        radii = _check_radii(dataset.radii, name="dataset.radii")
    else:
        if directions is None:
            raise ParameterError("`directions` is needed with a bare radii array")
        ds = directions
        radii = _check_radii(dataset, name="dataset")
    w = getattr(ds, "weights", None)
    m = radii.shape[1]
    w = _weights_or_uniform(w, m)
    try:
        degs = np.array([_check_degree(d, "degrees") for d in degrees], dtype=np.int64)
    except TypeError:
        raise ParameterError(f"`degrees` must be an iterable of integers, got {degrees!r}") from None
    if degs.size == 0:
        raise ParameterError("`degrees` is empty")
    train, test = _split(len(radii), fraction, rng)

    centred = ShapeModel(centered=True).fit(radii, w)
    raw = ShapeModel(centered=False).fit(radii, w)
    held = ShapeModel(centered=True).fit(radii[train], w)
    n_coef = (degs + 1) ** 2
    x = radii - centred.mean_

    def pod_k(model):
        return np.minimum(n_coef, model.n_modes)

    pod_error = centred.projection_error(radii, pod_k(centred), relative_to="radii", pooled=True)
    pod_uncentred = raw.projection_error(radii, pod_k(raw), relative_to="radii", pooled=True)
    heldout = held.projection_error(radii[test], pod_k(held), relative_to="radii", pooled=True)
    pod_centred = centred.error(pod_k(centred))
    cols = {c: np.empty(len(degs)) for c in ("sh", "sh_test", "sh_centred")}
    rank = np.empty(len(degs), dtype=np.int64)
    num_raw = (radii**2) @ w
    num_x = (x**2) @ w
    d = _unit_directions(ds)
    if (degs.max() + 1) ** 2 > m:
        raise ParameterError(f"`degrees` up to {degs.max()} need {(degs.max() + 1) ** 2} "
                             f"coefficients, more than the {m} directions can determine")
    rcond = check_float(rcond, "rcond", low=0.0, high=1.0, low_open=True, high_open=True)
    basis = real_spherical_harmonics(d, int(degs.max()))   # once: each degree takes its columns
    for i, big_l in enumerate(degs):  # one SVD per degree, all grains (raw and centred) at once
        solver = _SHSolver(d, w, int(big_l), rcond, basis)
        fit_raw, fit_x = solver.fit(radii), solver.fit(x)
        res_raw = ((radii - fit_raw.fitted) ** 2) @ w
        cols["sh"][i] = res_raw.sum() / num_raw.sum()
        cols["sh_test"][i] = res_raw[test].sum() / num_raw[test].sum()
        cols["sh_centred"][i] = (((x - fit_x.fitted) ** 2) @ w).sum() / num_x.sum()
        rank[i] = fit_raw.rank
    return HarmonicsComparison(
        degrees=degs, n_coefficients=n_coef, sh_error=cols["sh"], pod_error=pod_error,
        pod_uncentred_error=pod_uncentred, sh_heldout_error=cols["sh_test"],
        heldout_pod_error=heldout, sh_centred_error=cols["sh_centred"],
        pod_centred_error=np.asarray(pod_centred, dtype=np.float64), sh_rank=rank,
        n_grains=len(radii), n_train=len(train), n_directions=m, train_indices=train,
        test_indices=test)
