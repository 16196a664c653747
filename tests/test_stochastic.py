"""herdkit.stochastic: the schemes on the Ornstein–Uhlenbeck process, the method of steps, the critical delay,
the stationary covariance and the command line, each against closed forms or numerics typed out here."""

from __future__ import annotations

import json
import math
import warnings

import numpy as np
import pytest
from scipy.optimize import brentq

import herdkit as hk
from herdkit.model import Disturbance
from herdkit.stochastic import (
    _STEPPERS,
    _method_of_steps,
    critical_delay,
    simulate_delayed,
    simulate_sde,
    stationary_covariance,
)

PAPER = hk.HerdingParams(k=1.0, omega=2.0, R=2.0, k1=1.0)
CIRCLE = hk.HerdingParams(k=1.0, omega=2.0, R=2.0, k1=0.0)


# ------------------------------------------------------------------ Ornstein–Uhlenbeck: the schemes

THETA, SIGMA, X0, T = 1.0, 0.5, 1.0, 1.0


def ou_triples(rng, paths, steps, h):
    """Exact joint normals per step h of an OU path: ΔW, I10 = ∫(W_s − W_t) ds and J = ∫ e^{−θ(t+h−u)} dW_u.

    Cov: Var ΔW = h, Var I10 = h³/3, Cov(ΔW, I10) = h²/2, Cov(ΔW, J) = (1 − e^{−θh})/θ,
    Cov(I10, J) = (1 − e^{−θh}(1 + θh))/θ², Var J = (1 − e^{−2θh})/(2θ).
    """
    th = THETA
    e = math.exp(-th * h)
    C = np.array([
        [h, h * h / 2, (1 - e) / th],
        [h * h / 2, h**3 / 3, (1 - e * (1 + th * h)) / th**2],
        [(1 - e) / th, (1 - e * (1 + th * h)) / th**2, (1 - e * e) / (2 * th)],
    ])
    L = np.linalg.cholesky(C)
    z = rng.standard_normal((steps, 3, paths))
    return np.einsum("ij,sjp->sip", L, z)  # (steps, 3, paths)


def coarsen(dW, I10, J, h):
    """Pairs of steps h → one step 2h on the same path: ΔW adds, I10 = I10_a + I10_b + ΔW_a h, J = e^{−θh} J_a + J_b."""
    a, b = slice(0, None, 2), slice(1, None, 2)
    return dW[a] + dW[b], I10[a] + I10[b] + dW[a] * h, math.exp(-THETA * h) * J[a] + J[b]


def levels(paths, seed, finest=7, coarsest=3):
    rng = np.random.default_rng(seed)
    h = T / 2**finest
    tr = ou_triples(rng, paths, 2**finest, h)
    dW, I10, J = tr[:, 0], tr[:, 1], tr[:, 2]
    x = np.full(paths, X0)
    for j in range(2**finest):  # the exact solution on this path
        x = math.exp(-THETA * h) * x + SIGMA * J[j]
    out = {}
    for lev in range(finest, coarsest - 1, -1):
        out[lev] = (h, dW, I10)
        if lev > coarsest:
            dW, I10, J = coarsen(dW, I10, J, h)
            h *= 2
    return x, out


def run_scheme(scheme, h, dW, I10, paths):
    step = _STEPPERS[scheme]
    drift = lambda t, x: -THETA * x  # noqa: E731
    x = np.full(paths, X0)
    for j in range(dW.shape[0]):
        x = step(drift, j * h, x, h, SIGMA, dW[j], I10[j])
    return x


def slope(hs, errs):
    return float(np.polyfit(np.log(hs), np.log(errs), 1)[0])


def test_brownian_increments_have_the_joint_law():
    from herdkit.stochastic import brownian_increments

    xi = np.random.default_rng(3).standard_normal((2, 400_000))
    h = 0.3
    dW, I10 = brownian_increments(xi, h)
    c = np.cov(np.stack([dW, I10]))
    np.testing.assert_allclose(c, [[h, h * h / 2], [h * h / 2, h**3 / 3]], rtol=0.01)


@pytest.mark.parametrize("scheme, order", [("euler-maruyama", 1.0), ("sra1", 2.0)])
def test_strong_order_on_ou_against_the_exact_solution(scheme, order):
    # EM for additive noise: strong order 1. SRA1: 1.5 in general; on a linear drift the terms it misses are
    # θ²σ/2 ∫(h−u)² dW per step (std ∝ h^{5/2}, independent), so its error is O(h²) here.
    paths = 4000
    exact, lev = levels(paths, seed=11)
    hs, errs = [], []
    for _, (h, dW, I10) in sorted(lev.items()):
        hs.append(h)
        errs.append(float(np.mean(np.abs(run_scheme(scheme, h, dW, I10, paths) - exact))))
    assert abs(slope(hs, errs) - order) < 0.2, (hs, errs)


def test_sra1_strong_order_one_and_a_half_on_a_nonlinear_drift():
    # dX = −sin(X) dt + σ dW against the Kloeden–Platen order-1.5 strong Taylor scheme for additive noise on a
    # path 2^5 times finer: Y' = Y + a h + σ ΔW + a'σ ΔZ + ½(a a' + ½ σ² a'') h², a = −sin, ΔZ = I10.
    sigma, paths, finest = 1.0, 3000, 11
    rng = np.random.default_rng(5)
    h = T / 2**finest
    xi = rng.standard_normal((2**finest, 2, paths))
    dW = math.sqrt(h) * xi[:, 0]
    I10 = 0.5 * h**1.5 * (xi[:, 0] + xi[:, 1] / math.sqrt(3.0))
    y = np.full(paths, X0)
    for j in range(2**finest):
        a, a1, a2 = -np.sin(y), -np.cos(y), np.sin(y)
        y = y + a * h + sigma * dW[j] + a1 * sigma * I10[j] + 0.5 * (a * a1 + 0.5 * sigma**2 * a2) * h * h
    hs, errs = [], []
    for lev in range(finest, 2, -1):
        if lev <= 6:
            x = np.full(paths, X0)
            for j in range(dW.shape[0]):
                x = _STEPPERS["sra1"](lambda t, x: -np.sin(x), j * h, x, h, sigma, dW[j], I10[j])
            hs.append(h)
            errs.append(float(np.mean(np.abs(x - y))))
        dW, I10 = dW[0::2] + dW[1::2], I10[0::2] + I10[1::2] + dW[0::2] * h
        h *= 2
    assert abs(slope(hs, errs) - 1.5) < 0.2, (hs, errs)


@pytest.mark.parametrize("scheme, order", [("euler-maruyama", 1.0), ("sra1", 2.0)])
def test_weak_order_on_ou_mean_and_variance(scheme, order):
    # E X(T) = e^{−θT} x0, Var X(T) = σ²(1 − e^{−2θT})/(2θ). The scheme's moments are estimated with the exact
    # solution on the same paths as a control variate of known mean: E[X_N] ≈ mean(X_N − X) + E X (closed form),
    # whose Monte Carlo error is that of the (small) strong error, far below the weak errors measured.
    paths = 20000
    exact, lev = levels(paths, seed=21, finest=6, coarsest=2)
    m_true = math.exp(-THETA * T) * X0
    v_true = SIGMA**2 * (1 - math.exp(-2 * THETA * T)) / (2 * THETA)
    hs, e_mean, e_var = [], [], []
    for _, (h, dW, I10) in sorted(lev.items()):
        x = run_scheme(scheme, h, dW, I10, paths)
        mean = float(np.mean(x - exact)) + m_true
        second = float(np.mean(x * x - exact * exact)) + v_true + m_true**2
        hs.append(h)
        e_mean.append(abs(mean - m_true))
        e_var.append(abs(second - mean * mean - v_true))
    assert abs(slope(hs, e_mean) - order) < 0.3, (hs, e_mean)
    assert abs(slope(hs, e_var) - order) < 0.3, (hs, e_var)


def test_three_point_increments_have_the_moments_and_probabilities_stated():
    # Kloeden & Platen (1992) §14.2: P(ΔŴ = ±√(3h)) = 1/6, P(0) = 2/3; E ΔŴ² = h, E ΔŴ⁴ = 3h²; the four from one
    # uniform independent (each pair's 9 joint outcomes with the product probability).
    from herdkit.stochastic import three_point_increments

    h = 0.04
    u = np.random.default_rng(8).random(1_200_000)
    four = three_point_increments(u, h)
    s3 = math.sqrt(3 * h)
    for x in four:
        assert set(np.unique(np.round(x / s3, 12))) == {-1.0, 0.0, 1.0}
        for value, p in ((-s3, 1 / 6), (0.0, 2 / 3), (s3, 1 / 6)):
            share = float(np.mean(x == value))
            assert abs(share - p) < 4 * math.sqrt(p * (1 - p) / u.size), (value, share)
        assert abs(float(np.mean(x * x)) / h - 1) < 0.005
        assert abs(float(np.mean(x**4)) / (3 * h * h) - 1) < 0.01
    for i, j in ((0, 1), (0, 3), (1, 2), (2, 3)):
        a, b = four[i], four[j]
        for va in (-s3, 0.0, s3):
            for vb in (-s3, 0.0, s3):
                p = (2 / 3 if va == 0 else 1 / 6) * (2 / 3 if vb == 0 else 1 / 6)
                share = float(np.mean((a == va) & (b == vb)))
                assert abs(share - p) < 4 * math.sqrt(p * (1 - p) / u.size), (i, j, va, vb, share)


def _weak2_ou_cos_mean(h: float) -> float:
    """E cos X_N of weak2 on dX = −θX dt + σ dW with three-point increments, in closed form (typed out here).

    The scheme is linear on OU: X' = A X + B ΔŴ with A = 1 − θh + θ²h²/2, B = σ(1 − θh/2), so
    X_N = A^N x0 + Σ_j B A^{N−1−j} ΔŴ_j and E e^{iX_N} = e^{iA^N x0} Π_j (2/3 + cos(B A^{N−1−j} √(3h))/3)."""
    N = int(round(T / h))
    A = 1 - THETA * h + (THETA * h) ** 2 / 2
    B = SIGMA * (1 - THETA * h / 2)
    powers = A ** np.arange(N)
    return math.cos(A**N * X0) * float(np.prod(2 / 3 + np.cos(B * powers * math.sqrt(3 * h)) / 3))


def test_weak2_is_weak_order_two_on_ou():
    # Exact: X(T) ~ N(μ, v), μ = e^{−θT} x0, v = σ²(1 − e^{−2θT})/(2θ), so E cos X(T) = cos(μ) e^{−v/2}.
    mu = math.exp(-THETA * T) * X0
    v = SIGMA**2 * (1 - math.exp(-2 * THETA * T)) / (2 * THETA)
    exact = math.cos(mu) * math.exp(-v / 2)
    hs = [T / 2**j for j in range(2, 7)]
    errs = [abs(_weak2_ou_cos_mean(h) - exact) for h in hs]
    assert abs(slope(hs, errs) - 2.0) < 0.15, errs
    # herdkit's stepper with herdkit's increments gives that law: E cos X_N by Monte Carlo at h = 1/2
    from herdkit.stochastic import three_point_increments

    h, paths = 0.5, 1_000_000
    rng = np.random.default_rng(17)
    x = np.full(paths, X0)
    for j in range(2):
        dW = three_point_increments(rng.random(paths), h)[j]
        x = _STEPPERS["weak2"](lambda t, y: -THETA * y, j * h, x, h, SIGMA, dW)
    c = np.cos(x)
    assert abs(float(c.mean()) - _weak2_ou_cos_mean(h)) < 4 * float(c.std()) / math.sqrt(paths)
    # and that law is off the exact value by much more than that Monte Carlo error (the check can fail)
    assert abs(_weak2_ou_cos_mean(h) - exact) > 8 * float(c.std()) / math.sqrt(paths)


# ------------------------------------------------------------------ simulate_sde

def test_deterministic_disturbance_dispatches_to_simulate():
    fl = [[0.7071, 0.7071], [-0.3535, 0.3535]]
    a = simulate_sde(PAPER, fl, 10.0, disturbance=Disturbance(), dt=0.01, seed=0)
    b = hk.simulate(PAPER, fl, 10.0)
    np.testing.assert_array_equal(a.evaders, b.evaders)
    assert a.info == b.info


def test_delay_only_dispatches_to_simulate_delayed():
    fl = [[0.7071, 0.7071]]
    a = simulate_sde(PAPER, fl, 5.0, disturbance={"delay": 0.2}, dt=0.01, seed=0)
    b = simulate_delayed(PAPER, fl, 5.0, delay=0.2)
    np.testing.assert_array_equal(a.evaders, b.evaders)


def test_seeded_streams_repeat_and_differ_by_index():
    d = Disturbance(noise=0.02, sensor_noise=0.01, delay=0.05, sensor_period=0.04)
    kw = dict(disturbance=d, dt=0.01, seed=7, scheme="sra1")
    a = simulate_sde(PAPER, [[0.7071, 0.7071]], 3.0, **kw)
    b = simulate_sde(PAPER, [[0.7071, 0.7071]], 3.0, **kw)
    c = simulate_sde(PAPER, [[0.7071, 0.7071]], 3.0, index=1, **kw)
    np.testing.assert_array_equal(a.evaders, b.evaders)
    assert np.max(np.abs(a.evaders - c.evaders)) > 1e-4
    assert a.info["scheme"] == "sra1" and a.info["dt"] == 0.01 and a.info["seed"] == 7
    assert a.info["disturbance"] == d.to_dict()


def test_noise_increments_follow_the_documented_stream():
    # circle law, one evader, pursuer fixed in the turning frame: EM is x + f h + σ √h ξ with ξ the stream's
    # normals in the documented order (here no sensor noise, so the evader's normals come first).
    model = hk.model.Model.from_params(CIRCLE)
    dt, sig = 0.01, 0.05
    tr = simulate_sde(CIRCLE, [[0.3, 0.1]], 0.05, disturbance=Disturbance(noise=sig), dt=dt, seed=3,
                      t_eval=np.arange(6) * dt, scheme="euler-maruyama")
    xi = np.random.default_rng(np.random.SeedSequence([3, 0])).standard_normal((5, 1, 1, 2))
    x = np.array([[0.3, 0.1]])
    for k in range(5):
        x = x + dt * model.field(x, 0.3)[0] + sig * math.sqrt(dt) * xi[k, 0]
    np.testing.assert_allclose(tr.positions("uv")[-1], x, rtol=0, atol=1e-12)


def test_collisions_and_escapes_are_reported():
    # the leader between target and pursuer with k1 R > 1: the pursuer's radius shrinks onto it (as in hk.simulate)
    p = hk.HerdingParams(k=1.0, omega=1e-6, R=2.0, k1=5.0)
    det = hk.simulate(p, [[1.8, 0.0], [0.5, 0.5]], 1e-3)
    tr = simulate_sde(p, [[1.8, 0.0], [0.5, 0.5]], 1e-3, disturbance=Disturbance(noise=1e-4), dt=1e-5, seed=1)
    assert tr.status is det.status is hk.Status.COLLIDED
    assert tr.events[0].evader == 0 and tr.events[0].t == pytest.approx(det.events[0].t, rel=0.15)
    assert tr.t[-1] == tr.events[0].t and np.all(np.isfinite(tr.evaders))
    tr = simulate_sde(CIRCLE, [[2.5, 0.5], [0.2, 0.1]], 1.0, disturbance=Disturbance(noise=0.01), dt=0.01, seed=1)
    assert tr.status is hk.Status.ESCAPED and tr.events[0].evader == 0 and tr.events[0].t == 0.0


@pytest.mark.parametrize("kw, words", [
    (dict(dt=0.03), "`t_final` = 1 is not a multiple of `dt`"),
    (dict(dt=0.01, disturbance=Disturbance(noise=0.1, sensor_period=0.015)), "`sensor_period`"),
    (dict(dt=0.01, disturbance=Disturbance(noise=0.1, delay=0.005)), "`delay` = 0.005 is shorter"),
    (dict(dt=0.01, disturbance=Disturbance(noise=0.1, delay=2.0)), "`delay` = 2 is not shorter"),
    (dict(dt=0.01, scheme="milstein"), "`scheme`"),
    (dict(dt=0.01, t_eval=[0.0, 0.005]), "`t_eval` holds 0.005, which is not a multiple"),
])
def test_bad_input_is_one_sentence(kw, words):
    kw.setdefault("disturbance", Disturbance(noise=0.1))
    with pytest.raises(ValueError, match="^" + words.replace("`", ".").replace("(", ".")):
        simulate_sde(PAPER, [[0.5, 0.2]], 1.0, seed=0, **kw)
    with pytest.raises(TypeError, match="`seed` is required"):
        simulate_sde(PAPER, [[0.5, 0.2]], 1.0, dt=0.01, seed=None, disturbance=Disturbance(noise=0.1))


# ------------------------------------------------------------------ method of steps

def test_method_of_steps_on_a_linear_dde_matches_its_polynomial_solution():
    # x' = −a x(t − τ), x(s) = 1 for s ≤ 0: on [0, τ] 1 − a t; on [τ, 2τ] 1 − a t + a²(t − τ)²/2;
    # on [2τ, 3τ] x(2τ) − a(t − 2τ) + a²((t − τ)² − τ²)/2 − a³(t − 2τ)³/6.
    a, tau = 1.3, 0.7

    def exact(t):
        if t <= tau:
            return 1 - a * t
        if t <= 2 * tau:
            return 1 - a * t + a * a * (t - tau) ** 2 / 2
        x2 = 1 - 2 * a * tau + a * a * tau * tau / 2
        return x2 - a * (t - 2 * tau) + a * a * ((t - tau) ** 2 - tau**2) / 2 - a**3 * (t - 2 * tau) ** 3 / 6

    grid = np.linspace(0.0, 3 * tau, 61)
    res = _method_of_steps(lambda t, y, past: -a * past(t - tau), np.array([1.0]), tau, 3 * tau, grid,
                           rtol=1e-12, atol=1e-14)
    assert res.outcome == "done" and len(res.pieces) == 3
    np.testing.assert_allclose(res.y[0], [exact(t) for t in grid], rtol=0, atol=1e-12)


def test_delay_changes_nothing_under_the_circle_law():
    fl = [[0.3, 0.2], [-0.2, 0.4], [0.1, -0.5]]
    a = simulate_delayed(CIRCLE, fl, 30.0, delay=0.7, rtol=1e-12, atol=1e-14)
    b = hk.simulate(CIRCLE, fl, 30.0, rtol=1e-12, atol=1e-14)
    np.testing.assert_allclose(a.evaders, b.evaders, rtol=0, atol=1e-9)
    np.testing.assert_allclose(a.path_length, b.path_length, rtol=0, atol=1e-9)


# ------------------------------------------------------------------ critical delay

def paper_blocks(params, kappa):
    """The leader's delayed linearisation in (r, ψ) from the paper's Appendix B blocks, typed out:
    A = J2 (the field with the pursuer's radius held), B = the coupling through r0 (dR*/dr0 = k1 R*)."""
    k, w, R, k1 = params.k, params.omega, params.R, params.k1
    r = brentq(lambda r: r**3 - (R * math.exp(k1 * (r - kappa))) ** 2 * r + k / w, 1e-6,
               R / math.sqrt(3) * math.exp(k1 * (R / math.sqrt(3) - kappa)) * 0.999)
    Rs = R * math.exp(k1 * (r - kappa))
    c, s = r / Rs, math.sqrt(1 - (r / Rs) ** 2)
    J2 = np.array([[k / (Rs * s) ** 3, k / (Rs * s) ** 2], [-k / (r * Rs * s) ** 2, -2 * k * c / (r * Rs**2 * s**3)]])
    B = np.array([[-k * k1 * c / (Rs**2 * s**3), 0.0], [-2 * k * k1 / (r * Rs**2 * s**2), 0.0]])
    return r, J2, B


def rightmost(A, B, tau, N=24):
    """Max Re of the eigenvalues of the Chebyshev collocation of the DDE's infinitesimal generator on [−τ, 0]
    (Breda, Maset & Vermiglio): nodes θ_j = τ (cos(πj/N) − 1)/2, θ_0 = 0; row 0 is A φ(0) + B φ(−τ)."""
    x = np.cos(np.pi * np.arange(N + 1) / N)
    cc = np.r_[2.0, np.ones(N - 1), 2.0] * (-1.0) ** np.arange(N + 1)
    X = np.tile(x, (N + 1, 1)).T
    D = np.outer(cc, 1 / cc) / (X - X.T + np.eye(N + 1))
    D -= np.diag(D.sum(axis=1))
    D *= 2.0 / tau
    M = np.kron(D, np.eye(2))
    M[:2, :] = 0.0
    M[:2, :2] = A
    M[:2, -2:] = B
    return float(np.max(np.linalg.eigvals(M).real))


@pytest.mark.parametrize("k1, kappa", [(1.0, 1.0), (0.5, 1.0), (2.0, 0.8)])
def test_critical_delay_against_a_pseudospectral_spectrum(k1, kappa):
    p = hk.HerdingParams(k=1.0, omega=2.0, R=2.0, k1=k1)
    cd = critical_delay(p, kappa)
    r, A, B = paper_blocks(p, kappa)
    assert cd.equilibrium.r == pytest.approx(r, rel=1e-9)
    assert rightmost(A, B, 1e-3) < 0  # stable without delay
    tau_spec = brentq(lambda t: rightmost(A, B, t), 0.2 * cd.tau, 3.0 * cd.tau, xtol=1e-10)
    assert cd.tau == pytest.approx(tau_spec, rel=0.01)
    assert rightmost(A, B, 0.98 * cd.tau) < 0 < rightmost(A, B, 1.02 * cd.tau)


def test_critical_delay_circle_law_is_infinite():
    cd = critical_delay(CIRCLE)
    assert cd.tau == math.inf and "every delay" in cd.reason


def test_simulations_decay_below_and_grow_above_the_critical_delay():
    # κ = r_s2 of the circle cubic makes R* = R at the equilibrium, so the leader can start next to it (at r = κ).
    kappa = hk.equilibria(CIRCLE)[0].r
    cd = critical_delay(PAPER, kappa)
    eq = cd.equilibrium
    start = [[kappa * math.cos(eq.psi + 0.02), kappa * math.sin(eq.psi + 0.02)]]
    amp = {}
    for f in (0.6, 1.4):
        tr = simulate_delayed(PAPER, start, 60.0, delay=f * cd.tau, t_eval=np.linspace(0, 60, 1201), rtol=1e-9,
                              atol=1e-12)
        dev = np.abs(tr.positions("rpsi")[:, 0, 1] - eq.psi)
        amp[f] = (dev[:200].max(), dev[-200:].max())
    assert amp[0.6][1] < 0.5 * amp[0.6][0]
    assert amp[1.4][1] > 2.0 * amp[1.4][0]


# ------------------------------------------------------------------ stationary covariance

@pytest.mark.parametrize("scheme", ["sra1", "weak2"])
def test_stationary_covariance_matches_a_long_noisy_run(scheme):
    # circle law: each evader is autonomous, so n evaders are n independent OU-like paths about r_s2.
    sig, n, dt, t_final, burn = 0.01, 24, 0.02, 400.0, 50.0
    eq = hk.equilibria(CIRCLE)[0]
    Sigma = stationary_covariance(CIRCLE, noise=sig)
    # J's eigenvalues are −γ ± iω with γ ≈ 0.063, ω ≈ 2: weakly damped. Euler–Maruyama's |1 + λ dt|² =
    # 1 − 2γ dt + ω² dt² inflates the stationary variance by about 1/(1 − ω² dt/(2γ)) (2.7 at dt = 0.02), so SRA1
    # (|1 + z + z²/2|² = 1 − 2γ dt + O(dt⁴)) and weak2 (the same stability polynomial, three-point increments
    # of the same variance) are the schemes for this check.
    tr = simulate_sde(CIRCLE, np.tile(eq.uv, (n, 1)), t_final, disturbance=Disturbance(noise=sig), dt=dt,
                      scheme=scheme, seed=2, t_eval=np.arange(0.0, t_final + dt / 2, 0.5))
    uv = tr.positions("uv")[tr.t >= burn] - eq.uv
    per = np.stack([np.cov(uv[:, i].T) for i in range(n)])  # independent estimates, one per evader
    est, se = per.mean(axis=0), per.std(axis=0, ddof=1) / math.sqrt(n)
    # statistical tolerance: 4 standard errors (from the spread of the independent per-evader estimates), plus
    # the scheme's O(dt) and the nonlinearity's O(σ²) biases, below 3% of Σ's scale here
    tol = 4.0 * se + 0.03 * np.max(np.abs(Sigma))
    assert np.all(np.abs(est - Sigma) < tol), (est, Sigma, se)
    assert np.all(se < 0.1 * np.max(np.abs(Sigma)))  # the test can tell a wrong Σ (e.g. twice it) apart


def uv_blocks(params, kappa):
    """The lone leader's equilibrium and delayed linearisation x' = A x + B x(t − τ) in the turning frame (u, v),
    typed out: F = (f w + ω v, f v − ω u), w = u − r_p, f = k/d³, d² = w² + v², r_p = R e^{k1 (r0 − κ)}, r0 = |x|.
    A = ∂F/∂x at fixed r0; B = k1 r_p ∂F/∂r_p (x/|x|)ᵀ."""
    from scipy.optimize import fsolve

    k, om, R, k1 = params.k, params.omega, params.R, params.k1

    def F(x):
        u, v = x
        rp = R * math.exp(k1 * (math.hypot(u, v) - kappa))
        f = k / ((u - rp) ** 2 + v**2) ** 1.5
        return [f * (u - rp) + om * v, f * v - om * u]

    r_guess = brentq(lambda r: r**3 - (R * math.exp(k1 * (r - kappa))) ** 2 * r + k / om, 1e-6,
                     R / math.sqrt(3) * math.exp(k1 * (R / math.sqrt(3) - kappa)) * 0.999)
    best = None
    for phi in np.linspace(0, 2 * np.pi, 24, endpoint=False):
        with np.errstate(all="ignore"), warnings.catch_warnings():
            warnings.simplefilter("ignore")
            x = fsolve(F, [r_guess * math.cos(phi), r_guess * math.sin(phi)], xtol=1e-13)
        if np.linalg.norm(F(x)) < 1e-12 and abs(math.hypot(*x) - r_guess) < 1e-8:
            best = x
            break
    u, v = best
    r0 = math.hypot(u, v)
    rp = R * math.exp(k1 * (r0 - kappa))
    w = u - rp
    d2 = w * w + v * v
    f, g = k / d2**1.5, 3 * k / d2**2.5
    A = np.array([[f - g * w * w, -g * w * v + om], [-g * w * v - om, f - g * v * v]])
    dF_drp = np.array([-(f - g * w * w), g * w * v])
    B = np.outer(k1 * rp * dF_drp, best / r0)
    return best, A, B


def test_critical_delay_solves_the_characteristic_equation():
    # det(iω I − A − B e^{−iωτ}) = 0 at (τ_c, ω_c), with A, B from the Jacobian typed out in (u, v)
    for p, kappa in ((PAPER, 1.0), (hk.HerdingParams(k=1.0, omega=2.0, R=2.0, k1=2.0), 0.8)):
        cd = critical_delay(p, kappa)
        x, A, B = uv_blocks(p, kappa)
        np.testing.assert_allclose(cd.equilibrium.uv, x, atol=1e-10)
        lam = 1j * cd.omega
        res = np.linalg.det(lam * np.eye(2) - A - B * np.exp(-lam * cd.tau))
        scale = abs(np.linalg.det(lam * np.eye(2) - A)) + abs(np.linalg.det(B))
        assert abs(res) < 1e-8 * scale, (res, scale)
        # and not at a delay 1% off: the residual is a real test of τ_c
        off = np.linalg.det(lam * np.eye(2) - A - B * np.exp(-lam * 1.01 * cd.tau))
        assert abs(off) > 1e-4 * scale


def test_stationary_covariance_solves_the_lyapunov_equation():
    from scipy.linalg import solve_continuous_lyapunov

    for p, kappa in ((CIRCLE, None), (PAPER, 1.0)):
        # circle law: r_p = R, so B = 0 and J = A at r_s2; spiral law: J = A + B (no delay)
        _, A, B = uv_blocks(p, hk.equilibria(CIRCLE)[0].r if kappa is None else kappa)
        J = A + B
        S = stationary_covariance(p, kappa, noise=0.1)
        # herdkit's J is by central differences (relative error ~1e-10): tolerances 1e-8 of the scale
        np.testing.assert_allclose(J @ S + S @ J.T, -0.01 * np.eye(2), atol=1e-10)
        np.testing.assert_allclose(S, solve_continuous_lyapunov(J, -0.01 * np.eye(2)), rtol=1e-7,
                                   atol=1e-8 * np.max(np.abs(S)))


# ------------------------------------------------------------------ command line

def cli(capsys, *argv):
    from herdkit.cli import main

    code = main(["simulate", "--no-progress", *argv])
    out, err = capsys.readouterr()
    return code, out, err


def test_cli_noisy_run_json_carries_disturbance_scheme_dt_seed(capsys):
    code, out, _ = cli(capsys, "--noise", "0.01", "--sensor-noise", "0.005", "--delay", "0.05", "--seed", "4",
                       "--t-final", "2", "--dt", "0.01", "--scheme", "sra1", "--samples", "21", "--json")
    assert code == 0
    d = json.loads(out)
    assert d["disturbance"] == {"noise": 0.01, "sensor_noise": 0.005, "delay": 0.05, "sensor_period": None}
    assert (d["scheme"], d["dt"], d["seed"]) == ("sra1", 0.01, 4)
    direct = simulate_sde(PAPER, [[0.7071, 0.7071], [-0.3535, 0.3535]], 2.0, dt=0.01, scheme="sra1", seed=4,
                          disturbance=Disturbance(0.01, 0.005, 0.05), t_eval=np.linspace(0, 2, 21))
    assert d["final_radii"] == pytest.approx(direct.final_radii.tolist(), rel=1e-12)


@pytest.mark.parametrize("argv, words", [
    (("--noise", "0.1"), "needs `--seed N`"),
    (("--noise", "-0.1", "--seed", "1"), "--noise: expected zero or a positive number"),
    (("--delay", "-1"), "--delay: expected zero or a positive number"),
    (("--delay", "60"), "`--delay` = 60 is not shorter than `--t-final` = 60"),
    (("--seed", "1"), "`--seed` only applies"),
    (("--delay", "0.1", "--method", "nonsense"), "takes no --method; drop it"),
    (("--delay", "0.1", "--method", "nonsense", "--stop-on-escape", "--max-steps", "5"),
     "takes no --method, --stop-on-escape, --max-steps; drop them"),
    (("--delay", "0.1", "--max-steps", "5"), "takes no --max-steps"),
])
def test_cli_refusals_are_one_sentence_exit_2(capsys, argv, words):
    try:
        code, _, err = cli(capsys, *argv)
    except SystemExit as exc:  # argparse's own refusals
        code, err = exc.code, capsys.readouterr().err
    assert code == 2 and words in err and err.count("\n") == 1 and "Traceback" not in err


def test_drift_not_finite_at_the_start_keeps_the_start_and_fails(capsys, tmp_path):
    # σ_r = 1e300: the measured r0 at t = 0 is ~1e300, so R e^(k1 (r0 − κ)) = inf before the first step
    start = np.array([[0.7071, 0.7071], [-0.3535, 0.3535]])
    tr = simulate_sde(PAPER, start, 1.0, disturbance=Disturbance(sensor_noise=1e300), dt=0.01, seed=1)
    assert tr.status is hk.Status.FAILED and "not finite at t = 0" in tr.message
    assert tr.t.tolist() == [0.0] and np.array_equal(tr.evaders[0], start)
    out = tmp_path / "x.npz"
    code, text, err = cli(capsys, "--sensor-noise", "1e300", "--seed", "1", "--t-final", "1", "--json")
    assert code == 1 and "Traceback" not in err and "internal error" not in err
    d = json.loads(text)
    assert d["status"] == "failed" and d["t_end"] == 0.0 and d["final_pursuer_radius"] is None
    code, text, err = cli(capsys, "--sensor-noise", "1e300", "--seed", "1", "--t-final", "1", "--out", str(out))
    assert code == 1 and "not finite at t = 0" in text and "internal error" not in err
    back = hk.Trajectory.load(out)
    assert back.status is hk.Status.FAILED and back.t.tolist() == [0.0]


def test_step_budget_ends_with_max_steps_and_keeps_the_samples(capsys):
    kw = dict(disturbance=Disturbance(noise=0.05), dt=0.01, seed=3, t_eval=np.arange(51) * 0.02)
    tr = simulate_sde(CIRCLE, [[0.3, 0.1]], 1.0, max_steps=7, **kw)
    assert tr.status is hk.Status.MAX_STEPS and "max_steps = 7 ran out at t = 0.07" in tr.message
    np.testing.assert_allclose(tr.t, [0.0, 0.02, 0.04, 0.06, 0.07], rtol=0, atol=1e-15)  # 7 steps of 0.01
    full = simulate_sde(CIRCLE, [[0.3, 0.1]], 1.0, **kw)
    assert full.status is hk.Status.COMPLETED and full.info["max_steps"] == 10_000_000
    np.testing.assert_array_equal(tr.evaders[:4], full.evaders[:4])  # the same stream up to the budget
    code, out, _ = cli(capsys, "--noise", "0.05", "--seed", "1", "--t-final", "1", "--max-steps", "5", "--json")
    d = json.loads(out)
    assert code == 1 and d["status"] == "max_steps" and d["t_end"] == pytest.approx(0.05, abs=1e-15)


def test_working_memory_is_refused_up_front(monkeypatch):
    import herdkit.stochastic as S

    # sensor noise draws one normal per step of the whole run: 8 (10⁷ + 2) bytes = 0.0745 GiB at t_final/dt = 10⁷
    monkeypatch.setattr(S, "MAX_MEMORY", 64 * 1024**2)
    with pytest.raises(ValueError, match=r"about 0\.07\d+ GiB \(1e\+07 sensor-noise samples.*more than 0\.0625 GiB"):
        simulate_sde(PAPER, [[0.5, 0.2]], 10.0, disturbance=Disturbance(sensor_noise=0.1), dt=1e-6, seed=0)
