"""Growth rates from the rate operator 𝒦(s): Hoff's creep buckling, inertia, dashpots, monotonicity.

The strip (case type `compression`, director held, no field) with one Maxwell
branch μ1 = μ0, τ = 0.01 s, loaded slowly (τ ≪ the ramp), so that the branch is
relaxed and the compressive force P is carried by the equilibrium branch alone.
A bending mode growing at rate s meets the branch at its modulus
μ1 sτ'/(1 + sτ') (τ' = τ/2, the branch stress relaxes at 2/τ), so with the
relaxed and instantaneous critical shortenings ε_∞ and ε_g (P ∝ ε) Hoff's
result reads s* = (ε - ε_∞) / (τ' (ε_g - ε)) (docs/stability.md). It holds to
O(ε) (finite strain): a slender strip (L/h = 40, ε ≈ 0.3 %) keeps that below 1 %.
"""

import math

import numpy as np
import pytest
from mpi4py import MPI

from lce_core.params import load_case
from lce_core.solve.solver import LCESolver
from lce_core.stability.modes import as_function, max_abs
from lce_core.stability.rate import GrowthAnalysis
from lce_core.stability.tangent import RateTangent

CASE = "config/cases/euler-strip.yaml"
TAU = 0.01  # s
RATE = 1e-3  # 1/s end-shortening rate: the branch lags by RATE·τ', negligible


def _strip(slenderness=40, branches=({"mu": 0.7e6, "tau": TAU},), numerics=None, **material):
    over = {
        "geometry.aspect_ratio": float(slenderness),
        "geometry.nx": 2 * slenderness,
        "geometry.ny": 2,
        "loading.shortening": 0.01,
        "loading.strain_rate": RATE,
        "material.branches": list(branches),
    }
    over.update({f"material.{k}": v for k, v in material.items()})
    over.update({f"numerics.{k}": v for k, v in (numerics or {}).items()})
    return LCESolver(load_case(CASE, over), comm=MPI.COMM_SELF)


def _reach(solver, shortening):
    while solver.t < shortening / RATE * (1 - 1e-12):
        assert solver.try_step(min(2e-4 / RATE, shortening / RATE - solver.t)) is not None


def _first_rise(solver, base, analysis, lo, hi, tol=1e-9):
    """The shortening where `analysis` first counts an unstable mode, from the saved `base`."""
    while hi - lo > tol:
        mid = 0.5 * (lo + hi)
        solver.restore_state(base)
        assert solver.try_step(mid / RATE - solver.t) is not None
        lo, hi = (lo, mid) if analysis.assess(eigen=False).unstable_count > 0 else (mid, hi)
    return 0.5 * (lo + hi)


@pytest.fixture(scope="module")
def hoff():
    solver = _strip()
    growth = GrowthAnalysis(solver)
    _reach(solver, 0.0018)
    base = solver.save_state()
    eps_inf = _first_rise(solver, base, growth.relaxed, 0.0018, 0.003)
    eps_g = _first_rise(solver, base, growth.instantaneous, 0.003, 0.006)
    return solver, growth, base, eps_inf, eps_g


def _hold_at(solver, base, eps):
    solver.restore_state(base)
    assert solver.try_step(eps / RATE - solver.t) is not None


@pytest.mark.slow
@pytest.mark.parametrize("f", [0.25, 0.5, 0.75])
def test_the_creep_buckle_grows_at_hoffs_rate_between_the_relaxed_and_instantaneous_loads(hoff, f):
    solver, growth, base, eps_inf, eps_g = hoff
    # the glassy branch doubles the bending stiffness: ε_g ≈ (1 + μ1/μ0) ε_∞
    assert eps_g / eps_inf == pytest.approx(2.0, rel=0.02)
    eps = eps_inf + f * (eps_g - eps_inf)
    _hold_at(solver, base, eps)
    (s,) = growth.growth_rates(1)
    assert s == pytest.approx((eps - eps_inf) / (0.5 * TAU * (eps_g - eps)), rel=0.02)


@pytest.mark.slow
def test_a_seeded_buckle_grows_in_a_direct_run_at_the_computed_rate(hoff):
    """The mode of 𝒦(s*) added with amplitude 1e-6 L to the held strip grows in time
    stepping (backward Euler, Δt = s*/50) with the log-amplitude slope s*."""
    solver, growth, base, eps_inf, eps_g = hoff
    eps = 0.5 * (eps_inf + eps_g)
    _hold_at(solver, base, eps)
    (s,) = growth.growth_rates(1)
    _, vec = growth.mode_of(1, s)
    du = as_function(solver, vec).x.array.copy()
    lx = solver.setup.lx
    solver.perturb(du * (1e-6 * lx / max_abs(solver.comm, du[solver.u_map])))
    held = solver.setup.load_value(solver.t)
    solver.setup.load_value = lambda t: held  # the end shortening stays where it is
    points = solver.setup.midline_points()
    dt, amplitude = 0.02 / s, []
    for _ in range(200):  # 4 e-folds
        assert solver.try_step(dt) is not None
        amplitude.append(np.abs(solver.displacement_at(points)[:, 1]).max())
    # after the first e-fold (the seed is not yet the pure growing solution)
    t = dt * np.arange(1, 201)
    slope = np.polyfit(t[50:], np.log(amplitude[50:]), 1)[0]
    assert slope == pytest.approx(s, rel=0.05)
    assert amplitude[-1] < 1e-3 * lx  # still the linear regime


@pytest.mark.slow
def test_inertia_alone_limits_growth_at_the_rate_of_the_negative_eigenvalue():
    """With no branches and no dashpots, 𝒦(s) = K + s² ρ M: past the Euler load a mode
    with K v = λ M v (λ < 0) grows at s = sqrt(-λ/ρ), exactly (M: the u mass, θ held)."""
    # the Newmark mass is in the form only with inertia on
    solver = _strip(branches=(), density=1e5, numerics={"inertia": True})
    _reach(solver, 0.003)  # ε_E ≈ 0.00205
    growth = GrowthAnalysis(solver)
    assert growth.relaxed.assess(eigen=False).unstable_count == 1
    (s,) = growth.growth_rates(1)
    growth.instantaneous.n_eigs = 2
    lam = min(growth.instantaneous.assess(all_negative=True).values)
    rho = float(solver.constants.rho.value)
    assert s == pytest.approx(math.sqrt(-lam / rho), rel=0.015)


def _matrix(solver, s):
    t = RateTangent(solver, s)
    t.assemble()
    A = t.A.copy()
    t.destroy()
    return A


@pytest.mark.slow
def test_the_dashpots_enter_the_rate_operator_in_proportion_to_s():
    """𝒦(s) - 𝒦(∞) = s (η0 K_KV) with no branches and no inertia: twice the rate, twice
    the damping, and not nothing."""
    solver = _strip(branches=(), eta0=1e4)
    _reach(solver, 0.001)
    K = _matrix(solver, math.inf)
    d1, d2 = _matrix(solver, 1.0), _matrix(solver, 2.0)
    d1.axpy(-1.0, K)
    d2.axpy(-1.0, K)
    assert d1.norm() > 1e-6 * K.norm()
    d2.axpy(-2.0, d1)
    assert d2.norm() <= 1e-10 * d1.norm()


@pytest.mark.slow
def test_the_unstable_count_falls_with_s_and_equals_the_negative_eigenvalues(hoff):
    solver, growth, base, eps_inf, eps_g = hoff
    _hold_at(solver, base, eps_g * 1.3)  # past both: one mode grows at any rate, a second in between
    counts, lowest = [], []
    for s in np.logspace(-2, 6, 9):
        n = growth.at(s)
        growth._rate.tangent.s = s
        a = growth._rate.assess(eigen=True, all_negative=True)
        assert n == a.unstable_count == len(a.negative())
        counts.append(n)
        lowest.append(a.values[0])
    assert all(a >= b for a, b in zip(counts, counts[1:]))
    # sym 𝒦(s) stiffens with s: its lowest eigenvalue rises
    assert all(b >= a - 1e-12 for a, b in zip(lowest, lowest[1:]))
    assert counts[0] > counts[-1]


@pytest.mark.slow
def test_a_run_records_onset_before_the_step_resolution_crossing_before_the_instantaneous_one(tmp_path):
    """The relaxed operator is the softest and the instantaneous one the stiffest, so along
    the ramp the onset comes first, the step tangent's crossing next, the instantaneous
    point last; the history carries the counts and rates with their units."""
    from lce_core.analysis.aggregate import load_history, run_thresholds
    from lce_core.run.runner import EXIT_OK, run_case

    over = {
        "geometry.aspect_ratio": 40.0,
        "geometry.nx": 80,
        "geometry.ny": 2,
        "loading.shortening": 0.005,
        "loading.steps": 25,
        "loading.strain_rate": RATE,
        "material.branches": [{"mu": 0.7e6, "tau": TAU}],
        "numerics.growth_rates": True,
        "numerics.growth_step_fraction": 0.0,  # the nominal steps: what is compared is the analysis
    }
    code, status = run_case(load_case(CASE, over), tmp_path, write_fields=False)
    assert code == EXIT_OK, status
    ds = load_history(tmp_path / "history.nc")
    row = run_thresholds(ds)
    # stretches: the later point has the smaller stretch
    assert row["onset_stretch"] > row["step_resolution_stretch"] > row["instantaneous_stretch"]
    assert row["onset_mode"] == row["instantaneous_mode"] == 1
    assert ds["growth_rates"].attrs["units"] == "1/s"
    relaxed, inst = ds["relaxed_unstable_count"].values, ds["instantaneous_unstable_count"].values
    assert np.all(relaxed >= inst) and relaxed[-1] >= 1
    rates = ds["growth_rates"].values[:, 0]
    grows = np.isfinite(rates)
    assert np.array_equal(grows | np.isinf(rates), relaxed > 0)
    assert np.all(np.diff(rates[grows & (inst == 0)]) > 0)  # faster as the load rises
    # the sweep dataset carries the rates, and the figure kind draws them
    from lce_core.analysis.aggregate import aggregate
    from lce_core.figures.kinds import growth_rates

    data, _ = aggregate("strip", [{"id": "base", "params": {}}], [tmp_path / "history.nc"])
    assert np.array_equal(data["raw_growth_rates"].values[0, : rates.size, 0], rates, equal_nan=True)
    written = growth_rates({"strip": data}, tmp_path / "growth")
    assert all(p.exists() and p.stat().st_size > 0 for p in written)


def test_folds_listed_without_bisection_leave_the_bisection_budget_for_a_later_buckle():
    """Eight director folds listed at their steps (no eigenvector, not bisected) must not
    stop the monitor from keeping the state a later buckling's bisection starts from."""
    from lce_core.stability.locate import CriticalPoint
    from lce_core.stability.monitor import StabilityMonitor

    class Solver:
        def save_state(self):
            return {"t": 1.0}

    fold = dict(bracket=(0.0, 1.0), eigenvalue=-1.0, instability="director-fold", mode=0, parity=math.nan)
    fold.update(location=(0.0, 0.0), director_share=1.0, local_share=0.0, mode_coefficients=np.zeros(4))
    m = object.__new__(StabilityMonitor)
    m.solver, m.stop_at, m.growth, m._before = Solver(), "never", None, None
    m.events = [CriticalPoint(load=float(i), vector=None, **fold) for i in range(StabilityMonitor.MAX_EVENTS)]
    m.before_step()
    assert m._before is not None
    m.events = [CriticalPoint(load=float(i), vector=object(), **fold) for i in range(StabilityMonitor.MAX_EVENTS)]
    m._before = None
    m.before_step()
    assert m._before is None  # eight bisections: the budget is spent


@pytest.mark.slow
def test_onset_and_instantaneous_points_do_not_move_with_the_step_count_the_step_resolution_one_does(tmp_path):
    """The step tangent is 𝒦(1/Δt) without dashpots: its crossing moves with loading.steps.
    The relaxed and instantaneous operators do not depend on Δt, so neither do their points
    (a branch of τ' = 0.25 s on a 5 s ramp: partly relaxed, as in the paper's ramps)."""
    from lce_core.run.runner import EXIT_OK, run_case

    points = {}
    for steps in (10, 40):
        over = {
            "geometry.aspect_ratio": 40.0,
            "geometry.nx": 80,
            "geometry.ny": 2,
            "loading.shortening": 0.005,
            "loading.steps": steps,
            "loading.strain_rate": RATE,
            "material.branches": [{"mu": 0.7e6, "tau": 0.5}],
            "numerics.growth_rates": True,
            "numerics.growth_step_fraction": 0.0,  # the nominal steps: what is compared is the analysis
        }
        out = tmp_path / str(steps)
        code, status = run_case(load_case(CASE, over), out, write_fields=False)
        assert code == EXIT_OK, status
        from lce_core.analysis.aggregate import load_history

        a = load_history(out / "history.nc").attrs
        points[steps] = {k: 1.0 - a[f"{k}_load"] for k in ("onset", "step_resolution", "instantaneous")}
    coarse, fine = points[10], points[40]
    assert fine["step_resolution"] > 1.2 * coarse["step_resolution"]
    assert fine["onset"] == pytest.approx(coarse["onset"], rel=3e-3)  # the bisection's tolerance
    assert fine["instantaneous"] == pytest.approx(coarse["instantaneous"], rel=3e-3)
    assert coarse["onset"] < coarse["step_resolution"] < coarse["instantaneous"]


MONOTONE_CASES = {
    "freedericksz-published.yaml": {"geometry.nx": 20, "geometry.ny": 2},
    "bending-published.yaml": {"geometry.nx": 20, "geometry.ny": 2},
    "buckling-published.yaml": {"geometry.nx": 40, "geometry.ny": 4},
    "uniaxial-paper.yaml": {"geometry.nx": 10, "geometry.ny": 2, "loading.stretch_max": 2.0},
}


@pytest.mark.slow
@pytest.mark.parametrize("name", sorted(MONOTONE_CASES))
def test_every_case_type_stiffens_with_s_above_its_branches_rates(name):
    """Sixty per cent up each case type's ramp (branches prestressed, partly relaxed),
    sym 𝒦(s) stiffens with s from 10/τ_min on, where each branch's committed stress
    relaxes slower than the perturbation grows: the count never rises and the lowest
    eigenvalue never falls, and the relaxed operator K_eq is softer than all of them.
    (Below that the frozen branch stress makes 𝒦(s) non-monotone: docs/stability.md.)"""
    over = dict(MONOTONE_CASES[name], **{"loading.steps": 40})
    case = load_case(f"config/cases/{name}", over)
    solver = LCESolver(case, comm=MPI.COMM_SELF)
    dt = case.duration / 40
    solver.update_constitutive(dt)
    target, h = 0.6 * case.duration, dt
    while solver.t < target * (1 - 1e-12):
        if solver.try_step(min(h, target - solver.t)) is None:
            h /= 2.0
            assert h > dt / 256
    growth = GrowthAnalysis(solver)
    tau_min = min(tau for _, tau in solver.constants.branches)
    relaxed = growth.relaxed.assess(eigen=False).unstable_count
    counts, lowest = [], []
    for s in np.logspace(math.log10(10.0 / tau_min), 8.0, 6):
        growth._rate.tangent.s = s
        a = growth._rate.assess(eigen=True)
        counts.append(a.unstable_count)
        lowest.append(a.values[0])
    assert all(a >= b for a, b in zip(counts, counts[1:]))
    assert relaxed >= counts[0]
    stable = [lam for n, lam in zip(counts, lowest) if n == 0]  # then the nearest zero is the lowest
    assert len(stable) >= 2
    assert all(b >= a * (1 - 1e-9) for a, b in zip(stable, stable[1:]))
    assert stable[-1] > stable[0]


def test_the_rate_operator_by_parts_is_the_newton_tangent_of_a_step_of_one_over_s():
    """𝒦(s) assembled as K_eq + branches(1/s) + s D + s² M equals, to round-off, the
    Newton tangent of a step of Δt = 1/s at w = w_n with the branches linearised at Fv_n
    (dashpots, inertia and a prestressed branch all present), and at s = inf the
    glassy tangent without rate terms."""
    from lce_core.solve.solver import RATE_CONSTANTS

    solver = _strip(branches=({"mu": 0.7e6, "tau": 0.5},), eta0=1e4, density=1000.0, rotational_viscosity=100.0)
    _reach(solver, 0.001)  # the branch lags: prestressed
    v = solver.viscous

    def direct(s):
        A = solver.create_tangent_matrix()
        saved = v.tangent.x.array.copy(), v.g, float(solver.dt.value)
        v.set_g(solver.qd.evaluate(solver.forms.g_expr))
        v.linearise_committed(0.0 if math.isinf(s) else 1.0 / s)
        if math.isinf(s):
            constants = dict.fromkeys(RATE_CONSTANTS, 0.0)
        else:
            solver.dt.value = 1.0 / s
            constants = {"rho": float(solver.constants.rho.value) * solver.case.numerics["newmark_beta"]}
        solver._assemble_jacobian(A, constants)
        v.tangent.x.array[:], v.g, solver.dt.value = saved
        return A

    from lce_core.stability.rate import S_MAX

    for s in (0.3, 30.0, 3e4, S_MAX, math.inf):
        parts, ref = solver.create_tangent_matrix(), direct(s)
        solver.assemble_rate_operator(parts, s)
        parts.axpy(-1.0, ref)
        assert parts.norm() <= 1e-12 * ref.norm(), s
    # where inertia dominates everything the state is stable: no mode grows that fast
    growth = GrowthAnalysis(solver)
    assert growth.at(S_MAX) == 0


def test_the_dashpot_and_inertia_parts_touch_only_u_and_theta():
    """D = γ1 M_θ + η0 K_KV and M = ρ M_u have no entries in the rows of p and φ: at
    s = 1e12 the s² M term would carry any round-off there into the saddle point's blocks
    and spoil the count (a difference of two tangents did: 166 spurious unstable modes
    at S_MAX on the Fig 16 case at 0.9 kV)."""
    case = load_case("config/cases/buckling-mode2.yaml", {"geometry.nx": 28, "geometry.ny": 4, "loading.steps": 40})
    solver = LCESolver(case, comm=MPI.COMM_SELF)
    solver.update_constitutive(case.duration / 40)
    for _ in range(5):
        assert solver.try_step(case.duration / 40) is not None
    A = solver.create_tangent_matrix()
    solver.assemble_rate_operator(A, 10.0)  # makes D and M
    parts = solver._rate_operator
    p_rows, phi_rows, theta_rows = solver.state.collapse(1)[1], solver.state.phi_map, solver.theta_map
    # D: γ1 M_θ (η0 = 0 here), nothing in u, p, φ; M: ρ M_u, nothing in θ, p, φ
    for name, empty in (("D", (solver.u_map, p_rows, phi_rows)), ("M", (theta_rows, p_rows, phi_rows))):
        dense = getattr(parts, name).convert("dense").getDenseArray()
        rows = np.concatenate(empty)
        assert np.abs(dense).max() > 0.0, name
        assert np.all(dense[rows] == 0.0) and np.all(dense[:, rows] == 0.0), name


@pytest.mark.slow
def test_nothing_grows_faster_than_s_max_on_the_fig16_case_past_its_onset():
    """On the Fig 16 case (shipped mesh) at 0.9 kV, past the relaxed onset, 𝒦(S_MAX) is
    dominated by inertia and stable: a rate operator whose s² M part carried round-off
    counted 166 modes there and reported every growth rate as inf."""
    from lce_core.stability.rate import S_MAX

    case = load_case("config/cases/buckling-mode2.yaml", {"loading.rate": 1.0})
    solver = LCESolver(case, comm=MPI.COMM_SELF)
    dt = case.duration / case.loading["steps"]
    solver.update_constitutive(dt)
    for _ in range(20):  # 45 V steps to 0.9 kV
        assert solver.try_step(dt) is not None
    growth = GrowthAnalysis(solver)
    assert growth.relaxed.assess(eigen=False).unstable_count > 0
    assert growth.at(S_MAX) == 0
    rates = growth.growth_rates(2)
    assert np.all(np.isfinite(rates)) and rates[0] > rates[1] > 0


class _Spectrum:
    """𝒦(s) of modes with known rates: count(s) = #{k: s_k > s}; its eigenvalues nearest zero are
    log(s/s_k) (each crossing zero at s_k), so `mode_of` can say which rate it sits at."""

    def __init__(self, rates):
        self.rates = list(rates)
        self.calls = {"count": 0, "eigen": 0}
        self.tangent = type("T", (), {"s": 1.0})()

    def assess(self, eigen=False):
        from lce_core.stability.analysis import Assessment

        s = self.tangent.s
        self.calls["eigen" if eigen else "count"] += 1
        values = sorted((math.log(s / r) for r in self.rates), key=abs)[:2]
        count = sum(1 for r in self.rates if r > s)
        return Assessment(count, np.array(values), 0.0, [np.array([v]) for v in values], list(values), None)


def _growth_on(spectrum, rtol=1e-2):
    from lce_core.stability.rate import GrowthAnalysis

    g = GrowthAnalysis.__new__(GrowthAnalysis)
    g.solver = type("S", (), {"t": 0.0})()
    g.rtol, g.s_relaxed, g._rate, g.factorisations = rtol, 1e-6, spectrum, 0
    g._eigen_at, g._past = {}, []
    return g


def test_extrapolated_brackets_and_kept_eigenpairs_find_the_rates_in_fewer_factorisations():
    """Two modes whose rates grow exponentially in time: every rate is found within the
    tolerance, its eigenpair is the one crossing zero there, and from the third state on
    (two past states to extrapolate from) the bisections cost fewer factorisations than about
    the last rate alone; `mode_of` factorises nothing of its own."""
    rtol = 1e-2
    spectrum = _Spectrum([1.0, 0.1])
    g = _growth_on(spectrum, rtol)
    last, costs = None, []
    for step in range(8):
        g.solver.t = 0.1 * step
        spectrum.rates = [1.0 * math.exp(3.0 * g.solver.t), 0.1 * math.exp(2.0 * g.solver.t)]
        before = dict(spectrum.calls)
        rates = g.growth_rates(2, last)
        for k, (got, want) in enumerate(zip(rates, spectrum.rates), start=1):
            assert abs(math.log(got / want)) <= math.log1p(rtol)
            lam, vec = g.mode_of(k, got)
            assert abs(lam) <= 2 * math.log1p(rtol) and vec is not None  # at an end of the final bracket
        assert spectrum.calls["eigen"] - before["eigen"] <= 2  # the last halvings' eigenpairs only
        costs.append(sum(spectrum.calls.values()) - sum(before.values()))
        last = rates
    plain = _growth_on(_Spectrum(spectrum.rates))
    plain.solver.t = g.solver.t
    plain_rates = plain.growth_rates(2, [r * math.exp(-0.3 if k == 0 else -0.2) for k, r in enumerate(last)])
    assert np.allclose(np.log(plain_rates / last), 0.0, atol=2 * rtol)
    assert max(costs[2:]) < sum(plain._rate.calls.values())  # extrapolated: fewer than about the last rate
