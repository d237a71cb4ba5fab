"""The bicubic Hermite rectangles as :class:`~cosserat_fem.fem.tablekernel.ElementTables`.

The rectangles' own kernel (:mod:`cosserat_fem.fem.kernel`) is tuned for them; this gives the
same element to the element-agnostic :class:`~cosserat_fem.fem.tablekernel.TableKernel`, which
is how a new element enters: it checks that the seam holds (the two kernels agree to round-off,
``tests/test_element_seam.py``) and is a template for the next element.
"""

from __future__ import annotations

import numpy as np

from .hermite import DERIVATIVES, basis_2d
from .tablekernel import ElementTables

__all__ = ["hermite_tables"]


def hermite_tables(shell):
    """:class:`ElementTables` of a :class:`~cosserat_fem.fem.shell.Shell`'s elements at its
    quadrature points (its dof numbering: local function k = 4 node + kind, dof 3 k + c)."""
    s, t, w = shell.quadrature
    hx, hy = shell.element_sizes.T
    kind = np.tile(shell._kind_scale, 4)  # (ne, 16): physical dof -> scaled local coefficient
    values = basis_2d(s, t)[None] * kind[:, :, None]
    T = np.stack([basis_2d(s, t, p, q) for p, q in DERIVATIVES])  # (5, 16, nq)
    inv_h = np.stack([1.0 / (hx**p * hy**q) for p, q in DERIVATIVES], axis=1)  # (ne, 5)
    derivatives = T[None] * inv_h[:, :, None, None] * kind[:, None, :, None]
    weights = (hx * hy)[:, None] * w[None, :]
    return ElementTables(values, derivatives, weights, shell.element_dofs, shell.dof_count)
