"""The elastic energy of a prescribed smooth shape against an independent quadrature of W.

The shape: a flat unit square (rest metric the identity, B0 = 0) mapped by

    x = a1 + alpha cos(a1 + 2 a2),  y = a2 + beta sin(2 a1 - a2),  z = gamma sin(pi a1) cos(pi a2 / 2),

which stretches, shears and bends the sheet everywhere, with an anisotropic material whose
stretch-bend coupling phi is close to its positive-definiteness bound, so that each of the
three terms of W (stretch, bending, coupling) carries a sizable share of the energy. The
reference energy is W of MODEL.md (eq. 23, 29-30) evaluated here from the map's closed-form
first and second derivatives, restated in this file without the package's strain, material or
geometry code, and integrated by 48 x 48 Gauss-Legendre points (the integrand is smooth: the
quadrature is exact to round-off at this size).

Predictions (first principles, not the measured numbers):
- FEM: the bicubic Hermite interpolant's second derivatives are O(h^2) accurate, so W and the
  energy converge at rate 2; the fitted rate over 5 ... 33 nodes must exceed 1.8, and the 33 x 33
  energy must be within 1 % of the reference;
- FD (the well-defined variant "conservative", whose stencils are those of "one-sided"): second
  order stencils inside and on the borders, the nodal rest areas a trapezoidal rule: rate >= 1
  at least (the first-order bound of the suite), so the fitted rate must exceed 0.8.
A sign or index error in any term of W (the coupling among them) leaves an O(1) relative error
that does not shrink, and fails both.
"""

from __future__ import annotations

import numpy as np

import cosserat_fem as cf
from cosserat_fem.fd import FDShell

from .common import Section, bound, fitted_rate

ALPHA, BETA, GAMMA = 0.08, 0.06, 0.25
#: pairs (11, 12, 22); phi within the bound phi^2 < 4 eta xi (ratios 0.5, 0.23, 0.45)
ETA = (1.0, 0.8, 1.2)
XI = (0.02, 0.03, 0.015)
PHI = (0.2, -0.15, 0.18)
GRIDS = {"quick": (5, 9, 17), "full": (5, 9, 17, 33)}


class PrescribedShape:
    """The map r(a1, a2) of the module docstring with its closed-form derivatives."""

    def _parts(self, a1, a2):
        a1, a2 = np.broadcast_arrays(np.asarray(a1, float), np.asarray(a2, float))
        u, v = a1 + 2 * a2, 2 * a1 - a2
        s1, c2 = np.sin(np.pi * a1), np.cos(np.pi * a2 / 2)
        c1, s2 = np.cos(np.pi * a1), np.sin(np.pi * a2 / 2)
        p = np.pi
        r = (a1 + ALPHA * np.cos(u), a2 + BETA * np.sin(v), GAMMA * s1 * c2)
        r1 = (1 - ALPHA * np.sin(u), 2 * BETA * np.cos(v), GAMMA * p * c1 * c2)
        r2 = (-2 * ALPHA * np.sin(u), 1 - BETA * np.cos(v), -GAMMA * p / 2 * s1 * s2)
        r11 = (-ALPHA * np.cos(u), -4 * BETA * np.sin(v), -GAMMA * p * p * s1 * c2)
        r12 = (-2 * ALPHA * np.cos(u), 2 * BETA * np.sin(v), -GAMMA * p * p / 2 * c1 * s2)
        r22 = (-4 * ALPHA * np.cos(u), -BETA * np.sin(v), -GAMMA * p * p / 4 * s1 * c2)
        return [np.stack(q, axis=-1) for q in (r, r1, r2, r11, r12, r22)]

    def __call__(self, a1, a2):
        r = self._parts(a1, a2)[0]
        return r[..., 0], r[..., 1], r[..., 2]

    def derivatives(self, a1, a2):
        """(r, r_1, r_2, r_12), each (..., 3): what Hermite interpolation takes."""
        r, r1, r2, _, r12, _ = self._parts(a1, a2)
        return r, r1, r2, r12


def reference_energy(n=48):
    """(total, stretch, bending, coupling) energy of the shape, by Gauss-Legendre quadrature of W
    (MODEL.md eq. 23, 29-30; flat rest state with G0 = I, so the factor 2 (G0^ij)^2 + G0^ii G0^jj
    is 3 for the pairs 11 and 22 and 1 for 12, and the pair 12 counts twice)."""
    t, w = np.polynomial.legendre.leggauss(n)
    t, w = 0.5 * (t + 1), 0.5 * w
    A1, A2 = np.meshgrid(t, t, indexing="ij")
    weight = np.outer(w, w)
    r, r1, r2, r11, r12, r22 = PrescribedShape()._parts(A1, A2)
    normal = np.cross(r1, r2)
    normal /= np.linalg.norm(normal, axis=-1, keepdims=True)
    G = {"11": (r1 * r1).sum(-1), "12": (r1 * r2).sum(-1), "22": (r2 * r2).sum(-1)}
    B = {"11": (normal * r11).sum(-1), "12": (normal * r12).sum(-1), "22": (normal * r22).sum(-1)}
    G0 = {"11": 1.0, "12": 0.0, "22": 1.0}
    factor = {"11": 3.0, "12": 1.0, "22": 3.0}
    count = {"11": 1.0, "12": 2.0, "22": 1.0}
    parts = np.zeros(3)
    for k, pair in enumerate(("11", "12", "22")):
        eps = 0.5 * (G[pair] - G0[pair])
        kappa = -B[pair]
        c = count[pair] * factor[pair]
        terms = (ETA[k] * eps**2, XI[k] * kappa**2, PHI[k] * eps * kappa)
        parts += [c * float((weight * term).sum()) for term in terms]
    return float(parts.sum()), *map(float, parts)


def _energy(kind, n):
    mesh = cf.rectangle((0.0, 1.0), (0.0, 1.0), nodes=(n, n))
    material = cf.Material(ETA, XI, PHI)
    shell = cf.Shell(mesh, material) if kind == "fem" else FDShell(mesh, material, variant="conservative")
    return float(shell.energy(shell.interpolate(PrescribedShape())))


def energy(quick):
    """The section: FEM and FD energies of the prescribed shape against the reference."""
    sec = Section("The energy of a prescribed shape: FEM and FD against an independent quadrature of W")
    total, stretch, bending, coupling = reference_energy()
    sec.add(
        "The energy of a smooth prescribed deformation of the unit square (stretch, shear and bending "
        f"everywhere; eta = {ETA}, xi = {XI}, phi = {PHI} for the pairs 11, 12, 22), computed by each "
        "discretisation from the shape's interpolant, against W of MODEL.md evaluated from the map's closed-form "
        "derivatives (validation/energy_checks.py, none of the package's strain or material code). "
        f"Reference energy {total:.8g}: stretch {stretch:.4g}, bending {bending:.4g}, coupling {coupling:.4g} "
        f"({100 * abs(coupling) / total:.0f} % of the total in magnitude, so a wrong sign of the coupling changes the "
        "energy by twice that).",
        "",
    )
    grids = GRIDS["quick" if quick else "full"]
    rows = []
    errors = {"fem": [], "fd:conservative": []}
    for n in grids:
        row = [f"{n} x {n}"]
        for kind in errors:
            e = _energy(kind, n)
            errors[kind].append(abs(e - total) / total)
            row += [e, errors[kind][-1]]
        rows.append(row)
    sec.table(["grid", "FEM energy", "FEM rel. error", "FD energy", "FD rel. error"], rows)
    h = [1.0 / (n - 1) for n in grids]
    source = "independent quadrature of W (MODEL.md eq. 29-30)"
    sec.checks.append(
        bound("energy of a prescribed shape: fem fitted rate", fitted_rate(h, errors["fem"]), above=1.8, source=source)
    )
    sec.checks.append(
        bound(
            f"energy of a prescribed shape: fem {grids[-1]}^2 relative error",
            errors["fem"][-1],
            below=0.01,
            source=source,
        )
    )
    sec.checks.append(
        bound(
            "energy of a prescribed shape: fd:conservative fitted rate",
            fitted_rate(h, errors["fd:conservative"]),
            above=0.8,
            source=source,
        )
    )
    return sec
