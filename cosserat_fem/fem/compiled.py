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

__all__ = ["AVAILABLE", "backend", "element_terms", "point_terms"]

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


_compiled = None
_lock = threading.Lock()


def _kernel():
    """The compiled functions (:mod:`cosserat_fem.fem.numbakernels`, loaded from numba's cache
    or compiled once: about 5 s), or None when numba fails to import; then :data:`AVAILABLE`
    becomes False."""
    global _compiled, AVAILABLE
    if _compiled is None and AVAILABLE:
        with _lock:  # the kernel threads' first chunks arrive together
            if _compiled is None and AVAILABLE:
                try:
                    from . import numbakernels
                except Exception as exc:  # a numba that does not match this numpy, a broken install
                    AVAILABLE = False
                    warnings.warn(
                        f"numba does not import ({exc}); the element kernels use numpy (slower)", stacklevel=4
                    )
                    return None
                _compiled = numbakernels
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
    H = np.empty((N if mode else 1, 5, 3, 3, 5))
    energy = kernel.point_terms(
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


def element_terms(dofs, element_dofs, T, inv_h, scale, G0, B0, Q, dA0, kind):
    """:func:`point_terms` on a chunk of n rectangles, with the gather of their coefficients
    and the map of the gradient back to the element dofs in the same compiled loop.

    dofs: (dof_count,); element_dofs: (n, 48); T: (5, 16, nq) reference tables of the five
    derivatives; inv_h: (n, 5) their physical scaling 1 / (hx^p hy^q); scale: (n, 16) the local
    functions' kind scaling; G0, B0, Q, dA0: the rest data of the n nq points. Returns (energy,
    element vectors (n, 48), H (n nq, 5, 3, 3, 5) or None) as the numpy path of
    :class:`~cosserat_fem.fem.kernel.ElementKernel` does, or None when numba does not import.
    """
    kernel = _kernel()
    if kernel is None:
        return None
    mode = {None: RESIDUAL, "gauss-newton": GAUSS_NEWTON, "exact": EXACT}[kind]
    n = element_dofs.shape[0]
    ge = np.empty((n, 48))
    H = np.empty((n * T.shape[2] if mode else 1, 5, 3, 3, 5))
    energy = kernel.element_terms(dofs, element_dofs, T, inv_h, scale, G0, B0, Q, dA0, mode, ge, H)
    return float(energy), ge, (H if mode else None)
