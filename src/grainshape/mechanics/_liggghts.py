"""The settle and repose tests in LIGGGHTS (multi-sphere clumps, Hertz contacts with history).

One input script, ``in.mechanics``, in the run's ``liggghts/`` folder beside the clumps'
``templates.in`` and sphere files:

1. every grain inserted once at random (``insert/pack``, no overlap) in a region above the floor
   of a square box of ``box_width`` (four ``wall/gran`` planes and the floor);
2. a fall of the insertion height, then chunks of 0.05 s until the kinetic energy is under
   ``ke_stop`` x ``m_total g d50`` (``settled.dump``, ``contacts.dump``); no rest within
   ``max_time`` seconds is an error;
3. repose only: the four walls are removed at once (a box lifted infinitely fast) and the grains
   run out on the floor, which then acts as the rough plate (its friction ``plate_friction``;
   the domain, closed by far walls, is wide enough for a heap of 20 degrees), until rest again
   (``final.dump``).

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
from ._setup import MechanicsError

__all__ = ["run_liggghts"]

_CHUNK_TIME = 0.05         # s between two checks of the stopping rule
_MAX_TIME = 8.0            # s of simulated time at most per stage

_HEAD = """\
# grainshape mechanics: {test} test in LIGGGHTS (SI units: m, kg, s, Pa). Written by grainshape.
# Run in this folder:  liggghts -in in.mechanics
atom_style granular
atom_modify map array
boundary f f f
newton off
communicate single vel yes
units si
region domain block {dlo!r} {dhi!r} {dlo!r} {dhi!r} {zlo!r} {ztop!r} units box
create_box 2 domain
neighbor {skin!r} bin
neigh_modify delay 0
# type 1 grains, type 2 floor and walls
fix m1 all property/global youngsModulus peratomtype {young!r} {young!r}
fix m2 all property/global poissonsRatio peratomtype {poisson!r} {poisson!r}
fix m3 all property/global coefficientRestitution peratomtypepair 2 {e!r} {e!r} {e!r} {e!r}
fix m4 all property/global coefficientFriction peratomtypepair 2 {mu!r} {muw!r} {muw!r} {mup!r}
fix m5 all property/global coefficientRollingFriction peratomtypepair 2 {mur!r} {mur!r} {mur!r} {mur!r}
pair_style gran model hertz tangential history rolling_friction cdt
pair_coeff * *
timestep {dt!r}
fix gravi all gravity 9.81 vector 0.0 0.0 -1.0
fix floor all wall/gran model hertz tangential history rolling_friction cdt primitive type 2 zplane 0.0
fix wxlo all wall/gran model hertz tangential history rolling_friction cdt primitive type 2 xplane 0.0
fix wxhi all wall/gran model hertz tangential history rolling_friction cdt primitive type 2 xplane {w!r}
fix wylo all wall/gran model hertz tangential history rolling_friction cdt primitive type 2 yplane 0.0
fix wyhi all wall/gran model hertz tangential history rolling_friction cdt primitive type 2 yplane {w!r}
include templates.in
fix pdd all particledistribution/discrete/numberbased {seed_pdd} {n} {weights}
region ins block {eps!r} {wi!r} {eps!r} {wi!r} {eps!r} {hins!r} units box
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
write_dump all custom initial.dump id id_multisphere x y z radius mass modify format {fmt}
fix rec all print {record} "${{st}} ${{ke}}" file kinetic_energy.txt screen no title "# step ke_J"
run {fall}
variable a loop {chunks}
label settle
run {chunk}
if "${{ke}} < {ke_stop!r}" then "jump SELF settled"
next a
jump SELF settle
print "GRAINSHAPE NOT AT REST after {max_time!r} s (settle)"
jump SELF finish
label settled
print "GRAINSHAPE AT REST settle step ${{st}}"
write_dump all custom settled.dump id id_multisphere x y z radius mass modify format {fmt}
dump contacts all local 1 contacts.dump c_cc[1] c_cc[2]
run 0
undump contacts
"""

_REPOSE = """\
# the box is lifted at once: the four walls go, the grains run out on the rough floor
unfix wxlo
unfix wxhi
unfix wylo
unfix wyhi
fix exlo all wall/gran model hertz tangential history rolling_friction cdt primitive type 2 xplane {dlo!r}
fix exhi all wall/gran model hertz tangential history rolling_friction cdt primitive type 2 xplane {dhi!r}
fix eylo all wall/gran model hertz tangential history rolling_friction cdt primitive type 2 yplane {dlo!r}
fix eyhi all wall/gran model hertz tangential history rolling_friction cdt primitive type 2 yplane {dhi!r}
run {fall}
variable b loop {chunks}
label runout
run {chunk}
if "${{ke}} < {ke_stop!r}" then "jump SELF heap"
next b
jump SELF runout
print "GRAINSHAPE NOT AT REST after {max_time!r} s (repose)"
jump SELF finish
label heap
print "GRAINSHAPE AT REST repose step ${{st}}"
write_dump all custom final.dump id id_multisphere x y z radius mass modify format {fmt}
"""

_TAIL = """\
label finish
print "GRAINSHAPE END"
"""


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


def _script(test, grains, params, n, reach, r_min, seeds) -> tuple[str, dict]:
    p = {k: v.value for k, v in params.items()}
    w = float(p["box_width"])
    vol = float(np.sum(grains.mass_kg)) / grains.density
    # the insertion region: bounding spheres at a volume fraction of 0.3, above the floor
    h_ins = max(2.5 * reach, n * (4.0 / 3.0) * math.pi * reach ** 3 / (0.3 * w * w)) + reach
    bed = vol / (0.55 * w * w)                       # the settled bed, about
    half = 0.5 * w + (2.75 * bed + 2 * reach if test == "repose" else 0.0)
    shear_mod = p["young"] / (2 * (1 + p["poisson"]))
    rayleigh = math.pi * r_min * math.sqrt(grains.density / shear_mod) / (
        0.1631 * p["poisson"] + 0.8766)
    dt = float(f"{p['dt_fraction'] * rayleigh:.3g}")
    chunk = max(1, int(round(_CHUNK_TIME / dt)))
    fall = int(math.ceil(math.sqrt(2 * h_ins / 9.81) / dt))
    ke_stop = p["ke_stop"] * float(np.sum(grains.mass_kg)) * 9.81 * grains.d50
    eps = 0.01 * reach
    values = dict(
        test=test, dlo=0.5 * w - half, dhi=0.5 * w + half, zlo=-eps, ztop=h_ins + 2 * reach,
        skin=0.5 * r_min, young=float(p["young"]), poisson=float(p["poisson"]),
        e=float(p["restitution"]), mur=float(p["rolling_friction"]), mu=float(p["friction"]), muw=float(p["wall_friction"]),
        mup=float(p["plate_friction"] if test == "repose" else p["wall_friction"]), dt=dt, w=w,
        seed_pdd=seeds[0], seed_ins=seeds[1], n=n,
        weights=" ".join(f"pts{i} {1.0 / n!r}" for i in range(n)), eps=eps, wi=w - eps,
        hins=h_ins, thermo=max(1000, chunk), fmt='"%d %d %.12e %.12e %.12e %.12e %.12e"',
        record=chunk, fall=fall, chunks=int(math.ceil(_MAX_TIME / _CHUNK_TIME)), chunk=chunk,
        ke_stop=ke_stop, max_time=_MAX_TIME)
    text = _HEAD.format(**values)
    if test == "repose":
        text += _REPOSE.format(**values)
    text += _TAIL
    info = {"dt": dt, "insertion_height": h_ins, "plate_half_width": half, "ke_stop_J": ke_stop,
            "chunk_steps": chunk, "max_time": _MAX_TIME}
    return text, info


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


def run_liggghts(test: str, grains, params: dict, folder: Path, *, seed: int,
                 timeout: float = 3600.0) -> dict:
    """Run the settle or repose test of ``grains`` in LIGGGHTS in ``folder`` (created); return
    the end states for the measures (see the module documentation)."""
    from ..export._liggghts import _read_dump, liggghts_primes

    exe = shutil.which("liggghts")
    if exe is None:
        raise MechanicsError("liggghts", test, grains.folder,
                             "the `liggghts` program is not on PATH (Debian package liggghts)")
    folder.mkdir(parents=True, exist_ok=True)
    cs = _clumps(grains, float(params["clump_error"].value))
    local, reach, r_min = _write_templates(cs, folder)
    # distinct from the templates' seeds (the primes from 15485863 on), one pair per seed
    primes = liggghts_primes(2, start=32452843 + 1000 * (int(seed) % 100000))
    text, info = _script(test, grains, params, grains.n, reach, r_min, primes)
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
