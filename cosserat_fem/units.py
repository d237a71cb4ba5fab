"""Unit systems of scenarios: "SI" (metres, kilograms, seconds) or "paper" (the paper's
dimensionless constants, which name no units). Used to print quantities with their units."""

from __future__ import annotations

__all__ = ["UNIT_SYSTEMS", "DEFAULT_SYSTEM", "units_of", "with_unit"]

# a scenario file without [units] is taken as "paper": every scenario written before units
# existed uses the paper's dimensionless constants (docs/fabrics.md)
DEFAULT_SYSTEM = "paper"

UNIT_SYSTEMS = {
    "SI": {
        "length": "m",
        "area": "m^2",
        "mass": "kg",
        "time": "s",
        "energy": "J",
        "force": "N",
        "stretch constant": "N/m",
        "bending constant": "N m",
        "areal density": "kg/m^2",
    },
    "paper": {},  # dimensionless: quantities print as bare numbers
}


def units_of(system):
    """The summary.json entry of a unit system: its name and the unit of each kind."""
    out = {"system": system}
    out.update(UNIT_SYSTEMS[system])
    if system == "paper":
        out["note"] = "the paper's dimensionless constants: no units"
    return out


def with_unit(value, kind, system, fmt=".4g"):
    """'1.23 m' in SI, '1.23' in the paper's system."""
    unit = UNIT_SYSTEMS[system].get(kind)
    text = format(value, fmt)
    return f"{text} {unit}" if unit else text
