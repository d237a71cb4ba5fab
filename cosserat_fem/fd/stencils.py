"""Difference operators of the finite-difference schemes, as sparse matrices on node arrays.

A nodal field f of shape (node_count,) (node = k * n2 + l, k along a1, l along a2) maps to
``D @ f`` = the difference approximation of a partial derivative at every node. Vector fields
X (node_count, 3) map the same way, ``D @ X``.

Variants (module docstring of :mod:`cosserat_fem.fd` tells the story):

- ``"paper"``: forward first differences, central second differences, forward-forward mixed
  difference; a difference that needs a node outside the grid is dropped (its row is zero).
  Orders: D_1, D_2, D_12 O(h) inside; D_11, D_22 O(h^2) inside; dropped rows are O(1) wrong.
- ``"one-sided"`` (also used by ``"conservative"``): central differences inside, second-order
  one-sided three- and four-point stencils on the borders, the same on all four sides. Every
  operator is O(h^2) everywhere.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp

from ..errors import MeshError

__all__ = ["DifferenceOperators", "difference_operators", "STENCILS", "grid_spacing"]

STENCILS = ("paper", "one-sided")


def grid_spacing(coords, name):
    """The uniform spacing of a 1-D node coordinate array [parameter units]; MeshError if the
    spacing varies (the stencils below are the uniform-grid ones)."""
    d = np.diff(np.asarray(coords, dtype=float))
    h = float(d.mean())
    if not np.allclose(d, h, rtol=1e-9, atol=0.0):
        raise MeshError(
            f"the finite-difference shell needs a uniform grid: the {name} spacing varies from {d.min():g} to "
            f"{d.max():g}; use cosserat_fem.rectangle(...)"
        )
    return h


def _forward(n, h):
    """(f[k+1] - f[k]) / h; the last row (needs node n) is dropped."""
    k = np.arange(n - 1)
    return sp.csr_matrix((np.r_[-np.ones(n - 1), np.ones(n - 1)] / h, (np.r_[k, k], np.r_[k, k + 1])), shape=(n, n))


def _central_second(n, h, borders):
    """(f[k+1] - 2 f[k] + f[k-1]) / h^2 inside; borders: None (rows dropped) or one-sided
    (2 f0 - 5 f1 + 4 f2 - f3) / h^2, second order."""
    rows, cols, vals = [], [], []
    for k in range(1, n - 1):
        rows += [k, k, k]
        cols += [k - 1, k, k + 1]
        vals += [1.0, -2.0, 1.0]
    if borders == "one-sided":
        w = [2.0, -5.0, 4.0, -1.0]
        rows += [0] * 4 + [n - 1] * 4
        cols += [0, 1, 2, 3] + [n - 1, n - 2, n - 3, n - 4]
        vals += w + w
    return sp.csr_matrix((np.array(vals) / h**2, (rows, cols)), shape=(n, n))


def _central_first(n, h):
    """(f[k+1] - f[k-1]) / (2h) inside, (-3 f0 + 4 f1 - f2) / (2h) and its mirror on the
    borders: second order everywhere."""
    rows, cols, vals = [], [], []
    for k in range(1, n - 1):
        rows += [k, k]
        cols += [k - 1, k + 1]
        vals += [-1.0, 1.0]
    rows += [0, 0, 0, n - 1, n - 1, n - 1]
    cols += [0, 1, 2, n - 1, n - 2, n - 3]
    vals += [-3.0, 4.0, -1.0, 3.0, -4.0, 1.0]
    return sp.csr_matrix((np.array(vals) / (2.0 * h), (rows, cols)), shape=(n, n))


@dataclass(frozen=True)
class DifferenceOperators:
    """The five difference operators of one stencil set on one grid, each CSR
    (node_count, node_count): d1 ~ d/da1, d2 ~ d/da2, d11, d12, d22 ~ second derivatives
    [1/parameter^order]. ``dropped`` (node_count, 5) bool marks rows that were dropped (zero)
    because the stencil needed a node outside the grid (only for ``"paper"``)."""

    stencil: str
    d1: sp.csr_matrix
    d2: sp.csr_matrix
    d11: sp.csr_matrix
    d12: sp.csr_matrix
    d22: sp.csr_matrix
    dropped: np.ndarray

    @property
    def all(self):
        """(d1, d2, d11, d12, d22), the order of the derivative vectors q = (r_1, r_2, r_11,
        r_12, r_22)."""
        return (self.d1, self.d2, self.d11, self.d12, self.d22)

    def by_order(self, p, q):
        """The operator of d^(p+q) / da1^p da2^q for p + q <= 2 (identity for p = q = 0)."""
        table = {(1, 0): self.d1, (0, 1): self.d2, (2, 0): self.d11, (1, 1): self.d12, (0, 2): self.d22}
        if (p, q) == (0, 0):
            return sp.identity(self.d1.shape[0], format="csr")
        if (p, q) not in table:
            raise MeshError(f"finite differences give derivatives up to order 2 (p + q <= 2), got p={p}, q={q}")
        return table[(p, q)]

    def stacked(self):
        """All five operators interleaved, CSR (5 node_count, node_count), row 5 node + x."""
        n = self.d1.shape[0]
        big = sp.vstack(self.all, format="csr")
        order = (np.arange(5)[None, :] * n + np.arange(n)[:, None]).ravel()
        return big[order]


def difference_operators(grid, stencil):
    """The :class:`DifferenceOperators` of ``stencil`` ("paper" or "one-sided") on a uniform
    :class:`~cosserat_fem.Grid` with at least 4 nodes along each direction."""
    if stencil not in STENCILS:
        raise MeshError(f"stencil must be one of {STENCILS}, got {stencil!r}")
    n1, n2 = grid.shape
    if n1 < 4 or n2 < 4:
        raise MeshError(
            f"the finite-difference shell needs at least 4 x 4 nodes (4-point border stencils), got {n1} x {n2}"
        )
    h1 = grid_spacing(grid.a1, "a1")
    h2 = grid_spacing(grid.a2, "a2")
    I1, I2 = sp.identity(n1, format="csr"), sp.identity(n2, format="csr")
    if stencil == "paper":
        f1, f2 = _forward(n1, h1), _forward(n2, h2)
        s1, s2 = _central_second(n1, h1, None), _central_second(n2, h2, None)
    else:
        f1, f2 = _central_first(n1, h1), _central_first(n2, h2)
        s1, s2 = _central_second(n1, h1, "one-sided"), _central_second(n2, h2, "one-sided")
    ops = [sp.kron(f1, I2), sp.kron(I1, f2), sp.kron(s1, I2), sp.kron(f1, f2), sp.kron(I1, s2)]
    ops = [sp.csr_matrix(o) for o in ops]
    dropped = np.column_stack([np.diff(o.indptr) == 0 for o in ops])
    return DifferenceOperators(stencil, *ops, dropped=dropped)
