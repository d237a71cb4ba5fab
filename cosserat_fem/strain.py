"""Strains of the Cosserat surface and their exact first and second derivatives.

The energy at a point depends on the surface only through the five derivative vectors
q = (r_1, r_2, r_11, r_12, r_22), each shape (N, 3), stacked as 15 variables in that order. The
strain vector is s = (eps_11, eps_12, eps_22, kappa_11, kappa_12, kappa_22) with
eps_ij = (G_ij - G0_ij) / 2 and kappa_ij = -(B_ij - B0_ij) (eq. 23), B_ij = n . r_ij and
n = r_1 x r_2 / |r_1 x r_2| (eq. 9-10). Pure numpy: no mesh, no element.

These run once per quadrature point of every assembly, so they avoid ``np.cross`` and small
``einsum`` calls on (N, 3) arrays (their set-up costs more than the arithmetic) and build the
low-rank parts of the second variation with one batched matrix product.
"""

from __future__ import annotations

import numpy as np

__all__ = [
    "metric",
    "curvature",
    "strains",
    "strain_jacobian",
    "strain_second_variation",
    "second_variation_blocks",
    "VARIABLES",
]

VARIABLES = 15


def _dot(a, b):
    return np.einsum("ni,ni->n", a, b)


def _cross(u, v):
    """u x v along the last axis (..., 3), with broadcasting."""
    u0, u1, u2 = u[..., 0], u[..., 1], u[..., 2]
    v0, v1, v2 = v[..., 0], v[..., 1], v[..., 2]
    return np.stack([u1 * v2 - u2 * v1, u2 * v0 - u0 * v2, u0 * v1 - u1 * v0], axis=-1)


def _skew(v):
    """[v]_x with [v]_x w = v x w, shape (N, 3, 3)."""
    S = np.zeros(v.shape[:-1] + (3, 3))
    S[..., 0, 1], S[..., 0, 2] = -v[..., 2], v[..., 1]
    S[..., 1, 0], S[..., 1, 2] = v[..., 2], -v[..., 0]
    S[..., 2, 0], S[..., 2, 1] = -v[..., 1], v[..., 0]
    return S


def metric(r1, r2):
    """(G_11, G_12, G_22), shape (N, 3)."""
    return np.column_stack([_dot(r1, r1), _dot(r1, r2), _dot(r2, r2)])


def curvature(r1, r2, r11, r12, r22):
    """(B_11, B_12, B_22), shape (N, 3), and the unit normal, shape (N, 3)."""
    a = _cross(r1, r2)
    J = np.linalg.norm(a, axis=1)
    n = a / J[:, None]
    return np.column_stack([_dot(n, r11), _dot(n, r12), _dot(n, r22)]), n


def strains(q, G0, B0):
    """Strain vector s, shape (N, 6). q: derivative vectors, shape (N, 5, 3); G0, B0: (N, 3)."""
    G = metric(q[:, 0], q[:, 1])
    B, _ = curvature(*(q[:, i] for i in range(5)))
    return np.concatenate([0.5 * (G - G0), -(B - B0)], axis=1)


class _Frame:
    """The quantities of (r_1, r_2) that the strains and both their derivatives share."""

    def __init__(self, q):
        self.r1, self.r2 = q[:, 0], q[:, 1]
        self.c = q[:, 2:5]  # r_11, r_12, r_22, (N, 3, 3)
        self.G = metric(self.r1, self.r2)
        self.a = _cross(self.r1, self.r2)
        self.iJ = 1.0 / np.sqrt(self.G[:, 0] * self.G[:, 2] - self.G[:, 1] ** 2)
        self.iJ3 = self.iJ**3
        self.m = np.einsum("ni,npi->np", self.a, self.c)  # m_ij = (r_1 x r_2) . r_ij, (N, 3)
        G, r1, r2 = self.G, self.r1, self.r2
        # dg / d(r_1, r_2) with g = G_11 G_22 - G_12^2, (N, 6)
        self.dg = 2.0 * np.concatenate(
            [G[:, 2, None] * r1 - G[:, 1, None] * r2, G[:, 0, None] * r2 - G[:, 1, None] * r1], axis=1
        )


def strain_jacobian(q, G0, B0):
    """s (N, 6) and ds/dq (N, 6, 15)."""
    f = _Frame(q)
    r1, r2, iJ = f.r1, f.r2, f.iJ
    N = q.shape[0]
    ds = np.zeros((N, 6, VARIABLES))
    ds[:, 0, 0:3] = r1
    ds[:, 1, 0:3] = 0.5 * r2
    ds[:, 1, 3:6] = 0.5 * r1
    ds[:, 2, 3:6] = r2
    # kappa = -B = -m / J: d kappa = -dm / J + m dg / (2 J^3); dm/dr_1 = r_2 x r_ij,
    # dm/dr_2 = r_ij x r_1, dm/dr_ij = r_1 x r_2
    half = (0.5 * f.iJ3)[:, None] * f.m  # (N, 3)
    ds[:, 3:6, 0:3] = half[:, :, None] * f.dg[:, None, 0:3] - _cross(r2[:, None], f.c) * iJ[:, None, None]
    ds[:, 3:6, 3:6] = half[:, :, None] * f.dg[:, None, 3:6] - _cross(f.c, r1[:, None]) * iJ[:, None, None]
    n = f.a * iJ[:, None]
    for p in range(3):
        ds[:, 3 + p, 6 + 3 * p : 9 + 3 * p] = -n
    s = np.concatenate([0.5 * (f.G - G0), f.m * iJ[:, None] - B0], axis=1)
    s[:, 3:] *= -1.0
    return s, ds


def second_variation_blocks(q, sigma):
    """The non-zero blocks of sum_m sigma_m d^2 s_m / dq^2 (sigma: (N, 6), e.g. dW/ds).

    Returns (H6, M, w): H6 (N, 6, 6), the symmetric (r_1, r_2) x (r_1, r_2) block; the
    (r_1, r_2) x r_ij block for pair p = (11, 12, 22) is w[:, p] * M with M (N, 6, 3) shared by
    the three pairs, w (N, 3); the r_ij x r_kl blocks are zero (B is linear in each r_ij).

    The curvature part uses B_ij = m_ij / J with m_ij = (r_1 x r_2) . r_ij and J = sqrt(g),
    g = G_11 G_22 - G_12^2, so that
    d2B = d2m / J - (dm dg^T + dg dm^T) / (2 J^3) - m d2g / (2 J^3) + 3 m dg dg^T / (4 J^5);
    the three pairs share every term in (r_1, r_2), which are summed before they are formed.
    """
    f = _Frame(q)
    r1, r2, G, iJ, iJ3, dg = f.r1, f.r2, f.G, f.iJ, f.iJ3, f.dg
    N = q.shape[0]
    w = -sigma[:, 3:]  # weights of B_ij (kappa = -B)
    wm = np.einsum("np,np->n", w, f.m)
    cw = np.einsum("np,npi->ni", w, f.c)
    t = wm * iJ3
    # rank-one terms as one batched product L @ R^T (k = 5 columns):
    #   -(u dg^T + dg u^T) with u = V / (2 J^3) - 3 wm dg / (8 J^5), V = d(cw . a)/d(r_1, r_2);
    #   t P P^T with P = (r_2, r_1) gives t r_2 r_2^T, t r_1 r_1^T and t r_2 r_1^T off the diagonal;
    #   -2 t (Rq Rp^T + Rp Rq^T) with Rq = (r_1, 0), Rp = (0, r_2) gives -2 t r_1 r_2^T there
    L = np.zeros((N, 6, 5))
    R = np.zeros((N, 6, 5))
    V = np.concatenate([_cross(r2, cw), _cross(cw, r1)], axis=1)
    u = (0.5 * iJ3)[:, None] * V - (0.375 * wm * iJ**5)[:, None] * dg
    L[:, :, 0], R[:, :, 0] = -u, dg
    L[:, :, 1], R[:, :, 1] = -dg, u
    L[:, 0:3, 2], L[:, 3:6, 2] = t[:, None] * r2, t[:, None] * r1
    R[:, 0:3, 2], R[:, 3:6, 2] = r2, r1
    L[:, 0:3, 3], R[:, 3:6, 3] = -2.0 * t[:, None] * r1, r2
    L[:, 3:6, 4], R[:, 0:3, 4] = -2.0 * t[:, None] * r2, r1
    H6 = np.matmul(L, np.swapaxes(R, 1, 2))
    # identity terms (metric stresses and -wm d2g / (2 J^3)) and the skew part of d2m
    flat = H6.reshape(N, 36)
    flat[:, 0:18:7] += (sigma[:, 0] - t * G[:, 2])[:, None]  # diagonal of (r_1, r_1)
    flat[:, 21:36:7] += (sigma[:, 2] - t * G[:, 0])[:, None]  # diagonal of (r_2, r_2)
    off = (0.5 * sigma[:, 1] + t * G[:, 1])[:, None]
    flat[:, 3:18:7] += off
    flat[:, 18:33:7] += off
    Sc = _skew(cw * iJ[:, None])
    H6[:, 0:3, 3:6] -= Sc
    H6[:, 3:6, 0:3] += Sc
    # d n / d(r_1, r_2), the (r_1, r_2) x r_ij block of d2B / w
    M = dg[:, :, None] * (-0.5 * iJ3[:, None] * f.a)[:, None, :]
    M[:, 0:3] += _skew(r2 * iJ[:, None])
    M[:, 3:6] -= _skew(r1 * iJ[:, None])
    return H6, M, w


def strain_second_variation(q, sigma):
    """sum_m sigma_m d^2 s_m / dq^2, shape (N, 15, 15). sigma: (N, 6), e.g. dW/ds."""
    H6, M, w = second_variation_blocks(q, sigma)
    N = q.shape[0]
    H = np.zeros((N, VARIABLES, VARIABLES))
    H[:, 0:6, 0:6] = H6
    cross = (M[:, :, None, :] * w[:, None, :, None]).reshape(N, 6, 9)
    H[:, 0:6, 6:15] = cross
    H[:, 6:15, 0:6] = np.swapaxes(cross, 1, 2)
    return H
