"""Pointwise strains of the Cosserat surface and their exact derivatives, for the FD scheme.

An independent derivation (this package does not import :mod:`cosserat_fem.strain`). At a node
the energy depends on the five difference vectors q = (r_1, r_2, r_11, r_12, r_22), each (n, 3),
stacked as 15 variables in that order. With a = r_1 x r_2, J = |a|, n = a / J (eq. 10),
B_p = n . r_p (eq. 9) for p in (11, 12, 22), the strain vector is
s = (eps_11, eps_12, eps_22, kappa_11, kappa_12, kappa_22), eps = (G - G0) / 2,
kappa = -(B - B0) (eq. 23).

Derivatives used (P = I - n n^T, da = A (dr_1, dr_2) with A = [-[r_2]x, [r_1]x]):

    dB_p = c_p^T P A (dr_1, dr_2) / J + n . dc_p,
    d2 (n . v) [v fixed] = A^T T A + (cross-product terms of d2a),
        T = -((v . n) P + n u^T + u n^T) / J^2,  u = P v,
    d2 B_p / (dc_p d(r_1, r_2)) = P A / J.

Where the tangents are degenerate (J = 0: the paper's dropped border differences) the normal is
undefined; such a node is ``invalid``: its normal is taken as 0, so B = 0 and the curvature terms
there vanish (the paper's "the term is dropped").
"""

from __future__ import annotations

import numpy as np

__all__ = ["skew", "frame", "strains", "strain_jacobian", "second_variation", "VARIABLES"]

VARIABLES = 15


def skew(v):
    """[v]_x with [v]_x w = v x w, shape (..., 3, 3)."""
    S = np.zeros(v.shape[:-1] + (3, 3))
    S[..., 0, 1], S[..., 0, 2] = -v[..., 2], v[..., 1]
    S[..., 1, 0], S[..., 1, 2] = v[..., 2], -v[..., 0]
    S[..., 2, 0], S[..., 2, 1] = -v[..., 1], v[..., 0]
    return S


def frame(r1, r2):
    """(a = r_1 x r_2 (n, 3), J = |a| (n,), unit normal n (n, 3), valid (n,) bool).

    A node is invalid when J <= 1e-12 |r_1| |r_2| (degenerate tangents); its n is 0 and its J
    is replaced by 1 so that divisions stay finite (every term using it is multiplied by 0).
    """
    a = np.cross(r1, r2)
    J = np.linalg.norm(a, axis=-1)
    valid = J > 1e-12 * np.linalg.norm(r1, axis=-1) * np.linalg.norm(r2, axis=-1)
    Js = np.where(valid, J, 1.0)
    n = np.where(valid[:, None], a / Js[:, None], 0.0)
    return a, Js, n, valid


def metric(r1, r2):
    """(G_11, G_12, G_22), shape (n, 3)."""
    return np.column_stack(
        [np.einsum("ni,ni->n", r1, r1), np.einsum("ni,ni->n", r1, r2), np.einsum("ni,ni->n", r2, r2)]
    )


def curvature(q, normal):
    """(B_11, B_12, B_22) = normal . r_ij, shape (n, 3); q: (n, 5, 3); normal: (n, 3)."""
    return np.einsum("ni,npi->np", normal, q[:, 2:5])


def strains(q, G0, B0, normal=None):
    """Strain vector s, shape (n, 6). q: (n, 5, 3); G0, B0: (n, 3); normal: (n, 3) to use
    instead of the tangents' normal (the paper's reuse of the previous normal), default None."""
    if normal is None:
        normal = frame(q[:, 0], q[:, 1])[2]
    G = metric(q[:, 0], q[:, 1])
    return np.concatenate([0.5 * (G - G0), -(curvature(q, normal) - B0)], axis=1)


def _tangent_map(r1, r2):
    """A with da = A (dr_1, dr_2), shape (n, 3, 6)."""
    return np.concatenate([-skew(r2), skew(r1)], axis=2)


def _projector(n):
    return np.eye(3)[None] - n[:, :, None] * n[:, None, :]


def strain_jacobian(q, G0, B0):
    """s (n, 6) and ds/dq (n, 6, 15), exact (invalid nodes: curvature rows are 0)."""
    r1, r2 = q[:, 0], q[:, 1]
    _, J, n, valid = frame(r1, r2)
    N = q.shape[0]
    ds = np.zeros((N, 6, VARIABLES))
    ds[:, 0, 0:3] = r1
    ds[:, 1, 0:3] = 0.5 * r2
    ds[:, 1, 3:6] = 0.5 * r1
    ds[:, 2, 3:6] = r2
    PA = np.matmul(_projector(n), _tangent_map(r1, r2)) * (valid / J)[:, None, None]  # dn/d(r1, r2)
    for p in range(3):
        c = q[:, 2 + p]
        ds[:, 3 + p, 0:6] = -np.einsum("ni,nij->nj", c, PA)
        ds[:, 3 + p, 6 + 3 * p : 9 + 3 * p] = -n
    return strains(q, G0, B0, n), ds


def second_variation(q, sigma):
    """sum_m sigma_m d2 s_m / dq2, shape (n, 15, 15). sigma: (n, 6), e.g. dW/ds."""
    r1, r2 = q[:, 0], q[:, 1]
    _, J, n, valid = frame(r1, r2)
    N = q.shape[0]
    H = np.zeros((N, VARIABLES, VARIABLES))
    eye = np.eye(3)
    # metric part: d2 eps_11 = dr1.dr1', d2 eps_12 = (dr1.dr2' + dr1'.dr2) / 2, d2 eps_22 = dr2.dr2'
    H[:, 0:3, 0:3] = sigma[:, 0, None, None] * eye
    H[:, 0:3, 3:6] = H[:, 3:6, 0:3] = 0.5 * sigma[:, 1, None, None] * eye
    H[:, 3:6, 3:6] = sigma[:, 2, None, None] * eye
    w = np.where(valid[:, None], -sigma[:, 3:], 0.0)  # dW/dB_p (kappa = -B)
    v = np.einsum("np,npi->ni", w, q[:, 2:5])
    P = _projector(n)
    u = np.einsum("nij,nj->ni", P, v)
    vn = np.einsum("ni,ni->n", v, n)
    iJ2 = 1.0 / J**2
    T = -(vn[:, None, None] * P + n[:, :, None] * u[:, None, :] + u[:, :, None] * n[:, None, :]) * iJ2[:, None, None]
    A = _tangent_map(r1, r2)
    H[:, 0:6, 0:6] += np.matmul(np.swapaxes(A, 1, 2), np.matmul(T, A))
    # (u / J) . (dr1 x dr2' + dr1' x dr2)
    S = skew(u / J[:, None])
    H[:, 0:3, 3:6] -= S
    H[:, 3:6, 0:3] += S
    PA = np.matmul(P, A) / J[:, None, None]
    for p in range(3):
        blk = w[:, p, None, None] * PA  # (n, 3, 6)
        H[:, 6 + 3 * p : 9 + 3 * p, 0:6] = blk
        H[:, 0:6, 6 + 3 * p : 9 + 3 * p] = np.swapaxes(blk, 1, 2)
    return H
