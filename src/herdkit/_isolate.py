"""All equilibria of a lone evader in a stated region: rigorous interval isolation, or a sampled scan.

The equation (derived in :mod:`herdkit.equilibria`) is h(r) = 0 with

    h(r) = s(d(r)) − Ω(ρ(r)) r,   d(r) = √(ρ(r)² − r²),   ρ(r) = R e^{k1 (r − κ)},
    Ω(ρ) = min(ω, v/ρ)  (ω without a speed limit v),

on the domain {r > 0 : ρ(r) > r}. A :class:`Problem` holds the numbers; for the
followers' equation the pursuer is fixed (R = ρ*, k1 = 0, ω = Ω*, no limit).

**Interval isolation** (:func:`isolate`, the built-in laws, python-flint's ``arb`` ball
arithmetic, which neither overflows nor rounds unsafely). The region [r_min, r_max] is
bisected (at the geometric mean while hi/lo > 4, else at the midpoint; a split point
is moved to where h is proved non-zero when it can be, so that no root sits on a split
point — where it cannot, the pieces at that point can never be accepted and end up
undecided). A piece X = [a, b] is

* dropped when ρ(r) < r on all of X (outside the domain);
* dropped when an enclosure of h(X) excludes 0 (no root) — the enclosure is built from
  the ends of X by monotonicity of ρ, s and Ω (so it stays tight however wide the
  range of ρ), or is the centred form h(m) + h'(X)(X − m);
* dropped when h'(X) excludes 0 and h(a), h(b) have the same proved sign (monotone, no root);
* accepted as holding exactly one root, a simple one, when h(a) and h(b) have proved
  opposite signs (intermediate value theorem: at least one) and the enclosure of h'(X)
  excludes 0 (h strictly monotone on X: at most one);
* bisected otherwise, down to a relative width of :data:`MIN_REL_WIDTH` (or
  :data:`MAX_DEPTH` bisections, or :data:`MAX_PIECES` pieces in all), after which it is
  reported as *undecided* (a possible double root — a tangency — or two roots closer
  than the width). Nothing is dropped silently.

So the number of roots in [r_min, r_max] outside the undecided pieces is exactly the
number of accepted pieces. h is continuous up to r = 0 (d(0) = ρ(0) > 0), so below
r_min a single enclosure of h over [0, r_min] is evaluated: if it is positive there is
no root there (proved); if not, [0, r_min] is reported undecided. Beyond r_max nothing
is claimed; when h(r_max) > 0 on the domain a root may lie beyond, and the result says
so (for the spiral law without a speed limit h → −∞ as r → ∞, so h(r_max) > 0 with
ρ > r beyond r_max means at least one does).

h' comes from a small forward-mode dual number over ``arb`` (:class:`Dual`); the value
enclosure of s uses that every built-in law is decreasing in d (its range over
[d_lo, d_hi] is [s(d_hi), s(d_lo)], with s(0+) = ∞, k or v_max), which also covers
pieces that touch the domain's boundary d = 0. Roots are then refined in floats with
:func:`scipy.optimize.brentq` on the equivalent log form
G(r) = ln s(d) − ln r − ln Ω (same zeros and signs on the domain; no overflow).

**Sampled scan** (:func:`scan`, a :class:`~herdkit.model.CustomLaw`, which has no
interval version): the signs of G on :data:`SCAN_POINTS` log-spaced radii in
[r_min, r_max] and brentq between sign changes. The count is sampled, not proved:
two roots between neighbouring samples, or a tangency, can be missed.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from scipy.optimize import brentq

from .model import CustomLaw, EvaderLaw, Exponential, InversePower, Model, Saturated

__all__ = ["Problem", "Isolation", "Dual", "isolate", "scan", "solve", "MIN_REL_WIDTH", "MAX_PIECES", "SCAN_POINTS"]

MIN_REL_WIDTH = 1e-12
"""Pieces narrower than this (relative to their right end) are not bisected further: undecided."""
MAX_PIECES = 20000
"""Most pieces one isolation examines; what is left then is reported undecided."""
MAX_DEPTH = 400
"""Most bisections from the region to a piece; deeper pieces are reported undecided."""
SCAN_POINTS = 4000
"""Log-spaced samples of the sampled scan."""
PRECISION = 96
"""Bits of the ball arithmetic."""

_RTOL = 4.0 * np.finfo(float).eps


# --------------------------------------------------------------------------- the problem


@dataclass(frozen=True)
class Problem:
    """The numbers of h(r) = s(√(ρ(r)² − r²)) − min(ω, v/ρ(r)) r, ρ(r) = R e^{k1 (r − κ)}."""

    law: EvaderLaw
    R: float
    k1: float
    kappa: float
    omega: float
    limit: float = math.inf

    @classmethod
    def lone(cls, model: Model, kappa: float | None) -> "Problem":
        """A lone evader (its own feedback, whichever feedback mode): the leader's equation."""
        p = model.pursuer
        return cls(model.evader, p.R, p.k1, 0.0 if kappa is None or p.k1 == 0.0 else float(kappa), p.omega, p.limit)

    @classmethod
    def fixed(cls, model: Model, rho: float, rate: float) -> "Problem":
        """The pursuer held on the circle of radius ρ*, circling at Ω*: the followers' equation."""
        return cls(model.evader, float(rho), 0.0, 0.0, float(rate), math.inf)

    @property
    def interval_ready(self) -> bool:
        """Whether the law has an interval version (the built-in laws)."""
        return type(self.law) in (InversePower, Exponential, Saturated)

    # ------------------------------------------------------------------ floats

    def log_rho(self, r: float) -> float:
        return math.log(self.R) + self.k1 * (r - self.kappa)

    def rho(self, r: float) -> float:
        return self.R * math.exp(self.k1 * (r - self.kappa))

    def rate(self, rho: float) -> float:
        """Ω(ρ) = min(ω, v/ρ): the circling rate at rest."""
        return min(self.omega, self.limit / rho)

    def log_distance(self, r: float) -> float:
        """ln d(r) = ln ρ + ½ ln(1 − (r/ρ)²); NaN off the domain."""
        lr = self.log_rho(r)
        delta = math.log(r) - lr
        if delta >= 0.0:
            return math.nan
        return lr + 0.5 * math.log(-math.expm1(2.0 * delta))

    def log_speed(self, log_d: float) -> float:
        """ln s(d) from ln d, without overflow for the built-in laws."""
        law = self.law
        if isinstance(law, CustomLaw) or type(law) not in (InversePower, Exponential, Saturated):
            with np.errstate(all="ignore"):
                s = float(law.speed(math.exp(min(log_d, 709.0))))
            return math.log(s) if s > 0.0 else (-math.inf if s == 0.0 else math.nan)
        if type(law) is InversePower:
            return math.log(law.k) - law.p * log_d
        if type(law) is Exponential:
            return math.log(law.k) - (math.exp(log_d) / law.length if log_d < 700.0 else math.inf)
        log_y = math.log(law.k) - math.log(law.v_max) - law.p * log_d  # saturated: y = k/(v_max d^p)
        if log_y < -18.0:
            y = math.exp(log_y)
            ln_tanh = log_y - y * y / 3.0
        elif log_y > 5.0:
            ln_tanh = -2.0 * math.exp(-2.0 * math.exp(min(log_y, 700.0)))
        else:
            ln_tanh = math.log(math.tanh(math.exp(log_y)))
        return math.log(law.v_max) + ln_tanh

    def G(self, r: float) -> float:
        """ln s(d(r)) − ln r − ln Ω(ρ(r)): the log form of h (same zeros and signs); NaN off the domain."""
        ld = self.log_distance(r)
        if not ld == ld:
            return math.nan
        lr = self.log_rho(r)
        log_rate = math.log(self.omega) if self.limit == math.inf else min(math.log(self.omega), math.log(self.limit) - lr)
        return self.log_speed(ld) - math.log(r) - log_rate

    def h(self, r: float) -> float:
        """h(r) in floats (NaN off the domain, and where ρ(r) overflows)."""
        ld = self.log_distance(r)
        if not ld == ld or self.log_rho(r) > 700.0:
            return math.nan
        rho = self.rho(r)
        with np.errstate(all="ignore"):
            s = float(self.law.speed(math.exp(ld)))
        return s - self.rate(rho) * r


# --------------------------------------------------------------------------- dual numbers over arb


class Dual:
    """x + x' ε (ε² = 0) with arb parts: forward-mode derivative enclosures."""

    __slots__ = ("v", "d")

    def __init__(self, v: Any, d: Any) -> None:
        self.v, self.d = v, d

    @staticmethod
    def _lift(x: Any) -> "Dual":
        from flint import arb

        return x if isinstance(x, Dual) else Dual(x if isinstance(x, arb) else arb(x), arb(0))

    def __add__(self, o: Any) -> "Dual":
        o = Dual._lift(o)
        return Dual(self.v + o.v, self.d + o.d)

    __radd__ = __add__

    def __sub__(self, o: Any) -> "Dual":
        o = Dual._lift(o)
        return Dual(self.v - o.v, self.d - o.d)

    def __rsub__(self, o: Any) -> "Dual":
        return Dual._lift(o) - self

    def __neg__(self) -> "Dual":
        return Dual(-self.v, -self.d)

    def __mul__(self, o: Any) -> "Dual":
        o = Dual._lift(o)
        return Dual(self.v * o.v, self.d * o.v + self.v * o.d)

    __rmul__ = __mul__

    def __truediv__(self, o: Any) -> "Dual":
        o = Dual._lift(o)
        return Dual(self.v / o.v, (self.d * o.v - self.v * o.d) / (o.v * o.v))

    def __rtruediv__(self, o: Any) -> "Dual":
        return Dual._lift(o) / self

    def exp(self) -> "Dual":
        e = self.v.exp()
        return Dual(e, e * self.d)

    def log(self) -> "Dual":
        return Dual(self.v.log(), self.d / self.v)

    def sqrt(self) -> "Dual":
        s = self.v.sqrt()
        return Dual(s, self.d / (2 * s))

    def tanh(self) -> "Dual":
        t = self.v.tanh()
        return Dual(t, (1 - t * t) * self.d)


def dual_min(a: Dual, b: Dual) -> Dual:
    """min(a, b): the branch proved smaller, else the hull of both (values and derivatives).

    The hull of both derivative enclosures is a valid enclosure of the one-sided
    derivatives of the piecewise-smooth min, which is all the mean value argument needs.
    """
    from flint import arb

    if a.v < b.v:
        return a
    if b.v < a.v:
        return b
    return Dual(arb.min(a.v, b.v), arb.union(a.d, b.d))


def _speed_dual(law: EvaderLaw, d: Dual) -> Dual:
    """s(d) of a built-in law on a dual number (d > 0)."""
    if type(law) is InversePower:
        return law.k * (-law.p * d.log()).exp()
    if type(law) is Exponential:
        return law.k * (-(d / law.length)).exp()
    y = (law.k / law.v_max) * (-law.p * d.log()).exp()
    return law.v_max * y.tanh()


def _speed_point(law: EvaderLaw, d: Any) -> Any:
    """s at a ball d > 0 (an enclosure)."""
    from flint import arb

    return _speed_dual(law, Dual(d, arb(0))).v


def _speed_at_zero(law: EvaderLaw) -> Any:
    """s(0+): None for +∞ (inverse power), else an arb."""
    from flint import arb

    if type(law) is InversePower:
        return None
    if type(law) is Exponential:
        return arb(law.k)
    return arb(law.v_max)


# --------------------------------------------------------------------------- interval pieces of h


class _Interval:
    """The interval evaluations of h for one problem (arb, at :data:`PRECISION` bits)."""

    def __init__(self, problem: Problem) -> None:
        from flint import arb

        self.p = problem
        self.arb = arb
        self.R, self.k1, self.kappa = arb(problem.R), arb(problem.k1), arb(problem.kappa)
        self.omega = arb(problem.omega)
        self.limit = None if problem.limit == math.inf else arb(problem.limit)

    def _rho(self, X: Any) -> Any:
        return self.R * (self.k1 * (X - self.kappa)).exp()

    def _W(self, X: Any, rho: Any) -> Any:  # at points (and balls)
        """Ω(ρ) r over X."""
        if self.limit is None:
            return self.omega * X
        return self.arb.min(self.omega, self.limit / rho) * X

    def hull(self, a: float, b: float) -> Any:
        return self.arb.union(self.arb(a), self.arb(b))

    def outside(self, a: float, b: float) -> bool:
        """ρ(r) < r on all of [a, b] (proved): ρ is increasing, so ρ(b) < a suffices."""
        return bool(self._rho(self.arb(b)) < self.arb(a))

    def excludes_zero(self, a: float, b: float) -> bool:
        """An enclosure of h over [a, b] ∩ domain excludes 0.

        Built from the ends, by monotonicity, so that it stays tight however wide the
        range of ρ is (a single ball of [e^4500, e^4950] would contain 0): for r in [a, b],
        ρ(a) ≤ ρ ≤ ρ(b), ρ(a)² − b² ≤ d² ≤ ρ(b)² − a², s(d_hi) ≤ s ≤ s(d_lo) (s decreasing)
        and min(ω, v/ρ(b)) a ≤ Ω r ≤ min(ω, v/ρ(a)) b.
        """
        A, B = self.arb(a), self.arb(b)
        rho_a, rho_b = self._rho(A), self._rho(B)
        d2_hi = (rho_b * rho_b - A * A).upper()
        if d2_hi < 0:
            return True  # outside the domain: nothing to find
        d2_lo = (rho_a * rho_a - B * B).lower()
        if self.limit is None:
            W_lo, W_hi = self.omega * A, self.omega * B
        else:
            W_lo = self.arb.min(self.omega, self.limit / rho_b) * A
            W_hi = self.arb.min(self.omega, self.limit / rho_a) * B
        law = self.p.law
        s_low = _speed_point(law, d2_hi.sqrt()) if d2_hi > 0 else _speed_at_zero(law)
        if s_low is not None and s_low - W_hi > 0:
            return True
        s_high = _speed_point(law, d2_lo.sqrt()) if d2_lo > 0 else _speed_at_zero(law)
        if s_high is not None and s_high - W_lo < 0:
            return True
        return False

    def value(self, x: float) -> Any | None:
        """An enclosure of h at the point x, None off (or on the edge of) the domain."""
        X = self.arb(x)
        rho = self._rho(X)
        d2 = (rho - X) * (rho + X)
        if not d2 > 0:
            return None
        return _speed_point(self.p.law, d2.sqrt()) - self._W(X, rho)

    def sign(self, x: float) -> int:
        """Proved sign of h at the point x: +1, −1, or 0 when unknown (near a root, or off the domain)."""
        val = self.value(x)
        if val is None:
            return 0
        return 1 if val > 0 else (-1 if val < 0 else 0)

    def mean_value_excludes_zero(self, a: float, b: float, dh: Any) -> bool:
        """The centred form h(m) + h'(X)(X − m), m the midpoint, excludes 0 (sharp where h' is small)."""
        m = 0.5 * (a + b)
        hm = self.value(m)
        if hm is None:
            return False
        enclosure = hm + dh * (self.hull(a, b) - self.arb(m))
        return bool(enclosure > 0 or enclosure < 0)

    def derivative(self, X: Any) -> Any | None:
        """An enclosure of h'(X), or None where it is unbounded (X touches d = 0)."""
        arb = self.arb
        x = Dual(X, arb(1))
        rho = self.R * (self.k1 * (x - self.kappa)).exp()
        d2 = (rho - x) * (rho + x)
        if not d2.v > 0:
            return None
        s = _speed_dual(self.p.law, d2.sqrt())
        if self.limit is None:
            W = self.omega * x
        else:
            W = dual_min(self.omega * x, (self.limit / rho) * x)
        h = s - W
        return h.d if h.d.is_finite() else None


# --------------------------------------------------------------------------- results


@dataclass(frozen=True)
class Isolation:
    """Roots of h in a region, how they were counted, and what was left undecided.

    Attributes
    ----------
    roots : tuple of float
        The roots, ascending (each refined in floats).
    brackets : tuple of (float, float)
        For ``counting="interval"``: the piece proved to hold exactly that one (simple) root.
    undecided : tuple of (float, float)
        Pieces neither cleared nor accepted (possible double roots); never dropped.
    counting : str
        ``"interval"`` (proved, outside ``undecided``) or ``"sampled"`` (a dense scan).
    region : (float, float)
        (r_min, r_max).
    below_r_min : str
        ``"none"`` (proved: h > 0 on [0, r_min]) or ``"undecided"``; ``"not checked"`` when sampled.
    beyond_r_max : bool
        True when h(r_max) > 0 on the domain: a root may lie beyond r_max.
    notes : tuple of str
    """

    roots: tuple[float, ...]
    brackets: tuple[tuple[float, float], ...]
    undecided: tuple[tuple[float, float], ...]
    counting: str
    region: tuple[float, float]
    below_r_min: str
    beyond_r_max: bool
    notes: tuple[str, ...] = field(default_factory=tuple)

    @property
    def proved(self) -> bool:
        """True when the count on [0, r_max] is proved: interval counting, nothing undecided."""
        return self.counting == "interval" and not self.undecided and self.below_r_min == "none"


def _refine(problem: Problem, iv: _Interval, a: float, b: float, sa: int) -> float:
    """The root in [a, b] (h(a) has proved sign sa): brentq on G, or ball bisection if float signs disagree."""
    ga, gb = problem.G(a), problem.G(b)
    if ga == ga and gb == gb and ga * sa > 0 and gb * sa < 0:
        return float(brentq(problem.G, a, b, xtol=1e-300, rtol=_RTOL, maxiter=500))
    for _ in range(200):  # float signs are not reliable this close: bisect with proved signs
        m = 0.5 * (a + b)
        if not a < m < b:
            break
        sm = iv.sign(m)
        if sm == 0:
            return m
        if sm == sa:
            a = m
        else:
            b = m
    return 0.5 * (a + b)


def _split(iv: _Interval, a: float, b: float) -> float | None:
    """A split point of (a, b) where h has a proved sign (or off the domain), None if none is found."""
    base = math.sqrt(a * b) if a > 0.0 and b / a > 4.0 else 0.5 * (a + b)
    for t in (0.0, 1e-3, -1e-3, 0.0137, -0.0137, 0.1, -0.1):
        m = base + t * (b - a)
        if a < m < b and iv.sign(m) != 0:
            return m
    return base if a < base < b else None


def isolate(problem: Problem, r_min: float, r_max: float) -> Isolation:
    """Every root of h on [r_min, r_max] by interval bisection (see the module docstring)."""
    from flint import ctx

    if not problem.interval_ready:
        raise ValueError(f"the {problem.law.name} law has no interval version; use the sampled scan.")
    with ctx.workprec(PRECISION):
        iv = _Interval(problem)
        below = "none" if iv.excludes_zero(0.0, r_min) else "undecided"
        stack = [(r_min, r_max, 0)]
        accepted: list[tuple[float, float, int]] = []
        undecided: list[tuple[float, float]] = []
        pieces = 0
        sign_cache: dict[float, int] = {}

        def sign(x: float) -> int:
            if x not in sign_cache:
                sign_cache[x] = iv.sign(x)
            return sign_cache[x]

        while stack:
            a, b, depth = stack.pop()
            pieces += 1
            if pieces > MAX_PIECES:
                undecided.append((a, b))
                undecided.extend((x, y) for x, y, _ in stack)
                break
            if iv.outside(a, b) or iv.excludes_zero(a, b):
                continue
            dh = iv.derivative(iv.hull(a, b))
            if dh is not None and iv.mean_value_excludes_zero(a, b, dh):
                continue
            sa, sb = sign(a), sign(b)
            if sa != 0 and sb != 0 and dh is not None and (dh > 0 or dh < 0):
                if sa != sb:
                    accepted.append((a, b, sa))
                continue
            if b - a <= MIN_REL_WIDTH * b or depth >= MAX_DEPTH:
                undecided.append((a, b))
                continue
            m = _split(iv, a, b)
            if m is None:
                undecided.append((a, b))
                continue
            stack.append((m, b, depth + 1))
            stack.append((a, m, depth + 1))
        accepted.sort()
        roots = tuple(_refine(problem, iv, a, b, sa) for a, b, sa in accepted)
        beyond = sign(r_max) > 0
    merged = _merge(sorted(undecided))
    notes = []
    if below == "undecided":
        notes.append(f"h is not proved positive on [0, r_min = {r_min:.3g}]: a root there is possible.")
    if merged:
        notes.append(f"{len(merged)} piece(s) undecided at the width, depth or piece limit (possible double roots, "
                     "tangencies, or roots closer than the width): "
                     + ", ".join(f"[{x:.12g}, {y:.12g}]" for x, y in merged) + ".")
    if below == "undecided":
        merged = [(0.0, r_min), *merged]
    if beyond:
        notes.append(f"h(r_max) > 0 at r_max = {r_max:.6g}: the equation may have roots beyond r_max "
                     "(outside the region searched).")
    return Isolation(roots, tuple((a, b) for a, b, _ in accepted), tuple(merged), "interval", (r_min, r_max),
                     below, beyond, tuple(notes))


def _merge(pieces: list[tuple[float, float]]) -> list[tuple[float, float]]:
    out: list[tuple[float, float]] = []
    for a, b in pieces:
        if out and a <= out[-1][1]:
            out[-1] = (out[-1][0], max(out[-1][1], b))
        else:
            out.append((a, b))
    return out


def domain_edges(problem: Problem, r_min: float, r_max: float) -> list[float]:
    """Radii in (r_min, r_max) where ρ(r) = r: the ends of the domain (at most two, ln ρ − ln r being convex)."""
    phi = lambda r: problem.log_rho(r) - math.log(r)  # noqa: E731
    if problem.k1 == 0.0:
        cands = [(r_min, r_max)]
    else:
        c = min(max(1.0 / problem.k1, r_min), r_max)
        cands = [(r_min, c), (c, r_max)]
    out = []
    for a, b in cands:
        if a < b and phi(a) * phi(b) < 0.0:
            out.append(float(brentq(phi, a, b, xtol=1e-300, rtol=_RTOL, maxiter=500)))
    return out


def scan(problem: Problem, r_min: float, r_max: float, n: int = SCAN_POINTS) -> Isolation:
    """Roots of h on [r_min, r_max] from the signs of G at ``n`` log-spaced radii, refined by brentq (sampled)."""
    r = np.geomspace(r_min, r_max, n)
    near = [c * (1.0 + t * 10.0 ** -j) for c in domain_edges(problem, r_min, r_max) for j in range(1, 15) for t in (-1, 1)]
    r = np.unique(np.concatenate([r, [x for x in near if r_min < x < r_max]]))
    n = r.size
    with np.errstate(all="ignore"):
        g = np.array([problem.G(float(x)) for x in r])
    roots = []
    brackets = []
    for i in range(n - 1):
        ga, gb = g[i], g[i + 1]
        if not (np.isfinite(ga) and np.isfinite(gb)):
            continue
        if ga == 0.0:
            roots.append(float(r[i]))
            continue
        if ga * gb < 0.0:
            roots.append(float(brentq(problem.G, float(r[i]), float(r[i + 1]), xtol=1e-300, rtol=_RTOL, maxiter=500)))
            brackets.append((float(r[i]), float(r[i + 1])))
    beyond = bool(np.isfinite(g[-1]) and g[-1] > 0.0)
    notes = [f"the count is sampled, not proved: signs of h at {n} log-spaced radii in [{r_min:.3g}, {r_max:.3g}] "
             "(two roots between neighbouring samples, or a tangency, would be missed)."]
    if beyond:
        notes.append(f"h(r_max) > 0 at r_max = {r_max:.6g}: the equation may have roots beyond r_max "
                     "(outside the region searched).")
    return Isolation(tuple(roots), tuple(brackets), (), "sampled", (r_min, r_max), "not checked", beyond, tuple(notes))


def solve(problem: Problem, r_min: float, r_max: float, method: str = "auto") -> Isolation:
    """:func:`isolate` for a built-in law (``method`` "auto" or "interval"), :func:`scan` otherwise or for "sampled"."""
    if method not in ("auto", "interval", "sampled"):
        raise ValueError(f"`method` must be 'auto', 'interval' or 'sampled', got {method!r}.")
    if method == "sampled" or (method == "auto" and not problem.interval_ready):
        return scan(problem, r_min, r_max)
    return isolate(problem, r_min, r_max)
