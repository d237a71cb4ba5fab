"""The refined self certificate's loops over sub-triangle pairs, compiled with numba (imported on
first use by :mod:`cosserat_fem.contact.certify`; cached beside this file). Per pair the same
arithmetic as the numpy distances of :mod:`cosserat_fem.contact.tridist` (six point-triangle
distances, nine edge-edge distances at interior points, 0 where an edge passes through the other
triangle), without temporaries; and the two passes of
:func:`~cosserat_fem.contact.certify.refined_self_clearance` over the pairs of cells."""

from __future__ import annotations

import math

import numpy as np
from numba import njit

_OPTIONS = dict(cache=True, nogil=True, fastmath=False, error_model="numpy")


# vectors are tuples of three floats (kept in registers, no arrays made per pair)


@njit(**_OPTIONS)
def _dot(a, b):
    return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]


@njit(**_OPTIONS)
def _sub(a, b):
    return (a[0] - b[0], a[1] - b[1], a[2] - b[2])


@njit(**_OPTIONS)
def _axpy(t, e, a):  # a + t e
    return (a[0] + t * e[0], a[1] + t * e[1], a[2] + t * e[2])


@njit(**_OPTIONS)
def _cross(a, b):
    return (a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0])


@njit(**_OPTIONS)
def _point_segment_sq(p, a, b):
    e = _sub(b, a)
    t = _dot(_sub(p, a), e) / max(_dot(e, e), 1e-300)
    t = min(max(t, 0.0), 1.0)
    d = _sub(p, _axpy(t, e, a))
    return _dot(d, d)


@njit(**_OPTIONS)
def _point_triangle_sq(p, a, b, c):
    ba, cb, ac = _sub(b, a), _sub(c, b), _sub(a, c)
    n = _cross(ba, _sub(c, a))
    size = max(_dot(ba, ba), _dot(cb, cb), _dot(ac, ac))
    nn = _dot(n, n)
    if (
        nn > 1e-24 * size * size
        and _dot(_cross(ba, _sub(p, a)), n) >= 0
        and _dot(_cross(cb, _sub(p, b)), n) >= 0
        and _dot(_cross(ac, _sub(p, c)), n) >= 0
    ):
        return _dot(_sub(p, a), n) ** 2 / max(nn, 1e-300)
    return min(_point_segment_sq(p, a, b), _point_segment_sq(p, b, c), _point_segment_sq(p, c, a))


@njit(**_OPTIONS)
def _segments_interior_sq(a0, a1, b0, b1):
    u, v, w = _sub(a1, a0), _sub(b1, b0), _sub(a0, b0)
    uu, uv, vv, uw, vw = _dot(u, u), _dot(u, v), _dot(v, v), _dot(u, w), _dot(v, w)
    den = uu * vv - uv * uv
    if not den > 1e-12 * uu * vv:
        return math.inf
    s = (uv * vw - vv * uw) / den
    t = (uu * vw - uv * uw) / den
    if not (0 < s < 1 and 0 < t < 1):
        return math.inf
    d = _sub(_axpy(s, u, w), (t * v[0], t * v[1], t * v[2]))
    return _dot(d, d)


@njit(**_OPTIONS)
def _orient(a, b, c, d):
    return np.sign(_dot(_cross(_sub(b, a), _sub(c, a)), _sub(d, a)))


@njit(**_OPTIONS)
def _edge_crosses(p, q, a, b, c):
    s1, s2 = _orient(p, a, b, c), _orient(q, a, b, c)
    if not s1 * s2 < 0:
        return False
    o1, o2, o3 = _orient(p, q, a, b), _orient(p, q, b, c), _orient(p, q, c, a)
    return o1 != 0 and o1 == o2 and o2 == o3


@njit(**_OPTIONS)
def _corner(T, i):
    return (T[i, 0], T[i, 1], T[i, 2])


@njit(**_OPTIONS)
def triangle_distance_sq(t, u):
    """Squared distance of triangles t, u (3, 3) (corner, xyz); 0 where they cross."""
    t0, t1, t2 = _corner(t, 0), _corner(t, 1), _corner(t, 2)
    u0, u1, u2 = _corner(u, 0), _corner(u, 1), _corner(u, 2)
    best = min(
        _point_triangle_sq(t0, u0, u1, u2),
        _point_triangle_sq(t1, u0, u1, u2),
        _point_triangle_sq(t2, u0, u1, u2),
        _point_triangle_sq(u0, t0, t1, t2),
        _point_triangle_sq(u1, t0, t1, t2),
        _point_triangle_sq(u2, t0, t1, t2),
    )
    if (
        _edge_crosses(t0, t1, u0, u1, u2)
        or _edge_crosses(t1, t2, u0, u1, u2)
        or _edge_crosses(t2, t0, u0, u1, u2)
        or _edge_crosses(u0, u1, t0, t1, t2)
        or _edge_crosses(u1, u2, t0, t1, t2)
        or _edge_crosses(u2, u0, t0, t1, t2)
    ):
        return 0.0
    for a0, a1 in ((t0, t1), (t1, t2), (t2, t0)):
        for b0, b1 in ((u0, u1), (u1, u2), (u2, u0)):
            best = min(best, _segments_interior_sq(a0, a1, b0, b1))
    return best


@njit(**_OPTIONS)
def distances_sq(T, U, out):
    """out[k] = triangle_distance_sq(T[k], U[k]); T, U (k, 3, 3)."""
    for k in range(T.shape[0]):
        out[k] = triangle_distance_sq(T[k], U[k])


@njit(**_OPTIONS)
def _centre_distance(centre, A, s, B, t):
    x, y, z = centre[A, s, 0] - centre[B, t, 0], centre[A, s, 1] - centre[B, t, 1], centre[A, s, 2] - centre[B, t, 2]
    return math.sqrt(x * x + y * y + z * z)


@njit(**_OPTIONS)
def pair_clearances(T, centre, radius, bt, ia, ib, out):
    """The two passes of refined_self_clearance: T (cells, n, 3, 3) the cells' sub-triangles,
    centre (cells, n, 3) and radius (cells, n) their bounding spheres, bt (cells, n) their chord
    bounds; ia, ib (k,) the pairs' cells. Writes out (k,). Returns the number of sub-triangle
    pairs measured exactly."""
    k_count, n = ia.shape[0], T.shape[1]
    high = np.empty(k_count)
    slack = np.empty(k_count)
    G = math.inf
    for k in range(k_count):  # an upper estimate per pair: its sub-triangles of least centre distance - bounds
        A, B = ia[k], ib[k]
        least, far, s0, t0 = math.inf, 0.0, 0, 0
        for s in range(n):
            for t in range(n):
                apart = _centre_distance(centre, A, s, B, t)
                far = max(far, apart)
                v = apart - (bt[A, s] + bt[B, t])
                if v < least:
                    least, s0, t0 = v, s, t
        high[k] = math.sqrt(triangle_distance_sq(T[A, s0], T[B, t0])) - (bt[A, s0] + bt[B, t0])
        slack[k] = 1e-12 * (1.0 + abs(high[k]) + far)
        G = min(G, high[k])
    measured = 0
    for k in range(k_count):  # the sub-triangle pairs that may be below G: measured; the others: their estimate
        A, B = ia[k], ib[k]
        value = high[k]
        for s in range(n):
            for t in range(n):
                need = bt[A, s] + bt[B, t]
                low = _centre_distance(centre, A, s, B, t) - (radius[A, s] + radius[B, t]) - need
                if low <= G + slack[k]:
                    low = math.sqrt(triangle_distance_sq(T[A, s], T[B, t])) - need
                    measured += 1
                value = min(value, low)
        out[k] = value
    return measured
