"""Every number the paper states, next to herdkit's value, the difference and a verdict.

A *stated number* is printed in the paper (e.g. r0* = 0.4458): herdkit's value, from
:func:`herdkit.equilibria` and cross-checked by :func:`herdkit.simulate`, reproduces it
when it rounds to the printed digits. A *formula value* is what one of the paper's
printed expressions gives at the example's parameters; it is compared with herdkit's
computation to a relative 1e-9. A *claim* (a trajectory converges, an ordering holds)
is checked numerically. Where they differ the reason comes from the errata
(``herdkit/paper/errata.md``, entry named in ``errata``) or, for findings made here, is
given in full. Figures and results are numbered as in the arXiv version (LaTeX counters
of the source); an id starts with the figure's name in :data:`herdkit.paper.FIGURES`.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, field
from typing import Any

import numpy as np

from ..equilibria import circle_roots_trigonometric, conditions, equilibria
from ..simulate import simulate
from ..stability import circle_law_eigenvalues, stability
from ._common import CIRCLE, FOLLOWER_START, LEADER_START, SPIRAL, params
from .theory import cos_sin2_values, cubic_values

__all__ = ["PaperNumber", "paper_numbers", "numbers_document", "verdict_for_printed"]

REPRODUCED, DIFFERS = "reproduced", "differs"
FORMULA_RTOL = 1e-9


@dataclass
class PaperNumber:
    """One number (or claim) of the paper with herdkit's value and the verdict.

    Attributes
    ----------
    id : str
        Stable key, e.g. ``"fig8a.r_star"``.
    where : str
        Where the paper states it (figure, caption or result, with its LaTeX label).
    quantity : str
        What it is, with the parameters.
    kind : {"stated", "formula", "claim"}
    printed : str
        The paper's text ("0.4458", "4R^3/(3 sqrt 3) + k/omega", ...).
    paper : float or None
        The printed value (for a formula: its value at the parameters; None for claims).
    herdkit : float or None
        herdkit's value (equilibria, closed forms, or the checked quantity of a claim).
    simulated : float or None
        The same from a simulation's final state, where one applies.
    difference : float or None
        herdkit − paper.
    verdict : {"reproduced", "differs"}
    reason : str
        Why it differs (or how it was reproduced, when that needs saying).
    errata : str or None
        The errata entry (``"E1"``...), or ``"new"`` for a finding made here.
    source : str
        The herdkit call that gives ``herdkit``.
    figures : list of str
        Figure names of :mod:`herdkit.paper` the number belongs to.
    """

    id: str
    where: str
    quantity: str
    kind: str
    printed: str
    paper: float | None
    herdkit: float | None
    simulated: float | None
    difference: float | None
    verdict: str
    reason: str
    errata: str | None
    source: str
    figures: list = field(default_factory=list)

    def to_dict(self) -> dict[str, Any]:
        return asdict(self)


def verdict_for_printed(value: float, printed: str) -> bool:
    """True when ``value`` rounds to the printed decimal ``printed`` (same number of decimals)."""
    decimals = len(printed.split(".")[1]) if "." in printed else 0
    return f"{value:.{decimals}f}" == printed or abs(value - float(printed)) <= 0.5 * 10.0**-decimals * (1 + 1e-9)


def _stated(id_, where, quantity, printed, herdkit, *, simulated=None, source, figures, reason_if_differs="",
            errata=None, reason_if_reproduced=""):
    paper = float(printed)
    ok = verdict_for_printed(herdkit, printed)
    return PaperNumber(
        id=id_, where=where, quantity=quantity, kind="stated", printed=printed, paper=paper, herdkit=float(herdkit),
        simulated=None if simulated is None else float(simulated), difference=float(herdkit) - paper,
        verdict=REPRODUCED if ok else DIFFERS, reason=reason_if_reproduced if ok else reason_if_differs,
        errata=None if ok and not reason_if_reproduced else errata, source=source, figures=list(figures),
    )


def _formula(id_, where, quantity, printed, paper, herdkit, *, source, figures, reason_if_differs="", errata=None):
    ok = abs(herdkit - paper) <= FORMULA_RTOL * max(1.0, abs(paper))
    return PaperNumber(
        id=id_, where=where, quantity=quantity, kind="formula", printed=printed, paper=float(paper), herdkit=float(herdkit),
        simulated=None, difference=float(herdkit) - float(paper), verdict=REPRODUCED if ok else DIFFERS,
        reason="" if ok else reason_if_differs, errata=None if ok else errata, source=source, figures=list(figures),
    )


def _claim(id_, where, quantity, printed, holds, herdkit, *, simulated=None, source, figures, reason, errata=None):
    return PaperNumber(
        id=id_, where=where, quantity=quantity, kind="claim", printed=printed, paper=None,
        herdkit=None if herdkit is None else float(herdkit), simulated=None if simulated is None else float(simulated),
        difference=None, verdict=REPRODUCED if holds else DIFFERS, reason=reason, errata=errata, source=source,
        figures=list(figures),
    )


def _settled(p, evaders, t_final):
    return simulate(p, evaders, t_final, t_eval=np.linspace(0.0, t_final, 201))


def paper_numbers(quality: str = "default") -> list[PaperNumber]:
    """Compute every entry (seconds: equilibrium solves, short simulations, one Lyapunov ellipse).

    ``quality`` sets the verification density of the Lyapunov ellipse Ω0(1) (see
    :mod:`herdkit.paper.roa`).
    """
    out: list[PaperNumber] = []
    kappa = math.hypot(*LEADER_START)

    # ---- Figs 8-9: one evader, spiral law
    for omega, r_txt, R_txt, fig_xy, lab in ((2.0, "0.4458", "1.149", "fig8a", "singh8"), (5.0, "0.2434", "0.9385", "fig8b", "singh9")):
        p = params(SPIRAL, omega)
        eq = equilibria(p, kappa=kappa)[0]
        tr = _settled(p, [LEADER_START], 80.0)
        src = f"herdkit.equilibria(HerdingParams(k=1, omega={omega:g}, R=2, k1=1), kappa={kappa:.7f})[0]"
        cap = f"Fig 8({fig_xy[-1]}) caption (label {lab})"
        out.append(_stated(f"{fig_xy}.r_star", cap, f"r0* (omega = {omega:g})", r_txt, eq.r, simulated=tr.final_radii[0],
                           source=src + ".r", figures=[fig_xy, "fig9"]))
        out.append(_stated(f"{fig_xy}.R_star", cap, f"R* (omega = {omega:g})", R_txt, eq.pursuer_radius,
                           simulated=tr.final_pursuer_radius, source=src + ".pursuer_radius", figures=[fig_xy]))
        sub, panel = ("singh10", "a") if omega == 2 else ("singh11", "b")
        out.append(_stated(f"fig9.r_star.omega{omega:g}", f"Fig 9({panel}) subcaption (label {sub})", f"r0* (omega = {omega:g})",
                           r_txt, eq.r, simulated=tr.final_radii[0], source=src + ".r", figures=["fig9"]))

    # ---- Fig 10: two evaders
    p = params(SPIRAL, 2.0)
    eq = equilibria(p, kappa=kappa)[0]
    tr = _settled(p, [LEADER_START, FOLLOWER_START], 80.0)
    src = f"herdkit.equilibria(HerdingParams(k=1, omega=2, R=2, k1=1), kappa={kappa:.7f})[0]"
    where = "Section 6.1.2 text on Fig 10 (labels singh12, singh13)"
    out.append(_stated("fig10b.r_star", where, "common r* of both evaders", "0.4458", eq.r,
                       simulated=float(tr.final_radii[np.argmax(np.abs(tr.final_radii - eq.r))]), source=src + ".r",
                       figures=["fig10a", "fig10b"]))
    eq_k1 = equilibria(p, kappa=1.0)[0]
    out.append(_stated(
        "fig10b.psi_star", where, "common psi* of both evaders", "1.1728", eq.psi, simulated=float(tr.final_psi[0]),
        source=src + ".psi", figures=["fig10a", "fig10b"], errata="E1",
        reason_if_differs=(
            f"herdkit gives psi* = {eq.psi:.6f} (simulation {tr.final_psi[0]:.6f}, both evaders; kappa = 1 exactly gives "
            f"{eq_k1.psi:.6f}); r* and R* agree to the printed digits, psi* does not. Not a kappa-rounding effect: "
            "probably a typo for 1.1724 or read off a run that had not settled (errata E1)."),
    ))

    # ---- Fig 2 caption: R* = 1.15 and two trajectories
    eq1 = equilibria(p, kappa=1.0)[0]
    out.append(_stated("fig2.R_star", "Fig 2 caption (label fig:singh22)", "R* for kappa = 1, omega = 2", "1.15",
                       eq1.pursuer_radius, source="herdkit.equilibria(HerdingParams(1, 2, 2, 1), kappa=1.0)[0].pursuer_radius",
                       figures=["fig2"]))
    for name, (r0, psi0) in (("start_1_0", (1.0, 0.0)), ("start_1_0.5216", (1.0, 0.5216))):
        start = (r0 * math.cos(psi0), r0 * math.sin(psi0))
        trc = _settled(p, [start], 80.0)
        err = float(np.hypot(trc.final_radii[0] - eq1.r, trc.final_psi[0] - eq1.psi))
        note = ""
        if psi0 != 0.0:
            alt = _settled(p, [(1.0, 0.5216)], 80.0)
            alt_eq = equilibria(p, kappa=alt.kappa)[0]
            note = (f" Read as (u, v) = (1, 0.5216) the start has r = {alt.kappa:.4f} != kappa = 1 and converges to "
                    f"r0*({alt.kappa:.4f}) = {alt_eq.r:.4f} instead, so the caption's pair is (r, psi).")
        out.append(_claim(
            f"fig2.{name}", "Fig 2 caption (label fig:singh22)",
            f"trajectory from (r, psi) = ({r0:g}, {psi0:g}) converges to (r0*(1), psi0*(1))",
            f"starts at ({r0:g}, {psi0:g}) converge to (r0*(1), psi0*(1))", err < 1e-6, eq1.r, simulated=trc.final_radii[0],
            source="herdkit.simulate(..., t_final=80) vs herdkit.equilibria(..., kappa=1.0)",
            figures=["fig2"], reason=f"final distance in (r, psi) to the equilibrium: {err:.2e}.{note}",
        ))

    from .roa import _ellipse

    ell = _ellipse(2.0, 1.0, 1.0, quality)
    psi_grid = np.linspace(-np.pi, np.pi, 720, endpoint=False)
    on_r1 = np.stack([np.cos(psi_grid), np.sin(psi_grid)], axis=-1)
    admitted = float(np.mean(ell.contains(on_r1)))
    out.append(_claim(
        "fig2.R1_in_Omega0", "Section 3.2 (Estimation of Stable Region) on Fig 2 (label fig:singh22)",
        "R(1) = {r = 1} is contained in the optimised ellipse Omega0(1)", "R(1) subset of Omega0(1)",
        ell.verified and admitted == 1.0, ell.area,
        source="herdkit.roa.lyapunov.leader_ellipse(HerdingParams(1, 2, 2, 1), 1.0); herdkit value: its area",
        figures=["fig2"], errata="E13" if admitted < 1.0 else None,
        reason=(f"herdkit's optimised, verified Omega0(1) has area {ell.area:.4f} and admits {admitted:.1%} of the starts "
                "on r = 1; no quadratic Lyapunov ellipse contains R(1) (a scan of 291,600 ellipses, errata E13). "
                "Every start on r = 1 converges in simulation all the same: the claim holds for the true region of "
                "attraction, not for its ellipse estimate." if admitted < 1.0 else "R(1) lies in Omega0(1)."),
    ))

    # ---- Fig 11: circle law, three evaders
    pc2, pc1 = params(CIRCLE, 2.0), params(CIRCLE, 1.0)
    s2_w2 = {e.label: e for e in equilibria(pc2)}["r_s2"]
    s2_w1 = {e.label: e for e in equilibria(pc1)}["r_s2"]
    from ._common import CIRCLE_STARTS

    trc = simulate(pc1, CIRCLE_STARTS, 200.0, t_eval=np.linspace(0.0, 200.0, 201))
    where = "Section 6.2 text on Fig 11(b) (label multiple_evader_simulation_transferred; caption: R = 2, omega = 2, k = 1)"
    for key, printed, v2, v1, sim in (
        ("r_s2", "0.2541", s2_w2.r, s2_w1.r, float(np.mean(trc.final_radii))),
        ("psi_s2", "1.4434", s2_w2.psi, s2_w1.psi, float(np.mean(trc.final_psi))),
    ):
        entry = _stated(
            f"fig11b.{key}", where, f"{key} at the caption's omega = 2", printed, v2,
            source="herdkit.equilibria(HerdingParams(k=1, omega=2, R=2, k1=0.0)), label r_s2",
            figures=["fig11a", "fig11b"], errata="E2",
            reason_if_differs=(
                f"at the caption's omega = 2 the stable equilibrium has {key} = {v2:.6f}; the printed {printed} is the "
                f"omega = 1 value ({v1:.6f}, simulated {sim:.6f} by the three evaders of Fig 11 drawn at omega = 1), "
                "the parameters of the paper's ROA example: caption and numbers come from different runs (errata E2)."),
        )
        entry.simulated = sim
        out.append(entry)
        out.append(_stated(f"fig11b.{key}.omega1", where, f"{key} at omega = 1 (the value the text's numbers match)", printed, v1,
                           simulated=sim, source="herdkit.equilibria(HerdingParams(k=1, omega=1, R=2, k1=0.0))",
                           figures=["fig11a", "fig11b"], reason_if_reproduced="reproduced at omega = 1, not at the caption's omega = 2 (errata E2).",
                           errata="E2"))

    # ---- Section 5: cos psi sin^2 psi (Fig 4) and the cubic (Fig 5)
    cs = cos_sin2_values()
    bound = 2.0 / (3.0 * math.sqrt(3.0))
    out.append(_formula("fig4.max", "Section 5.1.1 (Fig 4, label singh15) and Lemma 18", "max of cos psi sin^2 psi",
                        "2/(3 sqrt 3)", bound, cs["max"], source="bounded numerical maximisation on (0, pi/2)",
                        figures=["fig4"]))
    cv = cubic_values(2.0)
    R, q = 2.0, 0.5
    out.append(_formula("fig5.argmin", "Lemma 19 proof (Fig 5, label special_Graph_of_cubic_equation)",
                        "minimum of y = r^3 - R^2 r + k/omega at r = R/sqrt 3 (R = 2, omega = 2)", "R/sqrt 3",
                        R / math.sqrt(3.0), cv["argmin"], source="bounded numerical minimisation of cubic_residual",
                        figures=["fig5"]))
    out.append(_formula("fig5.argmax", "Lemma 19 proof", "maximum at r = -R/sqrt 3", "-R/sqrt 3", -R / math.sqrt(3.0),
                        cv["argmax"], source="bounded numerical maximisation of cubic_residual", figures=["fig5"]))
    out.append(_formula("fig5.min", "Lemma 19 proof", "y(R/sqrt 3) (R = 2, k = 1, omega = 2)", "-2R^3/(3 sqrt 3) + k/omega",
                        -2 * R**3 / (3 * math.sqrt(3.0)) + q, cv["min"], source="cubic_residual at the numerical minimum",
                        figures=["fig5"]))
    out.append(_formula(
        "fig5.max", "Lemma 19 proof", "y(-R/sqrt 3) (R = 2, k = 1, omega = 2)", "4R^3/(3 sqrt 3) + k/omega",
        4 * R**3 / (3 * math.sqrt(3.0)) + q, cv["max"], source="cubic_residual at the numerical maximum", figures=["fig5"],
        errata="E15",
        reason_if_differs=(
            "y(-R/sqrt 3) = -R^3/(3 sqrt 3) + R^3/sqrt 3 + k/omega = 2R^3/(3 sqrt 3) + k/omega "
            f"= {2 * R**3 / (3 * math.sqrt(3.0)) + q:.6f}; the printed 4R^3/(3 sqrt 3) is a slip. The conclusion "
            "(y(-R/sqrt 3) > 0, a maximum) holds (errata E15)."),
    ))
    roots = circle_roots_trigonometric(pc2)
    order = [R, roots[0], R / math.sqrt(3.0), roots[1], 0.0, roots[2]]
    out.append(_claim("lemma19.order", "Lemma 19 (label special_lem_threeroots)",
                      "R > r_s1 > R/sqrt 3 > r_s2 > 0 > r_s3 (R = 2, k = 1, omega = 2)", "R > r_s1 > R/sqrt 3 > r_s2 > 0 > r_s3",
                      all(a > b for a, b in zip(order, order[1:])), roots[1],
                      source="herdkit.equilibria.circle_roots_trigonometric(HerdingParams(1, 2, 2, 0.0))", figures=["fig5"],
                      reason="roots " + ", ".join(f"{x:.6f}" for x in roots) + "."))

    # ---- Theorem 23: the circle-law Jacobian and its eigenvalues (R = 2, omega = 2, k = 1)
    st = stability(pc2, s2_w2)
    psi = s2_w2.psi
    printed_21 = -1.0 * R**2 * math.cos(psi) ** 2 / (R * math.sin(psi)) ** 2
    out.append(_formula(
        "thm23.J21", "Theorem 23 proof (label thm:stability)", "Jacobian entry J(2,1) at (r_s2, psi_s2), R = 2, omega = 2, k = 1",
        "-k R^2 cos^2 psi / (R sin psi)^2", printed_21, float(st.jacobian[1, 0]),
        source="herdkit.stability(HerdingParams(1, 2, 2, 0.0), r_s2).jacobian[1, 0]", figures=[], errata="E3",
        reason_if_differs="the correct entry is -k/(r_s R sin psi_s)^2 = -k/(R^4 cos^2 psi sin^2 psi), which the model's "
        "numeric Jacobian confirms (errata E3); the printed eigenvalues are nevertheless right.",
    ))
    lam_paper = circle_law_eigenvalues(pc2, s2_w2.r)
    lam = st.eigenvalues
    out.append(_formula("thm23.eig_real", "Theorem 23, eq. special_eigen_value", "Re lambda at (r_s2, psi_s2), omega = 2",
                        "(-k +- sqrt(9k^2 - 4 omega^2 (R^2 - r^2)^3)) / (2 (R^2 - r^2)^(3/2))", float(lam_paper[0].real),
                        float(lam[0].real), source="herdkit.stability(...).eigenvalues (of the model's Jacobian)", figures=[]))
    out.append(_formula("thm23.eig_imag", "Theorem 23, eq. special_eigen_value", "Im lambda (absolute value) at (r_s2, psi_s2), omega = 2",
                        "same formula", abs(float(lam_paper[0].imag)), abs(float(lam[0].imag)),
                        source="herdkit.stability(...).eigenvalues", figures=[]))

    # ---- the example satisfies the paper's sufficient conditions
    cond = conditions(params(SPIRAL, 2.0), kappa)
    out.append(_claim("conditions.spiral_example", "Section 3.2 (the example of Figs 2, 3 and 8-10)",
                      "2 k1^2 R^2 > 1 and kappa < ln(2 k1^2 R^2)/(2 k1) for R = 2, k1 = 1, kappa = 1",
                      "the example satisfies the conditions", cond["spiral_gain"].holds and cond["kappa_bound"].holds,
                      cond["kappa_bound"].bound, source="herdkit.conditions(HerdingParams(1, 2, 2, 1), kappa)",
                      figures=["fig8a", "fig10a"],
                      reason=f"2 k1^2 R^2 = {cond['spiral_gain'].value:g} > 1; kappa = {kappa:.5f} < {cond['kappa_bound'].bound:.6f}."))
    return _in_paper_order(out)


def _in_paper_order(entries: list[PaperNumber]) -> list[PaperNumber]:
    """Entries of a figure (id ``figN...``) in the order of :data:`herdkit.paper.FIGURES`, then the others."""
    from . import FIGURES

    rank = {name: i for i, name in enumerate(FIGURES)}
    return sorted(entries, key=lambda e: rank.get(e.id.split(".")[0], len(rank)))


def numbers_document(entries: list[PaperNumber] | None = None, *, quality: str = "default") -> dict[str, Any]:
    """The ``numbers.json`` object: entries plus counts."""
    from .._version import __version__

    entries = paper_numbers(quality) if entries is None else entries
    counts = {REPRODUCED: 0, DIFFERS: 0}
    for e in entries:
        counts[e.verdict] += 1
    return {
        "herdkit_version": __version__,
        "description": __doc__.strip().splitlines()[0],
        "verdict_rule": (
            "stated: herdkit's value rounds to the printed digits; formula: relative difference <= 1e-9; "
            "claim: checked numerically (see reason)."
        ),
        "counts": counts,
        "numbers": [e.to_dict() for e in entries],
    }
