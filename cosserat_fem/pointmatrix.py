"""Sparse matrices sum_q L_q^T B_q R_q of per-point 3 x 3 tensors between point operators.

A load whose force density at the quadrature points depends on the surface's derivatives there
(a fluid stream: the normal r_1 x r_2) has a stiffness P^T blockdiag(B_1) P_1 + P^T
blockdiag(B_2) P_2, with P, P_1, P_2 the point operators of the value and the two first
derivatives (sparse (3 m, dof_count), m points). SciPy's sparse products take 80 ms for one such
matrix at 21 x 16 Hermite nodes (4,800 points), twice a tangent; this builds the pattern once and
then only a batched product and a bincount (:class:`PointTensorMatrix`).

It relies only on the operators: the points are grouped by the dofs their rows touch (the points
of one element touch the same ones), and every row of component a must be the row of component 0
moved by a columns (the dofs of a node's three components are consecutive, as in every
discretisation of this package). Where that does not hold the plain sparse products are used.
Units as the tensors'; shapes in the docstrings.
"""

from __future__ import annotations

import numpy as np
import scipy.sparse as sp

__all__ = ["PointTensorMatrix"]


def _scalar_rows(ops):
    """For operators (3 m, n) whose rows of component a are those of component 0 moved by a
    columns: (columns (m, width) padded with -1, values (len(ops), m, width)) over the union of
    each point's component-0 columns; None when the operators are not of that form."""
    ops = [sp.csr_matrix(op) for op in ops]
    m3, n = ops[0].shape
    if m3 % 3 or any(op.shape != (m3, n) for op in ops):
        return None
    m = m3 // 3
    for op in ops:
        op.sum_duplicates()
        op.sort_indices()
        rows = [op[a::3] for a in range(3)]
        for a in (1, 2):
            if not (
                np.array_equal(rows[a].indptr, rows[0].indptr)
                and np.array_equal(rows[a].indices, rows[0].indices + a)
                and np.array_equal(rows[a].data, rows[0].data)
            ):
                return None
    scalar = [op[0::3].tocsr() for op in ops]
    union = (abs(scalar[0]) + sum(abs(s) for s in scalar[1:])).tocsr()
    union.sort_indices()
    width = int(np.diff(union.indptr).max(initial=0))
    cols = np.full((m, width), -1, dtype=np.int64)
    values = np.zeros((len(ops), m, width))
    counts = np.diff(union.indptr)
    slot = np.arange(union.nnz) - np.repeat(union.indptr[:-1], counts)
    row = np.repeat(np.arange(m), counts)
    cols[row, slot] = union.indices
    ukeys = row * n + union.indices  # sorted: CSR order
    for i, op in enumerate(scalar):
        op = op.tocoo()
        at = np.searchsorted(ukeys, op.row.astype(np.int64) * n + op.col)
        values[i, op.row, at - union.indptr[op.row]] = op.data
    return cols, values


class PointTensorMatrix:
    """sum_q L_q^T B_q R_q for point operators L and R_j (sparse (3 m, dof_count)) and 3 x 3
    tensors per point, fast when called many times with new tensors.

    left: the operator L; right: the operators R_1, R_2, ...; pattern: a CSR matrix
    (dof_count, dof_count) whose pattern the result should have (that of the tangent, so that it
    adds on its values) if it holds every coupling, else the result has a pattern of its own.
    """

    def __init__(self, left, right, pattern=None):
        self.shape = (left.shape[1], left.shape[1])
        self.left, self.right = sp.csr_matrix(left), [sp.csr_matrix(r) for r in right]
        rows = _scalar_rows([left, *right])
        self.fast = rows is not None
        if self.fast:
            self._plan(*rows, pattern)

    def _plan(self, cols, values, pattern):
        m, width = cols.shape
        # group the points by their column sets (an element's points share its dofs)
        keys, group = np.unique(cols, axis=0, return_inverse=True)
        group = group.reshape(-1)
        size = np.bincount(group)
        order = np.argsort(group, kind="stable")
        slot = np.arange(m) - np.repeat(np.cumsum(size) - size, size)
        points = np.full((keys.shape[0], int(size.max())), m, dtype=np.int64)  # m: a zero point
        points[group[order], slot] = order
        self._points = points.reshape(-1)
        # the scalar rows in group order, a zero row for the padding: the left operator's as
        # (groups, width, points) for the product, the right ones' as (slots, operators, width)
        values = np.concatenate([values, np.zeros((values.shape[0], 1, width))], axis=1)[:, self._points]
        self._left = np.ascontiguousarray(values[0].reshape(points.shape + (width,)).transpose(0, 2, 1))
        self._right = np.ascontiguousarray(values[1:].transpose(1, 0, 2))
        self._groups = points.shape
        # entry (g, k, a, b, l) of the product: row keys[g, k] + a, column keys[g, l] + b
        valid = keys >= 0
        r = keys[:, :, None, None, None] + np.arange(3)[None, None, :, None, None]
        c = keys[:, None, None, None, :] + np.arange(3)[None, None, None, :, None]
        shape = (keys.shape[0], width, 3, 3, width)
        r, c = np.broadcast_to(r, shape), np.broadcast_to(c, shape)
        ok = np.broadcast_to(valid[:, :, None, None, None] & valid[:, None, None, None, :], shape)
        n = self.shape[0]
        key = np.where(ok, r * n + c, -1).reshape(-1)
        wanted = np.unique(np.concatenate([key[key >= 0], (c * n + r)[ok].reshape(-1)]))  # symmetric
        target = None
        if pattern is not None:
            P = sp.csr_matrix(pattern)
            if P.shape == self.shape and P.has_sorted_indices:
                prow = np.repeat(np.arange(n, dtype=np.int64), np.diff(P.indptr))
                pkeys = prow * n + P.indices
                at = np.searchsorted(pkeys, wanted)
                if np.all(at < pkeys.size) and np.array_equal(pkeys[np.minimum(at, pkeys.size - 1)], wanted):
                    target = (pkeys, P.indices, P.indptr)
        if target is None:
            rows_w, cols_w = wanted // n, wanted % n
            own = sp.csr_matrix((np.ones(wanted.size), (rows_w, cols_w)), shape=self.shape)
            own.sort_indices()
            prow = np.repeat(np.arange(n, dtype=np.int64), np.diff(own.indptr))
            target = (prow * n + own.indices, own.indices, own.indptr)
        pkeys, self._indices, self._indptr = target
        nnz = pkeys.size
        pos = np.full(key.size, nnz, dtype=np.intp)  # nnz: the slot of the padding
        pos[key >= 0] = np.searchsorted(pkeys, key[key >= 0])
        self._pos = pos
        tkey = np.where(ok, c * n + r, -1).reshape(-1)
        tpos = np.full(key.size, nnz, dtype=np.intp)
        tpos[tkey >= 0] = np.searchsorted(pkeys, tkey[tkey >= 0])
        self._tpos = tpos
        self._nnz = nnz

    def __call__(self, tensors, *, symmetric=False):
        """tensors: one (m, 3, 3) array per right operator, weights included. Returns the CSR
        matrix (dof_count, dof_count); ``symmetric``: its symmetric part instead."""
        if not self.fast:
            K = sum(self.left.T @ (_block_diag(B) @ R) for B, R in zip(tensors, self.right))
            return (0.5 * (K + K.T) if symmetric else K).tocsr()
        g, count = self._groups
        width = self._left.shape[1]
        B = np.stack([np.asarray(T, dtype=float).reshape(-1, 9) for T in tensors], axis=2)  # (m, 9, operators)
        B = np.concatenate([B, np.zeros((1,) + B.shape[1:])])[self._points]
        M = np.matmul(B, self._right).reshape(g, count, 9 * width)  # (a, b), l for every slot
        K = np.matmul(self._left, M)  # (g, k, (a, b, l))
        flat = K.reshape(-1)
        if symmetric:
            data = 0.5 * (
                np.bincount(self._pos, weights=flat, minlength=self._nnz + 1)
                + np.bincount(self._tpos, weights=flat, minlength=self._nnz + 1)
            )
        else:
            data = np.bincount(self._pos, weights=flat, minlength=self._nnz + 1)
        out = sp.csr_matrix((data[: self._nnz], self._indices, self._indptr), shape=self.shape)
        out.has_sorted_indices = True
        return out


def _block_diag(blocks):
    """blockdiag of (m, 3, 3) blocks, CSR (3 m, 3 m)."""
    n = blocks.shape[0]
    rows = np.repeat(np.arange(3 * n), 3)
    cols = (3 * np.arange(n)[:, None, None] + np.zeros((1, 3, 1), int) + np.arange(3)[None, None, :]).reshape(-1)
    return sp.csr_matrix((np.asarray(blocks, dtype=float).reshape(-1), (rows, cols)), shape=(3 * n, 3 * n))
