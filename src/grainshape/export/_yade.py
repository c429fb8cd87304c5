"""Export of grains to YADE (``Polyhedra`` bodies) and a ready-to-run deposition script.

File format (``yade.export.textPolyhedra`` writes it, ``yade.ymport.textPolyhedra`` reads it),
checked against the sources of YADE 2023.02a::

    # comment lines start with '#' (only between polyhedra, never inside one; no blank lines)
    <id> <n_vertices> <n_faces>
    x y z                  <- n_vertices lines, absolute coordinates
    i j k ...              <- n_faces lines, 0-based vertex indices of one face
    <id> <n_vertices> <n_faces>
    ...

``ymport.textPolyhedra`` reads only the vertices of each block (YADE builds the convex hull of
them itself with CGAL), so YADE polyhedra are always convex; faces are written for other readers
(and for :func:`read_yade_polyhedra`). Grains are written at absolute positions on a 3D grid,
far enough apart that none touches another whatever its orientation.
"""

from __future__ import annotations

import os
import re
from collections.abc import Callable, Iterable, Sequence
from pathlib import Path

import numpy as np

from .._files import atomic_write
from .._params import check_float, check_int
from .._version import __version__
from ..errors import GrainReadError, OutputError, ParameterError
from ..mesh import TriangleMesh
from ._common import (
    as_mesh_list,
    default_grid,
    grid_positions,
    si_scale,
    volume_area_centroid,
)
from ._polyhedra import prepare_polyhedra
from ._tables import write_properties_csv

__all__ = ["write_yade", "write_yade_script", "read_yade_polyhedra", "layout_grains"]

_WS = re.compile(r"\s+")


def _positive(name: str, value, *, allow_zero: bool = False) -> float:
    """``value`` as a finite float > 0 (>= 0 with ``allow_zero``)."""
    return check_float(value, name, low=0.0, low_open=not allow_zero)


def layout_grains(meshes: Sequence[TriangleMesh], *, spacing: float | None = None,
                  gap: float = 0.1, grid: tuple[int, int, int] | None = None,
                  origin=(0.0, 0.0, 0.0), rng=None) -> tuple[list[TriangleMesh], dict]:
    """Place grains apart from each other on a regular 3D grid.

    Each grain is moved so that its volume centroid is at the centre of its cell (cells filled
    x first, then y, then z layers); with ``rng`` it is first rotated by a uniformly random
    rotation about its centroid.

    Parameters
    ----------
    meshes : sequence of TriangleMesh
        G grains.
    spacing : float, optional
        Distance between cell centres, in the grains' unit. Default
        ``2 R_max (1 + gap)`` with ``R_max`` the largest distance of a vertex from its grain's
        centroid: grains cannot touch whatever their orientation. A smaller value raises.
    gap : float
        Relative free space between the bounding spheres of neighbours (default 0.1).
    grid : (nx, ny, nz), optional
        Cells per axis (default: square footprint, as many layers as needed).
    origin : (3,) array_like
        Lower corner of the grid.
    rng : int or numpy.random.Generator, optional
        Random orientations (default: keep each grain's orientation).

    Returns
    -------
    placed : list of TriangleMesh
    layout : dict
        ``spacing``, ``grid`` (nx, ny, nz), ``positions`` (G, 3) array of centroids,
        ``rotations`` (G, 3, 3) array, ``bounding_radius`` (G,) array, ``lower``/``upper``
        (3,) corners of the grid.
    """
    meshes = as_mesh_list(meshes)
    gap = _positive("gap", gap, allow_zero=True)
    centroids = np.array([volume_area_centroid(m.vertices, m.faces)[2] for m in meshes])
    radius = np.array([np.linalg.norm(m.vertices - c, axis=1).max()
                       for m, c in zip(meshes, centroids, strict=True)])
    need = 2.0 * radius.max()
    if spacing is None:
        spacing = need * (1.0 + gap)
    else:
        spacing = _positive("spacing", spacing)
        if spacing < need:
            raise ParameterError(
                f"`spacing` must be at least {need:.6g} (twice the largest grain radius about its "
                f"centroid) so that grains cannot overlap, got {spacing:.6g}")
    positions = grid_positions(len(meshes), spacing, grid=grid, origin=origin)
    if rng is None:
        rotations = np.broadcast_to(np.eye(3), (len(meshes), 3, 3)).copy()
    else:
        from scipy.spatial.transform import Rotation

        rotations = Rotation.random(len(meshes), random_state=np.random.default_rng(rng)).as_matrix()
        rotations = rotations.reshape(len(meshes), 3, 3)
    placed = [m.transformed(r, p - c @ r.T)
              for m, r, p, c in zip(meshes, rotations, positions, centroids, strict=True)]
    if grid is None:
        grid = default_grid(len(meshes))
    lower = np.asarray(origin, dtype=np.float64).copy()
    return placed, {
        "spacing": float(spacing), "grid": tuple(int(g) for g in grid), "positions": positions,
        "rotations": rotations, "bounding_radius": radius, "lower": lower,
        "upper": lower + spacing * np.asarray(grid, dtype=np.float64),
    }


def _polyhedron_block(index: int, v: np.ndarray, f: np.ndarray) -> str:
    head = f"{index} {len(v)} {len(f)}\n"
    verts = ("%r %r %r\n" * len(v)) % tuple(v.ravel().tolist())
    faces = ("%d %d %d\n" * len(f)) % tuple(f.ravel().tolist())
    return head + verts + faces


def _placed_polyhedra(meshes: list[TriangleMesh], *, convex, max_vertices, spacing, gap, grid,
                      origin, rng, progress, jobs, scheduler):
    """The polyhedra of a DEM export (YADE, LMGC90): ``meshes`` made convex and / or reduced
    (:func:`~grainshape.export.prepare_polyhedra`), then laid out on the grid
    (:func:`layout_grains`). Returns ``(placed, layout, report)``."""
    grains, report = prepare_polyhedra(meshes, convex=convex, max_vertices=max_vertices,
                                       progress=progress, jobs=jobs, scheduler=scheduler)
    placed, layout = layout_grains(grains, spacing=spacing, gap=gap, grid=grid, origin=origin,
                                   rng=rng)
    return placed, layout, report


def write_yade(meshes: Sequence[TriangleMesh], path: str | os.PathLike, *,
               spacing: float | None = None, gap: float = 0.1,
               grid: tuple[int, int, int] | None = None, origin=(0.0, 0.0, 0.0),
               convex: bool = True, max_vertices: int | None = None,
               scale: float | None = None, prepared: dict | None = None,
               rng=None, report: str | os.PathLike | None = None,
               progress: Callable[[Iterable], Iterable] | None = None, jobs: int = 1,
               scheduler=None) -> Path:
    """Write grains as a YADE polyhedra text file (``yade.ymport.textPolyhedra``).

    Parameters
    ----------
    meshes : sequence of TriangleMesh
        G grains.
    path : path-like
        Output text file (its folder must exist), replaced atomically.
    spacing, gap, grid, origin, rng
        Grid layout, in the grains' unit: see :func:`layout_grains`.
    convex : bool
        Write the convex hull of each grain (default). YADE takes the hull of the vertices in
        any case; ``convex=False`` writes the original faces for other readers.
    max_vertices : int, optional
        Reduce each grain to at most this many vertices (greedy hull reduction when convex,
        see :func:`grainshape.export.reduce_vertices`). Polyhedral contact costs time with
        every vertex: see docs/dem.md for measured costs.
    scale : float, optional
        Factor applied to the coordinates written. Default: from the grains' unit to metres
        (YADE works in SI units): 0.01 for "cm", 0.001 for "mm", 1 for "m" or an unknown unit.
    prepared : dict, optional
        What was done to ``meshes`` before (``{"convex": True, "max_vertices": 8}``: hulls
        and reductions made by the caller), said in the header instead of ``convex`` and
        ``max_vertices``, which then apply on top (usually ``False`` and ``None``).
    report : path-like, optional
        Also write the per-grain :class:`~grainshape.export.ReductionReport` as CSV there.
    progress : callable, optional
        Wraps the iterable of grains during convexification / reduction.
    jobs, scheduler
        Parallel convexification / reduction (see :func:`grainshape.export.prepare_polyhedra`).

    Returns
    -------
    Path
        The polyhedra file.
    """
    meshes = as_mesh_list(meshes)
    scale = si_scale(meshes, scale)
    path = Path(path)
    if not path.parent.is_dir():
        raise OutputError(path, "the folder of the output file does not exist")
    placed, layout, rep = _placed_polyhedra(
        meshes, convex=convex, max_vertices=max_vertices, spacing=spacing, gap=gap, grid=grid,
        origin=origin, rng=rng, progress=progress, jobs=jobs, scheduler=scheduler)
    units = sorted({m.unit for m in meshes if m.unit}) or ["(unknown)"]
    names = [_WS.sub("_", m.name.strip()) or f"grain_{i:05d}" for i, m in enumerate(meshes)]
    header = [
        f"grainshape {__version__} export of {len(placed)} polyhedra for yade.ymport.textPolyhedra",
        "Format of yade.export.textPolyhedra: a line 'id n_vertices n_faces', then n_vertices",
        "lines 'x y z' (absolute coordinates), then n_faces lines of 0-based vertex indices.",
        f"unit: grains in {','.join(units)}, coordinates multiplied by scale {scale!r}",
        f"grid: {' '.join(map(str, layout['grid']))} cells, spacing {layout['spacing'] * scale!r}, "
        f"lower corner {' '.join(repr(float(x) * scale) for x in layout['lower'])}",
        "convex: {}, max_vertices: {}".format(
            *((bool(prepared.get("convex")) or bool(convex),
               prepared.get("max_vertices") or max_vertices) if prepared is not None
              else (bool(convex), max_vertices))),
    ]

    def chunks():
        yield "".join(f"# {line}\n" for line in header)
        for i, (m, name) in enumerate(zip(placed, names, strict=True)):
            yield f"# grain {i} {name}\n"
            yield _polyhedron_block(i, m.vertices * scale, m.faces)

    with atomic_write(path, "w") as handle:
        for chunk in chunks():
            handle.write(chunk)
    if report is not None:
        write_properties_csv(rep.table(), rep.names, report)
    return path


def read_yade_polyhedra(path: str | os.PathLike) -> list[TriangleMesh]:
    """Read a YADE polyhedra text file (the format of ``yade.export.textPolyhedra``).

    Faces with more than 3 vertices (YADE writes merged coplanar facets) are split into fans of
    triangles. Grain names come from ``# grain <id> <name>`` comments when present (as written
    by :func:`write_yade`), else ``polyhedron_<id>``.

    Returns
    -------
    list of TriangleMesh
        One per polyhedron block, vertices (V, 3) as written.

    Raises
    ------
    GrainReadError
        Missing file, malformed block (the message gives the line number).
    """
    path = Path(path)
    try:
        lines = path.read_text(encoding="utf-8").splitlines()
    except (OSError, UnicodeDecodeError) as exc:
        raise GrainReadError(path, f"cannot be read ({getattr(exc, 'strerror', None) or exc})") from exc
    out: list[TriangleMesh] = []
    names: dict[int, str] = {}
    i = 0
    while i < len(lines):
        words = lines[i].split()
        if not words:
            raise GrainReadError(path, f"line {i + 1}: blank line (ymport.textPolyhedra fails on it)")
        if words[0].startswith("#"):
            if len(words) >= 4 and words[1] == "grain" and words[2].isdigit():
                names[int(words[2])] = words[3]
            i += 1
            continue
        if len(words) != 3:
            raise GrainReadError(
                path, f"line {i + 1}: expected 'id n_vertices n_faces', got {lines[i]!r}")
        try:
            ident, nv, nf = (int(w) for w in words)
        except ValueError:
            raise GrainReadError(
                path, f"line {i + 1}: expected three integers, got {lines[i]!r}") from None
        if nv < 4 or nf < 4 or i + 1 + nv + nf > len(lines):
            raise GrainReadError(
                path, f"line {i + 1}: polyhedron {ident} announces {nv} vertices and {nf} faces "
                      f"but the file {'ends' if i + 1 + nv + nf > len(lines) else 'is invalid'}")
        try:
            v = np.array([[float(x) for x in lines[i + 1 + k].split()] for k in range(nv)])
        except ValueError as exc:
            raise GrainReadError(path, f"polyhedron {ident}: bad vertex line ({exc})") from None
        if v.shape != (nv, 3) or not np.isfinite(v).all():
            raise GrainReadError(path, f"polyhedron {ident}: vertices must be 3 finite numbers")
        tris = []
        for k in range(nf):
            line_no = i + 2 + nv + k
            try:
                poly = [int(x) for x in lines[line_no - 1].split()]
            except ValueError:
                raise GrainReadError(
                    path, f"line {line_no}: expected vertex indices, got {lines[line_no - 1]!r}"
                ) from None
            if len(poly) < 3 or min(poly) < 0 or max(poly) >= nv:
                raise GrainReadError(
                    path, f"line {line_no}: a face needs >= 3 indices in 0..{nv - 1}, got {poly}")
            tris.extend((poly[0], poly[j], poly[j + 1]) for j in range(1, len(poly) - 1))
        out.append(TriangleMesh(v, np.array(tris, dtype=np.int64),
                                name=names.get(ident, f"polyhedron_{ident}"), source=str(path)))
        i += 1 + nv + nf
    if not out:
        raise GrainReadError(path, "holds no polyhedron")
    return out


_SCRIPT = r'''# -*- coding: utf-8 -*-
"""Gravity deposition of grainshape polyhedra in a box, for YADE (tested with 2023.02a).

Run (headless, exits at the end):   yade -n -x $script_name     (add -jN for N threads)
Written by grainshape $version. Every parameter is at the top of this file: edit freely.
"""
import json
import math
import os
import sys
import time

import yade
from yade import ymport, utils

POLYHEDRA_FILE = $polyhedra_file       # written by grainshape.export.write_yade (relative to here)
RESULT_FILE = $result_file             # JSON summary written at the end (None: none)
SCALE = $scale                         # factor applied to the coordinates of the file
N_STEPS = $n_steps                     # time steps to run
DENSITY = $density                     # kg/m^3
YOUNG = $young                         # PolyhedraMat.young: contact stiffness kn = YOUNG / 2, N/m^3
POISSON = $poisson                     # ks = kn * POISSON
FRICTION_DEG = $friction_deg           # contact friction angle, degrees
DAMPING = $damping                     # NewtonIntegrator numerical damping
DT = $dt                               # time step, s (None: DT_SAFETY x critical step estimate)
DT_SAFETY = $dt_safety                 # fraction of the critical step estimate used when DT is None
GRAVITY = (0.0, 0.0, -$gravity)
BOX_MARGIN = $box_margin               # free space around the grid, times the largest grain size
RECORD_EVERY = $record_every           # steps between two kinetic energy records

mat = PolyhedraMat(density=DENSITY, young=YOUNG, poisson=POISSON,
                   frictionAngle=math.radians(FRICTION_DEG), label="grains")
O.materials.append(mat)
# yade -x sets sys.argv[0] to the script; relative file names are taken from its folder.
HERE = os.path.dirname(os.path.abspath(sys.argv[0])) if sys.argv and sys.argv[0] else os.getcwd()
grains = ymport.textPolyhedra(os.path.join(HERE, POLYHEDRA_FILE), material=mat, scale=SCALE)
ids = O.bodies.append(grains)


def world_vertices(b):
    return [b.state.pos + b.state.ori * v for v in b.shape.v]


def bounds(bodies):
    lo = [float("inf")] * 3
    hi = [-float("inf")] * 3
    for b in bodies:
        for v in world_vertices(b):
            for k in range(3):
                lo[k] = min(lo[k], v[k])
                hi[k] = max(hi[k], v[k])
    return lo, hi


lo, hi = bounds(O.bodies[i] for i in ids)
size = max(2.0 * max(v.norm() for v in O.bodies[i].shape.v) for i in ids)
margin = BOX_MARGIN * size
box_lo = [lo[0] - margin, lo[1] - margin, lo[2] - margin]
box_hi = [hi[0] + margin, hi[1] + margin, hi[2] + margin]
walls = [
    utils.wall(box_lo[2], axis=2, sense=1, material=mat),
    utils.wall(box_lo[0], axis=0, sense=1, material=mat),
    utils.wall(box_hi[0], axis=0, sense=-1, material=mat),
    utils.wall(box_lo[1], axis=1, sense=1, material=mat),
    utils.wall(box_hi[1], axis=1, sense=-1, material=mat),
]
wall_ids = O.bodies.append(walls)

O.engines = [
    ForceResetter(),
    InsertionSortCollider([Bo1_Polyhedra_Aabb(), Bo1_Wall_Aabb()]),
    InteractionLoop(
        [Ig2_Polyhedra_Polyhedra_PolyhedraGeom(), Ig2_Wall_Polyhedra_PolyhedraGeom()],
        [Ip2_PolyhedraMat_PolyhedraMat_PolyhedraPhys()],
        [Law2_PolyhedraGeom_PolyhedraPhys_Volumetric()],
    ),
    NewtonIntegrator(damping=DAMPING, gravity=GRAVITY),
    PyRunner(command="record()", iterPeriod=RECORD_EVERY),
]


def critical_time_step():
    """2 sqrt(m / k) for the lightest grain, with k = kn * L^2 the stiffness of a contact of
    area L^2 (L = V^(1/3)) under the volumetric law (force = kn * overlap volume, kn = YOUNG / 2)."""
    kn = 0.5 * YOUNG
    return min(2.0 * math.sqrt(b.state.mass / (kn * (b.state.mass / DENSITY) ** (2.0 / 3.0)))
               for b in (O.bodies[i] for i in ids))


O.dt = DT if DT is not None else DT_SAFETY * critical_time_step()

history = []


def record():
    history.append([O.iter, utils.kineticEnergy()])


def summary(wall_time, error=None):
    bodies = [O.bodies[i] for i in ids if O.bodies[i] is not None]
    pos = [[float(x) for x in b.state.pos] for b in bodies]
    vel = [[float(x) for x in b.state.vel] for b in bodies]
    box = [bounds([b]) for b in bodies]
    return {
        "yade_version": yade.config.version,
        "polyhedra_file": POLYHEDRA_FILE,
        "n_bodies_loaded": len(ids),
        "n_bodies_final": sum(1 for b in O.bodies if isinstance(b.shape, Polyhedra)),
        "ids": [b.id for b in bodies],
        "mass": [float(b.state.mass) for b in bodies],
        "initial_positions": initial_positions,
        "positions": pos,
        "velocities": vel,
        "angular_velocities": [[float(x) for x in b.state.angVel] for b in bodies],
        "body_lower": [[float(x) for x in bb[0]] for bb in box],
        "body_upper": [[float(x) for x in bb[1]] for bb in box],
        "box_lower": box_lo,
        "box_upper": box_hi,
        "gravity": list(GRAVITY),
        "dt": O.dt,
        "critical_time_step_estimate": critical_time_step(),
        "iterations": O.iter,
        "kinetic_energy_history": history,
        "kinetic_energy_final": utils.kineticEnergy(),
        "n_interactions": sum(1 for i in O.interactions if i.isReal),
        "grain_contacts": [[i.id1, i.id2] for i in O.interactions
                           if i.isReal and i.id1 in grain_ids and i.id2 in grain_ids],
        "vertices_final": [[[float(x) for x in v] for v in world_vertices(b)] for b in bodies],
        "wall_time_s": wall_time,
        "error": error,
    }


def write_result(data):
    if RESULT_FILE is None:
        return
    path = os.path.join(HERE, RESULT_FILE)
    tmp = path + ".tmp"
    with open(tmp, "w") as handle:
        json.dump(data, handle)
    os.replace(tmp, path)


initial_positions = [[float(x) for x in O.bodies[i].state.pos] for i in ids]
grain_ids = set(ids)
start = time.time()
try:
    O.run(N_STEPS, True)
except Exception as exc:  # report, then fail
    write_result(summary(time.time() - start, error=repr(exc)))
    sys.exit(1)
write_result(summary(time.time() - start))
'''


def write_yade_script(path: str | os.PathLike, polyhedra_file: str | os.PathLike, *,
                      result_file: str | None = "yade_result.json", scale: float = 1.0,
                      n_steps: int = 3000, dt: float | None = None, dt_safety: float = 0.2,
                      density: float = 2650.0,
                      young: float = 1e8, poisson: float = 0.3, friction_deg: float = 30.0,
                      damping: float = 0.4, gravity: float = 9.81, box_margin: float = 0.25,
                      record_every: int = 100) -> Path:
    """Write a YADE script that drops the polyhedra of ``polyhedra_file`` into a box.

    The script loads the grains with ``ymport.textPolyhedra`` (``PolyhedraMat``), builds a box
    of five walls (floor and four sides, open top) around the grid with ``box_margin`` times the
    largest grain size of free space, runs ``Ig2_Polyhedra_Polyhedra_PolyhedraGeom`` /
    ``Ig2_Wall_Polyhedra_PolyhedraGeom`` + ``Law2_PolyhedraGeom_PolyhedraPhys_Volumetric``
    (normal force proportional to the overlap volume) under gravity for ``n_steps`` steps and
    writes a JSON summary (body count, positions, velocities, bounds, kinetic energy history,
    wall time). Run it with ``yade -n -x script.py``.

    Parameters
    ----------
    path : path-like
        The script to write.
    polyhedra_file : path-like
        File written by :func:`write_yade` (absolute, or relative to the current folder); the
        script stores its path relative to the script's own folder.
    result_file : str or None
        JSON summary file (relative to the script's folder unless absolute); None: no summary.
    scale : float
        Passed to ``ymport.textPolyhedra`` (1 when :func:`write_yade` already scaled to metres).
    n_steps : int
        Time steps to run.
    dt : float, optional
        Time step in s. Default: ``dt_safety`` times the estimate ``2 sqrt(m / (kn L^2))`` of
        the critical step computed by the script for the lightest grain (``kn = young / 2``,
        ``L = V^(1/3)``; the volumetric law's force is ``kn`` times the overlap volume).
    dt_safety : float
        Fraction of the critical step estimate used when ``dt`` is None (0.2: stable in the
        deposition test and benchmark, docs/dem.md).
    density, young, poisson, friction_deg, damping, gravity : float
        Material (kg/m^3, N/m^3, -, degrees), numerical damping, gravity (m/s^2).
    box_margin : float
        Free space around the grid, relative to the largest grain size.
    record_every : int
        Steps between two kinetic energy records.

    Returns
    -------
    Path
    """
    path = Path(path)
    if not path.parent.is_dir():
        raise OutputError(path, "the folder of the output file does not exist")
    for name, value in (("n_steps", n_steps), ("record_every", record_every)):
        check_int(value, name, low=1)
    values = {
        "scale": _positive("scale", scale),
        "dt": None if dt is None else _positive("dt", dt),
        "dt_safety": _positive("dt_safety", dt_safety),
        "density": _positive("density", density), "young": _positive("young", young),
        "poisson": _positive("poisson", poisson, allow_zero=True),
        "friction_deg": _positive("friction_deg", friction_deg, allow_zero=True),
        "damping": _positive("damping", damping, allow_zero=True),
        "gravity": _positive("gravity", gravity, allow_zero=True),
        "box_margin": _positive("box_margin", box_margin, allow_zero=True),
    }
    if values["damping"] >= 1:
        raise ParameterError(f"`damping` must be in [0, 1), got {damping!r}")
    if values["friction_deg"] >= 90:
        raise ParameterError(f"`friction_deg` must be in [0, 90), got {friction_deg!r}")
    from string import Template

    # Stored relative to the script's folder, so that the folder can be moved as a whole.
    rel = os.path.relpath(os.path.abspath(polyhedra_file), os.path.abspath(path.parent))
    text = Template(_SCRIPT).substitute(
        script_name=path.name, version=__version__,
        polyhedra_file=repr(rel),
        result_file=repr(None if result_file is None else os.fspath(result_file)),
        n_steps=int(n_steps), record_every=int(record_every),
        **{k: repr(v) for k, v in values.items()},
    )
    with atomic_write(path, "w") as handle:
        handle.write(text)
    return path
