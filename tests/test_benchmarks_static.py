"""Published static benchmarks: Kirchhoff plates and the roll-up of a cantilever strip."""

import numpy as np
import pytest
from conftest import fitted_rate

from cosserat_fem import Clamp, Material, Pin, Problem, Shell, SurfaceLoad, rectangle
from cosserat_fem.examples import RollUp

# Timoshenko & Woinowsky-Krieger, Theory of Plates and Shells (1959), tables 8 and 35: centre
# deflection of a uniformly loaded square plate, w = alpha q a^4 / D.
TIMOSHENKO_SS, TIMOSHENKO_CLAMPED = 0.00406, 0.00126
# More digits for the rate fits: the clamped value 0.00126532 (Taylor & Govindjee 2004, "Solution
# of clamped rectangular plate problems"); the simply supported one from Navier's series below.
CLAMPED_PRECISE = 0.00126532


def navier_simply_supported(terms=400):
    """Navier's double series for the centre deflection coefficient of a square plate."""
    m = np.arange(1, 2 * terms, 2)
    M, N = np.meshgrid(m, m, indexing="ij")
    signs = np.sin(M * np.pi / 2) * np.sin(N * np.pi / 2)
    return float(16 / np.pi**6 * np.sum(signs / (M * N * (M**2 + N**2) ** 2)))


def plate_coefficient(n, support):
    E, nu, t, a, q = 1.0e4, 0.3, 0.01, 1.0, 1e-6  # q tiny: the linear (Kirchhoff) regime
    material = Material.isotropic(E, nu, t)
    shell = Shell(rectangle((0, a), (0, a), nodes=(n, n)), material)
    edge = lambda a1, a2: np.isclose(a1, 0) | np.isclose(a1, a) | np.isclose(a2, 0) | np.isclose(a2, a)  # noqa: E731
    constraint = Pin(edge) if support == "simply supported" else Clamp(edge)
    state = Problem(shell, constraints=[constraint], loads=[SurfaceLoad((0, 0, -q))]).solve_static(load_steps=1)
    w = -shell.evaluate(state, np.array(a / 2), np.array(a / 2))[2]
    return w * material.bending_stiffness / (q * a**4)


@pytest.mark.parametrize(
    "support, published, precise",
    [
        ("simply supported", TIMOSHENKO_SS, navier_simply_supported()),
        ("clamped", TIMOSHENKO_CLAMPED, CLAMPED_PRECISE),
    ],
)
def test_kirchhoff_square_plate(support, published, precise):
    ns = [5, 9, 17]
    alphas = np.array([plate_coefficient(n, support) for n in ns])
    assert abs(alphas[-1] - published) / published < 0.01
    errors = np.abs(alphas - precise)
    rate = fitted_rate(1.0 / (np.array(ns) - 1), errors)
    assert rate > 1.8, f"{support}: fitted rate {rate:.2f}, errors {errors}"


def test_navier_series_value():
    assert navier_simply_supported() == pytest.approx(0.00406235, rel=1e-5)


@pytest.mark.parametrize("k", [0.25, 0.5, 0.75, 1.0])
def test_roll_up_of_a_cantilever_strip(k):
    """A clamped strip under an end moment M = k 2 pi E I / L rolls into an arc of angle
    2 pi k (closed form of the elastica); at k = 1 it closes into a full circle."""
    example = RollUp(k, nodes=(13, 3))
    state = example.solve()
    error = np.hypot(*(example.tip(state) - example.exact_tip()))
    assert error < 0.005 * example.length
    # the strip does not stretch: the arc length of the centre line stays L
    a1 = np.linspace(0, example.length, 200)
    r = example.shell.evaluate(state, a1, np.full_like(a1, 0.5))
    length = np.sum(np.linalg.norm(np.diff(r, axis=0), axis=1))
    assert length == pytest.approx(example.length, rel=1e-3)
    if k == 1.0:  # the circle is a saddle of the potential (why RollUp.solve takes saddles=True)
        problem = example.problem
        _, g, K = example.shell.assemble(state.dofs)
        R = g - problem.load_terms(state.dofs)[0]
        R[problem.fixed] = 0.0
        _, negative = problem.reduced_solve(K + problem.load_terms(state.dofs)[1], -R)
        if negative is not None:  # the solver reports the inertia (PARDISO)
            assert negative >= 1


def test_a_load_below_the_round_off_floor_is_still_solved():
    """The clamped plate with the load scaled down 1e-9: its deflection scales with it (the
    linear regime). Newton's round-off floor (16 eps x size x the largest scaled stiffness) lies
    above such a load, and the solver used to return the unloaded start as converged."""
    E, nu, t, a = 1.0e4, 0.3, 0.01, 1.0
    material = Material.isotropic(E, nu, t)
    shell = Shell(rectangle((0, a), (0, a), nodes=(7, 7)), material)
    edge = lambda a1, a2: np.isclose(a1, 0) | np.isclose(a1, a) | np.isclose(a2, 0) | np.isclose(a2, a)  # noqa: E731
    w = {}
    for q in (1e-6, 1e-15):
        problem = Problem(shell, constraints=[Clamp(edge)], loads=[SurfaceLoad((0, 0, -q))])
        state = problem.solve_static(load_steps=1)
        w[q] = -shell.evaluate(state, np.array(a / 2), np.array(a / 2))[2] / q
        assert state.record.iterations >= 1
    assert w[1e-15] == pytest.approx(w[1e-6], rel=1e-6)
