"""Triangle meshes: the generators, mesh files, and bad meshes refused with clear errors."""

import meshio
import numpy as np
import pytest

from cosserat_fem.errors import ConstraintError, MeshError
from cosserat_fem.meshes import annulus, disk, polygon, read_mesh, rectangle_with_hole, triangulated_rectangle
from cosserat_fem.trimesh import TriMesh

SQUARE = np.array([[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0]])


def test_generators_mesh_their_domains():
    d = disk(2.0, size=0.2, center=(1.0, -1.0))
    on = d.boundary_nodes
    assert np.allclose(np.linalg.norm(d.points[on] - [1.0, -1.0], axis=1), 2.0)  # boundary nodes on the circle
    n = int(on.sum())
    assert d.area() == pytest.approx(0.5 * n * 4.0 * np.sin(2 * np.pi / n))  # the inscribed n-gon
    # exact circle tangents at the boundary nodes, running with the boundary (domain on the left)
    radial = (d.points[on] - [1.0, -1.0]) / 2.0
    assert np.allclose(d.boundary_tangents[on], np.column_stack([-radial[:, 1], radial[:, 0]]), atol=1e-12)
    assert d.edge_lengths().max() < 1.6 * 0.2
    a = annulus(0.5, 1.0, size=0.1)
    r = np.linalg.norm(a.points[a.boundary_nodes], axis=1)
    assert np.all(np.isclose(r, 0.5) | np.isclose(r, 1.0))
    assert a.area() == pytest.approx(np.pi * 0.75, rel=0.01)
    p = polygon([[0, 0], [3, 0], [3, 2], [0, 2]], holes=[[[1, 0.5], [2, 0.5], [2, 1.5], [1, 1.5]]], size=0.25)
    assert p.area() == pytest.approx(6.0 - 1.0, rel=1e-12)
    h = rectangle_with_hole((0, 2), (0, 1), center=(1.0, 0.5), radius=0.25, size=0.1)
    assert h.area() == pytest.approx(2.0 - np.pi * 0.25**2, rel=0.01)
    t = triangulated_rectangle((0, 2), (0, 1), nodes=(5, 3))
    assert t.node_count == 15 and t.element_count == 16 and t.area() == pytest.approx(2.0)


def test_mesh_files_round_trip(tmp_path):
    d = disk(1.0, size=0.3)
    for name in ("disk.vtu", "disk.msh", "disk.obj"):
        path = tmp_path / name
        pts = np.column_stack([d.points, np.zeros(d.node_count)])
        extra = np.array([[5.0, 5.0, 0.0]])  # an unused point (gmsh files carry geometry points)
        meshio.write(path, meshio.Mesh(np.vstack([pts, extra]), [("triangle", d.triangles)]))
        m = read_mesh(path)
        assert m.node_count == d.node_count and m.element_count == d.element_count
        assert m.area() == pytest.approx(d.area(), rel=1e-12)


def test_the_meshes_in_the_repository_read():
    from pathlib import Path

    folder = Path(__file__).resolve().parents[1] / "meshes"
    files = sorted(folder.glob("*.msh")) + sorted(folder.glob("*.vtu"))
    assert len(files) >= 2
    for f in files:
        m = read_mesh(f)
        assert m.element_count > 50 and m.boundary_nodes.any()


def test_bad_meshes_are_refused_by_name(tmp_path):
    tris = np.array([[0, 1, 2], [0, 2, 3]])
    with pytest.raises(MeshError, match="triangle 1 .* degenerate"):
        TriMesh(np.array([[0, 0], [1, 0], [1, 1], [2, 2.0]]), np.array([[0, 1, 2], [0, 2, 3]]))
    with pytest.raises(MeshError, match="inverted.*first triangle 1"):
        TriMesh(SQUARE, np.array([[0, 1, 2], [0, 3, 2]]))
    assert TriMesh(SQUARE, tris[:, ::-1]).area() == pytest.approx(1.0)  # all clockwise: turned over
    pts = np.vstack([SQUARE, [[2.0, 0.0]]])
    with pytest.raises(MeshError, match="not manifold: edge \\(0, 2\\) belongs to 3 triangles"):
        TriMesh(pts, np.array([[0, 1, 2], [0, 2, 3], [0, 4, 2]]))
    bowtie = np.array([[0, 0], [1, 0], [1, 1], [2, 1], [2, 2.0]])
    with pytest.raises(MeshError, match="not manifold at node 2"):
        TriMesh(bowtie, np.array([[0, 1, 2], [2, 3, 4]]))
    two = np.vstack([SQUARE, SQUARE + 3.0])
    with pytest.raises(MeshError, match="2 disconnected pieces"):
        TriMesh(two, np.vstack([tris, tris + 4]))
    with pytest.raises(MeshError, match="node 4 belongs to no triangle"):
        TriMesh(np.vstack([SQUARE, [[9.0, 9.0]]]), tris)
    with pytest.raises(MeshError, match="names node 7"):
        TriMesh(SQUARE, np.array([[0, 1, 7]]))
    with pytest.raises(MeshError, match="non-finite"):
        TriMesh(np.array([[0, 0], [1, np.nan], [0, 1.0]]), np.array([[0, 1, 2]]))
    bad = tmp_path / "broken.msh"
    bad.write_text("this is not a mesh\n")
    with pytest.raises(MeshError, match="meshio cannot read the mesh file .*broken.msh"):
        read_mesh(bad)
    with pytest.raises(MeshError, match="does not exist"):
        read_mesh(tmp_path / "missing.vtu")
    curved = tmp_path / "curved.vtu"
    meshio.write(curved, meshio.Mesh(np.column_stack([SQUARE, [0, 0, 1, 0.0]]), [("triangle", tris)]))
    with pytest.raises(MeshError, match="not planar"):
        read_mesh(curved)
    with pytest.raises(MeshError, match="radius must be a finite number > 0"):
        disk(-1.0, size=0.1)
    with pytest.raises(MeshError, match="inner radius"):
        annulus(2.0, 1.0, size=0.1)


def test_selection_and_location():
    d = disk(1.0, size=0.2)
    assert np.array_equal(d.select("boundary"), d.boundary_nodes)
    assert np.array_equal(d.select({"boundary": True}), d.boundary_nodes)
    assert d.select(lambda a1, a2: a1 > 0.5).sum() == np.sum(d.points[:, 0] > 0.5)
    with pytest.raises(ConstraintError, match="selects no node"):
        d.select(lambda a1, a2: a1 > 5)
    with pytest.raises(ConstraintError, match="not known on a triangle mesh"):
        d.select("edge")
    with pytest.raises(ConstraintError, match=r"flat list of node numbers, got an array of shape \(1, 2\)"):
        d.select([[0, 1]])
    assert d.select([0, 3]).sum() == 2
    rng = np.random.default_rng(0)
    x = rng.uniform(-0.6, 0.6, (500, 2))
    e, xi, eta = d.locate(x[:, 0], x[:, 1])
    v = d.element_vertices()[e]
    back = v[:, 0] + xi[:, None] * (v[:, 1] - v[:, 0]) + eta[:, None] * (v[:, 2] - v[:, 0])
    assert np.abs(back - x).max() < 1e-12
    with pytest.raises(MeshError, match="outside"):
        d.locate(np.array([2.0]), np.array([0.0]))
