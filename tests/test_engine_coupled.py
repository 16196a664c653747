"""The coupled engine: whole flocks whose evaders are coupled (the farthest-now feedback, repulsion).

Every engine result is compared with an INDEPENDENT SciPy integration whose right-hand side is typed
out below from the model's definition in the inertial frame (not herdkit's formulas, not the rotating
frame), for the law s(d) = k/d²:

* evader i flees the pursuer p: ẋ_i = k (x_i − p)/|x_i − p|³, plus the repulsion
  Σ_{j≠i, d_ij<c} k_e (d_ij^-q − c^-q) (x_i − x_j)/d_ij;
* the pursuer p = r_p (cos θ, sin θ), r_p = R e^{k1 (r0 − κ)}, κ = max_i |x_i(0)|, r0 = |x_L| of the
  initially farthest evader L, or max_i |x_i| with the farthest-now feedback;
* θ̇ = ω, or under a speed limit v: θ̇ = min(ω, √(max(v² − ṙ_p², 0))/r_p) with ṙ_p = k1 r_p ṙ0 and
  ṙ0 = x_f·ẋ_f/|x_f| the radial speed of the feedback evader f, its whole velocity (repulsion included).

The engine reports (u, v) in the frame turned by θ; the reference's states are turned by −θ to compare.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from herdkit.engine import Status, simulate_flock
from herdkit.engine import _coupled as C
from herdkit.engine.flock import coupled_records
from herdkit.model import CustomLaw, InversePower, Model, Pursuer, Repulsion

R, OMEGA, K1, KLAW = 2.0, 2.0, 1.0, 1.0
REP = Repulsion(k_e=0.02, q=2.0, cutoff=0.6)
FLOCK = 0.7 * np.array([[0.9, 0.1], [0.55, 0.6], [-0.3, 0.75], [0.2, -0.5], [-0.6, -0.45], [0.05, 0.15]])
"""Six evaders that stay herded (an escaping evader passes the pursuer, where the flow is sensitive)."""
T_FINAL = 20.0
T_EVAL = np.linspace(0.0, T_FINAL, 81)


def typed_rhs(n, *, farthest, limit, rep, kappa, leader, frozen=()):
    """The flock's inertial field (module docstring) as a function of (t, [x_0, y_0, ..., θ])."""
    frozen = set(frozen)

    def fun(t, y):
        x = y[: 2 * n].reshape(n, 2)
        th = y[2 * n]
        r = np.hypot(x[:, 0], x[:, 1])
        live = [i for i in range(n) if i not in frozen]
        fb = max(live, key=lambda i: (r[i], -i)) if farthest else leader
        rp = R * math.exp(K1 * (r[fb] - kappa))
        p = np.array([rp * math.cos(th), rp * math.sin(th)])
        vel = np.zeros((n, 2))
        for i in live:
            d = x[i] - p
            vel[i] = KLAW * d / math.hypot(*d) ** 3
            if rep is not None:
                for j in live:
                    if j != i:
                        e = x[i] - x[j]
                        dij = math.hypot(*e)
                        if dij < rep.cutoff:
                            vel[i] += rep.k_e * (dij ** -rep.q - rep.cutoff ** -rep.q) * e / dij
        if limit is None:
            rate = OMEGA
        else:
            r0dot = float(x[fb] @ vel[fb]) / r[fb]
            rpdot = K1 * rp * r0dot
            rate = min(OMEGA, math.sqrt(max(limit**2 - rpdot**2, 0.0)) / rp)
        return np.concatenate([vel.ravel(), [rate]])

    return fun


def reference(flock, t_eval, *, farthest, limit, rep, rtol=1e-12, atol=1e-14):
    n = len(flock)
    r = np.hypot(flock[:, 0], flock[:, 1])
    fun = typed_rhs(n, farthest=farthest, limit=limit, rep=rep, kappa=float(r.max()), leader=int(np.argmax(r)))
    sol = solve_ivp(fun, (0.0, t_eval[-1]), np.concatenate([flock.ravel(), [0.0]]), method="DOP853",
                    t_eval=t_eval, rtol=rtol, atol=atol)
    assert sol.success
    return sol.y[: 2 * n].T.reshape(-1, n, 2), sol.y[2 * n]


def to_xy(uv, theta):
    c, s = np.cos(theta)[:, None], np.sin(theta)[:, None]
    return np.stack([c * uv[..., 0] - s * uv[..., 1], s * uv[..., 0] + c * uv[..., 1]], axis=-1)


def model_of(*, farthest, limit, rep):
    return Model(InversePower(k=KLAW, p=2.0),
                 Pursuer(R=R, omega=OMEGA, k1=K1, feedback="farthest" if farthest else "initial-farthest",
                         speed_limit=limit), rep)


CASES = {
    "repulsion": dict(farthest=False, limit=None, rep=REP),
    "farthest": dict(farthest=True, limit=None, rep=None),
    "farthest+repulsion": dict(farthest=True, limit=None, rep=REP),
    "farthest+repulsion+limit": dict(farthest=True, limit=2.5, rep=REP),
}

TOL = 1e-7
"""Engine (rtol 1e-10, atol 1e-12) against the typed-out reference (rtol 1e-12, atol 1e-14): every position at
every output time within TOL (measured: at most 3e-9)."""


@pytest.mark.parametrize("name", list(CASES))
def test_small_coupled_flock_equals_a_typed_out_integration(name):
    case = CASES[name]
    model = model_of(**case)
    assert model.couples_evaders
    res = simulate_flock(model, FLOCK, T_FINAL, t_eval=T_EVAL, rtol=1e-10, atol=1e-12)
    assert res.info["coupled"] and res.info["repulsion"] == ("exact pairs" if case["rep"] else "none")
    assert res.info["state_size"] == 2 * len(FLOCK) + (case["limit"] is not None)
    assert np.all(res.status == Status.T_FINAL) and not np.any(np.isfinite(res.t_escape))
    ref_xy, ref_theta = reference(FLOCK, T_EVAL, **case)
    if case["limit"] is None:
        np.testing.assert_allclose(res.theta, OMEGA * T_EVAL, rtol=0, atol=1e-12)
    else:
        assert np.max(np.abs(res.theta - ref_theta)) <= TOL
        assert res.theta[-1] < 0.95 * OMEGA * T_FINAL  # the limit binds
    err = np.max(np.abs(to_xy(res.uv, res.theta) - ref_xy))
    assert err <= TOL, err
    np.testing.assert_array_equal(res.final_uv, res.uv[-1])
    # the coupling matters at this tolerance: the reference without it differs by far more
    other = dict(case, rep=None) if case["rep"] else dict(case, farthest=False)
    plain_xy, _ = reference(FLOCK, T_EVAL, **other, rtol=1e-9, atol=1e-11)
    assert np.max(np.abs(plain_xy - ref_xy)) > 1e3 * TOL
    if case["farthest"]:  # the farthest evader changes along the way
        r = np.hypot(ref_xy[..., 0], ref_xy[..., 1])
        assert len(set(np.argmax(r, axis=1).tolist())) >= 2
