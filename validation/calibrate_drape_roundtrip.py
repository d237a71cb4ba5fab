"""The drape calibration's round trip (issue 18): the drape coefficient of a simulated Cusick test
is the 'measurement', and ``calibrate drape``, its evaluations run as sweep points on a local
Dask cluster, must recover the bending rigidity it was simulated with, within 2 % (the issue's).

A 24 cm specimen on an 18 cm disc, a coarse mesh (2.9 cm), at 2.4 times the cotton preset's xi:
stiff enough to droop without folds, so the DC is a smooth function of xi and each drape costs
2 to 6 s of CPU (13 drapes, about 2 minutes on 2 quiet cores). Too long for the test suite, so it
is a study here:

    python validation/calibrate_drape_roundtrip.py [--out DIR]

It prints the recovered xi against the truth and exits 1 when the round trip does not close.
"""

from __future__ import annotations

import argparse
import sys
import tempfile
from pathlib import Path


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--out", default=None, help="work folder (default: a temporary one)")
    args = parser.parse_args(argv)
    from distributed import Client

    from cosserat_fem.run import run_scenario
    from cosserat_fem.scenarios import Scenario
    from cosserat_fem.study.calibrate_drape import calibrate_drape, drape_base
    from cosserat_fem.study.cluster import local_cluster
    from cosserat_fem.study.spec import apply

    out = Path(args.out) if args.out else Path(tempfile.mkdtemp(prefix="drape-roundtrip-"))
    sizes = {"specimen": 0.24, "disc": 0.18, "size": 0.029}
    base, xi = drape_base("cotton-broadcloth", **sizes)
    truth = 2.4 * xi[0]
    raw = apply(base.raw, "material.xi", [truth, truth * xi[1] / xi[0], truth * xi[2] / xi[0]])
    ref = run_scenario(Scenario.from_dict(raw), out / "truth", render=False, plots=False, progress=False)
    dc, nodes = ref["metrics"]["drape_coefficient"], ref["metrics"]["drape_nodes"]
    print(f"truth: xi = {truth:.6g} N m, drape coefficient {dc:.4f}, {nodes} folds")
    if not (0.9 < dc < 0.99 and nodes == 0):
        print("the reference drape folds or does not droop: the round trip's premise fails", file=sys.stderr)
        return 1
    cluster, _ = local_cluster(workers=2, threads=1)
    try:
        with Client(cluster) as client:
            client.wait_for_workers(2)
            fit = calibrate_drape(
                dc,
                "cotton-broadcloth",
                out=out / "cal",
                bounds=(1.5 * xi[0], 4.0 * xi[0]),
                rtol=0.01,
                scheduler=client,
                progress=True,
                **sizes,
            )
    finally:
        cluster.close()
    error = fit.value / truth - 1
    ok = fit.converged and fit.bracket[0] <= truth <= fit.bracket[1] and abs(error) < 0.02
    print(f"recovered xi = {fit.value:.6g} N m ({error:+.2e} of the truth; tolerance 2 %): {'PASS' if ok else 'FAIL'}")
    print(fit.summary())
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
