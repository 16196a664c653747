"""Fig 11 (a) and (b): three evaders under the circle law (k1 = 0), xy and (u, v) frames.

R = 2, k = 1. The caption says ω = 2 but the equilibrium the text states,
(r_s2, ψ_s2) = (0.2541, 1.4434), is the one for ω = 1 (errata E2). The sub-figures are
drawn at ω = 1, where the stated numbers hold; ``numbers.json`` records both. The
three starting positions are not in the paper: herdkit uses
:data:`herdkit.paper._common.CIRCLE_STARTS`.
"""

from __future__ import annotations

import numpy as np

from ..equilibria import equilibria
from ..plotting import draw_circle, draw_point, new_axes, plot_trajectory
from ..simulate import simulate
from ._common import CIRCLE, CIRCLE_STARTS, params, quality_of

__all__ = ["fig11a", "fig11b", "circle_run", "OMEGA"]

OMEGA = 1.0
"""The ω at which the text's equilibrium holds (the caption's ω = 2 does not; errata E2)."""
T_FINAL = 200.0
"""Convergence is slow (Re λ = −0.064 at ω = 1): 200 time units settle to ~1e-6."""


def circle_run(omega: float = OMEGA, *, quality="default", t_final: float = T_FINAL):
    q = quality_of(quality)
    p = params(CIRCLE, omega)
    traj = simulate(p, CIRCLE_STARTS, t_final, t_eval=np.linspace(0.0, t_final, q.samples(t_final * omega * 0.6)))
    eqs = {e.label: e for e in equilibria(p)}
    return traj, eqs


def _values(traj, eqs) -> dict:
    return {
        "omega": traj.params.omega,
        "r_s2": eqs["r_s2"].r,
        "psi_s2": eqs["r_s2"].psi,
        "r_s1": eqs["r_s1"].r,
        "psi_s1": eqs["r_s1"].psi,
        "starts": [list(map(float, s)) for s in CIRCLE_STARTS],
        "sim_final_r": traj.final_radii.tolist(),
        "sim_final_psi": traj.final_psi.tolist(),
        "sim_t_final": float(traj.t[-1]),
        "sim_status": traj.status.value,
    }


def _legend_outside(ax):
    ax.legend(loc="upper left", bbox_to_anchor=(1.02, 1.0), fontsize="x-small", borderaxespad=0.0)


def _fig11a(ax=None, *, omega: float = OMEGA, quality="default"):
    traj, eqs = circle_run(omega, quality=quality)
    fig, ax = new_axes(ax, figsize=(8.5, 6.0))
    plot_trajectory(traj, "xy", ax, max_paths=3)
    s1, s2 = eqs["r_s1"], eqs["r_s2"]
    draw_circle(ax, s2.pursuer_radius, name="pursuer", color="tab:green", ls="--", label=f"pursuer circle R = {s2.pursuer_radius:.4f}")
    draw_circle(ax, s1.r, name="r_s1", color="tab:red", ls="--", label=f"unstable limit cycle L1: r_s1 = {s1.r:.4f}")
    draw_circle(ax, s2.r, name="r_s2", color="tab:blue", ls="--", lw=1.6, label=f"stable limit cycle L2: r_s2 = {s2.r:.4f}")
    p = traj.params
    ax.set_title(f"Three evaders, circle law, xy frame: R = {p.R:g}, ω = {p.omega:g}, k = {p.k:g}")
    _legend_outside(ax)
    return fig, _values(traj, eqs)


def _fig11b(ax=None, *, omega: float = OMEGA, quality="default"):
    traj, eqs = circle_run(omega, quality=quality)
    fig, ax = new_axes(ax, figsize=(8.5, 6.0))
    plot_trajectory(traj, "uv", ax, max_paths=3)
    s1, s2 = eqs["r_s1"], eqs["r_s2"]
    draw_point(ax, s2.uv, name="eq:r_s2", color="tab:blue", ms=8, zorder=6,
               label=f"stable (r_s2, ψ_s2) = ({s2.r:.4f}, {s2.psi:.4f})")
    draw_point(ax, s1.uv, name="eq:r_s1", marker="x", color="tab:red", ms=9, mew=2, zorder=6,
               label=f"saddle (r_s1, ψ_s1) = ({s1.r:.4f}, {s1.psi:.4f})")
    draw_circle(ax, s2.r, name="r_s2", color="tab:blue", ls=":", lw=1.0, label=f"r = r_s2 = {s2.r:.4f}")
    p = traj.params
    ax.set_title(f"Three evaders, circle law, (u, v) frame: R = {p.R:g}, ω = {p.omega:g}, k = {p.k:g}")
    _legend_outside(ax)
    return fig, _values(traj, eqs)


def fig11a(ax=None, *, omega: float = OMEGA, quality="default"):
    """Fig 11(a): three evaders under the circle law in the xy frame (paper label
    ``multiple_pursuer_simulation_actual``): they converge onto the stable limit cycle L2
    (radius r_s2) inside the pursuer circle; the unstable cycle L1 (r_s1) is drawn too.
    ω = 1 by default (see the module docstring). Returns the figure."""
    return _fig11a(ax, omega=omega, quality=quality)[0]


def fig11b(ax=None, *, omega: float = OMEGA, quality="default"):
    """Fig 11(b): the run of Fig 11(a) in the (u, v) frame (paper label
    ``multiple_evader_simulation_transferred``): all three converge to (r_s2, ψ_s2); the
    saddle (r_s1, ψ_s1) is marked. Returns the figure."""
    return _fig11b(ax, omega=omega, quality=quality)[0]
