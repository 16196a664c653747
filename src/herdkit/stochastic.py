"""Noise and sensing delay on the reference path: stochastic and delayed simulation, the critical delay.

The disturbed model is :class:`herdkit.model.Disturbance`'s (evader noise σ_e, sampled
sensor noise σ_r, sensing delay τ); the drift is :meth:`herdkit.model.Model.field` with
its ``r0``/``r0_dot`` overrides, so every formula is the model's own.

* :func:`simulate_sde` — fixed-step Euler–Maruyama or Rößler's SRA1 (strong order 1.5
  for additive noise) in the frame turning with the pursuer.
* :func:`simulate_delayed` — the deterministic delay equation (σ_e = σ_r = 0, τ > 0) by
  the method of steps with SciPy's DOP853 and its dense output.
* :func:`critical_delay` — the delay τ_c at which the leader's stable equilibrium loses
  stability, from the characteristic equation of the linearised delay equation.
* :func:`stationary_covariance` — the linear-noise covariance about a stable equilibrium.
"""

from __future__ import annotations

import bisect
import math
from dataclasses import dataclass
from typing import Any, Callable, Sequence

import numpy as np
from numpy.typing import ArrayLike

from ._progress import Progress, check_progress, reporter
from ._validate import DEFAULT_SAMPLES, MAX_MEMORY, integer, output_times, positive, tolerances
from .model import Disturbance, Model, as_disturbance, as_model
from .params import (
    DEFAULT_KAPPA,
    HerdingParams,
    as_flock,
    check_collision_distance,
    check_spiral_length,
    kappa_of,
    leader_of,
)
from .simulate import check_phase, check_simulation_size, escape_bound, simulate
from .trajectory import Event, Status, Trajectory

__all__ = [
    "SCHEMES",
    "DEFAULT_SCHEME",
    "MAX_SDE_STEPS",
    "DEFAULT_SDE_MAX_STEPS",
    "MAX_INTERVALS",
    "simulate_sde",
    "simulate_delayed",
    "CriticalDelay",
    "critical_delay",
    "stationary_covariance",
    "brownian_increments",
    "three_point_increments",
]

Params = HerdingParams | Model

SCHEMES = ("euler-maruyama", "sra1", "weak2")
"""Fixed-step schemes of :func:`simulate_sde`."""

DEFAULT_SCHEME = "sra1"
"""The default scheme of every noisy path (:func:`simulate_sde`, the engine's noisy flocks, the robustness
study and the CLI). In the frame turning with the pursuer an evader far from it turns at −θ̇ about the
origin, and an Euler step of that rotation multiplies its radius by √(1 + θ̇²h²): e^{θ̇² h t / 2} over a run
(e² for ω = 2, h = 0.01, t = 100), an artefact of the scheme, not of the model. SRA1's two stages cut it to
e^{θ̇⁴ h³ t / 8} (the modulus of 1 + z + z²/2 is (1 + θ̇⁴h⁴/4)^{1/2} a step for z = iθ̇h), nothing at such steps."""

MAX_SDE_STEPS = 100_000_000
"""Largest t_final/dt of one :func:`simulate_sde` call (the random stream holds one sensor-noise normal per
sensor period of the whole run); the steps actually taken are bounded by its ``max_steps``."""

DEFAULT_SDE_MAX_STEPS = 10_000_000
"""Default step budget ``max_steps`` of :func:`simulate_sde` (about 25 minutes for a small flock at ~0.15 ms a
step, with a progress bar): a run that spends it ends with status MAX_STEPS, its samples kept."""

MAX_INTERVALS = 5_000
"""Most intervals [kτ, (k+1)τ] of one :func:`simulate_delayed` call: each is a solver start (a few ms for a
small flock), so t_final/τ above this is refused rather than run for minutes."""


# ---------------------------------------------------------------------------------------------- steppers

def brownian_increments(xi: np.ndarray, h: float) -> tuple[np.ndarray, np.ndarray]:
    """(ΔW, I_(1,0)) over a step h from standard normals ``xi`` of shape (2, ...).

    ΔW = √h ξ1 and I_(1,0) = ∫_t^{t+h} (W_s − W_t) ds = ½ h^{3/2} (ξ1 + ξ2/√3), the
    Gaussian pair with Var ΔW = h, Var I_(1,0) = h³/3, Cov = h²/2 (Kloeden & Platen,
    *Numerical Solution of Stochastic Differential Equations*, 1992, §10.4).
    """
    return math.sqrt(h) * xi[0], 0.5 * h**1.5 * (xi[0] + xi[1] / math.sqrt(3.0))


def _em_step(drift: Callable[[float, np.ndarray], np.ndarray], t: float, x: np.ndarray, h: float, sigma: Any,
             dW: np.ndarray, I10: np.ndarray | None = None, f0: np.ndarray | None = None) -> np.ndarray:
    """Euler–Maruyama for dX = f(t, X) dt + σ dW: X + f(t, X) h + σ ΔW (strong order 1 for additive noise)."""
    f0 = drift(t, x) if f0 is None else f0
    return x + h * f0 + sigma * dW


def _sra1_step(drift: Callable[[float, np.ndarray], np.ndarray], t: float, x: np.ndarray, h: float, sigma: Any,
               dW: np.ndarray, I10: np.ndarray, f0: np.ndarray | None = None) -> np.ndarray:
    """Rößler's SRA1 for additive noise dX = f(t, X) dt + σ dW (constant σ), strong order 1.5.

    A. Rößler, "Runge–Kutta methods for the strong approximation of solutions of
    stochastic differential equations", SIAM J. Numer. Anal. 48 (2010) 922–952, the
    scheme SRA1: c⁰ = (0, 3/4), A⁰₂₁ = 3/4, B⁰₂₁ = 3/2, α = (1/3, 2/3), β⁽¹⁾ = (1, 0),
    β⁽²⁾ = (−1, 1), c⁽¹⁾ = (1, 0). With σ constant the β⁽²⁾ terms cancel:

        H = X + ¾ h f(t, X) + (3/2) σ I_(1,0)/h,
        X' = X + h (⅓ f(t, X) + ⅔ f(t + ¾ h, H)) + σ ΔW.
    """
    f0 = drift(t, x) if f0 is None else f0
    stage = x + 0.75 * h * f0 + 1.5 * sigma * (I10 / h)
    f1 = drift(t + 0.75 * h, stage)
    return x + h * (f0 / 3.0 + 2.0 * f1 / 3.0) + sigma * dW


def _three_point_digits() -> np.ndarray:
    """(1296, 4) int8: the four three-point values (−1, 0, +1, in units of √(3h)) of each cell q = ⌊1296 u⌋.

    q = 216 d₁ + 36 d₂ + 6 d₃ + d₄ in base 6; digit 0 is −1, digit 1 is +1, the four others 0."""
    q = np.arange(1296)
    digits = np.stack([q // 216, q // 36 % 6, q // 6 % 6, q % 6], axis=-1)
    return ((digits == 1).astype(np.int8) - (digits == 0).astype(np.int8)).astype(np.int8)


THREE_POINT_DIGITS = _three_point_digits()
"""The table of :func:`three_point_increments` (read by the engine's compiled code as a constant)."""


def three_point_increments(u: Any, h: float) -> tuple[Any, Any, Any, Any]:
    """Four independent three-point increments ΔŴ from one uniform u ∈ [0, 1) (a NumPy array or a float).

    ΔŴ = ±√(3h) with probability 1/6 each and 0 with probability 2/3: mean 0, E ΔŴ² = h,
    E ΔŴ³ = 0, E ΔŴ⁴ = 3h², E ΔŴ⁵ = 0, the moments of a Gaussian ΔW that a weak order-2
    scheme needs (Kloeden & Platen, 1992, §14.2). The 6⁴ = 1296 outcomes of the four are the
    cells q = ⌊1296 u⌋ = 216 d₁ + 36 d₂ + 6 d₃ + d₄ (u on NumPy's grid of 2⁻⁵³, so each
    outcome's probability is exact to about 2⁻⁴²; q = 1296, which rounding can give for u
    within 2⁻⁵³ of 1, is the last cell); digit 0 is −√(3h), digit 1 is +√(3h), the four others
    0 (:data:`THREE_POINT_DIGITS`; the engine reads the same table at the same cell,
    :func:`three_point_cell`). A flock's evaders 2i and 2i + 1 take (d₁, d₂) and (d₃, d₄) of uniform i.
    """
    row = THREE_POINT_DIGITS[three_point_cell(np.asarray(u, dtype=float)).astype(np.int64)]
    a = math.sqrt(3.0 * h)
    return a * row[..., 0], a * row[..., 1], a * row[..., 2], a * row[..., 3]


def three_point_cell(u: Any) -> Any:
    """The row ⌊1296 u⌋ of :data:`THREE_POINT_DIGITS` for a uniform u ∈ [0, 1), as a float (array or scalar):
    the one formula of both paths (the engine compiles it)."""
    return np.minimum(np.floor(1296.0 * u), 1295.0)


def _weak2_step(drift: Callable[[float, np.ndarray], np.ndarray], t: float, x: np.ndarray, h: float, sigma: Any,
                dW: np.ndarray, I10: np.ndarray | None = None, f0: np.ndarray | None = None) -> np.ndarray:
    """The explicit weak order-2.0 scheme for additive noise (Kloeden & Platen, 1992, eq. (15.1.1)).

    With σ constant its noise terms reduce to σ ΔŴ, and it is the stochastic Heun method:

        Ῡ = X + h f(t, X) + σ ΔŴ,
        X' = X + ½ h (f(t, X) + f(t + h, Ῡ)) + σ ΔŴ,

    weak order 2 for a smooth drift with ΔŴ Gaussian or the three-point variable of
    :func:`three_point_increments` (which :func:`simulate_sde` draws). Its paths are no
    Brownian paths: the scheme is for expectations and probabilities (weak quantities),
    not for pathwise (strong) accuracy.
    """
    f0 = drift(t, x) if f0 is None else f0
    stage = x + h * f0 + sigma * dW
    return x + 0.5 * h * (f0 + drift(t + h, stage)) + sigma * dW


_STEPPERS = {"euler-maruyama": _em_step, "sra1": _sra1_step, "weak2": _weak2_step}
_STAGE_TIMES = {"euler-maruyama": (0.0,), "sra1": (0.0, 0.75), "weak2": (0.0, 1.0)}


def _check_scheme(scheme: Any) -> str:
    if scheme not in SCHEMES:
        raise ValueError(f"`scheme` must be one of {', '.join(SCHEMES)}, got {scheme!r}.")
    return scheme


def _check_seed(seed: Any) -> int:
    if seed is None:
        raise TypeError("`seed` is required for a noisy run (an integer >= 0), so that it can be repeated.")
    return integer("seed", seed, minimum=0)


# ---------------------------------------------------------------------------------------------- shared set-up

@dataclass
class _Setup:
    model: Model
    flock: np.ndarray
    t_final: float
    leader: int
    kappa: float
    delta: float
    bound: float
    rule: str


def _setup(params: Params, evaders: ArrayLike, t_final: Any, collision_distance: Any, escape_radius: Any) -> _Setup:
    """The checks :func:`herdkit.simulate` makes on the model, the flock and t_final (same rules, same sentences)."""
    model = as_model(params)
    flock = as_flock(evaders)
    if model.repulsion is not None:
        model.repulsion.check_flock(flock)
    t_final = positive("t_final", t_final)
    check_phase(model, t_final)
    delta = check_collision_distance(model, collision_distance)
    leader, kappa = leader_of(flock), kappa_of(flock)
    check_spiral_length(model, "evaders", kappa)
    d0 = np.hypot(flock[:, 0] - model.R, flock[:, 1])
    if np.any(d0 <= delta):
        i = int(np.argmin(d0))
        raise ValueError(
            f"evader {i} at {flock[i].tolist()} starts at the pursuer's start (R, 0) = ({model.R:g}, 0) "
            f"(closer than collision_distance = {delta:g}), where the model is singular; move it away."
        )
    bound, rule = escape_bound(model, flock, escape_radius)
    return _Setup(model, flock, t_final, leader, kappa, delta, bound, rule)


def _escape_message(s: _Setup, escapes: list[Event], tail: str) -> str:
    why = ("outside the pursuer's circle (r >= R), from where its drift carries it out for ever"
           if s.rule == "outside-circle" else f"beyond the escape radius {s.bound:g}")
    first = escapes[0]
    who = "the leader, " if first.evader == s.leader and not s.model.is_circle_law else ""
    return f"{len(escapes)} evader(s) escaped; first: evader {first.evader} ({who}at t = {first.t:g}) {why}; {tail}."


def _collision_message(s: _Setup, c: Event) -> str:
    return (f"Stopped at t = {c.t:g}: evader {c.evader} came within collision_distance = {s.delta:g} of the pursuer, "
            "where the model is singular.")


def _radial_rate(model: Model, pos: np.ndarray, vel: np.ndarray, leader: int) -> float:
    """The feedback evader's radial rate ṙ = (u u̇ + v v̇)/r from the field's velocities (0 at the target)."""
    radii = np.hypot(pos[:, 0], pos[:, 1])
    i = int(model.feedback_index(radii, leader))
    return float((pos[i, 0] * vel[i, 0] + pos[i, 1] * vel[i, 1]) / radii[i]) if radii[i] > 0.0 else 0.0


# ---------------------------------------------------------------------------------------------- simulate_sde

def _grid_indices(t_eval: Any, t_final: float, dt: float, n_steps: int) -> np.ndarray:
    """Step indices of the output times: each of ``t_eval`` must be a multiple of dt."""
    if t_eval is None:
        return np.unique(np.round(np.linspace(0.0, n_steps, min(DEFAULT_SAMPLES, n_steps + 1))).astype(np.int64))
    times = output_times(t_eval, t_final)
    idx = np.round(times / dt)
    if np.any(np.abs(idx * dt - times) > 1e-9 * max(dt, t_final)):
        bad = float(times[np.argmax(np.abs(idx * dt - times))])
        raise ValueError(f"`t_eval` holds {bad:g}, which is not a multiple of `dt` = {dt:g}; the fixed-step schemes "
                         f"output at the steps only, so give times on the grid k*dt.")
    return idx.astype(np.int64)


def simulate_sde(
    params: Params,
    evaders: ArrayLike,
    t_final: float,
    *,
    disturbance: Disturbance | dict | None = None,
    dt: float,
    scheme: str = DEFAULT_SCHEME,
    seed: int,
    index: int = 0,
    t_eval: ArrayLike | None = None,
    collision_distance: float | None = None,
    escape_radius: float | None = None,
    max_steps: int = DEFAULT_SDE_MAX_STEPS,
    progress: Progress = None,
) -> Trajectory:
    """Simulate the herding model with evader noise, sensor noise and a sensing delay, with a fixed step dt.

    The stochastic model is :class:`herdkit.model.Disturbance`'s. It is integrated in the
    frame turning with the pursuer, where the drift is :meth:`herdkit.model.Model.field`
    and the noise is again σ_e dW (a rotated Wiener process is one; the turning angle
    θ(t) has no quadratic variation, so there is no Itô correction). The state is the
    positions and θ; θ gets no noise.

    Parameters
    ----------
    params : HerdingParams or herdkit.model.Model
    evaders : array_like, shape (n, 2)
        Initial positions; the leader and κ as in :func:`herdkit.simulate`.
    t_final : float
        Final time, a multiple of ``dt``.
    disturbance : Disturbance or dict, optional
        σ_e, σ_r, τ and the sensor period. None, or σ_e = σ_r = τ = 0: the
        deterministic model, and the call **returns exactly**
        ``herdkit.simulate(params, evaders, t_final, t_eval=t_eval,
        collision_distance=collision_distance, escape_radius=escape_radius,
        progress=progress)`` (``dt``, ``scheme``, ``seed`` unused). σ_e = σ_r = 0 with
        τ > 0: returns exactly :func:`simulate_delayed` with the same arguments.
    dt : float
        The step (> 0). The sensor period must be a multiple of it; a delay must be 0
        or at least ``dt``.
    scheme : {"euler-maruyama", "sra1", "weak2"}
        Euler–Maruyama, X' = X + f h + σ ΔW: strong order 1 for additive noise (order ½
        in general; here the noise is additive), weak order 1. ``"sra1"``: Rößler's
        SRA1 (SIAM J. Numer. Anal. 48 (2010) 922–952; see :func:`_sra1_step`), two drift
        evaluations a step, strong order 1.5 and weak order 2 for additive noise with a
        smooth drift. Sensor noise makes the drift jump at every sample, so with
        σ_r > 0 either scheme is first order at best. The default is ``"sra1"``
        (:data:`DEFAULT_SCHEME`): in the turning frame an Euler–Maruyama step of an
        evader that merely turns with the frame (far from the pursuer) multiplies its
        radius by √(1 + θ̇²dt²), e^{θ̇² dt t / 2} over a run; SRA1 keeps it.
        ``"weak2"``: the explicit weak order-2 scheme for additive noise (stochastic
        Heun, :func:`_weak2_step`) with three-point increments: two drift evaluations
        a step like SRA1, and the same e^{θ̇⁴ dt³ t / 8} in the turning frame, but one
        uniform number per evader and step instead of four normals; weak order 2
        (means, probabilities, distributions), no pathwise accuracy. The Monte Carlo
        scheme: about twice as fast as SRA1 in the engine.
    seed, index : int
        The random stream is ``numpy.random.default_rng(numpy.random.SeedSequence([seed,
        index]))``; ``index`` (default 0) is the trajectory's number in a Monte Carlo
        study, so run i of a study uses stream i whatever the order of the runs. The
        stream is consumed in this order: first the sensor noise ν of every sensor
        period (``standard_normal(n_periods)``, only when σ_r > 0), then per step the
        evaders' normals, shape (n, 2) for Euler–Maruyama and (2, n, 2) for SRA1
        (ξ1, ξ2: ΔW = √h ξ1, I_(1,0) = ½ h^{3/2} (ξ1 + ξ2/√3)), or for ``"weak2"`` one
        uniform per two evaders (``random((n + 1) // 2)``, the four increments of
        evaders 2i and 2i + 1 from uniform i, :func:`three_point_increments`), drawn in
        blocks of steps (the same numbers for any block size).
    t_eval : array_like, optional
        Output times, multiples of ``dt`` in [0, t_final]; default up to 1001 of the steps,
        evenly spread, including 0 and t_final.
    collision_distance, escape_radius : float, optional
        As in :func:`herdkit.simulate`. An event is detected at the first step whose
        state is past the threshold, for a collision also when the chord between two
        steps' positions relative to the pursuer passes within the distance (a step can
        carry an evader past it); the event's time is that step's (no location between
        steps). Near the pursuer the drift is singular: take dt small against the time
        an evader needs to cross the collision distance.
        Under the circle law r ≥ R counts as escaped, the deterministic proof: the drift
        carries such an evader out for ever, but noise can bring it back (rarely for
        small σ_e); it is counted at its first crossing.
    max_steps : int
        Step budget of a noisy run (default :data:`DEFAULT_SDE_MAX_STEPS`), as
        :func:`herdkit.simulate`'s: a run that takes ``max_steps`` steps before t_final ends
        with status MAX_STEPS at the last step reached, its samples up to there kept (that
        step is the last sample). Unused by the deterministic and delay-only runs, which
        return the other functions' results. The working memory (the sensor-noise normals
        of the whole run, the delayed radius of every step up to the budget, the output
        samples) is estimated up front and a run above :data:`herdkit._validate.MAX_MEMORY`
        is refused with the estimate.
    progress : bool or callable, optional
        As in :func:`herdkit.simulate`.

    Returns
    -------
    Trajectory
        Statuses and events as in :func:`herdkit.simulate` (COMPLETED, ESCAPED,
        COLLIDED, MAX_STEPS, FAILED when the state stops being finite). ``info`` holds the scheme,
        dt, seed, index, the disturbance (``Disturbance.to_dict()``), the steps and the
        drift evaluations. The pursuer's radius is the one its law used (from the
        delayed, noisy measurement); ``path_length`` sums the chords between steps.

    Notes
    -----
    *Sensor noise* ν is drawn once per sensor period and held (sample and hold): the
    measurement at time s is r0(s) + σ_r ν_m, m = ⌊s / period⌋. *Delay:* the law uses the
    measurement of t − τ. The true feedback radius r0 (and, under a speed limit, its
    radial rate from the drift) is kept at every step; between steps (τ not a multiple of
    dt, or SRA1's stage at t + ¾ h) it is interpolated linearly (error O(dt²)), and the
    noise ν is that of the period holding t − τ. Before t = τ the law uses the
    measurement of t = 0 (history r0(s) = r0(0) for s ≤ 0, radial rate 0).

    Examples
    --------
    >>> import herdkit as hk
    >>> p = hk.HerdingParams(k=1.0, omega=2.0, R=2.0, k1=1.0)
    >>> tr = hk.simulate_sde(p, [[0.7071, 0.7071]], 20.0, disturbance=hk.Disturbance(noise=0.01), dt=0.01, seed=1)
    >>> tr.status.value, tr.info["scheme"], abs(float(tr.final_radii[0]) - 0.4458) < 0.05
    ('completed', 'sra1', True)
    """
    dist = as_disturbance(disturbance)
    scheme = _check_scheme(scheme)
    seed = _check_seed(seed)
    index = integer("index", index, minimum=0)
    dt = positive("dt", dt)
    max_steps = integer("max_steps", max_steps, minimum=1)
    if dist.is_deterministic:
        return simulate(params, evaders, t_final, t_eval=t_eval, collision_distance=collision_distance,
                        escape_radius=escape_radius, progress=progress)
    s = _setup(params, evaders, t_final, collision_distance, escape_radius)
    dist.check_run(s.t_final)
    if not dist.is_stochastic:
        return simulate_delayed(s.model, s.flock, s.t_final, delay=dist.delay, t_eval=t_eval,
                                collision_distance=collision_distance, escape_radius=escape_radius, progress=progress)
    check_progress(progress)
    model, flock, t_final = s.model, s.flock, s.t_final
    ratio = t_final / dt
    if ratio > MAX_SDE_STEPS:
        raise ValueError(f"`dt` = {dt:g} would take {ratio:.3g} steps to `t_final` = {t_final:g}, more than "
                         f"{MAX_SDE_STEPS:.0e}; give a larger `dt` or a shorter `t_final`.")
    n_steps, p_steps = dist.step_grid(t_final, dt)
    tau_steps = dist.delay / dt
    out_idx = _grid_indices(t_eval, t_final, dt, n_steps)
    n = flock.shape[0]
    check_simulation_size(n, out_idx.size, repulsion=model.repulsion is not None)
    leader, kappa = s.leader, s.kappa
    limited = model.pursuer.speed_limit is not None
    spiral = not model.is_circle_law
    delayed = dist.delay > 0.0
    sigma_r = dist.sensor_noise
    measure = spiral and (sigma_r > 0.0 or delayed)  # the law's r0 differs from the flock's own

    n_periods = n_steps // p_steps + 2
    k_normals = 1 if scheme == "euler-maruyama" else 2
    block = max(1, min(n_steps, 4096 // max(1, n)))
    steps_cap = min(n_steps, max_steps)
    n_buf = steps_cap + 2 if delayed else 1
    memory = (8 * n_periods * (sigma_r > 0.0) + 8 * n_buf * (2 if limited else 1) + out_idx.size * (16 * n + 40)
              + 8 * block * k_normals * 2 * n + 64 * (2 * n + 1) * 8)
    if memory > MAX_MEMORY:
        what = []
        if sigma_r > 0.0:
            what.append(f"{n_periods:.3g} sensor-noise samples over t_final/dt = {n_steps:.3g} steps")
        if delayed:
            what.append(f"the delayed radius at each of {steps_cap:.3g} steps")
        raise ValueError(f"simulate_sde would need about {memory / 1024**3:.3g} GiB ({' and '.join(what) or 'output'}), "
                         f"more than {MAX_MEMORY / 1024**3:g} GiB; give a larger `dt`, a shorter `t_final`"
                         f"{' or a smaller `max_steps`' if delayed else ''}.")

    rng = np.random.default_rng(np.random.SeedSequence([seed, index]))
    nu = rng.standard_normal(n_periods) if sigma_r > 0.0 else np.zeros(1)
    r0_buf = np.empty(n_buf)  # the true feedback radius at every step (read only under a delay)
    rate_buf = np.zeros(n_buf)  # its radial rate from the drift (for a speed limit under a delay)
    sigma = np.concatenate([np.full(2 * n, dist.noise), [0.0]])
    nfev = 0

    def noise_at(q: float) -> float:
        """σ_r ν of the sensor period holding step time q (in steps; q ≤ 0: the first)."""
        return sigma_r * nu[max(0, int(math.floor(q / p_steps + 1e-9)))] if sigma_r > 0.0 else 0.0

    def buffered(buf: np.ndarray, q: float, before: float) -> float:
        if q <= 0.0:
            return before
        k = int(math.floor(q))
        w = q - k
        return float(buf[k]) if w < 1e-9 else float((1.0 - w) * buf[k] + w * buf[k + 1])

    def law_inputs(q: float, pos: np.ndarray, step: int) -> tuple[Any, Any]:
        """(r0, r0_dot) the pursuer's law uses at step time q, in the step from ``step``, for the flock at ``pos``
        (None: the flock's own). Undelayed, the sensor sample is the one held over the step (a stage at its end,
        as weak2's, still uses it)."""
        if not measure:
            return None, None
        if not delayed:
            radii = np.hypot(pos[:, 0], pos[:, 1])
            return float(model.feedback_radius(radii, leader)) + noise_at(step), None
        qd = q - tau_steps
        r0 = buffered(r0_buf, qd, r0_buf[0]) + noise_at(qd)
        return r0, (buffered(rate_buf, qd, 0.0) if limited else None)

    def evaluate(q: float, X: np.ndarray, step: int):
        nonlocal nfev
        nfev += 1
        pos = X[: 2 * n].reshape(n, 2)
        r0, r0_dot = law_inputs(q, pos, step)
        return pos, model.field(pos, kappa, leader, r0=r0, r0_dot=r0_dot)

    step_index = [0]

    def drift(t: float, X: np.ndarray) -> np.ndarray:  # stage evaluations (t in time units)
        q = step_index[0] + (t - step_index[0] * dt) / dt
        _, (vel, _, _, rate) = evaluate(q, X, step_index[0])
        return np.concatenate([vel.ravel(), [float(rate)]])

    stepper = _STEPPERS[scheme]
    X = np.concatenate([flock.ravel(), [0.0]])
    out_pos = np.empty((out_idx.size, n, 2))
    out_theta = np.empty(out_idx.size)
    out_rp = np.empty(out_idx.size)
    out_len = np.empty(out_idx.size)
    escaped = np.zeros(n, dtype=bool)
    events: list[Event] = []
    status, stop_reason, message = Status.COMPLETED, "", ""
    length = 0.0
    prev_xp = None
    prev_rel = None
    j_out = 0
    last_k = 0
    normals = None

    def must_stop(i: int) -> bool:
        return model.stops_on_escape_of(i, leader)

    with np.errstate(over="ignore", invalid="ignore", divide="ignore"), reporter(
        progress, total=t_final, unit="t", desc="herdkit simulate_sde"
    ) as bar:
        radii0 = np.hypot(flock[:, 0], flock[:, 1])
        r0_buf[0] = float(model.feedback_radius(radii0, leader))
        for i in np.flatnonzero(radii0 >= s.bound):
            events.append(Event("escape", int(i), 0.0, s.rule))
            escaped[i] = True
        k = 0
        reported = 0.0
        while True:
            pos, (vel, rp, _, rate) = evaluate(float(k), X, k)
            rp = float(rp)
            theta = float(X[-1])
            xp = np.array([rp * math.cos(theta), rp * math.sin(theta)])
            finite = bool(np.all(np.isfinite(X)) and np.isfinite(rp) and np.all(np.isfinite(vel)))
            if not finite:
                status = Status.FAILED
                if k == 0:  # keep the start, so that the trajectory holds the state the drift failed at
                    out_idx = out_idx[:1].copy()
                    out_idx[0] = 0
                    out_pos[0], out_theta[0], out_rp[0], out_len[0] = flock, 0.0, math.nan, 0.0  # no finite pursuer
                    j_out = 1
                    message = ("The drift is not finite at t = 0 (the pursuer radius R e^(k1 (r0 - kappa)), with the "
                               "measured feedback radius r0, or the law's speed leaves double precision): nothing was "
                               "integrated; give smaller noise amplitudes.")
                else:
                    message = (f"The state stopped being finite after t = {last_k * dt:g} (the drift overflowed: the "
                               f"pursuer radius R e^(k1 (r0 - kappa)) or the law's speed left double precision).")
                break
            if prev_xp is not None:
                length += float(np.hypot(*(xp - prev_xp)))
            prev_xp = xp
            last_k = k
            if delayed and k > 0:
                radii = np.hypot(pos[:, 0], pos[:, 1])
                r0_buf[k] = float(model.feedback_radius(radii, leader))
            if limited and delayed:
                rate_buf[k] = _radial_rate(model, pos, vel, leader)
            stop = False
            rel = pos - np.array([rp, 0.0])  # from the pursuer, in the turning frame
            if k > 0:
                # closest approach on the chord between the steps' relative positions: a step can carry an
                # evader past the pursuer, where the model is singular
                seg = rel - prev_rel
                frac = np.clip(-np.sum(prev_rel * seg, axis=1) / np.maximum(np.sum(seg * seg, axis=1), 1e-300), 0, 1)
                d = np.hypot(*(prev_rel + frac[:, None] * seg).T)
                if float(np.min(d)) < s.delta:
                    events.append(Event("collision", int(np.argmin(d)), k * dt, "collision-distance"))
                    status, stop = Status.COLLIDED, True
                else:
                    radii = np.hypot(pos[:, 0], pos[:, 1])
                    for i in np.flatnonzero((radii >= s.bound) & ~escaped):
                        events.append(Event("escape", int(i), k * dt, s.rule))
                        escaped[i] = True
                        if must_stop(int(i)) and not stop:
                            stop, status, stop_reason = True, Status.ESCAPED, f"stopped at t = {k * dt:g}"
            elif any(must_stop(e.evader) for e in events):
                stop, status, stop_reason = True, Status.ESCAPED, "stopped at t = 0"
            if not stop and k == steps_cap < n_steps:  # the step budget is spent: keep this step as the last sample
                stop, status = True, Status.MAX_STEPS
            if (j_out < out_idx.size and out_idx[j_out] == k) or stop:
                if j_out == out_idx.size:  # a stop after the last output sample: keep it too
                    out_pos = np.concatenate([out_pos, out_pos[-1:]])
                    out_theta, out_rp, out_len = (np.append(a, 0.0) for a in (out_theta, out_rp, out_len))
                    out_idx = np.append(out_idx, k)
                out_idx[j_out] = k
                out_pos[j_out], out_theta[j_out], out_rp[j_out], out_len[j_out] = pos, theta, rp, length
                j_out += 1
            prev_rel = rel
            if stop or k == n_steps:
                break
            if scheme == "weak2":
                if normals is None or (k % block) == 0:
                    normals = rng.random((min(block, n_steps - k), (n + 1) // 2))
                dW = np.zeros(2 * n + 1)
                dW[: 2 * n] = np.stack(three_point_increments(normals[k % block], dt), axis=-1).ravel()[: 2 * n]
                I10 = None
            else:
                if normals is None or (k % block) == 0:
                    normals = rng.standard_normal((min(block, n_steps - k), k_normals, n, 2))
                xi = normals[k % block]
                xi2 = np.zeros((2, 2 * n + 1))
                xi2[0, : 2 * n] = xi[0].ravel()
                if k_normals == 2:
                    xi2[1, : 2 * n] = xi[1].ravel()
                dW, I10 = brownian_increments(xi2, dt)
            step_index[0] = k
            f0 = np.concatenate([vel.ravel(), [float(rate)]])
            X = stepper(drift, k * dt, X, dt, sigma, dW, I10, f0=f0)
            k += 1
            if k % 1000 == 0 or k == n_steps:
                bar.update(k * dt - reported)
                reported = k * dt

    m = j_out
    t_out = out_idx[:m] * dt
    uv = out_pos[:m]
    theta_out = out_theta[:m]
    c, sn = np.cos(theta_out)[:, None], np.sin(theta_out)[:, None]
    xy = np.stack([c * uv[..., 0] - sn * uv[..., 1], sn * uv[..., 0] + c * uv[..., 1]], axis=-1)
    pursuer = np.stack([out_rp[:m] * np.cos(theta_out), out_rp[:m] * np.sin(theta_out)], axis=-1)
    escapes = [e for e in events if e.kind == "escape"]
    if status is Status.COMPLETED and escapes:
        status = Status.ESCAPED
    if status is Status.COMPLETED:
        message = f"Reached t_final = {t_final:g}; no evader collided with the pursuer or escaped."
    elif status is Status.ESCAPED:
        message = _escape_message(s, escapes, stop_reason or f"the others were integrated to t_final = {t_final:g}")
    elif status is Status.COLLIDED:
        message = _collision_message(s, events[-1])
    elif status is Status.MAX_STEPS:
        message = (f"The step budget max_steps = {max_steps} ran out at t = {last_k * dt:g} of t_final = {t_final:g}; "
                   f"raise max_steps, give a larger dt or shorten t_final.")
    info = {
        "scheme": scheme,
        "dt": dt,
        "seed": seed,
        "index": index,
        "disturbance": dist.to_dict(),
        "frame": "uv",
        "steps": last_k,
        "max_steps": max_steps,
        "nfev": nfev,
        "collision_distance": s.delta,
        "escape_radius": s.bound,
        "escape_rule": s.rule,
    }
    return Trajectory(t=t_out, evaders=xy, pursuer=pursuer, path_length=out_len[:m], model=model, angle=theta_out,
                      kappa=kappa, leader=leader, status=status, message=message, events=tuple(events),
                      t_final=t_final, info=info)


# ---------------------------------------------------------------------------------------------- method of steps

@dataclass
class _Steps:
    """What :func:`_method_of_steps` returns: output samples, the pieces of dense output, how it ended."""

    t: np.ndarray
    y: np.ndarray
    pieces: list
    outcome: str  # "done", "stopped" (an event asked to stop), "failed"
    t_end: float
    message: str = ""
    nfev: int = 0


def _method_of_steps(rhs: Callable[[float, np.ndarray, Callable[[float], np.ndarray]], np.ndarray], y0: np.ndarray,
                     tau: float, t_final: float, grid: np.ndarray, *, rtol: float, atol: float,
                     events: Sequence[Callable[[float, np.ndarray], float]] = (),
                     on_event: Callable[[int, float, np.ndarray], bool] | None = None,
                     bar: Any = None) -> _Steps:
    """Solve y' = rhs(t, y, past) with the history y(s) = y0 for s ≤ 0 by the method of steps.

    ``past(s)`` is the solution at s ≤ t − τ: y0 for s ≤ 0, else the dense output of the
    piece holding s. The intervals [0, τ], [τ, 2τ], … are integrated one after the other
    with SciPy's DOP853 (``solve_ivp`` with dense output), so on each the delayed terms
    are smooth known functions and the solver never steps across a multiple of τ, where
    the solution's derivatives jump. ``events`` are terminal (``solve_ivp`` conventions,
    direction +1); ``on_event(j, t, y)`` returns True to stop, False to go on from there.
    Output at the ``grid`` times comes from the dense output.
    """
    from scipy.integrate import solve_ivp

    pieces: list[tuple[float, float, Any]] = []
    starts: list[float] = []

    def past(s: float) -> np.ndarray:
        if s <= 0.0 or not pieces:
            return y0
        i = max(0, bisect.bisect_right(starts, s) - 1)
        return pieces[i][2](min(s, pieces[i][1]))

    evs = []
    for e in events:
        def ev(t, y, e=e):
            return e(t, y)
        ev.terminal, ev.direction = True, 1.0
        evs.append(ev)
    ts: list[np.ndarray] = []
    ys: list[np.ndarray] = []
    t, y = 0.0, np.asarray(y0, dtype=float)
    if grid.size and grid[0] == 0.0:
        ts.append(grid[:1])
        ys.append(y[:, None])
        grid = grid[1:]
    nfev = 0
    while t < t_final:
        seg_end = min(t_final, (math.floor(t / tau * (1.0 + 1e-14)) + 1) * tau)
        if seg_end - t <= 1e-13 * max(1.0, t_final):
            seg_end = min(t_final, seg_end + tau)
        res = solve_ivp(lambda tt, yy: rhs(tt, yy, past), (t, seg_end), y, method="DOP853", rtol=rtol, atol=atol,
                        dense_output=True, events=evs or None)
        nfev += res.nfev
        if res.status == -1:
            t_last = float(res.t[-1])
            take = grid[grid <= t_last]
            if take.size:
                ts.append(take)
                ys.append(res.sol(take))
            return _Steps(np.concatenate(ts), np.concatenate(ys, axis=1), pieces, "failed", t_last, res.message, nfev)
        t_stop = float(res.t[-1])
        pieces.append((t, t_stop, res.sol))
        starts.append(t)
        take = grid[grid <= t_stop]
        grid = grid[take.size:]
        if take.size:
            ts.append(take)
            ys.append(res.sol(take))
        if bar is not None:
            bar.update(t_stop - t)
        if res.status == 1:
            j = min((k for k, te in enumerate(res.t_events) if te.size), key=lambda k: res.t_events[k][0])
            te, ye = float(res.t_events[j][0]), res.y_events[j][0]
            if on_event is not None and on_event(j, te, ye):
                ts.append(np.array([te]))
                ys.append(ye[:, None])
                return _Steps(np.concatenate(ts), np.concatenate(ys, axis=1), pieces, "stopped", te, "", nfev)
            t, y = te, ye
            continue
        t, y = seg_end, res.y[:, -1]
    return _Steps(np.concatenate(ts), np.concatenate(ys, axis=1), pieces, "done", t, "", nfev)


def simulate_delayed(
    params: Params,
    evaders: ArrayLike,
    t_final: float,
    *,
    delay: float,
    t_eval: ArrayLike | None = None,
    rtol: float = 1e-10,
    atol: float = 1e-12,
    collision_distance: float | None = None,
    escape_radius: float | None = None,
    progress: Progress = None,
) -> Trajectory:
    """Simulate the deterministic model with a sensing delay τ: the pursuer's law uses r0(t − τ).

    The delay equation of :class:`herdkit.model.Disturbance` (σ_e = σ_r = 0): in the frame
    turning with the pursuer, ẋ = F(x(t), r0(t − τ)) with F :meth:`herdkit.model.Model.field`
    given the ``r0`` override, and the history r0(s) = r0(0) for s ≤ 0 (under a speed
    limit, ṙ_p = k1 r_p × the feedback evader's radial rate at t − τ, itself taken from
    the drift at t − τ; 0 before t = τ).

    Solved by the method of steps: [0, τ], [τ, 2τ], … one after the other with SciPy's
    DOP853 with dense output; on each interval the delayed radius comes from the
    previous intervals' dense output, so the solution is as accurate as the tolerances
    (the derivative jumps at multiples of τ fall on interval ends). Collisions and
    escapes are located as :func:`herdkit.simulate` locates them (terminal events).

    Parameters
    ----------
    params, evaders, t_eval, collision_distance, escape_radius, progress
        As in :func:`herdkit.simulate`.
    t_final : float
        Final time, longer than ``delay``.
    delay : float
        τ > 0 (τ = 0 is :func:`herdkit.simulate`), with t_final/τ at most
        :data:`MAX_INTERVALS` intervals.
    rtol, atol : float
        DOP853's tolerances (defaults those of :func:`herdkit.simulate`).

    Returns
    -------
    Trajectory
        ``info`` holds ``delay``, the method, the tolerances, the number of intervals and
        the function evaluations. Under the circle law the delay changes nothing: the
        result equals :func:`herdkit.simulate`'s to the tolerances.
    """
    s = _setup(params, evaders, t_final, collision_distance, escape_radius)
    tau = positive("delay", delay)
    Disturbance(delay=tau).check_run(s.t_final)
    if s.t_final / tau > MAX_INTERVALS:
        raise ValueError(f"`delay` = {tau:g} would need {s.t_final / tau:.3g} intervals of the method of steps over "
                         f"`t_final` = {s.t_final:g} (at most {MAX_INTERVALS}); give a longer `delay` or a shorter "
                         f"`t_final`.")
    rtol, atol = tolerances(rtol, atol)
    check_progress(progress)
    model, flock, n = s.model, s.flock, s.flock.shape[0]
    grid = output_times(t_eval, s.t_final)
    check_simulation_size(n, grid.size, repulsion=model.repulsion is not None)
    leader, kappa = s.leader, s.kappa
    limited = model.pursuer.speed_limit is not None
    n_state = 2 * n + (2 if limited else 1)  # positions, path length[, angle]
    r00 = float(model.feedback_radius(np.hypot(flock[:, 0], flock[:, 1]), leader))

    def r0_at(y: np.ndarray) -> float:
        pos = y[: 2 * n].reshape(n, 2)
        return float(model.feedback_radius(np.hypot(pos[:, 0], pos[:, 1]), leader))

    def law_at(t: float, past) -> tuple[float, float | None]:
        """(r0(t − τ), its radial rate at t − τ) the law uses at t."""
        sd = t - tau
        if sd <= 0.0:
            return r00, (0.0 if limited else None)
        yd = past(sd)
        r0 = r0_at(yd)
        if not limited:
            return r0, None
        pos = yd[: 2 * n].reshape(n, 2)
        r0_dd, rate_dd = law_at(sd, past)
        vel = model.field(pos, kappa, leader, r0=r0_dd, r0_dot=rate_dd)[0]
        return r0, _radial_rate(model, pos, vel, leader)

    def pieces_of(t: float, y: np.ndarray, past):
        pos = y[: 2 * n].reshape(n, 2)
        r0, r0_dot = law_at(t, past)
        return pos, model.field(pos, kappa, leader, r0=r0, r0_dot=r0_dot)

    def rhs(t: float, y: np.ndarray, past) -> np.ndarray:
        _, (vel, rp, rp_dot, rate) = pieces_of(t, y, past)
        speed = math.hypot(float(rp_dot), float(rp) * float(rate))
        return np.concatenate([vel.ravel(), [speed, float(rate)] if limited else [speed]])

    state = {"past": None}
    escaped = np.zeros(n, dtype=bool)

    def distances(t: float, y: np.ndarray) -> np.ndarray:
        pos, (_, rp, _, _) = pieces_of(t, y, state["past"])
        return np.hypot(pos[:, 0] - float(rp), pos[:, 1])

    def collision(t: float, y: np.ndarray) -> float:
        return float(s.delta - np.min(distances(t, y)))

    def escape(t: float, y: np.ndarray) -> float:
        if escaped.all():
            return -1.0
        pos = y[: 2 * n].reshape(n, 2)
        return float(np.max(np.hypot(pos[:, 0], pos[:, 1])[~escaped]) - s.bound)

    events: list[Event] = []
    stop_reason = ""

    def on_event(j: int, te: float, ye: np.ndarray) -> bool:
        nonlocal stop_reason
        if j == 0:
            events.append(Event("collision", int(np.argmin(distances(te, ye))), te, "collision-distance"))
            return True
        pos = ye[: 2 * n].reshape(n, 2)
        r = np.where(escaped, -np.inf, np.hypot(pos[:, 0], pos[:, 1]))
        i = int(np.argmax(r))
        events.append(Event("escape", i, te, s.rule))
        escaped[i] = True
        if model.stops_on_escape_of(i, leader):
            stop_reason = f"stopped at t = {te:g}"
            return True
        return False

    radii0 = np.hypot(flock[:, 0], flock[:, 1])
    for i in np.flatnonzero(radii0 >= s.bound):
        events.append(Event("escape", int(i), 0.0, s.rule))
        escaped[i] = True
    y0 = np.concatenate([flock.ravel(), np.zeros(n_state - 2 * n)])

    def rhs_tracking(t, y, past):
        state["past"] = past
        return rhs(t, y, past)

    with np.errstate(over="ignore", invalid="ignore", divide="ignore"), reporter(
        progress, total=s.t_final, unit="t", desc="herdkit simulate_delayed"
    ) as bar:
        if any(model.stops_on_escape_of(e.evader, leader) for e in events):
            res = _Steps(np.array([0.0]), y0[:, None], [], "stopped", 0.0)
            stop_reason = "stopped at t = 0"
        else:
            res = _method_of_steps(rhs_tracking, y0, tau, s.t_final, grid, rtol=rtol, atol=atol,
                                   events=(collision, escape), on_event=on_event, bar=bar)
    t_all, y_all = res.t, res.y
    keep = np.concatenate([[True], np.diff(t_all) > 0])
    t_all, y_all = t_all[keep], y_all[:, keep]
    uv = y_all[: 2 * n].T.reshape(-1, n, 2)
    angle = y_all[2 * n + 1] if limited else model.omega * t_all
    c, sn = np.cos(angle)[:, None], np.sin(angle)[:, None]
    xy = np.stack([c * uv[..., 0] - sn * uv[..., 1], sn * uv[..., 0] + c * uv[..., 1]], axis=-1)

    def past_final(sd: float) -> np.ndarray:
        if sd <= 0.0 or not res.pieces:
            return y0
        starts = [p[0] for p in res.pieces]
        i = max(0, bisect.bisect_right(starts, sd) - 1)
        return res.pieces[i][2](min(sd, res.pieces[i][1]))

    rp_t = np.array([float(pieces_of(float(t), y_all[:, j], past_final)[1][1]) for j, t in enumerate(t_all)])
    pursuer = np.stack([rp_t * np.cos(angle), rp_t * np.sin(angle)], axis=-1)
    status = Status.COMPLETED
    message = ""
    if res.outcome == "failed" or not np.all(np.isfinite(pursuer)):
        status = Status.FAILED
        message = f"The integrator failed after t = {res.t_end:g}: {res.message or 'the state stopped being finite'}"
    escapes = [e for e in events if e.kind == "escape"]
    collided = any(e.kind == "collision" for e in events)
    if status is Status.COMPLETED:
        if collided:
            status, message = Status.COLLIDED, _collision_message(s, events[-1])
        elif escapes:
            status = Status.ESCAPED
            message = _escape_message(s, escapes, stop_reason or f"the others were integrated to t_final = "
                                                                 f"{s.t_final:g}")
        else:
            message = f"Reached t_final = {s.t_final:g}; no evader collided with the pursuer or escaped."
    info = {
        "delay": tau,
        "frame": "uv",
        "method": "DOP853, method of steps",
        "rtol": rtol,
        "atol": atol,
        "intervals": len(res.pieces),
        "nfev": res.nfev,
        "disturbance": Disturbance(delay=tau).to_dict(),
        "collision_distance": s.delta,
        "escape_radius": s.bound,
        "escape_rule": s.rule,
    }
    return Trajectory(t=t_all, evaders=xy, pursuer=pursuer, path_length=y_all[2 * n], model=model, angle=angle,
                      kappa=kappa, leader=leader, status=status, message=message, events=tuple(events),
                      t_final=s.t_final, info=info)


# ---------------------------------------------------------------------------------------------- linearisation

def _stable_equilibrium(model: Model, kappa: float, equilibrium: Any = None):
    """The leader's stable equilibrium for κ (the smallest stable one), or ``equilibrium`` if given (checked)."""
    from .equilibria import Equilibrium, equilibria
    from .stability import stability

    if equilibrium is not None:
        if not isinstance(equilibrium, Equilibrium):
            raise TypeError(f"`equilibrium` must be a herdkit Equilibrium (from herdkit.equilibria), got "
                            f"{type(equilibrium).__name__}.")
        return equilibrium
    eqs = equilibria(model, kappa)
    for eq in eqs:
        if stability(model, eq).kind == "stable":
            return eq
    raise ValueError(f"the leader has no stable equilibrium at `kappa` = {kappa:g} ({len(eqs)} equilibria, none "
                     f"stable); choose another kappa or law.")


def _delay_linearisation(model: Model, kappa: float, eq) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(A, b, c) of the leader's delayed closed loop at ``eq`` in the turning frame: x' = A x + b cᵀ x(t − τ).

    A = ∂F/∂x with the law's r0 held, b = ∂F/∂r0, c = ∇r0 = x*/r*, where F(x, r0) is
    :meth:`herdkit.model.Model.field` of the lone leader with the ``r0`` override; central
    differences with steps 10⁻⁵ r* (error O(10⁻¹⁰) relative).
    """
    x = np.array([eq.u, eq.v], dtype=float)
    r = float(np.hypot(*x))

    def F(point: np.ndarray, r0: float) -> np.ndarray:
        return model.field(point[None, :], kappa, 0, r0=r0)[0][0]

    h = 1e-5 * r
    A = np.empty((2, 2))
    for j in range(2):
        e = np.zeros(2)
        e[j] = h
        A[:, j] = (F(x + e, r) - F(x - e, r)) / (2.0 * h)
    b = (F(x, r + h) - F(x, r - h)) / (2.0 * h)
    return A, b, x / r


@dataclass(frozen=True)
class CriticalDelay:
    """The sensing delay at which the leader's stable equilibrium loses stability.

    Attributes
    ----------
    tau : float
        τ_c (inf when the equilibrium is stable for every delay).
    omega : float
        The crossing frequency ω_c: at τ_c the roots ±iω_c reach the imaginary axis (NaN if none).
    equilibrium : Equilibrium
        The leader's stable equilibrium the delay acts on.
    A, B : ndarray, shape (2, 2)
        The linearisation x' = A x(t) + B x(t − τ) in the turning frame (u, v); B has rank one.
    crossings : tuple of (float, float)
        Every (ω, τ) with ω > 0 at which a pair of roots is on the imaginary axis, τ the
        smallest positive delay of that ω.
    reason : str
        Why τ_c is infinite, else empty.
    method : str
    """

    tau: float
    omega: float
    equilibrium: Any
    A: np.ndarray
    B: np.ndarray
    crossings: tuple = ()
    reason: str = ""
    method: str = ""

    def to_dict(self) -> dict[str, Any]:
        num = lambda x: float(x) if math.isfinite(x) else None  # noqa: E731
        return {"tau": num(self.tau), "omega": num(self.omega), "equilibrium": self.equilibrium.to_dict(),
                "A": self.A.tolist(), "B": self.B.tolist(),
                "crossings": [[float(w), float(t)] for w, t in self.crossings], "reason": self.reason,
                "method": self.method}


_CRITICAL_METHOD = (
    "linearisation x' = A x(t) + b c^T x(t - tau) of the lone leader's field in the turning frame (central "
    "differences of Model.field with the r0 override), characteristic equation p0(l) + exp(-l tau) p1(l) = 0 with "
    "p0 = det(l I - A), p1 = -c^T adj(l I - A) b; crossings l = i w solve |p0(iw)| = |p1(iw)| (a quadratic in w^2), "
    "tau = (arg(-p1(iw)/p0(iw)) mod 2 pi)/w; tau_c the smallest."
)


def critical_delay(params: Params, kappa: float | None = None, *, equilibrium: Any = None) -> CriticalDelay:
    """The smallest sensing delay τ_c at which the leader's stable equilibrium loses stability.

    The leader alone feeds the pursuer its own radius, measured τ late. Linearised about
    its stable equilibrium x* in the frame turning with the pursuer,

        x'(t) = A x(t) + B x(t − τ),   B = b cᵀ (rank one),

    with A = ∂F/∂x at the law's r0 held, b = ∂F/∂r0 and c = ∇r0 = x*/r*, where F is
    :meth:`herdkit.model.Model.field` with the ``r0`` override (central differences).
    The characteristic equation det(λI − A − B e^{−λτ}) = 0 is, by the matrix
    determinant lemma, p0(λ) + e^{−λτ} p1(λ) = 0 with p0(λ) = det(λI − A) and
    p1(λ) = −cᵀ adj(λI − A) b (degree ≤ 1). At τ = 0 every root is in the left
    half-plane (the equilibrium is stable); roots move continuously with τ and can only
    enter the right half-plane through λ = iω, ω > 0 (λ = 0 is a root for no τ, as
    det(A + B) ≠ 0). There |p0(iω)| = |p1(iω)|, a quadratic in ω², and e^{−iωτ} =
    −p0(iω)/p1(iω), so τ = (arg(−p1(iω)/p0(iω)) mod 2π)/ω (+ 2πj/ω). τ_c is the smallest
    positive such τ over the crossings, ω_c its ω; with no crossing the equilibrium is
    stable for every delay (τ_c = ∞, with the reason).

    Parameters
    ----------
    params : HerdingParams or Model
        A model without a speed limit (with one the delayed radial rate enters the
        circling rate, a neutral-type term this linearisation does not cover).
    kappa : float, optional
        κ = r0(0); default :data:`herdkit.DEFAULT_KAPPA`. Ignored under the circle law.
    equilibrium : Equilibrium, optional
        Another equilibrium of the leader (default: its smallest stable one).

    Examples
    --------
    >>> import herdkit as hk
    >>> cd = hk.critical_delay(hk.HerdingParams(k=1.0, omega=2.0, R=2.0, k1=1.0), kappa=1.0)
    >>> cd.tau > 0, cd.omega > 0
    (True, True)
    >>> hk.critical_delay(hk.HerdingParams(k=1.0, omega=2.0, R=2.0, k1=0.0)).reason[:16]
    'the circle law i'
    """
    model = as_model(params)
    if model.pursuer.speed_limit is not None:
        raise ValueError("`params`: critical_delay covers pursuers without a speed limit (a limit makes the delayed "
                         "radial rate enter the circling rate); drop the speed limit.")
    kappa = DEFAULT_KAPPA if kappa is None else positive("kappa", kappa)
    eq = _stable_equilibrium(model, kappa, equilibrium)
    with np.errstate(over="raise", invalid="raise", divide="raise"):
        A, b, c = _delay_linearisation(model, kappa, eq)
    B = np.outer(b, c)
    lam0 = np.linalg.eigvals(A + B)
    if np.max(lam0.real) >= 0.0:
        raise ValueError(f"the equilibrium r = {eq.r:g} is not stable without delay (eigenvalues "
                         f"{np.round(lam0, 6).tolist()}); critical_delay needs a stable one.")
    if model.is_circle_law:
        return CriticalDelay(math.inf, math.nan, eq, A, B, (), "the circle law ignores the measurement: stable for "
                             "every delay.", _CRITICAL_METHOD)
    tr, det = float(np.trace(A)), float(np.linalg.det(A))
    adj_neg = np.array([[-A[1, 1], A[0, 1]], [A[1, 0], -A[0, 0]]])  # adj(-A); adj(λI − A) = λ I + adj(−A)
    q1, q0 = -float(c @ b), -float(c @ adj_neg @ b)
    z = np.roots([1.0, tr * tr - 2.0 * det - q1 * q1, det * det - q0 * q0])
    crossings = []
    for zz in z:
        if abs(zz.imag) > 1e-12 * max(1.0, abs(zz.real)) or zz.real <= 0.0:
            continue
        w = math.sqrt(zz.real)
        lam = 1j * w
        p0 = lam * lam - tr * lam + det
        p1 = q1 * lam + q0
        tau = (np.angle(-p1 / p0) % (2.0 * math.pi)) / w
        if tau == 0.0:
            tau = 2.0 * math.pi / w
        crossings.append((w, float(tau)))
    crossings.sort(key=lambda wt: wt[1])
    if not crossings:
        return CriticalDelay(math.inf, math.nan, eq, A, B, (), "no root reaches the imaginary axis "
                             "(|p0(iw)| > |p1(iw)| for every w): stable for every delay.", _CRITICAL_METHOD)
    w_c, tau_c = crossings[0]
    return CriticalDelay(tau_c, w_c, eq, A, B, tuple(crossings), "", _CRITICAL_METHOD)


def stationary_covariance(params: Params, kappa: float | None = None, *, noise: float,
                          equilibrium: Any = None) -> np.ndarray:
    """The linear-noise covariance Σ of the leader about its stable equilibrium under evader noise σ_e.

    For small σ_e the leader's deviation δx from its stable equilibrium x* (in the frame
    turning with the pursuer, coordinates (u, v)) is an Ornstein–Uhlenbeck process
    dδx = J δx dt + σ_e dW, J the Jacobian of its own closed loop
    (:func:`critical_delay`'s A + B: no delay, no sensor noise). Its stationary
    covariance solves J Σ + Σ Jᵀ + σ_e² I = 0 (``scipy.linalg.solve_continuous_lyapunov``).
    Under the circle law every evader is autonomous and has this Σ about r_s2.

    Parameters
    ----------
    params : HerdingParams or Model
    kappa : float, optional
        Default :data:`herdkit.DEFAULT_KAPPA` (ignored under the circle law).
    noise : float
        σ_e ≥ 0.
    equilibrium : Equilibrium, optional
        Default: the leader's smallest stable equilibrium.

    Returns
    -------
    ndarray, shape (2, 2)
        Σ in (u, v), the turning frame.
    """
    from scipy.linalg import solve_continuous_lyapunov

    from ._validate import nonnegative

    model = as_model(params)
    sigma = nonnegative("noise", noise)
    kappa = DEFAULT_KAPPA if kappa is None else positive("kappa", kappa)
    eq = _stable_equilibrium(model, kappa, equilibrium)
    A, b, c = _delay_linearisation(model, kappa, eq)
    J = A + np.outer(b, c)
    if np.max(np.linalg.eigvals(J).real) >= 0.0:
        raise ValueError(f"the equilibrium r = {eq.r:g} is not stable; the noise has no stationary covariance there.")
    return solve_continuous_lyapunov(J, -sigma * sigma * np.eye(2))
