"""``cosserat-fem calibrate drape``: the bending rigidity that reproduces a measured drape
coefficient, by the bracketing search of :func:`~cosserat_fem.study.calibrate.calibrate` over
drape tests (the built-in ``cusick`` scenario, ``cosserat_fem.cli_drape``) run as sweep points.

The fabric preset gives the start: its material in the paper's simplified model (eta, xi, phi
= 0; exact for a weave along a1 without warp-weft coupling, ``OrthotropicMaterial.
simplified_constants``), with xi = (B_warp / 6, D_twist, B_weft / 6) [N m]. The search is over
``material.xi``'s first entry; the other two keep their ratios to it (the fabric's anisotropy and
twist), so the whole bending rigidity is scaled. The membrane (eta) and the mass stay the
preset's.
"""

from __future__ import annotations

from ..errors import StudyError

__all__ = ["calibrate_drape", "drape_base"]


def drape_base(fabric_name, *, specimen=0.30, disc=0.18, size=None, imperfection=None):
    """(scenario, xi): the drape test of the preset in the simplified model, and its xi triple."""
    from ..cli_drape import drape_scenario
    from ..fabrics import fabric
    from ..scenarios import Scenario

    preset = drape_scenario(fabric_name, specimen=specimen, disc=disc, size=size, imperfection=imperfection)
    eta, xi = fabric(fabric_name).material().simplified_constants()
    data = dict(preset.raw)
    data["material"] = {"model": "simplified", "eta": list(eta), "xi": list(xi), "phi": 0.0}
    data["body"] = dict(data.get("body", {}), mass=preset.mass)
    return Scenario.from_dict(data, origin=preset.source), tuple(xi)


def calibrate_drape(
    measured_dc,
    fabric_name,
    *,
    out,
    vary="material.xi",
    bounds=None,
    specimen=0.30,
    disc=0.18,
    size=None,
    imperfection=None,
    rtol=0.01,
    max_rounds=8,
    **options,
):
    """The :class:`~cosserat_fem.study.calibrate.Calibration` of ``material.xi`` (its first
    entry, B_warp / 6 [N m]; the others scaled with it) at which the drape test of
    ``fabric_name`` gives the drape coefficient ``measured_dc`` (a fraction, 0 < DC < 1).
    bounds: (low, high) of that entry [N m] (default 1/8 to 8 times the preset's); a log-scale
    search. ``options`` go to :func:`calibrate` (per_round, scheduler, workers, threads,
    progress, stream, timeout, overwrite)."""
    from .calibrate import calibrate

    if vary != "material.xi":
        raise StudyError(
            f"calibrate drape varies the bending rigidity, material.xi; got --vary {vary!r} "
            "(other fields: cosserat-fem calibrate scenario ... --metric drape_coefficient)"
        )
    if isinstance(measured_dc, bool) or not isinstance(measured_dc, (int, float)) or not 0 < measured_dc < 1:
        raise StudyError(
            f"--measured-dc must be a drape coefficient between 0 and 1 (a fraction: 0.62 for 62 %), got {measured_dc!r}"
        )
    base, xi = drape_base(fabric_name, specimen=specimen, disc=disc, size=size, imperfection=imperfection)
    lo, hi = (xi[0] / 8.0, xi[0] * 8.0) if bounds is None else bounds
    ratios = (1.0, xi[1] / xi[0], xi[2] / xi[0])

    def triple(x):
        return [float(x) * r for r in ratios]

    return calibrate(
        base,
        "material.xi",
        (lo, hi),
        "drape_coefficient",
        float(measured_dc),
        out=out,
        scale="log",
        rtol=rtol,
        max_rounds=max_rounds,
        values_of=triple,
        **options,
    )
