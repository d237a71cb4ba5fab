"""A bound on how far the Hermite surface is from its collision proxy, and the margins that fold
it into the contact distances (docs/contact.md, "The guarantee").

**The chord bound.** A proxy cell is a parametric rectangle h1 x h2 split into two right
triangles; on each the proxy is the linear interpolation I r of the surface r(a) at its corners.
At a point p of a triangle with barycentric weights l_i and corners v_i, Taylor's formula with
the integral remainder about p gives r(p) - I r(p) = -sum_i l_i int_0^1 (1 - t) D2r[v_i - p, v_i - p] dt,
so with n_ij >= |d2 r / da_i da_j| (the norms of the second partial derivatives) over the
triangle, and S_jk = sum_i l_i |dv_ij dv_ik| (dv_i = v_i - p),

    |r(p) - I r(p)| <= 1/2 (n_11 S_11 + 2 n_12 S_12 + n_22 S_22) <= (h^T N h) / 8,

since on a right triangle with legs h1, h2 S_11 <= h1^2 / 4, S_22 <= h2^2 / 4 and S_12 <=
sqrt(S_11 S_22) (Cauchy-Schwarz). For a sheet rolled on a cylinder of radius R (n_11 = 1 / R,
the rest 0) this is h1^2 / (8 R), the sagitta to leading order. The shell has exact second
derivatives. Only the normal part of the deviation separates the surface from the proxy (a
tangential one moves a point along the proxy's triangles, not off them), so n_ij is the normal
part |nu . d2 r / da_i da_j| = |B_ij|, the exact second fundamental form (the bound is then
kappa_s h^2 / 8 for a normal curvature kappa_s, to first order in the tilt between nu and the
triangle's normal). n_ij over a cell is taken as its largest value at a 5 x 5 grid of points of the
cell (the corners nudged inside, so that a cell on an element boundary sees its own element)
plus delta times the largest normal part of its gradient (the third derivatives) there, delta =
|h| / 8 the farthest any point of the cell is from a sample. That
last step is a first-order estimate, not a proof (the third derivatives vary too); the contact
models multiply the bound by a safety factor besides.

**The dip.** A flat triangle whose corners are clear of a convex obstacle can reach into it by at
most R_c^2 / (2 rho), R_c its circumradius (half the longest edge, the diagonal h_p, on a right
triangle) and rho the obstacle's smallest radius of curvature: h_p^2 / (8 rho).
"""

from __future__ import annotations

import math

import numpy as np

__all__ = ["cell_bounds", "rectangle_bounds", "point_bounds", "chord_bound", "obstacle_dip", "obstacle_radius", "ratchet"]

_OFFSETS = np.array([1e-9, 0.25, 0.5, 0.75, 1.0 - 1e-9])  # the 5 x 5 samples of a cell, in cell coordinates
_K = _OFFSETS.size


def cell_bounds(shell, dofs, proxy):
    """The chord bound [length] of every proxy cell, shape (m1 - 1, m2 - 1): the largest
    distance of the surface r(a) over the cell from the proxy's two flat triangles (module
    docstring), from the exact second and third derivatives of the Hermite surface."""
    A1, A2 = proxy.A1, proxy.A2
    a1, a2 = A1[:, 0], A2[0, :]
    h1, h2 = np.diff(a1), np.diff(a2)  # parametric cell sizes
    s1 = a1[:-1, None] + h1[:, None] * _OFFSETS[None, :]  # (m1 - 1, 3)
    s2 = a2[:-1, None] + h2[:, None] * _OFFSETS[None, :]
    P1 = np.broadcast_to(s1[:, None, :, None], (h1.size, h2.size, _K, _K))
    P2 = np.broadcast_to(s2[None, :, None, :], (h1.size, h2.size, _K, _K))
    sampler = _sampler(shell, proxy, P1, P2)
    H1, H2 = h1[:, None], h2[None, :]
    delta = np.hypot(H1, H2) / (2 * (_K - 1))
    loops = _loops() if getattr(sampler, "fast", False) else None
    if loops is not None:  # the same bound in one compiled pass over the samples
        values, rows = sampler.products(dofs)
        out = np.empty(h1.size * h2.size)
        cells1, cells2 = (np.ascontiguousarray(np.broadcast_to(H, delta.shape)).ravel() for H in (H1, H2))
        loops.cell_bounds(values, rows, *sampler.inv_h, _K * _K, cells1, cells2, delta.ravel(), out)
        return out.reshape(h1.size, h2.size)
    return _bounds_of(sampler(dofs), H1, H2, delta, (h1.size, h2.size))


def _bounds_of(D, h1, h2, delta, shape):
    """The bound h^T N h / 8 of rectangles of sizes h1 x h2 from the derivatives D at their
    _K x _K samples (each D[k] of shape ``shape`` + (_K, _K, 3)): N from the largest normal parts
    of the second derivatives, each plus delta x the largest normal part of the third (module
    docstring)."""
    nu = np.cross(D[(1, 0)], D[(0, 1)])
    nu /= np.maximum(np.linalg.norm(nu, axis=-1, keepdims=True), 1e-300)

    def norm(k):  # |nu . d r|: the normal part (the second fundamental form for k of order 2)
        return np.abs(np.einsum("...i,...i->...", nu, D[k])).reshape(shape + (_K * _K,))

    n = {}
    for (i, j), third in (((2, 0), ((3, 0), (2, 1))), ((1, 1), ((2, 1), (1, 2))), ((0, 2), ((1, 2), (0, 3)))):
        slope = np.hypot(norm(third[0]), norm(third[1])).max(axis=-1)
        n[(i, j)] = norm((i, j)).max(axis=-1) + delta * slope
    return (n[(2, 0)] * h1**2 + 2.0 * n[(1, 1)] * h1 * h2 + n[(0, 2)] * h2**2) / 8.0


def rectangle_bounds(shell, dofs, lo1, lo2, h1, h2):
    """The chord bound [length] of parametric rectangles [lo1, lo1 + h1] x [lo2, lo2 + h2] (arrays
    of one shape, each inside one element), as :func:`cell_bounds` makes it for the proxy's cells,
    from ``shell.derivatives`` at their 5 x 5 samples (no kept sampler: for rectangles met once)."""
    lo1, lo2, h1, h2 = np.broadcast_arrays(*(np.asarray(v, dtype=float) for v in (lo1, lo2, h1, h2)))
    P1 = lo1[..., None, None] + h1[..., None, None] * _OFFSETS[:, None]
    P2 = lo2[..., None, None] + h2[..., None, None] * _OFFSETS[None, :]
    P1, P2 = np.broadcast_arrays(P1, P2)
    delta = np.hypot(h1, h2) / (2 * (_K - 1))
    return _bounds_of(shell.derivatives(dofs, P1, P2, order=3), h1, h2, delta, lo1.shape)


#: the derivatives the bound uses: the tangents (the normal), the second and the third
_DERIVATIVES = ((1, 0), (0, 1), (2, 0), (1, 1), (0, 2), (3, 0), (2, 1), (1, 2), (0, 3))


def _loops(name="chordloops"):
    """The compiled module ``cosserat_fem.contact.<name>`` (chordloops, tridistloops) where the
    compiled kernels are in use (``COSSERAT_KERNEL``, :func:`cosserat_fem.fem.compiled.backend`),
    else None (numpy)."""
    import importlib

    from ..fem import compiled

    if compiled.backend() != "numba":
        return None
    try:
        return importlib.import_module(f"{__package__}.{name}")
    except Exception:  # numba missing or broken: the numpy path (the element kernels warn)
        return None


def _sampler(shell, proxy, P1, P2):
    """The proxy's :class:`~cosserat_fem.fem.sampler.DerivativeSampler` of the cells' samples,
    made at its first use and kept on the proxy (the samples are fixed); a shell without one
    (no ``derivative_sampler``) evaluates ``shell.derivatives`` every time."""
    kept = getattr(proxy, "_chord_sampler", None)
    if kept is not None and kept[0] is shell:
        return kept[1]
    if hasattr(shell, "derivative_sampler"):
        sampler = shell.derivative_sampler(P1, P2, _DERIVATIVES)
    else:

        def sampler(dofs):
            return shell.derivatives(dofs, P1, P2, order=3)

    proxy._chord_sampler = (shell, sampler)
    return sampler


def point_bounds(shell, dofs, proxy, cells=None):
    """Per proxy point (n,): the largest chord bound of the cells it is a corner of [length]
    (``cells``: the :func:`cell_bounds` of this state, if already made)."""
    c = cell_bounds(shell, dofs, proxy) if cells is None else cells
    m1, m2 = proxy.shape
    b = np.zeros((m1, m2))
    for di in (0, 1):
        for dj in (0, 1):
            sub = b[di : di + m1 - 1, dj : dj + m2 - 1]
            np.maximum(sub, c, out=sub)
    return b.ravel()


def chord_bound(shell, dofs, proxy):
    """The largest chord bound over the proxy [length] (compare
    :func:`~cosserat_fem.contact.intersections.chord_error`, which measures it)."""
    return float(cell_bounds(shell, dofs, proxy).max())


def obstacle_radius(obstacle):
    """The smallest radius of curvature [length] of an analytic obstacle's surface, the rho of
    the dip: a sphere's radius, a table's rim rounding; inf for a plane and a triangulated
    obstacle (no dip: its CCD keeps the proxy's triangles off its triangles); 0 for a table
    without rounding (a sharp edge: any triangle may reach into it)."""
    kind = getattr(obstacle, "kind", "")
    if kind in ("plane", "mesh"):
        return math.inf
    rho = getattr(obstacle, "rounding", None) if kind in ("cylinder", "box") else getattr(obstacle, "radius", None)
    return 0.0 if rho is None or rho <= 0 else float(rho)


def obstacle_dip(obstacle, spacing):
    """h_p^2 / (8 rho) [length]: how far a flat proxy triangle (longest edge ``spacing``) whose
    corners are clear can reach into ``obstacle`` (rho: a sphere's radius, a table's rim
    rounding). 0 for a plane and for a triangulated obstacle (its CCD keeps the proxy's triangles
    off the obstacle's triangles); inf for a table without rounding (a sharp edge)."""
    rho = obstacle_radius(obstacle)
    if math.isinf(rho):
        return 0.0
    return math.inf if rho <= 0 else spacing * spacing / (8.0 * rho)


def ratchet(previous, target, growth):
    """The margins of the next solve: towards ``target`` (safety x the chord bound (+ the dip)),
    growing by at most ``growth`` [length] and never shrinking. A margin is an offset of the
    obstacle: one that jumped to the bound, or followed its step-to-step variation, would be an
    obstacle kicking or vibrating against the cloth (measured: a sheet on an incline, 5 x 5
    elements, dhat 0.01, whose bound rose from 0 to 3e-3 in its first step and then varied by
    2 x from step to step, was thrown off the plane). ``previous`` None: ``target`` at once."""
    if previous is None:
        return target
    return np.maximum(previous, np.minimum(target, previous + growth))
