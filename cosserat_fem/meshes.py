"""Triangle meshes of parametric domains: generators (Shewchuk's Triangle, through the
``triangle`` package) and any 2-D mesh file that meshio reads.

Every generator takes ``size``, the target edge length h [length of a1, a2]: boundaries are
divided into segments of about h, and the interior triangles have areas up to sqrt(3)/4 h^2 with
angles above 30 degrees. No point is added on the boundary ("Y"), so nodes on a circle lie on
it, and the circle's exact tangents go with the mesh (:class:`~cosserat_fem.trimesh.TriMesh`).
"""

from __future__ import annotations

import numbers
from pathlib import Path

import numpy as np

from .errors import MeshError
from .trimesh import TriMesh

__all__ = ["disk", "annulus", "polygon", "rectangle_with_hole", "triangulated_rectangle", "read_mesh", "periodic"]


def _positive(name, value):
    ok = isinstance(value, numbers.Real) and not isinstance(value, bool) and np.isfinite(value) and value > 0
    if not ok:
        raise MeshError(f"{name} must be a finite number > 0, got {value!r}")
    return float(value)


def _point(name, value):
    try:
        p = np.asarray(value, dtype=float).reshape(2)
    except (TypeError, ValueError):
        raise MeshError(f"{name} must be a pair (a1, a2) of numbers, got {value!r}") from None
    if not np.all(np.isfinite(p)):
        raise MeshError(f"{name} must be finite, got {value!r}")
    return p


def _circle(center, radius, size):
    n = max(8, int(np.ceil(2 * np.pi * radius / size)))
    phi = 2 * np.pi * np.arange(n) / n
    pts = center + radius * np.column_stack([np.cos(phi), np.sin(phi)])
    tangents = np.column_stack([-np.sin(phi), np.cos(phi)])
    return pts, tangents


def _loop(points):
    pts = np.asarray(points, dtype=float)
    if pts.ndim != 2 or pts.shape[1] != 2 or pts.shape[0] < 3 or not np.all(np.isfinite(pts)):
        raise MeshError(f"a polygon needs at least 3 finite points (a1, a2), got shape {pts.shape}")
    return pts


def _subdivide(loop, size):
    """Points along a closed polygon, every edge cut into segments of about ``size``."""
    out = []
    for a, b in zip(loop, np.roll(loop, -1, axis=0)):
        k = max(1, int(np.ceil(np.linalg.norm(b - a) / size)))
        out.append(a + (b - a) * (np.arange(k) / k)[:, None])
    return np.concatenate(out)


def _triangulate(loops, holes, size, name, tangents=None):
    """Mesh the region bounded by closed point loops (the outer one first), with a hole point
    inside each inner loop. tangents: per loop, None or (unit tangents at its points along the
    loop's direction, signed curvature) of the exact curve."""
    try:
        import triangle
    except ImportError:  # pragma: no cover - declared as a dependency
        raise MeshError("meshing needs the 'triangle' package: pip install triangle") from None
    vertices, segments, exact, curvatures = [], [], [], []
    start = 0
    for i, loop in enumerate(loops):
        n = loop.shape[0]
        vertices.append(loop)
        segments.append(start + np.column_stack([np.arange(n), (np.arange(n) + 1) % n]))
        t = None if tangents is None else tangents[i]
        exact.append(np.full((n, 2), np.nan) if t is None else t[0])
        curvatures.append(np.full(n, np.nan) if t is None else np.full(n, t[1]))
        start += n
    data = {"vertices": np.concatenate(vertices), "segments": np.concatenate(segments)}
    if holes:
        data["holes"] = np.asarray(holes, dtype=float)
    area = np.sqrt(3.0) / 4.0 * min(size, 1e150) ** 2
    try:
        out = triangle.triangulate(
            data, "pq30Ya" + np.format_float_positional(area, trim="-")
        )  # no exponent: Triangle reads digits only
    except RuntimeError as exc:  # Triangle's own "Triangulation failed ... invalid geometry"
        raise MeshError(
            f"{name}: Triangle could not mesh it ({exc}); check that its boundary curves do not cross "
            f"and that every feature (a hole, a gap between curves) is larger than size = {size:g}"
        ) from None
    if "triangles" not in out or out["triangles"].shape[0] == 0:
        raise MeshError(f"{name}: Triangle produced no triangles (check the boundary and the size)")
    points, tris = out["vertices"], out["triangles"]
    given = curvature = None
    if tangents is not None:
        exact = np.concatenate(exact)
        given = np.full((points.shape[0], 2), np.nan)
        given[: exact.shape[0]] = exact  # Triangle keeps the input vertices first, in order
        curvature = np.full(points.shape[0], np.nan)
        curvature[: exact.shape[0]] = np.concatenate(curvatures)
    return TriMesh(points, tris, boundary_tangents=given, boundary_curvature=curvature, name=name)


def disk(radius=1.0, *, size, center=(0.0, 0.0)):
    """A disk of the given radius, meshed with edge length about ``size``."""
    radius, size = _positive("radius", radius), _positive("size", size)
    c = _point("center", center)
    pts, tan = _circle(c, radius, size)
    return _triangulate([pts], [], size, f"disk(radius={radius:g})", [(tan, 1.0 / radius)])


def annulus(inner, outer, *, size, center=(0.0, 0.0)):
    """The ring inner < |a - center| < outer."""
    inner, outer, size = _positive("inner", inner), _positive("outer", outer), _positive("size", size)
    if inner >= outer:
        raise MeshError(f"annulus: inner radius {inner:g} must be below the outer {outer:g}")
    c = _point("center", center)
    p1, t1 = _circle(c, outer, size)
    p2, t2 = _circle(c, inner, size)
    # the domain lies left of the boundary: the inner circle runs clockwise and turns right
    return _triangulate([p1, p2], [c], size, f"annulus({inner:g}, {outer:g})", [(t1, 1.0 / outer), (t2, -1.0 / inner)])


def polygon(vertices, *, size, holes=()):
    """A polygon (its corners in order), with polygonal holes (each a list of corners)."""
    size = _positive("size", size)
    outer = _subdivide(_loop(vertices), size)
    loops, inside = [outer], []
    for k, h in enumerate(holes):
        h = _loop(h)
        loops.append(_subdivide(h, size))
        inside.append(_interior_point(h, f"holes[{k}]"))
    return _triangulate(loops, inside, size, "polygon")


def rectangle_with_hole(a1_range=(0.0, 1.0), a2_range=(0.0, 1.0), *, center, radius, size):
    """A rectangle with a circular hole (the plate with a hole)."""
    size, radius = _positive("size", size), _positive("radius", radius)
    (lo1, hi1), (lo2, hi2) = (tuple(float(v) for v in r) for r in (a1_range, a2_range))
    c = _point("center", center)
    if not (lo1 < c[0] - radius and c[0] + radius < hi1 and lo2 < c[1] - radius and c[1] + radius < hi2):
        raise MeshError(f"rectangle_with_hole: the hole (center {tuple(c)}, radius {radius:g}) must lie inside")
    corners = np.array([[lo1, lo2], [hi1, lo2], [hi1, hi2], [lo1, hi2]])
    outer = _subdivide(corners, size)
    hole, tan = _circle(c, radius, size)
    return _triangulate([outer, hole], [c], size, "rectangle_with_hole", [None, (tan, -1.0 / radius)])


def triangulated_rectangle(a1_range=(0.0, 1.0), a2_range=(0.0, 1.0), *, nodes=(11, 11), offset=None):
    """The structured grid of ``rectangle(...)``, every cell cut into two triangles (along the
    diagonal from (k, l) to (k + 1, l + 1)): node index k * n2 + l, as on the grid."""
    n1, n2 = (int(v) for v in nodes)
    if n1 < 2 or n2 < 2:
        raise MeshError(f"nodes must be integers >= 2, got {nodes!r}")
    a1 = np.linspace(*a1_range, n1)
    a2 = np.linspace(*a2_range, n2)
    A1, A2 = np.meshgrid(a1, a2, indexing="ij")
    pts = np.column_stack([A1.ravel(), A2.ravel()])
    i, j = np.meshgrid(np.arange(n1 - 1), np.arange(n2 - 1), indexing="ij")
    v00 = (i * n2 + j).ravel()
    v10, v11, v01 = v00 + n2, v00 + n2 + 1, v00 + 1
    tris = np.concatenate([np.column_stack([v00, v10, v11]), np.column_stack([v00, v11, v01])])
    return TriMesh(pts, tris, name=f"triangulated rectangle {n1} x {n2}")


def _interior_point(loop, name):
    """A point strictly inside a simple polygon (for Triangle's hole marker)."""
    try:
        import triangle
    except ImportError:  # pragma: no cover
        raise MeshError("meshing needs the 'triangle' package: pip install triangle") from None
    n = loop.shape[0]
    out = triangle.triangulate(
        {"vertices": loop, "segments": np.column_stack([np.arange(n), (np.arange(n) + 1) % n])}, "p"
    )
    if "triangles" not in out:
        raise MeshError(f"{name}: the hole polygon encloses no area")
    v = out["vertices"][out["triangles"]]
    d1, d2 = v[:, 1] - v[:, 0], v[:, 2] - v[:, 0]
    areas = np.abs(d1[:, 0] * d2[:, 1] - d1[:, 1] * d2[:, 0])
    return v[np.argmax(areas)].mean(axis=0)


def read_mesh(path):
    """The triangles of a 2-D mesh file that meshio reads (gmsh .msh, .vtu, .obj, ...), as a
    :class:`~cosserat_fem.trimesh.TriMesh` of the (a1, a2) = (x, y) plane.

    A z coordinate must be constant (the mesh is a parametric domain, not a surface); points that
    no triangle uses (gmsh's geometry points) are dropped; other cells (lines, vertices) are
    ignored.
    """
    path = Path(path)
    if not path.is_file():
        raise MeshError(f"mesh file {str(path)!r} does not exist")
    import meshio

    try:
        m = meshio.read(path)
    except (Exception, SystemExit) as exc:  # meshio raises many types, and SystemExit for an unknown format
        raise MeshError(f"meshio cannot read the mesh file {str(path)!r}: {exc}") from None
    tris = [c.data for c in m.cells if c.type == "triangle"]
    if not tris:
        kinds = sorted({c.type for c in m.cells}) or ["none"]
        raise MeshError(f"the mesh file {str(path)!r} has no triangles (cells: {', '.join(kinds)})")
    t = np.concatenate(tris).astype(np.int64)
    p = np.asarray(m.points, dtype=float)
    if p.shape[1] == 3:
        z = p[t.ravel(), 2]
        if np.ptp(z) > 1e-12 * max(np.ptp(p[:, :2]), 1e-300):
            raise MeshError(
                f"the mesh file {str(path)!r} is not planar (z varies by {np.ptp(z):.3g}): a parametric domain "
                "lies in the (a1, a2) plane; give the curved shape as the rest shape instead"
            )
        p = p[:, :2]
    used = np.unique(t)
    index = np.full(p.shape[0], -1)
    index[used] = np.arange(used.size)
    return TriMesh(p[used], index[t], name=path.name)


def periodic(mesh, shift, *, where=None):
    """The mesh with a periodic seam: each node x of one boundary curve is identified with the
    node at x + shift (the tube, sleeve or cylinder closed around its axis).

    shift: (2,) the translation of the parameter plane that maps the first curve onto the
    second, e.g. (2 pi, 0) for a1 in [0, 2 pi]. where: callable (a1, a2) -> bool at the boundary
    nodes, the first curve; default for a shift along a1 (a2): the boundary nodes at the smallest
    a1 (a2). Every node of each curve must have its partner on the other (same positions up to
    1e-9 of the mesh's extent), or a MeshError names the first one that has none.
    """
    from scipy.spatial import cKDTree

    d = _point("shift", shift)
    if not np.any(d):
        raise MeshError("periodic: shift must be non-zero")
    x = mesh.points
    b = np.flatnonzero(mesh.boundary_nodes)
    tol = 1e-9 * float(np.ptp(x, axis=0).max())
    if where is None:
        axis = np.flatnonzero(d)
        if axis.size != 1:
            raise MeshError("periodic: give where= (the first seam curve) for a shift that is not along a1 or a2")
        a = int(axis[0])
        end = x[b, a].min() if d[a] > 0 else x[b, a].max()
        first = b[np.abs(x[b, a] - end) <= tol]
    else:
        sel = np.asarray(where(x[b, 0], x[b, 1]), dtype=bool)
        first = b[sel]
    if first.size < 2:
        raise MeshError(f"periodic: the first seam curve has {first.size} boundary node(s); it needs at least 2")
    tree = cKDTree(x[b])
    dist, j = tree.query(x[first] + d)
    missing = dist > tol
    if missing.any():
        k = first[np.argmax(missing)]
        y = x[k] + d
        raise MeshError(
            f"periodic: the seam's nodes do not match: node {int(k)} at ({x[k, 0]:.6g}, {x[k, 1]:.6g}) has no boundary "
            f"node at ({y[0]:.6g}, {y[1]:.6g}); both curves need the same nodes"
        )
    second = b[j]
    # the second curve must hold no other nodes than the partners
    tree_first = cKDTree(x[first] + d)
    on_second = b[np.abs(x[b] @ d - (x[first[0]] + d) @ d) <= tol * np.linalg.norm(d)] if where is None else second
    dist2, _ = tree_first.query(x[on_second])
    if np.any(dist2 > tol):
        k = on_second[np.argmax(dist2 > tol)]
        raise MeshError(
            f"periodic: the seam's nodes do not match: node {int(k)} at ({x[k, 0]:.6g}, {x[k, 1]:.6g}) has no partner "
            "on the first curve; both curves need the same nodes"
        )
    target = np.arange(mesh.node_count)
    target[second] = first
    keep = np.ones(mesh.node_count, dtype=bool)
    keep[second] = False
    index = np.cumsum(keep) - 1
    tris = index[target[mesh.triangles]]
    return TriMesh(x[keep], tris, name=f"{mesh.name} (periodic)", element_points=mesh.element_vertices())
