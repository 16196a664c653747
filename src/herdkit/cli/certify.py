"""``herdkit certify``: a proved region of attraction (a certified Lyapunov ellipse), and the check of a certificate file."""

from __future__ import annotations

import argparse
import math
import sys
from pathlib import Path

from .._io import check_writable
from ..params import DEFAULT_KAPPA
from ._common import _MODEL_OPTIONS, add_law_arguments, emit_json, given, law_from_args, positive_int, positive_real


def register(sub) -> None:
    p = sub.add_parser(
        "certify",
        help="a region of attraction proved in rigorous arithmetic, written as a certificate file",
        description=(
            "Prove, in ball arithmetic (python-flint's arb), that an ellipse about the stable equilibrium lies in "
            "its region of attraction: the equilibrium is enclosed by the Krawczyk test, and V-dot < 0 for "
            "V = (x - x*)^T A (x - x*) is proved on the ellipse by branch and bound over boxes (with "
            "A J + J^T A negative definite on a small box about x*). The shape is that of the optimised Lyapunov "
            "ellipse (herdkit roa --method lyapunov) and the largest level that the boxes prove is kept. "
            "--out writes the certificate (JSON, every number a float.hex string); --check re-verifies a "
            "certificate from the file alone (exit 1 when it is rejected, with the reason). The lone evader's "
            "field: the circle law, or the spiral law fed back from the evader itself at --kappa. The law's "
            "defaults are the paper's worked example. --method polygon proves instead a polygon by Poincare-Bendixson: "
            "the field points strictly into it on every edge, its only equilibrium is the stable one and "
            "div(B f) < 0 on it (Bendixson-Dulac). For the circle law the polygon follows the saddle's stable "
            "manifold (B = 1); for the spiral leader it is a trapping polygon around the circle r = kappa, with "
            "B = exp(phi), phi a fitted polynomial, and contains_kappa_circle says whether every start on that "
            "circle is proved to converge."
        ),
    )
    add_law_arguments(p)
    p.add_argument("--method", choices=("ellipse", "polygon"), default="ellipse",
                   help="the certified set: a Lyapunov ellipse (default), or a polygon proved by "
                        "Poincare-Bendixson (the circle law's hugs the exact basin; the spiral leader's surrounds "
                        "the circle r = kappa)")
    p.add_argument("--case", choices=("leader", "follower"), default="leader",
                   help="leader: the lone evader's own field (default); follower (spiral law): a follower once the "
                        "leader has settled at its equilibrium, i.e. the circle law with the pursuer's radius R* there")
    p.add_argument("--kappa", type=positive_real, default=None,
                   help=f"spiral law: kappa = r0(0), the evader's initial radius (default {DEFAULT_KAPPA:g}); the circle "
                        "law has none")
    p.add_argument("--max-boxes", type=positive_int, default=None, metavar="N",
                   help="most boxes the proof examines (default 40000 for an ellipse, 200000 for a polygon, edge "
                        "pieces included); the rest is reported undecided")
    p.add_argument("--max-depth", type=positive_int, default=None, metavar="N",
                   help="most bisections from the root square to a box, alternately in u and v (default 44 for an "
                        "ellipse, 40 for a polygon)")
    p.add_argument("--out", type=Path, default=None, metavar="CERT.json", help="write the certificate to this file")
    p.add_argument("--check", type=Path, default=None, metavar="CERT.json",
                   help="re-verify this certificate file from its content alone (the model is the file's)")
    p.add_argument("--json", action="store_true", help="print one JSON object on stdout")
    p.set_defaults(run=run)


def _finite(x):
    """JSON-safe: a non-finite float is null."""
    if isinstance(x, float) and not math.isfinite(x):
        return None
    if isinstance(x, dict):
        return {k: _finite(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [_finite(v) for v in x]
    return x


def run(args: argparse.Namespace) -> int:
    if args.check is not None:
        return _check(args)
    from ..certify.ellipse import MAX_BOXES, MAX_DEPTH, largest_certified_ellipse

    params = law_from_args(args)
    spiral = params.k1 > 0.0
    if not spiral and args.kappa is not None:
        raise ValueError("`--kappa` only applies to the spiral law (k1 > 0); the circle law has no kappa.")
    kappa = (DEFAULT_KAPPA if args.kappa is None else args.kappa) if spiral else None
    if args.case == "follower" and not spiral:
        raise ValueError("`--case follower` needs the spiral law (`--k1` > 0): under the circle law every evader is a "
                         "lone evader already.")
    if args.out is not None:
        check_writable(args.out, argument="--out", suffixes=(".json",))
    follower = None
    if args.case == "follower":
        from ..certify.follower import follower_model

        model, lead = follower_model(params, kappa)
        follower = {"kappa": kappa, "leader_equilibrium": {"u": lead.u, "v": lead.v, "r": lead.r},
                    "pursuer_radius_star": model.R}
        params, kappa, spiral = model, None, False
    if args.method == "polygon":
        from ..certify.polygon import MAX_BOXES as P_BOXES
        from ..certify.polygon import MAX_DEPTH as P_DEPTH
        from ..certify.polygon import certify_polygon

        cert = certify_polygon(params, kappa=kappa, max_boxes=args.max_boxes or P_BOXES,
                               max_depth=args.max_depth or P_DEPTH)
    else:
        cert = largest_certified_ellipse(params, kappa, max_boxes=args.max_boxes or MAX_BOXES,
                                         max_depth=args.max_depth or MAX_DEPTH)
    out = _finite(cert.summary())
    out["case"] = args.case if follower is not None or spiral else "circle"
    if follower is not None:
        out["follower"] = follower
    if args.out is not None and cert.certified:
        cert.write(args.out)
        out["certificate"] = str(args.out)
    if args.json:
        emit_json(out)
    else:
        _print_human(out, params, kappa, args)
    if not cert.certified:
        sys.stderr.write(f"herdkit certify: not certified: {cert.message}"
                         f"{'; no certificate written' if args.out is not None else ''}.\n")
        return 1
    return 0


def _check(args: argparse.Namespace) -> int:
    from ..certify.certificate import check_certificate, read_certificate

    clash = [o for o in (*_MODEL_OPTIONS, "--model", "--kappa", "--case", "--out", "--max-boxes", "--max-depth")
             if given(args, o)]
    if clash:
        raise ValueError(f"`--check` re-verifies the file alone (its model, set and boxes); drop `{clash[0]}`.")
    data = read_certificate(args.check, argument="--check")
    result = check_certificate(data)
    if args.json:
        emit_json(_finite({"certified": result.valid, **result.to_dict()}))
    elif result.valid:
        s = result.summary
        what = "polygon" if s.get("method") == "polygon" else "ellipse"
        sys.stdout.write(f"herdkit certify --check {args.check}: valid: the {what} of area {s['area']:.6g} lies in the "
                         f"basin of the enclosed equilibrium ({s['boxes']} boxes re-verified; PI-ROA radius "
                         f"{s['pi_roa_radius']:.6g})\n")
    if not result.valid:
        sys.stderr.write(f"herdkit certify: rejected: {result.reason}.\n")
        return 1
    return 0


def _print_human(out: dict, params, kappa, args) -> None:
    from ..model import law_text

    w = sys.stdout.write
    if out.get("follower"):
        fo = out["follower"]
        w(f"herdkit certify --case follower: a follower once the leader (kappa = {fo['kappa']:g}) has settled at "
          f"r* = {fo['leader_equilibrium']['r']:.9g}: the circle law with R* = {fo['pursuer_radius_star']:.17g}\n")
    if out["method"] == "polygon":
        v = out["verdicts"]
        k = "" if kappa is None else f", kappa = {kappa:g}"
        w(f"herdkit certify --method polygon: {law_text(params)}{k}\n")
        w(f"  certified: {'yes' if out['certified'] else 'no'} ({out['vertices']} vertices, {out['edge_pieces']} edge "
          f"pieces with n_out . f < 0; {out['boxes']} boxes: {v['regular']} with f != 0 and "
          f"{'div f' if out['dulac'].startswith('B = 1') else 'div(B f)'} < 0, "
          f"{v['equilibrium']} in the Krawczyk box, {v['outside']} outside; {out['undecided']} undecided; "
          f"{out['seconds']:.2f} s)\n")
        eq = out["equilibrium"]
        w(f"  equilibrium: (u, v) = ({eq['u']:.9g}, {eq['v']:.9g}), {eq['kind']} (Krawczyk)\n")
        w(f"  polygon area: {out['polygon_area']:.6g}; Dulac function {out['dulac']}\n")
        if out["certified"]:
            w(f"  PI-ROA radius: {out['pi_roa_radius']:.6g}\n")
        if out.get("contains_kappa_circle") is not None:
            w(f"  every start on the circle r = kappa converges: "
              f"{'proved' if out['contains_kappa_circle'] else 'not proved'}\n")
        if "certificate" in out:
            w(f"  wrote {out['certificate']}\n")
        return
    k = "" if kappa is None else f", kappa = {kappa:g}"
    w(f"herdkit certify --method ellipse: {law_text(params)}{k}\n")
    v = out["verdicts"]
    w(f"  certified: {'yes' if out['certified'] else 'no'} ({out['boxes']} boxes: {v['outside']} outside, {v['core']} in "
      f"the core, {v['decrease']} with V-dot < 0; {out['undecided']} undecided; {out['seconds']:.2f} s)\n")
    eq = out["equilibrium"]
    w(f"  equilibrium: (u, v) = ({eq['u']:.9g}, {eq['v']:.9g}) +/- {eq['radius']:.2g}, {eq['kind']} (Krawczyk)\n")
    s = out["set"]
    w(f"  ellipse: centre ({s['center'][0]:.9g}, {s['center'][1]:.9g}), A = {s['matrix']}\n")
    if out["certified"]:
        w(f"  area: {out['area']:.6g} (the sampled ellipse of this shape: {out['shape_area']:.6g})\n")
        w(f"  PI-ROA radius: {out['pi_roa_radius']:.6g}\n")
    if out.get("contains_kappa_circle") is not None:
        w(f"  every start on the circle r = kappa converges: "
          f"{'proved' if out['contains_kappa_circle'] else 'not proved (the circle is not inside the ellipse)'}\n")
    if "certificate" in out:
        w(f"  wrote {out['certificate']}\n")
