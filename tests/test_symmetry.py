"""Symmetry planes: a quarter model equals the full model, on rectangles and on triangles, for a
flat plate and for a curved shell; bad symmetry planes are refused by name."""

import numpy as np
import pytest

import cosserat_fem as cf
from cosserat_fem.fem.trishell import TriShell
from cosserat_fem.meshes import polygon
from cosserat_fem.trimesh import TriMesh

MATERIAL = cf.Material.isotropic(1.0e4, 0.3, 0.02)


class Dome:
    """r0 = (a1, a2, 0.2 sin(pi a1) sin(pi a2)) on [0, 1]^2: symmetric about x = 0.5 and y = 0.5."""

    def __call__(self, a1, a2):
        return a1, a2 + 0 * a1, 0.2 * np.sin(np.pi * a1) * np.sin(np.pi * a2)

    def jet(self, a1, a2):
        s1, c1, s2, c2 = np.sin(np.pi * a1), np.cos(np.pi * a1), np.sin(np.pi * a2), np.cos(np.pi * a2)
        k = 0.2 * np.pi
        z = {(0, 0): 0.2 * s1 * s2, (1, 0): k * c1 * s2, (0, 1): k * s1 * c2}
        z.update({(2, 0): -k * np.pi * s1 * s2, (1, 1): k * np.pi * c1 * c2, (0, 2): -k * np.pi * s1 * s2})
        zero, one = 0 * a1, 1 + 0 * a1
        xy = {(0, 0): (a1, a2 + zero), (1, 0): (one, zero), (0, 1): (zero, one)}
        return {pq: np.stack([*xy.get(pq, (zero, zero)), z[pq]], axis=-1) for pq in z}


def _near(v):
    return lambda a1, a2: np.isclose(a1, v[0]) if v[1] is None else np.isclose(a2, v[1])


def _solve(shell, constraints, q=-1.0):
    problem = cf.Problem(shell, constraints=constraints, loads=[cf.SurfaceLoad((0.0, 0.0, q))])
    state = problem.solve_static(load_steps=1, tolerance=1e-11)
    return state, float(shell.evaluate(state, np.array(0.5), np.array(0.5))[2])


def _supports(quarter):
    edges = [_near((0.0, None)), _near((None, 0.0))]
    if not quarter:
        edges += [_near((1.0, None)), _near((None, 1.0))]
    where = lambda a1, a2: np.any([e(a1, a2) for e in edges], axis=0)  # noqa: E731
    held = [cf.Clamp(where)]
    if quarter:
        held += [cf.Symmetry(_near((0.5, None)), "x"), cf.Symmetry(_near((None, 0.5)), "y")]
    return held


def _mirror(mesh):
    """The quarter mesh of [0, 0.5]^2 reflected about a1 = 0.5 and a2 = 0.5: a mesh of [0, 1]^2
    that is mirror-symmetric, so that the full model's solution is exactly symmetric."""
    pts, tris = [mesh.points], [mesh.triangles]
    for flip in ((True, False), (False, True), (True, True)):
        p = mesh.points.copy()
        for axis, f in enumerate(flip):
            if f:
                p[:, axis] = 1.0 - p[:, axis]
        pts.append(p)
        t = mesh.triangles[:, ::-1] if sum(flip) == 1 else mesh.triangles  # a reflection turns them over
        tris.append(t + sum(len(q) for q in pts[:-1]))
    p = np.concatenate(pts)
    key = np.round(p * 1e9).astype(np.int64)
    _, first, inverse = np.unique(key, axis=0, return_index=True, return_inverse=True)
    return TriMesh(p[first], inverse.ravel()[np.concatenate(tris)], name="mirrored square")


@pytest.mark.parametrize("rest", [None, Dome()], ids=["plate", "dome"])
@pytest.mark.parametrize("element", ["rectangles", "triangles"])
def test_quarter_model_equals_full_model(element, rest):
    if element == "rectangles":
        full = cf.Shell(cf.rectangle((0, 1), (0, 1), nodes=(9, 9)), MATERIAL, rest=rest)
        quarter = cf.Shell(cf.rectangle((0, 0.5), (0, 0.5), nodes=(5, 5)), MATERIAL, rest=rest)
    else:
        q_mesh = polygon([[0, 0], [0.5, 0], [0.5, 0.5], [0, 0.5]], size=0.15)
        full = TriShell(_mirror(q_mesh), MATERIAL, rest=rest)
        quarter = TriShell(q_mesh, MATERIAL, rest=rest)
    s_full, w_full = _solve(full, _supports(quarter=False))
    s_quarter, w_quarter = _solve(quarter, _supports(quarter=True))
    assert abs(w_full) > 1e-4
    assert w_quarter == pytest.approx(w_full, rel=1e-8)
    assert 4 * quarter.energy(s_quarter.dofs) == pytest.approx(full.energy(s_full.dofs), rel=1e-8)


def test_bad_symmetry_planes_are_refused_by_name():
    sheared = lambda a1, a2: (a1 + 0.1 * a2, a2, 0 * a1)  # noqa: E731  the line a1 = 0.5 is not x = const
    shell = cf.Shell(cf.rectangle((0, 1), (0, 1), nodes=(5, 5)), MATERIAL, rest=sheared)
    with pytest.raises(cf.errors.ConstraintError, match="do not lie in one plane x = const"):
        cf.Symmetry(_near((0.5, None)), "x").dofs(shell)
    with pytest.raises(cf.errors.ConstraintError, match="along x, y or z"):
        cf.Symmetry(_near((0.5, None)), (1.0, 1.0, 0.0))
    with pytest.raises(cf.errors.ConstraintError, match="selects no node"):
        cf.Symmetry(_near((7.0, None)), "x").dofs(shell)
    # a triangle's symmetry line meeting the boundary at 60 degrees
    tri = TriShell(polygon([[0, 0], [1, 0], [0.5, np.sqrt(3) / 2]], size=0.3), MATERIAL)
    with pytest.raises(cf.errors.ConstraintError, match="at right angles"):
        cf.Symmetry(lambda a1, a2: np.isclose(a2, 0.0), "y").dofs(tri)


def test_symmetry_in_a_scenario_file(tmp_path):
    from cosserat_fem.scenarios import load_scenario

    text = """
[mesh]
size = [0.5, 0.5]
nodes = [5, 5]
[material]
model = "isotropic"
young = 1.0e4
poisson = 0.3
thickness = 0.02
[body]
mass = 1.0
[[constraints]]
type = "clamp"
where = { edge = ["a1_min", "a2_min"] }
[[constraints]]
type = "symmetry"
where = { edge = "a1_max" }
normal = "x"
[time]
t_end = 1.0
dt = 1.0
"""
    path = tmp_path / "quarter.toml"
    path.write_text(text)
    shell, problem, _ = load_scenario(str(path)).build()
    line = np.flatnonzero(np.isclose(shell.grid.nodes()[:, 0], 0.5))
    assert np.all(np.isin(shell.dof_index(line, (0,), (0,)), problem.fixed))  # x held on the plane
    assert np.all(np.isin(shell.dof_index(line, (1,), (1, 2)), problem.fixed))  # slopes across of y, z
    path.write_text(text.replace('normal = "x"', 'normal = "q"'))
    with pytest.raises(cf.errors.ScenarioError, match="normal = 'q' is not allowed"):
        load_scenario(str(path))
