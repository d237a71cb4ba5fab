"""The true surface, not only the collision proxy, stays clear (docs/contact.md, "The
guarantee"): the chord bound against measured chord errors, a sheet whose proxy stays clear of a
small sphere while the surface between the proxy points goes into it (guarantee off) and does
not (on), and the barrier with margins against finite differences."""

import math

import numpy as np
import pytest
from test_contact import G, _near_sphere

from cosserat_fem import Gravity, Material, Pin, Problem, Shell, rectangle
from cosserat_fem.contact import Contact, Sphere
from cosserat_fem.contact.chordbound import cell_bounds, chord_bound, obstacle_dip
from cosserat_fem.contact.intersections import chord_error
from cosserat_fem.contact.proxy import Proxy


def _normal_deviation(shell, dofs, per_element, fine=8):
    """The largest |nu . (r(a) - proxy(a))| over a grid ``fine`` x finer than the proxy: the
    part of the chord error along the surface normal nu (what separates the surface from the
    proxy's triangles)."""
    from cosserat_fem.sampling import sample_grid

    A1, A2 = sample_grid(shell, per_element * fine)
    D = shell.derivatives(dofs, A1, A2, order=1)
    X = D[(0, 0)]
    nu = np.cross(D[(1, 0)], D[(0, 1)])
    nu /= np.linalg.norm(nu, axis=-1, keepdims=True)
    P = X[::fine, ::fine]
    k1, k2 = np.arange(X.shape[0]), np.arange(X.shape[1])
    i, j = np.minimum(k1 // fine, P.shape[0] - 2), np.minimum(k2 // fine, P.shape[1] - 2)
    U, V = np.meshgrid((k1 - i * fine) / fine, (k2 - j * fine) / fine, indexing="ij")
    I, J = np.meshgrid(i, j, indexing="ij")
    a, b, c, d = P[I, J], P[I + 1, J], P[I + 1, J + 1], P[I, J + 1]
    Uc, Vc = U[..., None], V[..., None]
    flat = np.where((V <= U)[..., None], a + Uc * (b - a) + Vc * (c - b), a + Vc * (d - a) + Uc * (c - d))
    return float(np.abs(np.einsum("...i,...i->...", nu, X - flat)).max())


def test_the_chord_bound_is_above_the_measured_chord_error_and_sharp_on_a_cylinder():
    """On a sheet rolled on a cylinder of radius 1 the bound (h^T |B| h / 8 from the exact second
    fundamental form, corrected by the third derivatives) is the sagitta h^2 / 8 to first order:
    it lies between the measured chord error and 1.1 x it, on 9 and 17 nodes. On a general smooth
    deformation (stretched, sheared and bent) it lies above the measured normal deviation of
    the surface from the proxy, on every proxy density tried, and within 2.5 x it."""
    for n in (9, 17):
        shell = Shell(rectangle((0, 2), (0, 1), nodes=(n, 3)), Material(1.0, 0.1), mass=1.0)
        q = shell.interpolate(lambda a1, a2: (np.sin(a1), a2, np.cos(a1)))
        measured, bound = chord_error(shell, q, 2, fine=8), chord_bound(shell, q, Proxy(shell, 2))
        print(f"cylinder {n} nodes: measured {measured:.4e}, bound {bound:.4e}")
        assert measured <= bound <= 1.1 * measured
    shell = Shell(rectangle((0, 2), (0, 2), nodes=(9, 9)), Material(1.0, 0.1), mass=1.0)
    q = shell.interpolate(
        lambda a1, a2: (
            a1 + 0.3 * np.sin(3 * a2),
            a2 + 0.2 * np.cos(2 * a1 * a2),
            0.5 * np.sin(2 * a1) * np.cos(3 * a2),
        )
    )
    for p in (1, 2, 3):
        measured, bound = _normal_deviation(shell, q, p), chord_bound(shell, q, Proxy(shell, p))
        print(f"general, per_element {p}: normal deviation {measured:.4e}, bound {bound:.4e}")
        assert measured <= bound <= 2.5 * measured
    flat = Shell(rectangle((0, 1), (0, 1), nodes=(5, 5)), Material(1.0, 0.1), mass=1.0)
    assert cell_bounds(flat, flat.rest_dofs, Proxy(flat, 2)).max() <= 1e-12


def _on_a_small_sphere(guarantee):
    """A stiff 1 x 1 sheet (4 x 4 elements) resting on a sphere of radius 0.1 under gravity,
    statically, held in-plane at its centre: the sphere's top lies between proxy points.
    Returns (the contact, the smallest gap of the proxy points, the smallest gap of the surface
    sampled 32 x per element: its exact distance to the sphere)."""
    shell = Shell(rectangle((0, 1), (0, 1), nodes=(5, 5)), Material(50.0, 1.0), mass=1.0)
    # the sphere's top under the middle of a proxy cell (proxy spacing 0.125), not under a point
    sphere = Sphere((0.5 + 0.0625, 0.5 + 0.0625, -0.1 - 0.03), 0.1)
    centre = Pin(lambda a1, a2: np.isclose(a1, 0.5) & np.isclose(a2, 0.5), components="xy")
    kw = {} if guarantee else {"per_element": 2}
    contact = Contact([sphere], dhat=0.02, guarantee=guarantee, chord_margins=guarantee, **kw)
    problem = Problem(shell, constraints=[centre], loads=[Gravity((0, 0, -G))], contact=contact)
    state = problem.solve_static(load_steps=2)
    proxy_gap = float(sphere.distance(contact.proxy.points(state.dofs), 0.0, hessian=False)[0].min())
    from cosserat_fem.sampling import sample_grid

    A1, A2 = sample_grid(shell, 32)
    x = shell.evaluate(state.dofs, A1, A2).reshape(-1, 3)
    true_gap = float(sphere.distance(x, 0.0, hessian=False)[0].min())
    return contact, state, proxy_gap, true_gap


def test_the_surface_between_proxy_points_stays_off_a_small_sphere_only_with_the_guarantee():
    """Without the guarantee (the proxy of 2 samples per element, no margins) the proxy's points
    stay above the sphere but its top pokes between them: the surface sampled 32 x per element
    goes into it (the dip h_p^2 / (8 rho) = 0.031 of the proxy spacing against rho = 0.1 exceeds
    the resting gap). With it the proxy is refined until the dip is at most dhat / 2, the dip
    and the chord bound are folded into the gaps, and the sampled surface stays outside, as the
    in-run clearance (gap - chord bound - dip, every accepted state) says."""
    c0, s0, proxy0, true0 = _on_a_small_sphere(False)
    print(f"guarantee off: per_element {c0.proxy.per_element}, proxy gap {proxy0:.4g}, surface gap {true0:.4g}")
    assert s0.record.converged and proxy0 > 0 and true0 < 0
    c1, s1, proxy1, true1 = _on_a_small_sphere(True)
    summary = c1.summary(s1.dofs)
    print(
        f"guarantee on: per_element {c1.proxy.per_element}, proxy gap {proxy1:.4g}, surface gap {true1:.4g}, "
        f"in-run clearance {summary['clearance_obstacles']:.4g}, misses {summary['guarantee_misses']}"
    )
    assert s1.record.converged and c1.proxy.per_element > 2
    assert obstacle_dip(c1.obstacles[0], c1.proxy.spacing) <= 0.5 * c1.dhat
    assert true1 > 0 and summary["clearance_obstacles"] > 0 and summary["guarantee_misses"] == 0
    assert true1 >= summary["clearance_obstacles"] - 1e-12  # the clearance is a lower bound of the true gap


def _twisted_over_a_small_sphere():
    """A 2 x 1 sheet (8 x 4 elements) bent, twisted and stretched (a general smooth state) over
    a sphere of radius 0.05 (a small rho: a large dip), with the guarantee's proxy of 2 samples
    per element. Returns shell, state, proxy, the sphere and gap(points)."""
    shell = Shell(rectangle((0, 2), (0, 1), nodes=(9, 5)), Material(1.0, 0.1), mass=1.0)
    q = shell.interpolate(
        lambda a1, a2: (a1 + 0.05 * np.sin(2 * a2), a2, 0.12 + 0.3 * (a1 - 1.0) ** 2 + 0.4 * (a1 - 1.0) * (a2 - 0.5))
    )
    sphere = Sphere((1.03, 0.47, 0.03), 0.05)  # its top 0.04 below the sheet
    return shell, q, Proxy(shell, 2), sphere, lambda y: sphere.distance(y, 0.0, hessian=False)[0]


def test_the_refined_certificate_is_a_lower_bound_of_the_true_gap_and_sharp():
    """On every cell of a coarse proxy over a curved, twisted sheet above a small sphere, the
    refined certificate (the cell split 8 x 8, the same chord bound and dip on the sub-cells)
    lies below the true gap (the surface sampled 48 x 48 over the cell) and within the
    sub-cells' largest chord bound + dip of it (proved: the sub-corners are surface points),
    which is about (b + dip) / 64; the proxy's own certificate (corner gaps - b - dip) is below
    both and, on the cells near the sphere, less sharp."""
    from cosserat_fem.contact.certify import refined_clearance

    shell, q, proxy, sphere, gap = _twisted_over_a_small_sphere()
    m1, m2 = proxy.shape
    cells = np.array([(i, j) for i in range(m1 - 1) for j in range(m2 - 1)])
    refined = refined_clearance(shell, q, proxy, cells, gap, sphere.radius)
    b = cell_bounds(shell, q, proxy)
    dip = obstacle_dip(sphere, proxy.spacing)
    g = gap(proxy.points(q)).reshape(m1, m2)
    coarse = np.minimum.reduce([g[:-1, :-1], g[1:, :-1], g[:-1, 1:], g[1:, 1:]]) - b - dip
    a1, a2 = proxy.A1[:, 0], proxy.A2[0, :]
    s = np.linspace(0.0, 1.0, 49)
    for n, (i, j) in enumerate(cells):
        A1, A2 = np.meshgrid(a1[i] + (a1[i + 1] - a1[i]) * s, a2[j] + (a2[j + 1] - a2[j]) * s, indexing="ij")
        true = float(gap(shell.evaluate(q, A1, A2).reshape(-1, 3)).min())
        assert coarse[i, j] <= true + 1e-12 and refined[n] <= true + 1e-12
        assert true - refined[n] <= 2.0 * (b[i, j] + dip) / 64
    near = coarse.ravel() < 0.05
    print(
        f"dip {dip:.3g}, largest chord bound {b.max():.3g}; cells near the sphere {near.sum()}: proxy certificate "
        f"{coarse.min():.4g}, refined {refined.min():.4g}"
    )
    assert near.sum() >= 2 and coarse.min() < 0 < refined.min()
    assert np.all(refined[near] > coarse.ravel()[near])


def test_the_in_run_clearance_refines_the_cells_of_the_points_whose_certificate_fails(monkeypatch):
    """The obstacle model's clearance at a commit refines the (up to 4) cells around each point
    whose coarse certificate is <= 0, when there are at most REFINED_POINTS of them, and keeps the
    coarse value of every other point: with 10 points forced below 0, against a brute-force
    recomputation (the refined cells' minimum, or the others' coarse minimum, whichever is less);
    with REFINED_POINTS = 9 the coarse minimum; with every point forced below 0 and REFINED_POINTS
    the point count, the refined certificate of the whole proxy."""
    from cosserat_fem.contact import analytic
    from cosserat_fem.contact.certify import refined_clearance
    from cosserat_fem.contact.chordbound import point_bounds

    shell, q, _, sphere, gap = _twisted_over_a_small_sphere()
    contact = Contact([sphere], dhat=0.02, guarantee=True, per_element=2)
    Problem(shell, loads=[Gravity((0, 0, -G))], contact=contact)
    contact.anchor, contact.bounds = q, point_bounds(shell, q, contact.proxy)
    model, proxy = contact.models[0], contact.proxy
    x = proxy.points(q)
    m1, m2 = proxy.shape
    base = gap(x) - contact.bounds - model.dips[0]
    rng = np.random.default_rng(3)
    forced = rng.choice(proxy.count, 10, replace=False)
    coarse = base + 1.0  # every point clear ...
    coarse[forced] = -rng.uniform(0.1, 1.0, 10)  # ... but 10
    monkeypatch.setattr(analytic, "REFINED_POINTS", 10)
    cells = {(i + di, j + dj) for k in forced for i, j in [divmod(int(k), m2)] for di in (-1, 0) for dj in (-1, 0)}
    cells = np.array(sorted(c for c in cells if 0 <= c[0] < m1 - 1 and 0 <= c[1] < m2 - 1))
    expected = min(refined_clearance(shell, q, proxy, cells, gap, sphere.radius).min(), np.delete(coarse, forced).min())
    assert model._clearance(sphere, coarse, x, 0.0) == pytest.approx(expected, rel=1e-12)
    monkeypatch.setattr(analytic, "REFINED_POINTS", 9)
    assert model._clearance(sphere, coarse, x, 0.0) == coarse.min()
    every = base - 10.0  # every point below 0
    all_cells = np.array([(i, j) for i in range(m1 - 1) for j in range(m2 - 1)])
    monkeypatch.setattr(analytic, "REFINED_POINTS", proxy.count)
    whole = refined_clearance(shell, q, proxy, all_cells, gap, sphere.radius).min()
    assert model._clearance(sphere, every, x, 0.0) == pytest.approx(whole, rel=1e-12)


def test_the_refined_certificate_is_its_sub_triangles_corner_gaps_less_their_bounds_and_dips():
    """refined_clearance of one cell is, recomputed here from its parts, the least over the 128
    sub-triangles of (their least corner gap - the chord bound of their sub-cell - flat_dip of the
    triangle); rectangle_bounds of the proxy's own cells equals cell_bounds; flat_dip is the cap
    height of the enclosing radius (an equilateral triangle of side 0.1 under rho = 0.2:
    0.2 - sqrt(0.04 - 0.1^2 / 3); half the longest edge for an obtuse one) and 0 on a plane."""
    from cosserat_fem.contact.certify import flat_dip, refined_clearance
    from cosserat_fem.contact.chordbound import rectangle_bounds
    from cosserat_fem.contact.proxy import grid_triangles

    shell, q, proxy, sphere, gap = _twisted_over_a_small_sphere()
    a1, a2 = proxy.A1[:, 0], proxy.A2[0, :]
    h1, h2 = np.diff(a1), np.diff(a2)
    whole = cell_bounds(shell, q, proxy)
    same = rectangle_bounds(shell, q, a1[:-1, None], a2[None, :-1], h1[:, None], h2[None, :])
    assert np.allclose(same, whole, rtol=1e-12, atol=0)
    i, j, r = 7, 1, 8
    s = np.arange(r + 1) / r
    G1, G2 = np.meshgrid(a1[i] + h1[i] * s, a2[j] + h2[j] * s, indexing="ij")
    X = shell.evaluate(q, G1, G2).reshape(-1, 3)
    faces = grid_triangles(r + 1, r + 1)
    sub_b = np.array([[rectangle_bounds(shell, q, G1[u, v], G2[u, v], h1[i] / r, h2[j] / r) for v in range(r)] for u in range(r)])
    expected = math.inf
    for f, face in enumerate(faces):
        u, v = divmod(f % (r * r), r)  # the sub-cell of the triangle (grid_triangles: lower halves, then upper)
        tri = X[face]
        expected = min(expected, gap(tri).min() - float(sub_b[u, v]) - float(flat_dip(sphere.radius, tri[None])[0]))
    assert refined_clearance(shell, q, proxy, [(i, j)], gap, sphere.radius)[0] == pytest.approx(expected, rel=1e-12)
    side = 0.1
    equilateral = np.array([[[0, 0, 0], [side, 0, 0], [side / 2, side * math.sqrt(3) / 2, 0]]])
    assert flat_dip(0.2, equilateral)[0] == pytest.approx(0.2 - math.sqrt(0.04 - side**2 / 3), rel=1e-12)
    obtuse = np.array([[[0, 0, 0], [0.2, 0, 0], [0.1, 0.01, 0]]])
    assert flat_dip(0.5, obtuse)[0] == pytest.approx(0.5 - math.sqrt(0.25 - 0.01), rel=1e-12)
    assert flat_dip(math.inf, obtuse)[0] == 0.0 and flat_dip(0.05, obtuse)[0] == math.inf


def test_the_barrier_with_margins_matches_finite_differences():
    """After a commit on a curved sheet over a sphere the margins (safety x chord bound + dip)
    are positive and fixed until the next commit: the barrier's gradient and Hessian of the
    dofs match central differences to 1e-6 relative."""
    shell, _, _, x0 = _near_sphere()
    sphere = Sphere((0.5, 0.5, -0.3), 0.3, mu=0.4)
    contact = Contact([sphere], dhat=0.08, stiffness=50.0, projected=False, guarantee=True, chord_margins=True)
    Problem(shell, loads=[Gravity((0, 0, -G))], contact=contact)
    contact.start(x0, 0.0)
    margins = contact.models[0].margins[0]
    assert np.min(margins) > 0 and contact.bounds.max() > 0
    x = x0.copy()
    B, _, g, H = contact.terms(x, 0.0, None)
    assert B > 0
    v = np.random.default_rng(5).standard_normal(x.size) * shell.dof_scale * 1e-3
    # a point at the activation distance (b'' is continuous there, b''' is not) makes the central
    # difference of the gradient O(h): measured 1.4e-5 relative at h = 1e-3, 1.4e-6 at 1e-4
    h = 1e-5
    (Bp, _, gp, _), (Bm, _, gm, _) = (contact.terms(x + s * h * v, 0.0, None, tangent=False) for s in (1, -1))
    assert abs((Bp - Bm) / (2 * h) - g @ v) <= 1e-6 * abs(g @ v)
    assert np.linalg.norm((gp - gm) / (2 * h) - H @ v) <= 1e-6 * np.linalg.norm(H @ v)
    assert math.isfinite(B)


def test_a_resting_sheet_keeps_its_dip_margin_over_many_commits():
    """The dip margin of a point resting on the barrier does not wear away from commit to commit.
    The stiff sheet of the test above, dropped from rest onto the small sphere and simulated for
    100 steps with the guarantee (the dip margin only, the default): at every accepted state the
    proxy's gap to the sphere stays above the dip h_p^2 / (8 rho). (With each commit capping
    the margin at 0.9 x the gap itself the margin fell towards 9 x the barrier's resting gap:
    measured 0.0048 at the smallest against the dip 0.0098.)"""
    shell = Shell(rectangle((0, 1), (0, 1), nodes=(5, 5)), Material(50.0, 1.0), mass=1.0, damping=2.0)
    sphere = Sphere((0.5 + 0.0625, 0.5 + 0.0625, -0.1 - 0.04), 0.1)
    centre = Pin(lambda a1, a2: np.isclose(a1, 0.5) & np.isclose(a2, 0.5), components="xy")
    contact = Contact([sphere], dhat=0.02, guarantee=True)
    problem = Problem(shell, constraints=[centre], loads=[Gravity((0, 0, -G))], contact=contact)
    dip = obstacle_dip(sphere, contact.proxy.spacing)
    gaps = []
    for state in problem.simulate(1.0, 0.01, every=0.01):
        gaps.append(float(sphere.distance(contact.proxy.points(state.dofs), 0.0, hessian=False)[0].min()))
    print(f"dip {dip:.4g}, proxy gaps: first {gaps[0]:.4g}, smallest {min(gaps):.4g}, last {gaps[-1]:.4g}")
    assert len(gaps) == 101 and dip > 0
    assert gaps[0] > 0.04 - 1e-12 and gaps[-1] < 0.5 * gaps[0]  # it came down onto the sphere
    assert min(gaps) > dip


def test_a_run_with_the_guarantee_resumes_from_its_checkpoint_file_as_if_uninterrupted(tmp_path):
    """The sheet dropped on the small sphere with the guarantee (dip and chord margins, friction):
    60 steps in one run, against 30 steps, a checkpoint file written and read back, and 30 more
    in a fresh problem (as ``cosserat-fem run --resume`` does). The checkpoint carries the contact's
    lagged margins, friction lag and statistics: the final dofs are the same bit for bit, and so
    are the summary's clearance, misses and margin work. (Without them the resumed run reset
    its margins and friction lag: measured 4.3e-4 in the dofs, of order 1.)"""
    from cosserat_fem.output import load_checkpoint, save_checkpoint

    def problem():
        shell = Shell(rectangle((0, 1), (0, 1), nodes=(5, 5)), Material(50.0, 1.0), mass=1.0, damping=2.0)
        sphere = Sphere((0.5 + 0.0625, 0.5 + 0.0625, -0.1 - 0.04), 0.1, mu=0.3)
        centre = Pin(lambda a1, a2: np.isclose(a1, 0.5) & np.isclose(a2, 0.5), components="xy")
        contact = Contact([sphere], dhat=0.02, guarantee=True, chord_margins=True)
        return Problem(shell, constraints=[centre], loads=[Gravity((0, 0, -G))], contact=contact)

    whole = problem()
    end = list(whole.simulate(0.6, 0.01, every=0.3))[-1]
    first = problem()
    middle = list(first.simulate(0.3, 0.01, every=0.3))[-1]
    model = first.contact.models[0]
    assert model.lag[0] is not None and model.lag[0]["rows"].size > 0  # resting on the sphere, friction lagged
    save_checkpoint(tmp_path, middle.checkpoint, entries=[], settings={})
    checkpoint, _, _ = load_checkpoint(tmp_path)
    assert "contact" in checkpoint.loads
    second = problem()
    resumed = list(second.simulate(0.6, 0.01, every=0.3, resume=checkpoint))[-1]
    difference = float(np.abs(resumed.dofs - end.dofs).max())
    print(f"resumed against uninterrupted: dofs differ by {difference:.3g}")
    assert resumed.t == end.t == 0.6 and difference == 0.0
    a, b = whole.contact.summary(end.dofs, end.t), second.contact.summary(resumed.dofs, resumed.t)
    for key in ("clearance_obstacles", "guarantee_misses", "margin_work", "min_distance_obstacles"):
        assert a[key] == b[key], key
    assert whole.contact.models[0].margins[0].max() > 0


def test_a_checkpoint_of_another_contact_setup_is_refused_by_name(tmp_path):
    """A checkpoint's contact state restored into a problem with another obstacle count, another
    proxy, or no contact: one clear error, and nothing half restored."""
    import pytest

    from cosserat_fem.errors import ContactError, LoadError

    def problem(spheres=1, per_element=None, contact=True):
        shell = Shell(rectangle((0, 1), (0, 1), nodes=(5, 5)), Material(50.0, 1.0), mass=1.0)
        obstacles = [Sphere((0.5, 0.5 + k, -0.2), 0.1) for k in range(spheres)]
        kw = {} if per_element is None else {"per_element": per_element}
        c = Contact(obstacles, dhat=0.02, guarantee=True, **kw) if contact else None
        return Problem(shell, loads=[Gravity((0, 0, -G))], contact=c)

    run = problem()
    last = list(run.simulate(0.02, 0.01, every=0.02))[-1]
    saved = last.checkpoint.loads
    for other, match in (
        (problem(spheres=2), "does not match|more obstacles|margins"),
        (problem(per_element=3), "another shell or proxy|proxy points"),
    ):
        before = dict(other.contact.__dict__)
        with pytest.raises(ContactError, match=match):
            other.restore_load_states(saved)
        assert other.contact._restored is False and other.contact.time == before["time"]
    with pytest.raises(LoadError, match="written by a run with contact"):
        problem(contact=False).restore_load_states(saved)


def test_the_built_in_obstacle_scenarios_run_with_the_whole_guarantee_and_a_file_can_turn_its_parts(tmp_path):
    """guarantee = true in a file brings the chord margins with it (chord_margins = false keeps
    only the dip); the built-in obstacle scenarios carry it, and their tables start the cloth
    outside the dip margin: the barrier sees a gap above the 0.4 (4 mm) of the files before."""
    from pathlib import Path

    import pytest

    from cosserat_fem.errors import ScenarioError
    from cosserat_fem.scenarios import build, load_scenario

    for name, gap in (("tablecloth", 0.4), ("square-tablecloth", 0.4), ("tablecloth-si", 0.004)):  # tablecloth-si: 7.5 mm below since it has self-contact (2026-12-18)
        sc = load_scenario(name)
        assert sc.contact["guarantee"] and sc.contact["chord_margins"], name
        shell, problem, x0 = sc.build()
        c = problem.contact
        obstacle = c.models[0].obstacles[0]
        raw = obstacle.distance(c.proxy.points(x0), 0.0, hessian=False)[0].min() - c.offset
        assert raw - c.models[0].dips[0] > gap, name  # the gap the barrier sees at the start
    for name in ("sphere-drape", "sliding", "mesh-drape"):
        assert load_scenario(name).contact["guarantee"], name
    # on by default in files since 2026-12-18: the self-contact scenarios measure their clearance too,
    # and a file turns it off
    assert load_scenario("handkerchief").contact["guarantee"]
    off = tmp_path / "off.toml"
    off.write_text((Path(build.__file__).parent / "handkerchief.toml").read_text().replace("self = true", "self = true\nguarantee = false"))
    assert not load_scenario(off).contact["guarantee"]
    src = (Path(build.__file__).parent / "sphere-drape.toml").read_text()
    assert "guarantee = true" in src
    for extra, margins in (("", True), ("chord_margins = false\n", False)):
        path = tmp_path / f"s{int(margins)}.toml"
        path.write_text(src.replace("guarantee = true", "guarantee = true\n" + extra))
        sc = load_scenario(path)
        assert sc.contact["chord_margins"] is margins
        assert sc.make_contact().chord_margins is margins
    path.write_text(src.replace("guarantee = true", "guarantee = true\nchord_margins = 1"))
    with pytest.raises(ScenarioError, match="chord_margins"):
        load_scenario(path)


def test_the_validations_frame_clearance_is_below_the_true_gap():
    """validation.contact_runs.surface_clearance (the surface sampled 4 x finer than the proxy,
    minus that sampling's measured chord error and dip: the frames' obstacle check) on the
    twisted sheet over the small sphere: below the true gap (the surface sampled 64 x per
    element) and within the 4 x finer sampling's dip + chord error of it."""
    from cosserat_fem.sampling import sample_grid
    from validation.contact_runs import surface_clearance

    shell, q, _, sphere, gap = _twisted_over_a_small_sphere()
    contact = Contact([sphere], dhat=0.02, per_element=2)
    Problem(shell, loads=[Gravity((0, 0, -G))], contact=contact)
    got = surface_clearance(shell, q, contact, 0.0, 2)
    A1, A2 = sample_grid(shell, 64)
    true = float(gap(shell.evaluate(q, A1, A2).reshape(-1, 3)).min())
    slack = obstacle_dip(sphere, contact.proxy.spacing / 4) + chord_error(shell, q, 8, fine=2)
    print(f"frame clearance {got:.5g}, true gap {true:.5g}, slack {slack:.3g}")
    assert true - slack - 1e-12 <= got <= true
