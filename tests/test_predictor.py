"""The first iterate of a time step (cosserat_fem.predictor)."""

import numpy as np
import pytest

from cosserat_fem.errors import SolverError
from cosserat_fem.predictor import Predictor


def test_the_extrapolation_is_exact_for_quadratic_motion_on_unequal_steps(rng):
    c0, c1, c2 = rng.normal(size=(3, 7))
    path = lambda t: c0 + c1 * t + c2 * t * t  # noqa: E731
    p = Predictor(history=((0.1, path(0.1)), (0.25, path(0.25))), kind="extrapolated")
    t, h = 0.3, 0.07  # a cut-back step after longer ones
    guess = p.guess(path(t), np.zeros(7), np.zeros(7), t, h)
    assert np.allclose(guess, path(t + h), rtol=0, atol=1e-13)


def test_newmarks_predictor_until_two_earlier_states_are_known(rng):
    x, v, a = rng.normal(size=(3, 5))
    p = Predictor(kind="extrapolated")
    assert np.allclose(p.guess(x, v, a, 0.0, 0.1), x + 0.1 * v + 0.5 * 0.1 * 0.1 * a, rtol=1e-14, atol=1e-15)


def test_the_predictor_that_came_closer_is_used_next(rng):
    """A ringing acceleration (sign flips every step, positions smooth): the extrapolation wins;
    a constant acceleration with no history of it in positions (a kick): Newmark's wins."""
    scale = np.ones(4)
    xs = [np.full(4, 0.01 * k * k) for k in range(4)]  # smooth positions, t = 0, 1, 2, 3
    p = Predictor(history=((0.0, xs[0]), (1.0, xs[1])))
    a_ringing = np.full(4, -5.0)
    p.guess(xs[2], np.full(4, 0.05), a_ringing, 2.0, 1.0)
    p.accept(2.0, xs[2], xs[3], scale)
    assert p.kind == "extrapolated"
    x4_kicked = xs[3] + 1.0 * np.full(4, 0.07) + 0.5 * np.full(4, 3.0)
    p.guess(xs[3], np.full(4, 0.07), np.full(4, 3.0), 3.0, 1.0)
    p.accept(3.0, xs[3], x4_kicked, scale)
    assert p.kind == "newmark"
    assert [t for t, _ in p.history] == [2.0, 3.0]


def test_a_bad_kind_is_refused():
    with pytest.raises(SolverError, match="predictor kind"):
        Predictor(kind="cubic")


def test_a_failed_extrapolation_falls_back_to_newmarks_guess(rng):
    x, v, a = rng.normal(size=(3, 6))
    p = Predictor(history=((0.0, x - 0.2), (0.1, x - 0.1)), kind="extrapolated")
    newmark = x + 0.1 * v + 0.5 * 0.1 * 0.1 * a
    assert not np.allclose(p.guess(x, v, a, 0.2, 0.1), newmark, rtol=1e-12, atol=0)
    assert np.allclose(p.fallback(), newmark, rtol=1e-14, atol=1e-15)
    assert p.fallback() is None  # once: Newmark's guess has no fallback
    p = Predictor(history=((0.0, x - 0.2), (0.1, x - 0.1)), kind="newmark")
    p.guess(x, v, a, 0.2, 0.1)
    assert p.fallback() is None
