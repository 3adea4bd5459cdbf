"""The step controller: cuts, growth, floor, records, and error control."""

import math

import numpy as np
import pytest

from lce_core.params.case import build_case
from lce_core.solve.stepping import StepController, StepFloor


def test_a_failed_step_is_halved_down_to_the_floor_and_recorded():
    c = StepController(duration=1.0, dt_nominal=0.1, max_cuts=2, grow_after=3)
    assert c.proposal(0.0) == pytest.approx(0.1)
    assert c.failed(0.0, 0.1) == pytest.approx(0.05)
    assert c.failed(0.0, 0.05) == pytest.approx(0.025)  # nominal / 2^2: the floor
    with pytest.raises(StepFloor):
        c.failed(0.0, 0.025)
    assert [r[2] for r in c.records] == ["failed"] * 3


def test_the_step_grows_back_after_easy_steps_but_never_past_the_nominal_one():
    c = StepController(duration=1.0, dt_nominal=0.1, max_cuts=4, grow_after=2)
    c.accepted(0.025, 0.025, iterations=3, cuts=2)  # a cut step sets Δt
    assert c.proposal(0.025) == pytest.approx(0.025)
    c.accepted(0.05, 0.025, 3, 0)
    assert c.proposal(0.05) == pytest.approx(0.025)  # one easy step is not enough
    c.accepted(0.075, 0.025, 3, 0)
    assert c.proposal(0.075) == pytest.approx(0.05)  # two: doubled
    c.accepted(0.125, 0.05, 9, 0)  # a hard step does not count
    c.accepted(0.175, 0.05, 2, 0)
    c.accepted(0.225, 0.05, 2, 0)
    assert c.proposal(0.225) == pytest.approx(0.1)
    for k in range(4):
        c.accepted(0.3 + 0.1 * k, 0.1, 2, 0)
    assert c.proposal(0.7) == pytest.approx(0.1)  # capped at the nominal step
    assert c.proposal(0.95) == pytest.approx(0.05)  # never past the end of the ramp
    assert c.finished(1.0) and not c.finished(0.95)


def test_a_growing_mode_caps_the_step_at_a_fraction_of_its_e_folding_time():
    c = StepController(duration=1.0, dt_nominal=0.1, max_cuts=8, grow_after=2)
    c.limit_growth(50.0, 0.2)  # e-folding time 20 ms: steps of 4 ms
    assert c.proposal(0.0) == pytest.approx(0.004)
    c.limit_growth(1000.0, 0.2)  # 0.2 ms is below the floor nominal/2^8
    assert c.proposal(0.0) == pytest.approx(0.1 / 256)
    for nothing_grows in (math.nan, 0.0, math.inf):  # inf: no step resolves it
        c.limit_growth(nothing_grows, 0.2)
        assert c.proposal(0.0) == pytest.approx(0.1)
    c.limit_growth(50.0, 0.0)  # fraction 0: off
    assert c.proposal(0.0) == pytest.approx(0.1)
    c.limit_growth(50.0, 0.2)
    saved = c.checkpoint_state()
    fresh = StepController(duration=1.0, dt_nominal=0.1, max_cuts=8, grow_after=2)
    fresh.restore_checkpoint(saved)
    assert fresh.proposal(0.0) == pytest.approx(0.004)


def test_error_control_rejects_inaccurate_steps_and_sizes_the_next_from_the_estimate():
    c = StepController(duration=10.0, dt_nominal=1.0, max_cuts=10, grow_after=3, tolerance=1e-3, dt_max=4.0)
    assert c.too_inaccurate(0.0, 1.0, 5e-4) is None
    shorter = c.too_inaccurate(0.0, 1.0, 4e-3)  # e ∝ Δt²: half the step, a quarter the error
    assert shorter == pytest.approx(0.9 * math.sqrt(1e-3 / 4e-3))
    c.accepted(0.45, 0.45, 3, 0, error=1e-5)
    assert c.proposal(0.45) == pytest.approx(0.45)  # right after a rejection: no growth
    c.accepted(0.9, 0.45, 3, 0, error=1e-5)
    assert c.proposal(0.9) == pytest.approx(0.9)  # growth limited to 2x a step
    c.accepted(1.8, 0.9, 3, 0, error=0.2e-3)  # C = e/Δt² has risen 5x: extrapolated, braking
    assert c.proposal(1.8) == pytest.approx(0.9 * 0.9 * math.sqrt(1e-3 / 0.2e-3) * math.sqrt(1 / 5))
    c.accepted(2.7, 0.9, 3, 0, error=0.1e-3)  # C falling: the elementary rule, capped at 2x
    assert c.proposal(2.7) == pytest.approx(min(0.9 * math.sqrt(1e-3 / 0.1e-3), 2.0) * 0.9)
    assert [r[2] for r in c.records] == ["rejected", "accepted", "accepted", "accepted", "accepted"]
    state = c.checkpoint_state()
    d = StepController(duration=10.0, dt_nominal=1.0, max_cuts=10, grow_after=3, tolerance=1e-3, dt_max=4.0)
    d.restore_checkpoint(state)
    assert d.proposal(2.7) == c.proposal(2.7) and d.records == c.records
    d.accepted(3.6, 0.9, 3, 0, error=0.5e-3)  # the restored controller remembers C_{n-1}
    c.accepted(3.6, 0.9, 3, 0, error=0.5e-3)
    assert d.proposal(3.6) == c.proposal(3.6) < 0.9 * 0.9 * math.sqrt(1e-3 / 0.5e-3)


def _relaxation(tolerance):
    """Stress relaxation of one Maxwell branch under a held small stretch, stepped by the
    controller (error estimate: linear extrapolation of the last two stresses against
    the backward-Euler result). Returns (times, stresses S11 [Pa], accepted errors, controller)."""
    from lce_core.calibrate.material_point import MaterialPoint

    tau = 1.0
    case = build_case(
        {
            "case": "uniaxial",
            "preset": "paper",
            "material": {
                "theta0": 0.0,
                "r": 1.0,
                "a0": 0.0,
                "k1": 0.0,
                "eta0": 0.0,
                "branches": [{"mu": 0.7e6, "tau": tau}],
            },
        }
    )
    mp = MaterialPoint(case)
    eps = 1e-4
    held = {0: np.array([1.0 + eps]), 3: np.array([1.0 / (1.0 + eps)])}  # isochoric plane strain
    mp.start()
    s0 = mp.step(0.0, held, [])["stress"][0, 0]  # instantaneous (glassy) response
    ctl = StepController(
        duration=6.0 * tau, dt_nominal=0.05 * tau, max_cuts=12, grow_after=3, tolerance=tolerance, dt_max=2.0 * tau
    )
    ts, ss, errors = [0.0], [s0], []
    t = 0.0
    while not ctl.finished(t):
        dt = ctl.proposal(t)
        while True:
            s = mp.step(dt, held, [], commit=False)["stress"][0, 0]
            slope = (ss[-1] - ss[-2]) / (ts[-1] - ts[-2]) if len(ss) > 1 else 0.0
            err = abs(s - (ss[-1] + slope * dt)) / abs(s0)
            shorter = ctl.too_inaccurate(t, dt, err)
            if shorter is None:
                break
            dt = shorter
        mp.step(dt, held, [])
        t += dt
        ctl.accepted(t, dt, 1, 0, err)
        ts.append(t)
        ss.append(s)
        errors.append(err)
    return np.array(ts), np.array(ss), np.array(errors), ctl


@pytest.fixture(scope="module")
def equilibrium_stress():
    """The relaxed (equilibrium-branch) stress at the same stretch: no branch."""
    from lce_core.calibrate.material_point import MaterialPoint

    case = build_case(
        {
            "case": "uniaxial",
            "preset": "paper",
            "material": {"theta0": 0.0, "r": 1.0, "a0": 0.0, "k1": 0.0, "eta0": 0.0, "branches": []},
        }
    )
    mp = MaterialPoint(case)
    mp.start()
    eps = 1e-4
    return mp.step(0.0, {0: np.array([1.0 + eps]), 3: np.array([1.0 / (1.0 + eps)])}, [])["stress"][0, 0]


def test_the_controller_keeps_the_error_below_its_tolerance_on_an_exponential_relaxation(equilibrium_stress):
    tight = _relaxation(1e-3)
    loose = _relaxation(1e-2)
    for ts, ss, errors, ctl in (tight, loose):
        assert np.all(errors <= ctl.tolerance * (1 + 1e-12))
        # small strain: ψ̂ = (tr C̄e - 3)/2 gives the Mandel stress M = 2 ε_e, so eq 75,
        # ε̇v = M/τ, relaxes the branch stress as exp(-2t/τ) (τ = η/μ = 1 s here)
        branch = (ss - equilibrium_stress) / (ss[0] - equilibrium_stress)
        exact = np.exp(-2.0 * ts)
        assert np.max(np.abs(branch - exact)) < 20 * ctl.tolerance
        assert ts[-1] == pytest.approx(6.0)
    assert len(loose[0]) < 0.5 * len(tight[0])  # looser tolerance, fewer steps
    steps = np.diff(tight[0])
    assert steps[-1] > 5 * steps[0]  # steps grow as the response flattens
