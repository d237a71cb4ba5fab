"""The FD shell behind the discretisation protocol: operators, quadratures, constraints and
loads used by Problem unchanged."""

import numpy as np
import pytest
from test_fd_surfaces import SURFACES, slope

import cosserat_fem as cf
from cosserat_fem.errors import MaterialError, MeshError
from cosserat_fem.fd import FDShell

MAT = cf.Material(1.0, 0.01)


def _shell(variant="conservative", nodes=(6, 5), **kw):
    return FDShell(cf.rectangle((0.0, 2.0), (0.0, 1.0), nodes=nodes), MAT, variant=variant, **kw)


def test_protocol_members_and_numbering():
    s = _shell()
    assert s.discretization == "fd" and s.variant == "conservative"
    assert s.dof_count == 3 * s.node_count == 90 and np.all(s.dof_scale == 1.0)
    X = s.positions(s.rest_dofs)
    nodes = s.grid.nodes()
    assert np.allclose(X[:, :2], nodes) and np.allclose(X[:, 2], 0.0)
    k, l = 3, 2
    node = s.grid.node_index(k, l)
    assert np.allclose(s.rest_dofs[3 * node : 3 * node + 3], [s.grid.a1[k], s.grid.a2[l], 0.0])
    op = s.node_operator([node, 0])
    assert op.shape == (6, 90) and np.allclose(op @ s.rest_dofs, np.r_[X[node], X[0]])


@pytest.mark.parametrize("variant", ["paper", "one-sided", "conservative"])
def test_point_operator_reproduces_affine_maps(variant):
    # bilinear interpolation of exact differences: an affine surface comes out exact (p + q <= 1)
    s = _shell(variant)
    A = np.array([[1.0, 0.3], [-0.2, 0.7], [0.5, 0.4]])
    x = (s.grid.nodes() @ A.T + [1.0, 2.0, 3.0]).ravel()
    rng = np.random.default_rng(0)
    a1, a2 = rng.uniform(0, 2, 7), rng.uniform(0, 1, 7)
    assert np.allclose((s.point_operator(a1, a2) @ x).reshape(-1, 3), np.column_stack([a1, a2]) @ A.T + [1, 2, 3])
    # loads see well-defined derivatives in every variant, borders included
    a1, a2 = np.r_[a1, 2.0, 2.0, 0.0], np.r_[a2, 1.0, 0.0, 1.0]
    assert np.allclose((s.point_operator(a1, a2, 1, 0) @ x).reshape(-1, 3), A[:, 0])
    assert np.allclose((s.point_operator(a1, a2, 0, 1) @ x).reshape(-1, 3), A[:, 1])
    assert np.allclose(s.point_operator(a1, a2, 1, 1) @ x, 0.0)
    assert np.allclose(s.evaluate(x, a1, a2), (s.point_operator(a1, a2) @ x).reshape(-1, 3))
    with pytest.raises(MeshError, match="p \\+ q <= 2"):
        s.point_operator(a1, a2, 2, 1)


def test_surface_quadrature_gives_the_rest_area_at_second_order():
    fun, _, r1, r2 = SURFACES["sphere"]
    exact = 1.5**2 * (r1[1] - r1[0]) * (np.sin(r2[1]) - np.sin(r2[0]))  # R^2 dphi [sin theta]
    h, err = [], []
    for n in (9, 17, 33):
        s = FDShell(cf.rectangle(r1, r2, nodes=(n, n)), MAT, rest=fun, variant="paper")
        a1, a2, w = s.surface_quadrature()
        assert a1.shape == w.shape == (n * n,) and np.isclose(w.sum(), s.rest_area())
        assert np.isclose(s.area(s.rest_dofs), s.rest_area())
        h.append(1.0 / (n - 1))
        err.append(abs(s.rest_area() - exact))
    assert 1.8 <= slope(h, err) <= 2.3, err


def test_edge_quadrature_and_edge_load():
    s = _shell()
    right = lambda a1, a2: np.isclose(a1, 2.0)  # noqa: E731
    mask = right(*s.grid.nodes().T)
    eq = s.edge_quadrature(mask)
    assert np.isclose(eq.weight.sum(), 1.0) and np.all(eq.along == 1) and np.all(eq.outward == 1)
    assert s.edge_quadrature(np.eye(1, s.node_count, 7, dtype=bool)[0]).size == 0  # one node: no segment
    problem = cf.Problem(s, loads=[cf.EdgeLoad(right, (0.0, 0.0, 2.0))])
    F = problem.load_terms(s.rest_dofs)[0].reshape(-1, 3)
    assert np.isclose(F[:, 2].sum(), 2.0) and np.allclose(F[~mask], 0.0)
    # consistent nodal loads: end nodes of the edge carry half a segment
    assert np.allclose(F[mask, 2], [0.25, 0.5, 0.5, 0.5, 0.25])


def test_surface_and_point_loads():
    s = _shell()
    problem = cf.Problem(s, loads=[cf.SurfaceLoad((0.0, 0.0, -3.0)), cf.PointLoad([(2, 1)], (1.0, 0.0, 0.0))])
    F = problem.load_terms(s.rest_dofs)[0].reshape(-1, 3)
    assert np.isclose(F[:, 2].sum(), -3.0 * 2.0) and np.isclose(F[:, 0].sum(), 1.0)
    assert F[s.grid.node_index(2, 1), 0] == 1.0


def test_pin_and_clamp_dofs():
    s = _shell(nodes=(6, 5))
    left = lambda a1, a2: np.isclose(a1, 0.0)  # noqa: E731
    pin = cf.Pin(left, "z").dofs(s)
    assert np.array_equal(pin, 3 * np.arange(5) + 2)
    clamp = cf.Clamp(left).dofs(s)
    assert np.array_equal(clamp, np.arange(30))  # the edge row k = 0 and the row k = 1 inward
    corner = cf.Clamp([(0, 0)]).dofs(s)
    held = {n // 3 for n in corner}
    assert held == {s.grid.node_index(0, 0), s.grid.node_index(1, 0), s.grid.node_index(0, 1)}
    problem = cf.Problem(s, constraints=[cf.Clamp(left)])
    assert problem.free.size == s.dof_count - 30


def test_energy_density_integrates_to_the_energy():
    s = _shell("one-sided")
    x = s.rest_dofs + 0.02 * np.random.default_rng(1).normal(size=s.dof_count)
    a1, a2, w = s.surface_quadrature()
    assert np.isclose(s.energy_density(x, a1, a2) @ w, s.energy(x))
    assert s.energy_density(x, np.zeros((2, 3)), np.zeros((2, 3))).shape == (2, 3)


def test_mass_and_damping_matrices():
    s = _shell(mass=3.0, damping=2.0)
    M = s.mass_matrix()
    assert np.isclose(M.diagonal()[0::3].sum(), 3.0) and M.nnz == s.dof_count
    assert np.allclose(s.damping_matrix(rule="constant").diagonal()[2::3].sum(), 2.0)
    assert np.allclose(s.damping_matrix(s.rest_dofs).diagonal(), s.damping_matrix(rule="constant").diagonal())
    # paper rule: lambda0 A/A0 per unit current area over the current area: total c (A/A0)^2
    x = (s.positions(s.rest_dofs) * [1.1, 1.1, 1.0]).ravel()
    assert np.isclose(s.damping_matrix(x).diagonal()[0::3].sum(), 2.0 * 1.21**2)
    with pytest.raises(MeshError, match="damping rule"):
        s.damping_matrix(x, rule="viscous")


def test_constructor_errors_name_the_argument():
    mesh = cf.rectangle(nodes=(5, 5))
    with pytest.raises(MeshError, match="variant must be one of"):
        FDShell(mesh, MAT, variant="central")
    with pytest.raises(MeshError, match="uniform grid"):
        FDShell(cf.grid([0, 0.1, 0.3, 0.6, 1.0], [0, 1, 2, 3]), MAT)
    with pytest.raises(MeshError, match="mesh must be a Grid"):
        FDShell(np.zeros((5, 5)), MAT)
    with pytest.raises(MaterialError, match="material must be"):
        FDShell(mesh, 1.0)
    with pytest.raises(MeshError, match="mass must be"):
        FDShell(mesh, MAT, mass=0.0)
    with pytest.raises(MeshError, match="rest"):
        FDShell(mesh, MAT, rest=lambda a1, a2: (a1, a2))
    with pytest.raises(MeshError, match="degenerate"):
        FDShell(mesh, MAT, rest=lambda a1, a2: (a1, 0 * a2, 0 * a1))
