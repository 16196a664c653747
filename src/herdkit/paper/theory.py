"""Figs 4-6, the circle law's theory (Section 5): cos psi sin^2 psi, the cubic, and the limit cycles.

Every line and point drawn is computed by the library (:mod:`herdkit.equilibria`)
or numerically here (extrema by bounded minimisation), never typed in.
"""

from __future__ import annotations

import math

import numpy as np
from scipy.optimize import minimize_scalar

from ..equilibria import CIRCLE_EXISTENCE_BOUND, circle_roots_trigonometric, cubic_residual, equilibria
from ..plotting import draw_circle, draw_point, new_axes
from ._common import CIRCLE, params

__all__ = ["fig4", "fig5", "fig6", "cos_sin2_values", "cubic_values"]


def _max_on(f, lo: float, hi: float) -> tuple[float, float]:
    res = minimize_scalar(lambda x: -f(x), bounds=(lo, hi), method="bounded", options={"xatol": 1e-12})
    return float(res.x), float(-res.fun)


def cos_sin2_values(omegas=(1.0, 2.0)) -> dict:
    """Numerical extrema of cos psi sin^2 psi and, per omega, k/(omega R^3) and its two solutions."""
    g = lambda psi: math.cos(psi) * math.sin(psi) ** 2  # noqa: E731
    psi_max, y_max = _max_on(g, 0.0, math.pi / 2)
    psi_min, y_min_neg = _max_on(lambda x: -g(x), math.pi / 2, math.pi)
    out = {
        "psi_max": psi_max,
        "max": y_max,
        "psi_min": psi_min,
        "min": -y_min_neg,
        "bound": CIRCLE_EXISTENCE_BOUND,
        "cases": [],
    }
    for w in omegas:
        p = params(CIRCLE, w)
        eqs = equilibria(p)
        out["cases"].append(
            {"omega": w, "ratio": p.k / (p.omega * p.R**3), "psi": {e.label: e.psi for e in eqs}, "equilibria": eqs}
        )
    return out


def _fig4(ax=None, *, omegas=(1.0, 2.0), quality="default"):
    data = cos_sin2_values(omegas)
    fig, ax = new_axes(ax, figsize=(6.5, 4.5))
    psi = np.linspace(-math.pi, math.pi, 2001)
    (curve,) = ax.plot(psi, np.cos(psi) * np.sin(psi) ** 2, color="k", lw=1.5, label=r"$\cos\psi\,\sin^2\psi$")
    curve.set_gid("curve:cos_sin2")
    for sign, name in ((1, "bound+"), (-1, "bound-")):
        line = ax.axhline(sign * data["bound"], color="tab:gray", ls="--", lw=1,
                          label=r"$\pm 2/(3\sqrt{3})$ = " + f"±{data['bound']:.4f}" if sign > 0 else None)
        line.set_gid(f"hline:{name}")
    draw_point(ax, (data["psi_max"], data["max"]), name="max", marker="^", color="tab:gray", ms=6)
    colors = ["tab:purple", "tab:orange", "tab:green"]
    for c, case in zip(colors, data["cases"]):
        line = ax.axhline(case["ratio"], color=c, lw=1, label=f"k/(ωR³) = {case['ratio']:.4f} (ω = {case['omega']:g})")
        line.set_gid(f"hline:ratio:omega={case['omega']:g}")
        for e in case["equilibria"]:
            draw_point(ax, (e.psi, case["ratio"]), name=f"psi:{e.label}:omega={case['omega']:g}", color=c, ms=5)
    ax.set_xlabel("ψ")
    ax.set_ylabel("y")
    ax.set_xlim(-math.pi, math.pi)
    ax.set_title("y = cos ψ sin² ψ: circle-law equilibria where y = k/(ωR³)  (R = 2, k = 1)")
    ax.set_ylim(-0.62, 0.45)
    ax.legend(loc="lower center", fontsize="small", ncol=2)
    values = {
        "max_cos_sin2": data["max"],
        "argmax_psi": data["psi_max"],
        "min_cos_sin2": data["min"],
        "bound_2_over_3sqrt3": data["bound"],
    }
    for case in data["cases"]:
        for label, v in case["psi"].items():
            values[f"psi_{label}(omega={case['omega']:g})"] = v
    return fig, values


def fig4(ax=None, *, omegas=(1.0, 2.0), quality="default"):
    """Fig 4: graph of y = cos ψ sin² ψ with the bound ±2/(3√3) and the lines y = k/(ωR³) (paper label
    ``singh15``).

    The equilibria's ψ (from :func:`herdkit.equilibria`) are marked where the lines cut the curve.
    Returns the Matplotlib figure.
    """
    return _fig4(ax, omegas=omegas, quality=quality)[0]


def cubic_values(omega: float = 2.0) -> dict:
    """Roots (all three, trigonometric form), numerical extrema and extreme values of r³ − R²r + k/ω."""
    p = params(CIRCLE, omega)
    f = lambda r: float(cubic_residual(r, p))  # noqa: E731
    r_max, y_max = _max_on(f, -p.R, 0.0)
    r_min, y_min_neg = _max_on(lambda r: -f(r), 0.0, p.R)
    roots = circle_roots_trigonometric(p)
    return {
        "params": p,
        "roots": {"r_s1": float(roots[0]), "r_s2": float(roots[1]), "r_s3": float(roots[2])},
        "argmax": r_max,
        "max": y_max,
        "argmin": r_min,
        "min": -y_min_neg,
    }


def _fig5(ax=None, *, omega: float = 2.0, quality="default"):
    data = cubic_values(omega)
    p = data["params"]
    fig, ax = new_axes(ax, figsize=(6.5, 4.5))
    r = np.linspace(-1.25 * p.R, 1.25 * p.R, 2001)
    (curve,) = ax.plot(r, cubic_residual(r, p), color="k", lw=1.5, label=r"$y = r^3 - R^2 r + k/\omega$")
    curve.set_gid("curve:cubic")
    ax.axhline(0.0, color="tab:gray", lw=0.8)
    colors = {"r_s1": "tab:red", "r_s2": "tab:blue", "r_s3": "tab:gray"}
    for name, root in data["roots"].items():
        draw_point(ax, (root, 0.0), name=f"root:{name}", color=colors[name], label=f"{name} = {root:.4f}")
    draw_point(ax, (data["argmax"], data["max"]), name="max", marker="^", color="tab:green",
               label=f"max at r = {data['argmax']:.4f} (−R/√3), y = {data['max']:.4f}")
    draw_point(ax, (data["argmin"], data["min"]), name="min", marker="v", color="tab:green",
               label=f"min at r = {data['argmin']:.4f} (R/√3), y = {data['min']:.4f}")
    for x, name in ((data["argmax"], "argmax"), (data["argmin"], "argmin")):
        ax.axvline(x, color="tab:green", ls=":", lw=0.8).set_gid(f"vline:{name}")
    ax.set_xlabel("r")
    ax.set_ylabel("y")
    ax.set_ylim(-1.8 * abs(data["min"]), 1.8 * abs(data["max"]))
    ax.set_title(f"The circle-law cubic: R = {p.R:g}, k = {p.k:g}, ω = {p.omega:g}")
    ax.legend(loc="lower right", fontsize="small")
    values = {**data["roots"], "argmax": data["argmax"], "max": data["max"], "argmin": data["argmin"], "min": data["min"]}
    return fig, values


def fig5(ax=None, *, omega: float = 2.0, quality="default"):
    """Fig 5: graph of y = r³ − R²r + k/ω with its three roots and its extrema (paper label
    ``special_Graph_of_cubic_equation``); R = 2, k = 1. Extrema found numerically (they
    sit at ±R/√3). Returns the Matplotlib figure."""
    return _fig5(ax, omega=omega, quality=quality)[0]


def _fig6(ax=None, *, omega: float = 1.0, quality="default"):
    p = params(CIRCLE, omega)
    eqs = {e.label: e for e in equilibria(p)}
    fig, ax = new_axes(ax)
    s2, s1 = eqs["r_s2"], eqs["r_s1"]
    draw_circle(ax, s2.pursuer_radius, name="pursuer", color="tab:green", label=f"pursuer circle R = {s2.pursuer_radius:.4f}")
    draw_circle(ax, s1.r, name="r_s1", color="tab:red", label=f"unstable limit cycle r_s1 = {s1.r:.4f}")
    draw_circle(ax, s2.r, name="r_s2", color="tab:blue", label=f"stable limit cycle r_s2 = {s2.r:.4f}")
    draw_point(ax, s1.uv, name="eq:r_s1", color="tab:red", label=f"(r_s1, ψ_s1) = ({s1.r:.4f}, {s1.psi:.4f})")
    draw_point(ax, s2.uv, name="eq:r_s2", color="tab:blue", label=f"(r_s2, ψ_s2) = ({s2.r:.4f}, {s2.psi:.4f})")
    draw_point(ax, (s2.pursuer_radius, 0.0), name="pursuer", marker="s", color="tab:green", ms=6)
    from .roa import omega_s

    ell = omega_s(p.omega, quality)
    b = ell.boundary(512)
    (roa_line,) = ax.plot(np.append(b[:, 0], b[0, 0]), np.append(b[:, 1], b[0, 1]), ":", color="k", lw=1.4,
                          label=f"estimated ROA Ω_s ({'verified' if ell.verified else 'NOT verified'}, area {ell.area:.4f})")
    roa_line.set_gid("ellipse:omega_s")
    ax.plot([0.0], [0.0], "x", color="k", ms=8)
    ax.set_aspect("equal")
    ax.set_xlabel("u")
    ax.set_ylabel("v")
    ax.set_title(f"Circle law, (u, v) frame: R = {p.R:g}, k = {p.k:g}, ω = {p.omega:g}")
    ax.legend(loc="lower left", fontsize="small")
    values = {"r_s1": s1.r, "psi_s1": s1.psi, "r_s2": s2.r, "psi_s2": s2.psi, "pursuer_radius": s2.pursuer_radius,
              "omega_s_area": ell.area, "omega_s_verified": ell.verified}
    return fig, values


def fig6(ax=None, *, omega: float = 1.0, quality="default"):
    """Fig 6: the circle law in the (u, v) frame: pursuer circle (green), unstable limit cycle
    r_s1 (red), stable limit cycle r_s2 (blue) and the two equilibria (paper label ``singh17``).

    R = 2, k = 1 and, since the caption gives no ω, ω = 1 (the paper's ROA example of
    Section 5.4). Dotted: the optimised, verified Lyapunov ellipse Ω_s
    (:func:`herdkit.roa.lyapunov.leader_ellipse`). Returns the Matplotlib figure.
    """
    return _fig6(ax, omega=omega, quality=quality)[0]
