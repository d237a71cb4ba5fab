"""A well-conditioned Bogner-Fox-Schmit element for scikit-fem.

Same dofs as ``skfem.ElementQuadBFS`` (u, u_x, u_y, u_xy at each vertex), but the basis is a
tensor product of 1-D cubic Hermite polynomials in element-local coordinates, so its accuracy does
not degrade on fine grids or offset domains. It works on axis-aligned rectangles only.
"""

from __future__ import annotations

import numpy as np
from skfem.element import Element
from skfem.element.discrete_field import DiscreteField
from skfem.refdom import RefQuad

from ..errors import MeshError
from .hermite import CORNERS, KINDS, hermite_1d

__all__ = ["ElementQuadHermite"]


class ElementQuadHermite(Element):
    """Bicubic Hermite (BFS) element on axis-aligned rectangles, element-local basis."""

    nodal_dofs = 4
    maxdeg = 6
    dofnames = ["u", "u_x", "u_y", "u_xy"]
    doflocs = np.repeat(CORNERS.astype(float), 4, axis=0)
    refdom = RefQuad

    def _rectangles(self, mesh, tind):
        p = mesh.p[:, mesh.t[:, tind]]  # (2, 4, nel)
        lo = p.min(axis=1)
        hi = p.max(axis=1)
        size = hi - lo
        corner = (p - lo[:, None]) / size[:, None]
        if not np.allclose(corner, np.round(corner), atol=1e-9):
            raise MeshError("ElementQuadHermite needs axis-aligned rectangular elements")
        return lo, size, np.round(corner).astype(int)

    def gbasis(self, mapping, X, i, tind=None):
        if tind is None:
            tind = np.arange(mapping.mesh.t.shape[1])
        node, kind = divmod(i, 4)
        lo, size, corner = self._rectangles(mapping.mesh, tind)
        x = mapping.F(X, tind=tind)  # (2, nel, nqp)
        s = (x[0] - lo[0][:, None]) / size[0][:, None]
        t = (x[1] - lo[1][:, None]) / size[1][:, None]
        cx = corner[0, node][:, None]
        cy = corner[1, node][:, None]
        dx, dy = KINDS[kind]
        hx = size[0][:, None]
        hy = size[1][:, None]
        scale = hx**dx * hy**dy

        def f(order, u, c, d):
            h = hermite_1d(u, order)
            return np.where(c == 0, h[d], h[2 + d])

        fx = [f(o, s, cx, dx) for o in range(3)]
        fy = [f(o, t, cy, dy) for o in range(3)]
        value = scale * fx[0] * fy[0]
        grad = np.array([scale * fx[1] * fy[0] / hx, scale * fx[0] * fy[1] / hy])
        hess = np.array(
            [
                [scale * fx[2] * fy[0] / hx**2, scale * fx[1] * fy[1] / (hx * hy)],
                [scale * fx[1] * fy[1] / (hx * hy), scale * fx[0] * fy[2] / hy**2],
            ]
        )
        return (DiscreteField(value=value, grad=grad, hess=hess),)
