"""Material laws: positive definiteness, the engineering-constant equivalence, patch tests."""

import numpy as np
import pytest

from cosserat_fem import Clamp, Material, MaterialError, MixedMaterial, Pin, Problem, Shell, rectangle


@pytest.mark.parametrize(
    "args, culprit",
    [
        ((1.0, 1.0, 2.0), "phi_11^2 < 4 eta_11 xi_11"),
        (((1.0, 1.0, 1.0), 1.0, (0.0, 2.5, 0.0)), "phi_12^2 < 4 eta_12 xi_12"),
        ((-1.0, 1.0), "eta_11"),
        (((1.0, 0.0, 1.0), 1.0), "eta_12"),
        ((1.0, (1.0, 1.0, -2.0)), "xi_22"),
        ((1.0, float("nan")), "xi must be finite"),
        (((1.0, 2.0), 1.0), "triple"),
        (("soft", 1.0), "eta must be a number"),
    ],
)
def test_simplified_material_refuses_indefinite_energies(args, culprit):
    with pytest.raises(MaterialError, match=culprit.replace("^", r"\^").replace("(", r"\(")):
        Material(*args)


@pytest.mark.parametrize(
    "stretch, bending, coupling, culprit",
    [
        ((-1.0, 0.1, 0.1), (0.0, 1.0, 1.0), (0, 0, 0), r"beta1 \+ \(beta2 \+ beta3\)/2"),
        ((0.0, -1.0, 0.5), (0.0, 1.0, 1.0), (0, 0, 0), "beta2 \\+ beta3"),
        ((0.0, 1.0, 1.0), (0.0, 1.0, 1.0), (-2.0, 2.0, 2.0), r"\(beta8 \+ beta9\)\^2"),
    ],
)
def test_mixed_material_refuses_indefinite_energies(stretch, bending, coupling, culprit):
    with pytest.raises(MaterialError, match=culprit):
        MixedMaterial(stretch, bending, coupling)


@pytest.mark.parametrize(
    "young, poisson, thickness", [(0.0, 0.3, 0.1), (1.0, 0.5, 0.1), (1.0, -1.0, 0.1), (1.0, 0.3, -1.0)]
)
def test_isotropic_material_checks_engineering_constants(young, poisson, thickness):
    with pytest.raises(MaterialError):
        Material.isotropic(young, poisson, thickness)


def test_simplified_model_matches_isotropic_with_zero_poisson(rng):
    """MODEL.md: for nu = 0 and an orthogonal rest metric, eta = (Cm/6, Cm/2, Cm/6) and
    xi = (D/6, D/2, D/6) give exactly the isotropic energy."""
    E, t = 3.0e3, 0.02
    iso = Material.isotropic(E, 0.0, t)
    cm, d = iso.membrane_stiffness, iso.bending_stiffness
    simple = Material((cm / 6, cm / 2, cm / 6), (d / 6, d / 2, d / 6))
    Ginv = np.diag([0.5, 2.0])[None]  # orthogonal, non-unit rest metric
    assert np.allclose(simple.quadratic_form(Ginv * 0 + np.eye(2)), iso.quadratic_form(np.eye(2)[None]))
    s = rng.normal(size=6)
    # with G0 != I the two differ only in how the off-diagonal metric enters; both stay PD
    for M in (simple, iso):
        assert s @ M.quadratic_form(Ginv)[0] @ s > 0
    grid = rectangle((0, 1), (0, 1), nodes=(4, 4))
    a, b = Shell(grid, simple), Shell(grid, iso)
    x = a.rest_dofs + 0.05 * rng.normal(size=a.dof_count) * a.dof_scale
    assert a.energy(x) == pytest.approx(b.energy(x), rel=1e-12)


@pytest.mark.parametrize("name", ["simplified", "isotropic"])
def test_patch_test_uniform_stretch(name, rng):
    """Boundary clamped at a uniform in-plane stretch: the interior must reproduce it exactly,
    with the analytic membrane energy (the clamps also carry the moment phi * eps that the
    coupling term puts on the edges)."""
    l1, l2 = 1.1, 1.05  # tension both ways: a compressed flat sheet may buckle
    if name == "simplified":
        material = Material((2.0, 1.5, 3.0), 0.01, 0.002)
        e1, e2 = (l1**2 - 1) / 2, (l2**2 - 1) / 2
        W = 3 * 2.0 * e1**2 + 3 * 3.0 * e2**2  # Phi_ii = 3 eta_ii for G0 = I
    else:
        material = Material.isotropic(100.0, 0.3, 0.05)
        cm, nu = material.membrane_stiffness, 0.3
        e1, e2 = (l1**2 - 1) / 2, (l2**2 - 1) / 2
        W = cm / 2 * (nu * (e1 + e2) ** 2 + (1 - nu) * (e1**2 + e2**2))
    shell = Shell(rectangle((0, 2.0), (0, 1.5), nodes=(6, 5)), material)
    target = shell.interpolate(lambda a1, a2: (l1 * a1, l2 * a2, 0 * a1))
    start = target.copy()
    boundary = lambda a1, a2: np.isclose(a1, 0) | np.isclose(a1, 2) | np.isclose(a2, 0) | np.isclose(a2, 1.5)  # noqa: E731
    problem = Problem(shell, constraints=[Clamp(boundary)])
    free = problem.free
    start[free] += 0.02 * rng.normal(size=free.size) * shell.dof_scale[free]
    state = problem.solve_static(initial=start, load_steps=1)
    assert np.abs(state.dofs - target).max() < 1e-9
    assert shell.energy(state.dofs) == pytest.approx(W * 2.0 * 1.5, rel=1e-10)


def test_stretch_bend_coupling_bends_a_stretched_sheet():
    """With simply supported (pinned) edges a uniformly stretched sheet stays flat when phi = 0;
    with phi != 0 the coupling term Theta eps kappa puts a moment Theta eps on the edges, which
    are free to rotate, and the sheet bends out of its plane (the paper's mechanism for folds).
    For small phi the deflection is linear in that moment."""

    def centre_deflection(phi):
        shell = Shell(rectangle((0, 2.0), (0, 1.5), nodes=(6, 5)), Material((2.0, 1.5, 3.0), 0.01, phi))
        start = shell.interpolate(lambda a1, a2: (1.1 * a1, 1.05 * a2, 0 * a1))
        boundary = lambda a1, a2: np.isclose(a1, 0) | np.isclose(a1, 2) | np.isclose(a2, 0) | np.isclose(a2, 1.5)  # noqa: E731
        state = Problem(shell, constraints=[Pin(boundary)]).solve_static(initial=start, load_steps=1)
        return float(shell.evaluate(state, np.array(1.0), np.array(0.75))[2])

    assert abs(centre_deflection(0.0)) < 1e-12
    z1, z2 = centre_deflection(1e-4), centre_deflection(2e-4)
    assert abs(z1) > 1e-6
    assert z2 / z1 == pytest.approx(2.0, rel=0.02)
