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

from ._files import atomic_write, ensure_output_dir
from .errors import GrainReadError, ModelFileError, ParameterError
from .mesh import TriangleMesh

__all__ = [
    "Analysis",
    "analyze",
    "write_analysis",
    "load_analysis",
    "property_summary",
    "PROPERTY_COLUMNS",
    "SUMMARY_DESCRIPTORS",
    "Generation",
    "generate",
    "read_properties_csv",
]

#: Columns of every properties.csv (after ``name``), real or generated grains alike.
PROPERTY_COLUMNS = ("volume", "area", "mean_radius", "equivalent_diameter", "elongation",
                    "flatness", "sphericity", "convexity", "non_star_fraction", "L", "I", "S")
#: Descriptors of the printed summary table.
SUMMARY_DESCRIPTORS = ("volume", "area", "mean_radius", "elongation", "flatness", "sphericity",
                       "convexity")
DEFAULT_THRESHOLDS = (0.001, 0.01, 0.05, 0.10, 0.15)

Progress = Callable[[Iterable], Iterable] | None


def _check_int(value, name: str, low: int, high: int | None = None) -> int:
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)):
        raise ParameterError(f"`{name}` must be an integer, got {value!r}")
    if value < low or (high is not None and value > high):
        bound = f">= {low}" if high is None else f"between {low} and {high}"
        raise ParameterError(f"`{name}` must be {bound}, got {value}")
    return int(value)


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
    """

    dataset: object
    model: object
    study: object
    heldout: object = None
    harmonics: object = None
    failures: tuple = ()
    settings: dict = field(default_factory=dict)


def _sample_meshes(meshes, *, directions, path, jobs, scheduler, progress):
    from . import radial

    if jobs <= 1 and scheduler is None:
        return radial.build_dataset(meshes, directions=directions, path=path, progress=progress)
    from functools import partial

    from .parallel import map_grains

    # One dataset per grain in worker processes, concatenated in input order: identical to the
    # serial run since each grain's radial function depends on that grain alone.
    parts = map_grains(partial(_dataset_of_one, directions=directions, path=path), list(meshes),
                       jobs=max(jobs, 1), scheduler=scheduler, progress=progress)
    return radial.RadialDataset.concatenate(parts)


def _dataset_of_one(mesh, *, directions, path):
    from . import radial

    return radial.build_dataset([mesh], directions=directions, path=path)


def analyze(meshes: Sequence[TriangleMesh], *, directions: int = 500, path: str = "two-stage",
            centered: bool = True, thresholds: Sequence[float] = DEFAULT_THRESHOLDS,
            compare: bool = True, seed: int = 0, jobs: int = 1, scheduler: str | None = None,
            failures: Sequence = (), progress: Progress = None) -> Analysis:
    """Characterize a set of real grains: radial dataset, POD shape model and its validation.

    Parameters
    ----------
    meshes : sequence of TriangleMesh
        Closed grain meshes (at least 3).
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
    failures : sequence of LoadFailure
        Unreadable inputs, carried into the result.
    progress : callable, optional
        Wraps the per-grain loop (a progress bar).
    """
    from . import pod

    meshes = list(meshes)
    if len(meshes) < 3:
        raise ParameterError(f"the shape model needs at least 3 grains, got {len(meshes)}")
    directions = _check_int(directions, "directions", 4)
    jobs = _check_int(jobs, "jobs", 1)
    if path not in ("two-stage", "direct"):
        raise ParameterError(f"`path` must be 'two-stage' or 'direct', got {path!r}")
    dataset = _sample_meshes(meshes, directions=directions, path=path, jobs=jobs,
                             scheduler=scheduler, progress=progress)
    model = pod.ShapeModel(centered=centered).fit(dataset)
    study = pod.reconstruction_study(dataset, model, thresholds=tuple(thresholds))
    heldout = harmonics = None
    if compare:
        heldout = pod.heldout_study(dataset, rng=seed, centered=centered)
        harmonics = pod.harmonics_comparison(dataset)
    settings = {"directions": directions, "path": path, "centered": centered,
                "thresholds": [float(t) for t in thresholds], "seed": seed}
    return Analysis(dataset=dataset, model=model, study=study, heldout=heldout,
                    harmonics=harmonics, failures=tuple(failures), settings=settings)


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
    analysis.model.save(folder / "model.npz")
    out["model.npz"] = folder / "model.npz"
    analysis.study.write_energy_csv(folder / "energy.csv")
    out["energy.csv"] = folder / "energy.csv"
    analysis.study.write_reconstruction_csv(folder / "reconstruction.csv")
    out["reconstruction.csv"] = folder / "reconstruction.csv"
    _write_json(analysis.study.to_dict(), folder / "reconstruction.json")
    out["reconstruction.json"] = folder / "reconstruction.json"
    if analysis.heldout is not None:
        analysis.heldout.write_csv(folder / "heldout.csv")
        out["heldout.csv"] = folder / "heldout.csv"
    if analysis.harmonics is not None:
        analysis.harmonics.write_csv(folder / "harmonics.csv")
        out["harmonics.csv"] = folder / "harmonics.csv"
    failures_path = folder / "failures.csv"
    if analysis.failures:
        out["failures.csv"] = write_failures_csv(analysis.failures, failures_path)
    elif failures_path.exists():
        failures_path.unlink()  # stale from an earlier run into the same folder
    return {k: Path(v) for k, v in out.items()}


def _write_json(data, path: Path) -> Path:
    import json

    def default(obj):
        if isinstance(obj, np.ndarray):
            return obj.tolist()
        if isinstance(obj, np.generic):
            return obj.item()
        if isinstance(obj, Path):
            return os.fspath(obj)
        raise TypeError(f"cannot write {type(obj).__name__} as JSON")

    text = json.dumps(data, indent=2, default=default, allow_nan=True)
    with atomic_write(path) as handle:
        handle.write(text + "\n")
    return path


def load_analysis(folder: str | os.PathLike):
    """The (dataset, model) of an analysis folder; a clear error when they are missing."""
    from .pod import ShapeModel
    from .radial import RadialDataset

    folder = Path(folder)
    if not folder.is_dir():
        raise ModelFileError(folder, "is not an analysis folder (no such folder)")
    for name in ("radial_dataset.npz", "model.npz"):
        if not (folder / name).is_file():
            raise ModelFileError(folder, f"is not an analysis folder: {name} is missing "
                                         "(run `grainshape analyze` into it first)")
    return RadialDataset.load(folder / "radial_dataset.npz"), ShapeModel.load(folder / "model.npz")


def property_summary(table: dict[str, np.ndarray],
                     descriptors: Sequence[str] = SUMMARY_DESCRIPTORS) -> list[tuple]:
    """Rows ``(descriptor, median, min, max)`` of a per-grain properties table."""
    rows = []
    for key in descriptors:
        values = np.asarray(table[key], dtype=np.float64)
        values = values[np.isfinite(values)]
        if values.size == 0:
            rows.append((key, float("nan"), float("nan"), float("nan")))
        else:
            rows.append((key, float(np.median(values)), float(values.min()), float(values.max())))
    return rows


def read_properties_csv(path: str | os.PathLike) -> tuple[list[str], dict[str, np.ndarray]]:
    """Read a properties.csv written by grainshape: ``(names, {column: (G,) float array})``."""
    path = Path(path)
    try:
        with open(path, newline="", encoding="utf-8") as handle:
            rows = list(csv.reader(handle))
    except FileNotFoundError as exc:
        raise GrainReadError(path, "no such file") from exc
    except (OSError, UnicodeDecodeError) as exc:
        raise GrainReadError(path, f"cannot be read ({exc})") from exc
    if len(rows) < 2:
        raise GrainReadError(path, "is empty: expected a header and one row per grain")
    header, body = rows[0], rows[1:]
    if not header or header[0] != "name":
        raise GrainReadError(path, "is not a grainshape properties table (first column is not "
                                   f"'name', got {header[:1]})")
    missing = [c for c in ("volume", "area", "mean_radius") if c not in header]
    if missing:
        raise GrainReadError(path, f"lacks the columns {missing}")
    names = [r[0] for r in body]
    table = {}
    for j, key in enumerate(header[1:], start=1):
        try:
            table[key] = np.array([float(r[j]) for r in body], dtype=np.float64)
        except (ValueError, IndexError) as exc:
            raise GrainReadError(path, f"column {key!r} has a value that is not a number "
                                       f"({exc})") from exc
    return names, table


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
        Properties of the generated grains (columns of :data:`PROPERTY_COLUMNS`).
    names : list of str
    rejection_rate : float
        Share of drawn candidates rejected for radii under the floor.
    files : dict of str to Path
        What was written.
    reduction : object or None
        The export's report of the volume and shape change (convex hulls, vertex reduction).
    """

    count: int
    table: dict
    names: list
    rejection_rate: float
    files: dict
    reduction: object = None


def find_model_file(path: str | os.PathLike) -> Path:
    """``path`` itself, or the generator.npz / model.npz inside an analysis folder."""
    path = Path(path)
    if path.is_dir():
        for name in ("generator.npz", "model.npz"):
            if (path / name).is_file():
                return path / name
        raise ModelFileError(path, "holds neither generator.npz nor model.npz")
    return path


def generated_properties(generator, generated) -> dict[str, np.ndarray]:
    """The properties-table columns of a batch of generated grains."""
    from .geometry import radial_properties

    table = radial_properties(generated.radii, generator.model.directions_).table()
    out = {k: np.asarray(table[k], dtype=np.float64) for k in PROPERTY_COLUMNS if k in table}
    out["non_star_fraction"] = np.zeros(len(generated.radii))  # radial meshes: star by construction
    return {k: out[k] for k in PROPERTY_COLUMNS}


def generate(model_path: str | os.PathLike, *, count: int, seed: int = 0,
             output: str | os.PathLike, fmt: str = "stl", max_vertices: int | None = None,
             convex: bool = False, copula: str | None = None, marginal: str | None = None,
             n_modes: int | None = None, chunk: int = 10_000, progress: Progress = None) -> Generation:
    """Generate ``count`` virtual grains from a saved model or generator and write them.

    Grains are drawn in chunks of ``chunk`` (bounded memory for 10^6 grains); the properties table
    streams to ``output/properties.csv``. Mesh formats write one file per grain
    (``stl``/``obj``/``ply``), ``yade`` one ``ymport.textPolyhedra`` file and a deposition script,
    ``lmgc90`` one file per grain with an index and a loader, ``none`` the properties only.
    """
    from . import export
    from .generate import open_generator

    count = _check_int(count, "count", 1)
    chunk = _check_int(chunk, "chunk", 1)
    if fmt not in ("stl", "obj", "ply", "yade", "lmgc90", "none"):
        raise ParameterError(f"`fmt` must be one of stl, obj, ply, yade, lmgc90, none, got {fmt!r}")
    if max_vertices is not None:
        max_vertices = _check_int(max_vertices, "max_vertices", 4)
    if fmt in ("yade", "lmgc90") and count > 100_000:
        raise ParameterError(f"`count` of {count} grains in one {fmt} scene is beyond what a "
                             "polyhedral DEM run takes; write fewer or use --format none")
    options = {k: v for k, v in (("copula", copula), ("marginal", marginal),
                                 ("n_modes", n_modes)) if v is not None}
    model_file = find_model_file(model_path)
    generator = open_generator(model_file, **options)
    folder = ensure_output_dir(output)
    files: dict[str, Path] = {}
    names: list[str] = []
    columns: dict[str, list[np.ndarray]] = {k: [] for k in PROPERTY_COLUMNS}
    keep_meshes = fmt in ("yade", "lmgc90")
    meshes_all: list[TriangleMesh] = []
    rejection = 0.0
    written: list[Path] = []
    stream = generator.sample_iter(count, np.random.default_rng(seed), chunk=chunk)
    if progress is not None:
        stream = progress(stream, total=-(-count // chunk))
    try:
        for batch in stream:
            rejection = batch.rejection_rate
            names.extend(batch.names)
            table = generated_properties(generator, batch)
            for k in PROPERTY_COLUMNS:
                columns[k].append(table[k])
            if fmt == "none":
                continue
            meshes = generator.meshes(batch)
            if fmt in ("stl", "obj", "ply"):
                if max_vertices is not None or convex:
                    meshes, _ = export.prepare_polyhedra(meshes, convex=convex,
                                                         max_vertices=max_vertices)
                written.extend(export.write_meshes(meshes, folder, fmt))
            else:
                meshes_all.extend(meshes)
        reduction = None
        if fmt == "yade":
            files["grains_yade.txt"] = export.write_yade(
                meshes_all, folder / "grains_yade.txt", convex=True, max_vertices=max_vertices,
                report=folder / "polyhedra_report.csv")
            files["deposit_yade.py"] = export.write_yade_script(folder / "deposit_yade.py",
                                                                files["grains_yade.txt"])
        elif fmt == "lmgc90":
            files["lmgc90"] = export.write_lmgc90(meshes_all, folder / "lmgc90", convex=True,
                                                  max_vertices=max_vertices)
        full = {k: np.concatenate(v) for k, v in columns.items()}
        export.write_properties_csv(full, names, folder / "properties.csv",
                                    columns=PROPERTY_COLUMNS)
        files["properties.csv"] = folder / "properties.csv"
        generator.save(folder / "generator.npz")
        files["generator.npz"] = folder / "generator.npz"
    except BaseException:
        for p in written:  # no half-written set of grain files
            p.unlink(missing_ok=True)
        raise
    if written:
        files[f"{len(written)} {fmt} files"] = folder
    return Generation(count=count, table=full, names=names, rejection_rate=float(rejection),
                      files=files, reduction=reduction)
