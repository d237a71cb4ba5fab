"""The chord bound's loop over the samples of every cell, compiled with numba (imported on first
use by :mod:`cosserat_fem.contact.chordbound`; cached beside this file). The same arithmetic as
the numpy path there, per sample and without temporaries."""

from __future__ import annotations

import math

import numpy as np
from numba import njit

#: the derivatives in ``values`` (chordbound._DERIVATIVES): (1, 0), (0, 1), second, third
_P = (1, 0, 2, 1, 0, 3, 2, 1, 0)
_Q = (0, 1, 0, 1, 2, 0, 1, 2, 3)


@njit(cache=True, nogil=True, fastmath=False, error_model="numpy")
def cell_bounds(values, rows, inv_hx, inv_hy, samples, H1, H2, delta, out):
    """values (9, R, 3) and rows (cells * samples,): derivative k at sample i is
    values[k, rows[i]] * inv_hx[i]**p_k * inv_hy[i]**q_k; H1, H2 (cells,) the cells' parametric
    sizes, delta (cells,) the farthest a point of a cell is from a sample; writes out (cells,)."""
    d = np.empty((9, 3))
    n = np.empty(9)
    px = np.empty(4)
    py = np.empty(4)
    for c in range(out.shape[0]):
        m20 = m11 = m02 = s20 = s11 = s02 = 0.0
        for k in range(samples):
            i = c * samples + k
            r = rows[i]
            px[0] = py[0] = 1.0
            for e in range(1, 4):
                px[e] = px[e - 1] * inv_hx[i]
                py[e] = py[e - 1] * inv_hy[i]
            for j in range(9):
                f = px[_P[j]] * py[_Q[j]]
                for a in range(3):
                    d[j, a] = values[j, r, a] * f
            nu0 = d[0, 1] * d[1, 2] - d[0, 2] * d[1, 1]
            nu1 = d[0, 2] * d[1, 0] - d[0, 0] * d[1, 2]
            nu2 = d[0, 0] * d[1, 1] - d[0, 1] * d[1, 0]
            length = max(math.sqrt(nu0 * nu0 + nu1 * nu1 + nu2 * nu2), 1e-300)
            nu0, nu1, nu2 = nu0 / length, nu1 / length, nu2 / length
            for j in range(2, 9):
                n[j] = abs(nu0 * d[j, 0] + nu1 * d[j, 1] + nu2 * d[j, 2])
            m20 = max(m20, n[2])
            m11 = max(m11, n[3])
            m02 = max(m02, n[4])
            s20 = max(s20, math.hypot(n[5], n[6]))
            s11 = max(s11, math.hypot(n[6], n[7]))
            s02 = max(s02, math.hypot(n[7], n[8]))
        h1, h2, dl = H1[c], H2[c], delta[c]
        out[c] = ((m20 + dl * s20) * h1 * h1 + 2.0 * (m11 + dl * s11) * h1 * h2 + (m02 + dl * s02) * h2 * h2) / 8.0
