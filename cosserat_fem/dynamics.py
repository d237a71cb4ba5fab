"""Time integration: Newmark (average acceleration) and generalized-alpha, with Newton at every
step, adaptive steps and energy bookkeeping.

The discrete equations of motion are M a + C v + dE/dq = F(q, v, t) (MODEL.md, eq. 31). With the
Newmark relations a(x) = (x - x^) / (beta dt^2) and v(x) = v^ + gamma dt a(x), where
x^ = x_n + dt v_n + dt^2 (1/2 - beta) a_n and v^ = v_n + dt (1 - gamma) a_n, generalized-alpha
(Chung & Hulbert 1993) solves for x = x_{n+1}

    (1 - am) M a(x) + am M a_n + C [(1 - af) v(x) + af v_n] + (1 - af) [g(x) - F(x)] + af [g_n - F_n] = 0,

which is the gradient of an incremental potential when the loads are conservative, so the same
Newton solver as the statics (line search, Levenberg shifts) applies. Newmark is am = af = 0.
The damping matrix is taken at the start of each step (the paper's area rule makes it depend on
the state).
"""

from __future__ import annotations

import numbers
import time as _time
from dataclasses import dataclass

import numpy as np

from .errors import SolverError
from .state import SolveRecord, State
from .static import newton

__all__ = ["Newmark", "GeneralizedAlpha", "simulate", "INTEGRATORS"]


@dataclass(frozen=True)
class Newmark:
    """Newmark's average acceleration rule: beta = 1/4, gamma = 1/2; second order, no
    numerical dissipation."""

    beta: float = 0.25
    gamma: float = 0.5
    alpha_m: float = 0.0
    alpha_f: float = 0.0
    order: int = 2
    name: str = "newmark"


def GeneralizedAlpha(rho_inf=0.8):
    """Chung-Hulbert generalized-alpha with spectral radius rho_inf at infinite frequency
    (0: most dissipative, 1: none); second order."""
    if not isinstance(rho_inf, numbers.Real) or not 0.0 <= rho_inf <= 1.0:
        raise SolverError(f"rho_inf must be a number in [0, 1], got {rho_inf!r}")
    am = (2 * rho_inf - 1) / (rho_inf + 1)
    af = rho_inf / (rho_inf + 1)
    gamma = 0.5 - am + af
    beta = 0.25 * (1 - am + af) ** 2
    return Newmark(beta=beta, gamma=gamma, alpha_m=am, alpha_f=af, order=2, name="generalized-alpha")


INTEGRATORS = {"newmark": Newmark, "generalized-alpha": GeneralizedAlpha}


class DynamicEquations:
    """One implicit step's residual, merit and tangent (the :func:`newton` interface)."""

    def __init__(self, problem, scheme, M, C, start, dt, t_new, tangent):
        self.p = problem
        self.s = scheme
        self.M, self.C = M, C
        self.dt, self.t = dt, t_new
        self.tangent = tangent
        x, v, a, g_n, F_n = start
        b, gm = scheme.beta, scheme.gamma
        self.x_hat = x + dt * v + dt * dt * (0.5 - b) * a
        self.v_hat = v + dt * (1 - gm) * a
        am, af = scheme.alpha_m, scheme.alpha_f
        # the part of the residual that does not depend on x
        self.const = am * (M @ a) + C @ ((1 - af) * self.v_hat + af * v) + af * (g_n - F_n)
        self.a_n = a

    def kinematics(self, x):
        a = (x - self.x_hat) / (self.s.beta * self.dt**2)
        return a, self.v_hat + self.s.gamma * self.dt * a

    def evaluate(self, dofs, with_tangent=True):
        s, dt = self.s, self.dt
        am, af = s.alpha_m, s.alpha_f
        a, v = self.kinematics(dofs)
        E, g, K = self.p.shell.assemble(dofs, kind=self.tangent if with_tangent else None)
        F, KL, V, CL = self.p.load_terms(dofs, self.t, velocity=v, with_damping=True)
        dx = dofs - self.x_hat
        Ma = self.M @ dx / (s.beta * dt * dt)
        Cdx = self.C @ dx
        R = (1 - am) * Ma + self.const + (1 - af) * s.gamma / (s.beta * dt) * Cdx + (1 - af) * (g - F)
        R[self.p.fixed] = 0.0
        merit = None
        if V is not None and CL is None:
            merit = (
                0.5 * (1 - am) * float(dx @ Ma)
                + float(self.const @ dofs)
                + 0.5 * (1 - af) * s.gamma / (s.beta * dt) * float(dx @ Cdx)
                + (1 - af) * (E + V)
            )
        scale = max(np.abs(Ma).max(), np.abs(F).max(), np.abs(g).max())
        if not with_tangent:
            return R, None, merit, scale
        ceff = s.gamma / (s.beta * dt)
        T = ((1 - am) / (s.beta * dt * dt)) * self.M + ((1 - af) * ceff) * self.C + (1 - af) * K
        if KL is not None:
            T = T + (1 - af) * KL
        if CL is not None:
            T = T + ((1 - af) * ceff) * CL
        return R, T.tocsr(), merit, scale

    def merit(self, dofs):
        R, _, merit, _ = self.evaluate(dofs, with_tangent=False)
        return R, merit


def _positive(name, value):
    if not isinstance(value, numbers.Real) or isinstance(value, bool) or not np.isfinite(value) or value <= 0:
        raise SolverError(f"{name} must be a finite number > 0, got {value!r}")
    return float(value)


def simulate(
    problem,
    t_end,
    dt,
    *,
    every=None,
    integrator="newmark",
    rho_inf=0.8,
    initial=None,
    velocity=None,
    lumped_mass=False,
    damping_rule="paper",
    tangent="exact",
    tolerance=1e-8,
    max_iterations=15,
    adaptive=True,
    min_dt=None,
    progress=None,
):
    """Integrate the motion from t = 0 (or the initial state's t) to t_end, yielding States.

    dt: the time step [T] (the largest one when adaptive); every: output interval [T] (default
    dt): the steps land exactly on the output times, and a State is yielded at the start and at
    every output time; integrator: "newmark" or "generalized-alpha" (with rho_inf);
    initial: State or dof vector (default the rest state); velocity: initial dof velocity;
    lumped_mass: HRZ-lumped mass matrix; damping_rule: "paper" (eq. 35) or "constant".
    Each State carries ``energies``: kinetic, elastic, external_work, dissipated and balance
    (kinetic + elastic - external_work + dissipated, constant for an exact integration).
    """
    t_end = _positive("t_end", t_end)
    dt_max = _positive("dt", dt)
    every = dt_max if every is None else _positive("every", every)
    native = getattr(problem.shell, "native_integrators", {})
    if integrator in native:
        # a discretisation's own scheme (the paper's semi-implicit step for finite differences)
        yield from native[integrator](problem, t_end, dt_max, every=every, initial=initial, velocity=velocity,
                                      damping_rule=damping_rule, progress=progress)
        return
    if integrator not in INTEGRATORS:
        allowed = sorted(INTEGRATORS) + sorted(native)
        raise SolverError(f"integrator must be one of {allowed}, got {integrator!r}")
    scheme = Newmark() if integrator == "newmark" else GeneralizedAlpha(rho_inf)
    shell = problem.shell
    min_dt = dt_max * 2.0**-12 if min_dt is None else _positive("min_dt", min_dt)
    if initial is None:
        x, t = shell.rest_dofs.copy(), 0.0
    else:
        x = np.asarray(getattr(initial, "dofs", initial), dtype=float).copy()
        t = float(getattr(initial, "t", 0.0))
        if velocity is None and getattr(initial, "velocity", None) is not None:
            velocity = initial.velocity
    v = np.zeros_like(x) if velocity is None else np.asarray(velocity, dtype=float).copy()
    v[problem.fixed] = 0.0
    M = shell.mass_matrix(lumped=lumped_mass)
    C = shell.damping_matrix(x, rule=damping_rule)
    _, g, _ = shell.assemble(x, kind=None)
    F, _, _ = problem.load_terms(x, t, velocity=v)
    # consistent initial acceleration: M a0 = F - g - C v
    rhs = F - g - C @ v
    a = np.zeros_like(x)
    a[problem.free] = _solve_mass(problem, M, rhs)
    energies = {
        "kinetic": 0.5 * float(v @ (M @ v)),
        "elastic": shell.energy(x),
        "external_work": 0.0,
        "dissipated": 0.0,
    }
    energies["balance"] = energies["kinetic"] + energies["elastic"]
    record = SolveRecord()
    start = _time.perf_counter()
    yield _state(shell, x, v, a, t, energies, record)
    h = min(dt_max, every)
    next_out = t + every
    eps = 1e-12 * max(t_end, 1.0)
    while t < t_end - eps:
        h = min(h, next_out - t, t_end - t)
        C = shell.damping_matrix(x, rule=damping_rule)
        g_n, F_n = g, F
        eq = DynamicEquations(problem, scheme, M, C, (x, v, a, g_n, F_n), h, t + h, tangent)
        guess = x + h * v + 0.5 * h * h * a
        guess[problem.fixed] = x[problem.fixed]
        y, ok, residuals = newton(problem, guess, eq, tolerance=tolerance, max_iterations=max_iterations)
        record.steps.append(
            {"time": t + h, "dt": h, "iterations": len(residuals) - 1, "residuals": residuals, "converged": ok}
        )
        if progress is not None:
            progress(dict(record.steps[-1]))
        if not ok:
            if not adaptive or h / 2 < min_dt:
                raise SolverError(
                    f"time step failed at t = {t:.6g} with dt = {h:.3g} (Newton residuals "
                    f"{[f'{r:.2e}' for r in residuals[-4:]]}); try a smaller dt, more damping or "
                    "integrator='generalized-alpha'"
                )
            h /= 2
            continue
        a_new, v_new = eq.kinematics(y)
        a_new[problem.fixed] = 0.0
        v_new[problem.fixed] = 0.0
        _, g, _ = shell.assemble(y, kind=None)
        F, _, _ = problem.load_terms(y, t + h, velocity=v_new)
        dxs = y - x
        energies["external_work"] += 0.5 * float((F_n + F) @ dxs)
        energies["dissipated"] += 0.5 * float(dxs @ (C @ (v + v_new)))
        x, v, a, t = y, v_new, a_new, t + h
        problem.commit(x)
        if adaptive and record.steps[-1]["iterations"] <= 4:
            h = min(dt_max, 1.5 * h)
        if t >= next_out - eps or t >= t_end - eps:
            energies["kinetic"] = 0.5 * float(v @ (M @ v))
            energies["elastic"] = shell.energy(x)
            energies["balance"] = (
                energies["kinetic"] + energies["elastic"] - energies["external_work"] + energies["dissipated"]
            )
            record.seconds = _time.perf_counter() - start
            yield _state(shell, x, v, a, t, energies, record)
            next_out += every
    record.converged = True


def _state(shell, x, v, a, t, energies, record):
    state = State.of(shell, x, t=t, velocity=v, record=record)
    state.acceleration = a.copy()
    state.energies = dict(energies)
    return state


def _solve_mass(problem, M, rhs):
    import scipy.sparse.linalg as spla

    free = problem.free
    Mff = M.tocsr()[free][:, free].tocsc()
    if Mff.shape[0] == 0:
        return np.zeros(0)
    return spla.splu(Mff).solve(rhs[free])
