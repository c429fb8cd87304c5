"""Reading grains from files: one file (:func:`load_grain`) or many (:func:`load_grains`)."""

from __future__ import annotations

import glob
import math
import os
from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass, field
from pathlib import Path

from ..errors import GrainReadError, GrainshapeError, ParameterError
from ..mesh import TriangleMesh
from ._check import check_mesh
from ._obj import read_obj
from ._off import read_off
from ._ply import read_ply
from ._pointcloud import surface_from_points
from ._points import read_points
from ._raw import RawGrain, validate_raw
from ._stl import read_stl

__all__ = ["load_grain", "load_grains", "LoadResult", "LoadFailure", "READERS", "EXTENSIONS"]

#: format name -> reader(bytes, path) -> RawGrain
READERS: dict[str, Callable[[bytes, str], RawGrain]] = {
    "stl": read_stl, "obj": read_obj, "ply": read_ply, "off": read_off, "points": read_points,
}
#: file extension (lower case, with the dot) -> format name
EXTENSIONS: dict[str, str] = {
    ".stl": "stl", ".obj": "obj", ".ply": "ply", ".off": "off",
    ".xyz": "points", ".txt": "points", ".csv": "points",
}
_FMT_ALIASES = {"xyz": "points", "txt": "points", "csv": "points"}


def _known() -> str:
    return ", ".join(EXTENSIONS)


def _format_of(path: Path, fmt: str | None) -> str:
    if fmt is not None:
        key = str(fmt).lower().lstrip(".")
        key = _FMT_ALIASES.get(key, key)
        if key not in READERS:
            raise ParameterError(f"`fmt` must be one of {', '.join(sorted(READERS))} (or xyz, txt, "
                                 f"csv), got {fmt!r}")
        return key
    ext = path.suffix.lower()
    if ext not in EXTENSIONS:
        raise GrainReadError(path, f"unknown grain file format {ext or '(no extension)'!r}; "
                                   f"known extensions: {_known()}")
    return EXTENSIONS[ext]


def _read_bytes(path: Path) -> bytes:
    if not path.exists():
        raise GrainReadError(path, "no such file")
    if path.is_dir():
        raise GrainReadError(path, "is a folder, not a grain file")
    try:
        data = path.read_bytes()
    except OSError as exc:
        raise GrainReadError(path, f"cannot be read ({exc.strerror or exc})") from exc
    if not data.strip():
        raise GrainReadError(path, "is empty")
    return data


def _check_scale(scale) -> float:
    try:
        s = float(scale)
    except (TypeError, ValueError):
        raise ParameterError(f"`scale` must be a finite number > 0, got {scale!r}") from None
    if not (math.isfinite(s) and s > 0):
        raise ParameterError(f"`scale` must be a finite number > 0, got {scale!r}")
    return s


def load_grain(path: str | os.PathLike, *, scale: float = 1.0, unit: str = "",
               fmt: str | None = None) -> TriangleMesh:
    """Read one grain: a mesh (STL, OBJ, PLY, OFF) or a point cloud (PLY without faces, xyz/txt/csv).

    Meshes are checked and repaired by :func:`~grainshape.io.check_mesh`; point clouds are
    triangulated by :func:`~grainshape.io.surface_from_points` (star-shaped grains).

    Parameters
    ----------
    path : str or path-like
        The file.
    scale : float
        Factor applied to the coordinates (e.g. 0.1 for mm -> cm). Finite, > 0.
    unit : str
        Length unit of the coordinates after scaling, stored on the mesh.
    fmt : str, optional
        Format ("stl", "obj", "ply", "off", "points" / "xyz" / "txt" / "csv"); default from the extension.

    Returns
    -------
    TriangleMesh
        ``name`` = file stem, ``source`` = path, ``unit`` = unit; repairs listed in ``notes``.

    Raises
    ------
    GrainReadError
        Missing, unreadable, empty, truncated or unknown file; NaN/inf coordinates; fewer than 4
        points; face indices out of range. The message starts with the path.
    MeshQualityError
        Open, non-orientable or zero-volume surface.
    StarShapeError
        A point cloud that is not star-shaped about its centroid.
    ParameterError
        Bad ``scale`` or ``fmt``.
    """
    s = _check_scale(scale)
    if not isinstance(unit, str):
        raise ParameterError(f"`unit` must be a string, got {unit!r}")
    path = Path(path)
    kind = _format_of(path, fmt)
    data = _read_bytes(path)
    raw = validate_raw(READERS[kind](data, str(path)), path)
    vertices = raw.vertices * s if s != 1.0 else raw.vertices
    source = str(path)
    if raw.faces is None or len(raw.faces) == 0:
        return check_mesh(surface_from_points(vertices, name=path.stem, source=source, unit=unit))
    mesh = TriangleMesh(vertices, raw.faces, name=path.stem, unit=unit, source=source)
    return check_mesh(mesh)


@dataclass(frozen=True)
class LoadFailure:
    """A file (or input pattern) that could not be read.

    Attributes
    ----------
    path : str
    message : str
        The error message (starts with the path).
    """

    path: str
    message: str


@dataclass(frozen=True)
class LoadResult:
    """Outcome of :func:`load_grains`.

    Attributes
    ----------
    grains : list of TriangleMesh
        The grains read, in input order.
    failures : list of LoadFailure
        The files that failed (empty in strict mode, which raises instead).
    """

    grains: list[TriangleMesh] = field(default_factory=list)
    failures: list[LoadFailure] = field(default_factory=list)

    def to_dict(self) -> dict:
        """JSON-ready summary: names and sources of the grains, and the failures."""
        return {"grains": [{"name": g.name, "source": g.source, "notes": list(g.notes)}
                           for g in self.grains],
                "failures": [{"path": f.path, "message": f.message} for f in self.failures]}


def _expand(item) -> tuple[list[Path], str | None]:
    """Files of one input (path, folder or glob); second value is an error when nothing matched."""
    text = os.fspath(item)
    p = Path(text)
    if p.is_dir():
        files = sorted(q for q in p.iterdir() if q.is_file() and q.suffix.lower() in EXTENSIONS)
        if not files:
            return [], f"folder without grain files (known extensions: {_known()})"
        return files, None
    if p.exists() or not glob.has_magic(text):
        return [p], None
    files = sorted(Path(q) for q in glob.glob(text, recursive=True) if Path(q).is_file())
    if not files:
        return [], f"pattern matched no file (known extensions: {_known()})"
    return files, None


def load_grains(inputs: str | os.PathLike | Sequence[str | os.PathLike], *, scale: float = 1.0,
                unit: str = "", strict: bool = False,
                progress: Callable[[Iterable], Iterable] | None = None) -> LoadResult:
    """Read many grains: files, folders (their files with a known extension, sorted) and globs.

    Parameters
    ----------
    inputs : path, folder, glob pattern, or a list of those
        Duplicated files (same real path) are read once, at their first position.
    scale, unit
        As in :func:`load_grain`.
    strict : bool
        Raise the first error instead of collecting failures.
    progress : callable, optional
        Wraps the iterable of files (e.g. ``tqdm.tqdm``).

    Returns
    -------
    LoadResult
        ``grains`` read and ``failures`` (path and message of every file or input that failed).

    Raises
    ------
    GrainReadError
        Nothing matched at all (or, with ``strict=True``, the first failure).
    ParameterError
        Bad ``scale``, or an empty list of inputs.
    """
    _check_scale(scale)
    items = [inputs] if isinstance(inputs, str | os.PathLike) else list(inputs)
    if not items:
        raise ParameterError("`inputs` must name at least one file, folder or pattern, got none")
    files: list[Path] = []
    failures: list[LoadFailure] = []
    seen: set[str] = set()
    for item in items:  # a few user inputs, not a per-grain loop
        matched, problem = _expand(item)
        if problem:
            err = GrainReadError(os.fspath(item), problem)
            if strict:
                raise err
            failures.append(LoadFailure(os.fspath(item), str(err)))
        for f in matched:
            key = os.path.realpath(f)
            if key not in seen:
                seen.add(key)
                files.append(f)
    if not files:
        raise GrainReadError(", ".join(os.fspath(i) for i in items),
                             f"no grain file found (known extensions: {_known()})")
    grains: list[TriangleMesh] = []
    for f in (progress(files) if progress is not None else files):
        try:
            grains.append(load_grain(f, scale=scale, unit=unit))
        except GrainshapeError as exc:
            if strict or isinstance(exc, ParameterError):
                raise
            failures.append(LoadFailure(str(f), str(exc)))
    return LoadResult(grains, failures)
