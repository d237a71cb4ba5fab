"""Rest shapes: interpolation of a user callable (a1, a2) -> (x, y, z) into Hermite dofs."""

from __future__ import annotations

import numpy as np

from ..errors import MeshError

__all__ = ["plane", "hermite_data"]


def plane(a1, a2):
    """The flat rest state r0 = (a1, a2, 0)."""
    a1 = np.asarray(a1, dtype=float)
    return a1, np.asarray(a2, dtype=float) + 0 * a1, np.zeros_like(a1)


plane.derivatives = lambda a1, a2: (  # exact: r, r_1, r_2, r_12
    np.stack(plane(a1, a2), axis=-1),
    np.broadcast_to([1.0, 0.0, 0.0], np.shape(a1) + (3,)).copy(),
    np.broadcast_to([0.0, 1.0, 0.0], np.shape(a1) + (3,)).copy(),
    np.zeros(np.shape(a1) + (3,)),
)


def _call(rest, a1, a2):
    try:
        out = rest(a1, a2)
    except Exception as exc:  # the user's function: report what it raised, with context
        raise MeshError(f"the rest shape callable failed at the grid nodes: {exc!r}") from exc
    try:
        out = np.stack([np.broadcast_to(np.asarray(c, dtype=float), np.shape(a1)) for c in out], axis=-1)
    except (TypeError, ValueError):
        raise MeshError("the rest shape callable must return (x, y, z), three arrays shaped like a1 and a2") from None
    if out.shape[-1] != 3:
        raise MeshError(f"the rest shape callable must return 3 coordinates, got {out.shape[-1]}")
    return out


def _weights(shift):
    """4th-order weights of f'(0) ~ sum_i c_i f((shift + i) h) / h, i = -2..2: central for shift 0,
    one-sided (all points on one side of 0) for shift +-2."""
    k = shift + np.arange(-2, 3, dtype=float)
    V = np.vander(k, 5, increasing=True).T  # V[p, i] = k_i^p
    rhs = np.zeros(5)
    rhs[1] = 1.0
    return k, np.linalg.solve(V, rhs)


# rows: shift -2 (backward), 0 (central), +2 (forward)
_OFFSETS, _WEIGHTS = (np.array(t) for t in zip(*(_weights(shift) for shift in (-2, 0, 2))))


def _stencil(a, lo, hi, h):
    """Per point offsets and weights (npts, 5): central inside, one-sided within 2 h of a border,
    so that the callable is never evaluated outside [lo, hi]."""
    row = np.ones(np.shape(a), dtype=int)  # central
    if lo is not None:
        near_lo = a - 2 * h < lo - 1e-12 * h
        near_hi = a + 2 * h > hi + 1e-12 * h
        row = np.where(near_lo & ~near_hi, 2, np.where(near_hi & ~near_lo, 0, row))
    return _OFFSETS[row], _WEIGHTS[row]


def hermite_data(rest, a1, a2, step, bounds=None):
    """(r, r_1, r_2, r_12) of the rest shape at points a1, a2, each shape (..., 3).

    Uses ``rest.derivatives`` when the callable has it (exact), else 4th-order finite differences
    with the given parametric step: central, and one-sided near the borders of ``bounds``
    ((a1_lo, a1_hi), (a2_lo, a2_hi)), so that the callable is only evaluated inside Omega (a
    shape that is smooth on Omega only, like a1**1.5 at a1 = 0, works). Without bounds: central
    everywhere (up to 2 steps outside the points).
    """
    if hasattr(rest, "derivatives"):
        parts = rest.derivatives(a1, a2)
        return tuple(np.asarray(p, dtype=float) for p in parts)
    h1, h2 = step
    (lo1, hi1), (lo2, hi2) = bounds if bounds is not None else ((None, None), (None, None))
    o1, w1 = _stencil(a1, lo1, hi1, h1)
    o2, w2 = _stencil(a2, lo2, hi2, h2)
    r = _call(rest, a1, a2)
    r1 = sum(w1[..., i, None] * _call(rest, a1 + o1[..., i] * h1, a2) for i in range(5)) / h1
    r2 = sum(w2[..., j, None] * _call(rest, a1, a2 + o2[..., j] * h2) for j in range(5)) / h2
    r12 = 0.0
    for i in range(5):
        for j in range(5):
            w = (w1[..., i] * w2[..., j])[..., None]
            r12 = r12 + w * _call(rest, a1 + o1[..., i] * h1, a2 + o2[..., j] * h2)
    r12 = r12 / (h1 * h2)
    return r, r1, r2, r12
