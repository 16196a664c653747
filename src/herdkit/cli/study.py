"""``herdkit study robustness``: Monte Carlo success probability and settling time under noise and delay."""

from __future__ import annotations

import argparse
import math
import sys
from pathlib import Path

from ._common import SPEED_LIMIT_HELP, add_model_arguments, emit_json, integer, positive_int, positive_real, real

GRID_HELP = "a value, a comma list (0,0.05,0.1) or START:STOP:N (N points, linspace)"


def register(sub) -> None:
    from ..robust._study import DEFAULT_DT, DEFAULT_MAX_EVADER_STEPS, DEFAULT_RUNS, DEFAULT_T_FINAL
    from ..stochastic import DEFAULT_SCHEME, SCHEMES
    from ..sweep import EXECUTORS

    p = sub.add_parser("study", help="studies over many noisy runs: robustness of herding to noise and delay",
                       description="Monte Carlo studies of the stochastic, delayed herding model.")
    studies = p.add_subparsers(dest="study", metavar="STUDY", parser_class=type(p))
    studies.required = True
    r = studies.add_parser(
        "robustness",
        help="success probability chi and settling time over a grid of noise, sensor noise, delay, flock size",
        description=(
            "At every point of a grid over evader noise, sensor noise, sensing delay, flock size and the model's "
            "parameters (each takes " + GRID_HELP + "), simulate --runs random flocks of the stochastic, delayed "
            "model and report chi(eps, T) = P(T_h <= T), the share of runs herded (every evader within --epsilon of "
            "the common equilibrium from T_h to the end) by T = --t-final with its confidence interval, and the "
            "Kaplan-Meier median settling time with runs never herded censored at --t-final. The first row is the "
            "baseline: the base model with no disturbance. With --out DIR the table (CSV, Parquet), figures and "
            "report.html are written; with --store DIR every finished chunk is kept and --resume continues."
        ),
    )
    g = r.add_argument_group("disturbance and flocks (each: " + GRID_HELP + ")")
    g.add_argument("--noise", default=None, metavar="GRID", help="evader noise sigma_e >= 0 (default 0)")
    g.add_argument("--sensor-noise", default=None, metavar="GRID",
                   help="standard deviation sigma_r >= 0 of the measured feedback radius (default 0)")
    g.add_argument("--delay", default=None, metavar="GRID", help="sensing delay tau >= 0, below --t-final (default 0)")
    g.add_argument("--flock-size", default=None, metavar="GRID", help="evaders per flock (default 1)")
    g.add_argument("--sensor-period", type=positive_real, default=None, metavar="S",
                   help="time between sensor samples (default: every step)")
    m = r.add_argument_group("model parameters (each: " + GRID_HELP + "; default: the base model's)")
    for name, help_ in (("k", "repulsion strength of the evader law"), ("omega", "pursuer angular velocity"),
                        ("R", "initial pursuer radius"), ("k1", "spiral gain (0: circle law)"),
                        ("p", "exponent p of inverse-power and saturated"), ("length", "decay length of exponential"),
                        ("v-max", "top speed of saturated"), ("speed-limit", SPEED_LIMIT_HELP)):
        m.add_argument(f"--{name}", default=None, metavar="GRID", help=help_)
    add_model_arguments(r, law_parameters=False, title="base model (defaults: the paper's; the grids above set the rest)")
    q = r.add_argument_group("runs")
    q.add_argument("--runs", type=integer, default=DEFAULT_RUNS, metavar="N",
                   help=f"runs per grid point (default {DEFAULT_RUNS})")
    q.add_argument("--seed", type=integer, default=0, metavar="S", help="seed of the starts and the noise (default 0)")
    q.add_argument("--epsilon", type=real, default=None, metavar="E",
                   help="radius of the herded ball about the common equilibrium (default 0.05 R)")
    q.add_argument("--t-final", type=real, default=DEFAULT_T_FINAL, metavar="T",
                   help=f"length of each run (default {DEFAULT_T_FINAL:g})")
    q.add_argument("--dt", type=real, default=DEFAULT_DT, metavar="DT", help=f"time step (default {DEFAULT_DT:g})")
    q.add_argument("--scheme", choices=SCHEMES, default=DEFAULT_SCHEME,
                   help=f"integration scheme (default {DEFAULT_SCHEME}; weak2, the weak order-2 scheme, gives the "
                        f"same odds and times at about half the cost; Euler-Maruyama in the turning frame inflates "
                        f"the radius of an evader turning with the frame by sqrt(1 + omega^2 dt^2) a step)")
    q.add_argument("--radius", type=real, default=None, metavar="A",
                   help="runs start uniform in the disc of this radius (default R/2)")
    q.add_argument("--no-shock", action="store_true", help="skip the baseline's minimal fatal shock")
    s = r.add_argument_group("scale out")
    s.add_argument("--executor", choices=tuple(EXECUTORS), default="serial", help="where chunks run (default serial)")
    s.add_argument("--workers", type=positive_int, default=None, metavar="N",
                   help="processes of --executor processes/dask, engine threads of serial (results do not change)")
    s.add_argument("--chunk-size", type=positive_int, default=None, metavar="M", help="runs per chunk (default min(runs, 50))")
    s.add_argument("--max-evader-steps", type=positive_real, default=DEFAULT_MAX_EVADER_STEPS, metavar="W",
                   help=f"work bound: runs x evaders x steps over all points (default {DEFAULT_MAX_EVADER_STEPS:.0e})")
    s.add_argument("--store", type=Path, default=None, metavar="DIR",
                   help="chunked result store (manifest.json + one .npz per finished chunk)")
    s.add_argument("--resume", action="store_true", help="continue --store: compute only the chunks it lacks")
    o = r.add_argument_group("output")
    o.add_argument("--out", type=Path, default=None, metavar="DIR",
                   help="write robustness.csv (and .parquet), the figures, study.json and report.html here")
    o.add_argument("--json", action="store_true",
                   help="print one JSON object: each point's chi, its interval, the median settling time and the runs")
    o.add_argument("--no-progress", action="store_true", help="no progress bar on stderr")
    from . import option_names

    r.set_defaults(run=run, option_aliases={**option_names(r), "settle_tol": "--epsilon"})


def run(args: argparse.Namespace) -> int:
    from ..robust import robustness_study
    from ..robust._report import check_report_folder
    from ..robust._study import study_job
    from ..sweep import ChunkStore, SweepError
    from .sweep import _base_model

    if args.resume and args.store is None:
        raise ValueError("`--resume` needs `--store DIR` (the store to continue).")
    base = _base_model(args)
    grids = {name: getattr(args, name) for name in ("noise", "sensor_noise", "delay", "flock_size", "k", "omega", "R",
                                                    "k1", "p", "length", "v_max", "speed_limit")}
    options = dict(runs=args.runs, seed=args.seed, epsilon=args.epsilon, t_final=args.t_final, dt=args.dt,
                   scheme=args.scheme, sensor_period=args.sensor_period, radius=args.radius, chunk_size=args.chunk_size,
                   max_evader_steps=args.max_evader_steps)
    job, _ = study_job(base, **grids, **options)  # every check before any work, store or cluster
    if args.out is not None:
        check_report_folder(args.out, argument="--out")
    if args.store is not None:
        ChunkStore.open(args.store, kind=job.kind, spec=job.spec, layout=job.layout, n_chunks=len(job.items),
                        resume=args.resume, argument="--store")
    try:
        res = robustness_study(base, **grids, **options, shock=not args.no_shock, executor=args.executor,
                               workers=args.workers, store=args.store, resume=True, progress=not args.no_progress)
    except SweepError as exc:
        print(f"herdkit study: error: {exc}", file=sys.stderr)
        return 1
    except KeyboardInterrupt:
        if args.store is not None:
            print(f"herdkit study: interrupted; the finished chunks are saved in {str(args.store)!r}, rerun the same "
                  f"command with --resume to compute only the rest.", file=sys.stderr)
            return 130
        raise
    written = res.write_report(args.out) if args.out is not None else []
    rows = res.point_rows()
    fs = res.info.get("fatal_shock")
    if args.json:
        emit_json({"swept": res.swept, "points": rows, "run": res.info["run"], "fatal_shock": fs,
                   "files": [str(p) for p in written]})
        return 0
    w = sys.stdout.write
    w(f"herdkit study robustness: {len(rows) - 1} grid points over {', '.join(res.swept) or 'a single point'}, "
      f"{args.runs} runs each, on {res.info['run']['executor']}\n")

    def num(x):
        return "-" if x is None or (isinstance(x, float) and not math.isfinite(x)) else f"{x:.4g}"

    for row in rows:
        where = "baseline" if row["baseline"] else ", ".join(f"{a}={num(row[a])}" for a in res.swept) or "point"
        lo, hi = row["chi_interval"]
        mlo, mhi = row["median_interval"]
        w(f"  {where}: chi = {row['chi']:.3f} [{lo:.3f}, {hi:.3f}], median settling time {num(row['median_settling_time'])} "
          f"[{num(mlo)}, {num(mhi)}], {row['herded']}/{row['runs']} herded\n")
    if fs is not None and "error" not in fs:
        w(f"  baseline fatal shock: {num(fs['minimum'])} (direction {fs['direction']:.4g} rad)\n")
    for p in written:
        w(f"  wrote {p}\n")
    return 0
