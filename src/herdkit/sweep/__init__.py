"""Scale out: many independent jobs (basin tiles, parameter points) on any executor, resumable.

* :func:`run_basin` — :func:`herdkit.basin` cut into tiles: identical labels, on
  ``serial`` / ``processes`` / ``dask`` executors, into a chunked store that a rerun
  resumes.
* :func:`parameter_sweep` — equilibria, stability, conditions and optionally basin
  fractions and Lyapunov ellipses over a grid of (k, ω, R, k1, κ) → :class:`SweepResult`.
* :func:`make_executor` — where chunks run; :class:`ChunkStore` — the store;
  :func:`run_chunks` — the driver (retries, progress) for any :class:`ChunkJob`.
"""

from ._basin import DEFAULT_TILE, basin_job, run_basin
from ._executors import (
    DASK_MISSING,
    EXECUTORS,
    DaskExecutor,
    Executor,
    ProcessExecutor,
    SerialExecutor,
    make_executor,
)
from ._run import ChunkJob, RunReport, SweepError, run_chunks
from ._store import ChunkStore
from ._params import AXES, SweepResult, parameter_sweep, parse_grid, sweep_job

__all__ = [
    "run_basin",
    "basin_job",
    "DEFAULT_TILE",
    "make_executor",
    "Executor",
    "SerialExecutor",
    "ProcessExecutor",
    "DaskExecutor",
    "EXECUTORS",
    "DASK_MISSING",
    "ChunkJob",
    "RunReport",
    "SweepError",
    "run_chunks",
    "ChunkStore",
    "parameter_sweep",
    "SweepResult",
    "parse_grid",
    "sweep_job",
    "AXES",
]
