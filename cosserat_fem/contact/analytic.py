"""Proxy points against analytic rigid obstacles (closed-form signed distances): the contact
model of the planes, spheres, cylinders and boxes (:mod:`cosserat_fem.contact.obstacles`), one
of the models a :class:`~cosserat_fem.contact.model.Contact` holds (its protocol is in that
module's docstring). Barrier, lagged friction, the step bound and, with the guarantee, the
margins that fold the chord bound and the dip into the gaps (docs/contact.md).
"""

from __future__ import annotations

import math

import numpy as np

from ..errors import ContactError
from .barrier import barrier, friction_mollifier
from .chordbound import ratchet

#: at most this many proxy points per obstacle and commit get their cells' refined certificate
#: (with more, none; about 1 ms per cell)
REFINED_POINTS = 256

__all__ = ["ObstacleContact"]


class ObstacleContact:
    """Proxy points against analytic rigid obstacles (closed-form signed distances)."""

    space = "dofs"

    def __init__(self, obstacles):
        self.obstacles = obstacles
        self.lag = [None] * len(obstacles)
        self._kept = {}  # obstacle index -> its last distances (_raw)
        self.friction_force = np.zeros(3)  # total friction force on the cloth over the last accepted step

    def bind(self, contact, problem):
        from .chordbound import obstacle_dip

        self.c = contact
        self.proxy = contact.proxy
        self.dips = [obstacle_dip(o, self.proxy.spacing) if contact.guarantee else 0.0 for o in self.obstacles]
        self.margins = [0.0] * len(self.obstacles)  # per obstacle: (n,) margins of the points, or 0
        self.solved = [0.0] * len(self.obstacles)  # the margins before the last commit (its state was solved with)
        self.clearance = math.inf
        self.started = False  # the first commit sets the margins at once (the start is clear)

    def _raw(self, o, x, t, hessian=False):
        """The proxy points' gaps phi - offset (without the margins), normals, Hessians of phi.
        The last result of each obstacle is kept: a Newton iteration asks for the same state
        again (the barrier's terms, then the step bound from there; the commit's margins, lag
        and report). Its arrays are shared: callers do not write into them."""
        k = self.obstacles.index(o)
        kept = self._kept.get(k)  # (t, x, gaps, normals, Hessians or None)
        if kept is not None and kept[0] == t and (kept[4] is not None or not hessian) and np.array_equal(kept[1], x):
            return kept[2], kept[3], kept[4] if hessian else None
        phi, n, H = o.distance(x, t, hessian)
        out = phi - self.c.offset
        self._kept[k] = (t, np.array(x, dtype=float), out, n, H)
        return out, n, H

    def _gaps(self, o, x, t, hessian=False):
        """The gaps the barrier sees: phi - offset - margin (the margins fixed since the last
        commit: chord bound x safety + dip, :meth:`commit`)."""
        d, n, H = self._raw(o, x, t, hessian)
        return d - self.margins[self.obstacles.index(o)], n, H

    def clear(self, x, t):
        return all(self._gaps(o, x, t)[0].min() > 0 for o in self.obstacles)

    def check(self, x, t):
        for o in self.obstacles:
            d = self._raw(o, x, t)[0]
            if d.min() <= 0:
                k = int(np.argmin(d))
                where = f"at ({x[k, 0]:.4g}, {x[k, 1]:.4g}, {x[k, 2]:.4g})"
                depth = f"the deepest by {-d[k]:.4g} {where}" if d[k] < 0 else f"touching it (gap 0) {where}"
                raise ContactError(
                    f"obstacle {o.name!r} overlaps the cloth at t = {t:g}: {int(np.sum(d <= 0))} surface point(s) "
                    f"inside it or on it, {depth}"
                    f"{' (gap measured from offset ' + format(self.c.offset, 'g') + ')' if self.c.offset else ''}; "
                    "move the obstacle or the cloth apart (the gap must be > 0 at the start)"
                )

    def terms(self, x, t, eps_u, tangent):
        c, w = self.c, self.proxy.weights
        B = D = 0.0
        grads, rows, blocks = [], [], []
        for i, o in enumerate(self.obstacles):
            d, n, Hphi = self._gaps(o, x, t, hessian=tangent and not c.projected)
            act = np.flatnonzero(d < c.dhat)
            if act.size:
                if d[act].min() <= 0:
                    return math.inf, math.inf, None, None
                b, b1, b2 = barrier(d[act], c.dhat)
                s = c.scale * w[act]
                B += float(s @ b)
                grads.append(((s * b1)[:, None] * n[act], act))
                if tangent:
                    nn = n[act, :, None] * n[act, None, :]
                    blk = (s * b2)[:, None, None] * nn
                    if not c.projected:
                        blk = blk + (s * b1)[:, None, None] * Hphi[act]
                    rows.append(act)
                    blocks.append(blk)
            lag = self.lag[i]
            if lag is not None and o.mu > 0 and lag["rows"].size:
                r = lag["rows"]
                u = x[r] - lag["x"] - lag["delta"](t)
                P = lag["P"]
                u = np.einsum("nij,nj->ni", P, u)
                y = np.linalg.norm(u, axis=1)
                f0, f1y, f1p = friction_mollifier(y, eps_u)
                m = o.mu * lag["lam"]
                D += float(m @ f0)
                grads.append(((m * f1y)[:, None] * u, r))
                if tangent:
                    uh = u / np.maximum(y, 1e-300)[:, None]
                    uu = uh[:, :, None] * uh[:, None, :]
                    blk = m[:, None, None] * (f1p[:, None, None] * uu + f1y[:, None, None] * (P - uu))
                    rows.append(r)
                    blocks.append(blk)
        if grads:
            g = self.proxy.gradient(np.concatenate([gg for gg, _ in grads]), np.concatenate([r for _, r in grads]))
        else:
            g = np.zeros(self.proxy.W.shape[1])
        H = None
        if tangent:
            H = self.proxy.hessian(
                np.concatenate(blocks) if blocks else np.zeros((0, 3, 3)),
                np.concatenate(rows) if rows else np.zeros(0, dtype=int),
            )
        return B, D, g, H

    def sliding_force(self, x, v, t):
        """The friction force (as a gradient, dofs) of points x (n, 3) moving at v (n, 3) at time
        t, from the lag of the last commit at this state."""
        c = self.c
        out = np.zeros(self.proxy.W.shape[1])
        h = 1e-6 * (1.0 + abs(t))
        for o, lag in zip(self.obstacles, self.lag):
            if lag is None or o.mu == 0 or not lag["rows"].size:
                continue
            r = lag["rows"]
            vo = (o.carry(x[r], t, t + h) - x[r]) / h if o.motion is not None else np.zeros((r.size, 3))
            u = np.einsum("nij,nj->ni", lag["P"], v[r] - vo)
            y = np.linalg.norm(u, axis=1)
            _, f1y, _ = friction_mollifier(y, c.eps_v)
            out += self.proxy.gradient((o.mu * lag["lam"] * f1y)[:, None] * u, r)
        return out

    def max_step(self, x0, x1, t):
        """Convex obstacles: phi is convex along a straight line, so it stays above its tangent
        line; the step stops where that line has used 90 % of the gap (never at the surface)."""
        alpha = 1.0
        dx = x1 - x0
        for o in self.obstacles:
            d, n, _ = self._gaps(o, x0, t)
            slope = np.einsum("ij,ij->i", n, dx)
            near = slope < 0
            if hasattr(o, "model"):
                continue  # its own model bounds the step (a mesh: ipctk's CCD)
            if o.convex and np.any(near):
                alpha = min(alpha, float((0.9 * d[near] / -slope[near]).min()))
            elif not o.convex:
                raise ContactError(f"obstacle {o.name!r} is not convex: it needs its own step bound")
        return max(alpha, 0.0)

    def _step_friction(self, x, t):
        """Friction over the step from the last commit to x: (total force on the cloth (3,),
        the force as a dofs gradient (dof_count,))."""
        force, rows, parts = np.zeros(3), [], []
        for o, lag in zip(self.obstacles, self.lag):
            if lag is None or o.mu == 0 or not lag["rows"].size or self.c.last_eps is None:
                continue
            r = lag["rows"]
            u = np.einsum("nij,nj->ni", lag["P"], x[r] - lag["x"] - lag["delta"](t))
            _, f1y, _ = friction_mollifier(np.linalg.norm(u, axis=1), self.c.last_eps)
            f = -(o.mu * lag["lam"] * f1y)[:, None] * u
            force += f.sum(axis=0)
            rows.append(r)
            parts.append(-f)
        if not rows:
            return force, np.zeros(self.proxy.W.shape[1])
        return force, self.proxy.gradient(np.concatenate(parts), np.concatenate(rows))

    def _margins(self, x, t):
        """At an accepted state: the true surface's clearance min_k (gap_k - b_k - dip) (b_k the
        chord bound of point k's cells: the surface over them is within b_k of the proxy, and a
        flat triangle dips at most dip into the obstacle), and the margins of the next solve,
        safety x b_k + dip. So that the state stays admissible a margin may take at most 0.9 of
        the barrier's room at this state, raw - m (m the margin it was solved with, raw > m), and
        it never shrinks: capped at m + 0.9 (raw - m), not at 0.9 raw. (Capped at 0.9 raw, a point
        resting on the barrier at d << dip lost a tenth of its margin at every commit: the margin
        fell towards 9 d, and tablecloth-si's proxy rested 0.69 mm from its table against a dip
        of 1.91 mm.) At the first commit m = 0; where raw <= m (a state a new solve starts from,
        not solved with these margins) the cap is 0.9 raw. A capped point is a miss of the
        guarantee only if its clearance is <= 0."""
        c = self.c
        b = c.bounds if c.bounds is not None else np.zeros(len(x))
        self.clearance = math.inf
        for i, o in enumerate(self.obstacles):
            raw = self._raw(o, x, t)[0]
            self.clearance = min(self.clearance, self._clearance(o, raw - b - self.dips[i], x, t))
            self.solved[i] = self.margins[i]
            if c.guarantee:
                chord = c.safety * b if c.chord_margins else 0.0
                previous = self.margins[i] if self.started else None
                held = 0.0 if previous is None else previous
                # a state not solved with these margins (a new solve on the same problem) may lie
                # within them: there the cap is 0.9 x the gap, as at the first commit
                cap = np.where(raw > held, held + 0.9 * (raw - held), 0.9 * np.maximum(raw, 0.0))
                self.margins[i] = np.minimum(ratchet(previous, chord + self.dips[i], c.growth), cap)
                if previous is None:  # the start: where the margins alone put a point deep into the barrier
                    seen = raw - self.margins[i]
                    squeezed = (seen < 0.5 * c.dhat) & (raw >= 0.5 * c.dhat)
                    if squeezed.any():
                        c.history["start_squeezed"] += int(np.count_nonzero(squeezed))
                        c.history["start_gap_seen"] = min(c.history["start_gap_seen"], float(seen[squeezed].min()))
        self.started = True

    def _clearance(self, o, coarse, x, t):
        """The true surface's clearance from ``o`` at an accepted state: min over the proxy
        points of ``coarse`` (gap - chord bound - dip, per point), where that is <= 0 at up to
        REFINED_POINTS points (with more, none: the clearance stays <= 0 anyway) the refined
        certificate of their cells instead
        (:func:`~cosserat_fem.contact.certify.refined_clearance`; the rest keep their coarse
        value, a lower bound too)."""
        from .certify import at_anchor, cells_around, refined_clearance
        from .chordbound import obstacle_radius

        low = float(coarse.min())
        rho = obstacle_radius(o)
        if low > 0 or rho <= 0 or self.c.bounds is None or not at_anchor(self.c, x):
            return low  # (rho 0: a sharp edge, whose dip is inf at any refinement)
        worst = np.flatnonzero(coarse <= 0)
        if worst.size > REFINED_POINTS:  # some would stay <= 0 whatever the others give
            return low
        around = cells_around(worst, self.proxy.shape).reshape(-1, 2)
        cells = np.unique(around[around[:, 0] >= 0], axis=0)
        offset = self.c.offset
        refined = refined_clearance(
            self.c.shell, self.c.anchor, self.proxy, cells, lambda y: o.distance(y, t, False)[0] - offset, rho
        )
        rest = np.delete(coarse, worst)
        return float(min(refined.min(), rest.min() if rest.size else np.inf))

    def commit(self, x, t):
        self.friction_force, _ = self._step_friction(x, t)
        self._margins(x, t)
        self._lag(x, t)

    def resume(self, x, t):
        """At a checkpoint's state, with the margins :meth:`read_state` gave back: the friction lag its
        commit made (the margins are not moved again)."""
        self._lag(x, t)

    def save_state(self):
        """{name: value} of what the commits carry from step to step (a checkpoint)."""
        s = {"started": float(self.started), "clearance": self.clearance, "friction_force": self.friction_force}
        for i in range(len(self.obstacles)):
            s[f"margins:{i}"], s[f"solved:{i}"] = self.margins[i], self.solved[i]
        return s

    def read_state(self, s, points):
        """The attributes :meth:`save_state`'s values give back ({name: value}; ValueError or
        KeyError if they do not fit: ``points`` is the proxy's point count)."""

        def value(a):
            a = np.asarray(a, dtype=float)
            if a.shape not in ((), (points,)):
                raise ValueError(f"margins of shape {a.shape} for {points} proxy points")
            return float(a) if a.ndim == 0 else a.copy()

        k = len(self.obstacles)
        if f"margins:{k}" in s:
            raise ValueError(f"it has more obstacles than this problem's {k}")
        return {
            "started": bool(s["started"]),
            "clearance": float(s["clearance"]),
            "friction_force": np.asarray(s["friction_force"], dtype=float).copy(),
            "margins": [value(s[f"margins:{i}"]) for i in range(k)],
            "solved": [value(s[f"solved:{i}"]) for i in range(k)],
        }

    def _lag(self, x, t):
        """Lag the friction at an accepted state: each active point's normal force (with the
        margins the state was solved with) and tangent projector, and the obstacle's motion."""
        c, w = self.c, self.proxy.weights
        for i, o in enumerate(self.obstacles):
            raw, n, _ = self._raw(o, x, t)
            d = raw - self.solved[i]  # the normal force this state was solved with (Coulomb's lambda)
            act = np.flatnonzero((d < c.dhat) & (d > 0))
            _, b1, _ = barrier(d[act], c.dhat)
            lam = -c.scale * w[act] * b1  # normal force magnitude per point [force]
            nn = n[act]
            P = np.eye(3) - nn[:, :, None] * nn[:, None, :]
            phi = raw[act] + c.offset  # the distances of the active points
            surface = x[act] - phi[:, None] * nn  # closest obstacle points
            t0 = t

            def delta(t1, o=o, s=surface, t0=t0):
                return o.carry(s, t0, t1) - s

            self.lag[i] = {"rows": act, "lam": lam, "P": P, "x": x[act].copy(), "delta": delta}

    def report(self, x, t):
        c, w = self.c, self.proxy.weights
        out = {"self": False, "min_distance": math.inf, "active": 0, "normal_force": np.zeros(3)}
        gap = np.full(len(x), math.inf)
        pressure = np.zeros(len(x))
        for i, o in enumerate(self.obstacles):  # forces with the margins this state was solved with
            raw, n, _ = self._raw(o, x, t)
            d = raw - self.solved[i]
            gap = np.minimum(gap, raw)
            act = np.flatnonzero((d < c.dhat) & (d > 0))
            _, b1, _ = barrier(d[act], c.dhat)
            lam = -c.scale * w[act] * b1
            pressure[act] += lam / w[act]
            out["normal_force"] = out["normal_force"] + (lam[:, None] * n[act]).sum(axis=0)
            out["active"] += int(act.size)
            out["min_distance"] = min(out["min_distance"], float(raw.min()))  # the proxy's own gap
        out["friction_force"] = self.friction_force.copy()
        out["gap"], out["pressure"] = gap, pressure
        return out
