"""What a mechanical test runs on: the specimen's grains, the box, and every parameter with its
reason (written to ``parameters.csv`` of each run).

A specimen folder is one written by ``grainshape specimen`` (``--source generator`` or
``originals``) with a mesh format (``--format stl|obj|ply``): its mesh files are the grains,
``properties.csv`` gives their unit and masses (hence the density). The engines' own grain
models are made here: convex polyhedra of at most ``max_vertices`` hull vertices for LMGC90,
multi-sphere clumps for LIGGGHTS.
"""

from __future__ import annotations

import csv
import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from .._result_files import PROPERTIES
from ..errors import GrainReadError, GrainshapeError, ParameterError

__all__ = ["MechanicsError", "Parameter", "SpecimenGrains", "read_specimen", "TESTS", "ENGINES",
           "ENGINES_OF", "default_parameters", "check_parameters"]

#: The tests, and the engines that run each (docs/dem.md, section 11).
TESTS = ("settle", "repose", "shear")
ENGINES = ("lmgc90", "liggghts")
ENGINES_OF = {"settle": ("lmgc90", "liggghts"), "repose": ("liggghts",),
              "shear": ("lmgc90", "liggghts")}


class MechanicsError(GrainshapeError):
    """A mechanical test cannot run or failed: the message names the engine, the test and the
    specimen folder, and says why (a missing engine, a crash, no rest within the step limit,
    an impossible parameter)."""

    def __init__(self, engine: str, test: str, specimen, problem: str):
        self.engine, self.test, self.problem = engine, test, problem
        self.specimen = None if specimen is None else str(specimen)
        super().__init__(f"{engine} {test} test of {self.specimen}: {problem}")

    def __reduce__(self):        # picklable (worker processes), with its fields
        return type(self), (self.engine, self.test, self.specimen, self.problem)


@dataclass(frozen=True)
class Parameter:
    """One material or numerical parameter of a run: value, unit and why this value."""

    name: str
    value: object
    unit: str
    reason: str


@dataclass(frozen=True)
class SpecimenGrains:
    """The grains of a specimen folder, in metres, centred on their volume centroids."""

    folder: Path
    meshes: list                 # TriangleMesh, unit "m", centroid at 0
    names: list
    mass_kg: np.ndarray
    density: float               # kg/m^3
    d_max: float                 # largest grain dimension (m): the largest vertex span
    d50: float                   # median equivalent diameter by mass (m)
    sieve_max: float = 0.0       # the largest sieve size of the grains (m; 0: not given)
    notes: list = field(default_factory=list)

    @property
    def n(self) -> int:
        return len(self.meshes)


#: the mesh files of a specimen folder (grainshape specimen --format stl, obj, ply)
MESH_SUFFIXES = (".stl", ".obj", ".ply", ".off")


def read_specimen(folder, *, engine: str = "", test: str = "") -> SpecimenGrains:
    """The grains of a ``grainshape specimen`` folder (mesh files and ``properties.csv``)."""
    from ..geometry import mass_properties
    from ..io import load_grains
    from ..specimen import unit_to_mm

    folder = Path(folder)
    props = folder / PROPERTIES
    if not folder.is_dir() or not props.is_file():
        raise MechanicsError(engine, test, folder, "not a specimen folder (no properties.csv; "
                                                   "grainshape specimen --format stl writes one)")
    try:
        with open(props, newline="", encoding="utf-8") as handle:
            rows = list(csv.DictReader(handle))
        mass = np.array([float(r["mass"]) for r in rows])
        sieve = [float(r["sieve_size"]) for r in rows if r.get("sieve_size")]   # mm
        unit = {r["unit"] for r in rows}
    except (OSError, KeyError, ValueError, csv.Error) as exc:
        raise MechanicsError(engine, test, folder, f"properties.csv has no readable mass and "
                                                   f"unit columns ({exc})") from None
    files = sorted(q for q in folder.iterdir()
                   if q.is_file() and q.suffix.lower() in MESH_SUFFIXES)
    try:
        loaded = load_grains(files, strict=True).grains if files else []
    except GrainshapeError as exc:
        raise MechanicsError(engine, test, folder, f"its grains cannot be read: {exc}") from None
    if len(loaded) != len(rows):
        raise MechanicsError(engine, test, folder,
                             f"{len(loaded)} mesh files for {len(rows)} rows of properties.csv "
                             "(write the specimen with --format stl, obj or ply)")
    names = [g.name for g in loaded]
    units = {g.unit for g in loaded if g.unit}
    grain_unit = units.pop() if len(units) == 1 else (unit.pop() if len(unit) == 1 else "")
    k = unit_to_mm(grain_unit, what=f"the grains of {folder}") * 1e-3
    order = {n: i for i, n in enumerate(r["name"] for r in rows)}
    if set(order) != set(names):
        raise GrainReadError(props, "names grains other than the folder's mesh files")
    mp = mass_properties(loaded)
    meshes = []
    for m, c in zip(loaded, np.asarray(mp.centroid), strict=True):
        meshes.append(m.with_(vertices=(m.vertices - c) * k, unit="m"))
    vol = np.asarray(mp.volume) * k ** 3
    m_sorted = mass[[order[n] for n in names]]
    density = float(np.median(m_sorted / vol))
    span = max(float(np.ptp(m.vertices, axis=0).max()) for m in meshes)
    d_eq = (6 * vol / math.pi) ** (1 / 3)
    o = np.argsort(d_eq)
    cum = np.cumsum(m_sorted[o]) / m_sorted.sum()
    d50 = float(d_eq[o][np.searchsorted(cum, 0.5)])
    sieve_max = 1e-3 * max(sieve) if sieve and np.all(np.isfinite(sieve)) else 0.0
    return SpecimenGrains(folder=folder, meshes=meshes, names=names, mass_kg=m_sorted,
                          density=density, d_max=span, d50=d50, sieve_max=sieve_max)


def _shear_box(engine: str, grains: SpecimenGrains) -> Parameter:
    """The shear box's width: LIGGGHTS' periodic box twice as long as wide on the footprint of
    a square box 5 sieve sizes wide; LMGC90's square box 5 sieve sizes wide."""
    size, what = ((grains.sieve_max, "largest sieve size (properties.csv sieve_size; 0.063 m "
                   "for 31.5/63 ballast)") if grains.sieve_max else
                  (grains.d_max, "longest grain dimension d_max (properties.csv has no "
                   "sieve_size)"))
    if engine == "liggghts":
        return Parameter("shear_box", round(5.0 * size / math.sqrt(2.0), 4), "m",
                         f"width (y, the period) 5 / sqrt(2) times the {what}, to 0.1 mm: with "
                         "shear_aspect 2 the box has the footprint of a square box 5 sieve "
                         "sizes wide (0.315 m for 31.5/63, the 300 mm boxes of ballast direct "
                         "shear tests), so that 300 grains make a bed of each half 2.7 d50 "
                         "high; 5 longest grain dimensions d_max would leave them a bed under "
                         "two grains high")
    return Parameter("shear_box", 5.0 * size, "m",
                     f"width and length 5 times the {what}: 0.315 m for 31.5/63 ballast, the "
                     "300 mm boxes of ballast direct shear tests; 5 longest grain dimensions "
                     "d_max would leave 300 grains a bed under two grains high")


def default_parameters(test: str, engine: str, grains: SpecimenGrains) -> dict:
    """Every parameter of a run with its reason (``name -> Parameter``)."""
    d = grains.d_max
    # the repose test's cylinder: a column about as tall as wide at a solid fraction of 0.6
    column = max(2.0 * d, (4.0 * float(np.sum(grains.mass_kg)) / grains.density
                           / (0.6 * math.pi)) ** (1 / 3))
    p = [
        Parameter("density", grains.density, "kg/m^3", "the specimen's (properties.csv mass "
                  "over the exact mesh volume)"),
        Parameter("friction", 0.6, "-", "Coulomb coefficient grain-grain (31 deg): granite "
                  "ballast surfaces, 0.5-0.7 in the ballast DEM literature; the same for every "
                  "shape, so that shape is the only difference between specimens"),
        Parameter("wall_friction", 0.3, "-", "box walls: smoother than the grains, as steel "
                  "boxes of laboratory tests"),
        Parameter("plate_friction", 0.9, "-", "the rough base plate of the heap (repose): grains "
                  "do not slide on it, so the heap's toe is set by grain-grain contacts"),
        Parameter("gravity", 9.81, "m/s^2", "Earth"),
        Parameter("box_width", 3.0 * d if test != "repose" else column, "m",
                  "settle: 3 d_max, so that the central region (inset d_max / 2 from every "
                  "wall) is 2 d_max wide" if test != "repose" else
                  "repose: the diameter D of the cylinder the column stands in before it is "
                  "lifted, about as tall as wide (pi D^3 / 4 = V_grains / 0.6, at least "
                  "2 d_max)"),
        Parameter("inset", 0.5 * d, "m", "the central region keeps this distance from the walls, "
                  "the floor and the bed's top: the layer ordered by a flat wall is about half "
                  "a grain thick"),
        Parameter("d_max", d, "m", "the largest grain dimension of the specimen (vertex span)"),
        Parameter("n_grains", grains.n, "-", "the specimen's"),
        Parameter("ke_stop", 1e-5, "-", "stopping rule: the run stops when the kinetic energy "
                  "is under this fraction of m_total g d50 (the energy of the whole specimen "
                  "lifted by one median grain size) at a check"),
    ]
    if test == "shear":
        p += [
            Parameter("normal_stress", (10e3, 30e3), "Pa", "two normal stresses, as ballast "
                      "under a sleeper at low confinement (10-30 kPa) in large direct shear "
                      "boxes"),
            _shear_box(engine, grains),
            Parameter("shear_displacement", 0.15, "-", "final shear displacement over the box "
                      "length: past the peak, into the residual state"),
            Parameter("shear_speed", 0.05, "m/s", "quasi-static: a grain moves 1/20 of its "
                      "size in the time it takes to fall its size under gravity"),
        ]
    if engine == "liggghts" and test == "shear":
        p += [
            Parameter("shear_aspect", 2.0, "-", "the box's length along the shear (x) over "
                      "its width (y): twice as long as wide, so that the box's ends, where "
                      "grains straddling the shear plane jam between the lower box and the "
                      "upper walls' edges, act on half as much plane per unit of area as in "
                      "a square box of the same footprint (docs/dem.md section 11: spheres "
                      "measured 41.6 degrees in the square box with side walls)"),
            Parameter("shear_periodic", 1, "-", "1: periodic in y, no side walls (the width "
                      "is the period): the box is only 1.6 to 2 longest grain dimensions "
                      "wide, and walls there would order the packing across most of it; "
                      "0: side walls at y = 0 and y = W"),
            Parameter("shear_own_deposition", 1, "-", "1: each normal stress from its own "
                      "deposition (its own insertion seeds), so that the mean over the "
                      "stresses averages two fabrics (with one deposition shared the two "
                      "stresses' peaks were correlated: 44.1 and 41.6 degrees for the real "
                      "stones' seed 0); 0: one deposition for every stress"),
            Parameter("shear_gap", 0.2 * grains.d50, "m", "the opening between the lower and "
                      "the upper half box, 0.2 d50: no grain passes it (the smallest sieve "
                      "size is 0.63 d50), and a grain straddling the shear plane at a wall is "
                      "not pinched on the upper wall's edge"),
            Parameter("upper_wall_friction", 0.0, "-", "the upper half box's walls (and the "
                      "collar) are smooth: friction there would carry part of the lid's load "
                      "past the shear plane as the upper half dilates (measured: up to twice "
                      "the lid's force with 0.3), so the normal stress on the plane would not "
                      "be the lid's"),
            Parameter("lid_friction", 0.6, "-", "the lid is as rough as the grains (the "
                      "toothed top platen of a shear box): the upper half's grains do not "
                      "slide under it"),
            Parameter("servo_vel_max", 0.5, "m/s", "the servo lid's largest speed (LIGGGHTS "
                      "requires it under skin / (2 dt), here about 30 m/s): 10 times the "
                      "shear speed, so that the lid follows the bed's dilation"),
            Parameter("servo_kp", 1.0, "-", "the servo's proportional gain: the lid moves at "
                      "servo_vel_max kp (F - F_target) / F_target, so a 10 % force error "
                      "moves it at 0.05 m/s, over the dilation rate of a shear at 0.05 m/s "
                      "(dh/du up to 0.3); higher gains make it ring on stiff contacts"),
            Parameter("servo_tolerance", 0.05, "-", "the lid's force is within this fraction "
                      "of sigma L^2 at a check (every 0.05 s) before the shear starts"),
        ]
    if engine == "liggghts" and test == "repose":
        p.append(Parameter("lift_speed", 0.1, "m/s", "the cylinder rises slowly against a "
                           "grain's free-fall speed sqrt(g d50) (about 0.7 m/s at d50 = 50 mm), "
                           "so that the heap forms by grains sliding off its flanks, not by "
                           "a collapse of the column (the lifted-cylinder test)"))
    if engine == "liggghts":
        p += [
            Parameter("young", 5e7, "Pa", "Hertz contacts soft enough for a time step of ~4e-5 "
                      "s at these sizes; overlaps at rest under 1 % of a sphere radius "
                      "(measured, docs/dem.md section 10)"),
            Parameter("poisson", 0.3, "-", "rock"),
            Parameter("restitution", 0.3, "-", "impacts of angular rock are strongly "
                      "dissipative; a quasi-static deposition"),
            Parameter("dt_fraction", 0.2, "-", "time step: 0.2 of the Rayleigh time of the "
                      "smallest sphere (LIGGGHTS' usual bound 0.2-0.3)"),
            Parameter("clump_error", 0.15, "-", "each clump's volume and principal moments "
                      "within 15 % of its grain's (export.clump_spheres, at most 12 spheres on a "
                      "20-cell grid: volume within 0.3 %, measured; 0.25 s per grain)"),
            Parameter("rolling_friction", 0.05, "-", "LIGGGHTS' cdt rolling resistance, the "
                      "same small value for every shape: without it a sphere rolls on the plate "
                      "for ever (the sphere control was not at rest after 8 s); 0.05 is far "
                      "under the resistance of angular grains' shape"),
        ]
    else:
        p += [
            Parameter("max_vertices", 24, "-", "convex hull reduced to 24 vertices: hull volume "
                      "within ~10 % (docs/dem.md section 1) at half the contact cost of 64"),
            Parameter("theta", 0.5, "-", "LMGC90's theta method, mid-point (energy "
                      "conserving between impacts)"),
            Parameter("alert", 1e-3, "m", "contact detection distance, fixed by compas-lmgc90"),
            Parameter("dt_alert", 0.8, "-", "time step: a grain moves at most 0.8 of the alert "
                      "distance per step at the highest speed of the run (free fall from the "
                      "top of the column), so no contact is missed"),
            Parameter("restitution", 0.0, "-", "IQS_CLB: inelastic impacts (the law of LMGC90's "
                      "ballast studies)"),
        ]
    return {x.name: x for x in p}


def check_parameters(test: str, engine: str, grains: SpecimenGrains, params: dict) -> None:
    """Refuse impossible settings with the reason, before any engine starts."""
    if test not in TESTS:
        raise ParameterError(f"`test` must be one of {', '.join(TESTS)}, got {test!r}")
    if engine not in ENGINES:
        raise ParameterError(f"`engine` must be one of {', '.join(ENGINES)}, got {engine!r}")
    if engine not in ENGINES_OF[test]:
        raise MechanicsError(engine, test, grains.folder, _NOT_IN[engine, test])
    for name in ("box_width", "shear_box"):
        if name in params and not params[name].value > grains.d_max:
            raise MechanicsError(engine, test, grains.folder,
                                 f"{name} {params[name].value:.4g} m is not larger than the "
                                 f"largest grain ({grains.d_max:.4g} m)")
    if "normal_stress" in params:
        s = params["normal_stress"].value
        numbers = isinstance(s, (list, tuple)) and all(
            isinstance(x, (int, float)) and not isinstance(x, bool) for x in s)
        if not numbers or len(s) < 2 or not all(np.isfinite(x) and x > 0 for x in s):
            raise MechanicsError(engine, test, grains.folder,
                                 f"the normal stresses must be two or more positive values in "
                                 f"Pa, got {s}")
    for name, low, high, closed in _RANGES:
        if name not in params:
            continue
        v = params[name].value
        ok = isinstance(v, (int, float)) and not isinstance(v, bool) and np.isfinite(v)
        ok = ok and (v >= low if closed else v > low) and v <= high
        if not ok:
            bound = f"{'>=' if closed else '>'} {low:g}" + (f" and <= {high:g}"
                                                             if high < np.inf else "")
            raise MechanicsError(engine, test, grains.folder, f"{name} must be {bound}, "
                                                              f"got {v!r}")


#: (name, low, high, low included) of the numerical parameters.
_RANGES = (("friction", 0.0, np.inf, True), ("wall_friction", 0.0, np.inf, True),
           ("plate_friction", 0.0, np.inf, True), ("rolling_friction", 0.0, np.inf, True),
           ("young", 0.0, np.inf, False), ("poisson", 0.0, 0.5, True),
           ("restitution", 0.0, 1.0, True), ("dt_fraction", 0.0, 1.0, False),
           ("clump_error", 0.0, 0.99, False), ("ke_stop", 0.0, np.inf, False),
           ("inset", 0.0, np.inf, True), ("max_vertices", 4, 10_000, True),
           ("theta", 0.5, 1.0, True), ("lift_speed", 0.0, np.inf, False),
           ("shear_speed", 0.0, np.inf, False), ("shear_displacement", 0.0, 0.5, False),
           ("servo_vel_max", 0.0, np.inf, False), ("servo_kp", 0.0, np.inf, False),
           ("servo_tolerance", 0.0, 1.0, False), ("shear_gap", 0.0, np.inf, True),
           ("upper_wall_friction", 0.0, np.inf, True), ("lid_friction", 0.0, np.inf, True),
           ("shear_periodic", 0, 1, True), ("shear_aspect", 0.0, np.inf, False), ("shear_own_deposition", 0, 1, True))


#: Why an engine does not run a test.
_NOT_IN = {
    ("lmgc90", "repose"): (
        "not built yet in LMGC90: the binding can drive walls (Solver.apply_velocity takes a "
        "velocity or a time function per body, so a box can be lifted), but the lifted-box "
        "run is not written; the repose test runs in LIGGGHTS"),
}
