"""``herdkit reproduce``: the paper's figures, stated numbers and a report in one folder."""

from __future__ import annotations

import argparse
from pathlib import Path


def register(sub) -> None:
    from ..paper import FIGURES

    p = sub.add_parser(
        "reproduce",
        help="reproduce the paper: figures, numbers.json, report.md and report.html",
        description=(
            "Reproduce every figure and stated number of the paper into --out: figures/ (PNG and SVG), numbers.json "
            "(paper value, herdkit value, difference, verdict), report.md and a self-contained report.html. "
            f"Figures: {', '.join(FIGURES)}."
        ),
    )
    p.add_argument("--out", type=Path, required=True, metavar="DIR", help="output folder (new or empty; see --force)")
    p.add_argument("--only", metavar="NAMES", help="comma-separated figure names (default: all)")
    p.add_argument("--force", action="store_true", help="replace an existing non-empty --out folder")
    g = p.add_mutually_exclusive_group()
    g.add_argument("--quick", dest="quality", action="store_const", const="quick", help="coarse settings: about half a minute (tests, a first look)")
    g.add_argument("--full", dest="quality", action="store_const", const="full", help="dense sampling, 401x401 basin grids and a 32-point kappa sweep (several minutes)")
    p.set_defaults(run=run, quality="default")


def run(args: argparse.Namespace) -> int:
    from ..paper.reproduce import reproduce

    import sys

    res = reproduce(args.out, only=args.only, force=args.force, quality=args.quality, command=args.command_line)
    if res.failed:
        names = ", ".join(res.failed)
        print(f"herdkit reproduce: error: {len(res.failed)} figure(s) could not be computed ({names}); "
              f"{args.out}/report.md says why.", file=sys.stderr)
        return 1
    return 0
