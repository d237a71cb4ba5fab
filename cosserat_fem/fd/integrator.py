"""The paper's time stepping as a native integrator of :class:`~cosserat_fem.fd.FDShell`.

:func:`simulate_semi_implicit` is what ``problem.simulate(..., integrator="semi-implicit")``
runs for a finite-difference shell (``FDShell.native_integrators``; the dispatch is in
:func:`cosserat_fem.dynamics.simulate`). Every step is one :func:`semi_implicit_step` (eq. 34):
K(r) from the step's starting state, the coupling force l lagged one step, the previous normals
kept where B = 0, the external force explicit (problem.load_terms at the starting positions and
velocities, at the step's end time), the lumped mass and the lumped damping of the chosen rule
taken at the start of the step. Fixed time step (the scheme has no error estimate); the steps
are shortened only to land on the output times.
"""

from __future__ import annotations

import time as _time

from ..errors import SolverError
from ..state import SolveRecord, State, start_of_run
from .semi_implicit import semi_implicit_step

__all__ = ["simulate_semi_implicit"]


def simulate_semi_implicit(
    problem, t_end, dt, *, every, initial=None, velocity=None, damping_rule="paper", progress=None
):
    """Yield States at t0 and at every output time up to t_end (see module docstring).

    t_end, dt, every [time]; initial: State or dof vector (default the rest state);
    velocity: initial dof velocity (N,) [length/time]; damping_rule: "paper" or "constant".
    Each State carries ``energies`` (kinetic, elastic, external_work, dissipated, balance
    [energy]): the external work as sum F . dx with the step's explicit force, the
    dissipated energy as sum dx . C v' (backward Euler); the scheme is first order and
    dissipative, so the balance drifts at O(dt).
    """
    shell = problem.shell
    fixed = problem.fixed
    x, v, t = start_of_run(shell, fixed, initial, velocity)
    m = shell.lumped_mass()
    energies = {
        "kinetic": 0.5 * float(v @ (m * v)),
        "elastic": shell.energy(x),
        "external_work": 0.0,
        "dissipated": 0.0,
    }
    energies["balance"] = energies["kinetic"] + energies["elastic"]
    record = SolveRecord()
    start = _time.perf_counter()
    yield _state(shell, x, v, t, energies, record)
    l_prev, normals = None, None
    next_out = t + every
    eps = 1e-12 * max(t_end, 1.0)
    while t < t_end - eps:
        h = min(dt, next_out - t, t_end - t)
        c = shell.lumped_damping(x, rule=damping_rule)
        F, _, _ = problem.load_terms(x, t + h, velocity=v)
        try:
            x_new, v_new, l_prev, normals = semi_implicit_step(
                shell,
                x,
                v,
                h,
                F,
                mass_lumped=m,
                damping_lumped=c,
                l_prev=l_prev,
                fixed=fixed,
                previous_normals=normals,
                solve=lambda A, r: problem.reduced_solve(A, r)[0],
            )
        except SolverError as exc:
            raise SolverError(f"semi-implicit step failed at t = {t:.6g} with dt = {h:.3g}: {exc}") from exc
        v_new[fixed] = 0.0
        dx = x_new - x
        energies["external_work"] += float(F @ dx)
        energies["dissipated"] += float(dx @ (c * v_new))
        x, v, t = x_new, v_new, t + h
        problem.commit(x)
        step = {"time": t, "dt": h, "iterations": 1, "residuals": [], "converged": True}
        record.steps.append(step)
        if progress is not None:
            progress(dict(step))
        if t >= next_out - eps or t >= t_end - eps:
            energies["kinetic"] = 0.5 * float(v @ (m * v))
            energies["elastic"] = shell.energy(x)
            energies["balance"] = (
                energies["kinetic"] + energies["elastic"] - energies["external_work"] + energies["dissipated"]
            )
            record.seconds = _time.perf_counter() - start
            yield _state(shell, x, v, t, energies, record)
            next_out += every
    record.converged = True


def _state(shell, x, v, t, energies, record):
    state = State.of(shell, x, t=t, velocity=v, record=record)
    state.energies = dict(energies)
    return state
