"""External loads: small objects with one interface.

``load.terms(shell, dofs, time, velocity) -> LoadTerms`` gives the generalised external force on
the dofs, its stiffness -dF/d(dofs) (None for loads that do not depend on the configuration, or
whose configuration derivative is left out; a load whose stiffness is not symmetric says so by
``symmetric_tangent = False``, and the problem then solves by LU), its damping -dF/d(velocity)
(None if it does not depend on the velocity), and the load's potential V with F = -dV/d(dofs)
(None for non-conservative loads). Loads multiply by ``factor`` (a number or a callable of time),
and the static solver scales them by the load factor. Units as the shell's: force [F], length
[L], time [T].
"""

from __future__ import annotations

import numbers
from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp

from .errors import LoadError
from .pointmatrix import PointTensorMatrix
from .selection import select_nodes

__all__ = [
    "LoadTerms",
    "SurfaceLoad",
    "PatchLoad",
    "PointLoad",
    "EdgeLoad",
    "EdgeMoment",
    "Gravity",
    "Fluid",
    "NormalLoad",
]


@dataclass
class LoadTerms:
    """force: (dof_count,); stiffness: sparse (dof_count, dof_count) or None; potential: float or
    None (non-conservative); damping: sparse -dF/d(velocity) or None."""

    force: np.ndarray
    stiffness: object = None
    potential: float | None = 0.0
    damping: object = None


def _vector(name, value):
    try:
        v = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        raise LoadError(f"{name} must be a 3-vector (x, y, z) of numbers, got {value!r}") from None
    if v.shape != (3,):
        raise LoadError(f"{name} must be a 3-vector (x, y, z), got shape {v.shape}")
    if not np.all(np.isfinite(v)):
        raise LoadError(f"{name} must be finite, got {v.tolist()}")
    return v


def _factor(factor):
    if callable(factor):
        return factor
    if not isinstance(factor, numbers.Real) or isinstance(factor, bool) or not np.isfinite(factor):
        raise LoadError(f"factor must be a finite number or a callable of time, got {factor!r}")
    value = float(factor)
    return lambda t: value


class _Cached:
    """Per-shell cache of the operators a load needs (a load may serve several shells)."""

    def _setup(self, shell):
        key = id(shell)
        cache = self.__dict__.setdefault("_cache", {})
        if key not in cache:
            cache.clear()
            cache[key] = self._build(shell)
        return cache[key]

    def prepare(self, shell):
        """Build the operators for ``shell`` now (the problem calls it, so that a bad ``where``
        is reported when the problem is made, not at the first step)."""
        self._setup(shell)

    def scale(self, time):
        f = float(self.factor(time))
        if not np.isfinite(f):
            raise LoadError(f"{type(self).__name__}: factor({time}) = {f} is not finite")
        return f


class _DeadLoad(_Cached):
    """A load fixed in direction and magnitude: ``_build(shell)`` gives its consistent force
    vector (dof_count,), scaled by the factor; its potential is -F . dofs, its stiffness none."""

    def terms(self, shell, dofs, time=0.0, velocity=None):
        F = self.scale(time) * self._setup(shell)
        return LoadTerms(F, None, -float(F @ dofs))


class SurfaceLoad(_DeadLoad):
    """A dead load per unit rest area [F/L^2], fixed in direction and magnitude.

    traction: 3-vector, or a callable (a1, a2) -> array (..., 3) for a varying load.
    """

    def __init__(self, traction, *, factor=1.0):
        self.traction = traction if callable(traction) else _vector("traction", traction)
        self.factor = _factor(factor)

    def _build(self, shell):
        a1, a2, w = shell.surface_quadrature()
        if callable(self.traction):
            try:
                f = np.asarray(self.traction(a1, a2), dtype=float)
            except Exception as exc:  # the user's function: report what it raised, with context
                raise LoadError(f"SurfaceLoad: the traction callable failed at the quadrature points: {exc!r}") from exc
            if f.shape != (a1.size, 3) or not np.all(np.isfinite(f)):
                raise LoadError("SurfaceLoad: traction(a1, a2) must return finite values of shape (..., 3)")
        else:
            f = np.broadcast_to(self.traction, (a1.size, 3))
        P = shell.point_operator(a1, a2)
        return P.T @ (f * w[:, None]).ravel()

    def __repr__(self):
        return f"SurfaceLoad(traction={self.traction!r})"


class PatchLoad(_DeadLoad):
    """A dead force [F] spread over a small parametric disk around each of ``centers``: a finger
    press, or a point force made well-posed. (A point force on a membrane has no continuum limit:
    the displacement under it grows like log(1/h) under refinement; spread over a disk of fixed
    size it converges.)

    centers: (a1, a2) pairs; radius: the disks' parametric radius [L]; force: 3-vector, the total
    on each disk. The traction is proportional to (1 - (r / radius)^2)^2 inside the disk (C1 at
    its rim, so the quadrature of the load converges at the element's order) and is normalised on
    the shell's own surface quadrature, so that each disk carries exactly ``force`` on every grid.
    """

    def __init__(self, centers, radius, force, *, factor=1.0):
        c = np.asarray(centers, dtype=float)
        if c.ndim == 1:
            c = c[None, :]
        if c.ndim != 2 or c.shape[1] != 2 or not c.size or not np.all(np.isfinite(c)):
            raise LoadError(f"PatchLoad: centers must be finite (a1, a2) pairs, got {centers!r}")
        if not (isinstance(radius, numbers.Real) and np.isfinite(radius) and radius > 0):
            raise LoadError(f"PatchLoad: radius must be a positive number, got {radius!r}")
        self.centers, self.radius = c, float(radius)
        self.force = _vector("force", force)
        self.factor = _factor(factor)

    def _build(self, shell):
        a1, a2, w = shell.surface_quadrature()
        f = np.zeros((a1.size, 3))
        for c1, c2 in self.centers:
            s = ((a1 - c1) ** 2 + (a2 - c2) ** 2) / self.radius**2
            p = np.where(s < 1.0, (1.0 - s) ** 2, 0.0)
            total = float(p @ w)
            if total <= 0.0:
                raise LoadError(
                    f"PatchLoad: the disk of radius {self.radius:g} around ({c1:g}, {c2:g}) holds no quadrature "
                    "point of the shell: put it inside the domain, or make it larger than the element size"
                )
            f += (p / total)[:, None] * self.force
        P = shell.point_operator(a1, a2)
        return P.T @ (f * w[:, None]).ravel()

    def __repr__(self):
        return f"PatchLoad(centers={self.centers.tolist()}, radius={self.radius:g}, force={self.force.tolist()})"


class PointLoad(_DeadLoad):
    """A dead force [F] on each selected node.

    where: callable (a1, a2) -> bool array, or node indices (k, l); force: 3-vector.
    """

    def __init__(self, where, force, *, factor=1.0):
        self.where = where
        self.force = _vector("force", force)
        self.factor = _factor(factor)

    @property
    def directions(self):
        """The components (x, y, z) the force acts along, bool (3,)."""
        return self.force != 0.0

    def nodes(self, shell):
        """Indices of the loaded nodes."""
        return np.flatnonzero(select_nodes(shell.grid, self.where, what="PointLoad"))

    def _build(self, shell):
        nodes = self.nodes(shell)
        P = shell.node_operator(nodes)
        return P.T @ np.tile(self.force, nodes.size)

    def __repr__(self):
        return f"PointLoad(where={self.where!r}, force={self.force.tolist()})"


class EdgeLoad(_DeadLoad):
    """A dead load per unit rest length [F/L] along boundary segments whose two end nodes are
    selected, as consistent nodal loads."""

    def __init__(self, where, force_per_length, *, factor=1.0):
        self.where = where
        self.force_per_length = _vector("force_per_length", force_per_length)
        self.factor = _factor(factor)

    def _build(self, shell):
        mask = select_nodes(shell.grid, self.where, what="EdgeLoad")
        eq = shell.edge_quadrature(mask)
        if eq.size == 0:
            raise LoadError("EdgeLoad: where selects no boundary segment (two neighbouring boundary nodes)")
        P = shell.point_operator(eq.a1, eq.a2)
        return P.T @ (np.outer(eq.weight, self.force_per_length)).ravel()

    def __repr__(self):
        return f"EdgeLoad(where={self.where!r}, force_per_length={self.force_per_length.tolist()})"


class EdgeMoment(_Cached):
    """A conservative end moment per unit rest length [F L / L] about a fixed axis.

    On boundary segments whose two end nodes are selected, the potential is
    V = -m * integral of theta dl0, where theta is the rotation about ``axis`` of the tangent that
    crosses the edge outwards (r_1 or r_2), measured from the rest state and continued through
    full turns (so an edge can roll up by 2 pi and more). Positive m turns that tangent
    counter-clockwise about the axis.
    """

    def __init__(self, where, moment_per_length, axis, *, factor=1.0):
        self.where = where
        if not isinstance(moment_per_length, numbers.Real) or not np.isfinite(moment_per_length):
            raise LoadError(f"moment_per_length must be a finite number, got {moment_per_length!r}")
        self.moment_per_length = float(moment_per_length)
        axis = _vector("axis", axis)
        norm = np.linalg.norm(axis)
        if norm == 0:
            raise LoadError("axis must be a non-zero 3-vector")
        self.axis = axis / norm
        self.factor = _factor(factor)

    def _build(self, shell):
        mask = select_nodes(shell.grid, self.where, what="EdgeMoment")
        eq = shell.edge_quadrature(mask)
        if eq.size == 0:
            raise LoadError("EdgeMoment: where selects no boundary segment (two neighbouring boundary nodes)")
        if np.any(eq.outward == 0):
            raise LoadError("EdgeMoment needs edges along a1 or a2 (a rectangle grid); this mesh's edges are not")
        cross1 = np.repeat(eq.along == 1, 3)  # crossing direction a1 where the edge runs along a2
        sign = np.repeat(eq.outward, 3).astype(float)
        O1 = shell.point_operator(eq.a1, eq.a2, 1, 0)
        O2 = shell.point_operator(eq.a1, eq.a2, 0, 1)
        Op = sp.diags(sign * cross1) @ O1 + sp.diags(sign * ~cross1) @ O2
        t0 = (Op @ shell.rest_dofs).reshape(-1, 3)
        return {"op": Op.tocsr(), "weight": eq.weight, "t_ref": t0, "theta_ref": np.zeros(eq.size)}

    def _angles(self, data, t):
        e = self.axis
        t_ref = data["t_ref"]
        y = np.cross(t_ref, t) @ e
        x = np.einsum("ni,ni->n", t_ref - np.outer(t_ref @ e, e), t - np.outer(t @ e, e))
        return data["theta_ref"] + np.arctan2(y, x)

    def terms(self, shell, dofs, time=0.0, velocity=None):
        data = self._setup(shell)
        m = self.scale(time) * self.moment_per_length
        Op, w = data["op"], data["weight"]
        t = (Op @ dofs).reshape(-1, 3)
        e = self.axis
        tp = t - np.outer(t @ e, e)
        rho = np.einsum("ni,ni->n", tp, tp)
        if np.any(rho <= 0):
            raise LoadError("EdgeMoment: an edge tangent became parallel to the moment axis")
        et = np.cross(e, t)
        theta = self._angles(data, t)
        dtheta = et / rho[:, None]  # d theta / d t
        force = Op.T @ ((m * w)[:, None] * dtheta).ravel()
        E = np.array([[0, -e[2], e[1]], [e[2], 0, -e[0]], [-e[1], e[0], 0]])
        d2 = E[None] / rho[:, None, None] - 2.0 * np.einsum("ni,nj->nij", et, tp) / rho[:, None, None] ** 2
        blocks = -(m * w)[:, None, None] * d2  # d2V/dt2
        Bd = _block_diag(blocks)
        stiffness = (Op.T @ Bd @ Op).tocsr()
        return LoadTerms(force, stiffness, -m * float(w @ theta))

    def commit(self, shell, dofs):
        """Make the current state the reference of the angle continuation."""
        data = self._setup(shell)
        t = (data["op"] @ dofs).reshape(-1, 3)
        data["theta_ref"] = self._angles(data, t)
        data["t_ref"] = t

    def save_state(self, shell):
        """The angle reference, {"theta_ref": (m,), "t_ref": (m, 3)} (copies), for checkpoints."""
        data = self._setup(shell)
        return {"theta_ref": data["theta_ref"].copy(), "t_ref": data["t_ref"].copy()}

    def restore_state(self, shell, state):
        data = self._setup(shell)
        for key in ("theta_ref", "t_ref"):
            value = np.asarray(state.get(key), dtype=float)
            if value.shape != data[key].shape or not np.all(np.isfinite(value)):
                raise LoadError(f"EdgeMoment: saved {key} has shape {value.shape}, expected {data[key].shape}")
            data[key] = value.copy()

    def __repr__(self):
        return (
            f"EdgeMoment(where={self.where!r}, moment_per_length={self.moment_per_length}, axis={self.axis.tolist()})"
        )


class Gravity(_DeadLoad):
    """Weight mu0 g per unit rest area, mu0 = mass / rest area (the paper's f = mu g, eq. 37,
    with the mass conserved). g: acceleration 3-vector [L/T^2]."""

    def __init__(self, g, *, factor=1.0):
        self.g = _vector("g", g)
        self.factor = _factor(factor)

    def _build(self, shell):
        a1, a2, w = shell.surface_quadrature()
        mu0 = shell.mass / shell.rest_area()
        P = shell.point_operator(a1, a2)
        return P.T @ np.outer(mu0 * w, self.g).ravel()

    def __repr__(self):
        return f"Gravity(g={self.g.tolist()})"


class Fluid(_Cached):
    """A fluid stream (eq. 36): f = k [n . (u - dr/dt)] n per unit current area.

    k: coefficient [F T / L^3] (the paper uses 0.032); velocity: stream velocity u [L/T].
    The force is evaluated at the current positions and velocity. Its velocity derivative (an
    aerodynamic damping, symmetric) goes into the tangent. Its position derivative (the stiffness
    -dF/d(dofs), not symmetric: the force turns with the normal and grows with the area) does with
    ``stiffness="exact"`` (the problem then solves by LU), its symmetric part with
    ``"symmetric"``; with ``"none"`` (the default) it is left out, and Newton converges linearly in
    that part. Measured (docs/performance.md): in a static solve of a sheet blown by a stream
    "exact" took 136 Newton iterations where "none" took 3,277 (8.5x faster); in time steps,
    where the mass term dominates the tangent, it saved 3 % of a flag's iterations and was 1.15x
    slower (LU, assembly).
    """

    STIFFNESS = ("exact", "symmetric", "none")

    def __init__(self, k, velocity, *, factor=1.0, stiffness="none"):
        if not isinstance(k, numbers.Real) or isinstance(k, bool) or not np.isfinite(k) or k < 0:
            raise LoadError(f"k must be a finite number >= 0, got {k!r}")
        if stiffness not in self.STIFFNESS:
            raise LoadError(f"Fluid: stiffness must be one of {list(self.STIFFNESS)}, got {stiffness!r}")
        self.k = float(k)
        self.velocity = _vector("velocity", velocity)
        self.factor = _factor(factor)
        self.stiffness = stiffness

    @property
    def symmetric_tangent(self):
        """Whether the stiffness :meth:`terms` returns is symmetric (False for "exact")."""
        return self.stiffness != "exact"

    def peak_pressure(self, time):
        """The largest pressure [F/L^2] the stream exerts on a surface at rest: k |u| where the
        surface faces it (at ``time``'s factor). A stream along the rest surface exerts none
        there, but a flag or a curtain turns into it."""
        return abs(self.scale(time)) * self.k * float(np.linalg.norm(self.velocity))

    def _build(self, shell):
        a1, a2, w = shell.surface_quadrature()
        P = shell.point_operator(a1, a2)
        P1 = shell.point_operator(a1, a2, 1, 0)
        P2 = shell.point_operator(a1, a2, 0, 1)
        r1 = (P1 @ shell.rest_dofs).reshape(-1, 3)
        r2 = (P2 @ shell.rest_dofs).reshape(-1, 3)
        a0 = np.linalg.norm(np.cross(r1, r2), axis=1)
        # the stiffness on the tangent's pattern (that of the damping matrix) where it fits
        pattern = shell.quadrature_tensor_matrix(np.zeros((a1.size, 3, 3)))
        return {
            "P": P,
            "PT": P.T.tocsr(),
            "P1": P1.tocsr(),
            "P2": P2.tocsr(),
            "w": w / a0,  # w / |a0|: da1 da2 weights
            "stiffness": PointTensorMatrix(P, [P1, P2], pattern),
            "damping": PointTensorMatrix(P, [P], pattern),
        }

    #: :meth:`terms` takes ``tangent=False`` (residual only: no damping or stiffness matrix)
    skips_tangent = True

    def terms(self, shell, dofs, time=0.0, velocity=None, *, tangent=True):
        d = self._setup(shell)
        k = self.scale(time) * self.k
        r1 = (d["P1"] @ dofs).reshape(-1, 3)
        r2 = (d["P2"] @ dofs).reshape(-1, 3)
        a = np.cross(r1, r2)
        rel_v = self.velocity[None, :] - (0.0 if velocity is None else (d["P"] @ velocity).reshape(-1, 3))
        na = np.linalg.norm(a, axis=1)
        rel = np.einsum("ni,ni->n", a, rel_v)
        # per current area: k (n . (u - v)) n |a| da1 da2 = k (a . (u - v)) a / |a| da1 da2
        c = k * d["w"] / na
        f = (c * rel)[:, None] * a
        force = d["PT"] @ f.ravel()
        if not tangent:
            return LoadTerms(force, None, None, None)
        damping = d["damping"]([c[:, None, None] * np.einsum("ni,nj->nij", a, a)])  # P^T (c a a^T) P
        stiffness = None if self.stiffness == "none" else self._stiffness(d, r1, r2, a, na, rel_v, rel, c)
        return LoadTerms(force, stiffness, None, damping)

    def _stiffness(self, d, r1, r2, a, na, rel_v, rel, c):
        """-dF/d(dofs) at fixed velocity, CSR (dof_count, dof_count). Per point, with the area
        vector a = r_1 x r_2 and w = u - v: df/da = G = c [a w^T + (a . w) (I - n n^T)], c =
        k / |a| (times the weight), and da = r_1 x dr_2 - r_2 x dr_1, so that
        -dF/dq = P^T G [r_2]x P_1 - P^T G [r_1]x P_2 ([x]x the cross-product matrix)."""
        n = a / na[:, None]
        G = np.einsum("ni,nj->nij", a, rel_v) + rel[:, None, None] * (np.eye(3) - np.einsum("ni,nj->nij", n, n))
        G *= c[:, None, None]
        return d["stiffness"](
            [G @ _cross_matrices(r2), -G @ _cross_matrices(r1)], symmetric=self.stiffness == "symmetric"
        )

    def __repr__(self):
        extra = "" if self.stiffness == "none" else f", stiffness={self.stiffness!r}"
        return f"Fluid(k={self.k}, velocity={self.velocity.tolist()}{extra})"


def _cross_matrices(r):
    """[r]x for each row of r, (n, 3, 3): [r]x y = r x y."""
    X = np.zeros(r.shape[:1] + (3, 3))
    X[:, 0, 1], X[:, 0, 2], X[:, 1, 2] = -r[:, 2], r[:, 1], -r[:, 0]
    X[:, 1, 0], X[:, 2, 0], X[:, 2, 1] = r[:, 2], -r[:, 1], r[:, 0]
    return X


class NormalLoad(_Cached):
    """A follower force of given magnitude [F] along the surface normal at each selected node
    (positive along n = r_1 x r_2 / |r_1 x r_2|). Non-conservative; its configuration derivative
    is left out of the tangent."""

    def __init__(self, where, magnitude, *, factor=1.0):
        if not isinstance(magnitude, numbers.Real) or isinstance(magnitude, bool) or not np.isfinite(magnitude):
            raise LoadError(f"magnitude must be a finite number, got {magnitude!r}")
        self.where = where
        self.magnitude = float(magnitude)
        self.factor = _factor(factor)

    def nodes(self, shell):
        """Indices of the loaded nodes."""
        return np.flatnonzero(select_nodes(shell.grid, self.where, what="NormalLoad"))

    def _build(self, shell):
        nodes = self.nodes(shell)
        a = shell.grid.nodes()[nodes]
        return {
            "P": shell.node_operator(nodes),
            "P1": shell.point_operator(a[:, 0], a[:, 1], 1, 0),
            "P2": shell.point_operator(a[:, 0], a[:, 1], 0, 1),
        }

    def terms(self, shell, dofs, time=0.0, velocity=None):
        d = self._setup(shell)
        a = np.cross((d["P1"] @ dofs).reshape(-1, 3), (d["P2"] @ dofs).reshape(-1, 3))
        n = a / np.linalg.norm(a, axis=1)[:, None]
        force = d["P"].T @ (self.scale(time) * self.magnitude * n).ravel()
        return LoadTerms(force, None, None)

    def __repr__(self):
        return f"NormalLoad(where={self.where!r}, magnitude={self.magnitude})"


def _block_diag(blocks):
    n = blocks.shape[0]
    rows = (3 * np.arange(n)[:, None, None] + np.arange(3)[None, :, None]) + np.zeros((1, 1, 3), int)
    cols = (3 * np.arange(n)[:, None, None] + np.arange(3)[None, None, :]) + np.zeros((1, 3, 1), int)
    return sp.csr_matrix((blocks.ravel(), (rows.ravel(), cols.ravel())), shape=(3 * n, 3 * n))
