"""Cubic Hermite polynomials on [0, 1] and the bicubic (Bogner-Fox-Schmit) reference tables.

Everything is written in element-local coordinates s, t in [0, 1]: a rectangle of size
hx x hy carries the coefficients (u, hx u_x, hy u_y, hx hy u_xy) at each corner, which keeps the
basis exactly as well conditioned on a 201 x 201 grid or a domain offset by +10 as on the unit
square (the stock global-monomial BFS element of scikit-fem is not, see TOOLCHAIN.md).

Local node order is the reference square's: (0, 0), (1, 0), (1, 1), (0, 1). Local scalar basis
function k = 4 * node + kind, kind 0: u, 1: u_1, 2: u_2, 3: u_12 (as ``ElementQuadBFS``).
"""

from __future__ import annotations

import numpy as np

__all__ = [
    "CORNERS",
    "KINDS",
    "hermite_1d",
    "basis_2d",
    "DERIVATIVES",
]

#: corners of the reference square, in local node order, shape (4, 2)
CORNERS = np.array([[0, 0], [1, 0], [1, 1], [0, 1]])
#: derivative orders (along a1, along a2) carried by each nodal dof kind, shape (4, 2)
KINDS = np.array([[0, 0], [1, 0], [0, 1], [1, 1]])
#: partial derivatives (p along a1, q along a2) used by the energy, in the order of the strain
#: kernel's variables: r_1, r_2, r_11, r_12, r_22
DERIVATIVES = ((1, 0), (0, 1), (2, 0), (1, 1), (0, 2))

# coefficients of the four cubic Hermite functions in the monomials 1, s, s^2, s^3; row order
# (value at 0, slope at 0, value at 1, slope at 1)
_H = np.array(
    [
        [1.0, 0.0, -3.0, 2.0],
        [0.0, 1.0, -2.0, 1.0],
        [0.0, 0.0, 3.0, -2.0],
        [0.0, 0.0, -1.0, 1.0],
    ]
)


def hermite_1d(s, order=0):
    """The four cubic Hermite functions (or their ``order``-th derivative) at points ``s``.

    s: array of local coordinates in [0, 1], any shape. Returns shape (4,) + s.shape, rows in the
    order (value at 0, slope at 0, value at 1, slope at 1).
    """
    s = np.asarray(s, dtype=float)
    coef = _H
    for _ in range(order):
        coef = coef[:, 1:] * np.arange(1, coef.shape[1])
    out = np.zeros((4,) + s.shape)
    for power in range(coef.shape[1]):
        out += coef[:, power].reshape((4,) + (1,) * s.ndim) * s**power
    return out


def _index_1d(corner, kind):
    """Row of :func:`hermite_1d` for a corner (0 or 1) and a derivative kind (0 or 1)."""
    return 2 * corner + kind


def basis_2d(s, t, p=0, q=0):
    """Partial derivative d^(p+q)/ds^p dt^q of the 16 bicubic reference functions.

    s, t: local coordinates, same shape. Returns shape (16,) + s.shape, in local scalar dof order
    k = 4 * node + kind. Physical derivatives follow by dividing by hx^p hy^q, and physical dof
    values are multiplied by hx^(kind_1) hy^(kind_2) before they multiply these functions.
    """
    hs = hermite_1d(s, p)
    ht = hermite_1d(t, q)
    out = np.empty((16,) + np.shape(s))
    for node, (cx, cy) in enumerate(CORNERS):
        for kind, (dx, dy) in enumerate(KINDS):
            out[4 * node + kind] = hs[_index_1d(cx, dx)] * ht[_index_1d(cy, dy)]
    return out
