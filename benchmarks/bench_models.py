"""The generic engine (any Model) against the specialised engine of herdkit 0.1.0, and law against law.

Workload W1: the follower basin of the paper's example (k = 1, omega = 2, R = 2, k1 = 1), the leader at
(1, 0) (kappa = 1, psi0 = 0), an N x N grid of cell centres over [-2, 2]^2, t_final = 100, rtol 1e-8,
atol 1e-10: a leader table (timed apart) and label_followers on the grid, the leader's stable
equilibrium as the target.

Measured in the same run, each in a fresh subprocess (same Python, same Numba, same workers), after a
warm-up run in that process (compiled code loaded from Numba's cache; the cache itself is warmed by a
first subprocess of each kind), alternating the two sides of a comparison ``--repeat`` times:

(a) the generic engine on the paper's model (this tree, HerdingParams) against herdkit 0.1.0 from the
    git tag v0.1.0 (``git archive v0.1.0`` into a temporary directory, ``PYTHONPATH=DIR/src``);
    target: at most 1.15x;
(b) the generic engine with the law k/d^3 against k/d^2 (k = 1, the same pursuer and grid); the
    basins differ, so the work per trajectory does too: the ratio is given per trajectory and per
    right-hand-side evaluation (target: at most 1.3x). The non-integer p = 2.5 (the power path of
    ``speed_over_distance``) is shown as well.

Ratios use the fastest of the repeats on each side (the other engineers' jobs share the cores; the
median and the CPU time are printed too). Labels of (a) are compared cell for cell. ``--also REF``
compares with the engine at another git revision in the same way (e.g. the last specialised engine
before the engine took Models, which already had error_model="numpy", unlike 0.1.0).

Usage::

    python benchmarks/bench_models.py --grid 512 --repeat 3 [--also REV]
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]

WORKER = r"""
import hashlib, json, sys, time
import numpy as np
import herdkit as hk
from herdkit.engine import label_followers, leader_table

spec = json.loads(sys.argv[1])
P = hk.HerdingParams(k=1.0, omega=2.0, R=2.0, k1=1.0)
if spec["p"] == 2.0 and not spec.get("as_model"):
    model = P
else:
    from herdkit.model import InversePower, Model, Pursuer
    model = Model(InversePower(k=1.0, p=spec["p"]), Pursuer(R=2.0, omega=2.0, k1=1.0))

def run(n):
    t0 = time.perf_counter()
    table = leader_table(model, (1.0, 0.0), 100.0)
    t_table = time.perf_counter() - t0
    x = -2.0 + (np.arange(n) + 0.5) * 4.0 / n
    X, Y = np.meshgrid(x, x)
    pts = np.stack([X.ravel(), Y.ravel()], -1)
    t0, c0 = time.perf_counter(), time.process_time()
    res = label_followers(model, table, pts, targets=[table.equilibrium], t_final=100.0, rtol=1e-8, atol=1e-10,
                          workers=spec["workers"])
    if spec.get("save"):
        np.save(spec["save"], res.labels)
    return {"t_table": t_table, "t_label": time.perf_counter() - t0, "cpu_label": time.process_time() - c0,
            "n_rhs": int(res.n_rhs.sum()), "n_steps": int(res.n_steps.sum()), "counts": res.counts(),
            "labels": hashlib.sha256(res.labels.tobytes()).hexdigest()[:16]}

save = spec.pop("save", None)
run(8)  # warm-up: load (or compile) the engine
spec["save"] = save
print("RESULT " + json.dumps(run(spec["grid"])))
"""


def run_worker(src: Path, spec: dict, workers: int) -> dict:
    env = dict(os.environ, PYTHONPATH=str(src), NUMBA_NUM_THREADS=str(workers))
    proc = subprocess.run([sys.executable, "-c", WORKER, json.dumps(spec)], env=env, capture_output=True, text=True,
                          cwd=tempfile.gettempdir())
    if proc.returncode != 0:
        raise RuntimeError(f"worker failed ({src}):\n{proc.stderr[-3000:]}")
    line = [ln for ln in proc.stdout.splitlines() if ln.startswith("RESULT ")][-1]
    return json.loads(line[7:])


def summary(runs: list[dict], key: str = "t_label") -> tuple[float, float]:
    values = [r[key] for r in runs]
    return min(values), statistics.median(values)


def compare_with(rev: str, new_src: Path, n: int, w: int, repeat: int) -> None:
    """(a): this tree against the engine at git revision ``rev`` on the paper's model."""
    import numpy as np

    with tempfile.TemporaryDirectory(prefix="herdkit-base-") as tmp:
        archive = subprocess.run(["git", "-C", str(ROOT), "archive", rev], capture_output=True, check=True).stdout
        subprocess.run(["tar", "-x", "-C", tmp], input=archive, check=True)
        old_src = Path(tmp) / "src"
        base = {"grid": n, "workers": w, "p": 2.0}
        # warm both Numba caches (a first run in a fresh tree compiles for about a minute)
        for src in (old_src, new_src):
            run_worker(src, dict(base, grid=8), w)
        old, new = [], []
        for i in range(repeat):
            first = i == 0
            old.append(run_worker(old_src, dict(base, save=f"{tmp}/old.npy" if first else None), w))
            new.append(run_worker(new_src, dict(base, save=f"{tmp}/new.npy" if first else None), w))
        differ = int(np.sum(np.load(f"{tmp}/old.npy") != np.load(f"{tmp}/new.npy")))
    o_min, o_med = summary(old)
    n_min, n_med = summary(new)
    print(f"\n(a) the paper's model: generic engine (this tree) vs the engine at {rev}")
    for name, runs in ((rev, old), ("generic", new)):
        t, med = summary(runs)
        print(f"  {name:>8}: label_followers {t:.2f} s (median {med:.2f} s; CPU {summary(runs, 'cpu_label')[0]:.2f} s), "
              f"leader table {summary(runs, 't_table')[0]:.2f} s, {runs[0]['n_rhs'] / n**2:.1f} RHS evaluations per "
              f"trajectory")
    ratio = n_min / o_min
    cpu = summary(new, "cpu_label")[0] / summary(old, "cpu_label")[0]
    print(f"  ratio generic / {rev} = {ratio:.3f} (fastest of {repeat}; medians {n_med / o_med:.3f}; CPU {cpu:.3f})"
          + (f"; target <= 1.15: {'MET' if ratio <= 1.15 else 'NOT MET'}" if rev == "v0.1.0" else ""))
    print(f"  labels: {differ} of {n * n} cells differ; counts {new[0]['counts']} ({rev}: {old[0]['counts']}); "
          f"RHS evaluations {'equal' if old[0]['n_rhs'] == new[0]['n_rhs'] else 'differ'}")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--grid", type=int, default=512)
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--workers", type=int, default=os.cpu_count() or 1)
    ap.add_argument("--skip-b", action="store_true", help="only the comparison with 0.1.0")
    ap.add_argument("--also", action="append", default=[], metavar="REV",
                    help="compare with the engine at this git revision too (repeatable)")
    args = ap.parse_args()
    n, w = args.grid, args.workers
    print(f"W1 follower basin, {n}x{n} = {n * n} trajectories, t_final 100, rtol 1e-8, atol 1e-10, {w} workers")
    print(f"machine: {os.cpu_count()} cores, load average at start {os.getloadavg()[0]:.2f}")
    new_src = ROOT / "src"
    for rev in ["v0.1.0", *args.also]:
        compare_with(rev, new_src, n, w, args.repeat)
    if args.skip_b:
        return
    print("\n(b) the law k/d^p, generic engine, same workload (p = 2 as a Model)")
    runs: dict[float, list[dict]] = {2.0: [], 3.0: [], 2.5: []}
    for _ in range(args.repeat):
        for p in runs:
            runs[p].append(run_worker(new_src, {"grid": n, "workers": w, "p": p, "as_model": True}, w))
    t2 = summary(runs[2.0])[0]
    per2 = t2 / runs[2.0][0]["n_rhs"]
    for p, rs in runs.items():
        t, med = summary(rs)
        per = t / rs[0]["n_rhs"]
        print(f"  p = {p:g}: {t:.2f} s (median {med:.2f} s), {rs[0]['n_rhs'] / n**2:.1f} RHS evaluations and "
              f"{rs[0]['n_steps'] / n**2:.1f} steps per trajectory, {per * 1e9:.1f} ns per RHS evaluation "
              f"(wall x workers / evaluations: {per * w * 1e9:.1f} ns); counts {rs[0]['counts']}")
        if p != 2.0:
            print(f"    p = {p:g} vs p = 2: wall {t / t2:.3f}x, per RHS evaluation {per / per2:.3f}x"
                  + (f"; target <= 1.3: {'MET' if t / t2 <= 1.3 else 'NOT MET'} (wall)" if p == 3.0 else ""))
    sys.stdout.flush()


if __name__ == "__main__":
    main()
