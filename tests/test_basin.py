"""hk.basin, BasinResult and the ``herdkit basin`` command."""

from __future__ import annotations

import json

import numpy as np
import pytest

import herdkit as hk
from herdkit.cli import main
from herdkit.roa import BasinResult

SPIRAL = hk.HerdingParams(k=1.0, omega=2.0, R=2.0, k1=1.0)
CIRCLE = hk.HerdingParams(k=1.0, omega=1.0, R=2.0)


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
        ({"case": "follower"}, "needs the leader's start"),
        ({"case": "follower", "kappa": 1.0, "grid": 1}, "at least 2"),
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


def test_cli_circle_defaults_to_k1_zero(capsys):
    assert main(["basin", "--case", "circle", "--omega", "1", "--grid", "3", "--t-final", "10", "--no-progress"]) == 0
    assert "circle case" in capsys.readouterr().out


@pytest.mark.parametrize(
    "argv, match",
    [
        (["--grid", "1", "--kappa", "1"], "at least 2"),
        (["--grid", "60000", "--kappa", "1"], "GiB"),
        (["--kappa", "1", "--extent", "1", "-1", "-1", "1"], "xmin < xmax"),
        (["--kappa", "nan"], "finite"),
        (["--kappa", "1", "--extent", "-1", "1", "-1", "inf"], "finite"),
        (["--case", "follower"], "--kappa"),
        (["--kappa", "1", "--workers", "0"], "at least 1"),
        (["--kappa", "1", "--workers", "999"], "exceeds"),
        (["--case", "circle", "--kappa", "1"], "only apply"),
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


def test_cli_tiled_store_gives_the_same_map(tmp_path, capsys):
    """--store (herdkit.sweep tiles, resumable) computes the same labels as the in-process run."""
    common = ["basin", "--kappa", "1", "--grid", "8", "--extent", "-2", "2", "-2", "2", "--no-progress"]
    assert main([*common, "--out", str(tmp_path / "a.npz")]) == 0
    assert main([*common, "--store", str(tmp_path / "store"), "--tile", "4", "--out", str(tmp_path / "b.npz")]) == 0
    capsys.readouterr()
    a, b = BasinResult.load(tmp_path / "a.npz"), BasinResult.load(tmp_path / "b.npz")
    np.testing.assert_array_equal(a.labels, b.labels)
    np.testing.assert_array_equal(a.times, b.times)
