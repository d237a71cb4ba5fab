"""The changing part of a simulation: a state, and the record of how it was obtained."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

__all__ = ["State", "SolveRecord"]


@dataclass
class SolveRecord:
    """How a solve went. steps: one dict per attempted load (or time) step with its
    ``load_factor``, ``iterations``, ``residuals`` (max-norm of the free residual after each
    iteration [F]) and ``converged``; seconds: wall time [s]."""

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
        return (
            f"{'converged' if self.converged else 'failed'}: {self.accepted_steps} load steps "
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
    dissipated and balance [energy], or None.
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
