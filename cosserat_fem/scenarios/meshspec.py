"""The ``[mesh]`` table of a scenario when it names a triangle mesh: ``file = "..."`` (any 2-D
mesh meshio reads, relative to the scenario file) or ``shape = { disk = { radius = R }, size = h }``
(also ``annulus = { inner, outer }``, ``polygon = { corners, holes }``,
``rectangle_with_hole = { a1, a2, center, radius }``; disks and rings take ``center``), or
``shape = { rectangle = { a1 = [lo, hi], a2 = [lo, hi], nodes = [n1, n2] }, periodic = "a1" }``
(the grid's nodes cut into triangles; ``periodic`` closes it into a tube along a1 or a2)."""

from __future__ import annotations

from pathlib import Path

from ..errors import CosseratError, ScenarioError
from .schema import Fields

__all__ = ["triangle_mesh_spec", "make_triangle_mesh"]

SHAPES = {
    "rectangle": {"a1", "a2", "nodes"},  # the grid's nodes, every cell cut in two
    "disk": {"radius", "center"},
    "annulus": {"inner", "outer", "center"},
    "polygon": {"corners", "holes"},
    "rectangle_with_hole": {"a1", "a2", "center", "radius"},
}


def _points(path, value, least):
    if not (
        isinstance(value, list) and len(value) >= least and all(isinstance(p, list) and len(p) == 2 for p in value)
    ):
        raise ScenarioError(f"{path} must be a list of at least {least} [a1, a2] pairs, got {value!r}")
    f = Fields(path, {str(i): p for i, p in enumerate(value)}, {str(i) for i in range(len(value))})
    return [f.vector(str(i), 2) for i in range(len(value))]


def triangle_mesh_spec(mesh, origin=""):
    """A checked description of the triangle mesh that the ``[mesh]`` table (a
    :class:`~cosserat_fem.scenarios.schema.Fields`) names, or None for a rectangle grid."""
    if not (mesh.has("file") or mesh.has("shape")):
        return None
    if mesh.has("file") and mesh.has("shape"):
        raise ScenarioError("mesh: give either mesh.file or mesh.shape, not both")
    mixed = [k for k in ("size", "nodes", "origin") if mesh.has(k)]
    if mixed:
        raise ScenarioError(
            f"mesh.{mixed[0]} belongs to rectangle grids; a triangle mesh (mesh.file or mesh.shape) sets its own nodes"
        )
    if mesh.has("file"):
        name = mesh.text("file")
        path = Path(name)
        if not path.is_absolute() and origin and Path(origin).parent.is_dir():
            path = Path(origin).parent / path
        return {"file": str(path)}
    shape = mesh.table("shape", set(SHAPES) | {"size", "periodic"})
    kinds = [k for k in SHAPES if shape.has(k)]
    if len(kinds) != 1:
        raise ScenarioError(
            f"mesh.shape must have exactly one of {', '.join(sorted(SHAPES))} (and size), got {sorted(shape.data)}"
        )
    kind = kinds[0]
    periodic = shape.choice("periodic", ("a1", "a2"), default=None)
    if periodic is not None and kind != "rectangle":
        raise ScenarioError("mesh.shape.periodic applies to the rectangle shape (a tube: periodic = 'a1')")
    f = shape.table(kind, SHAPES[kind])
    p = f"mesh.shape.{kind}"
    if kind == "rectangle":
        if shape.has("size"):
            raise ScenarioError("mesh.shape.size does not apply to the rectangle shape: give its nodes = [n1, n2]")
        nodes = f.vector("nodes", 2, required=True, integer=True)
        if min(nodes) < 2 or nodes[0] * nodes[1] > 4_000_000:
            raise ScenarioError(f"{p}.nodes must be at least [2, 2] and at most 4 million nodes, got {nodes}")
        args = {"a1_range": f.vector("a1", 2, required=True), "a2_range": f.vector("a2", 2, required=True)}
        if not all(r[1] > r[0] for r in args.values()):
            raise ScenarioError(f"{p}: a1 and a2 must be [low, high] with low < high")
        return {"shape": "triangulated_rectangle", "args": dict(args, nodes=tuple(nodes)), "periodic": periodic}
    size = shape.number("size", required=True, low=0.0, low_open=True)
    if kind == "disk":
        args = {
            "radius": f.number("radius", required=True, low=0.0, low_open=True),
            "center": f.vector("center", 2, default=[0.0, 0.0]),
        }
    elif kind == "annulus":
        args = {
            "inner": f.number("inner", required=True, low=0.0, low_open=True),
            "outer": f.number("outer", required=True, low=0.0, low_open=True),
            "center": f.vector("center", 2, default=[0.0, 0.0]),
        }
    elif kind == "polygon":
        holes = f.data.get("holes", [])
        if not isinstance(holes, list):
            raise ScenarioError(f"{p}.holes must be a list of polygons, got {holes!r}")
        args = {
            "vertices": _points(f"{p}.corners", f.data["corners"] if f.has("corners") else None, 3),
            "holes": [_points(f"{p}.holes[{i}]", h, 3) for i, h in enumerate(holes)],
        }
    else:
        args = {
            "a1_range": f.vector("a1", 2, required=True),
            "a2_range": f.vector("a2", 2, required=True),
            "center": f.vector("center", 2, required=True),
            "radius": f.number("radius", required=True, low=0.0, low_open=True),
        }
    _check_triangle_count(p, kind, args, size)
    return {"shape": kind, "size": size, "args": args}


MAX_TRIANGLES = 4_000_000


def _check_triangle_count(path, kind, args, size):
    """Refuse a size that would ask Triangle for more than MAX_TRIANGLES triangles (estimated
    from the shape's bounding area and the largest triangle, sqrt(3)/4 size^2)."""
    import math

    if kind in ("disk", "annulus"):  # area pi r^2
        r = args["radius" if kind == "disk" else "outer"]
        factors = (math.pi, r, r)
    elif kind == "polygon":
        xs, ys = zip(*args["vertices"])
        factors = (1.0, max(xs) - min(xs), max(ys) - min(ys))
    else:
        factors = (1.0, args["a1_range"][1] - args["a1_range"][0], args["a2_range"][1] - args["a2_range"][0])
    # by logarithms: a size of 1e-221 or a shape of 1e154 must not overflow or divide by zero
    logs = [math.log(v) for v in factors if v > 0]
    count = math.exp(min(700.0, sum(logs) - math.log(math.sqrt(3) / 4) - 2 * math.log(size))) if len(logs) == 3 else 0.0
    if count > MAX_TRIANGLES:
        raise ScenarioError(
            f"mesh.shape.size = {size:g} asks for about {count:.2g} triangles on {path}; at most "
            f"{MAX_TRIANGLES:,} are allowed: use a larger size"
        )


def make_triangle_mesh(spec):
    """The :class:`~cosserat_fem.trimesh.TriMesh` of a :func:`triangle_mesh_spec`."""
    from .. import meshes

    try:
        if "file" in spec:
            return meshes.read_mesh(spec["file"])
        if spec["shape"] == "triangulated_rectangle":
            mesh = meshes.triangulated_rectangle(**spec["args"])
            if spec["periodic"] is not None:
                axis = 0 if spec["periodic"] == "a1" else 1
                lo, hi = spec["args"]["a1_range" if axis == 0 else "a2_range"]
                mesh = meshes.periodic(mesh, (hi - lo, 0.0) if axis == 0 else (0.0, hi - lo))
            return mesh
        return getattr(meshes, spec["shape"])(**spec["args"], size=spec["size"])
    except CosseratError as exc:
        raise ScenarioError(f"mesh: {exc}") from None
