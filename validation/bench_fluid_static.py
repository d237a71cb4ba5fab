"""The fluid stream's position derivative in a static solve (docs/performance.md).

A 1 x 1 sheet (6 x 6 nodes, eta 10, xi 0.01) clamped along a2 = 0 and blown by a stream
u = (0, 1, 2) with k = 1 (``Fluid``), solved statically with the stream's stiffness exact (LU),
its symmetric part, or none. In a static solve the stream's derivative is a large part of the
tangent (there is no mass term), and without it Newton converges slowly. Prints Newton iterations,
load steps and seconds for each, and the largest difference of the equilibria (all three solve to
the same tolerance).

Run: python validation/bench_fluid_static.py
"""

from __future__ import annotations

import time

import numpy as np

from cosserat_fem import Clamp, Fluid, Material, Problem, Shell, rectangle


def solve(stiffness):
    shell = Shell(rectangle((0, 1.0), (0, 1.0), nodes=(6, 6)), Material(10.0, 1e-2), mass=1.0)
    loads = [Fluid(1.0, (0.0, 1.0, 2.0), stiffness=stiffness)]
    problem = Problem(shell, constraints=[Clamp(lambda a1, a2: a2 < 1e-9)], loads=loads)
    start = time.perf_counter()
    state = problem.solve_static(load_steps=4)
    steps = state.record.steps
    return shell.positions(state.dofs), sum(s["iterations"] for s in steps), len(steps), time.perf_counter() - start


def main():
    results = {s: solve(s) for s in ("exact", "symmetric", "none")}
    x0 = results["exact"][0]
    print(f"{'stiffness':10s} {'iterations':>10s} {'load steps':>10s} {'seconds':>8s} {'|x - x_exact|':>14s}")
    for name, (x, iterations, steps, seconds) in results.items():
        print(f"{name:10s} {iterations:10d} {steps:10d} {seconds:8.2f} {np.abs(x - x0).max():14.1e}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
