"""The ``cosserat-fem fabrics`` and ``cosserat-fem calibrate cantilever`` commands."""

from __future__ import annotations

__all__ = ["add_commands"]


def _fabrics(args):
    from .fabrics import FABRICS, fabric

    names = [args.name] if args.name else sorted(FABRICS)
    for i, name in enumerate(names):
        print(("\n" if i else "") + fabric(name).describe())
    if not args.name:
        print(
            '\nuse one in a scenario: [units] system = "SI" and [material] fabric = "NAME" (angle = weave angle, deg)'
        )
    return 0


def _calibrate(args):
    from .cantilever import calibrate_cantilever

    result = calibrate_cantilever(args.overhang, args.angle, args.areal_density, gravity=args.gravity)
    print(result.summary())
    return 0


def add_commands(sub):
    """Add the subcommands to the CLI's subparsers ``sub``."""
    fab = sub.add_parser("fabrics", help="list the measured fabric presets with their values and sources")
    fab.add_argument("name", nargs="?", default=None, help="show one fabric only")
    fab.set_defaults(func=_fabrics)

    cal = sub.add_parser("calibrate", help="material constants from a fabric test")
    tests = cal.add_subparsers(dest="test", required=True)
    cant = tests.add_parser(
        "cantilever",
        help="bending rigidity from the cantilever test (ASTM D1388, BS 3356): exact heavy elastica and Peirce",
    )
    cant.add_argument("--overhang", type=float, required=True, metavar="L", help="overhanging length [m]")
    cant.add_argument(
        "--angle", type=float, required=True, metavar="THETA", help="chord angle below the horizontal [deg] (41.5)"
    )
    cant.add_argument("--areal-density", type=float, required=True, metavar="W", help="areal density [kg/m^2]")
    cant.add_argument("--gravity", type=float, default=9.80665, help="[m/s^2] (default 9.80665)")
    cant.set_defaults(func=_calibrate)
