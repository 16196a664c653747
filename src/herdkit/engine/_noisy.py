"""Compiled fixed-step kernels for many independent noisy, delayed flocks.

Each flock is n evaders coupled only through the pursuer's feedback (the initially
farthest evader, the paper's leader, or the farthest evader now), integrated in the
frame turning with the pursuer (the pursuer at (r_p, 0)) with a fixed step h, one flock
per parallel iteration (``prange``). The model is :class:`~herdkit.model.Disturbance`'s:

* evader noise σ_e: dx_i = f_i dt + σ_e dW_i (additive and isotropic, so the same in the
  turning frame: a rotated Wiener process is one, and the angle θ has no noise);
* sensor noise σ_r: the pursuer's law uses r̃0 = r0 + σ_r ν, a standard normal ν drawn
  every p steps (the sensor period, a whole number p of steps; every step by default)
  and held in between;
* delay τ: r_p(t) = R e^{k1 (r̃0(t − τ) − κ)} from a ring buffer of the feedback radius
  r0 (and, under a speed limit, its radial drift rate ṙ0) at the step times, linearly
  interpolated, and of the held sensor sample ν at each step; before t = τ the
  measurement of t = 0 (ṙ0 = 0 there: the history is constant). Under a speed limit
  the circling rate is circling_rate(r_p, k1 r_p ṙ0(t − τ), ω, v). A delay is 0 or at least one
  step (as :func:`herdkit.stochastic.simulate_sde` requires).

Schemes (``SCHEME_*``):

* Euler–Maruyama: X_{k+1} = X_k + h f(t_k, X_k) + σ_e √h ξ, ξ ~ N(0, I); strong order
  1/2 in general, 1 for additive noise; order 1 on the drift.
* SRA1 (Rößler 2010, the additive-noise stochastic Runge–Kutta method of strong order
  1.5): with ΔW = √h ξ1 and I_(1,0)/h = (√h / 2)(ξ1 + ξ2/√3),
  H = X_k + (3/4) h f(t_k, X_k) + (3/2) σ_e I_(1,0)/h,
  X_{k+1} = X_k + h (f(t_k, X_k)/3 + 2 f(t_k + 3h/4, H)/3) + σ_e ΔW.
  The angle θ (an ODE component) uses the same weights. The same scheme as
  :func:`herdkit.stochastic.simulate_sde`'s (the same result for the same ξ1, ξ2).
* weak2 (Kloeden & Platen 1992, eq. (15.1.1) for additive noise: the stochastic Heun
  method, weak order 2): with three-point increments ΔŴ, four from one uniform (two evaders)
  (:func:`herdkit.stochastic.three_point_increments`: the row ⌊1296 u⌋ of its table, the cell
  compiled from :func:`herdkit.stochastic.three_point_cell`),
  Ῡ = X_k + h f(t_k, X_k) + σ_e ΔŴ, X_{k+1} = X_k + (h/2)(f(t_k, X_k) + f(t_k + h, Ῡ)) + σ_e ΔŴ.
  The stage at t_k + h holds the sensor sample of step k, as the reference path does.

Random numbers: flock i draws from its own NumPy ``Generator`` (PCG64), passed in by
:func:`herdkit.engine.noisy.simulate_noisy_flocks` as ``default_rng(SeedSequence([seed,
i]))``, and Numba draws from it with NumPy's own algorithms, so a flock's numbers are
those NumPy gives, whatever the threads and the chunking. The draws are in
:func:`herdkit.stochastic.simulate_sde`'s order, so that the same seed and index give
the same states on both paths: first, when σ_r > 0, the sensor samples of the whole run
(``standard_normal(n_periods)``, n_periods = n_steps // period steps + 2; the k-th
sample due is the k-th of them), then per step k < n_steps the evaders' normals of
shape (n, 2) for Euler–Maruyama and (2, n, 2) for SRA1 (all the ξ1, then all the ξ2), or
one uniform per two evaders for weak2, frozen evaders included, drawn into a per-flock buffer
in one loop. No evader draws
when σ_e = 0 (nothing is drawn after them).

Events at every step time, before the step: an active evader closer than the
collision distance to the pursuer is frozen (velocity 0, out of the feedback
maximum; status COLLIDED); one reaching the escape radius gets its escape time. When
the evader that feeds the pursuer back collides, or escapes, under the spiral law the
flock stops there (its status COLLIDED or ESCAPED, the others LEADER_LOST), as the
deterministic coupled engine does. A step whose new state (or angle) is not finite is not
taken: the flock ends at the last finite state, its moving evaders STEP_FAILED.

Herded time: at every step time (not only the output times) the kernel records the last
step at which some evader of the flock is outside the ε-ball about the target
(``last_bad``); T_h is the step time after it. A flock that stopped (its feedback evader
lost, or a failed step), or with any collided or escaped evader, is never herded
(``last_bad`` = the number of steps).

Every formula is :mod:`herdkit.model._formulas`' and the law's ``speed_factor`` is the
one of the single-evader kernels instance this module is bound to (the built-in
:mod:`herdkit.engine._kernels`, or a custom law's: :func:`herdkit.engine.noisy.kernels_of`
executes this source again with ``_KERNELS`` injected, uncached).
"""

from __future__ import annotations

import math

import numba
import numpy as np

from ..model import _formulas as F
from ..stochastic import THREE_POINT_DIGITS as _DIGITS
from ..stochastic import three_point_cell as _three_point_cell_py

# Set before this source is executed again for a custom law's instance.
_KERNELS = globals().get("_KERNELS")
if _KERNELS is None:
    from . import _kernels as _KERNELS
_CACHE = bool(_KERNELS._CACHE)
speed_factor = _KERNELS.speed_factor

_jit = numba.njit(cache=_CACHE, nogil=True, error_model="numpy")
_pjit = numba.njit(cache=_CACHE, nogil=True, parallel=True, error_model="numpy")
_ijit = numba.njit(cache=_CACHE, nogil=True, inline="always", error_model="numpy")


def _formula(func):
    return numba.njit(cache=_CACHE, inline="always", error_model="numpy")(func)


_pursuer_radius = _formula(F.pursuer_radius)
_circling_rate = _formula(F.circling_rate)
_radial_rate = _formula(F.radial_rate)
_uv_velocity = _formula(F.uv_velocity)
_three_point_cell = _formula(_three_point_cell_py)
_speed_over_distance = _formula(F.speed_over_distance)
_BUILTIN_LAW = getattr(_KERNELS, "_CUSTOM_SPEED", None) is None
"""This instance runs a built-in law (the record's), not a user's: the drift may fold the law's dispatch."""

SCHEME_EM = 0
SCHEME_SRA1 = 1
SCHEME_WEAK2 = 2
SCHEMES = {"euler-maruyama": SCHEME_EM, "sra1": SCHEME_SRA1, "weak2": SCHEME_WEAK2}

# float parameters (fpar)
FP_H, FP_SIGMA_E, FP_SIGMA_R, FP_QF, FP_COLLIDE, FP_EPS2 = 0, 1, 2, 3, 4, 5
FP_SIZE = 6
# integer parameters (ipar)
IP_STEPS, IP_SCHEME, IP_FARTHEST, IP_PERIOD, IP_QI, IP_RING, IP_DELAYED, IP_HERD, IP_STORE = range(9)
IP_SIZE = 9

# status codes (the engine's, herdkit.engine.Status)
ST_ESCAPED = 1
ST_COLLIDED = 2
ST_T_FINAL = 3
ST_STEP_FAILED = 5
ST_LEADER_LOST = 6


@_ijit
def _feedback(u, v, n, active, leader, farthest):
    """(index, radius) of the evader that feeds the pursuer back: the leader, or the farthest active one."""
    if farthest == 0:
        return leader, math.hypot(u[leader], v[leader])
    idx = -1
    best = -1.0
    for j in range(n):
        if active[j] != 0:
            r = math.hypot(u[j], v[j])
            if r > best:
                best = r
                idx = j
    if idx < 0:
        return leader, math.hypot(u[leader], v[leader])
    return idx, best


@_ijit
def _feedback_rate(u, v, idx, r0, rp, m):
    """ṙ of the feedback evader under the drift, with the pursuer at (rp, 0)."""
    if not (r0 > 0.0):
        return 0.0
    u0 = u[idx]
    v0 = v[idx]
    du = u0 - rp
    f0 = speed_factor(m, du * du + v0 * v0)
    return _radial_rate(u0, v0, rp, f0)


@_ijit
def _pursuer(u, v, n, active, leader, kappa, m, fpar, ipar, s, c, nu, r0b, rdb, nub, r0_first, nu_first, r0_step,
             rd_last):
    """(r_p, θ̇, feedback index, r0 now, ṙ0 now) at step s + c (c = 0: a step time; c = 3/4: SRA1's stage;
    c = 1: weak2's).

    The delay is at least one step, so the delayed time s + c − τ/h is at most s (at most s − 1/4 for SRA1): ``r0_step`` (r0 at
    step s) and ``rd_last`` (ṙ0 at step s for a stage, at step s − 1 for a step time, whose own ṙ0 is not
    known before its r_p) stand in for the ring's entry s."""
    limited = m.limit < math.inf
    if m.k1 == 0.0:
        rp = m.R
        rate = _circling_rate(rp, 0.0, m.omega, m.limit) if limited else m.omega
        return rp, rate, -1, math.nan, 0.0
    idx, r0 = _feedback(u, v, n, active, leader, ipar[IP_FARTHEST])
    sig_r = fpar[FP_SIGMA_R]
    if ipar[IP_DELAYED] == 0:
        rp = _pursuer_radius(r0 + sig_r * nu, m.R, m.k1, kappa)
        rd = 0.0
        rate = m.omega
        if limited:
            rd = _feedback_rate(u, v, idx, r0, rp, m)
            rate = _circling_rate(rp, m.k1 * rp * rd, m.omega, m.limit)
        return rp, rate, idx, r0, rd
    # delayed: the measurement at x = s + c − τ/h (in steps)
    qi = ipar[IP_QI]
    L = ipar[IP_RING]
    y = c - fpar[FP_QF]
    fl = math.floor(y)
    k = s - qi + np.int64(fl)
    frac = y - fl
    if k < 0 or (k == 0 and frac == 0.0):  # the history up to t = 0: the measurement of t = 0, radial rate 0
        r0d = r0_first
        rdd = 0.0
        nud = nu_first
    else:
        ra = r0b[k % L]
        rda = rdb[k % L] if k < s else rd_last
        nud = nub[k % L]
        if frac == 0.0:
            r0d = ra
            rdd = rda
        else:
            rb = r0b[(k + 1) % L] if k + 1 <= s else r0_step
            rdb1 = rdb[(k + 1) % L] if k + 1 < s else rd_last
            r0d = (1.0 - frac) * ra + frac * rb
            rdd = (1.0 - frac) * rda + frac * rdb1
    rp = _pursuer_radius(r0d + sig_r * nud, m.R, m.k1, kappa)
    rate = m.omega
    rd = 0.0
    if limited:
        rate = _circling_rate(rp, m.k1 * rp * rdd, m.omega, m.limit)
        rd = _feedback_rate(u, v, idx, r0, rp, m)
    return rp, rate, idx, r0, rd


@_ijit
def _drift_law(u, v, n, active, rp, rate, law, a, b, c, fu, fv):
    """The drift of every evader (0 for a frozen one) under the built-in law (law, a, b, c), branch-free.

    Called with the law and exponent as constants (see :func:`_drift`), the law's dispatch in
    ``speed_over_distance`` folds away once inlined, and the loop vectorises."""
    for j in range(n):
        x0 = u[j]
        y0 = v[j]
        du = x0 - rp
        f = _speed_over_distance(law, a, b, c, du * du + y0 * y0)
        x, y = _uv_velocity(x0, y0, rp, f, rate)
        on = active[j] != 0
        fu[j] = x if on else 0.0
        fv[j] = y if on else 0.0


@_ijit
def _drift(u, v, n, active, rp, rate, m, fu, fv):
    """The drift of every evader (0 for a frozen one): the same formula, with the paper's k/d² law's dispatch
    done once a call instead of once an evader (a vectorised loop), and the law's own ``speed_factor`` else."""
    if _BUILTIN_LAW and m.law == F.LAW_INVERSE_POWER and m.b == 2.0:
        k = m.a  # (locals, not the record's fields, in the loop: a store may not alias them)
        c = m.c
        _drift_law(u, v, n, active, rp, rate, F.LAW_INVERSE_POWER, k, 2.0, c, fu, fv)
        return
    for j in range(n):
        a = u[j]
        b = v[j]
        du = a - rp
        f = speed_factor(m, du * du + b * b)
        x, y = _uv_velocity(a, b, rp, f, rate)
        on = active[j] != 0
        fu[j] = x if on else 0.0
        fv[j] = y if on else 0.0


@_jit
def one_flock(i, X0, kappa, leader, esc, rng, n_periods, target, m, fpar, ipar, out_steps, out_uv, out_theta, final, theta_f,
              status, t_event, t_escape, last_bad, t_stop):
    """Flock i from X0[i] (uv, θ = 0) over ipar[IP_STEPS] steps of fpar[FP_H]; results into row i of the outputs."""
    n = X0.shape[1]
    h = fpar[FP_H]
    n_steps = ipar[IP_STEPS]
    scheme = ipar[IP_SCHEME]
    sig_e = fpar[FP_SIGMA_E]
    sig_r = fpar[FP_SIGMA_R]
    sq = math.sqrt(h)
    dc2 = fpar[FP_COLLIDE] * fpar[FP_COLLIDE]
    e2 = esc * esc
    eps2 = fpar[FP_EPS2]
    herd = ipar[IP_HERD]
    store = ipar[IP_STORE]
    sensing = sig_r > 0.0 and m.k1 != 0.0
    p_steps = ipar[IP_PERIOD]
    delayed = ipar[IP_DELAYED] != 0
    L = ipar[IP_RING]
    farthest = ipar[IP_FARTHEST]
    # the sensor samples of the whole run first, as the reference path draws them
    if sig_r > 0.0:
        nu_all = rng.standard_normal(n_periods)
    else:
        nu_all = np.zeros(1)
    kn = 4 if scheme == SCHEME_SRA1 else 2
    xi = np.zeros(kn * n + 2)  # (+2: weak2's last uniform serves a pair, of which an odd flock uses one)
    n_pairs = (n + 1) // 2
    # weak2's uniforms, drawn ahead for a block of steps (the same stream as one at a time: nothing else draws
    # after the sensor samples)
    w_block = max(1, 4096 // n_pairs)
    w_buf = np.zeros(1)
    w_at = 0
    u = np.empty(n)
    v = np.empty(n)
    for j in range(n):
        u[j] = X0[i, j, 0]
        v[j] = X0[i, j, 1]
    active = np.ones(n, dtype=np.uint8)
    fu = np.empty(n)
    fv = np.empty(n)
    hu = np.empty(n)
    hv = np.empty(n)
    gu = np.empty(n)
    gv = np.empty(n)
    r0b = np.zeros(L)
    rdb = np.zeros(L)
    nub = np.zeros(L)
    r0_first = 0.0
    nu_first = 0.0
    rd_last = 0.0
    theta = 0.0
    nu = 0.0
    ko = 0
    T = out_steps.shape[0]
    lb = -1
    lost = -1
    failed = False
    tu = target[i, 0]
    tv = target[i, 1]
    ld = leader[i]
    kap = kappa[i]
    for j in range(n):
        status[i, j] = ST_T_FINAL
        t_escape[i, j] = math.inf
    t_last = n_steps * h
    s = 0
    while True:
        t = s * h
        # the sensor sample of this step
        if sensing and s % p_steps == 0:
            nu = nu_all[s // p_steps]
        r0_step = 0.0
        if delayed and m.k1 != 0.0:
            idx0, r0_step = _feedback(u, v, n, active, ld, farthest)
            if s == 0:
                r0_first = r0_step
                nu_first = nu
            r0b[s % L] = r0_step
            nub[s % L] = nu
        rp, rate, idx, r0, rd = _pursuer(u, v, n, active, ld, kap, m, fpar, ipar, s, 0.0, nu, r0b, rdb, nub,
                                         r0_first, nu_first, r0_step, rd_last)
        if delayed:
            rdb[s % L] = rd
        # events at the step time: a branch-free scan first (it vectorises), the event loop only when some
        # evader is inside the collision distance or outside the escape radius
        near = 0
        for j in range(n):
            a = u[j]
            b = v[j]
            du = a - rp
            near += (du * du + b * b < dc2) | (a * a + b * b >= e2)
        for j in range(n if near > 0 else 0):
            if active[j] == 0:
                continue
            a = u[j]
            b = v[j]
            if (a - rp) * (a - rp) + b * b < dc2:
                active[j] = 0
                status[i, j] = ST_COLLIDED
                t_event[i, j] = t
                if j == idx and m.k1 != 0.0 and lost < 0:
                    lost = j
                continue
            if t_escape[i, j] == math.inf and a * a + b * b >= e2:
                t_escape[i, j] = t
                if m.k1 != 0.0 and (farthest != 0 or j == ld) and lost < 0:
                    lost = j
                    status[i, j] = ST_ESCAPED
                    t_event[i, j] = t
        # the herded-time test at every step (whatever is output): the last step outside the ε-ball
        if herd != 0:  # (a branch-free count, which vectorises; NaN counts as outside)
            inside = 0
            for j in range(n):
                du = u[j] - tu
                dv = v[j] - tv
                inside += du * du + dv * dv <= eps2
            if inside < n:
                lb = s
        # outputs at this step
        while ko < T and out_steps[ko] == s:
            if store != 0:
                for j in range(n):
                    out_uv[i, ko, j, 0] = u[j]
                    out_uv[i, ko, j, 1] = v[j]
                out_theta[i, ko] = theta
            ko += 1
        if lost >= 0 or s >= n_steps:
            break
        # one step: this step's normals first (ξ1 of every evader, then ξ2 for SRA1), as the reference draws them
        if sig_e > 0.0:
            if scheme == SCHEME_WEAK2:  # the increments ΔŴ themselves (not normals): four from one uniform
                if w_at == 0:
                    w_buf = rng.random(n_pairs * min(w_block, n_steps - s))
                a3 = math.sqrt(3.0 * h)
                for j in range(n_pairs):
                    c = np.int64(_three_point_cell(w_buf[w_at + j]))
                    xi[4 * j] = a3 * _DIGITS[c, 0]
                    xi[4 * j + 1] = a3 * _DIGITS[c, 1]
                    xi[4 * j + 2] = a3 * _DIGITS[c, 2]
                    xi[4 * j + 3] = a3 * _DIGITS[c, 3]
                w_at += n_pairs
                if w_at >= w_buf.shape[0]:
                    w_at = 0
            else:
                for q in range(kn * n):
                    xi[q] = rng.standard_normal()
        _drift(u, v, n, active, rp, rate, m, fu, fv)
        if scheme == SCHEME_EM:
            se = sig_e * sq
            for j in range(n):  # a frozen evader keeps its place (branch-free: the loop vectorises)
                on = active[j] != 0
                a = u[j] + h * fu[j] + se * xi[2 * j]
                b = v[j] + h * fv[j] + se * xi[2 * j + 1]
                hu[j] = a if on else u[j]
                hv[j] = b if on else v[j]
            theta_new = theta + h * rate
        elif scheme == SCHEME_WEAK2:
            # Ῡ = X + h f + σ ΔŴ; X' = X + h/2 (f + f(t + h, Ῡ)) + σ ΔŴ  (xi holds ΔŴ)
            for j in range(n):
                on = active[j] != 0
                a = u[j] + h * fu[j] + sig_e * xi[2 * j]
                b = v[j] + h * fv[j] + sig_e * xi[2 * j + 1]
                hu[j] = a if on else u[j]
                hv[j] = b if on else v[j]
            rp2, rate2, idx2, r02, rd2 = _pursuer(hu, hv, n, active, ld, kap, m, fpar, ipar, s, 1.0, nu, r0b, rdb,
                                                  nub, r0_first, nu_first, r0_step, rd)
            _drift(hu, hv, n, active, rp2, rate2, m, gu, gv)
            hh = 0.5 * h
            for j in range(n):
                on = active[j] != 0
                a = u[j] + hh * (fu[j] + gu[j]) + sig_e * xi[2 * j]
                b = v[j] + hh * (fv[j] + gv[j]) + sig_e * xi[2 * j + 1]
                hu[j] = a if on else u[j]
                hv[j] = b if on else v[j]
            theta_new = theta + hh * (rate + rate2)
        else:
            # H = X + 3/4 h f + 3/2 σ I10/h, I10/h = √h/2 (ξ1 + ξ2/√3)
            hs = 0.75 * h
            ci = 1.5 * sig_e * 0.5 * sq
            r3 = 1.0 / math.sqrt(3.0)
            for j in range(n):
                on = active[j] != 0
                a = u[j] + hs * fu[j] + ci * (xi[2 * j] + xi[2 * n + 2 * j] * r3)
                b = v[j] + hs * fv[j] + ci * (xi[2 * j + 1] + xi[2 * n + 2 * j + 1] * r3)
                hu[j] = a if on else u[j]
                hv[j] = b if on else v[j]
            rp2, rate2, idx2, r02, rd2 = _pursuer(hu, hv, n, active, ld, kap, m, fpar, ipar, s, 0.75, nu, r0b, rdb,
                                                  nub, r0_first, nu_first, r0_step, rd)
            _drift(hu, hv, n, active, rp2, rate2, m, gu, gv)
            se = sig_e * sq
            w0 = h / 3.0
            w1 = 2.0 * h / 3.0
            for j in range(n):  # the stage H is no longer needed: the new state goes into hu, hv
                on = active[j] != 0
                a = u[j] + w0 * fu[j] + w1 * gu[j] + se * xi[2 * j]
                b = v[j] + w0 * fv[j] + w1 * gv[j] + se * xi[2 * j + 1]
                hu[j] = a if on else u[j]
                hv[j] = b if on else v[j]
            theta_new = theta + w0 * rate + w1 * rate2
        # a state that is no longer finite (e.g. a pursuer radius overflowing under huge sensor noise) ends the
        # flock at the last finite state, STEP_FAILED (0·x is NaN for x = ±inf or NaN: a branch-free sum)
        acc = theta_new * 0.0
        for j in range(n):
            acc += hu[j] * 0.0 + hv[j] * 0.0
        if not (acc == 0.0):
            failed = True
            break
        u, hu = hu, u
        v, hv = hv, v
        theta = theta_new
        rd_last = rd
        s += 1
    t_end = s * h
    if lost >= 0 or failed:
        t_stop[i] = t_end
        for j in range(n):
            if failed and active[j] != 0:
                status[i, j] = ST_STEP_FAILED
                t_event[i, j] = t_end
            elif active[j] != 0 and j != lost:
                status[i, j] = ST_LEADER_LOST
                t_event[i, j] = t_end
        # outputs after the stop repeat the state there; the flock is not herded
        while ko < T:
            if store != 0:
                for j in range(n):
                    out_uv[i, ko, j, 0] = u[j]
                    out_uv[i, ko, j, 1] = v[j]
                out_theta[i, ko] = theta
            ko += 1
        lb = n_steps  # never herded
    else:
        t_stop[i] = math.nan
        for j in range(n):
            if active[j] != 0:
                t_event[i, j] = t_last
    for j in range(n):
        final[i, j, 0] = u[j]
        final[i, j, 1] = v[j]
    theta_f[i] = theta
    # a flock that lost an evader (collided or escaped) is never herded
    for j in range(n):
        if status[i, j] == ST_COLLIDED or t_escape[i, j] < math.inf:
            lb = n_steps
    last_bad[i] = lb


@_pjit
def run_flocks(X0, kappa, leader, esc, rngs, n_periods, target, model, fpar, ipar, out_steps, out_uv, out_theta, final, theta_f,
               status, t_event, t_escape, last_bad, t_stop):
    """Every flock of X0 (m, n, 2), in parallel (one flock per iteration), flock i drawing from ``rngs[i]``
    (a typed List of NumPy Generators); see :func:`one_flock`."""
    for i in numba.prange(X0.shape[0]):
        one_flock(i, X0, kappa, leader, esc[i], rngs[np.int64(i)], n_periods, target, model[0], fpar, ipar, out_steps, out_uv, out_theta, final,
                  theta_f, status, t_event, t_escape, last_bad, t_stop)


# --------------------------------------------------------------------------- cache staleness

from . import _kernels as _builtin_kernels  # noqa: E402

from .. import stochastic as _stochastic  # noqa: E402

INLINED_SOURCES = (__file__, _stochastic.__file__, *_builtin_kernels.INLINED_SOURCES)
"""The sources compiled into this module's cached kernels (see :mod:`herdkit.engine._cache`)."""

if _CACHE:
    from ._cache import refresh as _refresh_cache

    _refresh_cache(one_flock._cache._cache_path, "_noisy", INLINED_SOURCES)
