"""An independent check of self-intersection: edge-triangle pairs of a triangulated surface that
cross, by orientation tests (no ipctk, so that it can judge the self-contact that uses ipctk).

Segment pq crosses triangle abc when p and q lie strictly on opposite sides of the plane abc
and the line pq passes strictly inside the triangle: orient(p, a, b, c) and orient(q, a, b, c)
have opposite signs, and orient(p, q, a, b), orient(p, q, b, c), orient(p, q, c, a) have one
sign. Pairs that share a vertex are not counted. The orientation determinants are evaluated in
floating point; touching and coplanar configurations (a zero determinant) count as not
crossing, so only strict crossings are reported.
"""

from __future__ import annotations

import numpy as np
from scipy.spatial import cKDTree

__all__ = ["crossing_pairs", "sampled_surface", "chord_error"]


def _orient(a, b, c, d):
    """Sign of det[b - a, c - a, d - a] for stacks of points (k, 3)."""
    return np.sign(np.einsum("ij,ij->i", np.cross(b - a, c - a), d - a))


def crossing_pairs(points, faces, chunk=200_000):
    """Number of (edge, triangle) pairs of the triangulation that cross (module docstring).

    points: (n, 3); faces: (m, 3) vertex indices. Broad phase: every edge against the triangles
    whose centroid lies within (half the longest edge + the largest centroid-vertex distance)
    of the edge's midpoint (a bound that cannot miss a crossing)."""
    points = np.asarray(points, dtype=float)
    faces = np.asarray(faces, dtype=int)
    e = np.concatenate([faces[:, [0, 1]], faces[:, [1, 2]], faces[:, [2, 0]]])
    edges = np.unique(np.sort(e, axis=1), axis=0)
    mid = points[edges].mean(axis=1)
    cent = points[faces].mean(axis=1)
    half = 0.5 * np.linalg.norm(points[edges[:, 0]] - points[edges[:, 1]], axis=1).max()
    reach = np.linalg.norm(points[faces] - cent[:, None, :], axis=2).max()
    tree = cKDTree(cent)
    lists = tree.query_ball_point(mid, half + reach + 1e-12 * (1 + np.abs(points).max()))
    counts = np.fromiter((len(v) for v in lists), dtype=np.int64, count=len(lists))
    ei = np.repeat(np.arange(len(edges)), counts)
    fi = np.fromiter((f for v in lists for f in v), dtype=np.int64, count=int(counts.sum()))
    total = 0
    for s in range(0, ei.size, chunk):
        E, F = edges[ei[s : s + chunk]], faces[fi[s : s + chunk]]
        shared = (E[:, :, None] == F[:, None, :]).any(axis=(1, 2))
        E, F = E[~shared], F[~shared]
        p, q = points[E[:, 0]], points[E[:, 1]]
        a, b, c = points[F[:, 0]], points[F[:, 1]], points[F[:, 2]]
        s1, s2 = _orient(p, a, b, c), _orient(q, a, b, c)
        o1, o2, o3 = _orient(p, q, a, b), _orient(p, q, b, c), _orient(p, q, c, a)
        hit = (s1 * s2 < 0) & (o1 != 0) & (o1 == o2) & (o2 == o3)
        total += int(hit.sum())
    return total


def sampled_surface(shell, dofs, per_element=4):
    """(points (n, 3), faces (m, 3)) of the surface r(a) sampled ``per_element`` times per
    element and direction: on a grid two triangles per cell (finer than the default proxy, 2),
    on a triangle mesh its ``sample`` (every triangle split into per_element^2, the points shared
    by neighbours, across a periodic seam too, merged)."""
    if hasattr(shell.grid, "sample"):  # a triangle mesh (discretization-protocol.md, "Sampling")
        a1, a2, cells = shell.grid.sample(per_element)
        return shell.evaluate(dofs, a1, a2).reshape(-1, 3), np.asarray(cells, dtype=int)
    from ..sampling import sample_grid
    from .proxy import grid_triangles

    A1, A2 = sample_grid(shell, per_element)
    x = shell.evaluate(dofs, A1, A2).reshape(-1, 3)
    return x, grid_triangles(*A1.shape)


def chord_error(shell, dofs, per_element=2, fine=4):
    """The largest distance [length] between the surface r(a) and the proxy's flat triangles at
    the same parameter, over a grid ``fine`` times finer than the proxy (``per_element`` samples
    per element): for each fine point, |r(a) - the linear interpolation of its proxy triangle's
    corners| (the proxy's triangles split each cell along the diagonal from (i, j) to (i + 1, j + 1),
    as :func:`~cosserat_fem.contact.proxy.grid_triangles`). The true surface is within this of
    the proxy, so it is clear of an obstacle when the proxy's gap exceeds it (plus the dip of a flat
    triangle into a curved obstacle, h^2 / (8 rho)), and clear of itself when the proxy's smallest
    self distance exceeds twice it."""
    from ..sampling import sample_grid

    A1, A2 = sample_grid(shell, per_element * fine)
    X = shell.evaluate(dofs, A1, A2).reshape(A1.shape + (3,))
    P = X[::fine, ::fine]  # the proxy's points are the fine grid's every fine-th
    m1, m2 = P.shape[0] - 1, P.shape[1] - 1
    k = np.arange(m1 * fine + 1)
    i = np.minimum(k // fine, m1 - 1)
    u = (k - i * fine) / fine
    l_ = np.arange(m2 * fine + 1)
    j = np.minimum(l_ // fine, m2 - 1)
    v = (l_ - j * fine) / fine
    I, J = np.meshgrid(i, j, indexing="ij")
    U, V = np.meshgrid(u, v, indexing="ij")
    a, b, c, d = P[I, J], P[I + 1, J], P[I + 1, J + 1], P[I, J + 1]
    lower = (V <= U)[..., None]
    Uc, Vc = U[..., None], V[..., None]
    flat = np.where(lower, a + Uc * (b - a) + Vc * (c - b), a + Vc * (d - a) + Uc * (c - d))
    return float(np.linalg.norm(X - flat, axis=-1).max())
