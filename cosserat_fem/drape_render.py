"""The top view of a draped specimen (a run folder's last frame), with the outline of its
shadow (the vertical projection that the drape coefficient measures, cosserat_fem.drape), the
disc's edge and the flat specimen's circle. Rendered off-screen with :mod:`cosserat_fem.render`."""

from __future__ import annotations

import numpy as np

from .drape import shadow_raster
from .render import DEFAULT_SIZE, import_pyvista, render_mesh

__all__ = ["render_top_view"]


def _circle(pv, radius, z):
    t = np.linspace(0.0, 2 * np.pi, 361)
    return pv.lines_from_points(np.column_stack([radius * np.cos(t), radius * np.sin(t), np.full(t.size, z)]))


def render_top_view(frame, path, *, disc, specimen, title=None, size=DEFAULT_SIZE):
    """Write a PNG of ``frame`` (a pyvista PolyData of triangles, e.g. :func:`read_frame`) seen
    from above (parallel projection), with the shadow's outline in red, the disc's edge and the
    specimen's flat outline (diameters ``disc`` and ``specimen`` [m]) in grey; returns the path."""
    pv = import_pyvista()
    surface = frame.extract_surface(algorithm="dataset_surface").triangulate()
    points = np.asarray(surface.points)
    cells = np.asarray(surface.faces).reshape(-1, 4)[:, 1:]
    mask, lo, pixel = shadow_raster(points[:, :2], cells, disc=disc)
    image = pv.ImageData(dimensions=(mask.shape[1], mask.shape[0], 1), spacing=(pixel, pixel, 1.0))
    image.origin = (lo[0], lo[1], 0.0)
    image.point_data["shadow"] = mask.astype(float).ravel()  # x runs fastest: mask[j, i] is (x_i, y_j)
    outline = image.contour([0.5], scalars="shadow")
    top = float(points[:, 2].max()) + 0.01 * specimen
    outline.points[:, 2] = top
    R = 0.5 * specimen

    def extra(plotter):
        plotter.add_mesh(outline, color="red", line_width=4)
        plotter.add_mesh(_circle(pv, R, top), color="grey", line_width=2)
        plotter.enable_parallel_projection()

    # the upper disc of the tester, 2 mm thick, on the clamped centre
    disc_solid = pv.Cylinder(center=(0.0, 0.0, 0.001), direction=(0, 0, 1), radius=0.5 * disc, height=0.002)
    camera = [(0.0, 0.0, 4.0 * specimen), (0.0, 0.0, 0.0), (0.0, 1.0, 0.0)]
    render_mesh(
        frame,
        path,
        camera=camera,
        title=title,
        ground=False,
        solids=[disc_solid.triangulate()],
        extra=(extra,),
        window_size=size,
    )
    return path
