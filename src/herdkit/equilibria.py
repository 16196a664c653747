"""Equilibria of the herding model in the rotating frame, and the paper's conditions.

In the rotating (r, ψ) frame the model is time invariant (paper eq. ``transferred_dynamics``)
and an equilibrium of the farthest evader (the *leader*, the paper's evader 0) is a
root r of the paper's eq. (9) (LaTeX label ``eq:cubic_equation``)

    f(r) = r³ − R² e^{2 k1 (r − κ)} r + k/ω = 0,

with the pursuer's limit radius R* = R e^{k1 (r − κ)} (Lemma ``pursuer_radius``) and
ψ* = arccos(r / R*) ∈ (0, π/2) (Theorem ``unieq eql point``). For the circle law
k1 = 0 this is the cubic r³ − R² r + k/ω = 0 (eq. ``special_cubic_equation``) with the
closed forms of eq. ``special_threeroots`` (Cardano) and Appendix C (trigonometric).

Every follower sees the pursuer on the leader's limit circle, so its equilibria are
the positive roots of r³ − R*² r + k/ω = 0: the leader's radius and, when
k/(ω R*³) < 2/(3√3), a second one (the paper's Theorem 13 misses it; see
``herdkit/paper/errata.md``). :func:`follower_equilibria` returns both.

How roots are found robustly (spiral law): for r > 0, f(r) = 0 iff

    g(r) = ln(r³ + k/ω) − ln r − ln(R² e^{−2 k1 κ}) − 2 k1 r = 0,

and g′(r) = 0 iff the quartic p(r) = −2 k1 r⁴ + 2 r³ − 2 k1 (k/ω) r − k/ω vanishes.
The positive roots of p (at most two, by Descartes' rule) cut (0, ∞) into at most
three intervals on each of which g is monotone, so each holds at most one root and
a sign change brackets it exactly (:func:`scipy.optimize.brentq`); a critical point
where g vanishes is a double (tangential) root. g uses only logarithms, so nothing
overflows however large r gets. This also proves the first claim of Lemma 2: at most
three positive roots, and an odd number counted with multiplicity.

Results are numbered as the paper's LaTeX source numbers them (theorems, lemmas,
corollaries, propositions, remarks and problems share one counter); ``herdkit/paper/errata.md``
lists each result with its LaTeX label.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from scipy.optimize import brentq

from ._validate import at_params, positive, refuse_overflow
from .params import DEFAULT_KAPPA, HerdingParams, check_spiral_length

__all__ = [
    "CIRCLE_EXISTENCE_BOUND",
    "Condition",
    "conditions",
    "Equilibrium",
    "EquilibriumReport",
    "equilibria",
    "equilibrium_report",
    "cubic_residual",
    "circle_roots_cardano",
    "circle_roots_trigonometric",
    "circle_roots_numeric",
    "spiral_roots",
    "follower_equilibria",
    "common_equilibrium",
]

CIRCLE_EXISTENCE_BOUND = 2.0 / (3.0 * math.sqrt(3.0))
"""2/(3√3) = max of cos ψ sin² ψ on (0, π/2): the circle law has equilibria iff k/(ωR³) is below it."""

# Relative tolerance under which g at a critical point counts as zero (a double root).
_TANGENCY_RTOL = 1e-12


def _check_params(params: Any) -> HerdingParams:
    if not isinstance(params, HerdingParams):
        raise TypeError(f"`params` must be a HerdingParams, got {type(params).__name__}.")
    return params


def _check_kappa(params: HerdingParams, kappa: Any, *, required: bool = True) -> float | None:
    """κ as a float. For the spiral law κ = None means :data:`herdkit.params.DEFAULT_KAPPA` (the
    paper's worked example) when ``required``; for the circle law κ plays no role (validated if given)."""
    if kappa is None:
        if required and not params.is_circle_law:
            return DEFAULT_KAPPA
        return None
    kappa = positive("kappa", kappa)
    check_spiral_length(params, "kappa", kappa)
    return kappa


# --------------------------------------------------------------------------- conditions


@dataclass(frozen=True)
class Condition:
    """One sufficient condition of the paper, evaluated but never enforced.

    Attributes
    ----------
    name : str
        Key in :func:`conditions`.
    statement : str
        The inequality, e.g. ``"2 k1^2 R^2 > 1"``.
    value : float or None
        Left-hand side at the given parameters (None if it needs κ and κ was not given).
    bound : float or None
        Right-hand side (None where it is undefined, e.g. ln(2k1²R²)/(2k1) at k1 = 0).
    holds : bool
        Whether the inequality holds (False when value or bound is None).
    applies : bool
        Whether the paper uses it for this law (spiral conditions for k1 > 0, the
        existence condition for k1 = 0); it is evaluated either way.
    where : str
        Where the paper states it.
    """

    name: str
    statement: str
    value: float | None
    bound: float | None
    holds: bool
    applies: bool
    where: str

    def to_dict(self) -> dict[str, Any]:
        return {
            "value": self.value,
            "bound": self.bound,
            "holds": self.holds,
            "statement": self.statement,
            "applies": self.applies,
            "where": self.where,
        }


@refuse_overflow
def conditions(params: HerdingParams, kappa: float | None = None) -> dict[str, Condition]:
    """The paper's sufficient conditions as data: value, bound and whether each holds.

    * ``spiral_gain``: 2 k1² R² > 1 (Lemma 2, Theorems 6, 13, 15).
    * ``kappa_bound``: κ < ln(2 k1² R²)/(2 k1) (same results); needs κ.
    * ``circle_existence``: 0 < k/(ω R³) < 2/(3√3) (Lemma 18: the circle law has
      equilibria iff it holds).

    Nothing is enforced: analyses run and report whatever the conditions say.

    Parameters
    ----------
    params : HerdingParams
    kappa : float, optional
        κ = r0(0); without it ``kappa_bound`` has ``value=None`` and ``holds=False``.

    Returns
    -------
    dict of str to Condition
    """
    params = _check_params(params)
    kappa = _check_kappa(params, kappa)
    k1, R = params.k1, params.R
    spiral = not params.is_circle_law
    gain = 2.0 * k1 * k1 * R * R
    out: dict[str, Condition] = {}
    out["spiral_gain"] = Condition(
        "spiral_gain", "2 k1^2 R^2 > 1", gain, 1.0, gain > 1.0, spiral, "Lemma 2, Theorems 6, 13, 15"
    )
    kappa_bound = math.log(gain) / (2.0 * k1) if gain > 0.0 else None
    out["kappa_bound"] = Condition(
        "kappa_bound",
        "kappa < ln(2 k1^2 R^2) / (2 k1)",
        kappa,
        kappa_bound,
        kappa is not None and kappa_bound is not None and kappa < kappa_bound,
        spiral,
        "Lemma 2, Theorems 6, 13, 15",
    )
    ratio = params.k / (params.omega * R**3)
    out["circle_existence"] = Condition(
        "circle_existence",
        "0 < k / (omega R^3) < 2 / (3 sqrt 3)",
        ratio,
        CIRCLE_EXISTENCE_BOUND,
        0.0 < ratio < CIRCLE_EXISTENCE_BOUND,
        not spiral,
        "Lemma 18 (existence for the circle law)",
    )
    return out


# --------------------------------------------------------------------------- equilibria


@dataclass(frozen=True)
class Equilibrium:
    """An equilibrium (r*, ψ*) of one evader in the rotating frame.

    Attributes
    ----------
    r : float
        Equilibrium radius r* (a positive root of eq. ``cubic_equation``).
    psi : float
        ψ* = arccos(r*/R*) ∈ (0, π/2), the angle ahead of the pursuer's u-axis.
    u, v : float
        The same point in the rotating Cartesian frame: (r* cos ψ*, r* sin ψ*).
    pursuer_radius : float
        R* = R e^{k1 (r0* − κ)}, the radius of the pursuer's limit circle (Lemma
        ``pursuer_radius``); R for the circle law. For a follower it is set by the
        leader's equilibrium.
    multiplicity : int
        1 for a simple root, 2 for a double (tangential) root, which is a
        saddle-node: not hyperbolic.
    label : str
        ``"r_s1"``/``"r_s2"`` for the circle law's saddle/stable roots (paper
        notation), ``"leader"``/``"follower"`` for follower equilibria, else ``""``.
    """

    r: float
    psi: float
    u: float
    v: float
    pursuer_radius: float
    multiplicity: int = 1
    label: str = ""

    @classmethod
    def from_radius(
        cls,
        r: float,
        pursuer_radius: float,
        *,
        k_over_omega: float | None = None,
        multiplicity: int = 1,
        label: str = "",
    ) -> "Equilibrium":
        """The equilibrium at root r with pursuer radius R*: ψ* = arccos(r/R*).

        With ``k_over_omega`` = k/ω given, ψ* is computed as atan2(√(q/r), r): at a
        root R*² − r² = q/r exactly, and this form keeps ψ* accurate when r/R* is
        within rounding of 1 (where arccos loses every digit). Without it,
        arccos(min(1, r/R*)) is used.
        """
        r, pursuer_radius = float(r), float(pursuer_radius)
        if k_over_omega is None:
            psi = math.acos(min(1.0, r / pursuer_radius))
        else:
            psi = math.atan2(math.sqrt(k_over_omega / r), r)
        return cls(r, psi, r * math.cos(psi), r * math.sin(psi), pursuer_radius, multiplicity, label)

    @property
    def rpsi(self) -> np.ndarray:
        """(r*, ψ*) as an array of shape (2,)."""
        return np.array([self.r, self.psi])

    @property
    def uv(self) -> np.ndarray:
        """(u*, v*) as an array of shape (2,)."""
        return np.array([self.u, self.v])

    def to_dict(self) -> dict[str, Any]:
        return {
            "r": self.r,
            "psi": self.psi,
            "u": self.u,
            "v": self.v,
            "pursuer_radius": self.pursuer_radius,
            "multiplicity": self.multiplicity,
            "label": self.label,
        }


@dataclass(frozen=True)
class EquilibriumReport:
    """All equilibria of the leader's system, the conditions, and why there are none if so.

    Attributes
    ----------
    params : HerdingParams
    kappa : float or None
    equilibria : tuple of Equilibrium
        Sorted by radius.
    conditions : dict of str to Condition
    reason : str
        Empty when there are equilibria; otherwise one sentence saying why not.
    """

    params: HerdingParams
    kappa: float | None
    equilibria: tuple[Equilibrium, ...]
    conditions: dict[str, Condition] = field(default_factory=dict)
    reason: str = ""

    def to_dict(self) -> dict[str, Any]:
        return {
            "params": self.params.to_dict(),
            "kappa": self.kappa,
            "conditions": {name: c.to_dict() for name, c in self.conditions.items()},
            "equilibria": [e.to_dict() for e in self.equilibria],
            "reason": self.reason,
        }


def cubic_residual(r: Any, params: HerdingParams, kappa: float | None = None) -> np.ndarray:
    """Left-hand side of eq. ``cubic_equation``: r³ − R² e^{2 k1 (r − κ)} r + k/ω.

    For the circle law (k1 = 0) κ is not needed. Overflows (to −inf, with NumPy's
    warning) for huge k1 (r − κ); the root finders never evaluate it there.
    """
    params = _check_params(params)
    kappa = _check_kappa(params, kappa, required=True)
    r = np.asarray(r, dtype=float)
    shift = 0.0 if params.is_circle_law else params.k1 * (r - kappa)
    return r**3 - params.R**2 * np.exp(2.0 * shift) * r + params.k / params.omega


@refuse_overflow
def circle_roots_cardano(params: HerdingParams) -> np.ndarray:
    """The three roots (r_s1, r_s2, r_s3) of r³ − R² r + k/ω = 0 by Cardano (eq. ``special_threeroots``).

    With σ1 = (−√D − k/(2ω))^{1/3}, σ2 = (√D − k/(2ω))^{1/3}, D = k²/(4ω²) − R⁶/27,
    principal complex roots and ϖ = e^{2πi/3}: r_s1 = σ1 + σ2, r_s2 = σ1 ϖ + σ2 ϖ̄,
    r_s3 = σ1 ϖ̄ + σ2 ϖ. Returned as complex numbers: when k/(ωR³) < 2/(3√3) they
    are real up to rounding with R > r_s1 > R/√3 > r_s2 > 0 > r_s3 (Lemma 19).
    The k1 of ``params`` is ignored.
    """
    params = _check_params(params)
    q = params.k / params.omega
    disc = complex(q * q / 4.0 - params.R**6 / 27.0)
    root = np.sqrt(disc)
    sigma1 = np.power(-root - q / 2.0, 1.0 / 3.0)
    sigma2 = np.power(root - q / 2.0, 1.0 / 3.0)
    if disc.real > 0.0:
        # Real case: σ1 is the cube root of a negative number; take the real one so
        # that σ1 σ2 = R²/3 holds (the product Cardano's formula requires).
        sigma1 = -abs(sigma1)
        sigma2 = np.cbrt((root - q / 2.0).real) + 0j
    turn = complex(-0.5, math.sqrt(3.0) / 2.0)
    return np.array(
        [sigma1 + sigma2, sigma1 * turn + sigma2 * turn.conjugate(), sigma1 * turn.conjugate() + sigma2 * turn]
    )


@refuse_overflow
def circle_roots_trigonometric(params: HerdingParams) -> np.ndarray:
    """The real roots (r_s1, r_s2, r_s3) of r³ − R² r + k/ω = 0 in trigonometric form (Appendix C).

    θ1 = π − arctan(2ωc/k) with c = √(R⁶/27 − k²/(4ω²)) (eq. ``theta1``), i.e.
    θ1 = arccos(−3√3 k/(2 ω R³)), and r_{s,m} = (2R/√3) cos(θ1/3 − 2πm/3), m = 0, 1, 2.
    (Appendix C's Lemma writes r_s1 = (4R²/3) cos²(θ1/3); that is r_s1², see the errata.)
    Only defined when k/(ωR³) ≤ 2/(3√3); raises ValueError otherwise.
    """
    params = _check_params(params)
    ratio = params.k / (params.omega * params.R**3)
    if ratio > CIRCLE_EXISTENCE_BOUND:
        raise ValueError(
            f"the trigonometric form needs k/(omega R^3) <= 2/(3 sqrt 3) = {CIRCLE_EXISTENCE_BOUND:.6g}, "
            f"got {ratio:.6g}; increase omega or R."
        )
    q = params.k / params.omega
    c = math.sqrt(max(0.0, params.R**6 / 27.0 - q * q / 4.0))
    theta1 = math.pi - math.atan2(2.0 * params.omega * c, params.k)
    scale = 2.0 * params.R / math.sqrt(3.0)
    return np.array([scale * math.cos(theta1 / 3.0 - 2.0 * math.pi * m / 3.0) for m in range(3)])


@refuse_overflow
def circle_roots_numeric(params: HerdingParams) -> np.ndarray:
    """Positive roots of r³ − R² r + k/ω = 0 by bracketing on [0, R/√3] and [R/√3, R] (ascending).

    An independent check of the closed forms: f(0) = k/ω > 0, f(R) = k/ω > 0 and the
    minimum on (0, ∞) is at R/√3 (Lemma 19's figure), so there are two roots iff the
    minimum is negative. Returns an empty array when there are none, one root at
    R/√3 when the minimum is zero within rounding.
    """
    params = _check_params(params)
    q, R = params.k / params.omega, params.R
    f = lambda r: r * r * r - R * R * r + q  # noqa: E731
    r_min = R / math.sqrt(3.0)
    f_min = f(r_min)
    if abs(f_min) <= 8.0 * np.finfo(float).eps * q:
        return np.array([r_min])
    if f_min > 0.0:
        return np.array([])
    small = brentq(f, 0.0, r_min, xtol=1e-300, rtol=4.0 * np.finfo(float).eps, maxiter=500)
    large = brentq(f, r_min, R, xtol=1e-300, rtol=4.0 * np.finfo(float).eps, maxiter=500)
    return np.array([small, large])


def _critical_points(params: HerdingParams) -> list[float]:
    """Positive zeros of g′, i.e. of p(r) = −2k1 r⁴ + 2r³ − 2k1 q r − q (q = k/ω), polished.

    For k1 > 0 the quartic is solved in s = k1 r, where it reads
    −2s⁴ + 2s³ − 2c s − c with c = q k1³: well scaled however small or large k1 is.
    """
    k1, q = params.k1, params.k / params.omega
    if k1 == 0.0:
        return [(q / 2.0) ** (1.0 / 3.0)]
    c = q * k1**3
    coeffs = [-2.0, 2.0, 0.0, -2.0 * c, -c]
    p = np.poly1d(coeffs)
    dp = p.deriv()
    out = []
    for z in np.roots(coeffs):
        if abs(z.imag) > 1e-6 * max(1.0, abs(z)) or z.real <= 0.0:
            continue
        x = float(z.real)
        for _ in range(3):  # Newton polish of a simple root
            d = float(dp(x))
            if d == 0.0:
                break
            x_new = x - float(p(x)) / d
            if not (x_new > 0.0 and math.isfinite(x_new)):
                break
            x = x_new
        out.append(x / k1)
    return sorted(out)


@refuse_overflow
def spiral_roots(params: HerdingParams, kappa: float | None = None) -> list[tuple[float, int]]:
    """All positive roots of eq. ``cubic_equation`` as (r, multiplicity), ascending.

    Works for any k1 ≥ 0 (for k1 = 0 κ is not used). See the module docstring for
    the method; it finds every root on (0, ∞), tangential ones included.
    """
    params = _check_params(params)
    kappa = _check_kappa(params, kappa, required=True)
    k1, q, R = params.k1, params.k / params.omega, params.R
    log_a = 2.0 * math.log(R) - (0.0 if params.is_circle_law else 2.0 * k1 * kappa)

    def log_cubic(r: float) -> float:  # ln(r³ + q) without overflow for huge r
        return math.log(r**3 + q) if r < 1e50 else 3.0 * math.log(r) + math.log1p(q / r**3)

    def g(r: float) -> float:
        return log_cubic(r) - math.log(r) - log_a - 2.0 * k1 * r

    def scale(r: float) -> float:  # size of the terms of g, for a relative zero test
        return abs(log_cubic(r)) + abs(math.log(r)) + abs(log_a) + 2.0 * k1 * r

    crit = _critical_points(params)
    # Interval ends: 0+ (g → +∞) and ∞ (g → −∞ for k1 > 0, +∞ for k1 = 0).
    lo = min([*crit, q ** (1.0 / 3.0), 1.0]) / 2.0
    while g(lo) <= 0.0:  # g → +∞ as r → 0+
        lo /= 2.0
        if lo < 1e-280:
            raise ValueError(at_params("the smallest root of eq. (9) is below 1e-280; choose less extreme values", params))
    hi = 2.0 * max([*crit, R, q ** (1.0 / 3.0), 1.0])
    if k1 > 0.0:
        while g(hi) >= 0.0:  # g → −∞ as r → ∞ when k1 > 0
            hi *= 2.0
            if hi > 1e280:
                raise ValueError(at_params("the largest root of eq. (9) is above 1e280; choose less extreme values", params))
    nodes = [lo, *crit, hi]
    values = [g(x) for x in nodes]
    roots: list[tuple[float, int]] = []
    for i, (x, gx) in enumerate(zip(nodes, values)):
        if 0 < i < len(nodes) - 1 and abs(gx) <= _TANGENCY_RTOL * scale(x):
            roots.append((x, 2))
            values[i] = 0.0
    for a, b, ga, gb in zip(nodes[:-1], nodes[1:], values[:-1], values[1:]):
        if ga * gb < 0.0:
            r = brentq(g, a, b, xtol=1e-300, rtol=4.0 * np.finfo(float).eps, maxiter=500)
            roots.append((float(r), 1))
    return sorted(roots)


def _circle_report(params: HerdingParams, kappa: float | None) -> EquilibriumReport:
    conds = conditions(params, kappa)
    q = params.k / params.omega
    ratio = q / params.R**3
    if ratio > CIRCLE_EXISTENCE_BOUND * (1.0 + 1e-12):
        reason = (
            f"No equilibrium: k/(omega R^3) = {ratio:.6g} is not below 2/(3 sqrt 3) = {CIRCLE_EXISTENCE_BOUND:.6g} "
            "(Lemma 18), so cos(psi) sin(psi)^2 = k/(omega R^3) has no solution; increase omega or R."
        )
        return EquilibriumReport(params, kappa, (), conds, reason)
    if ratio >= CIRCLE_EXISTENCE_BOUND * (1.0 - 1e-12):
        eq = Equilibrium.from_radius(params.R / math.sqrt(3.0), params.R, k_over_omega=q, multiplicity=2, label="r_s1=r_s2")
        return EquilibriumReport(params, kappa, (eq,), conds, "")
    q = params.k / params.omega
    r_s1, r_s2, _ = circle_roots_trigonometric(params)
    eqs = (
        Equilibrium.from_radius(r_s2, params.R, k_over_omega=q, label="r_s2"),
        Equilibrium.from_radius(r_s1, params.R, k_over_omega=q, label="r_s1"),
    )
    return EquilibriumReport(params, kappa, eqs, conds, "")


@refuse_overflow
def equilibrium_report(params: HerdingParams, kappa: float | None = None) -> EquilibriumReport:
    """Equilibria of the leader's system with the conditions and, if there are none, the reason.

    Parameters
    ----------
    params : HerdingParams
    kappa : float, optional
        κ = r0(0) > 0, required for the spiral law (k1 > 0), ignored for the circle law.

    Returns
    -------
    EquilibriumReport
    """
    params = _check_params(params)
    if params.is_circle_law:
        return _circle_report(params, _check_kappa(params, kappa, required=False))
    kappa = _check_kappa(params, kappa, required=True)
    eqs = []
    for r, mult in spiral_roots(params, kappa):
        pursuer_radius = params.R * math.exp(params.k1 * (r - kappa))
        eqs.append(Equilibrium.from_radius(r, pursuer_radius, k_over_omega=params.k / params.omega, multiplicity=mult))
    # f(0) = k/ω > 0 and f → −∞, so the spiral law always has a root; keep the
    # reason field honest anyway.
    reason = "" if eqs else "No positive root of eq. (9) was found."
    return EquilibriumReport(params, kappa, tuple(eqs), conditions(params, kappa), reason)


@refuse_overflow
def equilibria(params: HerdingParams, kappa: float | None = None) -> list[Equilibrium]:
    """All equilibria (r*, ψ*) of the farthest evader's system, sorted by radius.

    Spiral law (k1 > 0): every positive root of eq. ``cubic_equation`` (one or three,
    Lemma 2; two distinct when one is a double root), with R* = R e^{k1 (r* − κ)}
    and ψ* = arccos(r*/R*). Circle law (k1 = 0): the closed form (Appendix C) giving
    (r_s2, r_s1) with r_s2 < R/√3 < r_s1, or none when k/(ωR³) ≥ 2/(3√3) — use
    :func:`equilibrium_report` to get the reason.

    Parameters
    ----------
    params : HerdingParams
    kappa : float, optional
        κ = r0(0) > 0, the initial radius of the farthest evader; required for the
        spiral law, ignored for the circle law.

    Returns
    -------
    list of Equilibrium

    Examples
    --------
    >>> import herdkit as hk
    >>> [round(e.r, 4) for e in hk.equilibria(hk.HerdingParams(1, 2, 2, 1), kappa=1.0)]
    [0.4458]
    >>> [e.label for e in hk.equilibria(hk.HerdingParams(1, 2, 2, 0.0))]
    ['r_s2', 'r_s1']
    """
    return list(equilibrium_report(params, kappa).equilibria)


@refuse_overflow
def follower_equilibria(
    params: HerdingParams, kappa: float | None = None, *, leader: Equilibrium | None = None
) -> list[Equilibrium]:
    """Equilibria of a follower (any evader but the farthest) while the leader sits at ``leader``.

    The pursuer is then on the circle of radius R* = ``leader.pursuer_radius``, and a
    follower's equilibria are the positive roots of r³ − R*² r + k/ω = 0 (eq.
    ``thm14:c1``), found with the closed form. The leader's radius is always one of
    them (label ``"leader"``, Theorem 13); when k/(ω R*³) < 2/(3√3) there is a second
    (label ``"follower"``) with r² + r r0* + r0*² = R*², which Theorem 13's proof
    overlooks (errata).

    Parameters
    ----------
    params : HerdingParams
    kappa : float, optional
        Required for the spiral law when ``leader`` is not given.
    leader : Equilibrium, optional
        The leader's equilibrium; default: the smallest one of :func:`equilibria`.

    Returns
    -------
    list of Equilibrium, sorted by radius
    """
    params = _check_params(params)
    if leader is None:
        eqs = equilibria(params, kappa)
        if not eqs:
            return []
        leader = eqs[0]
    circle = HerdingParams(params.k, params.omega, leader.pursuer_radius, 0.0)
    roots = circle_roots_numeric(circle)
    q = params.k / params.omega
    out = []
    for r in roots:
        same = abs(r - leader.r) <= 1e-9 * leader.pursuer_radius
        if same:
            out.append(Equilibrium.from_radius(leader.r, leader.pursuer_radius, k_over_omega=q, label="leader"))
        else:
            out.append(Equilibrium.from_radius(float(r), leader.pursuer_radius, k_over_omega=q, label="follower"))
    if not any(e.label == "leader" for e in out):  # guard against rounding at a double root
        out.append(Equilibrium.from_radius(leader.r, leader.pursuer_radius, k_over_omega=q, label="leader"))
    return sorted(out, key=lambda e: e.r)


@refuse_overflow
def common_equilibrium(params: HerdingParams, kappa: float | None = None) -> Equilibrium | None:
    """The equilibrium shared by all evaders (Theorem 13): the leader's smallest equilibrium.

    Under the paper's conditions it is unique for the leader and every follower
    converges to it (its follower Jacobian J2 is stable); returns None when the law
    has no equilibrium. Use :func:`follower_equilibria` for the follower's other one.
    """
    eqs = equilibria(params, kappa)
    return eqs[0] if eqs else None
