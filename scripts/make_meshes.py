"""Writes the example meshes of ``meshes/`` (run from the repository root):

- ``cusick_specimen.msh``: the circular specimen of the Cusick drape test, 0.30 m across
  (radius 0.15 m), edge length about 1.5 cm, in metres;
- ``shirt_front_panel.msh``: the front panel of a T-shirt (chest 0.52 m, length 0.70 m, sleeve
  stubs and a round neckline), edge length about 4 cm, in metres.
"""

import meshio
import numpy as np

from cosserat_fem.meshes import disk, polygon


def _write(mesh, path):
    pts = np.column_stack([mesh.points, np.zeros(mesh.node_count)])
    meshio.write(path, meshio.Mesh(pts, [("triangle", mesh.triangles)]), file_format="gmsh22", binary=False)
    print(f"{path}: {mesh.node_count} nodes, {mesh.element_count} triangles, area {mesh.area():.4f} m^2")


def shirt_outline():
    """Corners of the panel, counter-clockwise from the bottom left [m]; the neckline is a
    half ellipse of half width 0.09 m and depth 0.08 m."""
    neck = [(0.09 * np.cos(t), 0.70 - 0.08 * np.sin(t)) for t in np.linspace(0.0, np.pi, 13)]
    right = [(0.26, 0.0), (0.26, 0.45), (0.36, 0.52), (0.30, 0.62), (0.16, 0.70)]
    left = [(-x, y) for x, y in reversed(right)]
    return np.array([(-0.26, 0.0)] + right[:] + [(0.09, 0.70)] + neck[1:-1] + [(-0.09, 0.70)] + left[:-1])


if __name__ == "__main__":
    _write(disk(0.15, size=0.015), "meshes/cusick_specimen.msh")
    _write(polygon(shirt_outline(), size=0.04), "meshes/shirt_front_panel.msh")
