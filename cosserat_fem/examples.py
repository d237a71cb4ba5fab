"""Built-in static examples, reused by the CLI, the tests and the benchmarks."""

from __future__ import annotations

import numpy as np

from .constraints import Clamp
from .domain import rectangle
from .fem.shell import Shell
from .loads import EdgeMoment
from .materials import Material
from .problem import Problem

__all__ = ["RollUp"]


class RollUp:
    """A cantilever strip rolled up by an end moment (a classic large-rotation shell benchmark).

    Strip L x b = 12 x 1, thickness 0.1, E = 1.2e6, nu = 0, clamped at a1 = 0, moment
    M = k * 2 pi E I / L at a1 = L about -y. Closed form (elastica): the strip bends into an arc
    of angle theta = 2 pi k; the tip at x = L sin(theta) / theta, z = L (1 - cos(theta)) / theta.
    """

    young, poisson, length, width, thickness = 1.2e6, 0.0, 12.0, 1.0, 0.1

    def __init__(self, k=1.0, *, nodes=(25, 3)):
        self.k = float(k)
        mesh = rectangle((0.0, self.length), (0.0, self.width), nodes=nodes)
        material = Material.isotropic(self.young, self.poisson, self.thickness)
        self.shell = Shell(mesh, material)
        inertia = self.width * self.thickness**3 / 12.0
        self.moment = self.k * 2.0 * np.pi * self.young * inertia / self.length
        L = self.length
        self.problem = Problem(
            self.shell,
            constraints=[Clamp(lambda a1, a2: np.isclose(a1, 0.0))],
            loads=[EdgeMoment(lambda a1, a2: np.isclose(a1, L), self.moment / self.width, (0.0, -1.0, 0.0))],
        )

    def exact_tip(self):
        """Closed-form tip position (x, z) [length]."""
        th = 2.0 * np.pi * self.k
        if th == 0.0:  # no moment: the strip stays straight
            return np.array([self.length, 0.0])
        return np.array([self.length * np.sin(th) / th, self.length * (1.0 - np.cos(th)) / th])

    def solve(self, **options):
        # the circle (k = 1) is a saddle of the potential: measured, the lowest eigenvalue of the
        # 25 x 3 tangent there is -0.0166 (+0.006 at k = 0.9), so the branch is followed with
        # plain Newton steps where the tangent is indefinite (energy descent only creeps to it)
        options.setdefault("load_steps", max(4, int(round(24 * self.k))))
        options.setdefault("saddles", True)
        return self.problem.solve_static(**options)

    def tip(self, state):
        """Tip position (x, z) at mid-width [length]."""
        r = self.shell.evaluate(state, np.array(self.length), np.array(self.width / 2))
        return np.array([r[0], r[2]])


class HeavyCantilever:
    """A fabric strip clamped horizontally along a1 = 0, hanging under its own weight: the
    cantilever bending test (ASTM D1388) simulated with the shell.

    material: any material (an :class:`~cosserat_fem.orthotropic.OrthotropicMaterial` for a
    fabric); overhang L [m] along a1, width b [m] along a2, areal_density W [kg/m^2], gravity g
    [m/s^2] along -z; nodes (n1, n2). The closed form is the heavy elastica of
    :mod:`cosserat_fem.cantilever`.
    """

    def __init__(self, material, *, overhang, width, areal_density, gravity=9.80665, nodes=(13, 3)):
        from .loads import Gravity

        self.overhang, self.width = float(overhang), float(width)
        mesh = rectangle((0.0, self.overhang), (0.0, self.width), nodes=nodes)
        self.shell = Shell(mesh, material, mass=areal_density * self.overhang * self.width)
        self.problem = Problem(
            self.shell,
            constraints=[Clamp(lambda a1, a2: np.isclose(a1, 0.0))],
            loads=[Gravity((0.0, 0.0, -float(gravity)))],
        )

    def solve(self, **options):
        options.setdefault("load_steps", 4)
        return self.problem.solve_static(**options)

    def tip(self, state):
        """Tip position (x, drop) at mid-width [m]."""
        r = self.shell.evaluate(state, np.array(self.overhang), np.array(self.width / 2))
        return np.array([r[0], -r[2]])

    def chord_angle(self, state):
        """Angle [deg] of the chord clamp-tip below the horizontal (what the test reads)."""
        x, drop = self.tip(state)
        return float(np.degrees(np.arctan2(drop, x)))
