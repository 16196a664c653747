"""Brute-force basin maps on an N×N grid of initial conditions (the paper's Figs 2–3).

Three cases, all in the (u, v) frame at t = 0 (which is the xy frame at t = 0):

``follower``
    S^i(κ, ψ0(0)) — every grid point is a follower i of the leader (evader 0)
    started at (κ cos ψ0, κ sin ψ0); the leader is integrated once and shared.
    Paper Fig 3 (κ = 1, ψ0 = 0). Grid points farther out than κ are still treated
    as followers of the given leader, as in the figure.
``farthest``
    the actual S of evader 0: every grid point is the leader with κ equal to its
    own radius (brute-force region of Fig 2). Each trajectory certifies its own
    equilibrium (it depends on κ); label 0 is "reached the stable equilibrium set R_E".
``circle``
    one evader under the circle law (k1 = 0): the basin of (r_s2, ψ_s2).

Grid coordinates are **cell centres**: the extent [xmin, xmax] × [ymin, ymax] is
cut into N×N equal cells and ``x[j] = xmin + (j + ½)(xmax − xmin)/N`` (same for y);
``labels[i, j]`` belongs to the point (x[j], y[i]) (row = y, as in an image).
``fraction`` is the share of cells in the basin; ``area`` = fraction × extent area.
"""

from __future__ import annotations

import math
import os
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from .._io import load_npz_with_sidecar, save_npz_with_sidecar
from .._progress import Progress, check_progress, reporter
from .._validate import MAX_MEMORY, integer, positive, tolerances
from .._validate import real as _finite
from ..model import Model, as_model
from ..params import (
    DEFAULT_KAPPA,
    HerdingParams,
    check_atol,
    check_collision_distance,
    check_settle_tol,
    check_spiral_length,
)

# Label values of herdkit.engine.labels (the engine, and Numba, load on first use).
UNDECIDED, ESCAPED, COLLIDED = -1, -2, -3

__all__ = ["basin", "BasinResult", "plot_basin", "basin_classes", "CLASS_NAMES", "CLASS_COLORS", "CASES",
           "grid_memory_bytes", "MAX_GRID_BYTES"]

CASES = ("follower", "farthest", "circle")
BYTES_PER_CELL = 80
"""Memory per grid cell while computing (initial point, labels, times, status, work counters, final state)."""
MAX_GRID_BYTES = MAX_MEMORY
"""Largest grid accepted (``grid_memory_bytes``): 8 GiB, about N = 10 000."""


def grid_memory_bytes(n: int) -> int:
    return int(n) * int(n) * BYTES_PER_CELL


def check_grid(grid: Any) -> int:
    n = integer("grid", grid, minimum=2, what=" (an N×N grid of cells)")
    need = grid_memory_bytes(n)
    if need > MAX_GRID_BYTES:
        raise ValueError(
            f"`grid` = {n} would need about {need / 1024**3:.1f} GiB ({n}×{n} cells × {BYTES_PER_CELL} bytes), "
            f"more than the {MAX_GRID_BYTES / 1024**3:.0f} GiB allowed; use a smaller grid or tile the extent."
        )
    return n


def check_extent(extent: Any) -> tuple[float, float, float, float]:
    try:
        vals = [v for v in extent]
    except TypeError:
        raise TypeError("`extent` must be (xmin, xmax, ymin, ymax).") from None
    if len(vals) != 4:
        raise ValueError(f"`extent` must have four values (xmin, xmax, ymin, ymax), got {len(vals)}.")
    xmin, xmax, ymin, ymax = (_finite(n, v) for n, v in zip(("xmin", "xmax", "ymin", "ymax"), vals))
    if not xmin < xmax:
        raise ValueError(f"`extent` needs xmin < xmax, got xmin = {xmin:g}, xmax = {xmax:g}.")
    if not ymin < ymax:
        raise ValueError(f"`extent` needs ymin < ymax, got ymin = {ymin:g}, ymax = {ymax:g}.")
    return xmin, xmax, ymin, ymax


def cell_centres(extent: tuple[float, float, float, float], n: int) -> tuple[np.ndarray, np.ndarray]:
    xmin, xmax, ymin, ymax = extent
    x = xmin + (np.arange(n) + 0.5) * ((xmax - xmin) / n)
    y = ymin + (np.arange(n) + 0.5) * ((ymax - ymin) / n)
    return x, y


@dataclass
class BasinResult:
    """A basin map on an N×N grid (see the module docstring for the cases and grid).

    Attributes
    ----------
    case : str
    params : HerdingParams or herdkit.model.Model
    kappa, psi0 : float or None
        The leader's start (follower case); None otherwise.
    extent : (xmin, xmax, ymin, ymax)
    x, y : (N,) cell-centre coordinates; ``labels[i, j]`` is the point (x[j], y[i]).
    labels : int32 (N, N)
        Index into ``equilibria`` of the equilibrium reached, or −2 escaped,
        −3 collided, −1 undecided (never guessed).
    times : float (N, N)
        Time at which the label was decided (convergence, escape or collision);
        where the run stopped for undecided cells.
    status : int8 (N, N)
        :class:`herdkit.engine.Status` code.
    n_steps, n_rhs : int64 (N, N)
        Accepted steps and right-hand-side evaluations per trajectory.
    equilibria : list of dict
        The targets (u, v, r, psi, stable, pursuer_radius, certificate).
    basin_label : int or None
        The label whose basin ``fraction``/``area`` measure: the common equilibrium
        (r*, ψ*) for followers, R_E (label 0) for the farthest evader, (r_s2, ψ_s2)
        for the circle law; None when there is no such equilibrium (e.g. the leader
        does not settle by t_final, or the circle law has no stable equilibrium).
        It is never a negative label: undecided, escaped or collided cells are never
        "in the basin".
    seconds : float
        Wall-clock time of the whole computation (leader table included).
    """

    case: str
    params: HerdingParams | Model
    kappa: float | None
    psi0: float | None
    extent: tuple[float, float, float, float]
    x: np.ndarray
    y: np.ndarray
    labels: np.ndarray
    times: np.ndarray
    status: np.ndarray
    n_steps: np.ndarray
    n_rhs: np.ndarray
    equilibria: list
    basin_label: int | None
    t_final: float
    rtol: float
    atol: float
    seconds: float
    info: dict = field(default_factory=dict)

    @property
    def grid(self) -> int:
        return int(self.x.size)

    @property
    def cell_area(self) -> float:
        xmin, xmax, ymin, ymax = self.extent
        return (xmax - xmin) * (ymax - ymin) / (self.x.size * self.y.size)

    @property
    def in_basin(self) -> np.ndarray:
        """Boolean (N, N): the cell's trajectory settled at ``basin_label`` (all False without one)."""
        if self.basin_label is None:
            return np.zeros(self.labels.shape, dtype=bool)
        return self.labels == self.basin_label

    @property
    def fraction(self) -> float:
        """Share of grid cells whose trajectory settled at ``basin_label`` (0 without one)."""
        return float(np.mean(self.in_basin))

    @property
    def area(self) -> float:
        """Basin area estimate: number of basin cells × cell area (0 with no basin cell, even where the cell area
        overflows to inf)."""
        n = float(np.sum(self.in_basin))
        return 0.0 if n == 0.0 else n * self.cell_area

    @property
    def convergence_time(self) -> np.ndarray:
        """Convergence time where settled, NaN elsewhere."""
        return np.where(self.labels >= 0, self.times, np.nan)

    def counts(self) -> dict[str, int]:
        out = {
            "undecided": int(np.sum(self.labels == UNDECIDED)),
            "escaped": int(np.sum(self.labels == ESCAPED)),
            "collided": int(np.sum(self.labels == COLLIDED)),
        }
        for j in range(len(self.equilibria)):
            out[f"equilibrium_{j}"] = int(np.sum(self.labels == j))
        return out

    @property
    def basin_note(self) -> str:
        """Why there is no basin label (empty when there is one)."""
        return str(self.info.get("basin_note", ""))

    def summary(self) -> dict[str, Any]:
        return {
            "case": self.case,
            "params": self.params.to_dict() if isinstance(self.params, HerdingParams) else None,
            "model": as_model(self.params).to_dict(),
            "kappa": self.kappa,
            "psi0": self.psi0,
            "grid": self.grid,
            "extent": list(self.extent),
            "t_final": self.t_final,
            "rtol": self.rtol,
            "atol": self.atol,
            "basin_label": self.basin_label,
            "basin_note": self.basin_note,
            "fraction": self.fraction,
            "area": self.area,
            "counts": self.counts(),
            "equilibria": self.equilibria,
            "seconds": self.seconds,
            "mean_rhs_per_trajectory": float(np.mean(self.n_rhs)),
            "mean_steps_per_trajectory": float(np.mean(self.n_steps)),
            **{k: v for k, v in self.info.items() if isinstance(v, (int, float, str, bool, type(None)))},
        }

    def _repr_html_(self) -> str:
        """A notebook summary: the case, the basin's share and area, the label counts and a thumbnail."""
        from matplotlib.colors import ListedColormap

        from .._html import card, model_line

        def picture(ax):
            ax.imshow(basin_classes(self), origin="lower", extent=self.extent, cmap=ListedColormap(CLASS_COLORS),
                      vmin=-0.5, vmax=4.5, interpolation="nearest", aspect="equal")
            ax.plot([self.params.R], [0.0], "o", color="m", ms=3)
            ax.set_xlabel("u")
            ax.set_ylabel("v")

        cls = basin_classes(self)
        shares = ", ".join(f"{name} {np.mean(cls == i):.1%}" for i, name in enumerate(CLASS_NAMES) if np.any(cls == i))
        lead = [("κ, ψ0 (leader's start)", f"{self.kappa:.4g}, {self.psi0:.4g}")] if self.case == "follower" else []
        rows = [("case", self.case), *lead, ("grid", f"{self.grid} × {self.grid}"), ("extent", list(self.extent)),
                ("t_final", self.t_final), ("basin label", self.basin_label), ("basin share", self.fraction),
                ("basin area", self.area), ("classes", shares), ("seconds", self.seconds)]
        eq = [(j, e.get("r"), e.get("u"), e.get("v"), e.get("stable")) for j, e in enumerate(self.equilibria) if "u" in e]
        table = (("label", "r", "u", "v", "stable"), eq) if eq else None
        return card(f"herdkit BasinResult ({self.case})", rows, subtitle=model_line(self.params), table=table,
                    notes=[self.basin_note], picture=picture)

    def save(self, path: str | os.PathLike, *, command: str | None = None) -> Path:
        """Write ``path`` (.npz: x, y, labels, times, status, n_steps, n_rhs) + JSON sidecar."""
        arrays = {
            "x": self.x,
            "y": self.y,
            "labels": self.labels,
            "times": self.times,
            "status": self.status,
            "n_steps": self.n_steps,
            "n_rhs": self.n_rhs,
        }
        meta = {"kind": "herdkit.BasinResult", **_jsonable(self.summary())}
        return save_npz_with_sidecar(path, arrays, meta, command=command)

    @classmethod
    def load(cls, path: str | os.PathLike) -> "BasinResult":
        arrays, meta = load_npz_with_sidecar(path)
        if meta.get("kind") != "herdkit.BasinResult":
            raise ValueError(f"{str(path)!r} does not hold a herdkit basin map.")
        info = {k: meta[k] for k in ("settle_tol", "collision_distance", "leader_settle_time", "workers", "basin_note")
                if k in meta}
        label = meta["basin_label"]
        # herdkit 0.1.0 wrote -1 for "no basin label"
        label = None if label is None or int(label) < 0 else int(label)
        return cls(
            case=meta["case"],
            params=(HerdingParams.from_dict(meta["params"]) if meta.get("params")
                    else _paper_or_model(Model.from_dict(meta["model"]))),
            kappa=meta["kappa"],
            psi0=meta["psi0"],
            extent=tuple(meta["extent"]),
            x=arrays["x"],
            y=arrays["y"],
            labels=arrays["labels"],
            times=arrays["times"],
            status=arrays["status"],
            n_steps=arrays["n_steps"],
            n_rhs=arrays["n_rhs"],
            equilibria=meta["equilibria"],
            basin_label=label,
            t_final=float(meta["t_final"]),
            rtol=float(meta["rtol"]),
            atol=float(meta["atol"]),
            seconds=float(meta.get("seconds", math.nan)),  # a scenario's map keeps its timing in its sidecar
            info=info,
        )

    def plot(self, ax=None, **kwargs):
        """Draw the map (see :func:`plot_basin`); returns the Matplotlib figure."""
        return plot_basin(self, ax=ax, **kwargs)


def _jsonable(obj: Any) -> Any:
    """``obj`` with NumPy scalars as Python numbers, non-finite floats as None and keys as strings (strict JSON)."""
    if isinstance(obj, dict):
        return {str(k): _jsonable(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [_jsonable(v) for v in obj]
    if isinstance(obj, (np.floating, float)):
        f = float(obj)
        return f if math.isfinite(f) else None
    if isinstance(obj, np.integer):
        return int(obj)
    if isinstance(obj, np.bool_):
        return bool(obj)
    return obj


def _paper_or_model(model: Model):
    """The paper's HerdingParams for the paper's model (as 0.1.0 stored it), else the Model."""
    return model.params if model.is_paper else model


def _targets_circle(params) -> list:
    from ..equilibria import equilibria

    return list(equilibria(params))


def _targets_follower(params, kappa: float, table) -> tuple[list, int]:
    """Follower equilibria with the leader at the equilibrium the table settled at,
    and the index of the common one (the leader's own radius)."""
    from ..equilibria import Equilibrium, equilibria, follower_equilibria

    r_leader = math.hypot(table.equilibrium.u, table.equilibrium.v)
    leaders = equilibria(params, kappa)
    near = min(leaders, key=lambda e: abs(e.r - r_leader)) if leaders else None
    if near is not None and abs(near.r - r_leader) <= 1e-6 * max(1.0, r_leader):
        guesses = follower_equilibria(params, leader=near)
    else:
        leader_eq = Equilibrium.from_radius(r_leader, table.pursuer_radius_star)
        guesses = follower_equilibria(params, leader=leader_eq)
    return list(guesses), r_leader


def check_basin_arguments(params, case, *, kappa, psi0, grid, extent, t_final, rtol, atol, settle_tol,
                          collision_distance=None, workers=None, progress=None):
    """Validate :func:`basin`'s arguments (shared with the tiled ``herdkit.sweep.run_basin`` and the CLI).

    Returns ``(n, extent, t_final, rtol, atol, kappa, psi0, settle_tol)`` normalised
    (κ defaults to :data:`herdkit.params.DEFAULT_KAPPA` in the follower case);
    raises TypeError/ValueError with one sentence naming the argument.
    """
    as_model(params)  # a HerdingParams (the paper's model) or any Model; TypeError otherwise
    if case not in CASES:
        raise ValueError(f"`case` must be one of {', '.join(CASES)}, got {case!r}.")
    if case == "circle" and not params.is_circle_law:
        raise ValueError(f"`case` circle is the circle law: give `k1` = 0 (got k1 = {params.k1:g}).")
    if case != "circle" and params.is_circle_law:
        raise ValueError(f"`case` {case} needs the spiral law (`k1` > 0); for k1 = 0 use `case` circle.")
    n = check_grid(grid)
    ext = check_extent((-params.R, params.R, -params.R, params.R) if extent is None else extent)
    t_final = positive("t_final", t_final)
    rtol, atol = tolerances(rtol, atol)
    if case == "follower":
        kappa = DEFAULT_KAPPA if kappa is None else positive("kappa", kappa)
        psi0 = _finite("psi0", psi0)
        gap = math.hypot(kappa * math.cos(psi0) - params.R, kappa * math.sin(psi0))
        if gap <= check_collision_distance(params, collision_distance):
            raise ValueError(
                f"the leader starts at the pursuer's start (R, 0) = ({params.R:g}, 0) (`kappa` = {kappa:g}, "
                f"`psi0` = {psi0:g}), where the model is singular; move it away."
            )
    else:
        if kappa is not None:
            raise ValueError(f"`kappa` only applies to the follower case; in the {case} case "
                             + ("each point's own radius is κ." if case == "farthest" else "κ plays no role."))
        kappa, psi0 = None, None
    tol = check_settle_tol(params, settle_tol)
    delta = check_collision_distance(params, collision_distance)
    check_atol(atol, settle_tol=tol, collision_distance=delta)
    if workers is not None:
        from ..engine.batch import _check_workers

        _check_workers(workers)
    check_progress(progress)
    xmin, xmax, ymin, ymax = ext
    check_spiral_length(params, "extent", max(abs(xmin), abs(xmax), abs(ymin), abs(ymax)))
    if case == "follower":
        check_spiral_length(params, "kappa", kappa)
        from ..engine.batch import check_table_horizon

        check_table_horizon(t_final)
    return n, ext, t_final, rtol, atol, kappa, psi0, tol


def basin_setup(params: HerdingParams, case: str, *, kappa, psi0, x, y, common: dict) -> dict:
    """What every cell of a basin map shares: the targets, the basin label and, for followers, the leader table.

    One place for :func:`basin` and the tiled ``herdkit.sweep.run_basin``. Returns a
    dict with ``guesses`` (equilibrium guesses to certify), ``table`` (followers),
    ``escape_radius`` (followers: the documented bound over the whole grid),
    ``basin_label`` (None when there is no basin equilibrium), ``basin_note`` (why
    not) and ``info``.
    """
    from ..engine import labels as L
    from ..engine.batch import leader_table
    from ..params import default_escape_radius

    out: dict[str, Any] = {"guesses": [], "table": None, "escape_radius": None, "basin_label": None,
                           "basin_note": "", "info": {}}
    probe = np.array([[x[0], y[0]]])
    if case == "circle":
        out["guesses"] = _targets_circle(params)
        targets = L.label_circle(params, probe, targets=out["guesses"], **common).targets
        stable = [j for j, t in enumerate(targets) if t.stable]
        if stable:
            out["basin_label"] = stable[0]  # r_s2, the smaller root
        else:
            out["basin_note"] = "the circle law has no certified stable equilibrium for these parameters"
        out["equilibria"] = [t.to_dict() for t in targets]
        return out
    if case == "farthest":
        out["basin_label"] = 0
        out["equilibria"] = [{"name": "R_E", "description": "the certified stable equilibrium of each point's own kappa"}]
        return out
    leader = (kappa * math.cos(psi0), kappa * math.sin(psi0))
    table = leader_table(params, leader, common["t_final"], kappa=kappa, settle_tol=common["settle_tol"],
                         collision_distance=common["collision_distance"])
    out["info"].update(leader_settle_time=table.settle_time if table.settled else None,
                       leader_status=int(table.status), leader_table_dt=table.dt)
    if table.settled:
        guesses, r_leader = _targets_follower(params, kappa, table)
    else:
        guesses, r_leader = [], math.nan
    X, Y = np.meshgrid(x, y)
    r_grid = float(np.max(np.hypot(X, Y)))
    out.update(table=table, guesses=guesses, escape_radius=default_escape_radius(params, max(table.kappa, r_grid)))
    targets = L.label_followers(params, table, probe, targets=guesses, escape_radius=out["escape_radius"],
                                **common).targets
    for j, t in enumerate(targets):
        if t.stable and abs(t.r - r_leader) <= 1e-6 * max(1.0, r_leader):
            out["basin_label"] = j
    if out["basin_label"] is None:
        out["basin_note"] = (
            "the leader does not settle by t_final, so the followers have no equilibrium to reach; every cell is "
            "undecided, escaped or collided (try a larger t_final)" if not table.settled
            else "no certified stable follower equilibrium shares the leader's radius"
        )
    out["equilibria"] = [t.to_dict() for t in targets]
    return out


def label_points(params, case: str, setup: dict, pts: np.ndarray, options: dict):
    """Label the starts ``pts`` of one basin map with the engine: the one place that maps a case to its
    labelling (:func:`basin` and the tiled ``herdkit.sweep.run_basin`` both call it). ``setup`` is
    :func:`basin_setup`'s; ``options`` the engine's (t_final, tolerances, distances, workers, progress)."""
    from ..engine import labels as L

    if case == "circle":
        return L.label_circle(params, pts, targets=setup["guesses"], **options)
    if case == "farthest":
        return L.label_leaders(params, pts, **options)
    return L.label_followers(params, setup["table"], pts, targets=setup["guesses"],
                             escape_radius=setup["escape_radius"], **options)


DEFAULT_T_FINAL = 100.0
"""Longest integration of a basin cell (every map: brute force, adaptive, tiled, and basin stability)."""
DEFAULT_RTOL = 1e-8
"""Relative tolerance of a basin cell's integration."""
DEFAULT_ATOL = 1e-10
"""Absolute tolerance of a basin cell's integration."""


def basin(
    params: HerdingParams | None = None,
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
    workers: int | None = None,
    progress: Progress = None,
) -> BasinResult:
    """Brute-force basin map of one of the paper's three cases on an N×N grid.

    Parameters
    ----------
    params : HerdingParams or herdkit.model.Model, optional
        Default ``HerdingParams()``, the paper's worked example (spiral law). Any
        model: another evader law, a speed limit; a model that couples evaders (the
        farthest-now feedback under the spiral law, repulsion) has no follower case.
    case : {"follower", "farthest", "circle"}
        See the module docstring. ``circle`` needs the circle law (``k1=0``).
    kappa, psi0 : float
        Follower case only: the leader starts at (κ cos ψ0, κ sin ψ0); κ defaults
        to :data:`herdkit.params.DEFAULT_KAPPA` (1), ψ0 to 0 (the paper's Fig 3).
    grid : int
        N ≥ 2; the map has N×N cells (memory ≈ 80 bytes per cell).
    extent : (xmin, xmax, ymin, ymax), optional
        Region in the (u, v) = (x, y) plane at t = 0; default (−R, R, −R, R).
    t_final : float
        Longest integration; a trajectory not settled by then is undecided (−1).
    rtol, atol : float
        Tolerances of the engine's DOP853 (the leader table uses 1e-12, 1e-14).
    settle_tol : float, optional
        Distance to a certified stable equilibrium that counts as settled (default 1e-3·R).
    collision_distance : float, optional
        Closer than this to the pursuer counts as collided (default 1e-3·R, as in ``simulate``).
    workers : int, optional
        Threads (default: all that Numba may use).
    progress : bool or callable, optional
        True: a bar on stderr; a callable is called with the number of trajectories
        finished after each chunk.

    Returns
    -------
    BasinResult
        ``basin_label`` is None (and ``fraction`` 0) when there is no basin
        equilibrium; ``basin_note`` says why.

    Examples
    --------
    >>> import herdkit as hk
    >>> res = hk.basin(hk.HerdingParams(k=1, omega=1, R=2, k1=0.0), "circle", grid=16, t_final=60)
    >>> res.labels.shape, res.basin_label
    ((16, 16), 0)
    """
    params = HerdingParams() if params is None else params
    n, ext, t_final, rtol, atol, kappa, psi0, tol = check_basin_arguments(
        params, case, kappa=kappa, psi0=psi0, grid=grid, extent=extent, t_final=t_final,
        rtol=rtol, atol=atol, settle_tol=settle_tol, collision_distance=collision_distance, workers=workers,
        progress=progress,
    )
    delta = check_collision_distance(params, collision_distance)

    from ..engine.batch import available_workers

    x, y = cell_centres(ext, n)
    X, Y = np.meshgrid(x, y)
    pts = np.stack([X.ravel(), Y.ravel()], axis=-1)
    common = dict(t_final=t_final, rtol=rtol, atol=atol, settle_tol=tol, collision_distance=delta)
    t0 = time.perf_counter()
    setup = basin_setup(params, case, kappa=kappa, psi0=psi0, x=x, y=y, common=common)
    info: dict[str, Any] = {"settle_tol": tol, "collision_distance": delta, "workers": workers or available_workers(),
                            **setup["info"]}
    if setup["basin_note"]:
        info["basin_note"] = setup["basin_note"]
    with reporter(progress, total=n * n, unit="traj", desc=f"herdkit basin ({case})") as bar:
        res = label_points(params, case, setup, pts, dict(common, workers=workers, progress=bar.update))
    seconds = time.perf_counter() - t0
    eq_dicts = [t.to_dict() for t in res.targets] if case != "farthest" else setup["equilibria"]
    shape = (n, n)
    return BasinResult(
        case=case,
        params=params,
        kappa=kappa,
        psi0=psi0,
        extent=ext,
        x=x,
        y=y,
        labels=res.labels.reshape(shape),
        times=res.times.reshape(shape),
        status=res.status.reshape(shape),
        n_steps=res.n_steps.reshape(shape),
        n_rhs=res.n_rhs.reshape(shape),
        equilibria=eq_dicts,
        basin_label=setup["basin_label"],
        t_final=t_final,
        rtol=float(rtol),
        atol=float(atol),
        seconds=seconds,
        info=info,
    )


CLASS_NAMES = ("basin", "other equilibrium", "escaped", "collided", "undecided")
CLASS_COLORS = ("#9fdf9f", "#f4c26b", "#d9d9d9", "#d62728", "#000000")
"""The five classes a basin map is drawn in, and their colours (plots and notebook thumbnails)."""


def basin_classes(result: BasinResult) -> np.ndarray:
    """int8 (N, N): 0 basin, 1 other equilibrium, 2 escaped, 3 collided, 4 undecided (never the basin)."""
    lab = result.labels
    cls = np.full(lab.shape, 4, dtype=np.int8)
    cls[lab >= 0] = 1
    cls[result.in_basin] = 0
    cls[lab == ESCAPED] = 2
    cls[lab == COLLIDED] = 3
    return cls


def plot_basin(result: BasinResult, ax=None, *, title: str | None = None):
    """Labels as an image (basin, other equilibria, escaped, collided, undecided),
    the equilibria, the pursuer's start (R, 0) and, for followers, the leader's start."""
    from matplotlib.colors import ListedColormap

    if ax is None:
        from matplotlib.figure import Figure

        fig = Figure(figsize=(6.0, 5.5), layout="constrained")
        ax = fig.add_subplot()
    else:
        fig = ax.figure
    cls = basin_classes(result)
    names, colors = CLASS_NAMES, CLASS_COLORS
    ax.imshow(cls, origin="lower", extent=result.extent, cmap=ListedColormap(colors), vmin=-0.5, vmax=4.5,
              interpolation="nearest", aspect="equal")
    from matplotlib.patches import Patch

    present = [i for i in range(5) if np.any(cls == i)]
    handles = [Patch(color=colors[i], label=f"{names[i]} ({np.mean(cls == i):.1%})") for i in present]
    for e in result.equilibria:
        if "u" in e:
            ax.plot([e["u"]], [e["v"]], "o" if e["stable"] else "x", color="tab:blue", ms=6)
    p = result.params
    ax.plot([p.R], [0.0], "o", color="m", ms=6, label="pursuer at t=0")
    if result.case == "follower" and result.kappa is not None:
        ax.plot([result.kappa * math.cos(result.psi0)], [result.kappa * math.sin(result.psi0)], "*", color="tab:red",
                ms=10, label="leader at t=0")
    ax.plot([0.0], [0.0], "+", color="k", ms=8)
    ax.set_xlabel("u")
    ax.set_ylabel("v")
    lead = f", kappa={result.kappa:g}, psi0={result.psi0:g}" if result.case == "follower" else ""
    if isinstance(p, HerdingParams):
        law = "circle law" if p.is_circle_law else f"k1={p.k1:g}"
        default_title = f"{result.case} basin: k={p.k:g}, omega={p.omega:g}, R={p.R:g}, {law}{lead}"
    else:
        default_title = f"{result.case} basin{lead}\n{p.describe()}"
    ax.set_title(title or default_title, fontsize="small" if not isinstance(p, HerdingParams) else None)
    h2, _ = ax.get_legend_handles_labels()
    ax.legend(handles=handles + h2, loc="upper left", fontsize="x-small")
    return fig
