"""Rigid-body data of exported grains for a given density: mass, centre of mass, principal
moments and axes, in SI units, as CSV and JSON.

Frame: the centre of mass is given in the coordinates of the exported file it describes (its
``frame`` text says which: a grain file's own coordinates, or the scene coordinates of a YADE
file). Principal moments are about the centre of mass, sorted increasing (``I1 <= I2 <= I3``);
``axis1`` ... ``axis3`` are the unit principal axes (right-handed) in the same coordinates.
"""

from __future__ import annotations

import json
import os
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from .. import units
from .._files import atomic_write
from .._result_files import LMGC90, YADE_GRAINS
from ..errors import ParameterError
from ..mesh import TriangleMesh
from ._tables import write_properties_csv

__all__ = ["RigidBodies", "rigid_bodies", "write_rigid_bodies", "export_rigid_bodies"]

@dataclass(frozen=True)
class RigidBodies:
    """Per-grain rigid-body data (G grains).

    Attributes
    ----------
    names : list of str
    mass : (G,) kg
    volume : (G,) m^3
    centroid : (G, 3) centre of mass, in the file's length unit and frame
    moments : (G, 3) principal moments of inertia about the centre of mass, kg m^2, increasing
    axes : (G, 3, 3) row ``k`` is the unit axis of ``moments[:, k]`` (right-handed)
    density : float, kg/m^3
    unit : str, length unit of ``centroid`` (the file's)
    frame : str, the frame of ``centroid`` and ``axes``
    """

    names: list
    mass: np.ndarray
    volume: np.ndarray
    centroid: np.ndarray
    moments: np.ndarray
    axes: np.ndarray
    density: float
    unit: str
    frame: str

    def table(self) -> dict[str, np.ndarray]:
        out = {"mass_kg": self.mass, "volume_m3": self.volume}
        for i, c in enumerate("xyz"):
            out[f"com_{c}"] = self.centroid[:, i]
        for k in range(3):
            out[f"I{k + 1}_kgm2"] = self.moments[:, k]
        for k in range(3):
            for i, c in enumerate("xyz"):
                out[f"axis{k + 1}_{c}"] = self.axes[:, k, i]
        return out

    def to_dict(self) -> dict:
        return {"format": "grainshape-rigid-bodies", "version": 1, "density_kg_m3": self.density,
                "length_unit_of_centre": self.unit, "frame": self.frame,
                "moments": "principal moments about the centre of mass, kg m^2, increasing; "
                           "axis k is the unit principal axis of moment k, right-handed",
                "bodies": [{"name": n, "mass_kg": float(self.mass[i]),
                            "volume_m3": float(self.volume[i]),
                            "centre_of_mass": self.centroid[i].tolist(),
                            "principal_moments_kgm2": self.moments[i].tolist(),
                            "principal_axes": self.axes[i].tolist()}
                           for i, n in enumerate(self.names)]}


def metres_per(unit: str, scale: float | None = None) -> float:
    """``scale`` if given, else metres per one ``unit`` (:mod:`grainshape.units`)."""
    if scale is not None:
        return float(scale)
    return units.metres_per(unit, remedy="give `scale` (metres per unit)")


def rigid_bodies(meshes: Sequence[TriangleMesh], *, density: float, frame: str,
                 scale: float | None = None, offsets: np.ndarray | None = None) -> RigidBodies:
    """Rigid-body data of closed meshes of uniform ``density`` (kg/m^3).

    ``scale``: metres per unit of the meshes (default from their unit). ``offsets`` (G, 3), in
    the meshes' unit, are added to the centres (the scene positions of a YADE layout).
    """
    from ..geometry import mass_properties

    if isinstance(density, bool) or not np.isfinite(density) or density <= 0:
        raise ParameterError(f"`density` must be a positive number of kg/m^3, got {density!r}")
    meshes = list(meshes)
    if not meshes:
        raise ParameterError("`meshes` must hold at least one grain")
    units = {m.unit for m in meshes}
    unit = units.pop() if len(units) == 1 else ""
    k = metres_per(unit, scale)
    mp = mass_properties(meshes)
    volume = np.asarray(mp.volume) * k ** 3
    inertia = np.asarray(mp.inertia) * density * k ** 5
    w, v = np.linalg.eigh(inertia)           # ascending; columns are the axes
    axes = np.swapaxes(v, 1, 2).copy()
    flip = np.linalg.det(axes) < 0
    axes[flip, 2] *= -1.0                    # right-handed
    centroid = np.asarray(mp.centroid, dtype=np.float64).copy()
    if offsets is not None:
        centroid += np.asarray(offsets, dtype=np.float64)
    return RigidBodies(names=[m.name for m in meshes], mass=volume * density, volume=volume,
                       centroid=centroid, moments=w, axes=axes, density=float(density),
                       unit=unit if scale is None else f"{unit or 'unit'} ({k:g} m each)",
                       frame=frame)


def write_rigid_bodies(bodies: RigidBodies, folder: str | os.PathLike,
                       stem: str = "rigid_bodies") -> dict[str, Path]:
    """Write ``<stem>.csv`` and ``<stem>.json`` into ``folder``."""
    folder = Path(folder)
    csv_path = write_properties_csv(bodies.table(), bodies.names, folder / f"{stem}.csv")
    json_path = folder / f"{stem}.json"
    with atomic_write(json_path) as handle:
        handle.write(json.dumps(bodies.to_dict(), indent=1) + "\n")
    return {f"{stem}.csv": Path(csv_path), f"{stem}.json": json_path}


def export_rigid_bodies(folder: str | os.PathLike, fmt: str, meshes: Sequence[TriangleMesh], *,
                        density: float) -> dict[str, Path]:
    """``rigid_bodies.csv`` / ``.json`` of what an export wrote into ``folder``, read back from
    the written files (YADE: ``grains_yade.txt``; LMGC90: ``lmgc90/index.json`` and its grains),
    or of ``meshes`` themselves for mesh files (one file per grain, in its own coordinates)."""
    folder = Path(folder)
    if fmt == "yade":
        from ._yade import read_yade_polyhedra

        bodies = [m.with_(unit="m") for m in read_yade_polyhedra(folder / YADE_GRAINS)]
        rb = rigid_bodies(bodies, density=density,
                          frame="YADE scene coordinates of grains_yade.txt (metres, z up, the "
                                "positions written in the file); axes in the same frame")
        rb = RigidBodies(**{**rb.__dict__, "names": [m.name for m in meshes]}) \
            if len(meshes) == len(bodies) else rb
    elif fmt == "lmgc90":
        index = json.loads((folder / LMGC90 / "index.json").read_text(encoding="utf-8"))
        bodies, offsets = [], []
        for g in index["grains"]:
            with np.load(folder / LMGC90 / g["file"]) as data:
                bodies.append(TriangleMesh(vertices=data["vertices"], faces=data["faces"] - 1,
                                           name=g["name"], unit="m"))
            offsets.append(g["position"])
        rb = rigid_bodies(bodies, density=density, offsets=np.asarray(offsets),
                          frame="LMGC90 scene (metres): index.json position + the vertices of "
                                "grains/<name>.npz (given relative to that position)")
    else:
        rb = rigid_bodies(meshes, density=density,
                          frame="each grain file's own coordinates (its length unit); the "
                                "centre is where the file puts the grain's centre of mass")
    return write_rigid_bodies(rb, folder)
