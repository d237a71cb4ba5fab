"""Off-screen pictures of shells with PyVista (imported lazily; no display needed).

On a machine without a display, VTK renders through EGL (Mesa's llvmpipe) when the Debian
packages libegl1, libegl-mesa0 and libgl1-mesa-dri are installed (see TOOLCHAIN.md).
"""

from __future__ import annotations

import os

import numpy as np

from .errors import ScenarioError
from .sampling import sample_grid, sampled_fields

__all__ = [
    "surface_mesh",
    "render_png",
    "render_mesh",
    "import_pyvista",
    "add_table",
    "add_obstacles",
    "shading",
    "shading_range",
]


def import_pyvista():
    """Import pyvista set up for off-screen rendering."""
    if not os.environ.get("DISPLAY"):
        os.environ.setdefault("VTK_DEFAULT_OPENGL_WINDOW", "vtkEGLRenderWindow")
    import pyvista as pv

    pv.OFF_SCREEN = True
    return pv


def surface_mesh(shell, state, *, per_element=4):
    """A pyvista StructuredGrid of the surface with point data ``mean_curvature``,
    ``gaussian_curvature`` and ``displacement`` (from the rest state)."""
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
    return mesh


def add_table(plotter, table):
    """Draw a table under the cloth: a top (a disk or a box; dict with shape, center (a1, a2),
    radius or half_size, height of the top) and a pedestal down to ``height - thickness``."""
    pv = import_pyvista()
    cx, cy = table["center"]
    top, depth = table.get("height", 0.0), table.get("thickness", 1.0)
    slab = min(1.5, 0.2 * depth)
    wood = {"color": "#8b5a2b", "smooth_shading": True, "specular": 0.2}
    if table["shape"] == "disk":
        r = table["radius"]
        plotter.add_mesh(
            pv.Cylinder(
                center=(cx, cy, top - slab / 2 - 0.05), direction=(0, 0, 1), radius=r, height=slab, resolution=96
            ),
            **wood,
        )
        size = r
    else:
        hx, hy = table["half_size"]
        plotter.add_mesh(pv.Box(bounds=(cx - hx, cx + hx, cy - hy, cy + hy, top - slab - 0.05, top - 0.05)), **wood)
        size = min(hx, hy)
    plotter.add_mesh(
        pv.Cylinder(
            center=(cx, cy, top - slab - depth / 2),
            direction=(0, 0, 1),
            radius=0.12 * size,
            height=depth,
            resolution=48,
        ),
        **wood,
    )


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


def add_obstacles(plotter, meshes):
    """Draw rigid obstacles given as triangulations [(V (m, 3), F (k, 3)), ...] (see
    ``cosserat_fem.contact``: ``Contact.meshes``)."""
    pv = import_pyvista()
    for V, F in meshes:
        faces = np.column_stack([np.full(len(F), 3), F]).ravel()
        plotter.add_mesh(
            pv.PolyData(np.asarray(V, dtype=float), faces), color="#8b5a2b", smooth_shading=True, specular=0.2
        )


def render_mesh(
    mesh,
    path,
    *,
    scalars="mean_curvature",
    window_size=(1000, 800),
    camera=None,
    table=None,
    title=None,
    clim=None,
    obstacles=(),
):
    """Write a PNG of a pyvista surface mesh (e.g. a VTU frame) shaded by a point array;
    obstacles: triangulations drawn with it (:func:`add_obstacles`)."""
    pv = import_pyvista()
    plotter = pv.Plotter(off_screen=True, window_size=list(window_size))
    plotter.set_background("white")
    values = shading(mesh, scalars)
    if values.ndim < np.ndim(mesh.point_data[scalars]):
        mesh.point_data[scalars + "_norm"] = values
        scalars = scalars + "_norm"
    clim = shading_range(values) if clim is None else clim
    plotter.add_mesh(
        mesh,
        scalars=scalars,
        cmap="coolwarm",
        clim=clim,
        smooth_shading=True,
        specular=0.3,
        ambient=0.25,
        show_scalar_bar=True,
        scalar_bar_args={"title": scalars.replace("_", " "), "color": "black"},
    )
    if table is not None:
        add_table(plotter, table)
    if obstacles:
        add_obstacles(plotter, obstacles)
    if title:
        plotter.add_text(title, font_size=12, color="black")
    if camera is None:
        plotter.view_isometric()
    else:
        plotter.camera_position = [tuple(c) for c in camera]
    plotter.enable_anti_aliasing("ssaa")
    plotter.screenshot(str(path))
    plotter.close()
    return path


def render_png(
    shell,
    state,
    path,
    *,
    scalars="mean_curvature",
    window_size=(1000, 800),
    camera=None,
    extra=None,
    title=None,
    clim=None,
    ghosts=(),
):
    """Write a PNG of the surface shaded by ``scalars``; returns the path.

    camera: None (isometric) or a pyvista camera position; extra: callable(plotter) adding
    supports or tables to the scene; ghosts: other states drawn translucent grey (e.g. the path
    of a load stepping).
    """
    pv = import_pyvista()
    mesh = surface_mesh(shell, state)
    plotter = pv.Plotter(off_screen=True, window_size=list(window_size))
    plotter.set_background("white")
    values = mesh.point_data[scalars]
    if clim is None:
        hi = float(np.percentile(np.abs(values), 98)) or 1.0
        clim = (-hi, hi) if values.min() < 0 else (0.0, hi)
    plotter.add_mesh(
        mesh,
        scalars=scalars,
        cmap="coolwarm",
        clim=clim,
        smooth_shading=True,
        specular=0.3,
        ambient=0.25,
        show_scalar_bar=True,
        scalar_bar_args={"title": scalars.replace("_", " "), "color": "black"},
    )
    for ghost in ghosts:
        plotter.add_mesh(surface_mesh(shell, ghost), color="lightgrey", opacity=0.45, smooth_shading=True)
    if extra is not None:
        extra(plotter)
    if title:
        plotter.add_text(title, font_size=12, color="black")
    if camera is None:
        plotter.view_isometric()
    else:
        plotter.camera_position = camera
    plotter.enable_anti_aliasing("ssaa")
    plotter.screenshot(str(path))
    plotter.close()
    return path
