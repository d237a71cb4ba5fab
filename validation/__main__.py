"""``python -m validation [--quick] [--out DIR] [--sections LABELS] [--quiet]``: run the suite,
print one line per check, write the report, and exit 0 exactly when every prediction holds (1
otherwise). Which checks are predictions, which are measurements beside their diagnosis and
which test the paper's claims: validation/verdicts.py."""

from __future__ import annotations

import argparse
import os
import platform
import sys
import time
from pathlib import Path

# one BLAS thread: the suite runs alongside other work on small machines, and the sparse solves
# gain little from threads at these sizes
for _var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")

from . import (  # noqa: E402
    benchmarks,
    calibrate_drape_roundtrip,
    contact_checks,
    drape,
    energy_checks,
    geometry_checks,
    renders,
    resolved,
    shapes,
)
from .common import SECTION_ORDER  # noqa: E402
from .memo import Memo  # noqa: E402
from .runs import Runner  # noqa: E402
from .verdicts import CLAIMS, DIAGNOSES, classify  # noqa: E402

#: grids and times; the paper's grids are 31 (tablecloths), 30 (handkerchief), 15/20 (flag), 20
#: (folds, creases). Point loads of folds/creases sit on nodes of the 20 and 39 grids only.
CONFIG = {
    "quick": {
        "dt_newmark": 0.1,
        "dt_semi": 0.01,
        "dynamic": [
            ("flag", (8, 15), 2.0),
            ("tablecloth", (11, 16), 1.0),
            ("square-tablecloth", (11, 16), 1.0),
            ("handkerchief", (9, 16), 1.0),
        ],
        "static": [("square-tablecloth", (16, 31))],
        "resolved": [("square-tablecloth", (11, 16), 1.0)],
        # the control of the point-pin diagnosis: on 8 and 15 nodes the paper variant's distance is
        # pre-asymptotic (fitted rate 0.44 with dt_semi 0.01, 0.005 and 0.0025 alike, 8/15/20 nodes
        # too), on 15 and 30 it converges as in the full mode (0.75 to 0.79; measured 2026-12-17)
        "pole": [("flag-pole", (15, 30), 2.0)],
        "symmetry": (16, 1.0, (16, 31)),
        "invariance": [("flag", (8, 15, 20), 2.0)],
        "codazzi": ("flag", (8, 15), 2.0),
        "phi": [("folds", 20, 4.0), ("creases", 20, 4.0)],
        # contact: three scenarios on small grids and short times (the full mode runs every one);
        # no refinement study (its grids would be pre-asymptotic)
        "contact": {
            "crossings": [("handkerchief", 9, 1.0), ("folds", 8, 0.5), ("mesh-drape", 5, 0.5)],
            "refinement": None,
        },
        # FEM and the paper's scheme only: the one-sided folds and creases would take another
        # minute of the test suite (dt 0.01 to t = 4), for renders the full mode makes
        "render_panels": ("fem", "fd:paper"),
        "renders": [
            ("flag", 15, 2.0, None),
            ("tablecloth", 16, 1.0, None),
            ("square-tablecloth", 16, 1.0, None),
            ("handkerchief", 16, 1.0, None),
            ("folds", 20, 4.0, None),
            ("creases", 20, 4.0, None),
            ("square-tablecloth", 31, None, (16, 31)),
        ],
        # none: a drape takes minutes even on the coarsest mesh (the full mode runs them)
        "drape": (),
        "calibration": False,  # 13 drapes, about 2 minutes
    },
    "full": {
        "dt_newmark": 0.1,
        "dt_semi": 0.005,
        "dynamic": [
            ("flag", (15, 20, 30, 40), 2.0),
            ("tablecloth", (16, 31, 61), 1.0),
            ("square-tablecloth", (16, 31, 61), 1.0),
            ("handkerchief", (16, 30, 60), 1.0),
            ("folds", (20, 39), 2.0),
            ("creases", (20, 39), 2.0),
        ],
        "static": [("square-tablecloth", (16, 31, 61))],
        "resolved": [
            ("square-tablecloth", (16, 31, 61), 1.0),
            ("tablecloth", (16, 31, 61), 1.0),
            ("flag", (15, 20, 30, 40), 2.0),
        ],
        "pole": [("flag-pole", (15, 20, 30, 40), 2.0)],
        # the control of the point-load diagnosis (the forces spread over disks), with time steps a
        # quarter of the suite's: at dt 0.1 / 0.005 the time errors are a floor of the paper
        # variant's FD-FEM distance (measured 2026-12-17, folds-patch at t = 0.25, 20 nodes: FEM dt 0.1
        # against 0.025 differ by 0.0057, the paper variant's distance to FEM falls from 0.021 to
        # 0.0084 with both steps quartered; on 39 nodes from 0.017 to 0.0044, rate 0.93)
        "patch": [("folds-patch", (20, 39), 2.0), ("creases-patch", (20, 39), 2.0)],
        "patch_dt": (0.025, 0.00125),
        "symmetry": (31, 1.0, (16, 31, 61)),
        "invariance": [("flag", (15, 20, 40), 2.0), ("handkerchief", (16, 30, 60), 1.0)],
        "codazzi": ("flag", (15, 30), 2.0),
        "phi": [("folds", 20, 8.0), ("creases", 20, 8.0)],
        # contact: every built-in scenario with contact; the tablecloths to t = 6 on 16 x 16 (the SI one
        # to 1 s on 21 x 21) and the handkerchief on 16 x 16 (its 30 x 30 run to t = 20 takes 40
        # minutes); the others as their files
        "contact": {
            "crossings": [
                ("tablecloth", 16, 6.0),
                ("square-tablecloth", 16, 6.0),
                ("tablecloth-si", 21, 1.0),
                ("sphere-drape", None, None),
                ("sliding", None, None),
                ("mesh-drape", None, None),
                ("handkerchief", 16, 20.0),
                ("folds", None, None),
                ("creases", None, None),
                ("flag", None, None),
                ("flag-20", None, None),
                # the SI flag over its first second (its whole run, 3 s, takes hours; it crossed itself
                # from 0.4 s without self-contact, and from 0.55 s with it before the barrier stiffness
                # counted the wind); the curtain's whole 4 s took 44 minutes on 2026-12-18
                ("flag-si", None, 1.0),
                ("curtain", None, None),
            ],
            "refinement": ((11, 16, 21, 31), 1.0),
            # the chord bound and the dip folded into the obstacles' gaps, the proxy refined
            # (docs/contact.md, "The guarantee"; the obstacle scenarios have it in their files, the self-contact ones not)
            "guarantee": True,
        },
        "renders": [
            ("flag", 15, 2.0, None),
            ("tablecloth", 31, 1.0, None),
            ("square-tablecloth", 31, 1.0, None),
            ("handkerchief", 30, 1.0, None),
            ("folds", 20, 8.0, None),
            ("creases", 20, 8.0, None),
            ("square-tablecloth", 61, None, (16, 31, 61)),
        ],
        # mesh sizes [m] of the drape test, coarse to fine (the bending lengths are 19 and 21 mm)
        "drape": (0.05, 0.04, 0.03, 0.02),
        # the drape calibration's round trip (issue 18)
        "calibration": True,
    },
}


#: the labels of the steps, in order (``--only`` and ``--sections`` take them)
LABELS = (
    "benchmarks",
    "energy",
    "fd vs fem",
    "resolved",
    "pole",
    "patch",
    "symmetry",
    "invariance",
    "codazzi",
    "phi",
    "contact",
    "renders",
    "drape",
    "calibration",
)
#: where each mode writes by default: the committed report is the full mode's only
DEFAULT_OUT = {"full": Path(__file__).parent / "report", "quick": Path(__file__).parent / "report-quick"}


def main(argv=None):
    parser = argparse.ArgumentParser(prog="python -m validation", description=__doc__)
    parser.add_argument("--quick", action="store_true", help="reduced grids and durations (a few minutes)")
    parser.add_argument(
        "--out",
        default=None,
        help="report folder (default validation/report for the full mode, validation/report-quick for --quick)",
    )
    parser.add_argument(
        "--only",
        default="",
        help="comma-separated section labels to (re)run, merged into the results.json of a previous run "
        f"(labels: {', '.join(LABELS)})",
    )
    parser.add_argument(
        "--sections",
        default="",
        help="comma-separated section labels to run alone (a partial report; the exit status is theirs)",
    )
    parser.add_argument(
        "--report-only",
        action="store_true",
        help="rewrite README.md from the results.json of a previous run (no computation)",
    )
    parser.add_argument("--quiet", action="store_true", help="no progress lines for the runs")
    parser.add_argument(
        "--jobs",
        type=int,
        default=1,
        help="share the sections out among this many processes (each with the machine's CPUs / jobs kernel "
        "threads); the checks are the same as in one process",
    )
    parser.add_argument(
        "--fresh",
        action="store_true",
        help="recompute the long runs whose results a stopped validation kept in OUT/.memo (by default they are "
        "reused when the code is the same)",
    )
    parser.add_argument("--part", default=None, help=argparse.SUPPRESS)  # a job of --jobs: its sections' file
    args = parser.parse_args(argv)
    if args.jobs < 1:
        parser.error(f"--jobs must be a positive integer, got {args.jobs}")
    mode = "quick" if args.quick else "full"
    out = Path(args.out) if args.out else DEFAULT_OUT[mode]
    if args.report_only:
        return _rewrite(out)
    only = set(args.only.split(",")) if args.only else None
    alone = set(args.sections.split(",")) if args.sections else None
    if only and alone:
        parser.error("--only (merge into a previous run) and --sections (a partial run) exclude each other")
    cfg = CONFIG[mode]
    out.mkdir(parents=True, exist_ok=True)
    start = time.perf_counter()
    log = lambda s: print(s, file=sys.stderr, flush=True)  # noqa: E731
    memo = Memo(out, fresh=args.fresh, log=log)
    runner = Runner(dt_newmark=cfg["dt_newmark"], dt_semi=cfg["dt_semi"], log=log, progress=not args.quiet)
    steps = [
        ("benchmarks", lambda: benchmarks.run(args.quick)),
        ("energy", lambda: energy_checks.energy(args.quick)),
        ("fd vs fem", lambda: shapes.fd_vs_fem(runner, cfg["dynamic"], cfg["static"])),
        ("resolved", lambda: resolved.resolved(runner, cfg["dynamic"], cfg["resolved"])),
        ("pole", lambda: resolved.pole(runner, cfg["pole"])),
        ("patch", lambda: resolved.patch(_runner(cfg.get("patch_dt"), runner, log, args), cfg.get("patch", []))),
        ("symmetry", lambda: shapes.symmetry(runner, *cfg["symmetry"])),
        ("invariance", lambda: shapes.invariance(runner, cfg["invariance"])),
        ("codazzi", lambda: geometry_checks.codazzi(runner, *cfg["codazzi"], every=None, out_dir=out)),
        ("phi", lambda: geometry_checks.phi_effect(runner, cfg["phi"])),
        ("contact", lambda: contact_checks.contact_section(cfg["contact"], memo)),
        ("renders", lambda: renders.renders(runner, cfg["renders"], out, cfg.get("render_panels", renders.PANELS))),
        ("drape", lambda: drape.drape(cfg["drape"], out)),
        ("calibration", lambda: calibrate_drape_roundtrip.section(cfg["calibration"], out)),
    ]
    assert tuple(label for label, _ in steps) == LABELS
    sections = []
    chosen = only or alone
    if chosen:
        unknown = sorted(chosen - set(LABELS))
        if unknown:
            parser.error(f"unknown section label(s) {unknown}; labels: {', '.join(LABELS)}")
        if only and not (out / "results.json").exists():
            parser.error(f"--only merges into {out / 'results.json'}, which does not exist: run without --only first")
        steps = [(label, make) for label, make in steps if label in chosen]
    if args.jobs > 1 and len(steps) > 1:
        from . import jobs

        sections = jobs.run(
            [label for label, _ in steps],
            args.jobs,
            quick=args.quick,
            out=out,
            quiet=args.quiet,
            log=log,
            fresh=args.fresh,
        )
        for c in (c for sec in sections for c in sec.checks):
            print(c.line() + (f"   ({c.detail})" if c.detail and not c.passed else ""), flush=True)
        steps = []
    for k, (label, make) in enumerate(steps):
        log(f"[{time.perf_counter() - start:6.0f} s] section {k + 1}/{len(steps)}: {label}")
        try:
            sec = make()
        except Exception as exc:  # a crashed section is a failed check, not a silent gap
            import traceback

            traceback.print_exc()
            from .common import Section, failed

            sec = Section(label)
            sec.checks.append(failed(f"{label}: section crashed", "runs", f"{type(exc).__name__}: {exc}"))
        for c in sec.checks:
            print(c.line() + (f"   ({c.detail})" if c.detail and not c.passed else ""), flush=True)
        sections.append(sec)
    seconds = time.perf_counter() - start
    if args.part:  # a job of --jobs: the parent writes the report
        from . import jobs

        jobs.save_part(args.part, [label for label, _ in steps], sections)
        return 0
    if only:
        sections, seconds, reruns = _merge(out / "results.json", sections, seconds)
    else:
        reruns = []
    verdict = classify([c for s in sections for c in s.checks])
    jobs = args.jobs  # a merge keeps the previous run's line (its seconds and jobs)
    if only:
        import json

        jobs = json.loads((out / "results.json").read_text())["meta"].get("jobs", 1)
    _save(out / "results.json", sections, mode=mode, seconds=seconds, cfg=cfg, reruns=reruns, jobs=jobs)
    write_report(out / "README.md", sections, mode=mode, seconds=seconds, cfg=cfg, reruns=reruns, jobs=jobs)
    print(_closing_line(verdict) + f", {seconds:.0f} s ({mode} mode); report: {out / 'README.md'}")
    return 0 if verdict.ok else 1


def _runner(dts, default, log, args):
    """The suite's runner, or one with its own time steps (dt_newmark, dt_semi) for a section."""
    if dts is None:
        return default
    return Runner(dt_newmark=dts[0], dt_semi=dts[1], log=log, progress=not args.quiet)


def _closing_line(verdict):
    held = len(verdict.predictions) - len(verdict.failures)
    reproduced = sum(c.passed for c, _ in verdict.claims)
    return (
        f"{held} passed, {len(verdict.failures)} failed (predictions); {len(verdict.measurements)} measurements "
        f"beside their diagnoses; {reproduced} of {len(verdict.claims)} claim checks reproduced"
    )


def _save(path, sections, **meta):
    import json

    data = {
        "meta": meta,
        "sections": [s.to_json() for s in sections],
    }
    path.write_text(json.dumps(data, indent=1, default=float))


def _merge(path, fresh, seconds):
    """Sections of a previous run with the fresh ones in their place (same title), the previous
    run's seconds, and its list of reruns with this one added (titles, date, seconds)."""
    import json

    from .common import Section

    data = json.loads(path.read_text())
    old = [Section.from_json(s) for s in data["sections"]]
    by_title = {s.title: s for s in fresh}
    merged = [by_title.pop(s.title, s) for s in old] + list(by_title.values())
    rerun = {"sections": [s.title for s in fresh], "date": time.strftime("%Y-%m-%d"), "seconds": round(seconds)}
    return merged, data["meta"]["seconds"], data["meta"].get("reruns", []) + [rerun]


def _rewrite(out):
    import json

    from .common import Section

    data = json.loads((out / "results.json").read_text())
    sections = [Section.from_json(s) for s in data["sections"]]
    write_report(out / "README.md", sections, **data["meta"])
    verdict = classify([c for s in sections for c in s.checks])
    print(_closing_line(verdict) + f"; report: {out / 'README.md'} (from {out / 'results.json'})")
    return 0 if verdict.ok else 1


#: what a failing check most likely means: (substring of the check name, note). Interpretations
#: written before the measurements, shown only when such a check fails; they say what was NOT
#: verified.
NOTES = [
    (
        "fd-fem flag t=",
        "The flag hangs from two point pins. A point constraint on a membrane has no "
        "continuum limit (a point has zero capacity: the displacement near a point support grows like "
        "log(1/h)), so near the pins each discretisation converges only logarithmically, each with its own "
        "constant, and the FD-FEM distance need not shrink at a power rate on these grids. This is a "
        "hypothesis consistent with the largest distances lying along the pole edge a2_min between the pins. "
        "Tested in the section on the flag held along its pole: with the two pins replaced by a pinned edge, "
        "everything else equal, the FD-FEM distances shrink at fitted rates 0.78 to 0.94 for all three "
        "variants (measured 2026-12-16), while raising xi changed nothing.",
    ),
    ("finest fem flag t=", "See the note on the flag above (point pins)."),
    (
        "flag t=2.0 xi=",
        "Raising xi until the bending length is resolved left the flag's FD-FEM distances as they were with "
        "the paper's xi (compare the two tables): the unresolved bending length is not what keeps the flag's "
        "shapes apart. The section on the flag held along its pole tests the point pins instead.",
    ),
    (
        "flag-pole",
        "The flag held along its pole has no point support, so the point-pin argument does not apply; "
        "its bending length is below the grid spacing (l_b / h = 0.08 to 0.23, as for the flag), and the "
        "layer along the pole is excluded from the interior by the 15 % band only.",
    ),
    (
        "handkerchief",
        "The handkerchief is held at its centre: one node on some grids, the four or "
        "sixteen nodes of the central box on others (the scenario's box of 4 x 4 length units), so the "
        "support itself changes with the grid, and the point-support argument of the flag applies.",
    ),
    (
        "K stays",
        "The paper gives no number for 'the Gaussian curvature stays'; the criterion used "
        "(int |K| changes less than int |H|) is the weakest reading. Where it fails, the measurement does "
        "not support the claim for that discretisation and time. The other reading, that the folds are "
        "bendings without stretching (K stays at its rest value 0 while H grows), does not hold on this grid "
        "either: measured by hand on 2026-12-16 (20 x 20, t = 8, with the scenario's phi), int |K| / int H^2 "
        "is 0.35 (folds) and 0.33 (creases) for FEM and 0.68 and 0.86 for FD conservative, where a "
        "developable fold has 0 and a sphere 1; the bending length is 1/24 of the spacing, so the folds are "
        "one element wide and not developable at this resolution.",
    ),
    (
        "codazzi",
        "The Codazzi residual did not decrease from the coarse to the fine grid at the final time "
        "for this discretisation.",
    ),
    (
        "paper border band",
        "The band along the paper variant's ill-defined borders shrank under "
        "refinement at this time: the border artefact of the paper's Figure 7 is not visible in the "
        "distance at this (early) time.",
    ),
    (
        "D4",
        "A symmetric discretisation lost its 4-fold symmetry beyond round-off, or the paper's borders "
        "did not break it measurably.",
    ),
    ("cost to 1 %", "The FD reached 1 % error in less time than the FEM."),
    (
        "asymmetric rest state",
        "The continuation reached an asymmetric rest state that is not a stable equilibrium below the "
        "symmetric one: its asymmetry would then come from the solver, not from the physics. (Measured "
        "on 2026-12-16, 61 x 61 FEM: the continuation's state, D4 deviation 2.8 % of the sag, potential "
        "-2267.4, and the symmetric equilibrium, 1e-14, potential -2178.9, both have positive definite "
        "tangents: two stable drapes, the asymmetric one lower.)",
    ),
    (
        "tablecloth t=1.0 fd:",
        "Measured by hand on the square tablecloth at t = 1 (dt = 0.1): the largest interior FD-FEM "
        "difference sits at the first free node beside the table edge (31 x 31: z = -0.185 FEM, -0.285 FD "
        "conservative, sag 0.42), in the bending boundary layer where the cloth leaves the support, whose "
        "width, the bending length sqrt(xi / eta) = 0.17, is 1/24 to 1/6 of the spacing of the 16 to 61 "
        "grids (table in the section on resolved bending lengths); on "
        "the round table the set of held nodes (a staircase disk) also changes irregularly from grid to "
        "grid. The comparison is pre-asymptotic there, not a measured divergence of the schemes.",
    ),
    (
        "folds t=",
        "The folds and creases sheets are driven by node forces, concentrated forces on a membrane whose "
        "continuum response is singular (the displacement under them grows like log(1 / h)): the FD-FEM "
        "distances do not shrink, neither at the compared time nor at the first output time, before the folds "
        "have grown (so the buckling, the first hypothesis, does not explain them). With the same forces "
        "spread over disks of radius 1.5 (the section on folds and creases with spread forces) they shrink at "
        "the predicted rate: measured 2026-12-17, FD conservative against FEM on 20 and 39 nodes, interior "
        "rate 1.9 at t = 2 and 1.8 at the first output time, against -0.71 and -0.88 with the node forces.",
    ),
    ("creases t=", "See the note on the folds."),
    (
        "roll-up k=1.0",
        "Measured: the roll-up's full circle is a saddle of the total potential with this fixed-axis end "
        "moment, not a minimum (13 x 3 FEM tangent: one negative eigenvalue at k = 1, none at k = 0.9; "
        "25 x 3: lowest eigenvalue -0.0166). Energy descent only creeps towards a saddle, so the roll-up "
        "is solved with solve_static(saddles=True), which takes plain Newton steps where they halve the "
        "residual; without it the 49 x 3 FEM reference and the FD strips failed (round-off decided).",
    ),
    (
        "int|H| ratio",
        "With phi != 0 the integral of |H| did not rise over the run with phi = 0 for this discretisation "
        "and time: the paper's claim is not supported by this measurement.",
    ),
    (
        "xi=",
        "With xi raised so that the bending length equals the second-coarsest grid's spacing, the FD-FEM "
        "distance still did not shrink at the bound's rate. The coarsest grid is under-resolved (l_b = h / 2 "
        "there) and the fit includes it, so the grids may still be pre-asymptotic; not verified separately.",
    ),
    (
        "static symmetric",
        "The symmetric equilibria are one branch on every grid, so a distance that does not shrink is not a "
        "change of fold pattern; the table edge's bending boundary layer (l_b / h = 0.04 to 0.17) is "
        "unresolved, as for the dynamic runs (a hypothesis, not verified separately).",
    ),
    (
        "static fd:conservative: interior rate",
        "The 61 x 61 static states of the continuation are asymmetric drapes (a stable equilibrium of lower "
        "potential than the symmetric one, see the symmetry section), so the distance to them does not "
        "shrink.",
    ),
]


#: measured facts about what could not be compared, found while building the suite (see the
#: report of issue 4); shown under the section they concern
LIMITS = {
    "FD against FEM on the paper's scenarios": [
        "Static rest states are compared only for FEM and FD conservative, on the square tablecloth, "
        "by continuation (FD conservative from the flat start on the coarsest grid, each finer grid and "
        "the FEM started from a bicubic spline of the FD solution). Not compared statically, because "
        "they could not be computed: (1) the circular tablecloth: solve_static from the flat start failed "
        "for FD conservative on 16 x 16 (load step cut below 1e-4 at load factor 0.31, the hanging "
        "corners fold) and the FEM failed likewise on the square tablecloth from the flat start (load "
        "factor 0.375); (2) the paper-force variants (paper, one-sided): their force is not the gradient "
        "of an energy and K(r) is not its tangent, so Newton with K(r) did not converge from the "
        "conservative rest state (16 x 16 square tablecloth, 60 iterations per step); the semi-implicit "
        "dynamics from that state with 10x the damping still crept after 40 time units (paper variant: "
        "max speed 0.08, moved 4 length units; one-sided: speed 0.002, moved 0.17). They are compared "
        "dynamically only.",
        "",
    ],
}


def _rerun_line(rerun):
    took = "" if rerun.get("seconds") is None else f" in {rerun['seconds']} s"
    sections = ", ".join(rerun["sections"])
    how = rerun.get("how", "with `--only`")
    return f"- Rerun {how} on {rerun['date']}{took}: {sections}."


#: the question each section answers (the headline table)
QUESTIONS = {
    "Benchmarks: Kirchhoff plates and the roll-up": "Does the FEM reproduce closed forms and published plate values, at its order?",
    "The energy of a prescribed shape: FEM and FD against an independent quadrature of W": "Is the discrete energy the model's W, coupling term and all?",
    "FD against FEM on the paper's scenarios": "Do FEM and the FD reference converge to the same motion where the problem is well-posed?",
    "FD against FEM where the bending length is resolved": "Do they, once the bending length is resolved?",
    "FD against FEM on a flag held along its pole": "Do they, on the flag held along its pole (no point pins)?",
    "FD against FEM on folds and creases with the forces spread over disks": "Do they, on folds and creases with the forces spread over disks (no point loads)?",
    "The border artefact: 4-fold symmetry of the square tablecloth": "Do the symmetric discretisations keep the square tablecloth's 4-fold symmetry?",
    "Mesh invariance of eta, xi, phi": "Do eta, xi, phi give converging shapes on finer grids (no retuning)?",
    "Mainardi-Codazzi residual over time": "Does the Mainardi-Codazzi residual shrink under refinement?",
    "The effect of phi: folds and creases": "What does phi do to folds and creases (the paper's claims)?",
    drape.TITLE: "Does the drape test predict measured drape coefficients and node counts (issue 17)?",
    calibrate_drape_roundtrip.TITLE: "Does the drape calibration recover a known bending rigidity (issue 18)?",
}


def _value(c):
    return "nan" if c.value != c.value else f"{c.value:.4g}"


def _anchor(title):
    import re

    return "#" + re.sub(r"[^a-z0-9 -]", "", title.lower()).replace(" ", "-")


def write_report(path, sections, *, mode, seconds, cfg, reruns=(), jobs=1, note=""):
    """note: how a report assembled from several runs was made (results.json's meta keeps it)."""
    rank = {t: i for i, t in enumerate(SECTION_ORDER)}
    sections = sorted(sections, key=lambda s: rank.get(s.title, len(rank)))
    checks = [c for s in sections for c in s.checks]
    verdict = classify(checks)
    role = {id(c): "prediction" for c in verdict.predictions}
    role.update({id(c): f"measurement ({d.key})" for c, d in verdict.measurements})
    role.update({id(c): f"claim ({key})" for c, key in verdict.claims})
    failures = verdict.failures
    held = len(verdict.predictions) - len(failures)
    lines = [
        "# Validation report",
        "",
        f"Generated by `python -m validation{' --quick' if mode == 'quick' else ''}"
        f"{f' --jobs {jobs}' if jobs > 1 else ''}` ({mode} mode) in "
        f"{seconds:.0f} s on {platform.node() or 'this machine'} ({os.cpu_count()} cores, Python "
        f"{platform.python_version()}). Time steps: Newmark dt = {cfg['dt_newmark']}, semi-implicit dt = "
        f"{cfg['dt_semi']}. FEM and FD conservative use Newmark; FD paper and one-sided use the paper's "
        "semi-implicit step (eq. 34).",
        "",
        *([note, ""] if note else []),
        *[_rerun_line(r) for r in reruns],
        *([""] if reruns else []),
        (
            f"**Every prediction holds: {held} of {len(verdict.predictions)}.**"
            if not failures
            else f"**{len(failures)} of {len(verdict.predictions)} predictions FAIL** (a defect, or a diagnosis "
            "without its control)."
        )
        + f" Beside them, {len(verdict.measurements)} measurements of comparisons that are ill-posed on these "
        f"grids, each with the diagnosis and the measured control that explain it, and {len(verdict.claims)} "
        "checks of the paper's own claims. A prediction is what the theory says for a well-posed problem (its "
        "failure means a defect); tolerances come from the discretisation orders and the solver tolerances (each "
        "section says which), not from the measured numbers. `python -m validation` exits 0 exactly when every "
        "prediction holds. What is a prediction, a measurement or a claim: `validation/verdicts.py`.",
        "",
        "## Headline",
        "",
        "| question | verdict | evidence |",
        "|---|---|---|",
    ]
    for s in sections:
        if not s.checks:
            continue
        mine = [c for c in s.checks if role[id(c)] == "prediction"]
        bad = [c for c in mine if not c.passed]
        moved = [c for c in s.checks if role[id(c)].startswith("measurement")]
        claimed = [c for c in s.checks if role[id(c)].startswith("claim")]
        if mine:
            answer = "yes" if not bad else f"**NO: {len(bad)} of {len(mine)} predictions fail**"
        else:
            answer = "see the paper's claims" if claimed else "measured only"
        evidence = [f"{len(mine) - len(bad)} of {len(mine)} predictions hold"] if mine else []
        if moved:
            keys = sorted({role[id(c)][13:-1] for c in moved})
            evidence.append(f"{len(moved)} measurements ({', '.join(keys)})")
        if claimed:
            evidence.append(f"{sum(c.passed for c in claimed)} of {len(claimed)} claim checks reproduced")
        if bad:
            evidence.append("failing: " + "; ".join(f"`{c.name}` {_value(c)} (tol {c.tolerance})" for c in bad[:3]))
        lines.append(
            f"| {QUESTIONS.get(s.title, s.title)} | {answer} | {', '.join(evidence)}; [section]({_anchor(s.title)}) |"
        )
    applied = [d for d in DIAGNOSES if verdict.controls[d.key][1]]  # every variant's control holds
    lines.append(
        f"| Is each ill-posed comparison explained by a measured control? | "
        f"{'yes' if len(applied) == len(DIAGNOSES) else f'{len(applied)} of {len(DIAGNOSES)} diagnoses have their control'} | "
        f"{len(verdict.measurements)} measurements under {len(applied)} diagnoses; "
        "[measurements](#measurements-beside-their-diagnoses) |"
    )
    lines.append(
        f"| Does the paper's model do what the paper claims? | "
        f"{sum(c.passed for c, _ in verdict.claims)} of {len(verdict.claims)} claim checks reproduced | "
        "[the paper's claims](#the-papers-claims-reproduced-or-not) |"
    )
    lines.append("")
    if failures:
        lines += ["## Predictions that fail", "", "| check | measured | tolerance | source |", "|---|---|---|---|"]
        lines += [f"| {c.name} | {_value(c)} | {c.tolerance} | {c.source}; {c.detail} |" for c in failures]
        lines.append("")
        notes = [(key, note) for key, note in NOTES if any(key in c.name for c in failures)]
        if notes:
            lines += ["What these failures may mean (notes written before the measurements):", ""]
            for key, note in notes:
                names = ", ".join(f"`{c.name}`" for c in failures if key in c.name)
                lines += [f"- {names}: {note}", ""]
    lines += _measurements(verdict)
    lines += _claims(verdict)
    lines += [
        "## All checks",
        "",
        "| check | role | measured | tolerance | result | source |",
        "|---|---|---|---|---|---|",
    ]
    for c in checks:
        note = c.source + (f"; {c.detail}" if c.detail else "")
        result = "PASS" if c.passed else ("**FAIL**" if role[id(c)] == "prediction" else "not met")
        lines.append(f"| {c.name} | {role[id(c)]} | {_value(c)} | {c.tolerance} | {result} | {note} |")
    lines.append("")
    for s in sections:
        lines += [f"## {s.title}", ""] + s.text + [""] + LIMITS.get(s.title, [])
    path.write_text("\n".join(lines))


def _measurements(verdict):
    lines = [
        "## Measurements beside their diagnoses",
        "",
        "Comparisons whose continuum problem is ill-posed on these grids (or that measure the machine), moved out "
        "of the predictions because a measured control in the suite shows the cause. A diagnosis whose control is "
        "missing or fails moves nothing: its items stay predictions.",
        "",
    ]
    for d in DIAGNOSES:
        found, holds = verdict.controls[d.key]
        items = [c for c, dd in verdict.measurements if dd.key == d.key]
        lines += [f"### {d.key}", "", d.cause, ""]
        if not found:
            lines += [f"Control ({d.control_text}): **not measured in this run**, so the diagnosis is not applied.", ""]
            continue
        state = (
            "holds"
            if holds
            else "**does not hold for every variant**: the diagnosis is applied only to the items whose own "
            "variant's control holds"
        )
        lines += [f"Control ({d.control_text}): {state}.", ""]
        lines += ["| control check | measured | tolerance | result |", "|---|---|---|---|"]
        lines += [f"| {c.name} | {_value(c)} | {c.tolerance} | {'PASS' if c.passed else '**FAIL**'} |" for c in found]
        lines.append("")
        if items:
            lines += [f"Items moved ({len(items)}):", "", "| measurement | measured | would-be tolerance | met |"]
            lines += ["|---|---|---|---|"]
            lines += [f"| {c.name} | {_value(c)} | {c.tolerance} | {'yes' if c.passed else 'no'} |" for c in items]
            lines.append("")
    return lines


def _claims(verdict):
    lines = [
        "## The paper's claims, reproduced or not",
        "",
        "What the paper says of its model and scheme, tested on the paper's scenarios. A claim not reproduced "
        "is a finding about the paper, not a defect of this code, and does not set the exit status.",
        "",
        "| claim | reproduced | checks |",
        "|---|---|---|",
    ]
    for key, claim, _ in CLAIMS:
        mine = [c for c, k in verdict.claims if k == key]
        if not mine:
            lines.append(f"| {claim} | not tested in this run | |")
            continue
        yes = sum(c.passed for c in mine)
        answer = "yes" if yes == len(mine) else ("no" if yes == 0 else f"in {yes} of {len(mine)}")
        detail = "; ".join(f"`{c.name}` {_value(c)} ({'yes' if c.passed else 'no'})" for c in mine)
        lines.append(f"| {claim} | {answer} | {detail} |")
    lines += [
        "",
        "The paper's claim that eta, xi, phi need no retuning when the mesh changes is tested by the mesh "
        "invariance section, whose checks are predictions (convergence under refinement).",
        "",
    ]
    return lines


if __name__ == "__main__":
    sys.exit(main())
