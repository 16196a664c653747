"""Figures of a parameter sweep: heatmaps over two swept axes, curves over one."""

from __future__ import annotations

import math
from pathlib import Path
from typing import Sequence

import numpy as np

__all__ = ["plot_sweep", "save_sweep_plots", "DEFAULT_PLOT_COLUMNS"]

DEFAULT_PLOT_COLUMNS = ("r_star", "psi_star", "rate", "conditions_hold", "basin_fraction", "basin_area",
                        "ellipse_area", "pi_roa_radius")
_LABELS = {"omega": "ω", "kappa": "κ", "k1": "k1", "R": "R", "k": "k", "r_star": "r*", "R_star": "R*",
           "psi_star": "ψ*", "rate": "convergence rate −max Re λ"}


def _columns(result, columns):
    if columns is None:
        return [c for c in DEFAULT_PLOT_COLUMNS if c in result.columns]
    bad = [c for c in columns if c not in result.columns]
    if bad:
        raise ValueError(f"cannot plot {', '.join(bad)}: the columns are {', '.join(result.numeric_columns())}.")
    return list(columns)


def check_plottable(result_or_swept) -> None:
    swept = result_or_swept if isinstance(result_or_swept, list) else result_or_swept.swept
    if not 1 <= len(swept) <= 2:
        raise ValueError(f"plots need a sweep over one or two parameters, this one varies {len(swept)} "
                         f"({', '.join(swept) or 'none'}).")


def _draw(ax, result, column: str) -> None:
    swept = result.swept
    z = result.grid(column).astype(float)
    name = _LABELS.get(column, column.replace("_", " "))
    if len(swept) == 1:
        a = swept[0]
        ax.plot(result.axes[a], z, "o-", ms=3)
        ax.set_xlabel(_LABELS.get(a, a))
        ax.set_ylabel(name)
    else:
        a, b = swept  # z has shape (len(a), len(b))
        mesh = ax.pcolormesh(result.axes[b], result.axes[a], np.ma.masked_invalid(z), shading="nearest",
                             cmap="viridis")
        ax.figure.colorbar(mesh, ax=ax, label=name)
        ax.set_xlabel(_LABELS.get(b, b))
        ax.set_ylabel(_LABELS.get(a, a))
    ax.set_title(name, fontsize="small")


def plot_sweep(result, columns: Sequence[str] | None = None, *, ncols: int = 2):
    """One panel per column: a heatmap over the two swept axes, or a curve over one."""
    from matplotlib.figure import Figure

    check_plottable(result)
    cols = _columns(result, columns)
    nrows = max(1, math.ceil(len(cols) / ncols))
    fig = Figure(figsize=(5.0 * min(ncols, len(cols)), 3.8 * nrows), layout="constrained")
    for i, c in enumerate(cols):
        _draw(fig.add_subplot(nrows, min(ncols, len(cols)), i + 1), result, c)
    fixed = ", ".join(f"{_LABELS.get(a, a)}={result.axes[a][0]:g}" for a in result.axes
                      if result.axes[a].size == 1 and not math.isnan(result.axes[a][0]))
    fig.suptitle(f"herdkit sweep over {', '.join(result.swept)}" + (f" ({fixed})" if fixed else ""))
    return fig


def save_sweep_plots(result, target: str | Path) -> list[Path]:
    """``target`` ending in .png/.svg/.pdf: one figure with every panel; else a folder with one PNG per column."""
    from ..plotting import save_figure
    from matplotlib.figure import Figure

    target = Path(target)
    if target.suffix.lower() in (".png", ".svg", ".pdf"):
        save_figure(plot_sweep(result), target)
        return [target]
    target.mkdir(parents=True, exist_ok=True)
    out = []
    for c in _columns(result, None):
        fig = Figure(figsize=(5.5, 4.2), layout="constrained")
        _draw(fig.add_subplot(), result, c)
        p = target / f"{c}.png"
        save_figure(fig, p)
        out.append(p)
    return out
