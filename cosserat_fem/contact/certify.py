"""A sharper certificate of the true surface's clearance where the proxy's one is not enough.

The guarantee's clearance of a proxy cell (docs/contact.md) is min over its corners of the gap,
minus the cell's chord bound b and the dip of a flat triangle into the obstacle. Both lose
nothing on a fine proxy but can be far from sharp on a coarse one: b grows with the square of the
cell's size, and the dip uses the obstacle's smallest radius of curvature anywhere (a table's rim
rounding, also for a point that touches the table's side). Measured on tablecloth-si, 11 x 11
nodes, at t = 0.709: the cloth's free corner touched the table's side 2.66 mm from it, the
cell's chord bound had risen to 1.03 mm in one step (a twist |B_12| = 30 / m at the corner), the
dip is 2.18 mm, so the cell's certificate said -0.55 mm, while the surface sampled 41 x 41 over
the cell was nowhere closer than 2.66 mm (the proxy corner itself).

:func:`refined_clearance` applies the same certificate to the cell split into r x r sub-cells:
their corners lie on the true surface (their gaps are exact), their chord bounds
(:func:`~cosserat_fem.contact.chordbound.cell_bounds` of the sub-grid) fall as 1 / r^2 and their
dip, h_p^2 / (8 rho), as 1 / r^2. The result is a lower bound on the surface's gap over the cell
by the same argument as the proxy's (the chord bound's first-order estimate of the third
derivatives included), never larger than the true gap, and within about (b + dip) / r^2 of it.
"""

from __future__ import annotations

import numpy as np

from .chordbound import cell_bounds, obstacle_dip

__all__ = ["refined_clearance", "REFINE"]

#: sub-cells per proxy cell and direction: the bound's chord and dip parts fall 64-fold
REFINE = 8


class _SubGrid:
    """The parametric sample grid of one proxy cell split into r x r sub-cells (the attributes
    :func:`~cosserat_fem.contact.chordbound.cell_bounds` reads from a proxy)."""

    def __init__(self, a1, a2):
        self.A1, self.A2 = np.meshgrid(a1, a2, indexing="ij")
        self.shape = self.A1.shape


def refined_clearance(shell, dofs, proxy, cells, gap, obstacle, refine=REFINE):
    """Lower bounds [length] on the true surface's gap to ``obstacle`` over proxy cells.

    shell: the Hermite shell (``derivatives``); dofs: its state; proxy: the collision proxy
    (``A1``, ``A2`` of shape (m1, m2), ``spacing`` its longest rest edge); cells: (k, 2) integer
    cell indices (i, j), the cell between proxy points (i, j) and (i + 1, j + 1); gap: a callable
    points (p, 3) -> gaps (p,) [length] (phi - offset at the state's time); obstacle: for its dip
    (:func:`~cosserat_fem.contact.chordbound.obstacle_dip`); refine: sub-cells per direction.
    Returns (k,): per cell, min over its sub-cells of (min sub-corner gap - sub-cell chord bound
    - sub-cell dip) (module docstring)."""
    cells = np.asarray(cells, dtype=int).reshape(-1, 2)
    a1, a2 = proxy.A1[:, 0], proxy.A2[0, :]
    dip = obstacle_dip(obstacle, proxy.spacing / refine)
    s = np.linspace(0.0, 1.0, refine + 1)
    out = np.empty(len(cells))
    for n, (i, j) in enumerate(cells):
        sub = _SubGrid(a1[i] + (a1[i + 1] - a1[i]) * s, a2[j] + (a2[j + 1] - a2[j]) * s)
        x = shell.evaluate(dofs, sub.A1, sub.A2).reshape(-1, 3)
        g = gap(x).reshape(sub.shape)
        corners = np.minimum.reduce([g[:-1, :-1], g[1:, :-1], g[:-1, 1:], g[1:, 1:]])
        out[n] = float((corners - cell_bounds(shell, dofs, sub) - dip).min())
    return out
