"""The paper's rigidity matrix K = S^T blockdiag(M_n) S on a pattern fixed once per shell.

S = D (x) I3 maps the dofs (node_count x 3) to the five difference vectors of every node
(:meth:`~cosserat_fem.fd.stencils.DifferenceOperators.stacked`: D is (5 node_count, node_count),
row 5 n + x). The node blocks M_n of :func:`~cosserat_fem.fd.rigidity.paper_terms` have two
parts: stretch, P_n (x) I3 on the tangents (x, y in r_1, r_2; P_n symmetric 2 x 2), and bending,
W_n (x) n n^T on the second differences (p, r in r_11, r_12, r_22; W_n 3 x 3). So

    K[(i, a), (j, b)] = sum_n sum_xy D[n, x, i] P_n[x, y] D[n, y, j] delta_ab
                      + sum_n sum_pr D[n, p, i] W_n[p, r] D[n, r, j] n_a n_b,

a fixed linear map of the node weights (P_n, W_n n_a n_b) onto the entries of a scalar pattern
(node pairs in a common stencil), made once (:class:`PaperStiffness`) and applied at every step
with one sparse-dense product, instead of two general sparse products with their symbolic
phases. The pattern is structural: it keeps the entries that vanish on a flat sheet (n n^T has
zero x and y parts there), which the general product dropped, so it never changes from step to
step; the semi-implicit step adds the diagonal in place (:func:`~cosserat_fem.linalg.
shift_diagonal`), and the solver's analysis is made once per run.

Measured on 2026-12-16 (the folds, paper variant, cProfile of 10 steps on 61 x 61 nodes): K took
62 ms per step with the two products and takes 17 to 22 ms; a whole step takes about 0.13 s, of
which the factorisation and the substitution take 78 ms. Whole runs: 20 x 20 to t = 4,
9.6 -> 8.7 s; 61 x 61 to t = 0.3, 5.8 -> 4.5 s; positions within 7e-12 of the largest
displacement. ``tests/test_fd_energy.py`` checks K against S^T blockdiag(M_n) S.
"""

from __future__ import annotations

import numpy as np
import scipy.sparse as sp

__all__ = ["PaperStiffness"]


def _row_pairs(A, B):
    """Every pair of entries of A and B (CSR, same row count) in the same row: (row, column in
    A, column in B, product of the values)."""
    ca, cb = np.diff(A.indptr), np.diff(B.indptr)
    m = ca * cb
    row = np.repeat(np.arange(m.size), m)
    k = np.arange(m.sum()) - np.repeat(np.cumsum(m) - m, m)
    ia = A.indptr[row] + k // cb[row]
    ib = B.indptr[row] + k % cb[row]
    return row, A.indices[ia], B.indices[ib], A.data[ia] * B.data[ib]


class PaperStiffness:
    """K(P, W, n) of one shell's difference operators D (CSR (5 nn, nn), row 5 n + x)."""

    def __init__(self, D):
        D = sp.csr_matrix(D)
        nn = D.shape[1]
        self.node_count = nn
        rows = [D[x::5].tocsr() for x in range(5)]
        parts = []  # (kind, weight column, row, column, value) of every pair of stencil entries
        for kind, first, size in (("stretch", 0, 2), ("bending", 2, 3)):
            for x in range(size):
                for y in range(size):
                    n, i, j, v = _row_pairs(rows[first + x], rows[first + y])
                    parts.append((kind, n * size * size + x * size + y, i, j, v))
        keys = np.concatenate([i.astype(np.int64) * nn + j for _, _, i, j, _ in parts])
        pattern, position = np.unique(keys, return_inverse=True)
        self.entries = pattern.size
        pi, pj = pattern // nn, pattern % nn
        # K is symmetric; the sums of an entry and of its transpose run in different orders, so
        # the lower entries are copied from the upper ones, which makes K symmetric to the bit
        lower = pi > pj
        self._lower = np.flatnonzero(lower)
        self._mirror = np.searchsorted(pattern, pj[lower].astype(np.int64) * nn + pi[lower])
        start = 0
        maps = {"stretch": ([], [], []), "bending": ([], [], [])}
        for kind, column, i, _, v in parts:
            r, c, d = maps[kind]
            r.append(position[start : start + i.size])
            c.append(column)
            d.append(v)
            start += i.size
        self._maps = {}
        for kind, width in (("stretch", 4), ("bending", 9)):
            r, c, d = (np.concatenate(a) for a in maps[kind])
            self._maps[kind] = sp.csr_matrix((d, (r, c)), shape=(self.entries, width * nn))
        # the dof-level CSR: row 3 i + a holds, for every scalar entry e of row i in order, the
        # three columns 3 j_e + b; entry (e, a, b) sits at 9 ptr_i + 3 a cnt_i + 3 (e - ptr_i) + b
        ptr = np.searchsorted(pi, np.arange(nn + 1))
        cnt = np.diff(ptr)
        e = np.arange(self.entries)
        a = np.arange(3)[None, :, None]
        b = np.arange(3)[None, None, :]
        base = (9 * ptr[pi] + 3 * (e - ptr[pi]))[:, None, None]
        self._positions = (base + 3 * a * cnt[pi][:, None, None] + b).ravel()
        indices = np.empty(9 * self.entries, dtype=np.int32)
        indices[self._positions] = np.broadcast_to(3 * pj[:, None, None] + b, (self.entries, 3, 3)).ravel()
        self._indices = indices
        self._indptr = (9 * ptr[:-1, None] + 3 * np.arange(3)[None, :] * cnt[:, None]).ravel()
        self._indptr = np.append(self._indptr, 9 * self.entries).astype(np.int32)
        self.shape = (3 * nn, 3 * nn)

    def matrix(self, P, W, normal):
        """K, CSR (3 nn, 3 nn), for stretch weights P (nn, 2, 2), bending weights W (nn, 3, 3)
        and normals (nn, 3)."""
        nn = self.node_count
        scalar = self._maps["stretch"] @ np.asarray(P, dtype=float).reshape(nn * 4)
        outer = (normal[:, :, None] * normal[:, None, :]).reshape(nn, 1, 9)
        Y = (np.asarray(W, dtype=float).reshape(nn, 9, 1) * outer).reshape(nn * 9, 9)
        V = (self._maps["bending"] @ Y).reshape(self.entries, 3, 3)
        V[:, (0, 1, 2), (0, 1, 2)] += scalar[:, None]
        V[self._lower] = V[self._mirror].transpose(0, 2, 1)
        data = np.empty(9 * self.entries)
        data[self._positions] = V.ravel()
        K = sp.csr_matrix((data, self._indices, self._indptr), shape=self.shape)
        K.has_sorted_indices = True
        return K
