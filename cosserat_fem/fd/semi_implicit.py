"""One step of the paper's semi-implicit time discretisation (eq. 34, after Terzopoulos et al.
1987).

Time discretisation: linearly implicit (backward) Euler with the rigidity lagged,

    M (v' - v) / dt + C v' + K(r) r' - t0(r) = F(r, v) - l_prev,    r' = r + dt v',

i.e. one sparse solve of (M / dt^2 + C / dt + K(r)) r' = M (r + dt v) / dt^2 + C r / dt + F + t0 - l_prev.
K(r) and t0 are built from the current (previous-step) state r, the coupling force l is lagged one
more step (the paper uses l of iteration t_{i-1}), and the external force is explicit. It is
unconditionally stable for the frozen K, but the part of the stretch stiffness that lives in the
dependence of K on r (the stress change) is explicit, so dt must resolve the fastest membrane
waves: dt < ~h / c with c = sqrt(2 Q_11 / mu) (Q_11 = 3 eta_11 (G0^11)^2 for the simplified
model; e.g. h = 0.1, eta = 1, mu = 1: dt < ~0.04, observed). The paper: "if the time step is
sufficiently small".

The system matrix M / dt^2 + C / dt + K(r), with K = S^T blockdiag(M_n) S, is symmetric, so the
step is solved with the package's symmetric sparse solver (:class:`~cosserat_fem.linalg.
LinearSolver`: PARDISO's Cholesky, or its LDL^T where compressive stresses make K indefinite,
and a backward-error check) through the problem's reduction to the free dofs
(:meth:`~cosserat_fem.Problem.reduced_solve`), which keeps the analysis of the pattern from
step to step. Measured on 2026-12-16 (folds, 20 x 20 nodes): the solve
took 24 ms per step with SciPy's general (unsymmetric) SuperLU and takes 5 ms with PARDISO (the
factorisation, one substitution and the residual check); the run to t = 4 (400 steps) went from
18.8 to 8.7 s, with positions within 3e-11 of the largest displacement of the SuperLU run.
"""

from __future__ import annotations

import numbers
from typing import NamedTuple

import numpy as np
import scipy.sparse as sp

from ..errors import SolverError
from ..linalg import LinearSolver, shift_diagonal

__all__ = ["semi_implicit_step", "StepResult"]


class StepResult(NamedTuple):
    """x: new dofs (N,) [length]; v: new velocities (N,) [length/time]; l: the coupling force at
    the step's starting state (N,) [force], to pass as ``l_prev`` to the next step; normals: the
    normals used (node_count, 3), to pass as ``previous_normals``."""

    x: np.ndarray
    v: np.ndarray
    l: np.ndarray
    normals: np.ndarray


def _diagonal(name, value, size):
    arr = np.broadcast_to(np.asarray(value, dtype=float), (size,)) if np.ndim(value) == 0 else np.asarray(value, float)
    if arr.shape != (size,) or not np.all(np.isfinite(arr)) or np.any(arr < 0):
        raise SolverError(f"{name} must be a scalar or a ({size},) array of finite values >= 0, got shape {arr.shape}")
    return arr


def _solve_free(free):
    """solve(A, r) for a step on its own: A dx = r on the free dofs (dx = 0 elsewhere) with
    SciPy's SuperLU, which costs nothing to set up (a PARDISO instance made and freed for one
    step costs 0.36 s, measured on 2026-12-16)."""

    def solve(A, r):
        fr = np.flatnonzero(free)
        dx = np.zeros(free.size)
        dx[fr] = LinearSolver("superlu").solve(sp.triu(A[fr][:, fr], format="csr"), r[fr])
        return dx

    return solve


def semi_implicit_step(
    shell, x, v, dt, force, *, mass_lumped, damping_lumped, l_prev=None, fixed=None, previous_normals=None, solve=None
):
    """Advance (x, v) by dt; returns a :class:`StepResult` (x, v, l, normals).

    shell: an :class:`~cosserat_fem.fd.FDShell`; x, v: dofs and velocities (N,); dt > 0 [time];
    force: external force (N,) [force] or a callable (x, v) -> (N,); mass_lumped,
    damping_lumped: diagonals of M [mass] and C [mass/time] (N,) (``shell.lumped_mass()``,
    ``shell.lumped_damping()``); l_prev: coupling force of the previous step (default: l at x, for
    the first step); fixed: dof indices held at their values in x (velocity 0);
    previous_normals: (node_count, 3) normals kept where the surface is flat (paper section 5);
    solve: callable (A, r) -> dx (N,), the solution of A dx = r with dx = 0 on the fixed dofs;
    :func:`~cosserat_fem.fd.integrator.simulate_semi_implicit` passes the problem's
    ``reduced_solve`` (its reduction and the solver's analysis are kept from step to step, the
    fixed dofs are the problem's); default SciPy's SuperLU on the free dofs, for this step alone.
    """
    N = shell.dof_count
    x = np.asarray(x, dtype=float)
    v = np.asarray(v, dtype=float)
    if x.shape != (N,) or v.shape != (N,):
        raise SolverError(f"x and v must have shape ({N},), got {x.shape} and {v.shape}")
    if not isinstance(dt, numbers.Real) or isinstance(dt, bool) or not np.isfinite(dt) or dt <= 0:
        raise SolverError(f"dt must be a finite number > 0, got {dt!r}")
    m = _diagonal("mass_lumped", mass_lumped, N)
    c = _diagonal("damping_lumped", damping_lumped, N)
    F = np.asarray(force(x, v) if callable(force) else force, dtype=float)
    if F.shape != (N,) or not np.all(np.isfinite(F)):
        raise SolverError(f"force must be finite with shape ({N},), got shape {F.shape}")
    K, t0, l_now, normals = shell.paper_terms(x, previous_normals)
    lagged = l_now if l_prev is None else np.asarray(l_prev, dtype=float)
    A = shift_diagonal(K, m / dt**2 + c / dt)  # K's pattern kept, so the analysis is too
    rhs = m * (x + dt * v) / dt**2 + c * x / dt + F + t0 - lagged
    free = np.ones(N, dtype=bool)
    if fixed is not None:
        fixed = np.asarray(fixed, dtype=int).ravel()
        if np.any((fixed < 0) | (fixed >= N)):
            raise SolverError(f"fixed dof indices must lie in 0..{N - 1}")
        free[fixed] = False
    # the increment dx = r' - r solves A dx = rhs - A r with dx = 0 on the fixed dofs
    try:
        dx = (_solve_free(free) if solve is None else solve)(A, rhs - A @ x)
    except SolverError as exc:  # singular, or a solve that misses its backward error
        raise SolverError(f"semi-implicit step: {exc}; add mass or constraints, or reduce dt") from None
    if not np.all(np.isfinite(dx)):
        raise SolverError("semi-implicit step: the linear solve gave non-finite positions; reduce dt")
    x_new = x + dx
    v_new = (x_new - x) / dt
    return StepResult(x_new, v_new, l_now, normals)
