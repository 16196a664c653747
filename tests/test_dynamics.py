"""The right-hand sides against the paper's equations typed out independently."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import herdkit as hk
from herdkit import dynamics, frames

params_st = st.builds(
    hk.HerdingParams,
    k=st.floats(0.1, 5),
    omega=st.floats(0.1, 10),
    R=st.floats(0.5, 5),
    k1=st.one_of(st.just(0.0), st.floats(0.01, 2)),
)


def flock_st(n=3):
    """Points at radius 0.05..0.9 (in units of R), any angle."""
    polar = st.tuples(st.floats(0.05, 0.9), st.floats(-np.pi, np.pi))
    return st.lists(polar, min_size=n, max_size=n).map(lambda rows: frames.polar_to_xy(np.array(rows)))


def paper_eq1_xy(t, xy, p, kappa, leader):
    """Eq. (1) with the pursuer of eq. (3), in xy."""
    r0 = np.hypot(*xy[leader])
    rp = p.R * np.exp(p.k1 * (r0 - kappa))
    pursuer = rp * np.array([np.cos(p.omega * t), np.sin(p.omega * t)])
    d = xy - pursuer
    return p.k * d / np.linalg.norm(d, axis=1, keepdims=True) ** 3


def paper_eq6_rpsi(rpsi, p, kappa, leader):
    r, psi = rpsi[:, 0], rpsi[:, 1]
    rp = p.R * np.exp(p.k1 * (r[leader] - kappa))
    D = r**2 + rp**2 - 2 * r * rp * np.cos(psi)
    rdot = p.k * (r - rp * np.cos(psi)) / D**1.5
    psidot = p.k * rp * np.sin(psi) / (r * D**1.5) - p.omega
    return np.stack([rdot, psidot], -1)


def paper_eq7_uv(uv, p, kappa, leader):
    u, v = uv[:, 0], uv[:, 1]
    rp = p.R * np.exp(p.k1 * (np.hypot(u[leader], v[leader]) - kappa))
    h = ((u - rp) ** 2 + v**2) ** 1.5
    return np.stack([p.k * (u - rp) / h + p.omega * v, p.k * v / h - p.omega * u], -1)


@settings(max_examples=50, deadline=None)
@given(p=params_st, flock=flock_st(), t=st.floats(0, 20))
def test_rhs_match_paper_equations(p, flock, t):
    flock = flock * p.R  # inside the pursuer's circle, away from it and from the target
    kappa, leader = hk.kappa_of(flock), hk.leader_of(flock)
    np.testing.assert_allclose(
        dynamics.rhs_uv(flock, p, kappa, leader), paper_eq7_uv(flock, p, kappa, leader), rtol=1e-12, atol=1e-12
    )
    xy = frames.uv_to_xy(flock, t, p.omega)
    np.testing.assert_allclose(
        dynamics.rhs_xy(t, xy, p, kappa, leader), paper_eq1_xy(t, xy, p, kappa, leader), rtol=1e-10, atol=1e-10
    )
    rpsi = frames.xy_to_polar(flock)
    np.testing.assert_allclose(
        dynamics.rhs_rpsi(rpsi, p, kappa, leader), paper_eq6_rpsi(rpsi, p, kappa, leader), rtol=1e-9, atol=1e-9
    )


def test_circle_law_pursuer_radius_is_R():
    p = hk.HerdingParams(1, 2, 1.5, 0.0)
    assert dynamics.pursuer_radius(np.array([0.1, 3.0]), p, kappa=0.7).tolist() == [1.5, 1.5]


def test_pursuer_velocity_matches_finite_difference():
    p = hk.HerdingParams(k=1.0, omega=2.0, R=2.0, k1=1.0)
    uv = np.array([[0.7, 0.2], [-0.3, 0.1]])
    kappa, t, h = hk.kappa_of(uv), 0.3, 1e-5
    vel = dynamics.rhs_uv(uv, p, kappa)

    def pursuer_at(dt):
        w = uv + dt * vel  # leader radius to first order; the O(dt²) error cancels in the central difference
        return dynamics.pursuer_xy(t + dt, np.hypot(*w[0]), p, kappa)

    fd = (pursuer_at(h) - pursuer_at(-h)) / (2 * h)
    np.testing.assert_allclose(dynamics.pursuer_velocity_xy(t, uv, p, kappa), fd, rtol=1e-6)


def test_radial_velocity_at_origin_is_right_derivative():
    assert dynamics.radial_velocity(np.array([0.0, 0.0]), np.array([3.0, 4.0])) == pytest.approx(5.0)
