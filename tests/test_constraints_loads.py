"""Constraints and loads: what they hold, what they apply, and the errors they raise."""

import numpy as np
import pytest

from cosserat_fem import (
    Clamp,
    ConstraintError,
    EdgeLoad,
    EdgeMoment,
    LoadError,
    Material,
    PatchLoad,
    Pin,
    PointLoad,
    Problem,
    Shell,
    SolverError,
    SurfaceLoad,
    rectangle,
)


@pytest.fixture
def shell():
    return Shell(rectangle((0, 3.0), (0, 2.0), nodes=(4, 3)), Material(1.0, 0.01, 0.001))


def _kinds(shell, dofs, node):
    """{kind: components} held at a node."""
    out = {}
    for d in dofs[dofs // 12 == node]:
        out.setdefault((d % 12) // 3, set()).add(d % 3)
    return out


def test_pin_on_an_edge_holds_the_edge_but_not_the_slope(shell):
    dofs = Pin(lambda a1, a2: np.isclose(a1, 0.0)).dofs(shell)  # the edge k = 0, along a2
    node = shell.grid.node_index(0, 1)
    assert _kinds(shell, dofs, node) == {0: {0, 1, 2}, 2: {0, 1, 2}}  # u and u_2 (along the edge)
    assert dofs.size == 3 * 3 + 3 * 3  # three nodes: values and derivative along the edge


def test_pin_single_node_and_components(shell):
    dofs = Pin([(1, 1)], components="z").dofs(shell)
    assert dofs.tolist() == [12 * shell.grid.node_index(1, 1) + 2]


def test_pin_patch_holds_the_twist_inside(shell):
    dofs = Pin(lambda a1, a2: (a1 <= 1.0 + 1e-9) & (a2 <= 1.0 + 1e-9)).dofs(shell)
    assert set(_kinds(shell, dofs, shell.grid.node_index(0, 0))) == {0, 1, 2, 3}


def test_clamp_holds_slopes(shell):
    dofs = Clamp(lambda a1, a2: np.isclose(a1, 0.0)).dofs(shell)
    assert set(_kinds(shell, dofs, shell.grid.node_index(0, 1))) == {0, 1, 2, 3}
    point = Clamp([(2, 1)]).dofs(shell)
    assert set(_kinds(shell, point, shell.grid.node_index(2, 1))) == {0, 1, 2}


@pytest.mark.parametrize(
    "where, message",
    [
        (lambda a1, a2: a1 > 100.0, "selects no node"),
        ([(7, 0)], "outside the 4 x 3 grid"),
        ([(0.5, 1)], "integer pairs"),
        (lambda a1, a2: a1, "bool array"),
        ("left", "callable"),
    ],
)
def test_bad_selections(shell, where, message):
    with pytest.raises(ConstraintError, match=message):
        Pin(where).dofs(shell)


def test_bad_components():
    with pytest.raises(ConstraintError, match="components"):
        Pin([(0, 0)], components="xw")


def test_consistent_loads_sum_to_the_resultant(shell):
    area = shell.rest_area()
    F = SurfaceLoad((0.0, 0.0, -2.0)).terms(shell, shell.rest_dofs).force
    assert F.reshape(-1, 4, 3)[:, 0].sum(axis=0) == pytest.approx([0, 0, -2.0 * area])
    # a load is a potential: F = -dV/dq
    assert SurfaceLoad((0.0, 0.0, -2.0)).terms(shell, shell.rest_dofs).potential == pytest.approx(-F @ shell.rest_dofs)
    edge = EdgeLoad(lambda a1, a2: np.isclose(a2, 2.0), (1.0, 0.0, 0.0)).terms(shell, shell.rest_dofs).force
    assert edge.reshape(-1, 4, 3)[:, 0].sum(axis=0) == pytest.approx([3.0, 0, 0])  # edge length 3
    point = PointLoad([(1, 1), (2, 1)], (0.0, 1.0, 0.0)).terms(shell, shell.rest_dofs).force
    assert point.reshape(-1, 4, 3)[:, 0].sum(axis=0) == pytest.approx([0, 2.0, 0])


@pytest.mark.parametrize("discretization", ["fem", "fd"])
def test_a_patch_load_carries_its_force_exactly_and_converges_to_its_centroid(discretization):
    """A PatchLoad's disks each carry exactly their force on every grid (FEM: the nodal value dofs
    sum to it; FD: the node forces do), and its moment about the origin is force x centre to the
    order of the quadrature (FD, node forces: the bump is C1, so their centroid approaches the centre)."""
    from cosserat_fem.fd import FDShell

    centers, force = [(1.2, 0.9), (2.1, 1.3)], np.array([0.3, -0.2, 1.0])
    errors = []
    for n in (9, 17, 33):
        mesh = rectangle((0, 3.0), (0, 2.0), nodes=(n, n))
        s = (Shell if discretization == "fem" else FDShell)(mesh, Material(1.0, 0.01, 0.001))
        load = PatchLoad(centers, 0.4, force)
        F = load.terms(s, s.rest_dofs).force
        nodal = F.reshape(-1, 4, 3)[:, 0] if discretization == "fem" else F.reshape(-1, 3)
        assert nodal.sum(axis=0) == pytest.approx(2 * force, rel=1e-12)
        # the moment about the origin of the discrete load, against that of the forces at the centres
        if discretization == "fd":  # node forces at the node positions (the FEM's slope dofs carry moments too)
            X = s.rest_dofs.reshape(-1, 3)
            moment = np.cross(X, nodal).sum(axis=0)
            exact = sum(np.cross([c[0], c[1], 0.0], force) for c in centers)
            errors.append(np.abs(moment - exact).max())
    if errors:
        assert errors[-1] < errors[0] / 4  # at least first order (measured: second)


def test_a_patch_load_from_a_scenario_file_and_its_errors(shell):
    from cosserat_fem.errors import ScenarioError
    from cosserat_fem.scenarios.build import _load

    make = _load("loads[0]", {"type": "patch", "centers": [[1.0, 1.0]], "radius": 0.9, "force": [0, 0, 2.0]})
    F = make(shell.grid).terms(shell, shell.rest_dofs).force
    assert F.reshape(-1, 4, 3)[:, 0].sum(axis=0) == pytest.approx([0, 0, 2.0])
    with pytest.raises(ScenarioError, match="radius"):
        _load("loads[0]", {"type": "patch", "centers": [[1.0, 1.0]], "radius": 0.0, "force": [0, 0, 1]})
    with pytest.raises(ScenarioError, match="centers"):
        _load("loads[0]", {"type": "patch", "radius": 0.5, "force": [0, 0, 1]})
    with pytest.raises(LoadError, match="holds no quadrature point"):
        PatchLoad([(9.0, 9.0)], 0.1, (0, 0, 1)).terms(shell, shell.rest_dofs)
    with pytest.raises(LoadError, match="radius must be a positive"):
        PatchLoad([(1.0, 1.0)], -1.0, (0, 0, 1))


def test_edge_moment_derivatives(shell, rng):
    load = EdgeMoment(lambda a1, a2: np.isclose(a1, 3.0), 0.7, (0, -1, 0))
    x = shell.rest_dofs + 0.05 * rng.normal(size=shell.dof_count) * shell.dof_scale
    terms = load.terms(shell, x)
    h = 1e-6
    d = rng.normal(size=x.size)
    Vp, Vm = load.terms(shell, x + h * d).potential, load.terms(shell, x - h * d).potential
    assert (Vp - Vm) / (2 * h) == pytest.approx(-terms.force @ d, rel=1e-6)
    dF = (load.terms(shell, x + h * d).force - load.terms(shell, x - h * d).force) / (2 * h)
    assert np.abs(-dF - terms.stiffness @ d).max() < 1e-6 * np.abs(terms.stiffness @ d).max()


@pytest.mark.parametrize(
    "build, message",
    [
        (lambda: SurfaceLoad((0, 0)), "3-vector"),
        (lambda: PointLoad([(0, 0)], (0, 0, np.inf)), "finite"),
        (lambda: EdgeMoment([(0, 0)], 1.0, (0, 0, 0)), "non-zero"),
        (lambda: SurfaceLoad((0, 0, 1), factor="fast"), "factor"),
    ],
)
def test_bad_loads(build, message):
    with pytest.raises(LoadError, match=message):
        build()


def test_edge_load_on_interior_nodes_is_refused(shell):
    with pytest.raises(LoadError, match="no boundary segment"):
        EdgeLoad([(1, 1), (2, 1)], (1, 0, 0)).terms(shell, shell.rest_dofs)


def test_unconstrained_static_solve_fails_clearly(shell):
    problem = Problem(shell, loads=[SurfaceLoad((0, 0, -1.0))])
    with pytest.raises(SolverError, match="constraints"):
        problem.solve_static(load_steps=1, max_iterations=3, min_step=0.5)


def test_linear_solver_backends_agree():
    from cosserat_fem.linalg import available_backends

    if "pardiso" not in available_backends():
        pytest.skip("PARDISO (pypardiso) does not load on this machine")
    mesh = rectangle((0, 1), (0, 1), nodes=(7, 7))
    results = []
    for backend in ("pardiso", "superlu"):
        shell = Shell(mesh, Material.isotropic(1e3, 0.3, 0.01))
        edge = lambda a1, a2: np.isclose(a1, 0)  # noqa: E731
        problem = Problem(shell, constraints=[Clamp(edge)], loads=[SurfaceLoad((0, 0, -1e-3))], solver=backend)
        results.append(problem.solve_static(load_steps=2).dofs)
    assert np.abs(results[0] - results[1]).max() < 1e-9 * np.abs(results[0]).max()


def test_a_load_on_every_node_of_a_sheet_pinned_along_an_edge_is_taken(shell):
    """Where only some of a nodal load's nodes are held, the held ones take it as a reaction:
    a point force on every node of a strip clamped along a1 = 0 bends the free part down, and
    a load on held nodes only is still refused."""

    def edge(a1, a2):
        return np.isclose(a1, 0.0)

    def every(a1, a2):
        return np.ones_like(a1, dtype=bool)

    problem = Problem(shell, constraints=[Clamp(edge)], loads=[PointLoad(every, (0.0, 0.0, -1e-4))])
    x = problem.solve_static(load_steps=1).x
    held = np.isclose(shell.grid.nodes()[:, 0], 0.0)
    assert np.allclose(x[held], shell.grid.nodes()[held] @ np.eye(2, 3), atol=1e-14)
    assert np.all(x[~held, 2] < 0.0)
    with pytest.raises(LoadError, match="acts only on node"):
        Problem(shell, constraints=[Clamp(edge)], loads=[PointLoad(edge, (0.0, 0.0, -1.0))])


def test_static_solve_evaluates_time_dependent_factors_at_the_given_time(shell):
    """solve_static(time=...) evaluates load factors that are callables of time there: a load
    ramped over 2 time units is off at t = 0, half at t = 1 and whole for t = inf (the scenario
    runner's static solve), where the plain load is reached."""
    import math

    def edge(a1, a2):
        return np.isclose(a1, 0.0)

    def ramp(t):
        return min(1.0, t / 2.0)

    def tip(factor, **kw):
        problem = Problem(shell, constraints=[Clamp(edge)], loads=[SurfaceLoad((0, 0, -1e-4), factor=factor)])
        return problem.solve_static(load_steps=1, **kw).x[:, 2].min()

    full = tip(1.0)
    assert full < 0.0
    assert tip(ramp) == 0.0 and tip(ramp, time=0.0) == 0.0
    assert abs(tip(ramp, time=1.0) - 0.5 * full) < 0.02 * abs(full)  # nearly linear at this load
    assert abs(tip(ramp, time=math.inf) - full) <= 1e-12 * abs(full)
    with pytest.raises(SolverError, match="time must be a number"):
        Problem(shell, constraints=[Clamp(edge)]).solve_static(time=float("nan"))


def test_a_sheet_hung_along_an_edge_or_from_two_corners_is_solved_statically():
    """Free rotations about the supports are allowed in a static solve (a dead load's potential is
    bounded along a rotation, so a hanging equilibrium exists); free translations are not. A
    square sheet pinned along its top edge (a hinge) or at its two top corners, under gravity,
    hangs straight down in the plane y = 1 (its weight has no moment about the hinge there), in
    equilibrium checked from the gradient and the load."""
    from cosserat_fem import Gravity

    sheet = Shell(rectangle((0, 1), (0, 1), nodes=(9, 9)), Material(100.0, 0.01), mass=1.0)
    for support in (Pin(lambda a1, a2: np.isclose(a2, 1.0)), Pin(np.array([(0, 8), (8, 8)]))):
        problem = Problem(sheet, constraints=[support], loads=[Gravity((0, 0, -9.81))])
        assert problem.check_supports() == ["rotation about x"]
        state = problem.solve_static()
        _, g, _ = sheet.assemble(state.dofs, kind=None)
        F, _, _ = problem.load_terms(state.dofs)
        assert np.abs((g - F)[problem.free]).max() <= 1e-7 * np.abs(F).max()
        assert np.abs(state.x[:, 1] - 1.0).max() < 1e-6  # hanging in the plane of the hinge
        assert -1.06 < state.x[:, 2].min() < -1.0  # its unit length, stretched by its weight
    free = Problem(sheet, constraints=[Pin(lambda a1, a2: np.isclose(a2, 1.0), components="z")])
    with pytest.raises(ConstraintError, match="among them a translation"):
        free.solve_static()


def test_problem_takes_one_constraint_or_load_as_well_as_a_list(shell):
    edge = [(0, 0), (0, 1), (0, 2)]
    one = Problem(shell, constraints=Clamp(edge), loads=SurfaceLoad((0, 0, -1e-4)))
    listed = Problem(shell, constraints=[Clamp(edge)], loads=[SurfaceLoad((0, 0, -1e-4))])
    assert np.array_equal(one.fixed, listed.fixed)
    assert np.array_equal(one.solve_static(load_steps=1).dofs, listed.solve_static(load_steps=1).dofs)
    with pytest.raises(ConstraintError, match="constraints must be a list"):
        Problem(shell, constraints=5)


def test_a_solve_record_names_its_steps():
    from cosserat_fem import SolveRecord

    static = SolveRecord(steps=[{"load_factor": 1.0, "iterations": 3, "residuals": [], "converged": True}])
    timed = SolveRecord(steps=[{"time": 0.1, "dt": 0.1, "iterations": 2, "residuals": [], "converged": True}])
    assert "1 load steps" in static.summary() and "1 time steps" in timed.summary()
