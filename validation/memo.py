"""Results of the suite's long runs kept on disk, so that a validation that was stopped (a killed
process, a machine that went away) recomputes only what it had not finished.

A result is stored under ``OUT/.memo/`` as ``KIND-HASH.json`` (plus ``KIND-HASH.npz`` for its
arrays), where HASH is of the run's arguments *and of the code that computes it*: every file of
the ``cosserat_fem`` package (sources and built-in scenarios) and of the ``validation`` package.
Any change to either makes new keys, so a stored result is reused only by the very code that
made it. The file is written by a rename, so a process killed while writing leaves no half file.
``python -m validation --fresh`` ignores (and overwrites) what is stored.
"""

from __future__ import annotations

import hashlib
import json
from functools import lru_cache
from pathlib import Path

import numpy as np

from cosserat_fem.output import atomic_write_npz, atomic_write_text, json_default

__all__ = ["Memo", "code_fingerprint"]

_ROOT = Path(__file__).resolve().parent


@lru_cache(maxsize=1)
def code_fingerprint():
    """sha256 (hex) of every .py and .toml file of cosserat_fem and of validation, by path and content."""
    import cosserat_fem

    h = hashlib.sha256()
    for base in (Path(cosserat_fem.__file__).resolve().parent, _ROOT):
        for f in sorted(p for p in base.rglob("*") if p.suffix in (".py", ".toml") and p.is_file()):
            h.update(f"{base.name}/{f.relative_to(base).as_posix()}\0".encode())
            h.update(f.read_bytes())
            h.update(b"\0")
    return h.hexdigest()


class Memo:
    """``memo.get(kind, args, compute)``: compute's result for these args, stored or computed now.

    out: the report folder (None: nothing is stored, compute is always called); fresh: ignore
    stored results (the new ones are still written); log: a callable taking a line, told of each
    reuse. compute returns ``(meta, arrays)``: meta is
    JSON-serialisable, arrays a dict of numpy arrays (may be empty); ``get`` returns the same pair.
    A result whose meta is a dict with a true ``"error"`` is returned but not kept.
    """

    def __init__(self, out=None, *, fresh=False, log=None):
        self.folder = None if out is None else Path(out) / ".memo"
        self.fresh = fresh
        self.log = log or (lambda s: None)
        self.reused = 0

    def _paths(self, kind, args):
        key = json.dumps({"kind": kind, "args": args, "code": code_fingerprint()}, sort_keys=True, default=json_default)
        digest = hashlib.sha256(key.encode()).hexdigest()[:20]
        return self.folder / f"{kind}-{digest}.json", self.folder / f"{kind}-{digest}.npz"

    def get(self, kind, args, compute):
        if self.folder is None:
            return compute()
        meta_path, arr_path = self._paths(kind, args)
        if not self.fresh and meta_path.exists():
            try:
                meta = json.loads(meta_path.read_text())
                arrays = dict(np.load(arr_path)) if meta.get("_arrays") else {}
                self.reused += 1
                self.log(f"reused {kind} {args} from {meta_path} (same code; --fresh recomputes)")
                return meta["value"], arrays
            except (OSError, ValueError, KeyError):
                pass  # an unreadable entry is recomputed (and rewritten) below
        meta, arrays = compute()
        if isinstance(meta, dict) and meta.get("error"):
            return meta, arrays  # a run that stopped is not kept: a rerun tries it again
        self.folder.mkdir(parents=True, exist_ok=True)
        if arrays:
            atomic_write_npz(arr_path, arrays)
        text = json.dumps({"value": meta, "_arrays": bool(arrays), "args": args}, default=json_default)
        atomic_write_text(meta_path, text)  # last: the .json's presence means both files are whole
        return json.loads(text)["value"], arrays  # as a later reuse returns it (numpy scalars as numbers)
