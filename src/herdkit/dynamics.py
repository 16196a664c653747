"""Right-hand sides of the herding model: one source of truth.

The model (paper eqs. (1), (3)): evader i at position e_i flees the pursuer p with

    ė_i = k (e_i − p) / |e_i − p|³,

and the pursuer moves on p(t) = R e^{k1 (r0(t) − κ)} (cos ωt, sin ωt), where r0 is the
radius of the *leader*, the evader that was farthest from the target at t = 0 (the
paper's evader 0). There is no force between evaders, so every follower is driven
by the leader alone and the leader is driven by nobody (the paper's independence
remark after Section 3's first paragraph).

Two kernels below carry all the physics and use only scalar arithmetic, so they
work on NumPy arrays here and compile unchanged under Numba in the fast engine:

* :func:`pursuer_radius_kernel` — R e^{k1 (r0 − κ)};
* :func:`uv_velocity_kernel` — the rotating-frame velocity (eq. (6)).

Every other right-hand side (inertial xy, eq. (4); polar (r, ψ), eq. (5)) is built
from them by exact frame changes, so the frames cannot drift apart.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .params import HerdingParams

__all__ = [
    "pursuer_radius_kernel",
    "uv_velocity_kernel",
    "pursuer_radius",
    "pursuer_xy",
    "rhs_uv",
    "rhs_xy",
    "rhs_rpsi",
    "radial_velocity",
    "pursuer_velocity_xy",
]

Array = NDArray[np.float64]


def pursuer_radius_kernel(r0, R, k1, kappa):
    """Pursuer radius R e^{k1 (r0 − κ)} (eq. (3)); equals R for the circle law k1 = 0."""
    return R * np.exp(k1 * (r0 - kappa))


def uv_velocity_kernel(u, v, rp, k, omega):
    """Velocity of an evader at (u, v) in the rotating frame, pursuer at (rp, 0) (eq. (6)).

    u̇ = k (u − rp) / h + ω v,   v̇ = k v / h − ω u,   h = ((u − rp)² + v²)^{3/2}.
    """
    du = u - rp
    d2 = du * du + v * v
    f = k / (d2 * np.sqrt(d2))
    return f * du + omega * v, f * v - omega * u


def pursuer_radius(r0: ArrayLike, params: HerdingParams, kappa: float) -> Array:
    """Pursuer radius R e^{k1 (r0 − κ)} for leader radius r0 (Lemma 4 at equilibrium)."""
    return pursuer_radius_kernel(np.asarray(r0, dtype=float), params.R, params.k1, kappa)


def pursuer_xy(t: ArrayLike, r0: ArrayLike, params: HerdingParams, kappa: float) -> Array:
    """Inertial pursuer position at time(s) t given the leader radius r0 at those times."""
    t = np.asarray(t, dtype=float)
    rp = pursuer_radius(r0, params, kappa)
    return np.stack([rp * np.cos(params.omega * t), rp * np.sin(params.omega * t)], axis=-1)


def rhs_uv(uv: ArrayLike, params: HerdingParams, kappa: float, leader: int = 0) -> Array:
    """Time-invariant rotating-frame right-hand side for a flock of shape (..., n, 2).

    ``leader`` is the index of the initially farthest evader, whose radius sets the
    pursuer radius. Leading dimensions are independent flocks.
    """
    w = np.asarray(uv, dtype=float)
    u, v = w[..., 0], w[..., 1]
    r0 = np.hypot(u[..., leader], v[..., leader])
    # far away d² may overflow to inf and the repulsion to 0, which is its limit: no warning
    with np.errstate(over="ignore"):
        rp = pursuer_radius_kernel(r0, params.R, params.k1, kappa)[..., None]
        du, dv = uv_velocity_kernel(u, v, rp, params.k, params.omega)
    return np.stack([du, dv], axis=-1)


def _rotation(angle: Array) -> tuple[Array, Array]:
    return np.cos(angle), np.sin(angle)


def rhs_xy(t: float, xy: ArrayLike, params: HerdingParams, kappa: float, leader: int = 0) -> Array:
    """Inertial-frame right-hand side at time t (eq. (4) in Cartesian form).

    Obtained from :func:`rhs_uv` by the frame change: with (u, v) = Rot(−ωt)(x, y),
    (ẋ, ẏ) = Rot(ωt) [(u̇, v̇) + ω (−v, u)].
    """
    p = np.asarray(xy, dtype=float)
    c, s = _rotation(-params.omega * t)
    u = c * p[..., 0] - s * p[..., 1]
    v = s * p[..., 0] + c * p[..., 1]
    duv = rhs_uv(np.stack([u, v], axis=-1), params, kappa, leader)
    a = duv[..., 0] - params.omega * v
    b = duv[..., 1] + params.omega * u
    return np.stack([c * a + s * b, -s * a + c * b], axis=-1)


def rhs_rpsi(rpsi: ArrayLike, params: HerdingParams, kappa: float, leader: int = 0) -> Array:
    """Polar rotating-frame right-hand side (ṙ, ψ̇) for points (r, ψ) (eq. (5)).

    Computed from :func:`rhs_uv` by the chain rule ṙ = (u u̇ + v v̇)/r,
    ψ̇ = (u v̇ − v u̇)/r²; undefined at r = 0.
    """
    p = np.asarray(rpsi, dtype=float)
    r, psi = p[..., 0], p[..., 1]
    u, v = r * np.cos(psi), r * np.sin(psi)
    duv = rhs_uv(np.stack([u, v], axis=-1), params, kappa, leader)
    rdot = (u * duv[..., 0] + v * duv[..., 1]) / r
    psidot = (u * duv[..., 1] - v * duv[..., 0]) / (r * r)
    return np.stack([rdot, psidot], axis=-1)


def radial_velocity(uv: ArrayLike, duv: ArrayLike) -> Array:
    """ṙ = (u u̇ + v v̇) / r for points and their velocities (same in every frame).

    At r = 0 the radius is not differentiable; the right derivative |ẇ| is returned.
    """
    w = np.asarray(uv, dtype=float)
    d = np.asarray(duv, dtype=float)
    r = np.hypot(w[..., 0], w[..., 1])
    dot = w[..., 0] * d[..., 0] + w[..., 1] * d[..., 1]
    speed = np.hypot(d[..., 0], d[..., 1])
    safe_r = np.where(r > 0.0, r, 1.0)
    return np.where(r > 0.0, dot / safe_r, speed)


def pursuer_velocity_xy(t: ArrayLike, uv: ArrayLike, params: HerdingParams, kappa: float, leader: int = 0) -> Array:
    """Inertial pursuer velocity ṗ for flock states ``uv`` of shape (..., n, 2) at times t.

    ṗ = Ṙp (cos ωt, sin ωt) + Rp ω (−sin ωt, cos ωt), with Ṙp = k1 Rp ṙ0.
    """
    w = np.asarray(uv, dtype=float)
    t = np.asarray(t, dtype=float)
    duv = rhs_uv(w, params, kappa, leader)
    lead = w[..., leader, :]
    r0 = np.hypot(lead[..., 0], lead[..., 1])
    rp = pursuer_radius(r0, params, kappa)
    rp_dot = params.k1 * rp * radial_velocity(lead, duv[..., leader, :])
    c, s = np.cos(params.omega * t), np.sin(params.omega * t)
    return np.stack([rp_dot * c - rp * params.omega * s, rp_dot * s + rp * params.omega * c], axis=-1)
