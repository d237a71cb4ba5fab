"""Thread settings of the numerical libraries, applied once when cosserat_fem is imported.

The sparse solves run in MKL (PARDISO, its own OpenMP threads); the element kernels run in numpy,
whose OpenBLAS keeps a thread pool of its own. On a small machine the two pools take the cores
from each other: idle OpenBLAS threads and MKL's OpenMP threads keep spinning after their work
(MKL for KMP_BLOCKTIME = 200 ms by default). Measured on 2 cores (2026-12-15): a Newton
iteration on 31 x 31 nodes took 0.21 s with both pools at their defaults and 0.14 s with
OpenBLAS on one thread; a flag time unit 9.2 s against 6.4 s with KMP_BLOCKTIME = 0 as well.

So, unless the user says otherwise:
- ``KMP_BLOCKTIME=0`` is set before MKL loads (by :mod:`cosserat_fem.linalg`, which loads it; a
  value already in the environment is kept);
- OpenBLAS is limited to ``COSSERAT_OPENBLAS_THREADS`` threads (default 1) through
  threadpoolctl; ``COSSERAT_OPENBLAS_THREADS=keep`` leaves it alone. This is a process-wide
  setting: other numpy code in the same process then runs its BLAS on one thread too.
"""

from __future__ import annotations

import os

import numpy as np

__all__ = ["configure_threads", "matmul", "openblas_threads"]

_state = {"openblas": None}


def configure_threads():
    """Apply the OpenBLAS limit (see the module docstring); returns the thread count set, or
    None when left alone or when threadpoolctl is not installed."""
    value = os.environ.get("COSSERAT_OPENBLAS_THREADS", "1").strip()
    if value == "keep":
        return None
    try:
        threads = max(1, int(value))
    except ValueError:
        threads = 1
    try:
        import scipy.linalg  # noqa: F401  (loads SciPy's OpenBLAS, so that it is limited too)
        from threadpoolctl import ThreadpoolController
    except ImportError:
        return None
    try:
        ThreadpoolController().select(internal_api="openblas").limit(limits=threads)
    except Exception:  # an unusual BLAS build: leave the threads as they are
        return None
    _state["openblas"] = threads
    return threads


def openblas_threads():
    """The OpenBLAS thread count this module set, or None."""
    return _state["openblas"]


# ------------------------------------------------------------------------------------------
# Dense products on MKL's threads
#
# The element kernels' largest cost is one dense product per chunk of elements (the point
# Hessians against the fixed shape-function table). numpy's OpenBLAS runs it on one thread (see
# above); MKL, which PARDISO loads anyway, runs it on both cores and its threads sleep as soon as
# they are done (KMP_BLOCKTIME=0), so they do not slow the numpy work that follows. Measured on
# 2 cores (2026-12-15), the (1152 x 400) @ (400 x 160) product of a 31 x 31 chunk: 3.3 ms with
# OpenBLAS on one thread, 1.6 ms with MKL. COSSERAT_MKL_GEMM=0 turns it off. MKL runs with
# MKL_CBWR=AUTO (cosserat_fem.linalg), so its results are reproducible from run to run.

_gemm = {"fn": None, "tried": False}


def _mkl_dgemm():
    if _gemm["tried"]:
        return _gemm["fn"]
    _gemm["tried"] = True
    if os.environ.get("COSSERAT_MKL_GEMM", "1").strip() == "0":
        return None
    try:
        import ctypes

        from . import linalg  # noqa: F401  (sets MKL_CBWR and KMP_BLOCKTIME before MKL loads)

        cls = linalg._pardiso_library()
        if cls is None:
            return None
        lib = cls(mtype=2).libmkl
        fn = lib.cblas_dgemm
        c_int, c_double, ptr = ctypes.c_int, ctypes.c_double, ctypes.c_void_p
        fn.restype = None
        fn.argtypes = [c_int, c_int, c_int, c_int, c_int, c_int, c_double, ptr, c_int, ptr, c_int, c_double, ptr, c_int]
    except Exception:  # no MKL, or one without the CBLAS interface: numpy does it
        return None
    _gemm["fn"] = fn
    return fn


def matmul(A, B):
    """A @ B for 2-D float64 arrays, on MKL's threads when MKL is loaded (numpy otherwise)."""
    fn = _mkl_dgemm()
    if (
        fn is None
        or A.dtype != np.float64
        or B.dtype != np.float64
        or A.ndim != 2
        or B.ndim != 2
        or A.shape[1] != B.shape[0]
        or min(A.shape + B.shape) == 0
    ):
        return A @ B
    A = np.ascontiguousarray(A)
    B = np.ascontiguousarray(B)
    m, k = A.shape
    n = B.shape[1]
    out = np.empty((m, n))
    fn(101, 111, 111, m, n, k, 1.0, A.ctypes.data, k, B.ctypes.data, n, 0.0, out.ctypes.data, n)  # row-major
    return out
