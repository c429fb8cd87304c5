"""Reading grains from files: one file (:func:`load_grain`) or many (:func:`load_grains`)."""

from __future__ import annotations

import errno
import functools
import glob
import math
import os
import stat
from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass, field
from pathlib import Path

from ..errors import GrainReadError, GrainshapeError, ParameterError
from ..mesh import TriangleMesh
from ._check import check_mesh, check_shell
from ._obj import read_obj
from ._off import read_off
from ._ply import read_ply
from ._points import read_points
from ._raw import RawGrain, validate_raw
from ._scan import check_surface, surface_from_scan
from ._size import UNIT_METRES, plausible_size_warning
from ._stl import read_stl

__all__ = ["load_grain", "load_scan", "load_grains", "LoadResult", "LoadFailure", "READERS", "EXTENSIONS"]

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


#: Largest grain file read (bytes). A 1.3-million-triangle binary STL is 65 MB; anything beyond
#: this is refused before reading, naming its size.
MAX_FILE_BYTES = 4 * 1024**3


def _read_bytes(path: Path) -> bytes:
    """The bytes of a regular file of sensible size; everything else refused at once by name."""
    try:
        st = os.stat(path)
    except OSError as exc:
        if exc.errno == errno.ELOOP:
            raise GrainReadError(path, "is a loop of symbolic links") from exc
        if os.path.islink(path):
            raise GrainReadError(path, f"is a broken symbolic link (to {os.readlink(path)!r})"
                                 ) from exc
        if exc.errno == errno.ENOENT:
            raise GrainReadError(path, "no such file") from exc
        raise GrainReadError(path, f"cannot be read ({exc.strerror or exc})") from exc
    if stat.S_ISDIR(st.st_mode):
        raise GrainReadError(path, "is a folder, not a grain file")
    if not stat.S_ISREG(st.st_mode):
        kind = ("a FIFO (named pipe)" if stat.S_ISFIFO(st.st_mode) else
                "a device" if stat.S_ISCHR(st.st_mode) or stat.S_ISBLK(st.st_mode) else
                "a socket" if stat.S_ISSOCK(st.st_mode) else "not a regular file")
        target = f" (through a link to {os.path.realpath(path)})" if os.path.islink(path) else ""
        raise GrainReadError(path, f"is {kind}{target}, not a regular grain file")
    if st.st_size > MAX_FILE_BYTES:
        raise GrainReadError(path, f"is {st.st_size / 1024**3:.3g} GiB, more than the "
                                   f"{MAX_FILE_BYTES / 1024**3:.3g} GiB a grain file may have")
    try:
        data = path.read_bytes()
    except OSError as exc:
        raise GrainReadError(path, f"cannot be read ({exc.strerror or exc})") from exc
    if not data.strip():
        raise GrainReadError(path, "is empty")
    return data


_BOM = b"\xef\xbb\xbf"


def _exact_binary_stl(data: bytes) -> bool:
    return len(data) >= 84 and len(data) == 84 + 50 * int.from_bytes(data[80:84], "little")


def _sniff(data: bytes) -> str | None:
    """The mesh format the content shows, when it is unmistakable; None otherwise."""
    head = data[:4096]
    if head.startswith(b"ply\n") or head.startswith(b"ply\r"):
        return "ply"
    first = head.lstrip()[:4]
    if first[:3] in (b"OFF", b"COFF", b"NOFF") or first[:4] in (b"COFF", b"NOFF"):
        return "off"
    if head.lstrip().lower().startswith(b"solid") and b"facet" in head.lower():
        return "stl"
    if len(data) >= 84:
        count = int.from_bytes(data[80:84], "little")
        if len(data) == 84 + 50 * count and count:
            return "stl"
    if b"\x00" in head:
        return None
    lines = [ln.strip() for ln in head.splitlines()[:-1] if ln.strip()]
    keys = {ln.split()[0] for ln in lines if not ln.startswith(b"#")}
    if lines and b"v" in keys and keys <= {b"v", b"vn", b"vt", b"f", b"o", b"g", b"s",
                                           b"usemtl", b"mtllib", b"l", b"vp"}:
        return "obj"
    return None


def _check_scale(scale) -> float:
    try:
        s = float(scale)
    except (TypeError, ValueError):
        raise ParameterError(f"`scale` must be a finite number > 0, got {scale!r}") from None
    if not (math.isfinite(s) and s > 0):
        raise ParameterError(f"`scale` must be a finite number > 0, got {scale!r}")
    return s


def load_grain(path: str | os.PathLike, *, scale: float = 1.0, unit: str = "",
               fmt: str | None = None, surface: str = "auto", max_hole: float | None = None,
               floor: str = "auto") -> TriangleMesh:
    """Read one grain: a mesh (STL, OBJ, PLY, OFF) or a point cloud (PLY without faces, xyz/txt/csv).

    Closed meshes are checked and repaired by :func:`~grainshape.io.check_mesh`; open, holed,
    multi-part and non-manifold meshes are closed first, and point clouds turned into a surface,
    by :func:`grainshape.io.surface_from_scan` (see there for the ``surface`` rule).
    :func:`load_scan` also returns the :class:`~grainshape.scan.ScanReport` of what was done.

    Parameters
    ----------
    path : str or path-like
        The file.
    scale : float
        Factor applied to the coordinates (e.g. 0.1 for mm -> cm). Finite, > 0.
    unit : str
        Length unit of the coordinates after scaling, stored on the mesh. Default "": the unit
        the file header states (``# unit cm`` in OBJ, ``comment unit cm`` in PLY, the binary
        STL header grainshape writes), when ``scale`` is 1. A ``unit`` given wins over the
        header; a contradiction (another unit with ``scale`` 1, or a ``scale`` that is not the
        conversion between the two units) is a warning in the mesh's notes and the scan
        report's ``warning``.
    fmt : str, optional
        Format ("stl", "obj", "ply", "off", "points" / "xyz" / "txt" / "csv"); default from the extension.
    surface : {"auto", "star", "fit"}
        How a point cloud (or open mesh) becomes a surface (:data:`grainshape.scan.SURFACES`).
    max_hole : float, optional
        Largest share of a mesh's surface that hole filling may add (default
        :data:`grainshape.scan.DEFAULT_MAX_FILLED`); beyond it the file is refused.
    floor : {"auto", "remove", "keep"}
        Floor / turntable plane removal in point clouds.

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
        Non-orientable or zero-volume surface, holes beyond ``max_hole``, a flat cloud.
    StarShapeError
        A point cloud that is not star-shaped about its centroid.
    ParameterError
        Bad ``scale`` or ``fmt``.
    """
    return load_scan(path, scale=scale, unit=unit, fmt=fmt, surface=surface, max_hole=max_hole,
                     floor=floor)[0]


def load_scan(path: str | os.PathLike, *, scale: float = 1.0, unit: str = "",
              fmt: str | None = None, surface: str = "auto", max_hole: float | None = None,
              floor: str = "auto"):
    """:func:`load_grain`, also returning the :class:`~grainshape.scan.ScanReport` of the file."""
    from ..geometry import mass_properties

    s = _check_scale(scale)
    if not isinstance(unit, str):
        raise ParameterError(f"`unit` must be a string, got {unit!r}")
    check_surface(surface)
    path = Path(path)
    kind = _format_of(path, fmt)
    data = _read_bytes(path)
    if data.startswith(_BOM) and not _exact_binary_stl(data):
        data = data[len(_BOM):]  # a UTF-8 byte order mark before a text format
    seen = _sniff(data) if fmt is None else None
    if seen is not None and seen != kind and kind != "points":
        raw = READERS[seen](data, str(path))
        raw = RawGrain(raw.vertices, raw.faces, raw.fmt, raw.notes + (
            f"read as {seen.upper()}: the content is {seen.upper()} although the file is named "
            f"{path.suffix}",), raw.normals, raw.unit)
    else:
        raw = READERS[kind](data, str(path))
    raw = validate_raw(raw, path)
    unit, unit_note, unit_warning = _resolve_unit(unit, raw.unit, s)
    vertices = raw.vertices * s if s != 1.0 else raw.vertices
    source = str(path)
    mesh, report = surface_from_scan(vertices, raw.faces, raw.normals, surface=surface,
                                     floor=floor, max_filled=max_hole, name=path.stem,
                                     source=source, unit=unit)
    notes = tuple(raw.notes) + tuple(n for n in (unit_note, unit_warning) if n)
    if notes:
        mesh = mesh.with_(notes=mesh.notes + notes)
    # the implicit surface is one closed, outward shell by construction (marching tetrahedra
    # of one solid region, its largest shell): only its vertices and faces need the checks
    mesh = check_shell(mesh) if report.surface.endswith("implicit") else check_mesh(mesh)
    d_eq = (6.0 * float(mass_properties(mesh).volume[0]) / math.pi) ** (1.0 / 3.0)
    warning = "; ".join(w for w in (report.warning, unit_warning,
                                     plausible_size_warning(d_eq, unit)) if w)
    if warning:
        report = report.with_(warning=warning)
    return mesh, report


def _resolve_unit(given: str, stated: str, scale: float) -> tuple[str, str, str]:
    """``(unit, note, warning)`` of a grain from the ``unit`` argument (``given``, "" = not
    given), the unit its file header states and ``scale``.

    An explicit ``unit`` wins; it is a warning when it contradicts the header (with ``scale``
    1 a different unit; with another scale, both units known and ``scale`` not the conversion
    between them). Without ``unit`` the header's unit is taken when ``scale`` is 1; a scaled
    grain's unit is then unknown ("", with a note)."""
    if not stated:
        return given, "", ""
    if "," in stated:
        return given, f"the file header states several units ({stated}): none taken", ""
    if not given:
        if scale == 1.0:
            return stated, "", ""
        return "", (f"the file header states unit {stated}, which `scale`={scale:g} changes: "
                    "give `unit` for the scaled grain"), ""
    if scale == 1.0:
        if given.strip().lower() == stated.strip().lower():
            return given, "", ""
        return given, "", (f"the file header states unit {stated!r}, `unit` {given!r} was "
                           f"given: {given!r} used")
    k_file = UNIT_METRES.get(stated.strip().lower())
    k_given = UNIT_METRES.get(given.strip().lower())
    if k_file is None or k_given is None or math.isclose(scale, k_file / k_given, rel_tol=1e-6):
        return given, "", ""
    return given, "", (f"the file header states unit {stated!r}: `scale`={scale:g} makes it "
                       f"{k_file / scale:g} m per unit, not 1 {given} ({k_given:g} m) as `unit` "
                       f"{given!r} says; {given!r} used")


def _load_one(path, *, scale, unit, surface, max_hole, floor):
    return load_scan(path, scale=scale, unit=unit, surface=surface, max_hole=max_hole, floor=floor)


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
    reports : list of grainshape.scan.ScanReport
        One per grain, in the order of ``grains``: what the scan was and what was done to it.
    """

    grains: list[TriangleMesh] = field(default_factory=list)
    failures: list[LoadFailure] = field(default_factory=list)
    reports: list = field(default_factory=list)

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
        # not only regular files: a FIFO or a device named x.stl is refused by name, not skipped
        files = sorted(q for q in p.iterdir() if q.suffix.lower() in EXTENSIONS
                       and not q.is_dir())
        if not files:
            return [], f"folder without grain files (known extensions: {_known()})"
        return files, None
    if p.exists() or not glob.has_magic(text):
        return [p], None
    files = sorted(Path(q) for q in glob.glob(text, recursive=True) if not Path(q).is_dir())
    if not files:
        return [], f"pattern matched no file (known extensions: {_known()})"
    return files, None


def load_grains(inputs: str | os.PathLike | Sequence[str | os.PathLike], *, scale: float = 1.0,
                unit: str = "", strict: bool = False,
                progress: Callable[[Iterable], Iterable] | None = None,
                surface: str = "auto", max_hole: float | None = None, floor: str = "auto",
                jobs: int = 1) -> LoadResult:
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
    surface, max_hole, floor
        As in :func:`load_grain`.
    jobs : int
        Worker processes reading files in parallel (:func:`grainshape.parallel.map_grains`);
        the result is the same for any ``jobs``.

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
    from ..parallel import map_grains

    check_surface(surface)
    one = functools.partial(_load_one, scale=scale, unit=unit, surface=surface,
                            max_hole=max_hole, floor=floor)
    outcomes = map_grains(one, files, jobs=jobs, progress=progress, on_error="return")
    grains: list[TriangleMesh] = []
    reports: list = []
    for f, out in zip(files, outcomes, strict=True):
        if isinstance(out, BaseException):
            if not isinstance(out, GrainshapeError) or strict or isinstance(out, ParameterError):
                raise out
            failures.append(LoadFailure(str(f), str(out)))
        else:
            grains.append(out[0])
            reports.append(out[1])
    return LoadResult(grains, failures, reports)
