"""The drape calibration's round trip (issue 18): the drape coefficient of a simulated Cusick test
is the 'measurement', and ``calibrate drape``, its evaluations run as sweep points on a local
Dask cluster, must recover the bending rigidity it was simulated with, within 2 % (the issue's).

A 24 cm specimen on an 18 cm disc, a coarse mesh (2.9 cm), at 2.4 times the cotton preset's xi:
stiff enough to droop without folds, so the DC is a smooth function of xi and each drape costs
2 to 6 s of CPU (13 drapes, about 2 minutes on 2 quiet cores). Too long for the test suite, so it
is a study here:

    python validation/calibrate_drape_roundtrip.py [--out DIR]

It prints the recovered xi against the truth and exits 1 when the round trip does not close.
The full validation runs it as its section "calibration" (``python -m validation --only
calibration`` adds it to a report).
"""

from __future__ import annotations

import argparse
import sys
import tempfile
from pathlib import Path

TITLE = "Calibration by drape: the round trip of a simulated drape coefficient (issue 18)"


def section(enabled, out):
    """The validation section (``python -m validation``, label "calibration"): the round trip
    below as one prediction, |recovered xi / truth - 1| < 2 %, with the bracket and evaluations."""
    from .common import Section, bound, failed

    sec = Section(TITLE)
    if not enabled:
        sec.add("Not run in this mode: 13 drapes, about 2 minutes on 2 cores (the full mode runs it).")
        return sec
    r = roundtrip(Path(out) / "calibration-roundtrip", log=lambda s: None, progress=False)
    label = "drape calibration round trip: |recovered xi / truth - 1|"
    if r["error"]:
        sec.checks.append(failed(label, "< 0.02", r["error"]))
        return sec
    sec.checks.append(
        bound(
            label,
            abs(r["error_rel"]),
            below=0.02,
            source="issue 18: the drape calibration recovers a known xi from the DC of a simulated run, within 2 %",
            detail=f"recovered {r['value']:.6g} N m against {r['truth']:.6g}; bracket {r['bracket']}",
        )
    )
    sec.add(
        f"A simulated Cusick test (cotton-broadcloth preset at 2.4 x its xi, 24 cm specimen on an 18 cm disc, "
        f"2.9 cm mesh) gives the 'measured' drape coefficient {100 * r['dc']:.2f} % ({r['nodes']} folds); "
        f"`calibrate drape` (its evaluations run as sweep points on a local Dask cluster of 2 workers) recovers "
        f"xi = {r['value']:.6g} N m against the truth {r['truth']:.6g} N m ({r['error_rel']:+.2e}), bracket "
        f"[{r['bracket'][0]:.6g}, {r['bracket'][1]:.6g}], {r['evaluations']} evaluations. It stays where the "
        "drape does not fold, so the DC is a smooth function of xi; a round trip through fold-count changes is "
        "not made.",
        "",
    )
    return sec


def roundtrip(out, log=print, progress=True):
    """The round trip in folder ``out``: a dict with truth, dc, nodes, value, bracket, error_rel,
    evaluations, converged, summary, and error (None, or why the round trip could not be made)."""
    from distributed import Client

    from cosserat_fem.run import run_scenario
    from cosserat_fem.scenarios import Scenario
    from cosserat_fem.study.calibrate_drape import calibrate_drape, drape_base
    from cosserat_fem.study.cluster import local_cluster
    from cosserat_fem.study.spec import apply

    out = Path(out)
    sizes = {"specimen": 0.24, "disc": 0.18, "size": 0.029}
    base, xi = drape_base("cotton-broadcloth", **sizes)
    truth = 2.4 * xi[0]
    raw = apply(base.raw, "material.xi", [truth, truth * xi[1] / xi[0], truth * xi[2] / xi[0]])
    ref = run_scenario(Scenario.from_dict(raw), out / "truth", render=False, plots=False, progress=False, resume=True)
    dc, nodes = ref["metrics"]["drape_coefficient"], ref["metrics"]["drape_nodes"]
    log(f"truth: xi = {truth:.6g} N m, drape coefficient {dc:.4f}, {nodes} folds")
    result = {"truth": truth, "dc": dc, "nodes": nodes, "error": None}
    if not (0.9 < dc < 0.99 and nodes == 0):
        result["error"] = f"the reference drape folds or does not droop (DC {dc:.4f}, {nodes} folds): the premise fails"
        return result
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
                progress=progress,
                **sizes,
            )
    finally:
        cluster.close()
    result.update(
        value=fit.value,
        bracket=[float(b) for b in fit.bracket],
        error_rel=fit.value / truth - 1,
        evaluations=len(fit.evaluations),
        converged=bool(fit.converged),
        summary=fit.summary(),
    )
    if not (fit.converged and fit.bracket[0] <= truth <= fit.bracket[1]):
        result["error"] = f"the calibration did not bracket the truth: {fit.summary()}"
    return result


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--out", default=None, help="work folder (default: a temporary one)")
    args = parser.parse_args(argv)
    r = roundtrip(Path(args.out) if args.out else Path(tempfile.mkdtemp(prefix="drape-roundtrip-")))
    if r.get("value") is None:
        print(r["error"], file=sys.stderr)
        return 1
    ok = r["error"] is None and abs(r["error_rel"]) < 0.02
    print(
        f"recovered xi = {r['value']:.6g} N m ({r['error_rel']:+.2e} of the truth; tolerance 2 %): "
        f"{'PASS' if ok else 'FAIL'}"
    )
    print(r["summary"])
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
