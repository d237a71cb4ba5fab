"""The collision proxy: points and a triangulation sampled on the surface, a fixed sparse
linear map of the dofs.

On the Hermite shell the proxy's points are r(a) at a parametric grid refining every element
``per_element`` times, x_proxy = W q with W = ``shell.point_operator`` (3 n_points, dof_count)
(the basis values, with the h-scaling of the derivative dofs). A contact energy P(x_proxy) then
has the exact gradient W^T dP/dx and Hessian W^T d2P/dx2 W in the dofs. Because the map is
linear, a straight step of the dofs moves every proxy point on a straight line, so a step bound
computed on the proxy's points is exact for them (high-order IPC, Ferguson et al. 2023).
"""

from __future__ import annotations

import numpy as np
import scipy.sparse as sp

from ..errors import ContactError
from ..sampling import sample_grid

__all__ = ["Proxy", "grid_triangles"]


def grid_triangles(m1, m2):
    """Two triangles per cell of an m1 x m2 point grid (row-major, index i * m2 + j), (k, 3)."""
    i, j = np.meshgrid(np.arange(m1 - 1), np.arange(m2 - 1), indexing="ij")
    a = (i * m2 + j).ravel()
    b, c, d = a + m2, a + m2 + 1, a + 1
    return np.concatenate([np.column_stack([a, b, c]), np.column_stack([a, c, d])])


class Proxy:
    """Points (n, 3) = (W @ dofs).reshape(n, 3) on a parametric sample grid of a shell.

    shell: a discretised surface with ``point_operator`` (FEM) or, without it, its nodes (FD);
    per_element: sample intervals per element and direction (FEM only).
    Attributes: W (CSR, (3 n, dof_count)), shape (m1, m2), faces (k, 3) and edges (e, 2) of the
    triangulation, weights (n,) the rest area each point stands for [length^2] (trapezoidal rule
    times the rest area element; they sum to the rest area), spacing: the longest rest edge.
    """

    def __init__(self, shell, per_element=2):
        self.per_element = int(per_element)
        if not hasattr(shell.grid, "refined"):
            raise ContactError(
                "contact needs a shell on a rectangle grid (Shell or FDShell); triangle meshes have no collision "
                "proxy yet"
            )
        if hasattr(shell, "point_operator"):
            A1, A2 = sample_grid(shell, self.per_element)
            self.W = shell.point_operator(A1.ravel(), A2.ravel()).tocsr()
        else:
            A1, A2 = np.meshgrid(shell.grid.a1, shell.grid.a2, indexing="ij")
            self.W = shell.node_operator(np.arange(shell.node_count)).tocsr()
        self.A1, self.A2 = A1, A2
        self.shape = A1.shape
        self.count = A1.size
        self.WT = self.W.T.tocsr()
        self.faces = grid_triangles(*self.shape)
        e = np.concatenate([self.faces[:, [0, 1]], self.faces[:, [1, 2]], self.faces[:, [2, 0]]])
        self.edges = np.unique(np.sort(e, axis=1), axis=0)
        rest = self.points(shell.rest_dofs)
        self.weights = self._weights(rest)
        self.spacing = float(np.linalg.norm(rest[self.edges[:, 0]] - rest[self.edges[:, 1]], axis=1).max())

    def _weights(self, rest):
        """Rest area per point: the area of the proxy's rest triangles, a third to each corner."""
        p = rest[self.faces]
        area = 0.5 * np.linalg.norm(np.cross(p[:, 1] - p[:, 0], p[:, 2] - p[:, 0]), axis=1)
        w = np.zeros(self.count)
        for k in range(3):
            np.add.at(w, self.faces[:, k], area / 3.0)
        return w

    def points(self, dofs):
        """Proxy points (n, 3) of a dof vector."""
        return (self.W @ np.asarray(dofs, dtype=float)).reshape(-1, 3)

    def gradient(self, g_points, rows=None):
        """W^T g: dofs gradient of per-point gradients g_points (n, 3) (or (len(rows), 3) for
        the points ``rows``)."""
        full = np.zeros((self.count, 3))
        if rows is None:
            full[:] = g_points
        else:
            np.add.at(full, rows, g_points)
        return self.WT @ full.ravel()

    def hessian(self, blocks, rows):
        """W^T H W for the block-diagonal point Hessian with 3 x 3 ``blocks`` (k, 3, 3) at the
        points ``rows`` (k,) (repeated rows add), CSR (dof_count, dof_count)."""
        n = self.W.shape[1]
        if len(rows) == 0:
            return sp.csr_matrix((n, n))
        uniq, inv = np.unique(rows, return_inverse=True)
        B = np.zeros((uniq.size, 3, 3))
        np.add.at(B, inv, blocks)
        idx = (3 * uniq[:, None] + np.arange(3)).ravel()
        Wa = self.W[idx]
        D = sp.bsr_matrix((B, np.arange(uniq.size), np.arange(uniq.size + 1)), shape=(3 * uniq.size, 3 * uniq.size))
        return (Wa.T @ (D.tocsr() @ Wa)).tocsr()
