"""herdkit.sweep: tiles equal the one-shot basin, the chunk store resumes, failures are retried, bad input refused."""

from __future__ import annotations

import csv
import json
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

import herdkit as hk
from herdkit.cli import main
from herdkit.sweep import (
    SweepError,
    make_executor,
    parameter_sweep,
    parse_grid,
    run_basin,
)
from _faults import inject, interrupt_after

SPIRAL = hk.HerdingParams(k=1.0, omega=2.0, R=2.0, k1=1.0)
CIRCLE = hk.HerdingParams(k=1.0, omega=1.0, R=2.0, k1=0.0)
FIELDS = ("labels", "times", "status", "n_steps", "n_rhs")
W1 = dict(kappa=1.0, psi0=0.0, extent=(-2.0, 2.0, -2.0, 2.0), t_final=100.0)


def assert_same_map(a, b):
    for f in FIELDS:
        np.testing.assert_array_equal(getattr(a, f), getattr(b, f), err_msg=f)
    np.testing.assert_array_equal(a.x, b.x)
    np.testing.assert_array_equal(a.y, b.y)
    assert a.equilibria == b.equilibria
    assert a.basin_label == b.basin_label
    assert a.fraction == b.fraction and a.area == b.area


def snapshot(folder: Path) -> dict:
    """Every file under folder: (size, mtime_ns, bytes)."""
    return {str(p.relative_to(folder)): (p.stat().st_mtime_ns, p.read_bytes())
            for p in sorted(folder.rglob("*")) if p.is_file()}


# --------------------------------------------------------------------------- grid specs


@pytest.mark.parametrize("text, expected", [
    ("2", [2.0]),
    ("1,2,4", [1.0, 2.0, 4.0]),
    ("1:5:9", np.linspace(1, 5, 9)),
    (" 0.5 : 1.5 : 3 ", [0.5, 1.0, 1.5]),
    ("1e-1,2E0", [0.1, 2.0]),
    ("3:3:1", [3.0]),
])
def test_parse_grid(text, expected):
    np.testing.assert_allclose(parse_grid(text, "--omega"), expected, rtol=0, atol=0)


@pytest.mark.parametrize("text", ["", "1:5", "1:5:x", "1:5:0", "1:5:1", "a,b", "1,,2", "1:2:3:4", "nan", "1;2"])
def test_parse_grid_rejects_malformed(text):
    with pytest.raises(ValueError, match="`--omega`"):
        parse_grid(text, "--omega")


# --------------------------------------------------------------------------- tiles = one-shot map


def test_tiles_equal_the_one_shot_follower_basin():
    ref = hk.basin(SPIRAL, "follower", grid=20, **W1)
    res = run_basin(SPIRAL, "follower", grid=20, tile=7, **W1)  # uneven tiles: 7, 7, 6
    assert_same_map(res, ref)
    assert res.info["run"]["n_chunks"] == 9 and res.info["run"]["computed"] == 9
    assert 0 < ref.fraction < 1  # a map with a real boundary, not all one label


def test_tiles_equal_the_one_shot_circle_and_farthest_basins():
    assert_same_map(run_basin(CIRCLE, "circle", grid=18, tile=5, t_final=60.0),
                    hk.basin(CIRCLE, "circle", grid=18, t_final=60.0))
    assert_same_map(run_basin(SPIRAL, "farthest", grid=8, tile=3, t_final=40.0),
                    hk.basin(SPIRAL, "farthest", grid=8, t_final=40.0))


def test_process_executor_equals_serial():
    ref = run_basin(SPIRAL, "follower", grid=16, tile=6, **W1)
    with make_executor("processes", workers=2) as ex:
        res = run_basin(SPIRAL, "follower", grid=16, tile=6, executor=ex, **W1)
    assert_same_map(res, ref)
    assert res.info["run"]["executor"].startswith("processes (2 workers)")


def test_sweep_table_is_the_theory():
    res = parameter_sweep(omega="1:3:3", R="1.5,2", k1=1.0, kappa=1.0)
    assert res.swept == ["omega", "R"] and len(res) == 6 and res.grid("r_star").shape == (3, 2)
    for row in res.rows():
        p = hk.HerdingParams(row["k"], row["omega"], row["R"], row["k1"])
        eq = hk.equilibria(p, kappa=1.0)[0]
        assert row["r_star"] == eq.r and row["R_star"] == eq.pursuer_radius and row["psi_star"] == eq.psi
        assert row["rate"] == hk.stability(p, eq).rate
        conds = hk.conditions(p, 1.0)
        assert row["kappa_bound"] == conds["kappa_bound"].holds
        assert row["conditions_hold"] == all(c.holds for c in conds.values() if c.applies)


def test_sweep_basin_column_is_hk_basin():
    res = parameter_sweep(omega="1.5,2", R=2.0, k1=1.0, kappa=1.0, basin_grid=10, t_final=60.0)
    for row in res.rows():
        b = hk.basin(hk.HerdingParams(1.0, row["omega"], 2.0, 1.0), "follower", kappa=1.0, grid=10, t_final=60.0)
        assert row["basin_fraction"] == b.fraction and row["basin_area"] == b.area


# --------------------------------------------------------------------------- store, resume


def test_interrupt_then_resume_computes_only_missing_tiles(tmp_path):
    store = tmp_path / "store"
    ref = run_basin(SPIRAL, "follower", grid=16, tile=4, **W1)  # 16 tiles
    with interrupt_after(5), pytest.raises(KeyboardInterrupt):
        run_basin(SPIRAL, "follower", grid=16, tile=4, store=store, **W1)
    done = {int(p.stem[1:]) for p in (store / "chunks").glob("c*.npz")}
    assert len(done) == 5
    before = snapshot(store / "chunks")
    res = run_basin(SPIRAL, "follower", grid=16, tile=4, store=store, resume=True, **W1)
    assert_same_map(res, ref)
    run = res.info["run"]
    assert (run["computed"], run["reused"]) == (11, 5)
    after = snapshot(store / "chunks")
    assert all(after[k] == v for k, v in before.items())  # finished tiles were not rewritten
    assert len(after) == 16
    assert not list(store.rglob("*.tmp"))
    # and a third run reuses everything
    again = run_basin(SPIRAL, "follower", grid=16, tile=4, store=store, resume=True, **W1)
    assert again.info["run"]["computed"] == 0
    assert_same_map(again, ref)


def test_resume_with_changed_parameters_is_refused(tmp_path):
    store = tmp_path / "store"
    with interrupt_after(2), pytest.raises(KeyboardInterrupt):
        run_basin(SPIRAL, "follower", grid=12, tile=4, store=store, **W1)
    before = snapshot(store)
    changed = dict(W1, kappa=1.2)
    with pytest.raises(ValueError, match=r"holds another sweep \(it differs in kappa\); resuming needs the same"):
        run_basin(SPIRAL, "follower", grid=12, tile=4, store=store, resume=True, **changed)
    with pytest.raises(ValueError, match=r"differs in grid, layout.n_tiles"):
        run_basin(SPIRAL, "follower", grid=16, tile=4, store=store, resume=True, **W1)
    with pytest.raises(ValueError, match="already holds 2 of 9 chunks of this sweep; pass resume"):
        run_basin(SPIRAL, "follower", grid=12, tile=4, store=store, **W1)
    with pytest.raises(ValueError, match="holds a herdkit basin store from another sweep, not a sweep one"):
        parameter_sweep(omega="1,2", store=store, resume=True)
    assert snapshot(store) == before


def test_store_refuses_foreign_folders(tmp_path):
    (tmp_path / "junk").mkdir()
    (tmp_path / "junk" / "notes.txt").write_text("mine")
    with pytest.raises(ValueError, match="not empty and holds no herdkit store"):
        parameter_sweep(omega="1,2", store=tmp_path / "junk")
    (tmp_path / "f").write_text("x")
    with pytest.raises(ValueError, match="is a file, not a store folder"):
        parameter_sweep(omega="1,2", store=tmp_path / "f")
    with pytest.raises(ValueError, match="does not exist"):
        parameter_sweep(omega="1,2", store=tmp_path / "no" / "such")
    assert (tmp_path / "junk" / "notes.txt").read_text() == "mine"


# --------------------------------------------------------------------------- retries


@pytest.mark.parametrize("kind", ["serial", "processes"])
def test_a_task_that_fails_once_is_retried(tmp_path, kind):
    ref = parameter_sweep(omega="1:3:5", R=2.0, chunk_size=1)
    with inject("sweep", fail_once=[1, 3], marker_dir=tmp_path), \
            make_executor(kind, workers=2 if kind == "processes" else None) as ex:
        res = parameter_sweep(omega="1:3:5", R=2.0, chunk_size=1, executor=ex, store=tmp_path / "s")
    retried = res.info["run"]["retried"]
    assert sorted(r["chunk"] for r in retried) == [1, 3]
    assert all("injected failure" in r["error"] and r["attempt"] == 1 for r in retried)
    for c in ref.columns:
        np.testing.assert_array_equal(res.columns[c], ref.columns[c])
    assert len(list((tmp_path / "s" / "chunks").glob("*.npz"))) == 5


def test_a_task_that_always_fails_is_reported_not_dropped(tmp_path):
    with inject("sweep", fail_always=[2]), pytest.raises(
            SweepError, match=r"1 chunk\(s\) failed after 3 attempts each, e.g. chunk 2: RuntimeError: injected permanent"):
        parameter_sweep(omega="1:3:5", chunk_size=1, store=tmp_path / "s", retries=2)
    assert sorted(p.name for p in (tmp_path / "s" / "chunks").glob("*.npz")) == [
        "c000000.npz", "c000001.npz", "c000003.npz", "c000004.npz"]
    res = parameter_sweep(omega="1:3:5", chunk_size=1, store=tmp_path / "s", resume=True)
    assert (res.info["run"]["computed"], res.info["run"]["reused"]) == (1, 4)


# --------------------------------------------------------------------------- executors, bad input


def test_executor_names_and_missing_dask(monkeypatch):
    with pytest.raises(ValueError, match="`executor` must be one of serial, processes, dask"):
        make_executor("threads")
    with pytest.raises(ValueError, match="`workers` must be a positive integer"):
        make_executor("processes", workers=0)
    monkeypatch.setitem(sys.modules, "distributed", None)  # import distributed -> ImportError
    with pytest.raises(ValueError, match=r'pip install "herdkit\[dask\]"'):
        make_executor("dask")
    assert main(["sweep", "--dask", "local", "--omega", "1,2", "--no-progress"]) == 2


def test_unknown_options_are_errors():
    with pytest.raises(TypeError):
        run_basin(SPIRAL, "follower", grid=4, kapa=1.0)  # type: ignore[call-arg]
    with pytest.raises(ValueError, match="`tile` must be a positive integer"):
        run_basin(SPIRAL, "follower", grid=4, tile=0, **W1)
    with pytest.raises(TypeError, match="`params` must be a HerdingParams"):
        parameter_sweep(1.0)  # the axes are keywords; the first argument is the base law


# --------------------------------------------------------------------------- CLI


def test_cli_sweep_writes_table_and_heatmaps(tmp_path, capsys):
    table, fig, folder = tmp_path / "t.csv", tmp_path / "f.png", tmp_path / "figs"
    assert main(["sweep", "--omega", "1:3:3", "--R", "1.5,2", "--table", str(table), "--plot", str(fig),
                 "--no-progress"]) == 0
    out = capsys.readouterr().out
    assert "6 points over omega, R on serial" in out
    with open(table) as fh:
        rows = list(csv.DictReader(fh))
    ref = parameter_sweep(omega="1:3:3", R="1.5,2")
    assert [float(r["r_star"]) for r in rows] == ref.columns["r_star"].tolist()  # full precision
    assert fig.stat().st_size > 1000
    assert main(["sweep", "--omega", "1:3:3", "--R", "1.5,2", "--plot", str(folder), "--no-progress"]) == 0
    assert {p.name for p in folder.glob("*.png")} >= {"r_star.png", "rate.png", "conditions_hold.png"}


@pytest.mark.parametrize("argv, message", [
    (["--omega", "1:5:x"], "`--omega` must be a number, a comma list such as 1,2,4 or a range START:STOP:N"),
    (["--R", "1,,2"], "`--R` must be a number"),
    (["--kappa", "1:2:1"], "`--kappa` '1:2:1': START:STOP:N needs N ≥ 2"),
    (["--R=-1,2"], "the grid point k=1, omega=2, R=-1, k1=1, kappa=1, p=2 is invalid: `--R` must be positive"),
    (["--omega", "1:2:3", "--R", "1,2", "--k1", "1,2", "--plot", "x.png"], "plots need a sweep over one or two"),
    (["--resume"], "`--resume` needs `--out STORE`"),
    (["--dask", "local", "--scheduler", "tcp://127.0.0.1:1"], "give either `--dask local`"),
])
def test_cli_bad_input_is_one_sentence_exit_2(argv, message, capsys):
    assert main(["sweep", "--no-progress", *argv]) == 2
    err = capsys.readouterr().err.strip()
    assert message in err and err.count("\n") == 0 and err.startswith("herdkit sweep: error: ")


def test_cli_refuses_a_store_from_another_sweep(tmp_path, capsys):
    store = tmp_path / "s"
    assert main(["sweep", "--omega", "1,2", "--out", str(store), "--no-progress"]) == 0
    before = snapshot(store)
    assert main(["sweep", "--omega", "1,3", "--out", str(store), "--resume", "--no-progress"]) == 2
    assert "holds another sweep (it differs in axes.omega)" in capsys.readouterr().err
    run_basin(CIRCLE, "circle", grid=4, t_final=10.0, store=tmp_path / "b")
    assert main(["sweep", "--omega", "1,2", "--out", str(tmp_path / "b"), "--resume", "--no-progress"]) == 2
    assert "holds a herdkit basin store from another sweep" in capsys.readouterr().err
    assert snapshot(store) == before


def _cli(args):
    return subprocess.Popen([sys.executable, "-m", "herdkit", *args], stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True)


def test_cli_killed_then_resumed_equals_uninterrupted(tmp_path):
    """SIGKILL the client after some chunks; the rerun computes only the rest, same table."""
    store, ref_table = tmp_path / "s", tmp_path / "ref.csv"
    args = ["sweep", "--omega", "1:3:8", "--basin-grid", "12", "--t-final", "60", "--no-progress", "--json"]
    proc = _cli([*args, "--out", str(store)])
    deadline = time.monotonic() + 120
    while time.monotonic() < deadline and len(list((store / "chunks").glob("*.npz"))) < 2 and proc.poll() is None:
        time.sleep(0.05)
    proc.send_signal(signal.SIGKILL)
    proc.wait()
    done = {p.name for p in (store / "chunks").glob("*.npz")}
    assert 2 <= len(done) < 8, "the run finished before it could be killed; make it slower"
    resumed = _cli([*args, "--out", str(store), "--resume"])
    out, err = resumed.communicate(timeout=300)
    assert resumed.returncode == 0, err
    run = json.loads(out)["run"]
    assert run["reused"] == len(done) and run["computed"] == 8 - len(done)
    full = _cli([*args, "--table", str(ref_table)])
    out_full, err = full.communicate(timeout=300)
    assert full.returncode == 0, err
    assert (store / "sweep.csv").read_text() == ref_table.read_text()
    assert json.loads(out)["rows"] == json.loads(out_full)["rows"]


def test_cli_interrupted_says_how_to_resume(tmp_path, capsys):
    store = tmp_path / "s"
    with interrupt_after(2):
        assert main(["sweep", "--omega", "1:3:5", "--chunk-size", "1", "--out", str(store), "--no-progress"]) == 130
    assert "rerun the same command with --resume" in capsys.readouterr().err
    assert main(["sweep", "--omega", "1:3:5", "--chunk-size", "1", "--out", str(store), "--resume", "--json",
                 "--no-progress"]) == 0
    run = json.loads(capsys.readouterr().out)["run"]
    assert (run["computed"], run["reused"]) == (3, 2)


def test_parquet_table_equals_csv(tmp_path):
    import pyarrow.parquet as pq  # the parquet extra, part of the test extra: a missing one fails, never skips
    assert main(["sweep", "--omega", "1,2", "--k1", "0,1", "--table", str(tmp_path / "t.csv"), "--no-progress"]) == 0
    table = pq.read_table(tmp_path / "t.parquet").to_pydict()
    ref = parameter_sweep(omega="1,2", k1="0,1")
    assert table["r_star"] == ref.columns["r_star"].tolist()
    assert table["conditions_hold"] == ref.columns["conditions_hold"].tolist()
    assert table["kind"] == ref.columns["kind"].tolist()


def test_a_killed_worker_process_is_survived(tmp_path):
    """A worker process dies mid-chunk (os._exit): its chunks are retried on a fresh pool, nothing is lost."""
    ref = run_basin(SPIRAL, "follower", grid=8, tile=4, **W1)
    with inject("basin", exit_once=[3], marker_dir=tmp_path), make_executor("processes", workers=2) as ex:
        res = run_basin(SPIRAL, "follower", grid=8, tile=4, executor=ex, store=tmp_path / "s", **W1)
    assert (tmp_path / "exited-3").exists()  # the worker really died there
    assert_same_map(res, ref)
    retried = res.info["run"]["retried"]
    assert 3 in {r["chunk"] for r in retried} and all("BrokenProcessPool" in r["error"] for r in retried)
    assert len(list((tmp_path / "s" / "chunks").glob("*.npz"))) == 4


def test_basin_cli_helpers_give_the_one_shot_map(tmp_path):
    """What `herdkit basin --store/--resume/--processes/--dask` will call (herdkit.cli.sweep helpers)."""
    from herdkit.cli._common import HerdkitParser
    from herdkit.cli.sweep import add_basin_scale_arguments, run_basin_from_args, wants_scale_out

    parser = HerdkitParser(prog="basin")
    add_basin_scale_arguments(parser)
    base = dict(case="follower", kappa=1.0, psi0=None, t_final=100.0, rtol=1e-8, atol=1e-10, settle_tol=None,
                workers=None, no_progress=True)
    args = parser.parse_args(["--store", str(tmp_path / "s"), "--tile", "5"])
    vars(args).update(base)
    assert wants_scale_out(args) and not wants_scale_out(parser.parse_args([]))
    lone = parser.parse_args(["--resume"])
    vars(lone).update(base)
    assert wants_scale_out(lone)
    with pytest.raises(ValueError, match="`--resume` needs `--store DIR`"):
        run_basin_from_args(lone, SPIRAL, grid=12, extent=W1["extent"])
    res = run_basin_from_args(args, SPIRAL, grid=12, extent=W1["extent"])
    assert_same_map(res, hk.basin(SPIRAL, "follower", grid=12, **W1))
    with pytest.raises(ValueError, match="already holds 9 of 9 chunks of this sweep; pass resume"):
        run_basin_from_args(args, SPIRAL, grid=12, extent=W1["extent"])
    args.resume = True
    assert run_basin_from_args(args, SPIRAL, grid=12, extent=W1["extent"]).info["run"]["reused"] == 9
    args.kappa = 1.1
    with pytest.raises(ValueError, match=r"differs in kappa"):
        run_basin_from_args(args, SPIRAL, grid=12, extent=W1["extent"])


def test_monte_carlo_flocks_resume_and_match_direct_simulation(tmp_path):
    from herdkit.engine import simulate_flock
    from herdkit.sweep import random_flock, run_flocks

    opts = dict(radius=1.2, seed=7, t_final=60.0)
    with interrupt_after(2), pytest.raises(KeyboardInterrupt):
        run_flocks(SPIRAL, 5, 6, store=tmp_path / "s", **opts)
    ens = run_flocks(SPIRAL, 5, 6, store=tmp_path / "s", resume=True, **opts)
    assert (ens.info["run"]["computed"], ens.info["run"]["reused"]) == (3, 2)
    assert ens.final_uv.shape == (5, 6, 2) and ens.status.shape == (5, 6)
    # the same engine call on flock 3 alone: bit for bit
    direct = simulate_flock(SPIRAL, random_flock(6, 1.2, 7, 3), 60.0, t_eval=[60.0], store=1)
    np.testing.assert_array_equal(ens.final_uv[3], direct.final_uv)
    assert ens.kappa[3] == direct.kappa
    eq = hk.equilibria(SPIRAL, kappa=direct.kappa)[0]
    np.testing.assert_array_equal(ens.distance[3], np.hypot(*(direct.final_uv - eq.uv).T))
    # an independent reference for every flock: herdkit.simulate (SciPy DOP853, rtol 1e-10, the coupled
    # n-evader system, not the engine's leader table), compared in the rotating (u, v) frame
    tol = 1e-3 * SPIRAL.R  # FlockEnsemble.converged's default
    ref_converged = []
    for i in range(5):
        traj = hk.simulate(SPIRAL, random_flock(6, 1.2, 7, i), 60.0, t_eval=[0.0, 60.0])
        assert traj.status == hk.Status.COMPLETED
        uv = traj.positions("uv")[-1]
        # engine rtol 1e-8 against the reference's 1e-10: the final states agree to 1e-5 (3e-6 measured)
        np.testing.assert_allclose(ens.final_uv[i], uv, rtol=0, atol=1e-5, err_msg=f"flock {i}")
        assert ens.kappa[i] == traj.kappa  # both: the initial radius of the farthest evader
        eq = hk.equilibria(SPIRAL, kappa=traj.kappa)[0]  # the common equilibrium, from the theory
        d = np.hypot(*(uv - eq.uv).T)
        # every evader is far from the threshold (1e-6 vs > 5 measured), so 1e-5 state errors cannot flip a flag
        assert not np.any((d > tol / 100) & (d < 100 * tol)), d
        ref_converged.append(d <= tol)
    ref_converged = np.array(ref_converged)
    np.testing.assert_array_equal(ens.converged(), ref_converged)
    assert 0 < ref_converged.sum() < ref_converged.size  # some evaders converge, some do not
    assert ens.converged_fraction() == ref_converged.sum() / ref_converged.size  # 12 of 30
    assert not np.array_equal(ens.final_uv[0], ens.final_uv[1])  # flocks differ
