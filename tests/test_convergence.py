"""Convergence studies: observed order and Richardson extrapolation on synthetic data, the
expansion of the config section into level sweeps, and the jobs the quick study plans."""

import math
import re
import subprocess
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
import yaml
from conftest import snakemake

from lce_core.analysis import convergence as cv
from lce_core.params.case import load_case
from lce_core.study.sweeps import run_table

ROOT = Path(__file__).resolve().parent.parent
F0, C = 4.84, 0.73


def _f(h, p):
    return F0 + C * np.asarray(h, float) ** p


@pytest.mark.parametrize("p", [1.0, 2.0])
@pytest.mark.parametrize(
    "h",
    [
        [0.4, 0.2, 0.1],  # constant ratio 2
        [0.3, 0.2, 0.1],  # r32 = 1.5, r21 = 2
        [1.0, 0.35, 0.2, 0.17],
    ],  # four levels, the three finest used
    ids=["constant", "non-constant", "four-levels"],
)
def test_richardson_recovers_the_exponent_and_the_limit(h, p):
    res = cv.analyse(h, _f(h, p))
    assert res.reason == ""
    assert res.order == pytest.approx(p, rel=1e-9)
    assert res.extrapolated == pytest.approx(F0, rel=1e-12, abs=1e-12)


def test_the_constant_ratio_formula_is_the_textbook_one():
    h = np.array([0.4, 0.2, 0.1])
    f = _f(h, 1.5)
    p, _ = cv.observed_order(h, f)
    assert p == pytest.approx(math.log(abs(f[1] - f[0]) / abs(f[2] - f[1])) / math.log(2.0))
    assert cv.richardson(f[2], f[1], 2.0, p) == pytest.approx(F0)


def test_a_decreasing_sequence_from_above_and_below_alike():
    h = [0.3, 0.2, 0.1]
    below = cv.analyse(h, F0 - C * np.asarray(h) ** 2)
    assert below.order == pytest.approx(2.0) and below.extrapolated == pytest.approx(F0)


def test_oscillating_values_give_nan_with_the_reason():
    h = [0.4, 0.2, 0.1]
    res = cv.analyse(h, [5.0, 4.8, 4.9])
    assert math.isnan(res.order) and math.isnan(res.extrapolated)
    assert "oscillating" in res.reason


def test_differences_that_do_not_shrink_give_nan():
    res = cv.analyse([0.4, 0.2, 0.1], [5.0, 5.1, 5.3])
    assert math.isnan(res.order) and "asymptotic" in res.reason
    # non-constant ratios: below the smallest ratio any p > 0 gives (ln r32 / ln r21)
    res = cv.analyse([0.3, 0.2, 0.1], [5.0, 5.05, 5.15])
    assert math.isnan(res.order) and "asymptotic" in res.reason


def test_an_unchanged_threshold_has_no_order_but_its_value():
    res = cv.analyse([0.4, 0.2, 0.1], [1, 1, 1])  # a mode number
    assert math.isnan(res.order) and res.extrapolated == 1.0 and "unchanged" in res.reason


def test_too_few_levels_with_a_value():
    res = cv.analyse([0.4, 0.2, 0.1], [5.0, float("nan"), 4.9])
    assert math.isnan(res.order) and "fewer than three" in res.reason


def test_relative_change_is_from_the_previous_level():
    rc = cv.relative_changes([4.0, 5.0, 4.5])
    assert math.isnan(rc[0]) and rc[1] == pytest.approx(0.25) and rc[2] == pytest.approx(-0.1)


def test_threshold_values_of_a_run_row():
    row = {
        "status": "collapsed at φ = 5125.0 V ...",
        "final_load": 5.125,
        "critical_kV": 3.84,
        "rotation_reversals_kV": "2.175;2.850",
    }
    assert cv.threshold_value(row, "collapse_kV") == 5.125
    assert math.isnan(cv.threshold_value(dict(row, status="completed"), "collapse_kV"))
    assert cv.threshold_value(row, "rotation_reversals_kV[1]") == 2.85
    assert math.isnan(cv.threshold_value(row, "rotation_reversals_kV[2]"))
    assert math.isnan(cv.threshold_value(row, "buckling_critical_kV"))
    assert cv.threshold_unit("collapse_kV") == "kV" and cv.threshold_unit("critical_mode") == "mode number"
    assert cv.check_threshold("rotation_reversals_kV[0]") is None
    assert "allowed" in cv.check_threshold("critical_kv")


def test_every_followable_threshold_is_a_column_of_the_threshold_table():
    columns = set(pd.read_csv(ROOT / "tests" / "reference" / "thresholds.csv").columns)
    assert set(cv.THRESHOLDS) - set(cv.DERIVED) <= columns


def _quick():
    return yaml.safe_load((ROOT / "config" / "convergence.yaml").read_text())


def test_each_level_is_a_sweep_and_identical_levels_are_one_case():
    cfg = _quick()
    sweeps = cv.study_sweeps(cfg)
    n_levels = sum(len(s["levels"]) for s in cfg["convergence"].values())
    assert len(sweeps) == n_levels == 12
    runs = run_table({"sweeps": sweeps})
    ((rid, run),) = runs["convergence-buckling_mesh-nx~80__ny~8"].items()
    assert rid == "nx~80__ny~8"
    assert run["overrides"] == {"loading.steps": 60, "geometry.nx": 80, "geometry.ny": 8}
    digest = {
        name: load_case(sweeps[name]["case"], next(iter(r.values()))["overrides"]).digest() for name, r in runs.items()
    }
    # 150 steps on the published 10x4 mesh is a level of both Fréedericksz studies
    assert digest["convergence-freedericksz_mesh-nx~10__ny~4"] == digest["convergence-freedericksz_steps-steps~150"]
    assert len(set(digest.values())) == n_levels - 1


class _Case:
    """What study_table reads of a resolved case."""

    def __init__(self, nx, ny, steps, Lx=1.0, Ly=0.1, duration=2.0):
        self.geometry, self.loading = {"nx": nx, "ny": ny, "Lx": Lx}, {"steps": steps}
        self.Ly, self.duration, self.case = Ly, duration, "buckling"


def test_the_study_table_has_a_row_per_threshold_and_level():
    cases = [_Case(10 * k, k, 60) for k in (1, 2, 4)]
    h = np.sqrt(0.1 / np.array([10, 40, 160]))
    rows = [{"status": "completed", "critical_kV": v, "critical_mode": 1} for v in _f(h, 2.0)]
    table, measure = cv.study_table("buckling", ["a", "b", "c"], cases, rows, ["critical_kV", "critical_mode"])
    assert measure == "h" and list(table.columns) == cv.COLUMNS and len(table) == 6
    crit = table[table["threshold"] == "critical_kV"]
    assert crit["extrapolated"].iloc[0] == pytest.approx(F0) and crit["order"].iloc[0] == pytest.approx(2.0)
    assert crit["unit"].iloc[0] == "kV" and list(crit["cells"]) == [10, 40, 160]
    assert table[table["threshold"] == "critical_mode"]["extrapolated"].iloc[0] == 1.0
    # time-step refinement on one mesh: the measure is dt
    cases = [_Case(10, 1, s) for s in (50, 100, 200)]
    _, measure = cv.study_table("buckling", ["a", "b", "c"], cases, rows, ["critical_kV"])
    assert measure == "dt"


def _dry(*args):
    return subprocess.run(
        [
            snakemake(),
            "-n",
            "-F",
            "--cores",
            "1",
            "--directory",
            str(ROOT),
            "--snakefile",
            str(ROOT / "Snakefile"),
            *args,
        ],
        capture_output=True,
        text=True,
        cwd=ROOT,
    )


def _jobs(out):
    return {m[1]: int(m[2]) for m in re.finditer(r"^(\w+)\s+(\d+)$", out, re.M)}


def test_the_quick_study_plans_its_levels_and_one_convergence_job_per_study():
    r = _dry("--configfile", "config/convergence.yaml")
    assert r.returncode == 0, r.stderr[-2000:]
    cfg = _quick()
    # 12 levels, one shared by the two Fréedericksz studies: 11 simulations; 6 compared runs
    assert _jobs(r.stdout) == {
        "simulate": 11 + 6,
        "aggregate": 12 + 6,
        "convergence": len(cfg["convergence"]),
        "comparison": 1,
        "thresholds": 1,
        "all": 1,
        "total": 29 + 13,
    }
    for study in cfg["convergence"]:
        assert f"results/convergence-quick/convergence/{study}.csv" in r.stdout
    assert "simulate convergence-buckling_mesh-nx~80__ny~8/nx~80__ny~8 on 1 rank(s)" in r.stdout
    # the shared level is simulated by the first study that has it
    assert "simulate convergence-freedericksz_mesh-nx~10__ny~4/nx~10__ny~4" in r.stdout
    assert "simulate convergence-freedericksz_steps-steps~150/" not in r.stdout


def test_a_bad_threshold_or_level_is_refused_naming_the_study(tmp_path):
    cfg = _quick()
    cfg["convergence"]["bending_mesh"]["thresholds"].append("bending_reversal_kV")
    path = tmp_path / "c.yaml"
    path.write_text(yaml.safe_dump(cfg))
    r = _dry("--configfile", str(path))
    assert r.returncode != 0
    assert "config convergence.bending_mesh.thresholds: unknown threshold 'bending_reversal_kV'" in r.stdout + r.stderr
    cfg = _quick()
    cfg["convergence"]["buckling_mesh"]["levels"][1] = {"geometry.nx": 0}
    path.write_text(yaml.safe_dump(cfg))
    r = _dry("--configfile", str(path))
    assert r.returncode != 0 and "config convergence.buckling_mesh.levels[1]: geometry.nx" in r.stdout + r.stderr


def test_changes_below_round_off_count_as_none():
    h = [0.4, 0.2, 0.1]
    res = cv.analyse(h, [10.72, 10.8, 10.8 + 3e-14])  # collapse voltage on finer steps
    assert math.isnan(res.order) and res.extrapolated == pytest.approx(10.8)
    assert res.reason == "unchanged on the two finest levels"
    res = cv.analyse(h, [2.85, 2.85, 2.8875])  # a reversal that moves only at the end
    assert math.isnan(res.order) and math.isnan(res.extrapolated) and "grow" in res.reason


def test_an_order_far_below_the_asymptotic_range_is_not_extrapolated():
    h = [1.7e-5, 8.5e-6, 4.25e-6]
    res = cv.analyse(h, [4.84097, 4.84197, 4.84292])  # nearly equal differences: p ≈ 0.07
    assert 0 < res.order < 0.5 and math.isnan(res.extrapolated) and "asymptotic" in res.reason


def test_a_repeated_level_is_refused(tmp_path):
    cfg = _quick()
    levels = cfg["convergence"]["buckling_mesh"]["levels"]
    levels.append(dict(levels[0]))
    path = tmp_path / "c.yaml"
    path.write_text(yaml.safe_dump(cfg))
    r = _dry("--configfile", str(path))
    assert r.returncode != 0
    assert "config convergence.buckling_mesh.levels[3] repeats levels[0] (nx~40__ny~4)" in r.stdout + r.stderr


def test_the_figure_is_written_for_every_kind_of_outcome(tmp_path):
    from lce_core.figures.convergence import convergence_figure

    cases = [_Case(10 * k, k, 60) for k in (1, 2, 4)]
    h = np.sqrt(0.1 / np.array([10, 40, 160]))
    rows = [
        {"status": "collapsed at ...", "final_load": v, "critical_kV": c, "critical_mode": 1}
        for v, c in zip([5.0, 5.2, 5.1], _f(h, 2.0))
    ]
    table, measure = cv.study_table(
        "buckling", ["a", "b", "c"], cases, rows, ["critical_kV", "critical_mode", "collapse_kV", "buckling_mode"]
    )
    convergence_figure(table, measure, tmp_path / "s.png", title="s")
    assert (tmp_path / "s.png").stat().st_size > 10_000
