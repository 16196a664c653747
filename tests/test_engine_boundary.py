"""The engine's follower labels where they are hardest: next to the basin boundary of paper Fig 3.

Setting of Fig 3 (label fig:singh34): k = 1, omega = 2, R = 2, k1 = 1, the leader at kappa = 1,
psi0 = 0, t_final = 100. Two samples from a coarse (40 x 40) engine map: 100 centres of cells that
have a neighbour with another label (h = 0.1 from the boundary at most), and 50 pairs of such
neighbours bisected with the engine down to 3.1e-3 apart (100 starts hugging the boundary). Each
start is labelled by the engine (label_followers on explicit points) and, independently, by
SciPy: the leader and the follower integrated together (eq. (6) in the rotating frame typed out
below, not herdkit's kernels; solve_ivp DOP853, rtol 1e-10, atol 1e-12) with a decision rule of its
own (see scipy_outcome). Every start whose SciPy outcome is unambiguous must get the same label
from the engine; the counts are printed (run with -s). The slow test_engine.py
test_big_follower_grid_agrees_with_scipy_sample samples a 96^2 grid at random instead.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.integrate import solve_ivp
from scipy.optimize import brentq

import herdkit as hk
from herdkit.engine import COLLIDED, ESCAPED, label_followers, leader_table

K, OMEGA, R, K1, KAPPA = 1.0, 2.0, 2.0, 1.0, 1.0
SPIRAL = hk.HerdingParams(k=K, omega=OMEGA, R=R, k1=K1)
T_FINAL, T_CHECK = 100.0, 130.0
SETTLE = 1e-3 * R  # the decision radius of the reference (and the engine's default settle_tol)
AMBIGUOUS = 99  # the reference's "cannot tell"


def pair_rhs(t, y):
    """Leader y[0:2] and one follower y[2:4] in the rotating frame (paper eq. (6))."""
    rp = R * math.exp(K1 * (math.hypot(y[0], y[1]) - KAPPA))
    a, b = y[0] - rp, y[2] - rp
    h0 = (a * a + y[1] * y[1]) ** 1.5
    h1 = (b * b + y[3] * y[3]) ** 1.5
    return [K * a / h0 + OMEGA * y[1], K * y[1] / h0 - OMEGA * y[0],
            K * b / h1 + OMEGA * y[3], K * y[3] / h1 - OMEGA * y[2]]


def follower_equilibrium() -> np.ndarray:
    """(u*, v*) of the follower's stable equilibrium: the leader's (Theorem 13), from brentq on eq. (9)."""
    f = lambda r: r**3 - R**2 * math.exp(2 * K1 * (r - KAPPA)) * r + K / OMEGA  # noqa: E731
    assert f(1e-9) > 0 > f(KAPPA)  # one root (the paper's conditions hold: 2 k1^2 R^2 = 8, kappa < 1.04)
    r0 = brentq(f, 1e-9, KAPPA, xtol=1e-15)
    rs = R * math.exp(K1 * (r0 - KAPPA))  # R*, the pursuer's limit radius
    return np.array([r0 * r0 / rs, r0 * math.sqrt(1.0 - (r0 / rs) ** 2)])  # psi* = arccos(r0*/R*)


def scipy_outcome(start, star, rp_max):
    """Label of one follower start by the reference and its own rule.

    * collided (-3): within 1e-3 R of the pursuer before t_final (terminal event);
    * settled (0): within SETTLE of (u*, v*) at t_final AND at every one of 301 times up to T_CHECK;
    * escaped (-2): at t_final beyond 1.001 rp_max, the largest pursuer radius over [50, T_CHECK] (by
      then the leader sits at its stable equilibrium, so r_p never exceeds it again), and still
      moving out at T_CHECK: with r > r_p, dr/dt = k (r - r_p cos psi)/d^3 > 0 for ever;
    * ambiguous (99) otherwise.
    Returns (label, distance to (u*, v*) at t_final, r at t_final).
    """

    def collide(t, y):
        rp = R * math.exp(K1 * (math.hypot(y[0], y[1]) - KAPPA))
        return math.hypot(y[2] - rp, y[3]) - 1e-3 * R

    collide.terminal = True
    ts = np.linspace(T_FINAL, T_CHECK, 301)
    sol = solve_ivp(pair_rhs, (0.0, T_CHECK), [KAPPA, 0.0, *start], method="DOP853", rtol=1e-10, atol=1e-12,
                    dense_output=True, events=collide)
    if sol.status == 1:
        return (COLLIDED if sol.t_events[0][0] <= T_FINAL else AMBIGUOUS), math.nan, math.nan
    assert sol.status == 0, sol.message
    path = sol.sol(ts)
    d = np.hypot(path[2] - star[0], path[3] - star[1])
    r = np.hypot(path[2], path[3])
    if np.all(d <= SETTLE):
        return 0, d[0], r[0]
    if r[0] > 1.001 * rp_max and r[-1] > r[0]:
        return ESCAPED, d[0], r[0]
    return AMBIGUOUS, d[0], r[0]


def boundary_cells(labels: np.ndarray) -> np.ndarray:
    """Boolean mask of cells with a 4-neighbour of another label."""
    edge = np.zeros(labels.shape, bool)
    dx = labels[:, 1:] != labels[:, :-1]
    dy = labels[1:, :] != labels[:-1, :]
    edge[:, 1:] |= dx
    edge[:, :-1] |= dx
    edge[1:, :] |= dy
    edge[:-1, :] |= dy
    return edge


@pytest.fixture(scope="module")
def setting():
    """The coarse engine map (40 x 40 over [-2, 2]^2), the leader table, the targets and the reference's
    equilibrium and largest late pursuer radius."""
    coarse = hk.basin(SPIRAL, "follower", kappa=KAPPA, psi0=0.0, grid=40, extent=(-2, 2, -2, 2), t_final=T_FINAL)
    table = leader_table(SPIRAL, (KAPPA, 0.0), T_FINAL)
    targets = hk.follower_equilibria(SPIRAL, kappa=KAPPA)
    star = follower_equilibrium()
    lead = solve_ivp(lambda t, y: pair_rhs(t, [*y, *y])[:2], (0.0, T_CHECK), [KAPPA, 0.0], method="DOP853",
                     rtol=1e-12, atol=1e-14, dense_output=True)
    rp_max = float(np.max(R * np.exp(K1 * (np.hypot(*lead.sol(np.linspace(50.0, T_CHECK, 8001))) - KAPPA))))
    # the leader has settled: the late pursuer radius is R* = R e^{k1 (r0* - kappa)} = 1.149
    assert rp_max == pytest.approx(R * math.exp(K1 * (np.hypot(*star) - KAPPA)), rel=1e-9)
    return {"coarse": coarse, "table": table, "targets": targets, "star": star, "rp_max": rp_max}


def compare(setting, pts, engine_labels, what):
    ref = [scipy_outcome(p, setting["star"], setting["rp_max"]) for p in pts]
    want = np.array([o[0] for o in ref])
    clear = want != AMBIGUOUS
    n_clear = int(clear.sum())
    print(f"\n{what}: {pts.shape[0]} starts, {n_clear} unambiguous for SciPy "
          f"({int(np.sum(want == 0))} settled, {int(np.sum(want == ESCAPED))} escaped, "
          f"{int(np.sum(want == COLLIDED))} collided), {pts.shape[0] - n_clear} ambiguous, "
          f"{int(np.sum(clear & (engine_labels != want)))} disagreements")
    bad = [(tuple(p), int(e), int(w), dd, rr) for p, e, w, (_, dd, rr) in zip(pts, engine_labels, want, ref)
           if w != AMBIGUOUS and e != w]
    assert not bad, bad
    return want


def test_engine_labels_at_boundary_cell_centres_equal_scipy(setting):
    """100 centres of cells with a neighbour of another label (h = 0.1)."""
    coarse = setting["coarse"]
    edge = boundary_cells(coarse.labels)
    X, Y = np.meshgrid(coarse.x, coarse.y)
    cand = np.stack([X[edge], Y[edge]], -1)
    step = max(1, cand.shape[0] // 100)  # spread over the whole boundary: every m-th in row-major order
    pts = cand[::step][:100]
    assert 90 <= pts.shape[0] <= 100
    res = label_followers(SPIRAL, setting["table"], pts, targets=setting["targets"], t_final=T_FINAL)
    np.testing.assert_array_equal(res.labels, coarse.labels[edge][::step][:100])  # = the map's labels there
    np.testing.assert_allclose([res.targets[0].u, res.targets[0].v], setting["star"], atol=1e-9)
    want = compare(setting, pts, res.labels, "boundary cell centres")
    assert np.sum(want != AMBIGUOUS) >= 90  # the comparison covers nearly the whole sample (measured: 100)
    assert np.sum(want == 0) >= 20 and np.sum(want == ESCAPED) >= 20  # it straddles the boundary (45 / 55)


def test_engine_labels_a_bisection_away_from_the_boundary_equal_scipy(setting):
    """50 pairs of neighbouring cells with different labels, bisected 5 times with the engine: 100 starts in
    pairs 0.1/32 = 3.1e-3 apart, one on each side of the engine's boundary."""
    coarse = setting["coarse"]
    lab = coarse.labels
    X, Y = np.meshgrid(coarse.x, coarse.y)
    pairs = [((X[i, j], Y[i, j]), (X[i, j + 1], Y[i, j + 1]), lab[i, j]) for i, j in zip(*np.nonzero(lab[:, 1:] != lab[:, :-1]))]
    pairs += [((X[i, j], Y[i, j]), (X[i + 1, j], Y[i + 1, j]), lab[i, j]) for i, j in zip(*np.nonzero(lab[1:] != lab[:-1]))]
    pairs = pairs[:: max(1, len(pairs) // 50)][:50]
    a, b = np.array([p[0] for p in pairs]), np.array([p[1] for p in pairs])
    la = np.array([p[2] for p in pairs])
    for _ in range(5):
        mid = 0.5 * (a + b)
        same = label_followers(SPIRAL, setting["table"], mid, targets=setting["targets"], t_final=T_FINAL).labels == la
        a, b = np.where(same[:, None], mid, a), np.where(same[:, None], b, mid)
    assert np.max(np.hypot(*(a - b).T)) < 3.2e-3
    pts = np.concatenate([a, b])
    res = label_followers(SPIRAL, setting["table"], pts, targets=setting["targets"], t_final=T_FINAL)
    assert np.all(res.labels[:50] != res.labels[50:])  # each pair straddles the engine's boundary
    want = compare(setting, pts, res.labels, "bisected pairs")
    assert np.sum(want != AMBIGUOUS) >= 90  # measured: 100
    # both members of a pair unambiguous for SciPy: SciPy puts the boundary between them as well
    both = (want[:50] != AMBIGUOUS) & (want[50:] != AMBIGUOUS)
    assert np.all(want[:50][both] != want[50:][both])
