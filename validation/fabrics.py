"""``python -m validation.fabrics``: the longer fabric checks that do not fit the test suite.

1. The simulated cantilever (FEM strip, 13 x 2 ... 49 x 2 nodes) against the exact heavy elastica
   at 41.5 deg: the discretisation error and its fitted order.
2. The static drape of ``tablecloth-si`` at 9 x 9 nodes: a nearly inextensible cloth held on a
   0.45 m disk hangs its corners about 0.7 sqrt(2) - 0.45 = 0.54 m below the table.
Prints one line per check with the measured numbers; exits 1 if a check fails.
"""

from __future__ import annotations

import sys
import time

import numpy as np


def cantilever_refinement():
    from cosserat_fem.cantilever import heavy_elastica, load_parameter_for_angle
    from cosserat_fem.examples import HeavyCantilever
    from cosserat_fem.orthotropic import OrthotropicMaterial

    a = load_parameter_for_angle(41.5)
    L, W = 0.05, 0.15
    D = W * 9.80665 * L**3 / a
    exact = heavy_elastica(a).chord_angle
    sizes, errors = [], []
    for n in (7, 13, 25, 49):
        strip = HeavyCantilever(
            OrthotropicMaterial((1e3, 1e3, 500.0), (D, D, D)), overhang=L, width=0.01, areal_density=W, nodes=(n, 2)
        )
        errors.append(abs(strip.chord_angle(strip.solve()) / exact - 1))
        sizes.append(L / (n - 1))
    rate = float(np.polyfit(np.log(sizes[:3]), np.log(errors[:3]), 1)[0])
    text = ", ".join(f"{n} nodes {100 * e:.4f} %" for n, e in zip((7, 13, 25, 49), errors))
    ok = errors[1] < 5e-3 and rate > 3
    return ok, f"cantilever at 41.5 deg, angle error: {text}; fitted order {rate:.2f} (7-25 nodes)"


def tablecloth_si_drape():
    from cosserat_fem.scenarios import load_scenario

    s = load_scenario("tablecloth-si")
    shell, problem, x0 = s.build(nodes=(9, 9))
    state = problem.solve_static(initial=x0, load_steps=10)
    drop = -float(state.x[:, 2].min())
    expected = 0.7 * np.sqrt(2) - 0.45
    ok = abs(drop / expected - 1) < 0.1
    return ok, f"tablecloth-si static drape at 9 x 9: corner drop {drop:.4f} m, inextensible estimate {expected:.4f} m"


def main():
    failed = False
    for check in (cantilever_refinement, tablecloth_si_drape):
        start = time.perf_counter()
        ok, line = check()
        failed |= not ok
        print(f"{'PASS' if ok else 'FAIL'} {line} ({time.perf_counter() - start:.0f} s)", flush=True)
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())
