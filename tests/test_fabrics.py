"""Fabric presets: the mapping reproduces the sources' values, KES units, bad input."""

import math

import numpy as np
import pytest

from cosserat_fem import MaterialError
from cosserat_fem.fabrics import _WANG_DATA, FABRICS, FENG_2022, fabric, from_kes


@pytest.mark.parametrize("name", sorted(_WANG_DATA))
def test_wang_presets_store_arcsim_zero_strain_energy(name, rng):
    """For small Green strains G (rest metric I), the preset's membrane energy equals ARCSim's
    E = 1/2 (k0 G00^2 + k2 G11^2 + 2 k1 G00 G11 + k3 G01^2) with its entries doubled and negative
    ones clamped to zero (dde.cpp), and its bending of a cylinder along the warp, the weft and the
    bias equals the source's first bending entry of that direction."""
    _, density, (k0, k1, k2, k3), (b0, b45, b90) = _WANG_DATA[name]
    f = fabric(name)
    assert f.density == density
    Q = f.material().quadratic_form(np.eye(2)[None])[0]
    k = 2.0 * np.maximum([k0, k1, k2, k3], 0.0)
    for _ in range(3):
        g00, g01, g11 = rng.normal(size=3) * 1e-2
        s = np.array([g00, g01, g11, 0.0, 0.0, 0.0])
        arcsim = 0.5 * (k[0] * g00**2 + k[2] * g11**2 + 2 * k[1] * g00 * g11 + k[3] * g01**2)
        assert s @ Q @ s == pytest.approx(arcsim, rel=1e-12)
    for alpha, b in ((0.0, b0), (45.0, b45), (90.0, b90)):
        u = np.array([math.cos(math.radians(alpha)), math.sin(math.radians(alpha))])
        s = np.concatenate([np.zeros(3), [u[0] ** 2, u[0] * u[1], u[1] ** 2]])
        assert s @ Q @ s == pytest.approx(0.5 * b, rel=1e-12)


def test_presets_quote_fabrics_md_values():
    """FABRICS.md: gray-interlock 0.187 kg/m^2 with bending entries in [7.05e-6, 3.90e-5] N m;
    11oz-black-denim 0.324 kg/m^2, entries in [1.98e-5, 1.21e-4] N m; Matsudaira's KES values."""
    gray, denim = fabric("gray-interlock"), fabric("11oz-black-denim")
    assert gray.density == 0.187 and denim.density == 0.324
    assert all(7.05e-6 <= b <= 3.90e-5 for b in gray.bending)
    assert all(1.98e-5 <= b <= 1.21e-4 for b in denim.bending)
    cotton = fabric("cotton-broadcloth")
    assert cotton.bending[0] == pytest.approx(0.118 * 9.80665e-5, rel=1e-12)
    assert cotton.density == pytest.approx(12.38 * 0.01, rel=1e-12)
    assert fabric("polyester-tropical").bending[0] == pytest.approx(0.077 * 9.80665e-5, rel=1e-12)


@pytest.mark.parametrize("name", sorted(FABRICS))
def test_every_preset_is_a_plausible_fabric(name):
    """Units sanity: every preset lies in Feng et al. 2022's measured bending range (618
    fabrics) and has a cloth's areal density; its material is positive definite at any angle."""
    f = fabric(name)
    lo, hi = FENG_2022["bending_range"]
    assert all(lo <= b <= hi for b in f.bending)
    assert 0.05 < f.density < 0.5
    assert f.source
    for angle in (0.0, 30.0, 90.0):
        assert np.linalg.eigvalsh(f.material(angle).quadratic_form(np.eye(2)[None])[0]).min() > 0


def test_kes_units():
    f = from_kes(B=1.0, W=1.0, G=1.0, EMT=(5.0, 10.0))
    assert f.bending == pytest.approx((9.80665e-5,) * 3)
    assert f.density == pytest.approx(0.01)
    assert f.membrane[2] == pytest.approx(56.19, rel=1e-4)  # FABRICS.md: 56.19 N/m per radian
    assert f.membrane[:2] == pytest.approx((500 * 0.980665 / 0.05, 500 * 0.980665 / 0.10))
    denim = from_kes(B=0.144, B_weft=0.227, W=30.0, G=3.4)  # J. Textiles 2016's denim extremes
    assert denim.bending[1] / denim.bending[0] == pytest.approx(0.227 / 0.144)
    assert denim.bending[2] == pytest.approx((denim.bending[0] + denim.bending[1]) / 2)


@pytest.mark.parametrize(
    "kwargs, culprit",
    [
        (dict(B=-0.1, W=12.0), r"B must be a finite number > 0 \[gf cm\^2/cm\], got -0.1"),
        (dict(B=0.1, W=float("nan")), r"W must be a finite number > 0 \[mg/cm\^2\]"),
        (dict(B=0.1, W=12.0, G=float("inf")), r"G must be a finite number > 0 \[gf/\(cm deg\)\]"),
        (dict(B=0.1, W=12.0, EMT=(-5.0, 3.0)), r"EMT must be a finite number > 0 \[%\]"),
        (dict(B=True, W=12.0), r"B must be"),
        (dict(B="0.1", W=12.0), r"B must be"),
        (dict(B=0.1, W=12.0, B_bias=0.0), r"B_bias must be"),
        (dict(B=0.1, W=12.0, B_bias=0.01), r"bias bending rigidity"),
    ],
)
def test_bad_kes_values_are_refused(kwargs, culprit):
    with pytest.raises(MaterialError, match=culprit):
        from_kes(**kwargs)


def test_unknown_fabric_name_suggests_the_closest():
    with pytest.raises(MaterialError, match=r"no fabric 'cotton-broadclth' \(did you mean 'cotton-broadcloth'\?\)"):
        fabric("cotton-broadclth")
