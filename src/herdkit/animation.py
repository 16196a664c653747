"""Animations of a :class:`~herdkit.Trajectory`: evaders with trails, the pursuer, the target
and the limit circles, in the inertial (xy) or the rotating (uv) frame.

GIF is written with Pillow (Matplotlib's ``PillowWriter``); MP4 with the ffmpeg that the
``imageio-ffmpeg`` package ships (``pip install "herdkit[video]"``). Limit circles come
from :func:`herdkit.equilibria`; nothing here derives a formula.
"""

from __future__ import annotations

import os
import tempfile
from dataclasses import dataclass
from pathlib import Path

import numpy as np

__all__ = ["animate_trajectory", "AnimationInfo", "MissingVideoBackend", "SUFFIXES", "ffmpeg_path"]

SUFFIXES = (".gif", ".mp4")
VIDEO_EXTRA = 'pip install "herdkit[video]"'


class MissingVideoBackend(ImportError):
    """MP4 output was asked for but no ffmpeg is available (the ``video`` extra is not installed)."""


@dataclass(frozen=True)
class AnimationInfo:
    """What :func:`animate_trajectory` wrote: the file, its number of frames, frame rate and frame of reference."""

    path: Path
    n_frames: int
    fps: int
    frame: str


def ffmpeg_path() -> str:
    """The ffmpeg executable shipped by imageio-ffmpeg; raises :class:`MissingVideoBackend` without it."""
    try:
        import imageio_ffmpeg
    except ImportError:
        raise MissingVideoBackend(
            f"writing MP4 needs ffmpeg from the optional 'video' extra; install it with {VIDEO_EXTRA} or write a .gif."
        ) from None
    return imageio_ffmpeg.get_ffmpeg_exe()


def _check(path, frame, fps, frames, trail):
    p = Path(path)
    suffix = p.suffix.lower()
    if suffix not in SUFFIXES:
        raise ValueError(f"`path` must end in .gif or .mp4, got {str(p)!r}.")
    if frame not in ("xy", "uv"):
        raise ValueError(f"`frame` must be 'xy' (inertial) or 'uv' (rotating), got {frame!r}.")
    if isinstance(fps, bool) or not isinstance(fps, (int, np.integer)) or fps < 1:
        raise ValueError(f"`fps` must be a positive integer, got {fps!r}.")
    if frames is not None and (isinstance(frames, bool) or not isinstance(frames, (int, np.integer)) or frames < 2):
        raise ValueError(f"`frames` must be an integer of at least 2, got {frames!r}.")
    if trail is not None and not (isinstance(trail, (int, float)) and trail > 0):
        raise ValueError(f"`trail` must be a positive time span (or None for the whole past), got {trail!r}.")
    return p, suffix


def _limit_circles(traj) -> list[tuple[str, float, str]]:
    """(name, radius, color) of the limit circles of the run's law, from herdkit.equilibria."""
    from .equilibria import equilibria

    from .stability import stability

    p = traj.params
    out = []
    if p.is_circle_law:
        out.append(("pursuer circle R", p.R, "tab:green"))
        for e in equilibria(p):  # the paper's r_s1 (a saddle) and r_s2 (stable); any model's by their kinds
            kind = stability(p, e).kind
            name = e.label or ("stable" if kind == "stable" else kind)
            out.append((f"{kind} {e.label}" if e.label else f"{name} r = {e.r:.3g}", e.r,
                        "tab:blue" if kind == "stable" else "tab:red"))
    else:
        eqs = equilibria(p, kappa=traj.kappa)
        if eqs:
            out.append(("limit cycle r*", eqs[0].r, "tab:green"))
            out.append(("pursuer limit R*", eqs[0].pursuer_radius, "tab:blue"))
    return out


def animate_trajectory(
    traj,
    path: str | os.PathLike,
    *,
    frame: str = "xy",
    fps: int = 20,
    frames: int | None = None,
    trail: float | None = None,
    limit_circles: bool = True,
    dpi: int = 80,
    figsize: tuple[float, float] = (5.5, 5.5),
) -> AnimationInfo:
    """Write an animation of ``traj`` to ``path`` (.gif through Pillow, .mp4 through ffmpeg).

    Parameters
    ----------
    traj : Trajectory
    path : path ending in .gif or .mp4
        Written atomically (a temporary file beside it, renamed into place).
    frame : {"xy", "uv"}
        Inertial frame, or the frame rotating with the pursuer (where it moves on the u-axis).
    fps : int
        Frames per second.
    frames : int, optional
        Number of frames, taken at evenly spaced samples of ``traj.t``; default
        min(number of samples, 150). Never more than the number of samples.
    trail : float, optional
        Length (in time) of the trail drawn behind each evader and the pursuer;
        default (None) a fifth of the run; ``float('inf')`` for the whole past.
    limit_circles : bool
        Draw the law's limit circles (spiral: r* and R*; circle: R, r_s1, r_s2).
    dpi, figsize
        Size of the frames.

    Returns
    -------
    AnimationInfo

    Raises
    ------
    MissingVideoBackend
        For .mp4 when the ``video`` extra (imageio-ffmpeg) is not installed.
    """
    p, suffix = _check(path, frame, fps, frames, trail)
    if suffix == ".mp4":
        ffmpeg = ffmpeg_path()
    import matplotlib as mpl
    from matplotlib import animation
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    t = traj.t
    n_samples = t.size
    n_frames = min(n_samples, 150 if frames is None else int(frames))
    idx = np.unique(np.linspace(0, n_samples - 1, n_frames).round().astype(int))
    span = float(t[-1] - t[0])
    trail_time = span / 5.0 if trail is None else float(trail)
    ev = traj.positions(frame)
    pp = traj.pursuer_positions(frame)

    fig = Figure(figsize=figsize, layout="constrained")
    FigureCanvasAgg(fig)
    ax = fig.add_subplot()
    reach = float(max(np.max(np.abs(ev)), np.max(np.abs(pp)))) * 1.08
    ax.set_xlim(-reach, reach)
    ax.set_ylim(-reach, reach)
    ax.set_aspect("equal")
    xl, yl = ("x", "y") if frame == "xy" else ("u", "v")
    ax.set_xlabel(xl)
    ax.set_ylabel(yl)
    ax.plot([0.0], [0.0], "x", color="k", ms=8, label="target")
    if limit_circles:
        th = np.linspace(0.0, 2.0 * np.pi, 361)
        for name, radius, color in _limit_circles(traj):
            ax.plot(radius * np.cos(th), radius * np.sin(th), "--", color=color, lw=1.0, label=f"{name} = {radius:.4f}")
    n = ev.shape[1]
    cmap = mpl.colormaps["viridis"]
    few = ["tab:purple", "tab:orange", "tab:green", "tab:brown", "tab:pink", "tab:olive", "tab:cyan", "tab:gray"]
    followers = [i for i in range(n) if i != traj.leader]
    colors = ["tab:red"] * n
    for j, i in enumerate(followers):  # distinct named colours for a few evaders, a colormap for a flock
        colors[i] = few[j] if n <= len(few) + 1 else cmap(j / max(len(followers) - 1, 1))
    trails = [ax.plot([], [], lw=0.9, color=c, alpha=0.8)[0] for c in colors]
    heads = ax.scatter(ev[0, :, 0], ev[0, :, 1], s=14, c=colors, zorder=5, label="evaders")
    (ptrail,) = ax.plot([], [], lw=0.9, color="tab:blue", alpha=0.6)
    (phead,) = ax.plot([], [], "s", color="tab:blue", ms=7, label="pursuer", zorder=6)
    title = ax.set_title("")
    ax.legend(loc="upper right", fontsize="x-small")
    law = "circle law" if traj.model.is_circle_law else f"k1 = {traj.model.k1:g}"
    frame_name = "inertial xy frame" if frame == "xy" else "rotating uv frame"

    def draw(i: int) -> None:
        lo = int(np.searchsorted(t, t[i] - trail_time, side="left"))
        for j, line in enumerate(trails):
            line.set_data(ev[lo:i + 1, j, 0], ev[lo:i + 1, j, 1])
        heads.set_offsets(ev[i])
        ptrail.set_data(pp[lo:i + 1, 0], pp[lo:i + 1, 1])
        phead.set_data([pp[i, 0]], [pp[i, 1]])
        title.set_text(f"{law}, ω = {traj.model.omega:g}, {frame_name}: t = {t[i]:.2f}")

    if suffix == ".gif":
        writer = animation.PillowWriter(fps=fps)
    else:
        writer = animation.FFMpegWriter(fps=fps, codec="libx264", extra_args=["-pix_fmt", "yuv420p"])
    folder = p.parent if str(p.parent) else Path(".")
    fd, tmp = tempfile.mkstemp(dir=folder, prefix=f".{p.name}.", suffix=suffix)
    os.close(fd)
    try:
        with mpl.rc_context({"animation.ffmpeg_path": ffmpeg} if suffix == ".mp4" else {}):
            with writer.saving(fig, tmp, dpi):
                for i in idx:
                    draw(int(i))
                    writer.grab_frame()
        umask = os.umask(0)
        os.umask(umask)
        os.chmod(tmp, 0o666 & ~umask)  # mkstemp makes it private; the result is an ordinary file
        os.replace(tmp, p)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise
    return AnimationInfo(path=p, n_frames=int(idx.size), fps=int(fps), frame=frame)
