"""Workload W1 on Dask: parallel efficiency (1 vs 2 local workers) and the Dask path's overhead.

W1: the follower basin S^i of the paper's Fig 3 — spiral law k=1, k1=1, R=2, ω=2;
the leader at (1, 0) (κ = 1, ψ0 = 0); follower grid over [−2, 2]², rtol 1e-8,
atol 1e-10, t_final 100 — at N×N (default 1024²).

Measured in the same run (all after a warm-up that loads the compiled engine):

* baseline: the plain engine, ``herdkit.basin`` with ``workers=1`` and ``workers=2`` threads;
* the Dask path, ``herdkit.sweep.run_basin`` on a ``LocalCluster`` (loopback) of 1 and
  of 2 single-threaded worker processes, tiles of T×T cells, cluster start-up and the
  workers' first load of the compiled engine timed separately from the map;

CPU seconds (engine threads; Dask workers + client) are printed too, as an overhead
measure that other load cannot inflate; the load average is printed with each (other processes share the cores), and all is
printed as ratios: parallel efficiency T(1 worker) / (2 · T(2 workers)) for both
paths, and the Dask path's overhead T_dask / T_engine at equal core counts. The Dask
maps are checked to equal the engine's cell for cell.

Usage::

    python benchmarks/bench_dask.py               # 1024², about 10 minutes on 2 cores
    python benchmarks/bench_dask.py --grid 256    # quick
"""

from __future__ import annotations

import argparse
import os
import sys
import time

import numpy as np

import herdkit as hk
from herdkit.sweep import DaskExecutor, run_basin

P = hk.HerdingParams(k=1.0, omega=2.0, R=2.0, k1=1.0)
W1 = dict(kappa=1.0, psi0=0.0, extent=(-2.0, 2.0, -2.0, 2.0), t_final=100.0, rtol=1e-8, atol=1e-10)


def same(a, b) -> bool:
    return all(np.array_equal(getattr(a, f), getattr(b, f)) for f in ("labels", "times", "status", "n_steps", "n_rhs"))


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--grid", type=int, default=1024, help="N x N cells (default 1024)")
    ap.add_argument("--tile", type=int, default=128, help="cells per tile side (default 128)")
    ap.add_argument("--skip-engine1", action="store_true", help="skip the 1-thread engine baseline")
    args = ap.parse_args()
    n = args.grid
    cores = os.cpu_count()
    print(f"W1 follower basin, {n}x{n} = {n * n} trajectories, tiles {args.tile}x{args.tile}, "
          f"{cores} cores, herdkit {hk.__version__}; load average before start {os.getloadavg()[0]:.2f}", flush=True)
    hk.basin(P, "follower", grid=8, **W1)  # warm-up: load the compiled engine

    times, cpu = {}, {}
    results = {}
    for threads in ((2,) if args.skip_engine1 else (1, 2)):
        t0, c0 = time.perf_counter(), time.process_time()
        results[f"engine{threads}"] = hk.basin(P, "follower", grid=n, workers=threads, **W1)
        times[f"engine{threads}"] = time.perf_counter() - t0
        cpu[f"engine{threads}"] = time.process_time() - c0
        print(f"  engine, {threads} thread(s): {times[f'engine{threads}']:.2f} s, CPU {cpu[f'engine{threads}']:.2f} s "
              f"(load average now {os.getloadavg()[0]:.2f})", flush=True)

    for workers in (1, 2):
        t0 = time.perf_counter()
        ex = DaskExecutor(workers=workers, threads=1)
        startup = time.perf_counter() - t0
        try:
            t0 = time.perf_counter()
            run_basin(P, "follower", grid=2 * workers, tile=2, executor=ex, **W1)  # workers load the engine
            warmup = time.perf_counter() - t0
            w0 = ex.client.run(time.process_time)
            t1, c1 = time.perf_counter(), time.process_time()
            res = run_basin(P, "follower", grid=n, tile=args.tile, executor=ex, **W1)
            times[f"dask{workers}"] = time.perf_counter() - t1
            w1 = ex.client.run(time.process_time)
            # CPU of the workers (engine + Dask's threads) and of the client (leader table, assembly)
            client_cpu = time.process_time() - c1
            cpu[f"dask{workers}"] = sum(w1[k] - w0[k] for k in w1) + client_cpu
        finally:
            ex.close()
        results[f"dask{workers}"] = res
        print(f"  dask LocalCluster, {workers} worker(s) x 1 thread: {times[f'dask{workers}']:.2f} s, "
              f"CPU {cpu[f'dask{workers}']:.2f} s of which client {client_cpu:.2f} s "
              f"(+ {startup:.2f} s cluster start-up, {warmup:.2f} s worker warm-up; load average now "
              f"{os.getloadavg()[0]:.2f})", flush=True)

    ref = results["engine2"]
    for key, res in results.items():
        if not same(res, ref):
            print(f"MISMATCH: {key} differs from the engine's map", file=sys.stderr)
            return 1
    print("  all maps equal cell for cell (labels, times, status, steps, RHS counts); "
          f"basin fraction {ref.fraction:.6f}")
    print("ratios:")
    print(f"  dask parallel efficiency  T(1 worker) / (2 T(2 workers)) = {times['dask1'] / (2 * times['dask2']):.3f}")
    if "engine1" in times:
        print(f"  engine parallel efficiency T(1 thread) / (2 T(2 threads)) = {times['engine1'] / (2 * times['engine2']):.3f}")
        print(f"  dask overhead, 1 core:  T_dask(1 worker) / T_engine(1 thread) = {times['dask1'] / times['engine1']:.3f}")
    print(f"  dask overhead, 2 cores: T_dask(2 workers) / T_engine(2 threads) = {times['dask2'] / times['engine2']:.3f}")
    base = "engine1" if "engine1" in cpu else "engine2"
    print(f"  dask CPU overhead (load-independent): CPU_dask(1 worker) / CPU_{base} = {cpu['dask1'] / cpu[base]:.3f}, "
          f"CPU_dask(2 workers) / CPU_{base} = {cpu['dask2'] / cpu[base]:.3f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
