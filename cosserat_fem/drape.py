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
from .meshes import annulus
from .problem import Problem

__all__ = [
    "cusick",
    "drape_coefficient",
    "shadow_area",
    "node_count",
    "imperfect_start",
    "fold_lift",
    "IMPERFECTION",
    "shadow_raster",
    "specimen_area",
    "check_sizes",
]

GRAVITY = 9.80665  # [m/s^2], the standard value


#: the default imperfection: every fold count from 1 to 12 with equal weight and phases drawn
#: from ``seed``, so that the mechanics, not the imperfection, picks the number of folds;
#: 1 mm at the free edge (1/60 of the 6 cm overhang of the standard test)
IMPERFECTION = {"amplitude": 0.001, "modes": tuple(range(1, 13)), "seed": 0}


def fold_lift(amplitude, modes, seed=None):
    """f(theta) [m]: amplitude times the sum of cos(k theta + phase_k) over ``modes`` (whole
    numbers k >= 1), scaled so that its largest value over the circle is ``amplitude``; the
    phases are 0 without a seed, else drawn uniformly from numpy's default_rng(seed)."""
    modes = np.asarray(modes, dtype=float)
    phases = np.zeros(modes.size) if seed is None else np.random.default_rng(seed).uniform(0, 2 * np.pi, modes.size)
    theta = np.linspace(0.0, 2 * np.pi, 4096, endpoint=False)
    peak = np.abs(np.cos(np.outer(theta, modes) + phases).sum(axis=1)).max()

    def f(th):
        th = np.asarray(th, dtype=float)
        return amplitude / peak * np.cos(th[..., None] * modes + phases).sum(axis=-1)

    return f


def imperfect_start(shell, fixed, disc, specimen, imperfection):
    """Dofs of the flat specimen with its free annulus lifted by f(theta) s^2, s = (r - r_disc) /
    (R - r_disc) (a slope-free start at the clamp), f of :func:`fold_lift`; ``imperfection`` a
    dict of amplitude [m], modes and seed (amplitude 0: the flat specimen). The ``fixed`` dofs
    keep their rest values."""
    x0 = shell.rest_dofs.copy()
    amplitude = float(imperfection.get("amplitude", 0.0))
    if amplitude:
        R, r_disc = 0.5 * float(specimen), 0.5 * float(disc)
        f = fold_lift(amplitude, imperfection["modes"], imperfection.get("seed"))

        def lifted(a1, a2):
            s = np.clip((np.hypot(a1, a2) - r_disc) / (R - r_disc), 0.0, None)
            return a1, a2, s**2 * f(np.arctan2(a2, a1))

        x0 = shell.interpolate(lifted)
        x0[fixed] = shell.rest_dofs[fixed]
    return x0


def check_sizes(specimen, disc, size=None):
    """The specimen and disc diameters [m] (and the mesh size [m]) as floats, refused with a
    one-line :class:`~cosserat_fem.errors.MeshError` unless 0 < disc < specimen (and 0 < size)."""
    for name, value in (("specimen", specimen), ("disc", disc)) + ((("size", size),) if size is not None else ()):
        if isinstance(value, bool) or not isinstance(value, (int, float)) or not np.isfinite(value) or value <= 0:
            raise MeshError(f"cusick: the {name} must be a length > 0 [m], got {value!r}")
    if not disc < specimen:
        raise MeshError(
            f"cusick: the disc ({disc:g} m) must be smaller than the specimen ({specimen:g} m); the standard test "
            "holds a 0.30 m specimen on a 0.18 m disc"
        )
    if size is not None and not size < 0.5 * (specimen - disc):
        raise MeshError(
            f"cusick: the mesh size {size:g} m must be below the overhang (specimen - disc) / 2 = "
            f"{0.5 * (specimen - disc):g} m"
        )
    return float(specimen), float(disc), None if size is None else float(size)


def cusick(material, density, *, specimen=0.30, disc=0.18, size=0.01, imperfection=None, damping=None):
    """(shell, problem, initial dofs) of the drape test, in SI units.

    The mesh is the free annulus r_disc < r < R (an :func:`~cosserat_fem.meshes.annulus`: its
    inner nodes lie on the disc's edge, where it is clamped; the part under the disc does not
    move and is not meshed). material: a material of the fabric (e.g.
    ``fabrics.fabric(name).material()``); density: its areal density [kg/m^2]; specimen, disc:
    diameters [m]; size: target edge length [m]. imperfection: a dict (amplitude [m], modes,
    seed) for :func:`imperfect_start` (default :data:`IMPERFECTION`). damping: total damping
    [kg/s] (default: 20 / s times the mass).
    """
    specimen, disc, size = check_sizes(specimen, disc, size)
    R, r_disc = 0.5 * specimen, 0.5 * disc
    from .fem.trishell import TriShell

    mesh = annulus(r_disc, R, size=size)
    mass = float(density) * mesh.area()
    shell = TriShell(mesh, material, mass=mass, damping=20.0 * mass if damping is None else float(damping))
    held = Clamp(lambda a1, a2: np.hypot(a1, a2) <= r_disc * (1 + 1e-9))
    problem = Problem(shell, constraints=[held], loads=[Gravity((0.0, 0.0, -GRAVITY))])
    x0 = imperfect_start(shell, problem.fixed, disc, specimen, IMPERFECTION if imperfection is None else imperfection)
    return shell, problem, x0


def shadow_area(shell, state, *, disc=None, per_element=3, pixels=1024):
    """Area of the vertical projection of the surface [length^2]: the sampled triangles'
    projections painted (with their outlines) on a raster of ``pixels`` x ``pixels`` over their
    bounding square, together with the disc of diameter ``disc`` centred at the origin (the
    clamped centre, which an annulus mesh leaves out); the outlines add about the perimeter
    times half a pixel."""
    a1, a2, cells = shell.grid.sample(per_element)
    mask, _, pixel = shadow_raster(shell.evaluate(state, a1, a2)[:, :2], cells, disc=disc, pixels=pixels)
    return np.count_nonzero(mask) * pixel**2


def shadow_raster(xy, cells, *, disc=None, pixels=1024):
    """(mask, lower corner, pixel size [m]) of the vertical projection of the triangles
    ``cells`` (k, 3) on the points ``xy`` (n, 2) [m], and of the disc of diameter ``disc`` at
    the origin: a boolean (pixels + 1) x (pixels + 1) array, mask[j, i] at (x, y) = lower corner
    + (i, j) * pixel."""
    from PIL import Image, ImageDraw

    ring = np.zeros((0, 2))
    if disc:
        t = np.linspace(0.0, 2 * np.pi, 721)[:-1]
        ring = 0.5 * disc * np.column_stack([np.cos(t), np.sin(t)])
    both = np.concatenate([xy, ring])
    lo = both.min(axis=0)
    span = float(np.ptp(both, axis=0).max()) * (1 + 1e-9) or 1.0
    image = Image.new("1", (pixels + 1, pixels + 1), 0)
    draw = ImageDraw.Draw(image)
    for tri in ((xy - lo) / span * pixels)[cells]:
        draw.polygon([tuple(p) for p in tri], fill=1, outline=1)
    if disc:
        draw.polygon([tuple(p) for p in (ring - lo) / span * pixels], fill=1, outline=1)
    return np.asarray(image, dtype=bool), lo, span / pixels


def specimen_area(shell, disc):
    """The rest area of the specimen [m^2]: the mesh's, plus the disc's when the mesh leaves the
    clamped centre out (no node within half the disc's radius of the centre: an annulus)."""
    r = np.hypot(*shell.grid.points.T)
    hole = np.pi * (0.5 * disc) ** 2 if r.min() > 0.25 * disc else 0.0
    return shell.rest_area() + hole


def drape_coefficient(shell, state, disc, *, specimen=None, **raster):
    """DC = (A_shadow - A_disc) / (A_specimen - A_disc), for disc and specimen diameters [m]
    (specimen: default the rest area of :func:`specimen_area`)."""
    A_disc = np.pi * (0.5 * disc) ** 2
    A_spec = specimen_area(shell, disc) if specimen is None else np.pi * (0.5 * specimen) ** 2
    return (shadow_area(shell, state, disc=disc, **raster) - A_disc) / (A_spec - A_disc)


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
