"""Stability from the quasi-static tangent: Euler buckling, Sylvester counts, classification."""

import json
import math
from pathlib import Path

import numpy as np
import pytest
from fakes import classified
from mpi4py import MPI
from regression_support import REFERENCE as COARSE_REFERENCE
from regression_support import ROOT, coarse_config

from lce_core.analysis import regression as rg
from lce_core.analysis.aggregate import load_history, run_thresholds
from lce_core.params.case import load_case
from lce_core.run.runner import EXIT_OK, run_case
from lce_core.solve import mumps
from lce_core.solve.solver import LCESolver
from lce_core.stability import Assessment, CriticalPoint, StabilityAnalysis, StabilityMonitor
from lce_core.study.sweeps import expand

CASES = Path(__file__).resolve().parent.parent / "config" / "cases"


def euler_strain(slenderness):
    """Critical end shortening of a thin clamped-clamped strip, π²/3 (h/L)²."""
    return math.pi**2 / 3.0 / slenderness**2


def _strip(tmp_path, slenderness, hold=False, reach=1.4, steps=14):
    over = {
        "geometry.aspect_ratio": float(slenderness),
        "geometry.nx": 4 * slenderness,
        "geometry.hold_midspan": hold,
        "loading.steps": steps,
        "loading.shortening": reach * euler_strain(slenderness) * (2.05 if hold else 1.0),
        "numerics.critical_rtol": 1e-5,
    }
    code, status = run_case(load_case(CASES / "euler-strip.yaml", over), tmp_path, write_fields=False)
    assert code == EXIT_OK, status
    ds = load_history(tmp_path / "history.nc")
    return ds, 1.0 - float(ds.attrs["critical_load"])


@pytest.fixture(scope="module")
def strips(tmp_path_factory):
    return {
        key: _strip(tmp_path_factory.mktemp(f"strip-{key[0]}-{key[1]}"), *key)
        for key in ((20, False), (40, False), (20, True))
    }


@pytest.mark.slow
def test_clamped_strip_buckles_at_the_euler_strain_in_the_first_mode(strips):
    ds20, eps20 = strips[(20, False)]
    ds40, eps40 = strips[(40, False)]
    err20, err40 = abs(eps20 / euler_strain(20) - 1.0), abs(eps40 / euler_strain(40) - 1.0)
    assert err20 < 0.05
    assert err40 < err20  # the thinner strip is closer to the beam limit
    for ds in (ds20, ds40):
        assert ds.attrs["instability"] == "buckling"
        assert int(ds.attrs["critical_mode"]) == 1
        assert float(ds.attrs["critical_parity"]) > 0.9  # symmetric about mid-span
    # the count is 0 before the critical shortening and 1 after it (first mode only)
    count, lam = ds20["unstable_count"].values, ds20["stretch"].values
    assert np.all(count[lam > 1.0 - eps20] == 0) and count[-1] == 1
    ev = ds20["stability_eigenvalues"].values[:, 0]
    assert ev[0] > 0 > ev[-1]


@pytest.mark.slow
def test_stop_at_critical_ends_the_run_at_the_located_critical_point(strips, tmp_path):
    ds_full, eps_full = strips[(20, False)]
    case = load_case(
        CASES / "euler-strip.yaml",
        {
            "geometry.nx": 80,
            "loading.steps": 14,
            "loading.shortening": 1.4 * euler_strain(20),
            "numerics.critical_rtol": 1e-5,
            "numerics.stop_at": "critical",
            "numerics.branch_switching": True,  # not done: the run ends at this point
        },
    )
    code, status = run_case(case, tmp_path, write_fields=False)
    assert code == EXIT_OK
    assert status.startswith("unstable at") and "buckling mode 1" in status, status
    ds = load_history(tmp_path / "history.nc")
    # the same critical point as the run to the end, which had steps beyond it
    assert 1.0 - float(ds.attrs["critical_load"]) == pytest.approx(eps_full, rel=1e-6)
    assert ds.sizes["time"] < ds_full.sizes["time"]
    # ... and the run ends with the first step past it, left there (not switched)
    step = 1.4 * euler_strain(20) / 14
    assert eps_full <= 1.0 - float(ds["stretch"].values[-1]) < eps_full + step
    assert status.endswith(f"step ended at λ = {float(ds['stretch'].values[-1]):.4f}")
    assert "branch switching" not in (tmp_path / "run.log").read_text()


@pytest.mark.slow
def test_holding_mid_span_selects_the_antisymmetric_mode(strips):
    ds, eps = strips[(20, True)]
    _, eps1 = strips[(20, False)]
    assert int(ds.attrs["critical_mode"]) == 2
    assert float(ds.attrs["critical_parity"]) < -0.9
    # clamped-clamped column: second critical load 8.18 π² EI / L² against 4 π² EI / L²
    # (ratio 2.046); shear deformation lowers the shorter second mode more
    assert 0.9 * 2.046 < eps / eps1 < 2.046


@pytest.fixture(scope="module")
def strip_solver():
    case = load_case(
        CASES / "euler-strip.yaml",
        {"geometry.nx": 40, "geometry.ny": 2, "loading.shortening": 0.02, "loading.steps": 10},
    )
    s = LCESolver(case, comm=MPI.COMM_SELF)
    return s, StabilityAnalysis(s, "eigen", n_eigs=6)


def _step_to(solver, shortening):
    rate = solver.case.loading["strain_rate"]
    while solver.t < shortening / rate * (1.0 - 1e-12):
        assert solver.try_step(min(2e-3 / rate, shortening / rate - solver.t)) is not None


@pytest.mark.slow
def test_inertia_count_equals_the_negative_eigenvalues_before_and_after_a_crossing(strip_solver):
    solver, stab = strip_solver
    eps1 = euler_strain(20)
    counts = []
    for shortening in (0.5 * eps1, 1.5 * eps1):  # below the first, between the first and second
        _step_to(solver, shortening)
        inertia = stab.assess(eigen=False)
        eigen = stab.assess(eigen=True)
        assert inertia.unstable_count == eigen.unstable_count == len(eigen.negative())
        counts.append(inertia.unstable_count)
    assert counts == [0, 1]


@pytest.mark.slow
def test_negative_pairs_sought_are_capped_and_the_nearest_zero_kept(strip_solver, monkeypatch):
    """Past the second Euler load two modes are negative. Asked for every negative pair,
    the solve finds both; capped at one (where director folds pile up by the tens, see
    `_eigen`), it keeps the one nearest zero: the mode that crossed last."""
    from lce_core.stability import analysis as stability

    solver, _ = strip_solver
    _step_to(solver, 2.3 * euler_strain(20))
    one = StabilityAnalysis(solver, "eigen", n_eigs=1)
    full = one.assess(all_negative=True)
    assert full.unstable_count == 2 and len(full.negative()) == 2
    monkeypatch.setattr(stability, "MAX_NEGATIVE_PAIRS", 1)
    capped = one.assess(all_negative=True)
    assert capped.unstable_count == 2 and len(capped.negative()) == 1
    assert capped.negative()[0][0] == pytest.approx(max(lam for lam, _ in full.negative()), rel=1e-6)
    one.destroy()


def test_classification_tells_folds_and_localised_modes_from_global_ones():
    solver = LCESolver(load_case(CASES / "freedericksz-published.yaml"), comm=MPI.COMM_SELF)
    stab = StabilityAnalysis(solver, "inertia")
    x = stab.A.createVecRight()

    def kind(dofs, values):
        x.set(0.0)
        x.setValues(np.asarray(dofs, dtype=np.int32), values)
        x.assemble()
        return stab.classify(x)["instability"]

    assert kind(solver.theta_map[:1], [1.0]) == "director-fold"  # θ at one node
    assert kind(solver.u_map[:2], [1.0, 1.0]) == "pullin"  # one node moves
    X = solver.Vu.tabulate_dof_coordinates()[:, 0]
    ux = np.sin(np.pi * X / X.max())  # every node moves
    assert kind(solver.u_map.reshape(-1, 2)[:, 1], ux) == "buckling"
    stab.destroy()


def test_the_ldlt_factorisations_take_their_mumps_controls_from_the_policy():
    """Inertia and shift-invert factorisations: the ICNTL of `mumps.ldlt_options` (null
    pivots, whole-factor inertia, ordering, scaling, workspace) on the factor MUMPS made."""
    solver = LCESolver(load_case(CASES / "freedericksz-published.yaml"), comm=MPI.COMM_SELF)
    solver.update_constitutive(solver.case.duration / solver.case.loading["steps"])
    stab = StabilityAnalysis(solver, "eigen", n_eigs=1)
    stab.assess(eigen=False)
    stab.assess(eigen=True)
    wanted = mumps.ldlt_options(solver.comm)
    assert wanted[14] == 100 and wanted[13] == 1 and wanted[24] == 1
    for ksp in (stab._ksp, stab._eps.getST().getKSP()):
        pc = ksp.getPC()
        assert (pc.getType(), pc.getFactorSolverType()) == ("cholesky", "mumps")
        factor = pc.getFactorMatrix()
        assert {k: factor.getMumpsIcntl(k) for k in wanted} == wanted
    stab.destroy()


@pytest.mark.parametrize("formulation", ["two-field", "three-field"])
@pytest.mark.parametrize(
    "name, overrides",
    [
        ("freedericksz-published.yaml", {}),
        ("bending-published.yaml", {"geometry.nx": 10, "geometry.ny": 2}),
        ("bending-published.yaml", {}),  # published mesh: its LDLᵀ needs more than MUMPS's workspace estimate
        ("buckling-published.yaml", {"geometry.nx": 10, "geometry.ny": 2}),
        ("uniaxial-paper.yaml", {"geometry.nx": 4, "geometry.ny": 2}),
        ("euler-strip.yaml", {"geometry.nx": 20, "geometry.ny": 2}),
    ],
)
def test_reference_state_has_no_unstable_mode(name, overrides, formulation):
    case = load_case(CASES / name, dict(overrides, **{"numerics.formulation": formulation}))
    solver = LCESolver(case, comm=MPI.COMM_SELF)
    solver.update_constitutive(solver.case.duration / solver.case.loading["steps"])
    stab = StabilityAnalysis(solver, "eigen")
    # the negatives owed by the saddle: the p dofs (continuous P1, or P1-disc with one
    # J̃ per p dof, which owes none) and the free φ dofs
    free_phi = solver.V1.dofmap.index_map.size_global - sum(
        bc.dof_indices()[0].size for bc in solver.bcs if bc.function_space.component() == [3]
    )
    n_p = solver.state.collapse(1)[0].dofmap.index_map.size_global
    if solver.state.three_field:
        assert solver.state.collapse(solver.state.jt_index)[0].dofmap.index_map.size_global == n_p
        cells = solver.msh.topology.index_map(solver.msh.topology.dim).size_global
        assert n_p == 3 * cells  # P1-disc (1, X, Y) on quadrilaterals and triangles alike
    assert stab.expected_negatives == n_p + free_phi
    a = stab.assess()
    assert a.unstable_count == 0
    assert np.nanmin(a.eigenvalues) > 0
    assert a.asymmetry < 1e-10  # at the reference state the branch tangent is symmetric too
    stab.destroy()


def _coarse_row(sweep):
    """The run of `sweep` of the coarse regression sweep (tests/reference/coarse.yaml): its
    case, and its row of the reference table that case computed (thresholds-coarse.csv)."""
    config = coarse_config()
    (run,) = expand(config["sweeps"][sweep])
    ref = rg.read_table(COARSE_REFERENCE)
    (row,) = ref[(ref["sweep"] == sweep) & (ref["run"] == run["id"])].to_dict("records")
    return load_case(ROOT / config["sweeps"][sweep]["case"], run["overrides"]), row


@pytest.mark.slow
def test_bilayer_buckling_is_located_from_the_tangent_before_the_jump(tmp_path):
    """The tangent loses stability in a global mode before the mid-line jumps, on the coarse
    sweep's 40×4 mesh (on 20×2 the lowest eigenvalue only dips to ~0.005 and recovers: an
    imperfect bifurcation); the values are those of its row of the coarse reference."""
    case, ref = _coarse_row("coarse_buckling")
    assert case.numerics["branch_switching"]  # buckling-published.yaml switches branches
    code, status = run_case(case, tmp_path, write_fields=False)
    assert code == EXIT_OK, status
    ds = load_history(tmp_path / "history.nc")
    assert ds.attrs["instability"] == "buckling"
    # critical point from the tangent: 3832.8 V in mode 1 (bisected to 3.4 V), within 1 %
    assert float(ds.attrs["critical_load"]) == pytest.approx(1e3 * float(ref["critical_kV"]), rel=0.01)
    assert int(ds.attrs["critical_mode"]) == int(float(ref["critical_mode"])) == 1
    # the run switches onto the mode-1 branch there, and leaves it where mode 2 turns unstable
    # (4159 V in this run's log); the buckle that forms is mode 2 (mode 2 also without switching
    # on this mesh, where the mid-line jumps at 4.125 kV instead: the switch moves the jump)
    assert "branch switching, critical mode added" in (tmp_path / "run.log").read_text()
    buckling = [e for e in json.loads(ds.attrs["stability_events_json"]) if e["instability"] == "buckling"]
    assert [e["mode"] for e in buckling[:2]] == [1, 2]
    assert buckling[1]["load"] == pytest.approx(4159.4, rel=0.01)
    th = run_thresholds(ds)
    assert th["buckling_mode"] == int(float(ref["buckling_mode"])) == 2
    assert th["buckling_critical_kV"] == pytest.approx(float(ref["buckling_critical_kV"]), rel=0.01)
    assert ds["stability_eigenvalues"].dims == ("time", "eig")
    assert ds["unstable_count"].attrs["units"] == "1"


@pytest.mark.slow
def test_branch_switching_adds_the_critical_mode_with_the_configured_sign_and_amplitude():
    """At the critical point the monitor adds a v to the state, v the critical eigenvector
    scaled to max |u| = numerics.branch_switch_amplitude and signed so that its largest |u|
    component is positive, once, to the iterate and its committed copies (no velocity);
    `switched` is recorded (the checkpoint carries it)."""
    amplitude = 0.004  # not the default 1e-3
    case = load_case(
        CASES / "euler-strip.yaml",
        {
            "geometry.nx": 40,
            "geometry.ny": 2,
            "loading.steps": 14,
            "loading.shortening": 1.4 * euler_strain(20),
            "numerics.critical_rtol": 1e-5,
            "numerics.branch_switching": True,
            "numerics.branch_switch_amplitude": amplitude,
        },
    )
    solver = LCESolver(case, comm=MPI.COMM_SELF)
    dt = case.duration / case.loading["steps"]
    monitor = StabilityMonitor(solver, case.numerics, dt)
    switches = []
    perturb = solver.perturb

    def spy(dw):
        switches.append({"before": solver.save_state(), "switched": monitor.switched})
        perturb(dw)
        switches[-1]["after"] = solver.save_state()

    solver.perturb = spy
    assert not monitor.switched
    while solver.t < case.duration * (1.0 - 1e-12):
        monitor.before_step()
        assert solver.try_step(dt) is not None
        monitor.after_step()
    assert monitor.switched and monitor.checkpoint_state()["switched"]
    assert len(switches) == 1 and not switches[0]["switched"]
    cp = monitor.critical
    assert cp.instability == "buckling" and cp.mode == 1
    before, after = switches[0]["before"], switches[0]["after"]
    # the state switched is the critical one
    assert solver.setup.load_value(before["t"]) == pytest.approx(cp.load, rel=1e-12)
    assert after["t"] == before["t"]
    # after - before = c v, |c| max |v_u| = amplitude, + at the largest |v_u|
    v = cp.vector.getArray(readonly=True).copy()  # one rank: the owned dofs are all of W
    dw = after["w"] - before["w"]
    assert v.size == dw.size
    c = (dw @ v) / (v @ v)
    assert np.linalg.norm(dw - c * v) <= 1e-12 * np.linalg.norm(dw)
    vu = v[solver.u_map]
    assert abs(c) * np.abs(vu).max() == pytest.approx(amplitude, rel=1e-12)
    k = np.argmax(np.abs(vu))
    assert dw[solver.u_map][k] == pytest.approx(amplitude, rel=1e-12)
    assert np.abs(dw[solver.u_map]).max() == pytest.approx(amplitude, rel=1e-12)
    # the committed copies move with it, and no velocity or acceleration is created
    assert np.array_equal(after["w_n"] - before["w_n"], dw)
    assert np.array_equal(after["u_n"] - before["u_n"], dw[solver.u_map])
    assert np.array_equal(after["v_n"], before["v_n"]) and np.array_equal(after["a_n"], before["a_n"])
    monitor.destroy()


class _FakeAnalysis:
    """Negative modes in R³ by solver state: e0 a fold, e1 a global (non-fold) mode,
    e2 a new fold; a mode is a fold when its second component is small."""

    def __init__(self, solver, negatives_by_state):
        self.solver, self.negatives_by_state = solver, negatives_by_state
        self.negative_modes, self.negative_count = None, -1

    def assess(self, all_negative=False):
        vecs = self.negatives_by_state[self.solver.state]
        self.negative_modes, self.negative_count = list(vecs), len(vecs)
        return Assessment(len(vecs), np.full(4, np.nan), 0.0, vecs, [-1.0] * len(vecs))

    @staticmethod
    def overlap(v, w):
        return abs(v @ w) / (np.linalg.norm(v) * np.linalg.norm(w))

    @staticmethod
    def classify(v):
        return classified(v, global_mode=1, local_share=1.0, n_coefficients=3)


class _FakeSolver:
    class setup:
        electric = False

        @staticmethod
        def load_value(t):
            return t

    def __init__(self):
        self.state, self.t = "after", 2.0

    def save_state(self):
        return {"t": self.t, "state": self.state}

    def restore_state(self, saved):
        self.t, self.state = saved["t"], saved["state"]


def _monitor_after_a_fold(cache, before=None, after=None):
    """A monitor past its first (bisected) fold e0, at a rise where e2 is the new mode;
    e1, a global mode, was already negative before the step. `cache`: the last full
    assessment's negatives are those before the step (True), are from a state with
    another count ("stale"), or there are none (False)."""
    e0, e1, e2 = np.eye(3)
    before = [e0, e1] if before is None else before
    solver = _FakeSolver()
    analysis = _FakeAnalysis(solver, {"before": before, "after": [e0, e1, e2] if after is None else after})
    if cache == "stale":
        analysis.negative_modes, analysis.negative_count = [e0], 1
    elif cache:
        analysis.negative_modes, analysis.negative_count = list(before), len(before)
    m = object.__new__(StabilityMonitor)
    m.solver, m.analysis, m.log = solver, analysis, lambda msg: None
    m.events = [CriticalPoint(0.5, (0.4, 0.5), -1.0, vector=e0, **analysis.classify(e0))]
    m._before = {"t": 1.0, "state": "before"}
    m._last = Assessment(len(before), np.full(4, np.nan), 0.0)
    return m, analysis


@pytest.mark.parametrize("cache", [True, "stale", False])
def test_a_rise_whose_only_new_mode_is_a_fold_is_listed_without_bisection(cache):
    m, analysis = _monitor_after_a_fold(cache)
    assert m._repeated_fold(None)  # e1 was negative before the step: only e2 is new
    assert [e.instability for e in m.events] == ["director-fold"] * 2
    assert m.events[-1].vector is None and m.events[-1].bracket == (1.0, 2.0)
    assert m.solver.state == "after"  # left in the state it assessed
    assert len(analysis.negative_modes) == 3  # the rise's modes are the next rise's known ones
    # a new global mode is bisected
    e0 = np.eye(3)[0]
    m, _ = _monitor_after_a_fold(cache, before=[e0], after=[e0, np.array([0.0, 1.0, 1.0])])
    assert not m._repeated_fold(None)


def test_a_failed_bisection_step_is_retried_in_two_and_four_parts():
    from lce_core.stability.locate import _step_to_mid_load

    class Solver:
        def __init__(self, longest):
            self.longest, self.t, self.steps = longest, 0.0, []

        def restore_state(self, saved):
            self.t = saved["t"]

        def try_step(self, dt):
            if dt > self.longest:
                return None
            self.steps.append(dt)
            self.t += dt
            return 1

    s = Solver(longest=0.3)  # only a quarter of the span converges
    assert _step_to_mid_load(s, {"t": 1.0}, 1.0)
    assert s.steps == [0.25] * 4 and s.t == pytest.approx(2.0)  # from the start, not from a failed try
    s = Solver(longest=0.1)
    assert not _step_to_mid_load(s, {"t": 1.0}, 1.0)


def test_a_step_tangent_whose_branch_relaxation_fails_falls_back_to_the_branches_at_fv_n(monkeypatch):
    """Where the relaxation of the branches over Δt at fixed F fails (near a collapsing
    cell), the step tangent is assembled with the branches linearised at Fv_n for the same
    Δt, counted in `tangent_fallbacks`, and the branch state is left as it was."""
    from mpi4py import MPI

    from lce_core.fem.branches import LocalUpdateError
    from lce_core.params import load_case
    from lce_core.solve.solver import RATE_CONSTANTS, LCESolver

    case = load_case(
        "config/cases/euler-strip.yaml",
        {"material.branches": [{"mu": 0.7e6, "tau": 0.5}], "geometry.nx": 20, "geometry.ny": 2},
    )
    s = LCESolver(case, comm=MPI.COMM_SELF)
    dt = case.duration / case.loading["steps"]
    s.update_constitutive(dt)
    for _ in range(3):
        assert s.try_step(dt) is not None
    v = s.viscous
    before = v.save_state()

    def failing(dt):
        raise LocalUpdateError("backward-Euler update of the Maxwell branches did not converge")

    monkeypatch.setattr(v, "update", failing)
    A = s.create_tangent_matrix()
    s.assemble_quasi_static_tangent(A, dt)
    assert s.tangent_fallbacks == 1
    assert np.array_equal(v.Fv, before["arrays"]["Fv"]) and np.array_equal(v.Fv_n, before["arrays"]["Fv_n"])
    saved = v.tangent.x.array.copy()
    v.set_g(s.qd.evaluate(s.forms.g_expr))
    v.linearise_committed(dt)
    B = s.create_tangent_matrix()
    s._assemble_jacobian(B, dict.fromkeys(RATE_CONSTANTS, 0.0))
    v.tangent.x.array[:] = saved
    B.axpy(-1.0, A)
    assert B.norm() <= 1e-12 * A.norm()
