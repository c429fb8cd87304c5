"""Gravity settling of exported grains in LMGC90, through the PyPI package ``compas-lmgc90``.

``compas-lmgc90`` bundles the LMGC90 solver (rigid ``RBDY3`` bodies, ``POLYR`` convex
polyhedra, ``PRPRx`` polyhedron-polyhedron contact, non-smooth contact dynamics with the
``IQS_CLB`` law, gravity ``-z``) behind a Python binding. Which of its releases detects
contacts between bodies that move was measured (docs/dem.md, section 10;
benchmarks/lmgc90_detection.py): releases 0.1.7 to 0.1.9 select LMGC90's ``CpCundall``
common-plane detection, redone at every step, and settle falling, turned polyhedra; 0.1.10 and
0.1.11 select the ``STO`` face-to-face detection in its explicit mode, which finds contacts
once, at the first step, and then only between faces that are anti-parallel within 2.6
degrees: bodies that start apart, or touch by a vertex or an edge, fall through each other.
So this module takes 0.1.7 to 0.1.9 (``pip install --no-deps compas-lmgc90==0.1.9``, with
``compas``) and refuses the others with that reason.

:func:`settle_lmgc90` reads a ``--format lmgc90`` export (``index.json`` and
``grains/*.npz``, vertices relative to the grain's centroid, in metres), stacks the grains in a
column of :func:`~grainshape.export._common.column_side` cells per side (as the YADE
deposition does), closes the column with a fixed floor and four fixed walls (open top; both in
``_lmgc90_scene``), runs LMGC90 (in a child Python by default) and returns (and writes) a result in the layout of the YADE deposition's JSON, so that
:func:`grainshape.export.packing_measures` reads either.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

from .. import errors
from .._files import write_json
from .._params import check_float, check_int
from ..errors import DEMRunError, ParameterError
from ._lmgc90_scene import _index_path, _layout, _read_export

__all__ = ["settle_lmgc90", "compas_lmgc90_version", "LMGC90_SETTLE_RESULT",
           "COMPAS_LMGC90_RELEASES"]

#: Name of the result file :func:`settle_lmgc90` writes into the export folder.
LMGC90_SETTLE_RESULT = "lmgc90_result.json"
#: Releases of ``compas-lmgc90`` whose contact detection follows moving bodies (CpCundall).
COMPAS_LMGC90_RELEASES = ("0.1.7", "0.1.8", "0.1.9")


def compas_lmgc90_version() -> str | None:
    """The installed ``compas-lmgc90`` release, or None when it cannot be imported."""
    try:
        import compas_lmgc90
        from compas_lmgc90 import solver  # noqa: F401  (the compiled solver loads)
    except Exception:   # ImportError, or a binary that does not load on this machine
        return None
    return str(getattr(compas_lmgc90, "__version__", "unknown"))


#: The contact detection distance of compas-lmgc90 0.1.7 to 0.1.9 (fixed in its see table), m.
_ALERT = 1e-3
#: Default time step: a grain falling from the top of the column moves this share of the
#: alert distance in one step at most (an interpenetration made within one step stays).
_DT_ALERT = 0.8
_GRAVITY = 9.81

#: Grain pairs closer than this (m) count as touching in ``grain_contacts_geometric``.
_TOUCH = 1e-4


def _rotvec(m: np.ndarray) -> np.ndarray:
    from scipy.spatial.transform import Rotation

    return Rotation.from_matrix(m).as_rotvec()


def _run(index_path: Path, *, density: float, dt: float | None, n_steps: int | None,
         friction: float,
         gap: float, box_margin: float, wall_thickness: float | None,
         width: float | None, record_every: int, seed: int | None,
         theta: float) -> dict:
    from ..geometry import mass_properties
    from ..mesh import TriangleMesh

    version = compas_lmgc90_version()
    if version is None:
        raise ImportError("compas-lmgc90 is not installed (pip install compas "
                          "'compas-lmgc90==0.1.9' --no-deps)")
    if version not in COMPAS_LMGC90_RELEASES:
        raise DEMRunError(
            index_path,
            f"compas-lmgc90 {version} is installed; only {', '.join(COMPAS_LMGC90_RELEASES)} "
            "detect contacts between moving polyhedra (0.1.10 and 0.1.11 use LMGC90's explicit "
            "STO face-to-face detection: contacts found once, at the first step, between nearly "
            "parallel faces only; docs/dem.md section 10)")
    from compas.datastructures import Mesh
    from compas_lmgc90.solver import Solver

    index, grains = _read_export(index_path)
    n = len(grains)
    positions, lower, upper, walls, spacing, grid = _layout(grains, gap, box_margin,
                                                            wall_thickness, width)
    local = [TriangleMesh(v, f, name=name, unit="m") for name, v, f in grains]
    mp = mass_properties(local)
    mass = np.asarray(mp.volume) * density
    inertia0 = np.asarray(mp.inertia) * density          # (G, 3, 3) about the centroid
    shift = np.asarray(mp.centroid, dtype=np.float64)    # the volume centroid, about 0 here
    world0 = [v + p for (_, v, _), p in zip(grains, positions, strict=True)]

    class _Element:
        def __init__(self, mesh):
            self.modelgeometry = mesh

    class _Model:          # what Solver(model) reads: elements() with a modelgeometry mesh
        def __init__(self, meshes):
            self._elements = [_Element(m) for m in meshes]

        def elements(self):
            return iter(self._elements)

    meshes = [Mesh.from_vertices_and_faces(v.tolist(), f.tolist())
              for v, (_, _, f) in zip(world0, grains, strict=True)]
    meshes += [Mesh.from_vertices_and_faces(v.tolist(), f.tolist()) for v, f in walls]
    drop = float(positions[:, 2].max())                 # highest centroid above the floor
    impact = float(np.sqrt(2.0 * _GRAVITY * drop))      # fastest free-fall speed at the floor
    if dt is None:
        dt = _DT_ALERT * _ALERT / impact
    if n_steps is None:
        n_steps = int(np.ceil((2.0 * np.sqrt(2.0 * drop / _GRAVITY) + 0.25) / dt))
    solver = Solver(_Model(meshes), dt=dt, theta=theta, density=density)
    for w in range(n, n + len(walls)):
        for comp in ("Vx", "Vy", "Vz", "Rx", "Ry", "Rz"):
            solver.apply_velocity(w, comp, 0.0)
    solver.contact_law("IQS_CLB", float(friction))
    seeded = seed is not None and _seed_fortran_random(seed)
    solver.preprocess()
    engine = solver.lmgc90
    lmgc_mass = _lmgc90_masses(n)

    def state(res):
        c = np.asarray(res.bodies, dtype=np.float64)[:n]
        # body_frames: LMGC90's frame, 9 values column-major, read row-major: the transpose
        fr = np.asarray(res.body_frames, dtype=np.float64)[:n].reshape(n, 3, 3)
        return c, np.swapaxes(fr, 1, 2)

    init = engine.get_initial_state()
    c0 = np.asarray(init.init_bodies, dtype=np.float64)[:n]
    f0 = np.swapaxes(np.asarray(init.init_body_frames, dtype=np.float64)[:n].reshape(n, 3, 3),
                     1, 2)
    ref0 = positions + shift                              # our centroids in the scene
    history: list[list[float]] = []
    support: list[list[float]] = []
    prev = (c0, f0)
    ke = 0.0
    start, cpu_start = time.time(), time.process_time()
    error = None
    res = None
    try:
        for step in range(1, n_steps + 1):
            res = engine.compute_one_step()
            cur = state(res)
            if step % record_every == 0 or step == n_steps:
                ke = _kinetic_energy(prev, cur, f0, dt, mass, inertia0)
                history.append([step, ke])
                support.append([step, _contacts(res, n, touch=_TOUCH)["support_force_z"]])
            prev = cur
    except Exception as exc:     # report what was reached
        error = repr(exc)
    wall_time, cpu_time = time.time() - start, time.process_time() - cpu_start
    c, fr = prev
    rel = fr @ np.swapaxes(f0, 1, 2)                      # rotation since the start
    verts = [(w - c0[i]) @ rel[i].T + c[i] for i, w in enumerate(world0)]
    centres = np.array([(r - c0i) @ q.T + ci for r, c0i, q, ci
                        in zip(ref0, c0, rel, c, strict=True)])
    contacts = _contacts(res, n, touch=_TOUCH)
    try:
        solver.finalize()
    except Exception:
        pass
    return {
        "engine": "LMGC90 (compas-lmgc90)",
        "compas_lmgc90_version": version,
        "index_file": str(index_path),
        "n_bodies_loaded": n,
        "n_bodies_final": n,
        "names": [g[0] for g in grains],
        "mass": [float(m) for m in (lmgc_mass if lmgc_mass is not None else mass)],
        "mass_source": "LMGC90 RBDY3 get_mass" if lmgc_mass is not None else "density x volume",
        "initial_positions": ref0.tolist(),
        "positions": centres.tolist(),
        "body_lower": [v.min(axis=0).tolist() for v in verts],
        "body_upper": [v.max(axis=0).tolist() for v in verts],
        "box_lower": lower.tolist(),
        "box_upper": upper.tolist(),
        "grid": list(grid),
        "spacing": spacing,
        "gravity": [0.0, 0.0, -_GRAVITY],
        "dt": dt,
        "alert": _ALERT,
        "drop_height": drop,
        "impact_speed_max": impact,
        "theta": theta,
        "friction": friction,
        "seed": seed if seeded else None,
        "density": density,
        "iterations": int(history[-1][0]) if history else 0,
        "kinetic_energy_history": history,
        "kinetic_energy_final": ke,
        "support_force_history": support,
        "weight": float(mass.sum() * _GRAVITY),
        **contacts,
        "vertices_final": [v.tolist() for v in verts],
        "wall_time_s": wall_time,
        "cpu_time_s": cpu_time,
        "error": error,
    }


def _lmgc90_masses(n: int):
    """The masses LMGC90 computed for bodies 1..n (``RBDY3`` module function ``get_mass`` of
    the bundled library), or None when the library does not export it."""
    import ctypes

    try:
        from compas_lmgc90 import _lmgc90

        fn = ctypes.CDLL(_lmgc90.__file__).__rbdy3_MOD_get_mass
    except (ImportError, OSError, AttributeError):
        return None
    fn.restype = ctypes.c_double
    fn.argtypes = [ctypes.POINTER(ctypes.c_int)]
    return np.array([fn(ctypes.byref(ctypes.c_int(i + 1))) for i in range(n)])


def _seed_fortran_random(seed: int) -> bool:
    """Seed the Fortran random numbers of the bundled LMGC90 (its NLGS contact solver visits
    the contacts in a random order, ``quick_scramble_nlgs``, and nothing in the package seeds
    them: without this, two runs of the same specimen differ from about 1e-12 after a few
    hundred steps and end in different packings). Calls ``random_seed(put=...)`` of the
    gfortran runtime the package ships (``_gfortran_random_seed_i4``, with an array
    descriptor of libgfortran 8 and later); False when the symbol is not there."""
    import ctypes

    try:
        from compas_lmgc90 import _lmgc90

        fn = ctypes.CDLL(_lmgc90.__file__)._gfortran_random_seed_i4
    except (ImportError, OSError, AttributeError):
        return False

    class Dim(ctypes.Structure):
        _fields_ = [("stride", ctypes.c_ssize_t), ("lbound", ctypes.c_ssize_t),
                    ("ubound", ctypes.c_ssize_t)]

    class DType(ctypes.Structure):
        _fields_ = [("elem_len", ctypes.c_size_t), ("version", ctypes.c_int),
                    ("rank", ctypes.c_byte), ("type", ctypes.c_byte),
                    ("attribute", ctypes.c_short)]

    class Descriptor(ctypes.Structure):
        _fields_ = [("base", ctypes.c_void_p), ("offset", ctypes.c_ssize_t), ("dtype", DType),
                    ("span", ctypes.c_ssize_t), ("dim", Dim * 1)]

    size = ctypes.c_int(0)
    fn(ctypes.byref(size), None, None)
    if not 1 <= size.value <= 1024:
        return False
    rng = np.random.default_rng(seed)
    values = (ctypes.c_int * size.value)(*rng.integers(1, 2**31 - 1, size.value).tolist())
    # rank 1, type 1 (integer), 4-byte elements, indices 1..size, stride 1
    desc = Descriptor(ctypes.cast(values, ctypes.c_void_p), -1, DType(4, 0, 1, 1, 0), 4,
                      (Dim * 1)(Dim(1, 1, size.value)))
    fn(None, ctypes.byref(desc), None)
    back = (ctypes.c_int * size.value)()
    out = Descriptor(ctypes.cast(back, ctypes.c_void_p), -1, DType(4, 0, 1, 1, 0), 4,
                     (Dim * 1)(Dim(1, 1, size.value)))
    fn(None, None, ctypes.byref(out))
    return list(back) == list(values)


def _kinetic_energy(prev, cur, f0, dt, mass, inertia0) -> float:
    """Translational and rotational kinetic energy from the motion over the last step."""
    (c_a, f_a), (c_b, f_b) = prev, cur
    v = (c_b - c_a) / dt
    omega = _rotvec(f_b @ np.swapaxes(f_a, 1, 2)) / dt
    rel = f_b @ np.swapaxes(f0, 1, 2)
    inertia = rel @ inertia0 @ np.swapaxes(rel, 1, 2)
    rot = np.einsum("gi,gij,gj->g", omega, inertia, omega)
    return float(0.5 * (mass * np.einsum("gi,gi->g", v, v)).sum() + 0.5 * rot.sum())


def _contacts(res, n: int, touch: float) -> dict:
    """What the contacts of the last step say: grain-grain pairs (0-based, once) and
    grain-wall pairs that carry a compressive normal reaction, grain-grain pairs closer than
    ``touch`` (m), the vertical force of the floor and walls on the grains (N) and the
    smallest gap (m, negative: interpenetration)."""
    out = {"grain_contacts": [], "grain_contacts_geometric": [], "wall_contacts": [],
           "n_contact_points": 0, "support_force_z": 0.0, "min_gap": None,
           "min_gap_bodies": None}
    if res is None or not len(res.interaction_gap):
        return out
    bodies = np.asarray(res.interaction_bodies, dtype=np.int64).reshape(-1, 2) - 1
    rln = np.asarray(res.interaction_rloc, dtype=np.float64).reshape(-1, 3)[:, 1]
    gap = np.asarray(res.interaction_gap, dtype=np.float64)
    force = np.asarray(res.interaction_force_global, dtype=np.float64).reshape(-1, 3)
    grain, near, wall = set(), set(), set()
    support = 0.0
    for (a, b), r, g, f in zip(bodies, rln, gap, force, strict=True):
        lo, hi = sorted((int(a), int(b)))
        if hi < n:
            if r > 0:
                grain.add((lo, hi))
            if g <= touch:
                near.add((lo, hi))
        elif lo < n:
            if r > 0:
                wall.add((lo, hi - n))
            # the global force is the one on the candidate body ("cd", the first)
            support += float(f[2]) if int(a) < n else -float(f[2])
    out.update(grain_contacts=sorted(map(list, grain)),
               grain_contacts_geometric=sorted(map(list, near)),
               wall_contacts=sorted(map(list, wall)), n_contact_points=int((rln > 0).sum()),
               support_force_z=support, min_gap=float(gap.min()),
               min_gap_bodies=[int(x) for x in bodies[int(np.argmin(gap))]])
    return out


def settle_lmgc90(source, *, density: float, dt: float | None = None,
                  n_steps: int | None = None,
                  friction: float = 0.5, gap: float = 0.1, box_margin: float = 0.1,
                  wall_thickness: float | None = None, width: float | None = None,
                  record_every: int = 50, seed: int | None = 0,
                  theta: float = 0.5, result_file: str | os.PathLike | None = LMGC90_SETTLE_RESULT,
                  in_subprocess: bool = True, timeout: float = 1800.0) -> dict:
    """Drop the grains of an LMGC90 export into a box and let them settle, in LMGC90.

    Parameters
    ----------
    source : path-like
        A folder written by ``grainshape specimen --format lmgc90`` (or ``generate``), its
        ``lmgc90`` folder, or that folder's ``index.json``.
    density : float
        kg/m^3 of the grains (LMGC90 computes their masses from it and their volumes).
    dt, n_steps, theta
        Time step (s), number of steps and the theta of LMGC90's time integration. Default
        ``dt``: 0.8 x the 1 mm alert distance over the free-fall speed from the highest grain
        to the floor (a contact closer than the alert distance is found before the bodies
        interpenetrate; LMGC90 never undoes an interpenetration). Default ``n_steps``: twice
        that fall time plus 0.25 s.
    friction : float
        Coulomb coefficient of the ``IQS_CLB`` law (grain-grain and grain-wall).
    gap, box_margin, wall_thickness, width
        Column layout: relative free space between the bounding spheres of horizontal
        neighbours (and half of it, times the largest grain size, between layers), free space
        around the column relative to the largest grain size, the thickness of the floor and
        walls (default: the largest grain size) and the inner width of a square footprint in
        largest grain sizes (default: the YADE deposition's box, the column's vertex bounds
        with ``box_margin`` around).
    record_every : int
        Steps between two records of the kinetic energy.
    seed : int or None
        Seed of the Fortran random numbers with which LMGC90's contact solver orders the
        contacts (the same seed, the same run, bit for bit; None: the runtime's own seed,
        different at every run).
    result_file : path-like or None
        Where the result is written as JSON (relative to the export folder unless absolute).
    in_subprocess : bool
        Run LMGC90 in a child Python (default): LMGC90 keeps one simulation per process and a
        fatal error in it stops the whole process.

    Returns
    -------
    dict
        The YADE deposition's result layout (``positions``, ``initial_positions``,
        ``box_lower``/``box_upper`` (the inner faces of the floor and walls), ``mass``,
        ``grain_contacts``, ``vertices_final``, ``kinetic_energy_history`` /
        ``kinetic_energy_final``, ``wall_time_s``, ``error``...) plus the LMGC90 settings.
        :func:`grainshape.export.packing_measures` takes it.

    Raises
    ------
    GrainReadError
        ``source`` holds no LMGC90 export, or its index or a grain file is missing, corrupt or
        holds NaN (checked before LMGC90 starts).
    ParameterError
        An impossible setting (``density`` <= 0, a negative ``dt``...).
    DEMRunError
        The run failed: a release of compas-lmgc90 that cannot run it, the child process
        exited with an error, was killed or timed out, or left no result, or the end state
        holds NaN (a diverged run), or grains ended outside the box (through its floor or
        walls: 117 of 318 grains of a 42 kg ballast specimen fell through the floor in 1.2 s,
        docs/dem.md section 11). No result file is written then.
    ImportError
        compas-lmgc90 is not installed.
    """
    index_path = _index_path(source)
    params = {
        "density": check_float(density, "density", low=0.0, low_open=True),
        "dt": check_float(dt, "dt", low=0.0, low_open=True, none=True),
        "n_steps": check_int(n_steps, "n_steps", low=1, none=True),
        "friction": check_float(friction, "friction", low=0.0),
        "gap": check_float(gap, "gap", low=0.0),
        "box_margin": check_float(box_margin, "box_margin", low=0.0),
        "wall_thickness": None if wall_thickness is None else check_float(
            wall_thickness, "wall_thickness", low=0.0, low_open=True),
        "width": check_float(width, "width", low=0.0, low_open=True, none=True),
        "record_every": check_int(record_every, "record_every", low=1),
        "seed": check_int(seed, "seed", low=0, none=True),
        "theta": check_float(theta, "theta", low=0.5, high=1.0),
    }
    timeout = check_float(timeout, "timeout", low=0.0, low_open=True)
    _read_export(index_path)      # a broken export is refused here, before LMGC90 starts
    out = None
    if result_file is not None:
        out = Path(result_file)
        if not out.is_absolute():
            out = index_path.parent.parent / out if index_path.parent.name == "lmgc90" \
                else index_path.parent / out
    if in_subprocess:
        result = _run_child(index_path, params, timeout)
    else:
        result = _run(index_path, **params)
    _check_result(result, index_path)
    if out is not None:
        write_json(out, result, indent=None)
    return result


def _run_child(index_path: Path, params: dict, timeout: float) -> dict:
    """``_run`` in a child Python; its refusals re-raised as they were, its failures (exit
    code, signal, timeout, no or broken result) as :class:`DEMRunError`."""
    import tempfile

    with tempfile.TemporaryDirectory(prefix="grainshape-lmgc90-") as tmp:
        reply = Path(tmp) / "result.json"
        request = json.dumps({"index": str(index_path), "reply": str(reply), **params})
        # LMGC90 prints every body at every step on the standard output: not kept
        code = f"import sys; from {__name__} import _child; _child(sys.argv[1])"
        try:
            run = subprocess.run([sys.executable, "-c", code, request],
                                 stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True,
                                 errors="replace", timeout=timeout, stdin=subprocess.DEVNULL)
        except subprocess.TimeoutExpired:
            raise DEMRunError(index_path, f"the LMGC90 run did not end within {timeout:g} s "
                                          "(`timeout`); it was stopped") from None
        except OSError as exc:
            raise DEMRunError(index_path, "the LMGC90 child process could not start "
                                          f"({exc.strerror or exc})") from None
        try:
            text = reply.read_text(encoding="utf-8") if reply.is_file() else None
            data = None if text is None else json.loads(text)
        except (OSError, UnicodeDecodeError, ValueError):
            data = None
        if run.returncode == 2 and isinstance(data, dict) and "refused" in data:
            raise _refusal(data, index_path)
        tail = run.stderr.strip()[-2000:]
        if run.returncode != 0:
            how = (f"was killed by signal {-run.returncode}" if run.returncode < 0
                   else f"exited with code {run.returncode}")
            raise DEMRunError(index_path, f"the LMGC90 run {how}" + (f": {tail}" if tail else ""))
        if not isinstance(data, dict):
            what = "no result" if text is None else "an incomplete or corrupt result"
            raise DEMRunError(index_path, f"the LMGC90 run ended (exit code 0) with {what}"
                                          + (f": {tail}" if tail else ""))
        return data


def _refusal(data: dict, index_path: Path) -> Exception:
    """The error the child refused the run with, rebuilt in this process."""
    kind, message = str(data.get("refused")), str(data.get("message", ""))
    if kind == "ImportError":
        return ImportError(message)
    cls = getattr(errors, kind, None)
    if isinstance(cls, type) and issubclass(cls, errors.GrainshapeError):
        if data.get("problem") is not None:
            try:
                return cls(data.get("path"), data["problem"])
            except TypeError:
                pass
        elif cls is ParameterError:
            return cls(message)
    return DEMRunError(index_path, f"the LMGC90 run refused the export: {message}")


def _check_result(result: dict, index_path: Path) -> None:
    """Refuse a result whose end state is not finite (a diverged run) or that lacks it."""
    missing = [k for k in ("positions", "vertices_final", "box_lower", "box_upper")
               if not isinstance(result.get(k), list)]
    if missing:
        raise DEMRunError(index_path, f"the LMGC90 result lacks {', '.join(missing)}")
    try:
        bad = [k for k in ("positions", "kinetic_energy_final")
               if not np.isfinite(np.asarray(result.get(k), dtype=np.float64)).all()]
        bad += ["vertices_final"] * any(not np.isfinite(np.asarray(v, dtype=np.float64)).all()
                                        for v in result["vertices_final"])
    except (TypeError, ValueError):
        bad = ["positions or vertices_final (not numbers)"]
    if bad:
        raise DEMRunError(index_path, f"the LMGC90 run gave non-finite values (NaN or infinite) "
                                      f"in {', '.join(bad)}: the run diverged"
                                      + (f" ({result['error']})" if result.get("error") else "")
                                      + "; no result written")
    lost = _lost_grains(result)
    if lost:
        names = result.get("names") or []
        z = np.asarray(result["positions"], dtype=np.float64)[lost, 2]
        worst = lost[int(np.argmin(z))]
        name = names[worst] if worst < len(names) else f"grain #{worst}"
        raise DEMRunError(index_path, f"{len(lost)} of {len(result['positions'])} grains left "
                                      "the box through its floor or walls during the LMGC90 run "
                                      f"(centre outside the box at the end; lowest: {name} at "
                                      f"z = {float(z.min()):.3g} m, the floor at "
                                      f"{float(result['box_lower'][2]):.3g} m); no result written")


def _lost_grains(result: dict) -> list[int]:
    """Indices of the grains whose final centre is outside the box (below the floor's top or
    beyond a wall's inner face): LMGC90 let them through a wall."""
    c = np.asarray(result["positions"], dtype=np.float64).reshape(-1, 3)
    lo = np.asarray(result["box_lower"], dtype=np.float64)
    hi = np.asarray(result["box_upper"], dtype=np.float64)
    out = (c[:, 2] < lo[2]) | np.any(c[:, :2] < lo[:2], axis=1) | np.any(c[:, :2] > hi[:2], axis=1)
    return [int(i) for i in np.flatnonzero(out)]


def _child(request: str) -> None:
    """The child process of ``settle_lmgc90(in_subprocess=True)``: refusals (the package
    missing, a release that cannot run the export, a broken export) are written to the reply
    as ``{"refused": class, "message", "path", "problem"}`` with exit code 2."""
    req = json.loads(request)
    reply = Path(req.pop("reply"))
    try:
        res = _run(Path(req.pop("index")), **req)
    except (ImportError, errors.GrainshapeError) as exc:
        print(exc, file=sys.stderr)
        reply.write_text(json.dumps({"refused": type(exc).__name__, "message": str(exc),
                                     "path": getattr(exc, "path", None),
                                     "problem": getattr(exc, "problem", None)}),
                         encoding="utf-8")
        raise SystemExit(2) from None
    reply.write_text(json.dumps(res), encoding="utf-8")
