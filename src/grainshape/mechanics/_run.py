"""``run_test``: one mechanical test of one specimen in one engine, written to one folder.

The folder (transactional: the complete result or the folder as it was) holds

* ``mechanics.csv``: ``test,engine,measure,value,unit,seed``, one row per measure;
* ``parameters.csv``: ``name,value,unit,reason``, every material and numerical parameter;
* ``state.json``: the end state the measures come from (positions in m, contacts, curves);
* ``mechanics.png``: the figure of the test;
* ``<engine>/``: the engine's own input and log files.
"""

from __future__ import annotations

import csv
import io
import json
import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from .._files import atomic_write
from ..errors import GrainshapeError
from ._measures import central_coordination, central_porosity, repose_angle, shear_measures
from ._setup import (
    MechanicsError,
    Parameter,
    check_parameters,
    default_parameters,
    read_specimen,
)

__all__ = ["MechanicsResult", "run_test", "MECHANICS_COLUMNS"]

MECHANICS_COLUMNS = ("test", "engine", "measure", "value", "unit", "seed")


@dataclass(frozen=True)
class MechanicsResult:
    """The measures of one test (``rows``: dicts of :data:`MECHANICS_COLUMNS`), its parameters
    and the files written (``output`` is the result folder, or None)."""

    test: str
    engine: str
    seed: int
    rows: list
    parameters: dict
    state: dict
    output: Path | None

    def value(self, measure: str) -> float:
        return next(float(r["value"]) for r in self.rows if r["measure"] == measure)


def _measure(test, engine, grains, params, state, seed) -> list:
    rows = []

    def add(name, value, unit):
        rows.append({"test": test, "engine": engine, "measure": name, "value": float(value),
                     "unit": unit, "seed": int(seed)})

    add("n_grains", grains.n, "-")
    add("d_max", grains.d_max, "m")
    inset = float(params["inset"].value)
    if test in ("settle", "repose"):
        pos = np.asarray(state["positions"])
        inside = _inside_function(state)
        round_ = test == "repose"          # the column in the lifted cylinder
        por = central_porosity(inside, state["box_lower"], state["box_upper"], pos, inset,
                               rng=seed, round_=round_)
        if por is None:
            raise MechanicsError(engine, test, grains.folder,
                                 f"the settled bed is less than two insets ({inset:.3g} m) "
                                 "high: too few grains for a central region")
        z, n_c = central_coordination(state["grain_contacts"], state["box_lower"],
                                      state["box_upper"], pos, inset, round_=round_)
        state["central_region"] = [list(map(float, por[2])), list(map(float, por[3]))]
        add("porosity", por[0], "-")
        add("porosity_stderr", por[1], "-")
        add("coordination", z, "contacts/grain")
        add("n_central", n_c, "-")
    if test == "repose":
        pts = _surface_points(state, final=True)
        centre = np.average(np.asarray(state["final_positions"])[:, :2], axis=0,
                            weights=grains.mass_kg)
        angle, rings = repose_angle(pts, centre, grains.d50)
        if not math.isfinite(angle):
            raise MechanicsError(engine, test, grains.folder,
                                 "the heap covers fewer than two rings of the polar grid: too "
                                 "few grains for a fit of its surface")
        state["rings"] = rings.tolist()
        add("angle_of_repose", angle, "deg")
        add("heap_height", float(np.max(rings[:, 1])), "m")
    if test == "shear":
        peaks, res, dil = [], [], []
        for curve in state["curves"]:
            m = shear_measures(curve["u"], curve["tau"], curve["h"],
                               curve.get("sigma_n", curve["sigma"]))
            kpa = f"{curve['sigma'] / 1e3:g}kPa"
            add(f"peak_friction_angle_{kpa}", m["peak_friction_angle"], "deg")
            add(f"residual_friction_angle_{kpa}", m["residual_friction_angle"], "deg")
            add(f"dilatancy_angle_{kpa}", m["dilatancy_angle"], "deg")
            if "sigma_n" in curve:       # LIGGGHTS: the servo lid and the shear plane's load
                add(f"normal_stress_on_plane_{kpa}", float(np.mean(curve["sigma_n"])), "Pa")
                add(f"lid_force_error_{kpa}", curve["lid_force_error"], "-")
            peaks.append(m["peak_friction_angle"])
            res.append(m["residual_friction_angle"])
            dil.append(m["dilatancy_angle"])
        add("peak_friction_angle", float(np.mean(peaks)), "deg")
        add("residual_friction_angle", float(np.mean(res)), "deg")
        add("dilatancy_angle", float(np.mean(dil)), "deg")
    return rows


def _inside_function(state):
    from ..export._packing import _inside_polyhedra, _inside_spheres

    if "spheres" in state:
        spheres = np.asarray(state["spheres"])
        return lambda p: _inside_spheres(p, spheres)
    return lambda p: _inside_polyhedra(p, state["vertices"])


def _surface_points(state, *, final):
    if "final_spheres" in state:
        s = np.asarray(state["final_spheres"])
        return np.column_stack([s[:, :2], s[:, 2] + s[:, 3]])        # sphere tops
    return np.concatenate([np.asarray(v) for v in state["final_vertices"]])


def _write_csv(path, header, rows):
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(header)
    for r in rows:
        w.writerow([r[k] if not isinstance(r[k], float) else repr(r[k]) for k in header])
    with atomic_write(path) as handle:
        handle.write(buf.getvalue())


def _figure(test, engine, state, rows, path, title):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(6, 4.2))
    if test == "settle":
        p = np.asarray(state["positions"])
        ax.scatter(p[:, 0], p[:, 2], s=8, c="0.3")
        (a, b) = state["central_region"]
        ax.add_patch(plt.Rectangle((a[0], a[2]), b[0] - a[0], b[2] - a[2], fill=False,
                                   color="C3", label="central region"))
        ax.set_xlabel("x (m)")
        ax.set_ylabel("z (m)")
        ax.set_aspect("equal")
        ax.legend(loc="upper right")
    elif test == "repose":
        r = np.asarray(state["rings"])
        used = r[:, 2] > 0
        ax.plot(r[:, 0], r[:, 1], "o", color="0.6", label="ring heights")
        ax.plot(r[used, 0], r[used, 1], "o", color="C0", label="fitted (0.15-0.85 H)")
        k = np.polyfit(r[used, 0], r[used, 1], 1)
        ax.plot(r[used, 0], np.polyval(k, r[used, 0]), "-", color="C3",
                label=f"{next(x['value'] for x in rows if x['measure'] == 'angle_of_repose'):.1f}"
                      " deg")
        ax.set_xlabel("distance from the heap axis (m)")
        ax.set_ylabel("free surface height (m)")
        ax.legend()
    else:
        ax2 = ax.twinx()
        for i, c in enumerate(state["curves"]):
            u = np.asarray(c["u"]) * 1e3
            ax.plot(u, np.asarray(c["tau"]) / np.asarray(c.get("sigma_n", c["sigma"])),
                    color=f"C{i}", label=f"tau/sigma, {c['sigma'] / 1e3:g} kPa")
            ax2.plot(u, (np.asarray(c["h"]) - c["h"][0]) * 1e3, "--", color=f"C{i}")
        ax.set_xlabel("shear displacement (mm)")
        ax.set_ylabel("tau / sigma (-)")
        ax2.set_ylabel("lid rise (mm), dashed")
        ax.legend(loc="lower right")
    ax.set_title(title, fontsize=9)
    fig.tight_layout()
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=110)
    plt.close(fig)
    with atomic_write(path, "wb") as handle:
        handle.write(buf.getvalue())


def run_test(specimen_dir, *, test: str, engine: str, seed: int = 0, output=None,
             parameters: dict | None = None, timeout: float = 3600.0,
             transactional: bool = True) -> MechanicsResult:
    """Run ``test`` (settle, repose, shear) on the specimen folder ``specimen_dir`` in
    ``engine`` (lmgc90, liggghts) and write the result folder ``output`` (None: nothing
    written). ``parameters``: values replacing defaults (``name -> value``; the reason then
    says so). ``seed``: the engine's random numbers (insertion, contact order).

    Raises :class:`MechanicsError` (engine missing, crash, no rest within the step limit,
    impossible parameter, specimen not readable) naming the engine, the test and the specimen;
    the output folder is then as it was. ``transactional=False``: ``output`` is written in
    place, for a caller already inside a staging folder (the command line).
    """
    from .._files import result_folder

    grains = read_specimen(specimen_dir, engine=engine, test=test)
    params = default_parameters(test, engine, grains)
    for name, value in (parameters or {}).items():
        if name not in params:
            raise MechanicsError(engine, test, specimen_dir, f"unknown parameter {name!r} "
                                 f"(known: {', '.join(params)})")
        old = params[name]
        params[name] = Parameter(name, value, old.unit, f"given (default {old.value!r}: "
                                                        f"{old.reason})")
    check_parameters(test, engine, grains, params)

    def run(folder: Path) -> MechanicsResult:
        try:
            if engine == "liggghts" and test == "shear":
                from ._liggghts_shear import run_liggghts_shear

                state = run_liggghts_shear(grains, params, folder / "liggghts", seed=seed,
                                           timeout=timeout)
            elif engine == "liggghts":
                from ._liggghts import run_liggghts

                state = run_liggghts(test, grains, params, folder / "liggghts", seed=seed,
                                     timeout=timeout)
            else:
                from ._lmgc90 import run_lmgc90

                state = run_lmgc90(test, grains, params, folder / "lmgc90", seed=seed,
                                   timeout=timeout)
        except GrainshapeError as exc:
            if isinstance(exc, MechanicsError):
                raise
            raise MechanicsError(engine, test, specimen_dir, str(exc)) from None
        except OSError as exc:
            raise MechanicsError(engine, test, specimen_dir,
                                 f"the engine could not run ({exc.strerror or exc})") from None
        rows = _measure(test, engine, grains, params, state, seed)
        _write_csv(folder / "mechanics.csv", MECHANICS_COLUMNS, rows)
        _write_csv(folder / "parameters.csv", ("name", "value", "unit", "reason"),
                   [{"name": p.name, "value": json.dumps(p.value), "unit": p.unit,
                     "reason": p.reason} for p in params.values()])
        with atomic_write(folder / "state.json") as handle:
            json.dump({"units": "SI (m, kg, s, Pa, J)", "test": test, "engine": engine,
                       "seed": seed, "specimen": str(specimen_dir), **state}, handle)
        _figure(test, engine, state, rows, folder / "mechanics.png",
                f"{test} in {engine}: {Path(specimen_dir).name}, {grains.n} grains, seed {seed}")
        return MechanicsResult(test=test, engine=engine, seed=seed, rows=rows,
                               parameters=params, state=state, output=None)

    if output is None:
        import tempfile

        with tempfile.TemporaryDirectory(prefix="grainshape-mechanics-") as tmp:
            return run(Path(tmp))
    with result_folder(output, "mechanics", transactional=transactional) as folder:
        result = run(Path(folder))
    return MechanicsResult(test=result.test, engine=result.engine, seed=seed, rows=result.rows,
                           parameters=params, state=result.state, output=Path(output))
