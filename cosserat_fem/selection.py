"""Node selection: the ``where`` argument of constraints and loads."""

from __future__ import annotations

import numpy as np

from .errors import ConstraintError

__all__ = ["select_nodes"]


def select_nodes(grid, where, *, what="selection"):
    """Bool mask of the nodes selected by ``where``, shape (node_count,).

    where: a callable (a1, a2) -> bool array evaluated at the nodes' parametric coordinates, or
    an array of node indices (k, l), shape (m, 2) (a single (k, l) pair is accepted).
    """
    if hasattr(grid, "select"):  # a triangle mesh selects its own nodes (cosserat_fem.trimesh)
        return grid.select(where, what=what)
    n1, n2 = grid.shape
    if callable(where):
        nodes = grid.nodes()
        try:
            mask = where(nodes[:, 0], nodes[:, 1])
        except Exception as exc:
            raise ConstraintError(f"{what}: the where callable failed at the nodes: {exc!r}") from exc
        mask = np.asarray(mask)
        if mask.shape == ():
            mask = np.full(grid.node_count, bool(mask))
        if mask.shape != (grid.node_count,) or mask.dtype != bool:
            raise ConstraintError(
                f"{what}: where(a1, a2) must return a bool array shaped like a1, got "
                f"{mask.dtype} array of shape {mask.shape}"
            )
    else:
        try:
            kl = np.asarray(where, dtype=float)
        except (TypeError, ValueError):
            raise ConstraintError(
                f"{what}: where must be a callable (a1, a2) -> bool array or node indices (k, l), got {where!r}"
            ) from None
        if kl.ndim == 1 and kl.size == 2:
            kl = kl.reshape(1, 2)
        if kl.ndim != 2 or kl.shape[1] != 2 or not np.all(kl == np.round(kl)):
            raise ConstraintError(
                f"{what}: node indices must be integer pairs (k, l), shape (m, 2), got shape {kl.shape}"
            )
        kl = kl.astype(int)
        bad = (kl[:, 0] < 0) | (kl[:, 0] >= n1) | (kl[:, 1] < 0) | (kl[:, 1] >= n2)
        if np.any(bad):
            raise ConstraintError(
                f"{what}: node index {tuple(int(v) for v in kl[bad][0])} outside the {n1} x {n2} grid (k in 0..{n1 - 1}, l in 0..{n2 - 1})"
            )
        mask = np.zeros(grid.node_count, dtype=bool)
        mask[kl[:, 0] * n2 + kl[:, 1]] = True
    if getattr(grid, "periodic", ()):  # a node on the far side of a seam is its image on the near side
        alias = grid.seam_alias()
        images = alias != np.arange(grid.node_count)
        mask = mask.copy()
        mask[alias[images & mask]] = True
        mask[images] = False
    if not mask.any():
        raise ConstraintError(f"{what}: where selects no node; check the coordinates against the grid {grid!r}")
    return mask
