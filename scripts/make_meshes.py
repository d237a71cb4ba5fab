"""Writes the example meshes of ``meshes/`` (run from the repository root):

- ``cusick_specimen.msh``: the circular specimen of the Cusick drape test, 0.30 m across
  (radius 0.15 m), edge length about 1.5 cm, in metres;
- ``shirt_front_panel.msh``: the front panel of a T-shirt (chest 0.52 m, length 0.70 m, sleeve
  stubs and a round neckline), edge length about 4 cm, in metres;

and the obstacle of the ``mesh-drape`` scenario, ``cosserat_fem/scenarios/meshes/ball.obj``
(shipped with the package, as the scenario is): sphere-drape's sphere (radius 10 about (20, 20,
-10.4)) as an icosahedron subdivided 3 times, 642 vertices, 1,280 triangles, in the paper's
length units.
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


def icosphere(center, radius, subdivisions):
    """(V, F) of an icosahedron subdivided ``subdivisions`` times, projected on the sphere."""
    t = (1 + 5**0.5) / 2
    V = [[-1, t, 0], [1, t, 0], [-1, -t, 0], [1, -t, 0], [0, -1, t], [0, 1, t], [0, -1, -t], [0, 1, -t]]
    V += [[t, 0, -1], [t, 0, 1], [-t, 0, -1], [-t, 0, 1]]
    V = [list(np.array(v) / np.linalg.norm(v)) for v in V]
    F = [[0, 11, 5], [0, 5, 1], [0, 1, 7], [0, 7, 10], [0, 10, 11], [1, 5, 9], [5, 11, 4], [11, 10, 2]]
    F += [[10, 7, 6], [7, 1, 8], [3, 9, 4], [3, 4, 2], [3, 2, 6], [3, 6, 8], [3, 8, 9], [4, 9, 5]]
    F += [[2, 4, 11], [6, 2, 10], [8, 6, 7], [9, 8, 1]]
    for _ in range(subdivisions):
        mid, G = {}, []

        def middle(a, b, mid=mid):
            key = (min(a, b), max(a, b))
            if key not in mid:
                m = np.add(V[a], V[b])
                V.append(list(m / np.linalg.norm(m)))
                mid[key] = len(V) - 1
            return mid[key]

        for a, b, c in F:
            ab, bc, ca = middle(a, b), middle(b, c), middle(c, a)
            G += [[a, ab, ca], [b, bc, ab], [c, ca, bc], [ab, bc, ca]]
        F = G
    return np.asarray(center) + radius * np.array(V), np.array(F)


def _write_obj(V, F, path):
    with open(path, "w") as out:
        out.write("# the ball of the mesh-drape scenario (scripts/make_meshes.py): an icosphere, paper length units\n")
        out.writelines(f"v {x:g} {y:g} {z:g}\n" for x, y, z in V)
        out.writelines(f"f {a + 1} {b + 1} {c + 1}\n" for a, b, c in F)
    print(f"{path}: {len(V)} vertices, {len(F)} triangles")


if __name__ == "__main__":
    _write_obj(*icosphere((20.0, 20.0, -10.4), 10.0, 3), "cosserat_fem/scenarios/meshes/ball.obj")
    _write(disk(0.15, size=0.015), "meshes/cusick_specimen.msh")
    _write(polygon(shirt_outline(), size=0.04), "meshes/shirt_front_panel.msh")
