"""Regression of threshold tables: the comparison (pure pandas, lce_core.analysis.regression),
its command line and rule bodies, the coarse sweep of every case type (recomputed here, so
in `make test` and CI) and the regeneration of references (`make reference`)."""

import subprocess
import sys

import pandas as pd
import pytest
import yaml
from regression_support import COARSE, DEFAULT_REFERENCE, ROOT, compute, regression_section
from regression_support import REFERENCE as COARSE_REFERENCE

from lce_core.analysis import regression as rg
from lce_core.study.workflow_config import config_error

CASE_TYPES = {"freedericksz", "bending", "buckling", "uniaxial"}
# what each case type produces, which the coarse reference must hold for every run of it:
# a critical point from the tangent or the thresholds of the case type
PRODUCES = {
    "freedericksz": ["freedericksz_onset_kV", "freedericksz_mid_kV", "freedericksz_complete_kV"],
    "bending": ["rotation_reversals_kV", "n_rotation_reversals"],
    "buckling": ["critical_kV", "critical_mode", "buckling_critical_kV", "buckling_mode", "mode_coefficients"],
    "uniaxial": ["stress_at_final_stretch_Pa"],
    "compression": ["critical_stretch", "critical_mode"],
}
# one threshold per case type moved past its tolerance in the perturbation tests
KEY_THRESHOLD = {
    "freedericksz": "freedericksz_mid_kV",
    "bending": "rotation_reversals_kV",
    "buckling": "critical_kV",
    "uniaxial": "stress_at_final_stretch_Pa",
    "compression": "critical_stretch",
}
REFERENCES = {"default": DEFAULT_REFERENCE, "coarse": COARSE_REFERENCE}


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


def _bound(tol, x):
    """The largest |change| of x that `tol` allows."""
    return tol.abs + tol.rel * abs(x)


def _shifted(cell, tol, factor):
    """A numeric cell ("4.1", "2.175;2.850") with its last element moved by `factor` times
    the change its tolerance allows (an exact one by `factor` rounded up)."""
    values = [float(v) for v in cell.split(";")]
    step = max(1, round(factor)) if tol.exact else factor * _bound(tol, values[-1])
    values[-1] += step
    return ";".join(repr(v) for v in values)


@pytest.mark.slow
def test_the_coarse_sweep_of_every_case_type_reproduces_its_reference(spec):
    """tests/reference/coarse.yaml recomputed (the workflow's aggregation) and compared with
    thresholds-coarse.csv threshold by threshold: in `make test`, so in CI."""
    new = compute()
    ref = rg.read_table(COARSE_REFERENCE)
    table = rg.compare(new, ref, spec)
    assert not rg.failures(table), "\n".join(rg.failures(table))
    # every case type, and what it produces, was compared (not merely present)
    compared = table[(table["reference"] != "") & (table["value"] != "")]
    per_case = compared.groupby("case")["threshold"].agg(set)
    assert set(per_case.index) == set(PRODUCES)
    for case, names in PRODUCES.items():
        assert set(names) <= per_case[case], case
    assert rg.summary(table)["runs"].to_dict() == ref.groupby("case").size().to_dict()
    # the physics the table encodes: larger θ0 turns earlier (Fig 7a); the mirror images
    # θ0 → -θ0 and θ0 → 180° - θ0 turn alike (to the nearest field direction, ±90°)
    fr = new[new["case"] == "freedericksz"]
    mid = fr.set_index("run")["freedericksz_mid_kV"].astype(float)
    assert mid["theta0~30"] < mid["theta0~5"]
    assert mid["theta0~-30"] == pytest.approx(mid["theta0~30"], abs=1e-6)
    assert mid["theta0~120"] == pytest.approx(mid["theta0~60"], abs=1e-6)


def test_the_coarse_sweep_is_a_workflow_config():
    schema = yaml.safe_load((ROOT / "workflow" / "schemas" / "config.schema.yaml").read_text())
    assert config_error(yaml.safe_load(COARSE.read_text()), schema) is None


def test_the_coarse_reference_holds_what_every_case_type_produces(spec):
    ref = rg.read_table(COARSE_REFERENCE)
    assert set(ref["case"]) == set(PRODUCES)
    for case, names in PRODUCES.items():
        rows = ref[ref["case"] == case]
        for name in names:
            assert (rows[name] != "").all(), (case, name)
    # the critical points from the tangent are buckling points, of modes 1 and 2
    stab = ref[ref["case"].isin(["buckling", "compression"])]
    assert set(stab["instability"]) == {"buckling"}
    assert set(stab["critical_mode"].astype(float)) == {1.0, 2.0}
    assert (ref.loc[ref["case"] == "bending", "n_rotation_reversals"].astype(float) >= 1).all()
    assert set(ref["status"].map(rg.status_kind)) == {"completed"}
    # every threshold of the table has a declared tolerance
    assert [c for c in rg.threshold_columns(ref, ref, spec) if c not in spec.tolerances] == []


def test_the_default_reference_covers_every_case_type_with_declared_tolerances(reference, spec):
    assert set(reference["case"]) == CASE_TYPES
    assert [c for c in rg.threshold_columns(reference, reference, spec) if c not in spec.tolerances] == []
    for case in CASE_TYPES:
        rows = reference[reference["case"] == case]
        assert (rows[KEY_THRESHOLD[case]] != "").any(), case
    assert "steps" not in rg.threshold_columns(reference, reference, spec)


@pytest.mark.parametrize("which", sorted(REFERENCES))
def test_a_perturbed_reference_fails_naming_each_change(which, spec):
    """One threshold of each case type moved past its tolerance, a run dropped and the kind
    of a status changed: the comparison fails those rows and only those, and names each."""
    ref = rg.read_table(REFERENCES[which])
    new = ref.copy()
    expected = set()
    for case, column in KEY_THRESHOLD.items():
        rows = new.index[(new["case"] == case) & (new[column] != "")]
        if len(rows) == 0:
            continue
        i = rows[-1]
        new.loc[i, column] = _shifted(new.loc[i, column], spec.tolerance(column), 1.5)
        expected.add((new.loc[i, "sweep"], new.loc[i, "run"], column, "beyond tolerance"))
    assert {e[2] for e in expected} >= {"freedericksz_mid_kV", "critical_kV", "stress_at_final_stretch_Pa"}
    kept = new.index[new["status"].map(rg.status_kind) == "completed"]
    changed, dropped = kept[0], kept[1]
    new.loc[changed, "status"] = "diverged at φ = 1.0 kV (t = 1 s): Newton stagnated"
    expected.add((new.loc[changed, "sweep"], new.loc[changed, "run"], "status", "changed"))
    gone = (new.loc[dropped, "sweep"], new.loc[dropped, "run"])
    new = new.drop(index=dropped)

    table = rg.compare(new, ref, spec)
    bad = _failed(table)
    lost = bad[[key == gone for key in zip(bad["sweep"], bad["run"])]]
    assert len(lost) > 0 and set(lost["status"]) == {"run not in new"}
    rest = bad.drop(lost.index)
    assert set(zip(rest["sweep"], rest["run"], rest["threshold"], rest["status"])) == expected
    lines = rg.failures(table)
    assert f"{gone[0]}/{gone[1]}: run not in new table" in lines
    for sweep, run, column, _ in expected:
        assert sum(line.startswith(f"{sweep}/{run} {column}") for line in lines) == 1, (sweep, run, column)
    assert len(lines) == len(expected) + 1


def _table_shifted(ref, spec, factor):
    """A copy of `ref` with every element of every non-exact threshold moved by `factor`
    times its bound, and how many cells moved."""
    new, moved = ref.copy(), 0
    for column in rg.threshold_columns(ref, ref, spec):
        tol = spec.tolerance(column)
        if tol.exact:
            continue
        for i in new.index[new[column] != ""]:
            new.loc[i, column] = ";".join(
                repr(float(v) + factor * _bound(tol, float(v))) for v in ref.loc[i, column].split(";")
            )
            moved += 1
    return new, moved


@pytest.mark.parametrize("which", sorted(REFERENCES))
def test_every_threshold_moved_within_its_tolerance_passes(which, spec):
    """Each numeric threshold of every run moved by 0.6 of what its tolerance allows (an
    exact one not at all): no failure. Together with the test above, the tolerances bite
    between 0.6 and 1.5 times their bounds, and at no other threshold."""
    ref = rg.read_table(REFERENCES[which])
    new, moved = _table_shifted(ref, spec, 0.6)
    assert moved > len(ref)
    table = rg.compare(new, ref, spec)
    assert rg.failures(table) == []
    # and 1.5 times the bound fails every one of them
    new, _ = _table_shifted(ref, spec, 1.5)
    assert (~rg.compare(new, ref, spec)["ok"]).sum() == moved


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


CHANGELOG_HEAD = "# Reference threshold tables\n\n- 2026-01-01, 1234567: an earlier entry\n"


def test_update_reference_records_every_threshold_beyond_tolerance_old_to_new(tmp_path, spec):
    """What `make reference` runs: each new table compared with the reference it replaces,
    the changelog gaining one entry that names every threshold beyond its tolerance (and
    nothing within it), and the new tables made the references."""
    ref = rg.read_table(COARSE_REFERENCE)
    new = ref.copy()
    buck = new.index[new["case"] == "buckling"][0]
    old_crit = float(ref.loc[buck, "critical_kV"])
    new.loc[buck, "critical_kV"] = repr(old_crit + 0.05)  # tolerance 0.01 kV
    new.loc[buck, "buckling_mode"] = "1"  # exact, was 2
    fr = new.index[new["run"] == "theta0~5"][0]
    new.loc[fr, "freedericksz_mid_kV"] = repr(float(ref.loc[fr, "freedericksz_mid_kV"]) + 0.005)  # within 0.02
    comp = new.index[new["case"] == "compression"][0]
    new.loc[comp, "status"] = "diverged at λ = 0.99 (t = 12 s): Newton stagnated"
    bend = new.index[new["case"] == "bending"][0]
    new = new.drop(index=bend)
    paths = {}
    for name, table in (("ref.csv", ref), ("new.csv", new), ("other.csv", ref), ("other-new.csv", ref)):
        paths[name] = tmp_path / name
        table.to_csv(paths[name], index=False)
    changelog = tmp_path / "CHANGELOG.md"
    changelog.write_text(CHANGELOG_HEAD)
    missing = tmp_path / "sub" / "fresh.csv"

    changes = rg.update_reference(
        [
            (paths["new.csv"], paths["ref.csv"]),
            (paths["other-new.csv"], paths["other.csv"]),
            (paths["other-new.csv"], missing),
        ],
        regression_section(),
        changelog,
        "why it moved",
        "abc1234",
        date="2026-02-03",
    )
    b = ref.loc[buck]
    expected = [
        f"{ref.loc[bend, 'sweep']}/{ref.loc[bend, 'run']}: removed",
        f"{b['sweep']}/{b['run']} critical_kV [kV]: {old_crit:.6g} → {old_crit + 0.05:.6g} (±0.01 kV)",
        f"{b['sweep']}/{b['run']} buckling_mode [mode number]: 2 → 1 (exact)",
        f"{ref.loc[comp, 'sweep']}/{ref.loc[comp, 'run']} status: completed → diverged (exact)",
    ]
    assert sorted(changes["ref.csv"]) == sorted(expected)
    assert changes["other.csv"] == [] and changes["fresh.csv"] is None
    text = changelog.read_text()
    assert text.startswith(CHANGELOG_HEAD)  # appended
    entry = text[len(CHANGELOG_HEAD) :].splitlines()
    assert entry[0] == "- 2026-02-03, abc1234: why it moved"
    assert entry[1] == "  - ref.csv: 4 beyond tolerance or changed (old → new):"
    assert sorted(entry[2:6]) == sorted(f"    - {line}" for line in expected)
    assert entry[6:] == ["  - other.csv: no threshold moved beyond its tolerance", "  - fresh.csv: new reference"]
    assert "freedericksz_mid_kV" not in text
    # the new tables are the references now
    assert paths["ref.csv"].read_bytes() == paths["new.csv"].read_bytes()
    assert missing.read_bytes() == paths["other-new.csv"].read_bytes()
    with pytest.raises(ValueError, match="reason"):
        rg.update_reference([(paths["new.csv"], paths["ref.csv"])], regression_section(), changelog, " ", "v")
    assert changelog.read_text() == text


def _git(cwd, *args):
    return subprocess.run(
        ["git", "-c", "user.name=t", "-c", "user.email=t@example.org", *args],
        cwd=cwd,
        check=True,
        capture_output=True,
        text=True,
    )


def test_a_tree_with_uncommitted_changes_outside_results_is_dirty(tmp_path, monkeypatch, capsys):
    import regression_support

    _git(tmp_path, "init", "-q")
    (tmp_path / "a.py").write_text("a = 1\n")
    (tmp_path / "results").mkdir()
    _git(tmp_path, "add", "a.py")
    _git(tmp_path, "commit", "-q", "-m", "a")
    (tmp_path / "results" / "thresholds.csv").write_text("x\n")  # outputs do not count
    assert rg.dirty_paths(tmp_path) == []
    (tmp_path / "a.py").write_text("a = 2\n")
    (tmp_path / "tests").mkdir()
    (tmp_path / "tests" / "new.py").write_text("")
    assert sorted(line[3:] for line in rg.dirty_paths(tmp_path)) == ["a.py", "tests/new.py"]
    # make reference stops there, before any simulation, naming the files
    monkeypatch.setattr(regression_support, "ROOT", tmp_path)
    assert regression_support.update_references("why") == 2
    err = capsys.readouterr().err
    assert "uncommitted changes" in err and "a.py" in err and "tests/new.py" in err
    assert regression_support.main(["--require-clean"]) == 2


def test_make_reference_checks_the_tree_before_it_runs_the_sweep_and_then_records():
    r = subprocess.run(["make", "-n", "reference", "MSG=why"], cwd=ROOT, capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    lines = r.stdout.splitlines()

    def at(text):
        return next(i for i, line in enumerate(lines) if text in line)

    assert at("regression_support.py --require-clean") < at("snakemake --cores 2") < at("--update-references")
    assert "cp results/thresholds.csv" not in r.stdout  # the references are written after the comparison
