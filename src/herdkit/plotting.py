"""Drawing result objects with Matplotlib. Nothing here computes science."""

from __future__ import annotations

from typing import Any

import numpy as np

__all__ = [
    "plot_trajectory",
    "save_figure",
    "new_axes",
    "draw_circle",
    "draw_point",
    "draw_equilibria",
    "draw_limit_circles",
    "artists_by_gid",
]

_FRAME_LABELS = {
    "xy": ("x", "y"),
    "uv": ("u", "v"),
    "polar": ("r", "phi"),
    "rpsi": ("r", "psi"),
}


def _axes(ax, figsize=(6.0, 6.0)):
    if ax is not None:
        return ax.figure, ax
    from matplotlib.figure import Figure

    fig = Figure(figsize=figsize, layout="constrained")
    return fig, fig.add_subplot()


def new_axes(ax=None, *, figsize=(6.0, 6.0)):
    """``(figure, axes)``: the given axes and its figure, or a new figure (not attached to pyplot)."""
    return _axes(ax, figsize)


# ------------------------------------------------------------------ overlays
# Overlays carry a ``gid`` ("circle:<name>", "point:<name>") so that tests and
# callers can find them again and read back the values they were drawn from.


def draw_circle(ax, radius: float, *, name: str, center=(0.0, 0.0), n: int = 361, **style):
    """A circle of ``radius`` about ``center`` as a Line2D with gid ``circle:<name>``."""
    theta = np.linspace(0.0, 2.0 * np.pi, n)
    style.setdefault("lw", 1.2)
    style.setdefault("zorder", 4)
    (line,) = ax.plot(center[0] + radius * np.cos(theta), center[1] + radius * np.sin(theta), **style)
    line.set_gid(f"circle:{name}")
    return line


def draw_point(ax, xy, *, name: str, marker: str = "o", **style):
    """One marker at ``xy`` as a Line2D with gid ``point:<name>``."""
    style.setdefault("ms", 7)
    (line,) = ax.plot([float(xy[0])], [float(xy[1])], marker, **style)
    line.set_gid(f"point:{name}")
    return line


def draw_equilibria(ax, equilibria, *, frame: str = "uv", names=None, colors=None, **style):
    """Equilibria (objects with ``u``, ``v``, ``r``, ``psi``) as points in ``frame`` ("uv" or "rpsi").

    Named ``point:eq:<label or index>`` unless ``names`` is given.
    """
    out = []
    for j, eq in enumerate(equilibria):
        name = names[j] if names else (eq.label or str(j))
        color = colors[j] if colors else "k"
        xy = (eq.u, eq.v) if frame == "uv" else (eq.psi, eq.r)
        out.append(draw_point(ax, xy, name=f"eq:{name}", color=color, zorder=5, **style))
    return out


def draw_limit_circles(ax, radii: dict, *, colors: dict | None = None, linestyle="--", **style):
    """Circles ``{name: radius}`` (limit cycles, pursuer circle) about the target, dashed by default."""
    out = []
    for name, radius in radii.items():
        color = (colors or {}).get(name, "k")
        out.append(draw_circle(ax, radius, name=name, color=color, ls=linestyle, label=f"{name} = {radius:.4f}", **style))
    return out


def artists_by_gid(fig, prefix: str = "") -> dict:
    """``{gid: artist}`` for every artist of ``fig`` whose gid starts with ``prefix``."""
    found = {}
    for artist in fig.findobj(lambda a: (a.get_gid() or "").startswith(prefix) and a.get_gid() is not None):
        found.setdefault(artist.get_gid(), artist)
    return found


def plot_trajectory(traj, frame: str = "xy", ax=None, *, max_paths: int = 200, title: str | None = None) -> Any:
    """Evader paths (start ○, end ●), the pursuer path, and the target ✕, in ``frame``.

    In ``uv`` the pursuer path is a segment of the u-axis (it moves radially only).
    At most ``max_paths`` evader paths are drawn (evenly chosen); every final
    position is drawn. Returns the Matplotlib figure.
    """
    if frame not in _FRAME_LABELS:
        raise ValueError(f"`frame` must be one of {', '.join(_FRAME_LABELS)}, got {frame!r}.")
    fig, ax = _axes(ax)
    ev = traj.positions(frame)
    pp = traj.pursuer_positions(frame)
    n = ev.shape[1]
    show = np.unique(np.linspace(0, n - 1, min(n, max_paths)).round().astype(int))
    cmap = fig.colormaps["viridis"] if hasattr(fig, "colormaps") else None
    for j, i in enumerate(show):
        color = "tab:red" if i == traj.leader else (cmap(j / max(len(show) - 1, 1)) if cmap else "tab:purple")
        ax.plot(ev[:, i, 0], ev[:, i, 1], lw=0.8, color=color, alpha=0.9 if n <= 20 else 0.5)
    ax.plot(pp[:, 0], pp[:, 1], lw=0.8, color="tab:blue", alpha=0.7, label="pursuer")
    ax.plot(ev[0, :, 0], ev[0, :, 1], "o", mfc="none", color="k", ms=4, label="evaders at t=0")
    ax.plot(ev[-1, :, 0], ev[-1, :, 1], "o", color="k", ms=3, label=f"evaders at t={traj.t[-1]:g}")
    ax.plot(pp[-1, 0], pp[-1, 1], "s", color="tab:blue", ms=5)
    if frame in ("xy", "uv"):
        ax.plot([0.0], [0.0], "x", color="k", ms=8, label="target")
        ax.set_aspect("equal")
    xl, yl = _FRAME_LABELS[frame]
    ax.set_xlabel(xl)
    ax.set_ylabel(yl)
    from .model import law_text

    ax.set_title(title or f"{law_text(traj.model)}; {traj.status.value}", fontsize=None if traj.model.is_paper else "small")
    ax.legend(loc="best", fontsize="small")
    return fig


def save_figure(fig, path, *, dpi: int = 120) -> None:
    """Save atomically: a temporary file beside ``path`` renamed into place."""
    from pathlib import Path

    from ._io import atomic_write

    p = Path(path)
    fmt = p.suffix.lstrip(".").lower()
    atomic_write(p, lambda fh: fig.savefig(fh, format=fmt, dpi=dpi))
