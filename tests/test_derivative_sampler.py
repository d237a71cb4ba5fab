"""The derivative sampler (cosserat_fem/fem/sampler.py) gives Shell.derivatives' values at fixed
points: on samples laid out alike in every element (the chord bound's) by its products, on
irregular points by falling back to Shell.derivatives."""

import numpy as np

import cosserat_fem as cf
from cosserat_fem.contact import chordbound
from cosserat_fem.contact.proxy import Proxy

DERIVATIVES = ((0, 0), (1, 0), (0, 1), (2, 0), (1, 1), (0, 2), (3, 0), (2, 1), (1, 2), (0, 3))


def _shell_and_state(rng):
    mesh = cf.rectangle((0.0, 3.0), (0.0, 2.0), nodes=(7, 5))
    shell = cf.Shell(mesh, cf.Material(10.0, 1.0))
    x = shell.rest_dofs + 0.2 * rng.standard_normal(shell.dof_count)
    return shell, x


def test_samples_alike_in_every_element_match_the_derivatives(rng):
    shell, x = _shell_and_state(rng)
    local = np.array([1e-9, 0.25, 0.5, 0.75, 1 - 1e-9])
    a1 = (shell.grid.a1[:-1, None] + np.diff(shell.grid.a1)[:, None] * local).ravel()
    a2 = (shell.grid.a2[:-1, None] + np.diff(shell.grid.a2)[:, None] * local).ravel()
    A1, A2 = np.meshgrid(a1, a2, indexing="ij")
    sampler = shell.derivative_sampler(A1, A2, DERIVATIVES)
    assert sampler.fast
    got, want = sampler(x), shell.derivatives(x, A1, A2, order=3)
    for d in DERIVATIVES:
        assert got[d].shape == A1.shape + (3,)
        assert np.abs(got[d] - want[d]).max() <= 1e-12 * np.abs(want[d]).max(), d


def test_irregular_points_fall_back_to_the_derivatives(rng):
    shell, x = _shell_and_state(rng)
    A1, A2 = rng.uniform(0, 3, (40, 3)), rng.uniform(0, 2, (40, 3))
    sampler = shell.derivative_sampler(A1, A2, DERIVATIVES)
    assert not sampler.fast
    got, want = sampler(x), shell.derivatives(x, A1, A2, order=3)
    assert all(np.array_equal(got[d], want[d]) for d in DERIVATIVES)


def test_the_chord_bound_by_the_sampler_and_its_compiled_loop_equals_it_by_the_derivatives(rng):
    shell, x = _shell_and_state(rng)
    proxy = Proxy(shell, per_element=3)

    class Plain:  # the same shell without a sampler: chordbound evaluates shell.derivatives
        def derivatives(self, *args, **kwargs):
            return shell.derivatives(*args, **kwargs)

    want = chordbound.cell_bounds(Plain(), x, Proxy(shell, per_element=3))
    for _ in range(2):  # made at the first call, kept on the proxy for the second
        got = chordbound.cell_bounds(shell, x, proxy)
        assert np.abs(got - want).max() <= 1e-12 * want.max()
    assert proxy._chord_sampler[1].fast
    from cosserat_fem.fem import compiled

    # with numba, the bound above came from the compiled loop (contact/chordloops.py)
    assert (chordbound._loops() is not None) == (compiled.backend() == "numba")
