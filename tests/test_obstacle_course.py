"""Two curved cases of the shell obstacle course (Belytschko, Stolarski, Liu, Carpenter & Ong
1985, "Stress projection for membrane and shear locking in shell finite elements", CMAME 51;
MacNeal & Harder 1985, "A proposed standard set of problems to test finite element accuracy",
FEAD 1), as octant and quarter models with symmetry planes, on rectangles and on triangles.

- Pinched cylinder with rigid end diaphragms: R = 300, L = 600, t = 3, E = 3e6, nu = 0.3, two
  opposite loads P = 1 at mid-length; radial displacement under the load 1.8248e-5 (the
  thin-shell (Kirchhoff-Love) reference both papers quote).
- Pinched hemisphere with an 18 degree hole: R = 10, t = 0.04, E = 6.825e7, nu = 0.3, four
  loads of 2 on the equator, alternately outward and inward 90 degrees apart; displacement under
  a load 0.094 (MacNeal & Harder's reference, from a thin-shell solution).

The model is nonlinear, so the loads are scaled down into the linear regime and the
displacements scaled back. Measured (2026-12-17): cylinder 1.8268e-5 (33 x 33 rectangles),
1.8251e-5 (17 x 17 triangulated nodes); hemisphere 0.09345 (17 x 17 rectangles), 0.09343
(9 x 9 triangulated nodes), 0.0935 at finer meshes on both.
"""

import numpy as np
import pytest

import cosserat_fem as cf
from cosserat_fem.fem.trishell import TriShell
from cosserat_fem.meshes import triangulated_rectangle


def _v(*c):
    return np.stack(np.broadcast_arrays(*c), axis=-1)


class Cylinder:
    """r0(a1, a2) = (R cos(a1 / R), R sin(a1 / R), a2): arc length a1, axial a2."""

    def __init__(self, R):
        self.R = R

    def __call__(self, a1, a2):
        return tuple(np.moveaxis(self.jet(a1, a2)[(0, 0)], -1, 0))

    def jet(self, a1, a2):
        R, th, z = self.R, a1 / self.R, 0 * a1
        return {
            (0, 0): _v(R * np.cos(th), R * np.sin(th), a2 + z),
            (1, 0): _v(-np.sin(th), np.cos(th), z),
            (0, 1): _v(z, z, 1 + z),
            (2, 0): _v(-np.cos(th) / R, -np.sin(th) / R, z),
            (1, 1): _v(z, z, z),
            (0, 2): _v(z, z, z),
        }

    def derivatives(self, a1, a2):
        j = self.jet(a1, a2)
        return j[(0, 0)], j[(1, 0)], j[(0, 1)], j[(1, 1)]


class Sphere:
    """r0 = R (cos p cos l, cos p sin l, sin p) with latitude p = a1 / R, longitude l = a2 / R."""

    def __init__(self, R):
        self.R = R

    def __call__(self, a1, a2):
        p, lam = a1 / self.R, a2 / self.R
        R = self.R
        return R * np.cos(p) * np.cos(lam), R * np.cos(p) * np.sin(lam), R * np.sin(p) + 0 * lam


def _shell(element, omega, nodes, material, rest):
    if element == "rectangles":
        return cf.Shell(cf.rectangle(*omega, nodes=(nodes, nodes)), material, rest=rest)
    return TriShell(triangulated_rectangle(*omega, nodes=(nodes, nodes)), material, rest=rest)


def _at(a1, a2):
    return lambda x1, x2: np.isclose(x1, a1) & np.isclose(x2, a2)


@pytest.mark.parametrize("element, nodes", [("rectangles", 33), ("triangles", 17)])
def test_pinched_cylinder_octant(element, nodes):
    R, L, t, E, nu = 300.0, 600.0, 3.0, 3.0e6, 0.3
    P = 1000.0  # w = 0.018 = 0.006 t: linear; 1.0 lies below the solver's round-off floor here
    W = np.pi * R / 2
    shell = _shell(element, ((0, W), (0, L / 2)), nodes, cf.Material.isotropic(E, nu, t), Cylinder(R))
    constraints = [
        cf.Pin(lambda a1, a2: np.isclose(a2, 0.0), components="xy"),  # the rigid diaphragm
        cf.Symmetry(lambda a1, a2: np.isclose(a1, 0.0), "y"),
        cf.Symmetry(lambda a1, a2: np.isclose(a1, W), "x"),
        cf.Symmetry(lambda a1, a2: np.isclose(a2, L / 2), "z"),
    ]
    load = cf.PointLoad(_at(0.0, L / 2), (-P / 4, 0.0, 0.0))  # a quarter of P: on two planes
    state = cf.Problem(shell, constraints=constraints, loads=[load]).solve_static(load_steps=1, tolerance=1e-10)
    w = R - float(shell.evaluate(state, np.array(0.0), np.array(L / 2))[0])
    assert w / P == pytest.approx(1.8248e-5, rel=0.02)


@pytest.mark.parametrize("element, nodes", [("rectangles", 17), ("triangles", 9)])
def test_pinched_hemisphere_quarter(element, nodes):
    R, t, E, nu, F = 10.0, 0.04, 6.825e7, 0.3, 2.0
    scale = 1e-3  # the published displacement is 2.3 t; scaled loads keep the response linear
    top, quarter = R * np.radians(72.0), R * np.pi / 2  # latitude up to the 18 degree hole
    shell = _shell(element, ((0, top), (0, quarter)), nodes, cf.Material.isotropic(E, nu, t), Sphere(R))
    constraints = [
        cf.Symmetry(lambda a1, a2: np.isclose(a2, 0.0), "y"),
        cf.Symmetry(lambda a1, a2: np.isclose(a2, quarter), "x"),
        cf.Pin(_at(top, 0.0), components="z"),  # the free translation along the axis
    ]
    P = scale * F / 2  # each load point lies on one symmetry plane
    loads = [cf.PointLoad(_at(0.0, 0.0), (P, 0.0, 0.0)), cf.PointLoad(_at(0.0, quarter), (0.0, -P, 0.0))]
    state = cf.Problem(shell, constraints=constraints, loads=loads).solve_static(load_steps=1, tolerance=1e-10)
    u = float(shell.evaluate(state, np.array(0.0), np.array(0.0))[0]) - R
    v = R - float(shell.evaluate(state, np.array(0.0), np.array(quarter))[1])
    assert u / scale == pytest.approx(0.094, rel=0.02)
    assert v == pytest.approx(u, rel=1e-3)  # the inward and outward loads move their points alike
