"""herdkit: planar herding of many evaders by a single pursuer.

Implements, verifies and extends Singh & Chakraborty, "Planar Herding of Multiple
Evaders with a Single Herder". Public surface::

    import herdkit as hk
    p = hk.HerdingParams(k=1.0, omega=2.0, R=2.0, k1=1.0)
    traj = hk.simulate(p, [[0.7071, 0.7071]], t_final=60.0)
"""

from . import dynamics, frames
from ._version import __version__
from .params import DEFAULT_KAPPA, PAPER_EXAMPLE, HerdingParams, as_flock, kappa_of, leader_of
from .simulate import escape_bound, simulate
from .trajectory import Event, Status, Trajectory
from .equilibria import (
    Condition,
    Equilibrium,
    EquilibriumReport,
    common_equilibrium,
    conditions,
    equilibria,
    equilibrium_report,
    follower_equilibria,
)
from .stability import Stability, TheoryReport, flock_jacobian, stability, theory_report
from .design import Design, design_circle_rate, design_omega, omega_limit_table, simulated_pursuer_speed
from .roa.adaptive import AdaptiveBasinResult, adaptive_basin
from .roa.basin import BasinResult, basin
from .roa.zarrstore import load_basin, save_basin_zarr
from .roa.metrics import basin_metrics
from .roa import circle_basin_boundary, kappa_sweep, leader_basin_boundary, leader_ellipse, pi_roa_radius
from .sweep import SweepResult, parameter_sweep, run_basin
from .model import Disturbance
from .stochastic import CriticalDelay, critical_delay, simulate_delayed, simulate_sde, stationary_covariance

__all__ = [
    "__version__",
    "HerdingParams",
    "PAPER_EXAMPLE",
    "DEFAULT_KAPPA",
    "as_flock",
    "kappa_of",
    "leader_of",
    "simulate",
    "escape_bound",
    "Trajectory",
    "Event",
    "Status",
    "Condition",
    "Equilibrium",
    "EquilibriumReport",
    "conditions",
    "equilibria",
    "equilibrium_report",
    "follower_equilibria",
    "common_equilibrium",
    "Stability",
    "TheoryReport",
    "stability",
    "theory_report",
    "flock_jacobian",
    "Design",
    "design_omega",
    "design_circle_rate",
    "omega_limit_table",
    "simulated_pursuer_speed",
    "basin",
    "adaptive_basin",
    "load_basin", "save_basin_zarr",
    "basin_metrics",
    "AdaptiveBasinResult",
    "BasinResult",
    "leader_ellipse",
    "kappa_sweep",
    "pi_roa_radius",
    "circle_basin_boundary",
    "leader_basin_boundary",
    "parameter_sweep",
    "SweepResult",
    "run_basin",
    "Disturbance",
    "simulate_sde",
    "simulate_delayed",
    "critical_delay",
    "CriticalDelay",
    "stationary_covariance",
    "dynamics",
    "frames",
]
