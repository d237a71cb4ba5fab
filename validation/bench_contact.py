"""Cost of contact on the paper's tablecloth: 31 x 31, 3 time units (Newmark, dt 0.05).

Three runs of the same drape, in alternating rounds (the machine may be loaded: only the ratios
of one invocation mean something):

- held: the paper's held nodes, no contact (``support = "held"``), the reference;
- table: the cloth on the round table by contact (IPC barrier, lagged friction, mu 0.4);
- table + self: the same with self-contact of the proxy through ipctk.

Printed: wall time of each, its ratio to the held run, and the share of a step spent in
"broad phase + CCD": building the collision set (ipctk's broad phase and distances, for
self-contact) and the step bounds (AdditiveCCD for self-contact, the tangent-line bound for the
table), timed around those calls; for self-contact also how often its kept broad phase was
rebuilt (selfcontact.py). With ``--handkerchief N,T`` also the handkerchief on N x N to t = T
with and without self-contact (issue 14: 30,20, at most 3 x), and with ``--self-margin`` also
with self-contact's guarantee (each pair's chord bounds as its minimum distance). NVIDIA Newton's VBD is not run
here (41.8 s for the 31 x 31 drape, 3 s, table contact on, measured 2026-12-17: TOOLCHAIN.md).
Run: python validation/bench_contact.py [--rounds N] [--handkerchief 30,20] [--no-tablecloth]
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from cosserat_fem.contact.analytic import ObstacleContact
from cosserat_fem.scenarios import load_scenario

TIMERS = {"broad phase + CCD": 0.0}


def _timed(cls, name):
    original = getattr(cls, name)

    def wrapper(self, *args, **kwargs):
        start = time.perf_counter()
        try:
            return original(self, *args, **kwargs)
        finally:
            TIMERS["broad phase + CCD"] += time.perf_counter() - start

    setattr(cls, name, wrapper)


def run(mode, t_end=3.0, nodes=None):
    if mode.startswith("handkerchief"):
        scenario = load_scenario("handkerchief")
        scenario.contact = dict(scenario.contact, self_contact="+ self" in mode)
        if mode.endswith("+ margin"):  # the guarantee: each pair's chord bounds as its minimum distance
            scenario.contact = dict(scenario.contact, guarantee=True, self_margin=True)
    else:
        scenario = load_scenario("tablecloth")
        if mode == "table + self":
            scenario.contact = dict(scenario.contact, self_contact=True)
    shell, problem, x0 = scenario.build(
        support="held" if mode == "held" else "contact", nodes=None if nodes is None else (nodes, nodes)
    )
    TIMERS["broad phase + CCD"] = 0.0
    tc = scenario.time
    cpu = time.process_time()
    start = time.perf_counter()
    frames = list(
        problem.simulate(
            t_end,
            tc["dt"],
            every=t_end,
            initial=x0,
            integrator=tc.get("integrator", "newmark"),
            rho_inf=tc.get("rho_inf"),
        )
    )
    seconds = time.perf_counter() - start
    cpu = time.process_time() - cpu
    last = frames[-1]
    notes = f"{len(last.record.steps)} steps, {last.record.iterations} Newton iterations"
    if problem.contact is not None:
        s = problem.contact.summary(last.dofs, last.t)
        if s["min_distance_obstacles"] is not None:
            notes += f", min gap {s['min_distance_obstacles']:.3g}"
        notes += f", max active {s['max_active_pairs']}"
        if s["min_distance_self"] is not None:
            notes += f", min self distance {s['min_distance_self']:.3g}"
        for m in problem.contact.models:
            if hasattr(m, "stats"):
                st = m.stats
                notes += (
                    f", broad phase built {st['builds']} x, kept {st['reuses']} x; CCD on kept candidates "
                    f"{st['ccd_reuses']} x, full {st['ccd_full']} x, skipped {st.get('ccd_skipped', 0)} x (no gap can close)"
                )
    return seconds, TIMERS["broad phase + CCD"], notes + f"; CPU {cpu:.1f} s"


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--rounds", type=int, default=1)
    parser.add_argument("--t-end", type=float, default=3.0)
    parser.add_argument("--handkerchief", default=None, help="N,T: also the handkerchief on N x N to t = T")
    parser.add_argument("--no-tablecloth", action="store_true")
    parser.add_argument(
        "--self-margin", action="store_true", help="with --handkerchief: also self-contact with self_margin (the guarantee)"
    )
    args = parser.parse_args(argv)
    _timed(ObstacleContact, "max_step")
    try:
        from cosserat_fem.contact.selfcontact import SelfContact

        _timed(SelfContact, "_build")
        _timed(SelfContact, "max_step")
        modes = ["held", "table", "table + self"]
    except ImportError:
        modes = ["held", "table"]
    if args.no_tablecloth:
        modes = []
    hk = None
    if args.handkerchief:
        n, t = args.handkerchief.split(",")
        hk = (int(n), float(t))
        modes = modes + ["handkerchief", "handkerchief + self"] + (["handkerchief + self + margin"] if args.self_margin else [])
    results = {m: [] for m in modes}
    for r in range(args.rounds):
        for m in modes if r % 2 == 0 else modes[::-1]:  # alternating order
            if m.startswith("handkerchief"):
                results[m].append(run(m, hk[1], hk[0]))
            else:
                results[m].append(run(m, args.t_end))
            print(f"round {r + 1}: {m}: {results[m][-1][0]:.1f} s", flush=True)
    groups = [
        (f"tablecloth 31 x 31, {args.t_end:g} time units", "held", [m for m in modes if not m.startswith("hand")])
    ]
    if hk:
        groups.append(
            (
                f"handkerchief {hk[0]} x {hk[0]}, {hk[1]:g} time units",
                "handkerchief",
                [m for m in modes if m.startswith("hand")],
            )
        )
    for title, ref, group in groups:
        if not group:
            continue
        base = np.median([s for s, _, _ in results[ref]])
        print(f"\n{title}, median of {args.rounds} round(s)")
        print(f"{'run':28s} {'seconds':>8s} {'/ ' + ref:>14s} {'broad+CCD':>10s}  notes")
        for m in group:
            seconds = float(np.median([s for s, _, _ in results[m]]))
            share = float(np.median([c / s for s, c, _ in results[m]]))
            print(f"{m:28s} {seconds:8.1f} {seconds / base:14.2f} {100 * share:9.1f}%  {results[m][-1][2]}")
        if args.rounds > 1:  # each round's ratios (the median's spread on a machine whose speed varies)
            for m in group:
                if m != ref:
                    each = ", ".join(f"{s / r[0]:.2f}" for (s, _, _), r in zip(results[m], results[ref]))
                    print(f"  {m} / {ref}, round by round: {each}")
    print(
        "issue 14's targets: table + self at most 2 x the held run; the handkerchief with self-contact at most 3 x without"
    )
    return 0


if __name__ == "__main__":
    np.seterr(all="ignore")
    raise SystemExit(main())
