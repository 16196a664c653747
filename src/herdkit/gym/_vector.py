"""The batched environment: many herding environments stepped by one compiled call.

:class:`HerdingVectorEnv` is what ``gymnasium.make_vec("herdkit/Herding-v0", num_envs=N,
vectorization_mode="vector_entry_point")`` returns. It behaves exactly as Gymnasium's
``SyncVectorEnv`` of N :class:`~herdkit.gym.HerdingEnv` (same seeds, same episodes,
the same next-step autoreset), but keeps every flock in one array and moves them all
in one Numba call (serially, one environment after another, on the calling thread).
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from gymnasium.utils import seeding
from gymnasium.vector import AutoresetMode, VectorEnv
from gymnasium.vector.utils import batch_space

from .._validate import integer
from ._env import (
    DEFAULT_DT,
    DEFAULT_MAX_STEPS,
    DEFAULT_N_EVADERS,
    DEFAULT_SUBSTEPS,
    OUTCOMES,
    TERMINAL,
    TRUNCATING,
    HerdingConfig,
)

__all__ = ["HerdingVectorEnv", "MAX_ENVS"]

_OUTCOMES = np.array(OUTCOMES, dtype=object)
_TERMINAL = np.array([o in TERMINAL for o in OUTCOMES])
_TRUNCATING = np.array([o in TRUNCATING for o in OUTCOMES])
_COLLIDED = OUTCOMES.index("collided")

MAX_ENVS = 1_000_000
"""Largest ``num_envs``."""


class HerdingVectorEnv(VectorEnv):
    """``num_envs`` herding environments in one batch (the ``vector_entry_point`` of ``herdkit/Herding-v0``).

    Every option is :class:`~herdkit.gym.HerdingEnv`'s and applies to every
    environment. Observations have shape (num_envs, 2n + 4), actions (num_envs, 2).

    Autoreset: next step (``AutoresetMode.NEXT_STEP``, Gymnasium's default): after a
    step that ends environment i, the next ``step`` resets it (its action is ignored)
    and returns its first observation with reward 0 and neither flag set.

    Seeds: ``reset(seed=s)`` seeds environment i with s + i (a list gives one seed
    each), as ``SyncVectorEnv`` does; each environment draws its flocks from its own
    generator. ``reset(options={"evaders": flock})`` starts every environment from
    ``flock``, shape (n, 2) or (num_envs, n, 2).

    ``infos`` holds, for every environment, ``outcome`` (see
    :data:`herdkit.gym.OUTCOMES`), ``farthest``, ``mean_radius``, ``time`` and ``kappa``
    (each with its ``_key`` mask, all set).
    """

    metadata = {"autoreset_mode": AutoresetMode.NEXT_STEP, "render_modes": []}

    def __init__(self, num_envs: int = 1, model: Any = None, *, n_evaders: int = DEFAULT_N_EVADERS,
                 dt: float = DEFAULT_DT, max_steps: int = DEFAULT_MAX_STEPS, max_speed: float | None = None,
                 spawn_radius: float | None = None, tolerance: float | None = None,
                 collision_distance: float | None = None, collision_penalty: float | None = None,
                 escape_radius: float | None = None, reward: str = "farthest", substeps: int = DEFAULT_SUBSTEPS,
                 render_mode: None = None) -> None:
        if render_mode is not None:
            raise ValueError(f"`render_mode` must be None (this environment does not render), got {render_mode!r}.")
        N = integer("num_envs", num_envs, minimum=1, maximum=MAX_ENVS)
        self.config = c = HerdingConfig.build(model, n_evaders, dt, max_steps, max_speed, spawn_radius, tolerance,
                                              collision_distance, collision_penalty, escape_radius, reward,
                                              substeps)
        if N * c.n_evaders > 10**8:
            raise ValueError(f"`num_envs` * `n_evaders` = {N * c.n_evaders} evaders exceed 1e8 (several GB); "
                             f"give fewer environments or evaders.")
        self.num_envs = N
        self.render_mode = None
        self.single_observation_space = c.observation_space()
        self.single_action_space = c.action_space()
        self.observation_space = batch_space(self.single_observation_space, N)
        self.action_space = batch_space(self.single_action_space, N)
        n = c.n_evaders
        self._y = np.zeros((N, n, 2))
        self._p = np.tile(c.pursuer_start(), (N, 1))
        self._a = np.zeros((N, 2))
        self._w = c.kernels.work_arrays(n)
        self._res = np.zeros((N, c.kernels.RES_SIZE))
        self._obs = np.zeros((N, c.observation_size))
        self._measure_index = c.kernels.R_FARTHEST if c.reward == "farthest" else c.kernels.R_MEAN
        self._measure = np.full(N, math.nan)
        self._steps = np.zeros(N, dtype=np.int64)
        self._autoreset = np.zeros(N, dtype=bool)
        self._started = False
        self._rngs: list[np.random.Generator | None] = [None] * N
        self.kappa = np.full(N, math.nan)
        self.leader = np.zeros(N, dtype=np.int64)
        self.time = np.zeros(N)

    @property
    def model(self):
        return self.config.model

    def _rng(self, i: int) -> np.random.Generator:
        if self._rngs[i] is None:
            self._rngs[i], _ = seeding.np_random()
        return self._rngs[i]

    def _start(self, i: int, flock: np.ndarray | None) -> None:
        """Environment i at the start of an episode (a random flock from its generator unless ``flock``)."""
        c = self.config
        self._y[i] = c.sample_flock(self._rng(i)) if flock is None else flock
        self._p[i] = c.pursuer_start()
        self._a[i] = 0.0
        self._steps[i] = 0
        self.time[i] = 0.0
        radii = np.hypot(self._y[i, :, 0], self._y[i, :, 1])
        self.kappa[i] = radii.max()
        self.leader[i] = int(np.argmax(radii))
        self._measure[i] = radii.max() if c.reward == "farthest" else radii.mean()
        self._res[i, c.kernels.R_FARTHEST] = radii.max()
        self._res[i, c.kernels.R_MEAN] = radii.mean()
        c.kernels.write_observation(self._y[i], self._p[i], self._a[i], self._obs[i])

    def reset(self, *, seed: int | list | None = None, options: dict | None = None) -> tuple[np.ndarray, dict]:
        """Start every environment's episode (environment i seeded with ``seed`` + i, or ``seed[i]``).

        Returns the observations, shape (num_envs, 2n + 4), and the infos.
        """
        N = self.num_envs
        if seed is None:
            seeds = [None] * N
        elif isinstance(seed, (list, tuple)):
            if len(seed) != N:
                raise ValueError(f"`seed` must give one seed per environment ({N}), got {len(seed)}.")
            seeds = list(seed)
        else:
            s = integer("seed", seed, minimum=0)
            seeds = [s + i for i in range(N)]
        for i, s in enumerate(seeds):
            if s is not None:
                self._rngs[i], _ = seeding.np_random(integer("seed", s, minimum=0))
        flocks = self._options_flocks(options)
        for i in range(N):
            self._start(i, None if flocks is None else flocks[i])
        self._autoreset[:] = False
        self._started = True
        infos = self._infos(np.array(["running"] * N, dtype=object))
        return self._obs.copy(), infos

    def _options_flocks(self, options: dict | None) -> np.ndarray | None:
        if options is None:
            return None
        if not isinstance(options, dict):
            raise TypeError(f"`options` must be a dict (such as {{'evaders': flock}}) or None, got "
                            f"{type(options).__name__}.")
        unknown = set(options) - {"evaders"}
        if unknown:
            raise ValueError(f"unknown reset option {sorted(map(str, unknown))[0]!r}; the only option is 'evaders' "
                             f"(a flock of shape (n, 2) or (num_envs, n, 2)).")
        given = options.get("evaders")
        if given is None:
            return None
        try:
            arr = np.asarray(given, dtype=float) if not isinstance(given, np.ndarray) else given
        except (TypeError, ValueError):
            raise TypeError("`evaders` must be an array of (x, y) positions of shape (n, 2) or (num_envs, n, "
                            "2).") from None
        if arr.ndim == 3:
            if arr.shape[0] != self.num_envs:
                raise ValueError(f"`evaders` gives {arr.shape[0]} flocks but there are `num_envs` = {self.num_envs} "
                                 f"environments; give one flock (n, 2) or {self.num_envs}.")
            return np.stack([self.config.check_flock(f, f"evaders[{i}]") for i, f in enumerate(arr)])
        flock = self.config.check_flock(given)
        return np.broadcast_to(flock, (self.num_envs,) + flock.shape)

    def _check_actions(self, actions: Any, active: np.ndarray) -> np.ndarray:
        try:
            a = np.asarray(actions, dtype=np.float64)
        except (TypeError, ValueError):
            raise TypeError("`actions` must be an array of the pursuers' velocities, shape (num_envs, 2).") from None
        if a.shape != (self.num_envs, 2):
            raise ValueError(f"`actions` must have shape (num_envs, 2) = ({self.num_envs}, 2), got shape {a.shape}.")
        bad = active & ~np.all(np.isfinite(a), axis=1)
        if bad.any():
            i = int(np.flatnonzero(bad)[0])
            raise ValueError(f"`actions[{i}]` = {a[i].tolist()} must be finite (the pursuer's velocity); clipping "
                             f"does not repair a NaN or infinite action, so check what produced it.")
        v = self.config.max_speed
        bad = active & ~np.all(np.abs(a) <= v, axis=1)
        if bad.any():
            i = int(np.flatnonzero(bad)[0])
            raise ValueError(f"`actions[{i}]` = {a[i].tolist()} lies outside the action space [-{v:g}, {v:g}]^2 "
                             f"(`max_speed`); clip it first, for example with gymnasium.wrappers.vector.ClipAction.")
        return a

    def step(self, actions: Any) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, dict]:
        """Step every environment with its row of ``actions`` (num_envs, 2), resetting those that ended last step.

        Returns (observations, rewards, terminations, truncations, infos).
        """
        if not self._started:
            from gymnasium.error import ResetNeeded

            raise ResetNeeded("call `reset` before `step`.")
        c = self.config
        K = c.kernels
        restart = self._autoreset.copy()
        active = ~restart
        a = self._check_actions(actions, active)
        for i in np.flatnonzero(restart):
            self._start(int(i), None)
        self._a[active] = a[active]
        K.step_batch(self._y, self._p, self._a, active, c.record, c.cfg, c.icfg, self._w, self._res, self._obs)
        self._steps[active] += 1
        res = self._res
        measure = res[:, self._measure_index].copy()
        rewards = np.where(active, self._measure - measure, 0.0)
        self._measure = np.where(active, measure, self._measure)
        elapsed = res[:, K.R_ELAPSED]
        now = np.where(elapsed == c.dt, self._steps * c.dt, (self._steps - 1) * c.dt + elapsed)
        self.time = np.where(active, now, self.time)
        codes = c.outcome_codes(res[:, K.R_STATUS], res[:, K.R_FARTHEST], self._p, self._steps)
        codes[restart] = 0  # "running"
        outcomes = _OUTCOMES[codes]
        rewards = rewards - np.where(codes == _COLLIDED, c.collision_penalty, 0.0)
        terminated = _TERMINAL[codes]
        truncated = _TRUNCATING[codes]
        self._autoreset = terminated | truncated
        return self._obs.copy(), rewards, terminated, truncated, self._infos(outcomes)

    def _infos(self, outcomes: np.ndarray) -> dict:
        K = self.config.kernels
        values = {"outcome": outcomes, "farthest": self._res[:, K.R_FARTHEST].copy(),
                  "mean_radius": self._res[:, K.R_MEAN].copy(), "time": self.time.copy(),
                  "kappa": self.kappa.copy()}
        infos: dict = {}
        mask = np.ones(self.num_envs, dtype=bool)
        for key, value in values.items():
            infos[key] = value
            infos["_" + key] = mask
        return infos
