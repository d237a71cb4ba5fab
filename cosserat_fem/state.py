"""The changing part of a simulation: a state, and the record of how it was obtained."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from .errors import MeshError, SolverError

__all__ = ["State", "SolveRecord", "start_of_run", "dof_vector"]


@dataclass
class SolveRecord:
    """How a solve went. steps: one dict per attempted step with its ``iterations``,
    ``residuals`` (max-norm of the free residual after each iteration [F]) and ``converged``, and
    ``load_factor`` for a load step of a static solve (``relaxation_tau`` in its relaxation) or
    ``time`` and ``dt`` for a time step; seconds: wall time [s]."""

    steps: list = field(default_factory=list)
    seconds: float = 0.0
    converged: bool = False

    @property
    def iterations(self):
        """Newton iterations of all attempts, rejected ones included."""
        return sum(s["iterations"] for s in self.steps)

    @property
    def accepted_steps(self):
        return sum(1 for s in self.steps if s["converged"])

    def summary(self):
        kind = "time" if any("dt" in s for s in self.steps) else "load"
        return (
            f"{'converged' if self.converged else 'failed'}: {self.accepted_steps} {kind} steps "
            f"({len(self.steps) - self.accepted_steps} cut back), {self.iterations} Newton iterations, "
            f"{self.seconds:.2f} s"
        )


@dataclass
class State:
    """A configuration of the shell.

    dofs: the discretisation's unknowns (for FEM the Hermite coefficients), (dof_count,).
    x: node positions [L], (node_count, 3). t: time [T].
    velocity: time derivative of dofs, (dof_count,) or None; v: node velocities [L/T],
    (node_count, 3) or None. record: a :class:`SolveRecord` or None. acceleration: second time
    derivative of dofs, or None. energies: from a simulation, kinetic, elastic, external_work,
    dissipated and balance [energy], or None. A State yielded by a simulation also carries
    ``checkpoint``, the integrator's state to resume from (see ``Problem.simulate``).
    """

    dofs: np.ndarray
    x: np.ndarray
    t: float = 0.0
    velocity: np.ndarray | None = None
    v: np.ndarray | None = None
    record: SolveRecord | None = None
    acceleration: np.ndarray | None = None
    energies: dict | None = None

    @staticmethod
    def of(shell, dofs, *, t=0.0, velocity=None, record=None):
        dofs = np.asarray(dofs, dtype=float).copy()
        v = None if velocity is None else shell.positions(velocity)
        return State(dofs, shell.positions(dofs), float(t), velocity, v, record)


def start_of_run(shell, fixed, initial=None, velocity=None):
    """(dofs, velocity, time) a time integrator starts from, checked, with the velocity of the
    fixed dofs zeroed. initial: a State (its velocity is taken unless ``velocity`` is given) or
    a dof vector, default the rest state at t = 0; velocity: dof velocities (N,) [length/time]."""
    if initial is None:
        x, t = shell.rest_dofs.copy(), 0.0
    else:
        x = np.asarray(getattr(initial, "dofs", initial), dtype=float).copy()
        t = float(getattr(initial, "t", 0.0))
        if velocity is None and getattr(initial, "velocity", None) is not None:
            velocity = initial.velocity
    v = np.zeros_like(x) if velocity is None else np.asarray(velocity, dtype=float).copy()
    for name, value in (("initial", x), ("velocity", v)):
        if value.shape != (shell.dof_count,):
            raise SolverError(f"{name} has shape {value.shape}, the shell has {shell.dof_count} dofs")
        if not np.all(np.isfinite(value)):
            raise SolverError(f"{name} has {int(np.sum(~np.isfinite(value)))} non-finite dofs (NaN or inf)")
    v[np.asarray(fixed, dtype=int)] = 0.0
    return x, v, t


def dof_vector(state, dof_count, layout):
    """The dofs of a State, or a dof vector, as floats, shape (dof_count,); a MeshError naming
    ``layout`` (what a node's dofs are) for any other length."""
    x = np.asarray(getattr(state, "dofs", state), dtype=float)
    if x.shape != (dof_count,):
        raise MeshError(
            f"a state of this shell has {dof_count} dofs ({layout}), got an array of shape {x.shape}; "
            "start from shell.rest_dofs or a State of this shell"
        )
    return x
