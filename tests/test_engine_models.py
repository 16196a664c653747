"""The compiled engine on models other than the paper's: every built-in law, a binding speed limit, custom laws.

Every engine result here is compared with an INDEPENDENT SciPy integration whose right-hand side
is typed out below from the model's definition in the inertial frame (not herdkit's formulas,
not the rotating frame): evader i flees the pursuer p with velocity s(d) (x_i − p)/d, the pursuer
is p = r_p (cos θ, sin θ) with r_p = R e^{k1 (r0 − κ)}, and θ is a state of its own with
θ̇ = min(ω, √(max(v² − ṙ_p², 0))/r_p), ṙ_p = k1 r_p ṙ0, ṙ0 = x0·ẋ0 / |x0| (θ̇ = ω without a limit).
The rotating-frame states the engine reports are the reference's states turned by −θ.

Many starts are integrated as one system (each farthest or circle start with a pursuer and a θ of
its own; followers with the leader and one shared θ), solve_ivp DOP853 at rtol 1e-11, atol 1e-13,
dense output to t_check = 1.5 t_final. A trajectory is frozen (zero velocity) once it collides
(d < 1e-3 R) or, in the farthest case, reaches its escape radius 10·max(R, κ).

Decision rules of the reference (settle_tol = tol = 1e-3 R, the engine's default), per start:

* settled at target j: within tol/2 of it at every one of 201 times in [0.7 t_final, t_check] (the
  farthest case: "it" is the reference's own state at t_check); the engine settles at the first step
  within tol inside its certified ellipse, which contains the tol-ball when every level of the
  certificate passes (asserted for the targets);
* escaped: farthest: r ≥ 0.999 of the escape radius at 0.9 t_final; circle: r ≥ R at 0.9 t_final
  (proved: then ṙ > 0 for ever); followers: r at 0.9 t_final beyond 1.001 max r_p over
  [0.5 t_final, t_check] and r still growing to t_check;
* collided: within 1.5·10⁻³ R of the pursuer at 0.9 t_final (frozen there);
* undecided: none of these and farther than 3 tol from every target at t_final (and, in the
  farthest case, from its own state at t_check);
* anything else is ambiguous and not compared (the tests count these and require few).

The engine's label must equal the reference's for every unambiguous start.
"""

from __future__ import annotations

import math
import time

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from herdkit.engine import (
    COLLIDED,
    ESCAPED,
    UNDECIDED,
    label_circle,
    label_followers,
    label_leaders,
    leader_table,
    simulate_flock,
)
from herdkit.model import CustomLaw, Exponential, InversePower, Model, Pursuer, Repulsion, Saturated

AMBIGUOUS = 99
R, OMEGA, K1 = 2.0, 2.0, 1.0
LIMIT = 1.5  # below omega R = 4 (the start) and omega r_p* (about 2.3-3.7 at the equilibria): binds throughout
TOL = 1e-3 * R
DELTA = 1e-3 * R

# the laws, each with its speed s(d) typed out here
LAWS = {
    "inverse-power p=3": (InversePower(k=1.0, p=3.0), lambda d: 1.0 / d**3),
    "inverse-power p=1.5": (InversePower(k=1.0, p=1.5), lambda d: 1.0 / d**1.5),
    "exponential": (Exponential(k=4.0, length=0.7), lambda d: 4.0 * np.exp(-d / 0.7)),
    "saturated": (Saturated(k=2.0, p=2.0, v_max=3.0), lambda d: 3.0 * np.tanh(2.0 / (3.0 * d**2))),
}


CIRCLE_LAWS = {
    "inverse-power p=3": (InversePower(k=3.0, p=3.0), lambda d: 3.0 / d**3, 1.0, 1.5),
    "inverse-power p=1.5": (InversePower(k=2.0, p=1.5), lambda d: 2.0 / d**1.5, 1.5, 2.0),
    "exponential": (Exponential(k=6.0, length=0.7), lambda d: 6.0 * np.exp(-d / 0.7), 1.0, 1.5),
    "saturated": (Saturated(k=2.0, p=2.0, v_max=3.0), lambda d: 3.0 * np.tanh(2.0 / (3.0 * d**2)), 1.0, 1.5),
}
"""The circle law's (law, speed, omega, limit): strengths at which the stable equilibrium attracts (decay rates
0.1 to 0.2, with and without the limit, which binds: the pursuer circles at limit/R < omega)."""


def spiral(law, limit=LIMIT, **kw):
    return Model(law, Pursuer(R=R, omega=OMEGA, k1=K1, speed_limit=limit, **kw))


def circle(law, limit=LIMIT, omega=1.0):
    """The circle law; a limit below omega R binds: the pursuer circles at limit/R."""
    return Model(law, Pursuer(R=R, omega=omega, k1=0.0, speed_limit=limit))


# ----------------------------------------------------------------- the independent reference


def theta_rate(omega, limit, rp, rp_dot):
    if limit is None:
        return np.full_like(rp, omega)
    return np.minimum(omega, np.sqrt(np.maximum(limit**2 - rp_dot**2, 0.0)) / rp)


def lone_rhs(speed, *, R, omega, k1, limit, kappa, escape):
    """Independent lone evaders (farthest case, circle law): state (x_i, y_i, θ_i) per start, flattened."""

    def rhs(t, y):
        s = y.reshape(-1, 3)
        x, yy, th = s[:, 0], s[:, 1], s[:, 2]
        r = np.hypot(x, yy)
        rp = R * np.exp(k1 * (r - kappa))
        px, py = rp * np.cos(th), rp * np.sin(th)
        dx, dy = x - px, yy - py
        d = np.hypot(dx, dy)
        f = speed(d) / d
        vx, vy = f * dx, f * dy
        r_dot = np.where(r > 0, (x * vx + yy * vy) / np.where(r > 0, r, 1.0), 0.0)
        rate = theta_rate(omega, limit, rp, k1 * rp * r_dot)
        frozen = (d < DELTA) | (r >= escape)
        out = np.stack([vx, vy, rate], -1)
        out[frozen] = 0.0
        return out.ravel()

    return rhs


def flock_rhs(speed, *, R, omega, k1, limit, kappa, leader=0):
    """A flock driven by its leader: state (x_0, y_0, ..., x_{n-1}, y_{n-1}, θ); colliders frozen."""

    def rhs(t, y):
        e = y[:-1].reshape(-1, 2)
        th = y[-1]
        r = np.hypot(e[:, 0], e[:, 1])
        rp = R * math.exp(k1 * (r[leader] - kappa))
        p = rp * np.array([math.cos(th), math.sin(th)])
        dd = e - p
        d = np.hypot(dd[:, 0], dd[:, 1])
        vel = (speed(d) / d)[:, None] * dd
        r0_dot = float(e[leader] @ vel[leader]) / r[leader] if r[leader] > 0 else 0.0
        rate = float(theta_rate(omega, limit, np.array([rp]), np.array([k1 * rp * r0_dot]))[0])
        vel[d < DELTA] = 0.0
        return np.concatenate([vel.ravel(), [rate]])

    return rhs


def to_uv(x, y, th):
    c, s = np.cos(th), np.sin(th)
    return c * x + s * y, -s * x + c * y


def integrate(rhs, y0, t_end):
    sol = solve_ivp(rhs, (0.0, t_end), y0, method="DOP853", rtol=1e-11, atol=1e-13, dense_output=True)
    assert sol.status == 0, sol.message
    return sol


def window(t_final):
    t_check = 1.5 * t_final
    return t_check, np.linspace(0.7 * t_final, t_check, 201)


def settle_rule(w_win, w_final, star):
    """(settled, far): the settle rule at ``star`` (window of states, state at t_final)."""
    dw = np.hypot(w_win[0] - star[0], w_win[1] - star[1])
    d_final = math.hypot(w_final[0] - star[0], w_final[1] - star[1])
    return bool(np.all(dw <= 0.5 * TOL)), d_final > 3 * TOL


def full_certificate(target):
    """The target's certified level is the one whose ellipse contains the tol-ball (every level passed)."""
    p11, p12, p22 = target.P
    half = 0.5 * (p11 + p22)
    lam_max = half + math.sqrt(half * half - (p11 * p22 - p12 * p12))
    return target.level == pytest.approx(lam_max * TOL * TOL, rel=1e-12)


def reference_lone(model_args, speed, pts, kappa, escape, t_final, targets=(), circle_law=False):
    """Reference labels of lone evaders (see the module docstring); targets: list of (u, v)."""
    n = pts.shape[0]
    t_check, tw = window(t_final)
    y0 = np.column_stack([pts, np.zeros(n)]).ravel()
    sol = integrate(lone_rhs(speed, kappa=kappa, escape=escape, **model_args), y0, t_check)
    win = sol.sol(tw).reshape(n, 3, -1)
    at = {name: sol.sol(s * t_final).reshape(n, 3) for name, s in (("final", 1.0), ("early", 0.9))}
    labels = []
    for i in range(n):
        w_win = to_uv(*win[i])
        w_fin = to_uv(*at["final"][i])
        x9, y9, th9 = at["early"][i]
        r9 = math.hypot(x9, y9)
        rp9 = model_args["R"] * math.exp(model_args["k1"] * (r9 - kappa[i]))
        d9 = math.hypot(x9 - rp9 * math.cos(th9), y9 - rp9 * math.sin(th9))
        if d9 < 1.5 * DELTA:
            labels.append(COLLIDED)
            continue
        if (circle_law and r9 >= model_args["R"]) or (not circle_law and r9 >= 0.999 * escape[i]):
            labels.append(ESCAPED)
            continue
        stars = list(targets) if circle_law else [(w_win[0][-1], w_win[1][-1])]
        label, all_far = None, True
        for j, star in enumerate(stars):
            settled, far = settle_rule(w_win, w_fin, star)
            if settled:
                label = j
            all_far &= far
        if label is None:
            label = UNDECIDED if all_far else AMBIGUOUS
        labels.append(label)
    return np.array(labels)


def check(engine_labels, reference, *, max_ambiguous=0.2, at_least=2):
    clear = reference != AMBIGUOUS
    bad = [(i, int(e), int(r)) for i, (e, r) in enumerate(zip(engine_labels, reference)) if r != AMBIGUOUS and e != r]
    assert not bad, bad
    assert np.mean(~clear) <= max_ambiguous, reference
    assert len(set(reference[clear].tolist())) >= at_least, reference  # the map is not trivial


def model_args(model):
    p = model.pursuer
    return {"R": p.R, "omega": p.omega, "k1": p.k1, "limit": p.speed_limit}


GRID = np.array([(x, y) for y in np.linspace(-2.4, 2.4, 5) for x in np.linspace(-2.4, 2.4, 5)
                 if math.hypot(x - R, y) > 0.3 and (x, y) != (0.0, 0.0)])
"""23 starts on a 5 x 5 grid over [-2.4, 2.4]^2 (the origin, which is no farthest evader, and the pursuer's
start left out)."""


# ----------------------------------------------------------------- farthest case (label_leaders)


@pytest.mark.parametrize("limit", [None, LIMIT], ids=["no-limit", "limit"])
@pytest.mark.parametrize("name", list(LAWS))
def test_farthest_labels_equal_an_independent_integration(name, limit):
    law, speed = LAWS[name]
    model = spiral(law, limit)
    t_final = 60.0
    kappa = np.hypot(GRID[:, 0], GRID[:, 1])
    escape = 10.0 * np.maximum(R, kappa)
    res = label_leaders(model, GRID, t_final=t_final)
    ref = reference_lone(model_args(model), speed, GRID, kappa, escape, t_final)
    check(res.labels, ref, at_least=1)
    assert np.sum(ref == 0) >= 5


def test_farthest_labels_do_not_depend_on_the_feedback_for_a_lone_evader():
    """A lone evader is its own farthest evader: "farthest" and "initial-farthest" are one model here."""
    law = LAWS["saturated"][0]
    a = label_leaders(spiral(law), GRID, t_final=30.0)
    b = label_leaders(spiral(law, feedback="farthest"), GRID, t_final=30.0)
    np.testing.assert_array_equal(a.labels, b.labels)
    np.testing.assert_array_equal(a.final, b.final)
    np.testing.assert_array_equal(a.n_rhs, b.n_rhs)


# ----------------------------------------------------------------- circle law (label_circle)


def circle_targets(model, speed, seeds):
    """Stable equilibria of the circle law, by the reference itself: long integrations (to t = 500) from seeds
    that come to rest (moving less than 1e-8 over the last 100 time units: the angle θ ~ 500 carries an
    error of rtol·θ ~ 5e-9), deduplicated."""
    n = seeds.shape[0]
    args = model_args(model)
    sol = integrate(lone_rhs(speed, kappa=np.zeros(n), escape=np.full(n, np.inf), **args),
                    np.column_stack([seeds, np.zeros(n)]).ravel(), 500.0)
    a, b = sol.sol(400.0).reshape(n, 3), sol.sol(500.0).reshape(n, 3)
    stars = []
    for i in range(n):
        ua, va = to_uv(*a[i])
        ub, vb = to_uv(*b[i])
        rest = math.hypot(ub - ua, vb - va) < 1e-8 and math.hypot(ub, vb) < R
        if rest and all(math.hypot(ub - s[0], vb - s[1]) > 1e-5 for s in stars):
            stars.append((ub, vb))
    return stars


CIRCLE_GRID = np.array([(x, y) for y in np.linspace(-1.9, 1.9, 6) for x in np.linspace(-1.9, 1.9, 6)])
CIRCLE_SEEDS = np.array([(x, y) for y in np.linspace(-1.2, 1.2, 4) for x in np.linspace(-1.2, 1.2, 4)])


@pytest.mark.parametrize("limit", [None, LIMIT], ids=["no-limit", "limit"])
@pytest.mark.parametrize("name", list(CIRCLE_LAWS))
def test_circle_labels_equal_an_independent_integration(name, limit):
    law, speed, omega, v = CIRCLE_LAWS[name]
    model = circle(law, limit and v, omega)
    t_final = 100.0
    stars = circle_targets(model, speed, CIRCLE_SEEDS)
    assert stars, "the reference finds no stable equilibrium"
    res = label_circle(model, CIRCLE_GRID, targets=[(u, v, True) for u, v in stars], t_final=t_final)
    assert all(t.stable and full_certificate(t) for t in res.targets)
    np.testing.assert_allclose([[t.u, t.v] for t in res.targets], stars, atol=1e-7)  # Newton lands on the same
    n = CIRCLE_GRID.shape[0]
    ref = reference_lone(model_args(model), speed, CIRCLE_GRID, np.zeros(n), np.full(n, np.inf), t_final, stars,
                         circle_law=True)
    check(res.labels, ref)


# ----------------------------------------------------------------- followers of a leader table


FOLLOWER_PTS = np.array([(x, y) for y in np.linspace(-1.8, 1.8, 5) for x in np.linspace(-1.8, 1.8, 5)
                         if math.hypot(x - R, y) > 0.3])


@pytest.mark.parametrize("name", list(LAWS))
def test_follower_labels_equal_an_independent_joint_integration(name):
    """Leader at (1, 0) (kappa = 1) and the followers integrated together by the reference; the limit binds."""
    law, speed = LAWS[name]
    model = spiral(law)
    kappa, t_final = 1.0, 60.0
    args = model_args(model)
    t_check, tw = window(t_final)
    # the follower's stable equilibria: the reference's own rest points, from a joint run of seeds
    seeds = np.array([[0.0, 0.2], [0.3, -0.3], [-0.5, 0.1], [0.1, 0.6], [0.5, 0.5]])
    sol = integrate(flock_rhs(speed, kappa=kappa, **args), np.concatenate([[kappa, 0.0], seeds.ravel(), [0.0]]),
                    300.0)
    a, b = sol.sol(250.0), sol.sol(300.0)
    stars = []
    for i in range(seeds.shape[0] + 1):
        ua, va = to_uv(a[2 * i], a[2 * i + 1], a[-1])
        ub, vb = to_uv(b[2 * i], b[2 * i + 1], b[-1])
        if math.hypot(ub - ua, vb - va) < 1e-8 and all(math.hypot(ub - s[0], vb - s[1]) > 1e-5 for s in stars):
            stars.append((ub, vb))
    assert stars  # the leader's rest point at least (it is one of the follower's equilibria)
    table = leader_table(model, (kappa, 0.0), t_final)
    assert table.settled
    np.testing.assert_allclose([table.equilibrium.u, table.equilibrium.v], stars[0], atol=1e-7)
    res = label_followers(model, table, FOLLOWER_PTS, targets=[(u, v, True) for u, v in stars], t_final=t_final)
    usable = [t for t in res.targets if t.stable]
    assert usable and all(t.t_from < 0.7 * t_final and full_certificate(t) for t in usable)  # the rule applies
    # the reference: leader + all followers + theta, one system
    n = FOLLOWER_PTS.shape[0]
    sol = integrate(flock_rhs(speed, kappa=kappa, **args),
                    np.concatenate([[kappa, 0.0], FOLLOWER_PTS.ravel(), [0.0]]), t_check)
    late = sol.sol(np.linspace(0.5 * t_final, t_check, 2001))
    rp_max = float(np.max(R * np.exp(K1 * (np.hypot(late[0], late[1]) - kappa))))
    win, fin, early, end = sol.sol(tw), sol.sol(t_final), sol.sol(0.9 * t_final), sol.sol(t_check)
    ref = []
    for i in range(1, n + 1):
        w_win = to_uv(win[2 * i], win[2 * i + 1], win[-1])
        w_fin = to_uv(fin[2 * i], fin[2 * i + 1], fin[-1])
        r9, r_end = math.hypot(early[2 * i], early[2 * i + 1]), math.hypot(end[2 * i], end[2 * i + 1])
        rp9 = R * math.exp(K1 * (math.hypot(early[0], early[1]) - kappa))
        d9 = math.hypot(early[2 * i] - rp9 * math.cos(early[-1]), early[2 * i + 1] - rp9 * math.sin(early[-1]))
        if d9 < 1.5 * DELTA:
            ref.append(COLLIDED)
            continue
        if r9 > 1.001 * rp_max and r_end > r9:
            ref.append(ESCAPED)
            continue
        label, all_far = None, True
        for j, star in enumerate(stars):
            settled, far = settle_rule(w_win, w_fin, star)
            if settled:
                label = j
            all_far &= far
        ref.append(label if label is not None else (UNDECIDED if all_far else AMBIGUOUS))
    check(res.labels, np.array(ref))


# ----------------------------------------------------------------- flocks (simulate_flock)


@pytest.mark.parametrize("limit", [None, LIMIT], ids=["no-limit", "limit"])
@pytest.mark.parametrize("name", list(LAWS))
def test_flock_equals_an_independent_inertial_integration(name, limit):
    """Eight evaders to t = 20, inertial positions (FlockResult.positions("xy") turns the (u, v) outputs by
    the pursuer's angle θ(t), the leader table's under a limit) against the typed-out flock (1e-6)."""
    law, speed = LAWS[name]
    model = spiral(law, limit)
    rng = np.random.default_rng(3)
    r = 0.9 * np.sqrt(rng.uniform(size=8))
    th = rng.uniform(0, 2 * np.pi, size=8)
    flock = np.stack([r * np.cos(th), r * np.sin(th)], -1)
    lead = int(np.argmax(np.hypot(*flock.T)))
    kappa = float(np.hypot(*flock[lead]))
    t_eval = np.linspace(0.0, 20.0, 11)
    res = simulate_flock(model, flock, 20.0, t_eval=t_eval, rtol=1e-10, atol=1e-12)
    sol = solve_ivp(flock_rhs(speed, kappa=kappa, leader=lead, **model_args(model)), (0.0, 20.0),
                    np.concatenate([flock.ravel(), [0.0]]), method="DOP853", rtol=1e-12, atol=1e-14, t_eval=t_eval)
    ref = sol.y[:-1].T.reshape(t_eval.size, -1, 2)
    np.testing.assert_allclose(res.positions("xy"), ref, atol=1e-6)
    np.testing.assert_allclose(res.theta, sol.y[-1], atol=1e-7)  # the pursuer's angle
    if limit is None:
        np.testing.assert_array_equal(res.theta, OMEGA * t_eval)
    else:
        assert res.theta[-1] < 0.9 * OMEGA * 20.0  # the limit binds: the pursuer circles slower


def test_flock_under_the_circle_law_with_a_limit_turns_at_v_over_R():
    law, speed = LAWS["inverse-power p=3"]
    model = circle(law)
    flock = np.array([[0.5, 0.1], [-0.3, 0.4], [2.5, 0.0]])
    t_eval = np.linspace(0.0, 10.0, 6)
    res = simulate_flock(model, flock, 10.0, t_eval=t_eval, rtol=1e-10, atol=1e-12)
    np.testing.assert_allclose(res.theta, min(1.0, LIMIT / R) * t_eval, rtol=1e-15)
    # circle law: every evader on its own (one typed-out lone system each, theta_i = its pursuer's angle)
    n = flock.shape[0]
    sol = solve_ivp(lone_rhs(speed, kappa=np.zeros(n), escape=np.full(n, np.inf), **model_args(model)), (0, 10.0),
                    np.column_stack([flock, np.zeros(n)]).ravel(), method="DOP853", rtol=1e-12, atol=1e-14,
                    t_eval=t_eval)
    ref = sol.y.T.reshape(t_eval.size, n, 3)[..., :2]
    np.testing.assert_allclose(res.positions("xy"), ref, atol=1e-6)


# ----------------------------------------------------------------- custom laws


def hill(d, k, d0):
    """A Hill-type law: k / (1 + (d/d0)^4)."""
    return k / (1.0 + (d / d0) ** 4)


def cube(d, k):
    """k / d^3, written by a user."""
    return k / (d * d * d)


def test_custom_law_end_to_end_through_the_engine():
    """A Hill law compiled from this module: farthest labels, follower labels and a flock against the
    typed-out reference (same rules as above); the first use compiles the law's own kernels."""
    law = CustomLaw(hill, (3.0, 0.8))
    def speed(d):
        return 3.0 / (1.0 + (d / 0.8) ** 4)

    model = spiral(law)
    t0 = time.perf_counter()
    res = label_leaders(model, GRID, t_final=60.0)
    compile_and_run = time.perf_counter() - t0
    kappa = np.hypot(GRID[:, 0], GRID[:, 1])
    ref = reference_lone(model_args(model), speed, GRID, kappa, 10.0 * np.maximum(R, kappa), 60.0)
    check(res.labels, ref, at_least=1)
    assert np.sum(ref == 0) >= 5
    # the flock path (leader table + followers + the leader in closed loop)
    flock = np.array([[0.6, 0.2], [-0.4, 0.5], [0.1, -0.7], [0.3, 0.3]])
    t_eval = np.linspace(0.0, 15.0, 6)
    out = simulate_flock(model, flock, 15.0, t_eval=t_eval, rtol=1e-10, atol=1e-12)
    lead = int(np.argmax(np.hypot(*flock.T)))
    sol = solve_ivp(flock_rhs(speed, kappa=float(np.hypot(*flock[lead])), leader=lead, **model_args(model)),
                    (0.0, 15.0), np.concatenate([flock.ravel(), [0.0]]), method="DOP853", rtol=1e-12, atol=1e-14,
                    t_eval=t_eval)
    np.testing.assert_allclose(out.positions("xy"), sol.y[:-1].T.reshape(t_eval.size, -1, 2), atol=1e-6)
    print(f"\ncustom law: first label_leaders call (compile + run) {compile_and_run:.1f} s")


@pytest.mark.slow  # herdkit against herdkit (a wiring check, 20 s of compiling); the custom law's evidence is the test above
def test_custom_inverse_cube_equals_the_built_in_law():
    """k/d^3 written by the user and InversePower(p = 3) are one model: the same speeds (to rounding), the
    same labels, and trajectories at fixed output times equal to 1e-12 (a flock, no limit). Under a speed
    limit the circling rate min(ω, √(v² − ṙ_p²)/r_p) has a kink where the limit starts to bind, at which
    the step-size control turns an ulp into a different step sequence (measured: 37 vs 38 steps, 5e-11):
    1e-9 there.

    The two differ in rounding only (k/(d·d·d)/d against k/(d²·d²)). Where a run decides by a threshold
    (the Newton step that triggers a certificate, the first step inside the ellipse) an ulp can move the
    decision by a step, and next to an equilibrium the step size is set by rounding noise: there the
    decided states agree only to the settle tolerance, and are compared so."""
    law = CustomLaw(cube, (1.0,))
    d = np.geomspace(1e-2, 1e2, 101)
    np.testing.assert_allclose(law.speed_over_distance(d * d), InversePower(k=1.0, p=3.0).speed_over_distance(d * d),
                               rtol=1e-15)
    model_c = spiral(law)
    model_b = spiral(InversePower(k=1.0, p=3.0))
    a = label_leaders(model_c, GRID, t_final=40.0)
    b = label_leaders(model_b, GRID, t_final=40.0)
    np.testing.assert_array_equal(a.labels, b.labels)
    assert np.sum(a.labels == 0) >= 10
    np.testing.assert_allclose(a.final, b.final, rtol=0, atol=TOL)
    flock = np.array([[0.6, 0.2], [-0.4, 0.5], [0.1, -0.7]])
    for limit, atol in ((None, 1e-12), (LIMIT, 1e-9)):
        fa = simulate_flock(spiral(law, limit), flock, 10.0, t_eval=np.linspace(0, 10, 5))
        fb = simulate_flock(spiral(InversePower(k=1.0, p=3.0), limit), flock, 10.0, t_eval=np.linspace(0, 10, 5))
        np.testing.assert_allclose(fa.positions("xy"), fb.positions("xy"), rtol=0, atol=atol)
        np.testing.assert_allclose(fa.theta, fb.theta, rtol=0, atol=1e-12)


# ----------------------------------------------------------------- refusals


def test_followers_of_a_coupled_model_are_refused():
    law = InversePower(k=1.0, p=2.0)
    farthest = spiral(law, feedback="farthest")
    repelling = Model(law, Pursuer(R=R, omega=OMEGA, k1=K1), Repulsion(k_e=0.01, q=2.0, cutoff=0.3))
    table = leader_table(farthest, (1.0, 0.0), 5.0)  # a lone leader is its own feedback: its table is fine
    for model in (farthest, repelling):
        with pytest.raises(ValueError, match="follower maps of such models are not available") as exc:
            label_followers(model, table, [[0.2, 0.1]], targets=(), t_final=5.0)
        assert str(exc.value).count(". ") == 0  # one sentence
        # a flock of them is one coupled system (tests/test_engine_coupled.py)
        assert simulate_flock(model, [[0.5, 0.0], [0.1, 0.2]], 5.0).info["coupled"]
    # one evader couples with nobody
    lone = simulate_flock(farthest, [[0.5, 0.0]], 5.0)
    assert lone.status[0] == 3 and not lone.info.get("coupled")


def test_a_custom_law_that_cannot_compile_is_refused():
    import fractions

    with pytest.raises(ValueError, match="cannot be compiled with Numba"):
        CustomLaw(lambda d, k: float(fractions.Fraction(1, 3)) * k / d, (1.0,))
    # the engine's own guard: a law whose compiled function does not type inside the kernels
    import numba

    law = CustomLaw(hill, (3.0, 0.9))  # not the law above: its kernels are compiled afresh
    object.__setattr__(law, "_compiled", dict(law._compiled, jit=numba.njit(lambda d, k, d0: np.zeros(3))))
    with pytest.raises(ValueError, match="cannot be compiled into the engine"):
        label_leaders(spiral(law), [[0.5, 0.0]], t_final=1.0)


def test_a_non_finite_field_fails_the_step_and_never_loops():
    # k/d^p with p = 1e300: the speed is 0 beyond d = 1 and inf inside, so the field of the evader at distance
    # 0.5 from the pursuer is NaN at the start and the initial step is NaN. Before NaN steps counted as failed,
    # both engines looped for ever (max_steps does not count rejected steps): run them in a child process with a
    # time limit, so that a regression fails instead of hanging the suite.
    import subprocess
    import sys
    import textwrap

    code = textwrap.dedent("""
        from herdkit.engine import simulate_flock
        from herdkit.model import InversePower, Model, Pursuer, Repulsion
        for rep in (None, Repulsion(0.01, 2.0, 0.3)):  # the per-evader engine, then the coupled one
            r = simulate_flock(Model(InversePower(1.0, 1e300), Pursuer(), rep), [[0.0, 2.5], [2.0, 0.5]], 1.0,
                               max_steps=1000)
            print(sorted(set(r.status.tolist())))
    """)
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=600)
    assert out.returncode == 0, out.stderr[-2000:]
    # STEP_FAILED (5) for the NaN evader; the per-evader engine's leader, evader 0, fails in its own loop too
    assert out.stdout.splitlines() == ["[5]", "[5]"], out.stdout
