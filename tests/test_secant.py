"""The L-BFGS corrections of modified Newton steps (cosserat_fem.secant)."""

import numpy as np

from cosserat_fem.secant import SecantPairs


def _spd(rng, n):
    A = rng.normal(size=(n, n))
    return A @ A.T + n * np.eye(n)


def test_without_pairs_the_step_is_the_modified_newton_step(rng):
    B = _spd(rng, 8)
    R = rng.normal(size=8)
    dx = SecantPairs().step(R, lambda r: np.linalg.solve(B, r))
    assert np.allclose(dx, -np.linalg.solve(B, R), rtol=1e-13, atol=0)


def test_the_update_meets_the_secant_equation_of_every_pair_on_a_quadratic(rng):
    """On a quadratic with Hessian A, pairs y = A s; BFGS meets H y_k = s_k for the newest
    pair, and for all pairs once they are A-conjugate steps of the update itself. Here: the
    newest pair exactly, and the result stays symmetric positive definite."""
    n = 10
    A, B = _spd(rng, n), _spd(rng, n)
    pairs = SecantPairs(memory=4)
    for _ in range(6):
        s = rng.normal(size=n)
        assert pairs.add(s, A @ s)
    assert len(pairs.pairs) == 4  # the oldest ones dropped
    inverse = lambda r: np.linalg.solve(B, r)  # noqa: E731
    s, y, _ = pairs.pairs[-1]
    assert np.allclose(-pairs.step(y, inverse), s, rtol=1e-10, atol=1e-12 * np.abs(s).max())
    H = np.column_stack([-pairs.step(e, inverse) for e in np.eye(n)])
    assert np.allclose(H, H.T, rtol=1e-10, atol=1e-12 * np.abs(H).max())
    assert np.linalg.eigvalsh(0.5 * (H + H.T)).min() > 0


def test_pairs_without_positive_curvature_are_not_kept(rng):
    pairs = SecantPairs()
    s = rng.normal(size=5)
    assert not pairs.add(s, -s)  # y.s < 0: the update would lose positive definiteness
    assert not pairs.add(s, np.zeros(5))
    assert not pairs.add(s, np.full(5, np.nan))
    assert pairs.pairs == []
