"""Contact (cosserat_fem.contact): barrier, step bound and lagged friction against rigid
obstacles; derivatives against finite differences; the physics of resting, sticking, sliding
and stopping; bad input."""

import math

import numpy as np
import pytest
from scipy.optimize import brentq

from cosserat_fem import Gravity, Material, Pin, Problem, Shell, rectangle
from cosserat_fem.contact import Box, Contact, Cylinder, Plane, Sphere, rigid_motion
from cosserat_fem.contact.barrier import barrier
from cosserat_fem.errors import ContactError

G = 9.81


def sheet(nodes=(5, 5), size=1.0, eta=10.0, xi=0.01, mass=1.0):
    return Shell(rectangle((0, size), (0, size), nodes=nodes), Material(eta, xi), mass=mass)


def resting_gap(dhat, pressure, kappa):
    """The gap d at which kappa |b'(d)| / dhat equals the pressure (equilibrium on a plane)."""
    return brentq(
        lambda d: -kappa * barrier(np.array([d]), dhat)[1][0] / dhat - pressure, 1e-9 * dhat, dhat * (1 - 1e-9)
    )


# --------------------------------------------------------------------------------------------
@pytest.mark.parametrize(
    "obstacle",
    [
        Sphere((0.3, 0.2, -0.5), 0.4),
        Cylinder((0.1, -0.1), 0.5, -0.2, rounding=0.15),
        Box((0.05, 0.1), (0.4, 0.3), -0.25, rounding=0.1),
        Plane((0, 0, -0.2), (0.2, 0.1, 1.0), motion=rigid_motion((0.1, 0, 0), (0, 0.3, 0.2), (0.1, 0.1, 0))),
    ],
    ids=["sphere", "cylinder", "box", "moving-plane"],
)
def test_signed_distance_gradient_and_hessian_match_finite_differences(obstacle):
    """phi, grad phi, hess phi at 200 random points outside the obstacle (faces, rims, corners)
    against central differences with step 1e-6: agreement to 1e-6 (truncation ~ h^2 |phi'''|)."""
    rng = np.random.default_rng(1)
    x = rng.uniform(-1.0, 1.0, (200, 3)) + [0, 0, 0.2]
    phi, g, H = obstacle.distance(x, 0.7)
    x = x[phi > 0.05]
    phi, g, H = obstacle.distance(x, 0.7)
    h = 1e-6
    for i in range(3):
        e = np.zeros(3)
        e[i] = h
        pp, gp, _ = obstacle.distance(x + e, 0.7)
        pm, gm, _ = obstacle.distance(x - e, 0.7)
        assert np.abs((pp - pm) / (2 * h) - g[:, i]).max() < 1e-6
        assert np.abs((gp - gm) / (2 * h) - H[:, :, i]).max() < 1e-5
    assert np.allclose(np.linalg.norm(g, axis=1), 1.0)  # a distance function


def _near_sphere():
    """A 5 x 5 sheet bent over a sphere with proxy points inside the activation distance."""
    shell = sheet()
    sphere = Sphere((0.5, 0.5, -0.3), 0.3, mu=0.4)
    contact = Contact([sphere], dhat=0.08, stiffness=50.0, projected=False)
    problem = Problem(shell, loads=[Gravity((0, 0, -G))], contact=contact)
    x0 = shell.interpolate(lambda a1, a2: (a1, a2, 0.04 - 0.2 * ((a1 - 0.5) ** 2 + (a2 - 0.5) ** 2)))
    return shell, contact, problem, x0


@pytest.mark.parametrize("regime", ["sticking", "sliding"])
def test_barrier_and_friction_gradient_and_hessian_match_finite_differences(regime):
    """E = barrier + lagged friction of the dofs: g . v and H v against central differences of E
    and g along a random direction v, to 1e-6 relative; friction lagged at x0, the slips below
    eps_u (sticking, the cubic branch of f0) or above (sliding, the linear branch)."""
    shell, contact, problem, x0 = _near_sphere()
    contact.start(x0, 0.0)
    dt = 0.01
    rng = np.random.default_rng(3)
    slip = np.zeros_like(x0)
    slip[shell.dof_index(np.arange(shell.node_count), (0,), (0, 1))] = 1.0
    amount = 0.2 * contact.eps_v * dt if regime == "sticking" else 50 * contact.eps_v * dt
    x = x0 + amount * slip
    B, D, g, H = contact.terms(x, 0.0, dt)
    assert B > 0 and D > 0
    lag = contact.models[0].lag[0]
    u = np.linalg.norm(np.einsum("nij,nj->ni", lag["P"], contact.proxy.points(x)[lag["rows"]] - lag["x"]), axis=1)
    eps = contact.eps_v * dt
    assert (u < eps).all() if regime == "sticking" else (u > eps).all()
    v = rng.standard_normal(x.size) * shell.dof_scale * (1e-2 * eps if regime == "sticking" else 1e-3)
    h = 1e-4 if regime == "sliding" else 0.03  # steps well inside one branch of f0, far above round-off

    def energy_and_gradient(y):
        b, d, grad, _ = contact.terms(y, 0.0, dt, tangent=False)
        return b + d, grad

    (Ep, gp), (Em, gm) = energy_and_gradient(x + h * v), energy_and_gradient(x - h * v)
    assert abs((Ep - Em) / (2 * h) - g @ v) <= 1e-6 * abs(g @ v)
    Hv = (gp - gm) / (2 * h)
    assert np.linalg.norm(Hv - H @ v) <= 1e-6 * np.linalg.norm(H @ v)


# --------------------------------------------------------------------------------------------
def test_a_sheet_resting_on_a_plane_carries_its_weight_to_1e_6_and_does_not_penetrate():
    """Static: a 1 x 1 sheet (mass 1) under g = 9.81 on a plane, held in-plane at two nodes
    (x, y only: the plane alone must carry it). The total normal force of the barrier equals the
    weight to 1e-6 relative (the Newton tolerance, 1e-8, bounds the residual well below that),
    and every proxy point stays above the plane, inside the activation distance."""
    shell = sheet()
    dhat = 0.01
    corners = Pin(lambda a1, a2: np.isclose(a2, 0) & (np.isclose(a1, 0) | np.isclose(a1, 1)), components="xy")
    contact = Contact([Plane((0, 0, -0.5 * dhat), (0, 0, 1))], dhat=dhat)
    problem = Problem(shell, constraints=[corners], loads=[Gravity((0, 0, -G))], contact=contact)
    state = problem.solve_static(load_steps=1)
    rep = contact.report(state.dofs)["models"][0]
    force = rep["normal_force"]
    print(f"normal force {force}, weight {G}, relative error {abs(force[2] - G) / G:.2e}")
    assert abs(force[2] - G) <= 1e-6 * G and np.abs(force[:2]).max() <= 1e-12
    assert rep["min_distance"] > 0 and rep["gap"].max() < dhat


def _incline(mu, theta, t_end, dt, every, eps_v=None):
    """A sheet at rest on a horizontal plane under gravity tilted by theta (the same as a sheet
    on an incline of slope theta); returns the output times and the mean displacement along the
    slope at them, and the contact."""
    shell = sheet(eta=100.0)
    dhat = 0.01
    g = G * np.array([math.sin(theta), 0.0, -math.cos(theta)])
    contact = Contact([Plane((0, 0, 0), (0, 0, 1), mu=mu)], dhat=dhat, eps_v=eps_v)
    problem = Problem(shell, loads=[Gravity(g)], contact=contact)
    gap = resting_gap(dhat, G * math.cos(theta), contact.stiffness)
    x0 = shell.rest_dofs.copy()
    x0[shell.dof_index(np.arange(shell.node_count), (0,), (2,))] = gap
    states = list(problem.simulate(t_end, dt, initial=x0, every=every))
    rest = shell.positions(shell.rest_dofs)[:, 0]
    return np.array([s.t for s in states]), np.array([(s.x[:, 0] - rest).mean() for s in states]), contact


@pytest.mark.parametrize("ratio", [0.9, 1.1])
def test_on_an_incline_the_sheet_slides_below_and_sticks_above_mu_equal_tan_theta(ratio):
    """theta = 20 degrees, mu = ratio x tan(theta), dt = 0.01 to t = 0.5. Sliding (mu < tan):
    the acceleration along the slope, fitted (a quadratic in t over t >= 0.1), is
    g (sin - mu cos) within 2 %. (The fit, not the distance: at t = 0 the sheet is at rest and
    Coulomb's force is set-valued, so the consistent initial acceleration has no friction and
    Newmark carries a velocity error dt/2 mu g cos from its first step.) Sticking (mu >= tan):
    after the start-up kick (the frictionless initial acceleration) has been stopped, by
    about t = 0.1, the smoothed law creeps at less than eps_v (its steady creep is 0.70 eps_v
    here, where f1 = tan / mu): over t in [0.25, 0.5] the sheet moves less than eps_v x 0.25,
    against 0.5 a (0.5^2 - 0.25^2) = 0.31 for the frictionless sheet (eps_v = 1e-2 here)."""
    theta = math.radians(20.0)
    t_end = 0.5
    mu = ratio * math.tan(theta)
    # sticking: eps_v = 1e-2 (10 x the default) keeps Newton's steps cheap in the stiff stick regime
    t, moved, contact = _incline(mu, theta, t_end, 0.01, 0.25 if ratio > 1 else 0.05, 1e-2 if ratio > 1 else None)
    accel = G * (math.sin(theta) - mu * math.cos(theta))
    late = t >= 0.1 - 1e-9
    fitted = 2 * np.polyfit(t[late], moved[late], 2)[0] if late.sum() >= 3 else 0.0
    print(f"mu/tan = {ratio}: acceleration {fitted:.6g}, Coulomb {max(accel, 0):.6g}; moved {moved[-1]:.3g}")
    if ratio < 1:
        assert abs(fitted - accel) <= 0.02 * accel
    else:
        creep = moved[-1] - moved[np.argmin(np.abs(t - 0.25))]
        print(f"moved over [0.25, 0.5]: {creep:.3g} (bound eps_v x 0.25 = {contact.eps_v * 0.25:.3g})")
        assert abs(creep) <= contact.eps_v * 0.25


@pytest.mark.parametrize("integrator", ["newmark", "bdf2"])
def test_a_sheet_launched_on_a_plane_stops_after_v0_squared_over_2_mu_g(integrator):
    """v0 = 1 along x, mu = 0.5, g = 9.81: Coulomb friction stops it after v0^2 / (2 mu g) =
    0.1019 (at t = v0 / (mu g) = 0.204). Measured at t = 0.3 with dt = 0.01: within 2 %, with the
    average acceleration rule and with BDF2. (eps_v = 1e-2: the smoothed law then adds about
    eps_v^2 / (mu g) = 2e-5 to the distance, and Newton's steps are cheaper once it sticks.)"""
    shell = sheet(eta=100.0)
    dhat, mu, v0 = 0.01, 0.5, 1.0
    contact = Contact([Plane((0, 0, 0), (0, 0, 1), mu=mu)], dhat=dhat, eps_v=1e-2)
    problem = Problem(shell, loads=[Gravity((0, 0, -G))], contact=contact)
    x0 = shell.rest_dofs.copy()
    x0[shell.dof_index(np.arange(shell.node_count), (0,), (2,))] = resting_gap(dhat, G, contact.stiffness)
    v = np.zeros_like(x0)
    v[shell.dof_index(np.arange(shell.node_count), (0,), (0,))] = v0
    last = list(problem.simulate(0.3, 0.01, initial=x0, velocity=v, every=0.3, integrator=integrator))[-1]
    moved = float((last.x[:, 0] - shell.positions(shell.rest_dofs)[:, 0]).mean())
    expected = v0**2 / (2 * mu * G)
    print(f"stopped after {moved:.6g}, Coulomb {expected:.6g}, relative error {abs(moved - expected) / expected:.2e}")
    assert abs(moved - expected) <= 0.02 * expected
    assert np.abs(last.v[:, 0]).max() <= 10 * contact.eps_v


def test_the_default_barrier_stiffness_counts_a_stream_along_the_rest_surface():
    """The default kappa is 10 x the load per rest area: a sheet's weight, and a stream along its
    rest plane, which exerts no force there (the normal is across it) but does once the sheet
    turns into it (flag-si: 11.1 Pa from the weight alone, against the wind's 3 Pa): counted at its
    peak k |u| (the ramp's long-time factor), and alone it is enough to set kappa."""
    from cosserat_fem import Fluid

    shell = sheet(mass=2.0)  # 1 x 1: weight per area 2 G
    stream = Fluid(0.6, (5.0, 0.0, 0.0))  # along the rest plane z = 0: no force at rest
    F, _, _ = Problem(shell, loads=[stream]).load_terms(shell.rest_dofs, time=0.0)
    assert np.abs(F).max() == 0.0
    for loads, pressure in (([Gravity((0, 0, -G))], 2 * G), ([Gravity((0, 0, -G)), stream], 2 * G + 3.0), ([stream], 3.0)):
        problem = Problem(shell, loads=loads, contact=Contact([Plane((0, 0, -1.0))], dhat=0.01))
        print(f"loads {[type(l).__name__ for l in loads]}: kappa {problem.contact.stiffness:.6g}")
        assert problem.contact.stiffness == pytest.approx(10 * pressure, rel=1e-12)


# --------------------------------------------------------------------------------------------
def test_bad_contact_input_gets_one_line_errors():
    with pytest.raises(ContactError, match="dhat must be a finite number > 0"):
        Contact([Plane()], dhat=0.0)
    with pytest.raises(ContactError, match="dhat must be a finite number > 0"):
        Contact([Plane()], dhat=-1.0)
    with pytest.raises(ContactError, match="mu must be a finite number >= 0"):
        Plane(mu=-0.1)
    with pytest.raises(ContactError, match="mu must be a finite number >= 0"):
        Sphere((0, 0, 0), 1.0, mu=float("nan"))
    with pytest.raises(ContactError, match="is not an obstacle"):
        Contact(["table"], dhat=0.1)
    with pytest.raises(ContactError, match=r"friction = 0.3 is self-contact's friction, but self-contact is off"):
        Contact([Plane()], dhat=0.1, self_friction=0.3)  # silently unused before
    shell = sheet()
    # the sphere reaches 0.05 above the sheet at its centre: named, with the depth
    problem = Problem(
        shell, loads=[Gravity((0, 0, -G))], contact=Contact([Sphere((0.5, 0.5, -0.25), 0.3, name="ball")], dhat=0.01)
    )
    with pytest.raises(ContactError, match=r"obstacle 'ball' overlaps the cloth at t = 0: .* deepest by 0\.05") as err:
        next(iter(problem.simulate(1.0, 0.1)))
    assert "\n" not in str(err.value)
    with pytest.raises(ContactError, match="velocity must be 3 finite numbers"):
        rigid_motion(velocity=(0, 0, float("inf")))

    def path(t):
        with np.errstate(divide="ignore"):
            return np.eye(3), np.array([0.0, 0.0, np.log(t)])  # -inf at t = 0

    problem = Problem(
        shell, loads=[Gravity((0, 0, -G))], contact=Contact([Plane((0, 0, -0.005), motion=path)], dhat=0.01)
    )
    with pytest.raises(ContactError, match="prescribed path is not finite at t = 0"):
        next(iter(problem.simulate(1.0, 0.1)))
    with pytest.raises(ContactError, match="prescribed path is not finite"):
        Plane(motion=lambda t: (np.eye(3), np.array([0, 0, np.nan]))).frame(1.0)


# --------------------------------------------------------------------------------------------
def test_scenario_files_carry_obstacles_and_contact_and_the_held_support():
    """tablecloth by contact: a Cylinder table and no held nodes; support = "held": the paper's
    held nodes and no contact. Bad [[obstacles]] / [contact] entries get one-line errors."""
    import tomllib

    from cosserat_fem.errors import ScenarioError
    from cosserat_fem.scenarios import load_scenario
    from cosserat_fem.scenarios.build import Scenario, builtin_text

    sc = load_scenario("tablecloth")
    _, problem, _ = sc.build(nodes=(7, 7))
    (table,) = problem.contact.obstacles
    assert isinstance(table, Cylinder) and table.radius == 18.0 and table.mu == 0.4 and problem.fixed.size == 0
    _, held, _ = sc.build(nodes=(7, 7), support="held")
    assert held.contact is None and held.fixed.size > 0
    data = tomllib.loads(builtin_text("sliding"))
    cases = [
        (("obstacles", 0, "radious", 1.0), r"obstacles\[0\]\.radious: unknown key; did you mean 'normal'|unknown key"),
        (("obstacles", 0, "type", "cone"), r"obstacles\[0\]\.type = 'cone' is not allowed"),
        (
            ("obstacles", 0, "type", "mesh"),
            r"obstacles\[0\]\.point: unknown key\. Allowed keys: .*file",
        ),  # a mesh takes a file
        (("obstacles", 0, "mu", -0.2), r"obstacles\[0\]\.mu must be >= 0"),
        (("obstacles", 0, "velocity", [0, 0]), r"obstacles\[0\]\.velocity must be a list of 3 numbers"),
        (("contact", None, "dhat", 0.0), r"contact\.dhat must be > 0"),
        (("contact", None, "support", "glued"), r"contact\.support = 'glued' is not allowed"),
    ]
    for (table_name, index, key, value), message in cases:
        d = tomllib.loads(builtin_text("sliding"))
        (d[table_name][index] if index is not None else d[table_name])[key] = value
        with pytest.raises(ScenarioError, match=message):
            Scenario.from_dict(d)
    del data["contact"]
    with pytest.raises(ScenarioError, match=r"obstacles need a \[contact\] table with dhat"):
        Scenario.from_dict(data)


@pytest.mark.slow  # about 15 s on a quiet machine (42 s at load 4)
def test_the_square_tablecloth_draped_by_contact_keeps_its_d4_symmetry():
    """square-tablecloth on its table by contact with friction (16 x 16, static, 10 load
    steps, friction lagged per load step): the rest shape is invariant under the symmetries of
    the square to 1e-8 of the sag (measured 2.2e-15), and no proxy point reaches the table."""
    from cosserat_fem.scenarios import load_scenario

    shell, problem, x0 = load_scenario("square-tablecloth").build(nodes=(16, 16))
    state = problem.solve_static(load_steps=10, initial=x0)
    n1, n2 = shell.grid.shape
    X = state.x.reshape(n1, n2, 3) - np.array([30.0, 30.0, 0.0])
    sag = -X[:, :, 2].min()
    images = {
        "mirror a1": X[::-1, :, :] * [-1, 1, 1],
        "mirror a2": X[:, ::-1, :] * [1, -1, 1],
        "diagonal": X.transpose(1, 0, 2)[:, :, [1, 0, 2]],
    }
    for what, Y in images.items():
        deviation = np.abs(Y - X).max() / sag
        print(f"{what}: {deviation:.2e} of the sag {sag:.4g}")
        assert deviation < 1e-8
    assert sag > 10.0 and problem.contact.report(state.dofs)["models"][0]["min_distance"] > 0


def test_an_overlapping_obstacle_is_refused_before_the_run_folder_is_touched(tmp_path):
    """The sphere of sphere-drape raised through the flat cloth: one line naming it and the depth,
    and no folder written (a corrected file then runs into the same --out without --overwrite)."""
    import tomllib

    from cosserat_fem.run import run_scenario
    from cosserat_fem.scenarios import Scenario, builtin_text

    raw = tomllib.loads(builtin_text("sphere-drape"))
    sphere = next(o for o in raw["obstacles"] if o["type"] == "sphere")
    sphere["center"][2] = -0.5 * sphere["radius"]  # its top half a radius above the flat cloth (z = 0)
    scenario = Scenario.from_dict(raw, origin="overlap")
    out = tmp_path / "run"
    with pytest.raises(ContactError, match=r"obstacle 'sphere' overlaps the cloth at t = 0: .* the deepest by") as err:
        run_scenario(scenario, out, nodes=(5, 5), t_end=0.1, render=False, progress=False)
    assert "\n" not in str(err.value)
    assert not out.exists()
