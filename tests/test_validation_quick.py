"""The validation suite's quick mode runs end to end (as CI runs it) and shows what issue 4
asks of it: every benchmark within its tolerance, FEM and FD converging to the same tablecloth
shapes in the interior, the paper's borders breaking the square tablecloth's 4-fold symmetry
while FEM and the well-defined FD variants keep it. Other checks are reported as measured (the
report says which fail and why); they are not asserted here."""

import json
import subprocess
import sys
from pathlib import Path

from validation.common import SECTION_ORDER

ROOT = Path(__file__).resolve().parents[1]
SECTIONS = set(SECTION_ORDER)  # every step's section, once


def test_quick_validation_runs_and_shows_the_claims(tmp_path):
    out = tmp_path / "report"
    result = subprocess.run(
        [sys.executable, "-m", "validation", "--quick", "--out", str(out)],
        cwd=ROOT,
        capture_output=True,
        text=True,
        timeout=1800,
    )
    assert result.returncode in (0, 1), result.stderr[-3000:]  # 1: some check failed (reported)
    data = json.loads((out / "results.json").read_text())
    assert {s["title"] for s in data["sections"]} == SECTIONS
    checks = {c["name"]: c for s in data["sections"] for c in s["checks"]}
    assert not [n for n in checks if "section crashed" in n], result.stderr[-3000:]
    report = (out / "README.md").read_text()
    assert "| check | measured | tolerance | result | source |" in report
    assert len(list(out.glob("render-*.png"))) >= 6

    benchmarks = next(s for s in data["sections"] if s["title"].startswith("Benchmarks"))["checks"]
    assert benchmarks and all(c["passed"] for c in benchmarks), [c["name"] for c in benchmarks if not c["passed"]]
    for name, c in checks.items():
        if name.startswith("D4 deviation") or (name.startswith("fd-fem") and "tablecloth" in name):
            assert c["passed"], (name, c["value"], c["tolerance"])
    assert any(n.startswith("D4 deviation fd:paper") for n in checks)
    print(result.stdout.splitlines()[-1])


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
    assert "**0 of 1 checks pass; 1 fail.**" in text  # the old section 0's check was replaced
