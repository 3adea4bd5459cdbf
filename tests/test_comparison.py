"""Curve comparisons: gaps of synthetic curves with known answers, the localisation
record, the table's rows and notes, config checks, and the job the paper config plans."""

import math

import numpy as np
import pytest
import xarray as xr
import yaml
from test_convergence import ROOT, _dry, _jobs

from lce_core.analysis import comparison as cp
from lce_core.study.sweeps import run_table


def test_the_gap_of_a_curve_with_a_known_offset():
    x = np.linspace(0.0, 4.0, 81)
    y_ref = 5.0 + x**2  # rest value 5
    y = 5.0 + x**2 + 0.01 * x  # gap 0.01 X up to X, excursion X²
    for top in (1.0, 2.0, 4.0):
        res = cp.curve_gap(x, y_ref, x, y, top)
        assert res["gap"] == pytest.approx(0.01 * top, rel=1e-12)
        assert res["scale"] == pytest.approx(top**2, rel=1e-12)
        assert res["relative_gap"] == pytest.approx(0.01 / top, rel=1e-12)
        assert res["covered_to"] == pytest.approx(top)


def test_the_run_is_interpolated_at_the_reference_loads():
    x_ref = np.linspace(0.0, 3.0, 31)
    x = np.linspace(0.0, 3.0, 7)  # coarser steps, a linear curve: interpolation is exact
    res = cp.curve_gap(x_ref, 2.0 * x_ref, x, 2.0 * x + 0.3, 3.0)
    assert res["gap"] == pytest.approx(0.3) and res["scale"] == pytest.approx(6.0)


def test_a_run_that_ends_early_is_compared_where_it_has_values():
    x = np.linspace(0.0, 4.0, 41)
    y_ref = x.copy()
    y_ref[x > 2.0] = 2.0 + 10 * (x[x > 2.0] - 2.0)  # the reference runs away after 2
    end = x <= 2.5
    res = cp.curve_gap(x, y_ref, x[end], x[end], 4.0)
    assert res["covered_to"] == pytest.approx(2.5)
    assert res["gap"] == pytest.approx(10 * 0.5 - 0.5)  # at 2.5
    assert math.isnan(cp.curve_gap(x, y_ref, x[:1], x[:1], 4.0)["gap"])


def test_the_localisation_record_of_a_run():
    x = np.linspace(0.0, 5.0, 51)
    rho = 1.0 - 0.02 * x**2  # 0.95 at x = sqrt(2.5) = 1.58
    rho_min, onset = cp.localisation(x, rho, 3.0, 0.95)
    assert rho_min == pytest.approx(1.0 - 0.18)
    assert onset == pytest.approx(1.6)  # the first recorded load below 0.95
    assert math.isnan(cp.localisation(x, np.ones_like(x), 3.0, 0.95)[1])


def _history(phi, curves, rho=None, status="completed"):
    data = {k: ("time", np.asarray(v, float), {"units": "deg"}) for k, v in curves.items()}
    if rho is not None:
        data[cp.LOCALISATION] = ("time", np.asarray(rho, float), {"units": "1"})
    data["phi"] = ("time", np.asarray(phi, float), {"units": "V"})
    return xr.Dataset(data, attrs={"status": status, "case_type": "bending"})


def test_the_table_has_a_row_per_run_curve_and_load_with_its_notes():
    phi = np.linspace(0.0, 4500.0, 151)
    k = phi / 1e3
    ref = _history(phi, {"theta": 5 + 10 * k, "tip_rotation": -(k**2)}, rho=np.ones_like(k))
    off = _history(phi, {"theta": 5 + 10.2 * k}, rho=1 - 0.1 * k, status="collapsed at φ = 4500 V")
    short = _history(phi[:100], {"theta": 5 + 10 * k[:100], "tip_rotation": -(k[:100] ** 2)}, rho=np.ones(100))
    t = cp.comparison_table(
        "c", ["ref", "off", "short"], [ref, off, short], "ref", ["theta", "tip_rotation"], [3.0, 4.5]
    )
    assert list(t.columns) == cp.COLUMNS and len(t) == 3 * 2 * 2
    mine = t[t["run"] == "ref"]
    assert (mine["gap"] == 0).all() and (mine["note"] == "").all()
    row = t[(t["run"] == "off") & (t["curve"] == "theta") & (t["up_to"] == 4.5)].iloc[0]
    assert row["relative_gap"] == pytest.approx(0.02) and row["unit"] == "deg"  # 0.2 k / 10 k
    assert row["localisation_onset"] == pytest.approx(0.51) and row["status"] == "collapsed"
    row = t[(t["run"] == "off") & (t["curve"] == "tip_rotation")].iloc[0]
    assert math.isnan(row["gap"]) and "not recorded" in row["note"]
    row = t[(t["run"] == "short") & (t["curve"] == "theta") & (t["up_to"] == 4.5)].iloc[0]
    assert row["note"] == "the run ends at 2.97" and row["gap"] == pytest.approx(0.0, abs=1e-12)
    assert t[(t["run"] == "short") & (t["up_to"] == 3.0)]["note"].eq("the run ends at 2.97").all()


def test_the_figure_is_written_with_a_run_that_has_no_steps(tmp_path):
    from lce_core.figures.comparison import comparison_figure

    phi = np.linspace(0.0, 3000.0, 31)
    ref = _history(phi, {"theta": 5 + phi / 100}, rho=np.ones_like(phi))
    failed = _history(phi[:1], {"theta": [5.0]}, rho=[1.0], status="failed: ...")
    out = tmp_path / "sub" / "c.png"
    comparison_figure(["ref", "failed"], [ref, failed], "ref", ["theta"], [2.0, 3.0], 0.95, out, title="c")
    assert out.stat().st_size > 10_000


def _paper():
    return yaml.safe_load((ROOT / "config" / "paper.yaml").read_text())


def test_each_compared_run_is_a_sweep_of_one_run():
    cfg = _paper()
    sweeps = cp.comparison_sweeps(cfg)
    spec = cfg["comparisons"]["bending_formulations"]
    assert len(sweeps) == len(spec["runs"]) == 8
    runs = run_table({"sweeps": sweeps})
    ((rid, run),) = runs["comparison-bending_formulations-three-field-160x16"].items()
    assert rid == "formulation~three-field__nx~160__ny~16"
    assert run["overrides"]["material.rotational_viscosity"] == 1000.0 and run["overrides"]["geometry.ny"] == 16
    assert cp.comparison_problem("bending_formulations", spec) is None


@pytest.mark.parametrize(
    "change, message",
    [
        (lambda s: s.update(reference="finest"), "reference: 'finest' is not one of its runs"),
        (lambda s: s.update(curves=["tip_angle"]), "curves: unknown curve 'tip_angle'; allowed: lambda1"),
        (lambda s: s["runs"].update(extra={"geometry.nx": 0}), "runs.extra: geometry.nx"),
        (
            lambda s: s["runs"].update(again={"numerics.formulation": "two-field"}),
            "runs.again is the same case as runs.two-field-80x8",
        ),
    ],
    ids=["reference", "curve", "value", "duplicate"],
)
def test_a_bad_comparison_is_refused_naming_the_field(change, message):
    spec = _paper()["comparisons"]["bending_formulations"]
    change(spec)
    assert message in cp.comparison_problem("bending_formulations", spec)


def test_a_comparison_alone_is_a_study_and_plans_its_runs(tmp_path):
    cfg = {
        "results": str(tmp_path / "r"),
        "ranks": 1,
        "voltage_points": 11,
        "figures": {},
        "comparisons": {
            "fd": {
                "case": "config/cases/freedericksz-published.yaml",
                "runs": {"two-field": {}, "three-field": {"numerics.formulation": "three-field"}},
                "reference": "three-field",
                "curves": ["theta"],
                "up_to": [4.0],
            }
        },
    }
    path = tmp_path / "c.yaml"
    path.write_text(yaml.safe_dump(cfg))
    r = _dry("--configfile", str(path))
    assert r.returncode == 0, r.stderr[-2000:]
    assert _jobs(r.stdout) == {"simulate": 2, "aggregate": 2, "comparison": 1, "thresholds": 1, "all": 1, "total": 7}
    assert f"{tmp_path}/r/comparisons/fd.csv" in r.stdout
    cfg["comparisons"]["fd"]["up_to"] = [0.0]
    path.write_text(yaml.safe_dump(cfg))
    r = _dry("--configfile", str(path))
    assert r.returncode != 0 and "comparisons.fd.up_to[0] must be > 0" in r.stdout + r.stderr
