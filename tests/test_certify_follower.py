"""A follower once the leader has settled (k = 1, k1 = 1, omega = 2, R = 2, kappa = 1): R*, its polygon and
ellipse certificates, a failing polygon, simulations of leader and follower together, the CLI.

Typed out from the paper ("Planar Herding of Multiple Evaders with a Single Herder", Singh & Chakraborty,
arXiv 2505.10048): eq. (3) r_p = R e^{k1 (r0 - kappa)}, r0 the leader's radius, and eq. (6) for every evader i
in the frame turning with the pursuer: u_i' = k (u_i - r_p) / d_i^3 + omega v_i, v_i' = k v_i / d_i^3 - omega u_i.
"""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
from scipy.integrate import solve_ivp

import herdkit as hk
from herdkit.certify import follower_model
from herdkit.certify.polygon import certify_polygon
from herdkit.cli import main
from herdkit.roa.manifold import circle_basin_boundary, points_in_polygon

K, K1, OMEGA, R, KAPPA = 1.0, 1.0, 2.0, 2.0, 1.0
SPIRAL = hk.HerdingParams(k=K, omega=OMEGA, R=R, k1=K1)
# the settled follower's basin: 0.7476 from the saddle's stable manifold (herdkit.roa.manifold), and 0.74756 from a
# 400^2 brute-force map of the circle law at R* (herdkit.basin(model, case="circle", extent=(-1.5, 1.5, -1.5, 1.5)))
EXACT_AREA = 0.7476


def flock(t, x):
    """Leader (x[0:2]) and one follower (x[2:4]), eqs. (3) and (6) typed out."""
    rp = R * math.exp(K1 * (math.hypot(x[0], x[1]) - KAPPA))
    out = []
    for u, v in ((x[0], x[1]), (x[2], x[3])):
        du = u - rp
        d3 = (du * du + v * v) ** 1.5
        out += [K * du / d3 + OMEGA * v, K * v / d3 - OMEGA * u]
    return out


@pytest.fixture(scope="module")
def settled():
    return follower_model(SPIRAL, KAPPA)


@pytest.fixture(scope="module")
def cert(settled):
    return certify_polygon(settled[0])


def test_r_star(settled):
    model, lead = settled
    # the leader's equilibrium is a zero of the typed-out field, and R* = R e^{k1 (r* - kappa)} there (eq. (3))
    assert max(abs(c) for c in flock(0.0, [lead.u, lead.v, lead.u, lead.v])) < 1e-9
    assert model.is_circle_law and model.omega == OMEGA
    assert model.R == pytest.approx(R * math.exp(K1 * (lead.r - KAPPA)), rel=1e-14)
    # r* is a root of the follower's cubic r^3 - R*^2 r + k / omega = 0 (paper, the proof of Theorem 14)
    assert abs(lead.r ** 3 - model.R ** 2 * lead.r + K / OMEGA) < 1e-12
    with pytest.raises(ValueError, match="spiral law"):
        follower_model(hk.HerdingParams(k1=0.0, omega=1.0))


def test_polygon(cert, settled):
    basin = circle_basin_boundary(settled[0])
    assert abs(basin.area - EXACT_AREA) < 1e-3
    assert cert.certified, cert.message
    assert 0.95 * EXACT_AREA <= cert.area < basin.area
    assert np.all(points_in_polygon(cert.vertices, basin.polygon))
    assert not points_in_polygon(basin.saddle, cert.vertices)


def test_polygon_around_the_saddle_fails(settled):
    s = circle_basin_boundary(settled[0]).saddle
    square = np.array([[s[0] - 0.05, s[1] - 0.05], [s[0] + 0.05, s[1] - 0.05], [s[0] + 0.05, s[1] + 0.05],
                       [s[0] - 0.05, s[1] + 0.05]])
    bad = certify_polygon(settled[0], polygon=square, max_boxes=5000)
    assert not bad.certified and bad.undecided_edges


def test_followers_in_the_polygon_converge_with_the_leader_settled(cert, settled):
    _, lead = settled
    rng = np.random.default_rng(5)
    V = cert.vertices
    lo, hi = V.min(axis=0), V.max(axis=0)
    n = 0
    while n < 16:
        x = lo + (hi - lo) * rng.random(2)
        if not points_in_polygon(x, V):
            continue
        n += 1
        sol = solve_ivp(flock, (0.0, 80.0), [lead.u, lead.v, *x], method="DOP853", rtol=1e-10, atol=1e-12)
        assert sol.status == 0
        assert math.hypot(sol.y[0, -1] - lead.u, sol.y[1, -1] - lead.v) < 1e-6  # the leader stays
        assert math.hypot(sol.y[2, -1] - lead.u, sol.y[3, -1] - lead.v) < 1e-3, x  # the follower joins it


def test_cli_follower(capsys, tmp_path):
    path = tmp_path / "f.json"
    status = main(["certify", "--case", "follower", "--kappa", "1", "--json", "--out", str(path)])
    out, err = capsys.readouterr()
    assert status == 0, err
    res = json.loads(out)
    assert res["certified"] and res["case"] == "follower" and res["method"] == "ellipse"
    assert 0.1 < res["area"] < 0.95 * EXACT_AREA  # the ellipse: 0.1762, far inside the polygon
    assert res["follower"]["pursuer_radius_star"] == pytest.approx(1.1490553536410453, rel=1e-12)
    assert res["model"]["pursuer"]["k1"] == 0.0 and res["kappa"] is None
    status = main(["certify", "--check", str(path)])
    assert status == 0 and "valid" in capsys.readouterr()[0]
    status = main(["certify", "--case", "follower", "--k1", "0", "--omega", "1"])
    out, err = capsys.readouterr()
    assert status == 2 and out == "" and len(err.strip().splitlines()) == 1 and "--case follower" in err
