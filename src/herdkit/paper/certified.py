"""Beyond the paper: the certified regions of attraction drawn over the exact basins (the reproduction report's
last section, and ``scripts/certify_figures.py``).

Three panels, each computing its certificates with :mod:`herdkit.certify` and drawing them with
:func:`herdkit.certify.plot_certificate`:

* :func:`circle_panel`: the circle law (k = 1, ω = 1, R = 2, the paper's Section 5.4 example):
  the exact basin (the saddle's stable manifold, :func:`herdkit.roa.circle_basin_boundary`),
  the certified polygon and the certified ellipse;
* :func:`spiral_panel`: the spiral leader (k = 1, k1 = 1, ω = 2, R = 2, κ = 1): the certified
  trapping polygon around the circle r = κ, the certified ellipse, and trajectories from the
  circle (its system has no saddle, so no exact basin boundary to draw);
* :func:`follower_panel`: a follower once the leader has settled (the circle law with the
  pursuer's radius R*): a brute-force map of that system, its exact basin, the certified polygon
  and ellipse.

Each returns ``(values, certificates)``: the numbers shown (areas, the PI-ROA radius, whether the
circle r = κ is proved inside) and the certificate objects, which the report writes as files that
``herdkit certify --check`` re-verifies.
"""

from __future__ import annotations

import math
import time
from typing import Any

import numpy as np

__all__ = ["circle_panel", "spiral_panel", "follower_panel", "certified_figure", "CIRCLE", "SPIRAL", "KAPPA"]

CIRCLE = dict(k=1.0, omega=1.0, R=2.0, k1=0.0)
"""The circle law of the paper's region-of-attraction example (Section 5.4, Figs 6 and 7)."""
SPIRAL = dict(k=1.0, omega=2.0, R=2.0, k1=1.0)
"""The spiral law of the paper's worked example (Figs 2, 3, 8–10)."""
KAPPA = 1.0
"""The leader's radius κ of the worked example."""


def _legend(ax, title: str) -> None:
    ax.set_xlabel("u")
    ax.set_ylabel("v")
    ax.set_title(title, fontsize=9)
    ax.set_aspect("equal")
    ax.legend(loc="lower left", fontsize=6, framealpha=0.9)


def circle_panel(ax) -> tuple[dict[str, Any], dict[str, Any]]:
    """The circle law's certified polygon and ellipse over its exact basin, on ``ax``."""
    from ..certify import certify_polygon, largest_certified_ellipse, plot_certificate
    from ..params import HerdingParams
    from ..roa import circle_basin_boundary

    params = HerdingParams(**CIRCLE)
    exact = circle_basin_boundary(params)
    t0 = time.perf_counter()
    poly = certify_polygon(params)
    t1 = time.perf_counter()
    ell = largest_certified_ellipse(params)
    t2 = time.perf_counter()
    B = np.vstack([exact.polygon, exact.polygon[:1]])
    ax.plot(B[:, 0], B[:, 1], "k--", lw=1.0, label=f"exact basin (area {exact.area:.4g})")
    plot_certificate(poly, ax, color="tab:blue", lw=1.2, fill=True)
    plot_certificate(ell, ax, color="tab:red", lw=1.2, fill=True)
    ax.plot(*exact.saddle, "kx", ms=6, label="saddle")
    ax.plot([params.R], [0.0], "k^", ms=6, label="pursuer")
    _legend(ax, "circle law, k = 1, ω = 1, R = 2")
    values = {"circle: exact basin area": exact.area, "circle: polygon certified": poly.certified,
              "circle: polygon area": poly.area, "circle: polygon share of the exact basin": poly.area / exact.area,
              "circle: polygon PI-ROA radius": poly.pi_roa_radius, "circle: exact PI-ROA radius": exact.pi_roa_radius,
              "circle: ellipse certified": ell.certified, "circle: ellipse area": ell.area,
              "circle: polygon seconds": t1 - t0, "circle: ellipse seconds": t2 - t1}
    return values, {"circle_polygon": poly, "circle_ellipse": ell}


def spiral_panel(ax) -> tuple[dict[str, Any], dict[str, Any]]:
    """The spiral leader's certified trapping polygon and ellipse around r = κ, with trajectories from that circle."""
    from scipy.integrate import solve_ivp

    from ..certify import certify_polygon, largest_certified_ellipse, plot_certificate
    from ..model import as_model
    from ..params import HerdingParams

    params = HerdingParams(**SPIRAL)
    t0 = time.perf_counter()
    poly = certify_polygon(params, kappa=KAPPA)
    t1 = time.perf_counter()
    ell = largest_certified_ellipse(params, KAPPA)
    t2 = time.perf_counter()
    model = as_model(params)

    def f(t, x):
        return model.field(np.asarray(x).reshape(1, 2), KAPPA)[0][0]

    for i, a in enumerate(np.linspace(0.0, 2 * math.pi, 13)[:-1]):
        sol = solve_ivp(f, (0.0, 12.0), [KAPPA * math.cos(a), KAPPA * math.sin(a)], rtol=1e-8, atol=1e-10,
                        max_step=0.02)
        ax.plot(sol.y[0], sol.y[1], color="0.6", lw=0.5, label="trajectories from r = κ" if i == 0 else None)
    t = np.linspace(0.0, 2 * math.pi, 400)
    ax.plot(KAPPA * np.cos(t), KAPPA * np.sin(t), "k--", lw=1.0, label="the circle r = κ = 1")
    plot_certificate(poly, ax, color="tab:blue", lw=1.2, fill=True)
    plot_certificate(ell, ax, color="tab:red", lw=1.2, fill=True)
    _legend(ax, "spiral leader, k = 1, k1 = 1, ω = 2, R = 2, κ = 1")
    values = {"spiral: polygon certified": poly.certified, "spiral: polygon area": poly.area,
              "spiral: every start on r = κ proved to converge": bool(poly.contains_kappa_circle),
              "spiral: disc proved inside, radius": poly.pi_roa_radius,
              "spiral: ellipse certified": ell.certified, "spiral: ellipse area": ell.area,
              "spiral: ellipse contains r = κ": bool(ell.summary().get("contains_kappa_circle")),
              "spiral: polygon seconds": t1 - t0, "spiral: ellipse seconds": t2 - t1}
    return values, {"spiral_polygon": poly, "spiral_ellipse": ell}


def follower_panel(ax, *, grid: int = 300) -> tuple[dict[str, Any], dict[str, Any]]:
    """A follower once the leader has settled: a brute-force map of that system (``grid`` cells a side), its exact
    basin and the certified polygon and ellipse."""
    from ..certify import certify_polygon, follower_model, largest_certified_ellipse, plot_certificate
    from ..params import HerdingParams
    from ..roa import circle_basin_boundary
    from ..roa.basin import basin

    model, _ = follower_model(HerdingParams(**SPIRAL), KAPPA)
    exact = circle_basin_boundary(model)
    ext = (-1.2, 1.2, -1.2, 1.2)
    brute = basin(model, case="circle", grid=grid, extent=ext)
    t0 = time.perf_counter()
    poly = certify_polygon(model)
    t1 = time.perf_counter()
    ell = largest_certified_ellipse(model)
    t2 = time.perf_counter()
    ax.imshow(brute.in_basin, origin="lower", extent=ext, cmap="Greys", vmin=0, vmax=3.0, interpolation="nearest")
    ax.plot([], [], "s", color="0.75", label=f"brute-force map, {grid}² (area {brute.area:.4g})")
    B = np.vstack([exact.polygon, exact.polygon[:1]])
    ax.plot(B[:, 0], B[:, 1], "k--", lw=1.0, label=f"exact basin (area {exact.area:.4g})")
    plot_certificate(poly, ax, color="tab:blue", lw=1.2)
    plot_certificate(ell, ax, color="tab:red", lw=1.2)
    ax.plot(*exact.saddle, "kx", ms=6, label="saddle")
    ax.plot([model.pursuer.R], [0.0], "k^", ms=6, label="pursuer (R*)")
    ax.set_xlim(ext[0], ext[1])
    ax.set_ylim(ext[2], ext[3])
    _legend(ax, f"follower, leader settled (R* = {model.pursuer.R:.5g}, κ = 1)")
    values = {"follower: R*": model.pursuer.R, "follower: exact basin area": exact.area,
              f"follower: brute-force area ({grid}²)": brute.area, "follower: polygon certified": poly.certified,
              "follower: polygon area": poly.area, "follower: polygon share of the exact basin": poly.area / exact.area,
              "follower: ellipse certified": ell.certified, "follower: ellipse area": ell.area,
              "follower: polygon seconds": t1 - t0, "follower: ellipse seconds": t2 - t1}
    return values, {"follower_polygon": poly, "follower_ellipse": ell}


def certified_figure(*, grid: int = 300):
    """``(figure, values, certificates)``: the three panels side by side."""
    from matplotlib.figure import Figure

    fig = Figure(figsize=(16.5, 5.6), layout="constrained")
    axes = fig.subplots(1, 3)
    values: dict[str, Any] = {}
    certs: dict[str, Any] = {}
    for panel, ax in zip((circle_panel, spiral_panel), axes[:2]):
        v, c = panel(ax)
        values.update(v)
        certs.update(c)
    v, c = follower_panel(axes[2], grid=grid)
    values.update(v)
    certs.update(c)
    return fig, values, certs
