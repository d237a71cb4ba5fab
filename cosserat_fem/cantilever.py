"""The cantilever bending test of fabrics (ASTM D1388, BS 3356; Peirce 1930), exactly.

A strip of overhang L [m], weight per unit area w = W g [N/m^2] and bending rigidity per width D
[N m], clamped horizontally at one end, hangs under its own weight. The test reads the angle
theta [deg] below the horizontal of the chord from the clamp (the platform's edge) to the tip
(41.5 deg in the standards) and infers D.

The exact curve is the inextensible heavy elastica: with s = L sigma the arc length and psi the
slope below the horizontal,

    psi''(sigma) = -a (1 - sigma) cos psi(sigma),   psi(0) = 0,   psi'(1) = 0,   a = w L^3 / D,

(the bending moment at sigma carries the weight of the strip beyond it). It is solved here by
shooting from the tip (scipy's solve_ivp and brentq) on the tip's angle from the vertical, the
variable in which a stiff strip's nearly vertical tip stays resolved; the chord angle increases
monotonically with a, so a measured angle gives a and D = w L^3 / a.

Peirce (F. T. Peirce, "The 'handle' of cloth as a measurable quantity", J. Textile Institute 21,
T377-T416, 1930) approximated the curve and gave the bending length c = L f(theta) with
f(theta) = (cos(theta / 2) / (8 tan theta))^(1/3) and D = w c^3. At 41.5 deg the exact elastica
gives a = 8.0042 against Peirce's 7.5687: Peirce's D is 5.75 % above the exact one
(``test_cantilever.py`` checks these numbers).

This module knows nothing of the shell or of scikit-fem.
"""

from __future__ import annotations

import functools
import math
import numbers
from dataclasses import dataclass

import numpy as np
from scipy.integrate import solve_ivp
from scipy.optimize import brentq

from .errors import CosseratError

__all__ = [
    "CalibrationError",
    "CantileverCalibration",
    "STANDARD_GRAVITY",
    "calibrate_cantilever",
    "heavy_elastica",
    "peirce_rigidity",
]

STANDARD_GRAVITY = 9.80665  # m/s^2
# the largest load parameter solved (chord at 89.18 deg, the tip 1.4 % of L from the vertical
# through the clamp): every steeper angle is refused, the angle no longer resolving the rigidity
A_MAX = 1.0e4


class CalibrationError(CosseratError):
    """A cantilever measurement is malformed or no elastica reaches it."""


@dataclass(frozen=True)
class Elastica:
    """The heavy cantilever for one load parameter a = w L^3 / D.

    chord_angle, tip_slope [deg]; tip: (x, drop) / L; root_curvature: psi'(0) [1/L]."""

    load_parameter: float
    chord_angle: float
    tip_slope: float
    tip: tuple
    root_curvature: float


def _from_tip(a, u, dense=False):
    """Integrate from the tip (sigma = 1) back towards the clamp in phi = pi/2 - psi, the angle
    from the vertical: phi'' = a (1 - sigma) sin phi, phi(1) = exp(-u), phi'(1) = 0; stops where
    phi reaches pi/2 (horizontal). A stiff strip hangs with phi exponentially small near its tip,
    which this variable represents exactly."""

    def rhs(sig, y):
        phi, dphi = y[0], y[1]
        return [dphi, a * (1.0 - sig) * math.sin(phi), math.sin(phi), math.cos(phi)]

    def horizontal(sig, y):
        return y[0] - math.pi / 2

    horizontal.terminal = True
    return solve_ivp(
        rhs,
        (1.0, 0.0),
        [math.exp(-u), 0.0, 0.0, 0.0],
        rtol=1e-11,
        atol=1e-14,
        method="DOP853",
        dense_output=dense,
        events=horizontal,
    )


def _clamp_residual(a, u):
    """Zero when the strip leaves the clamp horizontally: phi(0) - pi/2 < 0 if the strip never
    turns horizontal (its tip hangs too steeply), else the arc length sigma > 0 left over where
    it does (its tip is too flat). Continuous and decreasing in u on the physical branch, where
    phi stays in (0, pi/2]."""
    sol = _from_tip(a, u)
    if sol.t_events[0].size:
        return float(sol.t_events[0][0])
    return float(sol.y[0, -1] - math.pi / 2)


def heavy_elastica(load_parameter):
    """The :class:`Elastica` of load parameter a = w L^3 / D > 0 (dimensionless)."""
    return _elastica(float(load_parameter))


@functools.lru_cache(maxsize=256)
def _elastica(a):
    if not (math.isfinite(a) and 0.0 < a <= A_MAX):
        raise CalibrationError(f"load parameter w L^3 / D = {a!r} must be in (0, {A_MAX:g}]")
    # a horizontal tip (phi(1) = pi/2) leaves the clamp above the horizontal, a tip hanging
    # ever closer to vertical leaves it ever closer to vertical: the root lies between
    lo = -math.log(math.pi / 2) + 1e-12
    hi = 1.0
    while _clamp_residual(a, hi) >= 0.0:
        hi *= 2.0
        if hi > 700.0:
            raise CalibrationError(f"no heavy elastica found for w L^3 / D = {a:g}")
    u = brentq(lambda v: _clamp_residual(a, v), lo, hi, xtol=1e-13, rtol=1e-13)
    y = _from_tip(a, u).y[:, -1]
    # integrated backwards: x and drop come out as minus the tip's coordinates from the clamp
    x, drop = -y[2], -y[3]
    return Elastica(a, math.degrees(math.atan2(drop, x)), 90.0 - math.degrees(math.exp(-u)), (x, drop), -y[1])


def peirce_rigidity(overhang, angle, weight_per_area):
    """Peirce's D = w L^3 cos(theta / 2) / (8 tan theta) [N m]; overhang [m], angle [deg],
    weight_per_area w [N/m^2]."""
    t = math.radians(angle)
    return weight_per_area * overhang**3 * math.cos(t / 2) / (8.0 * math.tan(t))


@dataclass(frozen=True)
class CantileverCalibration:
    """The result of :func:`calibrate_cantilever` (SI units).

    rigidity: D [N m] from the exact elastica; peirce: Peirce's D [N m]; bending_length:
    c = (D / w)^(1/3) [m]; load_parameter: a = w L^3 / D; overhang [m], angle [deg],
    areal_density [kg/m^2], gravity [m/s^2]."""

    rigidity: float
    peirce: float
    bending_length: float
    load_parameter: float
    overhang: float
    angle: float
    areal_density: float
    gravity: float

    @property
    def peirce_error(self):
        """(Peirce - exact) / exact."""
        return self.peirce / self.rigidity - 1.0

    def summary(self):
        return (
            f"bending rigidity per width D = {self.rigidity:.5g} N m (exact heavy elastica, w L^3 / D = "
            f"{self.load_parameter:.5g}); bending length c = {1e3 * self.bending_length:.4g} mm\n"
            f"Peirce 1930: D = {self.peirce:.5g} N m ({100 * self.peirce_error:+.2f} % against the exact value)\n"
            f"exact D = {self.rigidity / 9.80665e-5:.4g} gf cm^2/cm in KES units; overhang {1e3 * self.overhang:.4g} mm, "
            f"angle {self.angle:g} deg, areal density {self.areal_density:g} kg/m^2, g = {self.gravity:g} m/s^2"
        )


def _positive(name, value, unit):
    if isinstance(value, bool) or not isinstance(value, numbers.Real) or not math.isfinite(value) or value <= 0:
        raise CalibrationError(f"{name} must be a finite number > 0 [{unit}], got {value!r}")
    return float(value)


def load_parameter_for_angle(angle):
    """a = w L^3 / D whose elastica has its chord at ``angle`` [deg] below the horizontal."""
    if isinstance(angle, bool) or not isinstance(angle, numbers.Real) or not math.isfinite(angle):
        raise CalibrationError(f"angle must be a finite number of degrees, got {angle!r}")
    if not 0.0 < angle < 90.0:
        raise CalibrationError(
            f"angle = {angle!r} deg is outside (0, 90) deg: the tip hangs below the clamp at an angle "
            "between the horizontal and the vertical (the standards use 41.5)"
        )
    top = heavy_elastica(A_MAX).chord_angle
    if angle >= top:
        raise CalibrationError(
            f"angle = {angle:g} deg cannot be reached: an elastica with w L^3 / D <= {A_MAX:g} droops at most "
            f"{top:.2f} deg and a steeper strip hangs nearly vertical; measure with a shorter overhang"
        )
    bottom = 1e-6
    if angle <= heavy_elastica(bottom).chord_angle:
        raise CalibrationError(f"angle = {angle:g} deg is too small to resolve: use a longer overhang")
    return math.exp(
        brentq(
            lambda la: heavy_elastica(min(math.exp(la), A_MAX)).chord_angle - angle,
            math.log(bottom),
            math.log(A_MAX),
            xtol=1e-12,
        )
    )


def calibrate_cantilever(overhang, angle, areal_density, *, gravity=STANDARD_GRAVITY):
    """Bending rigidity per width from a cantilever test.

    overhang: L [m]; angle: theta [deg] of the chord clamp-tip below the horizontal, in (0, 90);
    areal_density: W [kg/m^2]; gravity [m/s^2]. Returns a :class:`CantileverCalibration` with
    the exact elastica's D and Peirce's beside it."""
    L = _positive("overhang", overhang, "m")
    W = _positive("areal_density", areal_density, "kg/m^2")
    g = _positive("gravity", gravity, "m/s^2")
    a = load_parameter_for_angle(angle)
    w = W * g
    D = w * L**3 / a
    return CantileverCalibration(D, peirce_rigidity(L, angle, w), (D / w) ** (1 / 3), a, L, float(angle), W, g)


def chord_angle(overhang, rigidity, weight_per_area):
    """The chord angle [deg] of a strip of overhang [m], rigidity D [N m], weight w [N/m^2]."""
    return heavy_elastica(weight_per_area * overhang**3 / rigidity).chord_angle


def elastica_shape(load_parameter, points=50):
    """(x, drop) / L along the exact heavy elastica, shape (points, 2)."""
    e = heavy_elastica(load_parameter)
    u = -math.log(math.radians(90.0 - e.tip_slope))
    y = _from_tip(e.load_parameter, u, dense=True).sol(np.linspace(0.0, 1.0, points))
    return np.stack([y[2] - y[2, 0], y[3] - y[3, 0]], axis=1)
