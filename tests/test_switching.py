"""Branch switching with the whole state perturbed, sets of modes compared by principal
angles (mode exchanges), and the full non-symmetric tangent at a critical point.

The Euler strip (case type `compression`, director held, no field) with one Maxwell
branch and no director viscosity, dashpot or inertia: the only memory a step has of
the last is the branches' committed Fv. A seed added to (u, θ) alone is forgotten
at the next step, and Newton returns to the straight, unstable path.
"""

import json
import math
import pickle
from pathlib import Path

import numpy as np
import pytest
from fakes import classified
from mpi4py import MPI
from petsc4py import PETSc

from lce_core.analysis.aggregate import load_history
from lce_core.fem.branches import NV
from lce_core.model.kinematics import block_det
from lce_core.params.case import load_case
from lce_core.run.runner import EXIT_OK, run_case
from lce_core.solve.solver import LCESolver
from lce_core.stability import Assessment, CriticalPoint, StabilityMonitor
from lce_core.stability.modes import compare_modes

CASES = Path(__file__).resolve().parent.parent / "config" / "cases"
EULER = math.pi**2 / 3.0 / 20**2  # Euler strain of the L/h = 20 strip
BRANCH = [{"mu": 7e5, "tau": 0.5}]  # μ1 = μ0, τ' = 0.25 s: partly relaxed on the ramp (docs/stability.md)


def _strip_run(out, **over):
    sets = {
        "geometry.nx": 40,
        "geometry.ny": 2,
        "material.branches": BRANCH,
        "numerics.branch_switching": True,
    }
    sets.update(over)
    case = load_case(CASES / "euler-strip.yaml", sets)
    assert case.material["rotational_viscosity"] == case.material["eta0"] == 0.0  # no θ̇, Ḟ memory
    assert not case.numerics["inertia"]
    code, status = run_case(case, out, write_fields=False)
    assert code == EXIT_OK, status
    return load_history(out / "history.nc")


@pytest.mark.slow
def test_a_switched_strip_without_director_viscosity_leaves_the_straight_path(tmp_path):
    """Seeded at the critical point with its mode (1e-3 Ly), the strip buckles: the mid-line
    amplitude grows to the order of the thickness and the buckled state is stable. With
    only (u, θ) seeded the amplitude falls to 1e-12 of Ly at the next step and the count
    stays 1 to the end (checked with the old perturbation)."""
    ds = _strip_run(tmp_path, **{"loading.steps": 60, "loading.shortening": 1.9 * EULER})
    assert ds.attrs["instability"] == "buckling" and int(ds.attrs["critical_mode"]) == 1
    assert "branch switching, critical mode added" in (tmp_path / "run.log").read_text()
    ly = float(ds.attrs["param_geometry_Lx"]) / float(ds.attrs["param_geometry_aspect_ratio"])
    seed = 1e-3 * ly
    shortening = 1.0 - ds["stretch"].values
    amplitude, count = ds["midline_amplitude"].values, ds["unstable_count"].values
    after = shortening >= (1.0 - float(ds.attrs["critical_load"])) * (1.0 - 1e-12)  # the switched state on
    assert np.all(amplitude[~after] < 1e-4 * seed)  # straight up to the critical point
    assert np.all(amplitude[after] > 0.5 * seed)  # the seed is never lost ...
    assert amplitude[-1] > 300.0 * seed  # ... and grows to a buckle about a thickness deep
    assert np.all(np.diff(amplitude[after][3:]) > 0)
    assert count[-1] == 0  # on the buckled branch, stable


def _bilayer_monitor():
    """A coarse buckling-published bilayer (five branches, free θ, Newmark inertia, γ1 > 0)
    one step from the reference state, with its monitor."""
    case = load_case(CASES / "buckling-published.yaml", {"geometry.nx": 10, "geometry.ny": 2})
    solver = LCESolver(case, comm=MPI.COMM_SELF)
    dt = case.duration / case.loading["steps"]
    monitor = StabilityMonitor(solver, case.numerics, dt)
    for _ in range(2):
        assert solver.try_step(dt) is not None
    return solver, monitor, dt


def _branch_update(solver, saved, g, dt):
    """Fv of one branch update over dt to the point values g from the saved branch state."""
    v = solver.viscous
    v.restore_state(saved)
    v.set_g(g)
    v.update(dt)
    return np.array(v.Fv)


def test_switching_perturbs_every_piece_of_the_state():
    """After `_perturb`: w and the committed w_n by the same c v, so θ_n (the θ of w_n, which
    the director viscosity reads) too; the Newmark u_n by its u part, v_n and a_n not at
    all; the branches' Fv and Fv_n by the branch update over the nominal step linearised:
    the difference of two updates, to first order in the amplitude, isochoric."""
    solver, monitor, dt = _bilayer_monitor()
    vec = monitor.analysis.assess(eigen=True).vectors[0]  # the lowest mode: u and θ parts
    before = solver.save_state()
    g0 = solver.qd.evaluate(solver.forms.g_expr).reshape(solver.qd.npoints, -1)
    monitor._perturb(vec)
    after = solver.save_state()
    v = vec.getArray(readonly=True)
    dw = after["w"] - before["w"]
    c = (dw @ v) / (v @ v)
    assert np.linalg.norm(dw - c * v) <= 1e-12 * np.linalg.norm(dw)
    u, th = solver.u_map, solver.theta_map
    assert np.abs(dw[u]).max() == pytest.approx(monitor.amplitude, rel=1e-12)
    assert np.abs(dw[th]).max() > 1e-3 * monitor.amplitude  # the mode turns the director
    np.testing.assert_array_equal(after["w_n"] - before["w_n"], dw)  # θ_n with it
    np.testing.assert_array_equal(after["u_n"] - before["u_n"], dw[u])
    for k in ("v_n", "a_n"):
        np.testing.assert_array_equal(after[k], before[k])  # no velocity, no acceleration
    fv0, fv1 = before["viscous"]["arrays"], after["viscous"]["arrays"]
    dFv = fv1["Fv_n"] - fv0["Fv_n"]
    np.testing.assert_array_equal(fv1["Fv"] - fv0["Fv"], dFv)  # iterate and committed alike
    # what a step of dt from the committed state makes of the seed, to first order
    g1 = solver.qd.evaluate(solver.forms.g_expr).reshape(solver.qd.npoints, -1)
    expected = _branch_update(solver, before["viscous"], g1, dt) - _branch_update(solver, before["viscous"], g0, dt)
    solver.restore_state(after)
    assert np.abs(expected).max() > 1e-3 * np.abs(g1 - g0).max()  # over dt the branches flow with the seed
    assert np.abs(dFv - expected).max() < 0.01 * np.abs(expected).max()
    det = block_det(fv1["Fv_n"].reshape(-1, NV)) - block_det(fv0["Fv_n"].reshape(-1, NV))
    assert np.abs(det).max() < 1e-3 * np.abs(dFv).max()  # isochoric to first order
    monitor.destroy()


def test_the_new_critical_point_fields_survive_a_checkpoint():
    solver, monitor, _ = _bilayer_monitor()
    a = monitor.analysis.assess(eigen=True)
    info = monitor.analysis.classify(a.vectors[0]) | {"instability": "buckling"}
    monitor.events.append(
        CriticalPoint(
            load=0.5,
            bracket=(0.49, 0.5),
            eigenvalue=-1e-3,
            vector=a.vectors[0],
            event="exchange",
            bracket_eigenvalues=(2e-4, -1e-3),
            bracket_eigenvalues_nonsymmetric=(2.1e-4, -1.1e-3),
            skew_coupling=3e-5,
            skew_ratio=0.2,
            **info,
        )
    )
    state = pickle.loads(pickle.dumps(monitor.checkpoint_state()))
    monitor.events = []
    monitor.restore_checkpoint(state)
    (e,) = monitor.events
    assert (e.event, e.bracket_eigenvalues, e.bracket_eigenvalues_nonsymmetric) == (
        "exchange",
        (2e-4, -1e-3),
        (2.1e-4, -1.1e-3),
    )
    assert (e.skew_coupling, e.skew_ratio) == (3e-5, 0.2)
    np.testing.assert_array_equal(e.vector.getArray(), a.vectors[0].getArray())
    attrs = monitor.attributes()
    assert attrs["critical_event"] == "exchange" and attrs["critical_skew_coupling_units"] == "1"
    assert json.loads(attrs["stability_events_json"])[0]["eigenvalue_nonsymmetric"] == -1.1e-3
    monitor.destroy()


@pytest.mark.slow
def test_the_full_tangent_crosses_zero_with_its_symmetric_part(tmp_path):
    """An anisotropic strip (r = 1.5, director held at 30°) with a branch: the condensed
    tangent is not symmetric (‖A - Aᵀ‖/‖A + Aᵀ‖ ~ 1e-5), and at both ends of the final
    bracket the eigenvalue nearest zero of A is that of its symmetric part to 1e-4 of
    itself, positive on the stable side and negative on the other. The two lowest modes
    are of opposite parity under the strip's half-turn symmetry, so A does not couple them."""
    sets = {
        "loading.steps": 14,
        "loading.shortening": 1.6 * EULER,
        "material.r": 1.5,
        "material.theta0": 30.0,
        "numerics.critical_rtol": 1e-4,
        "numerics.stop_at": "critical",
    }
    ds = _strip_run(tmp_path, **sets)
    assert ds.attrs["instability"] == "buckling"
    asymmetry = ds["tangent_asymmetry"].values
    assert 1e-7 < asymmetry[-1] < 1e-3
    sym = np.asarray(ds.attrs["critical_bracket_eigenvalues"])
    full = np.asarray(ds.attrs["critical_bracket_eigenvalues_nonsymmetric"])
    assert sym[0] > 0 > sym[1] and full[0] > 0 > full[1]
    np.testing.assert_allclose(full, sym, rtol=1e-4)
    assert float(ds.attrs["critical_eigenvalue_nonsymmetric"]) == full[1]
    for name in ("critical_eigenvalue_nonsymmetric", "critical_bracket_eigenvalues", "critical_skew_coupling"):
        assert ds.attrs[f"{name}_units"] == "1"
    assert abs(float(ds.attrs["critical_skew_coupling"])) < 1e-9 * abs(sym[1]) + 1e-14
    (event,) = json.loads(ds.attrs["stability_events_json"])
    assert event["event"] == "rise" and event["eigenvalue_nonsymmetric"] == pytest.approx(full[1], rel=1e-12)


# ---------------------------------------------------------------- principal angles


def _mass_and_vectors(columns, weights):
    """A diagonal mass B and the columns as PETSc vectors (B-inner products weigh entries)."""
    n = len(weights)
    B = PETSc.Mat().createAIJ((n, n), nnz=1, comm=MPI.COMM_SELF)
    for i, w in enumerate(weights):
        B.setValue(i, i, w)
    B.assemble()
    vecs = []
    for col in columns:
        v = PETSc.Vec().createSeq(n)
        v.getArray()[:] = col
        vecs.append(v)
    return B, vecs


def _b_unit(B, x):
    """x scaled to unit B-norm (numpy, diagonal B)."""
    d = B.getDiagonal().getArray()
    return x / math.sqrt(x @ (d * x))


def test_a_rotated_near_degenerate_pair_is_not_new_but_a_turned_subspace_is():
    """e1, e2 a near-degenerate pair (B-orthogonal), e3 another mode. One by one, the pair
    rotated by 45° looks like neither of its old members (B-overlap 0.71 with both), yet
    it spans the same plane: no new direction. Against e1 alone, the pair holds one new
    direction, e2 itself (90°), with the Ritz value of e2 in the pair. e3 against e1 is
    a turned subspace (90°): a mode exchange."""
    weights = [1.0, 2.0, 0.5, 4.0]
    e = np.eye(4)
    B, (e1, e2, e3) = _mass_and_vectors([e[0], e[1] / math.sqrt(2.0), e[2] * math.sqrt(2.0)], weights)
    plus, minus = e1 + e2, e1 - e2  # B-orthogonal: ‖e1‖_B = ‖e2‖_B = 1
    pair = [(-1.0, plus), (-2.0, minus)]
    same = compare_modes(B, pair, [e1, e2])
    assert same.new == [] and same.largest_angle < 1e-6
    grown = compare_modes(B, pair, [e1])
    ((lam, vec),) = grown.new
    assert grown.largest_angle == pytest.approx(90.0, abs=1e-6)
    x = vec.getArray()
    assert abs(x @ (np.array(weights) * _b_unit(B, e[1]))) == pytest.approx(1.0, abs=1e-12)  # ±e2, B-unit
    assert lam == pytest.approx(-1.5, abs=1e-12)  # Rayleigh quotient of e2 = (plus - minus)/2
    exchanged = compare_modes(B, [(-1.0, e3)], [e1])
    assert exchanged.largest_angle == pytest.approx(90.0) and len(exchanged.new) == 1
    # nothing known: the pairs themselves, lowest first
    assert [p[0] for p in compare_modes(B, pair, []).new] == [-2.0, -1.0]
    # a known set that holds a mode twice (an event's and a state's) is one direction
    assert compare_modes(B, [(-1.0, plus)], [e1, e1, e2]).new == []


class _Classify:
    """Global mode where the second component dominates, else a fold (numpy vectors)."""

    @staticmethod
    def classify(v):
        return classified(v, global_mode=2, local_share=0.0)


def _monitor(before, events=()):
    class Setup:
        electric = False

        @staticmethod
        def load_value(t):
            return 1.0 - t

    class Solver:
        setup, t = Setup, 0.2

    m = object.__new__(StabilityMonitor)
    m.solver, m.analysis, m.log, m.events = Solver(), _Classify(), lambda msg: None, list(events)
    m._last, m._last_t = Assessment(len(before), np.full(4, np.nan), 0.0, before, [-1.0] * len(before)), 0.1
    return m


def test_a_mode_that_destabilises_as_another_stabilises_is_an_event():
    """Count 1 → 1, the negative mode a fold before and a global mode after: an exchange,
    and the run's critical point (its first instability that deforms the body). A pair
    that only rotates within its span is not one."""
    e0, e1, e2 = np.eye(3)
    m = _monitor([e0])
    m._mode_exchange(Assessment(1, np.full(4, np.nan), 0.0, [e1], [-0.5]))
    (ev,) = m.events
    assert (ev.event, ev.instability, ev.mode) == ("exchange", "buckling", 2)
    assert ev.bracket == pytest.approx((0.9, 0.8)) and ev.eigenvalue == pytest.approx(-0.5)
    assert m.critical is ev
    m = _monitor([e0, e1])
    rotated = [(e0 + e1) / math.sqrt(2.0), (e0 - e1) / math.sqrt(2.0)]
    m._mode_exchange(Assessment(2, np.full(4, np.nan), 0.0, rotated, [-1.0, -0.9]))
    assert m.events == []
    # not every negative pair known (a pile of folds): nothing can be said
    m = _monitor([e0])
    m._mode_exchange(Assessment(2, np.full(4, np.nan), 0.0, [e2], [-0.5]))
    assert m.events == []
