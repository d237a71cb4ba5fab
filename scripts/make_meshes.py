"""Writes the example meshes of ``meshes/`` (run from the repository root):

- ``cusick_specimen.msh``: the circular specimen of the Cusick drape test, 0.30 m across
  (radius 0.15 m), edge length about 1.5 cm, in metres;
- ``shirt_front_panel.msh``: the front panel of a T-shirt (chest 0.52 m, length 0.70 m, sleeve
  stubs and a round neckline), edge length about 4 cm, in metres;

and the obstacle of the ``chair-drape`` scenario, ``cosserat_fem/scenarios/meshes/chair.obj``
(shipped with the package, as the scenario is): a chair of six boxes (seat, backrest, four
legs), 72 triangles, in the paper's length units.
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


def _box(lo, hi, offset):
    """8 vertices and 12 outward triangles of the box [lo, hi] (vertex indices from offset)."""
    V = [[x, y, z] for z in (lo[2], hi[2]) for y in (lo[1], hi[1]) for x in (lo[0], hi[0])]
    F = [[0, 2, 1], [1, 2, 3], [4, 5, 6], [5, 7, 6], [0, 1, 4], [1, 5, 4]]
    F += [[2, 6, 3], [3, 6, 7], [0, 4, 2], [2, 4, 6], [1, 3, 5], [3, 7, 5]]
    return V, [[offset + i for i in f] for f in F]


def chair():
    """(V, F): seat 20 x 20 (top at z = -10), backrest along y = 28..30 up to z = -0.4, legs 2 x 2
    down to z = -30 (the floor), centred on (20, 20)."""
    boxes = [((10, 10, -12), (30, 30, -10)), ((10, 28, -10), (30, 30, -0.4))]
    boxes += [((x, y, -30), (x + 2, y + 2, -12)) for x in (10, 28) for y in (10, 28)]
    V, F = [], []
    for lo, hi in boxes:
        v, f = _box(lo, hi, len(V))
        V += v
        F += f
    return np.array(V, float), np.array(F)


def _write_obj(V, F, path):
    with open(path, "w") as out:
        out.write("# chair of the chair-drape scenario (scripts/make_meshes.py): 6 boxes, paper length units\n")
        out.writelines(f"v {x:g} {y:g} {z:g}\n" for x, y, z in V)
        out.writelines(f"f {a + 1} {b + 1} {c + 1}\n" for a, b, c in F)
    print(f"{path}: {len(V)} vertices, {len(F)} triangles")


if __name__ == "__main__":
    _write_obj(*chair(), "cosserat_fem/scenarios/meshes/chair.obj")
    _write(disk(0.15, size=0.015), "meshes/cusick_specimen.msh")
    _write(polygon(shirt_outline(), size=0.04), "meshes/shirt_front_panel.msh")
