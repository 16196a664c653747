"""hk.basin, BasinResult and the ``herdkit basin`` command."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
from scipy.integrate import solve_ivp
from scipy.optimize import brentq

import herdkit as hk
from herdkit.cli import main
from herdkit.roa import BasinResult

SPIRAL = hk.HerdingParams(k=1.0, omega=2.0, R=2.0, k1=1.0)
CIRCLE = hk.HerdingParams(k=1.0, omega=1.0, R=2.0, k1=0.0)


@pytest.fixture(scope="module")
def follower_map():
    return hk.basin(SPIRAL, "follower", kappa=1.0, psi0=0.0, grid=12, extent=(-2, 2, -2, 2), t_final=100.0)


def scipy_follower_labels(points, *, k=1.0, omega=2.0, R=2.0, k1=1.0, kappa=1.0, t_final=100.0, t_check=130.0):
    """Independent labels for followers of a leader starting at (kappa, 0): 0 settled, -2 escaped, -1 neither.

    The leader and every follower are integrated together in the rotating frame (eq. (6) typed out
    here, not herdkit.dynamics) by one solve_ivp (DOP853, rtol 1e-12: the error norm is an RMS over
    all components, so one trajectory's error may be ~sqrt(2n) times that). The follower equilibrium
    is the leader's (r0*, psi0*) from brentq on eq. (9) (Theorem 13).
    * settled: within 1e-3 R of it at t_final and still at t_check (it stays: the point is stable);
    * escaped: r(t_final) > 1.001 max r_p(t) over t in [50, t_check] (the leader has settled, so
      r_p stays there) and r still growing: with r > r_p, dr/dt = k (r - r_p cos psi)/d^3 > 0 for ever.
    Returns (labels, distance to the equilibrium at t_final, r at t_final, max r_p).
    """
    f = lambda r: r**3 - R**2 * math.exp(2 * k1 * (r - kappa)) * r + k / omega  # noqa: E731
    r0 = brentq(f, 1e-9, kappa, xtol=1e-15)  # f(0) > 0 > f(kappa) here; one root (the paper's conditions)
    rs = R * math.exp(k1 * (r0 - kappa))
    star = r0 * np.array([r0 / rs, math.sqrt(1 - (r0 / rs) ** 2)])  # (r cos psi*, r sin psi*), cos psi* = r0*/R*

    def rhs(t, y):
        u, v = y[0::2], y[1::2]
        rp = R * math.exp(k1 * (math.hypot(u[0], v[0]) - kappa))
        du = u - rp
        h = (du * du + v * v) ** 1.5
        out = np.empty_like(y)
        out[0::2] = k * du / h + omega * v
        out[1::2] = k * v / h - omega * u
        return out

    pts = np.asarray(points, float)
    ts = np.linspace(50.0, t_check, 161)
    sol = solve_ivp(rhs, (0.0, t_check), np.concatenate([[kappa, 0.0], pts.ravel()]), method="DOP853",
                    rtol=1e-12, atol=1e-14, t_eval=ts)
    assert sol.status == 0
    traj = sol.y.reshape(-1, 2, ts.size)
    rp_max = float(np.max(R * np.exp(k1 * (np.hypot(*traj[0]) - kappa))))
    follow = traj[1:]
    i_end = int(np.flatnonzero(ts == t_final)[0])
    d = np.hypot(follow[:, 0] - star[0], follow[:, 1] - star[1])
    r = np.hypot(follow[:, 0], follow[:, 1])
    labels = np.full(pts.shape[0], -1)
    labels[(d[:, i_end] <= 1e-3 * R) & (d[:, -1] <= 1e-3 * R)] = 0
    labels[(r[:, i_end] > 1.001 * rp_max) & (r[:, -1] > r[:, i_end])] = -2
    return labels, d[:, i_end], r[:, i_end], rp_max


def test_follower_map_fields(follower_map):
    res = follower_map
    assert res.labels.shape == (12, 12) and res.labels.dtype == np.int32
    # cell centres
    np.testing.assert_allclose(res.x, -2 + (np.arange(12) + 0.5) * 4 / 12)
    np.testing.assert_allclose(res.y, res.x)
    assert res.basin_label == 0
    eq = res.equilibria[0]
    assert abs(eq["r"] - 0.445793) < 1e-5 and eq["stable"]
    assert not res.equilibria[1]["stable"]  # the follower's second equilibrium is a saddle
    counts = res.counts()
    assert sum(counts.values()) == 144
    assert res.fraction == pytest.approx(counts["equilibrium_0"] / 144)
    assert res.area == pytest.approx(res.fraction * 16.0)
    # every cell against the independent SciPy labels (scipy_follower_labels): cell for cell, no cell
    # excluded. The reference is unambiguous everywhere here by a wide margin (settled cells end
    # < 1e-12 from the equilibrium, escaped ones beyond r = 6.6 while r_p <= 1.15), so no exclusion
    # zone near the basin boundary is needed at this resolution (h = 1/3).
    ref, d_end, r_end, rp_max = scipy_follower_labels(np.stack(np.meshgrid(res.x, res.y), -1).reshape(-1, 2))
    assert np.all(ref != -1), "the reference is ambiguous somewhere"
    assert np.max(d_end[ref == 0]) < 1e-9 and np.min(r_end[ref == -2]) > 4 * rp_max
    np.testing.assert_array_equal(res.labels.ravel(), ref)
    assert counts["equilibrium_0"] == int(np.sum(ref == 0)) == 27  # fraction 27/144 = 0.1875
    assert res.fraction == np.sum(ref == 0) / 144
    assert np.all(np.isfinite(res.times))
    settled = res.labels >= 0
    assert np.all(res.convergence_time[settled] >= res.equilibria[0]["settle_from_t"])
    assert np.all(np.isnan(res.convergence_time[~settled]))
    # the leader's own start is in the basin; a far corner escapes
    j = np.argmin(np.abs(res.x - 1.0))
    i = np.argmin(np.abs(res.y - 0.0))
    assert res.labels[i, j] == 0
    assert res.labels[0, 0] == -2  # escaped


def test_save_load_roundtrip(follower_map, tmp_path):
    path = follower_map.save(tmp_path / "map.npz", command="test")
    assert (tmp_path / "map.json").exists()
    back = BasinResult.load(path)
    np.testing.assert_array_equal(back.labels, follower_map.labels)
    np.testing.assert_array_equal(back.x, follower_map.x)
    assert back.params == SPIRAL and back.kappa == 1.0 and back.case == "follower"
    assert back.fraction == follower_map.fraction
    side = json.loads((tmp_path / "map.json").read_text())
    assert side["counts"] == follower_map.counts() and side["command"] == "test"


def test_plot(follower_map):
    fig = follower_map.plot()
    assert fig.axes and fig.axes[0].get_xlabel() == "u"


def test_circle_and_farthest_cases():
    res = hk.basin(CIRCLE, "circle", grid=6, t_final=250.0)
    assert res.extent == (-2.0, 2.0, -2.0, 2.0)
    assert res.equilibria[res.basin_label]["r"] == pytest.approx(0.2541016884, abs=1e-8)
    r = np.hypot(*np.meshgrid(res.x, res.y))
    assert np.all(res.labels[r >= 2.0] == -2)
    far = hk.basin(SPIRAL, "farthest", grid=4, extent=(-1.5, 1.5, -1.5, 1.5), t_final=100.0)
    assert far.basin_label == 0 and far.fraction == 1.0


@pytest.mark.parametrize(
    "kwargs, match",
    [
        ({"case": "follower", "kappa": 1.0, "grid": 1}, "at least 2"),
        ({"case": "follower", "settle_tol": -1.0}, "`settle_tol` must be positive"),
        ({"case": "follower", "settle_tol": 0.0}, "`settle_tol` must be positive"),
        ({"case": "follower", "settle_tol": 2.0}, "`settle_tol` must be smaller than R"),
        ({"case": "follower", "collision_distance": -1.0}, "`collision_distance` must be positive"),
        ({"case": "farthest", "collision_distance": 0.0}, "`collision_distance` must be positive"),
        ({"case": "follower", "rtol": 0.0}, "`rtol` must lie in"),
        ({"case": "follower", "atol": 0.01}, "`atol` = 0.01 must be smaller than `settle_tol`"),
        ({"case": "follower", "t_final": 2000.0}, "longer than a leader table covers"),
        ({"case": "follower", "kappa": 1e300}, "beyond what double precision resolves"),
        ({"case": "farthest", "extent": (-1e300, 1e300, -1, 1)}, "beyond what double precision resolves"),
        ({"case": "follower", "progress": "yes"}, "`progress` must be True"),
        ({"case": "follower", "kappa": 1.0, "grid": 50_000}, "GiB"),
        ({"case": "follower", "kappa": 1.0, "extent": (1, -1, -1, 1)}, "xmin < xmax"),
        ({"case": "follower", "kappa": 1.0, "extent": (-1, 1, 1, 1)}, "ymin < ymax"),
        ({"case": "follower", "kappa": float("nan")}, "finite"),
        ({"case": "follower", "kappa": -1.0}, "positive"),
        ({"case": "farthest", "kappa": 1.0}, "only applies"),
        ({"case": "circle"}, "`case` circle is the circle law: give `k1` = 0"),
        ({"case": "nope"}, "must be one of"),
        ({"case": "follower", "kappa": 1.0, "workers": 0}, "at least 1"),
    ],
)
def test_bad_input(kwargs, match):
    with pytest.raises((ValueError, TypeError), match=match):
        hk.basin(SPIRAL, **kwargs)


def test_unknown_keyword_is_an_error():
    with pytest.raises(TypeError):
        hk.basin(SPIRAL, "follower", kappa=1.0, gird=10)


# ----------------------------------------------------------------- CLI


def test_cli_json_out_and_plot(tmp_path, capsys):
    out, png = tmp_path / "b.npz", tmp_path / "b.png"
    code = main(["basin", "--case", "follower", "--kappa", "1", "--psi0", "0", "--grid", "8", "--extent", "-2", "2",
                 "-2", "2", "--t-final", "100", "--out", str(out), "--plot", str(png), "--json", "--workers", "1"])
    assert code == 0
    cap = capsys.readouterr()
    data = json.loads(cap.out)
    assert data["grid"] == 8 and data["case"] == "follower" and data["extent"] == [-2.0, 2.0, -2.0, 2.0]
    assert sum(data["counts"].values()) == 64 and 0 < data["fraction"] < 1 and data["seconds"] > 0
    back = BasinResult.load(out)
    assert back.labels.shape == (8, 8) and png.stat().st_size > 0


def test_cli_circle_case_needs_the_circle_law(capsys):
    # one definition of the defaults (the spiral law of the paper's worked example): the circle case says what it needs
    assert main(["basin", "--case", "circle", "--omega", "1", "--grid", "3", "--t-final", "10", "--no-progress"]) == 2
    err = capsys.readouterr().err
    assert err.strip() == ("herdkit basin: error: `--case circle` is the circle law: add --k1 0 (the default k1 = 1 "
                           "is the spiral law).")
    assert main(["basin", "--case", "circle", "--k1", "0", "--omega", "1", "--grid", "3", "--t-final", "10",
                 "--no-progress"]) == 0
    assert "circle case" in capsys.readouterr().out


@pytest.mark.parametrize(
    "argv, match",
    [
        (["--grid", "1", "--kappa", "1"], "at least 2"),
        (["--grid", "60000", "--kappa", "1"], "GiB"),
        (["--kappa", "1", "--extent", "1", "-1", "-1", "1"], "xmin < xmax"),
        (["--kappa", "nan"], "finite"),
        (["--kappa", "1", "--extent", "-1", "1", "-1", "inf"], "finite"),
        (["--settle-tol", "2"], "`--settle-tol` must be smaller than R"),
        (["--collision-distance", "5"], "`--collision-distance` must be smaller than R"),
        (["--atol", "0.1"], "`--atol` = 0.1 must be smaller than `--settle-tol`"),
        (["--t-final", "5000"], "`--t-final` = 5000 is longer than a leader table covers"),
        (["--kappa", "1e300"], "`--kappa` = 1e+300 is beyond what double precision resolves"),
        (["--kappa", "1", "--workers", "0"], "at least 1"),
        (["--kappa", "1", "--workers", "999"], "exceeds"),
        (["--case", "circle", "--k1", "0", "--kappa", "1"], "only apply"),
        (["--case", "circle"], "`--case circle` is the circle law: add --k1 0"),
    ],
)
def test_cli_bad_input(argv, match, capsys, tmp_path):
    out = tmp_path / "x.npz"
    try:
        code = main(["basin", *argv, "--out", str(out)])
    except SystemExit as exc:  # argparse's own checks
        code = exc.code
    err = capsys.readouterr().err
    assert code == 2
    assert match in err and "Traceback" not in err
    assert len(err.strip().splitlines()) == 1
    assert not out.exists() and not list(tmp_path.iterdir())


def test_cli_bad_out_suffix(capsys, tmp_path):
    code = main(["basin", "--kappa", "1", "--grid", "4", "--out", str(tmp_path / "x.txt")])
    assert code == 2 and ".npz" in capsys.readouterr().err


def test_follower_of_an_unsettled_leader_is_never_guessed():
    """With t_final too short for the leader to settle, no follower can be labelled settled."""
    res = hk.basin(SPIRAL, "follower", kappa=1.0, grid=6, extent=(-2, 2, -2, 2), t_final=5.0)
    assert res.info["leader_settle_time"] is None
    assert set(np.unique(res.labels).tolist()) <= {-1, -2}
    assert np.any(res.labels == -1) and res.fraction == 0.0


def test_undecided_cells_are_never_in_the_basin(tmp_path):
    """No basin equilibrium (the leader has not settled by t = 1): the basin label is None, not the
    undecided label -1, so no undecided cell counts as basin anywhere (in_basin, fraction, area, plot, JSON)."""
    res = hk.basin(hk.HerdingParams(k=1, omega=2, R=2, k1=1), "follower", kappa=1, grid=4, t_final=1)
    assert np.all(res.labels == -1)  # every cell undecided
    assert res.basin_label is None and not res.in_basin.any()
    assert res.fraction == 0.0 and res.area == 0.0
    assert "the leader does not settle by t_final" in res.basin_note
    legend = [t.get_text() for t in res.plot().axes[0].get_legend().get_texts()]
    assert not any(t.startswith("basin") for t in legend) and "undecided (100.0%)" in legend
    back = BasinResult.load(res.save(tmp_path / "none.npz"))
    assert back.basin_label is None and not back.in_basin.any()
    s = res.summary()
    assert s["basin_label"] is None and s["fraction"] == 0.0 and s["basin_note"] == res.basin_note


def test_cli_tiled_store_gives_the_same_map(tmp_path, capsys):
    """--store (herdkit.sweep tiles, resumable) computes the same labels as the in-process run."""
    common = ["basin", "--kappa", "1", "--grid", "8", "--extent", "-2", "2", "-2", "2", "--no-progress"]
    assert main([*common, "--out", str(tmp_path / "a.npz")]) == 0
    assert main([*common, "--store", str(tmp_path / "store"), "--tile", "4", "--out", str(tmp_path / "b.npz")]) == 0
    capsys.readouterr()
    a, b = BasinResult.load(tmp_path / "a.npz"), BasinResult.load(tmp_path / "b.npz")
    np.testing.assert_array_equal(a.labels, b.labels)
    np.testing.assert_array_equal(a.times, b.times)


def test_process_workers_give_the_in_process_map():
    """herdkit.run_basin on 2 worker processes (tiles of 8) equals hk.basin computed in this process, cell for cell."""
    from herdkit.sweep import make_executor, run_basin

    kw = {"kappa": 1.0, "psi0": 0.0, "grid": 16, "extent": (-2.0, 2.0, -2.0, 2.0), "t_final": 100.0}
    ref = hk.basin(SPIRAL, "follower", **kw)
    with make_executor("processes", workers=2) as ex:
        res = run_basin(SPIRAL, "follower", tile=8, executor=ex, **kw)
    assert res.info["run"]["executor"].startswith("processes (2 workers)")
    assert res.info["run"]["n_chunks"] == 4 and res.info["run"]["computed"] == 4
    for name in ("labels", "times", "status", "n_steps", "n_rhs"):
        np.testing.assert_array_equal(getattr(res, name), getattr(ref, name), err_msg=name)
    assert res.equilibria == ref.equilibria and res.basin_label == ref.basin_label == 0
    assert 0 < ref.fraction < 1  # a map with a boundary, so the tiles differ from one another


def test_area_of_an_empty_basin_is_zero_even_when_the_cell_area_overflows():
    # cells of (5e299)^2 overflow to inf; no cell is in the basin (every start far outside it), so the area is
    # 0, not 0 * inf = NaN
    r = hk.basin(hk.HerdingParams(k1=0.0, omega=1.0), "circle", grid=4, t_final=1.0,
                 extent=(-1e300, 1e300, -1e300, 1e300))
    assert r.cell_area == float("inf") and not r.in_basin.any()
    assert r.area == 0.0
