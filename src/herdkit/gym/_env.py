"""The herding environment: its options, their checks and defaults, and the single-environment class.

:class:`HerdingConfig` holds every option of an environment, checked once and shared by
the single environment (:class:`HerdingEnv`) and the batched one
(:class:`herdkit.gym.HerdingVectorEnv`), so both follow the same rules with the same
messages.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from types import ModuleType
from typing import Any

import gymnasium
import numpy as np
from gymnasium import spaces

from .._validate import integer, nonnegative, positive
from ..model import DEFAULT_KAPPA, Model, as_flock, as_model

__all__ = [
    "HerdingEnv",
    "HerdingConfig",
    "REWARDS",
    "OUTCOMES",
    "DEFAULT_N_EVADERS",
    "DEFAULT_DT",
    "DEFAULT_MAX_STEPS",
    "DEFAULT_SUBSTEPS",
    "SPEED_FACTOR",
    "MAX_DISPLACEMENT",
    "MAX_PIECES",
    "MAX_EVADERS",
    "MAX_REPULSIVE_EVADERS",
]

DEFAULT_N_EVADERS = 10
"""Evaders of an environment when ``n_evaders`` is not given."""
DEFAULT_DT = 0.05
"""Time between two actions (the paper's example circles once in π time units: about 63 actions a turn)."""
DEFAULT_MAX_STEPS = 1000
"""Actions per episode before it is truncated (t = 50 at the default dt; the spiral baseline herds each of the
default environment's flocks of seeds 0-99 by t = 11.1)."""
DEFAULT_SUBSTEPS = 4
"""RK4 substeps per action."""
SPEED_FACTOR = 2.0
"""Without a speed limit in the model, the action bound is SPEED_FACTOR · ω R: twice the speed of the paper's
pursuer circling at its starting radius R (the spiral law of the default flock needs about 4.7 = 0.59 · 2 ω R)."""
MAX_DISPLACEMENT = 0.1
"""η: no RK4 piece moves an evader by more than η times its distance to the pursuer (or to its nearest
interacting evader) plus the pursuer's own travel; substeps are cut finer where they would."""
MAX_SCALE = 1e150
"""Largest ``escape_radius`` and ``max_speed``: the step squares distances and speeds, which must stay finite."""
MAX_PIECES = 100_000
"""RK4 pieces one action may take before its step is given up (outcome ``"failed"``)."""
MAX_EVADERS = 100_000
"""Largest ``n_evaders`` (one step costs O(n) without repulsion)."""
MAX_REPULSIVE_EVADERS = 2000
"""Largest ``n_evaders`` under evader–evader repulsion (exact pairwise sums: O(n²) per evaluation)."""

REWARDS = ("farthest", "mean")
"""The reward's measure of the flock: the farthest evader's distance to the target, or the mean distance."""
OUTCOMES = ("running", "herded", "collided", "escaped", "out_of_bounds", "failed", "time_limit")
"""``info["outcome"]`` of a step (see :class:`HerdingEnv`)."""

@dataclass(frozen=True)
class HerdingConfig:
    """The checked options of a herding environment (see :class:`HerdingEnv` for their meaning)."""

    model: Model
    n_evaders: int
    dt: float
    max_steps: int
    max_speed: float
    spawn_radius: float
    tolerance: float
    collision_distance: float
    collision_penalty: float
    escape_radius: float
    reward: str
    substeps: int
    kernels: ModuleType = field(repr=False, compare=False)
    record: np.ndarray = field(repr=False, compare=False)
    cfg: np.ndarray = field(repr=False, compare=False)
    icfg: np.ndarray = field(repr=False, compare=False)

    @classmethod
    def build(cls, model: Any = None, n_evaders: Any = DEFAULT_N_EVADERS, dt: Any = DEFAULT_DT,
              max_steps: Any = DEFAULT_MAX_STEPS, max_speed: Any = None, spawn_radius: Any = None,
              tolerance: Any = None, collision_distance: Any = None, collision_penalty: Any = None,
              escape_radius: Any = None, reward: Any = "farthest", substeps: Any = DEFAULT_SUBSTEPS
              ) -> "HerdingConfig":
        """Check every option (one sentence naming it for anything invalid) and fill in the defaults."""
        model = Model() if model is None else as_model(model, name="model")
        R = model.R
        n = integer("n_evaders", n_evaders, minimum=1, maximum=MAX_EVADERS, what=" (the evaders of the flock)")
        dt = positive("dt", dt)
        max_steps = integer("max_steps", max_steps, minimum=1)
        substeps = integer("substeps", substeps, minimum=1, maximum=1000)
        if max_speed is None:
            limit = model.pursuer.speed_limit
            max_speed = limit if limit is not None else SPEED_FACTOR * model.omega * R
        max_speed = positive("max_speed", max_speed)
        spawn = DEFAULT_KAPPA if spawn_radius is None else positive("spawn_radius", spawn_radius)
        if spawn >= R:
            raise ValueError(f"`spawn_radius` = {spawn:g} must be smaller than the pursuer's starting radius R = "
                             f"{R:g} (it starts at (R, 0)); give a smaller `spawn_radius`.")
        tol = 0.5 * spawn if tolerance is None else positive("tolerance", tolerance)
        if tol >= spawn:
            raise ValueError(f"`tolerance` = {tol:g} must be smaller than `spawn_radius` = {spawn:g}, or every "
                             f"flock could start herded; give a smaller `tolerance`.")
        if collision_distance is None:
            delta = model.default_collision_distance()
        else:
            delta = positive("collision_distance", collision_distance)
        if delta >= R - spawn:  # the default δ too: a random flock could start collided
            raise ValueError(f"`collision_distance` = {delta:g} must be smaller than R - `spawn_radius` = "
                             f"{R - spawn:g}, the least distance between the pursuer's start and the flock; give a "
                             f"smaller `spawn_radius` or `collision_distance`.")
        penalty = 10.0 * spawn if collision_penalty is None else nonnegative("collision_penalty", collision_penalty)
        esc = model.default_escape_radius(spawn) if escape_radius is None else positive("escape_radius", escape_radius)
        if esc <= R:
            raise ValueError(f"`escape_radius` = {esc:g} must exceed the pursuer's starting radius R = {R:g} (and "
                             f"`spawn_radius`).")
        # the step works with squared distances and speeds: beyond 1e150 they overflow and every step would fail
        if esc > MAX_SCALE:
            raise ValueError(f"`escape_radius` = {esc:g} is beyond the {MAX_SCALE:g} whose squares the environment's "
                             f"step resolves (its default is 10 max(R, `spawn_radius`)); give a smaller "
                             f"`escape_radius` or a model with a smaller R.")
        if max_speed > MAX_SCALE:
            raise ValueError(f"`max_speed` = {max_speed:g} is beyond the {MAX_SCALE:g} whose squares the environment's "
                             f"step resolves; give a smaller `max_speed`.")
        if dt * max_speed >= esc:
            raise ValueError(f"`dt` * `max_speed` = {dt * max_speed:g} must be smaller than `escape_radius` = {esc:g} "
                             f"(one action may not carry the pursuer out of the region); give a smaller `dt`.")
        if max_steps * dt > 1e12:
            raise ValueError(f"`max_steps` * `dt` = {max_steps * dt:g} is beyond the time double precision resolves "
                             f"for the pursuer's angle (at most 1e12); give fewer `max_steps` or a smaller `dt`.")
        if reward not in REWARDS:
            raise ValueError(f"`reward` must be one of {', '.join(map(repr, REWARDS))}, got {reward!r}.")
        if model.repulsion is not None and n > MAX_REPULSIVE_EVADERS:
            raise ValueError(f"`n_evaders` = {n} is more than {MAX_REPULSIVE_EVADERS} under repulsion (the environment "
                             f"sums every pair, O(n^2) per evaluation); give fewer evaders.")
        kernels = kernels_for(model)
        from ..engine import _kernels as EK
        from ..engine.batch import engine_model

        record = engine_model(model, EK.MODE_FIXED, rp_fixed=R).record
        cfg = np.zeros(kernels.CFG_SIZE)
        cfg[kernels.C_DT] = dt
        cfg[kernels.C_ETA] = MAX_DISPLACEMENT
        cfg[kernels.C_DELTA2] = delta * delta
        if model.repulsion is not None:
            rep = model.repulsion
            cfg[kernels.C_KE], cfg[kernels.C_Q], cfg[kernels.C_CUTOFF] = rep.k_e, rep.q, rep.cutoff
            cfg[kernels.C_REP] = 1.0
        icfg = np.zeros(kernels.ICFG_SIZE, dtype=np.int64)
        icfg[kernels.I_SUBSTEPS] = substeps
        icfg[kernels.I_MAX_PIECES] = MAX_PIECES
        return cls(model, n, dt, max_steps, max_speed, spawn, tol, delta, penalty, esc, reward, substeps,
                   kernels, record, cfg, icfg)

    def __reduce__(self) -> tuple:
        # rebuilt from its options where it is unpickled (the compiled kernels module does not pickle)
        return (HerdingConfig.build, (self.model, self.n_evaders, self.dt, self.max_steps, self.max_speed,
                                      self.spawn_radius, self.tolerance, self.collision_distance,
                                      self.collision_penalty, self.escape_radius, self.reward, self.substeps))

    @property
    def observation_size(self) -> int:
        """2n + 4: the evaders' positions, the pursuer's position and velocity."""
        return 2 * self.n_evaders + 4

    def observation_space(self) -> spaces.Box:
        return spaces.Box(-np.inf, np.inf, shape=(self.observation_size,), dtype=np.float64)

    def action_space(self) -> spaces.Box:
        return spaces.Box(-self.max_speed, self.max_speed, shape=(2,), dtype=np.float64)

    def pursuer_start(self) -> np.ndarray:
        """(R, 0): where the paper's pursuer starts."""
        return np.array([self.model.R, 0.0])

    def sample_flock(self, rng: np.random.Generator) -> np.ndarray:
        """n evaders uniform in the disc of ``spawn_radius`` about the target."""
        r = self.spawn_radius * np.sqrt(rng.random(self.n_evaders))
        phi = 2.0 * np.pi * rng.random(self.n_evaders)
        return np.stack([r * np.cos(phi), r * np.sin(phi)], axis=-1)

    def check_flock(self, evaders: Any, name: str = "evaders") -> np.ndarray:
        """A flock given in ``reset(options={"evaders": ...})``, checked against this environment."""
        flock = as_flock(evaders, name=name)
        if flock.shape[0] != self.n_evaders:
            raise ValueError(f"`{name}` holds {flock.shape[0]} evaders but the environment has `n_evaders` = "
                             f"{self.n_evaders} (its observation has {self.observation_size} = 2 n + 4 entries); "
                             f"give {self.n_evaders} positions or make the environment with n_evaders="
                             f"{flock.shape[0]}.")
        radii = np.hypot(flock[:, 0], flock[:, 1])
        if radii.max() >= self.escape_radius:
            i = int(np.argmax(radii))
            raise ValueError(f"evader {i} of `{name}` starts at radius {radii[i]:g}, at or beyond `escape_radius` = "
                             f"{self.escape_radius:g}; move it inwards or give a larger `escape_radius`.")
        d = np.hypot(flock[:, 0] - self.model.R, flock[:, 1])
        if d.min() <= self.collision_distance:
            i = int(np.argmin(d))
            raise ValueError(f"evader {i} of `{name}` starts {d[i]:g} from the pursuer at (R, 0), within "
                             f"`collision_distance` = {self.collision_distance:g}; move it away.")
        if self.model.repulsion is not None:
            self.model.repulsion.check_flock(flock, name)
        return flock

    def check_action(self, action: Any, name: str = "action") -> np.ndarray:
        """``action`` as a float array of shape (2,) inside the action space; one sentence otherwise."""
        try:
            a = np.asarray(action, dtype=np.float64)
        except (TypeError, ValueError):
            raise TypeError(f"`{name}` must be the pursuer's velocity (v_x, v_y), an array of 2 numbers.") from None
        if a.shape != (2,):
            raise ValueError(f"`{name}` must have shape (2,) (the pursuer's velocity), got shape {a.shape}.")
        if not np.all(np.isfinite(a)):
            raise ValueError(f"`{name}` = {a.tolist()} must be finite (the pursuer's velocity); clipping does not "
                             f"repair a NaN or infinite action, so check what produced it.")
        v = self.max_speed
        if not (abs(a[0]) <= v and abs(a[1]) <= v):
            raise ValueError(f"`{name}` = {a.tolist()} lies outside the action space [-{v:g}, {v:g}]^2 (`max_speed`); "
                             f"clip it first, for example with gymnasium.wrappers.ClipAction.")
        return a

    def outcome(self, status: int, farthest: float, pursuer: np.ndarray, steps: int) -> str:
        """The outcome of a step (see :class:`HerdingEnv`), in the order the rules are checked."""
        K = self.kernels
        if status == K.COLLIDED:
            return "collided"
        if status == K.FAILED:
            return "failed"
        if farthest <= self.tolerance:
            return "herded"
        if farthest >= self.escape_radius:
            return "escaped"
        if math.hypot(pursuer[0], pursuer[1]) >= self.escape_radius:
            return "out_of_bounds"
        if steps >= self.max_steps:
            return "time_limit"
        return "running"


    def outcome_codes(self, status: np.ndarray, farthest: np.ndarray, pursuer: np.ndarray, steps: np.ndarray
                      ) -> np.ndarray:
        """:meth:`outcome` for a batch, as indices into :data:`OUTCOMES` (the rules applied from the last to the
        first, so that the first that holds wins)."""
        K = self.kernels
        codes = np.zeros(status.shape, dtype=np.int64)
        codes[steps >= self.max_steps] = OUTCOMES.index("time_limit")
        codes[np.hypot(pursuer[:, 0], pursuer[:, 1]) >= self.escape_radius] = OUTCOMES.index("out_of_bounds")
        codes[farthest >= self.escape_radius] = OUTCOMES.index("escaped")
        codes[farthest <= self.tolerance] = OUTCOMES.index("herded")
        codes[status == K.FAILED] = OUTCOMES.index("failed")
        codes[status == K.COLLIDED] = OUTCOMES.index("collided")
        return codes


# terminated (part of the task) or truncated (outside it) for each outcome
TERMINAL = {"herded", "collided"}
TRUNCATING = {"escaped", "out_of_bounds", "failed", "time_limit"}


class HerdingEnv(gymnasium.Env):
    """One pursuer herds n evaders to a target: a Gymnasium environment (``herdkit/Herding-v0``).

    The target is the origin. Each evader flees the pursuer by the model's evader law
    (the paper's k/d², eq. (1), by default; with the model's evader–evader repulsion if
    it has one); the pursuer is the agent, and its velocity is the action. Between two
    actions (every ``dt``) the pursuer moves at the commanded constant velocity and the
    evaders are integrated by RK4 (``substeps`` per action, cut finer where an evader
    would move by more than :data:`MAX_DISPLACEMENT` of its distance to the pursuer;
    :mod:`herdkit.gym._kernels`, compiled with Numba from the model's formulas).

    Parameters
    ----------
    model : herdkit.model.Model or HerdingParams, optional
        The physics (default ``Model()``: the paper's worked example k = 1, ω = 2, R = 2,
        k1 = 1). Its evader law and repulsion move the evaders; any law works,
        including a :class:`~herdkit.model.CustomLaw` (compiled on first use, not
        cached). The pursuer's parameters are used for its start (R, 0), the defaults
        below and the baseline :class:`~herdkit.gym.SpiralPolicy`; its feedback and
        the law's own motion do not apply (the agent moves the pursuer).
    n_evaders : int
        Evaders n (default 10), at most :data:`MAX_EVADERS` (:data:`MAX_REPULSIVE_EVADERS` under
        repulsion).
    dt : float
        Time between actions (default 0.05).
    max_steps : int
        Actions per episode before it is truncated (default 1000).
    max_speed : float, optional
        The action bound v: each velocity component lies in [−v, v]. Default the
        model's pursuer speed limit, or 2 ω R without one (8 for the paper's example).
        The box bounds the components, not the speed: a diagonal action moves the
        pursuer at up to √2 v, beyond a model's speed limit v (give
        ``max_speed=limit / 2**0.5`` to keep every action within it).
    spawn_radius : float, optional
        Evaders start uniform in the disc of this radius about the target (default
        κ = 1, :data:`herdkit.params.DEFAULT_KAPPA`); below R.
    tolerance : float, optional
        ε: the flock is herded when every evader is within ε of the target (default
        ``spawn_radius / 2``; the paper's law brings the example's flock onto its
        limit circle r* = 0.4458 for κ = 1).
    collision_distance : float, optional
        δ: an evader nearer the pursuer has collided (default the model's, 10⁻³ R).
    collision_penalty : float, optional
        Subtracted from the reward of a colliding step (default 10 · ``spawn_radius``,
        ten times the most progress a whole episode can earn).
    escape_radius : float, optional
        The region's radius: an evader (or the pursuer) reaching it truncates the
        episode (default the model's, 10 · max(R, ``spawn_radius``)).
    reward : {"farthest", "mean"}
        The herding progress rewarded: the decrease, over the step, of the farthest
        evader's distance to the target (default) or of the mean distance.
    substeps : int
        RK4 substeps per action (default 4).

    Notes
    -----
    Observation: a float64 vector of 2n + 4 entries,
    (x_0, y_0, …, x_{n−1}, y_{n−1}, x_p, y_p, v_x, v_y): every evader's position
    relative to the target, the pursuer's position and its velocity (the last action;
    0 after a reset). Action: the pursuer's velocity (v_x, v_y) in [−v, v]²; an action
    outside is refused (ValueError), not clipped.

    Reward of a step: D(t) − D(t + dt), with D the farthest evader's distance to the
    target (``reward="farthest"``) or the mean distance (``"mean"``), minus
    ``collision_penalty`` if an evader collided. An episode's rewards add up to
    D(0) − D(end) (less the penalty).

    Termination and truncation, checked after each step in this order
    (``info["outcome"]``):

    * ``"collided"``: an evader came within δ of the pursuer — terminated, penalty;
    * ``"failed"``: the step could not be integrated (:data:`MAX_PIECES` RK4 pieces
      spent, or the state left double precision) — truncated;
    * ``"herded"``: every evader is within ε of the target — terminated;
    * ``"escaped"``: an evader reached ``escape_radius`` — truncated;
    * ``"out_of_bounds"``: the pursuer reached ``escape_radius`` — truncated;
    * ``"time_limit"``: ``max_steps`` actions taken — truncated;
    * ``"running"`` otherwise.

    ``reset(seed=..., options={"evaders": flock})`` starts from a given flock of shape
    (n, 2) instead of a random one. The attributes ``kappa`` (κ, the flock's initial
    largest radius), ``leader`` (the evader that had it) and ``time`` describe the
    episode; the baseline policy reads them.
    """

    metadata = {"render_modes": []}

    def __init__(self, model: Any = None, *, n_evaders: int = DEFAULT_N_EVADERS, dt: float = DEFAULT_DT,
                 max_steps: int = DEFAULT_MAX_STEPS, max_speed: float | None = None,
                 spawn_radius: float | None = None, tolerance: float | None = None,
                 collision_distance: float | None = None, collision_penalty: float | None = None,
                 escape_radius: float | None = None, reward: str = "farthest", substeps: int = DEFAULT_SUBSTEPS,
                 render_mode: None = None) -> None:
        if render_mode is not None:
            raise ValueError(f"`render_mode` must be None (this environment does not render), got {render_mode!r}.")
        self.config = HerdingConfig.build(model, n_evaders, dt, max_steps, max_speed, spawn_radius, tolerance,
                                          collision_distance, collision_penalty, escape_radius, reward, substeps)
        c = self.config
        self.render_mode = None
        self.observation_space = c.observation_space()
        self.action_space = c.action_space()
        n = c.n_evaders
        self._y = np.zeros((n, 2))
        self._p = c.pursuer_start()
        self._a = np.zeros(2)
        self._w = c.kernels.work_arrays(n)
        self._res = np.zeros(c.kernels.RES_SIZE)
        self._obs = np.zeros(c.observation_size)
        self._measure_index = c.kernels.R_FARTHEST if c.reward == "farthest" else c.kernels.R_MEAN
        self._measure = math.nan
        self._steps = 0
        self._done = True
        self.kappa = math.nan
        self.leader = 0
        self.time = 0.0

    @property
    def model(self) -> Model:
        return self.config.model

    @property
    def evaders(self) -> np.ndarray:
        """The evaders' positions now, shape (n, 2) (a copy)."""
        return self._y.copy()

    @property
    def pursuer(self) -> np.ndarray:
        """The pursuer's position now, shape (2,) (a copy)."""
        return self._p.copy()

    def reset(self, *, seed: int | None = None, options: dict | None = None) -> tuple[np.ndarray, dict]:
        """Start an episode: a random flock (seeded by ``seed``) or ``options["evaders"]``, the pursuer at (R, 0).

        Returns the first observation and an info dict (``outcome``, ``farthest``,
        ``mean_radius``, ``time``, ``kappa``).
        """
        super().reset(seed=seed)
        c = self.config
        flock = _options_flock(c, options)
        self._y[:] = c.sample_flock(self.np_random) if flock is None else flock
        self._p[:] = c.pursuer_start()
        self._a[:] = 0.0
        self._steps = 0
        self._done = False
        self.time = 0.0
        radii = np.hypot(self._y[:, 0], self._y[:, 1])
        self.kappa = float(radii.max())
        self.leader = int(np.argmax(radii))
        self._measure = self.kappa if c.reward == "farthest" else float(radii.mean())
        c.kernels.write_observation(self._y, self._p, self._a, self._obs)
        info = {"outcome": "running", "farthest": self.kappa, "mean_radius": float(radii.mean()), "time": 0.0,
                "kappa": self.kappa}
        return self._obs.copy(), info

    def step(self, action: Any) -> tuple[np.ndarray, float, bool, bool, dict]:
        """Move the pursuer at velocity ``action`` for ``dt`` and the evaders with it.

        Returns (observation, reward, terminated, truncated, info) as described in the
        class's notes; ``info["outcome"]`` says why an episode ended.
        """
        if self._done:
            raise gymnasium.error.ResetNeeded("the episode has ended; call `reset` before `step`.")
        c = self.config
        K = c.kernels
        self._a[:] = c.check_action(action)
        res = self._res
        K.step_one(self._y, self._p, self._a, c.record, c.cfg, c.icfg, self._w, res, self._obs)
        self._steps += 1
        elapsed = res[K.R_ELAPSED]
        self.time = self._steps * c.dt if elapsed == c.dt else (self._steps - 1) * c.dt + elapsed
        status = int(res[K.R_STATUS])
        measure = float(res[self._measure_index])
        reward = self._measure - measure
        self._measure = measure
        farthest = float(res[K.R_FARTHEST])
        outcome = c.outcome(status, farthest, self._p, self._steps)
        if outcome == "collided":
            reward -= c.collision_penalty
        terminated = outcome in TERMINAL
        truncated = outcome in TRUNCATING
        self._done = terminated or truncated
        info = {"outcome": outcome, "farthest": farthest, "mean_radius": float(res[K.R_MEAN]), "time": self.time,
                "kappa": self.kappa}
        return self._obs.copy(), float(reward), terminated, truncated, info


def _options_flock(c: HerdingConfig, options: dict | None) -> np.ndarray | None:
    """The flock of ``reset(options=...)``, or None for a random one."""
    if options is None:
        return None
    if not isinstance(options, dict):
        raise TypeError(f"`options` must be a dict (such as {{'evaders': flock}}) or None, got {type(options).__name__}.")
    unknown = set(options) - {"evaders"}
    if unknown:
        raise ValueError(f"unknown reset option {sorted(map(str, unknown))[0]!r}; the only option is 'evaders' "
                         f"(a flock of shape (n, 2)).")
    if options.get("evaders") is None:
        return None
    return c.check_flock(options["evaders"])


# --------------------------------------------------------------------------- kernels per evader law

def kernels_for(model: Model) -> ModuleType:
    """The environment's kernels for ``model``'s law: the built-in module, or for a custom law its source executed
    again with the engine's kernels instance of that law (:func:`herdkit.engine._instances.bound_to_law`)."""
    from ..engine._instances import bound_to_law
    from . import _kernels

    return bound_to_law(_kernels, model)
