"""The opt-in angularity descriptor added to the tables that validate and report compare."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from .. import _defaults as _d
from ..errors import ParameterError
from . import _layout as layout

__all__ = ["with_angularity", "with_original_angularity", "original_table_with_angularity",
           "generated_with_angularity", "has_values"]


def with_angularity(table, meshes, n: int | None = None, *, progress=None) -> dict:
    """``table`` (a dict copy) with an ``angularity`` column: that of the first ``n`` of
    ``meshes`` (all: None), NaN for the other rows (KS tables and figures drop them and count
    the values used)."""
    from ..geometry import angularity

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

    from ..geometry import descriptors

    values = descriptors(list(meshes), extra=("angularity",)).angularity
    return replace(dataset, properties={**dict(dataset.properties), "angularity": values})


def original_table_with_angularity(table: dict, folder: Path | None) -> dict:
    """``table`` with the originals' angularity: its own column, else that of the analysis
    folder's radial_dataset.npz, else computed on the embedded stones when the folder is an
    analysis of them; a ParameterError saying how to get it otherwise."""
    if has_values(table, "angularity"):
        return table
    dataset = layout.load_dataset(folder) if folder is not None else None
    if dataset is not None:
        props = dataset.properties
        if has_values(props, "angularity"):
            return {**table, "angularity": np.asarray(props["angularity"], dtype=float)}
    originals = layout.embedded_originals(folder) if folder is not None else None
    if originals is not None and len(originals) == len(next(iter(table.values()))):
        return with_angularity(table, originals)
    raise ParameterError("`angularity`: the real grains' original meshes have no angularity "
                         "here; run `grainshape analyze --angularity` on the scans first")


def has_values(table, key: str) -> bool:
    """Whether ``table`` has at least two finite values of ``key``."""
    return key in table and np.count_nonzero(np.isfinite(np.asarray(table[key], float))) >= 2


def generated_with_angularity(table: dict, generated: Path, n: int) -> dict:
    """The generated set's table with the angularity of its first ``n`` grains: its own
    column, else its grain files, else its generator's stream for the recorded seed."""
    if has_values(table, "angularity"):
        return table
    n = min(n, len(next(iter(table.values()))))          # no more than the set has
    folder = layout.folder_of(generated)
    files = layout.mesh_files(folder, n)
    if files:
        from ..io import load_grains

        return with_angularity(table, load_grains(files).grains, n)
    if (folder / layout.GENERATOR).is_file():
        from ..generate import GrainGenerator

        generator = GrainGenerator.load(folder / layout.GENERATOR)
        seed = layout.recorded_seed(folder, _d.GENERATE["seed"])
        return with_angularity(table, generator.meshes(generator.sample(n, seed)), n)
    raise ParameterError(f"`angularity`: {generated} has no angularity column, no grain files "
                         f"and no {layout.GENERATOR} to rebuild its grains from")
