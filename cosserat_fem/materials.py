"""Material laws of the elastic Cosserat surface, as quadratic forms in the strains.

Both models store W = s^T Q s per unit rest area, with the strain vector
s = (eps_11, eps_12, eps_22, kappa_11, kappa_12, kappa_22) (eq. 23 of the paper, MODEL.md) and a
symmetric 6 x 6 matrix Q that depends on the rest metric G0 at the point. No scikit-fem here.

- :class:`Material`: the paper's simplified model (eq. 29-30), constants eta, xi, phi.
- :class:`MixedMaterial`: the full model with mixed terms (eq. 27-28, holohedral isotropy),
  constants beta_1..beta_9; :meth:`Material.isotropic` builds it from E, nu and thickness.
"""

from __future__ import annotations

import numbers

import numpy as np

from .errors import MaterialError

__all__ = ["Material", "MixedMaterial"]

_PAIRS = ("11", "12", "22")
# components (i, j) of each symmetric pair, with its multiplicity in a sum over all four (i, j)
_MEMBERS = (((0, 0),), ((0, 1), (1, 0)), ((1, 1),))


def _triple(name, value):
    """A constant given as a scalar or as (c_11, c_12, c_22) -> float array (3,)."""
    if isinstance(value, numbers.Real) and not isinstance(value, bool):
        arr = np.full(3, float(value))
    else:
        try:
            arr = np.asarray(value, dtype=float)
        except (TypeError, ValueError):
            raise MaterialError(
                f"{name} must be a number or a triple ({name}_11, {name}_12, {name}_22), got {value!r}"
            ) from None
        if arr.shape != (3,):
            raise MaterialError(
                f"{name} must be a number or a triple ({name}_11, {name}_12, {name}_22), got shape {arr.shape}"
            )
    if not np.all(np.isfinite(arr)):
        raise MaterialError(f"{name} must be finite, got {arr.tolist()}")
    return arr


def _inverse_metric(G0inv):
    G0inv = np.asarray(G0inv, dtype=float)
    if G0inv.shape[-2:] != (2, 2):
        raise MaterialError(f"inverse rest metric must have shape (..., 2, 2), got {G0inv.shape}")
    return G0inv


class Material:
    """The paper's simplified material (eq. 29-30).

    W = sum_ij [Phi_ij eps_ij^2 + Psi_ij kappa_ij^2 + Theta_ij eps_ij kappa_ij], summed over all
    four (i, j), with Phi_ij = eta_ij (2 (G0^ij)^2 + G0^ii G0^jj) and likewise Psi (xi) and Theta
    (phi).

    eta: stretch constant(s), xi: bending constant(s), phi: stretch-bend coupling constant(s);
    each a number or a triple (11, 12, 22). Units: energy per unit rest area when the strains are
    dimensionless, i.e. eta [force/length], xi [force*length], phi [force] for a parametrisation
    by length.
    """

    def __init__(self, eta, xi, phi=0.0):
        self.eta = _triple("eta", eta)
        self.xi = _triple("xi", xi)
        self.phi = _triple("phi", phi)
        for name, arr in (("eta", self.eta), ("xi", self.xi)):
            for pair, v in zip(_PAIRS, arr):
                if v <= 0:
                    raise MaterialError(f"{name}_{pair} = {v:g} must be > 0 for a positive definite energy")
        for pair, e, x, p in zip(_PAIRS, self.eta, self.xi, self.phi):
            if p * p >= 4.0 * e * x:
                raise MaterialError(
                    f"not positive definite: phi_{pair}^2 < 4 eta_{pair} xi_{pair} fails "
                    f"({p:g}^2 = {p * p:g} >= {4 * e * x:g}); lower phi_{pair} or raise eta/xi"
                )

    @staticmethod
    def isotropic(young, poisson, thickness):
        """The full model with mixed terms for an isotropic Kirchhoff-Love shell.

        young: Young's modulus E [force/length^2]; poisson: nu, -1 < nu < 1/2;
        thickness [length]. Returns a :class:`MixedMaterial` with beta_1 = Cm nu / 2,
        beta_2 = beta_3 = Cm (1 - nu) / 4, beta_4 = D nu / 2, beta_5 = beta_6 = D (1 - nu) / 4,
        beta_7..9 = 0, where Cm = E t / (1 - nu^2) and D = E t^3 / (12 (1 - nu^2)).
        """
        for name, v in (("young", young), ("thickness", thickness)):
            if not isinstance(v, numbers.Real) or isinstance(v, bool) or not np.isfinite(v) or v <= 0:
                raise MaterialError(f"{name} must be a finite number > 0, got {v!r}")
        if not isinstance(poisson, numbers.Real) or not np.isfinite(poisson) or not -1.0 < poisson < 0.5:
            raise MaterialError(f"poisson must satisfy -1 < poisson < 0.5, got {poisson!r}")
        E, nu, t = float(young), float(poisson), float(thickness)
        cm = E * t / (1.0 - nu * nu)
        d = E * t**3 / (12.0 * (1.0 - nu * nu))
        m = MixedMaterial(
            (cm * nu / 2, cm * (1 - nu) / 4, cm * (1 - nu) / 4),
            (d * nu / 2, d * (1 - nu) / 4, d * (1 - nu) / 4),
            (0.0, 0.0, 0.0),
        )
        m.young, m.poisson, m.thickness = E, nu, t
        m.membrane_stiffness, m.bending_stiffness = cm, d
        return m

    def coefficients(self, G0inv):
        """(Phi, Psi, Theta) at points with inverse rest metric G0inv, each shape (..., 3)."""
        G = _inverse_metric(G0inv)
        g11, g12, g22 = G[..., 0, 0], G[..., 0, 1], G[..., 1, 1]
        factor = np.stack([3 * g11 * g11, 2 * g12 * g12 + g11 * g22, 3 * g22 * g22], axis=-1)
        return self.eta * factor, self.xi * factor, self.phi * factor

    def quadratic_form(self, G0inv):
        """Q with W = s^T Q s, shape (..., 6, 6), at points with inverse rest metric (..., 2, 2)."""
        phi_, psi_, theta_ = self.coefficients(G0inv)
        mult = np.array([1.0, 2.0, 1.0])  # the 12 pair appears twice in the sum over i, j
        Q = np.zeros(phi_.shape[:-1] + (6, 6))
        for p in range(3):
            Q[..., p, p] = mult[p] * phi_[..., p]
            Q[..., 3 + p, 3 + p] = mult[p] * psi_[..., p]
            Q[..., p, 3 + p] = Q[..., 3 + p, p] = 0.5 * mult[p] * theta_[..., p]
        return Q

    def __repr__(self):
        return f"Material(eta={self.eta.tolist()}, xi={self.xi.tolist()}, phi={self.phi.tolist()})"


def _isotropic_tensor(G, b1, b2, b3):
    """b1 G^ij G^kl + b2 G^ik G^jl + b3 G^il G^jk, shape (..., 2, 2, 2, 2)."""
    return (
        b1 * np.einsum("...ij,...kl->...ijkl", G, G)
        + b2 * np.einsum("...ik,...jl->...ijkl", G, G)
        + b3 * np.einsum("...il,...jk->...ijkl", G, G)
    )


def _contract_pairs(T):
    """Sum a 4-index tensor over the members of each symmetric pair: shape (..., 3, 3)."""
    out = np.zeros(T.shape[:-4] + (3, 3))
    for p, mp in enumerate(_MEMBERS):
        for q, mq in enumerate(_MEMBERS):
            for i, j in mp:
                for k, l in mq:
                    out[..., p, q] += T[..., i, j, k, l]
    return out


class MixedMaterial:
    """The full model with mixed terms (eq. 27-28, holohedral isotropy).

    W = A^ijkl eps_ij eps_kl + B^ijkl kappa_ij kappa_kl + C^ijkl eps_ij kappa_kl, with
    A = beta1 G0^ij G0^kl + beta2 G0^ik G0^jl + beta3 G0^il G0^jk, B likewise with beta4..6 and C
    with beta7..9.

    stretch: (beta1, beta2, beta3); bending: (beta4, beta5, beta6); coupling: (beta7, beta8, beta9).
    """

    def __init__(self, stretch, bending, coupling=(0.0, 0.0, 0.0)):
        self.stretch = _triple("stretch", stretch)
        self.bending = _triple("bending", bending)
        self.coupling = _triple("coupling", coupling)
        # An isotropic form b1 (tr e)^2 + (b2 + b3) e:e splits into a trace part with modulus
        # b1 + (b2 + b3)/2 and a deviatoric part with modulus b2 + b3; coupled, each part is a 2 x 2
        # form in (eps, kappa) that must be positive definite on its own.
        s, b, c = self.stretch, self.bending, self.coupling
        parts = {
            "trace": (s[0] + (s[1] + s[2]) / 2, b[0] + (b[1] + b[2]) / 2, c[0] + (c[1] + c[2]) / 2),
            "deviatoric": (s[1] + s[2], b[1] + b[2], c[1] + c[2]),
        }
        names = {
            "trace": ("beta1 + (beta2 + beta3)/2", "beta4 + (beta5 + beta6)/2", "beta7 + (beta8 + beta9)/2"),
            "deviatoric": ("beta2 + beta3", "beta5 + beta6", "beta8 + beta9"),
        }
        for part, (a, bb, cc) in parts.items():
            na, nb, nc = names[part]
            if a <= 0:
                raise MaterialError(f"not positive definite: {na} = {a:g} must be > 0 ({part} stretch)")
            if bb <= 0:
                raise MaterialError(f"not positive definite: {nb} = {bb:g} must be > 0 ({part} bending)")
            if cc * cc >= 4 * a * bb:
                raise MaterialError(
                    f"not positive definite: ({nc})^2 < 4 ({na}) ({nb}) fails ({cc * cc:g} >= {4 * a * bb:g})"
                )

    def quadratic_form(self, G0inv):
        """Q with W = s^T Q s, shape (..., 6, 6), at points with inverse rest metric (..., 2, 2)."""
        G = _inverse_metric(G0inv)
        A = _contract_pairs(_isotropic_tensor(G, *self.stretch))
        B = _contract_pairs(_isotropic_tensor(G, *self.bending))
        C = _contract_pairs(_isotropic_tensor(G, *self.coupling))
        Q = np.zeros(G.shape[:-2] + (6, 6))
        Q[..., :3, :3] = A
        Q[..., 3:, 3:] = B
        Q[..., :3, 3:] = 0.5 * C
        Q[..., 3:, :3] = 0.5 * np.swapaxes(C, -1, -2)
        return Q

    def __repr__(self):
        return (
            f"MixedMaterial(stretch={self.stretch.tolist()}, bending={self.bending.tolist()}, "
            f"coupling={self.coupling.tolist()})"
        )
