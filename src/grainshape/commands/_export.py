"""``grainshape export``: grain meshes -> DEM formats, convex hulls, reduced vertex counts."""

from __future__ import annotations

import os
from collections.abc import Callable, Iterable, Sequence
from pathlib import Path

from .. import _defaults as _d
from .._files import ensure_output_dir
from .._params import check_int
from ..errors import ParameterError
from ..mesh import TriangleMesh
from . import _layout as layout

__all__ = ["export_meshes"]

Progress = Callable[[Iterable], Iterable] | None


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
    from .. import export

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
        export.write_properties_csv(report.table(), report.names,
                                    folder / layout.POLYHEDRA_REPORT)
        files[layout.POLYHEDRA_REPORT] = folder / layout.POLYHEDRA_REPORT
    if fmt == "yade":
        grains = export.write_yade(meshes, folder / layout.YADE_GRAINS, convex=False,
                                   prepared={"convex": True, "max_vertices": max_vertices})
        files[layout.YADE_GRAINS] = grains
        files[layout.YADE_SCRIPT] = export.write_yade_script(folder / layout.YADE_SCRIPT, grains)
    elif fmt == "lmgc90":
        files[f"{layout.LMGC90}/"] = export.write_lmgc90(
            meshes, folder / layout.LMGC90, convex=False,
            prepared={"convex": True, "max_vertices": max_vertices})
    else:
        paths = export.write_meshes(meshes, folder, fmt, progress=progress)
        files[f"{len(paths)} {fmt} files"] = folder
    return files, (None if report is None else report.summary_table())
