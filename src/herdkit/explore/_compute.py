"""What ``herdkit explore`` shows, computed by herdkit's own functions (no Panel here).

:class:`Settings` is one state of the app's controls, validated; :func:`compute_theory`,
:func:`compute_herd` and :func:`compute_basin` call :func:`herdkit.stability.theory_report`,
:func:`herdkit.stochastic.simulate_sde` (which is :func:`herdkit.simulate` without noise)
and :func:`herdkit.roa.basin.basin` on it. The app only draws what these return.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from .._validate import integer, nonnegative, positive
from ..cli._common import law_default as _law_default
from ..model import DEFAULT_KAPPA, PAPER_EXAMPLE, Exponential, InversePower, Model, Pursuer, Saturated

__all__ = ["Settings", "LAW_NAMES", "LIMITS", "compute_theory", "compute_herd", "compute_basin", "initial_flock",
           "basin_case", "DT", "LEADER_ANGLE"]


LAW_NAMES = ("inverse-power", "exponential", "saturated")
"""The evader laws the app offers (herdkit.model's built-in laws)."""
_LAW_CLASSES = {"inverse-power": InversePower, "exponential": Exponential, "saturated": Saturated}
_LAW_TAKES = {"inverse-power": ("p",), "exponential": ("length",), "saturated": ("p", "v_max")}

LIMITS = {"evaders": 50, "grid": 128, "t_final": 200.0, "noise": 10.0, "phase": 2000.0}
"""Upper bounds that keep one recomputation to seconds: flock size, basin grid N (N×N cells), t_final, σ_e, and the
pursuer's angle ω·t_final in radians (the integrations resolve every turn, so their work grows with it)."""
MIN_GRID = 8
DT = 0.01
"""Step of the noisy runs (herdkit.stochastic.simulate_sde's fixed step)."""
LEADER_ANGLE = 0.0
"""The leader (evader 0) starts at κ (cos ψ0, sin ψ0) with ψ0 = 0, as in the paper's Fig 3 and the basin map."""
MAX_FRAMES = 240
"""Frames of the herd's animation (the trajectory is sampled at most this many times)."""
HERD_MAX_STEPS = 20_000
"""Step budget of the herd's run (the integrator's steps; a noisy run's fixed steps are at most t_final/DT =
20 000): a few seconds at most. A run that spends it stops there, status MAX_STEPS, its frames up to there shown
(some corners of the controls, a slow pursuer on a tight circle about a far flock, would take minutes)."""


@dataclass(frozen=True)
class Settings:
    """One state of the controls: the model, the leader's radius κ, the flock, the noise, the run's length and the
    basin grid.

    ``feedback``, ``speed_limit`` and ``repulsion`` are carried from the model the app was started with (they have
    no control). Every field is validated on construction (ValueError/TypeError naming the field in backticks).
    """

    k: float = PAPER_EXAMPLE["k"]
    omega: float = PAPER_EXAMPLE["omega"]
    R: float = PAPER_EXAMPLE["R"]
    k1: float = PAPER_EXAMPLE["k1"]
    kappa: float = DEFAULT_KAPPA
    law: str = "inverse-power"
    p: float = _law_default(InversePower, "p")
    length: float = _law_default(Exponential, "length")
    v_max: float = _law_default(Saturated, "v_max")
    noise: float = 0.0
    evaders: int = 5
    seed: int = 0
    t_final: float = 60.0
    grid: int = 64
    feedback: str = "initial-farthest"
    speed_limit: float | None = None
    repulsion: Any = None

    def __post_init__(self) -> None:
        for name in ("k", "omega", "R", "kappa", "p", "length", "v_max", "t_final"):
            object.__setattr__(self, name, positive(name, getattr(self, name)))
        object.__setattr__(self, "k1", nonnegative("k1", self.k1))
        object.__setattr__(self, "noise", nonnegative("noise", self.noise))
        if self.law not in _LAW_CLASSES:
            raise ValueError(f"`law` must be one of {', '.join(LAW_NAMES)}, got {self.law!r}.")
        integer("evaders", self.evaders, minimum=1, maximum=LIMITS["evaders"], what=" (the flock's size in the app)")
        integer("seed", self.seed, minimum=0, maximum=2**53 - 1, what=" (the page's seed box holds integers up to 2^53 "
                "- 1 exactly)")
        integer("grid", self.grid, minimum=MIN_GRID, maximum=LIMITS["grid"], what=" (the basin map's N×N cells)")
        if self.t_final > LIMITS["t_final"]:
            raise ValueError(f"`t_final` must be at most {LIMITS['t_final']:g} in the app (each change reruns the "
                             f"flock and the basin map), got {self.t_final:g}.")
        if self.omega * self.t_final > LIMITS["phase"]:
            raise ValueError(f"`omega` times `t_final` must be at most {LIMITS['phase']:g} rad in the app (the pursuer "
                             f"turns {LIMITS['phase'] / (2 * math.pi):.0f} times; every turn costs integration steps), "
                             f"got {self.omega * self.t_final:.3g}; lower `omega` or `t_final`.")
        if self.noise > LIMITS["noise"]:
            raise ValueError(f"`noise` must be at most {LIMITS['noise']:g} in the app, got {self.noise:g}.")

    @classmethod
    def from_model(cls, model: Model, **others: Any) -> "Settings":
        """The settings of ``model`` (a built-in evader law), with the other fields from ``others``."""
        law = next((name for name, c in _LAW_CLASSES.items() if type(model.evader) is c), None)
        if law is None:
            raise ValueError("the app explores the built-in evader laws (inverse-power, exponential, saturated); a "
                             "custom law from `model` has no controls, so drop it.")
        ev = {name: getattr(model.evader, name) for name in _LAW_TAKES[law]}
        pu = model.pursuer
        return cls(k=model.evader.k, omega=pu.omega, R=pu.R, k1=pu.k1, law=law, feedback=pu.feedback,
                   speed_limit=pu.speed_limit, repulsion=model.repulsion, **ev, **others)

    def replace(self, **changes: Any) -> "Settings":
        return dataclasses.replace(self, **changes)

    def model(self) -> Model:
        """The herding model of these settings (the law's unused parameters left out)."""
        cls = _LAW_CLASSES[self.law]
        law = cls(k=self.k, **{name: getattr(self, name) for name in _LAW_TAKES[self.law]})
        pursuer = Pursuer(R=self.R, omega=self.omega, k1=self.k1, feedback=self.feedback, speed_limit=self.speed_limit)
        return Model(law, pursuer, self.repulsion)

    def params(self):
        """The paper's HerdingParams when the model is the paper's (its closed forms apply), else the Model."""
        m = self.model()
        return m.params if m.is_paper else m

    @property
    def is_circle_law(self) -> bool:
        return self.k1 == 0.0


def compute_theory(s: Settings):
    """Every equilibrium of the farthest evader and its stability: :func:`herdkit.stability.theory_report`
    (κ for the spiral law; the circle law has none)."""
    from ..stability import theory_report

    return theory_report(s.params(), None if s.is_circle_law else s.kappa)


def initial_flock(s: Settings) -> np.ndarray:
    """The flock at t = 0: the leader (evader 0) at κ (cos ψ0, sin ψ0), ψ0 = :data:`LEADER_ANGLE`, and
    ``evaders − 1`` followers uniform in the disc of radius κ (:func:`herdkit.sweep.random_flock` of ``seed``),
    so the leader is the farthest evader and its radius is κ."""
    from ..params import check_collision_distance
    from ..sweep import random_flock

    leader = np.array([[s.kappa * math.cos(LEADER_ANGLE), s.kappa * math.sin(LEADER_ANGLE)]])
    params = s.params()
    if math.hypot(leader[0, 0] - s.R, leader[0, 1]) <= check_collision_distance(params, None):
        raise ValueError(f"the leader starts at (kappa, 0) = ({s.kappa:g}, 0), on the pursuer's start (R, 0), where "
                         f"the model is singular; make `kappa` differ from `R` = {s.R:g}.")
    if s.evaders == 1:
        return leader
    return np.concatenate([leader, random_flock(s.evaders - 1, s.kappa, s.seed, 0)])


def compute_herd(s: Settings):
    """The flock's trajectory to ``t_final``: :func:`herdkit.stochastic.simulate_sde` with evader noise σ_e
    (fixed step :data:`DT`, SRA1, stream ``seed``; t_final a multiple of the step); without noise it is exactly
    :func:`herdkit.simulate` (DOP853, rtol 1e-10).

    Returns the :class:`herdkit.Trajectory`, sampled at most :data:`MAX_FRAMES` + 1 times; at most
    :data:`HERD_MAX_STEPS` steps (a run that needs more ends there, status MAX_STEPS).
    """
    from ..model import Disturbance
    from ..simulate import simulate
    from ..stochastic import simulate_sde

    if s.noise == 0.0:
        t_eval = np.linspace(0.0, s.t_final, MAX_FRAMES + 1)
    else:  # the fixed steps' grid
        steps = round(s.t_final / DT)
        if steps < 1 or abs(steps * DT - s.t_final) > 1e-9 * s.t_final:
            raise ValueError(f"with noise the run takes fixed steps of {DT:g}, so `t_final` must be a multiple of "
                             f"{DT:g}, got {s.t_final:g}.")
        t_eval = np.unique(np.round(np.linspace(0, steps, MAX_FRAMES + 1))) * DT
    if s.noise == 0.0:
        return simulate(s.params(), initial_flock(s), s.t_final, t_eval=t_eval, max_steps=HERD_MAX_STEPS)
    return simulate_sde(s.params(), initial_flock(s), s.t_final, disturbance=Disturbance(noise=s.noise), dt=DT,
                        seed=s.seed, t_eval=t_eval, max_steps=HERD_MAX_STEPS)


def basin_case(s: Settings) -> str:
    """The basin map drawn: ``circle`` for the circle law; for the spiral law ``follower`` (S^i: where a follower
    of the leader started at κ ends), or ``farthest`` (S of a lone leader) when the model couples the evaders."""
    if s.is_circle_law:
        return "circle"
    return "farthest" if s.model().couples_evaders else "follower"


def compute_basin(s: Settings):
    """The basin map on a ``grid`` × ``grid`` grid over [−R, R]², by :func:`herdkit.roa.basin.basin` (the compiled
    engine), with t_final as the longest integration; the follower case's leader starts where the flock's does."""
    from ..roa.basin import basin

    case = basin_case(s)
    kw = dict(kappa=s.kappa, psi0=LEADER_ANGLE) if case == "follower" else {}
    return basin(s.params(), case, grid=s.grid, t_final=s.t_final, **kw)
