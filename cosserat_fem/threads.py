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

__all__ = ["configure_threads", "openblas_threads"]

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
