import os

import numpy as np
import pytest

os.environ.setdefault("VTK_DEFAULT_OPENGL_WINDOW", "vtkEGLRenderWindow")


def fitted_rate(h, err):
    """Slope of log(err) against log(h), least squares over all refinements."""
    h = np.asarray(h, dtype=float)
    err = np.asarray(err, dtype=float)
    return float(np.polyfit(np.log(h), np.log(err), 1)[0])


@pytest.fixture
def rng():
    return np.random.default_rng(20261212)


def clamped_sheet(nodes=(4, 3), damping=0.0):
    """A 1 x 0.6 sheet clamped along a1 = 0: (shell, problem), the tests' linear oscillator."""
    from cosserat_fem import Clamp, Material, Problem, Shell, rectangle

    shell = Shell(rectangle((0, 1.0), (0, 0.6), nodes=nodes), Material(1.0, 0.01, 0.001), mass=1.0, damping=damping)
    return shell, Problem(shell, constraints=[Clamp(lambda a1, a2: np.isclose(a1, 0.0))])


def lowest_mode(shell, problem):
    """(omega, phi, M): the lowest vibration mode at rest, phi M-normalised on the free dofs, and
    the mass matrix there (dense)."""
    import scipy.linalg as sla

    free = problem.free
    K = shell.hessian(shell.rest_dofs).toarray()[np.ix_(free, free)]
    M = shell.mass_matrix().toarray()[np.ix_(free, free)]
    w2, phi = sla.eigh(K, M, subset_by_index=[0, 0])
    return np.sqrt(w2[0]), phi[:, 0], M


def mode_start(shell, problem, amplitude=1e-6):
    """(omega, phi, M, x0): the lowest mode and the rest state displaced along it by
    ``amplitude`` (its largest dof), a small vibration u(t) = u0 cos(omega t)."""
    omega, mode, M = lowest_mode(shell, problem)
    x0 = shell.rest_dofs.copy()
    x0[problem.free] += amplitude * mode / np.abs(mode).max()
    return omega, mode, M, x0


def oscillator_error(shell, problem, x0, omega, T, dt, integrator, every=None, amplitude=1e-6):
    """The largest dof error at t = T of the small vibration from x0 against u0 cos(omega t), over
    ``amplitude``: fixed steps dt (landing on outputs every ``every``, default T), tolerance 1e-13."""
    last = list(
        problem.simulate(T, dt, initial=x0, integrator=integrator, tolerance=1e-13, adaptive=False, every=every or T)
    )[-1]
    exact = shell.rest_dofs + (x0 - shell.rest_dofs) * np.cos(omega * last.t)
    return np.abs(last.dofs - exact)[problem.free].max() / amplitude
