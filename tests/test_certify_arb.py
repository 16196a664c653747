"""herdkit.certify._arb: ball enclosures of the lone evader's turning-frame field and Jacobian.

Checked against the float model layer (Model.field) at points, against the paper's
eq. (6) typed out here, and for outward rounding: a box's enclosure contains the field
(and the Jacobian) at many random points of the box.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from flint import arb, ctx

from herdkit.certify import _arb
from herdkit.model import CustomLaw, Exponential, InversePower, Model, Pursuer, Saturated

MODELS = {
    "circle, k/d^2": (Model(InversePower(1.0, 2.0), Pursuer(R=2.0, omega=1.0, k1=0.0)), 0.0),
    "spiral, k/d^2": (Model(), 1.0),
    "spiral, k/d^2.7": (Model(InversePower(0.8, 2.7), Pursuer(R=2.0, omega=2.0, k1=0.7)), 0.9),
    "circle, exponential": (Model(Exponential(1.0, 0.7), Pursuer(R=2.0, omega=1.5, k1=0.0)), 0.0),
    "spiral, exponential": (Model(Exponential(1.3, 1.2), Pursuer(R=2.0, omega=2.0, k1=1.0)), 1.0),
    "circle, saturated": (Model(Saturated(1.0, 2.0, 0.8), Pursuer(R=2.0, omega=1.0, k1=0.0)), 0.0),
    "spiral, saturated": (Model(Saturated(1.0, 1.5, 0.6), Pursuer(R=1.5, omega=2.0, k1=0.5)), 1.2),
}


@pytest.fixture(autouse=True)
def precision():
    with ctx.workprec(_arb.PRECISION):
        yield


def float_field(model, kappa, points):
    return model.field(np.asarray(points, dtype=float).reshape(-1, 1, 2), kappa)[0][:, 0, :]


def random_points(rng, n, model):
    """Points in the disc of radius 0.9 R, kept 0.05 R from the pursuer's possible positions on the u-axis."""
    out = []
    R = model.R
    while len(out) < n:
        p = rng.uniform(-0.9 * R, 0.9 * R, 2)
        if np.hypot(*p) < 0.9 * R and abs(p[1]) > 0.05 * R:
            out.append(p)
    return np.array(out)


@pytest.mark.parametrize("name", MODELS)
def test_point_enclosures_hold_the_float_field(name):
    model, kappa = MODELS[name]
    rng = np.random.default_rng(1)
    pts = random_points(rng, 40, model)
    ref = float_field(model, kappa, pts)
    for p, f in zip(pts, ref):
        fu, fv = _arb.field_enclosure(model, kappa, arb(p[0]), arb(p[1]))
        for ball, x in ((fu, f[0]), (fv, f[1])):
            # the float formula rounds (a few ulps); the ball of the exact value is far narrower than that
            assert abs(float(ball.mid()) - x) <= float(ball.rad()) + 1e-13 * (1.0 + abs(x)), (name, p, ball, x)
            assert float(ball.rad()) < 1e-15 * (1.0 + abs(x))


@pytest.mark.parametrize("name", MODELS)
def test_jacobian_enclosure_matches_finite_differences(name):
    model, kappa = MODELS[name]
    rng = np.random.default_rng(2)
    h = 1e-6
    for p in random_points(rng, 10, model):
        _, J = _arb.jacobian_enclosure(model, kappa, arb(p[0]), arb(p[1]))
        for j, e in enumerate(np.eye(2)):
            fd = (float_field(model, kappa, p + h * e) - float_field(model, kappa, p - h * e))[0] / (2 * h)
            for i in range(2):
                assert abs(float(J[i][j].mid()) - fd[i]) < 1e-6 * (1.0 + abs(fd[i])), (name, p, i, j)


def test_circle_law_field_is_the_papers_eq_6():
    """u' = k (u - R)/d^3 + omega v, v' = k v/d^3 - omega u, typed out."""
    k, omega, R = 1.0, 1.0, 2.0
    model = MODELS["circle, k/d^2"][0]
    for u, v in ((0.3, 0.4), (-1.1, 0.2), (1.5, -0.9)):
        d3 = ((u - R) ** 2 + v * v) ** 1.5
        want = (k * (u - R) / d3 + omega * v, k * v / d3 - omega * u)
        got = _arb.field_enclosure(model, 0.0, arb(u), arb(v))
        for ball, x in zip(got, want):
            assert abs(float(ball.mid()) - x) < 1e-14


def test_spiral_leader_field_typed_out():
    """r_p = R exp(k1 (r - kappa)) with r = |x|, then eq. (6) with r_p for R."""
    k, omega, R, k1, kappa = 1.0, 2.0, 2.0, 1.0, 1.0
    model = MODELS["spiral, k/d^2"][0]
    for u, v in ((0.3, 0.4), (-0.6, 0.9), (0.2, -0.3)):
        rp = R * math.exp(k1 * (math.hypot(u, v) - kappa))
        d3 = ((u - rp) ** 2 + v * v) ** 1.5
        want = (k * (u - rp) / d3 + omega * v, k * v / d3 - omega * u)
        got = _arb.field_enclosure(model, kappa, arb(u), arb(v))
        for ball, x in zip(got, want):
            assert abs(float(ball.mid()) - x) < 1e-13


@pytest.mark.parametrize("name", MODELS)
def test_box_enclosures_contain_the_field_at_random_points(name):
    """Outward rounding: the enclosure over a box holds the field (floats, and exact point balls) at 150 points in it."""
    model, kappa = MODELS[name]
    rng = np.random.default_rng(3)
    for centre in random_points(rng, 6, model):
        half = rng.uniform(0.005, 0.04, 2) * model.R
        lo, hi = centre - half, centre + half
        U, V = _arb.interval(lo[0], hi[0]), _arb.interval(lo[1], hi[1])
        (fu, fv), J = _arb.jacobian_enclosure(model, kappa, U, V)
        enc = (fu, fv)
        assert all(b.is_finite() for b in enc)
        pts = rng.uniform(lo, hi, (150, 2))
        ref = float_field(model, kappa, pts)
        for p, f in zip(pts, ref):
            (pu, pv), PJ = _arb.jacobian_enclosure(model, kappa, arb(p[0]), arb(p[1]))
            for ball, point_ball, x in ((fu, pu, f[0]), (fv, pv, f[1])):
                assert ball.contains(point_ball), (name, p)
                assert float(ball.lower()) - 1e-12 <= x <= float(ball.upper()) + 1e-12
            for i in range(2):
                for j in range(2):
                    assert J[i][j].contains(PJ[i][j]), (name, p, i, j)


def test_a_box_holding_the_pursuer_has_no_finite_enclosure():
    model, kappa = MODELS["circle, k/d^2"]
    fu, fv = _arb.field_enclosure(model, kappa, _arb.interval(1.9, 2.1), _arb.interval(-0.1, 0.1))
    assert not (fu.is_finite() and fv.is_finite())
    fu, fv = _arb.field_enclosure(model, kappa, _arb.interval(1.9, 2.1), _arb.interval(-1e-300, 0.0))
    assert not (fu < 0 or fu > 0)


def test_spiral_jacobian_at_the_origin_encloses_every_nearby_derivative():
    """r = |x| has a kink at the origin: on a box about it the Jacobian's enclosure holds, with u/r and v/r in
    [-1, 1], the derivative at every point of the box where it exists (the generalised gradient that mean-value
    arguments need). Reference: central differences of the float field (Model.field) at points off the origin."""
    model, kappa = MODELS["spiral, k/d^2"]
    U, V = _arb.interval(-0.01, 0.01), _arb.interval(-0.01, 0.01)
    (fu, fv), J = _arb.jacobian_enclosure(model, kappa, U, V)
    assert fu.is_finite() and fv.is_finite()
    assert all(J[i][j].is_finite() for i in range(2) for j in range(2))
    ref = float_field(model, kappa, [[0.0, 0.0], [0.01, -0.01], [-0.007, 0.003]])
    for f in ref:
        assert float(fu.lower()) - 1e-12 <= f[0] <= float(fu.upper()) + 1e-12
    h = 1e-7
    for ang in np.linspace(0.0, 2 * np.pi, 17)[:-1]:
        p = 0.005 * np.array([np.cos(ang), np.sin(ang)])
        cols = [(float_field(model, kappa, [p + h * e])[0] - float_field(model, kappa, [p - h * e])[0]) / (2 * h)
                for e in np.eye(2)]
        for i in range(2):
            for j in range(2):
                assert float(J[i][j].lower()) - 1e-6 <= cols[j][i] <= float(J[i][j].upper()) + 1e-6
    # the kink is real: the derivative of f_u in u jumps across the origin (so no single Jacobian is claimed there)
    left = (float_field(model, kappa, [[-1e-6 + h, 0]])[0] - float_field(model, kappa, [[-1e-6 - h, 0]])[0]) / (2 * h)
    right = (float_field(model, kappa, [[1e-6 + h, 0]])[0] - float_field(model, kappa, [[1e-6 - h, 0]])[0]) / (2 * h)
    assert abs(left[0] - right[0]) > 0.1


def test_square_is_tight_across_zero():
    s = _arb.square(_arb.interval(-0.5, 0.25))
    assert float(s.lower()) == 0.0 and 0.25 <= float(s.upper()) < 0.25 * (1 + 1e-8)
    assert _arb.square(arb(-3)) == 9


def test_float_bounds_are_directed():
    x = arb(1) / 3
    assert arb(_arb.float_upper(x)) >= x and arb(_arb.float_lower(x)) <= x
    assert _arb.float_upper(x) == math.nextafter(_arb.float_lower(x), math.inf)
    assert _arb.float_upper(arb("nan")) == math.inf


def test_laws_without_an_interval_version_are_refused():
    def hill(d, k):
        return k / (1.0 + d * d)

    with pytest.raises(ValueError, match="no interval version"):
        _arb.check_model(Model(CustomLaw(hill, (1.0,))))
    with pytest.raises(ValueError, match="speed limit"):
        _arb.check_model(Model(pursuer=Pursuer(speed_limit=3.0)))
