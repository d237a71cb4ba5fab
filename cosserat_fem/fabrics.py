"""Measured fabrics, in SI units, as :class:`~cosserat_fem.orthotropic.OrthotropicMaterial`.

Each :class:`Fabric` holds its areal density [kg/m^2], membrane stiffness (warp, weft, shear)
[N/m], bending rigidity per width (warp, weft, bias) [N m] and the source of every number. The
mapping onto the model's energy is that of :mod:`cosserat_fem.orthotropic` (and
``docs/fabrics.md``): membrane stiffness is force per width per unit strain (shear: per radian
of shear angle), bending rigidity is moment per width per unit curvature.

Sources:
- Wang, O'Brien & Ramamoorthi 2011, "Data-driven elastic models for cloth: modeling and
  measurement", ACM Trans. Graph. 30(4), 71: ten fabrics, as distributed with ARCSim
  (``materials/*.json``: ``density`` kg/m^2; ``stretching`` 6 x 4, row 0 the stiffness at zero
  strain (k0 warp, k1 warp-weft coupling, k2 weft, k3 shear), rows 1-5 at 1/6 strain by direction;
  ``bending`` 3 x 5, rows the bending directions 0, 45 and 90 deg from the warp, columns at half
  the curvature 0, 5, 10, 15, 20 1/m (dde.cpp: "samples are per 0.05 cm^-1"), N m). ARCSim doubles the stretching entries and clamps negative ones to
  zero before using them in E = A/2 (k0 G00^2 + k2 G11^2 + 2 k1 G00 G11 + k3 G01^2) with G the
  Green strain; its zero-strain stiffness therefore maps onto ours as C_w = 2 k0, C_f = 2 k2,
  C_wf = 2 max(k1, 0), C_s = k3 / 2 (per engineering shear angle 2 G01). We take row 0 (the
  linear, small-strain stiffness: these fabrics stiffen with strain, which a linear model cannot
  follow) and the first bending column (zero curvature). ARCSim turns these into the stiffness of
  its discrete hinge energy with factors of its own; we use them as rigidities per width.
- Matsudaira et al. 2015, J. Textile Eng. 61(6) (second-hand, via ``FABRICS.md``): KES bending
  rigidity B and weight W of a cotton broadcloth and a polyester tropical.
- Penava et al. 2014 (second-hand, via ``FABRICS.md``): a woven cotton with E_x = 32.6 MPa,
  E_y = 12.4 MPa at thickness 0.318 mm, i.e. tensile stiffness E t of 10.4 and 3.9 kN/m; used as
  the membrane stiffness of the KES-based presets, which have no tensile measurement.
- Feng et al. 2022, ACM Trans. Graph. (a drape-tester dataset of 618 fabrics): median density
  0.197 kg/m^2, median warp bending stiffness 1.38e-5 N m, range 3.4e-7 to 2.7e-4 N m.
- J. Textiles 2016, article 4614168, Table 5: KES of denims, B 0.144 to 0.227 gf cm^2/cm,
  G 1.5 to 3.4 gf/(cm deg); the low end of that shear range is the assumed shear stiffness of the
  presets without a shear measurement.
"""

from __future__ import annotations

import difflib
import math
import numbers
from dataclasses import dataclass

from .errors import MaterialError
from .orthotropic import OrthotropicMaterial

__all__ = ["FABRICS", "FENG_2022", "Fabric", "fabric", "from_kes", "KES"]

# KES-FB units in SI (FABRICS.md; gf = 9.80665e-3 N)
KES = {
    "B": 9.80665e-5,  # 1 gf cm^2/cm = 9.80665e-5 N m (bending rigidity per width)
    "G": 0.980665 * 180.0 / math.pi,  # 1 gf/(cm deg) = 56.19 N/m per radian (shear stiffness)
    "W": 0.01,  # 1 mg/cm^2 = 0.01 kg/m^2 (areal density)
    "Fm": 500 * 0.980665,  # KES-FB1's maximum tensile load, 500 gf/cm = 490.3 N/m
}
FENG_2022 = {"density_median": 0.197, "bending_median": 1.38e-5, "bending_range": (3.4e-7, 2.7e-4)}
# membrane stiffness of the presets without a tensile measurement: Penava et al. 2014's cotton
_PENAVA_MEMBRANE = (32.6e6 * 0.318e-3, 12.4e6 * 0.318e-3)
_ASSUMED_SHEAR_KES = 1.5  # gf/(cm deg), the low end of the J. Textiles 2016 denim range


@dataclass(frozen=True)
class Fabric:
    """A fabric's measured constants (SI).

    density [kg/m^2]; membrane (warp, weft, shear) [N/m]; bending (warp, weft, bias) [N m];
    membrane_coupling [N/m]; source: where the numbers come from; notes: what was assumed."""

    name: str
    description: str
    density: float
    membrane: tuple
    bending: tuple
    source: str
    membrane_coupling: float = 0.0
    notes: str = ""

    def __post_init__(self):
        try:
            self.material()
        except MaterialError as exc:
            raise MaterialError(f"fabric {self.name!r}: {exc}") from None

    def material(self, angle=0.0):
        """The :class:`OrthotropicMaterial`, its warp at ``angle`` [deg] from a1."""
        return OrthotropicMaterial(self.membrane, self.bending, angle=angle, membrane_coupling=self.membrane_coupling)

    def bending_length(self, gravity=9.80665):
        """Peirce's bending length c = (B_warp / (W g))^(1/3) [m] along the warp."""
        return (self.bending[0] / (self.density * gravity)) ** (1.0 / 3.0)

    def describe(self):
        """Several lines: values with units, and sources."""
        cw, cf, cs = self.membrane
        bw, bf, bb = self.bending
        lines = [
            f"{self.name}: {self.description}",
            f"  areal density {self.density:.4g} kg/m^2; bending length (warp) {1e3 * self.bending_length():.3g} mm",
            f"  membrane stiffness warp {cw:.4g}, weft {cf:.4g}, shear {cs:.4g} N/m"
            + (f", warp-weft coupling {self.membrane_coupling:.4g} N/m" if self.membrane_coupling else ""),
            f"  bending rigidity warp {bw:.4g}, weft {bf:.4g}, bias {bb:.4g} N m",
            f"  source: {self.source}",
        ]
        if self.membrane_coupling == 0.0:
            eta, xi = self.material().simplified_constants()
            lines.append(
                "  the paper's simplified model (weave along a1, flat sheet parametrised by length): eta = ("
                + ", ".join(f"{v:.4g}" for v in eta)
                + ") N/m, xi = ("
                + ", ".join(f"{v:.4g}" for v in xi)
                + ") N m"
            )
        else:
            lines.append("  (its warp-weft coupling has no counterpart in the simplified model: orthotropic only)")
        if self.notes:
            lines.append(f"  assumed: {self.notes}")
        return "\n".join(lines)


_WANG = "Wang, O'Brien & Ramamoorthi 2011 (ACM TOG 30(4)), ARCSim materials/{}.json"
# name: (description, density, stretching row 0 (k0, k1, k2, k3), bending column 0 (0, 45, 90 deg))
_WANG_DATA = {
    "ivory-rib-knit": ("underwear, 95 % cotton 5 % spandex", 0.276, (42.871021, -0.234556, 65.166023, 83.175644), (46.237591e-6, 30.015930e-6, 32.243889e-6)),
    "pink-ribbon-brown": ("blanket, 100 % polyester", 0.228, (151.503906, 106.028160, 244.830673, 30.250183), (117.070122e-6, 87.509773e-6, 59.774277e-6)),
    "white-dots-on-blk": ("tablecloth, 100 % polyester", 0.128, (2002.08618, 0.345588, 2027.48559, 19.189022), (51.713814e-6, 40.659470e-6, 31.282822e-6)),
    "navy-sparkle-sweat": ("sweater, 96 % polyester 4 % spandex", 0.224, (12.486332, -19.875324, 3.272434, 17.616289), (59.469658e-6, 40.072277e-6, 45.625023e-6)),
    "camel-ponte-roma": ("jacket, 60 % polyester 40 % rayon", 0.284, (31.146198, -12.802702, 44.028667, 31.896357), (36.348366e-6, 33.013252e-6, 37.157593e-6)),
    "gray-interlock": ("t-shirt, 60 % cotton 40 % polyester", 0.187, (16.593832, -14.695990, 34.477123, 36.860302), (23.191698e-6, 24.749964e-6, 14.267624e-6)),
    "11oz-black-denim": ("jeans, 99 % cotton 1 % spandex", 0.324, (205.352005, 10.234077, 1013.88629, 53.387184), (64.196457e-6, 73.384567e-6, 96.951576e-6)),
    "white-swim-solid": ("swimsuit, 87 % nylon 13 % spandex", 0.204, (47.971176, 6.834521, 104.615456, 60.773663), (60.237942e-6, 58.803211e-6, 51.018833e-6)),
    "tango-red-jet-set": ("jacket, 100 % polyester", 0.113, (43.067627, 54.373299, 171.424835, 14.314700), (14.293814e-6, 21.951700e-6, 20.345654e-6)),
    "royal-target": ("pants, 65 % cotton 35 % polyester", 0.220, (2016.55456, 9.170511, 2034.97644, 104.759674), (125.409805e-6, 107.997696e-6, 125.409805e-6)),
}  # fmt: skip


def _wang(name):
    description, density, (k0, k1, k2, k3), (b0, b45, b90) = _WANG_DATA[name]
    return Fabric(
        name,
        description,
        density,
        (2.0 * k0, 2.0 * k2, k3 / 2.0),
        (b0, b90, b45),
        _WANG.format(name),
        membrane_coupling=2.0 * max(k1, 0.0),
        notes="zero-strain stiffness (ARCSim row 0) and the smallest-curvature bending sample",
    )


def _positive(name, value, unit):
    if isinstance(value, bool) or not isinstance(value, numbers.Real) or not math.isfinite(value) or value <= 0:
        raise MaterialError(f"from_kes: {name} must be a finite number > 0 [{unit}], got {value!r}")
    return float(value)


def from_kes(
    name="kes-fabric",
    *,
    B,
    W,
    G=None,
    B_weft=None,
    B_bias=None,
    EMT=None,
    membrane=None,
    description="",
    source="KES-FB measurements",
):
    """A :class:`Fabric` from Kawabata (KES-FB) values.

    B: bending rigidity [gf cm^2/cm] (warp, or the warp-weft mean KES reports); B_weft, B_bias
    [gf cm^2/cm] (default B: no anisotropy measured); W: weight [mg/cm^2]; G: shear rigidity
    [gf/(cm deg)] (default 1.5, assumed); EMT: extension at KES-FB1's 500 gf/cm [%], one number or
    (warp, weft), mapped to the secant tensile stiffness 500 gf/cm / EMT; membrane: (warp, weft)
    tensile stiffness [N/m] instead of EMT (default: Penava et al. 2014's cotton, 10.4 and
    3.9 kN/m, assumed). Negative, zero or non-finite values are refused, naming the value."""
    notes = []
    bw = _positive("B", B, "gf cm^2/cm") * KES["B"]
    bf = bw if B_weft is None else _positive("B_weft", B_weft, "gf cm^2/cm") * KES["B"]
    bb = (bw + bf) / 2 if B_bias is None else _positive("B_bias", B_bias, "gf cm^2/cm") * KES["B"]
    if B_weft is None:
        notes.append("weft bending = warp")
    if B_bias is None:
        notes.append("bias bending = mean of warp and weft")
    density = _positive("W", W, "mg/cm^2") * KES["W"]
    if G is None:
        notes.append(f"shear rigidity G = {_ASSUMED_SHEAR_KES} gf/(cm deg) (J. Textiles 2016 denim, low end)")
        G = _ASSUMED_SHEAR_KES
    shear = _positive("G", G, "gf/(cm deg)") * KES["G"]
    if EMT is not None and membrane is not None:
        raise MaterialError("from_kes: give EMT or membrane, not both")
    if EMT is not None:
        emt = (EMT, EMT) if isinstance(EMT, numbers.Real) else tuple(EMT)
        if len(emt) != 2:
            raise MaterialError(f"from_kes: EMT must be one number or (warp, weft) [%], got {EMT!r}")
        cw, cf = (KES["Fm"] / (_positive("EMT", e, "%") / 100.0) for e in emt)
    elif membrane is not None:
        m = tuple(membrane) if not isinstance(membrane, numbers.Real) else (membrane, membrane)
        if len(m) != 2:
            raise MaterialError(f"from_kes: membrane must be (warp, weft) [N/m], got {membrane!r}")
        cw, cf = (_positive("membrane", v, "N/m") for v in m)
    else:
        cw, cf = _PENAVA_MEMBRANE
        notes.append("membrane stiffness of Penava et al. 2014's cotton (10.4 / 3.9 kN/m)")
    return Fabric(name, description, density, (cw, cf, shear), (bw, bf, bb), source, notes="; ".join(notes))


def _presets():
    out = {name: _wang(name) for name in _WANG_DATA}
    out["cotton-broadcloth"] = from_kes(
        "cotton-broadcloth",
        B=0.118,
        W=12.38,
        description="cotton broadcloth (drape coefficient 82.9 %, 2 nodes on a 30 cm specimen)",
        source="Matsudaira et al. 2015, J. Textile Eng. 61(6) (second-hand): B 0.118 gf cm^2/cm, W 12.38 mg/cm^2",
    )
    out["polyester-tropical"] = from_kes(
        "polyester-tropical",
        B=0.077,
        W=11.65,
        description="polyester tropical (drape coefficient 50.7 %, 5 nodes on a 30 cm specimen)",
        source="Matsudaira et al. 2015, J. Textile Eng. 61(6) (second-hand): B 0.077 gf cm^2/cm, W 11.65 mg/cm^2",
    )
    median = FENG_2022["bending_median"] / KES["B"]
    out["feng-2022-median"] = from_kes(
        "feng-2022-median",
        B=median,
        W=FENG_2022["density_median"] / KES["W"],
        description="the median fabric of a 618-fabric drape dataset",
        source="Feng et al. 2022 (ACM TOG): median density 0.197 kg/m^2, median warp bending 1.38e-5 N m",
    )
    return out


FABRICS = _presets()


def fabric(name):
    """The preset ``name`` (see ``FABRICS``); an unknown name is refused with the closest one."""
    if isinstance(name, str) and name in FABRICS:
        return FABRICS[name]
    close = difflib.get_close_matches(str(name), list(FABRICS), n=1)
    hint = f" (did you mean {close[0]!r}?)" if close else ""
    raise MaterialError(f"no fabric {name!r}{hint}; known: {', '.join(sorted(FABRICS))} (cosserat-fem fabrics)")
