"""Scale out: many independent jobs (basin tiles, parameter points) on any executor, resumable.

* :func:`run_basin` — :func:`herdkit.basin` cut into tiles: identical labels, on
  ``serial`` / ``processes`` / ``dask`` executors, into a chunked store that a rerun
  resumes.
* :func:`parameter_sweep` — equilibria, stability, conditions and optionally basin
  fractions and Lyapunov ellipses over a grid of (k, ω, R, k1, κ) → :class:`SweepResult`.
* :func:`run_flocks` — Monte Carlo: many seeded random flocks simulated by the engine.
* :func:`make_executor` — where chunks run; :class:`ChunkStore` — the store;
  :func:`run_chunks` — the driver (retries, progress) for any :class:`ChunkJob`.

Guarantees: a chunk's result is the same function of the same inputs whichever
executor runs it, so results are identical (bit for bit) across executors and across
interrupted-and-resumed runs; a chunk is in the store only once complete (temporary
file + rename); a failed chunk is retried ``retries`` times, each failure reported,
and never silently dropped; a store made for other parameters is never touched.

Examples
--------
>>> import herdkit as hk
>>> from herdkit.sweep import run_basin
>>> p = hk.HerdingParams(k=1, omega=1, R=2, k1=0.0)
>>> a = run_basin(p, "circle", grid=12, tile=5, t_final=60)
>>> b = hk.basin(p, "circle", grid=12, t_final=60)
>>> bool((a.labels == b.labels).all()), a.info["run"]["n_chunks"]
(True, 9)

On the command line::

    herdkit sweep --omega 1:5:9 --R 1.5,2,3 --basin-grid 64 --out runs/w --plot runs/w.png
    herdkit sweep ... --out runs/w --resume                # after Ctrl-C: only the missing chunks
    herdkit sweep ... --dask local --processes 4           # a LocalCluster on 127.0.0.1
    herdkit sweep ... --scheduler tcp://10.0.0.5:8786      # a running Dask cluster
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
from ._flocks import FlockEnsemble, random_flock, run_flocks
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
    "run_flocks",
    "FlockEnsemble",
    "random_flock",
]
