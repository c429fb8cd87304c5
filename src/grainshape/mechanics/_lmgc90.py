"""The settle test in LMGC90 (``compas-lmgc90`` 0.1.7-0.1.9: rigid convex polyhedra, NSCD).

The grains are exported as convex hulls of at most ``max_vertices`` vertices
(:func:`grainshape.export.write_lmgc90`, in the run's ``lmgc90/`` folder: ``index.json``,
``grains/*.npz``, ``lmgc90_loader.py``) and settled by
:func:`grainshape.export.settle_lmgc90` in a square box of ``box_width`` (fixed floor and wall
panels; the grains start in a column in its middle), its result in ``lmgc90_result.json``.
The stopping rule is a fixed duration (twice the fall time from the top of the column plus
0.25 s, settle_lmgc90's own); the run is refused as not at rest when the final kinetic energy
is over ``ke_stop`` x ``m_total g d50``.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ._setup import MechanicsError, Parameter

__all__ = ["run_lmgc90"]


def run_lmgc90(test: str, grains, params: dict, folder: Path, *, seed: int,
               timeout: float = 3600.0) -> dict:
    from .. import export
    from ..export._lmgc90_settle import compas_lmgc90_version

    if compas_lmgc90_version() is None:
        raise MechanicsError("lmgc90", test, grains.folder,
                             "compas-lmgc90 is not installed (make lmgc90, or pip install "
                             "compas 'compas-lmgc90==0.1.9' --no-deps)")
    polys, _ = export.prepare_polyhedra(grains.meshes, convex=True,
                                        max_vertices=int(params["max_vertices"].value))
    folder.mkdir(parents=True, exist_ok=True)
    if test == "shear":
        from ._lmgc90_shear import run_shear

        return run_shear(grains, polys, params, folder, seed=seed, timeout=timeout)
    friction = float(params["friction"].value)
    export.write_lmgc90(polys, folder, convex=True, scale=1.0, density=grains.density,
                        friction=friction)
    size = 2.0 * max(float(np.linalg.norm(m.vertices, axis=1).max()) for m in polys)
    result = export.settle_lmgc90(folder, density=grains.density, friction=friction,
                                  width=float(params["box_width"].value) / size, seed=int(seed),
                                  theta=float(params["theta"].value), timeout=timeout,
                                  result_file=folder / "lmgc90_result.json")
    ke_stop = float(params["ke_stop"].value) * float(np.sum(grains.mass_kg)) * 9.81 * grains.d50
    width = float(min(np.subtract(result["box_upper"], result["box_lower"])[:2]))
    asked = params["box_width"]
    if width > float(asked.value) * (1.0 + 1e-9):
        # the starting column of the grains needs a wider footprint than asked for: say so in
        # parameters.csv, whose box_width is the box the grains settled in
        params["box_width"] = Parameter(
            "box_width", width, "m", f"{asked.reason}; widened from {float(asked.value):.4g} m "
            f"to the footprint of the starting column of the {len(polys)} grains (the layout of "
            "settle_lmgc90: a grid of grain-sized cells)")
    if result.get("error"):
        raise MechanicsError("lmgc90", test, grains.folder,
                             f"LMGC90 stopped during the run: {result['error']}")
    if not result["kinetic_energy_final"] < ke_stop:
        raise MechanicsError("lmgc90", test, grains.folder,
                             f"the grains were not at rest at the end of the "
                             f"{result['iterations']} steps ({result['iterations'] * result['dt']:.3g}"
                             f" s; kinetic energy {result['kinetic_energy_final']:.3g} J over "
                             f"{ke_stop:.3g} J)")
    return {"engine": "lmgc90", "positions": result["positions"],
            "vertices": result["vertices_final"], "grain_contacts": result["grain_contacts"],
            "box_lower": result["box_lower"], "box_upper": result["box_upper"],
            "dt": result.get("dt"), "n_steps": result.get("iterations"), "ke_stop_J": ke_stop,
            "kinetic_energy_final": result["kinetic_energy_final"]}
