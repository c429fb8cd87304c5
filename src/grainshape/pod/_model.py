"""Proper orthogonal decomposition (POD / PCA) of the radial functions of a set of grains.

The data are the radial distances ``R`` (G, M) of ``G`` grains along ``M`` directions of a direction
set with solid-angle weights ``w`` (M,). Functions on the sphere are compared with the weighted inner
product ``<f, g> = sum_m w_m f_m g_m`` (a quadrature of ``∫ f g dΩ``), so the decomposition does not
depend on how densely the directions are spread.

With ``x_g = R_g - mean`` (centred model) or ``x_g = R_g`` (uncentred model) the model writes every
grain as ``R_g = mean + sum_i a_gi phi_i`` with modes ``phi_i`` orthonormal in the weighted product
and coefficients ``a_gi = <x_g, phi_i>``. The modes are the right singular vectors of the weighted
matrix ``X_w = (R - mean) * sqrt(w)`` divided by ``sqrt(w)``. The POD error and energy are defined
once in ``docs/architecture.md``: ``error(k) = sum_{i>k} lambda_i / sum_i lambda_i``,
``energy(k) = 1 - error(k)``.
"""

from __future__ import annotations

import contextlib
import functools
import numbers
import os
from typing import NamedTuple

import numpy as np

from .._params import check_float
from ..errors import ParameterError
from ._archive import _KIND, read_model, write_model  # noqa: F401 - _KIND: read by generate
from ._inputs import _check_radii, _is_dataset, _weights_or_uniform

__all__ = ["ShapeModel", "EnergyCurve"]

_METHODS = ("auto", "snapshots", "direct")
# blas_threads="auto": one BLAS thread when G * M * min(G, M) is below this (the 132 x 500 stones are
# 8.7e6; 1000 x 2000 is 2e9). Measured with benchmarks/bench_row1.py and docs/performance.md:
# small fits gain nothing from a second thread on an idle machine and are 4-25x slower with it
# when the cores are shared.
_SMALL_WORK = 1e8


@functools.cache
def _blas_controller():
    """A cached ``threadpoolctl.ThreadpoolController``.

    Building one inspects the loaded libraries (about 1 ms); limiting through it costs ~30 us.
    """
    from threadpoolctl import ThreadpoolController

    return ThreadpoolController()


def _blas_limit(threads, work: float):
    """Context manager limiting BLAS to ``threads`` (``"auto"``: 1 for small ``work``, else as is)."""
    if threads == "auto":
        threads = 1 if work < _SMALL_WORK else None
    if threads is None:
        return contextlib.nullcontext()
    return _blas_controller().limit(limits=int(threads), user_api="blas")


class EnergyCurve(NamedTuple):
    """Energy and error of the POD for every number of kept modes ``k = 1..K``.

    Attributes
    ----------
    k : (K,) int64 array
        Numbers of modes, ``1..K``.
    energy : (K,) float64 array
        ``energy(k)``, increasing, ending at 1.
    error : (K,) float64 array
        ``error(k) = 1 - energy(k)``, decreasing, ending at 0.
    """

    k: np.ndarray
    energy: np.ndarray
    error: np.ndarray


def _flip_signs(modes: np.ndarray) -> np.ndarray:
    """Signs (K,) that make each mode's entry of largest magnitude positive.

    Entries within a relative 1e-9 of the largest magnitude count as tied; the first of them (lowest
    direction index) decides, so numerical noise cannot flip a sign between two near-equal peaks.
    """
    mag = np.abs(modes)
    peak = mag.max(axis=1, keepdims=True)
    first = np.argmax(mag >= peak * (1.0 - 1e-9), axis=1)
    signs = np.sign(modes[np.arange(len(modes)), first])
    signs[signs == 0] = 1.0
    return signs


class ShapeModel:
    """POD of the radial functions of a set of grains (scikit-learn style estimator).

    Parameters
    ----------
    centered : bool, default True
        Remove the mean radial function before the decomposition (PCA). With ``False`` the raw radii
        are decomposed and ``mean_`` is zero (the first mode is then close to the mean shape).
    rank_tol : float, default 1e-12
        Modes whose eigenvalue is at most ``rank_tol * eigenvalues_[0]`` are numerically zero and
        dropped, so ``K`` is the numerical rank of the data.
    method : {"auto", "snapshots", "direct"}, default "auto"
        ``"snapshots"`` (method of snapshots): eigendecomposition of the (G, G) Gram matrix
        ``X_w X_w^T``, modes recovered as ``X_w^T U / s``; cost O(G^2 M). ``"direct"``: thin SVD of the
        (G, M) matrix ``X_w``; cost O(G M min(G, M)), more accurate for tiny singular values.
        ``"auto"`` takes snapshots when ``M > G`` (the usual case: a few hundred grains, 500
        directions) and the direct SVD otherwise. Both give the same model to round-off.
    blas_threads : int, "auto" or None, default "auto"
        BLAS threads for the factorizations of :meth:`fit` (through :mod:`threadpoolctl` when it is
        installed; without it this setting has no effect). An int limits them to that many;
        ``None`` leaves BLAS as configured; ``"auto"`` uses one thread for small problems
        (``G * M * min(G, M) < 1e8``, e.g. 132 grains x 500 directions), where a second thread
        gains nothing and costs a lot when the cores are shared, and leaves larger ones as
        configured. It changes the run time only, not the model beyond round-off.

    Attributes
    ----------
    mean_ : (M,) float64 array
        Mean radial function (zeros for ``centered=False``).
    eigenvalues_ : (K,) float64 array
        Descending. Centred model: variance of the coefficients of each mode, ``s_i^2 / (G - 1)``
        (the eigenvalues of the weighted sample covariance operator). Uncentred model: mean square
        of the coefficients, ``s_i^2 / G``. ``s_i`` are the singular values of ``X_w``.
    singular_values_ : (K,) float64 array
        ``s_i``, descending.
    modes_ : (K, M) float64 array
        Modes, orthonormal in the weighted inner product: ``(modes_ * weights_) @ modes_.T == I``.
        Sign rule: the entry of largest magnitude of each mode is positive (the first such entry on
        near ties), which makes the modes repeat from run to run and under ``R -> -R``. Modes of
        repeated eigenvalues are only defined up to a rotation within their eigenspace.
    coefficients_ : (G, K) float64 array
        Coefficients of the training grains, ``a_gi = <R_g - mean_, phi_i>``.
    weights_ : (M,) float64 array
        Quadrature weights (solid angles of the directions; default uniform ``4 pi / M``).
    directions_ : DirectionSet or None
        The direction set of the training dataset (None when fitted on a bare array).
    unit_ : str
        Length unit of the radii ("" when unknown).
    names_ : tuple of str
        Names of the training grains.
    n_grains_ : int
        Number of training grains ``G``.
    provenance_ : dict
        Provenance of the training dataset plus how the model was computed.
    """

    def __init__(self, *, centered: bool = True, rank_tol: float = 1e-12, method: str = "auto",
                 blas_threads: int | str | None = "auto"):
        if not isinstance(centered, bool | np.bool_):
            raise ParameterError(f"`centered` must be True or False, got {centered!r}")
        if not (isinstance(rank_tol, numbers.Real) and 0.0 <= float(rank_tol) < 1.0):
            raise ParameterError(f"`rank_tol` must be a number in [0, 1), got {rank_tol!r}")
        if method not in _METHODS:
            raise ParameterError(f"`method` must be one of {_METHODS}, got {method!r}")
        if not (blas_threads is None or blas_threads == "auto"
                or (isinstance(blas_threads, numbers.Integral)
                    and not isinstance(blas_threads, bool | np.bool_) and blas_threads >= 1)):
            raise ParameterError(f"`blas_threads` must be a positive integer, 'auto' or None, "
                                 f"got {blas_threads!r}")
        self.blas_threads = blas_threads if blas_threads in (None, "auto") else int(blas_threads)
        self.centered = bool(centered)
        self.rank_tol = float(rank_tol)
        self.method = method

    def __repr__(self) -> str:
        state = (f", n_grains={self.n_grains_}, n_modes={self.n_modes}"
                 if self._fitted() else ", not fitted")
        return f"ShapeModel(centered={self.centered}{state})"

    # ------------------------------------------------------------------ fitting

    def fit(self, data, weights=None) -> ShapeModel:
        """Compute the POD of a :class:`~grainshape.radial.RadialDataset` or a (G, M) radii array.

        Parameters
        ----------
        data : RadialDataset or (G, M) array_like
            The radial distances of ``G >= 2`` grains along ``M`` directions. A dataset also
            provides the direction set (weights, triangulation), names, unit and provenance.
        weights : (M,) array_like, optional
            Positive quadrature weights. Default: the dataset's solid angles, or ``4 pi / M`` each
            for a bare array.

        Returns
        -------
        self

        Raises
        ------
        ParameterError
            Non-finite radii, fewer than 2 grains, weights of the wrong shape or not positive,
            no variance at all (every grain identical for a centred model, all radii zero).
        """
        if _is_dataset(data):
            directions = data.directions
            radii = _check_radii(data.radii, name="data.radii")
            if weights is None:
                weights = directions.weights
            names = tuple(str(n) for n in getattr(data, "names", ()) or ())
            unit = str(getattr(data, "unit", "") or "")
            provenance = dict(getattr(data, "provenance", {}) or {})
        else:
            directions = None
            radii = _check_radii(data, name="data")
            names, unit, provenance = (), "", {}
        n_grains, m = radii.shape
        if n_grains < 2:
            raise ParameterError(f"`data` must hold at least 2 grains for a POD, got {n_grains}")
        if not names or len(names) != n_grains:
            names = tuple(f"grain_{i:03d}" for i in range(n_grains))
        w = _weights_or_uniform(weights, m)

        # small dense products and factorizations run faster on one BLAS thread (see blas_threads)
        with _blas_limit(self.blas_threads, float(n_grains) * m * min(n_grains, m)):
            mean = radii.mean(axis=0) if self.centered else np.zeros(m)
            sqrt_w = np.sqrt(w)
            xw = (radii - mean) * sqrt_w
            # Variation below 1e-10 of the radii (RMS) is round-off of the mean, not shape.
            floor = 1e-20 * float(((radii**2) @ w).sum())
            if float((xw**2).sum()) <= floor:
                self._no_variance()
            method = self.method
            if method == "auto":
                method = "snapshots" if m > n_grains else "direct"
            if method == "snapshots":
                # Method of snapshots: eigenvectors U of the (G, G) Gram matrix give the row space of
                # X_w as Q = orth(X_w^T U). Modes of tiny singular values lose accuracy through the
                # squaring (error ~ eps s_1^2 / s_i^2), so one Rayleigh-Ritz step follows: the thin SVD
                # of the (G, K) matrix X_w Q, whose right vectors rotate Q into the modes with
                # direct-SVD accuracy at O(G M K) extra cost.
                vals, vecs = np.linalg.eigh(xw @ xw.T)
                vals, vecs = vals[::-1], vecs[:, ::-1]
                keep = vals > self.rank_tol * vals[0]
                v0 = (vecs[:, keep].T @ xw) / np.sqrt(vals[keep])[:, None]  # (K, M), nearly orthonormal
                # Cholesky QR: v0 is orthonormal to ~eps s_1^2 / s_K^2, so its Gram is well conditioned
                try:
                    chol = np.linalg.cholesky(v0 @ v0.T)
                except np.linalg.LinAlgError:  # cannot happen for rank_tol >~ 1e-14; stay correct
                    method = "direct"
                else:
                    q = np.linalg.solve(chol, v0)  # (K, M) orthonormal rows spanning the row space
                    _, s_all, wt = np.linalg.svd(xw @ q.T, full_matrices=False)
                    vt = wt @ q
            if method == "direct":
                _, s_all, vt = np.linalg.svd(xw, full_matrices=False)
            lam = s_all**2
            keep = lam > self.rank_tol * lam[0]
            s, vw = s_all[keep], vt[keep]
            modes = vw / sqrt_w
            modes *= _flip_signs(modes)[:, None]
            coefficients = ((radii - mean) * w) @ modes.T
        denom = n_grains - 1 if self.centered else n_grains

        # the fitted state (the same attributes read_model restores from a file)
        self.mean_, self.singular_values_, self.eigenvalues_ = mean, s, s**2 / denom
        self.modes_, self.coefficients_, self.weights_ = modes, coefficients, w
        self.directions_, self.unit_, self.names_ = directions, unit, names
        self.n_grains_ = n_grains
        self.provenance_ = {**provenance,
                            "shape_model": {"centered": self.centered, "method": method,
                                            "rank_tol": self.rank_tol, "n_grains": n_grains,
                                            "n_directions": m, "n_modes": len(s)}}
        self._set_tail()
        return self

    def _no_variance(self):
        what = ("every grain has the same radii (nothing to decompose after removing the mean)"
                if self.centered else "every radius is zero")
        raise ParameterError(f"`data` has no variance: {what}")

    def _set_tail(self):
        lam = self.eigenvalues_
        # tail[k] = sum_{i>k} lambda_i (1-based modes), summed from the small end for accuracy.
        tail = np.concatenate([np.cumsum(lam[::-1])[::-1], [0.0]])
        self._total = tail[0]
        self._tail = tail

    def _fitted(self) -> bool:
        return hasattr(self, "modes_")

    def _check_fitted(self):
        if not self._fitted():
            raise ParameterError("this ShapeModel is not fitted yet; call fit(data) first")

    @property
    def n_modes(self) -> int:
        """Number of modes ``K`` (the numerical rank of the data)."""
        self._check_fitted()
        return len(self.eigenvalues_)

    @property
    def n_directions(self) -> int:
        """Number of directions ``M``."""
        self._check_fitted()
        return self.modes_.shape[1]

    # ------------------------------------------------------------------ energy / error

    def _check_k(self, k, *, upper: int | None = None, name: str = "k") -> np.ndarray:
        upper = self.n_modes if upper is None else upper
        arr = np.asarray(k)
        if arr.dtype == bool or not np.issubdtype(arr.dtype, np.integer):
            raise ParameterError(f"`{name}` must be an integer or an array of integers, got {k!r}")
        if arr.size and (arr.min() < 0 or arr.max() > upper):
            bad = arr.min() if arr.min() < 0 else arr.max()
            raise ParameterError(f"`{name}` must be between 0 and {upper}, got {bad}")
        return arr.astype(np.int64)

    def error(self, k):
        """POD error ``sum_{i>k} lambda_i / sum_i lambda_i`` (see docs/architecture.md).

        Parameters
        ----------
        k : int or array_like of int
            Numbers of kept modes, each in ``0..K``.

        Returns
        -------
        float or float64 array of the shape of ``k``
            ``error(0) = 1``, ``error(K) = 0``, decreasing.
        """
        self._check_fitted()
        kk = self._check_k(k)
        out = self._tail[kk] / self._total
        return float(out) if out.ndim == 0 else out

    def energy(self, k):
        """POD energy ``1 - error(k)``: the share of the variance captured by the first ``k``
        modes (``k`` and the result as in :meth:`error`; ``energy(0) = 0``, increasing)."""
        return 1.0 - self.error(k)

    def energy_curve(self) -> EnergyCurve:
        """``EnergyCurve(k, energy, error)``: three (K,) arrays for ``k = 1..K``."""
        self._check_fitted()
        k = np.arange(1, self.n_modes + 1)
        err = self.error(k)
        return EnergyCurve(k, 1.0 - err, err)

    def n_modes_for_error(self, eps: float) -> int:
        """Smallest ``k`` with ``error(k) <= eps``.

        Parameters
        ----------
        eps : float
            Error threshold in the open interval (0, 1) (0.01 keeps 99 % of the energy).
        """
        self._check_fitted()
        eps = check_float(eps, "eps", low=0.0, high=1.0, low_open=True, high_open=True)
        err = self._tail / self._total
        return int(np.argmax(err <= float(eps)))

    # ------------------------------------------------------------------ projection / reconstruction

    def project(self, radii) -> np.ndarray:
        """Coefficients of grains on the modes: ``a_i = <R - mean_, phi_i>``.

        Parameters
        ----------
        radii : (n, M) or (M,) array_like, or RadialDataset
            Radial distances along the model's directions.

        Returns
        -------
        (n, K) or (K,) float64 array
        """
        self._check_fitted()
        one = False
        if _is_dataset(radii):
            arr = _check_radii(radii.radii, name="radii", n_directions=self.n_directions)
        else:
            one = np.ndim(radii) == 1
            arr = _check_radii(radii, name="radii", n_directions=self.n_directions)
        coeffs = ((arr - self.mean_) * self.weights_) @ self.modes_.T
        return coeffs[0] if one else coeffs

    def reconstruct(self, coefficients=None, k: int | None = None) -> np.ndarray:
        """Radii ``mean_ + sum_{i<=k} a_i phi_i`` from coefficients.

        Parameters
        ----------
        coefficients : (n, K') or (K',) array_like, optional
            Coefficients of the first ``K' <= K`` modes. Default: ``coefficients_`` (the training
            grains).
        k : int, optional
            Use only the first ``k`` modes (``0 <= k <= K'``; 0 gives the mean). Default: all ``K'``.

        Returns
        -------
        (n, M) or (M,) float64 array
        """
        self._check_fitted()
        if coefficients is None:
            a = self.coefficients_
            one = False
        else:
            try:
                a = np.array(coefficients, dtype=np.float64)
            except (TypeError, ValueError) as exc:
                raise ParameterError(f"`coefficients` must be a numeric array, got "
                                     f"{type(coefficients).__name__} ({exc})") from None
            one = a.ndim == 1
            if one:
                a = a[None, :]
            if a.ndim != 2 or a.shape[1] > self.n_modes:
                raise ParameterError(f"`coefficients` must be a (n, K') array with K' <= {self.n_modes} "
                                     f"modes, got shape {np.shape(coefficients)}")
            if not np.all(np.isfinite(a)):
                raise ParameterError("`coefficients` must be finite, got NaN or infinite values")
        kk = a.shape[1] if k is None else int(self._check_k(k, upper=a.shape[1]))
        out = self.mean_ + a[:, :kk] @ self.modes_[:kk]
        return out[0] if one else out

    def projection_error(self, radii, k=None, *, relative_to: str = "model",
                         pooled: bool = False):
        """Relative squared error of the projection of grains on the first ``k`` modes.

        ``e_g(k) = ||x_g - sum_{i<=k} <x_g, phi_i> phi_i||^2 / ||d_g||^2`` in the weighted norm, with
        ``x_g = R_g - mean_``. With ``relative_to="model"``, ``d_g = x_g`` (the centred radii for a
        centred model, the raw radii otherwise): the per-grain counterpart of :meth:`error`, in
        [0, 1]. With ``relative_to="radii"``, ``d_g = R_g`` (the raw radii, whatever the model), so
        that centred and uncentred models and other bases compare on the same footing.
        ``pooled=True`` returns ``sum_g ||residual_g||^2 / sum_g ||d_g||^2`` instead, which on the
        training grains with ``relative_to="model"`` is exactly :meth:`error`.

        Parameters
        ----------
        radii : (n, M) or (M,) array_like, or RadialDataset
        k : int or 1-D array_like of int, optional
            Numbers of modes, each in ``0..K``. Default: ``K``.
        relative_to : {"model", "radii"}
        pooled : bool

        Returns
        -------
        float64 array
            Per grain: (n,) for a scalar ``k``, (n, len(k)) for an array (the ``n`` axis dropped for
            a 1-D ``radii``). Pooled: a float for a scalar ``k``, (len(k),) for an array.
        """
        self._check_fitted()
        if relative_to not in ("model", "radii"):
            raise ParameterError(f"`relative_to` must be 'model' or 'radii', got {relative_to!r}")
        one = not _is_dataset(radii) and np.ndim(radii) == 1
        arr = _check_radii(radii.radii if _is_dataset(radii) else radii, name="radii",
                           n_directions=self.n_directions)
        kk = self._check_k(self.n_modes if k is None else k)
        scalar = kk.ndim == 0
        if kk.ndim > 1:
            raise ParameterError(f"`k` must be an integer or a 1-D array of integers, got shape {kk.shape}")
        kk = np.atleast_1d(kk)
        x = arr - self.mean_
        coeffs = (x * self.weights_) @ self.modes_.T
        ref = x if relative_to == "model" else arr
        denom = (ref**2) @ self.weights_
        if not pooled and np.any(denom <= 0):
            g = int(np.flatnonzero(denom <= 0)[0])
            about = " about the mean" if relative_to == "model" else ""
            raise ParameterError(f"`radii` of grain {g} has zero norm{about}, so its relative "
                                 "error is undefined")
        if pooled and denom.sum() <= 0:
            raise ParameterError("`radii` have zero norm, so their relative error is undefined")
        resid_norm = np.empty((len(arr), len(kk)))
        resid = x.copy()
        done = 0
        for j in np.argsort(kk, kind="stable"):  # increasing k; batched over grains
            target = kk[j]
            if target > done:
                resid -= coeffs[:, done:target] @ self.modes_[done:target]
                done = target
            resid_norm[:, j] = (resid**2) @ self.weights_
        if pooled:
            out = resid_norm.sum(axis=0) / denom.sum()
            return float(out[0]) if scalar else out
        out = resid_norm / denom[:, None]
        if scalar:
            out = out[:, 0]
        return out[0] if one else out

    def reconstruct_mesh(self, grain, k: int | None = None, *, directions=None, name: str | None = None):
        """Triangle mesh of a reconstructed grain (via :func:`grainshape.radial.radial_mesh`).

        Parameters
        ----------
        grain : int or (K',) array_like
            Index of a training grain, or its coefficients.
        k : int, optional
            Number of modes (default: all).
        directions : DirectionSet, optional
            Needed only when the model was fitted on a bare array (``directions_`` is None).
        name : str, optional
            Mesh name; default: the training grain's name with ``"_k{k}"``, or ``"reconstructed"``.

        Returns
        -------
        TriangleMesh
        """
        self._check_fitted()
        from ..radial import radial_mesh

        ds = self.directions_ if directions is None else directions
        if ds is None:
            raise ParameterError("`directions` is needed: this model was fitted on a bare radii array, "
                                 "so it has no direction set (fit on a RadialDataset or pass directions=)")
        if len(ds.directions) != self.n_directions:
            raise ParameterError(f"`directions` must have {self.n_directions} directions like the model, "
                                 f"got {len(ds.directions)}")
        if isinstance(grain, numbers.Integral) and not isinstance(grain, bool | np.bool_):
            i = int(grain)
            if not -self.n_grains_ <= i < self.n_grains_:
                raise ParameterError(f"`grain` must be a training grain index in 0..{self.n_grains_ - 1}, "
                                     f"got {grain}")
            coeffs = self.coefficients_[i]
            label = self.names_[i]
        else:
            coeffs = np.asarray(grain, dtype=np.float64)
            if coeffs.ndim != 1:
                raise ParameterError(f"`grain` must be an index or a (K',) coefficient vector, got shape "
                                     f"{coeffs.shape}")
            label = "reconstructed"
        radii = self.reconstruct(coeffs, k)
        kk = len(coeffs) if k is None else int(k)
        return radial_mesh(radii, ds, name=name if name is not None else f"{label}_k{kk}",
                           unit=self.unit_)

    # ------------------------------------------------------------------ persistence

    def save(self, path: str | os.PathLike):
        """Write the fitted model (with its direction set) to one ``.npz`` archive.

        The file is written atomically through :func:`grainshape._files.save_archive`
        (``kind="shape-model"``, ``format_version=1``); :meth:`load` gives bit-identical arrays.

        Returns
        -------
        pathlib.Path
        """
        self._check_fitted()
        return write_model(self, path)

    @classmethod
    def load(cls, path: str | os.PathLike) -> ShapeModel:
        """Read a model written by :meth:`save`.

        Raises
        ------
        ModelFileError
            Missing, truncated or corrupt file, a file that is not a grainshape shape model, a newer
            format version, or arrays that do not fit together.
        """
        return read_model(cls, path)
