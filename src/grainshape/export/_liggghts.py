"""LIGGGHTS multisphere export: the templates, a deposition input script and its result.

Checked against the real LIGGGHTS-PUBLIC 3.8.0 (Debian package ``liggghts``; docs/dem.md,
section 10). What LIGGGHTS needs, read in ``fix_template_multisphere.cpp`` and ``random.cpp``
and seen in runs:

* every random seed (templates, distribution, insertion) a distinct prime above 10,000, or
  LIGGGHTS stops ("It is required that the random seed value is > 10000 and a prime number");
* ``mass`` and ``inertia_tensor`` together, and then ``use_density`` or ``use_volume``, or it
  stops ("have to use either 'use_volume' or 'use_density' ..."). grainshape writes
  ``use_density``: LIGGGHTS takes the given mass and inertia tensor as they are, the volume as
  mass / density (the real grain's), and the sphere coordinates as given, their origin being
  the centre of mass (no Monte Carlo shift of the spheres). With ``use_volume`` LIGGGHTS would
  move the spheres to the Monte Carlo centroid of their union and change the density;
* template ``type`` values 1..N, consecutive and unique; one ``fix multisphere``; the
  ``spheres file`` paths relative to the folder LIGGGHTS runs in (``liggghts/``).

The script (:func:`write_liggghts_script`, ``liggghts/in.deposit``) inserts every template once
(``particledistribution/discrete/numberbased`` with equal weights, whose exact-number draw gives
one of each) with ``insert/pack`` in a box of five ``wall/gran`` planes, Hertz contact with
history, gravity -z, and writes ``initial.dump`` and ``final.dump`` (spheres: atom id, body
``id_multisphere``, position, radius, body mass), ``contacts.dump`` (sphere pairs in contact at
the end, ``compute pair/gran/local id``), ``kinetic_energy.txt`` (``compute ke/multisphere``)
and ``log.liggghts``. :func:`read_liggghts_deposit` reads them into the layout of the YADE
results, for :func:`grainshape.export.packing_measures`.
"""

from __future__ import annotations

import math
import os
import re
from pathlib import Path

import numpy as np

from .._files import atomic_write
from ..errors import DEMRunError, GrainReadError, ParameterError

__all__ = ["liggghts_primes", "write_liggghts_script", "read_liggghts_deposit"]

#: The first seed; LIGGGHTS' own hint lists 15485863 among valid seeds.
FIRST_SEED = 15485863


def _is_prime(n: int) -> bool:
    if n < 2 or n % 2 == 0:
        return n == 2
    k = 3
    while k * k <= n:
        if n % k == 0:
            return False
        k += 2
    return True


def liggghts_primes(n: int, start: int = FIRST_SEED) -> list[int]:
    """The ``n`` primes from ``start`` on: LIGGGHTS seeds (distinct primes > 10,000)."""
    out, k = [], max(int(start), 10007)
    while len(out) < n:
        if _is_prime(k):
            out.append(k)
        k += 1
    return out


#: Monte Carlo points of a template. With ``mass``, ``inertia_tensor`` and ``use_density``
#: given, LIGGGHTS-PUBLIC 3.8 uses them only for the spheres' volume weights of CFD coupling
#: (``FixTemplateMultisphere::calc_volumeweight``), nothing of the DEM run: 10^5 (under it
#: LIGGGHTS warns) gives the same run to the last bit as 10^6 (docs/dem.md section 11,
#: "Cost of a LIGGGHTS run") in a tenth of the time (10^6 took about 30 s for 454 templates).
TEMPLATE_NTRY = 100000


def template_line(i: int, seed: int, stem: str, n_spheres: int, density: float, mass: float,
                  inertia) -> str:
    """One ``fix particletemplate/multisphere`` line (mass, inertia, ``use_density``)."""
    t = np.asarray(inertia, dtype=float).tolist()
    return (f"fix pts{i} all particletemplate/multisphere {seed} atom_type 1 "
            f"density constant {float(density)!r} nspheres {int(n_spheres)} "
            f"ntry {TEMPLATE_NTRY} "
            f"spheres file {stem}.txt scale 1.0 type {i + 1} "
            f"mass {float(mass)!r} use_density inertia_tensor "
            f"{t[0][0]!r} {t[0][1]!r} {t[0][2]!r} {t[1][1]!r} {t[1][2]!r} {t[2][2]!r}")


def _pair_table(value, n_types: int) -> str:
    """``peratomtypepair`` values: a scalar for every pair, or an ``n_types`` x ``n_types``
    nested list, row by row."""
    rows = value if isinstance(value, (list, tuple)) else [[value] * n_types] * n_types
    return " ".join(f"{float(x)!r}" for row in rows for x in row)


def deck_preamble(*, domain, n_types: int, skin: float, young: float, poisson: float,
                  restitution, friction, rolling=None, dt: float,
                  periodic_y: bool = False) -> str:
    """The opening of a grainshape LIGGGHTS script: SI units, the domain box ``domain``
    ((lo, hi) per axis, 6 values), ``n_types`` atom types, the Hertz contact law with history
    (and LIGGGHTS' ``cdt`` rolling resistance when ``rolling`` is given), the materials
    (``restitution``, ``friction``, ``rolling``: a scalar or an ``n_types`` x ``n_types``
    table), the time step and gravity -z; ``periodic_y``: the domain is periodic in y."""
    law = "hertz tangential history" + (" rolling_friction cdt" if rolling is not None else "")
    lines = [
        "atom_style granular", "atom_modify map array",
        "boundary f p f" if periodic_y else "boundary f f f", "newton off",
        "communicate single vel yes", "units si", "",
        "region domain block " + " ".join(f"{float(x)!r}" for x in domain) + " units box",
        f"create_box {n_types} domain", f"neighbor {float(skin)!r} bin", "neigh_modify delay 0",
        "",
        "fix m1 all property/global youngsModulus peratomtype "
        + " ".join([f"{float(young)!r}"] * n_types),
        "fix m2 all property/global poissonsRatio peratomtype "
        + " ".join([f"{float(poisson)!r}"] * n_types),
        f"fix m3 all property/global coefficientRestitution peratomtypepair {n_types} "
        + _pair_table(restitution, n_types),
        f"fix m4 all property/global coefficientFriction peratomtypepair {n_types} "
        + _pair_table(friction, n_types)]
    if rolling is not None:
        lines.append(f"fix m5 all property/global coefficientRollingFriction peratomtypepair "
                     f"{n_types} " + _pair_table(rolling, n_types))
    lines += [f"pair_style gran model {law}", "pair_coeff * *", f"timestep {float(dt)!r}",
              "fix gravi all gravity 9.81 vector 0.0 0.0 -1.0", ""]
    return "\n".join(lines) + "\n"


def wall_law(rolling: bool) -> str:
    """``fix ... wall/gran`` with the contact law of :func:`deck_preamble`."""
    return "wall/gran model hertz tangential history" + (" rolling_friction cdt" if rolling
                                                         else "")


def deck_insertion(*, n: int, seed_pdd: int, seed_ins: int, region: str, thermo: int,
                   record: int) -> str:
    """Every template of ``templates.in`` inserted once (number-based weights 1/N, drawn
    exactly for N insertions) by ``insert/pack`` in ``region`` (a LIGGGHTS region body, e.g.
    ``block x0 x1 y0 y1 z0 z1``), the multisphere integration, the kinetic energy and contact
    computes, a first step and ``initial.dump``, and the kinetic energy record every
    ``record`` steps (``kinetic_energy.txt``)."""
    weights = " ".join(f"pts{i} {1.0 / n!r}" for i in range(n))
    return f"""\
include templates.in
# every template once: number-based weights 1/N, drawn exactly for N insertions
fix pdd all particledistribution/discrete/numberbased {seed_pdd} {n} {weights}
region ins {region} units box
fix ins all insert/pack seed {seed_ins} distributiontemplate pdd insert_every once &
    overlapcheck yes all_in yes particles_in_region {n} region ins ntry_mc 10000
fix ms all multisphere
compute cc all pair/gran/local id
compute ke all ke/multisphere
variable ke equal c_ke
variable st equal step

thermo_style custom step atoms c_ke
thermo {thermo}
thermo_modify lost error norm no

run 1
write_dump all custom initial.dump id id_multisphere x y z radius mass modify format {DUMP_FORMAT}
fix rec all print {record} "${{st}} ${{ke}}" file kinetic_energy.txt screen no title "# step ke_J"
"""


def release_templates(n: int) -> str:
    """The deck lines that remove the distribution ``pdd`` and the ``n`` templates once they
    are inserted (after ``unfix ins``, which refers to them). The bodies keep their masses,
    inertia and spheres, and the set-up of every later ``run`` no longer checks each template
    against every other (LIGGGHTS' ``FixTemplateMultisphere::init``, whose time grows as the
    fourth power of the number of templates: about 50 s a run for 454).

    Not the same bits: the distribution takes part in the set-up of a run too (without it
    LIGGGHTS reports another memory use of its neighbour structures), so a run of colliding
    grains then follows another trajectory of the same physics (a heap of 50 real grains: 3.7
    degrees instead of 3.4; the direct shear of 40 grains differs from the first record on;
    of 16 stresses of the study's wide box, 454 and 556 grains, 11 came out the same to the
    last bit, and one stress of the default box, 318 grains). The
    direct shear, with four set-ups a stress, releases them (docs/dem.md section 11, "Cost of
    a LIGGGHTS run"); the other decks keep them, and their runs of before."""
    return ("# the distribution and the templates served the insertion only (the set-up of "
            "a run\n# checks every template against all the others)\nunfix pdd\n"
            + "".join(f"unfix pts{i}\n" for i in range(n)))


#: The number format of the dumps (atom id, body id, x y z, radius, body mass).
DUMP_FORMAT = '"%d %d %.12e %.12e %.12e %.12e %.12e"'

_SCRIPT_HEAD = """\
# Gravity deposition of grainshape multisphere clumps, for LIGGGHTS (tested with
# LIGGGHTS-PUBLIC 3.8.0, Debian package liggghts). Written by grainshape; edit freely.
# Run in this folder:  liggghts -in in.deposit
# SI units; the templates (templates.in) give each grain's real mass and inertia tensor about
# its centre of mass; the sphere files are in the grain's axes, origin at the centre of mass.
# Box: walls at x {xlo!r} {xhi!r}, y {ylo!r} {yhi!r}, floor z {zlo!r}, open top.
# Time step: {dt_fraction!r} of the Rayleigh time of the smallest sphere ({r_min!r} m).

"""

_SCRIPT_WALLS = """\
fix floor all {law} primitive type 1 zplane {zlo!r}
fix wxlo all {law} primitive type 1 xplane {xlo!r}
fix wxhi all {law} primitive type 1 xplane {xhi!r}
fix wylo all {law} primitive type 1 yplane {ylo!r}
fix wyhi all {law} primitive type 1 yplane {yhi!r}

"""

_SCRIPT_TAIL = """\
run {n_steps}
write_dump all custom final.dump id id_multisphere x y z radius mass modify format {fmt}
dump contacts all local 1 contacts.dump c_cc[1] c_cc[2]
run 0
"""


def write_liggghts_script(path: str | os.PathLike, cs, *, young: float = 5e7,
                          poisson: float = 0.3, restitution: float = 0.3,
                          friction: float = 0.577, dt_fraction: float = 0.2,
                          settle_time: float = 0.6, record_every: int = 500,
                          cell: float = 2.2, stack: float = 1.6) -> Path:
    """``in.deposit``: the deposition of every clump of ``cs`` (a
    :class:`~grainshape.export.ClumpSet`) once, in a box, for ``liggghts -in in.deposit`` run
    in the folder of ``templates.in`` (see the module documentation). The box footprint is
    ``column_side(n)`` cells of ``cell`` bounding radii a side (bounding radius: the largest
    distance from a grain's centre of mass to its spheres' surface), as the YADE deposition's
    column; the insertion region above the floor is ``stack`` bounding radii tall per grain
    and cell of the footprint (``insert/pack`` places the grains at random in it). The run
    lasts twice the fall time from the top of that region plus ``settle_time`` seconds."""
    from ._common import column_side
    from ._rigid import metres_per

    n = len(cs.clumps)
    if n == 0:
        raise ParameterError("no clumps to deposit")
    k = metres_per(cs.unit)
    reach = max(float(np.max(np.linalg.norm(c.centres - cs.centroids[i], axis=1) + c.radii))
                for i, c in enumerate(cs.clumps)) * k
    r_min = min(float(c.radii.min()) for c in cs.clumps) * k
    side = column_side(n)
    width = side * cell * reach
    height = max(2.0, math.ceil(n / side ** 2) * stack) * reach
    shear = young / (2 * (1 + poisson))
    rayleigh = math.pi * r_min * math.sqrt(cs.density / shear) / (0.1631 * poisson + 0.8766)
    dt = float(f"{dt_fraction * rayleigh:.3g}")
    fall = math.sqrt(2 * height / 9.81)
    n_steps = int(math.ceil((2 * fall + settle_time) / dt / record_every)) * record_every
    seeds = liggghts_primes(n + 2)
    eps = 0.01 * reach
    text = (_SCRIPT_HEAD.format(xlo=0.0, xhi=width, ylo=0.0, yhi=width, zlo=0.0,
                                dt_fraction=float(dt_fraction), r_min=r_min)
            + deck_preamble(domain=(-eps, width + eps, -eps, width + eps, -eps,
                                    height + 2 * reach), n_types=1, skin=0.5 * r_min,
                            young=young, poisson=poisson, restitution=restitution,
                            friction=friction, dt=dt)
            + _SCRIPT_WALLS.format(law=wall_law(False), xlo=0.0, xhi=width, ylo=0.0,
                                   yhi=width, zlo=0.0)
            + deck_insertion(n=n, seed_pdd=seeds[n], seed_ins=seeds[n + 1],
                             region=f"block {eps!r} {width - eps!r} {eps!r} {width - eps!r} "
                                    f"{eps!r} {height!r}",
                             thermo=max(1000, record_every), record=int(record_every))
            + _SCRIPT_TAIL.format(n_steps=n_steps, fmt=DUMP_FORMAT))
    path = Path(path)
    with atomic_write(path) as handle:
        handle.write(text)
    return path


#: The columns of initial.dump and final.dump, as the script writes them.
_DUMP_COLUMNS = ("id", "id_multisphere", "x", "y", "z", "radius", "mass")
_NOT_RUN = "LIGGGHTS has not run in this folder, or stopped early (liggghts -in in.deposit)"


def _text(path: Path, missing: str) -> str:
    try:
        return path.read_text(encoding="utf-8", errors="replace")
    except FileNotFoundError:
        raise GrainReadError(path, f"missing: {missing}") from None
    except OSError as exc:
        raise GrainReadError(path, f"cannot be read ({exc.strerror or exc})") from None


def _rows(path: Path, lines: list[str], first: int, n_columns: int, what: str) -> np.ndarray:
    """The numbers of ``lines`` (1-based file line ``first`` on; blank lines skipped), each
    line ``n_columns`` finite values."""
    rows = []
    for k, line in enumerate(lines, start=first):
        words = line.split()
        if not words:
            continue
        if len(words) != n_columns:
            raise GrainReadError(path, f"line {k}: {len(words)} values, expected {n_columns} "
                                       f"({what}): the file is cut short or not LIGGGHTS' own")
        try:
            row = [float(w) for w in words]
        except ValueError:
            raise GrainReadError(path, f"line {k}: {line.strip()!r} is not {n_columns} "
                                       "numbers") from None
        if not all(math.isfinite(x) for x in row):
            raise GrainReadError(path, f"line {k}: NaN or infinite value in {line.strip()!r}")
        rows.append(row)
    return np.array(rows, dtype=np.float64).reshape(-1, n_columns)


def _read_dump(path: Path) -> np.ndarray:
    lines = _text(path, _NOT_RUN).splitlines()
    at = next((i for i, s in enumerate(lines) if s.startswith("ITEM: ATOMS")), None)
    if at is None:
        raise GrainReadError(path, "has no 'ITEM: ATOMS' section: not a LIGGGHTS dump, or cut "
                                   "short")
    columns = tuple(lines[at].split()[2:])
    if columns != _DUMP_COLUMNS:
        raise GrainReadError(path, f"columns {' '.join(columns)!r}, expected "
                                   f"{' '.join(_DUMP_COLUMNS)!r} (as in.deposit writes them)")
    rows = _rows(path, lines[at + 1:], at + 2, len(_DUMP_COLUMNS), " ".join(_DUMP_COLUMNS))
    count = next((i for i, s in enumerate(lines) if s.startswith("ITEM: NUMBER OF ATOMS")), None)
    try:
        declared = int(lines[count + 1]) if count is not None else None
    except (IndexError, ValueError):
        declared = None
    if declared is not None and declared != len(rows):
        raise GrainReadError(path, f"holds {len(rows)} atom lines but declares {declared}: the "
                                   "file is cut short")
    if not len(rows):
        raise GrainReadError(path, "holds no atoms")
    return rows[np.argsort(rows[:, 0])]          # by atom id


def _rigid_fit(local: np.ndarray, world: np.ndarray) -> tuple[np.ndarray, np.ndarray, float]:
    """Rotation ``R`` and translation ``t`` with ``world ~ local @ R.T + t`` (Kabsch), and the
    largest residual distance."""
    a = local - local.mean(axis=0)
    b = world - world.mean(axis=0)
    u, _, vt = np.linalg.svd(a.T @ b)
    d = np.sign(np.linalg.det(vt.T @ u.T))
    rot = vt.T @ np.diag([1.0, 1.0, d]) @ u.T
    t = world.mean(axis=0) - local.mean(axis=0) @ rot.T
    res = float(np.max(np.linalg.norm(local @ rot.T + t - world, axis=1)))
    return rot, t, res


def _box(script: str) -> tuple[list[float], list[float]]:
    planes = dict(re.findall(r"^fix (\w+) all wall/gran .* (?:x|y|z)plane (\S+)", script, re.M))
    lo = [float(planes["wxlo"]), float(planes["wylo"]), float(planes["floor"])]
    region = re.search(r"^region ins block (.+) units box", script, re.M).group(1).split()
    hi = [float(planes["wxhi"]), float(planes["wyhi"]), float(region[5])]
    return lo, hi


def _script_settings(path: Path, script: str):
    """Box, steps and time step of the deposition script grainshape wrote."""
    try:
        lo, hi = _box(script)
        steps = int(re.search(r"^run (\d+)$", script.split("write_dump")[1], re.M).group(1))
        dt = float(re.search(r"^timestep (\S+)", script, re.M).group(1))
    except (KeyError, AttributeError, IndexError, ValueError):
        raise GrainReadError(path, "is not a deposition script of grainshape (its walls, "
                                   "insertion region, timestep or runs are not found; "
                                   "write_liggghts_script writes it)") from None
    return lo, hi, steps, dt


def read_liggghts_deposit(folder: str | os.PathLike) -> dict:
    """The end state of ``liggghts -in in.deposit`` in ``folder`` (the ``liggghts/`` folder of
    :func:`grainshape.export.write_clumps`), in the layout of the YADE results:

    ``n_clumps``, ``n_spheres``, ``template`` (which template each body is: its sphere radii
    and count), ``mass`` (the body mass LIGGGHTS gives its spheres, kg), ``initial_positions``
    and ``positions`` (centres of mass: the template's spheres fitted rigidly onto the dumped
    ones), ``rigid_residual`` (largest sphere-centre misfit of those fits, m),
    ``spheres_final`` (x y z r), ``box_lower`` / ``box_upper`` (walls, floor, top of the
    insertion region), ``kinetic_energy_history`` ((step, J) pairs), ``kinetic_energy_final``,
    ``grain_contacts`` (body pairs with a sphere-sphere contact at the end),
    ``template_moments`` (principal moments LIGGGHTS printed per template, kg m^2), ``steps``,
    ``dt`` and ``error`` (the first ERROR line of the log, or None).

    Raises
    ------
    GrainReadError
        ``folder`` is not a deposition folder of grainshape, or a file LIGGGHTS writes is
        missing, cut short, of other columns, or holds a value that is not a finite number (the
        message names the file and the line).
    DEMRunError
        The log says LIGGGHTS stopped (an ERROR line) and an output file is missing.
    """
    folder = Path(folder)
    if not folder.is_dir():
        raise GrainReadError(folder, "no such folder (the liggghts/ folder of a clump export)")
    foreign = ("missing: not the liggghts/ folder of a grainshape clump export "
               "(grainshape specimen --format clumps)")
    script = _text(folder / "in.deposit", foreign)
    lo, hi, steps, dt = _script_settings(folder / "in.deposit", script)
    templates = _text(folder / "templates.in", foreign)
    files = re.findall(r"spheres file (\S+) scale", templates)
    if not files:
        raise GrainReadError(folder / "templates.in", "names no sphere file (no 'spheres file "
                                                      "... scale' template)")
    local = []
    for f in files:
        text = _text(folder / f, f"the sphere file of a template of {folder / 'templates.in'}")
        spheres = _rows(folder / f, text.splitlines(), 1, 4, "x y z r")
        if not len(spheres) or np.any(spheres[:, 3] <= 0):
            raise GrainReadError(folder / f, "needs one or more spheres, each of radius > 0")
        local.append(spheres)
    log = _text(folder / "log.liggghts", _NOT_RUN)
    error = next((s for s in log.splitlines() if s.startswith("ERROR")), None)
    if error is not None:        # LIGGGHTS stopped: say why when its outputs are missing
        for name in ("initial.dump", "final.dump", "contacts.dump", "kinetic_energy.txt"):
            if not (folder / name).is_file():
                raise DEMRunError(folder / "log.liggghts", f"LIGGGHTS stopped ({error.strip()}) "
                                                           f"before it wrote {name}")
    try:
        moments = [[float(x) for x in m.split(",")]
                   for m in re.findall(r"Principal moments of inertia_:\s*(.+)", log)]
    except ValueError:
        raise GrainReadError(folder / "log.liggghts", "a 'Principal moments of inertia_' line "
                                                      "is not three numbers") from None
    final, initial = _read_dump(folder / "final.dump"), _read_dump(folder / "initial.dump")
    if not np.array_equal(initial[:, :2], final[:, :2]):
        raise GrainReadError(folder / "initial.dump", "does not hold the spheres of final.dump "
                                                      "(atom ids and bodies differ)")
    bodies = np.unique(final[:, 1]).astype(int)

    def centres(rows):
        out, res = [], 0.0
        for b in bodies:
            s = rows[rows[:, 1] == b]
            t = template[len(out)]
            rot, shift, r = _rigid_fit(local[t][:, :3], s[:, 2:5])
            out.append(shift.tolist())
            res = max(res, r)
        return out, res

    template, mass = [], []
    for b in bodies:
        s = final[final[:, 1] == b]
        match = [t for t, p in enumerate(local)
                 if len(p) == len(s) and np.allclose(p[:, 3], s[:, 5], rtol=1e-9, atol=0)]
        if len(match) != 1:
            raise GrainReadError(folder / "final.dump", f"body {b}: its {len(s)} spheres match "
                                                        f"{len(match)} templates of templates.in "
                                                        "(expected one)")
        template.append(match[0])
        mass.append(float(s[0, 6]))
    positions, res_final = centres(final)
    initial_positions, res_initial = centres(initial)
    body_of = dict(zip(final[:, 0].astype(int).tolist(), final[:, 1].astype(int).tolist(),
                       strict=True))
    pairs = set()
    path = folder / "contacts.dump"
    lines = _text(path, _NOT_RUN).splitlines()
    heads = [i for i, s in enumerate(lines) if s.startswith("ITEM: ENTRIES")]
    if not heads:
        raise GrainReadError(path, "has no 'ITEM: ENTRIES' section: not a LIGGGHTS local dump, "
                                   "or cut short")
    at = heads[-1]
    n_columns = len(lines[at].split()) - 2
    if n_columns < 2:
        raise GrainReadError(path, "its entries need two atom ids (c_cc[1] c_cc[2])")
    for row in _rows(path, lines[at + 1:], at + 2, n_columns, lines[at][len("ITEM: ENTRIES "):]):
        i, j = int(row[0]), int(row[1])
        if i not in body_of or j not in body_of:
            raise GrainReadError(path, f"a contact of atoms {i} and {j}: "
                                       f"{i if i not in body_of else j} is no atom of final.dump")
        a, b = body_of[i], body_of[j]
        if a != b:
            pairs.add((min(a, b), max(a, b)))
    index = {b: n for n, b in enumerate(bodies.tolist())}
    path = folder / "kinetic_energy.txt"
    lines = _text(path, _NOT_RUN).splitlines()
    ke = _rows(path, ["" if s.lstrip().startswith("#") else s for s in lines], 1, 2,
               "step ke_J")
    if not len(ke):
        raise GrainReadError(path, "holds no record: LIGGGHTS stopped before the first one")
    return {
        "n_clumps": int(len(bodies)),
        "n_spheres": int(len(final)),
        "template": template,
        "mass": mass,
        "initial_positions": initial_positions,
        "positions": positions,
        "rigid_residual": max(res_final, res_initial),
        "spheres_final": final[:, [2, 3, 4, 5]].tolist(),
        "box_lower": lo,
        "box_upper": hi,
        "kinetic_energy_history": ke.tolist(),
        "kinetic_energy_final": float(ke[-1, 1]),
        "grain_contacts": sorted([index[a], index[b]] for a, b in pairs),
        "template_moments": moments,
        "steps": steps,
        "dt": dt,
        "error": error,
    }
