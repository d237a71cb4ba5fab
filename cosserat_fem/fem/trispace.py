"""The Argyris space of a :class:`~cosserat_fem.trimesh.TriMesh`: global dofs, element maps,
derivative tables and interpolation.

Scalar dofs: 6 per node, (u, u_1, u_2, u_11, u_12, u_22) at index ``6 node + kind``, then one per
edge, the derivative along the edge's global normal (``TriMesh.edge_normals``) at its midpoint,
at index ``6 node_count + edge``. A vector field r (3 components) has 3 dofs per scalar one:
``3 scalar + component``, so the node blocks come first (18 per node) and the edge dofs after.

Derivatives are parametric: d/da1, d/da2 (a1 = x and a2 = y of the mesh points).

Boundary nodes carry their derivative dofs in a frame of the boundary, so that holding a curved
or oblique edge is holding dofs (the kinds then mean, in order):

- on a smooth part of the boundary, (u, u_t, u_n, u_ss, u_tn, u_nn), with t the unit tangent
  (the domain on the left), n the inward normal, u_t = t . grad u, u_tn = t^T (grad grad u) n,
  and u_ss = u_tt + k u_n = d2/ds2 u(gamma(s)), the second derivative along the boundary curve
  of signed curvature k: u = const along the curve means u_t = u_ss = 0;
- at a corner (``TriMesh.corners``), the skew frame of its two edges a (to the next boundary
  node) and b (to the previous one): (u, u_a, u_b, u_aa, u_ab, u_bb).

Interior nodes keep (u, u_1, u_2, u_11, u_12, u_22).
"""

from __future__ import annotations

import numpy as np

from ..errors import MeshError
from .argyris import LOCAL_COUNT, physical_derivative_map, reference_basis, transformation

__all__ = ["ArgyrisSpace", "NODE_KINDS", "DERIVATIVES"]

#: the six node dofs' partial derivatives (p along a1, q along a2)
NODE_KINDS = ((0, 0), (1, 0), (0, 1), (2, 0), (1, 1), (0, 2))
#: partial derivatives used by the energy, in the order of the strain kernel's variables
DERIVATIVES = ((1, 0), (0, 1), (2, 0), (1, 1), (0, 2))


class ArgyrisSpace:
    """Global numbering and element maps of the Argyris element on a triangle mesh.

    mesh: a :class:`~cosserat_fem.trimesh.TriMesh`.
    """

    def __init__(self, mesh):
        self.mesh = mesh
        nv, m = mesh.node_count, mesh.element_count
        self.scalar_count = 6 * nv + mesh.edge_count
        t = mesh.triangles
        self.element_scalar = np.concatenate(
            [(6 * t[:, :, None] + np.arange(6)).reshape(m, 18), 6 * nv + mesh.element_edges], axis=1
        )  # (m, 21)
        vertices = mesh.element_vertices()
        normals = mesh.edge_normals[mesh.element_edges]
        self.local_from_cartesian = _boundary_frames(mesh)  # (n, 6, 6)
        cartesian_from_local = np.linalg.inv(self.local_from_cartesian)
        W = transformation(vertices, normals)  # (m, 21, 21): c = W d (Cartesian node dofs)
        for v in range(3):
            block = slice(6 * v, 6 * v + 6)
            W[:, :, block] = np.matmul(W[:, :, block], cartesian_from_local[t[:, v]])
        self.W = W  # c = W d, d in the node frames
        self.A, self.det = physical_derivative_map(vertices)
        self.K = np.linalg.inv(np.stack([vertices[:, 1] - vertices[:, 0], vertices[:, 2] - vertices[:, 0]], axis=2))
        self.origin = vertices[:, 0]

    # ----------------------------------------------------------------------------------------
    def reference_tables(self, xi, eta):
        """Reference tables at points of K^: value (21, nq) and the five derivatives (5, 21, nq)
        in reference variables (xi, eta, xi xi, xi eta, eta eta)."""
        N = reference_basis(xi, eta)
        T = np.stack([reference_basis(xi, eta, p, q) for p, q in DERIVATIVES])
        return N, T

    def element_tables(self, elements, N, T):
        """Physical tables of the elements: values (n, 21, nq) and the five parametric
        derivatives (n, 5, 21, nq) of the 21 local basis functions (physical dofs)."""
        W = self.W[elements]
        values = np.einsum("ekj,kq->ejq", W, N, optimize=True)
        ref = np.einsum("ekj,ykq->eyjq", W, T, optimize=True)
        derivs = np.einsum("exy,eyjq->exjq", self.A[elements], ref, optimize=True)
        return values, derivs

    def point_basis(self, a1, a2, p=0, q=0):
        """Element index (npts,) and d^(p+q) / da1^p da2^q of the 21 local basis functions of
        that element at each point, (npts, 21). Points: 1-D arrays inside the mesh."""
        e, xi, eta = self.mesh.locate(a1, a2)
        e, xi, eta = e.ravel(), xi.ravel(), eta.ravel()
        K = self.K[e]  # K[:, a, c] = dxi_a / da_c
        # d/da_c = sum_a K[a, c] d/dxi_a, applied p times with c = 0 and q times with c = 1
        terms = {(0, 0): np.ones(e.size)}
        for c in [0] * p + [1] * q:
            nxt = {}
            for (i, j), coef in terms.items():
                for a, step in ((0, (1, 0)), (1, (0, 1))):
                    key = (i + step[0], j + step[1])
                    nxt[key] = nxt.get(key, 0.0) + coef * K[:, a, c]
            terms = nxt
        ref = np.zeros((e.size, LOCAL_COUNT))
        for (i, j), coef in terms.items():
            ref += coef[:, None] * reference_basis(xi, eta, i, j).T
        return e, np.einsum("pk,pkj->pj", ref, self.W[e])

    def reference_points(self, elements, xi, eta):
        """Parametric coordinates of reference points (nq,) in the elements: (n, nq) each."""
        J = np.linalg.inv(self.K[elements])
        x = self.origin[elements][:, :, None] + J[:, :, 0, None] * xi + J[:, :, 1, None] * eta
        return x[:, 0], x[:, 1]

    # ----------------------------------------------------------------------------------------
    def interpolate(self, jet):
        """Scalar or vector dofs of a field given by its jet.

        jet: callable (a1, a2) -> dict (p, q) -> values shaped a1.shape + (c,) (c components,
        the same for every entry), holding the partial derivatives up to p + q = 2.
        Returns (scalar_count, c) (flatten it for a vector field's dof vector).
        """
        m = self.mesh
        x = m.points
        J = jet(x[:, 0], x[:, 1])
        mid = m.edge_points.mean(axis=1)
        Jm = jet(mid[:, 0], mid[:, 1])
        try:
            node = np.stack([np.asarray(J[pq], dtype=float).reshape(m.node_count, -1) for pq in NODE_KINDS], axis=1)
            grad = [np.asarray(Jm[pq], dtype=float).reshape(m.edge_count, -1) for pq in ((1, 0), (0, 1))]
        except KeyError as exc:
            raise MeshError(f"the jet must give the derivatives (p, q) up to order 2, missing {exc}") from None
        nrm = m.edge_normals
        edge = nrm[:, 0, None] * grad[0] + nrm[:, 1, None] * grad[1]
        node = np.matmul(self.local_from_cartesian, node)  # into the boundary frames
        out = np.concatenate([node.reshape(6 * m.node_count, -1), edge], axis=0)
        if not np.all(np.isfinite(out)):
            raise MeshError("the interpolated field has non-finite values (or derivatives) at the mesh nodes")
        return out

    def evaluate(self, coefficients, a1, a2, p=0, q=0):
        """d^(p+q) u / da1^p da2^q at points for scalar dof values (scalar_count, c): (npts, c)."""
        e, B = self.point_basis(np.ravel(a1), np.ravel(a2), p, q)
        c = np.asarray(coefficients)[self.element_scalar[e]]  # (npts, 21, c)
        return np.einsum("pj,pjc->pc", B, c)


def _frame_rows(a, b, k=None):
    """Rows (6, 6) of local dofs from Cartesian (u, u_1, u_2, u_11, u_12, u_22), for the
    directions a and b (2,): (u, u_a, u_b, u_aa, u_ab, u_bb), and u_aa + k u_b when k is given."""
    L = np.zeros((6, 6))
    L[0, 0] = 1.0
    L[1, 1:3] = a
    L[2, 1:3] = b
    for row, (x, y) in zip((3, 4, 5), ((a, a), (a, b), (b, b))):
        L[row, 3:6] = [x[0] * y[0], x[0] * y[1] + x[1] * y[0], x[1] * y[1]]
    if k is not None:
        L[3, 1:3] += k * b
    return L


def _boundary_frames(mesh):
    """Local-from-Cartesian node dof maps, (n, 6, 6): the identity inside, the boundary frames
    of the module docstring on the boundary."""
    n = mesh.node_count
    L = np.broadcast_to(np.eye(6), (n, 6, 6)).copy()
    for v in np.flatnonzero(mesh.boundary_nodes):
        if mesh.corners[v]:
            a, b = mesh.boundary_out[v], mesh.boundary_in[v]
            L[v] = _frame_rows(a / np.linalg.norm(a), b / np.linalg.norm(b))
        else:
            t = mesh.boundary_tangents[v]
            L[v] = _frame_rows(t, np.array([-t[1], t[0]]), mesh.boundary_curvature[v])
    return L
