"""Time integration: exactness, observed order, energy conservation and decay, supports, fluid."""

import numpy as np
import pytest
from conftest import clamped_sheet, fitted_rate, mode_start, oscillator_error

from cosserat_fem import Fluid, Gravity, Material, Pin, Problem, Shell, rectangle
from cosserat_fem.dynamics import INTEGRATORS


def test_free_fall_is_exact():
    shell = Shell(rectangle((0, 1), (0, 1), nodes=(3, 3)), Material(1.0, 0.01), mass=2.0)
    problem = Problem(shell, loads=[Gravity((0.0, 0.0, -9.81))])
    states = list(problem.simulate(1.0, 0.1, every=0.25))
    for s in states:
        assert np.allclose(s.x[:, 2], -0.5 * 9.81 * s.t**2, atol=1e-10)
        assert np.allclose(s.v[:, 2], -9.81 * s.t, atol=1e-10)
        # the work of gravity is all kinetic energy
        assert abs(s.energies["balance"]) < 1e-9 * (1 + s.energies["kinetic"])


@pytest.mark.parametrize(
    "integrator, order", [("newmark", 2), ("generalized-alpha", 2), ("implicit-euler", 1), ("bdf2", 2)]
)
def test_observed_order_on_a_linear_oscillator(integrator, order):
    """Small vibration in the sheet's lowest mode: u(t) = u0 cos(omega t). The error at t = T
    must fall as dt^order (fitted over four steps), order as the scheme declares. T is 7/8 of a
    period, where both the amplitude and the phase error show (at 3/4, where u = 0, only the phase
    error would, and implicit Euler's is second order)."""
    shell, problem = clamped_sheet()
    omega, _, _, x0 = mode_start(shell, problem)
    T = 2 * np.pi / omega * 0.875
    dts = T / np.array([32, 64, 128, 256])
    errors = [oscillator_error(shell, problem, x0, omega, T, dt, integrator) for dt in dts]
    assert INTEGRATORS[integrator]().order == order
    rate = fitted_rate(dts, errors)
    print(f"{integrator}: errors {[f'{e:.2e}' for e in errors]}, fitted order {rate:.3f}")
    assert abs(rate - order) < 0.15, f"observed order {rate:.3f}, errors {errors}"


def test_energy_is_conserved_without_damping_and_loads():
    """1,000 steps of a vibrating sheet (small amplitude: average-acceleration Newmark conserves
    the energy of a linear system exactly; what remains is the solver tolerance)."""
    shell, problem = clamped_sheet(nodes=(3, 3))
    x0 = shell.interpolate(lambda a1, a2: (a1, a2, 1e-4 * a1**2))
    states = list(problem.simulate(10.0, 0.01, initial=x0, every=1.0, adaptive=False, tolerance=1e-12))
    assert len(states[-1].record.steps) == 1000
    balance = np.array([s.energies["balance"] for s in states])
    total = np.array([s.energies["kinetic"] + s.energies["elastic"] for s in states])
    assert np.ptp(balance) <= 1e-6 * balance[0]
    assert np.ptp(total) <= 1e-6 * total[0]
    # and the sheet really vibrates: energy goes back and forth between kinetic and elastic
    kinetic = np.array([s.energies["kinetic"] for s in states])
    assert kinetic.max() > 0.3 * total[0]


def test_energy_decays_monotonically_with_damping():
    shell, problem = clamped_sheet(nodes=(4, 3), damping=0.5)
    x0 = shell.interpolate(lambda a1, a2: (a1, a2, 0.05 * a1**2))
    states = list(problem.simulate(5.0, 0.02, initial=x0, every=0.1))
    total = np.array([s.energies["kinetic"] + s.energies["elastic"] for s in states])
    assert np.all(np.diff(total) < 0)
    assert total[-1] < 0.5 * total[0]
    # what left the sheet was dissipated by the damping (the energy balance holds)
    assert abs(states[-1].energies["balance"] - total[0]) < 1e-3 * total[0]


def test_pinned_nodes_stay_put():
    shell = Shell(rectangle((0, 2), (0, 1), nodes=(5, 3)), Material(1.0, 0.01), mass=1.0, damping=0.1)
    corners = [(0, 0), (0, 2)]
    problem = Problem(shell, constraints=[Pin(corners)], loads=[Gravity((0, 0, -1.0))])
    index = [shell.grid.node_index(k, l) for k, l in corners]
    for s in problem.simulate(1.0, 0.05, every=0.25):
        assert np.array_equal(s.x[index], shell.positions(shell.rest_dofs)[index])
        assert np.array_equal(s.v[index], np.zeros((2, 3)))
    assert s.x[:, 2].min() < -0.1  # the rest of the sheet fell


def test_fluid_force_vanishes_when_the_sheet_moves_with_the_stream(rng):
    shell = Shell(rectangle((0, 1), (0, 1), nodes=(4, 4)), Material(1.0, 0.01), mass=1.0)
    u = np.array([0.3, -1.0, 2.0])
    fluid = Fluid(0.032, u)
    x = shell.rest_dofs + 0.05 * rng.normal(size=shell.dof_count) * shell.dof_scale
    moving = np.zeros(shell.dof_count)
    moving[shell.dof_index(np.arange(shell.node_count), (0,))] = np.tile(u, shell.node_count)
    assert np.abs(fluid.terms(shell, x, velocity=moving).force).max() < 1e-15
    still = fluid.terms(shell, x, velocity=np.zeros(shell.dof_count))
    assert np.abs(still.force).max() > 1e-3
    # the force is k (n . (u - v)) n over the current area: its resultant on a flat sheet
    flat = fluid.terms(shell, shell.rest_dofs, velocity=np.zeros(shell.dof_count)).force
    assert flat.reshape(-1, 4, 3)[:, 0].sum(axis=0) == pytest.approx([0, 0, 0.032 * 2.0 * 1.0])
    # its velocity derivative is the load's damping matrix
    h = 1e-6
    d = rng.normal(size=shell.dof_count)
    dF = (fluid.terms(shell, x, velocity=h * d).force - fluid.terms(shell, x, velocity=-h * d).force) / (2 * h)
    assert np.allclose(-dF, still.damping @ d, atol=1e-10)


def test_without_adaptive_steps_a_step_shortened_to_land_on_an_output_is_not_kept():
    """dt 0.1 with outputs every 0.25 and adaptive=False: the steps are 0.1, 0.1, 0.05 and again
    0.1, 0.1, 0.05 (before 2026-12-18 they stayed 0.05 after the first output)."""
    shell, problem = clamped_sheet()
    last = list(problem.simulate(0.75, 0.1, every=0.25, adaptive=False))[-1]
    steps = [round(s["dt"], 12) for s in last.record.steps]
    assert steps == [0.1, 0.1, 0.05] * 3, steps
