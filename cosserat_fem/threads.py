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

The element kernels use the cores themselves instead, one chunk of elements per thread
(:func:`ordered_map`): numpy releases the GIL inside its loops and products, and a chunk is a few
dozen calls of 0.3 ms and more, so two threads run it 1.4 to 1.9 times as fast as one (measured
on 2 cores, 2026-12-16, 31 x 31 tangent). ``COSSERAT_THREADS`` sets their number (default: the
CPUs this process may use, at most 8); :func:`kernel_threads` changes it at run time. The results do not
depend on it: the chunks' sums are combined by the calling thread in chunk order, so every
floating-point sum is taken in the same order as on one thread (bit-identical results).
"""

from __future__ import annotations

import os
import threading
from collections import deque
from concurrent.futures import Future, ThreadPoolExecutor
from contextlib import contextmanager

__all__ = ["configure_threads", "kernel_threads", "openblas_threads", "ordered_map", "thread_count"]

_state = {"openblas": None, "threads": None}
#: the default kernel thread count is the CPU count up to this: each thread keeps about 30 MB of
#: reused arrays per shell it assembled (60 MB where it also ran a shorter last chunk), and beyond
#: a few threads the Python parts of a chunk (which hold the GIL) decide
MAX_DEFAULT_THREADS = 8
_pool_lock = threading.Lock()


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


def _default_threads():
    value = os.environ.get("COSSERAT_THREADS", "").strip()
    if value:
        try:
            count = int(value)
        except ValueError:
            count = 0
        if count < 1:
            raise ValueError(
                f"COSSERAT_THREADS must be a positive integer (the element kernels' thread count), got {value!r}"
            )
        return count
    try:
        cpus = len(os.sched_getaffinity(0))
    except (AttributeError, OSError):
        cpus = os.cpu_count() or 1
    return max(1, min(cpus, MAX_DEFAULT_THREADS))


def thread_count():
    """The number of threads the element kernels use (see the module docstring)."""
    if _state["threads"] is None:
        _state["threads"] = _default_threads()
    return _state["threads"]


@contextmanager
def kernel_threads(count):
    """Run the element kernels on ``count`` threads (count >= 1) until the ``with`` block ends,
    when the previous setting is restored. The setting is process-wide: assemblies that other
    threads run meanwhile use it too (each keeps the count it started with)."""
    count = int(count)
    if count < 1:
        raise ValueError(f"the kernel thread count must be at least 1, got {count}")
    previous = thread_count()
    _state["threads"] = count
    try:
        yield count
    finally:
        _state["threads"] = previous


_pools = {}  # thread count -> ThreadPoolExecutor of this process; never shut down while alive
_in_pool = threading.local()


def _mark_pool_thread():
    _in_pool.flag = True


def _after_fork_in_child():
    # the child inherits the pool objects and the lock, but not the threads: start afresh
    global _pool_lock
    _pool_lock = threading.Lock()
    _pools.clear()


if hasattr(os, "register_at_fork"):
    os.register_at_fork(after_in_child=_after_fork_in_child)


def _pool(workers):
    """The pool of ``workers`` threads, made on first use. Pools are kept (one per thread count
    used), so that changing the count never stops a pool another thread is submitting to."""
    with _pool_lock:
        pool = _pools.get(workers)
        if pool is None:
            pool = _pools[workers] = ThreadPoolExecutor(
                max_workers=workers, thread_name_prefix="cosserat-kernel", initializer=_mark_pool_thread
            )
        return pool


def ordered_map(fn, items):
    """An iterator over fn(item) for every item, in the items' order, computed on
    :func:`thread_count` threads (read at this call), with at most 2 items per thread queued or
    running ahead of the one being read, so that the results waiting to be consumed stay few. On
    one thread, from inside a pool thread, or while the interpreter shuts its pools down, it is
    the plain map in the calling thread. An exception raised by fn is raised here, and the items
    not yet started are cancelled. numpy's floating-point error handling (np.errstate: the modes
    and the np.seterrcall callback) is the caller's in the pool threads too."""
    import numpy as np

    items = list(items)
    workers = thread_count()
    if workers <= 1 or len(items) <= 1 or getattr(_in_pool, "flag", False):
        return map(fn, items)
    return _threaded(fn, items, _pool(workers), workers, np.geterr(), np.geterrcall())


def _threaded(fn, items, pool, workers, errors, errcall):
    import numpy as np

    def guarded(item):
        with np.errstate(call=errcall, **errors):
            return fn(item)

    def submit(item):
        try:
            return pool.submit(guarded, item)
        except RuntimeError:  # the interpreter is shutting its pools down: compute it here
            done = Future()
            try:
                done.set_result(guarded(item))
            except BaseException as exc:
                done.set_exception(exc)
            return done

    pending = deque()
    queued = iter(items)
    try:
        for item in queued:
            pending.append(submit(item))
            if len(pending) >= 2 * workers:
                break
        while pending:
            result = pending.popleft().result()
            item = next(queued, _END)
            if item is not _END:
                pending.append(submit(item))
            yield result
    finally:
        for future in pending:
            future.cancel()


_END = object()
