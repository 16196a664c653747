"""``herdkit reproduce``: every figure (PNG + SVG), ``numbers.json`` and the report, written atomically.

Everything is written into a temporary folder beside the output folder, which is
renamed into place only when all of it succeeded: an interrupted or failed run leaves
nothing half-written.
"""

from __future__ import annotations

import json
import os
import shutil
import sys
import tempfile
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Callable, Iterable

from .._io import check_path_name
from . import FIGURES
from ._common import quality_of

__all__ = ["reproduce", "ReproduceResult", "check_output_dir", "parse_only"]


@dataclass(frozen=True)
class ReproduceResult:
    """What :func:`reproduce` wrote: the folder, the figure files, the missing figures and timings."""

    out: Path
    figures: dict
    missing: dict
    numbers: dict
    seconds: float
    failed: dict = None  # name -> why, for figures whose computation raised (they are in the report as such)


def parse_only(only: str | Iterable[str] | None) -> list[str]:
    """Figure names from ``"fig8a,fig10a"`` or a list; every name must be one of :data:`FIGURES`."""
    if only is None:
        return list(FIGURES)
    names = [n.strip() for n in (only.split(",") if isinstance(only, str) else only)]
    names = [n for n in names if n]
    if not names:
        raise ValueError(f"`--only` names no figure; give some of {', '.join(FIGURES)}.")
    unknown = [n for n in names if n not in FIGURES]
    if unknown:
        raise ValueError(f"unknown figure name {unknown[0]!r} in `--only`; the figures are {', '.join(FIGURES)}.")
    return [n for n in FIGURES if n in names]


def check_output_dir(out: str | os.PathLike, *, force: bool) -> Path:
    """Refuse an output that is a file, a non-empty folder (unless ``force``) or in a missing/unwritable folder."""
    out = check_path_name(out, argument="--out")
    if out.exists() and not out.is_dir():
        raise ValueError(f"`--out` {str(out)!r} is a file; give a folder.")
    if out.is_dir() and any(out.iterdir()) and not force:
        raise ValueError(f"`--out` folder {str(out)!r} already holds files; choose an empty or new folder, or add --force to replace it.")
    parent = out.resolve().parent
    if not parent.is_dir():
        raise ValueError(f"`--out`: folder {str(parent)!r} does not exist; create it first or choose another path.")
    try:
        probe = tempfile.mkdtemp(dir=parent, prefix=f".{out.name}.check-")
        os.rmdir(probe)
    except OSError as exc:
        raise ValueError(f"`--out`: cannot write in folder {str(parent)!r} ({exc.strerror}); choose a writable path.") from None
    return out


def _animate_fig10a(root: Path, quality) -> None:
    """The two-evader run of Fig 10 as a GIF in the inertial frame (evaders with trails, limit circles)."""
    from ._common import FOLLOWER_START, LEADER_START
    from .spiral import spiral_run

    traj, _ = spiral_run(2.0, [LEADER_START, FOLLOWER_START], quality=quality, t_final=20.0)
    n_frames = {"quick": 30, "default": 80, "full": 160}[quality.name]
    traj.animate(root / "animations" / "fig10a.gif", frame="xy", frames=n_frames, fps=12, dpi=80, figsize=(5.0, 5.0))


ANIMATED = {"fig10a": _animate_fig10a}
"""Figures that also get an animation of their run (written beside the figures, shown in the report)."""


def _stderr(msg: str) -> None:
    print(f"herdkit reproduce: {msg}", file=sys.stderr, flush=True)


def _certified_section(tmp: Path, q, say, step: int, total: int) -> dict:
    """The certified regions of attraction (:mod:`herdkit.paper.certified`): their figure, numbers and certificate
    files in ``tmp``; a failure is reported in the section, not fatal to the reproduction."""
    from .certified import certified_figure

    t0 = time.perf_counter()
    entry = {"name": "certified", "title": "Beyond the paper: certified regions of attraction", "files": None,
             "values": {}, "certificates": {}, "missing": "", "seconds": 0.0}
    files: list[Path] = []
    try:
        fig, values, certs = certified_figure(grid=min(300, q.basin_grid))
        entry["files"] = {}
        for fmt in ("png", "svg"):
            rel = f"figures/certified.{fmt}"
            fig.savefig(tmp / rel, format=fmt, dpi=110)
            files.append(tmp / rel)
            entry["files"][fmt] = rel
        (tmp / "certificates").mkdir(exist_ok=True)
        for name, cert in certs.items():
            rel = f"certificates/{name}.json"
            cert.write(tmp / rel)
            files.append(tmp / rel)
            entry["certificates"][name] = rel
        entry["values"] = values
    except Exception as exc:  # reported, as a figure's failure is
        for f in files:
            f.unlink(missing_ok=True)
        entry["files"], entry["certificates"] = None, {}
        entry["missing"] = f"computing it failed: {type(exc).__name__}: {exc}"
        say(f"[{step}/{total}] certified regions of attraction: FAILED ({type(exc).__name__}: {exc})")
        return entry
    entry["seconds"] = time.perf_counter() - t0
    say(f"[{step}/{total}] certified regions of attraction: figures/certified.png, {len(certs)} certificates "
        f"({entry['seconds']:.1f} s)")
    return entry


def reproduce(
    out: str | os.PathLike,
    *,
    only: str | Iterable[str] | None = None,
    force: bool = False,
    quality: str = "default",
    progress: Callable[[str], None] | None = _stderr,
    command: str = "herdkit reproduce",
) -> ReproduceResult:
    """Write the paper's figures, ``numbers.json``, ``report.md`` and ``report.html`` into ``out``.

    A whole reproduction (``only`` None) also proves the regions of attraction of the paper's
    examples (:mod:`herdkit.paper.certified`: ``figures/certified.png`` and the certificate files
    ``certificates/*.json``, which ``herdkit certify --check`` re-verifies) for the report's last
    section.

    Parameters
    ----------
    out : path
        Output folder; must be new or empty unless ``force`` (then it is replaced).
    only : str or list of str, optional
        Figure names (see :data:`herdkit.paper.FIGURES`); default all.
    force : bool
        Replace an existing non-empty ``out``.
    quality : {"quick", "default", "full"}
        Sampling density and basin grid size (quick: for tests; full: 401² basin grids).
    progress : callable, optional
        Called with one line per step (default: stderr).

    Returns
    -------
    ReproduceResult
    """
    import matplotlib

    matplotlib.use("Agg", force=False)
    from .._version import __version__
    from .numbers import numbers_document
    from .report import errata_text, write_report_html, write_report_md

    names = parse_only(only)
    q = quality_of(quality)
    out = check_output_dir(out, force=force)
    say = progress or (lambda msg: None)
    t_start = time.perf_counter()
    parent = out.resolve().parent
    tmp = Path(tempfile.mkdtemp(dir=parent, prefix=f".{out.name}.tmp-"))
    umask = os.umask(0)
    os.umask(umask)
    try:
        os.chmod(tmp, 0o777 & ~umask)  # mkdtemp makes it private; the result is an ordinary folder
        (tmp / "figures").mkdir()
        figs: dict = {}
        missing: dict = {}
        failed: dict = {}
        entries = []
        total = len(names) + 1 + (only is None)  # the figures, the certified regions (a whole run), numbers.json
        for k, name in enumerate(names, start=1):
            spec = FIGURES[name]
            if spec.make is None:
                missing[name] = spec.missing
                say(f"[{k}/{total}] {name}: not yet reproduced ({spec.missing.split(';')[0]})")
                entries.append({"name": name, "title": spec.title, "label": spec.label, "caption": spec.caption,
                                "files": None, "values": {}, "notes": list(spec.notes), "missing": spec.missing,
                                "seconds": 0.0})
                continue
            t0 = time.perf_counter()
            files: dict = {}
            try:
                fig, values = spec.make(quality=q)
                for fmt in ("png", "svg"):
                    rel = f"figures/{name}.{fmt}"
                    files[fmt] = rel
                    fig.savefig(tmp / rel, format=fmt, dpi=110)
                if name in ANIMATED:
                    (tmp / "animations").mkdir(exist_ok=True)
                    files["gif"] = f"animations/{name}.gif"
                    ANIMATED[name](tmp, q)
            except Exception as exc:  # one figure's failure is reported, not fatal to the others
                for rel in files.values():
                    (tmp / rel).unlink(missing_ok=True)
                why = f"computing it failed: {type(exc).__name__}: {exc}"
                failed[name] = why
                say(f"[{k}/{total}] {name}: FAILED ({type(exc).__name__}: {exc})")
                entries.append({"name": name, "title": spec.title, "label": spec.label, "caption": spec.caption,
                                "files": None, "values": {}, "notes": list(spec.notes), "missing": why,
                                "seconds": time.perf_counter() - t0})
                continue
            dt = time.perf_counter() - t0
            figs[name] = files
            say(f"[{k}/{total}] {name}: {', '.join(files.values())} ({dt:.1f} s)")
            entries.append({"name": name, "title": spec.title, "label": spec.label, "caption": spec.caption,
                            "files": files, "values": values, "notes": list(spec.notes), "missing": "", "seconds": dt})
        beyond = []
        if only is None:  # a whole reproduction: also the certified regions of attraction (beyond the paper)
            beyond.append(_certified_section(tmp, q, say, total - 1, total))
        t0 = time.perf_counter()
        doc = numbers_document(quality=q.name)
        if only is not None:
            doc["numbers"] = [n for n in doc["numbers"] if set(n["figures"]) & set(names)] or doc["numbers"]
            doc["counts"] = {v: sum(n["verdict"] == v for n in doc["numbers"]) for v in ("reproduced", "differs")}
        doc["figures"] = {e["name"]: (dict(e["files"]) if e["files"] else {"not_reproduced": e["missing"]})
                          for e in entries}
        doc["quality"] = q.name
        (tmp / "numbers.json").write_text(json.dumps(doc, indent=2, allow_nan=False) + "\n", encoding="utf-8")
        say(f"[{total}/{total}] numbers.json: {doc['counts']['reproduced']} reproduced, {doc['counts']['differs']} differ "
            f"({time.perf_counter() - t0:.1f} s)")
        seconds = time.perf_counter() - t_start
        ctx = {"command": command, "version": __version__, "quality": q.name, "seconds": seconds, "numbers": doc,
               "figures": entries, "errata": errata_text(), "beyond": beyond}
        write_report_md(tmp / "report.md", ctx)
        write_report_html(tmp / "report.html", ctx, tmp)
        # Into place: an existing (empty or forced) folder is moved aside first.
        if out.exists():
            old = Path(tempfile.mkdtemp(dir=parent, prefix=f".{out.name}.old-"))
            os.rename(out, old / "x")
            os.rename(tmp, out)
            shutil.rmtree(old, ignore_errors=True)
        else:
            os.rename(tmp, out)
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        raise
    say(f"wrote {out}/ (report.html, report.md, numbers.json, figures/{', animations/' if any('gif' in f for f in figs.values()) else ''}) "
        f"in {seconds:.0f} s")
    return ReproduceResult(out=out, figures=figs, missing=missing, numbers=doc, seconds=seconds, failed=failed)
