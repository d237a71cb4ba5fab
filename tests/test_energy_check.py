"""The whole-run energy check (cosserat_fem/energycheck.py): a slow creep of the balance that
every step's own test lets through is found; a conserving, a dissipating and a resting run are not
flagged; and the CLI says so."""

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
    assert not r["ok"]
    assert r["supplied"] == 1.0
    assert np.isclose(r["drift"], kinetic[-1] - work[-1])
    # the first frame past 10 % of what was put in: 1.05^k - 1 > 0.1
    assert np.isclose(r["first_t"], 0.1 * int(np.ceil(np.log(1.1) / np.log(1.05) + 1e-12)))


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
    # at rest under no load: nothing put in, a drift of round-off only
    resting = Problem(shell, constraints=[Pin(corner)])
    r = energy_drift(_simulate(resting, x0, 0.3), floor=energy_floor(shell, 0.3))
    assert r["ok"] and r["supplied"] < 1e-20


def test_the_cli_warns_of_a_run_that_created_energy(tmp_path, capsys, monkeypatch):
    def creeping(frames, tolerance=0.1, floor=0.0):
        return {"drift": 54.3, "supplied": 0.136, "ratio": 399.0, "ok": False, "first_t": 0.45, "tolerance": 0.1}

    monkeypatch.setattr(run_module, "energy_drift", creeping)
    assert main(["run", "flag", "--nodes", "4x4", "--t-end", "0.2", "--out", str(tmp_path / "r"), "--no-render"]) == 0
    out = capsys.readouterr().out
    assert "warning: the energy balance grew by 54.3" in out and "399 x the energy put in" in out
    assert 'integrator = "generalized-alpha"' in out
