"""Whole runs: the canonical Fréedericksz trend, MPI reproducibility, failure handling."""

import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import xarray as xr
from conftest import mpirun

from lce_core.params.case import load_case
from lce_core.run.runner import EXIT_COLLAPSED, EXIT_DIVERGED, EXIT_OK, run_case

ROOT = Path(__file__).resolve().parent.parent
CANONICAL = ROOT / "config" / "cases" / "freedericksz-published.yaml"


def _history(d):
    with xr.open_dataset(Path(d) / "history.nc", engine="h5netcdf") as ds:
        return ds.load()


@pytest.fixture(scope="module")
def canonical(tmp_path_factory):
    out = tmp_path_factory.mktemp("freedericksz")
    code, status = run_case(
        load_case(CANONICAL, {"loading.phi_max": 10e3, "loading.steps": 167}), out, write_fields=False
    )
    assert code == EXIT_OK, status
    return _history(out)


@pytest.mark.slow
def test_freedericksz_run_shows_the_published_trend(canonical):
    """DE-like extension, director turning from ~4 kV with contraction, then thinning."""
    ds = canonical
    kv, lam, th = ds["phi"].values / 1e3, ds["lambda1"].values, ds["theta"].values
    before = kv < 3.5
    assert np.all(np.diff(lam[before]) > 0) and lam[before][-1] > 1.01  # Maxwell stress extends
    assert np.all(th[before] < 12.0)  # director barely moves
    turning = kv[np.argmax(th > 45.0)]
    assert 4.0 < turning < 6.0  # sharp turn after ~4 kV
    during = (kv > 4.0) & (kv < 6.0)
    assert lam[during].min() < 1.0  # contraction along x
    assert th[kv > 7.5].min() > 80.0  # aligned with the field
    assert lam[-1] > 1.5  # Maxwell thinning


@pytest.mark.slow
def test_history_is_self_describing(canonical):
    ds = canonical
    for name in ("phi", "lambda1", "theta", "psi_eq", "psi_neq", "omega_elec", "dissipation_neq", "newton_iterations"):
        assert "units" in ds[name].attrs and "long_name" in ds[name].attrs, name
    assert ds["time"].attrs["units"] == "s" and ds["phi"].attrs["units"] == "V"
    assert ds.attrs["status"] == "completed"
    assert ds.attrs["param_material_mu0"] == 0.7e6 and ds.attrs["param_material_mu0_units"] == "Pa"
    assert "lce_core" in ds.attrs["code_version"]


@pytest.mark.slow
def test_dissipation_is_nonnegative_at_every_step(canonical):
    D = canonical["dissipation_neq"].values
    assert np.all(D >= -1e-12 * np.abs(D).max()) and D.max() > 0


def _one_and_two_ranks(tmp_path, case, sets):
    """Histories of one case run on one rank and under `mpirun -n 2`."""
    args = [sys.executable, "-m", "lce_core.cli", "run", str(case), "--no-fields"]
    args += [a for kv in sets for a in ("--set", kv)]
    env = dict(os.environ, OMP_NUM_THREADS="1")
    subprocess.run(args + ["--out", str(tmp_path / "n1")], check=True, env=env, capture_output=True)
    r = subprocess.run(
        [mpirun(), "-n", "2"] + args + ["--out", str(tmp_path / "n2")], env=env, capture_output=True, text=True
    )
    assert r.returncode == 0, r.stderr[-2000:]
    h1, h2 = _history(tmp_path / "n1"), _history(tmp_path / "n2")
    assert h2.attrs["mpi_ranks"] == 2
    return h1, h2


@pytest.mark.slow
@pytest.mark.mpi
@pytest.mark.skipif(mpirun() is None, reason="no mpirun")
def test_two_ranks_reproduce_the_one_rank_history(tmp_path):
    h1, h2 = _one_and_two_ranks(tmp_path, CANONICAL, ["loading.phi_max=5400", "loading.steps=90"])
    for name in ("lambda1", "theta", "psi_eq", "psi_neq", "omega_elec", "min_localisation_ratio"):
        a, b = h1[name].values, h2[name].values
        assert np.allclose(a, b, rtol=1e-8, atol=1e-8 * np.abs(a).max()), name
    assert h1["theta"].values[-1] > 20.0  # the compared range includes the transition


@pytest.mark.slow
@pytest.mark.mpi
@pytest.mark.skipif(mpirun() is None, reason="no mpirun")
def test_two_ranks_reproduce_three_field_bending_on_the_published_mesh(tmp_path):
    """The largest tangent of the test suite factorised by a distributed MUMPS (which ran
    short of workspace with the serial ordering and scaling), with the eigen analysis."""
    bending = ROOT / "config" / "cases" / "bending-published.yaml"
    sets = ["numerics.formulation=three-field", "loading.phi_max=300", "loading.steps=10"]
    h1, h2 = _one_and_two_ranks(tmp_path, bending, sets)
    assert h1.attrs["status"] == h2.attrs["status"] == "completed"
    for name in ("lambda1", "theta", "tip_rotation", "min_jacobian", "stability_eigenvalues"):
        a, b = h1[name].values, h2[name].values
        assert np.allclose(a, b, rtol=1e-7, atol=1e-9 * np.abs(a).max()), name
    assert abs(h1["tip_rotation"].values[-1]) > 0.1  # 300 V bends it [deg]


@pytest.mark.slow
@pytest.mark.mpi
@pytest.mark.skipif(mpirun() is None, reason="no mpirun")
def test_two_ranks_reproduce_the_one_rank_uniaxial_stress(tmp_path):
    """The engineering stress is a reaction: a sum of residual entries that ranks assemble
    on shared cells, so it is right in parallel only when ghost contributions reach their
    owners."""
    case = ROOT / "config" / "cases" / "uniaxial-paper.yaml"
    # 2 x 8: the partition cuts the grip, so its dofs are shared by the ranks
    sets = ["geometry.nx=2", "geometry.ny=8", "loading.steps=20", "loading.stretch_max=1.5"]
    h1, h2 = _one_and_two_ranks(tmp_path, case, sets)
    a, b = h1["engineering_stress"].values, h2["engineering_stress"].values
    assert a[-1] > 1e5  # stretched to 1.5: a stress of order μ0
    assert np.allclose(a, b, rtol=1e-8, atol=1e-8 * np.abs(a).max())


@pytest.mark.slow
def test_a_diverging_run_keeps_its_history_and_says_so(tmp_path):
    # one Newton iteration and no step cuts cannot follow the ramp
    case = load_case(CANONICAL, {"numerics.newton_max_it": 1, "numerics.max_cuts": 0, "loading.steps": 20})
    code, status = run_case(case, tmp_path, write_fields=False)
    assert code == EXIT_DIVERGED
    ds = _history(tmp_path)
    assert ds.attrs["status"].startswith("diverged at φ =")
    assert "stability analysis" not in ds.attrs["status"]  # none ran
    assert ds.sizes["time"] >= 1


def test_a_divergence_right_after_a_named_instability_says_so():
    """The status names the last event of the stability analysis when it lies within two
    nominal steps of the load where Newton gave up, and only then."""
    from types import SimpleNamespace

    from lce_core.run.runner import diverged

    setup = SimpleNamespace(electric=True, load_value=lambda t: t)  # load = t (nondimensional)
    solver = SimpleNamespace(t=4.6429, setup=setup, scales=SimpleNamespace(potential=1000.0, length=1e-4))
    solver.last_failure = "Newton stagnated (|R| = 3.9e-05 after 8 iterations)"
    fold = SimpleNamespace(
        load=4.6387, instability="director-fold", mode=0, eigenvalue=-0.238, location=(3.3, 0.3), vector=None
    )
    outcome = diverged(solver, SimpleNamespace(events=[fold]), dt_nom=0.0075)
    assert outcome.code == EXIT_DIVERGED and not outcome.resumable
    message = outcome.status
    assert message.startswith("diverged at φ = 4642.9 V (t = 4.643 s): Newton stagnated")
    assert message.endswith(
        "; director-fold at φ = 4638.7 V, eigenvalue -2.380e-01, largest amplitude near (x, y) = "
        "(0.3300, 0.0300) mm named by the stability analysis just before"
    )
    fold.load = 4.62  # three nominal steps back: not the cause
    assert "stability analysis" not in diverged(solver, SimpleNamespace(events=[fold]), dt_nom=0.0075).status
    assert "stability analysis" not in diverged(solver, None, dt_nom=0.0075).status


@pytest.mark.slow
@pytest.mark.parametrize("formulation", ["two-field", "three-field"])
def test_a_collapsed_cell_ends_the_run_with_its_history(tmp_path, formulation):
    # every J is below 1.5, so the first step already counts as collapsed
    over = {"numerics.collapse_jacobian": 1.5, "loading.steps": 20, "numerics.formulation": formulation}
    code, status = run_case(load_case(CANONICAL, over), tmp_path, write_fields=False)
    assert code == EXIT_COLLAPSED
    ds = _history(tmp_path)
    assert ds.attrs["status"].startswith("collapsed at φ =") and "numerics.collapse_jacobian" in status
    assert ds.sizes["time"] == 2 and ds["min_jacobian"].values[-1] < 1.5
    assert ds["min_jacobian"].attrs["units"] == "1"
    assert ds.attrs["param_numerics_formulation"] == formulation  # provenance like every option
    # three-field: the volume ratio the energies see, beside det F
    assert ("J̃ = " in status) == ("min_volume_ratio" in ds) == (formulation == "three-field")
    if formulation == "three-field":
        assert abs(ds["min_volume_ratio"].values[-1] - 1.0) < 1e-2


@pytest.mark.slow
def test_a_localised_cell_ends_the_run_as_unstable_with_its_history(tmp_path, canonical):
    """The run stops at the first step whose ρ falls below the threshold, named, with the
    history before it: the same steps as the uninterrupted run up to there."""
    over = {"loading.phi_max": 10e3, "loading.steps": 167, "numerics.localisation_ratio": 0.995}
    code, status = run_case(load_case(CANONICAL, over), tmp_path, write_fields=False)
    assert code == EXIT_OK
    ds = _history(tmp_path)
    rho = canonical["min_localisation_ratio"].values
    first = int(np.flatnonzero(rho < 0.995)[0])
    assert 0 < first < rho.size - 1  # the threshold is crossed mid-run
    assert ds.sizes["time"] == first + 1
    assert np.allclose(ds["min_localisation_ratio"].values, rho[: first + 1], rtol=0, atol=1e-10)
    assert ds.attrs["status"].startswith("unstable at φ =") and "localisation" in status
    assert "numerics.localisation_ratio = 0.995" in status and f"det F = {rho[first]:.4g} ×" in status
    assert "boundary cell" in status or "interior cell" in status


@pytest.mark.slow
def test_the_collapse_is_a_localisation_that_a_resolved_state_does_not_show(canonical):
    """Before the director turns, det F is uniform inside every cell to a part in a
    hundred; as the run approaches its collapse (J 0.43 at 10 kV), one point falls far
    below its cell's mean, and most of that fall comes in the last tenth of the load."""
    ds = canonical
    kv, rho = ds["phi"].values / 1e3, ds["min_localisation_ratio"].values
    assert rho[0] == pytest.approx(1.0, abs=1e-12)  # the reference state
    assert rho[kv < 3.0].min() > 0.99
    assert rho[-1] < 0.6
    before = rho[kv <= 9.0].min()
    assert before - rho[-1] > 1.0 - before  # sudden, not a drift
    assert ds["min_localisation_ratio"].attrs["units"] == "1"


def test_cli_rejects_a_bad_case_file_without_a_traceback(tmp_path):
    bad = tmp_path / "bad.yaml"
    bad.write_text("case: freedericksz\nmaterial:\n  mu_0: 1.0\n")
    r = subprocess.run(
        [sys.executable, "-m", "lce_core.cli", "run", str(bad), "--out", str(tmp_path / "o")],
        capture_output=True,
        text=True,
    )
    assert r.returncode == 2
    assert "material.mu_0" in r.stderr and "Traceback" not in r.stderr


@pytest.mark.parametrize(
    "cmd", [["fit", "missing.csv", "--case", str(CANONICAL)], ["plot", "no-such-dir", "--out", "x.png"]]
)
def test_cli_reports_missing_inputs_without_a_traceback(tmp_path, cmd):
    r = subprocess.run([sys.executable, "-m", "lce_core.cli", *cmd], capture_output=True, text=True, cwd=tmp_path)
    assert r.returncode == 2
    assert "Traceback" not in r.stderr and "lce:" in r.stderr
