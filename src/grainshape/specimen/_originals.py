"""A graded specimen of the real grains themselves (``grainshape specimen --source originals``).

Each grain is one of the real grains, drawn with replacement from the seeded stream, turned by a
uniformly random rotation and scaled into its size class by the same rule as generated grains
(:mod:`grainshape.specimen._specimen`: class counts, sizes and the conditional draw on relative
size are shared with :func:`~grainshape.specimen.draw_specimen`).
"""

from __future__ import annotations

import numpy as np

from .._result_files import RADIAL_DATASET
from ..errors import ParameterError
from ._grading import Grading, passing_percent, unit_to_mm
from ._specimen import (
    Specimen,
    _check_request,
    _class_plan,
    _fill_classes,
    _Pool,
    relative_classes,
    relative_size,
)

__all__ = ["draw_originals", "original_grains"]


class _OriginalPool(_Pool):
    """Real grains drawn with replacement: the stream is a seeded sequence of indices into the
    given grains (their sieve sizes ``s_real``, mm, and shape factors ``c_real``); ``take``
    works as for generated shapes (independent: the next draw; conditional: the next draw whose
    real grain has the class's relative size)."""

    def __init__(self, s_real, c_real, entropy, first, *, grading=None, score=None, cap):
        self.s_real, self.c_real = np.asarray(s_real), np.asarray(c_real)
        # conditional: the classes of each real grain, its own (relative size) and, for a class
        # that no real grain's relative size falls in (a small set), the one nearest to it
        self.members: dict[int, list[int]] = {}
        if score is not None:
            u = score(self.s_real)
            for k, kk in enumerate(relative_classes(grading, u)):
                self.members.setdefault(int(k), []).append(int(kk))
            for a, b, _ in grading.classes():
                kk = int(np.searchsorted(grading.sieves_mm, a))
                if not any(kk in m for m in self.members.values()):
                    mid = 0.5 * (np.interp(a, grading.sieves_mm, grading.passing)
                                 + np.interp(b, grading.sieves_mm, grading.passing)) / 100
                    self.members[int(np.argmin(np.abs(u - mid)))].append(kk)
        self.taken: set[int] = set()
        self.stream = np.random.default_rng(np.random.SeedSequence(entropy))
        self.grading, self.score, self.cap = grading, score, cap
        self.index = np.empty(0, dtype=np.int64)
        self.s0 = np.empty(0)
        self.c = np.empty(0)
        self.klass = np.empty(0, dtype=np.int64)
        self.queues: dict[int, list[int]] = {}
        self.used = 0
        self.rejection_rate = 0.0
        self._grow(first)

    def _grow(self, n_total: int) -> None:
        old = len(self)
        new = self.stream.integers(0, len(self.s_real), size=int(n_total) - old)
        self.index = np.concatenate([self.index, new])
        self.s0 = self.s_real[self.index]
        self.c = self.c_real[self.index]
        if self.score is not None:
            home = [self.members[int(k)][0] for k in new]
            self.klass = np.concatenate([self.klass, np.asarray(home, dtype=np.int64)])
            for j, k in zip(range(old, len(self)), new, strict=True):
                for kk in self.members[int(k)]:
                    self.queues.setdefault(kk, []).append(j)

    def take(self, klass: int, *, need: int = 1) -> int:
        if self.score is None:
            return super().take(klass, need=need)
        while True:               # a draw queued for two classes is handed out once
            j = super().take(klass, need=need)
            if j not in self.taken:
                self.taken.add(j)
                return j


def draw_originals(grains, grading: Grading, *, density: float, mass: float | None = None,
                   count: int | None = None, rng=None, progress=None,
                   shapes: str = "conditional", sieve_sizes_mm=None) -> Specimen:
    """A graded specimen of the real grains themselves (``grainshape specimen --source
    originals``): each grain one of ``grains`` (closed meshes, one length unit), drawn with
    replacement from the seeded stream, turned by a uniformly random rotation about its volume
    centroid (which is put at the origin) and scaled to a sieve size drawn for its class by the
    same rule as generated grains (module documentation; ``shapes="conditional"``: a class
    draws the real grains of its relative size, as the generator's shapes are conditioned).

    ``sieve_sizes_mm``: the grains' sieve sizes if already measured (else measured here,
    :func:`~grainshape.specimen.sieve_size`). The result holds ``meshes`` (model unit: the
    grains') and ``original_index`` (which real grain each is); ``radii`` is None.
    """
    from scipy.spatial.transform import Rotation

    from ..geometry import mass_properties, sieve_sizes
    from ..mesh import TriangleMesh

    grains = list(grains)
    if len(grains) < 2 or not all(isinstance(g, TriangleMesh) for g in grains):
        raise ParameterError(f"`grains` must be two or more TriangleMesh (the real grains), "
                             f"got {len(grains)} items")
    units = sorted({g.unit for g in grains})
    if len(units) != 1:
        raise ParameterError(f"the real grains have different length units {units}; give them "
                             "one unit")
    classes = _check_request(grading, density, mass, count, shapes)
    unit = units[0]
    mm = unit_to_mm(unit, what="the real grains")
    mp = mass_properties(grains)
    volume = np.asarray(mp.volume, dtype=np.float64)
    if not np.all(volume > 0):
        bad = [g.name for g, v in zip(grains, volume, strict=True) if not v > 0]
        raise ParameterError(f"real grains without a positive volume: {', '.join(bad[:5])}")
    if sieve_sizes_mm is None:
        s_real = sieve_sizes(grains, progress=progress) * mm
    else:
        s_real = np.asarray(sieve_sizes_mm, dtype=np.float64)
        if s_real.shape != (len(grains),) or not np.all(s_real > 0):
            raise ParameterError(f"`sieve_sizes_mm` must be {len(grains)} positive sizes")
    c_real = volume * mm ** 3 / s_real ** 3
    rng = np.random.default_rng(rng)
    seeds = rng.spawn(2)            # [0] orientations, [1] the stream and the sizes
    score = c_train_class = None
    if shapes == "conditional":
        score = relative_size(s_real, volume)
        c_train_class = relative_classes(grading, score(s_real))
    plan = _class_plan(grading, classes, c_real, score, c_train_class, density, mass, count,
                       seeds[1])
    pool = _OriginalPool(s_real, c_real, plan.entropy, plan.first, grading=grading, score=score,
                         cap=plan.cap)
    order, sizes, klass = _fill_classes(pool, grading, classes, plan, density, mass, count,
                                        seeds[1])
    scale = sizes / pool.s0[order]
    which = pool.index[order]
    turns = Rotation.random(len(order), random_state=seeds[0]).as_matrix()
    centroids = np.asarray(mp.centroid, dtype=np.float64)
    names = [f"grain_{i:05d}" for i in range(len(order))]
    meshes = []
    for i, (k, q, s) in enumerate(zip(which, turns, scale, strict=True)):
        g = grains[int(k)]
        v = ((g.vertices - centroids[k]) @ q.T) * s
        meshes.append(TriangleMesh(v, g.faces, name=names[i], unit=unit,
                                   source=f"original:{g.name}",
                                   notes=(f"real grain {g.name}, turned and scaled by {s:.6g}",)))
    volume_m3 = pool.c[order] * (sizes * 1e-3) ** 3
    masses = density * volume_m3
    return Specimen(radii=None, names=names, sieve_size_mm=sizes, mass_kg=masses,
                    volume_m3=volume_m3, size_class=klass, grading=grading,
                    passing=passing_percent(sizes, masses, grading.sieves_mm),
                    density=float(density), unit=unit, rejection_rate=0.0, shapes=shapes,
                    n_candidates=len(pool), source="originals", meshes=meshes,
                    original_index=which.astype(np.int64))


def original_grains(source) -> list:
    """The real grains a ``--source originals`` specimen is drawn from: a sequence of
    TriangleMesh as given; ``"embedded"``, the 132 embedded stones
    (:func:`grainshape.datasets.stones`); an analysis folder (``radial_dataset.npz``), each
    analysed grain as the closed radial surface the analysis sampled (on its directions, in its
    principal frame: the folder keeps no copy of the scans); any other path, a folder or
    file(s) of grain meshes (the scans themselves)."""
    import os
    from pathlib import Path

    from ..mesh import TriangleMesh

    if isinstance(source, (list, tuple)) and all(isinstance(g, TriangleMesh) for g in source):
        return list(source)
    if isinstance(source, str) and source == "embedded":
        from ..datasets import stones

        return stones()
    path = Path(os.fspath(source))
    if path.is_dir() and (path / RADIAL_DATASET).is_file():
        from ..radial import RadialDataset, radial_mesh

        ds = RadialDataset.load(path / RADIAL_DATASET)
        return [radial_mesh(r, ds.directions, name=n, unit=ds.unit).with_(source="analysis")
                for r, n in zip(np.asarray(ds.radii), ds.names, strict=True)]
    from ..io import load_grains

    result = load_grains([os.fspath(path)])
    if not result.grains:
        from ..errors import GrainReadError

        raise GrainReadError(path, "holds no readable grain mesh (the real grains of "
                                   "--source originals) and is not an analysis folder")
    return list(result.grains)
