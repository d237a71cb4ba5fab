"""Fields of a state sampled on a refined parametric grid, for output files and renders.

On C1 Hermite elements the second derivatives (so B_ij, H, K, the energy density and the
Mainardi-Codazzi residual) jump across element edges by O(h^2). A sample point on an edge
would take the value of whichever element the point locator picks, so a symmetric shape
would get fields that are not symmetric (one side of every edge line in one direction, the
other side in the other). Points on interior grid lines get the mean of the one-sided values
instead (evaluated a relative 1e-9 of the element size inside each neighbouring element);
elsewhere the fields are the plain values.
"""

from __future__ import annotations

import numpy as np

__all__ = ["sample_grid", "sampled_fields"]

#: how far inside the neighbouring elements the one-sided values are taken, relative to the
#: element size (the fields are polynomials there: the offset changes them by ~1e-9 relative)
SIDE_OFFSET = 1e-9


def sample_grid(shell, per_element=2):
    """Parametric sample points refining every element ``per_element`` times: (A1, A2), each
    of shape (m1, m2), m_i = per_element (n_i - 1) + 1; the grid's nodes are among them."""
    return np.meshgrid(*shell.grid.refined(per_element), indexing="ij")


def _offsets(values, nodes):
    """Offset (>= 0) per sample coordinate: SIDE_OFFSET x the smaller neighbouring element size
    on interior node lines, 0 elsewhere."""
    values = np.asarray(values, dtype=float)
    h = np.diff(nodes)
    inner = nodes[1:-1]
    if inner.size == 0:
        return np.zeros_like(values)
    i = np.clip(np.searchsorted(inner, values), 0, inner.size - 1)
    j = np.clip(i - 1, 0, inner.size - 1)
    best = np.where(np.abs(inner[i] - values) <= np.abs(inner[j] - values), i, j)
    size = np.minimum(h[best], h[best + 1])
    on = np.abs(inner[best] - values) <= 1e-12 * np.abs(nodes).max(initial=1.0) + 1e-14 * size
    return np.where(on, SIDE_OFFSET * size, 0.0)


def sampled_fields(shell, state, A1, A2):
    """Positions and fields at the parametric points (A1, A2) (any shape ``...``).

    Returns a dict: r (..., 3) [L]; normal, the unit normal (..., 3); mean_curvature H (...) [1/L]; gaussian_curvature K (...)
    [1/L^2]; energy_density W per unit rest area (...); codazzi, the norm of the two
    Mainardi-Codazzi residuals (...). Second-derivative fields are two-sided means on interior
    element edges (module docstring).
    """
    A1, A2 = np.broadcast_arrays(np.asarray(A1, dtype=float), np.asarray(A2, dtype=float))
    dofs = getattr(state, "dofs", state)
    if hasattr(shell.grid, "a1"):
        e1, e2 = _offsets(A1, shell.grid.a1), _offsets(A2, shell.grid.a2)
    else:  # a triangle mesh: the fields of the element the point locator picks
        e1 = e2 = np.zeros_like(A1)
    geo = shell.geometry(state, A1, A2)
    out = {"r": geo.r, "normal": geo.n}
    acc = {"mean_curvature": 0.0, "gaussian_curvature": 0.0, "energy_density": 0.0, "codazzi": 0.0}
    sides = [(s1, s2) for s1 in (-1.0, 1.0) for s2 in (-1.0, 1.0)]
    if not (np.any(e1) or np.any(e2)):
        sides = [(0.0, 0.0)]
    for s1, s2 in sides:
        b1, b2 = A1 + s1 * e1, A2 + s2 * e2
        g = geo if (s1, s2) == (0.0, 0.0) else shell.geometry(state, b1, b2)
        acc["mean_curvature"] = acc["mean_curvature"] + g.H
        acc["gaussian_curvature"] = acc["gaussian_curvature"] + g.K
        acc["codazzi"] = acc["codazzi"] + np.linalg.norm(g.codazzi, axis=-1)
        acc["energy_density"] = acc["energy_density"] + shell.energy_density(dofs, b1, b2)
    out.update({k: v / len(sides) for k, v in acc.items()})
    return out
