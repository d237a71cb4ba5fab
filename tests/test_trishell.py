"""The Cosserat shell on Argyris triangles: same interface, same energy as on the rectangles.

Patch test, gradient and Hessian against finite differences, frame invariance, the rest
geometry (H, K, Christoffel symbols) at fitted rates, and the same problem on rectangles and on
triangles."""

import numpy as np
import pytest
from conftest import fitted_rate
from test_geometry import SURFACES, exact

import cosserat_fem as cf
from cosserat_fem.fem.trishell import TriShell
from cosserat_fem.meshes import disk, polygon, triangulated_rectangle

MATERIALS = {
    "simplified": cf.Material((1.0, 2.0, 1.5), (0.1, 0.2, 0.15), (0.05, 0.1, 0.08)),
    "mixed": cf.Material.isotropic(100.0, 0.3, 0.05),
}


def cylinder_patch(a1, a2):
    return np.cos(a1), np.sin(a1), a2 + 0.1 * a1 * a2


def _random_state(shell, rng, amplitude=0.05):
    return shell.rest_dofs + amplitude * rng.normal(size=shell.dof_count) * shell.dof_scale


def _rotation(rng):
    Q, _ = np.linalg.qr(rng.normal(size=(3, 3)))
    return Q * np.sign(np.linalg.det(Q))


class HoldBoundary:
    """Every dof of the boundary nodes and boundary edges (a Dirichlet patch test)."""

    def dofs(self, shell):
        m = shell.mesh
        nodes = shell.dof_index(np.flatnonzero(m.boundary_nodes), range(6))
        return np.concatenate([nodes, shell.edge_dof_index(np.flatnonzero(m.boundary_edge))])


class Stretch:
    """r = (l1 a1, l2 a2, 0) with its exact jet."""

    def __init__(self, l1, l2):
        self.l1, self.l2 = l1, l2

    def __call__(self, a1, a2):
        return self.l1 * a1, self.l2 * a2, 0 * a1

    def jet(self, a1, a2):
        out = {pq: np.zeros(np.shape(a1) + (3,)) for pq in ((0, 0), (1, 0), (0, 1), (2, 0), (1, 1), (0, 2))}
        out[(0, 0)] = np.stack(np.broadcast_arrays(*self(a1, a2)), axis=-1)
        out[(1, 0)][..., 0] = self.l1
        out[(0, 1)][..., 1] = self.l2
        return out


@pytest.mark.parametrize("name", sorted(MATERIALS))
@pytest.mark.parametrize("where", ["structured", "unstructured", "oblique", "disk"])
def test_patch_test_uniform_stretch(name, where, rng):
    """A uniform in-plane stretch prescribed on the boundary is reproduced exactly inside, from
    a perturbed start, with the analytic membrane energy: Clamp on straight-edged meshes (a
    structured, an unstructured and a rotated one), all boundary dofs held on a disk (whose
    polygonal mesh does not follow the circle that Clamp holds)."""
    l1, l2 = 1.1, 1.05
    material = MATERIALS[name]
    if where == "structured":
        mesh = triangulated_rectangle((0, 2.0), (0, 1.5), nodes=(5, 4))
    elif where == "unstructured":
        mesh = polygon([[0, 0], [2.0, 0], [2.0, 1.5], [0, 1.5]], size=0.5)
    elif where == "oblique":  # edges at 30 and 120 degrees: held through the boundary frames
        c, s = np.cos(np.pi / 6), np.sin(np.pi / 6)
        mesh = polygon([[0, 0], [2 * c, 2 * s], [2 * c - 1.5 * s, 2 * s + 1.5 * c], [-1.5 * s, 1.5 * c]], size=0.5)
    else:
        mesh = disk(1.0, size=0.5, center=(3.0, -2.0))
    shell = TriShell(mesh, material)
    target = shell.interpolate(Stretch(l1, l2))
    constraint = HoldBoundary() if where == "disk" else cf.Clamp("boundary")
    problem = cf.Problem(shell, constraints=[constraint])
    start = target.copy()
    start[problem.free] += 0.02 * rng.normal(size=problem.free.size) * shell.dof_scale[problem.free]
    # the uniform stretch is the discrete equilibrium to round-off ...
    g0 = np.abs(shell.gradient(start)[problem.free]).max()
    assert np.abs(shell.gradient(target)[problem.free]).max() < 1e-13 * g0
    # ... and Newton finds it from the perturbed start, to the conditioning of the free tangent
    # (the Hessian dofs' modes are soft: eigenvalues down to 1e-8 of the largest on the
    # unstructured mesh, so a round-off residual of 3e-13 leaves 1e-8 in them)
    state = problem.solve_static(initial=start, load_steps=1, tolerance=1e-12)
    assert np.abs(state.dofs - target).max() < 1e-7
    # the energy density of a uniform stretch, from the material's own quadratic form at G0 = I
    e = np.array([(l1**2 - 1) / 2, 0.0, (l2**2 - 1) / 2, 0, 0, 0])
    W = e @ material.quadratic_form(np.eye(2)[None])[0] @ e
    assert shell.energy(state.dofs) == pytest.approx(W * mesh.area(), rel=1e-10)


@pytest.mark.parametrize("name", sorted(MATERIALS))
def test_gradient_and_hessian_match_finite_differences(name, rng):
    mesh = polygon([[0, 0], [1.0, 0], [1.0, 0.8], [0.3, 1.0]], size=0.35)
    shell = TriShell(mesh, MATERIALS[name], rest=cylinder_patch)
    x = _random_state(shell, rng)
    E, g, H = shell.assemble(x)
    assert E == pytest.approx(shell.energy(x), rel=1e-12)
    h = 1e-6
    for _ in range(3):
        d = rng.normal(size=shell.dof_count) * shell.dof_scale
        fd = (shell.energy(x + h * d) - shell.energy(x - h * d)) / (2 * h)
        assert g @ d == pytest.approx(fd, rel=1e-7)
        fdg = (shell.gradient(x + h * d) - shell.gradient(x - h * d)) / (2 * h)
        assert np.abs(H @ d - fdg).max() < 1e-6 * np.abs(fdg).max()
    assert abs(H - H.T).max() < 1e-12 * abs(H).max()
    G = shell.hessian(x, kind="gauss-newton")
    P = shell.hessian(x, kind="projected")
    for M in (G, P):
        lam = np.linalg.eigvalsh(M.toarray())
        assert lam.min() > -1e-10 * lam.max()


def test_energy_is_frame_invariant(rng):
    """Rigid motions of the rest state store no energy; a rotated deformed state has the same
    energy and rotated forces."""
    shell = TriShell(disk(0.8, size=0.3), MATERIALS["mixed"], rest=cylinder_patch)
    rest = shell.rest_dofs
    stiffness = np.abs(shell.hessian(rest).diagonal()).max()
    R = _rotation(rng)
    moved = rest.reshape(-1, 3) @ R.T
    moved[: 6 * shell.node_count : 6] += rng.normal(size=3)  # translations move the values only
    E, g, _ = shell.assemble(moved.ravel(), kind=None)
    assert abs(E) < 1e-24 * stiffness
    assert np.abs(g).max() < 1e-11 * stiffness
    x = _random_state(shell, rng, 0.1)
    y = (x.reshape(-1, 3) @ R.T).ravel()
    assert shell.energy(y) == pytest.approx(shell.energy(x), rel=1e-12)
    gx = shell.gradient(x).reshape(-1, 3)
    assert np.allclose(shell.gradient(y).reshape(-1, 3), gx @ R.T, atol=1e-10 * np.abs(gx).max())
    # the six rigid motions are in the kernel of the rest tangent
    K = shell.hessian(rest)
    for m in shell.rigid_motions():
        assert np.abs(K @ m).max() < 1e-9 * stiffness * np.abs(m).max()


@pytest.mark.parametrize("name", ["sphere", "torus", "saddle", "polar"])
def test_rest_geometry_converges_at_fitted_rates(name):
    """H, K and the Christoffel symbols of interpolated analytic surfaces (their derivatives by
    the shell's difference jet) at rate 4 (second derivatives of quintics)."""
    surf = SURFACES[name]
    (lo1, hi1), (lo2, hi2) = surf.omega
    rng = np.random.default_rng(1)
    a1 = rng.uniform(lo1, hi1, 300)
    a2 = rng.uniform(lo2, hi2, 300)
    He, Ke, Ge = exact(name, a1, a2)
    ns = [3, 5, 9, 17]
    errs = []
    for n in ns:
        shell = TriShell(triangulated_rectangle(*surf.omega, nodes=(n, n)), cf.Material(1.0, 1.0), rest=surf)
        geo = shell.geometry(shell.rest_dofs, a1, a2)
        scale = 1.0 + np.abs(He).max() + np.abs(Ke).max()
        errs.append(
            [
                np.abs(geo.H - He).max() / scale,
                np.abs(geo.K - Ke).max() / scale,
                np.abs(geo.christoffel - Ge).max() / (1 + np.abs(Ge).max()),
            ]
        )
    errs = np.array(errs)
    h = 1.0 / (np.array(ns) - 1)
    for col, what in enumerate(["H", "K", "Christoffel"]):
        if errs[-1, col] < 1e-10:  # exactly represented (the saddle is a quadratic: the quintics hold it)
            assert errs[:, col].max() < 1e-10
            continue
        rate = fitted_rate(h[1:], errs[1:, col])
        assert rate > 3.6, (what, rate, errs[:, col])
        assert errs[-1, col] < 1e-4, what


def test_same_plate_on_rectangles_and_triangles():
    """The clamped square Kirchhoff plate under uniform load (validation/benchmarks.py's
    constants): the centre deflection on Argyris triangles and on Hermite rectangles, both
    against alpha = 0.00126532 (Taylor & Govindjee 2004; 0.00126 in Timoshenko &
    Woinowsky-Krieger, table 35), and against each other."""
    young, nu, t, side = 1.0e4, 0.3, 0.01, 1.0
    material = cf.Material.isotropic(young, nu, t)
    D = material.bending_stiffness
    alpha = 0.00126532
    q = 1e-3 * t * D / (alpha * side**4)
    out = {}
    for kind, n in (("rect", 9), ("tri", 5), ("tri", 9)):
        if kind == "rect":
            shell = cf.Shell(cf.rectangle((0, side), (0, side), nodes=(n, n)), material)
        else:
            shell = TriShell(triangulated_rectangle((0, side), (0, side), nodes=(n, n)), material)
        edge = lambda a1, a2: np.isclose(a1, 0) | np.isclose(a1, side) | np.isclose(a2, 0) | np.isclose(a2, side)  # noqa: E731
        problem = cf.Problem(shell, constraints=[cf.Clamp(edge)], loads=[cf.SurfaceLoad((0.0, 0.0, -q))])
        state = problem.solve_static(load_steps=1)
        w = -float(shell.evaluate(state, np.array(side / 2), np.array(side / 2))[2])
        out[(kind, n)] = w * D / (q * side**4)
    assert out[("tri", 9)] == pytest.approx(alpha, rel=2e-3)
    assert out[("rect", 9)] == pytest.approx(alpha, rel=5e-3)
    assert abs(out[("tri", 9)] - alpha) < abs(out[("tri", 5)] - alpha)
    assert out[("tri", 9)] == pytest.approx(out[("rect", 9)], rel=5e-3)


def test_loads_and_constraints_on_triangles(rng):
    """Pin, PointLoad, Gravity and the mass matrices work through the same objects."""
    shell = TriShell(disk(1.0, size=0.4), MATERIALS["mixed"], mass=2.0)
    M = shell.mass_matrix()
    ones = np.zeros(shell.dof_count)
    ones[shell.dof_index(np.arange(shell.node_count), (0,), (2,))] = 1.0  # r = (0, 0, 1) everywhere
    assert ones @ M @ ones == pytest.approx(2.0, rel=1e-12)
    assert shell.mass_matrix(lumped=True).diagonal()[ones > 0].sum() == pytest.approx(2.0)
    a1, a2, w = shell.surface_quadrature()
    assert w.sum() == pytest.approx(shell.mesh.area(), rel=1e-12)
    x = _random_state(shell, rng)
    assert shell.energy_density(x, a1, a2) @ w == pytest.approx(shell.energy(x), rel=1e-10)
    eq = shell.edge_quadrature(shell.mesh.boundary_nodes)
    assert eq.weight.sum() == pytest.approx(np.sum(shell.mesh.edge_lengths()[shell.mesh.boundary_edge]), rel=1e-12)
    with pytest.raises(cf.errors.LoadError, match="EdgeMoment needs edges along a1 or a2"):
        cf.Problem(shell, constraints=[cf.Pin("boundary")], loads=[cf.EdgeMoment("boundary", 1.0, (0, 1, 0))])
    centre = [int(np.argmin(np.linalg.norm(shell.mesh.points, axis=1)))]  # a node index
    problem = cf.Problem(
        shell,
        constraints=[cf.Pin("boundary")],
        loads=[cf.PointLoad(centre, (0.0, 0.0, -1e-3)), cf.Gravity((0, 0, -1e-3))],
    )
    state = problem.solve_static(load_steps=1)
    z = shell.positions(state.dofs)[:, 2]
    assert z.min() < 0 and np.abs(z[shell.mesh.boundary_nodes]).max() == 0.0


def test_roll_up_on_a_triangulated_strip():
    """The roll-up of examples.RollUp (elastica: the strip bends into an arc of angle 2 pi k) on
    a triangulated strip, against the closed form and the Hermite rectangles at the same nodes."""
    from cosserat_fem.examples import RollUp

    k = 0.5
    ex = RollUp(k, nodes=(7, 3))
    rect_tip = ex.tip(ex.solve())
    L, b = ex.length, ex.width
    shell = TriShell(triangulated_rectangle((0, L), (0, b), nodes=(7, 3)), ex.shell.material)
    problem = cf.Problem(
        shell,
        constraints=[cf.Clamp(lambda a1, a2: np.isclose(a1, 0.0))],
        loads=[cf.EdgeMoment(lambda a1, a2: np.isclose(a1, L), ex.moment / b, (0.0, -1.0, 0.0))],
    )
    state = problem.solve_static(load_steps=12, saddles=True)
    r = shell.evaluate(state, np.array(L), np.array(b / 2))
    tip = np.array([r[0], r[2]])
    exact = ex.exact_tip()
    # measured (2026-12-17): tip errors 1.6e-4 L on triangles (7 x 3 and 13 x 3 nodes alike),
    # 1.3e-4 L on rectangles at 13 x 3 and 4e-4 L at 7 x 3; the two differ by 3.9e-4 L at 7 x 3
    assert np.linalg.norm(tip - exact) < 3e-4 * L
    assert np.linalg.norm(rect_tip - exact) < 1e-3 * L
    assert np.linalg.norm(tip - rect_tip) < 6e-4 * L


def test_dynamics_on_triangles():
    """Free fall is exact (the consistent mass matrix integrates the rest area), and a vibrating
    clamped sheet keeps its energy over 50 average-acceleration steps."""
    shell = TriShell(disk(1.0, size=0.6), cf.Material(1.0, 0.01), mass=2.0)
    problem = cf.Problem(shell, loads=[cf.Gravity((0.0, 0.0, -9.81))])
    for s in problem.simulate(1.0, 0.1, every=0.5):
        assert np.allclose(s.x[:, 2], -0.5 * 9.81 * s.t**2, atol=1e-10)
        assert abs(s.energies["balance"]) < 1e-9 * (1 + s.energies["kinetic"])
    shell = TriShell(triangulated_rectangle((0, 1.0), (0, 0.6), nodes=(3, 3)), cf.Material(1.0, 0.01, 0.001))
    problem = cf.Problem(shell, constraints=[cf.Clamp(lambda a1, a2: np.isclose(a1, 0.0))])
    x0 = shell.interpolate(lambda a1, a2: (a1, a2, 1e-4 * a1**2))
    states = list(problem.simulate(1.0, 0.02, initial=x0, every=0.1, adaptive=False, tolerance=1e-12))
    total = np.array([s.energies["kinetic"] + s.energies["elastic"] for s in states])
    kinetic = np.array([s.energies["kinetic"] for s in states])
    assert np.ptp(total) <= 1e-6 * total[0]
    assert kinetic.max() > 0.1 * total[0]  # it does vibrate
