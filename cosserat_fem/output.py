"""Results on disk: ParaView time series (VTU frames + a PVD index) and summary.json.

Every file is written atomically (a temporary file, then a rename), as the run goes, so a run
that is killed keeps every frame it finished and never leaves a half-written file.
"""

from __future__ import annotations

import json
import os
import tempfile
from pathlib import Path

import numpy as np

__all__ = ["FrameWriter", "atomic_write_text", "frame_data"]


def atomic_write_text(path, text):
    path = Path(path)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    try:
        with os.fdopen(fd, "w") as f:
            f.write(text)
            f.flush()
            os.fsync(f.fileno())
        os.replace(tmp, path)
    except BaseException:
        if os.path.exists(tmp):
            os.unlink(tmp)
        raise


def sample_points(shell, per_element=2):
    """Parametric sample grid refining each element ``per_element`` times, (m1, m2) each."""
    g = shell.grid

    def refine(v):
        s = np.linspace(0.0, 1.0, per_element + 1)[:-1]
        return np.concatenate([(v[:-1, None] + s[None, :] * np.diff(v)[:, None]).ravel(), v[-1:]])

    return np.meshgrid(refine(g.a1), refine(g.a2), indexing="ij")


def frame_data(shell, state, per_element=2):
    """Points (m, 3), quads (c, 4) and point data of a state on a refined sample grid.

    Point data: displacement [L], velocity [L/T], mean_curvature and gaussian_curvature
    [1/L, 1/L^2], energy_density (W per unit rest area), codazzi (norm of the two
    Mainardi-Codazzi residuals).
    """
    A1, A2 = sample_points(shell, per_element)
    geo = shell.geometry(state, A1, A2)
    rest = shell.evaluate(shell.rest_dofs, A1, A2)
    m1, m2 = A1.shape
    data = {
        "displacement": (geo.r - rest).reshape(-1, 3),
        "mean_curvature": geo.H.ravel(),
        "gaussian_curvature": geo.K.ravel(),
        "energy_density": shell.energy_density(state.dofs, A1, A2).ravel(),
        "codazzi": np.linalg.norm(geo.codazzi, axis=-1).ravel(),
    }
    if state.velocity is not None:
        P = shell.point_operator(A1.ravel(), A2.ravel())
        data["velocity"] = (P @ state.velocity).reshape(-1, 3)
    idx = np.arange(m1 * m2).reshape(m1, m2)
    quads = np.column_stack([idx[:-1, :-1].ravel(), idx[1:, :-1].ravel(), idx[1:, 1:].ravel(), idx[:-1, 1:].ravel()])
    return geo.r.reshape(-1, 3), quads, {k: np.nan_to_num(v) for k, v in data.items()}


class FrameWriter:
    """Writes ``frames/frame_NNNNN.vtu`` and keeps ``result.pvd`` up to date."""

    def __init__(self, folder, per_element=2):
        self.folder = Path(folder)
        (self.folder / "frames").mkdir(parents=True, exist_ok=True)
        self.per_element = per_element
        self.entries = []

    def write(self, shell, state):
        import meshio

        points, quads, data = frame_data(shell, state, self.per_element)
        index = len(self.entries)
        name = f"frames/frame_{index:05d}.vtu"
        target = self.folder / name
        tmp = target.with_name(f".{target.name}.tmp.vtu")
        meshio.write(str(tmp), meshio.Mesh(points, [("quad", quads)], point_data=data), binary=True)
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


def write_summary(folder, summary):
    atomic_write_text(Path(folder) / "summary.json", json.dumps(summary, indent=2, default=_json_default))


def _json_default(obj):
    if isinstance(obj, np.ndarray):
        return obj.tolist()
    if isinstance(obj, np.generic):
        return obj.item()
    raise TypeError(f"not JSON serialisable: {type(obj).__name__}")
