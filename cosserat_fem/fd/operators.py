"""Linear operators of the FD shell that need no physics: bilinear interpolation between nodes,
trapezoidal weights, boundary segments, and the node sets held by pins and clamps."""

from __future__ import annotations

import numpy as np
import scipy.sparse as sp

from ..errors import MeshError
from ..quadrature import EdgeQuadrature, gauss_legendre

__all__ = ["interpolation", "trapezoid_weights", "edge_quadrature", "clamp_nodes", "expand", "block_diagonal"]


def expand(op):
    """A node-level operator (m, n) as the dof-level one (3 m, 3 n): row 3 i + c, col 3 j + c."""
    return sp.kron(op, sp.identity(3, format="csr"), format="csr")


def interpolation(grid, a1, a2):
    """Bilinear interpolation of nodal values at parametric points, CSR (npts, node_count).

    Exact zero weights are removed, so a point on a node or an edge does not pick up a NaN from
    a node it does not touch."""
    a1 = np.asarray(a1, dtype=float).ravel()
    a2 = np.asarray(a2, dtype=float).ravel()
    e, s, t = grid.locate(a1, a2)
    n1, n2 = grid.shape
    i, j = e // (n2 - 1), e % (n2 - 1)
    corners = np.column_stack([i * n2 + j, (i + 1) * n2 + j, (i + 1) * n2 + j + 1, i * n2 + j + 1])
    w = np.column_stack([(1 - s) * (1 - t), s * (1 - t), s * t, (1 - s) * t])
    rows = np.repeat(np.arange(a1.size), 4)
    op = sp.csr_matrix((w.ravel(), (rows, corners.ravel())), shape=(a1.size, grid.node_count))
    op.eliminate_zeros()
    return op


def trapezoid_weights(grid):
    """Tensor trapezoidal weights of the parametric rectangle, (node_count,) [parameter^2]."""

    def one(a):
        d = np.diff(a)
        w = np.zeros(a.size)
        w[:-1] += 0.5 * d
        w[1:] += 0.5 * d
        return w

    return np.outer(one(grid.a1), one(grid.a2)).ravel()


def _sides(n1, n2):
    """Boundary sides as ((k array, l array) of their nodes in order, along, outward)."""
    return [
        ((np.arange(n1), np.zeros(n1, int)), 0, -1),
        ((np.arange(n1), np.full(n1, n2 - 1)), 0, +1),
        ((np.zeros(n2, int), np.arange(n2)), 1, -1),
        ((np.full(n2, n1 - 1), np.arange(n2)), 1, +1),
    ]


def edge_quadrature(grid, rest_positions, node_mask, points=2):
    """:class:`~cosserat_fem.quadrature.EdgeQuadrature` of the boundary segments whose two end
    nodes are selected: ``points`` Gauss points per segment, weights = Gauss weight times the
    segment's rest chord length |r0(end) - r0(start)| [length].

    rest_positions: (node_count, 3); node_mask: (node_count,) bool."""
    n1, n2 = grid.shape
    sel = np.asarray(node_mask, dtype=bool).reshape(n1, n2)
    X0 = np.asarray(rest_positions).reshape(n1, n2, 3)
    gp, gw = gauss_legendre(points)
    parts = []
    for (k, l), along, outward in _sides(n1, n2):
        on = sel[k, l]
        seg = np.nonzero(on[:-1] & on[1:])[0]
        if seg.size == 0:
            continue
        coords = grid.a1 if along == 0 else grid.a2
        idx = k if along == 0 else l
        lo, hi = coords[idx[seg]], coords[idx[seg + 1]]
        run = (lo[:, None] + gp[None, :] * (hi - lo)[:, None]).ravel()
        fixed = np.full(run.size, grid.a2[l[0]] if along == 0 else grid.a1[k[0]])
        chord = np.linalg.norm(X0[k[seg + 1], l[seg + 1]] - X0[k[seg], l[seg]], axis=1)
        a1, a2 = (run, fixed) if along == 0 else (fixed, run)
        w = (chord[:, None] * gw[None, :]).ravel()
        parts.append((a1, a2, w, np.full(run.size, along), np.full(run.size, outward)))
    if not parts:
        empty = np.zeros(0)
        return EdgeQuadrature(empty, empty, empty, empty.astype(int), empty.astype(int))
    a1, a2, w, along, out = (np.concatenate(p) for p in zip(*parts))
    return EdgeQuadrature(a1, a2, w, along, out)


def clamp_nodes(grid, node_mask):
    """Nodes held by a clamp of the selected nodes, (node_count,) bool.

    Rule: a selected node and its grid neighbours (k +- 1, l), (k, l +- 1) that exist. The
    neighbour across the boundary's crossing direction (one node inward) fixes the crossing
    tangent; the neighbours along the boundary fix the tangent along it. For a clamped edge this
    is the edge row and the row one node inward; for an isolated node, its whole star.
    """
    n1, n2 = grid.shape
    sel = np.asarray(node_mask, dtype=bool)
    if sel.shape != (grid.node_count,):
        raise MeshError(f"node mask must have shape ({grid.node_count},), got {sel.shape}")
    sel = sel.reshape(n1, n2)
    held = sel.copy()
    held[1:] |= sel[:-1]
    held[:-1] |= sel[1:]
    held[:, 1:] |= sel[:, :-1]
    held[:, :-1] |= sel[:, 1:]
    return held.ravel()


def block_diagonal(blocks):
    """Block-diagonal CSR matrix from blocks (n, b, b)."""
    n, b, _ = blocks.shape
    return sp.bsr_matrix((blocks, np.arange(n), np.arange(n + 1)), shape=(n * b, n * b)).tocsr()
