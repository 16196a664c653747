"""Large flocks through the engine: outputs at requested times, memory bounded.

:func:`simulate_flock` takes a :class:`~herdkit.model.Model` or a :class:`~herdkit.params.HerdingParams`.
Its evaders share one leader's table (or, under the circle law, need none), so a model
that couples them (feedback from the farthest evader now under the spiral law, or
repulsion) is refused for a flock of more than one: that needs the coupled engine.
"""

from __future__ import annotations

import math
import os
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .. import frames
from .._progress import Progress, check_progress
from .._validate import integer, positive, tolerances
from ..model import Model, as_model
from ..model import _formulas as F
from ..params import (
    HerdingParams,
    as_flock,
    check_atol,
    check_collision_distance,
    check_spiral_length,
    kappa_of,
    leader_of,
)
from .batch import _check_workers, check_independent, circle_model, leader_table, own_model, run_outputs, table_model

__all__ = ["FlockResult", "simulate_flock", "DEFAULT_MAX_MEMORY"]

DEFAULT_MAX_MEMORY = 2 * 1024**3
"""Largest in-memory output (bytes) before :func:`simulate_flock` asks for ``store`` or ``out``."""


@dataclass
class FlockResult:
    """A flock simulated by the engine.

    Attributes
    ----------
    t : (T,) output times.
    uv : (T, m, 2) positions in the rotating frame of the ``stored`` evaders, or None
        when streamed to ``path`` (open it with ``numpy.load(path, mmap_mode="r")``,
        shape (T, n, 2), also in uv).
    stored : (m,) indices of the evaders in ``uv``.
    final_uv : (n, 2) every evader's state at t[-1] (uv).
    status : (n,) int8 engine status (T_FINAL = 3 when the run reached t[-1];
        COLLIDED = 2: frozen at the collision point, which the model cannot pass).
    t_escape : (n,) first output-step time with r ≥ escape radius (inf if never);
        escaped evaders are integrated on.
    n_steps, n_rhs : (n,) work per evader.
    params : the HerdingParams or Model given; ``model`` is its Model.
    theta : (T,) the pursuer's angle θ(t) at the output times, the angle of the (u, v)
        frame: ωt exactly without a speed limit, else the integral of the circling rate
        (the leader table's θ, or min(ω, v/R)·t under the circle law).
    """

    params: HerdingParams | Model
    kappa: float
    leader: int
    t: NDArray[np.float64]
    uv: NDArray[np.float64] | None
    stored: NDArray[np.int64]
    final_uv: NDArray[np.float64]
    status: NDArray[np.int8]
    t_escape: NDArray[np.float64]
    n_steps: NDArray[np.int64]
    n_rhs: NDArray[np.int64]
    escape_radius: float
    path: Path | None
    seconds: float
    info: dict = field(default_factory=dict)
    model: Model | None = None
    theta: NDArray[np.float64] | None = None

    @property
    def n_evaders(self) -> int:
        return int(self.final_uv.shape[0])

    def positions(self, frame: str = "xy") -> NDArray[np.float64]:
        """Stored positions (T, m, 2) in ``"uv"`` or the inertial ``"xy"`` frame."""
        if self.uv is None:
            raise ValueError("positions were streamed to a file; load it with numpy.load(result.path, mmap_mode='r').")
        if frame == "uv":
            return self.uv
        if frame == "xy":
            model = as_model(self.params) if self.model is None else self.model
            if model.pursuer.speed_limit is None or self.theta is None:
                return frames.uv_to_xy(self.uv, self.t[:, None], model.omega)
            return frames.uv_to_xy(self.uv, self.theta[:, None], 1.0)
        raise ValueError(f"`frame` must be 'uv' or 'xy', got {frame!r}.")


DEFAULT_SAMPLES = 1001
"""Output samples on [0, t_final] when ``t_eval`` is not given (as :func:`herdkit.simulate`)."""


def simulate_flock(
    params: HerdingParams | Model,
    evaders: ArrayLike,
    t_final: float,
    *,
    t_eval: ArrayLike | None = None,
    rtol: float = 1e-8,
    atol: float = 1e-10,
    store: int | ArrayLike | None = None,
    out: str | os.PathLike | None = None,
    collision_distance: float | None = None,
    escape_radius: float | None = None,
    max_memory: int = DEFAULT_MAX_MEMORY,
    workers: int | None = None,
    progress: Progress = None,
) -> FlockResult:
    """Simulate a (large) flock with the engine and return positions at ``t_eval``.

    The leader (initially farthest evader) is integrated once with tight tolerances
    into a table; every follower is then integrated against it, and the leader itself
    in its own closed loop (the pursuer radius from its own radius; under the circle
    law all are independent). Steps land exactly on the output
    times.

    The arguments follow :func:`herdkit.simulate`: ``t_final`` (> 0, at most the
    leader table's horizon for the spiral law) and optional output times ``t_eval``
    in [0, t_final] (default 1001 uniform samples; t_final itself is always the
    last output). ``progress``: True for a bar on stderr, or a callable of the
    number of evaders finished.

    Memory: the full output is T·n·2 doubles. Either keep it in memory (default,
    refused above ``max_memory`` bytes), keep only ``store`` evaders (an int: that
    many evenly spaced indices; or an index array), or stream the full output to
    ``out`` (a ``.npy`` file written chunk by chunk through a memory map, renamed
    into place when complete). The final state of every evader is always returned.

    ``params`` is a HerdingParams (the paper's model) or a Model; a Model that couples
    the evaders is refused for more than one evader (see the module docstring).
    """
    model = as_model(params)
    flock = as_flock(evaders)
    n = flock.shape[0]
    if n > 1:
        check_independent(model, "the evaders of a flock")
    t_final = positive("t_final", t_final)
    if t_eval is None:
        t_out = np.linspace(0.0, t_final, DEFAULT_SAMPLES)
    else:
        try:
            t_out = np.asarray(t_eval, dtype=float)
        except (TypeError, ValueError):
            raise TypeError("`t_eval` must be a 1-D array of times.") from None
        if t_out.ndim != 1 or t_out.size == 0 or not np.all(np.isfinite(t_out)):
            raise ValueError("`t_eval` must be a non-empty 1-D array of finite times.")
        if np.any(np.diff(t_out) <= 0):
            raise ValueError("`t_eval` must be strictly increasing.")
        if t_out[0] < 0 or t_out[-1] > t_final:
            raise ValueError(f"`t_eval` must lie within [0, t_final] = [0, {t_final:g}].")
        if t_out[-1] < t_final:
            t_out = np.append(t_out, t_final)
    rtol, atol = tolerances(rtol, atol)
    delta = check_collision_distance(model, collision_distance)
    check_atol(atol, collision_distance=delta)
    _check_workers(workers)
    check_progress(progress)
    max_memory = integer("max_memory", max_memory, minimum=1)
    leader = leader_of(flock)
    kappa = kappa_of(flock)
    check_spiral_length(model, "evaders", kappa)
    if escape_radius is None:
        esc = model.R if model.is_circle_law else model.default_escape_radius(kappa)
    else:
        esc = positive("escape_radius", escape_radius)
    if out is not None and store is not None:
        raise ValueError("give either `store` (keep some evaders in memory) or `out` (stream all to a file), not both.")
    if store is None:
        stored = np.arange(n)
    elif np.ndim(store) == 0:
        m = int(store)
        if m < 1:
            raise ValueError(f"`store` must be at least 1, got {m}.")
        stored = np.unique(np.linspace(0, n - 1, min(m, n)).round().astype(np.int64))
    else:
        stored = np.unique(np.asarray(store, dtype=np.int64))
        if stored.size == 0 or stored[0] < 0 or stored[-1] >= n:
            raise ValueError(f"`store` indices must lie in [0, {n - 1}].")
    need = t_out.size * (n if out is not None else stored.size) * 16
    if out is None and need > max_memory:
        raise ValueError(
            f"the output would need {need / 1024**3:.2f} GiB (T = {t_out.size} times × {stored.size} evaders × 2 × 8 bytes), "
            f"more than max_memory = {max_memory / 1024**3:.2f} GiB; keep fewer evaders with `store` or stream with `out`."
        )
    t_start = time.perf_counter()
    info: dict = {}
    pursuer = model.pursuer
    if model.is_circle_law:
        em = circle_model(model)
        t_valid = math.inf
        if pursuer.speed_limit is None:
            theta = pursuer.omega * t_out
        else:
            theta = float(F.circling_rate(model.R, 0.0, pursuer.omega, pursuer.limit)) * t_out
    else:
        table = leader_table(model, flock[leader], t_final, kappa=kappa, collision_distance=delta,
                             escape_radius=escape_radius)
        em = table_model(model, table)
        t_valid = table.t_valid if table.t_valid < t_final else math.inf
        theta = table.theta_at(t_out)
        info.update(leader_settle_time=table.settle_time, leader_n_rhs=table.n_rhs, table_dt=table.dt)
    final = np.empty((n, 2))
    path = None
    if out is not None:
        path = Path(out)
        if path.suffix.lower() != ".npy":
            raise ValueError(f"`out` must end in .npy, got {str(path)!r}.")
        tmp = path.with_name(f".{path.name}.partial.npy")
        mm = np.lib.format.open_memmap(tmp, mode="w+", dtype=np.float64, shape=(t_out.size, n, 2))
        uv = None
    else:
        full = store is None
        uv = np.empty((t_out.size, stored.size, 2)) if not full else np.empty((t_out.size, n, 2))

    def sink(a: int, b: int, block: np.ndarray) -> None:
        final[a:b] = block[-1]
        if out is not None:
            mm[:, a:b, :] = block
        elif store is not None:
            sel = stored[(stored >= a) & (stored < b)]
            if sel.size:
                pos = np.searchsorted(stored, sel)
                uv[:, pos, :] = block[:, sel - a, :]

    try:
        res = run_outputs(flock[:, 0], flock[:, 1], kappa, t_out, uv if (out is None and store is None) else None,
                          model=em, t_valid=t_valid, rtol=rtol, atol=atol, collision_distance=delta,
                          escape_radius=esc, workers=workers, progress=progress, sink=sink)
        if not model.is_circle_law:
            # The leader drives the pursuer: integrate it in its own closed loop (r_p from its own radius).
            # Against the table it would be open loop, where its equilibrium can be a saddle (k1 R* large)
            # and rounding errors grow exponentially.
            def leader_sink(a: int, b: int, block: np.ndarray) -> None:
                sink(leader, leader + 1, block)
                if out is None and store is None:
                    uv[:, leader, :] = block[:, 0, :]

            own = run_outputs(flock[leader:leader + 1, 0].copy(), flock[leader:leader + 1, 1].copy(), kappa, t_out,
                              None, model=own_model(model), rtol=rtol, atol=atol, collision_distance=delta,
                              escape_radius=esc, workers=1, sink=leader_sink)
            for key in res:
                res[key][leader] = own[key][0]
        if out is not None:
            mm.flush()
            del mm
            os.replace(tmp, path)
    except BaseException:
        if out is not None:
            Path(tmp).unlink(missing_ok=True)
        raise
    return FlockResult(
        params=params,
        kappa=kappa,
        leader=leader,
        t=t_out,
        uv=uv,
        stored=stored,
        final_uv=final,
        status=res["status"],
        t_escape=res["t_escape"],
        n_steps=res["n_steps"],
        n_rhs=res["n_rhs"],
        escape_radius=esc,
        path=path,
        seconds=time.perf_counter() - t_start,
        info=info,
        model=model,
        theta=theta,
    )
