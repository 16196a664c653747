"""The formulas of every herding model, written once in scalar arithmetic.

Each function here uses only arithmetic and ``numpy`` ufuncs on its arguments (and
calls no other function of this module, so each compiles on its own), so it
works element-wise on NumPy arrays (the reference path, the theory) and compiles
unchanged under Numba (the engine). Nothing else in herdkit types a formula of the
model: the evader laws, the pursuer's radius and circling rate, the rotating-frame
velocity and the evader–evader repulsion are all here.

Evader laws (the speed s(d) at distance d from the pursuer, directed away from it):

* ``LAW_INVERSE_POWER``: s(d) = k / d^p (p = 2 is the paper's law, eq. (1));
* ``LAW_EXPONENTIAL``:   s(d) = k · exp(−d / ℓ);
* ``LAW_SATURATED``:     s(d) = v_max · tanh(k / (v_max · d^p)) (a top speed v_max).

A law is passed as ``(law, a, b, c)``: its code and up to three parameters in the order
above (inverse power: a = k, b = p; exponential: a = k, b = ℓ; saturated: a = k, b = p,
c = v_max).
"""

from __future__ import annotations

import numpy as np

__all__ = [
    "LAW_INVERSE_POWER",
    "LAW_EXPONENTIAL",
    "LAW_SATURATED",
    "LAW_CUSTOM",
    "FEEDBACK_INITIAL_FARTHEST",
    "FEEDBACK_FARTHEST",
    "speed",
    "speed_over_distance",
    "pursuer_radius",
    "circling_rate",
    "radial_rate",
    "uv_velocity",
    "repulsion_over_distance",
]

LAW_INVERSE_POWER = 0
LAW_EXPONENTIAL = 1
LAW_SATURATED = 2
LAW_CUSTOM = 3
"""A user's law: compiled from its own function, not from these formulas."""

FEEDBACK_INITIAL_FARTHEST = 0
"""r0(t) is the radius of the evader that was farthest at t = 0 (the paper's leader)."""
FEEDBACK_FARTHEST = 1
"""r0(t) = max_i r_i(t), the radius of whichever evader is farthest now."""


def speed(law, a, b, c, d):
    """s(d) of a built-in law (see the module docstring)."""
    if law == LAW_INVERSE_POWER:
        return a / d**b
    if law == LAW_EXPONENTIAL:
        return a * np.exp(-d / b)
    return c * np.tanh(a / (c * d**b))


def speed_over_distance(law, a, b, c, d2):
    """s(d) / d from d² = |x_e − x_p|²: the factor of (x_e − x_p) in the evader's velocity."""
    if law == LAW_INVERSE_POWER:  # a d^-(p+1): exact products for p = 1, 2, 3, 4, a power otherwise
        if b == 2.0:
            return a / (d2 * np.sqrt(d2))
        if b == 1.0:
            return a / d2
        if b == 3.0:
            return a / (d2 * d2)
        if b == 4.0:
            return a / (d2 * d2 * np.sqrt(d2))
        return a * d2 ** (-0.5 * (b + 1.0))
    d = np.sqrt(d2)
    if law == LAW_EXPONENTIAL:
        return a * np.exp(-d / b) / d
    return c * np.tanh(a / (c * d**b)) / d


def pursuer_radius(r0, R, k1, kappa):
    """R e^{k1 (r0 − κ)} (paper eq. (3)); R for the circle law k1 = 0."""
    return R * np.exp(k1 * (r0 - kappa))


def circling_rate(rp, rp_dot, omega, limit):
    """The pursuer's angular velocity θ̇: ω, or slower where the speed limit binds.

    The pursuer's speed is √(ṙ_p² + r_p² θ̇²). With a limit v (``limit``, ∞ for none)
    the radius keeps following its law exactly and the circling slows to
    θ̇ = min(ω, √(max(v² − ṙ_p², 0)) / r_p); where the radial rate alone exceeds v the
    pursuer stops circling (θ̇ = 0) and its speed is |ṙ_p|.
    """
    return np.minimum(omega, np.sqrt(np.maximum(limit * limit - rp_dot * rp_dot, 0.0)) / rp)


def radial_rate(u, v, rp, f):
    """ṙ of an evader at (u, v) with the pursuer at (r_p, 0) and f = s(d)/d.

    ṙ = (u u̇ + v v̇)/r and the frame's rotation has no radial part, so
    ṙ = f (u (u − r_p) + v²) / r, whatever the frame's rate.
    """
    r = np.hypot(u, v)  # not sqrt(u² + v²), which underflows to 0 for radii below 1e-154
    return f * (u * (u - rp) + v * v) / r


def uv_velocity(u, v, rp, f, rate):
    """Velocity in the frame rotating with the pursuer (pursuer at (r_p, 0), frame rate θ̇ = ``rate``).

    u̇ = f (u − r_p) + θ̇ v,   v̇ = f v − θ̇ u,   f = s(d)/d  (paper eq. (6) for f = k/d³, θ̇ = ω).
    """
    return f * (u - rp) + rate * v, f * v - rate * u


def repulsion_over_distance(k_e, q, cutoff, d2):
    """k_e (d^-q − c^-q) / d for d < c = cutoff, else 0: the factor of (x_i − x_j) in evader i's velocity from j.

    The speed k_e/d^q, shifted by its value at the cut-off so that it falls continuously to
    0 there (the shifted-force cut-off of N-body codes). Unshifted, the speed would jump
    from k_e/c^q to 0 at the cut-off, and evaders that the herding presses together would
    chatter on it, which no adaptive integrator resolves.
    """
    inside = d2 < cutoff * cutoff  # a bool: 0 or 1 in the product (arrays and compiled scalars alike)
    d2s = np.maximum(d2, 1e-300)
    if q == 2.0:  # d^-q: exact products for q = 1, 2, 3, 4 (a power costs more than the rest of the pair)
        dq = 1.0 / d2s
    elif q == 1.0:
        dq = 1.0 / np.sqrt(d2s)
    elif q == 3.0:
        dq = 1.0 / (d2s * np.sqrt(d2s))
    elif q == 4.0:
        dq = 1.0 / (d2s * d2s)
    else:
        dq = d2s ** (-0.5 * q)
    return inside * (k_e * (dq - cutoff ** (-q)) / np.sqrt(d2s))
