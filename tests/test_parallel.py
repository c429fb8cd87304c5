"""grainshape.parallel: serial, process-pool and Dask runs give identical, ordered results."""

from __future__ import annotations

import functools
import math
import sys
import time

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from grainshape import TriangleMesh
from grainshape.errors import GrainReadError, ParameterError
from grainshape.parallel import DEFAULT_CHUNK_SIZE, Chunk, map_grains, plan_chunks

# --------------------------------------------------------------------------------------------
# Work functions (top level so that they pickle by reference into spawned processes; Dask
# workers do not have tests/ on sys.path, so the module is registered by value for them).


def _measure(mesh: TriangleMesh) -> dict:
    """Volume, centroid and principal moments of one mesh (exact tetrahedron sums)."""
    try:
        from grainshape.geometry import mass_properties
    except ImportError:  # geometry not there yet: the same exact sums written out here
        tri = mesh.triangles
        a, b, c = tri[:, 0], tri[:, 1], tri[:, 2]
        v6 = np.einsum("ij,ij->i", a, np.cross(b, c))
        volume = v6.sum() / 6.0
        centroid = ((a + b + c) * v6[:, None]).sum(0) / (24.0 * volume)
        return {"volume": volume, "centroid": centroid}
    mp = mass_properties(mesh)
    return {"volume": mp.volume[0], "centroid": mp.centroid[0],
            "moments": np.linalg.eigvalsh(mp.inertia[0])}


def _fail_on_third(mesh: TriangleMesh):
    if mesh.name == "grain_2":
        raise GrainReadError(f"{mesh.name}.obj", "truncated after 12 faces")
    return _measure(mesh)


def _gaussian_chunk(chunk: Chunk) -> np.ndarray:
    return chunk.rng().standard_normal((chunk.size, 3))


def _square(x):
    return x * x


def _pid(_):
    import os

    return os.getpid()


def _blas_sums(seed: int) -> bytes:
    """Reductions that a multi-threaded BLAS splits (and so sums in another order)."""
    g = np.random.default_rng(seed)
    a = g.standard_normal((300, 400))
    gram = a.T @ a
    w = np.linalg.eigvalsh(gram)
    return (gram.sum(axis=0) @ w[:, None] * 1e-3).tobytes() + np.linalg.svd(a[:, :50])[1].tobytes()


def _meshes(n: int = 6) -> list[TriangleMesh]:
    """n perturbed, scaled icospheres (distinct volumes and centroids)."""
    import trimesh

    s = trimesh.creation.icosphere(subdivisions=3)
    g = np.random.default_rng(7)
    out = []
    for i in range(n):
        v = s.vertices * (1.0 + 0.1 * g.random((len(s.vertices), 1))) * np.array(
            [1.0 + 0.3 * i, 1.0, 0.8]) + g.normal(size=3)
        out.append(TriangleMesh(v, s.faces, name=f"grain_{i}"))
    return out


def _assert_same(a: list[dict], b: list[dict]) -> None:
    assert len(a) == len(b)
    for x, y in zip(a, b, strict=True):
        assert x.keys() == y.keys()
        for key in x:
            np.testing.assert_array_equal(x[key], y[key])


@pytest.fixture(scope="module")
def meshes() -> list[TriangleMesh]:
    return _meshes()


@pytest.fixture(scope="module")
def pool():
    """One 2-process spawn pool shared by the process-pool tests (start-up paid once)."""
    import concurrent.futures
    import multiprocessing

    with concurrent.futures.ProcessPoolExecutor(
            2, mp_context=multiprocessing.get_context("spawn")) as executor:
        yield executor


@pytest.fixture(scope="module")
def dask_client():
    """One 2-worker LocalCluster (processes) for the module's Dask tests."""
    distributed = pytest.importorskip("dask.distributed")
    import logging

    import cloudpickle

    cloudpickle.register_pickle_by_value(sys.modules[__name__])
    cluster = distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                                       dashboard_address="127.0.0.1:0", silence_logs=logging.ERROR)
    client = distributed.Client(cluster, set_as_default=False)
    try:
        yield client
    finally:
        client.close()
        cluster.close()
        cloudpickle.unregister_pickle_by_value(sys.modules[__name__])


# --------------------------------------------------------------------------------------------
# Serial


def test_serial_is_a_plain_loop(meshes):
    got = map_grains(_measure, meshes)
    _assert_same(got, [_measure(m) for m in meshes])
    # closed form sanity of the workload: volumes grow with the x stretch
    volumes = [r["volume"] for r in got]
    assert all(v > 0 for v in volumes)


def test_progress_wrapper_sees_every_item_with_a_length(pool):
    seen = []

    def progress(iterable):
        seen.append(len(iterable))
        for x in iterable:
            seen.append("tick")
            yield x

    map_grains(_square, range(5), progress=progress)
    assert seen == [5] + ["tick"] * 5
    seen.clear()
    assert map_grains(_square, range(5), scheduler=pool, progress=progress) == [0, 1, 4, 9, 16]
    assert seen == [5] + ["tick"] * 5


def test_serial_on_error_return_and_raise(meshes):
    got = map_grains(_fail_on_third, meshes, on_error="return")
    assert isinstance(got[2], GrainReadError)
    assert got[2].path == "grain_2.obj"
    _assert_same([g for i, g in enumerate(got) if i != 2],
                 [_measure(m) for i, m in enumerate(meshes) if i != 2])
    with pytest.raises(GrainReadError, match=r"grain_2\.obj: truncated"):
        map_grains(_fail_on_third, meshes)


# --------------------------------------------------------------------------------------------
# Process pool


def test_process_pool_matches_serial(meshes, pool):
    serial = map_grains(_measure, meshes)
    # jobs=2 starts (and shuts down) its own spawned pool
    _assert_same(map_grains(_measure, meshes, jobs=2), serial)
    for chunksize in (None, 1, 4):
        _assert_same(map_grains(_measure, meshes, scheduler=pool, chunksize=chunksize), serial)


def test_process_pool_failure_is_returned_in_place_with_its_path(meshes, pool):
    got = map_grains(_fail_on_third, meshes, scheduler=pool, chunksize=2, on_error="return")
    err = got[2]
    # GrainReadError(path, problem) does not survive plain pickling; it must come back intact
    assert type(err) is GrainReadError
    assert err.path == "grain_2.obj" and err.problem == "truncated after 12 faces"
    assert str(err) == "grain_2.obj: truncated after 12 faces"
    assert any("worker process" in note for note in err.__notes__)
    _assert_same([g for i, g in enumerate(got) if i != 2],
                 [_measure(m) for i, m in enumerate(meshes) if i != 2])


def test_process_pool_raises_first_failure(meshes, pool):
    with pytest.raises(GrainReadError, match=r"grain_2\.obj: truncated"):
        map_grains(_fail_on_third, meshes, scheduler=pool, chunksize=1)


def test_workers_raise_the_first_failure_in_input_order_with_its_traceback(meshes):
    with pytest.raises(GrainReadError, match=r"grain_2\.obj: truncated") as err:
        map_grains(_fail_on_third, meshes, jobs=2, chunksize=1)
    (note,) = err.value.__notes__
    assert "raised in a worker process" in note and "_fail_on_third" in note
    got = map_grains(_fail_on_third, meshes, jobs=2, on_error="return")
    assert type(got[2]) is GrainReadError and got[2].path == "grain_2.obj"


def test_same_bytes_for_one_and_two_jobs_with_blas_reductions():
    seeds = list(range(6))
    serial = map_grains(_blas_sums, seeds)
    assert map_grains(_blas_sums, seeds, jobs=2) == serial
    assert map_grains(_blas_sums, seeds, jobs=2, chunksize=1) == serial
    assert len(set(serial)) == len(seeds)


def test_worker_processes_are_reused_across_calls():
    import os

    first = set(map_grains(_pid, range(8), jobs=2, chunksize=1))
    second = set(map_grains(_pid, range(8), jobs=2, chunksize=1))
    assert os.getpid() not in first and 1 <= len(first) <= 2
    assert first & second          # the same processes served the second call


def test_available_memory_is_what_the_kernel_calls_available():
    from grainshape.parallel import available_memory

    with open("/proc/meminfo", encoding="ascii") as handle:
        info = {line.split(":")[0]: int(line.split()[1]) * 1024 for line in handle}
    got = available_memory()
    assert 0 < got <= info["MemTotal"]                 # never RAM + swap
    assert got == pytest.approx(info["MemAvailable"], rel=0.2)


def test_lambdas_travel_and_an_unpicklable_func_is_refused_clearly():
    import threading

    # functions travel with cloudpickle: a lambda and a closure run on the workers
    offset = 3
    assert map_grains(lambda x: x + offset, range(4), jobs=2) == [3, 4, 5, 6]
    lock = threading.Lock()
    with pytest.raises(ParameterError, match=r"`func` must be picklable.*jobs=2"):
        map_grains(lambda x: (lock, x), range(4), jobs=2)


# --------------------------------------------------------------------------------------------
# Dask


def test_dask_local_cluster_matches_serial(meshes, dask_client):
    serial = map_grains(_measure, meshes)
    _assert_same(map_grains(_measure, meshes, scheduler=dask_client), serial)
    _assert_same(map_grains(_measure, meshes, scheduler=dask_client, chunksize=1), serial)
    got = map_grains(_fail_on_third, meshes, scheduler=dask_client, on_error="return")
    assert type(got[2]) is GrainReadError and got[2].path == "grain_2.obj"
    with pytest.raises(GrainReadError, match="grain_2"):
        map_grains(_fail_on_third, meshes, scheduler=dask_client)


def test_dask_scheduler_by_address(meshes, dask_client):
    address = dask_client.scheduler.address
    assert address.startswith("tcp://")
    _assert_same(map_grains(_measure, meshes, scheduler=f"dask:{address}"),
                 map_grains(_measure, meshes))


def test_dask_string_starts_its_own_local_cluster():
    # builtin function: pickles by reference everywhere
    assert map_grains(math.sqrt, [4.0, 9.0, 2.0], jobs=2, scheduler="dask") == [
        2.0, 3.0, math.sqrt(2.0)]


def test_bad_dask_address_fails_fast():
    start = time.perf_counter()
    with pytest.raises(ParameterError, match=r"no Dask scheduler answered at 'tcp://127\.0\.0\.1:9'"):
        map_grains(math.sqrt, [1.0], scheduler="dask:tcp://127.0.0.1:9", connect_timeout=1.0)
    assert time.perf_counter() - start < 15


# --------------------------------------------------------------------------------------------
# Parameters


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"jobs": 0}, r"`jobs` must be an integer >= 1, got 0"),
        ({"jobs": 1.5}, r"`jobs` must be an integer >= 1, got 1.5"),
        ({"jobs": True}, r"`jobs` must be an integer >= 1, got True"),
        ({"on_error": "skip"}, r"`on_error` must be 'raise' or 'return', got 'skip'"),
        ({"chunksize": 0}, r"`chunksize` must be an integer >= 1 or None, got 0"),
        ({"scheduler": "ray"}, r"`scheduler` must be .* got 'ray'"),
        ({"scheduler": "dask:localhost:8786"}, r"got 'dask:localhost:8786'"),
        ({"scheduler": 3}, r"`scheduler` must be .* got int 3"),
        ({"connect_timeout": 0}, r"`connect_timeout` must be a number > 0, got 0"),
    ],
)
def test_bad_parameters(kwargs, match):
    with pytest.raises(ParameterError, match=match):
        map_grains(_square, range(3), **kwargs)


def test_func_must_be_callable():
    with pytest.raises(ParameterError, match=r"`func` must be callable, got int"):
        map_grains(3, range(3))


# --------------------------------------------------------------------------------------------
# Seeded chunks


@settings(max_examples=60, deadline=None)
@given(n=st.integers(0, 5000), size=st.integers(1, 1500), seed=st.integers(0, 2**32))
def test_plan_chunks_cover_the_range_with_spawned_seeds(n, size, seed):
    chunks = plan_chunks(n, seed=seed, chunk_size=size)
    assert len(chunks) == math.ceil(n / size)
    assert [c.index for c in chunks] == list(range(len(chunks)))
    assert sum(c.size for c in chunks) == n
    if chunks:
        assert chunks[0].start == 0 and chunks[-1].stop == n
        assert all(a.stop == b.start for a, b in zip(chunks, chunks[1:], strict=False))
        assert all(c.size == size for c in chunks[:-1])
        children = np.random.SeedSequence(seed).spawn(len(chunks))
        assert all(c.seed.spawn_key == s.spawn_key and c.seed.entropy == s.entropy
                   for c, s in zip(chunks, children, strict=True))


def _chunked(n, seed, size=500, **kw):
    return np.concatenate(map_grains(_gaussian_chunk, plan_chunks(n, seed=seed, chunk_size=size),
                                     chunksize=1, **kw))


def test_chunk_results_do_not_depend_on_workers(pool, dask_client):
    n, seed = 2345, 2024
    serial = _chunked(n, seed)
    assert serial.shape == (n, 3)
    np.testing.assert_array_equal(_chunked(n, seed, scheduler=pool), serial)
    np.testing.assert_array_equal(_chunked(n, seed, jobs=2), serial)
    np.testing.assert_array_equal(_chunked(n, seed, scheduler=dask_client), serial)
    # a different seed gives different numbers (the seeds really are used)
    assert not np.array_equal(_chunked(n, seed + 1), serial)
    # chunks are statistically independent streams: no two chunks start alike
    firsts = serial[::500]
    assert len(np.unique(firsts[:, 0])) == len(firsts)


def test_chunk_seed_from_generator_is_deterministic_given_its_state():
    a = plan_chunks(10, seed=np.random.default_rng(5), chunk_size=3)
    b = plan_chunks(10, seed=np.random.default_rng(5), chunk_size=3)
    assert [c.rng().random() for c in a] == [c.rng().random() for c in b]
    assert len(plan_chunks(0, seed=1)) == 0
    assert plan_chunks(DEFAULT_CHUNK_SIZE + 1, seed=1)[-1].size == 1


@pytest.mark.parametrize(
    ("call", "match"),
    [
        (functools.partial(plan_chunks, -1, seed=0), r"`n` must be an integer >= 0, got -1"),
        (functools.partial(plan_chunks, 10, seed=0, chunk_size=0),
         r"`chunk_size` must be an integer >= 1, got 0"),
        (functools.partial(plan_chunks, 10, seed=-3), r"`seed` must be .* got -3"),
        (functools.partial(plan_chunks, 10, seed="a"), r"`seed` must be .* got 'a'"),
    ],
)
def test_plan_chunks_bad_parameters(call, match):
    with pytest.raises(ParameterError, match=match):
        call()


# --------------------------------------------------------------------------------------------
# Generation on seeded chunks


@pytest.fixture(scope="module")
def generator():
    from grainshape.generate import GrainGenerator
    from grainshape.pod import ShapeModel

    g = np.random.default_rng(3)
    radii = 1.0 + 0.2 * g.random((25, 1)) + 0.05 * g.standard_normal((25, 40))
    return GrainGenerator().fit(ShapeModel().fit(radii))


def test_stream_blocks_identical_for_any_jobs(generator, pool):
    """The generator's seeded stream drawn block by block on a pool is ``sample`` itself."""
    from grainshape.generate import STREAM_BLOCK, stream_blocks

    n = 2 * STREAM_BLOCK + 250
    _, blocks = stream_blocks(n, 9)
    assert [b.size for b in blocks] == [STREAM_BLOCK, STREAM_BLOCK, 250]
    pooled = map_grains(generator.sample_block, blocks, scheduler=pool, chunksize=1)
    whole = generator.sample(n, 9)
    two_jobs = map_grains(generator.sample_block, blocks, jobs=2, chunksize=1)
    assert np.concatenate([b.radii for b in two_jobs]).tobytes() == whole.radii.tobytes()
    np.testing.assert_array_equal(np.concatenate([b.radii for b in pooled]), whole.radii)
    np.testing.assert_array_equal(np.concatenate([b.coefficients for b in pooled]),
                                  whole.coefficients)
    assert [b.first_index for b in pooled] == [0, STREAM_BLOCK, 2 * STREAM_BLOCK]
    assert sum(b.n_drawn for b in pooled) == whole.n_drawn
    # block i is drawn from the i-th spawned seed, nothing hidden
    child = np.random.SeedSequence(9).spawn(3)[1]
    np.testing.assert_array_equal(pooled[1].radii, generator.sample_block(
        Chunk(1, STREAM_BLOCK, 2 * STREAM_BLOCK, child)).radii)


# --------------------------------------------------------------------------------------------
# Benchmark harness smoke test (the speed itself is measured by `make bench`, never here)


def test_benchmark_quick_row_runs_and_prints_one_table():
    import subprocess
    from pathlib import Path

    root = Path(__file__).resolve().parents[1]
    script = root / "benchmarks" / "run.py"
    proc = subprocess.run([sys.executable, str(script), "--quick", "--rows", "3"], cwd=root,
                          capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stdout + proc.stderr
    lines = proc.stdout.splitlines()
    header = next(i for i, ln in enumerate(lines) if ln.startswith("row "))
    assert "baseline" in lines[header] and "peak mem" in lines[header]
    assert lines[header + 2].startswith("3a ") and lines[header + 3].startswith("3b ")
    assert "1 BLAS thread" in lines[header + 2] and "2 BLAS threads" in lines[header + 3]
    assert "error" not in proc.stdout and "n/a" not in proc.stdout
    assert any(ln.startswith("threadpool:") or ln.startswith("BLAS:") for ln in lines[:header])
    bad = subprocess.run([sys.executable, str(script), "--rows", "99"], cwd=root,
                         capture_output=True, text=True, timeout=120)
    assert bad.returncode == 2 and "unknown row(s) ['99']" in bad.stderr
