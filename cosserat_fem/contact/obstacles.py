"""Rigid obstacles: small objects with a signed distance, its gradient and Hessian, a friction
coefficient and an optional prescribed rigid motion.

The protocol (a new obstacle is a new class with these):

- ``name`` (str), ``mu`` (friction coefficient >= 0), ``convex`` (bool: the signed distance is
  convex along straight lines, so its tangent line bounds it from below and the step bound of
  :meth:`Contact.max_step` is exact);
- ``local_distance(X, hessian=True) -> (phi (n,), grad (n, 3), hess (n, 3, 3) or None)``: the
  signed distance [length] of points X (n, 3) given in the obstacle's own frame, > 0 outside;
- optional ``local_mesh(extent) -> (V (m, 3), F (k, 3))``: a triangulation for pictures.

The base class :class:`Obstacle` adds the motion: ``motion(t) -> (R (3, 3), T (3,))`` puts the
obstacle's frame at x = R X + T at time t (default: at rest, R = I, T = 0), see
:func:`rigid_motion`. Analytic obstacles use their closed-form distances (cheaper than a
triangulated obstacle through ipctk, and exact).
"""

from __future__ import annotations

import numbers

import numpy as np

from ..errors import ContactError

__all__ = ["Obstacle", "Plane", "Sphere", "Cylinder", "Box", "rigid_motion"]


def _vec(owner, name, value, length=3):
    try:
        v = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        raise ContactError(f"{owner}: {name} must be {length} numbers, got {value!r}") from None
    if v.shape != (length,) or not np.all(np.isfinite(v)):
        raise ContactError(f"{owner}: {name} must be {length} finite numbers, got {value!r}")
    return v


def _num(owner, name, value, low=0.0, open_=True):
    ok = isinstance(value, numbers.Real) and not isinstance(value, bool) and np.isfinite(value)
    if not ok or value < low or (open_ and value == low):
        raise ContactError(f"{owner}: {name} must be a finite number {'>' if open_ else '>='} {low:g}, got {value!r}")
    return float(value)


def _rotation(axis_angle):
    """Rodrigues: the rotation by |w| about w / |w| (3,) -> (3, 3)."""
    angle = float(np.linalg.norm(axis_angle))
    if angle == 0.0:
        return np.eye(3)
    k = axis_angle / angle
    K = np.array([[0, -k[2], k[1]], [k[2], 0, -k[0]], [-k[1], k[0], 0]])
    return np.eye(3) + np.sin(angle) * K + (1 - np.cos(angle)) * K @ K


def rigid_motion(velocity=(0.0, 0.0, 0.0), angular_velocity=(0.0, 0.0, 0.0), about=(0.0, 0.0, 0.0)):
    """A prescribed motion: translation at ``velocity`` [length/time] and rotation at
    ``angular_velocity`` [rad/time] (a vector along the axis) about the point ``about`` (which
    moves with the translation). Returns t -> (R, T) with x = R X + T."""
    v = _vec("rigid_motion", "velocity", velocity)
    w = _vec("rigid_motion", "angular_velocity", angular_velocity)
    c = _vec("rigid_motion", "about", about)

    def motion(t):
        R = _rotation(w * t)
        return R, c + v * t - R @ c

    return motion


class Obstacle:
    """Base of the rigid obstacles: friction coefficient, motion and the frame changes."""

    convex = True
    kind = "obstacle"

    def __init__(self, mu=0.0, motion=None, name=None):
        self.name = name or self.kind
        if not (isinstance(mu, numbers.Real) and not isinstance(mu, bool) and np.isfinite(mu) and mu >= 0):
            raise ContactError(f"{self.name}: mu must be a finite number >= 0 (Coulomb friction), got {mu!r}")
        self.mu = float(mu)
        if motion is not None and not callable(motion):
            raise ContactError(f"{self.name}: motion must be a callable t -> (R (3, 3), T (3,)), got {motion!r}")
        self.motion = motion

    def frame(self, t):
        """(R, T) of the obstacle at time t; refused when not finite or R is no rotation."""
        if self.motion is None:
            return np.eye(3), np.zeros(3)
        try:
            R, T = self.motion(float(t))
            R, T = np.asarray(R, dtype=float), np.asarray(T, dtype=float)
        except Exception as exc:  # a user callable: name what went wrong, one line
            raise ContactError(f"{self.name}: its motion raised at t = {t:g}: {type(exc).__name__}: {exc}") from None
        if R.shape != (3, 3) or T.shape != (3,):
            raise ContactError(
                f"{self.name}: motion(t) must return (R (3, 3), T (3,)), got shapes {R.shape}, {T.shape}"
            )
        if not (np.all(np.isfinite(R)) and np.all(np.isfinite(T))):
            raise ContactError(
                f"{self.name}: its prescribed path is not finite at t = {t:g} (R or T holds NaN or inf); "
                "give a motion that is finite at every time of the run"
            )
        if not np.allclose(R.T @ R, np.eye(3), atol=1e-9):
            raise ContactError(f"{self.name}: motion(t) at t = {t:g} returned an R that is not a rotation")
        return R, T

    def distance(self, x, t=0.0, hessian=True):
        """Signed distance of world points x (n, 3) at time t: (phi (n,), grad (n, 3), hess
        (n, 3, 3), or None when not ``hessian``)."""
        R, T = self.frame(t)
        X = (np.asarray(x, dtype=float) - T) @ R  # R^T (x - T), row-wise
        phi, g, H = self.local_distance(X, hessian)
        if not hessian:
            return phi, g @ R.T, None
        return phi, g @ R.T, H if self.motion is None else np.einsum("ij,njk,lk->nil", R, H, R)

    def carry(self, x, t0, t1):
        """Where the obstacle's material points at world positions x (n, 3) at time t0 are at t1."""
        if self.motion is None:
            return np.asarray(x, dtype=float)
        R0, T0 = self.frame(t0)
        R1, T1 = self.frame(t1)
        return ((np.asarray(x, dtype=float) - T0) @ R0) @ R1.T + T1

    def mesh(self, t=0.0, extent=1.0, center=None):
        """A triangulation (V (m, 3), F (k, 3)) in world coordinates at time t, for pictures;
        ``extent``: the size of the scene (unbounded obstacles are cut there, around ``center``,
        a world point such as the body's centroid, when given)."""
        R, T = self.frame(t)
        if center is not None and hasattr(self, "local_mesh_around"):
            V, F = self.local_mesh_around(extent, R.T @ (np.asarray(center, dtype=float) - T))
        else:
            V, F = self.local_mesh(extent)
        return V @ R.T + T, F

    def __repr__(self):
        return f"{type(self).__name__}({self.name!r}, mu={self.mu:g})"


class Plane(Obstacle):
    """The half-space (x - point) . normal < 0 is solid; ``normal`` points out of it."""

    kind = "plane"

    def __init__(self, point=(0.0, 0.0, 0.0), normal=(0.0, 0.0, 1.0), *, mu=0.0, motion=None, name=None):
        super().__init__(mu, motion, name)
        self.point = _vec(self.name, "point", point)
        n = _vec(self.name, "normal", normal)
        if np.linalg.norm(n) == 0:
            raise ContactError(f"{self.name}: normal must not be zero")
        self.normal = n / np.linalg.norm(n)

    def local_distance(self, X, hessian=True):
        phi = (X - self.point) @ self.normal
        return phi, np.broadcast_to(self.normal, X.shape).copy(), np.zeros((X.shape[0], 3, 3)) if hessian else None

    def local_mesh(self, extent):
        return self.local_mesh_around(extent, self.point)

    def local_mesh_around(self, extent, center):
        """A square of half-side ``extent`` on the plane, centred at ``center``'s projection."""
        n = self.normal
        a = np.cross(n, [1.0, 0, 0] if abs(n[0]) < 0.9 else [0, 1.0, 0])
        a /= np.linalg.norm(a)
        b = np.cross(n, a)
        c = center - ((center - self.point) @ n) * n
        V = np.array([c + extent * (s * a + u * b) for s, u in ((-1, -1), (1, -1), (1, 1), (-1, 1))])
        return V, np.array([[0, 1, 2], [0, 2, 3]])


class Sphere(Obstacle):
    """A solid ball of ``radius`` about ``center``."""

    kind = "sphere"

    def __init__(self, center=(0.0, 0.0, 0.0), radius=1.0, *, mu=0.0, motion=None, name=None):
        super().__init__(mu, motion, name)
        self.center = _vec(self.name, "center", center)
        self.radius = _num(self.name, "radius", radius)

    def local_distance(self, X, hessian=True):
        r = X - self.center
        rho = np.maximum(np.linalg.norm(r, axis=1), 1e-300)
        n = r / rho[:, None]
        if not hessian:
            return rho - self.radius, n, None
        H = (np.eye(3) - n[:, :, None] * n[:, None, :]) / rho[:, None, None]
        return rho - self.radius, n, H

    def local_mesh(self, extent, res=48):
        u, v = np.meshgrid(np.linspace(0, 2 * np.pi, 2 * res, endpoint=False), np.linspace(0, np.pi, res))
        P = np.stack([np.cos(u) * np.sin(v), np.sin(u) * np.sin(v), np.cos(v)], -1).reshape(-1, 3)
        return self.center + self.radius * P, _grid_faces(res, 2 * res, wrap=True)


class _RoundedCore(Obstacle):
    """A convex core C with its surface rounded by ``rounding``: the solid is the set of points
    within ``rounding`` of C, so phi(x) = dist(x, C) - rounding. Outside C the Hessian of the
    distance is (I - n n^T - Dp) / dist, Dp the derivative of the closest-point map."""

    def _closest(self, X, derivative=True):
        """(p (n, 3), Dp (n, 3, 3) or None without ``derivative``, inside depth (n,) (> 0
        inside C), inward face normal (n, 3))."""
        raise NotImplementedError

    def local_distance(self, X, hessian=True):
        p, Dp, depth, face = self._closest(X, hessian)
        r = X - p
        dist = np.sqrt(np.einsum("ij,ij->i", r, r))
        out = dist > 1e-12 * (1.0 + np.abs(X).max(initial=1.0))
        n = np.where(out[:, None], r / np.maximum(dist, 1e-300)[:, None], face)
        phi = np.where(out, dist, -depth) - self.rounding
        if not hessian:
            return phi, n, None
        H = np.zeros((X.shape[0], 3, 3))
        I = np.eye(3)
        H[out] = (I - n[out, :, None] * n[out, None, :] - Dp[out]) / dist[out, None, None]
        return phi, n, H


class Cylinder(_RoundedCore):
    """A round table: a solid vertical cylinder of ``radius`` about the axis through
    ``center`` = (x, y), its top at z = ``height``, reaching down by ``depth`` (default: without
    end), the rim rounded with radius ``rounding`` (< radius)."""

    kind = "cylinder"

    def __init__(
        self, center=(0.0, 0.0), radius=1.0, height=0.0, rounding=0.0, *, depth=None, mu=0.0, motion=None, name=None
    ):
        super().__init__(mu, motion, name)
        self.center = _vec(self.name, "center", center, 2)
        self.radius = _num(self.name, "radius", radius)
        self.height = _num(self.name, "height", height, low=-np.inf)
        self.rounding = _num(self.name, "rounding", rounding, open_=False)
        self.depth = np.inf if depth is None else _num(self.name, "depth", depth)
        if self.rounding >= self.radius or 2 * self.rounding >= self.depth:
            raise ContactError(
                f"{self.name}: rounding = {rounding:g} must be smaller than the radius and half the depth"
            )

    def _closest(self, X, derivative=True):
        R, top = self.radius - self.rounding, self.height - self.rounding
        bottom = self.height - self.depth + self.rounding
        q = X[:, :2] - self.center
        rho = np.sqrt(np.einsum("ij,ij->i", q, q))
        e = q / np.maximum(rho, 1e-300)[:, None]
        rim = rho > R
        p = X.copy()
        p[:, :2] = np.where(rim[:, None], self.center + R * e, X[:, :2])
        p[:, 2] = np.clip(X[:, 2], bottom, top)
        Dp = None
        if derivative:
            Dp = np.zeros((X.shape[0], 3, 3))
            et = np.column_stack([-e[:, 1], e[:, 0], np.zeros(len(X))])
            Dp[rim] = (R / rho[rim])[:, None, None] * et[rim, :, None] * et[rim, None, :]
            Dp[~rim, 0, 0] = Dp[~rim, 1, 1] = 1.0
            Dp[:, 2, 2] = ((X[:, 2] > bottom) & (X[:, 2] < top)).astype(float)
        side, up, down = R - rho, top - X[:, 2], X[:, 2] - bottom
        depth = np.minimum(np.minimum(side, up), down)
        face = np.where((up <= side)[:, None], [0.0, 0.0, 1.0], np.column_stack([e, np.zeros(len(X))]))
        face = np.where((down < np.minimum(side, up))[:, None], [0.0, 0.0, -1.0], face)
        return p, Dp, depth, face

    def local_mesh(self, extent, res=96):
        """Surface of revolution: top disk, rounded rim, side down to the depth (or the extent)."""
        R, rr = self.radius, self.rounding
        bottom = self.height - min(self.depth, 2 * extent)
        arc = np.linspace(0, np.pi / 2, 8) if rr > 0 else np.zeros(1)
        prof = [(0.0, self.height)] + [(R - rr + rr * np.sin(a), self.height - rr + rr * np.cos(a)) for a in arc]
        prof += [(R, bottom), (0.0, bottom)]
        prof = np.array(prof)
        th = np.linspace(0, 2 * np.pi, res, endpoint=False)
        V = np.array([[self.center[0] + r * np.cos(a), self.center[1] + r * np.sin(a), z] for r, z in prof for a in th])
        return V, _grid_faces(len(prof), res, wrap=True)


class Box(_RoundedCore):
    """A square table: a solid box over center = (x, y) +- half_size = (hx, hy), its top at
    z = ``height``, reaching down by ``depth`` (default: without end), its edges and corners
    rounded with radius ``rounding`` (< each half size)."""

    kind = "box"

    def __init__(
        self,
        center=(0.0, 0.0),
        half_size=(1.0, 1.0),
        height=0.0,
        rounding=0.0,
        *,
        depth=None,
        mu=0.0,
        motion=None,
        name=None,
    ):
        super().__init__(mu, motion, name)
        self.center = _vec(self.name, "center", center, 2)
        self.half_size = _vec(self.name, "half_size", half_size, 2)
        if np.any(self.half_size <= 0):
            raise ContactError(f"{self.name}: half_size must be two numbers > 0, got {half_size!r}")
        self.height = _num(self.name, "height", height, low=-np.inf)
        self.rounding = _num(self.name, "rounding", rounding, open_=False)
        self.depth = np.inf if depth is None else _num(self.name, "depth", depth)
        if self.rounding >= self.half_size.min() or 2 * self.rounding >= self.depth:
            raise ContactError(
                f"{self.name}: rounding = {rounding:g} must be smaller than the half sizes and half the depth"
            )

    def _bounds(self):
        h = self.half_size - self.rounding
        lo = np.array([self.center[0] - h[0], self.center[1] - h[1], self.height - self.depth + self.rounding])
        hi = np.array([self.center[0] + h[0], self.center[1] + h[1], self.height - self.rounding])
        return lo, hi

    def _closest(self, X, derivative=True):
        lo, hi = self._bounds()
        p = np.clip(X, lo, hi)
        Dp = None
        if derivative:
            inside_axis = (X > lo) & (X < hi)
            Dp = np.zeros((X.shape[0], 3, 3))
            for i in range(3):
                Dp[:, i, i] = inside_axis[:, i]
        gaps = np.concatenate([X - lo, hi - X], axis=1)  # (n, 6)
        depth = gaps.min(axis=1)
        normals = np.concatenate([-np.eye(3), np.eye(3)])
        face = normals[np.argmin(gaps, axis=1)]
        return p, Dp, depth, face

    def local_mesh(self, extent):
        lo, hi = self._bounds()
        r = self.rounding
        lo, hi = lo - [r, r, r], hi + [r, r, r]
        lo[2] = max(lo[2], self.height - 2 * extent)
        V = np.array([[x, y, z] for z in (lo[2], hi[2]) for y in (lo[1], hi[1]) for x in (lo[0], hi[0])])
        F = np.array(
            [
                [0, 2, 1],
                [1, 2, 3],
                [4, 5, 6],
                [5, 7, 6],
                [0, 1, 4],
                [1, 5, 4],
                [2, 6, 3],
                [3, 6, 7],
                [0, 4, 2],
                [2, 4, 6],
                [1, 3, 5],
                [3, 7, 5],
            ]
        )
        return V, F


def _grid_faces(rows, cols, wrap=False):
    """Triangles of a rows x cols point grid (row-major), the columns closed into a ring if ``wrap``."""
    F = []
    for i in range(rows - 1):
        for j in range(cols if wrap else cols - 1):
            a, b = i * cols + j, i * cols + (j + 1) % cols
            c, d = a + cols, b + cols
            F += [[a, b, d], [a, d, c]]
    return np.array(F)
