"""Direct shear in LMGC90 (compas-lmgc90 0.1.7-0.1.9), one normal stress per child process.

One simulation, driven by the binding's time functions (``Solver.apply_velocity`` and
``Solver.apply_force`` take ``[[t0, t1, ...], [v0, v1, ...]]``, piecewise linear):

* a square box ``L`` wide of fixed floor and lower walls up to ``h_split`` (half the expected
  bed height), and upper walls from ``h_split + 2 mm`` (a gap over the 1 mm alert distance)
  up to above the initial column; a lid slab inside the upper walls, above the column;
* ``0 .. t_dep``: the grains (convex polyhedra, a column of the box's footprint) and the lid
  fall under gravity; the lid's horizontal motion and its rotations are blocked;
* ``t_dep .. t_dep + t_ramp``: a downward force on the lid rises linearly to
  ``sigma L^2`` (minus the lid's weight), then holds;
* from ``t_shear``: the upper walls and the lid move in +x at ``shear_speed`` until the
  displacement is ``shear_displacement L``.

Recorded every ``record_every`` steps: the displacement of the upper box, the x force of the
grains on the upper walls and the lid (``tau = |F_x| / L^2``) and the lid height. The lid's vertical force
is imposed, so the normal stress on the sheared plane is ``sigma`` plus the weight of the grains
above it (stated, not corrected).
"""

from __future__ import annotations

import json
import subprocess
import sys
import tempfile
from pathlib import Path

import numpy as np

from ._setup import MechanicsError

__all__ = ["run_shear"]

_SEP = 2e-3          # m between fixed bodies (over the 1 mm alert distance)


def _child_run(req: dict) -> dict:
    from compas.datastructures import Mesh
    from compas_lmgc90.solver import Solver

    from ..export._lmgc90_settle import _ALERT, _seed_fortran_random, _slab

    grains = [np.asarray(v, dtype=np.float64) for v in req["grains"]]
    faces = [np.asarray(f, dtype=np.int64) for f in req["faces"]]
    n = len(grains)
    L, sigma, rho = req["width"], req["sigma"], req["density"]
    size = 2.0 * max(float(np.linalg.norm(v, axis=1).max()) for v in grains)
    spacing = 1.1 * size
    side = max(1, int(np.floor((L - 2 * _SEP) / spacing)))
    k = np.arange(n)
    cells = np.stack([k % side, (k // side) % side, k // side ** 2], axis=1)
    pos = (cells + 0.5) * spacing
    pos[:, :2] += 0.5 * (L - side * spacing)
    pos[:, 2] += 0.05 * size
    world = [v + p for v, p in zip(grains, pos, strict=True)]
    top = float(max(w[:, 2].max() for w in world))
    h_split = req["h_split"]
    t = 0.5 * size
    z_top = top + 2 * t + size
    bodies = [(w, f) for w, f in zip(world, faces, strict=True)]
    lower = [_slab((_SEP, _SEP, -t), (L - _SEP, L - _SEP, 0.0)),
             _slab((-t, -t, -t), (0.0, L + t, h_split)),
             _slab((L, -t, -t), (L + t, L + t, h_split)),
             _slab((_SEP, -t, -t), (L - _SEP, 0.0, h_split)),
             _slab((_SEP, L, -t), (L - _SEP, L + t, h_split))]
    zb = h_split + _SEP
    upper = [_slab((-t, -t, zb), (0.0, L + t, z_top)),
             _slab((L, -t, zb), (L + t, L + t, z_top)),
             _slab((_SEP, -t, zb), (L - _SEP, 0.0, z_top)),
             _slab((_SEP, L, zb), (L - _SEP, L + t, z_top))]
    lid = _slab((_SEP, _SEP, top + _SEP + 0.05 * size), (L - _SEP, L - _SEP,
                                                          top + _SEP + 0.05 * size + t))
    all_bodies = bodies + lower + upper + [lid]
    i_lower = list(range(n, n + 5))
    i_upper = list(range(n + 5, n + 9))
    i_lid = n + 9
    moving = set(i_upper) | {i_lid}

    class _E:
        def __init__(self, m):
            self.modelgeometry = m

    class _M:
        def __init__(self, ms):
            self._e = [_E(m) for m in ms]

        def elements(self):
            return iter(self._e)

    meshes = [Mesh.from_vertices_and_faces(v.tolist(), f.tolist()) for v, f in all_bodies]
    drop = top + t
    dt = req["dt_alert"] * _ALERT / max(float(np.sqrt(2 * 9.81 * drop)), req["speed"])
    t_dep = 2.0 * float(np.sqrt(2 * drop / 9.81)) + 0.25
    t_ramp = 0.2
    t_shear = t_dep + t_ramp + 0.2
    u_max = req["displacement"] * L
    t_end = t_shear + 0.05 + u_max / req["speed"]
    solver = Solver(_M(meshes), dt=dt, theta=req["theta"], density=rho)
    for w in i_lower:
        for c in ("Vx", "Vy", "Vz", "Rx", "Ry", "Rz"):
            solver.apply_velocity(w, c, 0.0)
    move = np.array([[0.0, t_shear, t_shear + 0.05, t_end + 1.0],
                     [0.0, 0.0, req["speed"], req["speed"]]])
    for w in i_upper:
        solver.apply_velocity(w, "Vx", move)
        for c in ("Vy", "Vz", "Rx", "Ry", "Rz"):
            solver.apply_velocity(w, c, 0.0)
    solver.apply_velocity(i_lid, "Vx", move)
    for c in ("Vy", "Rx", "Ry", "Rz"):
        solver.apply_velocity(i_lid, c, 0.0)
    area = (L - 2 * _SEP) ** 2
    lid_weight = rho * area * t * 9.81
    force = -(sigma * L * L - lid_weight)
    solver.apply_force(i_lid, "Fz", np.array([[0.0, t_dep, t_dep + t_ramp, t_end + 1.0],
                                              [0.0, 0.0, force, force]]))
    solver.contact_law("IQS_CLB", float(req["friction"]))
    _seed_fortran_random(int(req["seed"]))
    solver.preprocess()
    engine = solver.lmgc90
    n_steps = int(np.ceil(t_end / dt))
    rec = []
    every = max(1, int(req["record_every"]))
    error = None
    res = None
    try:
        for step in range(1, n_steps + 1):
            res = engine.compute_one_step()
            if step % every and step != n_steps:
                continue
            time_s = step * dt
            c = np.asarray(res.bodies, dtype=np.float64)
            fx = 0.0
            if len(res.interaction_gap):
                pairs = np.asarray(res.interaction_bodies, dtype=np.int64).reshape(-1, 2) - 1
                f = np.asarray(res.interaction_force_global, dtype=np.float64).reshape(-1, 3)
                for (a, b), fa in zip(pairs, f, strict=True):
                    # the force is the one on the candidate body (the first); the upper half
                    # is its walls and the lid, which moves with them
                    if a < n and b in moving:
                        fx -= float(fa[0])
                    elif b < n and a in moving:
                        fx += float(fa[0])
            rec.append([time_s, float(c[i_upper[0], 0]), fx,
                        float(c[i_lid, 2])])
    except Exception as exc:
        error = repr(exc)
    c = np.asarray(res.bodies, dtype=np.float64) if res is not None else None
    try:
        solver.finalize()
    except Exception:
        pass
    rec = np.asarray(rec)
    x0 = np.interp(t_shear, rec[:, 0], rec[:, 1]) if len(rec) else 0.0
    shear = rec[rec[:, 0] >= t_shear] if len(rec) else rec
    return {"sigma": sigma, "dt": dt, "n_steps": n_steps, "t_dep": t_dep, "t_shear": t_shear,
            "h_split": h_split, "width": L, "lid_weight_N": lid_weight, "error": error,
            "u": (shear[:, 1] - x0).tolist() if len(shear) else [],
            "tau": (np.abs(shear[:, 2]) / (L * L)).tolist() if len(shear) else [],
            "h": shear[:, 3].tolist() if len(shear) else [],
            "positions": [] if c is None else c[:n].tolist()}


def _child(path: str) -> None:
    req = json.loads(Path(path).read_text(encoding="utf-8"))
    out = _child_run(req)
    Path(req["reply"]).write_text(json.dumps(out), encoding="utf-8")


def run_shear(grains, polys, params: dict, folder: Path, *, seed: int,
              timeout: float) -> dict:
    """Direct shear of ``polys`` (convex polyhedra, m, centred) at each normal stress."""
    L = float(params["shear_box"].value)
    vol = float(np.sum(grains.mass_kg)) / grains.density
    h_split = max(0.5 * vol / (0.6 * L * L), 0.5 * grains.d50)
    curves = []
    for sigma in params["normal_stress"].value:
        reply = folder / f"shear_{sigma / 1e3:g}kPa.json"
        req = {"grains": [m.vertices.tolist() for m in polys],
               "faces": [m.faces.tolist() for m in polys], "width": L, "sigma": float(sigma),
               "density": grains.density, "friction": float(params["friction"].value),
               "theta": float(params["theta"].value), "dt_alert": float(params["dt_alert"].value),
               "speed": float(params["shear_speed"].value),
               "displacement": float(params["shear_displacement"].value), "h_split": h_split,
               "seed": int(seed), "record_every": 20, "reply": str(reply)}
        request = folder / f"shear_{sigma / 1e3:g}kPa_request.json"
        request.write_text(json.dumps(req), encoding="utf-8")
        code = f"import sys; from {__name__} import _child; _child(sys.argv[1])"
        with tempfile.TemporaryFile() as err:
            try:
                run = subprocess.run([sys.executable, "-c", code, str(request)],
                                     stdout=subprocess.DEVNULL, stderr=err, timeout=timeout,
                                     stdin=subprocess.DEVNULL)
            except subprocess.TimeoutExpired:
                raise MechanicsError("lmgc90", "shear", grains.folder,
                                     f"LMGC90 did not end within {timeout:g} s") from None
            err.seek(0)
            tail = err.read().decode("utf-8", "replace")[-1500:]
        if run.returncode != 0 or not reply.is_file():
            raise MechanicsError("lmgc90", "shear", grains.folder,
                                 f"the LMGC90 run at {sigma:g} Pa stopped (exit code "
                                 f"{run.returncode}): {tail}")
        out = json.loads(reply.read_text(encoding="utf-8"))
        if out["error"] or len(out["u"]) < 10:
            raise MechanicsError("lmgc90", "shear", grains.folder,
                                 f"the LMGC90 run at {sigma:g} Pa failed: {out['error']}")
        if not np.all(np.isfinite(out["tau"])):
            raise MechanicsError("lmgc90", "shear", grains.folder,
                                 f"the LMGC90 run at {sigma:g} Pa diverged (NaN forces)")
        curves.append(out)
    return {"engine": "lmgc90", "curves": curves, "shear_box": L, "h_split": h_split}
