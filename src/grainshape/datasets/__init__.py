"""The embedded dataset: 132 natural stones (closed triangle meshes, unit cm).

A compact, lossless copy of the OBJ files of Wang, dos Santos & Beyer (2025), MIT licence; see
:func:`citation`, :func:`license_text` and ``data/PROVENANCE.md`` beside the data file. It is the
stand-in for the (non-public) SNCF ballast grains of the method: a real sample of about the same
size to characterize, model and regenerate.

* :func:`stones` -> list of 132 checked :class:`~grainshape.mesh.TriangleMesh` (cached).
* :func:`write_stones` writes them as OBJ files.
"""

from __future__ import annotations

import functools
import os
from importlib import resources
from pathlib import Path

import numpy as np

from .._files import atomic_write, ensure_output_dir, load_archive
from ..mesh import TriangleMesh

__all__ = ["stones", "citation", "license_text", "provenance_text", "write_stones", "N_STONES"]

N_STONES = 132
_KIND = "stones-dataset"
_VERSION = 1


def _data(name: str):
    return resources.files(__name__).joinpath("data", name)


@functools.lru_cache(maxsize=1)
def _load() -> tuple[TriangleMesh, ...]:
    from ..io import check_mesh

    with resources.as_file(_data("stones.npz")) as path:
        arrays, meta, _ = load_archive(path, kind=_KIND, max_version=_VERSION)
    vertices = arrays["mantissa"] / 10.0 ** arrays["decimals"].astype(np.float64)
    faces = arrays["faces"].astype(np.int64)
    vo, fo = arrays["vertex_offsets"], arrays["face_offsets"]
    unit = meta.get("unit", "cm")
    out = []
    for i, name in enumerate(meta["names"]):  # 132 meshes: assembling objects, arrays come batched
        mesh = TriangleMesh(vertices[vo[i]:vo[i + 1]], faces[fo[i]:fo[i + 1]], name=name, unit=unit,
                            source=f"grainshape:stones/{name}")
        out.append(check_mesh(mesh))
    return tuple(out)


def stones() -> list[TriangleMesh]:
    """The 132 embedded stones, checked exactly like files read by :func:`grainshape.io.load_grain`.

    Returns
    -------
    list of TriangleMesh
        ``stone_000`` ... ``stone_131``; unit ``"cm"``; source ``"grainshape:stones/stone_000"``...
        About 500 vertices and 1000 faces each. Loaded once and cached (the meshes are immutable;
        each call returns a new list).
    """
    return list(_load())


def citation() -> str:
    """How to cite the stones (the study they come from)."""
    return ("Wang, Q., dos Santos, K. R. M., Beyer, K. (2025). Geometric planning for masonry wall "
            "construction with natural stones using discrete convolution. Engineering Structures "
            "329, 119695. doi:10.1016/j.engstruct.2025.119695. Data: github.com/qianqing-wanggg/"
            "StonePacking-3D (commit 076e2e33ceec5617daf6230dc9bdd6ebd6edfe21), MIT licence.")


def license_text() -> str:
    """The licence of the stone meshes (MIT), as shipped beside the data."""
    return _data("LICENSE").read_text(encoding="utf-8")


def provenance_text() -> str:
    """Where the stones come from and how the embedded copy was made (PROVENANCE.md)."""
    return _data("PROVENANCE.md").read_text(encoding="utf-8")


def write_stones(folder: str | os.PathLike) -> list[Path]:
    """Write the 132 stones as OBJ files ``folder/stone_000.obj`` ..., plus LICENSE and PROVENANCE.md.

    Coordinates are written in the shortest form that reads back exactly, so
    ``load_grains(folder)`` gives the same meshes as :func:`stones` (with ``source`` the file).
    Every file is written atomically.

    Returns
    -------
    list of Path
        The OBJ files written, in order.
    """
    from ..io._obj import format_obj

    folder = ensure_output_dir(folder)
    written = []
    for mesh in _load():
        path = folder / f"{mesh.name}.obj"
        header = f"{mesh.name} from grainshape:stones ({mesh.unit}); MIT licence, see LICENSE"
        with atomic_write(path) as fh:
            fh.write(format_obj(mesh.vertices, mesh.faces, header=header))
        written.append(path)
    for name in ("LICENSE", "PROVENANCE.md"):
        with atomic_write(folder / name) as fh:
            fh.write(_data(name).read_text(encoding="utf-8"))
    return written
