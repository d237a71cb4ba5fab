"""The static solver's relaxation (pseudo-transient continuation), where load stepping stalls:
the 7 x 7 tablecloth under its full weight cannot be reached by load steps (they are cut back
to the minimum near load factor 0.73, where the cloth slides into its drape), so the solver
relaxes from the last equilibrium; the state it returns must be an equilibrium of the full load,
checked here from the energy's gradient and the loads, not from the solver's own record."""

import math

import numpy as np

from cosserat_fem.scenarios import load_scenario


def test_relaxation_reaches_an_equilibrium_of_the_full_load():
    shell, problem, x0 = load_scenario("tablecloth").build(nodes=(7, 7), support="held")  # the paper's held nodes
    steps = []
    state = problem.solve_static(load_steps=10, initial=x0, time=math.inf, progress=steps.append)
    relaxed = [s for s in steps if "relaxation_tau" in s]
    assert relaxed, "the load steps reached the full load: this case no longer tests the relaxation"
    assert state.record.converged
    # equilibrium, independently: dE/dq = F on the free dofs, to the solver's tolerance (1e-8)
    _, g, _ = shell.assemble(state.dofs, kind=None)
    F, _, _ = problem.load_terms(state.dofs, time=math.inf, scale=1.0)
    residual = (g - F)[problem.free]
    assert np.abs(residual).max() <= 1e-7 * np.abs(F).max()
    # under the full weight: the cloth has sagged off the table's edge (not the flat start)
    assert state.x[:, 2].min() < -10.0
