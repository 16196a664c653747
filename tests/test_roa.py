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

CIRCLE = hk.HerdingParams(k=1.0, omega=1.0, R=2.0)  # paper Fig 12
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


def test_unverifiable_start_is_refused():
    with pytest.raises(ValueError, match="not asymptotically stable"):
        lyap.optimise_ellipse(lambda y: y, np.zeros(2), np.eye(2))


# ----------------------------------------------------------------- herding ellipses
@pytest.mark.parametrize("which", ["circle", "spiral"])
def test_reported_ellipses_verify_on_10k_boundary_points(which, circle_ellipse):
    ell = circle_ellipse if which == "circle" else lyap.leader_ellipse(SPIRAL, 1.0)
    params, kappa = (CIRCLE, 0.0) if which == "circle" else (SPIRAL, 1.0)
    assert ell.verified and ell.worst_margin < 0 and ell.n_checked >= 10_000
    f = lyap.leader_field(params, kappa)
    # independent re-check: V̇ = 2 wᵀA f on 10⁴ boundary points and a filled interior
    w = lyap.ellipse_boundary(ell.A, 10_000)
    vdot = 2 * np.einsum("ij,jk,ik->i", w, ell.A, f(ell.center + w))
    assert np.all(vdot < 0)
    inner = (np.linspace(0.02, 1, 50)[:, None, None] * w[None, ::20]).reshape(-1, 2)
    assert np.all(2 * np.einsum("ij,jk,ik->i", inner, ell.A, f(ell.center + inner)) < 0)
    # centred on the stable equilibrium of the theory module
    from herdkit.equilibria import equilibria

    eq = equilibria(params, None if which == "circle" else 1.0)[0]
    np.testing.assert_allclose(ell.center, eq.uv, atol=1e-12)
    assert ell.area > ell.fixed_shape_area  # the optimisation improved on the start


def test_points_inside_the_ellipse_converge_in_simulation():
    ell = lyap.leader_ellipse(SPIRAL, 1.0)
    f = lyap.leader_field(SPIRAL, 1.0)
    rng = np.random.default_rng(0)
    # boundary points and random interior points of the verified ellipse
    w = np.concatenate([ell.boundary(16), ell.center + (rng.uniform(size=(16, 1)) ** 0.5) * (ell.boundary(16) - ell.center)])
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
    # just inside converges to the stable point, just outside does not
    for scale, converges in ((0.97, True), (1.03, False)):
        start = exact.saddle * scale
        sol = solve_ivp(lambda t, y: f(y[None])[0], (0, 300), start, method="DOP853", rtol=1e-10, atol=1e-12)
        assert (np.hypot(*(sol.y[:, -1] - exact.stable)) < 1e-4) == converges
    with pytest.raises(ValueError, match="has no saddle"):
        manifold.leader_basin_boundary(SPIRAL, 1.0)


# ----------------------------------------------------------------- kappa sweep
def test_kappa_sweep_structure():
    sweep = lyap.kappa_sweep(SPIRAL, [0.2, 0.5, 1.0], n_angles=180)
    assert sweep.kappas.tolist() == [0.2, 0.5, 1.0]
    assert all(e.verified for e in sweep.ellipses)
    for kappa, ell, row, psi in zip(sweep.kappas, sweep.ellipses, sweep.inside, sweep.psi0):
        starts = kappa * np.stack([np.cos(psi), np.sin(psi)], -1)
        np.testing.assert_array_equal(row, ell.contains(starts))
    assert 0 <= sweep.area <= np.pi * 1.0**2


def test_bad_roa_inputs():
    c = lyap.kappa_upper_bound(SPIRAL)
    with pytest.raises(ValueError, match=r"every kappa must lie in \[0, c\]"):
        lyap.kappa_sweep(SPIRAL, [0.5, c + 0.1])
    with pytest.raises(ValueError, match="no stable equilibrium"):
        lyap.leader_ellipse(hk.HerdingParams(k=1.0, omega=0.1, R=2.0))
    with pytest.raises(ValueError, match="`kappa`"):
        lyap.leader_ellipse(SPIRAL)
    with pytest.raises(ValueError, match="must exceed 1"):
        lyap.kappa_upper_bound(hk.HerdingParams(k=1.0, omega=2.0, R=0.5, k1=1.0))


# ----------------------------------------------------------------- CLI
def run_cli(capsys, *argv):
    code = main(list(argv))
    out, err = capsys.readouterr()
    return code, out, err


def test_cli_roa_json(capsys, tmp_path):
    code, out, err = run_cli(capsys, "roa", "--method", "lyapunov", "--json", "--plot", str(tmp_path / "e.png"))
    obj = json.loads(out)
    assert code == 0
    for key in ("A", "area", "verified", "worst_margin", "pi_roa_radius"):
        assert key in obj
    assert obj["verified"] is True and (tmp_path / "e.png").exists()
    code, out, _ = run_cli(capsys, "roa", "--method", "manifold", "--json")
    obj = json.loads(out)
    assert obj["closed"] and len(obj["boundary"]) > 100 and obj["pi_roa_radius"] > 1.3
    code, out, _ = run_cli(capsys, "roa", "--method", "lyapunov", "--k1", "1", "--omega", "2", "--kappa", "1", "--json")
    obj = json.loads(out)
    assert obj["verified"] and "pi_roa_radius" not in obj and obj["kappa"] == 1.0


@pytest.mark.parametrize(
    "argv, message",
    [
        (["--k1", "1", "--omega", "2"], "needs `--kappa`"),
        (["--omega", "0.1"], "no stable equilibrium"),
        (["--kappa", "1"], "only apply to the spiral law"),
        (["--k1", "1", "--omega", "2", "--sweep", "4", "--method", "manifold"], "`--sweep` only applies"),
        (["--method", "manifold", "--k1", "1", "--omega", "2", "--kappa", "1"], "has no saddle"),
        (["--plot", "/nonexistent-dir/a.png"], "does not exist"),
    ],
)
def test_cli_roa_bad_input(capsys, argv, message):
    code, out, err = run_cli(capsys, "roa", *argv)
    assert code == 2 and message in err and out == "" and "Traceback" not in err


def test_cli_roa_compare_and_grid(capsys):
    code, out, _ = run_cli(capsys, "roa", "--compare", "--grid", "80", "--json")
    c = json.loads(out)["comparison"]
    assert code == 0
    assert 0 < c["ellipse_over_exact"] < 1 and c["ellipse"]["pi_roa_radius"] <= c["exact"]["pi_roa_radius"]
    assert c["grid"]["area"] == pytest.approx(c["exact"]["area"], rel=0.03)
    code, out, _ = run_cli(capsys, "roa", "--k1", "1", "--omega", "2", "--method", "grid", "--grid", "40", "--json")
    obj = json.loads(out)
    assert code == 0 and obj["case"] == "farthest" and obj["fraction"] > 0.5
    code, out, _ = run_cli(capsys, "roa", "--k1", "1", "--omega", "2", "--sweep", "3", "--compare", "--grid", "40", "--json")
    c = json.loads(out)["comparison"]
    assert 0 <= c["union_over_grid"] < 0.05  # erratum E13: the ellipses certify a sliver of S
