"""Sweep overhead (issue 18): 8 small runs (about 5 s each on a quiet 2-core machine) as a sweep on
a LocalCluster of 2 workers (1 core each), against the ideal: the total run time of the same 8
runs one by one on 1 core, divided by 2.

The runs one by one are made in a fresh process with the workers' thread settings
(``worker_environment(1)``: the element kernels, MKL and OpenBLAS on one thread), timed from the
process's start to its end, so that they pay what a worker pays: the interpreter, the imports and
a first run's one-off costs (numba's cache, MKL, matplotlib's first figure). Made in this
process instead (after Dask's import, MKL limited by threadpoolctl only), the same runs were 1.2
to 1.4 times slower than in the workers on 2026-12-17, which flattered the sweep.

Printed, for each round (the serial runs, the control and the sweep alternate, so that a drift of
the machine's speed falls on all):
- serial: the fresh process's wall time (the total run time), and the runs' own times within it;
  the ideal is the total / 2 and the strict ideal the runs' own times / 2;
- sweep: ``cosserat_fem.study.sweep`` as a user calls it, with no cluster running: from the call
  to its return (the LocalCluster's start, the workers' imports, the 8 points, the table, the
  cluster's close), and its ratio to both ideals (issue 18 asks for <= 1.2 x the ideal); then
  the same with the workers spawned instead of forked (``COSSERAT_WORKER_START=spawn``);
- the per-point overhead: (sweep wall x workers - the points' own run times) / points, the time
  per point that a worker slot was not running a run (start-up shared out, dispatch, the
  result's return, the table's update); and, on a warm cluster, the round trip of a no-op task;
- a control: the same runs shared among 2 fresh plain processes started at once (no Dask), which
  shows what the machine itself gives two concurrent runs (on a machine shared with other
  sessions, Linux gives a session's processes together about one CPU's share, and every ratio
  here is then meaningless: check the load average printed).

    python validation/bench_sweep.py               # 8 points, 1 round
    python validation/bench_sweep.py --rounds 4
"""

from __future__ import annotations

import argparse
import os
import shutil
import tempfile
import time
from pathlib import Path

SCENARIO = """
[scenario]
name = "bench-strip"
[mesh]
size = [2.0, 1.0]
nodes = [NODES]
[material]
eta = 10.0
xi = 0.1
[body]
mass = 1.0
damping = 1.0
[[constraints]]
type = "clamp"
where = { edge = "a1_min" }
[[loads]]
type = "gravity"
g = [0.0, 0.0, -1.0]
[time]
t_end = T_END
dt = 0.05
every = 0.5
"""


def _runs(path, values, work):
    """The runs one by one in this process: their own total wall time (s)."""
    from cosserat_fem.run import run_scenario
    from cosserat_fem.scenarios import Scenario, load_scenario
    from cosserat_fem.study.spec import apply

    base = load_scenario(path)
    total = 0.0
    for i, xi in enumerate(values):
        scenario = Scenario.from_dict(apply(base.raw, "material.xi", xi), origin=path)
        start = time.perf_counter()
        run_scenario(scenario, Path(work) / f"run-{i}", render=False, progress=False, overwrite=True)
        total += time.perf_counter() - start
    return total


def _child(path, values, work, queue):
    queue.put(_runs(path, values, work))


def fresh_processes(path, values, work, processes):
    """The runs shared out among ``processes`` fresh plain processes (no Dask) started at once,
    each with a worker's thread settings: (wall time from their start to the last one's end,
    [each process's runs' own time]). One process: the runs one by one."""
    import multiprocessing as mp

    from cosserat_fem.study.worker import worker_environment

    ctx = mp.get_context("spawn")  # fork after MKL and OpenMP have started threads can hang
    queue = ctx.Queue()
    saved = dict(os.environ)
    os.environ.update(worker_environment(1))  # inherited by the children at their start
    try:
        start = time.perf_counter()
        children = [
            ctx.Process(target=_child, args=(path, values[i::processes], str(work / f"fresh-{i}"), queue))
            for i in range(processes)
        ]
        for child in children:
            child.start()
        own = [queue.get() for _ in children]
        for child in children:
            child.join()
        wall = time.perf_counter() - start
    finally:
        os.environ.clear()
        os.environ.update(saved)
    return wall, own


def _spawned_sweep(sweep, path, values, out, workers):
    """The sweep's wall time (s) with its workers spawned (fresh interpreters) instead of forked."""
    saved = os.environ.get("COSSERAT_WORKER_START")
    os.environ["COSSERAT_WORKER_START"] = "spawn"
    try:
        start = time.perf_counter()
        sweep(path, {"material.xi": values}, out=out, workers=workers, threads=1, progress=False)
        return time.perf_counter() - start
    finally:
        if saved is None:
            os.environ.pop("COSSERAT_WORKER_START")
        else:
            os.environ["COSSERAT_WORKER_START"] = saved


def _noop_round_trip(workers):
    """The round trip of a no-op task on a warm LocalCluster of ``workers`` (s)."""
    from distributed import Client

    from cosserat_fem.study.cluster import local_cluster

    cluster, _ = local_cluster(workers=workers, threads=1)
    try:
        with Client(cluster) as client:
            client.wait_for_workers(workers)
            client.submit(int, 0, pure=False).result()
            start = time.perf_counter()
            for k in range(20):
                client.submit(int, k, pure=False).result()
            return (time.perf_counter() - start) / 20
    finally:
        cluster.close()


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--points", type=int, default=8)
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--nodes", default="9, 5", help="grid of each run (default 9, 5)")
    parser.add_argument("--t-end", type=float, default=16.0, help="simulated time of each run (default 16: about 5 s)")
    parser.add_argument("--rounds", type=int, default=1)
    args = parser.parse_args(argv)

    from cosserat_fem.study import sweep

    work = Path(tempfile.mkdtemp(prefix="bench-sweep-"))
    path = work / "strip.toml"
    path.write_text(SCENARIO.replace("NODES", args.nodes).replace("T_END", str(args.t_end)))
    values = [0.05 + 0.05 * i for i in range(args.points)]
    load = os.getloadavg()
    print(f"{args.points} runs ({args.nodes} nodes, t_end {args.t_end:g}, dt 0.05) on {args.workers} workers x 1 core")
    print(f"load average at the start: {load[0]:.1f} {load[1]:.1f} {load[2]:.1f} ({os.cpu_count()} CPUs)")
    ratios, spawned, controls = [], [], []
    try:
        for r in range(args.rounds):
            t_serial, (own_serial,) = fresh_processes(str(path), values, work, 1)
            ideal, strict = t_serial / args.workers, own_serial / args.workers
            t_control, _ = fresh_processes(str(path), values, work, args.workers)
            t0 = time.perf_counter()
            result = sweep(
                str(path),
                {"material.xi": values},
                out=work / f"sweep-{r}",
                workers=args.workers,
                threads=1,
                progress=False,
            )
            t_sweep = time.perf_counter() - t0
            t_spawn = _spawned_sweep(sweep, str(path), values, work / f"sweep-spawn-{r}", args.workers)
            t_noop = _noop_round_trip(args.workers)
            own = float(result.table["wall_seconds"].sum())
            overhead = (t_sweep * args.workers - own) / args.points
            ratios.append(t_sweep / ideal)
            controls.append(t_control / ideal)
            print(f"round {r + 1}:")
            print(
                f"  serial, one by one in a fresh process on 1 core: {t_serial:.1f} s from its start to its end "
                f"(the runs themselves {own_serial:.1f} s, {own_serial / args.points:.2f} s a run); "
                f"ideal {ideal:.1f} s, strict ideal {strict:.1f} s"
            )
            print(
                f"  sweep (its own LocalCluster started and closed): {t_sweep:.1f} s -> {t_sweep / ideal:.3f} x the "
                f"ideal, {t_sweep / strict:.3f} x the strict ideal"
            )
            print(
                f"  the points' own run times in the workers: {own:.1f} s in all ({own / own_serial:.3f} x the "
                "serial runs')"
            )
            print(
                f"  overhead per point (start-up included): {overhead:.3f} s; a no-op task's round trip on a warm "
                f"cluster: {1000 * t_noop:.1f} ms"
            )
            print(
                f"  control, {args.workers} fresh plain processes at once (no Dask): {t_control:.1f} s -> "
                f"{t_control / ideal:.3f} x the ideal; sweep against the control: {t_sweep / t_control:.3f} x"
            )
            print(
                f"  the same sweep with spawned workers (COSSERAT_WORKER_START=spawn, the default before "
                f"2026-12-17's 18th session): {t_spawn:.1f} s -> {t_spawn / ideal:.3f} x the ideal"
            )
            spawned.append(t_spawn / ideal)
            print(f"  statuses: {sorted(set(result.table['status']))}")
    finally:
        shutil.rmtree(work, ignore_errors=True)
    load = os.getloadavg()
    print(f"load average at the end: {load[0]:.1f} {load[1]:.1f} {load[2]:.1f}")
    print(f"sweep / ideal over the rounds: {', '.join(f'{x:.3f}' for x in ratios)} (issue 18: <= 1.2)")
    print(f"with spawned workers: {', '.join(f'{x:.3f}' for x in spawned)}")
    met = sum(x <= 1.2 for x in ratios)
    print(f"met (<= 1.2) in {met} of {len(ratios)} round(s)", end="")
    missed = [(x, c) for x, c in zip(ratios, controls) if x > 1.2]
    if missed:
        print(
            "; the others, with the control (2 plain processes, no Dask) of the same round: "
            + ", ".join(f"{x:.3f} (control {c:.3f})" for x, c in missed)
        )
    else:
        print()


if __name__ == "__main__":
    main()
