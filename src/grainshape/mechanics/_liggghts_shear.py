"""Direct shear in LIGGGHTS 3.8: a split box, a lid held at a normal stress by LIGGGHTS' servo
wall, the lower half box moved sideways. One LIGGGHTS run per normal stress, in the run's
``liggghts/shear_<s>kPa/`` (``in.mechanics``, the clumps' ``templates.in`` and sphere files,
the meshes, ``log.liggghts``, ``screen.txt``).

The box, ``W = shear_box`` wide (y) and ``L = shear_aspect W`` long (x, the shear direction),
with side walls at y = 0 and y = W, or periodic in y (``shear_periodic``: no side walls, the
domain's y extent is the period ``W``; LIGGGHTS' multisphere bodies cross it rigidly, checked on
a 10-grain run); each normal stress from its own deposition (``shear_own_deposition``: the
insertion seeds of the k-th stress are the k-th pair of primes of the run's seed) or from one
shared (the first pair). Atom types: 1 the grains, 2 the lower box, 3 the upper walls and the
collar, 4 the lid:

* ``lower.stl``: the floor and the four walls of the lower half up to the shear plane
  ``h_split`` (half the expected bed height, ``V / (0.6 L^2) / 2``) and a rim at
  ``h_split`` outside its x = 0 wall, ``u_max`` long (as the top of a thick wall: once the box
  has moved it closes the slot under the upper half's x = 0 wall, through which grains fell
  out); one mesh moved by ``fix move/mesh ... linear`` during the shear;
* ``upper.stl``: the four walls of the upper half from ``h_split + shear_gap`` to twice the
  expected bed height (the grains fall from higher, between plane walls at the box's sides
  that are removed once they are at rest), fixed and smooth (``upper_wall_friction``);
  ``collar.stl``: a fixed plate at that height outside the upper x = L wall, ``u_max`` long,
  over the part of the lower half that moves out from under the upper half;
* ``lid.stl``: a rough plate ``L - 2 g`` by ``W - 2 g`` (``g`` a quarter of the smallest
  sphere radius, so that no sphere passes beside it; the whole period ``W`` when periodic), a ``mesh/surface/stress/servo`` wall: LIGGGHTS moves it
  along z so that the grains push it with ``sigma L^2`` (``ctrlPV force``, ``target_val``,
  ``vel_max``, ``kp``: velocity ``vel_max kp (F - F_target) / F_target``, at most
  ``vel_max``). A servo wall may not be moved by another fix, which is why the lower half
  moves. LIGGGHTS takes one ``wall/gran`` fix of mesh walls: the lid's arrival replaces the
  box's by one of all four meshes. Every mesh has the ``stress`` module (the total force of
  the grains on it).

Stages: the grains are inserted once at random above the floor inside the box (as the settle
test), fall and come to rest (``ke_stop``); the plane walls go, the lid is created a sphere
radius above the highest grain and the servo brings it down until its force is within
``servo_tolerance`` of the target at a check (every 0.05 s, at most ``_MAX_TIME``);
``shear_start.dump``; the lower half moves in +x at ``shear_speed`` to ``shear_displacement
L``, recorded every ``record_steps`` steps in ``shear.txt`` (:data:`RECORD_COLUMNS`: the x and
z forces of the grains on the upper walls, the lid, the lower box and the collar, and the lid's
height, the servo's own position); ``shear_end.dump``.

What the measures use (``curves`` in ``state.json``): the shear force ``T`` is the x force of
the grains on the upper walls and the lid; the normal force on the shear plane is the servo's
set force plus the weight of the grains whose centre is above the plane at the start of the
shear, ``N = sigma L^2 + W_up`` (the lid's own force is noisy from one record point to the
next; how well it follows the set force is ``lid_force_error``, the median relative
deviation); ``tau = T / A`` and ``sigma_n = N / A`` over the shrinking contact area
``A = W (L - u)``. Checks kept: ``force_balance_x`` (median of the x forces' sum over the
shear force) and ``lost_grains``.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from .._files import atomic_write
from ..export._liggghts import (
    DUMP_FORMAT,
    _read_dump,
    deck_insertion,
    deck_preamble,
    liggghts_primes,
    release_templates,
    wall_law,
)
from ._liggghts import (
    _MAX_TIME,
    _bodies,
    _clumps,
    _loop,
    _write_templates,
    liggghts_exe,
    rayleigh_dt,
    run_deck,
)
from ._setup import MechanicsError

__all__ = ["run_liggghts_shear", "shear_script", "write_shear_meshes", "read_shear_record",
           "shear_geometry", "RECORD_COLUMNS"]

#: The columns of the shear record, as the script prints them (N, m).
RECORD_COLUMNS = ("step", "fx_upper", "fz_upper", "fx_lid", "fz_lid", "z_lid", "fx_lower",
                  "fz_lower", "fx_collar", "fz_collar")
_CHUNK_TIME = 0.05


def shear_geometry(grains, params, reach: float, r_min: float) -> dict:
    """The box of the test (m): length ``L`` (along the shear, x) and width ``W`` (y), the
    shear plane ``h_split``, insertion height, the top of the upper walls, the lid's inset
    ``g``, whether y is periodic, the domain."""
    W = float(params["shear_box"].value)
    L = W * float(params["shear_aspect"].value) if "shear_aspect" in params else W
    periodic = bool(params["shear_periodic"].value) if "shear_periodic" in params else False
    vol = float(np.sum(grains.mass_kg)) / grains.density
    h_bed = vol / (0.6 * L * W)
    h_split = 0.5 * h_bed
    gap = float(params["shear_gap"].value)
    n = grains.n
    h_ins = max(2.5 * reach, n * (4.0 / 3.0) * math.pi * reach ** 3 / (0.3 * L * W)) + reach
    top = h_ins + 2 * reach
    # the upper walls reach twice the expected bed height (the deposition is held by plane
    # walls at the same places, removed at rest), at least three grains above it
    wall_top = max(2.0 * h_bed, h_bed + 6 * reach)
    u_max = float(params["shear_displacement"].value) * L
    eps = 0.01 * reach
    # periodic in y: the domain's y extent is the period, the box's width
    ylo, yhi = (0.0, W) if periodic else (-eps - reach, W + reach + eps)
    return {"L": L, "W": W, "periodic_y": periodic, "h_split": h_split, "gap": gap,
            "eps": eps, "h_bed_expected": h_bed, "insertion_height": h_ins,
            "wall_top": wall_top, "lid_gap": 0.25 * r_min, "u_max": u_max,
            "domain": (-eps - reach - u_max, L + u_max + reach + eps, ylo, yhi,
                       -eps - reach, top + 2 * reach)}


def _rectangles_stl(path: Path, name: str, rects, cell: float) -> None:
    """An ASCII STL of rectangles ``(origin, edge_a, edge_b)``, each cut into cells at most
    ``cell`` along its shorter edge and 4 ``cell`` along its longer one (LIGGGHTS stops without
    a word on a mesh of slivers), two triangles a cell."""
    with atomic_write(path) as handle:
        handle.write("\n".join(_facets(name, rects, cell)) + "\n")


def _facets(name: str, rects, cell: float) -> list:
    """The lines of the STL of :func:`_rectangles_stl`."""
    lines = [f"solid {name}"]
    for o, a, b in rects:
        o, a, b = (np.asarray(x, dtype=np.float64) for x in (o, a, b))
        la, lb = float(np.linalg.norm(a)), float(np.linalg.norm(b))
        short = min(la, lb)
        n_short = max(1, int(math.ceil(short / cell)))
        width = short / n_short
        na = n_short if la <= lb else max(1, int(math.ceil(la / (4 * width))))
        nb = n_short if lb < la else max(1, int(math.ceil(lb / (4 * width))))
        for i in range(na):
            for j in range(nb):
                p0 = o + a * (i / na) + b * (j / nb)
                p1, p2, p3 = p0 + a / na, p0 + a / na + b / nb, p0 + b / nb
                for tri in ((p0, p1, p2), (p0, p2, p3)):
                    lines += [" facet normal 0 0 0", "  outer loop"]
                    lines += [f"   vertex {float(x)!r} {float(y)!r} {float(z)!r}"
                              for x, y, z in tri]
                    lines += ["  endloop", " endfacet"]
    lines.append(f"endsolid {name}")
    return lines


def write_shear_meshes(folder: Path, geo: dict) -> None:
    """``lower.stl``, ``collar.stl``, ``upper.stl`` and ``lid.stl`` (at z = 0; the script
    moves it above the grains at rest). Periodic in y: no walls at y = 0 and y = W, the
    floor, the x walls and the lid span the period."""
    L, W, hs, top, g = geo["L"], geo["W"], geo["h_split"], geo["wall_top"], geo["lid_gap"]
    periodic = geo.get("periodic_y", False)
    hu = hs + geo["gap"]
    cell = min(L, W) / 6
    X, Y, Z = np.eye(3)
    u = geo["u_max"] + geo["lid_gap"]
    ywalls = [] if periodic else [((0, 0, 0), L * X, hs * Z), ((0, W, 0), L * X, hs * Z)]
    _rectangles_stl(folder / "lower.stl", "lower", [
        ((0, 0, 0), L * X, W * Y),
        ((0, 0, 0), W * Y, hs * Z), ((L, 0, 0), W * Y, hs * Z), *ywalls,
        ((-u, 0, hs), u * X, W * Y)], cell)
    _rectangles_stl(folder / "collar.stl", "collar", [((L, 0, hu), u * X, W * Y)], cell)
    h = top - hu
    ywalls = [] if periodic else [((0, 0, hu), L * X, h * Z), ((0, W, hu), L * X, h * Z)]
    _rectangles_stl(folder / "upper.stl", "upper", [
        ((0, 0, hu), W * Y, h * Z), ((L, 0, hu), W * Y, h * Z), *ywalls], cell)
    gy = 0.0 if periodic else g
    _rectangles_stl(folder / "lid.stl", "lid", [((g, gy, 0), (L - 2 * g) * X,
                                                  (W - 2 * gy) * Y)], cell)


def _fail(what: str) -> str:
    return f'print "GRAINSHAPE FAILED {what}"\njump SELF finish\n'


_BOX = """\
fix lower all mesh/surface/stress file lower.stl type 2
fix upper all mesh/surface/stress file upper.stl type 3
fix collar all mesh/surface/stress file collar.stl type 3
fix wbox all {law} mesh n_meshes 3 meshes lower upper collar
# the deposition's walls: planes over the box's sides up to the insertion region (the mesh
# walls at the same places double the wall stiffness there, not its friction coefficient)
fix pxlo all {law} primitive type 2 xplane 0.0
fix pxhi all {law} primitive type 2 xplane {L!r}
{ywalls}compute zmax all reduce max z
"""

_SETTLE = ("unfix ins\n{release}thermo_style custom step atoms c_ke c_zmax\nrun {fall}\n"
           + _loop("a", "settle", "settled", "${{ke}} < {ke_stop!r}", "{chunks}",
                   _fail("NOT AT REST after {max_time!r} s (deposition)"))
           + 'print "GRAINSHAPE AT REST deposition step ${{st}}"\n')

_LID = """\
# the servo lid, a sphere radius above the highest grain, brought down to the normal stress
variable zlid equal c_zmax+{lid_above!r}
fix lid all mesh/surface/stress/servo file lid.stl type 4 move 0.0 0.0 ${{zlid}} &
    com {cx!r} {cy!r} ${{zlid}} ctrlPV force axis 0.0 0.0 1.0 target_val {target!r} &
    vel_max {vel_max!r} kp {kp!r}
# LIGGGHTS takes one mesh wall fix: the box's is replaced by one of the box and the lid
unfix pxlo
unfix pxhi
{unfix_y}unfix wbox
fix wall all {law} mesh n_meshes 4 meshes lower upper collar lid
variable fzl equal f_lid[3]
variable zl equal f_lid[9]
variable ferr equal abs(f_lid[3]/{force!r}-1.0)
thermo_style custom step atoms c_ke c_zmax v_fzl v_zl
run {chunk}
""" + _loop("k", "consolidate", "consolidated", "${{ferr}} < {tol!r}", "{chunks}",
            _fail("SERVO did not bring the lid to {force!r} N within {tol!r} in {max_time!r} "
                  "s")) + """\
print "GRAINSHAPE CONSOLIDATED step ${{st}} lid force ${{fzl}} N at z ${{zl}}"
write_dump all custom shear_start.dump id id_multisphere x y z radius mass modify format {fmt}
"""

_SHEAR = """\
# the lower half box moves in +x; the upper walls and the lid stay
variable fxu equal f_upper[1]
variable fzu equal f_upper[3]
variable fxl equal f_lid[1]
variable fxc equal f_collar[1]
variable fzc equal f_collar[3]
variable fxb equal f_lower[1]
variable fzb equal f_lower[3]
fix rec all print {record} "${{st}} ${{fxu}} ${{fzu}} ${{fxl}} ${{fzl}} ${{zl}} ${{fxb}} ${{fzb}} ${{fxc}} ${{fzc}}" &
    file {record_file} screen no title "# {columns} (N, m; forces of the grains on the walls)"
fix shear all move/mesh mesh lower linear {speed!r} 0.0 0.0
run {shear_steps}
print "GRAINSHAPE SHEARED step ${{st}}"
write_dump all custom shear_end.dump id id_multisphere x y z radius mass modify format {fmt}
label finish
print "GRAINSHAPE END"
"""

_HEAD = """\
# grainshape mechanics: direct shear at {sigma!r} Pa in LIGGGHTS (SI units: m, kg, s, Pa).
# Written by grainshape. Run in this folder:  liggghts -in in.mechanics
# atom types: 1 grains, 2 lower box (moves in +x), 3 upper box and servo lid
"""


def shear_script(sigma: float, p: dict, grains, geo: dict, *, n: int, seeds,
                 r_min: float, r_max: float, dt: float, ke_stop: float,
                 max_time: float) -> tuple[str, dict]:
    """The script of one normal stress (``p``: parameter values by name) and its settings."""
    L, W = geo["L"], geo["W"]
    periodic = geo.get("periodic_y", False)
    chunk = max(1, int(round(_CHUNK_TIME / dt)))
    chunks = int(math.ceil(max_time / _CHUNK_TIME))
    fall = int(math.ceil(math.sqrt(2 * geo["insertion_height"] / 9.81) / dt))
    force = float(sigma) * L * W
    speed = float(p["shear_speed"])
    shear_steps = int(math.ceil(geo["u_max"] / speed / dt))
    record = max(1, int(round(geo["u_max"] / 400 / speed / dt)))       # 400 points a curve
    law = wall_law(True)
    # types 1 grains, 2 lower box, 3 upper walls and collar (frictionless), 4 lid (rough)
    g, w = float(p["friction"]), float(p["wall_friction"])
    u, lid = float(p["upper_wall_friction"]), float(p["lid_friction"])
    friction = [[g, w, u, lid], [w, w, u, lid], [u, u, u, lid], [lid, lid, lid, lid]]
    eps = geo["eps"]
    region = (f"block {eps!r} {L - eps!r} {eps!r} {W - eps!r} {eps!r} "
              f"{geo['insertion_height']!r}")
    ywalls = "" if periodic else (f"fix pylo all {law} primitive type 2 yplane 0.0\n"
                                  f"fix pyhi all {law} primitive type 2 yplane {W!r}\n")
    unfix_y = "" if periodic else "unfix pylo\nunfix pyhi\n"
    text = (_HEAD.format(sigma=float(sigma))
            + deck_preamble(domain=geo["domain"], n_types=4, periodic_y=periodic,
                            skin=0.5 * r_min, young=p["young"], poisson=p["poisson"],
                            restitution=p["restitution"], friction=friction,
                            rolling=float(p["rolling_friction"]), dt=dt)
            + _BOX.format(law=law, L=L, ywalls=ywalls)
            + deck_insertion(n=n, seed_pdd=seeds[0], seed_ins=seeds[1], region=region,
                             thermo=max(1000, chunk), record=chunk)
            + _SETTLE.format(release=release_templates(n), fall=fall, chunk=chunk,
                             chunks=chunks, ke_stop=ke_stop, max_time=max_time)
            + _LID.format(lid_above=r_max, cx=0.5 * L, cy=0.5 * W, unfix_y=unfix_y,
                          target=-force, force=force,
                          vel_max=float(p["servo_vel_max"]), kp=float(p["servo_kp"]), law=law,
                          chunk=chunk, chunks=chunks, tol=float(p["servo_tolerance"]),
                          max_time=max_time, fmt=DUMP_FORMAT)
            + _SHEAR.format(record=record, record_file="shear.txt",
                            columns=" ".join(RECORD_COLUMNS), speed=speed,
                            shear_steps=shear_steps, fmt=DUMP_FORMAT))
    info = {"sigma": float(sigma), "target_force_N": force, "dt": dt, "chunk_steps": chunk,
            "record_steps": record, "shear_steps": shear_steps, "fall_steps": fall,
            "ke_stop_J": ke_stop, "max_time": max_time}
    return text, info


def read_shear_record(path: Path) -> np.ndarray:
    """The rows of a shear record (columns :data:`RECORD_COLUMNS`)."""
    from ..export._liggghts import _rows

    lines = path.read_text(encoding="utf-8").splitlines()
    return _rows(path, ["" if s.lstrip().startswith("#") else s for s in lines], 1,
                 len(RECORD_COLUMNS), " ".join(RECORD_COLUMNS))


def _curve(rows, info, geo, w_up, speed, dt) -> dict:
    """The shear curve of one record (see the module documentation)."""
    L, W = geo["L"], geo["W"]
    steps = rows[:, 0]
    u = speed * (steps - steps[0]) * dt
    area = W * (L - u)
    c = {k: rows[:, i] for i, k in enumerate(RECORD_COLUMNS)}
    t_force = c["fx_upper"] + c["fx_lid"]
    lid = c["fz_lid"]
    target = info["target_force_N"]
    n_force = np.full(len(u), target + w_up)
    return {"sigma": info["sigma"], "u": u.tolist(), "tau": (t_force / area).tolist(),
            "sigma_n": (n_force / area).tolist(), "h": c["z_lid"].tolist(),
            "lid_force_N": lid.tolist(), "target_force_N": target,
            "weight_above_plane_N": w_up,
            "lower_box_fx_N": c["fx_lower"].tolist(), "collar_fz_N": c["fz_collar"].tolist(),
            "upper_walls_fz_N": c["fz_upper"].tolist(),
            "lid_force_error": float(np.median(np.abs(lid / target - 1.0))),
            "lid_force_error_rms": float(np.sqrt(np.mean((lid / target - 1.0) ** 2))),
            "force_balance_x": float(
                np.median(np.abs(t_force + c["fx_lower"] + c["fx_collar"]))
                / max(float(np.median(np.abs(t_force))), 1e-300))}


def run_liggghts_shear(grains, params: dict, folder: Path, *, seed: int,
                       timeout: float = 3600.0) -> dict:
    """Direct shear of ``grains`` in LIGGGHTS at each normal stress of ``params``, one run in
    a folder ``folder/shear_<s>kPa`` each; the curves and settings for the measures."""
    test = "shear"
    exe = liggghts_exe(test, grains)
    p = {k: v.value for k, v in params.items()}
    cs = _clumps(grains, float(p["clump_error"]))
    # one pair of insertion seeds per normal stress (its own deposition), or the first pair
    # for every stress (one deposition shared)
    stresses = list(p["normal_stress"])
    primes = liggghts_primes(2 * len(stresses), start=32452843 + 1000 * (int(seed) % 100000))
    own = bool(p.get("shear_own_deposition", 0))
    curves, settings = [], {}
    for i, sigma in enumerate(stresses):
        seeds = primes[2 * i:2 * i + 2] if own else primes[:2]
        sub = folder / f"shear_{float(sigma) / 1e3:g}kPa"
        sub.mkdir(parents=True, exist_ok=True)
        local, reach, r_min = _write_templates(cs, sub)
        r_max = max(float(s[:, 3].max()) for s in local)
        geo = shear_geometry(grains, params, reach, r_min)
        write_shear_meshes(sub, geo)
        dt = rayleigh_dt(params, grains, r_min)
        ke_stop = float(p["ke_stop"]) * float(np.sum(grains.mass_kg)) * 9.81 * grains.d50
        text, info = shear_script(float(sigma), p, grains, geo, n=grains.n, seeds=seeds,
                                  r_min=r_min, r_max=r_max, dt=dt, ke_stop=ke_stop,
                                  max_time=_MAX_TIME)
        log = run_deck(exe, sub, text, test, grains, timeout)
        failed = next((s for s in log.splitlines() if s.startswith("GRAINSHAPE FAILED")), None)
        if failed:
            raise MechanicsError("liggghts", test, grains.folder,
                                 f"at {float(sigma):g} Pa: {failed[len('GRAINSHAPE FAILED '):]}"
                                 + (f" (kinetic energy over {ke_stop:.3g} J)"
                                    if "NOT AT REST" in failed else ""))
        if "GRAINSHAPE SHEARED" not in log:
            raise MechanicsError("liggghts", test, grains.folder,
                                 f"at {float(sigma):g} Pa LIGGGHTS ended before the end of the "
                                 f"shear (see {sub / 'screen.txt'})")
        start = _read_dump(sub / "shear_start.dump")
        bodies, centres, _ = _bodies(start, local)
        if len(bodies) != grains.n:
            raise MechanicsError("liggghts", test, grains.folder,
                                 f"{len(bodies)} bodies in shear_start.dump for {grains.n} "
                                 "grains (grains left the box)")
        mass = np.array([start[start[:, 1] == b][0, 6] for b in bodies])
        w_up = float(np.sum(mass[centres[:, 2] > geo["h_split"]]) * 9.81)
        rows = read_shear_record(sub / "shear.txt")
        if len(rows) < 10:
            raise MechanicsError("liggghts", test, grains.folder,
                                 f"at {float(sigma):g} Pa the shear record holds {len(rows)} "
                                 "rows")
        end = _read_dump(sub / "shear_end.dump")
        lost = grains.n - len(np.unique(end[:, 1]))
        curve = _curve(rows, info, geo, w_up, float(p["shear_speed"]), dt)
        curve.update(lost_grains=int(lost), insertion_seeds=[int(x) for x in seeds],
                     **{k: v for k, v in info.items() if k != "sigma"})
        curves.append(curve)
        settings = {k: (list(v) if isinstance(v, tuple) else v) for k, v in geo.items()}
    return {"engine": "liggghts", "curves": curves, **settings,
            "shear_box": settings["L"], "positions": centres.tolist()}
