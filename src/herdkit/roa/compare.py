"""Side-by-side region-of-attraction estimates: Lyapunov ellipse, exact boundary, brute force."""

from __future__ import annotations

import math
from typing import Any

import numpy as np

__all__ = ["compare_circle", "compare_leader", "compare_sweep"]


def compare_circle(
    params,
    *,
    grid: int = 200,
    t_final: float = 200.0,
    workers: int | None = None,
    ellipse=None,
    exact=None,
    **ellipse_options,
) -> dict[str, Any]:
    """Circle law: Ω_s vs the exact basin (stable manifold) vs the brute-force grid.

    Returns a JSON-ready dict with each estimate's area, the ellipse's area as a
    fraction of the exact and of the brute-force area, and the PI-ROA radius from
    the ellipse and from the exact boundary. ``ellipse`` and ``exact`` may be
    passed in when already computed.
    """
    from .basin import basin
    from .lyapunov import leader_ellipse, pi_roa_radius
    from .manifold import circle_basin_boundary

    ell = leader_ellipse(params, **ellipse_options) if ellipse is None else ellipse
    exact = circle_basin_boundary(params) if exact is None else exact
    grid_result = basin(params, "circle", grid=grid, t_final=t_final, workers=workers)
    x, y = np.meshgrid(grid_result.x, grid_result.y)
    in_exact = exact.contains(np.stack([x, y], axis=-1))
    return {
        "params": params.to_dict(),
        "ellipse": {"area": ell.area, "verified": ell.verified, "pi_roa_radius": pi_roa_radius(ell)},
        "exact": {"area": exact.area, "pi_roa_radius": exact.pi_roa_radius, "closed": exact.closed},
        "grid": {"area": grid_result.area, "grid": grid, "undecided": int(np.sum(grid_result.labels == -1))},
        "ellipse_over_exact": ell.area / exact.area,
        "ellipse_over_grid": ell.area / grid_result.area if grid_result.area > 0 else math.nan,
        "grid_cells_disagreeing_with_exact": int(np.sum(in_exact != grid_result.in_basin)),
    }


def compare_leader(params, kappa: float, **ellipse_options) -> dict[str, Any]:
    """Spiral law at fixed κ: Ω0(κ) vs the exact basin where the leader's system has a saddle."""
    from .lyapunov import leader_ellipse
    from .manifold import leader_basin_boundary

    ell = leader_ellipse(params, kappa, **ellipse_options)
    out: dict[str, Any] = {
        "params": params.to_dict(),
        "kappa": kappa,
        "ellipse": {"area": ell.area, "verified": ell.verified},
    }
    try:
        exact = leader_basin_boundary(params, kappa)
    except ValueError as exc:
        out["exact"] = None
        out["exact_unavailable"] = str(exc)
        return out
    out["exact"] = {"area": exact.area, "closed": exact.closed}
    out["ellipse_over_exact"] = ell.area / exact.area if exact.closed else math.nan
    return out


def compare_sweep(params, sweep, *, grid: int = 200, t_final: float = 100.0, workers: int | None = None) -> dict[str, Any]:
    """Spiral law: the κ-sweep's union Ŝ of certified starts vs the brute-force S (paper Fig 2).

    S is computed over [−c, c]² with each grid point the farthest evader (κ = its own
    radius) and restricted to the disc r ≤ c, the range the sweep covers.
    """
    from .basin import basin
    from .lyapunov import kappa_upper_bound

    c = kappa_upper_bound(params)
    result = basin(params, "farthest", grid=grid, extent=(-c, c, -c, c), t_final=t_final, workers=workers)
    x, y = np.meshgrid(result.x, result.y)
    disc = np.hypot(x, y) <= c
    s_area = float(np.sum(result.in_basin & disc) * result.cell_area)
    return {
        "params": params.to_dict(),
        "c": c,
        "union_area": sweep.area,
        "grid": {"area": s_area, "grid": grid, "undecided": int(np.sum(result.labels[disc] == -1)), "disc_area": math.pi * c * c},
        "union_over_grid": sweep.area / s_area if s_area > 0 else math.nan,
    }
