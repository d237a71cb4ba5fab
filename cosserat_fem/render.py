"""Off-screen pictures of shells with PyVista (imported lazily; no display needed).

A picture is a :class:`Scene`: the surface shaded by a point array (with the surface's exact
normals, when the frame has them, for smooth shading), lit by a key, a fill and a rim light,
over a ground plane perpendicular to gravity with a soft shadow, with a colour bar that names
the field and its units, and seen by a default camera chosen from the gravity direction and the
bounding box (:func:`default_camera`) unless a camera is given. Solids (a table, obstacles) are
pyvista meshes passed as ``solids``: they are drawn opaque and framed by the camera; anything else is drawn by the ``extra`` callables (``extra(plotter)``).

On a machine without a display, VTK renders through EGL (Mesa's llvmpipe) when the Debian
packages libegl1, libegl-mesa0 and libgl1-mesa-dri are installed (see TOOLCHAIN.md).
"""

from __future__ import annotations

import numbers
import os
import re

import numpy as np

from .errors import RenderError, ScenarioError
from .sampling import sample_grid, sampled_fields

__all__ = [
    "DEFAULT_SIZE",
    "surface_mesh",
    "render_png",
    "render_mesh",
    "import_pyvista",
    "add_table",
    "add_obstacles",
    "obstacle_solids",
    "table_solids",
    "shading",
    "shading_range",
    "default_camera",
    "window_size",
    "Scene",
]

#: default picture size in pixels (width, height)
DEFAULT_SIZE = (1600, 1200)

#: the colour bar's title per field: name and units (L a length, T a time, E an energy)
FIELD_TITLES = {
    "mean_curvature": "mean curvature H [1/L]",
    "gaussian_curvature": "Gaussian curvature K [1/L^2]",
    "displacement": "displacement |u| [L]",
    "displacement_norm": "displacement |u| [L]",
    "velocity": "speed |v| [L/T]",
    "velocity_norm": "speed |v| [L/T]",
    "energy_density": "energy density [E/L^2]",
    "codazzi": "Codazzi residual [1/L^2]",
}


def field_title(name, units=None):
    """The colour bar's title of field ``name``; ``units``: a run's units entry (``{"length":
    "m", "time": "s", "energy": "J", ...}``, summary.json) names L, T and E, else they stay."""
    title = FIELD_TITLES.get(name, name.replace("_", " "))
    if not units or not units.get("length"):
        return title
    names = {"L": units["length"], "T": units.get("time", "T"), "E": units.get("energy", "E")}
    return re.sub(
        r"\[([^\]]*)\]", lambda m: "[" + re.sub(r"\b[LTE]\b", lambda u: names[u.group(0)], m.group(1)) + "]", title
    )


SURFACE_STYLE = {"cmap": "coolwarm", "specular": 0.35, "specular_power": 30, "ambient": 0.18, "diffuse": 0.85}
SOLID_STYLE = {"color": "#9c6b3f", "specular": 0.25, "ambient": 0.2, "smooth_shading": True}


def import_pyvista():
    """Import pyvista set up for off-screen rendering."""
    if not os.environ.get("DISPLAY"):
        os.environ.setdefault("VTK_DEFAULT_OPENGL_WINDOW", "vtkEGLRenderWindow")
    import pyvista as pv

    pv.OFF_SCREEN = True
    return pv


def window_size(size):
    """``size`` as a (width, height) pair of whole numbers > 0 [pixels]; RenderError otherwise."""
    ok = (
        isinstance(size, (tuple, list))
        and len(size) == 2
        and all(isinstance(s, numbers.Integral) and not isinstance(s, bool) and 0 < s <= 16384 for s in size)
    )
    if not ok:
        raise RenderError(
            f"picture size must be two whole numbers in 1..16384 (width, height), e.g. (1600, 1200); got {size!r}"
        )
    return int(size[0]), int(size[1])


def surface_mesh(shell, state, *, per_element=4):
    """A pyvista StructuredGrid of the surface with point data ``mean_curvature``,
    ``gaussian_curvature``, ``displacement`` (from the rest state) and ``normal`` (the exact
    unit normal of the surface)."""
    pv = import_pyvista()
    if hasattr(shell.grid, "sample"):  # a triangle mesh: a PolyData of refined triangles
        a1, a2, cells = shell.grid.sample(per_element)
        fields = sampled_fields(shell, state, a1, a2)
        r = fields["r"]
        faces = np.column_stack([np.full(cells.shape[0], 3), cells]).ravel()
        mesh = pv.PolyData(r, faces)
        for key in ("mean_curvature", "gaussian_curvature"):
            mesh.point_data[key] = fields[key]
        mesh.point_data["displacement"] = r - shell.evaluate(shell.rest_dofs, a1, a2)
        return mesh
    A1, A2 = sample_grid(shell, per_element)
    fields = sampled_fields(shell, state, A1, A2)
    r = fields["r"]
    rest = shell.evaluate(shell.rest_dofs, A1, A2)
    mesh = pv.StructuredGrid(r[..., 0], r[..., 1], r[..., 2])
    # StructuredGrid point order is Fortran-like over (i, j)
    mesh.point_data["mean_curvature"] = fields["mean_curvature"].ravel(order="F")
    mesh.point_data["gaussian_curvature"] = fields["gaussian_curvature"].ravel(order="F")
    mesh.point_data["displacement"] = (r - rest).reshape(-1, 3, order="F")
    mesh.point_data["normal"] = fields["normal"].reshape(-1, 3, order="F")
    return mesh


def table_solids(table):
    """A table as pyvista meshes: a top (a disk or a box; dict with shape, center (a1, a2),
    radius or half_size, height of the top) and a pedestal down to ``height - thickness``."""
    pv = import_pyvista()
    cx, cy = table["center"]
    top, depth = table.get("height", 0.0), table.get("thickness", 1.0)
    slab = min(1.5, 0.2 * depth)
    if table["shape"] == "disk":
        r = table["radius"]
        board = pv.Cylinder(
            center=(cx, cy, top - slab / 2 - 0.05), direction=(0, 0, 1), radius=r, height=slab, resolution=96
        )
        size = r
    else:
        hx, hy = table["half_size"]
        board = pv.Box(bounds=(cx - hx, cx + hx, cy - hy, cy + hy, top - slab - 0.05, top - 0.05))
        size = min(hx, hy)
    leg = pv.Cylinder(
        center=(cx, cy, top - slab - depth / 2), direction=(0, 0, 1), radius=0.12 * size, height=depth, resolution=48
    )
    return [board.triangulate(), leg.triangulate()]


def add_table(plotter, table):
    """Draw a table (:func:`table_solids`) into a plotter."""
    for solid in table_solids(table):
        plotter.add_mesh(solid, **SOLID_STYLE)


def obstacle_solids(meshes):
    """Rigid obstacles given as triangulations [(V (m, 3), F (k, 3)), ...] (see
    ``cosserat_fem.contact``: ``Contact.meshes``) as pyvista meshes, to draw as solids."""
    pv = import_pyvista()
    out = []
    for V, F in meshes:
        F = np.asarray(F, dtype=int)
        faces = np.column_stack([np.full(len(F), 3), F]).ravel()
        out.append(pv.PolyData(np.asarray(V, dtype=float), faces))
    return out


def add_obstacles(plotter, meshes):
    """Draw rigid obstacles (:func:`obstacle_solids`) into a plotter."""
    for solid in obstacle_solids(meshes):
        plotter.add_mesh(solid, **SOLID_STYLE)


def shading(mesh, scalars):
    """The values a mesh is coloured by: its point array ``scalars``, a vector array (the
    displacement) by its length; an unknown name is refused with the names the mesh has."""
    if scalars not in mesh.point_data:
        raise ScenarioError(
            f"the frame has no point array {scalars!r}; it has {', '.join(sorted(mesh.point_data.keys()))}"
        )
    values = np.asarray(mesh.point_data[scalars])
    return np.linalg.norm(values, axis=1) if values.ndim > 1 else values


def shading_range(values):
    """Colour limits: symmetric about 0 for signed values, from 0 otherwise, at the 98th
    percentile of |values| (a few extreme nodes do not wash the picture out)."""
    hi = float(np.percentile(np.abs(values), 98)) or 1.0
    return (-hi, hi) if values.min() < 0 else (0.0, hi)


def up_direction(gravity):
    """The unit vector opposite to gravity (+z without gravity)."""
    g = np.zeros(3) if gravity is None else np.asarray(gravity, dtype=float).reshape(3)
    n = np.linalg.norm(g)
    return -g / n if n > 0 else np.array([0.0, 0.0, 1.0])


def default_camera(points, gravity=None, *, azimuth=30.0, elevation=None):
    """A camera [position, focal_point, view_up] for points (m, 3) [L]: up opposite to gravity,
    looking across the horizontal direction in which the points are thinnest (so a hanging sheet
    is seen face on and a horizontal one from above its side), turned by ``azimuth`` degrees for
    depth and raised by ``elevation`` degrees (default 20, or 35 for a body flatter along the
    vertical than across), at a distance that frames the bounding box."""
    p = np.asarray(points, dtype=float).reshape(-1, 3)
    up = up_direction(gravity)
    lo, hi = p.min(axis=0), p.max(axis=0)
    center = 0.5 * (lo + hi)
    # an orthonormal horizontal basis (e1, e2)
    seed = np.eye(3)[int(np.argmin(np.abs(up)))]
    e1 = np.cross(up, seed)
    e1 /= np.linalg.norm(e1)
    e2 = np.cross(up, e1)
    angles = np.radians(np.arange(0.0, 180.0, 7.5))
    q = p - center
    widths = [np.ptp(q @ (np.cos(a) * e1 + np.sin(a) * e2)) for a in angles]
    a = angles[int(np.argmin(widths))]
    look = np.cos(a) * e1 + np.sin(a) * e2  # the thinnest horizontal direction
    if look @ np.array([0.2, -1.0, 0.1]) < 0:  # of the two sides, the one towards -y (as the built-in cameras)
        look = -look
    side = np.cross(up, look)
    vertical = np.ptp(q @ up)
    if elevation is None:
        elevation = 35.0 if vertical < 0.5 * max(widths) else 20.0
    az, el = np.radians(azimuth), np.radians(elevation)
    direction = np.cos(el) * (np.cos(az) * look + np.sin(az) * side) + np.sin(el) * up
    radius = 0.5 * float(np.linalg.norm(hi - lo)) or 1.0
    position = center + direction * radius * 4.2
    return [tuple(position), tuple(center), tuple(up)]


class Scene:
    """One picture being composed: call :meth:`surface`, optionally :meth:`solid` and
    :meth:`ghost`, then :meth:`save`. Keeps what the camera, the ground and the shadow need."""

    def __init__(self, *, size=DEFAULT_SIZE, gravity=None, ground=True, title=None, units=None):
        pv = import_pyvista()
        self.pv = pv
        self.size = window_size(size)
        self.plotter = pv.Plotter(off_screen=True, window_size=list(self.size), lighting="none")
        self.plotter.set_background("white")
        self.gravity = gravity
        self.up = up_direction(gravity)
        self.ground = ground
        self.title = title
        self.units = units  # a run's units entry: names the colour bar's L, T, E
        self.bodies = []  # meshes the camera frames
        self.casters = []  # meshes that cast a shadow on the ground (the surfaces)
        self.font = max(8, int(round(15 * self.size[0] / 1600)))

    def surface(self, mesh, *, scalars="mean_curvature", clim=None, scalar_bar=True):
        """The shell's surface (a pyvista mesh with point arrays), shaded by ``scalars``."""
        values = shading(mesh, scalars)
        surf = (
            mesh.extract_surface(algorithm="dataset_surface") if not isinstance(mesh, self.pv.PolyData) else mesh.copy()
        )
        name = scalars
        if values.ndim < np.ndim(mesh.point_data[scalars]):
            name = scalars + "_norm"
        surf.point_data[name] = values
        exact = "normal" in surf.point_data
        if exact:  # the surface's exact normals: smooth shading without averaging facets
            surf.point_data["Normals"] = np.asarray(surf.point_data["normal"], dtype=float)
            surf.point_data.active_normals_name = "Normals"
        clim = shading_range(values) if clim is None else clim
        bar = {
            "title": field_title(name, self.units) + "\n",
            "color": "black",
            "vertical": True,
            "position_x": 0.86,
            "position_y": 0.18,
            "width": 0.045,
            "height": 0.62,
            "n_labels": 5,
            "fmt": "%.2g",
            "title_font_size": self.font + 2,
            "label_font_size": self.font,
            "font_family": "arial",
        }
        self.plotter.add_mesh(
            surf,
            scalars=name,
            clim=clim,
            smooth_shading=not exact,
            interpolation="phong",
            show_scalar_bar=scalar_bar,
            scalar_bar_args=bar,
            **SURFACE_STYLE,
        )
        self.bodies.append(surf)
        self.casters.append(surf)
        return self

    def solid(self, mesh, **style):
        """An opaque solid (a table, an obstacle): drawn and framed by the camera."""
        self.plotter.add_mesh(mesh, **{**SOLID_STYLE, **style})
        self.bodies.append(mesh)
        return self

    def ghost(self, mesh):
        """Another state drawn translucent grey (e.g. a load step)."""
        self.plotter.add_mesh(mesh, color="lightgrey", opacity=0.45, smooth_shading=True)
        return self

    def _points(self):
        return np.vstack([np.asarray(b.points) for b in self.bodies])

    def _ground(self, points):
        """A plane perpendicular to gravity below everything, and a soft shadow on it: the
        bodies projected along gravity, drawn as a few enlarged translucent copies."""
        pv, up = self.pv, self.up
        heights = points @ up
        size = float(np.linalg.norm(np.ptp(points, axis=0))) or 1.0
        level = heights.min() - 0.015 * size
        center = points.mean(axis=0)
        center = center - (center @ up - level) * up
        self.plotter.add_mesh(
            pv.Disc(center=center, inner=0.0, outer=4.0 * size, normal=up, r_res=1, c_res=120),
            color="#eeeae4",
            ambient=0.35,
            diffuse=0.7,
            specular=0.0,
        )
        for body in self.casters:
            flat = body.copy()
            pts = np.asarray(flat.points)
            flat.points = pts - np.outer(pts @ up - level - 0.002 * size, up)
            base = flat.points.mean(axis=0)
            for k, scale in enumerate(np.linspace(1.0, 1.12, 6)):
                copy = flat.copy()
                copy.points = base + scale * (np.asarray(flat.points) - base) + (k + 1) * 1e-4 * size * up
                self.plotter.add_mesh(copy, color="black", opacity=0.07, lighting=False, show_scalar_bar=False)

    def _lights(self, camera):
        pv, up = self.pv, self.up
        position, focal, _ = (np.asarray(c, dtype=float) for c in camera)
        view = position - focal
        dist = float(np.linalg.norm(view)) or 1.0
        side = np.cross(up, view / dist)
        key = focal + dist * (0.7 * up + 0.4 * side + 0.7 * view / dist)
        fill = focal + dist * (0.1 * up - 0.8 * side + 0.6 * view / dist)
        rim = focal + dist * (0.5 * up - 0.9 * view / dist)
        for where, intensity in ((key, 0.6), (fill, 0.3), (rim, 0.2)):
            light = pv.Light(position=tuple(where), focal_point=tuple(focal), light_type="scene light")
            light.intensity = intensity
            self.plotter.add_light(light)
        head = pv.Light(light_type="headlight")  # so that a sheet facing the camera is never in the dark
        head.intensity = 0.35
        self.plotter.add_light(head)

    def save(self, path, *, camera=None, extra=()):
        """Frame, light and write the PNG; returns the path (path None: the image, (h, w, 3) uint8)."""
        points = self._points()
        camera = default_camera(points, self.gravity) if camera is None else [tuple(c) for c in camera]
        if self.ground:
            self._ground(points)
        for draw in extra:
            draw(self.plotter)
        self.plotter.camera_position = camera
        self.plotter.reset_camera_clipping_range()
        self._lights(camera)
        if self.title:
            self.plotter.add_text(self.title, position="upper_left", font_size=self.font, color="black")
        self.plotter.enable_anti_aliasing("ssaa")
        image = self.plotter.screenshot(None if path is None else str(path), return_img=path is None)
        self.plotter.close()
        return image if path is None else path


def render_mesh(
    mesh,
    path,
    *,
    scalars="mean_curvature",
    window_size=DEFAULT_SIZE,
    camera=None,
    table=None,
    title=None,
    clim=None,
    gravity=None,
    ground=True,
    scalar_bar=True,
    solids=(),
    extra=(),
    obstacles=(),
    units=None,
):
    """Write a PNG of a pyvista surface mesh (e.g. a VTU frame) shaded by a point array.

    window_size: (width, height) [pixels]; camera: [position, focal_point, view_up] or None for
    :func:`default_camera`; table: a scenario's render.table; gravity: the acceleration 3-vector
    (sets up, the ground and the default camera); solids: pyvista meshes drawn as solids;
    obstacles: triangulations [(V, F), ...] drawn as solids (``Contact.meshes``); extra:
    callables ``extra(plotter)`` drawing anything else; units: a run's units entry
    (summary.json), which names the colour bar's units (m, s, J) instead of L, T, E."""
    scene = Scene(size=window_size, gravity=gravity, ground=ground, title=title, units=units)
    scene.surface(mesh, scalars=scalars, clim=clim, scalar_bar=scalar_bar)
    for solid in (table_solids(table) if table else []) + list(solids) + obstacle_solids(obstacles):
        scene.solid(solid)
    return scene.save(path, camera=camera, extra=extra)


def render_png(
    shell,
    state,
    path,
    *,
    scalars="mean_curvature",
    window_size=DEFAULT_SIZE,
    camera=None,
    extra=None,
    title=None,
    clim=None,
    ghosts=(),
    gravity=None,
    ground=True,
    solids=(),
):
    """Write a PNG of a shell's state shaded by ``scalars``; returns the path.

    camera: None (:func:`default_camera`) or a pyvista camera position; extra: callable(plotter)
    adding anything else to the scene; ghosts: other states drawn translucent grey (e.g. the
    path of a load stepping); solids: pyvista meshes drawn as solids (obstacles)."""
    scene = Scene(size=window_size, gravity=gravity, ground=ground, title=title)
    scene.surface(surface_mesh(shell, state), scalars=scalars, clim=clim)
    for ghost in ghosts:
        scene.ghost(surface_mesh(shell, ghost))
    for solid in solids:
        scene.solid(solid)
    return scene.save(path, camera=camera, extra=() if extra is None else (extra,))
