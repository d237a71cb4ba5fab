"""The validation suite's quick mode runs end to end (as CI runs it) and shows what issues 4 and
19 ask of it: every prediction holds (exit status 0), among them every benchmark within its
tolerance and the symmetric discretisations keeping the square tablecloth's 4-fold symmetry,
while the paper's borders break it; the measurements moved out of the predictions each have a
control that holds; and a known defect injected into a copy of the code (a wrong sign of the
stretch-bend coupling term) makes the suite exit 1."""

import json
import os
import shutil
import subprocess
import sys
from pathlib import Path

from validation.common import SECTION_ORDER

ROOT = Path(__file__).resolve().parents[1]
SECTIONS = set(SECTION_ORDER)  # every step's section, once


def test_quick_validation_runs_and_shows_the_claims(tmp_path):
    out = tmp_path / "report"
    result = subprocess.run(
        # two processes (the sections shared out, validation/jobs.py): the checks are those of one process
        [sys.executable, "-m", "validation", "--quick", "--jobs", "2", "--out", str(out)],
        cwd=ROOT,
        capture_output=True,
        text=True,
        timeout=1800,
    )
    data = json.loads((out / "results.json").read_text())
    failing = [c["name"] for s in data["sections"] for c in s["checks"] if not c["passed"]]
    assert result.returncode == 0, (result.stdout.splitlines()[-1:], failing, result.stderr[-2000:])
    assert {s["title"] for s in data["sections"]} == SECTIONS
    checks = {c["name"]: c for s in data["sections"] for c in s["checks"]}
    assert not [n for n in checks if "section crashed" in n], result.stderr[-3000:]
    report = (out / "README.md").read_text()
    assert "| question | verdict | evidence |" in report and "## The paper's claims, reproduced or not" in report
    assert "**Every prediction holds" in report
    # every moved item is listed under its diagnosis with its control, and the control holds
    from validation.common import Check
    from validation.verdicts import classify

    every = [Check(**c) for s in data["sections"] for c in s["checks"]]
    verdict = classify(every)
    assert verdict.ok and verdict.measurements
    for c, d in verdict.measurements:
        own = d.controls(every, c.name)  # the controls of the item's own variant
        assert own and all(k.passed for k in own), (c.name, d.key)
        assert f"| {c.name} |" in report.split(f"### {d.key}")[1].split("###")[0]
    assert len(list(out.glob("render-*.png"))) >= 6

    benchmarks = next(s for s in data["sections"] if s["title"].startswith("Benchmarks"))["checks"]
    timing = [c["name"] for c in benchmarks if c["name"].startswith("cost to 1 %")]  # a measurement (a timing)
    assert benchmarks and all(c["passed"] for c in benchmarks if c["name"] not in timing)
    assert {c.name for c, d in verdict.measurements if d.key == "a timing"} == set(timing)
    for name, c in checks.items():  # the border artefact: kept by FEM and FD one-sided, shown by the paper's borders
        if name.startswith("D4 deviation"):
            assert c["passed"], (name, c["value"], c["tolerance"])
    assert any(n.startswith("D4 deviation fd:paper") for n in checks)
    print(result.stdout.splitlines()[-1])


def test_jobs_keep_bundles_together_balance_and_keep_step_order():
    from validation.__main__ import LABELS
    from validation.jobs import BUNDLES, COST, shares

    for mode in ("quick", "full"):
        for jobs in (1, 2, 3, 20):
            groups = shares(list(LABELS), jobs, mode)
            assert sorted(x for g in groups for x in g) == sorted(LABELS)  # each section once
            assert len(groups) <= jobs
            for g in groups:
                assert g == sorted(g, key=LABELS.index)
            for bundle in BUNDLES:  # the sections that share runs stay in one job
                assert sum(any(x in g for x in bundle) for g in groups) == 1
            costs = [sum(COST[mode][x] for x in g) for g in groups]
            biggest = max(sum(COST[mode][x] for x in b) for b in [*BUNDLES, *([x] for x in LABELS)])
            assert max(costs) <= max(biggest, sum(costs) / len(groups) + biggest)  # the longest-first bound
    assert shares(["energy", "contact"], 4, "quick") == [["contact"], ["energy"]]


def test_rerun_sections_are_merged_in_step_order_and_recorded(tmp_path):
    """--only: fresh sections replace their namesakes, a section the old report lacked goes to its
    step's place (not the end), and the report names every rerun with its date and seconds."""
    import importlib

    main = importlib.import_module("validation.__main__")
    from validation.common import Check, Section

    order = main.SECTION_ORDER
    old = [Section(order[0], ["old"], [Check("a", 1.0, "< 2", True)]), Section(order[-1], ["old"], [])]
    path = tmp_path / "results.json"
    main._save(path, old, mode="full", seconds=100.0, cfg={"dt_newmark": 0.1, "dt_semi": 0.005})
    fresh = [Section(order[2], ["new"], [Check("b", 3.0, "< 2", False)]), Section(order[0], ["new"], [])]
    merged, seconds, reruns = main._merge(path, fresh, 12.3)
    assert seconds == 100.0 and [s.text for s in merged] == [["new"], ["old"], ["new"]]
    report = tmp_path / "README.md"
    main.write_report(
        report, merged, mode="full", seconds=seconds, cfg={"dt_newmark": 0.1, "dt_semi": 0.005}, reruns=reruns
    )
    text = report.read_text()
    assert f"- Rerun with `--only` on {reruns[0]['date']} in 12 s: {order[2]}, {order[0]}." in text
    assert text.index(f"## {order[0]}") < text.index(f"## {order[2]}") < text.index(f"## {order[-1]}")
    assert "**1 of 1 predictions FAIL**" in text  # the old section 0's check was replaced


def _copy_of_the_code(tmp_path):
    root = tmp_path / "copy"
    for package in ("cosserat_fem", "validation"):
        shutil.copytree(ROOT / package, root / package, ignore=shutil.ignore_patterns("__pycache__", "report*"))
    return root


def _validate(root, *args):
    env = dict(os.environ, PYTHONPATH=str(root))
    return subprocess.run(
        [sys.executable, "-m", "validation", "--quick", "--quiet", *args],
        cwd=root,
        env=env,
        capture_output=True,
        text=True,
        timeout=600,
    )


def test_an_injected_defect_makes_the_suite_exit_1(tmp_path):
    """A wrong sign of the coupling term Theta eps kappa in the material's quadratic form (used by
    FEM and FD alike, so FD against FEM cannot see it): the energy section's independent quadrature
    of W does. The same section passes on the unchanged copy. Without --out, --quick writes to
    validation/report-quick, never over the committed report."""
    root = _copy_of_the_code(tmp_path)
    clean = _validate(root, "--sections", "energy")
    assert clean.returncode == 0, clean.stdout + clean.stderr[-2000:]
    assert (root / "validation" / "report-quick" / "results.json").exists()
    assert not (root / "validation" / "report").exists()
    materials = root / "cosserat_fem" / "materials.py"
    text = materials.read_text()
    line = "Q[..., p, 3 + p] = Q[..., 3 + p, p] = 0.5 * mult[p] * theta_[..., p]"
    assert text.count(line) == 1
    materials.write_text(text.replace(line, line.replace("= 0.5 *", "= -0.5 *")))
    broken = _validate(root, "--sections", "energy")
    assert broken.returncode == 1, broken.stdout + broken.stderr[-2000:]
    data = json.loads((root / "validation" / "report-quick" / "results.json").read_text())
    failing = {c["name"] for s in data["sections"] for c in s["checks"] if not c["passed"]}
    assert "energy of a prescribed shape: fem fitted rate" in failing
    assert "energy of a prescribed shape: fem 17^2 relative error" in failing
