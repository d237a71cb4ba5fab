"""Sweep overhead: 8 small runs (about 5 s each on a quiet 2-core machine) as a sweep on a
LocalCluster of 2 workers (1 core each), against the ideal: the same 8 runs made one by one in
this process on 1 core (as a worker makes them), divided by 2.

Printed, for each round (the serial runs and the sweep alternate, so that a drift of the
machine's speed falls on both):
- serial: total run time one by one on 1 core, and the ideal (total / 2);
- sweep: wall time from submitting the points to the table written (the cluster already up),
  and with the cluster's start-up; their ratios to the ideal (issue 18 asks for <= 1.2);
- the per-point scheduling overhead: (sweep wall x workers - the points' own run times) / points,
  i.e. the time per point that a worker slot was not running a run (dispatch, the task's
  imports on a fresh worker, the result's return, the table's update); and the round trip of a
  no-op task on the same cluster;
- the CPU time of the serial runs and of the whole sweep (the workers' processes, the client and
  the scheduler). On a machine shared with other work the wall-time ratio measures the share of
  the CPUs the sweep got (Linux divides CPU time among sessions, so two workers of one session
  get no more than one process of it would), while the CPU ratio is about what the sweep's wall
  time would be relative to the ideal on free cores;
- a control: the same runs shared among 2 plain processes started at once (no Dask), which
  shows what the machine itself gives two concurrent runs; the sweep against the control is the
  cost of Dask and the sweep's bookkeeping.

    python validation/bench_sweep.py            # 8 points, 1 round
    python validation/bench_sweep.py --rounds 2 --t-end 3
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


def serial(path, values, work):
    """The runs one by one in this process on 1 core: their total wall time (s)."""
    from cosserat_fem.run import run_scenario
    from cosserat_fem.scenarios import Scenario, load_scenario
    from cosserat_fem.study.spec import apply
    from cosserat_fem.study.worker import _thread_limits

    base = load_scenario(path)
    total = 0.0
    cpu = time.process_time()
    with _thread_limits(1):
        for i, xi in enumerate(values):
            scenario = Scenario.from_dict(apply(base.raw, "material.xi", xi), origin=path)
            start = time.perf_counter()
            run_scenario(scenario, work / f"serial-{i}", render=False, progress=False, overwrite=True)
            total += time.perf_counter() - start
    return total, time.process_time() - cpu


def _serial_child(path, values, work, queue):
    queue.put(serial(path, values, Path(work)))


def concurrent(path, values, work, processes):
    """The control: the runs shared out among ``processes`` plain processes (no Dask) started at
    once: (wall time, total CPU time). What the machine allows in parallel, without a scheduler."""
    import multiprocessing as mp

    ctx = mp.get_context("spawn")  # fork after MKL and OpenMP have started threads can hang
    queue = ctx.Queue()
    start = time.perf_counter()
    children = [
        ctx.Process(target=_serial_child, args=(path, values[i::processes], str(work / f"control-{i}"), queue))
        for i in range(processes)
    ]
    for child in children:
        child.start()
    results = [queue.get() for _ in children]
    for child in children:
        child.join()
    return time.perf_counter() - start, sum(cpu for _, cpu in results)


def _warm(folder):
    """On a worker: one tiny static run (the imports and MKL's loading of a first run)."""
    from cosserat_fem.run import run_scenario
    from cosserat_fem.scenarios import Scenario, load_scenario

    tiny = Path(folder) / "tiny.toml"
    tiny.parent.mkdir(parents=True, exist_ok=True)
    tiny.write_text(SCENARIO.replace("NODES", "3, 3").replace("T_END", "0.1"))
    scenario = Scenario.from_dict(load_scenario(str(tiny)).raw, origin=str(tiny))
    run_scenario(
        scenario, Path(folder) / f"run-{os.getpid()}", static=True, render=False, progress=False, overwrite=True
    )


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--points", type=int, default=8)
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--nodes", default="9, 5", help="grid of each run (default 9, 5)")
    parser.add_argument("--t-end", type=float, default=4.0, help="simulated time of each run (default 4)")
    parser.add_argument("--rounds", type=int, default=1)
    args = parser.parse_args(argv)

    from distributed import Client

    from cosserat_fem.study import sweep
    from cosserat_fem.study.cluster import local_cluster

    work = Path(tempfile.mkdtemp(prefix="bench-sweep-"))
    path = work / "strip.toml"
    path.write_text(SCENARIO.replace("NODES", args.nodes).replace("T_END", str(args.t_end)))
    values = [0.05 + 0.05 * i for i in range(args.points)]
    load = os.getloadavg()
    print(f"{args.points} runs ({args.nodes} nodes, t_end {args.t_end:g}, dt 0.05) on {args.workers} workers x 1 core")
    print(f"load average at the start: {load[0]:.1f} {load[1]:.1f} {load[2]:.1f} ({os.cpu_count()} CPUs)")
    _warm(str(work / "warm"))  # this process's first run imports the solver's modules too
    try:
        for r in range(args.rounds):
            t_serial, cpu_serial = serial(str(path), values, work)
            ideal = t_serial / args.workers
            t_control, cpu_control = concurrent(str(path), values, work, args.workers)
            start = time.perf_counter()
            cluster, _ = local_cluster(workers=args.workers, threads=1)
            with Client(cluster) as client:
                client.wait_for_workers(args.workers)
                t_up = time.perf_counter() - start
                # the workers' first run imports the solver's modules: a one-off cost, timed apart
                t0 = time.perf_counter()
                client.run(_warm, str(work / "warm"))
                t_warm = time.perf_counter() - t0
                client.submit(int, 0, pure=False).result()
                t0 = time.perf_counter()
                for k in range(20):
                    client.submit(int, k, pure=False).result()
                t_noop = (time.perf_counter() - t0) / 20
                t0, cpu0, wcpu0 = time.perf_counter(), time.process_time(), client.run(time.process_time)
                result = sweep(
                    str(path), {"material.xi": values}, out=work / f"sweep-{r}", scheduler=client, progress=False
                )
                t_sweep = time.perf_counter() - t0
                wcpu = client.run(time.process_time)
                # CPU seconds of the whole sweep: the workers' processes and this one (client and scheduler)
                cpu_sweep = sum(wcpu[w] - wcpu0[w] for w in wcpu) + time.process_time() - cpu0
            cluster.close()
            own = float(result.table["wall_seconds"].sum())
            overhead = (t_sweep * args.workers - own) / args.points
            print(f"round {r + 1}:")
            print(
                f"  serial, one by one on 1 core: {t_serial:.1f} s ({t_serial / args.points:.2f} s a run); ideal {ideal:.1f} s"
            )
            print(
                f"  sweep: {t_sweep:.1f} s -> {t_sweep / ideal:.3f} x the ideal; with the cluster's start-up "
                f"({t_up:.1f} s) and the workers' first imports ({t_warm:.1f} s): {(t_sweep + t_up + t_warm) / ideal:.3f} x"
            )
            print(
                f"  the points' own run times in the workers: {own:.1f} s in all ({own / t_serial:.3f} x the serial "
                "runs: the two workers share the machine with each other and the other load)"
            )
            print(
                f"  scheduling overhead per point: {overhead:.3f} s; a no-op task's round trip: {1000 * t_noop:.1f} ms"
            )
            print(
                f"  CPU time: serial {cpu_serial:.1f} s, sweep {cpu_sweep:.1f} s (workers, client and scheduler) -> "
                f"{cpu_sweep / cpu_serial:.3f} x; {(cpu_sweep - cpu_serial) / args.points:.3f} CPU s more per point. "
                f"On free cores the sweep's wall time would be about {cpu_sweep / cpu_serial:.3f} x the ideal"
            )
            print(
                f"  control, {args.workers} plain processes at once (no Dask): {t_control:.1f} s -> "
                f"{t_control / ideal:.3f} x the ideal; CPU {cpu_control:.1f} s ({cpu_control / cpu_serial:.3f} x serial). "
                f"Sweep against the control: wall {t_sweep / t_control:.3f} x, CPU {cpu_sweep / cpu_control:.3f} x"
            )
            print(f"  statuses: {sorted(set(result.table['status']))}")
    finally:
        shutil.rmtree(work, ignore_errors=True)
    load = os.getloadavg()
    print(f"load average at the end: {load[0]:.1f} {load[1]:.1f} {load[2]:.1f}")


if __name__ == "__main__":
    main()
