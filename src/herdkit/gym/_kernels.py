"""Compiled steps of the herding environment: the evaders between two actions, one env or a batch.

Between two actions the pursuer moves at the commanded constant velocity a,
x_p(t + s) = x_p(t) + s a for 0 ≤ s ≤ dt, and every evader follows the model's law,

    ẋ_i = (s(d_i) / d_i) (x_i − x_p) + Σ_j g(d_ij) (x_i − x_j),   d_i the distance of evader i to the pursuer,

with s(d)/d the evader law's ``speed_factor`` (the engine's compiled
:func:`herdkit.model._formulas.speed_over_distance`, or a custom law's instance) and
g the repulsion factor :func:`herdkit.model._formulas.repulsion_over_distance` (exact
pairwise sums; none without repulsion). No formula of the model is typed here.

Scheme: the step dt is cut into ``substeps`` equal substeps, each integrated by the
classical fourth-order Runge–Kutta method (RK4). A substep is split further into
equal pieces where it would move an evader by more than ``eta`` times its distance
to the pursuer (or, with repulsion, to its nearest interacting evader): the number
of pieces is ⌈h (v_max + v_p) / (η d_min)⌉ (v_p the pursuer's speed), taken from the velocities at the piece's
start. After each piece an evader nearer the pursuer than the collision distance
ends the step (collided); so does a piece budget (``max_pieces``) spent, or a state
that is no longer finite (failed).

The kernels module is bound to one evader law: the built-in laws share this module
(cached on disk); for a :class:`~herdkit.model.CustomLaw` its source is executed
again with the engine's kernels instance of that law injected as ``_KERNELS``
(:func:`herdkit.gym._env.kernels_for`), compiled on first use and not cached.
"""

from __future__ import annotations

import math

import numba
import numpy as np

from ..model import _formulas as F

_KERNELS = globals().get("_KERNELS")
if _KERNELS is None:
    from ..engine import _kernels as _KERNELS
_CACHE = bool(_KERNELS._CACHE)
speed_factor = _KERNELS.speed_factor

_jit = numba.njit(cache=_CACHE, nogil=True, error_model="numpy")
_ijit = numba.njit(cache=_CACHE, nogil=True, inline="always", error_model="numpy")
_repulsion = numba.njit(cache=_CACHE, inline="always", error_model="numpy")(F.repulsion_over_distance)

# step outcomes (the ``status`` of a step)
OK = 0
COLLIDED = 1
FAILED = 2  # the piece budget was spent or the state left double precision

# rows of the float configuration array ``cfg``
C_DT, C_ETA, C_DELTA2, C_KE, C_Q, C_CUTOFF, C_REP = 0, 1, 2, 3, 4, 5, 6
CFG_SIZE = 7
# rows of the integer configuration array ``icfg``
I_SUBSTEPS, I_MAX_PIECES = 0, 1
ICFG_SIZE = 2
# columns of a step's result row ``res``
R_STATUS, R_PIECES, R_FARTHEST, R_MEAN, R_ELAPSED = 0, 1, 2, 3, 4
RES_SIZE = 5


@_ijit
def velocities(y, px, py, m, cfg, out):
    """The evaders' velocities ``out`` (n, 2) with the pursuer at (px, py).

    Returns (d_min², reference distance², v_max²): the smallest squared distance to the
    pursuer, the smallest of it and the squared distances of interacting pairs, and the
    largest squared evader speed.
    """
    n = y.shape[0]
    dmin2 = math.inf
    for i in range(n):
        dx = y[i, 0] - px
        dy = y[i, 1] - py
        d2 = dx * dx + dy * dy
        f = speed_factor(m, d2)
        out[i, 0] = f * dx
        out[i, 1] = f * dy
        if d2 < dmin2:
            dmin2 = d2
    ref2 = dmin2
    if cfg[C_REP] != 0.0:
        k_e, q, cutoff = cfg[C_KE], cfg[C_Q], cfg[C_CUTOFF]
        c2 = cutoff * cutoff
        for i in range(n):
            for j in range(i + 1, n):
                dx = y[i, 0] - y[j, 0]
                dy = y[i, 1] - y[j, 1]
                d2 = dx * dx + dy * dy
                if d2 < c2:
                    g = _repulsion(k_e, q, cutoff, d2)
                    out[i, 0] += g * dx
                    out[i, 1] += g * dy
                    out[j, 0] -= g * dx
                    out[j, 1] -= g * dy
                    if d2 < ref2:
                        ref2 = d2
    vmax2 = 0.0
    for i in range(n):
        v2 = out[i, 0] * out[i, 0] + out[i, 1] * out[i, 1]
        if not v2 <= vmax2:  # NaN included: it makes the largest speed NaN, which the step refuses
            vmax2 = v2
    return dmin2, ref2, vmax2


@_ijit
def rk4_piece(y, px, py, ax, ay, h, m, cfg, w):
    """One RK4 step of length h from y (in place), the pursuer at (px, py) + s (ax, ay); w[0] holds f(y)."""
    n = y.shape[0]
    k1, k2, k3, k4, tmp = w[0], w[1], w[2], w[3], w[4]
    hh = 0.5 * h
    for i in range(n):
        tmp[i, 0] = y[i, 0] + hh * k1[i, 0]
        tmp[i, 1] = y[i, 1] + hh * k1[i, 1]
    velocities(tmp, px + hh * ax, py + hh * ay, m, cfg, k2)
    for i in range(n):
        tmp[i, 0] = y[i, 0] + hh * k2[i, 0]
        tmp[i, 1] = y[i, 1] + hh * k2[i, 1]
    velocities(tmp, px + hh * ax, py + hh * ay, m, cfg, k3)
    for i in range(n):
        tmp[i, 0] = y[i, 0] + h * k3[i, 0]
        tmp[i, 1] = y[i, 1] + h * k3[i, 1]
    velocities(tmp, px + h * ax, py + h * ay, m, cfg, k4)
    h6 = h / 6.0
    for i in range(n):
        y[i, 0] += h6 * (k1[i, 0] + 2.0 * (k2[i, 0] + k3[i, 0]) + k4[i, 0])
        y[i, 1] += h6 * (k1[i, 1] + 2.0 * (k2[i, 1] + k3[i, 1]) + k4[i, 1])


@_ijit
def advance(y, p, a, m, cfg, icfg, w, res):
    """Move the evaders ``y`` (n, 2) and the pursuer ``p`` (2,) through one step at velocity ``a`` (in place).

    ``res`` receives (status, pieces, farthest radius, mean radius, time elapsed) after the step: the
    elapsed time is dt, or where a collision or a failure stopped the step (the pursuer is moved that far).
    """
    n = y.shape[0]
    dt = cfg[C_DT]
    eta = cfg[C_ETA]
    delta2 = cfg[C_DELTA2]
    substeps = icfg[I_SUBSTEPS]
    max_pieces = icfg[I_MAX_PIECES]
    ax, ay = a[0], a[1]
    px0, py0 = p[0], p[1]
    speed_a = math.sqrt(ax * ax + ay * ay)
    h_sub = dt / substeps
    pieces = 0
    status = OK
    t_end = dt
    for s in range(substeps):
        seg_start = s * h_sub  # the substep [seg_start, seg_end] is cut into ``count`` equal pieces, ``k`` done
        seg_end = dt if s == substeps - 1 else (s + 1) * h_sub
        count = 1
        k = 0
        while k < count:
            t = seg_start + (seg_end - seg_start) * k / count
            px, py = px0 + t * ax, py0 + t * ay
            dmin2, ref2, vmax2 = velocities(y, px, py, m, cfg, w[0])
            if dmin2 < delta2:
                status = COLLIDED
                t_end = t
                break
            if not (math.isfinite(vmax2) and math.isfinite(ref2)):
                status = FAILED
                t_end = t
                break
            need = (seg_end - seg_start) * (count - k) / count * (math.sqrt(vmax2) + speed_a)
            limit = eta * math.sqrt(ref2)
            if need > limit:  # recut what is left of the substep into finer equal pieces
                more = need / limit if limit > 0.0 else math.inf
                if not pieces + more <= max_pieces:
                    status = FAILED
                    t_end = t
                    break
                seg_start = t
                count = int(math.ceil(more))
                k = 0
            rk4_piece(y, px, py, ax, ay, (seg_end - seg_start) / count, m, cfg, w)
            k += 1
            pieces += 1
        if status != OK:
            break
    # the pursuer moves exactly (to where the evaders are in time); the collision test at the step's end
    p[0] = px0 + t_end * ax
    p[1] = py0 + t_end * ay
    if status == OK:
        dmin2 = math.inf
        for i in range(n):
            dx = y[i, 0] - p[0]
            dy = y[i, 1] - p[1]
            d2 = dx * dx + dy * dy
            if not math.isfinite(d2):
                status = FAILED
            if d2 < dmin2:
                dmin2 = d2
        if status == OK and dmin2 < delta2:
            status = COLLIDED
    farthest = 0.0
    total = 0.0
    for i in range(n):
        r = math.hypot(y[i, 0], y[i, 1])
        total += r
        if r > farthest:
            farthest = r
    res[R_STATUS] = status
    res[R_PIECES] = pieces
    res[R_FARTHEST] = farthest
    res[R_MEAN] = total / n
    res[R_ELAPSED] = t_end


@_jit
def step_one(y, p, a, m_arr, cfg, icfg, w, res, obs):
    """One environment's step (``m_arr`` a one-element MODEL_DTYPE array); writes the observation ``obs``."""
    advance(y, p, a, m_arr[0], cfg, icfg, w, res)
    write_observation(y, p, a, obs)


@_jit
def step_batch(y, p, a, active, m_arr, cfg, icfg, w, res, obs):
    """The steps of a batch of environments (first axis) whose ``active`` flag is set, one after another."""
    m = m_arr[0]
    for e in range(y.shape[0]):
        if active[e]:
            advance(y[e], p[e], a[e], m, cfg, icfg, w, res[e])
            write_observation(y[e], p[e], a[e], obs[e])


@_ijit
def write_observation(y, p, a, obs):
    """obs = (x_0, y_0, ..., x_{n-1}, y_{n-1}, x_p, y_p, v_x, v_y)."""
    n = y.shape[0]
    for i in range(n):
        obs[2 * i] = y[i, 0]
        obs[2 * i + 1] = y[i, 1]
    obs[2 * n] = p[0]
    obs[2 * n + 1] = p[1]
    obs[2 * n + 2] = a[0]
    obs[2 * n + 3] = a[1]


def work_arrays(n: int) -> np.ndarray:
    """The stages and the stage state of RK4 for n evaders."""
    return np.zeros((5, n, 2))
