"""herdkit.sweep on Dask (loopback): same results as serial, retries, resume, unreachable scheduler."""

from __future__ import annotations

import socket
import subprocess
import sys
import time

import numpy as np
import pytest

import distributed  # noqa: E402,F401  (the dask extra, part of the test extra: a missing one fails, never skips)

import herdkit as hk  # noqa: E402
from herdkit.cli import main  # noqa: E402
from herdkit.sweep import DaskExecutor, make_executor, parameter_sweep, run_basin  # noqa: E402
from _faults import inject, interrupt_after  # noqa: E402

SPIRAL = hk.HerdingParams(k=1.0, omega=2.0, R=2.0, k1=1.0)
W1 = dict(kappa=1.0, psi0=0.0, extent=(-2.0, 2.0, -2.0, 2.0), t_final=100.0)
FIELDS = ("labels", "times", "status", "n_steps", "n_rhs")


@pytest.fixture(scope="module")
def threaded_cluster():
    """A LocalCluster of two worker threads in this process, talking TCP on 127.0.0.1."""
    ex = DaskExecutor(workers=2, processes=False)
    yield ex
    ex.close()


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def test_local_cluster_equals_serial(threaded_cluster):
    ref = run_basin(SPIRAL, "follower", grid=16, tile=5, **W1)
    res = run_basin(SPIRAL, "follower", grid=16, tile=5, executor=threaded_cluster, **W1)
    for f in FIELDS:
        np.testing.assert_array_equal(getattr(res, f), getattr(ref, f), err_msg=f)
    assert res.equilibria == ref.equilibria and res.fraction == ref.fraction
    assert "LocalCluster on loopback, 2 workers" in res.info["run"]["executor"]
    assert threaded_cluster.client.scheduler.address.startswith("tcp://127.0.0.1:")


def test_dask_worker_processes_give_the_in_process_basin():
    """A LocalCluster of 2 worker processes runs a basin map (16^2 in tiles of 8): cell for cell the
    map hk.basin computes in this process (labels, times, status and work counters)."""
    import os

    ref = hk.basin(SPIRAL, "follower", grid=16, **W1)
    with make_executor("dask", workers=2) as ex:
        pids = set(ex.client.run(os.getpid).values())
        res = run_basin(SPIRAL, "follower", grid=16, tile=8, executor=ex, **W1)
    assert len(pids) == 2 and os.getpid() not in pids  # two worker processes, not this one
    assert "LocalCluster on loopback, 2 workers" in res.info["run"]["executor"]
    assert res.info["run"]["n_chunks"] == 4 and res.info["run"]["computed"] == 4
    for f in FIELDS:
        np.testing.assert_array_equal(getattr(res, f), getattr(ref, f), err_msg=f)
    assert res.equilibria == ref.equilibria and res.basin_label == ref.basin_label == 0
    assert 0 < ref.fraction < 1  # a map with a boundary


def test_worker_processes_equal_serial_and_retry(tmp_path):
    """Real worker processes (spawned; the faulty task reaches them pickled by reference to tests/_faults.py,
    which they import through the sys.path they got from this process): chunk 2 fails once and is retried."""
    ref = parameter_sweep(omega="1:3:4", R="1.5,2", basin_grid=8, t_final=50.0, chunk_size=2)
    with inject("sweep", fail_once=[2], marker_dir=tmp_path), make_executor("dask", workers=2) as ex:
        res = parameter_sweep(omega="1:3:4", R="1.5,2", basin_grid=8, t_final=50.0, chunk_size=2, executor=ex)
    for c in ref.columns:
        np.testing.assert_array_equal(res.columns[c], ref.columns[c], err_msg=c)
    assert [(r["chunk"], r["attempt"]) for r in res.info["run"]["retried"]] == [(2, 1)]
    assert "injected failure of chunk 2" in res.info["run"]["retried"][0]["error"]


def test_resume_on_a_running_scheduler(threaded_cluster, tmp_path):
    """Interrupt a run on the cluster, resume through --scheduler ADDRESS: only missing tiles, same map."""
    store = tmp_path / "s"
    ref = run_basin(SPIRAL, "follower", grid=12, tile=4, **W1)
    with interrupt_after(4), pytest.raises(KeyboardInterrupt):
        run_basin(SPIRAL, "follower", grid=12, tile=4, executor=threaded_cluster, store=store, **W1)
    assert len(list((store / "chunks").glob("*.npz"))) == 4
    address = threaded_cluster.client.scheduler.address
    with make_executor(scheduler=address, connect_timeout=30.0) as ex:
        res = run_basin(SPIRAL, "follower", grid=12, tile=4, executor=ex, store=store, resume=True, **W1)
    assert (res.info["run"]["computed"], res.info["run"]["reused"]) == (5, 4)
    for f in FIELDS:
        np.testing.assert_array_equal(getattr(res, f), getattr(ref, f), err_msg=f)


def test_cli_sweep_on_a_scheduler(threaded_cluster, tmp_path, capsys):
    address = threaded_cluster.client.scheduler.address
    table = tmp_path / "t.csv"
    assert main(["sweep", "--omega", "1,2", "--R", "2", "--scheduler", address, "--connect-timeout", "30", "--table", str(table),
                 "--no-progress"]) == 0
    assert f"on dask ({address}" in capsys.readouterr().out
    assert table.read_text().count("\n") == 3


def test_unreachable_scheduler_fails_fast():
    address = f"tcp://127.0.0.1:{free_port()}"
    t0 = time.monotonic()
    with pytest.raises(ValueError, match=rf"cannot reach the Dask scheduler at {address} within 2 s"):
        make_executor(scheduler=address, connect_timeout=2.0)
    assert time.monotonic() - t0 < 15


def test_cli_unreachable_scheduler_is_one_sentence_exit_2(tmp_path):
    address = f"tcp://127.0.0.1:{free_port()}"
    t0 = time.monotonic()
    proc = subprocess.run([sys.executable, "-m", "herdkit", "sweep", "--omega", "1,2", "--scheduler", address,
                           "--connect-timeout", "2", "--out", str(tmp_path / "s"), "--no-progress"],
                          capture_output=True, text=True, timeout=60)
    assert proc.returncode == 2
    err = proc.stderr.strip()
    assert err.startswith(f"herdkit sweep: error: cannot reach the Dask scheduler at {address} within 2 s")
    assert err.count("\n") == 0
    assert time.monotonic() - t0 < 30
    assert main(["sweep", "--scheduler", "localhost:8786", "--no-progress"]) == 2


@pytest.mark.slow
def test_a_killed_dask_worker_is_survived(tmp_path):
    """A Dask worker process dies mid-chunk: the nanny restarts it, the chunk runs again, same map."""
    ref = run_basin(SPIRAL, "follower", grid=12, tile=4, **W1)
    with inject("basin", exit_once=[3], marker_dir=tmp_path), make_executor("dask", workers=2) as ex:
        res = run_basin(SPIRAL, "follower", grid=12, tile=4, executor=ex, **W1)
    for f in FIELDS:
        np.testing.assert_array_equal(getattr(res, f), getattr(ref, f), err_msg=f)
    assert (tmp_path / "exited-3").exists()
