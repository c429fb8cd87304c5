"""The layout of a result folder: its file names (:mod:`grainshape._result_files`, where the
table of every file is) and its readers."""

from __future__ import annotations

import csv
import os
from collections.abc import Sequence
from pathlib import Path

from .._files import atomic_write

# the file names, read by every command as ``layout.NAME``
from .._result_files import (  # noqa: F401
    DEM_VIEW,
    ENERGY,
    EXAMPLE,
    FAILURES,
    FIGURES,
    GENERATED,
    GENERATOR,
    GRADING,
    HARMONICS,
    HELDOUT,
    INDICES,
    LMGC90,
    MODEL,
    POLYHEDRA_REPORT,
    PROPERTIES,
    RADIAL_DATASET,
    RECONSTRUCTION,
    RECONSTRUCTION_JSON,
    RECONSTRUCTION_ORIGINAL,
    REPORT,
    SCAN_REPORT,
    SIEVE_SIZES,
    VALIDATION_CSV,
    VALIDATION_JSON,
    YADE_GRAINS,
    YADE_SCRIPT,
)
from ..errors import GrainshapeError, ModelFileError

#: Grain files that :func:`mesh_files` lists in a result folder.
MESH_SUFFIXES = (".stl", ".obj", ".ply")


def folder_of(path: str | os.PathLike) -> Path:
    """The result folder ``path`` is (a folder) or is in (a file of it)."""
    path = Path(path)
    return path if path.is_dir() else path.parent


def load_dataset(folder: str | os.PathLike):
    """The RadialDataset of an analysis folder (or of the folder of one of its files), None
    when it has none."""
    path = folder_of(folder) / RADIAL_DATASET
    if not path.is_file():
        return None
    from ..radial import RadialDataset

    return RadialDataset.load(path)


def write_failures_csv(failures: Sequence, path: str | os.PathLike) -> Path:
    """Write ``path, problem`` rows of unreadable inputs."""
    path = Path(path)
    with atomic_write(path) as handle:
        writer = csv.writer(handle)
        writer.writerow(["path", "problem"])
        for failure in failures:
            writer.writerow([os.fspath(failure.path), failure.message])
    return path


def load_analysis(folder: str | os.PathLike):
    """The (dataset, model) of an analysis folder; a clear error when they are missing."""
    from ..pod import ShapeModel
    from ..radial import RadialDataset

    folder = Path(folder)
    if not folder.is_dir():
        raise ModelFileError(folder, "is not an analysis folder (no such folder)")
    for name in (RADIAL_DATASET, MODEL):
        if not (folder / name).is_file():
            raise ModelFileError(folder, skipped_model(folder) or (
                f"is not an analysis folder: {name} is missing (run `grainshape analyze` into "
                "it first)"))
    return RadialDataset.load(folder / RADIAL_DATASET), ShapeModel.load(folder / MODEL)


def find_model_file(path: str | os.PathLike) -> Path:
    """``path`` itself, or the generator.npz / model.npz inside an analysis folder."""
    path = Path(path)
    if path.is_dir():
        for name in (GENERATOR, MODEL):
            if (path / name).is_file():
                return path / name
        raise ModelFileError(path, skipped_model(path) or f"holds neither {GENERATOR} nor {MODEL}")
    return path


def model_grains(path: str | os.PathLike) -> int:
    """The number of grains a shape-model file was fitted on."""
    from ..pod import ShapeModel

    return int(ShapeModel.load(path).coefficients_.shape[0])


def skipped_model(folder: Path) -> str:
    """Why an analysis folder has no model, from its manifest ("" if it does not say)."""
    from .._files import read_manifest

    manifest = read_manifest(folder) or {}
    for note in manifest.get("notes") or ():
        if isinstance(note, str) and note.startswith("no shape model"):
            return f"is an analysis without a shape model ({note})"
    return ""


def unit_of_result(path: str | os.PathLike) -> str:
    """The length unit of a result folder (or of the folder of a properties.csv), "" if unknown.

    Read from its radial_dataset.npz, model.npz or generator.npz; files that cannot be read
    give "" (the comparison then goes on without a unit check).
    """
    from .._files import load_archive

    folder = Path(path)
    if not folder.is_dir():
        folder = folder.parent
    for name, kind in ((RADIAL_DATASET, "radial-dataset"), (MODEL, "shape-model")):
        if (folder / name).is_file():
            try:
                _, meta, _ = load_archive(folder / name, kind=kind, max_version=99)
            except GrainshapeError:
                continue
            return str(meta.get("unit") or "")
    if (folder / GENERATOR).is_file():
        from ..generate import GrainGenerator

        try:
            return str(GrainGenerator.load(folder / GENERATOR).model_.unit_ or "")
        except GrainshapeError:
            return ""
    return ""


def properties_file(path: Path) -> Path:
    """``path`` itself, or the properties.csv of a result folder."""
    return path / PROPERTIES if path.is_dir() else path


EXAMPLE_KIND = "example-grain"


def save_example(example: dict, path: Path) -> Path:
    from .._files import save_archive

    arrays = {k: v for k, v in example.items() if k != "name"}
    return save_archive(path, kind=EXAMPLE_KIND, format_version=1, arrays=arrays,
                        meta={"name": example["name"]})


def load_example(path: Path) -> dict | None:
    from .._files import load_archive

    if not path.is_file():
        return None
    arrays, meta, _ = load_archive(path, kind=EXAMPLE_KIND, max_version=1)
    return {**arrays, "name": meta.get("name", "")}


def mesh_files(folder: Path, n: int = 8) -> list[Path]:
    """The first ``n`` grain files (by name) of a result folder."""
    if not folder.is_dir():
        return []
    return sorted(p for p in folder.glob("*") if p.suffix.lower() in MESH_SUFFIXES)[:n]


def recorded_seed(folder: Path, default: int) -> int:
    """The seed a ``grainshape generate`` folder recorded (its grainshape-config.toml)."""
    from .._config import CONFIG_NAME, read_config

    try:
        seed = read_config(folder / CONFIG_NAME, "generate").get("seed", default)
    except GrainshapeError:
        return default
    return seed if isinstance(seed, int) and not isinstance(seed, bool) else default


def embedded_originals(folder: Path):
    """The original meshes of an analysis of the embedded stones (its config says
    ``embedded = true``, scale 1), else None."""
    from .._config import CONFIG_NAME, read_config

    try:
        config = read_config(folder / CONFIG_NAME, "analyze")
    except GrainshapeError:
        return None
    if config.get("embedded") is True and float(config.get("scale", 1.0)) == 1.0:
        from ..datasets import stones

        return list(stones())
    return None
