"""Dependence models of the POD coefficients: copulas, and a multivariate normal for comparison.

The POD coefficients of different modes are uncorrelated by construction but not independent; the
paper joins their empirical marginals with a Gaussian copula. A copula here maps ``n`` to ``(n, K)``
uniforms whose joint law carries the dependence; the marginals then turn them into coefficients.

* :class:`GaussianCopula` -- the method: correlation of the normal scores
  ``Phi^-1(rank / (G + 1))`` (average ranks for ties), repaired to the nearest positive-definite
  correlation matrix when needed.
* :class:`StudentTCopula` -- correlation from Kendall's tau (``sin(pi tau / 2)``, repaired) and
  degrees of freedom by maximum (pseudo-)likelihood on a grid; it has tail dependence, which the
  Gaussian copula lacks.
* :class:`IndependenceCopula` -- independent uniforms (the baseline "coefficients are uncorrelated
  so treat them as independent").
* :class:`MultivariateNormalModel` -- no copula: the coefficients themselves are drawn from a
  normal distribution with their mean and covariance (normal marginals too).

**Rank deficiency.** A correlation matrix estimated from ``G`` rows has rank at most ``G - 1``:
with ``K >= G`` columns (an uncentred model keeping all ``G`` modes, or more modes than grains)
it is singular, and with ``K`` close to ``G - 1`` it can be ill-conditioned; Kendall-based
estimates (``sin(pi tau / 2)``) can even be indefinite. Every fitted correlation matrix is
therefore passed through :func:`nearest_correlation`, whose eigenvalues are floored at
``eigenvalue_floor`` (default ``1e-6``): in the directions the data do not span, the copula draws
a tiny independent component instead of failing (of order ``sqrt(1e-6) = 1e-3`` in normal-score
units). ``GaussianCopula.raw_min_eigenvalue_`` records whether the repair acted. (On the 132
embedded stones with all 131 modes the normal-score correlation is well conditioned: its smallest
eigenvalue is about 0.6, since POD coefficients are uncorrelated by construction.)

Each model has ``fit(coefficients) -> self``, ``sample(n, rng)``, ``to_arrays() -> dict`` and
``from_arrays(arrays)`` (to store a fitted model in an archive).
"""

from __future__ import annotations

import functools

import numpy as np
from scipy import special

from .._params import check_array, check_int
from ..errors import ParameterError

__all__ = [
    "GaussianCopula",
    "StudentTCopula",
    "IndependenceCopula",
    "MultivariateNormalModel",
    "nearest_correlation",
    "normal_scores",
    "pseudo_observations",
    "kendall_tau_matrix",
    "COPULAS",
]

EIGENVALUE_FLOOR = 1e-6
DOF_GRID = (1.0, 1.5, 2.0, 2.5, 3.0, 4.0, 5.0, 6.0, 7.0, 8.0, 10.0, 12.0, 15.0, 20.0, 25.0,
            30.0, 40.0, 50.0, 75.0, 100.0, 200.0, 500.0)


# --------------------------------------------------------------------------- checks
def _check_count(n, name: str = "n") -> int:
    return check_int(n, name, low=1)


def _check_coefficients(c, *, min_rows: int = 3, name: str = "coefficients") -> np.ndarray:
    x = np.array(check_array(c, name, ndim=2, shape="(G, K)"))        # a copy: never mutated
    if x.shape[0] < min_rows or x.shape[1] < 1:
        raise ParameterError(
            f"`{name}` needs at least {min_rows} rows (grains) and 1 column, got shape {x.shape}"
        )
    if not np.all(np.isfinite(x)):
        raise ParameterError(f"`{name}` must be finite, got NaN or infinite entries")
    return x


def _check_floor(floor) -> float:
    f = float(floor)
    if not np.isfinite(f) or f < 0 or f >= 1:
        raise ParameterError(f"`eigenvalue_floor` must be in [0, 1), got {floor!r}")
    return f


def _check_fitted(obj) -> None:
    if getattr(obj, "dim_", None) is None:
        raise ParameterError(f"{type(obj).__name__} is not fitted: call fit(coefficients) first")


# --------------------------------------------------------------------------- tools
def normal_scores(x) -> np.ndarray:
    """Normal scores ``Phi^-1(rank / (G + 1))`` of each column (average ranks for ties).

    Parameters
    ----------
    x : (G, K) array_like

    Returns
    -------
    (G, K) float64 array.
    """
    x = np.asarray(x, dtype=np.float64)
    return special.ndtri(_average_ranks(x) / (x.shape[0] + 1.0))


def pseudo_observations(x) -> np.ndarray:
    """``rank / (G + 1)`` of each column of a ``(G, K)`` array (average ranks): in ``(0, 1)``."""
    x = np.asarray(x, dtype=np.float64)
    return _average_ranks(x) / (x.shape[0] + 1.0)


def _average_ranks(x: np.ndarray) -> np.ndarray:
    """Ranks 1..G of each column of a (G, K) array, ties given their average rank: the values of
    ``scipy.stats.rankdata(x, method="average", axis=0)``, without importing scipy.stats (about
    1 s of start-up). Columns with NaN go to scipy (its NaN rule)."""
    if not np.isfinite(x).all():
        from scipy.stats import rankdata

        return rankdata(x, method="average", axis=0)
    g = x.shape[0]
    order = np.argsort(x, axis=0, kind="stable")
    xs = np.take_along_axis(x, order, axis=0)
    first = np.ones(xs.shape, dtype=bool)            # first of a run of equal values
    first[1:] = xs[1:] != xs[:-1]
    last = np.ones(xs.shape, dtype=bool)             # last of a run
    last[:-1] = first[1:]
    pos = np.broadcast_to(np.arange(g)[:, None], xs.shape)
    start = np.maximum.accumulate(np.where(first, pos, 0), axis=0)
    stop = np.minimum.accumulate(np.where(last, pos, g - 1)[::-1], axis=0)[::-1]
    ranks = np.empty(xs.shape)
    np.put_along_axis(ranks, order, (start + stop) / 2.0 + 1.0, axis=0)
    return ranks


def _sym(a: np.ndarray) -> np.ndarray:
    return 0.5 * (a + a.T)


def _clip_rescale(a: np.ndarray, floor: float) -> np.ndarray:
    """Eigenvalues clipped at ``floor``, then rescaled to unit diagonal (stays positive definite)."""
    w, v = np.linalg.eigh(_sym(a))
    x = (v * np.maximum(w, floor)) @ v.T
    d = np.sqrt(np.diag(x))
    x = x / d[:, None] / d[None, :]
    x = _sym(x)
    np.fill_diagonal(x, 1.0)
    return x


def nearest_correlation(a, *, method: str = "higham", eigenvalue_floor: float = EIGENVALUE_FLOOR,
                        tol: float = 1e-10, max_iter: int = 500) -> np.ndarray:
    """Nearest positive-definite correlation matrix of a symmetric matrix.

    ``"higham"``: Higham's (2002) alternating projections with Dykstra's correction between the
    matrices with unit diagonal and those with eigenvalues ``>= eigenvalue_floor`` (the nearest
    correlation matrix in the Frobenius norm when the floor is 0). ``"clip"``: eigenvalues clipped
    at the floor, then rescaled to unit diagonal (cheaper, not the nearest). Both end with one
    clip-and-rescale pass, so the result always has an exact unit diagonal, is symmetric and
    admits a Cholesky factorisation. A matrix that already is such a correlation matrix (minimum
    eigenvalue ``>= eigenvalue_floor``) is returned unchanged (symmetrised copy).

    Parameters
    ----------
    a : (K, K) array_like
        Symmetric (it is symmetrised), finite.

    Returns
    -------
    (K, K) float64 array.
    """
    if method not in ("higham", "clip"):
        raise ParameterError(f"`method` must be 'higham' or 'clip', got {method!r}")
    floor = _check_floor(eigenvalue_floor)
    a = np.array(a, dtype=np.float64)
    if a.ndim != 2 or a.shape[0] != a.shape[1] or a.shape[0] < 1:
        raise ParameterError(f"`a` must be a square (K, K) matrix, got shape {a.shape}")
    if not np.all(np.isfinite(a)):
        raise ParameterError("`a` must be finite, got NaN or infinite entries")
    a = _sym(a)
    if np.allclose(np.diag(a), 1.0, rtol=0, atol=1e-12) and np.linalg.eigvalsh(a)[0] >= floor:
        np.fill_diagonal(a, 1.0)
        return a
    if method == "higham":
        y = a.copy()
        ds = np.zeros_like(a)
        for _ in range(max_iter):
            r = y - ds
            w, v = np.linalg.eigh(r)
            x = _sym((v * np.maximum(w, floor)) @ v.T)
            ds = x - r
            y_new = x.copy()
            np.fill_diagonal(y_new, 1.0)
            change = np.linalg.norm(y_new - y) / max(np.linalg.norm(y), 1.0)
            y = y_new
            if change < tol and np.linalg.norm(y - x) / max(np.linalg.norm(y), 1.0) < 1e-8:
                break
        a = y
    return _clip_rescale(a, floor) if np.linalg.eigvalsh(a)[0] < floor or method == "clip" else a


def kendall_tau_matrix(x) -> np.ndarray:
    """Kendall's tau-b between every pair of columns.

    Vectorised over columns with the pairwise-sign formula
    ``tau_kl = sum s_k s_l / sqrt(sum s_k^2 sum s_l^2)`` where ``s_k = sign(x_ik - x_jk)`` over
    pairs ``i < j`` (exactly scipy's tau-b, ties included), in blocks of rows so memory stays
    bounded. Cost is ``O(G^2 K^2)``: meant for the few hundred grains of a training set; for many
    rows and few columns, :func:`scipy.stats.kendalltau` per pair is used instead.

    Parameters
    ----------
    x : (G, K) array_like

    Returns
    -------
    (K, K) float64 array, unit diagonal (``nan`` rows/columns for constant columns).
    """
    x = np.asarray(x, dtype=np.float64)
    if x.ndim != 2 or x.shape[0] < 2:
        raise ParameterError(f"`x` must be a (G, K) array with G >= 2, got shape {x.shape}")
    g, k = x.shape
    if g * g * k > 4e8 or g > 3000:
        from scipy.stats import kendalltau

        tau = np.eye(k)
        for i in range(k):
            for j in range(i + 1, k):
                tau[i, j] = tau[j, i] = kendalltau(x[:, i], x[:, j]).statistic
        return tau
    num = np.zeros((k, k))
    block = max(1, int(2e6 // (g * k)))  # about 16 MB of signs per block
    for start in range(0, g, block):
        rows = x[start:start + block]                    # (b, K)
        s = np.sign(rows[:, None, :] - x[None, :, :])    # (b, G, K)
        s = s.reshape(-1, k)
        num += s.T @ s
    d = np.sqrt(np.diag(num))
    with np.errstate(invalid="ignore", divide="ignore"):
        tau = num / d[:, None] / d[None, :]
    np.fill_diagonal(tau, 1.0)
    return np.clip(tau, -1.0, 1.0)


def _cholesky(r: np.ndarray) -> np.ndarray:
    return np.linalg.cholesky(r)


def _one_blas_thread(fit):
    """Run a ``fit`` with one BLAS thread: the K x K factorizations are small, and BLAS threads
    cost far more than they save on them (a 131 x 131 Cholesky took 0.3 s instead of 0.1 ms
    with two OpenBLAS threads on a busy machine); the fitted matrices are then also the same
    bytes whatever the number of cores."""
    @functools.wraps(fit)
    def wrapper(self, *args, **kwargs):
        from ..parallel import _one_blas_thread as one_thread

        with one_thread():
            return fit(self, *args, **kwargs)

    return wrapper


# --------------------------------------------------------------------------- models
class _CorrelationCopula:
    """What the Gaussian and the Student t copula share: a repaired correlation matrix of the
    coefficients and its Cholesky factor, which turns independent normals into correlated ones.
    A subclass fits the matrix in ``_fit(c)`` and sets it with ``_set_correlation``."""

    output = "uniforms"

    @_one_blas_thread
    def fit(self, coefficients):
        """Fit on ``(G, K)`` coefficients (``G >= 3``); returns ``self``."""
        self._fit(_check_coefficients(coefficients))
        return self

    def _set_correlation(self, r: np.ndarray) -> None:
        self.correlation_ = r
        self._chol = _cholesky(r)
        self.dim_ = r.shape[0]

    def _correlated_normals(self, n: int, rng) -> tuple[np.ndarray, np.random.Generator]:
        """``(n, K)`` standard normals with this correlation, and the generator (seed or
        Generator ``rng``) that drew them, for what the copula draws next."""
        _check_fitted(self)
        n = _check_count(n)
        rng = np.random.default_rng(rng)
        return rng.standard_normal((n, self.dim_)) @ self._chol.T, rng


class GaussianCopula(_CorrelationCopula):
    """Gaussian copula fitted on normal scores of ranks.

    Parameters
    ----------
    eigenvalue_floor : float
        Smallest eigenvalue allowed in the repaired correlation matrix (see module docs).

    Attributes
    ----------
    correlation_ : (K, K) float64 array
        Repaired correlation matrix of the normal scores.
    raw_min_eigenvalue_ : float
        Smallest eigenvalue of the score correlation before repair (< floor means it was repaired).
    dim_ : int
        ``K``.
    """

    name = "gaussian"

    def __init__(self, *, eigenvalue_floor: float = EIGENVALUE_FLOOR):
        self.eigenvalue_floor = _check_floor(eigenvalue_floor)
        self.correlation_ = None
        self.raw_min_eigenvalue_ = None
        self.dim_ = None

    def _fit(self, c: np.ndarray) -> None:
        z = normal_scores(c)
        if c.shape[1] == 1:
            r = np.ones((1, 1))
        else:
            r = np.corrcoef(z, rowvar=False)
        r = np.where(np.isfinite(r), r, 0.0)  # constant column: no dependence information
        np.fill_diagonal(r, 1.0)
        self.raw_min_eigenvalue_ = float(np.linalg.eigvalsh(r)[0])
        self._set_correlation(nearest_correlation(r, eigenvalue_floor=self.eigenvalue_floor))

    def sample(self, n: int, rng=None) -> np.ndarray:
        """``(n, K)`` uniforms in ``[0, 1]`` with this copula; ``rng``: seed or Generator."""
        z, _ = self._correlated_normals(n, rng)
        return special.ndtr(z, out=z)          # in place: one (n, K) array less per batch

    def to_arrays(self) -> dict[str, np.ndarray]:
        _check_fitted(self)
        return {"correlation": self.correlation_,
                "eigenvalue_floor": np.array(self.eigenvalue_floor),
                "raw_min_eigenvalue": np.array(self.raw_min_eigenvalue_)}

    @classmethod
    def from_arrays(cls, arrays) -> GaussianCopula:
        obj = cls(eigenvalue_floor=float(arrays["eigenvalue_floor"]))
        obj.raw_min_eigenvalue_ = float(arrays["raw_min_eigenvalue"])
        obj._set_correlation(np.array(arrays["correlation"], dtype=np.float64))
        return obj


class StudentTCopula(_CorrelationCopula):
    """Student t copula: correlation from Kendall's tau, degrees of freedom by maximum likelihood.

    The correlation is ``sin(pi tau / 2)`` of the Kendall tau matrix (a consistent estimator for
    every elliptical copula), repaired with :func:`nearest_correlation`. The degrees of freedom
    maximise the copula log-likelihood of the pseudo-observations ``rank / (G + 1)`` over
    ``dof_grid`` (values above a few hundred are practically the Gaussian copula).

    Attributes
    ----------
    correlation_ : (K, K) float64 array
    dof_ : float
    loglik_ : (len(dof_grid),) float64 array
        Log-likelihood at each grid value.
    dim_ : int
    """

    name = "student-t"

    def __init__(self, *, dof_grid=DOF_GRID, eigenvalue_floor: float = EIGENVALUE_FLOOR):
        grid = np.asarray(dof_grid, dtype=np.float64).ravel()
        if grid.size == 0 or not np.all(np.isfinite(grid)) or np.any(grid <= 0):
            raise ParameterError(f"`dof_grid` must hold positive finite numbers, got {dof_grid!r}")
        self.dof_grid = grid
        self.eigenvalue_floor = _check_floor(eigenvalue_floor)
        self.correlation_ = None
        self.dof_ = None
        self.loglik_ = None
        self.dim_ = None

    def _fit(self, c: np.ndarray) -> None:
        tau = kendall_tau_matrix(c)
        tau = np.where(np.isfinite(tau), tau, 0.0)
        np.fill_diagonal(tau, 1.0)
        r = nearest_correlation(np.sin(0.5 * np.pi * tau), eigenvalue_floor=self.eigenvalue_floor)
        u = pseudo_observations(c)
        self.loglik_ = np.array([_t_copula_loglik(u, r, nu) for nu in self.dof_grid])
        self.dof_ = float(self.dof_grid[int(np.argmax(self.loglik_))])
        self._set_correlation(r)

    def sample(self, n: int, rng=None) -> np.ndarray:
        """``(n, K)`` uniforms in ``[0, 1]``; ``rng``: seed or Generator."""
        z, rng = self._correlated_normals(n, rng)
        n = z.shape[0]
        w = rng.chisquare(self.dof_, size=n) / self.dof_
        return special.stdtr(self.dof_, z / np.sqrt(w)[:, None])

    def to_arrays(self) -> dict[str, np.ndarray]:
        _check_fitted(self)
        return {"correlation": self.correlation_, "dof": np.array(self.dof_),
                "dof_grid": self.dof_grid, "loglik": self.loglik_,
                "eigenvalue_floor": np.array(self.eigenvalue_floor)}

    @classmethod
    def from_arrays(cls, arrays) -> StudentTCopula:
        obj = cls(dof_grid=arrays["dof_grid"], eigenvalue_floor=float(arrays["eigenvalue_floor"]))
        obj.loglik_ = np.array(arrays["loglik"], dtype=np.float64)
        obj.dof_ = float(arrays["dof"])
        obj._set_correlation(np.array(arrays["correlation"], dtype=np.float64))
        return obj


def _t_copula_loglik(u: np.ndarray, r: np.ndarray, nu: float) -> float:
    """Sum over rows of the log density of the t copula with correlation ``r`` and ``nu`` dof."""
    g, k = u.shape
    x = special.stdtrit(nu, u)
    chol = np.linalg.cholesky(r)
    y = np.linalg.solve(chol, x.T)            # (K, G): chol^-1 x
    q = np.einsum("ij,ij->j", y, y)           # x^T R^-1 x per row
    logdet = 2.0 * np.log(np.diag(chol)).sum()
    joint = (special.gammaln(0.5 * (nu + k)) - special.gammaln(0.5 * nu)
             - 0.5 * k * np.log(nu * np.pi) - 0.5 * logdet
             - 0.5 * (nu + k) * np.log1p(q / nu))
    margin = (special.gammaln(0.5 * (nu + 1)) - special.gammaln(0.5 * nu)
              - 0.5 * np.log(nu * np.pi) - 0.5 * (nu + 1) * np.log1p(x * x / nu)).sum(axis=1)
    return float(np.sum(joint - margin))


class IndependenceCopula:
    """Independent uniforms: each coefficient drawn from its marginal alone."""

    name = "independent"
    output = "uniforms"

    def __init__(self):
        self.dim_ = None

    def fit(self, coefficients) -> IndependenceCopula:
        """Record ``K`` from ``(G, K)`` coefficients; returns ``self``."""
        self.dim_ = _check_coefficients(coefficients).shape[1]
        return self

    def sample(self, n: int, rng=None) -> np.ndarray:
        """``(n, K)`` independent uniforms in ``[0, 1)``."""
        _check_fitted(self)
        n = _check_count(n)
        return np.random.default_rng(rng).random((n, self.dim_))

    def to_arrays(self) -> dict[str, np.ndarray]:
        _check_fitted(self)
        return {"dim": np.array(self.dim_)}

    @classmethod
    def from_arrays(cls, arrays) -> IndependenceCopula:
        obj = cls()
        obj.dim_ = int(arrays["dim"])
        return obj


class MultivariateNormalModel:
    """Coefficients drawn from ``N(mean, covariance)`` fitted on them (no copula, for comparison).

    The covariance's eigenvalues below ``1e-12`` times the largest are set to 0 (a rank-deficient
    covariance samples in the spanned subspace only).

    Attributes
    ----------
    mean_ : (K,) float64 array
    covariance_ : (K, K) float64 array
    dim_ : int
    """

    name = "normal"
    output = "coefficients"

    def __init__(self):
        self.mean_ = None
        self.covariance_ = None
        self.dim_ = None

    @_one_blas_thread
    def fit(self, coefficients) -> MultivariateNormalModel:
        """Fit mean and covariance (``ddof=1``) on ``(G, K)`` coefficients; returns ``self``."""
        c = _check_coefficients(coefficients)
        self._set(c.mean(axis=0), np.atleast_2d(np.cov(c, rowvar=False)))
        return self

    def _set(self, mean: np.ndarray, cov: np.ndarray) -> None:
        self.mean_ = mean
        self.covariance_ = _sym(cov)
        w, v = np.linalg.eigh(self.covariance_)
        # Eigenvalues at round-off level of the largest are zero (rank-deficient covariance).
        w = np.where(w > 1e-12 * max(w[-1], 0.0), w, 0.0)
        self._factor = v * np.sqrt(w)  # cov = factor @ factor.T
        self.dim_ = mean.shape[0]

    def sample(self, n: int, rng=None) -> np.ndarray:
        """``(n, K)`` coefficient vectors."""
        _check_fitted(self)
        n = _check_count(n)
        z = np.random.default_rng(rng).standard_normal((n, self.dim_))
        return self.mean_ + z @ self._factor.T

    def to_arrays(self) -> dict[str, np.ndarray]:
        _check_fitted(self)
        return {"mean": self.mean_, "covariance": self.covariance_}

    @classmethod
    def from_arrays(cls, arrays) -> MultivariateNormalModel:
        obj = cls()
        obj._set(np.array(arrays["mean"], dtype=np.float64),
                 np.array(arrays["covariance"], dtype=np.float64))
        return obj


COPULAS = {
    "gaussian": GaussianCopula,
    "student-t": StudentTCopula,
    "independent": IndependenceCopula,
    "normal": MultivariateNormalModel,
}
