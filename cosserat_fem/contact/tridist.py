"""Distances between flat triangles, vectorised over pairs (numpy): what the refined certificate
of self-contact (:mod:`cosserat_fem.contact.certify`) measures between two sub-triangulations.

The distance of two triangles that do not cross is attained at a vertex of one and the other
triangle, or at interior points of an edge of each (where the segments' common perpendicular
meets both). So it is the least of the 6 point-triangle distances and of the 9 edge-edge
distances whose closest points are interior to both edges (those with an end of an edge as
closest point are point-triangle distances already). Triangles that cross (an edge of one passes
strictly through the other) are at distance 0.
"""

from __future__ import annotations

import numpy as np

__all__ = ["triangle_distance_sq"]


def _dot(a, b):
    return np.einsum("...i,...i->...", a, b)


def _point_segment_sq(p, a, b):
    e = b - a
    t = np.clip(_dot(p - a, e) / np.maximum(_dot(e, e), 1e-300), 0.0, 1.0)
    d = p - (a + t[..., None] * e)
    return _dot(d, d)


def _point_triangle_sq(p, a, b, c):
    """Squared distance of points p to triangles abc (all (..., 3)): the plane's where p's
    projection falls inside, else the nearest edge's."""
    n = np.cross(b - a, c - a)
    size = np.maximum.reduce([_dot(b - a, b - a), _dot(c - b, c - b), _dot(a - c, a - c)])
    nn = _dot(n, n)
    inside = nn > 1e-24 * size * size  # a degenerate (flat) triangle: its edges' distance only
    nn = np.maximum(nn, 1e-300)
    for u, v in ((a, b), (b, c), (c, a)):
        inside &= _dot(np.cross(v - u, p - u), n) >= 0
    plane = _dot(p - a, n) ** 2 / nn
    edges = np.minimum.reduce([_point_segment_sq(p, u, v) for u, v in ((a, b), (b, c), (c, a))])
    return np.where(inside, plane, edges)


def _segments_interior_sq(a0, a1, b0, b1):
    """Squared distance of segments at their common perpendicular where it meets both strictly
    inside; inf elsewhere (and for parallel segments: their distance is at an end)."""
    u, v, w = a1 - a0, b1 - b0, a0 - b0
    uu, uv, vv, uw, vw = _dot(u, u), _dot(u, v), _dot(v, v), _dot(u, w), _dot(v, w)
    den = uu * vv - uv * uv
    ok = den > 1e-12 * uu * vv
    safe = np.where(ok, den, 1.0)
    s = (uv * vw - vv * uw) / safe
    t = (uu * vw - uv * uw) / safe
    ok &= (s > 0) & (s < 1) & (t > 0) & (t < 1)
    d = w + s[..., None] * u - t[..., None] * v
    return np.where(ok, _dot(d, d), np.inf)


def _orient(a, b, c, d):
    return np.sign(_dot(np.cross(b - a, c - a), d - a))


def _edge_crosses(p, q, a, b, c):
    """Segment pq passes strictly through triangle abc (orientation tests)."""
    s1, s2 = _orient(p, a, b, c), _orient(q, a, b, c)
    o1, o2, o3 = _orient(p, q, a, b), _orient(p, q, b, c), _orient(p, q, c, a)
    return (s1 * s2 < 0) & (o1 != 0) & (o1 == o2) & (o2 == o3)


def triangle_distance_sq(T, U):
    """Squared distances [length^2] of triangle pairs: T, U (..., 3, 3) (corner, xyz), broadcast
    against each other; 0 where they cross (module docstring)."""
    T, U = np.broadcast_arrays(np.asarray(T, dtype=float), np.asarray(U, dtype=float))
    t, u = [T[..., k, :] for k in range(3)], [U[..., k, :] for k in range(3)]
    best = np.minimum.reduce(
        [_point_triangle_sq(p, *u) for p in t] + [_point_triangle_sq(p, *t) for p in u]
    )
    crossing = np.zeros(best.shape, dtype=bool)
    for i in range(3):
        a0, a1 = t[i], t[(i + 1) % 3]
        crossing |= _edge_crosses(a0, a1, *u)
        b0, b1 = u[i], u[(i + 1) % 3]
        crossing |= _edge_crosses(b0, b1, *t)
        for j in range(3):
            best = np.minimum(best, _segments_interior_sq(a0, a1, u[j], u[(j + 1) % 3]))
    return np.where(crossing, 0.0, best)
