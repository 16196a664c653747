"""Region-of-attraction figures: Fig 2 (Ω0(κ), Ŝ, brute-force S), Fig 3 (S^i, brute force)
and Fig 7 (rotated Ω_s(θ), PI-ROA), from :func:`herdkit.basin`,
:mod:`herdkit.roa.lyapunov` and :mod:`herdkit.roa.manifold`.
"""

from __future__ import annotations

import functools
import math

import numpy as np

from ..equilibria import equilibria
from ..plotting import draw_circle, draw_point, new_axes
from ..roa.basin import basin
from ..simulate import simulate
from ._common import CIRCLE, SPIRAL, params, quality_of

__all__ = ["fig2", "fig3", "fig7", "omega_s", "FIG3_OMEGA"]

FIG3_OMEGA = 2.0
"""The caption of Fig 3 gives no ω; the section's example (and Fig 2's caption) uses ω = 2."""


def _fig3(ax=None, *, quality="default", progress=None):
    q = quality_of(quality)
    p = params(SPIRAL, FIG3_OMEGA)
    kappa, psi0 = 1.0, 0.0
    res = basin(p, "follower", kappa=kappa, psi0=psi0, grid=q.basin_grid, t_final=q.basin_t_final)
    fig, ax = new_axes(ax, figsize=(8.5, 6.5))
    res.plot(ax=ax)
    basin_handles = [h for h in ax.get_legend().legend_handles if type(h).__name__ == "Rectangle"]
    eq = equilibria(p, kappa=kappa)[0]
    # The leader (red) and one follower started inside S^i (purple): the basin cell
    # nearest to the paper's follower of Fig 10, (-0.3535, 0.3535).
    X, Y = np.meshgrid(res.x, res.y)
    inside = res.in_basin
    target = np.array([-0.3535, 0.3535])
    d = np.hypot(X - target[0], Y - target[1])
    d[~inside] = np.inf
    i, j = np.unravel_index(np.argmin(d), d.shape)
    follower = (float(X[i, j]), float(Y[i, j]))
    leader = (kappa * math.cos(psi0), kappa * math.sin(psi0))
    traj = simulate(p, [leader, follower], 40.0, t_eval=np.linspace(0.0, 40.0, q.samples(40.0)))
    uv = traj.positions("uv")
    ax.plot(uv[:, 0, 0], uv[:, 0, 1], color="tab:red", lw=1.0, label="leader e0")
    ax.plot(uv[:, 1, 0], uv[:, 1, 1], color="tab:purple", lw=1.0, label="follower e_i in S^i")
    draw_circle(ax, eq.pursuer_radius, name="R*", color="tab:blue", lw=1.4, label=f"pursuer limit circle R* = {eq.pursuer_radius:.4f}")
    draw_point(ax, eq.uv, name="eq:common", color="k", ms=6, label=f"(r*, ψ*) = ({eq.r:.4f}, {eq.psi:.4f})")
    ax.set_title(f"S^i for κ = 1, ψ0(0) = 0, R = 2, k1 = 1, k = 1, ω = {p.omega:g} ({res.grid}×{res.grid} grid)")
    handles, _ = ax.get_legend_handles_labels()
    ax.legend(handles=basin_handles + handles, loc="upper left", bbox_to_anchor=(1.02, 1.0), fontsize="x-small",
              borderaxespad=0.0)
    values = {
        "omega": p.omega,
        "grid": res.grid,
        "basin_fraction": res.fraction,
        "basin_area": res.area,
        "extent": list(res.extent),
        "counts": res.counts(),
        "r*": eq.r,
        "psi*": eq.psi,
        "R*": eq.pursuer_radius,
        "follower_start": list(follower),
        "follower_final_r": float(traj.final_radii[1]),
        "basin_seconds": res.seconds,
    }
    return fig, values


def fig3(ax=None, *, quality="default"):
    """Fig 3: brute-force S^i(κ = 1, ψ0(0) = 0) in the (u, v) frame (paper label ``fig:singh34``):
    the follower basin of the common equilibrium from :func:`herdkit.basin`, the pursuer's
    start (R, 0), the leader's and one follower's trajectories, the pursuer limit circle R*.
    ω = 2 (the caption gives none). Returns the Matplotlib figure."""
    return _fig3(ax, quality=quality)[0]


# --------------------------------------------------------------------------- Lyapunov estimates

_ELLIPSE_OPTIONS = {
    # Coarser constraint and interior grids; verification keeps the library's minimum of 10^4 boundary points.
    "quick": {"n_verify": 10_000, "n_interior_angles": 180, "n_interior_radii": 20, "n_constraint": 120},
    "default": {},
    "full": {},
}
_SWEEP_KAPPAS = {"quick": 3, "default": 12, "full": 32}


@functools.lru_cache(maxsize=8)
def _ellipse(omega: float, k1: float, kappa: float | None, quality: str):
    from ..roa.lyapunov import leader_ellipse

    p = params(SPIRAL if k1 > 0 else CIRCLE, omega)
    return leader_ellipse(p, kappa, **_ELLIPSE_OPTIONS[quality])


@functools.lru_cache(maxsize=4)
def _sweep(quality: str):
    from ..roa.lyapunov import kappa_sweep

    p = params(SPIRAL, 2.0)
    return kappa_sweep(p, n=_SWEEP_KAPPAS[quality], n_angles=180 if quality == "quick" else 720, **_ELLIPSE_OPTIONS[quality])


def _closed(points):
    return np.vstack([points, points[:1]])


def _fig2(ax=None, *, quality="default"):
    from ..roa.lyapunov import kappa_upper_bound

    q = quality_of(quality)
    p = params(SPIRAL, 2.0)
    c = kappa_upper_bound(p)
    half = 1.25 * c
    res = basin(p, "farthest", grid=q.basin_grid, extent=(-half, half, -half, half), t_final=q.basin_t_final)
    ell = _ellipse(2.0, 1.0, 1.0, q.name)
    sweep = _sweep(q.name)
    eq = equilibria(p, kappa=1.0)[0]
    fig, ax = new_axes(ax, figsize=(10.0, 6.5))
    from matplotlib.colors import ListedColormap

    ax.imshow(np.where(res.in_basin, 1.0, np.nan), origin="lower", extent=res.extent, cmap=ListedColormap(["#cfe8ff"]),
              interpolation="nearest", aspect="equal")
    ax.fill([], [], color="#cfe8ff", label=f"brute-force S: {res.fraction:.1%} of the {res.grid}² grid converges")
    undecided = res.labels == -1
    if undecided.any():
        ax.imshow(np.where(undecided, 1.0, np.nan), origin="lower", extent=res.extent, cmap=ListedColormap(["#bbbbbb"]),
                  interpolation="nearest", aspect="equal")
        ax.fill([], [], color="#bbbbbb", label=f"undecided by t = {res.t_final:g} ({undecided.mean():.1%})")
    draw_circle(ax, c, name="c", color="tab:gray", ls="--", lw=1.0, label=f"r = c = ln(2k1²R²)/(2k1) = {c:.4f}")
    draw_circle(ax, 1.0, name="R(1)", color="k", lw=1.2, label="R(1) = {r = κ = 1}")
    b = _closed(ell.boundary(512))
    ax.fill(b[:, 0], b[:, 1], facecolor="none", edgecolor="tab:purple", hatch="////", lw=1.2,
            label=f"Ω0(1), {'verified' if ell.verified else 'NOT verified'} (area {ell.area:.4f})")
    for kappa, psi, inside in zip(sweep.kappas, sweep.psi0, sweep.inside):
        ax.plot(kappa * np.cos(psi[inside]), kappa * np.sin(psi[inside]), ".", color="tab:green", ms=2)
    ax.plot([], [], ".", color="tab:green", label=f"Ŝ: certified starts of the κ-sweep (area {sweep.area:.4f})")
    for r0, psi0, color in ((1.0, 0.0, "tab:red"), (1.0, 0.5216, "tab:orange")):
        tr = simulate(p, [(r0 * math.cos(psi0), r0 * math.sin(psi0))], 30.0, t_eval=np.linspace(0, 30, q.samples(30.0)))
        uv = tr.positions("uv")[:, 0]
        ax.plot(uv[:, 0], uv[:, 1], color=color, lw=1.0, label=f"from (r, ψ) = ({r0:g}, {psi0:g})")
    draw_point(ax, eq.uv, name="eq:common", color="k", ms=6, label=f"(r0*(1), ψ0*(1)) = ({eq.r:.4f}, {eq.psi:.4f})")
    ax.plot([0.0], [0.0], "x", color="k", ms=7)
    ax.set_xlabel("u")
    ax.set_ylabel("v")
    ax.set_xlim(-half, half)
    ax.set_ylim(-half, half)
    ax.set_title(f"Estimation of S: κ = 1, R* = {eq.pursuer_radius:.4f}, ω = 2, k = 1, k1 = 1, R = 2")
    ax.legend(loc="upper left", bbox_to_anchor=(1.02, 1.0), fontsize="x-small", borderaxespad=0.0)
    values = {
        "c": c,
        "R*(kappa=1)": eq.pursuer_radius,
        "omega0_1_area": ell.area,
        "omega0_1_verified": ell.verified,
        "omega0_1_contains_R(1)": bool(np.all(ell.contains(np.stack([np.cos(sweep.psi0[0]), np.sin(sweep.psi0[0])], -1)))),
        "S_hat_area": sweep.area,
        "sweep_kappas": len(sweep.kappas),
        "sweep_all_verified": all(e.verified for e in sweep.ellipses),
        "brute_force_S_area": res.area,
        "brute_force_S_fraction": res.fraction,
        "brute_force_S_extent": list(res.extent),
        "brute_force_undecided_fraction": float(np.mean(res.labels == -1)),
        "brute_force_grid": res.grid,
        "disc_area_pi_c2": math.pi * c * c,
    }
    return fig, values


def fig2(ax=None, *, quality="default"):
    """Fig 2: estimation of S for the farthest evader (paper label ``fig:singh22``): the
    optimised Lyapunov ellipse Ω0(1), the circle R(1), the union Ŝ of certified starts over
    the κ-sweep (:func:`herdkit.roa.lyapunov.kappa_sweep`) and the brute-force S
    (:func:`herdkit.basin`, case ``farthest``), with the caption's two trajectories.
    Returns the Matplotlib figure."""
    return _fig2(ax, quality=quality)[0]


def _fig7(ax=None, *, quality="default", omega: float = 1.0):
    from ..roa.lyapunov import pi_roa_radius, rotated
    from ..roa.manifold import circle_basin_boundary

    q = quality_of(quality)
    p = params(CIRCLE, omega)
    ell = _ellipse(omega, 0.0, None, q.name)
    radius = pi_roa_radius(ell)
    exact = circle_basin_boundary(p)
    if ax is None:
        from matplotlib.figure import Figure

        fig = Figure(figsize=(12.0, 5.8), layout="constrained")
        axes = fig.subplots(1, 2)
    else:
        axes = list(ax)
        fig = axes[0].figure
    a, b = axes
    thetas = (0.0, 0.5 * math.pi, math.pi, 1.5 * math.pi)
    colors = ("tab:purple", "tab:orange", "tab:green", "tab:brown")
    for theta, color in zip(thetas, colors):
        e = rotated(ell, theta)
        pts = _closed(e.boundary(256))
        a.plot(pts[:, 0], pts[:, 1], color=color, lw=1.4, label=f"Ω_s(θ = {theta / math.pi:g}π)")
        a.plot([p.R * math.cos(theta)], [p.R * math.sin(theta)], "s", color=color, ms=5)
    draw_circle(a, p.R, name="pursuer", color="0.4", ls=":", lw=0.8, label=f"pursuer circle R = {p.R:g} (■: pursuer at θ)")
    a.set_title(f"(a) rotated Ω_s(θ) in the xy frame (R = {p.R:g}, k = {p.k:g}, ω = {p.omega:g})")
    n_rot = 72
    for j in range(n_rot):
        pts = _closed(rotated(ell, 2 * math.pi * j / n_rot).boundary(128))
        b.plot(pts[:, 0], pts[:, 1], color="0.75", lw=0.4)
    b.plot([], [], color="0.75", lw=0.4, label=f"Ω_s(θ), {n_rot} rotations")
    draw_circle(b, radius, name="pi-roa", color="tab:pink", lw=2.0, label=f"∩θ Ω_s(θ): PI-ROA disc, radius {radius:.4f}")
    if exact.closed:
        draw_circle(b, exact.pi_roa_radius, name="exact-pi-roa", color="tab:green", ls="--", lw=1.2,
                    label=f"exact PI-ROA (stable manifold, errata E14), radius {exact.pi_roa_radius:.4f}")
    draw_circle(b, p.R, name="pursuer", color="0.4", ls=":", lw=0.8)
    b.set_title("(b) intersection of all Ω_s(θ): a disc (PI-ROA)")
    for axx in (a, b):
        axx.plot([0.0], [0.0], "x", color="k", ms=7)
        axx.set_aspect("equal")
        axx.set_xlabel("x")
        axx.set_ylabel("y")
        axx.legend(loc="lower left", fontsize="x-small")
    values = {
        "omega": omega,
        "omega_s_area": ell.area,
        "omega_s_verified": ell.verified,
        "pi_roa_radius": radius,
        "exact_basin_area": exact.area,
        "exact_pi_roa_radius": exact.pi_roa_radius,
    }
    return fig, values


def fig7(ax=None, *, quality="default", omega: float = 1.0):
    """Fig 7: circle-law ROA in the xy frame (paper label ``ROA_interseaction``): (a) the
    optimised ellipse Ω_s rotated by θ (``ROA1_ROA2``), (b) the intersection over θ, the
    PI-ROA disc (``ROA_intersection_2``), with the exact PI-ROA of the stable manifold for
    comparison. R = 2, k = 1, ω = 1 as in Section 5.4.
    ``ax``: None or a pair of axes. Returns the Matplotlib figure."""
    return _fig7(ax, quality=quality, omega=omega)[0]


def omega_s(omega: float = 1.0, quality="default"):
    """The circle law's optimised Lyapunov ellipse Ω_s (cached per ω and quality)."""
    return _ellipse(float(omega), 0.0, None, quality_of(quality).name)
