"""Right-hand sides of the herding model in the paper's frames, for the paper's parameters or any model.

Every formula lives in :mod:`herdkit.model` (:class:`~herdkit.model.Model` and its
scalar formulas); this module keeps the functions of the paper's frames with the
signature ``(state, params, kappa, leader)``, where ``params`` is a
:class:`~herdkit.params.HerdingParams` (the paper's model) or a Model:

* :func:`rhs_uv` — the frame turning with the pursuer (eq. (6), time-invariant);
* :func:`rhs_xy` — the inertial frame (eq. (4) in Cartesian form);
* :func:`rhs_rpsi` — polar coordinates of the turning frame (eq. (5)).

The leader is the evader whose radius feeds the pursuer back (the paper's evader 0,
the initially farthest); a model with the farthest-now feedback takes the largest
radius instead.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .model import HerdingParams, Model, as_model

__all__ = [
    "pursuer_radius",
    "pursuer_xy",
    "rhs_uv",
    "rhs_xy",
    "rhs_rpsi",
    "radial_velocity",
    "pursuer_velocity_xy",
]

Array = NDArray[np.float64]
Params = HerdingParams | Model

def _without_limit(model: Model, what: str) -> None:
    if model.pursuer.speed_limit is not None:
        raise ValueError(f"{what} takes the pursuer's angle as omega*t, which a speed limit breaks; use "
                         f"Model.field_xy with the pursuer's angle instead.")


def pursuer_radius(r0: ArrayLike, params: Params, kappa: float) -> Array:
    """Pursuer radius R e^{k1 (r0 − κ)} for feedback radius r0 (Lemma 3 at equilibrium)."""
    return as_model(params).pursuer_radius(r0, kappa)


def pursuer_xy(t: ArrayLike, r0: ArrayLike, params: Params, kappa: float) -> Array:
    """Inertial pursuer position at time(s) t given the feedback radius r0 at those times (θ = ωt)."""
    model = as_model(params)
    _without_limit(model, "pursuer_xy")
    t = np.asarray(t, dtype=float)
    rp = model.pursuer_radius(r0, kappa)
    return np.stack([rp * np.cos(model.omega * t), rp * np.sin(model.omega * t)], axis=-1)


def rhs_uv(uv: ArrayLike, params: Params, kappa: float, leader: int = 0) -> Array:
    """Velocities in the frame turning with the pursuer for flocks of shape (..., n, 2) (eq. (6)).

    Leading dimensions are independent flocks.
    """
    return as_model(params).rhs_uv(uv, kappa, leader)


def rhs_xy(t: float, xy: ArrayLike, params: Params, kappa: float, leader: int = 0) -> Array:
    """Inertial-frame velocities at time t, pursuer at angle ωt (eq. (4) in Cartesian form)."""
    model = as_model(params)
    _without_limit(model, "rhs_xy")
    return model.rhs_xy(xy, model.omega * np.asarray(t, dtype=float), kappa, leader)


def rhs_rpsi(rpsi: ArrayLike, params: Params, kappa: float, leader: int = 0) -> Array:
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


def pursuer_velocity_xy(t: ArrayLike, uv: ArrayLike, params: Params, kappa: float, leader: int = 0) -> Array:
    """Inertial pursuer velocity ṗ for flock states ``uv`` of shape (..., n, 2) at times t (θ = ωt).

    ṗ = ṙ_p (cos θ, sin θ) + r_p θ̇ (−sin θ, cos θ).
    """
    model = as_model(params)
    _without_limit(model, "pursuer_velocity_xy")
    _, rp, rp_dot, rate = model.field(uv, kappa, leader)
    theta = model.omega * np.asarray(t, dtype=float)
    c, s = np.cos(theta), np.sin(theta)
    return np.stack([rp_dot * c - rp * rate * s, rp_dot * s + rp * rate * c], axis=-1)
