"""Backward differentiation: implicit Euler (BDF1) and BDF2, the dissipative integrators of
graphics cloth, written in Newmark's form so that the same step equations, Newton solver and
energy bookkeeping run them.

Every scheme here makes, for the step from (x_n, v_n, a_n) with step h, a velocity and an
acceleration that are affine in the new position x:

    a(x) = (x - x^) / (beta h^2),   v(x) = v^ + gamma h a(x).

Newmark's rule has x^ = x_n + h v_n + h^2 (1/2 - beta) a_n and v^ = v_n + h (1 - gamma) a_n
(:class:`~cosserat_fem.dynamics.Newmark`). The backward differences give other x^, v^, beta,
gamma (the seam: a scheme's ``step(x, v, a, h, previous)`` returns an object with ``beta``,
``gamma``, ``alpha_m``, ``alpha_f`` and ``hats(x, v, a, h)`` -> (x^, v^)).

- **Implicit Euler**: v_{n+1} = (x_{n+1} - x_n) / h, a_{n+1} = (v_{n+1} - v_n) / h, so beta =
  gamma = 1, x^ = x_n + h v_n, v^ = v_n. First order. On the undamped oscillator x'' = -w^2 x
  each step multiplies the amplitude by 1 / sqrt(1 + (w h)^2): the stiff modes (w h >> 1) are
  gone in one step, and the slow ones lose (w h)^2 / 2 of their amplitude per step.
- **BDF2** with variable steps (ratio r = h_n / h_{n-1}): v_{n+1} = (c0 x_{n+1} + c1 x_n + c2
  x_{n-1}) / h and a_{n+1} = (c0 v_{n+1} + c1 v_n + c2 v_{n-1}) / h, with c0 = (1 + 2 r) / (1 + r),
  c1 = -(1 + r), c2 = r^2 / (1 + r) (constant steps: 3/2, -2, 1/2). Then beta = 1 / c0^2, gamma =
  1 / c0 (constant steps: 4/9, 2/3), x^ = xi - beta h (c1 v_n + c2 v_{n-1}) with xi = -(c1 x_n + c2
  x_{n-1}) / c0, and v^ = -(c1 v_n + c2 v_{n-1}) / c0. Second order, and L-stable: a slow mode
  loses (w h)^4 / 4 of its amplitude per step, a fast one keeps about 1 / sqrt(2 w h) of it per
  step (0.30 at w h = 10, 0.078 at 100; :func:`bdf2_amplification` gives it exactly), so the
  stiff modes die within a few steps, not in one as with implicit Euler (1 / (w h)). It needs the
  step before: the first step, and a step more than ``MAX_RATIO`` times longer than the one
  before (variable-step BDF2 is zero-stable only for r < 1 + sqrt 2; with the adaptive growth of
  1.5 per step this happens only after a step shortened to land on an output), take the average
  acceleration rule instead. That rule is second order too, so the run stays second order, but
  it does not damp: the stiff modes the first step excites are damped from the second on.

The energy balance of a run (kinetic + elastic - external work + dissipated, with the work and
the damping taken by the trapezoidal rule over each step) is not constant with these schemes:
they remove energy that no damping term accounts for, and the balance falls. With loads the gap
also holds the difference between the trapezoidal work and the scheme's forces at the step's end,
of either sign. A step is refused if it creates energy beyond that; the numerical dissipation
hides as much creation, so this test is weaker here than with Newmark.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

__all__ = ["ImplicitEuler", "BDF2", "StepScheme", "bdf2_amplification", "implicit_euler_amplification"]


@dataclass(frozen=True)
class StepScheme:
    """One step of a backward difference in Newmark's form: beta, gamma (no alpha weights) and
    the step's x^, v^ (dof_count,), fixed when the step of length h [T] is made."""

    beta: float
    gamma: float
    x_hat: np.ndarray
    v_hat: np.ndarray
    h: float
    name: str
    alpha_m: float = 0.0
    alpha_f: float = 0.0

    def hats(self, x, v, a, dt):
        if dt != self.h:
            raise ValueError(f"this {self.name} step was made for h = {self.h!r}, not {dt!r}")
        return self.x_hat, self.v_hat


class ImplicitEuler:
    """Backward Euler (BDF1): first order, strongly dissipative (see the module's docstring)."""

    name = "implicit-euler"
    order = 1

    def step(self, x, v, a, h, previous=None):
        return StepScheme(1.0, 1.0, x + h * v, np.array(v, dtype=float), h, self.name)


class BDF2:
    """Variable-step BDF2, started (and restarted after a step that grows more than
    ``MAX_RATIO`` times) by the average acceleration rule. ``previous``: (h_prev [T], x_prev,
    v_prev) of the accepted step before the current state, or None."""

    name = "bdf2"
    order = 2
    #: the largest step ratio h_n / h_{n-1} taken with BDF2 (zero-stable below 1 + sqrt 2 = 2.414)
    MAX_RATIO = 2.0

    def step(self, x, v, a, h, previous=None):
        from .dynamics import Newmark

        if previous is None or len(previous) != 3:
            return Newmark()
        h_prev, x_prev, v_prev = previous
        r = h / h_prev if h_prev > 0 else math.inf
        if not 0.0 < r <= self.MAX_RATIO * (1.0 + 1e-9):  # 2 up to round-off: after a half step to an output
            return Newmark()
        c0, c1, c2 = bdf2_coefficients(r)
        u = c1 * v + c2 * v_prev
        beta, gamma = 1.0 / c0**2, 1.0 / c0
        xi = -(c1 * x + c2 * x_prev) / c0
        return StepScheme(beta, gamma, xi - beta * h * u, -u / c0, h, self.name)


def bdf2_coefficients(r):
    """(c0, c1, c2) of the variable-step BDF2 derivative for the step ratio r = h_n / h_{n-1}:
    y'_{n+1} ~ (c0 y_{n+1} + c1 y_n + c2 y_{n-1}) / h_n, exact for quadratics."""
    return (1.0 + 2.0 * r) / (1.0 + r), -(1.0 + r), r * r / (1.0 + r)


def implicit_euler_amplification(wh):
    """|amplification| per step of implicit Euler on x'' = -w^2 x at w h: 1 / sqrt(1 + (w h)^2)."""
    return 1.0 / math.sqrt(1.0 + wh * wh)


def bdf2_amplification(wh):
    """The largest |root| z of constant-step BDF2 on x'' = -w^2 x (the first-order system x' = v,
    v' = -w^2 x) at w h: the amplitude's factor per step once the start has died out. The
    characteristic equation is (3/2 - 2/z + 1/(2 z^2))^2 = -(w h)^2."""
    roots = []
    for sign in (1.0, -1.0):
        # 3/2 - 2 s + s^2 / 2 = sign i w h, in s = 1 / z
        roots.extend(np.roots([0.5, -2.0, 1.5 - sign * 1j * wh]))
    return max(abs(1.0 / s) for s in roots if abs(s) > 0)
