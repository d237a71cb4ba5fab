"""The element-local Bogner-Fox-Schmit element: accuracy on fine and offset grids."""

import numpy as np
import pytest
import skfem
from conftest import fitted_rate

from cosserat_fem import rectangle
from cosserat_fem.fem.element import ElementQuadHermite
from cosserat_fem.fem.hermite import basis_2d, hermite_1d


def _interpolation_errors(n, offset):
    """Max errors of the Hermite interpolant of sin(x) cos(y) on [0, 2pi] x [0, 1] + offset."""
    g = rectangle((offset, offset + 2 * np.pi), (offset, offset + 1.0), nodes=(n, n))
    basis = skfem.CellBasis(g.to_skfem(), ElementQuadHermite(), intorder=4)
    X, Y = g.nodes().T
    u = np.zeros(basis.N)
    u[basis.nodal_dofs[0]] = np.sin(X) * np.cos(Y)
    u[basis.nodal_dofs[1]] = np.cos(X) * np.cos(Y)
    u[basis.nodal_dofs[2]] = -np.sin(X) * np.sin(Y)
    u[basis.nodal_dofs[3]] = -np.cos(X) * np.sin(Y)
    uh = basis.interpolate(u)
    x, y = basis.global_coordinates()
    exact = np.sin(x) * np.cos(y)
    return np.abs(np.asarray(uh) - exact).max(), np.abs(uh.hess[0, 0] + exact).max()


@pytest.mark.parametrize("offset", [0.0, 10.0])
def test_interpolation_converges_up_to_201_nodes(offset):
    ns = [26, 51, 101, 201]
    errs = np.array([_interpolation_errors(n, offset) for n in ns])
    h = 2 * np.pi / (np.array(ns) - 1)
    # bicubic Hermite: values O(h^4), second derivatives O(h^2), at 201 x 201 as on coarse grids
    assert fitted_rate(h, errs[:, 0]) > 3.8
    assert fitted_rate(h, errs[:, 1]) > 1.9
    assert errs[-1, 0] < 5e-9  # the stock global-monomial BFS element errs by ~7 here (TOOLCHAIN.md)


def test_partition_of_unity_and_nodal_dofs():
    s = np.linspace(0, 1, 7)
    S, T = np.meshgrid(s, s, indexing="ij")
    N = basis_2d(S, T)
    value_functions = N[0::4]  # kind 0 of each node
    assert np.allclose(value_functions.sum(axis=0), 1.0)
    # each basis function has exactly its own dof at its own corner
    for p, q, kind in ((0, 0, 0), (1, 0, 1), (0, 1, 2), (1, 1, 3)):
        for node, (cx, cy) in enumerate([(0, 0), (1, 0), (1, 1), (0, 1)]):
            vals = basis_2d(np.array(float(cx)), np.array(float(cy)), p, q)
            expected = np.zeros(16)
            expected[4 * node + kind] = 1.0
            assert np.allclose(vals, expected, atol=1e-14)


def test_hermite_1d_derivatives_match_finite_differences():
    s = np.linspace(0.05, 0.95, 11)
    h = 1e-6
    for order in range(3):
        fd = (hermite_1d(s + h, order) - hermite_1d(s - h, order)) / (2 * h)
        assert np.allclose(fd, hermite_1d(s, order + 1), atol=1e-7)


def test_shell_dof_numbering_is_scikit_fems():
    from cosserat_fem import Material, Shell

    g = rectangle((0, 2), (0, 1), nodes=(4, 3))
    shell = Shell(g, Material(1.0, 0.1))
    basis = skfem.CellBasis(g.to_skfem(), skfem.ElementVector(ElementQuadHermite(), 3))
    assert np.array_equal(basis.element_dofs.T, shell.element_dofs)
    # and the skfem basis evaluates the shell's surface exactly as the shell's own kernel
    rng = np.random.default_rng(0)
    dofs = shell.rest_dofs + 0.1 * rng.normal(size=shell.dof_count) * shell.dof_scale
    field = basis.interpolate(dofs)
    x, y = basis.global_coordinates()
    D = shell.derivatives(dofs, x, y, order=2)
    assert np.allclose(np.moveaxis(np.asarray(field), 0, -1), D[(0, 0)], atol=1e-12)
    assert np.allclose(np.moveaxis(field.hess[:, 0, 1], 0, -1), D[(1, 1)], atol=1e-10)


def test_a_rest_shape_smooth_on_omega_only_is_differentiated_inside_omega():
    """Without ``derivatives`` the rest callable is differentiated by finite differences that are
    one-sided at the borders, so it is only called inside Omega: z = a1**1.5 (NaN for a1 < 0)
    is accepted, and a smooth shape keeps its derivatives to 1e-9 at every node."""
    import cosserat_fem as cf

    mesh = cf.rectangle((0, 1), (0, 1), nodes=(5, 5))
    seen = []

    def rest(a1, a2):
        seen.append((np.min(a1), np.max(a1), np.min(a2), np.max(a2)))
        return a1, a2, np.sin(a1) * np.cos(2 * a2)

    shell = cf.Shell(mesh, cf.Material(10.0, 0.1), rest=rest)
    lo = np.min(seen, axis=0)
    hi = np.max(seen, axis=0)
    assert lo[0] >= 0.0 and lo[2] >= 0.0 and hi[1] <= 1.0 and hi[3] <= 1.0
    d = shell.rest_dofs.reshape(-1, 4, 3)[:, :, 2]
    a1, a2 = shell.grid.nodes().T
    exact = [np.sin(a1) * np.cos(2 * a2), np.cos(a1) * np.cos(2 * a2), -2 * np.sin(a1) * np.sin(2 * a2)]
    exact.append(-2 * np.cos(a1) * np.sin(2 * a2))
    assert max(np.abs(d[:, k] - exact[k]).max() for k in range(4)) < 1e-9
    with np.errstate(invalid="raise"):
        cf.Shell(mesh, cf.Material(10.0, 0.1), rest=lambda a1, a2: (a1, a2, 0.3 * a1**1.5))
