"""The scalar functions of Incremental Potential Contact (Li et al. 2020, "Incremental Potential
Contact: Intersection- and Inversion-free, Large-Deformation Dynamics", ACM TOG 39(4)).

- the log barrier b(d) = -(d - dhat)^2 log(d / dhat) for 0 < d < dhat, 0 for d >= dhat (C2 at
  dhat, +inf as d -> 0);
- the friction mollifier f0 of the smoothed Coulomb law: f0(y) = -y^3 / (3 eps^2) + y^2 / eps + eps / 3
  for 0 <= y < eps and y for y >= eps (C1 at eps), with f1 = f0' and f1(y) / y, which stays
  finite (2 / eps) at y = 0.

All functions are vectorised over numpy arrays and return arrays of the input's shape.
"""

from __future__ import annotations

import numpy as np

__all__ = ["barrier", "friction_mollifier"]


def barrier(d, dhat):
    """(b, b', b'') at distances d (any shape) for activation distance dhat [length]. b is in
    length^2, b' in length, b'' dimensionless; d <= 0 gives b = +inf (and b' = -inf, b'' = +inf)."""
    d = np.asarray(d, dtype=float)
    b = np.zeros_like(d)
    b1 = np.zeros_like(d)
    b2 = np.zeros_like(d)
    on = (d > 0) & (d < dhat)
    x = d[on]
    e = x - dhat
    log = np.log(x / dhat)
    b[on] = -(e**2) * log
    b1[on] = -2.0 * e * log - e**2 / x
    b2[on] = -2.0 * log - 4.0 * e / x + e**2 / x**2
    bad = d <= 0
    b[bad], b1[bad], b2[bad] = np.inf, -np.inf, np.inf
    return b, b1, b2


def friction_mollifier(y, eps):
    """(f0, f1 / y, f1') at tangential slips y >= 0 (any shape), smoothing length eps > 0:
    f0 is in length, f1 / y in 1/length, f1' in 1/length (module docstring)."""
    y = np.asarray(y, dtype=float)
    small = y < eps
    ys = np.where(small, y, 0.0)
    f0 = np.where(small, -(ys**3) / (3 * eps**2) + ys**2 / eps + eps / 3, y)
    f1_over_y = np.where(small, -ys / eps**2 + 2.0 / eps, 1.0 / np.maximum(y, 1e-300))
    f1_prime = np.where(small, -2.0 * ys / eps**2 + 2.0 / eps, 0.0)
    return f0, f1_over_y, f1_prime
