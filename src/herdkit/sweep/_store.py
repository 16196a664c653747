"""A chunked, resumable result store: a folder with ``manifest.json`` and one ``.npz`` per chunk.

Layout::

    STORE/
      manifest.json          what is being computed (job kind, spec and its hash,
                             chunk layout, herdkit version, command)
      chunks/c000012.npz     one finished chunk, written atomically (temporary + rename)

A chunk file exists only once its chunk is complete, so after an interruption (Ctrl-C,
a killed worker or client) the store holds exactly the finished chunks and a rerun
computes the rest. Opening a store that was made for something else is refused before
anything is written.
"""

from __future__ import annotations

import datetime as _dt
import hashlib
import json
import os
from pathlib import Path
from typing import Any, Mapping

import numpy as np

from .._io import atomic_write, current_command
from .._version import __version__

__all__ = ["ChunkStore", "spec_hash", "STORE_FORMAT"]

STORE_FORMAT = "herdkit-chunk-store"
MANIFEST = "manifest.json"
CHUNK_DIR = "chunks"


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

        Nothing is written unless the store is new (then only the manifest). Refused:
        a file; a non-empty folder without a manifest; a store of another job kind or
        spec (another sweep, or the same one with changed parameters); a store that
        already holds chunks when ``resume`` is False.
        """
        p = Path(path)
        spec, layout = json.loads(canonical_json(spec)), json.loads(canonical_json(layout))
        digest = spec_hash(kind, spec, layout)
        if p.exists() and not p.is_dir():
            raise ValueError(f"`{argument}` {str(p)!r} is a file, not a store folder; give a folder name.")
        manifest = p / MANIFEST
        if p.is_dir() and manifest.exists():
            try:
                meta = json.loads(manifest.read_text())
                ok = isinstance(meta, dict) and meta.get("format") == STORE_FORMAT
            except (OSError, ValueError):
                ok = False
            if not ok:
                raise ValueError(f"`{argument}` {str(p)!r} has a manifest.json that is not a herdkit store's; choose another folder.")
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
        if p.is_dir() and any(p.iterdir()):
            raise ValueError(
                f"`{argument}` {str(p)!r} is a folder that is not empty and holds no herdkit store (no manifest.json); "
                f"choose a new or empty folder."
            )
        parent = p.parent if str(p.parent) else Path(".")
        if not parent.is_dir():
            raise ValueError(f"`{argument}`: folder {str(parent)!r} does not exist; create it or choose another path.")
        try:
            (p / CHUNK_DIR).mkdir(parents=True, exist_ok=True)
            meta = {
                "format": STORE_FORMAT,
                "format_version": 1,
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
            atomic_write(manifest, lambda fh: fh.write(text.encode()))
        except OSError as exc:
            raise ValueError(f"`{argument}`: cannot write the store {str(p)!r} ({exc.strerror}); choose a writable folder.") from None
        return cls(p, kind, spec, layout, int(n_chunks), digest)

    # ------------------------------------------------------------------ chunks

    def chunk_path(self, index: int) -> Path:
        return self.path / CHUNK_DIR / f"c{int(index):06d}.npz"

    def finished(self) -> set[int]:
        """Indices of the chunks on disk (complete by construction)."""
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
        """Write one finished chunk atomically (a temporary file renamed into place)."""
        payload = {k: np.asarray(v) for k, v in arrays.items()}
        for k, v in payload.items():
            if v.dtype == object:
                raise TypeError(f"chunk array {k!r} has dtype object, which would need pickling.")
        payload["_chunk_index"] = np.array(int(index))
        payload["_store_hash"] = np.array(self.hash)
        path = self.chunk_path(index)
        atomic_write(path, lambda fh: np.savez_compressed(fh, **payload))
        return path

    def read(self, index: int) -> dict[str, np.ndarray] | None:
        """A finished chunk's arrays; None if the file is missing, unreadable or not this store's."""
        path = self.chunk_path(index)
        try:
            with np.load(path, allow_pickle=False) as data:
                if str(data["_store_hash"]) != self.hash or int(data["_chunk_index"]) != int(index):
                    return None
                return {k: data[k] for k in data.files if not k.startswith("_")}
        except (OSError, KeyError, ValueError, EOFError):
            return None
