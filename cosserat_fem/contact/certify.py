"""A sharper certificate of the true surface's clearance where the proxy's one is not enough.

The guarantee's clearance of a proxy cell (docs/contact.md) is min over its corners of the gap,
minus the cell's chord bound b and the dip of a flat triangle into the obstacle. Both lose
nothing on a fine proxy but can be far from sharp on a coarse one: b grows with the square of the
cell's size, and the dip uses the obstacle's smallest radius of curvature anywhere (a table's rim
rounding, also for a point that touches the table's side). Measured on tablecloth-si, 11 x 11
nodes, at t = 0.709: the cloth's free corner touched the table's side 2.66 mm from it, the
cell's chord bound had risen to 1.03 mm in one step (a twist |B_12| = 30 / m at the corner), the
dip is 2.18 mm, so the cell's certificate said -0.55 mm, while the surface sampled 41 x 41 over
the cell was nowhere closer than 2.66 mm (the proxy corner itself).

:func:`refined_clearance` applies the same certificate to the cell split into r x r sub-cells:
their corners lie on the true surface (their gaps are exact), their chord bounds
(:func:`~cosserat_fem.contact.chordbound.rectangle_bounds` of the sub-cells) fall as 1 / r^2,
and each sub-triangle's dip is taken from its own shape as it is (:func:`flat_dip`, the exact
cap height of its enclosing radius; the proxy's dip is the leading-order h_p^2 / (8 rho) of the
rest triangles). The result is a lower bound on the surface's gap over the cell by the same
argument as the proxy's (the chord bound's first-order estimate of the third derivatives
included), and within about (b + dip) / r^2 of the true gap. :func:`refined_self_clearance` does
the same for two layers: distance of the sub-triangles (:mod:`~cosserat_fem.contact.tridist`)
minus both sub-cells' bounds. Cells around a failing pair that touch on the parameter grid are
at distance 0 and stay failing (a false miss, never a false pass).
"""

from __future__ import annotations

import numpy as np

__all__ = [
    "at_anchor",
    "cell_triangles",
    "cells_around",
    "flat_dip",
    "refined_clearance",
    "refined_self_clearance",
    "SUBCELLS",
    "SUBCELLS_SELF",
]

#: sub-cells per proxy cell and direction against an obstacle: the chord and dip parts fall 64-fold
SUBCELLS = 8
#: the same for self-contact's pairs of cells (the cost goes as the fourth power: 4 x 4 sub-cells,
#: the chord bounds 16 x smaller)
SUBCELLS_SELF = 4
#: cells refined in one evaluation (bounds the memory of the derivative samples)
CHUNK = 64
#: pairs of cells whose sub-triangle pairs are estimated in one batch (256 x 32 x 32 per array)
PAIR_CHUNK = 256


def cells_around(points, shape):
    """(..., 4, 2) the proxy cells (i, j) that have each proxy point (index, any shape ...) as a
    corner, on a proxy of ``shape`` (m1, m2) points; (-1, -1) where a point on the proxy's border
    has fewer than 4."""
    m1, m2 = shape
    i, j = np.divmod(np.asarray(points), m2)
    ci = i[..., None] + np.array([-1, -1, 0, 0])
    cj = j[..., None] + np.array([-1, 0, -1, 0])
    inside = (ci >= 0) & (ci < m1 - 1) & (cj >= 0) & (cj < m2 - 1)
    return np.where(inside[..., None], np.stack([ci, cj], axis=-1), -1)


def at_anchor(contact, x):
    """True when the proxy points x are those of the contact's accepted state (its dofs, which
    the refined certificates sample) on a shell with exact derivatives."""
    c = contact
    return hasattr(c.shell, "derivatives") and c.anchor is not None and np.array_equal(c.proxy.points(c.anchor), x)


def refined_clearance(shell, dofs, proxy, cells, gap, rho, refine=SUBCELLS):
    """Lower bounds [length] on the true surface's gap to an obstacle over proxy cells.

    shell: the Hermite shell (``derivatives``); dofs: its state; proxy: the collision proxy
    (``A1``, ``A2`` of shape (m1, m2)); cells: (k, 2) integer cell indices (i, j), the cell between
    proxy points (i, j) and (i + 1, j + 1); gap: a callable points (p, 3) -> gaps (p,) [length]
    (phi - offset at the state's time); rho: the obstacle's smallest radius of curvature [length]
    (:func:`~cosserat_fem.contact.chordbound.obstacle_radius`; inf: a plane); refine: sub-cells
    per direction. Returns (k,): per cell, min over the sub-triangles of its sub-cells of (their
    least corner gap - their sub-cell's chord bound - their dip, :func:`flat_dip` of the
    triangle as it is) (module docstring)."""
    cells = np.asarray(cells, dtype=int).reshape(-1, 2)
    out = np.zeros(len(cells))
    for start in range(0, len(cells), CHUNK):  # CHUNK cells at a time: 64 x 1,600 derivative samples
        T, b = _patch(shell, dofs, proxy, cells[start : start + CHUNK], refine)  # (k, n, 3, 3), (k, n)
        k, n = b.shape
        g = gap(T.reshape(-1, 3)).reshape(k, n, 3).min(axis=2)
        dip = flat_dip(rho, T.reshape(-1, 3, 3)).reshape(k, n)
        out[start : start + k] = (g - b - dip).min(axis=1)
    return out


def _enclosing_radius(tris):
    """(k,) the radius of the smallest circle around each triangle (k, 3, 3): the circumradius of
    an acute triangle, half the longest edge otherwise; it is the farthest any point of the
    triangle is from its nearest corner."""
    a = np.linalg.norm(tris[:, 1] - tris[:, 2], axis=1)
    b = np.linalg.norm(tris[:, 2] - tris[:, 0], axis=1)
    c = np.linalg.norm(tris[:, 0] - tris[:, 1], axis=1)
    e = np.sort(np.stack([a, b, c], axis=1), axis=1)
    area = 0.5 * np.linalg.norm(np.cross(tris[:, 1] - tris[:, 0], tris[:, 2] - tris[:, 0]), axis=1)
    acute = e[:, 0] ** 2 + e[:, 1] ** 2 > e[:, 2] ** 2
    circum = a * b * c / np.maximum(4.0 * area, 1e-300)
    return np.where(acute, circum, 0.5 * e[:, 2])


def flat_dip(rho, tris):
    """(k,) how far the flat triangles (k, 3, 3), their corners outside a convex obstacle whose
    smallest radius of curvature is ``rho`` [length], can reach into it: the height of the cap
    that a disc of their enclosing radius R cuts off a ball of radius rho, rho - sqrt(rho^2 - R^2)
    (inf where R >= rho; 0 for rho = inf, a plane). A disc centred in the triangle wider than R
    holds a corner, so the obstacle's cut through the triangle's plane is at most R wide."""
    if np.isinf(rho):
        return np.zeros(len(tris))
    R = _enclosing_radius(tris)
    return np.where(R < rho, rho - np.sqrt(np.maximum(rho * rho - R * R, 0.0)), np.inf)


def _patch(shell, dofs, proxy, cells, refine):
    """The sub-triangles (k, 2 r^2, 3, 3) of proxy cells (k, 2) split r x r (two per sub-cell, as
    the proxy's) and each one's chord bound (k, 2 r^2) [length], all cells in one evaluation."""
    from .proxy import grid_triangles

    cells = np.asarray(cells, dtype=int).reshape(-1, 2)
    faces = grid_triangles(refine + 1, refine + 1)
    cell_of = np.arange(len(faces)) % (refine * refine)  # grid_triangles: lower, then upper halves
    T = np.empty((len(cells), len(faces), 3, 3))
    b = np.empty((len(cells), len(faces)))
    for start in range(0, len(cells), CHUNK):  # the derivative samples of CHUNK cells at a time (5 MB)
        part = cells[start : start + CHUNK]
        xb = _grouped_samples(shell, dofs, proxy, part, refine)
        x, bounds = _sampled(shell, dofs, proxy, part, refine) if xb is None else xb
        T[start : start + len(part)] = x[:, faces]
        b[start : start + len(part)] = bounds.reshape(len(part), -1)[:, cell_of]
    return T, b


def _sampled(shell, dofs, proxy, cells, refine):
    """The sub-cells' corners (k, (r + 1)^2, 3) and chord bounds (k, r, r) from
    ``shell.derivatives`` at every sample (any shell with exact derivatives)."""
    from .chordbound import rectangle_bounds

    a1, a2 = proxy.A1[:, 0], proxy.A2[0, :]
    i, j = cells[:, 0], cells[:, 1]
    h1, h2 = (a1[i + 1] - a1[i]) / refine, (a2[j + 1] - a2[j]) / refine  # (k,)
    s = np.arange(refine + 1)
    G1 = a1[i, None, None] + h1[:, None, None] * s[None, :, None] + 0 * s[None, None, :]
    G2 = a2[j, None, None] + h2[:, None, None] * s[None, None, :] + 0 * s[None, :, None]
    x = shell.evaluate(dofs, G1, G2).reshape(len(cells), -1, 3)
    b = rectangle_bounds(shell, dofs, G1[:, :-1, :-1], G2[:, :-1, :-1], h1[:, None, None], h2[:, None, None])
    return x, b


def _grouped_samples(shell, dofs, proxy, cells, refine):
    """What :func:`_sampled` gives, for a rectangle-grid Hermite shell, from the cells' element
    polynomials: cells at the same place in their elements (the proxy's per_element^2 kinds on
    any grid, graded or not) share their samples' local coordinates, so the basis values are
    made once per kind (kept on the proxy) and each cell's samples are one product with its
    element's 16 coefficients (16 x 3). None for other shells. The chord bound's samples are
    each cell's own element's polynomial (as the nudged samples of
    :func:`~cosserat_fem.contact.chordbound.rectangle_bounds` see it); the corners are the
    surface's to round-off (it is C1 across elements)."""
    from ..fem.hermite import basis_2d
    from ..fem.shell import Shell
    from .chordbound import _DERIVATIVES, _K, _OFFSETS, _bounds_of

    if not isinstance(shell, Shell) or not hasattr(shell.grid, "element_origins"):
        return None
    a1, a2 = proxy.A1[:, 0], proxy.A2[0, :]
    i, j = cells[:, 0], cells[:, 1]
    H1, H2 = a1[i + 1] - a1[i], a2[j + 1] - a2[j]  # (k,) the cells' parametric sizes
    e, _, _ = shell.grid.locate(a1[i] + 0.5 * H1, a2[j] + 0.5 * H2)  # each cell's element (its centre's)
    origin = shell.grid.element_origins()[e]
    hx, hy = shell.element_sizes[e, 0], shell.element_sizes[e, 1]
    local = np.column_stack([(a1[i] - origin[:, 0]) / hx, (a2[j] - origin[:, 1]) / hy, H1 / hx, H2 / hy])
    keys, first, kind = np.unique(np.round(local, 9), axis=0, return_index=True, return_inverse=True)
    kind = kind.ravel()  # the cells' kinds: equal to 9 decimals; each kind's table from its first cell's values
    c = shell.kernel.local_coefficients(shell._vector(dofs), e)  # (k, 16, 3)
    r = refine
    x = np.empty((len(cells), (r + 1) ** 2, 3))
    D = {d: np.empty((len(cells), r, r, _K, _K, 3)) for d in _DERIVATIVES}
    tables = proxy.__dict__.setdefault("_certify_tables", {})
    u = np.arange(r + 1) / r
    v = (np.arange(r)[:, None] + _OFFSETS[None, :]) / r  # (r, _K): sub-cell a's samples in cell units
    for n, (s0, t0, hs, ht) in enumerate(local[first]):
        table = tables.get((r,) + tuple(keys[n]))
        if table is None:
            S, T = np.meshgrid(s0 + hs * u, t0 + ht * u, indexing="ij")
            S2 = np.broadcast_to((s0 + hs * v)[:, None, :, None], (r, r, _K, _K))
            T2 = np.broadcast_to((t0 + ht * v)[None, :, None, :], (r, r, _K, _K))
            table = (basis_2d(S.ravel(), T.ravel()).T.copy(), {d: basis_2d(S2.ravel(), T2.ravel(), *d).T.copy() for d in _DERIVATIVES})
            tables[(r,) + tuple(keys[n])] = table
        rows = np.flatnonzero(kind == n)
        cg = np.ascontiguousarray(c[rows].transpose(1, 0, 2)).reshape(16, -1)  # (16, cells * 3): one product each

        x[rows] = _at(table[0], cg, len(rows))
        for (p, q), B in table[1].items():
            scale = (1.0 / (hx[rows] ** p * hy[rows] ** q))[:, None, None]
            D[(p, q)][rows] = (_at(B, cg, len(rows)) * scale).reshape(len(rows), r, r, _K, _K, 3)
    h1, h2 = (H1 / r)[:, None, None], (H2 / r)[:, None, None]
    delta = np.hypot(h1, h2) / (2 * (_K - 1))
    return x, _bounds_of(D, h1, h2, delta, (len(cells), r, r))


def _at(B, c, k):
    """(k, samples, 3): the basis table B (samples, 16) against k cells' coefficients c (16, k * 3)."""
    return (B @ c).reshape(len(B), k, 3).transpose(1, 0, 2)


def _loops():
    """:mod:`cosserat_fem.contact.tridistloops` where the compiled kernels are in use, else None."""
    from .chordbound import _loops as compiled_module

    return compiled_module("tridistloops")


def cell_triangles(points, cells):
    """The proxy's two triangles of each cell (k, 2, 3, 3), as
    :func:`~cosserat_fem.contact.proxy.grid_triangles` splits them; points (m1, m2, 3)."""
    i, j = np.asarray(cells, dtype=int).reshape(-1, 2).T
    a, b, c, d = points[i, j], points[i + 1, j], points[i + 1, j + 1], points[i, j + 1]
    return np.stack([np.stack([a, b, c], axis=1), np.stack([a, c, d], axis=1)], axis=1)


def refined_self_clearance(shell, dofs, proxy, cells_a, cells_b, refine=SUBCELLS_SELF):
    """Lower bounds [length] on the distance between the true surface over pairs of proxy cells
    (two layers: cells far apart on the parameter grid), the least of them exact: per pair
    (cells_a[k], cells_b[k]), a lower bound of min over their sub-triangles (each cell split
    r x r) of (distance - the two sub-cells' chord bounds). Each layer lies within its
    sub-cells' bounds of its sub-triangles, so this is the proxy's certificate (distance - b_A -
    b_B) on sub-cells whose bounds are r^2 x smaller.

    Per pair of cells, the sub-triangle pair of least centre distance - bounds is measured
    first; the least of those values, G, bounds the answer's least from above. Then only the
    sub-triangle pairs whose bounding spheres leave them below G (to round-off) are measured:
    every other one is above G by its spheres' lower estimate, which stands in for it. So each
    pair's value is a lower bound of its sub-cells' certificate (the certificate itself where a
    pair has the least one), and the least over the pairs is the exact least. cells_a, cells_b:
    (k, 2) cell indices. Returns (k,)."""
    from .tridist import triangle_distance_sq

    cells_a = np.asarray(cells_a, dtype=int).reshape(-1, 2)
    cells_b = np.asarray(cells_b, dtype=int).reshape(-1, 2)
    if len(cells_a) == 0:
        return np.zeros(0)
    both = np.concatenate([cells_a, cells_b])
    width = int(both[:, 1].max()) + 1  # a cell as one integer key (faster than unique rows)
    keys, index = np.unique(both[:, 0].astype(np.int64) * width + both[:, 1], return_inverse=True)
    unique = np.column_stack(np.divmod(keys, width))
    index = index.ravel()
    ia, ib = index[: len(cells_a)], index[len(cells_a) :]
    n = 2 * refine * refine  # sub-triangles per cell
    T, bt = _patch(shell, dofs, proxy, unique, refine)
    centre = T.mean(axis=2)
    radius = np.linalg.norm(T - centre[:, :, None], axis=3).max(axis=2)
    loops = _loops()
    if loops is not None:  # the same two passes, compiled (contact/tridistloops.py)
        out = np.empty(len(ia))
        loops.pair_clearances(np.ascontiguousarray(T), centre, radius, np.ascontiguousarray(bt), ia, ib, out)
        return out

    def estimates(rows):  # per sub-triangle pair of the pairs ``rows``: centre distance, spheres' sum, bounds' sum
        A, B = ia[rows], ib[rows]
        apart = np.linalg.norm(centre[A][:, :, None] - centre[B][:, None, :], axis=3)  # (k, n, n)
        return apart, radius[A][:, :, None] + radius[B][:, None, :], bt[A][:, :, None] + bt[B][:, None, :]

    chunks = [np.arange(k, min(k + PAIR_CHUNK, len(ia))) for k in range(0, len(ia), PAIR_CHUNK)]
    high, slack = np.empty(len(ia)), np.empty(len(ia))
    for rows in chunks:  # an upper estimate per pair: the sub-triangles of least centre distance - bounds
        apart, _, need = estimates(rows)
        s0, t0 = np.divmod((apart - need).reshape(len(rows), -1).argmin(axis=1), n)
        r = np.arange(len(rows))
        high[rows] = np.sqrt(triangle_distance_sq(T[ia[rows], s0], T[ib[rows], t0])) - need[r, s0, t0]
        slack[rows] = 1e-12 * (1.0 + np.abs(high[rows]) + apart.max(axis=(1, 2)))  # round-off of the estimates
    G = float(high.min())
    out = high.copy()
    for rows in chunks:
        apart, spread, need = estimates(rows)
        low = apart - spread - need  # a lower bound of each sub-triangle pair's certificate
        measure = low <= (G + slack[rows])[:, None, None]
        out[rows] = np.minimum(out[rows], np.where(measure, np.inf, low).reshape(len(rows), -1).min(axis=1))
        k, s, t = np.nonzero(measure)
        d = np.sqrt(triangle_distance_sq(T[ia[rows[k]], s], T[ib[rows[k]], t]))
        np.minimum.at(out, rows[k], d - need[k, s, t])
    return out
