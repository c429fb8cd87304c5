"""Export of grains for LMGC90 (rigid ``POLYR`` polyhedra built by ``pylmgc90.pre``).

``pylmgc90`` is not on PyPI, so nothing here imports it. The output folder holds:

``grains/<name>.npz``
    ``vertices`` (V, 3) float64, relative to the grain's volume centroid, in the output unit
    (grain unit times ``scale``), and ``faces`` (F, 3) int64 **1-based** vertex indices with
    outward normals: the arrays ``pylmgc90.pre.rigidPolyhedron(..., generation_type='full',
    vertices=..., faces=...)`` takes (LMGC90 numbers vertices from 1, like Fortran).
``index.json``
    Format name and version, unit, scale, grid and box corners, and per grain its name, file,
    ``position`` (centroid, where the loader translates it), volume and counts.
``lmgc90_loader.py``
    A short pylmgc90 pre-processing script: one rigid polyhedron per grain (``BLEUx``), a
    fixed floor slab (``FLOOR``), an ``IQS_CLB`` frictional contact law between polyhedra and
    with the floor, written as a ``DATBOX`` folder by ``pre.writeDatbox``.
"""

from __future__ import annotations

import io
import os
from collections.abc import Callable, Iterable, Sequence
from pathlib import Path

import numpy as np

from .._files import atomic_write, ensure_output_dir, write_json
from .._version import __version__
from ..mesh import TriangleMesh
from ._common import as_mesh_list, check_max_vertices, file_stems, si_scale, volume_area_centroid
from ._tables import write_properties_csv
from ._yade import _placed_polyhedra, _positive

__all__ = ["write_lmgc90", "LMGC90_INDEX", "LMGC90_LOADER"]

#: Names of the index and loader files written by :func:`write_lmgc90`.
LMGC90_INDEX = "index.json"
LMGC90_LOADER = "lmgc90_loader.py"
_FORMAT = "grainshape-lmgc90"
_FORMAT_VERSION = 1

_LOADER = r'''# -*- coding: utf-8 -*-
"""LMGC90 pre-processing of grains exported by grainshape %(version)s.

Run with the Python that has pylmgc90:   python %(loader)s
It writes the DATBOX folder next to this file; then run your LMGC90 computation script.
Every parameter is at the top of this file: edit freely.
"""
import json
import os

import numpy as np
from pylmgc90 import pre

HERE = os.path.dirname(os.path.abspath(__file__))
DENSITY = %(density)r          # kg/m^3 (grains and floor)
FRICTION = %(friction)r         # Coulomb friction coefficient of the IQS_CLB law
ALERT = %(alert)r            # contact detection distance (output unit)
DATBOX = os.path.join(HERE, "DATBOX")

with open(os.path.join(HERE, %(index)r), encoding="utf-8") as handle:
    index = json.load(handle)
if index.get("format") != %(format)r or index.get("format_version", 0) > %(format_version)d:
    raise SystemExit("not a grainshape LMGC90 index (or a newer version): " + repr(index.get("format")))

dim = 3
bodies = pre.avatars()
mats = pre.materials()
mods = pre.models()
svs = pre.see_tables()
tacts = pre.tact_behavs()

stone = pre.material(name="STONE", materialType="RIGID", density=DENSITY)
mats.addMaterial(stone)
mod = pre.model(name="rigid", physics="MECAx", element="Rxx3D", dimension=dim)
mods.addModel(mod)

for grain in index["grains"]:
    with np.load(os.path.join(HERE, grain["file"])) as data:
        vertices = np.array(data["vertices"], dtype=float)
        faces = np.array(data["faces"], dtype=int)       # 1-based, outward
    body = pre.rigidPolyhedron(model=mod, material=stone, color="BLEUx",
                               generation_type="full", vertices=vertices, faces=faces)
    dx, dy, dz = grain["position"]
    body.translate(dx=dx, dy=dy, dz=dz)
    bodies.addAvatar(body)

# Fixed floor: a slab under the whole grid, as a rigid polyhedron (8 corners, 12 triangles).
lo, hi = index["box"]["lower"], index["box"]["upper"]
thick = 0.1 * (hi[2] - lo[2])
x0, y0, z0 = lo[0], lo[1], lo[2] - thick
x1, y1, z1 = hi[0], hi[1], lo[2]
corners = np.array([[x0, y0, z0], [x1, y0, z0], [x1, y1, z0], [x0, y1, z0],
                    [x0, y0, z1], [x1, y0, z1], [x1, y1, z1], [x0, y1, z1]])
slab = np.array([[1, 3, 2], [1, 4, 3], [5, 6, 7], [5, 7, 8], [1, 2, 6], [1, 6, 5],
                 [2, 3, 7], [2, 7, 6], [3, 4, 8], [3, 8, 7], [4, 1, 5], [4, 5, 8]])
floor = pre.rigidPolyhedron(model=mod, material=stone, color="FLOOR",
                            generation_type="full", vertices=corners, faces=slab)
floor.imposeDrivenDof(component=[1, 2, 3, 4, 5, 6], dofty="vlocy")
bodies.addAvatar(floor)

law = pre.tact_behav(name="iqsc0", law="IQS_CLB", fric=FRICTION)
tacts += law
for other in ("BLEUx", "FLOOR"):
    svs += pre.see_table(CorpsCandidat="RBDY3", candidat="POLYR", colorCandidat="BLEUx",
                         behav=law, CorpsAntagoniste="RBDY3", antagoniste="POLYR",
                         colorAntagoniste=other, alert=ALERT)

if not os.path.isdir(DATBOX):
    os.mkdir(DATBOX)
post = pre.postpro_commands()
pre.writeDatbox(dim, mats, mods, bodies, tacts, svs, post=post, datbox_path=DATBOX)
print("DATBOX written with %%d grains and a floor" %% len(index["grains"]))
'''


def write_lmgc90(meshes: Sequence[TriangleMesh], folder: str | os.PathLike, *,
                 convex: bool = True, max_vertices: int | None = None,
                 spacing: float | None = None, gap: float = 0.1,
                 grid: tuple[int, int, int] | None = None, origin=(0.0, 0.0, 0.0),
                 scale: float | None = None, rng=None, density: float = 2650.0, friction: float = 0.5,
                 prepared: dict | None = None,
                 progress: Callable[[Iterable], Iterable] | None = None, jobs: int = 1,
               scheduler=None) -> Path:
    """Write grains for LMGC90: one ``.npz`` per grain, a JSON index and a loader script.

    Parameters
    ----------
    meshes : sequence of TriangleMesh
        G grains.
    folder : path-like
        Output folder (created if needed). See the module docstring for its content.
    convex : bool
        Write the convex hull of each grain (default; LMGC90 ``POLYR`` contact is for convex
        polyhedra).
    max_vertices : int, optional
        Reduce each grain to at most this many vertices (see
        :func:`grainshape.export.reduce_vertices`).
    spacing, gap, grid, origin, rng
        Layout of the grains on a grid, in the grains' unit (see
        :func:`grainshape.export.layout_grains`).
    scale : float, optional
        Factor from the grains' unit to the output unit. Default: to metres from the grains'
        unit (0.01 for "cm"...), 1 for an unknown unit.
    density, friction : float
        Written into the loader script (kg/m^3, Coulomb coefficient).
    prepared : dict, optional
        What the caller already did to ``meshes`` (``{"convex": True, "max_vertices": 8}``),
        recorded in the index with ``convex`` and ``max_vertices`` of this call.
    progress : callable, optional
        Wraps the iterable of grains during convexification / reduction.
    jobs, scheduler
        Parallel convexification / reduction (see :func:`grainshape.export.prepare_polyhedra`).

    Returns
    -------
    Path
        The ``index.json`` file. ``reduction.csv`` beside it holds the per-grain
        :class:`~grainshape.export.ReductionReport`.
    """
    meshes = as_mesh_list(meshes)
    check_max_vertices(max_vertices)
    scale = si_scale(meshes, scale)
    density = _positive("density", density)
    friction = _positive("friction", friction, allow_zero=True)
    folder = ensure_output_dir(folder)
    grains_dir = ensure_output_dir(folder / "grains")
    placed, layout, rep = _placed_polyhedra(
        meshes, convex=convex, max_vertices=max_vertices, spacing=spacing, gap=gap, grid=grid,
        origin=origin, rng=rng, progress=progress, jobs=jobs, scheduler=scheduler)
    stems = file_stems(meshes)
    entries = []
    for stem, mesh, pos in zip(stems, placed, layout["positions"], strict=True):
        volume = volume_area_centroid(mesh.vertices, mesh.faces)[0]
        local = (mesh.vertices - pos) * scale
        buffer = io.BytesIO()
        np.savez(buffer, vertices=local, faces=mesh.faces + 1)
        rel = f"grains/{stem}.npz"
        with atomic_write(grains_dir / f"{stem}.npz", "wb") as handle:
            handle.write(buffer.getvalue())
        entries.append({"name": mesh.name, "file": rel,
                        "position": [float(x) for x in pos * scale],
                        "volume": float(volume * scale**3),
                        "n_vertices": int(len(mesh.vertices)), "n_faces": int(len(mesh.faces))})
    units = sorted({m.unit for m in meshes if m.unit})
    index = {
        "format": _FORMAT, "format_version": _FORMAT_VERSION, "grainshape_version": __version__,
        "grain_unit": ",".join(units), "scale": scale,
        "faces_are_one_based": True,
        # what was done to the grains: here, or before by the caller (`prepared`)
        "convex": bool(convex) or bool((prepared or {}).get("convex")),
        "max_vertices": (prepared or {}).get("max_vertices") or max_vertices,
        "n_grains": len(entries), "spacing": layout["spacing"] * scale, "grid": layout["grid"],
        "box": {"lower": [float(x) for x in layout["lower"] * scale],
                "upper": [float(x) for x in layout["upper"] * scale]},
        "grains": entries,
    }
    write_properties_csv(rep.table(), rep.names, folder / "reduction.csv")
    loader = _LOADER % {
        "version": __version__, "loader": LMGC90_LOADER, "density": density,
        "friction": friction, "alert": 0.05 * layout["spacing"] * scale, "index": LMGC90_INDEX,
        "format": _FORMAT, "format_version": _FORMAT_VERSION,
    }
    with atomic_write(folder / LMGC90_LOADER, "w") as handle:
        handle.write(loader)
    write_json(folder / LMGC90_INDEX, index, indent=1)
    return folder / LMGC90_INDEX

