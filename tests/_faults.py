"""Fault injection for the sweep tests, entirely on the test side (nothing in ``src/`` knows of it).

``inject(kind, ...)`` replaces a chunk task in its module (``herdkit.sweep._basin._basin_tile``,
``herdkit.sweep._params._sweep_chunk``, ``herdkit.sweep._flocks._flock_chunk``) by a
:class:`FaultyTask` for the duration of a ``with`` block. The job builders look the task up
in their module when they build a job (``task=_basin_tile``), so the job carries the wrapper.

The processes executor starts its workers with ``spawn`` (and Dask's LocalCluster spawns its
worker processes too), so a worker does not inherit the patched module: it imports
``herdkit.sweep._basin`` afresh. A ``functools.wraps`` wrapper would be pickled by the
original's qualified name and come out in the worker as the original, unwrapped task. A
FaultyTask is instead pickled as ``_faults._restore(module, name, plan)``: the worker imports
this module (``tests/`` is on ``sys.path``, see conftest.py, and a spawned process gets its
parent's ``sys.path``), resolves the real task by name in its own, unpatched import of the
module, and wraps it again with the same plan. Marker files in ``marker_dir`` remember
"already failed once" across processes and retries.

``interrupt_after(k)`` makes the client raise KeyboardInterrupt right after the k-th chunk of
the run was written to the store (by wrapping ``ChunkStore.write``), as if Ctrl-C came then.
"""

from __future__ import annotations

import functools
import importlib
import os
from contextlib import contextmanager

from herdkit.sweep._store import ChunkStore

TASKS = {
    "basin": ("herdkit.sweep._basin", "_basin_tile"),
    "sweep": ("herdkit.sweep._params", "_sweep_chunk"),
    "flocks": ("herdkit.sweep._flocks", "_flock_chunk"),
}
EXIT_STATUS = 17


class FaultyTask:
    """``task(context, item, threads)`` that misbehaves for chosen chunk indices, then runs the real task.

    ``fail_always``: raise on every attempt. ``exit_once``: kill the process running it
    (``os._exit``, as if killed) the first time. ``fail_once``: raise the first time.
    """

    def __init__(self, module: str, name: str, original, *, fail_once=(), fail_always=(), exit_once=(),
                 marker_dir=None):
        if (fail_once or exit_once) and marker_dir is None:
            raise ValueError("fail_once and exit_once need a marker_dir")
        self.module, self.name, self.original = module, name, original
        self.plan = dict(fail_once=tuple(fail_once), fail_always=tuple(fail_always), exit_once=tuple(exit_once),
                         marker_dir=None if marker_dir is None else str(marker_dir))

    def _first_time(self, what: str, index: int) -> bool:
        marker = os.path.join(self.plan["marker_dir"], f"{what}-{index}")
        if os.path.exists(marker):
            return False
        open(marker, "w").close()
        return True

    def __call__(self, context, item, threads):
        index = item["index"]
        if index in self.plan["fail_always"]:
            raise RuntimeError(f"injected permanent failure of chunk {index}")
        if index in self.plan["exit_once"] and self._first_time("exited", index):
            os._exit(EXIT_STATUS)  # the worker process dies mid-chunk
        if index in self.plan["fail_once"] and self._first_time("failed", index):
            raise RuntimeError(f"injected failure of chunk {index}")
        return self.original(context, item, threads)

    def __reduce__(self):
        # by name, not by the function object: in this process the module attribute is the wrapper
        return _restore, (self.module, self.name, self.plan)

    def __repr__(self):
        return f"FaultyTask({self.module}.{self.name}, {self.plan})"


def _restore(module: str, name: str, plan: dict) -> FaultyTask:
    task = getattr(importlib.import_module(module), name)
    if isinstance(task, FaultyTask):  # unpickled where the module is patched (this process, Dask threads)
        task = task.original
    return FaultyTask(module, name, task, **plan)


@contextmanager
def inject(kind: str, **plan):
    """Within the block, chunk tasks of ``kind`` (``basin``, ``sweep``, ``flocks``) follow ``plan``."""
    module_name, name = TASKS[kind]
    module = importlib.import_module(module_name)
    original = getattr(module, name)
    assert not isinstance(original, FaultyTask), "faults already injected"
    wrapper = FaultyTask(module_name, name, original, **plan)
    setattr(module, name, wrapper)
    try:
        yield wrapper
    finally:
        setattr(module, name, original)


@contextmanager
def interrupt_after(k: int):
    """Within the block, the client raises KeyboardInterrupt once k chunks have been written to the store."""
    original = ChunkStore.write
    written: list[int] = []

    @functools.wraps(original)
    def write(self, index, arrays):
        path = original(self, index, arrays)
        written.append(index)
        if len(written) >= k:
            raise KeyboardInterrupt  # the chunk is saved; the client dies before it records more
        return path

    ChunkStore.write = write
    try:
        yield written
    finally:
        ChunkStore.write = original
