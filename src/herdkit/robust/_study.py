"""Monte Carlo robustness studies: herding under noise, sensor noise and delay over a grid of factors.

At every grid point — a disturbance (σ_e, σ_r, τ), a flock size n and a model (the
base model with any of the parameter sweep's model parameters changed) — ``runs``
random flocks are simulated with :func:`herdkit.engine.simulate_noisy_flocks` and
summarised by

* χ(ε, T) = P(T_h ≤ T), the share of runs herded by T (default t_final), with a
  binomial confidence interval (:func:`herdkit.robust.success_probability`);
* the median herded time, Kaplan–Meier with the runs never herded censored at t_final
  (:func:`herdkit.robust.settling_times`), with its confidence interval;
* how many runs had a collision or an escape.

Row 0 of the table is the baseline: the base model with no disturbance (noise, sensor
noise and delay 0) at the first flock size.

Run i of every grid point starts from the flock :func:`herdkit.sweep.random_flock`
(n, radius, seed, i) (radius default R/2 of the point) and uses the engine's noise
stream of flock i (seeded from ``SeedSequence([seed, i])``): the grid points share
their starts and noise increments (common random numbers, so differences between
points are the factors', not sampling noise), and run i is the same whichever chunk,
executor or number of threads computes it. Chunks are groups of runs of one grid
point; they run on any executor of :mod:`herdkit.sweep` and go into a resumable chunk
store.
"""

from __future__ import annotations

import functools
import math
import time
from dataclasses import dataclass, field
from typing import Any, Callable

import numpy as np

from .._validate import MAX_MEMORY, integer, positive
from ..model import Disturbance, Model
from ..params import HerdingParams
from ..stochastic import DEFAULT_SCHEME
from ..sweep._params import AXES, SweepResult, _axes_values, _axis, point_model
from ..sweep._run import ChunkJob, run_chunks
from ._stats import METHODS, settling_times, success_probability

__all__ = ["robustness_study", "RobustnessResult", "study_job", "STUDY_AXES", "DISTURBANCE_AXES",
           "MODEL_STUDY_AXES", "default_epsilon", "DEFAULT_T_FINAL", "DEFAULT_DT", "DEFAULT_RUNS"]

DISTURBANCE_AXES = ("noise", "sensor_noise", "delay")
"""The disturbance's factors (:class:`herdkit.model.Disturbance`)."""
MODEL_STUDY_AXES = tuple(a for a in AXES if a not in ("kappa", "k_e"))
"""The parameter sweep's model axes a study varies: κ is each flock's own (its farthest evader's initial
radius) and repulsion is not simulated by the noisy engine."""
STUDY_AXES = DISTURBANCE_AXES + ("flock_size",) + MODEL_STUDY_AXES
"""The axes of a study's grid, in the table's order (the last varies fastest)."""
DEFAULT_T_FINAL = 100.0
"""Length of each run of a study."""
DEFAULT_DT = 0.01
"""Step of each run of a study."""
DEFAULT_RUNS = 100
"""Runs per grid point."""
DEFAULT_CHUNK = 50
"""Runs per chunk (at most)."""
RESULT_COLUMNS = ("runs", "herded", "chi", "chi_low", "chi_high", "median_time", "median_low", "median_high",
                  "collided", "escaped", "epsilon")
MAX_POINTS = 100_000
DEFAULT_MAX_EVADER_STEPS = 10**13
"""Work bound of a study (``max_evader_steps``): runs × evaders × steps summed over its grid points. The engine
takes about 10–30 ns a core per evader-step, so 10¹³ is some 1–4 days of one core."""


def default_epsilon(params: HerdingParams | Model) -> float:
    """ε of a study's herded test: 0.05 R, a ball wide enough for the noise-driven spread of a herded flock
    at moderate noise (the deterministic settle tolerance 10⁻³ R would count no noisy flock herded)."""
    return 0.05 * params.R


def _chunk(ctx: dict, item: dict, threads: int | None) -> dict:
    from ..engine import simulate_noisy_flocks
    from ..engine.labels import Status
    from ..sweep import random_flock

    j = item["point"]
    model = point_model(Model.from_dict(ctx["model"]), ctx["model_points"][j])
    n = int(ctx["sizes"][j])
    radius = ctx["radius"] if ctx["radius"] is not None else 0.5 * model.R
    o = ctx["opts"]
    res = simulate_noisy_flocks(model, functools.partial(random_flock, n, radius, o["seed"]), o["t_final"],
                                disturbance=Disturbance.from_dict(ctx["disturbances"][j]), dt=o["dt"],
                                scheme=o["scheme"], seed=o["seed"], epsilon=ctx["epsilons"][j], workers=threads,
                                n_flocks=item["stop"] - item["start"], first_index=item["start"])
    return {"herded_time": np.asarray(res.herded_time, dtype=np.float64),
            "kappa": np.asarray(res.kappa, dtype=np.float64),
            "collided": np.any(res.status == int(Status.COLLIDED), axis=1),
            "escaped": np.any(np.isfinite(res.t_escape), axis=1)}


def _expected(item: dict) -> dict:
    m = item["stop"] - item["start"]
    return {"herded_time": (np.float64, (m,)), "kappa": (np.float64, (m,)), "collided": (np.bool_, (m,)),
            "escaped": (np.bool_, (m,))}


@dataclass
class RobustnessResult(SweepResult):
    """A robustness study's table: row 0 the baseline, then the grid in C order over :data:`STUDY_AXES`.

    Attributes
    ----------
    axes : dict of str to ndarray
        The values of each study axis (NaN for a model parameter the base model has not).
    columns : dict of str to ndarray
        One entry per row: the factors, ``baseline`` (True in row 0), and ``runs``,
        ``herded`` (runs herded by T), ``chi``, ``chi_low``, ``chi_high``,
        ``median_time``, ``median_low``, ``median_high`` (NaN: not reached / open),
        ``collided``, ``escaped`` (runs with one), ``epsilon``.
    herded_times : list of ndarray
        Each row's herded times T_h (NaN: never herded), for further statistics.
    info : dict
        Options, the run report, the baseline's fatal shock (``fatal_shock``).
    """

    herded_times: list = field(default_factory=list)

    @property
    def shape(self) -> tuple[int, ...]:
        return tuple(self.axes[a].size for a in STUDY_AXES)

    @property
    def swept(self) -> list[str]:
        return [a for a in STUDY_AXES if self.axes[a].size > 1]

    def __len__(self) -> int:
        return int(self.columns["baseline"].size)

    def grid(self, column: str) -> np.ndarray:
        """``column`` over the grid (the baseline row left out), shaped by the swept axes."""
        if column not in self.columns:
            raise KeyError(f"no column {column!r}; the columns are {', '.join(self.columns)}.")
        return self.columns[column][1:].reshape(self.shape).squeeze(
            axis=tuple(i for i, a in enumerate(STUDY_AXES) if self.axes[a].size == 1))

    def numeric_columns(self) -> list[str]:
        return [c for c in RESULT_COLUMNS if c in self.columns]

    def settling(self, row: int):
        """:func:`herdkit.robust.settling_times` of one row."""
        return settling_times(self.herded_times[row], self.info["options"]["t_final"],
                              confidence=self.info["options"]["confidence"])

    def point_rows(self) -> list[dict]:
        """Per row: the factors swept (and baseline), χ with its interval, the median settling time and the runs."""
        def num(x):
            return None if not math.isfinite(x) else float(x)

        out = []
        for i in range(len(self)):
            c = {k: self.columns[k][i].item() for k in self.columns}
            out.append({"baseline": bool(c["baseline"]), **{a: num(c[a]) for a in self.swept},
                        "chi": c["chi"], "chi_interval": [c["chi_low"], c["chi_high"]],
                        "median_settling_time": num(c["median_time"]),
                        "median_interval": [num(c["median_low"]), num(c["median_high"])],
                        "runs": int(c["runs"]), "herded": int(c["herded"]), "collided": int(c["collided"]),
                        "escaped": int(c["escaped"])})
        return out

    def write_report(self, out):
        """The table (CSV, Parquet with pyarrow), the figures and ``report.html`` into folder ``out``."""
        from ._report import write_report

        return write_report(self, out)


def _study_axes(params, given: dict) -> tuple[Model, dict]:
    model_given = {a: given.get(a) for a in AXES}
    base, values = _axes_values(params, model_given)
    axes = {}
    for name in DISTURBANCE_AXES:
        axes[name] = _axis(name, given.get(name, 0.0) if given.get(name) is not None else 0.0)
    sizes = _axis("flock_size", 1 if given.get("flock_size") is None else given["flock_size"])
    for v in sizes:
        if v != round(v) or v < 1:
            raise ValueError(f"every value of `flock_size` must be a positive whole number of evaders, got {v:g}.")
    axes["flock_size"] = sizes
    for name in MODEL_STUDY_AXES:
        value = values[name]
        axes[name] = np.array([math.nan]) if value is None else _axis(name, value)
    return base, axes


_RUN_BYTES = 18
"""Bytes a run keeps until the table is built: herded time and κ (float64), collided and escaped (bool)."""
_CHUNK_BYTES = 400
"""Bytes of one chunk's entry in the job (its item, weight and result arrays' headers), about."""
_EVADER_BYTES = 100
"""Bytes per evader of a chunk's flocks in the engine (its per-flock arrays, about 33 bytes an evader, the three
position buffers and the random start's temporaries), about."""


def _check_scale(runs: int, chunk_size: int, n_points: int, largest_flock: int) -> None:
    """Refuse a study whose chunk list and results, or one of whose chunks, would not fit in MAX_MEMORY."""
    per_run = n_points * (_RUN_BYTES + _CHUNK_BYTES / chunk_size)
    if runs * per_run > MAX_MEMORY:
        raise ValueError(f"`runs` = {runs} at {n_points} grid point(s) would need about {runs * per_run / 1024**3:.3g} "
                         f"GiB for the chunk list and the runs' results, more than {MAX_MEMORY / 1024**3:g} GiB; give "
                         f"at most {int(MAX_MEMORY // per_run)} runs.")
    m = min(runs, chunk_size)
    chunk = _EVADER_BYTES * largest_flock * (m + 2)
    if chunk > MAX_MEMORY:
        most = int(MAX_MEMORY // (_EVADER_BYTES * (m + 2)))
        raise ValueError(f"`flock_size` = {largest_flock} would need about {chunk / 1024**3:.3g} GiB for a chunk of "
                         f"{m} runs, more than {MAX_MEMORY / 1024**3:g} GiB; give at most {most} evaders a flock "
                         f"(or a smaller `chunk_size`).")


def study_job(
    params: HerdingParams | Model | None = None,
    *,
    noise: Any = None,
    sensor_noise: Any = None,
    delay: Any = None,
    flock_size: Any = None,
    k: Any = None,
    omega: Any = None,
    R: Any = None,
    k1: Any = None,
    p: Any = None,
    length: Any = None,
    v_max: Any = None,
    speed_limit: Any = None,
    runs: int = DEFAULT_RUNS,
    seed: int = 0,
    epsilon: float | None = None,
    t_final: float = DEFAULT_T_FINAL,
    dt: float = DEFAULT_DT,
    scheme: str = DEFAULT_SCHEME,
    sensor_period: float | None = None,
    radius: float | None = None,
    chunk_size: int | None = None,
    max_evader_steps: float = DEFAULT_MAX_EVADER_STEPS,
) -> tuple[ChunkJob, dict]:
    """Validate the study and cut it into chunks (groups of runs of one grid point); the job and the grid."""
    runs = integer("runs", runs, minimum=1)
    seed = integer("seed", seed, minimum=0)
    t_final = positive("t_final", t_final)
    if epsilon is not None:
        epsilon = positive("epsilon", epsilon)
    if radius is not None:
        radius = positive("radius", radius)
    chunk_size = min(runs, DEFAULT_CHUNK) if chunk_size is None else integer("chunk_size", chunk_size, minimum=1)
    given = {"noise": noise, "sensor_noise": sensor_noise, "delay": delay, "flock_size": flock_size, "k": k,
             "omega": omega, "R": R, "k1": k1, "p": p, "length": length, "v_max": v_max, "speed_limit": speed_limit}
    base, axes = _study_axes(params, given)
    total = math.prod(axes[a].size for a in STUDY_AXES)
    if total > MAX_POINTS:
        raise ValueError(f"the study has {total} grid points, more than the {MAX_POINTS} allowed; give shorter axes.")
    mesh = np.meshgrid(*(axes[a] for a in STUDY_AXES), indexing="ij")
    grid = np.stack([m.ravel() for m in mesh], axis=-1)
    baseline = grid[0].copy()
    baseline[:3] = 0.0  # no disturbance
    own = _study_axes(params, {})[1]  # the base model's own values
    for i, a in enumerate(MODEL_STUDY_AXES):
        baseline[4 + i] = own[a][0]
    points = np.vstack([baseline, grid])
    model_points = np.full((points.shape[0], len(AXES)), math.nan)
    for i, a in enumerate(MODEL_STUDY_AXES):
        model_points[:, AXES.index(a)] = points[:, 4 + i]
    disturbances, epsilons, sizes = [], [], []
    for pt, mp in zip(points, model_points):
        where = ", ".join(f"{a}={v:g}" for a, v in zip(STUDY_AXES, pt) if not math.isnan(v))
        try:
            model = point_model(base, mp)
        except (ValueError, TypeError) as exc:
            raise ValueError(f"the grid point {where} is invalid: {exc}") from None
        dist = Disturbance(noise=float(pt[0]), sensor_noise=float(pt[1]), delay=float(pt[2]),
                           sensor_period=sensor_period)
        dist.check_run(t_final)
        disturbances.append(dist.to_dict())
        epsilons.append(float(default_epsilon(model) if epsilon is None else epsilon))
        sizes.append(int(pt[3]))
    _check_scale(runs, chunk_size, len(sizes), max(sizes))
    max_evader_steps = positive("max_evader_steps", max_evader_steps)
    steps = positive("t_final", t_final) / positive("dt", dt)
    work = float(runs) * float(sum(sizes)) * steps
    if not work <= max_evader_steps:
        raise ValueError(f"the study would take {work:.3g} evader-steps (`runs` = {runs} × the evaders of "
                         f"{len(sizes)} grid point(s) × {steps:.3g} steps), more than `max_evader_steps` = "
                         f"{max_evader_steps:.3g}; give fewer runs, points or evaders, a larger `dt`, or raise "
                         f"`max_evader_steps`.")
    # the engine's own checks (the step, the scheme, the model, each disturbance) on one lone evader, before any chunk
    from ..engine import simulate_noisy_flocks

    probe = np.array([[[0.5 * base.R if radius is None else radius, 0.0]]])
    first = point_model(base, model_points[0])
    for d in {tuple(sorted(d.items(), key=lambda kv: kv[0])) for d in disturbances}:  # each disturbance once
        simulate_noisy_flocks(first, probe, t_final, disturbance=dict(d), dt=dt, scheme=scheme, seed=seed,
                              epsilon=epsilons[0])
    opts = {"runs": runs, "seed": seed, "t_final": t_final, "dt": float(dt), "scheme": scheme}
    items = []
    for j in range(points.shape[0]):
        for a in range(0, runs, chunk_size):
            items.append({"index": len(items), "point": j, "start": a, "stop": min(runs, a + chunk_size)})
    spec = {"model": base.to_dict(), "axes": {a: [None if math.isnan(v) else float(v) for v in axes[a]]
                                              for a in STUDY_AXES},
            "options": {**opts, "epsilon": epsilon, "radius": radius, "sensor_period": sensor_period}}
    layout = {"chunk_size": int(chunk_size), "n_points": int(points.shape[0]),
              "order": f"baseline, then C order over {', '.join(STUDY_AXES)}"}
    ctx = {"model": base.to_dict(), "model_points": model_points, "disturbances": disturbances, "sizes": sizes,
           "epsilons": epsilons, "radius": radius, "opts": opts}
    job = ChunkJob(kind="robustness", spec=spec, layout=layout, items=items, task=_chunk, context=ctx,
                   weights=[it["stop"] - it["start"] for it in items], unit="run", expected=_expected)
    return job, {"axes": axes, "points": points, "epsilons": epsilons, "model": base, "items": items}


def robustness_study(
    params: HerdingParams | Model | None = None,
    *,
    noise: Any = None,
    sensor_noise: Any = None,
    delay: Any = None,
    flock_size: Any = None,
    k: Any = None,
    omega: Any = None,
    R: Any = None,
    k1: Any = None,
    p: Any = None,
    length: Any = None,
    v_max: Any = None,
    speed_limit: Any = None,
    runs: int = DEFAULT_RUNS,
    seed: int = 0,
    epsilon: float | None = None,
    t_final: float = DEFAULT_T_FINAL,
    dt: float = DEFAULT_DT,
    scheme: str = DEFAULT_SCHEME,
    sensor_period: float | None = None,
    radius: float | None = None,
    T: float | None = None,
    method: str = "wilson",
    confidence: float = 0.95,
    shock: bool = True,
    chunk_size: int | None = None,
    max_evader_steps: float = DEFAULT_MAX_EVADER_STEPS,
    executor: Any = "serial",
    store=None,
    resume: bool = False,
    workers: int | None = None,
    retries: int = 2,
    progress: bool | Callable[[int], None] | None = None,
) -> RobustnessResult:
    """Success probability and settling time of herding over a grid of disturbances, flock sizes and models.

    Parameters
    ----------
    params : HerdingParams or herdkit.model.Model, optional
        The base model (default the paper's worked example); no repulsion.
    noise, sensor_noise, delay : float, sequence or grid spec
        σ_e, σ_r, τ (:class:`herdkit.model.Disturbance`; default 0). Each takes a value, a
        sequence or a grid spec (``"0:0.1:3"``, ``"0,0.05,0.1"``; :func:`herdkit.sweep.parse_grid`).
    flock_size : int, sequence or grid spec
        Evaders per flock (default 1).
    k, omega, R, k1, p, length, v_max, speed_limit
        The model parameters of :func:`herdkit.sweep.parameter_sweep` (κ is each flock's own).
    runs : int
        Runs per grid point.
    seed : int
        Seeds the starts and the noise (see the module docstring).
    epsilon : float, optional
        The herded ball's radius ε (default :func:`default_epsilon`, 0.05 R of each point).
    t_final, dt, scheme, sensor_period
        Each run's length, step and scheme (:func:`herdkit.engine.simulate_noisy_flocks`),
        and the sensor's sampling period (default every step). The scheme is SRA1 by default
        (:data:`herdkit.stochastic.DEFAULT_SCHEME`): Euler–Maruyama in the turning frame
        multiplies the radius of an evader that merely turns with the frame by √(1 + θ̇²dt²)
        a step, e^{θ̇² dt t / 2} over a run; SRA1 keeps it.
    radius : float, optional
        Runs start uniform in the disc of this radius (default R/2 of each point).
    T : float, optional
        χ counts the runs herded by T, at most t_final (default t_final).
    method, confidence
        χ's interval (:func:`herdkit.robust.success_probability`) and the level of every interval.
    shock : bool
        Also compute the baseline's minimal fatal shock (:func:`herdkit.robust.fatal_shock`
        at the median κ of its runs) into ``info["fatal_shock"]``.
    chunk_size : int, optional
        Runs per chunk (default min(runs, 50)); a chunk holds runs of one grid point.
    max_evader_steps : float
        The study's work bound: runs × evaders × t_final/dt summed over the grid points (the
        baseline included) above it is refused before any work (default
        :data:`DEFAULT_MAX_EVADER_STEPS`, 10¹³).
    executor, store, resume, retries, progress
        As for :func:`herdkit.sweep.parameter_sweep` (``store``: a resumable chunk store).
    workers : int, optional
        Processes of the ``processes`` and ``dask`` executors; engine threads of the
        ``serial`` one (results depend on neither).

    Returns
    -------
    RobustnessResult
    """
    from ._stats import _confidence

    t0 = time.perf_counter()
    if method not in METHODS:
        raise ValueError(f"`method` must be one of {', '.join(METHODS)}, got {method!r}.")
    confidence = _confidence(confidence)
    if T is not None:  # before any work: a run is observed up to t_final only
        T, t_end = positive("T", T), positive("t_final", t_final)
        if T > t_end:
            raise ValueError(f"`T` = {T:g} is beyond `t_final` = {t_end:g}, where no run is observed; give T at most "
                             f"t_final or a longer t_final.")
    job, extra = study_job(params, noise=noise, sensor_noise=sensor_noise, delay=delay, flock_size=flock_size, k=k,
                           omega=omega, R=R, k1=k1, p=p, length=length, v_max=v_max, speed_limit=speed_limit,
                           runs=runs, seed=seed, epsilon=epsilon, t_final=t_final, dt=dt, scheme=scheme,
                           sensor_period=sensor_period, radius=radius, chunk_size=chunk_size,
                           max_evader_steps=max_evader_steps)
    t_final = job.context["opts"]["t_final"]
    T = t_final if T is None else positive("T", T)
    from ..sweep import Executor, make_executor

    if workers is not None:
        workers = integer("workers", workers, minimum=1)
        if isinstance(executor, Executor):
            raise ValueError("`workers` is for an executor given by name; an Executor object has its own workers.")
    own = not isinstance(executor, Executor)
    if own:
        kind = executor or "serial"
        ex = make_executor(kind, threads=workers) if kind == "serial" else make_executor(kind, workers=workers)
    else:
        ex = executor
    try:
        chunks, report = run_chunks(job, store=store, resume=resume, executor=ex, retries=retries,
                                    progress=progress, desc="herdkit study")
    finally:
        if own:
            ex.close()
    points = extra["points"]
    n_rows = points.shape[0]
    per_row: list[dict] = [{"herded_time": [], "kappa": [], "collided": [], "escaped": []} for _ in range(n_rows)]
    for item, ch in zip(extra["items"], chunks):
        for key in per_row[item["point"]]:
            per_row[item["point"]][key].append(ch[key])
    columns: dict[str, np.ndarray] = {a: points[:, i].copy() for i, a in enumerate(STUDY_AXES)}
    columns["baseline"] = np.arange(n_rows) == 0
    cols: dict[str, list] = {c: [] for c in RESULT_COLUMNS}
    times, kappas = [], []
    for j in range(n_rows):
        ht = np.concatenate(per_row[j]["herded_time"])
        times.append(ht)
        kappas.append(np.concatenate(per_row[j]["kappa"]))
        chi = success_probability(ht, T, method=method, confidence=confidence)
        km = settling_times(ht, t_final, confidence=confidence)
        for c, v in (("runs", chi.n), ("herded", chi.successes), ("chi", chi.estimate), ("chi_low", chi.low),
                     ("chi_high", chi.high), ("median_time", km.median), ("median_low", km.median_low),
                     ("median_high", km.median_high), ("collided", int(np.sum(np.concatenate(per_row[j]["collided"])))),
                     ("escaped", int(np.sum(np.concatenate(per_row[j]["escaped"])))), ("epsilon", extra["epsilons"][j])):
            cols[c].append(v)
    for c in RESULT_COLUMNS:
        columns[c] = np.array(cols[c], dtype=np.int64 if c in ("runs", "herded", "collided", "escaped") else np.float64)
    info = {"options": {**job.spec["options"], "T": T, "method": method, "confidence": confidence},
            "run": report.to_dict(), "executor": report.executor, "model": extra["model"].to_dict()}
    if shock:
        from ._shock import fatal_shock

        base_model = point_model(extra["model"], job.context["model_points"][0])
        kap = float(np.median(kappas[0]))
        try:
            fs = fatal_shock(base_model, None if base_model.is_circle_law else kap)
        except ValueError as exc:
            info["fatal_shock"] = {"error": str(exc)}
        else:
            info["fatal_shock"] = fs.to_dict()
    info["seconds"] = time.perf_counter() - t0
    return RobustnessResult(axes=extra["axes"], columns=columns, info=info, herded_times=times)
