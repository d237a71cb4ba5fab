"""Secant (L-BFGS) corrections of modified Newton steps.

Modified Newton reuses a factorised tangent K0 from an earlier point: its steps dx = -K0^-1 R
converge only linearly, at the rate by which K0 misses the current tangent. The residuals it
evaluates anyway carry that missing curvature: every accepted step s = x+ - x with residual change
y = R(x+) - R(x) satisfies the secant equation K s ~ y. Limited-memory BFGS (Nocedal 1980; the
two-loop recursion of Nocedal & Wright, *Numerical Optimization*, 2nd ed., algorithm 7.4) folds the
last few pairs into the inverse of K0, so that the step is

    dx = -H R,   H = BFGS update of K0^-1 by the pairs (s_i, y_i),

at the cost of a few vector products and the one substitution with K0 that the plain step costs.
This is the quasi-Newton scheme graphics cloth uses with a fixed Hessian as the initial matrix
(Liu, Bouaziz & Kavan 2017, "Quasi-Newton methods for real-time simulation of hyperelastic
materials"), here with the last exact factorisation as that matrix.

The converged state is not changed by this: the same residual tolerance ends the iterations; only
the number of iterations to reach it does.
"""

from __future__ import annotations

import numpy as np

__all__ = ["SecantPairs"]

#: pairs kept (the memory of L-BFGS); 5 to 10 is the usual range
MEMORY = 6
#: a pair is kept only if y.s > CURVATURE |y| |s|: the update then keeps H positive definite
CURVATURE = 1e-8


class SecantPairs:
    """The last :data:`MEMORY` secant pairs (s, y) of one Newton solve, all vectors on the full
    dof vector (zero on held dofs), shape (dof_count,)."""

    def __init__(self, memory=MEMORY):
        self.memory = int(memory)
        self.pairs = []  # (s, y, 1 / y.s), oldest first

    def clear(self):
        self.pairs.clear()

    def add(self, s, y):
        """Keep the pair if it has positive curvature (y.s > 0, with a margin); True if kept."""
        ys = float(y @ s)
        if not np.isfinite(ys) or ys <= CURVATURE * float(np.linalg.norm(y) * np.linalg.norm(s)):
            return False
        self.pairs.append((s, y, 1.0 / ys))
        if len(self.pairs) > self.memory:
            self.pairs.pop(0)
        return True

    def step(self, R, inverse):
        """dx = -H R, with H the L-BFGS update of ``inverse`` (a callable r -> K0^-1 r) by the
        kept pairs. With no pairs this is the modified Newton step -K0^-1 R."""
        q = np.array(R, dtype=float)
        alphas = []
        for s, y, rho in reversed(self.pairs):
            a = rho * float(s @ q)
            alphas.append(a)
            q -= a * y
        r = inverse(q)
        for (s, y, rho), a in zip(self.pairs, reversed(alphas)):
            b = rho * float(y @ r)
            r += (a - b) * s
        return -r
