"""The cantilever test: the exact heavy elastica, Peirce's approximation, calibration, and the
round trip through a simulated (FEM) cantilever."""

import math

import numpy as np
import pytest

from cosserat_fem.cantilever import (
    CalibrationError,
    calibrate_cantilever,
    elastica_shape,
    heavy_elastica,
    load_parameter_for_angle,
)
from cosserat_fem.examples import HeavyCantilever
from cosserat_fem.fabrics import fabric
from cosserat_fem.orthotropic import OrthotropicMaterial


def test_elastica_at_the_standard_angle_and_peirce():
    """FABRICS.md: w L^3 / D = 8 puts the chord at 41.487 deg; Peirce (1930) is about 6 % off at
    41.5 deg (5.75 % measured here)."""
    assert heavy_elastica(8.0).chord_angle == pytest.approx(41.487, abs=5e-4)
    c = calibrate_cantilever(0.05, 41.5, 0.15)
    assert c.load_parameter == pytest.approx(8.0042, abs=1e-4)
    assert c.peirce_error == pytest.approx(0.0575, abs=5e-4)
    assert c.rigidity == pytest.approx(0.15 * 9.80665 * 0.05**3 / c.load_parameter, rel=1e-12)


def test_elastica_small_load_is_the_linear_beam():
    """Small a = w L^3 / D: tip drop a L / 8 and tip slope a / 6 rad (Euler-Bernoulli)."""
    e = heavy_elastica(1e-3)
    assert e.tip[1] == pytest.approx(1e-3 / 8, rel=1e-6)
    assert math.radians(e.tip_slope) == pytest.approx(1e-3 / 6, rel=1e-6)


def test_elastica_shape_balances_the_moments():
    """Independent check of the solved curve: D psi'(s) equals the moment of the weight beyond s,
    w int_s^L (x(t) - x(s)) dt, along the whole strip (a = 30, strongly nonlinear)."""
    a = 30.0
    xy = elastica_shape(a, points=2001)
    s = np.linspace(0.0, 1.0, xy.shape[0])
    psi = np.arctan2(np.gradient(xy[:, 1], s), np.gradient(xy[:, 0], s))
    curvature = np.gradient(psi, s)
    x = xy[:, 0]
    dx = x[:, None] - x[None, :]  # x(t) - x(s) for t beyond s, trapezoids over t
    lever = np.where(np.arange(s.size)[:, None] >= np.arange(s.size)[None, :], dx, 0.0)
    moment = ((lever[1:] + lever[:-1]) / 2 * np.diff(s)[:, None]).sum(axis=0)
    inner = slice(50, -50)
    assert np.abs(curvature[inner] - a * moment[inner]).max() < 1e-5 * a * moment.max()  # measured 1.2e-6


def test_chord_angle_is_monotonic_in_the_load():
    angles = [heavy_elastica(a).chord_angle for a in np.geomspace(1e-3, 1e4, 12)]
    assert np.all(np.diff(angles) > 0)


@pytest.mark.parametrize(
    "args, culprit",
    [
        ((0.05, 0.0, 0.15), r"angle = 0.0 deg is outside \(0, 90\)"),
        ((0.05, 90.0, 0.15), r"outside \(0, 90\)"),
        ((0.05, -10.0, 0.15), r"outside \(0, 90\)"),
        ((0.05, float("nan"), 0.15), "angle must be a finite number"),
        ((0.05, 89.5, 0.15), "cannot be reached"),
        ((-0.05, 41.5, 0.15), r"overhang must be a finite number > 0 \[m\]"),
        ((0.05, 41.5, 0.0), r"areal_density must be a finite number > 0 \[kg/m\^2\]"),
    ],
)
def test_bad_calibration_input(args, culprit):
    with pytest.raises(CalibrationError, match=culprit):
        calibrate_cantilever(*args)


def _strip(rigidity, overhang, density, nodes=(13, 2), membrane=1e3):
    """A strip of the given rigidity: nu = 0 (C_wf = 0, B_bias = B), so it bends cylindrically
    like a beam; membrane stiffness 1e3 N/m (cloth's order) keeps its stretch below 1e-4."""
    m = OrthotropicMaterial((membrane, membrane, membrane / 2), (rigidity,) * 3)
    return HeavyCantilever(m, overhang=overhang, width=0.01, areal_density=density, nodes=nodes)


@pytest.mark.parametrize("angle", [20.0, 41.5, 65.0])
def test_calibration_round_trip(angle):
    """Calibrate D from (L, theta, W); the simulated cantilever of that D reproduces theta within
    0.5 % (measured on 13 x 2 nodes: 0.001 % at 20 deg, 0.02 % at 41.5, 0.11 % at 65); Peirce's D
    does not (1.1 %, 3.3 %, 4.6 % off)."""
    L, W = 0.05, 0.15
    c = calibrate_cantilever(L, angle, W)
    strip = _strip(c.rigidity, L, W)
    theta = strip.chord_angle(strip.solve())
    assert theta == pytest.approx(angle, rel=5e-3)
    if angle == 41.5:
        peirce = _strip(c.peirce, L, W)
        assert abs(peirce.chord_angle(peirce.solve()) / angle - 1) > 5e-3


def test_kes_fabric_cantilever_gives_its_bending_length():
    """Cotton broadcloth (B 0.118 gf cm^2/cm, W 12.38 mg/cm^2): at the overhang the elastica puts
    at 41.5 deg, the simulated strip's angle inverts to a bending length within 1 % of
    (B / W g)^(1/3) = 21.20 mm (measured: 0.08 %)."""
    f = fabric("cotton-broadcloth")
    c = f.bending_length()
    L = c * load_parameter_for_angle(41.5) ** (1 / 3)
    strip = HeavyCantilever(f.material(), overhang=L, width=0.01, areal_density=f.density, nodes=(13, 2))
    theta = strip.chord_angle(strip.solve())
    c_sim = L / load_parameter_for_angle(theta) ** (1 / 3)
    assert c_sim == pytest.approx(c, rel=1e-2)
    assert c == pytest.approx(0.02120, abs=1e-5)


def test_cantilever_discretisation_converges():
    """The simulated angle converges to the elastica's as the grid is refined, at fourth order
    or so (cubic Hermite): the 13-node error used above is well below the 0.5 % criterion."""
    a = 8.0
    L, W = 0.05, 0.15
    D = W * 9.80665 * L**3 / a
    exact = heavy_elastica(a).chord_angle
    errors = []
    for n in (5, 9, 17):
        strip = _strip(D, L, W, nodes=(n, 2))
        errors.append(abs(strip.chord_angle(strip.solve()) / exact - 1))
    rate = np.polyfit(np.log([1 / 4, 1 / 8, 1 / 16]), np.log(errors), 1)[0]
    assert rate > 3.0
    assert errors[1] < 5e-3


@pytest.mark.parametrize(
    "name, angle", [("11oz-black-denim", 0.0), ("11oz-black-denim", 90.0), ("white-dots-on-blk", 0.0)]
)
def test_wang_fabric_cantilever_gives_its_warp_and_weft_bending_length(name, angle):
    """A strip cut along the warp (angle 0) bends with B_w, one cut along the weft (the weave
    turned by 90 deg) with B_f: the simulated cantilever inverts to (B / W g)^(1/3) within 1 %.
    Denim's B_f is 1.51 B_w, so the two strips differ by 15 % in bending length. Measured: 0.011 %,
    0.008 %, 0.040 %."""
    f = fabric(name)
    B = f.bending[0] if angle == 0.0 else f.bending[1]
    c = (B / (f.density * 9.80665)) ** (1 / 3)
    L = c * load_parameter_for_angle(41.5) ** (1 / 3)
    strip = HeavyCantilever(f.material(angle), overhang=L, width=0.01, areal_density=f.density, nodes=(13, 2))
    theta = strip.chord_angle(strip.solve())
    assert L / load_parameter_for_angle(theta) ** (1 / 3) == pytest.approx(c, rel=1e-2)
