"""``python -m validation --jobs N``: the sections shared out among N processes.

Each job is ``python -m validation --sections LABELS --part FILE`` writing into the same report
folder (renders, drape runs and Codazzi plots have distinct names per section); the parent reads
the jobs' sections back and reports them in step order, exactly as one process would have: every
run is deterministic (the same dofs on any thread count), so a check's value does not depend on
which process computed it. What the jobs lose is the runner's cache shared between sections,
so the sections that reuse each other's runs are kept in one job (:data:`BUNDLES`).

The shares are balanced by :data:`COST`, the seconds each section took in one process on
2026-12-17 (a scheduling estimate only: it decides which process runs a section, never a result).
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
import time
from pathlib import Path

#: sections that reuse each other's runs (the runner's in-memory cache): one job runs them all
BUNDLES = (("fd vs fem", "symmetry", "renders"),)

#: seconds per section in one process, 2026-12-17 (quick: 1 kernel thread at load 2.5; full: the
#: reports' own seconds): only to balance the jobs
COST = {
    "quick": {
        "benchmarks": 30,
        "energy": 1,
        "fd vs fem": 54,
        "resolved": 9,
        "pole": 40,
        "patch": 1,
        "symmetry": 1,
        "invariance": 11,
        "codazzi": 8,
        "phi": 70,
        "contact": 11,
        "renders": 25,
        "drape": 1,
        "calibration": 1,
    },
    "full": {
        "benchmarks": 180,
        "energy": 2,
        "fd vs fem": 700,
        "resolved": 350,
        "pole": 200,
        "patch": 1970,
        "symmetry": 60,
        "invariance": 150,
        "codazzi": 60,
        "phi": 150,
        "contact": 2100,
        "renders": 200,
        "drape": 2400,
        "calibration": 240,
    },
}


def shares(labels, jobs, mode):
    """``labels`` (step order) split into at most ``jobs`` lists, bundles kept together, by the
    longest-first rule on :data:`COST`; each list in step order."""
    units, seen = [], set()
    for label in labels:
        if label in seen:
            continue
        bundle = next((b for b in BUNDLES if label in b), (label,))
        unit = [x for x in labels if x in bundle]
        seen.update(unit)
        units.append(unit)
    cost = COST[mode]
    units.sort(key=lambda u: -sum(cost.get(x, 60) for x in u))
    loads = [[0.0, []] for _ in range(max(1, min(jobs, len(units))))]
    for unit in units:
        slot = min(loads, key=lambda s: s[0])
        slot[0] += sum(cost.get(x, 60) for x in unit)
        slot[1].extend(unit)
    order = {label: k for k, label in enumerate(labels)}
    return [sorted(s[1], key=order.get) for s in loads if s[1]]


def run(labels, jobs, *, quick, out, quiet, log, fresh=False):
    """Run ``labels`` in ``jobs`` processes; returns the sections (:class:`Section`) in the order
    of ``labels``. A job that dies leaves a failed check naming its sections and its log."""
    from .common import Section, failed

    groups = shares(labels, jobs, "quick" if quick else "full")
    threads = max(1, (os.cpu_count() or 1) // len(groups))
    env = dict(os.environ, COSSERAT_THREADS=os.environ.get("COSSERAT_THREADS", str(threads)))
    parts, procs = [], []
    out.mkdir(parents=True, exist_ok=True)
    for k, group in enumerate(groups):
        part = out / f".part-{k}.json"
        part.unlink(missing_ok=True)
        logfile = out / f".part-{k}.log"
        cmd = [
            sys.executable,
            "-m",
            "validation",
            "--sections",
            ",".join(group),
            "--out",
            str(out),
            "--part",
            str(part),
        ]
        cmd += ["--quick"] if quick else []
        cmd += ["--quiet"] if quiet else []
        cmd += ["--fresh"] if fresh else []
        log(f"job {k + 1}/{len(groups)} ({threads} thread(s)): {', '.join(group)}; its log: {logfile}")
        handle = logfile.open("w")
        procs.append((subprocess.Popen(cmd, stdout=handle, stderr=subprocess.STDOUT, env=env), handle, group))
        parts.append(part)
    start = time.perf_counter()
    by_label = {}
    for (proc, handle, group), part in zip(procs, parts):
        code = proc.wait()
        handle.close()
        log(f"[{time.perf_counter() - start:6.0f} s] job with {', '.join(group)} ended (exit {code})")
        if part.exists():
            data = json.loads(part.read_text())
            for label, s in zip(data["labels"], data["sections"]):
                by_label[label] = Section.from_json(s)
            part.unlink()
        for label in group:
            if label not in by_label:
                sec = Section(label)
                sec.checks.append(
                    failed(
                        f"{label}: section crashed", "runs", f"its job exited {code}; see {out / part.name[:-5]}.log"
                    )
                )
                by_label[label] = sec
    return [by_label[label] for label in labels]


def save_part(path, labels, sections):
    """A job's sections, for :func:`run` to read back."""
    data = {"labels": list(labels), "sections": [s.to_json() for s in sections]}
    Path(path).write_text(json.dumps(data, default=float))
