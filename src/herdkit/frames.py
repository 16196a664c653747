"""Coordinate frames of the paper (Section 2.3).

* ``xy``: the inertial Cartesian frame centred at the target; the pursuer starts on
  the positive x-axis.
* ``polar``: (r, φ) with x = r cos φ, y = r sin φ.
* ``uv``: the frame turning with the pursuer, whose u-axis passes through it; (u, v) =
  rotation of (x, y) by −θ, with θ = ωt the pursuer's angle (a model with a speed limit
  circles slower: give its angle θ(t) with ``angle=``).
* ``rpsi``: (r, ψ), the polar version of ``uv``; ψ = φ − θ.

Every function takes arrays of points of shape (..., 2); times broadcast against the
leading dimensions (a trajectory of shape (T, n, 2) takes times of shape (T, 1)).
Angles are reported in (−π, π].
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

__all__ = [
    "FRAMES",
    "wrap_angle",
    "xy_to_polar",
    "polar_to_xy",
    "xy_to_uv",
    "uv_to_xy",
    "convert",
]

FRAMES = ("xy", "polar", "uv", "rpsi")

Array = NDArray[np.float64]


def wrap_angle(angle: ArrayLike) -> Array:
    """Map angles to (−π, π]."""
    a = np.asarray(angle, dtype=float)
    return np.pi - np.mod(np.pi - a, 2.0 * np.pi)


def _points(p: ArrayLike) -> Array:
    arr = np.asarray(p, dtype=float)
    if arr.shape[-1:] != (2,):
        raise ValueError(f"points must have shape (..., 2), got shape {arr.shape}.")
    return arr


def xy_to_polar(xy: ArrayLike) -> Array:
    """(x, y) → (r, φ) with φ in (−π, π]."""
    p = _points(xy)
    r = np.hypot(p[..., 0], p[..., 1])
    phi = wrap_angle(np.arctan2(p[..., 1], p[..., 0]))
    return np.stack([r, phi], axis=-1)


def polar_to_xy(rphi: ArrayLike) -> Array:
    """(r, φ) → (x, y)."""
    p = _points(rphi)
    r, phi = p[..., 0], p[..., 1]
    return np.stack([r * np.cos(phi), r * np.sin(phi)], axis=-1)


def _rotate(p: Array, angle: Array) -> Array:
    c, s = np.cos(angle), np.sin(angle)
    x, y = p[..., 0], p[..., 1]
    return np.stack([c * x - s * y, s * x + c * y], axis=-1)


def _times(t: ArrayLike) -> Array:
    tt = np.asarray(t, dtype=float)
    if not np.all(np.isfinite(tt)):
        raise ValueError("all times `t` must be finite.")
    return tt


def xy_to_uv(xy: ArrayLike, t: ArrayLike, omega: float) -> Array:
    """Inertial (x, y) at time t → rotating (u, v): a rotation by −ωt."""
    return _rotate(_points(xy), -omega * _times(t))


def uv_to_xy(uv: ArrayLike, t: ArrayLike, omega: float) -> Array:
    """Rotating (u, v) at time t → inertial (x, y): a rotation by +ωt."""
    return _rotate(_points(uv), omega * _times(t))


def convert(points: ArrayLike, src: str, dst: str, t: ArrayLike = 0.0, omega: float | None = None, *,
            angle: ArrayLike | None = None) -> Array:
    """Convert points between any two of the frames ``xy``, ``polar``, ``uv``, ``rpsi``.

    Crossing between the inertial frames (``xy``, ``polar``) and the rotating ones
    (``uv``, ``rpsi``) needs the frame's angle: ``angle`` (θ, broadcast like ``t``), or
    ``t`` and ``omega`` for θ = ωt.
    """
    if angle is not None:
        t, omega = np.asarray(angle, dtype=float), 1.0
    for name, frame in (("src", src), ("dst", dst)):
        if frame not in FRAMES:
            raise ValueError(f"`{name}` must be one of {', '.join(FRAMES)}, got {frame!r}.")
    p = _points(points)
    if src == dst:
        return p.copy()
    rotating = {"uv", "rpsi"}
    crosses = (src in rotating) != (dst in rotating)
    if crosses and omega is None:
        raise ValueError(f"converting {src} to {dst} needs the pursuer's angular velocity `omega`.")
    # Go through Cartesian coordinates of the source family.
    cart = polar_to_xy(p) if src in ("polar", "rpsi") else p
    if crosses:
        cart = xy_to_uv(cart, t, omega) if src in ("xy", "polar") else uv_to_xy(cart, t, omega)
    return xy_to_polar(cart) if dst in ("polar", "rpsi") else cart
