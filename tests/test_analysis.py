"""Threshold and mode algorithms on synthetic curves with known answers; the analysis and
figure modules without the solver stack, and the figures' writer."""

import functools
import json
import os
import subprocess
import sys
import textwrap

import numpy as np
import pytest
import xarray as xr
from scipy.linalg import eig_banded

from lce_core.cases.thresholds import (
    buckling_mode,
    clamped_modes,
    direction_changes,
    field_direction,
    freedericksz_thresholds,
    slope_change,
)


def test_freedericksz_thresholds_of_a_tanh_transition():
    phi = np.linspace(0, 10, 401)
    theta0 = 5.0
    theta = theta0 + (90 - theta0) * 0.5 * (1 + np.tanh((phi - 5.0) / 0.5))
    th = freedericksz_thresholds(phi, theta, theta0)
    assert th["mid"] == pytest.approx(5.0, abs=1e-3)
    # tanh crossing of 5 % and 95 % levels: 5 ± 0.5 artanh(0.9)
    assert th["onset"] == pytest.approx(5.0 - 0.5 * np.arctanh(0.9), abs=2e-3)
    assert th["complete"] == pytest.approx(5.0 + 0.5 * np.arctanh(0.9), abs=2e-3)


def test_freedericksz_thresholds_are_nan_when_the_director_never_turns():
    phi = np.linspace(0, 5, 50)
    assert np.isnan(freedericksz_thresholds(phi, np.full(50, 5.0), 5.0)["onset"])


def _tanh_turn(theta0, target):
    """θ(φ) turning from θ0 to `target` [deg], half-way at φ = 5, width 0.5."""
    phi = np.linspace(0, 10, 401)
    return phi, theta0 + (target - theta0) * 0.5 * (1 + np.tanh((phi - 5.0) / 0.5))


@pytest.mark.parametrize(
    "theta0, target",
    [
        (120.0, 90.0),  # turns down by 30° to the field, not "90° - 120°"
        (-30.0, -90.0),  # -90° is the field direction nearest -30° (n and -n: one director)
        (150.0, 90.0),
        (-150.0, -90.0),
        (60.0, 90.0),
    ],
)
def test_freedericksz_thresholds_for_an_initial_angle_anywhere(theta0, target):
    """θ0 ∈ [-180°, 180°]: the transition runs to the nearest of 90° + k·180°, and its
    onset, mid-point and completion are 5 %, 50 %, 95 % of that turn (here at
    φ = 5 ∓ 0.5 artanh(0.9) and 5, as for θ0 = 5°)."""
    phi, theta = _tanh_turn(theta0, target)
    th = freedericksz_thresholds(phi, theta, theta0)
    assert th["mid"] == pytest.approx(5.0, abs=1e-3)
    assert th["onset"] == pytest.approx(5.0 - 0.5 * np.arctanh(0.9), abs=2e-3)
    assert th["complete"] == pytest.approx(5.0 + 0.5 * np.arctanh(0.9), abs=2e-3)


def test_freedericksz_thresholds_of_a_director_along_or_across_the_field():
    for target in (-90.0, 90.0):  # perpendicular to the field: it may turn either way
        phi, theta = _tanh_turn(0.0, target)
        assert freedericksz_thresholds(phi, theta, 0.0)["mid"] == pytest.approx(5.0, abs=1e-3)
    # along the field already: no transition
    assert all(np.isnan(v) for v in freedericksz_thresholds(phi, np.full(phi.size, 90.0), 90.0).values())
    # a turn away from the field (-30° toward 0°) is no Fréedericksz transition
    phi, theta = _tanh_turn(-30.0, 0.0)
    assert all(np.isnan(v) for v in freedericksz_thresholds(phi, theta, -30.0).values())


def test_the_field_direction_is_the_nearest_of_90_plus_multiples_of_180():
    for theta0 in np.linspace(-180.0, 180.0, 721):
        target = field_direction(theta0)
        assert (target - 90.0) % 180.0 == pytest.approx(0.0, abs=1e-9)
        assert abs(target - theta0) <= 90.0 + 1e-9
    assert [field_direction(t) for t in (5.0, 120.0, -30.0, -120.0, 90.0, -90.0)] == [90, 90, -90, -90, 90, -90]


def test_slope_change_finds_the_kink_of_a_piecewise_response():
    phi = np.linspace(0, 6, 241)
    r = np.where(phi < 4.2, 1e-3 * phi, 1e-3 * 4.2 + 0.5 * (phi - 4.2))
    assert slope_change(phi, r) == pytest.approx(4.2, abs=0.05)


def test_slope_change_ignores_smooth_growth_before_the_jump():
    """Exponential pre-buckling growth, a dip, then the jump (as a bilayer with r = 2.1 does)."""
    phi = np.linspace(0, 6, 301)
    r = 1e-3 * np.exp(phi) * (phi < 3.7) + 1e-3 * np.exp(3.7) * np.exp(-(phi - 3.7)) * (phi >= 3.7)
    r = r + np.where(phi > 4.9, 0.4 * (1 - np.exp(-(phi - 4.9) / 0.2)), 0.0)
    assert slope_change(phi, r) == pytest.approx(4.9, abs=0.05)


def _gauss(a, b, n=80):
    """Gauss-Legendre points and weights on [a, b] (exact for polynomials of degree 2n - 1)."""
    xg, wg = np.polynomial.legendre.leggauss(n)
    return a + 0.5 * (b - a) * (xg + 1.0), 0.5 * (b - a) * wg


@functools.cache
def _beam_modes_by_finite_differences(length, n_inner=600, n_modes=5):
    """Clamped-clamped Euler-Bernoulli modes, w'''' = β⁴ w with w = w' = 0 at both ends,
    from the five-point finite difference of w'''' on the inner nodes (ghost nodes
    mirrored for w' = 0: w(-h) = w(h)). Returns βL, the node coordinates (ends
    included) and the modes scaled to max |w| = 1, positive next to x = 0. No use of
    lce_core's closed form."""
    h = length / (n_inner + 1)
    bands = np.zeros((3, n_inner))  # upper banded storage, the diagonal last
    bands[0, 2:], bands[1, 1:], bands[2] = 1.0, -4.0, 6.0
    bands[2, 0] = bands[2, -1] = 7.0  # the mirrored ghost node adds its 1 to the diagonal
    lam, vec = eig_banded(bands / h**4, select="i", select_range=(0, n_modes - 1))
    x = np.linspace(0.0, length, n_inner + 2)
    modes = np.zeros((n_modes, x.size))
    modes[:, 1:-1] = vec.T
    modes /= np.abs(modes).max(axis=1, keepdims=True) * np.sign(modes[:, 1:2])
    return lam**0.25 * length, x, modes


def test_clamped_modes_vanish_with_their_slope_at_both_ends():
    length = 3.4
    xs = np.linspace(0.0, length, 2001)
    sampled = clamped_modes(xs, length, n_modes=5)
    wmax = np.abs(sampled).max(axis=1)
    dmax = np.abs(np.gradient(sampled, xs, axis=1)).max(axis=1)
    h = 1e-4 * length
    for end in (0.0, length):
        w = clamped_modes(np.array([end]), length, 5)[:, 0]
        assert np.all(np.abs(w) <= 1e-8 * wmax), (end, w / wmax)
        # w' by a central difference about the end (the closed form is analytic beyond [0, L])
        slope = (clamped_modes(np.array([end + h]), length, 5) - clamped_modes(np.array([end - h]), length, 5))[:, 0]
        slope /= 2 * h
        assert np.all(np.abs(slope) <= 1e-5 * dmax), (end, slope / dmax)


def test_clamped_modes_are_orthogonal_on_the_span():
    length = 3.4
    x, w = _gauss(0.0, length)
    m = clamped_modes(x, length, n_modes=5)
    gram = (m * w) @ m.T
    norm = np.sqrt(np.diag(gram))
    assert np.abs(gram / np.outer(norm, norm) - np.eye(5)).max() < 1e-8


def test_clamped_modes_are_the_beam_modes_of_finite_differences():
    length = 3.4
    beta_l, x, fd = _beam_modes_by_finite_differences(length)
    # roots of cos βL cosh βL = 1 (to the O(h²) of the differences)
    assert beta_l == pytest.approx([4.7300, 7.8532, 10.9956, 14.1372, 17.2788], rel=1e-4)
    closed = clamped_modes(x, length, n_modes=5)
    closed /= np.abs(closed).max(axis=1, keepdims=True)
    for k in range(5):
        assert np.abs(closed[k] - fd[k]).max() < 1e-3, k + 1


def test_buckling_mode_identifies_beam_modes_built_without_it():
    """Mode numbers and coefficients of deflections made of finite-difference beam modes,
    on a coarsely sampled mid-line that starts at x = 0.5, not 0."""
    length, start = 3.4, 0.5
    _, x_fd, fd = _beam_modes_by_finite_differences(length)
    x = np.linspace(start, start + length, 81)
    modes = np.array([np.interp(x - start, x_fd, f) for f in fd])
    for k in range(4):
        mode, coef = buckling_mode(x, modes[k])
        assert mode == k + 1
        assert abs(coef[k]) > 0.999 and np.abs(np.delete(coef, k)).max() < 0.03
    mode, coef = buckling_mode(x, 0.3 * modes[0] - modes[1])
    assert mode == 2
    # normalized: the projections of w/||w|| on the modes of unit norm
    c1, c2 = 0.3 * np.linalg.norm(modes[0]), -np.linalg.norm(modes[1])
    assert coef[:2] == pytest.approx(np.array([c1, c2]) / np.hypot(c1, c2), abs=0.01)
    assert buckling_mode(x, 0.2 * modes[1] - modes[2])[0] == 3


def test_direction_changes_of_a_two_sided_bending_history():
    phi = np.linspace(0, 6, 601)
    rot = np.where(phi < 2, -5 * phi, np.where(phi < 3, -10 + 30 * (phi - 2), 20 - 40 * (phi - 3)))
    turns = direction_changes(phi, rot)
    assert turns == pytest.approx([2.0, 3.0], abs=0.02)


SOLVER_STACK = {"dolfinx", "dolfinx_solver", "petsc4py", "mpi4py", "ufl", "basix"}
SOLVER_LAYERS = {"model", "fem", "solve", "stability", "run", "calibrate"}


def test_analysis_and_figures_need_no_solver_and_choose_no_backend(tmp_path):
    """Every module of lce_core.analysis and lce_core.figures imports, and draws a figure,
    without dolfinx & co. or the solver's layers, and leaves matplotlib's backend alone."""
    code = textwrap.dedent(
        """
        import importlib, json, pkgutil, sys
        import matplotlib
        import lce_core.analysis, lce_core.figures
        for pkg in (lce_core.analysis, lce_core.figures):
            for m in pkgutil.iter_modules(pkg.__path__):
                importlib.import_module(pkg.__name__ + "." + m.name)
        from lce_core.figures.writer import new_figure, write_figure
        fig, ax = new_figure(figsize=(2, 2))
        ax.plot([0, 1], [0, 1])
        write_figure(fig, sys.argv[1], formats=("png", "pdf"))
        print(json.dumps({"modules": sorted(sys.modules), "backend": matplotlib.get_backend()}))
        """
    )
    env = {**os.environ, "MPLBACKEND": "svg"}  # a module selecting a backend would replace it
    r = subprocess.run(
        [sys.executable, "-c", code, str(tmp_path / "f.png")], env=env, capture_output=True, text=True, timeout=300
    )
    assert r.returncode == 0, r.stderr
    out = json.loads(r.stdout.splitlines()[-1])
    mods = out["modules"]
    assert [m for m in mods if m.split(".")[0] in SOLVER_STACK] == []
    assert [m for m in mods if m.startswith("lce_core.") and m.split(".")[1] in SOLVER_LAYERS] == []
    assert out["backend"] == "svg"
    assert (tmp_path / "f.png").stat().st_size > 0 and (tmp_path / "f.pdf").stat().st_size > 0


def test_one_writer_for_png_and_pdf(tmp_path):
    from PIL import Image

    from lce_core.figures.writer import new_figure, write_figure

    fig, axes = new_figure(1, 2, figsize=(4, 2), squeeze=False)
    assert axes.shape == (1, 2)
    paths = write_figure(fig, tmp_path / "a" / "fig.1.png", formats=("png", "pdf"), title="t")
    assert paths == [tmp_path / "a" / "fig.1.png", tmp_path / "a" / "fig.1.pdf"]
    assert fig.texts[0].get_text() == "t"  # the suptitle
    assert Image.open(paths[0]).size == (600, 300)  # 150 dpi
    assert paths[1].read_bytes().startswith(b"%PDF")
    fig, _ = new_figure(figsize=(4, 2))
    assert write_figure(fig, tmp_path / "one.pdf") == [tmp_path / "one.pdf"]  # the format of the suffix


def test_a_paper_figure_is_drawn_from_its_config_entry(tmp_path):
    from lce_core.figures.kinds import paper_figure

    stretch = np.linspace(1.0, 2.0, 11)
    ds = xr.Dataset(
        {"engineering_stress": (("theta0", "strain_rate", "stretch"), np.ones((2, 2, 11)) * 1e6 * (stretch - 1))},
        coords={"theta0": [0.0, 45.0], "strain_rate": [0.01, 0.1], "stretch": stretch},
        attrs={"axes": json.dumps(["theta0", "strain_rate"])},
    )
    ds.to_netcdf(tmp_path / "uniaxial.nc", engine="h5netcdf")
    log = tmp_path / "fig.log"
    spec = {"kind": "stress_stretch", "title": "Fig 5"}
    paths = paper_figure(spec, [tmp_path / "uniaxial.nc"], tmp_path / "figures" / "fig5.png", log)
    assert [p.name for p in paths] == ["fig5.png", "fig5.pdf"] and all(p.stat().st_size > 10_000 for p in paths)
    assert log.read_text().startswith("stress_stretch from uniaxial")
    with pytest.raises(ValueError, match="figure kind 'fig' is not one of"):
        paper_figure({"kind": "fig"}, [tmp_path / "uniaxial.nc"], tmp_path / "x.png")


def test_the_seeded_figures_show_each_cell_s_observed_and_predicted_mode(tmp_path, monkeypatch):
    """seeded_modes, visible_voltage, seeded_mode_map and visible_mode_map from a dataset with
    the seeded sweeps' axes: every kind writes its PNG and PDF, and the cells of seeded_modes
    read "observed / predicted" from the data (a hatched cell where they differ)."""
    from lce_core.figures import kinds

    dims = ("rate", "rotational_viscosity", "shape", "amplitude")
    coords = {"rate": [10.0, 0.01], "rotational_viscosity": [0.0, 1000.0], "shape": ["mode1", "mode2"],
              "amplitude": [0.0, 1e-3, 1e-2]}  # fmt: skip
    shape = tuple(len(v) for v in coords.values())
    observed = np.ones(shape)
    predicted = np.ones(shape)
    predicted[0, 0, 1, 2] = 2  # one cell where the prediction differs
    ds = xr.Dataset(
        {
            "observed_mode": (dims, observed),
            "predicted_mode": (dims, predicted),
            "observed_visible_kV": (dims, np.full(shape, 4.05)),
            "predicted_visible_kV": (dims, np.full(shape, 4.10)),
        },
        coords=coords,
    )
    drawn, write = [], kinds.write_figure
    monkeypatch.setattr(kinds, "write_figure", lambda fig, *a, **k: drawn.append(fig) or write(fig, *a, **k))
    kinds.seeded_modes(ds, tmp_path / "modes")
    texts = [t.get_text() for ax in drawn[-1].axes for t in ax.texts]
    assert texts.count("m1 / m1\n4.050 / 4.100") == observed.size - 1 and "m1 / m2\n4.050 / 4.100" in texts
    assert sum(len(ax.patches) for ax in drawn[-1].axes) == 1  # the hatched cell
    assert (tmp_path / "modes.png").stat().st_size > 10_000
    kinds.visible_voltage(ds, tmp_path / "visible")
    assert (tmp_path / "visible.pdf").read_bytes().startswith(b"%PDF")
    grid = {"rate": [10.0, 0.01], "electrode_height": [1 / 3, 0.5], "aspect_ratio": [10.0, 14.0],
            "shape": ["mode1"], "amplitude": [1e-3]}  # fmt: skip
    dims = tuple(grid)
    shape = tuple(len(v) for v in grid.values())
    seeded_map = xr.Dataset(
        {
            v: (dims, np.ones(shape))
            for v in ("observed_mode", "predicted_mode", "observed_visible_kV", "predicted_visible_kV")
        },
        coords=grid,
    )
    kinds.seeded_mode_map(seeded_map, tmp_path / "map")
    kinds.mode_map(seeded_map.isel(shape=0, amplitude=0), tmp_path / "visible_map", which="observed")
    assert all((tmp_path / f"{n}.png").stat().st_size > 10_000 for n in ("map", "visible_map"))


def test_the_seed_response_figure_draws_the_response_per_unit_seed_and_the_grown_seed(tmp_path, monkeypatch):
    """seed_response: for runs whose mode-1 amplitude is a_perfect + ε R(V), every seed's curve
    is |R| (the same curve for each ε: linear), and the dashed line exp ∫ s dt from the perfect
    run's rates."""
    from lce_core.figures import kinds

    n = 50
    kv = np.linspace(0.0, 2.0, n)
    t = kv / 10.0
    response = 1.0 + kv**3
    base = -0.01 * kv**2
    eps = [0.0, 1e-4, 1e-2]
    amps = np.zeros((3, n, 4))
    for i, e in enumerate(eps):
        amps[i, :, 0] = base + e * response
    rates = np.where(kv[:, None] > 1.0, 5.0, np.nan) * np.ones((n, 2))
    modes = np.where(np.isfinite(rates), [1, 2], -2)
    ds = xr.Dataset(
        {
            "raw_phi": (("run", "step"), np.tile(kv * 1e3, (3, 1))),
            "raw_time": (("run", "step"), np.tile(t, (3, 1))),
            "raw_mode_amplitudes": (("run", "step", "shape_mode"), amps),
            "raw_growth_rates": (("run", "step", "growth_mode"), np.tile(rates, (3, 1, 1))),
            "raw_growth_modes": (("run", "step", "growth_mode"), np.tile(modes, (3, 1, 1))),
            "run_shape": (("run",), np.array(["mode1"] * 3)),
            "run_amplitude": (("run",), np.array(eps)),
        },
        coords={"run": ["p", "s1", "s2"]},
    )
    drawn, write = [], kinds.write_figure
    monkeypatch.setattr(kinds, "write_figure", lambda fig, *a, **k: drawn.append(fig) or write(fig, *a, **k))
    kinds.seed_response(ds, tmp_path / "response")
    lines = drawn[-1].axes[0].lines
    assert len(lines) == 3
    for line in lines[:2]:
        np.testing.assert_allclose(line.get_ydata(), response, rtol=1e-9)
    grown = lines[2].get_ydata()
    assert grown[0] == 1.0 and grown[-1] == pytest.approx(np.exp(5.0 * (t[-1] - t[kv > 1.0][0])), rel=0.02)
    assert (tmp_path / "response.png").stat().st_size > 10_000


def test_the_seeded_mode_map_shows_the_response_ladder_and_the_seeds_that_were_run(tmp_path, monkeypatch):
    """With a response ladder the map's rows are the ladder's seeds: the predicted panels read
    the ladder, the observed panels hold the runs of a seed that was run and say "not run" of
    the others."""
    from lce_core.figures import kinds

    grid = {"rate": [10.0, 0.01], "electrode_height": [1 / 3, 2 / 3], "aspect_ratio": [10.0, 14.0],
            "shape": ["mode1", "mode2"], "amplitude": [0.0, 1e-5, 1e-2]}  # fmt: skip
    dims = tuple(grid)
    shape = tuple(len(v) for v in grid.values())
    ladder = {"seed_shape": ["mode1", "mode2"], "seed_amplitude": [1e-3, 1e-2]}
    ldims = ("rate", "electrode_height", "aspect_ratio", *ladder)
    lshape = (2, 2, 2, 2, 2)
    predicted = np.ones(lshape)
    predicted[..., 1, 1] = 2  # mode-2 seeds of 1e-2 predicted to show mode 2
    ds = xr.Dataset(
        {
            "observed_mode": (dims, np.full(shape, 2.0)),
            "observed_visible_kV": (dims, np.full(shape, 2.2)),
            "response_predicted_mode": (ldims, predicted),
            "response_predicted_visible_kV": (ldims, np.full(lshape, 2.25)),
        },
        coords={**grid, **ladder},
    )
    drawn, write = [], kinds.write_figure
    monkeypatch.setattr(kinds, "write_figure", lambda fig, *a, **k: drawn.append(fig) or write(fig, *a, **k))
    kinds.seeded_mode_map(ds, tmp_path / "map")
    titles = [ax.get_title() for ax in drawn[-1].axes if ax.get_title()]
    assert len(titles) == 4 * 4  # 4 seeds × (observed, predicted) × 2 ratios
    assert sum("(not run)" in t for t in titles) == 2 * 2  # the 1e-3 seeds, each ratio
    texts = [t.get_text() for ax in drawn[-1].axes for t in ax.texts]
    assert texts.count("m2\n2.250") == 2 * 4 and texts.count("m2\n2.200") == 2 * 2 * 4
    assert (tmp_path / "map.png").stat().st_size > 10_000
