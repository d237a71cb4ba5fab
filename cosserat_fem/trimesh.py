"""Triangle meshes of the parameter plane (a1, a2): any planar domain as Omega.

A :class:`TriMesh` is checked when it is made: finite coordinates, valid indices, no unused
point, no degenerate or inverted triangle, no edge shared by more than two triangles, no vertex
where two pieces touch, one connected piece. Triangles are stored counter-clockwise (a mesh whose
triangles all run clockwise is turned over; a mix is refused: those triangles are inverted).
The mesh also carries its edges, each with a global unit normal, and the boundary.
"""

from __future__ import annotations

import numpy as np
import scipy.sparse as sp
from scipy.sparse.csgraph import connected_components
from scipy.spatial import cKDTree

from .errors import ConstraintError, MeshError

__all__ = ["TriMesh"]

#: a triangle whose area is below this times its longest edge squared is degenerate
DEGENERATE = 1e-10
#: a boundary node where the boundary turns by more than this [rad] is a corner
CORNER = np.radians(30.0)
#: barycentric tolerance of point location, relative to the element
LOCATE_TOL = 1e-9


class TriMesh:
    """A conforming triangulation of a planar parametric domain.

    points: (n, 2) node coordinates (a1, a2); triangles: (m, 3) node indices.
    boundary_tangents: optional (n, 2) unit tangents of the exact boundary curve at the boundary
        nodes, NaN where unknown (the generators give them for circles; else they are estimated
        from the mesh); boundary_curvature: optional (n,) its signed curvature there [1/length].
    name: a label for messages (the file name, the shape).
    element_points: optional (m, 3, 2) vertex coordinates of every triangle, for a periodic mesh
        whose seam nodes are shared by triangles on both sides of the seam (``meshes.periodic``):
        the geometry of each triangle (and of each edge) is then its own, and ``points`` only
        names one place for each node.
    """

    def __init__(
        self, points, triangles, *, boundary_tangents=None, boundary_curvature=None, name="mesh", element_points=None
    ):
        self.name = str(name)
        p = _array("points", points, float)
        t = _array("triangles", triangles, None)
        if p.ndim != 2 or p.shape[1] != 2 or p.shape[0] < 3:
            raise MeshError(f"{self.name}: points must have shape (n, 2) with n >= 3, got {p.shape}")
        if not np.all(np.isfinite(p)):
            raise MeshError(f"{self.name}: point {int(np.argwhere(~np.isfinite(p))[0, 0])} has a non-finite coordinate")
        if t.ndim != 2 or t.shape[1] != 3 or t.shape[0] < 1:
            raise MeshError(f"{self.name}: triangles must have shape (m, 3) with m >= 1, got {t.shape}")
        if not np.issubdtype(t.dtype, np.integer):
            if not np.all(np.isfinite(t)) or not np.all(t == np.round(t)):
                raise MeshError(f"{self.name}: triangles must hold integer node indices")
        t = t.astype(np.int64)
        bad = (t < 0) | (t >= p.shape[0])
        if bad.any():
            i = int(np.argwhere(bad)[0, 0])
            raise MeshError(f"{self.name}: triangle {i} names node {int(t[bad][0])}, outside 0..{p.shape[0] - 1}")
        used = np.zeros(p.shape[0], dtype=bool)
        used[t.ravel()] = True
        if not used.all():
            raise MeshError(
                f"{self.name}: node {int(np.flatnonzero(~used)[0])} belongs to no triangle "
                f"({int((~used).sum())} unused); remove unused points (read_mesh does)"
            )
        self.points = p
        if element_points is None:
            element_points = p[t]
        element_points = _array("element_points", element_points, float)
        if element_points.shape != t.shape + (2,) or not np.all(np.isfinite(element_points)):
            raise MeshError(f"{self.name}: element_points must be finite, shape {t.shape + (2,)}")
        self.triangles, self._element_points = _oriented(self.name, element_points, t)
        self._topology()
        self.boundary_tangents = self._tangents(boundary_tangents, boundary_curvature)
        for a in (self.points, self.triangles):
            a.setflags(write=False)

    # ----------------------------------------------------------------------------------------
    def _topology(self):
        t = self.triangles
        m = t.shape[0]
        # local edge i joins local vertices (i+1, i+2): the edge opposite vertex i
        directed = np.stack([t[:, [1, 2, 0]], t[:, [2, 0, 1]]], axis=2).reshape(-1, 2)  # (3 m, 2)
        v = self._element_points
        ends = np.stack([v[:, [1, 2, 0]], v[:, [2, 0, 1]]], axis=2).reshape(-1, 2, 2)  # (3 m, end, 2)
        key = np.sort(directed, axis=1)
        edges, inverse, counts = np.unique(key, axis=0, return_inverse=True, return_counts=True)
        inverse = inverse.ravel()
        if np.any(counts > 2):
            e = edges[np.argmax(counts > 2)]
            raise MeshError(
                f"{self.name}: the mesh is not manifold: edge ({int(e[0])}, {int(e[1])}) belongs to "
                f"{int(counts.max())} triangles (at most 2 may share an edge)"
            )
        # two triangles that run an edge the same way overlap (one is folded over the other)
        forward = directed[:, 0] < directed[:, 1]
        fwd = np.bincount(inverse, weights=forward, minlength=edges.shape[0])
        same = (counts == 2) & (fwd != 1)
        if same.any():
            tri = np.flatnonzero(inverse == np.argmax(same)) // 3
            raise MeshError(
                f"{self.name}: triangles {int(tri[0])} and {int(tri[1])} lie on the same side of their "
                "common edge (they overlap): the mesh folds over"
            )
        self.edges = edges  # (ne, 2), sorted node pairs
        self.element_edges = inverse.reshape(m, 3)  # (m, 3): global edge of local edge i
        self.boundary_edge = counts == 1
        # each edge's geometry from one of its triangles: (ne, 2, 2), the ends in the edge's order
        first = np.zeros(edges.shape[0], dtype=np.int64)
        first[inverse[::-1]] = np.arange(inverse.size)[::-1]
        self.edge_points = np.where((directed[first, 0] == edges[:, 0])[:, None, None], ends[first], ends[first, ::-1])
        self._directed, self._directed_ends = directed, ends
        tangent = self.edge_points[:, 1] - self.edge_points[:, 0]
        tangent /= np.linalg.norm(tangent, axis=1)[:, None]
        #: global unit normal of every edge: its tangent (from the lower node to the higher) turned
        #: by -90 degrees; neighbours share it, which keeps the normal-derivative dofs consistent
        self.edge_normals = np.column_stack([tangent[:, 1], -tangent[:, 0]])
        n = self.points.shape[0]
        bnodes = edges[self.boundary_edge].ravel()
        per_node = np.bincount(bnodes, minlength=n)
        if np.any((per_node != 0) & (per_node != 2)):
            v = int(np.argmax((per_node != 0) & (per_node != 2)))
            raise MeshError(
                f"{self.name}: the mesh is not manifold at node {v}: {int(per_node[v])} boundary edges meet "
                "there (two pieces touch at a point)"
            )
        self.boundary_nodes = per_node > 0
        adjacency = sp.coo_matrix(
            (np.ones(m * 3), (np.repeat(np.arange(m), 3), self.element_edges.ravel())), shape=(m, edges.shape[0])
        ).tocsr()
        pieces, label = connected_components(adjacency @ adjacency.T, directed=False)
        if pieces > 1:
            sizes = np.bincount(label)
            raise MeshError(
                f"{self.name}: the mesh has {pieces} disconnected pieces (of {', '.join(str(s) for s in sizes[:5])} "
                "triangles); mesh one connected domain"
            )

    def _tangents(self, given, curvature):
        """Unit boundary tangents at boundary nodes (zero elsewhere), (n, 2), running with the
        boundary (the domain on the left); also sets the neighbours along the boundary, the
        signed curvature (positive where the boundary turns left, as a disk's does) and the
        corners."""
        n = self.points.shape[0]
        out = np.zeros((n, 2))
        # boundary edges as they run in their (counter-clockwise) triangles
        on = self.boundary_edge[self.element_edges.ravel()]
        run = self._directed[on]
        #: next and previous node along the boundary (domain on the left), -1 off the boundary
        self.boundary_next = np.full(n, -1)
        self.boundary_prev = np.full(n, -1)
        self.boundary_next[run[:, 0]] = run[:, 1]
        self.boundary_prev[run[:, 1]] = run[:, 0]
        vec = self._directed_ends[on, 1] - self._directed_ends[on, 0]
        length = np.linalg.norm(vec, axis=1)
        # second-order estimate at a node: the derivative of the parabola through the previous,
        # this and the next node, sum of the unit tangents weighted by the other side's length
        unit = vec / length[:, None]
        incoming = np.zeros((n, 2))
        outgoing = np.zeros((n, 2))
        len_in = np.zeros(n)
        len_out = np.zeros(n)
        incoming[run[:, 1]] = unit
        len_in[run[:, 1]] = length
        outgoing[run[:, 0]] = unit
        len_out[run[:, 0]] = length
        #: at boundary nodes, the vectors to the next and to the previous boundary node (zero
        #: elsewhere), (n, 2) each: the directions of the two boundary edges
        self.boundary_out = outgoing * len_out[:, None]
        self.boundary_in = -incoming * len_in[:, None]
        est = incoming * len_out[:, None] + outgoing * len_in[:, None]
        b = self.boundary_nodes
        out[b] = est[b] / np.linalg.norm(est[b], axis=1)[:, None]
        #: turning angle of the boundary at each boundary node [rad] (0 elsewhere)
        self.boundary_turning = np.zeros(n)
        cross = incoming[:, 0] * outgoing[:, 1] - incoming[:, 1] * outgoing[:, 0]
        dot = np.einsum("nc,nc->n", incoming, outgoing)
        self.boundary_turning[b] = np.arctan2(cross[b], dot[b])
        #: signed curvature of the boundary at its nodes [1/length] (estimated: turning angle
        #: over the mean length of the two edges)
        self.boundary_curvature = np.zeros(n)
        self.boundary_curvature[b] = self.boundary_turning[b] / (0.5 * (len_in[b] + len_out[b]))
        exact = np.zeros(n, dtype=bool)
        if given is not None:
            g = _array("boundary_tangents", given, float)
            if g.shape != (n, 2):
                raise MeshError(f"{self.name}: boundary_tangents must have shape ({n}, 2)")
            exact = b & np.all(np.isfinite(g), axis=1)
            norm = np.linalg.norm(g[exact], axis=1)
            if np.any(norm <= 0):
                raise MeshError(f"{self.name}: boundary_tangents must be non-zero at the boundary nodes")
            g = g[exact] / norm[:, None]
            sign = np.sign(np.einsum("nc,nc->n", g, out[exact]))
            out[exact] = g * np.where(sign == 0, 1.0, sign)[:, None]
            if curvature is not None:
                k = _array("boundary_curvature", curvature, float)
                if k.shape != (n,) or not np.all(np.isfinite(k[exact])):
                    raise MeshError(
                        f"{self.name}: boundary_curvature must have shape ({n},), finite where tangents are given"
                    )
                self.boundary_curvature[exact] = k[exact]
        #: boundary nodes where the boundary turns by more than CORNER (and no exact tangent was
        #: given): their derivative dofs follow the two edges (cosserat_fem.fem.trispace)
        self.corners = b & ~exact & (np.abs(self.boundary_turning) > CORNER)
        return out

    # ----------------------------------------------------------------------------------------
    @property
    def node_count(self):
        return self.points.shape[0]

    @property
    def element_count(self):
        return self.triangles.shape[0]

    @property
    def edge_count(self):
        return self.edges.shape[0]

    @property
    def shape(self):
        """(node_count,): the mesh is not a tensor-product grid."""
        return (self.node_count,)

    def nodes(self):
        """Parametric coordinates (a1, a2) of every node, (node_count, 2)."""
        return self.points.copy()

    def elements(self):
        """Node indices of every triangle, counter-clockwise, (element_count, 3)."""
        return self.triangles.copy()

    def element_vertices(self):
        """(element_count, 3, 2) vertex coordinates (each triangle's own on a periodic mesh)."""
        return self._element_points.copy()

    def edge_lengths(self):
        return np.linalg.norm(self.edge_points[:, 1] - self.edge_points[:, 0], axis=1)

    def node_sizes(self):
        """Mean length of the edges at each node, (node_count,) [length]."""
        length = self.edge_lengths()
        total = np.bincount(self.edges.ravel(), weights=np.repeat(length, 2), minlength=self.node_count)
        return total / np.bincount(self.edges.ravel(), minlength=self.node_count)

    def area(self):
        v = self.element_vertices()
        return float(0.5 * np.sum(_signed_double_area(v)))

    def locate(self, a1, a2):
        """Triangle and reference coordinates (xi, eta) of parametric points (same shape each).

        Points outside the mesh (beyond a relative 1e-9 of an element) are refused."""
        a1 = np.asarray(a1, dtype=float)
        a2 = np.asarray(a2, dtype=float)
        if a1.shape != a2.shape:
            raise MeshError(f"a1 and a2 must have the same shape, got {a1.shape} and {a2.shape}")
        x = np.column_stack([a1.ravel(), a2.ravel()])
        if not np.all(np.isfinite(x)):
            raise MeshError(f"{self.name}: parametric points must be finite")
        if not hasattr(self, "_tree"):
            self._tree = cKDTree(self.element_vertices().mean(axis=1))
        v = self.element_vertices()
        e = np.full(x.shape[0], -1)
        xi = np.zeros((x.shape[0], 2))
        todo = np.arange(x.shape[0])
        for k in (8, 32, 128, self.element_count):
            if todo.size == 0:
                break
            k = min(k, self.element_count)
            _, cand = self._tree.query(x[todo], k=k)
            cand = np.asarray(cand).reshape(todo.size, k)
            lam = _barycentric(v[cand], x[todo][:, None, :])  # (p, k, 2)
            inside = (lam[..., 0] >= -LOCATE_TOL) & (lam[..., 1] >= -LOCATE_TOL) & (lam.sum(-1) <= 1 + LOCATE_TOL)
            hit = inside.any(axis=1)
            first = np.argmax(inside, axis=1)
            rows = np.flatnonzero(hit)
            e[todo[rows]] = cand[rows, first[rows]]
            xi[todo[rows]] = lam[rows, first[rows]]
            todo = todo[~hit]
        if todo.size:
            i = todo[0]
            raise MeshError(
                f"{todo.size} parametric point(s) lie outside the {self.name}, first ({x[i, 0]:.6g}, {x[i, 1]:.6g})"
            )
        xi = np.clip(xi, 0.0, 1.0)
        return e.reshape(a1.shape), xi[:, 0].reshape(a1.shape), xi[:, 1].reshape(a1.shape)

    def sample(self, per_element=2):
        """Points refining every triangle ``per_element`` times and the small triangles between
        them: (a1 (p,), a2 (p,), cells (c, 3)); the nodes are among the points, shared points
        appear once, by the mesh's topology: a sample on an edge or at a node is keyed by the
        nodes it lies between and its weights on them, so the two sides of a periodic seam give one
        point (keyed by coordinates they came twice, 1e-15 apart when evaluated, and the crossing
        test counted 6 and 10 false pairs on a 13 x 7 tube). Output files and renders use it as
        ``Grid.refined`` is used on grids."""
        k = int(per_element)
        i, j = np.meshgrid(np.arange(k + 1), np.arange(k + 1), indexing="ij")
        keep = (i + j) <= k
        xi, eta = i[keep] / k, j[keep] / k  # (s,)
        local = -np.ones((k + 1, k + 1), dtype=int)
        local[i[keep], j[keep]] = np.arange(xi.size)
        cells = []
        for a in range(k):
            for b in range(k - a):
                cells.append((local[a, b], local[a + 1, b], local[a, b + 1]))
                if a + b < k - 1:
                    cells.append((local[a + 1, b], local[a + 1, b + 1], local[a, b + 1]))
        cells = np.array(cells)
        v = self.element_vertices()
        x = (
            v[:, None, 0]
            + xi[None, :, None] * (v[:, None, 1] - v[:, None, 0])
            + eta[None, :, None] * (v[:, None, 2] - v[:, None, 0])
        )
        x = x.reshape(-1, 2)
        # the key of each sample: its (node, weight) pairs sorted by node, the nodes of zero weight
        # left out (-1), and the element for a sample inside it (all three weights > 0)
        m, s = self.element_count, xi.size
        w = np.broadcast_to(np.stack([k - i[keep] - j[keep], i[keep], j[keep]], axis=1), (m, s, 3))
        nodes = np.where(w > 0, self.triangles[:, None, :], -1)
        order = np.argsort(nodes, axis=2, kind="stable")
        inside = np.where((w > 0).all(axis=2), np.arange(m)[:, None], -1)[:, :, None]
        key = np.concatenate(
            [np.take_along_axis(nodes, order, 2), np.take_along_axis(w, order, 2), inside], axis=2
        ).reshape(m * s, 7)
        _, first, inverse = np.unique(key, axis=0, return_index=True, return_inverse=True)
        inverse = inverse.ravel()
        all_cells = (cells[None, :, :] + xi.size * np.arange(self.element_count)[:, None, None]).reshape(-1, 3)
        return x[first, 0], x[first, 1], inverse[all_cells]

    def select(self, where, *, what="selection"):
        """Bool mask (node_count,) of the nodes selected by ``where``: a callable (a1, a2) -> bool
        array evaluated at the nodes, "boundary" (or {"boundary": True}) for every boundary
        node, or an array of node indices."""
        n = self.node_count
        if isinstance(where, dict) and set(where) == {"boundary"} and where["boundary"] is True:
            where = "boundary"
        if isinstance(where, str):
            if where != "boundary":
                raise ConstraintError(f"{what}: where = {where!r} is not known on a triangle mesh; use 'boundary'")
            mask = self.boundary_nodes.copy()
        elif callable(where):
            try:
                mask = where(self.points[:, 0], self.points[:, 1])
            except Exception as exc:
                raise ConstraintError(f"{what}: the where callable failed at the nodes: {exc!r}") from exc
            mask = np.asarray(mask)
            if mask.shape == ():
                mask = np.full(n, bool(mask))
            if mask.shape != (n,) or mask.dtype != bool:
                raise ConstraintError(
                    f"{what}: where(a1, a2) must return a bool array shaped like a1, got {mask.dtype} array of shape {mask.shape}"
                )
        else:
            try:
                idx = np.asarray(where, dtype=float)
            except (TypeError, ValueError):
                raise ConstraintError(
                    f"{what}: where must be a callable (a1, a2) -> bool array, 'boundary' or node indices, got {where!r}"
                ) from None
            if idx.ndim > 1:
                raise ConstraintError(
                    f"{what}: on a triangle mesh, node indices are a flat list of node numbers, got an array of "
                    f"shape {idx.shape} ((k, l) pairs are for rectangle grids)"
                )
            idx = idx.ravel()
            if not np.all(idx == np.round(idx)) or np.any((idx < 0) | (idx >= n)):
                raise ConstraintError(f"{what}: node indices must be integers in 0..{n - 1}")
            mask = np.zeros(n, dtype=bool)
            mask[idx.astype(int)] = True
        if not mask.any():
            raise ConstraintError(f"{what}: where selects no node of the {self.name}")
        return mask

    def __repr__(self):
        return f"TriMesh({self.name}: {self.node_count} nodes, {self.element_count} triangles)"


def _array(name, value, dtype):
    try:
        return np.array(value, dtype=dtype)
    except (TypeError, ValueError):
        raise MeshError(f"{name} must be an array of numbers") from None


def _signed_double_area(v):
    d1 = v[:, 1] - v[:, 0]
    d2 = v[:, 2] - v[:, 0]
    return d1[:, 0] * d2[:, 1] - d1[:, 1] * d2[:, 0]


def _oriented(name, v, t):
    """Triangles (and their vertex coordinates v, (m, 3, 2)) counter-clockwise; refuse
    degenerate ones and a mix of orientations."""
    a2 = _signed_double_area(v)
    longest = np.max(np.linalg.norm(v - v[:, [1, 2, 0]], axis=2), axis=1)
    small = np.abs(a2) <= 2 * DEGENERATE * longest**2
    if small.any():
        i = int(np.argmax(small))
        raise MeshError(
            f"{name}: triangle {i} (nodes {', '.join(str(int(k)) for k in t[i])}) is degenerate: its area "
            f"{0.5 * abs(a2[i]):.3g} is nil against its size {longest[i]:.3g} (collinear or repeated nodes)"
        )
    negative = a2 < 0
    if negative.all():
        return t[:, [0, 2, 1]].copy(), v[:, [0, 2, 1]].copy()
    if negative.any():
        bad = np.flatnonzero(negative if negative.sum() <= (~negative).sum() else ~negative)
        raise MeshError(
            f"{name}: {bad.size} triangle(s) are inverted (they run the other way round from the rest), "
            f"first triangle {int(bad[0])} (nodes {', '.join(str(int(k)) for k in t[bad[0]])})"
        )
    return t.copy(), v.copy()


def _barycentric(v, x):
    """Reference coordinates (xi, eta) of points x (p, 1, 2) in triangles v (p, k, 3, 2)."""
    J = np.stack([v[..., 1, :] - v[..., 0, :], v[..., 2, :] - v[..., 0, :]], axis=-1)  # (p, k, 2, 2)
    d = x - v[..., 0, :]
    det = J[..., 0, 0] * J[..., 1, 1] - J[..., 0, 1] * J[..., 1, 0]
    xi = (J[..., 1, 1] * d[..., 0] - J[..., 0, 1] * d[..., 1]) / det
    eta = (-J[..., 1, 0] * d[..., 0] + J[..., 0, 0] * d[..., 1]) / det
    return np.stack([xi, eta], axis=-1)
