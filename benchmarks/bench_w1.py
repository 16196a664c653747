"""Workload W1: the follower basin S^i of the paper's Fig 3 on an N×N grid.

Spiral law k=1, k1=1, R=2, ω=2; evader 0 (the leader) at (1, 0), so κ = 1, ψ0 = 0;
follower grid over [−2, 2]², rtol 1e-8, atol 1e-10, t_final 100.

Prints, measured in the same run:
* engine: wall time for the grid, per trajectory, RHS evaluations and steps per trajectory;
* baseline: a plain ``scipy.integrate.solve_ivp(method="DOP853")`` loop (leader +
  follower integrated together, to t_final, same tolerances) on a random sample of
  the same grid points, per trajectory; the ratio baseline / engine;
* label agreement of the engine with (a) the SciPy loop's labels on the sample and
  (b) the engine itself at tight tolerances (rtol 1e-12, atol 1e-14) on the whole grid.

Usage::

    python benchmarks/bench_w1.py --grid 1024 --sample 200
"""

from __future__ import annotations

import argparse
import math
import os
import sys
import time

import numpy as np
from scipy.integrate import solve_ivp

import herdkit as hk
from herdkit.model import _formulas as F

P = hk.HerdingParams(k=1.0, omega=2.0, R=2.0, k1=1.0)
LEADER = (1.0, 0.0)
EXTENT = (-2.0, 2.0, -2.0, 2.0)
T_FINAL = 100.0


def _velocity(u, v, rp):
    """(u̇, v̇) of one evader in the frame turning with the pursuer, from the model's formulas (k/d², θ̇ = ω)."""
    f = F.speed_over_distance(F.LAW_INVERSE_POWER, P.k, 2.0, 0.0, (u - rp) ** 2 + v * v)
    return F.uv_velocity(u, v, rp, f, P.omega)


def pair_rhs(t, y):
    rp = F.pursuer_radius(math.hypot(y[0], y[1]), P.R, P.k1, 1.0)
    a = _velocity(y[0], y[1], rp)
    b = _velocity(y[2], y[3], rp)
    return [a[0], a[1], b[0], b[1]]


def scipy_label(point, targets, rtol, atol):
    """The plain loop: integrate to t_final, then classify the final state."""
    sol = solve_ivp(pair_rhs, (0.0, T_FINAL), [*LEADER, *point], method="DOP853", rtol=rtol, atol=atol)
    y = sol.y[2:, -1]
    for j, t in enumerate(targets):
        if t["stable"] and math.hypot(y[0] - t["u"], y[1] - t["v"]) < 2e-3:
            return j, sol.nfev
    rp_end = F.pursuer_radius(math.hypot(*sol.y[:2, -1]), P.R, P.k1, 1.0)
    if math.hypot(*y) > rp_end:
        return -2, sol.nfev  # outside the pursuer's orbit at t_final
    return -1, sol.nfev


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--grid", type=int, default=1024)
    ap.add_argument("--sample", type=int, default=200, help="grid points for the SciPy loop")
    ap.add_argument("--workers", type=int, default=None)
    ap.add_argument("--no-reference", action="store_true", help="skip the tight-tolerance engine reference")
    args = ap.parse_args()
    n = args.grid
    print(f"W1: follower basin, {n}x{n} = {n * n} trajectories, t_final {T_FINAL:g}, rtol 1e-8, atol 1e-10")
    print(f"machine: {os.cpu_count()} cores, load average before start {os.getloadavg()[0]:.2f}")

    t0 = time.perf_counter()
    hk.basin(P, "follower", kappa=1.0, grid=4, extent=EXTENT, t_final=T_FINAL)  # compile / load the cache
    print(f"warm-up (compile or cache load): {time.perf_counter() - t0:.2f} s")

    t0, c0 = time.perf_counter(), time.process_time()
    res = hk.basin(P, "follower", kappa=1.0, psi0=0.0, grid=n, extent=EXTENT, t_final=T_FINAL, rtol=1e-8,
                   atol=1e-10, workers=args.workers)
    wall, cpu = time.perf_counter() - t0, time.process_time() - c0
    print(f"engine: CPU time of all threads {cpu:.2f} s ({cpu / (n * n) * 1e6:.2f} us per trajectory); "
          f"load average now {os.getloadavg()[0]:.2f} (other processes share the cores)")
    per = wall / (n * n)
    print(f"engine: {wall:.2f} s wall for the grid (leader table included), {per * 1e6:.2f} us per trajectory")
    print(f"engine: {res.n_rhs.mean():.1f} RHS evaluations and {res.n_steps.mean():.1f} steps per trajectory")
    print(f"engine: counts {res.counts()}, basin fraction {res.fraction:.5f}, area {res.area:.5f}")

    rng = np.random.default_rng(0)
    idx = rng.choice(n * n, size=min(args.sample, n * n), replace=False)
    X, Y = np.meshgrid(res.x, res.y)
    pts = np.stack([X.ravel(), Y.ravel()], -1)[idx]
    eng_lab = res.labels.ravel()[idx]
    t0 = time.perf_counter()
    out = [scipy_label(p, res.equilibria, 1e-8, 1e-10) for p in pts]
    t_scipy = (time.perf_counter() - t0) / len(pts)
    sc_lab = np.array([o[0] for o in out])
    sc_nfev = np.mean([o[1] for o in out])
    print(f"scipy loop (solve_ivp DOP853, leader+follower, to t_final): {t_scipy * 1e3:.2f} ms per trajectory, "
          f"{sc_nfev:.0f} RHS evaluations per trajectory, on {len(pts)} sampled points")
    print(f"ratio scipy / engine per trajectory: {t_scipy / per:.0f}x")
    decided = sc_lab != -1
    agree = np.mean(eng_lab[decided] == sc_lab[decided]) if decided.any() else float("nan")
    print(f"label agreement with the scipy loop on the sample: {agree * 100:.2f}% of {decided.sum()} points the "
          f"loop decides ({np.sum(~decided)} undecided by the loop at t_final)")
    if not args.no_reference:
        t0 = time.perf_counter()
        ref = hk.basin(P, "follower", kappa=1.0, psi0=0.0, grid=n, extent=EXTENT, t_final=T_FINAL, rtol=1e-12,
                       atol=1e-14, workers=args.workers)
        agree_all = np.mean(ref.labels == res.labels)
        print(f"tight-tolerance reference (engine, rtol 1e-12, atol 1e-14; {time.perf_counter() - t0:.1f} s): "
              f"labels agree on {agree_all * 100:.4f}% of the {n * n} points "
              f"({np.sum(ref.labels != res.labels)} differ)")
    target = 60.0
    print(f"target W1 at 1024^2 in <= {target:g} s: "
          + (f"{'MET' if wall <= target else 'NOT MET'} ({wall:.1f} s)" if n == 1024 else f"(grid {n}; not the target size)"))
    sys.stdout.flush()


if __name__ == "__main__":
    main()
