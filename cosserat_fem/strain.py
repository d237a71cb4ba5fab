"""Strains of the Cosserat surface and their exact first and second derivatives.

The energy at a point depends on the surface only through the five derivative vectors
q = (r_1, r_2, r_11, r_12, r_22), each shape (N, 3), stacked as 15 variables in that order. The
strain vector is s = (eps_11, eps_12, eps_22, kappa_11, kappa_12, kappa_22) with
eps_ij = (G_ij - G0_ij) / 2 and kappa_ij = -(B_ij - B0_ij) (eq. 23), B_ij = n . r_ij and
n = r_1 x r_2 / |r_1 x r_2| (eq. 9-10). Pure numpy: no mesh, no element.
"""

from __future__ import annotations

import numpy as np

__all__ = ["metric", "curvature", "strains", "strain_jacobian", "strain_second_variation", "VARIABLES"]

VARIABLES = 15
_C = {(0, 0): 2, (0, 1): 3, (1, 1): 4}  # variable block of r_ij
_PAIRS = ((0, 0), (0, 1), (1, 1))


def _dot(a, b):
    return np.einsum("ni,ni->n", a, b)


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
    a = np.cross(r1, r2)
    J = np.linalg.norm(a, axis=1)
    n = a / J[:, None]
    return np.column_stack([_dot(n, r11), _dot(n, r12), _dot(n, r22)]), n


def strains(q, G0, B0):
    """Strain vector s, shape (N, 6). q: derivative vectors, shape (N, 5, 3); G0, B0: (N, 3)."""
    G = metric(q[:, 0], q[:, 1])
    B, _ = curvature(*(q[:, i] for i in range(5)))
    return np.concatenate([0.5 * (G - G0), -(B - B0)], axis=1)


def strain_jacobian(q, G0, B0):
    """s (N, 6) and ds/dq (N, 6, 15)."""
    r1, r2 = q[:, 0], q[:, 1]
    N = q.shape[0]
    G = metric(r1, r2)
    a = np.cross(r1, r2)
    g = G[:, 0] * G[:, 2] - G[:, 1] ** 2
    J = np.sqrt(g)
    ds = np.zeros((N, 6, VARIABLES))
    ds[:, 0, 0:3] = r1
    ds[:, 1, 0:3] = 0.5 * r2
    ds[:, 1, 3:6] = 0.5 * r1
    ds[:, 2, 3:6] = r2
    dg1 = 2.0 * (G[:, 2, None] * r1 - G[:, 1, None] * r2)
    dg2 = 2.0 * (G[:, 0, None] * r2 - G[:, 1, None] * r1)
    B = np.empty((N, 3))
    for p, ij in enumerate(_PAIRS):
        c = q[:, _C[ij]]
        m = _dot(a, c)
        B[:, p] = m / J
        f = -0.5 * m / J**3
        # kappa = -B: d kappa = -(dm / J - m dg / (2 J^3))
        ds[:, 3 + p, 0:3] = -(np.cross(r2, c) / J[:, None] + f[:, None] * dg1)
        ds[:, 3 + p, 3:6] = -(np.cross(c, r1) / J[:, None] + f[:, None] * dg2)
        blk = 3 * _C[ij]
        ds[:, 3 + p, blk : blk + 3] -= a / J[:, None]
    s = np.concatenate([0.5 * (G - G0), -(B - B0)], axis=1)
    return s, ds


def _outer(u, v):
    return u[:, :, None] * v[:, None, :]


def strain_second_variation(q, sigma):
    """sum_m sigma_m d^2 s_m / dq^2, shape (N, 15, 15). sigma: (N, 6), e.g. dW/ds.

    The curvature part uses B_ij = m_ij / J with m_ij = (r_1 x r_2) . r_ij and J = sqrt(g),
    g = G_11 G_22 - G_12^2, so that
    d2B = d2m / J - (dm dg^T + dg dm^T) / (2 J^3) - m d2g / (2 J^3) + 3 m dg dg^T / (4 J^5);
    the three pairs share every term in (r_1, r_2), which are summed before they are formed.
    """
    r1, r2 = q[:, 0], q[:, 1]
    N = q.shape[0]
    H = np.zeros((N, VARIABLES, VARIABLES))
    eye = np.eye(3)
    G = metric(r1, r2)
    a = np.cross(r1, r2)
    J = np.sqrt(G[:, 0] * G[:, 2] - G[:, 1] ** 2)
    iJ = 1.0 / J
    iJ3 = iJ**3
    w = -sigma[:, 3:]  # weights of B_ij (kappa = -B)
    c = q[:, 2:5]  # r_11, r_12, r_22
    m = np.einsum("ni,npi->np", a, c)
    wm = np.einsum("np,np->n", w, m)
    cw = np.einsum("np,npi->ni", w, c)
    dg = np.concatenate(
        [2.0 * (G[:, 2, None] * r1 - G[:, 1, None] * r2), 2.0 * (G[:, 0, None] * r2 - G[:, 1, None] * r1)], axis=1
    )
    # (r_1, r_2) block: metric part
    alpha = sigma[:, 0] - wm * iJ3 * G[:, 2]  # coefficient of I in d2/dr1^2, with -wm/(2J^3) d2g
    beta = sigma[:, 2] - wm * iJ3 * G[:, 0]
    H[:, 0:3, 0:3] = alpha[:, None, None] * eye + (wm * iJ3)[:, None, None] * _outer(r2, r2)
    H[:, 3:6, 3:6] = beta[:, None, None] * eye + (wm * iJ3)[:, None, None] * _outer(r1, r1)
    off = (0.5 * sigma[:, 1] + wm * iJ3 * G[:, 1])[:, None, None] * eye - (wm * iJ3)[:, None, None] * (
        2.0 * _outer(r1, r2) - _outer(r2, r1)
    )
    Sc = _skew(cw) * iJ[:, None, None]
    H[:, 0:3, 3:6] = off - Sc
    H[:, 3:6, 0:3] = np.swapaxes(off, 1, 2) + Sc
    V = np.concatenate([np.cross(r2, cw), np.cross(cw, r1)], axis=1)
    VG = _outer(V, dg) * (0.5 * iJ3)[:, None, None]
    H[:, 0:6, 0:6] += -(VG + np.swapaxes(VG, 1, 2)) + (0.75 * wm * iJ**5)[:, None, None] * _outer(dg, dg)
    # (r_1, r_2) x r_ij blocks
    S1, S2 = _skew(r1) * iJ[:, None, None], _skew(r2) * iJ[:, None, None]
    dga = _outer(dg, a) * (0.5 * iJ3)[:, None, None]  # (N, 6, 3)
    for p in range(3):
        col = slice(6 + 3 * p, 9 + 3 * p)
        wp = w[:, p, None, None]
        blk = np.concatenate([S2, -S1], axis=1) - dga
        blk *= wp
        H[:, 0:6, col] = blk
        H[:, col, 0:6] = np.swapaxes(blk, 1, 2)
    return H
