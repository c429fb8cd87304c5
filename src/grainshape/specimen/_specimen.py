"""Grains drawn to a grading curve by mass: a DEM specimen of a given mass or count.

How shapes and sizes are drawn (``shapes=``, docs/dem.md section 6):

* ``"conditional"`` (default): **conditional sampling on relative size**. Each size class of
  the target grading is mapped to the same mass quantiles of the model's training grains: a
  grain of sieve size ``s`` (in the model's sizes) has the relative size ``u(s)``, the share of
  the training grains' mass below it (mass-weighted mid-ranks of their sieve sizes,
  interpolated in ``log s``); the class ``(a, b]`` of the target, whose mass passing goes from
  ``P(a)`` to ``P(b)``, takes the generated shapes with ``P(a) < u(s) <= P(b)``. The shapes
  are drawn from the generator's seeded stream and sorted into the classes in stream order
  (rejection: a shape goes to its class while that class still needs grains), so each class's
  shapes are the generator's shapes conditioned on the relative size of the class. The real
  stones' elongation depends on their sieve size (Kendall tau 0.32 on the 132 stones), and so
  do the generated grains'; conditioning keeps that dependence per class. No extrapolation: a
  class takes shapes from the model's own size range at the same relative position, whatever
  the absolute sizes of the grading.
* ``"independent"``: size/shape separation: every class takes the next shapes of the stream
  whatever their size (the same shape mixture in every class); the behaviour before the
  conditional draw, with the same grains for a seed.

Either way each shape keeps its form and is scaled to a sieve size drawn for its class.
Per class ``(a, b]`` (consecutive sieves) with mass fraction ``f``:

1. the number of grains ``n`` is chosen so the expected class mass is ``f M`` (``--mass``), or
   the ``N`` grains of ``--count`` are shared among classes in proportion to ``f / E[m]``;
2. sizes are drawn from the number density ``p(d) ∝ d^-4`` on ``(a, b]``, which makes the mass
   passing linear in ``log d`` within the class (the straight line between two sieves on the
   semi-log grading chart);
3. the drawn sizes are then moved monotonically within ``(a, b)`` (``d = a (b/a)^(t^λ)``, one
   ``λ`` per class found by bisection) so the class mass is ``f M`` exactly.

So every sieve of the curve passes its target percentage and the total is the target mass, to
rounding (the test checks 1 %). A class too light for one grain at its smallest size, or a count
too small to give each class a grain at a feasible size, is refused with the reason.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import NamedTuple

import numpy as np

from ..errors import ParameterError
from ._grading import Grading, passing_percent, unit_to_mm

__all__ = ["Specimen", "draw_specimen", "MAX_GRAINS", "SHAPE_MODES", "relative_size",
           "relative_classes"]

MAX_GRAINS = 200_000
_EPS = 1e-9
#: How the shapes of the size classes are drawn (module documentation).
SHAPE_MODES = ("conditional", "independent")
#: Conditional draw: at most this many shapes drawn (and measured) per grain of the specimen.
MAX_DRAWN_PER_GRAIN = 20


@dataclass(frozen=True, eq=False)
class Specimen:
    """A graded set of generated grains.

    Attributes
    ----------
    radii : (n, M) radial functions in the model's length unit (scaled grains)
    names : list of str
    sieve_size_mm, mass_kg, volume_m3 : (n,) arrays
    size_class : (n,) int, index of the class ``(sieves[i], sieves[i+1]]`` of each grain
    grading : Grading, the target
    passing : (n_sieves,) percentage passing of the specimen at the target's sieves
    density : kg/m^3
    unit : the model's length unit
    rejection_rate : of the generator's draw
    shapes : "conditional" or "independent" (how the classes' shapes were drawn)
    n_candidates : shapes drawn from the stream and measured (the specimen's and those not
        used)
    source : "generator" (the model's shapes, ``radii``) or "originals" (real grains, ``meshes``)
    meshes : originals: the real grains as drawn, turned and scaled (model unit), else None
    original_index : originals: the index of each grain's real grain in the given list
    """

    radii: np.ndarray | None
    names: list
    sieve_size_mm: np.ndarray
    mass_kg: np.ndarray
    volume_m3: np.ndarray
    size_class: np.ndarray
    grading: Grading
    passing: np.ndarray
    density: float
    unit: str
    rejection_rate: float
    shapes: str = "independent"
    n_candidates: int = 0
    source: str = "generator"
    meshes: list | None = None
    original_index: np.ndarray | None = None

    @property
    def total_mass(self) -> float:
        return float(self.mass_kg.sum())


def _class_moments(a: float, b: float) -> tuple[float, float]:
    """E[d^3] (mm^3) under the number density p(d) ∝ d^-4 on (a, b]."""
    z = (a ** -3 - b ** -3) / 3.0
    return float(np.log(b / a) / z), z


def _draw_sizes(u: np.ndarray, a: float, b: float) -> np.ndarray:
    return (a ** -3 - u * (a ** -3 - b ** -3)) ** (-1.0 / 3.0)


def _fit_class(t: np.ndarray, c: np.ndarray, a: float, b: float, target: float,
               density: float) -> np.ndarray:
    """Sizes ``a (b/a)^(t^λ)`` whose total mass is ``target`` (kg)."""
    def mass(mu):
        d = a * (b / a) ** (t ** np.exp(mu))
        return density * float(np.sum(c * (d * 1e-3) ** 3)), d

    lo, hi = -60.0, 60.0        # mass(lo) ~ all at b (heaviest), mass(hi) ~ all at a
    for _ in range(200):
        mid = 0.5 * (lo + hi)
        m, _ = mass(mid)
        if m > target:
            lo = mid
        else:
            hi = mid
    # a target near the class's lightest mass makes t^λ underflow for the smallest t: keep
    # every size strictly above the lower sieve (it would pass it), at a mass change < 1e-11
    return np.maximum(mass(0.5 * (lo + hi))[1], a * (1.0 + 4e-12))


def _class_bounds(c: np.ndarray, a: float, b: float, density: float) -> tuple[float, float]:
    """Smallest and largest mass (kg) of these shapes inside (a, b)."""
    s = float(np.sum(c)) * density * 1e-9
    return s * (a * (1 + _EPS)) ** 3, s * (b * (1 - _EPS)) ** 3


def relative_size(ref_sizes, ref_volumes):
    """``u(s)``: the share of the reference grains' mass (sieve sizes ``ref_sizes``, volumes
    ``ref_volumes``) below a sieve size ``s``, in [0, 1]: mass-weighted mid-ranks interpolated
    in ``log s`` (constant beyond the smallest and the largest reference grain)."""
    s = np.asarray(ref_sizes, dtype=np.float64)
    v = np.asarray(ref_volumes, dtype=np.float64)
    if s.ndim != 1 or s.shape != v.shape or len(s) < 2 or not (np.all(s > 0) and np.all(v > 0)):
        raise ParameterError(f"the reference grains need positive sizes and volumes, two at "
                             f"least; got {len(s)} sizes and {len(v)} volumes")
    order = np.argsort(s, kind="stable")
    s, v = s[order], v[order]
    mid = (np.cumsum(v) - 0.5 * v) / v.sum()
    log_s = np.log(s)

    def u(sizes):
        return np.interp(np.log(np.asarray(sizes, dtype=np.float64)), log_s, mid)

    return u


def relative_classes(grading: Grading, score: np.ndarray) -> np.ndarray:
    """Class of each relative size ``score`` (values of :func:`relative_size`): the index of the
    lower sieve of the class ``(a, b]`` with ``P(a) < 100 score <= P(b)`` (the convention of
    ``Specimen.size_class``)."""
    classes = grading.classes()
    upper = np.array([float(np.interp(b, grading.sieves_mm, grading.passing))
                      for _, b, _ in classes]) / 100.0
    k = np.searchsorted(upper[:-1], np.asarray(score, dtype=np.float64), side="left")
    lower_sieve = np.array([int(np.searchsorted(grading.sieves_mm, a)) for a, _, _ in classes])
    return lower_sieve[k]


def _check_reachable(grading: Grading, scores: np.ndarray) -> None:
    """Refuse before any draw a class no relative size of the model's grains can reach (the
    conditional draw would draw shapes for it until its cap): the relative sizes of generated
    grains stay within those of the training grains, ``scores``."""
    lo, hi = float(np.min(scores)), float(np.max(scores))
    for a, b, _ in grading.classes():
        pa = float(np.interp(a, grading.sieves_mm, grading.passing)) / 100.0
        pb = float(np.interp(b, grading.sieves_mm, grading.passing)) / 100.0
        if pb < lo or pa >= hi:
            raise ParameterError(
                f"the class {a:g}-{b:g} mm holds the mass quantiles {100 * pa:g}-{100 * pb:g} %, "
                f"which the relative sizes of the model's {len(scores)} grains "
                f"({100 * lo:.3g}-{100 * hi:.3g} %) never reach: the conditional draw cannot fill "
                "it; use `shapes`='independent' or a model of more grains",
                mentions={"shapes": "independent"})


class _Pool:
    """The shapes of the seeded stream, drawn and measured as the classes ask for them.

    ``take(i)`` is the stream index of the next shape for class ``i``: with ``score`` None
    (independent) the next unused shape; else the next shape whose relative size is in class
    ``i`` (the stream grows, prefix by prefix, until one is found)."""

    def __init__(self, generator, ds, unit, mm, entropy, first, *, progress, grading=None,
                 score=None, cap):
        self.generator, self.ds, self.unit, self.mm = generator, ds, unit, mm
        self.entropy, self.progress, self.grading, self.score, self.cap = (
            entropy, progress, grading, score, cap)
        self.radii = np.empty((0, len(ds.directions)))
        self.s0 = np.empty(0)
        self.c = np.empty(0)
        self.klass = np.empty(0, dtype=np.int64)
        self.queues: dict[int, list[int]] = {}
        self.used = 0                      # independent: shapes handed out
        self.rejection_rate = 0.0
        self._grow(first)

    def __len__(self) -> int:
        return len(self.s0)

    def _grow(self, n_total: int) -> None:
        from ..geometry import radial_properties

        old = len(self)
        g = self.generator.sample(int(n_total), np.random.SeedSequence(self.entropy))
        new = g.radii[old:]
        t = radial_properties(new, self.ds, descriptors=("volume", "sieve_size"),
                              unit=self.unit, progress=self.progress)
        s = t.sieve_size                                                  # mm
        self.radii = np.concatenate([self.radii, new]) if old else g.radii
        self.s0 = np.concatenate([self.s0, s])
        self.c = np.concatenate([self.c, t.volume * self.mm ** 3 / s ** 3])
        self.rejection_rate = g.rejection_rate
        if self.score is not None:
            k = relative_classes(self.grading, self.score(s))
            self.klass = np.concatenate([self.klass, k])
            for j, kk in zip(range(old, len(self)), k, strict=True):
                self.queues.setdefault(int(kk), []).append(j)

    def take(self, klass: int, *, need: int = 1) -> int:
        """Next stream index for class ``klass`` (a sieve index); ``need``: how many this class
        still lacks, to size the next growth of the stream."""
        if self.score is None:
            if self.used >= len(self):
                raise ParameterError("could not fill the size classes from the drawn shapes")
            self.used += 1
            return self.used - 1
        queue = self.queues.setdefault(klass, [])
        while not queue:
            if len(self) >= self.cap:
                a = self.grading.sieves_mm[klass]
                raise ParameterError(
                    f"the class from {a:g} mm: {self.cap} shapes drawn and too few at its "
                    f"relative size (the generator's sizes do not cover the grading's quantiles "
                    f"there); use `shapes`='independent'", mentions={"shapes": "independent"})
            # grow by what this class's share of the stream so far says it needs (+ margin)
            share = max(np.count_nonzero(self.klass == klass), 1) / len(self)
            extra = int(np.ceil(1.2 * need / share)) + 8
            self._grow(min(self.cap, len(self) + extra))
        return queue.pop(0)


def _check_request(grading: Grading, density, mass, count, shapes) -> list:
    """The grading's classes, once the request is checked (nothing drawn before)."""
    if shapes not in SHAPE_MODES:
        raise ParameterError(f"`shapes` must be one of {', '.join(SHAPE_MODES)}, got {shapes!r}")
    if (mass is None) == (count is None):
        raise ParameterError("give the specimen's `mass` (kg) or its `count` (grains), one of them")
    if isinstance(density, bool) or not np.isfinite(density) or density <= 0:
        raise ParameterError(f"`density` must be a positive number of kg/m^3, got {density!r}")
    if mass is not None and (isinstance(mass, bool) or not np.isfinite(mass) or mass <= 0):
        raise ParameterError(f"`mass` must be a positive number of kg, got {mass!r}")
    if count is not None and (isinstance(count, bool) or int(count) != count or count < 1):
        raise ParameterError(f"`count` must be a positive integer, got {count!r}")
    if count is not None and count > MAX_GRAINS:
        raise ParameterError(f"`count` must be at most {MAX_GRAINS} (the grains this command "
                             f"makes at once), got {count!r}")
    grading.check_complete()
    classes = grading.classes()
    if count is not None and count < len(classes):
        raise ParameterError(f"--count {count} is smaller than the {len(classes)} size "
                             "classes of the grading; each class needs a grain")
    return classes


def _class_shape_factors(grading: Grading, classes, c_pilot, score, c_train_class):
    """The shape factor ``V / s^3`` of each class: conditional (``score`` given), that of the
    reference grains of its relative size; else their mean."""
    c_mean = float(np.mean(c_pilot))
    c_class = np.full(len(classes), c_mean)
    if score is not None:
        for i, (a, _, _) in enumerate(classes):
            here = c_train_class == int(np.searchsorted(grading.sieves_mm, a))
            if here.any():
                c_class[i] = float(np.mean(c_pilot[here]))
    return c_class


def _class_counts(classes, c_class, c_pilot, density, mass, count):
    """Grains per class (``n``), the mass fractions ``f`` and ``E[d^3]`` per class."""
    e3 = [_class_moments(a, b)[0] for a, b, _ in classes]
    e_mass = np.array([density * c * x * 1e-9 for c, x in zip(c_class, e3, strict=True)])
    f = np.array([fr for *_, fr in classes])
    if mass is not None:
        want = f * mass / e_mass
        if not np.all(np.isfinite(want)) or want.sum() > MAX_GRAINS:
            raise ParameterError(f"{mass:g} kg of this grading is about {want.sum():.3g} grains "
                                 f"at {density:g} kg/m^3, more than the {MAX_GRAINS} this "
                                 "command makes at once: lower --mass or raise the sieves")
        n = np.maximum(1, np.rint(want)).astype(int)
        for a, b, fr in classes:
            lightest = density * c_pilot.min() * (a * 1e-3) ** 3
            if fr * mass < lightest:
                raise ParameterError(
                    f"the class {a:g}-{b:g} mm holds {100 * fr:g} % of {mass:g} kg = "
                    f"{fr * mass:.4g} kg, less than one grain of {a:g} mm "
                    f"(~{lightest:.3g} kg): raise --mass or merge the class")
    else:
        w = f / e_mass
        share = count * w / w.sum()
        n = np.maximum(1, np.floor(share)).astype(int)
        while n.sum() > count:
            n[np.argmax(n)] -= 1
        while n.sum() < count:
            n[np.argmax(share - n)] += 1
    if int(n.sum()) > MAX_GRAINS:
        raise ParameterError(f"the specimen needs {int(n.sum())} grains, more than the "
                             f"{MAX_GRAINS} this command makes at once")
    return n, f, e3


class _ClassPlan(NamedTuple):
    """How many grains each class takes and where the shapes' stream starts."""
    n: np.ndarray           # grains per class
    f: np.ndarray           # mass fraction per class
    e3: list                # E[d^3] per class
    klass_of: list          # the grading's sieve index of each class
    entropy: list           # root seed of the shapes' stream (4 draws of ``stream``)
    first: int              # shapes the pool draws first: the grains plus a spare tenth
    cap: int                # shapes the pool may draw at most


def _class_plan(grading: Grading, classes, c_ref, score, c_ref_class, density, mass, count,
                stream) -> _ClassPlan:
    """The class planning shared by generated and real grains: each class's shape factor (from
    the reference grains' ``c_ref = V / s^3``, by relative size when ``score`` is given), its
    count, the spare shapes and the pool's stream (drawn from ``stream``)."""
    c_class = _class_shape_factors(grading, classes, c_ref, score, c_ref_class)
    n, f, e3 = _class_counts(classes, c_class, c_ref, density, mass, count)
    total = int(n.sum())
    first = total + max(8, total // 10)
    klass_of = [int(np.searchsorted(grading.sieves_mm, a)) for a, _, _ in classes]
    entropy = stream.integers(0, 2**63, size=4).tolist()
    return _ClassPlan(n, f, e3, klass_of, entropy, first,
                      cap=max(MAX_DRAWN_PER_GRAIN * first, 2000))


def _fill_classes(pool, grading, classes, plan: _ClassPlan, density, mass, count, stream):
    """The pool's grains of every class and their sieve sizes (mm) fitted to the class masses:
    ``(order, sizes, klass)``, ``order`` indexing the pool."""
    n, f, e3, klass_of = plan.n, plan.f, plan.e3, plan.klass_of
    if pool.score is None:
        start = np.concatenate([[0], np.cumsum(n)])
        idx_per_class = [list(range(start[i], start[i + 1])) for i in range(len(classes))]
        pool.used = int(n.sum())                            # next unused shape, for mass-mode top-ups
    else:
        idx_per_class = []
        for i in range(len(classes)):
            idx_per_class.append([pool.take(klass_of[i], need=int(n[i]) - j)
                                  for j in range(int(n[i]))])
    if mass is not None:
        target = f * mass
        for i, (a, b, _) in enumerate(classes):
            while True:
                lo, hi = _class_bounds(pool.c[idx_per_class[i]], a, b, density)
                if target[i] > hi:
                    try:
                        idx_per_class[i].append(pool.take(klass_of[i]))
                    except ParameterError:
                        raise ParameterError(f"could not fill the class {a:g}-{b:g} mm") from None
                elif target[i] < lo and len(idx_per_class[i]) > 1:
                    idx_per_class[i].pop()
                elif target[i] < lo:
                    raise ParameterError(f"the class {a:g}-{b:g} mm ({target[i]:.4g} kg) is "
                                         "lighter than one grain of its smallest size")
                else:
                    break
    else:
        lows, highs = [], []
        for i, (a, b, fr) in enumerate(classes):
            lo, hi = _class_bounds(pool.c[idx_per_class[i]], a, b, density)
            lows.append(lo / fr)
            highs.append(hi / fr)
        lo_m, hi_m = max(lows), min(highs)
        if lo_m > hi_m:
            k = int(np.argmax(lows))
            raise ParameterError(
                f"{count} grains cannot follow this grading: the class {classes[k][0]:g}-"
                f"{classes[k][1]:g} mm needs a total of at least {lo_m:.4g} kg while another "
                f"allows at most {hi_m:.4g} kg; use more grains or --mass")
        expected = float(np.sum([density * np.sum(pool.c[idx]) * x * 1e-9
                                 for idx, x in zip(idx_per_class, e3, strict=True)]))
        m_total = min(max(expected, lo_m * (1 + 1e-9)), hi_m * (1 - 1e-9))
        target = f * m_total
    u_all = stream.random(len(pool))
    c = pool.c
    order = [j for idx in idx_per_class for j in idx]
    sizes = np.empty(len(order))
    klass = np.empty(len(order), dtype=np.int64)
    pos = 0
    for i, (a, b, _) in enumerate(classes):
        idx = np.asarray(idx_per_class[i])
        dr = _draw_sizes(u_all[idx], a, b)
        t = np.clip(np.log(dr / a) / np.log(b / a), 1e-12, 1 - 1e-12)
        sizes[pos:pos + len(idx)] = _fit_class(t, c[idx], a, b, target[i], density)
        klass[pos:pos + len(idx)] = klass_of[i]
        pos += len(idx)
    return np.asarray(order), sizes, klass


def draw_specimen(generator, grading: Grading, *, density: float, mass: float | None = None,
                  count: int | None = None, rng=None, progress=None,
                  shapes: str = "conditional") -> Specimen:
    """Generate grains from ``generator`` (fitted GrainGenerator) to the ``grading`` curve.

    ``mass`` (kg) or ``count`` (grains), one of them; ``density`` in kg/m^3; ``shapes``:
    ``"conditional"`` (each class's shapes drawn at the relative size of the class) or
    ``"independent"`` (the same mixture in every class). See the module documentation for the
    method. Raises :class:`ParameterError` with the reason when the curve or the request cannot
    be met; nothing is drawn in that case.
    """
    from ..geometry import radial_properties

    classes = _check_request(grading, density, mass, count, shapes)
    unit = str(getattr(generator.model_, "unit_", "") or "")
    mm = unit_to_mm(unit, what="the model")
    rng = np.random.default_rng(rng)
    ds = generator.model_.directions_

    def pilot(n, seed):
        g = generator.sample(int(n), seed)
        # the registry's opt-in sieve_size (mm) and the exact volume of each radial mesh
        t = radial_properties(g.radii, ds, descriptors=("volume", "sieve_size"), unit=unit,
                              progress=progress)
        return t.volume * mm ** 3 / t.sieve_size ** 3

    # Pilot: the shape factor c = V / s^3 of the model's grains sets the grains per class:
    # conditional, the training grains' (measured anyway for the relative sizes); independent,
    # 32 shapes of a stream of their own.
    seeds = rng.spawn(2)
    score = c_train_class = None
    if shapes == "conditional":
        model = generator.model_
        train = np.asarray(model.reconstruct(model.coefficients_), dtype=np.float64)
        t = radial_properties(train, ds, descriptors=("volume", "sieve_size"), unit=unit,
                              progress=progress)
        score = relative_size(t.sieve_size, t.volume)
        _check_reachable(grading, score(t.sieve_size))
        c_pilot = t.volume * mm ** 3 / t.sieve_size ** 3
        # the shape factor of each class: that of the training grains of its relative size
        c_train_class = relative_classes(grading, score(t.sieve_size))
    else:
        c_pilot = pilot(32, seeds[0])
    # the shapes' stream: the root seed the generator would make of seeds[1] (4 draws)
    plan = _class_plan(grading, classes, c_pilot, score, c_train_class, density, mass, count,
                       seeds[1])
    pool = _Pool(generator, ds, unit, mm, plan.entropy, plan.first, progress=progress,
                 grading=grading, score=score, cap=plan.cap)
    order, sizes, klass = _fill_classes(pool, grading, classes, plan, density, mass, count,
                                        seeds[1])
    scale = sizes / pool.s0[order]                      # per grain, dimensionless
    radii = pool.radii[order] * scale[:, None]
    volume_m3 = pool.c[order] * (sizes * 1e-3) ** 3
    masses = density * volume_m3
    names = [f"grain_{i:05d}" for i in range(len(order))]
    return Specimen(radii=radii, names=names, sieve_size_mm=sizes, mass_kg=masses,
                    volume_m3=volume_m3, size_class=klass, grading=grading,
                    passing=passing_percent(sizes, masses, grading.sieves_mm),
                    density=float(density), unit=unit, rejection_rate=pool.rejection_rate,
                    shapes=shapes, n_candidates=len(pool))
