"""Triangulated obstacles (cosserat_fem.contact.MeshObstacle, through ipctk): the same rest state
as the analytic obstacle they mesh, the weight carried, derivatives against finite differences,
bad input, and the scenario key type = "mesh"."""

import math

import numpy as np
import pytest
from test_contact import G, sheet

from cosserat_fem import Gravity, Pin, Problem
from cosserat_fem.contact import Box, Contact, MeshObstacle, Plane
from cosserat_fem.contact.trisurface import surface_distance, winding_number
from cosserat_fem.errors import ContactError, CosseratError, ScenarioError
from cosserat_fem.scenarios import load_scenario

DHAT = 0.01


def box_mesh(lo, hi):
    """The 8 vertices and 12 outward triangles of the box [lo, hi]."""
    V = np.array([[x, y, z] for z in (lo[2], hi[2]) for y in (lo[1], hi[1]) for x in (lo[0], hi[0])], float)
    F = [[0, 2, 1], [1, 2, 3], [4, 5, 6], [5, 7, 6], [0, 1, 4], [1, 5, 4]]
    F += [[2, 6, 3], [3, 6, 7], [0, 4, 2], [2, 4, 6], [1, 3, 5], [3, 7, 5]]
    return V, np.array(F)


def resting(obstacle):
    """Static: the 1 x 1 sheet of test_contact's plane test (mass 1, g = 9.81, held in-plane at
    two nodes) resting on ``obstacle``; returns (state, the obstacle model's report)."""
    shell = sheet()
    corners = Pin(lambda a1, a2: np.isclose(a2, 0) & (np.isclose(a1, 0) | np.isclose(a1, 1)), components="xy")
    contact = Contact([obstacle], dhat=DHAT, guarantee=False)  # the distances alone (no dip, no margins)
    problem = Problem(shell, constraints=[corners], loads=[Gravity((0, 0, -G))], contact=contact)
    state = problem.solve_static(load_steps=1)
    return state, contact.report(state.dofs)["models"][0]


@pytest.mark.parametrize("kind", ["plane", "box"])
def test_a_sheet_on_a_meshed_plane_or_box_rests_as_on_the_analytic_one_and_carries_its_weight(kind):
    """The meshed plane (2 triangles, its diagonal under the sheet) and the meshed box (12
    triangles, the sheet on its top) against Plane and Box (rounding 0) at the same height: the
    proxy points' barrier is on their exact distance to the triangles, and the obstacle's flat
    edges and corners carry no weight, so the rest states agree to the Newton tolerance
    (measured: positions 9e-13 apart, of a gap of 8e-3), the total contact force
    equals the weight to 1e-6 and has no lateral part, and no proxy point touches."""
    z = -0.5 * DHAT
    if kind == "plane":
        analytic = Plane((0, 0, z), (0, 0, 1))
        V, F = np.array([[-1, -1, z], [2, -1, z], [2, 2, z], [-1, 2, z]], float), np.array([[0, 1, 2], [0, 2, 3]])
    else:
        analytic = Box((0.5, 0.5), (1.0, 1.0), z, depth=1.0 + z)
        V, F = box_mesh([-0.5, -0.5, -1.0], [1.5, 1.5, z])
    s0, r0 = resting(analytic)
    s1, r1 = resting(MeshObstacle(vertices=V, faces=F, name=f"meshed {kind}"))
    gap = r0["min_distance"]
    print(f"{kind}: positions apart {np.abs(s0.x - s1.x).max():.2e}, gap {gap:.4g}, force {r1['normal_force']}")
    assert np.abs(s0.x - s1.x).max() <= 1e-4 * gap
    assert abs(r1["normal_force"][2] - G) <= 1e-6 * G and np.abs(r1["normal_force"][:2]).max() <= 1e-9 * G
    assert 0 < r1["min_distance"] < DHAT and abs(r1["min_distance"] - gap) <= 1e-4 * gap


def test_mesh_barrier_and_friction_gradient_and_hessian_match_finite_differences():
    """A 5 x 5 sheet bent over the edge of a meshed box (proxy points nearest to its top face, its
    edge and corners), friction lagged at x0 and a sliding slip: g . v and H v of the
    barrier + friction energy against central differences, to 1e-6 relative (the Hessian without
    the PSD projection: the clamped one differs where the projection acts)."""
    shell = sheet()
    V, F = box_mesh([-1.0, -1.0, -1.0], [0.55, 2.0, -0.03])
    box = MeshObstacle(vertices=V, faces=F, mu=0.4, name="box")
    contact = Contact([box], dhat=0.08, stiffness=50.0, projected=False)
    Problem(shell, loads=[Gravity((0, 0, -G))], contact=contact)
    x0 = shell.interpolate(lambda a1, a2: (a1, a2, 0.01 - 0.3 * np.maximum(a1 - 0.5, 0) ** 2))
    contact.start(x0, 0.0)
    dt = 0.01
    slip = np.zeros_like(x0)
    slip[shell.dof_index(np.arange(shell.node_count), (0,), (1,))] = 1.0
    x = x0 + 50 * contact.eps_v * dt * slip
    B, D, g, H = contact.terms(x, 0.0, dt)
    assert B > 0 and D > 0
    v = np.random.default_rng(5).standard_normal(x.size) * shell.dof_scale * 1e-3
    h = 1e-4

    def energy_and_gradient(y):
        b, d, grad, _ = contact.terms(y, 0.0, dt, tangent=False)
        return b + d, grad

    (Ep, gp), (Em, gm) = energy_and_gradient(x + h * v), energy_and_gradient(x - h * v)
    assert abs((Ep - Em) / (2 * h) - g @ v) <= 1e-6 * abs(g @ v)
    assert np.linalg.norm((gp - gm) / (2 * h) - H @ v) <= 1e-6 * np.linalg.norm(H @ v)


def test_surface_distance_and_winding_number_of_a_box():
    """Exact distances to the box [0, 1]^3 (outside: to a face, an edge, a corner; inside: to the
    nearest face) and its winding number (1 inside, 0 outside)."""
    V, F = box_mesh([0, 0, 0], [1, 1, 1])
    x = np.array([[0.5, 0.5, 1.5], [1.5, 1.5, 0.5], [2, 2, 2], [0.5, 0.5, 0.9], [0.2, 0.5, 0.5]])
    d, _ = surface_distance(x, V, F)
    assert np.allclose(d, [0.5, math.sqrt(0.5), math.sqrt(3), 0.1, 0.2], atol=1e-12)
    assert np.allclose(winding_number(x, V, F), [0, 0, 0, 1, 1], atol=1e-9)


def test_bad_mesh_input_gets_one_line_errors(tmp_path):
    with pytest.raises(ContactError, match=r"mesh file '.*nothing.obj' does not exist"):
        MeshObstacle(tmp_path / "nothing.obj")
    junk = tmp_path / "junk.stl"
    junk.write_bytes(b"\x00\x01 not a mesh at all")
    with pytest.raises(ContactError, match=r"cannot read mesh file '.*junk.stl'"):
        MeshObstacle(junk)
    V = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [0, -1, 0], [0, 0, 1]], float)
    with pytest.raises(ContactError, match="not manifold: 1 edge"):  # three triangles on the edge 0-1
        MeshObstacle(vertices=V, faces=[[0, 1, 2], [1, 0, 3], [0, 1, 4]])
    with pytest.raises(ContactError, match="1 degenerate triangle"):
        MeshObstacle(
            vertices=np.array([[0, 0, 0], [1, 0, 0], [2, 0, 0], [0, 1, 0]], float), faces=[[0, 1, 2], [0, 1, 3]]
        )
    with pytest.raises(ContactError, match="mu must be a finite number >= 0"):
        MeshObstacle(vertices=V, faces=[[0, 1, 2]], mu=-1)
    # a closed box reaching 0.05 above the flat sheet: named, with the depth
    Vb, Fb = box_mesh([0.2, 0.2, -1.0], [0.6, 0.6, 0.05])
    problem = Problem(
        sheet(), contact=Contact([MeshObstacle(vertices=Vb, faces=Fb, name="crate")], dhat=DHAT, stiffness=1.0)
    )
    with pytest.raises(
        ContactError, match=r"obstacle 'crate' overlaps the cloth at t = 0: .* deepest by 0\.05 "
    ) as err:
        next(iter(problem.simulate(1.0, 0.1)))
    assert "\n" not in str(err.value)


def test_scenario_files_read_mesh_obstacles_relative_to_the_file(tmp_path):
    """mesh-drape's ball (a built-in's mesh, shipped with the package) and a scenario of one's
    own with a mesh file beside it, scaled and moved; a bad file is a ScenarioError naming the entry."""
    shell, problem, x0 = load_scenario("mesh-drape").build(nodes=(6, 6))
    mesh = next(o for o in problem.contact.obstacles if isinstance(o, MeshObstacle))
    assert mesh.name == "ball" and len(mesh.faces) == 1280 and mesh.closed and mesh.mu == 0.4
    assert np.allclose(np.linalg.norm(mesh.vertices - [20.0, 20.0, -10.4], axis=1), 10.0)
    V, F = box_mesh([0, 0, 0], [1, 1, 1])
    (tmp_path / "m").mkdir()
    (tmp_path / "m" / "cube.obj").write_text(
        "".join(f"v {x:g} {y:g} {z:g}\n" for x, y, z in V) + "".join(f"f {a + 1} {b + 1} {c + 1}\n" for a, b, c in F)
    )
    scenario = tmp_path / "own.toml"
    body = (
        "[mesh]\nsize = [1.0, 1.0]\nnodes = [4, 4]\n[material]\neta = 10.0\nxi = 0.01\n[body]\nmass = 1.0\n"
        '[[loads]]\ntype = "gravity"\ng = [0.0, 0.0, -1.0]\n[contact]\ndhat = 0.01\n[time]\nt_end = 1.0\ndt = 0.1\n'
        '[[obstacles]]\ntype = "mesh"\nname = "cube"\nfile = "m/cube.obj"\nscale = 0.5\ntranslate = [0.25, 0.25, -0.51]\n'
    )
    scenario.write_text(body)
    sc = load_scenario(scenario)
    _, problem, _ = sc.build()
    cube = problem.contact.obstacles[0]
    assert np.allclose(cube.vertices.min(axis=0), [0.25, 0.25, -0.51]) and np.allclose(
        cube.vertices.max(axis=0), [0.75, 0.75, -0.01]
    )
    scenario.write_text(body.replace("m/cube.obj", "m/none.obj"))
    with pytest.raises(ScenarioError, match=r"obstacles\[0\].*does not exist") as err:
        load_scenario(scenario)
    assert "\n" not in str(err.value)


def test_a_shown_builtin_finds_its_shipped_mesh_from_any_folder(tmp_path):
    """`cosserat-fem show mesh-drape > file.toml` in another folder: the relative meshes/ball.obj is
    not next to the file, so the shipped one is read; a file next to the scenario comes first."""
    from cosserat_fem.scenarios import builtin_text, load_scenario

    path = tmp_path / "md.toml"
    path.write_text(builtin_text("mesh-drape"))
    _, problem, _ = load_scenario(str(path)).build(nodes=(4, 4))
    assert problem.contact is not None and problem.contact.obstacles
    (tmp_path / "meshes").mkdir()
    (tmp_path / "meshes" / "ball.obj").write_text("not a mesh\n")  # a local file of that name wins, and is read
    with pytest.raises(CosseratError, match="ball.obj"):
        load_scenario(str(path)).build(nodes=(4, 4))
