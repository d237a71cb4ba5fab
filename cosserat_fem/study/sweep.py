"""``sweep``: run a scenario at every point of a parameter grid (or zip) on Dask, one ordinary
run folder per point, and tabulate every point's parameters and summary metrics.

Resuming is the default: a point whose run folder says "finished" (or "failed", unless
``retry_failed``) is read, not recomputed; a point that was running when the sweep (or its
worker) stopped continues from its checkpoint.
"""

from __future__ import annotations

import json
import math
import time
import uuid
from dataclasses import dataclass, field
from pathlib import Path

from ..dynamics import _positive
from ..errors import StudyError
from ..scenarios import Scenario, discretization_name, load_scenario
from .cluster import client_for, require_study, workers_per_host
from .folder import KIND, METRICS, SweepFolder, row_of
from .progress import SweepProgress
from .spec import check, normalize, point_label, points
from .worker import run_point

__all__ = ["sweep", "SweepResult"]


@dataclass
class SweepResult:
    """folder: the sweep folder; table: one row per point (a pandas DataFrame, as in
    results.parquet); computed: the points run by this call; reused: those read from their
    finished (or failed) run folders."""

    folder: Path
    table: object
    computed: list = field(default_factory=list)
    reused: list = field(default_factory=list)

    @property
    def failed(self):
        return [int(p) for p, s in zip(self.table["point"], self.table["status"]) if s != "finished"]


def sweep(
    scenario,
    parameters,
    *,
    out,
    mode="grid",
    scheduler=None,
    workers=None,
    threads=None,
    overwrite=False,
    retry_failed=False,
    static=None,
    t_end=None,
    dt=None,
    discretization="fem",
    checkpoint_every=50,
    render=False,
    progress=True,
    stream=None,
    interval=10.0,
    timeout=10.0,
    security=None,
    on_point=None,
    dashboard=False,
):
    """Run ``scenario`` (a :class:`~cosserat_fem.scenarios.Scenario`, a built-in name or a
    TOML path) at every point of ``parameters`` into the sweep folder ``out``.

    parameters: {field: [values]} with dotted scenario fields ("material.xi", "mesh.nodes",
    "loads[0].g"); "21x21" is a node grid. mode: "grid" (every combination) or "zip" (values in
    step). scheduler: None (DASK_SCHEDULER_ADDRESS, else a LocalCluster of ``workers`` processes
    on this machine), an address ("tcp://host:port", "tls://..." with ``security`` or the Dask
    configuration's certificates) or a distributed Client. threads: each run's cores (default
    the CPUs shared among the workers of a host). static, t_end, dt, discretization,
    checkpoint_every, render: as :func:`~cosserat_fem.run.run_scenario`. A folder made by
    another scenario or sweep definition is refused unless ``overwrite``. on_point(index, row):
    called as each point finishes. dashboard: give a LocalCluster Dask's dashboard (its address
    is printed; a scheduler of one's own prints the one it serves). Returns a :class:`SweepResult`.
    """
    require_study()  # before any folder is made
    base = scenario if isinstance(scenario, Scenario) else load_scenario(scenario)
    params = normalize(parameters)
    pts = points(params, mode)
    raws = check(base, params, pts)  # every value validated before anything starts
    run = _run_settings(static, t_end, dt, discretization, checkpoint_every)
    definition = {
        "kind": KIND,
        "version": 1,
        "source": base.source,
        "scenario": {"name": base.name, "raw": json.loads(json.dumps(base.raw, default=str))},
        "parameters": [{"field": f, "values": v} for f, v in params],
        "mode": mode,
        "run": run,
        "points": [{"index": i, "folder": f"points/{i:04d}", "parameters": p} for i, p in enumerate(pts)],
    }
    existed = Path(out).exists()
    fresh = not (existed and Path(out).is_dir() and any(Path(out).iterdir()))
    folder = SweepFolder.prepare(out, definition, overwrite=overwrite)
    rows, todo = {}, []
    for i in range(len(pts)):
        saved = folder.saved_summary(i)
        status = (saved or {}).get("status")
        if status == "finished" or (status == "failed" and not retry_failed):
            rows[i] = row_of(saved)
        else:
            todo.append(i)
    reused = sorted(rows)
    bar = SweepProgress(
        len(pts),
        done=len(rows),
        failed=sum(r["status"] != "finished" for r in rows.values()),
        stream=stream,
        enabled=progress,
        interval=interval,
    )
    if reused:
        bar.message(f"sweep {folder.path}: {len(reused)} of {len(pts)} points already done, {len(todo)} to run")
    computed = []
    connected = discarded = False
    try:
        if todo:
            tasks = {
                i: {
                    "index": i,
                    "raw": raws[i],
                    "source": base.source,
                    "folder": str(folder.point_folder(i).resolve()),
                    "run": dict(run, render=bool(render)),
                }
                for i in todo
            }
            with client_for(
                scheduler,
                workers=workers,
                threads=threads,
                points=len(todo),
                timeout=timeout,
                security=security,
                dashboard=dashboard,
            ) as (client, per_run, dashboard):
                connected = True
                if dashboard:
                    bar.message(f"Dask dashboard: {dashboard}")
                hosts = workers_per_host(client)
                for task in tasks.values():
                    task.update(threads=per_run, workers_per_host=hosts)
                _collect(client, tasks, pts, folder, rows, computed, bar, on_point)
    except StudyError:
        if fresh and not connected:  # no scheduler to run on: leave no sweep folder behind
            folder.discard(remove_folder=not existed)
            discarded = True
        raise
    finally:
        if computed:
            bar.update(force=True)
        bar.close()
        if not discarded:
            table = folder.write_table(rows)
    return SweepResult(folder.path, table, computed=computed, reused=reused)


def _collect(client, tasks, pts, folder, rows, computed, bar, on_point):
    """Submit the tasks, and record each point as it finishes."""
    from distributed import wait

    token = uuid.uuid4().hex[:8]
    futures = {
        client.submit(run_point, task, key=f"cosserat-point-{i:04d}-{token}", pure=False, priority=-i): i
        for i, task in tasks.items()
    }
    keys = {f.key for f in futures}
    pending = set(futures)
    asked = -math.inf
    try:
        while pending:
            try:
                finished, pending = wait(pending, timeout=0.5, return_when="FIRST_COMPLETED")
            except TimeoutError:
                finished = set()
            for future in finished:
                i = futures.pop(future)
                rows[i] = _result(future)
                future.release()  # the scheduler forgets the result: a lost worker never recomputes it
                computed.append(i)
                bar.message(_line(i, pts[i], rows[i]))
                folder.write_table(rows)
                if on_point is not None:
                    on_point(i, rows[i])
            running = None
            if bar.enabled and (finished or time.monotonic() - asked > 2.0):  # two scheduler calls at most every 2 s
                asked = time.monotonic()
                running = _running(client, keys)
            bar.update(done=len(rows), failed=sum(r["status"] != "finished" for r in rows.values()), running=running)
    finally:
        for future in pending:
            future.cancel()


def _result(future):
    """The point's row from its finished future: the worker's plain dict, or a failed row when
    the task raised (a bug) or its workers died too often (KilledWorker)."""
    try:
        row = future.result()
    except Exception as exc:
        if type(exc).__name__ == "KilledWorker":
            message = f"KilledWorker: the workers running this point died repeatedly ({exc})"
        else:
            message = f"{type(exc).__name__}: {exc}"
        row = {"status": "failed", "error": message, **{k: math.nan for k in METRICS}}
    return {k: row.get(k) for k in ("status", "error", *METRICS)}


def _line(i, point, row):
    head = f"point {i} ({point_label(point)}):"
    if row["status"] != "finished":
        return f"{head} {row['status']}: {row['error']}"
    parts = [f"finished in {row['wall_seconds']:.1f} s"]
    for key, name in (("lowest_point", "lowest point"), ("elastic_energy", "elastic energy"), ("area", "area")):
        if not math.isnan(row[key]):
            parts.append(f"{name} {row[key]:.6g}")
    if not math.isnan(row["drape_coefficient"]):
        parts.append(f"drape coefficient {row['drape_coefficient']:.4g}")
    return f"{head} {', '.join(parts)}"


def _run_settings(static, t_end, dt, discretization, checkpoint_every):
    if not isinstance(checkpoint_every, int) or isinstance(checkpoint_every, bool) or checkpoint_every < 0:
        raise StudyError(f"checkpoint_every must be an integer >= 0 (steps), got {checkpoint_every!r}")
    return {
        "static": None if static is None else bool(static),
        "t_end": None if t_end is None else _positive("t_end", t_end),
        "dt": None if dt is None else _positive("dt", dt),
        "discretization": discretization_name(discretization),
        "checkpoint_every": checkpoint_every,
    }


def _running(client, keys):
    """How many of the sweep's tasks (``keys``) are running: per worker, those the scheduler has
    given it, at most its threads (its 'processing' may include a task queued behind a running
    one), and none on a worker that Dask has paused for its memory (its tasks wait)."""
    workers = client.scheduler_info().get("workers", {})
    count = 0
    for address, tasks in client.processing().items():
        w = workers.get(address, {})
        if str(w.get("status", "running")).lower().endswith("paused"):
            continue
        count += min(w.get("nthreads", 1), sum(k in keys for k in tasks))
    return count
