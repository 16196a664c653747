"""A chunked, resumable result store: a folder with ``manifest.json`` and one ``.npz`` per chunk.

Layout::

    STORE/
      manifest.json          what is being computed (job kind, spec and its hash,
                             chunk layout, herdkit version, command)
      checksums/c000012.sha256
                             the checksum record of chunk 12 (one line: its SHA-256)
      chunks/c000012.npz     one finished chunk, written atomically (temporary + rename)

A chunk file exists only once its chunk is complete, so after an interruption (Ctrl-C,
a killed worker or client) the store holds exactly the finished chunks and a rerun
computes the rest. Opening a store that was made for something else is refused before
anything is written.

Integrity: a chunk's checksum (:func:`chunk_checksum`: SHA-256 over the names, dtypes,
shapes and bytes of its arrays, its store hash and chunk index included) is embedded in
the chunk and kept in its own record file. The record is written (atomically) *before*
the chunk, so the chunk's rename stays the one moment a chunk becomes finished: a crash
in between leaves a record without a chunk, which is harmless. :meth:`ChunkStore.read`
accepts a chunk only if it loads without pickles, carries this store's hash and its own
index, its recomputed checksum equals both the embedded one and the record, and its
arrays have the names, dtypes and shapes the job expects; otherwise it raises
:class:`ChunkError` with the reason and the driver recomputes the chunk.

Concurrency: every file is replaced by rename, never edited in place, and nothing is
shared between chunks (the manifest is written only when the store is created: two
processes creating it at once write the same spec and hash), so two processes filling one
store at most compute a chunk twice; a chunk is a deterministic function of the spec, so
both write the same arrays and checksum, and a mixed pair (one's record, the other's
chunk) would fail verification and be recomputed, not reused.

Stores of the previous format (``format_version`` 1, chunks without checksums) are
resumed, but their chunks cannot be verified, so each is reported and recomputed like a
corrupt one; a store of a newer format than this herdkit knows is refused.
"""

from __future__ import annotations

import datetime as _dt
import hashlib
import json
import os
import re
import zipfile
import zlib
from pathlib import Path
from typing import Any, Mapping

import numpy as np

from .._io import atomic_write, check_path_name, current_command
from .._version import __version__

__all__ = ["ChunkStore", "ChunkError", "chunk_checksum", "spec_hash", "STORE_FORMAT"]

STORE_FORMAT = "herdkit-chunk-store"
FORMAT_VERSION = 2
"""1: chunks without checksums; 2: checksummed chunks with records in ``checksums/``."""
MANIFEST = "manifest.json"
CHUNK_DIR = "chunks"
CHECKSUM_DIR = "checksums"
CHECKSUM_KEY = "_sha256"
_HEX64 = re.compile(r"^[0-9a-f]{64}$")

# What a damaged chunk file can make numpy/zipfile raise while it is read: BadZipFile and
# zlib.error (truncated or altered zip), EOFError/OSError (short or unreadable file),
# ValueError (pickled data refused, a bad .npy header), KeyError (a missing member),
# RuntimeError/NotImplementedError (zip flags claiming encryption or an unknown
# compression) and MemoryError (a header claiming a huge array).
_READ_ERRORS = (zipfile.BadZipFile, zlib.error, EOFError, OSError, ValueError, KeyError, RuntimeError, MemoryError)


def _read_error_reason(exc: BaseException) -> str:
    """What a failure to load a chunk file means, in words (no exception names on the user's screen)."""
    if isinstance(exc, zipfile.BadZipFile):
        return "not a valid zip file (truncated or overwritten)"
    if isinstance(exc, EOFError):
        return "the file is empty or cut short"
    if isinstance(exc, zlib.error):
        return "its compressed data is damaged"
    if isinstance(exc, ValueError) and "pickle" in str(exc).lower():
        return "it holds pickled objects, which herdkit never writes"
    if isinstance(exc, MemoryError):
        return "it claims more memory than a chunk can hold"
    if isinstance(exc, OSError):
        return "the file cannot be read"
    return "its contents are malformed"


class ChunkError(Exception):
    """A chunk file that cannot be reused; ``str(exc)`` is the reason (a phrase, no chunk number)."""


def chunk_checksum(arrays: Mapping[str, np.ndarray]) -> str:
    """SHA-256 over every array's name, dtype, shape and bytes, in sorted-name order.

    The embedded checksum itself (``_sha256``) is left out. A header line per array
    fixes its byte count, so no two different chunks hash the same stream.
    """
    h = hashlib.sha256()
    for name in sorted(k for k in arrays if k != CHECKSUM_KEY):
        a = np.ascontiguousarray(arrays[name])
        h.update(canonical_json([name, a.dtype.str, list(a.shape)]).encode() + b"\n")
        h.update(a.tobytes())
    return h.hexdigest()


def _manifest_temporary(f: Path) -> bool:
    """A manifest being written (by :func:`atomic_write`) by a process creating this store."""
    return f.name.startswith(f".{MANIFEST}.") and f.name.endswith(".tmp")


def _scalar(arrays: Mapping[str, np.ndarray], name: str, kinds: str):
    """The value of a 0-d metadata array of dtype kind in ``kinds``, else None."""
    a = arrays.get(name)
    if a is None or a.shape != () or a.dtype.kind not in kinds:
        return None
    return a.item()


def _check_expected(arrays: Mapping[str, np.ndarray], expected: Mapping[str, tuple]) -> None:
    """Raise ChunkError unless ``arrays`` has exactly the names, dtypes and shapes of ``expected``."""
    missing = [k for k in expected if k not in arrays]
    if missing:
        raise ChunkError(f"it lacks the array(s) {', '.join(map(repr, missing))}")
    extra = sorted(k for k in arrays if k not in expected)
    if extra:
        raise ChunkError(f"it holds unexpected array(s) {', '.join(map(repr, extra))}")
    for name, (dtype, shape) in expected.items():
        a = arrays[name]
        if not np.issubdtype(a.dtype, dtype):
            raise ChunkError(f"array {name!r} has dtype {a.dtype}, expected {getattr(dtype, '__name__', dtype)}")
        if tuple(a.shape) != tuple(shape):
            raise ChunkError(f"array {name!r} has shape {tuple(a.shape)}, expected {tuple(shape)}")


def canonical_json(obj: Any) -> str:
    """JSON with sorted keys and exact float reprs: the same spec always gives the same text."""
    return json.dumps(obj, sort_keys=True, separators=(",", ":"), allow_nan=False)


def spec_hash(kind: str, spec: Mapping[str, Any], layout: Mapping[str, Any]) -> str:
    """SHA-256 of the job kind, its spec, its chunk layout and the herdkit version."""
    text = canonical_json({"kind": kind, "spec": spec, "layout": layout, "version": __version__})
    return hashlib.sha256(text.encode()).hexdigest()


def _differences(old: Mapping[str, Any], new: Mapping[str, Any], prefix: str = "") -> list[str]:
    keys = sorted(set(old) | set(new))
    out = []
    for k in keys:
        a, b = old.get(k), new.get(k)
        if isinstance(a, Mapping) and isinstance(b, Mapping):
            out.extend(_differences(a, b, f"{prefix}{k}."))
        elif canonical_json(a) != canonical_json(b):
            out.append(f"{prefix}{k}")
    return out


class ChunkStore:
    """One job's chunks on disk; use :meth:`open`.

    Attributes
    ----------
    path : Path
    kind : str
        Job kind (``"basin"``, ``"sweep"``).
    spec, layout : dict
        What is computed, and how it is cut into ``n_chunks`` chunks.
    hash : str
        :func:`spec_hash`; every chunk file carries it.
    """

    def __init__(self, path: Path, kind: str, spec: dict, layout: dict, n_chunks: int, digest: str):
        self.path = path
        self.kind = kind
        self.spec = spec
        self.layout = layout
        self.n_chunks = n_chunks
        self.hash = digest

    # ------------------------------------------------------------------ opening

    @classmethod
    def open(
        cls,
        path: str | os.PathLike,
        *,
        kind: str,
        spec: Mapping[str, Any],
        layout: Mapping[str, Any],
        n_chunks: int,
        resume: bool,
        argument: str = "store",
    ) -> "ChunkStore":
        """Create the store, or reopen it to resume; refuse (ValueError) anything else.

        Nothing is written unless the store is new (then the manifest and two empty
        folders). Refused: a file; a non-empty folder without a manifest; a store of another
        job kind or spec (another sweep, or the same one with changed parameters); a store
        that already holds chunks when ``resume`` is False; a store of a newer format.
        """
        p = check_path_name(path, argument=argument)
        spec, layout = json.loads(canonical_json(spec)), json.loads(canonical_json(layout))
        digest = spec_hash(kind, spec, layout)
        if p.exists() and not p.is_dir():
            raise ValueError(f"`{argument}` {str(p)!r} is a file, not a store folder; give a folder name.")
        for sub in (CHUNK_DIR, CHECKSUM_DIR):
            if (p / sub).exists() and not (p / sub).is_dir():
                raise ValueError(
                    f"`{argument}` {str(p)!r} is damaged: its {sub}/ is a file, not a folder; remove it or choose "
                    f"another folder (the store was left untouched)."
                )
        manifest = p / MANIFEST
        if (p.is_dir() and not manifest.exists() and any(not _manifest_temporary(f) for f in p.iterdir())
                and not manifest.exists()):  # asked twice: another process may have just created this store
            raise ValueError(
                f"`{argument}` {str(p)!r} is a folder that is not empty and holds no herdkit store (no manifest.json); "
                f"choose a new or empty folder."
            )
        if p.is_dir() and manifest.exists():
            try:
                meta = json.loads(manifest.read_text())
                ok = isinstance(meta, dict) and meta.get("format") == STORE_FORMAT
            except (OSError, ValueError):
                ok = False
            if not ok:
                raise ValueError(f"`{argument}` {str(p)!r} has a manifest.json that is not a herdkit store's; choose another folder.")
            if meta.get("format_version", 1) not in (1, FORMAT_VERSION):
                raise ValueError(
                    f"`{argument}` {str(p)!r} is a store of format {meta.get('format_version')!r}, which this herdkit "
                    f"({__version__}) does not know; use a newer herdkit or choose another folder."
                )
            if meta.get("kind") != kind:
                raise ValueError(
                    f"`{argument}` {str(p)!r} holds a herdkit {meta.get('kind')} store from another sweep, "
                    f"not a {kind} one; choose another folder (the store was left untouched)."
                )
            if meta.get("hash") != digest:
                diff = _differences(meta.get("spec", {}), spec) + _differences(
                    meta.get("layout", {}), layout, "layout.")
                if meta.get("version") != __version__:
                    diff.append(f"herdkit version ({meta.get('version')} there, {__version__} here)")
                what = ", ".join(diff) or "its specification"
                raise ValueError(
                    f"`{argument}` {str(p)!r} holds another sweep (it differs in {what}); resuming needs the same "
                    f"parameters, so rerun with those or choose another folder (the store was left untouched)."
                )
            store = cls(p, kind, spec, layout, int(meta["n_chunks"]), digest)
            done = store.finished()
            if done and not resume:
                raise ValueError(
                    f"`{argument}` {str(p)!r} already holds {len(done)} of {store.n_chunks} chunks of this sweep; "
                    f"pass resume (--resume) to continue it, or choose another folder."
                )
            return store
        parent = p.parent if str(p.parent) else Path(".")
        if not parent.is_dir():
            raise ValueError(f"`{argument}`: folder {str(parent)!r} does not exist; create it or choose another path.")
        try:
            p.mkdir(parents=True, exist_ok=True)
            meta = {
                "format": STORE_FORMAT,
                "format_version": FORMAT_VERSION,
                "kind": kind,
                "version": __version__,
                "hash": digest,
                "n_chunks": int(n_chunks),
                "spec": spec,
                "layout": layout,
                "created": _dt.datetime.now(_dt.timezone.utc).isoformat(timespec="seconds"),
                "command": current_command(),
            }
            text = json.dumps(meta, indent=2, allow_nan=False) + "\n"
            # The manifest goes first, so a second process creating the same store meanwhile sees only
            # this temporary (and writes its own manifest: the same hash, so either rename may win).
            atomic_write(manifest, lambda fh: fh.write(text.encode()))
            (p / CHUNK_DIR).mkdir(exist_ok=True)
            (p / CHECKSUM_DIR).mkdir(exist_ok=True)
        except OSError as exc:
            raise ValueError(f"`{argument}`: cannot write the store {str(p)!r} ({exc.strerror}); choose a writable folder.") from None
        return cls(p, kind, spec, layout, int(n_chunks), digest)

    # ------------------------------------------------------------------ chunks

    def chunk_path(self, index: int) -> Path:
        return self.path / CHUNK_DIR / f"c{int(index):06d}.npz"

    def checksum_path(self, index: int) -> Path:
        return self.path / CHECKSUM_DIR / f"c{int(index):06d}.sha256"

    def finished(self) -> set[int]:
        """Indices of the chunks on disk (complete by construction; :meth:`read` verifies them)."""
        out = set()
        folder = self.path / CHUNK_DIR
        if not folder.is_dir():
            return out
        for f in folder.glob("c*.npz"):
            try:
                i = int(f.stem[1:])
            except ValueError:
                continue
            if 0 <= i < self.n_chunks:
                out.add(i)
        return out

    def write(self, index: int, arrays: Mapping[str, np.ndarray]) -> Path:
        """Write one finished chunk: its checksum record, then the chunk (each atomically).

        The record goes first so that a chunk file, once renamed into place, always has
        one; a record left without its chunk (a crash in between) is overwritten later.
        """
        payload = {k: np.asarray(v) for k, v in arrays.items()}
        for k, v in payload.items():
            if v.dtype == object:
                raise TypeError(f"chunk array {k!r} has dtype object, which would need pickling.")
            if k.startswith("_"):
                raise ValueError(f"chunk array {k!r}: names starting with an underscore are the store's own.")
        payload["_chunk_index"] = np.array(int(index))
        payload["_store_hash"] = np.array(self.hash)
        digest = chunk_checksum(payload)
        payload[CHECKSUM_KEY] = np.array(digest)
        record, path = self.checksum_path(index), self.chunk_path(index)
        for folder in (record.parent, path.parent):
            folder.mkdir(exist_ok=True)  # a store another process created may not have them yet
        atomic_write(record, lambda fh: fh.write((digest + "\n").encode()))
        atomic_write(path, lambda fh: np.savez_compressed(fh, **payload))
        return path

    def read(self, index: int, expected: Mapping[str, tuple] | None = None) -> dict[str, np.ndarray]:
        """A finished chunk's arrays, verified; raise :class:`ChunkError` (the reason) otherwise.

        ``expected``: ``{name: (dtype, shape)}`` the chunk must hold exactly (``dtype``
        as :func:`numpy.issubdtype` takes it, e.g. ``np.int32`` or ``np.str_``).
        Every error reading a damaged file raises is turned into a ChunkError here.
        """
        try:
            data = np.load(self.chunk_path(index), allow_pickle=False)
            if not isinstance(data, np.lib.npyio.NpzFile):
                raise ChunkError("it is a single .npy array, not a chunk's .npz archive")
            with data:  # members are decompressed (and CRC-checked) only when read
                arrays = {k: data[k] for k in data.files}
        except _READ_ERRORS as exc:
            raise ChunkError(f"it is not a readable .npz archive: {_read_error_reason(exc)}") from None
        for k, v in arrays.items():
            if not isinstance(v, np.ndarray):  # a zip member that is not an .npy comes back as bytes
                raise ChunkError(f"its member {k!r} is not an array")
        stored = _scalar(arrays, CHECKSUM_KEY, "U")
        if stored is None:
            raise ChunkError("it has no embedded checksum (written by the previous store format, or replaced)")
        store_hash, chunk_index = _scalar(arrays, "_store_hash", "U"), _scalar(arrays, "_chunk_index", "iu")
        if store_hash is None or chunk_index is None:
            raise ChunkError("it lacks its store hash or chunk index")
        if store_hash != self.hash:
            raise ChunkError(f"it belongs to another store (store hash {store_hash[:12]}…, this store's is {self.hash[:12]}…)")
        if chunk_index != int(index):
            raise ChunkError(f"it is chunk {chunk_index} of this store under another chunk's name")
        if chunk_checksum(arrays) != stored:
            raise ChunkError("its content does not match its embedded checksum (altered after it was written)")
        record = self.checksum_path(index)
        try:
            text = record.read_text(encoding="ascii").strip()
        except FileNotFoundError:
            raise ChunkError(f"its checksum record {CHECKSUM_DIR}/{record.name} is missing") from None
        except (OSError, ValueError):
            raise ChunkError(f"its checksum record {CHECKSUM_DIR}/{record.name} is unreadable") from None
        if not _HEX64.match(text):
            raise ChunkError(f"its checksum record {CHECKSUM_DIR}/{record.name} is not a SHA-256 hex digest")
        if text != stored:
            raise ChunkError(f"its checksum record {CHECKSUM_DIR}/{record.name} does not match the chunk "
                             f"(the chunk or the record was altered)")
        arrays = {k: v for k, v in arrays.items() if not k.startswith("_")}
        if expected is not None:
            _check_expected(arrays, expected)
        return arrays
