"""Where chunks run: in-process, on local processes, or on a Dask cluster.

Every executor runs ``task(context, item, threads)`` for each chunk ``item`` with the
same shared ``context`` (prepared once by the client: a leader table, the grid, the
targets) and hands back the returned arrays. The task is the same function whichever
executor runs it, so results do not depend on the executor. ``threads`` is how many
Numba threads one task may use, chosen so that tasks side by side do not oversubscribe
the cores.
"""

from __future__ import annotations

import concurrent.futures as cf
import math
import os
import signal
import threading
from typing import Any, Callable, Iterable

__all__ = [
    "Executor",
    "SerialExecutor",
    "ProcessExecutor",
    "DaskExecutor",
    "make_executor",
    "EXECUTORS",
    "DASK_MISSING",
    "DEFAULT_CONNECT_TIMEOUT",
]

EXECUTORS = ("serial", "processes", "dask")
DASK_MISSING = 'Dask is not installed; install the extra with `pip install "herdkit[dask]"` to use a Dask cluster.'
DEFAULT_CONNECT_TIMEOUT = 5.0
"""Seconds to wait for a Dask scheduler before giving up."""

# Numba's default threading layer (workqueue) must not be entered from two threads at
# once; tasks sharing a process (Dask threads) take turns, each using all its threads.
_ENGINE_LOCK = threading.Lock()


def _cores() -> int:
    try:
        import numba

        return int(numba.config.NUMBA_NUM_THREADS)
    except Exception:  # pragma: no cover - numba is a dependency
        return os.cpu_count() or 1


def call_task(task: Callable, context: Any, item: Any, threads: int | None) -> Any:
    """Run one chunk (in whatever process or thread the executor chose)."""
    with _ENGINE_LOCK:
        return task(context, item, threads)


class Executor:
    """Submit chunks and collect them as they finish (see :func:`make_executor`).

    Subclasses implement :meth:`start`, :meth:`submit`, :meth:`wait_some` and :meth:`close`.
    """

    name = "executor"
    workers = 1

    def start(self, task: Callable, context: Any) -> None:
        raise NotImplementedError

    def submit(self, item: Any) -> Any:
        raise NotImplementedError

    def wait_some(self, handles: Iterable[Any]) -> list[Any]:
        """Block until at least one handle is done; return the done ones."""
        raise NotImplementedError

    def result(self, handle: Any) -> Any:
        """The chunk's arrays, or raise the task's exception."""
        return handle.result()

    def stop(self) -> None:
        """Forget the current job (cancel what is pending); the executor stays usable."""

    def close(self) -> None:
        """Release processes or the cluster."""

    def describe(self) -> str:
        return f"{self.name} ({self.workers} worker{'s' if self.workers != 1 else ''})"

    def __enter__(self) -> "Executor":
        return self

    def __exit__(self, *exc) -> None:
        self.close()


class _Deferred:
    """A serial 'future': computed when the driver waits for it."""

    def __init__(self, fn: Callable[[], Any]):
        self.fn = fn
        self.done = False
        self.value: Any = None
        self.error: BaseException | None = None

    def run(self) -> None:
        try:
            self.value = self.fn()
        except Exception as exc:  # a task failure, reported to the driver
            self.error = exc
        self.done = True

    def result(self) -> Any:
        if self.error is not None:
            raise self.error
        return self.value


class SerialExecutor(Executor):
    """In this process, one chunk after another, each on all cores (``threads``)."""

    name = "serial"

    def __init__(self, threads: int | None = None):
        self.threads = threads
        self.workers = 1

    def start(self, task, context):
        self._task, self._context = task, context

    def submit(self, item):
        return _Deferred(lambda: call_task(self._task, self._context, item, self.threads))

    def wait_some(self, handles):
        for h in handles:
            if h.done:
                return [h]
        first = next(iter(handles))
        first.run()
        return [first]


# ----------------------------------------------------------------------- processes

_POOL_CONTEXT: dict[str, Any] = {}


def _pool_init(task, context) -> None:
    signal.signal(signal.SIGINT, signal.SIG_IGN)  # the client handles Ctrl-C and keeps the store consistent
    _POOL_CONTEXT["task"] = task
    _POOL_CONTEXT["context"] = context


def _pool_call(item, threads):
    return call_task(_POOL_CONTEXT["task"], _POOL_CONTEXT["context"], item, threads)


class ProcessExecutor(Executor):
    """Local worker processes (``concurrent.futures.ProcessPoolExecutor``, spawned).

    The context is sent once to each process (pool initializer), not with every chunk.
    """

    name = "processes"

    def __init__(self, workers: int | None = None, threads: int | None = None):
        cores = _cores()
        self.workers = int(workers) if workers else cores
        if self.workers < 1:
            raise ValueError(f"`workers` must be at least 1, got {workers}.")
        self.threads = threads if threads else max(1, cores // self.workers)
        self._pool: cf.ProcessPoolExecutor | None = None

    def start(self, task, context):
        import multiprocessing as mp

        self.stop()
        self._job = (task, context)
        self._pool = cf.ProcessPoolExecutor(self.workers, mp_context=mp.get_context("spawn"), initializer=_pool_init,
                                            initargs=(task, context))

    def submit(self, item):
        try:
            return self._pool.submit(_pool_call, item, self.threads)
        except cf.process.BrokenProcessPool:
            # a worker died (killed, out of memory): its chunks failed and are being
            # retried; give them a fresh pool
            self.start(*self._job)
            return self._pool.submit(_pool_call, item, self.threads)

    def wait_some(self, handles):
        done, _ = cf.wait(list(handles), return_when=cf.FIRST_COMPLETED)
        return list(done)

    def stop(self):
        pool, self._pool = self._pool, None
        if pool is None:
            return
        procs = list(getattr(pool, "_processes", {}).values())
        pool.shutdown(wait=False, cancel_futures=True)
        for p in procs:  # a running chunk is lost anyway; do not wait for it
            if p.is_alive():
                p.terminate()
        for p in procs:
            p.join(timeout=5)

    def close(self):
        self.stop()


# ----------------------------------------------------------------------- dask


def _import_distributed():
    try:
        import distributed
    except ImportError:
        raise ValueError(DASK_MISSING) from None
    return distributed


class DaskExecutor(Executor):
    """A Dask cluster: a new ``LocalCluster`` on loopback, or a running scheduler's address.

    The context is scattered to every worker once; chunks are plain tasks
    (``pure=False``: a retried chunk really runs again). Results come back to the
    client, which writes the store, so workers need no shared file system.
    """

    name = "dask"

    def __init__(
        self,
        scheduler: str | None = None,
        *,
        workers: int | None = None,
        threads: int | None = None,
        processes: bool = True,
        connect_timeout: float = DEFAULT_CONNECT_TIMEOUT,
    ):
        distributed = _import_distributed()
        self._cluster = None
        self.client = None
        self._ctx = None
        self._task = None
        self.scheduler = scheduler
        if scheduler is None:
            cores = _cores()
            n = int(workers) if workers else cores
            if n < 1:
                raise ValueError(f"`workers` must be at least 1, got {workers}.")
            self.workers = n
            self.threads = threads if threads else max(1, cores // n)
            import logging

            logging.getLogger("distributed").setLevel(logging.WARNING)
            import dask

            # Dask's statistical profiler samples worker stacks every 10 ms: measurable
            # CPU next to compiled chunks that run for seconds, and no use here
            with dask.config.set({"distributed.worker.profile.enabled": False}):
                self._cluster = distributed.LocalCluster(
                    n_workers=n, threads_per_worker=1, processes=processes, host="127.0.0.1",
                    protocol="tcp", dashboard_address="127.0.0.1:0", silence_logs=logging.WARNING,
                )
            address = self._cluster.scheduler_address
        else:
            if not isinstance(scheduler, str) or "://" not in scheduler:
                raise ValueError(f"`scheduler` must be an address like tcp://HOST:PORT, got {scheduler!r}.")
            address = scheduler
            self.threads = threads
        try:
            self.client = distributed.Client(address, timeout=f"{connect_timeout}s", set_as_default=False)
        except (OSError, TimeoutError) as exc:
            self.close()
            raise ValueError(
                f"cannot reach the Dask scheduler at {address} within {connect_timeout:g} s ({type(exc).__name__}); "
                f"check the address, or start one with `dask scheduler`."
            ) from None
        if scheduler is not None:
            self.workers = max(1, len(self.client.scheduler_info().get("workers", {})))

    @property
    def dashboard_link(self) -> str | None:
        """Dask's own progress pages (needs bokeh on the scheduler), or None."""
        try:
            import bokeh  # noqa: F401
        except ImportError:
            return None
        try:
            return self.client.dashboard_link
        except Exception:  # pragma: no cover - no dashboard on this scheduler
            return None

    def describe(self) -> str:
        where = "LocalCluster on loopback" if self._cluster is not None else self.scheduler
        return f"dask ({where}, {self.workers} worker{'s' if self.workers != 1 else ''})"

    def start(self, task, context):
        self.stop()
        self._task = task
        self._ctx = self.client.scatter(context, broadcast=True, hash=False)

    def submit(self, item):
        return self.client.submit(call_task, self._task, self._ctx, item, self.threads, pure=False)

    def wait_some(self, handles):
        distributed = _import_distributed()
        with self.client.as_current():
            done, _ = distributed.wait(list(handles), return_when="FIRST_COMPLETED")
        return list(done)

    def stop(self):
        if self._ctx is not None:
            try:
                self.client.cancel([self._ctx])
            except Exception:  # pragma: no cover - best effort on the way out
                pass
            self._ctx = None

    def close(self):
        self.stop()
        client = getattr(self, "client", None)
        if client is not None:
            client.close()
            self.client = None
        if self._cluster is not None:
            self._cluster.close()
            self._cluster = None


def make_executor(
    kind: str | Executor | None = "serial",
    *,
    workers: int | None = None,
    scheduler: str | None = None,
    threads: int | None = None,
    connect_timeout: float = DEFAULT_CONNECT_TIMEOUT,
) -> Executor:
    """An executor by name.

    Parameters
    ----------
    kind : {"serial", "processes", "dask"} or Executor
        ``serial``: this process, all cores per chunk. ``processes``: ``workers`` local
        processes. ``dask``: a new LocalCluster of ``workers`` processes on 127.0.0.1,
        or, with ``scheduler``, the running cluster at that address.
    workers : int, optional
        Processes (default: one per core).
    scheduler : str, optional
        ``tcp://HOST:PORT`` of a running Dask scheduler (implies ``kind="dask"``).
    threads : int, optional
        Numba threads per chunk (default: all cores for serial, cores / workers for
        local processes and LocalCluster workers, the worker's own setting on a cluster).
    connect_timeout : float
        Seconds to wait for the scheduler; then a ValueError saying it is unreachable.
    """
    if isinstance(kind, Executor):
        return kind
    if scheduler is not None:
        if kind not in (None, "serial", "dask"):
            raise ValueError(f"a scheduler address needs the dask executor, not {kind!r}.")
        kind = "dask"
    kind = kind or "serial"
    if kind not in EXECUTORS:
        raise ValueError(f"`executor` must be one of {', '.join(EXECUTORS)}, got {kind!r}.")
    for name, val in (("workers", workers), ("threads", threads)):
        if val is not None and (isinstance(val, bool) or not isinstance(val, int) or val < 1):
            raise ValueError(f"`{name}` must be a positive integer, got {val!r}.")
    if kind == "serial":
        return SerialExecutor(threads)
    if kind == "processes":
        return ProcessExecutor(workers, threads)
    if not (isinstance(connect_timeout, (int, float)) and math.isfinite(connect_timeout) and connect_timeout > 0):
        raise ValueError(f"`connect_timeout` must be a positive number of seconds, got {connect_timeout!r}.")
    return DaskExecutor(scheduler, workers=workers, threads=threads, connect_timeout=float(connect_timeout))
