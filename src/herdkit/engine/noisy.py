"""Many independent noisy, delayed flocks at compiled speed: Monte Carlo of the stochastic model.

:func:`simulate_noisy_flocks` integrates m flocks of n evaders each under a
:class:`~herdkit.model.Disturbance` (evader noise, sampled sensor noise, sensing delay)
with a fixed step, in parallel over flocks (:mod:`herdkit.engine._noisy`), and reports
per flock its final state, every evader's status and the *herded time* T_h(ε): the
first step time from which every evader stays within ε of the flock's common
equilibrium until the end, tested at every step whatever is output (NaN when there is
none, or when the flock lost an evader: censored). The step must divide t_final in at
most ``max_steps`` steps, the sensor period be a whole number of steps and no evader start
within the collision distance of the pursuer, as on the reference path; a step whose
state is not finite ends its flock (STEP_FAILED).

Flock i (its index in the whole study: ``first_index`` + its position) draws from
``numpy.random.default_rng(numpy.random.SeedSequence([seed, i]))``, the stream
:func:`herdkit.stochastic.simulate_sde` uses for ``seed=seed, index=i``, in the same
order, so its result depends neither on the number of workers nor on which other flocks
are computed with it, and equals the reference path's to rounding.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field
from types import ModuleType
from typing import Callable

import numba
import numpy as np
from numba.typed import List
from numpy.typing import ArrayLike, NDArray

from .. import frames
from .._progress import Progress, check_progress, reporter
from .._validate import MAX_MEMORY, integer, output_times, positive
from ..model import Disturbance, Model, as_disturbance, as_model
from ..model._disturbance import STEP_SNAP
from ..params import HerdingParams, as_flock, check_collision_distance, check_spiral_length
from ..simulate import check_phase
from ..stochastic import DEFAULT_SCHEME, MAX_SDE_STEPS
from . import _kernels as K
from . import _noisy as _N
from ._instances import bound_to_law
from .batch import _check_workers, engine_model, workers_context

__all__ = ["simulate_noisy_flocks", "NoisyFlocksResult", "flock_generators", "SCHEMES", "CHUNK", "MAX_STEPS"]

SCHEMES = tuple(_N.SCHEMES)
"""The fixed-step schemes: ``"euler-maruyama"`` and ``"sra1"`` (see :mod:`herdkit.engine._noisy`)."""
CHUNK = 1024
"""Flocks per compiled call (progress is reported and a callable's flocks are made between calls)."""
MAX_STEPS = MAX_SDE_STEPS
"""Default step budget of one flock (``max_steps``), :func:`herdkit.stochastic.simulate_sde`'s: a run with
t_final/dt above it is refused up front."""


def flock_generators(seed: int, indices: ArrayLike) -> List:
    """A typed List of each flock index's Generator, ``default_rng(SeedSequence([seed, i]))`` (the kernels' input)."""
    return List([np.random.default_rng(np.random.SeedSequence([int(seed), int(i)])) for i in np.asarray(indices)])


@dataclass
class NoisyFlocksResult:
    """Many noisy flocks (see :func:`simulate_noisy_flocks`).

    Attributes
    ----------
    t : (T,) output times: ``t_eval`` as given (each on the step grid), else every step time.
    final_uv : (m, n, 2) every evader's state at the end, in the frame turning with the pursuer.
    final_theta : (m,) the pursuer's angle at the end (ω t without a speed limit).
    status : (m, n) int8 engine status (T_FINAL 3; COLLIDED 2, frozen; ESCAPED 1 for the
        spiral law's feedback evader, which stops its flock; LEADER_LOST 6 for the others then).
    t_event : (m, n) when the status was decided; t_escape : (m, n) first step time with
        r ≥ the flock's escape radius (inf if never; escaped evaders go on).
    status also STEP_FAILED 5: a step left the state non-finite; the flock ends at the last finite
        state (t_stop).
    herded_time : (m,) T_h(ε), from every step (not only the output times): the step time after the
        last step with some evader outside ε of the target. NaN when censored: outside at the end,
        the flock stopped (feedback evader lost, failed step), an evader collided or escaped, or no
        common equilibrium; None without ``epsilon``.
    target : (m, 2) the flock's common equilibrium (u*, v*) (NaN where none); None without ``epsilon``.
    indices : (m,) the flock indices: flock ``indices[k]``'s stream is
        ``default_rng(SeedSequence([seed, indices[k]]))``.
    kappa, leader, escape_radius : (m,) per flock.
    t_stop : (m,) when the flock stopped (its feedback evader lost, or the last finite state before a
        failed step), NaN when it ran to the end.
    uv, theta : (m, T, n, 2) and (m, T) the states at the output times when kept, else None.
    dt : the step (``dt``, which divides t_final).
    """

    params: HerdingParams | Model
    model: Model
    disturbance: Disturbance
    scheme: str
    dt: float
    n_steps: int
    seed: int
    t: NDArray[np.float64]
    final_uv: NDArray[np.float64]
    final_theta: NDArray[np.float64]
    status: NDArray[np.int8]
    t_event: NDArray[np.float64]
    t_escape: NDArray[np.float64]
    herded_time: NDArray[np.float64] | None
    target: NDArray[np.float64] | None
    epsilon: float | None
    indices: NDArray[np.int64]
    kappa: NDArray[np.float64]
    leader: NDArray[np.int64]
    escape_radius: NDArray[np.float64]
    t_stop: NDArray[np.float64]
    uv: NDArray[np.float64] | None
    theta: NDArray[np.float64] | None
    seconds: float
    info: dict = field(default_factory=dict)

    @property
    def n_flocks(self) -> int:
        return int(self.final_uv.shape[0])

    @property
    def n_evaders(self) -> int:
        return int(self.final_uv.shape[1])

    @property
    def censored(self) -> NDArray[np.bool_]:
        """Flocks whose herded time is not known by the end (NaN)."""
        if self.herded_time is None:
            raise ValueError("no herded times without `epsilon`; give epsilon to simulate_noisy_flocks.")
        return np.isnan(self.herded_time)

    def final_xy(self) -> NDArray[np.float64]:
        """(m, n, 2) final positions in the inertial frame."""
        return frames.uv_to_xy(self.final_uv, self.final_theta[:, None], 1.0)

    def positions(self, frame: str = "xy") -> NDArray[np.float64]:
        """The kept states (m, T, n, 2) in ``"uv"`` or the inertial ``"xy"`` frame."""
        if self.uv is None:
            raise ValueError("the states at the output times were not kept; give t_eval (or keep_outputs=True).")
        if frame == "uv":
            return self.uv
        if frame == "xy":
            return frames.uv_to_xy(self.uv, self.theta[:, :, None], 1.0)
        raise ValueError(f"`frame` must be 'uv' or 'xy', got {frame!r}.")


# --------------------------------------------------------------------------- kernels per law

def kernels_of(model: Model) -> ModuleType:
    """The noisy-flock kernels bound to ``model``'s law (:func:`herdkit.engine._instances.bound_to_law`)."""
    return bound_to_law(_N, model)


# --------------------------------------------------------------------------- the entry


def simulate_noisy_flocks(
    params: HerdingParams | Model,
    flocks: ArrayLike | Callable[[int], ArrayLike],
    t_final: float,
    *,
    disturbance: Disturbance | dict | None = None,
    dt: float,
    scheme: str = DEFAULT_SCHEME,
    seed: int = 0,
    t_eval: ArrayLike | None = None,
    epsilon: float | None = None,
    workers: int | None = None,
    progress: Progress = None,
    collision_distance: float | None = None,
    escape_radius: float | None = None,
    n_flocks: int | None = None,
    first_index: int = 0,
    keep_outputs: bool | None = None,
    max_memory: int = MAX_MEMORY,
    max_steps: int = MAX_STEPS,
) -> NoisyFlocksResult:
    """Simulate many independent flocks of the stochastic, delayed model with a fixed step.

    Parameters
    ----------
    params : HerdingParams or Model
        Any built-in or custom evader law, the spiral or circle pursuer law, either
        feedback, an optional speed limit. Repulsion is refused (it needs the coupled
        engine's pair sums, which this fixed-step kernel does not have).
    flocks : (m, n, 2) array of initial positions (inertial = turning frame at t = 0), or a
        callable i -> (n, 2) flock for i = first_index … first_index + n_flocks − 1.
    t_final : float
        > 0, with ω·t_final ≤ :data:`herdkit.simulate.MAX_PHASE`.
    dt : float
        The step; it must divide t_final (as :func:`herdkit.stochastic.simulate_sde` requires) in at most
        ``max_steps`` steps (default :data:`MAX_STEPS`; more is refused up front).
    disturbance : Disturbance or dict
        σ_e, σ_r, τ, sensor period (:class:`~herdkit.model.Disturbance`); τ < t_final; the sensor
        period a whole number of steps.
    scheme : "sra1" (default) or "euler-maruyama"
        See :mod:`herdkit.engine._noisy`. SRA1 by default
        (:data:`herdkit.stochastic.DEFAULT_SCHEME`): in the turning frame an Euler–Maruyama
        step of an evader that merely turns with the frame multiplies its radius by
        √(1 + θ̇²h²), e^{θ̇² h t / 2} over a run (e² for ω = 2, h = 0.01, t = 100); SRA1 keeps it.
    seed : int
        Flock i draws from ``numpy.random.default_rng(numpy.random.SeedSequence([seed, i]))`` in
        :func:`herdkit.stochastic.simulate_sde`'s order, so it gets the states ``simulate_sde(...,
        seed=seed, index=i)`` gets, to rounding (where the two paths' event rules agree).
    t_eval : output times, on the step grid (multiples of h); default: every step time. With
        ``t_eval`` the states there are kept (``keep_outputs`` overrides), memory-guarded by
        ``max_memory`` bytes.
    epsilon : float, optional
        > 0: compute T_h(ε) per flock, tested at every step, against the common equilibrium of the flock's κ
        (:func:`herdkit.equilibria.common_equilibrium`: the leader's smallest, r_s2 under the circle law).
    workers : threads (default all); results do not depend on it.
    collision_distance : default 10⁻³ R; an evader starting that close to the pursuer's start (R, 0) is
        refused, as by the reference path. escape_radius : default 10·max(R, κ) per flock
        (:meth:`~herdkit.model.Model.default_escape_radius`; with noise no escape is provable).
    first_index : the index of the first flock in the study (its seed), so that a study computed in
        chunks gives every flock the stream it gets in one call.
    max_memory : bytes the call may plan for: every array it allocates (results, kept outputs, output
        times, the kernels' per-thread buffers) is counted before any is allocated.
    """
    model = as_model(params)
    if model.repulsion is not None:
        raise ValueError("simulate_noisy_flocks does not take a model with repulsion (its pair sums are the coupled "
                         "engine's); simulate such flocks one by one with herdkit.stochastic.simulate_sde.")
    dist = as_disturbance(disturbance)
    t_final = positive("t_final", t_final)
    check_phase(model, t_final)
    dt = positive("dt", dt)
    if dt > t_final:
        raise ValueError(f"`dt` = {dt:g} is longer than `t_final` = {t_final:g}; give a step at most t_final.")
    max_steps = integer("max_steps", max_steps, minimum=1)
    ratio = t_final / dt
    if not ratio <= max_steps:
        raise ValueError(f"`dt` = {dt:g} would take {ratio:.3g} steps to `t_final` = {t_final:g}, more than "
                         f"`max_steps` = {max_steps:.3g}; give a larger `dt`, a shorter `t_final` or a larger "
                         f"`max_steps`.")
    h = dt
    dist.check_run(t_final)
    n_steps, p_steps = dist.step_grid(t_final, h)
    if not isinstance(scheme, str) or scheme not in _N.SCHEMES:
        raise ValueError(f"`scheme` must be one of {', '.join(_N.SCHEMES)}, got {scheme!r}.")
    seed = integer("seed", seed, minimum=0)
    first_index = integer("first_index", first_index, minimum=0)
    _check_workers(workers)
    check_progress(progress)
    max_memory = integer("max_memory", max_memory, minimum=1)
    delta = check_collision_distance(model, collision_distance)
    if epsilon is not None:
        epsilon = positive("epsilon", epsilon)
    esc_given = None if escape_radius is None else positive("escape_radius", escape_radius)
    # the flocks
    if callable(flocks):
        if n_flocks is None:
            raise ValueError("`flocks` is a callable: give `n_flocks`, how many flocks to make with it.")
        m = integer("n_flocks", n_flocks, minimum=1)
        first = as_flock(flocks(first_index), name="flocks(first_index)")
        make = flocks
    else:
        if n_flocks is not None:
            raise ValueError("`n_flocks` is for a callable `flocks`; an array of flocks gives its own number.")
        try:
            arr = np.array(flocks, dtype=float)
        except (TypeError, ValueError):
            raise TypeError("`flocks` must be an (m, n, 2) array of positions or a callable i -> (n, 2) flock.") from None
        if arr.ndim == 2 and arr.shape[-1] == 2:
            arr = arr[None]
        if arr.ndim != 3 or arr.shape[-1] != 2 or arr.shape[0] == 0 or arr.shape[1] == 0:
            raise ValueError(f"`flocks` must have shape (m, n, 2) with m, n ≥ 1, got shape {arr.shape}.")
        if not np.all(np.isfinite(arr)):
            bad = np.argwhere(~np.isfinite(arr))[0]
            raise ValueError(f"all positions in `flocks` must be finite; flock {bad[0]}, evader {bad[1]} is not.")
        m = arr.shape[0]
        first = arr[0]
        make = None
    n = int(first.shape[0])
    # outputs (the herded time is the kernel's, from every step: the outputs are only what is returned)
    if t_eval is None:
        keep = bool(keep_outputs) if keep_outputs is not None else False
        t_given = None
        T_ret = n_steps + 1  # every step time is returned
        T = T_ret if keep else 0  # states kept at these
    else:
        times = output_times(t_eval, t_final)
        ks = times / h
        kr = np.round(ks)
        if np.any(np.abs(ks - kr) > STEP_SNAP * np.maximum(1.0, ks)):
            bad = float(times[np.argmax(np.abs(ks - kr))])
            raise ValueError(f"`t_eval` must lie on the step grid (multiples of the step {h:g} = t_final / {n_steps}); "
                             f"{bad:g} does not.")
        keep = True if keep_outputs is None else bool(keep_outputs)
        t_given = times
        T_ret = T = times.size
    # every allocation of the call, before any is made: the results, the kept states, the output times and
    # steps, a chunk's flocks, and each thread's kernel buffers (sensor samples, delay ring, evader arrays)
    sensing = dist.sensor_noise > 0.0
    n_periods = n_steps // p_steps + 2  # simulate_sde's count of sensor samples drawn up front
    ring = (int(dist.delay / h) + 3) if dist.delay > 0.0 else 3
    threads = min(m, CHUNK, workers if workers is not None else numba.get_num_threads())
    per_thread = 8 * ((n_periods if sensing else 1) + 3 * ring + 14 * n)
    need = (m * (33 * n + 88) + (m * T * (2 * n + 1) * 8 if keep else 0) + 8 * (T_ret + 2 * T)
            + 8 * 3 * min(m, CHUNK) * 2 * n + threads * per_thread)
    if need > max_memory:
        raise ValueError(
            f"the run would need {need / 1024**3:.2f} GiB (m = {m} flocks × n = {n} evaders"
            f"{f' × T = {T} kept times' if keep else ''}, {T_ret} output times"
            f"{f', {n_periods} sensor samples a flock' if sensing else ''}), more than max_memory = "
            f"{max_memory / 1024**3:.2f} GiB; keep fewer output times (t_eval, keep_outputs=False), take a larger "
            f"`dt` or run the flocks in chunks (first_index)."
        )
    if t_given is None:
        out_steps = np.arange(n_steps + 1, dtype=np.int64) if keep else np.zeros(0, dtype=np.int64)
    else:
        out_steps = kr.astype(np.int64)
    # kernels' parameters
    ker = kernels_of(model)
    em = engine_model(model, K.MODE_OWN)
    delayed = dist.delay > 0.0 and not model.is_circle_law
    qd = dist.delay / h
    qi = int(math.floor(qd + STEP_SNAP * max(1.0, qd)))
    qf = max(0.0, qd - qi)
    if qf < STEP_SNAP * max(1.0, qd):
        qf = 0.0
    fpar = np.zeros(_N.FP_SIZE)
    fpar[_N.FP_H] = h
    fpar[_N.FP_SIGMA_E] = dist.noise
    fpar[_N.FP_SIGMA_R] = dist.sensor_noise
    fpar[_N.FP_QF] = qf
    fpar[_N.FP_COLLIDE] = delta
    fpar[_N.FP_EPS2] = epsilon * epsilon if epsilon is not None else 0.0
    ipar = np.zeros(_N.IP_SIZE, dtype=np.int64)
    ipar[_N.IP_STEPS] = n_steps
    ipar[_N.IP_SCHEME] = _N.SCHEMES[scheme]
    ipar[_N.IP_FARTHEST] = int(model.pursuer.feedback == "farthest")
    ipar[_N.IP_PERIOD] = p_steps
    ipar[_N.IP_QI] = qi
    ipar[_N.IP_RING] = qi + 3
    ipar[_N.IP_DELAYED] = int(delayed)
    ipar[_N.IP_HERD] = int(epsilon is not None)
    ipar[_N.IP_STORE] = int(keep)
    # results
    final = np.empty((m, n, 2))
    theta_f = np.empty(m)
    status = np.empty((m, n), dtype=np.int8)
    t_event = np.empty((m, n))
    t_escape = np.empty((m, n))
    last_bad = np.empty(m, dtype=np.int64)
    t_stop = np.empty(m)
    kappa = np.empty(m)
    leader = np.empty(m, dtype=np.int64)
    esc = np.empty(m)
    target = np.full((m, 2), np.nan)
    uv = np.empty((m, T, n, 2)) if keep else None
    theta = np.empty((m, T)) if keep else None
    indices = first_index + np.arange(m, dtype=np.int64)
    targets_cache: dict = {}
    t_start = time.perf_counter()
    with workers_context(workers), reporter(progress, total=m, unit="flock", desc="herdkit noisy flocks") as bar:
        for a in range(0, m, CHUNK):
            b = min(m, a + CHUNK)
            if make is None:
                X = np.ascontiguousarray(arr[a:b])
            else:
                X = np.empty((b - a, n, 2))
                for k in range(a, b):
                    fk = first if k == 0 else as_flock(make(first_index + k), name=f"flocks({first_index + k})")
                    if fk.shape[0] != n:
                        raise ValueError(f"`flocks` made flock {first_index + k} of {fk.shape[0]} evaders, flock "
                                         f"{first_index} of {n}; every flock must have the same number of evaders.")
                    X[k - a] = fk
            d0 = np.hypot(X[..., 0] - model.R, X[..., 1])
            if np.any(d0 <= delta):
                k, j = np.unravel_index(int(np.argmin(d0)), d0.shape)
                raise ValueError(
                    f"evader {j} of flock {first_index + a + k} at {X[k, j].tolist()} starts at the pursuer's start "
                    f"(R, 0) = ({model.R:g}, 0) (closer than collision_distance = {delta:g}), where the model is "
                    f"singular; move it away.")
            r = np.hypot(X[..., 0], X[..., 1])
            kappa[a:b] = r.max(axis=1)
            leader[a:b] = r.argmax(axis=1)
            for k in np.unique(kappa[a:b]):
                check_spiral_length(model, "flocks", float(k))
            esc[a:b] = model.default_escape_radius(kappa[a:b]) if esc_given is None else esc_given
            if epsilon is not None:
                for k in range(a, b):
                    target[k] = _target(model, float(kappa[k]), targets_cache)
            ker.run_flocks(X, kappa[a:b], leader[a:b], esc[a:b], flock_generators(seed, indices[a:b]), n_periods,
                           target[a:b], em.record,
                           fpar, ipar, out_steps, uv[a:b] if keep else np.zeros((1, 1, 1, 2)),
                           theta[a:b] if keep else np.zeros((1, 1)), final[a:b], theta_f[a:b], status[a:b],
                           t_event[a:b], t_escape[a:b], last_bad[a:b], t_stop[a:b])
            bar.update(b - a)
    t_out = np.arange(n_steps + 1, dtype=np.int64) * h if t_given is None else t_given
    herded = None
    if epsilon is not None:  # the step time after the last step outside ε (last_bad = n_steps: never herded)
        nxt = last_bad + 1
        herded = np.where(nxt <= n_steps, nxt * h, np.nan)
        herded[np.isnan(target[:, 0])] = np.nan
    return NoisyFlocksResult(
        params=params, model=model, disturbance=dist, scheme=scheme, dt=h, n_steps=n_steps, seed=seed, t=t_out,
        final_uv=final, final_theta=theta_f, status=status, t_event=t_event, t_escape=t_escape, herded_time=herded,
        target=None if epsilon is None else target, epsilon=epsilon, indices=indices, kappa=kappa,
        leader=leader, escape_radius=esc, t_stop=t_stop, uv=uv, theta=theta, seconds=time.perf_counter() - t_start,
        info={"stopped": int(np.sum(np.isfinite(t_stop))), "dt_requested": dt, "delay_steps": qd},
    )


def _target(model: Model, kappa: float, cache: dict) -> tuple[float, float]:
    """(u*, v*) of the common equilibrium for κ (NaN when the law has none)."""
    key = 0.0 if model.is_circle_law else kappa
    if key not in cache:
        from ..equilibria import common_equilibrium

        eq = common_equilibrium(model, None if model.is_circle_law else kappa)
        cache[key] = (math.nan, math.nan) if eq is None else (float(eq.u), float(eq.v))
    return cache[key]
