"""Threshold and mode algorithms on synthetic curves with known answers; the analysis and
figure modules without the solver stack, and the figures' writer."""

import json
import os
import subprocess
import sys
import textwrap

import numpy as np
import pytest
import xarray as xr

from lce_core.cases.thresholds import (
    buckling_mode,
    clamped_modes,
    direction_changes,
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


def test_buckling_mode_identifies_clamped_modes():
    x = np.linspace(0, 3.4, 101)
    m = clamped_modes(x, 3.4)
    assert buckling_mode(x, m[0])[0] == 1
    assert buckling_mode(x, 0.3 * m[0] + m[1])[0] == 2
    assert buckling_mode(x, -m[2] + 0.2 * m[1])[0] == 3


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
