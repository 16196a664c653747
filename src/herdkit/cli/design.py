"""``herdkit design``: the omega (and, for the circle law with --rate, the R) for a target radius."""

from __future__ import annotations

import argparse
import sys

import numpy as np

from ..design import design_circle_rate, design_omega, simulated_pursuer_speed
from ..params import kappa_of
from ..simulate import DEFAULT_MAX_STEPS
from ._common import add_kappa_argument, add_law_arguments, emit_json, given, kappa_from_args, law_from_args, point, positive_int, positive_real


def register(sub) -> None:
    p = sub.add_parser(
        "design",
        help="choose omega to herd the evaders onto a circle of a given radius",
        description=(
            "Inverse design from r^3 - R*^2 r + k/omega = 0: the omega that puts the stable equilibrium "
            "of the farthest evader at --radius, with R* = R e^(k1 (radius - kappa)). For the circle law "
            "(--k1 0), --rate also chooses R for a convergence rate. --evader simulates the designed law to report "
            "the pursuer's largest speed along the run. The law's defaults are the paper's worked example; "
            "omega is what it designs."
        ),
    )
    add_law_arguments(p, omega=False)
    p.add_argument("--omega", default=None, help=argparse.SUPPRESS)  # refused in run(): omega is the result
    add_kappa_argument(p, "spiral law: kappa = r0(0), the farthest evader's initial radius; with --evader, the flock's")
    p.add_argument("--radius", type=positive_real, required=True, help="requested equilibrium radius epsilon > 0")
    p.add_argument("--rate", type=positive_real, default=None,
                   help="circle law (--k1 0) only: requested convergence rate; R is then chosen")
    p.add_argument("--evader", type=point, action="append", metavar="X,Y", help="simulate this evader (repeat for more)")
    p.add_argument("--t-final", type=positive_real, default=100.0, help="final time of the simulation (default 100)")
    p.add_argument("--max-steps", type=positive_int, default=DEFAULT_MAX_STEPS,
                   help=f"step budget of the simulation (default {DEFAULT_MAX_STEPS})")
    p.add_argument("--no-progress", action="store_true", help="no progress bar on stderr")
    p.add_argument("--json", action="store_true", help="print one JSON object on stdout")
    p.set_defaults(run=run)


def run(args: argparse.Namespace) -> int:
    if args.omega is not None:
        raise ValueError("`--omega` is what herdkit design computes; drop it.")
    del args.omega
    params = law_from_args(args)
    if args.evader and args.kappa is not None:
        raise ValueError("`--kappa` is the flock's own with --evader; give one of them.")
    kappa = kappa_of(np.array(args.evader, dtype=float)) if args.evader else kappa_from_args(args)
    out: dict = {}
    if args.rate is not None:
        if not getattr(params, "is_paper", True):
            raise ValueError("`--rate` is the paper's closed form (the circle law with speed k/d^2, no speed limit "
                             "or repulsion); drop `--rate` to design omega for this model.")
        if not params.is_circle_law:
            raise ValueError(f"`--rate` applies to the circle law only: add --k1 0 (the default k1 = {args.k1:g} is the spiral law).")
        if given(args, "--R"):
            raise ValueError("`--rate` chooses R itself; drop --R or drop --rate.")
        rd = design_circle_rate(params, args.radius, args.rate)
        design = rd.design
        out = rd.to_dict()
    else:
        design = design_omega(params, args.radius, kappa=kappa)
        out = design.to_dict()
    speed = None
    if args.evader:
        speed = simulated_pursuer_speed(design, np.array(args.evader, dtype=float), t_final=args.t_final,
                                        max_steps=args.max_steps, progress=not args.no_progress)
        out["simulation"] = speed.to_dict()
    if args.json:
        emit_json(out)
    else:
        _print_human(design, out, speed)
    return 1 if speed is not None and speed.status in ("failed", "max_steps") else 0


def _print_human(design, out: dict, speed) -> None:
    w = sys.stdout.write
    p = design.params
    if getattr(p, "is_paper", True):
        law = "circle law (k1 = 0)" if p.is_circle_law else f"spiral law (k1 = {p.k1:g}, kappa = {design.kappa:g})"
        w(f"herdkit design: {law}, k = {p.k:g}, R = {p.R:g}, radius = {design.radius:g}\n")
    else:
        w(f"herdkit design: {p.describe()}; kappa = {design.kappa:g}, radius = {design.radius:g}\n")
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
