"""Descriptor calibration of a generator: rejection by a density ratio on a few descriptors.

The Gaussian copula of the POD coefficients reproduces each coefficient's distribution and their
rank correlations, but not the *coherence* of a real stone's fine relief (edges and facets):
its grains come out rougher than the stones (lower convexity and sphericity; docs/generator.md).
Calibration corrects that bias where it is observed, on the descriptors themselves.

Let ``p`` be the density of the chosen descriptors (say convexity and sphericity) over the
training grains -- the **reference**, best the exact descriptors of the scanned meshes -- and ``q``
their density over the generator's own candidates. A candidate with descriptors ``x`` is kept with
probability ``min(1, (p(x) / q(x)) / c)``: the kept grains then have the density ``p`` of the
reference on those descriptors (sampling-importance-resampling by rejection), and the copula's
structure in everything else. ``p`` and ``q`` are Gaussian kernel density estimates (Scott's
bandwidth) of the standardised descriptors, ``q`` on a pilot draw of the generator made when it
is fitted; ``c`` caps the ratio at a high quantile of the pilot's ratios (default 0.98), so a few
candidates in the tails of ``q`` cannot drive the acceptance rate to zero: above the cap the
reference density is followed only up to it.

What it cannot do: give the grains a property none of the candidates has (the acceptance rate
says how far apart ``p`` and ``q`` are), or fix descriptors it does not see.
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


def min_grains(n_descriptors: int) -> int:
    """The fewest grains (with finite values) a calibration on ``n_descriptors`` descriptors is
    fitted on: its kernel density needs a non-singular covariance, so more than ``d + 1``."""
    return int(n_descriptors) + 2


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
    """

    def __init__(self, names, reference, pilot, *, cap_quantile: float = CAP_QUANTILE):
        from scipy.stats import gaussian_kde

        self.names = tuple(str(n) for n in names)
        d = len(self.names)
        ref = np.asarray(reference, dtype=np.float64)
        pil = np.asarray(pilot, dtype=np.float64)
        if d == 0 or ref.ndim != 2 or pil.ndim != 2 or ref.shape[1] != d or pil.shape[1] != d:
            raise ParameterError(f"calibration on {self.names}: reference and pilot must be (n, {d}) "
                                 f"arrays, got shapes {ref.shape} and {pil.shape}")
        ref = ref[np.all(np.isfinite(ref), axis=1)]
        pil = pil[np.all(np.isfinite(pil), axis=1)]
        if min(len(ref), len(pil)) < min_grains(d):
            raise ParameterError(f"calibration on {self.names} needs more than "
                                 f"{min_grains(d) - 1} reference "
                                 f"grains and pilot grains with finite values, got {len(ref)} and "
                                 f"{len(pil)}")
        if not 0.0 < cap_quantile <= 1.0:
            raise ParameterError(f"`cap_quantile` must be in (0, 1], got {cap_quantile!r}")
        self.reference = ref
        self.pilot = pil
        self.cap_quantile = float(cap_quantile)
        self._mean = ref.mean(axis=0)
        self._scale = ref.std(axis=0)
        if not np.all(self._scale > 0):
            flat = [n for n, s in zip(self.names, self._scale, strict=True) if not s > 0]
            raise ParameterError(f"calibration on {flat}: the reference grains all have the same "
                                 "value, so there is no distribution to match")
        try:
            self._p = gaussian_kde(self._standard(ref).T)
            self._q = gaussian_kde(self._standard(pil).T)
        except np.linalg.LinAlgError as exc:
            raise ParameterError(f"calibration on {self.names}: the descriptors are degenerate "
                                 f"(collinear) on the reference or the pilot grains ({exc})") from None
        self.cap = float(np.quantile(self.ratio(pil), self.cap_quantile))
        #: Expected share of candidates kept (on the pilot draw).
        self.acceptance = float(np.mean(self.probability(pil)))

    def _standard(self, x: np.ndarray) -> np.ndarray:
        return (x - self._mean) / self._scale

    def ratio(self, values: np.ndarray) -> np.ndarray:
        """Density ratio ``p / q`` of the reference over the candidates at ``values (n, d)``."""
        z = self._standard(np.asarray(values, dtype=np.float64)).T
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
        return {"reference": self.reference, "pilot": self.pilot}

    @classmethod
    def from_arrays(cls, names, arrays: dict, cap_quantile: float) -> DescriptorCalibration:
        return cls(names, arrays["reference"], arrays["pilot"], cap_quantile=cap_quantile)
