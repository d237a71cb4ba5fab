"""An orthotropic sheet (a woven or knitted fabric) whose weave may run at any angle.

The fabric's constants are given in its own frame, warp (w) and weft (f), and the weave is rotated
by ``angle`` against the a1 direction. At each point the strains of the model (eq. 23 of the paper,
MODEL.md), which are covariant components in the parametric basis, are carried into that frame:
with the rest-orthonormal frame e_1 = r0_1 / |r0_1|, e_2 perpendicular to it in the tangent plane
(towards a2), the warp is cos(angle) e_1 + sin(angle) e_2 and the weft is perpendicular to it.
The energy per unit rest area, in that frame, is

    W = 1/2 C_w e_ww^2 + C_wf e_ww e_ff + 1/2 C_f e_ff^2 + 2 C_s e_wf^2
      + 1/2 B_w k_ww^2 + 1/2 B_f k_ff^2 + 2 D_t k_wf^2

with C_s the in-plane shear stiffness per engineering shear angle (2 e_wf), and the twist
constant D_t = B_bias - (B_w + B_f) / 4 fixed by the bias bending rigidity: a sheet bent into a
cylinder of curvature k whose curved direction makes the angle alpha with the warp then stores
W = 1/2 B(alpha) k^2 with

    B(alpha) = B_w cos^4 alpha + B_f sin^4 alpha + (4 B_bias - B_w - B_f) cos^2 alpha sin^2 alpha,

so that B(0) = B_w, B(90 deg) = B_f and B(45 deg) = B_bias (``bending_rigidity(alpha)``).
Because strains are transformed as tensors, the energy depends only on the surface and the weave,
not on the parametrisation or on the observer. It is a quadratic form in the strains, like the
paper's models, so the finite-element and the finite-difference shells use it unchanged.

With C_w = C_f = Cm, C_s = Cm / 2, C_wf = 0, B_w = B_f = B_bias = D it is exactly
``Material.isotropic(E, 0, t)`` (Cm = E t, D = E t^3 / 12), at every angle.
"""

from __future__ import annotations

import numbers

import numpy as np

from .errors import MaterialError
from .materials import _inverse_metric

__all__ = ["OrthotropicMaterial"]


def _positive_triple(name, value, parts):
    try:
        arr = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        arr = None
    if arr is None or arr.shape != (3,):
        raise MaterialError(f"{name} must be three numbers ({', '.join(parts)}), got {value!r}")
    for part, v in zip(parts, arr):
        if not np.isfinite(v) or v <= 0:
            raise MaterialError(f"{name}: {part} = {v!r} must be a finite number > 0")
    return arr


def _real(name, value):
    if not isinstance(value, numbers.Real) or isinstance(value, bool) or not np.isfinite(value):
        raise MaterialError(f"{name} must be a finite number, got {value!r}")
    return float(value)


def weave_frame(G0inv, angle):
    """R with R[..., i, a] the parametric component i of the warp (a = 0) and weft (a = 1) unit
    vectors, shape (..., 2, 2): R R^T = G0^-1 (orthonormal in the rest metric), the warp at
    ``angle`` [rad] from the a1 direction towards a2."""
    g = _inverse_metric(G0inv)
    g11, g12, g22 = g[..., 0, 0], g[..., 0, 1], g[..., 1, 1]
    det = g11 * g22 - g12 * g12
    if np.any(det <= 0) or np.any(g22 <= 0):
        raise MaterialError("the inverse rest metric must be positive definite at every point")
    # L L^T = G0^-1 with L upper triangular: its first column is r0_1 / |r0_1| in components
    l22 = np.sqrt(g22)
    l12 = g12 / l22
    l11 = np.sqrt(det / g22)
    L = np.zeros(g.shape)
    L[..., 0, 0], L[..., 0, 1], L[..., 1, 1] = l11, l12, l22
    c, s = np.cos(angle), np.sin(angle)
    return L @ np.array([[c, -s], [s, c]])


def strain_transform(R):
    """T with (e_ww, e_wf, e_ff) = T (e_11, e_12, e_22) for covariant symmetric strains, shape
    (..., 3, 3); R from :func:`weave_frame`."""
    T = np.zeros(R.shape[:-2] + (3, 3))
    for row, (a, b) in enumerate(((0, 0), (0, 1), (1, 1))):
        T[..., row, 0] = R[..., 0, a] * R[..., 0, b]
        T[..., row, 1] = R[..., 0, a] * R[..., 1, b] + R[..., 1, a] * R[..., 0, b]
        T[..., row, 2] = R[..., 1, a] * R[..., 1, b]
    return T


class OrthotropicMaterial:
    """An orthotropic fabric, its weave at ``angle`` [deg] from the a1 direction.

    membrane: (C_w, C_f, C_s) [N/m]: tensile stiffness along warp and weft (force per width per
    unit strain) and in-plane shear stiffness (force per width per radian of shear angle);
    bending: (B_w, B_f, B_bias) [N m]: bending rigidity per width for curvature along the warp,
    the weft and the 45 deg bias; membrane_coupling: C_wf [N/m], the Poisson-like coupling of warp
    and weft strain (0 for most fabric data); angle [deg]. Units are SI when the parametrisation is
    by metres (any consistent set otherwise).
    """

    def __init__(self, membrane, bending, *, angle=0.0, membrane_coupling=0.0):
        self.membrane = _positive_triple("membrane", membrane, ("warp", "weft", "shear"))
        self.bending = _positive_triple("bending", bending, ("warp", "weft", "bias"))
        self.membrane_coupling = _real("membrane_coupling", membrane_coupling)
        self.angle = _real("angle", angle)
        cw, cf, _ = self.membrane
        if self.membrane_coupling**2 >= cw * cf:
            raise MaterialError(
                f"not positive definite: membrane_coupling^2 < warp * weft stiffness fails "
                f"({self.membrane_coupling:g}^2 >= {cw:g} * {cf:g}); lower membrane_coupling"
            )
        bw, bf, bb = self.bending
        self.twist = bb - (bw + bf) / 4.0
        if self.twist <= 0:
            raise MaterialError(
                f"not positive definite: the bias bending rigidity {bb:g} must exceed (warp + weft) / 4 "
                f"= {(bw + bf) / 4:g} (its twist constant would be {self.twist:g}); raise the bias rigidity"
            )

    def rotated(self, angle):
        """The same fabric with its weave at ``angle`` [deg]."""
        return OrthotropicMaterial(self.membrane, self.bending, angle=angle, membrane_coupling=self.membrane_coupling)

    def bending_rigidity(self, alpha):
        """B(alpha) [N m]: rigidity per width of a cylindrical bend whose curved direction makes
        ``alpha`` [deg] with the warp (not with a1)."""
        bw, bf, bb = self.bending
        c2, s2 = np.cos(np.radians(alpha)) ** 2, np.sin(np.radians(alpha)) ** 2
        return bw * c2 * c2 + bf * s2 * s2 + (4.0 * bb - bw - bf) * c2 * s2

    def simplified_constants(self):
        """(eta, xi) of the paper's simplified model (eq. 29-30) with the same energy on an
        orthonormal rest parametrisation: eta = (C_w / 6, C_s, C_f / 6), xi = (B_w / 6, D_t,
        B_f / 6). Exact only for a weave along a1 (angle 0, or 90 with warp and weft swapped)
        and no warp-weft coupling, which that model lacks; refused otherwise."""
        if self.membrane_coupling != 0.0:
            raise MaterialError("the simplified model has no warp-weft coupling: membrane_coupling must be 0")
        turns = self.angle / 90.0
        if abs(turns - round(turns)) > 1e-12:
            raise MaterialError(
                f"the simplified model has no bias: angle = {self.angle:g} deg is not a multiple of 90 deg"
            )
        cw, cf, cs = self.membrane
        bw, bf, _ = self.bending
        if round(turns) % 2:
            cw, cf, bw, bf = cf, cw, bf, bw
        return (cw / 6.0, cs, cf / 6.0), (bw / 6.0, self.twist, bf / 6.0)

    def frame_forms(self):
        """(Qm, Qb): the 3 x 3 forms in (e_ww, e_wf, e_ff) and (k_ww, k_wf, k_ff)."""
        cw, cf, cs = self.membrane
        bw, bf, _ = self.bending
        c = self.membrane_coupling
        Qm = np.array([[cw / 2, 0.0, c / 2], [0.0, 2.0 * cs, 0.0], [c / 2, 0.0, cf / 2]])
        Qb = np.diag([bw / 2, 2.0 * self.twist, bf / 2])
        return Qm, Qb

    def quadratic_form(self, G0inv):
        """Q with W = s^T Q s, shape (..., 6, 6), at points with inverse rest metric (..., 2, 2)."""
        T = strain_transform(weave_frame(G0inv, np.radians(self.angle)))
        Qm, Qb = self.frame_forms()
        Q = np.zeros(T.shape[:-2] + (6, 6))
        Tt = np.swapaxes(T, -1, -2)
        Q[..., :3, :3] = Tt @ Qm @ T
        Q[..., 3:, 3:] = Tt @ Qb @ T
        return Q

    def __repr__(self):
        return (
            f"OrthotropicMaterial(membrane={self.membrane.tolist()}, bending={self.bending.tolist()}, "
            f"angle={self.angle:g}, membrane_coupling={self.membrane_coupling:g})"
        )
