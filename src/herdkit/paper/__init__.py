"""Reproduce the paper: one function per figure, the stated numbers, and a report.

Figure functions follow the ``ax=None`` convention (draw into ``ax`` or a new
Matplotlib figure) and return the figure; each computes its data with the library
(:func:`herdkit.simulate`, :func:`herdkit.equilibria`, :func:`herdkit.basin`) and
draws limit circles, equilibria and pursuer circles from those computed values.

Figures are numbered as in the arXiv version of the paper (LaTeX counters of the
source, sub-figures (a), (b)): ``fig2`` is Fig 2, ``fig8a`` is Fig 8(a). A figure whose
two panels herdkit draws as one picture has one function (``fig7``, ``fig9``); the
others have one per sub-figure (``fig8a``, ``fig8b``, ``fig10a``, ``fig10b``, ``fig11a``,
``fig11b``). Fig 1, a sketch of the set-up, is not a result and is not drawn.
:data:`FIGURES` gives each one's LaTeX label and caption. ``herdkit reproduce``
(:func:`herdkit.paper.reproduce.reproduce`) writes them all with ``numbers.json`` and
a report.
"""

from __future__ import annotations

import re
from dataclasses import dataclass, field
from typing import Callable

from . import circle, roa, spiral, theory
from .circle import fig11a, fig11b
from .roa import fig2, fig3, fig7
from .spiral import fig8a, fig8b, fig9, fig10a, fig10b
from .theory import fig4, fig5, fig6

__all__ = [
    "FigureSpec",
    "FIGURES",
    "figure_names",
    "fig2",
    "fig3",
    "fig4",
    "fig5",
    "fig6",
    "fig7",
    "fig8a",
    "fig8b",
    "fig9",
    "fig10a",
    "fig10b",
    "fig11a",
    "fig11b",
]


@dataclass(frozen=True)
class FigureSpec:
    """One figure (or sub-figure) of the paper.

    ``name`` is ``fig`` and the paper's figure number, with the sub-figure's letter when
    the sub-figures are drawn separately (``fig8a``). ``label`` is the LaTeX label of
    the figure or sub-figure. ``make(ax=None, quality=...) -> (figure, values)``
    computes and draws it; ``None`` when herdkit cannot reproduce it yet, with
    ``missing`` saying why.
    """

    name: str
    title: str
    label: str
    caption: str
    make: Callable | None
    notes: tuple[str, ...] = ()
    missing: str = ""
    public: Callable | None = field(default=None, compare=False)

    @property
    def number(self) -> str:
        """The paper's figure number: ``"8(a)"`` for ``fig8a``, ``"7"`` for ``fig7``."""
        m = re.fullmatch(r"fig(\d+)([a-z]?)", self.name)
        if m is None:
            raise ValueError(f"figure name {self.name!r} is not fig<number>[<letter>]")
        return m.group(1) + (f"({m.group(2)})" if m.group(2) else "")


FIGURES: dict[str, FigureSpec] = {
    spec.name: spec
    for spec in (
        FigureSpec(
            "fig2", "Fig 2: Ω0(κ), Ŝ and the brute-force S", "fig:singh22",
            "Estimation of S in (u, v)-frame for κ = 1, R* = 1.15, ω = 2, k = 1, k1 = 1, R = 2. Two separate "
            "trajectories starting from (1, 0) and (1, 0.5216) converge to (r0*(1), ψ0*(1)).",
            roa._fig2,
            ("Ω0(1): herdkit.roa.lyapunov.leader_ellipse; Ŝ: kappa_sweep over κ ∈ (0, c] (12 values by default, "
             "32 with --full); brute-force S: herdkit.basin(case='farthest') on ±1.25c.",
             "Unlike the paper's figure, Ω0(1) does not contain R(1): no quadratic Lyapunov ellipse does (errata E13); "
             "Ŝ is therefore tiny, while the brute-force S covers the whole drawn square (the disc r ≤ c and more; "
             "cells near the target that have not settled by t_final are grey): Remark 11's statement that S is "
             "significantly larger than Ŝ, made quantitative.",
             "The caption's two starts are (r, ψ) = (1, 0) and (1, 0.5216); both converge (numbers: fig2.*)."),
            public=fig2,
        ),
        FigureSpec(
            "fig3", "Fig 3: S^i, the followers' region of attraction (brute force)", "fig:singh34",
            "Estimation of S^i in (u, v)-frame for κ = 1, ψ0(0) = 0, R = 2, k1 = 1, k = 1.", roa._fig3,
            ("Brute-force basin from herdkit.basin(case='follower'); ω = 2 (the caption gives none; the section's "
             "example uses ω = 2). Green: followers that converge to the common equilibrium; grey: escaped. The "
             "follower drawn is the basin cell nearest to Fig 10's second evader.",),
            public=fig3,
        ),
        FigureSpec(
            "fig4", "Fig 4: graph of cos ψ sin² ψ", "singh15", "Graph for y = cos(ψ) sin²(ψ).",
            theory._fig4,
            ("The bound ±2/(3√3) and the maximum are found numerically; the lines y = k/(ωR³) for R = 2, k = 1 and "
             "ω = 1, 2 cut the curve at the circle-law equilibria's ψ (from herdkit.equilibria).",),
            public=fig4,
        ),
        FigureSpec(
            "fig5", "Fig 5: graph of the circle-law cubic", "special_Graph_of_cubic_equation",
            "Graph of y = r³ − R² r + k/ω.", theory._fig5,
            ("R = 2, k = 1, ω = 2 (the paper gives no values). Roots by the trigonometric closed form; extrema by "
             "numerical optimisation — they sit at ±R/√3 as the paper says, but y(−R/√3) = 2R³/(3√3) + k/ω, not the "
             "printed 4R³/(3√3) + k/ω (see numbers: fig5.max; errata E15).",),
            public=fig5,
        ),
        FigureSpec(
            "fig6", "Fig 6: circle law, pursuer circle and limit cycles", "singh17",
            "Green: pursuer circle, red: unstable limit cycle, blue: stable limit cycle, dotted: estimation of ROA.",
            theory._fig6,
            ("R = 2, k = 1, ω = 1 (the caption gives no values; these are the paper's ROA example of Section 5.4).",
             "Dotted: the optimised Lyapunov ellipse Ω_s (herdkit.roa.lyapunov.leader_ellipse), verified V̇ < 0 on "
             "the whole ellipse; it is a small part of the exact basin (errata E14; areas in Fig 7's numbers)."),
            public=fig6,
        ),
        FigureSpec(
            "fig7", "Fig 7: (a) rotated Ω_s(θ), (b) their intersection (PI-ROA)", "ROA_interseaction",
            "(a) Rotated ROA in {x, y}-frame, (b) Intersection of all ROA represents a circle in {x, y}-frame.",
            roa._fig7,
            ("Both panels in one picture (sub-figure labels ROA1_ROA2 and ROA_intersection_2).",
             "R = 2, k = 1, ω = 1 (Section 5.4). Ω_s: herdkit.roa.lyapunov.leader_ellipse; rotations: rotated(); "
             "the intersection over all θ is the disc of radius pi_roa_radius(Ω_s) (the pink circle of the paper).",
             "Green dashed: the exact PI-ROA from the saddle's stable manifold (herdkit.roa.manifold, errata E14), "
             "much larger (both radii in the numbers below)."),
            public=fig7,
        ),
        FigureSpec(
            "fig8a", "Fig 8(a): one evader, xy frame, ω = 2", "singh8",
            "Evader and pursuer trajectories in {x, y} coordinate frame for (a): R = 2, ω = 2, k = 1, k1 = 1, resulting "
            "in r0* = 0.4458 and R* = 1.149.", spiral._fig8a, public=fig8a,
        ),
        FigureSpec(
            "fig8b", "Fig 8(b): one evader, xy frame, ω = 5", "singh9",
            "(b): R = 2, ω = 5, k = 1, k1 = 1, resulting in r0* = 0.2434 and R* = 0.9385.", spiral._fig8b,
            public=fig8b,
        ),
        FigureSpec(
            "fig9", "Fig 9: one evader, (r, ψ) frame, (a) ω = 2, (b) ω = 5", "single_pursuer_simulation_transferred",
            "Trajectories in {r, ψ} frame for the two cases shown in Fig. 8: (a) ω = 2, r0* = 0.4458; "
            "(b) ω = 5, r0* = 0.2434.", spiral._fig9,
            ("Both panels in one picture (sub-figure labels singh10 and singh11).",
             "The (r, ψ) frame is drawn as its Cartesian form (u, v) = (r cos ψ, r sin ψ)."), public=fig9,
        ),
        FigureSpec(
            "fig10a", "Fig 10(a): two evaders, xy frame", "singh12",
            "Evader and pursuer trajectory for R = 2, κ = 1, ω = 2, k = 1, k1 = 1: (a) {x, y} coordinate frame.",
            spiral._fig10a, public=fig10a,
        ),
        FigureSpec(
            "fig10b", "Fig 10(b): two evaders, (r, ψ) frame", "singh13",
            "(b) {r, ψ} frame. Text: all evaders converge to the common equilibrium point (r*, ψ*) = (0.4458, 1.1728).",
            spiral._fig10b,
            ("ψ* is 1.1724, not 1.1728 (errata E1).",
             "The followers' second equilibrium, a saddle that Theorem 13 misses (errata E8), is marked ×."),
            public=fig10b,
        ),
        FigureSpec(
            "fig11a", "Fig 11(a): three evaders, circle law, xy frame", "multiple_pursuer_simulation_actual",
            "Evader and pursuer trajectories in (a): {x_s, y_s} coordinate frame for R = 2, ω = 2, and k = 1.",
            circle._fig11a,
            ("Drawn at ω = 1: the equilibrium the text states, (0.2541, 1.4434), is the ω = 1 one; at the caption's "
             "ω = 2 it is (0.1255, 1.5080) (errata E2).",
             "The paper does not give the three starting positions; herdkit uses (0.5, 0.5), (−0.8, 0.3), (0.2, −0.9)."),
            public=fig11a,
        ),
        FigureSpec(
            "fig11b", "Fig 11(b): three evaders, circle law, (u, v) frame", "multiple_evader_simulation_transferred",
            "(b): {u_s, v_s} coordinate frame for R = 2, ω = 2, and k = 1. Text: all evaders converge to the common "
            "equilibrium point (r_s2*, ψ_s2*) = (0.2541, 1.4434).", circle._fig11b,
            ("Drawn at ω = 1 (see Fig 11(a) and errata E2).",), public=fig11b,
        ),
    )
}
"""Every figure of the paper's results, in the paper's order (Fig 1, the set-up sketch, is not one)."""


def figure_names() -> list[str]:
    return list(FIGURES)
