"""The whole-run energy check (cosserat_fem/energycheck.py): a slow creep of the balance that
every step's own test lets through is found; conserving (undamped), damped, dissipating
(generalized-alpha) and resting runs are not flagged; garbage is not passed; and the CLI says so."""

import json

import numpy as np

import cosserat_fem.run as run_module
from cosserat_fem import Gravity, Material, Pin, Problem, Shell, rectangle
from cosserat_fem.cli import main
from cosserat_fem.energycheck import energy_drift, energy_floor


def _frames(kinetic, elastic, work, dissipated):
    out = []
    for t, (k, e, w, d) in enumerate(zip(kinetic, elastic, work, dissipated)):
        out.append(
            {"t": 0.1 * t, "energies": dict(kinetic=k, elastic=e, external_work=w, dissipated=d, balance=k + e - w + d)}
        )
    return out


def test_a_creep_below_each_steps_tolerance_is_found():
    # the loads put in 1 (work reaches 1 at the second frame and stays); the motion then gains 5 %
    # a frame: each frame's gain is well inside a per-step test of 10 % of the run's energy
    n = 40
    work = np.minimum(np.arange(n), 1.0)
    kinetic = work * 1.05 ** np.arange(n)
    frames = _frames(kinetic, np.zeros(n), work, np.zeros(n))
    gains = np.diff(kinetic - work)
    assert np.all(gains <= 0.1 * np.maximum(kinetic[1:], work[1:]))
    r = energy_drift(frames)
    assert not r["ok"] and r["finite"] and not r["driven"]
    assert r["supplied"] == 1.0
    assert np.isclose(r["drift"], kinetic[-1] - work[-1]) and np.isclose(r["at"], 0.1 * (n - 1))
    assert np.isclose(r["ratio"], r["drift"])
    # the first frame past 10 % of what was put in: 1.05^k - 1 > 0.1
    assert np.isclose(r["first_t"], 0.1 * int(np.ceil(np.log(1.1) / np.log(1.05) + 1e-12)))


def test_the_largest_drift_is_reported_and_garbage_is_not_passed():
    # a drift that rose past the tolerance and fell back: the verdict and the largest drift stay
    kinetic = np.array([0.0, 1.0, 1.5, 1.0, 1.0])
    work = np.array([0.0, 1.0, 1.0, 1.0, 1.0])
    r = energy_drift(_frames(kinetic, np.zeros(5), work, np.zeros(5)))
    assert not r["ok"] and np.isclose(r["first_t"], 0.2) and r["drift"] == 0.5 and np.isclose(r["at"], 0.2)
    # nothing put in and nothing created: no ratio (JSON has no infinity), passed
    r = energy_drift(_frames(np.zeros(3), np.zeros(3), np.zeros(3), np.zeros(3)))
    assert r["ok"] and r["ratio"] is None
    # an energy that is NaN or infinite is not passed
    for bad in (np.nan, np.inf):
        r = energy_drift(_frames(np.array([0.0, 1.0, bad]), np.zeros(3), np.array([0.0, 1.0, 1.0]), np.zeros(3)))
        assert not r["ok"] and not r["finite"] and np.isclose(r["first_t"], 0.2) and r["drift"] is None
    assert energy_drift(_frames([0.0], [0.0], [0.0], [0.0])) is None  # one frame: nothing to compare


def _simulate(problem, x0, t_end, **kw):
    return [{"t": s.t, "energies": s.energies} for s in problem.simulate(t_end, 0.05, every=0.1, initial=x0, **kw)]


def test_real_runs_are_not_flagged():
    mesh = rectangle((0, 1), (0, 1), nodes=(5, 5))
    shell = Shell(mesh, Material(10.0, 0.1), mass=1.0, damping=0.5)
    corner = lambda a1, a2: np.isclose(a1, 0) & np.isclose(a2, 1)  # noqa: E731
    problem = Problem(shell, constraints=[Pin(corner)], loads=[Gravity((0, 0, -1.0))])
    x0 = shell.rest_dofs
    for kw in ({}, {"integrator": "generalized-alpha", "rho_inf": 0.8}):
        r = energy_drift(_simulate(problem, x0, 1.0, **kw))
        assert r["ok"] and abs(r["ratio"]) < 0.01, (kw, r)
        assert r["supplied"] > 0
    # the backward differences remove energy no damping term accounts for: the balance falls and is
    # not flagged (undamped, so that the schemes' own loss is what shows); implicit Euler's the most
    undamped = Problem(
        Shell(mesh, Material(10.0, 0.1), mass=1.0), constraints=[Pin(corner)], loads=[Gravity((0, 0, -1.0))]
    )
    balance = {}
    for integrator in ("newmark", "bdf2", "implicit-euler"):
        frames = _simulate(undamped, x0, 1.0, integrator=integrator)
        assert energy_drift(frames)["ok"], integrator
        balance[integrator] = frames[-1]["energies"]["balance"] / frames[-1]["energies"]["external_work"]
    # measured: Newmark -1.3e-3 of the work done, BDF2 -5.0e-3, implicit Euler -7.6e-2
    assert balance["implicit-euler"] < balance["bdf2"] < balance["newmark"] < 0.0, balance
    assert balance["bdf2"] < 2 * balance["newmark"] and balance["implicit-euler"] < 10 * balance["bdf2"], balance
    # no damping: the average-acceleration rule conserves the balance to its tolerance
    free = Shell(mesh, Material(10.0, 0.1), mass=1.0, damping=0.0)
    swinging = Problem(free, constraints=[Pin(corner)], loads=[Gravity((0, 0, -1.0))])
    r = energy_drift(_simulate(swinging, free.rest_dofs, 1.0))
    assert r["ok"] and r["drift"] < 1e-3 * r["supplied"], r
    # at rest under no load: nothing put in, a drift of round-off only
    resting = Problem(shell, constraints=[Pin(corner)])
    r = energy_drift(_simulate(resting, x0, 0.3), floor=energy_floor(shell, 0.3))
    assert r["ok"] and r["supplied"] < 1e-20


def test_the_cli_warns_of_a_run_that_created_energy(tmp_path, capsys, monkeypatch):
    # a real run's summary carries the check, and it passes
    assert main(["run", "flag", "--nodes", "4x4", "--t-end", "0.2", "--out", str(tmp_path / "a"), "--no-render"]) == 0
    saved = json.loads((tmp_path / "a" / "summary.json").read_text())["energy_check"]
    assert saved["ok"] and saved["finite"] and not saved["driven"] and saved["supplied"] > 0
    assert "warning" not in capsys.readouterr().out
    real = run_module.energy_drift

    def creeping(frames, tolerance=0.1, floor=0.0, driven=False):  # the check's verdict on a creeping run
        r = real(frames, tolerance, floor, driven)
        if r is None:  # the first frame: nothing to compare yet
            return None
        return dict(r, drift=54.3, at=0.2, supplied=0.136, ratio=399.0, ok=False, first_t=0.15)

    monkeypatch.setattr(run_module, "energy_drift", creeping)
    assert main(["run", "flag", "--nodes", "4x4", "--t-end", "0.2", "--out", str(tmp_path / "r"), "--no-render"]) == 0
    out = capsys.readouterr().out
    assert "warning: the energy balance (kinetic + stored - external work + dissipated) grew by 54.3" in out
    assert "399 x the energy put in" in out and "first past 0.1 x at t = 0.15" in out
    assert 'integrator = "generalized-alpha"' in out and "cosserat-fem show flag > mine.toml" in out


GUARANTEE = """
[scenario]
name = "near-sphere"
[mesh]
size = [1.0, 1.0]
nodes = [5, 5]
[material]
eta = 50.0
xi = 1.0
[body]
mass = 1.0
damping = 2.0
[[obstacles]]
type = "sphere"
center = [0.5625, 0.5625, TOP]
radius = 0.1
[contact]
dhat = 0.02
guarantee = true
per_element = 2
[[loads]]
type = "gravity"
g = [0.0, 0.0, -9.81]
[time]
t_end = 0.05
dt = 0.01
"""


def test_the_cli_warns_of_a_run_whose_contact_guarantee_missed(tmp_path, capsys):
    """A stiff sheet whose proxy (2 samples per element, fixed) starts 0.0003 above a small sphere
    whose top is under a cell's centre: the dip of a flat proxy triangle into it, h_p^2 / (8 rho)
    = 0.039, exceeds the starting gap, and so does the dip of the refined certificate's sub-cells
    (their enclosing radius 0.011: 6.1e-4), so the true surface's clearance is not certified and
    the CLI says so, naming what to change; the same sheet 0.1 above the sphere (clear of dhat and
    the dip) gets no warning. (At 0.005 above, as before 2026-12-18, the refined certificate
    proves the surface clear: no warning.)"""
    for n, (top, warned) in enumerate(((-0.1 - 0.0003, True), (-0.1 - 0.1, False), (-0.1 - 0.005, False))):
        path = tmp_path / f"s{n}.toml"
        path.write_text(GUARANTEE.replace("TOP", repr(top)))
        out_dir = tmp_path / f"run{n}"
        assert main(["run", str(path), "--out", str(out_dir), "--no-render"]) == 0
        out = capsys.readouterr().out
        contact = json.loads((out_dir / "summary.json").read_text())["contact"]
        assert contact["guarantee"] and (contact["guarantee_misses"] > 0) is warned
        assert ("warning: the guarantee missed at" in out) is warned
        if warned:
            assert "from the obstacles -" in out and "per_element" in out and "self_margin = true" in out


def test_the_cli_warns_of_a_start_too_close_for_the_guarantees_margins(tmp_path, capsys):
    """The same sheet 0.015 above the small sphere (dhat 0.02): outside the barrier's steep half,
    but the guarantee's dip margin (0.039, capped at 0.9 of the gap) leaves the barrier a gap of
    0.0015 at the start, so it throws the sheet off; the CLI says so and what to change. Without
    the guarantee, and 0.1 above, no such warning."""
    cases = ((-0.1 - 0.015, "true", True), (-0.1 - 0.015, "false", False), (-0.1 - 0.1, "true", False))
    for n, (top, guarantee, warned) in enumerate(cases):
        path = tmp_path / f"s{n}.toml"
        path.write_text(GUARANTEE.replace("TOP", repr(top)).replace("guarantee = true", f"guarantee = {guarantee}"))
        out_dir = tmp_path / f"run{n}"
        assert main(["run", str(path), "--out", str(out_dir), "--no-render"]) == 0
        out = capsys.readouterr().out
        contact = json.loads((out_dir / "summary.json").read_text())["contact"]
        assert (contact["start_squeezed"] > 0) is warned, (top, guarantee)
        assert ("started too close to an obstacle for the guarantee's margins" in out) is warned
        if warned:
            assert 0 < contact["start_gap_seen"] < 0.01 and "guarantee = false" in out
