"""Wall time of the paper's scenarios against the issue's targets and a peer simulator.

- tablecloth 31 x 31: 3 time units of simulated drape, and the rest state with solve_static;
- flag 20 x 20: 10 time units.

The peer number (NVIDIA Newton 1.8, VBD cloth, 31 x 31 drape on a round table, 3 s simulated:
about 42 s on this machine) is the one measured in shared/TOOLCHAIN.md; it is not re-measured
here (Newton is not a dependency). Run: python validation/bench_scenarios.py
"""

from __future__ import annotations

import time

import numpy as np

from cosserat_fem.scenarios import load_scenario

NEWTON_VBD_TABLECLOTH_SECONDS = 42.0  # TOOLCHAIN.md, "Peers a user might pick instead"


def simulate(name, t_end, nodes=None):
    scenario = load_scenario(name)
    shell, problem, x0 = scenario.build(nodes=nodes, support="held")  # the paper's held nodes
    start = time.perf_counter()
    frames = list(problem.simulate(t_end, scenario.time["dt"], every=t_end, initial=x0))
    seconds = time.perf_counter() - start
    return seconds, frames[-1]


def main():
    rows = []
    seconds, state = simulate("tablecloth", 3.0)
    rows.append(
        (
            "tablecloth 31 x 31, 3 time units (Newmark)",
            seconds,
            NEWTON_VBD_TABLECLOTH_SECONDS,
            f"{len(state.record.steps)} steps, {state.record.iterations} Newton iterations",
        )
    )
    scenario = load_scenario("tablecloth")
    shell, problem, x0 = scenario.build(support="held")
    start = time.perf_counter()
    rest = problem.solve_static(load_steps=10, initial=x0)
    rows.append(
        (
            "tablecloth 31 x 31, at rest (solve_static)",
            time.perf_counter() - start,
            10.0,
            f"{rest.record.summary()}; lowest point {rest.x[:, 2].min():.3f}",
        )
    )
    seconds, state = simulate("flag-20", 10.0)
    rows.append(
        (
            "flag 20 x 20, 10 time units (Newmark)",
            seconds,
            30.0,
            f"{len(state.record.steps)} steps, {state.record.iterations} Newton iterations",
        )
    )
    print(f"{'case':48s} {'seconds':>9s} {'target':>8s} {'ratio':>7s}  notes")
    for case, s, target, notes in rows:
        print(f"{case:48s} {s:9.2f} {target:8.1f} {target / s:7.2f}  {notes}")
    print("ratio = target / measured (> 1: faster than the target); the tablecloth target is the peer's time")
    return 0 if all(s <= t for _, s, t, _ in rows) else 1


if __name__ == "__main__":
    np.seterr(all="ignore")
    raise SystemExit(main())
