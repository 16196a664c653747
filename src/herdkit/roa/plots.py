"""Drawing region-of-attraction results (no science computed here)."""

from __future__ import annotations

import numpy as np

__all__ = ["plot_roa"]


def _axes(ax):
    if ax is not None:
        return ax.figure, ax
    from matplotlib.figure import Figure

    fig = Figure(figsize=(6.0, 6.0), layout="constrained")
    return fig, fig.add_subplot()


def plot_roa(*, params, ellipse=None, exact=None, pi_roa_radius=None, rotations: int = 0, sweep=None, ax=None, title=None):
    """Draw any of: a Lyapunov ellipse (and ``rotations`` rotated copies, the paper's
    Fig 7), an exact basin polygon, the PI-ROA disc of radius ``pi_roa_radius``,
    a κ-sweep's admitted starts (Fig 2); with the pursuer's start and the target.
    Returns the figure."""
    from .lyapunov import rotated

    fig, ax = _axes(ax)
    th = np.linspace(0.0, 2.0 * np.pi, 361)
    if exact is not None:
        ax.fill(*exact.polygon.T, color="tab:green", alpha=0.25, lw=0, label=f"exact basin (area {exact.area:.4g})")
        ax.plot(*exact.polygon.T, color="tab:green", lw=1.0)
        ax.plot(*exact.saddle, "o", color="tab:red", ms=5, label="saddle")
        ax.plot(*exact.stable, "o", color="tab:blue", ms=5, label="stable equilibrium")
    if ellipse is not None:
        for j in range(rotations):
            b = rotated(ellipse, 2.0 * np.pi * j / rotations).boundary(256)
            ax.plot(*np.vstack([b, b[:1]]).T, color="0.6", lw=0.5)
        b = ellipse.boundary(512)
        tag = "verified" if ellipse.verified else "NOT verified"
        ax.plot(*np.vstack([b, b[:1]]).T, color="tab:purple", lw=1.5, label=f"Lyapunov ellipse ({tag}, area {ellipse.area:.4g})")
        ax.plot(*ellipse.center, "o", color="tab:blue", ms=4)
    if sweep is not None:
        for kappa, ell, psi, inside in zip(sweep.kappas, sweep.ellipses, sweep.psi0, sweep.inside):
            b = ell.boundary(256)
            ax.plot(*np.vstack([b, b[:1]]).T, color="tab:purple", lw=0.5, alpha=0.6)
            ax.plot(kappa * np.cos(psi[inside]), kappa * np.sin(psi[inside]), ".", color="tab:green", ms=1.5)
            ax.plot(*ell.center, ".", color="tab:blue", ms=3)
        ax.plot([], [], ".", color="tab:green", label=f"admitted starts, union area {sweep.area:.4g}")
    if pi_roa_radius is not None and pi_roa_radius > 0:
        ax.plot(pi_roa_radius * np.cos(th), pi_roa_radius * np.sin(th), "--", color="tab:pink", lw=1.5,
                label=f"PI-ROA disc, radius {pi_roa_radius:.4g}")
    ax.plot(params.R * np.cos(th), params.R * np.sin(th), ":", color="0.4", lw=0.8, label="radius R")
    ax.plot([params.R], [0.0], "s", color="tab:blue", ms=5, label="pursuer start")
    ax.plot([0.0], [0.0], "x", color="k", ms=7, label="target")
    ax.set_aspect("equal")
    ax.set_xlabel("u")
    ax.set_ylabel("v")
    from ..model import law_text

    ax.set_title(title or law_text(params), fontsize="small")
    ax.legend(loc="best", fontsize="x-small")
    return fig
