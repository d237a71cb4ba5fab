"""Differential geometry of a parametrised surface from its partial derivatives (eq. 5-16).

Pure numpy: it takes the partial derivatives of r(a1, a2) at some points and knows nothing of how
they were computed (finite elements, finite differences or closed forms).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

__all__ = ["SurfaceGeometry", "surface_geometry"]


@dataclass(frozen=True)
class SurfaceGeometry:
    """Geometry of a surface at a set of points; ``...`` is the shape of the point set.

    r: positions, (..., 3). n: unit normal r_1 x r_2 / |r_1 x r_2|, (..., 3).
    G: metric G_ij, (..., 2, 2). B: curvature B_ij = n . r_ij, (..., 2, 2).
    H: mean curvature (eq. 12), (...). K: Gaussian curvature (eq. 13), (...).
    christoffel: Gamma^k_ij (eq. 15), indexed [..., k, i, j], (..., 2, 2, 2).
    codazzi: residuals of the two Mainardi-Codazzi equations (eq. 16), (..., 2); zero for any
    smooth surface, so it measures how far a discrete B is from a compatible one.
    """

    r: np.ndarray
    n: np.ndarray
    G: np.ndarray
    B: np.ndarray
    H: np.ndarray
    K: np.ndarray
    christoffel: np.ndarray
    codazzi: np.ndarray

    @property
    def area_element(self):
        """sqrt(det G), (...)."""
        return np.sqrt(np.linalg.det(self.G))


def _d(D, p, q):
    return D[(p, q)]


def surface_geometry(D):
    """Geometry from partial derivatives.

    D: mapping (p, q) -> d^(p+q) r / da1^p da2^q, each shape (..., 3), for all p + q <= 3.
    """
    r1, r2 = _d(D, 1, 0), _d(D, 0, 1)
    rr = {(0, 0): _d(D, 2, 0), (0, 1): _d(D, 1, 1), (1, 0): _d(D, 1, 1), (1, 1): _d(D, 0, 2)}
    dot = lambda a, b: np.sum(a * b, axis=-1)  # noqa: E731
    tangents = (r1, r2)
    G = np.empty(r1.shape[:-1] + (2, 2))
    for i in range(2):
        for j in range(2):
            G[..., i, j] = dot(tangents[i], tangents[j])
    detG = G[..., 0, 0] * G[..., 1, 1] - G[..., 0, 1] ** 2
    Ginv = np.empty_like(G)
    Ginv[..., 0, 0] = G[..., 1, 1] / detG
    Ginv[..., 1, 1] = G[..., 0, 0] / detG
    Ginv[..., 0, 1] = Ginv[..., 1, 0] = -G[..., 0, 1] / detG
    a = np.cross(r1, r2)
    J = np.linalg.norm(a, axis=-1)
    n = a / J[..., None]
    B = np.empty_like(G)
    for i in range(2):
        for j in range(2):
            B[..., i, j] = dot(n, rr[i, j])
    H = (G[..., 0, 0] * B[..., 1, 1] - 2 * G[..., 0, 1] * B[..., 0, 1] + G[..., 1, 1] * B[..., 0, 0]) / (2 * detG)
    K = (B[..., 0, 0] * B[..., 1, 1] - B[..., 0, 1] ** 2) / detG
    # Gamma^k_ij = G^kl (r_ij . r_l)
    proj = np.empty(r1.shape[:-1] + (2, 2, 2))  # [l, i, j] = r_ij . r_l
    for l in range(2):
        for i in range(2):
            for j in range(2):
                proj[..., l, i, j] = dot(rr[i, j], tangents[l])
    gamma = np.einsum("...kl,...lij->...kij", Ginv, proj)
    # derivatives of B_ij along a_k: n_k . r_ij + n . r_ijk, n_k = (a_k - n (n . a_k)) / |a|
    rrr = {
        (0, 0, 0): _d(D, 3, 0),
        (0, 0, 1): _d(D, 2, 1),
        (0, 1, 1): _d(D, 1, 2),
        (1, 1, 1): _d(D, 0, 3),
    }

    def third(i, j, k):
        return rrr[tuple(sorted((i, j, k)))]

    dn = []
    for k in range(2):
        ak = np.cross(rr[0, k], r2) + np.cross(r1, rr[1, k])
        dn.append((ak - n * dot(n, ak)[..., None]) / J[..., None])

    def dB(i, j, k):
        return dot(dn[k], rr[i, j]) + dot(n, third(i, j, k))

    g = lambda k, i, j: gamma[..., k, i, j]  # noqa: E731
    b = lambda i, j: B[..., i, j]  # noqa: E731
    res1 = (
        dB(0, 0, 1) - dB(0, 1, 0) - (b(0, 0) * g(0, 0, 1) + b(0, 1) * (g(1, 0, 1) - g(0, 0, 0)) - b(1, 1) * g(1, 0, 0))
    )
    res2 = (
        dB(0, 1, 1) - dB(1, 1, 0) - (b(0, 0) * g(0, 1, 1) + b(0, 1) * (g(1, 1, 1) - g(0, 0, 1)) - b(1, 1) * g(1, 0, 1))
    )
    return SurfaceGeometry(
        r=_d(D, 0, 0), n=n, G=G, B=B, H=H, K=K, christoffel=gamma, codazzi=np.stack([res1, res2], axis=-1)
    )
