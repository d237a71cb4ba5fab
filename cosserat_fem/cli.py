"""The ``cosserat-fem`` command line."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from .errors import CosseratError

__all__ = ["main"]


def _demo(args):
    import numpy as np

    from .examples import RollUp
    from .render import render_png

    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    example = RollUp(args.k, nodes=(args.nodes, 3))
    print(f"roll-up of a cantilever strip: k = {args.k}, {example.shell!r}")
    stages = {}

    def keep(step):  # the converged load steps nearest to quarter turns, for the picture
        if step["converged"]:
            for q in (0.25, 0.5, 0.75):
                if abs(step["load_factor"] - q) < abs(stages.get(q, (9.0, None))[0] - q):
                    stages[q] = (step["load_factor"], step["dofs"])

    state = example.solve(progress=keep)
    tip = example.tip(state)
    exact = example.exact_tip()
    err = float(np.hypot(*(tip - exact))) / example.length
    print(f"  {state.record.summary()}")
    print(
        f"  tip (x, z) = ({tip[0]:.5f}, {tip[1]:.5f}); closed form ({exact[0]:.5f}, {exact[1]:.5f}); "
        f"error {100 * err:.3f} % of L"
    )
    ghosts = [example.shell.rest_dofs] + [dofs for _, dofs in stages.values() if dofs is not None]
    png = render_png(
        example.shell,
        state,
        out / "rollup.png",
        ghosts=ghosts,
        title=f"roll-up of a clamped strip by an end moment, k = {args.k:g} (grey: load steps)",
        camera=[(4.0, -26.0, 9.0), (3.0, 0.5, 2.5), (0.0, 0.0, 1.0)],
    )
    print(f"  picture: {png}")
    return 0


def main(argv=None):
    parser = argparse.ArgumentParser(prog="cosserat-fem", description=__doc__)
    parser.add_argument("--debug", action="store_true", help="show tracebacks")
    sub = parser.add_subparsers(dest="command", required=True)
    demo = sub.add_parser("demo", help="a built-in static example (roll-up of a strip) with a picture")
    demo.add_argument("--k", type=float, default=1.0, help="moment as a fraction of the one that closes a circle")
    demo.add_argument("--nodes", type=int, default=25, help="nodes along the strip")
    demo.add_argument("--out", default="results/demo", help="output folder")
    demo.set_defaults(func=_demo)
    args = parser.parse_args(argv)
    try:
        return args.func(args)
    except CosseratError as exc:
        if args.debug:
            raise
        print(f"cosserat-fem: error: {exc}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
