"""Finite-difference reference of the paper's scheme (section 5; Terzopoulos et al. 1987).

An independent check of the finite-element code: it never imports :mod:`cosserat_fem.fem`,
:mod:`cosserat_fem.strain` or :mod:`cosserat_fem.geometry`'s ``surface_geometry``.

The unknowns are the node positions of a uniform grid, the director is the unit normal, and the
energy is the sum over nodes of the energy density W (eq. 29-30) times the nodal rest area.
:class:`FDShell` implements the discretisation protocol (``docs/discretization-protocol.md``), so
``Problem(FDShell(...), constraints=..., loads=...)`` works unchanged. Variants:

``"paper"``
    As the paper implemented it: metric from forward differences, B_11 and B_22 from central
    second differences, B_12 from the forward mixed difference, n from the forward tangents; a
    difference that needs a node outside the grid is dropped (zero). So r_1 vanishes on the
    border k = n1 - 1 and r_2 on l = n2 - 1 (the normal is undefined there and the bending terms
    dropped), and r_11 / r_22 vanish on all borders: the ill-defined borders of the paper's
    Figure 7. Force: the paper's t + l = K(r) r - t0 + l (:mod:`cosserat_fem.fd.rigidity`), not
    the exact gradient of the discrete energy.
``"one-sided"``
    Well-defined borders: central differences inside, second-order one-sided stencils on all
    four sides (a square sheet keeps its 4-fold symmetry); otherwise as "paper".
``"conservative"``
    The stencils of "one-sided", with the exact gradient and exact sparse Hessian of the discrete
    energy (kinds "exact", "gauss-newton", "projected"), so ``Problem.solve_static`` applies.
    Caveat of collocated central differences: in-plane odd-even (zig-zag) displacements change
    neither the central first differences nor B, so they are held only by the borders and the
    supports (soft, not singular, modes).

:func:`semi_implicit_step` is one step of eq. 34 (K(r) from the current state, l lagged);
``problem.simulate(..., integrator="semi-implicit")`` runs it step after step
(:func:`simulate_semi_implicit`, ``FDShell.native_integrators``).
"""

from .integrator import simulate_semi_implicit
from .rigidity import PaperTerms
from .semi_implicit import StepResult, semi_implicit_step
from .shell import VARIANTS, FDShell
from .stencils import DifferenceOperators, difference_operators

__all__ = [
    "DifferenceOperators",
    "FDShell",
    "PaperTerms",
    "StepResult",
    "VARIANTS",
    "difference_operators",
    "semi_implicit_step",
    "simulate_semi_implicit",
]
