"""Divergence handling: a failed time step (Newton, NaN, energy blow-up) is cut back; when cutting
back cannot help, the run stops with the documented SolverError and keeps the last good state."""

import json

import meshio
import numpy as np
import pytest

from cosserat_fem import SolverError
from cosserat_fem.loads import LoadTerms
from cosserat_fem.run import run_scenario
from cosserat_fem.scenarios import load_scenario


def _problem(name="handkerchief", nodes=(6, 6), extra_loads=()):
    scenario = load_scenario(name)
    scenario.loads = list(scenario.loads) + list(extra_loads)
    return scenario, *scenario.build(nodes=nodes)


def _rejected(state):
    return [s for s in state.record.steps if not s["converged"]]


def test_an_absurd_time_step_is_cut_back_and_the_run_completes():
    """dt = 20 on a hanging handkerchief whose swing takes a few time units: Newton fails at the
    full step, the step is halved until it converges, and the run reaches t_end."""
    _, shell, problem, x0 = _problem()
    last = list(problem.simulate(4.0, 20.0, every=4.0, initial=x0))[-1]
    rejected = _rejected(last)
    assert last.t == pytest.approx(4.0)
    assert rejected and all(s["rejected"] == "Newton did not converge" for s in rejected)
    assert max(s["dt"] for s in last.record.steps if s["converged"]) < 4.0
    assert np.all(np.isfinite(last.dofs))


def test_an_energy_blow_up_is_cut_back():
    """At dt = 2 the folds sheet's steps create up to about 3 % of the run's energy (numerical, not
    physical). With energy_tolerance = 1e-3 such a step counts as a blow-up: it is rejected and
    halved (some full steps fail Newton first), and every accepted step then creates less than the
    tolerance."""
    import cosserat_fem.dynamics as dynamics

    _, shell, problem, x0 = _problem("folds")
    created = []
    measure = dynamics._energy_created

    def spy(energies, step, reservoir):
        c, scale = measure(energies, step, reservoir)
        created.append((c / scale, step))
        return c, scale

    dynamics._energy_created = spy
    try:
        last = list(problem.simulate(3.0, 2.0, every=3.0, initial=x0, energy_tolerance=1e-3))[-1]
    finally:
        dynamics._energy_created = measure
    rejected = _rejected(last)
    assert last.t == pytest.approx(3.0)
    assert any(s["rejected"].startswith("energy blow-up") for s in rejected)
    accepted = [ratio for ratio, step in created if step["ok"]]
    assert max(ratio for ratio, _ in created) > 1e-3 >= max(accepted)


class _NaNWhenFast:
    """A load that turns NaN when a step moves a node by more than ``limit`` from the last
    accepted state (a stand-in for a load or material law evaluated out of its range)."""

    def __init__(self, limit):
        self.limit = limit
        self.committed = None

    def terms(self, shell, dofs, time=0.0, velocity=None):
        ref = shell.rest_dofs if self.committed is None else self.committed
        jump = np.abs(shell.positions(dofs) - shell.positions(ref)).max()
        force = np.full(shell.dof_count, np.nan if jump > self.limit else 0.0)
        return LoadTerms(force, None, None)

    def commit(self, shell, dofs):
        self.committed = dofs.copy()


def test_nan_from_a_load_is_a_failed_step_and_cut_back():
    load = _NaNWhenFast(limit=0.5)
    _, shell, problem, x0 = _problem(extra_loads=[lambda grid: load])
    last = list(problem.simulate(2.0, 1.0, every=1.0, initial=x0))[-1]
    rejected = _rejected(last)
    assert last.t == pytest.approx(2.0) and np.all(np.isfinite(last.dofs))
    assert rejected and all("NaN" in s["rejected"] for s in rejected)


class _NaNAfter:
    """A load whose force turns NaN for t > t_bad, whatever the step."""

    def __init__(self, t_bad):
        self.t_bad = t_bad

    def terms(self, shell, dofs, time=0.0, velocity=None):
        return LoadTerms(np.full(shell.dof_count, np.nan if time > self.t_bad else 0.0), None, None)


def test_an_unrecoverable_step_stops_with_the_documented_error_and_keeps_the_last_good_state(tmp_path):
    scenario = load_scenario("handkerchief")
    scenario.loads = list(scenario.loads) + [lambda grid: _NaNAfter(0.3)]
    with pytest.raises(SolverError) as info:
        run_scenario(scenario, tmp_path, nodes=(6, 6), t_end=1.0, dt=0.1, render=False, progress=False)
    message, good = str(info.value), info.value.state
    # steps that end before 0.3 succeed, so the cut-backs creep up to 0.3 within the smallest step
    assert 0.3 - 2 * 0.1 / 4096 < good.t <= 0.3
    # where (time and step), the last residuals, and what to try
    assert f"t = {good.t:.6g} (step {len(good.record.steps) - len(_rejected(good)) + 1})" in message
    assert "cut-back" in message and "residuals [" in message and "NaN" in message
    assert "smaller dt" in message and "damping" in message and "generalized-alpha" in message
    # the run folder keeps the last good state: a final frame, a checkpoint, summary "failed"
    summary = json.loads((tmp_path / "summary.json").read_text())
    assert summary["status"] == "failed" and summary["error"] == f"SolverError: {message}"
    assert summary["last_good"]["t"] == good.t
    frame = meshio.read(tmp_path / summary["last_good"]["frame"])
    with np.load(tmp_path / "checkpoint.npz") as data:
        x = data["x"]
        assert json.loads(str(data["meta"]))["t"] == good.t
    assert np.all(np.isfinite(x)) and np.all(np.isfinite(frame.points))
    shell = scenario.build(nodes=(6, 6))[0]
    assert np.abs(shell.positions(x) - good.x).max() == 0.0
