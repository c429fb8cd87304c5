"""The settle and repose tests in LIGGGHTS (multi-sphere clumps, Hertz contacts with history,
LIGGGHTS' ``cdt`` rolling resistance).

One input script, ``in.mechanics``, in the run's ``liggghts/`` folder beside the clumps'
``templates.in`` and sphere files. Atom types: 1 the grains, 2 the floor, 3 the walls.

* **settle**: every grain inserted once at random (``insert/pack``, no overlap) in a region
  above the floor of a square box of ``box_width`` (four ``wall/gran`` planes and the floor);
  a fall of the insertion height, then chunks of 0.05 s until the kinetic energy is under
  ``ke_stop`` x ``m_total g d50`` (``settled.dump``, ``contacts.dump``); no rest within
  ``max_time`` seconds is an error.
* **repose** (the lifted-cylinder test): the grains are deposited the same way in a cylinder
  of diameter ``box_width`` standing on the rough plate (a mesh wall, ``cylinder.stl``); the
  column at rest gives the porosity and coordination of its central region (the cylinder
  inset by ``inset``), then the cylinder is lifted at ``lift_speed`` until its bottom edge is
  above the column, removed, and the heap comes to rest on the plate (``final.dump``), whose
  friction is ``plate_friction``. The domain, closed by far walls, is wide enough for a heap
  of 12 degrees.

The log is ``log.liggghts`` and the screen output ``screen.txt`` (``-screen none`` crashes this
build, docs/dem.md section 10).
"""

from __future__ import annotations

import math
import shutil
import subprocess
from pathlib import Path

import numpy as np

from .._files import atomic_write
from ..export._liggghts import DUMP_FORMAT, deck_insertion, deck_preamble, wall_law
from ._setup import MechanicsError

__all__ = ["run_liggghts", "run_deck", "liggghts_exe", "rayleigh_dt"]

_CHUNK_TIME = 0.05         # s between two checks of the stopping rule
_MAX_TIME = 8.0            # s of simulated time at most per stage
_CYLINDER_SIDES = 32       # facets of the cylinder's mesh

_HEAD = "# grainshape mechanics: {test} test in LIGGGHTS (SI units: m, kg, s, Pa). Written by \
grainshape.\n# Run in this folder:  liggghts -in in.mechanics\n# atom types: 1 grains, 2 floor \
(plate), 3 walls\n"

_BOX = """\
fix floor all {law} primitive type 2 zplane 0.0
fix wxlo all {law} primitive type 3 xplane 0.0
fix wxhi all {law} primitive type 3 xplane {w!r}
fix wylo all {law} primitive type 3 yplane 0.0
fix wyhi all {law} primitive type 3 yplane {w!r}
"""

_CYLINDER = """\
fix floor all {law} primitive type 2 zplane 0.0
fix exlo all {law} primitive type 3 xplane {dlo!r}
fix exhi all {law} primitive type 3 xplane {dhi!r}
fix eylo all {law} primitive type 3 yplane {dlo!r}
fix eyhi all {law} primitive type 3 yplane {dhi!r}
fix cyl all mesh/surface file cylinder.stl type 3
fix wcyl all {law} mesh n_meshes 1 meshes cyl
"""

def _loop(var: str, label: str, done: str, condition: str, chunks, timeout: str = "") -> str:
    """Chunks of ``{chunk}`` steps until ``condition`` (a LIGGGHTS ``if`` test), at most
    ``chunks`` of them, then on at ``label done``; ``timeout``: what runs when the chunks are
    spent first. The chunks skip the set-up of a run (nothing changes between them; the set-up
    of 300 templates costs LIGGGHTS seconds a run)."""
    return (f"variable {var} loop {chunks}\nlabel {label}\nrun {{chunk}} pre no post no\n"
            f'if "{condition}" then "jump SELF {done}"\nnext {var}\njump SELF {label}\n'
            f"{timeout}label {done}\n")


def _not_at_rest(stage: str) -> str:
    return (f'print "GRAINSHAPE NOT AT REST after {{max_time!r}} s ({stage})"\n'
            "jump SELF finish\n")


_SETTLE = ("unfix ins\nrun {fall}\n"
           + _loop("a", "settle", "settled", "${{ke}} < {ke_stop!r}", "{chunks}",
                   _not_at_rest("settle"))
           + """\
print "GRAINSHAPE AT REST settle step ${{st}}"
write_dump all custom settled.dump id id_multisphere x y z radius mass modify format {fmt}
dump contacts all local 1 contacts.dump c_cc[1] c_cc[2]
run 0
undump contacts
""")

_LIFT = ("""\
# the cylinder is lifted slowly until its bottom edge is above every grain, then removed
compute zmax all reduce max z
thermo_style custom step atoms c_ke c_zmax
run 0
variable s0 equal ${{st}}
variable lifted equal {lift_speed!r}*(step-${{s0}})*{dt!r}
variable clear equal c_zmax+{r_max!r}
fix lift all move/mesh mesh cyl linear 0.0 0.0 {lift_speed!r}
run 1
""" + _loop("c", "lifting", "lifted", "${{lifted}} > ${{clear}}", "{lift_chunks}") + """\
print "GRAINSHAPE LIFTED by ${{lifted}} m at step ${{st}}"
unfix lift
unfix wcyl
unfix cyl
run 1
""" + _loop("b", "runout", "heap", "${{ke}} < {ke_stop!r}", "{chunks}", _not_at_rest("repose"))
         + """\
print "GRAINSHAPE AT REST repose step ${{st}}"
write_dump all custom final.dump id id_multisphere x y z radius mass modify format {fmt}
""")

_TAIL = """\
label finish
print "GRAINSHAPE END"
"""


def _cylinder_stl(path: Path, centre: float, radius: float, height: float) -> None:
    """The side of a vertical cylinder (axis at x = y = ``centre``, z from 0 to ``height``)
    as an ASCII STL of ``_CYLINDER_SIDES`` quadrilaterals; its polygon circumscribes the
    circle of ``radius``, so no grain inserted in that circle touches it."""
    r = radius / math.cos(math.pi / _CYLINDER_SIDES)
    a = 2 * math.pi * np.arange(_CYLINDER_SIDES + 1) / _CYLINDER_SIDES
    x, y = centre + r * np.cos(a), centre + r * np.sin(a)
    # rows of facets at most 4 facet widths tall (LIGGGHTS stops without a word on a mesh of
    # slivers: a 4 m tall facet 12 mm wide)
    rows = max(1, int(math.ceil(height / (4 * 2 * r * math.sin(math.pi / _CYLINDER_SIDES)))))
    z = np.linspace(0.0, height, rows + 1)
    lines = ["solid cylinder"]
    for k in range(_CYLINDER_SIDES):
        for j in range(rows):
            p = [(x[k], y[k], z[j]), (x[k + 1], y[k + 1], z[j]),
                 (x[k + 1], y[k + 1], z[j + 1]), (x[k], y[k], z[j + 1])]
            for tri in ((p[0], p[1], p[2]), (p[0], p[2], p[3])):
                lines += [" facet normal 0 0 0", "  outer loop"]
                lines += [f"   vertex {float(u)!r} {float(v)!r} {float(w)!r}"
                          for u, v, w in tri]
                lines += ["  endloop", " endfacet"]
    lines.append("endsolid cylinder")
    with atomic_write(path) as handle:
        handle.write("\n".join(lines) + "\n")


def _write_templates(cs, folder: Path) -> tuple[list, float, float]:
    """Sphere files and ``templates.in``; returns the local spheres, the largest reach and the
    smallest sphere radius (m)."""
    from ..export._liggghts import liggghts_primes, template_line

    seeds = liggghts_primes(len(cs.clumps))
    lines = ["# grainshape multisphere templates (SI units), one per grain of the specimen"]
    local = []
    for i, c in enumerate(cs.clumps):
        s = np.column_stack([c.centres - cs.centroids[i], c.radii])
        if len(s) == 1:
            # LIGGGHTS' multisphere templates need two spheres: a second one of half the
            # radius at the same centre, inside the first, never touches anything
            s = np.vstack([s, [*s[0, :3], 0.5 * s[0, 3]]])
        local.append(s)
        with atomic_write(folder / f"g{i:05d}.txt") as handle:
            handle.writelines(f"{x!r} {y!r} {z!r} {r!r}\n" for x, y, z, r in s.tolist())
        lines.append(template_line(i, seeds[i], f"g{i:05d}", len(s), cs.density,
                                   float(cs.masses[i]), cs.inertia[i]))
    with atomic_write(folder / "templates.in") as handle:
        handle.write("\n".join(lines) + "\n")
    reach = max(float(np.max(np.linalg.norm(s[:, :3], axis=1) + s[:, 3])) for s in local)
    r_min = min(float(s[:, 3].min()) for s in local)
    return local, reach, r_min


def _script(test, grains, params, n, reach, r_min, seeds, r_max) -> tuple[str, dict]:
    p = {k: v.value for k, v in params.items()}
    w = float(p["box_width"])
    vol = float(np.sum(grains.mass_kg)) / grains.density
    law = wall_law(True)
    dt = rayleigh_dt(params, grains, r_min)
    chunk = max(1, int(round(_CHUNK_TIME / dt)))
    eps = 0.01 * reach
    # the insertion region: bounding spheres at a volume fraction of 0.3, above the floor
    footprint = w * w if test != "repose" else math.pi * (0.5 * w - eps) ** 2
    h_ins = max(2.5 * reach, n * (4.0 / 3.0) * math.pi * reach ** 3 / (0.3 * footprint)) + reach
    ztop = h_ins + 2 * reach
    fall = int(math.ceil(math.sqrt(2 * h_ins / 9.81) / dt))
    ke_stop = p["ke_stop"] * float(np.sum(grains.mass_kg)) * 9.81 * grains.d50
    info = {"dt": dt, "insertion_height": h_ins, "ke_stop_J": ke_stop, "chunk_steps": chunk,
            "max_time": _MAX_TIME}
    values = dict(law=law, w=w, fall=fall, chunks=int(math.ceil(_MAX_TIME / _CHUNK_TIME)),
                  chunk=chunk, ke_stop=ke_stop, max_time=_MAX_TIME, fmt=DUMP_FORMAT)
    if test == "repose":
        # the far walls leave room for a cone of the bulk volume (porosity 0.42) at 12 degrees
        cone = (3 * vol / 0.58 / (math.pi * math.tan(math.radians(12.0)))) ** (1 / 3)
        half = max(cone, 0.5 * w) + 2 * reach
        dlo, dhi = 0.5 * w - half, 0.5 * w + half
        # the cylinder is twice as tall as the column can be (a bed of porosity 0.5, at
        # most): the grains inserted above it fall into it, and it rises past that column
        bed = vol / (0.5 * math.pi * (0.5 * w) ** 2)
        lift = bed + 2 * reach
        cylinder = min(ztop, 2 * bed + 2 * reach)
        lift_steps = int(math.ceil(lift / float(p["lift_speed"]) / dt))
        values["lift_chunks"] = int(math.ceil(lift_steps / chunk))
        domain = (dlo, dhi, dlo, dhi, -eps, max(ztop, cylinder + lift + reach))
        region = f"cylinder z {0.5 * w!r} {0.5 * w!r} {0.5 * w - eps!r} {eps!r} {h_ins!r}"
        walls = _CYLINDER.format(dlo=dlo, dhi=dhi, **values)
        info.update(plate_half_width=half, cylinder_height=cylinder, lift_distance=lift,
                    lift_steps=lift_steps, column_radius=0.5 * w)
        friction = _types(p["friction"], p["plate_friction"], p["wall_friction"])
    else:
        domain = (0.0, w, 0.0, w, -eps, ztop)
        region = f"block {eps!r} {w - eps!r} {eps!r} {w - eps!r} {eps!r} {h_ins!r}"
        walls = _BOX.format(**values)
        friction = _types(p["friction"], p["wall_friction"], p["wall_friction"])
    mur = float(p["rolling_friction"])
    text = (_HEAD.format(test=test)
            + deck_preamble(domain=domain, n_types=3, skin=0.5 * r_min, young=p["young"],
                            poisson=p["poisson"], restitution=p["restitution"],
                            friction=friction, rolling=mur, dt=dt)
            + walls
            + deck_insertion(n=n, seed_pdd=seeds[0], seed_ins=seeds[1], region=region,
                             thermo=max(1000, chunk), record=chunk)
            + _SETTLE.format(**values))
    if test == "repose":
        text += _LIFT.format(lift_speed=float(p["lift_speed"]), dt=dt, r_max=r_max, **values)
    text += _TAIL
    return text, info


def _types(grain: float, floor: float, wall: float) -> list:
    """The friction table of the atom types 1 grains, 2 floor, 3 walls (floor and walls do not
    touch each other)."""
    g, f, w = float(grain), float(floor), float(wall)
    return [[g, f, w], [f, f, w], [w, w, w]]


def _bodies(rows, local):
    """Per body (sorted by id): mass centre (mean of the sphere centres weighted by r^3, the
    clump's own frame is not dumped) and its spheres."""
    bodies = np.unique(rows[:, 1]).astype(int)
    centres, spheres = [], []
    for b in bodies:
        s = rows[rows[:, 1] == b]
        wgt = s[:, 5] ** 3
        centres.append((s[:, 2:5] * wgt[:, None]).sum(axis=0) / wgt.sum())
        spheres.append(s[:, [2, 3, 4, 5]])
    return bodies, np.array(centres), spheres


_CLUMPS: dict = {}


def _clumps(grains, error: float):
    """The clumps of a specimen (12 spheres at most on a 20-cell grid per grain), kept for the
    other tests of the same specimen in this process."""
    from ..export import clump_spheres

    key = (str(Path(grains.folder).resolve()), grains.n, float(np.sum(grains.mass_kg)), error)
    if key not in _CLUMPS:
        _CLUMPS.clear()
        _CLUMPS[key] = clump_spheres(grains.meshes, density=grains.density, target_error=error,
                                     max_spheres=12, resolution=20)
    return _CLUMPS[key]


def liggghts_exe(test: str, grains) -> str:
    """The ``liggghts`` program, or a MechanicsError naming the test and the specimen."""
    exe = shutil.which("liggghts")
    if exe is None:
        raise MechanicsError("liggghts", test, grains.folder,
                             "the `liggghts` program is not on PATH (Debian package liggghts)")
    return exe


def run_deck(exe: str, folder: Path, text: str, test: str, grains, timeout: float) -> str:
    """Write ``text`` as ``folder/in.mechanics``, run LIGGGHTS on it there (``log.liggghts``,
    ``screen.txt``) and return the screen output; an ERROR line, a non-zero exit or the
    timeout is a MechanicsError."""
    with atomic_write(folder / "in.mechanics") as handle:
        handle.write(text)
    try:
        with open(folder / "screen.txt", "w", encoding="utf-8") as screen:
            run = subprocess.run([exe, "-in", "in.mechanics", "-log", "log.liggghts"],
                                 cwd=folder, stdout=screen, stderr=subprocess.STDOUT,
                                 stdin=subprocess.DEVNULL, timeout=timeout)
    except subprocess.TimeoutExpired:
        raise MechanicsError("liggghts", test, grains.folder,
                             f"LIGGGHTS did not end within {timeout:g} s; stopped") from None
    log = (folder / "screen.txt").read_text(encoding="utf-8", errors="replace")
    error = next((s for s in log.splitlines() if s.startswith("ERROR")), None)
    if run.returncode != 0 or error:
        raise MechanicsError("liggghts", test, grains.folder,
                             f"LIGGGHTS stopped (exit code {run.returncode}): "
                             f"{error or log.strip()[-500:]}")
    return log


def rayleigh_dt(params: dict, grains, r_min: float) -> float:
    """The time step: ``dt_fraction`` of the Rayleigh time of the smallest sphere (3 digits)."""
    p = {k: v.value for k, v in params.items()}
    shear_mod = p["young"] / (2 * (1 + p["poisson"]))
    rayleigh = math.pi * r_min * math.sqrt(grains.density / shear_mod) / (
        0.1631 * p["poisson"] + 0.8766)
    return float(f"{p['dt_fraction'] * rayleigh:.3g}")


def run_liggghts(test: str, grains, params: dict, folder: Path, *, seed: int,
                 timeout: float = 3600.0) -> dict:
    """Run the settle or repose test of ``grains`` in LIGGGHTS in ``folder`` (created); return
    the end states for the measures (see the module documentation)."""
    from ..export._liggghts import _read_dump, liggghts_primes

    exe = liggghts_exe(test, grains)
    folder.mkdir(parents=True, exist_ok=True)
    cs = _clumps(grains, float(params["clump_error"].value))
    local, reach, r_min = _write_templates(cs, folder)
    # distinct from the templates' seeds (the primes from 15485863 on), one pair per seed
    primes = liggghts_primes(2, start=32452843 + 1000 * (int(seed) % 100000))
    r_max = max(float(s[:, 3].max()) for s in local)
    text, info = _script(test, grains, params, grains.n, reach, r_min, primes, r_max)
    if test == "repose":
        _cylinder_stl(folder / "cylinder.stl", info["column_radius"], info["column_radius"],
                      info["cylinder_height"])
    log = run_deck(exe, folder, text, test, grains, timeout)
    if "GRAINSHAPE NOT AT REST" in log:
        stage = "repose" if "(repose)" in log else "settle"
        raise MechanicsError("liggghts", test, grains.folder,
                             f"the grains were not at rest after {_MAX_TIME:g} s of the "
                             f"{stage} stage (kinetic energy over {info['ke_stop_J']:.3g} J)")
    settled = _read_dump(folder / "settled.dump")
    bodies, centres, spheres = _bodies(settled, local)
    if len(bodies) != grains.n:
        raise MechanicsError("liggghts", test, grains.folder,
                             f"{len(bodies)} bodies in settled.dump for {grains.n} grains")
    body_of = dict(zip(settled[:, 0].astype(int).tolist(),
                       np.searchsorted(bodies, settled[:, 1].astype(int)).tolist(), strict=True))
    pairs = set()
    lines = (folder / "contacts.dump").read_text().splitlines()
    at = [i for i, s in enumerate(lines) if s.startswith("ITEM: ENTRIES")][-1]
    for line in lines[at + 1:]:
        words = line.split()
        if len(words) >= 2:
            a, b = body_of[int(float(words[0]))], body_of[int(float(words[1]))]
            if a != b:
                pairs.add((min(a, b), max(a, b)))
    w = float(params["box_width"].value)
    out = {"engine": "liggghts", "positions": centres.tolist(),
           "spheres": np.concatenate(spheres).tolist(), "grain_contacts": sorted(pairs),
           "box_lower": [0.0, 0.0, 0.0], "box_upper": [w, w, info["insertion_height"]],
           "n_spheres": int(len(settled)), **info}
    steps = [int(s.split()[-1]) for s in log.splitlines() if s.startswith("GRAINSHAPE AT REST")]
    out["steps_to_rest"] = steps
    if test == "repose":
        final = _read_dump(folder / "final.dump")
        _, c_final, s_final = _bodies(final, local)
        out["final_positions"] = c_final.tolist()
        out["final_spheres"] = np.concatenate(s_final).tolist()
    return out
