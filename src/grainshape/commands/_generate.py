"""``grainshape generate``: a shape model or generator -> virtual grains, written."""

from __future__ import annotations

import os
from collections.abc import Callable, Iterable
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np

from .. import _defaults as _d
from .._files import ensure_output_dir
from .._params import check_int
from ..errors import ParameterError
from . import _layout as layout
from ._export import export_meshes
from ._guards import check_disk, check_memory

__all__ = ["Generation", "generate", "open_model_generator", "default_generator",
           "preset_generator", "preset_of", "auto_selection", "generated_properties",
           "generated_sample"]

Progress = Callable[[Iterable], Iterable] | None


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
    preset : Preset or None
        The preset the generator's options came from (its notes: what it could not apply).
    """

    count: int
    table: dict
    names: list
    rejection_rate: float
    files: dict
    reduction: object = None
    generator: object = None
    seed: int = 0
    preset: object = None


def auto_selection(dataset, *, rng=0):
    """``--preset auto``: :func:`grainshape.validate.select_generator` on the analysed grains
    of ``dataset`` (a held-out third, or half of few grains), refused at once below 6 grains."""
    from ..validate import select_generator

    n = len(dataset.radii)
    if n < 6:
        raise ParameterError(f"`preset` auto scores candidates on two held-out folds of at least "
                             f"3 grains: it needs 6 analysed grains, got {n}; name another "
                             "preset", parameter="preset")
    folds = max(2, min(3, n // 3))
    return select_generator(dataset, folds=folds, rng=rng)


def preset_of(model_path: str | os.PathLike, *, preset: str = _d.GENERATE["preset"],
              options: dict | None = None, rng=0):
    """The generator options of a command for ``model_path`` (an analysis folder, a model or a
    generator file): :func:`grainshape.generate.resolve_preset` of ``preset`` with the
    ``options`` given explicitly, the calibration left out on a model of too few grains (its
    notes name the file); ``auto`` chosen on the folder's analysed grains. A saved generator
    keeps its own settings: only the explicit ``options`` are handed on (it refuses them)."""
    from .._files import archive_kind
    from ..generate import Preset, resolve_preset

    path = layout.find_model_file(model_path)
    if archive_kind(path, what="grain generator or shape model") == "grain-generator":
        return Preset(name="saved generator", options=dict(options or {}))

    def select():
        dataset = layout.load_dataset(model_path)
        if dataset is None:
            where = layout.folder_of(model_path) / layout.RADIAL_DATASET
            raise ParameterError(f"`preset` auto: {where} is missing; give the analysis folder "
                                 f"(its {layout.RADIAL_DATASET} holds the original grains' "
                                 "descriptors the choice is validated against)",
                                 parameter="preset")
        return auto_selection(dataset, rng=rng)

    choice = resolve_preset(preset, explicit=options, n_grains=layout.model_grains(path),
                            select=select)
    return replace(choice, notes=tuple(f"{path}: {note}" for note in choice.notes))


def open_model_generator(model_path: str | os.PathLike, options: dict | None = None):
    """The generator of ``model_path`` (an analysis folder, a model or a generator file) with
    exactly these ``options`` (see :func:`preset_of` for a preset's); a calibrated one
    (``calibrate``) is fitted on the analysed grains' exact descriptors (``radial_dataset.npz``
    of the analysis folder), or on its training grains' radial meshes when the folder has
    none."""
    from ..generate import open_generator

    options = dict(options or {})
    reference = None
    dataset = layout.load_dataset(model_path) if options.get("calibrate") else None
    if dataset is not None:
        reference = {k: np.asarray(v) for k, v in dataset.properties.items()}
    return open_generator(layout.find_model_file(model_path), reference=reference, **options)


def preset_generator(model, dataset=None, *, preset: str = _d.GENERATE["preset"],
                     options: dict | None = None, rng=0):
    """``(generator, Preset)``: the generator of ``preset`` (and explicit ``options``) fitted
    on ``model``, calibrated on the exact descriptors of ``dataset.properties`` (the analysed
    scans) when it has them, else on the training grains' radial meshes; without the
    calibration on a model of fewer grains than it needs, as ``grainshape generate`` does;
    ``auto`` chosen on ``dataset``."""
    from ..generate import GrainGenerator, resolve_preset
    from ..generate._generator import calibrate_names

    def select():
        if dataset is None:
            raise ParameterError("`preset` auto needs the analysed grains (`dataset`)",
                                 parameter="preset")
        return auto_selection(dataset, rng=rng)

    choice = resolve_preset(preset, explicit=options,
                            n_grains=int(np.shape(model.coefficients_)[0]), select=select)
    names = calibrate_names(choice.options.get("calibrate")) or ()
    props = dict(getattr(dataset, "properties", None) or {})
    reference = props if names and all(k in props for k in names) else None
    return GrainGenerator(**choice.options).fit(model, reference=reference), choice


def default_generator(model, dataset=None):
    """The generator every command uses when none is named: the default preset
    (:data:`grainshape.generate.DEFAULT_PRESET`, ``calibrated``) of :func:`preset_generator`."""
    return preset_generator(model, dataset)[0]


def generated_properties(generator, generated, *, properties: str = _d.GENERATE["properties"]
                         ) -> dict[str, np.ndarray]:
    """The properties-table columns of a batch of generated grains.

    ``properties="basic"`` computes only the descriptors that need neither principal frames nor
    convex hulls (volume, area, mean radius, equivalent diameter, sphericity); the other columns
    are NaN. Convexity costs one convex hull per grain (about 1 ms), which dominates for 10^6 grains.
    """
    from ..geometry import property_columns, radial_properties

    if properties not in ("all", "basic"):
        raise ParameterError(f"`properties` must be 'all' or 'basic', got {properties!r}")
    table = radial_properties(generated.radii, generator.model_.directions_,
                              descriptors=properties,
                              hull_volume=getattr(generated, "hull_volume", None)).table()
    n = len(generated.radii)
    out = {k: np.asarray(table[k], dtype=np.float64) if k in table else np.full(n, np.nan)
           for k in property_columns()}
    out["non_star_fraction"] = np.zeros(n)  # radial meshes: star-shaped by construction
    return out


def _generate_chunk(chunk, *, generator, fmt: str, folder: Path | None,
                    max_vertices: int | None, convex: bool, properties: str):
    """One chunk of :func:`generate`: draw, measure, and write or return the meshes."""
    from .. import export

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
             convex: bool = False, preset: str = _d.GENERATE["preset"], options: dict | None = None,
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
    The generator of a shape model is that of ``preset`` (default ``calibrated``, as on the
    command line: :func:`grainshape.generate.resolve_preset`) with ``options``, explicit
    :class:`~grainshape.generate.GrainGenerator` options (``copula``, ``marginal``,
    ``n_modes``, ``energy``, ``normalize``, ``transform``, ``calibrate``) that win over the
    preset's; ``preset="paper"`` is the published method. A saved generator keeps its own. ``properties="basic"``
    leaves out the descriptors that need frames or hulls (see :func:`generated_properties`).
    """
    from functools import partial

    from .. import export
    from ..generate import stream_blocks
    from ..geometry import property_columns
    from ..parallel import map_grains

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
    if fmt == "none" and (max_vertices is not None or convex):
        name = "max_vertices" if max_vertices is not None else "convex"
        raise ParameterError(f"`{name}` does not apply to `fmt`='none': no grain file is "
                             "written", parameter=name, mentions={"fmt": "none"})
    if fmt in ("yade", "lmgc90") and count > 100_000:
        raise ParameterError(f"`count` of {count} grains in one {fmt} scene is beyond what a "
                             "polyhedral DEM run takes; write fewer or use `fmt`='none'",
                             mentions={"fmt": "none"})
    choice = preset_of(model_path, preset=preset, options=options, rng=seed)
    generator = open_model_generator(model_path, choice.options)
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
        export.write_properties_csv(table, names, folder / layout.PROPERTIES, columns=columns)
        files[layout.PROPERTIES] = folder / layout.PROPERTIES
        generator.save(folder / layout.GENERATOR)
        files[layout.GENERATOR] = folder / layout.GENERATOR
    except BaseException:
        if fmt in ("stl", "obj", "ply"):  # no half-written set: remove this run's grain files
            for path in folder.glob(f"grain_*.{fmt}"):  # those written, not all `count` names
                index = path.stem[len("grain_"):]
                if index.isdigit() and int(index) < count:
                    path.unlink(missing_ok=True)
        raise
    return Generation(count=count, table=table, names=names,
                      rejection_rate=1.0 - count / drawn, files=files, reduction=reduction,
                      generator=generator, seed=seed, preset=choice)


def generated_sample(generator, *, count: int, seed: int, n_meshes: int):
    """Descriptors of ``count`` grains of ``generator``'s stream for ``seed`` (None when ``count``
    is 0) and meshes of the first ``n_meshes``.

    The stream is prefix-stable: the first ``n_meshes`` grains of a seed are the first
    ``n_meshes`` of the ``count`` described, and the grains ``grainshape generate --seed`` wrote.
    """
    from ..geometry import radial_properties

    table = (radial_properties(generator.sample(count, seed).radii,
                               generator.model_.directions_).table() if count else None)
    meshes = generator.meshes(generator.sample(n_meshes, seed)) if n_meshes else []
    return table, meshes
