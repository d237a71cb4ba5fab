"""The paper's internal force t + l (eq. 32-34): rigidity matrix K(r), coupling force l.

Derivation (consistent with eq. 29-30; written for any material W = s^T Q s, which covers the
simplified Phi/Psi/Theta model and the mixed one). Split Q into its stretch block Q_ee, bending
block Q_kk and coupling block Q_ek (3 x 3 each). At node n with rest area A_n and difference
vectors q = D X (r_1, r_2, r_p for p = 11, 12, 22):

* stretch (the Phi terms): the stresses sigma = 2 Q_ee eps give
  p_11 = A sigma_11, p_12 = p_21 = A sigma_12 / 2, p_22 = A sigma_22 (for the simplified model
  p_ij = A Phi_ij (G_ij - G0_ij)), and
  t_stretch = sum_ij D_i^T (p_ij D_j r); this is exactly dE_stretch/dr and is linear in r once
  the p_ij are frozen: the adjoint difference D_i^T plays the role of -D_i^- of Terzopoulos
  et al. (1987).
* bending (the Psi terms), with the normal n frozen (Terzopoulos' step: dB_p ~ n . dr_p):
  dE_bend/dr ~ sum_p D_p^T (A (2 Q_kk (B - B0))_p n)
             = sum_pq D_p^T (2 A Q_kk,pq n n^T) D_q r  -  sum_p D_p^T (A (2 Q_kk B0)_p n).
  The first part is K_bend r (for the simplified model q_pq = 2 A Psi_p delta_pq n n^T); the
  second, t0, is a constant of the step (zero for a flat rest state, where t = K(r) r is eq. 34
  exactly). Writing it as K r alone would need q ~ Psi (B - B0) / B, singular where B = 0: the
  "singularity problem" the paper's split avoids.
* coupling (the Theta terms), with the same frozen normal:
  l = sum_ij D_i^T (A tau_ij D_j r) - sum_p D_p^T (A (2 Q_ek^T eps)_p n),
  tau = 2 Q_ek kappa (tau_12 halved as p_12).

So t = K(r) r - t0, and K(r) r - t0 + l equals the exact gradient of the discrete energy except
for the terms in dn (B changes by n . dr_p only): at a flat rest state both agree to first order.

The normal: n = r_1 x r_2 / |r_1 x r_2| from the variant's tangents. With ``previous_normals``
given, a node where B_ij = 0 (flat, |B| <= 1e-12 (|r_1| / h1 + |r_2| / h2)) or where the tangents
are degenerate keeps the previous normal (paper section 5); without it, a degenerate node has no
normal (its bending terms are dropped).
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from .kernel import curvature, frame, metric

__all__ = ["PaperTerms", "paper_normals", "paper_terms"]


class PaperTerms(NamedTuple):
    """stiffness: K(r), CSR (N, N) [force/length]; rest_force: t0, (N,) [force];
    coupling: l, (N,) [force]; normals: the normals used, (node_count, 3)."""

    stiffness: object
    rest_force: np.ndarray
    coupling: np.ndarray
    normals: np.ndarray


def paper_normals(q, spacing, previous=None):
    """Nodal normals (node_count, 3) by the rule of the module docstring. q: (n, 5, 3);
    spacing: (h1, h2); previous: (n, 3) or None."""
    _, _, n, valid = frame(q[:, 0], q[:, 1])
    if previous is None:
        return n
    previous = np.asarray(previous, dtype=float)
    if previous.shape != n.shape:
        from ..errors import MeshError

        raise MeshError(f"previous_normals must have shape {n.shape}, got {previous.shape}")
    h1, h2 = spacing
    scale = np.linalg.norm(q[:, 0], axis=1) / h1 + np.linalg.norm(q[:, 1], axis=1) / h2
    flat = np.abs(curvature(q, n)).max(axis=1) <= 1e-12 * scale
    keep = flat | ~valid
    return np.where(keep[:, None], previous, n)


def _stretch_block(A, sig, r1, r2):
    """The force blocks A (p_1j r_j, p_2j r_j), (n, 6), of stretch-type stresses sig (n, 3)."""
    p11, p12, p22 = A * sig[:, 0], 0.5 * A * sig[:, 1], A * sig[:, 2]
    return np.concatenate([p11[:, None] * r1 + p12[:, None] * r2, p12[:, None] * r1 + p22[:, None] * r2], axis=1)


def paper_terms(shell, dofs, previous_normals=None):
    """:class:`PaperTerms` of an FD shell at dofs (N,)."""
    S = shell.stacked_operator
    nn = shell.node_count
    q = (S @ dofs).reshape(nn, 5, 3)
    r1, r2 = q[:, 0], q[:, 1]
    normal = paper_normals(q, shell.spacing, previous_normals)
    A = shell.node_area
    Q = shell.Q
    Qee, Qkk, Qek = Q[:, :3, :3], Q[:, 3:, 3:], Q[:, :3, 3:]
    eps = 0.5 * (metric(r1, r2) - shell.G0)
    kappa = -(curvature(q, normal) - shell.B0)
    # K = S^T blockdiag(M_n) S with M_n = P_n (x) I on (r_1, r_2) and W_n (x) n n^T on r_ij
    sig = 2.0 * np.einsum("nij,nj->ni", Qee, eps)
    P = np.empty((nn, 2, 2))
    P[:, 0, 0], P[:, 1, 1] = A * sig[:, 0], A * sig[:, 2]
    P[:, 0, 1] = P[:, 1, 0] = 0.5 * A * sig[:, 1]
    K = shell.paper_stiffness.matrix(P, 2.0 * A[:, None, None] * Qkk, normal)
    t0 = np.zeros((nn, 15))
    bend0 = 2.0 * np.einsum("nij,nj->ni", Qkk, shell.B0)
    for p in range(3):
        t0[:, 6 + 3 * p : 9 + 3 * p] = (A * bend0[:, p])[:, None] * normal
    lv = np.zeros((nn, 15))
    lv[:, 0:6] = _stretch_block(A, 2.0 * np.einsum("nij,nj->ni", Qek, kappa), r1, r2)
    coup = 2.0 * np.einsum("nji,nj->ni", Qek, eps)  # (2 Q_ek^T eps)_p
    for p in range(3):
        lv[:, 6 + 3 * p : 9 + 3 * p] = -(A * coup[:, p])[:, None] * normal
    return PaperTerms(K, S.T @ t0.ravel(), S.T @ lv.ravel(), normal)
