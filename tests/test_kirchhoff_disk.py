"""Kirchhoff circular plates on Triangle meshes of a disk, against their closed forms.

Uniform load q on a plate of radius a and bending stiffness D = E t^3 / (12 (1 - nu^2)); centre
deflections (Timoshenko & Woinowsky-Krieger, Theory of Plates and Shells, 2nd ed. 1959,
chapter 3, articles 15 and 16):

- clamped edge: w_c = q a^4 / (64 D);
- simply supported edge: w_c = q a^4 (5 + nu) / (64 D (1 + nu)).

The edge is held through the boundary frames (cosserat_fem.fem.trispace) at the nodes, which lie
on the circle; the straight-sided triangles cut the disk into an inscribed polygon, an O(h^2)
change of the domain, so the fitted rate is 2 (the Babuska paradox of polygonal simply
supported plates does not arise: the held dofs are the circle's, u_t and u_ss, not the chords')."""

import numpy as np
import pytest
from conftest import fitted_rate

import cosserat_fem as cf
from cosserat_fem.fem.trishell import TriShell
from cosserat_fem.meshes import disk

YOUNG, NU, THICKNESS, RADIUS = 1.0e4, 0.3, 0.01, 1.0
CLOSED_FORM = {"clamped": 1.0 / 64.0, "simply supported": (5.0 + NU) / (64.0 * (1.0 + NU))}


def centre_deflection(support, size):
    """w_c D / (q a^4) and the longest edge of the mesh."""
    material = cf.Material.isotropic(YOUNG, NU, THICKNESS)
    D = material.bending_stiffness
    q = 1e-3 * THICKNESS * D / (CLOSED_FORM[support] * RADIUS**4)  # w_c / t ~ 1e-3: linear regime
    mesh = disk(RADIUS, size=size)
    shell = TriShell(mesh, material)
    held = cf.Clamp("boundary") if support == "clamped" else cf.Pin("boundary")
    state = cf.Problem(shell, constraints=[held], loads=[cf.SurfaceLoad((0.0, 0.0, -q))]).solve_static(load_steps=1)
    w = -float(shell.evaluate(state, np.array(0.0), np.array(0.0))[2])
    return w * D / (q * RADIUS**4), mesh.edge_lengths().max()


@pytest.mark.parametrize("support", sorted(CLOSED_FORM))
def test_circular_plate_converges_to_the_closed_form(support):
    values, hs = zip(*(centre_deflection(support, size) for size in (0.5, 0.25, 0.125)))
    errors = np.abs(np.array(values) / CLOSED_FORM[support] - 1.0)
    rate = fitted_rate(hs, errors)
    print(f"{support}: w_c D / (q a^4) = {values}, relative errors {errors}, fitted rate {rate:.2f}")
    assert errors[-1] < 4e-3
    assert rate > 1.7
