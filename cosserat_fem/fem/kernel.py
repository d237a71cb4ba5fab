"""Vectorised element kernels: elastic energy, exact gradient and tangent of a Hermite shell.

Per chunk of elements: gather the scaled local coefficients, take the five derivative vectors at
every quadrature point from the reference tables, evaluate the strain kernel
(:mod:`cosserat_fem.strain`), and map back with the same tables. No Python loop runs over
elements or over pairs of basis functions; the loops below are over chunks and quadrature points.
"""

from __future__ import annotations

import numpy as np

from ..errors import MeshError
from ..strain import curvature, metric, second_variation_blocks, strain_jacobian, strains
from .hermite import DERIVATIVES

__all__ = ["ElementKernel"]

# elements per chunk: keeps the (chunk, quadrature, 15, 15) temporaries (4 MB at 128) near the
# caches; measured on 2026-12-15, 31 x 31 assembly: 0.067 s at 128, 0.085 at 256, 0.10 at 512
CHUNK = 128
# element sizes that differ by less than this (relative) count as equal, so that a uniform grid
# built with linspace, whose sizes differ in the last bit, takes the pre-scaled tables
SIZE_RTOL = 1e-12
#: node pairs (i, j), i <= j, of an element's 4 x 4 node blocks: a symmetric element matrix is
#: computed on these only
UPPER_PAIRS = tuple((i, j) for i in range(4) for j in range(i, 4))


def _upper_pair_table(T):
    """P[(x, y, q), (pair, kind_k, kind_l)] = T[x, k, q] T[y, l, q] for k, l on the node pairs
    of :data:`UPPER_PAIRS`; T: (5, 16, nq) tables. Shape (25 nq, 160)."""
    nq = T.shape[2]
    Tn = T.reshape(5, 4, 4, nq)  # x, node, kind, q
    cols = [np.einsum("xkq,ylq->xyqkl", Tn[:, i], Tn[:, j]) for i, j in UPPER_PAIRS]
    return np.stack(cols, axis=3).reshape(25 * nq, len(UPPER_PAIRS) * 16)


def _point_hessians(ds, C, q=None, sigma=None):
    """Hessians (N, 15, 15) of the weighted energy at the points: the Gauss-Newton part
    ds^T C ds and, when q and sigma are given, the second variation sum_m sigma_m d2 s_m.

    The second variation has zero r_ij x r_kl blocks, and its (r_1, r_2) x r_ij blocks are
    w_ij M with one (N, 6, 3) block M; these are added to the Gauss-Newton product by widening
    its inner dimension: H = [ds^T, M, w (x) I] [C ds; w^T (x) I; M^T], one batched product
    (numpy's is fast only on C-contiguous operands, so both factors are built so).
    """
    N = ds.shape[0]
    exact = sigma is not None
    k = 12 if exact else 6
    L = np.zeros((N, 15, k))
    R = np.zeros((N, k, 15))
    L[:, :, 0:6] = np.swapaxes(ds, 1, 2)
    np.matmul(C, ds, out=R[:, 0:6])
    if not exact:
        return np.matmul(L, R)
    H6, M, w = second_variation_blocks(q, sigma)
    eye = np.eye(3)
    L[:, 0:6, 6:9] = M
    L.reshape(N, 5, 3, k)[:, 2:5, :, 9:12] = w[:, :, None, None] * eye  # L[(ij, a), 9 + c] = w_ij d_ac
    R.reshape(N, k, 5, 3)[:, 6:9, 2:5, :] = w[:, None, :, None] * eye[:, None, :]  # R[6 + c, (ij, b)] = w_ij d_cb
    R[:, 9:12, 0:6] = np.swapaxes(M, 1, 2)
    H = np.matmul(L, R)
    H[:, 0:6, 0:6] += H6
    return H


class ElementKernel:
    """Energy, gradient and tangent of one :class:`~cosserat_fem.fem.shell.Shell`."""

    def __init__(self, shell, tables, weights):
        self.shell = shell
        self.elements = shell.elements
        self.element_dofs = shell.element_dofs
        self.kind_scale = shell._kind_scale  # (nel, 4)
        self.pattern = shell.pattern
        hx, hy = shell.element_sizes.T
        # reference tables of the five derivatives, shape (5, 16, nq), and their physical scaling
        self.T = np.stack([tables[pq] for pq in DERIVATIVES])
        self.N0 = tables[(0, 0)]  # values of the 16 reference functions, (16, nq)
        self.inv_h = np.stack([1.0 / (hx**p * hy**q) for p, q in DERIVATIVES], axis=1)  # (nel, 5)
        self.nq = weights.size
        ne = self.elements.shape[0]
        self.chunks = [slice(i, min(i + CHUNK, ne)) for i in range(0, ne, CHUNK)]
        # Where every element of a chunk has the same size (always, on a uniform grid) the
        # physical scalings are folded into the tables once: T_s[x, k, q] = T[x, k, q] / h_x * c_k
        self._scaled = {}
        for i, ch in enumerate(self.chunks):
            sizes = shell.element_sizes[ch]
            if np.all(np.abs(sizes - sizes[0]) <= SIZE_RTOL * sizes[0]):
                kind = np.tile(self.kind_scale[ch.start], 4)  # (16,)
                self._scaled[i] = self.T * self.inv_h[ch.start][:, None, None] * kind[None, :, None]
        self._pair_tables = {}
        by_bytes = {}
        for i, Ts in self._scaled.items():
            key = Ts.tobytes()
            if key not in by_bytes:
                by_bytes[key] = _upper_pair_table(Ts)
            self._pair_tables[i] = by_bytes[key]
        # rest state at the quadrature points
        q0 = self.derivative_vectors(shell.rest_dofs, slice(0, ne))  # (ne*nq, 5, 3)
        G0 = metric(q0[:, 0], q0[:, 1])
        det = G0[:, 0] * G0[:, 2] - G0[:, 1] ** 2
        bad = ~(det > 1e-14 * np.max(np.abs(G0)) ** 2)
        if np.any(bad):
            e = np.unique(np.nonzero(bad)[0] // self.nq)
            raise MeshError(
                f"the rest parametrisation is degenerate (det G0 <= 0) in {e.size} element(s), "
                f"first element {e[0]}: r_1 and r_2 must be independent everywhere on Omega"
            )
        B0, _ = curvature(*(q0[:, i] for i in range(5)))
        Ginv = np.empty((G0.shape[0], 2, 2))
        Ginv[:, 0, 0], Ginv[:, 1, 1] = G0[:, 2] / det, G0[:, 0] / det
        Ginv[:, 0, 1] = Ginv[:, 1, 0] = -G0[:, 1] / det
        self.G0, self.B0 = G0, B0
        self.Q = shell.material.quadratic_form(Ginv)  # (ne*nq, 6, 6)
        # rest area element times quadrature weight and parametric Jacobian, (ne*nq,)
        self.dA0 = (np.sqrt(det).reshape(ne, self.nq) * (hx * hy)[:, None] * weights[None, :]).ravel()
        self.rest_area = self.dA0.sum()

    # ----------------------------------------------------------------------------------------
    def local_coefficients(self, dofs, elements):
        """Scaled element coefficients, shape (len(elements), 16, 3)."""
        n = self.shell.node_count
        nodal = dofs.reshape(n, 4, 3)
        c = nodal[self.elements[elements]] * self.kind_scale[elements][:, None, :, None]
        return c.reshape(-1, 16, 3)

    def derivative_vectors(self, dofs, chunk, index=None):
        """(r_1, r_2, r_11, r_12, r_22) at the quadrature points of a chunk, (n*nq, 5, 3)."""
        Ts = self._scaled.get(index)
        if Ts is not None:
            c = dofs.reshape(self.shell.node_count, 4, 3)[self.elements[chunk]].reshape(-1, 16, 3)
            q = np.einsum("ekc,akq->eqac", c, Ts, optimize=True)
        else:
            c = self.local_coefficients(dofs, chunk)
            q = np.einsum("ekc,akq->eqac", c, self.T, optimize=True) * self.inv_h[chunk][:, None, :, None]
        return q.reshape(-1, 5, 3)

    def _rows(self, chunk):
        return slice(chunk.start * self.nq, chunk.stop * self.nq)

    def energy(self, dofs):
        total = 0.0
        for i, chunk in enumerate(self.chunks):
            rows = self._rows(chunk)
            q = self.derivative_vectors(dofs, chunk, i)
            s = strains(q, self.G0[rows], self.B0[rows])
            W = np.einsum("ni,nij,nj->n", s, self.Q[rows], s)
            total += W @ self.dA0[rows]
        return float(total)

    def area(self, dofs):
        total = 0.0
        for i, chunk in enumerate(self.chunks):
            rows = self._rows(chunk)
            q = self.derivative_vectors(dofs, chunk, i)
            a = np.linalg.norm(np.cross(q[:, 0], q[:, 1]), axis=1)
            det0 = self.G0[rows, 0] * self.G0[rows, 2] - self.G0[rows, 1] ** 2
            total += (a / np.sqrt(det0)) @ self.dA0[rows]
        return float(total)

    def area_ratios(self, dofs):
        """Local area ratio dA / dA0 at every quadrature point, (ne*nq,)."""
        out = []
        for i, chunk in enumerate(self.chunks):
            rows = self._rows(chunk)
            q = self.derivative_vectors(dofs, chunk, i)
            det0 = self.G0[rows, 0] * self.G0[rows, 2] - self.G0[rows, 1] ** 2
            out.append(np.linalg.norm(np.cross(q[:, 0], q[:, 1]), axis=1) / np.sqrt(det0))
        return np.concatenate(out)

    def weighted_mass(self, density):
        """Sparse matrix of integral rho N_k N_l dA0 (times the 3 x 3 identity) for a density
        rho [mass/area] given at the quadrature points, (ne*nq,). CSR (dof_count, dof_count)."""
        data = self.pattern.zeros()
        eye = np.eye(3)
        for chunk in self.chunks:
            n = chunk.stop - chunk.start
            w = (density * self.dA0)[self._rows(chunk)].reshape(n, self.nq)
            N = self.N0[None, :, :] * np.tile(self.kind_scale[chunk], 4)[:, :, None]  # (n, 16, nq)
            Ms = np.einsum("ekq,elq,eq->ekl", N, N, w, optimize=True).reshape(n, 4, 4, 4, 4)
            blocks = np.stack([Ms[:, i, :, j, :] for i, j in UPPER_PAIRS], axis=1)  # (n, 10, 4, 4)
            blocks = (blocks[:, :, :, None, :, None] * eye[None, None, None, :, None, :]).reshape(
                n, len(UPPER_PAIRS), 12, 12
            )
            self.pattern.add_symmetric(data, chunk, blocks, UPPER_PAIRS)
        return self.pattern.to_csr(data)

    def weighted_tensor_mass(self, D):
        """Sparse matrix of sum_q N_k(q) N_l(q) D_q over the quadrature points, for a symmetric
        3 x 3 tensor D_q per point, (ne*nq, 3, 3), already weighted (it carries the quadrature
        weight and area element). This is P^T blockdiag(D) P with P the point-value operator,
        assembled element by element. CSR (dof_count, dof_count)."""
        data = self.pattern.zeros()
        D = np.asarray(D, dtype=float)
        nq, m = self.nq, len(UPPER_PAIRS)
        N0 = self.N0.reshape(4, 4, nq)  # node, kind, q
        # table PN[q, (pair, k, l)] = N_k(q) N_l(q) on the upper node pairs
        PN = np.stack([np.einsum("kq,lq->qkl", N0[i], N0[j]) for i, j in UPPER_PAIRS], axis=1).reshape(nq, m * 16)
        for chunk in self.chunks:
            n = chunk.stop - chunk.start
            Dq = D[self._rows(chunk)].reshape(n, nq, 9).transpose(0, 2, 1).reshape(n * 9, nq)
            K = (Dq @ PN).reshape(n, 3, 3, m, 4, 4)  # e, a, b, pair, k, l
            sc = self.kind_scale[chunk]
            K *= sc[:, None, None, None, :, None] * sc[:, None, None, None, None, :]
            self.pattern.add_symmetric(data, chunk, K.transpose(0, 3, 4, 1, 5, 2), UPPER_PAIRS)
        return self.pattern.to_csr(data)

    def _to_element_vector(self, gq, chunk, index):
        """(n*nq, 5, 3) weighted variable gradients -> element dof vectors (n, 48)."""
        n = chunk.stop - chunk.start
        gq = gq.reshape(n, self.nq, 5, 3)
        Ts = self._scaled.get(index)
        if Ts is not None:
            return np.einsum("eqac,akq->ekc", gq, Ts, optimize=True).reshape(n, 48)
        gq = gq * self.inv_h[chunk][:, None, :, None]
        ge = np.einsum("eqac,akq->ekc", gq, self.T, optimize=True).reshape(n, 4, 4, 3)
        ge *= self.kind_scale[chunk][:, None, :, None]
        return ge.reshape(n, 48)

    def _element_matrices(self, H, chunk, index):
        """Point Hessians (n*nq, 15, 15) -> the element's upper node blocks, a strided view of
        shape (n, 10, 4, 3, 4, 3) (pair, kind, component, kind, component), node pairs as
        :data:`UPPER_PAIRS` (the lower blocks are their transposes).

        K[e, ka, lb] = sum_{q, x, y} T[x, k, q] T[y, l, q] H[e, q, xa, yb] as one matrix
        product with the fixed table P[(x, y, q), (k, l)], restricted to node(k) <= node(l).
        The product's rows are (e, a, b) and its columns (pair, k, l); the blocks are returned as
        a strided view of it, which the scatter reads without another copy.
        """
        n = chunk.stop - chunk.start
        nq = self.nq
        H = H.reshape(n, nq, 5, 3, 5, 3)
        P = self._pair_tables.get(index)
        if P is None:
            ih = self.inv_h[chunk]
            H = H * (ih[:, None, :, None, None, None] * ih[:, None, None, None, :, None])
            P = self._pair_tables.setdefault(None, _upper_pair_table(self.T))
        Hr = H.transpose(0, 3, 5, 2, 4, 1).reshape(n * 9, 25 * nq)
        K = (Hr @ P).reshape(n, 3, 3, len(UPPER_PAIRS), 4, 4)  # e, a, b, pair, kind_k, kind_l
        if index not in self._scaled:
            sc = self.kind_scale[chunk]  # (n, 4) per kind
            K *= sc[:, None, None, None, :, None] * sc[:, None, None, None, None, :]
        return K.transpose(0, 3, 4, 1, 5, 2).reshape(n, len(UPPER_PAIRS), 4, 3, 4, 3)

    def _point_terms(self, dofs, chunk, index, kind):
        """Energy, weighted variable gradients (n*nq, 5, 3) and, unless kind is None, weighted
        15 x 15 Hessians of W dA0 (n*nq, 15, 15) at the quadrature points of a chunk."""
        rows = self._rows(chunk)
        q = self.derivative_vectors(dofs, chunk, index)
        s, ds = strain_jacobian(q, self.G0[rows], self.B0[rows])
        Q2 = 2.0 * self.Q[rows]
        sigma = np.einsum("nij,nj->ni", Q2, s)  # dW/ds
        dA0 = self.dA0[rows]
        energy = 0.5 * np.einsum("ni,ni->n", s, sigma) @ dA0
        sigma *= dA0[:, None]  # from here on, everything is weighted by dA0
        gq = np.einsum("nm,nmv->nv", sigma, ds).reshape(-1, 5, 3)
        if kind is None:
            return energy, gq, None
        if kind not in ("exact", "gauss-newton", "projected"):
            raise ValueError(f"kind must be 'exact', 'gauss-newton' or 'projected', got {kind!r}")
        Q2 *= dA0[:, None, None]
        if kind == "gauss-newton":
            H = _point_hessians(ds, Q2)
        else:
            H = _point_hessians(ds, Q2, q, sigma)
        if kind == "projected":
            lam, V = np.linalg.eigh(H)
            H = np.einsum("nij,nj,nkj->nik", V, np.maximum(lam, 0.0), V)
        return energy, gq, H

    def gradient(self, dofs):
        """(E, dE/ddofs)."""
        energy, g, _ = self.assemble(dofs, kind=None)
        return energy, g

    def hessian(self, dofs, kind="exact"):
        return self.assemble(dofs, kind=kind)[2]

    def assemble(self, dofs, kind="exact"):
        """(E, dE/ddofs, tangent CSR or None when kind is None) in one pass over the elements."""
        energy = 0.0
        parts = []
        data = None if kind is None else self.pattern.zeros()
        for i, chunk in enumerate(self.chunks):
            e, gq, H = self._point_terms(dofs, chunk, i, kind)
            energy += e
            parts.append(self._to_element_vector(gq, chunk, i))
            if H is not None:
                self.pattern.add_symmetric(data, chunk, self._element_matrices(H, chunk, i), UPPER_PAIRS)
        g = self.pattern.scatter_vector(np.concatenate(parts), self.element_dofs, self.shell.dof_count)
        return float(energy), g, (None if data is None else self.pattern.to_csr(data))
