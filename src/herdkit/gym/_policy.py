"""Baselines: the paper's spiral law as a policy of the herding environment, and the zero policy.

The spiral law of "Planar Herding of Multiple Evaders with a Single Herder" (Singh &
Chakraborty, arXiv 2505.10048, eq. (3)) places the pursuer at

    x_p(t) = R e^{k1 (r0(t) − κ)} (cos ωt, sin ωt),

with the model's R, ω, k1, the feedback radius r0 and κ = r0(0). The pursuer radius is
the model's own formula (:meth:`herdkit.model.Model.pursuer_radius`).
"""

from __future__ import annotations

from typing import Any

import numpy as np

__all__ = ["SpiralPolicy", "ZeroPolicy", "spiral_policy"]

FEEDBACK_CHOICES = ("farthest", "initial-farthest")


def _unwrap(env: Any) -> Any:
    """The environment under Gymnasium's wrappers."""
    return getattr(env, "unwrapped", env)


def _config_of(env: Any):
    """The :class:`~herdkit.gym.HerdingConfig` of a herding environment, its batch, or a Sync/Async vector of them."""
    base = _unwrap(env)
    config = getattr(base, "config", None)
    if config is None and hasattr(base, "get_attr"):
        try:
            config = base.get_attr("config")[0]
        except Exception:  # not a vector of herding environments
            config = None
    from ._env import HerdingConfig

    if not isinstance(config, HerdingConfig):
        raise TypeError(f"`env` must be a herding environment (herdkit/Herding-v0, single or vector), got "
                        f"{type(base).__name__}.")
    return config


class SpiralPolicy:
    """The paper's spiral law as a policy: the velocity that brings the pursuer onto the law at the next step.

    From an observation at time t, with r0 the feedback radius from the evaders'
    positions in it, the policy aims at the law's position one step ahead,
    x* = R e^{k1 (r0 − κ)} (cos ω(t + dt), sin ω(t + dt)), and returns the velocity
    (x* − x_p)/dt that reaches it at the end of the step (the pursuer moves linearly
    between the law's samples). A velocity outside the action bound [−v, v]² is scaled
    down to it, keeping its direction (so the pursuer then lags the law; said here,
    not hidden: it happens only when the law is faster than ``max_speed``). Where the law's
    radius overflows double precision (r0 − κ beyond 709 / k1) its point lies out along the
    ray at angle ω(t + dt), and the policy heads that way at full speed.

    Parameters
    ----------
    env : gymnasium.Env or gymnasium.vector.VectorEnv
        A ``herdkit/Herding-v0`` environment (wrapped or not), its
        :class:`~herdkit.gym.HerdingVectorEnv`, or a Sync/Async vector of it. R, ω and
        k1 are its model's pursuer parameters. Its actions are velocities of the
        unwrapped environment: under an action wrapper such as ``RescaleAction`` step
        ``env.unwrapped`` with them (the wrapper would rescale them a second time).
    feedback : {"farthest", "initial-farthest"}
        r0: the largest radius of the evaders now (default), or the radius of the
        evader that was farthest at the reset (the paper's leader, evader 0).

    Notes
    -----
    κ (the flock's largest radius at the reset) and the time t are not in the
    observation; the policy reads them, and the leader's index, from the
    environment's ``kappa``, ``time`` and ``leader`` attributes, so one policy object
    follows the environment across resets (and autoresets of a vector).

    With feedback from the initially farthest evader the paper proves convergence
    for the leader and for followers in its basin; random flocks often hold a
    follower outside it. On the default environment (seeds 0-99) the largest-radius
    feedback herds 100 of 100 flocks (by t = 11.1), the leader's 70 (the other 30
    keep an evader outside ε until the time limit).

    Examples
    --------
    >>> import gymnasium, herdkit.gym
    >>> env = gymnasium.make("herdkit/Herding-v0")
    >>> policy = herdkit.gym.SpiralPolicy(env)
    >>> obs, info = env.reset(seed=0)
    >>> while True:
    ...     obs, reward, terminated, truncated, info = env.step(policy(obs))
    ...     if terminated or truncated:
    ...         break
    >>> info["outcome"]
    'herded'
    """

    def __init__(self, env: Any, *, feedback: str = "farthest") -> None:
        if feedback not in FEEDBACK_CHOICES:
            raise ValueError(f"`feedback` must be one of {', '.join(map(repr, FEEDBACK_CHOICES))}, got {feedback!r}.")
        self.env = env
        self.config = _config_of(env)
        self.feedback = feedback

    def _episode(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(κ, t, leader) of every environment now."""
        base = _unwrap(self.env)
        if hasattr(base, "kappa"):
            return np.asarray(base.kappa, float), np.asarray(base.time, float), np.asarray(base.leader)
        return (np.asarray(base.get_attr("kappa"), float), np.asarray(base.get_attr("time"), float),
                np.asarray(base.get_attr("leader")))

    def __call__(self, observation: Any) -> np.ndarray:
        c = self.config
        obs = np.asarray(observation, dtype=np.float64)
        if obs.ndim not in (1, 2) or obs.shape[-1] != c.observation_size:
            raise ValueError(f"`observation` must have {c.observation_size} = 2 n + 4 entries for this flock of "
                             f"n = {c.n_evaders} evaders (one row per environment), got shape {obs.shape}.")
        kappa, time, leader = self._episode()
        if obs.ndim == 2 and kappa.shape != (obs.shape[0],):
            raise ValueError(f"`observation` has {obs.shape[0]} rows but the environment has {kappa.size}.")
        n = c.n_evaders
        evaders = obs[..., : 2 * n].reshape(obs.shape[:-1] + (n, 2))
        pursuer = obs[..., 2 * n: 2 * n + 2]
        radii = np.hypot(evaders[..., 0], evaders[..., 1])
        if self.feedback == "farthest":
            r0 = radii.max(axis=-1)
        else:
            r0 = np.take_along_axis(radii, np.asarray(leader).reshape(radii.shape[:-1] + (1,)), axis=-1)[..., 0]
        rp = c.model.pursuer_radius(r0, kappa)
        angle = c.model.omega * (time + c.dt)
        ray = np.stack([np.cos(angle), np.sin(angle)], axis=-1)
        with np.errstate(over="ignore", invalid="ignore"):
            aim = rp[..., None] * ray
            diff = aim - pursuer
        # a law's radius beyond double precision (e^{k1 (r0 - κ)} overflows once r0 - κ > 709 / k1) lies out
        # along the ray at the law's angle: the direction from the pursuer to it is the ray's
        diff = np.where(np.all(np.isfinite(diff), axis=-1, keepdims=True), diff, ray)
        largest = np.max(np.abs(diff), axis=-1, keepdims=True)
        over = largest > c.max_speed * c.dt  # the velocity diff / dt would leave the box: scaled down to it
        velocity = np.where(over, diff / np.where(largest > 0.0, largest, 1.0) * c.max_speed, diff / c.dt)
        return np.clip(velocity, -c.max_speed, c.max_speed)  # the clip only removes rounding


def spiral_policy(env: Any, *, feedback: str = "farthest") -> SpiralPolicy:
    """:class:`SpiralPolicy` of ``env``: ``action = spiral_policy(env)(observation)``."""
    return SpiralPolicy(env, feedback=feedback)


class ZeroPolicy:
    """The pursuer stands still at its start (R, 0): the reference that does not herd."""

    def __init__(self, env: Any) -> None:
        self.config = _config_of(env)

    def __call__(self, observation: Any) -> np.ndarray:
        obs = np.asarray(observation, dtype=np.float64)
        if obs.ndim not in (1, 2) or obs.shape[-1] != self.config.observation_size:
            raise ValueError(f"`observation` must have {self.config.observation_size} = 2 n + 4 entries for this "
                             f"flock of n = {self.config.n_evaders} evaders, got shape {obs.shape}.")
        return np.zeros(obs.shape[:-1] + (2,))
