"""Energy, gradient and tangent of a shell on any element that gives derivative tables.

The element's whole part is one :class:`ElementTables`: for every element, the parametric
derivatives (r_1, r_2, r_11, r_12, r_22 factors) of its local basis functions at its quadrature
points, their values, the quadrature weights in the parameter plane and the global dofs of the
local ones. Everything else here is the same strain and material code as on the rectangles
(:mod:`cosserat_fem.strain`, ``material.quadratic_form``): this kernel does not know the element.
It is written plainly (batched einsum per chunk of elements), not tuned like the rectangles'
:mod:`cosserat_fem.fem.kernel`.

Local dofs of an element are (local function j, component c), flattened as 3 j + c, and the
global dof of that pair is ``element_dofs[e, 3 j + c]``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp

from ..errors import MeshError
from ..strain import curvature, metric, strain_jacobian, strain_second_variation, strains

__all__ = ["ElementTables", "TableKernel"]

#: elements per chunk: keeps the (chunk, quadrature, 15, 15) temporaries small
CHUNK = 64


@dataclass(frozen=True)
class ElementTables:
    """What an element gives the kernel, for ``n`` elements of ``k`` local functions at ``nq``
    quadrature points each.

    values: (n, k, nq) basis values; derivatives: (n, 5, k, nq) the parametric derivatives
    d/da1, d/da2, d2/da1^2, d2/da1da2, d2/da2^2 of the basis; weights: (n, nq) quadrature weight
    times the parametric area [length^2 of (a1, a2)]; element_dofs: (n, 3 k) global dofs;
    dof_count: int.
    """

    values: np.ndarray
    derivatives: np.ndarray
    weights: np.ndarray
    element_dofs: np.ndarray
    dof_count: int


class TableKernel:
    """The shell's energy and its derivatives from :class:`ElementTables`, for a material and a
    rest dof vector."""

    def __init__(self, tables, material, rest_dofs):
        self.t = tables
        n, k, nq = tables.values.shape
        self.k, self.nq = k, nq
        self.chunks = [slice(a, min(a + CHUNK, n)) for a in range(0, n, CHUNK)]
        q0 = np.concatenate([self.derivative_vectors(rest_dofs, c) for c in self.chunks])
        G0 = metric(q0[:, 0], q0[:, 1])
        det = G0[:, 0] * G0[:, 2] - G0[:, 1] ** 2
        bad = ~(det > 1e-14 * np.max(np.abs(G0)) ** 2)
        if np.any(bad):
            e = np.unique(np.nonzero(bad)[0] // nq)
            raise MeshError(
                f"the rest parametrisation is degenerate (det G0 <= 0) in {e.size} element(s), first element "
                f"{e[0]}: r_1 and r_2 must be independent everywhere on Omega"
            )
        self.B0, _ = curvature(*(q0[:, i] for i in range(5)))
        self.G0 = G0
        Ginv = np.empty((G0.shape[0], 2, 2))
        Ginv[:, 0, 0], Ginv[:, 1, 1] = G0[:, 2] / det, G0[:, 0] / det
        Ginv[:, 0, 1] = Ginv[:, 1, 0] = -G0[:, 1] / det
        self.Q = material.quadratic_form(Ginv)
        self.dA0 = np.sqrt(det) * tables.weights.ravel()  # (n nq,) rest area weights
        self.rest_area = float(self.dA0.sum())
        # CSR pattern of the element matrices: position of every (e, row, col) entry
        dofs = tables.element_dofs
        m = dofs.shape[1]
        rows = np.repeat(dofs, m, axis=1).ravel()
        cols = np.tile(dofs, (1, m)).ravel()
        key = rows.astype(np.int64) * tables.dof_count + cols
        uniq, self._position = np.unique(key, return_inverse=True)
        self._indices = (uniq % tables.dof_count).astype(np.int32)
        self._indptr = np.searchsorted(uniq // tables.dof_count, np.arange(tables.dof_count + 1)).astype(np.int32)
        self._nnz = uniq.size

    # ----------------------------------------------------------------------------------------
    def _rows(self, chunk):
        return slice(chunk.start * self.nq, chunk.stop * self.nq)

    def local(self, dofs, chunk):
        """Local coefficients of the elements of a chunk, (n, k, 3)."""
        return np.asarray(dofs)[self.t.element_dofs[chunk]].reshape(-1, self.k, 3)

    def derivative_vectors(self, dofs, chunk):
        """(r_1, r_2, r_11, r_12, r_22) at the quadrature points of a chunk, (n nq, 5, 3)."""
        c = self.local(dofs, chunk)
        return np.einsum("ejc,exjq->eqxc", c, self.t.derivatives[chunk], optimize=True).reshape(-1, 5, 3)

    def energy(self, dofs):
        total = 0.0
        for chunk in self.chunks:
            r = self._rows(chunk)
            s = strains(self.derivative_vectors(dofs, chunk), self.G0[r], self.B0[r])
            total += np.einsum("ni,nij,nj->n", s, self.Q[r], s) @ self.dA0[r]
        return float(total)

    def area_ratios(self, dofs):
        """dA / dA0 at every quadrature point, (n nq,)."""
        out = []
        for chunk in self.chunks:
            r = self._rows(chunk)
            q = self.derivative_vectors(dofs, chunk)
            det0 = self.G0[r, 0] * self.G0[r, 2] - self.G0[r, 1] ** 2
            out.append(np.linalg.norm(np.cross(q[:, 0], q[:, 1]), axis=1) / np.sqrt(det0))
        return np.concatenate(out)

    def area(self, dofs):
        return float(self.area_ratios(dofs) @ self.dA0)

    def assemble(self, dofs, kind="exact"):
        """(E, dE/ddofs, tangent CSR or None when kind is None)."""
        if kind not in (None, "exact", "gauss-newton", "projected"):
            raise MeshError(f"kind must be 'exact', 'gauss-newton', 'projected' (or None: no tangent), got {kind!r}")
        energy = 0.0
        g = np.zeros(self.t.dof_count)
        data = None if kind is None else np.zeros(self._nnz)
        m = 3 * self.k
        for chunk in self.chunks:
            n = chunk.stop - chunk.start
            r = self._rows(chunk)
            D = self.t.derivatives[chunk]  # (n, 5, k, nq)
            q = self.derivative_vectors(dofs, chunk)
            s, ds = strain_jacobian(q, self.G0[r], self.B0[r])
            Q2 = 2.0 * self.Q[r]
            sigma = np.einsum("nij,nj->ni", Q2, s)
            dA0 = self.dA0[r]
            energy += 0.5 * np.einsum("ni,ni->n", s, sigma) @ dA0
            sigma *= dA0[:, None]
            gq = np.einsum("nm,nmv->nv", sigma, ds).reshape(n, self.nq, 5, 3)
            ge = np.einsum("eqxc,exjq->ejc", gq, D, optimize=True).reshape(n, m)
            g += np.bincount(self.t.element_dofs[chunk].ravel(), weights=ge.ravel(), minlength=self.t.dof_count)
            if kind is None:
                continue
            H = np.einsum("nmv,nmw->nvw", ds, np.einsum("nml,nlw->nmw", Q2 * dA0[:, None, None], ds))
            if kind != "gauss-newton":
                H += strain_second_variation(q, sigma)
            if kind == "projected":
                lam, V = np.linalg.eigh(H)
                H = np.einsum("nij,nj,nkj->nik", V, np.maximum(lam, 0.0), V)
            H = H.reshape(n, self.nq, 5, 3, 5, 3)  # e, q, x, a, y, b
            A = np.einsum("eqxayb,eylq->eqxabl", H, D, optimize=True)
            K = np.einsum("exjq,eqxabl->ejalb", D, A, optimize=True).reshape(n, m * m)
            pos = self._position[chunk.start * m * m : chunk.stop * m * m]
            data += np.bincount(pos, weights=K.ravel(), minlength=self._nnz)
        if data is None:
            return float(energy), g, None
        A = sp.csr_matrix((data, self._indices, self._indptr), shape=(self.t.dof_count,) * 2)
        A.has_sorted_indices = True
        return float(energy), g, A

    def weighted_tensor_mass(self, D):
        """sum over the quadrature points of N_k N_l D_q (D: (n nq, 3, 3), weights included),
        CSR (dof_count, dof_count)."""
        D = np.asarray(D, dtype=float)
        data = np.zeros(self._nnz)
        m = 3 * self.k
        for chunk in self.chunks:
            n = chunk.stop - chunk.start
            N = self.t.values[chunk]  # (n, k, nq)
            Dq = D[self._rows(chunk)].reshape(n, self.nq, 3, 3)
            K = np.einsum("ejq,eqab,elq->ejalb", N, Dq, N, optimize=True).reshape(n, m * m)
            pos = self._position[chunk.start * m * m : chunk.stop * m * m]
            data += np.bincount(pos, weights=K.ravel(), minlength=self._nnz)
        A = sp.csr_matrix((data, self._indices, self._indptr), shape=(self.t.dof_count,) * 2)
        A.has_sorted_indices = True
        return A

    def weighted_mass(self, density):
        """integral of rho N_k N_l dA0 (times the 3 x 3 identity); density (n nq,) [mass/area]."""
        w = np.asarray(density, dtype=float) * self.dA0
        return self.weighted_tensor_mass(w[:, None, None] * np.eye(3)[None])
