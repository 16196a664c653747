"""Basin maps cut into tiles: the same labels as :func:`herdkit.basin`, on any executor, resumable.

The N×N grid of cell centres is computed once for the whole map (``cell_centres``)
and cut into T×T tiles; a tile labels its slice of those very points, so every cell
has exactly the coordinates it has in the one-shot map. Everything a label depends on
besides its own point — the leader table, the targets, the followers' escape radius
(10·max(R, κ, max over the *whole* grid of r)) — is computed once by the client with
:func:`herdkit.roa.basin.basin_setup`, the same function :func:`herdkit.basin` uses, and
shared, so each trajectory is the same computation as in :func:`herdkit.basin`.
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from typing import Any, Callable

import numpy as np

from ..model import Model
from ..params import HerdingParams
from ..roa.basin import DEFAULT_ATOL, DEFAULT_RTOL, DEFAULT_T_FINAL
from ._run import ChunkJob, run_chunks

__all__ = ["run_basin", "basin_job", "DEFAULT_TILE"]

DEFAULT_TILE = 128
"""Cells per tile side: 16 384 trajectories per chunk."""

_ARRAYS = ("labels", "times", "status", "n_steps", "n_rhs")
_DTYPES = {"labels": np.int32, "times": np.float64, "status": np.int8, "n_steps": np.int64, "n_rhs": np.int64}
"""The dtypes of those LabelResult fields (documented in herdkit.engine.labels.LabelResult)."""


@dataclass
class _BasinContext:
    params: HerdingParams | Model
    case: str
    x: np.ndarray
    y: np.ndarray
    common: dict
    table: Any = None
    guesses: Any = None
    escape_radius: float | None = None


def _label(ctx: _BasinContext, pts: np.ndarray, threads: int | None):
    from ..roa.basin import label_points

    setup = {"guesses": ctx.guesses, "table": ctx.table, "escape_radius": ctx.escape_radius}
    return label_points(ctx.params, ctx.case, setup, pts, dict(ctx.common, workers=threads))


def _basin_tile(ctx: _BasinContext, item: dict, threads: int | None) -> dict:
    i0, i1, j0, j1 = item["rows"][0], item["rows"][1], item["cols"][0], item["cols"][1]
    X, Y = np.meshgrid(ctx.x[j0:j1], ctx.y[i0:i1])
    pts = np.stack([X.ravel(), Y.ravel()], axis=-1)
    res = _label(ctx, pts, threads)
    shape = (i1 - i0, j1 - j0)
    return {name: getattr(res, name).reshape(shape) for name in _ARRAYS}


def _tile_arrays(item: dict) -> dict:
    """What a stored tile must hold: each field as a rows × cols array of its dtype."""
    shape = (item["rows"][1] - item["rows"][0], item["cols"][1] - item["cols"][0])
    return {name: (_DTYPES[name], shape) for name in _ARRAYS}


def _check_tile(tile: Any) -> int:
    if isinstance(tile, bool) or not isinstance(tile, (int, np.integer)) or tile < 1:
        raise ValueError(f"`tile` must be a positive integer (cells per tile side), got {tile!r}.")
    return int(tile)


def basin_job(
    params: HerdingParams,
    case: str = "follower",
    *,
    kappa: float | None = None,
    psi0: float = 0.0,
    grid: int = 201,
    extent: tuple[float, float, float, float] | None = None,
    t_final: float = DEFAULT_T_FINAL,
    rtol: float = DEFAULT_RTOL,
    atol: float = DEFAULT_ATOL,
    settle_tol: float | None = None,
    collision_distance: float | None = None,
    tile: int = DEFAULT_TILE,
) -> tuple[ChunkJob, dict]:
    """Validate like :func:`herdkit.basin`, prepare the shared context and cut the grid into tiles.

    Returns the job and what :func:`run_basin` needs to assemble a BasinResult.
    """
    from ..params import check_collision_distance
    from ..roa.basin import basin_setup, cell_centres, check_basin_arguments

    n, ext, t_final, rtol, atol, kappa, psi0, tol = check_basin_arguments(
        params, case, kappa=kappa, psi0=psi0, grid=grid, extent=extent, t_final=t_final,
        rtol=rtol, atol=atol, settle_tol=settle_tol, collision_distance=collision_distance,
    )
    delta = check_collision_distance(params, collision_distance)
    tile = _check_tile(tile)

    x, y = cell_centres(ext, n)
    common = dict(t_final=t_final, rtol=rtol, atol=atol, settle_tol=tol, collision_distance=delta)
    ctx = _BasinContext(params, case, x, y, common)
    setup = basin_setup(params, case, kappa=kappa, psi0=psi0, x=x, y=y, common=common)
    ctx.table, ctx.guesses, ctx.escape_radius = setup["table"], setup["guesses"], setup["escape_radius"]
    info: dict[str, Any] = {"settle_tol": tol, "collision_distance": delta, **setup["info"]}
    if setup["basin_note"]:
        info["basin_note"] = setup["basin_note"]
    basin_label, eq_dicts = setup["basin_label"], setup["equilibria"]

    items = []
    for a in range(0, n, tile):
        for b in range(0, n, tile):
            items.append({"index": len(items), "rows": [a, min(n, a + tile)], "cols": [b, min(n, b + tile)]})
    spec = {"params": params.to_dict(), "case": case, "kappa": kappa, "psi0": psi0, "grid": n, "extent": list(ext),
            "t_final": t_final, "rtol": float(rtol), "atol": float(atol), "settle_tol": tol,
            "collision_distance": delta}
    layout = {"tile": tile, "n_tiles": len(items), "order": "row-major tiles of rows x cols"}
    job = ChunkJob(kind="basin", spec=spec, layout=layout, items=items, task=_basin_tile, context=ctx,
                   weights=[(it["rows"][1] - it["rows"][0]) * (it["cols"][1] - it["cols"][0]) for it in items],
                   unit="traj", expected=_tile_arrays)
    extra = {"n": n, "ext": ext, "x": x, "y": y, "kappa": kappa, "psi0": psi0, "basin_label": basin_label,
             "eq_dicts": eq_dicts, "info": info, "t_final": t_final}
    return job, extra


def run_basin(
    params: HerdingParams,
    case: str = "follower",
    *,
    kappa: float | None = None,
    psi0: float = 0.0,
    grid: int = 201,
    extent: tuple[float, float, float, float] | None = None,
    t_final: float = DEFAULT_T_FINAL,
    rtol: float = DEFAULT_RTOL,
    atol: float = DEFAULT_ATOL,
    settle_tol: float | None = None,
    collision_distance: float | None = None,
    tile: int = DEFAULT_TILE,
    store=None,
    resume: bool = False,
    executor="serial",
    retries: int = 2,
    progress: bool | Callable[[int], None] | None = None,
):
    """:func:`herdkit.basin` in tiles, on any executor, optionally into a resumable store.

    The labels, times, status and work counters equal ``herdkit.basin`` with the same
    arguments, whichever executor runs the tiles and however many runs it took.

    Parameters
    ----------
    params, case, kappa, psi0, grid, extent, t_final, rtol, atol, settle_tol, collision_distance
        As for :func:`herdkit.basin`.
    tile : int
        Cells per tile side (a chunk is a tile of at most tile × tile trajectories).
    store : path, optional
        Folder of the chunked store (``manifest.json`` + one ``.npz`` per finished tile).
    resume : bool
        Continue the store: only the missing tiles are computed. Refused (ValueError,
        store untouched) if the store was made with other arguments.
    executor : {"serial", "processes", "dask"} or Executor
        See :func:`herdkit.sweep.make_executor` (an Executor instance is not closed).
    retries : int
        Extra attempts for a failed tile (each is reported in ``info["run"]``).
    progress : bool or callable
        True: a tqdm bar on stderr; a callable is called with trajectories finished.

    Returns
    -------
    BasinResult
        ``info["run"]`` reports the tiles computed and reused, the retries and the executor.
    """
    from ..roa.basin import BasinResult

    t0 = time.perf_counter()
    job, extra = basin_job(params, case, kappa=kappa, psi0=psi0, grid=grid, extent=extent, t_final=t_final,
                           rtol=rtol, atol=atol, settle_tol=settle_tol, collision_distance=collision_distance,
                           tile=tile)
    chunks, report = run_chunks(job, store=store, resume=resume, executor=executor, retries=retries,
                                progress=progress, desc=f"herdkit basin ({case})")
    n = extra["n"]
    dtypes = {name: chunks[0][name].dtype for name in _ARRAYS}
    full = {name: np.empty((n, n), dtype=dtypes[name]) for name in _ARRAYS}
    for k, item in enumerate(job.items):
        (i0, i1), (j0, j1) = item["rows"], item["cols"]
        for name in _ARRAYS:
            full[name][i0:i1, j0:j1] = chunks[k][name]
        chunks[k] = None  # free tiles as they are copied (large maps)
    info = dict(extra["info"], executor=report.executor, tile=job.layout["tile"], run=report.to_dict())
    return BasinResult(
        case=case, params=params, kappa=extra["kappa"], psi0=extra["psi0"], extent=extra["ext"], x=extra["x"],
        y=extra["y"], **full, equilibria=extra["eq_dicts"], basin_label=extra["basin_label"],
        t_final=extra["t_final"], rtol=float(rtol), atol=float(atol), seconds=time.perf_counter() - t0, info=info,
    )

