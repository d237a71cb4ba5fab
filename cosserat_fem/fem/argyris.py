"""The Argyris triangle (quintic, C1): a reference basis and its map to physical triangles.

The basis is built once, on the reference triangle K^ = {(xi, eta): xi, eta >= 0, xi + eta <= 1},
as the dual basis of the 21 reference functionals (a 21 x 21 system on K^, condition number about
1e4 whatever the mesh). A physical triangle K = F(K^), F(xi) = x_0 + J xi, gets its basis by a
21 x 21 matrix per element, never by inverting a Vandermonde matrix of global monomials (which
scikit-fem's ``ElementTriArgyris`` does, with the conditioning of a mesh far from the origin).

The transformation follows the idea of Dominguez & Sayas (2008, "Algorithm 884: A simple Matlab
implementation of the Argyris element", ACM TOMS 35(2)) and Kirby (2018, "A general approach to
transforming finite elements", SMAI J. Comput. Math. 4): write each reference functional applied
to u o F as a combination of the physical functionals, exactly on the quintics,
``L^_m(u o F) = sum_i W_mi L_i(u)``. Then the physical nodal basis is phi_i = sum_m W_mi psi_m o F^-1
and the coefficients of u in the reference basis are c = W d (d: the physical dofs).

- Vertex values map to themselves, gradients by J^T, Hessians by J^T H J.
- The reference normal derivative at an edge midpoint, n^ . grad^ u^ = (J n^) . grad u, splits
  into a multiple of the physical normal derivative (the dof) and a multiple of the tangential
  derivative at the midpoint; along the edge u is a quintic in the arc length, fixed by its value
  and first and second tangential derivatives at the two ends, so that tangential derivative is
  an exact combination of the vertex dofs (:data:`MIDPOINT_SLOPE`).

Local dofs, in this order: at vertex v = 0, 1, 2 (rows 6 v ... 6 v + 5) the value, d/dx, d/dy,
d2/dx2, d2/dxdy, d2/dy2; at edge i = 0, 1, 2 (rows 18 + i) the normal derivative at the midpoint
of the edge opposite vertex i, along the edge's *global* unit normal (the caller gives it: both
triangles of an interior edge must get the same one, which is what makes the space C1).
"""

from __future__ import annotations

import numpy as np

__all__ = [
    "LOCAL_COUNT",
    "EDGES",
    "MIDPOINT_SLOPE",
    "reference_basis",
    "transformation",
    "physical_derivative_map",
]

LOCAL_COUNT = 21
#: reference vertices, (3, 2)
VERTICES = np.array([[0.0, 0.0], [1.0, 0.0], [0.0, 1.0]])
#: local edge i joins these local vertices (the edge opposite vertex i), (3, 2)
EDGES = np.array([[1, 2], [2, 0], [0, 1]])
_MID = 0.5 * (VERTICES[EDGES[:, 0]] + VERTICES[EDGES[:, 1]])
_TANGENT = VERTICES[EDGES[:, 1]] - VERTICES[EDGES[:, 0]]
#: unit outward normals of the reference edges, (3, 2)
REFERENCE_NORMALS = np.column_stack([_TANGENT[:, 1], -_TANGENT[:, 0]]) / np.linalg.norm(_TANGENT, axis=1)[:, None]
#: the 21 monomials xi^a eta^b, a + b <= 5, as (a, b)
POWERS = np.array([(a, n - a) for n in range(6) for a in range(n, -1, -1)])
#: partial derivatives (p along xi or x, q along eta or y) carried by the vertex dofs, in order
VERTEX_DERIVATIVES = ((0, 0), (1, 0), (0, 1), (2, 0), (1, 1), (0, 2))


def _monomials(x, y, p=0, q=0):
    """d^(p+q)/dx^p dy^q of the 21 monomials at points, shape (21,) + x.shape."""
    x = np.asarray(x, dtype=float)
    y = np.asarray(y, dtype=float)
    out = np.zeros((POWERS.shape[0],) + x.shape)
    for k, (a, b) in enumerate(POWERS):
        if a < p or b < q:
            continue
        ca = np.prod(np.arange(a - p + 1, a + 1)) if p else 1.0
        cb = np.prod(np.arange(b - q + 1, b + 1)) if q else 1.0
        out[k] = ca * cb * x ** (a - p) * y ** (b - q)
    return out


def _quintic_midpoint_slope():
    """Weights w with g'(1/2) = w . (g(0), g'(0), g''(0), g(1), g'(1), g''(1)) for every quintic g."""
    s = np.arange(6)
    rows = []
    for at in (0.0, 1.0):
        for order in range(3):
            c = np.array([np.prod(np.arange(k - order + 1, k + 1)) if k >= order else 0.0 for k in s])
            rows.append(c * np.where(s >= order, at ** np.maximum(s - order, 0), 0.0))
    A = np.array(rows)  # (6 functionals, 6 monomials)
    slope = np.array([k * 0.5 ** (k - 1) if k else 0.0 for k in s])
    return np.linalg.solve(A.T, slope)


#: g'(1/2) of a quintic on [0, 1] from its value, slope and second derivative at both ends:
#: (-15/8, -7/16, -1/32, 15/8, -7/16, 1/32)
MIDPOINT_SLOPE = _quintic_midpoint_slope()


def _reference_functionals():
    """D[m, k] = L^_m(monomial k) on the reference triangle, (21, 21)."""
    D = np.zeros((LOCAL_COUNT, LOCAL_COUNT))
    for v, (x, y) in enumerate(VERTICES):
        for j, (p, q) in enumerate(VERTEX_DERIVATIVES):
            D[6 * v + j] = _monomials(x, y, p, q)
    for i in range(3):
        (x, y), (nx, ny) = _MID[i], REFERENCE_NORMALS[i]
        D[18 + i] = nx * _monomials(x, y, 1, 0) + ny * _monomials(x, y, 0, 1)
    return D


#: monomial coefficients of the reference basis: psi_j = sum_k COEFFICIENTS[k, j] xi^a_k eta^b_k
COEFFICIENTS = np.linalg.solve(_reference_functionals(), np.eye(LOCAL_COUNT))


def reference_basis(xi, eta, p=0, q=0):
    """d^(p+q)/dxi^p deta^q of the 21 reference basis functions at points, (21,) + xi.shape."""
    m = _monomials(xi, eta, p, q)
    return np.tensordot(COEFFICIENTS.T, m, axes=1)


def _hessian_rows(J):
    """(n, 3, 3) matrix S with (h^_00, h^_01, h^_11) = S (h_xx, h_xy, h_yy) for h^ = J^T h J."""
    n = J.shape[0]
    S = np.empty((n, 3, 3))
    for r, (a, b) in enumerate(((0, 0), (0, 1), (1, 1))):
        S[:, r, 0] = J[:, 0, a] * J[:, 0, b]
        S[:, r, 1] = J[:, 0, a] * J[:, 1, b] + J[:, 1, a] * J[:, 0, b]
        S[:, r, 2] = J[:, 1, a] * J[:, 1, b]
    return S


def transformation(vertices, normals):
    """W per triangle, (n, 21, 21): reference coefficients c = W d from the physical dofs d.

    vertices: (n, 3, 2) physical vertex coordinates in local order (counter-clockwise);
    normals: (n, 3, 2) unit normals of the local edges (the globally oriented ones, see the
    module docstring). W holds powers of the element size up to 2 (J and J^2 terms).
    """
    x = np.asarray(vertices, dtype=float)
    nrm = np.asarray(normals, dtype=float)
    n = x.shape[0]
    J = np.stack([x[:, 1] - x[:, 0], x[:, 2] - x[:, 0]], axis=2)  # J[:, c, a] = dx_c / dxi_a
    W = np.zeros((n, LOCAL_COUNT, LOCAL_COUNT))
    S = _hessian_rows(J)
    for v in range(3):
        o = 6 * v
        W[:, o, o] = 1.0
        W[:, o + 1 : o + 3, o + 1 : o + 3] = np.swapaxes(J, 1, 2)  # grad^ = J^T grad
        W[:, o + 3 : o + 6, o + 3 : o + 6] = S
    for i, (a, b) in enumerate(EDGES):
        g = np.einsum("nca,a->nc", J, REFERENCE_NORMALS[i])  # J n^, physical
        edge = x[:, b] - x[:, a]
        length = np.linalg.norm(edge, axis=1)
        t = edge / length[:, None]
        alpha = np.einsum("nc,nc->n", g, nrm[:, i])
        beta = np.einsum("nc,nc->n", g, t) / length  # times g'(1/2) of the edge's quintic
        W[:, 18 + i, 18 + i] = alpha
        tt = np.column_stack([t[:, 0] ** 2, 2 * t[:, 0] * t[:, 1], t[:, 1] ** 2])
        for end, v in enumerate((a, b)):
            w0, w1, w2 = MIDPOINT_SLOPE[3 * end : 3 * end + 3]
            o = 6 * v
            W[:, 18 + i, o] += beta * w0
            W[:, 18 + i, o + 1 : o + 3] += (beta * w1 * length)[:, None] * t
            W[:, 18 + i, o + 3 : o + 6] += (beta * w2 * length**2)[:, None] * tt
    return W


def physical_derivative_map(vertices):
    """A per triangle, (n, 5, 5): physical (d/dx, d/dy, d2/dx2, d2/dxdy, d2/dy2) of a function
    = A times its reference (d/dxi, d/deta, d2/dxi2, d2/dxideta, d2/deta2), for the affine map.
    Also returns det J, (n,) (twice the signed area)."""
    x = np.asarray(vertices, dtype=float)
    J = np.stack([x[:, 1] - x[:, 0], x[:, 2] - x[:, 0]], axis=2)
    det = J[:, 0, 0] * J[:, 1, 1] - J[:, 0, 1] * J[:, 1, 0]
    K = np.empty_like(J)  # J^-1, K[:, a, c] = dxi_a / dx_c
    K[:, 0, 0], K[:, 1, 1] = J[:, 1, 1] / det, J[:, 0, 0] / det
    K[:, 0, 1], K[:, 1, 0] = -J[:, 0, 1] / det, -J[:, 1, 0] / det
    A = np.zeros((x.shape[0], 5, 5))
    A[:, 0:2, 0:2] = np.swapaxes(K, 1, 2)  # grad = J^-T grad^
    # h_cd = sum_ab K_ac K_bd h^_ab: the transpose of the Hessian rows of K
    for r, (c, d) in enumerate(((0, 0), (0, 1), (1, 1))):
        A[:, 2 + r, 2] = K[:, 0, c] * K[:, 0, d]
        A[:, 2 + r, 3] = K[:, 0, c] * K[:, 1, d] + K[:, 1, c] * K[:, 0, d]
        A[:, 2 + r, 4] = K[:, 1, c] * K[:, 1, d]
    return A, det
