"""Large flocks: 10^5 and 10^6 evaders to t = 50 through the engine.

Spiral law k=1, k1=1, R=2, ω=2; evaders uniform in the disc of radius 1 (seed 0),
so the leader (farthest) has κ ≈ 1; outputs at t = 0, 5, …, 50 (11 times); the
positions of 1000 evenly chosen evaders are kept, plus every evader's final state
(memory bounded; ``simulate_flock(out=...)`` streams the full output instead).

Baseline measured in the same run: ``herdkit.simulate`` (SciPy solve_ivp DOP853,
the reference path) on a flock of ``--baseline`` evaders with the same leader,
per evader, and its agreement with the engine on those evaders.

Usage::

    python benchmarks/bench_flock.py --sizes 100000 1000000
"""

from __future__ import annotations

import argparse
import os
import time

import numpy as np

import herdkit as hk
from herdkit.engine import simulate_flock

P = hk.HerdingParams(k=1.0, omega=2.0, R=2.0, k1=1.0)
T_EVAL = np.linspace(0.0, 50.0, 11)


def disc(n: int, seed: int = 0) -> np.ndarray:
    rng = np.random.default_rng(seed)
    r = np.sqrt(rng.uniform(size=n))
    th = rng.uniform(0, 2 * np.pi, size=n)
    return np.stack([r * np.cos(th), r * np.sin(th)], -1)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--sizes", type=int, nargs="+", default=[100_000, 1_000_000])
    ap.add_argument("--baseline", type=int, default=50, help="evaders in the SciPy reference flock")
    ap.add_argument("--rtol", type=float, default=1e-8)
    ap.add_argument("--atol", type=float, default=1e-10)
    ap.add_argument("--workers", type=int, default=None)
    args = ap.parse_args()
    print(f"flock benchmark: spiral law {P.to_dict()}, to t = 50, rtol {args.rtol:g}, atol {args.atol:g}")
    print(f"machine: {os.cpu_count()} cores, load average before start {os.getloadavg()[0]:.2f}")
    t0 = time.perf_counter()
    simulate_flock(P, disc(10), 50.0, t_eval=T_EVAL)
    print(f"warm-up (compile or cache load): {time.perf_counter() - t0:.2f} s")

    # baseline: the reference path on a small flock with the same leader as the big ones
    big = disc(max(args.sizes))
    lead = int(np.argmax(np.hypot(big[:, 0], big[:, 1])))
    small = np.concatenate([big[lead : lead + 1], big[: args.baseline - 1]])
    t0 = time.perf_counter()
    ref = hk.simulate(P, small, 50.0, t_eval=T_EVAL, rtol=args.rtol, atol=args.atol)
    t_ref = (time.perf_counter() - t0) / small.shape[0]
    eng = simulate_flock(P, small, 50.0, t_eval=T_EVAL, rtol=args.rtol, atol=args.atol)
    err = np.max(np.abs(eng.positions("xy") - ref.evaders))
    print(f"baseline herdkit.simulate (solve_ivp DOP853) on {small.shape[0]} evaders: {t_ref * 1e3:.2f} ms per evader; "
          f"engine vs baseline max |difference| over all outputs {err:.2e}")

    for n in args.sizes:
        flock = big[:n] if n <= big.shape[0] else disc(n)
        t0, c0 = time.perf_counter(), time.process_time()
        res = simulate_flock(P, flock, 50.0, t_eval=T_EVAL, rtol=args.rtol, atol=args.atol, store=1000, workers=args.workers)
        wall, cpu = time.perf_counter() - t0, time.process_time() - c0
        print(f"engine, {n} evaders: CPU time of all threads {cpu:.2f} s ({cpu / n * 1e6:.2f} us per evader); "
              f"load average now {os.getloadavg()[0]:.2f} (other processes share the cores)")
        r_end = np.hypot(res.final_uv[:, 0], res.final_uv[:, 1])
        print(f"engine, {n} evaders: {wall:.2f} s wall ({wall / n * 1e6:.2f} us per evader, "
              f"ratio baseline/engine {t_ref / (wall / n):.0f}x), {res.n_rhs.mean():.0f} RHS evaluations and "
              f"{res.n_steps.mean():.0f} steps per evader; stored {res.uv.shape}; "
              f"final radius median {np.median(r_end):.4f}; statuses {np.bincount(res.status).tolist()}")
        if n == 1_000_000:
            print(f"target 10^6 evaders to t = 50 in <= 60 s: {'MET' if wall <= 60 else 'NOT MET'} ({wall:.1f} s)")


if __name__ == "__main__":
    main()
