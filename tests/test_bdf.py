"""The backward differences (cosserat_fem.bdf): implicit Euler and BDF2 beside Newmark.

Exactness on free fall, the order on uneven steps (the constant-step orders of every integrator:
tests/test_dynamics.py), the numerical dissipation against the closed-form amplification of each
scheme, and an exact resume through a checkpoint."""

import numpy as np
import pytest
from conftest import clamped_sheet, fitted_rate, mode_start, oscillator_error

from cosserat_fem import Gravity, Material, Problem, Shell, rectangle
from cosserat_fem.bdf import BDF2, ImplicitEuler, StepScheme, bdf2_amplification, implicit_euler_amplification
from cosserat_fem.dynamics import Newmark
from cosserat_fem.errors import SolverError
from cosserat_fem.output import load_checkpoint, save_checkpoint


def test_free_fall_is_exact_with_bdf2_even_on_uneven_steps_and_first_order_with_implicit_euler():
    """BDF2's derivatives are exact for quadratics, so a free fall is exact, also where the steps
    change length (dt 0.1 landing on outputs every 0.25, the steps growing back by 1.5: ratios 1,
    1/2, 3/2, 4/3, 3/4). Implicit Euler's velocity is exact (v_{n+1} = v_n + h g) and its position
    lags by g h t / 2. (Newmark is exact here too: the tests below tell the schemes apart.)"""
    shell = Shell(rectangle((0, 1), (0, 1), nodes=(3, 3)), Material(1.0, 0.01), mass=2.0)
    problem = Problem(shell, loads=[Gravity((0.0, 0.0, -9.81))])
    for s in problem.simulate(1.0, 0.1, every=0.25, integrator="bdf2"):
        assert np.allclose(s.x[:, 2], -0.5 * 9.81 * s.t**2, atol=1e-10)
        assert np.allclose(s.v[:, 2], -9.81 * s.t, atol=1e-10)
    h = 0.05
    for s in problem.simulate(1.0, h, every=0.25, integrator="implicit-euler"):
        assert np.allclose(s.v[:, 2], -9.81 * s.t, atol=1e-10)
        assert np.allclose(s.x[:, 2], -0.5 * 9.81 * (s.t**2 + h * s.t), atol=1e-10)


@pytest.mark.parametrize("integrator, wh", [("implicit-euler", 0.2), ("bdf2", 0.6), ("bdf2", 1.5), ("newmark", 1.0)])
def test_the_modal_energy_decays_by_the_schemes_closed_form_amplification(integrator, wh):
    """In the lowest mode (omega from the rest Hessian) the modal energy (q'^2 + omega^2 q^2) / 2
    of a scheme whose step multiplies the mode by z falls by |z|^2 per step, exactly once the
    start has died out (for both schemes the discrete velocity is i omega times the discrete
    position). The slope of its logarithm from step 30 (to 200, or until it is 1e-10 of
    the start) must be 2 ln|z| of the closed form to 1e-6: implicit Euler 1 / sqrt(1 + (w h)^2), BDF2 its principal root; Newmark keeps
    it (|z| = 1)."""
    shell, problem = clamped_sheet()
    omega, mode, M, x0 = mode_start(shell, problem)
    dt = wh / omega
    free = problem.free
    energies = []
    for s in problem.simulate(200 * dt, dt, initial=x0, integrator=integrator, tolerance=1e-13, adaptive=False):
        q = mode @ (M @ (s.dofs - shell.rest_dofs)[free])
        p = mode @ (M @ s.velocity[free])
        energies.append(0.5 * (p * p + omega**2 * q * q))
    n = np.arange(len(energies))
    # from step 30 (the start's parasitic root has died) while the mode is 1e5 x above round-off
    # of the positions (amplitude 1e-6 of a unit sheet): BDF2 at w h = 1.5 loses it by step 70
    fit = (n >= 30) & (np.array(energies) > 1e-10 * energies[0])
    assert fit.sum() >= 20
    slope = np.polyfit(n[fit], np.log(np.array(energies)[fit]), 1)[0]
    z = {"implicit-euler": implicit_euler_amplification, "bdf2": bdf2_amplification}.get(integrator, lambda _: 1.0)(wh)
    print(f"{integrator} at w h = {wh}: energy factor per step {np.exp(slope):.8f}, closed form {z * z:.8f}")
    if integrator == "newmark":
        assert abs(slope) < 1e-9
    else:
        assert abs(slope / (2 * np.log(z)) - 1) < 1e-6


def test_bdf2_amplification_is_l_stable_and_fourth_order_accurate_in_amplitude():
    """The closed form itself: |z| -> 0 as w h -> infinity (L-stable), 1 - |z| ~ (w h)^4 / 4 for
    small w h (the amplitude error of a second-order A-stable multistep scheme), and
    implicit Euler's 1 - |z| ~ (w h)^2 / 2."""
    factors = [bdf2_amplification(wh) for wh in (1.0, 10.0, 1e2, 1e4, 1e6)]
    assert all(b < a for a, b in zip(factors, factors[1:])) and factors[-1] < 1e-3
    for wh in (0.05, 0.1):
        assert abs((1 - bdf2_amplification(wh)) / (wh**4 / 4) - 1) < 0.05
        assert abs((1 - implicit_euler_amplification(wh)) / (wh**2 / 2) - 1) < 0.05


def test_a_bdf2_run_resumed_from_its_checkpoint_file_is_bit_identical(tmp_path):
    """The step before (h, x, v), which BDF2 needs, goes into checkpoint.npz and back: a run
    resumed at t = 0.3 gives the uninterrupted run's dofs at t = 0.6 bit for bit."""
    shell, problem = clamped_sheet()
    problem = Problem(shell, constraints=problem.constraints, loads=[Gravity((0.0, 0.0, -9.81))])
    whole = list(problem.simulate(0.6, 0.02, every=0.3, integrator="bdf2"))
    checkpoint = whole[1].checkpoint
    assert len(checkpoint.previous) == 3 and checkpoint.previous[0] == pytest.approx(0.02)
    save_checkpoint(tmp_path, checkpoint, entries=[], settings={})
    loaded, _, _ = load_checkpoint(tmp_path)
    assert loaded.previous[0] == checkpoint.previous[0]
    assert all(np.array_equal(a, b) for a, b in zip(loaded.previous[1:], checkpoint.previous[1:]))
    resumed = list(problem.simulate(0.6, 0.02, every=0.3, integrator="bdf2", resume=loaded))
    assert np.array_equal(resumed[-1].dofs, whole[-1].dofs)
    # without the step before, the resumed run restarts BDF2 and differs: the field is used
    loaded.previous = ()
    restarted = list(problem.simulate(0.6, 0.02, every=0.3, integrator="bdf2", resume=loaded))
    assert not np.array_equal(restarted[-1].dofs, whole[-1].dofs)


def test_a_checkpoint_with_a_broken_previous_step_is_refused_by_name():
    shell, problem = clamped_sheet()
    state = list(problem.simulate(0.04, 0.02, every=0.04, integrator="bdf2"))[-1].checkpoint
    state.previous = (0.02, state.x[:-1], state.v)
    with pytest.raises(SolverError, match="previous"):
        list(problem.simulate(0.08, 0.02, every=0.04, integrator="bdf2", resume=state))
    with pytest.raises(SolverError, match="bdf2"):
        problem.simulate(0.08, 0.02, integrator="bdf3")


def test_a_scenario_file_chooses_bdf2_and_a_misspelt_integrator_is_named(tmp_path):
    from pathlib import Path

    from cosserat_fem.errors import ScenarioError
    from cosserat_fem.scenarios import load_scenario

    text = (Path(__file__).parents[1] / "validation" / "scenarios" / "hang.toml").read_text()
    assert 'integrator = "newmark"' not in text
    path = tmp_path / "hang-bdf2.toml"
    path.write_text(text.replace("[time]", '[time]\nintegrator = "bdf2"'))
    assert load_scenario(str(path)).time["integrator"] == "bdf2"
    path.write_text(text.replace("[time]", '[time]\nintegrator = "bdf-2"'))
    with pytest.raises(ScenarioError, match="integrator"):
        load_scenario(str(path))


def test_bdf2_steps_up_to_twice_the_last_one_and_restarts_from_newmark_beyond():
    """The step ratio r = h / h_prev chooses: BDF2 with its variable-step coefficients up to
    MAX_RATIO = 2 (c0 = 5/3 at r = 2: beta = 9/25, gamma = 3/5), the average acceleration rule
    beyond it and without a step before; implicit Euler never needs one."""
    x, v, a = np.zeros(3), np.ones(3), np.zeros(3)
    previous = (0.1, -0.1 * np.ones(3), np.ones(3))
    at_two = BDF2().step(x, v, a, 0.2, previous)
    assert isinstance(at_two, StepScheme)
    assert (at_two.beta, at_two.gamma) == pytest.approx((9 / 25, 3 / 5))
    # a uniform motion x = t v is reproduced: x(0.2) = 0.2 gives v = 1 and a = 0
    a_new = (0.2 * v - at_two.x_hat) / (at_two.beta * 0.2**2)
    assert np.allclose(a_new, 0.0) and np.allclose(at_two.v_hat + at_two.gamma * 0.2 * a_new, 1.0)
    assert isinstance(BDF2().step(x, v, a, 0.20002, previous), Newmark)
    assert isinstance(BDF2().step(x, v, a, 0.1, None), Newmark)
    with pytest.raises(ValueError, match="made for h"):
        at_two.hats(x, v, a, 0.1)
    assert ImplicitEuler().step(x, v, a, 0.1, None).beta == 1.0


def test_bdf2_on_uneven_steps_is_second_order_and_not_the_newmark_fallback(monkeypatch):
    """The oscillator of the order test on uneven steps (dt landing on outputs every 2.5 dt: steps
    dt, dt, dt / 2 and back, ratios 1/2 and 2). Every step after the first is a BDF2 step (none
    falls back), the fitted order is 2, and its errors differ from Newmark's on the same steps
    (BDF2's error constant is larger)."""
    shell, problem = clamped_sheet()
    omega, _, _, x0 = mode_start(shell, problem)
    T = 2 * np.pi / omega * 0.875
    kinds = []
    step = BDF2.step

    def spy(self, *args):
        rule = step(self, *args)
        kinds.append(type(rule).__name__)
        return rule

    monkeypatch.setattr(BDF2, "step", spy)
    errors = {"bdf2": [], "newmark": []}
    dts = T / np.array([40, 80, 160])
    for dt in dts:
        for integrator in errors:
            kinds.clear()
            errors[integrator].append(oscillator_error(shell, problem, x0, omega, T, dt, integrator, every=2.5 * dt))
            if integrator == "bdf2":
                assert kinds[0] == "Newmark" and set(kinds[1:]) == {"StepScheme"}, kinds
                assert len(kinds) > T / dt  # more steps than T / dt: the half steps were taken
    rate = fitted_rate(dts, errors["bdf2"])
    print(f"uneven steps: BDF2 errors {errors['bdf2']}, Newmark {errors['newmark']}, BDF2 order {rate:.3f}")
    assert abs(rate - 2) < 0.15
    assert min(b / n for b, n in zip(errors["bdf2"], errors["newmark"])) > 1.5
