"""Regions of attraction.

* :mod:`.basin` — brute-force basin maps on the compiled engine (paper Figs 2–3);
* :mod:`.adaptive` — the same maps, integrating mostly near the basin boundary;
* :mod:`.zarrstore` — large maps as chunked, checksummed, resumable Zarr stores;
* :mod:`.metrics` — a map's fractions, basin entropy, uncertainty exponent and boundary dimension;
* :mod:`.lyapunov` — the paper's optimised quadratic Lyapunov ellipses (Problem 10),
  verified; the κ-sweep (Fig 2), rotations and the PI-ROA radius (Fig 7);
* :mod:`.manifold` — exact basin boundaries from a saddle's stable manifold;
* :mod:`.compare` — the estimates side by side.
"""

from .adaptive import AdaptiveBasinResult, adaptive_basin
from .basin import BasinResult, basin, plot_basin
from .compare import compare_circle, compare_leader, compare_sweep
from .lyapunov import (
    KappaSweep,
    LyapunovEllipse,
    kappa_sweep,
    kappa_upper_bound,
    leader_ellipse,
    optimise_ellipse,
    pi_roa_radius,
    rotated,
)
from .zarrstore import load_basin, save_basin_zarr
from .manifold import ExactBasin, circle_basin_boundary, leader_basin_boundary, stable_manifold
from .metrics import basin_metrics

__all__ = [
    "basin",
    "BasinResult",
    "adaptive_basin",
    "AdaptiveBasinResult",
    "load_basin", "save_basin_zarr",
    "plot_basin",
    "basin_metrics",
    "LyapunovEllipse",
    "optimise_ellipse",
    "leader_ellipse",
    "pi_roa_radius",
    "rotated",
    "KappaSweep",
    "kappa_sweep",
    "kappa_upper_bound",
    "ExactBasin",
    "stable_manifold",
    "circle_basin_boundary",
    "leader_basin_boundary",
    "compare_circle",
    "compare_leader",
    "compare_sweep",
]
