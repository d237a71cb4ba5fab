"""The orthotropic fabric at any weave angle: isotropic limit, 90 deg swap, cylindrical bending
at any angle, frame invariance, and exact gradient and Hessian on the FEM and FD shells."""

import numpy as np
import pytest

from cosserat_fem import EdgeMoment, Material, MaterialError, Pin, Problem, Shell, rectangle
from cosserat_fem.fd import FDShell
from cosserat_fem.orthotropic import OrthotropicMaterial

FABRIC = dict(membrane=(900.0, 400.0, 60.0), bending=(2.0e-5, 0.9e-5, 1.1e-5), membrane_coupling=150.0)


def _spd(rng, n):
    A = rng.normal(size=(n, 2, 2))
    return A @ np.swapaxes(A, 1, 2) + 0.3 * np.eye(2)


def curved_rest(a1, a2):
    return a1 + 0.1 * a2**2, a2 + 0.05 * a1 * a2, 0.3 * a1**2 - 0.2 * a1 * a2 + 0.1 * a2**2


@pytest.mark.parametrize("angle", [0.0, 17.0, 45.0, 90.0, 133.0])
def test_isotropic_fabric_is_the_isotropic_shell_at_every_angle(angle, rng):
    """C_w = C_f = Cm, C_s = Cm / 2, B_w = B_f = B_bias = D is Material.isotropic(E, 0, t), for
    any rest metric (MODEL.md's beta constants), whatever the angle."""
    E, t = 3.0e3, 0.02
    iso = Material.isotropic(E, 0.0, t)
    cm, d = iso.membrane_stiffness, iso.bending_stiffness
    fab = OrthotropicMaterial((cm, cm, cm / 2), (d, d, d), angle=angle)
    G = _spd(rng, 5)
    assert np.allclose(fab.quadratic_form(G), iso.quadratic_form(G), rtol=1e-13, atol=1e-13 * cm)


def test_rotating_the_weave_by_90_deg_swaps_warp_and_weft(rng):
    a = OrthotropicMaterial(**FABRIC, angle=90.0)
    b = OrthotropicMaterial((400.0, 900.0, 60.0), (0.9e-5, 2.0e-5, 1.1e-5), membrane_coupling=150.0)
    G = _spd(rng, 6)
    Qa, Qb = a.quadratic_form(G), b.quadratic_form(G)
    assert np.abs(Qa - Qb).max() <= 1e-14 * np.abs(Qb).max()
    shell_a = Shell(rectangle((0, 1.0), (0, 0.8), nodes=(4, 4)), a, rest=curved_rest)
    shell_b = Shell(rectangle((0, 1.0), (0, 0.8), nodes=(4, 4)), b, rest=curved_rest)
    x = shell_a.rest_dofs + 0.05 * rng.normal(size=shell_a.dof_count) * shell_a.dof_scale
    assert shell_a.energy(x) == pytest.approx(shell_b.energy(x), rel=1e-13)
    # and a weave at 180 deg is the weave at 0
    c = OrthotropicMaterial(**FABRIC, angle=180.0)
    assert np.allclose(c.quadratic_form(G), OrthotropicMaterial(**FABRIC).quadratic_form(G), rtol=1e-13)


@pytest.mark.parametrize("angle, alpha", [(0.0, 0.0), (30.0, 0.0), (45.0, 10.0), (-60.0, 75.0), (90.0, 20.0)])
def test_cylindrical_bend_at_any_angle_stores_half_B_alpha_k2(angle, alpha):
    """At G0 = I, curvature k along the direction at ``alpha`` from a1 (k_ij = k u_i u_j) with the
    weave at ``angle`` stores 1/2 B(alpha - angle) k^2, the closed form of the module docstring."""
    fab = OrthotropicMaterial(**FABRIC, angle=angle)
    u = np.array([np.cos(np.radians(alpha)), np.sin(np.radians(alpha))])
    k = 7.0
    s = np.zeros(6)
    s[3:] = k * np.array([u[0] * u[0], u[0] * u[1], u[1] * u[1]])
    W = s @ fab.quadratic_form(np.eye(2)[None])[0] @ s
    assert W == pytest.approx(0.5 * fab.bending_rigidity(alpha - angle) * k * k, rel=1e-13)
    bw, bf, bb = FABRIC["bending"]
    assert fab.bending_rigidity(0.0) == pytest.approx(bw)
    assert fab.bending_rigidity(90.0) == pytest.approx(bf)
    assert fab.bending_rigidity(45.0) == pytest.approx(bb)


@pytest.mark.parametrize("angle", [0.0, 30.0, 45.0, 90.0])
def test_bias_cut_strip_bent_into_a_cylinder(angle):
    """A strip along a1 with its weave at ``angle``, bent into a cylinder of radius R about the a2
    axis: the shell's energy converges to 1/2 B(angle) / R^2 times its area (the interpolated
    cylinder is not exactly isometric, so a small membrane energy vanishes with refinement)."""
    L, b, R = 0.2, 0.05, 0.1
    fab = OrthotropicMaterial(**FABRIC, angle=angle)
    exact = 0.5 * fab.bending_rigidity(angle) / R**2 * L * b

    def cylinder(a1, a2):
        return R * np.sin(a1 / R), a2, R * (1.0 - np.cos(a1 / R))

    errors = []
    for n in (5, 9, 17):
        shell = Shell(rectangle((0, L), (0, b), nodes=(n, 3)), fab)
        errors.append(abs(shell.energy(shell.interpolate(cylinder)) / exact - 1.0))
    assert errors[-1] < 2e-3
    assert errors[2] < errors[1] < errors[0]


def _rotation(rng):
    Q, _ = np.linalg.qr(rng.normal(size=(3, 3)))
    return Q * np.sign(np.linalg.det(Q))


def test_energy_is_frame_invariant(rng):
    shell = Shell(
        rectangle((0, 1.0), (0, 0.8), nodes=(4, 4)), OrthotropicMaterial(**FABRIC, angle=30.0), rest=curved_rest
    )
    x = shell.rest_dofs + 0.1 * rng.normal(size=shell.dof_count) * shell.dof_scale
    R = _rotation(rng)
    y = (x.reshape(-1, 4, 3) @ R.T).copy()
    y[:, 0] += rng.normal(size=3)
    y = y.ravel()
    assert shell.energy(y) == pytest.approx(shell.energy(x), rel=1e-12)
    g = shell.gradient(x).reshape(-1, 4, 3)
    assert np.allclose(shell.gradient(y).reshape(-1, 4, 3), g @ R.T, atol=1e-10 * np.abs(g).max())
    rest = shell.rest_dofs
    assert shell.energy(rest) < 1e-20 * np.abs(shell.hessian(rest).diagonal()).max()


def test_gradient_and_hessian_match_finite_differences_fem(rng):
    shell = Shell(
        rectangle((0, 1.0), (0, 0.8), nodes=(4, 3)), OrthotropicMaterial(**FABRIC, angle=30.0), rest=curved_rest
    )
    x = shell.rest_dofs + 0.05 * rng.normal(size=shell.dof_count) * shell.dof_scale
    E, g, K = shell.assemble(x)
    h = 1e-6
    for _ in range(3):
        d = rng.normal(size=x.size) * shell.dof_scale
        fd = (shell.energy(x + h * d) - shell.energy(x - h * d)) / (2 * h)
        assert fd == pytest.approx(g @ d, rel=1e-7, abs=1e-9 * abs(E))
        fd_g = (shell.gradient(x + h * d) - shell.gradient(x - h * d)) / (2 * h)
        Kd = K @ d
        assert np.abs(fd_g - Kd).max() <= 1e-6 * np.abs(Kd).max()
    assert abs(K - K.T).max() <= 1e-12 * abs(K).max()


def test_gradient_and_hessian_match_finite_differences_fd(rng):
    shell = FDShell(
        rectangle((0, 1.0), (0, 1.2), nodes=(6, 7)),
        OrthotropicMaterial(**FABRIC, angle=-25.0),
        rest=curved_rest,
        variant="conservative",
    )
    x = shell.rest_dofs + 0.05 * rng.normal(size=shell.dof_count)
    g, K = shell.gradient(x), shell.hessian(x)
    for _ in range(3):
        d = rng.normal(size=shell.dof_count)
        h = 1e-6
        fd = (shell.energy(x + h * d) - shell.energy(x - h * d)) / (2 * h)
        assert abs(fd - g @ d) <= 1e-6 * (abs(g @ d) + np.abs(g).max())
        fd_g = (shell.gradient(x + h * d) - shell.gradient(x - h * d)) / (2 * h)
        Kd = K @ d
        assert np.abs(fd_g - Kd).max() <= 1e-6 * np.abs(Kd).max()


@pytest.mark.parametrize(
    "kwargs, culprit",
    [
        (dict(membrane=(1.0, -1.0, 1.0), bending=(1.0, 1.0, 1.0)), "membrane: weft"),
        (dict(membrane=(1.0, 1.0, 1.0), bending=(1.0, 1.0, float("nan"))), "bending: bias"),
        (dict(membrane=(1.0, 1.0), bending=(1.0, 1.0, 1.0)), "three numbers"),
        (dict(membrane=(1.0, 1.0, 1.0), bending=(1.0, 1.0, 0.4)), "bias bending rigidity"),
        (dict(membrane=(1.0, 4.0, 1.0), bending=(1.0, 1.0, 1.0), membrane_coupling=2.0), "membrane_coupling"),
        (dict(membrane=(1.0, 1.0, 1.0), bending=(1.0, 1.0, 1.0), angle=float("inf")), "angle"),
    ],
)
def test_bad_constants_are_refused(kwargs, culprit):
    with pytest.raises(MaterialError, match=culprit):
        OrthotropicMaterial(**kwargs)


@pytest.mark.parametrize("angle", [0.0, 90.0])
def test_simplified_constants_give_the_same_energy(angle, rng):
    """On an orthonormal rest parametrisation, a weave along a1 (or a2) is the paper's simplified
    model with eta = (C_w/6, C_s, C_f/6), xi = (B_w/6, D_t, B_f/6) (docs/fabrics.md)."""
    fab = OrthotropicMaterial(FABRIC["membrane"], FABRIC["bending"], angle=angle)
    eta, xi = fab.simplified_constants()
    simple = Material(eta, xi)
    G = np.diag([1.0, 1.0])[None]
    assert np.allclose(simple.quadratic_form(G), fab.quadratic_form(G), rtol=1e-14, atol=1e-14 * 900)
    with pytest.raises(MaterialError, match="no bias"):
        fab.rotated(30.0).simplified_constants()
    with pytest.raises(MaterialError, match="coupling"):
        OrthotropicMaterial(**FABRIC).simplified_constants()


@pytest.mark.parametrize("angle", [0.0, 30.0, 45.0, 90.0, -60.0])
def test_bias_cut_strip_under_end_moments_bends_and_twists_as_predicted(angle):
    """A free strip (L x b along a1, its warp at ``angle``) under equal and opposite end moments
    M per width: the exact (linear) state is uniform, with M_11 = M and M_22 = M_12 = 0, so its
    curvatures are the compliance of the rotated weave. In the weave frame k_ww = M_ww / B_w,
    k_ff = M_ff / B_f, k_wf = M_wf / (2 D_t), with M_ww = M c^2, M_ff = M s^2, M_wf = -M c s:

        k_11 = M (c^4 / B_w + s^4 / B_f + c^2 s^2 / D_t)
        k_22 = M c^2 s^2 (1 / B_w + 1 / B_f - 1 / D_t)
        k_12 = M c s (c^2 / B_w - s^2 / B_f - (c^2 - s^2) / (2 D_t))

    (a bias strip twists and curls across). Quadratic displacements are exact on cubic Hermite
    elements; M is small enough that b^2 k sqrt(C / D) < 0.01 (no stretching of the anticlastic
    shape), so the FEM reproduces these to 1e-5 (measured 1e-6)."""
    L, b, M = 0.1, 0.03, 1e-8
    fab = OrthotropicMaterial((1e3, 1e3, 300.0), (2.0e-5, 0.8e-5, 1.1e-5), angle=angle)
    bw, bf, _ = fab.bending
    dt = fab.twist
    c, s = np.cos(np.radians(angle)), np.sin(np.radians(angle))
    k11 = M * (c**4 / bw + s**4 / bf + c * c * s * s / dt)
    k22 = M * c * c * s * s * (1 / bw + 1 / bf - 1 / dt)
    k12 = M * c * s * (c * c / bw - s * s / bf - (c * c - s * s) / (2 * dt))
    shell = Shell(rectangle((0, L), (0, b), nodes=(9, 5)), fab)

    def at(p1, p2):
        return lambda a1, a2: np.isclose(a1, p1) & np.isclose(a2, p2)

    problem = Problem(
        shell,
        constraints=[Pin(at(0, b / 2)), Pin(at(L, b / 2), components="yz"), Pin(at(0, 0), components="z")],
        loads=[
            EdgeMoment(lambda a1, a2: np.isclose(a1, 0), M, (0, 1, 0)),
            EdgeMoment(lambda a1, a2: np.isclose(a1, L), M, (0, -1, 0)),
        ],
    )
    state = problem.solve_static(load_steps=1)
    B = shell.geometry(state, np.array([L / 2, L / 4]), np.array([b / 2, b / 3])).B  # (2, 2, 2)
    expected = np.array([[k11, k12], [k12, k22]])
    for Bp in B:
        assert np.abs(Bp - expected).max() < 1e-5 * abs(k11)


def test_gradient_and_hessian_match_finite_differences_triangles(rng):
    """The Argyris triangle shell takes the material unchanged too."""
    from cosserat_fem.fem.trishell import TriShell
    from cosserat_fem.meshes import polygon

    mesh = polygon([[0, 0], [1.0, 0], [1.0, 0.8], [0.3, 1.0]], size=0.35)
    shell = TriShell(mesh, OrthotropicMaterial(**FABRIC, angle=50.0), rest=curved_rest)
    x = shell.rest_dofs + 0.05 * rng.normal(size=shell.dof_count) * shell.dof_scale
    E, g, H = shell.assemble(x)
    h = 1e-6
    for _ in range(3):
        d = rng.normal(size=shell.dof_count) * shell.dof_scale
        fd = (shell.energy(x + h * d) - shell.energy(x - h * d)) / (2 * h)
        assert g @ d == pytest.approx(fd, rel=1e-7)
        fdg = (shell.gradient(x + h * d) - shell.gradient(x - h * d)) / (2 * h)
        assert np.abs(H @ d - fdg).max() < 1e-6 * np.abs(fdg).max()


@pytest.mark.parametrize("angle, alpha", [(0.0, 0.0), (30.0, 0.0), (45.0, 10.0), (-60.0, 75.0), (90.0, 20.0)])
def test_uniaxial_strain_at_any_angle(angle, alpha):
    """The stretch term rotates with the weave too: a strain e along the direction at ``alpha``
    from a1 (e_ij = e u_i u_j, G0 = I) stores, with beta = alpha - angle from the warp,
    e^2 (C_w c^4 / 2 + C_wf c^2 s^2 + C_f s^4 / 2 + 2 C_s c^2 s^2)."""
    fab = OrthotropicMaterial(**FABRIC, angle=angle)
    u = np.array([np.cos(np.radians(alpha)), np.sin(np.radians(alpha))])
    e = 0.03
    s = np.zeros(6)
    s[:3] = e * np.array([u[0] * u[0], u[0] * u[1], u[1] * u[1]])
    W = s @ fab.quadratic_form(np.eye(2)[None])[0] @ s
    cw, cf, cs = FABRIC["membrane"]
    cwf = FABRIC["membrane_coupling"]
    c2, s2 = np.cos(np.radians(alpha - angle)) ** 2, np.sin(np.radians(alpha - angle)) ** 2
    assert W == pytest.approx(
        e * e * (cw * c2 * c2 / 2 + cwf * c2 * s2 + cf * s2 * s2 / 2 + 2 * cs * c2 * s2), rel=1e-13
    )
