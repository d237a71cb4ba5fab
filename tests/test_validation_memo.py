"""A stopped validation keeps its long runs (validation/memo.py): a rerun with the same code
reuses them bit for bit and computes nothing again; a change of the code, --fresh, a run that
stopped with an error, and a half-written entry are all computed again."""

import numpy as np

from validation import contact_checks, memo
from validation.common import Section


def _counting(value, arrays):
    calls = []

    def compute():
        calls.append(1)
        return value, arrays

    return compute, calls


def test_a_kept_result_is_reused_bit_for_bit_and_only_by_the_same_code(tmp_path, monkeypatch):
    x = np.random.default_rng(0).standard_normal(50)
    compute, calls = _counting({"seconds": 1.5, "value": np.float64(0.1) + np.float64(0.2)}, {"dofs": x})
    first = memo.Memo(tmp_path).get("run", ["tablecloth", 16, 6.0], compute)
    again = memo.Memo(tmp_path).get("run", ["tablecloth", 16, 6.0], compute)
    assert len(calls) == 1
    assert first[0] == again[0] == {"seconds": 1.5, "value": 0.1 + 0.2}
    assert again[1]["dofs"].tobytes() == x.tobytes()
    memo.Memo(tmp_path).get("run", ["tablecloth", 21, 6.0], compute)  # other arguments
    assert len(calls) == 2
    memo.Memo(tmp_path, fresh=True).get("run", ["tablecloth", 16, 6.0], compute)
    assert len(calls) == 3
    monkeypatch.setattr(memo, "code_fingerprint", lambda: "another version of the code")
    memo.Memo(tmp_path).get("run", ["tablecloth", 16, 6.0], compute)
    assert len(calls) == 4


def test_a_stopped_run_and_a_half_written_entry_are_computed_again(tmp_path):
    compute, calls = _counting({"error": "SolverError: Newton did not converge"}, {})
    for _ in range(2):
        memo.Memo(tmp_path).get("run", [1], compute)
    assert len(calls) == 2
    compute, calls = _counting({"seconds": 2.0, "error": None}, {"dofs": np.ones(3)})
    m = memo.Memo(tmp_path)
    m.get("run", [2], compute)
    meta_path, _ = m._paths("run", [2])
    meta_path.write_text('{"value": {"seconds"')  # a file cut short
    assert m.get("run", [2], compute)[0] == {"seconds": 2.0, "error": None}
    assert len(calls) == 2
    assert m.get("run", [2], compute)[0] == {"seconds": 2.0, "error": None} and len(calls) == 2


def test_the_contact_sections_rerun_reuses_its_runs_and_reports_the_same(tmp_path, monkeypatch):
    ran = []
    real = contact_checks.crossing_run
    monkeypatch.setattr(contact_checks, "crossing_run", lambda *a, **k: ran.append(a) or real(*a, **k))
    sections = []
    for _ in range(2):
        sec = Section(contact_checks.TITLE)
        contact_checks.crossings(sec, [("mesh-drape", 5, 0.2)], memo=memo.Memo(tmp_path))
        sections.append(sec)
    assert len(ran) == 1
    first, second = ([(c.name, c.value, c.passed) for c in s.checks] for s in sections)
    assert first and first == second
    assert sections[0].to_json() == sections[1].to_json()
