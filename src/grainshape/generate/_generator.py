"""The generator of virtual grains: marginals + dependence model of the POD coefficients.

A fitted :class:`GrainGenerator` draws coefficient vectors ``a`` (n, k) -- uniforms from the copula
turned into coefficients by the empirical marginals of the training coefficients, or directly from
a multivariate normal -- and maps them to radial functions ``r = mean + a @ modes[:k]`` with
:meth:`ShapeModel.reconstruct`.

**The class's default is the paper's method** (``grainshape generate --preset paper``): Gaussian
copula, exact empirical marginals, all modes of the POD of the radii. The command line's default
is ``CALIBRATED_OPTIONS`` of :mod:`grainshape.generate` (``--preset calibrated``: size/shape
separation, log radii, all modes, calibrated jointly on the scans' seven descriptors), the
generator that validated best against held-out original stones (docs/generator.md, "The
default"). On the 132 embedded stones the paper's method matches surface, volume, mean radius,
elongation and flatness, but not sphericity and convexity: the generated grains are rougher
(convexity median 0.887 against 0.915), because independent-looking draws of the many high-order
coefficients add incoherent small-scale relief (see docs/generator.md for the measurements).
Options (the class's parameters below): ``normalize="mean_radius"`` (size/shape separation),
``transform="log"`` (the POD of ``log r``), ``energy=e`` (the modes holding a share ``e`` of
the POD energy) and ``calibrate=(...)`` (descriptor calibration by a density-ratio rejection,
:mod:`grainshape.generate._calibration`, correcting the copula's roughness bias where it shows).

The recommended setting for DEM use, ``RECOMMENDED_OPTIONS`` of :mod:`grainshape.generate`
(size/shape separation, log radii, an energy threshold), matches all seven descriptors of the
stones' radial meshes, not of the original scans (against those it is the worst measured route;
``--preset auto`` chooses by held-out validation against the originals); docs/generator.md gives
the tables, the trade-offs and how to check it on other grains.

Rejection of invalid candidates and the one seeded stream: :mod:`grainshape.generate._stream`
and :mod:`grainshape.generate._grains`; saving and loading: :mod:`grainshape.generate._persist`.
"""

from __future__ import annotations

import numbers
import os
from collections.abc import Callable, Iterable, Iterator
from pathlib import Path

import numpy as np

from .. import _defaults as _d
from .._defaults import CALIBRATED_OPTIONS, RECOMMENDED_OPTIONS
from .._params import check_float, check_int
from ..errors import ModelFileError, ParameterError
from . import _persist, _stream
from ._calibration import PILOT, PILOT_SEED, DescriptorCalibration
from ._copulas import COPULAS
from ._grains import (
    BATCH,
    MAX_REJECTION,
    NORMALIZE_OPTIONS,
    STREAM_BLOCK,
    TRANSFORMS,
    GeneratedGrains,
    _reconstruct,
    calibrate_names,
    stream_blocks,
)
from ._marginals import MARGINAL_KINDS, EmpiricalMarginal

__all__ = ["GrainGenerator", "GeneratedGrains", "open_generator", "stream_blocks",
           "calibrate_names", "CALIBRATED_OPTIONS", "RECOMMENDED_OPTIONS", "BATCH",
           "MAX_REJECTION", "DEFAULT_FLOOR_FRACTION", "NORMALIZE_OPTIONS", "TRANSFORMS",
           "STREAM_BLOCK"]

DEFAULT_FLOOR_FRACTION = 0.05
_MODEL_ATTRS = ("mean_", "modes_", "coefficients_", "eigenvalues_", "reconstruct")


class GrainGenerator:
    """Generator of virtual grains statistically equivalent to the training grains of a model.

    The scikit-learn pattern: options in the constructor, the data (a fitted shape model) in
    :meth:`fit`, learned attributes ending in ``_``, randomness named ``rng``:
    ``GrainGenerator(copula="gaussian").fit(model).sample(1000, rng=1)``.

    Parameters
    ----------
    copula : {"gaussian", "student-t", "independent", "normal"}
        Dependence model of the coefficients. ``"normal"`` draws the coefficients from a
        multivariate normal with their mean and covariance (no copula, normal marginals:
        ``marginal`` is then ignored).
    marginal : {"exact", "interpolated", "kde"}
        Marginal distribution of each coefficient (see :mod:`grainshape.generate._marginals`).
    n_modes : int, optional
        Number ``k`` of modes whose coefficients are generated (the others are zero). Default: all
        ``K`` (the paper keeps all modes: zero POD error). With ``normalize`` or ``transform``,
        modes of the working model (see below).
    radius_floor : float, optional
        Grains with any radius below it are rejected. Default: ``DEFAULT_FLOOR_FRACTION`` (5 %) of
        the smallest training radius.
    normalize : {None, "mean_radius"}
        ``None`` (the paper): the POD of the radii themselves. ``"mean_radius"``: size and shape
        are separated -- each training grain's radii are divided by its mean radius ``R_m``
        (solid-angle weighted) before a POD of the shapes, and ``log R_m`` becomes one more
        variable of the copula, next to the shape coefficients, so the dependence of shape on
        size is kept.
    transform : {"linear", "log"}
        ``"log"``: the POD (and the copula) is that of ``log r`` (of ``log(r / R_m)`` with
        ``normalize``) and a grain is ``r = exp(...)``: radii are positive by construction and
        the modes act multiplicatively (relative detail). ``"linear"`` (the paper): of ``r``.
    energy : float in (0, 1], optional
        Choose ``n_modes`` as the smallest ``k`` whose POD energy (of the working model) reaches
        ``energy``; exclusive with ``n_modes``.
    calibrate : sequence of str, optional
        Radial descriptor names (``descriptor_names("radial")``, e.g. ``("convexity",
        "sphericity")``). Candidates are then also kept with probability ``min(1, p(x) / q(x) /
        c)``, ``x`` their values of these descriptors, ``p`` the density of the reference grains
        given to :meth:`fit` (default: the training grains' radial meshes), ``q`` that of the
        generator's own candidates (a pilot draw at fit time), ``c`` a cap
        (:mod:`grainshape.generate._calibration`). Costs the descriptors of every candidate
        (convexity: a convex hull each) and about ``1 / calibration_.acceptance`` times as many
        candidates. Default: None (the paper's method has no calibration).

    With ``normalize`` or ``transform``, :meth:`fit` fits its own POD, the **working model**
    ``work_model_`` (a :class:`~grainshape.pod.ShapeModel` with the weights of the model), on the
    transformed training radii ``model.reconstruct(model.coefficients_)``; ``model_`` is still
    the reference of the generated grains' ``coefficients`` (projections on its modes).

    Attributes
    ----------
    model_ : ShapeModel
        The shape model given to :meth:`fit`.
    n_modes_ : int
        Number of generated modes (from ``n_modes``, ``energy`` or all of them).
    radius_floor_ : float
        The floor in use.
    training_min_radius_ : float
        Smallest radius of the training grains.
    marginals_ : EmpiricalMarginal or None
        Column-wise marginals of the copula variables (``log R_m`` first with ``normalize``,
        then the ``k`` coefficients; None for ``copula="normal"``).
    dependence_ : copula or MultivariateNormalModel
    work_model_ : ShapeModel
        The model whose coefficients are generated (``model_`` itself for the paper's method).
    calibration_ : DescriptorCalibration or None
        With ``calibrate``: the reference and pilot values, the cap and the expected acceptance.
    """

    def __init__(self, *, copula: str = _d.GENERATOR["copula"],
                 marginal: str = _d.GENERATOR["marginal"],
                 n_modes: int | None = _d.GENERATOR["n_modes"],
                 radius_floor: float | None = _d.GENERATOR["radius_floor"],
                 normalize: str | None = _d.GENERATOR["normalize"],
                 transform: str = _d.GENERATOR["transform"],
                 energy: float | None = _d.GENERATOR["energy"],
                 calibrate=_d.GENERATOR["calibrate"]):
        if copula not in COPULAS:
            raise ParameterError(f"`copula` must be one of {tuple(COPULAS)}, got {copula!r}")
        if marginal not in MARGINAL_KINDS:
            raise ParameterError(f"`marginal` must be one of {MARGINAL_KINDS}, got {marginal!r}")
        if normalize not in NORMALIZE_OPTIONS:
            raise ParameterError(f"`normalize` must be one of {NORMALIZE_OPTIONS}, got {normalize!r}")
        if transform not in TRANSFORMS:
            raise ParameterError(f"`transform` must be one of {TRANSFORMS}, got {transform!r}")
        if energy is not None:
            if n_modes is not None:
                raise ParameterError(f"give `n_modes` or `energy`, not both; got n_modes={n_modes!r} "
                                     f"and energy={energy!r}")
            if (isinstance(energy, bool | np.bool_) or not isinstance(energy, numbers.Real)
                    or not 0.0 < energy <= 1.0):
                raise ParameterError(f"`energy` must be a number in (0, 1], got {energy!r}")
            energy = float(energy)
        n_modes = check_int(n_modes, "n_modes", low=1, none=True)
        calibrate = calibrate_names(calibrate)
        radius_floor = check_float(radius_floor, "radius_floor", low=0.0, none=True)
        self.copula = copula
        self.marginal = marginal
        self.n_modes = None if n_modes is None else int(n_modes)
        self.radius_floor = radius_floor
        self.normalize = normalize
        self.transform = transform
        self.energy = energy
        self.calibrate = calibrate
        self.marginals_ = None
        self.dependence_ = None
        self.calibration_ = None

    def _learn_model(self, model, work_model=None) -> None:
        """Everything :meth:`fit` learns from ``model`` before the dependence model:
        ``model_``, the working model (``work_model`` when it was saved), ``n_modes_``, the floor."""
        missing = [a for a in _MODEL_ATTRS if not hasattr(model, a)]
        if missing:
            raise ParameterError(f"`model` must be a fitted ShapeModel, got {type(model).__name__} "
                                 f"without {missing}")
        coeffs = np.asarray(model.coefficients_, dtype=np.float64)
        if coeffs.ndim != 2:
            raise ParameterError(f"`model.coefficients_` must be a (G, K) array, got shape {coeffs.shape}")
        g, _ = coeffs.shape
        if g < 3:
            raise ParameterError(f"`model` must be fitted on at least 3 grains to model the "
                                 f"distribution of its coefficients, got {g}")
        normalize, transform, energy = self.normalize, self.transform, self.energy
        train = np.asarray(model.reconstruct(coeffs), dtype=np.float64)
        self.training_min_radius_ = float(train.min())
        self.model_ = model
        # The working model: the model itself, or the POD of the transformed training radii.
        self._weights = np.asarray(getattr(model, "weights_", None)
                                   if getattr(model, "weights_", None) is not None
                                   else np.full(train.shape[1], 4.0 * np.pi / train.shape[1]),
                                   dtype=np.float64)
        self._log_size = None
        if normalize is None and transform == "linear":
            self.work_model_ = model
        else:
            if transform == "log" and not np.all(train > 0):
                raise ParameterError(f"`transform`='log' needs positive training radii, got a "
                                     f"smallest radius of {self.training_min_radius_!r}")
            y = train
            if normalize == "mean_radius":
                size = (train @ self._weights) / self._weights.sum()
                if not np.all(size > 0):
                    raise ParameterError("`normalize`='mean_radius' needs positive mean radii, got "
                                         f"{float(size.min())!r}")
                self._log_size = np.log(size)
                y = train / size[:, None]
            if transform == "log":
                y = np.log(y)
            if work_model is None:
                from ..pod import ShapeModel

                work_model = ShapeModel(centered=getattr(model, "centered", True)).fit(
                    y, weights=self._weights)
            self.work_model_ = work_model
        k_all = int(np.asarray(self.work_model_.coefficients_).shape[1])
        n_modes = self.n_modes
        if energy is not None:
            # The POD error of docs/architecture.md: smallest k with error(k) <= 1 - energy.
            if energy == 1.0:
                n_modes = k_all
            elif hasattr(self.work_model_, "n_modes_for_error"):
                n_modes = max(1, int(self.work_model_.n_modes_for_error(1.0 - energy)))
            else:
                lam = np.asarray(self.work_model_.eigenvalues_, dtype=np.float64)
                err = 1.0 - np.cumsum(lam) / lam.sum()
                n_modes = int(np.argmax(err <= 1.0 - energy)) + 1
        elif n_modes is None:
            n_modes = k_all
        else:
            n_modes = check_int(n_modes, "n_modes", low=1, high=k_all, what=" (the model's modes)")
        self.n_modes_ = int(n_modes)
        if self.radius_floor is None:
            self.radius_floor_ = max(DEFAULT_FLOOR_FRACTION * self.training_min_radius_, 0.0)
        else:
            self.radius_floor_ = float(self.radius_floor)

    def __repr__(self) -> str:
        fitted = self.dependence_ is not None
        extra = "".join(f", {k}={v!r}" for k, v in (("normalize", self.normalize),
                                                    ("transform", self.transform),
                                                    ("energy", self.energy),
                                                    ("calibrate", self.calibrate))
                        if v != {"normalize": None, "transform": "linear", "energy": None,
                                 "calibrate": None}[k])
        if not fitted:
            return (f"GrainGenerator(copula={self.copula!r}, marginal={self.marginal!r}, "
                    f"n_modes={self.n_modes}{extra}, not fitted)")
        return (f"GrainGenerator(copula={self.copula!r}, marginal={self.marginal!r}, "
                f"n_modes={self.n_modes_}{extra}, radius_floor={self.radius_floor_:.4g}, fitted)")

    # ------------------------------------------------------------------ fitting
    @property
    def settings(self) -> dict:
        return {"copula": self.copula, "marginal": self.marginal, "n_modes": self.n_modes_,
                "radius_floor": self.radius_floor_, "normalize": self.normalize,
                "transform": self.transform, "energy": self.energy,
                "calibrate": None if self.calibrate is None else list(self.calibrate)}

    @property
    def is_paper_method(self) -> bool:
        """True when the coefficients of ``model`` itself are generated (no normalize/transform)."""
        return self.work_model_ is self.model_

    def _training(self) -> np.ndarray:
        """(G, d) training values of the copula variables (``log R_m`` first if normalized)."""
        c = np.asarray(self.work_model_.coefficients_, dtype=np.float64)[:, :self.n_modes_]
        if self._log_size is not None:
            c = np.column_stack([self._log_size, c])
        return c

    def fit(self, model, reference=None) -> GrainGenerator:
        """Fit the generator on a fitted shape model: the working model (with ``normalize`` /
        ``transform``), then the marginals and the dependence model of its coefficients, then
        the calibration (with ``calibrate``); returns self.

        Parameters
        ----------
        model : ShapeModel
            A fitted shape model (``mean_ (M,)``, ``modes_ (K, M)``, ``coefficients_ (G, K)``
            with ``G >= 3``, ``reconstruct``).
        reference : mapping of str to (G,) arrays, optional
            With ``calibrate``: the training grains' values of the calibrated descriptors, in the
            model's grain order -- e.g. ``dataset.properties`` of a
            :class:`~grainshape.radial.RadialDataset`, the exact descriptors of the scanned
            meshes. Default: measured on the training grains' radial meshes.
        """
        self._learn_model(model)
        c = self._training()
        self.dependence_ = COPULAS[self.copula]().fit(c)
        self.marginals_ = (None if self.copula == "normal"
                           else EmpiricalMarginal(kind=self.marginal).fit(c))
        self.calibration_ = None
        if self.calibrate is not None:
            self.calibration_ = DescriptorCalibration(
                self.calibrate, self._reference_values(reference), self._pilot_values())
        elif reference is not None:
            raise ParameterError("`reference` is for a generator with `calibrate`; this one has "
                                 "none")
        return self

    def _measure(self, radii: np.ndarray, hull: np.ndarray | None = None) -> np.ndarray:
        """(n, d) values of the calibrated descriptors of radial grains ``radii (n, M)``;
        ``hull`` (n,) NaN-filled float64, when given, receives their convex-hull volumes if the
        descriptors need them."""
        from ..geometry import radial_properties

        ds = getattr(self.model_, "directions_", None)
        if ds is None:
            raise ParameterError("`calibrate` needs a model with a direction set (this one was "
                                 "fitted on a bare radii array): the descriptors are measured "
                                 "on radial meshes")
        table = radial_properties(radii, ds, descriptors=self.calibrate,
                                  hull_volume=hull).table()
        return np.column_stack([np.asarray(table[k], dtype=np.float64) for k in self.calibrate])

    def _reference_values(self, reference) -> np.ndarray:
        g = int(np.asarray(self.model_.coefficients_).shape[0])
        if reference is None:
            train = np.asarray(self.model_.reconstruct(self.model_.coefficients_), dtype=np.float64)
            return self._measure(train)
        cols = []
        for k in self.calibrate:
            try:
                v = np.asarray(reference[k], dtype=np.float64).ravel()
            except (KeyError, IndexError, TypeError, ValueError):
                raise ParameterError(f"`reference` has no numeric column {k!r} of the "
                                     "calibrated descriptors") from None
            if len(v) != g:
                raise ParameterError(f"`reference` column {k!r} has {len(v)} values for the "
                                     f"model's {g} training grains")
            cols.append(v)
        return np.column_stack(cols)

    def _pilot_values(self) -> np.ndarray:
        """Descriptors of the pilot draw: ``PILOT`` valid candidates from a fixed seed (the same
        calibration for the same generator), before calibration."""
        rng = np.random.default_rng(PILOT_SEED)
        parts, got, rounds = [], 0, 0
        while got < PILOT and rounds < 4 * PILOT // BATCH:
            _, radii = self._candidates(rng)
            ok = self._valid(radii)
            parts.append(self._measure(radii[ok]))
            got += int(ok.sum())
            rounds += 1
        return np.concatenate(parts)[:PILOT]

    def _check_fitted(self) -> None:
        if self.dependence_ is None:
            raise ParameterError("this GrainGenerator is not fitted yet; call fit(model) first")

    # ------------------------------------------------------------------ sampling
    def _candidates(self, rng: np.random.Generator, out: np.ndarray | None = None
                    ) -> tuple[np.ndarray, np.ndarray]:
        """``(coefficients (BATCH, k), radii (BATCH, M))`` of one batch of candidates.

        ``out`` (``(BATCH, M)`` float64, C-contiguous) receives the radii when given: the stream
        reuses one buffer for every batch instead of allocating (and page-faulting) 8 MB each time.
        """
        if self.marginals_ is None:
            x = self.dependence_.sample(BATCH, rng)
        else:
            x = self.marginals_.ppf(self.dependence_.sample(BATCH, rng))
        if self.is_paper_method:
            return x, _reconstruct(self.model_, x, out)
        if self._log_size is not None:
            log_size, a = x[:, 0], x[:, 1:]
        else:
            log_size, a = None, x
        radii = _reconstruct(self.work_model_, a, out)
        with np.errstate(over="ignore"):
            if self.transform == "log":
                np.exp(radii, out=radii)
            if log_size is not None:
                radii *= np.exp(log_size)[:, None]
        return a, radii

    def _output_coefficients(self, radii: np.ndarray, coeffs: np.ndarray) -> np.ndarray:
        """Coefficients reported with accepted grains: on ``model``'s first k modes."""
        if self.is_paper_method:
            return coeffs
        k = min(self.n_modes_, int(np.asarray(self.model_.coefficients_).shape[1]))
        w = self._weights
        return ((radii - self.model_.mean_) * w) @ np.asarray(self.model_.modes_)[:k].T

    def _valid(self, radii: np.ndarray) -> np.ndarray:
        """(BATCH,) True for the candidates whose radii are all finite, positive and at least
        the floor: from the row minimum and maximum (NaN propagates into both and fails the
        comparisons, an infinite radius makes the maximum infinite)."""
        low = radii.min(axis=1)
        high = radii.max(axis=1)
        with np.errstate(invalid="ignore"):
            return (low > 0) & (low >= self.radius_floor_) & (high < np.inf)

    def _accept(self, radii: np.ndarray, rng: np.random.Generator, need: int | None = None
                ) -> tuple[np.ndarray, np.ndarray | None, int]:
        """``(kept, hull, examined)``: (BATCH,) True for the candidates kept -- valid
        (:meth:`_valid`) and, with a calibration, kept by it (one uniform of ``rng`` per
        candidate, drawn for every batch) -- the (BATCH,) convex-hull volumes the calibration
        measured (NaN for the invalid and the unmeasured candidates; None when it measures
        none), and how many leading candidates were decided.

        With ``need``, the valid candidates are measured in order, in parts, until ``need`` of
        them are kept (the rest of the batch is not measured and not kept: the stream takes no
        more than ``need`` from it). Each part starts at a multiple of
        :func:`~grainshape.geometry._descriptors.radial_chunk` among the valid candidates, so
        every candidate is measured, and decided, exactly as a measurement of the whole batch
        would (the uniforms are drawn for the whole batch first, as always).
        """
        ok = self._valid(radii)
        if self.calibration_ is None:
            return ok, None, len(radii)
        u = rng.random(len(radii))
        idx = np.flatnonzero(ok)
        hull = np.full(len(radii), np.nan)
        kept = np.zeros(len(radii), dtype=bool)
        step = self._measure_step()
        rate = max(float(self.calibration_.acceptance), 0.01)
        done = got = 0
        while done < len(idx) and (need is None or got < need):
            stop = len(idx)
            if need is not None:        # enough for the grains still needed, with a margin
                want = int(1.25 * (need - got) / rate) + 16
                stop = min(stop, done + -(-want // step) * step)
            part_idx = idx[done:stop]
            part = np.full(len(part_idx), np.nan)
            keep = u[part_idx] < self.calibration_.probability(
                self._measure(radii[part_idx], part))
            kept[part_idx] = keep
            hull[part_idx] = part
            got += int(keep.sum())
            done = stop
        examined = len(radii) if done == len(idx) else int(idx[done - 1]) + 1
        return kept, (hull if self._needs_hull else None), examined

    def _measure_step(self) -> int:
        from ..geometry._descriptors import radial_chunk

        ds = self.model_.directions_
        return radial_chunk(len(ds.faces), len(ds.directions))

    @property
    def _needs_hull(self) -> bool:
        from ..geometry._registry import needs_of

        return self.calibrate is not None and "hull" in needs_of(self.calibrate)

    def _unit(self) -> str:
        return str(getattr(self.model_, "unit_", "") or "")

    def sample(self, n: int, rng=None, *, max_rounds: int | None = None) -> GeneratedGrains:
        """Draw ``n`` valid grains: the first ``n`` grains of the seeded stream of ``rng``.

        Parameters
        ----------
        n : int
            Number of grains, positive.
        rng : int, numpy.random.SeedSequence, numpy.random.Generator or None
            Seed of the stream (same seed, same grains; see :func:`stream_blocks`). A Generator
            is advanced (4 draws) to make the root seed.
        max_rounds : int, optional
            Give up (:class:`GrainshapeError`) after this many batches of ``BATCH`` candidates
            in one block. Default: no cap besides the rejection-rate limit (99 %).

        Returns
        -------
        GeneratedGrains
            ``radii (n, M)``, ``coefficients (n, k)``, rejection rate, seed information.
            ``sample(n, s)`` is ``grainshape generate --count n --seed s`` of the same
            generator (the same options and model), grain for grain.
        """
        self._check_fitted()
        n = check_int(n, "n", low=1)
        max_rounds = self._check_rounds(max_rounds)
        root, blocks = stream_blocks(n, rng)
        out: list[np.ndarray] = []
        hulls: list[np.ndarray | None] = []
        scratch: list[np.ndarray] = []
        drawn = 0
        for block in blocks:
            def into(size, m, k, a=block.start):   # each block writes into the result directly
                if not out:
                    out.extend((np.empty((n, m)), np.empty((n, k))))
                return out[0][a:a + size], out[1][a:a + size]

            _, _, hull, d = next(_stream.draw(self, block.size, block.rng(), block.size,
                                              max_rounds, into, scratch))
            drawn += d
            hulls.append(hull)
        hull = None if hulls[0] is None else np.concatenate(hulls)
        return self._grains(out[0], out[1], drawn, n, root, first=0, hull_volume=hull)

    def sample_block(self, block, *, max_rounds: int | None = None) -> GeneratedGrains:
        """Grains ``block.start .. block.stop - 1`` of the stream: one block of
        :func:`stream_blocks` (a :class:`grainshape.parallel.Chunk`), drawn on its own seed.

        This is how the stream is computed in parallel (``grainshape generate --jobs``): any
        process draws the same grains for the same block. ``n_drawn`` counts this block only.
        """
        self._check_fitted()
        max_rounds = self._check_rounds(max_rounds)
        r, c, h, d = next(_stream.draw(self, block.size, block.rng(), block.size, max_rounds))
        return self._grains(r, c, d, len(r), block.seed, first=block.start, hull_volume=h)

    def sample_iter(self, n: int, rng=None, *, chunk: int = 10000,
                    max_rounds: int | None = None) -> Iterator[GeneratedGrains]:
        """Stream the ``n`` grains of ``sample(n, rng)`` in pieces of ``chunk`` (the last may be
        shorter).

        The concatenation of the pieces is identical to ``sample(n, rng)``; memory is bounded by
        one piece plus one block of the stream. Each piece's ``rejection_rate`` and ``n_drawn``
        are cumulative up to its last grain, and its ``first_index`` numbers it in the stream.
        """
        self._check_fitted()
        n = check_int(n, "n", low=1)
        chunk = check_int(chunk, "chunk", low=1)
        max_rounds = self._check_rounds(max_rounds)
        root, blocks = stream_blocks(n, rng)
        # Arguments are checked now; the grains are drawn as the iterator is consumed.
        return _stream.pieces(self, blocks, root, chunk, max_rounds)

    def _check_rounds(self, max_rounds):
        return None if max_rounds is None else check_int(max_rounds, "max_rounds", low=1)

    def _grains(self, radii, coeffs, drawn: int, accepted: int, seq: np.random.SeedSequence, *,
                first: int, hull_volume: np.ndarray | None = None) -> GeneratedGrains:
        """GeneratedGrains of a draw: ``accepted`` of ``drawn`` candidates kept so far."""
        entropy = seq.entropy
        return GeneratedGrains(
            radii=radii, coefficients=coeffs, rejection_rate=1.0 - accepted / drawn,
            n_drawn=drawn, seed=int(entropy) if isinstance(entropy, numbers.Integral) and
            not seq.spawn_key else None,
            seed_sequence={"entropy": entropy, "spawn_key": [int(k) for k in seq.spawn_key]},
            radius_floor=self.radius_floor_, first_index=first, unit=self._unit(),
            settings=self.settings, hull_volume=hull_volume)

    # ------------------------------------------------------------------ meshes
    def meshes(self, generated: GeneratedGrains, *,
               progress: Callable[[Iterable], Iterable] | None = None) -> list:
        """Triangle meshes of generated grains (:func:`grainshape.radial.radial_mesh`).

        Names are ``grain_00000``... numbered from ``generated.first_index``; unit is the model's.

        Returns
        -------
        list of TriangleMesh
        """
        from ..radial import radial_mesh

        if not isinstance(generated, GeneratedGrains):
            raise ParameterError(f"`generated` must be GeneratedGrains, got {type(generated).__name__}")
        ds = getattr(self.model_, "directions_", None)
        if ds is None:
            raise ParameterError("the model has no direction set (it was fitted on a bare radii "
                                 "array), so generated grains cannot be meshed")
        if generated.radii.shape[1] != len(ds.directions):
            raise ParameterError(f"`generated` has {generated.radii.shape[1]} directions, the "
                                 f"model {len(ds.directions)}")
        items: Iterable = range(len(generated))
        if progress is not None:
            items = progress(items)
        names = generated.names
        unit = self._unit()
        out = []
        for i in items:
            mesh = radial_mesh(generated.radii[i], ds, name=names[i], unit=unit)
            out.append(mesh.with_(source="generated"))
        return out

    # ------------------------------------------------------------------ persistence
    def save(self, path: str | os.PathLike) -> Path:
        """Write the fitted generator, with its shape model embedded, to one ``.npz`` archive
        (:func:`grainshape.generate._persist.save_generator`: ``kind="grain-generator"``,
        format version 2, 3 with a calibration; written atomically; self-contained)."""
        return _persist.save_generator(self, path)

    @classmethod
    def load(cls, path: str | os.PathLike, model=None) -> GrainGenerator:
        """Read a generator written by :meth:`save` (format versions 1 to 3;
        :func:`grainshape.generate._persist.load_generator`). ``model``: use this model instead
        of the embedded one (checked by a fingerprint). Raises ModelFileError for a missing,
        corrupt, foreign or newer file, or a ``model`` that is not the one of the file."""
        return _persist.load_generator(cls, path, model)


def open_generator(path: str | os.PathLike, reference=None, **options) -> GrainGenerator:
    """A fitted generator from a grain-generator file, or from a shape-model file.

    The file's kind is read from its header (:func:`grainshape._files.archive_kind`): a generator
    file is loaded as saved (``options`` must then be empty); a shape model file gives
    ``GrainGenerator(**options).fit(model, reference=reference)`` (``reference``: the training
    grains' descriptors for ``calibrate``).

    Raises
    ------
    ModelFileError
        The file is neither (the message says what it is).
    ParameterError
        Options given with a generator file, or invalid options.
    """
    from .._files import archive_kind
    from ..pod import ShapeModel
    from ..pod._model import _KIND as MODEL_KIND

    kind = archive_kind(path, what="grain generator or shape model")
    if kind == _persist.KIND:
        if options:
            raise ParameterError(f"{os.fspath(path)} is a saved generator: its settings are fixed, "
                                 f"got options {sorted(options)}")
        return GrainGenerator.load(path)
    if kind == MODEL_KIND:
        return GrainGenerator(**options).fit(ShapeModel.load(path), reference=reference)
    raise ModelFileError(path, f"is a grainshape {kind!r} file, expected a {_persist.KIND!r} or "
                               f"{MODEL_KIND!r} file")
