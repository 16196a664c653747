"""``herdkit design``: the omega (and, for the circle law with --rate, the R) for a target radius."""

from __future__ import annotations

import argparse
import sys

import numpy as np

from ..design import design_circle_rate, design_omega, simulated_pursuer_speed
from ..params import kappa_of
from ._common import emit_json, point, positive_real, real


def register(sub) -> None:
    p = sub.add_parser(
        "design",
        help="choose omega to herd the evaders onto a circle of a given radius",
        description=(
            "Inverse design from r^3 - R*^2 r + k/omega = 0: the omega that puts the stable equilibrium "
            "of the farthest evader at --radius, with R* = R e^(k1 (radius - kappa)). For the circle law, "
            "--rate also chooses R for a convergence rate. --evader simulates the designed law to report "
            "the pursuer's largest speed along the run."
        ),
    )
    g = p.add_argument_group("pursuit law")
    g.add_argument("--k", type=positive_real, required=True, help="repulsion strength k > 0")
    g.add_argument("--R", type=positive_real, default=None, help="initial pursuer radius R > 0 (required unless --rate)")
    g.add_argument("--k1", type=real, default=0.0, help="spiral feedback gain k1 >= 0; 0 is the circle law (default 0)")
    g.add_argument("--kappa", type=positive_real, default=None, help="kappa = r0(0); required when k1 > 0 (default with --evader: the flock's)")
    p.add_argument("--radius", type=positive_real, required=True, help="requested equilibrium radius epsilon > 0")
    p.add_argument("--rate", type=positive_real, default=None, help="circle law: requested convergence rate; R is then chosen")
    p.add_argument("--evader", type=point, action="append", metavar="X,Y", help="simulate this evader (repeat for more)")
    p.add_argument("--t-final", type=positive_real, default=100.0, help="final time of the simulation (default 100)")
    p.add_argument("--json", action="store_true", help="print one JSON object on stdout")
    p.set_defaults(run=run)


def run(args: argparse.Namespace) -> int:
    try:
        return _run(args)
    except ValueError as exc:
        # The library names its arguments (`radius`); on the command line they are options.
        text = str(exc)
        for name in ("radius", "rate", "kappa", "k1", "k", "R"):
            text = text.replace(f"`{name}`", f"`--{name}`")
        raise ValueError(text) from None


def _run(args: argparse.Namespace) -> int:
    if args.k1 < 0.0:
        raise ValueError(f"`--k1` must be zero (circle law) or positive (spiral law), got {args.k1:g}.")
    if args.k1 > 0.0 and args.kappa is None:
        if not args.evader:
            raise ValueError(
                "`--kappa` is required for the spiral law (k1 > 0): give the initial radius of the "
                "farthest evader, e.g. --kappa 1 (or give the flock with --evader)."
            )
        args.kappa = kappa_of(np.array(args.evader, dtype=float))
    out: dict = {}
    if args.rate is not None:
        if args.k1 > 0.0:
            raise ValueError("`--rate` applies to the circle law only (k1 = 0); drop --rate or set --k1 0.")
        if args.R is not None:
            raise ValueError("`--rate` chooses R itself; drop --R or drop --rate.")
        rd = design_circle_rate(k=args.k, radius=args.radius, rate=args.rate)
        design = rd.design
        out = rd.to_dict()
    else:
        if args.R is None:
            raise ValueError("`--R` is required unless --rate is given (then R is designed).")
        design = design_omega(k=args.k, R=args.R, radius=args.radius, k1=args.k1, kappa=args.kappa)
        out = design.to_dict()
    speed = None
    if args.evader:
        speed = simulated_pursuer_speed(design, np.array(args.evader, dtype=float), t_final=args.t_final)
        out["simulation"] = speed.to_dict()
    if args.json:
        emit_json(out)
    else:
        _print_human(design, out, speed)
    return 0


def _print_human(design, out: dict, speed) -> None:
    w = sys.stdout.write
    p = design.params
    law = "circle law (k1 = 0)" if p.is_circle_law else f"spiral law (k1 = {p.k1:g}, kappa = {design.kappa:g})"
    w(f"herdkit design: {law}, k = {p.k:g}, R = {p.R:g}, radius = {design.radius:g}\n")
    w(f"  omega = {design.omega:.10g}\n")
    w(f"  equilibrium r* = {design.equilibrium.r:.6g}, psi* = {design.equilibrium.psi:.6g}, "
      f"pursuer radius R* = {design.equilibrium.pursuer_radius:.6g}\n")
    w(f"  {design.stability.kind} {design.stability.detail}, convergence rate {design.stability.rate:.6g}\n")
    w(f"  pursuer speed on its limit circle R* omega = {design.pursuer_speed:.6g}\n")
    if "alternatives" in out:
        alts = "; ".join(f"R = {a['R']:.6g}, omega = {a['omega']:.6g}" for a in out["alternatives"])
        w(f"  solutions for the rate: {alts} (chosen: the larger R)\n")
        w(f"  largest rate reachable at this radius: {out['max_rate']:.6g} (R = {out['max_rate_R']:.6g})\n")
    if design.note:
        w(f"  note: {design.note}\n")
    if speed is not None:
        w(f"  simulated to t = {speed.t_final:g} ({speed.status}): largest pursuer speed {speed.max_speed:.6g}, "
          f"final radii {', '.join(f'{r:.6g}' for r in speed.final_radii)}\n")
