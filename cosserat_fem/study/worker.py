"""What a Dask worker runs for one sweep point: an ordinary run folder, resumed from its
checkpoint where one exists, with the thread settings of one run per worker process.

The task takes and returns plain data (dicts of numbers, strings and paths): a worker never
sends back an object read from a run folder.
"""

from __future__ import annotations

import os
import threading
import time
import traceback
from contextlib import contextmanager
from pathlib import Path

__all__ = ["run_point", "worker_environment"]

_ONE_RUN = threading.Lock()  # one run per worker process, whatever its thread count


def worker_environment(threads):
    """The environment of a worker process that runs one point at a time on ``threads`` cores:
    the element kernels (COSSERAT_THREADS), MKL's PARDISO and OpenMP on that many threads,
    OpenBLAS on one (cosserat_fem/threads.py)."""
    n = str(int(threads))
    return {
        "COSSERAT_THREADS": n,
        "MKL_NUM_THREADS": n,
        "OMP_NUM_THREADS": n,
        "OPENBLAS_NUM_THREADS": "1",
        "COSSERAT_OPENBLAS_THREADS": "1",
    }


def _threads_here(task):
    """The thread count of this run: the sweep's setting, else COSSERAT_THREADS, else this host's
    CPUs shared among the sweep's workers on this host."""
    if task.get("threads"):
        return int(task["threads"])
    if os.environ.get("COSSERAT_THREADS", "").strip():
        return None  # the worker's own setting, read by cosserat_fem.threads
    try:
        cpus = len(os.sched_getaffinity(0))
    except (AttributeError, OSError):
        cpus = os.cpu_count() or 1
    try:
        from distributed import get_worker

        host = get_worker().address.rsplit(":", 1)[0]
    except (ImportError, ValueError):
        host = None
    sharing = (task.get("workers_per_host") or {}).get(host, 1)
    return max(1, cpus // max(1, sharing))


@contextmanager
def _thread_limits(count):
    if count is None:
        yield
        return
    from ..threads import kernel_threads

    os.environ["MKL_NUM_THREADS"] = str(count)  # read when MKL loads (PARDISO's first solve)
    limiter = None
    try:
        from threadpoolctl import ThreadpoolController

        limiter = ThreadpoolController().select(internal_api=["mkl", "openmp"]).limit(limits=count)
    except Exception:  # threadpoolctl missing or an unusual build: the environment still applies
        limiter = None
    try:
        with kernel_threads(count):
            yield
    finally:
        if limiter is not None:
            limiter.restore_original_limits()


def run_point(task):
    """Run one point; ``task`` is a dict: index, raw (the point's scenario data), source, folder
    (absolute path), run (run_scenario's settings), threads, workers_per_host. Returns the row
    dict of :func:`~cosserat_fem.study.folder.row_of` with index, host, pid and resumed_from.
    A :class:`~cosserat_fem.errors.CosseratError` (a SolverError, a scenario that fails to
    build) is recorded as a failed point; anything else is raised (a bug, not a result)."""
    from ..errors import CosseratError
    from ..output import write_summary
    from ..run import load_summary, run_scenario
    from ..scenarios import Scenario

    folder = Path(task["folder"])
    start = time.perf_counter()
    with _ONE_RUN, _thread_limits(_threads_here(task)):
        try:
            done = load_summary(folder)
        except (OSError, ValueError):
            done = {}
        if done.get("status") == "finished":  # a task run again (its result was lost with a worker)
            return _row(done, task)
        try:
            scenario = Scenario.from_dict(task["raw"], origin=task["source"])
            folder.mkdir(parents=True, exist_ok=True)
            summary = run_scenario(scenario, folder, resume=True, progress=False, **task["run"])
        except CosseratError as exc:
            try:
                summary = load_summary(folder)
            except (OSError, ValueError):
                summary = {}
            if summary.get("status") != "failed":  # it failed before run_scenario wrote its summary
                summary.update(status="failed", error=f"{type(exc).__name__}: {exc}")
                summary.setdefault("wall_seconds", time.perf_counter() - start)
                write_summary(folder, summary)
        except Exception:
            raise RuntimeError(f"point {task['index']} ({folder}): {traceback.format_exc(limit=6)}") from None
    return _row(summary, task)


def _row(summary, task):
    from .folder import row_of

    row = row_of(summary)
    row.update(
        index=int(task["index"]),
        host=os.uname().nodename,
        pid=os.getpid(),
        resumed_from=float(summary["resumed_from"]) if "resumed_from" in summary else None,
    )
    return row
