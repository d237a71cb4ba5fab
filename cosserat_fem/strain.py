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

from typing import NamedTuple

import numpy as np

__all__ = [
    "metric",
    "curvature",
    "strains",
    "strain_jacobian",
    "strain_second_variation",
    "second_variation_blocks",
    "second_variation_factors",
    "SecondVariation",
    "Frame",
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


class Frame:
    """The quantities of the derivative vectors q (N, 5, 3) that the strains and both their
    derivatives share; computed once per point set and passed to :func:`strain_jacobian` and
    :func:`second_variation_blocks` as ``frame=`` (each computes its own without it)."""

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


def strain_jacobian(q, G0, B0, frame=None):
    """s (N, 6) and ds/dq (N, 6, 15); frame: the :class:`Frame` of q, if already computed."""
    f = Frame(q) if frame is None else frame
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


class SecondVariation(NamedTuple):
    """The non-zero blocks of sum_m sigma_m d^2 s_m / dq^2, in factored form (see
    :func:`second_variation_factors`); N points."""

    P: np.ndarray  # (N, 6, 5): low-rank part P Q^T of the (r_1, r_2) x (r_1, r_2) block
    Q: np.ndarray  # (N, 6, 5)
    diagonal: np.ndarray  # (N, 3): d_11, d_12, d_22, the multiples of I in its 3 x 3 blocks
    skew: np.ndarray  # (N, 3): v, its skew part [v]_x in the (r_2, r_1) block, -[v]_x in (r_1, r_2)
    M: np.ndarray  # (N, 6, 3): the (r_1, r_2) x r_ij block for pair p is w[:, p] * M
    w: np.ndarray  # (N, 3)

    def H6(self):
        """The (r_1, r_2) x (r_1, r_2) block, (N, 6, 6), symmetric."""
        N = self.P.shape[0]
        H6 = np.matmul(self.P, np.swapaxes(self.Q, 1, 2))
        d11, d12, d22 = self.diagonal.T
        flat = H6.reshape(N, 36)
        flat[:, 0:18:7] += d11[:, None]
        flat[:, 21:36:7] += d22[:, None]
        flat[:, 3:18:7] += d12[:, None]
        flat[:, 18:33:7] += d12[:, None]
        S = _skew(self.skew)
        H6[:, 0:3, 3:6] -= S
        H6[:, 3:6, 0:3] += S
        return H6


def second_variation_factors(q, sigma, frame=None):
    """The second variation sum_m sigma_m d^2 s_m / dq^2 (sigma: (N, 6), e.g. dW/ds) as a
    :class:`SecondVariation`: its (r_1, r_2) x (r_1, r_2) block is
    P Q^T + [[d_11 I, d_12 I - [v]_x], [d_12 I + [v]_x, d_22 I]], its (r_1, r_2) x r_ij block for
    pair p = (11, 12, 22) is w[:, p] * M with M shared by the three pairs, and its r_ij x r_kl
    blocks are zero (B is linear in each r_ij). The element kernel feeds these factors into
    one product; :func:`second_variation_blocks` forms the blocks.

    The curvature part uses B_ij = m_ij / J with m_ij = (r_1 x r_2) . r_ij and J = sqrt(g),
    g = G_11 G_22 - G_12^2, so that
    d2B = d2m / J - (dm dg^T + dg dm^T) / (2 J^3) - m d2g / (2 J^3) + 3 m dg dg^T / (4 J^5);
    the three pairs share every term in (r_1, r_2), which are summed before they are formed.
    frame: the :class:`Frame` of q, if already computed.
    """
    f = Frame(q) if frame is None else frame
    r1, r2, G, iJ, iJ3, dg = f.r1, f.r2, f.G, f.iJ, f.iJ3, f.dg
    N = q.shape[0]
    w = -sigma[:, 3:]  # weights of B_ij (kappa = -B)
    wm = np.einsum("np,np->n", w, f.m)
    cw = np.einsum("np,npi->ni", w, f.c)
    t = wm * iJ3
    # rank-one terms as P Q^T (5 columns):
    #   -(u dg^T + dg u^T) with u = V / (2 J^3) - 3 wm dg / (8 J^5), V = d(cw . a)/d(r_1, r_2);
    #   t P P^T with P = (r_2, r_1) gives t r_2 r_2^T, t r_1 r_1^T and t r_2 r_1^T off the diagonal;
    #   -2 t (Rq Rp^T + Rp Rq^T) with Rq = (r_1, 0), Rp = (0, r_2) gives -2 t r_1 r_2^T there
    P = np.zeros((N, 6, 5))
    Q = np.zeros((N, 6, 5))
    V = np.concatenate([_cross(r2, cw), _cross(cw, r1)], axis=1)
    u = (0.5 * iJ3)[:, None] * V - (0.375 * wm * iJ**5)[:, None] * dg
    P[:, :, 0], Q[:, :, 0] = -u, dg
    P[:, :, 1], Q[:, :, 1] = -dg, u
    P[:, 0:3, 2], P[:, 3:6, 2] = t[:, None] * r2, t[:, None] * r1
    Q[:, 0:3, 2], Q[:, 3:6, 2] = r2, r1
    P[:, 0:3, 3], Q[:, 3:6, 3] = -2.0 * t[:, None] * r1, r2
    P[:, 3:6, 4], Q[:, 0:3, 4] = -2.0 * t[:, None] * r2, r1
    # identity terms (metric stresses and -wm d2g / (2 J^3)) and the skew part of d2m
    diagonal = np.column_stack([sigma[:, 0] - t * G[:, 2], 0.5 * sigma[:, 1] + t * G[:, 1], sigma[:, 2] - t * G[:, 0]])
    # d n / d(r_1, r_2), the (r_1, r_2) x r_ij block of d2B / w
    M = dg[:, :, None] * (-0.5 * iJ3[:, None] * f.a)[:, None, :]
    M[:, 0:3] += _skew(r2 * iJ[:, None])
    M[:, 3:6] -= _skew(r1 * iJ[:, None])
    return SecondVariation(P, Q, diagonal, cw * iJ[:, None], M, w)


def second_variation_blocks(q, sigma, frame=None):
    """The non-zero blocks of sum_m sigma_m d^2 s_m / dq^2 (sigma: (N, 6), e.g. dW/ds).

    Returns (H6, M, w): H6 (N, 6, 6), the symmetric (r_1, r_2) x (r_1, r_2) block; the
    (r_1, r_2) x r_ij block for pair p = (11, 12, 22) is w[:, p] * M with M (N, 6, 3) shared by
    the three pairs, w (N, 3); the r_ij x r_kl blocks are zero. See
    :func:`second_variation_factors`.
    """
    sv = second_variation_factors(q, sigma, frame=frame)
    return sv.H6(), sv.M, sv.w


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
