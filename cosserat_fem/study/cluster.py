"""Where the points run: a Dask client for a LocalCluster on this machine (bound to 127.0.0.1,
one run per worker process, threads shared out so that the workers do not oversubscribe the
cores), or for an existing scheduler (``tcp://`` or ``tls://`` with distributed's Security).
"""

from __future__ import annotations

import logging
import os
from contextlib import contextmanager

from ..errors import StudyError
from .worker import worker_environment

__all__ = ["client_for", "local_cluster", "machine_cpus", "scheduler_address", "worker_start"]

_SCHEMES = ("tcp://", "tls://", "ucx://", "ws://", "wss://", "inproc://")


def machine_cpus():
    """The CPUs this process may use."""
    try:
        return len(os.sched_getaffinity(0))
    except (AttributeError, OSError):
        return os.cpu_count() or 1


def _import_distributed():
    require_study()
    import distributed

    return distributed


def require_study():
    """Raise StudyError (naming the extra to install) unless the study extra's packages are there:
    Dask's distributed (imported: the cluster needs it next) runs the points, and pandas (found,
    not imported: the first table imports it, 0.5 s) writes the table."""
    import importlib.util

    def found(module):
        if module == "distributed":
            __import__(module)
            return True
        try:
            return importlib.util.find_spec(module) is not None
        except ValueError:  # imported already, without a spec
            return True

    for module in ("distributed", "pandas"):
        try:
            ok = found(module)
        except ImportError:
            ok = False
        if not ok:
            raise StudyError(
                f"sweeps run on Dask and write a pandas table, and {module!r} is not installed: install the "
                "'study' extra (pip install 'cosserat-fem[study]', or bash scripts/install.sh test)"
            )


def local_cluster(workers=None, threads=None, *, points=None, dashboard=False):
    """A LocalCluster of ``workers`` processes (default: the CPUs, at most ``points``), each
    running one point at a time on ``threads`` cores (default: the CPUs / workers), its
    scheduler on 127.0.0.1 only; with ``dashboard`` (and bokeh installed) Dask's dashboard on
    127.0.0.1 at a free port. Off by default: the scheduler imports bokeh and builds its pages
    as it starts, measured 0.7 s of the cluster's 1.3 s start (2026-12-17, 2 workers, 3 starts
    each), about 3 % of a 20 s sweep. Returns (cluster, threads)."""
    distributed = _import_distributed()
    cpus = machine_cpus()
    for name, value in (("workers", workers), ("threads", threads)):
        if value is not None and (isinstance(value, bool) or not isinstance(value, int) or value < 1):
            raise StudyError(f"{name} must be a whole number >= 1, got {value!r}")
    if workers is None:
        workers = max(1, min(cpus, points or cpus))
    if threads is None:
        threads = max(1, cpus // workers)
    import dask

    # Dask starts its workers with MALLOC_TRIM_THRESHOLD_=65536, which also fixes glibc's mmap
    # threshold at 128 KiB: every numpy temporary above it is then mapped and faulted in anew.
    # Measured (2026-12-17, 4 runs of 9 x 5 nodes, 1 core, alternating): 15x the minor page
    # faults, 5.4-5.9 CPU s against 4.1-4.4 without it. The thread settings are in env= below.
    # One long task per worker: the workers' statistical profiler (a stack sample every 10 ms,
    # with the GIL) is of no use, and the system and memory monitors need not look 10 and 2 times
    # a second (on a loaded machine these cost CPU time in proportion to the wall time).
    quieter = {
        "distributed.nanny.pre-spawn-environ": {"MALLOC_TRIM_THRESHOLD_": None},
        "distributed.worker.profile.enabled": False,
        "distributed.admin.system-monitor.interval": "2s",
        "distributed.worker.memory.monitor-interval": "1s",
        # every process's event-loop health check (20 ms by default), the active memory manager
        # (every 2 s; a point's result is released as it arrives, nothing is replicated) and work
        # stealing (the points are queued on the scheduler and handed to a worker as it frees)
        "distributed.admin.tick.interval": "500ms",
        "distributed.scheduler.active-memory-manager.start": False,
        "distributed.scheduler.work-stealing": False,
        # one task per worker thread, none queued behind a running one (with stealing off a queued
        # point could not move to a worker that frees first)
        "distributed.scheduler.worker-saturation": 1.0,
        "distributed.worker.multiprocessing-method": worker_start(workers),
    }
    if quieter["distributed.worker.multiprocessing-method"] == "fork":
        from .preload import _import_all

        _import_all()  # here once, so that every forked worker starts with a run's imports and caches
    with dask.config.set(quieter):
        cluster = distributed.LocalCluster(
            n_workers=workers,
            threads_per_worker=1,
            processes=True,
            host="127.0.0.1",
            dashboard_address="127.0.0.1:0",  # its HTTP server (health checks) in any case: loopback, a free port
            scheduler_kwargs={"dashboard": bool(dashboard and _has_bokeh())},
            silence_logs=logging.CRITICAL,  # the sweep reports failures itself; Dask's shutdown chatter is noise
            env=worker_environment(threads),
            preload=["cosserat_fem.study.preload"],  # the run's imports beside the worker's start
        )
    return cluster, threads


def worker_start(workers=1):
    """How a LocalCluster of ``workers`` starts its worker processes: "fork" on Linux while this
    process is small (below a quarter of a worker's share of the memory), else "spawn";
    ``COSSERAT_WORKER_START=spawn`` (or fork, forkserver) to choose.

    Why the memory test: a forked worker's resident memory counts the pages it shares with this
    process, and Dask pauses a worker at 80 % of its memory limit (the machine's memory / the
    workers) and kills it at 95 %; forked from a process holding 2 GB, every worker reported
    2.17 GB, and with the pause lowered to match, a sweep hung where spawned workers finished
    (found by review, 2026-12-17). Not on macOS or Windows, where Python itself starts processes
    by spawn (fork is unsafe with their system libraries).

    A spawned worker starts a fresh interpreter and imports numpy, SciPy, Dask and the package
    again (about 2 s of CPU each on this machine, while the cluster starts); a forked one shares
    what this process has imported. Measured 2026-12-17 (8 points of about 4 s, 2 workers,
    ``validation/bench_sweep.py``): see docs/sweeps.md. Forking is safe here: the workers set
    their thread counts at each run (threadpoolctl for MKL and OpenMP, the kernel threads by
    argument), the kernel thread pools are rebuilt in a forked child (cosserat_fem/threads.py),
    and a Dask worker starts its own event loop. Before forking, this process makes the imports
    of a run and warms its caches (``cosserat_fem.study.preload``) once, so that no worker does
    them again: without that, the first point of each forked worker waited 1.3 s for its imports
    and ran 1 to 2 s slower than the later ones (numba's cache, MKL, matplotlib's fonts)."""
    import multiprocessing
    import sys

    chosen = os.environ.get("COSSERAT_WORKER_START", "").strip()
    if chosen:
        if chosen not in multiprocessing.get_all_start_methods():
            raise StudyError(
                f"COSSERAT_WORKER_START={chosen!r} is not a start method of this platform; choose one of "
                f"{', '.join(multiprocessing.get_all_start_methods())}"
            )
        return chosen
    if not sys.platform.startswith("linux"):
        return "spawn"
    try:
        import psutil  # a dependency of distributed

        own = psutil.Process().memory_info().rss
        share = psutil.virtual_memory().total / max(1, int(workers))
    except Exception:
        return "spawn"
    return "fork" if own < 0.25 * share else "spawn"


def scheduler_address(scheduler):
    """The scheduler to use: ``scheduler`` (an address string), else DASK_SCHEDULER_ADDRESS,
    else None (a LocalCluster)."""
    if scheduler is None:
        scheduler = os.environ.get("DASK_SCHEDULER_ADDRESS", "").strip() or None
    if scheduler is None or not isinstance(scheduler, str):
        return scheduler
    if not scheduler.startswith(_SCHEMES):
        raise StudyError(
            f"scheduler address {scheduler!r} has no protocol; give tcp://HOST:PORT (or tls://HOST:PORT "
            "with certificates in the Dask configuration)"
        )
    return scheduler


def _security(address, security):
    if security is not None or not address.startswith(("tls://", "wss://")):
        return security
    from distributed.security import Security

    sec = Security()  # the certificates of the Dask configuration (distributed.comm.tls.*)
    if not (sec.tls_ca_file and sec.tls_client_cert):
        raise StudyError(
            f"scheduler {address!r} is TLS: set distributed.comm.tls.ca-file and distributed.comm.tls.client.cert "
            "(and .key) in the Dask configuration (e.g. DASK_DISTRIBUTED__COMM__TLS__CA_FILE=...), or pass "
            "security=distributed.security.Security(...)"
        )
    return sec


@contextmanager
def client_for(
    scheduler=None, *, workers=None, threads=None, points=None, timeout=10.0, security=None, dashboard=False
):
    """A ``(client, threads, dashboard)`` for the sweep: ``scheduler`` a distributed Client
    (used as is, not closed), an address, or None (DASK_SCHEDULER_ADDRESS, else a LocalCluster
    closed at the end, with Dask's dashboard only if ``dashboard``; a scheduler of one's own
    serves the one it serves). ``threads``: each run's thread count (None: decided per worker host).
    An address not reachable within ``timeout`` seconds is a :class:`StudyError` naming it."""
    distributed = _import_distributed()
    if isinstance(scheduler, distributed.Client):
        yield scheduler, threads, _dashboard(scheduler)
        return
    address = scheduler_address(scheduler)
    if address is None:
        cluster, threads = local_cluster(workers, threads, points=points, dashboard=dashboard)
        try:
            with distributed.Client(cluster) as client:
                yield client, threads, _dashboard(client) if dashboard and _has_bokeh() else None
        finally:
            cluster.close()
        return
    if workers is not None:
        raise StudyError("workers applies to a local cluster; an existing scheduler has the workers it has")
    try:
        client = distributed.Client(address, timeout=timeout, security=_security(address, security))
    except (OSError, TimeoutError) as exc:
        raise StudyError(
            f"cannot reach the Dask scheduler at {address!r} within {timeout:g} s ({type(exc).__name__}: {exc}); "
            "check the address and that the scheduler runs, or leave --scheduler (and DASK_SCHEDULER_ADDRESS) "
            "out for a cluster on this machine"
        ) from None
    try:
        yield client, threads, _dashboard(client)
    finally:
        client.close()


def _has_bokeh():
    """Whether this machine's scheduler can serve the dashboard pages (they need bokeh)."""
    import importlib.util

    return importlib.util.find_spec("bokeh") is not None


def _dashboard(client):
    """The dashboard's address, or None when the scheduler serves none."""
    try:
        if "dashboard" not in client.scheduler_info().get("services", {}):
            return None
        return client.dashboard_link
    except Exception:
        return None


def workers_per_host(client):
    """{host: number of workers} of the cluster (each shares its host's CPUs)."""
    counts = {}
    for address in client.scheduler_info().get("workers", {}):
        host = address.rsplit(":", 1)[0]
        counts[host] = counts.get(host, 0) + 1
    return counts
