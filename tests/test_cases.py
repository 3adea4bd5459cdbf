"""Bending, buckling and uniaxial cases on small meshes: the trends the paper reports."""

from pathlib import Path

import numpy as np
import pytest

from lce_core.analysis.aggregate import load_history, run_thresholds
from lce_core.params.case import load_case
from lce_core.run.runner import EXIT_COLLAPSED, EXIT_DIVERGED, EXIT_OK, run_case

CASES = Path(__file__).resolve().parent.parent / "config" / "cases"

pytestmark = pytest.mark.slow  # every test here runs simulations


def _run(tmp_path, name, ends=(EXIT_OK,), **overrides):
    code, status = run_case(load_case(CASES / name, overrides), tmp_path, write_fields=False)
    assert code in ends, status
    return load_history(tmp_path / "history.nc")


def test_bilayer_cantilever_shows_two_sided_actuation(tmp_path):
    """Maxwell stress bends it one way, the Fréedericksz transition back, Maxwell stress again (Fig 9)."""
    ds = _run(
        tmp_path,
        "bending-published.yaml",
        **{
            "geometry.nx": 20,
            "geometry.ny": 2,
            "geometry.cell": "quadrilateral",
            "loading.steps": 40,
            "loading.phi_max": 4000.0,
        },
    )
    kv, rot = ds["phi"].values / 1e3, ds["tip_rotation"].values
    assert ds["tip_rotation"].attrs["units"] == "deg"
    assert rot[kv < 2.2].min() < -10.0  # clockwise first
    assert rot[(kv > 2.3) & (kv < 3.3)].max() > 10.0  # counter-clockwise during the transition
    assert rot[-1] < -90.0  # curling under Maxwell stress
    assert run_thresholds(ds)["n_rotation_reversals"] == 2
    assert np.all(ds["principal_stretch"].values >= 1.0)


# The buckling runs below (20×2 quadrilaterals, 40 nominal steps, no branch switching),
# recorded from these fixtures' runs at f86cfd3 (the same with the tree of this test):
# r = 1.5 jumps at 4.200 kV into mode 2 (coefficients 0.204;0.975;-0.025;-0.076), its
# tangent critical at 3956.25 V in mode 1, and collapses at 5.1 kV; r = 2.1 jumps at
# 4.950 kV into mode 1 (-0.989;0.127;0.076;0.010), critical at 5821.9 V in mode 2,
# collapses at 6.0 kV. The jump is a recorded step, so 1 % is tighter than a step.
RECORDED = {
    1.5: {"buckling_critical_kV": 4.200, "buckling_mode": 2, "critical_kV": 3.95625, "final_load": 5.1},
    2.1: {"buckling_critical_kV": 4.950, "buckling_mode": 1, "critical_kV": 5.821875, "final_load": 6.0},
}


@pytest.fixture(scope="module")
def buckling_runs(tmp_path_factory):
    out = {}
    for r in (1.5, 2.1):
        d = tmp_path_factory.mktemp(f"buckling-r{r}")
        out[r] = _run(
            d,
            "buckling-published.yaml",
            (EXIT_OK, EXIT_COLLAPSED, EXIT_DIVERGED),
            **{
                "geometry.nx": 20,
                "geometry.ny": 2,
                "loading.steps": 40,
                "output.midline_points": 41,
                "material.r": r,
                # the response the load path gives by itself (branch switching,
                # tested in test_stability, mixes modes 1 and 2 on this 20×2 mesh)
                "numerics.branch_switching": False,
            },
        )
    return out


def test_clamped_bilayer_buckles_abruptly_into_a_low_mode(buckling_runs):
    ds = buckling_runs[1.5]
    assert ds["midline_deflection"].dims == ("time", "x") and ds["x"].attrs["units"] == "m"
    assert ds["midline_deflection"].attrs["units"] == "m"
    th = run_thresholds(ds)
    rec = RECORDED[1.5]
    assert th["buckling_critical_kV"] == pytest.approx(rec["buckling_critical_kV"], rel=0.01)
    assert th["critical_kV"] == pytest.approx(rec["critical_kV"], rel=0.01)  # the tangent's, before the jump
    # the buckled beam goes on until a cell collapses (J → 0), well past the jump
    assert th["status"].startswith("collapsed")
    assert th["final_load"] == pytest.approx(rec["final_load"], rel=0.02)
    assert th["final_load"] > th["buckling_critical_kV"] + 0.3
    # θ0 = 5° breaks the mirror symmetry x → Lx - x, the pre-buckling shape mixes
    # modes 1 and 2 and which one the jump selects depends on the mesh: mode 2 on this
    # one (mode 1 on the published mesh), a clean clamped-clamped mode
    assert th["buckling_mode"] == rec["buckling_mode"]
    assert max(abs(float(c)) for c in th["mode_coefficients"].split(";")) > 0.95
    amp = ds["midline_amplitude"].values
    kv = ds["phi"].values / 1e3
    assert amp[kv < th["buckling_critical_kV"] - 0.3].max() < 0.1 * amp.max()  # flat before, jump after


def test_buckling_voltage_rises_with_r(buckling_runs):
    th = {r: run_thresholds(ds) for r, ds in buckling_runs.items()}
    assert th[2.1]["buckling_critical_kV"] > th[1.5]["buckling_critical_kV"]
    rec = RECORDED[2.1]
    assert th[2.1]["buckling_critical_kV"] == pytest.approx(rec["buckling_critical_kV"], rel=0.01)
    assert th[2.1]["critical_kV"] == pytest.approx(rec["critical_kV"], rel=0.01)
    assert th[2.1]["buckling_mode"] == rec["buckling_mode"]


def test_uniaxial_tension_in_plane_stress(tmp_path):
    ds = _run(
        tmp_path,
        "uniaxial-paper.yaml",
        **{
            "geometry.nx": 10,
            "geometry.ny": 2,
            "loading.steps": 20,
            "loading.stretch_max": 2.0,
            "loading.strain_rate": 0.1,
        },
    )
    s, lam, th = ds["engineering_stress"].values, ds["stretch"].values, ds["theta"].values
    assert ds["engineering_stress"].attrs["units"] == "Pa"
    assert lam[-1] == pytest.approx(2.0) and np.all(np.diff(s) > 0)
    assert th[-1] < 25.0  # director turned toward the stretch from 45°
    slope = np.gradient(s, lam)
    assert slope[len(lam) // 2] < slope[1]  # softening: the semi-soft regime
