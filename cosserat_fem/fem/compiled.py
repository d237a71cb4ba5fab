"""The energy's point terms compiled with numba: the strain kernel of every quadrature point.

At every quadrature point the energy depends on the five derivative vectors q = (r_1, r_2, r_11,
r_12, r_22) only (:mod:`cosserat_fem.strain`). :func:`point_terms` computes there, in one loop
over the points, what the element kernels need: the weighted energy, the weighted gradient
dW/dq dA0 and (for the tangent) the weighted Hessian d2W/dq2 dA0, the Gauss-Newton part
ds^T C ds plus, for the exact tangent, the second variation sum_m sigma_m d2s_m. The formulas
are those of :func:`~cosserat_fem.strain.strain_jacobian` and
:func:`~cosserat_fem.strain.second_variation_factors`, written out per point; the numpy versions
stay the reference (``COSSERAT_KERNEL=numpy``, and the test that both agree to round-off).

Why: the numpy point terms are dozens of calls on (N, 3) and (N, 15, 15) arrays per chunk; at
21 x 21 nodes (6,400 points) their set-up and memory traffic cost more than the arithmetic
(measured on 2026-12-17 on a loaded 2-core VM, one thread: 33 ms for the tangent's point terms,
7 ms for the residual's; see docs/performance.md for the compiled ones).

The element products (contraction with the basis tables, scatter into the CSR data) stay in
the kernels, so that the rectangles (:mod:`~cosserat_fem.fem.kernel`) and the triangles
(:mod:`~cosserat_fem.fem.tablekernel`) share this function. It releases the GIL (``nogil``), so
the kernels' chunk threads (:func:`cosserat_fem.threads.ordered_map`) run it in parallel; each
call is sequential, so its sums do not depend on the thread count.

If numba does not import (a platform without wheels), :data:`AVAILABLE` is False and the kernels
use the numpy point terms.
"""

from __future__ import annotations

import importlib.util
import os
import threading
import warnings

import numpy as np

__all__ = ["AVAILABLE", "backend", "point_terms"]

#: whether numba is installed; it is imported on the first compiled call (0.3 s), so that a
#: process that never assembles (the CLI's help, a file conversion) does not pay for it
AVAILABLE = importlib.util.find_spec("numba") is not None

#: Hessian layouts that :func:`point_terms` writes: none (residual only), Gauss-Newton, exact
RESIDUAL, GAUSS_NEWTON, EXACT = 0, 1, 2


def backend():
    """ "numba" when the compiled point terms are used, else "numpy": the environment variable
    ``COSSERAT_KERNEL`` chooses ("numba", the default where numba imports, or "numpy")."""
    value = os.environ.get("COSSERAT_KERNEL", "").strip().lower()
    if value not in ("", "numba", "numpy"):
        from ..errors import MeshError

        raise MeshError(f"COSSERAT_KERNEL must be 'numba' or 'numpy', got {value!r}")
    if value == "numpy" or not AVAILABLE:
        return "numpy"
    return "numba"


def _point_terms(q, G0, B0, Q, dA0, mode, gq, H):
    """The compiled loop (see :func:`point_terms`); returns the weighted energy."""
    N = q.shape[0]
    energy = 0.0
    ds = np.zeros((6, 15))
    Cds = np.zeros((6, 15))
    Hv = np.zeros((15, 15))
    s = np.zeros(6)
    sig = np.zeros(6)
    dg = np.zeros(6)
    m = np.zeros(3)
    a = np.zeros(3)
    for n in range(N):
        r10, r11, r12 = q[n, 0, 0], q[n, 0, 1], q[n, 0, 2]
        r20, r21, r22 = q[n, 1, 0], q[n, 1, 1], q[n, 1, 2]
        G_0 = r10 * r10 + r11 * r11 + r12 * r12
        G_1 = r10 * r20 + r11 * r21 + r12 * r22
        G_2 = r20 * r20 + r21 * r21 + r22 * r22
        a[0] = r11 * r22 - r12 * r21
        a[1] = r12 * r20 - r10 * r22
        a[2] = r10 * r21 - r11 * r20
        iJ = 1.0 / np.sqrt(G_0 * G_2 - G_1 * G_1)
        iJ3 = iJ * iJ * iJ
        for p in range(3):
            m[p] = a[0] * q[n, 2 + p, 0] + a[1] * q[n, 2 + p, 1] + a[2] * q[n, 2 + p, 2]
        dg[0] = 2.0 * (G_2 * r10 - G_1 * r20)
        dg[1] = 2.0 * (G_2 * r11 - G_1 * r21)
        dg[2] = 2.0 * (G_2 * r12 - G_1 * r22)
        dg[3] = 2.0 * (G_0 * r20 - G_1 * r10)
        dg[4] = 2.0 * (G_0 * r21 - G_1 * r11)
        dg[5] = 2.0 * (G_0 * r22 - G_1 * r12)
        s[0] = 0.5 * (G_0 - G0[n, 0])
        s[1] = 0.5 * (G_1 - G0[n, 1])
        s[2] = 0.5 * (G_2 - G0[n, 2])
        for p in range(3):
            s[3 + p] = -(m[p] * iJ - B0[n, p])
        # ds/dq (6, 15), variables (x, a) as 3 x + a
        ds[:, :] = 0.0
        ds[0, 0], ds[0, 1], ds[0, 2] = r10, r11, r12
        ds[1, 0], ds[1, 1], ds[1, 2] = 0.5 * r20, 0.5 * r21, 0.5 * r22
        ds[1, 3], ds[1, 4], ds[1, 5] = 0.5 * r10, 0.5 * r11, 0.5 * r12
        ds[2, 3], ds[2, 4], ds[2, 5] = r20, r21, r22
        for p in range(3):
            c0, c1, c2 = q[n, 2 + p, 0], q[n, 2 + p, 1], q[n, 2 + p, 2]
            half = 0.5 * iJ3 * m[p]
            # -(r_2 x c) / J and -(c x r_1) / J
            ds[3 + p, 0] = half * dg[0] - (r21 * c2 - r22 * c1) * iJ
            ds[3 + p, 1] = half * dg[1] - (r22 * c0 - r20 * c2) * iJ
            ds[3 + p, 2] = half * dg[2] - (r20 * c1 - r21 * c0) * iJ
            ds[3 + p, 3] = half * dg[3] - (c1 * r12 - c2 * r11) * iJ
            ds[3 + p, 4] = half * dg[4] - (c2 * r10 - c0 * r12) * iJ
            ds[3 + p, 5] = half * dg[5] - (c0 * r11 - c1 * r10) * iJ
            for j in range(3):
                ds[3 + p, 6 + 3 * p + j] = -a[j] * iJ
        w0 = dA0[n]
        e = 0.0
        for i in range(6):
            acc = 0.0
            for j in range(6):
                acc += Q[n, i, j] * s[j]
            e += s[i] * acc
            sig[i] = 2.0 * acc * w0  # dW/ds dA0
        energy += e * w0
        for v in range(15):
            acc = 0.0
            for i in range(6):
                acc += sig[i] * ds[i, v]
            gq[n, v // 3, v % 3] = acc
        if mode == RESIDUAL:
            continue
        # Gauss-Newton part ds^T (2 Q dA0) ds
        for i in range(6):
            for v in range(15):
                acc = 0.0
                for j in range(6):
                    acc += Q[n, i, j] * ds[j, v]
                Cds[i, v] = 2.0 * w0 * acc
        for u in range(15):
            for v in range(u, 15):
                acc = 0.0
                for i in range(6):
                    acc += ds[i, u] * Cds[i, v]
                Hv[u, v] = acc
        if mode == EXACT:  # the second variation sum_m sigma_m d2 s_m, sigma weighted
            wp0, wp1, wp2 = -sig[3], -sig[4], -sig[5]
            wm = wp0 * m[0] + wp1 * m[1] + wp2 * m[2]
            cw0 = wp0 * q[n, 2, 0] + wp1 * q[n, 3, 0] + wp2 * q[n, 4, 0]
            cw1 = wp0 * q[n, 2, 1] + wp1 * q[n, 3, 1] + wp2 * q[n, 4, 1]
            cw2 = wp0 * q[n, 2, 2] + wp1 * q[n, 3, 2] + wp2 * q[n, 4, 2]
            t = wm * iJ3
            # V = (r_2 x cw, cw x r_1); u = V / (2 J^3) - 3 wm dg / (8 J^5)
            V0 = r21 * cw2 - r22 * cw1
            V1 = r22 * cw0 - r20 * cw2
            V2 = r20 * cw1 - r21 * cw0
            V3 = cw1 * r12 - cw2 * r11
            V4 = cw2 * r10 - cw0 * r12
            V5 = cw0 * r11 - cw1 * r10
            c5 = 0.375 * wm * iJ3 * iJ * iJ
            uu = (
                0.5 * iJ3 * V0 - c5 * dg[0],
                0.5 * iJ3 * V1 - c5 * dg[1],
                0.5 * iJ3 * V2 - c5 * dg[2],
                0.5 * iJ3 * V3 - c5 * dg[3],
                0.5 * iJ3 * V4 - c5 * dg[4],
                0.5 * iJ3 * V5 - c5 * dg[5],
            )
            P2 = (r20, r21, r22, r10, r11, r12)  # (r_2, r_1)
            R1 = (r10, r11, r12, 0.0, 0.0, 0.0)  # (r_1, 0)
            R2 = (0.0, 0.0, 0.0, r20, r21, r22)  # (0, r_2)
            for i in range(6):
                for j in range(i, 6):
                    Hv[i, j] += (
                        -uu[i] * dg[j] - dg[i] * uu[j] + t * P2[i] * P2[j] - 2.0 * t * (R1[i] * R2[j] + R2[i] * R1[j])
                    )
            d11 = sig[0] - t * G_2
            d12 = 0.5 * sig[1] + t * G_1
            d22 = sig[2] - t * G_0
            for i in range(3):
                Hv[i, i] += d11
                Hv[3 + i, 3 + i] += d22
                Hv[i, 3 + i] += d12
            # -[v]_x in the (r_1, r_2) block (upper triangle), v = cw / J
            v0, v1, v2 = cw0 * iJ, cw1 * iJ, cw2 * iJ
            Hv[0, 4] += v2
            Hv[0, 5] -= v1
            Hv[1, 3] -= v2
            Hv[1, 5] += v0
            Hv[2, 3] += v1
            Hv[2, 4] -= v0
            # (r_1, r_2) x r_ij blocks: w_ij M, M = dg (x) (-a / (2 J^3)) + ([r_2 / J]_x; -[r_1 / J]_x)
            for i in range(6):
                for b in range(3):
                    Mib = dg[i] * (-0.5 * iJ3 * a[b])
                    Hv[i, 6 + b] += wp0 * Mib
                    Hv[i, 9 + b] += wp1 * Mib
                    Hv[i, 12 + b] += wp2 * Mib
            # skew parts of M: [x]_x w = x times w, rows (r_1, r_2), columns b
            for blk in range(2):
                if blk == 0:
                    x0, x1, x2, sgn = r20 * iJ, r21 * iJ, r22 * iJ, 1.0
                else:
                    x0, x1, x2, sgn = r10 * iJ, r11 * iJ, r12 * iJ, -1.0
                o = 3 * blk
                wps = (wp0, wp1, wp2)
                for p in range(3):
                    col = 6 + 3 * p
                    f = sgn * wps[p]
                    Hv[o + 0, col + 1] -= f * x2
                    Hv[o + 0, col + 2] += f * x1
                    Hv[o + 1, col + 0] += f * x2
                    Hv[o + 1, col + 2] -= f * x0
                    Hv[o + 2, col + 0] -= f * x1
                    Hv[o + 2, col + 1] += f * x0
        # H[n, x, a, b, y] = d2W / dq_xa dq_yb (symmetric: the lower triangle from the upper)
        for u in range(15):
            for v in range(15):
                h = Hv[u, v] if u <= v else Hv[v, u]
                H[n, u // 3, u % 3, v % 3, v // 3] = h
    return energy


_compiled = None
_lock = threading.Lock()


def _kernel():
    """The compiled :func:`_point_terms` (loaded from numba's cache, or compiled once: about 5
    s), or None when numba fails to import; then :data:`AVAILABLE` becomes False."""
    global _compiled, AVAILABLE
    if _compiled is None and AVAILABLE:
        with _lock:  # the kernel threads' first chunks arrive together
            if _compiled is None and AVAILABLE:
                try:
                    from numba import njit
                except Exception as exc:  # a numba that does not match this numpy, a broken install
                    AVAILABLE = False
                    warnings.warn(
                        f"numba does not import ({exc}); the element kernels use numpy (slower)", stacklevel=4
                    )
                    return None
                _compiled = njit(cache=True, nogil=True, fastmath=False, error_model="numpy")(_point_terms)
    return _compiled


def point_terms(q, G0, B0, Q, dA0, kind):
    """Weighted energy, gradient and Hessian of W dA0 at N quadrature points.

    q: (N, 5, 3) derivative vectors; G0, B0: (N, 3) rest metric and curvature; Q: (N, 6, 6)
    the material's quadratic form (W = s^T Q s); dA0: (N,) rest area weights; kind: None (no
    Hessian), "gauss-newton" or "exact". Returns (energy: float, gq: (N, 5, 3) with
    gq[n, x, a] = dW/dq_xa dA0, H: (N, 5, 3, 3, 5) with H[n, x, a, b, y] = d2W/dq_xa dq_yb dA0,
    or None), the layout the element products of both kernels contract. Returns None instead
    when numba does not import: the caller takes its numpy path.
    """
    kernel = _kernel()
    if kernel is None:
        return None
    mode = {None: RESIDUAL, "gauss-newton": GAUSS_NEWTON, "exact": EXACT}[kind]
    N = q.shape[0]
    gq = np.empty((N, 5, 3))
    H = np.empty((N if mode else 0, 5, 3, 3, 5))
    energy = kernel(
        np.ascontiguousarray(q, dtype=float),
        np.ascontiguousarray(G0, dtype=float),
        np.ascontiguousarray(B0, dtype=float),
        np.ascontiguousarray(Q, dtype=float),
        np.ascontiguousarray(dA0, dtype=float),
        mode,
        gq,
        H,
    )
    return float(energy), gq, (H if mode else None)
