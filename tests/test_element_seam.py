"""The element seam: the Hermite rectangles given to the element-agnostic TableKernel (which
the triangles use) give the same energy, gradient and tangents as the rectangles' own kernel."""

import numpy as np
import pytest

import cosserat_fem as cf
from cosserat_fem.fem.hermitetables import hermite_tables
from cosserat_fem.fem.tablekernel import TableKernel


def cylinder_patch(a1, a2):
    return np.cos(a1), np.sin(a1), a2 + 0.1 * a1 * a2


@pytest.mark.parametrize("kind", ["exact", "gauss-newton", "projected"])
def test_table_kernel_reproduces_the_rectangles(kind, rng):
    material = cf.Material.isotropic(100.0, 0.3, 0.05)
    shell = cf.Shell(cf.grid([0.0, 0.3, 0.5, 1.2], [0.0, 0.4, 1.0]), material, rest=cylinder_patch)
    generic = TableKernel(hermite_tables(shell), material, shell.rest_dofs)
    assert generic.rest_area == pytest.approx(shell.rest_area(), rel=1e-13)
    x = shell.rest_dofs + 0.05 * rng.normal(size=shell.dof_count) * shell.dof_scale
    E, g, K = shell.assemble(x, kind=kind)
    E2, g2, K2 = generic.assemble(x, kind=kind)
    assert E2 == pytest.approx(E, rel=1e-12)
    assert np.abs(g2 - g).max() < 1e-12 * np.abs(g).max()
    assert abs(K2 - K).max() < 1e-11 * abs(K).max()
    M = shell.mass_matrix()
    assert (
        abs(generic.weighted_mass(np.full(generic.dA0.size, 1.0 / shell.rest_area())) - M).max() < 1e-13 * abs(M).max()
    )
