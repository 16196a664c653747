"""Stability: the paper's Jacobians against numeric Jacobians of the model, Theorems 6, 15, 23, and simulations."""

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.integrate import solve_ivp
from scipy.optimize import brentq

import herdkit as hk
from herdkit.equilibria import CIRCLE_EXISTENCE_BOUND
from herdkit.stability import (
    circle_law_eigenvalues,
    classify,
    coupling_block,
    flock_jacobian,
    follower_jacobian,
    jacobian_invariants,
    leader_jacobian,
    numeric_flock_jacobian,
    numeric_jacobian,
)

admissible = st.tuples(
    st.floats(0.1, 10.0),  # k
    st.floats(0.1, 30.0),  # omega
    st.floats(0.3, 5.0),  # R
    st.floats(0.2, 5.0),  # k1
    st.floats(0.02, 0.98),  # kappa / its bound
).filter(lambda t: 2 * t[3] ** 2 * t[2] ** 2 > 1.05)


def _admissible_point(t):
    k, omega, R, k1, frac = t
    return hk.HerdingParams(k, omega, R, k1), frac * math.log(2 * k1**2 * R**2) / (2 * k1)


def _rel_err(a, b):
    return float(np.max(np.abs(a - b)) / np.max(np.abs(b)))


# ----------------------------------------------------------------- numeric Jacobian itself


def test_numeric_jacobian_of_a_known_map():
    f = lambda x: np.array([np.sin(x[0]) * x[1], np.exp(x[1]) + x[0] ** 3])  # noqa: E731
    x = np.array([0.3, -0.7])
    exact = np.array([[np.cos(0.3) * -0.7, np.sin(0.3)], [3 * 0.09, np.exp(-0.7)]])
    assert _rel_err(numeric_jacobian(f, x), exact) < 1e-11


def test_flock_jacobian_with_a_follower_at_the_missed_saddle():
    """Theorem 13's missed equilibrium: analytic blocks there equal the model's numeric Jacobian."""
    p = hk.HerdingParams(1.0, 2.0, 2.0, 1.0)
    leader = hk.equilibria(p, kappa=1.0)[0]
    common, saddle = hk.follower_equilibria(p, 1.0)
    J_an = flock_jacobian(p, leader, followers=[common, saddle])
    J_num = numeric_flock_jacobian(p, 1.0, [leader.rpsi, common.rpsi, saddle.rpsi])
    assert _rel_err(J_num, J_an) < 1e-8
    assert classify(np.linalg.eigvals(J_an))[0] == "saddle"
    with pytest.raises(ValueError, match="share the leader's pursuer radius"):
        flock_jacobian(p, leader, followers=[hk.equilibria(hk.HerdingParams(1.0, 2.0, 2.0, 0.0))[0]])


def test_complex_step_cannot_pass_through_the_model():
    """Why central differences: rhs_uv casts to float (and uses np.hypot), dropping imaginary parts."""
    p = hk.HerdingParams(1.0, 2.0, 2.0, 1.0)
    z = np.array([[0.3 + 1e-20j, 0.4]])
    with pytest.warns(np.exceptions.ComplexWarning if hasattr(np, "exceptions") else np.ComplexWarning):
        out = hk.dynamics.rhs_uv(z, p, 1.0)
    assert not np.iscomplexobj(out)


# ----------------------------------------------------------------- analytic = numeric


def test_paper_point_jacobians():
    p = hk.HerdingParams(1.0, 2.0, 2.0, 1.0)
    eq = hk.equilibria(p, kappa=1.0)[0]
    J = numeric_flock_jacobian(p, 1.0, [eq.rpsi, eq.rpsi, eq.rpsi])
    assert _rel_err(J, flock_jacobian(p, eq, 3)) < 1e-9
    # block structure of Appendix B: the leader does not feel the followers
    assert np.max(np.abs(J[:2, 2:])) < 1e-9 and np.max(np.abs(J[2:4, 4:])) < 1e-9
    # the numbers
    np.testing.assert_allclose(leader_jacobian(p, eq), [[0.46657006, 0.89158599], [-8.48638725, -1.68373929]], rtol=1e-7)
    np.testing.assert_allclose(follower_jacobian(p, eq), [[0.84186964, 0.89158599], [-4.48638725, -1.68373929]], rtol=1e-7)
    np.testing.assert_allclose(coupling_block(p, eq), [[-0.37529959, 0.0], [-4.0, 0.0]], rtol=1e-7)
    # at equilibrium r R*^2 sin^2 = k/omega, so B(2,1) = -2 k1 omega exactly
    assert coupling_block(p, eq)[1, 0] == pytest.approx(-2 * p.k1 * p.omega, rel=1e-12)


@settings(max_examples=60, deadline=None)
@given(admissible)
def test_analytic_jacobians_equal_numeric_ones_at_random_admissible_points(t):
    p, kappa = _admissible_point(t)
    eq = hk.equilibria(p, kappa=kappa)[0]
    J_num = numeric_flock_jacobian(p, kappa, [eq.rpsi, eq.rpsi])
    J_an = flock_jacobian(p, eq, 2)
    assert _rel_err(J_num, J_an) < 1e-7
    # each block separately, relative to its own size (the paper's J1, J2 as printed)
    assert _rel_err(J_num[:2, :2], leader_jacobian(p, eq)) < 1e-7
    assert _rel_err(J_num[2:, 2:], follower_jacobian(p, eq)) < 1e-7
    assert _rel_err(J_num[2:, :2], coupling_block(p, eq)) < 1e-7
    assert _rel_err(leader_jacobian(p, eq), follower_jacobian(p, eq) + coupling_block(p, eq)) < 1e-12
    # the same spectrum in the Cartesian rotating frame (similar matrices at an equilibrium)
    J_uv = numeric_flock_jacobian(p, kappa, [eq.uv, eq.uv], frame="uv")
    lam_uv = np.sort_complex(np.linalg.eigvals(J_uv))
    lam_an = np.sort_complex(np.linalg.eigvals(J_an))
    assert np.max(np.abs(lam_uv - lam_an)) < 1e-7 * np.max(np.abs(lam_an))
    # trace and determinant in closed form
    inv = jacobian_invariants(p, eq)
    J1, J2 = J_an[:2, :2], J_an[2:, 2:]
    assert inv["leader_trace"] == pytest.approx(np.trace(J1), rel=1e-10)
    assert inv["leader_det"] == pytest.approx(np.linalg.det(J1), rel=1e-8)
    assert inv["follower_trace"] == pytest.approx(np.trace(J2), rel=1e-10)
    assert inv["follower_det"] == pytest.approx(np.linalg.det(J2), rel=1e-8, abs=1e-12 * np.abs(J2).max() ** 2)


@settings(max_examples=40, deadline=None)
@given(
    k=st.floats(0.05, 10.0),
    R=st.floats(0.3, 5.0),
    fraction=st.floats(0.02, 0.98),
)
def test_circle_law_jacobian_and_eigenvalue_formula(k, R, fraction):
    omega = k / (fraction * CIRCLE_EXISTENCE_BOUND * R**3)
    p = hk.HerdingParams(k, omega, R, 0.0)
    stable_eq, saddle_eq = hk.equilibria(p)
    for eq in (stable_eq, saddle_eq):
        J_num = numeric_flock_jacobian(p, None, [eq.rpsi])
        assert _rel_err(J_num, follower_jacobian(p, eq)) < 1e-7
        assert _rel_err(J_num, leader_jacobian(p, eq)) < 1e-7  # J1 = J2 for k1 = 0
        lam_formula = np.sort_complex(circle_law_eigenvalues(p, eq.r))
        lam_num = np.sort_complex(np.linalg.eigvals(J_num))
        assert np.max(np.abs(lam_formula - lam_num)) < 1e-7 * np.max(np.abs(lam_num))
    # Theorem 23
    assert hk.stability(p, stable_eq).kind == "stable"
    assert hk.stability(p, saddle_eq).kind == "saddle"
    s = hk.stability(p, stable_eq)
    assert np.allclose(s.eigenvalues, s.follower_eigenvalues)


def test_paper_circle_law_jacobian_entry_2_1_is_wrong():
    """Section 5.2 prints J(2,1) = -k R^2 cos^2(psi)/(R sin psi)^2; the model gives -k/(r R sin psi)^2."""
    p = hk.HerdingParams(1.0, 2.0, 2.0, 0.0)
    for eq in hk.equilibria(p):
        J_num = numeric_flock_jacobian(p, None, [eq.rpsi])
        c, s = math.cos(eq.psi), math.sin(eq.psi)
        printed = -p.k * p.R**2 * c**2 / (p.R * s) ** 2
        correct = -p.k / (eq.r * p.R * s) ** 2
        assert J_num[1, 0] == pytest.approx(correct, rel=1e-8)
        assert abs(printed - J_num[1, 0]) > 0.1 * abs(J_num[1, 0])


def test_paper_trace_formulas_in_the_appendices():
    """App. A's (a+d)/2 line is a+d; App. B's a+d = k(cos psi - 2)/(... cos psi) is wrong (it is -k/(R* s)^3)."""
    p = hk.HerdingParams(1.0, 2.0, 2.0, 1.0)
    eq = hk.equilibria(p, kappa=1.0)[0]
    Rs, s, c, r = eq.pursuer_radius, math.sin(eq.psi), math.cos(eq.psi), eq.r
    J1, J2 = leader_jacobian(p, eq), follower_jacobian(p, eq)
    app_a = (-p.k * c - p.k * p.R * p.k1 * c**2 * math.exp(p.k1 * (r - 1.0))) / (Rs**3 * s**3 * c)
    assert app_a == pytest.approx(np.trace(J1), rel=1e-12)  # equals a+d, not (a+d)/2
    app_b = (p.k * c - 2 * p.k) / (Rs**3 * s**3 * c)
    assert app_b < 0 and abs(app_b - np.trace(J2)) > 0.5 * abs(np.trace(J2))
    assert np.trace(J2) == pytest.approx(-p.k / (Rs * s) ** 3, rel=1e-12)
    # App. B's determinant has k where k^2 belongs: k^2 (1 - 3 c^2)/(R*^6 s^6 c^2)
    det_printed = p.k * (s**2 - 2 * c**2) / (Rs**6 * s**6 * c**2)
    assert np.linalg.det(J2) == pytest.approx(p.k**2 * (1 - 3 * c**2) / (Rs**6 * s**6 * c**2), rel=1e-10)
    p3 = hk.HerdingParams(3.0, 2.0, 2.0, 1.0)
    eq3 = hk.equilibria(p3, kappa=1.0)[0]
    Rs3, s3, c3 = eq3.pursuer_radius, math.sin(eq3.psi), math.cos(eq3.psi)
    det_printed3 = p3.k * (s3**2 - 2 * c3**2) / (Rs3**6 * s3**6 * c3**2)
    assert np.linalg.det(follower_jacobian(p3, eq3)) == pytest.approx(3.0 * det_printed3, rel=1e-10)
    assert det_printed > 0  # (the sign, all the proof uses, is right)


# ----------------------------------------------------------------- Theorems 6 and 15


@settings(max_examples=80, deadline=None)
@given(admissible)
def test_theorems_6_and_15_stable_for_leader_and_followers(t):
    p, kappa = _admissible_point(t)
    eq = hk.equilibria(p, kappa=kappa)[0]
    s = hk.stability(p, eq)
    assert s.kind == "stable" and s.rate > 0
    assert s.follower_kind == "stable" and s.follower_rate > 0
    assert s.flock_kind == "stable"
    assert s.flock_rate == pytest.approx(min(s.rate, s.follower_rate))
    # App. B's key bound: cos^2 psi* < 2/e^2 < 1/3
    assert math.cos(eq.psi) ** 2 < 2 / math.e**2


def test_classify():
    assert classify([-1 + 2j, -1 - 2j]) == ("stable", "focus")
    assert classify([-1, -3]) == ("stable", "node")
    assert classify([1, -3]) == ("saddle", "saddle")
    assert classify([1 + 1j, 1 - 1j]) == ("unstable", "focus")
    assert classify([2j, -2j]) == ("center", "center")
    assert classify([0.0, -1.0]) == ("degenerate", "degenerate")


def test_stability_rejects_non_equilibrium():
    with pytest.raises(TypeError, match="`eq`"):
        hk.stability(hk.HerdingParams(1.0, 2.0, 2.0, 0.0), (0.1, 1.0))


# ----------------------------------------------------------------- against simulation


def _fit_decay_rate(t, dist):
    """Slope of log(distance) on the envelope (peaks) of the oscillating decay."""
    logd = np.log(dist)
    peaks = np.flatnonzero((logd[1:-1] > logd[:-2]) & (logd[1:-1] >= logd[2:])) + 1
    if peaks.size < 3:
        peaks = np.arange(logd.size)
    slope, _ = np.polyfit(t[peaks], logd[peaks], 1)
    return -slope


def test_simulation_converges_to_the_spiral_equilibrium_at_the_predicted_rate():
    p = hk.HerdingParams(1.0, 2.0, 2.0, 1.0)
    kappa = math.hypot(0.7071, 0.7071)
    eq = hk.equilibria(p, kappa=kappa)[0]
    s = hk.stability(p, eq)
    traj = hk.simulate(p, [[0.7071, 0.7071], [-0.3535, 0.3535]], 60.0, t_eval=np.linspace(0, 60, 6001))
    assert traj.final_radii == pytest.approx([eq.r, eq.r], abs=1e-8)
    assert traj.final_psi == pytest.approx([eq.psi, eq.psi], abs=1e-8)
    assert traj.final_pursuer_radius == pytest.approx(eq.pursuer_radius, abs=1e-8)
    # leader: distance to the equilibrium decays like exp(-rate t) (rate = -Re lambda of J1)
    uv = traj.positions("uv")
    t = traj.t
    lead = np.hypot(uv[:, 0, 0] - eq.u, uv[:, 0, 1] - eq.v)
    window = (t > 8) & (t < 28)
    assert _fit_decay_rate(t[window], lead[window]) == pytest.approx(s.rate, rel=0.05)
    # follower: the slower of the two rates (J2's here) governs
    foll = np.hypot(uv[:, 1, 0] - eq.u, uv[:, 1, 1] - eq.v)
    assert _fit_decay_rate(t[window], foll[window]) == pytest.approx(s.flock_rate, rel=0.05)


def test_simulation_near_the_circle_law_equilibria():
    p = hk.HerdingParams(1.0, 2.0, 2.0, 0.0)
    stable_eq, saddle_eq = hk.equilibria(p)
    s = hk.stability(p, stable_eq)
    # start near r_s2 in the rotating frame (t = 0: uv = xy)
    start = stable_eq.uv + [0.02, -0.01]
    traj = hk.simulate(p, [start], 150.0, t_eval=np.linspace(0, 150, 6001))
    assert traj.final_radii[0] == pytest.approx(stable_eq.r, abs=1e-5)
    uv = traj.positions("uv")[:, 0]
    dist = np.hypot(uv[:, 0] - stable_eq.u, uv[:, 1] - stable_eq.v)
    window = (traj.t > 10) & (traj.t < 120)
    assert _fit_decay_rate(traj.t[window], dist[window]) == pytest.approx(s.rate, rel=0.05)
    # near the saddle r_s1 the evader leaves it
    away = hk.simulate(p, [saddle_eq.uv * 0.999], 20.0)
    assert abs(away.final_radii[0] - saddle_eq.r) > 0.05


def _lone_evader_rhs(k, omega, R, k1, kappa):
    """Eq. (6) for one evader in the rotating frame, typed out here (not herdkit.dynamics):
    the pursuer sits at (R e^{k1 (r - kappa)}, 0) with r the evader's own radius."""

    def rhs(t, y):
        u, v = y
        rp = R * math.exp(k1 * (math.hypot(u, v) - kappa))
        h = ((u - rp) ** 2 + v * v) ** 1.5
        return [k * (u - rp) / h + omega * v, k * v / h - omega * u]

    return rhs


def test_outer_root_attracts_a_lone_evader_when_kappa_is_held_fixed():
    """k1 = 0.1 (2 k1^2 R^2 = 0.08 < 1, outside Lemma 2's conditions), kappa = 1: three roots, and the
    outer one (r = 27.04) is stable for J1 -- as an equilibrium of the lone evader's closed loop with
    kappa a FIXED parameter of the law (held at 1), the evader starting elsewhere.

    In the paper kappa = r0(0), and a lone evader is its own leader: one that starts near r = 27 has
    kappa ~ 27 and another equilibrium set (a single root, near r = 61.3), while one that starts on
    r = kappa = 1 goes to the INNER root. Both readings are checked, each against solve_ivp (DOP853,
    rtol 1e-10) on the right-hand side typed out in _lone_evader_rhs, and the roots against brentq on
    eq. (9) typed out here.
    """
    k, omega, R, k1, kappa = 1.0, 2.0, 2.0, 0.1, 1.0
    p = hk.HerdingParams(k, omega, R, k1)
    eqs = hk.equilibria(p, kappa=kappa)
    assert [hk.stability(p, e).kind for e in eqs] == ["stable", "saddle", "stable"]
    inner, middle, outer = eqs

    # reference roots: brentq on g(r) = ln(r^3 + k/omega) - ln r - ln R^2 + 2 k1 (kappa - r) (eq. (9) / r,
    # in logs) on brackets whose end signs are asserted
    def g(r, kap=kappa):
        return math.log(r**3 + k / omega) - math.log(r) - 2 * math.log(R) - 2 * k1 * (r - kap)

    brackets = [(0.01, 1.0), (1.0, 10.0), (10.0, 100.0)]
    assert [(np.sign(g(a)), np.sign(g(b))) for a, b in brackets] == [(1, -1), (-1, 1), (1, -1)]
    ref = [brentq(g, a, b, xtol=1e-14, rtol=1e-15) for a, b in brackets]
    np.testing.assert_allclose([e.r for e in eqs], ref, rtol=1e-12)

    def uv_star(r, kap):
        rp = R * math.exp(k1 * (r - kap))  # R* (Lemma pursuer_radius), psi* = arccos(r/R*)
        psi = math.acos(r / rp)
        return np.array([r * math.cos(psi), r * math.sin(psi)])

    star_out = uv_star(ref[2], kappa)
    np.testing.assert_allclose(outer.uv, star_out, atol=1e-9)

    # kappa held at 1: starts 0.02 from the outer root in 8 directions (the evader is only 0.136 from
    # the pursuer there) all converge to it; J1's eigenvalues there are about -678 and -795, so t = 1
    # is hundreds of e-foldings
    rhs = _lone_evader_rhs(k, omega, R, k1, kappa)
    for ang in np.linspace(0.0, 2 * np.pi, 8, endpoint=False):
        start = star_out + 0.02 * np.array([math.cos(ang), math.sin(ang)])
        sol = solve_ivp(rhs, (0.0, 1.0), start, method="DOP853", rtol=1e-10, atol=1e-12)
        assert sol.status == 0
        assert np.hypot(*(sol.y[:, -1] - star_out)) < 1e-9, ang
    # ...and a start next to the middle root (the saddle) leaves it
    sol = solve_ivp(rhs, (0.0, 20.0), 1.001 * middle.uv, method="DOP853", rtol=1e-10, atol=1e-12)
    assert np.hypot(*(sol.y[:, -1] - middle.uv)) > 0.1

    # kappa = r0(0), the paper's reading: a lone evader starting on r = kappa = 1 goes to the inner root
    star_in = uv_star(ref[0], kappa)
    for psi0 in (0.0, 2.0, 4.0):
        sol = solve_ivp(rhs, (0.0, 250.0), [math.cos(psi0), math.sin(psi0)], method="DOP853", rtol=1e-10,
                        atol=1e-12)
        assert np.hypot(*(sol.y[:, -1] - star_in)) < 1e-7, psi0  # J1's rate there is 0.083: e^-20 by t = 250
    np.testing.assert_allclose(inner.uv, star_in, atol=1e-9)
    # and near r = 27 with kappa = r0(0) the outer root is not an equilibrium at all: one root near 61.3
    kap27 = float(np.hypot(*star_out))
    assert g(50.0, kap27) > 0 > g(70.0, kap27)
    assert [e.r for e in hk.equilibria(p, kappa=kap27)] == pytest.approx([brentq(g, 50.0, 70.0, args=(kap27,))],
                                                                         rel=1e-10)
