"""``herdkit basin``: a brute-force basin map on an N×N grid (paper Figs 2–3)."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

from .._io import check_writable, current_command
from ..params import DEFAULT_KAPPA
from ._common import add_law_arguments, emit_json, integer, law_from_args, positive_real, real

PLOT_SUFFIXES = (".png", ".svg", ".pdf")


def register(sub) -> None:
    p = sub.add_parser(
        "basin",
        help="brute-force basin map (follower S^i, farthest S, circle law)",
        description=(
            "Label every cell centre of an N x N grid of initial positions (u, v) = (x, y) at t = 0 by the "
            "equilibrium its trajectory settles at, or escaped / collided / undecided, with the compiled engine. "
            "The law's defaults are the paper's worked example (the spiral law); --case circle needs the circle "
            "law, --k1 0."
        ),
    )
    add_law_arguments(p)
    p.add_argument("--case", choices=("follower", "farthest", "circle"), default="follower",
                   help="follower: S^i of an evader given the leader's start (needs --kappa); farthest: S of evader 0 "
                        "with kappa = each point's radius; circle: one evader, circle law (default follower)")
    p.add_argument("--kappa", type=positive_real, default=None,
                   help=f"follower case: the leader's initial radius kappa > 0 (default {DEFAULT_KAPPA:g})")
    p.add_argument("--psi0", type=real, default=None, help="follower case: the leader's initial angle (default 0)")
    p.add_argument("--grid", type=integer, default=201, metavar="N", help="N x N cells (default 201)")
    p.add_argument("--extent", type=real, nargs=4, default=None, metavar=("XMIN", "XMAX", "YMIN", "YMAX"),
                   help="region of initial positions (default -R R -R R)")
    p.add_argument("--t-final", type=positive_real, default=100.0, help="longest integration (default 100)")
    p.add_argument("--rtol", type=positive_real, default=1e-8, help="relative tolerance (default 1e-8)")
    p.add_argument("--atol", type=positive_real, default=1e-10, help="absolute tolerance (default 1e-10)")
    p.add_argument("--settle-tol", type=positive_real, default=None, help="settle distance (default 1e-3 R)")
    p.add_argument("--collision-distance", type=positive_real, default=None,
                   help="closer than this to the pursuer counts as collided (default 1e-3 R)")
    p.add_argument("--workers", type=integer, default=None, metavar="N", help="threads (default: all cores)")
    p.add_argument("--out", type=Path, metavar="F.npz|F.zarr",
                   help="save grid coordinates, labels, times: .npz + .json sidecar, or a Zarr store by the suffix "
                        ".zarr (chunked, checksummed; recommended from 2048 x 2048 cells on)")
    p.add_argument("--plot", type=Path, metavar="F.png", help="draw the map")
    p.add_argument("--json", action="store_true", help="print one JSON object (fraction, area, counts, seconds)")
    p.add_argument("--no-progress", action="store_true", help="no progress bar on stderr")
    p.add_argument("--adaptive", action="store_true",
                   help="boundary-adaptive refinement (herdkit.adaptive_basin): the same map, integrating mostly near "
                        "the boundary; --grid must be a power-of-two multiple (>= 2) of --coarse. Never the default "
                        "(brute force is the reference); a grid too large for brute force says to add it. With "
                        "--store F.zarr the map is written tile by tile and --resume continues it (without "
                        "--adaptive, --store F.zarr does the same for the brute-force map, 1024-cell tiles unless "
                        "--tile)")
    p.add_argument("--coarse", type=integer, default=None, metavar="N",
                   help="--adaptive: the coarse grid refinement starts from (default: --grid halved while even, "
                        ">= 128 and the stride grid / coarse <= 64)")
    p.add_argument("--metrics", action="store_true",
                   help="measure the map (herdkit.basin_metrics): fractions with standard errors, basin entropy S_b "
                        "and boundary basin entropy S_bb, the uncertainty exponent alpha and the box-counting "
                        "dimension of the boundary with 95%% intervals; needs --grid >= 64")
    p.add_argument("--entropy-box", type=integer, default=None, metavar="N",
                   help="--metrics: the basin-entropy boxes are N x N cells (default 5)")
    from .sweep import add_basin_scale_arguments  # --processes/--dask/--scheduler/--store/--resume/--tile

    add_basin_scale_arguments(p)
    # --tile given or not (None): its sweep default (128) must not stand for "not given" (an explicit 128 was ignored)
    p.set_defaults(run=run, tile=None)


def run(args: argparse.Namespace) -> int:
    from ..roa.basin import basin, check_basin_arguments
    from .sweep import run_basin_from_args, wants_scale_out

    params = law_from_args(args)
    if args.case == "circle" and not params.is_circle_law:
        raise ValueError(f"`--case circle` is the circle law: add --k1 0 (the default k1 = {args.k1:g} is the spiral law).")
    if args.case != "follower" and (args.kappa is not None or args.psi0 is not None):
        raise ValueError(f"`--kappa`/`--psi0` only apply to --case follower, not {args.case}.")
    kappa = (DEFAULT_KAPPA if args.kappa is None else args.kappa) if args.case == "follower" else None
    psi0 = 0.0 if args.psi0 is None else args.psi0
    # every check before any work (and before a progress bar)
    from ..roa.basin import MAX_GRID_BYTES, grid_memory_bytes

    if not args.adaptive and grid_memory_bytes(args.grid) > MAX_GRID_BYTES:
        raise ValueError(f"`--grid` = {args.grid}: a brute-force map this large would need about "
                         f"{grid_memory_bytes(args.grid) / 1024**3:.0f} GiB; add --adaptive (tiles, 16 bytes per cell) "
                         f"or use a smaller grid.")
    # an adaptive grid's size is checked by check_tiles below (2: a stand-in for the other checks)
    check_basin_arguments(params, args.case, kappa=kappa, psi0=psi0, grid=2 if args.adaptive else args.grid,
                          extent=args.extent,
                          t_final=args.t_final, rtol=args.rtol, atol=args.atol, settle_tol=args.settle_tol,
                          collision_distance=args.collision_distance, workers=args.workers)
    if args.entropy_box is not None and not args.metrics:
        raise ValueError("`--entropy-box` only applies with --metrics.")
    if args.metrics:  # a grid too small for the metrics is refused before any work
        from ..roa.metrics import DEFAULT_BOX, check_metrics_grid

        args.entropy_box = DEFAULT_BOX if args.entropy_box is None else args.entropy_box
        args.option_aliases = {**(getattr(args, "option_aliases", None) or {}), "box": "--entropy-box"}
        check_metrics_grid((args.grid, args.grid), box=args.entropy_box)
    if args.coarse is not None and not args.adaptive:
        raise ValueError("`--coarse` only applies with --adaptive.")
    if args.tile is not None and not args.adaptive and not wants_scale_out(args):
        raise ValueError("`--tile` only applies with --store or --processes/--dask/--scheduler (the map is computed "
                         "whole without them).")
    if args.adaptive:
        if args.dask or args.scheduler or args.processes or args.tile is not None:
            raise ValueError("`--adaptive` runs in this process in its own tiles (4096 cells a side beyond 4096 x 4096); "
                             "drop --processes/--dask/--scheduler/--tile.")
        if args.resume and args.store is None:
            raise ValueError("`--resume` needs `--store F.zarr` (the adaptive map's store to continue).")
        from ..roa.adaptive import check_adaptive_grid, check_tiles
        from ..roa.zarrstore import check_store_path

        try:
            check_tiles(*check_adaptive_grid(args.grid, args.coarse))
        except ValueError as exc:  # --tile is refused with --adaptive: the advice is the grid only
            raise ValueError(str(exc).replace(" or `tile`.", " (--adaptive picks its own tiles).")) from None
        if args.store is not None:
            check_store_path(args.store, argument="--store", resume=args.resume)
    if args.out is not None and args.out.suffix.lower() == ".zarr":
        from ..roa.zarrstore import check_store_path

        check_store_path(args.out, argument="--out", replace=True)
    elif args.out is not None:
        check_writable(args.out, argument="--out", suffixes=(".npz", ".zarr"))
        from ..roa.zarrstore import ZARR_RECOMMENDED_CELLS

        if args.grid * args.grid >= ZARR_RECOMMENDED_CELLS:
            sys.stderr.write(f"herdkit basin: note: a {args.grid} x {args.grid} map is large for .npz; "
                             f"--out {args.out.with_suffix('.zarr')} writes a chunked Zarr store\n")
    if args.plot is not None:
        check_writable(args.plot, argument="--plot", suffixes=PLOT_SUFFIXES)
    n = args.grid
    args.kappa, args.psi0 = kappa, psi0

    zarr_store = not args.adaptive and args.store is not None and args.store.suffix.lower() == ".zarr"
    if zarr_store:  # brute-force tiles into a resumable Zarr store (herdkit.roa.zarrstore.basin_zarr)
        from ..roa.zarrstore import DEFAULT_CHUNK, basin_zarr, check_store_path

        if args.dask or args.scheduler or args.processes:
            raise ValueError("`--store` F.zarr runs its tiles in this process; drop --processes/--dask/--scheduler "
                             "(or give a folder store without .zarr).")
        check_store_path(args.store, argument="--store", resume=args.resume)
        res = basin_zarr(params, args.case, store=args.store, resume=args.resume,
                         tile=DEFAULT_CHUNK if args.tile is None else args.tile, kappa=kappa, psi0=psi0, grid=n,
                         extent=args.extent, t_final=args.t_final, rtol=args.rtol, atol=args.atol,
                         settle_tol=args.settle_tol, collision_distance=args.collision_distance, workers=args.workers,
                         progress=not args.no_progress)
        return _finish(res, args, n)
    if wants_scale_out(args) and not args.adaptive:  # tiles on an executor and/or a resumable store (herdkit.sweep)
        from ..sweep import DEFAULT_TILE as SWEEP_TILE

        args.tile = SWEEP_TILE if args.tile is None else args.tile
        res = run_basin_from_args(args, params, grid=n, extent=args.extent)
        return _finish(res, args, n)
    if args.adaptive:
        from ..roa.adaptive import adaptive_basin

        res = adaptive_basin(params, args.case, kappa=kappa, psi0=psi0, grid=n, coarse=args.coarse,
                             extent=args.extent, t_final=args.t_final, rtol=args.rtol, atol=args.atol,
                             settle_tol=args.settle_tol, collision_distance=args.collision_distance,
                             workers=args.workers, store=args.store, resume=args.resume,
                             progress=not args.no_progress)
        return _finish(res, args, n)
    res = basin(
        params,
        args.case,
        kappa=kappa,
        psi0=psi0,
        grid=n,
        extent=args.extent,
        t_final=args.t_final,
        rtol=args.rtol,
        atol=args.atol,
        settle_tol=args.settle_tol,
        collision_distance=args.collision_distance,
        workers=args.workers,
        progress=not args.no_progress,
    )
    return _finish(res, args, n)


def _finish(res, args: argparse.Namespace, n: int) -> int:
    if args.out is not None:
        from ..roa.zarrstore import save_basin

        save_basin(res, args.out, command=current_command())
    if args.plot is not None:
        from ..plotting import save_figure

        save_figure(res.plot(), args.plot)
    metrics = None
    if getattr(args, "metrics", False):
        from ..roa.metrics import basin_metrics

        metrics = basin_metrics(res, box=args.entropy_box)
    if args.json:
        s = res.summary()
        emit_json({k: s[k] for k in ("case", "params", "model", "kappa", "psi0", "grid", "extent", "t_final", "basin_label",
                                     "fraction", "area", "counts", "seconds", "equilibria",
                                     "mean_rhs_per_trajectory")}
                   | ({k: s[k] for k in ("integrated_fraction", "verified_samples", "verification_disagreements",
                                         "unresolved", "basin_note")} if args.adaptive else {})
                   | ({k: v for k, v in metrics.to_dict().items() if k not in ("fraction", "basin_label")}
                      if metrics is not None else {}))
    else:
        w = sys.stdout.write
        p = res.params
        from ..model import law_text

        w(f"herdkit basin: {res.case} case, {law_text(p)}"
          + (f", kappa = {res.kappa:g}, psi0 = {res.psi0:g}" if res.case == "follower" else "") + "\n")
        w(f"  {n} x {n} cell centres over {list(res.extent)}, t_final = {res.t_final:g}\n")
        w(f"  basin fraction = {res.fraction:.6g}, area = {res.area:.6g} (label {res.basin_label})\n")
        w(f"  counts: {res.counts()}\n")
        for line in metrics.text(adaptive=False) if metrics is not None else ():
            w(f"  metrics: {line}\n")
        if args.adaptive:
            i = res.info
            w(f"  adaptive: {i['integrated_fraction']:.3%} of cells integrated (coarse {i['coarse']}), "
              f"{i['verified_samples']} verified, {i['verification_disagreements']} disagreements, "
              f"{i['unresolved']} unresolved\n")
            if res.basin_note:
                w(f"  note: {res.basin_note}\n")
        done = int(res.integrated.sum()) if args.adaptive else res.n_rhs.size  # inferred cells ran no trajectory
        rhs = int(res.n_rhs.sum(dtype=np.int64))  # exact (integers), without a Python list of N² numbers
        w(f"  {res.seconds:.3g} s, {rhs / max(done, 1):.1f} RHS evaluations per "
          f"{'integrated ' if args.adaptive else ''}trajectory\n")
        if args.out is not None and args.out.suffix.lower() == ".zarr":
            w(f"  saved {args.out} (Zarr store)\n")
        elif args.out is not None:
            w(f"  saved {args.out} (+ {args.out.with_suffix('.json').name})\n")
        if args.plot is not None:
            w(f"  plotted {args.plot}\n")
    return 0
