"""Boundary-adaptive basin maps: hk.basin's map at a fine resolution, integrating mostly near the boundary.

:func:`adaptive_basin` gives the map of :func:`herdkit.basin` on the same N×N grid of
cell centres, integrating only part of the cells:

1. **coarse** — the cells on a lattice of stride s = N / coarse (final cell indices
   0, s, 2s, …, plus the last row/column N − 1) are labelled with the engine, so each
   of them carries exactly the brute-force label of its cell;
2. **refine** — the stride is halved repeatedly; each new lattice cell lies in a block of
   the previous lattice: it is integrated when the block's four corner labels differ
   (any difference, undecided/escaped/collided included), when their decision times
   differ by more than ``time_jump``, or when a neighbouring block is integrated for
   either reason; else it is *inferred* as the common label (an all-undecided block is
   inferred undecided, never basin);
3. **verify** — the inferred cells among ``verify_samples`` cells drawn at random (seeded)
   from the whole map, plus every inferred cell next to (8 neighbours) an integrated cell
   of another label, are integrated; where an
   integrated label differs from its inferred one, the whole block it was inferred from
   is integrated and the check repeats around it, until nothing changes or ``max_rounds``.
   Cells still pending at the bound are *unresolved*: set to undecided (−1), never left
   with a guessed label, counted in ``info["unresolved"]`` and said in ``basin_note``.

A small island of another label strictly inside a block whose corners agree is only
found when a random sample lands on it; ``info["miss_share_95"]`` (3 / samples, the rule
of three) bounds the share of inferred cells that could still be wrong at 95 %.

Beyond 4096² the map is refined in tiles, each with a halo (``tile``, ``halo``; see
:func:`adaptive_basin`), so that memory is bounded by one tile's window plus the compact
map (16 bytes per cell); the random sample is drawn once for the whole map.
"""

from __future__ import annotations

import os
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Callable

import numpy as np

from .._progress import Progress, reporter
from .._validate import MAX_MEMORY, integer, positive
from ..model import as_model
from ..params import HerdingParams, check_collision_distance
from .basin import DEFAULT_ATOL, DEFAULT_RTOL, DEFAULT_T_FINAL, UNDECIDED, BasinResult, basin_setup, cell_centres, check_basin_arguments, label_points

__all__ = ["adaptive_basin", "AdaptiveBasinResult", "check_adaptive_grid", "check_tiles", "INFERRED", "DEFAULT_TILE"]

INFERRED = -1
"""``status`` of a cell whose label was inferred (not integrated); its ``times`` is NaN, work counters 0."""

DEFAULT_COARSE = 64
MAX_DEFAULT_STRIDE = 64
"""The default coarse grid keeps its stride N / coarse at most this (and the tiles' halo small)."""


@dataclass
class AdaptiveBasinResult(BasinResult):
    """A :class:`BasinResult` from :func:`adaptive_basin`, with two more attributes.

    Notes
    -----
    ``integrated`` (bool, N × N) marks the cells whose trajectory was integrated (their
    labels, times, status and work are the engine's, times as float32); the others were
    inferred (status :data:`INFERRED`, times NaN, work 0). Labels are int8, the work
    counters int32. ``unresolved`` (bool, N × N) marks the cells still pending when
    ``max_rounds`` was reached (labelled undecided).
    """

    integrated: np.ndarray | None = None
    unresolved: np.ndarray | None = None

    def save(self, path: str | os.PathLike, *, command: str | None = None) -> Path:
        """Write ``path``: ``.npz`` (the map's arrays and both masks) + JSON sidecar, or a ``.zarr`` store
        (:func:`herdkit.roa.zarrstore.save_basin_zarr`); :func:`herdkit.load_basin` reads either back."""
        if Path(path).suffix.lower() == ".zarr":
            from .zarrstore import save_basin_zarr

            return save_basin_zarr(self, path, command=command)
        from .._io import save_npz_with_sidecar
        from .basin import _jsonable

        arrays = {name: getattr(self, name) for name in ("x", "y", *_RESULT_ARRAYS)}
        meta = {"kind": "herdkit.BasinResult", "result": "herdkit.AdaptiveBasinResult", **_jsonable(self.summary())}
        return save_npz_with_sidecar(path, arrays, meta, command=command)

    @classmethod
    def load(cls, path: str | os.PathLike) -> "AdaptiveBasinResult":
        """Read a map written by :meth:`save` (``.npz`` or ``.zarr``), masks included."""
        from .zarrstore import load_basin

        res = load_basin(path)
        if not isinstance(res, cls):
            raise ValueError(f"{str(path)!r} holds a brute-force basin map, not an adaptive one; use herdkit.load_basin.")
        return res


def check_adaptive_grid(grid: Any, coarse: Any = None) -> tuple[int, int]:
    """``(N, coarse)`` validated: N = coarse · 2^m with m ≥ 1 and coarse ≥ 2 (one sentence otherwise).

    ``coarse`` None: halve N while it stays even and ≥ 2 · 64 and the stride N / coarse stays ≤ 64,
    e.g. 64 cells for N = 128 … 4096 a power of two, 128 for 8192, N / 64 beyond; an N with few factors of two
    stops at the first odd value (N = 6000: 375, a stride of 16); N / 2 for an even N below 128.
    """
    n = integer("grid", grid, minimum=2, what=" (an N×N grid of cells)")
    if coarse is None:
        if n % 2 or n < 4:
            raise ValueError(f"`grid` = {n} is too coarse to start refinement or not a power-of-two multiple of a "
                             f"coarse grid (give an even N ≥ 4, e.g. 256 or 1024).")
        c = n // 2
        while c % 2 == 0 and c // 2 >= DEFAULT_COARSE and n // (c // 2) <= MAX_DEFAULT_STRIDE:
            c //= 2
        return n, c
    c = integer("coarse", coarse, minimum=2, what=" (the coarse N×N grid)")
    ratio = n // c
    if n % c or ratio < 2 or ratio & (ratio - 1):
        raise ValueError(f"`grid` = {n} must be a power-of-two multiple (at least 2) of `coarse` = {c}, "
                         f"e.g. {c * 2}, {c * 4} or {c * 8}.")
    return n, c


def _lattice(n: int, s: int) -> np.ndarray:
    lat = np.arange(0, n, s)
    return lat if lat[-1] == n - 1 else np.append(lat, n - 1)


def _block(i: int, p: int, n: int) -> tuple[int, int]:
    """The enclosing indices (lo, hi) of index i on the lattice of stride p (0, p, 2p, ..., n - 1)."""
    lo = (i // p) * p
    hi = i if i % p == 0 else min(lo + p, n - 1)
    return lo, hi


def _dilate(mask: np.ndarray, r: int) -> np.ndarray:
    """Bool: cells within r (Chebyshev distance) of a True cell of ``mask``."""
    out = mask.copy()
    for axis in (0, 1):
        src = out.copy()
        for d in range(1, r + 1):
            if axis == 0:
                out[d:] |= src[:-d]
                out[:-d] |= src[d:]
            else:
                out[:, d:] |= src[:, :-d]
                out[:, :-d] |= src[:, d:]
    return out


def _neighbours_differ(labels: np.ndarray, src: np.ndarray, r: int = 1) -> np.ndarray:
    """Bool: cells within r (Chebyshev distance) of a cell in ``src`` whose label differs from the cell's."""
    out = np.zeros(labels.shape, dtype=bool)
    for lab in np.unique(labels[src]):
        out |= _dilate(src & (labels == lab), r) & (labels != lab)
    return out


def _tile_bounds(n: int, tile: int) -> list[tuple[int, int]]:
    return [(a, min(n, a + tile)) for a in range(0, n, tile)]


def _window(lo: int, hi: int, n: int, halo: int) -> tuple[int, int]:
    """Cells ``[a, b)`` of the window of tile cells ``[lo, hi)``: the halo each side, clipped to the map.
    ``lo`` and the halo are multiples of the coarse stride, so the window starts on the coarse lattice and
    ends on it (``hi + halo``) or at the map's last cell."""
    return max(0, lo - halo), min(n, hi + halo + 1)


def _refine_tiles(engine: Callable[[np.ndarray], dict], x: np.ndarray, y: np.ndarray, stride: int, *, tile: int,
                  halo: int, sink: Callable, skip: Callable[[tuple[int, int]], bool] = lambda key: False,
                  **options) -> None:
    """:func:`_refine` tile by tile: each tile's window (the tile plus ``halo`` cells each side) is refined
    on its own and only the tile's cells are kept, passed to ``sink(key, rows, cols, arrays, counts)``
    (``key`` the tile's (row, column) index, ``rows``/``cols`` slices of the map). Tiles for which
    ``skip(key)`` is true are not computed (already in a store)."""
    n_r, n_c = y.size, x.size
    options["sample"] = _sample((n_r, n_c), options["verify_samples"], options["seed"])
    for a, (r0, r1) in enumerate(_tile_bounds(n_r, tile)):
        for b, (c0, c1) in enumerate(_tile_bounds(n_c, tile)):
            if skip((a, b)):
                continue
            ra, rb = _window(r0, r1, n_r, halo)
            ca, cb = _window(c0, c1, n_c, halo)
            out = _refine(engine, x[ca:cb], y[ra:rb], stride=stride, origin=(ra, ca), total=(n_r, n_c), **options)
            inner = (slice(r0 - ra, r1 - ra), slice(c0 - ca, c1 - ca))
            arrays = {name: out[name][inner] for name in _RESULT_ARRAYS}
            masks = out["masks"]
            counts = {"integrated": int(arrays["integrated"].sum()), "unresolved": int(arrays["unresolved"].sum()),
                      "verified_samples": int(masks["verified"][inner].sum()),
                      "random_samples": int(masks["sampled"][inner].sum()),
                      "verification_disagreements": int(masks["disagreed"][inner].sum()),
                      "undecided_inferred": int(masks["undecided_inferred"][inner].sum()),
                      "verification_rounds": out["info"]["verification_rounds"]}
            del out, masks
            sink((a, b), slice(r0, r1), slice(c0, c1), arrays, counts)


_RESULT_ARRAYS = ("labels", "times", "status", "n_steps", "n_rhs", "integrated", "unresolved")
_RESULT_DTYPES = {"labels": np.int8, "times": np.float32, "status": np.int8, "n_steps": np.int32, "n_rhs": np.int32,
                  "integrated": np.bool_, "unresolved": np.bool_}
RESULT_BYTES_PER_CELL = 16
"""Memory of an adaptive map per cell: int8 labels and status, float32 times, int32 work counters, two masks."""
WINDOW_BYTES_PER_CELL = 100
"""Working memory of the refinement per cell of a tile's window (W1 at 16384²: a 6.1 GiB peak for the 4.3 GB
map and 4609² windows, writing a Zarr store)."""
DEFAULT_TILE = 4096
"""Cells per tile side: maps up to 4096² are refined whole, larger ones tile by tile."""
HALO_BLOCKS = 4
"""Default halo: this many coarse strides each side of a tile (refinement reaches less than 3; see the docs)."""
ADAPTIVE_INFO = ("coarse", "tile", "halo", "integrated_fraction", "verified_samples", "random_samples",
                 "verification_disagreements", "verification_rounds", "unresolved", "undecided_inferred",
                 "miss_share_95")
"""The keys adaptive_basin adds to ``info`` (kept by save and load)."""


SAMPLE_BYTES = 24
"""Working memory per cell of the random verification sample (its sorted int64 indices and the draw's own)."""


def check_tiles(n: int, coarse: int, tile: Any = None, halo: Any = None, samples: int = 0) -> tuple[int, int]:
    """``(tile, halo)`` validated for an N×N map of coarse grid ``coarse`` and a verification sample of
    ``samples`` cells (one sentence otherwise)."""
    s = n // coarse
    if tile is None:
        tile = n if n <= DEFAULT_TILE else DEFAULT_TILE
    tile = integer("tile", tile, minimum=1, what=" (cells per tile side)")
    if tile % s and tile < n:
        raise ValueError(f"`tile` = {tile} must be a multiple of the coarse stride {s} (grid {n} / coarse {coarse}), "
                         f"e.g. {max(s, tile // s * s)}.")
    tile = min(tile, n)
    halo = HALO_BLOCKS * s if halo is None else integer("halo", halo, minimum=0, what=" (cells each side of a tile)")
    if halo % s:
        raise ValueError(f"`halo` = {halo} must be a multiple of the coarse stride {s}, e.g. {HALO_BLOCKS * s}.")
    window = min(n, tile + 2 * halo + 1)
    need = n * n * RESULT_BYTES_PER_CELL + window * window * WINDOW_BYTES_PER_CELL
    sample_bytes = SAMPLE_BYTES * min(samples, n * n)
    if need + sample_bytes > MAX_MEMORY and need <= MAX_MEMORY:
        raise ValueError(f"`verify_samples` = {samples} would need about {sample_bytes / 1024**3:.1f} GiB next to the "
                         f"{need / 1024**3:.1f} GiB of the map and its tile window, more than the "
                         f"{MAX_MEMORY / 1024**3:.0f} GiB allowed; give fewer `verify_samples`.")
    if need > MAX_MEMORY:
        raise ValueError(f"`grid` = {n} would need about {need / 1024**3:.1f} GiB (the map at {RESULT_BYTES_PER_CELL} "
                         f"bytes per cell and a {window}² tile window), more than the {MAX_MEMORY / 1024**3:.0f} GiB "
                         f"allowed; use a smaller grid"
                         + (" or `tile`." if n * n * RESULT_BYTES_PER_CELL <= MAX_MEMORY else
                            " (the map alone exceeds it, whatever the tiles)."))
    return tile, halo


def adaptive_basin(
    params: HerdingParams | None = None,
    case: str = "follower",
    *,
    grid: int = 1024,
    coarse: int | None = None,
    kappa: float | None = None,
    psi0: float = 0.0,
    extent: tuple[float, float, float, float] | None = None,
    t_final: float = DEFAULT_T_FINAL,
    rtol: float = DEFAULT_RTOL,
    atol: float = DEFAULT_ATOL,
    settle_tol: float | None = None,
    collision_distance: float | None = None,
    workers: int | None = None,
    verify_samples: int = 2000,
    seed: int = 0,
    max_rounds: int = 50,
    time_jump: float | None = 1.0,
    tile: int | None = None,
    halo: int | None = None,
    store=None,
    resume: bool = False,
    progress: Progress = None,
) -> AdaptiveBasinResult:
    """The basin map of :func:`herdkit.basin` on an N×N grid, integrating mostly near the boundary.

    Same arguments and cell centres as :func:`herdkit.basin`, plus:

    Parameters
    ----------
    grid : int
        N, a power-of-two multiple (≥ 2) of ``coarse``.
    coarse : int, optional
        The coarse grid the refinement starts from (its lattice is a subsample of the
        final cell centres); default: N halved while even, ≥ 128 and the stride N / coarse
        stays ≤ 64 (for N a power of two: 64 cells up to N = 4096, 128 at 8192, a stride of 64
        beyond; N = 6000 gives 375).
    verify_samples : int
        The random verification sample: this many cells of the map (every cell when it
        asks for more), drawn without replacement (seeded by ``seed``, the same cells
        whatever the tiling); those that were inferred are integrated
        (``info["random_samples"]`` counts them). Its indices count in the memory bound.
    seed : int
        Seed of that sample.
    max_rounds : int
        Bound on the verification rounds; cells still pending are *unresolved*.
    time_jump : float or None
        A block is also integrated when its corners' decision times (convergence, escape
        or collision time) differ by more than this: the time jumps across a basin
        filament thinner than the block (the spiral arms of the follower map), which the
        corner labels miss. None: labels only.
    tile : int, optional
        Refine the map in tiles of tile × tile cells (a multiple of the coarse stride),
        each with ``halo`` extra cells each side, to bound memory; default: the whole map
        up to N = 4096, tiles of 4096 beyond.
    halo : int, optional
        Cells each side of a tile refined with it and then dropped (a multiple of the
        coarse stride; default 4 strides), so that the refinement rule reaches a tile's cells as in
        the whole map (a chain of verification rounds can reach further: see the large-maps guide).
    store : path ending in .zarr, optional
        Write the map tile by tile into this Zarr store (see
        :mod:`herdkit.roa.zarrstore`); an interrupted run leaves an unfinished store that
        ``resume`` continues.
    resume : bool
        Continue ``store``: tiles already in it whose checksums verify are read back, the
        others (missing or altered) computed. Refused if it was made with other arguments.

    Returns
    -------
    AdaptiveBasinResult
        A BasinResult with int8 labels, float32 times, int32 work counters, ``integrated``
        and ``unresolved`` (bool N×N); ``info`` holds ``integrated_fraction``,
        ``verified_samples``, ``random_samples``, ``verification_disagreements``,
        ``unresolved``, ``undecided_inferred``, ``miss_share_95``, ``coarse``, ``tile``,
        ``halo`` and ``seed``.

    Examples
    --------
    >>> import herdkit as hk
    >>> p = hk.HerdingParams(k=1, omega=1, R=2, k1=0.0)
    >>> res = hk.adaptive_basin(p, "circle", grid=32, coarse=8, t_final=60)
    >>> res.labels.shape, res.info["unresolved"]
    ((32, 32), 0)
    >>> bool((res.labels == hk.basin(p, "circle", grid=32, t_final=60).labels).all())
    True
    """
    params = HerdingParams() if params is None else params
    n, c = check_adaptive_grid(grid, coarse)
    # the grid is checked here (tiles and compact arrays, not the brute-force map's memory); a 2×2 stand-in
    # lets check_basin_arguments check everything else
    _, ext, t_final, rtol, atol, kappa, psi0, tol = check_basin_arguments(
        params, case, kappa=kappa, psi0=psi0, grid=2, extent=extent, t_final=t_final, rtol=rtol, atol=atol,
        settle_tol=settle_tol, collision_distance=collision_distance, workers=workers, progress=progress)
    verify_samples = integer("verify_samples", verify_samples, minimum=0)
    tile, halo = check_tiles(n, c, tile, halo, verify_samples)
    max_rounds = integer("max_rounds", max_rounds, minimum=1)
    seed = integer("seed", seed, minimum=0)
    if time_jump is not None:
        time_jump = positive("time_jump", time_jump)
    delta = check_collision_distance(params, collision_distance)
    x, y = cell_centres(ext, n)
    common = dict(t_final=t_final, rtol=rtol, atol=atol, settle_tol=tol, collision_distance=delta)
    t0 = time.perf_counter()
    writer = None
    if store is not None:
        from .zarrstore import ZarrMapWriter

        model = params.to_dict() if isinstance(params, HerdingParams) else None
        spec = {"result": "adaptive", "params": model, "model": as_model(params).to_dict(), "case": case,
                "kappa": kappa, "psi0": psi0, "grid": n, "coarse": c, "extent": list(ext), "t_final": t_final,
                "rtol": float(rtol), "atol": float(atol), "settle_tol": tol, "collision_distance": delta,
                "verify_samples": verify_samples, "seed": seed, "max_rounds": max_rounds, "time_jump": time_jump,
                "tile": tile, "halo": halo}
        writer = ZarrMapWriter.open(store, spec=spec, x=x, y=y, chunk=tile, names=_RESULT_ARRAYS, resume=resume)
    elif resume:
        raise ValueError("`resume` needs a `store` to resume from.")
    # the setup needs the grid only for its largest radius (at a corner) and its first cell
    setup = basin_setup(params, case, kappa=kappa, psi0=psi0, x=x[[0, -1]], y=y[[0, -1]], common=common)
    from ..engine.batch import available_workers

    out = {name: np.empty((n, n), dtype=_RESULT_DTYPES[name]) for name in _RESULT_ARRAYS}
    totals = {"integrated": 0, "unresolved": 0, "verified_samples": 0, "random_samples": 0,
              "verification_disagreements": 0, "undecided_inferred": 0, "verification_rounds": 0}
    reused = [0]

    def add(counts):
        for k in totals:
            totals[k] = max(totals[k], counts[k]) if k == "verification_rounds" else totals[k] + counts[k]

    def sink(key, rows, cols, arrays, counts):
        for name in _RESULT_ARRAYS:
            out[name][rows, cols] = arrays[name]
        add(counts)
        if writer is not None:
            writer.write(key, arrays, counts)

    def skip(key):
        if writer is None:
            return False
        rec = writer.done(key)
        if rec is None:
            return False
        (r0, r1), (c0, c1) = _tile_bounds(n, tile)[key[0]], _tile_bounds(n, tile)[key[1]]
        arrays = writer.read(key, (r1 - r0, c1 - c0))
        for name in _RESULT_ARRAYS:
            out[name][r0:r1, c0:c1] = arrays[name]
        add(rec["counts"])
        reused[0] += 1
        return True

    state: dict[str, Any] = {"targets": None}
    with reporter(progress, total=n * n, unit="traj", desc=f"herdkit adaptive basin ({case})") as bar:
        def engine(pts: np.ndarray) -> dict:
            res = label_points(params, case, setup, pts, dict(common, workers=workers, progress=bar.update))
            state["targets"] = res.targets
            return dict(labels=res.labels, times=res.times, status=res.status, n_steps=res.n_steps, n_rhs=res.n_rhs)

        _refine_tiles(engine, x, y, n // c, tile=tile, halo=halo, sink=sink, skip=skip,
                      verify_samples=verify_samples, seed=seed, max_rounds=max_rounds, time_jump=time_jump)
    seconds = time.perf_counter() - t0
    if case == "farthest" or state["targets"] is None:
        eq_dicts = setup["equilibria"]
    else:
        eq_dicts = [t.to_dict() for t in state["targets"]]
    info: dict[str, Any] = {"settle_tol": tol, "collision_distance": delta,
                            "workers": workers or available_workers(), **setup["info"], "coarse": int(c),
                            "tile": int(tile), "halo": int(halo), "seed": seed,
                            "integrated_fraction": totals["integrated"] / (n * n),
                            **{k: int(v) for k, v in totals.items() if k != "integrated"},
                            "miss_share_95": (3.0 / totals["random_samples"]) if totals["random_samples"] else 1.0}
    if writer is not None:
        info["store"] = str(writer.path)
        info["tiles_reused"] = reused[0]
    notes = [setup["basin_note"]] if setup["basin_note"] else []
    if info["unresolved"]:
        notes.append(f"{info['unresolved']} cells were still unresolved after {info['verification_rounds']} "
                     f"verification rounds and are labelled undecided (raise max_rounds or use hk.basin)")
    if notes:
        info["basin_note"] = "; ".join(notes)
    result = AdaptiveBasinResult(
        case=case, params=params, kappa=kappa, psi0=psi0, extent=ext, x=x, y=y,
        labels=out["labels"], times=out["times"], status=out["status"], n_steps=out["n_steps"],
        n_rhs=out["n_rhs"], equilibria=eq_dicts, basin_label=setup["basin_label"], t_final=t_final,
        rtol=float(rtol), atol=float(atol), seconds=seconds, info=info,
        integrated=out["integrated"], unresolved=out["unresolved"],
    )
    if writer is not None:
        from .zarrstore import _metadata

        writer.finish(_metadata(result, None))
    return result


def _sample(total: tuple[int, int], verify_samples: int, seed: int) -> np.ndarray:
    """The random verification sample: ``verify_samples`` cells of the whole map (flat indices, sorted),
    drawn without replacement with ``seed``. Drawn once for the map, so every tile checks exactly the
    drawn cells that fall in it, whatever the tiling."""
    cells = int(total[0]) * int(total[1])
    return np.sort(np.random.default_rng(seed).choice(cells, size=min(verify_samples, cells), replace=False))


def _refine(engine: Callable[[np.ndarray], dict], x: np.ndarray, y: np.ndarray, coarse: int | None = None, *,
            verify_samples: int, seed: int, max_rounds: int, time_jump: float | None, band: int = 1,
            stride: int | None = None, origin: tuple[int, int] = (0, 0), total: tuple[int, int] | None = None,
            sample: np.ndarray | None = None) -> dict:
    """The algorithm of the module docstring on the cell centres x (columns), y (rows).

    ``engine(pts)`` labels an (m, 2) array of starts and returns a dict of (m,) arrays
    labels, times, status, n_steps, n_rhs. Internal hook: the tests give a labelling
    function of a known geometry here.

    A window of a larger map (the tiles of :func:`_refine_tiles`): ``stride`` is the coarse
    lattice's stride, ``origin`` the global (row, column) of the window's first cell and ``total``
    the map's (rows, columns); the window must start on the coarse lattice and end on it or at the
    map's last cell, so its lattices are the map's. ``sample``: the map's random sample
    (:func:`_sample`, flat indices into the map); default drawn here from ``verify_samples`` and ``seed``.
    """
    shape = (y.size, x.size)
    total = shape if total is None else total
    s = x.size // coarse if stride is None else int(stride)
    labels = np.full(shape, UNDECIDED, dtype=np.int8)
    times = np.full(shape, np.nan, dtype=np.float32)  # the result's dtype (tguess keeps float64)
    status = np.full(shape, INFERRED, dtype=np.int8)
    n_steps = np.zeros(shape, dtype=np.int32)
    n_rhs = np.zeros(shape, dtype=np.int32)
    integrated = np.zeros(shape, dtype=bool)
    tguess = np.zeros(shape) if time_jump is not None else None  # decision times, interpolated where inferred
    known = np.zeros(shape, dtype=bool)
    # the stride of the lattice whose block each inferred cell was inferred from (see _block)
    level = np.zeros(shape, dtype=np.int32)

    def integrate(mask: np.ndarray) -> np.ndarray:
        """Integrate the cells of ``mask`` not integrated yet; returns the (rows, cols) done."""
        ii, jj = np.nonzero(mask & ~integrated)
        if ii.size:
            res = engine(np.stack([x[jj], y[ii]], axis=-1))
            lab = np.asarray(res["labels"])
            if lab.size and (lab.max() > np.iinfo(np.int8).max):
                raise ValueError("more than 127 targets: the adaptive map stores labels as int8.")
            labels[ii, jj] = lab
            times[ii, jj] = res["times"]
            status[ii, jj] = res["status"]
            n_steps[ii, jj] = res["n_steps"]
            n_rhs[ii, jj] = res["n_rhs"]
            integrated[ii, jj] = True
            if known is not None:
                known[ii, jj] = True
            if tguess is not None:
                tguess[ii, jj] = res["times"]
        return ii, jj

    lat_r, lat_c = _lattice(shape[0], s), _lattice(shape[1], s)
    m = np.zeros(shape, dtype=bool)
    m[np.ix_(lat_r, lat_c)] = True
    integrate(m)
    del m

    def enclosing(prev, lat):  # for each index of the new lattice, the enclosing indices of the previous one
        k = np.searchsorted(prev, lat, side="right") - 1
        return prev[k], prev[np.minimum(np.searchsorted(prev, lat, side="left"), prev.size - 1)]

    while s > 1:
        prev_r, prev_c = lat_r, lat_c
        s //= 2
        lat_r, lat_c = _lattice(shape[0], s), _lattice(shape[1], s)
        lo_r, hi_r = enclosing(prev_r, lat_r)
        lo_c, hi_c = enclosing(prev_c, lat_c)

        def corners(arr):  # the four corner values of each new lattice cell's block (two 1-D takes each)
            rlo, rhi = arr.take(lo_r, axis=0), arr.take(hi_r, axis=0)
            return rlo.take(lo_c, axis=1), rlo.take(hi_c, axis=1), rhi.take(lo_c, axis=1), rhi.take(hi_c, axis=1)

        c00, c01, c10, c11 = corners(labels)
        same = (c00 == c01) & (c00 == c10) & (c00 == c11)
        del c01, c10, c11
        if time_jump is not None:  # the decision time jumps across a filament thinner than the block
            # min, max and mean of the four corners, one corner at a time (one corner array alive, not four);
            # the sum in the order ((t00 + t01) + t10) + t11
            rlo, rhi = tguess.take(lo_r, axis=0), tguess.take(hi_r, axis=0)
            tmin = rlo.take(lo_c, axis=1)
            tmax, tmean = tmin.copy(), tmin.copy()
            for rows, cols in ((rlo, hi_c), (rhi, lo_c), (rhi, hi_c)):
                corner = rows.take(cols, axis=1)
                np.minimum(tmin, corner, out=tmin)
                np.maximum(tmax, corner, out=tmax)
                tmean += corner
                del corner
            del rlo, rhi
            tmean /= 4
            np.subtract(tmax, tmin, out=tmax)
            same &= tmax <= time_jump
            del tmin, tmax
        same &= ~_dilate(~same, 1)  # a block next to a block with differing corners is integrated too
        full = lat_r.size == shape[0] and lat_c.size == shape[1]  # the last level: the whole grid (masked copies)
        ix = np.ix_(lat_r, lat_c)
        new = ~known if full else ~known[ix]
        todo = np.zeros(shape, dtype=bool)
        inf = new & same
        if full:
            np.logical_and(new, ~same, out=todo)
            np.copyto(labels, c00, where=inf)
            known |= inf
            np.copyto(level, 2 * s, where=inf)
            if time_jump is not None:
                np.copyto(tguess, tmean, where=inf)
        else:
            todo[ix] = new & ~same
            for arr, val in ((labels, c00), (known, True), (level, 2 * s)) + (
                    ((tguess, tmean),) if time_jump is not None else ()):
                sub = arr[ix]
                np.copyto(sub, val, where=inf)
                arr[ix] = sub
        del c00, same, new, inf
        if time_jump is not None:
            del tmean
        integrate(todo)
        del todo
    tguess = known = None  # refinement done: free them (verification needs neither)
    undecided_inferred = ~integrated & (labels == UNDECIDED)

    # verification
    if sample is None:
        sample = _sample(total, verify_samples, seed)
    rows, cols = np.divmod(sample, total[1])
    rows, cols = rows - origin[0], cols - origin[1]
    inside = (rows >= 0) & (rows < shape[0]) & (cols >= 0) & (cols < shape[1])
    rows, cols = rows[inside], cols[inside]
    keep = ~integrated[rows, cols]  # the drawn cells that were inferred
    check = np.zeros(shape, dtype=bool)
    check[rows[keep], cols[keep]] = True
    sampled = check.copy()
    check |= ~integrated & _neighbours_differ(labels, integrated, band)
    verified = np.zeros(shape, dtype=bool)
    disagreed = np.zeros(shape, dtype=bool)
    rounds = 0
    while check.any() and rounds < max_rounds:
        rounds += 1
        ii, jj = np.nonzero(check & ~integrated)
        guessed = labels[ii, jj].copy()
        integrate(check)
        verified[ii, jj] = True
        bad = labels[ii, jj] != guessed
        disagreed[ii[bad], jj[bad]] = True
        block = np.zeros(shape, dtype=bool)
        for i, j in zip(ii[bad], jj[bad]):
            (i0, i1), (j0, j1) = _block(i, level[i, j], shape[0]), _block(j, level[i, j], shape[1])
            block[i0:i1 + 1, j0:j1 + 1] = True
        integrate(block)
        check = ~integrated & _neighbours_differ(labels, integrated, band)
    unresolved = check & ~integrated
    labels[unresolved] = UNDECIDED
    n_sample = int(sampled.sum())
    info = {
        "integrated_fraction": float(np.mean(integrated)),
        "verified_samples": int(verified.sum()),
        "random_samples": n_sample,
        "verification_disagreements": int(disagreed.sum()),
        "verification_rounds": int(rounds),
        "unresolved": int(np.sum(unresolved)),
        "undecided_inferred": int(undecided_inferred.sum()),
        "miss_share_95": (3.0 / n_sample) if n_sample else 1.0,
    }
    if stride is None:
        info = {"coarse": int(coarse), **info}
    return dict(labels=labels, times=times, status=status, n_steps=n_steps, n_rhs=n_rhs, integrated=integrated,
                unresolved=unresolved, info=info, masks=dict(sampled=sampled, verified=verified, disagreed=disagreed,
                                                             undecided_inferred=undecided_inferred))
