"""The chord error of the collision proxy (cosserat_fem.contact.intersections.chord_error): the
distance of the surface from the proxy's flat triangles, against the sagitta of a cylinder."""

import math

import numpy as np

from cosserat_fem import Material, Shell, rectangle
from cosserat_fem.contact.intersections import chord_error


def test_chord_error_is_the_sagitta_of_a_cylinder_and_zero_on_a_flat_sheet():
    """A sheet rolled on a cylinder of radius 1 along a1: the proxy (2 samples per element) has
    chords of length h along the curve, so the surface is R (1 - cos(h / 2R)) from them (the
    sagitta, about kappa h^2 / 8); measured on 9, 17 and 33 nodes to 1e-3 relative (the FEM
    interpolant of the cylinder is not exact), and it falls as h^2. A flat sheet: 0."""
    errors, hs = [], []
    for n in (9, 17, 33):
        shell = Shell(rectangle((0, 2), (0, 1), nodes=(n, 3)), Material(1.0, 0.1), mass=1.0)
        q = shell.interpolate(lambda a1, a2: (np.sin(a1), a2, np.cos(a1)))
        h = 2 / (n - 1) / 2
        hs.append(h)
        errors.append(chord_error(shell, q))
        assert abs(errors[-1] - (1 - math.cos(h / 2))) <= 1e-3 * (1 - math.cos(h / 2))
        assert chord_error(shell, shell.rest_dofs) <= 1e-14
    rate = np.polyfit(np.log(hs), np.log(errors), 1)[0]
    assert 1.95 < rate < 2.05
