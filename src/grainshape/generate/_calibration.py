"""Descriptor calibration of a generator: rejection of candidates by a density ratio.

The Gaussian copula of the POD coefficients reproduces each coefficient's distribution and their
rank correlations, but not the *coherence* of a real stone's fine relief (edges and facets):
its grains come out rougher than the stones (lower convexity and sphericity; docs/generator.md).
Calibration corrects that bias where it is observed, on the descriptors themselves.

Let ``p`` be the density of the chosen descriptors over the training grains -- the
**reference**, best the exact descriptors of the scanned meshes -- and ``q`` their density over
the generator's own candidates (a pilot draw made when the generator is fitted). A candidate with
descriptors ``x`` is kept with probability ``min(1, w(x) / c)``, ``w`` an estimate of ``p / q``:
the kept grains then have the reference's distribution on those descriptors
(sampling-importance-resampling by rejection), and the copula's structure in everything else.
``c`` caps the ratio at a high quantile of the pilot's ratios (default 0.98), so a few
candidates in the tails of ``q`` cannot drive the acceptance rate to zero.

Two estimates of the ratio (``method``):

* ``"tilt"`` (the default, for any number of descriptors): an **exponential tilt** of the pilot,
  ``w(x) = exp(lambda . phi(z))`` with ``z`` the descriptors standardised by the reference's mean
  and spread (volumes, areas and lengths on their logarithm) and ``phi(z) = (z_j, z_j^2)``:
  ``lambda`` is the one for which the tilted pilot has the reference's mean and variance of
  every calibrated descriptor (entropy balancing: the convex dual, solved by Newton steps, with a
  ridge ``|lambda|^2 / (2 G)`` for ``G`` reference grains, so moments known to 1/sqrt(G) are not
  matched beyond that; then corrected for the cap). Two numbers per descriptor are estimated
  from the reference, whatever the dimension: it holds with some dozens of grains and seven
  descriptors, where a kernel density in 7-D does not. Its cost per candidate is one dot
  product (the descriptors themselves cost the convex hull of convexity).
* ``"kde"`` (generator files written before the tilt): ``p`` and ``q`` Gaussian kernel density
  estimates (Scott's bandwidth) of the standardised descriptors; fine in 1-D or 2-D with a
  hundred grains, but the kept grains follow the reference *smoothed* by the kernel (wider by a
  factor ``1 + G^(-2/(d+4))`` in variance), which grows quickly with ``d``.

What it cannot do: give the grains a property none of the candidates has (the acceptance rate
says how far apart ``p`` and ``q`` are), or fix descriptors it does not see: calibrating a few
descriptors moves every one that correlates with them, so the command line's default calibrates
all seven it validates (``CALIBRATED_OPTIONS``).
"""

from __future__ import annotations

import numpy as np

from ..errors import ParameterError

#: Candidates of the pilot draw that estimates the density of the generator's own grains.
PILOT = 4096
#: Quantile of the pilot's density ratios where the ratio is capped.
CAP_QUANTILE = 0.98
#: Seed of the pilot draw: fixed, so fitting the same generator twice gives the same calibration.
PILOT_SEED = 20261221
#: Estimates of the density ratio; the first is the one of new calibrations.
METHODS = ("tilt", "kde")
#: Clip of the smoothed reference distribution function before its normal quantile.
_EPS = 1e-12
#: Shares of the candidates the tilt may keep, tried in this order: the first whose capped
#: tilt reaches the reference's moments (within ``MOMENT_TOLERANCE / sqrt(G)``) is used, else
#: the last. The cap is 1 / acceptance times the mean weight.
ACCEPTANCES = (0.25, 0.2, 0.15, 0.1, 0.07, 0.05)
#: Tolerance of the tilt's moments, in standard errors of the reference's mean (1 / sqrt(G)).
MOMENT_TOLERANCE = 0.5
#: Ridge of the tilt's dual (keeps lambda finite where the moments cannot be reached).
_RIDGE = 1e-4
_NEWTON_STEPS = 200


def min_grains(n_descriptors: int, method: str = "tilt") -> int:
    """The fewest grains (with finite values) a calibration on ``n_descriptors`` descriptors is
    fitted on: the tilt estimates a mean and a variance per descriptor, whatever their number
    (4, as many as the kernel calibration of two descriptors needed); a kernel density needs
    a non-singular covariance, so more than ``d + 1``."""
    return 4 if method == "tilt" else int(n_descriptors) + 2


class DescriptorCalibration:
    """Acceptance probabilities that bring generated grains to a reference on a few descriptors.

    Parameters
    ----------
    names : sequence of str
        Descriptor names (radial registry names, e.g. ``("convexity", "sphericity")``).
    reference : (G, d) array
        The reference grains' values of the ``d`` descriptors (rows with a non-finite value are
        left out).
    pilot : (P, d) array
        The generator's own candidates' values (the pilot draw).
    cap_quantile : float in (0, 1]
        The density ratio is capped at this quantile of the pilot's ratios.
    method : {"tilt", "kde"}
        The estimate of the density ratio (module docstring).
    """

    def __init__(self, names, reference, pilot, *, cap_quantile: float = CAP_QUANTILE,
                 method: str = METHODS[0], target_acceptance: float | None = None,
                 fitted: dict | None = None):
        self.names = tuple(str(n) for n in names)
        d = len(self.names)
        ref = np.asarray(reference, dtype=np.float64)
        pil = np.asarray(pilot, dtype=np.float64)
        if d == 0 or ref.ndim != 2 or pil.ndim != 2 or ref.shape[1] != d or pil.shape[1] != d:
            raise ParameterError(f"calibration on {self.names}: reference and pilot must be (n, {d}) "
                                 f"arrays, got shapes {ref.shape} and {pil.shape}")
        ref = ref[np.all(np.isfinite(ref), axis=1)]
        pil = pil[np.all(np.isfinite(pil), axis=1)]
        if method not in METHODS:
            raise ParameterError(f"calibration `method` must be one of {METHODS}, got {method!r}")
        if min(len(ref), len(pil)) < min_grains(d, method):
            raise ParameterError(f"calibration on {self.names} needs more than "
                                 f"{min_grains(d, method) - 1} reference "
                                 f"grains and pilot grains with finite values, got {len(ref)} and "
                                 f"{len(pil)}")
        if not 0.0 < cap_quantile <= 1.0:
            raise ParameterError(f"`cap_quantile` must be in (0, 1], got {cap_quantile!r}")
        self.reference = ref
        self.pilot = pil
        self.cap_quantile = float(cap_quantile)
        self.method = method
        if target_acceptance is not None and not 0.0 < target_acceptance <= 1.0:
            raise ParameterError(f"`target_acceptance` must be in (0, 1], got "
                                 f"{target_acceptance!r}")
        self._scores = None
        spread = ref.std(axis=0)
        if not np.all(spread > 0):
            flat = [n for n, s in zip(self.names, spread, strict=True) if not s > 0]
            raise ParameterError(f"calibration on {flat}: the reference grains all have the same "
                                 "value, so there is no distribution to match")
        if method == "tilt":    # normal scores of the smoothed reference distribution
            q75, q25 = np.quantile(ref, [0.75, 0.25], axis=0)
            robust = np.where(q75 > q25, np.minimum(spread, (q75 - q25) / 1.349), spread)
            self._scores = (ref, 0.9 * robust * len(ref) ** -0.2)
        ref_t = self._transformed(ref)
        self._mean = ref_t.mean(axis=0)
        self._scale = ref_t.std(axis=0)
        if method == "kde":
            self._fit_kde(ref, pil)
            self.cap = float(np.quantile(self.ratio(pil), self.cap_quantile))
            self.target_acceptance = None
            self.moment_gap = None
        elif fitted is not None:        # the tilt as fitted and saved: not fitted again
            self._restore_tilt(fitted, target_acceptance)
            return
        else:
            self._fit_tilt(ref, pil, target_acceptance)
        #: Expected share of candidates kept (on the pilot draw).
        self.acceptance = float(np.mean(self.probability(pil)))

    def _transformed(self, x: np.ndarray) -> np.ndarray:
        """The tilt's coordinates: each descriptor's normal score ``Phi^-1(F(x))`` under the
        reference's distribution function smoothed by a Gaussian kernel (Silverman's bandwidth):
        the reference is about N(0, 1) on every descriptor, whatever its skew (a gravel's
        convexity piling up near 1, a stone's long tail of low convexity)."""
        if self._scores is None:
            return x
        from scipy.special import ndtr, ndtri

        ref, bw = self._scores
        out = np.empty(x.shape)
        buf = np.empty((len(x), len(ref)))       # one (n, G) work array, operations in place
        for j in range(x.shape[1]):
            np.subtract(x[:, j, None], ref[None, :, j], out=buf)
            np.divide(buf, bw[j], out=buf)
            ndtr(buf, out=buf)
            f = buf.mean(axis=1)
            out[:, j] = ndtri(np.clip(f, _EPS, 1.0 - _EPS))
        return out

    def _standard(self, x: np.ndarray) -> np.ndarray:
        return (self._transformed(x) - self._mean) / self._scale

    def _fit_kde(self, ref: np.ndarray, pil: np.ndarray) -> None:
        from scipy.stats import gaussian_kde

        try:
            self._p = gaussian_kde(self._standard(ref).T)
            self._q = gaussian_kde(self._standard(pil).T)
        except np.linalg.LinAlgError as exc:
            raise ParameterError(f"calibration on {self.names}: the descriptors are degenerate "
                                 f"(collinear) on the reference or the pilot grains ({exc})") from None

    @staticmethod
    def _features(z: np.ndarray) -> np.ndarray:
        return np.concatenate([z, z * z], axis=1)

    def _fit_tilt(self, ref: np.ndarray, pil: np.ndarray, acceptance) -> None:
        """The capped exponential tilt with the largest acceptance of ``ACCEPTANCES`` that
        reaches the reference's moments (or the given ``acceptance``)."""
        target = np.concatenate([[1.0], self._features(self._standard(ref)).mean(axis=0)])
        phi = np.column_stack([np.ones(len(pil)), self._features(self._standard(pil))])
        tolerance = MOMENT_TOLERANCE / np.sqrt(len(ref))
        for a in (ACCEPTANCES if acceptance is None else (acceptance,)):
            lam, gap = _capped_tilt(phi, target, 1.0 / a)
            if gap <= tolerance:
                break
        self._lam = lam
        self.cap = 1.0 / a
        self.target_acceptance = float(a)
        #: Largest gap between a moment of the tilted pilot and the reference's (standardised).
        self.moment_gap = float(gap)

    def _restore_tilt(self, fitted: dict, target_acceptance) -> None:
        """The fitted tilt from :meth:`to_arrays`' ``lambda`` and ``fit`` (cap, acceptance,
        moment gap): what fitting it again on the same reference and pilot would give."""
        lam = np.asarray(fitted["lambda"], dtype=np.float64).ravel()
        fit = np.asarray(fitted["fit"], dtype=np.float64).ravel()
        if lam.shape != (1 + 2 * len(self.names),) or fit.shape != (3,) \
                or not (np.all(np.isfinite(lam)) and np.all(np.isfinite(fit))) \
                or not (fit[0] >= 1.0 and 0.0 < fit[1] <= 1.0) or target_acceptance is None:
            raise ParameterError(f"the saved tilt of the calibration on {self.names} is "
                                 f"invalid (lambda of shape {lam.shape}, fit {fit.tolist()})")
        self._lam = lam
        self.cap = float(fit[0])
        self.acceptance = float(fit[1])
        self.moment_gap = float(fit[2])
        self.target_acceptance = float(target_acceptance)

    def ratio(self, values: np.ndarray) -> np.ndarray:
        """Density ratio ``p / q`` of the reference over the candidates at ``values (n, d)``
        (for the tilt, up to a constant factor, which the cap absorbs)."""
        values = np.asarray(values, dtype=np.float64)
        if self.method == "tilt":
            phi = self._features(self._standard(values))
            # lambda . phi summed feature by feature, in the same order for every row: a
            # candidate's ratio does not depend on the other rows evaluated with it (a matrix-
            # vector product's rounding does, with the number of rows), so measuring the
            # candidates of a batch in parts decides each as measuring them all at once does
            s = np.full(len(phi), self._lam[0])
            for k in range(phi.shape[1]):
                s += phi[:, k] * self._lam[1 + k]
            with np.errstate(over="ignore", invalid="ignore"):
                return np.minimum(np.exp(s), self.cap)
        z = self._standard(values).T
        q = self._q(z)
        with np.errstate(divide="ignore", invalid="ignore"):
            r = self._p(z) / q
        return np.where(q > 0, r, 0.0)

    def probability(self, values: np.ndarray) -> np.ndarray:
        """Acceptance probability ``min(1, ratio / cap)`` of candidates ``values (n, d)``; 0 for a
        candidate with a non-finite descriptor."""
        values = np.asarray(values, dtype=np.float64)
        ok = np.all(np.isfinite(values), axis=1)
        p = np.zeros(len(values))
        if ok.any():
            p[ok] = np.minimum(1.0, self.ratio(values[ok]) / self.cap)
        return p

    def to_arrays(self) -> dict[str, np.ndarray]:
        """The arrays a generator file keeps: the reference and pilot values; ``method``, the
        index of :data:`METHODS` (files without it are ``"kde"``); for the tilt, what its fit
        learned (``lambda``; ``fit``: cap, acceptance, moment gap), so that loading it does not
        fit it again (files without them are fitted again from the values, to the same
        numbers)."""
        out = {"reference": self.reference, "pilot": self.pilot,
               "method": np.array([METHODS.index(self.method)], dtype=np.int64),
               "target_acceptance": np.array([self.target_acceptance or 0.0])}
        if self.method == "tilt":
            out["lambda"] = np.asarray(self._lam, dtype=np.float64)
            out["fit"] = np.array([self.cap, self.acceptance, self.moment_gap])
        return out

    @classmethod
    def from_arrays(cls, names, arrays: dict, cap_quantile: float) -> DescriptorCalibration:
        method = "kde"
        if "method" in arrays:
            code = np.asarray(arrays["method"]).ravel()
            if code.size != 1 or not 0 <= int(code[0]) < len(METHODS):
                raise ParameterError(f"unknown calibration method {code.tolist()}")
            method = METHODS[int(code[0])]
        target = None
        if method == "tilt":
            target = float(np.asarray(arrays["target_acceptance"]).ravel()[0])
        fitted = None
        if method == "tilt" and "lambda" in arrays and "fit" in arrays:
            fitted = {"lambda": arrays["lambda"], "fit": arrays["fit"]}
        return cls(names, arrays["reference"], arrays["pilot"], cap_quantile=cap_quantile,
                   method=method, target_acceptance=target, fitted=fitted)


def _capped_tilt(phi: np.ndarray, target: np.ndarray, cap: float) -> tuple[np.ndarray, float]:
    """``lambda`` of the weights ``w = min(exp(phi . lambda), cap)`` over the pilot's features
    ``phi (P, 1 + f)`` (first column 1) whose mean is 1 and whose weighted feature means are
    ``target[1:]``, and the largest remaining gap. The convex dual ``mean h(phi . lambda) -
    lambda . target + ridge |lambda|^2 / 2`` (``h' = min(exp, cap)``), by Newton steps."""
    log_cap = np.log(cap)
    ridge = np.full(phi.shape[1], _RIDGE)
    ridge[0] = 0.0          # the level: mean weight exactly 1
    lam = np.zeros(phi.shape[1])

    def parts(lam):
        s = phi @ lam
        e = np.exp(np.minimum(s, log_cap))
        low = s < log_cap
        h = np.where(low, e, cap * (s - log_cap + 1.0))
        return h.mean() - lam @ target + 0.5 * (ridge * lam) @ lam, np.where(low, e, cap), \
            np.where(low, e, 0.0)

    f, w, curv = parts(lam)
    for _ in range(_NEWTON_STEPS):
        grad = (w @ phi) / len(phi) - target + ridge * lam
        if np.max(np.abs(grad)) < 1e-9:
            break
        hess = (phi * curv[:, None]).T @ phi / len(phi) + np.diag(ridge + 1e-12)
        step = np.linalg.solve(hess, grad)
        t = 1.0
        while True:
            trial = lam - t * step
            f1, w1, c1 = parts(trial)
            if f1 <= f - 0.25 * t * grad @ step or t < 1e-10:
                break
            t *= 0.5
        lam, f, w, curv = trial, f1, w1, c1
    moments = (w @ phi) / w.sum()
    return lam, float(np.max(np.abs(moments[1:] - target[1:])))
