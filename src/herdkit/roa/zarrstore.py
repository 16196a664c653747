"""Basin maps as Zarr stores: chunked, compressed, checksummed, resumable, opened by xarray as labelled arrays.

Layout of ``MAP.zarr`` (Zarr format 3, one folder)::

    zarr.json                  root group; attributes ``herdkit`` (what the map is: kind, model,
                               parameters, herdkit version, seed, command, spec hash, ``complete``)
                               and ``herdkit_chunks`` (per chunk: the SHA-256 of each array's chunk
                               bytes as stored on disk, and the chunk's counters)
    labels/                    int8 (N, N), dimensions (y, x), chunks C × C, Zstandard-compressed
    times/                     float32 (N, N), decision times (NaN where a cell was inferred); optional
    status/, n_steps/, n_rhs/  int8, int32, int32 (N, N)
                               (a brute-force map keeps its own dtypes, float64 times and int64
                               work, and its labels are read back as int32)
    integrated/, unresolved/   bool (N, N), adaptive maps only
    x/, y/                     float64 cell centres, the dimension coordinates

``xarray.open_zarr(path)`` gives a Dataset whose ``labels`` is a DataArray with coordinates
x and y (the cell centres ``xmin + (j + 1/2)(xmax - xmin)/N``).

Completion and integrity: a store is a finished map only once ``herdkit.complete`` is
true, which is written last; :func:`load_basin` refuses an incomplete store (an
interrupted run) and verifies every chunk's bytes against its recorded SHA-256 (every
chunk must have a record) and the ``herdkit`` attribute against its own SHA-256. A run
writing into a store (:func:`herdkit.adaptive_basin` with ``store``) records each chunk
after its bytes are on disk (Zarr's local store writes every key by temporary file and
rename), so after an interruption the store holds exactly the recorded chunks, and
``resume`` computes the others again, together with any recorded chunk whose bytes no
longer match their checksum. :func:`basin_zarr` does the same for the brute-force map.

``.npz`` (:meth:`herdkit.BasinResult.save`) stays the format of small maps; from
:data:`ZARR_RECOMMENDED_CELLS` cells (2048², 4.2 million) on, Zarr is recommended: it
is chunked (a map is written and resumed chunk by chunk), each chunk is verified, and
xarray and dask read parts of it without loading the whole map.
"""

from __future__ import annotations

import datetime as _dt
import hashlib
import json
import math
import os
import shutil
import tempfile
import warnings
from pathlib import Path
from typing import Any, Mapping

import numpy as np

from .._io import check_path_name, current_command
from .._version import __version__
from .basin import _jsonable

__all__ = ["save_basin_zarr", "load_basin", "save_basin", "basin_zarr", "ZarrMapWriter", "check_store_path", "ZARR_RECOMMENDED_CELLS",
           "DEFAULT_CHUNK", "STORE_KIND"]

STORE_KIND = "herdkit-basin-map"
FORMAT_VERSION = 1
DEFAULT_CHUNK = 1024
"""Cells per chunk side of a saved map (1024² cells: 1 MiB of int8 labels before compression)."""
ZARR_RECOMMENDED_CELLS = 2048 * 2048
"""From this many cells on, ``herdkit basin --out`` suggests a ``.zarr`` store over an ``.npz``."""

DTYPES = {"labels": np.int8, "times": np.float32, "status": np.int8, "n_steps": np.int32, "n_rhs": np.int32,
          "integrated": np.bool_, "unresolved": np.bool_}
MAP_ARRAYS = ("labels", "times", "status", "n_steps", "n_rhs")
ADAPTIVE_ARRAYS = ("integrated", "unresolved")


def _sha256(data: bytes) -> str:
    return hashlib.sha256(data).hexdigest()


def spec_digest(spec: Mapping[str, Any]) -> str:
    """SHA-256 of the canonical JSON of what a store computes (its arguments)."""
    return _sha256(json.dumps(_jsonable(spec), sort_keys=True, separators=(",", ":"), allow_nan=False).encode())


def _consolidate(path: Path) -> None:
    import zarr

    with warnings.catch_warnings():  # consolidated metadata is a zarr-python extension of format 3
        warnings.simplefilter("ignore")
        zarr.consolidate_metadata(str(path))


def _is_herdkit_store(path: Path) -> bool:
    try:
        meta = json.loads((path / "zarr.json").read_text())
        return meta.get("attributes", {}).get("herdkit", {}).get("kind") == STORE_KIND
    except (OSError, ValueError, AttributeError):
        return False


def _check_store_path(path: str | os.PathLike, argument: str) -> Path:
    if not isinstance(path, (str, os.PathLike)):
        raise TypeError(f"`{argument}` must be a path ending in .zarr (a Zarr store folder), got {type(path).__name__}.")
    p = check_path_name(path, argument=argument)
    if p.suffix.lower() != ".zarr":
        raise ValueError(f"`{argument}` must end in .zarr (a Zarr store folder), got {str(p)!r}.")
    parent = p.parent if str(p.parent) else Path(".")
    if not parent.is_dir():
        raise ValueError(f"`{argument}`: folder {str(parent)!r} does not exist; create it or choose another path.")
    if p.exists() and not p.is_dir():
        raise ValueError(f"`{argument}` {str(p)!r} is a file, not a Zarr store folder; choose another path.")
    return p


def check_store_path(path: str | os.PathLike, *, argument: str, resume: bool = False, replace: bool = False) -> Path:
    """Check before any work that ``path`` can become a map store (suffix, folder, writable; an existing
    folder must be a herdkit map: replaced with ``replace``, continued with ``resume``)."""
    p = _check_store_path(path, argument)
    parent = p.parent if str(p.parent) else Path(".")
    try:
        fd, tmp = tempfile.mkstemp(dir=parent, prefix=".herdkit-check-")
        os.close(fd)
        os.unlink(tmp)
    except OSError as exc:
        raise ValueError(f"`{argument}`: cannot write in folder {str(parent)!r} ({exc.strerror}); choose a writable "
                         f"path.") from None
    if p.exists() and any(p.iterdir()):
        if not _is_herdkit_store(p):
            raise ValueError(f"`{argument}` {str(p)!r} is a folder that holds no herdkit basin map; choose a new "
                             f"path ending in .zarr.")
        if not (replace or resume):
            raise ValueError(f"`{argument}` {str(p)!r} already holds a herdkit basin map; pass --resume to continue "
                             f"or check it, or choose another path.")
    return p


class ZarrMapWriter:
    """A basin map written chunk by chunk into a Zarr store (resumable; see the module docstring).

    Use :meth:`open`, then :meth:`done` / :meth:`write` per chunk, then :meth:`finish`.
    Chunk ``(a, b)`` covers rows ``a·C … (a+1)·C`` and columns ``b·C … (b+1)·C``.
    """

    def __init__(self, path: Path, group, chunk: int, names: tuple[str, ...]):
        self.path, self.group, self.chunk, self.names = path, group, chunk, names

    @classmethod
    def open(cls, path: str | os.PathLike, *, spec: Mapping[str, Any], x: np.ndarray, y: np.ndarray, chunk: int,
             names: tuple[str, ...], resume: bool = False, argument: str = "store",
             dtypes: Mapping[str, Any] | None = None) -> "ZarrMapWriter":
        """Create the store, or reopen it to resume (refused, store untouched, if it was made for another map).

        ``dtypes``: the stored dtype of each array (default :data:`DTYPES`, the adaptive map's)."""
        import zarr

        p = _check_store_path(path, argument)
        digest = spec_digest({**spec, "herdkit_version": __version__})  # another version's chunks are not reused
        if p.exists() and any(p.iterdir()):
            if not _is_herdkit_store(p):
                raise ValueError(f"`{argument}` {str(p)!r} is a folder that holds no herdkit basin map; choose a new "
                                 f"path ending in .zarr.")
            group = zarr.open_group(str(p), mode="r+")
            meta = dict(group.attrs["herdkit"])
            if meta.get("hash") != digest:
                old = meta.get("spec", {})
                diff = sorted(k for k in set(old) | set(spec) if _jsonable(old.get(k)) != _jsonable(spec.get(k)))
                if meta.get("version") != __version__:
                    diff.append(f"herdkit version ({meta.get('version')} there, {__version__} here)")
                raise ValueError(f"`{argument}` {str(p)!r} holds another map (it differs in {', '.join(diff) or 'its specification'}); "
                                 f"resuming needs the same arguments, so rerun with those or choose another path "
                                 f"(the store was left untouched).")
            if not resume:
                state = "a complete map" if meta.get("complete") else (
                    f"{len(group.attrs.get('herdkit_chunks', {}))} finished chunks of this map")
                raise ValueError(f"`{argument}` {str(p)!r} already holds {state}; pass resume (--resume) to continue "
                                 f"or check it, or choose another path.")
            return cls(p, group, int(meta["chunk"]), tuple(meta["arrays"]))
        n_r, n_c = y.size, x.size
        group = zarr.open_group(str(p), mode="w", zarr_format=3)
        dtypes = {**DTYPES, **(dtypes or {})}
        for name in names:
            group.create_array(name, shape=(n_r, n_c), chunks=(chunk, chunk), dtype=dtypes[name],
                               dimension_names=["y", "x"], fill_value=np.zeros((), dtypes[name]).item(),
                               config={"write_empty_chunks": True})
        for name, values in (("x", x), ("y", y)):
            arr = group.create_array(name, shape=values.shape, chunks=values.shape, dtype=np.float64,
                                     dimension_names=[name])
            arr[:] = values
            arr.attrs["description"] = f"cell centres ({name})"
        group.attrs["herdkit"] = _jsonable({
            "kind": STORE_KIND, "format_version": FORMAT_VERSION, "version": __version__, "hash": digest,
            "spec": dict(spec), "chunk": chunk, "arrays": list(names), "complete": False,
            "created": _dt.datetime.now(_dt.timezone.utc).isoformat(timespec="seconds"), "command": current_command(),
        })
        group.attrs["herdkit_chunks"] = {}
        return cls(p, group, chunk, tuple(names))

    # ------------------------------------------------------------------ chunks
    def chunk_file(self, name: str, key: tuple[int, ...]) -> Path:
        return self.path / name / "c" / Path(*map(str, key))

    def _digest(self, name: str, key: tuple[int, ...]) -> str | None:
        try:
            return _sha256(self.chunk_file(name, key).read_bytes())
        except OSError:
            return None

    def records(self) -> dict:
        return dict(self.group.attrs.get("herdkit_chunks", {}))

    def done(self, key: tuple[int, int]) -> dict | None:
        """The record of chunk ``key`` if it is written and every array's bytes match their checksum, else None."""
        rec = self.records().get(f"{key[0]}.{key[1]}")
        if not rec:
            return None
        for name in self.names:
            if self._digest(name, key) != rec["sha256"].get(name):
                return None
        return rec

    def corrupt(self) -> list[str]:
        """Chunks (``"a.b"`` or an array name) whose bytes do not match their recorded SHA-256, or that have no
        record (a chunk without one would read back as the fill value, label 0)."""
        bad = []
        n_r, n_c = self.group[self.names[0]].shape
        records = self.records()
        bad += [f"{a}.{b}" for a in range(-(-n_r // self.chunk)) for b in range(-(-n_c // self.chunk))
                if f"{a}.{b}" not in records]
        for k, rec in records.items():
            key = tuple(int(v) for v in k.split("."))
            if any(self._digest(name, key) != rec["sha256"].get(name) for name in self.names):
                bad.append(k)
        coords = self.group.attrs["herdkit"].get("coordinates_sha256", {})
        bad += [name for name, h in coords.items() if self._digest(name, (0,)) != h]
        return bad

    def write(self, key: tuple[int, int], arrays: Mapping[str, np.ndarray], counts: Mapping[str, Any]) -> None:
        """Write chunk ``key`` of every array, then record its checksums (the record marks it finished)."""
        a, b = key
        rows = slice(a * self.chunk, a * self.chunk + arrays["labels"].shape[0])
        cols = slice(b * self.chunk, b * self.chunk + arrays["labels"].shape[1])
        for name in self.names:
            arr = self.group[name]
            arr[rows, cols] = np.asarray(arrays[name]).astype(arr.dtype, copy=False)
        rec = {"sha256": {name: self._digest(name, key) for name in self.names}, "counts": _jsonable(dict(counts))}
        chunks = self.records()
        chunks[f"{a}.{b}"] = rec
        self.group.attrs["herdkit_chunks"] = chunks

    def read(self, key: tuple[int, int], shape: tuple[int, int]) -> dict[str, np.ndarray]:
        a, b = key
        sl = (slice(a * self.chunk, a * self.chunk + shape[0]), slice(b * self.chunk, b * self.chunk + shape[1]))
        return {name: self.group[name][sl] for name in self.names}

    def finish(self, metadata: Mapping[str, Any]) -> Path:
        """Record the map's metadata and mark the store complete (last), then consolidate its metadata."""
        meta = dict(self.group.attrs["herdkit"])
        meta.update(_jsonable(dict(metadata)))
        meta["coordinates_sha256"] = {name: self._digest(name, (0,)) for name in ("x", "y")}
        meta["complete"] = True
        meta.pop("metadata_sha256", None)
        meta["metadata_sha256"] = spec_digest(meta)  # what the map is (extent, labels' meaning, ...), checked on load
        self.group.attrs["herdkit"] = meta
        _consolidate(self.path)
        return self.path


def _metadata(result, command: str | None) -> dict:
    meta = {"result": "herdkit.AdaptiveBasinResult" if getattr(result, "integrated", None) is not None
            else "herdkit.BasinResult", **_jsonable(result.summary())}
    meta["parameters"] = meta.get("params")
    meta["seed"] = result.info.get("seed")
    meta["herdkit_version"] = __version__
    meta["command"] = command if command is not None else current_command()
    return meta


def save_basin_zarr(result, path: str | os.PathLike, *, chunk: int = DEFAULT_CHUNK, times: bool = True,
                    command: str | None = None) -> Path:
    """Write a basin map to the Zarr store ``path`` (a folder ending in ``.zarr``), atomically.

    Parameters
    ----------
    result : BasinResult or AdaptiveBasinResult
    path : path ending in .zarr
        Written into a temporary folder beside it and renamed into place once complete;
        an existing herdkit map there is replaced, any other existing folder refused.
    chunk : int
        Cells per chunk side; a value beyond the map's larger side stores the map as one chunk of that side.
    times : bool
        Store the decision times (float32); without them :func:`load_basin` gives NaN.
    command : str, optional
        The command line recorded as provenance (default: the running one).

    Returns
    -------
    pathlib.Path
    """
    from .basin import BasinResult

    if not isinstance(result, BasinResult):
        raise TypeError(f"`result` must be a BasinResult or AdaptiveBasinResult (a map of herdkit.basin or "
                        f"herdkit.adaptive_basin), got {type(result).__name__}.")
    if isinstance(chunk, bool) or not isinstance(chunk, (int, np.integer)) or chunk < 1:
        raise ValueError(f"`chunk` must be a positive integer (cells per chunk side), got {chunk!r}.")
    p = _check_store_path(path, "path")
    if p.exists() and any(p.iterdir()) and not _is_herdkit_store(p):
        raise ValueError(f"`path` {str(p)!r} is a folder that holds no herdkit basin map; choose a new path "
                         f"ending in .zarr.")
    adaptive = getattr(result, "integrated", None) is not None
    names = tuple(n for n in MAP_ARRAYS if times or n != "times") + (ADAPTIVE_ARRAYS if adaptive else ())
    n_r, n_c = result.labels.shape
    chunk = min(int(chunk), max(n_r, n_c, 1))  # one chunk holds the whole map (a larger one only pads it)
    lo, hi = (int(result.labels.min()), int(result.labels.max())) if result.labels.size else (0, 0)
    if lo < -128 or hi > 127:
        raise ValueError(f"`result` has labels from {lo} to {hi}; a Zarr map stores labels as int8 (-128..127).")
    # labels on disk as int8; every other array in its own dtype, and each read back as it was
    dtypes = {name: np.int8 if name == "labels" else getattr(result, name).dtype for name in names}
    meta = dict(_metadata(result, command), dtypes={name: getattr(result, name).dtype.str for name in names})
    tmp = Path(tempfile.mkdtemp(dir=p.parent if str(p.parent) else ".", prefix=f".{p.name}.", suffix=".tmp"))
    try:
        target = tmp / "map.zarr"
        writer = ZarrMapWriter.open(target, spec={"saved": True}, x=result.x, y=result.y, chunk=int(chunk),
                                    names=names, dtypes=dtypes)
        for a in range(0, -(-n_r // chunk)):
            for b in range(0, -(-n_c // chunk)):
                sl = (slice(a * chunk, (a + 1) * chunk), slice(b * chunk, (b + 1) * chunk))
                writer.write((a, b), {name: getattr(result, name)[sl] for name in names}, {})
        writer.finish(meta)
        if p.exists():  # the previous map moves aside and comes back if the new one cannot take its place
            old = Path(tempfile.mkdtemp(dir=tmp, prefix="old-")) / "map.zarr"
            os.replace(p, old)
            try:
                os.replace(target, p)
            except BaseException:
                os.replace(old, p)
                raise
        else:
            os.replace(target, p)
    finally:
        shutil.rmtree(tmp, ignore_errors=True)
    return p


def save_basin(result, path: str | os.PathLike, *, command: str | None = None) -> Path:
    """Save by suffix: ``.zarr`` → :func:`save_basin_zarr`, ``.npz`` → the result's own ``save`` (+ JSON sidecar)."""
    if Path(path).suffix.lower() == ".zarr":
        return save_basin_zarr(result, path, command=command)
    return result.save(path, command=command)


def _result_from(meta: Mapping[str, Any], arrays: Mapping[str, np.ndarray]):
    """A BasinResult (AdaptiveBasinResult with masks) from stored metadata and arrays."""
    from ..model import Model
    from ..params import HerdingParams
    from .adaptive import ADAPTIVE_INFO, AdaptiveBasinResult
    from .basin import BasinResult, _paper_or_model

    info = {k: meta[k] for k in ("settle_tol", "collision_distance", "leader_settle_time", "workers", "basin_note",
                                 "seed", *ADAPTIVE_INFO) if meta.get(k) is not None}
    label = meta.get("basin_label")
    label = None if label is None or int(label) < 0 else int(label)
    adaptive = "integrated" in arrays
    extra = {"integrated": arrays["integrated"], "unresolved": arrays["unresolved"]} if adaptive else {}
    shape = arrays["labels"].shape
    times = arrays["times"] if "times" in arrays else np.full(shape, np.nan, dtype=np.float32)
    return (AdaptiveBasinResult if adaptive else BasinResult)(
        case=meta["case"],
        params=(HerdingParams.from_dict(meta["params"]) if meta.get("params")
                else _paper_or_model(Model.from_dict(meta["model"]))),
        kappa=meta["kappa"], psi0=meta["psi0"], extent=tuple(meta["extent"]),
        x=np.asarray(arrays["x"]), y=np.asarray(arrays["y"]), labels=arrays["labels"], times=times,
        status=arrays["status"], n_steps=arrays["n_steps"], n_rhs=arrays["n_rhs"], equilibria=meta["equilibria"],
        basin_label=label, t_final=float(meta["t_final"]), rtol=float(meta["rtol"]), atol=float(meta["atol"]),
        seconds=float(meta["seconds"]) if meta.get("seconds") is not None else math.nan, info=info, **extra)


def load_basin(path: str | os.PathLike, *, verify: bool = True):
    """Load a basin map saved as ``.npz`` (+ sidecar) or as a Zarr store (``.zarr``), masks included.

    A Zarr store must be complete (an interrupted run's store is refused with how to resume
    it) and, with ``verify``, every chunk's bytes must match their recorded SHA-256
    (ValueError naming the damaged chunks otherwise). An ``.npz`` of an adaptive map gives an
    :class:`herdkit.AdaptiveBasinResult` with its ``integrated`` and ``unresolved`` masks.
    """
    if not isinstance(path, (str, os.PathLike)):
        raise TypeError(f"`path` must be a file name ending in .npz or .zarr, got {type(path).__name__}.")
    p = Path(path)
    if p.suffix.lower() not in (".npz", ".zarr"):
        raise ValueError(f"`path` must end in .npz or .zarr (a saved basin map), got {str(p)!r}.")
    if p.suffix.lower() != ".zarr":
        from .._io import load_npz_with_sidecar

        arrays, meta = load_npz_with_sidecar(p)
        if meta.get("kind") != "herdkit.BasinResult":
            raise ValueError(f"{str(p)!r} does not hold a herdkit basin map.")
        return _result_from(meta, arrays)
    import zarr

    if not p.is_dir() or not _is_herdkit_store(p):
        raise ValueError(f"`path` {str(p)!r} is not a herdkit basin map store (no herdkit metadata in zarr.json).")
    group = zarr.open_group(str(p), mode="r")
    meta = dict(group.attrs["herdkit"])
    if not meta.get("complete"):
        raise ValueError(f"`path` {str(p)!r} is an unfinished map ({len(group.attrs.get('herdkit_chunks', {}))} "
                         f"chunks written): rerun the command that made it with resume (--resume) to finish it.")
    if verify:
        recorded = meta.get("metadata_sha256")
        if recorded is not None and recorded != spec_digest({k: v for k, v in meta.items() if k != "metadata_sha256"}):
            raise ValueError(f"`path` {str(p)!r}: its herdkit metadata (zarr.json) does not match its SHA-256 "
                             f"checksum (altered on disk); recompute the map or save it again.")
        bad = ZarrMapWriter(p, group, int(meta["chunk"]), tuple(meta["arrays"])).corrupt()
        if bad:
            raise ValueError(f"`path` {str(p)!r}: chunk(s) {', '.join(bad[:8])} do not match their SHA-256 checksum "
                             f"or have none (altered on disk); rerun with resume (--resume) to recompute them.")
    # the arrays' own metadata is not checksummed: their shape must be the map's (the cell centres and its grid)
    grid = meta.get("grid")
    expected = (group["y"].shape[0], group["x"].shape[0])
    shapes = {name: tuple(group[name].shape) for name in meta["arrays"]}
    if any(shape != expected for shape in shapes.values()) or (grid is not None and expected != (int(grid),) * 2):
        raise ValueError(f"`path` {str(p)!r}: its arrays' shapes {sorted(set(shapes.values()))} do not match its "
                         f"{expected[0]} x {expected[1]} cell centres (grid {grid}); the store was altered, "
                         f"recompute the map.")
    dtypes = meta.get("dtypes") or {}
    # and their dtypes the ones written (labels int8 on disk; e.g. uint8 would read undecided −1 as label 255)
    stored = {name: np.dtype(np.int8 if name == "labels" else dtypes.get(name, DTYPES[name])) for name in shapes}
    wrong = [name for name in shapes if group[name].dtype != stored[name]]
    if wrong:
        raise ValueError(f"`path` {str(p)!r}: array(s) {', '.join(wrong)} have dtype "
                         f"{', '.join(str(group[n].dtype) for n in wrong)}, not the "
                         f"{', '.join(str(stored[n]) for n in wrong)} written; the store was altered, recompute the map.")
    arrays = {name: group[name][...] for name in (*meta["arrays"], "x", "y")}
    arrays = {name: a.astype(np.dtype(dtypes[name]), copy=False) if name in dtypes else a for name, a in arrays.items()}
    return _result_from(meta, arrays)


def basin_zarr(params, case: str = "follower", *, store: str | os.PathLike, resume: bool = False,
               tile: int = DEFAULT_CHUNK, kappa: float | None = None, psi0: float = 0.0, grid: int = 201,
               extent: tuple[float, float, float, float] | None = None, t_final: float = 100.0,
               rtol: float = 1e-8, atol: float = 1e-10, settle_tol: float | None = None,
               collision_distance: float | None = None, workers: int | None = None, progress=None):
    """:func:`herdkit.basin` tile by tile into the Zarr store ``store``, resumable.

    The same arguments as :func:`herdkit.basin` (the same cells, the same computation per
    cell, so the same map), plus ``store`` (a path ending in ``.zarr``), ``resume`` (continue
    an interrupted store: tiles whose checksums verify are read back, the others computed)
    and ``tile`` (cells per tile side, one chunk per tile). Returns the BasinResult.
    """
    import time

    from .._progress import reporter
    from ..engine.batch import available_workers
    from ..model import as_model
    from ..params import HerdingParams, check_collision_distance
    from .basin import BasinResult, basin_setup, cell_centres, check_basin_arguments, label_points

    params = HerdingParams() if params is None else params
    n, ext, t_final, rtol, atol, kappa, psi0, tol = check_basin_arguments(
        params, case, kappa=kappa, psi0=psi0, grid=grid, extent=extent, t_final=t_final, rtol=rtol, atol=atol,
        settle_tol=settle_tol, collision_distance=collision_distance, workers=workers, progress=progress)
    if isinstance(tile, bool) or not isinstance(tile, (int, np.integer)) or tile < 1:
        raise ValueError(f"`tile` must be a positive integer (cells per tile side), got {tile!r}.")
    tile = min(int(tile), n)
    delta = check_collision_distance(params, collision_distance)
    x, y = cell_centres(ext, n)
    common = dict(t_final=t_final, rtol=rtol, atol=atol, settle_tol=tol, collision_distance=delta)
    names = MAP_ARRAYS
    dtypes = {"labels": np.int8, "times": np.float64, "status": np.int8, "n_steps": np.int64, "n_rhs": np.int64}
    spec = {"result": "brute force", "params": params.to_dict() if isinstance(params, HerdingParams) else None,
            "model": as_model(params).to_dict(), "case": case, "kappa": kappa, "psi0": psi0, "grid": n,
            "extent": list(ext), "t_final": t_final, "rtol": float(rtol), "atol": float(atol), "settle_tol": tol,
            "collision_distance": delta, "tile": tile}
    writer = ZarrMapWriter.open(store, spec=spec, x=x, y=y, chunk=tile, names=names, resume=resume, dtypes=dtypes)
    t0 = time.perf_counter()
    setup = basin_setup(params, case, kappa=kappa, psi0=psi0, x=x[[0, -1]], y=y[[0, -1]], common=common)
    out = {name: np.empty((n, n), dtype=np.int32 if name == "labels" else dtypes[name]) for name in names}
    targets, reused = None, 0
    with reporter(progress, total=n * n, unit="traj", desc=f"herdkit basin ({case})") as bar:
        for a, r0 in enumerate(range(0, n, tile)):
            for b, c0 in enumerate(range(0, n, tile)):
                r1, c1 = min(n, r0 + tile), min(n, c0 + tile)
                if writer.done((a, b)) is not None:
                    arrays = writer.read((a, b), (r1 - r0, c1 - c0))
                    reused += 1
                    bar.update((r1 - r0) * (c1 - c0))
                else:
                    X, Y = np.meshgrid(x[c0:c1], y[r0:r1])
                    res = label_points(params, case, setup, np.stack([X.ravel(), Y.ravel()], axis=-1),
                                       dict(common, workers=workers, progress=bar.update))
                    targets = res.targets
                    arrays = {name: getattr(res, name).reshape(r1 - r0, c1 - c0) for name in names}
                    writer.write((a, b), arrays, {})
                for name in names:
                    out[name][r0:r1, c0:c1] = arrays[name]
    if case == "farthest":
        eq_dicts = setup["equilibria"]
    elif targets is not None:
        eq_dicts = [t.to_dict() for t in targets]
    else:  # every tile reused: the targets as the setup certified them
        eq_dicts = setup["equilibria"]
    info: dict[str, Any] = {"settle_tol": tol, "collision_distance": delta, "workers": workers or available_workers(),
                            **setup["info"], "tile": tile, "store": str(writer.path), "tiles_reused": reused}
    if setup["basin_note"]:
        info["basin_note"] = setup["basin_note"]
    result = BasinResult(case=case, params=params, kappa=kappa, psi0=psi0, extent=ext, x=x, y=y, **out,
                         equilibria=eq_dicts, basin_label=setup["basin_label"], t_final=t_final, rtol=float(rtol),
                         atol=float(atol), seconds=time.perf_counter() - t0, info=info)
    writer.finish(dict(_metadata(result, None), dtypes={name: out[name].dtype.str for name in names}))
    return result
