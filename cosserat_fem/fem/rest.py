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


# 4th-order central differences: f'(0) ~ sum c_i f(i h) / h over i = -2..2
_D1 = np.array([1.0, -8.0, 0.0, 8.0, -1.0]) / 12.0


def hermite_data(rest, a1, a2, step):
    """(r, r_1, r_2, r_12) of the rest shape at points a1, a2, each shape (..., 3).

    Uses ``rest.derivatives`` when the callable has it (exact), else 4th-order central
    differences with the given parametric step (the callable is then evaluated up to 2 steps
    outside Omega).
    """
    if hasattr(rest, "derivatives"):
        parts = rest.derivatives(a1, a2)
        return tuple(np.asarray(p, dtype=float) for p in parts)
    h1, h2 = step
    r = _call(rest, a1, a2)
    offs = np.arange(-2, 3)
    r1 = sum(c * _call(rest, a1 + o * h1, a2) for o, c in zip(offs, _D1) if c) / h1
    r2 = sum(c * _call(rest, a1, a2 + o * h2) for o, c in zip(offs, _D1) if c) / h2
    r12 = 0.0
    for o1, c1 in zip(offs, _D1):
        if not c1:
            continue
        for o2, c2 in zip(offs, _D1):
            if c2:
                r12 = r12 + c1 * c2 * _call(rest, a1 + o1 * h1, a2 + o2 * h2)
    r12 = r12 / (h1 * h2)
    return r, r1, r2, r12
