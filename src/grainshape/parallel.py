"""Run per-grain work serially, on local worker processes or on Dask, with identical results.

Entry points:

* :func:`map_grains` applies a function to every item of a sequence (read one file, measure one
  grain, cast the rays of one mesh...) and returns the results **in input order**. ``jobs=1`` runs
  in this process; ``jobs=N`` runs on N worker processes of joblib's loky backend (kept alive and
  reused by the next call, results in order, functions sent with cloudpickle);
  ``scheduler="dask"`` starts a local Dask cluster of ``jobs`` single-threaded worker processes,
  ``scheduler="dask:tcp://host:port"`` uses an existing Dask scheduler, both through joblib's
  Dask backend. The items travel to other processes by pickling.
* :func:`plan_chunks` cuts seeded work into fixed chunks: ``n`` grains in chunks of ``chunk_size``
  **independent of the number of workers**, chunk ``i`` with the ``i``-th child of
  ``numpy.random.SeedSequence(seed).spawn(...)``. Every chunk draws the same random numbers
  whichever process runs it (``map_grains(func, plan_chunks(...))``). The seeded stream of virtual
  grains is defined on these chunks (:func:`grainshape.generate.stream_blocks`), so generation
  across workers gives, grain for grain, the same result for any ``jobs`` and any scheduler.
* :func:`available_memory`: bytes of memory the system can give now without swapping (psutil).

Failures: with ``on_error="raise"`` (default) the exception of the first failing item, in input
order, is raised in the caller (as a serial loop would); with ``on_error="return"`` the exception
object takes the place of the item's result so that a batch can report one bad file and go on.
Exceptions are carried back from worker processes with their class, arguments and attributes
(also for exception classes whose ``__init__`` signature does not pickle), and the worker's
traceback is attached as a note.

Identical bytes for any ``jobs``: every item runs with one BLAS thread, in the worker processes
and in the serial path alike (:mod:`threadpoolctl`), because a BLAS reduction split over threads
sums in another order; the chunks of work never depend on the number of workers. Dask and
joblib's Dask backend are imported only when a Dask scheduler is requested.
"""

from __future__ import annotations

import concurrent.futures
import math
import pickle
import traceback
import warnings
from collections.abc import Callable, Iterable, Iterator, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from ._params import check_int
from .errors import GrainshapeError, ParameterError

__all__ = [
    "map_grains",
    "plan_chunks",
    "Chunk",
    "DEFAULT_CHUNK_SIZE",
    "available_memory",
]

#: Grains per chunk in :func:`plan_chunks` when no ``chunk_size`` is given.
DEFAULT_CHUNK_SIZE = 1000

_ON_ERROR = ("raise", "return")
_LOCAL_HTTP = "127.0.0.1:0"  # Dask HTTP/dashboard server of local clusters: any free local port
_SCHEDULERS = "None, 'processes', 'dask' or 'dask:tcp://HOST:PORT'"


def available_memory() -> float | None:
    """Bytes of memory available to a new allocation without swapping (psutil's
    ``virtual_memory().available``: free memory plus reclaimable caches), or None if unknown."""
    try:
        import psutil

        return float(psutil.virtual_memory().available)
    except (ImportError, OSError, RuntimeError):  # pragma: no cover - no psutil / no /proc
        return None


# --------------------------------------------------------------------------------------------
# Exceptions across processes


@dataclass(frozen=True)
class _Failure:
    """An exception raised in a worker, in a form that always pickles."""

    payload: bytes | None  # pickle of the exception when it round-trips, else None
    cls: Any  # the exception class (pickled by reference) or None if not importable
    args: tuple
    state: dict
    text: str  # str(exc), used when the class cannot be rebuilt
    type_name: str
    remote_traceback: str


def _pickles(value) -> bool:
    try:
        pickle.loads(pickle.dumps(value))
    except Exception:  # noqa: BLE001 - any pickling problem means: it does not travel
        return False
    return True


def _pack_exception(exc: BaseException) -> _Failure:
    tb = "".join(traceback.format_exception(type(exc), exc, exc.__traceback__))
    payload = pickle.dumps(exc) if _pickles(exc) else None
    cls = type(exc) if _pickles(type(exc)) else None
    state = {key: value for key, value in vars(exc).items() if _pickles(value)}
    args = tuple(exc.args) if _pickles(tuple(exc.args)) else (str(exc),)
    return _Failure(payload, cls, args, state, str(exc),
                    f"{type(exc).__module__}.{type(exc).__qualname__}", tb)


def _unpack_exception(failure: _Failure) -> BaseException:
    exc: BaseException | None = None
    if failure.payload is not None:
        try:
            exc = pickle.loads(failure.payload)
        except Exception:  # noqa: BLE001 - e.g. a class importable in the worker only
            exc = None
    if exc is None and failure.cls is not None:
        try:
            exc = failure.cls.__new__(failure.cls)
            exc.args = failure.args
            vars(exc).update(failure.state)
        except Exception:  # noqa: BLE001 - a class that cannot be rebuilt by hand
            exc = None
    if exc is None:
        exc = GrainshapeError(f"{failure.type_name}: {failure.text}")
    exc.add_note(f"raised in a worker process:\n{failure.remote_traceback.rstrip()}")
    return exc


# --------------------------------------------------------------------------------------------
# What runs in the workers (top level, so that it pickles)


def _one_blas_thread():
    """Context limiting BLAS to one thread (threadpoolctl), in workers and serial runs alike."""
    from threadpoolctl import threadpool_limits

    return threadpool_limits(limits=1, user_api="blas")


def _run_chunk(func: Callable, items: Sequence, catch: bool) -> list:
    """Apply ``func`` to ``items`` with one BLAS thread; failures become :class:`_Failure`."""
    out = []
    with _one_blas_thread():
        for item in items:
            try:
                out.append(func(item))
            except Exception as exc:  # noqa: BLE001 - reported to the caller, never swallowed
                out.append(_pack_exception(exc))
                if not catch:
                    break  # the caller raises at this item; the rest of the chunk is not needed
    return out


# --------------------------------------------------------------------------------------------
# Checks


def _parse_scheduler(scheduler) -> tuple[str, Any]:
    """Return ("processes"|"executor"|"dask-local"|"dask-address"|"dask-client", detail)."""
    if scheduler is None or scheduler == "processes":
        return "processes", None
    if isinstance(scheduler, concurrent.futures.Executor):
        return "executor", scheduler
    if isinstance(scheduler, str):
        if scheduler == "dask":
            return "dask-local", None
        address = scheduler[len("dask:"):] if scheduler.startswith("dask:") else ""
        if address.startswith("tcp://") and len(address) > len("tcp://"):
            return "dask-address", address
        raise ParameterError(f"`scheduler` must be {_SCHEDULERS}, got {scheduler!r}")
    if callable(getattr(scheduler, "submit", None)) and callable(getattr(scheduler, "gather",
                                                                         None)):
        return "dask-client", scheduler
    raise ParameterError(
        f"`scheduler` must be {_SCHEDULERS}, a concurrent.futures.Executor or a "
        f"dask.distributed.Client, got {type(scheduler).__name__} {scheduler!r}")


class _Sized:
    """An iterator with a length, so that progress wrappers (tqdm) know the total."""

    def __init__(self, iterator: Iterator, length: int):
        self._iterator = iterator
        self._length = length

    def __iter__(self):
        return self._iterator

    def __len__(self):
        return self._length


def _chunk_bounds(n: int, size: int) -> list[tuple[int, int]]:
    return [(start, min(start + size, n)) for start in range(0, n, size)]


# --------------------------------------------------------------------------------------------
# map_grains


def map_grains(func: Callable[[Any], Any], items: Iterable, *, jobs: int = 1,
               scheduler=None, progress: Callable[[Iterable], Iterable] | None = None,
               chunksize: int | None = None, on_error: str = "raise",
               connect_timeout: float = 10.0) -> list:
    """Apply ``func`` to every item and return the results in input order.

    Parameters
    ----------
    func : callable
        ``func(item) -> result``. For ``jobs > 1`` it must pickle with cloudpickle (functions,
        :func:`functools.partial`, lambdas and closures over picklable values do).
    items : iterable
        The work items (paths, meshes, ...). Consumed once, into a list.
    jobs : int, optional
        Number of worker processes. ``1`` (default) runs serially in this process, unless a
        Dask ``scheduler`` is given.
    scheduler : None, str or dask.distributed.Client, optional
        ``None`` or ``"processes"``: serial for ``jobs=1``, else ``jobs`` loky worker processes
        (joblib), reused across calls. ``"dask"``: a temporary ``LocalCluster(n_workers=jobs,
        threads_per_worker=1, processes=True)`` whose HTTP server takes a free port on
        127.0.0.1 (never the fixed 8787). ``"dask:tcp://HOST:PORT"``: an existing Dask
        scheduler. A :class:`concurrent.futures.Executor` or a ``dask.distributed.Client`` is
        used as is (not shut down).
    progress : callable, optional
        Wrapper of an iterable (e.g. ``tqdm.tqdm``); it receives an iterable with ``len`` that
        yields once per finished item, in input order.
    chunksize : int, optional
        Items per task sent to a worker. Default: about four tasks per worker. It never
        changes the results.
    on_error : {"raise", "return"}, optional
        ``"raise"``: raise the exception of the first failing item (in input order).
        ``"return"``: put the exception object in that item's place and carry on.
    connect_timeout : float, optional
        Seconds to wait for a Dask scheduler given by address before giving up.

    Returns
    -------
    list
        ``[func(item) for item in items]``, with exception objects in place of failed items when
        ``on_error="return"``.

    Raises
    ------
    ParameterError
        Bad ``jobs``, ``scheduler``, ``chunksize``, ``on_error``; ``func`` cannot be pickled for
        the worker processes; no Dask scheduler answers at the given address within
        ``connect_timeout`` seconds.
    """
    if not callable(func):
        raise ParameterError(f"`func` must be callable, got {type(func).__name__}")
    jobs = check_int(jobs, "jobs", low=1)
    chunksize = check_int(chunksize, "chunksize", low=1, none=True)
    if on_error not in _ON_ERROR:
        raise ParameterError(f"`on_error` must be 'raise' or 'return', got {on_error!r}")
    kind, detail = _parse_scheduler(scheduler)
    if not (isinstance(connect_timeout, (int, float)) and connect_timeout > 0):
        raise ParameterError(f"`connect_timeout` must be a number > 0, got {connect_timeout!r}")
    items = list(items)
    catch = on_error == "return"
    n = len(items)

    if kind == "processes" and (jobs == 1 or n <= 1):
        return _map_serial(func, items, catch, progress)

    n_workers = getattr(detail, "_max_workers", None) if kind == "executor" else jobs
    if chunksize is None:
        chunksize = max(1, math.ceil(n / (4 * (n_workers or jobs)))) if n else 1
    bounds = _chunk_bounds(n, chunksize)
    chunks = [items[a:b] for a, b in bounds]

    if kind == "executor":
        futures = [detail.submit(_run_chunk, func, chunk, catch) for chunk in chunks]
        try:
            return _collect((f.result() for f in futures), bounds, n, catch, progress)
        finally:
            for f in futures:
                f.cancel()
    if kind == "processes":
        _check_picklable(func, jobs)
        return _map_joblib(func, chunks, bounds, n, catch, progress,
                           backend="loky", n_jobs=min(jobs, len(bounds)),
                           inner_max_num_threads=1)
    return _map_dask(func, chunks, bounds, n, catch, progress, kind, detail, jobs,
                     float(connect_timeout))


def _check_picklable(func, jobs: int) -> None:
    import cloudpickle  # a dependency of joblib, its serializer of functions

    try:
        cloudpickle.dumps(func)
    except Exception as exc:  # noqa: BLE001 - PicklingError, TypeError...
        raise ParameterError(
            f"`func` must be picklable to run with jobs={jobs} worker processes, got {func!r} "
            f"({type(exc).__name__}: {exc})") from exc


def _map_serial(func, items, catch, progress) -> list:
    out = []
    iterable = items if progress is None else progress(items)
    with _one_blas_thread():
        for item in iterable:
            try:
                out.append(func(item))
            except Exception as exc:
                if not catch:
                    raise
                out.append(exc)
    return out


def _collect(chunk_results: Iterator[list], bounds, n, catch, progress) -> list:
    """Flatten chunk results in order, unpacking failures; drive ``progress`` per item."""

    def flat():
        for (a, b), results in zip(bounds, chunk_results, strict=True):
            for value in results:
                if isinstance(value, _Failure):
                    value = _unpack_exception(value)
                    if not catch:
                        raise value
                yield value
            if len(results) != b - a:  # pragma: no cover - only with catch=False, raised above
                raise RuntimeError("a worker returned an incomplete chunk")

    iterable: Iterable = _Sized(flat(), n)
    if progress is not None:
        iterable = progress(iterable)
    return list(iterable)


def _map_joblib(func, chunks, bounds, n, catch, progress, *, backend, n_jobs,
                **backend_options) -> list:
    """The chunks on a joblib backend, one task each, results streamed back in order (an
    error stops the rest: closing joblib's generator aborts the tasks not yet run)."""
    from joblib import Parallel, delayed, parallel_config

    # max_nbytes=None: arrays are pickled to the workers, not memory-mapped (read-only
    # np.memmap inputs would reach the work functions instead of ordinary arrays)
    with parallel_config(backend=backend, n_jobs=n_jobs, max_nbytes=None, **backend_options):
        results = Parallel(return_as="generator", batch_size=1)(
            delayed(_run_chunk)(func, chunk, catch) for chunk in chunks)
        try:
            return _collect(results, bounds, n, catch, progress)
        finally:
            with warnings.catch_warnings():
                # after the first failure the remaining tasks are cancelled on purpose
                warnings.filterwarnings("ignore", message=r".*tasks which were still being "
                                        r"processed by the workers have been cancelled")
                results.close()


def _map_dask(func, chunks, bounds, n, catch, progress, kind, detail, jobs, timeout) -> list:
    import logging

    try:
        from dask.distributed import Client, LocalCluster
    except ImportError as exc:  # pragma: no cover - dask is an optional dependency
        raise ParameterError(
            "`scheduler` 'dask' needs dask.distributed: pip install 'grainshape[dask]'"
        ) from exc

    cluster = None
    client = detail if kind == "dask-client" else None
    try:
        if kind == "dask-local":
            # dashboard_address=None would still bind Dask's HTTP server to port 8787 (and warn
            # when another cluster holds it): ask for a free port on the loopback instead.
            cluster = LocalCluster(n_workers=jobs, threads_per_worker=1, processes=True,
                                   dashboard_address=_LOCAL_HTTP, silence_logs=logging.ERROR)
            client = Client(cluster, set_as_default=False)
        elif kind == "dask-address":
            try:
                client = Client(detail, timeout=timeout, set_as_default=False)
            except (OSError, TimeoutError) as exc:
                raise ParameterError(
                    f"`scheduler`: no Dask scheduler answered at {detail!r} within "
                    f"{timeout:g} s ({type(exc).__name__}: {exc})"
                ) from exc
        return _map_joblib(func, chunks, bounds, n, catch, progress, backend="dask",
                           n_jobs=-1, client=client)
    finally:
        if kind != "dask-client" and client is not None:
            client.close()
        if cluster is not None:
            cluster.close()


# --------------------------------------------------------------------------------------------
# Seeded chunks


@dataclass(frozen=True)
class Chunk:
    """One fixed block of seeded work.

    Attributes
    ----------
    index : int
        Position of the chunk (0, 1, ...).
    start, stop : int
        The chunk covers grains ``start .. stop - 1`` of the whole run.
    seed : numpy.random.SeedSequence
        Child ``index`` of the run's root seed sequence; ``numpy.random.default_rng(chunk.seed)``
        gives the chunk's generator, the same in every process.
    """

    index: int
    start: int
    stop: int
    seed: np.random.SeedSequence

    @property
    def size(self) -> int:
        """Number of grains in the chunk."""
        return self.stop - self.start

    def rng(self) -> np.random.Generator:
        """A fresh generator for this chunk (same numbers every call)."""
        return np.random.default_rng(self.seed)


def _root_seed(seed) -> np.random.SeedSequence:
    if isinstance(seed, np.random.SeedSequence):
        return seed
    if isinstance(seed, np.random.Generator):
        # Consume entropy from the caller's generator: deterministic given its state.
        return np.random.SeedSequence(seed.integers(0, 2**63, size=4).tolist())
    if seed is None:
        return np.random.SeedSequence()
    if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or seed < 0:
        raise ParameterError(
            "`seed` must be a non-negative integer, a numpy SeedSequence or Generator, or None, "
            f"got {seed!r}"
        )
    return np.random.SeedSequence(int(seed))


def plan_chunks(n: int, *, seed, chunk_size: int = DEFAULT_CHUNK_SIZE) -> list[Chunk]:
    """Cut ``n`` grains into fixed chunks, each with an independent child seed.

    Parameters
    ----------
    n : int
        Number of grains (>= 0).
    seed : int, numpy.random.SeedSequence, numpy.random.Generator or None
        Root of the seeds. An int or SeedSequence gives the same chunks every time; a Generator
        is consumed (4 draws) to make the root; None draws fresh entropy.
    chunk_size : int, optional
        Grains per chunk (the last one may be shorter). It is part of the reproducibility
        contract: the same ``(seed, chunk_size)`` gives the same grains whatever the number of
        workers.

    Returns
    -------
    list of Chunk
        ``ceil(n / chunk_size)`` chunks covering ``0 .. n - 1`` in order; chunk ``i`` has seed
        ``SeedSequence(seed).spawn(n_chunks)[i]``.
    """
    n = check_int(n, "n", low=0)
    chunk_size = check_int(chunk_size, "chunk_size", low=1)
    root = _root_seed(seed)
    bounds = _chunk_bounds(int(n), int(chunk_size))
    children = root.spawn(len(bounds))
    return [Chunk(i, a, b, s) for i, ((a, b), s) in enumerate(zip(bounds, children,
                                                                   strict=True))]
