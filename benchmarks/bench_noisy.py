"""Many noisy flocks: 10^4 flocks of 100 evaders to t = 100 through herdkit.engine.simulate_noisy_flocks.

The paper's model (k = 1, ω = 2, R = 2, k1 = 1, the spiral law fed back from the initially
farthest evader); each flock 100 evaders uniform in the disc of radius 0.5 (flock i from
``default_rng([0, i])``), a start from which the deterministic flock is herded; evader noise
σ_e = 0.05; herded time with ε = 0.75 about the common equilibrium (at σ_e = 0.05 the farthest
of 100 evaders stays about 0.3–0.45 from it, with excursions: at ε = 0.5 the last one is
late in most runs).

The scheme is ``weak2`` by default, the explicit weak order-2 scheme for additive noise
(stochastic Heun, Kloeden & Platen 1992 eq. (15.1.1)) with three-point increments: the
scheme for what a Monte Carlo study asks (probabilities, settling-time distributions),
two drift evaluations a step and one uniform number per two evaders. ``--scheme sra1``
times the pathwise (strong order 1.5) default of single runs, which draws four normals per
evader and step; ``--scheme euler-maruyama`` the one-stage scheme, whose radius artefact in
the turning frame (e^{ω² h t / 2}) rules it out at this step.

The step dt = 0.01. At the common equilibrium the leader's Jacobian has eigenvalues
−0.61 ± 2.53i and a follower's −0.42 ± 1.55i, so h|λ| ≈ 0.026; the binding scale is the
transient: evaders that pass near the pursuer move at k/d², and a coarser step turns
close passes into spurious escapes (with Euler–Maruyama on 100 flocks: 4 lost leaders at
dt = 0.02, 68 at dt = 0.05, none at 0.01).

Cost model: 10⁴ flocks × 100 evaders × 10⁴ steps = 10¹⁰ evader-steps. The engine's CPU
time per evader-step (measured on 100 flocks, one worker, ``resource.getrusage``) is about
7.5 ns for weak2's deterministic part (two vectorised drift evaluations), plus about 2–4 ns
for its random numbers; SRA1's four normals add about 12 ns. So weak2 needs about
100–120 core-seconds, 50–60 s on two idle cores, SRA1 about twice that. The wall time below
is on the cores given; a shared machine slows it, and the script prints the CPU time too.

Measured (2 cores, load 0.7 at the start): ``python benchmarks/bench_noisy.py --flocks 10000
--reference 5`` — weak2, engine 56.0 s (5.6 ms per flock, 10.9 ns CPU per evader-step), all
flocks herded within ε = 0.75 by t = 100, median T_h = 6.91; simulate_sde 1.44 s per flock, ratio
257x. ``--flocks 1000 --reference 2 --scheme sra1``: 14.3 s for 1000 flocks (28.0 ns per
evader-step, so about 143 s for 10⁴), 0.999 herded, median T_h = 6.84; ratio 107x.

The reference path, ``herdkit.stochastic.simulate_sde`` (NumPy, one flock at a time, the
same scheme and the same random numbers), runs on the first ``--reference`` flocks in the
same script; the ratio is its time per flock over the engine's (wall time, the engine on
all the cores given by ``--workers``).

Usage::

    python benchmarks/bench_noisy.py [--flocks 10000] [--reference 20] [--workers 2] [--dt 0.01]
                                     [--scheme weak2|sra1|euler-maruyama]
"""

from __future__ import annotations

import argparse
import resource
import time

import numpy as np

import herdkit as hk
from herdkit.engine import simulate_noisy_flocks
from herdkit.model import Disturbance
from herdkit.stochastic import SCHEMES, simulate_sde

P = hk.HerdingParams(k=1.0, omega=2.0, R=2.0, k1=1.0)
N_EVADERS = 100
T_FINAL = 100.0
NOISE = Disturbance(noise=0.05)
EPSILON = 0.75
RADIUS = 0.5


def cpu_seconds() -> float:
    """CPU time of this process, its threads included."""
    r = resource.getrusage(resource.RUSAGE_SELF)
    return r.ru_utime + r.ru_stime


def flock(i: int) -> np.ndarray:
    rng = np.random.default_rng([0, i])
    r = RADIUS * np.sqrt(rng.uniform(size=N_EVADERS))
    a = rng.uniform(0.0, 2.0 * np.pi, size=N_EVADERS)
    return np.stack([r * np.cos(a), r * np.sin(a)], -1)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--flocks", type=int, default=10_000)
    ap.add_argument("--reference", type=int, default=20, help="flocks also run by simulate_sde")
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--dt", type=float, default=0.01)
    ap.add_argument("--scheme", default="weak2", choices=SCHEMES)
    a = ap.parse_args()

    # compile (or load the cache) outside the timing
    simulate_noisy_flocks(P, flock(0)[None, :4], 1.0, disturbance=NOISE, dt=a.dt, epsilon=EPSILON, workers=a.workers)

    c0 = cpu_seconds()
    t0 = time.perf_counter()
    res = simulate_noisy_flocks(P, flock, T_FINAL, n_flocks=a.flocks, disturbance=NOISE, dt=a.dt, seed=1,
                                epsilon=EPSILON, workers=a.workers, scheme=a.scheme)
    engine = time.perf_counter() - t0
    engine_cpu = cpu_seconds() - c0
    herded = np.isfinite(res.herded_time)
    statuses = dict(zip(*(x.tolist() for x in np.unique(res.status, return_counts=True))))
    print(f"engine: {a.flocks} flocks x {N_EVADERS} evaders to t = {T_FINAL:g}, dt = {a.dt:g} "
          f"({res.n_steps} steps, {a.scheme}), {a.workers} workers: {engine:.1f} s "
          f"({engine / a.flocks * 1e3:.2f} ms per flock; target <= 60 s for 10^4 flocks); CPU {engine_cpu:.1f} s, "
          f"{engine_cpu / (a.flocks * N_EVADERS * res.n_steps) * 1e9:.2f} ns per evader-step")
    print(f"  herded within eps = {EPSILON:g} by t = {T_FINAL:g}: {herded.mean():.3f} of the flocks, median T_h = "
          f"{np.median(res.herded_time[herded]) if herded.any() else float('nan'):.2f}; statuses {statuses}; "
          f"flocks stopped (feedback evader lost): {int(np.sum(np.isfinite(res.t_stop)))}")

    if a.reference > 0:
        t0 = time.perf_counter()
        for i in range(a.reference):
            simulate_sde(P, flock(i), T_FINAL, disturbance=NOISE, dt=a.dt, seed=1, index=i, t_eval=[T_FINAL],
                         scheme=a.scheme)
        ref = time.perf_counter() - t0
        per_ref = ref / a.reference
        per_engine = engine / a.flocks
        print(f"reference simulate_sde: {a.reference} flocks in {ref:.1f} s ({per_ref:.2f} s per flock)")
        print(f"ratio (reference per flock / engine per flock): {per_ref / per_engine:.0f}x")


if __name__ == "__main__":
    main()
