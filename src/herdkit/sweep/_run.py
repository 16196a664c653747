"""The driver: run a job's chunks on an executor, retry failures, keep the store, show progress."""

from __future__ import annotations

import os
import time
from dataclasses import dataclass, field
from typing import Any, Callable

import numpy as np

from .._progress import Progress, check_progress, reporter
from .._validate import integer
from ._executors import Executor, make_executor
from ._store import ChunkError, ChunkStore

__all__ = ["ChunkJob", "RunReport", "SweepError", "run_chunks"]


class SweepError(RuntimeError):
    """Chunks failed on every attempt; the finished ones are in the store."""


@dataclass
class ChunkJob:
    """A list of independent chunks and how to compute one.

    Attributes
    ----------
    kind : str
        ``"basin"`` or ``"sweep"``; a store holds one kind.
    spec : dict
        Everything the results depend on (JSON); hashed into the store's manifest.
    layout : dict
        How the job is cut into chunks (JSON); part of the hash too.
    items : list
        One picklable descriptor per chunk, in chunk-index order.
    task : callable
        ``task(context, item, threads) -> dict of arrays``, a module-level function.
    context : object
        Shared by all chunks, sent once to each worker.
    weights : list of int
        Progress units per chunk (trajectories, parameter points).
    unit : str
        Name of a progress unit.
    expected : callable, optional
        ``expected(item) -> {name: (dtype, shape)}``: the arrays chunk ``item`` holds
        (``dtype`` as :func:`numpy.issubdtype` takes it); a stored chunk that differs is
        recomputed, not reused.
    """

    kind: str
    spec: dict
    layout: dict
    items: list
    task: Callable[[Any, Any, int | None], dict]
    context: Any
    weights: list = field(default_factory=list)
    unit: str = "chunk"
    expected: Callable[[Any], dict] | None = None


@dataclass
class RunReport:
    """What a run did: chunks computed now, reused from the store, retried, found unusable."""

    n_chunks: int
    computed: list = field(default_factory=list)
    reused: list = field(default_factory=list)
    retried: list = field(default_factory=list)
    """(chunk index, attempt, error) for every failed attempt that was retried."""
    recomputed: list = field(default_factory=list)
    """(chunk index, reason) for every stored chunk that failed verification (and was computed again)."""
    executor: str = "serial"
    seconds: float = 0.0
    store: str | None = None

    def to_dict(self) -> dict:
        return {
            "n_chunks": self.n_chunks,
            "computed": len(self.computed),
            "reused": len(self.reused),
            "retried": [{"chunk": i, "attempt": a, "error": e} for i, a, e in self.retried],
            "recomputed": [{"chunk": i, "reason": r} for i, r in self.recomputed],
            "executor": self.executor,
            "seconds": self.seconds,
            "store": self.store,
        }


def run_chunks(
    job: ChunkJob,
    *,
    store: str | os.PathLike | None = None,
    resume: bool = False,
    executor: Executor | str | None = None,
    retries: int = 2,
    progress: Progress = None,
    desc: str = "herdkit",
) -> tuple[list[dict], RunReport]:
    """Compute every chunk of ``job`` (reusing those already in ``store``); return them in order.

    A failed chunk is resubmitted up to ``retries`` times (each attempt is recorded in
    the report); if it still fails, the other chunks are finished and saved and a
    :class:`SweepError` names the failures, so a rerun with ``resume`` only redoes them.

    A stored chunk is reused only if :meth:`ChunkStore.read` verifies it (checksums, store,
    index, and ``job.expected``); any other is named with the reason on stderr and in
    ``report.recomputed``, then computed again and overwritten.
    """
    retries = integer("retries", retries, minimum=0)
    check_progress(progress)
    t0 = time.perf_counter()
    n = len(job.items)
    weights = list(job.weights) if job.weights else [1] * n
    st = None
    if store is not None:
        st = ChunkStore.open(store, kind=job.kind, spec=job.spec, layout=job.layout, n_chunks=n, resume=resume,
                             argument="store")
    results: list[dict | None] = [None] * n
    report = RunReport(n_chunks=n, store=str(store) if store is not None else None)
    if st is not None:
        for i in sorted(st.finished()):
            try:
                results[i] = st.read(i, job.expected(job.items[i]) if job.expected else None)
            except ChunkError as exc:  # every way a chunk file can be bad ends here, with its reason
                report.recomputed.append((i, str(exc)))
            else:
                report.reused.append(i)
    todo = [i for i in range(n) if results[i] is None]
    own_executor = not isinstance(executor, Executor)
    ex = make_executor(executor) if own_executor else executor
    report.executor = ex.describe()
    failed: dict[int, str] = {}
    link = getattr(ex, "dashboard_link", None)
    try:
        with reporter(progress, total=sum(weights), initial=sum(weights[i] for i in report.reused), unit=job.unit,
                      desc=desc) as bar:
            for i, reason in report.recomputed:
                bar.notice(f"{desc}: stored chunk {i} ({st.chunk_path(i).name}) cannot be reused, {reason}; "
                           f"recomputing it.")
            if todo and link:
                bar.write(f"{desc}: Dask dashboard (task progress) at {link}")
            if todo:
                ex.start(job.task, job.context)
                pending = {ex.submit(job.items[i]): (i, 1) for i in todo}
                while pending:
                    for h in ex.wait_some(pending):
                        i, attempt = pending.pop(h)
                        try:
                            arrays = ex.result(h)
                        except Exception as exc:  # the task's own error, or a lost worker
                            msg = f"{type(exc).__name__}: {exc}"
                            if attempt <= retries:
                                report.retried.append((i, attempt, msg))
                                bar.notice(f"{desc}: chunk {i} failed ({msg}); retrying (attempt {attempt + 1} of "
                                           f"{retries + 1}).")
                                pending[ex.submit(job.items[i])] = (i, attempt + 1)
                            else:
                                failed[i] = msg
                            continue
                        arrays = {k: np.asarray(v) for k, v in arrays.items()}
                        if st is not None:
                            st.write(i, arrays)
                        results[i] = arrays
                        report.computed.append(i)
                        bar.update(weights[i])
    finally:
        if own_executor:
            ex.close()
        else:
            ex.stop()
    report.seconds = time.perf_counter() - t0
    if failed:
        first = min(failed)
        where = f" (the {n - len(failed)} others are saved in {str(store)!r}; rerun with resume to redo only these)" if st else ""
        raise SweepError(
            f"{len(failed)} chunk(s) failed after {retries + 1} attempts each, e.g. chunk {first}: {failed[first]}{where}."
        )
    return results, report  # type: ignore[return-value]

