"""Self-contact of the proxy triangulation through ipctk (the IPC toolkit, Ferguson et al.).

The collision mesh is the proxy itself: its vertices are the proxy points x = W q, so ipctk's
gradient (3 n, interleaved as the proxy's rows) and Hessian (3 n x 3 n) come back to the dofs as
W^T g and W^T H W (:class:`~cosserat_fem.contact.proxy.Proxy`). The barrier is ipctk's
``BarrierPotential`` with the physical barrier and area weighting, so its stiffness is the
contact's kappa [pressure] as for the obstacles; the step bound is ipctk's
``compute_collision_free_stepsize`` with ``AdditiveCCD`` (its default tight-inclusion CCD can
take minutes on flat-on-flat contact, TOOLCHAIN.md), and an LBVH broad phase. Self-friction
(``self_friction`` mu, the ``friction`` key of ``[contact]``) is ipctk's ``FrictionPotential``:
the pairs within dhat at the last accepted state, each with its normal force and tangent basis
lagged there, and the smoothed Coulomb potential mu lambda f0(|T^T (x - x^n)|) of the step's
relative motion (eps_u = eps_v dt, as the obstacles').

Neighbouring proxy triangles are excluded by ipctk (they share vertices); a grid's proxy at
rest must keep dhat < h_proxy / sqrt(2), or non-adjacent neighbours start inside each other's
barrier (checked in :meth:`bind`).

The broad phase is kept between evaluations: the candidate pairs are built at positions x_b
with the boxes inflated to catch every pair within dhat + margin (margin: half the room between
dhat and spacing / sqrt 2, see :meth:`bind`), and reused
while no proxy point has moved more than margin / 2 from x_b. That is conservative: a point of a
triangle or edge is a convex combination of its vertices, so it moves at most as far as the
farthest of them, and the distance of two primitives changes by at most twice that, so a pair
within dhat now was within dhat + margin at x_b. The step bound reuses them when both ends of
the step are within margin / 2 of x_b (along a straight step every point stays within the
larger of its two displacements), else it runs ipctk's own broad phase. With the candidates
goes their floor: the smallest distance of any candidate pair at x_b (or dhat + reach + margin
when none is that close; a pair that is not a candidate was farther than that). At a state
whose points are at most m from x_b every pair is at least floor - 2 m apart, so while that
exceeds dhat + reach the collision set is empty without a narrow phase, and while it stays > 0
along a straight step from an accepted state (free of intersections) the state reached is free of
them too: an intersection can only begin where an edge touches a triangle, an edge-edge or
vertex-face distance of 0. (The step bound keeps ipctk's CCD, which also keeps a tenth of each
pair's distance: its conservative rescaling.) (A draped tablecloth's
self-contact has no pair within dhat at all; its collision builds and intersection tests were
15 % of the run.)

The guarantee (docs/contact.md): the true surface over a proxy cell is within the cell's chord
bound b of the proxy (``chordbound``), so two patches cannot cross while their proxy primitives
stay more than b_A + b_B apart. Every commit measures that clearance. With ``self_margin``
(off by default, see :class:`~cosserat_fem.contact.Contact`), every collision pair gets its own minimum distance (ipctk's
``dmin``, set per collision) safety x (b_A + b_B), b of a primitive the largest of its
vertices' bounds, lagged from the last accepted state (fixed during a Newton solve, so the
barrier, its gradient and Hessian stay exact); the barrier is +inf below it, so the line search
backs off any step that would bring a pair closer, and the CCD (minimum distance 0) keeps
pairs from jumping through each other. Pairs are collected within dhat + the largest dmin.
A pair closer than its new dmin at the commit gets the dmin it was solved with plus 0.9 x the
room above it (the state stays admissible, and a pair resting on its barrier keeps its dmin);
the commit measures the clearance min (d - b_A - b_B) over the pairs.
"""

from __future__ import annotations

import math

import numpy as np

from ..errors import ContactError
from .certify import at_anchor
from .tridist import _point_segment_sq

__all__ = ["SelfContact", "import_ipctk", "NEAR"]

#: primitives whose first vertices are within NEAR proxy cells of each other on the parameter
#: grid keep the minimum distance 0: they are one patch of the surface (the chord bound is about
#: two layers, and a patch a few cells wide cannot pass through itself unless the surface folds
#: more sharply than the proxy resolves; not proved here)
NEAR = 3

#: how far (relative) the numpy distances of :meth:`SelfContact._approx_d2` may be from ipctk's.
#: They matter only near d = dmin + dhat, the end of a pair's barrier: there, for a line-line
#: distance, the round-off is about eps |w| / (d sin), w the offset of the edges' first points
#: (|w| / d < 10 on a proxy whose dhat is a third of its spacing), and the lines within 1e-4 rad
#: of parallel are left to ipctk (NaN), so it is below 1e-11; the point-plane and point-line
#: types are better conditioned. A pair misjudged within ROUND is at its barrier's end, where its
#: value and derivatives vanish.
ROUND = 1e-6

#: two edges whose squared sine of angle is below this are parallel: the numpy distances leave
#: them to ipctk, and the certificate takes their segments' distance (ipctk gives the lines')
PARALLEL = 1e-8

#: with minimum distances the candidates are built for HEADROOM x the points' bounds, so that
#: the bounds' slow growth (the ratchet) does not rebuild them at every commit
HEADROOM = 1.25

#: at most this many pairs of proxy cells per commit get the refined certificate of the pairs
#: whose clearance is <= 0 (contact/certify.py, about 0.25 ms each compiled; with more, none
#: does: the others keep theirs, and the clearance stays <= 0)
REFINED_CELL_PAIRS = 20_000
#: the refined pairs are certified in batches of this many, the least first, and a batch with a
#: pair still <= 0 ends the refinement (the clearance is <= 0 whatever the rest give)
REFINED_BATCH = 1024


def import_ipctk():
    try:
        import ipctk
    except ImportError:
        raise ContactError(
            "self-contact needs ipctk (the IPC toolkit, a dependency of cosserat-fem): pip install ipctk, "
            "or switch it off ([contact] self = false, Contact(self_contact=False))"
        ) from None
    return ipctk


class SelfContact:
    """The proxy against itself: barrier and AdditiveCCD step bound through ipctk."""

    is_self = True

    def bind(self, contact, problem):
        ipctk = import_ipctk()
        self.ipc = ipctk
        self.c = contact
        self.proxy = contact.proxy
        rest = self.proxy.points(problem.shell.rest_dofs)
        spacing = self._shortest_spacing(rest)
        if contact.dhat >= spacing / math.sqrt(2):
            raise ContactError(
                f"contact: dhat = {contact.dhat:g} is too large for self-contact on this proxy (spacing "
                f"{spacing:.4g}): neighbouring triangles would start inside each other's barrier; keep "
                f"dhat < {spacing / math.sqrt(2):.4g} or refine the proxy less (per_element)"
            )
        F = np.asfortranarray(self.proxy.faces, dtype=np.int32)
        E = np.asfortranarray(ipctk.edges(F), dtype=np.int32)
        self.mesh = ipctk.CollisionMesh(np.asfortranarray(rest), E, F)
        self.potential = ipctk.BarrierPotential(contact.dhat, contact.stiffness, True)
        self.mu = contact.self_friction
        self.friction = ipctk.FrictionPotential(1.0) if self.mu > 0 else None  # its eps set per evaluation
        self._lag = None  # self-friction's lag: (proxy points, [tangential collisions]) of the last commit
        self._lag_solved = None  # (vertex bounds, caps) the lag's state was solved with (a checkpoint's)
        self.broad = ipctk.LBVH()
        self.ccd = ipctk.AdditiveCCD()
        self._collisions = None  # (state, its collision set) of the last terms()
        # the margin: half the room between dhat and the spacing at which a grid's non-neighbouring
        # triangles start (spacing / sqrt 2), so that a flat sheet's candidates stay few (a margin
        # of dhat made them every second ring of triangles: the tablecloth's CCD and narrow phase
        # took two thirds of the run), at least dhat / 20
        self.margin = max(0.05 * contact.dhat, min(contact.dhat, 0.5 * (spacing / math.sqrt(2) - contact.dhat)))
        self._base = None  # positions the candidates were built at
        self._candidates = None
        self._parts = None  # with minimum distances: the kept candidates (every pair's, two layers')
        self._layers = None  # the commit's collision mesh of two layers (made at its first use)
        self._floor = -math.inf  # the candidates' smallest pair distance where they were built
        self._committed = None  # the last accepted state's proxy points (free of intersections)
        self.stats = {"builds": 0, "reuses": 0, "ccd_reuses": 0, "ccd_full": 0, "ccd_skipped": 0, "floor_skips": 0}
        self.F, self.E = F, E
        self.vertex_bound = np.zeros(self.proxy.count)  # safety x the chord bound per proxy point
        self.reach = 0.0  # the largest pair dmin: pairs are collected within dhat + reach
        self._radius = np.zeros(self.proxy.count)  # per point: the inflation the kept candidates were built with
        self._ring = None  # (vertex bounds, their ring max): see _ring_bound
        self._caps = {}  # pair -> dmin cap (0.9 of its room above its dmin at the commit)
        self.clearance = math.inf
        self._started = False

    def _layers_mesh(self):
        """The collision mesh whose broad phase pairs only primitives of two layers: any two of
        their corners more than NEAR proxy cells apart on the parameter grid (ipctk's sparse
        filter blocks the vertex pairs within NEAR cells, and a pair of primitives is a candidate
        when any pair of their corners may collide). The commit's clearance measures two layers
        (one patch has no chord-bound certificate, NEAR); on the 30 x 30 handkerchief at t = 3 its
        collision set within dhat + 2 max b went from 135,764 pairs, all of one patch, to 14,342
        (the 7,820 edge pairs of two layers the same)."""
        if self._layers is None:
            m1, m2 = self.proxy.shape
            i, j = np.divmod(np.arange(m1 * m2), m2)
            blocked = {}
            for di in range(-NEAR, NEAR + 1):
                for dj in range(-NEAR, NEAR + 1):
                    a = np.flatnonzero((i + di >= 0) & (i + di < m1) & (j + dj >= 0) & (j + dj < m2))
                    b = (i[a] + di) * m2 + (j[a] + dj)
                    keep = a < b
                    blocked.update(dict.fromkeys(zip(a[keep].tolist(), b[keep].tolist()), False))
            rest = np.asfortranarray(self.mesh.rest_positions)
            self._layers = self.ipc.CollisionMesh(rest, self.E, self.F)
            self._layers.can_collide = self.ipc.make_sparse_filter(blocked, True)
        return self._layers

    def _shortest_spacing(self, rest):
        e = self.proxy.edges
        return float(np.linalg.norm(rest[e[:, 0]] - rest[e[:, 1]], axis=1).min())

    def _moved(self, x):
        """The largest distance a proxy point is from where the candidates were built (inf: none)."""
        if self._base is None:
            return math.inf
        return float(np.sqrt(np.einsum("ij,ij->i", x - self._base, x - self._base).max()))

    def _ring_max(self, v):
        """Per proxy point, the largest of v (n,) over the corners of the triangles it is a corner
        of: then the smallest of it over the corners of any edge or triangle is at least the
        largest of v over them (the corners of a triangle are each other's neighbours)."""
        top = v[self.F].max(axis=1)
        out = np.array(v, dtype=float)
        for k in range(3):
            np.maximum.at(out, self.F[:, k], top)
        return out

    def _ring_bound(self):
        """:meth:`_ring_max` of the vertex bounds, made again only when they change (a commit or
        a checkpoint gives a new array; an evaluation reads it)."""
        if self._ring is None or self._ring[0] is not self.vertex_bound:
            self._ring = (self.vertex_bound, self._ring_max(self.vertex_bound))
        return self._ring[1]

    def _candidate_set(self, X, radius, inflation, mesh=None):
        """ipctk's candidates at X of the pairs whose boxes, each corner's inflated by its
        ``radius`` (n,) or None and every box by ``inflation``, overlap: with radius = ring max
        of r, every pair within 2 inflation + r_A + r_B (r of a primitive: the largest of its
        corners'). The per-corner boxes are made through ipctk's continuous broad phase, whose
        box of a corner spans its two positions, given as X - radius and X + radius."""
        cand = self.ipc.Candidates()
        mesh = self.mesh if mesh is None else mesh
        if radius is None or not radius.any():
            cand.build(mesh, X, inflation, self.broad)
        else:
            R = radius[:, None]
            cand.build(mesh, np.asfortranarray(X - R), np.asfortranarray(X + R), inflation, self.broad)
        return cand

    def _layers_candidates(self, X, radius, inflation):
        """The candidates of :meth:`_candidate_set`'s boxes on :meth:`_layers_mesh`: the pairs
        with any two corners more than NEAR proxy cells apart, from ipctk's broad phase. With the
        candidates of every pair they give both sets of the minimum distances: a collision belongs
        to one patch when :meth:`_one_patch` (minimum distance 0, from every pair's), else to two
        layers (its own, from these), so that each pair is counted once (ipctk gives a
        vertex-vertex pair of one patch from an edge pair of two layers too). Nothing is read into
        Python: on the 16 x 16 handkerchief, reading the candidates to split them was 27.9 s of a
        55 s run."""
        return self._candidate_set(X, radius, inflation, self._layers_mesh())

    def _one_patch(self, A, B):
        """Per row of primitives A (n, k) and B (n, l) (their points): whether their first points
        are within NEAR proxy cells of each other on the parameter grid (one patch of the surface,
        not two layers), (n,) bool."""
        return self._cells_apart(A[:, :1], B[:, :1])[:, 0, 0] <= NEAR

    def _only(self, col, near):
        """col with only its collisions of one patch (near) or of two layers (not near): whether
        their primitives' first points are within NEAR proxy cells on the parameter grid."""
        for kind, objs, _ids, A, B in self._table(col):
            keep = np.flatnonzero(self._one_patch(A, B) == near)
            if keep.size < len(objs):
                setattr(col, kind + "_collisions", [objs[i] for i in keep.tolist()])
        return col

    def _candidates_at(self, x):
        """The kept candidates, rebuilt at x when a point moved more than margin / 2 from where
        they were built (or a pair's minimum distance grew past what they were built for), and
        how far the points are from there. They hold every pair within dhat + margin + its
        minimum distance where they were built: with minimum distances, the boxes are inflated
        per point (HEADROOM x the ring max of the points' bounds, so that bounds that grow a
        little keep them), not by the largest pair's (on the 16 x 16 handkerchief that collected
        6,600 pairs per evaluation, nearly all of one patch, for none within its barrier)."""
        moved = self._moved(x)
        need = self._ring_bound() if self.reach > 0 else None
        if moved > 0.5 * self.margin or (need is not None and np.any(need > self._radius)):
            X = np.asfortranarray(x)
            radius = None if need is None else HEADROOM * need
            cover = self.c.dhat + self.margin  # every pair within cover + its minimum distance is a candidate
            cand = self._candidate_set(X, radius, 0.5 * cover)
            self._candidates, self._base = cand, np.array(x, dtype=float)
            self._radius = np.zeros(len(x)) if radius is None else radius
            self._parts = None if radius is None else (cand, self._layers_candidates(X, radius, 0.5 * cover))
            col = self.ipc.NormalCollisions()
            col.build(cand, self.mesh, X, cover, 0.0)
            self._floor = min(cover, math.sqrt(col.compute_minimum_distance(self.mesh, X))) if len(col) else cover
            self.stats["builds"] += 1
            moved = 0.0
        else:
            self.stats["reuses"] += 1
        return self._candidates, moved

    def _apart(self, x):
        """A lower bound on every pair's distance at x: the kept candidates' floor less twice
        the farthest a point is from where they were built (-inf before any). It holds at any x,
        covered or not (a pair that is not a candidate was farther than the floor there), and
        along a straight step the smaller of its two ends' bounds holds (no point gets farther
        from where the candidates were built than at the farther end)."""
        return self._floor - 2.0 * self._moved(x)

    def _build(self, x, every=False):
        """The collision set at x (every: also the pairs without barrier terms, for :meth:`report`)."""
        col = self.ipc.NormalCollisions()
        col.use_area_weighting = True
        cand, moved = self._candidates_at(x)
        if self._floor - 2.0 * moved > self.c.dhat + self.reach:
            self.stats["floor_skips"] += 1
            return col  # no pair within dhat + reach: empty
        X = np.asfortranarray(x)
        if self.reach <= 0 or self._parts is None:
            col.build(cand, self.mesh, X, self.c.dhat, self.reach)
            return col
        near_cand, far_cand = self._parts
        # one patch: minimum distance 0, the pairs within dhat (within dhat + reach for report())
        # (for report(), every pair within dhat + reach, unsplit: only its smallest distance is read)
        col.build(near_cand, self.mesh, X, self.c.dhat + (self.reach if every else 0.0), 0.0)
        if not every:
            self._only(col, near=True)
        far = self.ipc.NormalCollisions()
        far.use_area_weighting = True
        far.build(far_cand, self.mesh, X, self.c.dhat, self.reach)
        caps = self._caps
        for kind, objs, ids, A, B in self._table(far):
            need = self._need_all(A, B, self.vertex_bound)
            one = self._one_patch(A, B)  # one patch's: in col
            if caps:  # a pair of need 0 keeps 0 (every cap is > 0)
                for i in np.flatnonzero(need > 0).tolist():
                    need[i] = min(need[i], caps.get(self._key(kind, ids[i]), math.inf))
            # only the pairs within dhat + their own dmin have barrier terms (the others' are 0):
            # keep those, and any whose numpy distance is within ROUND of that or not known (a
            # pair misjudged there is at its barrier's end, where its value and derivatives vanish)
            d = np.sqrt(self._approx_d2(kind, ids, A, B, X))
            lim = need + self.c.dhat
            keep = np.flatnonzero(~one & (every | ~np.isfinite(d) | (d < lim + ROUND * (1.0 + lim)))).tolist()
            kept = [objs[i] for i in keep]
            for pair, v in zip(kept, need[keep].tolist()):
                pair.dmin = v
            if len(kept) < len(objs):
                setattr(far, kind + "_collisions", kept)
        return _Parts(col, far)

    @staticmethod
    def _key(kind, row):
        a, b = int(row[0]), int(row[1])
        if kind in ("ee", "vv"):
            a, b = min(a, b), max(a, b)
        return (kind, a, b)

    def _table(self, col):
        """(kind, collisions, ids, vertices of A (n, k), vertices of B (n, l)) of every kind
        present, read once from ipctk. ids (n, 3) for fv, ee and ev: the two primitives' ids (as
        :meth:`_primitives` keys them before sorting) and the stored distance type; (n, 2) for vv."""
        if isinstance(col, _Parts):
            return [row for part in col.parts for row in self._table(part)]
        F, E = self.F, self.E
        out = []
        if fv := col.fv_collisions:
            ids = np.array([(c.vertex_id, c.face_id, int(c.known_dtype())) for c in fv], dtype=np.int64)
            out.append(("fv", fv, ids, ids[:, :1], F[ids[:, 1]]))
        if ee := col.ee_collisions:
            ids = np.array([(c.edge0_id, c.edge1_id, int(c.dtype)) for c in ee], dtype=np.int64)
            out.append(("ee", ee, ids, E[ids[:, 0]], E[ids[:, 1]]))
        if ev := col.ev_collisions:
            ids = np.array([(c.edge_id, c.vertex_id, int(c.known_dtype())) for c in ev], dtype=np.int64)
            out.append(("ev", ev, ids, E[ids[:, 0]], ids[:, 1:2]))
        if vv := col.vv_collisions:
            ids = np.array([(c.vertex0_id, c.vertex1_id) for c in vv], dtype=np.int64)
            out.append(("vv", vv, ids, ids[:, :1], ids[:, 1:2]))
        return out

    def _cells_apart(self, A, B):
        """Proxy points A (n, k) against B (n, l): how many proxy cells apart each pair of them is
        on the parameter grid (the larger of the two index differences), shape (n, k, l)."""
        ai, aj = np.divmod(A, self.proxy.shape[1])
        bi, bj = np.divmod(B, self.proxy.shape[1])
        return np.maximum(np.abs(ai[:, :, None] - bi[:, None, :]), np.abs(aj[:, :, None] - bj[:, None, :]))

    def _need_all(self, A, B, bound):
        """Per row of primitives A (n, k) and B (n, l) (their points): the sum of the largest
        ``bound`` over each, or 0 for primitives within NEAR proxy cells of each other on the
        parameter grid (their first points; one patch of the surface, not two layers)."""
        near = self._one_patch(A, B)
        need = bound[A].max(axis=1) + bound[B].max(axis=1)
        need[near] = 0.0
        return need

    _EE = {  # EdgeEdgeDistanceType -> (point of A or None, point of B or None): None = the line
        0: (0, 0), 1: (0, 1), 2: (1, 0), 3: (1, 1), 4: (None, 0), 5: (None, 1), 6: (0, None), 7: (1, None),
        8: (None, None),
    }

    def _approx_d2(self, kind, ids, A, B, X):
        """Squared distances of the rows by numpy (to round-off of ipctk's compute_distance;
        NaN where the distance type is not handled here: the caller asks ipctk)."""
        n = len(ids)
        d2 = np.full(n, np.nan)
        if kind == "vv":
            d2[:] = _sq(X[A[:, 0]] - X[B[:, 0]])
        elif kind == "ev":
            ok = ids[:, 2] == 2  # P_E
            d2[ok] = _point_line(X[B[ok, 0]], X[A[ok, 0]], X[A[ok, 1]])
        elif kind == "fv":
            ok = ids[:, 2] == 6  # P_T
            d2[ok] = _point_plane(X[A[ok, 0]], X[B[ok, 0]], X[B[ok, 1]], X[B[ok, 2]])
        elif kind == "ee":
            dt = ids[:, 2]
            for t, (pa, pb) in self._EE.items():
                ok = dt == t
                if not ok.any():
                    continue
                a0, a1, b0, b1 = X[A[ok, 0]], X[A[ok, 1]], X[B[ok, 0]], X[B[ok, 1]]
                if pa is not None and pb is not None:
                    d2[ok] = _sq((a0, a1)[pa] - (b0, b1)[pb])
                elif pa is None and pb is not None:
                    d2[ok] = _point_line((b0, b1)[pb], a0, a1)
                elif pb is None and pa is not None:
                    d2[ok] = _point_line((a0, a1)[pa], b0, b1)
                else:
                    d2[ok] = _line_line(a0, a1, b0, b1)
        return d2

    def _exact_d(self, pair, X):
        """A collision's distance by ipctk, but the segments' own for two nearly parallel edges
        whose type is the lines' (EA_EB): ipctk keeps the distance of the lines there (measured
        on the 30 x 30 handkerchief: two collinear proxy diagonals one edge apart, the sine of
        their angle 1.7e-8, at 5e-15 instead of 1.46, which made the certificate's clearance
        5e-15); the segments' distance of parallel edges is at an endpoint of one of them."""
        d2 = pair.compute_distance(pair.dof(X, self.E, self.F))
        if isinstance(pair, self.ipc.EdgeEdgeNormalCollision) and int(pair.dtype) == 8:
            a0, a1 = X[self.E[pair.edge0_id]]
            b0, b1 = X[self.E[pair.edge1_id]]
            u, v = a1 - a0, b1 - b0
            if float(np.cross(u, v) @ np.cross(u, v)) < PARALLEL * float(u @ u) * float(v @ v):
                ends, starts, stops = np.array([a0, a1, b0, b1]), np.array([b0, b0, a0, a0]), np.array([b1, b1, a1, a1])
                d2 = float(_point_segment_sq(ends, starts, stops).min())
        return math.sqrt(d2)

    def _pairs(self, col, bound):
        """(key, collision, bound_A + bound_B) of every collision: bound per proxy point, a
        primitive's the largest of its vertices'; 0 for primitives within NEAR proxy cells of
        each other on the parameter grid (one patch of the surface, not two layers)."""
        for key, c, a, b in self._primitives(col):
            yield key, c, self._need(a, b, bound)

    def _primitives(self, col):
        """(key, collision, vertices of A, vertices of B) of every collision. The key of an
        edge-edge or vertex-vertex pair has its ids sorted: ipctk's parallel broad phase gives
        them in either order from build to build (measured: a cap keyed (171, 103) missed at
        (103, 171), leaving a dmin above its pair's distance)."""
        if isinstance(col, _Parts):
            for part in col.parts:
                yield from self._primitives(part)
            return
        F, E = self.F, self.E
        for c in col.fv_collisions:
            yield ("fv", c.vertex_id, c.face_id), c, (c.vertex_id,), F[c.face_id]
        for c in col.ee_collisions:
            yield self._key("ee", (c.edge0_id, c.edge1_id)), c, E[c.edge0_id], E[c.edge1_id]
        for c in col.ev_collisions:
            yield ("ev", c.edge_id, c.vertex_id), c, E[c.edge_id], (c.vertex_id,)
        for c in col.vv_collisions:
            yield self._key("vv", (c.vertex0_id, c.vertex1_id)), c, (c.vertex0_id,), (c.vertex1_id,)

    def _need(self, a, b, bound):
        """:meth:`_need_all` of one pair of primitives (their points a, b)."""
        return float(self._need_all(np.array([a], dtype=np.int64), np.array([b], dtype=np.int64), bound)[0])

    def clear(self, x, t):
        """Whether the proxy at x is free of intersections. Without a test when the last
        accepted state (free of them) and x are both covered by the kept candidates and their
        floor keeps every pair > 0 apart on the straight way between them: an intersection can
        only begin where an edge touches a triangle, and then an edge-edge or vertex-face
        distance is 0."""
        if self._committed is not None:
            if min(self._apart(self._committed), self._apart(x)) > 0.0:
                return True
            self._candidates_at(x)  # rebuilt at x if it is not covered (its terms would be next)
            if min(self._apart(self._committed), self._apart(x)) > 0.0:
                return True
        return not self.ipc.has_intersections(self.mesh, np.asfortranarray(x), self.broad)

    def check(self, x, t):
        if not self.clear(x, t):
            raise ContactError(
                f"the surface intersects itself at t = {t:g} (on its collision proxy); start from a state "
                "without self-intersection, or switch self-contact off ([contact] self = false)"
            )

    def terms(self, x, t, eps_u, tangent):
        X = np.asfortranarray(x)
        col = self._build(X)
        self._collisions = (np.array(x, dtype=float), col)
        B, gp, Hp = 0.0, None, None
        if len(col):
            if col.compute_minimum_distance(self.mesh, X) <= 0.0:
                return math.inf, math.inf, None, None
            parts = [p for p in _parts_of(col) if len(p)]
            B = sum(float(self.potential(p, self.mesh, X)) for p in parts)
            if not math.isfinite(B):  # a pair inside its minimum distance (the lagged chord bound)
                return math.inf, math.inf, None, None
            gp = sum(self.potential.gradient(p, self.mesh, X) for p in parts)
            if tangent:
                Hp = sum(self.potential.hessian(p, self.mesh, X, self.ipc.PSDProjectionMethod.CLAMP) for p in parts)
        D, friction = self._friction_terms(x, eps_u, tangent)
        if friction is not None:
            gp = friction[0] if gp is None else gp + friction[0]
            if tangent:
                Hp = friction[1] if Hp is None else Hp + friction[1]
        if gp is None:
            return 0.0, 0.0, np.zeros(self.proxy.W.shape[1]), None
        H = None if Hp is None else (self.proxy.WT @ (Hp.tocsr() @ self.proxy.W)).tocsr()
        return B, D, self.proxy.WT @ gp, H

    # -- self-friction: ipctk's lagged, smoothed Coulomb potential of the pairs within dhat at the
    # last commit, mu lambda_k f0(|T_k^T (x - x^n)|), eps_u = eps_v dt (statics: the contact's eps_u)
    def _friction_terms(self, x, eps_u, tangent, energy=True):
        """(friction energy [energy] (0 unless ``energy``), (gradient (3 n,), Hessian (3 n, 3 n)
        or None) in the proxy's point coordinates, or None without self-friction or a lagged pair)."""
        if self._lag is None or not self._lag[1] or eps_u is None:
            return 0.0, None
        self.friction.eps_v = eps_u  # the mollifier's length: ipctk's f0 of |T^T u| / eps
        U = np.asfortranarray(x - self._lag[0])
        D = sum(float(self.friction(tc, self.mesh, U)) for tc in self._lag[1]) if energy else 0.0
        g = sum(self.friction.gradient(tc, self.mesh, U) for tc in self._lag[1])
        H = None
        if tangent:  # positive semi-definite as it is (f1 and f1' >= 0 on a fixed tangent basis)
            none = self.ipc.PSDProjectionMethod.NONE
            H = sum(self.friction.hessian(tc, self.mesh, U, none) for tc in self._lag[1])
        return D, (g, H)

    def _lag_friction(self, x):
        """Lag self-friction at an accepted state x: the pairs within dhat (with the minimum
        distances x was solved with), each with its normal force and tangent basis there."""
        if self.friction is None:
            return
        X = np.asfortranarray(x)
        lagged = []
        for part in _parts_of(self._build(X)):
            if len(part):
                tc = self.ipc.TangentialCollisions()
                tc.build(self.mesh, X, part, self.potential, self.mu)
                lagged.append(tc)
        self._lag = (np.array(x, dtype=float), lagged)
        self._lag_solved = (self.vertex_bound, dict(self._caps))

    def _step_friction(self, x, t):
        """Friction over the step from the last commit to x: (total force on the cloth (3,), 0
        to round-off, the pairs' forces being equal and opposite; the force as a dofs gradient)."""
        _, friction = self._friction_terms(x, self.c.last_eps, False, energy=False)
        if friction is None:
            return np.zeros(3), np.zeros(self.proxy.W.shape[1])
        return -friction[0].reshape(-1, 3).sum(axis=0), self.proxy.WT @ friction[0]

    def sliding_force(self, x, v, t):
        """The friction force (a dofs gradient) of proxy velocities v (n, 3) at the start: the
        velocity form of the smoothed law, eps_v the contact's."""
        if self._lag is None or not self._lag[1]:
            return np.zeros(self.proxy.W.shape[1])
        self.friction.eps_v = self.c.eps_v
        V = np.asfortranarray(v)
        return self.proxy.WT @ sum(self.friction.gradient(tc, self.mesh, V) for tc in self._lag[1])

    def _clear_along(self, x0, x1):
        """Whether no two primitives can meet along x0 -> x1, without a CCD: every pair of the
        collision set at x0 (within dhat + reach) is farther apart than the step's largest
        point displacement twice over, and every other pair is at least dhat apart (the kept
        candidates hold every pair within dhat + reach + margin of where they were built, and no
        point has moved margin / 2 since). A distance between two primitives changes by at most
        the sum of their points' displacements, and along a straight step no point moves farther
        than its displacement over the whole step."""
        step = float(np.sqrt(np.einsum("ij,ij->i", x1 - x0, x1 - x0).max(initial=0.0)))
        if not 2.0 * step < self.c.dhat:
            return False
        last = self._collisions
        if last is not None and last[0].shape == x0.shape and np.array_equal(last[0], x0):
            col = last[1]  # the collision set of the last evaluation, made at this very state
        else:
            col = self._build(np.asfortranarray(x0))
        d2 = col.compute_minimum_distance(self.mesh, np.asfortranarray(x0)) if len(col) else math.inf
        return 2.0 * step < min(math.sqrt(d2), self.c.dhat)

    def max_step(self, x0, x1, t):
        X0, X1 = np.asfortranarray(x0), np.asfortranarray(x1)
        if self._clear_along(x0, x1):
            self.stats["ccd_skipped"] += 1
            return 1.0
        if max(self._moved(x0), self._moved(x1)) <= 0.5 * self.margin:
            self.stats["ccd_reuses"] += 1
            return float(self._candidates.compute_collision_free_stepsize(self.mesh, X0, X1, 0.0, self.ccd))
        self.stats["ccd_full"] += 1
        return float(self.ipc.compute_collision_free_stepsize(self.mesh, X0, X1, 0.0, self.broad, self.ccd))

    def commit(self, x, t):
        """Measure this accepted state's clearance min (d - b_A - b_B) over the pairs of two layers
        within dhat + b_A + b_B (a fresh broad phase; with ``self_margin``, over the pairs within
        dhat + the larger of 2 max b and the reach), so exactly where it is <= dhat, and, with
        ``self_margin``, lag the pairs' minimum distances from the chord bounds here."""
        c = self.c
        self._committed = np.array(x, dtype=float)
        self._lag_friction(x)  # before the minimum distances move: those x was solved with
        if not c.guarantee:
            return
        b = c.bounds if c.bounds is not None else np.zeros(len(x))
        solved, caps = self.vertex_bound, self._caps  # the dmins this state was solved with
        if c.self_margin:
            from .chordbound import ratchet

            self.vertex_bound = ratchet(self.vertex_bound if self._started else None, c.safety * b, 0.5 * c.growth)
            self._started = True
        self.reach = 2.0 * float(self.vertex_bound.max(initial=0.0))
        self._caps = {}
        X = np.asfortranarray(x)
        col = self.ipc.NormalCollisions()
        within = max(2.0 * float(b.max(initial=0.0)), self.reach)
        self.clearance = near_value = math.inf
        if self._apart(x) > c.dhat + within:  # no pair within dhat + within: none to measure
            return
        if self.reach > 0:  # the pairs within dhat + their own bounds' sum (chord or dmin), per point
            radius = self._ring_max(np.maximum(b, self.vertex_bound))
            near_cand = self._candidate_set(X, radius, 0.5 * c.dhat)
            far_cand = self._layers_candidates(X, radius, 0.5 * c.dhat)
            near = self.ipc.NormalCollisions()  # one patch: need 0, the clearance is the distance
            near.build(near_cand, self.mesh, X, c.dhat, within)
            if len(near):  # unsplit: its least distance is at most one patch's (read below only if it matters)
                lower = math.sqrt(near.compute_minimum_distance(self.mesh, X))
            col.build(far_cand, self.mesh, X, c.dhat, within)
        else:  # two layers only (one patch is left out in ipctk's broad phase), each pair within dhat + its bounds
            layers = self._layers_mesh()
            col.build(self._candidate_set(X, self._ring_max(b), 0.5 * c.dhat, layers), layers, X, c.dhat, within)
        # by kind, vectorized: the clearance's candidates by numpy distances (to round-off), then
        # ipctk's own distance of every pair within TOL of the least, and of every pair that can get
        # a cap (need > 0 with the new bounds; a pair of need 0 never does: every room is > 0), as before
        TOL = ROUND
        rows = []
        for kind, objs, ids, A, B in self._table(col):
            if self.reach <= 0:  # pairs whose every corner is within NEAR cells of the other's: one patch
                far = np.flatnonzero(self._cells_apart(A, B).max(axis=(1, 2)) > NEAR)
            else:  # pairs whose first points are within NEAR cells: one patch's, measured in near
                far = np.flatnonzero(~self._one_patch(A, B))
            if far.size < len(objs):
                objs, ids, A, B = [objs[i] for i in far.tolist()], ids[far], A[far], B[far]
            if not far.size:
                continue
            nb = self._need_all(A, B, b)
            d = np.sqrt(self._approx_d2(kind, ids, A, B, X))
            rows.append((kind, objs, ids, A, B, nb, d))
        approx = [r[6] - r[5] for r in rows]
        low = min((float(np.nanmin(a)) for a in approx if np.isfinite(a).any()), default=math.inf)
        exact = {}  # (kind index, row) -> exact distance
        for n, (_kind, objs, _ids, A, B, nb, d) in enumerate(rows):
            pick = np.flatnonzero(~np.isfinite(d) | (approx[n] <= low + TOL * (1.0 + abs(low))))
            if self.reach > 0:
                pick = np.union1d(pick, np.flatnonzero(self._need_all(A, B, self.vertex_bound) > 0))
            for i in pick.tolist():
                e = exact[n, i] = self._exact_d(objs[i], X)
                approx[n][i] = e - float(nb[i])
                self.clearance = min(self.clearance, e - float(nb[i]))
        refine = self.clearance <= 0 and at_anchor(c, x)
        if self.reach > 0 and len(near) and (lower < self.clearance or refine):
            # one patch's least distance can lower the clearance (or is the refinement's floor):
            # read its pairs (reading them all at every commit was most of its cost)
            near_value = self._least_distance(self._only(near, near=True), X)
            self.clearance = min(self.clearance, near_value)
            refine = self.clearance <= 0 and at_anchor(c, x)
        if refine:
            self.clearance = self._refined(rows, approx, near_value)
        if self.reach <= 0:
            return
        for n, (kind, _objs, ids, A, B, _nb, _d) in enumerate(rows):
            new = self._need_all(A, B, self.vertex_bound)
            old = self._need_all(A, B, solved)
            for i in np.flatnonzero(new > 0).tolist():
                key = self._key(kind, ids[i])
                d_i = exact[n, i]
                # at most 0.9 of the room above the dmin it was solved with (d > that dmin): a pair
                # resting on its barrier keeps its dmin (capped at 0.9 d it would shrink at every commit)
                held = min(float(old[i]), caps.get(key, math.inf))
                room = held + 0.9 * (d_i - held) if d_i > held else 0.9 * d_i  # d <= held: a state not solved with them
                if float(new[i]) >= room:
                    self._caps[key] = room

    def _least_distance(self, col, X, tol=ROUND):
        """The least distance of col's collisions at X (inf: none): numpy's distances, and
        :meth:`_exact_d` for those numpy leaves to ipctk and those within ``tol`` (relative) of the
        least (ipctk's own minimum takes the lines' distance for nearly parallel edges, down to
        1e-15 for two collinear proxy edges one edge apart; :meth:`_exact_d` the segments')."""
        low, rows = math.inf, []
        for kind, objs, ids, A, B in self._table(col):
            d = np.sqrt(self._approx_d2(kind, ids, A, B, X))
            rows.append((objs, d))
            if np.isfinite(d).any():
                low = min(low, float(np.nanmin(d)))
        least = math.inf
        for objs, d in rows:
            pick = ~np.isfinite(d) | (d <= low + tol * (1.0 + abs(low))) if math.isfinite(low) else ~np.isfinite(d)
            for i in np.flatnonzero(pick).tolist():
                d[i] = self._exact_d(objs[i], X)
            if len(d):
                least = min(least, float(d.min()))
        return least

    def _refined(self, rows, values, near_value):
        """The clearance with the pairs of (d - b_A - b_B) <= 0 certified again on their cells:
        every pair of proxy cells around the two primitives' points, first by the cells' own
        certificate (the distance of their triangles minus the two cells' chord bounds: a cell's
        bound is at most its corners'), then, where that is <= 0 at up to REFINED_CELL_PAIRS
        pairs of cells, on sub-cells (:func:`~cosserat_fem.contact.certify.refined_self_clearance`;
        with more, none: the clearance stays <= 0 anyway, and the cost is bounded). The pairs > 0
        keep their value, and the pairs of one patch (``near_value``) their distance. ``values`` per row of
        ``rows``: the pairs' d - b_A - b_B (exact where ipctk was asked, else numpy's)."""
        from .certify import cell_triangles, cells_around, refined_self_clearance
        from .chordbound import cell_bounds

        c = self.c
        bounds = c.cell_bounds if c.cell_bounds is not None else cell_bounds(c.shell, c.anchor, self.proxy)
        low, groups, owners = near_value, [], []
        for (_, _, _, A, B, _, _), v in zip(rows, values):
            failing = np.flatnonzero(v <= 0)
            low = min(low, float(np.delete(v, failing).min(initial=math.inf)))
            if failing.size:
                shape = self.proxy.shape
                ca = cells_around(A[failing], shape).reshape(len(failing), -1, 2)  # (f, p, 2)
                cb = cells_around(B[failing], shape).reshape(len(failing), -1, 2)  # (f, q, 2)
                f, p, q = len(failing), ca.shape[1], cb.shape[1]
                both = np.concatenate(
                    [np.broadcast_to(ca[:, :, None], (f, p, q, 2)), np.broadcast_to(cb[:, None], (f, p, q, 2))], axis=3
                )
                owner = np.broadcast_to(np.arange(len(owners), len(owners) + f)[:, None, None], (f, p, q))
                keep = (both >= 0).all(axis=3)
                groups.append((both[keep], owner[keep]))
                owners.extend(v[failing].tolist())
        if not owners:
            return low
        every = np.concatenate([g[0] for g in groups])
        swap = (every[:, 0] > every[:, 2]) | ((every[:, 0] == every[:, 2]) & (every[:, 1] > every[:, 3]))
        every[swap] = every[swap][:, [2, 3, 0, 1]]  # (A, B) and (B, A) are one pair of cells
        owner = np.concatenate([g[1] for g in groups])
        n = (self.proxy.shape[0] - 1) * (self.proxy.shape[1] - 1)  # cells; a pair of cells as one integer key
        cell = every[:, ::2] * (self.proxy.shape[1] - 1) + every[:, 1::2]
        keys, back = np.unique(cell[:, 0].astype(np.int64) * n + cell[:, 1], return_inverse=True)
        a, b = np.divmod(keys, n)
        unique = np.column_stack([*np.divmod(a, self.proxy.shape[1] - 1), *np.divmod(b, self.proxy.shape[1] - 1)])
        X = self.proxy.points(c.anchor).reshape(self.proxy.shape + (3,))
        Ta, Tb = cell_triangles(X, unique[:, :2]), cell_triangles(X, unique[:, 2:])
        d = np.sqrt(_cell_pair_distances_sq(Ta, Tb).min(axis=1))
        value = d - bounds[unique[:, 0], unique[:, 1]] - bounds[unique[:, 2], unique[:, 3]]
        todo = np.flatnonzero(value <= 0)
        if 0 < todo.size <= REFINED_CELL_PAIRS:  # more: some stay <= 0 whatever the others give
            todo = todo[np.argsort(value[todo], kind="stable")]  # the least first: a miss shows soonest
            for start in range(0, todo.size, REFINED_BATCH):
                part = todo[start : start + REFINED_BATCH]
                value[part] = refined_self_clearance(c.shell, c.anchor, self.proxy, unique[part, :2], unique[part, 2:])
                if value[part].min() <= 0:  # a miss whatever the rest give: the rest keep their values <= 0
                    break
        per_pair = np.full(len(owners), np.inf)
        np.minimum.at(per_pair, owner, value[back.ravel()])
        return min(low, float(per_pair.min()))

    _KINDS = ("fv", "ee", "ev", "vv")

    def save_state(self):
        """{name: value} of what the commits carry from step to step (a checkpoint): the lagged
        vertex bounds and the pairs' dmin caps, as rows (kind, id, id, cap)."""
        out = {
            "vertex_bound": self.vertex_bound,
            "reach": self.reach,
            "clearance": self.clearance,
            "started": float(self._started),
            "caps": self._cap_rows(self._caps),
        }
        if self._lag_solved is not None:  # self-friction's lag is made again from these at a resume
            out["lag_bound"], out["lag_caps"] = self._lag_solved[0], self._cap_rows(self._lag_solved[1])
        return out

    def _cap_rows(self, caps):
        rows = [(self._KINDS.index(k[0]), k[1], k[2], v) for k, v in caps.items()]
        return np.array(rows, dtype=float).reshape(-1, 4)

    def _caps_of(self, rows):
        rows = np.asarray(rows, dtype=float).reshape(-1, 4)
        return {(self._KINDS[int(k)], int(a), int(b)): float(v) for k, a, b, v in rows}

    def read_state(self, s, points):
        """The attributes :meth:`save_state`'s values give back ({name: value}; ValueError,
        KeyError or IndexError if they do not fit: ``points`` is the proxy's point count)."""
        for key in ("vertex_bound", "lag_bound"):
            if key in s and np.shape(s[key]) != (points,):
                raise ValueError(f"vertex bounds of shape {np.shape(s[key])} for {points} proxy points")
        if ("lag_bound" in s) != (self.friction is not None):
            raise ValueError("self-friction's lag is " + ("missing" if self.friction is not None else "not expected"))
        lag = None
        if "lag_bound" in s:
            lag = (np.asarray(s["lag_bound"], dtype=float).copy(), self._caps_of(s["lag_caps"]))
        return {
            "vertex_bound": np.asarray(s["vertex_bound"], dtype=float).copy(),
            "reach": float(s["reach"]),
            "clearance": float(s["clearance"]),
            "_started": bool(s["started"]),
            "_caps": self._caps_of(s["caps"]),
            "_lag_solved": lag,
        }

    def resume(self, x, t):
        """At a checkpoint's state (an accepted one, free of intersections): nothing is lagged
        but what :meth:`read_state` gave back, and self-friction's lag made again there with the
        minimum distances its commit made it with."""
        self._committed = np.array(x, dtype=float)
        if self.friction is not None:
            now = self.vertex_bound, self._caps
            self.vertex_bound, self._caps = self._lag_solved
            try:
                self._lag_friction(x)
            finally:
                self.vertex_bound, self._caps = now

    def report(self, x, t):
        X = np.asfortranarray(x)
        col = self._build(X, every=True)
        d2 = col.compute_minimum_distance(self.mesh, X) if len(col) else math.inf
        active = len(col)
        if self.reach > 0:  # collected within dhat + reach: count the pairs within dhat + their own dmin
            active, parts = 0, col
            if isinstance(col, _Parts):  # one patch's within dhat (its part is unsplit, see _build)
                inner = self.ipc.NormalCollisions()
                inner.build(self._parts[0], self.mesh, X, self.c.dhat, 0.0)
                active, parts = len(self._only(inner, near=True)), col.parts[1]
            for kind, objs, ids, A, B in self._table(parts):
                d = np.sqrt(self._approx_d2(kind, ids, A, B, X))
                dmin = np.array([p.dmin for p in objs])
                lim = dmin + self.c.dhat
                unsure = ~np.isfinite(d) | (np.abs(d - lim) <= ROUND * (1.0 + lim))
                active += int(np.count_nonzero((d < lim) & ~unsure))
                active += sum(self._exact_d(objs[i], X) < lim[i] for i in np.flatnonzero(unsure).tolist())
        return {"self": True, "min_distance": math.sqrt(d2) if math.isfinite(d2) else math.inf, "active": active}


def _cell_pair_distances_sq(Ta, Tb):
    """(k, 4) squared distances of the two triangles of cells Ta (k, 2, 3, 3) against those of
    Tb: compiled where the compiled kernels are in use (contact/tridistloops.py), else numpy."""
    from .certify import _loops
    from .tridist import triangle_distance_sq

    loops = _loops()
    if loops is None:
        return triangle_distance_sq(Ta[:, :, None], Tb[:, None, :]).reshape(len(Ta), -1)
    A = np.ascontiguousarray(np.broadcast_to(Ta[:, :, None], (len(Ta), 2, 2, 3, 3))).reshape(-1, 3, 3)
    B = np.ascontiguousarray(np.broadcast_to(Tb[:, None, :], (len(Tb), 2, 2, 3, 3))).reshape(-1, 3, 3)
    out = np.empty(len(A))
    loops.distances_sq(A, B, out)
    return out.reshape(len(Ta), 4)


def _sq(v):
    return np.einsum("ij,ij->i", v, v)


def _point_line(p, a, b):
    e = b - a
    return _sq(np.cross(e, p - a)) / _sq(e)


def _point_plane(p, t0, t1, t2):
    n = np.cross(t1 - t0, t2 - t0)
    return np.einsum("ij,ij->i", p - t0, n) ** 2 / _sq(n)


def _line_line(a0, a1, b0, b1):
    """Squared distances of the lines, NaN where they are within 1e-4 rad of parallel (there
    the cross product's round-off, eps / sin, could pass ROUND: ipctk is asked instead)."""
    u, v = a1 - a0, b1 - b0
    n = np.cross(u, v)
    nn = _sq(n)
    out = np.einsum("ij,ij->i", b0 - a0, n) ** 2 / np.where(nn > 0, nn, 1.0)
    out[nn < PARALLEL * _sq(u) * _sq(v)] = np.nan
    return out


class _Parts:
    """A collision set in parts (the pairs of one patch, minimum distance 0, and the others),
    with the two queries the callers make of a whole set."""

    def __init__(self, *parts):
        self.parts = parts

    def __len__(self):
        return sum(len(p) for p in self.parts)

    def compute_minimum_distance(self, mesh, X):
        return min((p.compute_minimum_distance(mesh, X) for p in self.parts if len(p)), default=math.inf)


def _parts_of(col):
    return col.parts if isinstance(col, _Parts) else (col,)
