"""Static solves with the conservative FD variant: the clamped square plate.

Reference: Kirchhoff plate, clamped square of side a under uniform load q, centre deflection
w = alpha q a^4 / D with alpha = 0.00126 (Timoshenko & Woinowsky-Krieger, Table 35; the series
solution gives 0.0012653), independent of nu.

Grid: the FD clamp holds the edge row and the row inside it, so it acts midway between them;
the grid therefore extends half a spacing beyond the plate, a1, a2 in [-h/2, a + h/2] with
h = a / (n - 2). The nodes outside the plate still carry (trapezoidal) energy with one-sided
stencils, which stiffens the edge by O(h): the expected order is 1.
"""

import numpy as np
import pytest
from test_fd_surfaces import slope

import cosserat_fem as cf
from cosserat_fem.fd import FDShell

YOUNG, POISSON, THICKNESS, SIDE = 1.0e4, 0.3, 0.01, 1.0
ALPHA = 0.0012653
MATERIAL = cf.Material.isotropic(YOUNG, POISSON, THICKNESS)
D = MATERIAL.bending_stiffness


def clamped_plate(n, load, **solve):
    """Centre deflection (positive down) of the plate on an n x n grid under load q [F/L^2]."""
    h = SIDE / (n - 2)
    lo, hi = -h / 2, SIDE + h / 2
    shell = FDShell(cf.rectangle((lo, hi), (lo, hi), nodes=(n, n)), MATERIAL, variant="conservative")
    edge = lambda a1, a2: np.isclose(a1, lo) | np.isclose(a1, hi) | np.isclose(a2, lo) | np.isclose(a2, hi)  # noqa: E731
    problem = cf.Problem(shell, constraints=[cf.Clamp(edge)], loads=[cf.SurfaceLoad((0.0, 0.0, -load))])
    state = problem.solve_static(**solve)
    assert state.record.converged
    return -float(shell.evaluate(state, np.array(SIDE / 2), np.array(SIDE / 2))[2])


def test_clamped_plate_converges_to_kirchhoff():
    q = 1e-3 * THICKNESS * D / (ALPHA * SIDE**4)  # w / thickness = 1e-3: linear
    sizes = (11, 21, 41, 81)
    coeff = np.array([clamped_plate(n, q, load_steps=1) * D / (q * SIDE**4) for n in sizes])
    err = np.abs(coeff / ALPHA - 1)
    assert err[2] < 0.05, coeff  # 41 x 41 nodes: within 5 %
    assert np.all(np.diff(err) < 0) and np.all(coeff < ALPHA)  # monotone, from the stiff side
    rate = slope(SIDE / (np.array(sizes) - 2), err)
    assert 0.9 <= rate <= 1.6, (rate, err)


@pytest.mark.parametrize("tangent", ["gauss-newton", "projected"])
def test_other_tangents_reach_the_same_state(tangent):
    q = 1e-3 * THICKNESS * D / (ALPHA * SIDE**4)
    exact = clamped_plate(11, q, load_steps=1)
    assert clamped_plate(11, q, load_steps=1, tangent=tangent) == pytest.approx(exact, rel=1e-6)


def test_large_deflection_agrees_with_the_finite_elements():
    # w ~ thickness: membrane stiffening lowers the coefficient by ~25 %; the FE solution (8 x 8
    # bicubic elements, an independent code path) is the reference
    q = 1.0 * THICKNESS * D / (ALPHA * SIDE**4)
    fem = cf.Shell(cf.rectangle(nodes=(9, 9)), MATERIAL)
    edge = lambda a1, a2: np.isclose(a1, 0) | np.isclose(a1, 1) | np.isclose(a2, 0) | np.isclose(a2, 1)  # noqa: E731
    state = cf.Problem(fem, constraints=[cf.Clamp(edge)], loads=[cf.SurfaceLoad((0.0, 0.0, -q))]).solve_static()
    w_fem = -float(fem.evaluate(state, np.array(0.5), np.array(0.5))[2])
    assert w_fem < 0.85 * ALPHA * q / D  # the case is really nonlinear
    w21, w41 = clamped_plate(21, q), clamped_plate(41, q)
    assert abs(w41 / w_fem - 1) < 0.05
    assert abs(w41 / w_fem - 1) < abs(w21 / w_fem - 1)
