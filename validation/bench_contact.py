"""Cost of contact on the paper's tablecloth: 31 x 31, 3 time units (Newmark, dt 0.05).

Three runs of the same drape, in alternating rounds (the machine may be loaded: only the ratios
of one invocation mean something):

- held: the paper's held nodes, no contact (``support = "held"``), the reference;
- table: the cloth on the round table by contact (IPC barrier, lagged friction, mu 0.4);
- table + self: the same with self-contact of the proxy through ipctk.

Printed: wall time of each, its ratio to the held run, and the share of a step spent in
"broad phase + CCD": building the collision set (ipctk's broad phase and distances, for
self-contact) and the step bounds (AdditiveCCD for self-contact, the tangent-line bound for the
table), timed around those calls. Run: python validation/bench_contact.py [--rounds N]
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from cosserat_fem.contact.model import ObstacleContact
from cosserat_fem.scenarios import load_scenario

TIMERS = {"broad phase + CCD": 0.0}


def _timed(cls, name):
    original = getattr(cls, name)

    def wrapper(self, *args, **kwargs):
        start = time.perf_counter()
        try:
            return original(self, *args, **kwargs)
        finally:
            TIMERS["broad phase + CCD"] += time.perf_counter() - start

    setattr(cls, name, wrapper)


def run(mode, t_end=3.0):
    scenario = load_scenario("tablecloth")
    if mode == "table + self":
        scenario.contact = dict(scenario.contact, self_contact=True)
    shell, problem, x0 = scenario.build(support="held" if mode == "held" else "contact")
    TIMERS["broad phase + CCD"] = 0.0
    start = time.perf_counter()
    frames = list(problem.simulate(t_end, scenario.time["dt"], every=t_end, initial=x0))
    seconds = time.perf_counter() - start
    last = frames[-1]
    notes = f"{len(last.record.steps)} steps, {last.record.iterations} Newton iterations"
    if problem.contact is not None:
        s = problem.contact.summary(last.dofs, last.t)
        notes += f", min gap {s['min_distance_obstacles']:.3g}, max active {s['max_active_pairs']}"
        if s["min_distance_self"] is not None:
            notes += f", min self distance {s['min_distance_self']:.3g}"
    return seconds, TIMERS["broad phase + CCD"], notes


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--rounds", type=int, default=1)
    parser.add_argument("--t-end", type=float, default=3.0)
    args = parser.parse_args(argv)
    _timed(ObstacleContact, "max_step")
    try:
        from cosserat_fem.contact.selfcontact import SelfContact

        _timed(SelfContact, "_build")
        _timed(SelfContact, "max_step")
        modes = ["held", "table", "table + self"]
    except ImportError:
        modes = ["held", "table"]
    results = {m: [] for m in modes}
    for r in range(args.rounds):
        for m in modes if r % 2 == 0 else modes[::-1]:  # alternating order
            results[m].append(run(m, args.t_end))
            print(f"round {r + 1}: {m}: {results[m][-1][0]:.1f} s", flush=True)
    held = np.median([s for s, _, _ in results["held"]])
    print(f"\ntablecloth 31 x 31, {args.t_end:g} time units, median of {args.rounds} round(s)")
    print(f"{'run':14s} {'seconds':>8s} {'/ held':>7s} {'broad+CCD':>10s}  notes")
    for m in modes:
        seconds = float(np.median([s for s, _, _ in results[m]]))
        share = float(np.median([c / s for s, c, _ in results[m]]))
        print(f"{m:14s} {seconds:8.1f} {seconds / held:7.2f} {100 * share:9.1f}%  {results[m][-1][2]}")
    print("issue 14's target: table + self at most 2 x the held run")
    return 0


if __name__ == "__main__":
    np.seterr(all="ignore")
    raise SystemExit(main())
