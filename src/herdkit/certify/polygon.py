"""Certified basins by Poincaré–Bendixson: a polygon proved positively invariant, with one equilibrium and no cycle.

For the circle law the lone evader's turning-frame system ẋ = f(x) is planar and
autonomous, analytic off the pursuer's singular point p = (R, 0); so is the spiral leader's
at fixed κ, except at the origin, where r = |x| has a kink and f is only Lipschitz (the
argument below holds for a locally Lipschitz field: unique solutions, Poincaré–Bendixson,
and Green's theorem for Lipschitz vector fields). Let P be a closed
polygon (a simple closed polygonal curve and its inside). If

(i)   on every edge, with n_out its outward normal, n_out · f < 0 (the field points
      strictly into P on the whole boundary): P is positively invariant;
(ii)  p lies outside P, f has exactly one zero x* in P, a stable one (the Krawczyk box
      X contains it; every other box of a cover of P has an enclosure of f that excludes
      0 in one component, or is proved disjoint from P);
(iii) div f < 0 on P (Bendixson–Dulac with B = 1: every box of the cover has an upper
      bound of the Jacobian's trace < 0): no periodic orbit, and no closed chain of
      orbits, lies in P (by Green's theorem the flux of f through such a curve would be
      both 0 and the negative integral of div f over its inside, which lies in P because
      P is simply connected);

then every solution that starts in P stays in P, its ω-limit set is a nonempty compact
connected invariant subset of P, and by the Poincaré–Bendixson theorem it is x*, a
periodic orbit, or equilibria joined by orbits; only the first is left, so the solution
converges to x*: P lies in the basin of x*. (The polygon must be simple for its
inside to be a Jordan domain: that is checked too, edge against edge.)

The polygon is built from the exact basin (:func:`herdkit.roa.manifold.circle_basin_boundary`):
near the saddle s, the segment at offset δ on the inner side of the stable manifold
(ẇ = λ_u w > 0 there, so it is crossed inwards); from its two ends, curves traced
backwards along the field turned outwards by a small angle θ (so that the field
itself crosses them inwards, at the angle θ), which the backward flow keeps close to
the stable manifold; and, near p, an arc of radius ρ about p, which the evader,
fleeing radially, crosses inwards. The float vertices of that polygon are then taken
exactly and (i)–(iii) are proved in ball arithmetic (:mod:`._arb`): each edge's
parameter interval is bisected until its piece is proved, and a box covering P is
bisected until every piece is decided. Pieces left undecided at the budget are
reported, never dropped.

For the spiral leader, where div f > 0 on part of the disc r ≤ κ and there is no saddle,
(iii) is proved for the Dulac function B = exp(φ) (φ a polynomial, :class:`Dulac`, fitted
by :func:`fit_dulac`): div(B f) = B (div f + ∇φ · f) < 0, bounded on each box by the
mean-value form with second derivatives (jets of jets), and on a box about the origin
over angle sectors; and P is the trapping polygon of :func:`spiral_polygon`, a curve traced
along the field turned outwards for one turn about the origin and closed by a segment.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from flint import arb, ctx

from .._validate import refuse_overflow
from ..model import Model, as_model
from . import _arb
from ._arb import Jet, float_lower, float_upper, square
from .ellipse import box_of_path, missing_piece, split
from .equilibrium import (
    Box,
    EquilibriumEnclosure,
    box_arbs,
    classify_jacobian,
    hull_box,
    inside_interior,
    krawczyk,
    midpoint,
)

__all__ = ["PolygonCertificate", "certify_polygon", "basin_polygon", "Checker", "EDGE_DEPTH", "MAX_DEPTH",
           "MAX_BOXES"]

EDGE_DEPTH = 16
"""Most bisections of one edge's parameter interval."""
MAX_DEPTH = 40
"""Most bisections from the cover's root box to a box."""
MAX_BOXES = 200_000
"""Most boxes (edge pieces and cover boxes together) one proof examines."""

COVER_VERDICTS = ("regular", "equilibrium", "outside")
SECTORS = 64
"""Angle sectors of a cover box about the origin under the spiral law (see :meth:`Checker.box_field`)."""


# --------------------------------------------------------------------------- exact geometry in balls


def _orient(a: tuple[float, float], b: tuple[float, float], c: tuple[float, float]) -> arb:
    """(b − a) × (c − a) as a ball (> 0: c left of a→b)."""
    return (arb(b[0]) - a[0]) * (arb(c[1]) - a[1]) - (arb(b[1]) - a[1]) * (arb(c[0]) - a[0])


def _sign(x: arb) -> int:
    return 1 if x > 0 else (-1 if x < 0 else 0)


def _power(x: Any, n: int) -> Any:
    """x^n for an integer n ≥ 0 by products (1 for n = 0, on any number type)."""
    out = 1
    for _ in range(n):
        out = x * out
    return out


class Dulac:
    """A Dulac function B = exp(φ), φ = Σ c_ij u^i v^j (the monomials (i, j) with float coefficients c_ij, taken
    exactly); no monomials is B = 1. div(B f) = B (div f + ∇φ · f), so its sign is that of div f + ∇φ · f."""

    def __init__(self, monomials: Any = (), coefficients: Any = ()) -> None:
        self.monomials = tuple((int(i), int(j)) for i, j in monomials)
        self.coefficients = tuple(float(c) for c in coefficients)
        if len(self.monomials) != len(self.coefficients):
            raise ValueError("the Dulac function needs one coefficient per monomial.")

    @property
    def is_one(self) -> bool:
        return not self.monomials

    def gradient(self, U: Any, V: Any) -> tuple[Any, Any]:
        """(∂φ/∂u, ∂φ/∂v) over the balls U × V (or at float points, in floats, or on jets)."""
        gu, gv = 0 * U, 0 * V
        for (i, j), c in zip(self.monomials, self.coefficients):
            if i:
                gu = gu + (c * i) * _power(U, i - 1) * _power(V, j)
            if j:
                gv = gv + (c * j) * _power(U, i) * _power(V, j - 1)
        return gu, gv

    def text(self) -> str:
        if self.is_one:
            return "B = 1 (div f < 0)"
        return f"B = exp(phi), phi a polynomial of degree {max(i + j for i, j in self.monomials)} (div(B f) < 0)"

    def to_dict(self) -> dict[str, Any]:
        if self.is_one:
            return {"function": "1"}
        return {"function": "exp(phi)", "monomials": [list(m) for m in self.monomials],
                "coefficients": list(self.coefficients)}


class Checker:
    """The proof's numbers for one model and one polygon (vertices: a CCW list of float pairs); ``kappa`` for the
    spiral law, ``dulac`` the Dulac function (default B = 1)."""

    def __init__(self, model: Model, vertices: list[tuple[float, float]], kappa: float = 0.0,
                 dulac: Dulac | None = None) -> None:
        self.model = model
        self.kappa = float(kappa)
        self.dulac = dulac if dulac is not None else Dulac()
        self.V = [(float(u), float(v)) for u, v in vertices]
        n = len(self.V)
        self.n = n
        arr = np.array(self.V)
        self.a = arr
        self.b = np.roll(arr, -1, axis=0)
        self.lo = np.minimum(self.a, self.b)
        self.hi = np.maximum(self.a, self.b)

    def field(self, u: Any, v: Any) -> tuple[Any, Any]:
        """(u̇, v̇) on balls or jets from :mod:`herdkit.model._formulas`, the pursuer at (R, 0) (the circle law: no
        r = hypot(u, v), whose derivative is unbounded at the origin); under the spiral law, the lone evader's field of
        :func:`._arb.lone_field` at κ (r's derivative enclosed by [−1, 1] on a box about the origin)."""
        from ..model import _formulas as F

        if not self.model.is_circle_law:
            return _arb.lone_field(self.model, self.kappa, u, v)
        law, pur = self.model.evader, self.model.pursuer
        a, b, c = law.coefficients
        f = F.speed_over_distance(law.code, a, b, c, square(u - pur.R) + square(v))
        return F.uv_velocity(u, v, pur.R, f, pur.omega)

    # ---- (i) edges
    def edge_piece(self, i: int, path: str) -> arb:
        """An enclosure of n_out · f over the piece of edge i named by ``path`` (bisections of t ∈ [0, 1])."""
        lo, hi = arb(0), arb(1)
        for bit in path:
            mid = (lo + hi) / 2
            lo, hi = (lo, mid) if bit == "0" else (mid, hi)
        (au, av), (bu, bv) = self.V[i], self.V[(i + 1) % self.n]
        eu, ev = arb(bu) - au, arb(bv) - av
        nu, nv = ev, -eu  # outward for a counter-clockwise polygon
        T = lo.union(hi)
        ju, jv = Jet.variables(au + T * eu, av + T * ev)
        fu, fv = self.field(ju, jv)
        g = nu * fu + nv * fv  # a jet in (u, v): along the edge dg/dt = ∇g · e
        enc = g.v
        tm = (lo + hi) / 2
        pu, pv = self.field(au + tm * eu, av + tm * ev)
        gm = nu * pu + nv * pv
        if g.du.is_finite() and g.dv.is_finite() and gm.is_finite():
            centred = gm + (g.du * eu + g.dv * ev) * (T - tm)
            if not enc.is_finite() or centred.upper() < enc.upper():
                enc = centred
        return enc

    # ---- simplicity
    def simple(self) -> str | None:
        """None when the polygon is proved simple (edges meet only at shared vertices, as neighbours); else why not."""
        n = self.n
        if n < 3:
            return "the polygon has fewer than 3 vertices"
        for i in range(n):  # adjacent edges: a strict turn at the shared vertex, or straight on
            a, b, c = self.V[i], self.V[(i + 1) % n], self.V[(i + 2) % n]
            if a == b:
                return f"edge {i} has zero length"
            o = _orient(a, b, c)
            if not (o > 0 or o < 0):
                d = (arb(b[0]) - a[0]) * (arb(c[0]) - b[0]) + (arb(b[1]) - a[1]) * (arb(c[1]) - b[1])
                if not (o == 0 and d > 0):
                    return f"edges {i} and {(i + 1) % n} are not proved to meet only at their vertex"
        lo, hi = self.lo, self.hi
        for i in range(n):  # non-adjacent edges: float bounding boxes (exact comparisons), then orientations
            over = np.nonzero((lo[:, 0] <= hi[i, 0]) & (hi[:, 0] >= lo[i, 0]) & (lo[:, 1] <= hi[i, 1])
                              & (hi[:, 1] >= lo[i, 1]))[0]
            for j in over:
                j = int(j)
                if j <= i or j == (i + 1) % n or i == (j + 1) % n:
                    continue
                p, q = self.V[i], self.V[(i + 1) % n]
                r, s = self.V[j], self.V[(j + 1) % n]
                s1, s2 = _sign(_orient(p, q, r)), _sign(_orient(p, q, s))
                s3, s4 = _sign(_orient(r, s, p)), _sign(_orient(r, s, q))
                if (s1 * s2 == 1) or (s3 * s4 == 1):
                    continue
                return f"edges {i} and {j} are not proved disjoint"
        return None

    def signed_area(self) -> arb:
        s = arb(0)
        for i in range(self.n):
            (au, av), (bu, bv) = self.V[i], self.V[(i + 1) % self.n]
            s += arb(au) * bv - arb(bu) * av
        return s / 2

    # ---- point and box against the polygon
    def point_inside(self, u: float, v: float) -> bool | None:
        """Whether (u, v) lies inside (crossing number of the ray to +u), None when a crossing is undecided."""
        a, b = self.a, self.b
        straddle = np.nonzero((a[:, 1] > v) != (b[:, 1] > v))[0]
        count = 0
        for i in straddle:
            i = int(i)
            p, q = self.V[i], self.V[(i + 1) % self.n]
            if p[0] > u and q[0] > u:
                count += 1
                continue
            if p[0] < u and q[0] < u:
                continue
            o = _orient(p, q, (u, v))  # the crossing is right of (u, v) iff (u, v) is on the side of the upward edge
            s = _sign(o) * (1 if q[1] > p[1] else -1)
            if s == 0:
                return None
            count += s > 0
        return bool(count % 2)

    def box_outside(self, box: Box) -> bool:
        """The box is proved disjoint from P: no edge meets it and its centre is outside."""
        u0, u1, v0, v1 = box
        lo, hi = self.lo, self.hi
        near = np.nonzero((lo[:, 0] <= u1) & (hi[:, 0] >= u0) & (lo[:, 1] <= v1) & (hi[:, 1] >= v0))[0]
        corners = ((u0, v0), (u1, v0), (u0, v1), (u1, v1))
        for i in near:
            i = int(i)
            p, q = self.V[i], self.V[(i + 1) % self.n]
            signs = {_sign(_orient(p, q, c)) for c in corners}
            if signs == {1} or signs == {-1}:
                continue
            return False
        mu, mv = midpoint(box)
        return self.point_inside(mu, mv) is False

    # ---- (ii), (iii) cover boxes
    def box_field(self, box: Box) -> tuple[bool, arb]:
        """(f ≠ 0 proved on the box, the enclosure over it of div f = trace J, plus ∇φ · f for B = exp(φ)).

        Under the spiral law a box about the origin, where r = |x| has a kink, is taken in
        :data:`SECTORS` angle sectors: on the points of the box at polar angle in a sector Ψ
        (all but the origin itself, a null set that Green's theorem does not see), u/r and
        v/r lie in cos Ψ and sin Ψ, and the bound is the largest over the sectors.
        """
        U, V = box_arbs(box)
        ju, jv = Jet.variables(U, V)
        if not self.model.is_circle_law and not _arb.hypot(U, V) > 0:
            r_ball = _arb.hypot(U, V)
            nonzero, q = True, None
            two_pi = 2 * arb.pi()
            for i in range(SECTORS):
                psi = arb.union(arb(i) / SECTORS, arb(i + 1) / SECTORS) * two_pi
                r = Jet(r_ball, psi.cos(), psi.sin())
                gu, gv = _arb.lone_field(self.model, self.kappa, ju, jv, r)
                nz, qi = self._quantity(U, V, gu, gv)
                nonzero = nonzero and nz
                q = qi if q is None else q.union(qi)
            return nonzero, q
        gu, gv = self.field(ju, jv)
        nonzero, q = self._quantity(U, V, gu, gv)
        if not self.model.is_circle_law and not q < 0:
            q = self._centred(box, q)
        return nonzero, q

    def _centred(self, box: Box, natural: arb) -> arb:
        """The mean-value form q(m) + ∇q(X) · (X − m) of q = div f + ∇φ · f over the box X (m its midpoint), with ∇q
        from jets of jets (second derivatives of f); the natural enclosure when that is not tighter."""
        U, V = box_arbs(box)
        iu, iv = Jet.variables(U, V)
        one, zero = Jet(arb(1), arb(0), arb(0)), Jet(arb(0), arb(0), arb(0))
        ju, jv = Jet(iu, one, zero), Jet(iv, zero, one)
        gu, gv = self.field(ju, jv)
        q = gu.du + gv.dv
        if not self.dulac.is_one:
            pu, pv = self.dulac.gradient(iu, iv)
            q = q + pu * gu.v + pv * gv.v
        mu, mv = midpoint(box)
        mju, mjv = Jet.variables(arb(mu), arb(mv))
        hu, hv = self.field(mju, mjv)
        _, qm = self._quantity(arb(mu), arb(mv), hu, hv)
        if not (q.du.is_finite() and q.dv.is_finite() and qm.is_finite()):
            return natural
        centred = qm + q.du * (U - mu) + q.dv * (V - mv)
        return centred if (not natural.is_finite() or centred.upper() < natural.upper()) else natural

    def _quantity(self, U: arb, V: arb, gu: Jet, gv: Jet) -> tuple[bool, arb]:
        fu, fv, j11, j22 = gu.v, gv.v, gu.du, gv.dv
        nonzero = bool(fu > 0 or fu < 0 or fv > 0 or fv < 0)
        q = j11 + j22
        if not self.dulac.is_one:
            pu, pv = self.dulac.gradient(U, V)
            q = q + pu * fu + pv * fv
        return nonzero, q

    # ---- the PI-ROA disc
    def disc_inside(self, rho: float) -> bool:
        """The disc of radius ρ about the origin is proved inside P (the origin inside, every edge farther than ρ)."""
        if self.point_inside(0.0, 0.0) is not True:
            return False
        r2 = arb(rho) * rho
        for i in range(self.n):
            (au, av), (bu, bv) = self.V[i], self.V[(i + 1) % self.n]
            eu, ev = arb(bu) - au, arb(bv) - av
            if arb(au) * eu + arb(av) * ev >= 0:
                d2 = arb(au) * au + arb(av) * av
            elif arb(bu) * eu + arb(bv) * ev <= 0:
                d2 = arb(bu) * bu + arb(bv) * bv
            else:
                cr = arb(au) * ev - arb(av) * eu
                d2 = cr * cr / (eu * eu + ev * ev)
            if not d2 > r2:
                return False
        return True


# --------------------------------------------------------------------------- construction (floats)


def _float_field(model: Model):
    from ..model import _formulas as F

    law, pur = model.evader, model.pursuer
    a, b, c = law.coefficients

    def f(x: np.ndarray) -> np.ndarray:
        u, v = x[..., 0], x[..., 1]
        s = F.speed_over_distance(law.code, a, b, c, (u - pur.R) ** 2 + v * v)
        fu, fv = F.uv_velocity(u, v, pur.R, s, pur.omega)
        return np.stack([fu, fv], axis=-1)

    return f


def basin_polygon(params: Any, *, delta: float = 5e-4, theta: float = 1e-3, rho: float = 0.015,
                  spacing: float = 1.5e-3) -> np.ndarray:
    """The float vertices (m, 2), counter-clockwise, of the polygon to prove (see the module docstring).

    ``delta``: the offset from the saddle on its unstable side; ``theta``: the angle (rad) by
    which the traced curves turn the field outwards; ``rho``: the arc's radius about the
    pursuer; ``spacing``: the vertices' spacing along the curves.
    """
    from scipy.integrate import solve_ivp

    from ..roa.manifold import circle_basin_boundary, points_in_polygon

    model = as_model(params)
    basin = circle_basin_boundary(params)
    s, xs = np.asarray(basin.saddle, float), np.asarray(basin.stable, float)
    f = _float_field(model)
    p = np.array([model.pursuer.R, 0.0])
    h = 1e-6
    J = np.column_stack([(f(s + h * e) - f(s - h * e)) / (2 * h) for e in np.eye(2)])
    lam, vec = np.linalg.eig(J)
    lam, vec = lam.real, vec.real
    vs, vu = vec[:, int(np.argmin(lam))], vec[:, int(np.argmax(lam))]
    vs, vu = vs / np.linalg.norm(vs), vu / np.linalg.norm(vu)
    if np.dot(xs - s, vu) < 0:
        vu = -vu
    half = 4.0 * delta
    curves = []
    for sign in (1.0, -1.0):
        avec = sign * half * vs
        y0 = s + delta * vu + avec
        sigma = 1.0 if (-avec[1] * vu[0] + avec[0] * vu[1]) > 0 else -1.0

        def turn(y):  # the angle: θ, larger near the saddle (where the field is slow and the flow bends sharply)
            return theta + 0.25 * math.exp(-math.hypot(y[0] - s[0], y[1] - s[1]) / 0.05)

        def back(t, y, sigma=sigma):
            fu, fv = f(y)
            a = sigma * turn(y)
            c, sn = math.cos(a), math.sin(a)
            return -np.array([c * fu - sn * fv, sn * fu + c * fv])

        def near(t, y):
            return math.hypot(y[0] - p[0], y[1] - p[1]) - rho

        near.terminal = True
        sol = solve_ivp(back, (0.0, 1e3), y0, method="DOP853", rtol=1e-10, atol=1e-12, events=[near],
                        dense_output=True)
        if sol.status != 1:
            raise ValueError("the traced boundary curve did not reach the pursuer's arc; try other construction options.")
        ts = [0.0]
        for t0, t1 in zip(sol.t[:-1], sol.t[1:]):
            y = sol.sol(t0)
            local = min(spacing, 0.25 * turn(y) * math.hypot(y[0] - s[0], y[1] - s[1]))
            seg = float(np.hypot(*(sol.sol(t1) - y)))
            m = max(1, int(math.ceil(seg / local)))
            ts.extend(np.linspace(t0, t1, m + 1)[1:])
        curves.append(sol.sol(np.array(ts)).T)
    A, B = curves  # each from near the saddle to the arc
    a_end, b_end = A[-1] - p, B[-1] - p
    t_a, t_b = math.atan2(a_end[1], a_end[0]), math.atan2(b_end[1], b_end[0])
    best = None
    for d in ((t_a - t_b) % (2 * math.pi), -((t_b - t_a) % (2 * math.pi))):
        mid = p + rho * np.array([math.cos(t_b + d / 2), math.sin(t_b + d / 2)])
        if points_in_polygon(mid, basin.polygon):
            best = d
    if best is None:
        raise ValueError("no arc about the pursuer joins the traced curves inside the basin.")
    m = max(2, int(math.ceil(abs(best) * rho / spacing)))
    ang = t_b + best * np.linspace(0.0, 1.0, m + 1)[1:-1]
    arc = p + rho * np.column_stack([np.cos(ang), np.sin(ang)])
    poly = np.vstack([A[::-1], B, arc])
    x, y = poly[:, 0], poly[:, 1]
    if np.dot(x, np.roll(y, -1)) - np.dot(y, np.roll(x, -1)) < 0:
        poly = poly[::-1]
    return np.ascontiguousarray(poly, dtype=float)


def _float_lone_field(model: Model, kappa: float):
    """The lone evader's turning-frame field in floats (either law), from :mod:`herdkit.model._formulas`."""
    from ..model import _formulas as F

    law, pur = model.evader, model.pursuer
    a, b, c = law.coefficients

    def f(x: np.ndarray) -> np.ndarray:
        u, v = x[..., 0], x[..., 1]
        rp = F.pursuer_radius(np.hypot(u, v), pur.R, pur.k1, kappa)
        s = F.speed_over_distance(law.code, a, b, c, (u - rp) ** 2 + v * v)
        fu, fv = F.uv_velocity(u, v, rp, s, pur.omega)
        return np.stack([fu, fv], axis=-1)

    return f


SPIRAL_STARTS = (1.2, 1.25, 1.3, 1.35, 1.4)
"""The start radii (in units of κ) that :func:`spiral_polygon` tries for its traced curve."""


def spiral_polygon(params: Any, kappa: float, *, theta: float = 0.01, spacing: float = 2e-3,
                   margin: float = 0.05) -> np.ndarray:
    """The float vertices (m, 2), counter-clockwise, of a trapping polygon of the spiral leader around the disc r ≤ κ.

    In the turning frame the leader circles the equilibrium (clockwise). From a start p0 at
    radius r0 (tried: :data:`SPIRAL_STARTS` times κ, at 24 angles) a curve is traced
    forwards along the field turned outwards by the angle ``theta`` (rad), so that the field
    itself crosses it inwards at that angle, for one full turn about the origin, to p1 on
    the ray through p0; the segment p1 → p0 closes it. The field crosses that segment in its
    sense of rotation, inwards when p1 lies inside p0 (the curve contracts over a turn).
    The first start whose curve contracts and keeps a distance of at least (1 + ``margin``) κ
    from the origin is taken; ValueError when none does. ``spacing``: the vertices' spacing.
    """
    from scipy.integrate import solve_ivp

    model = as_model(params)
    f = _float_lone_field(model, kappa)
    c, sn = math.cos(theta), math.sin(theta)

    def turned(t, y):
        fu, fv = f(np.asarray(y))
        return [c * fu - sn * fv, sn * fu + c * fv]

    for r0 in SPIRAL_STARTS:
        for k in range(24):
            phi0 = 2 * math.pi * k / 24
            y0 = [kappa * r0 * math.cos(phi0), kappa * r0 * math.sin(phi0)]

            sol = solve_ivp(turned, (0.0, 8 * math.pi / model.omega), y0, method="DOP853", rtol=1e-10, atol=1e-12,
                            dense_output=True, max_step=0.05)
            raw = np.unwrap(np.arctan2(sol.y[1], sol.y[0]))
            ang = raw - raw[0]
            past = np.nonzero(ang <= -2 * math.pi)[0]
            if len(past) == 0 or past[0] == 0:
                continue
            i = int(past[0])
            from scipy.optimize import brentq

            def wrapped(t, i=i, raw=raw):  # the turned angle at t (continued from the last step before) plus 2π
                y = sol.sol(t)
                a = np.unwrap([raw[i - 1], math.atan2(y[1], y[0])])[1]
                return a - raw[0] + 2 * math.pi

            t_end = brentq(wrapped, sol.t[i - 1], sol.t[i], xtol=1e-14)
            dense = sol.sol(np.linspace(0.0, t_end, 20001)).T
            radii = np.hypot(dense[:, 0], dense[:, 1])
            if not (radii[-1] < radii[0] * (1 - 1e-3) and radii.min() >= (1 + margin) * kappa):
                continue
            step = np.hypot(*np.diff(dense, axis=0).T)
            arc = np.concatenate([[0.0], np.cumsum(step)])
            m = max(8, int(math.ceil(arc[-1] / spacing)))
            ts = np.interp(np.linspace(0.0, arc[-1], m + 1), arc, np.linspace(0.0, t_end, 20001))
            poly = sol.sol(ts).T
            x, y = poly[:, 0], poly[:, 1]
            if np.dot(x, np.roll(y, -1)) - np.dot(y, np.roll(x, -1)) < 0:
                poly = poly[::-1]
            return np.ascontiguousarray(poly, dtype=float)
    raise ValueError(f"no curve traced along the spiral leader's field contracts over a turn while staying outside "
                     f"the disc r <= {1 + margin:g} kappa (kappa = {kappa:g}), so this construction gives no trapping "
                     "polygon; try another `theta` or the ellipse method.")


def fit_dulac(params: Any, kappa: float, vertices: np.ndarray, *, degree: int = 4, n: int = 121,
              bound: float = 30.0) -> Dulac:
    """A Dulac function B = exp(φ), φ a polynomial of ``degree`` in (u, v), for the polygon: the coefficients
    minimise the largest value of div f + ∇φ · f over an n × n lattice of points in the polygon (a linear
    program, coefficients within ± ``bound``). Floats, a guess: the proof decides."""
    from scipy.optimize import linprog

    from ..roa.manifold import points_in_polygon

    model = as_model(params)
    f = _float_lone_field(model, kappa)
    lo, hi = vertices.min(axis=0), vertices.max(axis=0)
    U, V = np.meshgrid(np.linspace(lo[0], hi[0], n), np.linspace(lo[1], hi[1], n))
    pts = np.column_stack([U.ravel(), V.ravel()])
    pts = pts[points_in_polygon(pts, vertices)]
    h = 1e-6
    F0 = f(pts)
    div = ((f(pts + [h, 0.0])[:, 0] - f(pts - [h, 0.0])[:, 0])
           + (f(pts + [0.0, h])[:, 1] - f(pts - [0.0, h])[:, 1])) / (2 * h)
    mons = [(i, j) for i in range(degree + 1) for j in range(degree + 1 - i) if i + j > 0]
    probe = Dulac(mons, np.zeros(len(mons)))
    cols = []
    for k in range(len(mons)):
        one = Dulac([mons[k]], [1.0])
        gu, gv = one.gradient(pts[:, 0], pts[:, 1])
        cols.append(gu * F0[:, 0] + gv * F0[:, 1])
    A = np.column_stack(cols + [-np.ones(len(pts))])
    cost = np.zeros(len(mons) + 1)
    cost[-1] = 1.0
    res = linprog(cost, A_ub=A, b_ub=-div, bounds=[(-bound, bound)] * len(mons) + [(None, None)], method="highs")
    if res.status != 0 or res.x is None:
        return probe
    return Dulac(mons, [float(x) for x in res.x[:-1]])


# --------------------------------------------------------------------------- results


@dataclass(frozen=True)
class PolygonCertificate:
    """The outcome of a polygon proof (a certificate when ``certified``).

    ``vertices`` (m, 2) counter-clockwise; ``edges``: rows (edge, path, bound) with the upper
    bound of n_out · f over each proved edge piece; ``cover``: rows (path, box, verdict,
    bound) of the root box's subdivision (bound: the upper bound of div f, None for
    'outside'); ``undecided_edges``, ``undecided_boxes``: what the budget left; ``problems``:
    reasons that no budget can fix (a polygon that is not simple, the Krawczyk test failing).
    """

    certified: bool
    model: Model
    vertices: np.ndarray
    equilibrium: EquilibriumEnclosure
    root: Box
    edges: tuple
    cover: tuple
    undecided_edges: tuple
    undecided_boxes: tuple
    problems: tuple
    area: float
    pi_roa_radius: float
    seconds: float
    precision: int = _arb.PRECISION
    message: str = ""
    extra: dict = field(default_factory=dict)
    kappa: float | None = None
    dulac: Dulac = field(default_factory=Dulac)
    contains_kappa_circle: bool | None = None

    def summary(self) -> dict[str, Any]:
        counts = {v: sum(1 for b in self.cover if b[2] == v) for v in COVER_VERDICTS}
        return {"certified": self.certified, "method": "polygon",
                "area": self.area if self.certified else None,
                "pi_roa_radius": self.pi_roa_radius if self.certified else None,
                "contains_kappa_circle": (None if self.kappa is None else
                                          bool(self.certified and self.contains_kappa_circle)),
                "polygon_area": self.area, "vertices": len(self.vertices),
                "set": {"type": "polygon", "vertices": [[float(u), float(v)] for u, v in self.vertices]},
                "equilibrium": self.equilibrium.to_dict(), "seconds": self.seconds,
                "model": self.model.to_dict(), "kappa": self.kappa, "dulac": self.dulac.text(),
                "dulac_function": self.dulac.to_dict(),
                "edge_pieces": len(self.edges), "boxes": len(self.cover), "verdicts": counts,
                "undecided_edges": [list(e) for e in self.undecided_edges],
                "undecided": len(self.undecided_boxes) + len(self.undecided_edges),
                "undecided_boxes": [list(b) for _, b in self.undecided_boxes],
                "problems": list(self.problems), "message": self.message, **self.extra}

    def to_dict(self) -> dict[str, Any]:
        from .certificate import certificate_dict

        return certificate_dict(self)

    def write(self, path) -> None:
        from .certificate import write_certificate

        write_certificate(self, path)


# --------------------------------------------------------------------------- the proof


def _krawczyk_box(model: Model, center: np.ndarray, half: float, kappa: float = 0.0) -> EquilibriumEnclosure | None:
    from .equilibrium import _newton

    """The largest box of half-width ``half``, ``half``/2, ... about the Newton-refined centre that passes the
    Krawczyk test and whose enclosure decides the kind (a wide enclosure may leave trace J's sign open: smaller
    boxes are tried then); the last passing box when none decides, None when none passes."""
    x, Jm = _newton(model, kappa, np.asarray(center, float))
    Y = np.linalg.inv(Jm)
    found = None
    while half > 1e-9:
        box = (float(x[0] - half), float(x[0] + half), float(x[1] - half), float(x[1] + half))
        ku, kv = krawczyk(model, kappa, box, Y)
        if inside_interior(ku, kv, box):
            enc = hull_box(ku, kv)
            _, Jz = _arb.jacobian_enclosure(model, kappa, *box_arbs(enc))
            kind, tr, det = classify_jacobian(Jz)
            found = EquilibriumEnclosure(box, ((float(Y[0, 0]), float(Y[0, 1])), (float(Y[1, 0]), float(Y[1, 1]))),
                                         enc, kind, (float_lower(tr), float_upper(tr)),
                                         (float_lower(det), float_upper(det)))
            if kind != "undecided":
                return found
        half *= 0.5
    return found


def root_box(vertices: np.ndarray) -> Box:
    """A square about the vertices' bounding box (a little larger), with float corners."""
    lo, hi = vertices.min(axis=0), vertices.max(axis=0)
    c = 0.5 * (lo + hi)
    side = float(np.max(hi - lo)) * 0.5 * 1.03125
    return (float(c[0] - side), float(c[0] + side), float(c[1] - side), float(c[1] + side))


def classify_box(chk: Checker, box: Box, X: Box) -> tuple[str, float | None]:
    """(verdict, bound): the verdict 'regular', 'equilibrium', 'outside' or 'undecided'."""
    nonzero, div = chk.box_field(box)
    if div < 0:
        if nonzero:
            return "regular", float_upper(div)
        if X[0] <= box[0] and box[1] <= X[1] and X[2] <= box[2] and box[3] <= X[3]:
            return "equilibrium", float_upper(div)
    if chk.box_outside(box):
        return "outside", None
    return "undecided", None


def prove_edges(chk: Checker, max_depth: int, budget: int) -> tuple[list, list, int]:
    rows, undecided, n = [], [], 0
    for i in range(chk.n):
        stack = [""]
        while stack:
            path = stack.pop()
            n += 1
            if n > budget:
                undecided.append((i, path))
                undecided.extend((i, q) for q in stack)
                stack = []
                break
            enc = chk.edge_piece(i, path)
            if enc < 0:
                rows.append((i, path, float_upper(enc)))
            elif len(path) >= max_depth or enc > 0:
                undecided.append((i, path))
            else:
                stack.extend((path + "1", path + "0"))
    return rows, undecided, n


def prove_cover(chk: Checker, root: Box, X: Box, max_depth: int, budget: int) -> tuple[list, list]:
    rows, undecided = [], []
    stack = [("", root)]
    n = 0
    while stack:
        path, box = stack.pop()
        n += 1
        if n > budget:
            undecided.append((path, box))
            undecided.extend(stack)
            break
        verdict, bound = classify_box(chk, box, X)
        if verdict != "undecided":
            rows.append((path, box, verdict, bound))
        elif len(path) >= max_depth:
            undecided.append((path, box))
        else:
            lo, hi = split(box, len(path))
            stack.append((path + "1", hi))
            stack.append((path + "0", lo))
    return rows, undecided


def _pi_roa(chk: Checker, vertices: np.ndarray) -> float:
    a, b = vertices, np.roll(vertices, -1, axis=0)
    e = b - a
    t = np.clip(-np.einsum("ij,ij->i", a, e) / np.maximum(np.einsum("ij,ij->i", e, e), 1e-300), 0.0, 1.0)
    rho = float(np.min(np.hypot(*(a + t[:, None] * e).T))) * (1 - 1e-9)
    for _ in range(30):
        if rho > 0 and chk.disc_inside(rho):
            return rho
        rho *= 0.999
    return 0.0


@refuse_overflow
def certify_polygon(params: Any, polygon: Any = None, *, kappa: float | None = None, delta: float = 5e-4,
                    theta: float | None = None, rho: float = 0.015, spacing: float | None = None,
                    dulac: Dulac | None = None, dulac_degree: int = 4, edge_depth: int = EDGE_DEPTH,
                    max_depth: int = MAX_DEPTH, max_boxes: int = MAX_BOXES) -> PolygonCertificate:
    """Prove that a polygon lies in the basin of the stable equilibrium (see the module docstring).

    Circle law: ``polygon`` (vertices (m, 2), either orientation, taken as floats, exactly)
    defaults to :func:`basin_polygon` with ``delta``, ``theta`` (default 1e-3), ``rho``,
    ``spacing`` (default 1.5e-3), and the Dulac function to B = 1. Spiral leader at ``kappa``
    (default :data:`herdkit.params.DEFAULT_KAPPA`): ``polygon`` defaults to the trapping
    polygon of :func:`spiral_polygon` with ``theta`` (default 0.01) and ``spacing`` (default
    2e-3), and ``dulac`` to :func:`fit_dulac`'s B = exp(φ) with φ of degree ``dulac_degree``;
    ``contains_kappa_circle`` then says whether the disc r ≤ κ is proved inside the polygon.
    ``edge_depth``, ``max_depth``, ``max_boxes``: the budget.
    """
    from .._validate import integer, positive

    t0 = time.perf_counter()
    model = as_model(params)
    _arb.check_model(model)
    spiral = not model.is_circle_law
    if not spiral and kappa is not None:
        raise ValueError("`kappa` only applies to the spiral law (k1 > 0); the circle law has no kappa.")
    if spiral:
        from ..params import DEFAULT_KAPPA

        kappa = positive("kappa", DEFAULT_KAPPA if kappa is None else kappa)
    k = float(kappa) if spiral else 0.0
    theta = (0.01 if spiral else 1e-3) if theta is None else theta
    spacing = (2e-3 if spiral else 1.5e-3) if spacing is None else spacing
    edge_depth = integer("edge_depth", edge_depth, minimum=1, maximum=60)
    max_depth = integer("max_depth", max_depth, minimum=2, maximum=200)
    max_boxes = integer("max_boxes", max_boxes, minimum=1, maximum=10_000_000)
    dulac_degree = integer("dulac_degree", dulac_degree, minimum=1, maximum=10)
    if polygon is None:
        if spiral:
            theta, spacing = (positive(n, x) for n, x in (("theta", theta), ("spacing", spacing)))
            V = spiral_polygon(params, k, theta=theta, spacing=spacing)
            construction = {"theta": theta, "spacing": spacing, "dulac_degree": dulac_degree}
        else:
            delta, theta, rho, spacing = (positive(n, x) for n, x in
                                          (("delta", delta), ("theta", theta), ("rho", rho), ("spacing", spacing)))
            V = basin_polygon(params, delta=delta, theta=theta, rho=rho, spacing=spacing)
            construction = {"delta": delta, "theta": theta, "rho": rho, "spacing": spacing}
    else:
        construction = None
        V = np.asarray(polygon, dtype=float).reshape(-1, 2)
        if len(V) > 1 and np.all(V[0] == V[-1]):
            V = V[:-1]
        if not np.all(np.isfinite(V)):
            raise ValueError("the `polygon`'s vertices must be finite.")
        x, y = V[:, 0], V[:, 1]
        if np.dot(x, np.roll(y, -1)) - np.dot(y, np.roll(x, -1)) < 0:
            V = V[::-1].copy()
    if dulac is None:
        dulac = fit_dulac(params, k, V, degree=dulac_degree) if spiral else Dulac()
    from ..equilibria import equilibria

    eqs = equilibria(params, k) if spiral else equilibria(params)
    with ctx.workprec(_arb.PRECISION):
        chk = Checker(model, [tuple(r) for r in V], k, dulac)
        problems = []
        why = chk.simple()
        if why is not None:
            problems.append(f"the polygon is not proved simple: {why}")
        stable = [e for e in eqs if chk.point_inside(*e.uv)]
        eq = None
        if stable:
            eq = _krawczyk_box(model, stable[0].uv, 0.05 * max(1.0, math.hypot(*stable[0].uv)), k)
        if eq is None or eq.kind != "stable":
            problems.append("no stable equilibrium inside the polygon is proved by the Krawczyk test")
            from .equilibrium import enclose_equilibrium

            eq = eq or enclose_equilibrium(model, k if spiral else None, eqs[0].uv)
        edges, und_e, used = prove_edges(chk, edge_depth, max_boxes)
        root = root_box(V)
        cover, und_b = prove_cover(chk, root, eq.box, max_depth, max(1, max_boxes - used))
        area = float_lower(chk.signed_area())
        radius = _pi_roa(chk, V)
        holds_circle = bool(chk.disc_inside(k)) if spiral else None
    certified = not problems and not und_e and not und_b
    if certified:
        message = f"proved: {len(edges)} edge pieces and {len(cover)} boxes decided"
    else:
        message = "not proved: " + "; ".join(problems + ([f"{len(und_e)} edge pieces undecided"] if und_e else [])
                                            + ([f"{len(und_b)} boxes undecided"] if und_b else []))
    extra = {"construction": construction}
    return PolygonCertificate(bool(certified), model, V, eq, root, tuple(edges), tuple(cover), tuple(und_e),
                              tuple(und_b), tuple(problems), area, radius, time.perf_counter() - t0,
                              _arb.PRECISION, message, extra, k if spiral else None, dulac, holds_circle)


# --------------------------------------------------------------------------- re-checking a file's content


def check_polygon(rejected: type, vertices: list, eq_box: Box, Y: Any, Z: Box, model: Model, root: Box,
                  edge_rows: list, cover_rows: list, kappa: float = 0.0, dulac: Dulac | None = None) -> dict[str, Any]:
    """Re-verify a polygon proof (raises ``rejected`` with the reason); the summary when valid."""
    chk = Checker(model, vertices, kappa, dulac)
    if not chk.signed_area() > 0:
        raise rejected("the polygon is not proved counter-clockwise")
    why = chk.simple()
    if why is not None:
        raise rejected(f"the polygon is not proved simple ({why})")
    ku, kv = krawczyk(model, chk.kappa, eq_box, Y)
    if not inside_interior(ku, kv, eq_box):
        raise rejected("the Krawczyk test fails on the equilibrium's box")
    k_box = hull_box(ku, kv)
    if not (Z[0] <= k_box[0] and k_box[1] <= Z[1] and Z[2] <= k_box[2] and k_box[3] <= Z[3]):
        raise rejected("the equilibrium's enclosure does not contain K(X)")
    _, J = _arb.jacobian_enclosure(model, chk.kappa, *box_arbs(Z))
    kind = classify_jacobian(J)[0]
    if kind != "stable":
        raise rejected(f"the equilibrium is not proved stable on its enclosure (it is {kind})")
    # (i) every edge tiled by proved pieces
    by_edge: dict[int, list[str]] = {}
    for k, (i, path, stored) in enumerate(edge_rows):
        if not (0 <= i < chk.n):
            raise rejected(f"edge piece {k} names no edge of the polygon")
        by_edge.setdefault(i, []).append(path)
        enc = chk.edge_piece(i, path)
        bound = float_upper(enc)
        if bound != stored:
            raise rejected(f"edge piece {k}'s bound {stored!r} is not the recomputed {bound!r}")
        if not enc < 0:
            raise rejected(f"edge piece {k}'s bound {bound!r} on n_out . f is not negative")
    for i in range(chk.n):
        paths = by_edge.get(i)
        if not paths:
            raise rejected(f"edge {i} has no proved pieces, so the field is not proved to point inwards on it")
        gap = missing_piece(paths)
        if gap is not None and paths != [""]:
            raise rejected(f"the pieces of edge {i} do not tile it ({gap})")
    # (ii), (iii) the cover
    if not all(root[0] <= u <= root[1] and root[2] <= v <= root[3] for u, v in chk.V):
        raise rejected("the root box does not contain the polygon")
    paths = [r[0] for r in cover_rows]
    gap = missing_piece(paths) if paths != [""] else None
    if gap is not None:
        raise rejected(f"the boxes do not tile the root box ({gap}), so they do not cover the polygon")
    counts = {v: 0 for v in COVER_VERDICTS}
    for k, (path, verdict, box, stored) in enumerate(cover_rows):
        if box != box_of_path(root, path):
            raise rejected(f"box {k} is not the box its path {path!r} names in the subdivision of the root")
        counts[verdict] += 1
        if verdict == "outside":
            if not chk.box_outside(box):
                raise rejected(f"box {k} is marked outside but is not proved disjoint from the polygon")
            continue
        nonzero, div = chk.box_field(box)
        bound = float_upper(div)
        if bound != stored:
            raise rejected(f"box {k}'s bound {stored!r} is not the recomputed {bound!r}")
        if not div < 0:
            raise rejected(f"box {k}'s bound {bound!r} on div(B f) / B is not negative")
        if verdict == "regular" and not nonzero:
            raise rejected(f"box {k} is marked regular but f is not proved nonzero on it")
        if verdict == "equilibrium" and not (eq_box[0] <= box[0] and box[1] <= eq_box[1] and eq_box[2] <= box[2]
                                             and box[3] <= eq_box[3]):
            raise rejected(f"box {k} is marked equilibrium but does not lie in the Krawczyk box")
    V = np.array(chk.V)
    spiral = not model.is_circle_law
    return {"method": "polygon", "model": model.to_dict(), "kappa": chk.kappa if spiral else None,
            "area": float_lower(chk.signed_area()), "pi_roa_radius": _pi_roa(chk, V),
            "contains_kappa_circle": bool(chk.disc_inside(chk.kappa)) if spiral else None, "vertices": chk.n,
            "edge_pieces": len(edge_rows), "boxes": len(cover_rows), "verdicts": counts,
            "equilibrium": {"enclosure": list(Z), "box": list(eq_box)}, "dulac": chk.dulac.text()}
