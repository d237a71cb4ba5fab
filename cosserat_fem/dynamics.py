"""Time integration: Newmark (average acceleration), generalized-alpha, and the backward
differences implicit Euler and BDF2 (:mod:`cosserat_fem.bdf`, in the same affine form), with Newton
at every step, adaptive steps and energy bookkeeping.

The discrete equations of motion are M a + C v + dE/dq = F(q, v, t) (MODEL.md, eq. 31). With the
Newmark relations a(x) = (x - x^) / (beta dt^2) and v(x) = v^ + gamma dt a(x), where
x^ = x_n + dt v_n + dt^2 (1/2 - beta) a_n and v^ = v_n + dt (1 - gamma) a_n, generalized-alpha
(Chung & Hulbert 1993) solves for x = x_{n+1}

    (1 - am) M a(x) + am M a_n + C [(1 - af) v(x) + af v_n] + (1 - af) [g(x) - F(x)] + af [g_n - F_n] = 0,

which is the gradient of an incremental potential when the loads are conservative, so the same
Newton solver as the statics (line search, Levenberg shifts) applies. Non-conservative loads (a
fluid stream) are held at their force along each line search
(:class:`~cosserat_fem.static.LineMerit`), so that the search still measures the potential of the
rest rather than |R|^2, on which the stiff membrane crawled (issue 15's curtain). Newmark is am = af = 0.
The damping matrix is taken at the start of each step (the paper's area rule makes it depend on
the state).
"""

from __future__ import annotations

import numbers
import time as _time
from dataclasses import dataclass, field

import numpy as np

from .bdf import BDF2, ImplicitEuler
from .energycheck import energy_floor
from .errors import CosseratError, SolverError
from .linalg import add_on_pattern, combine, compact
from .predictor import Predictor
from .progress import as_progress
from .state import SolveRecord, State, start_of_run
from .static import _TANGENTS, FrozenTangent, LineMerit, newton

__all__ = ["Newmark", "GeneralizedAlpha", "simulate", "INTEGRATORS", "IntegratorState"]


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

    def step(self, x, v, a, h, previous=None):
        """The scheme of one step (a one-step rule: itself; see :mod:`cosserat_fem.bdf`)."""
        return self

    def hats(self, x, v, a, dt):
        """(x^, v^): the parts of the new position and velocity known at the step's start."""
        b, gm = self.beta, self.gamma
        return x + dt * v + dt * dt * (0.5 - b) * a, v + dt * (1 - gm) * a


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


INTEGRATORS = {
    "newmark": Newmark,
    "generalized-alpha": GeneralizedAlpha,
    "implicit-euler": ImplicitEuler,
    "bdf2": BDF2,
}


def _scheme(integrator, rho_inf):
    return GeneralizedAlpha(rho_inf) if integrator == "generalized-alpha" else INTEGRATORS[integrator]()


@dataclass
class IntegratorState:
    """Everything :func:`simulate` needs to continue a run exactly where it was (a checkpoint).

    x, v, a: dofs, their velocity and acceleration, (dof_count,); t: time [T]; h: the current
    (adaptive) step [T]; next_out: the next output time [T]; g, F: internal and external force at
    x, (dof_count,); energies: kinetic, elastic, external_work, dissipated, balance [energy];
    reservoir: the energy scale of the blow-up test [energy]; steps, iterations: accepted steps
    and Newton iterations so far; loads: the state loads keep (:meth:`Problem.load_states`);
    history, predictor: the earlier accepted states and the predictor in use
    (:class:`~cosserat_fem.predictor.Predictor`); previous: () or (h [T], x, v) of the accepted
    step before this state, for the multistep BDF2 (:mod:`cosserat_fem.bdf`).
    """

    x: np.ndarray
    v: np.ndarray
    a: np.ndarray
    t: float
    h: float
    next_out: float
    g: np.ndarray
    F: np.ndarray
    energies: dict
    reservoir: float = 0.0
    steps: int = 0
    iterations: int = 0
    loads: dict = field(default_factory=dict)
    history: tuple = ()
    predictor: str = "newmark"
    previous: tuple = ()


class DynamicEquations:
    """One implicit step's residual, merit and tangent (the :func:`newton` interface)."""

    def __init__(self, problem, scheme, M, C, start, dt, t_new, tangent, *, hold_free=False):
        self.p = problem
        self.hold_free = hold_free  # the merit of non-conservative steps: a LineMerit, else none (|R|^2)
        self.s = scheme
        self.M, self.C = M, C  # on the tangent's pattern, for the tangent's sum
        self.Mv, self.Cv = Mv, Cv = compact(M), compact(C)  # for the products: a third of the entries
        self.dt, self.t = dt, t_new
        self.tangent = tangent
        x, v, a, g_n, F_n = start
        self.x_hat, self.v_hat = scheme.hats(x, v, a, dt)
        am, af = scheme.alpha_m, scheme.alpha_f
        # the part of the residual that does not depend on x
        self.const = am * (Mv @ a) + Cv @ ((1 - af) * self.v_hat + af * v) + af * (g_n - F_n)
        self.a_n = a
        self.last = None  # (dofs, E, g, F) of the last evaluation, reused for the accepted state

    def kinematics(self, x):
        a = (x - self.x_hat) / (self.s.beta * self.dt**2)
        return a, self.v_hat + self.s.gamma * self.dt * a

    def evaluate(self, dofs, with_tangent=True):
        s, dt = self.s, self.dt
        am, af = s.alpha_m, s.alpha_f
        a, v = self.kinematics(dofs)
        E, g, K = self.p.shell.assemble(dofs, kind=self.tangent if with_tangent else None)
        F, KL, V, CL, F_free = self.p.load_terms(
            dofs, self.t, velocity=v, with_damping=True, tangent=with_tangent, split=True
        )
        friction = 0.0
        contact = self.p.contact_terms(dofs, self.t, dt, with_tangent)
        if contact is not None:  # the barrier is stored energy; the lagged friction only a potential of the step
            E, friction, g = E + contact[0], contact[1], g + contact[2]
            K = add_on_pattern(K, contact[3]) if with_tangent else K  # the tangent's pattern kept
        self.last = (dofs, float(E), g, F)
        dx = dofs - self.x_hat
        Ma = self.Mv @ dx / (s.beta * dt * dt)
        Cdx = self.Cv @ dx
        R = (1 - am) * Ma + self.const + (1 - af) * s.gamma / (s.beta * dt) * Cdx + (1 - af) * (g - F)
        R[self.p.fixed] = 0.0
        merit = None
        if V is not None and (F_free is None or self.hold_free):  # the potential of all but the non-conservative loads
            merit = (
                0.5 * (1 - am) * float(dx @ Ma)
                + float(self.const @ dofs)
                + 0.5 * (1 - af) * s.gamma / (s.beta * dt) * float(dx @ Cdx)
                + (1 - af) * (E + friction + V)
            )
            if F_free is not None:  # those (a fluid stream) held at their force here along a line search
                merit = LineMerit(merit, (1 - af) * F_free)
        scale = max(np.abs(Ma).max(), np.abs(F).max(), np.abs(g).max())
        if not with_tangent:
            return R, None, merit, scale
        ceff = s.gamma / (s.beta * dt)
        T = combine(
            [
                ((1 - af), K),
                ((1 - am) / (s.beta * dt * dt), self.M),
                ((1 - af) * ceff, self.C),
                ((1 - af), KL),
                ((1 - af) * ceff, CL),
            ]
        )
        return R, T, merit, scale

    def merit(self, dofs):
        R, _, merit, _ = self.evaluate(dofs, with_tangent=False)
        return R, merit

    def max_step(self, dofs, dx):
        """The contact's step bound at the step's end time (1 without contact)."""
        return self.p.max_step(dofs, dx, self.t)

    def start(self, dofs):
        """A clear start for Newton (the predictor itself without contact)."""
        return self.p.admissible(dofs, self.t)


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
    reuse_tangent="corotated",
    adaptive=True,
    min_dt=None,
    energy_tolerance=0.1,
    resume=None,
    on_step=None,
    progress=None,
    line_search="held",
):
    """Integrate the motion from t = 0 (or the initial state's t) to t_end, yielding States.

    dt: the time step [T] (the largest one when adaptive); every: output interval [T] (default
    dt): the steps land exactly on the output times, and a State is yielded at the start and at
    every output time; integrator: "newmark" (average acceleration: second order, no numerical
    dissipation), "generalized-alpha" (with rho_inf: second order, damps the high frequencies),
    "implicit-euler" (first order, strongly dissipative) or "bdf2" (second order, L-stable;
    :mod:`cosserat_fem.bdf` gives the dissipation of each);
    initial: State or dof vector (default the rest state); velocity: initial dof velocity;
    lumped_mass: HRZ-lumped mass matrix (the loads stay consistent, so a uniform load drives
    the slope dofs of boundary nodes, whose lumped masses are small: a 9 x 9 sheet falling freely
    under gravity bends by 1.2e-2 of its size in one time unit (dt 0.1), where the consistent mass
    keeps it flat to 4e-12; faster steps, less accurate); damping_rule: "paper" (eq. 35) or "constant".
    Each State carries ``energies``: kinetic, elastic, external_work, dissipated and balance
    (kinetic + elastic - external_work + dissipated, constant for an exact integration), and
    ``checkpoint``, an :class:`IntegratorState` to continue from.

    reuse_tangent: modified Newton (:class:`~cosserat_fem.static.FrozenTangent`): a factorised
    tangent is kept across iterations and steps while it shrinks the residual tenfold per
    iteration, and rebuilt otherwise. "corotated" (the default; True is the same) turns the kept
    factorisation with each node's rotation since it was made (:mod:`cosserat_fem.corotation`),
    so that a swinging, folding cloth keeps it for several steps; "plain" uses it as it was;
    False makes a new tangent at every iteration. The steps converge to the same tolerance in
    every case.

    A step fails when Newton does not converge, when anything turns NaN or infinite (forces,
    loads, the solution), or when it creates energy: kinetic + elastic grows by more than the
    work done on the body minus the dissipated energy, by more than ``energy_tolerance`` times
    the energy scale of the run. A failed step is halved (when ``adaptive``, down to ``min_dt``,
    default dt / 4096, i.e. at most 12 cut-backs in a row); after that
    :class:`~cosserat_fem.errors.SolverError` says where and what to try, and carries the last
    good State as ``error.state``.

    resume: an :class:`IntegratorState` (``state.checkpoint`` of an earlier run) to continue
    from, exactly (no initial State is yielded then). on_step: callable receiving an
    :class:`IntegratorState` after every accepted step that is not an output step (those are
    yielded); it returns True when it kept it as a checkpoint. Its arrays are the
    integrator's own (never modified in place). At every checkpoint (output or kept) the linear
    solver's analysis is redone, so that a run resumed there gives bit for bit what the
    uninterrupted run gives (PARDISO's analysis depends on the first matrix it sees).
    progress: a callable receiving a dict per attempted step (``time``, ``dt``, ``iterations``,
    ``converged``, ...), or True for a :class:`~cosserat_fem.progress.Progress` display on
    stderr; silent by default. line_search: what Newton's line search measures where loads are
    not conservative (a fluid stream): "held" (the default since 2026-12-18: the incremental
    potential with those loads held at their force along each line,
    :class:`~cosserat_fem.static.LineMerit`) or "residual" (|R|^2). Held, a stiff membrane in a
    stream takes full Newton steps that lower the energy and raise the residual (measured in
    docs/performance.md: fewer steps cut back, 1.1 to 1.5 x faster).
    """
    settings = dict(locals())  # as given: checked here, when the run is asked for, then run by _simulate
    t_end = _positive("t_end", t_end)
    dt_max = _positive("dt", dt)
    every = dt_max if every is None else _positive("every", every)
    native = getattr(problem.shell, "native_integrators", {})
    if integrator not in INTEGRATORS and integrator not in native:
        allowed = sorted(INTEGRATORS) + sorted(native)
        raise SolverError(f"integrator must be one of {allowed}, got {integrator!r}")
    if integrator in native and resume is not None:
        raise SolverError(f"integrator {integrator!r} cannot resume from a checkpoint; use 'newmark'")
    if tangent not in _TANGENTS:
        raise SolverError(f"tangent must be one of {_TANGENTS}, got {tangent!r}")
    if damping_rule not in ("paper", "constant"):
        raise SolverError(f"damping_rule must be 'paper' or 'constant', got {damping_rule!r}")
    _positive("tolerance", tolerance)
    if not isinstance(max_iterations, numbers.Integral) or isinstance(max_iterations, bool) or max_iterations < 1:
        raise SolverError(f"max_iterations must be a whole number >= 1, got {max_iterations!r}")
    if not isinstance(energy_tolerance, numbers.Real) or not energy_tolerance > 0:
        raise SolverError(f"energy_tolerance must be a number > 0, got {energy_tolerance!r}")
    if min_dt is not None:
        _positive("min_dt", min_dt)
    if reuse_tangent not in (True, False, None, "corotated", "plain"):
        raise SolverError(f"reuse_tangent must be 'corotated', 'plain' or False, got {reuse_tangent!r}")
    if line_search not in ("residual", "held"):
        raise SolverError(f"line_search must be 'residual' or 'held', got {line_search!r}")
    bar, owned = as_progress(progress, t_end)
    settings.update(t_end=t_end, dt=dt_max, every=every, native=native, progress=bar)
    return _closing(_simulate(**settings), bar) if owned else _simulate(**settings)


def _closing(states, bar):
    """The states of ``states``, and ``bar`` closed when they end (or the caller stops)."""
    try:
        yield from states
    finally:
        bar.close()


def _simulate(
    *,
    problem,
    t_end,
    dt,
    every,
    native,
    integrator,
    rho_inf,
    initial,
    velocity,
    lumped_mass,
    damping_rule,
    tangent,
    tolerance,
    max_iterations,
    reuse_tangent,
    adaptive,
    min_dt,
    energy_tolerance,
    resume,
    on_step,
    progress,
    line_search,
):
    """The generator of :func:`simulate`, its arguments checked."""
    dt_max = dt
    if integrator in native:
        # a discretisation's own scheme (the paper's semi-implicit step for finite differences)
        yield from native[integrator](
            problem,
            t_end,
            dt_max,
            every=every,
            initial=initial,
            velocity=velocity,
            damping_rule=damping_rule,
            progress=progress,
        )
        return
    scheme = _scheme(integrator, rho_inf)
    shell = problem.shell
    min_dt = dt_max * 2.0**-12 if min_dt is None else float(min_dt)
    M = shell.mass_matrix(lumped=lumped_mass)
    if resume is None:
        start_state = _initial(problem, M, initial, velocity, damping_rule)
    else:
        start_state = _resumed(problem, resume)
    x, v, a, t = start_state.x, start_state.v, start_state.a, start_state.t
    g, F, energies = start_state.g, start_state.F, dict(start_state.energies)
    reservoir = start_state.reservoir
    record = SolveRecord()
    counts = {"steps": start_state.steps, "iterations": start_state.iterations}
    start = _time.perf_counter()
    h = min(start_state.h, dt_max) if resume is not None else min(dt_max, every)  # dt may be changed on resume
    next_out = start_state.next_out if resume is not None else t + every
    floor = energy_floor(shell, t_end)  # energy below this is round-off

    predictor = Predictor(start_state.history, start_state.predictor)
    previous = tuple(getattr(start_state, "previous", ())) or None  # (h, x, v) of the step before, for BDF2

    def snapshot():
        return IntegratorState(
            x,
            v,
            a,
            t,
            h,
            next_out,
            g,
            F,
            dict(energies),
            reservoir,
            loads=problem.load_states(),
            history=predictor.history,
            predictor=predictor.kind,
            previous=previous or (),
            **counts,
        )

    if resume is None:
        state = _state(shell, x, v, a, t, energies, record)
        state.checkpoint = snapshot()
        yield state
    eps = 1e-12 * max(t_end, 1.0)
    cuts = 0
    frozen = FrozenTangent(corotate=reuse_tangent != "plain") if reuse_tangent else None
    while t < t_end - eps:
        nominal = h  # without adaptive steps, a step shortened to land on an output is not kept
        h = min(h, next_out - t, t_end - t)
        C = shell.damping_matrix(x, rule=damping_rule)
        generation = problem.linear_solver.generation
        guess = predictor.guess(x, v, a, t, h)
        attempt = dict(tangent=tangent, tolerance=tolerance, max_iterations=max_iterations, frozen=frozen)
        attempt["hold_free"] = line_search == "held"
        rule = scheme.step(x, v, a, h, previous)  # this step's scheme (BDF2 depends on the step before)
        step = _attempt(problem, rule, M, C, (x, v, a, g, F), t, h, guess=guess, **attempt)
        fallback = None if step["ok"] else predictor.fallback()
        if fallback is not None:  # Newton failed from the extrapolation: Newmark's guess before a cut-back
            spent = step["iterations"]
            step = _attempt(problem, rule, M, C, (x, v, a, g, F), t, h, guess=fallback, **attempt)
            step["iterations"] += spent
        entry = {
            "time": t + h,
            "dt": h,
            "iterations": step["iterations"],
            "factorisations": problem.linear_solver.generation - generation,
            "residuals": step["residuals"],
            "converged": step["ok"],
        }
        if step["ok"]:
            created, scale = _energy_created(energies, step, reservoir)
            if created > energy_tolerance * scale + floor:
                entry["converged"] = step["ok"] = False
                step["reason"] = (
                    f"energy blow-up: the step created {created:.3g} of energy from nothing "
                    f"(more than energy_tolerance = {energy_tolerance:g} x the run's energy {scale:.3g})"
                )
        if not step["ok"]:
            entry["rejected"] = step["reason"]
        record.steps.append(entry)
        counts["iterations"] += entry["iterations"]
        if progress is not None:
            progress(dict(entry))
        if not step["ok"]:
            if not adaptive or h / 2 < min_dt:
                error = SolverError(
                    f"time step failed at t = {t:.6g} (step {counts['steps'] + 1}) with dt = {h:.3g} after "
                    f"{cuts} cut-back(s): {step['reason']}; last Newton residuals "
                    f"{[f'{r:.2e}' for r in step['residuals'][-4:]]}. The last good state is at t = {t:.6g}. "
                    "Try a smaller dt, more damping (body.damping), or the dissipative integrator "
                    "'generalized-alpha' with rho_inf < 1"
                )
                error.state = _state(shell, x, v, a, t, energies, record)
                error.state.checkpoint = snapshot()
                raise error
            h /= 2
            cuts += 1
            if frozen is not None:
                frozen.drop()
            continue
        cuts = 0
        energies, reservoir = step["energies"], max(reservoir, step["reservoir"])
        predictor.accept(t, x, step["x"], shell.dof_scale)
        previous = (h, x, v)
        x, v, a, t, g, F = step["x"], step["v"], step["a"], t + h, step["g"], step["F"]
        problem.commit(x, t)
        counts["steps"] += 1
        # an easy step: few iterations, or (modified Newton) at most one tangent and few more
        easy = entry["iterations"] <= 4 or (
            frozen is not None and entry["factorisations"] <= 1 and entry["iterations"] <= 8
        )
        if adaptive and easy:
            h = min(dt_max, 1.5 * h)
        elif not adaptive:
            h = nominal
        out = t >= next_out - eps or t >= t_end - eps
        if out:
            next_out += every
        if on_step is not None and not out and on_step(snapshot()):
            problem.linear_solver.reset_analysis()  # a checkpoint: resuming here must repeat what follows
        if out:
            record.seconds = _time.perf_counter() - start
            state = _state(shell, x, v, a, t, energies, record)
            state.checkpoint = snapshot()
            problem.linear_solver.reset_analysis()
            yield state
    record.converged = True


def _initial(problem, M, initial, velocity, damping_rule):
    """The start of a run: dofs, velocity, consistent acceleration, forces and energies."""
    shell = problem.shell
    x, v, t = start_of_run(shell, problem.fixed, initial, velocity)
    C = shell.damping_matrix(x, rule=damping_rule)
    E, g, _ = shell.assemble(x, kind=None)
    contact = problem.start_contact(x, t, v)  # refuses an overlap; the barrier's energy and force
    if contact is not None:
        E, g = E + contact[0], g + contact[1]
    F, _, _ = problem.load_terms(x, t, velocity=v)
    # consistent initial acceleration: M a0 = F - g - C v
    rhs = F - g - C @ v
    a = np.zeros_like(x)
    a[problem.free] = _solve_mass(problem, M, rhs)
    if not (np.all(np.isfinite(a)) and np.isfinite(E)):
        raise SolverError(
            "the initial state gives non-finite forces or accelerations; check the loads and the initial shape"
        )
    kinetic = 0.5 * float(v @ (M @ v))
    energies = {"kinetic": kinetic, "elastic": float(E), "external_work": 0.0, "dissipated": 0.0}
    energies["balance"] = energies["kinetic"] + energies["elastic"]
    return IntegratorState(x, v, a, t, 0.0, 0.0, g, F, energies, abs(kinetic) + abs(float(E)))


def _resumed(problem, checkpoint):
    """Check a checkpoint against the problem and restore the loads' state."""
    n = problem.shell.dof_count
    for name in ("x", "v", "a", "g", "F"):
        value = np.asarray(getattr(checkpoint, name), dtype=float)
        if value.shape != (n,) or not np.all(np.isfinite(value)):
            raise SolverError(
                f"checkpoint field {name!r} has shape {value.shape} or non-finite values; the shell has {n} dofs"
            )
    for i, (th, xh) in enumerate(getattr(checkpoint, "history", ())):
        xh = np.asarray(xh, dtype=float)
        if xh.shape != (n,) or not (np.all(np.isfinite(xh)) and np.isfinite(th)):
            raise SolverError(
                f"checkpoint history entry {i} has shape {xh.shape} or non-finite values; the shell has {n} dofs"
            )
    previous = tuple(getattr(checkpoint, "previous", ()))
    if previous:
        h_prev, *vectors = previous
        shapes = [np.shape(q) for q in vectors]
        if (
            len(vectors) != 2
            or shapes != [(n,), (n,)]
            or not (h_prev > 0 and all(np.all(np.isfinite(q)) for q in vectors))
        ):
            raise SolverError(
                f"checkpoint field 'previous' (the step before, for BDF2) has shapes {shapes} or a step "
                f"{h_prev!r}; expected a step > 0 and two vectors of the shell's {n} dofs"
            )
    problem.restore_load_states(checkpoint.loads)
    problem.start_contact(checkpoint.x, checkpoint.t)
    return checkpoint


def _attempt(
    problem, scheme, M, C, start, t, h, tangent, tolerance, max_iterations, frozen=None, guess=None, hold_free=False
):
    """One implicit step from ``start`` = (x, v, a, g, F) at t with step h, Newton starting from
    ``guess`` (default Newmark's predictor, the acceleration held): a dict with ``ok``,
    ``reason``, ``iterations``, ``residuals`` and, on success, the new x, v, a, g, F and energies.
    Anything non-finite, and any error a load or the assembly raises, is a failed step."""
    x, v, a, g_n, F_n = start
    out = {"ok": False, "reason": "", "iterations": 0, "residuals": []}
    try:
        with np.errstate(all="ignore"):
            eq = DynamicEquations(problem, scheme, M, C, start, h, t + h, tangent, hold_free=hold_free)
            guess = (x + h * v + 0.5 * h * h * a) if guess is None else np.array(guess, dtype=float)
            guess[problem.fixed] = x[problem.fixed]
            y, ok, residuals = newton(
                problem,
                guess,
                eq,
                tolerance=tolerance,
                max_iterations=max_iterations,
                frozen=frozen,
                key=(h, scheme.beta, scheme.gamma),  # the tangent's mass and damping weights
            )
            out.update(iterations=max(len(residuals) - 1, 0), residuals=residuals)
            if not ok:
                finite = bool(residuals) and np.isfinite(residuals[-1])
                out["reason"] = "Newton did not converge" if finite else "the residual became NaN or infinite"
                return out
            a_new, v_new = eq.kinematics(y)
            a_new[problem.fixed] = 0.0
            v_new[problem.fixed] = 0.0
            last = eq.last  # newton returns the point it evaluated last: its forces are known
            if last is not None and (last[0] is y or np.array_equal(last[0], y)):
                E, g, F = last[1:]
            else:
                eq.merit(y)  # fills eq.last (forces and energy, contact included) at y
                E, g, F = eq.last[1:]
            kinetic = 0.5 * float(v_new @ (eq.Mv @ v_new))
            dxs = y - x
            work = 0.5 * float((F_n + F) @ dxs)
            dissipated = 0.5 * float(dxs @ (eq.Cv @ (v + v_new)))
            dissipated += problem.contact_dissipation(y, t + h)  # friction's work over the step (0 without contact)
    except (CosseratError, ArithmeticError, np.linalg.LinAlgError) as exc:
        out["reason"] = f"{type(exc).__name__}: {exc}"
        return out
    values = (y, v_new, a_new, g, F)
    if not (all(np.all(np.isfinite(q)) for q in values) and np.isfinite([E, kinetic, work, dissipated]).all()):
        out["reason"] = "the new state, its forces or its energy became NaN or infinite"
        return out
    out.update(
        ok=True, x=y, v=v_new, a=a_new, g=g, F=F, kinetic=kinetic, elastic=float(E), work=work, dissipated=dissipated
    )
    return out


def _energy_created(energies, step, reservoir):
    """(energy the step created, energy scale) from the bookkeeping; fills step["energies"] and
    step["reservoir"] (the scale after the step)."""
    e = dict(energies)
    before = e["kinetic"] + e["elastic"]
    after = step["kinetic"] + step["elastic"]
    e["external_work"] += step["work"]
    e["dissipated"] += step["dissipated"]
    e["kinetic"], e["elastic"] = step["kinetic"], step["elastic"]
    e["balance"] = after - e["external_work"] + e["dissipated"]
    step["energies"] = e
    step["reservoir"] = max(reservoir, abs(after), abs(e["external_work"]) + abs(e["dissipated"]))
    created = (after - before) - step["work"] + step["dissipated"]
    return created, max(step["reservoir"], abs(before))


def _state(shell, x, v, a, t, energies, record):
    state = State.of(shell, x, t=t, velocity=v, record=record)
    state.acceleration = a.copy()
    state.energies = dict(energies)
    return state


def _solve_mass(problem, M, rhs):
    """M_ff a_f = rhs_f on the free dofs, with the problem's sparse solver (M is symmetric
    positive definite: a Cholesky). SciPy's SuperLU took minutes here on 101 x 101 nodes (216 s
    of a 280 s profile of three steps, 2026-12-17); the solver's analysis is reset afterwards,
    so that the first tangent gets its own, as it did."""
    if problem.free.size == 0:
        return np.zeros(0)
    a, _ = problem.reduced_solve(M, rhs, symmetric=True)
    problem.linear_solver.reset_analysis()
    return a[problem.free]
