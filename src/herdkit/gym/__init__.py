"""A Gymnasium environment for herding: ``herdkit/Herding-v0``, its batched form and the paper's law as baseline.

``import herdkit.gym`` registers ``herdkit/Herding-v0`` with Gymnasium::

    import gymnasium
    import herdkit.gym

    env = gymnasium.make("herdkit/Herding-v0", n_evaders=10)
    envs = gymnasium.make_vec("herdkit/Herding-v0", num_envs=8, vectorization_mode="vector_entry_point")

(``gymnasium.make("herdkit.gym:herdkit/Herding-v0")`` imports the module itself.)
One pursuer (the agent; its velocity is the action) herds n evaders that flee it by
the model's law towards the target at the origin; see :class:`HerdingEnv` for the
spaces, the reward and when an episode ends, :class:`HerdingVectorEnv` for the batch
and :class:`SpiralPolicy` for the baseline: the spiral law of "Planar Herding of
Multiple Evaders with a Single Herder" (Singh & Chakraborty, arXiv 2505.10048).
"""

from __future__ import annotations

try:
    import gymnasium
except ModuleNotFoundError as exc:  # an optional dependency (the extra "gym")
    if exc.name != "gymnasium":
        raise
    raise ModuleNotFoundError("herdkit.gym needs Gymnasium; install it with pip install \"herdkit[gym]\" (or "
                              "pip install gymnasium).", name="gymnasium") from None

from ._env import (
    DEFAULT_DT,
    DEFAULT_MAX_STEPS,
    DEFAULT_N_EVADERS,
    DEFAULT_SUBSTEPS,
    MAX_DISPLACEMENT,
    MAX_EVADERS,
    MAX_PIECES,
    MAX_REPULSIVE_EVADERS,
    OUTCOMES,
    REWARDS,
    SPEED_FACTOR,
    HerdingConfig,
    HerdingEnv,
)
from ._policy import SpiralPolicy, ZeroPolicy, spiral_policy
from ._vector import HerdingVectorEnv

__all__ = [
    "ENV_ID",
    "HerdingEnv",
    "HerdingVectorEnv",
    "HerdingConfig",
    "SpiralPolicy",
    "ZeroPolicy",
    "spiral_policy",
    "register_envs",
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

ENV_ID = "herdkit/Herding-v0"
"""The environment's Gymnasium id."""


def register_envs() -> None:
    """Register :data:`ENV_ID` (single: :class:`HerdingEnv`; ``vector_entry_point``: :class:`HerdingVectorEnv`)
    with Gymnasium, once; ``import herdkit.gym`` calls it."""
    if ENV_ID in gymnasium.registry:
        return
    gymnasium.register(id=ENV_ID, entry_point="herdkit.gym._env:HerdingEnv",
                       vector_entry_point="herdkit.gym._vector:HerdingVectorEnv")


register_envs()
