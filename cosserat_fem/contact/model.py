"""Contact as a term of the potential the Newton solver minimises (Incremental Potential
Contact, Li et al. 2020).

:class:`Contact` holds the settings and a list of contact *models*, each an object with

- ``bind(contact, problem)``: set up on the problem's shell (the proxy is ``contact.proxy``);
- ``terms(x, time, eps_u, tangent) -> (barrier, friction, gradient (3 n,) or (dofs,), hessian
  or None)``: energies [energy], gradient and Hessian in the proxy's point coordinates
  (``space = "points"``) or in the dofs (``space = "dofs"``);
- ``max_step(x0, x1, time) -> alpha`` in (0, 1]: no proxy point (or triangle) reaches its
  obstacle along x0 + a (x1 - x0), a <= alpha;
- ``commit(x, time)``: lag the friction (normal forces and tangent bases) at an accepted state;
- ``check(x, time)``: raise :class:`~cosserat_fem.errors.ContactError` if the state overlaps;
- ``report(x, time) -> dict``.

``x`` are proxy points (n, 3). The analytic obstacles are one model (:class:`ObstacleContact`);
self-contact through ipctk is another (``cosserat_fem.contact.selfcontact``).

Energy: kappa / dhat * sum_k w_k b(d_k) with b the IPC log barrier, d_k = phi(x_k) - offset the
gap of proxy point k to an obstacle (phi its signed distance), w_k the rest area the point
stands for. kappa is a pressure: |b'(d)| / dhat = 1.19 at d = dhat / 2, so kappa is about the
contact pressure at which the gap is half the activation distance. Friction: the lagged,
smoothed Coulomb potential mu lambda_k f0(|P_k (x_k - x_k^n - delta_k)|), lambda_k the normal
force at the last accepted state x^n, P_k = I - n_k n_k^T its tangent projector, delta_k the
obstacle's own motion over the step, f0 the mollifier with eps_u = eps_v dt (statics: eps_u).
"""

from __future__ import annotations

import math
import numbers

import numpy as np

from ..errors import ContactError, LoadError
from .analytic import ObstacleContact
from .barrier import barrier
from .proxy import Proxy

__all__ = ["Contact", "ObstacleContact"]


def _positive(name, value, allow_none=False, allow_zero=False):
    if value is None and allow_none:
        return None
    ok = isinstance(value, numbers.Real) and not isinstance(value, bool) and math.isfinite(value)
    if not ok or value < 0 or (value == 0 and not allow_zero):
        raise ContactError(f"contact: {name} must be a finite number {'>=' if allow_zero else '>'} 0, got {value!r}")
    return float(value)


class Contact:
    """Contact of the surface with rigid obstacles (and itself).

    obstacles: a list of obstacles (:class:`~cosserat_fem.contact.Plane`, ``Sphere``,
    ``Cylinder``, ``Box``, ``MeshObstacle``...), or one; dhat: activation distance [length];
    stiffness: kappa [pressure] (default: 10 x the external load per rest area at the start,
    the long-time values of the loads, plus each stream's largest pressure k |u|, which a stream
    along the rest surface does not show there); eps_v: friction smoothing speed [length/time] (default
    1e-3 x the body's size per time unit); eps_u: its length in static solves [length] (default
    dhat / 10); offset: a thickness the gap is measured from [length] (e.g. half the cloth's
    thickness; 0 default); per_element: proxy samples per element and direction (None: 2, or
    more where the dip of a proxy triangle into a curved obstacle would exceed dhat / 2, see
    :meth:`bind`); self_contact: also keep the surface off itself (ipctk; ``self_friction`` its
    mu); projected: PSD-project the barrier Hessian of each pair (drops the negative curvature
    term: the solution is the same, only Newton's path changes); guarantee: fold the proxy's
    chord bound (and the dip) into the distances, so that the true surface, not only the proxy,
    stays clear (docs/contact.md, "The guarantee"); safety: the factor on the chord bound,
    which is lagged over a step (>= 1); chord_margins: add safety x the chord bound to the
    obstacles' margins (off by default: the lagged margins change the potential at every
    commit, and the 9 x 9 tablecloth's energy balance drifted by 7 of 281 over one time unit;
    without it the margins are the dip alone, constant, and the chord clearance is measured at
    every accepted state); self_margin: also give every self-contact pair the
    minimum distance safety x (b_A + b_B) (off by default: 2.2 x the run with the bounds
    measured only on the 16 x 16 handkerchief to t = 6, and it cannot hold through a fold
    sharper than the proxy resolves; without it the
    self clearance is measured at every accepted state, not enforced)."""

    def __init__(
        self,
        obstacles=(),
        *,
        dhat,
        stiffness=None,
        eps_v=None,
        eps_u=None,
        offset=0.0,
        per_element=None,
        self_contact=False,
        self_friction=0.0,
        projected=True,
        guarantee=False,
        safety=1.5,
        chord_margins=False,
        self_margin=False,
    ):
        if hasattr(obstacles, "local_distance") or hasattr(obstacles, "model"):
            obstacles = [obstacles]
        self.obstacles = list(obstacles)
        for i, o in enumerate(self.obstacles):
            if not (hasattr(o, "distance") or hasattr(o, "model")):
                raise ContactError(f"obstacles[{i}] = {o!r} is not an obstacle (it has no distance(x, t) method)")
        self.dhat = _positive("dhat", dhat)
        self.stiffness = _positive("stiffness", stiffness, allow_none=True)
        self.eps_v = _positive("eps_v", eps_v, allow_none=True)
        self.eps_u = _positive("eps_u", eps_u, allow_none=True)
        self.offset = _positive("offset", offset, allow_zero=True)
        if per_element is not None and not (isinstance(per_element, numbers.Integral) and 1 <= per_element <= 16):
            raise ContactError(f"contact: per_element must be a whole number from 1 to 16, got {per_element!r}")
        self.per_element = None if per_element is None else int(per_element)
        self.guarantee = bool(guarantee)
        self.self_margin = bool(self_margin)
        self.chord_margins = bool(chord_margins)
        self.safety = _positive("safety", safety)
        if self.safety < 1:
            raise ContactError(f"contact: safety must be >= 1 (a factor on the chord bound), got {safety!r}")
        self.bounds = None  # the chord bound of every proxy point at the last accepted state [length]
        self.cell_bounds = None  # and of every proxy cell, (m1 - 1, m2 - 1)
        self.self_contact = bool(self_contact)
        self.self_friction = _positive("self_friction", self_friction, allow_zero=True)
        if self.self_friction > 0 and not self.self_contact:
            raise ContactError(
                f"contact: friction = {self.self_friction:g} is self-contact's friction, but self-contact is off "
                "(a static run's default); turn it on ([contact] self = true, Contact(self_contact=True)) or give "
                "friction = 0 (each obstacle's own mu applies to it)"
            )
        self.projected = bool(projected)
        self.models = []
        self.proxy = None
        self.time = 0.0
        self.anchor = None  # dofs of the last accepted state
        self.last_eps = None  # the friction smoothing length of the last evaluation
        self.history = {"min_obstacle": math.inf, "min_self": math.inf, "max_active": 0, "friction_work": 0.0}
        # the true surface's clearance (proxy distance - chord bound (- dip)) over the accepted
        # states, and the number of accepted states where it was not positive
        self.history.update({"clearance_obstacles": math.inf, "clearance_self": math.inf, "misses": 0})
        # points the guarantee's first margins put deeper than dhat / 2 into the barrier (see
        # ObstacleContact._margins): a start too close to an obstacle for its margins
        self.history.update({"start_squeezed": 0, "start_gap_seen": math.inf})
        self.history["margin_work"] = 0.0  # the barrier energy the margins' updates put in (commit)
        self._lag_work = 0.0  # that of the last commit
        self._dt = None  # the time step of the last evaluation (None: statics)
        self.growth = math.inf  # how much the margins may grow at this commit [length]
        self._friction_previous = 0.0  # friction force (dofs gradient) at the end of the last step
        self._restored = False  # restore_state() was called: the next start() resumes

    # ------------------------------------------------------------------------------------------
    def bind(self, problem):
        """Set up on a problem's shell: the proxy, the stiffness (default: from the net external
        load at t = inf and t = 0, the larger finite one) and the models."""
        from ..static import body_size

        shell = problem.shell
        self.shell = shell
        self.proxy = self._proxy(shell)
        self.bounds = np.zeros(self.proxy.count)
        self.size = body_size(shell)
        if self.eps_v is None:
            self.eps_v = 1e-3 * self.size
        if self.eps_u is None:
            self.eps_u = 0.1 * self.dhat
        if self.stiffness is None:
            totals = []
            for t in (math.inf, 0.0):  # the loads' long-time and starting values (a finite one)
                with np.errstate(all="ignore"):
                    F, _, _ = problem.load_terms(shell.rest_dofs, time=t)
                    totals.append(_net_force(shell, F) / shell.rest_area() + _peak_pressure(problem.loads, t))
            finite = [v for v in totals if np.isfinite(v)]
            pressure = max(finite, default=0.0)
            if not pressure > 0:
                raise ContactError(
                    "contact: no external load to estimate the barrier stiffness from; give stiffness= "
                    "(a pressure, about the contact pressure at which the gap is dhat / 2)"
                )
            self.stiffness = 10.0 * pressure
        analytic = [o for o in self.obstacles if hasattr(o, "distance")]  # the proxy points' barrier, friction
        others = [o for o in self.obstacles if hasattr(o, "model")]  # their own model too (meshes: edges, CCD)
        self.models = []
        if analytic:
            self.models.append(ObstacleContact(analytic))
        for o in others:
            self.models.append(o.model())
        if self.self_contact:
            from .selfcontact import SelfContact

            self.models.append(SelfContact())
        for m in self.models:
            m.bind(self, problem)
        return self

    def _proxy(self, shell):
        """The collision proxy: ``per_element`` given, or chosen (from 2 up to 16) as the
        smallest whose dip into the most curved analytic obstacle, h_p^2 / (8 rho), is at most
        dhat / 2 (a larger dip would take most of the barrier's room; it is folded into the
        gaps), and with self-contact the finest up to 8 (further only while the dip is larger)
        that keeps the room between dhat and the shortest proxy edge / sqrt 2 at least dhat / 4
        (neighbouring triangles must start outside each other's barrier; the chord error falls
        as the spacing squared). Up to 8 before 2026-12-17: the SI tablecloth on 7 x 7 nodes
        then kept a dip of 21 mm, above its 6.5 mm start gap, and missed from its start."""
        if self.per_element is not None:
            return Proxy(shell, self.per_element)
        from .chordbound import obstacle_dip

        proxy = Proxy(shell, 2)
        if not self.guarantee or not hasattr(shell, "point_operator"):
            return proxy

        def fits_self(px):
            rest = px.points(shell.rest_dofs)
            shortest = float(np.linalg.norm(rest[px.edges[:, 0]] - rest[px.edges[:, 1]], axis=1).min())
            return shortest / math.sqrt(2) >= 1.25 * self.dhat

        for p in range(3, 17):
            dip = max((obstacle_dip(o, proxy.spacing) for o in self.obstacles), default=0.0)
            if dip <= 0.5 * self.dhat and (not self.self_contact or p > 8):
                break
            finer = Proxy(shell, p)
            if self.self_contact and not fits_self(finer):
                break
            proxy = finer
        return proxy

    @property
    def scale(self):
        """kappa / dhat: the factor of w_k b(d_k) in the energy [pressure / length]."""
        return self.stiffness / self.dhat

    def _eps_u(self, dt):
        return self.eps_u if dt is None else self.eps_v * dt

    # ------------------------------------------------------------------------------------------
    def terms(self, dofs, time, dt=None, tangent=True):
        """(barrier energy, friction energy, gradient (dof_count,), Hessian CSR or None)."""
        x = self.proxy.points(dofs)
        eps = self._eps_u(dt)
        self.last_eps = eps
        self._dt = dt
        B = D = 0.0
        g = np.zeros(dofs.shape[0])
        H = None
        for m in self.models:
            b, d, gm, Hm = m.terms(x, time, eps, tangent)
            B, D = B + b, D + d
            if not (np.isfinite(b) and np.isfinite(d)):
                g[:] = np.inf
                return math.inf, math.inf, g, None
            g += gm
            if Hm is not None:
                H = Hm if H is None else H + Hm
        if tangent and H is None:
            import scipy.sparse as sp

            H = sp.csr_matrix((dofs.shape[0], dofs.shape[0]))
        return B, D, g, H

    def max_step(self, dofs, dx, time):
        """The largest alpha in (0, 1] with every proxy point (and triangle) clear of the
        obstacles (and itself) along dofs + a dx, a <= alpha."""
        x0 = self.proxy.points(dofs)
        x1 = self.proxy.points(dofs + dx)
        alpha = 1.0
        for m in self.models:
            alpha = min(alpha, m.max_step(x0, x1, time))
        return alpha

    def check(self, dofs, time):
        """Raise ContactError if the state ``dofs`` overlaps an obstacle or itself at ``time``
        (naming the obstacle and the depth); nothing else (no friction lagged, no history)."""
        x = self.proxy.points(dofs)
        for m in self.models:
            m.check(x, time)

    def start(self, dofs, time, velocity=None):
        """Check the state a solve starts from (an overlap is refused, naming the obstacle and
        the depth) and lag the friction there. Returns (barrier energy, force): the barrier's
        gradient, plus, given the dof ``velocity``, the friction force of the sliding points
        (mu lambda f1(|v_t| / eps_v) along v_t, the velocity form of the smoothed law), so that
        the initial acceleration of a sliding start feels its friction."""
        restored, self._restored = self._restored, False  # once, even if the check below refuses
        x = self.proxy.points(dofs)
        for m in self.models:
            m.check(x, time)
        if restored:  # a checkpoint's state, committed before it was written
            return self._resume(dofs, time, x)
        self.anchor = None  # a new solve: no step before this state
        work = self.history["margin_work"]
        self.commit(dofs, time)
        # the margins set here are part of the start's energy (returned below), not work of a step
        self._lag_work, self.history["margin_work"] = 0.0, work
        B, _, g, _ = self.terms(dofs, time, None, tangent=False)
        self.history.setdefault("barrier_energy_start", float(B))
        self._friction_previous = np.zeros_like(g)
        if velocity is not None:
            v = self.proxy.points(velocity)
            for m in self.models:
                if hasattr(m, "sliding_force"):
                    self._friction_previous = self._friction_previous + m.sliding_force(x, v, time)
        return B, g + self._friction_previous

    def save_state(self):
        """What a resumed run needs to continue as the uninterrupted one would (a checkpoint's
        ``loads["contact"]``): {name: float array}, the margins and caps, the friction lag's
        carried force, the statistics."""
        s = {
            "time": self.time,
            "growth": self.growth,
            "lag_work": self._lag_work,
            "dt": math.nan if self._dt is None else self._dt,
            "friction_previous": self._friction_previous,
        }
        if self.bounds is not None:
            s["bounds"] = self.bounds
        s.update({f"history:{k}": v for k, v in self.history.items()})
        for i, m in enumerate(self.models):
            if hasattr(m, "save_state"):
                s.update({f"model{i}:{k}": v for k, v in m.save_state().items()})
        return {k: np.asarray(v, dtype=float) for k, v in s.items()}

    def restore_state(self, state):
        """Put back what :meth:`save_state` returned; the next :meth:`start` (at the
        checkpoint's state) then lags the friction there without moving the margins. Everything
        is read and checked before anything is set: a state that does not fit (another shell,
        proxy or obstacle set) is one ContactError, and the contact is left as it was."""
        n, points = self.shell.dof_count, self.proxy.count
        try:
            previous = np.asarray(state["friction_previous"], dtype=float)
            bounds = np.asarray(state["bounds"], dtype=float) if "bounds" in state else None
            if previous.shape not in ((), (n,)) or (bounds is not None and bounds.shape != (points,)):
                raise ValueError(f"written for another shell or proxy (this one: {n} dofs, {points} proxy points)")
            if any(k.startswith(f"model{len(self.models)}:") for k in state):
                raise ValueError(f"it has more contact models than this problem's {len(self.models)}")
            models = []
            for i, m in enumerate(self.models):
                prefix = f"model{i}:"
                own = {k[len(prefix) :]: v for k, v in state.items() if k.startswith(prefix)}
                if hasattr(m, "read_state") != bool(own):
                    raise ValueError(f"contact model {i} ({type(m).__name__}) does not match the checkpoint's")
                models.append(m.read_state(own, points) if own else {})
            dt = float(state["dt"])
            mine = {
                "time": float(state["time"]),
                "growth": float(state["growth"]),
                "_lag_work": float(state["lag_work"]),
                "_dt": None if math.isnan(dt) else dt,
                "_friction_previous": previous.copy(),
                "bounds": None if bounds is None else bounds.copy(),
            }
            history = {}
            for key, value in state.items():
                if key.startswith("history:"):
                    name = key.split(":", 1)[1]
                    history[name] = (int if isinstance(self.history.get(name), int) else float)(value)
        except (KeyError, ValueError, TypeError, IndexError) as exc:
            raise ContactError(
                f"the checkpoint's contact state cannot be used ({type(exc).__name__}: {exc}); the run's contact "
                "settings must be those it was written with (or start again with --overwrite)"
            ) from None
        for m, attributes in zip(self.models, models):
            vars(m).update(attributes)
        vars(self).update(mine)
        self.history.update(history)
        self._restored = True

    def _resume(self, dofs, time, x):
        self.anchor = np.array(dofs, dtype=float)
        for m in self.models:
            if hasattr(m, "resume"):
                m.resume(x, float(time))
            else:
                m.commit(x, float(time))
        saved = self._dt, self.last_eps
        B, _, g, _ = self.terms(dofs, time, None, tangent=False)
        self._dt, self.last_eps = saved
        return B, g + self._friction_previous

    def commit(self, dofs, time=None):
        """An accepted state: lag the friction, keep the statistics."""
        t = self.time if time is None else float(time)
        if self.anchor is not None:
            g = self._friction_gradient(dofs, t)
            self.history["friction_work"] += 0.5 * float(
                (self._friction_previous + g) @ (np.asarray(dofs) - self.anchor)
            )
            self._friction_previous = g
        # the margins grow at most at the speed eps_v (below which friction treats motion as
        # creep) in a time integration; in statics (load steps) they take the bound at once
        self.growth = math.inf if self._dt is None else self.eps_v * max(t - self.time, 0.0)
        self.time = t
        self.anchor = np.array(dofs, dtype=float)
        x = self.proxy.points(dofs)
        relag = self.guarantee and hasattr(self.shell, "derivatives")
        if relag:  # the margins change here: the barrier's energy at this state jumps by the lag's work
            from .chordbound import cell_bounds, point_bounds

            before = self._margined_energy(x, t)
            self.cell_bounds = cell_bounds(self.shell, self.anchor, self.proxy)
            self.bounds = point_bounds(self.shell, self.anchor, self.proxy, self.cell_bounds)
        misses = 0
        for m in self.models:
            m.commit(x, self.time)
        if relag:
            after = self._margined_energy(x, t)
            self._lag_work = float(after - before) if math.isfinite(after - before) else 0.0
            self.history["margin_work"] += self._lag_work
        for m in self.models:
            c = getattr(m, "clearance", math.inf)
            key = "clearance_self" if getattr(m, "is_self", False) else "clearance_obstacles"
            self.history[key] = min(self.history[key], c)
            misses += c <= 0
        self.history["misses"] += int(misses > 0)
        self._record(x)

    def _margined_energy(self, x, t):
        """The barrier energy at proxy points x of the models whose margins a commit moves (the
        obstacles'; self-contact's only with ``self_margin``, its pairs' minimum distances).
        Self-contact's barrier without them is the same before and after a commit, and its
        collision build was half the commit's cost (tablecloth 31 x 31 with self-contact)."""
        eps = self._eps_u(None)
        return sum(
            m.terms(x, t, eps, False)[0] for m in self.models if not getattr(m, "is_self", False) or self.self_margin
        )

    def _friction_gradient(self, dofs, time):
        x = self.proxy.points(dofs)
        g = np.zeros(np.asarray(dofs).shape[0])
        for m in self.models:
            if hasattr(m, "_step_friction"):
                g = g + m._step_friction(x, time)[1]
        return g

    def step_dissipation(self, dofs, time):
        """Energy friction dissipates from the last accepted state to ``dofs`` [energy]: the
        trapezoidal work 0.5 (f_n + f_{n+1}) . (q_{n+1} - q_n) of the friction forces at both
        ends of the step, as the average-acceleration rule sees them (f_n: the force of the
        previous step, or of the sliding start)."""
        g = self._friction_gradient(dofs, time)
        friction = 0.5 * float((self._friction_previous + g) @ (np.asarray(dofs) - self.anchor))
        return friction - self._lag_work  # the last commit's margin update put energy in

    def admissible(self, dofs, time):
        """``dofs`` if no proxy point overlaps at ``time``; else the furthest admissible point on
        the way to it from the last accepted state (which must itself be clear)."""
        x = self.proxy.points(dofs)
        if all(m.clear(x, time) for m in self.models):
            return dofs
        a = self.anchor
        xa = self.proxy.points(a)
        for m in self.models:
            m.check(xa, time)
        return a + self.max_step(a, dofs - a, time) * (dofs - a)

    def _record(self, x):
        rep = [m.report(x, self.time) for m in self.models]
        for r in rep:
            key = "min_self" if r.get("self") else "min_obstacle"
            self.history[key] = min(self.history[key], r["min_distance"])
        self.history["max_active"] = max(self.history["max_active"], sum(r["active"] for r in rep))

    def report(self, dofs, time=None):
        """Contact quantities at a state: min distances, active pairs, forces, fields."""
        t = self.time if time is None else time
        x = self.proxy.points(dofs)
        out = {"models": [m.report(x, t) for m in self.models]}
        out.update(self.history)
        return out

    # ------------------------------------------------------------------------------------------
    def meshes(self, t=0.0, extent=1.0, center=None):
        """Triangulations (V, F) of the obstacles at time t, for pictures (unbounded ones cut at
        ``extent`` around ``center``, e.g. the body's centroid)."""
        return [o.mesh(t, extent, center) for o in self.obstacles if hasattr(o, "mesh")]

    def frame_fields(self, shell, state, per_element=2):
        """Point data for output frames on ``sample_grid(shell, per_element)``: contact_gap, the
        distance to the nearest obstacle minus the offset [length] (inf: none), and
        contact_pressure = kappa |b'(d)| / dhat, the barrier's pressure there [pressure], at the
        gap the barrier sees, d = gap - margin (with the guarantee: the margins of the proxy,
        interpolated linearly in the parameters to the frame's points; d kept >= 1e-6 dhat)."""
        from ..sampling import sample_grid

        A1, A2 = sample_grid(shell, per_element)
        x = shell.evaluate(state, A1.ravel(), A2.ravel()).reshape(-1, 3)
        t = getattr(state, "t", self.time) or 0.0
        margins = {id(o): mg for m in self.models if hasattr(m, "margins") for o, mg in zip(m.obstacles, m.margins)}
        gap = np.full(len(x), np.inf)
        seen = np.full(len(x), np.inf)
        for o in self.obstacles:
            if hasattr(o, "distance"):
                raw = o.distance(x, t, hessian=False)[0] - self.offset
                gap = np.minimum(gap, raw)
                seen = np.minimum(seen, raw - self._on_points(margins.get(id(o), 0.0), A1.ravel(), A2.ravel()))
        seen = np.maximum(seen, 1e-6 * self.dhat)
        _, b1, _ = barrier(np.where(np.isfinite(seen), seen, 2 * self.dhat), self.dhat)
        with np.errstate(invalid="ignore"):
            pressure = -self.stiffness * b1 / self.dhat
        return {"contact_gap": np.where(np.isfinite(gap), gap, -1.0), "contact_pressure": pressure}

    def _on_points(self, values, a1, a2):
        """Per-proxy-point ``values`` (a number: the same everywhere) at parametric points,
        interpolated linearly on the proxy's parameter grid."""
        values = np.asarray(values, dtype=float)
        if values.ndim == 0:
            return values
        from scipy.interpolate import RegularGridInterpolator

        grid = (self.proxy.A1[:, 0], self.proxy.A2[0, :])
        at = RegularGridInterpolator(grid, values.reshape(self.proxy.shape), bounds_error=False, fill_value=None)
        return at(np.column_stack([a1, a2]))

    def summary(self, dofs, time=None, energies=None):
        """The ``contact`` entry of summary.json: minimum distances over the run (to the
        obstacles and to itself, on the proxy), the largest number of active pairs, and at the
        end the total normal and friction force [force] and the barrier energy [energy]."""
        t = self.time if time is None else time
        rep = self.report(dofs, t)
        normal = sum((m.get("normal_force", np.zeros(3)) for m in rep["models"]), np.zeros(3))
        friction = sum((m.get("friction_force", np.zeros(3)) for m in rep["models"]), np.zeros(3))
        B, _, _, _ = self.terms(np.asarray(dofs, dtype=float), t, None, tangent=False)
        return {
            "dhat": self.dhat,
            "stiffness": self.stiffness,
            "min_distance_obstacles": _finite(self.history["min_obstacle"]),
            "min_distance_self": _finite(self.history["min_self"]),
            "max_active_pairs": int(self.history["max_active"]),
            "normal_force": [float(v) for v in normal],
            "friction_force": [float(v) for v in friction],
            "barrier_energy": float(B),
            "barrier_energy_start": self.history.get("barrier_energy_start"),
            "friction_work": float(self.history["friction_work"]),
            "margin_work": float(self.history["margin_work"]),
            "proxy_points": int(self.proxy.count),
            "per_element": int(self.proxy.per_element),
            "guarantee": self.guarantee,
            "clearance_obstacles": _finite(self.history["clearance_obstacles"]),
            "clearance_self": _finite(self.history["clearance_self"]),
            "guarantee_misses": int(self.history["misses"]),
            "start_squeezed": int(self.history.get("start_squeezed", 0)),
            "start_gap_seen": _finite(self.history.get("start_gap_seen", math.inf)),
        }


def _finite(value):
    return None if not math.isfinite(value) else float(value)


def _peak_pressure(loads, t):
    """The sum of the loads' largest pressures at time t that the rest state does not show (a
    stream's, ``peak_pressure``; nan where a factor is not finite there)."""
    total = 0.0
    for load in loads:
        if hasattr(load, "peak_pressure"):
            try:
                total += float(load.peak_pressure(t))
            except LoadError:
                return math.nan
    return total


def _net_force(shell, F):
    """|sum of the nodal value-dof forces| of a dof force vector [force]."""
    nodes = np.arange(shell.node_count)
    return float(np.linalg.norm((shell.node_operator(nodes) @ F).reshape(-1, 3).sum(axis=0)))
