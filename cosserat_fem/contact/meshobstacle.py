"""A rigid obstacle given as a triangulated surface (any file meshio reads), through ipctk.

:class:`MeshObstacle` is an obstacle (name, mu, the prescribed motion x = R X + T of
:class:`~cosserat_fem.contact.obstacles.Obstacle`) in two parts:

- its ``local_distance`` is the exact distance to the triangles (``trisurface.surface_distance``),
  so the proxy points' barrier kappa / dhat * sum_k w_k b(d_k - offset) and their lagged friction
  are those of the analytic obstacles (:class:`~cosserat_fem.contact.analytic.ObstacleContact`): a
  sheet on a meshed plane or box top has the energy it has on the analytic one;
- its ``model()``, a :class:`MeshContact`, bounds every Newton step: ipctk's collision mesh holds
  the proxy's points (indices < n) and the obstacle's vertices at their prescribed positions
  (indices >= n), its filters keep only cloth-obstacle pairs (``make_static_obstacle_filter`` &
  ``make_connected_components_filter``: the proxy is one connected grid), LBVH finds them and
  ``AdditiveCCD`` gives the step (TOOLCHAIN.md: the default CCD can take minutes on flat-on-flat
  contact). No proxy triangle then crosses an obstacle triangle, so the obstacle's edges and
  corners cannot pass between proxy points either. It also refuses an overlapping start (a
  closed mesh holding cloth points: the count and the depth; an open one crossing the cloth).

Not in the potential: a barrier of the obstacle's sharp edges and corners against the cloth's
triangles and edges (:meth:`MeshContact.feature_terms` computes one through ipctk's
area-weighted collision set, whose energy jumps when an edge-edge pair degenerates: see
docs/contact.md). ipctk calls the Python barrier (:func:`_log_barrier_class`) from its worker
threads; that needs the GIL, so those evaluations run with one ipctk thread (:func:`_one_thread`).
"""

from __future__ import annotations

import contextlib
import math

import numpy as np

from ..errors import ContactError
from .obstacles import Obstacle, _num, _vec
from .selfcontact import import_ipctk
from .trisurface import check_surface, flat_features, is_closed, read_surface, surface_distance, winding_number

__all__ = ["MeshObstacle", "MeshContact"]


class MeshObstacle(Obstacle):
    """A rigid triangulated surface read from ``file`` (OBJ, STL, PLY, VTU, ... : meshio), or
    given as ``vertices`` (n, 3) and ``faces`` (m, 3); scaled by ``scale`` and moved by
    ``translate`` (3,) into its own frame, then by the prescribed ``motion``. It may be open (a
    floor patch, a terrain) or closed (then a cloth point inside it at the start is refused, with
    the depth). Needs ipctk."""

    kind = "mesh"
    convex = False

    def __init__(
        self,
        file=None,
        *,
        vertices=None,
        faces=None,
        scale=1.0,
        translate=(0.0, 0.0, 0.0),
        mu=0.0,
        motion=None,
        name=None,
    ):
        super().__init__(mu, motion, name)
        if (file is None) == (vertices is None):
            raise ContactError(f"{self.name}: give a mesh file or vertices and faces (one of them)")
        scale = _num(self.name, "scale", scale)
        shift = _vec(self.name, "translate", translate)
        if file is not None:
            V, F = read_surface(file, self.name)
            self.file = str(file)
        else:
            V, F = check_surface(vertices, faces, self.name)
            self.file = None
        self.vertices = V * scale + shift  # in the obstacle's own frame
        self.faces = F
        self.closed = is_closed(F)
        self.flat_edge, self.flat_vertex = flat_features(self.vertices, F)

    def model(self):
        """The contact model of the obstacle's edges and corners, and of the step bound (CCD)."""
        return MeshContact(self)

    def local_distance(self, X, hessian=True):
        """Unsigned distance to the triangles (its own frame): (phi (n,), grad (n, 3), hess (n, 3,
        3) or None); the proxy points never reach the surface (the CCD of :class:`MeshContact`), so
        the sign is not needed there."""
        if hessian:
            d, q, H = surface_distance(X, self.vertices, self.faces, hessian=True)
        else:
            (d, q), H = surface_distance(X, self.vertices, self.faces), None
        return d, (X - q) / np.maximum(d, 1e-300)[:, None], H

    def world_vertices(self, t):
        R, T = self.frame(t)
        return self.vertices @ R.T + T

    def local_mesh(self, extent):
        return self.vertices, self.faces

    def __repr__(self):
        return (
            f"MeshObstacle({self.name!r}, {len(self.vertices)} vertices, {len(self.faces)} triangles, mu={self.mu:g})"
        )


@contextlib.contextmanager
def _one_thread(ipctk):
    previous = ipctk.get_num_threads()
    ipctk.set_num_threads(1)
    try:
        yield
    finally:
        ipctk.set_num_threads(previous)


def _log_barrier_class(ipctk):
    class _LogBarrier(ipctk.Barrier):
        """b(g) = -(g - dhat)^2 log(g / dhat) of the gap g = sqrt(s) - offset, as a function of
        the squared distance s that ipctk passes (and its derivatives in s)."""

        def __init__(self, dhat, offset):
            ipctk.Barrier.__init__(self)
            self.dhat, self.offset = dhat, offset

        def _parts(self, s):
            r = math.sqrt(s)
            g, h = r - self.offset, self.dhat
            if g >= h:
                return r, 0.0, 0.0, 0.0
            if g <= 0:
                return r, math.inf, -math.inf, math.inf
            L = math.log(g / h)
            return (
                r,
                -((g - h) ** 2) * L,
                -2 * (g - h) * L - (g - h) ** 2 / g,
                -2 * L - 4 * (g - h) / g + (g - h) ** 2 / g**2,
            )

        def __call__(self, s, shat):
            return self._parts(s)[1]

        def first_derivative(self, s, shat):
            r, _, b1, _ = self._parts(s)
            return b1 / (2 * r) if b1 else 0.0

        def second_derivative(self, s, shat):
            r, _, b1, b2 = self._parts(s)
            return (b2 - b1 / r) / (4 * s) if (b1 or b2) else 0.0

        def units(self, shat):
            return 1.0

    return _LogBarrier


class MeshContact:
    """The obstacle's edges and corners against the cloth, and the CCD step bound of the cloth
    against all of its triangles (the contact-model protocol of model.py); the proxy points'
    barrier and friction are :class:`~cosserat_fem.contact.analytic.ObstacleContact`'s, on the
    obstacle's exact distance (:meth:`MeshObstacle.local_distance`)."""

    space = "dofs"

    def __init__(self, obstacle):
        self.o = obstacle

    def bind(self, contact, problem):
        ipctk = import_ipctk()
        self.ipc, self.c, self.proxy = ipctk, contact, contact.proxy
        n = self.n = self.proxy.count
        F = np.vstack([self.proxy.faces, self.o.faces + n]).astype(np.int32)
        rest = np.vstack([self.proxy.points(problem.shell.rest_dofs), self.o.vertices])
        E = ipctk.edges(np.asfortranarray(F))
        self.mesh = ipctk.CollisionMesh(np.asfortranarray(rest), np.asfortranarray(E), np.asfortranarray(F))
        self.mesh.can_collide = ipctk.make_static_obstacle_filter(n) & ipctk.make_connected_components_filter(
            np.asfortranarray(F)
        )
        # ipctk weighs a pair by the rest areas of its primitives (a quarter of the point's area
        # for a point-triangle pair, of the two edges' areas for an edge pair; a pair that
        # degenerates keeps its weight, so the energy is continuous). The cloth's areas are 0:
        # its points are ObstacleContact's. The obstacle's corners and edges that are not in a
        # flat region get the mean rest area of a proxy point, the flat ones 0.
        edges = np.asarray(self.mesh.edges)
        area = float(self.proxy.weights.mean())
        va = np.zeros(len(rest))
        va[n:] = np.where(self.o.flat_vertex, 0.0, area)
        ea = np.zeros(len(edges))
        for i in np.flatnonzero(edges.min(axis=1) >= n):
            key = tuple(sorted(int(v) - n for v in edges[i]))
            ea[i] = 0.0 if self.o.flat_edge.get(key, False) else area
        self.mesh.vertex_areas, self.mesh.edge_areas = va, ea
        self.barrier = _log_barrier_class(ipctk)(contact.dhat, contact.offset)
        self.reach = contact.dhat + contact.offset  # pairs nearer than this are collisions
        # kappa / dhat per rest area: ipctk's weight of a pair is a quarter of its area
        self.potential = ipctk.BarrierPotential(self.barrier, self.reach, 4.0 * contact.scale, False)
        self.broad = ipctk.LBVH()
        self.ccd = ipctk.AdditiveCCD()
        PSD = ipctk.PSDProjectionMethod
        self.projection = PSD.CLAMP if contact.projected else PSD.NONE  # of each pair's Hessian

    def _V(self, x, t):
        return np.asfortranarray(np.vstack([x, self.o.world_vertices(t)]))

    def _build(self, V):
        col = self.ipc.NormalCollisions()
        col.use_area_weighting = True
        col.build(self.mesh, V, self.reach, 0.0, self.broad)
        return col

    def clear(self, x, t):
        V = self._V(x, t)
        if self.ipc.has_intersections(self.mesh, V, self.broad):
            return False
        col = self._build(V)
        return not len(col) or col.compute_minimum_distance(self.mesh, V) > self.c.offset**2

    def check(self, x, t):
        o = self.o
        Vo = o.world_vertices(t)
        if o.closed:
            inside = np.abs(winding_number(x, Vo, o.faces)) > 0.5
            if inside.any():
                d, _ = surface_distance(x[inside], Vo, o.faces)
                k = int(np.argmax(d))
                p = x[inside][k]
                raise ContactError(
                    f"obstacle {o.name!r} overlaps the cloth at t = {t:g}: {int(inside.sum())} surface point(s) inside "
                    f"it, the deepest by {d[k] + self.c.offset:.4g} at ({p[0]:.4g}, {p[1]:.4g}, {p[2]:.4g}); "
                    "move the obstacle or the cloth apart (the gap must be > 0 at the start)"
                )
        if not self.clear(x, t):
            d, _ = surface_distance(x, Vo, o.faces)
            k = int(np.argmin(d))
            raise ContactError(
                f"obstacle {o.name!r} crosses or touches the cloth at t = {t:g} (its triangles and the surface "
                f"intersect or are closer than the offset, near ({x[k, 0]:.4g}, {x[k, 1]:.4g}, {x[k, 2]:.4g})); "
                "move the obstacle or the cloth apart"
            )

    def terms(self, x, t, eps_u, tangent):
        """No energy of its own (see :meth:`feature_terms`): the proxy points' barrier and
        friction are ObstacleContact's; this model bounds the steps."""
        return 0.0, 0.0, np.zeros(self.proxy.W.shape[1]), None

    def feature_terms(self, x, t, tangent=False):
        """The barrier of the obstacle's corners and edges against the cloth's triangles and
        edges, through ipctk's area-weighted collision set (not used in the potential yet: its
        energy is not continuous when an edge-edge pair degenerates to a point-edge pair, which
        the energy balance of a cloth dropped on a chair of boxes showed, 0.22 of 119 over one time
        unit)."""
        V = self._V(x, t)
        col = self._build(V)
        m = 3 * self.n
        if not len(col):
            return 0.0, np.zeros(self.proxy.W.shape[1]), None
        with _one_thread(self.ipc):
            B = float(self.potential(col, self.mesh, V))
            g = self.potential.gradient(col, self.mesh, V)
            H = self.potential.hessian(col, self.mesh, V, self.projection) if tangent else None
        Hd = None if H is None else (self.proxy.WT @ (H.tocsr()[:m, :m] @ self.proxy.W)).tocsr()
        return B, self.proxy.WT @ g[:m], Hd

    def max_step(self, x0, x1, t):
        return float(
            self.ipc.compute_collision_free_stepsize(
                self.mesh, self._V(x0, t), self._V(x1, t), self.c.offset, self.broad, self.ccd
            )
        )

    def commit(self, x, t):
        pass

    def report(self, x, t):
        V = self._V(x, t)
        col = self._build(V)
        out = {"self": False, "active": 0, "normal_force": np.zeros(3), "min_distance": math.inf}
        if len(col):
            out["min_distance"] = math.sqrt(col.compute_minimum_distance(self.mesh, V)) - self.c.offset
        out["friction_force"] = np.zeros(3)
        return out
