"""The first iterate of a time step's Newton solve.

Newmark's own predictor takes the acceleration as constant over the step,
x = x_n + h v_n + h^2 a_n / 2. Where the membrane is far stiffer than the bending (real fabrics),
the average acceleration rule leaves the stiff membrane modes undamped, and their accelerations
change sign from step to step; extrapolating a_n then misses by as much as the step's whole force
balance (measured on the 21 x 21 SI cloth hung from a corner: a first residual of 1.1, the scale
of the forces themselves). The positions of those modes do not ring, so a polynomial through the
last three accepted positions predicts far better there (first residual 0.07, 18 % fewer Newton
iterations), while on soft sheets, whose accelerations are smooth, Newmark's predictor is the
better one (the paper's tablecloth: 0.12 against 0.4).

:class:`Predictor` makes both and uses the one that predicted the last accepted step better (a
measured error, no model of the stiffness). The converged step does not depend on the first
iterate beyond the solver's tolerance; only the iterations to reach it do.
"""

from __future__ import annotations

import numpy as np

from .errors import SolverError

__all__ = ["Predictor"]

KINDS = ("newmark", "extrapolated")


class Predictor:
    """First iterates for the steps of one run.

    history: the accepted states before the current one, as ((t [T], x (dof_count,)), ...),
    the newest last, at most two; kind: the predictor in use ("newmark" or "extrapolated").
    Both are part of a checkpoint, so that a resumed run predicts what the uninterrupted run did.
    """

    def __init__(self, history=(), kind="newmark"):
        if kind not in KINDS:
            raise SolverError(f"predictor kind must be one of {KINDS}, got {kind!r}")
        self.history = tuple((float(t), np.asarray(x, dtype=float)) for t, x in history)[-2:]
        self.kind = kind
        self._last = None  # (newmark guess, extrapolated guess or None) of the step in progress

    def guess(self, x, v, a, t, h):
        """The first iterate for the step from (x, v, a) at time t to t + h, shape like x."""
        newmark = x + h * v + 0.5 * h * h * a
        extrapolated = None
        if len(self.history) == 2:
            (t0, x0), (t1, x1) = self.history
            extrapolated = _lagrange((t0, t1, t), (x0, x1, x), t + h)
        self._last = (newmark, extrapolated)
        return extrapolated if self.kind == "extrapolated" and extrapolated is not None else newmark

    def fallback(self):
        """Newmark's guess for the step in progress if the extrapolation was used, else None:
        where Newton does not converge from the extrapolated iterate (measured once, the flag in
        its stream at t = 9.7: it stalled at 5e-4 after 15 iterations), the step is tried from
        Newmark's before it is cut back, so that the steps stay those of Newmark's predictor."""
        if self._last is None or self._last[1] is None or self.kind != "extrapolated":
            return None
        self.kind = "newmark"
        return self._last[0]

    def accept(self, t, x, x_new, scale):
        """The step from x at t was accepted with result x_new: keep x in the history and choose
        the predictor that came closer to x_new (max over the dofs of |error| / scale)."""
        if self._last is not None:
            newmark, extrapolated = self._last
            if extrapolated is not None:
                e_n = np.max(np.abs(newmark - x_new) / scale)
                e_x = np.max(np.abs(extrapolated - x_new) / scale)
                self.kind = "extrapolated" if e_x < e_n else "newmark"
        self.history = (self.history + ((float(t), x),))[-2:]
        self._last = None


def _lagrange(ts, xs, t):
    """The quadratic through (ts[i], xs[i]) at t (the steps may differ in length)."""
    (t0, t1, t2), (x0, x1, x2) = ts, xs
    l0 = (t - t1) * (t - t2) / ((t0 - t1) * (t0 - t2))
    l1 = (t - t0) * (t - t2) / ((t1 - t0) * (t1 - t2))
    l2 = (t - t0) * (t - t1) / ((t2 - t0) * (t2 - t1))
    return l0 * x0 + l1 * x1 + l2 * x2
