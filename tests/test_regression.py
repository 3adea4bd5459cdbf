"""Regression of threshold tables: the comparison (pure pandas, lce_core.analysis.regression),
its command line and rule bodies, and the quick coarse sweep."""

import subprocess
import sys

import pandas as pd
import pytest
from regression_support import REFERENCE as COARSE_REFERENCE
from regression_support import ROOT, compute, regression_section

from lce_core.analysis import regression as rg

DEFAULT_REFERENCE = ROOT / "tests" / "reference" / "thresholds.csv"
CASE_TYPES = {"freedericksz", "bending", "buckling", "uniaxial"}


@pytest.fixture(scope="module")
def spec():
    return rg.Spec.from_config(regression_section())


@pytest.fixture(scope="module")
def reference():
    return rg.read_table(DEFAULT_REFERENCE)


def _failed(table):
    return table[~table["ok"]]


def _perturb(table, sweep_prefix, column, value):
    """Copy of `table` with `column` of the first run of the first sweep matching the prefix set."""
    out = table.copy()
    i = out.index[out["sweep"].str.startswith(sweep_prefix) & (out[column] != "")][0]
    out.loc[i, column] = value
    return out, out.loc[i, "sweep"], out.loc[i, "run"]


def _synthetic(**columns):
    base = {
        "sweep": ["s", "s"],
        "run": ["a~1", "a~2"],
        "case": ["bending", "bending"],
        "a": ["1", "2"],
        "status": ["completed", "completed"],
        "steps": ["60", "60"],
    }
    base.update(columns)
    return pd.DataFrame(base)


@pytest.mark.slow
def test_coarse_freedericksz_thresholds_match_the_reference(spec):
    new = compute()
    table = rg.compare(new, rg.read_table(COARSE_REFERENCE), spec)
    assert not rg.failures(table), "\n".join(rg.failures(table))
    assert {"freedericksz_onset_kV", "freedericksz_mid_kV", "freedericksz_complete_kV", "status", "final_load"} <= set(
        table["threshold"]
    )
    # the physics the table encodes: larger θ0 turns earlier (Fig 7a)
    mid = new.set_index("theta0")["freedericksz_mid_kV"]
    assert mid[30.0] < mid[5.0]


def test_the_default_reference_covers_every_case_type_with_declared_tolerances(reference, spec):
    assert set(reference["case"]) == CASE_TYPES
    table = rg.compare(reference, reference, spec)
    assert table["ok"].all()
    assert rg.undeclared(table) == []
    per_case = table.groupby("case")["threshold"].agg(set)
    assert {"freedericksz_onset_kV", "freedericksz_mid_kV", "freedericksz_complete_kV"} <= per_case["freedericksz"]
    assert {"buckling_critical_kV", "buckling_mode"} <= per_case["buckling"]
    assert {"rotation_reversals_kV", "n_rotation_reversals"} <= per_case["bending"]
    assert "stress_at_final_stretch_Pa" in per_case["uniaxial"]
    # every run of a case type has a row for every threshold of that case type
    s = rg.summary(table)
    assert (s["rows"] == s["runs"] * s["thresholds"]).all()
    assert "steps" not in set(table["threshold"])


@pytest.mark.parametrize(
    "prefix, column, shift",
    [
        ("freedericksz", "freedericksz_mid_kV", 0.05),
        ("buckling", "buckling_critical_kV", 0.3),
        ("uniaxial", "stress_at_final_stretch_Pa", None),
    ],
)
def test_a_threshold_moved_past_its_tolerance_fails_and_is_named(reference, spec, prefix, column, shift):
    old = float(reference.loc[reference["sweep"].str.startswith(prefix) & (reference[column] != ""), column].iloc[0])
    new_value = old + shift if shift is not None else old * 1.05
    new, sweep, run = _perturb(reference, prefix, column, f"{new_value:.6f}")
    table = rg.compare(new, reference, spec)
    bad = _failed(table)
    assert list(zip(bad["sweep"], bad["run"], bad["threshold"])) == [(sweep, run, column)]
    assert bad["status"].iloc[0] == "beyond tolerance"
    lines = rg.failures(table)
    assert len(lines) == 1 and f"{sweep}/{run} {column}" in lines[0]


def test_a_change_within_tolerance_passes(reference, spec):
    old = float(reference.loc[reference["sweep"].str.startswith("freedericksz"), "freedericksz_mid_kV"].iloc[0])
    new, *_ = _perturb(reference, "freedericksz", "freedericksz_mid_kV", f"{old + 0.01:.6f}")
    assert rg.compare(new, reference, spec)["ok"].all()


def test_runs_present_on_one_side_only_are_reported(reference, spec):
    dropped = reference.iloc[0]
    extra = reference.iloc[[1]].assign(run="theta0~99")
    new = pd.concat([reference.iloc[1:], extra], ignore_index=True)
    table = rg.compare(new, reference, spec)
    gone = table[(table["run"] == dropped["run"]) & (table["sweep"] == dropped["sweep"])]
    assert len(gone) > 0 and not gone["ok"].any() and set(gone["status"]) == {"run not in new"}
    added = table[table["run"] == "theta0~99"]
    assert len(added) > 0 and set(added["status"]) == {"run not in reference"}
    lines = rg.failures(table)
    assert f"{dropped['sweep']}/{dropped['run']}: run not in new table" in lines
    assert f"{extra['sweep'].iloc[0]}/theta0~99: run not in reference table" in lines


def test_mode_numbers_are_compared_exactly(spec):
    ref = _synthetic(case=["buckling"] * 2, buckling_mode=["1", "2"])
    same = rg.compare(_synthetic(case=["buckling"] * 2, buckling_mode=["1.0", "2"]), ref, spec)
    assert same["ok"].all()
    table = rg.compare(_synthetic(case=["buckling"] * 2, buckling_mode=["2", "2"]), ref, spec)
    bad = _failed(table)
    assert list(bad["threshold"]) == ["buckling_mode"] and list(bad["status"]) == ["changed"]
    assert bad["tolerance"].iloc[0] == "exact" and bad["unit"].iloc[0] == "mode number"


def test_list_valued_thresholds_are_compared_element_by_element(spec):
    ref = _synthetic(rotation_reversals_kV=["2.180;2.850", "3.000"])
    ok = rg.compare(_synthetic(rotation_reversals_kV=["2.200;2.800", "3.050"]), ref, spec)
    assert ok["ok"].all()
    assert ok.loc[ok["threshold"] == "rotation_reversals_kV", "difference"].iloc[0] == "0.02;-0.05"
    moved = _failed(rg.compare(_synthetic(rotation_reversals_kV=["2.180;2.950", "3.000"]), ref, spec))
    assert list(moved["status"]) == ["beyond tolerance"] and list(moved["run"]) == ["a~1"]
    fewer = _failed(rg.compare(_synthetic(rotation_reversals_kV=["2.180", ""]), ref, spec))
    assert list(fewer["status"]) == ["count differs (2 in reference, 1 new)", "count differs (1 in reference, 0 new)"]


def test_a_status_change_is_reported_but_not_the_load_in_its_text(spec):
    ref = _synthetic(status=["collapsed at φ = 5.1e+03 V (cell 3)", "completed"])
    same_kind = rg.compare(_synthetic(status=["collapsed at φ = 5.2e+03 V (cell 7)", "completed"]), ref, spec)
    assert same_kind["ok"].all()
    diverged = _failed(
        rg.compare(_synthetic(status=["collapsed at φ = 5.1e+03 V", "diverged at φ = 3e+03 V"]), ref, spec)
    )
    assert list(zip(diverged["run"], diverged["reference"], diverged["value"])) == [("a~2", "completed", "diverged")]


def test_a_threshold_reached_on_one_side_only_fails(spec):
    ref = _synthetic(freedericksz_complete_kV=["7.1", ""])
    bad = _failed(rg.compare(_synthetic(freedericksz_complete_kV=["", ""]), ref, spec))
    assert list(zip(bad["run"], bad["status"])) == [("a~1", "no value in new")]


def test_a_new_column_without_tolerance_is_reported_and_compared_exactly(spec):
    ref = _synthetic()
    only_new = rg.compare(_synthetic(onset_new_kV=["4.1", "4.2"]), ref, spec)
    rows = only_new[only_new["threshold"] == "onset_new_kV"]
    assert len(rows) == 2 and set(rows["status"]) == {"column not in reference"}
    assert rg.failures(only_new) == ["onset_new_kV: column not in reference table (2 runs)"]
    ref = _synthetic(onset_new_kV=["4.1", "4.2"], kind_new=["limit point", "bifurcation"])
    same = rg.compare(_synthetic(onset_new_kV=["4.1", "4.2"], kind_new=["limit point", "bifurcation"]), ref, spec)
    assert same["ok"].all() and rg.undeclared(same) == ["onset_new_kV", "kind_new"]
    assert "no tolerance declared" in rg.render(same)
    moved = _failed(
        rg.compare(_synthetic(onset_new_kV=["4.1", "4.2001"], kind_new=["limit point", "limit point"]), ref, spec)
    )
    assert list(zip(moved["run"], moved["threshold"])) == [("a~2", "onset_new_kV"), ("a~2", "kind_new")]


def test_tolerances_absolute_relative_and_units():
    tol = rg.Tolerance.parse({"abs": 0.1, "rel": 0.01})
    assert tol.allows(10.0, 10.2) and not tol.allows(10.0, 10.21)
    assert tol.describe("kV") == "±(0.1 kV + 1 %)"
    assert rg.Tolerance.parse("exact").allows(2.0, 2.0) and not rg.Tolerance.parse("exact").allows(2.0, 2.5)
    with pytest.raises(ValueError):
        rg.Tolerance.parse({"absolute": 0.1})
    assert rg.unit("final_load", "uniaxial") == "1 (stretch)" and rg.unit("final_load", "buckling") == "kV"
    assert rg.unit("stress_at_final_stretch_Pa") == "Pa" and rg.unit("critical_kV") == "kV"


def test_the_command_line_exits_non_zero_naming_the_threshold(tmp_path, reference, capsys):
    ref_path = tmp_path / "reference.csv"
    reference.to_csv(ref_path, index=False)
    config = str(ROOT / "config" / "config.yaml")
    out = tmp_path / "regression.csv"
    assert rg.main([str(ref_path), str(ref_path), "--config", config, "--out", str(out)]) == 0
    assert "within tolerance" in capsys.readouterr().out
    old = float(reference.loc[reference["case"] == "buckling", "buckling_critical_kV"].iloc[0])
    new, sweep, run = _perturb(reference, "buckling", "buckling_critical_kV", f"{old - 0.5:.6f}")
    new_path = tmp_path / "new.csv"
    new.to_csv(new_path, index=False)
    assert rg.main([str(new_path), str(ref_path), "--config", config, "--out", str(out)]) == 1
    err = capsys.readouterr().err
    assert f"{sweep}/{run} buckling_critical_kV" in err
    written = rg.read_comparison(out)
    assert {"sweep", "run", "threshold", "reference", "value", "difference", "tolerance", "ok"} <= set(written)
    assert (~written["ok"]).sum() == 1
    # as a program: exit code 1, and 2 for a config without tolerances
    program = [sys.executable, "-m", "lce_core.analysis.regression", str(new_path), str(ref_path), "--config"]
    r = subprocess.run([*program, config], capture_output=True, text=True)
    assert r.returncode == 1 and f"{sweep}/{run} buckling_critical_kV" in r.stderr
    paper = str(ROOT / "config" / "paper.yaml")  # no regression section
    r = subprocess.run([*program, paper], capture_output=True, text=True)
    assert r.returncode == 2 and "no regression section" in r.stderr


def test_the_rule_bodies_write_the_table_and_fail_naming_the_threshold(tmp_path, reference, capsys):
    """`regression` writes the comparison whatever its outcome; `regress` reads it and fails."""
    ref_path = tmp_path / "reference.csv"
    reference.to_csv(ref_path, index=False)
    old = float(reference.loc[reference["case"] == "buckling", "buckling_critical_kV"].iloc[0])
    new, sweep, run = _perturb(reference, "buckling", "buckling_critical_kV", f"{old - 0.5:.6f}")
    new_path = tmp_path / "new.csv"
    new.to_csv(new_path, index=False)
    for table, code in ((ref_path, 0), (new_path, 1)):
        out, log = tmp_path / "results" / "regression.csv", tmp_path / "regression.log"
        written = rg.write_regression(table, ref_path, regression_section(), out, log)
        assert (~rg.read_comparison(out)["ok"]).sum() == (~written["ok"]).sum() == code
        assert "== runs × thresholds per case type" in log.read_text()
        check_log = tmp_path / "regress.log"
        assert rg.check_regression(out, check_log) == code
        captured = capsys.readouterr()
        if code:
            assert f"{sweep}/{run} buckling_critical_kV" in captured.err
            assert "regress: 1 failed comparison(s)" in check_log.read_text()
        else:
            assert "within tolerance" in captured.out and "within tolerance" in check_log.read_text()
