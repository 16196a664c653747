#!/usr/bin/env python3
"""Draw the certified regions of attraction over the exact basins or brute-force maps (docs/guide/figures/).

    python scripts/certify_figures.py            # about a minute on 2 cores
    python scripts/certify_figures.py --out DIR  # somewhere else

Three PNGs:

* ``certify_circle.png``: the circle law (k = 1, omega = 1, R = 2): the exact basin (the
  saddle's stable manifold, herdkit.roa.circle_basin_boundary), the certified polygon and
  the certified ellipse;
* ``certify_spiral.png``: the spiral leader (k = 1, k1 = 1, omega = 2, R = 2, kappa = 1): the
  certified trapping polygon around the circle r = kappa, the certified ellipse, and
  trajectories from the circle (its system has no saddle, so no exact basin boundary);
* ``certify_follower.png``: a follower once the leader has settled (the circle law at R*):
  a brute-force map of that system (herdkit.basin, case "circle"), its exact basin, and the
  certified polygon and ellipse.
"""

from __future__ import annotations

import argparse
import math
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
OUT = ROOT / "docs" / "guide" / "figures"


def _finish(fig, ax, title: str, path: Path) -> None:
    ax.set_xlabel("u")
    ax.set_ylabel("v")
    ax.set_title(title, fontsize=10)
    ax.legend(loc="lower left", fontsize=7, framealpha=0.9)
    fig.savefig(path, dpi=110)
    print(f"wrote {path}")


def circle(out: Path) -> None:
    import herdkit as hk
    from herdkit.certify import certify_polygon, largest_certified_ellipse, plot_certificate
    from herdkit.plotting import new_axes
    from herdkit.roa import circle_basin_boundary

    params = hk.HerdingParams(k=1.0, omega=1.0, R=2.0, k1=0.0)
    basin = circle_basin_boundary(params)
    poly, ell = certify_polygon(params), largest_certified_ellipse(params)
    fig, ax = new_axes(figsize=(5.6, 5.0))
    B = np.vstack([basin.polygon, basin.polygon[:1]])
    ax.plot(B[:, 0], B[:, 1], "k--", lw=1.0, label=f"exact basin (area {basin.area:.4g})")
    plot_certificate(poly, ax, color="tab:blue", lw=1.2, fill=True)
    plot_certificate(ell, ax, color="tab:red", lw=1.2, fill=True)
    ax.plot(*basin.saddle, "kx", ms=6, label="saddle")
    ax.plot([2.0], [0.0], "k^", ms=6, label="pursuer")
    _finish(fig, ax, "circle law, k = 1, omega = 1, R = 2", out / "certify_circle.png")


def spiral(out: Path) -> None:
    from scipy.integrate import solve_ivp

    import herdkit as hk
    from herdkit.certify import certify_polygon, largest_certified_ellipse, plot_certificate
    from herdkit.plotting import new_axes

    params, kappa = hk.HerdingParams(k=1.0, omega=2.0, R=2.0, k1=1.0), 1.0
    poly, ell = certify_polygon(params, kappa=kappa), largest_certified_ellipse(params, kappa)
    from herdkit.model import as_model

    model = as_model(params)

    def f(t, x):
        return model.field(np.asarray(x).reshape(1, 2), kappa)[0][0]

    fig, ax = new_axes(figsize=(5.6, 5.0))
    for i, a in enumerate(np.linspace(0.0, 2 * math.pi, 13)[:-1]):
        sol = solve_ivp(f, (0.0, 12.0), [kappa * math.cos(a), kappa * math.sin(a)], rtol=1e-8, atol=1e-10,
                        max_step=0.02)
        ax.plot(sol.y[0], sol.y[1], color="0.6", lw=0.5, label="trajectories from r = kappa" if i == 0 else None)
    t = np.linspace(0.0, 2 * math.pi, 400)
    ax.plot(kappa * np.cos(t), kappa * np.sin(t), "k--", lw=1.0, label="the circle r = kappa = 1")
    plot_certificate(poly, ax, color="tab:blue", lw=1.2, fill=True)
    plot_certificate(ell, ax, color="tab:red", lw=1.2, fill=True)
    _finish(fig, ax, "spiral leader, k = 1, k1 = 1, omega = 2, R = 2, kappa = 1", out / "certify_spiral.png")


def follower(out: Path) -> None:
    import herdkit as hk
    from herdkit.certify import certify_polygon, follower_model, largest_certified_ellipse, plot_certificate
    from herdkit.plotting import new_axes
    from herdkit.roa import circle_basin_boundary

    params = hk.HerdingParams(k=1.0, omega=2.0, R=2.0, k1=1.0)
    model, lead = follower_model(params, 1.0)
    basin = circle_basin_boundary(model)
    ext = (-1.2, 1.2, -1.2, 1.2)
    brute = hk.basin(model, case="circle", grid=300, extent=ext)
    poly, ell = certify_polygon(model), largest_certified_ellipse(model)
    fig, ax = new_axes(figsize=(5.6, 5.0))
    ax.imshow(brute.in_basin, origin="lower", extent=ext, cmap="Greys", vmin=0, vmax=3.0, interpolation="nearest")
    area = float(brute.in_basin.sum() * brute.cell_area)
    ax.plot([], [], "s", color="0.75", label=f"brute-force map, 300^2 (area {area:.4g})")
    B = np.vstack([basin.polygon, basin.polygon[:1]])
    ax.plot(B[:, 0], B[:, 1], "k--", lw=1.0, label=f"exact basin (area {basin.area:.4g})")
    plot_certificate(poly, ax, color="tab:blue", lw=1.2)
    plot_certificate(ell, ax, color="tab:red", lw=1.2)
    ax.plot(*basin.saddle, "kx", ms=6, label="saddle")
    ax.plot([model.R], [0.0], "k^", ms=6, label="pursuer (R*)")
    ax.set_xlim(ext[0], ext[1])
    ax.set_ylim(ext[2], ext[3])
    _finish(fig, ax, f"follower, leader settled (R* = {model.R:.5g}, kappa = 1)", out / "certify_follower.png")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", type=Path, default=OUT, help=f"folder for the PNGs (default {OUT.relative_to(ROOT)})")
    args = ap.parse_args()
    args.out.mkdir(parents=True, exist_ok=True)
    circle(args.out)
    spiral(args.out)
    follower(args.out)


if __name__ == "__main__":
    main()
