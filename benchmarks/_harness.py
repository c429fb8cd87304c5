"""Timing, memory and table helpers of the grainshape benchmarks (benchmarks/run.py).

Times are wall-clock medians of several runs (``time.perf_counter``) after one warm-up run, so
caches that a real session keeps (direction sets, imports, embree scenes of *other* meshes) do not
count. Peak memory is the ``tracemalloc`` peak of one separate run: it counts every allocation
made through Python's allocators, numpy arrays included (numpy reports its data buffers to
tracemalloc), but not memory allocated by C++ libraries such as Embree's BVH.
"""

from __future__ import annotations

import contextlib
import gc
import hashlib
import os
import pickle
import platform
import resource
import statistics
import subprocess
import sys
import time
import tracemalloc
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np


class Cache:
    """Pickles in a folder, keyed by a string (hashed); written atomically."""

    def __init__(self, folder):
        self.folder = Path(folder)
        self.folder.mkdir(parents=True, exist_ok=True)

    def get(self, key: str, compute):
        path = self.folder / f"{hashlib.sha1(key.encode()).hexdigest()[:16]}.pkl"
        if path.exists():
            return pickle.loads(path.read_bytes())
        value = compute()
        tmp = path.with_suffix(".tmp")
        tmp.write_bytes(pickle.dumps(value))
        tmp.replace(path)
        return value


def run_timed(cmd: list[str], env: dict, **kwargs) -> tuple[float, float, object]:
    """``(wall, CPU, completed process)`` of one child process ``cmd`` (CPU: user + system of
    the child, from ``getrusage``); ``kwargs`` go to ``subprocess.run``."""
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    t0 = time.perf_counter()
    done = subprocess.run(cmd, env=env, text=True, **kwargs)
    wall = time.perf_counter() - t0
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    cpu = (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)
    return wall, cpu, done


@dataclass
class Timing:
    """Median wall time of ``runs`` runs (seconds) and the last result."""

    median: float
    runs: int
    times: list[float]
    result: object = None
    cpu: float = 0.0              # median CPU time of this process (all its threads)


def timeit(fn: Callable[[], object], *, repeats: int, warmup: bool = True) -> Timing:
    """Median wall-clock time of ``fn()`` over ``repeats`` runs (after one warm-up run)."""
    if warmup:
        fn()
    times, cpu = [], []
    result = None
    for _ in range(max(1, repeats)):
        gc.collect()
        c0 = time.process_time()
        t0 = time.perf_counter()
        result = fn()
        times.append(time.perf_counter() - t0)
        cpu.append(time.process_time() - c0)
    return Timing(statistics.median(times), len(times), times, result, statistics.median(cpu))


def peak_memory(fn: Callable[[], object]) -> tuple[int, object]:
    """(tracemalloc peak in bytes above the start, result) of one run of ``fn()``."""
    gc.collect()
    was = tracemalloc.is_tracing()
    if not was:
        tracemalloc.start()
    tracemalloc.reset_peak()
    base, _ = tracemalloc.get_traced_memory()
    try:
        result = fn()
        _, peak = tracemalloc.get_traced_memory()
    finally:
        if not was:
            tracemalloc.stop()
    return peak - base, result


def can_set_threads() -> bool:
    """True when threadpoolctl is installed (BLAS threads can be changed in this process)."""
    try:
        import threadpoolctl  # noqa: F401
    except ImportError:
        return False
    return True


@contextlib.contextmanager
def blas_threads(n: int | None):
    """Limit BLAS/OpenMP threads to ``n`` inside the block (threadpoolctl); None = leave as is."""
    if n is None:
        yield
        return
    from threadpoolctl import threadpool_limits

    with threadpool_limits(limits=n):
        yield


@dataclass
class Row:
    """One line of the benchmark table."""

    row: str
    work: str
    time: float | None = None
    runs: int = 0
    cpu: float | None = None      # CPU seconds of the grainshape run (process, all threads)
    baseline: float | None = None
    baseline_kind: str = ""       # "" measured, "extrap" extrapolated from a subset
    peak: int | None = None       # bytes (tracemalloc)
    target: str = ""
    met: bool | None = None
    status: str = ""              # "n/a (...)" or "error: ..." when the row could not run
    notes: list[str] = field(default_factory=list)


def fmt_time(t: float | None) -> str:
    if t is None:
        return "-"
    if t < 1e-3:
        return f"{t * 1e6:.0f} us"
    if t < 1.0:
        return f"{t * 1e3:.1f} ms"
    if t < 100:
        return f"{t:.2f} s"
    return f"{t:.0f} s"


def fmt_bytes(b: int | None) -> str:
    if b is None:
        return "-"
    if b < 1 << 20:
        return f"{b / 1024:.0f} KiB"
    if b < 1 << 30:
        return f"{b / (1 << 20):.1f} MiB"
    return f"{b / (1 << 30):.2f} GiB"


def environment() -> list[str]:
    """Header lines: machine, Python, numpy and BLAS, thread environment variables."""
    try:
        cores = len(os.sched_getaffinity(0))
    except AttributeError:  # pragma: no cover - not Linux
        cores = os.cpu_count()
    lines = [
        f"machine: {platform.machine()} {platform.processor() or ''}".rstrip()
        + f", {os.cpu_count()} logical cores ({cores} usable), {platform.system()} "
          f"{platform.release()}",
        f"python {sys.version.split()[0]}, numpy {np.__version__}",
    ]
    try:
        import scipy

        lines[-1] += f", scipy {scipy.__version__}"
    except ImportError:  # pragma: no cover
        pass
    try:
        from threadpoolctl import threadpool_info

        pools = threadpool_info()
        for p in pools:
            lines.append(
                f"threadpool: {p.get('user_api')} {p.get('internal_api')} {p.get('version')} "
                f"({p.get('architecture', '?')}, {p.get('threading_layer', '?')}), "
                f"{p.get('num_threads')} threads by default"
            )
        if not pools:
            lines.append("threadpool: none reported by threadpoolctl")
    except ImportError:
        cfg = np.show_config(mode="dicts") if "mode" in np.show_config.__code__.co_varnames \
            else {}
        blas = cfg.get("Build Dependencies", {}).get("blas", {}) if cfg else {}
        lines.append(f"BLAS: {blas.get('name', '?')} {blas.get('version', '')} "
                     "(threadpoolctl not installed: thread counts unknown)")
    if hasattr(os, "getloadavg"):
        load = os.getloadavg()
        busy = load[0] > 0.5 * (cores or 1)
        lines.append(f"load average at start: {load[0]:.2f} {load[1]:.2f} {load[2]:.2f}"
                     + (" (other processes share the CPU: wall times grow, compare the cpu "
                        "times)" if busy else ""))
    env = {k: os.environ.get(k) for k in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS",
                                           "MKL_NUM_THREADS")}
    lines.append("env: " + ", ".join(f"{k}={v if v is not None else '(unset)'}"
                                      for k, v in env.items()))
    return lines


def render(rows: list[Row]) -> list[str]:
    """The table as text lines (fixed-width columns, notes as footnotes)."""
    head = ["row", "work", "grainshape (median, runs, cpu)", "baseline", "ratio", "peak mem",
            "target", "met?"]
    body = []
    foot = []
    for r in rows:
        marks = ""
        for note in r.notes:
            foot.append(note)
            marks += f"[{len(foot)}]"
        if r.status:
            body.append([r.row, r.work + marks, r.status, "", "", "", r.target, "-"])
            continue
        gs = f"{fmt_time(r.time)} (x{r.runs})" if r.time is not None else "-"
        if r.time is not None and r.cpu is not None:
            gs += f" cpu {fmt_time(r.cpu)}"
        base = fmt_time(r.baseline)
        if r.baseline is not None and r.baseline_kind:
            base += f" ({r.baseline_kind})"
        ratio = (f"{r.baseline / r.time:.1f}x" if (r.baseline is not None and r.time)
                 else "-")
        met = "-" if r.met is None else ("yes" if r.met else "NO")
        body.append([r.row, r.work + marks, gs, base, ratio, fmt_bytes(r.peak), r.target, met])
    widths = [max(len(str(x[i])) for x in [head] + body) for i in range(len(head))]
    sep = "-+-".join("-" * w for w in widths)
    out = [" | ".join(h.ljust(w) for h, w in zip(head, widths, strict=True)), sep]
    for line in body:
        out.append(" | ".join(str(c).ljust(w) for c, w in zip(line, widths, strict=True)))
    if foot:
        out.append("")
        out.extend(f"[{i}] {note}" for i, note in enumerate(foot, 1))
    return out
