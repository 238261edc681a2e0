"""Where chunks run: any :class:`concurrent.futures.Executor`, with one thread per worker.

**Executors.** Everything goes through :class:`concurrent.futures.Executor`: ``workers=1``
runs in-process, ``workers=N`` a :class:`~concurrent.futures.ProcessPoolExecutor` (spawned
processes), ``dask=True`` an embedded ``distributed.LocalCluster`` on loopback, and
``scheduler="tcp://host:port"`` an existing Dask cluster via ``Client.get_executor()``.
Workers return a chunk as Arrow IPC bytes; only the parent writes the store, so it needs no
shared filesystem and has a single writer. Worker BLAS/OpenMP/numba/torch threads are pinned
to 1: each chunk is serial and parallelism comes from running chunks side by side
(oversubscription made torch 40x slower in ecosystem.md's benchmarks).
"""

from __future__ import annotations

import importlib
import multiprocessing
import os
import signal
import sys
from collections.abc import Iterator
from concurrent.futures import Executor, Future, ProcessPoolExecutor
from contextlib import contextmanager
from dataclasses import dataclass

_THREAD_VARS = (
    "OMP_NUM_THREADS",
    "OPENBLAS_NUM_THREADS",
    "MKL_NUM_THREADS",
    "VECLIB_MAXIMUM_THREADS",
    "NUMEXPR_NUM_THREADS",
    "NUMBA_NUM_THREADS",
)


_PINNED = False


def pin_threads() -> None:
    """One thread per worker for BLAS, OpenMP, numba and torch (once per process).

    The environment variables reach libraries loaded after this call (spawned pool workers,
    Dask worker processes inherit them); threadpoolctl and torch are limited directly when
    present, for workers of a remote cluster whose environment we do not control.
    """
    global _PINNED
    if _PINNED and "torch" not in sys.modules:
        return
    _PINNED = True
    for var in _THREAD_VARS:
        os.environ.setdefault(var, "1")
    try:
        from threadpoolctl import threadpool_limits

        threadpool_limits(1)
    except ImportError:
        pass
    if "torch" in sys.modules:
        sys.modules["torch"].set_num_threads(1)


def _pool_worker_init(preload: tuple[str, ...] = ()) -> None:
    """Pool workers leave Ctrl-C to the parent, which stops the sweep and reports once; they
    import the ``preload`` modules before their first task."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    pin_threads()
    for name in preload:
        importlib.import_module(name)


def _nothing() -> None:
    """The task that starts a pool worker."""


class InlineExecutor(Executor):
    """Runs each task in the calling process at submission (``--workers 1``)."""

    def submit(self, fn, /, *args, **kwargs) -> Future:
        f: Future = Future()
        try:
            f.set_result(fn(*args, **kwargs))
        except Exception as e:  # delivered through the future, as a pool would
            f.set_exception(e)
        return f


class BackendError(RuntimeError):
    """An execution backend that cannot start (e.g. Dask not installed)."""


def _distributed():
    try:
        import distributed
    except ImportError:
        raise BackendError(
            "Dask execution needs the 'dask' extra: pip install 'hasim[dask]'"
        ) from None
    return distributed


@dataclass
class Backend:
    """An executor and how many chunks it can run at once."""

    executor: Executor
    slots: int
    name: str


@contextmanager
def open_executor(
    workers: int | None = None,
    *,
    dask: bool = False,
    scheduler: str | None = None,
    preload: tuple[str, ...] = (),
) -> Iterator[Backend]:
    """The executor for ``--workers N`` / ``--dask`` / ``--scheduler ADDRESS``.

    A process pool starts its workers at once, each importing the ``preload`` modules (the
    engine's, ~1.5 s of numba set-up), so they boot while the caller prepares its tasks."""
    if workers is None:
        workers = os.cpu_count() or 1
    if workers < 1:
        raise ValueError(f"--workers must be >= 1; got {workers}")
    for var in _THREAD_VARS:  # inherited by every worker process started below
        os.environ.setdefault(var, "1")
    if scheduler:
        d = _distributed()
        try:
            client = d.Client(scheduler, timeout="20s")
        except OSError as e:
            raise BackendError(f"cannot reach the Dask scheduler at {scheduler}: {e}") from None
        try:
            slots = max(1, sum(client.nthreads().values()))
            yield Backend(client.get_executor(), slots, f"dask {scheduler} ({slots} threads)")
        finally:
            client.close()
    elif dask:
        d = _distributed()
        cluster = d.LocalCluster(
            n_workers=workers,
            threads_per_worker=1,
            processes=True,
            host="127.0.0.1",
            dashboard_address=None,
        )
        client = d.Client(cluster)
        try:
            yield Backend(client.get_executor(), workers, f"dask LocalCluster ({workers})")
        finally:
            client.close()
            cluster.close()
    elif workers == 1:
        yield Backend(InlineExecutor(), 1, "in-process")
    else:
        # spawn: no inherited locks or threads (progress bar, numba) from the parent
        ex = ProcessPoolExecutor(
            workers,
            mp_context=multiprocessing.get_context("spawn"),
            initializer=_pool_worker_init,
            initargs=(tuple(preload),),
        )
        try:
            for _ in range(workers):  # (a pool spawns a worker per task submitted to it)
                ex.submit(_nothing)
            yield Backend(ex, workers, f"process pool ({workers})")
        finally:
            ex.shutdown(wait=True, cancel_futures=True)
