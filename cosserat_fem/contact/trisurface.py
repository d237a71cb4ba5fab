"""Triangulated surfaces of obstacles: reading and checking a file, exact point-to-surface
distances and the inside test of a closed surface (numpy and SciPy only).

- :func:`read_surface` reads any surface meshio reads (OBJ, STL, PLY, VTU, ...): its triangles
  (quads are split), unreferenced vertices dropped, and refuses with a one-line
  :class:`~cosserat_fem.errors.ContactError` a file that cannot be read, has no triangles, has
  non-finite vertices, degenerate (zero-area or repeated-vertex) or duplicate triangles, or is not
  edge-manifold (an edge shared by more than two triangles).
- :func:`surface_distance` is the exact unsigned distance [length] of points to the triangles
  (closest point on each candidate triangle, Ericson's regions; the candidates are every triangle
  whose bounding sphere can hold a point nearer than the best of the k nearest centroids, so no
  triangle is missed).
- :func:`winding_number` is the generalised winding number (the sum of the signed solid angles
  of the triangles, / 4 pi): +-1 inside a closed, consistently oriented surface, 0 outside.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
from scipy.spatial import cKDTree

from ..errors import ContactError

__all__ = ["read_surface", "check_surface", "surface_distance", "winding_number", "is_closed", "flat_features"]


def read_surface(file, owner="mesh obstacle"):
    """(V (n, 3), F (m, 3)) of a surface mesh file, checked (:func:`check_surface`)."""
    path = Path(file)
    if not path.is_file():
        raise ContactError(
            f"{owner}: mesh file {str(file)!r} does not exist; give the path of a surface mesh (OBJ, STL, PLY, VTU)"
        )
    import meshio

    try:
        m = meshio.read(str(path))
    except Exception as exc:  # meshio raises many kinds; one line names the file and why
        reason = str(exc).splitlines()[0] if str(exc) else type(exc).__name__
        raise ContactError(
            f"{owner}: cannot read mesh file {str(file)!r} ({reason}); give a surface mesh meshio reads (OBJ, STL, PLY, VTU)"
        ) from None
    faces = []
    for block in m.cells:
        if block.type == "triangle":
            faces.append(np.asarray(block.data))
        elif block.type == "quad":
            q = np.asarray(block.data)
            faces += [q[:, [0, 1, 2]], q[:, [0, 2, 3]]]
    if not faces:
        kinds = sorted({b.type for b in m.cells}) or ["none"]
        raise ContactError(
            f"{owner}: mesh file {str(file)!r} has no surface triangles (cells: {', '.join(kinds)}); "
            "give a triangulated surface"
        )
    V = np.asarray(m.points, dtype=float)
    if V.shape[1] == 2:
        V = np.column_stack([V, np.zeros(len(V))])
    F = np.concatenate(faces).astype(np.int64)
    return check_surface(V[:, :3], F, f"{owner} ({path.name})")


def check_surface(V, F, owner="mesh obstacle"):
    """The surface with unreferenced vertices dropped, or a one-line error for a bad one."""
    V, F = np.asarray(V, dtype=float), np.asarray(F, dtype=np.int64)
    if V.ndim != 2 or V.shape[1] != 3 or F.ndim != 2 or F.shape[1] != 3 or len(F) == 0:
        raise ContactError(f"{owner}: needs vertices (n, 3) and triangles (m, 3), got {V.shape} and {F.shape}")
    if F.min() < 0 or F.max() >= len(V):
        raise ContactError(f"{owner}: a triangle refers to vertex {int(F.max())}, but there are {len(V)} vertices")
    used, F = np.unique(F, return_inverse=True)
    V, F = V[used], F.reshape(-1, 3)
    if not np.all(np.isfinite(V)):
        raise ContactError(f"{owner}: some vertex coordinates are not finite (NaN or inf); fix the mesh file")
    size = float(np.linalg.norm(np.ptp(V, axis=0)))
    area = 0.5 * np.linalg.norm(np.cross(V[F[:, 1]] - V[F[:, 0]], V[F[:, 2]] - V[F[:, 0]]), axis=1)
    bad = np.flatnonzero((area <= 1e-12 * size**2) | (F[:, 0] == F[:, 1]) | (F[:, 1] == F[:, 2]) | (F[:, 0] == F[:, 2]))
    if bad.size:
        c = V[F[bad[0]]].mean(axis=0)
        raise ContactError(
            f"{owner}: {bad.size} degenerate triangle(s) (zero area or a repeated vertex), the first near "
            f"({c[0]:.4g}, {c[1]:.4g}, {c[2]:.4g}); remove them from the mesh"
        )
    key = np.sort(F, axis=1)
    if len(np.unique(key, axis=0)) < len(F):
        raise ContactError(f"{owner}: the mesh has duplicate triangles (the same three vertices twice); remove them")
    edges, counts = np.unique(
        np.sort(np.concatenate([F[:, [0, 1]], F[:, [1, 2]], F[:, [2, 0]]]), axis=1), axis=0, return_counts=True
    )
    if counts.max() > 2:
        e = edges[np.argmax(counts)]
        c = 0.5 * (V[e[0]] + V[e[1]])
        raise ContactError(
            f"{owner}: the mesh is not manifold: {int(np.sum(counts > 2))} edge(s) shared by more than two triangles, "
            f"one at ({c[0]:.4g}, {c[1]:.4g}, {c[2]:.4g}); give a manifold surface (each edge in at most two triangles)"
        )
    return V, F


def is_closed(F):
    """True when every edge is shared by exactly two triangles (a closed surface)."""
    e = np.sort(np.concatenate([F[:, [0, 1]], F[:, [1, 2]], F[:, [2, 0]]]), axis=1)
    return bool(np.all(np.unique(e, axis=0, return_counts=True)[1] == 2))


def flat_features(V, F, tol=1e-9):
    """(flat_edge: dict (i, j) sorted -> bool, flat_vertex (n,) bool): an edge is flat when its two
    triangles are coplanar (1 - cos of their normals' angle < tol), a vertex when all its
    triangles are (boundary edges and their vertices are never flat)."""
    n = np.cross(V[F[:, 1]] - V[F[:, 0]], V[F[:, 2]] - V[F[:, 0]])
    n /= np.linalg.norm(n, axis=1)[:, None]
    faces_of = {}
    for k, f in enumerate(F):
        for a, b in ((f[0], f[1]), (f[1], f[2]), (f[2], f[0])):
            faces_of.setdefault((min(a, b), max(a, b)), []).append(k)
    flat_edge = {}
    flat_vertex = np.ones(len(V), dtype=bool)
    for e, ks in faces_of.items():
        flat = len(ks) == 2 and 1.0 - abs(float(n[ks[0]] @ n[ks[1]])) < tol
        flat_edge[e] = flat
        if not flat:
            flat_vertex[list(e)] = False
    return flat_edge, flat_vertex


def _closest_on_triangles(P, A, B, C):
    """Closest points on triangles (A, B, C) (k, 3) to points P (k, 3) (Ericson, Real-Time
    Collision Detection, 5.1.5), vectorised over the Voronoi regions."""
    ab, ac, ap = B - A, C - A, P - A
    d1, d2 = np.einsum("ij,ij->i", ab, ap), np.einsum("ij,ij->i", ac, ap)
    bp = P - B
    d3, d4 = np.einsum("ij,ij->i", ab, bp), np.einsum("ij,ij->i", ac, bp)
    cp = P - C
    d5, d6 = np.einsum("ij,ij->i", ab, cp), np.einsum("ij,ij->i", ac, cp)
    va, vb, vc = d3 * d6 - d5 * d4, d5 * d2 - d1 * d6, d1 * d4 - d3 * d2
    with np.errstate(divide="ignore", invalid="ignore"):
        denom = 1.0 / (va + vb + vc)
        v, w = vb * denom, vc * denom
        out = A + ab * v[:, None] + ac * w[:, None]  # the face region
        region = np.zeros(len(P), dtype=np.int8)
        # edges
        t_ab = d1 / (d1 - d3)
        t_ac = d2 / (d2 - d6)
        t_bc = (d4 - d3) / ((d4 - d3) + (d5 - d6))
    m = (vc <= 0) & (d1 >= 0) & (d3 <= 0)
    out[m], region[m] = A[m] + t_ab[m, None] * ab[m], 1
    m = (vb <= 0) & (d2 >= 0) & (d6 <= 0)
    out[m], region[m] = A[m] + t_ac[m, None] * ac[m], 2
    m = (va <= 0) & ((d4 - d3) >= 0) & ((d5 - d6) >= 0)
    out[m], region[m] = B[m] + t_bc[m, None] * (C[m] - B[m]), 3
    # vertices (last: they override)
    m = (d1 <= 0) & (d2 <= 0)
    out[m], region[m] = A[m], 4
    m = (d3 >= 0) & (d4 <= d3)
    out[m], region[m] = B[m], 5
    m = (d6 >= 0) & (d5 <= d6)
    out[m], region[m] = C[m], 6
    return out, region


def surface_distance(x, V, F, k=8, chunk=400_000, hessian=False):
    """Exact unsigned distance [length] of points x (n, 3) to the triangles (V, F), and the
    closest points (n, 3); with ``hessian``, also the Hessian of the distance (n, 3, 3): 0 where
    the closest point is inside a triangle, (I - n n^T - t t^T) / d on an edge (t its direction),
    (I - n n^T) / d at a vertex."""
    x = np.asarray(x, dtype=float)
    T = V[F]
    cent = T.mean(axis=1)
    rad = np.linalg.norm(T - cent[:, None, :], axis=2).max(axis=1)
    tree = cKDTree(cent)
    k = min(k, len(F))
    _, near = tree.query(x, k=k)
    near = near.reshape(len(x), -1)
    best = np.full(len(x), np.inf)
    for j in range(near.shape[1]):
        f = near[:, j]
        q, _ = _closest_on_triangles(x, T[f, 0], T[f, 1], T[f, 2])
        best = np.minimum(best, np.linalg.norm(q - x, axis=1))
    # every triangle that could be nearer: its centroid within best + its radius
    lists = tree.query_ball_point(x, best + rad.max() + 1e-12)
    counts = np.fromiter((len(v) for v in lists), dtype=np.int64, count=len(lists))
    pi = np.repeat(np.arange(len(x)), counts)
    fi = np.fromiter((f for v in lists for f in v), dtype=np.int64, count=int(counts.sum()))
    dist = np.full(len(x), np.inf)
    closest = np.zeros_like(x)
    edge = np.zeros_like(x)  # the direction of the edge the closest point is on (0: none)
    kind = np.zeros(len(x), dtype=np.int8)  # 0 face, 1 edge, 2 vertex
    for s in range(0, pi.size, chunk):
        p, f = pi[s : s + chunk], fi[s : s + chunk]
        q, region = _closest_on_triangles(x[p], T[f, 0], T[f, 1], T[f, 2])
        d = np.linalg.norm(q - x[p], axis=1)
        order = np.lexsort((d, p))  # per point, its nearest first
        p, d, q, f, region = p[order], d[order], q[order], f[order], region[order]
        first = np.r_[True, p[1:] != p[:-1]]
        better = d[first] < dist[p[first]]
        idx = p[first][better]
        dist[idx] = d[first][better]
        closest[idx] = q[first][better]
        r, ff = region[first][better], f[first][better]
        kind[idx] = np.where(r == 0, 0, np.where(r <= 3, 1, 2))
        ends = np.array([[0, 0], [0, 1], [0, 2], [1, 2]])[np.minimum(r, 3)]
        t = T[ff, ends[:, 1]] - T[ff, ends[:, 0]]
        on_edge = (r >= 1) & (r <= 3)
        edge[idx] = np.where(on_edge[:, None], t / np.maximum(np.linalg.norm(t, axis=1), 1e-300)[:, None], 0.0)
    if not hessian:
        return dist, closest
    n = (x - closest) / np.maximum(dist, 1e-300)[:, None]
    H = np.eye(3) - n[:, :, None] * n[:, None, :] - edge[:, :, None] * edge[:, None, :]
    H = np.where((kind > 0)[:, None, None], H / np.maximum(dist, 1e-300)[:, None, None], 0.0)
    return dist, closest, H


def winding_number(x, V, F, chunk=2_000_000):
    """Generalised winding number of points x (n, 3) with respect to the triangles (V, F)
    (Van Oosterom and Strackee's solid angle, summed / 4 pi)."""
    x = np.asarray(x, dtype=float)
    T = V[F]
    out = np.zeros(len(x))
    step = max(1, chunk // max(len(F), 1))
    for s in range(0, len(x), step):
        p = x[s : s + step, None, None, :]
        a, b, c = T[None, :, 0] - p[:, :, 0], T[None, :, 1] - p[:, :, 0], T[None, :, 2] - p[:, :, 0]
        la, lb, lc = (np.linalg.norm(v, axis=2) for v in (a, b, c))
        num = np.einsum("pfi,pfi->pf", a, np.cross(b, c))
        den = la * lb * lc + np.einsum("pfi,pfi->pf", a, b) * lc + np.einsum("pfi,pfi->pf", b, c) * la
        den += np.einsum("pfi,pfi->pf", c, a) * lb
        out[s : s + step] = 2.0 * np.arctan2(num, den).sum(axis=1) / (4 * np.pi)
    return out
