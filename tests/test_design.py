"""Inverse design: round trips, the circle law's rate design, pursuer speeds, the omega -> infinity limit."""

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import herdkit as hk
from herdkit.design import circle_rate, max_circle_rate


def test_design_reproduces_the_paper_omega():
    eq = hk.equilibria(hk.HerdingParams(1.0, 2.0, 2.0, 1.0), kappa=1.0)[0]
    d = hk.design_omega(hk.HerdingParams(k=1.0, R=2.0, k1=1.0), radius=eq.r, kappa=1.0)
    assert d.omega == pytest.approx(2.0, rel=1e-12)
    assert d.stability.kind == "stable" and d.flock_stable and d.note == ""
    assert d.pursuer_speed == pytest.approx(eq.pursuer_radius * 2.0, rel=1e-12)


@settings(max_examples=50, deadline=None)
@given(
    k=st.floats(0.1, 10.0),
    R=st.floats(0.5, 5.0),
    k1=st.floats(0.3, 3.0),
    kappa_frac=st.floats(0.05, 0.95),
    radius_frac=st.floats(0.02, 0.5),
)
def test_spiral_round_trip(k, R, k1, kappa_frac, radius_frac):
    if 2 * k1**2 * R**2 <= 1.05:
        return
    kappa = kappa_frac * math.log(2 * k1**2 * R**2) / (2 * k1)
    radius = radius_frac * R * math.exp(-k1 * kappa)  # below the smallest possible R*
    d = hk.design_omega(hk.HerdingParams(k=k, R=R, k1=k1), radius=radius, kappa=kappa)
    eqs = hk.equilibria(d.params, kappa=kappa)
    assert len(eqs) == 1  # inside the paper's conditions
    assert eqs[0].r == pytest.approx(radius, rel=1e-10)
    assert d.equilibrium.r == pytest.approx(radius, rel=1e-10)
    assert d.stability.kind == "stable"


@settings(max_examples=50, deadline=None)
@given(k=st.floats(0.1, 10.0), R=st.floats(0.5, 5.0), radius_frac=st.floats(0.01, 0.99))
def test_circle_round_trip(k, R, radius_frac):
    radius = radius_frac * R / math.sqrt(3.0)
    d = hk.design_omega(hk.HerdingParams(k=k, R=R, k1=0.0), radius=radius)
    stable_eq = hk.equilibria(d.params)[0]
    assert stable_eq.label == "r_s2"
    assert stable_eq.r == pytest.approx(radius, rel=1e-10)
    assert d.stability.rate == pytest.approx(circle_rate(k=k, R=R, radius=radius), rel=1e-9)


def test_circle_radius_beyond_r_over_sqrt3_is_the_saddle():
    with pytest.raises(ValueError, match="saddle r_s1"):
        hk.design_omega(hk.HerdingParams(k=1.0, R=2.0, k1=0.0), radius=1.5)
    with pytest.raises(ValueError, match="r < R"):
        hk.design_omega(hk.HerdingParams(k=1.0, R=2.0, k1=0.0), radius=2.5)
    # just below R/sqrt(3) is fine
    d = hk.design_omega(hk.HerdingParams(k=1.0, R=2.0, k1=0.0), radius=0.999 * 2.0 / math.sqrt(3.0))
    assert d.stability.kind == "stable"


def test_spiral_radius_no_omega_can_reach():
    with pytest.raises(ValueError, match="no omega places an equilibrium at `radius` = 3"):
        hk.design_omega(hk.HerdingParams(k=1.0, R=0.5, k1=0.1), radius=3.0, kappa=0.1)


def test_spiral_design_where_followers_are_not_stable_says_so():
    # outside the conditions (2 k1^2 R^2 = 0.72): R* = 2 e^{0.3 (1.3 - 1)} = 2.188, cos^2 psi* = 0.353 > 1/3,
    # yet det J1 ~ 1 - 3 cos^2 + 2 k1 r > 0: a lone evader is herded there, a flock is not
    d = hk.design_omega(hk.HerdingParams(k=1.0, R=2.0, k1=0.3), radius=1.3, kappa=1.0)
    assert len(hk.equilibria(d.params, kappa=1.0)) == 1
    assert d.stability.kind == "stable" and d.stability.follower_kind == "saddle"
    assert not d.flock_stable
    assert "Followers do not converge" in d.note


def test_spiral_design_that_lands_on_an_unstable_point_is_refused():
    # k1 = 0.1 family: radius 2.2 is near the middle (saddle) root of the omega = 2 case
    with pytest.raises(ValueError, match="not a stable one"):
        hk.design_omega(hk.HerdingParams(k=1.0, R=2.0, k1=0.1), radius=2.2, kappa=1.0)


def test_design_argument_errors():
    # kappa defaults to DEFAULT_KAPPA = 1 for the spiral law
    spiral = hk.HerdingParams(k=1.0, R=2.0, k1=1.0)
    assert hk.design_omega(spiral, radius=0.3).omega == hk.design_omega(spiral, radius=0.3, kappa=1.0).omega
    with pytest.raises(ValueError, match="`radius` must be positive"):
        hk.design_omega(hk.HerdingParams(k=1.0, R=2.0, k1=0.0), radius=-0.3)
    with pytest.raises(TypeError, match="`params` must be a HerdingParams"):
        hk.design_omega(1.0, 2.0)
    with pytest.raises(TypeError):
        hk.design_omega(spiral, 0.3, 1.0)  # kappa is keyword-only
    with pytest.raises(ValueError, match="the rate design is for the circle law: give k1 = 0"):
        hk.design_circle_rate(spiral, 0.3, 0.5)


# ----------------------------------------------------------------- rate design (circle law)


def test_max_circle_rate_closed_form_is_the_numeric_maximum():
    k, radius = 1.3, 0.2
    best, R_best = max_circle_rate(k=k, radius=radius)
    assert best == pytest.approx(4 * k / (27 * radius**3), rel=1e-14)
    Rs = np.linspace(math.sqrt(3) * radius * 1.0001, 6 * radius, 20001)
    rates = np.array([circle_rate(k=k, R=R, radius=radius) for R in Rs])
    assert rates.max() <= best * (1 + 1e-12)
    assert rates.max() == pytest.approx(best, rel=1e-3)
    assert Rs[np.argmax(rates)] == pytest.approx(R_best, rel=1e-3)


@pytest.mark.parametrize("rate", [0.5, 5.0, 50.0, 140.0])
def test_rate_design_round_trip(rate):
    k, radius = 1.0, 0.1
    rd = hk.design_circle_rate(hk.HerdingParams(k=k, k1=0.0), radius=radius, rate=rate)
    assert len(rd.alternatives) == 2
    for R, omega in rd.alternatives:
        p = hk.HerdingParams(k, omega, R, 0.0)
        eq = hk.equilibria(p)[0]
        assert eq.r == pytest.approx(radius, rel=1e-9)
        assert hk.stability(p, eq).rate == pytest.approx(rate, rel=1e-8)
    assert rd.R == max(R for R, _ in rd.alternatives)
    assert rd.design.stability.rate == pytest.approx(rate, rel=1e-8)
    assert rd.design.stability.detail == "focus"  # the larger-R branch


def test_rate_design_beyond_the_maximum_is_refused():
    with pytest.raises(ValueError, match="largest convergence rate there is 148.148"):
        hk.design_circle_rate(hk.HerdingParams(k=1.0, k1=0.0), radius=0.1, rate=500.0)


def test_rate_design_matches_simulated_decay():
    rd = hk.design_circle_rate(hk.HerdingParams(k=1.0, k1=0.0), radius=0.3, rate=0.5)
    eq = rd.design.equilibrium
    traj = hk.simulate(rd.design.params, [eq.uv + [0.01, 0.01]], 20.0, t_eval=np.linspace(0, 20, 4001))
    uv = traj.positions("uv")[:, 0]
    dist = np.hypot(uv[:, 0] - eq.u, uv[:, 1] - eq.v)
    logd = np.log(dist)
    peaks = np.flatnonzero((logd[1:-1] > logd[:-2]) & (logd[1:-1] >= logd[2:])) + 1
    peaks = peaks[(traj.t[peaks] > 2) & (traj.t[peaks] < 18)]
    slope = np.polyfit(traj.t[peaks], logd[peaks], 1)[0]
    assert -slope == pytest.approx(0.5, rel=0.03)


# ----------------------------------------------------------------- speeds


def test_pursuer_speed_limit_and_along_a_run():
    d = hk.design_omega(hk.HerdingParams(k=1.0, R=2.0, k1=1.0), radius=0.5, kappa=1.0)
    check = hk.simulated_pursuer_speed(d, [[0.0, 1.0], [0.3, -0.2]], t_final=80.0)
    assert check.status == "completed"
    assert check.final_radii == pytest.approx([0.5, 0.5], abs=1e-6)
    assert check.final_speed == pytest.approx(d.pursuer_speed, rel=1e-8)
    # the pursuer starts on radius R > R*, so its largest speed exceeds the limit speed
    assert check.max_speed >= 2.0 * d.omega - 1e-9 > d.pursuer_speed


def test_pursuer_speed_checks_kappa():
    d = hk.design_omega(hk.HerdingParams(k=1.0, R=2.0, k1=1.0), radius=0.5, kappa=1.0)
    with pytest.raises(ValueError, match="design assumed kappa = 1"):
        hk.simulated_pursuer_speed(d, [[0.7071, 0.7071]])


def test_circle_law_speed_is_constant():
    d = hk.design_omega(hk.HerdingParams(k=1.0, R=2.0, k1=0.0), radius=0.3)
    check = hk.simulated_pursuer_speed(d, [[0.3, 0.0]], t_final=5.0)
    assert check.max_speed == pytest.approx(2.0 * d.omega, rel=1e-12)
    assert check.limit_speed == pytest.approx(2.0 * d.omega, rel=1e-12)


# ----------------------------------------------------------------- omega -> infinity


def test_omega_limit_spiral_lemma_14():
    """Lemma 14 (LaTeX numbering; label lem:r_limit_multiple): r* -> 0 as omega -> infinity, against roots
    found here by brentq on eq. (9) typed out, f(r) = r^3 - R^2 e^{2 k1 (r - kappa)} r + k/omega.

    Asymptote, from the cubic: f(r) = 0 iff r (R^2 e^{2 k1 (r - kappa)} - r^2) = k/omega, i.e. with
    A = R^2 e^{-2 k1 kappa} and r_a = k/(omega A) = k e^{2 k1 kappa}/(omega R^2),
        r/r_a = 1/D(r),  D(r) = e^{2 k1 r} - r^2/A = 1 + b r + c2 r^2 + c3 r^3 + O(r^4),
    b = 2 k1, c2 = 2 k1^2 - 1/A, c3 = 4 k1^3/3. Iterating r = r_a/D(r) as r_a -> 0:
        r* = r_a (1 - b r_a + a2 r_a^2 + a3 r_a^3 + O(r_a^4)),  a2 = 2 b^2 - c2,  a3 = -5 b^3 + 5 b c2 - c3.
    So the relative error of the asymptote, 1 - r*/r_a = b r_a - a2 r_a^2 + ..., shrinks like 1/omega.
    Also e^x >= 1 + x gives D(r) > 1 while r < 2 k1 A (= 1.08 here), hence 0 < r* < r_a: the bound
    that proves the lemma.
    """
    from scipy.optimize import brentq

    k, R, k1, kappa = 1.0, 2.0, 1.0, 1.0
    table = hk.omega_limit_table(hk.HerdingParams(k, 2.0, R, k1), kappa=kappa)
    ws = table.omegas
    np.testing.assert_array_equal(ws, 2.0 * 2.0 ** np.arange(12))  # the default omegas: 2 ... 4096
    A = R**2 * math.exp(-2 * k1 * kappa)
    r_a = k / (ws * A)
    np.testing.assert_allclose(table.asymptote, r_a, rtol=1e-14)

    ref = []
    for w, ra in zip(ws, r_a):
        f = lambda r, w=w: r**3 - R**2 * math.exp(2 * k1 * (r - kappa)) * r + k / w  # noqa: E731
        # f(0) = k/omega > 0 > f(r_a), and the paper's conditions hold here (exactly one positive root)
        assert f(0.0) > 0 > f(ra)
        ref.append(brentq(f, 0.0, ra, xtol=1e-300, rtol=1e-15))
    ref = np.array(ref)
    np.testing.assert_allclose(table.radius, ref, rtol=1e-12)
    assert np.all(ref < 2 * k1 * A)  # (2 k1 A = 1.08) where D(r) > 1, so the bound r* < r_a applies:
    assert np.all((0 < ref) & (ref < r_a))  # r* < r_a = O(1/omega)
    assert np.all(np.diff(table.radius) < 0)

    # the asymptote's relative error, from the expansion above: within 5 % of the next term at every
    # omega, so |rel/(b r_a) - 1| <= 1.05 a2 r_a/b: a tolerance that shrinks like 1/omega (1.9e-3 at 4096)
    b, c2, c3 = 2 * k1, 2 * k1**2 - 1 / A, 4 * k1**3 / 3
    a2, a3 = 2 * b**2 - c2, -5 * b**3 + 5 * b * c2 - c3  # 7.85, -39.8 here
    rel = 1.0 - table.radius / r_a
    assert np.all(np.abs(rel - b * r_a) <= 1.05 * a2 * r_a**2), (rel - b * r_a) / (a2 * r_a**2)
    assert abs(rel[-1] / (b * r_a[-1]) - 1.0) < 2e-3
    # and the second-order form is right to within 5 % of the third-order term (shrinks like 1/omega^3)
    assert np.all(np.abs(rel - (b * r_a - a2 * r_a**2)) <= 1.05 * abs(a3) * r_a**3)
    # R* = R e^{k1 (r* - kappa)} -> R e^{-k1 kappa} and psi* = arccos(r*/R*) -> pi/2, from the reference root
    Rs = R * np.exp(k1 * (ref - kappa))
    np.testing.assert_allclose(table.pursuer_radius, Rs, rtol=1e-12)
    np.testing.assert_allclose(table.psi, np.arccos(ref / Rs), rtol=1e-12)
    assert np.all(np.abs(table.pursuer_radius / (R * math.exp(-k1 * kappa)) - 1.0) <= np.expm1(k1 * r_a))
    assert np.all(np.pi / 2 - table.psi <= 1.01 * r_a / (R * math.exp(-k1 * kappa)))  # arccos x ~ pi/2 - x
    assert set(table.kinds) == {"stable"}
    d = table.to_dict()
    assert len(d["omega"]) == len(d["radius"]) == 12


def test_omega_limit_circle_corollary_15():
    p = hk.HerdingParams(1.0, 0.1, 2.0, 0.0)
    table = hk.omega_limit_table(p, omegas=[0.1, 1.0, 10.0, 100.0, 1e4])
    assert math.isnan(table.radius[0])  # no equilibrium at omega = 0.1
    assert table.kinds[0] == ""
    assert np.all(np.diff(table.radius[1:]) < 0) and table.radius[-1] < 1e-4
    # r_s1 -> R
    r_s1 = hk.equilibria(hk.HerdingParams(1.0, 1e4, 2.0, 0.0))[1].r
    assert r_s1 == pytest.approx(2.0, rel=1e-4)
    assert table.to_dict()["radius"][0] is None


def test_omega_limit_bad_input():
    with pytest.raises(ValueError, match="`omegas`"):
        hk.omega_limit_table(hk.HerdingParams(1.0, 2.0, 2.0, 0.0), omegas=[1.0, -2.0])
    with pytest.raises(ValueError, match="`kappa` must be positive"):
        hk.omega_limit_table(hk.HerdingParams(1.0, 2.0, 2.0, 1.0), kappa=0.0)
