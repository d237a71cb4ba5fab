"""The README's code runs and prints what the README says it prints."""

import re
import subprocess
import sys
from pathlib import Path

README = Path(__file__).resolve().parent.parent / "README.md"


def test_quick_start_has_the_two_commands():
    text = README.read_text()
    block = re.search(r"## Quick start\s+```\n(.*?)```", text, re.S).group(1).strip().splitlines()
    assert len(block) == 2
    assert "cosserat-fem run tablecloth" in block[0]
    assert "pytest" in block[1]
    ci = (README.parent / ".ci" / "run").read_text()
    assert block[1] in ci  # CI runs exactly the README's test command


def test_library_example_runs_and_matches_its_comment(tmp_path):
    code = re.findall(r"```python\n(.*?)```", README.read_text(), re.S)[0]
    script = tmp_path / "example.py"
    script.write_text(code)
    out = subprocess.run([sys.executable, str(script)], capture_output=True, text=True, timeout=300, check=True).stdout
    promised = re.search(r"# (0\.\d+) \(Timoshenko", code).group(1)
    assert abs(float(out.splitlines()[0]) - float(promised)) <= 0.5 * 10.0 ** -(len(promised) - 2)
