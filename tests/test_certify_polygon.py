"""Certified polygons (Poincaré–Bendixson): the circle law's target, failing polygons, tampering, simulations, the CLI."""

from __future__ import annotations

import copy
import json
import math

import numpy as np
import pytest
from scipy.integrate import solve_ivp

import herdkit as hk
from herdkit.certify import check_certificate, read_certificate
from herdkit.certify.polygon import certify_polygon
from herdkit.cli import main
from herdkit.roa.manifold import circle_basin_boundary, points_in_polygon

CIRCLE = hk.HerdingParams(k=1.0, omega=1.0, R=2.0, k1=0.0)
EXACT_AREA = 7.9572


@pytest.fixture(scope="module")
def cert():
    return certify_polygon(CIRCLE)


@pytest.fixture(scope="module")
def data(cert, tmp_path_factory):
    path = tmp_path_factory.mktemp("poly") / "circle-polygon.json"
    cert.write(path)
    return read_certificate(path)


@pytest.fixture(scope="module")
def basin():
    return circle_basin_boundary(CIRCLE)


def test_circle_law_target(cert, basin):
    assert cert.certified, cert.message
    assert not cert.undecided_edges and not cert.undecided_boxes and not cert.problems
    assert abs(basin.area - EXACT_AREA) < 1e-3
    assert cert.area >= 0.95 * EXACT_AREA
    assert cert.area < basin.area  # inside the exact basin
    assert cert.pi_roa_radius >= 1.30
    assert cert.pi_roa_radius < basin.pi_roa_radius
    assert cert.equilibrium.kind == "stable"
    verdicts = cert.summary()["verdicts"]
    assert verdicts["regular"] > 0 and verdicts["equilibrium"] > 0 and verdicts["outside"] > 0
    # every vertex lies inside the exact basin, and the saddle and the pursuer outside the polygon
    assert np.all(points_in_polygon(cert.vertices, basin.polygon))
    assert not points_in_polygon(basin.saddle, cert.vertices)
    assert not points_in_polygon(np.array([2.0, 0.0]), cert.vertices)


def test_certificate_is_valid_and_matches(cert, data):
    assert data["method"] == "polygon"
    assert all(isinstance(x, str) for row in data["set"]["vertices"] for x in row)
    result = check_certificate(data)
    assert result.valid, result.reason
    assert result.summary["area"] == cert.area
    assert result.summary["pi_roa_radius"] == cert.pi_roa_radius
    assert result.summary["boxes"] == len(cert.cover)
    assert result.summary["edge_pieces"] == len(cert.edges)


def test_tampering_is_rejected(cert, data):
    V = cert.vertices
    i = len(V) // 3
    t = V[i + 1] - V[i - 1]
    out = np.array([t[1], -t[0]]) / math.hypot(*t)  # outward (counter-clockwise polygon)
    moved = copy.deepcopy(data)
    moved["set"]["vertices"][i] = [float(V[i, 0] + 0.02 * out[0]).hex(), float(V[i, 1] + 0.02 * out[1]).hex()]
    assert not check_certificate(moved).valid

    dropped = copy.deepcopy(data)
    del dropped["edges"][len(dropped["edges"]) // 2]
    r = check_certificate(dropped)
    assert not r.valid and "edge" in r.reason

    edited = copy.deepcopy(data)
    row = edited["edges"][7]
    row[2] = (float.fromhex(row[2]) * 0.5).hex()
    r = check_certificate(edited)
    assert not r.valid and "recomputed" in r.reason

    box = copy.deepcopy(data)
    k = next(j for j, row in enumerate(box["boxes"]) if row[1] == "regular")
    box["boxes"][k][6] = (float.fromhex(box["boxes"][k][6]) - 1.0).hex()
    r = check_certificate(box)
    assert not r.valid and "recomputed" in r.reason

    gap = copy.deepcopy(data)
    del gap["boxes"][0]
    r = check_certificate(gap)
    assert not r.valid and "tile" in r.reason

    outside = copy.deepcopy(data)
    k = next(j for j, row in enumerate(outside["boxes"]) if row[1] == "regular")
    outside["boxes"][k][1] = "outside"
    outside["boxes"][k][6] = None
    assert not check_certificate(outside).valid


def test_edge_pushed_outside_the_basin_fails(cert, basin):
    V = cert.vertices.copy()
    i = len(V) // 4
    t = V[i + 2] - V[i - 1]
    out = np.array([t[1], -t[0]]) / math.hypot(*t)
    V[i] += 0.05 * out
    V[i + 1] += 0.05 * out
    assert not np.any(points_in_polygon(V[i:i + 2], basin.polygon))  # the edge lies outside the exact basin
    bad = certify_polygon(CIRCLE, polygon=V, max_boxes=40_000)
    assert not bad.certified
    assert bad.undecided_edges
    assert {e for e, _ in bad.undecided_edges} & {i - 1, i, i + 1}


def test_polygon_around_the_saddle_fails(basin):
    s = basin.saddle
    square = np.array([[s[0] - 0.1, s[1] - 0.1], [s[0] + 0.1, s[1] - 0.1], [s[0] + 0.1, s[1] + 0.1],
                       [s[0] - 0.1, s[1] + 0.1]])
    bad = certify_polygon(CIRCLE, polygon=square, max_boxes=20_000)
    assert not bad.certified
    assert bad.undecided_edges  # the saddle's unstable directions leave through two sides
    assert bad.problems or bad.undecided_boxes  # and no stable equilibrium inside


def test_random_starts_converge(cert):
    k, omega, R = 1.0, 1.0, 2.0

    def f(t, x):  # the circle law typed out: flee k (x - p)/|x - p|^3, frame turning at omega
        du, dv = x[0] - R, x[1]
        d3 = (du * du + dv * dv) ** 1.5
        return [k * du / d3 + omega * x[1], k * dv / d3 - omega * x[0]]

    target = cert.equilibrium.center
    rng = np.random.default_rng(7)
    V = cert.vertices
    lo, hi = V.min(axis=0), V.max(axis=0)
    starts = []
    while len(starts) < 24:
        x = lo + (hi - lo) * rng.random(2)
        if points_in_polygon(x, V):
            starts.append(x)
    for x0 in starts:
        sol = solve_ivp(f, (0.0, 400.0), x0, method="DOP853", rtol=1e-9, atol=1e-11)
        assert sol.status == 0
        assert math.hypot(*(sol.y[:, -1] - target)) < 1e-3, x0


def test_cli_polygon(capsys, tmp_path):
    path = tmp_path / "p.json"
    status = main(["certify", "--method", "polygon", "--k1", "0", "--omega", "1", "--json", "--out", str(path)])
    out, err = capsys.readouterr()
    assert status == 0, err
    res = json.loads(out)
    assert res["certified"] and res["method"] == "polygon" and res["area"] >= 0.95 * EXACT_AREA
    assert res["pi_roa_radius"] >= 1.30
    status = main(["certify", "--check", str(path)])
    out, err = capsys.readouterr()
    assert status == 0 and "valid: the polygon" in out
    status = main(["certify", "--method", "polygon", "--k1", "0", "--kappa", "1"])
    out, err = capsys.readouterr()
    assert status == 2 and out == ""
    lines = err.strip().splitlines()
    assert len(lines) == 1 and "circle law" in lines[0]


def test_kappa_for_the_circle_law_and_bad_options_are_refused():
    with pytest.raises(ValueError, match="circle law"):
        certify_polygon(CIRCLE, kappa=1.0)
    with pytest.raises(ValueError, match="delta"):
        certify_polygon(CIRCLE, delta=-1.0)


def test_summary_names_the_construction(cert):
    s = cert.summary()
    assert s["construction"] == {"delta": 5e-4, "theta": 1e-3, "rho": 0.015, "spacing": 1.5e-3}
    assert s["undecided"] == 0 and s["dulac"].startswith("B = 1")
