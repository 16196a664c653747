"""hk.basin, BasinResult and the ``herdkit basin`` command."""

from __future__ import annotations

import json

import numpy as np
import pytest

import herdkit as hk
from herdkit.cli import main
from herdkit.roa import BasinResult

SPIRAL = hk.HerdingParams(k=1.0, omega=2.0, R=2.0, k1=1.0)
CIRCLE = hk.HerdingParams(k=1.0, omega=1.0, R=2.0, k1=0.0)


@pytest.fixture(scope="module")
def follower_map():
    return hk.basin(SPIRAL, "follower", kappa=1.0, psi0=0.0, grid=12, extent=(-2, 2, -2, 2), t_final=100.0)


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
    assert 0.05 < res.fraction < 0.5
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
        ({"case": "circle"}, "k1 = 0"),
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
