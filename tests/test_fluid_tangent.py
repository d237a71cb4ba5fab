"""The fluid stream's position derivative in the tangent: finite-difference checks of the load's
stiffness on every discretisation, the fast point-tensor assembly against SciPy's products, the
LU path for non-symmetric tangents, and the line-search merit of non-conservative steps."""

import numpy as np
import pytest
import scipy.sparse as sp

from cosserat_fem import Fluid, Gravity, Material, Pin, Problem, Shell, rectangle
from cosserat_fem.dynamics import DynamicEquations, Newmark
from cosserat_fem.errors import LoadError
from cosserat_fem.linalg import LinearSolver, available_backends
from cosserat_fem.pointmatrix import PointTensorMatrix
from cosserat_fem.static import LineMerit, newton


def _shells():
    from cosserat_fem.fd import FDShell
    from cosserat_fem.fem.trishell import TriShell
    from cosserat_fem.meshes import polygon

    material = Material(1.0, 0.01)
    return {
        "fem": lambda: Shell(rectangle((0, 1), (0, 0.8), nodes=(4, 3)), material, mass=1.0),
        "fd": lambda: FDShell(rectangle((0, 1), (0, 0.8), nodes=(5, 4)), material, mass=1.0),
        "triangles": lambda: TriShell(polygon([[0, 0], [1, 0], [1, 0.8], [0.3, 1]], size=0.6), material, mass=1.0),
    }


@pytest.mark.parametrize("kind", ["fem", "fd", "triangles"])
def test_fluid_stiffness_is_minus_the_position_derivative_of_its_force(kind, rng):
    shell = _shells()[kind]()
    fluid = Fluid(0.7, (0.3, -1.0, 2.0), stiffness="exact")
    x = shell.rest_dofs + 0.1 * rng.normal(size=shell.dof_count) * shell.dof_scale
    v = rng.normal(size=shell.dof_count)
    exact = fluid.terms(shell, x, velocity=v).stiffness.toarray()
    J = np.empty_like(exact)  # dF/dx by central differences, column by column
    h = 1e-6
    for j in range(shell.dof_count):
        e = np.zeros(shell.dof_count)
        e[j] = h * shell.dof_scale[j]
        J[:, j] = (fluid.terms(shell, x + e, velocity=v).force - fluid.terms(shell, x - e, velocity=v).force) / (
            2 * e[j]
        )
    scale = np.abs(J).max()
    assert np.abs(exact + J).max() <= 1e-7 * scale
    assert np.abs(exact - exact.T).max() > 1e-2 * scale  # not symmetric: the LU path is needed
    fluid.stiffness = "symmetric"
    symmetric = fluid.terms(shell, x, velocity=v).stiffness.toarray()
    assert np.abs(symmetric + 0.5 * (J + J.T)).max() <= 1e-7 * scale
    fluid.stiffness = "none"
    assert fluid.terms(shell, x, velocity=v).stiffness is None


def test_fluid_stiffness_option_is_checked():
    with pytest.raises(LoadError, match="stiffness must be one of"):
        Fluid(1.0, (0, 0, 1), stiffness="lu")


def test_point_tensor_matrix_equals_the_sparse_products_on_the_given_pattern(rng):
    shell = Shell(rectangle((0, 1), (0, 1), nodes=(4, 4)), Material(1.0, 0.01), mass=1.0)
    a1, a2, _ = shell.surface_quadrature()
    P, P1 = shell.point_operator(a1, a2), shell.point_operator(a1, a2, 1, 0)
    pattern = shell.quadrature_tensor_matrix(np.zeros((a1.size, 3, 3)))
    B1, B2 = rng.normal(size=(2, a1.size, 3, 3))
    m = PointTensorMatrix(P, [P1, P], pattern)
    assert m.fast
    K = m([B1, B2])
    blocks = [sp.block_diag(list(B), format="csr") for B in (B1, B2)]
    expected = (P.T @ blocks[0] @ P1 + P.T @ blocks[1] @ P).toarray()
    assert np.abs(K.toarray() - expected).max() <= 1e-13 * np.abs(expected).max()
    assert K.indices is pattern.indices or np.shares_memory(K.indices, pattern.indices)  # adds on the tangent's values
    S = m([B1, B2], symmetric=True).toarray()
    assert np.abs(S - 0.5 * (expected + expected.T)).max() <= 1e-13 * np.abs(expected).max()
    # operators whose components do not separate: the plain products
    mixed = P1 + sp.random(*P.shape, density=1e-3, random_state=1, format="csr")
    slow = PointTensorMatrix(P, [mixed])
    assert not slow.fast
    assert np.allclose(slow([B1]).toarray(), (P.T @ blocks[0] @ mixed).toarray(), rtol=0, atol=1e-13)


@pytest.mark.parametrize("backend", available_backends())
def test_linear_solver_solves_non_symmetric_systems(backend, rng):
    n = 60
    A = (sp.random(n, n, density=0.1, random_state=2) + n * sp.eye(n)).tocsr()
    A.sort_indices()
    b = rng.normal(size=n)
    solver = LinearSolver(backend)
    x = solver.solve(A, b, symmetric=False)
    assert solver.negative is None  # LU reports no inertia
    assert np.abs(A @ x - b).max() <= 1e-12 * np.abs(b).max()
    b2 = rng.normal(size=n)
    assert np.abs(A @ solver.resolve(b2) - b2).max() <= 1e-12 * np.abs(b2).max()
    U = sp.triu(A + A.T, format="csr")  # and the symmetric path after it
    assert np.allclose((A + A.T) @ solver.solve(U, b), b, rtol=0, atol=1e-12)


def _flag(stiffness="exact"):
    shell = Shell(rectangle((0, 6.0), (0, 6.0), nodes=(5, 5)), Material(0.8, 1e-3, 1e-4), mass=5.0, damping=2.0)
    loads = [Fluid(0.032, (0.0, 3.0, 0.0), stiffness=stiffness), Gravity((-0.1, 0.0, 0.0))]
    problem = Problem(shell, constraints=[Pin([(0, 0), (4, 0)])], loads=loads)
    x0 = shell.interpolate(lambda a1, a2: (a1, a2, 0.3 * np.sin(np.pi * a1 / 6) * np.sin(np.pi * a2 / 6)))
    return shell, problem, x0


def _step_equations(problem, shell, x0, h=0.5, hold_free=False):
    M, C = shell.mass_matrix(), shell.damping_matrix(x0)
    zero = np.zeros(shell.dof_count)
    g = shell.assemble(x0, kind=None)[1]
    F = problem.load_terms(x0)[0]
    return DynamicEquations(problem, Newmark(), M, C, (x0, zero, zero, g, F), h, h, "exact", hold_free=hold_free)


def test_a_non_conservative_step_has_a_line_merit_whose_slope_is_the_residual(rng):
    shell, problem, x0 = _flag()
    assert _step_equations(problem, shell, x0).merit(x0)[1] is None  # the default: |R|^2
    eq = _step_equations(problem, shell, x0, hold_free=True)
    x = x0 + 0.01 * rng.normal(size=shell.dof_count) * shell.dof_scale
    x[problem.fixed] = x0[problem.fixed]
    R, merit = eq.merit(x)
    assert isinstance(merit, LineMerit)
    dx = rng.normal(size=shell.dof_count) * shell.dof_scale
    dx[problem.fixed] = 0.0
    h = 1e-6
    # along the line from x the merit is value(x') - force(x) . x'; its slope at x is R . dx
    up, down = eq.merit(x + h * dx)[1], eq.merit(x - h * dx)[1]
    slope = ((up.value - merit.force @ (x + h * dx)) - (down.value - merit.force @ (x - h * dx))) / (2 * h)
    assert slope == pytest.approx(float(R @ dx), rel=1e-6)


def test_newton_converges_quadratically_with_the_fluid_stiffness_and_linearly_without():
    """One implicit step of a small flag in a stream, full Newton (a fresh tangent every
    iteration) from the step's start: measured 9.4e-2, 1.1e-4, 6.2e-9, 3.3e-14 with the exact
    stiffness; 9.4e-2, 1.1e-4, 8.6e-7, 4.8e-9, 1.5e-11 without it (contraction 6e-3, the fluid's
    share of the tangent), and the symmetric part alone does no better."""
    residuals = {}
    for stiffness in ("exact", "symmetric", "none"):
        shell, problem, x0 = _flag(stiffness)
        assert problem.symmetric == (stiffness != "exact")
        y, ok, r = newton(problem, x0, _step_equations(problem, shell, x0, h=0.1), tolerance=1e-12, max_iterations=30)
        assert ok
        residuals[stiffness] = r
    exact, none = residuals["exact"], residuals["none"]
    assert exact[1] < 1e-2 * exact[0]  # in Newton's basin after one iteration
    assert exact[2] / exact[1] < 0.05 * (none[2] / none[1]), residuals  # quadratic against linear
    assert exact[2] < 10 * exact[1] ** 2 / exact[0], residuals
    assert len(exact) < len(none) and len(exact) < len(residuals["symmetric"]), residuals


def test_a_scenario_fluid_load_takes_its_stiffness_and_simulate_its_line_search(tmp_path):
    from cosserat_fem.errors import ScenarioError, SolverError
    from cosserat_fem.scenarios import builtin_text, load_scenario

    text = builtin_text("flag").replace("nodes = [15, 15]", "nodes = [5, 5]")
    assert 'type = "fluid"' in text
    path = tmp_path / "flag.toml"
    path.write_text(text.replace('type = "fluid"', 'type = "fluid"\nstiffness = "exact"'))
    shell, problem, x0 = load_scenario(str(path)).build()
    assert [load.stiffness for load in problem.loads if isinstance(load, Fluid)] == ["exact"]
    assert not problem.symmetric
    path.write_text(text.replace('type = "fluid"', 'type = "fluid"\nstiffness = "exakt"'))
    with pytest.raises(ScenarioError, match=r"stiffness = 'exakt' is not allowed.*did you mean 'exact'"):
        load_scenario(str(path)).build()
    with pytest.raises(SolverError, match="line_search must be 'residual' or 'held'"):
        problem.simulate(1.0, 0.1, line_search="energy")
    held = list(problem.simulate(0.2, 0.1, initial=x0, line_search="held"))
    residual = list(problem.simulate(0.2, 0.1, initial=x0))
    size = np.ptp(held[0].x, axis=0).max()
    assert np.abs(held[-1].x - residual[-1].x).max() < 1e-6 * size  # the same equations, another path
    assert np.abs(held[-1].x - held[0].x).max() > 1e-4 * size  # the flag moved (3.8e-4 of its size by t = 0.2)
