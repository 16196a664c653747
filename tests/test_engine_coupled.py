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


# ----------------------------------------------------------------- cell lists against the exact pairwise sum


def typed_repulsion(xy, rep, active):
    """Σ_{j≠i, active, d<c} k_e (d^-q − c^-q) (x_i − x_j)/d, and Σ of the terms' magnitudes, typed out (O(n²))."""
    out = np.zeros_like(xy)
    mag = np.zeros(len(xy))
    idx = np.flatnonzero(active)
    for i in idx:
        e = xy[i] - xy[idx]
        with np.errstate(over="ignore", invalid="ignore"):
            d = np.hypot(e[:, 0], e[:, 1])
            near = (d < rep.cutoff) & (idx != i)
        g = rep.k_e * (d[near] ** -rep.q - rep.cutoff ** -rep.q) / d[near]
        out[i] = (g[:, None] * e[near]).sum(axis=0)
        mag[i] = (np.abs(g) * d[near]).sum()
    return out, mag


def cell_flock(seed=0):
    """2000 evaders uniform in the unit disc (about 1.8 neighbours within the cut-off 0.03 each), plus evaders
    scattered over a box of side 2e6, a close pair beyond 2^28 cells (3e7, kept out of the cells), one at
    1e300 and two collided (inactive) ones inside the disc."""
    rng = np.random.default_rng(seed)
    r = np.sqrt(rng.uniform(0, 1, 2000))
    a = rng.uniform(0, 2 * np.pi, 2000)
    xy = np.stack([r * np.cos(a), r * np.sin(a)], axis=-1)
    wide = rng.uniform(-1e6, 1e6, (40, 2))
    wide[1] = wide[0] + [0.011, -0.004]  # a close pair far out, still in the cells
    far = np.array([[3e7, 3e7], [3e7 + 0.012, 3e7 - 0.003], [1e300, -1e300], [0.1, 0.1], [0.105, 0.1]])
    xy = np.concatenate([xy, wide, far])
    active = np.ones(len(xy), dtype=np.uint8)
    active[-2:] = 0
    return xy, active


def test_cell_list_repulsion_equals_the_exact_pairwise_sum():
    rep = Repulsion(k_e=1e-3, q=2.0, cutoff=0.03)
    xy, active = cell_flock()
    n = len(xy)
    model = Model(repulsion=rep)
    marr, carr = coupled_records(model, xy, kappa=1.0, leader=0, parallel=True, pair_max=0)
    _, _, _, _, _, iw, fw, sc = C.work_arrays(n, 2 * n)
    y = np.concatenate([xy[:, 0], xy[:, 1]])
    cells = np.zeros(2 * n)
    exact = np.zeros(2 * n)
    n_near, n_far, n_cells = C.repulsion_cells(y, carr, active, iw, fw, cells)
    C.repulsion_exact(y, carr, active, exact)
    assert n_far == 3 and n_near == n - 5 and n_cells > 1000
    typed, mag = typed_repulsion(xy, rep, active)
    typed = np.concatenate([typed[:, 0], typed[:, 1]])
    scale = np.concatenate([mag, mag])
    interacting = np.sum(mag > 0)
    assert interacting > 1500  # the cut-off is small, but most evaders have neighbours
    for got in (cells, exact):
        assert np.all(np.abs(got - typed) <= 1e-13 * scale)
    assert np.all(np.abs(cells - exact) <= 1e-13 * scale)
    assert cells[n - 5] != 0.0 and cells[n - 4] != 0.0  # the far pair repels
    assert np.all(cells[[n - 2, n - 1, 2 * n - 2, 2 * n - 1]] == 0.0)  # collided evaders feel nothing

    # the whole right-hand side: cell lists (serial and parallel, identical) against exact pairs
    outs = []
    for parallel, pair_max in ((False, 0), (True, 0), (True, 10**9)):
        marr, carr = coupled_records(model, xy, kappa=1.0, leader=0, parallel=parallel, pair_max=pair_max)
        out = np.zeros(2 * n)
        C.field_of(y, marr, carr, active, iw, fw, sc, out)
        outs.append(out)
    np.testing.assert_array_equal(outs[0], outs[1])  # the blocks make the sums independent of the threads
    law = outs[2] - exact
    assert np.all(np.abs(outs[0] - law - typed) <= 1e-13 * scale + 1e-15 * np.abs(law))


# ----------------------------------------------------------------- collisions and escapes


def test_collisions_and_escapes_are_recorded_per_evader():
    """Circle law (r_p = R, θ = ωt) with repulsion: a coupled flock whose pursuer needs no feedback. With
    ω = 10 the pursuer sweeps into evader 3 (closest approach about 0.23 < δ = 0.25); evader 4 flees beyond
    the escape radius 3 and is integrated on. The reference locates both crossings exactly (SciPy events);
    the engine records them at its first accepted step at or after the crossing, and its steps land on the
    outputs, 0.005 apart: so 0 ≤ t_engine − t_reference ≤ 0.005. Evader 3 stays farther than the cut-off
    from everyone, so freezing it changes nobody else's motion."""
    omega, delta, esc, dt = 10.0, 0.25, 3.0, 0.005
    rep = Repulsion(k_e=0.02, q=2.0, cutoff=0.6)
    model = Model(InversePower(k=1.0, p=2.0), Pursuer(R=R, omega=omega, k1=0.0), rep)
    flock = np.array([[0.2, 0.1], [0.4, -0.1], [0.1, -0.3], [2.0 * math.cos(0.3), 2.0 * math.sin(0.3)], [2.6, 1.0]])
    t_eval = np.arange(0.0, 5.0 + dt / 2, dt)
    res = simulate_flock(model, flock, 5.0, t_eval=t_eval, collision_distance=delta, escape_radius=esc,
                         rtol=1e-10, atol=1e-12)
    assert res.info["coupled"]
    assert list(res.status) == [Status.T_FINAL] * 3 + [Status.COLLIDED, Status.T_FINAL]

    n = len(flock)

    def fun(t, y):
        x = y.reshape(n, 2)
        p = np.array([R * math.cos(omega * t), R * math.sin(omega * t)])
        vel = np.zeros((n, 2))
        for i in range(n):
            d = x[i] - p
            vel[i] = d / math.hypot(*d) ** 3
            for j in range(n):
                e = x[i] - x[j]
                dij = math.hypot(*e)
                if j != i and dij < rep.cutoff:
                    vel[i] += rep.k_e * (dij**-2 - rep.cutoff**-2) * e / dij
        return vel.ravel()

    def collide(t, y):
        return math.hypot(y[6] - R * math.cos(omega * t), y[7] - R * math.sin(omega * t)) - delta

    def escape(t, y):
        return math.hypot(y[8], y[9]) - esc

    collide.direction, escape.direction = -1, 1
    sol = solve_ivp(fun, (0.0, 5.0), flock.ravel(), method="DOP853", rtol=1e-12, atol=1e-14, events=(collide, escape),
                    dense_output=True)
    t_col = float(sol.t_events[0][0])
    t_esc = float(sol.t_events[1][0])
    assert 0.0 <= res.t_event[3] - t_col <= dt + 1e-12 and 0.0 <= res.t_escape[4] - t_esc <= dt + 1e-12
    assert t_col > 0.02 and np.all(np.isinf(res.t_escape[:4]))  # it starts 0.6 from the pursuer
    # evader 3 is frozen (in uv) from its collision on, within δ of the pursuer at (R, 0)
    after = t_eval >= res.t_event[3]
    frozen = res.uv[after, 3]
    assert np.all(frozen == frozen[0]) and math.hypot(frozen[0, 0] - R, frozen[0, 1]) < delta
    # the others follow the reference (where evader 3 goes on: it never comes within the cut-off of anyone, so
    # nobody feels it either way), evader 3 does until its collision
    before = t_eval < t_col
    ref = sol.sol(t_eval).T.reshape(-1, n, 2)
    xy = to_xy(res.uv, omega * t_eval)
    assert np.max(np.abs(xy[before] - ref[before])) < 1e-7
    assert np.max(np.abs(xy[:, [0, 1, 2, 4]] - ref[:, [0, 1, 2, 4]])) < 1e-7
    d3 = np.hypot(*(ref[:, [0, 1, 2, 4]] - ref[:, [3]]).transpose(2, 0, 1))
    assert d3.min() > rep.cutoff
    rest = simulate_flock(Model(model.evader, model.pursuer, rep), np.delete(flock, 3, axis=0), 5.0, t_eval=t_eval,
                          collision_distance=delta, escape_radius=esc, rtol=1e-10, atol=1e-12)
    np.testing.assert_allclose(res.uv[:, [0, 1, 2, 4]], rest.uv, rtol=0, atol=1e-9)


def test_losing_the_feedback_evader_stops_the_run():
    """Farthest-now feedback: evader 0 (the farthest, near the v axis) is pushed outwards by the pursuer at
    (R, 0) and crosses the escape radius 1.02 first (at t ≈ 0.25); r_p follows it, so the run stops there: evader 0 is
    ESCAPED, the others LEADER_LOST, every later output repeats the state of the stop, which the typed-out
    reference reaches within one output step (0.01) before."""
    model = model_of(farthest=True, limit=None, rep=REP)
    flock = np.array([[-0.3, 0.95], [0.3, 0.2], [-0.2, 0.4], [0.1, -0.5]])
    t_eval = np.arange(0.0, 3.0 + 0.005, 0.01)
    res = simulate_flock(model, flock, 3.0, t_eval=t_eval, escape_radius=1.02, rtol=1e-10, atol=1e-12)
    assert list(res.status) == [Status.ESCAPED] + [Status.LEADER_LOST] * 3
    t_stop = res.t_event[0]
    assert np.all(res.t_event == t_stop) and res.t_escape[0] == t_stop and res.info["stopped_at"] == t_stop
    fun = typed_rhs(4, farthest=True, limit=None, rep=REP, kappa=math.hypot(*flock[0]), leader=0)

    def escape(t, y):
        return math.hypot(y[0], y[1]) - 1.02

    escape.terminal, escape.direction = True, 1
    sol = solve_ivp(fun, (0.0, 3.0), np.concatenate([flock.ravel(), [0.0]]), method="DOP853", rtol=1e-12,
                    atol=1e-14, events=escape)
    t_ref = float(sol.t_events[0][0])
    assert 0.0 <= t_stop - t_ref <= 0.01 + 1e-12
    later = t_eval >= t_stop
    assert np.all(res.uv[later] == res.final_uv) and np.all(res.theta[later] == res.theta[-1])
    assert math.hypot(*res.final_uv[0]) >= 1.02



# ----------------------------------------------------------------- the switches, threads, custom laws


def test_cell_lists_exact_pairs_serial_and_parallel_flocks_agree(monkeypatch):
    """A flock of 300 (beyond the exact-pairs size): cell lists on one thread, cell lists on two (the blocks
    and chunked norms make them bit-identical) and exact pairs, which differ only by the order of the
    repulsion's sums, so by rounding carried through the integration."""
    import herdkit.engine.flock as FL

    rng = np.random.default_rng(4)
    r = 0.8 * np.sqrt(rng.uniform(0, 1, 300))
    a = rng.uniform(0, 2 * np.pi, 300)
    flock = np.stack([r * np.cos(a), r * np.sin(a)], axis=-1)
    model = model_of(farthest=True, limit=2.5, rep=Repulsion(k_e=1e-4, q=2.0, cutoff=0.1))
    t_eval = np.linspace(0.0, 4.0, 9)
    one = simulate_flock(model, flock, 4.0, t_eval=t_eval, workers=1)
    monkeypatch.setattr(FL, "COUPLED_PARALLEL_MIN", 2)
    two = simulate_flock(model, flock, 4.0, t_eval=t_eval, workers=2)
    monkeypatch.setattr(FL, "COUPLED_PAIR_MAX", 10**6)
    exact = simulate_flock(model, flock, 4.0, t_eval=t_eval, workers=2)
    assert one.info["repulsion"] == "cell lists" and not one.info["parallel"]
    assert two.info["parallel"] and exact.info["repulsion"] == "exact pairs"
    np.testing.assert_array_equal(one.uv, two.uv)
    np.testing.assert_array_equal(one.theta, two.theta)
    assert one.info["steps"] == two.info["steps"]
    assert np.max(np.abs(exact.uv - one.uv)) < 1e-9


def inverse_square(d, k):
    return k / (d * d)


def test_a_custom_law_gets_its_own_uncached_coupled_instance():
    from herdkit.engine import _instances

    law = CustomLaw(inverse_square, (KLAW,))
    custom = Model(law, Pursuer(feedback="farthest"), REP)
    mod = _instances.coupled_for(custom)
    assert mod is not C and mod is _instances.coupled_for(Model(CustomLaw(inverse_square, (KLAW,)), repulsion=REP))
    assert mod._KERNELS is _instances.kernels_for(custom) and mod.speed_factor is mod._KERNELS.speed_factor
    assert not mod._CACHE and C._CACHE


@pytest.mark.slow
def test_a_custom_law_runs_through_its_own_coupled_instance():
    """Slow: the custom law's coupled kernels compile in the process (about a minute on 2 cores)."""
    from herdkit.engine import _instances

    law = CustomLaw(inverse_square, (KLAW,))
    case = CASES["farthest+repulsion+limit"]
    custom = Model(law, model_of(**case).pursuer, case["rep"])
    assert _instances.coupled_for(custom) is not C
    t_eval = np.linspace(0.0, 5.0, 11)
    got = simulate_flock(custom, FLOCK, 5.0, t_eval=t_eval, rtol=1e-10, atol=1e-12)
    want = simulate_flock(model_of(**case), FLOCK, 5.0, t_eval=t_eval, rtol=1e-10, atol=1e-12)
    assert got.info["coupled"]
    assert np.max(np.abs(got.uv - want.uv)) < 1e-9  # k/d² by division against the built-in k/(d² √d²) · d
