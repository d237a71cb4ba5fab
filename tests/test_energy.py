"""Energy, exact gradient and exact Hessian of the Hermite shell, against finite differences."""

import numpy as np
import pytest

from cosserat_fem import Material, Shell, grid, rectangle
from cosserat_fem.strain import strain_jacobian, strain_second_variation, strains

MATERIALS = {
    "simplified": Material((1.0, 2.0, 1.5), (0.1, 0.2, 0.15), (0.05, 0.1, 0.08)),
    "mixed": Material.isotropic(100.0, 0.3, 0.05),
}


def cylinder_patch(a1, a2):
    return np.cos(a1), np.sin(a1), a2 + 0.1 * a1 * a2


def _random_state(shell, rng, amplitude=0.05):
    return shell.rest_dofs + amplitude * rng.normal(size=shell.dof_count) * shell.dof_scale


def test_strain_kernel_derivatives(rng):
    q = rng.normal(size=(7, 5, 3))
    G0, B0 = rng.normal(size=(7, 3)), rng.normal(size=(7, 3))
    s, ds = strain_jacobian(q, G0, B0)
    assert np.allclose(s, strains(q, G0, B0))
    h = 1e-6
    sigma = rng.normal(size=(7, 6))
    H = strain_second_variation(q, sigma)
    for v in range(15):
        dq = np.zeros((7, 15))
        dq[:, v] = h
        dq = dq.reshape(7, 5, 3)
        fd = (strains(q + dq, G0, B0) - strains(q - dq, G0, B0)) / (2 * h)
        assert np.allclose(fd, ds[:, :, v], atol=1e-7)
        fd2 = (
            np.einsum("nm,nmi->ni", sigma, strain_jacobian(q + dq, G0, B0)[1])
            - np.einsum("nm,nmi->ni", sigma, strain_jacobian(q - dq, G0, B0)[1])
        ) / (2 * h)
        assert np.allclose(fd2, H[:, :, v], atol=1e-6)


@pytest.mark.parametrize("name", sorted(MATERIALS))
@pytest.mark.parametrize(
    "mesh",
    [rectangle((0.0, 1.2), (0.0, 1.0), nodes=(4, 3)), grid([0.0, 0.3, 0.5, 1.2], [0.0, 0.4, 1.0])],
    ids=["uniform", "graded"],
)
def test_gradient_and_hessian_match_finite_differences(name, mesh, rng):
    shell = Shell(mesh, MATERIALS[name], rest=cylinder_patch)
    x = _random_state(shell, rng)
    E, g, K = shell.assemble(x)
    assert E == pytest.approx(shell.energy(x), rel=1e-12)
    h = 1e-6
    for _ in range(3):
        d = rng.normal(size=x.size) * shell.dof_scale
        fd = (shell.energy(x + h * d) - shell.energy(x - h * d)) / (2 * h)
        assert fd == pytest.approx(g @ d, rel=1e-7, abs=1e-9 * abs(E))
        fd_g = (shell.gradient(x + h * d) - shell.gradient(x - h * d)) / (2 * h)
        Kd = K @ d
        assert np.abs(fd_g - Kd).max() <= 1e-6 * np.abs(Kd).max()
    assert abs(K - K.T).max() <= 1e-12 * abs(K).max()


def test_tangent_kinds(rng):
    shell = Shell(rectangle((0, 1), (0, 1), nodes=(4, 4)), MATERIALS["simplified"], rest=cylinder_patch)
    x = _random_state(shell, rng, 0.1)
    exact = shell.hessian(x, "exact").toarray()
    gn = shell.hessian(x, "gauss-newton").toarray()
    proj = shell.hessian(x, "projected").toarray()
    scale = np.abs(exact).max()
    assert np.linalg.eigvalsh(gn).min() >= -1e-10 * scale
    assert np.linalg.eigvalsh(proj).min() >= -1e-10 * scale
    assert np.linalg.eigvalsh(exact).min() < -1e-6 * scale  # a strained random state is not convex
    # at rest the stresses vanish and all three tangents coincide
    r = shell.rest_dofs
    assert np.allclose(
        shell.hessian(r, "exact").toarray(), shell.hessian(r, "gauss-newton").toarray(), atol=1e-10 * scale
    )
    assert np.allclose(
        shell.hessian(r, "projected").toarray(), shell.hessian(r, "gauss-newton").toarray(), atol=1e-8 * scale
    )


def _rotation(rng):
    Q, _ = np.linalg.qr(rng.normal(size=(3, 3)))
    return Q * np.sign(np.linalg.det(Q))


@pytest.mark.parametrize("name", sorted(MATERIALS))
def test_rigid_motions_store_no_energy(name, rng):
    shell = Shell(rectangle((0, 1.0), (0, 0.8), nodes=(5, 4)), MATERIALS[name], rest=cylinder_patch)
    rest = shell.rest_dofs
    stiffness = np.abs(shell.hessian(rest).diagonal()).max()
    E, g, _ = shell.assemble(rest, kind=None)
    assert abs(E) < 1e-26 * stiffness  # strains at round-off: E ~ stiffness * 1e-32
    assert np.abs(g).max() < 1e-13 * stiffness
    R = _rotation(rng)
    moved = (rest.reshape(-1, 4, 3) @ R.T).copy()
    moved[:, 0] += rng.normal(size=3)  # translation acts on the values, not the derivatives
    moved = moved.ravel()
    E, g, _ = shell.assemble(moved, kind=None)
    assert abs(E) < 1e-24 * stiffness
    assert np.abs(g).max() < 1e-11 * stiffness


def test_energy_is_frame_invariant_for_deformed_states(rng):
    shell = Shell(rectangle((0, 1.0), (0, 1.0), nodes=(4, 4)), MATERIALS["mixed"], rest=cylinder_patch)
    x = _random_state(shell, rng, 0.1)
    R = _rotation(rng)
    y = (x.reshape(-1, 4, 3) @ R.T).ravel()
    assert shell.energy(y) == pytest.approx(shell.energy(x), rel=1e-12)
    # forces rotate with the body
    g = shell.gradient(x).reshape(-1, 4, 3)
    assert np.allclose(shell.gradient(y).reshape(-1, 4, 3), g @ R.T, atol=1e-10 * np.abs(g).max())


def test_energy_density_integrates_to_the_energy(rng):
    shell = Shell(rectangle((0, 1.0), (0, 1.0), nodes=(3, 3)), MATERIALS["simplified"], rest=cylinder_patch)
    x = _random_state(shell, rng, 0.05)
    a1, a2, w = shell.surface_quadrature()
    assert w.sum() == pytest.approx(shell.rest_area())
    assert shell.energy_density(x, a1, a2) @ w == pytest.approx(shell.energy(x), rel=1e-10)
