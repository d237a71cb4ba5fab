"""The paper's semi-implicit step (eq. 34): rest, free oscillation, damping, and its equilibrium."""

import numpy as np
import pytest

import cosserat_fem as cf
from cosserat_fem.errors import SolverError
from cosserat_fem.fd import FDShell, semi_implicit_step
from cosserat_fem.linalg import available_backends


def curved_rest(a1, a2):
    return a1, a2, 0.3 * (a1 - 0.5) ** 2 - 0.2 * (a2 - 0.5) ** 2


def _run(shell, x, steps, dt, force=None, fixed=None):
    """Positions, velocities and total mechanical energy E + v M v / 2 after each step."""
    M, C = shell.lumped_mass(), shell.lumped_damping()
    F = np.zeros(shell.dof_count) if force is None else force
    v = np.zeros_like(x)
    l = None
    energies = []
    for _ in range(steps):
        x, v, l, _ = semi_implicit_step(shell, x, v, dt, F, mass_lumped=M, damping_lumped=C, l_prev=l, fixed=fixed)
        energies.append(shell.energy(x) + 0.5 * v @ (M * v))
    return x, v, np.array(energies)


@pytest.mark.parametrize("variant, rest", [("paper", None), ("one-sided", curved_rest), ("paper", curved_rest)])
def test_rest_stays_at_rest(variant, rest):
    shell = FDShell(cf.rectangle(nodes=(7, 8)), cf.Material(1.0, 0.01, 0.002), damping=0.5, rest=rest, variant=variant)
    x, v, _ = _run(shell, shell.rest_dofs.copy(), 20, 0.01)
    assert np.abs(x - shell.rest_dofs).max() < 1e-13
    assert np.abs(v).max() < 1e-11


def _stretched(shell, factor):
    X0 = shell.positions(shell.rest_dofs)
    c = X0.mean(axis=0)
    return ((X0 - c) * [factor, factor, 1.0] + c).ravel()


def test_released_stretch_oscillates_and_stays_bounded():
    # eta = 1, mu = 1: membrane wave speed sqrt(2 Q_11 / mu) = sqrt(6); dt = 0.01 << h / c = 0.04
    shell = FDShell(cf.rectangle(nodes=(11, 11)), cf.Material(1.0, 1e-3), mass=1.0, damping=0.0)
    x0 = _stretched(shell, 1.02)
    M = shell.lumped_mass()
    areas = []
    x, v, l = x0, np.zeros_like(x0), None
    energies = []
    for _ in range(1000):
        x, v, l, _ = semi_implicit_step(
            shell, x, v, 0.01, np.zeros_like(x), mass_lumped=M, damping_lumped=0.0, l_prev=l
        )
        areas.append(shell.area(x) - shell.rest_area())
        energies.append(shell.energy(x) + 0.5 * v @ (M * v))
    E0 = shell.energy(x0)
    crossings = np.count_nonzero(np.diff(np.sign(areas)))
    assert crossings >= 10  # it breathes: the area passes the rest area again and again
    assert np.max(energies) < 2.0 * E0  # bounded (the lagged stretch stiffness may add a little)
    assert np.abs(x - shell.rest_dofs).max() < 2 * np.abs(x0 - shell.rest_dofs).max()


def test_damping_removes_energy_at_the_rate_c_over_m():
    # mass-proportional damping: dE/dt = -v C v = -(c/m) v M v, so E ~ exp(-(c/m) t) on average
    m, c = 1.0, 1.0
    shell = FDShell(cf.rectangle(nodes=(11, 11)), cf.Material(1.0, 1e-3), mass=m, damping=c)
    dt, steps = 0.005, 1000
    _, _, energies = _run(shell, _stretched(shell, 1.01), steps, dt)
    t = dt * np.arange(1, steps + 1)
    rate = -np.polyfit(t, np.log(energies), 1)[0]
    assert abs(rate - c / m) < 0.1 * c / m, rate
    assert energies[-1] < 1e-2 * energies[0]


def test_damped_motion_settles_on_the_static_solution():
    # the one-sided variant's paper force differs from the exact gradient only by dn terms,
    # second order in the deflection: its equilibrium is the conservative static solution
    mesh = cf.rectangle(nodes=(11, 11))
    mat = cf.Material(1.0, 0.05)
    edge = lambda a1, a2: np.isclose(a1, 0) | np.isclose(a1, 1) | np.isclose(a2, 0) | np.isclose(a2, 1)  # noqa: E731
    load = cf.SurfaceLoad((0.0, 0.0, -0.05))
    cons = FDShell(mesh, mat, variant="conservative")
    w_static = cf.Problem(cons, constraints=[cf.Clamp(edge)], loads=[load]).solve_static().x[60, 2]
    results = {}
    for variant in ("one-sided", "paper"):
        shell = FDShell(mesh, mat, mass=1.0, damping=40.0, variant=variant)
        problem = cf.Problem(shell, constraints=[cf.Clamp(edge)], loads=[load])
        F = problem.load_terms(shell.rest_dofs)[0]
        x, v, _ = _run(shell, shell.rest_dofs.copy(), 200, 0.01, force=F, fixed=problem.fixed)
        assert np.allclose(x[problem.fixed], shell.rest_dofs[problem.fixed])
        # settled: the remaining speed would move a node by < 1e-4 w over the whole run time
        assert np.abs(v).max() * (200 * 0.01) < 1e-4 * abs(w_static)
        results[variant] = x[3 * 60 + 2]
    assert abs(results["one-sided"] / w_static - 1) < 1e-3
    assert abs(results["paper"] / w_static - 1) > 0.05  # the paper's borders change the answer


def test_step_rejects_bad_arguments():
    shell = FDShell(cf.rectangle(nodes=(5, 5)), cf.Material(1.0, 0.01))
    x = shell.rest_dofs
    kw = dict(mass_lumped=shell.lumped_mass(), damping_lumped=0.0)
    with pytest.raises(SolverError, match="dt must be"):
        semi_implicit_step(shell, x, 0 * x, -0.1, 0 * x, **kw)
    with pytest.raises(SolverError, match="force must be"):
        semi_implicit_step(shell, x, 0 * x, 0.1, np.zeros(4), **kw)
    with pytest.raises(SolverError, match="mass_lumped"):
        semi_implicit_step(shell, x, 0 * x, 0.1, 0 * x, mass_lumped=-np.ones(x.size), damping_lumped=0.0)


@pytest.mark.parametrize("backend", available_backends())
def test_step_solves_equation_34_with_a_reused_symmetric_solver(backend):
    """Two steps through a problem's reduced solve (as the integrator makes them: its reduction
    and its LinearSolver's analysis kept between them), and two on their own, give the positions
    of eq. 34 solved densely: (M / dt^2 + C / dt + K) r' = M (r + dt v) / dt^2 + C r / dt + F +
    t0 - l on the free dofs, the fixed ones held."""
    shell = FDShell(cf.rectangle(nodes=(6, 7)), cf.Material(1.0, 0.01, 0.002), damping=0.5, rest=curved_rest)
    problem = cf.Problem(shell, constraints=[cf.Pin(np.array([[0, 0], [0, 1]]))], solver=backend)
    rng = np.random.default_rng(4)
    x0 = shell.rest_dofs + 0.01 * rng.normal(size=shell.dof_count)
    v0 = 0.1 * rng.normal(size=shell.dof_count)
    F = 0.01 * rng.normal(size=shell.dof_count)
    M, C = shell.lumped_mass(), shell.lumped_damping()
    fixed = problem.fixed
    assert fixed.size == 6
    solver = problem.linear_solver
    for solve in (lambda A, r: problem.reduced_solve(A, r)[0], None):
        _two_steps(shell, x0, v0, F, M, C, fixed, solve)
    assert solver.generation == 2 and solver.backward_error <= solver.tolerance


def _two_steps(shell, x, v, F, M, C, fixed, solve):
    dt, l = 0.01, None
    for _ in range(2):
        K, t0, l_now, _ = shell.paper_terms(x)
        A = np.diag(M / dt**2 + C / dt) + K.toarray()
        rhs = M * (x + dt * v) / dt**2 + C * x / dt + F + t0 - (l_now if l is None else l)
        free = np.setdiff1d(np.arange(shell.dof_count), fixed)
        expected = x.copy()
        expected[free] = np.linalg.solve(A[np.ix_(free, free)], rhs[free] - A[np.ix_(free, fixed)] @ x[fixed])
        x_new, v, l, _ = semi_implicit_step(
            shell, x, v, dt, F, mass_lumped=M, damping_lumped=C, l_prev=l, fixed=fixed, solve=solve
        )
        assert np.abs(x_new - expected).max() <= 1e-10 * np.abs(expected - x).max()
        assert np.array_equal(x_new[fixed], x[fixed])
        x = x_new
