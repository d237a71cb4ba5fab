"""The Cusick drape test (BS 5058, ISO 9073-9; ``../shared/FABRICS.md``): a circular specimen
clamped between two discs hangs under gravity, and its drape coefficient is

    DC = (A_shadow - A_disc) / (A_specimen - A_disc),

A_shadow being the area of the vertical projection of the draped specimen (the folds overlap in
it, so it is the area of the union of the projected triangles, not their sum).

:func:`cusick` sets up the problem on a triangle mesh of the specimen (a disk, Argyris
elements); :func:`drape_coefficient` and :func:`node_count` measure a state.
"""

from __future__ import annotations

import numpy as np

from .constraints import Clamp
from .errors import MeshError
from .loads import Gravity
from .meshes import disk
from .problem import Problem

__all__ = ["cusick", "drape_coefficient", "shadow_area", "node_count"]

GRAVITY = 9.80665  # [m/s^2], the standard value


def cusick(material, density, *, specimen=0.30, disc=0.18, size=0.01, imperfection=(0.002, 5), damping=None):
    """(shell, problem, initial dofs) of the drape test, in SI units.

    material: a material of the fabric (e.g. ``fabrics.fabric(name).material()``); density: its
    areal density [kg/m^2]; specimen, disc: diameters [m]; size: target edge length [m].
    imperfection: (amplitude [m], k): the initial state lifts the free annulus by
    amplitude (r - r_disc) / (R - r_disc) cos(k theta), to pick a fold pattern (amplitude 0: none).
    damping: total damping [kg/s] (default: 20 / s times the mass, which lets a drape come to
    rest within a second or two of simulated time).
    """
    R, r_disc = 0.5 * float(specimen), 0.5 * float(disc)
    if not (0 < r_disc < R):
        raise MeshError(f"cusick: the disc ({disc:g} m) must be smaller than the specimen ({specimen:g} m)")
    from .fem.trishell import TriShell

    mesh = disk(R, size=size)
    area = mesh.area()
    mass = float(density) * area
    shell = TriShell(mesh, material, mass=mass, damping=20.0 * mass if damping is None else float(damping))
    held = Clamp(lambda a1, a2: np.hypot(a1, a2) <= r_disc * (1 + 1e-9))
    problem = Problem(shell, constraints=[held], loads=[Gravity((0.0, 0.0, -GRAVITY))])
    amplitude, k = imperfection

    def lifted(a1, a2):
        r = np.hypot(a1, a2)
        s = np.clip((r - r_disc) / (R - r_disc), 0.0, None)
        return a1, a2, amplitude * s**2 * np.cos(k * np.arctan2(a2, a1))

    x0 = shell.interpolate(lifted) if amplitude else shell.rest_dofs.copy()
    x0[problem.fixed] = shell.rest_dofs[problem.fixed]
    return shell, problem, x0


def shadow_area(shell, state, *, per_element=3, pixels=1024):
    """Area of the vertical projection of the surface [length^2]: the sampled triangles'
    projections painted (with their outlines) on a raster of ``pixels`` x ``pixels`` over their
    bounding square; the outlines add about the perimeter times half a pixel."""
    from PIL import Image, ImageDraw

    a1, a2, cells = shell.grid.sample(per_element)
    xy = shell.evaluate(state, a1, a2)[:, :2]
    lo = xy.min(axis=0)
    span = float(np.ptp(xy, axis=0).max()) * (1 + 1e-9) or 1.0
    pix = (xy - lo) / span * pixels
    image = Image.new("1", (pixels + 1, pixels + 1), 0)
    draw = ImageDraw.Draw(image)
    for tri in pix[cells]:
        draw.polygon([tuple(p) for p in tri], fill=1, outline=1)
    return np.count_nonzero(np.asarray(image)) * (span / pixels) ** 2


def drape_coefficient(shell, state, disc, *, specimen=None, **raster):
    """DC = (A_shadow - A_disc) / (A_specimen - A_disc), for disc and specimen diameters [m]
    (specimen: default the rest area's disk)."""
    A_disc = np.pi * (0.5 * disc) ** 2
    A_spec = shell.rest_area() if specimen is None else np.pi * (0.5 * specimen) ** 2
    return (shadow_area(shell, state, **raster) - A_disc) / (A_spec - A_disc)


def node_count(shell, state, disc, *, bins=72, per_element=4):
    """Number of folds ("nodes"): the outer radius of the vertical projection per angular bin
    (the largest of the sampled points in the bin, smoothed over 5 bins) is cut at the midpoint
    of its range, and the stretches above it around the circle are counted; 0 when the range is
    below 5 % of the radius (a round shadow)."""
    a1, a2, _ = shell.grid.sample(per_element)
    x = shell.evaluate(state, a1, a2)
    r = np.hypot(x[:, 0], x[:, 1])
    theta = np.arctan2(x[:, 1], x[:, 0])
    out = r > 0.5 * disc * 1.05
    if not out.any():
        return 0
    which = np.floor((theta[out] + np.pi) / (2 * np.pi) * bins).astype(int) % bins
    radius = np.full(bins, -np.inf)
    np.maximum.at(radius, which, r[out])
    filled = np.isfinite(radius)
    centres = np.arange(bins)
    radius = np.interp(centres, centres[filled], radius[filled], period=bins)
    smooth = np.convolve(np.concatenate([radius[-2:], radius, radius[:2]]), np.ones(5) / 5, mode="valid")
    if np.ptp(smooth) < 0.05 * smooth.max():  # round: no folds
        return 0
    above = smooth > smooth.min() + 0.5 * np.ptp(smooth)
    return int(np.count_nonzero(above & ~np.roll(above, 1)))
