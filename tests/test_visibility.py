"""Predicted and observed visibility of a growing mode (lce_core.cases.visibility), on
synthetic histories whose answer is known in closed form."""

import math

import numpy as np
import pytest

from lce_core.analysis.seeding import predict_seeded_runs
from lce_core.cases.thresholds import clamped_modes
from lce_core.cases.visibility import (
    amplification,
    linear_response_visible,
    modal_amplitudes,
    observed_visible,
    predicted_visible,
    superposed_visible,
)

RAMP = 1000.0  # V/s
S1, S2 = 40.0, 25.0  # 1/s: growth rates of modes 1 and 2 from t0 on
T0 = 0.5  # s: where both start to grow


def _history(n=2001, t_end=1.5):
    t = np.linspace(0.0, t_end, n)
    rates = np.full((n, 2), np.nan)
    modes = np.full((n, 2), -2)
    grows = t >= T0
    rates[grows] = [S1, S2]
    modes[grows] = [1, 2]
    return t, RAMP * t, rates, modes


def test_the_visible_voltage_is_linear_in_log_seed_with_the_ramp_over_the_rate_as_slope():
    t, load, rates, modes = _history()
    delta = 1e-2
    seeds = np.array([1e-6, 1e-5, 1e-4])
    v = np.array([predicted_visible(load, t, rates, modes, {1: e}, delta)[1] for e in seeds])
    slope = np.polyfit(np.log(seeds), v, 1)[0]
    assert slope == pytest.approx(-RAMP / S1, rel=1e-3)
    # exact: V = V̇ (t0 + ln(δ/ε)/s), to within the one step in which the rates switch on
    step = load[1] - load[0]
    assert v == pytest.approx(RAMP * (T0 + np.log(delta / seeds) / S1), abs=step)


def test_the_predicted_mode_is_the_first_to_arrive_not_the_fastest():
    t, load, rates, modes = _history()
    # mode 2 grows slower but starts 100x larger: ln(1e-2/1e-3)/25 = 0.092 s < ln(1e-2/1e-5)/40 = 0.173 s
    mode, v = predicted_visible(load, t, rates, modes, {1: 1e-5, 2: 1e-3}, 1e-2)
    assert mode == 2 and v == pytest.approx(RAMP * (T0 + math.log(10.0) / S2), abs=load[1] - load[0])
    mode, _ = predicted_visible(load, t, rates, modes, {1: 1e-3, 2: 1e-3}, 1e-2)
    assert mode == 1
    assert predicted_visible(load, t, rates, modes, {1: 1e-30}, 1e-2) == (0, pytest.approx(math.nan, nan_ok=True))


def test_the_amplification_integrates_only_the_slots_labelled_with_the_mode():
    t, load, rates, modes = _history()
    modes[:, 1] = -1  # a director mode in the second slot: not mode 2
    assert amplification(t, rates, modes, 2)[-1] == 0.0
    assert amplification(t, rates, modes, 1)[-1] == pytest.approx(S1 * (t[-1] - T0), rel=1e-3)


def test_modal_amplitudes_recover_a_seeded_shape_and_the_observed_crossing():
    x = np.linspace(0.0, 2.0, 101)
    phi = clamped_modes(x, 2.0, 4)
    phi /= np.abs(phi).max(axis=1, keepdims=True)
    t, load, _, _ = _history()
    a2 = 1e-5 * np.exp(S2 * np.maximum(t - T0, 0.0))  # mode 2 grows from 1e-5
    a1 = 1e-7 * np.ones_like(t)  # mode 1 stays put
    w = a1[:, None] * phi[0] + a2[:, None] * phi[1]
    amps = modal_amplitudes(x, w)
    assert amps[:, 1] == pytest.approx(a2, rel=1e-9)
    assert amps[:, 0] == pytest.approx(a1, abs=1e-12 * a2.max())  # round-off of the large mode
    mode, v = observed_visible(load, x, w, 1e-2)
    assert mode == 2 and v == pytest.approx(RAMP * (T0 + math.log(1e3) / S2), rel=1e-4)


# -- numerics.stop_at = visible ---------------------------------------------------------


def test_a_run_stopped_at_visible_ends_at_the_first_step_with_a_mode_past_delta(tmp_path):
    """A coarse clamped bilayer seeded with 1e-2 Ly of mode 1 ends (status `visible`) at the
    first step where a mode's mid-line amplitude reaches 2δ; the step before is below it, and the
    observed visible voltage (amplitude δ) lies before it."""
    import json

    from mpi4py import MPI

    from lce_core.analysis.aggregate import load_history, run_thresholds
    from lce_core.params.case import load_case
    from lce_core.run.runner import EXIT_OK, run_case

    delta = 0.025
    case = load_case(
        "config/cases/buckling-published.yaml",
        {
            "geometry.nx": 40,
            "geometry.ny": 4,
            "numerics.stability": "off",
            "numerics.stop_at": "visible",
            "output.visibility_amplitude": delta,
            "output.fields": False,
            "imperfection.0.shape": "mode1",
            "imperfection.0.amplitude": 0.01,
        },
    )
    code, status = run_case(case, tmp_path / "run", comm=MPI.COMM_SELF, write_fields=False)
    assert code == EXIT_OK and status.startswith("visible at"), status
    ds = load_history(tmp_path / "run" / "history.nc")
    shape = modal_amplitudes(ds["x"].values, ds["midline_deflection"].values) / case.Ly + [0.01, 0, 0, 0]
    amps = np.abs(shape).max(axis=1)  # of the shape: the seed's amplitude and the displacement's
    assert amps[-1] >= 2 * delta > amps[-2]
    phi = ds["phi"].values
    assert phi[-1] < 0.99 * case.loading["phi_max"]  # it stopped early
    out = run_thresholds(ds)
    assert phi[0] < out["observed_visible_kV"] * 1e3 < phi[-1]
    assert json.loads(ds.attrs["parameters_json"])["numerics.stop_at"] == "visible"


def test_stop_at_visible_needs_a_mid_line_and_no_spectrum():
    from lce_core.params.case import ParameterError, load_case

    with pytest.raises(ParameterError, match=r"numerics.stop_at = visible needs a mid-line deflection.*buckling"):
        load_case("config/cases/freedericksz-published.yaml", {"numerics.stop_at": "visible"})
    case = load_case(
        "config/cases/buckling-published.yaml", {"numerics.stop_at": "visible", "numerics.stability": "off"}
    )
    assert case.numerics["stop_at"] == "visible"


def test_the_observed_amplitude_is_the_shape_s_seed_plus_displacement():
    """A geometric seed is part of the mid-line's shape, not of its displacement: a
    displacement growing against a seed of ε crosses δ only once it exceeds δ + ε, and one
    that cancels the seed never does."""
    x = np.linspace(0.0, 2.0, 101)
    phi = clamped_modes(x, 2.0, 4)
    phi /= np.abs(phi).max(axis=1, keepdims=True)
    t, load, _, _ = _history()
    eps, delta = 1e-3, 1e-2
    u = -1e-4 * np.exp(S1 * np.maximum(t - T0, 0.0))  # mode 1, against the seed
    seeded = np.array([eps, 0.0, 0.0, 0.0])
    _, alone = observed_visible(load, x, u[:, None] * phi[0], delta)
    mode, v = observed_visible(load, x, u[:, None] * phi[0], delta, seeded=seeded)
    assert mode == 1
    assert v == pytest.approx(RAMP * (T0 + math.log((delta + eps) / 1e-4) / S1), rel=1e-3)
    assert v > alone
    cancel = np.full_like(t, -eps)[:, None] * phi[0]
    assert observed_visible(load, x, cancel, delta, seeded=seeded)[0] == 0


def test_a_seed_superposed_on_the_perfect_path_arrives_when_the_sum_reaches_delta():
    """The perfect run's forced mode-1 amplitude f(t) = -c t² plus a seed ε growing at s from
    T0: the prediction is where |f + ε e^{s (t - T0)}| first reaches δ, to the interpolation;
    a seed with the forcing arrives earlier than one against it, both before the forcing
    alone, and with no forcing it is the seed-alone formula."""
    x = np.linspace(0.0, 2.0, 101)
    phi = clamped_modes(x, 2.0, 4)
    phi /= np.abs(phi).max(axis=1, keepdims=True)
    t, load, rates, modes = _history(n=4001)
    delta, c = 1e-2, 8e-3  # the forcing alone reaches δ at t = 1.118
    forced = -c * t**2
    perfect = {"time": t, "load": load, "x": x, "deflection": forced[:, None] * phi[0], "rates": rates, "modes": modes}
    grow = np.exp(S1 * np.maximum(t - T0, 0.0))

    def truth(eps):
        i = int(np.argmax(np.abs(forced + eps * grow) >= delta))
        return load[i]

    _, alone = observed_visible(load, x, perfect["deflection"], delta)
    for eps in (1e-4, -1e-4, 1e-3):
        mode, v = superposed_visible(perfect, [eps, 0, 0, 0], delta)
        assert mode == 1 and v == pytest.approx(truth(eps), abs=2 * RAMP * (t[1] - t[0]))
    with_it = superposed_visible(perfect, [-1e-4, 0, 0, 0], delta)[1]
    against = superposed_visible(perfect, [1e-4, 0, 0, 0], delta)[1]
    assert with_it < against < alone
    quiet = dict(perfect, deflection=np.zeros((t.size, x.size)))
    mode, v = superposed_visible(quiet, [1e-5, 0, 0, 0], delta)
    assert (mode, v) == (1, pytest.approx(predicted_visible(load, t, rates, modes, {1: 1e-5}, delta)[1], rel=1e-9))


def test_a_sweep_predicts_each_seeded_run_from_its_perfect_sibling_on_the_same_path():
    """`seeding.predict_seeded_runs`: a seeded run's prediction comes from the perfect run whose
    overrides equal its own but for the imperfection (not from one on another ramp), and the
    perfect run itself gets none."""
    import json

    import xarray as xr

    x = np.linspace(0.0, 2.0, 101)
    phi = clamped_modes(x, 2.0, 4)
    phi /= np.abs(phi).max(axis=1, keepdims=True)
    t, load, rates, modes = _history()
    delta, eps = 1e-2, 1e-4

    def history(forcing, amplitude):
        entries = [{"kind": "geometric", "shape": "mode1", "k": 1, "amplitude": amplitude}]  # 0: perfect
        parameters = {"imperfection": entries, "output.visibility_amplitude": delta}
        w = (forcing * t**2)[:, None] * phi[0]
        return xr.Dataset(
            {
                "phi": ("time", load * 1e3),
                "midline_deflection": (("time", "x"), w),
                "growth_rates": (("time", "growth_mode"), rates),
                "growth_modes": (("time", "growth_mode"), modes),
            },
            coords={"time": t, "x": x},
            attrs={
                "parameters_json": json.dumps(parameters),
                "param_imperfection": json.dumps(entries),
                "param_geometry_Lx": 2.0,
                "param_geometry_aspect_ratio": 2.0,  # Ly = 1
            },
        )

    runs = [
        {"id": f"{rate}-{a}", "overrides": {"loading.rate": rate, "imperfection.0.amplitude": a}}
        for rate in (1.0, 2.0)
        for a in (0.0, eps)
    ]
    forcing = {1.0: -8e-3, 2.0: 0.0}  # only the first ramp forces mode 1
    hist = [history(forcing[r["overrides"]["loading.rate"]], r["overrides"]["imperfection.0.amplitude"]) for r in runs]
    rows = [{} for _ in runs]
    predict_seeded_runs(rows, runs, hist)
    assert rows[0] == {} and rows[2] == {}  # the perfect runs: nothing seeded
    for i, rate in ((1, 1.0), (3, 2.0)):
        deflection = (forcing[rate] * t**2)[:, None] * phi[0]
        perfect = {"time": t, "load": load, "x": x, "deflection": deflection, "rates": rates, "modes": modes}
        want = superposed_visible(perfect, [eps, 0, 0, 0], delta)
        assert rows[i]["predicted_from"] == "perfect run and seed"
        assert (rows[i]["predicted_mode"], rows[i]["predicted_visible_kV"]) == (want[0], pytest.approx(want[1]))
    assert rows[1]["predicted_visible_kV"] != pytest.approx(rows[3]["predicted_visible_kV"])  # each its own sibling


def _creeping_column(eps, t, forcing=(-2e-4, 0.0), coupling=0.3):
    """Shape amplitudes W (time, 2) of a crooked strip on a ramp: each mode obeys Hoff's
    Ẇ_k = s_k(t) W_k + g_k(t) ε_k, the load acting on the crooked shape at every instant
    (g_k = 4 s_0 − s_k, so the stable mode is amplified quasi-statically and the unstable
    one keeps being fed); a mode-2 seed also loads mode 1 (`coupling`), and the perfect path
    carries its own `forcing` (per unit time). Linear in ε: forward Euler on a fine grid."""
    s0 = 5.0
    s = np.column_stack([s0 * (t / T0 - 1.0) * 8.0, s0 * (t / T0 - 1.6) * 6.0])  # mode 1 grows from T0
    eps = np.asarray(eps, float)
    src = np.asarray(forcing) + np.array([coupling * eps[1], 0.0])
    w = np.zeros((t.size, 2))
    w[0] = eps
    for i in range(t.size - 1):
        g = 4.0 * s0 - s[i]
        w[i + 1] = w[i] + (t[i + 1] - t[i]) * (s[i] * w[i] + g * eps + src * 4.0 * s0)
    return w, s


def test_the_linear_response_of_a_small_seed_predicts_a_large_one_where_the_grown_seed_lags():
    """A seed of 1e-3 predicted from the path's response to 1e-6 (`linear_response_visible`)
    arrives where the directly computed seeded path does; the seed grown at the rates alone
    (ε e^{∫s}, `superposed_visible`) misses the load's continued action on the crooked shape
    and arrives late. A mode-2 seed shows mode 1 first through the coupling, which only the
    response carries."""
    x = np.linspace(0.0, 2.0, 101)
    phi = clamped_modes(x, 2.0, 4)[:2]
    phi /= np.abs(phi).max(axis=1, keepdims=True)
    t = np.linspace(0.0, 1.5, 6001)
    load = RAMP * t
    delta = 1e-2

    def run(eps):  # the recorded displacement is the shape less the seed
        w, s = _creeping_column(eps, t)
        return {
            "time": t,
            "load": load,
            "x": x,
            "deflection": (w - np.asarray(eps)) @ phi,
            "seeded": np.asarray(eps),
        }, s

    perfect, s = run([0.0, 0.0])
    perfect["rates"] = np.where(s > 0, s, np.nan)
    perfect["modes"] = np.where(s > 0, [1, 2], -2)
    for shape, eps in ((1, [1e-3, 0.0]), (2, [0.0, 3e-3])):
        ref_eps = [1e-6 if k == shape - 1 else 0.0 for k in range(2)]
        reference, _ = run(ref_eps)
        reference["eps"] = 1e-6
        seeded, _ = run(eps)
        truth = observed_visible(load, x, seeded["deflection"], delta, n_modes=2, seeded=eps)
        predicted = linear_response_visible(perfect, {shape: reference}, eps + [0, 0], delta, n_modes=2)
        assert predicted[0] == truth[0] == 1
        assert predicted[1] == pytest.approx(truth[1], abs=2 * RAMP * (t[1] - t[0]))
        grown = superposed_visible(perfect, eps + [0, 0], delta, n_modes=2)
        assert grown[1] > truth[1] + 20 * RAMP * (t[1] - t[0]) or grown[0] != 1
    # the prediction ends with the shorter run: nothing predicted past a reference that stops early
    short = dict(reference, load=load[:1000], deflection=reference["deflection"][:1000])
    assert linear_response_visible(perfect, {2: short}, [0.0, 3e-3, 0, 0], delta, n_modes=2) == (
        0,
        pytest.approx(math.nan, nan_ok=True),
    )


def _column_history(amplitude, t, x, delta=1e-2, forcing=(-2e-4, 0.0)):
    """A run's history (as `load_history` returns it) of the `_creeping_column` seeded with
    `amplitude` Ly in mode 1 and forced by `forcing` (Ly = 1, load = 1000 t kV)."""
    import json

    import xarray as xr

    phi = clamped_modes(x, 2.0, 2)
    phi /= np.abs(phi).max(axis=1, keepdims=True)
    eps = [amplitude, 0.0]
    w, s = _creeping_column(eps, t, forcing)
    entries = [{"kind": "geometric", "shape": "mode1", "k": 1, "amplitude": amplitude}]
    return xr.Dataset(
        {
            "phi": ("time", RAMP * t * 1e3),
            "midline_deflection": (("time", "x"), (w - np.asarray(eps)) @ phi),
            "growth_rates": (("time", "growth_mode"), np.where(s > 0, s, np.nan)),
            "growth_modes": (("time", "growth_mode"), np.where(s > 0, [1, 2], -2)),
        },
        coords={"time": t, "x": x},
        attrs={
            "parameters_json": json.dumps({"imperfection": entries, "output.visibility_amplitude": delta}),
            "param_imperfection": json.dumps(entries),
            "param_geometry_Lx": 2.0,
            "param_geometry_aspect_ratio": 2.0,  # Ly = 1
        },
    )


def _column_runs(amplitudes, rates=(1.0,)):
    return [
        {"id": f"{rate}-{a}", "params": {"rate": rate, "shape": "mode1", "amplitude": a},
         "overrides": {"loading.rate": rate, "imperfection.0.shape": "mode1", "imperfection.0.amplitude": a}}
        for rate in rates for a in amplitudes
    ]  # fmt: skip


def test_a_sweep_predicts_from_the_smallest_sibling_seed_of_the_same_shape():
    """`seeding.predict_seeded_runs` with seeds 0, 1e-6 and 1e-3 Ly on one path: the 1e-3 run is
    predicted from the 1e-6 run's linear response (and keeps the grown-seed prediction as
    rate_predicted_*); the 1e-6 run, with no seed ten times smaller, from the grown seed."""
    x = np.linspace(0.0, 2.0, 101)
    t = np.linspace(0.0, 1.5, 3001)
    delta = 1e-2
    amplitudes = (0.0, 1e-6, 1e-3)
    runs = _column_runs(amplitudes)
    hist = [_column_history(a, t, x, delta) for a in amplitudes]
    rows = [{} for _ in runs]
    predict_seeded_runs(rows, runs, hist)
    assert rows[0] == {}
    assert rows[1]["predicted_from"] == "perfect run and seed" and "response_seed_over_Ly" not in rows[1]
    assert rows[2]["predicted_from"] == "linear response"
    assert rows[2]["response_seed_over_Ly"] == pytest.approx(1e-6)
    h = hist[2]
    truth = observed_visible(RAMP * t, x, h["midline_deflection"].values, delta, n_modes=4, seeded=[1e-3, 0, 0, 0])
    assert rows[2]["predicted_visible_kV"] == pytest.approx(truth[1], abs=2 * RAMP * (t[1] - t[0]))
    assert rows[2]["rate_predicted_visible_kV"] > rows[2]["predicted_visible_kV"]


def test_the_response_ladder_predicts_seeds_that_were_not_run():
    """`seeding.response_ladder` from a perfect and a 1e-6 run on each of two paths: every seed of
    the ladder is predicted where that seed, run, becomes visible (the column is linear, so
    exactly), on its own path; a sweep without a response run gets no ladder."""
    import xarray as xr

    from lce_core.analysis.seeding import LADDER, response_ladder

    x = np.linspace(0.0, 2.0, 101)
    t = np.linspace(0.0, 1.5, 3001)
    forcing = {1.0: (-2e-3, 0.0), 2.0: (1e-3, 5e-4)}  # two paths, told apart by loading.rate
    delta = 0.2  # above every seed of the ladder
    runs = _column_runs((0.0, 1e-6), rates=tuple(forcing))
    hist = [_column_history(r["params"]["amplitude"], t, x, delta, forcing[r["params"]["rate"]]) for r in runs]
    ds = xr.Dataset()
    response_ladder(ds, runs, hist, ["rate", "shape", "amplitude"])
    assert ds["response_predicted_mode"].dims == ("rate", "seed_shape", "seed_amplitude")
    assert list(ds["seed_shape"].values) == ["mode1"]
    arrivals = set()
    for rate in forcing:
        for eps in LADDER:
            seeded = _column_history(eps, t, x, delta, forcing[rate])
            truth = observed_visible(
                RAMP * t, x, seeded["midline_deflection"].values, delta, n_modes=4, seeded=[eps, 0, 0, 0]
            )
            got = ds.sel(rate=rate, seed_shape="mode1", seed_amplitude=eps)
            assert int(got["response_predicted_mode"]) == truth[0]
            assert float(got["response_predicted_visible_kV"]) == pytest.approx(truth[1], abs=2 * RAMP * (t[1] - t[0]))
            arrivals.add(round(truth[1], 1))
    assert len(arrivals) == 2 * len(LADDER)  # each path and seed its own
    bare = xr.Dataset()
    response_ladder(bare, runs[::2], hist[::2], ["rate", "shape", "amplitude"])
    assert "response_predicted_mode" not in bare
