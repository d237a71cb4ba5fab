"""Quadrature rules and boundary quadrature records shared by every discretisation."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

__all__ = ["gauss_legendre", "EdgeQuadrature"]


def gauss_legendre(n):
    """Gauss-Legendre points and weights on [0, 1], each shape (n,)."""
    x, w = np.polynomial.legendre.leggauss(int(n))
    return 0.5 * (x + 1.0), 0.5 * w


@dataclass(frozen=True)
class EdgeQuadrature:
    """Gauss points on the boundary segments whose two end nodes are selected.

    a1, a2: parametric coordinates, (npts,). weight: rest length element times Gauss weight
    [length], (npts,). along: parametric direction of the edge (0: a1, 1: a2), (npts,).
    outward: +1 or -1, the sign of the parametric direction that crosses the edge outwards
    (the crossing direction is 1 - along), (npts,).
    """

    a1: np.ndarray
    a2: np.ndarray
    weight: np.ndarray
    along: np.ndarray
    outward: np.ndarray

    @property
    def size(self):
        return self.a1.size
