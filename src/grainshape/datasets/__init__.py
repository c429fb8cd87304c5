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
import hashlib
import json
import os
from importlib import resources
from pathlib import Path

import numpy as np

from .._files import atomic_write, ensure_output_dir, load_archive
from ..errors import ModelFileError
from ..mesh import TriangleMesh

__all__ = ["stones", "citation", "license_text", "provenance_text", "write_stones", "N_STONES"]

N_STONES = 132
_KIND = "stones-dataset"
_VERSION = 2  # 2: meshes stored after check_mesh, with notes and a checksum (1: raw OBJ records)
_ARRAYS = ("mantissa", "decimals", "faces", "vertex_offsets", "face_offsets")


def _data(name: str):
    return resources.files(__name__).joinpath("data", name)


# 10**k as exact float64 (5**22 < 2**53), independent of the platform's pow()
_POW10 = np.array([float(10**k) for k in range(23)])


def _decode(mantissa: np.ndarray, decimals: np.ndarray) -> np.ndarray:
    """(V, 3) float64 ``mantissa / 10**decimals``: the correctly rounded decimal, bit for bit."""
    return mantissa.astype(np.float64) / _POW10[decimals.astype(np.intp)]


def _checksum(vertices: np.ndarray, faces: np.ndarray, vertex_offsets: np.ndarray,
              face_offsets: np.ndarray, names, notes) -> str:
    """SHA-256 (hex) of the decoded meshes: everything :func:`stones` builds them from.

    Parameters
    ----------
    vertices : (V, 3) float array
        All stones' vertices, concatenated (hashed as little-endian float64).
    faces : (F, 3) int array
        All stones' faces, 0-based indices local to each stone (hashed as little-endian int64).
    vertex_offsets, face_offsets : (G + 1,) int arrays
        Where each stone's rows start and end.
    names : sequence of str
    notes : sequence of sequences of str
        Names and repair notes of the G stones.
    """
    digest = hashlib.sha256()
    for arr, dtype in ((vertices, "<f8"), (faces, "<i8"), (vertex_offsets, "<i8"),
                       (face_offsets, "<i8")):
        digest.update(np.ascontiguousarray(arr, dtype=dtype).tobytes())
    digest.update(json.dumps([list(names), [list(n) for n in notes]]).encode("utf-8"))
    return digest.hexdigest()


def _read(path: str | os.PathLike) -> tuple[TriangleMesh, ...]:
    """The stones of an archive written by ``tools/build_dataset.py`` (format 2).

    The archive holds the meshes as :func:`grainshape.io.check_mesh` left them, so nothing is
    repaired here; the checksum of the decoded arrays, names and notes must equal the one the tool
    stored, which guarantees that the meshes are bit for bit the checked ones.

    Raises
    ------
    ModelFileError
        Missing, corrupt or foreign file, an older format (meshes not checked), missing arrays or
        header fields, or a checksum that does not match.
    """
    arrays, meta, version = load_archive(path, kind=_KIND, max_version=_VERSION)
    if version < 2:
        raise ModelFileError(path, f"has format version {version}, whose meshes are not checked; "
                                   "rebuild it with tools/build_dataset.py")
    missing = [k for k in _ARRAYS if k not in arrays]
    missing += [k for k in ("names", "notes", "sha256_of_checked_meshes") if k not in meta]
    if missing:
        raise ModelFileError(path, f"lacks {', '.join(missing)}; rebuild it with tools/build_dataset.py")
    if arrays["decimals"].size and not 0 <= int(arrays["decimals"].min()) <= int(
            arrays["decimals"].max()) < len(_POW10):
        raise ModelFileError(path, "has numbers of decimals outside 0..22; rebuild it with "
                                   "tools/build_dataset.py")
    vertices = _decode(arrays["mantissa"], arrays["decimals"])
    faces = arrays["faces"].astype(np.int64)
    vo, fo = arrays["vertex_offsets"], arrays["face_offsets"]
    names, notes = meta["names"], meta["notes"]
    if _checksum(vertices, faces, vo, fo, names, notes) != meta["sha256_of_checked_meshes"]:
        raise ModelFileError(path, "the decoded meshes do not match the checksum stored with them "
                                   "(altered file?); rebuild it with tools/build_dataset.py")
    unit = meta.get("unit", "cm")
    # 132 meshes: assembling objects, the arrays were decoded and verified in one batch
    return tuple(TriangleMesh(vertices[vo[i]:vo[i + 1]], faces[fo[i]:fo[i + 1]], name=name,
                              unit=unit, source=f"grainshape:stones/{name}", notes=tuple(note))
                 for i, (name, note) in enumerate(zip(names, notes, strict=True)))


@functools.lru_cache(maxsize=1)
def _load() -> tuple[TriangleMesh, ...]:
    with resources.as_file(_data("stones.npz")) as path:
        return _read(path)


def stones() -> list[TriangleMesh]:
    """The 132 embedded stones, checked exactly like files read by :func:`grainshape.io.load_grain`.

    The embedded archive stores the meshes after :func:`grainshape.io.check_mesh` (with its repair
    notes) and a checksum of them, verified on loading; no repair runs here.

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
