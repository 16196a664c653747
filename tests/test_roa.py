"""Regions of attraction: Lyapunov ellipses, exact boundaries, and their agreement with brute force."""

import itertools
import json
import math
from types import SimpleNamespace

import numpy as np
import pytest
from matplotlib.path import Path
from scipy.integrate import solve_ivp
from scipy.optimize import brentq
from scipy.spatial import cKDTree

import herdkit as hk
from herdkit.cli import main
from herdkit.roa import lyapunov as lyap
from herdkit.roa import manifold
from herdkit.roa.basin import basin
from herdkit.roa.compare import compare_leader, compare_sweep

CIRCLE = hk.HerdingParams(k=1.0, omega=1.0, R=2.0, k1=0.0)  # paper Fig 7
SPIRAL = hk.HerdingParams(k=1.0, omega=2.0, R=2.0, k1=1.0)


@pytest.fixture(scope="module")
def circle_ellipse():
    return lyap.leader_ellipse(CIRCLE)


@pytest.fixture(scope="module")
def circle_exact():
    return manifold.circle_basin_boundary(CIRCLE)


@pytest.fixture(scope="module")
def circle_grid():
    return basin(CIRCLE, "circle", grid=200, t_final=200.0)  # the README's 200^2 (about 1.5 s on 2 cores)


def circle_manifold_reference(k=1.0, omega=1.0, R=2.0, delta=1e-4):
    """The circle law's exact basin boundary computed here, independently of herdkit.roa.manifold.

    Eq. (6) with k1 = 0 typed out; the saddle (r_s1, psi_s1) from brentq on r^3 - R^2 r + k/omega on
    [R/sqrt 3, R] (Lemma 19) with cos psi = r/R; its stable direction from a central-difference
    Jacobian; both branches of the stable manifold integrated backwards (solve_ivp DOP853, rtol 1e-12)
    from 1e-8 off the saddle until they come within delta of the pursuer (R, 0), where both end; the
    polygon is branch 1 reversed + branch 2 (the closing chord near the pursuer misses an area of order
    delta^2). Returns (polygon (m, 2) with vertices 2e-3 apart, shoelace area of the fine polygon, least
    distance of the boundary from the target: the PI-ROA radius).
    """
    q = k / omega

    def f(t, y):
        du = y[0] - R
        h = (du * du + y[1] ** 2) ** 1.5
        return np.array([k * du / h + omega * y[1], k * y[1] / h - omega * y[0]])

    r1 = brentq(lambda r: r**3 - R * R * r + q, R / math.sqrt(3), R, xtol=1e-15)
    saddle = np.array([r1 * r1 / R, r1 * math.sqrt(1 - (r1 / R) ** 2)])
    J = np.column_stack([(f(0, saddle + 1e-7 * e) - f(0, saddle - 1e-7 * e)) / 2e-7 for e in np.eye(2)])
    lam, vec = np.linalg.eig(J)
    assert lam.real.min() < 0 < lam.real.max()  # a saddle
    s_dir = vec[:, np.argmin(lam.real)].real

    def near_pursuer(t, y):
        return math.hypot(y[0] - R, y[1]) - delta

    near_pursuer.terminal = True
    branches = []
    for sign in (1.0, -1.0):
        sol = solve_ivp(lambda t, y: -f(t, y), (0.0, 100.0), saddle + sign * 1e-8 * s_dir, method="DOP853",
                        rtol=1e-12, atol=1e-14, events=near_pursuer, dense_output=True)
        assert sol.status == 1  # ended at the pursuer
        t = np.unique(np.concatenate([np.linspace(0.0, sol.t[-1], 20001), sol.t]))
        branches.append(sol.sol(t).T)
    poly = np.concatenate([branches[0][::-1], branches[1]])
    x, y = poly[:, 0], poly[:, 1]
    area = 0.5 * abs(np.dot(x, np.roll(y, -1)) - np.dot(y, np.roll(x, -1)))
    pi_roa = float(np.min(np.hypot(x, y)))
    # resampled every 2e-3 of arc length for point tests (off the curve by ~1e-6 at most)
    s = np.concatenate([[0.0], np.cumsum(np.hypot(*np.diff(poly, axis=0).T))])
    s_new = np.linspace(0.0, s[-1], int(s[-1] / 2e-3) + 2)
    coarse = np.stack([np.interp(s_new, s, x), np.interp(s_new, s, y)], -1)
    return coarse, float(area), pi_roa


@pytest.fixture(scope="module")
def circle_reference():
    return circle_manifold_reference()


@pytest.fixture(scope="module")
def farthest_reference():
    """Brute-force S of paper Fig 2 computed here: the 40 x 40 cell centres of [-c, c]^2, each the farthest
    evader (kappa = its own radius), integrated together (eq. (6) typed out, solve_ivp DOP853 rtol 1e-10;
    the RMS error norm over 3200 components allows one trajectory ~60 times that), each compared with the
    equilibrium of its own kappa (eq. (9) solved by a vectorised sign scan and bisection). Settled at
    t means within 1e-3 R of it at t and at every later output time up to 200."""
    k, omega, R, k1 = 1.0, 2.0, 2.0, 1.0
    c = math.log(2 * k1**2 * R**2) / (2 * k1)
    n = 40
    x = -c + (np.arange(n) + 0.5) * 2 * c / n
    X, Y = np.meshgrid(x, x)
    pts = np.stack([X.ravel(), Y.ravel()], -1)
    kap = np.hypot(*pts.T)
    # roots of f(r) = r^3 - R^2 e^{2 k1 (r - kappa)} r + k/omega for every kappa at once
    f = lambda r: r**3 - R**2 * np.exp(2 * k1 * (r - kap[:, None])) * r + k / omega  # noqa: E731
    scan = np.linspace(1e-9, 10.0, 4001)[None, :]
    sign_changes = np.sum(np.diff(np.sign(f(scan)), axis=1) != 0, axis=1)
    assert np.all(sign_changes == 1)  # a single equilibrium for every kappa here (r in (0, 10])
    first = np.argmax(np.diff(np.sign(f(scan)), axis=1) != 0, axis=1)
    lo, hi = scan[0, first][:, None], scan[0, first + 1][:, None]
    for _ in range(60):
        mid = 0.5 * (lo + hi)
        pos = f(mid) > 0
        lo, hi = np.where(pos, mid, lo), np.where(pos, hi, mid)
    r0 = 0.5 * (lo + hi)[:, 0]
    rs = R * np.exp(k1 * (r0 - kap))
    star = np.stack([r0 * r0 / rs, r0 * np.sqrt(1 - (r0 / rs) ** 2)], -1)

    def rhs(t, y):
        u, v = y[0::2], y[1::2]
        rp = R * np.exp(k1 * (np.hypot(u, v) - kap))
        du = u - rp
        h = (du * du + v * v) ** 1.5
        out = np.empty_like(y)
        out[0::2] = k * du / h + omega * v
        out[1::2] = k * v / h - omega * u
        return out

    times = np.array([100.0, 150.0, 200.0])
    sol = solve_ivp(rhs, (0.0, 200.0), pts.ravel(), method="DOP853", rtol=1e-10, atol=1e-12, t_eval=times)
    assert sol.status == 0
    end = sol.y.reshape(-1, 2, times.size)
    d = np.hypot(end[:, 0] - star[:, :1], end[:, 1] - star[:, 1:])
    inside = d <= 1e-3 * R
    settled = {t: np.all(inside[:, j:], axis=1).reshape(n, n) for j, t in enumerate(times)}
    return {"c": c, "h": 2 * c / n, "x": x, "disc": (np.hypot(X, Y) <= c), "settled": settled, "d": d}


# ----------------------------------------------------------------- known answer
def test_estimator_recovers_a_known_elliptic_basin():
    """ẏ = −y (1 − |T⁻¹y|²): the basin is the ellipse |T⁻¹y| < 1 and V̇ < 0 exactly there
    for every quadratic V, so the best ellipse is the basin itself."""
    T = np.array([[2.0, 0.5], [0.0, 0.7]])
    Ti = np.linalg.inv(T)

    def f(y):
        x = y @ Ti.T
        return -y * (1.0 - np.sum(x * x, axis=-1))[:, None]

    ell = lyap.optimise_ellipse(f, np.zeros(2), -np.eye(2))
    exact_area = np.pi * abs(np.linalg.det(T))
    assert ell.verified
    assert ell.area <= exact_area
    assert ell.area == pytest.approx(exact_area, rel=2e-3)
    np.testing.assert_allclose(ell.A, Ti.T @ Ti, rtol=5e-3, atol=5e-3)
    # the fixed Lyapunov-equation shape (a circle here) is much worse: shape optimisation matters
    assert ell.fixed_shape_area == pytest.approx(np.pi * np.min(np.linalg.svd(T)[1]) ** 2, rel=1e-3)
    assert ell.fixed_shape_area < 0.4 * ell.area


def test_unstable_jacobian_is_refused():
    with pytest.raises(ValueError, match="not asymptotically stable"):
        lyap.optimise_ellipse(lambda y: y, np.zeros(2), np.eye(2))


def test_field_no_level_set_can_certify_is_refused():
    # a Hurwitz Jacobian is claimed, but the field pushes outwards like |x|^(1/2) at every scale
    def f(y):
        r = np.linalg.norm(y, axis=-1, keepdims=True)
        return -y + y / np.sqrt(np.maximum(r, 1e-300))

    with pytest.raises(ValueError, match="no level set of the Lyapunov-equation ellipse"):
        lyap.optimise_ellipse(f, np.zeros(2), -np.eye(2))


def test_optimiser_failure_and_bad_options_are_errors():
    with pytest.raises(ValueError, match="did not converge"):
        lyap.leader_ellipse(CIRCLE, maxiter=2)
    with pytest.raises(ValueError, match="`n_verify` must be an integer of at least 10000"):
        lyap.leader_ellipse(CIRCLE, n_verify=10)
    with pytest.raises(ValueError, match="`margin` must be a finite number >= 0"):
        lyap.leader_ellipse(CIRCLE, margin=-1.0)
    with pytest.raises(ValueError, match="`n_angles` must be at least 8"):
        lyap.kappa_sweep(SPIRAL, 3, n_angles=0)
    # a float count is refused, not read as one kappa value
    with pytest.raises(TypeError, match="`n` must be an integer"):
        lyap.kappa_sweep(SPIRAL, 16.0)


def test_ellipse_excludes_the_other_equilibria():
    three = hk.HerdingParams(k=1.0, omega=2.0, R=2.0, k1=0.1)
    ell = lyap.leader_ellipse(three, 1.0)
    from herdkit.equilibria import equilibria

    assert ell.verified
    assert not np.any(ell.contains(np.array([e.uv for e in equilibria(three, 1.0)[1:]])))


def test_compare_leader_with_and_without_a_saddle():
    out = compare_leader(hk.HerdingParams(k=1.0, omega=2.0, R=2.0, k1=0.1), 1.0)
    assert out["exact"]["closed"] and 0 < out["ellipse_over_exact"] < 1
    out = compare_leader(SPIRAL, 1.0)
    assert out["exact"] is None and "no saddle" in out["exact_unavailable"]


# ----------------------------------------------------------------- herding ellipses
def paper_eq6_single(params, kappa):
    """Eq. (6) for one evader (the farthest), typed out independently of herdkit.dynamics."""

    def f(w):
        u, v = w[:, 0], w[:, 1]
        rp = params.R * np.exp(params.k1 * (np.hypot(u, v) - kappa))
        h = ((u - rp) ** 2 + v**2) ** 1.5
        return np.stack([params.k * (u - rp) / h + params.omega * v, params.k * v / h - params.omega * u], -1)

    return f


@pytest.mark.parametrize("which", ["circle", "spiral"])
def test_reported_ellipses_verify_on_10k_random_boundary_points(which, circle_ellipse):
    ell = circle_ellipse if which == "circle" else lyap.leader_ellipse(SPIRAL, 1.0)
    params, kappa = (CIRCLE, 0.0) if which == "circle" else (SPIRAL, 1.0)
    assert ell.verified and ell.worst_margin < 0 and ell.n_checked >= 10_000
    f = paper_eq6_single(params, kappa)
    # independent re-check at random angles (not the verification's own grid)
    rng = np.random.default_rng(1)
    theta = rng.uniform(0, 2 * np.pi, 10_000)
    L = np.linalg.cholesky(ell.A)
    w = np.linalg.solve(L.T, np.stack([np.cos(theta), np.sin(theta)])).T
    np.testing.assert_allclose(np.einsum("ij,jk,ik->i", w, ell.A, w), 1.0)
    vdot = 2 * np.einsum("ij,jk,ik->i", w, ell.A, f(ell.center + w))
    assert np.all(vdot < 0)
    inner = w * np.sqrt(rng.uniform(1e-4, 1, size=(10_000, 1)))
    assert np.all(2 * np.einsum("ij,jk,ik->i", inner, ell.A, f(ell.center + inner)) < 0)
    # centred on the stable equilibrium of the theory module
    from herdkit.equilibria import equilibria

    eq = equilibria(params, None if which == "circle" else 1.0)[0]
    np.testing.assert_allclose(ell.center, eq.uv, atol=1e-12)
    assert ell.area > ell.fixed_shape_area  # the optimisation improved on the start
    assert np.all(np.linalg.eigvalsh(ell.A) > 0)


def test_points_inside_the_ellipse_converge_in_simulation():
    ell = lyap.leader_ellipse(SPIRAL, 1.0)
    f = lyap.leader_field(SPIRAL, 1.0)
    rng = np.random.default_rng(0)
    # boundary points and interior points at random angles and radii of the verified ellipse
    L = np.linalg.cholesky(ell.A)
    theta = rng.uniform(0, 2 * np.pi, 16)
    edge = np.linalg.solve(L.T, np.stack([np.cos(theta), np.sin(theta)])).T
    w = np.concatenate([ell.boundary(16), ell.center + np.sqrt(rng.uniform(size=(16, 1))) * edge])
    assert np.all(ell.contains(w * (1 - 1e-9) + ell.center * 1e-9))
    for start in w:
        sol = solve_ivp(lambda t, y: f(y[None])[0], (0, 40), start, method="DOP853", rtol=1e-9, atol=1e-11)
        assert np.hypot(*(sol.y[:, -1] - ell.center)) < 1e-6


def test_grid_points_inside_circle_ellipse_all_in_basin(circle_ellipse, circle_grid):
    x, y = np.meshgrid(circle_grid.x, circle_grid.y)
    inside = circle_ellipse.contains(np.stack([x, y], -1))
    assert inside.sum() > 100
    assert np.all(circle_grid.in_basin[inside])


def test_pi_roa_radius_is_the_intersection_of_rotations(circle_ellipse):
    rho = lyap.pi_roa_radius(circle_ellipse)
    thetas = np.linspace(0, 2 * np.pi, 360, endpoint=False)
    rotations = [lyap.rotated(circle_ellipse, t) for t in thetas]
    ring = lambda r: r * np.stack([np.cos(thetas), np.sin(thetas)], -1)  # noqa: E731
    assert all(e.contains(ring(0.999 * rho)).all() for e in rotations)
    assert not all(e.contains(ring(1.01 * rho)).all() for e in rotations)
    # the radius does not depend on the rotation (1.5272 once broke the bracketing)
    for theta in (0.0, 1.5272, np.pi, 5.0):
        assert lyap.pi_roa_radius(lyap.rotated(circle_ellipse, theta)) == pytest.approx(rho, rel=1e-9)
    # target outside the ellipse: no centred disc fits
    shifted = lyap.LyapunovEllipse(**{**circle_ellipse.__dict__, "center": np.array([3.0, 0.0])})
    assert lyap.pi_roa_radius(shifted) == 0.0


# ----------------------------------------------------------------- exact boundary
def test_exact_polygon_matches_brute_force_grid(circle_exact, circle_grid, circle_reference):
    """README: "the exact polygon and the brute-force grid agree cell for cell at 200^2".

    Required: at 200^2 (t_final = 200, the engine's labels at the cell centres) the polygon's
    containment of each of the 40 000 centres equals the grid's in-basin label, with NO
    disagreement at all -- not even among the 767 cells within h/sqrt 2 of the boundary (a superset
    of those it passes through), the only ones where a centre test may legitimately differ from the
    region (measured: 0 disagreements).
    The polygon itself is checked against the boundary computed here (circle_manifold_reference).
    """
    assert circle_exact.closed and [b.end for b in circle_exact.branches] == ["singularity", "singularity"]
    assert circle_grid.grid == 200
    poly_ref, area_ref, pi_roa_ref = circle_reference
    # herdkit's polygon = the independent one: area (measured 2e-7 apart) and least radius (3e-7)
    assert circle_exact.area == pytest.approx(area_ref, rel=2e-6)
    assert circle_exact.pi_roa_radius == pytest.approx(pi_roa_ref, abs=2e-6)
    x, y = np.meshgrid(circle_grid.x, circle_grid.y)
    pts = np.stack([x, y], -1).reshape(-1, 2)
    h = circle_grid.x[1] - circle_grid.x[0]
    # distance of each centre from the boundary (vertices 2e-3 = h/10 apart, so a vertex distance is
    # at most h/20 above the true one)
    seg = float(np.max(np.hypot(*np.diff(poly_ref, axis=0).T)))
    assert seg < h / 5
    dist = cKDTree(poly_ref).query(pts)[0]
    crossed = dist <= h / math.sqrt(2) + seg / 2  # every cell the boundary passes through is among these
    in_ref = Path(poly_ref).contains_points(pts)
    in_exact = circle_exact.contains(pts)
    # the two polygons may only differ on centres closer than their vertex spacing (measured: nowhere)
    assert not (in_exact != in_ref)[dist > seg].any(), int(np.sum(in_exact != in_ref))
    in_grid = circle_grid.in_basin.ravel()
    assert np.all(circle_grid.labels != -1)  # nothing undecided
    disagree = in_grid != in_exact
    assert not disagree[~crossed].any()  # outside the boundary cells: none (the weaker requirement)
    assert int(disagree.sum()) == 0, f"{int(disagree.sum())} of {disagree.size} cells disagree ({int(crossed.sum())} boundary cells)"
    assert crossed.sum() > 700, crossed.sum()  # the claim is not empty: 767 cells may straddle the boundary
    # areas: with every centre right, the grid (h^2 per centre inside) can differ from the area only by
    # the boundary cells' share: |difference| <= (boundary cells) h^2 = 0.31; measured 4.5e-4
    assert abs(circle_grid.area - area_ref) <= crossed.sum() * h * h


def test_exact_boundary_is_an_invariant_curve(circle_exact):
    """Points on the manifold flow into the saddle: forward-integrating one lands on it."""
    f = lyap.leader_field(CIRCLE)
    branch = circle_exact.branches[0].points
    start = branch[len(branch) // 3]
    sol = solve_ivp(lambda t, y: f(y[None])[0], (0, 1.0), start, method="DOP853", rtol=1e-12, atol=1e-14,
                    dense_output=True)
    path = sol.sol(np.linspace(0, 1.0, 40)).T
    assert np.hypot(*(path[-1] - path[0])) > 0.05  # it really moved along the curve
    # the forward path stays on the traced branch (distance to its segments)
    d = [manifold._distance_to_boundary(branch, p) for p in path]
    assert max(d) < 1e-5


def test_ellipse_is_inside_the_exact_basin(circle_ellipse, circle_exact):
    assert np.all(circle_exact.contains(circle_ellipse.boundary(2000)))
    assert circle_ellipse.area < circle_exact.area
    assert lyap.pi_roa_radius(circle_ellipse) <= circle_exact.pi_roa_radius
    assert circle_exact.pi_roa_radius == pytest.approx(1.3697, abs=2e-3)


def test_spiral_leader_with_a_saddle_and_without():
    three = hk.HerdingParams(k=1.0, omega=2.0, R=2.0, k1=0.1)  # three roots at kappa = 1 (outside the conditions)
    exact = manifold.leader_basin_boundary(three, 1.0)
    assert exact.closed and exact.area > 0
    f = lyap.leader_field(three, 1.0)
    # points on either side of the polygon: inside converge to the stable point, outside do not
    rng = np.random.default_rng(2)
    edge = exact.polygon[rng.choice(len(exact.polygon) - 1, 6, replace=False)]
    for p in edge:
        for scale in (0.97, 1.03):
            start = exact.stable + scale * (p - exact.stable)
            if np.hypot(*(start - exact.polygon[0])) < 0.05:
                continue  # too close to the pursuer's singular point
            sol = solve_ivp(lambda t, y: f(y[None])[0], (0, 400), start, method="DOP853", rtol=1e-10, atol=1e-12)
            converged = np.hypot(*(sol.y[:, -1] - exact.stable)) < 1e-4
            assert converged == bool(exact.contains(start)), (start, scale)
    with pytest.raises(ValueError, match="has no saddle"):
        manifold.leader_basin_boundary(SPIRAL, 1.0)


# ----------------------------------------------------------------- kappa sweep
def exact_arc_fraction(ell, kappa):
    """Exact fraction of the circle r = kappa inside the ellipse (w - c)^T A (w - c) <= 1, and its number of arcs.

    Q(psi) = (kappa e(psi) - c)^T A (kappa e(psi) - c) - 1 is a trigonometric polynomial of degree 2
    (at most 4 zeros): a 20 001-point scan brackets each zero, brentq refines it, and the fraction is
    the measure of {Q < 0} between consecutive zeros.
    """
    A, c = np.asarray(ell.A), np.asarray(ell.center)

    def Q(psi):
        w = kappa * np.stack([np.cos(psi), np.sin(psi)], -1) - c
        return np.einsum("...i,ij,...j->...", w, A, w) - 1.0

    psi = np.linspace(-np.pi, np.pi, 20001)
    qv = Q(psi)
    flips = np.flatnonzero(np.sign(qv[1:]) != np.sign(qv[:-1]))
    zeros = [brentq(lambda s: float(Q(np.array(s))), psi[i], psi[i + 1], xtol=1e-15) for i in flips]
    ends = [-np.pi, *zeros, np.pi]
    measure = sum(b - a for a, b in itertools.pairwise(ends) if Q(np.array(0.5 * (a + b))) < 0)
    return measure / (2 * np.pi), len(zeros) // 2, float(qv.min())


def test_kappa_sweep_admitted_starts_and_union_area(farthest_reference):
    kappas = [0.1, 0.15, 0.2]  # where the ellipses do admit some starts (erratum E13)
    n_angles = 360
    sweep = lyap.kappa_sweep(SPIRAL, kappas=kappas, n_angles=n_angles)
    assert sweep.kappas.tolist() == kappas
    assert all(e.verified for e in sweep.ellipses)
    from herdkit.equilibria import equilibria

    exact_fraction, bounds = [], []
    for j, (kappa, ell) in enumerate(zip(kappas, sweep.ellipses)):
        # Omega0(kappa) really is a Lyapunov sublevel set of eq. (6) (typed out in paper_eq6_single):
        # V' < 0 on 20 000 boundary points and on 20 000 points inside
        f = paper_eq6_single(SPIRAL, kappa)
        theta = np.linspace(0, 2 * np.pi, 20000, endpoint=False)
        w = np.linalg.solve(np.linalg.cholesky(ell.A).T, np.stack([np.cos(theta), np.sin(theta)])).T
        for scale in (1.0, np.sqrt(np.linspace(1e-4, 1, 20000))[:, None]):
            ws = w * scale
            assert np.all(2 * np.einsum("ij,jk,ik->i", ws, ell.A, f(ell.center + ws)) < 0)
        # the admitted fraction against the exact arcs: a sampled arc of length L holds floor or ceil of
        # L/h of the n_angles samples, so |sampled - exact| < (number of arcs)/n_angles
        frac, n_arcs, _ = exact_arc_fraction(ell, kappa)
        assert n_arcs >= 1
        assert abs(sweep.angle_fraction[j] - frac) < n_arcs / n_angles, (kappa, sweep.angle_fraction[j], frac)
        exact_fraction.append(frac)
        bounds.append(n_arcs / n_angles)
        # every admitted start converges (the leader starts at radius kappa: kappa = r0(0) holds), by
        # solve_ivp on eq. (6) typed out, all starts of one kappa at once; rate ~0.07, so t = 300
        starts = kappa * np.stack([np.cos(sweep.psi0[j]), np.sin(sweep.psi0[j])], -1)[sweep.inside[j]]
        assert np.array_equal(sweep.inside[j], ell.contains(kappa * np.stack([np.cos(sweep.psi0[j]),
                                                                              np.sin(sweep.psi0[j])], -1)))

        def rhs(t, y, kappa=kappa):
            u, v = y[0::2], y[1::2]
            rp = SPIRAL.R * np.exp(SPIRAL.k1 * (np.hypot(u, v) - kappa))
            h = ((u - rp) ** 2 + v**2) ** 1.5
            out = np.empty_like(y)
            out[0::2] = SPIRAL.k * (u - rp) / h + SPIRAL.omega * v
            out[1::2] = SPIRAL.k * v / h - SPIRAL.omega * u
            return out

        end = solve_ivp(rhs, (0, 300.0), starts.ravel(), method="DOP853", rtol=1e-10, atol=1e-12).y[:, -1]
        g = lambda r, kappa=kappa: r**3 - SPIRAL.R**2 * math.exp(2 * SPIRAL.k1 * (r - kappa)) * r + SPIRAL.k / SPIRAL.omega  # noqa: E501
        r_star = brentq(g, 1e-9, kappa + 1.0, xtol=1e-15)  # g(0+) > 0 > g(kappa + 1); one root here
        rs = SPIRAL.R * math.exp(SPIRAL.k1 * (r_star - kappa))
        star = np.array([r_star * r_star / rs, r_star * math.sqrt(1 - (r_star / rs) ** 2)])
        assert np.max(np.hypot(*(end.reshape(-1, 2) - star).T)) < 1e-6
        np.testing.assert_allclose(equilibria(SPIRAL, kappa)[0].uv, star, atol=1e-10)
    # measured: 0.1639, 0.1500, 0.0833 of the angles; exact arcs 0.1624, 0.1520, 0.0827 (one arc each,
    # so each within 1/360 = 0.0028)
    # union area: trapezoid of 2 pi kappa * fraction from kappa = 0, by hand, and with the exact arcs
    # (differs by at most the trapezoid of 2 pi kappa * (arcs/n_angles))
    trap = lambda vals: sum(0.5 * (a + b) * (kb - ka) for a, b, ka, kb in  # noqa: E731
                            zip([0.0, *vals[:-1]], vals, [0.0, *kappas[:-1]], kappas))
    arcs = [2 * np.pi * k * fr for k, fr in zip(kappas, sweep.angle_fraction)]
    assert sweep.area == pytest.approx(trap(arcs), rel=1e-12)
    exact_area = trap([2 * np.pi * k * fr for k, fr in zip(kappas, exact_fraction)])
    assert abs(sweep.area - exact_area) <= trap([2 * np.pi * k * b for k, b in zip(kappas, bounds)])
    # ... against the brute-force S on 40^2 cells over [-c, c]^2 restricted to the disc r <= c: every disc
    # cell settles by t = 100 in the independent reference (farthest_reference), so S's grid area is
    # (disc cells) h^2 = 1264 h^2 = 3.41602, and the ratio is the union's area over it
    union_vs_grid = compare_sweep(SPIRAL, sweep, grid=40)
    ref = farthest_reference
    assert union_vs_grid["c"] == pytest.approx(ref["c"], rel=1e-15)
    s_cells = int(np.sum(ref["settled"][100.0] & ref["disc"]))
    assert s_cells == int(ref["disc"].sum()) == 1264
    assert union_vs_grid["grid"]["undecided"] == 0
    assert union_vs_grid["grid"]["area"] == pytest.approx(s_cells * ref["h"] ** 2, rel=1e-12)
    assert union_vs_grid["union_over_grid"] == pytest.approx(sweep.area / (s_cells * ref["h"] ** 2), rel=1e-12)


def test_bad_roa_inputs():
    c = lyap.kappa_upper_bound(SPIRAL)
    with pytest.raises(ValueError, match=r"every kappa must lie in \(0, c\]"):
        lyap.kappa_sweep(SPIRAL, kappas=[0.5, c + 0.1])
    with pytest.raises(ValueError, match="no stable equilibrium"):
        lyap.leader_ellipse(hk.HerdingParams(k=1.0, omega=0.1, R=2.0, k1=0.0))
    with pytest.raises(ValueError, match="`kappa` must be positive"):
        lyap.leader_ellipse(SPIRAL, -1.0)
    with pytest.raises(TypeError, match="`ellipse` must be a LyapunovEllipse, a HerdingParams or a Model"):
        lyap.pi_roa_radius("ellipse")
    with pytest.raises(ValueError, match="must exceed 1"):
        lyap.kappa_upper_bound(hk.HerdingParams(k=1.0, omega=2.0, R=0.5, k1=1.0))


# ----------------------------------------------------------------- CLI
def run_cli(capsys, *argv):
    code = main(list(argv))
    out, err = capsys.readouterr()
    return code, out, err


FIG7 = ("--k1", "0", "--omega", "1")  # the paper's Fig 7 example: the circle law, k = 1, omega = 1, R = 2


def test_cli_roa_json(capsys, tmp_path):
    code, out, err = run_cli(capsys, "roa", *FIG7, "--method", "lyapunov", "--json", "--plot", str(tmp_path / "e.png"))
    obj = json.loads(out)
    assert code == 0
    for key in ("A", "area", "verified", "worst_margin", "pi_roa_radius"):
        assert key in obj
    assert obj["verified"] is True and (tmp_path / "e.png").exists()
    code, out, _ = run_cli(capsys, "roa", *FIG7, "--method", "manifold", "--json")
    obj = json.loads(out)
    assert obj["closed"] and len(obj["boundary"]) > 100 and obj["pi_roa_radius"] > 1.3
    code, out, _ = run_cli(capsys, "roa", "--method", "lyapunov", "--k1", "1", "--omega", "2", "--kappa", "1", "--json")
    obj = json.loads(out)
    assert obj["verified"] and "pi_roa_radius" not in obj and obj["kappa"] == 1.0
    # the defaults are the paper's worked example: the same ellipse as --k1 1 --omega 2 --kappa 1
    code, out_default, _ = run_cli(capsys, "roa", "--json")
    assert code == 0 and json.loads(out_default)["A"] == obj["A"]


@pytest.mark.parametrize(
    "argv, message",
    [
        (["--k1", "0", "--omega", "0.1"], "no stable equilibrium"),
        (["--k1", "0", "--kappa", "1"], "only apply to the spiral law"),
        (["--compare"], "`--compare` for the spiral law needs `--sweep N`"),
        (["--k1", "1", "--omega", "2", "--sweep", "4", "--method", "manifold"], "`--sweep` only applies"),
        (["--method", "manifold", "--k1", "1", "--omega", "2", "--kappa", "1"], "has no saddle"),
        ([*FIG7, "--plot", "/nonexistent-dir/a.png"], "does not exist"),
        (["--k1", "1", "--omega", "2", "--sweep", "1"], "`--sweep` must be at least 2"),
        (["--k1", "1", "--omega", "2", "--sweep", "4", "--kappa", "1"], "drop `--kappa`"),
    ],
)
def test_cli_roa_bad_input(capsys, argv, message):
    code, out, err = run_cli(capsys, "roa", *argv)
    assert code == 2 and message in err and out == "" and "Traceback" not in err


def test_cli_roa_compare_and_grid(capsys, circle_reference, farthest_reference):
    """The numbers `herdkit roa --compare` and `--method grid` print, against references computed here."""
    code, out, _ = run_cli(capsys, "roa", *FIG7, "--compare", "--grid", "80", "--json")
    obj = json.loads(out)
    c = obj["comparison"]
    assert code == 0
    poly_ref, area_ref, pi_roa_ref = circle_reference
    # exact basin and PI-ROA radius: the independent stable-manifold polygon (measured 2e-7 and 3e-7 apart)
    assert c["exact"]["closed"]
    assert c["exact"]["area"] == pytest.approx(area_ref, rel=2e-6)
    assert c["exact"]["pi_roa_radius"] == pytest.approx(pi_roa_ref, abs=2e-6)
    # the ellipse: area pi/sqrt(det A) of the printed A; its PI-ROA radius is the least distance from the
    # target to its boundary (the intersection of all its rotations about the target), sampled at 2e5 angles
    A, centre = np.array(obj["A"]), np.array(obj["center"])
    assert c["ellipse"]["verified"] and c["ellipse"]["area"] == pytest.approx(np.pi / np.sqrt(np.linalg.det(A)), rel=1e-12)
    theta = np.linspace(0, 2 * np.pi, 200_000, endpoint=False)
    edge = centre + np.linalg.solve(np.linalg.cholesky(A).T, np.stack([np.cos(theta), np.sin(theta)])).T
    assert c["ellipse"]["pi_roa_radius"] == pytest.approx(np.min(np.hypot(*edge.T)), abs=1e-8)
    assert c["ellipse_over_exact"] == pytest.approx(c["ellipse"]["area"] / area_ref, rel=2e-6)
    assert c["ellipse"]["pi_roa_radius"] < c["exact"]["pi_roa_radius"]  # the ellipse is inside the basin
    # the 80^2 grid: exactly h^2 per cell centre inside the independent polygon (cell for cell, as at
    # 200^2; only a centre within the polygons' ~1e-6 disagreement of the boundary could excuse a
    # difference, and there is none)
    h = 4.0 / 80
    x = -2.0 + (np.arange(80) + 0.5) * h
    pts = np.stack(np.meshgrid(x, x), -1).reshape(-1, 2)
    inside = Path(poly_ref).contains_points(pts)
    near = pts[cKDTree(poly_ref).query(pts)[0] <= 2e-3]  # candidates; their exact distance to the segments:
    a, b = poly_ref[:-1], poly_ref[1:]
    s = np.clip(np.einsum("pij,ij->pi", near[:, None] - a, b - a) / np.sum((b - a) ** 2, -1), 0, 1)
    d_seg = np.min(np.hypot(*(near[:, None] - (a + s[..., None] * (b - a))).transpose(2, 0, 1)), axis=1)
    close = int(np.sum(d_seg <= 1e-5))  # the polygons agree to ~1e-6; closer centres may go either way
    assert close == 0, d_seg.min()  # measured: the closest centre is 5.8e-4 from the boundary
    assert c["grid"]["undecided"] == 0 and c["grid_cells_disagreeing_with_exact"] == 0
    assert c["grid"]["area"] == pytest.approx(inside.sum() * h * h, rel=1e-12)  # 3183 cells: 7.9575

    # spiral law, brute-force S over [-c, c]^2 (kappa = each cell's own radius), t_final = 200: every cell
    # settles in the independent reference (farthest_reference)
    ref = farthest_reference
    code, out, _ = run_cli(capsys, "roa", "--k1", "1", "--omega", "2", "--method", "grid", "--grid", "40", "--json")
    obj = json.loads(out)
    assert code == 0 and obj["case"] == "farthest" and obj["extent"] == pytest.approx([-ref["c"], ref["c"]] * 2)
    assert np.all(ref["settled"][200.0])
    assert obj["counts"]["equilibrium_0"] == int(ref["settled"][200.0].sum()) == 1600 and obj["fraction"] == 1.0

    # --sweep 3: kappa = c/3, ~2c/3, ~c; no start on r = kappa lies in Omega0(kappa) (erratum E13): the
    # printed ellipses stay off each circle (min of Q over the circle > 0), so the union is empty
    code, out, _ = run_cli(capsys, "roa", "--k1", "1", "--omega", "2", "--sweep", "3", "--compare", "--grid", "40", "--json")
    obj = json.loads(out)
    c = obj["comparison"]
    assert code == 0 and obj["all_verified"]
    np.testing.assert_allclose(obj["kappas"], np.linspace(ref["c"] / 3, ref["c"] * (1 - 1e-9), 3), rtol=1e-12)
    for kappa, ell in zip(obj["kappas"], obj["ellipses"]):
        frac, n_arcs, q_min = exact_arc_fraction(SimpleNamespace(A=ell["A"], center=ell["center"]), kappa)
        assert frac == 0.0 and n_arcs == 0 and q_min > 0
    assert obj["angle_fraction"] == [0.0, 0.0, 0.0] and c["union_area"] == 0.0 and c["union_over_grid"] == 0.0
    disc = ref["settled"][200.0] & ref["disc"]
    assert c["grid"]["undecided"] == 0
    assert c["grid"]["area"] == pytest.approx(disc.sum() * ref["h"] ** 2, rel=1e-12)  # 1264 h^2 = 3.41602
