"""Accurate reference simulation on SciPy's ``solve_ivp``.

This is the path every faster one is checked against: tight default tolerances, an
explicit high-order method (DOP853), exact event location for collisions and escapes.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import ArrayLike
from scipy.integrate import solve_ivp

from . import frames
from ._validate import positive as _positive
from .dynamics import pursuer_radius, pursuer_xy, radial_velocity, rhs_uv, rhs_xy
from .params import HerdingParams, as_flock, kappa_of, leader_of
from .trajectory import Event, Status, Trajectory

__all__ = ["simulate", "DEFAULT_SAMPLES", "escape_bound", "default_collision_distance"]

DEFAULT_SAMPLES = 1001
"""Number of uniform output samples on [0, t_final] when ``t_eval`` is not given."""

_METHODS = ("DOP853", "RK45", "RK23", "Radau", "BDF", "LSODA")


def default_collision_distance(params: HerdingParams) -> float:
    """10⁻³ · R: closer than this to the pursuer an evader has collided (the model is singular there).

    The approach to a collision is a finite-time singularity (d³ ∝ t* − t), so much
    smaller distances fall below the time resolution of double precision. The
    reference path and the engine share this default.
    """
    return 1e-3 * params.R


def escape_bound(params: HerdingParams, evaders: ArrayLike, escape_radius: float | None = None) -> tuple[float, str]:
    """The radius beyond which an evader counts as escaped, and the rule behind it.

    * Circle law (k1 = 0): R. An evader with r ≥ R (not at the pursuer) has
      ṙ = k (r − R cos ψ)/d³ > 0, so its radius grows for ever: a proof, rule
      ``"outside-circle"``. ``escape_radius`` is not used.
    * Spiral law (k1 > 0): no such proof exists (the pursuer radius follows the
      leader outwards), so an evader is declared escaped at the documented bound
      ``escape_radius``, by default 10 · max(R, max_i r_i(0)); rule ``"escape-radius"``.
    """
    flock = as_flock(evaders)
    r_max = float(np.max(np.hypot(flock[:, 0], flock[:, 1])))
    if params.is_circle_law:
        return params.R, "outside-circle"
    if escape_radius is None:
        bound = 10.0 * max(params.R, r_max)
    else:
        bound = _positive("escape_radius", escape_radius)
        if bound <= r_max:
            raise ValueError(
                f"`escape_radius` must exceed the initial radius of every evader ({r_max:g}), got {bound:g}."
            )
    if params.k1 * (bound - r_max) + math.log(params.R) > 700.0:
        raise ValueError(
            f"`escape_radius` = {bound:g} would make the pursuer radius R e^(k1 (r0 - kappa)) overflow; "
            "give a smaller escape_radius."
        )
    return bound, "escape-radius"


def simulate(
    params: HerdingParams,
    evaders: ArrayLike,
    t_final: float,
    *,
    frame: str = "uv",
    t_eval: ArrayLike | None = None,
    rtol: float = 1e-10,
    atol: float = 1e-12,
    method: str = "DOP853",
    collision_distance: float | None = None,
    escape_radius: float | None = None,
    stop_on_escape: bool = False,
    max_step: float = np.inf,
) -> Trajectory:
    """Simulate n evaders herded by one pursuer (paper eqs. (1), (3)).

    Parameters
    ----------
    params : HerdingParams
        The law; ``params.k1 == 0`` is the circle law.
    evaders : array_like, shape (n, 2)
        Initial evader positions in the xy frame (= uv at t = 0). The farthest one
        (ties: lowest index) is the leader whose radius feeds the spiral law; its
        radius is κ.
    t_final : float
        Final time, > 0.
    frame : {"uv", "xy"}
        Frame the equations are integrated in: the time-invariant rotating frame
        (eq. (7), default) or the inertial frame (eq. (4)). Results are always
        stored in xy; :meth:`Trajectory.positions` converts.
    t_eval : array_like, optional
        Increasing output times in [0, t_final]; default 1001 uniform samples.
    rtol, atol : float
        Tolerances of the integrator (defaults tight: this is the reference path).
    method : str
        Any explicit or implicit ``solve_ivp`` method; default DOP853.
    collision_distance : float, optional
        An evader closer than this to the pursuer has collided (the model is
        singular there) and the run stops. Default 1e-3 · R: the approach to a
        collision is a finite-time singularity (d³ ∝ t* − t), so much smaller
        distances fall below the time resolution of double precision.
    escape_radius : float, optional
        Spiral law only: the radius at which an evader is declared escaped (see
        :func:`escape_bound`). Under the circle law escape is proved at r ≥ R.
    stop_on_escape : bool
        Stop at the first escape. By default the run goes on with the escaped
        evaders still integrated, except when the spiral-law leader escapes: the
        pursuer radius then diverges and the run stops.
    max_step : float
        Largest step of the integrator.

    Returns
    -------
    Trajectory
        Its ``status`` and ``message`` say how the run ended; ``events`` lists every
        collision and escape. Positions never contain NaN: a run that cannot go on
        ends at its last good sample.

    Examples
    --------
    >>> import herdkit as hk
    >>> p = hk.HerdingParams(k=1.0, omega=2.0, R=2.0, k1=1.0)
    >>> traj = hk.simulate(p, [[0.7071, 0.7071]], 60.0)
    >>> round(float(traj.final_radii[0]), 4), round(traj.final_pursuer_radius, 3)
    (0.4458, 1.149)
    """
    if not isinstance(params, HerdingParams):
        raise TypeError(f"`params` must be a HerdingParams, got {type(params).__name__}.")
    flock = as_flock(evaders)
    t_final = _positive("t_final", t_final)
    if frame not in ("uv", "xy"):
        raise ValueError(f"`frame` must be 'uv' or 'xy', got {frame!r}.")
    if method not in _METHODS:
        raise ValueError(f"`method` must be one of {', '.join(_METHODS)}, got {method!r}.")
    rtol = _positive("rtol", rtol)
    atol = _positive("atol", atol)
    if max_step != np.inf:
        max_step = _positive("max_step", max_step)
    delta = default_collision_distance(params) if collision_distance is None else _positive("collision_distance", collision_distance)
    if t_eval is None:
        samples = np.linspace(0.0, t_final, DEFAULT_SAMPLES)
    else:
        samples = np.asarray(t_eval, dtype=float)
        if samples.ndim != 1 or samples.size == 0:
            raise ValueError("`t_eval` must be a non-empty 1-D array of times.")
        if not np.all(np.isfinite(samples)):
            raise ValueError("all times in `t_eval` must be finite.")
        if np.any(np.diff(samples) <= 0):
            raise ValueError("`t_eval` must be strictly increasing.")
        if samples[0] < 0 or samples[-1] > t_final:
            raise ValueError(f"`t_eval` must lie within [0, t_final] = [0, {t_final:g}].")

    n = flock.shape[0]
    leader = leader_of(flock)
    kappa = kappa_of(flock)
    d0 = np.hypot(flock[:, 0] - params.R, flock[:, 1])
    if np.any(d0 <= delta):
        i = int(np.argmin(d0))
        raise ValueError(
            f"evader {i} at {flock[i].tolist()} starts at the pursuer's start (R, 0) = ({params.R:g}, 0) "
            f"(closer than collision_distance = {delta:g}), where the model is singular; move it away."
        )
    bound, rule = escape_bound(params, flock, escape_radius)
    omega, k1 = params.omega, params.k1

    def unpack(t: float, y: np.ndarray) -> np.ndarray:
        """State → flock positions in the integration frame, shape (n, 2)."""
        return y[: 2 * n].reshape(n, 2)

    def to_uv(t: float, pos: np.ndarray) -> np.ndarray:
        return pos if frame == "uv" else frames.xy_to_uv(pos, t, omega)

    def fun(t: float, y: np.ndarray) -> np.ndarray:
        pos = unpack(t, y)
        vel = rhs_uv(pos, params, kappa, leader) if frame == "uv" else rhs_xy(t, pos, params, kappa, leader)
        lead_rdot = radial_velocity(pos[leader], vel[leader])
        rp = pursuer_radius(math.hypot(pos[leader, 0], pos[leader, 1]), params, kappa)
        speed = rp * math.hypot(k1 * lead_rdot, omega)
        return np.concatenate([vel.ravel(), [speed]])

    escaped = np.zeros(n, dtype=bool)

    def pursuer_distance(t: float, y: np.ndarray) -> np.ndarray:
        uv = to_uv(t, unpack(t, y))
        rp = pursuer_radius(math.hypot(uv[leader, 0], uv[leader, 1]), params, kappa)
        return np.hypot(uv[:, 0] - rp, uv[:, 1])

    def collision(t: float, y: np.ndarray) -> float:
        return float(np.min(pursuer_distance(t, y)) - delta)

    collision.terminal = True  # type: ignore[attr-defined]
    collision.direction = -1  # type: ignore[attr-defined]

    def radii(y: np.ndarray) -> np.ndarray:
        pos = y[: 2 * n].reshape(n, 2)
        return np.hypot(pos[:, 0], pos[:, 1])

    def escape(t: float, y: np.ndarray) -> float:
        if escaped.all():
            return -1.0
        return float(np.max(radii(y)[~escaped]) - bound)

    escape.terminal = True  # type: ignore[attr-defined]
    escape.direction = 1  # type: ignore[attr-defined]

    y0 = np.concatenate([flock.ravel(), [0.0]])
    events: list[Event] = []
    out_t: list[np.ndarray] = []
    out_y: list[np.ndarray] = []
    status = Status.COMPLETED
    message = ""
    nfev = 0
    t0 = 0.0
    stop_reason = ""

    # Evaders that start escaped (circle law: r_i(0) >= R).
    start_out = np.flatnonzero(radii(y0) >= bound)
    for i in start_out:
        events.append(Event("escape", int(i), 0.0, rule))
        escaped[i] = True

    def must_stop_on_escape(i: int) -> bool:
        return stop_on_escape or (i == leader and not params.is_circle_law)

    if any(must_stop_on_escape(e.evader) for e in events):
        out_t.append(np.array([0.0]))
        out_y.append(y0[:, None])
        status = Status.ESCAPED
        stop_reason = "stopped at t = 0"
    else:
        first = True
        while True:
            grid = samples[samples >= t0] if first else samples[samples > t0]
            first = False
            sol = solve_ivp(
                fun,
                (t0, t_final),
                y0,
                method=method,
                t_eval=grid,
                events=[collision, escape],
                rtol=rtol,
                atol=atol,
                max_step=max_step,
            )
            nfev += int(sol.nfev)
            good = np.all(np.isfinite(sol.y), axis=0)
            out_t.append(sol.t[good])
            out_y.append(sol.y[:, good])
            if sol.status == -1 or not good.all():
                status = Status.FAILED
                t_last = float(sol.t[good][-1]) if good.any() else t0
                message = f"The integrator failed after t = {t_last:g}: {sol.message}"
                break
            if sol.status == 0:
                break
            if sol.t_events[0].size:
                te, ye = float(sol.t_events[0][0]), sol.y_events[0][0]
                i = int(np.argmin(pursuer_distance(te, ye)))
                events.append(Event("collision", i, te, "collision-distance"))
                out_t.append(np.array([te]))
                out_y.append(ye[:, None])
                status = Status.COLLISION
                break
            te, ye = float(sol.t_events[1][0]), sol.y_events[1][0]
            r = np.where(escaped, -np.inf, radii(ye))
            i = int(np.argmax(r))
            events.append(Event("escape", i, te, rule))
            escaped[i] = True
            if must_stop_on_escape(i):
                out_t.append(np.array([te]))
                out_y.append(ye[:, None])
                status = Status.ESCAPED
                stop_reason = f"stopped at t = {te:g}"
                break
            t0, y0 = te, ye

    t_all = np.concatenate(out_t)
    y_all = np.concatenate(out_y, axis=1)
    # A terminal event can coincide with a t_eval sample; keep one copy.
    keep = np.concatenate([[True], np.diff(t_all) > 0])
    t_all, y_all = t_all[keep], y_all[:, keep]
    pos = y_all[: 2 * n].T.reshape(-1, n, 2)
    xy = pos if frame == "xy" else frames.uv_to_xy(pos, t_all[:, None], omega)
    r_lead = np.hypot(xy[:, leader, 0], xy[:, leader, 1])
    pursuer = pursuer_xy(t_all, r_lead, params, kappa)
    path_length = y_all[2 * n]

    escapes = [e for e in events if e.kind == "escape"]
    if status is Status.COMPLETED and escapes:
        status = Status.ESCAPED
    if status is Status.COMPLETED:
        message = f"Reached t_final = {t_final:g}; no evader collided with the pursuer or escaped."
    elif status is Status.ESCAPED:
        why = (
            "outside the pursuer's circle (r >= R), from where its radius grows for ever"
            if rule == "outside-circle"
            else f"beyond the escape radius {bound:g}"
        )
        first_e = escapes[0]
        who = "the leader, " if first_e.evader == leader and not params.is_circle_law else ""
        tail = stop_reason or f"the others were integrated to t_final = {t_final:g}"
        message = (
            f"{len(escapes)} evader(s) escaped; first: evader {first_e.evader} ({who}at t = {first_e.t:g}) {why}; {tail}."
        )
    elif status is Status.COLLISION:
        c = events[-1]
        message = (
            f"Stopped at t = {c.t:g}: evader {c.evader} came within collision_distance = {delta:g} of the pursuer, "
            "where the model is singular."
        )
    info = {
        "frame": frame,
        "method": method,
        "rtol": rtol,
        "atol": atol,
        "nfev": nfev,
        "collision_distance": delta,
        "escape_radius": bound,
        "escape_rule": rule,
    }
    return Trajectory(
        t=t_all,
        evaders=xy,
        pursuer=pursuer,
        path_length=path_length,
        params=params,
        kappa=kappa,
        leader=leader,
        status=status,
        message=message,
        events=tuple(events),
        t_final=t_final,
        info=info,
    )
