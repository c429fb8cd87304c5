"""``grainshape analyze``: meshes -> radial dataset -> POD shape model and its studies."""

from __future__ import annotations

import os
from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from .. import _defaults as _d
from .._files import ensure_output_dir, write_json
from .._params import check_int
from ..errors import GrainshapeError, InputError, ParameterError
from ..mesh import TriangleMesh
from . import _layout as layout
from ._angularity import with_original_angularity
from ._guards import check_memory

__all__ = ["Analysis", "analyze", "write_analysis", "example_grain", "comparisons",
           "DEFAULT_THRESHOLDS", "SCALE_OUTLIER_FACTOR"]

Progress = Callable[[Iterable], Iterable] | None


DEFAULT_THRESHOLDS = (0.001, 0.01, 0.05, 0.10, 0.15)


@dataclass(frozen=True)
class Analysis:
    """Result of :func:`analyze`: the characterization of one set of real grains.

    Attributes
    ----------
    dataset : RadialDataset
        Aligned radial functions on B2 and the exact properties of the original meshes.
    model : ShapeModel
        POD of the radii.
    study : ReconstructionStudy
        Energy curve and reconstructions at the error thresholds, with KS tests.
    heldout : HeldoutStudy or None
        Projection error of a held-out third of the grains against k.
    harmonics : HarmonicsComparison or None
        POD against spherical harmonics.
    failures : tuple of LoadFailure
        Inputs that could not be read.
    settings : dict
        The options of the run.
    example : dict or None
        Data of the radial-sampling figure for the first grain (see :func:`example_grain`).
    """

    dataset: object
    model: object
    study: object
    heldout: object = None
    harmonics: object = None
    failures: tuple = ()
    settings: dict = field(default_factory=dict)
    example: dict | None = None


#: A grain whose equivalent diameter is this many times larger or smaller than the median of its
#: set is refused (a file in another unit, a wrong --scale): the POD of radii mixing such sizes
#: is meaningless and numerically lost.
SCALE_OUTLIER_FACTOR = 1e3


def _sample_meshes(meshes, *, directions, path, jobs, scheduler, progress):
    """Radial dataset of the grains that can enter the model, and the failures of the others.

    Each grain is sampled on its own (serially, or in worker processes: the same arithmetic, one
    BLAS thread), so one grain that cannot be sampled (its centroid outside it, rays missing)
    is refused by its file and the others go on. Then the per-grain preconditions of the POD
    are checked: finite positive radii and a size within :data:`SCALE_OUTLIER_FACTOR` of the
    median grain's.
    """
    from functools import partial

    from ..io import LoadFailure
    from ..parallel import map_grains

    meshes = list(meshes)
    parts = map_grains(partial(_dataset_of_one, directions=directions, path=path), meshes,
                       jobs=max(jobs, 1), scheduler=scheduler, progress=progress,
                       on_error="return")
    failures = []
    good = []
    for mesh, part in zip(meshes, parts, strict=True):
        if isinstance(part, GrainshapeError):
            failures.append(LoadFailure(_where(mesh), _named(mesh, part)))
        elif isinstance(part, BaseException):
            raise part
        else:
            problem = _radii_problem(part.radii[0])
            if problem:
                failures.append(LoadFailure(_where(mesh), f"{_where(mesh)}: {problem}"))
            else:
                good.append((mesh, part))
    if len(good) >= 3:
        d_eq = np.array([float(p.properties["equivalent_diameter"][0]) for _, p in good])
        median = float(np.median(d_eq))
        keep = []
        for (mesh, part), d in zip(good, d_eq, strict=True):
            ratio = d / median
            if not (1.0 / SCALE_OUTLIER_FACTOR <= ratio <= SCALE_OUTLIER_FACTOR):
                failures.append(LoadFailure(_where(mesh), (
                    f"{_where(mesh)}: equivalent diameter {d:.3g} is {ratio:.3g} times the "
                    f"median of the set ({median:.3g}); a file in another unit or scale cannot "
                    "enter the shape model")))
            else:
                keep.append((mesh, part))
        good = keep
    kept = [m for m, _ in good]
    return (_concatenate([p for _, p in good]) if good else None), kept, failures


def _where(mesh) -> str:
    return mesh.source or mesh.name or "grain"


def _named(mesh, exc: GrainshapeError) -> str:
    """The error's message, starting with the grain's file rather than its name."""
    text = str(exc)
    where = _where(mesh)
    problem = getattr(exc, "problem", None)
    if problem is not None and text.startswith(where):
        return text
    return f"{where}: {problem if problem is not None else text}"


def _radii_problem(radii) -> str:
    radii = np.asarray(radii)
    if not np.isfinite(radii).all():
        return "its radial function is not finite (NaN or infinite radii)"
    if not (radii > 0).all():
        return "its radial function has zero radii (the centroid is on the surface)"
    return ""


def _concatenate(parts):
    """One RadialDataset of per-grain datasets built on the same direction set."""
    from ..radial import RadialDataset

    first = parts[0]
    keys = first.properties.keys()

    def stack(name):
        values = [getattr(p, name) for p in parts]
        return None if any(v is None for v in values) else np.concatenate(values)

    engines = sorted({e for p in parts for e in p.provenance.get("engine", "").split("+") if e})
    return RadialDataset(
        directions=first.directions, radii=np.concatenate([p.radii for p in parts]),
        names=tuple(n for p in parts for n in p.names),
        unit=first.unit if len({p.unit for p in parts}) == 1 else "",
        properties={k: np.concatenate([p.properties[k] for p in parts]) for k in keys},
        non_star_fraction=stack("non_star_fraction"), rotations=stack("rotations"),
        centroids=stack("centroids"), reflected=stack("reflected"),
        provenance={**first.provenance, "engine": "+".join(engines)})


def _dataset_of_one(mesh, *, directions, path):
    from .. import radial

    return radial.build_dataset([mesh], directions=directions, path=path)


def analyze(meshes: Sequence[TriangleMesh], *, directions: int = _d.ANALYZE["directions"],
            path: str = _d.ANALYZE["path"], centered: bool = _d.ANALYZE["centered"],
            thresholds: Sequence[float] = DEFAULT_THRESHOLDS, compare: bool = True,
            seed: int = _d.ANALYZE["seed"], jobs: int = _d.ANALYZE["jobs"],
            scheduler: str | None = None, angularity: bool = False,
            failures: Sequence = (), progress: Progress = None) -> Analysis:
    """Characterize a set of real grains: radial dataset, POD shape model and its validation.

    Grains that cannot enter the model (see :func:`_sample_meshes`) are added to ``failures``
    by their file; the others go on. With fewer than 3 usable grains the measurements are kept
    and the model is skipped: ``model``, ``study`` are None and ``settings["skipped"]`` says why.

    Parameters
    ----------
    meshes : sequence of TriangleMesh
        Closed grain meshes.
    directions : int
        Number of directions of B2.
    path : {"two-stage", "direct"}
        Radial sampling path (see :func:`grainshape.radial.build_dataset`).
    centered : bool
        POD of the centred radii (default) or of the raw radii.
    thresholds : sequence of float
        POD error thresholds of the reconstruction study.
    compare : bool
        Also run the held-out check and the spherical-harmonics comparison.
    seed : int
        Seed of the held-out split.
    jobs, scheduler
        Parallel radial sampling (see :func:`grainshape.parallel.map_grains`).
    angularity : bool
        Also measure the angularity of the original meshes (the opt-in descriptor of
        docs/architecture.md, about 0.05 - 0.3 s a grain), kept in ``dataset.properties`` and
        radial_dataset.npz: what ``validate`` / ``report`` ``angularity=`` compare with.
    failures : sequence of LoadFailure
        Unreadable inputs, carried into the result.
    progress : callable, optional
        Wraps the per-grain loop (a progress bar).
    """
    from .. import pod

    meshes = list(meshes)
    if not meshes:
        raise ParameterError("`meshes` must hold at least one grain, got none")
    directions = check_int(directions, "directions", low=4)
    jobs = check_int(jobs, "jobs", low=1)
    if path not in ("two-stage", "direct"):
        raise ParameterError(f"`path` must be 'two-stage' or 'direct', got {path!r}")
    # direction sets: ~3.7 KB per direction measured for repulsion(80000) (docs/errors.md);
    # radii: B1 (4 M) and B2 per grain, and their copies
    check_memory(4096.0 * directions + 48.0 * len(meshes) * directions,
                 f"`directions` = {directions} for {len(meshes)} grains")
    dataset, meshes, refused = _sample_meshes(meshes, directions=directions, path=path,
                                              jobs=jobs, scheduler=scheduler, progress=progress)
    failures = (*tuple(failures), *refused)
    settings = {"directions": directions, "path": path, "centered": centered,
                "thresholds": [float(t) for t in thresholds], "seed": seed,
                "angularity": bool(angularity)}
    if dataset is None:
        raise InputError(f"none of the {len(refused)} grain(s) can be sampled: "
                         + "; ".join(f.message for f in refused[:3]))
    if angularity:
        dataset = with_original_angularity(dataset, meshes)
    if len(meshes) < 3:
        settings["skipped"] = (f"no shape model: it needs at least 3 grains, {len(meshes)} "
                               "could be used; their properties are written")
        example = example_grain(meshes[0], dataset) if path == "two-stage" else None
        return Analysis(dataset=dataset, model=None, study=None, failures=failures,
                        settings=settings, example=example)
    model = pod.ShapeModel(centered=centered).fit(dataset)
    study = pod.reconstruction_study(dataset, model, thresholds=tuple(thresholds))
    heldout = harmonics = None
    if compare:
        heldout, harmonics = comparisons(dataset, seed=seed, centered=centered)
    example = example_grain(meshes[0], dataset) if path == "two-stage" else None
    return Analysis(dataset=dataset, model=model, study=study, heldout=heldout,
                    harmonics=harmonics, failures=failures, settings=settings,
                    example=example)


def write_analysis(analysis: Analysis, folder: str | os.PathLike) -> dict[str, Path]:
    """Write every file of an analysis into ``folder``; return ``{file name: path}``."""
    folder = ensure_output_dir(folder)
    out = {}
    ds = analysis.dataset
    out[layout.PROPERTIES] = ds.write_properties_csv(folder / layout.PROPERTIES) or (folder / layout.PROPERTIES)
    ds.save(folder / layout.RADIAL_DATASET)
    out[layout.RADIAL_DATASET] = folder / layout.RADIAL_DATASET
    if analysis.model is None:  # too few grains: the measurements only
        if analysis.example is not None:
            out[layout.EXAMPLE] = layout.save_example(analysis.example, folder / layout.EXAMPLE)
        if analysis.failures:
            out[layout.FAILURES] = layout.write_failures_csv(analysis.failures, folder / layout.FAILURES)
        return {k: Path(v) for k, v in out.items()}
    analysis.model.save(folder / layout.MODEL)
    out[layout.MODEL] = folder / layout.MODEL
    analysis.study.write_energy_csv(folder / layout.ENERGY)
    out[layout.ENERGY] = folder / layout.ENERGY
    analysis.study.write_reconstruction_csv(folder / layout.RECONSTRUCTION)
    out[layout.RECONSTRUCTION] = folder / layout.RECONSTRUCTION
    analysis.study.write_reconstruction_csv(folder / layout.RECONSTRUCTION_ORIGINAL,
                                            reference="original")
    out[layout.RECONSTRUCTION_ORIGINAL] = folder / layout.RECONSTRUCTION_ORIGINAL
    out[layout.RECONSTRUCTION_JSON] = write_json(folder / layout.RECONSTRUCTION_JSON,
                                            analysis.study.to_dict())
    if analysis.heldout is not None:
        analysis.heldout.write_csv(folder / layout.HELDOUT)
        out[layout.HELDOUT] = folder / layout.HELDOUT
    if analysis.harmonics is not None:
        analysis.harmonics.write_csv(folder / layout.HARMONICS)
        out[layout.HARMONICS] = folder / layout.HARMONICS
    if analysis.example is not None:
        out[layout.EXAMPLE] = layout.save_example(analysis.example, folder / layout.EXAMPLE)
    failures_path = folder / layout.FAILURES
    if analysis.failures:
        out[layout.FAILURES] = layout.write_failures_csv(analysis.failures, failures_path)
    elif failures_path.exists():
        failures_path.unlink()  # stale from an earlier run into the same folder
    return {k: Path(v) for k, v in out.items()}


def example_grain(mesh: TriangleMesh, dataset, index: int = 0) -> dict:
    """The data of the radial-sampling figure for one grain: aligned mesh, B1 and B2 radii."""
    from ..geometry import align
    from ..radial import cast_radii
    from ..sphere import constant_step

    aligned, _ = align(mesh)
    params = dataset.provenance["b1"]["params"]
    b1 = constant_step(int(params["n_theta"]), int(params["n_phi"])).directions
    return {"name": dataset.names[index], "vertices": aligned.vertices, "faces": aligned.faces,
            "b1_directions": b1, "b1_radii": cast_radii(aligned, b1).radii,
            "b2_radii": np.asarray(dataset.radii[index])}


def comparisons(dataset, *, seed: int, centered: bool):
    """The held-out check and the spherical-harmonics comparison of a dataset (analyze, report)."""
    from .. import pod

    heldout = pod.heldout_study(dataset, rng=seed, centered=centered)
    # Least squares on M directions determines at most M coefficients: keep (L+1)^2 <= M/2.
    top = min(15, int(np.sqrt(len(dataset.directions) / 2)) - 1)
    return heldout, pod.harmonics_comparison(dataset, degrees=range(0, top + 1))
