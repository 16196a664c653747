"""Certified Lyapunov ellipses: a proof, by branch and bound in ball arithmetic, that an ellipse lies in the basin.

The set is E = {x : (x − c)ᵀ A (x − c) ≤ 1} about the stable equilibrium x*, which the
Krawczyk test (:mod:`.equilibrium`) encloses in a tiny box Z. The Lyapunov function
is V(x) = (x − x*)ᵀ A (x − x*), centred on the true equilibrium, with
V̇(x) = 2 (x − x*)ᵀ A f(x). Write ‖w‖ = √(wᵀ A w) and δ ≥ ‖c − x*‖ (bounded over Z).
The proof shows V̇ < 0 on E⁺ = {‖x − c‖ ≤ 1 + 2δ}, except at x*.

A square root box that contains E⁺ is bisected (u at even depths, v at odd ones) into
boxes, each of which is proved

* *outside* E⁺ (a lower bound of (x − c)ᵀ A (x − c) on the box exceeds (1 + 2δ)²), or
* *inside the core* K, a box about Z on which every symmetric matrix A J + Jᵀ A, J in
  the enclosure of the Jacobian over K, is negative definite (an upper bound of its
  largest eigenvalue, the closed form of a 2 × 2 symmetric matrix evaluated on the
  entries' balls, is < 0): for x in K, V̇(x) = (x − x*)ᵀ (A J̄ + J̄ᵀ A)(x − x*) with J̄
  the mean of J on the segment [x*, x], which lies in that enclosure (K is convex,
  f(x*) = 0), so V̇ < 0 on K except at x*; or
* *decreasing*: an upper bound of V̇ on the box is < 0, the smaller of the natural
  enclosure 2 (X − Z)ᵀ A f(X) and the mean-value form V̇(m) + ∇V̇(X)·(X − m), both over
  every x* ∈ Z (the field and its gradient from :mod:`._arb`).

A box that is none of these is bisected, up to ``max_depth`` bisections and
``max_boxes`` boxes; what is left is reported *undecided*, never dropped. A box whose
midpoint m lies in E with V̇(m) > 0 proved ends the search: E is then not a sublevel
set of a Lyapunov function of this shape (reported as the counterexample).

When every box is decided: S = {‖x − x*‖ ≤ 1 + δ} satisfies E ⊂ S ⊂ E⁺ and V̇ < 0 on
S except at x*; S does not hold the pursuer's singular point (no box holding it has a
finite bound), and elsewhere f is locally Lipschitz (r = |x| of the spiral law's
feedback is Lipschitz at the origin too). So S is positively invariant and every
solution in it converges to x* (Lyapunov, LaSalle): E is a proven subset of the basin
of x*.

:func:`largest_certified_ellipse` keeps the shape of a given ellipse (by default the
optimised ellipse of :func:`herdkit.roa.leader_ellipse`) and finds the largest level
that the same subdivision proves: boxes are visited in order of their lower bound of
(x − c)ᵀ A (x − c), and the level is capped below the first box that cannot be
decided; the certificate of that ellipse is then built and checked.
"""

from __future__ import annotations

import heapq
import math
import time
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from flint import arb, ctx

from .._validate import at_params, refuse_overflow
from ..model import Model, as_model
from . import _arb
from ._arb import Jet, float_lower, float_upper, lone_field, square
from .equilibrium import Box, EquilibriumEnclosure, _kappa, box_arbs, enclose_equilibrium, midpoint

__all__ = ["EllipseCertificate", "certify_ellipse", "largest_certified_ellipse", "MAX_DEPTH", "MAX_BOXES",
           "Problem", "split", "box_of_path"]

MAX_DEPTH = 44
"""Most bisections from the root box to a box (22 per axis: boxes down to 2⁻²² of the root's side)."""
MAX_BOXES = 40000
"""Most boxes one proof examines; what is left then is reported undecided."""

VERDICTS = ("outside", "core", "decrease")

SAMPLING = {"n_constraint": 180, "n_constraint_radii": 8, "n_verify": 10_000, "n_interior_angles": 180,
            "n_interior_radii": 20}
"""The sampling options of :func:`herdkit.roa.leader_ellipse` when it gives the shape to prove (coarser than its
defaults: the proof, not the sampled check, decides)."""


# --------------------------------------------------------------------------- the subdivision


def split(box: Box, depth: int) -> tuple[Box, Box]:
    """The two halves of a box at ``depth`` (u is halved at even depths, v at odd ones), the lower half first."""
    u0, u1, v0, v1 = box
    if depth % 2 == 0:
        m = 0.5 * u0 + 0.5 * u1
        return (u0, m, v0, v1), (m, u1, v0, v1)
    m = 0.5 * v0 + 0.5 * v1
    return (u0, u1, v0, m), (u0, u1, m, v1)


def box_of_path(root: Box, path: str) -> Box:
    """The box reached from ``root`` by the halves named in ``path`` ('0' lower, '1' upper)."""
    box = root
    for depth, bit in enumerate(path):
        box = split(box, depth)[bit == "1"]
    return box


def missing_piece(paths: list[str]) -> str | None:
    """None when the leaves ``paths`` tile the root exactly (every split has both halves, no leaf is split);
    otherwise a description of the first gap or overlap."""
    leaves = set(paths)
    if len(leaves) != len(paths):
        dup = next(p for p in paths if paths.count(p) > 1)
        return f"the box at path {dup!r} appears twice"
    if not leaves:
        return "there are no boxes"
    internal = {p[:i] for p in leaves for i in range(len(p))}
    overlap = sorted(leaves & internal, key=len)
    if overlap:
        return f"the box at path {overlap[0]!r} is listed and also split"
    for p in sorted(internal, key=lambda s: (len(s), s)):
        for bit in "01":
            child = p + bit
            if child not in leaves and child not in internal:
                return f"the piece at path {child!r} is missing"
    return None


# --------------------------------------------------------------------------- the numbers of one proof


class Problem:
    """One ellipse proof's numbers as balls: the field, the set, the equilibrium's enclosure and the core."""

    def __init__(self, model: Model, kappa: float, center: tuple[float, float], A: tuple[float, float, float],
                 enclosure: Box) -> None:
        self.model, self.kappa = model, kappa
        self.cu, self.cv = float(center[0]), float(center[1])
        self.a11, self.a12, self.a22 = (float(a) for a in A)
        a11, a12, a22 = arb(self.a11), arb(self.a12), arb(self.a22)
        self.det = a11 * a22 - a12 * a12
        self.t = a12 / a11
        self.s = self.det / a11
        self.Zu, self.Zv = box_arbs(enclosure)
        self.enclosure = enclosure
        self.positive_definite = bool(a11 > 0 and self.det > 0)
        # δ ≥ ‖c − x*‖ over Z, and the cover level (1 + 2δ)²
        dz = self._q(self.Zu - self.cu, self.Zv - self.cv)
        delta = dz.nonnegative_part().sqrt()
        self.delta = delta
        self.cover = square(1 + 2 * delta)
        self.cover_hi = arb(float_upper(self.cover)) if self.cover.is_finite() else arb("inf")

    def _q(self, du: arb, dv: arb) -> arb:
        """(x − c)ᵀ A (x − c) as a11 (du + t dv)² + (det/a11) dv²: a sum of two tight squares."""
        return self.a11 * square(du + self.t * dv) + self.s * square(dv)

    def q_lower(self, box: Box) -> arb:
        """A ball whose lower end bounds (x − c)ᵀ A (x − c) from below on the box."""
        U, V = box_arbs(box)
        return self._q(U - self.cu, V - self.cv)

    def q_point(self, u: float, v: float) -> arb:
        return self._q(arb(u) - self.cu, arb(v) - self.cv)

    def bounding_half_widths(self) -> tuple[arb, arb]:
        """Half-widths of the bounding box of E⁺: (1 + 2δ) √(a22/det), (1 + 2δ) √(a11/det)."""
        L = 1 + 2 * self.delta
        return L * (self.a22 / self.det).sqrt(), L * (self.a11 / self.det).sqrt()

    def _g(self, wu: Any, wv: Any, fu: Any, fv: Any) -> Any:
        return 2 * (wu * (self.a11 * fu + self.a12 * fv) + wv * (self.a12 * fu + self.a22 * fv))

    def vdot(self, box: Box) -> tuple[arb, arb]:
        """(an enclosure of V̇ over the box, for every x* ∈ Z; the enclosure of V̇ at its midpoint)."""
        U, V = box_arbs(box)
        ju, jv = Jet.variables(U, V)
        fu, fv = lone_field(self.model, self.kappa, ju, jv)
        g = self._g(ju - self.Zu, jv - self.Zv, fu, fv)
        mu, mv = midpoint(box)
        pu, pv = lone_field(self.model, self.kappa, arb(mu), arb(mv))
        gm = self._g(arb(mu) - self.Zu, arb(mv) - self.Zv, pu, pv)
        enc = g.v
        if g.du.is_finite() and g.dv.is_finite() and gm.is_finite():
            centred = gm + g.du * (U - mu) + g.dv * (V - mv)
            if not enc.is_finite() or centred.upper() < enc.upper():
                enc = centred
        return enc, gm

    def core_bound(self, core: Box) -> arb:
        """An upper bound (a ball) of the largest eigenvalue of A J + Jᵀ A over J in the Jacobian's enclosure on ``core``."""
        U, V = box_arbs(core)
        _, ((j11, j12), (j21, j22)) = _arb.jacobian_enclosure(self.model, self.kappa, U, V)
        b11 = self.a11 * j11 + self.a12 * j21  # (A J)_{ij}
        b12 = self.a11 * j12 + self.a12 * j22
        b21 = self.a12 * j11 + self.a22 * j21
        b22 = self.a12 * j12 + self.a22 * j22
        m11, m22, m12 = 2 * b11, 2 * b22, b12 + b21
        half_trace = (m11 + m22) / 2
        return half_trace + (square((m11 - m22) / 2) + square(m12)).nonnegative_part().sqrt()

    def contains_enclosure(self, core: Box) -> bool:
        z = self.enclosure
        return core[0] < z[0] and z[1] < core[1] and core[2] < z[2] and z[3] < core[3]

    def classify(self, box: Box, core: Box | None) -> tuple[str, float | None, bool]:
        """(verdict or 'undecided', its bound, whether V̇ > 0 is proved at a midpoint inside E)."""
        q = self.q_lower(box)
        if q > self.cover_hi:
            return "outside", float_lower(q), False
        if core is not None and core[0] <= box[0] and box[1] <= core[1] and core[2] <= box[2] and box[3] <= core[3]:
            return "core", None, False
        enc, gm = self.vdot(box)
        if enc < 0:
            return "decrease", float_upper(enc), False
        bad = False
        if gm > 0:
            mu, mv = midpoint(box)
            bad = bool(self.q_point(mu, mv) < 1)
        return "undecided", None, bad


# --------------------------------------------------------------------------- results


@dataclass(frozen=True)
class EllipseCertificate:
    """The outcome of an ellipse proof (a certificate when ``certified``).

    Attributes
    ----------
    certified : bool
        Every box of the subdivision is decided: E = {(x − c)ᵀ A (x − c) ≤ 1} is a proven
        subset of the basin of the enclosed equilibrium.
    model, kappa
        The model (a lone evader) and κ (None for the circle law).
    center, A : ndarray
        The ellipse (floats, taken exactly).
    equilibrium : EquilibriumEnclosure
    core : box or None
        The core box K about the equilibrium; ``core_bound`` its eigenvalue bound (< 0).
    root : box
        The square that the subdivision starts from (it contains E⁺).
    boxes : tuple of (path, box, verdict, bound)
        The decided boxes; ``bound`` is the lower bound of (x − c)ᵀ A (x − c) for 'outside',
        the upper bound of V̇ for 'decrease', None for 'core'.
    undecided : tuple of (path, box)
        Boxes left undecided (empty when certified).
    counterexample : (u, v) or None
        A point of E where V̇ > 0 is proved (then no level of this ellipse at 1 certifies).
    seconds : float
        Wall time of the proof.
    shape_area : float or None
        The area of the ellipse whose shape was kept (the sampled one), for
        :func:`largest_certified_ellipse`.
    """

    certified: bool
    model: Model
    kappa: float | None
    center: np.ndarray
    A: np.ndarray
    equilibrium: EquilibriumEnclosure
    core: Box | None
    core_bound: float
    root: Box
    boxes: tuple
    undecided: tuple
    counterexample: tuple[float, float] | None
    seconds: float
    precision: int = _arb.PRECISION
    shape_area: float | None = None
    message: str = ""
    extra: dict = field(default_factory=dict)

    @property
    def area(self) -> float:
        """π / √det A."""
        return math.pi / math.sqrt(float(np.linalg.det(self.A)))

    @property
    def pi_roa_radius(self) -> float:
        """The radius of the largest disc about the target inside E (so inside every rotation of E); 0 when the
        target is outside E. A float lower bound proved by :func:`disc_radius`."""
        return disc_radius(self.center, self.A)

    def summary(self) -> dict[str, Any]:
        """The JSON summary of ``herdkit certify``."""
        counts = {v: sum(1 for b in self.boxes if b[2] == v) for v in VERDICTS}
        return {
            "certified": self.certified,
            "method": "ellipse",
            "area": self.area if self.certified else None,
            "pi_roa_radius": self.pi_roa_radius if self.certified else None,
            "contains_kappa_circle": (None if self.kappa is None else
                                      bool(self.certified and self.pi_roa_radius >= self.kappa)),
            "equilibrium": self.equilibrium.to_dict(),
            "seconds": self.seconds,
            "set": {"type": "ellipse", "center": [float(x) for x in self.center],
                    "matrix": [[float(x) for x in row] for row in self.A], "area": self.area},
            "shape_area": self.shape_area,
            "model": self.model.to_dict(),
            "kappa": self.kappa,
            "boxes": len(self.boxes),
            "verdicts": counts,
            "undecided": len(self.undecided),
            "undecided_boxes": [list(box) for _, box in self.undecided],
            "counterexample": None if self.counterexample is None else list(self.counterexample),
            "core": None if self.core is None else {"box": list(self.core), "eigenvalue_bound": self.core_bound},
            "message": self.message,
        }

    def to_dict(self) -> dict[str, Any]:
        """The certificate file's content (see :mod:`herdkit.certify.certificate`)."""
        from .certificate import certificate_dict

        return certificate_dict(self)

    def write(self, path) -> None:
        """Write the certificate as JSON (every number a float.hex string)."""
        from .certificate import write_certificate

        write_certificate(self, path)


# --------------------------------------------------------------------------- the proof


def _ellipse_numbers(ellipse: Any, center: Any, A: Any) -> tuple[np.ndarray, np.ndarray]:
    if ellipse is not None:
        center, A = ellipse.center, ellipse.A
    c = np.asarray(center, dtype=float).reshape(2)
    M = np.asarray(A, dtype=float).reshape(2, 2)
    if not (np.all(np.isfinite(c)) and np.all(np.isfinite(M))):
        raise ValueError("the ellipse's `center` and matrix `A` must be finite.")
    M = np.array([[M[0, 0], M[0, 1]], [M[0, 1], M[1, 1]]])  # symmetric: the upper triangle is used
    return c, M


def _start(params: Any, kappa: float | None, ellipse: Any, center: Any, A: Any):
    """The model, κ, the equilibrium's enclosure and the ellipse; the sampled ellipse when none is given."""
    model = as_model(params)
    _arb.check_model(model)
    k = _kappa(model, kappa)
    if ellipse is None and center is None:
        from ..roa.lyapunov import leader_ellipse

        ellipse = leader_ellipse(params, None if model.is_circle_law else k, **SAMPLING)
    c, M = _ellipse_numbers(ellipse, center, A)
    eq = enclose_equilibrium(model, None if model.is_circle_law else k, c)
    if eq.kind != "stable":
        raise ValueError(at_params(f"the equilibrium at ({c[0]:.6g}, {c[1]:.6g}) is not proved stable (it is "
                                   f"{eq.kind}), and an ellipse certificate needs a stable equilibrium", model))
    return model, k, eq, c, M


def _core(problem: Problem, A: np.ndarray, eq: EquilibriumEnclosure) -> tuple[Box | None, float]:
    """The largest core box tried (halving from 0.7 × the minor semi-axis) on which the eigenvalue bound is < 0."""
    lam = float(np.max(np.linalg.eigvalsh(A)))
    rho = 0.7 / math.sqrt(lam) if lam > 0 and math.isfinite(lam) else 0.0
    cu, cv = (float(x) for x in eq.center)
    for _ in range(40):
        if not rho > 0:
            break
        core = (cu - rho, cu + rho, cv - rho, cv + rho)
        if problem.contains_enclosure(core):
            bound = problem.core_bound(core)
            if bound < 0:
                return core, float_upper(bound)
        rho *= 0.5
    return None, math.nan


def _root(problem: Problem) -> Box:
    """A square of floats that contains the bounding box of E⁺ (with a relative margin of 10⁻⁶)."""
    hu, hv = problem.bounding_half_widths()
    h = max(float_upper(hu), float_upper(hv)) * (1 + 1e-6)
    cu, cv = problem.cu, problem.cv
    return (math.nextafter(cu - h, -math.inf), math.nextafter(cu + h, math.inf),
            math.nextafter(cv - h, -math.inf), math.nextafter(cv + h, math.inf))


def _prove(problem: Problem, root: Box, core: Box | None, max_depth: int, max_boxes: int):
    """Depth-first subdivision of ``root``: (decided leaves, undecided boxes, counterexample)."""
    stack: list[tuple[str, Box]] = [("", root)]
    leaves: list[tuple[str, Box, str, float | None]] = []
    undecided: list[tuple[str, Box]] = []
    counterexample = None
    n = 0
    while stack:
        path, box = stack.pop()
        n += 1
        if n > max_boxes:
            undecided.append((path, box))
            undecided.extend(stack)
            break
        verdict, bound, bad = problem.classify(box, core)
        if verdict != "undecided":
            leaves.append((path, box, verdict, bound))
            continue
        if bad:
            counterexample = midpoint(box)
            undecided.append((path, box))
            undecided.extend(stack)
            break
        depth = len(path)
        if depth >= max_depth:
            undecided.append((path, box))
            continue
        lo, hi = split(box, depth)
        stack.append((path + "1", hi))
        stack.append((path + "0", lo))
    return leaves, undecided, counterexample


def _check_budget(max_depth: Any, max_boxes: Any) -> tuple[int, int]:
    from .._validate import integer

    return (integer("max_depth", max_depth, minimum=2, maximum=200),
            integer("max_boxes", max_boxes, minimum=1, maximum=10_000_000))


@refuse_overflow
def certify_ellipse(params: Any, kappa: float | None = None, *, ellipse: Any = None, center: Any = None, A: Any = None,
                    max_depth: int = MAX_DEPTH, max_boxes: int = MAX_BOXES, root: Box | None = None
                    ) -> EllipseCertificate:
    """Prove that the ellipse {(x − c)ᵀ A (x − c) ≤ 1} lies in the basin of the stable equilibrium it surrounds.

    Parameters
    ----------
    params : HerdingParams or Model
        A built-in law, no speed limit; the lone evader's field (the leader's under the spiral law).
    kappa : float, optional
        The spiral law's κ (default :data:`herdkit.params.DEFAULT_KAPPA`); the circle law has none.
    ellipse : LyapunovEllipse, optional
        The ellipse (its ``center`` and ``A``); or give ``center`` and ``A``. Default: the
        optimised ellipse of :func:`herdkit.roa.leader_ellipse`.
    max_depth, max_boxes : int
        The subdivision's budget; boxes left then are reported undecided.
    root : box, optional
        The square to subdivide (default: one about c that contains the ellipse's
        bounding box); it must contain the ellipse (refused otherwise).

    Returns
    -------
    EllipseCertificate
        ``certified`` True when every box is decided (see the module docstring).
    """
    t0 = time.perf_counter()
    max_depth, max_boxes = _check_budget(max_depth, max_boxes)
    model, k, eq, c, M = _start(params, kappa, ellipse, center, A)
    with ctx.workprec(_arb.PRECISION):
        return _certify(model, k, eq, c, M, max_depth, max_boxes, root, t0)


def _certify(model, k, eq, c, M, max_depth, max_boxes, root, t0, shape_area=None, core=None) -> EllipseCertificate:
    problem = Problem(model, k, (c[0], c[1]), (M[0, 0], M[0, 1], M[1, 1]), eq.enclosure)
    kappa_out = None if model.is_circle_law else k
    if not problem.positive_definite:
        raise ValueError("the ellipse's matrix `A` is not positive definite.")
    if core is None:
        core, core_bound = _core(problem, M, eq)
    else:  # the core box of a search at another level: its bound for this matrix
        bound = problem.core_bound(core)
        core, core_bound = (core, float_upper(bound)) if bound < 0 else (None, math.nan)
    box0 = _root(problem)
    if root is None:
        root = box0
    elif not (root[0] <= box0[0] and box0[1] <= root[1] and root[2] <= box0[2] and box0[3] <= root[3]):
        raise ValueError("the `root` box does not contain the ellipse.")
    leaves, undecided, bad = _prove(problem, root, core, max_depth, max_boxes)
    certified = not undecided and bad is None
    if certified:
        message = f"proved: {len(leaves)} boxes decided"
    elif bad is not None:
        message = (f"not proved: V-dot > 0 at ({bad[0]:.6g}, {bad[1]:.6g}) inside the ellipse, so no Lyapunov "
                   "function of this shape proves it")
    else:
        message = f"not proved: {len(undecided)} boxes undecided at the depth or box budget"
    return EllipseCertificate(bool(certified), model, kappa_out, c, M, eq, core, core_bound, root, tuple(leaves),
                              tuple(undecided), bad, time.perf_counter() - t0, _arb.PRECISION, shape_area, message)


def _largest_level(problem: Problem, root: Box, core: Box | None, cap: float, max_depth: int, max_boxes: int) -> float:
    """The largest level γ ≤ ``cap`` of (x − c)ᵀ A (x − c) below which every box of the subdivision is decided
    (best-first: boxes in order of their lower bound)."""
    heap: list[tuple[float, str, Box]] = [(float_lower(problem.q_lower(root)), "", root)]
    gamma = cap
    n = 0
    while heap:
        qlo, path, box = heapq.heappop(heap)
        if qlo >= gamma:
            break
        n += 1
        if n > max_boxes:
            gamma = min(gamma, qlo)
            break
        verdict, _, bad = problem.classify(box, core)
        if verdict != "undecided":
            continue
        depth = len(path)
        if bad or depth >= max_depth:
            gamma = min(gamma, qlo)
            continue
        for bit, child in zip("01", split(box, depth)):
            heapq.heappush(heap, (float_lower(problem.q_lower(child)), path + bit, child))
    return max(gamma, 0.0)


@refuse_overflow
def largest_certified_ellipse(params: Any, kappa: float | None = None, *, ellipse: Any = None, center: Any = None,
                              A: Any = None, max_depth: int = MAX_DEPTH, max_boxes: int = MAX_BOXES
                              ) -> EllipseCertificate:
    """The largest ellipse of the given shape (default: :func:`herdkit.roa.leader_ellipse`'s) that is proved.

    The shape and centre are kept and the level γ ≤ 1 of {(x − c)ᵀ A (x − c) ≤ γ} is shrunk
    until every box of the subdivision is decided (one best-first pass over the boxes,
    see the module docstring); the certificate is then built for A/γ, over the same root
    square, exactly as :func:`certify_ellipse` does. ``certified`` is False when no
    positive level is proved.
    """
    t0 = time.perf_counter()
    max_depth, max_boxes = _check_budget(max_depth, max_boxes)
    model, k, eq, c, M = _start(params, kappa, ellipse, center, A)
    shape_area = math.pi / math.sqrt(float(np.linalg.det(M)))
    with ctx.workprec(_arb.PRECISION):
        problem = Problem(model, k, (c[0], c[1]), (M[0, 0], M[0, 1], M[1, 1]), eq.enclosure)
        if not problem.positive_definite:
            raise ValueError("the ellipse's matrix `A` is not positive definite.")
        core, _ = _core(problem, M, eq)
        root = _root(problem)
        cap = float_upper(problem.cover)
        gamma_hat = _largest_level(problem, root, core, cap, max_depth, max_boxes)
        # the certified level γ: its cover (√γ + 2δ)² (in the units of A) must stay below γ̂
        delta = float_upper(problem.delta)
        last = None
        if gamma_hat >= cap:
            scale = 1.0
        else:
            scale = (max(math.sqrt(gamma_hat) - 2 * delta, 0.0) ** 2) * (1 - 1e-9)
        for _ in range(4):
            if not scale > 0:
                break
            M_s = M if scale == 1.0 else M / scale
            last = _certify(model, k, eq, c, M_s, max_depth, 2 * max_boxes + 1, root, t0, shape_area, core)
            if last.certified:
                return last
            scale *= 1 - 1e-6
        if last is None:
            last = _certify(model, k, eq, c, M, max_depth, 1, root, t0, shape_area)
        return EllipseCertificate(**{**last.__dict__, "certified": False, "seconds": time.perf_counter() - t0,
                                     "message": "no level of this ellipse is proved: " + last.message})


# --------------------------------------------------------------------------- the PI-ROA disc


def disc_radius(center: Any, A: Any) -> float:
    """A float ρ with the disc |x| ≤ ρ proved inside {(x − c)ᵀ A (x − c) ≤ 1} (0 when the origin is not inside).

    ρ starts from the sampled distance of the origin to the boundary (as
    :func:`herdkit.roa.pi_roa_radius` computes it) less 10⁻⁷ relative, and is proved by
    bounding (x − c)ᵀ A (x − c) < 1 on the circle |x| = ρ over angle intervals (the
    quadratic form is convex, so its maximum on the disc is on the circle); it is
    shrunk until that holds.
    """
    from ..roa.lyapunov import LyapunovEllipse, pi_roa_radius

    c = np.asarray(center, dtype=float)
    M = np.asarray(A, dtype=float)
    ell = LyapunovEllipse(A=M, center=c, verified=True, worst_margin=0.0, n_checked=0, initial_A=M)
    rho = pi_roa_radius(ell) * (1 - 1e-7)
    if not rho > 0:
        return 0.0
    with ctx.workprec(_arb.PRECISION):
        for _ in range(30):
            if _circle_inside(c, M, rho):
                return float(rho)
            rho *= 0.999
    return 0.0


def _circle_inside(c: np.ndarray, M: np.ndarray, rho: float, pieces: int = 64, max_pieces: int = 20000) -> bool:
    """(x − c)ᵀ A (x − c) < 1 proved on the circle |x| = ρ: angle pieces, each bounded by the centred form
    q(θ_m) + q'(Θ)(Θ − θ_m) (sharp near the tangency, where q' vanishes), bisected while not proved."""
    a11, a12, a22 = arb(float(M[0, 0])), arb(float(M[0, 1])), arb(float(M[1, 1]))
    cu, cv = arb(float(c[0])), arb(float(c[1]))
    two_pi = 2 * arb.pi()

    def q_and_slope(theta: arb) -> tuple[arb, arb]:
        cos, sin = theta.cos(), theta.sin()
        du, dv = rho * cos - cu, rho * sin - cv
        gu, gv = a11 * du + a12 * dv, a12 * du + a22 * dv  # A (x − c)
        return du * gu + dv * gv, 2 * rho * (gv * cos - gu * sin)  # q and dq/dθ

    stack = [(arb(i) / pieces, arb(i + 1) / pieces) for i in range(pieces)]
    seen = 0
    while stack:
        lo, hi = stack.pop()
        seen += 1
        if seen > max_pieces:
            return False
        mid = (lo + hi) / 2
        theta = arb.union(lo, hi) * two_pi
        q_mid, _ = q_and_slope(mid * two_pi)
        _, slope = q_and_slope(theta)
        q = q_mid + slope * (theta - mid * two_pi)
        if q < 1:
            continue
        stack.append((lo, mid))
        stack.append((mid, hi))
    return True
