"""The method end to end, as library calls: what each ``grainshape`` subcommand runs.

Each function here chains the library's steps and returns a result object; the command line
(:mod:`grainshape.cli`) only parses options, calls these and prints. Files of one run all go into
one output folder, each written atomically, with fixed names:

==========================  =====================================================================
``properties.csv``          one row per grain: name, volume, area, mean_radius, ... (input unit)
``radial_dataset.npz``      the RadialDataset (aligned radii on B2, properties, provenance)
``model.npz``               the fitted ShapeModel (POD)
``energy.csv``              k, energy, error for k = 1..K
``reconstruction.csv``      per error threshold: k and KS statistic / p-value of each descriptor
``reconstruction.json``     the whole reconstruction study (also against the original meshes)
``heldout.csv``             projection error of held-out grains against k
``harmonics.csv``           POD against spherical harmonics, error per number of coefficients
``failures.csv``            inputs that could not be read, with the reason (only if any)
``scan_report.csv``         per grain read from files: source kind, surface reconstruction, holes
                            filled, parts and points dropped (grainshape.scan.ScanReport)
``generator.npz``           the fitted GrainGenerator (generate)
``validation.json/.csv``    KS validation of generated sets (validate, demo)
``grainshape-config.toml``  the options used, for ``--config``
==========================  =====================================================================
"""

from __future__ import annotations

import csv
import os
from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from . import _defaults as _d
from ._files import atomic_write, destination_of, ensure_output_dir, write_json
from ._params import check_int
from .errors import GrainshapeError, InputError, ModelFileError, ParameterError
from .mesh import TriangleMesh
from .report._study import property_summary

__all__ = [
    "Analysis",
    "analyze",
    "write_analysis",
    "load_analysis",
    "property_summary",
    "Generation",
    "generate",
    "Validation",
    "validate",
    "export_meshes",
]

DEFAULT_THRESHOLDS = (0.001, 0.01, 0.05, 0.10, 0.15)

Progress = Callable[[Iterable], Iterable] | None


def check_memory(n_bytes: float, what: str) -> None:
    """Refuse at once a request whose arrays would not fit in memory (RAM + swap).

    ``n_bytes`` is an estimate of the largest working set of the request.
    """
    available = _memory_available()
    if available is not None and n_bytes > available:
        raise ParameterError(f"{what} would need about {_bytes(n_bytes)} of memory, more than "
                             f"the {_bytes(available)} this machine has")


def check_disk(n_bytes: float, folder, what: str) -> None:
    """Refuse at once a request whose files would not fit on the disk of ``folder``."""
    import shutil

    probe = Path(os.path.abspath(os.fspath(folder)))
    while not probe.exists() and probe.parent != probe:
        probe = probe.parent
    try:
        free = shutil.disk_usage(probe).free
    except OSError:
        return
    if n_bytes > free:
        from ._files import destination_of

        raise ParameterError(f"{what} would need about {_bytes(n_bytes)} of disk, more than the "
                             f"{_bytes(free)} free at {destination_of(probe)}")


def check_study_sizes(sizes, n_directions: int) -> None:
    """Refuse at once validation-study set sizes whose grains would not fit in memory."""
    if sizes:
        largest = max(int(n) for n in sizes)
        # radii, transformed radii, coefficients and descriptors of one set: ~8 arrays of M floats
        check_memory(64.0 * n_directions * largest,
                     f"`sizes` up to {largest} grains on {n_directions} directions")


def _memory_available() -> float | None:
    try:
        pages, size = os.sysconf("SC_PHYS_PAGES"), os.sysconf("SC_PAGE_SIZE")
    except (ValueError, OSError, AttributeError):
        return None
    swap = 0
    try:
        with open("/proc/meminfo", encoding="ascii") as handle:
            for line in handle:
                if line.startswith("SwapTotal:"):
                    swap = int(line.split()[1]) * 1024
    except (OSError, ValueError):
        pass
    return float(pages) * float(size) + swap


def _bytes(n: float) -> str:
    for unit in ("B", "KiB", "MiB", "GiB", "TiB", "PiB"):
        if n < 1024 or unit == "PiB":
            return f"{n:.3g} {unit}"
        n /= 1024
    return f"{n:.3g} PiB"


# --------------------------------------------------------------------------------------------
# analyze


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

    from .io import LoadFailure
    from .parallel import map_grains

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
    from .radial import RadialDataset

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
    from . import radial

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
    from . import pod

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
        heldout, harmonics = _comparisons(dataset, seed=seed, centered=centered)
    example = example_grain(meshes[0], dataset) if path == "two-stage" else None
    return Analysis(dataset=dataset, model=model, study=study, heldout=heldout,
                    harmonics=harmonics, failures=failures, settings=settings,
                    example=example)


def write_failures_csv(failures: Sequence, path: str | os.PathLike) -> Path:
    """Write ``path, problem`` rows of unreadable inputs."""
    path = Path(path)
    with atomic_write(path) as handle:
        writer = csv.writer(handle)
        writer.writerow(["path", "problem"])
        for failure in failures:
            writer.writerow([os.fspath(failure.path), failure.message])
    return path


def write_analysis(analysis: Analysis, folder: str | os.PathLike) -> dict[str, Path]:
    """Write every file of an analysis into ``folder``; return ``{file name: path}``."""
    folder = ensure_output_dir(folder)
    out = {}
    ds = analysis.dataset
    out["properties.csv"] = ds.write_properties_csv(folder / "properties.csv") or (
        folder / "properties.csv")
    ds.save(folder / "radial_dataset.npz")
    out["radial_dataset.npz"] = folder / "radial_dataset.npz"
    if analysis.model is None:  # too few grains: the measurements only
        if analysis.example is not None:
            out["example_grain.npz"] = save_example(analysis.example, folder / "example_grain.npz")
        if analysis.failures:
            out["failures.csv"] = write_failures_csv(analysis.failures, folder / "failures.csv")
        return {k: Path(v) for k, v in out.items()}
    analysis.model.save(folder / "model.npz")
    out["model.npz"] = folder / "model.npz"
    analysis.study.write_energy_csv(folder / "energy.csv")
    out["energy.csv"] = folder / "energy.csv"
    analysis.study.write_reconstruction_csv(folder / "reconstruction.csv")
    out["reconstruction.csv"] = folder / "reconstruction.csv"
    analysis.study.write_reconstruction_csv(folder / "reconstruction_original.csv",
                                            reference="original")
    out["reconstruction_original.csv"] = folder / "reconstruction_original.csv"
    _write_json(analysis.study.to_dict(), folder / "reconstruction.json")
    out["reconstruction.json"] = folder / "reconstruction.json"
    if analysis.heldout is not None:
        analysis.heldout.write_csv(folder / "heldout.csv")
        out["heldout.csv"] = folder / "heldout.csv"
    if analysis.harmonics is not None:
        analysis.harmonics.write_csv(folder / "harmonics.csv")
        out["harmonics.csv"] = folder / "harmonics.csv"
    if analysis.example is not None:
        out["example_grain.npz"] = save_example(analysis.example, folder / "example_grain.npz")
    failures_path = folder / "failures.csv"
    if analysis.failures:
        out["failures.csv"] = write_failures_csv(analysis.failures, failures_path)
    elif failures_path.exists():
        failures_path.unlink()  # stale from an earlier run into the same folder
    return {k: Path(v) for k, v in out.items()}


def _write_json(data, path: Path) -> Path:
    """Strict JSON (NaN and infinities as null), :func:`grainshape._files.write_json`."""
    return write_json(path, data)


def load_analysis(folder: str | os.PathLike):
    """The (dataset, model) of an analysis folder; a clear error when they are missing."""
    from .pod import ShapeModel
    from .radial import RadialDataset

    folder = Path(folder)
    if not folder.is_dir():
        raise ModelFileError(folder, "is not an analysis folder (no such folder)")
    for name in ("radial_dataset.npz", "model.npz"):
        if not (folder / name).is_file():
            raise ModelFileError(folder, _skipped_model(folder) or (
                f"is not an analysis folder: {name} is missing (run `grainshape analyze` into "
                "it first)"))
    return RadialDataset.load(folder / "radial_dataset.npz"), ShapeModel.load(folder / "model.npz")


# --------------------------------------------------------------------------------------------
# generate


@dataclass(frozen=True)
class Generation:
    """Result of :func:`generate`.

    Attributes
    ----------
    count : int
        Number of grains generated.
    table : dict of str to (count,) arrays
        Properties of the generated grains (columns of
        :func:`grainshape.geometry.property_columns`).
    names : list of str
    rejection_rate : float
        Share of drawn candidates rejected for radii under the floor.
    files : dict of str to Path
        What was written.
    reduction : object or None
        The export's report of the volume and shape change (convex hulls, vertex reduction).
    generator : GrainGenerator or None
        The fitted generator that drew the grains (the one saved as generator.npz).
    seed : int
        The seed of the stream.
    """

    count: int
    table: dict
    names: list
    rejection_rate: float
    files: dict
    reduction: object = None
    generator: object = None
    seed: int = 0


def find_model_file(path: str | os.PathLike) -> Path:
    """``path`` itself, or the generator.npz / model.npz inside an analysis folder."""
    path = Path(path)
    if path.is_dir():
        for name in ("generator.npz", "model.npz"):
            if (path / name).is_file():
                return path / name
        raise ModelFileError(path, _skipped_model(path) or "holds neither generator.npz nor model.npz")
    return path


def open_model_generator(model_path: str | os.PathLike, options: dict | None = None):
    """The generator of ``model_path`` (an analysis folder, a model or a generator file) with
    ``options``; a calibrated one (``calibrate``) is fitted on the analysed grains' exact
    descriptors (``radial_dataset.npz`` of the analysis folder), or on its training grains'
    radial meshes when the folder has none."""
    from .generate import open_generator
    from .radial import RadialDataset

    options = dict(options or {})
    reference = None
    path = Path(model_path)
    dataset = (path if path.is_dir() else path.parent) / "radial_dataset.npz"
    if options.get("calibrate") and dataset.is_file():
        reference = {k: np.asarray(v) for k, v in RadialDataset.load(dataset).properties.items()}
    return open_generator(find_model_file(model_path), reference=reference, **options)


def model_grains(path: str | os.PathLike) -> int:
    """The number of grains a shape-model file was fitted on."""
    from .pod import ShapeModel

    return int(ShapeModel.load(path).coefficients_.shape[0])


def default_generator(model, dataset=None):
    """The command line's default generator (``--preset calibrated``,
    :data:`grainshape.generate.CALIBRATED_OPTIONS`) fitted on ``model``, calibrated on the exact
    descriptors of ``dataset.properties`` (the analysed scans) when it has them, else on the
    training grains' radial meshes; without the calibration on a model of fewer grains than it
    needs (``generate._calibration.min_grains``), as ``grainshape generate`` does."""
    from .generate import CALIBRATED_OPTIONS, GrainGenerator
    from .generate._calibration import min_grains

    options = dict(CALIBRATED_OPTIONS)
    names = options["calibrate"]
    if int(np.shape(model.coefficients_)[0]) < min_grains(len(names)):
        options.pop("calibrate")
        return GrainGenerator(**options).fit(model)
    props = dict(getattr(dataset, "properties", None) or {})
    reference = props if all(k in props for k in names) else None
    return GrainGenerator(**options).fit(model, reference=reference)


def _skipped_model(folder: Path) -> str:
    """Why an analysis folder has no model, from its manifest ("" if it does not say)."""
    from ._files import read_manifest

    manifest = read_manifest(folder) or {}
    for note in manifest.get("notes") or ():
        if isinstance(note, str) and note.startswith("no shape model"):
            return f"is an analysis without a shape model ({note})"
    return ""


def generated_properties(generator, generated, *, properties: str = _d.GENERATE["properties"]
                         ) -> dict[str, np.ndarray]:
    """The properties-table columns of a batch of generated grains.

    ``properties="basic"`` computes only the descriptors that need neither principal frames nor
    convex hulls (volume, area, mean radius, equivalent diameter, sphericity); the other columns
    are NaN. Convexity costs one convex hull per grain (about 1 ms), which dominates for 10^6 grains.
    """
    from .geometry import property_columns, radial_properties

    if properties not in ("all", "basic"):
        raise ParameterError(f"`properties` must be 'all' or 'basic', got {properties!r}")
    table = radial_properties(generated.radii, generator.model_.directions_,
                              descriptors=properties).table()
    n = len(generated.radii)
    out = {k: np.asarray(table[k], dtype=np.float64) if k in table else np.full(n, np.nan)
           for k in property_columns()}
    out["non_star_fraction"] = np.zeros(n)  # radial meshes: star-shaped by construction
    return out


def _generate_chunk(chunk, *, generator, fmt: str, folder: Path | None,
                    max_vertices: int | None, convex: bool, properties: str):
    """One chunk of :func:`generate`: draw, measure, and write or return the meshes."""
    from . import export

    grains = generator.sample_block(chunk)
    table = generated_properties(generator, grains, properties=properties)
    meshes = [] if fmt == "none" else generator.meshes(grains)
    if fmt in ("stl", "obj", "ply"):
        if max_vertices is not None or convex:
            meshes, _ = export.prepare_polyhedra(meshes, convex=convex, max_vertices=max_vertices)
        export.write_meshes(meshes, folder, fmt)
        meshes = []
    return grains.names, table, grains.n_drawn, meshes


def generate(model_path: str | os.PathLike, *, count: int = _d.GENERATE["count"],
             seed: int = _d.GENERATE["seed"], output: str | os.PathLike,
             fmt: str = _d.GENERATE["fmt"], max_vertices: int | None = None,
             convex: bool = False, options: dict | None = None,
             properties: str = _d.GENERATE["properties"], jobs: int = _d.GENERATE["jobs"],
             scheduler: str | None = None,
             progress: Progress = None) -> Generation:
    """Generate ``count`` virtual grains from a saved model or generator and write them.

    The grains are the generator's seeded stream (:func:`grainshape.generate.stream_blocks`),
    drawn block by block (``GrainGenerator.sample_block``) on ``jobs`` workers: the same grains
    as ``GrainGenerator.sample(count, seed)`` for any ``jobs`` or ``scheduler``, with one block
    of radii in memory per worker. Mesh formats write one file per grain
    (``stl``/``obj``/``ply``), ``yade`` one ``ymport.textPolyhedra`` file and a deposition script,
    ``lmgc90`` one file per grain with an index and a loader, ``none`` the properties only.
    ``output/properties.csv`` has one row per grain, ``output/generator.npz`` the fitted generator.
    ``options`` are :class:`~grainshape.generate.GrainGenerator` options (``copula``,
    ``marginal``, ``n_modes``, ``energy``, ``normalize``, ``transform``) applied when
    ``model_path`` is a shape model; a saved generator keeps its own. ``properties="basic"``
    leaves out the descriptors that need frames or hulls (see :func:`generated_properties`).
    """
    from functools import partial

    from . import export
    from .generate import stream_blocks
    from .geometry import property_columns
    from .parallel import map_grains

    count = check_int(count, "count", low=1)
    seed = check_int(seed, "seed", low=0)
    jobs = check_int(jobs, "jobs", low=1)
    # the properties table (12 float64 columns) and the grain names stay in memory
    check_memory(200.0 * count, f"`count` = {count} grains")
    if fmt not in ("stl", "obj", "ply", "yade", "lmgc90", "none"):
        raise ParameterError(f"`fmt` must be one of stl, obj, ply, yade, lmgc90, none, got {fmt!r}")
    if properties not in ("all", "basic"):
        raise ParameterError(f"`properties` must be 'all' or 'basic', got {properties!r}")
    if max_vertices is not None:
        max_vertices = check_int(max_vertices, "max_vertices", low=4)
    if fmt in ("yade", "lmgc90") and count > 100_000:
        raise ParameterError(f"`count` of {count} grains in one {fmt} scene is beyond what a "
                             "polyhedral DEM run takes; write fewer or use `fmt`='none'")
    generator = open_model_generator(model_path, options)
    if fmt in ("stl", "obj", "ply"):
        # one file per grain: a radial mesh of M vertices and 2 M - 4 triangles is about 120 M
        # bytes in any of the three formats (binary STL 100 M, OBJ text up to 120 M)
        n_vertices = len(generator.model_.directions_)
        if max_vertices is not None:
            n_vertices = min(n_vertices, max_vertices)
        check_disk(120.0 * n_vertices * count, output,
                   f"`count` = {count} grains as {fmt} files")
    folder = ensure_output_dir(output)
    work = partial(_generate_chunk, generator=generator, fmt=fmt, folder=folder,
                   max_vertices=max_vertices, convex=convex, properties=properties)
    try:
        _, blocks = stream_blocks(count, seed)
        parts = map_grains(work, blocks, jobs=jobs, scheduler=scheduler, progress=progress,
                           chunksize=1)
        names = [n for part in parts for n in part[0]]
        columns = property_columns()
        table = {k: np.concatenate([part[1][k] for part in parts]) for k in columns}
        drawn = sum(part[2] for part in parts)
        files: dict[str, Path] = {}
        reduction = None
        if fmt in ("yade", "lmgc90"):
            meshes = [m for part in parts for m in part[3]]
            exported, reduction = export_meshes(meshes, output=folder, fmt=fmt,
                                                max_vertices=max_vertices, convex=True)
            files.update(exported)
        elif fmt != "none":
            files[f"{count} {fmt} files"] = folder
        export.write_properties_csv(table, names, folder / "properties.csv",
                                    columns=columns)
        files["properties.csv"] = folder / "properties.csv"
        generator.save(folder / "generator.npz")
        files["generator.npz"] = folder / "generator.npz"
    except BaseException:
        if fmt in ("stl", "obj", "ply"):  # no half-written set: remove this run's grain files
            for path in folder.glob(f"grain_*.{fmt}"):  # those written, not all `count` names
                index = path.stem[len("grain_"):]
                if index.isdigit() and int(index) < count:
                    path.unlink(missing_ok=True)
        raise
    return Generation(count=count, table=table, names=names,
                      rejection_rate=1.0 - count / drawn, files=files, reduction=reduction,
                      generator=generator, seed=seed)


# --------------------------------------------------------------------------------------------
# export


def export_meshes(meshes: Sequence[TriangleMesh], *, output: str | os.PathLike,
                  fmt: str = _d.EXPORT["fmt"],
                  max_vertices: int | None = None, convex: bool = False,
                  progress: Progress = None):
    """Write grain meshes in a DEM or mesh format; return ``(files, reduction summary or None)``.

    ``yade`` and ``lmgc90`` always export convex polyhedra (what their polyhedral contact laws
    take); mesh formats keep the grains as they are unless ``convex`` or ``max_vertices`` is given.
    The volume and shape change of hulls and reductions is written to
    ``output/polyhedra_report.csv`` and summarised in the return value.
    """
    from . import export

    if fmt not in ("stl", "obj", "ply", "yade", "lmgc90"):
        raise ParameterError(f"`fmt` must be one of stl, obj, ply, yade, lmgc90, got {fmt!r}")
    if max_vertices is not None:
        max_vertices = check_int(max_vertices, "max_vertices", low=4)
    folder = ensure_output_dir(output)
    files: dict[str, Path] = {}
    meshes = list(meshes)
    polyhedral = fmt in ("yade", "lmgc90") or convex or max_vertices is not None
    report = None
    if polyhedral:
        meshes, report = export.prepare_polyhedra(meshes, convex=fmt in ("yade", "lmgc90") or convex,
                                                  max_vertices=max_vertices, progress=progress)
        export.write_properties_csv(report.table(), report.names, folder / "polyhedra_report.csv")
        files["polyhedra_report.csv"] = folder / "polyhedra_report.csv"
    if fmt == "yade":
        files["grains_yade.txt"] = export.write_yade(meshes, folder / "grains_yade.txt",
                                                     convex=False)
        files["deposit_yade.py"] = export.write_yade_script(folder / "deposit_yade.py",
                                                            files["grains_yade.txt"])
    elif fmt == "lmgc90":
        files["lmgc90/"] = export.write_lmgc90(meshes, folder / "lmgc90", convex=False)
    else:
        paths = export.write_meshes(meshes, folder, fmt, progress=progress)
        files[f"{len(paths)} {fmt} files"] = folder
    return files, (None if report is None else report.summary_table())


# --------------------------------------------------------------------------------------------
# validate


@dataclass(frozen=True)
class Validation:
    """Result of :func:`validate`.

    Attributes
    ----------
    result : KSTable, list of KSTable, or ValidationReport
    tables : list of (title, headers, rows)
        Printable tables.
    files : dict of str to Path
    """

    result: object
    tables: list
    files: dict


def unit_of_result(path: str | os.PathLike) -> str:
    """The length unit of a result folder (or of the folder of a properties.csv), "" if unknown.

    Read from its radial_dataset.npz, model.npz or generator.npz; files that cannot be read
    give "" (the comparison then goes on without a unit check).
    """
    from ._files import load_archive

    folder = Path(path)
    if not folder.is_dir():
        folder = folder.parent
    for name, kind in (("radial_dataset.npz", "radial-dataset"), ("model.npz", "shape-model")):
        if (folder / name).is_file():
            try:
                _, meta, _ = load_archive(folder / name, kind=kind, max_version=99)
            except GrainshapeError:
                continue
            return str(meta.get("unit") or "")
    if (folder / "generator.npz").is_file():
        from .generate import GrainGenerator

        try:
            return str(GrainGenerator.load(folder / "generator.npz").model_.unit_ or "")
        except GrainshapeError:
            return ""
    return ""


def _properties_file(path: Path) -> Path:
    return path / "properties.csv" if path.is_dir() else path


def validate(real: str | os.PathLike, *, output: str | os.PathLike,
             generated: str | os.PathLike | None = None, seed: int = _d.VALIDATE["seed"],
             sizes: Sequence[int] | None = None, angularity: int = _d.VALIDATE["angularity"],
             progress: Progress = None) -> Validation:
    """KS comparison of real grains with another set, or the full validation study of a model.

    With ``generated`` (a properties.csv, or a folder holding one): two-sample KS tests of every
    descriptor between the real and the other set. When ``real`` is an analysis folder, the other
    set is compared with both the radial meshes of the real grains (like with like for generated
    or reconstructed grains, which are radial meshes) and the exact original meshes.
    Without ``generated``: :func:`grainshape.validate.validation_study` of the analysis folder's
    model (sets of ``sizes`` grains, held-out check, dependence, generator variants).
    Writes ``validation.json`` and ``validation.csv`` in ``output``.

    ``angularity`` > 0 adds the angularity (the opt-in descriptor, docs/architecture.md),
    computed on the first ``angularity`` generated grains (a properties.csv column when it has
    one, else the grain files of the folder, else the first grains of its generator's stream
    for the seed it recorded) and on every real grain (the originals' from the analysis,
    ``grainshape analyze --angularity``, or the embedded stones; their radial meshes).
    """
    from .validate import (
        DEFAULT_SIZES,
        KS_HEADERS,
        compare_sets,
        read_property_csv,
        validation_study,
    )

    real = Path(real)
    angularity = check_int(angularity, "angularity", low=0)
    folder = ensure_output_dir(output)
    files = {"validation.json": folder / "validation.json",
             "validation.csv": folder / "validation.csv"}
    if not os.path.exists(real):
        raise ModelFileError(real, "no such file or folder")
    if generated is None:
        if not real.is_dir():
            raise ParameterError("without `generated`, `real` must be an analysis folder (with "
                                 f"radial_dataset.npz and model.npz), got the file {real}")
        dataset, model = load_analysis(real)
        check_study_sizes(sizes, len(dataset.directions))
        if angularity and not _has_values(dataset.properties, "angularity"):
            from dataclasses import replace

            props = _original_table_with_angularity(dict(dataset.properties), real)
            dataset = replace(dataset, properties=props)
        report = validation_study(dataset, model, sizes=tuple(sizes or DEFAULT_SIZES), rng=seed,
                                  angularity=angularity, progress=progress)
        report.to_json(files["validation.json"])
        report.to_csv(files["validation.csv"])
        return Validation(result=report, tables=report.summary_tables(), files=files)
    other = read_property_csv(_properties_file(Path(generated)))
    real_unit, other_unit = unit_of_result(real), unit_of_result(Path(generated))
    if real_unit and other_unit and real_unit != other_unit:
        raise InputError(f"{real} is in {real_unit} and {generated} in {other_unit}: the sets "
                         "cannot be compared as they are (rescale one of them: the `scale` "
                         "and `unit` of the analysis)")
    # the original meshes first (what generated grains must be like), their radial meshes beside
    real_folder = real if real.is_dir() else real.parent
    originals = read_property_csv(_properties_file(real))
    if angularity:
        originals = _original_table_with_angularity(originals, real_folder)
        other = _generated_with_angularity(other, Path(generated), angularity)
    references = [("real original meshes", originals)]
    if (real_folder / "radial_dataset.npz").is_file():
        from .geometry import radial_properties
        from .radial import RadialDataset

        ds = RadialDataset.load(real_folder / "radial_dataset.npz")
        wanted = ("all", "angularity") if angularity else "all"
        references.append(("real radial meshes", radial_properties(
            ds.radii, ds.directions, descriptors=wanted).table()))
    from .report._study import compared_descriptors

    names = compared_descriptors(*(ref for _, ref in references), other)
    tables = [compare_sets(ref, other, label=label, descriptors=names or None)
              for label, ref in references]
    _write_json({"comparisons": [t.to_dict() for t in tables]}, files["validation.json"])
    with atomic_write(files["validation.csv"]) as handle:
        writer = csv.writer(handle)
        writer.writerow(("reference", *KS_HEADERS))
        for t in tables:
            for row in t.summary_table()[1]:
                writer.writerow((t.label, *row))
    subset = ""
    if angularity and "angularity" in tables[0].descriptors:
        subset = (f" (angularity on the first {tables[0].row('angularity').n_other} generated "
                  "grains)")
    printable = [(f"KS tests: {Path(generated)} against the {t.label}{subset}",
                  *t.summary_table()) for t in tables]
    return Validation(result=tables, tables=printable, files=files)


def _generated_with_angularity(table: dict, generated: Path, n: int) -> dict:
    """The generated set's table with the angularity of its first ``n`` grains: its own
    column, else its grain files, else its generator's stream for the recorded seed."""
    if _has_values(table, "angularity"):
        return table
    n = min(n, len(next(iter(table.values()))))          # no more than the set has
    folder = generated if generated.is_dir() else generated.parent
    files = _mesh_files(folder, n)
    if files:
        from .io import load_grains

        return with_angularity(table, load_grains(files).grains, n)
    if (folder / "generator.npz").is_file():
        from .generate import GrainGenerator

        generator = GrainGenerator.load(folder / "generator.npz")
        seed = _recorded_seed(folder, _d.GENERATE["seed"])
        return with_angularity(table, generator.meshes(generator.sample(n, seed)), n)
    raise ParameterError(f"`angularity`: {generated} has no angularity column, no grain files "
                         "and no generator.npz to rebuild its grains from")


# --------------------------------------------------------------------------------------------
# figures and report

EXAMPLE_KIND = "example-grain"


def example_grain(mesh: TriangleMesh, dataset, index: int = 0) -> dict:
    """The data of the radial-sampling figure for one grain: aligned mesh, B1 and B2 radii."""
    from .geometry import align
    from .radial import cast_radii
    from .sphere import constant_step

    aligned, _ = align(mesh)
    params = dataset.provenance["b1"]["params"]
    b1 = constant_step(int(params["n_theta"]), int(params["n_phi"])).directions
    return {"name": dataset.names[index], "vertices": aligned.vertices, "faces": aligned.faces,
            "b1_directions": b1, "b1_radii": cast_radii(aligned, b1).radii,
            "b2_radii": np.asarray(dataset.radii[index])}


def save_example(example: dict, path: Path) -> Path:
    from ._files import save_archive

    arrays = {k: v for k, v in example.items() if k != "name"}
    return save_archive(path, kind=EXAMPLE_KIND, format_version=1, arrays=arrays,
                        meta={"name": example["name"]})


def load_example(path: Path) -> dict | None:
    from ._files import load_archive

    if not path.is_file():
        return None
    arrays, meta, _ = load_archive(path, kind=EXAMPLE_KIND, max_version=1)
    return {**arrays, "name": meta.get("name", "")}


def _comparisons(dataset, *, seed: int, centered: bool):
    """The held-out check and the spherical-harmonics comparison of a dataset (analyze, report)."""
    from . import pod

    heldout = pod.heldout_study(dataset, rng=seed, centered=centered)
    # Least squares on M directions determines at most M coefficients: keep (L+1)^2 <= M/2.
    top = min(15, int(np.sqrt(len(dataset.directions) / 2)) - 1)
    return heldout, pod.harmonics_comparison(dataset, degrees=range(0, top + 1))


def _generated_sample(generator, *, count: int, seed: int, n_meshes: int):
    """Descriptors of ``count`` grains of ``generator``'s stream for ``seed`` (None when ``count``
    is 0) and meshes of the first ``n_meshes``.

    The stream is prefix-stable: the first ``n_meshes`` grains of a seed are the first
    ``n_meshes`` of the ``count`` described, and the grains ``grainshape generate --seed`` wrote.
    """
    from .geometry import radial_properties

    table = (radial_properties(generator.sample(count, seed).radii,
                               generator.model_.directions_).table() if count else None)
    meshes = generator.meshes(generator.sample(n_meshes, seed)) if n_meshes else []
    return table, meshes


def _mesh_files(folder: Path, n: int = 8) -> list[Path]:
    if not folder.is_dir():
        return []
    return sorted(p for p in folder.glob("*") if p.suffix.lower() in (".stl", ".obj", ".ply"))[:n]


def _recorded_seed(folder: Path, default: int) -> int:
    """The seed a ``grainshape generate`` folder recorded (its grainshape-config.toml)."""
    from ._config import CONFIG_NAME, read_config

    try:
        seed = read_config(folder / CONFIG_NAME, "generate").get("seed", default)
    except GrainshapeError:
        return default
    return seed if isinstance(seed, int) and not isinstance(seed, bool) else default


def _embedded_originals(folder: Path):
    """The original meshes of an analysis of the embedded stones (its config says
    ``embedded = true``, scale 1), else None."""
    from ._config import CONFIG_NAME, read_config

    try:
        config = read_config(folder / CONFIG_NAME, "analyze")
    except GrainshapeError:
        return None
    if config.get("embedded") is True and float(config.get("scale", 1.0)) == 1.0:
        from .datasets import stones

        return list(stones())
    return None


def with_angularity(table, meshes, n: int | None = None, *, progress=None) -> dict:
    """``table`` (a dict copy) with an ``angularity`` column: that of the first ``n`` of
    ``meshes`` (all: None), NaN for the other rows (KS tables and figures drop them and count
    the values used)."""
    from .geometry import angularity

    table = dict(table)
    meshes = list(meshes)
    rows = len(next(iter(table.values()))) if table else len(meshes)
    n = min(len(meshes) if n is None else int(n), len(meshes), rows)
    column = np.full(rows, np.nan)
    column[:n] = angularity(meshes[:n], progress=progress)
    table["angularity"] = column
    return table


def with_original_angularity(dataset, meshes):
    """``dataset`` with the angularity of its original ``meshes`` (same order) in its
    properties (the registry's opt-in descriptor, on the exact meshes)."""
    from dataclasses import replace

    from .geometry import descriptors

    values = descriptors(list(meshes), extra=("angularity",)).angularity
    return replace(dataset, properties={**dict(dataset.properties), "angularity": values})


def _original_table_with_angularity(table: dict, folder: Path | None) -> dict:
    """``table`` with the originals' angularity: its own column, else that of the analysis
    folder's radial_dataset.npz, else computed on the embedded stones when the folder is an
    analysis of them; a ParameterError saying how to get it otherwise."""
    if _has_values(table, "angularity"):
        return table
    if folder is not None and (folder / "radial_dataset.npz").is_file():
        from .radial import RadialDataset

        props = RadialDataset.load(folder / "radial_dataset.npz").properties
        if _has_values(props, "angularity"):
            return {**table, "angularity": np.asarray(props["angularity"], dtype=float)}
    originals = _embedded_originals(folder) if folder is not None else None
    if originals is not None and len(originals) == len(next(iter(table.values()))):
        return with_angularity(table, originals)
    raise ParameterError("`angularity`: the real grains' original meshes have no angularity "
                         "here; run `grainshape analyze --angularity` on the scans first")


def _has_values(table, key: str) -> bool:
    return key in table and np.count_nonzero(np.isfinite(np.asarray(table[key], float))) >= 2


def report(folder: str | os.PathLike, *, output: str | os.PathLike | None = None,
           generated: str | os.PathLike | None = None,
           figure_format: str = _d.REPORT["figure_format"], seed: int = _d.REPORT["seed"],
           count: int = _d.REPORT["count"], analysis: Analysis | None = None,
           generation: Generation | None = None, originals: Sequence | None = None,
           angularity: int = _d.REPORT["angularity"], dem: int = _d.REPORT["dem"],
           progress=None) -> Path:
    """Draw every figure of an analysis and write the self-contained HTML report
    (:func:`grainshape.report.study_report`).

    Figures go to ``folder/figures/<stem>.<figure_format>``; the report (default
    ``folder/report.html``) embeds them. The analysis is ``analysis`` (in memory) or else read
    from ``folder`` (its held-out and harmonics comparisons recomputed with ``seed``). The
    virtual grains are, in this order: ``generation`` (in memory: its properties, its generator,
    its grain files or else the first grains of its stream); the ``generated`` folder of a
    ``grainshape generate`` run (its properties.csv, generator.npz and grain files, or else the
    first grains of that generator's stream for the seed it recorded); or ``count`` grains of
    the folder's generator.npz (if any, else :func:`default_generator`) for ``seed``.

    The generated grains are compared with the real grains' original meshes first (exact
    descriptors), their radial meshes beside. ``originals`` are the original meshes (default:
    the embedded stones when the folder is an analysis of them, else none): with them the
    gallery shows the scans themselves and the DEM view (convex hulls reduced to 16, 32, 64
    vertices of the originals and of the first ``dem`` generated grains, written to
    ``dem_view.csv`` beside the report; 0: none) is drawn. ``angularity`` > 0 adds the
    angularity (docs/architecture.md) to the comparison, computed on the first ``angularity``
    generated grains and on every real grain (original meshes, unless the analysis has it in
    its properties, and radial meshes): about 0.05 - 0.3 s a grain.
    """
    from .generate import GrainGenerator
    from .io import load_grains
    from .pod import reconstruction_study
    from .report import study_report
    from .validate import read_property_csv

    seed = check_int(seed, "seed", low=0)
    angularity = check_int(angularity, "angularity", low=0)
    dem = check_int(dem, "dem", low=0)
    if figure_format not in ("png", "svg", "pdf"):
        raise ParameterError(f"`figure_format` must be png, svg or pdf, got {figure_format!r}")
    folder = Path(folder)
    if analysis is None:
        dataset, model = load_analysis(folder)
        study = reconstruction_study(dataset, model)
        heldout, harmonics = _comparisons(dataset, seed=seed, centered=model.centered)
        example = load_example(folder / "example_grain.npz")
    else:
        dataset, model, study = analysis.dataset, analysis.model, analysis.study
        heldout, harmonics, example = analysis.heldout, analysis.harmonics, analysis.example
    if generation is not None:
        gen_folder = Path(generated) if generated is not None else None
        generator, gen_table, gen_seed = generation.generator, generation.table, generation.seed
        label = f"{generation.count} grains, seed {gen_seed}" + (
            f" ({destination_of(gen_folder)})" if gen_folder is not None else "")
    elif generated is not None:
        gen_folder = Path(generated)
        gen_table = read_property_csv(_properties_file(gen_folder))
        saved = (gen_folder if gen_folder.is_dir() else gen_folder.parent) / "generator.npz"
        generator = (GrainGenerator.load(saved, model=model) if saved.is_file()
                     else default_generator(model, dataset))
        gen_seed = _recorded_seed(saved.parent, seed)
        label = destination_of(gen_folder)
    else:
        gen_folder = None
        saved = folder / "generator.npz"
        generator = (GrainGenerator.load(saved, model=model) if saved.is_file()
                     else default_generator(model, dataset))
        gen_seed = seed
        gen_table, _ = _generated_sample(generator, count=count, seed=seed, n_meshes=0)
        label = f"{count} grains, seed {seed}"
    files = _mesh_files(gen_folder) if gen_folder is not None else []
    gen_meshes = (load_grains(files).grains if files else
                  _generated_sample(generator, count=0, seed=gen_seed, n_meshes=8)[1])
    if originals is None and analysis is None:
        originals = _embedded_originals(folder)
    originals = list(originals) if originals is not None else []
    notes = (("The validation study of this folder is in validation.json.",)
             if (folder / "validation.json").is_file() else ())
    from .geometry import radial_properties
    from .radial import radial_mesh

    original_table = dict(dataset.properties)
    radial_table = radial_properties(dataset.radii, dataset.directions).table()
    # the first grains of the stream the generated table describes (its first rows)
    n_more = max(angularity, dem if originals else 0)
    more = (_generated_sample(generator, count=0, seed=gen_seed, n_meshes=n_more)[1]
            if n_more > (0 if files else len(gen_meshes)) else list(gen_meshes))
    if angularity:
        if not _has_values(original_table, "angularity"):
            original_table = (with_angularity(original_table, originals) if originals
                              else _original_table_with_angularity(original_table, None))
        radial_table = with_angularity(
            radial_table, [radial_mesh(r, dataset.directions) for r in dataset.radii])
        gen_table = with_angularity(gen_table, more, angularity)
        notes = (*notes, f"Angularity: every real grain (original and radial meshes), the "
                         f"first {min(angularity, len(more))} generated grains.")
    dem_result = None
    if dem and originals:
        from .validate import dem_view

        dem_result = dem_view(originals, more[:dem])
    elif dem:
        notes = (*notes, "No DEM view: the original meshes of the real grains are not "
                         "available.")
    from .report import Section, Table
    from .scan import scan_report_summary

    summary = scan_report_summary(folder)
    scans = None if summary is None else Section(summary.title, text=summary.text, tables=[
        Table(summary.columns, summary.rows, caption=summary.caption)])
    path = Path(output) if output else folder / "report.html"
    report_path = study_report(path, dataset=dataset, model=model, study=study, generator=generator,
                        generated_table=gen_table, generated_meshes=gen_meshes,
                        generated_label=label, heldout=heldout, harmonics=harmonics,
                        example=example, figure_folder=folder / "figures",
                        figure_format=figure_format, notes=notes,
                        sections_after_real=() if scans is None else (scans,),
                        settings={"folder": destination_of(folder),
                                  "angularity": angularity, "dem": dem if originals else 0},
                        original_meshes=originals, original_table=original_table,
                        radial_table=radial_table, dem=dem_result, progress=progress)
    if dem_result is not None:
        dem_result.to_csv(report_path.parent / "dem_view.csv")
    return report_path


# --------------------------------------------------------------------------------------------
# demo


@dataclass(frozen=True)
class Demo:
    """Result of :func:`demo`.

    Attributes
    ----------
    analysis : Analysis
    generation : Generation
    validation : ValidationReport
    report : Path
    tables : list of (title, headers, rows)
        The generator's printable tables (the analysis prints its own).
    files : dict of str to Path
    """

    analysis: Analysis
    generation: Generation
    validation: object
    report: Path
    tables: list
    files: dict


def demo(output: str | os.PathLike, *, directions: int = _d.DEMO["directions"],
         path: str = _d.DEMO["path"], centered: bool = _d.DEMO["centered"],
         count: int = _d.DEMO["count"], seed: int = _d.DEMO["seed"], fmt: str = _d.DEMO["fmt"],
         max_vertices: int | None = None, options: dict | None = None,
         sizes: Sequence[int] | None = None, jobs: int = _d.DEMO["jobs"],
         scheduler: str | None = None, figure_format: str = _d.DEMO["figure_format"],
         angularity: int = _d.DEMO["angularity"], dem: int = _d.DEMO["dem"],
         progress: Callable[[str], Progress] | None = None) -> Demo:
    """The whole method on the embedded 132 stones, into one folder.

    ``output`` receives the analysis files (see the module table), ``generated/`` the ``count``
    generated grains (``properties.csv``, ``generator.npz``, and grain files unless ``fmt`` is
    ``none``), ``validation.json``/``.csv`` (the validation study: sets of ``sizes`` grains,
    held-out check, dependence, generator variants), ``figures/`` and ``report.html`` (with
    the embedded stones' original meshes: the gallery of the scans and the DEM view of the
    first ``dem`` generated grains, ``dem_view.csv``). ``angularity`` > 0 adds the angularity
    to the comparisons, on the first ``angularity`` grains of each generated set (see
    :func:`report`). ``progress`` maps a step name to a progress wrapper (or None).
    """
    from .datasets import stones
    from .validate import DEFAULT_SIZES, validation_study

    def bar(step):
        return progress(step) if progress is not None else None

    output = ensure_output_dir(output)
    meshes = stones()
    check_study_sizes(sizes, directions)
    analysis = analyze(meshes, directions=directions, path=path, centered=centered, seed=seed,
                       jobs=jobs, scheduler=scheduler, angularity=bool(angularity),
                       progress=bar("sampling"))
    files = write_analysis(analysis, output)
    generation = generate(output / "model.npz", count=count, seed=seed, output=output / "generated",
                          fmt=fmt, max_vertices=max_vertices, options=options, jobs=jobs,
                          scheduler=scheduler, progress=bar("generating"))
    files.update({f"generated/{k}": v for k, v in generation.files.items()})
    study_options = dict(options or {})
    validation = validation_study(analysis.dataset, analysis.model,
                                  sizes=tuple(sizes or DEFAULT_SIZES), rng=seed,
                                  copula=study_options.pop("copula", "gaussian"),
                                  marginal=study_options.pop("marginal", "exact"),
                                  n_modes=study_options.pop("n_modes", None),
                                  generator_options=study_options, angularity=angularity,
                                  progress=bar("validating"))
    validation.to_json(output / "validation.json")
    validation.to_csv(output / "validation.csv")
    files["validation.json"] = output / "validation.json"
    files["validation.csv"] = output / "validation.csv"
    report_path = report(output, generated=output / "generated", figure_format=figure_format,
                         seed=seed, analysis=analysis, generation=generation, originals=meshes,
                         angularity=angularity, dem=dem, progress=bar("figures"))
    files[f"figures/ ({figure_format})"] = output / "figures"
    if dem:
        files["dem_view.csv"] = output / "dem_view.csv"
    files["report.html"] = report_path
    tables = [("Generated grains: shape descriptors of the "
               f"{generation.count} grains (rejection rate {100 * generation.rejection_rate:.2f} %)",
               ("descriptor", "median", "min", "max"), property_summary(generation.table))]
    tables.extend(validation.summary_tables())
    return Demo(analysis=analysis, generation=generation, validation=validation,
                report=report_path, tables=tables, files=files)
