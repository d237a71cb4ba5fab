"""Periodic seams on triangle meshes: a closed tube has no seam."""

import numpy as np
import pytest

import cosserat_fem as cf
from cosserat_fem.errors import MeshError
from cosserat_fem.fem.trishell import TriShell
from cosserat_fem.meshes import periodic, triangulated_rectangle
from cosserat_fem.trimesh import TriMesh

R, LENGTH = 1.0, 1.5
MATERIAL = cf.Material.isotropic(1.0e4, 0.3, 0.01)


class Tube:
    """r0 = (R cos a1, R sin a1, a2), a1 the angle in [0, 2 pi]."""

    def __call__(self, a1, a2):
        return R * np.cos(a1), R * np.sin(a1), a2 + 0 * a1

    def jet(self, a1, a2):
        c, s, z = np.cos(a1), np.sin(a1), 0 * a1
        v = lambda *x: np.stack(np.broadcast_arrays(*x), axis=-1)  # noqa: E731
        return {
            (0, 0): v(R * c, R * s, a2 + z),
            (1, 0): v(-R * s, R * c, z),
            (0, 1): v(z, z, 1 + z),
            (2, 0): v(-R * c, -R * s, z),
            (1, 1): v(z, z, z),
            (0, 2): v(z, z, z),
        }


def _tube(n1=17, n2=6):
    mesh = periodic(triangulated_rectangle((0, 2 * np.pi), (0, LENGTH), nodes=(n1, n2)), (2 * np.pi, 0.0))
    return TriShell(mesh, MATERIAL, rest=Tube())


def test_the_seam_closes_the_mesh():
    shell = _tube()
    m = shell.mesh
    assert m.node_count == 16 * 6  # the column at 2 pi is the column at 0
    assert np.all(np.isclose(m.points[m.boundary_nodes, 1], 0.0) | np.isclose(m.points[m.boundary_nodes, 1], LENGTH))
    assert m.area() == pytest.approx(2 * np.pi * LENGTH)
    assert shell.rest_area() == pytest.approx(2 * np.pi * R * LENGTH, rel=1e-6)
    assert abs(shell.energy(shell.rest_dofs)) < 1e-20


@pytest.mark.parametrize("make", ["triangles", "rectangles"])
def test_no_seam_in_the_energy(make):
    """A smooth, non-symmetric deformation and the same one turned by one, three and seven
    columns (so that its features cross the seam) have the same energy, and the energy is
    invariant under a rotation about the axis; on the periodic triangle mesh and on the periodic
    Hermite rectangle. (An open mesh passes this too for a periodic field; the pressure tests
    below are the ones an open seam fails.)"""
    shell = _tube() if make == "triangles" else _hermite_tube()
    h = 2 * np.pi / 16

    def state(shift):
        def shape(a1, a2):
            b = a1 + shift
            w = 0.05 * np.cos(2 * b) * (1 + a2) + 0.03 * np.sin(3 * b) * a2**2
            return (R + w) * np.cos(a1), (R + w) * np.sin(a1), a2 + 0.02 * np.sin(b)

        return shell.interpolate(shape)

    E0 = shell.energy(state(0.0))
    assert E0 > 1e-6
    for k in (1, 3, 7):
        assert shell.energy(state(k * h)) == pytest.approx(E0, rel=1e-9)
    x = state(0.0)
    phi = 0.377
    Rz = np.array([[np.cos(phi), -np.sin(phi), 0], [np.sin(phi), np.cos(phi), 0], [0, 0, 1]])
    assert shell.energy((x.reshape(-1, 3) @ Rz.T).ravel()) == pytest.approx(E0, rel=1e-12)


def test_tube_under_internal_pressure_stays_round():
    """A dead radial load p per unit rest area on a tube with free ends: every ring stays a
    circle (to 1e-6 of the radial growth), which away from the ends is the membrane value
    p R^2 / (E t). Measured: the same tube with the seam left open (a slit tube) opens up, its
    radius varying by 3e5 times the growth."""
    shell = _tube(17, 7)
    p = 1e-3
    E, t = 1.0e4, 0.01
    load = cf.SurfaceLoad(lambda a1, a2: np.stack([p * np.cos(a1), p * np.sin(a1), 0 * a1], axis=-1))
    at = lambda a1, a2: lambda x1, x2: np.isclose(x1, a1) & np.isclose(x2, a2)  # noqa: E731
    constraints = [  # rigid motions only: the held nodes move freely in the radial direction
        cf.Pin(lambda a1, a2: np.isclose(a2, 0.0), components="z"),
        cf.Pin(at(0.0, 0.0), components="y"),
        cf.Pin(at(np.pi / 2, 0.0), components="x"),
    ]
    state = cf.Problem(shell, constraints=constraints, loads=[load]).solve_static(load_steps=1, tolerance=1e-11)
    x = shell.positions(state.dofs)
    radius = np.hypot(x[:, 0], x[:, 1])
    growth = p * R**2 / (E * t)
    rings = shell.mesh.points[:, 1]
    for z in np.unique(np.round(rings, 12)):
        ring = radius[np.isclose(rings, z)]
        assert np.ptp(ring) < 1e-6 * growth
    middle = radius[np.isclose(rings, LENGTH / 2)].mean() - R
    assert middle == pytest.approx(growth, rel=5e-3)


def test_seams_whose_nodes_do_not_match_are_refused():
    base = triangulated_rectangle((0, 2 * np.pi), (0, LENGTH), nodes=(9, 5))
    pts = base.points.copy()
    k = int(np.flatnonzero(np.isclose(pts[:, 0], 2 * np.pi) & np.isclose(pts[:, 1], LENGTH / 2))[0])
    pts[k, 1] += 0.05
    with pytest.raises(MeshError, match="seam's nodes do not match: node"):
        periodic(TriMesh(pts, base.triangles), (2 * np.pi, 0.0))
    with pytest.raises(MeshError, match="do not match"):
        periodic(base, (2 * np.pi - 0.1, 0.0))


# ------------------------------------------------------------------ Hermite rectangles, periodic
def _hermite_tube(n1=17, n2=6, periodic="a1"):
    mesh = cf.rectangle((0, 2 * np.pi), (0, LENGTH), nodes=(n1, n2), periodic=periodic)
    return cf.Shell(mesh, MATERIAL, rest=Tube())


def test_a_periodic_rectangle_closes_its_seam():
    shell = _hermite_tube()
    n1, n2 = shell.grid.shape
    images = shell.grid.seam_images().reshape(n1, n2)
    assert images[-1].all() and not images[:-1].any()  # the column at 2 pi stands for the column at 0
    assert shell.elements.max() < (n1 - 1) * n2  # no element uses an image: the tube is closed
    assert shell.seam_dofs.size == 12 * n2
    assert shell.rest_area() == pytest.approx(2 * np.pi * R * LENGTH, rel=1e-4)  # 16 cubic arcs of the circle
    assert abs(shell.energy(shell.rest_dofs)) < 1e-20
    x = shell.rest_dofs.copy()
    x[: 12 * n2] += 0.1  # move the first column: its images follow in positions()
    X = shell.positions(x).reshape(n1, n2, 3)
    assert np.array_equal(X[-1], X[0])
    problem = cf.Problem(shell, constraints=[cf.Pin(lambda a1, a2: np.isclose(a2, 0.0))])
    assert set(shell.seam_dofs) <= set(problem.fixed) and not set(shell.seam_dofs) & set(problem.held)
    # a selection on the seam's far side selects the near side: the nodes at a1 = 2 pi are those at 0
    far = cf.Pin(lambda a1, a2: np.isclose(a1, 2 * np.pi)).dofs(shell)
    near = cf.Pin(lambda a1, a2: np.isclose(a1, 0.0)).dofs(shell)
    assert np.array_equal(far, near) and far.max() < 12 * n2


def _pressurised(shell):
    p = 1e-3
    load = cf.SurfaceLoad(lambda a1, a2: np.stack([p * np.cos(a1), p * np.sin(a1), 0 * a1], axis=-1))
    at = lambda a1, a2: lambda x1, x2: np.isclose(x1, a1) & np.isclose(x2, a2)  # noqa: E731
    constraints = [  # rigid motions only
        cf.Pin(lambda a1, a2: np.isclose(a2, 0.0), components="z"),
        cf.Pin(at(0.0, 0.0), components="y"),
        cf.Pin(at(np.pi / 2, 0.0), components="x"),
    ]
    state = cf.Problem(shell, constraints=constraints, loads=[load]).solve_static(load_steps=1, tolerance=1e-11)
    x = shell.positions(state.dofs).reshape(*shell.grid.shape, 3)
    return np.hypot(x[..., 0], x[..., 1]), p * R**2 / (1.0e4 * 0.01)


def test_a_periodic_rectangle_tube_under_internal_pressure_stays_round():
    """Every ring of the closed tube stays a circle (to 1e-6 of the radial growth), which in the
    middle is the membrane value p R^2 / (E t). (Measured: the same grid left open, a slit tube
    whose two edges meet at the rest state, opens up under the same load: its rings' radii vary by
    3.2e5 times the growth, on 2026-12-17; its solve takes 10 times the closed tube's, so it is not
    repeated here.)"""
    radius, growth = _pressurised(_hermite_tube(17, 7))
    assert np.ptp(radius, axis=0).max() < 1e-6 * growth
    assert radius[:, 3].mean() - R == pytest.approx(growth, rel=5e-3)


def test_periodic_seams_that_do_not_close_are_refused():
    with pytest.raises(MeshError, match="periodic seam does not close: the rest shape at node \\(16, 0\\)"):
        cf.Shell(cf.rectangle((0, 6.0), (0, LENGTH), nodes=(17, 6), periodic="a1"), MATERIAL, rest=Tube())
    with pytest.raises(MeshError, match="periodic seam does not close"):  # a flat sheet is no tube
        cf.Shell(cf.rectangle((0, 1.0), (0, 1.0), nodes=(5, 5), periodic="a2"), MATERIAL)
    with pytest.raises(MeshError, match="periodic must be None, 'a1', 'a2'"):
        cf.rectangle(nodes=(5, 5), periodic="a3")
    with pytest.raises(MeshError, match="at least 4 nodes along it"):
        cf.rectangle(nodes=(3, 5), periodic="a1")
    from cosserat_fem.fd import FDShell

    with pytest.raises(MeshError, match="finite-difference reference runs on open grids only"):
        FDShell(cf.rectangle((0, 2 * np.pi), (0, LENGTH), nodes=(17, 6), periodic="a1"), MATERIAL, rest=Tube())


def test_the_crossing_check_sees_no_seam_on_a_closed_tube():
    """The independent crossing counter on a tube's sampled surface (contact.intersections):
    the two copies of each seam sample, one per side, used to come out of ``TriMesh.sample`` apart
    (merged by parameter coordinates) and evaluate 1e-15 apart, and on the unit cylinder
    interpolated on 13 x 7 nodes the orientation tests counted 6 and 10 crossing pairs among them
    at 2 and 4 samples per triangle (measured 2026-12-18). Merged by the mesh's topology, the
    closed tube has none, its sample has one point per seam sample (as many points as the open
    strip less one column), and the tube with a figure-eight section, which crosses itself along
    its axis, has crossings."""
    from cosserat_fem.contact.intersections import crossing_pairs, sampled_surface

    n1, n2 = 13, 7
    shell = TriShell(
        periodic(triangulated_rectangle((0, 2 * np.pi), (0, 1.0), nodes=(n1, n2)), (2 * np.pi, 0.0)), MATERIAL
    )
    q = shell.interpolate(lambda a1, a2: (np.cos(a1), np.sin(a1), a2 + 0 * a1))
    for k in (2, 4):
        x, faces = sampled_surface(shell, q, k)
        print(f"{k} samples per triangle: {len(x)} points, {crossing_pairs(x, faces)} crossing pairs")
        assert crossing_pairs(x, faces) == 0
        assert len(x) == (k * (n1 - 1)) * (k * (n2 - 1) + 1)  # the open strip's k (n1 - 1) + 1 columns less one

    def eight(a1, a2):  # a figure-eight section (cos a1, sin 2 a1): the tube crosses itself along the axis
        return np.cos(a1), np.sin(2 * a1), a2 + 0 * a1

    assert crossing_pairs(*sampled_surface(shell, shell.interpolate(eight), 4)) > 0
