"""Differential geometry at the grid nodes from the difference operators (eq. 5-16).

Everything here is computed from difference vectors q = D X of the node positions; the
Mainardi-Codazzi residuals use the same first-difference operators on the nodal B_ij. Where a
variant leaves the metric singular (the paper's dropped border differences) the quantities
that divide by det G are NaN, on purpose: they are undefined there.
"""

from __future__ import annotations

import numpy as np

from .kernel import frame

__all__ = ["nodal_geometry", "difference_vectors"]


def difference_vectors(ops, X):
    """q = (r_1, r_2, r_11, r_12, r_22) at every node, shape (node_count, 5, 3). X: (node_count, 3)."""
    return np.stack([D @ X for D in ops.all], axis=1)


def nodal_geometry(ops, X, normal=None):
    """Nodal fields as a dict: r (n, 3), n (n, 3), G (n, 2, 2), B (n, 2, 2), H (n,), K (n,),
    christoffel [k, i, j] (n, 2, 2, 2), codazzi (n, 2).

    ops: :class:`~cosserat_fem.fd.stencils.DifferenceOperators`; X: node positions (n, 3);
    normal: (n, 3) to use instead of the tangents' normal (default None)."""
    q = difference_vectors(ops, X)
    r1, r2 = q[:, 0], q[:, 1]
    if normal is None:
        normal = frame(r1, r2)[2]
    rr = {(0, 0): q[:, 2], (0, 1): q[:, 3], (1, 0): q[:, 3], (1, 1): q[:, 4]}
    tang = (r1, r2)
    dot = lambda a, b: np.einsum("ni,ni->n", a, b)  # noqa: E731
    G = np.empty((X.shape[0], 2, 2))
    B = np.empty_like(G)
    for i in range(2):
        for j in range(2):
            G[:, i, j] = dot(tang[i], tang[j])
            B[:, i, j] = dot(normal, rr[i, j])
    with np.errstate(divide="ignore", invalid="ignore"):
        det = G[:, 0, 0] * G[:, 1, 1] - G[:, 0, 1] ** 2
        det = np.where(det > 0, det, np.nan)
        Ginv = np.empty_like(G)
        Ginv[:, 0, 0], Ginv[:, 1, 1] = G[:, 1, 1] / det, G[:, 0, 0] / det
        Ginv[:, 0, 1] = Ginv[:, 1, 0] = -G[:, 0, 1] / det
        H = (G[:, 0, 0] * B[:, 1, 1] - 2 * G[:, 0, 1] * B[:, 0, 1] + G[:, 1, 1] * B[:, 0, 0]) / (2 * det)
        K = (B[:, 0, 0] * B[:, 1, 1] - B[:, 0, 1] ** 2) / det
        proj = np.empty((X.shape[0], 2, 2, 2))  # [l, i, j] = r_ij . r_l
        for l in range(2):
            for i in range(2):
                for j in range(2):
                    proj[:, l, i, j] = dot(rr[i, j], tang[l])
        gamma = np.einsum("nkl,nlij->nkij", Ginv, proj)
    # derivatives of the nodal B by the same first differences as the tangents
    dB = {(i, j, k): D @ B[:, i, j] for i in range(2) for j in range(2) for k, D in enumerate((ops.d1, ops.d2))}
    b = lambda i, j: B[:, i, j]  # noqa: E731
    g = lambda k, i, j: gamma[:, k, i, j]  # noqa: E731
    res1 = (
        dB[0, 0, 1] - dB[0, 1, 0] - (b(0, 0) * g(0, 0, 1) + b(0, 1) * (g(1, 0, 1) - g(0, 0, 0)) - b(1, 1) * g(1, 0, 0))
    )
    res2 = (
        dB[0, 1, 1] - dB[1, 1, 0] - (b(0, 0) * g(0, 1, 1) + b(0, 1) * (g(1, 1, 1) - g(0, 0, 1)) - b(1, 1) * g(1, 0, 1))
    )
    return {
        "r": X.copy(),
        "n": normal,
        "G": G,
        "B": B,
        "H": H,
        "K": K,
        "christoffel": gamma,
        "codazzi": np.column_stack([res1, res2]),
    }
