"""The generator of virtual grains: marginals + dependence model of the POD coefficients.

A fitted :class:`GrainGenerator` draws coefficient vectors ``a`` (n, k) -- uniforms from the copula
turned into coefficients by the empirical marginals of the training coefficients, or directly from
a multivariate normal -- and maps them to radial functions ``r = mean + a @ modes[:k]`` with
:meth:`ShapeModel.reconstruct`.

**The class's default is the paper's method** (``grainshape generate --preset paper``): Gaussian
copula, exact empirical marginals, all modes of the POD of the radii. The command line's default
is ``CALIBRATED_OPTIONS`` of :mod:`grainshape.generate` (``--preset calibrated``: size/shape
separation, log radii, all modes, calibrated on the scans' convexity and sphericity), the
generator that validated best against held-out original stones (docs/generator.md, "The
default"). On the 132 embedded stones the paper's method matches surface, volume, mean radius,
elongation and flatness, but not sphericity and convexity: the generated grains are rougher
(convexity median 0.887 against 0.915), because independent-looking draws of the many high-order
coefficients add incoherent small-scale relief (see docs/generator.md for the measurements).
Options:

* ``normalize="mean_radius"`` -- size/shape separation: the POD of ``r / R_m`` and ``log R_m`` as
  one more copula variable, so the dependence of shape on size is modelled (and every generated
  grain's mean radius is one of the drawn sizes);
* ``transform="log"`` -- the POD of ``log r`` (``log(r / R_m)`` with ``normalize``): radii are
  positive by construction, detail is relative to the local radius;
* ``energy=e`` -- generate only the modes holding a share ``e`` of the POD energy (``n_modes``
  chosen by the error definition of docs/architecture.md);
* ``calibrate=("convexity", "sphericity")`` -- descriptor calibration: candidates are kept with a
  probability that brings the named descriptors to the training grains' distribution (best the
  exact descriptors of the scans, ``fit(model, reference=dataset.properties)``), a density-ratio
  rejection (:mod:`grainshape.generate._calibration`) that corrects the roughness bias of the
  copula's incoherent relief where it shows.

The recommended setting for DEM use, ``RECOMMENDED_OPTIONS`` of :mod:`grainshape.generate`
(size/shape separation, log radii, an energy threshold), matches all seven descriptors of the
stones' radial meshes, not of the original scans (against those it is the worst measured route;
``--preset auto`` chooses by held-out validation against the originals); docs/generator.md gives
the tables, the trade-offs and how to check it on other grains.

**Rejection.** Nothing in the statistical model forbids combinations of coefficients that give a
negative radius (the surface would pass through the centre: not a grain). Every generated grain
whose radii are not all finite and at least ``radius_floor`` is rejected and redrawn. The default
floor is ``DEFAULT_FLOOR_FRACTION = 5 %`` of the smallest radius of the training grains (all of
their directions): real grains never come that close to their centroid (on the 132 embedded
stones the smallest radius of a grain is 0.30 to 0.53 (median) of its mean radius, and the floor
is 0.057 cm for mean radii near 4.8 cm), so the floor removes only non-physical, nearly pinched
or inverted shapes and does not truncate the distribution of plausible grains (about 0.1 % of
the candidates are rejected on the stones with the default generator).
The rejection rate is reported with every sample; above ``MAX_REJECTION = 99 %`` sampling stops
with a :class:`~grainshape.errors.GrainshapeError`.

**One seeded stream.** The grains of a seed are one stream, the same for the library, the command
line and the report: the stream is cut into fixed blocks of ``STREAM_BLOCK = 1000`` grains, and
block ``i`` (grains ``1000 i ...``) is drawn from ``numpy.random.default_rng(child_i)`` with
``child_i = SeedSequence(seed).spawn(...)[i]`` (:func:`stream_blocks`,
:func:`grainshape.parallel.plan_chunks`). Within a block, candidates are drawn in batches of
``BATCH = 1024`` and the accepted ones kept in drawing order. So ``sample(n, seed)`` is the first
``n`` grains of the stream and a prefix of ``sample(n2, seed)`` for ``n2 > n``;
``sample_iter(n, seed, chunk=c)`` yields the same grains cut into pieces of ``c``, whatever ``c``;
``sample_block(block)`` draws one block anywhere (``grainshape generate --jobs N`` runs the blocks
on N processes), so ``sample(n, s)`` of the generator that ``grainshape generate`` fits (the
one it saves as generator.npz) equals ``grainshape generate --count n --seed s`` for any
``--jobs``: for ``GrainGenerator().fit(model)`` that is ``--preset paper`` on the analysis
folder of ``model``; the command's default preset is ``calibrated`` (README, "Library").
Memory stays bounded by one piece plus one block.
"""

from __future__ import annotations

import hashlib
import numbers
import os
import tempfile
from collections.abc import Callable, Iterable, Iterator
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from .. import _defaults as _d
from .._defaults import CALIBRATED_OPTIONS, RECOMMENDED_OPTIONS
from .._files import load_archive, save_archive
from .._params import check_float, check_int
from .._version import __version__
from ..errors import GrainshapeError, ModelFileError, ParameterError
from ._calibration import PILOT, PILOT_SEED, DescriptorCalibration
from ._copulas import COPULAS
from ._marginals import MARGINAL_KINDS, EmpiricalMarginal

__all__ = ["GrainGenerator", "GeneratedGrains", "open_generator", "stream_blocks",
           "CALIBRATED_OPTIONS", "RECOMMENDED_OPTIONS",
           "DEFAULT_FLOOR_FRACTION", "NORMALIZE_OPTIONS", "TRANSFORMS", "STREAM_BLOCK"]

DEFAULT_FLOOR_FRACTION = 0.05
MAX_REJECTION = 0.99
BATCH = 1024
#: Grains per block of the seeded stream (part of the reproducibility contract: changing it
#: changes which random numbers a grain gets).
STREAM_BLOCK = 1000
_KIND = "grain-generator"
# 2: normalize / transform / energy and the working model; 3: calibrate (reads 1 and 2)
_FORMAT_VERSION = 3
NORMALIZE_OPTIONS = (None, "mean_radius")
TRANSFORMS = ("linear", "log")
_MODEL_ATTRS = ("mean_", "modes_", "coefficients_", "eigenvalues_", "reconstruct")


def stream_blocks(n: int, rng=None):
    """The blocks of the seeded stream holding its first ``n`` grains: ``(root, chunks)``.

    ``root`` is the stream's :class:`numpy.random.SeedSequence` (``SeedSequence(rng)`` for an
    integer; a SeedSequence as given; a Generator is advanced by 4 draws to make it; None: fresh
    entropy) and ``chunks`` the :class:`grainshape.parallel.Chunk` s of ``STREAM_BLOCK`` grains
    (the last may be shorter), chunk ``i`` seeded by ``root.spawn(...)[i]``.
    """
    from ..parallel import _root_seed, plan_chunks

    try:
        root = _root_seed(rng)
    except ParameterError:
        raise ParameterError("`rng` must be a non-negative integer, a numpy SeedSequence or "
                             f"Generator, or None, got {rng!r}") from None
    return root, plan_chunks(n, seed=root, chunk_size=STREAM_BLOCK)


def _model_fingerprint(model) -> str:
    h = hashlib.sha256()
    for name in ("mean_", "modes_", "coefficients_"):
        a = np.ascontiguousarray(getattr(model, name), dtype=np.float64)
        h.update(name.encode())
        h.update(str(a.shape).encode())
        h.update(a.tobytes())
    return h.hexdigest()


@dataclass(frozen=True, eq=False)
class GeneratedGrains:
    """A set (or a streamed chunk) of generated grains.

    Attributes
    ----------
    radii : (n, M) float64 array
        Radial distances along the model's directions (read-only).
    coefficients : (n, k) float64 array
        Their POD coefficients on the first ``k`` modes of the generator's ``model``: the drawn
        coefficients for the paper's method; for a ``normalize`` / ``transform`` generator the
        projections of the generated radii (``model.project``), which need not lie in the span
        of ``k`` modes of ``model``.
    rejection_rate : float
        Share of drawn candidates rejected (radius under the floor or not finite), counted up to
        the last grain of this set.
    n_drawn : int
        Candidates drawn up to the last grain of this set (accepted + rejected).
    seed : int or None
        The integer seed of the stream (``sample(n, seed)`` reproduces the set); None when the
        stream was seeded otherwise (see ``seed_sequence``).
    seed_sequence : dict
        ``entropy`` and ``spawn_key`` of the root :class:`numpy.random.SeedSequence` of the stream
        (of the block, for :meth:`GrainGenerator.sample_block`): ``sample(n,
        SeedSequence(entropy, spawn_key=spawn_key))`` reproduces the set in all cases.
    radius_floor : float
        The rejection threshold used.
    first_index : int
        Index of the first grain in the whole stream (0 for :meth:`GrainGenerator.sample`).
    unit : str
        Length unit of the radii.
    settings : dict
        Generator settings (copula, marginal, n_modes, radius_floor, normalize, transform,
        energy).
    """

    radii: np.ndarray
    coefficients: np.ndarray
    rejection_rate: float
    n_drawn: int
    seed: int | None
    seed_sequence: dict = field(repr=False)
    radius_floor: float
    first_index: int = 0
    unit: str = ""
    settings: dict = field(default_factory=dict)

    def __post_init__(self):
        for name in ("radii", "coefficients"):
            a = np.ascontiguousarray(getattr(self, name), dtype=np.float64)
            a.setflags(write=False)
            object.__setattr__(self, name, a)

    def __len__(self) -> int:
        return len(self.radii)

    @property
    def names(self) -> list[str]:
        """``grain_00000``, ``grain_00001``... (numbered from :attr:`first_index`)."""
        return [f"grain_{self.first_index + i:05d}" for i in range(len(self.radii))]

    def to_dict(self) -> dict:
        """Summary for JSON (no arrays)."""
        return {"n": len(self), "n_modes": int(self.coefficients.shape[1]),
                "n_directions": int(self.radii.shape[1]), "rejection_rate": self.rejection_rate,
                "n_drawn": self.n_drawn, "seed": self.seed, "radius_floor": self.radius_floor,
                "first_index": self.first_index, "unit": self.unit, "settings": dict(self.settings)}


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

    def _measure(self, radii: np.ndarray) -> np.ndarray:
        """(n, d) values of the calibrated descriptors of radial grains ``radii (n, M)``."""
        from ..geometry import radial_properties

        ds = getattr(self.model_, "directions_", None)
        if ds is None:
            raise ParameterError("`calibrate` needs a model with a direction set (this one was "
                                 "fitted on a bare radii array): the descriptors are measured "
                                 "on radial meshes")
        table = radial_properties(radii, ds, descriptors=self.calibrate).table()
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

    def _accept(self, radii: np.ndarray, rng: np.random.Generator) -> np.ndarray:
        """(BATCH,) True for the candidates kept: valid (:meth:`_valid`) and, with a calibration,
        kept by it (one uniform of ``rng`` per candidate, drawn for every batch)."""
        ok = self._valid(radii)
        if self.calibration_ is None:
            return ok
        u = rng.random(len(radii))
        idx = np.flatnonzero(ok)
        if len(idx):
            ok[idx] = u[idx] < self.calibration_.probability(self._measure(radii[idx]))
        return ok

    def _stream(self, n: int, rng: np.random.Generator, chunk, max_rounds: int | None,
                alloc=None, scratch: list | None = None
                ) -> Iterator[tuple[np.ndarray, np.ndarray, int]]:
        """Yield ``(radii, coefficients, n_drawn_so_far)`` pieces of accepted grains, ``n`` in all,
        drawn continuously from ``rng``: pieces of ``chunk`` grains, or of ``chunk(emitted)``
        grains when ``chunk`` is a callable of the number already yielded. ``alloc(size, m, k)``,
        when given, returns the ``(size, m)`` and ``(size, k)`` arrays a piece is written into;
        ``scratch`` (a list) keeps the candidate buffer from one block's stream to the next."""
        accepted = 0
        drawn = 0
        rounds = 0
        valid_in_batches = 0  # every valid candidate of the drawn batches (rate estimate)
        m = None
        candidates = scratch[0] if scratch else None   # one (BATCH, M) buffer for every batch
        out_r = out_c = None        # the chunk being filled, written in place
        buffered = 0
        while accepted < n:
            if max_rounds is not None and rounds >= max_rounds:
                raise GrainshapeError(
                    f"sampling stopped after `max_rounds`={max_rounds} batches of {BATCH} candidates: "
                    f"{accepted} of {n} grains accepted (rejection rate "
                    f"{1 - accepted / max(drawn, 1):.1%}); raise max_rounds"
                )
            coeffs, radii = self._candidates(rng, candidates)
            if candidates is None and radii.flags.c_contiguous and radii.dtype == np.float64 \
                    and radii.shape[0] == BATCH:
                candidates = radii
                if scratch is not None:
                    scratch.append(radii)
            rounds += 1
            idx = np.flatnonzero(self._accept(radii, rng))
            valid_in_batches += len(idx)
            before = drawn
            need = n - accepted
            if len(idx) >= need:
                idx = idx[:need]
                drawn += int(idx[-1]) + 1
            else:
                drawn += BATCH
            accepted += len(idx)
            rate = 1.0 - valid_in_batches / (rounds * BATCH)
            if rate > MAX_REJECTION:
                raise GrainshapeError(
                    f"{rate:.2%} of {rounds * BATCH} generated candidates were rejected "
                    f"(a radius below radius_floor={self.radius_floor_:.4g} {self._unit()} or not "
                    "finite" + ("" if self.calibration_ is None else ", or by the calibration on "
                                f"{list(self.calibrate)}") + f"): the {self.copula}/{self.marginal} "
                    f"model with {self.n_modes_} modes does not produce valid grains; lower "
                    "radius_floor, use fewer modes or another marginal"
                )
            # Emit full chunks in stream order, cutting the accepted candidates of this batch.
            if self.is_paper_method:
                r_ok, c_ok = radii, coeffs[idx]           # rows idx of radii, taken below
                rows = idx
            else:   # output coefficients from all accepted rows at once, as they always were
                r_ok = radii[idx]
                c_ok = self._output_coefficients(r_ok, coeffs[idx])
                rows = np.arange(len(idx))
            m = radii.shape[1]
            start = 0
            while start < len(idx):
                if out_r is None:
                    emitted = accepted - len(idx) + start
                    size = min(chunk(emitted) if callable(chunk) else chunk, n - emitted)
                    if alloc is None:
                        out_r = np.empty((size, m))
                        out_c = np.empty((size, c_ok.shape[1]))
                    else:
                        out_r, out_c = alloc(size, m, c_ok.shape[1])
                take = min(len(out_r) - buffered, len(idx) - start)
                np.take(r_ok, rows[start:start + take], axis=0,
                        out=out_r[buffered:buffered + take])
                out_c[buffered:buffered + take] = c_ok[start:start + take]
                buffered += take
                start += take
                if buffered == len(out_r):
                    # n_drawn counted up to the last grain of this chunk.
                    yield out_r, out_c, before + int(idx[start - 1]) + 1
                    out_r = out_c = None
                    buffered = 0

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
        scratch: list[np.ndarray] = []
        drawn = 0
        for block in blocks:
            def into(size, m, k, a=block.start):   # each block writes into the result directly
                if not out:
                    out.extend((np.empty((n, m)), np.empty((n, k))))
                return out[0][a:a + size], out[1][a:a + size]

            drawn += next(self._stream(block.size, block.rng(), block.size, max_rounds,
                                       into, scratch))[2]
        return self._grains(out[0], out[1], drawn, n, root, first=0)

    def sample_block(self, block, *, max_rounds: int | None = None) -> GeneratedGrains:
        """Grains ``block.start .. block.stop - 1`` of the stream: one block of
        :func:`stream_blocks` (a :class:`grainshape.parallel.Chunk`), drawn on its own seed.

        This is how the stream is computed in parallel (``grainshape generate --jobs``): any
        process draws the same grains for the same block. ``n_drawn`` counts this block only.
        """
        self._check_fitted()
        max_rounds = self._check_rounds(max_rounds)
        r, c, d = next(self._stream(block.size, block.rng(), block.size, max_rounds))
        return self._grains(r, c, d, len(r), block.seed, first=block.start)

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
        return self._pieces(blocks, root, chunk, max_rounds)

    def _pieces(self, blocks, root, chunk: int, max_rounds) -> Iterator[GeneratedGrains]:
        parts: list[tuple[np.ndarray, np.ndarray]] = []
        held = 0                    # grains in ``parts``
        first = 0                   # stream index of the first of them
        drawn = 0                   # candidates drawn up to the last grain held
        scratch: list[np.ndarray] = []
        for block in blocks:
            before = drawn          # candidates of the blocks before this one

            def piece(pos, start=block.start):
                return chunk - (start + pos) % chunk    # up to the next cut of the output

            for r, c, d in self._stream(block.size, block.rng(), piece, max_rounds,
                                        scratch=scratch):
                parts.append((r, c))
                held += len(r)
                drawn = before + d
                if held == chunk:
                    yield self._joined(parts, drawn, root, first)
                    first += held
                    parts, held = [], 0
        if held:
            yield self._joined(parts, drawn, root, first)

    def _joined(self, parts, drawn: int, root, first: int) -> GeneratedGrains:
        if len(parts) == 1:
            radii, coeffs = parts[0]
        else:
            radii = np.concatenate([p[0] for p in parts])
            coeffs = np.concatenate([p[1] for p in parts])
        return self._grains(radii, coeffs, drawn, first + len(radii), root, first=first)

    def _check_rounds(self, max_rounds):
        return None if max_rounds is None else check_int(max_rounds, "max_rounds", low=1)

    def _grains(self, radii, coeffs, drawn: int, accepted: int, seq: np.random.SeedSequence, *,
                first: int) -> GeneratedGrains:
        """GeneratedGrains of a draw: ``accepted`` of ``drawn`` candidates kept so far."""
        entropy = seq.entropy
        return GeneratedGrains(
            radii=radii, coefficients=coeffs, rejection_rate=1.0 - accepted / drawn,
            n_drawn=drawn, seed=int(entropy) if isinstance(entropy, numbers.Integral) and
            not seq.spawn_key else None,
            seed_sequence={"entropy": entropy, "spawn_key": [int(k) for k in seq.spawn_key]},
            radius_floor=self.radius_floor_, first_index=first, unit=self._unit(),
            settings=self.settings)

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
    @staticmethod
    def _model_bytes(model) -> np.ndarray:
        with tempfile.TemporaryDirectory(prefix="grainshape-gen-") as tmp:
            model_path = Path(tmp) / "model.npz"
            model.save(model_path)
            return np.frombuffer(model_path.read_bytes(), dtype=np.uint8)

    @staticmethod
    def _read_model_bytes(path, data, what: str):
        from ..pod import ShapeModel

        with tempfile.TemporaryDirectory(prefix="grainshape-gen-") as tmp:
            model_path = Path(tmp) / "model.npz"
            model_path.write_bytes(np.asarray(data, dtype=np.uint8).tobytes())
            try:
                return ShapeModel.load(model_path)
            except ModelFileError as exc:
                raise ModelFileError(path, f"{what}: {exc.problem}") from None

    def save(self, path: str | os.PathLike) -> Path:
        """Write the fitted generator, with its shape model embedded, to one ``.npz`` archive.

        ``kind="grain-generator"``, ``format_version=2`` (3 with a calibration, whose reference
        and pilot values it holds); written atomically. The model is stored as
        the bytes of its own archive (``ShapeModel.save``), so the file is self-contained; so is
        the working model of a ``normalize`` / ``transform`` generator (``work_model_file``), so a
        loaded generator draws exactly the same grains on any machine. Version 1 files (no
        ``normalize`` / ``transform`` / ``energy``: the paper's method) are still read.
        """
        self._check_fitted()
        if not hasattr(self.model_, "save"):
            raise ParameterError(f"the model ({type(self.model_).__name__}) cannot be saved")
        arrays = {"model_file": self._model_bytes(self.model_)}
        if not self.is_paper_method:
            arrays["work_model_file"] = self._model_bytes(self.work_model_)
        arrays.update({f"dep_{k}": np.asarray(v) for k, v in self.dependence_.to_arrays().items()})
        if self.calibration_ is not None:
            arrays.update({f"cal_{k}": v for k, v in self.calibration_.to_arrays().items()})
        meta = {"copula": self.copula, "marginal": self.marginal, "n_modes": self.n_modes_,
                "radius_floor": self.radius_floor, "radius_floor_used": self.radius_floor_,
                "normalize": self.normalize, "transform": self.transform, "energy": self.energy,
                "calibrate": None if self.calibrate is None else list(self.calibrate),
                "calibration_cap_quantile": (None if self.calibration_ is None
                                             else self.calibration_.cap_quantile),
                "model_fingerprint": _model_fingerprint(self.model_),
                "grainshape_version": __version__}
        # version 3 only when it is needed, so files without calibration stay readable by the
        # grainshape versions that read version 2
        version = _FORMAT_VERSION if self.calibration_ is not None else 2
        return save_archive(path, kind=_KIND, format_version=version, arrays=arrays,
                            meta=meta)

    @classmethod
    def load(cls, path: str | os.PathLike, model=None) -> GrainGenerator:
        """Read a generator written by :meth:`save` (format versions 1 and 2).

        Parameters
        ----------
        path : path-like
        model : ShapeModel, optional
            Use this model instead of the embedded one; it must be the model the generator was
            fitted on (checked by a fingerprint of its arrays).

        Raises
        ------
        ModelFileError
            Missing, truncated, corrupt or foreign file, newer format, missing arrays, an embedded
            model that cannot be read, or a ``model`` that is not the one of the file.
        """
        arrays, meta, version = load_archive(path, kind=_KIND, max_version=_FORMAT_VERSION,
                                             finite=True)
        try:
            copula = str(meta["copula"])
            marginal = str(meta["marginal"])
            n_modes = int(meta["n_modes"])
            floor = meta["radius_floor"]
            fingerprint = str(meta["model_fingerprint"])
            dep_arrays = {k[4:]: v for k, v in arrays.items() if k.startswith("dep_")}
            model_bytes = arrays["model_file"]
            # Version 1 files knew only the paper's method.
            normalize = meta.get("normalize") if version >= 2 else None
            transform = str(meta.get("transform", "linear")) if version >= 2 else "linear"
            calibrate = meta.get("calibrate") if version >= 3 else None
            cal_arrays = {k[4:]: v for k, v in arrays.items() if k.startswith("cal_")}
            if calibrate is not None:
                calibrate = calibrate_names(calibrate)
                cap_quantile = float(meta["calibration_cap_quantile"])
        except (KeyError, TypeError, ValueError, ParameterError) as exc:
            raise ModelFileError(path, f"grain generator file lacks or has invalid entries ({exc})"
                                 ) from None
        if copula not in COPULAS or marginal not in MARGINAL_KINDS:
            raise ModelFileError(path, f"grain generator file names an unknown copula {copula!r} "
                                       f"or marginal {marginal!r}")
        if normalize not in NORMALIZE_OPTIONS or transform not in TRANSFORMS:
            raise ModelFileError(path, f"grain generator file names an unknown normalize "
                                       f"{normalize!r} or transform {transform!r}")
        work = None
        if normalize is not None or transform != "linear":
            if "work_model_file" not in arrays:
                raise ModelFileError(path, "grain generator file lacks its working model "
                                           "(work_model_file)")
            work = cls._read_model_bytes(path, arrays["work_model_file"], "embedded working model")
        if model is None:
            model = cls._read_model_bytes(path, model_bytes, "embedded shape model")
        if _model_fingerprint(model) != fingerprint:
            raise ModelFileError(path, "was fitted on a different shape model than the one given")
        try:
            gen = cls(copula=copula, marginal=marginal, n_modes=n_modes,
                      radius_floor=None if floor is None else float(floor),
                      normalize=normalize, transform=transform, calibrate=calibrate)
            gen._learn_model(model, work_model=work)
            # energy only chose n_modes at fit time; it is kept as a record.
            energy = meta.get("energy") if version >= 2 else None
            gen.energy = None if energy is None else float(energy)
            dep = COPULAS[copula].from_arrays(dep_arrays)
        except (KeyError, TypeError, ValueError, np.linalg.LinAlgError, ParameterError) as exc:
            raise ModelFileError(path, f"grain generator file has invalid contents ({exc})") from None
        dim = n_modes + (normalize is not None)
        if dep.dim_ != dim:
            raise ModelFileError(path, f"grain generator file has a {copula} model of dimension "
                                       f"{dep.dim_} for {n_modes} modes"
                                       + (" and the size" if normalize is not None else ""))
        gen.dependence_ = dep
        gen.marginals_ = (None if copula == "normal"
                          else EmpiricalMarginal(kind=marginal).fit(gen._training()))
        if calibrate is not None:
            try:
                gen.calibration_ = DescriptorCalibration.from_arrays(calibrate, cal_arrays,
                                                                     cap_quantile)
            except (KeyError, ParameterError) as exc:
                raise ModelFileError(path, f"grain generator file has an invalid calibration "
                                           f"({exc})") from None
        return gen


def calibrate_names(calibrate) -> tuple[str, ...] | None:
    """The ``calibrate`` option (one name or a sequence of them) as a tuple of distinct radial
    descriptor names, or None; the one reading of it (generator, validation study, selection)."""
    if calibrate is None:
        return None
    from ..geometry import descriptor_names

    names = (calibrate,) if isinstance(calibrate, str) else calibrate
    try:
        names = tuple(str(n) for n in names)
    except TypeError:
        raise ParameterError(f"`calibrate` must be descriptor names, got {calibrate!r}") from None
    allowed = descriptor_names("radial")
    bad = [n for n in names if n not in allowed]
    if not names or bad or len(set(names)) != len(names):
        raise ParameterError(f"`calibrate` must name distinct radial descriptors of "
                             f"{allowed}, got {list(names)}")
    return names


def _reconstruct(model, a: np.ndarray, out: np.ndarray | None) -> np.ndarray:
    """``model.reconstruct(a)`` for coefficients ``a (b, k)``, into ``out (b, M)`` when given.

    For a :class:`~grainshape.pod.ShapeModel` (whose ``reconstruct`` is not overridden) the same
    product ``a @ modes_[:k]`` and the same sum with ``mean_``, bit for bit, without the copies
    and checks of the public method (the coefficients come from the fitted dependence model).
    """
    from ..pod import ShapeModel

    if type(model).reconstruct is not ShapeModel.reconstruct:
        return np.asarray(model.reconstruct(a), dtype=np.float64)
    a = np.ascontiguousarray(a, dtype=np.float64)
    modes = model.modes_[:a.shape[1]]
    if out is None or out.shape != (a.shape[0], modes.shape[1]):
        out = np.empty((a.shape[0], modes.shape[1]))
    np.matmul(a, modes, out=out)
    out += model.mean_
    return out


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
    if kind == _KIND:
        if options:
            raise ParameterError(f"{os.fspath(path)} is a saved generator: its settings are fixed, "
                                 f"got options {sorted(options)}")
        return GrainGenerator.load(path)
    if kind == MODEL_KIND:
        return GrainGenerator(**options).fit(ShapeModel.load(path), reference=reference)
    raise ModelFileError(path, f"is a grainshape {kind!r} file, expected a {_KIND!r} or "
                               f"{MODEL_KIND!r} file")
