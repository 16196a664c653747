"""Environment steps per second of herdkit/Herding-v0 for 10 evaders on one core.

    NUMBA_NUM_THREADS=1 python benchmarks/bench_gym.py [--seconds 2] [--num-envs 64]

Measured, each the best of three rounds of about ``--seconds`` (the cases in turn within a round), with a fixed sequence of
random actions uniform in the action box (the paper's example, dt = 0.05, 4 RK4
substeps, episodes reset when they end):

* the single environment, bare (``HerdingEnv``) and as ``gymnasium.make`` returns it
  (with Gymnasium's order-enforcing and checking wrappers);
* the native vector environment (``make_vec(..., vectorization_mode="vector_entry_point")``),
  counting every environment's step, and Gymnasium's ``SyncVectorEnv`` of the same;
* a pure NumPy baseline typed out here: the same dynamics and scheme (the paper's law
  k/d^2, RK4 substeps cut where an evader would move by more than 0.1 of its distance to
  the pursuer), vectorised over the evaders.

Each rate is printed with its ratio to the target of 1e4 steps per second and to the
NumPy baseline. ``--baselines`` prints instead the outcomes of the spiral-law baseline (both
feedbacks) and of standing still on the default environment, seeds 0-99.
"""

from __future__ import annotations

import argparse
import math
import os
import time

os.environ.setdefault("NUMBA_NUM_THREADS", "1")

import gymnasium  # noqa: E402
import numpy as np  # noqa: E402

import herdkit.gym as hg  # noqa: E402

TARGET = 1e4
N_EVADERS = 10


def numpy_step(x, p, a, dt, substeps, k=1.0, eta=0.1):
    """One action of the same scheme in NumPy: RK4 substeps of dx_i/dt = k (x_i - x_p)/d_i^3, x_p = p + s a."""
    def vel(x, xp):
        d = x - xp
        d2 = np.einsum("ij,ij->i", d, d)
        return (k / (d2 * np.sqrt(d2)))[:, None] * d, d2.min()

    h_sub = dt / substeps
    speed_a = math.hypot(a[0], a[1])
    for s in range(substeps):
        start, end, count, j = s * h_sub, (s + 1) * h_sub, 1, 0
        while j < count:
            t = start + (end - start) * j / count
            k1, dmin2 = vel(x, p + t * a)
            need = (end - start) * (count - j) / count * (math.sqrt(np.max(np.einsum("ij,ij->i", k1, k1))) + speed_a)
            limit = eta * math.sqrt(dmin2)
            if need > limit:
                start, count, j = t, math.ceil(need / limit), 0
            h = (end - start) / count
            k2, _ = vel(x + 0.5 * h * k1, p + (t + 0.5 * h) * a)
            k3, _ = vel(x + 0.5 * h * k2, p + (t + 0.5 * h) * a)
            k4, _ = vel(x + h * k3, p + (t + h) * a)
            x = x + h / 6.0 * (k1 + 2.0 * (k2 + k3) + k4)
            j += 1
    return x, p + dt * a


def rates(runs, seconds, rounds=3):
    """Best steps per second of each ``run(budget)`` (which returns the steps it took) over ``rounds`` rounds, the
    runs taken in turn within a round (so that a burst of load on the shared machine hits them alike)."""
    best = [0.0] * len(runs)
    for _ in range(rounds):
        for i, run in enumerate(runs):
            t0 = time.perf_counter()
            steps = run(seconds)
            best[i] = max(best[i], steps / (time.perf_counter() - t0))
    return best


def single_run(env, actions):
    def run(seconds):
        env.reset(seed=0)
        steps, t_end = 0, time.perf_counter() + seconds
        while time.perf_counter() < t_end:
            for a in actions:
                _, _, terminated, truncated, _ = env.step(a)
                steps += 1
                if terminated or truncated:
                    env.reset()
        return steps
    return run


def vector_run(envs, actions):
    def run(seconds):
        envs.reset(seed=0)
        steps, t_end = 0, time.perf_counter() + seconds
        while time.perf_counter() < t_end:
            for a in actions:
                envs.step(a)
                steps += envs.num_envs
        return steps
    return run


def numpy_run(env, actions):
    c = env.config

    def run(seconds):
        obs, _ = env.reset(seed=0)
        x, p = obs[: 2 * N_EVADERS].reshape(-1, 2), obs[2 * N_EVADERS: 2 * N_EVADERS + 2]
        steps, t_end = 0, time.perf_counter() + seconds
        while time.perf_counter() < t_end:
            for a in actions[:100]:
                x, p = numpy_step(x, p, a, c.dt, c.substeps)
                steps += 1
                if np.max(np.hypot(x[:, 0], x[:, 1])) >= c.escape_radius or math.hypot(*p) >= c.escape_radius:
                    obs, _ = env.reset()
                    x, p = obs[: 2 * N_EVADERS].reshape(-1, 2), obs[2 * N_EVADERS: 2 * N_EVADERS + 2]
        return steps
    return run


def baselines(seeds=range(100)) -> None:
    """The outcomes of the spiral law (both feedbacks) and of standing still on the default environment."""
    from collections import Counter

    env = gymnasium.make(hg.ENV_ID)
    policies = [("spiral law, farthest feedback", hg.SpiralPolicy(env)),
                ("spiral law, the paper's leader feedback", hg.SpiralPolicy(env, feedback="initial-farthest")),
                ("standing still (ZeroPolicy)", hg.ZeroPolicy(env))]
    print(f"default herdkit/Herding-v0, seeds {seeds[0]}-{seeds[-1]}")
    for name, policy in policies:
        outcomes, returns, times = Counter(), [], []
        for seed in seeds:
            obs, _ = env.reset(seed=seed)
            total = 0.0
            while True:
                obs, reward, terminated, truncated, info = env.step(policy(obs))
                total += reward
                if terminated or truncated:
                    break
            outcomes[info["outcome"]] += 1
            returns.append(total)
            if info["outcome"] == "herded":
                times.append(info["time"])
        herded = (f", herded by t = {max(times):.3g} (median {np.median(times):.3g})" if times else "")
        print(f"{name:42s} {dict(outcomes)}{herded}, mean return {np.mean(returns):.3f}")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seconds", type=float, default=2.0)
    ap.add_argument("--num-envs", type=int, default=64)
    ap.add_argument("--baselines", action="store_true",
                    help="print the baselines' outcomes on seeds 0-99 instead of timing")
    args = ap.parse_args()
    if args.baselines:
        baselines()
        return
    import numba

    env = hg.HerdingEnv(n_evaders=N_EVADERS)
    v = env.config.max_speed
    rng = np.random.default_rng(0)
    actions = rng.uniform(-v, v, (1000, 2))
    batch = rng.uniform(-v, v, (200, args.num_envs, 2))
    # compile (or load from the cache) and check the NumPy scheme against the kernels once
    obs, _ = env.reset(seed=1)
    x, p = numpy_step(obs[:20].reshape(-1, 2), obs[20:22], actions[0], env.config.dt, env.config.substeps)
    obs, *_ = env.step(actions[0])
    assert np.max(np.abs(x.ravel() - obs[:20])) < 1e-12, "the NumPy baseline is not the same scheme"
    wrapped = gymnasium.make(hg.ENV_ID, n_evaders=N_EVADERS)
    native = gymnasium.make_vec(hg.ENV_ID, num_envs=args.num_envs, vectorization_mode="vector_entry_point",
                                n_evaders=N_EVADERS)
    sync = gymnasium.make_vec(hg.ENV_ID, num_envs=args.num_envs, vectorization_mode="sync", n_evaders=N_EVADERS)
    for e in (wrapped, native, sync):
        e.reset(seed=0)
        e.step(e.action_space.sample() * 0.0)

    print(f"herdkit/Herding-v0, {N_EVADERS} evaders, dt = {env.config.dt:g}, {env.config.substeps} RK4 substeps, "
          f"Numba threads: {numba.get_num_threads()}, load: {os.getloadavg()[0]:.2f}")
    names = ["NumPy baseline (typed out, single env)", "HerdingEnv (bare)", "gymnasium.make (wrapped)",
             f"make_vec vector_entry_point, {args.num_envs} envs", f"make_vec sync, {args.num_envs} envs"]
    runs = [numpy_run(env, actions), single_run(env, actions), single_run(wrapped, actions),
            vector_run(native, batch), vector_run(sync, batch)]
    rows = list(zip(names, rates(runs, args.seconds)))
    base = rows[0][1]
    print(f"{'':48s} {'steps/s':>12s} {'/ 1e4 target':>13s} {'/ NumPy':>9s}")
    for name, r in rows:
        print(f"{name:48s} {r:12.4g} {r / TARGET:13.2f} {r / base:9.1f}")


if __name__ == "__main__":
    main()
