"""Reproduce the paper: one function per figure, the stated numbers, and a report.

Figure functions follow the ``ax=None`` convention (draw into ``ax`` or a new
Matplotlib figure) and return the figure; each computes its data with the library
(:func:`herdkit.simulate`, :func:`herdkit.equilibria`, :func:`herdkit.basin`) and
draws limit circles, equilibria and pursuer circles from those computed values.

Figures are numbered as issue 6 numbers them; :data:`FIGURES` gives each one's LaTeX
label in ``shared/paper/planar_herding.tex`` and its caption. ``herdkit reproduce``
(:func:`herdkit.paper.reproduce.reproduce`) writes them all with ``numbers.json`` and
a report.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Callable

from . import circle, roa, spiral, theory
from .circle import fig10, fig11
from .roa import fig3, fig4, fig12
from .spiral import fig5, fig6, fig7, fig8, fig9
from .theory import fig_cos_sin2, fig_cubic, fig_singh17

__all__ = [
    "FigureSpec",
    "FIGURES",
    "figure_names",
    "fig_cos_sin2",
    "fig_cubic",
    "fig_singh17",
    "fig3",
    "fig4",
    "fig12",
    "fig5",
    "fig6",
    "fig7",
    "fig8",
    "fig9",
    "fig10",
    "fig11",
]


@dataclass(frozen=True)
class FigureSpec:
    """One figure of the paper.

    ``make(ax=None, quality=...) -> (figure, values)`` computes and draws it; ``None``
    when herdkit cannot reproduce it yet, with ``missing`` saying why.
    """

    name: str
    title: str
    label: str
    caption: str
    make: Callable | None
    notes: tuple[str, ...] = ()
    missing: str = ""
    public: Callable | None = field(default=None, compare=False)


FIGURES: dict[str, FigureSpec] = {
    spec.name: spec
    for spec in (
        FigureSpec(
            "cos_sin2", "Graph of cos ψ sin² ψ", "singh15", "Graph for y = cos(ψ) sin²(ψ).",
            theory._fig_cos_sin2,
            ("The bound ±2/(3√3) and the maximum are found numerically; the lines y = k/(ωR³) for R = 2, k = 1 and "
             "ω = 1, 2 cut the curve at the circle-law equilibria's ψ (from herdkit.equilibria).",),
            public=fig_cos_sin2,
        ),
        FigureSpec(
            "cubic", "Graph of the circle-law cubic", "special_Graph_of_cubic_equation",
            "Graph of y = r³ − R² r + k/ω.", theory._fig_cubic,
            ("R = 2, k = 1, ω = 2 (the paper gives no values). Roots by the trigonometric closed form; extrema by "
             "numerical optimisation — they sit at ±R/√3 as the paper says, but y(−R/√3) = 2R³/(3√3) + k/ω, not the "
             "printed 4R³/(3√3) + k/ω (see numbers: cubic.max).",),
            public=fig_cubic,
        ),
        FigureSpec(
            "singh17", "Circle law: pursuer circle and limit cycles", "singh17",
            "Green: pursuer circle, red: unstable limit cycle, blue: stable limit cycle, dotted: estimation of ROA.",
            theory._fig_singh17,
            ("R = 2, k = 1, ω = 1 (the caption gives no values; these are the paper's ROA example of Section 5.4).",
             "Dotted: the optimised Lyapunov ellipse Ω_s (herdkit.roa.lyapunov.leader_ellipse), verified V̇ < 0 on "
             "the whole ellipse; it is a small part of the exact basin (errata E14; areas in Fig 12's numbers)."),
            public=fig_singh17,
        ),
        FigureSpec(
            "fig3", "Fig 3: S^i, the followers' region of attraction (brute force)", "fig:singh34",
            "Estimation of S^i in (u, v)-frame for κ = 1, ψ0(0) = 0, R = 2, k1 = 1, k = 1.", roa._fig3,
            ("Brute-force basin from herdkit.basin(case='follower'); ω = 2 (the caption gives none; the section's "
             "example uses ω = 2). Green: followers that converge to the common equilibrium; grey: escaped. The "
             "follower drawn is the basin cell nearest to Fig 8's second evader.",),
            public=fig3,
        ),
        FigureSpec(
            "fig4", "Fig 4: Ω0(κ), Ŝ and the brute-force S", "fig:singh22",
            "Estimation of S in (u, v)-frame for κ = 1, R* = 1.15, ω = 2, k = 1, k1 = 1, R = 2. Two separate "
            "trajectories starting from (1, 0) and (1, 0.5216) converge to (r0*(1), ψ0*(1)).",
            roa._fig4,
            ("Ω0(1): herdkit.roa.lyapunov.leader_ellipse; Ŝ: kappa_sweep over κ ∈ (0, c] (12 values by default, "
             "32 with --full); brute-force S: herdkit.basin(case='farthest') on ±1.25c.",
             "Unlike the paper's figure, Ω0(1) does not contain R(1): no quadratic Lyapunov ellipse does (errata E13); "
             "Ŝ is therefore tiny, while the brute-force S covers the whole drawn square (the disc r ≤ c and more; "
             "cells near the target that have not settled by t_final are grey): the paper's Remark that S is "
             "significantly larger than Ŝ, made quantitative.",
             "The caption's two starts are (r, ψ) = (1, 0) and (1, 0.5216); both converge (numbers: fig4.*)."),
            public=roa.fig4,
        ),
        FigureSpec(
            "fig5", "Fig 5: one evader, xy frame, ω = 2", "singh8",
            "Evader and pursuer trajectories in {x, y} coordinate frame for (a): R = 2, ω = 2, k = 1, k1 = 1, resulting "
            "in r0* = 0.4458 and R* = 1.149.", spiral._fig5, public=fig5,
        ),
        FigureSpec(
            "fig6", "Fig 6: one evader, xy frame, ω = 5", "singh9",
            "(b): R = 2, ω = 5, k = 1, k1 = 1, resulting in r0* = 0.2434 and R* = 0.9385.", spiral._fig6, public=fig6,
        ),
        FigureSpec(
            "fig7", "Fig 7: one evader, (r, ψ) frame, ω = 2 and 5", "singh10, singh11",
            "Trajectories in {r, ψ} frame for the two cases shown in Fig. 5–6: (a) ω = 2, r0* = 0.4458; "
            "(b) ω = 5, r0* = 0.2434.", spiral._fig7,
            ("The (r, ψ) frame is drawn as its Cartesian form (u, v) = (r cos ψ, r sin ψ).",), public=fig7,
        ),
        FigureSpec(
            "fig8", "Fig 8: two evaders, xy frame", "singh12",
            "Evader and pursuer trajectory for R = 2, κ = 1, ω = 2, k = 1, k1 = 1: (a) {x, y} coordinate frame.",
            spiral._fig8, public=fig8,
        ),
        FigureSpec(
            "fig9", "Fig 9: two evaders, (r, ψ) frame", "singh13",
            "(b) {r, ψ} frame. Text: all evaders converge to the common equilibrium point (r*, ψ*) = (0.4458, 1.1728).",
            spiral._fig9,
            ("ψ* is 1.1724, not 1.1728 (errata E1).",
             "The followers' second equilibrium, a saddle that Theorem 13 misses (errata E8), is marked ×."),
            public=fig9,
        ),
        FigureSpec(
            "fig10", "Fig 10: three evaders, circle law, xy frame", "multiple_pursuer_simulation_actual",
            "Evader and pursuer trajectories in (a): {x_s, y_s} coordinate frame for R = 2, ω = 2, and k = 1.",
            circle._fig10,
            ("Drawn at ω = 1: the equilibrium the text states, (0.2541, 1.4434), is the ω = 1 one; at the caption's "
             "ω = 2 it is (0.1255, 1.5080) (errata E2).",
             "The paper does not give the three starting positions; herdkit uses (0.5, 0.5), (−0.8, 0.3), (0.2, −0.9)."),
            public=fig10,
        ),
        FigureSpec(
            "fig11", "Fig 11: three evaders, circle law, (u, v) frame", "multiple_evader_simulation_transferred",
            "(b): {u_s, v_s} coordinate frame for R = 2, ω = 2, and k = 1. Text: all evaders converge to the common "
            "equilibrium point (r_s2*, ψ_s2*) = (0.2541, 1.4434).", circle._fig11,
            ("Drawn at ω = 1 (see Fig 10 and errata E2).",), public=fig11,
        ),
        FigureSpec(
            "fig12", "Fig 12: rotated Ω_s(θ) and their intersection (PI-ROA)", "ROA_interseaction",
            "(a) Rotated ROA in {x, y}-frame, (b) Intersection of all ROA represents a circle in {x, y}-frame.",
            roa._fig12,
            ("R = 2, k = 1, ω = 1 (Section 5.4). Ω_s: herdkit.roa.lyapunov.leader_ellipse; rotations: rotated(); "
             "the intersection over all θ is the disc of radius pi_roa_radius(Ω_s) (the pink circle of the paper).",
             "Green dashed: the exact PI-ROA from the saddle's stable manifold (herdkit.roa.manifold, errata E14), "
             "much larger (both radii in the numbers below)."),
            public=roa.fig12,
        ),
    )
}
"""Every figure of the paper's results, in the order of the report."""


def figure_names() -> list[str]:
    return list(FIGURES)
