"""Rigorous enclosures of a lone evader's turning-frame field and its Jacobian (python-flint ``arb`` balls).

The field is the model layer's: :func:`lone_field` calls the functions of
:mod:`herdkit.model._formulas` themselves (``pursuer_radius``, ``speed_over_distance``,
``uv_velocity``) on ``arb`` balls, or on :class:`Jet` numbers (an ``arb`` value with
its two partial derivatives), instead of floats. Those functions use only arithmetic
and NumPy ufuncs, and a NumPy ufunc applied to a Python object calls the object's
method of the same name (``np.sqrt(x)`` is ``x.sqrt()``), which for ``arb`` is Arb's
rigorous ball function. So the enclosure of each formula is the formula itself,
evaluated in ball arithmetic: every operation returns a ball that contains every value
the operation takes on its argument balls, whence (by induction over the formula) the
final ball contains the field at every point of the input box. Nothing is typed twice.

Only two pieces of :meth:`herdkit.model.Model.field` are not in ``_formulas`` and are
written here: the evader's radius r = hypot(u, v) (for the spiral law's feedback) and
the squared distance to the pursuer d² = (u − r_p)² + v², both with :func:`square`, the
tight square of a ball (a ball that straddles 0 squares to [0, max²], not to a ball
with negative numbers in it).

What is covered: a lone evader (so the feedback mode and repulsion play no role) under
a built-in law (inverse power, exponential, saturated) with the pursuer on the circle
law (k1 = 0, at (R, 0), the frame turning at ω) or on the spiral law fed back from the
evader itself (r_p = R e^{k1 (r − κ)}), without a speed limit.
"""

from __future__ import annotations

import math
from typing import Any

from flint import arb, ctx

from ..model import Exponential, InversePower, Model, Saturated
from ..model import _formulas as F

__all__ = [
    "PRECISION",
    "Jet",
    "check_model",
    "interval",
    "point",
    "square",
    "hypot",
    "lone_field",
    "field_enclosure",
    "jacobian_enclosure",
    "float_upper",
    "float_lower",
]

PRECISION = 64
"""Bits of the ball arithmetic (the midpoints' precision; radii are always rounded outwards)."""


def check_model(model: Model) -> None:
    """Refuse, in one sentence, a model whose lone-evader field has no interval version here."""
    if not isinstance(model, Model):
        raise TypeError(f"`params` must be a HerdingParams or a herdkit Model, got {type(model).__name__}.")
    if type(model.evader) not in (InversePower, Exponential, Saturated):
        raise ValueError(f"the {model.evader.name} law has no interval version; certificates need a built-in law "
                         "(inverse-power, exponential or saturated).")
    if model.pursuer.speed_limit is not None:
        raise ValueError("certificates cover a pursuer without a speed limit; drop `speed_limit`.")


# --------------------------------------------------------------------------- balls


def interval(lo: float, hi: float) -> arb:
    """A ball that contains the closed interval [lo, hi] of floats."""
    if lo == hi:
        return arb(lo)
    return arb.union(arb(lo), arb(hi))


def point(x: float) -> arb:
    """The float x as an exact ball."""
    return arb(x)


def square(x: Any) -> Any:
    """x² of a ball (or a :class:`Jet`, or a float), tight where the ball straddles 0: [0, |x|_max²]."""
    if isinstance(x, Jet):
        return Jet(square(x.v), 2 * x.v * x.du, 2 * x.v * x.dv)
    if isinstance(x, arb):
        if x > 0 or x < 0:
            return x * x
        top = x.abs_upper()
        return (top * top).union(arb(0)).nonnegative_part()
    return x * x


def value(x: Any) -> Any:
    """The ``arb`` value of a ball, of a :class:`Jet`, or of a jet of jets."""
    while isinstance(x, Jet):
        x = x.v
    return x


def _sqrt_nonnegative(x: Any) -> Any:
    """√x of a quantity known to be ≥ 0 (a sum of squares): the ball's negative part, an artefact, is dropped."""
    if isinstance(x, Jet):
        s = _sqrt_nonnegative(x.v)
        return Jet(s, x.du / (2 * s), x.dv / (2 * s))
    return x.nonnegative_part().sqrt()


def hypot(u: Any, v: Any) -> Any:
    """√(u² + v²): the evader's radius.

    On jets over a box whose radius is not proved positive (the box may hold the origin,
    where r = |x| has a kink) the partial derivatives u/r and v/r are enclosed by [−1, 1]:
    r is 1-Lipschitz, so that ball holds its derivative wherever it exists and every
    element of its generalised (Clarke) gradient, which is what mean-value arguments over
    a box with a kink need. Elsewhere the derivative is the chain rule's.
    """
    if isinstance(u, Jet) or isinstance(v, Jet):
        u, v = _jet(u), _jet(v)
        s = _sqrt_nonnegative(square(u.v) + square(v.v))
        if not value(s) > 0:
            unit = arb(0, 1)  # [−1, 1]
            return Jet(s, unit * u.du + unit * v.du, unit * u.dv + unit * v.dv)
    return _sqrt_nonnegative(square(u) + square(v))


def float_upper(x: arb) -> float:
    """The least float ≥ every number of the ball x (+inf when x is not finite)."""
    if not x.is_finite():
        return math.inf
    with ctx.workprec(53):
        f = float(x.upper())
    while arb(f) < x.upper():  # float() rounds to nearest: step up until above
        f = math.nextafter(f, math.inf)
    return f


def float_lower(x: arb) -> float:
    """The greatest float ≤ every number of the ball x (−inf when x is not finite)."""
    if not x.is_finite():
        return -math.inf
    with ctx.workprec(53):
        f = float(x.lower())
    while arb(f) > x.lower():
        f = math.nextafter(f, -math.inf)
    return f


# --------------------------------------------------------------------------- first-order jets over arb


def _jet(x: Any) -> "Jet":
    if isinstance(x, Jet):
        return x
    return Jet(x if isinstance(x, arb) else arb(x), arb(0), arb(0))


class Jet:
    """x + x_u du + x_v dv with ``arb`` parts: a value and its partial derivatives in (u, v).

    Arithmetic and the methods ``sqrt``, ``exp``, ``log``, ``tanh`` (which NumPy's ufuncs
    call on an object) follow the chain rule in ball arithmetic, so evaluating a formula
    on the jets of a box's (u, v) encloses the formula's value and its gradient over the box.
    """

    __slots__ = ("v", "du", "dv")

    def __init__(self, v: arb, du: arb, dv: arb) -> None:
        self.v, self.du, self.dv = v, du, dv

    @classmethod
    def variables(cls, U: arb, V: arb) -> tuple["Jet", "Jet"]:
        """The jets of the coordinates u ∈ U, v ∈ V."""
        return cls(U, arb(1), arb(0)), cls(V, arb(0), arb(1))

    def __add__(self, o: Any) -> "Jet":
        o = _jet(o)
        return Jet(self.v + o.v, self.du + o.du, self.dv + o.dv)

    __radd__ = __add__

    def __sub__(self, o: Any) -> "Jet":
        o = _jet(o)
        return Jet(self.v - o.v, self.du - o.du, self.dv - o.dv)

    def __rsub__(self, o: Any) -> "Jet":
        return _jet(o) - self

    def __neg__(self) -> "Jet":
        return Jet(-self.v, -self.du, -self.dv)

    def __mul__(self, o: Any) -> "Jet":
        if not isinstance(o, Jet):
            return Jet(self.v * o, self.du * o, self.dv * o)
        return Jet(self.v * o.v, self.du * o.v + self.v * o.du, self.dv * o.v + self.v * o.dv)

    __rmul__ = __mul__

    def __truediv__(self, o: Any) -> "Jet":
        if not isinstance(o, Jet):
            return Jet(self.v / o, self.du / o, self.dv / o)
        q = self.v / o.v
        return Jet(q, (self.du - q * o.du) / o.v, (self.dv - q * o.dv) / o.v)

    def __rtruediv__(self, o: Any) -> "Jet":
        return _jet(o) / self

    def __pow__(self, b: Any) -> "Jet":
        if isinstance(b, Jet):
            raise TypeError("a jet's exponent must be a number")
        p = self.v ** b
        g = b * p / self.v  # b x^(b−1)
        return Jet(p, g * self.du, g * self.dv)

    def sqrt(self) -> "Jet":
        s = self.v.sqrt()
        return Jet(s, self.du / (2 * s), self.dv / (2 * s))

    def exp(self) -> "Jet":
        e = self.v.exp()
        return Jet(e, e * self.du, e * self.dv)

    def log(self) -> "Jet":
        return Jet(self.v.log(), self.du / self.v, self.dv / self.v)

    def tanh(self) -> "Jet":
        t = self.v.tanh()
        g = 1 - t * t
        return Jet(t, g * self.du, g * self.dv)


# --------------------------------------------------------------------------- the field


def lone_field(model: Model, kappa: float, u: Any, v: Any, r: Any = None) -> tuple[Any, Any]:
    """(u̇, v̇) of a lone evader at (u, v) in the frame turning with the pursuer, from :mod:`herdkit.model._formulas`.

    ``u``, ``v``: balls (``arb``) or :class:`Jet` numbers, at the current ``ctx`` precision.
    The pursuer is at (r_p, 0) with r_p = R e^{k1 (r − κ)}, r = hypot(u, v) (R for the
    circle law), and the frame turns at ω, as in :meth:`herdkit.model.Model.field` for one
    evader without a speed limit. ``r``: an enclosure of hypot(u, v) to use instead (a
    :class:`Jet` whose derivatives enclose u/r and v/r on a sector about the origin).
    """
    law, p = model.evader, model.pursuer
    a, b, c = law.coefficients
    if r is None:
        r = hypot(u, v)
    rp = F.pursuer_radius(r, p.R, p.k1, kappa)
    f = F.speed_over_distance(law.code, a, b, c, square(u - rp) + square(v))
    return F.uv_velocity(u, v, rp, f, p.omega)


def field_enclosure(model: Model, kappa: float, U: arb, V: arb) -> tuple[arb, arb]:
    """Balls that contain (u̇, v̇) at every point of the box U × V."""
    fu, fv = lone_field(model, kappa, U, V)
    return fu, fv


def jacobian_enclosure(model: Model, kappa: float, U: arb, V: arb
                       ) -> tuple[tuple[arb, arb], tuple[tuple[arb, arb], tuple[arb, arb]]]:
    """Enclosures over the box U × V of the field (f_u, f_v) and of its Jacobian ((∂f_u/∂u, ∂f_u/∂v), (∂f_v/∂u, ∂f_v/∂v)).

    An entry that is not finite means the field is not known to be differentiable on the box
    (it holds the pursuer, or the origin under the spiral law, where r = |x| has a kink).
    """
    ju, jv = Jet.variables(U, V)
    fu, fv = lone_field(model, kappa, ju, jv)
    return (fu.v, fv.v), ((fu.du, fu.dv), (fv.du, fv.dv))
