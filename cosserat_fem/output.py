"""Results on disk: ParaView time series (VTU frames + a PVD index) and summary.json.

Every file is written atomically (a temporary file, then a rename), as the run goes, so a run
that is killed keeps every frame it finished and never leaves a half-written file.
"""

from __future__ import annotations

import functools
import json
import os
import tempfile
from pathlib import Path

import numpy as np

from .sampling import sample_grid, sampled_fields

__all__ = [
    "FrameWriter",
    "atomic_write_text",
    "frame_data",
    "save_checkpoint",
    "load_checkpoint",
    "RUN_FILES",
    "clear_run",
]

CHECKPOINT = "checkpoint.npz"
RUN_FILES = (
    "result.pvd",
    "summary.json",
    CHECKPOINT,
    "history.json",
    "final.png",
    "plots.png",
    "animation.gif",
    "animation.mp4",
)


@functools.cache
def _umask():
    """The process's umask (read once: reading it means setting it for a moment)."""
    mask = os.umask(0o022)
    os.umask(mask)
    return mask


def _atomic(path, write, mode="w"):
    """Write ``path`` through ``write(file)`` into a temporary file of the same folder, fsync,
    then rename: readers see the old file or the new one, never half of one."""
    path = Path(path)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    try:
        os.chmod(tmp, 0o666 & ~_umask())  # mkstemp makes 0600; a run's files are as any the user makes
        with os.fdopen(fd, mode) as f:
            write(f)
            f.flush()
            os.fsync(f.fileno())
        os.replace(tmp, path)
    except BaseException:
        if os.path.exists(tmp):
            os.unlink(tmp)
        raise


def atomic_write_text(path, text):
    _atomic(path, lambda f: f.write(text))


def atomic_write_npz(path, arrays):
    """``np.savez`` of {name: array} to ``path``, atomically (:func:`_atomic`)."""
    _atomic(path, lambda f: np.savez(f, **arrays), mode="wb")


def frame_data(shell, state, per_element=2):
    """Points (m, 3), quads (c, 4) (triangles (c, 3) on a triangle mesh) and point data of a
    state on a refined sample grid.

    Point data: displacement [L], normal (the surface's exact unit normal), velocity [L/T], mean_curvature and gaussian_curvature
    [1/L, 1/L^2], energy_density (W per unit rest area), codazzi (norm of the two
    Mainardi-Codazzi residuals).
    """
    if hasattr(shell.grid, "sample"):  # a triangle mesh: refined triangles instead of quads
        A1, A2, cells = shell.grid.sample(per_element)
    else:
        A1, A2 = sample_grid(shell, per_element)
        cells = None
    fields = sampled_fields(shell, state, A1, A2)
    r = fields.pop("r")
    rest = shell.evaluate(shell.rest_dofs, A1, A2)
    data = {"displacement": (r - rest).reshape(-1, 3), "normal": fields.pop("normal").reshape(-1, 3)}
    data.update({k: v.ravel() for k, v in fields.items()})
    if state.velocity is not None:
        P = shell.point_operator(A1.ravel(), A2.ravel())
        data["velocity"] = (P @ state.velocity).reshape(-1, 3)
    if cells is None:
        m1, m2 = A1.shape
        idx = np.arange(m1 * m2).reshape(m1, m2)
        cells = np.column_stack(
            [idx[:-1, :-1].ravel(), idx[1:, :-1].ravel(), idx[1:, 1:].ravel(), idx[:-1, 1:].ravel()]
        )
    return r.reshape(-1, 3), cells, {k: np.nan_to_num(v) for k, v in data.items()}


class FrameWriter:
    """Writes ``frames/frame_NNNNN.vtu`` and keeps ``result.pvd`` up to date.

    entries: the (time, file) pairs of frames already written (to continue a run); frame files
    beyond them, and temporary files a killed run left, are removed.
    """

    def __init__(self, folder, per_element=2, entries=(), fields=None):
        self.folder = Path(folder)
        self.fields = fields  # optional callable(shell, state, per_element) -> {name: (m,) array}, e.g. contact
        (self.folder / "frames").mkdir(parents=True, exist_ok=True)
        self.per_element = per_element
        self.entries = [(float(t), str(f)) for t, f in entries]
        keep = {f for _, f in self.entries}
        for path in (self.folder / "frames").iterdir():
            temporary = path.name.startswith(".frame_")
            if temporary or (path.name.startswith("frame_") and f"frames/{path.name}" not in keep):
                path.unlink()

    def write(self, shell, state):
        import meshio

        points, quads, data = frame_data(shell, state, self.per_element)
        if self.fields is not None:
            data.update({k: np.nan_to_num(v) for k, v in self.fields(shell, state, self.per_element).items()})
        index = len(self.entries)
        name = f"frames/frame_{index:05d}.vtu"
        target = self.folder / name
        tmp = target.with_name(f".{target.name}.tmp.vtu")
        kind = "quad" if quads.shape[1] == 4 else "triangle"  # a triangle mesh's frames are triangles
        meshio.write(str(tmp), meshio.Mesh(points, [(kind, quads)], point_data=data), binary=True)
        with open(tmp, "rb") as f:
            os.fsync(f.fileno())
        os.replace(tmp, target)
        self.entries.append((float(state.t), name))
        self._index()
        return target

    def _index(self):
        rows = "\n".join(f'    <DataSet timestep="{t:.10g}" group="" part="0" file="{f}"/>' for t, f in self.entries)
        text = (
            '<?xml version="1.0"?>\n<VTKFile type="Collection" version="0.1">\n  <Collection>\n'
            f"{rows}\n  </Collection>\n</VTKFile>\n"
        )
        atomic_write_text(self.folder / "result.pvd", text)


def clear_run(folder):
    """Remove the files a run writes (frames, index, summary, checkpoint, pictures) from
    ``folder``, and nothing else."""
    folder = Path(folder)
    for name in RUN_FILES:
        (folder / name).unlink(missing_ok=True)
    for path in folder.glob(".*.tmp"):
        path.unlink()
    frames = folder / "frames"
    if frames.is_dir():
        for path in frames.iterdir():
            if path.name.startswith(("frame_", ".frame_")):
                path.unlink()


def save_checkpoint(folder, checkpoint, *, entries, settings):
    """Write ``checkpoint.npz`` atomically: an :class:`~cosserat_fem.dynamics.IntegratorState`
    (arrays as such, the rest as JSON), the frames written so far (``entries``) and the run
    ``settings`` a resume must match."""
    arrays = {k: np.asarray(getattr(checkpoint, k), dtype=float) for k in ("x", "v", "a", "g", "F")}
    for index, state in checkpoint.loads.items():
        for key, value in state.items():
            arrays[f"load:{index}:{key}"] = np.asarray(value, dtype=float)
    history = getattr(checkpoint, "history", ())
    for i, (_, xh) in enumerate(history):
        arrays[f"history:{i}"] = np.asarray(xh, dtype=float)
    previous = tuple(getattr(checkpoint, "previous", ()))
    if previous:  # BDF2's step before: (h, x, v)
        arrays["previous:x"], arrays["previous:v"] = (np.asarray(q, dtype=float) for q in previous[1:])
    meta = {
        "previous_h": float(previous[0]) if previous else None,
        "t": checkpoint.t,
        "h": checkpoint.h,
        "next_out": checkpoint.next_out,
        "energies": checkpoint.energies,
        "reservoir": checkpoint.reservoir,
        "steps": checkpoint.steps,
        "iterations": checkpoint.iterations,
        "history_t": [float(th) for th, _ in history],
        "predictor": getattr(checkpoint, "predictor", "newmark"),
        "entries": [list(e) for e in entries],
        "settings": settings,
    }
    arrays["meta"] = np.array(json.dumps(meta, default=json_default))
    atomic_write_npz(Path(folder) / CHECKPOINT, arrays)


def load_checkpoint(folder):
    """(IntegratorState, entries, settings) from ``folder/checkpoint.npz``, or None if there is
    none; :class:`~cosserat_fem.errors.ScenarioError` if it cannot be read."""
    from .dynamics import IntegratorState
    from .errors import ScenarioError

    path = Path(folder) / CHECKPOINT
    if not path.exists():
        return None
    try:
        with np.load(path, allow_pickle=False) as data:
            arrays = {k: data[k] for k in data.files}
        meta = json.loads(str(arrays.pop("meta")))
        loads = {}
        for key in [k for k in arrays if k.startswith("load:")]:
            _, index, name = key.split(":", 2)
            loads.setdefault(index, {})[name] = arrays.pop(key)
        scalars = {k: float(meta[k]) for k in ("t", "h", "next_out", "reservoir")}
        counts = {k: int(meta[k]) for k in ("steps", "iterations")}
        vectors = {k: arrays[k] for k in ("x", "v", "a", "g", "F")}
        # the predictor's history (absent from checkpoints written before it existed)
        history = tuple((float(th), arrays[f"history:{i}"]) for i, th in enumerate(meta.get("history_t", ())))
        state = IntegratorState(
            **vectors,
            **scalars,
            **counts,
            energies=dict(meta["energies"]),
            loads=loads,
            history=history,
            predictor=str(meta.get("predictor", "newmark")),
            previous=()
            if meta.get("previous_h") is None
            else (float(meta["previous_h"]), arrays["previous:x"], arrays["previous:v"]),
        )
        entries = [(float(t), str(f)) for t, f in meta["entries"]]
    except (OSError, ValueError, KeyError, TypeError) as exc:
        raise ScenarioError(f"{path} cannot be read ({exc}); run again with --overwrite") from None
    return state, entries, meta["settings"]


def write_summary(folder, summary):
    atomic_write_text(Path(folder) / "summary.json", json.dumps(summary, indent=2, default=json_default))


def json_default(obj):
    """json.dumps' ``default``: numpy arrays as lists, numpy scalars as numbers."""
    if isinstance(obj, np.ndarray):
        return obj.tolist()
    if isinstance(obj, np.generic):
        return obj.item()
    raise TypeError(f"not JSON serialisable: {type(obj).__name__}")
