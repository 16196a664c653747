"""Figures of the spiral law's simulations (Figs 8-10): one and two evaders, xy and (r, ψ) frames.

R = 2, k = 1, k1 = 1; evader 0 starts at (0.7071, 0.7071) (κ = 1 as the paper says;
0.99999 as printed), the second evader of Fig 10 at (−0.3535, 0.3535). Limit
circles and equilibria come from :func:`herdkit.equilibria` at the run's own κ; the
trajectories from :func:`herdkit.simulate`.
"""

from __future__ import annotations

import numpy as np

from ..equilibria import equilibria, follower_equilibria
from ..plotting import draw_circle, draw_point, new_axes, plot_trajectory
from ..simulate import simulate
from ._common import FOLLOWER_START, LEADER_START, SPIRAL, params, quality_of

__all__ = ["fig8a", "fig8b", "fig9", "fig10a", "fig10b", "spiral_run"]

T_FINAL = 40.0
"""Length of the drawn runs: every run has settled (to < 1e-6) well before."""
T_SETTLE = 80.0
"""Length of the runs whose final state is reported as the simulated limit."""


def spiral_run(omega: float, evaders, *, quality="default", t_final: float = T_FINAL):
    """Simulate the paper's spiral-law example and compute its equilibrium at the run's κ."""
    q = quality_of(quality)
    p = params(SPIRAL, omega)
    traj = simulate(p, evaders, t_final, t_eval=np.linspace(0.0, t_final, q.samples(t_final * omega / 2.0)))
    eq = equilibria(p, kappa=traj.kappa)[0]
    return traj, eq


def _settled(p, evaders) -> dict:
    """The final state of a long run (what the simulation says the limit is)."""
    traj = simulate(p, evaders, T_SETTLE, t_eval=np.linspace(0.0, T_SETTLE, 401))
    return {
        "sim_final_r": traj.final_radii.tolist(),
        "sim_final_psi": traj.final_psi.tolist(),
        "sim_final_pursuer_radius": traj.final_pursuer_radius,
        "sim_status": traj.status.value,
    }


def _overlay_xy(ax, eq, *, prefix: str = ""):
    draw_circle(ax, eq.r, name=f"{prefix}r*", color="tab:green", ls="--", lw=1.4, label=f"limit cycle L: r* = {eq.r:.4f}")
    draw_circle(ax, eq.pursuer_radius, name=f"{prefix}R*", color="tab:blue", ls="--", lw=1.4,
                label=f"pursuer limit circle R* = {eq.pursuer_radius:.4f}")


def _overlay_uv(ax, eq, *, prefix: str = ""):
    draw_circle(ax, eq.r, name=f"{prefix}r*", color="tab:green", ls=":", lw=1.0, label=f"r = r* = {eq.r:.4f}")
    draw_point(ax, eq.uv, name=f"{prefix}eq:common", color="tab:green", ms=8, zorder=6,
               label=f"(r*, ψ*) = ({eq.r:.4f}, {eq.psi:.4f})")
    draw_point(ax, (eq.pursuer_radius, 0.0), name=f"{prefix}R*", marker="s", color="tab:blue", ms=7, zorder=6,
               label=f"pursuer limit (R*, 0), R* = {eq.pursuer_radius:.4f}")


def _legend_outside(ax):
    ax.legend(loc="upper left", bbox_to_anchor=(1.02, 1.0), fontsize="x-small", borderaxespad=0.0)


def _values(eq, traj, settled) -> dict:
    return {
        "kappa": traj.kappa,
        "r*": eq.r,
        "psi*": eq.psi,
        "R*": eq.pursuer_radius,
        **settled,
    }


def _fig_single_xy(omega: float, ax=None, *, quality="default"):
    traj, eq = spiral_run(omega, [LEADER_START], quality=quality)
    fig, ax = new_axes(ax)
    plot_trajectory(traj, "xy", ax)
    _overlay_xy(ax, eq)
    p = traj.params
    ax.set_title(f"One evader, xy frame: R = {p.R:g}, ω = {p.omega:g}, k = {p.k:g}, k1 = {p.k1:g}")
    ax.legend(loc="upper left", fontsize="x-small")
    return fig, _values(eq, traj, _settled(p, [LEADER_START]))


def _fig8a(ax=None, *, quality="default"):
    return _fig_single_xy(2.0, ax, quality=quality)


def _fig8b(ax=None, *, quality="default"):
    return _fig_single_xy(5.0, ax, quality=quality)


def fig8a(ax=None, *, quality="default"):
    """Fig 8(a): one evader in the xy frame, ω = 2 (paper label ``singh8``): the evader spirals
    onto the limit cycle r* while the pursuer converges to R*. Returns the Matplotlib figure."""
    return _fig8a(ax, quality=quality)[0]


def fig8b(ax=None, *, quality="default"):
    """Fig 8(b): as :func:`fig8a` with ω = 5 (paper label ``singh9``). Returns the Matplotlib figure."""
    return _fig8b(ax, quality=quality)[0]


def _fig9(ax=None, *, quality="default"):
    if ax is None:
        from matplotlib.figure import Figure

        fig = Figure(figsize=(9.0, 8.0), layout="constrained")
        axes = fig.subplots(2, 1)
    else:
        axes = list(ax)
        fig = axes[0].figure
    values = {}
    for a, omega, panel in zip(axes, (2.0, 5.0), "ab"):
        traj, eq = spiral_run(omega, [LEADER_START], quality=quality)
        plot_trajectory(traj, "uv", a)
        prefix = f"omega={omega:g}:"
        _overlay_uv(a, eq, prefix=prefix)
        a.set_title(f"({panel}) (r, ψ) frame drawn as (u, v): ω = {omega:g}, r* = {eq.r:.4f}")
        _legend_outside(a)
        for key, v in _values(eq, traj, _settled(traj.params, [LEADER_START])).items():
            values[f"{key}(omega={omega:g})"] = v
    return fig, values


def fig9(ax=None, *, quality="default"):
    """Fig 9: the runs of Fig 8 in the rotating frame, (a) ω = 2 and (b) ω = 5 (paper label
    ``single_pursuer_simulation_transferred``, sub-figures ``singh10``, ``singh11``): the
    evader converges to the equilibrium (r*, ψ*), the pursuer to (R*, 0).

    ``ax``: None (a new two-panel figure) or a pair of axes. Returns the Matplotlib figure.
    """
    return _fig9(ax, quality=quality)[0]


def _two(quality):
    return spiral_run(2.0, [LEADER_START, FOLLOWER_START], quality=quality)


def _fig10a(ax=None, *, quality="default"):
    traj, eq = _two(quality)
    fig, ax = new_axes(ax)
    plot_trajectory(traj, "xy", ax)
    _overlay_xy(ax, eq)
    p = traj.params
    ax.set_title(f"Two evaders, xy frame: R = {p.R:g}, κ = 1, ω = {p.omega:g}, k = {p.k:g}, k1 = {p.k1:g}")
    ax.legend(loc="upper left", fontsize="x-small")
    return fig, _values(eq, traj, _settled(p, [LEADER_START, FOLLOWER_START]))


def _fig10b(ax=None, *, quality="default"):
    traj, eq = _two(quality)
    fig, ax = new_axes(ax, figsize=(9.0, 4.5))
    plot_trajectory(traj, "uv", ax)
    _overlay_uv(ax, eq)
    saddle = [e for e in follower_equilibria(traj.params, leader=eq) if e.label == "follower"]
    for e in saddle:
        draw_point(ax, e.uv, name="eq:follower-saddle", marker="x", color="tab:orange", ms=9, mew=2,
                   label=f"followers' saddle ({e.r:.4f}, {e.psi:.4f}) (errata E8)")
    p = traj.params
    ax.set_title(f"Two evaders, (r, ψ) frame drawn as (u, v): ω = {p.omega:g}")
    _legend_outside(ax)
    values = _values(eq, traj, _settled(p, [LEADER_START, FOLLOWER_START]))
    if saddle:
        values["follower_saddle_r"] = saddle[0].r
        values["follower_saddle_psi"] = saddle[0].psi
    return fig, values


def fig10a(ax=None, *, quality="default"):
    """Fig 10(a): two evaders in the xy frame, ω = 2 (paper label ``singh12``): both converge
    onto the limit cycle L of radius r*. Returns the Matplotlib figure."""
    return _fig10a(ax, quality=quality)[0]


def fig10b(ax=None, *, quality="default"):
    """Fig 10(b): the run of Fig 10(a) in the rotating frame (paper label ``singh13``): both
    evaders converge to the common equilibrium (r*, ψ*); the followers' second equilibrium,
    a saddle (errata E8), is marked too. Returns the Matplotlib figure."""
    return _fig10b(ax, quality=quality)[0]
