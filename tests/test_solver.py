"""Finite-element solver: reference state, Newton rate, homogeneous patch vs material point."""

import math

import numpy as np
import pytest
from petsc4py import PETSc

from lce_core.calibrate.material_point import MaterialPoint
from lce_core.cases import SETUPS
from lce_core.cases.base import Fix, Profile, Setup, everywhere
from lce_core.params.case import build_case
from lce_core.solve.solver import LCESolver

# Homogeneous deformation of the patch: F(s) = I + s G, s = t / T.
G = np.array([[0.25, 0.08], [0.04, -0.12]])


class HomogeneousPatch(Setup):
    """Square patch with u = (F(t) - I) X on the whole boundary and φ = 0: uniform fields."""

    def ramp(self, t):
        return t / self.case.duration

    def fixes(self):
        return [Fix("u", everywhere, Profile(lambda x: G @ x[:2], self.ramp)), Fix("phi", everywhere)]

    def load_value(self, t):
        return 0.0


def _patch_case():
    return build_case(
        {
            "case": "freedericksz",
            "preset": "published",
            "material": {"theta0": 30.0},
            "geometry": {"aspect_ratio": 1.0, "nx": 2, "ny": 2},
            "loading": {"rate": 1.0, "phi_max": 5.0 * 3614.16, "steps": 10},
            "numerics": {"inertia": False},
        }
    )


@pytest.fixture(scope="module")
def patch_solver():
    SETUPS["patch"] = HomogeneousPatch
    case = _patch_case()
    case.case = "patch"
    try:
        yield LCESolver(case)
    finally:
        SETUPS.pop("patch", None)


@pytest.mark.slow
def test_homogeneous_patch_matches_material_point_integration(patch_solver):
    s = patch_solver
    case = s.case
    T, n = case.duration, case.loading["steps"]
    thetas, psi_neq = [], []
    area = case.geometry["aspect_ratio"] * case.Ly**2
    for k in range(n):
        assert s.try_step(T / n) is not None, s.last_failure
        th = s.director_angle().x.array
        assert np.ptp(th) < 1e-7  # the director field stays uniform
        thetas.append(th.mean())
        psi_neq.append(s.integrals()["psi_neq"] / area)
    mp = MaterialPoint(case, 1)
    times = np.linspace(0.0, T, n + 1)
    s_of_t = times / T
    pres = {0: 1 + G[0, 0] * s_of_t, 1: G[0, 1] * s_of_t, 2: G[1, 0] * s_of_t, 3: 1 + G[1, 1] * s_of_t}
    res = mp.run(times, {k: v[:, None] for k, v in pres.items()}, free=[5])
    assert np.allclose(thetas, res["g"][1:, 0, 5], rtol=0, atol=1e-9)
    assert np.allclose(psi_neq, res["psi_neq"][1:, 0], rtol=1e-8)
    assert abs(thetas[-1] - math.radians(30.0)) > 0.05  # the director did turn
    J, where = s.min_jacobian()  # uniform J = det F in plane strain
    assert J == pytest.approx(np.linalg.det(np.eye(2) + G), rel=1e-10)
    assert 0.0 < where[0] < 1.0 and 0.0 < where[1] < 1.0


@pytest.fixture(scope="module")
def freedericksz_solver():
    # a new Jacobian at every iteration: the Newton rate judges the consistent tangent
    case = build_case({"case": "freedericksz", "preset": "published", "numerics": {"newton_chord_ratio": 0.0}})
    return LCESolver(case)


def test_reference_state_has_zero_residual(freedericksz_solver):
    s = freedericksz_solver
    s.update_constitutive(0.01)
    assert s.residual_norm() < 1e-13


@pytest.mark.slow
def test_newton_converges_quadratically(freedericksz_solver):
    s = freedericksz_solver
    dt = s.case.duration / 200
    for _ in range(70):  # into the Fréedericksz transition (~4.2 kV)
        assert s.try_step(dt) is not None
    its = s.try_step(4 * dt)  # longer than the last: the predictor is O(Δt²) off
    norms = s.last_norms
    assert its <= 5
    r = np.array(norms)
    prev, nxt = r[1:-1], r[2:]
    judged = (prev < 5e-2) & (nxt > 1e-12)  # asymptotic range, above round-off
    assert judged.sum() >= 2, r
    assert np.all(nxt[judged] <= 50.0 * prev[judged] ** 2), r
    assert r[-1] < 1e-12


@pytest.mark.slow
def test_chord_steps_reach_the_newton_solution_with_fewer_jacobians():
    """Keeping the factorised Jacobian changes the iterates, not the solution: both
    solvers meet the same residual tolerance, so their states agree to it, and the
    chord solver assembles fewer Jacobians (iterations after the first of each step
    reuse it while they contract fast enough)."""
    PETSc.Log.begin()
    factorisations = PETSc.Log.Event("MatLUFactorNum")
    runs = {}
    for ratio in (0.0, 0.1):
        case = build_case({"case": "freedericksz", "preset": "published", "numerics": {"newton_chord_ratio": ratio}})
        s = LCESolver(case)
        dt = case.duration / 100
        fresh, its = 0, 0
        before = factorisations.getPerfInfo()["count"]
        for _ in range(40):  # through the Fréedericksz transition (~4.2 kV)
            its += s.try_step(dt)
            fresh += sum(s.newton.fresh)
            assert s.newton.fresh[0]  # each step starts from a Jacobian of its own
        # a kept Jacobian is not factorised again
        assert factorisations.getPerfInfo()["count"] - before == fresh
        runs[ratio] = (s.state.w.x.array.copy(), fresh, its)
    (w_newton, j_newton, it_newton), (w_chord, j_chord, it_chord) = runs[0.0], runs[0.1]
    assert j_newton == it_newton  # chord ratio 0: a Jacobian per iteration
    assert j_chord < 0.8 * j_newton
    assert it_chord > it_newton  # linear, not quadratic, convergence in the chord steps
    assert np.max(np.abs(w_chord - w_newton)) < 1e-8 * np.max(np.abs(w_newton))


def test_a_failed_solve_with_chord_steps_is_retried_with_full_newton(freedericksz_solver, monkeypatch):
    """A chord step must never cost a step that full Newton would take: where a solve
    that kept its Jacobian fails, the same step is solved again with a new Jacobian at
    every iteration; a solve that used none fails at once."""
    from lce_core.solve.newton import NewtonFailure

    s = freedericksz_solver
    nw = s.newton
    calls = []

    def solve(chord_used):
        calls.append(nw.rules.chord_ratio)
        if len(calls) == 1:
            nw.fresh = [True, not chord_used]
            raise NewtonFailure("stagnated")
        nw.fresh = [True]
        return 1, [1.0, 1e-12]

    nw.rules.chord_ratio = 0.1
    for chord_used, expected in ((True, [0.1, 0.0]), (False, [0.1])):
        calls.clear()
        monkeypatch.setattr(nw, "solve", lambda c=chord_used: solve(c))
        t = s.t
        its = s.try_step(1e-3)
        assert calls == expected
        assert (its == 1) == chord_used and s.t == (t + 1e-3 if chord_used else t)
        assert nw.rules.chord_ratio == 0.1  # restored after the retry
    nw.rules.chord_ratio = 0.0
