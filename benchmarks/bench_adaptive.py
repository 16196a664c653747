"""Boundary-adaptive basin maps (herdkit.adaptive_basin) on workload W1, with peak memory.

W1: the follower basin S^i of the paper's Fig 3 (spiral law k=1, k1=1, R=2, ω=2; the leader at
(1, 0); grid over [−2, 2]², rtol 1e-8, atol 1e-10, t_final 100).

Prints, measured in the same run:
* W1 at 1024²: hk.basin (brute force) and hk.adaptive_basin, wall times and their ratio, the
  share of cells the adaptive map integrated, and whether the two maps agree cell for cell; the
  same adaptive map in 16 tiles (with their halo) against the whole one, cell for cell;
* W1 at each ``--big`` size (default 4096; 16384 with ``--big 4096 16384``): hk.adaptive_basin
  alone, each in its own process so that its peak resident memory (ru_maxrss) is its own: wall
  time, peak RSS, trajectories integrated, the brute-force time estimated from the 1024² rate
  (per-trajectory cost measured above × N²) and the ratio against it; targets 20 s at 4096² and
  5 min at 16384² on 2 cores. ``--store DIR`` also writes each big map into DIR/w1_N.zarr as it is
  computed (tile by tile).

Usage::

    python benchmarks/bench_adaptive.py [--grid 1024] [--big 4096 16384] [--workers 2] [--store DIR]
"""

from __future__ import annotations

import argparse
import json
import os
import resource
import subprocess
import sys
import time

import numpy as np

import herdkit as hk

P = hk.HerdingParams(k=1.0, omega=2.0, R=2.0, k1=1.0)
KW = dict(kappa=1.0, psi0=0.0, extent=(-2.0, 2.0, -2.0, 2.0), t_final=100.0, rtol=1e-8, atol=1e-10)
TARGETS = {4096: 20.0, 16384: 300.0}


def _adaptive_line(info: dict, wall: float) -> str:
    return (f"{wall:.2f} s wall, {info['integrated_fraction']:.2%} of cells integrated (coarse {info['coarse']}, "
            f"tile {info['tile']}, halo {info['halo']}), {info['verified_samples']} verified "
            f"({info['random_samples']} at random), {info['verification_disagreements']} disagreements, "
            f"{info['unresolved']} unresolved")


def _cpu() -> float:
    r = resource.getrusage(resource.RUSAGE_SELF)
    return r.ru_utime + r.ru_stime


def _one(n: int, workers, store) -> None:
    """Child process: one adaptive map; prints one JSON line (wall and CPU seconds, inside the engine and in all)."""
    from herdkit.roa import adaptive as A

    hk.basin(P, "follower", grid=4, **KW)  # compile / load the cache outside the timing
    spent = {"wall": 0.0, "cpu": 0.0}
    real = A.label_points

    def timed(*a, **k):  # the engine's share: integration runs on every thread, the rest on one
        w, c = time.perf_counter(), _cpu()
        out = real(*a, **k)
        spent["wall"] += time.perf_counter() - w
        spent["cpu"] += _cpu() - c
        return out

    A.label_points = timed
    t0, c0 = time.perf_counter(), _cpu()
    kw = dict(store=os.path.join(store, f"w1_{n}.zarr")) if store else {}
    res = hk.adaptive_basin(P, "follower", grid=n, workers=workers, **KW, **kw)
    wall, cpu = time.perf_counter() - t0, _cpu() - c0
    rss = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss * 1024  # kilobytes on Linux
    info = {k: v for k, v in res.info.items() if isinstance(v, (int, float, str, bool, type(None)))}
    print(json.dumps({"wall": wall, "cpu": cpu, "engine_wall": spent["wall"], "engine_cpu": spent["cpu"], "rss": rss,
                      "fraction": res.fraction, "info": info, "trajectories": int(res.integrated.sum()),
                      "load": os.getloadavg()[0]}))


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--grid", type=int, default=1024)
    ap.add_argument("--big", type=int, nargs="*", default=[4096], help="adaptive-only grids (none: skip)")
    ap.add_argument("--workers", type=int, default=None)
    ap.add_argument("--store", default=None, help="folder for the big maps' Zarr stores")
    ap.add_argument("--one", type=int, default=None, help=argparse.SUPPRESS)
    args = ap.parse_args()
    if args.one is not None:
        _one(args.one, args.workers, args.store)
        return
    print(f"machine: {os.cpu_count()} cores, load average before start {os.getloadavg()[0]:.2f}")
    t0 = time.perf_counter()
    hk.basin(P, "follower", grid=4, **KW)  # compile / load the cache
    print(f"warm-up (compile or cache load): {time.perf_counter() - t0:.2f} s")

    n = args.grid
    t0 = time.perf_counter()
    ref = hk.basin(P, "follower", grid=n, workers=args.workers, **KW)
    t_ref = time.perf_counter() - t0
    print(f"W1 {n}^2 brute force (hk.basin): {t_ref:.2f} s wall, basin fraction {ref.fraction:.6f}")
    t0 = time.perf_counter()
    res = hk.adaptive_basin(P, "follower", grid=n, workers=args.workers, **KW)
    t_ad = time.perf_counter() - t0
    print(f"W1 {n}^2 adaptive (hk.adaptive_basin): {_adaptive_line(res.info, t_ad)}")
    differ = int(np.sum(res.labels != ref.labels))
    print(f"W1 {n}^2: speed-up brute force / adaptive {t_ref / t_ad:.1f}x; cell-for-cell equal: "
          f"{'YES' if differ == 0 else 'NO'} ({differ} of {n * n} cells differ)")
    t0 = time.perf_counter()
    tiled = hk.adaptive_basin(P, "follower", grid=n, workers=args.workers, tile=n // 4, **KW)
    t_tiled = time.perf_counter() - t0
    seams = {k: int(np.sum(getattr(tiled, k) != getattr(res, k))) for k in ("labels", "integrated", "unresolved")}
    print(f"W1 {n}^2 in 16 tiles of {n // 4}^2 (halo {tiled.info['halo']}): {t_tiled:.2f} s wall; equal to the whole "
          f"map cell for cell: {'YES' if not any(seams.values()) else 'NO'} (cells differing: {seams})")
    per_cell = t_ref / (n * n)
    del ref, res, tiled
    sys.stdout.flush()

    for m in args.big:
        cmd = [sys.executable, __file__, "--one", str(m)] + (["--workers", str(args.workers)] if args.workers else []) \
            + (["--store", args.store] if args.store else [])
        out = subprocess.run(cmd, check=True, capture_output=True, text=True).stdout.strip().splitlines()[-1]
        r = json.loads(out)
        brute = per_cell * m * m
        print(f"W1 {m}^2 adaptive: {_adaptive_line(r['info'], r['wall'])}; {r['trajectories']} trajectories; "
              f"basin fraction {r['fraction']:.6f}; peak RSS {r['rss'] / 1024**3:.2f} GiB "
              f"({r['rss'] / (m * m):.1f} bytes per cell); load average at the end {r['load']:.2f}")
        print(f"W1 {m}^2: brute force estimated from the {n}^2 rate {brute:.0f} s, ratio {brute / r['wall']:.0f}x")
        # on a shared machine: the CPU seconds say what a quiet one would take (the engine on every core,
        # the refinement's array work on one)
        cores = os.cpu_count() or 1
        rest = r["cpu"] - r["engine_cpu"]
        print(f"W1 {m}^2: CPU {r['cpu']:.1f} s ({r['engine_cpu']:.1f} s in the engine, {r['engine_wall']:.1f} s of its "
              f"wall), so on {cores} quiet cores about {r['engine_cpu'] / cores + rest:.0f} s")
        if m in TARGETS:
            t = TARGETS[m]
            print(f"target W1 at {m}^2 adaptive in <= {t:g} s: {'MET' if r['wall'] <= t else 'NOT MET'} "
                  f"({r['wall']:.1f} s)")
        sys.stdout.flush()


if __name__ == "__main__":
    main()
