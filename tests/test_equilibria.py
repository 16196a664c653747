"""Equilibria: the paper's numbers, closed forms against numeric roots, Lemma 2, Theorem 13, conditions."""

import math

import numpy as np
import pytest
from hypothesis import example, given, settings
from hypothesis import strategies as st

import herdkit as hk
from herdkit.equilibria import (
    CIRCLE_EXISTENCE_BOUND,
    circle_roots_cardano,
    circle_roots_numeric,
    circle_roots_trigonometric,
    cubic_residual,
    spiral_roots,
)

PAPER_KAPPA = math.hypot(0.7071, 0.7071)  # r0(0) of the paper's evader (0.7071, 0.7071)


def rounds_to(value, printed: str) -> bool:
    decimals = len(printed.split(".")[1])
    return f"{value:.{decimals}f}" == printed


# ----------------------------------------------------------------- the paper's numbers


@pytest.mark.parametrize("kappa", [1.0, PAPER_KAPPA])
@pytest.mark.parametrize("omega, r_star, pursuer_radius", [(2.0, "0.4458", "1.149"), (5.0, "0.2434", "0.9385")])
def test_paper_figs_5_6_spiral_equilibrium(kappa, omega, r_star, pursuer_radius):
    eqs = hk.equilibria(hk.HerdingParams(k=1.0, omega=omega, R=2.0, k1=1.0), kappa=kappa)
    assert len(eqs) == 1
    assert rounds_to(eqs[0].r, r_star)
    assert rounds_to(eqs[0].pursuer_radius, pursuer_radius)


def test_spiral_equilibrium_matches_the_measured_simulation():
    # simulate(...) of the paper's evader settles at r0* = 0.445787, R* = 1.149060, psi* = 1.172381
    eq = hk.equilibria(hk.HerdingParams(1.0, 2.0, 2.0, 1.0), kappa=PAPER_KAPPA)[0]
    assert eq.r == pytest.approx(0.445787, abs=5e-7)
    assert eq.pursuer_radius == pytest.approx(1.149060, abs=5e-7)
    assert eq.psi == pytest.approx(1.172381, abs=5e-7)
    eq5 = hk.equilibria(hk.HerdingParams(1.0, 5.0, 2.0, 1.0), kappa=PAPER_KAPPA)[0]
    assert eq5.r == pytest.approx(0.243422, abs=5e-7)
    assert eq5.pursuer_radius == pytest.approx(0.938548, abs=5e-7)


def test_paper_fig_10_angle_is_an_erratum():
    """The paper prints psi* = 1.1728 for Fig 10; the equilibrium is 1.1724 for kappa = 1 or 0.99999."""
    p = hk.HerdingParams(1.0, 2.0, 2.0, 1.0)
    for kappa in (1.0, PAPER_KAPPA):
        psi = hk.equilibria(p, kappa=kappa)[0].psi
        assert rounds_to(psi, "1.1724")
        assert not rounds_to(psi, "1.1728")


def test_paper_fig_11_circle_equilibrium_is_for_omega_1():
    """Fig 11 says omega = 2 but (r_s2, psi_s2) = (0.2541, 1.4434) is the omega = 1 equilibrium."""
    at_2 = hk.equilibria(hk.HerdingParams(k=1.0, omega=2.0, R=2.0, k1=0.0))
    assert [e.label for e in at_2] == ["r_s2", "r_s1"]
    assert rounds_to(at_2[0].r, "0.1255") and rounds_to(at_2[0].psi, "1.5080")
    at_1 = hk.equilibria(hk.HerdingParams(k=1.0, omega=1.0, R=2.0, k1=0.0))
    assert rounds_to(at_1[0].r, "0.2541") and rounds_to(at_1[0].psi, "1.4434")


# ----------------------------------------------------------------- circle law: closed forms


def test_circle_law_forms_agree_at_paper_point():
    p = hk.HerdingParams(1.0, 2.0, 2.0, 0.0)
    cardano = circle_roots_cardano(p)
    assert np.max(np.abs(cardano.imag)) < 1e-12
    trig = circle_roots_trigonometric(p)
    np.testing.assert_allclose(cardano.real, trig, rtol=1e-12, atol=0)
    np.testing.assert_allclose(sorted(trig[:2]), circle_roots_numeric(p), rtol=1e-12, atol=0)
    # and a root finder that knows nothing of cubics: numpy's companion matrix
    companion = np.sort(np.roots([1.0, 0.0, -4.0, 0.5]).real)
    np.testing.assert_allclose(np.sort(trig), companion, rtol=1e-12)


@settings(max_examples=60, deadline=None)
@given(
    k=st.floats(0.05, 20.0),
    R=st.floats(0.2, 10.0),
    fraction=st.floats(0.01, 0.999),
)
def test_circle_closed_forms_equal_numeric_roots(k, R, fraction):
    # omega such that k/(omega R^3) = fraction * 2/(3 sqrt 3): always inside the existence region
    omega = k / (fraction * CIRCLE_EXISTENCE_BOUND * R**3)
    p = hk.HerdingParams(k, omega, R, 0.0)
    numeric = circle_roots_numeric(p)
    trig = circle_roots_trigonometric(p)
    cardano = circle_roots_cardano(p)
    assert numeric.size == 2
    np.testing.assert_allclose([trig[1], trig[0]], numeric, rtol=1e-12, atol=1e-14 * R)
    np.testing.assert_allclose([cardano[1].real, cardano[0].real], numeric, rtol=1e-10, atol=1e-12 * R)
    # Lemma 19: R > r_s1 > R/sqrt(3) > r_s2 > 0 > r_s3
    r_s1, r_s2, r_s3 = trig
    assert R > r_s1 > R / math.sqrt(3.0) > r_s2 > 0.0 > r_s3
    # the general (log-form) root finder agrees as well
    general = [r for r, _ in spiral_roots(p)]
    np.testing.assert_allclose(general, numeric, rtol=1e-12)
    eqs = hk.equilibria(p)
    assert [e.label for e in eqs] == ["r_s2", "r_s1"]
    for e in eqs:
        assert 0.0 < e.psi < math.pi / 2
        assert e.r == pytest.approx(R * math.cos(e.psi), rel=1e-12)


def test_circle_law_without_equilibria_says_why():
    p = hk.HerdingParams(1.0, 0.1, 2.0, 0.0)  # k/(omega R^3) = 1.25
    assert hk.equilibria(p) == []
    rep = hk.equilibrium_report(p)
    assert rep.equilibria == ()
    assert "2/(3 sqrt 3)" in rep.reason and "1.25" in rep.reason
    assert rep.conditions["circle_existence"].holds is False
    assert circle_roots_numeric(p).size == 0
    with pytest.raises(ValueError, match="omega"):
        circle_roots_trigonometric(p)


def test_circle_law_at_the_existence_boundary_has_one_double_root():
    R, k = 2.0, 1.0
    omega = k / (CIRCLE_EXISTENCE_BOUND * R**3)
    eqs = hk.equilibria(hk.HerdingParams(k, omega, R, 0.0))
    assert len(eqs) == 1 and eqs[0].multiplicity == 2
    assert eqs[0].r == pytest.approx(R / math.sqrt(3.0), rel=1e-12)
    assert hk.stability(hk.HerdingParams(k, omega, R, 0.0), eqs[0]).kind == "degenerate"


def test_circle_law_ignores_kappa():
    p = hk.HerdingParams(1.0, 2.0, 2.0, 0.0)
    assert [e.r for e in hk.equilibria(p)] == [e.r for e in hk.equilibria(p, kappa=7.0)]


# ----------------------------------------------------------------- spiral law: roots


admissible = st.tuples(
    st.floats(0.1, 10.0),  # k
    st.floats(0.1, 30.0),  # omega
    st.floats(0.3, 5.0),  # R
    st.floats(0.2, 5.0),  # k1
    st.floats(0.02, 0.98),  # kappa as a fraction of its bound
).filter(lambda t: 2 * t[3] ** 2 * t[2] ** 2 > 1.05)


def _admissible_point(t):
    k, omega, R, k1, frac = t
    bound = math.log(2 * k1**2 * R**2) / (2 * k1)
    return hk.HerdingParams(k, omega, R, k1), frac * bound


@settings(max_examples=80, deadline=None)
@given(admissible)
def test_lemma_1_exactly_one_root_under_its_conditions(t):
    p, kappa = _admissible_point(t)
    conds = hk.conditions(p, kappa)
    assert conds["spiral_gain"].holds and conds["kappa_bound"].holds
    eqs = hk.equilibria(p, kappa=kappa)
    assert len(eqs) == 1
    e = eqs[0]
    assert abs(cubic_residual(e.r, p, kappa)) <= 1e-12 * (e.r**3 + p.k / p.omega)
    assert e.pursuer_radius == pytest.approx(p.R * math.exp(p.k1 * (e.r - kappa)), rel=1e-14)
    assert 0.0 < e.psi < math.pi / 2
    assert e.r < e.pursuer_radius  # eq. r0<R_star
    assert (e.u, e.v) == pytest.approx((e.r * math.cos(e.psi), e.r * math.sin(e.psi)), rel=1e-14)
    # equilibrium of the model's own right-hand side, in both frames
    assert np.max(np.abs(hk.dynamics.rhs_uv(e.uv[None, :], p, kappa))) < 1e-9 * p.omega * e.r
    rpsi = hk.dynamics.rhs_rpsi(e.rpsi[None, :], p, kappa)
    assert abs(rpsi[0, 0]) < 1e-9 * p.omega * e.r and abs(rpsi[0, 1]) < 1e-9 * p.omega


def test_three_roots_outside_the_conditions():
    """Lemma 2 allows three roots when its conditions fail; here is one such case (errata)."""
    p = hk.HerdingParams(k=1.0, omega=2.0, R=2.0, k1=0.1)
    conds = hk.conditions(p, 1.0)
    assert not conds["spiral_gain"].holds and not conds["kappa_bound"].holds
    eqs = hk.equilibria(p, kappa=1.0)
    assert len(eqs) == 3
    np.testing.assert_allclose([e.r for e in eqs], [0.1491714433, 2.2053957331, 27.0428992731], rtol=1e-9)
    kinds = [hk.stability(p, e).kind for e in eqs]
    assert kinds == ["stable", "saddle", "stable"]
    for e in eqs:
        assert abs(cubic_residual(e.r, p, 1.0)) < 1e-9 * e.r**3


def test_three_roots_with_the_gain_condition_but_kappa_too_large():
    p = hk.HerdingParams(k=1.0, omega=100.0, R=2.0, k1=1.0)  # 2 k1^2 R^2 = 8 > 1
    kappa = 2.0  # above ln(8)/2 = 1.04
    conds = hk.conditions(p, kappa)
    assert conds["spiral_gain"].holds and not conds["kappa_bound"].holds
    eqs = hk.equilibria(p, kappa=kappa)
    np.testing.assert_allclose([e.r for e in eqs], [0.1277649170, 0.3386784012, 2.0012464998], rtol=1e-9)
    assert [hk.stability(p, e).kind for e in eqs] == ["stable", "saddle", "stable"]
    # the outer one attracts a lone evader but not a flock: J2 is a saddle there
    assert [hk.stability(p, e).follower_kind for e in eqs] == ["stable", "saddle", "saddle"]


def test_a_tangential_double_root_is_found():
    # Choose k/omega so that the two lower roots of the k1 = 0.1 family merge (g's local minimum touches 0).
    from scipy.optimize import brentq

    from herdkit.equilibria import _critical_points

    R, k1, kappa = 2.0, 0.1, 1.0

    def g_at_lower_critical(q):
        p = hk.HerdingParams(q, 1.0, R, k1)
        c = _critical_points(p)
        x = c[0]
        return math.log(x**3 + q) - math.log(x) - (2 * math.log(R) - 2 * k1 * kappa) - 2 * k1 * x

    q_star = brentq(g_at_lower_critical, 0.5, 50.0, xtol=1e-15)
    p = hk.HerdingParams(q_star, 1.0, R, k1)
    roots = spiral_roots(p, kappa)
    assert len(roots) == 2
    assert [m for _, m in roots] == [2, 1]
    eqs = hk.equilibria(p, kappa=kappa)
    assert [e.multiplicity for e in eqs] == [2, 1]
    assert hk.stability(p, eqs[0]).kind == "degenerate"
    # just past the tangency: a single root
    assert len(hk.equilibria(hk.HerdingParams(q_star * 1.01, 1.0, R, k1), kappa=kappa)) == 1


def _g_scan(log_r, q, log_a, k1):
    """g(r) = ln(r^3 + q) - ln r - ln a - 2 k1 r on a grid of x = ln r, in a form that cannot overflow:
    ln(r^3 + q) = logaddexp(3 x, ln q). Typed out here, independently of herdkit.equilibria.
    Returns g and the size of its terms (for a relative zero test)."""
    cubic = np.logaddexp(3.0 * log_r, math.log(q))
    lin = 2.0 * k1 * np.exp(log_r)
    return cubic - log_r - log_a - lin, np.abs(cubic) + np.abs(log_r) + abs(log_a) + lin


def _root_interval(q, log_a, k1):
    """(ln r_lo, ln r_hi) with every positive root of f(r) = r^3 - a e^{2 k1 r} r + q strictly inside.

    a = R^2 e^{-2 k1 kappa}, so f is eq. (9); g(r) = 0 iff f(r) = 0 for r > 0.
    * Lower: r_lo = min(1/(2 k1), q/(e a)). For 0 < r <= r_lo, 2 k1 r <= 1 so
      a r e^{2 k1 r} <= e a r <= q < r^3 + q: f(r) > 0.
    * Upper: a root r >= 1 has a e^{2 k1 r} = r^2 + q/r <= (1 + q) r^2, i.e.
      ln a + 2 k1 r <= ln(1 + q) + 2 ln r. The tangent bound ln r <= ln c - 1 + r/c of the
      concave log at c = 2/k1 turns this into k1 r <= ln(1 + q) + 2 ln(2/k1) - 2 - ln a, so
      r_hi = max(1, (ln(1 + q) + 2 ln(2/k1) - 2 - ln a)/k1) bounds every root, with f(r) < 0 beyond it.
    Both are kept in log form (a can be e^-4000 here).
    """
    log_lo = min(-math.log(2.0 * k1), math.log(q) - 1.0 - log_a)
    hi = (math.log1p(q) + 2.0 * math.log(2.0 / k1) - 2.0 - log_a) / k1
    return log_lo, math.log(max(1.0, hi))


def _sign_changes(x, q, log_a, k1):
    """Brackets [x_i, x_{i+1}] (in ln r) where g changes sign on the grid x; |g| within rounding of 0 is skipped."""
    g, size = _g_scan(x, q, log_a, k1)
    keep = np.abs(g) > 1e-12 * size
    xs, sg = x[keep], np.sign(g[keep])
    flips = np.flatnonzero(sg[1:] != sg[:-1])
    return [(xs[i], xs[i + 1]) for i in flips], sg


@settings(max_examples=80, deadline=None)
@given(
    k=st.floats(0.01, 100.0),
    omega=st.floats(0.01, 1000.0),
    R=st.floats(0.05, 20.0),
    k1=st.floats(1e-9, 100.0),
    kappa=st.floats(0.01, 20.0),
)
@example(k=1.0, omega=2.0, R=2.0, k1=0.1, kappa=1.0)  # three simple roots (0.149, 2.205, 27.04)
@example(k=1.0, omega=100.0, R=2.0, k1=1.0, kappa=2.0)  # three roots with the gain condition
@example(k=1.0, omega=2.0, R=2.0, k1=1.0, kappa=1.0)  # the paper's worked example: one root
def test_spiral_roots_anywhere_are_roots_and_odd_in_number(k, omega, R, k1, kappa):
    """Admissible or not: spiral_roots returns every positive root of eq. (9), each a true root.

    Reference: a brute-force sign scan of g (typed out above, log form) over the interval that
    provably holds every root (see _root_interval), 400 001 points uniform in ln r: every sign
    change of g must hold exactly one returned simple root and every returned simple root must
    lie in one (or, for a pair closer than the scan's spacing, in the sign changes of a local
    scan 1e-8 fine in ln r), so a root finder that drops a root fails. Between consecutive returned roots g
    has the sign the roots imply (+ below the first, flipping at each simple root, not at a
    double one), and g(0+) > 0 > g(r_hi) makes the number of simple roots odd.
    """
    p = hk.HerdingParams(k, omega, R, k1)
    for e in hk.equilibria(p, kappa=kappa):
        assert 0.0 < e.psi < math.pi / 2 and e.r > 0.0
        assert np.all(np.isfinite(hk.stability(p, e).eigenvalues))
    roots = spiral_roots(p, kappa)
    rs = [r for r, _ in roots]
    assert rs == sorted(rs) and len(set(rs)) == len(rs)
    q = k / omega
    log_a = 2 * math.log(R) - 2 * k1 * kappa
    for r, _ in roots:
        g = math.log(r**3 + q) - math.log(r) - log_a - 2 * k1 * r
        assert abs(g) < 1e-9 * (1 + abs(math.log(r**3 + q)) + abs(math.log(r)) + abs(log_a) + 2 * k1 * r)

    # the region every root lies in, and g's sign at its ends
    log_lo, log_hi = _root_interval(q, log_a, k1)
    (g_lo, g_hi), _ = _g_scan(np.array([log_lo, log_hi]), q, log_a, k1)
    assert g_lo > 0 > g_hi
    assert all(log_lo < math.log(r) < log_hi for r in rs)

    # brute-force scan: each sign change brackets exactly one returned simple root, and vice versa
    simple = [r for r, m in roots if m == 1]
    brackets, _ = _sign_changes(np.linspace(log_lo, log_hi, 400_001), q, log_a, k1)
    assert len(brackets) % 2 == 1  # g goes from + to -: an odd number of sign changes
    in_bracket = [[r for r in simple if a <= math.log(r) <= b] for a, b in brackets]
    missed = [r for r in simple if not any(a <= math.log(r) <= b for a, b in brackets)]
    assert all(len(found) == 1 for found in in_bracket), (brackets, rs)
    if missed:
        # only a pair of roots closer than the scan's spacing can hide from it: a local scan with
        # spacing 1e-8 in ln r around each must see it
        assert len(missed) % 2 == 0
        for r in missed:
            x = np.linspace(math.log(r) - 1e-3, math.log(r) + 1e-3, 200_001)
            local, _ = _sign_changes(x, q, log_a, k1)
            assert any(a <= math.log(r) <= b for a, b in local), (r, rs)
    assert len(brackets) + len(missed) == len(simple)

    # sign of g between consecutive returned roots: + below, flipping at each simple root
    ends = [log_lo, *[math.log(r) for r in rs], log_hi]
    sign = 1.0
    for i in range(len(ends) - 1):
        mid = np.array([0.5 * (ends[i] + ends[i + 1])])
        g_mid, size = _g_scan(mid, q, log_a, k1)
        if abs(g_mid[0]) > 1e-12 * size[0]:  # (a near-tangent pair: g within rounding of 0)
            assert np.sign(g_mid[0]) == sign, (i, rs, g_mid)
        if i < len(roots) and roots[i][1] == 1:
            sign = -sign
    assert sign == -1.0  # g(r_hi) < 0 after all the sign changes
    # odd: one or three roots counted with multiplicity, and an odd number of simple ones when all are simple
    assert sum(m for _, m in roots) in (1, 3)
    if all(m == 1 for _, m in roots):
        assert len(roots) % 2 == 1


def test_spiral_kappa_defaults_to_the_paper_example_and_is_validated():
    # kappa = None is the documented default kappa = 1 (herdkit.params.DEFAULT_KAPPA), not a guess
    p = hk.HerdingParams(1.0, 2.0, 2.0, 1.0)
    assert hk.equilibria(p) == hk.equilibria(p, kappa=1.0)
    assert hk.params.DEFAULT_KAPPA == 1.0
    with pytest.raises(ValueError, match="`kappa` must be positive"):
        hk.equilibria(hk.HerdingParams(1.0, 2.0, 2.0, 1.0), kappa=-1.0)
    with pytest.raises(TypeError, match="`kappa` must be a real number"):
        hk.equilibria(hk.HerdingParams(1.0, 2.0, 2.0, 1.0), kappa="1")
    with pytest.raises(TypeError, match="`params`"):
        hk.equilibria({"k": 1.0}, kappa=1.0)


# ----------------------------------------------------------------- Theorem 13: followers


@settings(max_examples=40, deadline=None)
@given(admissible)
def test_theorem_13_followers_share_the_leaders_equilibrium_plus_a_saddle(t):
    p, kappa = _admissible_point(t)
    leader = hk.equilibria(p, kappa=kappa)[0]
    assert hk.common_equilibrium(p, kappa) == leader
    followers = hk.follower_equilibria(p, kappa)
    labels = [e.label for e in followers]
    assert "leader" in labels
    same = followers[labels.index("leader")]
    assert (same.r, same.psi) == pytest.approx((leader.r, leader.psi), rel=1e-12)
    # a follower at the leader's point is at rest in the model (a 2-evader flock)
    flock = np.array([leader.rpsi, same.rpsi])
    rhs = hk.dynamics.rhs_rpsi(flock, p, kappa)
    assert np.max(np.abs(rhs[1] / [leader.r * p.omega, p.omega])) < 1e-9
    # the equilibrium Theorem 13's factorisation misses: r^2 + r r0 + r0^2 = R*^2. Under the
    # conditions r0* < R*/sqrt(3) (cos^2 psi* < 2/e^2), so it always exists, farther out than r0*.
    assert p.k / (p.omega * leader.pursuer_radius**3) < CIRCLE_EXISTENCE_BOUND
    assert labels == ["leader", "follower"]
    other = followers[1]
    assert other.r > leader.r
    assert other.r**2 + other.r * leader.r + leader.r**2 == pytest.approx(leader.pursuer_radius**2, rel=1e-10)
    flock = np.array([leader.rpsi, other.rpsi])
    rhs = hk.dynamics.rhs_rpsi(flock, p, kappa)
    assert np.max(np.abs(rhs[1] / [other.r * p.omega, p.omega])) < 1e-9
    assert hk.stability(p, other).follower_kind == "saddle"


def test_theorem_13_counterexample_at_paper_point():
    p = hk.HerdingParams(1.0, 2.0, 2.0, 1.0)
    followers = hk.follower_equilibria(p, 1.0)
    assert [e.label for e in followers] == ["leader", "follower"]
    assert followers[1].r == pytest.approx(0.859360, abs=1e-6)
    assert followers[1].psi == pytest.approx(0.725927, abs=1e-6)


# ----------------------------------------------------------------- conditions


def test_conditions_values_bounds_and_holds():
    c = hk.conditions(hk.HerdingParams(1.0, 2.0, 2.0, 1.0), 1.0)
    assert set(c) == {"spiral_gain", "kappa_bound", "circle_existence"}
    assert (c["spiral_gain"].value, c["spiral_gain"].bound, c["spiral_gain"].holds) == (8.0, 1.0, True)
    assert c["kappa_bound"].bound == pytest.approx(math.log(8.0) / 2.0)
    assert c["kappa_bound"].holds and c["kappa_bound"].value == 1.0
    assert c["circle_existence"].value == pytest.approx(1.0 / 16.0)
    assert not hk.conditions(hk.HerdingParams(1.0, 2.0, 2.0, 1.0), 1.5)["kappa_bound"].holds
    default_kappa = hk.conditions(hk.HerdingParams(1.0, 2.0, 2.0, 1.0))  # kappa = DEFAULT_KAPPA = 1
    assert default_kappa["kappa_bound"].value == 1.0 and default_kappa["kappa_bound"].holds
    circle = hk.conditions(hk.HerdingParams(1.0, 2.0, 2.0, 0.0))
    assert circle["kappa_bound"].bound is None and not circle["spiral_gain"].applies
    assert circle["circle_existence"].applies
    d = c["spiral_gain"].to_dict()
    assert {"value", "bound", "holds"} <= set(d)


def test_outside_every_condition_is_still_analysed():
    p = hk.HerdingParams(k=5.0, omega=0.5, R=0.5, k1=0.5)
    c = hk.conditions(p, 3.0)
    assert not any(x.holds for x in c.values())
    eqs = hk.equilibria(p, kappa=3.0)
    assert eqs and all(e.r > 0 for e in eqs)


def test_scan_finds_three_roots_only_outside_the_conditions():
    """A scan over k1 (k = 1, omega = 2, R = 2, kappa = 1) finds three-root cases, all outside Lemma 2's conditions."""
    three, one = [], []
    for k1 in np.geomspace(0.01, 10.0, 61):
        p = hk.HerdingParams(1.0, 2.0, 2.0, float(k1))
        n = len(hk.equilibria(p, kappa=1.0))
        c = hk.conditions(p, 1.0)
        inside = c["spiral_gain"].holds and c["kappa_bound"].holds
        (three if n == 3 else one).append((k1, inside))
        if inside:
            assert n == 1
    assert three and not any(inside for _, inside in three)
    assert max(k1 for k1, _ in three) < min(k1 for k1, inside in one if inside)
