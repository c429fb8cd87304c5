"""grainshape benchmarks: one table of timings against straightforward baselines.

Usage::

    .venv/bin/python benchmarks/run.py                 # every row (a few minutes on 2 cores)
    .venv/bin/python benchmarks/run.py --quick         # smaller sizes, fewer repeats (smoke test)
    .venv/bin/python benchmarks/run.py --rows 1,3      # some rows only
    .venv/bin/python benchmarks/run.py --rows 2 --profile   # + cProfile of the grainshape part

Rows (see docs/performance.md): 1 the 132 embedded stones end to end; 2 ray casting of a
1.3 M-face mesh; 3 POD + copula fit on 1000 x 2000; 4 generating 10 000 grains with volume, area
and mean radius; 5 writing 10 000 STL files; 6 streaming 10^5 and 10^6 generated grains
(properties only); 7-10 whole commands as processes (benchmarks/_commands.py): 7 generate
10,000 grains, default generator against --preset paper in the same run; 8 analyze of the 132
stones; 9 the 10,000-direction route; 10 grainshape demo. Times: median of several runs after a warm-up; "ratio" is baseline time /
grainshape time (> 1: grainshape faster). Peak memory: tracemalloc peak of one separate run
(numpy buffers included; Embree's own C++ allocations are not seen).
"""

from __future__ import annotations

import argparse
import cProfile
import functools
import io
import os
import pstats
import sys
import tempfile
import time
from collections.abc import Callable
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))

import _baselines as base  # noqa: E402
import _commands  # noqa: E402
import _data  # noqa: E402
import _kernels  # noqa: E402
from _harness import (  # noqa: E402
    Row,
    blas_threads,
    can_set_threads,
    environment,
    fmt_bytes,
    fmt_time,
    peak_memory,
    render,
    timeit,
)

ALL_ROWS = ("1", "2", "3", "4", "5", "6", "7", "8", "9", "10", "11")
GIB = 1 << 30


class Config:
    """Sizes and repeats of one benchmark session."""

    def __init__(self, quick: bool, profile: bool):
        self.quick = quick
        self.profile = profile
        self.repeats = 2 if quick else 5
        self.subdivisions = 6 if quick else 8          # dense mesh: 81 920 or 1 310 720 faces
        self.mt_rays = 2 if quick else 6                # brute-force baseline rays
        self.fit_shape = (120, 300) if quick else (1000, 2000)
        self.n_generate = 1000 if quick else 10_000
        self.n_write = 200 if quick else 10_000
        self.stream = (5_000, 50_000) if quick else (100_000, 1_000_000)
        self.loop_subset = 100 if quick else 500
        self.profiles: list[str] = []


# ---------------------------------------------------------------------------- shared inputs
@functools.lru_cache(maxsize=1)
def _b2():
    from grainshape.sphere import repulsion

    return repulsion(500)


def _read_stones_uncached():
    """The embedded stones read from the packaged archive (cache of datasets cleared first)."""
    import grainshape.datasets as gd

    loader = getattr(gd, "_load", None)
    if loader is not None and hasattr(loader, "cache_clear"):
        loader.cache_clear()
    return gd.stones()


def _stone_pipeline(meshes):
    """build_dataset (measure: all descriptors; align; rays on B1; interpolate to B2) + POD."""
    from grainshape.pod import ShapeModel
    from grainshape.radial import build_dataset

    dataset = build_dataset(meshes, directions=_b2())
    model = ShapeModel().fit(dataset)
    return dataset, model


@functools.lru_cache(maxsize=1)
def _generator():
    """(generator, DirectionSet, source): fitted on the stones when radial exists, else synthetic."""
    from grainshape.generate import GrainGenerator
    from grainshape.pod import ShapeModel

    ds = _b2()
    try:
        _, model = _stone_pipeline(_data.stone_meshes())
        source = "fitted on the 132 stones (500 directions)"
    except ImportError:
        radii = _data.synthetic_radii(132, ds.directions, seed=3)
        model = ShapeModel().fit(radii, weights=ds.weights)
        source = "fitted on 132 synthetic grains (radial module not available)"
    return GrainGenerator().fit(model), ds, source


def properties(radii: np.ndarray, ds) -> np.ndarray:
    """(G, 3) volume, area, mean radius of radial meshes (geometry.radial_properties, batched:
    the radial-mesh polynomials, not the 11 integrals of shared_mass_properties)."""
    from grainshape.geometry import radial_properties

    p = radial_properties(radii, ds, descriptors=("volume", "area", "mean_radius"))
    return np.stack([p.volume, p.area, p.mean_radius], axis=1)


def _stream_reduce(ds, gen, block):
    """Worker side of row 6 (parallel): properties of one block of the generated stream."""
    return properties(gen.sample_block(block).radii, ds)


# ---------------------------------------------------------------------------- rows
def _profile(cfg: Config, label: str, fn: Callable[[], object]) -> None:
    if not cfg.profile:
        return
    prof = cProfile.Profile()
    prof.enable()
    fn()
    prof.disable()
    out = io.StringIO()
    stats = pstats.Stats(prof, stream=out)
    stats.sort_stats("cumulative").print_stats(18)
    text = out.getvalue()
    lines = [ln for ln in text.splitlines() if ln.strip()]
    start = next((i for i, ln in enumerate(lines) if "ncalls" in ln), 0)
    cfg.profiles.append(f"--- profile of row {label} (cumulative, top 18) ---\n"
                        + "\n".join(lines[start:]))


def row1(cfg: Config) -> list[Row]:
    import grainshape.datasets as gd

    row = Row("1", "132 stones: read, measure, align, sample 500 dirs, POD fit",
              target="< 1 s")
    t = timeit(lambda: _stone_pipeline(_read_stones_uncached()), repeats=cfg.repeats)
    dataset, model = t.result
    row.time, row.runs, row.cpu = t.median, t.runs, t.cpu
    row.met = t.median < 1.0
    row.peak, _ = peak_memory(lambda: _stone_pipeline(_read_stones_uncached()))
    with tempfile.TemporaryDirectory() as tmp:
        paths = gd.write_stones(tmp)
        paths = [p for p in paths if str(p).endswith(".obj")]
        tb = timeit(lambda: base.trimesh_stone_loop(paths, _b2().directions),
                    repeats=max(1, cfg.repeats // 2))
        ref_radii, ref_props = tb.result
    row.baseline = tb.median
    k90 = model.n_modes_for_error(0.10)
    w = _b2().weights
    rm_ref = ref_radii @ w / w.sum()
    rm = dataset.properties["mean_radius"]
    dv = np.abs(dataset.properties["volume"] - ref_props[:, 0]).max() / ref_props[:, 0].max()
    row.notes.append(
        f"row 1: {len(dataset.radii)} grains x {dataset.radii.shape[1]} directions (B1 of "
        f"{dataset.provenance['b1']['n']} rays per grain, interpolated), {model.n_modes} modes, "
        f"90 % energy at {k90} modes; baseline = Python loop over trimesh objects (trimesh.load"
        f" of the OBJ files, volume, area, centre of mass, inertia, principal transform, hull "
        f"volume, 500 direct rays per grain via mesh.ray (embree), SVD); volumes agree to "
        f"{dv:.0e}, mean radii to {np.abs(rm - rm_ref).max() / rm_ref.max():.1e} (different "
        f"axis conventions and ray sets)"
    )
    _profile(cfg, "1", lambda: _stone_pipeline(_read_stones_uncached()))
    return [row]


def row2(cfg: Config) -> list[Row]:
    from grainshape.radial import RayScene, cast_radii
    from grainshape.sphere import fibonacci

    mesh = _data.dense_mesh(cfg.subdivisions)
    n_faces = len(mesh.faces)
    rows = []
    tri = mesh.triangles
    origin = np.zeros(3)
    sub = np.random.default_rng(0).standard_normal((cfg.mt_rays, 3))
    sub /= np.linalg.norm(sub, axis=1, keepdims=True)
    t0 = time.perf_counter()
    mt = base.moller_trumbore(origin, sub, tri)
    per_ray = (time.perf_counter() - t0) / len(sub)
    for m, target in ((500, None), (10_000, 0.050)):
        d = fibonacci(m).directions
        t = timeit(lambda d=d: cast_radii(mesh, d), repeats=cfg.repeats)
        radii = np.asarray(t.result.radii)
        exact = _data.dense_mesh_radius(d)
        err = np.abs(radii - exact).max()
        r = Row(f"2{'ab'[m > 500]}", f"cast_radii, {n_faces:,} faces, {m:,} directions",
                time=t.median, runs=t.runs, cpu=t.cpu, baseline=per_ray * m, baseline_kind="extrap",
                target="-" if target is None else f"< {target * 1e3:.0f} ms",
                met=None if target is None else t.median < target)
        r.peak, _ = peak_memory(lambda d=d: cast_radii(mesh, d))
        r.notes.append(
            f"row 2{'ab'[m > 500]}: max |r - r_exact| = {err:.1e} (surface r in [0.7, 1.3]; "
            f"piecewise-linear mesh vs smooth function); baseline = numpy Moller-Trumbore, one "
            f"ray at a time against all faces, measured on {len(sub)} rays "
            f"({fmt_time(per_ray)} per ray) and extrapolated linearly to {m:,} rays")
        rows.append(r)
        if m == 500:
            # does the engine agree with the brute force on the measured rays?
            check = np.asarray(cast_radii(mesh, sub).radii)
            r.notes[-1] += f"; |cast_radii - brute force| <= {np.nanmax(np.abs(check - mt)):.1e}"
    d = fibonacci(10_000).directions
    scene = RayScene(mesh)
    scene.cast(d)  # builds the scene and its BVH once
    t = timeit(lambda: scene.cast(d), repeats=cfg.repeats)
    r = Row("2c", f"RayScene reused, {n_faces:,} faces, 10,000 directions",
            time=t.median, runs=t.runs, cpu=t.cpu, baseline=per_ray * 10_000,
            baseline_kind="extrap", target="< 50 ms", met=t.median < 0.050)
    r.notes.append("row 2c: the same casts as row 2b from a scene kept between calls "
                   "(grainshape.radial.RayScene); results bit-identical to cast_radii")
    if not np.array_equal(np.asarray(t.result.radii), np.asarray(cast_radii(mesh, d).radii)):
        r.status = "error: RayScene and cast_radii disagree"
    rows.append(r)
    try:
        parts = [_kernels.embree_breakdown(mesh.vertices, mesh.faces, d)
                 for _ in range(max(1, cfg.repeats // 2))]
        med = {k: float(np.median([p[k] for p in parts])) for k in parts[0]}
        rows[-2].notes.append(
            f"row 2b: Embree alone on this mesh (embreex directly, benchmarks/_kernels.py): "
            f"scene {fmt_time(med['build'])}, BVH build at first query "
            f"{fmt_time(med['commit'])}, then 2 x 10,000 rays {fmt_time(med['query'])} "
            f"({'within' if med['query'] < 0.050 else 'above'} the 50 ms target without the "
            "scene and BVH build that cast_radii repeats on every call)")
    except ImportError:
        pass
    _profile(cfg, "2b", lambda: cast_radii(mesh, d))
    return rows


def row3(cfg: Config) -> list[Row]:
    from grainshape.generate import GrainGenerator
    from grainshape.pod import ShapeModel
    from grainshape.sphere import fibonacci

    g, m = cfg.fit_shape
    ds = fibonacci(m)
    radii = _data.synthetic_radii(g, ds.directions, seed=11)

    def fit():
        model = ShapeModel().fit(radii, weights=ds.weights)
        return model, GrainGenerator().fit(model)

    rows = []
    settings = (1, 2) if can_set_threads() else (None,)
    for threads in settings:
        with blas_threads(threads):
            t = timeit(fit, repeats=cfg.repeats)
            tb = timeit(lambda: base.naive_pod_copula(radii), repeats=max(1, cfg.repeats // 2))
            peak, _ = peak_memory(fit)
        model = t.result[0]
        label = ("default BLAS threads (threadpoolctl not installed)" if threads is None
                 else f"{threads} BLAS thread{'s' * (threads > 1)}")
        rows.append(Row("3" if threads is None else f"3{'ab'[threads - 1]}",
                        f"ShapeModel + GaussianCopula fit, {g:,} x {m:,}, {label}",
                        time=t.median, runs=t.runs, cpu=t.cpu, baseline=tb.median, peak=peak,
                        target="-"))
    e = model.energy_curve()
    k90 = int(np.searchsorted(e.energy, 0.9) + 1)
    rows[0].notes.append(
        f"row 3: synthetic radii (benchmarks/_data.py), first mode {e.energy[0]:.0%} of the "
        f"energy, 90 % at {k90} modes, {model.n_modes} modes; baseline = numpy.linalg.svd "
        "(full_matrices=True) of the unweighted centred matrix + per-column rank/normal-score "
        "copula; BLAS threads set with threadpoolctl")
    def fit_one_thread():
        with blas_threads(1 if can_set_threads() else None):
            return fit()

    _profile(cfg, "3a", fit_one_thread)
    return rows


def row4(cfg: Config) -> list[Row]:
    gen, ds, source = _generator()
    n = cfg.n_generate

    def work():
        grains = gen.sample(n, 1)
        return properties(grains.radii, ds)

    t = timeit(work, repeats=cfg.repeats)
    peak, _ = peak_memory(work)
    sample_t = timeit(lambda: gen.sample(n, 1), repeats=cfg.repeats).median
    grains = gen.sample(n, 1)
    sub = grains.radii[:cfg.loop_subset]
    tb = timeit(lambda: base.trimesh_properties_loop(sub, ds.directions, ds.faces, ds.weights),
                repeats=max(1, cfg.repeats // 2))
    ref = tb.result
    dev = np.abs(t.result[:len(sub)] - ref).max(axis=0) / np.abs(ref).max(axis=0)
    tk = timeit(lambda: _kernels.radial_volume_area(grains.radii, ds.directions, ds.faces),
                repeats=cfg.repeats)
    kv, ka = tk.result
    kdev = max(np.abs(kv - t.result[:, 0]).max() / kv.max(),
               np.abs(ka - t.result[:, 1]).max() / ka.max())
    row = Row("4", f"generate {n:,} grains + volume, area, mean radius", time=t.median,
              runs=t.runs, cpu=t.cpu, baseline=sample_t + tb.median * n / len(sub),
              baseline_kind="extrap", peak=peak, target="< 0.2 s", met=t.median < 0.2)
    row.notes.append(
        f"row 4: generator {source}, Gaussian copula, exact marginals, all modes; sampling "
        f"alone {fmt_time(sample_t)}; properties by geometry.radial_properties; baseline ="
        f" the same sampling + a loop building trimesh.Trimesh per grain (measured on "
        f"{len(sub)} grains, extrapolated); max relative deviation from trimesh "
        f"{dev.max():.1e}; a volume + area only kernel (benchmarks/_kernels.py, no inertia) "
        f"takes {fmt_time(tk.median)} for the same {n:,} grains (agrees to {kdev:.0e})")
    _profile(cfg, "4", work)
    return [row]


def row5(cfg: Config) -> list[Row]:
    from grainshape.export import write_meshes
    from grainshape.radial import radial_mesh

    gen, ds, source = _generator()
    n = cfg.n_write
    grains = gen.sample(n, 2)
    t0 = time.perf_counter()
    meshes = [radial_mesh(r, ds, name=f"grain_{i:05d}") for i, r in enumerate(grains.radii)]
    build = time.perf_counter() - t0
    with tempfile.TemporaryDirectory() as tmp:
        folder = Path(tmp)
        t = timeit(lambda: write_meshes(meshes, folder / "gs", "stl"),
                   repeats=max(1, cfg.repeats // 2))
        size = sum(os.path.getsize(p) for p in t.result)
        peak, _ = peak_memory(lambda: write_meshes(meshes, folder / "gs2", "stl"))
        sub = grains.radii[:cfg.loop_subset]
        (folder / "tm").mkdir()
        tb = timeit(lambda: base.trimesh_export_loop(sub, ds.directions, ds.faces,
                                                     folder / "tm"),
                    repeats=max(1, cfg.repeats // 2))
        _profile(cfg, "5", lambda: write_meshes(meshes, folder / "gs3", "stl"))
    row = Row("5", f"write {n:,} grains as binary STL (export.write_meshes)", time=t.median,
              runs=t.runs, cpu=t.cpu, baseline=tb.median * n / len(sub), baseline_kind="extrap",
              peak=peak, target="-")
    row.notes.append(
        f"row 5: {size / 1e6:.0f} MB written to a temporary folder (tmpfs or disk: "
        f"{tempfile.gettempdir()}); building the {n:,} TriangleMesh objects with "
        f"radial.radial_mesh took {fmt_time(build)} more (not in the time); baseline = "
        f"trimesh.Trimesh(...).export per grain on {len(sub)} grains, extrapolated")
    return [row]


def _stream(gen, ds, n: int, chunk: int = 10_000) -> np.ndarray:
    parts = [properties(g.radii, ds) for g in gen.sample_iter(n, 5, chunk=chunk)]
    return np.concatenate(parts)


def row6(cfg: Config) -> list[Row]:
    from grainshape.generate import stream_blocks
    from grainshape.parallel import map_grains

    gen, ds, source = _generator()
    small, large = cfg.stream
    rows = []
    times = {}
    for n in (small, large):
        if n == small:
            t = timeit(lambda n=n: _stream(gen, ds, n), repeats=max(1, cfg.repeats - 2))
            peak, _ = peak_memory(lambda n=n: _stream(gen, ds, n))
        else:   # one run, timed with tracemalloc on (few, large numpy allocations: cheap)
            peak, t = peak_memory(lambda n=n: timeit(lambda: _stream(gen, ds, n), repeats=1,
                                                     warmup=False))
        times[n] = t.median
        r = Row(f"6{'ab'[n == large]}", f"stream {n:,} generated grains (properties only)",
                time=t.median, runs=t.runs, cpu=t.cpu, peak=peak,
                target="< 30 s, < 1 GiB" if n == large else "-")
        if n == large:
            r.met = t.median < 30 and peak < GIB
        rows.append(r)
    # baseline: per-grain loop on a subset, extrapolated to the large n
    model = gen.model_
    k = gen.n_modes_
    coeffs = np.asarray(model.coefficients_)[:, :k]
    corr = np.corrcoef(np.apply_along_axis(_normal_scores, 0, coeffs), rowvar=False)
    m_sub = 200 if cfg.quick else 2000
    tb = timeit(lambda: base.per_grain_generation(
        m_sub, mean=model.mean_, modes=np.asarray(model.modes_)[:k],
        sorted_coefficients=np.sort(coeffs, axis=0), correlation=corr,
        directions=ds.directions, faces=ds.faces, weights=ds.weights,
        floor=gen.radius_floor_), repeats=1, warmup=False)
    rows[1].baseline = tb.median * large / m_sub
    rows[1].baseline_kind = "extrap"
    ratio = times[large] / times[small]
    # the same stream, block by block over 2 worker processes (GrainGenerator.sample_block)
    work = functools.partial(_stream_reduce, ds, gen)
    tp = timeit(lambda: map_grains(work, stream_blocks(large, 5)[1], jobs=2, chunksize=10),
                repeats=1, warmup=False)
    rp = Row("6c", f"stream {large:,} grains, sample_block on 2 workers", time=tp.median,
             runs=tp.runs, cpu=tp.cpu, target="-")
    rows.append(rp)
    rows[1].notes.append(
        f"row 6: chunks of 10,000 from GrainGenerator.sample_iter + batched properties "
        f"(geometry.radial_properties); {large:,} timed once with tracemalloc on; time({large:,}) / time({small:,}) ="
        f" {ratio:.2f} (linear: {large / small:.0f}); linear? "
        f"{'yes' if 0.7 * large / small <= ratio <= 1.3 * large / small else 'NO'}; "
        f"memory growth {fmt_bytes(rows[0].peak)} -> {fmt_bytes(rows[1].peak)}; baseline = "
        f"per-grain Gaussian-copula loop (benchmarks/_baselines.py) on {m_sub:,} grains, "
        f"extrapolated")
    rp.notes.append(
        "row 6c: 2 spawned worker processes (start-up included), the blocks of the one seeded "
        "stream (GrainGenerator.sample_block): the same grains as sample_iter, for any number "
        "of jobs")
    _profile(cfg, "6a", lambda: _stream(gen, ds, small))
    return rows


def _normal_scores(x: np.ndarray) -> np.ndarray:
    from scipy.stats import norm, rankdata

    return norm.ppf(rankdata(x) / (len(x) + 1))


ROW_FUNCS = {"1": row1, "2": row2, "3": row3, "4": row4, "5": row5, "6": row6,
             "7": _commands.row7, "8": _commands.row8, "9": _commands.row9,
             "10": _commands.row10, "11": _commands.row11}
ROW_WORK = {
    "1": "132 stones end to end", "2": "ray casting of a dense mesh", "3": "POD + copula fit",
    "4": "generate grains + properties", "5": "write STL files", "6": "stream generated grains",
    "7": "generate: default vs paper", "8": "analyze, whole process",
    "9": "the 10,000-direction route", "10": "grainshape demo", "11": "start-up",
}
ROW_TARGET = {"1": "< 1 s", "2": "< 50 ms (10k dirs)", "3": "-", "4": "< 0.2 s", "5": "-",
              "6": "< 30 s, < 1 GiB", "7": "<= 1.5x paper", "8": "<= 3 s", "9": "<= 10 s, 5 s",
              "10": "<= 75 s", "11": "<= 1.5x, 2x bare"}


def run(rows: list[str], cfg: Config) -> tuple[list[Row], int]:
    out: list[Row] = []
    failures = 0
    for key in rows:
        t0 = time.perf_counter()
        try:
            out.extend(ROW_FUNCS[key](cfg))
        except ImportError as exc:
            out.append(Row(key, ROW_WORK[key], target=ROW_TARGET[key],
                           status=f"n/a (module not available: {exc})"[:90]))
        except Exception as exc:  # noqa: BLE001 - one failing row must not hide the others
            if isinstance(exc, AttributeError) and str(exc).startswith("module "):
                out.append(Row(key, ROW_WORK[key], target=ROW_TARGET[key],
                               status=f"n/a (module not available: {exc})"[:90]))
                continue
            failures += 1
            out.append(Row(key, ROW_WORK[key], target=ROW_TARGET[key],
                           status=f"error: {type(exc).__name__}: {exc}"[:120]))
        print(f"  row {key} measured in {time.perf_counter() - t0:.0f} s", file=sys.stderr,
              flush=True)
    return out, failures


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true",
                        help="smaller sizes and fewer repeats (smoke test)")
    parser.add_argument("--rows", default=",".join(ALL_ROWS),
                        help="comma-separated rows to run (default: all: 1,...,11)")
    parser.add_argument("--blas-threads", type=int, default=None, metavar="N",
                        help="limit BLAS threads to N for every row (threadpoolctl; row 3 "
                             "always measures 1 and 2)")
    parser.add_argument("--profile", action="store_true",
                        help="also print a cProfile summary of the grainshape part of each row")
    args = parser.parse_args(argv)
    rows = [r.strip() for r in args.rows.split(",") if r.strip()]
    bad = [r for r in rows if r not in ROW_FUNCS]
    if bad:
        parser.error(f"--rows: unknown row(s) {bad}; choose from {','.join(ALL_ROWS)}")
    cfg = Config(args.quick, args.profile)
    start = time.perf_counter()
    import grainshape

    print(f"grainshape {grainshape.__version__} benchmarks"
          f"{' (--quick: reduced sizes)' if cfg.quick else ''}")
    for line in environment():
        print(line)
    print("times: median wall clock of (xN) runs after a warm-up; ratio = baseline / grainshape;"
          " peak mem = tracemalloc peak of one run (numpy included, Embree's C++ BVH not);"
          " extrap = baseline measured on a subset and extrapolated linearly")
    print()
    if args.blas_threads is not None:
        if not can_set_threads():
            parser.error("--blas-threads needs threadpoolctl (pip install threadpoolctl)")
        print(f"BLAS threads limited to {args.blas_threads} for every row (--blas-threads)")
    with blas_threads(args.blas_threads):
        table, failures = run(rows, cfg)
    if cfg.quick:   # targets are for the full sizes: do not judge the reduced ones
        for r in table:
            r.met = None
            if r.target not in ("", "-"):
                r.target += " (full size)"
    for line in render(table):
        print(line)
    for text in cfg.profiles:
        print()
        print(text)
    print()
    load = os.getloadavg() if hasattr(os, "getloadavg") else (float("nan"),) * 3
    print(f"total benchmark time {time.perf_counter() - start:.0f} s; load average at the end "
          f"{load[0]:.2f} {load[1]:.2f} {load[2]:.2f}")
    return 1 if failures else 0


if __name__ == "__main__":
    sys.exit(main())
