#!/usr/bin/env python3
"""Draw the certified regions of attraction over the exact basins or brute-force maps (docs/guide/figures/).

    python scripts/certify_figures.py            # about half a minute on 2 cores
    python scripts/certify_figures.py --out DIR  # somewhere else

Three PNGs, one panel of :mod:`herdkit.paper.certified` each (the reproduction report draws the
same three side by side):

* ``certify_circle.png``: the circle law (k = 1, omega = 1, R = 2): the exact basin (the
  saddle's stable manifold, herdkit.roa.circle_basin_boundary), the certified polygon and
  the certified ellipse;
* ``certify_spiral.png``: the spiral leader (k = 1, k1 = 1, omega = 2, R = 2, kappa = 1): the
  certified trapping polygon around the circle r = kappa, the certified ellipse, and
  trajectories from the circle (its system has no saddle, so no exact basin boundary);
* ``certify_follower.png``: a follower once the leader has settled (the circle law at R*):
  a 300² brute-force map of that system (herdkit.basin, case "circle"), its exact basin, and
  the certified polygon and ellipse.
"""

from __future__ import annotations

import argparse
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
OUT = ROOT / "docs" / "guide" / "figures"


def main() -> None:
    from matplotlib.figure import Figure

    from herdkit.paper.certified import circle_panel, follower_panel, spiral_panel

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", type=Path, default=OUT, help=f"folder for the PNGs (default {OUT.relative_to(ROOT)})")
    args = ap.parse_args()
    args.out.mkdir(parents=True, exist_ok=True)
    for name, panel in (("circle", circle_panel), ("spiral", spiral_panel), ("follower", follower_panel)):
        fig = Figure(figsize=(5.6, 5.0), layout="constrained")
        values, _ = panel(fig.subplots())
        path = args.out / f"certify_{name}.png"
        fig.savefig(path, dpi=110)
        print(f"wrote {path}: " + ", ".join(f"{k} {v:.4g}" if isinstance(v, float) else f"{k} {v}"
                                            for k, v in values.items() if "seconds" not in k))


if __name__ == "__main__":
    main()
