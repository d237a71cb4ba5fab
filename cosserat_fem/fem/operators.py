"""Linear operators of a Hermite shell: point evaluation, surface and edge quadrature.

Loads and constraints use these so that they never touch element internals.
"""

from __future__ import annotations

import numpy as np
import scipy.sparse as sp

from ..quadrature import EdgeQuadrature, gauss_legendre
from .hermite import basis_2d

__all__ = ["point_operator", "edge_quadrature", "surface_quadrature"]


def point_operator(shell, a1, a2, p=0, q=0):
    """Sparse map dofs -> d^(p+q) r / da1^p da2^q at the points, shape (3 * npts, dof_count).

    Row 3 * i + c is component c at point i.
    """
    a1 = np.asarray(a1, dtype=float).ravel()
    a2 = np.asarray(a2, dtype=float).ravel()
    e, s, t = shell.grid.locate(a1, a2)
    N = basis_2d(s, t, p, q).T  # (npts, 16)
    hx, hy = shell.element_sizes[e, 0], shell.element_sizes[e, 1]
    scale = np.tile(shell._kind_scale[e], 4)  # (npts, 16)  order: node-major, kind
    w = N * scale / (hx**p * hy**q)[:, None]  # (npts, 16)
    npts = a1.size
    nodes = shell.elements[e]  # (npts, 4)
    kinds = np.arange(4)
    base = (nodes[:, :, None] * 12 + 3 * kinds[None, None, :]).reshape(npts, 16)  # dof of component 0
    rows = (3 * np.arange(npts)[:, None, None] + np.arange(3)[None, None, :]) + 0 * base[:, :, None]
    cols = base[:, :, None] + np.arange(3)[None, None, :]
    vals = np.repeat(w[:, :, None], 3, axis=2)
    return sp.csr_matrix((vals.ravel(), (rows.ravel(), cols.ravel())), shape=(3 * npts, shell.dof_count))


def surface_quadrature(shell):
    """Quadrature points of the whole surface: (a1, a2, weight), weight = rest area [length^2]."""
    s, t, _ = shell.quadrature
    origin = shell.grid.element_origins()
    h = shell.element_sizes
    a1 = origin[:, 0, None] + s[None, :] * h[:, 0, None]
    a2 = origin[:, 1, None] + t[None, :] * h[:, 1, None]
    return a1.ravel(), a2.ravel(), shell.kernel.dA0.copy()


def edge_quadrature(shell, node_mask, points=4):
    """:class:`EdgeQuadrature` of the boundary segments with both ends in ``node_mask``."""
    g = shell.grid
    n1, n2 = g.shape
    sel = np.asarray(node_mask, dtype=bool).reshape(n1, n2)
    gp, gw = gauss_legendre(points)
    A1, A2, W, ALONG, OUT = [], [], [], [], []
    sides = [  # (edge nodes as (k array, l array), along, outward)
        ((np.arange(n1), np.zeros(n1, int)), 0, -1),
        ((np.arange(n1), np.full(n1, n2 - 1)), 0, +1),
        ((np.zeros(n2, int), np.arange(n2)), 1, -1),
        ((np.full(n2, n1 - 1), np.arange(n2)), 1, +1),
    ]
    for (k, l), along, outward in sides:
        on = sel[k, l]
        seg = np.nonzero(on[:-1] & on[1:])[0]
        if seg.size == 0:
            continue
        if along == 0:
            lo, hi = g.a1[k[seg]], g.a1[k[seg + 1]]
            fixed = np.full(seg.size, g.a2[l[0]])
            a_al = lo[:, None] + gp[None, :] * (hi - lo)[:, None]
            a1, a2 = a_al, np.broadcast_to(fixed[:, None], a_al.shape)
        else:
            lo, hi = g.a2[l[seg]], g.a2[l[seg + 1]]
            fixed = np.full(seg.size, g.a1[k[0]])
            a_al = lo[:, None] + gp[None, :] * (hi - lo)[:, None]
            a1, a2 = np.broadcast_to(fixed[:, None], a_al.shape), a_al
        A1.append(np.ravel(a1))
        A2.append(np.ravel(a2))
        W.append(((hi - lo)[:, None] * gw[None, :]).ravel())
        ALONG.append(np.full(a_al.size, along))
        OUT.append(np.full(a_al.size, outward))
    if not A1:
        empty = np.zeros(0)
        return EdgeQuadrature(empty, empty, empty, empty.astype(int), empty.astype(int))
    a1, a2, w = np.concatenate(A1), np.concatenate(A2), np.concatenate(W)
    along, out = np.concatenate(ALONG), np.concatenate(OUT)
    # rest length element |dr0/da_along|
    D = shell.derivatives(shell.rest_dofs, a1, a2, order=1)
    tangent = np.where(along[:, None] == 0, D[(1, 0)], D[(0, 1)])
    return EdgeQuadrature(a1, a2, w * np.linalg.norm(tangent, axis=1), along, out)
