"""Regions of attraction: Lyapunov ellipses, exact boundaries, and their agreement with brute force."""

import json

import numpy as np
import pytest
from scipy.integrate import solve_ivp

import herdkit as hk
from herdkit.cli import main
from herdkit.roa import lyapunov as lyap
from herdkit.roa import manifold
from herdkit.roa.basin import basin
from herdkit.roa.compare import compare_leader, compare_sweep

CIRCLE = hk.HerdingParams(k=1.0, omega=1.0, R=2.0, k1=0.0)  # paper Fig 12
SPIRAL = hk.HerdingParams(k=1.0, omega=2.0, R=2.0, k1=1.0)


@pytest.fixture(scope="module")
def circle_ellipse():
    return lyap.leader_ellipse(CIRCLE)


@pytest.fixture(scope="module")
def circle_exact():
    return manifold.circle_basin_boundary(CIRCLE)


@pytest.fixture(scope="module")
def circle_grid():
    return basin(CIRCLE, "circle", grid=120, t_final=200.0)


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
def paper_eq7_single(params, kappa):
    """Eq. (7) for one evader (the farthest), typed out independently of herdkit.dynamics."""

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
    f = paper_eq7_single(params, kappa)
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
def test_exact_polygon_matches_brute_force_grid(circle_exact, circle_grid):
    assert circle_exact.closed
    x, y = np.meshgrid(circle_grid.x, circle_grid.y)
    pts = np.stack([x, y], -1)
    disagree = circle_exact.contains(pts) != circle_grid.in_basin
    h = circle_grid.x[1] - circle_grid.x[0]
    for i, j in np.argwhere(disagree):
        assert manifold._distance_to_boundary(circle_exact.polygon, pts[i, j]) <= h * np.sqrt(2) / 2 + 1e-12
    assert circle_grid.area == pytest.approx(circle_exact.area, rel=0.02)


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
def test_kappa_sweep_admitted_starts_and_union_area():
    kappas = [0.1, 0.15, 0.2]  # where the ellipses do admit some starts (erratum E13)
    sweep = lyap.kappa_sweep(SPIRAL, kappas=kappas, n_angles=360)
    assert sweep.kappas.tolist() == kappas
    assert all(e.verified for e in sweep.ellipses)
    assert np.all(sweep.angle_fraction > 0.05) and np.all(sweep.angle_fraction < 1)
    # admitted starts really converge in a full simulation (the leader starts at radius kappa)
    i = int(np.flatnonzero(sweep.inside[1])[0])
    start = 0.15 * np.array([np.cos(sweep.psi0[1, i]), np.sin(sweep.psi0[1, i])])
    traj = hk.simulate(SPIRAL, [start], 300.0)  # the rate here is only 0.075
    from herdkit.equilibria import equilibria

    assert traj.final_radii[0] == pytest.approx(equilibria(SPIRAL, 0.15)[0].r, abs=1e-6)
    # union area: trapezoid of 2 pi kappa * fraction from kappa = 0, by hand
    arcs = [0.0] + [2 * np.pi * k * fr for k, fr in zip(kappas, sweep.angle_fraction)]
    ks = [0.0] + kappas
    by_hand = sum(0.5 * (arcs[j] + arcs[j + 1]) * (ks[j + 1] - ks[j]) for j in range(3))
    assert sweep.area == pytest.approx(by_hand, rel=1e-12)
    union_vs_grid = compare_sweep(SPIRAL, sweep, grid=40)
    assert 0 < union_vs_grid["union_over_grid"] < 0.05


def test_bad_roa_inputs():
    c = lyap.kappa_upper_bound(SPIRAL)
    with pytest.raises(ValueError, match=r"every kappa must lie in \(0, c\]"):
        lyap.kappa_sweep(SPIRAL, kappas=[0.5, c + 0.1])
    with pytest.raises(ValueError, match="no stable equilibrium"):
        lyap.leader_ellipse(hk.HerdingParams(k=1.0, omega=0.1, R=2.0, k1=0.0))
    with pytest.raises(ValueError, match="`kappa` must be positive"):
        lyap.leader_ellipse(SPIRAL, -1.0)
    with pytest.raises(TypeError, match="`ellipse` must be a LyapunovEllipse or a HerdingParams"):
        lyap.pi_roa_radius("ellipse")
    with pytest.raises(ValueError, match="must exceed 1"):
        lyap.kappa_upper_bound(hk.HerdingParams(k=1.0, omega=2.0, R=0.5, k1=1.0))


# ----------------------------------------------------------------- CLI
def run_cli(capsys, *argv):
    code = main(list(argv))
    out, err = capsys.readouterr()
    return code, out, err


FIG12 = ("--k1", "0", "--omega", "1")  # the paper's Fig 12 example: the circle law, k = 1, omega = 1, R = 2


def test_cli_roa_json(capsys, tmp_path):
    code, out, err = run_cli(capsys, "roa", *FIG12, "--method", "lyapunov", "--json", "--plot", str(tmp_path / "e.png"))
    obj = json.loads(out)
    assert code == 0
    for key in ("A", "area", "verified", "worst_margin", "pi_roa_radius"):
        assert key in obj
    assert obj["verified"] is True and (tmp_path / "e.png").exists()
    code, out, _ = run_cli(capsys, "roa", *FIG12, "--method", "manifold", "--json")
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
        ([*FIG12, "--plot", "/nonexistent-dir/a.png"], "does not exist"),
        (["--k1", "1", "--omega", "2", "--sweep", "1"], "`--sweep` must be at least 2"),
        (["--k1", "1", "--omega", "2", "--sweep", "4", "--kappa", "1"], "drop `--kappa`"),
    ],
)
def test_cli_roa_bad_input(capsys, argv, message):
    code, out, err = run_cli(capsys, "roa", *argv)
    assert code == 2 and message in err and out == "" and "Traceback" not in err


def test_cli_roa_compare_and_grid(capsys):
    code, out, _ = run_cli(capsys, "roa", *FIG12, "--compare", "--grid", "80", "--json")
    c = json.loads(out)["comparison"]
    assert code == 0
    assert 0 < c["ellipse_over_exact"] < 1 and c["ellipse"]["pi_roa_radius"] <= c["exact"]["pi_roa_radius"]
    assert c["grid"]["area"] == pytest.approx(c["exact"]["area"], rel=0.03)
    code, out, _ = run_cli(capsys, "roa", "--k1", "1", "--omega", "2", "--method", "grid", "--grid", "40", "--json")
    obj = json.loads(out)
    assert code == 0 and obj["case"] == "farthest" and obj["fraction"] > 0.5
    code, out, _ = run_cli(capsys, "roa", "--k1", "1", "--omega", "2", "--sweep", "3", "--compare", "--grid", "40", "--json")
    c = json.loads(out)["comparison"]
    assert code == 0 and set(c) >= {"union_area", "grid", "union_over_grid"} and c["grid"]["area"] > 3.0
