"""Generated grains and the seeded stream they are drawn from.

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
folder of ``model``; the command's default preset is ``calibrated`` (README, "Library"). Memory stays bounded by one piece plus one block.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ..errors import ParameterError

__all__ = ["GeneratedGrains", "stream_blocks", "calibrate_names", "BATCH", "STREAM_BLOCK",
           "MAX_REJECTION", "NORMALIZE_OPTIONS", "TRANSFORMS"]

MAX_REJECTION = 0.99
BATCH = 1024
#: Grains per block of the seeded stream (part of the reproducibility contract: changing it
#: changes which random numbers a grain gets).
STREAM_BLOCK = 1000
NORMALIZE_OPTIONS = (None, "mean_radius")
TRANSFORMS = ("linear", "log")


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
    hull_volume : (n,) float64 array or None
        Convex-hull volumes of the grains' radial meshes when they were measured while drawing
        them (a calibration on convexity measures every candidate's), else None: handed to
        :func:`grainshape.geometry.radial_properties` (``hull_volume=``) so that the kept
        grains' convexity is not computed again.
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
    hull_volume: np.ndarray | None = field(default=None, repr=False)

    def __post_init__(self):
        for name in ("radii", "coefficients", "hull_volume"):
            if getattr(self, name) is None:
                continue
            a = np.ascontiguousarray(getattr(self, name), dtype=np.float64)
            a.setflags(write=False)
            object.__setattr__(self, name, a)
        if self.hull_volume is not None and self.hull_volume.shape != (len(self.radii),):
            raise ParameterError(f"`hull_volume` must have shape ({len(self.radii)},), got "
                                 f"{self.hull_volume.shape}")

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
