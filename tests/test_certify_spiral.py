"""The spiral leader's trapping polygon (k = 1, k1 = 1, omega = 2, R = 2, kappa = 1, the paper's Fig. 4):
every start on the circle r = kappa proved to converge; the obstruction to B = 1; simulations; tampering.

The field is typed out here from the paper ("Planar Herding of Multiple Evaders with a Single Herder",
Singh & Chakraborty, arXiv 2505.10048): eq. (3) r_p = R e^{k1 (r - kappa)} with r the leader's own radius,
and eq. (6) in the frame turning with the pursuer: u' = k (u - r_p) / d^3 + omega v, v' = k v / d^3 - omega u,
d^2 = (u - r_p)^2 + v^2.
"""

from __future__ import annotations

import copy
import json
import math

import numpy as np
import pytest
from scipy.integrate import solve_ivp

import herdkit as hk
from herdkit.certify import check_certificate, read_certificate
from herdkit.certify.polygon import Dulac, certify_polygon
from herdkit.cli import main
from herdkit.roa.manifold import points_in_polygon

K, K1, OMEGA, R, KAPPA = 1.0, 1.0, 2.0, 2.0, 1.0
SPIRAL = hk.HerdingParams(k=K, omega=OMEGA, R=R, k1=K1)


def field(u, v):
    """Paper eqs. (3) and (6), typed out (works on floats and arrays)."""
    rp = R * np.exp(K1 * (np.hypot(u, v) - KAPPA))
    du = u - rp
    d3 = (du * du + v * v) ** 1.5
    return K * du / d3 + OMEGA * v, K * v / d3 - OMEGA * u


def divergence(u, v, h=1e-6):
    return ((field(u + h, v)[0] - field(u - h, v)[0]) + (field(u, v + h)[1] - field(u, v - h)[1])) / (2 * h)


@pytest.fixture(scope="module")
def cert():
    return certify_polygon(SPIRAL, kappa=KAPPA)


@pytest.fixture(scope="module")
def data(cert, tmp_path_factory):
    path = tmp_path_factory.mktemp("spiral") / "spiral-polygon.json"
    cert.write(path)
    return read_certificate(path)


def test_every_start_on_the_kappa_circle_is_proved(cert):
    assert cert.certified, cert.message
    assert cert.contains_kappa_circle is True and cert.summary()["contains_kappa_circle"] is True
    assert cert.kappa == KAPPA and cert.equilibrium.kind == "stable"
    assert cert.pi_roa_radius >= KAPPA  # the disc r <= kappa, proved inside the polygon
    # the leader's equilibrium r* = 0.4458 (the ellipse page's number) is the polygon's only one
    assert abs(math.hypot(*cert.equilibrium.center) - 0.44579) < 1e-4
    assert np.all(np.hypot(*cert.vertices.T) > KAPPA)
    x, y = cert.vertices.T  # shoelace in floats: the proved lower bound of the area is that number
    assert abs(0.5 * (np.dot(x, np.roll(y, -1)) - np.dot(y, np.roll(x, -1))) - cert.area) < 1e-9
    assert cert.area > math.pi * KAPPA ** 2
    assert not cert.dulac.is_one and cert.summary()["verdicts"]["equilibrium"] > 0


def test_the_obstruction_to_b_equal_one(cert):
    # div f of the typed-out field is positive inside the unit disc (about 4.155 at (0.64, 0)), so no polygon
    # around the circle r = 1 has div f < 0 (Dulac B = 1); the fitted B = exp(phi) turns the sign
    assert divergence(0.64, 0.0) > 4.0
    rng = np.random.default_rng(3)
    pts = rng.uniform(-1.5, 1.5, (4000, 2))
    pts = pts[points_in_polygon(pts, cert.vertices)]
    u, v = pts.T
    assert np.mean(divergence(u, v) > 0) > 0.2
    gu, gv = cert.dulac.gradient(u, v)
    fu, fv = field(u, v)
    assert np.max(divergence(u, v) + gu * fu + gv * fv) < 0
    # and with B = 1 the same polygon is not proved (the cover's boxes where div f > 0 stay undecided)
    bad = certify_polygon(SPIRAL, polygon=cert.vertices, kappa=KAPPA, dulac=Dulac(), max_boxes=6000)
    assert not bad.certified and bad.undecided_boxes


def test_the_kappa_circle_itself_is_not_invariant():
    # the field leaves the disc r <= 1 near (-1, 0) (r' = f (r^2 - u r_p) / r > 0 there), so the circle r = kappa
    # (a 256-gon) is not a certificate: edges undecided
    ang = np.linspace(0.0, 2 * np.pi, 257)[:-1]
    circle = 1.001 * KAPPA * np.column_stack([np.cos(ang), np.sin(ang)])
    fu, fv = field(-1.0, 0.0)
    assert -fu > 0  # r' at (-1, 0): the radial component outwards
    bad = certify_polygon(SPIRAL, polygon=circle, kappa=KAPPA, max_boxes=3000)
    assert not bad.certified and bad.undecided_edges


def test_an_edge_pushed_outwards_fails(cert):
    V = cert.vertices.copy()
    i = len(V) // 3
    t = V[i + 2] - V[i - 1]
    out = np.array([t[1], -t[0]]) / math.hypot(*t)
    V[i] += 0.03 * out
    V[i + 1] += 0.03 * out
    bad = certify_polygon(SPIRAL, polygon=V, kappa=KAPPA, dulac=cert.dulac, max_boxes=3000)
    assert not bad.certified
    assert {e for e, _ in bad.undecided_edges} & {i - 1, i, i + 1}


def test_random_starts_and_the_kappa_circle_converge(cert):
    target = cert.equilibrium.center

    def rhs(t, x):
        return list(field(x[0], x[1]))

    rng = np.random.default_rng(11)
    V = cert.vertices
    starts = [KAPPA * np.array([math.cos(a), math.sin(a)]) for a in np.linspace(0, 2 * np.pi, 9)[:-1]]
    while len(starts) < 24:
        x = rng.uniform(-1.45, 1.45, 2)
        if points_in_polygon(x, V):
            starts.append(x)
    for x0 in starts:
        sol = solve_ivp(rhs, (0.0, 60.0), x0, method="DOP853", rtol=1e-9, atol=1e-11)
        assert sol.status == 0
        assert math.hypot(*(sol.y[:, -1] - target)) < 1e-3, x0


def test_certificate_is_valid_and_tampering_is_rejected(cert, data):
    assert data["method"] == "polygon" and float.fromhex(data["kappa"]) == KAPPA
    assert data["dulac"]["function"] == "exp(phi)"
    result = check_certificate(data)
    assert result.valid, result.reason
    assert result.summary["contains_kappa_circle"] is True
    assert result.summary["area"] == cert.area and result.summary["boxes"] == len(cert.cover)

    coef = copy.deepcopy(data)
    coef["dulac"]["coefficients"][0] = (float.fromhex(coef["dulac"]["coefficients"][0]) + 0.5).hex()
    r = check_certificate(coef)
    assert not r.valid and "recomputed" in r.reason

    kappa = copy.deepcopy(data)
    kappa["kappa"] = (1.1).hex()
    assert not check_certificate(kappa).valid

    one = copy.deepcopy(data)
    one["dulac"] = {"function": "1"}
    r = check_certificate(one)
    assert not r.valid


def test_cli_spiral_polygon(capsys, cert):
    # the same construction from the command line, on a budget too small to finish: not certified, exit 1
    status = main(["certify", "--method", "polygon", "--kappa", "1", "--max-boxes", "50", "--json"])
    out, err = capsys.readouterr()
    res = json.loads(out)
    assert status == 1 and not res["certified"] and res["contains_kappa_circle"] is False
    assert res["case"] == "leader" and res["vertices"] == len(cert.vertices) and "not certified" in err
    assert res["set"]["type"] == "polygon" and np.array_equal(np.array(res["set"]["vertices"]), cert.vertices)
    status = main(["certify", "--kappa", "1", "--json"])  # the ellipse: certified, but not around the circle
    res = json.loads(capsys.readouterr()[0])
    assert status == 0 and res["certified"] and res["contains_kappa_circle"] is False


def test_plot_certificate(cert):
    from herdkit.certify import certificate_outline, largest_certified_ellipse, plot_certificate

    ell = largest_certified_ellipse(SPIRAL, KAPPA)
    E = certificate_outline(ell)
    d = E - ell.center
    q = np.einsum("ij,jk,ik->i", d, ell.A, d)  # (x - c)^T A (x - c) on the drawn boundary
    assert np.allclose(q, 1.0, atol=1e-12) and np.array_equal(E[0], E[-1])
    P = certificate_outline(cert)
    assert np.array_equal(P[:-1], cert.vertices) and np.array_equal(P[0], P[-1])
    ax = plot_certificate(cert, fill=True)
    plot_certificate(ell, ax)
    line = ax.lines[0]
    assert np.array_equal(np.column_stack([line.get_xdata(), line.get_ydata()]), P)
    assert "certified polygon" in line.get_label() and "certified ellipse" in ax.lines[2].get_label()
    with pytest.raises(TypeError, match="cert"):
        certificate_outline(object())
